"""Compiled kernels (numba) for the per-tick hot spots that pure NumPy cannot make fast enough.

At one character the per-tick arrays are tiny (13-22 joints), and NumPy's cost there is its
per-call overhead (1-10 us a call), not arithmetic: forward kinematics is ~6 calls per depth
level, the retargeting solver ~150 calls. Measured on the project machine (docs/performance.md,
tests/bench/test_bench_pipeline.py):

    kinematics.forward (13 joints)        NumPy ~60 us     kernel ~2 us
    retarget.solve_from_positions (13)    NumPy ~350 us    kernel ~4 us

and the pipeline target (<= 300 us per character per tick for all systems, issue 7) cannot be met
while these two alone take 400+ us. Each kernel is the same maths as the NumPy function it
replaces (named in its docstring), which stays the reference: tests/motion/test_kernels.py checks
that both agree on random and real input. Kernels are compiled once and cached on disk
(cache=True; start-up loads them in milliseconds); where numba is not installed `AVAILABLE` is
False and the callers use the NumPy references.

Everything here works on contiguous float64 arrays with a leading batch axis (characters or
frames) and loops over joints in compiled code, which is what a compiled kernel is for.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

try:                                            # pragma: no cover (the import either works or not)
    import numba

    AVAILABLE = True
except ImportError:                             # pragma: no cover
    numba = None  # type: ignore[assignment]
    AVAILABLE = False


def _njit(fn):
    """numba.njit with the on-disk cache; the plain function where numba is missing."""
    if not AVAILABLE:
        return fn
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


# The knee's hinge in its hip's frame: the characters' bent knees (the default humanoid's and Bandai's,
# every bent leg-frame of their walks) have (hip - knee) x (ankle - knee) along it. A straight leg
# bends about it (place_legs) and a knee bent against it is bent backward (forward_knees).
KNEE_HINGE = np.array([-1.0, 0.0, 0.0])
KNEE_HINGE.flags.writeable = False

# kernels every walking tick calls (the splice, foot locking, contacts, the walk and action gestures): loading a
# scenario already compiles others (forward kinematics, the retargeting solver)
TICK_KERNELS = ("sample_blend", "decay_and_apply", "foot_lock", "place_legs", "place_legs_rows", "contact_update",
                "swing_update", "local_rows", "mocap_feet_heights", "action_frames", "forward_knees")


def compiled_on_disk(dirs: list[Path] | None = None, names: tuple[str, ...] = TICK_KERNELS) -> bool:
    """Whether the kernels `names` are in numba's on-disk cache already (an index file each, in
    the package's __pycache__ or NUMBA_CACHE_DIR): a fresh clone has none, and its first run
    compiles them as they are first called (~20 s on the project machine, then milliseconds to
    load). True without numba (nothing to compile)."""
    if not AVAILABLE:
        return True
    if dirs is None:
        dirs = [Path(__file__).parent / "__pycache__"]
        if os.environ.get("NUMBA_CACHE_DIR"):
            dirs.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    stem = Path(__file__).stem
    found = {p.name.split("-")[0] for d in dirs if Path(d).is_dir() for p in Path(d).rglob(f"{stem}.*.nbi")}
    return all(f"{stem}.{n}" in found for n in names)


def as_batch(x: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """x broadcast to `shape` (its last axis kept) as a writable, C-contiguous float64 array with
    one batch axis, (prod(shape), k): one compiled signature per kernel (numba compiles again for
    read-only or non-contiguous arrays)."""
    x = np.asarray(x, dtype=float)
    if x.shape[:-1] != shape:
        x = np.broadcast_to(x, (*shape, x.shape[-1]))
    x = x.reshape(-1, x.shape[-1])
    if not (x.flags.c_contiguous and x.flags.writeable):
        x = np.array(x, order="C")
    return x


# -- scalar quaternion and vector helpers (inlined by numba) ----------------------------------------

@_njit
def _qmul(a, b, out):
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@_njit
def _qrot(q, v, out):
    """v + 2w (u x v) + 2 u x (u x v), as quat.rotate."""
    w, ux, uy, uz = q[0], q[1], q[2], q[3]
    tx = 2.0 * (uy * v[2] - uz * v[1])
    ty = 2.0 * (uz * v[0] - ux * v[2])
    tz = 2.0 * (ux * v[1] - uy * v[0])
    out[0] = v[0] + w * tx + (uy * tz - uz * ty)
    out[1] = v[1] + w * ty + (uz * tx - ux * tz)
    out[2] = v[2] + w * tz + (ux * ty - uy * tx)


@_njit
def _unit(v, out, eps):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    n = max(n, eps)
    out[0] = v[0] / n
    out[1] = v[1] / n
    out[2] = v[2] / n


@_njit
def _cross(a, b, out):
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0], out[1], out[2] = x, y, z


@_njit
def _frame(ax, ay, az, bx, by, bz):
    """retarget.triad's frame: e1 = a/|a|, e2 = the part of b across e1, normalised, e3 = e1 x e2
    (as nine floats: no allocation per segment)."""
    n = max(math.sqrt(ax * ax + ay * ay + az * az), 1e-9)
    e1x, e1y, e1z = ax / n, ay / n, az / n
    d = bx * e1x + by * e1y + bz * e1z
    rx, ry, rz = bx - d * e1x, by - d * e1y, bz - d * e1z
    n = max(math.sqrt(rx * rx + ry * ry + rz * rz), 1e-9)
    e2x, e2y, e2z = rx / n, ry / n, rz / n
    return (e1x, e1y, e1z, e2x, e2y, e2z,
            e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x)


@_njit
def _from_matrix9(m00, m01, m02, m10, m11, m12, m20, m21, m22, out):
    """quat.from_matrix for one matrix: Shepperd's method, normalised, canonical (w >= 0)."""
    trace = m00 + m11 + m22
    if trace > 0.0:
        pick = 0
    else:
        pick, best = 0, trace
        if m00 > best:
            pick, best = 1, m00
        if m11 > best:
            pick, best = 2, m11
        if m22 > best:
            pick = 3
    if pick == 0:
        s = math.sqrt(max(1.0 + trace, 1e-300)) * 2.0
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif pick == 1:
        s = math.sqrt(max(1.0 + m00 - m11 - m22, 1e-300)) * 2.0
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif pick == 2:
        s = math.sqrt(max(1.0 + m11 - m00 - m22, 1e-300)) * 2.0
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = math.sqrt(max(1.0 + m22 - m00 - m11, 1e-300)) * 2.0
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n < 1e-12:
        w, x, y, z, n = 1.0, 0.0, 0.0, 0.0, 1.0
    sign = -1.0 if w < 0.0 else 1.0
    out[0], out[1], out[2], out[3] = sign * w / n, sign * x / n, sign * y / n, sign * z / n


@_njit
def _triad(a_obs, b_obs, a_rest, b_rest, out):
    """retarget.triad for one segment: frame(a_obs, b_obs) . frame(a_rest, b_rest)^T -> quaternion
    (the 3x3 product written out: through BLAS it costs ~1 us)."""
    o = _frame(a_obs[0], a_obs[1], a_obs[2], b_obs[0], b_obs[1], b_obs[2])
    r = _frame(a_rest[0], a_rest[1], a_rest[2], b_rest[0], b_rest[1], b_rest[2])
    # columns e_k of each frame are o[3k:3k+3]; m[i, j] = sum_k o_k[i] r_k[j]
    m00 = o[0] * r[0] + o[3] * r[3] + o[6] * r[6]
    m01 = o[0] * r[1] + o[3] * r[4] + o[6] * r[7]
    m02 = o[0] * r[2] + o[3] * r[5] + o[6] * r[8]
    m10 = o[1] * r[0] + o[4] * r[3] + o[7] * r[6]
    m11 = o[1] * r[1] + o[4] * r[4] + o[7] * r[7]
    m12 = o[1] * r[2] + o[4] * r[5] + o[7] * r[8]
    m20 = o[2] * r[0] + o[5] * r[3] + o[8] * r[6]
    m21 = o[2] * r[1] + o[5] * r[4] + o[8] * r[7]
    m22 = o[2] * r[2] + o[5] * r[5] + o[8] * r[8]
    _from_matrix9(m00, m01, m02, m10, m11, m12, m20, m21, m22, out)


# -- forward kinematics ----------------------------------------------------------------------------

@_njit
def forward(local_rot, local_pos, parents):
    """kinematics.forward over (B, J, 4), (B, J, 3) contiguous float64 arrays (parents sorted
    root-first), one joint after another: g_pos[i] = g_rot[p] . local_pos[i] + g_pos[p],
    g_rot[i] = g_rot[p] . local_rot[i]."""
    nb, nj = local_rot.shape[0], local_rot.shape[1]
    g_rot = local_rot.copy()
    g_pos = local_pos.copy()
    v = np.empty(3)
    for b in range(nb):
        for i in range(1, nj):
            p = parents[i]
            _qrot(g_rot[b, p], local_pos[b, i], v)
            g_pos[b, i, 0] = v[0] + g_pos[b, p, 0]
            g_pos[b, i, 1] = v[1] + g_pos[b, p, 1]
            g_pos[b, i, 2] = v[2] + g_pos[b, p, 2]
            _qmul(g_rot[b, p], local_rot[b, i], g_rot[b, i])
    return g_rot, g_pos


# -- retargeting: the segment solver ---------------------------------------------------------------

KIND_CODE = {"pelvis": 0, "chest": 1, "head": 2, "upper": 3, "lower": 4, "foot": 5}
PASS_OF_KIND = (0, 0, 1, 1, 2, 2)     # retarget.solve_from_positions' three passes


@_njit
def _hinge_axis(u, lower, fallback, out):
    """retarget.hinge_axis for one limb (straight 10 degrees, bent 25 degrees), in scalars."""
    straight, bent = math.radians(10.0), math.radians(25.0)
    cx = u[1] * lower[2] - u[2] * lower[1]
    cy = u[2] * lower[0] - u[0] * lower[2]
    cz = u[0] * lower[1] - u[1] * lower[0]
    n = math.sqrt(cx * cx + cy * cy + cz * cz)
    ang = math.atan2(n, u[0] * lower[0] + u[1] * lower[1] + u[2] * lower[2])
    x = min(max((ang - straight) / (bent - straight), 0.0), 1.0)
    w = x * x * (3.0 - 2.0 * x)
    nn = max(n, 1e-9)
    cx, cy, cz = cx / nn, cy / nn, cz / nn
    if cx * fallback[0] + cy * fallback[1] + cz * fallback[2] < 0.0:
        cx, cy, cz = -cx, -cy, -cz
    rx = w * cx + (1.0 - w) * fallback[0]
    ry = w * cy + (1.0 - w) * fallback[1]
    rz = w * cz + (1.0 - w) * fallback[2]
    m = max(math.sqrt(rx * rx + ry * ry + rz * rz), 1e-9)
    out[0], out[1], out[2] = rx / m, ry / m, rz / m


@_njit
def _observed(P, g, k, kind, seg_a, seg_b, third, parent_seg, upper_of, rest_hinge, special, a_obs, b_obs, scratch):
    """The observed primary and secondary directions of segment k of one frame (P (15, 3), the
    segment rotations g (N, 4) of the earlier passes), as in retarget.solve_from_positions."""
    kd = kind[k]
    for i in range(3):
        a_obs[i] = P[seg_b[k], i] - P[seg_a[k], i]
    if kd == 0:          # pelvis: secondary up the spine, from the middle of the hips
        for i in range(3):
            b_obs[i] = P[special[2], i] - 0.5 * (P[special[0], i] + P[special[1], i])
    elif kd == 1:        # chest: the shoulder line
        for i in range(3):
            b_obs[i] = P[special[3], i] - P[special[4], i]
    elif kd == 2:        # head: twist with the parent
        _qrot(g[parent_seg[k]], rest_hinge[k], b_obs)
    elif kd == 3:        # upper limb: the hinge plane, else the parent's axis
        fb, lower = scratch[0], scratch[1]
        _qrot(g[parent_seg[k]], rest_hinge[k], fb)
        for i in range(3):
            lower[i] = P[third[k], i] - P[seg_b[k], i]
        _hinge_axis(a_obs, lower, fb, b_obs)
    elif kd == 4:        # lower limb: the upper segment's hinge
        _qrot(g[upper_of[k]], rest_hinge[upper_of[k]], b_obs)
    else:                # foot: level, forward = knee axis x up
        axis = scratch[0]
        _qrot(g[upper_of[k]], rest_hinge[upper_of[k]], axis)
        # axis x (0, 1, 0) = (-axis_z, 0, axis_x)
        a_obs[0], a_obs[1], a_obs[2] = -axis[2], 0.0, axis[0]
        b_obs[0], b_obs[1], b_obs[2] = 0.0, 1.0, 0.0


@_njit
def solve_segments(P, kind, seg_a, seg_b, third, parent_seg, upper_of, rest_primary, rest_hinge, special):
    """retarget.solve_from_positions over a batch: P (B, 15, 3) sensor positions in character
    space -> (B, N, 4) segment global rotations, in the same three passes (each pass reads the
    rotations of the earlier ones only).

    kind: (N,) KIND_CODE per segment; special: sensor indices (left_hip, right_hip, torso,
    left_shoulder, right_shoulder).
    """
    nb, n = P.shape[0], kind.shape[0]
    g = np.zeros((nb, n, 4))
    a_obs = np.empty(3)
    b_obs = np.empty(3)
    scratch = np.empty((2, 3))
    new = np.empty((n, 4))
    for b in range(nb):
        g[b, :, 0] = 1.0
        for pss in range(3):
            for k in range(n):
                if PASS_OF_KIND[kind[k]] == pss:
                    _observed(P[b], g[b], k, kind, seg_a, seg_b, third, parent_seg, upper_of, rest_hinge,
                              special, a_obs, b_obs, scratch)
                    _triad(a_obs, b_obs, rest_primary[k], rest_hinge[k], new[k])
            for k in range(n):
                if PASS_OF_KIND[kind[k]] == pss:
                    g[b, k] = new[k]
    return g


# -- retargeting: one frame's pose (filter, gating, segments, eq. 1) ---------------------------------

@_njit
def _one_euro_alpha(cutoff, dt):
    """retarget.one_euro_alpha."""
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / max(dt, 1e-6))


@_njit
def _filter_frame(P, x_prev, dx_prev, dt, min_cutoff, beta, out, x_new, dx_new):
    """retarget.retarget_frame's jitter filter over one frame (15, 3): retarget.one_euro on the
    finite joints (a NaN joint holds the last filtered position), NaN results replaced as there."""
    nj = P.shape[0]
    a_d = _one_euro_alpha(1.0, dt)
    for j in range(nj):
        finite = math.isfinite(P[j, 0]) and math.isfinite(P[j, 1]) and math.isfinite(P[j, 2])
        x_in = np.empty(3)
        dxh = np.empty(3)
        for i in range(3):
            x_in[i] = P[j, i] if finite else x_prev[j, i]
            dx = (x_in[i] - x_prev[j, i]) / max(dt, 1e-6)
            dxh[i] = dx_prev[j, i] + a_d * (dx - dx_prev[j, i])
        speed = math.sqrt(dxh[0] * dxh[0] + dxh[1] * dxh[1] + dxh[2] * dxh[2])
        a = _one_euro_alpha(min_cutoff + beta * speed, dt)
        for i in range(3):
            f = x_prev[j, i] + a * (x_in[i] - x_prev[j, i])
            if not math.isfinite(f):
                f = x_in[i]
            x_new[j, i] = f
            dx_new[j, i] = dxh[i] if math.isfinite(dxh[i]) else 0.0
            out[j, i] = f if finite else P[j, i]


@_njit
def _segments_valid(P, conf, threshold, kind, seg_a, seg_b, third, special, ok):
    """retarget.segment_valid: every sensor joint a segment reads is finite and confident."""
    nj = P.shape[0]
    good = np.empty(nj, dtype=np.bool_)
    for j in range(nj):
        good[j] = (conf[j] >= threshold and math.isfinite(P[j, 0]) and math.isfinite(P[j, 1])
                   and math.isfinite(P[j, 2]))
    for k in range(kind.shape[0]):
        v = good[seg_a[k]] and good[seg_b[k]]
        if third[k] >= 0:
            v = v and good[third[k]]
        if kind[k] == 0:
            v = v and good[special[2]]
        elif kind[k] == 1:
            v = v and good[special[3]] and good[special[4]]
        ok[k] = v


# -- retargeting: the plan and the settings packed -------------------------------------------------
# Each argument costs ~0.2 us to pass to a compiled function, so the retargeting kernels take a
# plan's static arrays as two flat arrays (made once with the plan: retarget.compile_plan) and the
# settings' numbers as one (made once per settings), unpacked into views inside.

def pack_plan(kind, seg_a, seg_b, third, parent_seg, upper_of, orient_joint, special, owner, parents, root, feet,
              rest_primary, rest_hinge, offsets, p0, sole):
    """(ints, floats): a retargeting plan for `retarget_pose` and `retarget_place` (`_plan` reads
    them). Per segment (N): kind, seg_a, seg_b, third, parent_seg, upper_of, orient_joint,
    rest_primary (N, 3), rest_hinge (N, 3); the pose's special sensor joints (5,); per joint (J):
    owner, parents, offsets (J, 3); the root, the feet (2,), p0 (3,), the soles (2,)."""
    n, J = len(kind), len(owner)
    ints = np.concatenate([[n, J, root], kind, seg_a, seg_b, third, parent_seg, upper_of, orient_joint, special,
                           owner, parents, feet]).astype(np.int64)
    floats = np.concatenate([np.ravel(a) for a in (rest_primary, rest_hinge, offsets, p0, sole)]).astype(float)
    return ints, floats


def pack_settings(use_filter, min_cutoff, beta, threshold, R, r_quat):
    """The retargeting settings' numbers for `retarget_pose` and `retarget_place`: (17,) floats."""
    return np.concatenate([[float(use_filter), min_cutoff, beta, threshold], np.ravel(R), r_quat]).astype(float)


@_njit
def _plan(ints, floats):
    """`pack_plan`'s arrays as views: (kind, seg_a, seg_b, third, parent_seg, upper_of, orient_joint,
    special, owner, parents, root, feet, rest_primary, rest_hinge, offsets, p0, sole)."""
    n, J = ints[0], ints[1]
    s = 3 + 7 * n                  # the 7 per-segment arrays start at 3, then special, owner, parents, feet
    j = s + 5
    m, f = 3 * n, 6 * n + 3 * J
    return (ints[3:3 + n], ints[3 + n:3 + 2 * n], ints[3 + 2 * n:3 + 3 * n], ints[3 + 3 * n:3 + 4 * n],
            ints[3 + 4 * n:3 + 5 * n], ints[3 + 5 * n:3 + 6 * n], ints[3 + 6 * n:s], ints[s:j],
            ints[j:j + J], ints[j + J:j + 2 * J], ints[2], ints[j + 2 * J:j + 2 * J + 2],
            floats[0:m].reshape((n, 3)), floats[m:2 * m].reshape((n, 3)), floats[2 * m:f].reshape((J, 3)),
            floats[f:f + 3], floats[f + 3:f + 5])


@_njit
def retarget_pose(P_raw, conf, Q, x_prev, dx_prev, dt, last_local, has_last, C, settings, plan_ints, plan_floats):
    """The pose part of retarget.retarget_frame over a batch of B frames of one plan (the NumPy
    reference is retarget.retarget_pose_numpy): the jitter filter, sensor -> character space (R),
    segment validity, segment rotations (positions, and orientations r Q r^-1 C where the frame
    has them: Q (B, 15, 4), or (B, 0, 4) for none), eq. (1) locals, confidence gating.
    settings: `pack_settings`; plan_ints, plan_floats: `pack_plan`.

    Returns (positions (4, B, 15, 3): P_s the filtered sensor positions, x_prev, dx_prev (the
    filter state), P_safe the character-space positions with NaN as 0; ok (B, N); local (B, J, 4)):
    three arrays, as each array a kernel returns costs ~0.6 us to hand back.
    """
    (kind, seg_a, seg_b, third, parent_seg, upper_of, orient_joint, special, owner, parents, _root, _feet,
     rest_primary, rest_hinge, _offsets, _p0, _sole) = _plan(plan_ints, plan_floats)
    use_filter, min_cutoff, beta, threshold = settings[0] != 0.0, settings[1], settings[2], settings[3]
    R, r_quat = settings[4:13].reshape((3, 3)), settings[13:17]
    nb, nj, n = P_raw.shape[0], P_raw.shape[1], kind.shape[0]
    J = owner.shape[0]
    positions = np.empty((4, nb, nj, 3))
    P_s, x_new, dx_new, P_safe = positions[0], positions[1], positions[2], positions[3]
    P_s[:] = P_raw
    x_new[:] = x_prev
    dx_new[:] = dx_prev
    P_safe[:] = 0.0
    ok = np.zeros((nb, n), dtype=np.bool_)
    local = np.empty((nb, J, 4))
    for b in range(nb):
        if use_filter:
            _filter_frame(P_raw[b], x_prev[b], dx_prev[b], dt[b], min_cutoff, beta, P_s[b], x_new[b], dx_new[b])
        for j in range(nj):
            for i in range(3):
                c = R[i, 0] * P_s[b, j, 0] + R[i, 1] * P_s[b, j, 1] + R[i, 2] * P_s[b, j, 2]
                P_safe[b, j, i] = c if math.isfinite(c) else 0.0
        _segments_valid(P_s[b], conf[b], threshold, kind, seg_a, seg_b, third, special, ok[b])
    g = solve_segments(P_safe, kind, seg_a, seg_b, third, parent_seg, upper_of, rest_primary, rest_hinge, special)
    for b in range(nb):
        if Q.shape[1] > 0:
            _orientation_segments(Q[b], r_quat, C, orient_joint, g[b])
        _gated_locals(g[b], ok[b], last_local[b], has_last[b], owner, parents, local[b])
    return positions, ok, local


@_njit
def _orientation_segments(Q, r, C, orient_joint, g):
    """retarget.solve_from_orientations' override: segment k with a sensor orientation takes
    canonical(r Q r^-1) C (orientations_to_world, then the calibration)."""
    rc = np.empty(4)
    rc[0], rc[1], rc[2], rc[3] = r[0], -r[1], -r[2], -r[3]
    tmp = np.empty(4)
    qw = np.empty(4)
    for k in range(orient_joint.shape[0]):
        o = orient_joint[k]
        if o >= 0:
            _qmul(r, Q[o], tmp)
            _qmul(tmp, rc, qw)
            if qw[0] < 0.0:
                for i in range(4):
                    qw[i] = -qw[i]
            _qmul(qw, C[k], g[k])


@_njit
def _gated_locals(g, ok, last_local, has_last, owner, parents, local):
    """retarget.locals_from_segments (eq. 1) with retarget_frame's confidence gating: a joint whose
    owner segment is not ok keeps its last good local rotation (identity before there is one)."""
    tmp = np.empty(4)
    for j in range(owner.shape[0]):
        if not ok[owner[j]]:
            if has_last:
                local[j] = last_local[j]
            else:
                local[j, 0], local[j, 1], local[j, 2], local[j, 3] = 1.0, 0.0, 0.0, 0.0
        elif j == 0:
            local[0] = g[owner[0]]
        else:
            gp = g[owner[parents[j]]]
            tmp[0], tmp[1], tmp[2], tmp[3] = gp[0], -gp[1], -gp[2], -gp[3]
            _qmul(tmp, g[owner[j]], local[j])


# -- two-bone IK -------------------------------------------------------------------------------------

@_njit
def _qnormalize(q, eps):
    """quat.normalize of one quaternion in place (a zero one becomes the identity)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < eps:
        q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
    else:
        for i in range(4):
            q[i] = q[i] / n


@_njit
def _between(u_in, v_in, out):
    """quat.between for one pair of directions (eps 1e-9), normalised."""
    u = np.empty(3)
    v = np.empty(3)
    _unit(u_in, u, 1e-9)
    _unit(v_in, v, 1e-9)
    c = np.empty(3)
    _cross(u, v, c)
    d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    if 1.0 + d < 1e-9:
        pick = 0
        for i in (1, 2):
            if abs(u[i]) < abs(u[pick]):
                pick = i
        e = np.zeros(3)
        e[pick] = 1.0
        _cross(u, e, c)
        out[0] = 0.0
    else:
        out[0] = 1.0 + d
    out[1], out[2], out[3] = c[0], c[1], c[2]
    _qnormalize(out, 1e-12)


@_njit
def two_bone_ik(a, b, c, t, g_a, g_b, eps, fallback, use_fallback):
    """ik.two_bone_ik over (B, 3) positions and (B, 4) rotations (its NumPy reference is
    ik.two_bone_ik_numpy): the knee angle by the law of cosines in the leg's plane, then the swing
    about the hip that points a -> c at t. fallback (B, 3): the bend axis of a straight leg."""
    nb = a.shape[0]
    out_a = np.empty((nb, 4))
    out_b = np.empty((nb, 4))
    ba = np.empty(3)
    bc = np.empty(3)
    ua = np.empty(3)
    uc = np.empty(3)
    n = np.empty(3)
    axis = np.empty(3)
    r1 = np.empty(4)
    r2 = np.empty(4)
    tmp = np.empty(4)
    v = np.empty(3)
    ac1 = np.empty(3)
    at = np.empty(3)
    for k in range(nb):
        for i in range(3):
            ba[i] = a[k, i] - b[k, i]
            bc[i] = c[k, i] - b[k, i]
            at[i] = t[k, i] - a[k, i]
        l_ab = math.sqrt(ba[0] ** 2 + ba[1] ** 2 + ba[2] ** 2)
        l_bc = math.sqrt(bc[0] ** 2 + bc[1] ** 2 + bc[2] ** 2)
        l_at = min(max(math.sqrt(at[0] ** 2 + at[1] ** 2 + at[2] ** 2), eps), l_ab + l_bc - eps)
        _unit(ba, ua, 1e-9)
        _unit(bc, uc, 1e-9)
        now = math.acos(min(max(ua[0] * uc[0] + ua[1] * uc[1] + ua[2] * uc[2], -1.0), 1.0))
        want = math.acos(min(max((l_ab ** 2 + l_bc ** 2 - l_at ** 2) / (2.0 * l_ab * l_bc), -1.0), 1.0))
        _cross(ba, bc, n)
        if use_fallback and math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2) < 1e-6 * (l_ab * l_bc):
            for i in range(3):
                n[i] = fallback[k, i]
        _unit(n, axis, 1e-9)
        _unit(axis, n, 1e-12)                   # quat.from_axis_angle normalises its axis again
        half = 0.5 * (want - now)
        s = math.sin(half)
        r1[0], r1[1], r1[2], r1[3] = math.cos(half), n[0] * s, n[1] * s, n[2] * s
        _qrot(r1, bc, v)
        for i in range(3):
            ac1[i] = b[k, i] + v[i] - a[k, i]
        _between(ac1, at, r2)
        _qmul(r2, g_a[k], out_a[k])
        _qnormalize(out_a[k], 1e-12)
        _qmul(r1, g_b[k], tmp)
        _qmul(r2, tmp, out_b[k])
        _qnormalize(out_b[k], 1e-12)
    return out_a, out_b


# -- contacts ----------------------------------------------------------------------------------------

@_njit
def _decay(x, target, dt, halflife):
    """contact.decay_toward of a scalar."""
    return target + (x - target) * 2.0 ** (-dt / max(halflife, 1e-6))


@_njit
def _knee_lift(knee, base, dt, low_hl, base_hl, lift, new_base):
    """contact.knee_lift of one character: the baseline (each knee's lower envelope, the running
    mean of their difference; its own before the first frame, NaN base), then the lift."""
    d = knee[0] - knee[1]
    if math.isnan(base[2]):
        new_base[0], new_base[1], new_base[2] = knee[0], knee[1], d
    else:
        for f in range(2):
            new_base[f] = knee[f] if knee[f] < base[f] else _decay(base[f], knee[f], dt, low_hl)
        new_base[2] = _decay(base[2], d, dt, base_hl)
    x = d - new_base[2]
    lift[0] = max(min(knee[0] - new_base[0], x), 0.0)
    lift[1] = max(min(knee[1] - new_base[1], -x), 0.0)


@_njit
def _adaptive(h, v, lift, was, k_thr, p, vv, flight, params, contact):
    """contact.adaptive_contacts of one character after the thresholds' decay; returns (p, vv)."""
    delta_p, delta_v, p_floor, v_floor = params[1], params[2], params[3], params[4]
    use_speed, use_knee, k_release = params[6] > 0.5, params[7] > 0.5, params[11]
    for rnd in range(2):
        any_down = False
        for f in range(2):
            down = h[f] < p
            if use_speed:
                down = down and v[f] < vv
            if use_knee:
                down = down and lift[f] < (k_thr[f] if was[f] else k_release * k_thr[f])
            contact[f] = down
            any_down = any_down or down
        if rnd == 1 or any_down or flight:
            break
        # eq. (5): at least one foot should be down; raise, but only until the decay undoes it
        p = max(min(h[0], h[1]) + delta_p, p_floor)
        vv = max(min(v[0], v[1]) + delta_v, v_floor)
    return p, vv


@_njit
def _faithful(h, v, p, vv, delta_p, delta_v, contact):
    """contact.faithful_contacts of one character: the test, eq. (5) when no foot passes; (p, vv)."""
    for rnd in range(2):
        for f in range(2):
            contact[f] = h[f] < p and v[f] < vv
        if rnd == 1 or contact[0] or contact[1]:
            break
        p = min(h[0], h[1]) + delta_p
        vv = min(v[0], v[1]) + delta_v
    return p, vv


@_njit
def contact_update(foot, prev, height, knee, base, peak, was, p_max, v_max, k_thr_prev, run_start, airborne,
                   t, dt, params, faithful):
    """contact.contact_updates' arithmetic for C characters (its NumPy reference): eq. (4) speeds,
    the knee lift and its baseline, the recent peak, the adaptive (or faithful, eq. 5) contact
    test, the contact runs and the foot travel. Arrays over (C, 2) feet, (C,) characters; base
    (C, 3) with NaN rows before the first frame; params: the ContactSettings numbers (decimals,
    delta_p, delta_v, p_floor, v_floor, threshold_halflife, use_speed, knee, knee_floor, knee_cap,
    knee_fraction, knee_release, knee_peak_halflife, knee_base_halflife, knee_low_halflife,
    flight_height).

    Returns two arrays (each array a kernel returns costs ~0.6 us to hand back, so the thirteen
    results are packed): floats (C, 17) and bools (C, 7), unpacked by `contact_results`.
    """
    C = foot.shape[0]
    scale = 10.0 ** params[0]
    out_f = np.empty((C, 17))
    out_b = np.empty((C, 7), dtype=np.bool_)
    v, lift, new_base, new_peak = out_f[:, 0:2], out_f[:, 2:4], out_f[:, 4:7], out_f[:, 7:9]
    k_thr, runs, travel, pm, vm = out_f[:, 9:11], out_f[:, 11:13], out_f[:, 13:15], out_f[:, 15], out_f[:, 16]
    contact, landed, lifted, flight = out_b[:, 0:2], out_b[:, 2:4], out_b[:, 4:6], out_b[:, 6]
    runs[:] = run_start
    for c in range(C):
        for f in range(2):
            d2 = 0.0
            for i in range(3):
                d = foot[c, f, i] - prev[c, f, i]
                d2 += d * d
            travel[c, f] = math.sqrt(d2)
            v[c, f] = np.rint(travel[c, f] / max(dt[c], 1e-6) * scale) / scale      # eq. (4), as np.round
        flight[c] = airborne[c] > params[15]
        _knee_lift(knee[c], base[c], dt[c], params[14], params[13], lift[c], new_base[c])
        for f in range(2):
            new_peak[c, f] = max(lift[c, f], peak[c, f] * 2.0 ** (-dt[c] / max(params[12], 1e-6)))
        if faithful:
            k_thr[c] = k_thr_prev[c]
            pm[c], vm[c] = _faithful(height[c], v[c], p_max[c], v_max[c], params[1], params[2], contact[c])
        else:
            for f in range(2):
                k_thr[c, f] = min(max(params[10] * new_peak[c, f], params[8]), params[9])
            p = _decay(p_max[c], params[3], dt[c], params[5])
            vv = _decay(v_max[c], params[4], dt[c], params[5])
            pm[c], vm[c] = _adaptive(height[c], v[c], lift[c], was[c], k_thr[c], p, vv, flight[c], params,
                                     contact[c])
        for f in range(2):
            landed[c, f] = contact[c, f] and not was[c, f]
            lifted[c, f] = was[c, f] and not contact[c, f]
            if landed[c, f]:
                runs[c, f] = t[c]
    return out_f, out_b


def contact_results(out_f: np.ndarray, out_b: np.ndarray) -> tuple:
    """contact_update's packed results as the thirteen arrays of contact.contact_arrays (views):
    (v, lift, base, peak, contact, p_max, v_max, k_thr, landed, lifted, run_start, travel, flight)."""
    return (out_f[:, 0:2], out_f[:, 2:4], out_f[:, 4:7], out_f[:, 7:9], out_b[:, 0:2], out_f[:, 15], out_f[:, 16],
            out_f[:, 9:11], out_b[:, 2:4], out_b[:, 4:6], out_f[:, 11:13], out_f[:, 13:15], out_b[:, 6])


@_njit
def place_legs(g_rot, g_pos, hips, knees, feet, knee_off, foot_off, target, below, side):
    """The legs of one pose (g_rot (J, 4), g_pos (J, 3), world) solved by two-bone IK so each foot
    joint reaches its target (2, 3), the bend axis of a straight leg being KNEE_HINGE: new hip
    and knee rotations, knee and foot positions re-placed from their rest offsets, and the joints
    `below` each foot (side: which foot) carried along. Returns new (g_rot, g_pos)."""
    n = hips.shape[0]
    a = np.empty((n, 3))
    b = np.empty((n, 3))
    c = np.empty((n, 3))
    ga = np.empty((n, 4))
    gb = np.empty((n, 4))
    axis = np.empty((n, 3))
    for k in range(n):
        a[k], b[k], c[k] = g_pos[hips[k]], g_pos[knees[k]], g_pos[feet[k]]
        ga[k], gb[k] = g_rot[hips[k]], g_rot[knees[k]]
        _qrot(ga[k], KNEE_HINGE, axis[k])
    h_rot, k_rot = two_bone_ik(a, b, c, target, ga, gb, 1e-4, axis, True)
    rot = g_rot.copy()
    pos = g_pos.copy()
    shift = np.empty((n, 3))
    v = np.empty(3)
    for k in range(n):
        rot[hips[k]], rot[knees[k]] = h_rot[k], k_rot[k]
        _qrot(h_rot[k], knee_off[k], v)
        for i in range(3):
            pos[knees[k], i] = g_pos[hips[k], i] + v[i]
        _qrot(k_rot[k], foot_off[k], v)
        for i in range(3):
            foot_i = pos[knees[k], i] + v[i]
            shift[k, i] = foot_i - g_pos[feet[k], i]
            pos[feet[k], i] = foot_i
    for m in range(below.shape[0]):
        for i in range(3):
            pos[below[m], i] = g_pos[below[m], i] + shift[side[m], i]
    return rot, pos


@_njit
def place_legs_rows(g_rot, g_pos, rows, hips, knees, feet, knee_off, foot_off, target, below, side):
    """`place_legs` for the poses `rows` (R,) of a batch (g_rot (C, J, 4), g_pos (C, J, 3), world),
    in place: row r's legs (hips, knees, feet (R, 2); knee_off, foot_off, target (R, 2, 3)) solved
    onto target[r]; the joints `below` the feet (side: which foot) are the skeleton's, shared by
    all. One call for every character whose legs a system moves this tick, instead of one each."""
    for r in range(rows.shape[0]):
        c = rows[r]
        rot, pos = place_legs(g_rot[c], g_pos[c], hips[r], knees[r], feet[r], knee_off[r], foot_off[r], target[r],
                              below, side)
        g_rot[c] = rot
        g_pos[c] = pos


@_njit
def forward_knees(g_rot, g_pos, hips, knees, feet):
    """systems.ground.forward_knees in place over a batch of world poses (g_rot (C, J, 4), g_pos
    (C, J, 3)); hips, knees, feet (2,) joints (its NumPy reference: ground.forward_knees_numpy)."""
    hinge = np.empty(3)
    ba = np.empty(3)
    bc = np.empty(3)
    n = np.empty(3)
    u = np.empty(3)
    m = np.empty(3)
    d = np.empty(3)
    e = np.empty(3)
    shin = np.empty(3)
    turn_hip = np.empty(4)
    turn_knee = np.empty(4)
    tmp = np.empty(4)
    out = np.empty(4)
    for ci in range(g_rot.shape[0]):
        for leg in range(2):
            h, k, f = hips[leg], knees[leg], feet[leg]
            _qrot(g_rot[ci, h], KNEE_HINGE, hinge)
            for i in range(3):
                ba[i] = g_pos[ci, h, i] - g_pos[ci, k, i]
                bc[i] = g_pos[ci, f, i] - g_pos[ci, k, i]
            _cross(ba, bc, n)
            if not n[0] * hinge[0] + n[1] * hinge[1] + n[2] * hinge[2] < 0.0:
                continue                        # bent forward, straight (or not finite): as it is
            for i in range(3):
                d[i] = g_pos[ci, f, i] - g_pos[ci, h, i]
            _unit(d, u, 1e-12)
            along = 0.0
            for i in range(3):
                along += (g_pos[ci, k, i] - g_pos[ci, h, i]) * u[i]
            for i in range(3):
                m[i] = 2.0 * (g_pos[ci, h, i] + along * u[i]) - g_pos[ci, k, i]
                d[i] = g_pos[ci, k, i] - g_pos[ci, h, i]
                e[i] = m[i] - g_pos[ci, h, i]
            _between(d, e, turn_hip)
            _qrot(turn_hip, bc, shin)
            for i in range(3):
                e[i] = g_pos[ci, f, i] - m[i]
            _between(shin, e, turn_knee)
            _qmul(turn_hip, g_rot[ci, h], out)
            _qnormalize(out, 1e-12)
            _qmul(turn_hip, g_rot[ci, k], tmp)
            g_rot[ci, h] = out
            _qmul(turn_knee, tmp, out)
            _qnormalize(out, 1e-12)
            g_rot[ci, k] = out
            for i in range(3):
                g_pos[ci, k, i] = m[i]


@_njit
def retarget_place(local, P_s, P_safe, P0, ratio, settings, plan_ints, plan_floats, special):
    """The placement part of retarget.retarget_frames over B frames (its NumPy reference is
    retarget._place_numpy): eq. (3) root p_t = p_0 + r R (P_t - P_0) from the hips' middle (p_0 if
    that is not finite), FK, the lower sole snapped to y = 0, and the raw body angle (Fig. 7)
    from the lateral line special[2] - special[3] against the direction to the sensor.
    special: sensor indices (left_hip, right_hip, lateral_left, lateral_right); settings:
    `pack_settings` (R read from it); plan_ints, plan_floats: `pack_plan`.

    Returns (per frame (B, 8): the hips' middle [0:3], root [3:6], lowest sole [6], raw body angle
    [7]; g_rot (B, J, 4), g_pos (B, J, 3)): three arrays, not six (~0.6 us each to hand back).
    """
    (_kind, _a, _b, _third, _parent_seg, _upper_of, _orient, _special, _owner, parents, root, feet,
     _rest_primary, _rest_hinge, offsets, p0, sole) = _plan(plan_ints, plan_floats)
    R = settings[4:13].reshape((3, 3))
    nb, J = local.shape[0], local.shape[1]
    per_frame = np.empty((nb, 8))
    hips, roots = per_frame[:, 0:3], per_frame[:, 3:6]
    local_pos = np.empty((nb, J, 3))
    for b in range(nb):
        finite = True
        for i in range(3):
            hips[b, i] = 0.5 * (P_s[b, special[0], i] + P_s[b, special[1], i])
        for i in range(3):
            r = p0[i] + ratio[b] * (R[i, 0] * (hips[b, 0] - P0[b, 0]) + R[i, 1] * (hips[b, 1] - P0[b, 1])
                                    + R[i, 2] * (hips[b, 2] - P0[b, 2]))
            roots[b, i] = r
            finite = finite and math.isfinite(r)
        if not finite:
            roots[b] = p0
        local_pos[b] = offsets
        local_pos[b, root] = roots[b]
    g_rot, g_pos = forward(local, local_pos, parents)
    lowest, raw = per_frame[:, 6], per_frame[:, 7]
    for b in range(nb):
        lo = g_pos[b, feet[0], 1] - sole[0]
        for k in range(1, feet.shape[0]):          # np.min: NaN if any is NaN
            h = g_pos[b, feet[k], 1] - sole[k]
            if not math.isnan(lo) and (math.isnan(h) or h < lo):
                lo = h
        lowest[b] = lo
        roots[b, 1] -= lo
        for j in range(J):
            g_pos[b, j, 1] -= lo
        tx = -(R[0, 0] * hips[b, 0] + R[0, 1] * hips[b, 1] + R[0, 2] * hips[b, 2])
        tz = -(R[2, 0] * hips[b, 0] + R[2, 1] * hips[b, 1] + R[2, 2] * hips[b, 2])
        lx = P_safe[b, special[2], 0] - P_safe[b, special[3], 0]
        lz = P_safe[b, special[2], 2] - P_safe[b, special[3], 2]
        a = math.atan2(-lz, lx) - math.atan2(tx, tz)
        raw[b] = (a + math.pi) % (2.0 * math.pi) - math.pi
    return per_frame, g_rot, g_pos


# -- the splice's blend of the examples ---------------------------------------------------------------

@_njit
def _row(g, knots, keys, rows, n):
    """blend._rows for example n: the table row i0 and the fraction t toward i0 + 1 at generic
    time g (eq. 9 with the blend's knots)."""
    K1 = knots.shape[0]
    m = 0
    for k in range(1, K1 - 1):                  # np.searchsorted(knots[1:-1], g, side="right")
        if knots[k] <= g:
            m += 1
    m = min(max(m, 0), K1 - 2)
    k0, k1 = keys[n, m], keys[n, m + 1]
    f = k0 + (k1 - k0) * ((g - knots[m]) / (knots[m + 1] - knots[m]))
    f = min(max(f, 0.0), rows[n] - 1.0)
    i0 = min(int(f), rows[n] - 2)
    return i0, f - i0


@_njit
def sample_track(g, knots, keys, rows, track):
    """blend.sample_track: (N, 3) every example's heading frame at generic time g."""
    N = track.shape[0]
    out = np.empty((N, 3))
    for n in range(N):
        i0, t = _row(g, knots, keys, rows, n)
        for i in range(3):
            out[n, i] = track[n, i0, i] + (track[n, i0 + 1, i] - track[n, i0, i]) * t
    return out


@_njit
def plants_at(g, knots, keys, rows, planted, w):
    """blend.plants_at: (2,) bool, the feet planted by a weighted majority of the examples' nearer
    rows at generic time g, as sample_blend's (the NumPy reference is blend.plants_at's own)."""
    plant = np.zeros(2)
    for n in range(planted.shape[0]):
        i0, t = _row(g, knots, keys, rows, n)
        row = i0 if t < 0.5 else i0 + 1
        plant[0] += w[n] * planted[n, row, 0]
        plant[1] += w[n] * planted[n, row, 1]
    out = np.empty(2, dtype=np.bool_)
    out[0], out[1] = plant[0] > 0.5, plant[1] > 0.5
    return out


@_njit
def sample_blend(g, knots, keys, rows, rotations, pelvis_rot, pelvis_pos, track, planted, w):
    """blend.blend_sample(blend.sample(ex, g, knots), w) and the examples' heading frames at g in
    one pass (the NumPy reference is those two functions): eq. (9) rows of every example at
    generic time g, the rows interpolated (quat.nlerp), the examples blended by w (quat.blend:
    aligned to the example of largest weight, weighted sum, normalised), the pelvis in the cycle's
    coordinates (blend.cycle_pelvis) by the same blend and the weighted mean, then relative to the
    blended heading frame (blend.blended_heading), and the feet planted by a weighted majority.

    Returns (rotations (Jl, 4), pelvis rotation (4,), pelvis position (3,), planted (2,) bool,
    track (N, 3)).
    """
    N, Jl = rotations.shape[0], rotations.shape[2]
    q = np.empty((N, Jl + 1, 4))
    trk = np.empty((N, 3))
    ppos = np.zeros(3)
    plant = np.zeros(2)
    heading = np.zeros(4)
    rel = np.empty(4)
    local = np.empty(3)
    placed = np.empty(3)
    for n in range(N):
        i0, t = _row(g, knots, keys, rows, n)
        for j in range(Jl + 1):
            a = rotations[n, i0, j] if j < Jl else pelvis_rot[n, i0]
            b = rotations[n, i0 + 1, j] if j < Jl else pelvis_rot[n, i0 + 1]
            s = -1.0 if a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0.0 else 1.0
            for i in range(4):
                q[n, j, i] = a[i] + (s * b[i] - a[i]) * t
            _qnormalize(q[n, j], 1e-12)
        for i in range(3):
            trk[n, i] = track[n, i0, i] + (track[n, i0 + 1, i] - track[n, i0, i]) * t
            local[i] = pelvis_pos[n, i0, i] + (pelvis_pos[n, i0 + 1, i] - pelvis_pos[n, i0, i]) * t
        # the pelvis in the cycle's coordinates (blend.cycle_pelvis): placed by its heading frame
        heading[0], heading[2] = math.cos(0.5 * trk[n, 2]), math.sin(0.5 * trk[n, 2])
        for i in range(4):
            rel[i] = q[n, Jl, i]
        _qmul(heading, rel, q[n, Jl])
        _qrot(heading, local, placed)
        ppos[0] += w[n] * (placed[0] + trk[n, 0])
        ppos[1] += w[n] * placed[1]
        ppos[2] += w[n] * (placed[2] + trk[n, 1])
        row = i0 if t < 0.5 else i0 + 1
        plant[0] += w[n] * planted[n, row, 0]
        plant[1] += w[n] * planted[n, row, 1]
    ref = 0
    for n in range(1, N):                       # np.argmax: the first of the largest
        if w[n] > w[ref]:
            ref = n
    out = np.zeros((Jl + 1, 4))
    for j in range(Jl + 1):
        for n in range(N):
            r = q[ref, j]
            s = -1.0 if q[n, j, 0] * r[0] + q[n, j, 1] * r[1] + q[n, j, 2] * r[2] + q[n, j, 3] * r[3] < 0.0 else 1.0
            for i in range(4):
                out[j, i] += w[n] * s * q[n, j, i]
        _qnormalize(out[j], 1e-12)
    # relative to the blended heading frame (blend.blended_heading)
    yaw, gx, gz = 0.0, 0.0, 0.0
    for n in range(N):
        yaw += w[n] * trk[n, 2]
        gx += w[n] * trk[n, 0]
        gz += w[n] * trk[n, 1]
    inv = np.zeros(4)
    inv[0], inv[2] = math.cos(-0.5 * yaw), math.sin(-0.5 * yaw)
    pelvis = np.empty(4)
    _qmul(inv, out[Jl], pelvis)
    ppos[0] -= gx
    ppos[2] -= gz
    pos = np.empty(3)
    _qrot(inv, ppos, pos)
    feet = np.empty(2, dtype=np.bool_)
    feet[0], feet[1] = plant[0] > 0.5, plant[1] > 0.5
    return out[:Jl], pelvis, pos, feet, trk


# -- inertialization -----------------------------------------------------------------------------------

@_njit
def apply_rotation_offset(offset, q):
    """springs.apply_rotation_offset over (M, 3) rotation vectors and (M, 4) rotations (its NumPy
    reference is springs.apply_rotation_offset_numpy): exp(offset) . q, the exponential map as
    quat.from_rotvec (sin(a/2)/a by its series below 1e-4 rad)."""
    M = offset.shape[0]
    out = np.empty((M, 4))
    e = np.empty(4)
    for m in range(M):
        x, y, z = offset[m, 0], offset[m, 1], offset[m, 2]
        angle = math.sqrt(x * x + y * y + z * z)
        half = 0.5 * angle
        k = 0.5 - angle * angle / 48.0 if angle < 1e-4 else math.sin(half) / max(angle, 1e-12)
        e[0], e[1], e[2], e[3] = math.cos(half), x * k, y * k, z * k
        _qmul(e, q[m], out[m])
    return out


@_njit
def rotation_offset(src, dst):
    """springs.rotation_offset over (M, 4) rotations (its NumPy reference is
    springs.rotation_offset_numpy): log(src . dst^-1) with dst on src's hemisphere, the logarithm
    map as quat.to_rotvec (normalised, w >= 0, angle / sin(angle / 2) by its series below 1e-8)."""
    M = src.shape[0]
    out = np.empty((M, 3))
    b = np.empty(4)
    q = np.empty(4)
    for m in range(M):
        a = src[m]
        s = -1.0 if dst[m, 0] * a[0] + dst[m, 1] * a[1] + dst[m, 2] * a[2] + dst[m, 3] * a[3] < 0.0 else 1.0
        b[0], b[1], b[2], b[3] = s * dst[m, 0], -s * dst[m, 1], -s * dst[m, 2], -s * dst[m, 3]
        _qmul(a, b, q)
        _qnormalize(q, 1e-12)
        if q[0] < 0.0:
            for i in range(4):
                q[i] = -q[i]
        n = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        angle = 2.0 * math.atan2(n, q[0])
        k = 2.0 + angle * angle / 12.0 if n < 1e-8 else angle / max(n, 1e-300)
        for i in range(3):
            out[m, i] = q[i + 1] * k
    return out


@_njit
def decay_and_apply(offset_rot, offset_vel, offset_pos, offset_pos_vel, y, e, dt, rot, prot, ppos):
    """springs.decay_and_apply (its NumPy reference is springs.decay_and_apply_numpy): the
    inertialization offsets decayed in place (springs.decay_spring: the same operations in the
    same order), then applied to the blended pose (rotations (M - 1, 4), pelvis rotation (4,) and
    position (3,)). y: the springs' damping / 2, e = exp(-y dt).

    Returns (rotations with the pelvis last (M, 4), pelvis position (3,)): two arrays, as each
    array a kernel returns costs ~0.6 us to hand back to Python."""
    M = offset_rot.shape[0]
    for m in range(M):
        for i in range(3):
            j1 = offset_vel[m, i] + offset_rot[m, i] * y
            offset_rot[m, i] = e * (offset_rot[m, i] + j1 * dt)
            offset_vel[m, i] = e * (offset_vel[m, i] - j1 * y * dt)
    pelvis_pos = np.empty(3)
    for i in range(3):
        j1 = offset_pos_vel[i] + offset_pos[i] * y
        offset_pos[i] = e * (offset_pos[i] + j1 * dt)
        offset_pos_vel[i] = e * (offset_pos_vel[i] - j1 * y * dt)
        pelvis_pos[i] = ppos[i] + offset_pos[i]
    q = np.empty((M, 4))
    q[:M - 1] = rot
    q[M - 1] = prot
    return apply_rotation_offset(offset_rot, q), pelvis_pos


@_njit
def mocap_feet_heights(rotations, offsets, parents, joints, feet, legs, prot, ppos):
    """splice.mocap_feet_heights (its NumPy reference is splice.mocap_feet_heights_numpy): the foot
    joints' heights (F,) of one mocap pose (legs (Jl, 4) at `joints`, the root at prot (4,) and
    ppos (3,)) over the locals `rotations` (J, 4), the rest `offsets` (J, 3), parents sorted
    root-first: the pose built and put through `forward` here, not in NumPy first."""
    local = rotations.copy().reshape(1, rotations.shape[0], 4)
    for k in range(joints.shape[0]):
        local[0, joints[k]] = legs[k]
    local[0, 0] = prot
    pos = offsets.copy().reshape(1, offsets.shape[0], 3)
    pos[0, 0] = ppos
    _, g_pos = forward(local, pos, parents)
    out = np.empty(feet.shape[0])
    for f in range(feet.shape[0]):
        out[f] = g_pos[0, feet[f], 1]
    return out


# -- foot locking ------------------------------------------------------------------------------------

@_njit
def foot_lock(g_rot, g_pos, hips, knees, feet, knee_off, foot_off, below, side, locked, anchor, weight, velocity,
              previous, spent, contacts, dt, settle_speed, unlock_distance, halflife, sole, ground, allowance,
              carry_from, carry_full, carried, chase, straighten, chase_share, heel_rise, clear):
    """systems.footlock's lock step for C characters of one skeleton (its NumPy reference is
    foot_lock_update then ik.place_legs): each stance foot locks once slower than settle_speed,
    its anchor dragged after the animation beyond unlock_distance (not a held foot of a character
    with a `chase`: grounded), the lock weight a decaying spring once released (the anchor
    carried along by the animation as the foot leaves faster than carry_from m/s, in full from
    carry_full, and always where `carried` (C, 2) bool), or, where `chase` (C, 2) bool, the anchor
    carried and closing on the animated foot as fast as keeps the foot's step within the
    animation's, times chase_share (C, 2) (systems.footlock.chase_step), at full weight; with `ground`, a
    target whose sole (the foot joint less `sole`) is below y = 0 raised onto ik.soft_floor
    (`allowance`); a target pulled toward the animated foot where it would straighten the knee
    below `straighten` (C,) (rad; the animation's bend if less; raised instead, where it can be,
    for the characters with a `chase`: systems.footlock.reach_limit; with `heel_rise`, a locked
    foot raised rather than pulled, where raising reaches); where `clear` (C, 2) m is above 0 (a
    walking character: systems.footlock.FootLockSystem._mode), the release hold (a released foot
    whose animated sole is under it held where it stood, at full weight, while the leg reaches it
    within unlock_distance) and the glide's arc (`glide_rise`);
    the legs with a lock in force or a lifted foot solved onto their targets.
    Per character: g_rot (C, J, 4), g_pos (C, J, 3) world, hips/knees/feet (C, 2), knee_off and
    foot_off (C, 2, 3) rest offsets, sole (C, 2) the feet's rest heights over their soles; lock
    state (C, 2) and (C, 2, 3); contacts (C, 2) bool.

    Returns (g_rot, g_pos, locked, anchor, weight, velocity, previous, spent), new arrays.
    """
    C = g_pos.shape[0]
    rot, pos = g_rot.copy(), g_pos.copy()
    n_locked = np.empty((C, 2), dtype=np.bool_)
    n_spent = np.empty((C, 2), dtype=np.bool_)
    n_anchor = np.empty((C, 2, 3))
    n_weight = np.empty((C, 2))
    n_velocity = np.empty((C, 2))
    n_previous = np.empty((C, 2, 3))
    target = np.empty((2, 3))
    y = (4.0 * math.log(2.0)) / (halflife + 1e-5) / 2.0          # springs.decay_spring's damping
    e = math.exp(-y * dt)
    for c in range(C):
        on = False
        lift = chase[c, 0] or chase[c, 1]               # grounded: an unreachable target is raised
        for f in range(2):
            anim = g_pos[c, feet[c, f]]
            seen = math.isfinite(previous[c, f, 0]) and math.isfinite(previous[c, f, 1]) and \
                math.isfinite(previous[c, f, 2])
            px = previous[c, f, 0] if seen else anim[0]
            py = previous[c, f, 1] if seen else anim[1]
            pz = previous[c, f, 2] if seen else anim[2]
            ax = anchor[c, f, 0] if seen else anim[0]       # before its first tick a lock is at the animation
            ay = anchor[c, f, 1] if seen else anim[1]
            az = anchor[c, f, 2] if seen else anim[2]
            speed = math.sqrt((anim[0] - px) ** 2 + (anim[2] - pz) ** 2) / max(dt, 1e-6)
            start = contacts[c, f] and not locked[c, f] and not spent[c, f] and speed < settle_speed
            now = contacts[c, f] and (locked[c, f] or start)
            chasing = chase[c, f] and not now
            # the release hold: released, its weight not decaying yet, and the animated sole still
            # under clear[c, f]: held where it stood (a toe-off lifts before the foot swings)
            keep = (not now and not chasing and weight[c, f] >= 1.0 and velocity[c, f] == 0.0
                    and clear[c, f] > 0.0 and anim[1] - sole[c, f] < clear[c, f])
            hp = g_pos[c, hips[c, f]]
            l1 = math.sqrt(knee_off[c, f, 0] ** 2 + knee_off[c, f, 1] ** 2 + knee_off[c, f, 2] ** 2)
            l2 = math.sqrt(foot_off[c, f, 0] ** 2 + foot_off[c, f, 1] ** 2 + foot_off[c, f, 2] ** 2)
            d_a2 = (anim[0] - hp[0]) ** 2 + (anim[1] - hp[1]) ** 2 + (anim[2] - hp[2]) ** 2
            cb = min(max((d_a2 - l1 * l1 - l2 * l2) / max(2.0 * l1 * l2, 1e-12), -1.0), 1.0)
            d_max2 = max(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(min(math.acos(cb), straighten[c])), d_a2)
            if keep and ((ax - hp[0]) ** 2 + (anim[1] - hp[1]) ** 2 + (az - hp[2]) ** 2 > d_max2
                         or (ax - anim[0]) ** 2 + (az - anim[2]) ** 2 > unlock_distance * unlock_distance):
                keep = False            # (not where the leg would straighten, nor beyond the unlock distance)
            if start:
                n_anchor[c, f, 0], n_anchor[c, f, 1], n_anchor[c, f, 2] = anim[0], anim[1], anim[2]
            else:
                n_anchor[c, f, 0], n_anchor[c, f, 1], n_anchor[c, f, 2] = ax, ay, az
            if not now and not chasing and not keep:     # released: carried as it leaves
                cf = 1.0 if carried[c, f] else min(max((speed - carry_from) / max(carry_full - carry_from, 1e-6),
                                                           0.0), 1.0)
                n_anchor[c, f, 0] += (anim[0] - px) * cf
                n_anchor[c, f, 2] += (anim[2] - pz) * cf
            if chasing:                     # carried, closing as fast as keeps it within the animation's step
                sx, sy, sz = anim[0] - px, anim[1] - py, anim[2] - pz
                n_anchor[c, f, 0] += sx
                n_anchor[c, f, 2] += sz
                ox, oz = n_anchor[c, f, 0] - anim[0], n_anchor[c, f, 2] - anim[2]
                d = math.sqrt(ox * ox + oz * oz)
                ux, uz = -ox / max(d, 1e-12), -oz / max(d, 1e-12)
                au = sx * ux + sz * uz
                k = min(max((-au + math.sqrt(max(au * au + sy * sy, 0.0))) * chase_share[c, f], 0.0), d)
                n_anchor[c, f, 0] += ux * k
                n_anchor[c, f, 2] += uz * k
            dx, dz = n_anchor[c, f, 0] - anim[0], n_anchor[c, f, 2] - anim[2]
            dist = math.sqrt(dx * dx + dz * dz)
            excess = 0.0 if (now and chase[c, f]) else max(dist - unlock_distance, 0.0) / max(dist, 1e-9)
            n_anchor[c, f, 0] -= dx * excess
            n_anchor[c, f, 2] -= dz * excess
            held = now and locked[c, f]
            n_spent[c, f] = contacts[c, f] and (spent[c, f] or (locked[c, f] and not now))
            n_locked[c, f] = now
            j1 = velocity[c, f] + weight[c, f] * y
            w_dec = e * (weight[c, f] + j1 * dt)
            v_dec = e * (velocity[c, f] - j1 * y * dt)
            n_weight[c, f] = 1.0 if (now or chasing or keep) else min(max(w_dec, 0.0), 1.0)
            n_velocity[c, f] = 0.0 if (now or held or chasing or keep) else v_dec
            target[f, 0] = anim[0] + (n_anchor[c, f, 0] - anim[0]) * n_weight[c, f]
            target[f, 1] = anim[1]
            target[f, 2] = anim[2] + (n_anchor[c, f, 2] - anim[2]) * n_weight[c, f]
            if clear[c, f] > 0.0 and not now and not chasing and not keep and n_weight[c, f] < 1.0:
                # the glide's arc (systems.footlock.glide_rise): the sole at least as high as the
                # shorter of the way it has come and the way left, up to clear[c, f]
                wf = n_weight[c, f]
                off = math.sqrt((n_anchor[c, f, 0] - anim[0]) ** 2 + (n_anchor[c, f, 2] - anim[2]) ** 2)
                rise = min(clear[c, f], off * min(wf, 1.0 - wf))
                target[f, 1] = anim[1] + max(0.0, rise - max(anim[1] - sole[c, f], 0.0))
            # reach_limit: the knee bent at least min(the animation's bend, `straighten`)
            ux, uy, uz = target[f, 0] - hp[0], target[f, 1] - hp[1], target[f, 2] - hp[2]
            vx, vz = anim[0] - target[f, 0], anim[2] - target[f, 2]
            qa = vx * vx + vz * vz
            qb = 2.0 * (ux * vx + uz * vz)
            qc = ux * ux + uy * uy + uz * uz - d_max2
            h2 = ux * ux + uz * uz
            # raised to where the leg reaches, not pulled: a grounded foot, and a held one's heel
            if qc > 0.0 and (lift or (now and heel_rise)) and h2 < d_max2:
                target[f, 1] = max(target[f, 1], hp[1] - math.sqrt(max(d_max2 - h2, 0.0)))
            elif qc > 0.0 and qa > 1e-12:
                pull = min(max((-qb - math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / max(2.0 * qa, 1e-12), 0.0), 1.0)
                target[f, 0] += pull * vx
                target[f, 2] += pull * vz
                n_anchor[c, f, 0] += pull * (anim[0] - n_anchor[c, f, 0])
                n_anchor[c, f, 2] += pull * (anim[2] - n_anchor[c, f, 2])
            h = target[f, 1] - sole[c, f]            # (a target the reach raised is floored as raised)
            if ground and h < 0.0:            # ik.soft_floor
                target[f, 1] = sole[c, f] + (-allowance * -math.expm1(h / allowance) if allowance > 0.0 else 0.0)
            on = on or target[f, 1] > anim[1]
            n_previous[c, f] = anim
            on = on or n_weight[c, f] > 1e-4
        if on:
            rot[c], pos[c] = place_legs(g_rot[c], g_pos[c], hips[c], knees[c], feet[c], knee_off[c], foot_off[c],
                                        target, below, side)
    return rot, pos, n_locked, n_anchor, n_weight, n_velocity, n_previous, n_spent


@_njit
def local_rows(local, g_rot, parents, joints):
    """systems.ground.grounded_locals (its NumPy reference): a copy of the local rotations (J, 4)
    with the rows `joints` taken from the world rotations (J, 4), inv(parent's) x own."""
    out = local.copy()
    inv = np.empty(4)
    for j in joints:
        p = parents[j]
        inv[0], inv[1], inv[2], inv[3] = g_rot[p, 0], -g_rot[p, 1], -g_rot[p, 2], -g_rot[p, 3]
        _qmul(inv, g_rot[j], out[j])
    return out


@_njit
def leg_cues(feet, hips, knees, roots):
    """contact.leg_cues for C characters (its NumPy reference is contact.leg_cues_numpy): the knee
    travel along the pelvis' horizontal facing (C, 2), and whether the feet or the knees are
    crossed across it (C,) bool."""
    C = feet.shape[0]
    k = np.empty((C, 2))
    swapped = np.empty(C, dtype=np.bool_)
    for c in range(C):
        w, x, y, z = roots[c, 0], roots[c, 1], roots[c, 2], roots[c, 3]
        fx, fz = 2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y)
        n = max(math.hypot(fx, fz), 1e-9)
        fx, fz = fx / n, fz / n
        for s in range(2):
            k[c, s] = (knees[c, s, 0] - hips[c, s, 0]) * fx + (knees[c, s, 2] - hips[c, s, 2]) * fz
        # the left axis (+X when facing +Z) is (fz, 0, -fx)
        feet_x = (feet[c, 0, 0] - feet[c, 1, 0]) * fz - (feet[c, 0, 2] - feet[c, 1, 2]) * fx
        knees_x = (knees[c, 0, 0] - knees[c, 1, 0]) * fz - (knees[c, 0, 2] - knees[c, 1, 2]) * fx
        swapped[c] = feet_x < 0.0 or knees_x < 0.0
    return k, swapped


# -- walking in place --------------------------------------------------------------------------------

@_njit
def _nmax(a, b):
    """np.maximum of two floats (NaN if either is)."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    return a if a >= b else b


@_njit
def swing_update(old, start, lifted, in_contact, landed, lift, height, feet, travel, flexion, flight, trusted, t,
                 tilt, twist):
    """gesture.swing_update for the two feet (its NumPy reference is gesture.swing_update_numpy).
    old (12, 2): the Swings measures in the order frames, support, peak, height, twist, tilt,
    travel, flex0, flex, reach, carried_since, held; start (2, 3). Returns the new (old, start)."""
    new_m = np.empty((12, 2))
    new_start = np.empty((2, 3))
    for f in range(2):
        new = lifted[f]
        up = not in_contact[f]
        carried = in_contact[1 - f] and not flight
        seen = up and trusted
        counting = (up or landed[f]) and trusted
        flex0 = flexion[f] if new else old[7, f]
        reach = math.hypot(feet[f, 0] - start[f, 0], feet[f, 2] - start[f, 2])
        value = (lift[f], height[f], twist, tilt)
        for i in range(4):                       # the running maxima: peak, height, twist, tilt
            if new:
                new_m[2 + i, f] = value[i] if trusted else 0.0
            else:
                new_m[2 + i, f] = _nmax(old[2 + i, f], value[i] if seen else 0.0)
        new_m[0, f] = (0.0 if new else old[0, f]) + (1.0 if up else 0.0)
        new_m[1, f] = (0.0 if new else old[1, f]) + (1.0 if up and carried else 0.0)
        new_m[6, f] = (0.0 if new else old[6, f]) + (travel[f] if counting else 0.0)
        new_m[11, f] = (0.0 if new else old[11, f]) + (1.0 if up and not trusted else 0.0)
        new_m[7, f] = flex0
        new_m[8, f] = 0.0 if new else _nmax(old[8, f], flexion[f] - flex0 if seen else 0.0)
        new_m[9, f] = 0.0 if new else _nmax(old[9, f], reach if counting else 0.0)
        for i in range(3):
            new_start[f, i] = feet[f, i] if new else start[f, i]
        cs = old[10, f]
        new_m[10, f] = (t if math.isnan(cs) else cs) if up and carried else math.nan
    return new_m, new_start


@_njit
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_njit
def body_angles(P):
    """verifier.body_angles of C sensor skeletons P (C, 15, 3) at once (its NumPy reference is
    verifier.body_angles, one skeleton): per leg the hip flexion, hip abduction and knee flexion
    (C, 2, 3), and the trunk's pitch (C,), radians; NaN where a joint is missing."""
    C = P.shape[0]
    out = np.empty((C, 2, 3))
    pitch = np.empty(C)
    work = np.empty((5, 3))
    up, left, fwd, thigh, shank = work[0], work[1], work[2], work[3], work[4]
    for c in range(C):
        for i in range(3):
            up[i] = P[c, 1, i] - 0.5 * (P[c, 9, i] + P[c, 10, i])
        n = math.sqrt(_dot3(up, up))
        n = n if n > 1e-9 else (n if math.isnan(n) else 1e-9)      # max(norm, 1e-9), NaN kept
        for i in range(3):
            up[i] /= n
        for i in range(3):
            left[i] = P[c, 9, i] - P[c, 10, i]
        d = _dot3(left, up)
        for i in range(3):
            left[i] -= d * up[i]
        n = math.sqrt(_dot3(left, left))
        n = n if n > 1e-9 else (n if math.isnan(n) else 1e-9)
        for i in range(3):
            left[i] /= n
        _cross(left, up, fwd)
        for s in range(2):
            for i in range(3):
                thigh[i] = P[c, 11 + s, i] - P[c, 9 + s, i]
                shank[i] = P[c, 13 + s, i] - P[c, 11 + s, i]
            down = -_dot3(thigh, up)
            out[c, s, 0] = math.atan2(_dot3(thigh, fwd), down)
            out[c, s, 1] = math.atan2(_dot3(thigh, left) * (1.0 if s == 0 else -1.0), down)
            m = math.sqrt(_dot3(thigh, thigh)) * math.sqrt(_dot3(shank, shank))
            m = m if m > 1e-9 else (m if math.isnan(m) else 1e-9)
            cc = _dot3(thigh, shank) / m
            out[c, s, 2] = math.acos(min(max(cc, -1.0), 1.0)) if not math.isnan(cc) else math.nan
        u = up[1]
        pitch[c] = math.acos(min(max(u, -1.0), 1.0)) if not math.isnan(u) else math.nan
    return out, pitch


@_njit
def cues_update(origin, peak, frames, support, lift, height, feet, root, facing, knee, flexion, tilt, yaw, angles,
                pitch, lifted, up, carried, landed, mode, reach, lat, other_move, twist):
    """verifier.frame_cues then verifier.cues_update of one frame (their NumPy forms are the
    reference): the frame's raw values (2, K + 4) and the swings' new origin, peak (2, K), frames
    and support (2,). mode (K,): 0 peak, 1 gain, 2 absolute gain; reach, lat, other_move, twist:
    those cues' columns."""
    K = peak.shape[1]
    raw = np.empty((2, K + 4))
    fx, fz = facing[0], facing[2]
    for f in range(2):
        g = 1 - f
        vals = (lift[f], height[f], 0.0, (feet[f, 0] - root[0]) * fx + (feet[f, 2] - root[2]) * fz, 0.0,
                height[g], 0.0, root[1], -root[1], knee[f], flexion[f], tilt, yaw,
                angles[f, 0], angles[f, 1], angles[f, 2], angles[g, 0], angles[g, 1], angles[g, 2], pitch)
        for k in range(K):
            raw[f, k] = vals[k]
        raw[f, K], raw[f, K + 1], raw[f, K + 2], raw[f, K + 3] = feet[f, 0], feet[f, 2], feet[g, 0], feet[g, 2]
    n_origin = np.empty_like(origin)
    n_peak = np.empty_like(peak)
    n_frames = np.empty(2)
    n_support = np.empty(2)
    v = np.empty(K)
    for f in range(2):
        for k in range(K + 4):
            n_origin[f, k] = raw[f, k] if lifted[f] else origin[f, k]
        for k in range(K):
            d = raw[f, k] - n_origin[f, k]
            v[k] = raw[f, k] if mode[k] == 0 else (d if mode[k] == 1 else abs(d))
        ox, oz = raw[f, K] - n_origin[f, K], raw[f, K + 1] - n_origin[f, K + 1]
        gx, gz = raw[f, K + 2] - n_origin[f, K + 2], raw[f, K + 3] - n_origin[f, K + 3]
        v[reach] = math.hypot(ox, oz)
        v[lat] = abs(ox * fz - oz * fx)
        v[other_move] = math.hypot(gx, gz)
        v[twist] = abs((raw[f, twist] - n_origin[f, twist] + math.pi) % (2.0 * math.pi) - math.pi)
        counting = up[f] or landed[f]
        for k in range(K):
            if lifted[f]:
                n_peak[f, k] = v[k]
            elif counting:
                n_peak[f, k] = _nmax(peak[f, k], v[k])
            else:
                n_peak[f, k] = peak[f, k]
        u = 1.0 if up[f] else 0.0
        n_frames[f] = (0.0 if lifted[f] else frames[f]) + u
        n_support[f] = (0.0 if lifted[f] else support[f]) + u * (1.0 if carried[f] else 0.0)
    return raw, n_origin, n_peak, n_frames, n_support


@_njit
def walk_frames(stack, start, lifted, in_contact, landed, lift, height, feet, travel, flexion, flight, trusted, t,
                tilt, twist, origin, peak, frames, support, root, facing, knee, yaw, angles, pitch, mode, reach, lat,
                other_move, twist_col):
    """The per-frame measures of walking in place for C characters in one call: `swing_update` and
    (`cues_update`, on the frame's raw values) of each, the very kernels a single character calls
    (so bit for bit the same). Arrays carry a leading (C,) axis; returns the new swing stacks
    (C, 12, 2) and starts (C, 2, 3), the frames' raw cue values (C, 2, K + 4), and the swings' new
    cue origins, peaks (C, 2, K), frames and support (C, 2)."""
    C = stack.shape[0]
    K = peak.shape[2]
    n_stack, n_start = np.empty_like(stack), np.empty_like(start)
    raw = np.empty((C, 2, K + 4))
    n_origin, n_peak = np.empty_like(origin), np.empty_like(peak)
    n_frames, n_support = np.empty_like(frames), np.empty_like(support)
    up = np.empty(2, dtype=np.bool_)
    carried = np.empty(2, dtype=np.bool_)
    for c in range(C):
        m, st = swing_update(stack[c], start[c], lifted[c], in_contact[c], landed[c], lift[c], height[c], feet[c],
                             travel[c], flexion[c], flight[c], trusted[c], t[c], tilt[c], twist[c])
        n_stack[c], n_start[c] = m, st
        for f in range(2):
            up[f] = not in_contact[c, f]
            carried[f] = in_contact[c, 1 - f] and not flight[c]
        r, o, pk, fr, su = cues_update(origin[c], peak[c], frames[c], support[c], lift[c], height[c], feet[c], root[c],
                                       facing[c], knee[c], flexion[c], tilt[c], yaw[c], angles[c], pitch[c], lifted[c],
                                       up, carried, landed[c], mode, reach, lat, other_move, twist_col)
        raw[c], n_origin[c], n_peak[c], n_frames[c], n_support[c] = r, o, pk, fr, su
    return n_stack, n_start, raw, n_origin, n_peak, n_frames, n_support


@_njit
def in_step_bounds(length, duration, cadence, max_time_scale):
    """splice.in_step_bounds (its NumPy reference is splice.in_step_bounds_numpy): the (lo, hi) m/s
    both leads' blends, step lengths `length` and times `duration` (2, C), can walk in step with
    a user at `cadence` steps/s within the time scale."""
    limit = math.log(max_time_scale) + 1e-9
    user = 1.0 / cadence
    lo_max, hi_min = -math.inf, math.inf
    for lead in range(length.shape[0]):
        any_in = False
        for c in range(length.shape[1]):
            if abs(math.log(duration[lead, c] * cadence)) <= limit:
                any_in = True
        lo, hi = math.inf, -math.inf
        for c in range(length.shape[1]):
            d = duration[lead, c]
            if any_in and not abs(math.log(d * cadence)) <= limit:
                continue
            step = min(max(user, d / max_time_scale), d * max_time_scale)     # np.clip(1 / c, lo, hi)
            v = length[lead, c] / step
            lo, hi = min(lo, v), max(hi, v)
        lo_max, hi_min = max(lo_max, lo), min(hi_min, hi)
    return min(lo_max, hi_min), hi_min


@_njit
def track_delta(a, b, w):
    """blend.track_delta: the blended heading frame's motion from tracks a to b (N, 3), in the
    frame at a: ((3,) ground displacement, yaw change); the distance the examples' own, blended,
    along the blended frame's direction."""
    x = 0.0
    z = 0.0
    yaw = 0.0
    yaw_a = 0.0
    mx = 0.0
    mz = 0.0
    for n in range(a.shape[0]):
        dx, dz, dyaw = b[n, 0] - a[n, 0], b[n, 1] - a[n, 1], b[n, 2] - a[n, 2]
        c, s = math.cos(a[n, 2]), math.sin(a[n, 2])
        x += w[n] * (c * dx - s * dz)
        z += w[n] * (s * dx + c * dz)
        yaw += w[n] * dyaw
        yaw_a += w[n] * a[n, 2]
        mx += w[n] * dx
        mz += w[n] * dz
    c, s = math.cos(yaw_a), math.sin(yaw_a)
    bx, bz = c * mx - s * mz, s * mx + c * mz
    norm = math.sqrt(bx * bx + bz * bz)
    out = np.empty(3)
    if norm > 1e-12:
        length = math.sqrt(x * x + z * z)
        out[0], out[1], out[2] = bx * length / norm, 0.0, bz * length / norm
    else:
        out[0], out[1], out[2] = x, 0.0, z
    return out, yaw


# -- the blend space's candidate blends ----------------------------------------------------------------

@_njit
def _pmax(a, b):
    """Python's max(a, b) of two floats (a unless b > a, so a NaN a stays)."""
    return b if b > a else a


@_njit
def _pmin(a, b):
    """Python's min(a, b) of two floats (a unless b < a)."""
    return b if b < a else a


@_njit
def _clip(x, lo, hi):
    """np.clip of a float (NaN stays NaN)."""
    if math.isnan(x):
        return x
    return _pmin(_pmax(x, lo), hi)


@_njit
def _project_to_hull(px, py, lo, hi, normals, offsets, edges, out):
    """blend.project_to_hull of (px, py) (py unused in 1D) into out (D,): the box clamp in 1D or
    without a hull (no rows in `normals`), else the turn rate clamped, then the speed to the hull's
    extent at it. edges (V, 4): each edge's start x, y and extent to the next vertex."""
    D = lo.shape[0]
    if D == 1 or normals.shape[0] == 0:
        out[0] = _clip(px, lo[0], hi[0])
        if D == 2:
            out[1] = _clip(py, lo[1], hi[1])
        return
    inside = True
    for e in range(normals.shape[0]):
        if not normals[e, 0] * px + normals[e, 1] * py + offsets[e] <= 1e-12:
            inside = False
    if inside:
        out[0], out[1] = px, py
        return
    y = _pmin(_pmax(py, lo[1]), hi[1])
    found = False
    x_lo, x_hi = 0.0, 0.0
    for v in range(edges.shape[0]):              # the edges crossing the line at y, where they cross it
        ax, ay, ex, ey = edges[v, 0], edges[v, 1], edges[v, 2], edges[v, 3]
        if not (_pmin(ay, ay + ey) <= y + 1e-12 and y - 1e-12 <= _pmax(ay, ay + ey)):
            continue
        for end in range(2):
            if abs(ey) > 1e-12:
                if end == 1:
                    break
                x = ax + _pmin(_pmax((y - ay) / ey, 0.0), 1.0) * ex
            else:                                 # along the line: both ends
                x = ax + 0.0 * ex if end == 0 else ax + ex
            if not math.isfinite(x):
                continue
            if not found:
                x_lo, x_hi, found = x, x, True
            else:                                 # min(xs), max(xs): the first of equals
                x_lo, x_hi = _pmin(x_lo, x), _pmax(x_hi, x)
    if not found:
        out[0] = _pmin(_pmax(px, lo[0]), hi[0])
    else:
        out[0] = _pmin(_pmax(px, x_lo), x_hi)
    out[1] = y


@_njit
def blend_candidates(turn, grid, centres, a, r, alpha, lo, hi, normals, offsets, edges, length, duration):
    """splice.BlendSpace.candidates and the candidates' steps for one lead (its NumPy reference is
    BlendSpace.candidates_numpy with w @ length, w @ duration): the C = len(grid) blends evenly over
    the hull's speed extent at turn rate `turn` (scaled): blend.project_to_hull of both ends, eq. (6)
    (blend.eq6_weights: the linear part, then the cubic B-spline radial part), the negative-weight
    clamp and renormalisation (blend.clamp_weights).

    grid (C,) np.linspace(0, 1, C); the basis: centres (N, D), a (D + 1, N), r (N, N), alpha (N,),
    lo, hi (D,), the hull's normals (E, 2), offsets (E,), edges (V, 4) (no rows: no hull); the
    examples' step lengths and durations (N,). Returns (parameters (C, D) scaled, weights (C, N),
    step lengths w . length (C,), step times w . duration (C,)).
    """
    C, N, D = grid.shape[0], centres.shape[0], centres.shape[1]
    ends = np.empty((2, D))
    _project_to_hull(lo[0], turn, lo, hi, normals, offsets, edges, ends[0])
    _project_to_hull(hi[0], turn, lo, hi, normals, offsets, edges, ends[1])
    p = np.empty((C, D))
    w = np.empty((C, N))
    steps = np.empty(C)
    times = np.empty(C)
    phi = np.empty(N)
    for c in range(C):
        for d in range(D):
            p[c, d] = ends[0, d] + grid[c] * (ends[1, d] - ends[0, d])
        for j in range(N):
            s = 0.0
            for d in range(D):
                e = p[c, d] - centres[j, d]
                s += e * e
            x = abs(math.sqrt(s) / alpha[j])
            if x < 1.0:
                phi[j] = 2.0 / 3.0 - x * x + 0.5 * x ** 3.0
            elif x < 2.0:
                phi[j] = (2.0 - x) ** 3.0 / 6.0
            else:
                phi[j] = 0.0
        total = 0.0
        for m in range(N):
            lin = a[0, m]
            for d in range(D):
                lin += p[c, d] * a[d + 1, m]
            rad = 0.0
            for j in range(N):
                rad += phi[j] * r[j, m]
            v = lin + rad
            v = v if v > 0.0 else 0.0
            w[c, m] = v
            total += v
        L = 0.0
        T = 0.0
        for m in range(N):
            w[c, m] = w[c, m] / max(total, 1e-12) if total > 1e-12 else 1.0 / N
            L += w[c, m] * length[m]
            T += w[c, m] * duration[m]
        steps[c], times[c] = L, T
    return p, w, steps, times


# -- the action gestures' cues (game.motion.actions) ---------------------------------------------
# One character's ActionCues as a flat float64 row (ACTION_STATE columns), so that every character's
# cues of a tick are one call: actions.cues_update (the reference) keeps tuples and dicts per
# character, which cost ~20 us a frame in Python. The layout (offsets below):
#   0          n_recent: how many frame_cues rows `recent` holds (0..3)
#   1..63      recent: three rows of 21 (oldest first)
#   64..66     standing levels (raw hip centre, left foot, right foot); 67 rest_root; 68 t
#   69         n_lifts; 70..70+2*ACTION_LIFTS: (t, hip rise) of the lifts of the last JUMP_BEFORE s
#   then       n_landings; ACTION_LANDINGS landing times of the last KICK_BEFORE s
#   then       the flight: active, episode, start, crouch, then its 9 peaks (JUMP peaks' order below)
#   then       per foot, the swing: active, episode, start, steps, frames, carried, 14 peaks, last fwd
#   then       episodes, was_down (2), up_since (2)
# The rings are bounded: ACTION_LIFTS frames cover JUMP_BEFORE (0.6 s) up to 106 frames/s (a faster
# sensor's crouch looks back over its last ACTION_LIFTS frames), ACTION_LANDINGS landings are more
# than a landing every 3 frames (min_swing) of both feet for KICK_BEFORE at 30 frames/s.
ACTION_ROW = 21
ACTION_LIFTS = 64
ACTION_LANDINGS = 64
_A_REC = 1
_A_STAND = 64
_A_REST = 67
_A_T = 68
_A_NLIFT = 69
_A_LIFT = 70
_A_NLAND = _A_LIFT + 2 * ACTION_LIFTS
_A_LAND = _A_NLAND + 1
_A_FLIGHT = _A_LAND + ACTION_LANDINGS
_A_SWING = _A_FLIGHT + 13
_A_SW = 21                                      # columns of one foot's swing
_A_EP = _A_SWING + 2 * _A_SW
_A_WAS = _A_EP + 1
_A_UP = _A_WAS + 2
ACTION_STATE = _A_UP + 2
ACTION_EPISODES, ACTION_NLIFTS = _A_EP, _A_NLIFT      # (columns the tests read)
# an ActionFrame as a row: t, in_contact (2), height (2), airborne, feet (6), knees (6), hips (6),
# root (3), top (3), raw (3), ratio, facing
ACTION_FRAME = 35
ACTION_JUMP_FEATURES = 11
ACTION_KICK_FEATURES = 17


@_njit
def _npminimum(a, b):
    """np.minimum of two floats: NaN if either is."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    return a if a <= b else b


@_njit
def _action_row(fr, out):
    """actions.frame_cues of one ActionFrame row (ACTION_FRAME columns) into out (ACTION_ROW,)."""
    hlx, hlz, hrx, hrz = fr[18], fr[20], fr[21], fr[23]
    lx, lz = hlx - hrx, hlz - hrz
    n = math.sqrt(lx * lx + lz * lz)               # (as frame_cues: not math.hypot)
    if n > 1e-9:
        lx, lz = lx / n, lz / n
    else:
        lx, lz = 1.0, 0.0
    fx, fz = -lz, lx
    flx, flz, frx, frz = fr[6], fr[8], fr[9], fr[11]
    dx, dz = flx - frx, flz - frz
    ahead = dx * fx + dz * fz
    side = abs(dx * lx + dz * lz)
    for i in range(4):
        # (hl, kl), (hr, kr), (kl, fl), (kr, fr): bone i from joint a to joint b
        a = (18, 21, 12, 15)[i]
        b = (12, 15, 6, 9)[i]
        vx, vy, vz = fr[b] - fr[a], fr[b + 1] - fr[a + 1], fr[b + 2] - fr[a + 2]
        norm = _pmax(math.sqrt(vx * vx + vy * vy + vz * vz), 1e-9)
        out[12 + i] = math.atan2(vx * fx + vz * fz, -vy)
        if i < 2:
            out[16 + i] = math.asin(_pmin(abs(vx * lx + vz * lz) / norm, 1.0))
    rx, ry, rz = fr[24], fr[25], fr[26]
    vx, vy, vz = fr[27] - rx, fr[28] - ry, fr[29] - rz
    r = math.sqrt(vx * vx + vy * vy + vz * vz)
    tilt = math.acos(_pmin(_pmax(vy / r, -1.0), 1.0)) if r > 1e-9 else 0.0
    out[0], out[1], out[2] = fr[30], fr[31], fr[32]
    out[3], out[4], out[5] = fr[5], tilt, ry
    out[6], out[7] = fr[3], fr[4]
    out[8], out[9], out[10], out[11] = ahead, -ahead, side, side
    out[18], out[19] = flx * fx + flz * fz, frx * fx + frz * fz
    out[20] = abs(fr[34])


@_njit
def _action_smooth(s, o, row, c_):
    """The recent rows with this one (o), and their causal median into c_ (actions._median)."""
    n = int(s[0])
    if n < 3:
        for k in range(ACTION_ROW):
            o[_A_REC + n * ACTION_ROW + k] = row[k]
        n += 1
    else:
        for k in range(2 * ACTION_ROW):
            o[_A_REC + k] = s[_A_REC + ACTION_ROW + k]
        for k in range(ACTION_ROW):
            o[_A_REC + 2 * ACTION_ROW + k] = row[k]
    o[0] = n
    for k in range(ACTION_ROW):
        if n < 3:
            c_[k] = row[k]
        else:
            a, b, c = o[_A_REC + k], o[_A_REC + ACTION_ROW + k], o[_A_REC + 2 * ACTION_ROW + k]
            c_[k] = _nmax(_npminimum(a, b), _npminimum(_nmax(a, b), c))


@_njit
def _action_keep(s, o, count, first, width, capacity, t, window, add, values):
    """A time-ordered ring of `capacity` entries of `width` (time first) at column `first` with its
    count at `count`: the entries of the last `window` s before t (actions._recent), then `add`
    copies of `values` (the oldest dropped when full)."""
    n = int(s[count])
    k0 = 0
    while k0 < n and t - s[first + width * k0] > window:
        k0 += 1
    m = 0
    for i in range(k0, n):
        for j in range(width):
            o[first + width * m + j] = s[first + width * i + j]
        m += 1
    for _ in range(add):
        if m == capacity:
            for i in range(1, m):
                for j in range(width):
                    o[first + width * (i - 1) + j] = o[first + width * i + j]
            m -= 1
        for j in range(width):
            o[first + width * m + j] = values[j]
        m += 1
    o[count] = m


@_njit
def _action_flight(s, o, c_, rise, lift, t, gate, episodes, dp):
    """actions._flight_update: the flight one frame on in o, its DP into dp; the episodes so far.
    Peaks: lift, hip_rise, feet_rise, asym, air, tilt, foot_h, spread, facing."""
    F = _A_FLIGHT
    if lift < gate:
        for k in range(13):
            o[F + k] = 0.0
        return episodes
    if s[F] == 0.0:
        # the crouch: the hips' lowest rise over the last frame's lifts (before this one pruned them)
        low = 0.0
        for i in range(int(s[_A_NLIFT])):
            r = s[_A_LIFT + 2 * i + 1]
            low = r if i == 0 else _pmin(low, r)
        o[F], o[F + 1], o[F + 2], o[F + 3] = 1.0, episodes, t, _pmax(0.0, -low)
        for k in range(9):
            o[F + 4 + k] = -math.inf
        episodes += 1.0
    now = (lift, rise[0], _pmin(rise[1], rise[2]), abs(rise[1] - rise[2]), c_[3], c_[4], _pmax(c_[6], c_[7]),
           c_[10], c_[20])
    for k in range(9):
        o[F + 4 + k] = _pmax(o[F + 4 + k], now[k])
    start = o[F + 2]
    if t > start:
        dp[0], dp[1], dp[2], dp[3] = 1.0, o[F + 1], o[F + 4], start
        # JUMP_FEATURES: lift, hip_rise, feet_rise, asym, dur, crouch, air, tilt, foot_h, spread, facing
        for k in range(4):
            dp[4 + k] = o[F + 4 + k]
        dp[8], dp[9] = t - start, o[F + 3]
        for k in range(5):
            dp[10 + k] = o[F + 8 + k]
    return episodes


@_njit
def _action_swing(s, o, c_, f, down, other_down, t, dt, rest_root, steps_before, min_swing, episodes, dp):
    """actions._swings_update of foot f: its swing one frame on in o, its DP into dp; the episodes
    so far. Peaks: ahead, height, thigh, shank, side, lat, air, tilt, drop, other_h, speed,
    facing, then shank_at and bend."""
    S = _A_SWING + f * _A_SW
    if down:
        for k in range(_A_SW):
            o[S + k] = 0.0
        return episodes
    fwd = c_[18 + f]
    if s[S] == 0.0:
        o[S], o[S + 1], o[S + 2], o[S + 3], o[S + 4], o[S + 5] = 1.0, episodes, t, steps_before, 0.0, 0.0
        for k in range(14):
            o[S + 6 + k] = -math.inf
        o[S + 20] = fwd
        episodes += 1.0
    o[S + 4] += 1.0
    o[S + 5] += 1.0 if other_down else 0.0
    speed = (fwd - o[S + 20]) / dt if dt > 0 else 0.0
    ahead, thigh, shank = c_[8 + f], c_[12 + f], c_[14 + f]
    now = (ahead, c_[6 + f], thigh, shank, c_[16 + f], c_[10 + f], c_[3], c_[4], _pmax(0.0, rest_root - c_[5]),
           c_[7 - f], speed, c_[20])
    farther = ahead > o[S + 6]
    for k in range(12):
        o[S + 6 + k] = _pmax(o[S + 6 + k], now[k])
    if farther:
        o[S + 18], o[S + 19] = shank, thigh - shank
    o[S + 20] = fwd
    start = o[S + 2]
    if t - start >= min_swing - 1e-9 and other_down:
        dp[0], dp[1], dp[2], dp[3] = 1.0, o[S + 1], o[S + 6], start
        # KICK_FEATURES: ahead, height, thigh, shank, shank_at, side, lat, dur, support, air, steps,
        # tilt, drop, other_h, speed, bend, facing
        for k in range(4):
            dp[4 + k] = o[S + 6 + k]
        dp[8], dp[9], dp[10], dp[11], dp[12] = o[S + 18], o[S + 10], o[S + 11], t - start, o[S + 5] / o[S + 4]
        dp[13], dp[14], dp[15], dp[16], dp[17] = o[S + 12], o[S + 3], o[S + 13], o[S + 14], o[S + 15]
        dp[18], dp[19], dp[20] = o[S + 16], o[S + 19], o[S + 17]
    return episodes


@_njit
def _finite3(x0, x1, x2):
    return math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)


@_njit
def action_frames(state, frames, gate, halflife, min_swing, jump_before, kick_before):
    """actions.cues_update (the reference) of C characters' fresh frames in one call: state
    (C, ACTION_STATE) their cues (the layout above), frames (C, ACTION_FRAME) their ActionFrames.
    Returns the new states, the jump DPs (C, 4 + 11): [has, episode, size, start, features...] and
    the kick DPs (C, 2, 4 + 17) per foot, in the reference's order (the jump, then left, right)."""
    C = state.shape[0]
    new = state.copy()
    jump = np.zeros((C, 4 + ACTION_JUMP_FEATURES))
    kick = np.zeros((C, 2, 4 + ACTION_KICK_FEATURES))
    row, c_, rise, one = np.empty(ACTION_ROW), np.empty(ACTION_ROW), np.empty(3), np.empty(2)
    for ch in range(C):
        s, o, fr = state[ch], new[ch], frames[ch]
        t = fr[0]
        dt = t - s[_A_T] if (math.isfinite(s[_A_T]) and t > s[_A_T]) else 0.0
        _action_row(fr, row)
        _action_smooth(s, o, row, c_)
        seen = _finite3(c_[0], c_[1], c_[2])
        st0, st1, st2 = s[_A_STAND], s[_A_STAND + 1], s[_A_STAND + 2]
        if not _finite3(st0, st1, st2) and seen:
            st0, st1, st2 = c_[0], c_[1], c_[2]
        known = seen and _finite3(st0, st1, st2)
        rise[0], rise[1], rise[2] = (c_[0] - st0) * fr[33], (c_[1] - st1) * fr[33], (c_[2] - st2) * fr[33]
        lift = _pmin(_pmin(rise[0], rise[1]), rise[2]) if known else -math.inf
        rest_root = s[_A_REST] if math.isfinite(s[_A_REST]) else c_[5]
        down_l, down_r = fr[1] != 0.0, fr[2] != 0.0
        if down_l and down_r and lift < gate and dt > 0 and known:
            a = 1.0 - 2.0 ** (-dt / halflife)
            st0, st1, st2 = st0 + a * (c_[0] - st0), st1 + a * (c_[1] - st1), st2 + a * (c_[2] - st2)
            rest_root += a * (c_[5] - rest_root)
        one[0], one[1] = t, rise[0]
        _action_keep(s, o, _A_NLIFT, _A_LIFT, 2, ACTION_LIFTS, t, jump_before, 1 if known else 0, one)
        # landings of swings that lasted min_swing (those before this frame: a new swing's steps)
        was_l, was_r, up_l, up_r = s[_A_WAS] != 0.0, s[_A_WAS + 1] != 0.0, s[_A_UP], s[_A_UP + 1]
        stepped = int(down_l and not was_l and t - up_l >= min_swing - 1e-9) + \
            int(down_r and not was_r and t - up_r >= min_swing - 1e-9)
        steps_before = 0.0
        for i in range(int(s[_A_NLAND])):
            steps_before += 1.0 if t - s[_A_LAND + i] <= kick_before else 0.0
        _action_keep(s, o, _A_NLAND, _A_LAND, 1, ACTION_LANDINGS, t, kick_before, stepped, one)
        o[_A_UP] = t if (not down_l and was_l) else (math.nan if down_l else up_l)
        o[_A_UP + 1] = t if (not down_r and was_r) else (math.nan if down_r else up_r)
        o[_A_WAS], o[_A_WAS + 1] = 1.0 if down_l else 0.0, 1.0 if down_r else 0.0
        o[_A_STAND], o[_A_STAND + 1], o[_A_STAND + 2], o[_A_REST], o[_A_T] = st0, st1, st2, rest_root, t
        episodes = _action_flight(s, o, c_, rise, lift, t, gate, s[_A_EP], jump[ch])
        episodes = _action_swing(s, o, c_, 0, down_l, down_r, t, dt, rest_root, steps_before, min_swing, episodes,
                                 kick[ch, 0])
        episodes = _action_swing(s, o, c_, 1, down_r, down_l, t, dt, rest_root, steps_before, min_swing, episodes,
                                 kick[ch, 1])
        o[_A_EP] = episodes
    return new, jump, kick


def action_rows(n: int) -> np.ndarray:
    """(n, ACTION_STATE) fresh cues (as actions.ActionCues()): nothing seen yet, both feet down."""
    rows = np.zeros((n, ACTION_STATE))
    rows[:, _A_STAND:_A_T + 1] = np.nan          # standing levels, rest_root, t
    rows[:, _A_WAS:_A_WAS + 2] = 1.0
    rows[:, _A_UP:_A_UP + 2] = np.nan
    return rows
