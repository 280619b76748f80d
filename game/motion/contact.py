"""Foot contacts of the puppet, online (paper §3.2.1, SPEC §3.3), per foot: index 0 left, 1 right.

Glossary (the paper's symbols, then ours):
    p^l, p^r     foot (sole) heights above the ground in the character domain (m)
    v^l, v^r     foot speeds, rounded to n decimals (eq. 4) (m/s)
    p_max, v_max contact thresholds; δ their margin (eq. 5); δ_p in m and δ_v in m/s here
    k            knee travel: forward distance of the knee from its hip along the pelvis' facing (m)
    ℓ            knee lift: how far a knee is ahead both of its own recent low level and of the other
                 knee beyond their standing difference (m)
    a            airborne: the lower sole above the standing level (RetargetSystem) (m)

Two modes (docs/contacts.md has the measurements behind every number):
- "faithful": the paper. A foot is in contact when p < p_max and v < v_max; when neither foot is,
  eq. (5) raises both thresholds to min(...) + δ. The thresholds never come down again (the
  known flaw: after one noisy frame both feet can count as "in contact" for ever).
- "adaptive" (default): the same test with thresholds that decay back toward a floor (so one
  noisy frame blinds the detector for a second at most), eq. (5)'s raise skipped in flight (both
  feet off the ground is a running flight or a jump, not evidence that the thresholds are too
  low), and the knee lift ℓ as the second lift cue, each foot with its own adaptive threshold
  (a fraction of its own recent peak lift, within a floor and a cap). Why the knee: on the
  Kinder-Gator Kinect v1 recordings in-place steps move the knee forward 3-13 cm (character
  domain) while the ankle joint often rises only 0.5-1.2 cm, and a hip twist moves the snapped
  feet up and down alternately by 3-5 cm with the knees still.

The retarget snaps the lower sole to the ground every frame, so min(p^l, p^r) = 0: height alone
says which foot is higher, never that both are up. Both feet up is `a > flight_height`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from game.motion import kernels


FORWARD = np.array([0.0, 0.0, 1.0])


def eq4_foot_speed(p_t: np.ndarray, p_prev: np.ndarray, dt: float, decimals: int) -> np.ndarray:
    """Eq. (4), §3.2.1: v = u(|p_t - p_{t-1}| / Δt, n), u rounding to n decimals (a damper).

    p_t, p_prev: (..., 3) foot positions; dt a float or broadcasting over the leading axes (one
    per character); returns (...,) speeds in m/s.
    """
    d = np.asarray(p_t, dtype=float) - np.asarray(p_prev, dtype=float)
    v = np.sqrt(np.einsum("...i,...i->...", d, d)) / np.maximum(dt, 1e-6)
    return np.round(v, decimals)


def contact_test(h: np.ndarray, v: np.ndarray, p_max: np.ndarray | float,
                 v_max: np.ndarray | float) -> np.ndarray:
    """§3.2.1: a foot is in contact when its height and speed are both under the thresholds."""
    return (np.asarray(h) < p_max) & (np.asarray(v) < v_max)


def eq5_raise(h: np.ndarray, v: np.ndarray, delta_p: float, delta_v: float) -> tuple[float, float]:
    """Eq. (5), §3.2.1: p_max = min(p^r, p^l) + δ,  v_max = min(v^r, v^l) + δ.

    Applied when neither foot is in contact ("in walking at least one foot is on the ground").
    h, v: (2,) -> two floats, or (C, 2) for C characters -> two (C,) arrays.
    """
    h, v = np.asarray(h), np.asarray(v)
    if h.ndim > 1:
        return np.min(h, axis=-1) + delta_p, np.min(v, axis=-1) + delta_v
    return float(np.min(h) + delta_p), float(np.min(v) + delta_v)


def decay_toward(x: np.ndarray | float, target: np.ndarray | float, dt: Any,
                 halflife: float) -> np.ndarray:
    """Exponential approach of x to target with the given halflife (frame-rate independent)."""
    a = 2.0 ** (-np.asarray(dt) / max(halflife, 1e-6))
    return np.asarray(target) + (np.asarray(x) - np.asarray(target)) * a


def lower_envelope(base: np.ndarray, x: np.ndarray, dt: Any, rise_halflife: float) -> np.ndarray:
    """Track the low level of a signal: follow drops at once, rise slowly toward higher values."""
    base = np.asarray(base, dtype=float)
    x = np.asarray(x, dtype=float)
    return np.where(x < base, x, decay_toward(base, x, dt, rise_halflife))


def decaying_peak(peak: np.ndarray, x: np.ndarray, dt: Any, halflife: float) -> np.ndarray:
    """Track recent peaks: jump up to new maxima, decay toward zero otherwise."""
    return np.maximum(np.asarray(x, dtype=float), np.asarray(peak) * 2.0 ** (-np.asarray(dt) / max(halflife, 1e-6)))


def pelvis_facing(root_rotation: np.ndarray) -> np.ndarray:
    """(3,) unit horizontal direction the pelvis faces (its +Z, flattened onto the ground)."""
    # quat.rotate(q, +Z) is the third column of q's matrix; its x and z here in scalars (per tick)
    w, x, y, z = np.asarray(root_rotation, dtype=float).tolist()
    fx, fz = 2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y)
    n = max(math.hypot(fx, fz), 1e-9)
    return np.array([fx / n, 0.0, fz / n])


def pelvis_facings(root_rotations: np.ndarray) -> np.ndarray:
    """`pelvis_facing` of C pelvis rotations (C, 4) at once: (C, 3) unit horizontal directions."""
    q = np.asarray(root_rotations, dtype=float)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    fx, fz = 2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y)
    n = np.maximum(np.hypot(fx, fz), 1e-9)
    return np.column_stack([fx / n, np.zeros_like(fx), fz / n])


def leg_cues(feet: np.ndarray, hips: np.ndarray, knees: np.ndarray,
             root_rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For C characters at once (joints (C, 2, 3) left then right, pelvis rotations (C, 4)): the
    knee travel k of `knee_travel` (C, 2), and whether the tracker swapped the legs (`crossed`
    of the feet or of the knees) (C,) bool. One compiled call where numba is installed
    (kernels.leg_cues), else `leg_cues_numpy`."""
    if kernels.AVAILABLE:
        asc = np.ascontiguousarray
        return kernels.leg_cues(asc(feet, dtype=float), asc(hips, dtype=float), asc(knees, dtype=float),
                                asc(root_rotations, dtype=float))
    return leg_cues_numpy(feet, hips, knees, root_rotations)


def leg_cues_numpy(feet: np.ndarray, hips: np.ndarray, knees: np.ndarray,
                   root_rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`leg_cues` in NumPy (the kernel's reference)."""
    f = pelvis_facings(root_rotations)
    left_axis = np.column_stack([f[:, 2], np.zeros(len(f)), -f[:, 0]])     # +X when facing +Z
    k = np.einsum("cij,cj->ci", knees - hips, f)
    across = np.einsum("cij,cj->ci", np.stack([feet[:, 0] - feet[:, 1], knees[:, 0] - knees[:, 1]], axis=1),
                       left_axis)
    return k, (across < 0.0).any(axis=-1)


def knee_travel(positions: np.ndarray, hips: np.ndarray, knees: np.ndarray,
                root_rotation: np.ndarray) -> np.ndarray:
    """k: forward travel of each knee from its hip along the pelvis' horizontal facing (m), (2,).

    Positive when the thigh swings forward (a knee lift); a twist of the pelvis moves hips and
    knees together and leaves it unchanged.
    """
    return (positions[knees] - positions[hips]) @ pelvis_facing(root_rotation)


def knee_flexion(positions: np.ndarray, knees: np.ndarray, feet: np.ndarray,
                 root_rotation: np.ndarray) -> np.ndarray:
    """How far each foot hangs behind its knee along the pelvis' facing (m), (2,).

    Lifting a foot in place flexes the knee (the thigh swings forward, the shank hangs or swings
    back), so this grows by 5-37 cm; swinging the whole leg forward (a step forward, a kick's
    approach) moves knee and foot together and leaves it near its standing value.
    """
    return (positions[knees] - positions[feet]) @ pelvis_facing(root_rotation)


def crossed(positions: np.ndarray, left: int, right: int, root_rotation: np.ndarray) -> bool:
    """The left joint is on the right of its right counterpart, across the pelvis' facing: the
    tracker swapped their labels (in-place stepping never crosses the legs)."""
    f = pelvis_facing(root_rotation)
    left_axis = np.array([f[2], 0.0, -f[0]])            # +X when facing +Z (the character's left)
    return bool((positions[left] - positions[right]) @ left_axis < 0.0)


# the 15-joint sensor model's rows (game.sensor.frame.JOINTS) that `legs_apart` reads
_SENSOR_HIPS, _SENSOR_KNEES, _SENSOR_FEET, _SENSOR_SHOULDERS = (9, 10), (11, 12), (13, 14), (2, 3)
# m: how far past each other two joints must be to be crossed: a swap exchanges them by a stance
# width (10-30 cm); feet standing together touch, and a centimetre of jitter does not swap them
CROSSED_MARGIN = 0.03


def legs_apart(P: np.ndarray) -> tuple[float, float]:
    """How far the left knee and the left foot lie to the left of their right counterparts (m, each;
    negative: crossed), along the sensor skeleton's own right-to-left line: the hips' and the
    shoulders' together, so that a tracker that swaps the hips alone (the shoulders are twice as
    wide) does not turn the legs round with them (P: (15, 3) sensor positions; NaN where a joint
    is missing or the line is not known)."""
    lh, rh, ls, rs = P[_SENSOR_HIPS[0]], P[_SENSOR_HIPS[1]], P[_SENSOR_SHOULDERS[0]], P[_SENSOR_SHOULDERS[1]]
    ax = float(lh[0] - rh[0]) + float(ls[0] - rs[0])
    az = float(lh[2] - rh[2]) + float(ls[2] - rs[2])
    n = math.hypot(ax, az)
    if not n > 1e-6:
        return math.nan, math.nan
    (lk, rk), (lf, rf) = _SENSOR_KNEES, _SENSOR_FEET
    return ((float(P[lk][0] - P[rk][0]) * ax + float(P[lk][2] - P[rk][2]) * az) / n,
            (float(P[lf][0] - P[rf][0]) * ax + float(P[lf][2] - P[rf][2]) * az) / n)


def legs_crossed(P: np.ndarray) -> bool:
    """The tracker swapped the legs' labels in this sensor frame: the left knee or foot lies on the
    right of its right counterpart by more than CROSSED_MARGIN (`legs_apart`; P: (15, 3) sensor
    positions; False where a joint is missing). In-place stepping never crosses the legs.

    Taken on the user's sensor skeleton, not on the retargeted puppet: a character whose hips are
    narrower than the sensor skeleton's crosses the retargeted knees of a user whose knees sit
    inside their hips (MSR Action3D's tracker puts the hips 0.3-0.42 m apart, the knees 0.2 m),
    and every frame of such a user's stepping was held.
    """
    knees, feet = legs_apart(P)
    return knees < -CROSSED_MARGIN or feet < -CROSSED_MARGIN          # (NaN compares False)


def feet_swapped(P: np.ndarray) -> bool:
    """The tracker gave each foot the other's label in this sensor frame: the feet are crossed by
    more than CROSSED_MARGIN while the knees above them are apart by more than it, the right way
    round (`legs_apart`; P: (15, 3) sensor positions; False where a joint is missing). A standing
    or stepping leg cannot cross its shin under an uncrossed knee by a stance width; MSR Action3D's
    tracker labels subject 3's feet this way round in whole recordings (every frame of nine of its
    arm-action recordings, 37 of 42 frames of a jog), while on the Kinder-Gator recordings (Kinect
    v1 SDK) it lasts 0.16 s at most."""
    knees, feet = legs_apart(P)
    return knees > CROSSED_MARGIN and feet < -CROSSED_MARGIN          # (NaN compares False)


def with_feet_swapped(positions: np.ndarray, confidence: np.ndarray,
                      orientations: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Copies of a sensor frame's rows with the two feet's rows exchanged (positions, confidence and
    orientations alike): the labels `feet_swapped` found the other way round."""
    order = np.arange(len(positions))
    order[list(_SENSOR_FEET)] = _SENSOR_FEET[::-1]
    return positions[order], confidence[order], None if orientations is None else orientations[order]


def spine_top(parents: np.ndarray, offsets: np.ndarray, depth: int = 2) -> int:
    """The joint `depth` links up the spine from the root: each link is the child whose rest offset
    points most nearly straight up (the default humanoid: root -> chest -> neck, not a shoulder)."""
    parents = np.asarray(parents)
    offsets = np.asarray(offsets, dtype=float)
    j = 0
    for _ in range(depth):                       # a fixed, tiny number of links, once per call
        kids = np.flatnonzero(parents == j)
        if len(kids) == 0:
            break
        up = offsets[kids, 1] / np.maximum(np.linalg.norm(offsets[kids], axis=1), 1e-9)
        j = int(kids[np.argmax(up)])
    return j


def trunk_tilt(positions: np.ndarray, root: int, top: int) -> float:
    """Lean of the trunk (root -> `top`, e.g. the neck) from the vertical (rad). A bow or a toe touch
    leans it by 35-90°, upright stepping in place by at most 18° (docs/gestures.md)."""
    vx, vy, vz = (np.asarray(positions[top], dtype=float) - np.asarray(positions[root], dtype=float)).tolist()
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    return math.acos(min(max(vy / n, -1.0), 1.0)) if n > 1e-9 else 0.0


def knee_lift(knee: np.ndarray, base: np.ndarray | None, dt: Any, low_halflife: float,
              diff_halflife: float) -> tuple[np.ndarray, np.ndarray]:
    """ℓ: the knee lift of each foot, and the updated baseline (k_low^l, k_low^r, d_0).

    A lift must be seen two ways: the knee is ahead of its own recent low level (so a knee that
    only shifts back and forth around a bent stance does not count) and ahead of the other knee
    beyond their standing difference d_0 (so both knees moving together, in a bow, a squat or a
    jump's crouch, lift neither foot):

        ℓ^l = max(0, min(k^l - k_low^l,  (k^l - k^r) - d_0))
        ℓ^r = max(0, min(k^r - k_low^r, -(k^l - k^r) + d_0))

    k_low follows drops at once and rises with `low_halflife`; d_0 is a running mean of k^l - k^r
    with `diff_halflife` (seconds, much longer than a step).
    """
    knee = np.asarray(knee, dtype=float)
    if knee.ndim > 1:                       # (C, 2), base (C, 3) (NaN rows: none yet), dt (C,)
        nan_base = np.full((len(knee), 3), np.nan)
        return _knee_lift_batch(knee, nan_base if base is None else base, np.asarray(dt, dtype=float), low_halflife,
                                diff_halflife)
    d = float(knee[0] - knee[1])
    if base is None:
        base = np.array([knee[0], knee[1], d])
    else:
        low = lower_envelope(base[:2], knee, dt, low_halflife)
        base = np.array([low[0], low[1], float(decay_toward(base[2], d, dt, diff_halflife))])
    x = d - base[2]
    lift = np.maximum(np.minimum(knee - base[:2], np.array([x, -x])), 0.0)
    return lift, base


def _knee_lift_batch(knee: np.ndarray, base: np.ndarray, dt: np.ndarray, low_halflife: float,
                     diff_halflife: float) -> tuple[np.ndarray, np.ndarray]:
    """`knee_lift` of C characters: knee (C, 2), base (C, 3) with NaN rows for "no base yet" (the
    first frame: its own base), dt (C,)."""
    d = knee[:, 0] - knee[:, 1]
    first = np.isnan(base[:, 2])
    low = lower_envelope(base[:, :2], knee, dt[:, None], low_halflife)
    diff = decay_toward(base[:, 2], d, dt, diff_halflife)
    new = np.where(first[:, None], np.column_stack([knee, d]), np.column_stack([low, diff]))
    x = d - new[:, 2]
    lift = np.maximum(np.minimum(knee - new[:, :2], np.column_stack([x, -x])), 0.0)
    return lift, new


def runs_update(in_contact: np.ndarray, was: np.ndarray, t: float,
                run_start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact runs (Fig. 3): consecutive contact frames of one foot; a run's start is a landing.

    Returns (landed, lifted, run_start): per foot, a run started / ended this frame, and the start
    time of the current or last run.
    """
    in_contact = np.asarray(in_contact, dtype=bool)
    landed = in_contact & ~was
    lifted = was & ~in_contact
    return landed, lifted, np.where(landed, t, run_start)


# --------------------------------------------------------------------------------------------
# The whole per-frame update


@dataclass(frozen=True)
class ContactSettings:
    """Contact detection tunables (docs/contacts.md explains each, with the measurements).

    mode:           "adaptive" (default) or "faithful" (the paper's eq. 5, raise-only)
    decimals:       n of eq. (4)
    p_max0, v_max0: initial thresholds (m, m/s)
    delta_p, delta_v: δ of eq. (5) for height (m) and speed (m/s)
    p_floor, v_floor: adaptive mode: the levels the thresholds decay back to
    threshold_halflife: adaptive mode: how fast raised thresholds come back down (s)
    use_speed:      adaptive mode: also require v < v_max (Kinect foot jitter makes it noisy)
    knee:           adaptive mode: use the knee lift as a lift cue
    knee_floor, knee_cap: bounds of each foot's knee threshold (m)
    knee_fraction:  a foot's knee threshold as a fraction of its own recent peak knee lift
    knee_release:   hysteresis: a lifted knee lands again below this fraction of the threshold
    knee_peak_halflife: decay of the recent peak knee lift (s)
    knee_base_halflife: running mean of the knees' standing difference d_0 (s)
    knee_low_halflife: how fast each knee's low level rises toward it (s)
    flight_height:  the lower sole this far above the standing level means both feet are up (m)
    """

    mode: str = "adaptive"
    decimals: int = 1
    p_max0: float = 0.04
    v_max0: float = 0.5
    delta_p: float = 0.02
    delta_v: float = 0.1
    p_floor: float = 0.06
    v_floor: float = 0.8
    threshold_halflife: float = 1.0
    use_speed: bool = False
    knee: bool = True
    knee_floor: float = 0.022
    knee_cap: float = 0.08
    knee_fraction: float = 0.4
    knee_release: float = 0.6
    knee_peak_halflife: float = 4.0
    knee_base_halflife: float = 4.0
    knee_low_halflife: float = 2.0
    flight_height: float = 0.04

    def __post_init__(self) -> None:
        if self.mode not in ("adaptive", "faithful"):
            raise ValueError(f"contact mode must be 'adaptive' or 'faithful', not {self.mode!r}")


def _zeros2() -> np.ndarray:
    return np.zeros(2)


@dataclass(eq=False)
class ContactState:
    """Per-foot contact state (left, right), a structure of arrays over the two feet.

    Written by ContactSystem; read by gesture systems, foot locking, rendering (foot colour), traces.
    height, speed:  (2,) sole height p (m) and eq. (4) speed v (m/s) this frame
    travel:         (2,) distance each foot moved since the last frame (m)
    feet:           (2, 3) foot joint positions (character space)
    knee, lift:     (2,) knee travel k and knee lift ℓ (m)
    in_contact:     (2,) bool
    p_max, v_max:   thresholds of eq. (5) (shared by the feet, as in the paper)
    knee_threshold: (2,) adaptive knee-lift thresholds (m)
    knee_base:      (3,) k_low^l, k_low^r, d_0 (None before the first frame)
    knee_peak:      (2,) recent peak knee lift of each foot (m)
    run_start:      (2,) start time of each foot's current or last contact run (s), NaN if none
    landed, lifted: (2,) bool: a run started / ended this frame
    flight:         both feet off the ground this frame (a > flight_height)
    airborne:       a, the lower sole above the standing level (m)
    trusted:        False when the last frame was held (legs mislabelled: `crossed`)
    t:              time of the last update (s)
    """

    height: np.ndarray = field(default_factory=_zeros2)
    speed: np.ndarray = field(default_factory=_zeros2)
    travel: np.ndarray = field(default_factory=_zeros2)
    feet: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    knee: np.ndarray = field(default_factory=_zeros2)
    lift: np.ndarray = field(default_factory=_zeros2)
    in_contact: np.ndarray = field(default_factory=lambda: np.ones(2, dtype=bool))
    p_max: float = 0.04
    v_max: float = 0.5
    knee_threshold: np.ndarray = field(default_factory=lambda: np.full(2, 0.022))
    knee_base: np.ndarray | None = None
    knee_peak: np.ndarray = field(default_factory=_zeros2)
    prev_foot: np.ndarray | None = None
    run_start: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    landed: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    lifted: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    flight: bool = False
    airborne: float = 0.0
    trusted: bool = True
    t: float = 0.0

    @classmethod
    def initial(cls, settings: ContactSettings) -> ContactState:
        return cls(p_max=settings.p_max0, v_max=settings.v_max0,
                   knee_threshold=np.full(2, settings.knee_floor))


def faithful_contacts(h: np.ndarray, v: np.ndarray, p_max: Any, v_max: Any,
                      settings: ContactSettings) -> tuple[np.ndarray, Any, Any]:
    """The paper's rule (§3.2.1): the contact test, and eq. (5) when neither foot passes it.

    Returns (in_contact, p_max, v_max); the thresholds only ever go up.
    """
    if np.ndim(h) > 1:                       # (C, 2): C characters, thresholds (C,)
        contact = contact_test(h, v, p_max[:, None], v_max[:, None])
        need = ~contact.any(axis=-1)
        p_r, v_r = eq5_raise(h, v, settings.delta_p, settings.delta_v)
        p_max, v_max = np.where(need, p_r, p_max), np.where(need, v_r, v_max)
        return contact_test(h, v, p_max[:, None], v_max[:, None]), p_max, v_max
    contact = contact_test(h, v, p_max, v_max)
    if not contact.any():
        p_max, v_max = eq5_raise(h, v, settings.delta_p, settings.delta_v)
        contact = contact_test(h, v, p_max, v_max)
    return contact, p_max, v_max


def adaptive_contacts(h: np.ndarray, v: np.ndarray, lift: np.ndarray, was: np.ndarray, p_max: Any,
                      v_max: Any, k_thr: np.ndarray, flight: Any, dt: Any,
                      settings: ContactSettings) -> tuple[np.ndarray, Any, Any]:
    """The adaptive rule: decaying thresholds, the knee cue with hysteresis, eq. (5) outside flight.

    was: (2,) contact of the last frame (a lifted knee lands below knee_release x its threshold).
    Returns (in_contact, p_max, v_max).
    """
    s = settings
    batch = np.ndim(h) > 1                    # (C, 2): C characters, thresholds and flight (C,)
    p_max = decay_toward(p_max, s.p_floor, dt, s.threshold_halflife)
    v_max = decay_toward(v_max, s.v_floor, dt, s.threshold_halflife)
    if not batch:
        p_max, v_max = float(p_max), float(v_max)   # one character: floats, as before

    def test(p_max, v_max) -> np.ndarray:
        if batch:
            p_max, v_max = p_max[:, None], v_max[:, None]
        down = h < p_max
        if s.use_speed:
            down &= v < v_max
        if s.knee:
            down &= lift < np.where(was, k_thr, s.knee_release * k_thr)
        return down

    contact = test(p_max, v_max)
    if batch:
        need = ~contact.any(axis=-1) & ~np.asarray(flight)
        p_r, v_r = eq5_raise(h, v, s.delta_p, s.delta_v)
        p_max = np.where(need, np.maximum(p_r, s.p_floor), p_max)
        v_max = np.where(need, np.maximum(v_r, s.v_floor), v_max)
        return test(p_max, v_max), p_max, v_max
    if not contact.any() and not flight:
        # eq. (5): at least one foot should be down; raise, but only until the decay undoes it
        p_max, v_max = eq5_raise(h, v, s.delta_p, s.delta_v)
        p_max, v_max = max(p_max, s.p_floor), max(v_max, s.v_floor)
        contact = test(p_max, v_max)
    return contact, p_max, v_max


def contact_update(state: ContactState, settings: ContactSettings, foot: np.ndarray, height: np.ndarray,
                   knee: np.ndarray, airborne: float, t: float, dt: float, trusted: bool = True) -> ContactState:
    """One frame of contact detection; returns the new state (the input is not changed).

    foot: (2, 3) foot joint positions, height: (2,) sole heights, knee: (2,) knee travel k (m),
    airborne: the lower sole above the standing level (m), t: time (s), dt: time since the last frame.
    trusted: False for a frame whose legs the tracker mislabelled (`crossed`): the contacts, the
    thresholds and the knee baselines are held, no run starts or ends, only the clock moves on.
    `contact_updates` does the same for many characters at once.
    """
    return contact_updates([state], settings, np.asarray(foot, dtype=float)[None], np.asarray(height)[None],
                           np.asarray(knee)[None], [airborne], [t], [dt], [trusted])[0]


def contact_updates(states: list[ContactState], settings: ContactSettings, foot: np.ndarray, height: np.ndarray,
                    knee: np.ndarray, airborne, t, dt, trusted) -> list[ContactState]:
    """`contact_update` of C characters sharing the settings, in one pass over (C, 2) arrays:
    foot (C, 2, 3), height and knee (C, 2), airborne, t, dt, trusted (C,). The arithmetic runs in
    the compiled kernel (game.motion.kernels.contact_update) where numba is installed, else in
    `contact_arrays` (the reference); both give the same states."""
    s = settings
    foot = np.ascontiguousarray(foot, dtype=float)
    t_list = [float(x) for x in t]
    ok = [bool(x) for x in trusted]
    height, knee = np.ascontiguousarray(height, dtype=float), np.ascontiguousarray(knee, dtype=float)
    if len(states) == 1 and kernels.AVAILABLE:
        args = _one_character_args(states[0], foot, height, knee, float(airborne[0]), t_list[0], float(dt[0]))
    else:
        prev = np.array([f if st.prev_foot is None else st.prev_foot for st, f in zip(states, foot, strict=True)])
        args = (foot, prev, height, knee,
                np.array([_NO_BASE if st.knee_base is None else st.knee_base for st in states]),
                np.array([st.knee_peak for st in states]), np.array([st.in_contact for st in states]),
                np.array([float(st.p_max) for st in states]), np.array([float(st.v_max) for st in states]),
                np.array([st.knee_threshold for st in states]), np.array([st.run_start for st in states]),
                np.asarray(airborne, dtype=float), np.array(t_list), np.asarray(dt, dtype=float))
    if kernels.AVAILABLE:
        out_f, out_b = kernels.contact_update(*args, _params(s), s.mode == "faithful")
        return _states_of_rows(states, out_f, out_b, foot, args, t_list, ok)
    r = contact_arrays(*args, s)  # type: ignore[call-arg]  # args: the 14 arrays, either branch
    v, lift, base, peak, contact, p_max, v_max, k_thr, landed, lifted, run_start, travel, flight = r
    p_list, v_list, f_list, a_list = p_max.tolist(), v_max.tolist(), flight.tolist(), args[11].tolist()
    out = []
    for c, st in enumerate(states):
        if not ok[c]:
            out.append(_held(st, foot[c], t_list[c]))
            continue
        out.append(_state(height=args[2][c], speed=v[c], travel=travel[c], feet=foot[c], knee=args[3][c],
                          lift=lift[c], in_contact=contact[c], p_max=p_list[c], v_max=v_list[c],
                          knee_threshold=k_thr[c], knee_base=base[c], knee_peak=peak[c], prev_foot=foot[c],
                          run_start=run_start[c], landed=landed[c], lifted=lifted[c], flight=f_list[c],
                          airborne=a_list[c], t=t_list[c], trusted=True))
    return out


def _states_of_rows(states: list[ContactState], out_f: np.ndarray, out_b: np.ndarray, foot: np.ndarray,
                    args: tuple, t_list: list[float], ok: list[bool]) -> list[ContactState]:
    """The new states from kernels.contact_update's packed results, each field a view of its
    character's row (the layout of kernels.contact_results, read row by row: fewer slices)."""
    a_list = args[11].tolist()
    out = []
    for c, st in enumerate(states):
        if not ok[c]:
            out.append(_held(st, foot[c], t_list[c]))
            continue
        f, b, feet = out_f[c], out_b[c], foot[c]
        new = object.__new__(ContactState)              # (`_state`, inline: once per character and frame)
        new.__dict__.update(height=args[2][c], speed=f[0:2], travel=f[13:15], feet=feet, knee=args[3][c],
                            lift=f[2:4], in_contact=b[0:2], p_max=float(f[15]), v_max=float(f[16]),
                            knee_threshold=f[9:11], knee_base=f[4:7], knee_peak=f[7:9], prev_foot=feet,
                            run_start=f[11:13], landed=b[2:4], lifted=b[4:6], flight=bool(b[6]),
                            airborne=a_list[c], t=t_list[c], trusted=True)
        out.append(new)
    return out


def _state(**fields: Any) -> ContactState:
    """ContactState(**fields) of every field: the instance dict filled at once (no __init__ defaults)."""
    st = object.__new__(ContactState)
    vars(st).update(fields)
    return st


def _held(st: ContactState, foot: np.ndarray, t: float) -> ContactState:
    """The state of a held (untrusted) frame: no run starts or ends, only the clock moves on."""
    none = np.zeros(2, dtype=bool)
    return replace(st, landed=none, lifted=none, travel=np.zeros(2), t=t, prev_foot=foot, trusted=False)


_NO_BASE = np.full(3, np.nan)


def _one_character_args(st: ContactState, foot: np.ndarray, height: np.ndarray, knee: np.ndarray, airborne: float,
                        t: float, dt: float) -> tuple:
    """kernels.contact_update's arguments for one character (the batch's, C = 1): its state's
    arrays with the batch axis as views (`_one`), its five numbers as rows of one array."""
    numbers = np.array([float(st.p_max), float(st.v_max), airborne, t, dt])
    return (foot, foot if st.prev_foot is None else _one(st.prev_foot), height, knee,
            _one(_NO_BASE if st.knee_base is None else st.knee_base), _one(st.knee_peak), _one(st.in_contact),
            numbers[0:1], numbers[1:2], _one(st.knee_threshold), _one(st.run_start), numbers[2:3], numbers[3:4],
            numbers[4:5])


_FLOAT, _BOOL = np.dtype(np.float64), np.dtype(np.bool_)


def _one(a: np.ndarray) -> np.ndarray:
    """np.array([a]): a view with the batch axis where `a` is a contiguous array of a kernel dtype
    already (the kernel only reads it), else a copy."""
    if type(a) is np.ndarray and (a.dtype == _FLOAT or a.dtype == _BOOL) and a.flags.c_contiguous:
        return a[None]
    return np.array([a])


_PARAMS: dict[int, tuple[ContactSettings, np.ndarray]] = {}


def _params(s: ContactSettings) -> np.ndarray:
    """The settings' numbers in the order kernels.contact_update reads them (made once per settings
    object: found by identity, as hashing the nineteen fields for an lru_cache costs ~0.5 us)."""
    hit = _PARAMS.get(id(s))
    if hit is None:                 # (the entry holds s, so its id is not reused while the entry lives)
        if len(_PARAMS) >= 16:
            _PARAMS.clear()
        hit = _PARAMS[id(s)] = (s, np.array([
            s.decimals, s.delta_p, s.delta_v, s.p_floor, s.v_floor, s.threshold_halflife, float(s.use_speed),
            float(s.knee), s.knee_floor, s.knee_cap, s.knee_fraction, s.knee_release, s.knee_peak_halflife,
            s.knee_base_halflife, s.knee_low_halflife, s.flight_height], dtype=float))
    return hit[1]


def contact_arrays(foot, prev, h, knee, base, peak, was, p_max, v_max, k_thr_prev, run_start, airborne, t, dt,
                   settings: ContactSettings) -> tuple:
    """The arithmetic of `contact_updates` over (C, 2) arrays in NumPy (the kernel's reference):
    eq. (4), the knee lift, the contact rule of the mode, the runs, the travel."""
    s = settings
    v = eq4_foot_speed(foot, prev, dt[:, None], s.decimals)
    flight = airborne > s.flight_height
    lift, base = knee_lift(knee, base, dt, s.knee_low_halflife, s.knee_base_halflife)
    peak = decaying_peak(peak, lift, dt[:, None], s.knee_peak_halflife)
    if s.mode == "faithful":
        contact, p_max, v_max = faithful_contacts(h, v, p_max, v_max, s)
        k_thr = k_thr_prev
    else:
        k_thr = np.clip(s.knee_fraction * peak, s.knee_floor, s.knee_cap)
        contact, p_max, v_max = adaptive_contacts(h, v, lift, was, p_max, v_max, k_thr, flight, dt, s)
    landed, lifted, run_start = runs_update(contact, was, t[:, None], run_start)
    d = foot - prev
    travel = np.sqrt(np.einsum("cij,cij->ci", d, d))
    return v, lift, base, peak, contact, p_max, v_max, k_thr, landed, lifted, run_start, travel, flight
