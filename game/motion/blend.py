"""Blend spaces of step cycles (paper §3.3.2, SPEC §3.5): eq. (6) weights, eq. (8)/(9) time
normalisation, and the tabulated examples that are sampled and blended every tick.

Glossary (the paper's symbols where it has them):
    p, p_i     blend parameter (speed v in m/s, optionally turn rate in rad/s), of example i
    w_m(p)     weight of example m at p (eq. 6): a_m · A(p) + sum_j r_mj R_j(p)
    A(p)       linear basis [1, p];  R_j(p) radial basis centred on example j (cubic B-spline of
               |p - p_j| / alpha_j, alpha_j the distance from p_j to its nearest other example)
    k_0..k_K   key times of a cycle (its contact events, fractional frames); here K = 2:
               lead landing, the lift-off between, the other foot's landing
    g          generic time in [0, 1] of one step cycle (eq. 8); f(g) the frame of a clip (eq. 9)
    D_i, S_i, L_i  cycle duration (s), speed (m/s), step length S_i D_i (m) of example i
    heading frame  a ground-plane frame (position c, yaw h) that follows the clip's travel,
               smoothed over one stride so the pelvis's own sway and yaw swing stay in the pose;
               root motion is its displacement, the pelvis is posed relative to it

Policies (docs/splicing.md):
    negative weights   the cardinal weights sum to one and reproduce p exactly (linear precision)
                       but can dip below zero between examples; they are clamped to zero and the
                       rest renormalised (`clamp_weights`). At an example's own parameter the weights
                       are still exactly (0, .., 1, .., 0).
    outside the hull   the query is projected onto the examples' convex hull (an interval in 1D,
                       a polygon in 2D); the caller time-scales playback to reach the target
                       speed within a stated factor (SpliceSettings.max_time_scale)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from game.motion import kernels, kinematics, quat
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.motion.clip import Clip
    from collections.abc import Callable, Sequence

LEADS = ("left", "right")


# -------------------------------------------------------------------------------------------------
# Eq. (6): cardinal weights by scattered-data interpolation


def cubic_bspline(x: np.ndarray) -> np.ndarray:
    """The radial profile of Rose et al.'s "Verbs and Adverbs": a cubic B-spline of x = r / alpha,
    2/3 at 0, support [0, 2), smooth (C2), never negative."""
    x = np.abs(np.asarray(x, dtype=float))
    inner = 2.0 / 3.0 - x * x + 0.5 * x ** 3
    outer = (2.0 - x) ** 3 / 6.0
    return np.where(x < 1.0, inner, np.where(x < 2.0, outer, 0.0))


@dataclass(frozen=True, eq=False)
class CardinalBasis:
    """Fitted eq. (6) for N examples in D parameters (already divided by `scale`).

    centres: (N, D) example parameters (scaled);  scale: (D,) units of each parameter axis
    a:       (D + 1, N) linear coefficients (column m: a_m);  r: (N, N) radial coefficients r_jm
    alpha:   (N,) dilation of each example's radial basis
    lo, hi:  (D,) bounds of the examples (scaled);  hull: (E, D + 1) half-planes n·p + b <= 0 of
             the convex hull (2D only), hull_points: (V, D) its vertices in order
    """

    centres: np.ndarray
    scale: np.ndarray
    a: np.ndarray
    r: np.ndarray
    alpha: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    hull: np.ndarray | None = None
    hull_points: np.ndarray | None = None

    @property
    def dims(self) -> int:
        return int(self.centres.shape[1])


def fit_cardinal(params: np.ndarray, scale: np.ndarray | float = 1.0) -> CardinalBasis:
    """Eq. (6), §3.3.2: fit w_m(p) = a_m · A(p) + sum_j r_mj R_j(p) with w_m(p_i) = δ_mi.

    The linear part is the least-squares fit of the δ's (Park et al. 2002), the radial part
    interpolates what it leaves (Sloan et al. 2001). `params` (N, D) or (N,); `scale` divides each
    axis so that distances mix speed and turn rate sensibly. Examples must be distinct.
    """
    p = np.asarray(params, dtype=float)
    p = p[:, None] if p.ndim == 1 else p
    scale = np.broadcast_to(np.asarray(scale, dtype=float), (p.shape[1],)).copy()
    c = p / scale
    n, d = c.shape
    dist = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)
    if n > 1 and np.min(dist[~np.eye(n, dtype=bool)]) < 1e-9:
        raise ValueError("blend examples must have distinct parameters")
    alpha = np.where(n > 1, np.min(np.where(np.eye(n, dtype=bool), np.inf, dist), axis=1), 1.0)
    A = np.concatenate([np.ones((n, 1)), c], axis=1)                    # (N, D + 1)
    a = np.linalg.lstsq(A, np.eye(n), rcond=None)[0]                     # (D + 1, N)
    residual = np.eye(n) - A @ a                                         # (N_i, N_m)
    phi = cubic_bspline(dist / alpha[None, :])                           # phi[i, j] = R_j(p_i)
    r = np.linalg.lstsq(phi, residual, rcond=None)[0]                    # (N_j, N_m)
    hull = convex_hull_2d(c) if d == 2 and n >= 3 else None
    hull, hull_points = (None, None) if hull is None else hull
    return CardinalBasis(c, scale, a, r, alpha, c.min(axis=0), c.max(axis=0), hull, hull_points)


def convex_hull_2d(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The convex hull of 2-D points (N, 2): (equations (E, 3), vertices (E, 2)), as
    scipy.spatial.ConvexHull gives them: each edge's unit outward normal and offset, n · p + b <= 0
    inside, and the vertices counter-clockwise, edge k from vertex k to vertex k + 1; None when
    the points are collinear (Qhull's error). Andrew's monotone chain. Hand-written because
    importing scipy.spatial took about 0.1 s of the start-up `wipnav bench` times (issue 23:
    <= 1.0 s to the first tick), for the hull of a blend space's few examples."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)    # sorted by x, then y
    if len(pts) < 3:
        return None

    def chain(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 1e-12:
                out.pop()
            out.append(p)
        return out

    ring = chain(pts)[:-1] + chain(pts[::-1])[:-1]
    if len(ring) < 3:
        return None
    vertices = np.array(ring)
    d = np.roll(vertices, -1, axis=0) - vertices
    normals = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
    return np.concatenate([normals, -np.sum(normals * vertices, axis=1)[:, None]], axis=1), vertices


def _turn(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """The z of (a - o) x (b - o): > 0 when o, a, b turn counter-clockwise."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def eq6_weights(basis: CardinalBasis, p: np.ndarray) -> np.ndarray:
    """Eq. (6), §3.3.2: the raw cardinal weights (..., N) at scaled parameters p (..., D)."""
    p = np.asarray(p, dtype=float)
    A = np.concatenate([np.ones((*p.shape[:-1], 1)), p], axis=-1)
    d = p[..., None, :] - basis.centres
    dist = np.sqrt(np.add.reduce(d * d, axis=-1))           # np.linalg.norm's own sum, without its overhead
    return A @ basis.a + cubic_bspline(dist / basis.alpha) @ basis.r


def clamp_weights(w: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """The negative-weight policy: weights below `floor` become zero, the rest sum to one."""
    w = np.where(w > floor, w, 0.0)
    total = np.sum(w, axis=-1, keepdims=True)
    return np.where(total > 1e-12, w / np.maximum(total, 1e-12), 1.0 / w.shape[-1])


def project_to_hull(basis: CardinalBasis, p: np.ndarray) -> np.ndarray:
    """The parameter (D,) nearest to p inside the examples' hull, keeping the turn rate.

    1D: the speed clamped to the examples' range. 2D: the turn rate (axis 1) is clamped to the
    examples' range, then the speed to the hull's extent at that turn rate, so a fast straight
    walk asks for the fastest straight example rather than a turning one. Collinear examples:
    the bounding box.
    """
    p = np.asarray(p, dtype=float)
    if basis.hull is None or basis.hull_points is None or p.shape != (2,):
        return np.clip(p, basis.lo, basis.hi)
    # 2D, per query: floats over the hull's few edges (min(max()) is np.clip's value for floats)
    normals, offsets, edges, (lo_x, lo_y), (hi_x, hi_y) = _hull_edges(basis)
    if np.all(normals @ p + offsets <= 1e-12):
        return p
    px, py = p.tolist()
    y = min(max(py, lo_y), hi_y)
    xs = []
    for ax, ay, ex, ey in edges:           # the edges crossing the line at y, where they cross it
        if not (min(ay, ay + ey) <= y + 1e-12 and y - 1e-12 <= max(ay, ay + ey)):
            continue
        if abs(ey) > 1e-12:
            xs.append(ax + min(max((y - ay) / ey, 0.0), 1.0) * ex)
        else:                               # along the line: both ends
            xs += [ax + 0.0 * ex, ax + ex]
    xs = [x for x in xs if math.isfinite(x)]
    if not xs:
        return np.array([min(max(px, lo_x), hi_x), y])
    return np.array([min(max(px, min(xs)), max(xs)), y])


@functools.lru_cache(maxsize=64)
def _hull_edges(basis: CardinalBasis) -> tuple:
    """A 2D basis' hull as `project_to_hull` reads it: facet normals (E, 2) and offsets (E,), each
    edge (x, y of its start, x, y of its extent to the next vertex) as floats, the bounds' floats.
    Static: once per basis (the bases hash by identity)."""
    assert basis.hull is not None
    assert basis.hull_points is not None
    v = basis.hull_points
    e = np.roll(v, -1, axis=0) - v
    edges = [(float(a[0]), float(a[1]), float(d[0]), float(d[1])) for a, d in zip(v, e, strict=True)]
    return (np.ascontiguousarray(basis.hull[:, :-1]), np.ascontiguousarray(basis.hull[:, -1]), edges,
            tuple(basis.lo.tolist()), tuple(basis.hi.tolist()))


@functools.lru_cache(maxsize=64)
def kernel_basis(basis: CardinalBasis) -> tuple[np.ndarray, ...]:
    """A basis as kernels.blend_candidates reads it: centres (N, D), a (D + 1, N), r (N, N),
    alpha (N,), lo, hi (D,), the hull's normals (E, 2), offsets (E,) and edges (V, 4) (start x, y,
    extent to the next vertex; no rows without a 2D hull), each C-contiguous float64. Static: once
    per basis (the bases hash by identity)."""
    if basis.dims == 2 and basis.hull is not None and basis.hull_points is not None:
        normals, offsets, edges = _hull_edges(basis)[:3]
        hull = (normals, offsets, np.array(edges, dtype=float).reshape(-1, 4))
    else:
        hull = (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 4)))
    return tuple(np.ascontiguousarray(x, dtype=float)
                 for x in (basis.centres, basis.a, basis.r, basis.alpha, basis.lo, basis.hi, *hull))


def blend_weights(basis: CardinalBasis, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (N,) for physical parameters (D,): projected onto the hull, eq. (6), clamped.

    Returns (weights, the projected parameters in physical units)."""
    p = project_to_hull(basis, np.asarray(params, dtype=float) / basis.scale)
    return clamp_weights(eq6_weights(basis, p)), p * basis.scale


# -------------------------------------------------------------------------------------------------
# Eq. (8), (9): time normalisation


def _knots(keys: np.ndarray, knots: np.ndarray | None) -> np.ndarray:
    K = keys.shape[-1] - 1
    return np.linspace(0.0, 1.0, K + 1) if knots is None else np.asarray(knots, dtype=float)


def eq8_generic_time(f: np.ndarray, keys: np.ndarray, knots: np.ndarray | None = None) -> np.ndarray:
    """Eq. (8), §3.3.2 as SPEC §3.5 restates it: the key times k_0 < .. < k_K of a cycle map to
    generic times u_0 = 0 < .. < u_K = 1, linearly between: for k_m <= f < k_{m+1},
    g(f) = u_m + (u_{m+1} - u_m) (f - k_m) / (k_{m+1} - k_m).

    f (...,) frames, keys (..., K + 1); knots u (K + 1,) default m / K (the paper's even split;
    a blend space uses its examples' mean key-time fractions so g runs evenly in time).
    Outside [k_0, k_K] the end segments are extended.
    """
    f = np.asarray(f, dtype=float)
    keys = np.asarray(keys, dtype=float)
    shape = np.broadcast_shapes(f.shape, keys.shape[:-1])
    f = np.broadcast_to(f, shape)
    keys = np.broadcast_to(keys, shape + keys.shape[-1:])
    u = _knots(keys, knots)
    K = keys.shape[-1] - 1
    m = np.clip(np.sum(keys[..., 1:-1] <= f[..., None], axis=-1), 0, K - 1)
    k0 = np.take_along_axis(keys, m[..., None], axis=-1)[..., 0]
    k1 = np.take_along_axis(keys, m[..., None] + 1, axis=-1)[..., 0]
    return u[m] + (u[m + 1] - u[m]) * (f - k0) / (k1 - k0)


def eq9_frame(g: np.ndarray | float, keys: np.ndarray, knots: np.ndarray | None = None) -> np.ndarray:
    """Eq. (9), §3.3.2 as SPEC §3.5 restates it (the inverse of eq. 8): for u_m <= g < u_{m+1},
    f(g) = k_m + (k_{m+1} - k_m) (g - u_m) / (u_{m+1} - u_m): the fractional frame of a clip for
    generic time g.

    g broadcasts against keys (..., K + 1) (a scalar g gives one frame per cycle); knots as in eq. 8;
    g outside [0, 1] extends the end segments.
    """
    keys = np.asarray(keys, dtype=float)
    g = np.asarray(g, dtype=float)
    shape = np.broadcast_shapes(g.shape, keys.shape[:-1])
    g = np.broadcast_to(g, shape)
    keys = np.broadcast_to(keys, shape + keys.shape[-1:])
    u = _knots(keys, knots)
    K = keys.shape[-1] - 1
    m = np.clip(np.sum(u[1:-1] <= g[..., None], axis=-1), 0, K - 1)
    k0 = np.take_along_axis(keys, m[..., None], axis=-1)[..., 0]
    k1 = np.take_along_axis(keys, m[..., None] + 1, axis=-1)[..., 0]
    return k0 + (k1 - k0) * (g - u[m]) / (u[m + 1] - u[m])


def key_fractions(keys: np.ndarray) -> np.ndarray:
    """(..., K + 1) key-time fractions (k_m - k_0) / (k_K - k_0) of cycles' key times."""
    keys = np.asarray(keys, dtype=float)
    return (keys - keys[..., :1]) / (keys[..., -1:] - keys[..., :1])


def knots_for(ex: Examples, w: np.ndarray) -> np.ndarray:
    """(K + 1,) knots u of eq. 8/9 for a blend with weights w: the weighted mean of the examples'
    key-time fractions, so that g advancing at dt / D(w) plays the blend evenly (exactly, for a
    single example) and every example's k_m is reached at the same generic time."""
    return np.asarray(w, dtype=float) @ ex.fractions


# -------------------------------------------------------------------------------------------------
# Examples: step cycles tabulated over frames, relative to their heading frame

TABLE_MARGIN = 4      # frames kept before k_0 and after k_K (sampling just outside a cycle)


@dataclass(frozen=True, eq=False)
class Examples:
    """The step cycles of one lead, tabulated for cheap vectorised sampling (N examples, T frames).

    joints:     (Jl,) character joints the rotations are for (the lower body less the root)
    keys:       (N, 3) key times as fractional rows of the tables
    rotations:  (N, T, Jl, 4) local rotations of those joints
    pelvis_rot: (N, T, 4) root rotation relative to the heading frame
    pelvis_pos: (N, T, 3) root position in the heading frame (y: its height above the ground)
    track:      (N, T, 3) heading frame per row: ground x, z and yaw (unwrapped), cycle coordinates
                (the heading frame at k_0 is the origin)
    planted:    (N, T, 2) 1.0 where the clip has the left / right foot planted (`planted_feet`)
    rows:       (N,) valid rows of each table (the rest repeat the last)
    duration, speed, turn, length: (N,) s, m/s, rad/s, m; length is the heading frame's travel
                over the cycle (what root motion covers: `track_length`), speed = length / duration
    names:      (N,) "file:start-end" of each example
    fractions:  (N, 3) each example's key-time fractions (k_m - k_0) / (k_2 - k_0); the knots of
                eq. 8/9 for a blend are their weighted mean (`knots_for`), so generic time runs
                evenly in the blend's own time
    sliding:    (N,) each cycle's own foot sliding as captured, re-grounded (metrics.foot_sliding of
                its ankles over its frames after k_0 up to k_2, m/s; NaN without the feet): what a
                splice of it is held to
    """

    lead: int
    joints: np.ndarray
    keys: np.ndarray
    rotations: np.ndarray
    pelvis_rot: np.ndarray
    pelvis_pos: np.ndarray
    track: np.ndarray
    planted: np.ndarray
    rows: np.ndarray
    duration: np.ndarray
    speed: np.ndarray
    turn: np.ndarray
    length: np.ndarray
    names: tuple[str, ...]
    fractions: np.ndarray
    sliding: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.keys.shape[0])


def heading_track(g_pos: np.ndarray, hips: tuple[int, int], pelvis: int, window: int) -> np.ndarray:
    """(F, 3) heading frame over frames of world joint positions (F, J, 3): the pelvis's ground
    position and the hip line's facing yaw, each a centred moving average over `window` frames
    (one stride), so the per-step sway and yaw swing of the pelvis cancel. Yaw is unwrapped."""
    across = g_pos[:, hips[0]] - g_pos[:, hips[1]]                          # left hip - right hip
    fwd = quat.cross(across, np.array([0.0, 1.0, 0.0]))
    yaw = np.unwrap(np.arctan2(fwd[:, 0], fwd[:, 2]))
    xz = g_pos[:, pelvis][:, [0, 2]]
    w = max(int(window), 1)
    out = np.empty((len(g_pos), 3))
    out[:, :2] = moving_average(xz, w)
    out[:, 2] = moving_average(yaw, w)
    return out


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """The centred moving average over `window` rows of x (F, ...), the ends repeated beyond the
    first and last rows: scipy.ndimage.uniform_filter1d(x, window, axis=0, mode="nearest"), the
    same to rounding. Hand-written because importing scipy.ndimage took 0.1-0.3 s of the start-up
    that `wipnav bench` times (issue 23: <= 1.0 s to the first tick), and this was its only use there."""
    x = np.asarray(x, dtype=float)
    w = max(int(window), 1)
    padded = np.concatenate([np.repeat(x[:1], w // 2, axis=0), x, np.repeat(x[-1:], (w - 1) // 2, axis=0)])
    total = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(padded, axis=0)])
    return (total[w:] - total[:-w]) / w


def track_length(track: np.ndarray, keys: np.ndarray) -> float:
    """The ground distance (m) the heading frame (rows, 3) covers from key time k_0 to k_K
    (fractional rows, linear between them): the step length root motion really travels."""
    rows = np.arange(len(track), dtype=float)
    a = np.array([np.interp(keys[0], rows, track[:, i]) for i in (0, 1)])
    b = np.array([np.interp(keys[-1], rows, track[:, i]) for i in (0, 1)])
    return float(np.linalg.norm(b - a))


PLANT_SPEED = 0.3      # m/s: a foot joint slower than this, and
PLANT_HEIGHT = 0.02    # m: within this of its stance height (below), is planted in the clip


def planted_feet(g_pos: np.ndarray, feet: tuple[int, int], fps: float) -> np.ndarray:
    """(F, 2) bool: the clip's own foot plants over consecutive frames of world positions (F, J, 3):
    the foot joint is slow (PLANT_SPEED, horizontal speed by central differences) and low
    (PLANT_HEIGHT above its stance height: its lowest height over the slow frames). Stricter than
    the key times, whose landing is the heel strike while the ankle still rolls forward.

    Low is measured from the stance, not from the foot's lowest point: a run's heel strike dips
    the ankle below the stance that follows while it is still moving (the shipped run clip's
    ankle: 0.015 m at the strike, 0.037-0.046 m through the stance), and measured from that dip
    no stance frame was low. In the walks the lowest point is itself slow, so the two agree. A
    foot with no slow frame has no plant.
    """
    p = g_pos[:, list(feet)]
    v = np.zeros(p.shape[:2])
    if len(p) > 2:
        v[1:-1] = np.linalg.norm((p[2:] - p[:-2])[..., [0, 2]], axis=-1) * fps / 2.0
        v[0], v[-1] = v[1], v[-2]
    slow = v < PLANT_SPEED
    y = p[..., 1]
    stance = np.min(np.where(slow, y, np.inf), axis=0)          # (2,): inf for a foot never slow
    return slow & (y - stance < PLANT_HEIGHT)


GROUND_PERCENTILE = 5.0   # the planted level of an ankle: this percentile of its height over the clip


def ankle_level(g_pos: np.ndarray, feet: tuple[int, int]) -> np.ndarray:
    """(2,) the planted level of each ankle over frames of world positions (F, J, 3): the
    GROUND_PERCENTILE of its height, i.e. the foot flat on the ground (a character's sole height
    is measured this way, and `ground_offset` puts every clip's ankles at it)."""
    return np.percentile(g_pos[:, list(feet), 1], GROUND_PERCENTILE, axis=0)


def ground_offset(clip: Clip, feet: tuple[int, int], sole_height: np.ndarray) -> float:
    """The height (m) to raise a clip by so its planted ankles (`ankle_level`, over its frames:
    one loop of a looped clip) stand `sole_height` ((2,) or scalar, m) over y = 0: the median over
    the two feet of sole_height - level. Clips are captured on floors of their own: the shipped
    run's ankles are planted 1.8 cm lower than the walks' (its soles would stand in the floor)."""
    n = clip.period if clip.loop else clip.num_frames
    rot, pos = clip.sample(np.arange(n, dtype=float))
    _, g_pos = kinematics.forward(rot, pos, clip.skeleton.parents, clip.skeleton.levels)
    return float(np.median(np.asarray(sole_height, dtype=float) - ankle_level(g_pos, feet)))


def tabulate(cycles: Sequence, lead: int, joints: np.ndarray, hips: tuple[int, int], pelvis: int,
             adapt: Callable[[Clip], Clip] | None = None, feet: tuple[int, int] | None = None,
             sole_height: np.ndarray | None = None) -> Examples:
    """Tabulate step cycles (game.motion.cycles.StepCycle, all of one lead) for blending.

    Each cycle's frames floor(k_0) - M .. ceil(k_2) + M are sampled from its clip (brought onto
    the character's skeleton by `adapt`, e.g. the Bandai rebase), the heading frame is tracked over
    a stride around them, and the pelvis (the character's root, joint 0) is expressed relative to
    it; with `feet` (ankle joints), the clip's own foot plants are labelled (`planted_feet`), and
    with `sole_height` too each clip is re-grounded: its pelvis raised by `ground_offset`, so all
    clips plant their feet on the same floor. Runs once per character type at load time.
    """
    if not cycles:
        raise ValueError("a blend space needs at least one cycle of each lead")
    adapted: dict[int, tuple[Clip, float]] = {}
    tables = []
    for c in cycles:
        if id(c.clip) not in adapted:
            clip = adapt(c.clip) if adapt else c.clip
            rise = ground_offset(clip, feet, sole_height) if feet is not None and sole_height is not None else 0.0
            adapted[id(c.clip)] = clip, rise
        clip, rise = adapted[id(c.clip)]
        k = np.asarray(c.key_times, dtype=float)
        stride = max(int(round(2.0 * (k[-1] - k[0]))), 1) | 1                 # odd, about two steps
        first = int(np.floor(k[0])) - TABLE_MARGIN
        last = int(np.ceil(k[-1])) + TABLE_MARGIN
        pad = stride // 2
        frames = np.arange(first - pad, last + pad + 1)
        rot, pos = clip.sample(frames.astype(float))
        sk = clip.skeleton
        g_rot, g_pos = kinematics.forward(rot, pos, sk.parents, sk.levels)
        track = heading_track(g_pos, hips, pelvis, stride)[pad:len(frames) - pad]
        rot, g_rot, g_pos = rot[pad:len(frames) - pad], g_rot[pad:len(frames) - pad], g_pos[pad:len(frames) - pad]
        # cycle coordinates start at the first key, k_0: every example's heading frame is at the
        # origin at g = 0, so frames of several examples can be averaged (blend_sample)
        origin = np.array([np.interp(k[0] - first, np.arange(len(track), dtype=float), track[:, i]) for i in range(3)])
        to_local = quat.from_yaw(-origin[2])
        rel = np.empty_like(track)
        d = np.zeros((len(track), 3))
        d[:, [0, 2]] = track[:, :2] - origin[:2]
        rel[:, [0, 1]] = quat.rotate(to_local, d)[:, [0, 2]]
        rel[:, 2] = track[:, 2] - origin[2]
        heading = quat.from_yaw(track[:, 2])
        off = g_pos[:, 0].copy()
        off[:, [0, 2]] -= track[:, :2]
        p_pos = quat.inv_rotate(heading, off)
        p_pos[:, 1] += rise
        p_rot = quat.inv_mul(heading, g_rot[:, 0])
        plant = (planted_feet(g_pos, feet, clip.fps) if feet is not None
                 else np.zeros((len(g_pos), 2), dtype=bool))
        tables.append((k - first, rot[:, joints], p_rot, p_pos, rel, c, plant, track_length(rel, k - first),
                       cycle_sliding(g_pos, feet, k - first, rise, sole_height, clip.fps)))
    T = max(len(t[1]) for t in tables)

    def pad_rows(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a, np.repeat(a[-1:], T - len(a), axis=0)], axis=0)

    return Examples(
        lead=lead, joints=np.asarray(joints, dtype=int),
        keys=np.array([t[0] for t in tables]),
        rotations=np.stack([pad_rows(t[1]) for t in tables]),
        pelvis_rot=np.stack([pad_rows(quat.canonical(t[2])) for t in tables]),
        pelvis_pos=np.stack([pad_rows(t[3]) for t in tables]),
        track=np.stack([pad_rows(t[4]) for t in tables]),
        rows=np.array([len(t[1]) for t in tables]),
        planted=np.stack([pad_rows(t[6]) for t in tables]).astype(float),
        duration=np.array([t[5].duration_s for t in tables]),
        speed=np.array([t[7] / t[5].duration_s for t in tables]),
        turn=np.array([t[5].turn_rate for t in tables]),
        length=np.array([t[7] for t in tables]),
        names=tuple(f"{t[5].file}:{t[5].start_frame}-{t[5].end_frame}" for t in tables),
        fractions=key_fractions(np.array([t[0] for t in tables])),
        sliding=np.array([t[8] for t in tables]),
    )


def cycle_sliding(g_pos: np.ndarray, feet: tuple[int, int] | None, keys: np.ndarray, rise: float,
                  sole_height: np.ndarray | None, fps: float) -> float:
    """metrics.foot_sliding of a cycle's ankles (world positions (T, J, 3) of its table's rows,
    `keys` its key times as rows) over its rows after k_0 up to k_2 (a clip's cycles, one after the
    other, count each frame once), the clip raised by `rise` (its re-grounding) and the soles
    `sole_height` under the ankles; NaN without the feet."""
    from game.motion import metrics

    if feet is None or sole_height is None:
        return float("nan")
    a, b = int(np.floor(keys[0])), int(np.floor(keys[-1]))     # (row a only gives row a + 1 its speed)
    p = np.array(g_pos[a:b + 1][:, list(feet)], dtype=float)
    p[..., 1] += rise
    return metrics.foot_sliding(metrics.sole_points(p, np.broadcast_to(sole_height, (2,))), 1.0 / fps)


@dataclass(frozen=True, eq=False)
class Sample:
    """The examples at one generic time: (N, Jl, 4) rotations, (N, 4) pelvis rotation and (N, 3)
    position relative to the heading frame, (N, 3) heading frame (x, z, yaw) in cycle coordinates,
    (N, 2) foot plants (of the nearer row)."""

    rotations: np.ndarray
    pelvis_rot: np.ndarray
    pelvis_pos: np.ndarray
    track: np.ndarray
    planted: np.ndarray


def _rows(ex: Examples, g: float, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Table rows (i0, i0 + 1) and the fraction between them of every example at generic time g:
    eq. (9) for a scalar g, written out for the per-tick path (no broadcasting machinery)."""
    u = np.asarray(knots, dtype=float)
    m = min(max(int(np.searchsorted(u[1:-1], g, side="right")), 0), len(u) - 2)
    k0, k1 = ex.keys[:, m], ex.keys[:, m + 1]
    f = k0 + (k1 - k0) * ((g - u[m]) / (u[m + 1] - u[m]))
    f = np.minimum(np.maximum(f, 0.0), ex.rows - 1.0)
    i0 = np.minimum(f.astype(int), ex.rows - 2)
    return i0, i0 + 1, f - i0


def plants_at(ex: Examples, g: float, w: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """(2,) bool: the feet the blend (weights `w`) plants at generic time g, as `blend_sample`'s
    weighted majority of the examples' nearer rows has them (without sampling the pose; compiled
    where numba is installed, kernels.plants_at)."""
    if kernels.AVAILABLE:
        return kernels.plants_at(float(g), np.asarray(knots, dtype=float), ex.keys, ex.rows, ex.planted,
                                 np.asarray(w, dtype=float))
    return _majority(w, _nearer_plants(ex, *_rows(ex, g, knots)))


def _nearer_plants(ex: Examples, i0: np.ndarray, i1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 2) each example's plants at the table row nearer its time (rows i0, i1, fraction t)."""
    return ex.planted[np.arange(len(ex)), np.where(t < 0.5, i0, i1)]


def _majority(w: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """(2,) bool: the feet planted by examples of more than half the blend's weight `w`."""
    return (np.asarray(w, dtype=float) @ planted) > 0.5


def sample(ex: Examples, g: float, knots: np.ndarray) -> Sample:
    """Every example at generic time g (eq. 9 per example with the blend's knots), interpolated
    between table rows (rows are one clip frame apart, so nlerp is within 1e-4 rad of slerp)."""
    i0, i1, t = _rows(ex, g, knots)
    n = np.arange(len(ex))
    tt = t[:, None]
    rot = quat.nlerp(ex.rotations[n, i0], ex.rotations[n, i1], tt)
    prot = quat.nlerp(ex.pelvis_rot[n, i0], ex.pelvis_rot[n, i1], t)
    ppos = ex.pelvis_pos[n, i0] + (ex.pelvis_pos[n, i1] - ex.pelvis_pos[n, i0]) * tt
    trk = ex.track[n, i0] + (ex.track[n, i1] - ex.track[n, i0]) * tt
    return Sample(rot, prot, ppos, trk, _nearer_plants(ex, i0, i1, t))


def blend_sample(s: Sample, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The blended pose (§3.3.2): rotations (Jl, 4) by the normalised weighted quaternion average
    with hemisphere alignment (quat.blend); the pelvis rotation (4,) and position (3,) relative to
    the blended heading frame (`blended_heading`), blended in the cycle's coordinates
    (`cycle_pelvis`); (2,) bool feet planted by a weighted majority of the examples.

    Why in the cycle's coordinates: each example's heading frame turns at its own rate, and its
    pose relative to that frame (a stance foot swinging round the turning frame) is only right in
    that frame. Averaged relative to each example's own frame and then placed in the blended one,
    the default walks' sharpest left and right turns blended half and half drifted their planted
    foot at a median 0.15-0.16 m/s through the whole stance, against 0.01-0.03 for either alone."""
    pr, pp = cycle_pelvis(s.track, s.pelvis_rot, s.pelvis_pos)
    q = quat.blend(np.concatenate([s.rotations, pr[:, None]], axis=1), w, axis=0)   # one pass
    yaw, ground = blended_heading(s.track, w)
    inv = quat.from_yaw(-yaw)
    return q[:-1], quat.mul(inv, q[-1]), quat.rotate(inv, w @ pp - ground), _majority(w, s.planted)


def cycle_pelvis(track: np.ndarray, pelvis_rot: np.ndarray, pelvis_pos: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Each example's pelvis in the cycle's coordinates: its rotation (N, 4) and position (N, 3)
    relative to its heading frame (track (N, 3): x, z, yaw) placed by that frame."""
    heading = quat.from_yaw(track[:, 2])
    pos = quat.rotate(heading, pelvis_pos)
    pos[:, 0] += track[:, 0]
    pos[:, 2] += track[:, 1]
    return quat.mul(heading, pelvis_rot), pos


def blended_heading(track: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray]:
    """The blended heading frame in the cycle's coordinates: (yaw, ground point (3,)), the weighted
    means of the examples' (N, 3) frames (their origins are all the cycle's start, k_0)."""
    return float(w @ track[:, 2]), np.array([w @ track[:, 0], 0.0, w @ track[:, 1]])


def sample_blend(ex: Examples, g: float, w: np.ndarray, knots: np.ndarray | None = None) -> tuple[tuple, np.ndarray]:
    """`blend_sample(sample(ex, g, knots), w)` and the sample's heading frames (N, 3): the per-tick
    blend, in one compiled pass where numba is installed (game.motion.kernels.sample_blend, ~1/15
    of the NumPy time; tests/motion/test_kernels.py checks both agree). knots: knots_for(ex, w)."""
    knots = knots_for(ex, w) if knots is None else knots
    if kernels.AVAILABLE:
        rot, prot, ppos, planted, track = kernels.sample_blend(
            float(g), np.asarray(knots, dtype=float), ex.keys, ex.rows, ex.rotations, ex.pelvis_rot, ex.pelvis_pos,
            ex.track, ex.planted, np.asarray(w, dtype=float))
        return (rot, prot, ppos, planted), track
    smp = sample(ex, g, knots)
    return blend_sample(smp, w), smp.track


def sample_track(ex: Examples, g: float, knots: np.ndarray) -> np.ndarray:
    """(N, 3) every example's heading frame (x, z, yaw in cycle coordinates) at generic time g."""
    if kernels.AVAILABLE:
        return kernels.sample_track(float(g), np.asarray(knots, dtype=float), ex.keys, ex.rows, ex.track)
    i0, i1, t = _rows(ex, g, knots)
    n = np.arange(len(ex))
    return ex.track[n, i0] + (ex.track[n, i1] - ex.track[n, i0]) * t[:, None]


def track_delta(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
    """§3.3.3: the blended heading frame's motion from tracks a to b (N, 3) (`sample_track`),
    expressed in the frame at a: ((3,) ground displacement with y = 0, yaw change).

    The distance is the blend of each example's own, in its own frame (so a blend walks at the
    speed its weights give: the step lengths the blend space queries are w · length); the
    direction is that of the blended heading frame (`blended_heading`), the frame
    `blend_sample` places the pelvis in, so the root and the pose agree on where a planted foot is.
    The two directions differ only when examples turning at different rates are blended."""
    if kernels.AVAILABLE and a.shape == b.shape and a.ndim == 2:      # per tick: one compiled call
        delta, yaw = kernels.track_delta(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
                                         np.asarray(w, dtype=float))
        return delta, float(yaw)
    d = b - a
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    # rotate (dx, dz) by -yaw (quat.from_yaw's sign: +yaw turns +Z toward +X)
    own = np.array([w @ (c * d[:, 0] - s * d[:, 1]), 0.0, w @ (s * d[:, 0] + c * d[:, 1])])
    yaw_a, ground_a = blended_heading(a, w)
    along = quat.rotate(quat.from_yaw(-yaw_a), blended_heading(b, w)[1] - ground_a)
    norm = float(np.linalg.norm(along))
    delta = along * (float(np.linalg.norm(own)) / norm) if norm > 1e-12 else own
    return delta, float(w @ d[:, 2])


def compose_deltas(d1: np.ndarray, yaw1: float, d2: np.ndarray, yaw2: float) -> tuple[np.ndarray, float]:
    """Ground motion d1 (then a turn by yaw1) followed by d2 expressed in the turned frame."""
    return d1 + quat.rotate(quat.from_yaw(yaw1), d2), yaw1 + yaw2
