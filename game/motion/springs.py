"""Halflife springs and inertialization (after Daniel Holden's spring-roll-call and
Motion-Matching code): frame-rate independent smoothing of transitions.

Glossary:
    halflife   time (s) for a spring's offset to halve (the intuitive parameter)
    damping y  of a critically damped spring with that halflife: y = 4 ln 2 / halflife / 2
    offset     inertialization keeps the difference (source pose - destination pose) at a switch
               and decays it to zero, so the output stays continuous while the destination plays
"""

from __future__ import annotations

import math

import numpy as np

from game.motion import kernels, quat

LN2 = float(np.log(2.0))


def halflife_to_damping(halflife: float, eps: float = 1e-5) -> float:
    """Holden's `halflife_to_damping`: 4 ln 2 / halflife (the spring's full damping)."""
    return (4.0 * LN2) / (halflife + eps)


def decay_spring(x: np.ndarray, v: np.ndarray, halflife: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Holden's `decay_spring_damper_exact`: a critically damped spring pulling x (and its
    velocity v) to zero, exact for any dt. Returns the new (x, v)."""
    y = halflife_to_damping(halflife) / 2.0
    j1 = v + x * y
    e = math.exp(-y * dt)
    return e * (x + j1 * dt), e * (v - j1 * y * dt)


def spring_to(x: np.ndarray, v: np.ndarray, goal: np.ndarray, halflife: float,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A critically damped spring moving x toward `goal` (Holden's `simple_spring_damper_exact`)."""
    goal = np.asarray(goal, dtype=float)
    off, v = decay_spring(np.asarray(x, dtype=float) - goal, np.asarray(v, dtype=float), halflife, dt)
    return goal + off, v


def spring_to_float(x: float, v: float, goal: float, halflife: float, dt: float) -> tuple[float, float]:
    """`spring_to` of one float (the same operations, so the same value): per tick without NumPy
    calls on a 2-element array."""
    y = halflife_to_damping(halflife) / 2.0
    off = x - goal
    j1 = v + off * y
    e = math.exp(-y * dt)
    return goal + e * (off + j1 * dt), e * (v - j1 * y * dt)


def rotation_offset(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Inertialization offset (..., 3) rotation vectors taking dst onto src: log(src · dst^-1).

    At a cycle switch on the splice's joints, (M, 4) each: the compiled kernel
    (kernels.rotation_offset, ~15x faster) where numba is installed, else the NumPy form."""
    src, dst = np.asarray(src, dtype=float), np.asarray(dst, dtype=float)
    if kernels.AVAILABLE and src.ndim == 2 and src.shape == dst.shape and src.shape[1] == 4:
        return kernels.rotation_offset(np.ascontiguousarray(src), np.ascontiguousarray(dst))
    return rotation_offset_numpy(src, dst)


def rotation_offset_numpy(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """`rotation_offset` in NumPy (the kernel's reference; any broadcasting shapes)."""
    return quat.to_rotvec(quat.mul(src, quat.conj(quat.align_hemisphere(dst, src))))


def apply_rotation_offset(offset: np.ndarray, q: np.ndarray) -> np.ndarray:
    """exp(offset) · q: the destination rotations with the decaying offset applied.

    Per tick on the splice's joints: the compiled kernel (game.motion.kernels.apply_rotation_offset,
    ~6x faster for 12 joints) where numba is installed and the shapes match, else the NumPy form."""
    offset = np.asarray(offset, dtype=float)
    q = np.asarray(q, dtype=float)
    if kernels.AVAILABLE and offset.ndim == 2 and q.shape == (*offset.shape[:-1], 4):
        return kernels.apply_rotation_offset(kernels.as_batch(offset, offset.shape[:-1]),
                                             kernels.as_batch(q, q.shape[:-1]))
    return apply_rotation_offset_numpy(offset, q)


def decay_and_apply(offset_rot: np.ndarray, offset_vel: np.ndarray, offset_pos: np.ndarray,
                    offset_pos_vel: np.ndarray, halflife: float, dt: float, rot: np.ndarray, prot: np.ndarray,
                    ppos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One tick of inertialization, in place: the offsets (rotation vectors (M, 3) and the pelvis
    position (3,), with their velocities: float arrays the caller owns) decay in their arrays
    (`decay_spring`), then are applied to the destination pose: rotations (M - 1, 4) and pelvis
    rotation (4,) by `apply_rotation_offset`, pelvis position (3,) plus its offset.

    Returns (rotations (M - 1, 4), pelvis rotation (4,), pelvis position (3,)). One compiled call
    where numba is installed (kernels.decay_and_apply; `decay_and_apply_numpy` is its reference)."""
    if kernels.AVAILABLE and offset_rot.shape == offset_vel.shape == (len(rot) + 1, 3):
        y = halflife_to_damping(halflife) / 2.0
        q, pelvis_pos = kernels.decay_and_apply(
            offset_rot, offset_vel, offset_pos, offset_pos_vel, y, math.exp(-y * dt), dt,
            np.ascontiguousarray(rot, dtype=float), np.ascontiguousarray(prot, dtype=float),
            np.ascontiguousarray(ppos, dtype=float))
        return q[:-1], q[-1], pelvis_pos
    return decay_and_apply_numpy(offset_rot, offset_vel, offset_pos, offset_pos_vel, halflife, dt, rot, prot, ppos)


def decay_and_apply_numpy(offset_rot: np.ndarray, offset_vel: np.ndarray, offset_pos: np.ndarray,
                          offset_pos_vel: np.ndarray, halflife: float, dt: float, rot: np.ndarray, prot: np.ndarray,
                          ppos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`decay_and_apply` in NumPy (the kernel's reference; the offsets decay in place as well)."""
    offset_rot[...], offset_vel[...] = decay_spring(offset_rot, offset_vel, halflife, dt)
    offset_pos[...], offset_pos_vel[...] = decay_spring(offset_pos, offset_pos_vel, halflife, dt)
    q = apply_rotation_offset(offset_rot, np.concatenate([rot, prot[None]], axis=0))
    return q[:-1], q[-1], ppos + offset_pos


def apply_rotation_offset_numpy(offset: np.ndarray, q: np.ndarray) -> np.ndarray:
    """`apply_rotation_offset` in NumPy (the kernel's reference; any broadcasting shapes)."""
    return quat.mul(quat.from_rotvec(offset), q)
