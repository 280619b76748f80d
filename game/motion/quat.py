"""Quaternions as plain arrays: shape (..., 4), order (w, x, y, z), unit length.

Every function broadcasts over leading axes (joints, frames, characters), returns a new array and
never mutates its input. `q` and `-q` are the same rotation: compare with `angle_between` or
`same_rotation`, or canonicalise with `canonical` (w >= 0).

Glossary (after fairmotion's conversions glossary):
    q     quaternion (..., 4) wxyz          R     rotation matrix (..., 3, 3), acts on column vectors
    v     vector (..., 3)                   e     Euler angles (..., 3), radians, in `order`
    r     rotation vector (..., 3) = axis * angle (the exponential map's tangent space)

scipy and NiTE store quaternions as (x, y, z, w): convert only at that boundary, with
`from_xyzw` / `to_xyzw`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")
_AXIS = {"x": 0, "y": 1, "z": 2}


def identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity rotations of the given leading shape."""
    q = np.zeros((*shape, 4))
    q[..., 0] = 1.0
    return q


def normalize(q: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Scale to unit length; a zero quaternion becomes the identity rather than NaN."""
    q = np.asarray(q, dtype=float)
    n = np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    if n.min(initial=1.0) >= eps:
        return q / n
    return np.where(n < eps, identity(()), q / np.maximum(n, eps))


def canonical(q: np.ndarray) -> np.ndarray:
    """The representative with w >= 0 (the same rotation)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (w, -x, -y, -z): the inverse of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    out = -q
    out[..., 0] = q[..., 0]
    return out


inv = conj


# Small arrays (a character's joints, per tick) are dominated by NumPy's per-call overhead, so
# there the products are written as one fancy-index and one matmul, measured 3.5x faster than the
# component-wise form for 13 joints (3.5 vs 12.6 us for `mul`, 6.5 vs 23.8 us for `rotate`); large
# arrays (whole clips) keep the component-wise form, which is faster there (13.8 vs 47.4 ms for
# 7000 x 30). See tests/bench/test_bench_quat.py.
SMALL = 4096
_MUL_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_MUL_SIGN = np.array([[1.0, -1.0, -1.0, -1.0], [1.0, 1.0, -1.0, 1.0], [1.0, 1.0, 1.0, -1.0],
                      [1.0, -1.0, 1.0, 1.0]])
_SKEW_INDEX = np.array([[0, 3, 2], [3, 0, 1], [2, 1, 0]])        # into (w, x, y, z)
_SKEW_SIGN = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b: rotate by b, then by a."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size <= SMALL and b.size <= SMALL:
        return (a[..., _MUL_INDEX] * _MUL_SIGN @ b[..., None])[..., 0]
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = aw * bw - ax * bx - ay * by - az * bz
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def mul_inv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * inv(b)."""
    return mul(a, conj(b))


def inv_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """inv(a) * b: b expressed relative to a (eq. 1's local-from-global)."""
    return mul(conj(a), b)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Vector cross product over (..., 3); hand-written because np.cross is slow on small arrays."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by q (..., 4): v + 2w (u x v) + 2 u x (u x v)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.size <= SMALL and v.size <= SMALL:
        u = q[..., _SKEW_INDEX] * _SKEW_SIGN                     # the skew matrix [u]x
        t = 2.0 * (u @ v[..., None])
        return v + (q[..., :1, None] * t + u @ t)[..., 0]
    u = q[..., 1:]
    t = 2.0 * cross(u, v)
    return v + q[..., :1] * t + cross(u, t)


def inv_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v by inv(q)."""
    return rotate(conj(q), v)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """4D dot product over the last axis."""
    return np.sum(np.asarray(a, dtype=float) * np.asarray(b, dtype=float), axis=-1)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle of inv(a) * b in radians, in [0, pi]; sign-insensitive (q ~ -q)."""
    # atan2 of the relative rotation's parts keeps full precision near zero (arccos does not)
    r = mul(conj(normalize(a)), normalize(b))
    return 2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0]))


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-6) -> bool:
    """True when every pair of quaternions is the same rotation within atol radians."""
    return bool(np.all(angle_between(a, b) <= atol))


def align_hemisphere(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Flip each q to the hemisphere of ref (so dot(q, ref) >= 0); used before any linear blend."""
    q = np.asarray(q, dtype=float)
    return np.where(dot(q, ref)[..., None] < 0.0, -q, q)


def nlerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    """Normalised lerp along the shorter arc; t broadcasts as (...,) or scalar."""
    a = np.asarray(a, dtype=float)
    b = align_hemisphere(b, a)
    t = np.asarray(t, dtype=float)[..., None]
    return normalize(a + (b - a) * t)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray | float, eps: float = 1e-8) -> np.ndarray:
    """Spherical linear interpolation along the shorter arc, vectorised.

    Falls back to nlerp where the two rotations are nearly equal (sin of the half angle < eps).
    This hand-written form is used instead of scipy's `Slerp`, which builds an object per call and
    measured about 100x slower for per-tick use.
    """
    if np.ndim(t) == 0 and np.shape(a) == (4,) and np.shape(b) == (4,):
        return _slerp_one(a, b, float(t), eps)
    a = np.asarray(a, dtype=float)
    b = align_hemisphere(b, a)
    t = np.asarray(t, dtype=float)[..., None]
    d = np.clip(dot(a, b), -1.0, 1.0)[..., None]
    theta = np.arccos(d)
    s = np.sin(theta)
    small = s < eps
    s_safe = np.where(small, 1.0, s)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / s_safe)
    wb = np.where(small, t, np.sin(t * theta) / s_safe)
    return normalize(wa * a + wb * b)


def _slerp_one(a: np.ndarray, b: np.ndarray, t: float, eps: float) -> np.ndarray:
    """`slerp` of two single quaternions at a scalar t, in scalars (a per-tick case: the same
    arithmetic as the array form, without a dozen NumPy calls on 4 numbers)."""
    return np.array(slerp_floats(np.asarray(a, dtype=float).tolist(), np.asarray(b, dtype=float).tolist(), t, eps))


def slerp_floats(a4: Sequence[float], b4: Sequence[float], t: float, eps: float = 1e-8) -> list[float]:
    """`slerp` of two quaternions given as four floats each, as a list of four floats (the same
    values as the array form; for callers that hold floats already)."""
    aw, ax, ay, az = a4
    bw, bx, by, bz = b4
    d = ((aw * bw + ax * bx) + ay * by) + az * bz          # sum()'s order, as before
    if d < 0.0:
        bw, bx, by, bz, d = -bw, -bx, -by, -bz, -d
    theta = math.acos(min(max(d, -1.0), 1.0))
    s = math.sin(theta)
    if s < eps:
        wa, wb = 1.0 - t, t
    else:
        wa, wb = math.sin((1.0 - t) * theta) / s, math.sin(t * theta) / s
    qw, qx, qy, qz = wa * aw + wb * bw, wa * ax + wb * bx, wa * ay + wb * by, wa * az + wb * bz
    n = math.sqrt(((qw * qw + qx * qx) + qy * qy) + qz * qz)
    return [1.0, 0.0, 0.0, 0.0] if n < 1e-12 else [qw / n, qx / n, qy / n, qz / n]


def blend(q: np.ndarray, weights: np.ndarray, axis: int = 0, ref: np.ndarray | None = None) -> np.ndarray:
    """Normalised weighted average of rotations along `axis`, with hemisphere alignment.

    q:       (..., N, ..., 4) with the N examples on `axis`
    weights: (N,) weights (need not sum to one; negative weights are allowed but callers should
             avoid them: see blend.py's policy)
    ref:     rotation each example is aligned to before averaging; default the example with the
             largest weight. For rotations within ~90 degrees of each other this equals the
             successive-slerp blend to within a fraction of a degree and costs one pass.
    """
    q = np.asarray(q, dtype=float)
    if axis != 0:
        q = np.moveaxis(q, axis, 0)
    w = np.asarray(weights, dtype=float)
    if ref is None:
        ref = q[int(np.argmax(w))]
    q = align_hemisphere(q, ref)
    acc = (w @ q.reshape(len(q), -1)).reshape(q.shape[1:])      # the weighted sum over axis 0, one matmul
    return normalize(acc)


def from_axis_angle(axis: np.ndarray, angle: np.ndarray | float, eps: float = 1e-12) -> np.ndarray:
    """Rotation of `angle` radians about `axis` (normalised here)."""
    axis = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    u = axis / np.maximum(n, eps)
    half = 0.5 * angle[..., None]
    shape = np.broadcast_shapes(u.shape[:-1], angle.shape)
    out = np.empty((*shape, 4))
    out[..., :1] = np.cos(half)
    out[..., 1:] = u * np.sin(half)
    return out


def from_rotvec(r: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Exponential map: rotation vector (axis * angle) -> quaternion."""
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1)
    half = 0.5 * angle
    # sin(half)/angle, with its limit 1/2 - angle^2/48 near zero
    k = np.where(angle < 1e-4, 0.5 - angle * angle / 48.0, np.sin(half) / np.maximum(angle, eps))
    out = np.empty((*r.shape[:-1], 4))
    out[..., 0] = np.cos(half)
    out[..., 1:] = r * k[..., None]
    return out


def to_rotvec(q: np.ndarray) -> np.ndarray:
    """Logarithm map: quaternion -> rotation vector with angle in [0, pi] (uses the w >= 0 form)."""
    q = canonical(normalize(q))
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # angle/sin(angle/2), with its limit 2 + angle^2/12 near zero
    k = np.where(s < 1e-8, 2.0 + angle * angle / 12.0, angle / np.maximum(s, 1e-300))
    return q[..., 1:] * k[..., None]


exp = from_rotvec
log = to_rotvec


def to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) -> (..., 3, 3) rotation matrices acting on column vectors: I + 2w[u]x + 2[u]x^2."""
    q = normalize(q)
    u = q[..., _SKEW_INDEX] * _SKEW_SIGN
    return np.eye(3) + 2.0 * (q[..., 0, None, None] * u + u @ u)


def from_matrix(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) canonical quaternions (Shepperd's method).

    Rotations under 120° (trace > 0) take the w-first branch in one pass; only the others go
    through the per-matrix choice of the largest of 4w², 4x², 4y², 4z² (numerically stable).
    """
    m = np.asarray(m, dtype=float)
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    out = np.empty((*m.shape[:-2], 4))
    s = np.sqrt(np.maximum(1.0 + trace, 1e-300)) * 2.0
    out[..., 0] = 0.25 * s
    out[..., 1] = (m[..., 2, 1] - m[..., 1, 2]) / s
    out[..., 2] = (m[..., 0, 2] - m[..., 2, 0]) / s
    out[..., 3] = (m[..., 1, 0] - m[..., 0, 1]) / s
    hard = trace <= 0.0
    if np.any(hard):
        out[hard] = _from_matrix_shepperd(m[hard])
    return canonical(normalize(out))


def _from_matrix_shepperd(m: np.ndarray) -> np.ndarray:
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    pick = np.argmax(np.stack([trace, m00, m11, m22], axis=-1), axis=-1)
    s = np.sqrt(np.maximum(1.0 + trace, 1e-300)) * 2.0
    qw = np.stack([0.25 * s, (m[..., 2, 1] - m[..., 1, 2]) / s,
                   (m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 1, 0] - m[..., 0, 1]) / s], axis=-1)
    s = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 1e-300)) * 2.0
    qx = np.stack([(m[..., 2, 1] - m[..., 1, 2]) / s, 0.25 * s,
                   (m[..., 0, 1] + m[..., 1, 0]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s], axis=-1)
    s = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 1e-300)) * 2.0
    qy = np.stack([(m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 0, 1] + m[..., 1, 0]) / s,
                   0.25 * s, (m[..., 1, 2] + m[..., 2, 1]) / s], axis=-1)
    s = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 1e-300)) * 2.0
    qz = np.stack([(m[..., 1, 0] - m[..., 0, 1]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s,
                   (m[..., 1, 2] + m[..., 2, 1]) / s, 0.25 * s], axis=-1)
    p = pick[..., None]
    return np.where(p == 0, qw, np.where(p == 1, qx, np.where(p == 2, qy, qz)))


def _check_order(order: str) -> tuple[int, int, int]:
    order = order.lower()
    if order not in EULER_ORDERS:
        raise ValueError(f"Euler order must be one of {EULER_ORDERS}, not {order!r}")
    return _AXIS[order[0]], _AXIS[order[1]], _AXIS[order[2]]


def from_euler(e: np.ndarray, order: str = "zxy") -> np.ndarray:
    """Euler angles (radians) -> quaternion, R = R_a(e0) · R_b(e1) · R_c(e2) for order "abc".

    This is the BVH convention (SPEC §2): channels `Zrotation Xrotation Yrotation` give
    R = Rz · Rx · Ry acting on column vectors (intrinsic rotations in the listed order).
    """
    e = np.asarray(e, dtype=float)
    axes = _check_order(order)
    q = None
    for k, ax in enumerate(axes):
        half = 0.5 * e[..., k]
        qk = np.zeros((*e.shape[:-1], 4))
        qk[..., 0] = np.cos(half)
        qk[..., 1 + ax] = np.sin(half)
        q = qk if q is None else mul(q, qk)
    assert q is not None
    return q


def to_euler(q: np.ndarray, order: str = "zxy", eps: float = 1e-9) -> np.ndarray:
    """Quaternion -> Euler angles (radians) such that from_euler(to_euler(q, o), o) == q.

    For R = R_i(a) R_j(b) R_k(c) with parity s (+1 for xyz, yzx, zxy; -1 otherwise):
        b = asin(s R[i,k]),  a = atan2(-s R[j,k], R[k,k]),  c = atan2(-s R[i,j], R[i,i]).
    At gimbal lock (cos b ~ 0) c is set to 0 and a = atan2(s R[k,j], R[j,j]).
    """
    i, j, k = _check_order(order)
    s = 1.0 if order.lower() in ("xyz", "yzx", "zxy") else -1.0
    m = to_matrix(q)
    sb = np.clip(s * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sb)
    a = np.arctan2(-s * m[..., j, k], m[..., k, k])
    c = np.arctan2(-s * m[..., i, j], m[..., i, i])
    locked = np.sqrt(m[..., j, k] ** 2 + m[..., k, k] ** 2) < eps
    if np.any(locked):
        a = np.where(locked, np.arctan2(s * m[..., k, j], m[..., j, j]), a)
        c = np.where(locked, 0.0, c)
    return np.stack([a, b, c], axis=-1)


def from_xyzw(q: np.ndarray) -> np.ndarray:
    """(x, y, z, w) as scipy and NiTE store them -> (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def to_xyzw(q: np.ndarray) -> np.ndarray:
    """(w, x, y, z) -> (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def between(u: np.ndarray, v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Shortest-arc rotation taking direction u onto direction v (both (..., 3), any length).

    For opposite directions the rotation is 180 degrees about an axis perpendicular to u.
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), eps)
    v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), eps)
    c = cross(u, v)
    d = np.sum(u * v, axis=-1, keepdims=True)
    q = np.concatenate([1.0 + d, c], axis=-1)
    opposite = (1.0 + d[..., 0]) < eps
    if np.any(opposite):
        # any axis perpendicular to u: cross with the coordinate axis least aligned with u
        pick = np.argmin(np.abs(u), axis=-1)
        e = np.eye(3)[pick]
        perp = cross(u, e)
        q = np.where(opposite[..., None], np.concatenate([np.zeros_like(d), perp], axis=-1), q)
    return normalize(q)


def yaw(q: np.ndarray, forward: np.ndarray | None = None) -> np.ndarray:
    """Heading angle about +Y of the rotated forward axis (+Z by default), radians in (-pi, pi].

    Yaw 0 faces +Z; positive yaw turns +Z toward +X (right-handed about +Y).
    """
    if forward is None and np.shape(q) == (4,):        # one rotation of +Z (per tick): its matrix's 3rd column
        w, x, y, z = np.asarray(q, dtype=float).tolist()
        return np.float64(math.atan2(2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y)))  # type: ignore[return-value]
    f = np.array([0.0, 0.0, 1.0]) if forward is None else np.asarray(forward, dtype=float)
    d = rotate(q, np.broadcast_to(f, (*np.shape(q)[:-1], 3)))
    return np.arctan2(d[..., 0], d[..., 2])


def from_yaw(angle: np.ndarray | float) -> np.ndarray:
    """Rotation of `angle` radians about +Y."""
    if isinstance(angle, (float, int)) or (isinstance(angle, np.ndarray) and angle.ndim == 0) \
            or isinstance(angle, np.floating):
        half = 0.5 * float(angle)
        return np.array([math.cos(half), 0.0, math.sin(half), 0.0])
    angle = np.asarray(angle, dtype=float)
    out = np.zeros((*angle.shape, 4))
    out[..., 0] = np.cos(0.5 * angle)
    out[..., 2] = np.sin(0.5 * angle)
    return out


def swing_twist(q: np.ndarray, axis: np.ndarray, eps: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Decompose q = swing * twist, twist about `axis` (..., 3) unit, swing perpendicular to it."""
    q = np.asarray(q, dtype=float)
    axis = np.asarray(axis, dtype=float)
    p = np.sum(q[..., 1:] * axis, axis=-1, keepdims=True) * axis
    twist = np.concatenate([q[..., :1], p], axis=-1)
    n = np.linalg.norm(twist, axis=-1, keepdims=True)
    twist = np.where(n < eps, identity(()), twist / np.maximum(n, eps))
    swing = mul(q, conj(twist))
    return swing, twist
