"""Forward kinematics and its inverse over a parent array, vectorised over depth levels.

Glossary:
    parents  (J,) int, parents[0] == -1 and parents[i] < i (root first)
    levels   tuple of index arrays: the joints at depth 1, 2, ... (the root, depth 0, is not listed)
    local_rot (..., J, 4) joint rotations relative to the parent (the root's: relative to the world)
    local_pos (..., J, 3) joint positions relative to the parent in the parent's frame (the
             offsets; the root's entry is the root's world position)
    global_rot, global_pos  the same in world space

Loops run over depth levels (about 8 for a human), never over joints, and every leading axis
(frames, characters) is carried through in one call.
"""

from __future__ import annotations

import numpy as np

from game.motion import kernels, quat


def check_parents(parents: np.ndarray) -> None:
    """Raise ValueError unless parents[0] == -1 and every parent comes before its child."""
    parents = np.asarray(parents)
    j = len(parents)
    if j == 0 or parents[0] != -1:
        raise ValueError("parents[0] must be -1 (the root comes first)")
    if j > 1 and not np.all((parents[1:] >= 0) & (parents[1:] < np.arange(1, j))):
        raise ValueError("parents must be sorted root-first: 0 <= parents[i] < i for i > 0")


def depth_levels(parents: np.ndarray) -> tuple[np.ndarray, ...]:
    """Group joints by depth below the root: returns the index arrays of depth 1, 2, ..."""
    parents = np.asarray(parents)
    check_parents(parents)
    depth = np.zeros(len(parents), dtype=int)
    for i in range(1, len(parents)):          # once per skeleton, not per tick
        depth[i] = depth[parents[i]] + 1
    return tuple(np.flatnonzero(depth == d) for d in range(1, int(depth.max(initial=0)) + 1))


def forward(local_rot: np.ndarray, local_pos: np.ndarray, parents: np.ndarray,
            levels: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Local -> global rotations and positions; (..., J, 4), (..., J, 3) in, the same shapes out.

    g_pos[i] = g_rot[p] · local_pos[i] + g_pos[p],  g_rot[i] = g_rot[p] · local_rot[i].
    Runs the compiled kernel (game.motion.kernels.forward: ~30x faster for one pose) where numba
    is installed, else `forward_numpy`; both give the same result.
    """
    if not kernels.AVAILABLE:
        return forward_numpy(local_rot, local_pos, parents, levels)
    local_rot = np.asarray(local_rot, dtype=float)
    local_pos = np.asarray(local_pos, dtype=float)
    shape = local_rot.shape[:-1]
    if local_pos.shape[:-1] != shape:       # (np.broadcast_shapes costs ~10 us: only when needed)
        shape = np.broadcast_shapes(shape, local_pos.shape[:-1])
    if len(shape) == 0 or shape[-1] == 0:
        return forward_numpy(local_rot, local_pos, parents, levels)
    batch = (-1, shape[-1])
    g_rot, g_pos = kernels.forward(kernels.as_batch(local_rot, shape).reshape(*batch, 4),
                                   kernels.as_batch(local_pos, shape).reshape(*batch, 3),
                                   np.asarray(parents, dtype=np.int64))
    return g_rot.reshape(*shape, 4), g_pos.reshape(*shape, 3)


def forward_numpy(local_rot: np.ndarray, local_pos: np.ndarray, parents: np.ndarray,
                  levels: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """`forward` in NumPy, looping over depth levels (the reference of the compiled kernel)."""
    local_rot = np.asarray(local_rot, dtype=float)
    local_pos = np.asarray(local_pos, dtype=float)
    shape = local_rot.shape[:-1]
    if local_pos.shape[:-1] != shape:       # (np.broadcast_shapes costs ~10 us: only when needed)
        shape = np.broadcast_shapes(shape, local_pos.shape[:-1])
    g_rot = np.array(np.broadcast_to(local_rot, (*shape, 4)))
    g_pos = np.array(np.broadcast_to(local_pos, (*shape, 3)))
    for idx in levels:
        p = parents[idx]
        pr = g_rot[..., p, :]
        g_pos[..., idx, :] = quat.rotate(pr, g_pos[..., idx, :]) + g_pos[..., p, :]
        g_rot[..., idx, :] = quat.mul(pr, g_rot[..., idx, :])
    return g_rot, g_pos


def forward_positions(local_rot: np.ndarray, local_pos: np.ndarray, parents: np.ndarray,
                      levels: tuple[np.ndarray, ...]) -> np.ndarray:
    """Only the global positions of `forward`."""
    return forward(local_rot, local_pos, parents, levels)[1]


def to_local(global_rot: np.ndarray, global_pos: np.ndarray,
             parents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of `forward`: global -> local rotations and positions (the root keeps its global).

    local_rot[i] = inv(g_rot[p]) · g_rot[i],  local_pos[i] = inv(g_rot[p]) · (g_pos[i] - g_pos[p]).
    """
    global_rot = np.asarray(global_rot, dtype=float)
    global_pos = np.asarray(global_pos, dtype=float)
    local_rot = global_rot.copy()
    local_pos = global_pos.copy()
    p = np.asarray(parents)[1:]
    inv_parent = quat.conj(global_rot[..., p, :])
    local_rot[..., 1:, :] = quat.mul(inv_parent, global_rot[..., 1:, :])
    local_pos[..., 1:, :] = quat.rotate(inv_parent, global_pos[..., 1:, :] - global_pos[..., p, :])
    return local_rot, local_pos


def local_rotations(global_rot: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Only the local rotations of `to_local` (eq. 1 applied to every joint at once)."""
    global_rot = np.asarray(global_rot, dtype=float)
    out = global_rot.copy()
    p = np.asarray(parents)[1:]
    out[..., 1:, :] = quat.inv_mul(global_rot[..., p, :], global_rot[..., 1:, :])
    return out


def bone_lengths(global_pos: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """(..., J-1) distances between each non-root joint and its parent."""
    global_pos = np.asarray(global_pos, dtype=float)
    p = np.asarray(parents)[1:]
    return np.linalg.norm(global_pos[..., 1:, :] - global_pos[..., p, :], axis=-1)


def children(parents: np.ndarray) -> list[list[int]]:
    """Child lists per joint (for tools that walk the tree once; not for per-tick code)."""
    out: list[list[int]] = [[] for _ in range(len(parents))]
    for i, p in enumerate(np.asarray(parents)[1:], start=1):
        out[int(p)].append(i)
    return out
