"""Obstacle geometry: trimesh meshes in world space (the source of truth) and their 2D footprints.

A character walks on the ground and collides as a vertical disc of radius r swept over the
level's collision band [min_height, max_height] (see `Collision`). An obstacle blocks with its
*footprint*: for each connected part of its mesh, the 2D convex hull (in the ground plane x, z)
of the part of it that lies inside the band. For boxes, cylinders and convex meshes this is exact
(up to the cylinder's tessellation, which is what trimesh and fcl see too); for a concave part it is
conservative (the hull contains the true section, so the character never enters the mesh). Parts
entirely above or below the band (a lintel overhead, a mat on the floor) do not block.

Footprint polygons are (n, 2) arrays of [x, z], counter-clockwise seen from above (+Y), i.e.
in the (x, z) plane with the usual orientation test, convex, n >= 2 (n == 2: a segment, for a
zero-thickness part).
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError
from trimesh import creation, intersections

from game.errors import LevelError
from game.level.format import Box, Collision, Cylinder, Mesh, Obstacle


def yaw_matrix(yaw: float) -> np.ndarray:
    """(4, 4) rotation about +Y by `yaw` radians: +Z turns toward +X (the world's heading rule)."""
    c, s = math.cos(yaw), math.sin(yaw)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def translation(p: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


# trimesh builds cylinders along +Z; ours stand on the ground along +Y.
_Z_TO_Y = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])


def obstacle_mesh(ob: Obstacle) -> trimesh.Trimesh:
    """The obstacle as a world-space trimesh (what is drawn and what collision footprints come from)."""
    if isinstance(ob, Box):
        return creation.box(extents=ob.size, transform=translation(ob.center) @ yaw_matrix(ob.yaw))
    if isinstance(ob, Cylinder):
        return creation.cylinder(radius=ob.radius, height=ob.height, sections=ob.sections,
                                 transform=translation(ob.center) @ _Z_TO_Y)
    if isinstance(ob, Mesh):
        return _load_mesh(ob)
    raise TypeError(f"not an obstacle: {ob!r}")


def _load_mesh(ob: Mesh) -> trimesh.Trimesh:
    try:
        loaded = trimesh.load(ob.file, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types for unreadable files
        raise LevelError(ob.file, f"cannot load mesh for {ob.name}: {e}", None) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise LevelError(ob.file, f"mesh for {ob.name} has no triangles", None)
    mesh = loaded.copy()
    if not np.all(np.isfinite(mesh.vertices)):
        raise LevelError(ob.file, f"mesh for {ob.name} has non-finite vertices", None)
    if ob.up == "z":
        mesh.apply_transform(_Z_TO_Y)
    mesh.apply_scale(ob.scale)
    mesh.apply_transform(yaw_matrix(ob.yaw))
    if len(ob.position) == 2:
        x, z = ob.position
        mesh.apply_translation([x, -mesh.bounds[0, 1], z])
    else:
        mesh.apply_translation(ob.position)
    return mesh


def band_points(mesh: trimesh.Trimesh, band: Collision) -> np.ndarray:
    """(k, 3) points spanning the part of `mesh` with min_height <= y <= max_height (k may be 0).

    The mesh's faces are cut by the two horizontal planes (trimesh.intersections.slice_faces_plane);
    the vertices of what remains span its section of the band.
    """
    lo, hi = mesh.bounds[:, 1]
    if hi < band.min_height or lo > band.max_height:
        return np.zeros((0, 3))
    v, f = mesh.vertices, mesh.faces
    if lo < band.min_height:
        v, f = intersections.slice_faces_plane(v, f, plane_normal=[0, 1, 0],
                                               plane_origin=[0, band.min_height, 0])[:2]
    if len(f) and v[f].reshape(-1, 3)[:, 1].max() > band.max_height:
        v, f = intersections.slice_faces_plane(v, f, plane_normal=[0, -1, 0],
                                               plane_origin=[0, band.max_height, 0])[:2]
    if len(f) == 0:
        return np.zeros((0, 3))
    return v[np.unique(f)]


def convex_hull_2d(points: np.ndarray, eps: float = 1e-9) -> np.ndarray | None:
    """Counter-clockwise (about +Y seen from above) convex hull of (k, 2) [x, z] points.

    Returns (n, 2), n >= 3; or (2, 2), a segment, for collinear points; None for no points.
    "Counter-clockwise" here is with respect to the (x, z) axes: edge normals (dz, -dx) point out.
    """
    pts = np.unique(np.round(np.asarray(points, dtype=float), 9), axis=0)
    if len(pts) == 0:
        return None
    if len(pts) == 1:
        return np.repeat(pts, 2, axis=0) + np.array([[-eps, 0.0], [eps, 0.0]])
    try:
        hull = ConvexHull(pts)
        poly = pts[hull.vertices]            # scipy: counter-clockwise in (x, z)
    except QhullError:                       # collinear: the two extreme points along the line
        d = pts - pts.mean(axis=0)
        axis = np.linalg.svd(d, full_matrices=False)[2][0]
        s = d @ axis
        return pts[[int(np.argmin(s)), int(np.argmax(s))]]
    return _drop_collinear(poly)


def _drop_collinear(poly: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Remove hull vertices within `tol` metres of the line through their neighbours (slicing a
    tessellated mesh leaves such points on its edges); the polygon changes by at most `tol`."""
    while len(poly) > 3:
        prev, nxt = np.roll(poly, 1, axis=0), np.roll(poly, -1, axis=0)
        a, c = poly - prev, nxt - prev
        cross = a[:, 0] * c[:, 1] - a[:, 1] * c[:, 0]
        flat = np.abs(cross) <= tol * np.maximum(np.linalg.norm(c, axis=1), 1e-30)
        if not flat.any() or (~flat).sum() < 3:
            break
        first = int(np.argmax(flat))           # one at a time: neighbours change after a removal
        poly = np.delete(poly, first, axis=0)
    return poly


def footprints(mesh: trimesh.Trimesh, band: Collision) -> list[np.ndarray]:
    """Convex footprints (see the module docstring) of every connected part of `mesh`."""
    parts = mesh.split(only_watertight=False) if mesh.body_count > 1 else [mesh]
    out = []
    for part in parts:
        pts = band_points(part, band)
        hull = convex_hull_2d(pts[:, [0, 2]]) if len(pts) else None
        if hull is not None:
            out.append(hull)
    return out
