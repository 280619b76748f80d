"""Two-bone inverse kinematics (hip - knee - ankle), vectorised over legs (and characters).

Glossary:
    a, b, c    world positions of the hip, knee and ankle
    t          the target for c
    l_ab, l_bc bone lengths (kept exactly)
    g_a, g_b   world rotations of hip and knee; the result is the world rotation changes that
               carry a, b, c onto a solution with c as near t as the bone lengths allow

The method is analytic (after Holden's "Simple Two Joint IK"): first the knee's interior angle is
set so that |c - a| equals |t - a| (law of cosines, clamped to the reachable range less `eps`),
bending in the leg's current plane so a knee never flips; then the whole leg swings about the hip
by the shortest arc that points a -> c at t.
"""

from __future__ import annotations

import numpy as np

from game.motion import kernels, quat


def _unit(v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), eps)


def two_bone_ik(a: np.ndarray, b: np.ndarray, c: np.ndarray, t: np.ndarray, g_a: np.ndarray,
                g_b: np.ndarray, eps: float = 1e-4, fallback_axis: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """New world rotations (..., 4) of the upper (a) and lower (b) joints so that c reaches t.

    All positions (..., 3), rotations (..., 4). The knee's bend axis is the normal of the plane
    (a, b, c); for a straight leg, `fallback_axis` (..., 3) (world; place_legs: the hip's KNEE_HINGE) is used:
    the knee bends so that (a - b) x (c - b) points along it.
    Targets beyond reach straighten the leg toward them (less `eps` of the full length).
    Runs the compiled kernel (game.motion.kernels.two_bone_ik: ~1/20 of the NumPy time for two
    legs) where numba is installed, else `two_bone_ik_numpy`; both give the same rotations.
    """
    if not kernels.AVAILABLE:
        return two_bone_ik_numpy(a, b, c, t, g_a, g_b, eps, fallback_axis)
    fb = np.zeros(3) if fallback_axis is None else fallback_axis
    args = [np.asarray(x, dtype=float) for x in (a, b, c, t, g_a, g_b, fb)]
    shape = np.broadcast_shapes(*(x.shape[:-1] for x in args))
    flat = [kernels.as_batch(x, shape) for x in args]
    out_a, out_b = kernels.two_bone_ik(*flat[:6], float(eps), flat[6], fallback_axis is not None)
    return out_a.reshape(*shape, 4), out_b.reshape(*shape, 4)


def two_bone_ik_numpy(a: np.ndarray, b: np.ndarray, c: np.ndarray, t: np.ndarray, g_a: np.ndarray,
                      g_b: np.ndarray, eps: float = 1e-4, fallback_axis: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """`two_bone_ik` in NumPy (the reference of the compiled kernel)."""
    l_ab = np.linalg.norm(b - a, axis=-1)
    l_bc = np.linalg.norm(c - b, axis=-1)
    l_at = np.clip(np.linalg.norm(t - a, axis=-1), eps, l_ab + l_bc - eps)
    ba, bc = a - b, c - b
    # the knee's interior angle now and the one that makes |c - a| = |t - a| (law of cosines)
    now = np.arccos(np.clip(np.sum(_unit(ba) * _unit(bc), axis=-1), -1.0, 1.0))
    want = np.arccos(np.clip((l_ab ** 2 + l_bc ** 2 - l_at ** 2) / (2.0 * l_ab * l_bc), -1.0, 1.0))
    # rotating bc about ba x bc by a positive angle opens the knee
    n = quat.cross(ba, bc)
    if fallback_axis is not None:
        straight = np.linalg.norm(n, axis=-1, keepdims=True) < 1e-6 * (l_ab * l_bc)[..., None]
        n = np.where(straight, fallback_axis, n)
    r1 = quat.from_axis_angle(_unit(n), want - now)
    c1 = b + quat.rotate(r1, bc)
    # then the whole leg swings about the hip so that a -> c points at t
    r2 = quat.between(c1 - a, t - a)
    return quat.normalize(quat.mul(r2, g_a)), quat.normalize(quat.mul(r2, quat.mul(r1, g_b)))


def soft_floor(sole: np.ndarray, allowance: float) -> np.ndarray:
    """Sole heights (...) above the ground (y = 0) put onto a soft floor: unchanged at or above the
    ground; below it -a (1 - exp(s / a)), which meets the identity with the same slope at s = 0
    (C1: a foot sinking into the ground is caught without a kink) and never goes below -a
    (a = `allowance`, m; a <= 0 clamps hard at 0)."""
    s = np.asarray(sole, dtype=float)
    if allowance <= 0.0:
        return np.maximum(s, 0.0)
    return np.where(s >= 0.0, s, -allowance * -np.expm1(np.minimum(s, 0.0) / allowance))


def place_legs(g_rot: np.ndarray, g_pos: np.ndarray, hips: np.ndarray, knees: np.ndarray, feet: np.ndarray,
               offsets: np.ndarray, target: np.ndarray, below: np.ndarray, side: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """A pose (g_rot (J, 4), g_pos (J, 3), world) with its legs solved by `two_bone_ik` so each foot
    joint reaches target (L, 3): the hip and knee rotations replaced (a straight leg bends about its
    hip's kernels.KNEE_HINGE, so forward), knee and foot re-placed from their rest `offsets`
    (J, 3), and the joints `below` each foot (`side`: which foot) carried along with it. New arrays;
    the input is not changed. One compiled call where numba is installed (game.motion.kernels.place_legs)."""
    if kernels.AVAILABLE:
        return kernels.place_legs(kernels.as_batch(g_rot, g_rot.shape[:-1]), kernels.as_batch(g_pos, g_pos.shape[:-1]),
                                  *(np.asarray(x, dtype=np.int64) for x in (hips, knees, feet)),
                                  np.ascontiguousarray(offsets[knees], dtype=float),
                                  np.ascontiguousarray(offsets[feet], dtype=float),
                                  kernels.as_batch(target, target.shape[:-1]), np.asarray(below, dtype=np.int64),
                                  np.asarray(side, dtype=np.int64))
    return place_legs_numpy(g_rot, g_pos, hips, knees, feet, offsets, target, below, side)


def place_legs_numpy(g_rot: np.ndarray, g_pos: np.ndarray, hips: np.ndarray, knees: np.ndarray, feet: np.ndarray,
                     offsets: np.ndarray, target: np.ndarray, below: np.ndarray, side: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """`place_legs` in NumPy (the kernel's reference)."""
    side_axis = quat.rotate(g_rot[hips], kernels.KNEE_HINGE)
    h_rot, k_rot = two_bone_ik_numpy(g_pos[hips], g_pos[knees], g_pos[feet], target, g_rot[hips], g_rot[knees],
                                     fallback_axis=side_axis)
    g_rot = g_rot.copy()
    g_pos = g_pos.copy()
    g_rot[hips], g_rot[knees] = h_rot, k_rot
    knee_p = g_pos[hips] + quat.rotate(h_rot, offsets[knees])
    foot_p = knee_p + quat.rotate(k_rot, offsets[feet])
    g_pos[below] += (foot_p - g_pos[feet])[side]
    g_pos[knees], g_pos[feet] = knee_p, foot_p
    return g_rot, g_pos
