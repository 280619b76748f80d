"""Triangle geometry for the renderer, as NumPy arrays (no GL here, so all of it is unit-tested).

Every builder returns positions (V, 3), normals (V, 3) and triangle indices (T, 3) (int), or
fills preallocated arrays in place for the per-frame parts (the character's limbs, the trail).
Counter-clockwise triangles seen from outside; normals point out.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from game.render.snapshot import RenderSnapshot, foot_mask

UP = np.array([0.0, 1.0, 0.0])


# -- templates (unit shapes) -------------------------------------------------------------------------

def unit_sphere(subdivisions: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Icosphere of radius 1: (V, 3) positions (= normals), (T, 3) triangles."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(ico.vertices, dtype=float)
    return v, v.copy(), np.asarray(ico.faces, dtype=int)


def unit_tube(sections: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Open cylinder of radius 1 from y = 0 to y = 1 (its ends are covered by joint spheres)."""
    a = np.linspace(0.0, 2.0 * math.pi, sections, endpoint=False)
    ring = np.stack([np.sin(a), np.zeros(sections), np.cos(a)], axis=1)
    v = np.concatenate([ring, ring + UP])
    n = np.concatenate([ring, ring])
    i = np.arange(sections)
    j = (i + 1) % sections
    tris = np.concatenate([np.stack([i, j, i + sections], 1), np.stack([j, j + sections, i + sections], 1)])
    return v, n, tris


def unit_box() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Box [-0.5, 0.5]^3 with flat faces: 24 vertices, 12 triangles."""
    m = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    v, n = flat(m.vertices, m.faces, m.face_normals)
    return v, n, np.arange(len(v)).reshape(-1, 3)


def flat(vertices: np.ndarray, faces: np.ndarray, face_normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unshared (flat-shaded) triangle soup: positions (3T, 3) and normals (3T, 3)."""
    v = np.asarray(vertices, dtype=float)[np.asarray(faces)].reshape(-1, 3)
    n = np.repeat(np.asarray(face_normals, dtype=float), 3, axis=0)
    return v, n


# -- frames ------------------------------------------------------------------------------------------

def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b for (N, 3) arrays (written out: np.cross is slow on small arrays, STYLE.md §5)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def frames_along(axis: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """(B, 3, 3) rotations whose second column is each unit axis (B, 3) (maps +Y onto it)."""
    y = np.asarray(axis, dtype=float)
    helper = np.where((np.abs(y[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    z = cross(helper, y)
    z /= np.maximum(np.sqrt(np.einsum("bj,bj->b", z, z)), eps)[:, None]
    out = np.empty((len(y), 3, 3))
    out[:, :, 0], out[:, :, 1], out[:, :, 2] = cross(y, z), y, z
    return out


# -- the character -----------------------------------------------------------------------------------

BODY = (0.90, 0.40, 0.10)          # orange (hue ~22 deg)
JOINT = (0.70, 0.31, 0.08)         # the same hue, darker
CONTACT = (0.15, 0.85, 0.20)       # a foot on the ground: green (paper Fig. 9 recolours the foot)
SWING = (0.93, 0.93, 0.96)         # a foot in the air: near white


def default_radii(points: np.ndarray, bones: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Limb radius per bone (B,) and sphere radius per point (K,), from the skeleton's own shape.

    A bone is as thick as the amount of body it carries (joints below it; the spine carries
    most), scaled by the character's height over 1.7 m; each point's sphere matches its thickest
    bone. The topmost leaf is the head.
    """
    k = len(points)
    height = max(np.ptp(points[:, 1]), 0.3)
    scale = height / 1.7
    below = np.zeros(k)
    parent_of = np.full(k, -1)
    parent_of[bones[:, 1]] = bones[:, 0]
    for i in range(k - 1, -1, -1):           # once per skeleton: count points below each point
        if parent_of[i] >= 0:
            below[parent_of[i]] += below[i] + 1
    carried = below[bones[:, 1]] + 1
    bone_r = scale * np.clip(0.028 + 0.009 * np.minimum(carried, 8), 0.03, 0.10)
    point_r = np.full(k, 0.03 * scale)
    np.maximum.at(point_r, bones[:, 0], bone_r)
    np.maximum.at(point_r, bones[:, 1], bone_r)
    point_r *= 1.08
    leaves = np.setdiff1d(np.arange(k), bones[:, 0])
    if len(leaves):
        head = leaves[np.argmax(points[leaves, 1])]
        point_r[head] = 0.11 * scale
    return bone_r, point_r


class LimbMesh:
    """Tubes along bones and spheres at points, for any bone list (the character, the raw sensor
    skeleton). Built once per skeleton; `update(points)` refills `positions` and `normals` in place,
    vectorised over bones and points. Points that are NaN (a joint the sensor lost) and the bones
    that touch them shrink to nothing.
    """

    def __init__(self, bones: np.ndarray, n_points: int, bone_r: np.ndarray, point_r: np.ndarray,
                 tube_sections: int = 10, sphere_subdivisions: int = 1) -> None:
        self.bones = np.asarray(bones, dtype=int).reshape(-1, 2)
        self.n_points, self.n_bones = n_points, len(self.bones)
        self.bone_r = np.broadcast_to(np.asarray(bone_r, dtype=float), (self.n_bones,)).copy()
        self.point_r = np.broadcast_to(np.asarray(point_r, dtype=float), (n_points,)).copy()
        self.tube, self.sphere = unit_tube(tube_sections), unit_sphere(sphere_subdivisions)
        self.tube_verts = self.n_bones * len(self.tube[0])
        self.count = self.tube_verts + n_points * len(self.sphere[0])
        tv, sv = len(self.tube[0]), len(self.sphere[0])
        self.indices = np.concatenate([
            (self.tube[2][None] + tv * np.arange(self.n_bones)[:, None, None]).reshape(-1, 3),
            (self.sphere[2][None] + self.tube_verts + sv * np.arange(n_points)[:, None, None]).reshape(-1, 3),
        ]).astype(np.int64)
        self.positions = np.zeros((self.count, 3))
        self.normals = np.zeros((self.count, 3))

    def per_vertex(self, bone_values: np.ndarray, point_values: np.ndarray) -> np.ndarray:
        """Spread per-bone (B, ...) and per-point (K, ...) values over the vertices."""
        return np.concatenate([np.repeat(bone_values, len(self.tube[0]), axis=0),
                               np.repeat(point_values, len(self.sphere[0]), axis=0)])

    def update(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        valid = np.isfinite(pts).all(axis=1)
        pts = np.where(valid[:, None], pts, 0.0)
        a, b = pts[self.bones[:, 0]], pts[self.bones[:, 1]]
        axis = b - a
        length = np.linalg.norm(axis, axis=1)
        rot = frames_along(axis / np.maximum(length, 1e-9)[:, None])             # (B, 3, 3)
        live = valid[self.bones].all(axis=1)
        r = np.where(live, self.bone_r, 0.0)
        scale = np.stack([r, np.where(live, length, 0.0), r], axis=1)            # (B, 3)
        tv, tn, _ = self.tube
        n = self.tube_verts
        self.positions[:n] = (a[:, None, :] + np.einsum("bij,bvj->bvi", rot, tv[None] * scale[:, None, :])
                              ).reshape(-1, 3)
        self.normals[:n] = np.einsum("bij,vj->bvi", rot, tn).reshape(-1, 3)
        sv, sn, _ = self.sphere
        pr = np.where(valid, self.point_r, 0.0)
        self.positions[n:] = (pts[:, None, :] + pr[:, None, None] * sv[None]).reshape(-1, 3)
        self.normals[n:] = np.broadcast_to(sn[None], (self.n_points, *sn.shape)).reshape(-1, 3)


class CharacterMesh:
    """The solid-limbed character: a tube per bone, a sphere per point, a shoe box per foot.

    Foot parts (the foot joint, everything below it, and the shoe) take the contact colour while
    that foot is on the ground (paper Fig. 9). Built once per skeleton; `update(snapshot)` refills
    the preallocated positions, normals and colours in place.
    """

    def __init__(self, snapshot: RenderSnapshot, body_color=BODY, joint_color=JOINT) -> None:
        points = snapshot.points
        bones = snapshot.bones
        bone_r, point_r = default_radii(points, bones)
        self.limbs = LimbMesh(bones, len(points), bone_r, point_r)
        self.parents = snapshot.parents.copy()
        self.n_ends = len(snapshot.end_sites)
        self.box = unit_box()
        bv = len(self.box[0])
        n = self.limbs.count
        self.count = n + 2 * bv
        self.indices = np.concatenate([self.limbs.indices,
                                       (self.box[2][None] + n + bv * np.arange(2)[:, None, None]).reshape(-1, 3)])
        feet = foot_mask(snapshot.parents, snapshot.end_parents, snapshot.feet)       # (2, K)
        # bones hanging below a foot joint (foot -> toe) are foot; the shin (knee -> foot) is not
        bone_side = np.where(feet[0][bones[:, 0]], 0, np.where(feet[1][bones[:, 0]], 1, -1))
        point_side = np.where(feet[0], 0, np.where(feet[1], 1, -1))
        self.side = np.concatenate([self.limbs.per_vertex(bone_side, point_side), np.repeat([0, 1], bv)])
        self.base_colors = np.concatenate([
            self.limbs.per_vertex(np.tile(body_color, (len(bones), 1)), np.tile(joint_color, (len(points), 1))),
            np.zeros((2 * bv, 3))])
        self.positions = np.zeros((self.count, 3))
        self.normals = np.zeros((self.count, 3))
        self.colors = np.ones((self.count, 4))

    def matches(self, snap: RenderSnapshot) -> bool:
        """Whether a snapshot has this mesh's skeleton (else build a new mesh)."""
        return (len(snap.parents) == len(self.parents) and bool(np.all(snap.parents == self.parents))
                and len(snap.end_sites) == self.n_ends)

    def update(self, snap: RenderSnapshot) -> None:
        """Refill positions, normals and colours from a snapshot of the same skeleton."""
        self.limbs.update(snap.points)
        n = self.limbs.count
        self.positions[:n], self.normals[:n] = self.limbs.positions, self.limbs.normals
        self.positions[n:], self.normals[n:] = self.shoes(snap)
        self.recolor(snap.in_contact)

    def shoes(self, snap: RenderSnapshot) -> tuple[np.ndarray, np.ndarray]:
        """A box under each foot joint reaching forward along the heading (the contact marker)."""
        scale = max(np.ptp(snap.points[:, 1]), 0.3) / 1.7
        # a little larger than a real foot so the contact colour reads at a distance
        length, width, height = 0.28 * scale, 0.13 * scale, 0.09 * scale
        fwd = np.array([math.sin(snap.heading), 0.0, math.cos(snap.heading)])
        side = cross(UP, fwd)
        rot = np.stack([side, UP, fwd], axis=1)                                  # columns x, y, z
        ankle = snap.positions[snap.feet]                                        # (2, 3)
        centre = ankle + fwd * (0.35 * length)
        centre[:, 1] = np.maximum(ankle[:, 1] - 0.5 * height, 0.5 * height)
        bv, bn, _ = self.box
        p = centre[:, None, :] + (bv * [width, height, length]) @ rot.T
        n = np.broadcast_to(bn @ rot.T, (2, *bn.shape))
        return p.reshape(-1, 3), n.reshape(-1, 3)

    def recolor(self, in_contact: np.ndarray, contact=CONTACT, swing=SWING) -> None:
        foot = np.where(np.asarray(in_contact, dtype=bool)[:, None], contact, swing)          # (2, 3)
        self.colors[:, :3] = np.where((self.side >= 0)[:, None], foot[np.maximum(self.side, 0)],
                                      self.base_colors)


# -- shadows ---------------------------------------------------------------------------------------

SHADOW_Y = 0.006           # m: over the ground, under the trail (0.01 m)
BLOBS = 3                  # the body, the left foot, the right foot


def shadow_quads(snap: RenderSnapshot) -> tuple[np.ndarray, np.ndarray]:
    """(4 * BLOBS, 3) corners and (4 * BLOBS, 3) blob coordinates of the shadows under a
    character: an ellipse under its pelvis (its length along the heading), and one under each
    foot reaching forward along the foot, fainter the higher the foot (gone at 0.35 m)."""
    fwd = np.array([math.sin(snap.heading), 0.0, math.cos(snap.heading)])
    side = cross(UP, fwd)
    pos = snap.positions
    height = max(float(np.ptp(snap.points[:, 1])), 0.3) / 1.7
    centres, halves, strengths, axes = [], [], [], []
    pelvis = pos[0].copy()
    centres.append(pelvis)
    halves.append((0.36 * height, 0.30 * height))
    strengths.append(0.42)
    axes.append((fwd, side))
    for f in snap.feet:
        ankle = pos[f]
        toes = snap.end_sites[snap.end_parents == f]
        ahead = (toes[0] - ankle) * [1.0, 0.0, 1.0] if len(toes) else 0.1 * fwd
        length = np.linalg.norm(ahead)
        along = ahead / length if length > 1e-6 else fwd
        centres.append(ankle + 0.5 * ahead)
        halves.append((0.16 * height, 0.09 * height))
        lift = max(float(ankle[1]) - 0.05, 0.0)
        strengths.append(0.55 * max(1.0 - lift / 0.35, 0.0))
        axes.append((along, cross(UP, along)))
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    v = np.zeros((4 * BLOBS, 3))
    uv = np.zeros((4 * BLOBS, 3))
    for k, (c, (a, b), s, (ax, sx)) in enumerate(zip(centres, halves, strengths, axes, strict=True)):
        ground = np.array([c[0], SHADOW_Y, c[2]])
        v[4 * k: 4 * k + 4] = ground + corners[:, :1] * b * sx + corners[:, 1:] * a * ax
        uv[4 * k: 4 * k + 4, :2] = corners
        uv[4 * k: 4 * k + 4, 2] = s
    return v, uv


def shadow_indices() -> np.ndarray:
    base = 4 * np.arange(BLOBS)[:, None]
    return np.concatenate([base + [0, 2, 1], base + [0, 3, 2]]).astype(np.int64)   # facing up



# -- the level ---------------------------------------------------------------------------------------

def ground_mesh(size, center, cell: float, pattern: str, colors, max_cells: int = 20000
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The floor at y = 0: positions, normals, colours (V, 3) and triangles, as a checker, grid or plain."""
    (sx, sz), (cx, cz) = size, center
    c0, c1 = np.asarray(colors[0], dtype=float), np.asarray(colors[1], dtype=float)
    nx, nz = max(1, int(math.ceil(sx / cell))), max(1, int(math.ceil(sz / cell)))
    if pattern == "plain" or nx * nz > max_cells:
        quads = np.array([[cx - sx / 2, cz - sz / 2, cx + sx / 2, cz + sz / 2]])
        col = c0[None]
    else:
        xs = np.minimum(cx - sx / 2 + cell * np.arange(nx + 1), cx + sx / 2)
        zs = np.minimum(cz - sz / 2 + cell * np.arange(nz + 1), cz + sz / 2)
        ix, iz = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
        ix, iz = ix.ravel(), iz.ravel()
        quads = np.stack([xs[ix], zs[iz], xs[ix + 1], zs[iz + 1]], axis=1)
        col = np.where(((ix + iz) % 2 == 0)[:, None], c0, c1) if pattern == "checker" else np.tile(c0, (len(ix), 1))
    v, n, t, c = quads_y(quads, 0.0, col)
    if pattern == "grid" and len(quads) > 1:
        line = 0.02 * cell
        xs_l = [(x - line / 2, cz - sz / 2, x + line / 2, cz + sz / 2) for x in xs]
        zs_l = [(cx - sx / 2, z - line / 2, cx + sx / 2, z + line / 2) for z in zs]
        lv, ln, lt, lc = quads_y(np.array(xs_l + zs_l), 0.002, np.tile(c1, (len(xs_l) + len(zs_l), 1)))
        v, n, t, c = np.concatenate([v, lv]), np.concatenate([n, ln]), np.concatenate([t, lt + len(v)]), \
            np.concatenate([c, lc])
    return v, n, t, c


def quads_y(quads: np.ndarray, y: float, colors: np.ndarray) -> tuple[np.ndarray, ...]:
    """Horizontal rectangles (Q, 4) [x0, z0, x1, z1] at height y facing up, with colours (Q, 3)."""
    q = np.asarray(quads, dtype=float)
    x0, z0, x1, z1 = q.T
    v = np.stack([np.stack([x0, np.full_like(x0, y), z0], 1), np.stack([x0, np.full_like(x0, y), z1], 1),
                  np.stack([x1, np.full_like(x0, y), z1], 1), np.stack([x1, np.full_like(x0, y), z0], 1)], 1)
    base = 4 * np.arange(len(q))[:, None]
    # (x0,z0) -> (x0,z1) -> (x1,z1): counter-clockwise seen from above (+Y), so the normal is +Y
    tris = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    n = np.tile(UP, (4 * len(q), 1))
    return v.reshape(-1, 3), n, tris, np.repeat(np.asarray(colors, dtype=float), 4, axis=0)


def disc(center: np.ndarray, r_outer: float, r_inner: float = 0.0, y: float = 0.005, sections: int = 48
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat disc (r_inner = 0) or ring on the ground facing up."""
    a = np.linspace(0.0, 2.0 * math.pi, sections, endpoint=False)
    ring = np.stack([np.sin(a), np.zeros(sections), np.cos(a)], axis=1)
    c = np.array([center[0], y, center[2]])
    outer = c + r_outer * ring
    inner = c + r_inner * ring
    v = np.concatenate([outer, inner])
    i = np.arange(sections)
    j = (i + 1) % sections
    # ring quads between outer i, j and inner i, j, wound counter-clockwise seen from above (+Y)
    tris = np.concatenate([np.stack([i, j, i + sections], 1), np.stack([j, j + sections, i + sections], 1)])
    return v, np.tile(UP, (len(v), 1)), tris


def trail_ribbon(points: np.ndarray, capacity: int, width: float = 0.08, y: float = 0.01,
                 out: np.ndarray | None = None) -> np.ndarray:
    """(2 * capacity, 3) vertices of a flat ribbon along the last `capacity` trail points.

    Unused slots collapse onto the last point (zero-area triangles). Pair the result with
    `trail_indices(capacity)`.
    """
    out = np.zeros((2 * capacity, 3)) if out is None else out
    pts = np.asarray(points, dtype=float).reshape(-1, 3)[-capacity:]
    if len(pts) == 0:
        out[:] = 0.0
        out[:, 1] = -1.0                        # out of sight below the ground
        return out
    d = np.gradient(pts[:, [0, 2]], axis=0) if len(pts) > 1 else np.array([[0.0, 1.0]])
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-9)[:, None]
    side = np.stack([d[:, 1], np.zeros(len(d)), -d[:, 0]], axis=1) * (width / 2)
    base = pts.copy()
    base[:, 1] = y
    k = len(pts)
    out[0:2 * k:2] = base - side
    out[1:2 * k:2] = base + side
    out[2 * k:] = base[-1]
    return out


def trail_indices(capacity: int) -> np.ndarray:
    i = 2 * np.arange(capacity - 1)[:, None]
    return np.concatenate([i + [0, 2, 1], i + [1, 2, 3]]).astype(np.int64)
