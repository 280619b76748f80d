"""Quality measures of SPEC §4 as pure functions over recorded arrays (tests, benchmarks, the
scenario runner's metrics.json).

Glossary:
    sole point   a foot joint's world position minus its rest height above the sole (the
                 character's `sole_height`), so a planted foot is at height ~0 on any skeleton
    skating      a foot is low (sole below `height`, 5 cm) and slides horizontally faster than
                 `speed` (0.5 m/s) both tick to tick and over 5 frames; the ratio is over
                 foot-frames (both feet, every frame); the planted ratio counts only the feet the
                 motion has planted
    stance       a run of consecutive low, slow frames of one foot (a contact)
    sliding      Zhang et al. 2018 (MANN): a sole's horizontal speed weighted by how near the
                 ground it is, v (2 - 2^(h / H)) for h < H (2.5 cm), 0 above; the mean over frames
                 and feet (m/s). A planted foot that slides counts in full, a swing foot skimming
                 the floor less the higher it is, a lifted one not at all
    phase error  a user landing's distance in time to the avatar's nearest landing of the same foot

Every function takes whole recordings (frames first) and returns plain floats or arrays.
"""

from __future__ import annotations

import numpy as np

from game.motion import quat

SKATE_HEIGHT = 0.05       # m, SPEC §4
SKATE_SPEED = 0.5         # m/s, SPEC §4
SKATE_WINDOW = 5          # frames of the averaged variant
SLIDE_HEIGHT = 0.025      # m, H of Zhang et al. 2018's foot sliding (SPEC §4)


def sole_points(foot_positions: np.ndarray, sole_height: np.ndarray) -> np.ndarray:
    """(F, 2, 3) sole points from foot joint positions (F, 2, 3) and rest heights (2,)."""
    p = np.array(foot_positions, dtype=float)
    p[..., 1] -= np.asarray(sole_height, dtype=float)
    return p


def horizontal_speed(points: np.ndarray, dt: float | np.ndarray, window: int = 1) -> np.ndarray:
    """(F, ...) horizontal speed of points (F, ..., 3): displacement over `window` frames centred
    on each frame, divided by its time (window 1: the backward difference; frame 0 gets 0)."""
    p = np.asarray(points, dtype=float)[..., [0, 2]]
    f = len(p)
    dt = np.broadcast_to(np.asarray(dt, dtype=float), (f,))
    t = np.concatenate([[0.0], np.cumsum(dt[1:])])
    if window <= 1:
        d = np.linalg.norm(np.diff(p, axis=0), axis=-1)
        step = np.diff(t).reshape((-1,) + (1,) * (d.ndim - 1))
        return np.concatenate([np.zeros((1,) + d.shape[1:]), d / np.maximum(step, 1e-9)], axis=0)
    half = window // 2
    lo = np.clip(np.arange(f) - half, 0, f - 1)
    hi = np.clip(np.arange(f) + (window - 1 - half), 0, f - 1)
    d = np.linalg.norm(p[hi] - p[lo], axis=-1)
    span = (t[hi] - t[lo]).reshape((-1,) + (1,) * (d.ndim - 1))
    return np.where(span > 0, d / np.maximum(span, 1e-9), 0.0)


def skating_ratio(sole: np.ndarray, dt: float | np.ndarray, window: int | tuple[int, ...] = (1, SKATE_WINDOW),
                  height: float = SKATE_HEIGHT, speed: float = SKATE_SPEED) -> float:
    """SPEC §4 foot skating ratio: the fraction of foot-frames (F frames x 2 feet) in which a sole
    point (F, 2, 3) is lower than `height` and moves horizontally faster than `speed`.

    "Faster" is SPEC's "instantaneous and averaged over 5 frames" read as both (the default
    window (1, 5)): the speed exceeds `speed` tick to tick and over the 5 frames centred on the
    frame, so a one-frame jitter of a standing foot (sensor noise in puppetry) is not a slide,
    nor is a slow low foot next to a jump. An int window gives the one test alone (1:
    instantaneous, 5: averaged)."""
    windows = (window,) if isinstance(window, (int, np.integer)) else tuple(window)
    fast = np.all([horizontal_speed(sole, dt, w) > speed for w in windows], axis=0)
    low = np.asarray(sole)[..., 1] < height
    return float(np.mean(low & fast))


def planted_skating_ratio(sole: np.ndarray, dt: float | np.ndarray, planted: np.ndarray,
                          frames: np.ndarray | None = None, window: int | tuple[int, ...] = (1, SKATE_WINDOW),
                          height: float = SKATE_HEIGHT, speed: float = SKATE_SPEED) -> float:
    """The contact-aware skating ratio: the fraction of foot-frames in which the motion has the foot
    planted (`planted` (F, 2) bool) on this frame and the one before, and it skates by
    `skating_ratio`'s test; over the frames selected by `frames` (F,) bool (default all). The
    slide of stance feet (what foot locking removes), without the swing feet that skim the floor
    under 5 cm, which SPEC's literal ratio also counts (the shipped walks as captured score
    0.14-0.20 by it)."""
    planted = np.asarray(planted, dtype=bool)
    held = planted & np.concatenate([np.zeros((1,) + planted.shape[1:], dtype=bool), planted[:-1]])
    windows = (window,) if isinstance(window, (int, np.integer)) else tuple(window)
    fast = np.all([horizontal_speed(sole, dt, w) > speed for w in windows], axis=0)
    low = np.asarray(sole)[..., 1] < height
    bad = held & low & fast
    bad = bad if frames is None else bad[np.asarray(frames, dtype=bool)]
    return float(np.mean(bad)) if bad.size else 0.0


def foot_sliding(sole: np.ndarray, dt: float | np.ndarray, frames: np.ndarray | None = None,
                 height: float = SLIDE_HEIGHT) -> float:
    """SPEC §4 (b), Zhang et al. 2018 (MANN): the mean over the selected frames (`frames` (F,)
    bool, default all; frame 0, which has no speed, never) and both feet of v (2 - 2^(h / H)) where
    the sole's height h is under H = `height`, 0 where it is not; v the sole point's horizontal
    speed (m/s, tick to tick). NaN with no frame selected. The weight is 1 on the ground and grows
    below it (a sole sunk into the floor slides worse), as the formula has it."""
    p = np.asarray(sole, dtype=float)
    v = horizontal_speed(p, dt)
    h = p[..., 1]
    s = np.where(h < height, v * (2.0 - np.exp2(h / height)), 0.0)
    pick = np.ones(len(p), dtype=bool) if frames is None else np.asarray(frames, dtype=bool).copy()
    if len(pick):
        pick[0] = False
    return float(np.mean(s[pick])) if pick.any() else float("nan")


def planted_speeds(sole: np.ndarray, dt: float | np.ndarray, planted: np.ndarray,
                   frames: np.ndarray | None = None) -> np.ndarray:
    """SPEC §4 (a): the horizontal speeds (m/s, tick to tick) of the soles (F, 2, 3) on the
    foot-frames planted (`planted` (F, 2) bool) on this frame and the one before, over the frames
    selected by `frames` (F,) bool (this frame and the one before; default all): a 1-D array."""
    planted = np.asarray(planted, dtype=bool)
    pick = np.ones(len(planted), dtype=bool) if frames is None else np.asarray(frames, dtype=bool)
    held = planted & pick[:, None]
    held[1:] &= held[:-1]
    held[:1] = False
    return horizontal_speed(sole, dt)[held]


def stance_runs(sole: np.ndarray, dt: float | np.ndarray, height: float = SKATE_HEIGHT,
                speed: float = SKATE_SPEED, min_frames: int = 3) -> list[tuple[int, int, int]]:
    """Contacts of each foot: [(foot, first, last)] runs of at least `min_frames` consecutive
    frames that are low and slow (5-frame averaged speed under `speed`)."""
    v = horizontal_speed(sole, dt, SKATE_WINDOW)
    on = (np.asarray(sole)[..., 1] < height) & (v < speed)
    out = []
    for k in range(on.shape[1]):             # two feet
        x = np.concatenate([[False], on[:, k], [False]]).astype(int)
        starts = np.flatnonzero(np.diff(x) == 1)
        ends = np.flatnonzero(np.diff(x) == -1) - 1
        out += [(k, int(s), int(e)) for s, e in zip(starts, ends, strict=True) if e - s + 1 >= min_frames]
    return out


def stance_drift(sole: np.ndarray, dt: float | np.ndarray, height: float = SKATE_HEIGHT,
                 speed: float = SKATE_SPEED) -> np.ndarray:
    """SPEC §4: horizontal drift (cm) of each stance foot over its contact: the largest distance
    of the sole point from where it landed, one value per contact (`stance_runs`)."""
    p = np.asarray(sole, dtype=float)[..., [0, 2]]
    out = [100.0 * float(np.max(np.linalg.norm(p[s:e + 1, k] - p[s, k], axis=-1)))
           for k, s, e in stance_runs(sole, dt, height, speed)]
    return np.array(out)


def speed_rmse(speed: np.ndarray, target: np.ndarray) -> float:
    """SPEC §4 speed tracking: RMS of (achieved root speed - target speed), m/s."""
    d = np.asarray(speed, dtype=float) - np.asarray(target, dtype=float)
    return float(np.sqrt(np.mean(d * d))) if d.size else 0.0


def upper_body_error(spliced: np.ndarray, retargeted: np.ndarray, upper: np.ndarray) -> float:
    """SPEC §4 upper-body fidelity: the largest angle (degrees) between spliced and retargeted
    local rotations (..., J, 4) over the upper-body joints (J,) bool."""
    a = quat.angle_between(np.asarray(spliced)[..., upper, :], np.asarray(retargeted)[..., upper, :])
    return float(np.degrees(np.max(a))) if a.size else 0.0


def angular_speeds(rotations: np.ndarray, dt: float | np.ndarray) -> np.ndarray:
    """(F, J) angular speed (rad/s) of rotations (F, J, 4) between consecutive frames (frame 0: 0)."""
    q = np.asarray(rotations, dtype=float)
    a = quat.angle_between(q[:-1], q[1:])
    dt = np.broadcast_to(np.asarray(dt, dtype=float), (len(q),))[1:]
    return np.concatenate([np.zeros((1, q.shape[1])), a / np.maximum(dt, 1e-9)[:, None]], axis=0)


def angular_speed_reference(rotations: np.ndarray, fps: float, percentile: float = 99.0) -> np.ndarray:
    """(J,) the mocap's own `percentile` of each joint's angular speed (rad/s), over clips' local
    rotations (F, J, 4) at `fps` (several clips: concatenate their per-frame speeds first)."""
    return np.percentile(angular_speeds(rotations, 1.0 / fps)[1:], percentile, axis=0)


def peak_angular_speed(rotations: np.ndarray, dt: float | np.ndarray, frames: np.ndarray,
                       joints: np.ndarray) -> np.ndarray:
    """(J',) the largest angular speed of each of `joints` over the given frames (a seam or
    transition window) of a recording of local rotations (F, J, 4)."""
    w = angular_speeds(rotations, dt)[np.asarray(frames)][:, np.asarray(joints)]
    return np.max(w, axis=0) if len(w) else np.zeros(len(np.atleast_1d(joints)))


def landing_phase_error(user: list[tuple[float, int]], avatar: list[tuple[float, int]],
                        fps: float = 30.0) -> np.ndarray:
    """Per user landing (time, foot 0/1), the time to the avatar's nearest landing of the same
    foot, in frames at `fps` (signed: + when the avatar lands later). NaN where the avatar has
    no landing of that foot."""
    out = []
    for t, foot in user:
        ts = np.array([a for a, f in avatar if f == foot])
        if len(ts) == 0:
            out.append(np.nan)
            continue
        d = ts - t
        out.append(float(d[np.argmin(np.abs(d))] * fps))
    return np.array(out)


def median_phase_error(user: list[tuple[float, int]], avatar: list[tuple[float, int]],
                       fps: float = 30.0) -> float:
    """SPEC §4 phase: the median |landing_phase_error| (frames) over the user's landings; NaN with
    none scored."""
    err = landing_phase_error(user, avatar, fps)
    err = np.abs(err[np.isfinite(err)])
    return float(np.median(err)) if len(err) else float("nan")


def landings_at(landings: list[tuple[float, int]], ticks: np.ndarray, tolerance: float
                ) -> list[tuple[float, int]]:
    """The landings (t, foot) within `tolerance` (s) of one of the tick times `ticks`: the ones a
    phase figure scores (those of the steady ticks)."""
    ticks = np.asarray(ticks, dtype=float)
    if not len(ticks):
        return []
    return [(t, f) for t, f in landings if np.min(np.abs(ticks - t)) < tolerance]


# Ticks after an avatar landing's own that count as its cycle seam. A cycle switch or re-sync shows
# on its own tick (the pose jumps there, if at all) and while its inertialization decays: a decay
# from rest is fastest 1 / y = 0.058 s (~2 ticks) after it starts. The tick before cannot show it
# (speeds are backward differences): counted, it flagged the mocap's own toe-off the tick before a
# re-sync (1.074 of the 99th percentile, on a Kinect recording) as a seam.
SEAM_TICKS = 3
TRANSITION_PAD = 2          # ticks either side of a transition's blend that count as the transition
LANDING_TICKS = 1           # ticks either side of a landing where the mocap's own landing speeds apply


def ticks_near(t: np.ndarray, times: list[float] | np.ndarray, offsets: range | tuple[int, ...]) -> np.ndarray:
    """(F,) bool: the ticks at `offsets` (in ticks) from the tick of each event time in `times`
    (the first tick at or after it), clipped to the recording."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(len(t), dtype=bool)
    if len(t) and len(times):
        idx = np.searchsorted(t, np.asarray(times, dtype=float))
        for k in offsets:
            out[np.clip(idx + k, 0, len(t) - 1)] = True
    return out


def transition_ticks(weight: np.ndarray, pad: int = TRANSITION_PAD) -> np.ndarray:
    """(F,) bool: the ticks of transitions (the splice weight strictly between 0 and 1) and `pad`
    ticks either side (frame 0 excluded: it has no speed), but for ticks that show all mocap
    (weight 1) as the tick before did: their speed is the walk's own, which exceeds its 99th
    percentile on ~2% of plain walking ticks by definition (counted, a Bandai knee's own late
    swing two ticks after a fade in had ended read 1.046). The puppet's side keeps its pad: after
    a fade out the feet's locks still blend out."""
    w = np.asarray(weight, dtype=float)
    out = np.zeros(len(w), dtype=bool)
    idx = np.flatnonzero((w > 0.0) & (w < 1.0))
    if len(idx):
        out[np.unique(np.clip(np.concatenate([idx + i for i in range(-pad, pad + 1)]), 1, len(w) - 1))] = True
    out[1:] &= ~((w[1:] >= 1.0) & (w[:-1] >= 1.0))
    return out


def continuity_ratio(speeds: np.ndarray, reference: np.ndarray, rate: np.ndarray,
                     floor: np.ndarray | None = None, allowance: np.ndarray | None = None) -> np.ndarray:
    """SPEC §4 continuity: (F, K) joint angular speeds (rad/s) over their bound on each tick: the
    mocap's own reference speed (F, K) scaled by the playback rate (at least 1: a clip played
    faster turns its joints faster), plus an `allowance` (F, K) (the heading's own turning, for a
    root rotation), or the `floor` (F, K) (the live puppet's own speed: a user's legs may move
    faster than the mocap's, and a transition shows them) where that is larger. Over 1: a spike."""
    bound = np.asarray(reference, dtype=float) * np.maximum(np.asarray(rate, dtype=float), 1.0)[:, None]
    if allowance is not None:
        bound = bound + allowance
    if floor is not None:
        bound = np.maximum(bound, floor)
    return np.asarray(speeds, dtype=float) / np.maximum(bound, 1e-9)


def own_speeds(blend: np.ndarray, continues: np.ndarray, dt: float) -> np.ndarray:
    """(F, Jl + 1) rad/s: the angular speed of the clips' own blend (F, Jl + 1, 4) on each tick
    where it `continues` (F,) the tick before's (the same cycle and weights: what changed is the
    clips' own motion at the playback rate); NaN on the others (a cycle's first tick, a re-sync,
    puppetry), whose change is a switch between blends, which the offsets hide."""
    w = angular_speeds(np.asarray(blend, dtype=float), dt)
    return np.where(np.asarray(continues, dtype=bool)[:, None], w, np.nan)


def splice_continuity_ratio(local: np.ndarray, root_rotation: np.ndarray, heading: np.ndarray,
                            puppet: np.ndarray, rate: np.ndarray, gaits: np.ndarray, t: np.ndarray,
                            dt: float, landings: list[float] | np.ndarray, joints: np.ndarray,
                            references: dict[str, tuple[np.ndarray, ...]], largest: bool = False,
                            mocap: np.ndarray | None = None, own: np.ndarray | None = None,
                            crossfade: np.ndarray | None = None) -> np.ndarray:
    """(F, Jl + 1) `continuity_ratio` of a spliced motion's lower-body joints (and, last, the
    pelvis) on every tick.

    local (F, J, 4) the shown pose's local rotations; root_rotation (F, 4) its root's world
    rotation; heading (F,) the character's (rad); puppet (F, J, 4) the retargeted sensor's locals;
    rate (F,) the playback rate; gaits (F,) the gait the mocap plays ("walk", "run"; puppetry ticks
    keep the last); t (F,) tick times, dt the tick (s); landings: the avatar's landing times.
    references: per gait its examples' own (99th percentile, 99th percentile near their landings,
    largest) angular speeds (Jl + 1,) (`game.motion.splice.continuity_references`): a run's knees
    are faster than any walk's, so a pooled reference would excuse a walk's spikes; a gait not in it
    takes the walk's. The bound is the 99th percentile (within LANDING_TICKS of a landing the larger
    of it and its near-landing one: a heel strike is an ankle's fastest moment), or with `largest`
    the examples' maximum (SPEC §4's wording); the pelvis's is raised by the heading's own turning.
    `mocap` (F, Jl + 1, 4): the mocap blended in, before the splice (its blend joints' locals and
    root world rotation; NaN where there is none): its own speed is a floor too (for transitions,
    whose crossfade cannot outrun both sources: the Bandai mocap's own pelvis, 1.15x its 99th
    percentile on a fade's tick, otherwise read as the fade's). Not for seams: a seam's jolt is in
    that mocap itself (its offsets). `own` (F, Jl + 1) rad/s: the clips' own speed in the blend
    shown (`own_speeds`, NaN where unknown), a floor for seams: a blend's own toe-off or heel
    strike a few ticks after a landing exceeds the pooled 99th percentile by that percentile's
    definition (Bandai's toes flick at up to 674 deg/s), and is no pop of the seam's.
    `crossfade` (F,): the gait a walk <-> run crossfade comes from on each tick ("" none): the pose
    shown then mixes both gaits, so the bound is the larger of their references."""
    joints = np.asarray(joints, dtype=int)
    ang = np.concatenate([angular_speeds(np.asarray(local)[:, joints], dt),
                          angular_speeds(np.asarray(root_rotation)[:, None], dt)], axis=1)
    first = references.get("walk", next(iter(references.values())))
    k = (2, 2) if largest else (0, 1)
    pick = [references.get(str(g), first) for g in gaits]
    ref, ref_near = np.array([r[k[0]] for r in pick]), np.array([r[k[1]] for r in pick])
    if crossfade is not None:
        other = [references.get(str(c), first) if c else r for c, r in zip(crossfade, pick, strict=True)]
        ref = np.maximum(ref, np.array([r[k[0]] for r in other]))
        ref_near = np.maximum(ref_near, np.array([r[k[1]] for r in other]))
    near = ticks_near(t, landings, range(-LANDING_TICKS, LANDING_TICKS + 1))
    ref = np.where(near[:, None], np.maximum(ref_near, ref), ref)
    h = np.unwrap(np.asarray(heading, dtype=float))
    turn = np.abs(np.diff(h, prepend=h[:1])) / dt
    allowance = np.zeros_like(ang)
    allowance[:, -1] = turn
    puppet_speed = angular_speeds(np.asarray(puppet), dt)
    floor = np.concatenate([puppet_speed[:, joints], puppet_speed[:, :1]], axis=1)
    if mocap is not None:
        floor = np.fmax(floor, angular_speeds(np.asarray(mocap, dtype=float), dt))     # NaN: no mocap
    if own is not None:
        floor = np.fmax(floor, np.asarray(own, dtype=float))
    return continuity_ratio(ang, ref, rate, floor, allowance)


def penetrations(depth: np.ndarray, tolerance: float = 1e-6) -> int:
    """Obstacle penetrations: ticks where the character's disc overlaps an obstacle (Level.penetration
    deeper than `tolerance`)."""
    return int(np.sum(np.asarray(depth, dtype=float) > tolerance))
