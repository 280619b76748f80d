"""Motion splicing (paper §3.3, Fig. 4; SPEC §3.5): the mocap lower body under the live upper body,
step-synchronised with the user, and the motion library a character walks with.

Glossary:
    M = {p^0, q^0, .., q^n}   the puppet pose (retargeted sensor); L = {p^0, q^0, .., q^k} its lower
                              body, replaced by the blend L^ to give M^ = {L^, q^{k+1}, .., q^n}
    lead, g                   the avatar's current step cycle (0 left-, 1 right-leading) and its
                              generic time; the avatar's step phase is phi_a = lead + g (steps, mod 2)
    phi_u                     the user's step phase: the foot f of the last landing at t_f, then
                              f + (t - t_f) * cadence (a left landing is phase 0, a right one 1)
    e                         phase error phi_a - phi_u wrapped into (-1, 1] steps (+: avatar ahead)
    rate                      playback rate: clip seconds per second (1 plays the mocap as captured)
    weight                    the transition blend 0 (puppetry) .. 1 (lower body from mocap)
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from game.motion import blend, kernels, kinematics, quat
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.motion.clip import Clip
    from collections.abc import Callable

log = logging.getLogger(__name__)

IN_STEP_TIME_SCALE = 1.3   # a blend steps with the user within this time scale (the phase lock has the
                           # rest of SpliceSettings.max_time_scale); systems/gesture.py bounds targets by it


# -------------------------------------------------------------------------------------------------
# Splice and transitions


def smoothstep(x: np.ndarray | float) -> np.ndarray | float:
    """3x^2 - 2x^3 on [0, 1]: an ease with zero slope at both ends (no velocity jump)."""
    if isinstance(x, float):                 # per tick: a float, without a NumPy call
        x = min(max(x, 0.0), 1.0)
    else:
        x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def transition_ramp(ramp: float, navigating: bool, dt: float, transition_s: float) -> float:
    """The puppetry -> walking ramp: moves linearly toward 1 (navigating) or 0 over transition_s;
    the blend weight applied is smoothstep(ramp)."""
    step = dt / max(transition_s, 1e-6)
    return float(min(max(ramp + (step if navigating else -step), 0.0), 1.0))


def smoothstep_inverse(y: float) -> float:
    """The x in [0, 1] with smoothstep(x) = y (y clipped to [0, 1]): where a ramp stands for a weight."""
    y = float(y)
    if y <= 0.0 or y >= 1.0:                # the ends exactly (a ramp at 0 is puppetry)
        return 0.0 if y <= 0.0 else 1.0
    return 0.5 - math.sin(math.asin(1.0 - 2.0 * y) / 3.0)


def governed_weight(w_prev: float, w_next: float, previous: np.ndarray, puppet: np.ndarray,
                    mocap: np.ndarray, bound: np.ndarray, dt: float, least: float = 0.0,
                    steps: int = 8) -> float:
    """A transition's weight this tick: the ramp's `w_next`, or, where going there would turn a
    blended joint faster than its bound, the furthest weight on the way from `w_prev` that turns
    none faster (a speed-limited crossfade), at least `least` of the way.

    previous: (J, 4) the blended joints' output of the last tick; puppet, mocap: (J, 4) this tick's
    two poses (slerp(puppet, mocap, w) is the output); bound: (J,) rad/s, the largest of the
    playing gait's own 99th-percentile speed and the puppet's and the mocap's own speeds this
    tick. A crossfade turns a joint at (1 - w) times the puppet's angular velocity plus w times
    the mocap's, plus dw/dt times the angle between them: where the puppet is already at its bound
    (the performer's pelvis moves at up to 1.7x the Bandai mocap's 99th percentile while stepping
    in place) any weight change adds to it, so the fade's first and last ticks spun Bandai joints
    at up to 1.03x. Holding the weight a tick there keeps the output within the faster of its two
    sources. Candidates are w_prev + (w_next - w_prev) k / steps, k = least * steps .. steps,
    tested at once; where none is within bound, the one with the smallest excess."""
    if w_next == w_prev:
        return float(w_next)
    k = np.arange(int(math.ceil(least * steps)), steps + 1) / steps
    w = w_prev + (w_next - w_prev) * k
    out = quat.slerp(np.asarray(puppet, dtype=float)[None], np.asarray(mocap, dtype=float)[None], w[:, None])
    turn = quat.angle_between(out, np.asarray(previous, dtype=float)[None]) / max(dt, 1e-9)
    worst = np.max(turn / np.maximum(np.asarray(bound, dtype=float), 1e-9)[None], axis=1)
    ok = np.flatnonzero(worst <= 1.0)
    return float(w[ok[-1]] if len(ok) else w[np.argmin(worst)])


def transition_time(puppet: np.ndarray, mocap: np.ndarray, reference: np.ndarray, shortest: float,
                    longest: float, allowance: float = 0.3) -> float:
    """How long (s) a transition between the puppet's pose and the mocap's should take: at least
    `shortest`, long enough that the blend itself turns no joint faster than `allowance` times
    the mocap's own 99th-percentile speed of that joint, at most `longest`.

    puppet, mocap: (J, 4) the two rotations of the blended joints (the legs' locals, the pelvis's
    world rotation) as the transition starts; reference: (J,) rad/s. The weight smoothstep(ramp)
    moves at most 1.5 / T per second, so a joint whose two poses differ by an angle d turns at up
    to 1.5 d / T on top of its own motion. The user stops with the knees wherever stepping in
    place left them, the character mid-stride: over a fixed 0.3 s that term alone reached
    2-3 rad/s at the Bandai hips (1.1-1.37x the mocap's 99th percentile with the puppet's own
    motion)."""
    d = quat.angle_between(np.asarray(puppet, dtype=float), np.asarray(mocap, dtype=float))
    need = 1.5 * d / np.maximum(allowance * np.asarray(reference, dtype=float), 1e-6)
    return float(min(max(shortest, float(need.max()) if need.size else 0.0), max(longest, shortest)))


def splice_pose(puppet: np.ndarray, mocap: np.ndarray, lower: np.ndarray, weight: float) -> np.ndarray:
    """Fig. 4, §3.3: M^ = {L^, q^{k+1}, .., q^n}. Local rotations (J, 4): the lower-body joints
    (J,) bool move from the puppet's toward the mocap's by `weight` (slerp; 1 replaces them); every
    other joint keeps the puppet's rotation exactly."""
    if weight <= 0.0:
        return np.array(puppet, dtype=float)
    out = np.array(puppet, dtype=float)
    out[lower] = mocap[lower] if weight >= 1.0 else quat.slerp(puppet[lower], mocap[lower], weight)
    return out


# -------------------------------------------------------------------------------------------------
# Step sync


def avatar_phase(lead: int, g: float) -> float:
    """The avatar's step phase in steps, mod 2: a left landing is 0, a right landing 1."""
    return float((lead + g) % 2.0)


STRIDES_PREDICTED = 4       # same-leg steps averaged by the step prediction (`user_step_time`)
LANDINGS_KEPT = 2 * STRIDES_PREDICTED + 1


def user_step_time(history: tuple, cadence: float, step_range: tuple[float, float] = (0.25, 1.5)) -> float:
    """The user's next step time (s), from the landings seen while navigating (times, oldest first)
    and the gesture's cadence estimate (steps/s, 0 if unknown).

    People step asymmetrically, so the coming step is predicted from steps of the same leg: the mean
    of the step before the last and those a stride, two and three strides earlier (as many as
    are known); with two landings, the one step. Step times vary from step to step (a few %) and
    landing detection jitters by a frame or two, so the mean is over several strides, and
    1 / cadence (the gesture's estimate over its recent steps) is averaged in as one more sample;
    after the first landing seen while navigating and before the second it is the prediction
    (before any, the cadence may still be the lift-offs' of a "lift" start: not trusted). Steps
    outside `step_range` (s) are ignored; NaN when nothing is known."""
    h = [float(x) for x in history]          # a few floats: plain Python (np.diff / np.mean's values)
    steps = [b - a for a, b in zip(h, h[1:], strict=False)]
    same_leg = steps[-2::-2][:STRIDES_PREDICTED] if len(steps) >= 2 else steps
    samples = [x for x in same_leg if step_range[0] <= x <= step_range[1]]
    if h and cadence > 0 and step_range[0] <= 1.0 / cadence <= step_range[1]:
        samples.append(1.0 / cadence)
    return float(sum(samples) / len(samples)) if samples else float("nan")


def start_landings(last_landing: np.ndarray, in_contact: np.ndarray, run_start: np.ndarray) -> np.ndarray:
    """Pure: (2,) each foot's last landing (s, NaN if none) for a walk's start: the later of the
    last valid step's (`last_landing`, Stepping's) and, for a foot the user has down
    (`in_contact`), the start of its contact run (`run_start`, the Contact's).

    A walk can start on the tick the user lands a foot whose step the recogniser has not counted
    (yet): started from the valid steps alone, the mocap led with the other foot, swinging the one
    the user had just put down (3 of the 40 dev replays that walk, run or climb; docs/splicing.md,
    "Start")."""
    down = np.asarray(in_contact, dtype=bool)
    newest = np.where(down, np.asarray(run_start, dtype=float), np.nan)
    return np.fmax(np.asarray(last_landing, dtype=float), newest)


def user_phase(last_landing: np.ndarray, t: float, step_time: float, max_ahead: float = 1.25) -> float:
    """The user's predicted step phase (mod 2) at time t: the foot that landed last (times of each
    foot's last landing in last_landing (2,), NaN if none) plus the steps since at `step_time`.

    Continuous on both sides of a landing: at a t before the landing's time stamp (a landing
    detected this tick is stamped this tick, while the phase is compared at the last one) the
    phase is just short of that foot's. NaN without a landing, or when the next landing is overdue
    by more than `max_ahead` steps past the last one (the user is stopping, or lost: the phase is
    not known, and step sync gives way to the speed)."""
    left, right = ll = np.asarray(last_landing, dtype=float).tolist()
    # np.nanargmax on two floats: the first of the latest finite ones
    if math.isfinite(left):
        f = 1 if math.isfinite(right) and right > left else 0
    elif math.isfinite(right):
        f = 1
    else:
        return float("nan")
    if not step_time > 0:
        return float(f)
    ahead = (t - ll[f]) / step_time
    if ahead > max_ahead:
        return float("nan")
    return float((f + max(ahead, -0.5)) % 2.0)


def filter_landing(estimate: np.ndarray, foot: int, t_detected: float, step_time: float,
                   gain: float) -> np.ndarray:
    """The user's landing times as the phase lock uses them (2,) (s, NaN if none), after a detected
    landing of `foot` at t_detected.

    A detected landing is a noisy measurement of the true one (frame quantisation, the contact
    thresholds: a frame or so), and people's step times vary by a few % from step to step. The
    landing predicted from the other foot's estimate, t_p = estimate[1 - foot] + step_time, is
    corrected by `gain` x the surprise (t_detected - t_p): a fixed-gain Kalman update (gain 1:
    the detected time itself). With no prediction (no step time or earlier landing, the wrong
    foot, or a surprise over half a step) the detected time is taken as it is."""
    out = np.array(estimate, dtype=float)
    t_p = out[1 - foot] + step_time
    other_last = np.isfinite(out[1 - foot]) and not (np.isfinite(out[foot]) and out[foot] > out[1 - foot])
    if step_time > 0 and other_last and abs(t_detected - t_p) < 0.5 * step_time:
        out[foot] = t_p + gain * (t_detected - t_p)
    else:
        out[foot] = t_detected
    return out


def hold_landing(user_landing: float, avatar_landing: float, step_time: float, held: int,
                 most: int) -> bool:
    """Whether the avatar, about to land a foot, waits a tick: the user has not landed that foot
    since the avatar's last landing (of the other foot; `user_landing` the user's last landing of
    it, `avatar_landing` the avatar's last, s, NaN if none), allowing half a step (`step_time`,
    s; 0.3 s when unknown) for a user already ahead, and the avatar has waited fewer than `most`
    ticks (`held`) in this swing.

    The step prediction misses real users' landings by 2 frames (median): a user a little slower
    than predicted lands after the avatar, and no rate the lock picks can know it. Slowing the
    end of the swing by a tick (`held_phase`), where the foot is just over the ground, lands it
    with the user instead (`lands_with_user`; the real recordings' phase median 1.27 -> 0.57
    frames); the root goes on meanwhile, so the speed does not dip."""
    if held >= most or not math.isfinite(avatar_landing):
        return False
    margin = 0.5 * step_time if step_time > 0 else 0.3
    return not (math.isfinite(user_landing) and user_landing > avatar_landing - margin)


HOLD_ADVANCE = 0.5          # of the swing left to its landing, a held tick plays (held_phase)


def held_phase(g: float) -> float:
    """The phase a tick held by `hold_landing` shows: HOLD_ADVANCE of the way from last tick's
    phase g to the landing (g = 1). The foot slows over the swing's last ticks, rather than
    stopping just over the ground, and lands a tick later than it would have."""
    return float(g) + HOLD_ADVANCE * (1.0 - float(g))


def lands_with_user(g_new: float, user_landed: int, foot: int) -> bool:
    """Whether the avatar, landing `foot` on this tick (its phase reaches g_new >= 1), lands at the
    tick itself: the user has landed that foot on this tick (`user_landed`, -1 for none), so the
    user's landing is seen at the tick's time, and the avatar lands with it rather than part way
    through the tick before it (a fraction of a tick later; after a held tick, the landing it
    waited for)."""
    return g_new >= 1.0 and user_landed == foot


def legs_pass(g0: float, g: float, lift: float) -> bool:
    """Whether the avatar's legs pass each other between last tick's phase g0 and this tick's g of
    one cycle: the middle of the swinging foot's swing, (lift + 1) / 2, lies in (g0, g] (`lift`
    the cycle's lift-off key time k_1 in generic time; the swing lands at g = 1). There the lead
    foot stands under the body and the other swings past it: the two legs' roles can be swapped
    (a re-sync by a step, `swap_phase`) by moving the feet up and down, not along the floor."""
    return float(g0) < 0.5 * (float(lift) + 1.0) <= float(g)


def swap_phase(phi_u: float) -> tuple[int, float]:
    """(lead, g): the cycle and phase of the user's step phase phi_u (steps, mod 2: a left landing
    0, a right landing 1), where a re-sync puts the avatar."""
    phi = float(phi_u) % 2.0
    lead = min(int(phi), 1)
    return lead, phi - lead


def phase_error(phi_a: float, phi_u: float) -> float:
    """phi_a - phi_u wrapped into (-1, 1] steps: + when the avatar is ahead of the user."""
    e = (phi_a - phi_u) % 2.0
    return float(e - 2.0 if e > 1.0 else e)


def sync_horizon(g: float, error: float, max_correction: float = 0.1) -> float:
    """The user's steps until the avatar's next landing, h + e (h = 1 - g the avatar's own steps to
    it, e the phase error): the horizon over which the phase lock closes the error
    (`playback_rate`: the rate is corrected by e / horizon), so that the avatar lands with the
    user there. One step more where that would correct the rate by more than `max_correction`
    (news of a landing just before the avatar's own) or the user is at or past that landing
    already (the avatar is late): the avatar lands as it would and closes the error by the
    landing after, rather than in a burst of a few ticks. A correction under way keeps e /
    horizon constant, so it is kept to its end. 1 when the error is unknown."""
    if not math.isfinite(error):
        return 1.0
    horizon = 1.0 - float(g) + float(error)
    if horizon > 0.0 and abs(error) <= max_correction * horizon:
        return horizon
    return horizon + 1.0


def playback_rate(speed_target: float, blend_speed: float, duration: float, cadence: float,
                  error: float, *, max_time_scale: float, sync_band: float, horizon: float = 1.0,
                  sync: bool = True, priority: str = "speed", phase_band: float = 0.25,
                  chosen_for_step: bool = True) -> float:
    """The playback rate of the blended cycle (clip seconds per second).

    r_free = v* / S(w) reaches the target speed; r_speed is r_free bounded to the time scale
    [1 / max_time_scale, max_time_scale] (1 inside the examples' range). With step sync and a known
    user cadence c (steps/s), the phase lock steps as often as the user and closes the phase error
    e (steps, + avatar ahead) by the avatar's next landing, `horizon` user steps away
    (`sync_horizon`): r_sync = c D(w) (1 - e / horizon). The rate that does so is constant over
    the step when the user steps as predicted (e / horizon stays constant), and changes only when
    a landing brings news, so the root speed has no sawtooth (a proportional lock, r = c D (1 -
    gain e), corrects most of the error at the start of each step and relaxes through it).
    priority "speed": r_sync bounded to r_speed (1 -+ sync_band), so speed tracking is never given
    up by more than that; "phase": r_sync within r_speed (1 + phase_band)^(-+1) and the time-scale
    bounds (the caller picks the blend whose step length makes c x step length = v*), and 1 (as
    captured) until the user's step time is known; the band only where the blend was
    `chosen_for_step` (the first cycle of a start is chosen for the speed, the step time unknown
    then: holding it near r_speed kept a Bandai start's rate at 1.12 while the avatar was 0.3
    steps ahead already, and it landed 4-8 frames early four times). Either way the rate never
    exceeds r_free by more than the band, even below the time-scale bound: a target speed below
    what the blend can walk in step (the quick stop's braking ramp) is followed, phase sync giving
    way.
    """
    lo, hi = 1.0 / max_time_scale, max_time_scale
    r_free = max(float(speed_target), 0.0) / max(blend_speed, 1e-6)
    r_speed = min(max(r_free, lo), hi) if speed_target > 0 else 1.0
    band = phase_band if priority == "phase" else sync_band
    if priority == "phase" and sync and not cadence > 0:
        r = 1.0                   # the user's step time is not known yet: step as captured
    elif not sync or not cadence > 0 or not math.isfinite(error):
        r = r_speed
    else:
        # (min(max(x, lo), hi) is np.clip's value for floats, without the NumPy calls per tick)
        r_sync = cadence * duration * (1.0 - min(max(float(error), -0.5), 0.5) / max(horizon, 1e-3))
        if priority == "phase" and not chosen_for_step:
            r = min(max(r_sync, lo), hi)
        elif priority == "phase":
            r = min(max(min(max(r_sync, r_speed / (1.0 + band)), r_speed * (1.0 + band)), lo), hi)
        else:
            r = min(max(r_sync, r_speed * (1.0 - band)), r_speed * (1.0 + band))
    return float(min(r, r_free * (1.0 + band)))


def stride_scale(target: float, clip_speed: float, min_scale: float) -> float:
    """The stride warp k that takes a cycle played at the root speed `clip_speed` (rate x S(w), m/s)
    down to the target speed: k = target / clip_speed, within [min_scale, 1]; 1 without a target
    or a clip speed.

    Stride warping (as games do it past a clip's play-rate range) changes the step length at the
    cadence played: the root covers k x the clip's step, each foot is placed k x as far ahead of or
    behind the pelvis (systems.footlock.stride_targets), and a stance foot, going back from the
    pelvis at k x the clip's speed as the root goes on at k x, stays where it landed. The playback
    rate keeps the user's cadence (the phase lock), so the speed follows the user's stepping where
    one clip has one step length. Only shortened (SpliceSettings.min_stride_scale says why)."""
    if not (target > 0.0 and clip_speed > 1e-6):
        return 1.0
    return float(min(max(target / clip_speed, min_scale), 1.0))


def crossfade_length_ratio(old_length: float, length: float, alpha: float) -> float:
    """A gait crossfade's root path over the new gait's: the two gaits' blends play at one generic
    time (the new gait's timing), so a step of the mix at weight `alpha` on the new gait covers
    lerp(L_old, L_new) of ground, the step lengths L = S D (m); the new gait's root motion is
    scaled by that over L_new. Its speed so moves from the old gait's step length at the new
    timing to the new gait's, over the crossfade, with the legs that mix."""
    return (old_length + (length - old_length) * alpha) / max(length, 1e-9)


def mix_blends(old: tuple, new: tuple, alpha: float) -> tuple:
    """A gait crossfade's pose: blends (rotations (J, 4), pelvis rotation (4,), pelvis position
    (3,), planted (2,)) of the old and the new gait at one generic time, slerped at `alpha`; a
    foot planted where both gaits plant it (one planted in the other's swing moves in the mix:
    planted as the dominant gait had it, the walk-to-run test's running stances slid up to 8.5 cm
    under the lock on 5 of performer seeds 1-8, none this way)."""
    rot = quat.slerp(old[0], new[0], alpha)
    prot = quat.slerp(old[1], new[1], alpha)
    ppos = old[2] + (new[2] - old[2]) * alpha
    return rot, prot, ppos, np.asarray(old[3], dtype=bool) & np.asarray(new[3], dtype=bool)


def shown_plants(planted: np.ndarray, shown_feet_y: np.ndarray, sampled_feet_y: np.ndarray,
                 tolerance: float = blend.PLANT_HEIGHT) -> np.ndarray:
    """(2,) bool: the sampled blend's plants that hold for the pose shown. While an inertialization
    offset decays (after a switch or a step-sync restart) the pose shown lags the sample: a foot the
    sample has planted may still be coming down in it. It counts as planted once its foot joint is
    within `tolerance` of the sample's height (the clip's own plant height, blend.PLANT_HEIGHT).
    Counted at once, a running landing three ticks after a restart (an offset of 0.45 rad left) was
    locked and measured as planted with its joint still 3 cm a tick on its way down."""
    return np.asarray(planted, dtype=bool) & (np.asarray(shown_feet_y) - np.asarray(sampled_feet_y) <= tolerance)


def mocap_feet_heights(rotations: np.ndarray, skeleton, joints: np.ndarray, feet: np.ndarray, legs: np.ndarray,
                       pelvis_rot: np.ndarray, pelvis_pos: np.ndarray) -> np.ndarray:
    """(2,) the foot joints' heights (m) of a mocap pose: the blended joints' locals `legs` (Jl, 4)
    over the puppet's `rotations` (J, 4), the root at the pelvis's world rotation and position.
    One compiled call where numba is installed (kernels.mocap_feet_heights: ~2 us, against ~8 to
    build the pose and run kinematics.forward); `mocap_feet_heights_numpy` is its reference."""
    if not kernels.AVAILABLE:
        return mocap_feet_heights_numpy(rotations, skeleton, joints, feet, legs, pelvis_rot, pelvis_pos)
    f64 = np.ascontiguousarray
    return kernels.mocap_feet_heights(f64(rotations, dtype=float), f64(skeleton.offsets, dtype=float),
                                      np.asarray(skeleton.parents, dtype=np.int64), np.asarray(joints, dtype=np.int64),
                                      np.asarray(feet, dtype=np.int64), f64(legs, dtype=float),
                                      f64(pelvis_rot, dtype=float), f64(pelvis_pos, dtype=float))


def mocap_feet_heights_numpy(rotations: np.ndarray, skeleton, joints: np.ndarray, feet: np.ndarray,
                             legs: np.ndarray, pelvis_rot: np.ndarray, pelvis_pos: np.ndarray) -> np.ndarray:
    """`mocap_feet_heights` in NumPy: the pose built whole and put through kinematics.forward_numpy."""
    rot = np.array(rotations, dtype=float)
    pos = np.array(skeleton.offsets, dtype=float)
    rot[np.asarray(joints)] = legs
    rot[0] = pelvis_rot
    pos[0] = pelvis_pos
    _, g = kinematics.forward_numpy(rot, pos, skeleton.parents, skeleton.levels)
    return g[np.asarray(feet), 1]


def foot_chains(parents: np.ndarray, offsets: np.ndarray, feet: np.ndarray, joints: np.ndarray) -> tuple:
    """Per foot, (rows, reaches) for `offset_bound`: the rows of the splice's inertialization offsets
    (one per blended joint of `joints`, then the pelvis) that turn a joint above the foot, and each
    such joint's chain length down to the foot (m, from the rest `offsets`), which bounds its
    distance to it; the pelvis, last, turns the whole chain."""
    lengths = np.linalg.norm(np.asarray(offsets, dtype=float), axis=1).tolist()
    row = {j: k for k, j in enumerate(np.asarray(joints).tolist())}
    out = []
    for f in np.asarray(feet).tolist():
        rows, reaches, d, j = [], [], lengths[f], int(parents[f])
        while j > 0:
            if j in row:
                rows.append(row[j])
                reaches.append(d)
            d, j = d + lengths[j], int(parents[j])
        out.append((tuple(rows) + (len(row),), tuple(reaches) + (d,)))
    return tuple(out)


def offset_bound(offset_rot: np.ndarray, offset_pos: np.ndarray, rows: tuple, reaches: tuple) -> float:
    """At least how far inertialization offsets can move one foot joint (m): the pelvis position
    offset, plus for each offset row that turns a joint above the foot (`rows`) its angle times the
    joint's chain length down to the foot (`reaches`: a rotation by a about a joint moves a point d
    away by at most d * a, and a chain's length bounds the distance across it). Within the plants'
    tolerance it leaves sp.shown_plants nothing to change. On floats (offset_rot may be given as
    their nested list): a handful of rows."""
    r = offset_rot.tolist() if isinstance(offset_rot, np.ndarray) else offset_rot
    return math.hypot(*np.ravel(offset_pos).tolist()) + sum(
        d * math.hypot(*r[k]) for k, d in zip(rows, reaches, strict=True))


def stance(lead: int, g: float, lead_lifts: bool, lift: float = 0.5) -> np.ndarray:
    """(2,) bool: which feet the mocap has on the ground at generic time g of a cycle, `lift`
    being the generic time of k_1 (the lift-off).

    Walk cycles (k_1 = the trailing foot's lift-off): the lead foot stands all cycle, the
    trailing foot until k_1. Run cycles (`lead_lifts`: k_1 = the lead's own lift-off): the lead
    foot until k_1, the trailing foot not at all (flight, then it lands at g = 1)."""
    out = np.zeros(2, dtype=bool)
    if lead_lifts:
        out[lead] = g < lift
    else:
        out[lead] = True
        out[1 - lead] = g < lift
    return out


# -------------------------------------------------------------------------------------------------
# The motion library of a character


@dataclass(frozen=True, eq=False)
class BlendSpace:
    """The examples of one gait, per lead, with their fitted eq. (6) bases.

    examples: (left-leading, right-leading) blend.Examples;  bases: their CardinalBasis
    dims:     1 (speed) or 2 (speed, turn rate: the set has turning clips)
    lead_lifts: k_1 is the lead foot's own lift-off (a run) rather than the trailing foot's
    """

    gait: str
    examples: tuple[blend.Examples, blend.Examples]
    bases: tuple[blend.CardinalBasis, blend.CardinalBasis]
    dims: int
    lead_lifts: bool

    def query(self, lead: int, speed: float, turn: float) -> tuple[np.ndarray, np.ndarray]:
        """(weights (N,), projected parameters) of the examples of `lead` for speed and turn rate."""
        b = self.bases[lead]
        p = np.array([speed, turn][: b.dims], dtype=float)
        return blend.blend_weights(b, p)

    def candidates(self, lead: int, turn: float, candidates: int = 17) -> tuple[np.ndarray, np.ndarray]:
        """(scaled parameters (C, D), clamped eq. (6) weights (C, N)) of the blends of `lead` at turn
        rate `turn` (rad/s) that the step-length query and the speed bound choose from: `candidates`
        points evenly over the hull's speed extent at that turn rate (`blend.project_to_hull`:
        the turn rate clamped to the examples' range, then the speed to the hull there). One
        compiled call where numba is installed (kernels.blend_candidates; the NumPy reference is
        `candidates_numpy`, tests/motion/test_kernels.py checks both agree)."""
        if kernels.AVAILABLE:
            return self._compiled_candidates(lead, turn, candidates)[:2]
        return self.candidates_numpy(lead, turn, candidates)

    def candidates_numpy(self, lead: int, turn: float, candidates: int = 17) -> tuple[np.ndarray, np.ndarray]:
        """`candidates` in NumPy: blend.project_to_hull of the speed extent's ends, eq. (6)
        (blend.eq6_weights) at the points between, blend.clamp_weights."""
        b = self.bases[lead]
        lo = blend.project_to_hull(b, np.array([b.lo[0], turn / b.scale[-1]][: b.dims]))
        hi = blend.project_to_hull(b, np.array([b.hi[0], turn / b.scale[-1]][: b.dims]))
        p = lo + _grid(candidates)[:, None] * (hi - lo)
        return p, blend.clamp_weights(blend.eq6_weights(b, p))

    def _compiled_candidates(self, lead: int, turn: float, candidates: int
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """kernels.blend_candidates for `lead`: (parameters (C, D), weights (C, N), step lengths
        w . length (C,), step times w . duration (C,))."""
        turn_scale, *static = _kernel_args(self, lead)
        return kernels.blend_candidates(float(turn) / turn_scale, _grid(candidates), *static)

    def candidate_steps(self, turn: float, candidates: int = 17) -> tuple[np.ndarray, np.ndarray]:
        """(step lengths L(w) = w . length (2, C) m, step times D(w) = w . duration (2, C) s) of the
        `candidates` blends of each lead at turn rate `turn` (rad/s): what the character can step at
        that turn rate (independent of the user's cadence, so it can be remembered per turn rate)."""
        if kernels.AVAILABLE:
            left = self._compiled_candidates(0, turn, candidates)
            right = self._compiled_candidates(1, turn, candidates)
            return np.stack((left[2], right[2])), np.stack((left[3], right[3]))
        lengths, durations = [], []
        for lead, ex in enumerate(self.examples):
            w = self.candidates(lead, turn, candidates)[1]
            lengths.append(w @ ex.length)
            durations.append(w @ ex.duration)
        return np.stack(lengths), np.stack(durations)

    def speed_bounds(self, cadence: float, max_time_scale: float, turn: float = 0.0,
                     candidates: int = 17) -> tuple[float, float]:
        """(lo, hi) m/s the character can walk at turn rate `turn` (rad/s) in step with a user at
        `cadence` steps/s, its steps time-scaled within `max_time_scale`: `in_step_bounds` of the
        blends the step-length query chooses from at that turn rate (`candidate_steps`), so a
        target within them is one `query_step_length` can walk. A turning blend takes shorter
        steps (the default set: 0.62 m straight, 0.48-0.52 m at 0.77 rad/s), so the bound falls
        with the turn rate. (0, inf) without a cadence."""
        if not cadence > 0:
            return 0.0, float("inf")
        return in_step_bounds(*self.candidate_steps(turn, candidates), cadence, max_time_scale)

    def query_step_length(self, lead: int, length: float, turn: float, step_time: float = float("nan"),
                          max_time_scale: float | None = None, candidates: int = 17,
                          min_stride: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(weights, parameters) of the blend, at turn rate `turn`, whose step length S(w) D(w) is
        nearest `length` (m): the phase-first policy's query (stepping at the user's cadence c,
        the blend for v* / c travels at v*). Candidates span the examples' speeds at this turn rate
        (`candidates`); with the user's `step_time` (s), blends that would need a time scale
        D(w) / step_time beyond `max_time_scale` (either way; default IN_STEP_TIME_SCALE, the
        gesture's bound on the target speed, `speed_bounds`: a target it asks for is one some
        blend here can walk) are avoided, as they could not keep in step. With the stride warp
        (`min_stride` < 1: the gait is one of SpliceSettings.stride_gaits) a blend also reaches
        the lengths down to min_stride x its own, and the query takes one that reaches the step
        where it mixes turns less than the nearest blend (`step_choice`)."""
        max_time_scale = IN_STEP_TIME_SCALE if max_time_scale is None else max_time_scale
        if kernels.AVAILABLE:
            p, w, lengths, durations = self._compiled_candidates(lead, turn, candidates)
        else:
            ex = self.examples[lead]
            p, w = self.candidates_numpy(lead, turn, candidates)           # (C, D), (C, N)
            lengths, durations = w @ ex.length, w @ ex.duration
        spread = turn_spread(w, self.examples[lead].turn) if min_stride < 1.0 else None
        k = step_choice(lengths, durations, length, step_time, max_time_scale, min_stride, spread)
        return w[k], p[k] * self.bases[lead].scale


@functools.lru_cache(maxsize=8)
def _grid(candidates: int) -> np.ndarray:
    """(C,) np.linspace(0, 1, C), read-only: the candidates' places along the speed extent."""
    g = np.linspace(0.0, 1.0, candidates)
    g.setflags(write=False)
    return g


@functools.lru_cache(maxsize=16)
def _kernel_args(space: BlendSpace, lead: int) -> tuple:
    """What kernels.blend_candidates reads of one lead of a space besides the query: the turn
    rate's scale (float), the basis (blend.kernel_basis), the examples' step lengths and durations
    (N,). Static: once per space and lead (the spaces hash by identity)."""
    b, ex = space.bases[lead], space.examples[lead]
    return (float(b.scale[-1]), *blend.kernel_basis(b), np.ascontiguousarray(ex.length, dtype=float),
            np.ascontiguousarray(ex.duration, dtype=float))


def reachable_speeds(length: np.ndarray, duration: np.ndarray, cadence: float,
                     max_time_scale: float) -> tuple[float, float]:
    """(lo, hi) m/s that blends of step lengths `length` (C,) m and step times `duration` (C,) s can
    walk in step with a user at `cadence` steps/s, each time-scaled within [1 / max_time_scale,
    max_time_scale] of its own step time.

    Speed = cadence x step length: a blend whose step time can be scaled to the user's, 1 / c,
    walks at c L; the range is over those blends. If none can, each blend at the step time
    nearest the user's, L / clip(1 / c, D / max_time_scale, D max_time_scale) (the character
    then cannot keep in step, and walks what it can).
    """
    length, duration = np.asarray(length, dtype=float), np.asarray(duration, dtype=float)
    step = np.clip(1.0 / cadence, duration / max_time_scale, duration * max_time_scale)
    in_step = np.abs(np.log(duration * cadence)) <= np.log(max_time_scale) + 1e-9
    v = length / step
    v = v[in_step] if np.any(in_step) else v
    return float(v.min()), float(v.max())


def step_choice(lengths: np.ndarray, durations: np.ndarray, length: float, step_time: float,
                max_time_scale: float, min_stride: float = 1.0, spread: np.ndarray | None = None) -> int:
    """Pure: the index of the candidate blend (step lengths `lengths`, step times `durations`, (C,),
    ordered from the slow end of the speed extent to the fast) that `query_step_length` walks
    `length` (m) with: the nearest step length, each blend reaching down to `min_stride` x its own
    by the stride warp (1: its own only), plus 10 x the log time scale D(w) / `step_time` beyond
    `max_time_scale` (no penalty without a step time).

    The warp is taken only where it mixes turns less: of the blends that reach `length` alike, the
    one that mixes turns least (`spread` (C,), rad/s: `turn_spread`; within MIX_TOLERANCE of the
    least, the least warped), when that is MIX_TOLERANCE less than the nearest blend's own. The
    default set's straight steps shorter than its straight walk's are a left and a right turn
    mixed half and half (spread 0.77 rad/s), whose stance feet slide: the Kinder-Gator
    recordings' fast walks took their 0.52 m steps so, and slid 2.5x their clips' figure. The
    straight walk, its stride shortened, keeps its own; a set with slow straight walks of its own
    (Bandai) keeps those (warped to the longest stride instead, its `curve` seam read 1.08)."""
    lengths, durations = np.asarray(lengths, dtype=float), np.asarray(durations, dtype=float)
    penalty = np.zeros_like(lengths)
    if step_time > 0:
        penalty = 10.0 * np.maximum(0.0, np.abs(np.log(durations / step_time)) - np.log(max_time_scale))
    own = int(np.argmin(np.abs(lengths - length) / max(length, 1e-6) + penalty))
    if spread is None or min_stride >= 1.0:
        return own
    reached = lengths * np.clip(length / np.maximum(lengths, 1e-9), min_stride, 1.0)
    score = np.abs(reached - length) / max(length, 1e-6) + penalty
    best = score <= score.min() + 1e-9
    mixed = np.where(best, np.asarray(spread, dtype=float), np.inf)
    if not mixed.min() < float(spread[own]) - MIX_TOLERANCE:
        return own                  # the warp mixes turns no less: the blend's own step, unwarped
    return int(np.argmax(best & (mixed <= mixed.min() + MIX_TOLERANCE)))


# rad/s of turn spread (`turn_spread`) within which step_choice's blends count as mixing turns alike
MIX_TOLERANCE = 0.05


def turn_spread(weights: np.ndarray, turns: np.ndarray) -> np.ndarray:
    """Pure: (C,) how far blends `weights` (C, N) mix examples that turn differently (rad/s): the
    weighted mean distance of the examples' turn rates `turns` (N,) from the blend's own."""
    w, turns = np.asarray(weights, dtype=float), np.asarray(turns, dtype=float)
    own = w @ turns
    return np.sum(w * np.abs(turns[None, :] - own[:, None]), axis=-1)


def in_step_bounds(lengths: np.ndarray, durations: np.ndarray, cadence: float,
                   max_time_scale: float) -> tuple[float, float]:
    """(lo, hi) m/s both leads can walk in step with a user at `cadence` steps/s, from each lead's
    blends' step lengths `lengths` (2, C) m and step times `durations` (2, C) s (`reachable_speeds`
    per lead). Cycles alternate leads, so a speed only one lead's blends reach is not walked in
    step: the larger of the leads' lows, the smaller of their highs (Bandai's left-leading walks
    reach 0.8 m steps at 1.6 steps/s, the right-leading only 0.68 m).
    One compiled call where numba is installed (kernels.in_step_bounds: asked again at every new
    turn node and cadence, about every other tick, ~15 us in NumPy), else `in_step_bounds_numpy`."""
    if kernels.AVAILABLE:
        lo, hi = kernels.in_step_bounds(np.asarray(lengths, dtype=float), np.asarray(durations, dtype=float),
                                        float(cadence), float(max_time_scale))
        return float(lo), float(hi)
    return in_step_bounds_numpy(lengths, durations, cadence, max_time_scale)


def in_step_bounds_numpy(lengths: np.ndarray, durations: np.ndarray, cadence: float,
                         max_time_scale: float) -> tuple[float, float]:
    """`in_step_bounds` in NumPy (the kernel's reference)."""
    # reachable_speeds of every lead in one pass over the (2, C) arrays (the same element-wise
    # operations; a masked min / max is the min / max of the selected elements): ~1/2 the calls
    length, duration = np.asarray(lengths, dtype=float), np.asarray(durations, dtype=float)
    step = np.clip(1.0 / cadence, duration / max_time_scale, duration * max_time_scale)
    in_step = np.abs(np.log(duration * cadence)) <= np.log(max_time_scale) + 1e-9
    v = length / step
    chosen = in_step | ~in_step.any(axis=-1, keepdims=True)      # no blend in step: all of them
    lows = np.where(chosen, v, np.inf).min(axis=-1).tolist()
    hi = min(np.where(chosen, v, -np.inf).max(axis=-1).tolist())
    return min(max(lows), hi), hi


@dataclass(frozen=True, eq=False)
class MotionLibrary:
    """A character's blend spaces by gait ("walk", "run"), and what the splice needs with them.

    joints: (Jl,) the lower-body joints the blends pose (root excluded)
    reference_speed, landing_speed: the examples' own 99th-percentile angular speeds of those
    joints and (last) the pelvis, over all their frames and near their landings (rad/s): the
    continuity references of SPEC §4, pooled over the gaits
    gait_reference: the 99th-percentile reference of each gait's own examples (`reference`)
    """

    spaces: dict[str, BlendSpace] = field(default_factory=dict)
    joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    reference_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))   # (Jl + 1,) rad/s, 99th pct
    landing_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))     # the same at landings
    gait_reference: dict[str, np.ndarray] = field(default_factory=dict)         # reference_speed per gait

    def reference(self, gait: str) -> np.ndarray:
        """(Jl + 1,) the 99th-percentile reference of `gait`'s own examples, else the pooled one: a
        run's knees turn up to 1.3x faster than any walk's, and the default set's pooled reference
        is the run's (a walk's own 99th percentile is 0.49-1.0 of it), so it would excuse a walk's
        spikes."""
        return self.gait_reference.get(gait, self.reference_speed)

    def space(self, gait: str) -> BlendSpace | None:
        """The space of `gait`, else the walk's (time-scaled), else any."""
        return self.spaces.get(gait) or self.spaces.get("walk") or next(iter(self.spaces.values()), None)


def cycle_gait(cycle) -> str:
    """'run' if a cycle's k_1 is the lead foot's own lift-off (no double support: a flight), else
    'walk', whatever its speed: a blend space's key times must mean the same in all its examples
    (k_1 a walk's trailing toe-off, a run's lead lift-off), and a slow jog's flight is a run's. A
    2 m/s bar filed Bandai's exhausted jogs (48 cycles, 1.2-2 m/s, with flights) among the walks."""
    return "run" if cycle.key_events[1].startswith(cycle.lead) else "walk"


def select_cycles(cycles: list, scale: np.ndarray, min_separation: float = 0.25,
                  max_examples: int = 12, max_deviation: float = 0.15) -> list:
    """Example cycles for one blend space: the steady steps of each file (speed within
    max_deviation of the file's median: no starting or stopping steps), most typical first,
    skipping any closer than min_separation (in scaled parameter units) to one already taken."""
    by_file: dict[str, list] = {}
    for c in cycles:
        by_file.setdefault(c.file, []).append(c)
    pool = []
    for cs in by_file.values():
        med = np.median([c.speed_mps for c in cs])
        mturn = np.median([c.turn_rate for c in cs])
        for c in cs:
            if abs(c.speed_mps - med) <= max_deviation * max(med, 1e-6):
                dev = np.hypot((c.speed_mps - med) / scale[0], (c.turn_rate - mturn) / scale[-1])
                pool.append((dev, c))
    pool.sort(key=lambda x: x[0])
    chosen: list = []
    for _, c in pool:
        p = np.array([c.speed_mps, c.turn_rate][: len(scale)]) / scale
        if all(np.linalg.norm(p - q) >= min_separation for q, _ in chosen):
            chosen.append((p, c))
        if len(chosen) >= max_examples:
            break
    return [c for _, c in chosen]


def build_space(cycles: list, gait: str, joints: np.ndarray, hips: tuple[int, int], pelvis: int,
                adapt: Callable[[Clip], Clip] | None = None, turn_threshold: float = 0.3,
                min_separation: float = 0.25, max_examples: int = 12,
                feet: tuple[int, int] | None = None, sole_height: np.ndarray | None = None) -> BlendSpace | None:
    """A BlendSpace from the cycles of one gait (both leads), or None when a lead has none.

    The turn rate becomes a second parameter when some example turns faster than turn_threshold
    (rad/s). Axes are scaled by their spread (at least 0.1 m/s and 0.3 rad/s)."""
    leads = [[c for c in cycles if c.lead == name] for name in blend.LEADS]
    if not all(leads):
        return None
    turns = np.array([c.turn_rate for c in cycles])
    speeds = np.array([c.speed_mps for c in cycles])
    dims = 2 if np.max(np.abs(turns)) > turn_threshold else 1
    scale = np.array([max(float(np.std(speeds)), 0.1), max(float(np.std(turns)), 0.3)])[:dims]
    examples, bases = [], []
    for k, cs in enumerate(leads):
        chosen = select_cycles(cs, scale, min_separation, max_examples)
        ex = blend.tabulate(chosen, k, joints, hips, pelvis, adapt, feet, sole_height)
        params = np.stack([ex.speed, ex.turn], axis=1)[:, :dims]
        examples.append(ex)
        bases.append(blend.fit_cardinal(params, scale))
    lead_lifts = all(c.key_events[1].startswith(c.lead) for c in cycles)
    return BlendSpace(gait, (examples[0], examples[1]), (bases[0], bases[1]), dims, lead_lifts)


def reference_angular_speed(spaces: dict[str, BlendSpace], joints: np.ndarray, fps: float = 30.0,
                            percentile: float = 99.0, near_landings: bool = False) -> np.ndarray:
    """(Jl + 1,) the examples' own `percentile` angular speed of each lower-body joint (and, last,
    the pelvis rotation relative to its heading frame), rad/s: the continuity reference.

    near_landings: only over the frames within 1.5 frames of the examples' landings (k_0, k_2),
    where cycles meet (a heel strike is the fastest moment of an ankle: the clips' own speed
    there is the fair reference for a seam)."""
    from game.motion import metrics

    speeds = []
    for sp in spaces.values():
        for ex in sp.examples:
            for i in range(len(ex)):
                rows = int(ex.rows[i])
                q = np.concatenate([ex.rotations[i, :rows], ex.pelvis_rot[i, :rows][:, None]], axis=1)
                w = metrics.angular_speeds(q, 1.0 / fps)
                if near_landings:
                    f = np.arange(rows)
                    near = np.min(np.abs(f[:, None] - ex.keys[i, [0, -1]][None, :]), axis=1) <= 1.5
                    w = w[near & (f > 0)]
                else:
                    w = w[1:]
                speeds.append(w)
    if not speeds:
        return np.zeros(len(joints) + 1)
    return np.percentile(np.concatenate(speeds, axis=0), percentile, axis=0)


@functools.lru_cache(maxsize=8)
def continuity_references(lib: MotionLibrary, fps: float = 30.0
                          ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per gait space of a library, its examples' own (99th percentile, 99th percentile near their
    landings, largest) angular speeds (Jl + 1,) (rad/s): the bounds of
    game.motion.metrics.splice_continuity_ratio (remembered per library: it hashes by identity)."""
    return {g: (lib.reference(g),
                reference_angular_speed({g: sp}, lib.joints, fps, near_landings=True),
                reference_angular_speed({g: sp}, lib.joints, fps, 100.0))
            for g, sp in lib.spaces.items()}


def build_library(cycles: list, joints: np.ndarray, hips: tuple[int, int], pelvis: int,
                  adapt: Callable[[Clip], Clip] | None = None, **kw) -> MotionLibrary:
    """Blend spaces for every gait the cycles contain (`cycle_gait`)."""
    spaces = {}
    for gait in ("walk", "run"):
        sp = build_space([c for c in cycles if cycle_gait(c) == gait], gait, joints, hips, pelvis, adapt, **kw)
        if sp is not None:
            spaces[gait] = sp
    fps = float(np.median([c.fps for c in cycles])) if cycles else 30.0
    return MotionLibrary(spaces, np.asarray(joints, dtype=int), reference_angular_speed(spaces, joints, fps),
                         reference_angular_speed(spaces, joints, fps, near_landings=True),
                         {g: reference_angular_speed({g: sp}, joints, fps) for g, sp in spaces.items()})


@functools.lru_cache(maxsize=8)
def library_for(spec) -> MotionLibrary:
    """The MotionLibrary of a game.character.CharacterSpec (built once per spec: its clips are
    preprocessed by game.motion.cycles, cached on disk, then tabulated)."""
    from game.motion.cycles import find_feet, load_clip_set

    if not spec.clips:
        return MotionLibrary()
    cycles = load_clip_set(list(spec.clips))
    feet = find_feet(spec.skeleton)
    joints = np.flatnonzero(spec.lower_body)
    joints = joints[joints != 0]
    adapt = getattr(spec, "clip_adapter", None)
    lib = build_library(cycles, joints, feet.hip, 0, adapt, feet=feet.ankle, sole_height=spec.sole_height)
    log.info("motion library of %s: %s", spec.name,
             ", ".join(f"{g}: {len(s.examples[0])}+{len(s.examples[1])} examples" for g, s in lib.spaces.items()))
    return lib
