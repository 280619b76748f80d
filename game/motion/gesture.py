"""Walking and running in place from foot contacts (paper §3.2.2, SPEC §3.4): pure functions.

Glossary:
    t_l, t_r   start times of the latest left / right contact runs (landings)
    T          the paper's alternation window: walking when |t_l - t_r| < T (2.0 s)
    swing      one foot's time off the ground, from its lift-off to its landing
    step       a swing that passed the step checks (`step_check`)
    D, Δt      foot travel over the last step and its duration: stepping speed v = D / Δt (§3.3.2)
    cadence    steps per second (both feet counted)

The recogniser (`walk_update`) is a small state machine over contact events:
    idle   -> armed:   one valid step
    armed  -> walking: by the start rule (WalkSettings.start_rule), on the evidence of the
                 alternating valid steps of the last T seconds (a strong step counts 2, a weak
                 one 1; `evidence` = 3 is needed):
                 "landing"  the paper: the other foot lands within T (alternating contact-run
                            starts), with no step checks and no evidence: the faithful baseline
                 "step"     the paper's timing with the step checks: a valid step of the other
                            foot lands and the evidence suffices (the one-step floor)
                 "lift"     default: as "step", or earlier: the other foot's lift counts 1 once
                            confirmed (up for `confirm` s with the first foot carrying the body),
                            so a strong step and a lift start it, one swing phase before "step"
                 "first"    experimental: the first lift of a foot while the other is down (no
                            step is ever checked before moving: for measuring what it would gain)
    walking -> idle:   the next landing is overdue, both feet stand still, a foot is held up, or
                       the user is lost (or the sensor frozen).
Continuous recognition (the paper's future work): once walking, every valid landing keeps it
going; a bad step does not stop it (only the stop rules do), so navigation does not stutter.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence  # noqa: TC003
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from game.motion import kernels
from game.motion import verifier as vf

LEFT, RIGHT = 0, 1
FOOT_NAMES = ("left", "right")
START_RULES = ("verified", "lift", "step", "landing", "first")
# the lift DPs a verifier may be fitted at (s up, carried): two and three frames at 30 Hz. Not one:
# a start a frame after the lift-off leaves the splice's step sync a frame more to guess (its first
# landing came 4.5 frames before the user's, and a 15 Hz sensor has shown the lift once)
CONFIRM_GRID = (2.0 / 30.0, 3.0 / 30.0)
DEFAULT_VERIFIER = "default"      # the shipped verifier (game.paths.VERIFIER)
NO_VERIFIER = "off"               # decision points measured, never acted on (for fitting)


@dataclass(frozen=True)
class WalkSettings:
    """Tunables of walking-in-place recognition (docs/gestures.md gives the measurements).

    T:              the paper's window between alternate landings (s)
    start_rule:     "verified" (default: the fitted verifier at decision points, game.motion.verifier),
                    "lift", "step" (the hand rules before it), "landing" (the paper) or "first"
                    (module docstring)
    verifier:       "verified" rule: "default" (the shipped verifier), a path to a verifier file, or
                    "off" (decision points measured for fitting, never started on)
    min_swing, max_swing: a step's foot-off time must lie in this range (s); on the Kinder-Gator
                    walks 95% of the swings take at most 0.57 s
    min_support:    fraction of a swing during which the other foot must carry the body (both
                    feet off the ground for most of it is a jump)
    max_twist:      the pelvis must not turn more than this from its recent average heading during
                    the swing (rad): hip twists swing it 30-72°, in-place stepping at most ~21°
    twist_halflife: the averaging of the pelvis heading (s)
    max_tilt:       the trunk must not lean more than this from the vertical during the swing
                    (rad): bows and toe touches lean 35-90°, stepping in place at most 18°
    max_reach:      the foot must stay within this distance of where it lifted, in the ground
                    plane, all through the swing (m): Kinect ankle jitter moves in-place steps by
                    up to 0.36 m (children); a lunge or a step away relocates the foot by a step
                    length (0.45-0.8 m) and a kick throws it 0.5-0.7 m forward
    strong_lift, strong_height, strong_flex: a step is strong (a clear lift) when its sole rose by
                    strong_height, or its knee lift reached strong_lift with the knee flexed (the
                    foot swung at least strong_flex further behind the knee than at lift-off): a
                    kick's approach step swings the straight leg forward by as much (m)
    evidence:       "lift" rule: evidence needed to start (module docstring)
    confirm:        "lift" and "first" rules: the lift that starts walking counts once the foot has
                    been up this long (s) with the other foot carrying the body (not in flight):
                    the asymmetric take-off of a jump or a jumping jack is not a step
    start_support:  the step whose landing starts walking ("step", "lift") must have been carried by
                    the other foot for this fraction of its swing: walking in place has no flight,
                    and a one-legged take-off before a jump (support 0.86 measured) is not a step
    overdue_factor, overdue_min, overdue_max: stop when no valid landing for factor x period,
                    bounded (s): 2.5 tolerates one missed or rejected step (continuous recognition:
                    on the Kinder-Gator walks 1.6 restarted the walk 5 times, 2.5 three times, with
                    no new false start); standing still and a held foot stop it sooner
    stand_factor, stand_min: stop when both feet stay down longer than factor x period (>= min) (s)
    stand_fence:    instead, once fence_supports double supports of this bout of stepping are known
                    (a pause of T or more starts a new bout): stop when both feet stay down beyond
                    the upper fence of the user's own double supports (Tukey's: q3 + 1.5 IQR of the
                    last `history` + 2, the IQR at least the two frames a measured duration may be
                    off by), within [stand_floor, stand_min], braking from their third quartile; a
                    user who steps briskly is seen to stop sooner than one whose feet linger
    fence_supports: how many double supports the fence needs (>= 2): two, those of the steps that
                    started a walk, are the user's rhythm by the time it starts; three kept a walk
                    that stopped after its first steps going for the period's 0.45 s or more
                    (docs/recogniser.md, "The first steps' own rhythm")
    stand_floor:    the shortest standing deadline (s): a double support shorter than this is within a
                    frame or two of the contact detector's own timing
    brake_after:    both feet down this long (s) starts braking: the target speed falls linearly to
                    zero at the "standing" stop, so the character does not drift on at full speed
                    (while walking in place both feet are down together for 0.07 s at the median and
                    at most 0.27 s in 95% of the double supports measured on the Kinder-Gator walks)
    lost_stop:      stop when tracking has been lost (or the sensor frozen) this long (s)
    history:        landings kept for the cadence estimate
    """

    T: float = 2.0
    start_rule: str = "verified"
    verifier: str = DEFAULT_VERIFIER
    min_swing: float = 0.12
    max_swing: float = 0.75
    min_support: float = 0.3
    max_twist: float = float(np.radians(35.0))
    twist_halflife: float = 2.0
    max_tilt: float = float(np.radians(30.0))
    max_reach: float = 0.4
    strong_lift: float = 0.08
    strong_height: float = 0.025
    strong_flex: float = 0.03
    evidence: float = 3.0
    confirm: float = 0.1
    start_support: float = 0.95
    overdue_factor: float = 2.5
    overdue_min: float = 0.7
    overdue_max: float = 2.0
    stand_factor: float = 0.9
    stand_min: float = 0.45
    stand_fence: bool = True
    fence_supports: int = 2
    stand_floor: float = 0.1
    brake_after: float = 0.25
    lost_stop: float = 0.25
    history: int = 6

    def __post_init__(self) -> None:
        if self.start_rule not in START_RULES:
            raise ValueError(f"start_rule must be one of {', '.join(START_RULES)}, not {self.start_rule!r}")
        if self.fence_supports < 2:
            raise ValueError(f"fence_supports must be at least 2 (one has no spread), not {self.fence_supports}")


@dataclass(frozen=True, eq=False)
class Footwork:
    """What the walking recogniser sees of one sensor frame (from the Contact component and the pose).

    t:          time (s)
    in_contact, landed, lifted: (2,) bool (ContactSystem)
    lift:       (2,) lift cue: knee lift ℓ (adaptive contacts) or sole height (faithful) (m)
    height:     (2,) sole heights (m)
    feet:       (2, 3) foot positions in character space (m)
    travel:     (2,) distance each foot moved since the last frame (m)
    flexion:    (2,) how far each foot hangs behind its knee (m) (contact.knee_flexion)
    flight:     both feet off the ground
    yaw:        pelvis heading (rad)
    tilt:       trunk tilt from the vertical (rad)
    lost_for:   seconds since the user was last seen (or the sensor last moved)
    trusted:    False for a frame ContactSystem held (the legs' labels swapped)
    knee:       (2,) knee travel k (Contact.knee) (m)
    root:       (3,) the puppet's root (character space) (m)
    facing:     (3,) the pelvis' horizontal facing
    angles:     (2, 3) hip flexion, hip abduction, knee flexion per leg, sensor skeleton (rad)
                (verifier.body_angles)
    pitch:      the trunk's pitch on the sensor skeleton (rad)
    """

    t: float
    in_contact: np.ndarray
    landed: np.ndarray
    lifted: np.ndarray
    lift: np.ndarray
    height: np.ndarray
    feet: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    travel: np.ndarray = field(default_factory=lambda: np.zeros(2))
    flexion: np.ndarray = field(default_factory=lambda: np.zeros(2))
    flight: bool = False
    yaw: float = 0.0
    tilt: float = 0.0
    lost_for: float = 0.0
    trusted: bool = True
    knee: np.ndarray = field(default_factory=lambda: np.zeros(2))
    root: np.ndarray = field(default_factory=lambda: np.zeros(3))
    facing: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    angles: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    pitch: float = 0.0


def footwork_of(**fields: object) -> Footwork:
    """Footwork(**fields) of every field, by filling the instance dict: the object the frozen
    __init__ would build (Footwork has no __post_init__ and no init=False fields; tested), made
    once per tick by the walking system without __init__'s setattr per field (~2.2 -> ~0.5 us)."""
    obs = object.__new__(Footwork)
    obs.__dict__.update(fields)
    return obs


def _zeros2() -> np.ndarray:
    return np.zeros(2)


@dataclass(frozen=True, eq=False)
class Swings:
    """What each foot's current (or last) swing has done so far: arrays over the two feet."""

    frames: np.ndarray = field(default_factory=_zeros2)     # frames off the ground
    support: np.ndarray = field(default_factory=_zeros2)    # of which the other foot carried the body
    peak: np.ndarray = field(default_factory=_zeros2)       # max lift cue (m)
    height: np.ndarray = field(default_factory=_zeros2)     # max sole height (m)
    twist: np.ndarray = field(default_factory=_zeros2)      # max |pelvis yaw - its average| (rad)
    tilt: np.ndarray = field(default_factory=_zeros2)       # max trunk tilt (rad)
    travel: np.ndarray = field(default_factory=_zeros2)     # foot path length D (m)
    flex0: np.ndarray = field(default_factory=_zeros2)      # knee flexion at lift-off (m)
    flex: np.ndarray = field(default_factory=_zeros2)       # max knee flexion beyond flex0 (m)
    reach: np.ndarray = field(default_factory=_zeros2)      # max horizontal distance from `start` (m)
    start: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))   # foot position at lift-off
    carried_since: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))   # up, other foot down
    held: np.ndarray = field(default_factory=_zeros2)       # frames ContactSystem held (legs swapped)


@dataclass(frozen=True)
class Step:
    """One finished swing: foot, landing time, duration (s) and its measures."""

    foot: int
    t: float
    duration: float
    support: float
    peak: float
    height: float
    twist: float
    tilt: float
    reach: float
    travel: float
    flex: float
    held: int = 0


@dataclass(frozen=True, eq=False)
class WalkState:
    """What the walking-in-place recogniser remembers (replaced every frame)."""

    phase: str = "idle"                 # idle | armed | walking
    armed_foot: int = -1                # the foot of the valid step that armed it
    armed_t: float = np.nan             # its landing time
    lift_t: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))     # last lift-off of each foot
    land_t: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))     # last landing (any)
    swings: Swings = field(default_factory=Swings)
    landings: tuple = ()                # ((t, foot), ...) valid landings, newest last
    lifts: tuple = ()                   # ((t, foot), ...) lift-offs, newest last (cadence before landings)
    chain: tuple = ()                   # ((t_land, foot, weight), ...) alternating valid steps of the last T s
    both_down_since: float = np.nan
    supports: tuple = ()                # recent double-support times (s): both feet down, then a lift
    started_t: float = np.nan
    last_step: Step | None = None
    t: float = np.nan
    yaw_avg: float = np.nan
    event: str = ""                     # "start", "stop:<reason>", "step" this frame, or ""
    # the "verified" rule (game.motion.verifier):
    cues: vf.SwingCues = field(default_factory=vf.SwingCues)
    swing_vec: tuple = (None, None)     # per foot: (landing t, lift-off t, SWING_NAMES vector) of its last swing
    turns: tuple = ()                   # ((t, foot), ...) every landing of the last T s (the DPs' chain)
    fired: np.ndarray = field(default_factory=lambda: np.zeros((2, len(CONFIRM_GRID)), dtype=bool))
    dps: tuple = ()                     # this frame's decision points: ((kind, confirm, vector, p), ...)


# --------------------------------------------------------------------------------------------
# Pieces


def paper_alternation(t_left: float, t_right: float, T: float) -> bool:
    """§3.2.2: walking in place when the latest left and right run starts differ by less than T."""
    return bool(math.isfinite(t_left) and math.isfinite(t_right) and abs(t_left - t_right) < T)


def heading_deviation(yaw_avg: float, yaw: float, dt: float, halflife: float) -> tuple[float, float]:
    """The pelvis heading's deviation from its running average, and the new average (rad)."""
    if not math.isfinite(yaw_avg):
        return 0.0, float(yaw)
    dev = float((yaw - yaw_avg + math.pi) % (2 * math.pi) - math.pi)
    return dev, float(yaw_avg + dev * (1.0 - 2.0 ** (-dt / max(halflife, 1e-6))))


def pose_cues(q: list[float], knees: tuple, feet: tuple, root: list[float], top: list[float]
              ) -> tuple[float, tuple[float, float], float]:
    """The pelvis heading, each foot's knee flexion and the trunk tilt of one pose, on floats (per
    tick; the NumPy forms cost ~9 us on two feet): quat.yaw of the pelvis rotation q (w, x, y, z),
    contact.knee_flexion of the (left, right) knee and foot positions, contact.trunk_tilt from the
    root to the spine top. Yaw and tilt bit for bit; the flexion within rounding (the NumPy form's
    matrix product may fuse its multiply-adds)."""
    w, x, y, z = q
    fx, fz = 2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y)     # the pelvis' +Z, on the ground
    n = max(math.hypot(fx, fz), 1e-9)
    ux, uz = fx / n, fz / n
    (kl, kr), (fl, fr) = knees, feet
    flexion = ((kl[0] - fl[0]) * ux + (kl[2] - fl[2]) * uz, (kr[0] - fr[0]) * ux + (kr[2] - fr[2]) * uz)
    vx, vy, vz = top[0] - root[0], top[1] - root[1], top[2] - root[2]
    r = math.sqrt(vx * vx + vy * vy + vz * vz)
    tilt = math.acos(min(max(vy / r, -1.0), 1.0)) if r > 1e-9 else 0.0
    return math.atan2(fx, fz), flexion, tilt


_SWING_FIELDS = ("frames", "support", "peak", "height", "twist", "tilt", "travel", "flex0", "flex", "reach",
                 "carried_since", "held")


def swing_update(sw: Swings, obs: Footwork, twist: float) -> Swings:
    """Accumulate this frame into each foot's swing; a foot that lifts this frame starts a new one.

    twist: |the pelvis heading's deviation from its average| this frame (rad). A frame that
    ContactSystem held (`obs.trusted` False: the tracker swapped the legs) still counts as time
    in the swing, but its measures (lift, height, flexion, reach, tilt, twist, travel) are not
    taken: a swapped leg is not evidence of a lift.
    One compiled call where numba is installed (kernels.swing_update), else `swing_update_numpy`.
    """
    if not kernels.AVAILABLE:
        return swing_update_numpy(sw, obs, twist)
    stack = sw.__dict__.get("_stack")       # set by `_swings_from_stack`: the kernel's last output
    if stack is None:
        stack = np.array([getattr(sw, f) for f in _SWING_FIELDS], dtype=float)
    asarray = np.asarray
    m, start = kernels.swing_update(
        stack, asarray(sw.start, dtype=float), asarray(obs.lifted, dtype=bool), asarray(obs.in_contact, dtype=bool),
        asarray(obs.landed, dtype=bool), asarray(obs.lift, dtype=float), asarray(obs.height, dtype=float),
        asarray(obs.feet, dtype=float), asarray(obs.travel, dtype=float), asarray(obs.flexion, dtype=float),
        bool(obs.flight), bool(obs.trusted), float(obs.t), float(obs.tilt), float(twist))
    return _swings_from_stack(m, start)


def _swings_from_stack(m: np.ndarray, start: np.ndarray) -> Swings:
    """Swings whose measures are the rows of the kernel's (12, 2) output `m` (in _SWING_FIELDS order).

    The stack itself is kept on the object (an attribute, not a field), so the next frame hands it
    back to the kernel as is instead of stacking twelve arrays again (~5 us a frame). The kernel
    only reads it, and the rows are views of it, so the two cannot disagree; a Swings built any
    other way (the constructor, `dataclasses.replace`) has no stack and is stacked afresh.
    """
    sw = object.__new__(Swings)             # (Swings' own __init__ would only set the same 13 fields)
    sw.__dict__.update(zip(_SWING_FIELDS, m, strict=True), start=start, _stack=m)
    return sw


def swing_update_numpy(sw: Swings, obs: Footwork, twist: float) -> Swings:
    """`swing_update` in NumPy (the kernel's reference)."""
    new = np.asarray(obs.lifted, dtype=bool)
    down = np.asarray(obs.in_contact, dtype=bool)
    up = ~down
    carried = down[::-1] & (not obs.flight)
    seen = up & obs.trusted                      # frames whose measures count
    counting = (up | np.asarray(obs.landed, dtype=bool)) & obs.trusted

    flexion = np.asarray(obs.flexion, dtype=float)
    flex0 = np.where(new, flexion, sw.flex0)
    feet = np.asarray(obs.feet, dtype=float)
    away = feet - sw.start
    reach = np.hypot(away[:, 0], away[:, 2])

    # each group of measures in one pass over a (k, 2) stack (per-call cost dominates on two feet):
    # the four running maxima (lift cue, sole height, twist, tilt): a new swing starts from this
    # frame's value (0 if the frame is held), an ongoing one keeps its maximum
    value = np.array([obs.lift, obs.height, (twist, twist), (obs.tilt, obs.tilt)], dtype=float)
    old = np.array([sw.peak, sw.height, sw.twist, sw.tilt])
    peaks = np.where(new, value if obs.trusted else 0.0, np.maximum(old, np.where(seen, value, 0.0)))
    # the running sums a new swing restarts: frames up, of which carried, path length D, held frames
    sums = np.where(new, 0.0, np.array([sw.frames, sw.support, sw.travel, sw.held])) + np.array(
        [up, up & carried, np.where(counting, obs.travel, 0.0), up & (not obs.trusted)], dtype=float)
    # the maxima a new swing restarts from 0: reach from the lift-off spot, knee flexion beyond flex0
    far = np.where(new, 0.0, np.maximum(np.array([sw.reach, sw.flex]),
                                         np.where([counting, seen], [reach, flexion - flex0], 0.0)))
    return Swings(
        frames=sums[0], support=sums[1], travel=sums[2], held=sums[3],
        peak=peaks[0], height=peaks[1], twist=peaks[2], tilt=peaks[3],
        flex0=flex0, reach=far[0], flex=far[1],
        start=np.where(new[:, None], feet, sw.start),
        carried_since=np.where(up & carried, np.where(np.isnan(sw.carried_since), obs.t, sw.carried_since),
                               np.nan),
    )


def finish_step(sw: Swings, foot: int, t: float, lift_t: float) -> Step:
    """The measures of foot's swing that ends with a landing at time t (the swing already holds
    the landing frame: swing_update counts it)."""
    return Step(foot=foot, t=t, duration=t - lift_t, support=float(sw.support[foot] / max(sw.frames[foot], 1.0)),
                peak=float(sw.peak[foot]), height=float(sw.height[foot]),
                twist=float(sw.twist[foot]), tilt=float(sw.tilt[foot]), reach=float(sw.reach[foot]),
                travel=float(sw.travel[foot]), flex=float(sw.flex[foot]), held=int(sw.held[foot]))


def step_check(step: Step, settings: WalkSettings) -> str:
    """Why a swing is not an in-place step ("" if it is one).

    "short"/"long": foot-off time outside [min_swing, max_swing]; "jump": the other foot did not
    carry the body for min_support of it; "twist": the pelvis turned; "tilt": the trunk leaned (a
    bow); "reach": the foot went far from where it lifted (a lunge, a step away, a kick).
    """
    s = settings
    if step.duration < s.min_swing:
        return "short"
    if step.duration > s.max_swing:
        return "long"
    if step.support < s.min_support:
        return "jump"
    if step.twist > s.max_twist:
        return "twist"
    if step.tilt > s.max_tilt:
        return "tilt"
    if step.reach > s.max_reach:
        return "reach"
    return ""


def step_weight(step: Step, settings: WalkSettings) -> float:
    """Evidence of one valid step toward starting: 2 when strong (a clear lift of the foot: the sole
    rose, or the knee rose with the knee flexed), else 1. A swing during which the tracker swapped
    the legs is never strong: the frames around a swap (the jitter filter's transition) are not
    crossed yet but already show the other leg's height."""
    s = settings
    strong = step.held == 0 and (step.height >= s.strong_height
                                 or (step.peak >= s.strong_lift and step.flex >= s.strong_flex))
    return 2.0 if strong else 1.0


def extend_chain(chain: tuple, step: Step, weight: float, T: float) -> tuple:
    """The alternating chain of valid steps of the last T seconds, with `step` appended.

    A step of the same foot as the chain's last one starts a new chain: evidence of walking is
    alternation, and one leg lifted twice (a leg lift, a kick's wind-up) is not.
    """
    chain = tuple(c for c in chain if step.t - c[0] < T)
    if chain and chain[-1][1] == step.foot:
        chain = ()
    return (*chain, (step.t, step.foot, weight))


def lift_confirmed(sw: Swings, foot: int, t: float, settings: WalkSettings) -> bool:
    """The foot has been up for at least `confirm` seconds while the other foot carried the body
    (no flight): the beginning of a step, not the take-off of a jump."""
    since = sw.carried_since[foot]
    return bool(math.isfinite(since) and t - since >= settings.confirm - 1e-9)


# a gap this far (a factor either way) from the median is a missed or an extra event, not a step
PERIOD_BAND = 1.12


@lru_cache(maxsize=64)
def step_period(landings: tuple, band: float = PERIOD_BAND) -> float:
    """The time between consecutive events of opposite feet (s): the mean of those gaps within
    `band` (a factor either way) of their median, NaN if there are none.

    landings: ((t, foot), ...) oldest first (landings, or lift-offs before two landings exist).
    The median alone rejects a missed or an extra event but, as events come on sensor frames,
    is itself a whole number of frames: stepping at 2.7 steps/s gives gaps of 11 and 12 frames
    at 30 Hz, and the median read 2.5 steps/s (the run's target 8% short of the pace the splice
    steps at); the mean of the gaps near it is not quantised.
    """
    gaps = [t1 - t0 for (t0, f0), (t1, f1) in zip(landings, landings[1:], strict=False) if f0 != f1]
    if not gaps:
        return float("nan")
    m = statistics.median(gaps)                 # np.median's value, 10x cheaper
    kept = [g for g in gaps if m / band <= g <= m * band] or [m]     # (m <= 0: events on one frame)
    return float(sum(kept) / len(kept))
# (remembered: a pure function of the tuple, asked three times per tick while the landings stay)


def current_period(state: WalkState, band: float = PERIOD_BAND) -> float:
    """The stepping period: from valid landings, else from lift-offs (just after a "lift" start).
    The stop rules ask with band 1, the plain median: a mean also takes in the longer steps of a
    user slowing down to stop, and the deadlines scaled by it then stopped the character 0.1 s
    later (the cadence, hence the speed, wants the mean)."""
    p = landing_period(state, band)
    return p if math.isfinite(p) else _period(state, "lifts", band)


def landing_period(state: WalkState, band: float = PERIOD_BAND) -> float:
    """step_period(state.landings, band), remembered with the state (`_period`)."""
    return _period(state, "landings", band)


def _period(state: WalkState, events: str, band: float) -> float:
    """step_period of the state's landings or lifts, remembered on the state (an attribute, not a
    field) while those tuples stay the same objects: it is asked three or four times a frame per
    character, and step_period's own cache, shared by every character, thrashed beyond ~20
    walking characters (each ~5 us again: the walking system's cost per character grew with N)."""
    memo = state.__dict__.get("_periods")
    if memo is None or memo[0] is not state.landings or memo[1] is not state.lifts:
        memo = state.__dict__["_periods"] = (state.landings, state.lifts, {})   # (frozen: no setattr)
    key = (events, band)
    out = memo[2].get(key)
    if out is None:
        out = memo[2][key] = step_period(getattr(state, events), band)
    return out


TUKEY_K = 1.5          # Tukey's outlier fence, q3 + k IQR: a standard rule, not fitted
# the spread a double support's measured length has at least: its two ends each fall on a sensor
# frame (a frame either way at 30 Hz, the one frame of a 15 Hz sensor)
SUPPORT_RESOLUTION = 2.0 / 30.0


def support_quartiles(supports: tuple, count: int = WalkSettings.fence_supports) -> tuple[float, float]:
    """(q3, upper fence q3 + 1.5 max(IQR, SUPPORT_RESOLUTION)) of a user's double-support times (s);
    NaNs for fewer than `count`."""
    if len(supports) < count:
        return float("nan"), float("nan")
    ordered = sorted(float(x) for x in supports)
    q1, q3 = percentile_linear(ordered, 0.25), percentile_linear(ordered, 0.75)
    return q3, q3 + TUKEY_K * max(q3 - q1, SUPPORT_RESOLUTION)


def percentile_linear(ordered: list[float], q: float) -> float:
    """np.percentile(x, 100 q) (its default, linear method) of the sorted floats `ordered`, in the
    same floating-point steps (numpy's virtual index n q + (1 - q) - 1 and its two-sided lerp),
    so bit for bit (tested): asked twice a frame per walking character, np.percentile cost ~15 us."""
    n = len(ordered)
    virtual = n * q + (1.0 + q * -1.0) - 1.0
    lo = min(max(math.floor(virtual), 0), n - 1)
    hi = min(lo + 1, n - 1)
    t = virtual - lo
    a, b = ordered[lo], ordered[hi]
    d = b - a
    return b - d * (1.0 - t) if t >= 0.5 else a + d * t


def standing_deadline(period: float, settings: WalkSettings, supports: tuple = ()) -> float:
    """How long both feet may stay down before walking stops ("standing") (s): beyond the fence of
    the user's own double supports (stand_fence, once three are known), else for a step period."""
    return _standing(period, settings, supports)[1]


def _standing(period: float, settings: WalkSettings, supports: tuple) -> tuple[float, float]:
    """(when braking starts, the standing deadline) (s) of both feet down."""
    if settings.stand_fence:
        q3, fence = support_quartiles(supports[-(settings.history + 2):], settings.fence_supports)
        if math.isfinite(fence):
            end = min(max(fence, settings.stand_floor), settings.stand_min)
            # braking from a measurement's spread past the user's third quartile: their own
            # longer double supports (a frame or so over it) do not slow the character
            return min(max(q3 + SUPPORT_RESOLUTION, settings.stand_floor * 0.5), end), end
    period = 0.6 if not math.isfinite(period) else period
    end = max(settings.stand_min, settings.stand_factor * period)
    return min(settings.brake_after, end), end


def brake_factor(state: WalkState, t: float, settings: WalkSettings) -> float:
    """The quick stop's ramp on the target speed: 1 while stepping; once both feet have been down
    for brake_after seconds (with stand_fence: longer than the user's own third quartile), falls
    linearly to 0 at the standing deadline (stop_reason)."""
    if state.phase != "walking" or not math.isfinite(state.both_down_since):
        return 1.0
    held = t - state.both_down_since
    start, end = _standing(current_period(state, 1.0), settings, state.supports)
    if held <= start:
        return 1.0
    return min(max((end - held) / max(end - start, 1e-6), 0.0), 1.0)


def stop_reason(state: WalkState, in_contact: np.ndarray, t: float, lost_for: float,
                settings: WalkSettings) -> str:
    """Why walking should stop now ("" to keep walking).

    "lost": the user (or a live frame) has been gone for lost_stop; "held": a foot has been up
    longer than max_swing; "overdue": no valid landing for overdue_factor x the step period
    (bounded); "standing": both feet down for longer than stand_factor x the period (>= stand_min).
    """
    s = settings
    if lost_for >= s.lost_stop:
        return "lost"
    period = current_period(state, 1.0)
    period = 0.6 if not math.isfinite(period) else period
    last = state.landings[-1][0] if state.landings else state.started_t
    if math.isfinite(state.started_t):
        last = max(last, state.started_t)
    for down, lt in zip(np.asarray(in_contact, dtype=bool).tolist(), state.lift_t.tolist(), strict=True):
        if not down and math.isfinite(lt) and t - lt > s.max_swing:
            return "held"
    if t - last > min(max(s.overdue_factor * period, s.overdue_min), s.overdue_max):
        return "overdue"
    if math.isfinite(state.both_down_since) and \
            t - state.both_down_since > standing_deadline(period, s, state.supports):
        return "standing"
    return ""


# --------------------------------------------------------------------------------------------
# The state machine


def _next_frame(state: WalkState, **changes: object) -> WalkState:
    """`dataclasses.replace(state, **changes)` for the copies walk_update makes (every frame, and
    more on a landing or a start), without the frozen __init__ over sixteen fields (~4 us -> ~1 us):
    WalkState has no __post_init__ and no init=False fields, so the copied instance dict is the
    object replace would build (changes must name fields: replace would reject any other)."""
    new = object.__new__(WalkState)
    new.__dict__.update(state.__dict__, **changes)
    return new


def _idle(w: WalkState) -> WalkState:
    if w.phase == "idle" and w.armed_foot == -1 and math.isnan(w.armed_t) and not w.chain:
        return w                        # already idle (every frame while the user is lost)
    return _next_frame(w, phase="idle", armed_foot=-1, armed_t=np.nan, chain=())


def _start(w: WalkState) -> WalkState:
    return _next_frame(w, phase="walking", started_t=w.t, event="start")


def _evidence(chain: tuple) -> float:
    return float(sum(weight for _, _, weight in chain))


def recent_events(events: tuple, new: tuple, history: int, window: float) -> tuple:
    """((t, foot), ...) with `new` appended, at most `history` of them, and none from before a gap
    longer than `window` (s, the alternation rule's T): a step period is measured within one bout
    of stepping, not across a pause (a stray landing 10 s before the user set off halved the
    first cadence)."""
    if events and new[0] - events[-1][0] > window:
        return (new,)
    return (*events, new)[-history:]


def _on_landing(w: WalkState, foot: int, step: Step, obs: Footwork, s: WalkSettings) -> WalkState:
    """A landing of `foot` ending `step`: check it, then step, start, or arm."""
    landings = recent_events(w.landings, (w.t, foot), s.history, s.T)
    if s.start_rule == "landing":                     # the paper: every contact run counts
        w = _next_frame(w, landings=landings, last_step=step)
        if w.phase == "walking":
            return _next_frame(w, event=w.event or "step")
        other = float(w.land_t[1 - foot]) if np.isfinite(w.land_t[1 - foot]) else np.nan
        return _start(w) if paper_alternation(w.t, other, s.T) and obs.lost_for == 0.0 else w
    if step_check(step, s):
        w = _next_frame(w, chain=())
        return _idle(w) if w.phase == "armed" else w
    chain = extend_chain(w.chain, step, step_weight(step, s), s.T)
    w = _next_frame(w, chain=chain, landings=landings, last_step=step)
    if w.phase == "walking":
        return _next_frame(w, event=w.event or "step")
    if (s.start_rule in ("step", "lift") and len(chain) >= 2 and _evidence(chain) >= s.evidence
            and step.support >= s.start_support):
        return _start(w)                              # the paper's timing: the second alternating step lands
    if s.start_rule == "verified":
        return w                                      # (it starts at its decision points: `_decide`)
    return _next_frame(w, phase="armed", armed_foot=foot, armed_t=w.t)


def _on_lift(w: WalkState, s: WalkSettings, upright: bool, lost: bool) -> WalkState:
    """The "lift" and "first" starts, on a confirmed lift; an armed state expires after T."""
    if w.phase == "armed":
        other = 1 - w.armed_foot
        if not np.isfinite(w.armed_t) or w.t - w.armed_t >= s.T:
            return _idle(w)
        if (s.start_rule == "lift" and upright and lift_confirmed(w.swings, other, w.t, s)
                and w.swings.carried_since[other] >= w.armed_t and _evidence(w.chain) + 1.0 >= s.evidence):
            return _start(w)
    if (s.start_rule == "first" and w.phase != "walking" and not lost and upright
            and any(lift_confirmed(w.swings, f, w.t, s) for f in (LEFT, RIGHT))):
        return _start(w)
    return w


def verifier_of(settings: WalkSettings) -> vf.Verifier | None:
    """The verifier a "verified" rule uses (None: "off", decision points only), read once per
    settings object: asked every frame, vf.load_verifier's check of the file (a stat) cost 15 us
    a character. A simulation's settings are fixed while it runs; new settings read the file again."""
    hit = _VERIFIERS.get(id(settings))
    if hit is not None and hit[0] is settings:
        return hit[1]
    if settings.verifier == NO_VERIFIER:
        v = None
    elif settings.verifier == DEFAULT_VERIFIER:
        from game.paths import VERIFIER

        v = vf.load_verifier(VERIFIER)
    else:
        v = vf.load_verifier(settings.verifier)
    if len(_VERIFIERS) > 256:
        _VERIFIERS.clear()
    _VERIFIERS[id(settings)] = (settings, v)         # (the entry holds the settings: its id stays its own)
    return v


_VERIFIERS: dict[int, tuple[WalkSettings, vf.Verifier | None]] = {}


def chain_length(turns: tuple, foot: int, t: float) -> int:
    """How many landings alternate, foot by foot, back from a landing of `foot` at time t (itself
    not counted), each less than a second after the one before: the stepping that led up to it."""
    n, want, last = 0, 1 - foot, t
    for t0, f0 in reversed(turns):
        if t0 >= t:
            continue
        if f0 != want or last - t0 >= 1.0:
            break
        n, want, last = n + 1, 1 - want, t0
    return n


def _decision_points(prev: WalkState, w: WalkState, obs: Footwork, s: WalkSettings,
                     frame: tuple | None = None) -> WalkState:
    """This frame's decision points of the verified rule (module docstring of game.motion.verifier).

    The swings' cues take this frame in; a landing closes its swing (kept as the foot's last, for
    the other foot's DPs) and is a "land" DP when the other foot's last swing landed after this
    foot's previous landing, less than T ago; a foot up and carried for a confirm time (each of
    CONFIRM_GRID, or the verifier's own) is a "lift" DP on the same terms. A frame the tracker
    held adds nothing; a landing whose swing lasted less than the confirm time (a one-frame
    flicker of the contacts) is no "land" DP. Whether walking starts is `_decide`'s. `frame`: this
    frame's (raw cues, SwingCues) already measured (walk_measures)."""
    t = w.t
    in_contact = np.asarray(obs.in_contact, dtype=bool)
    landed, lifted = np.asarray(obs.landed, dtype=bool), np.asarray(obs.lifted, dtype=bool)
    if obs.lost_for > 0.0:                  # the user gone: what came before leads up to nothing
        return _next_frame(w, dps=(), swing_vec=(None, None), turns=())
    if not obs.trusted:
        return _next_frame(w, dps=())
    carried = in_contact[::-1] & (not obs.flight)
    if frame is not None:
        raw, cues = frame
    else:
        raw, cues = vf.frame_update(prev.cues, obs.lift, obs.height, obs.feet, obs.root, obs.facing, obs.knee,
                                    obs.flexion, obs.tilt, obs.yaw, obs.angles, obs.pitch, lifted, ~in_contact,
                                    carried, landed)
    fired = np.where(lifted[:, None], False, prev.fired)
    swing_vec, turns, dps = list(prev.swing_vec), prev.turns, []
    verifier = verifier_of(s)
    grid = CONFIRM_GRID if verifier is None else (verifier.confirm,)
    for f in (LEFT, RIGHT):
        if not (landed[f] and math.isfinite(prev.lift_t[f])):
            continue
        b = vf.swing_vector(cues, f, t - float(prev.lift_t[f]), raw)
        a = swing_vec[1 - f]
        # (a landing whose swing was never up for the confirm time is a flicker, not the second step)
        alternates = a is not None and (a[0] > prev.land_t[f] or not math.isfinite(prev.land_t[f]))
        if alternates and t - a[0] < s.T and b[0] >= min(grid) - 1e-9:
            x = vf.dp_vector("land", float(prev.lift_t[f]) - a[0], chain_length(turns, 1 - f, a[0]), a[2], b)
            dps.append(("land", 0.0, x))
        swing_vec[f] = (t, float(prev.lift_t[f]), b)
        turns = recent_events(turns, (t, f), 8, s.T)
    for g in (LEFT, RIGHT):
        since = float(w.swings.carried_since[g])
        a = swing_vec[1 - g]
        if in_contact[g] or not math.isfinite(since) or a is None or not math.isfinite(w.lift_t[g]):
            continue
        if not (a[0] > w.land_t[g] or not math.isfinite(w.land_t[g])) or t - a[0] >= s.T:
            continue
        for c in grid:
            col = CONFIRM_GRID.index(c) if c in CONFIRM_GRID else 0
            if fired[g, col] or t - since < c - 1e-9:
                continue
            fired[g, col] = True
            b = vf.swing_vector(cues, g, t - float(w.lift_t[g]), raw)
            dps.append(("lift", c, vf.dp_vector("lift", float(w.lift_t[g]) - a[0],
                                                chain_length(turns, 1 - g, a[0]), a[2], b)))
    if verifier is not None:
        dps = [(kind, c, x, float(verifier.probability(x))) for kind, c, x in dps]
    else:
        dps = [(kind, c, x, float("nan")) for kind, c, x in dps]
    return _next_frame(w, cues=cues, fired=fired, swing_vec=tuple(swing_vec), turns=turns, dps=tuple(dps))


def _decide(w: WalkState, s: WalkSettings, obs: Footwork) -> WalkState:
    """The verified rule's start: a decision point whose probability reaches its kind's threshold,
    while not walking and with the user tracked."""
    if w.phase == "walking" or w.event == "start" or not w.dps or obs.lost_for > 0.0:
        return w
    verifier = verifier_of(s)
    if verifier is None:
        return w
    if any(p >= verifier.threshold[kind] for kind, _, _, p in w.dps):
        return _start(w)
    return w


def walk_measures(states: Sequence[WalkState], frames: Sequence[Footwork], settings: WalkSettings) -> list[tuple]:
    """The per-frame measures `walk_update` starts with, of several characters at once (its
    `measured` argument): per character (heading deviation, new heading average, Swings, and the
    verifier's (raw cues, SwingCues) of the frame, or None to leave them to walk_update). One
    compiled call for all (kernels.walk_frames: each character's swing_update and cues_update
    kernels, so bit for bit what walk_update computes alone); without numba, the swings one by one
    (`swing_update`) and the cues left to walk_update."""
    out = []
    for st, o in zip(states, frames, strict=True):
        t = float(o.t)
        dt = t - st.t if math.isfinite(st.t) and t > st.t else 0.0
        out.append(heading_deviation(st.yaw_avg, o.yaw, dt, settings.twist_halflife))
    if not kernels.AVAILABLE:
        return [(dev, avg, swing_update(st.swings, o, abs(dev)), None)
                for (dev, avg), st, o in zip(out, states, frames, strict=True)]
    stack = np.array([st.swings.__dict__.get("_stack") if "_stack" in st.swings.__dict__ else
                      np.array([getattr(st.swings, f) for f in _SWING_FIELDS], dtype=float) for st in states])
    arr = np.array
    res = kernels.walk_frames(
        stack, arr([st.swings.start for st in states], dtype=float), arr([o.lifted for o in frames], dtype=bool),
        arr([o.in_contact for o in frames], dtype=bool), arr([o.landed for o in frames], dtype=bool),
        arr([o.lift for o in frames], dtype=float), arr([o.height for o in frames], dtype=float),
        arr([o.feet for o in frames], dtype=float), arr([o.travel for o in frames], dtype=float),
        arr([o.flexion for o in frames], dtype=float), arr([bool(o.flight) for o in frames], dtype=bool),
        arr([bool(o.trusted) for o in frames], dtype=bool), arr([float(o.t) for o in frames]),
        arr([float(o.tilt) for o in frames]), arr([abs(dev) for dev, _ in out]),
        arr([st.cues.origin for st in states], dtype=float), arr([st.cues.peak for st in states], dtype=float),
        arr([st.cues.frames for st in states], dtype=float), arr([st.cues.support for st in states], dtype=float),
        arr([o.root for o in frames], dtype=float), arr([o.facing for o in frames], dtype=float),
        arr([o.knee for o in frames], dtype=float), arr([float(o.yaw) for o in frames]),
        arr([o.angles for o in frames], dtype=float), arr([float(o.pitch) for o in frames]), *vf.CUE_COLUMNS)
    m, start, raw, origin, peak, n_frames, support = res
    measured = []
    for c, (dev, avg) in enumerate(out):
        cues = object.__new__(vf.SwingCues)      # (views of the batch: the kernels never write their inputs)
        cues.__dict__.update(origin=origin[c], peak=peak[c], frames=n_frames[c], support=support[c])
        measured.append((dev, avg, _swings_from_stack(m[c], start[c]), (raw[c], cues)))
    return measured


def walk_update(state: WalkState, settings: WalkSettings, obs: Footwork, measured: tuple | None = None) -> WalkState:
    """One frame of walking-in-place recognition; returns the new state with `event` set.

    Order within a frame: the measures (heading average, swings, lift and landing times), then
    each landing (step checks, evidence, the landing starts), then the lift starts, then the stop
    rules while walking. `measured`: those measures already taken (`walk_measures`, for several
    characters at once), else they are taken here.
    """
    s = settings
    t = float(obs.t)
    in_contact = np.asarray(obs.in_contact, dtype=bool)
    landed = np.asarray(obs.landed, dtype=bool)
    lifted = np.asarray(obs.lifted, dtype=bool)
    # the two feet's flags as Python bools: indexing and any/all on a 2-array cost ~1 us each
    (down_l, down_r), (land_l, land_r), (lift_l, lift_r) = in_contact.tolist(), landed.tolist(), lifted.tolist()
    if measured is None:
        dt = t - state.t if math.isfinite(state.t) and t > state.t else 0.0
        dev, yaw_avg = heading_deviation(state.yaw_avg, obs.yaw, dt, s.twist_halflife)
        swings, frame = swing_update(state.swings, obs, abs(dev)), None
    else:
        dev, yaw_avg, swings, frame = measured
    upright = abs(dev) <= s.max_twist and obs.tilt <= s.max_tilt
    both = down_l and down_r
    events: dict[str, Any] = {}         # most frames have neither a lift-off nor a landing
    if lift_l or lift_r:
        new_lifts = ((t, LEFT),) * lift_l + ((t, RIGHT),) * lift_r
        lifts = state.lifts
        for ev in new_lifts:
            lifts = recent_events(lifts, ev, s.history, s.T)
        events.update(lift_t=np.where(lifted, t, state.lift_t), lifts=lifts)
        held = t - state.both_down_since
        if math.isfinite(held) and held < s.T:          # a double support ends: the user's rhythm
            events["supports"] = (*state.supports, held)[-(s.history + 2):]
        elif math.isfinite(held):
            events["supports"] = ()          # a pause of T or more: the next bout's rhythm is its own
    if land_l or land_r:
        events["land_t"] = np.where(landed, t, state.land_t)
    w = _next_frame(state, t=t, yaw_avg=yaw_avg, event="", swings=swings,
                both_down_since=(state.both_down_since if both and math.isfinite(state.both_down_since)
                                 else (t if both else np.nan)), **events)
    if obs.lost_for > 0.0 and w.phase != "walking":
        w = _idle(w)
    for f, land in ((LEFT, land_l), (RIGHT, land_r)):
        if land and math.isfinite(state.lift_t[f]):
            w = _on_landing(w, f, finish_step(w.swings, f, t, float(state.lift_t[f])), obs, s)
    if s.start_rule == "verified":
        w = _decide(_decision_points(state, w, obs, s, frame), s, obs)
    elif w.event != "start":
        w = _on_lift(w, s, upright, obs.lost_for > 0.0)
    if w.phase == "walking" and w.event != "start":
        reason = stop_reason(w, in_contact, t, obs.lost_for, s)
        if reason:
            w = _next_frame(_idle(w), event=f"stop:{reason}", landings=())
    return w


# --------------------------------------------------------------------------------------------
# Running in place


def run_evidence(flights: tuple, cadence: float, cadence_min: float, flight_steps: int,
                 running: bool = False, exit_steps: int = 2) -> bool:
    """Running in place (the paper's discussion): stepping with flight phases (both feet off the
    ground) in at least `flight_steps` of the recent steps (`flights`, a flag per step, oldest
    first), or a cadence (steps/s) of at least `cadence_min` (walking tops out near 2.5 steps/s on
    the ground).

    With hysteresis: once `running`, it goes on until `exit_steps` consecutive steps have had no
    flight (and the cadence is under `cadence_min`). The depth sensor misses a short flight now
    and then, so a run's flags alternate at times (it goes on running then), while a user who
    has slowed to a walk shows no flight in every step from the first (the run ends at the
    second, not the third as with a count over the recent steps)."""
    if cadence >= cadence_min:
        return True
    if running:
        recent = flights[-exit_steps:]
        return bool(len(recent) < exit_steps or any(recent))
    return sum(bool(x) for x in flights) >= flight_steps


# --------------------------------------------------------------------------------------------
# Stepping measures and the speed they ask for


def stepping_speed(travel: float, duration: float) -> float:
    """§3.3.2: v = D / Δt, D the foot's travel over the step, Δt its duration (m/s)."""
    return float(travel / duration) if duration > 0 else 0.0


# Gait relations behind `speed_from_cadence` (adults; speeds scale with body height):
# - preferred walking: about 1.35 m/s for a 1.75 m adult (Murray 1964; Grieve 1968);
# - step length grows with cadence in walking (Grieve's stride ~ speed^0.5 relation gives speed
#   ~ cadence^2 at a fixed height);
# - walk-run transition near 2.0 m/s; running step length about 0.6 x height.
# Calibration to stepping *in place*: people stepping in place at their own "normal" pace do so
# at about 1.6 steps/s (Kinder-Gator "Walk in place", measured by this recogniser: 1.58 and 1.58
# steps/s for p565 and p103, 1.49 for p106, 2.2 for p577; median 1.58), slower than over ground
# (about 2 steps/s) because each foot is lifted high. So the in-place cadence of a normal walk,
# 1.6 steps/s, is mapped to the preferred walking speed; "as fast as you can" (3.0-3.8 steps/s)
# reaches the walk-run transition, and running in place switches to the running relation.
PREFERRED_SPEED = 1.35       # m/s for REFERENCE_HEIGHT at PREFERRED_CADENCE
PREFERRED_CADENCE = 1.6      # steps/s stepping in place at a normal pace (measured, above)
REFERENCE_HEIGHT = 1.75      # m
WALK_MAX_SPEED = 2.0         # the walk-run transition (m/s)
RUN_STEP_LENGTH = 0.6        # x height
# a fast run (21.6 km/h) for REFERENCE_HEIGHT: 0.6 H c reaches it at 5.7 steps/s, past the
# in-place runs of the Kinder-Gator recordings (3.3-6 steps/s), so faster stepping asks for more
# speed over their range (the clips' in-step bound, in_step_speed, caps it below that anyway)
RUN_MAX_SPEED = 6.0          # m/s for REFERENCE_HEIGHT


def speed_from_cadence(cadence: float, height: float, gait: str = "walk",
                       min_speed: float = 0.4) -> float:
    """The walking (or running) speed that stepping in place at `cadence` steps/s asks for (m/s).

    Walking: v = 1.35 (H / 1.75) (c / 1.6)^2, clamped to [min_speed, 2.0]; running:
    v = 0.6 H c, clamped to [2.0, 6.0 H / 1.75]. H is the user's height (m).
    In-place stepping moves the foot mostly up and down, so its own travel D/Δt is an order of
    magnitude off a walking foot's and is reported, not used.
    """
    if not math.isfinite(cadence) or cadence <= 0:
        return 0.0
    scale = height / REFERENCE_HEIGHT
    if gait == "run":
        return float(min(max(RUN_STEP_LENGTH * height * cadence, WALK_MAX_SPEED),
                         max(RUN_MAX_SPEED * scale, WALK_MAX_SPEED)))
    v = PREFERRED_SPEED * scale * (cadence / PREFERRED_CADENCE) ** 2
    return float(min(max(v, min_speed), WALK_MAX_SPEED))
