"""Bone matrices from a pose, and linear blend skinning on the CPU.

`bone_matrices(body, rotations, positions)` is the retargeting step of every drawn frame: the
character's final pose (GlobalPose: world rotations (..., J, 4) and positions (..., J, 3)) ->
(..., B, 3, 4) affine matrices, one per rig bone, taking the fitted rest mesh to the posed one
(game.body.fit says how each bone follows the skeleton). `skin` applies them (LBS: each vertex
moved by the weighted sum of its bones' matrices); it is what the vertex shader computes
(game/render/skin_scene.py) and its test oracle. `skin_dq` is dual-quaternion skinning, kept to
compare against LBS where limbs twist (docs/rendering.md: the candy-wrapper check).
"""

from __future__ import annotations

import numpy as np

from game.motion import quat


GROUND_BAND = (0.001, 0.006)      # m: a planted sole's lowest point is kept this far above the floor
FLATTEN_STEPS = 33                 # candidates from the pose's tilt to a flat foot
PITCH_STEPS = np.radians(np.arange(-20.0, 20.01, 0.5))   # candidate heel-down / toe-down pivots


def bone_matrices(body, rotations: np.ndarray, positions: np.ndarray, planted: np.ndarray | None = None
                  ) -> np.ndarray:
    """(..., B, 3, 4) skinning matrices for poses given as world joint rotations (..., J, 4) and
    positions (..., J, 3); `planted` (..., 2) bool: the feet to put on the floor (`ground_feet`)."""
    rotations = np.asarray(rotations, dtype=float)
    positions = np.asarray(positions, dtype=float)
    lead = rotations.shape[:-2]
    n = len(body.bone_names)
    m = np.zeros((*lead, n, 3, 4))
    for i in body.order:                                  # mapped bones, parents first
        r = quat.to_matrix(quat.mul(rotations[..., body.joint[i], :], body.align[i]))      # (..., 3, 3)
        p = body.parent[i]
        if p < 0:
            at = positions[..., body.joint[i], :]
        else:                                             # where the parent bone carries this head
            at = np.einsum("...ij,j->...i", m[..., p, :, :3], body.head[i]) + m[..., p, :, 3]
        m[..., i, :, :3] = r
        m[..., i, :, 3] = at - np.einsum("...ij,j->...i", r, body.head[i])
    if planted is not None and np.any(planted):
        ground_feet(body, m, np.asarray(planted, dtype=bool))
    return m[..., body.driver, :, :]


def _pivots(tilt: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """(..., C, 3, 3) candidate corrections: toward flat by FLATTEN_STEPS fractions of `tilt`
    (..., 4), then pivots about `lateral` (..., 3) by PITCH_STEPS."""
    t = np.linspace(0.0, 1.0, FLATTEN_STEPS)
    flat = quat.slerp(quat.identity(tilt.shape[:-1])[..., None, :], tilt[..., None, :], t)
    pitch = quat.from_axis_angle(lateral[..., None, :], PITCH_STEPS)
    return quat.to_matrix(np.concatenate([flat, pitch], axis=-2))


def ground_feet(body, m: np.ndarray, planted: np.ndarray) -> None:
    """Put each planted foot's sole on the floor (y = 0), in place on the mapped bones' matrices
    m (..., B, 3, 4).

    The mocap's planted feet are not quite flat on the floor: a few degrees of pitch and roll
    with the ankle at its sole height push the heel or an edge up to 1.2 cm under it, and at
    late stance the ankle rises with the foot still level, leaving it 1.5 cm in the air. A
    planted foot is turned about its ankle by the smallest correction that leaves its sole's
    lowest point within GROUND_BAND above the floor: toward flat (the pose's tilt undone in
    FLATTEN_STEPS), or pivoted on the heel or the toes about its lateral axis (PITCH_STEPS);
    where even a flat foot is under the floor (an ankle below its sole height) it is lifted.
    Feet not planted, and planted soles already in the band, are untouched."""
    lo, hi = GROUND_BAND
    for side, foot in enumerate(body.feet):
        mask = planted[..., side]
        if not np.any(mask):
            continue
        sole = body.positions[body.sole == side].astype(float) - body.head[foot]          # (N, 3)
        r, t = m[mask][:, foot, :, :3], m[mask][:, foot, :, 3]                          # (K, 3, 3), (K, 3)
        ankle = np.einsum("kij,j->ki", r, body.head[foot]) + t
        up = r[:, :, 1]                                   # the foot's up (its rest frame is flat)
        tilt = quat.between(up, np.broadcast_to([0.0, 1.0, 0.0], up.shape))
        lateral = r[:, :, 0] * [1.0, 0.0, 1.0]
        lateral /= np.maximum(np.linalg.norm(lateral, axis=-1, keepdims=True), 1e-9)
        c = _pivots(tilt, lateral)                                                     # (K, C, 3, 3)
        posed = np.einsum("kij,nj->kni", r, sole)                                      # (K, N, 3)
        low = ankle[:, None, 1] + np.min(np.einsum("kcij,knj->kcni", c[..., 1:2, :], posed)[..., 0], axis=-1)
        ok = (low >= lo) & (low <= hi)
        tilted = quat.angle_between(tilt, quat.identity(tilt.shape[:-1]))
        angle = np.concatenate([np.linspace(0.0, 1.0, FLATTEN_STEPS)[None] * tilted[:, None],
                                np.broadcast_to(np.abs(PITCH_STEPS), (len(r), len(PITCH_STEPS)))], axis=1)
        # the smallest correction in the band; else the flattest (lifted onto the floor if under
        # it) or, hovering beyond every pivot, the lowest
        cost = np.where(ok, angle, np.inf)
        best = np.argmin(cost, axis=1)
        none = ~np.isfinite(cost[np.arange(len(r)), best])
        under = low[:, FLATTEN_STEPS - 1] < lo
        best = np.where(none & under, FLATTEN_STEPS - 1, np.where(none, np.argmin(low, axis=1), best))
        lift = np.where(none & under, lo - low[np.arange(len(r)), best], 0.0)
        k = np.arange(len(r))
        cr = c[k, best]                                                                 # (K, 3, 3)
        r2 = np.einsum("kij,kjl->kil", cr, r)
        t2 = ankle + lift[:, None] * [0.0, 1.0, 0.0] - np.einsum("kij,j->ki", r2, body.head[foot])
        sub = m[mask]
        sub[:, foot, :, :3], sub[:, foot, :, 3] = r2, t2
        m[mask] = sub


def skin(positions: np.ndarray, joints: np.ndarray, weights: np.ndarray, matrices: np.ndarray,
         normals: np.ndarray | None = None) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Linear blend skinning: (..., V, 3) posed positions (and unit normals, if given) of rest
    `positions` (V, 3) with `joints`, `weights` (V, 4) under `matrices` (..., B, 3, 4)."""
    blend = np.einsum("vk,...vkij->...vij", weights, matrices[..., joints, :, :])          # (..., V, 3, 4)
    out = np.einsum("...vij,vj->...vi", blend[..., :3], positions) + blend[..., 3]
    if normals is None:
        return out
    n = np.einsum("...vij,vj->...vi", blend[..., :3], normals)
    return out, n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)


def skin_dq(positions: np.ndarray, joints: np.ndarray, weights: np.ndarray, matrices: np.ndarray) -> np.ndarray:
    """Dual-quaternion skinning (Kavan et al. 2007) of the same inputs as `skin` (rigid bone
    matrices only): blends rotations as unit dual quaternions, so a twisting limb keeps its girth."""
    r = quat.from_matrix(matrices[..., :3])                                   # (..., B, 4)
    t = matrices[..., 3]
    d = 0.5 * quat.mul(np.concatenate([np.zeros((*t.shape[:-1], 1)), t], axis=-1), r)
    rj, dj = r[..., joints, :], d[..., joints, :]                           # (..., V, 4, 4)
    sign = np.sign(np.sum(rj * rj[..., :1, :], axis=-1, keepdims=True))     # one hemisphere per vertex
    sign[sign == 0] = 1.0
    w = weights[..., None] * sign
    br, bd = np.sum(w * rj, axis=-2), np.sum(w * dj, axis=-2)
    norm = np.linalg.norm(br, axis=-1, keepdims=True)
    br, bd = br / norm, bd / norm
    tr = 2.0 * quat.mul(bd, quat.conj(br))[..., 1:]
    return quat.rotate(br, positions) + tr
