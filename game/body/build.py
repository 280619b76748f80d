"""Converting the MakeHuman CC0 body (../shared/data/mesh/makehuman-cc0) into a `BodyAsset`.

    wipnav build-body                       assets/body/default.npz (decimated) and full.npz
    wipnav build-body --triangles 6000      another budget

What it does, in order (every step deterministic, so a rebuild reproduces the shipped arrays):
1. reads `base.obj`'s `body` group only (the skin; the helper and joint-cube groups are fitting
   aids, not for drawing), splits each quad into two triangles, and converts decimetres to metres
   with the rest pose standing on y = 0 (the OBJ is already +Y up, facing +Z, left toward +X);
2. reads the `game_engine` rig (Blender coordinates: Z up, facing -Y; metres): bone heads and
   tails to SPEC axes (x, z, -y), bone frames from Blender's head/tail/roll convention, bones
   ordered parents first (depth first from Root, children by name);
3. decimates with quadric error metrics (fast-simplification, the library trimesh uses) to the
   triangle budget; the full mesh is kept as a second asset;
4. carries the skinning weights to the decimated vertices by barycentric interpolation at each
   vertex's closest point on the full mesh, then keeps each vertex's 4 largest influences and
   renormalises them;
5. area-weighted vertex normals.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from game.body.asset import BodyAsset
from game.errors import InputError

SOURCE_FILES = ("base.obj", "rig.game_engine.json", "weights.game_engine.json", "LICENSE.md")
DEFAULT_TRIANGLES = 10000          # the default body's budget (docs/rendering.md: frame times)
MAX_INFLUENCES = 4
DM_TO_M = 0.1                      # base.obj is in decimetres
# Blender (x right, y back-to-front reversed: the figure faces -Y, z up) -> SPEC (x, y up, z forward)
BLENDER_TO_SPEC = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def default_source() -> Path:
    from game.paths import ROOT

    return ROOT.parent / "shared" / "data" / "mesh" / "makehuman-cc0"


def read_obj_group(path: Path, group: str = "body") -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) positions of every vertex the group uses (file units) and its faces as (F, 3|4)
    indices into them; quads and triangles only."""
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    current = None
    try:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                if line.startswith("v "):
                    verts.append([float(x) for x in line.split()[1:4]])
                elif line.startswith("g "):
                    current = line.split(maxsplit=1)[1].strip() if len(line.split()) > 1 else ""
                elif line.startswith("f ") and current == group:
                    idx = [int(t.split("/")[0]) for t in line.split()[1:]]
                    if len(idx) not in (3, 4):
                        raise InputError(path, f"face of {len(idx)} vertices (only triangles and quads)", n)
                    faces.append(idx + [idx[-1]] * (4 - len(idx)))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, f"cannot read: {e}") from None
    except ValueError as e:
        raise InputError(path, f"not an OBJ number: {e}") from None
    if not faces:
        raise InputError(path, f"no faces in group {group!r}")
    v = np.asarray(verts, dtype=float)
    f_idx = np.asarray(faces, dtype=int) - 1                  # OBJ counts from 1
    if f_idx.min() < 0 or f_idx.max() >= len(v):
        raise InputError(path, "a face names a vertex that does not exist")
    return v, f_idx


def triangulate(quads: np.ndarray) -> np.ndarray:
    """(F, 4) quads (a triangle repeats its last index) -> (T, 3) triangles, degenerate ones dropped."""
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return tris[ok]


def roll_frame(head: np.ndarray, tail: np.ndarray, roll: float) -> np.ndarray:
    """Blender's bone matrix (vec_roll_to_mat3): the rotation taking +Y onto the bone, then the
    roll about it; columns are the bone's x, y, z axes (in the coordinates head and tail use)."""
    from game.motion import quat

    y = np.asarray(tail, dtype=float) - head
    y /= np.linalg.norm(y)
    up = np.array([0.0, 1.0, 0.0])
    axis = np.cross(up, y)
    s = np.linalg.norm(axis)
    if s > 1e-5:
        swing = quat.from_axis_angle(axis / s, np.arctan2(s, float(up @ y)))
    else:                                              # along +-Y: identity or a flip
        swing = quat.identity(()) if y[1] > 0 else quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi)
    q = quat.mul(quat.from_axis_angle(y, roll), swing)
    return quat.to_matrix(q)


def read_rig(path: Path) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bone names (parents first), parents, heads, tails (Blender coordinates) and frames."""
    try:
        rig = json.loads(Path(path).read_text(encoding="utf-8"))
        bones = {k: v for k, v in rig.items() if isinstance(v, dict) and "head" in v}
        children: dict[str, list[str]] = {}
        roots = []
        for name, b in bones.items():
            parent = b.get("parent") or ""
            (children.setdefault(parent, []) if parent else roots).append(name)
        if len(roots) != 1:
            raise InputError(path, f"the rig needs one root bone, has {len(roots)}")
        order: list[str] = []
        stack = roots
        while stack:                                  # depth first, children by name
            name = stack.pop(0)
            order.append(name)
            stack = sorted(children.get(name, [])) + stack
        if len(order) != len(bones):
            raise InputError(path, "some bones' parents are not in the rig")
        parents = np.array([-1] + [order.index(bones[n]["parent"]) for n in order[1:]])
        heads = np.array([bones[n]["head"]["default_position"] for n in order], dtype=float)
        tails = np.array([bones[n]["tail"]["default_position"] for n in order], dtype=float)
        rolls = np.array([float(bones[n].get("roll", 0.0)) for n in order])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(path, f"cannot read the rig: {type(e).__name__}: {e}") from None
    frames = np.stack([roll_frame(h, t, r) for h, t, r in zip(heads, tails, rolls, strict=True)])
    return order, parents, heads, tails, frames


def read_weights(path: Path, bones: list[str], n_vertices: int) -> np.ndarray:
    """(n_vertices, B) dense weights from {"weights": {bone: [[vertex, weight], ...]}}."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))["weights"]
        w = np.zeros((n_vertices, len(bones)))
        for name, pairs in data.items():
            if not pairs:
                continue
            if name not in bones:
                raise InputError(path, f"weights for {name!r}, which the rig does not have")
            a = np.asarray(pairs, dtype=float).reshape(-1, 2)
            w[a[:, 0].astype(int), bones.index(name)] += a[:, 1]
    except (OSError, ValueError, KeyError, TypeError, IndexError) as e:
        raise InputError(path, f"cannot read the weights: {type(e).__name__}: {e}") from None
    return w


def top_influences(dense: np.ndarray, k: int = MAX_INFLUENCES) -> tuple[np.ndarray, np.ndarray]:
    """(V, k) bone indices and weights of each vertex's k largest influences, renormalised to 1.
    Ties break toward the lower bone index (stable), so the result is reproducible."""
    order = np.argsort(-dense, axis=1, kind="stable")[:, :k]
    w = np.take_along_axis(dense, order, axis=1)
    w = np.where(w > 0, w, 0.0)
    total = w.sum(axis=1, keepdims=True)
    if np.any(total <= 0):
        raise ValueError(f"{int(np.sum(total <= 0))} vertices have no skinning weight")
    w /= total
    order = np.where(w > 0, order, 0)
    return order.astype(np.uint8), w.astype(np.float32)


def decimate(positions: np.ndarray, tris: np.ndarray, budget: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadric-error decimation to about `budget` triangles (fast-simplification)."""
    try:
        import fast_simplification
    except ImportError:
        raise InputError("fast-simplification", "decimating the body needs it: pip install 'wipnav[body]'") from None
    pts, faces = fast_simplification.simplify(positions.astype(np.float32), tris.astype(np.int32),
                                              target_count=int(budget))
    used = np.unique(faces)
    remap = np.full(len(pts), -1)
    remap[used] = np.arange(len(used))
    return np.asarray(pts, dtype=float)[used], remap[faces]


def transfer_weights(full_positions: np.ndarray, full_tris: np.ndarray, full_weights: np.ndarray,
                     points: np.ndarray) -> np.ndarray:
    """(P, B) weights at `points`: barycentric interpolation on the full mesh's closest triangle."""
    import trimesh

    mesh = trimesh.Trimesh(full_positions, full_tris, process=False)
    closest, _, tri = trimesh.proximity.closest_point(mesh, points)
    bary = trimesh.triangles.points_to_barycentric(mesh.triangles[tri], closest)
    bary = np.clip(bary, 0.0, None)
    bary /= bary.sum(axis=1, keepdims=True)
    return np.einsum("pk,pkb->pb", bary, full_weights[full_tris[tri]])


def vertex_normals(positions: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (counter-clockwise faces point out)."""
    a, b, c = (positions[tris[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)                     # length = twice the area: area weighting
    n = np.zeros_like(positions)
    for i in range(3):
        np.add.at(n, tris[:, i], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build_bodies(source: Path | None = None, triangles: int | None = DEFAULT_TRIANGLES) -> dict[str, BodyAsset]:
    """{"full": every triangle, "default": decimated to `triangles`} (only "full" if None)."""
    source = Path(source) if source is not None else default_source()
    for name in SOURCE_FILES:
        if not (source / name).is_file():
            raise InputError(source / name, "missing (the MakeHuman CC0 body: ../shared/data/mesh/makehuman-cc0)")
    obj_v, quads = read_obj_group(source / "base.obj")
    used = np.unique(quads)
    remap = np.full(len(obj_v), -1)
    remap[used] = np.arange(len(used))
    positions = obj_v[used] * DM_TO_M
    floor = positions[:, 1].min()
    positions[:, 1] -= floor
    tris = triangulate(remap[quads])
    names, parents, heads_b, tails_b, frames_b = read_rig(source / "rig.game_engine.json")
    shift = np.array([0.0, -floor, 0.0])
    heads, tails = heads_b @ BLENDER_TO_SPEC.T + shift, tails_b @ BLENDER_TO_SPEC.T + shift
    frames = BLENDER_TO_SPEC @ frames_b
    dense = read_weights(source / "weights.game_engine.json", names, len(obj_v))[used]
    meta = {"source": "MakeHuman hm08 base mesh (CC0 1.0), body group, game_engine rig and weights",
            "files": {n: sha256(source / n) for n in SOURCE_FILES},
            "converted_by": "wipnav build-body (game/body/build.py)", "units": "metres",
            "axes": "+Y up, facing +Z, left toward +X; rest pose standing on y = 0"}
    rig = (tuple(names), parents, heads.astype(np.float32), tails.astype(np.float32), frames.astype(np.float32))

    def make(p: np.ndarray, t: np.ndarray, w: np.ndarray, extra: dict) -> BodyAsset:
        joints, weights = top_influences(w)
        return BodyAsset(p.astype(np.float32), vertex_normals(p, t).astype(np.float32), t.astype(np.int32),
                         rig[0], rig[1], rig[2], rig[3], rig[4], joints, weights,
                         {**meta, **extra, "vertices": len(p), "triangles": len(t)})

    out = {"full": make(positions, tris, dense, {"decimated": False})}
    if triangles is not None and triangles < len(tris):
        p, t = decimate(positions, tris, triangles)
        w = transfer_weights(positions, tris, dense, p)
        out["default"] = make(p, t, w, {"decimated": True, "triangle_budget": int(triangles),
                                        "decimation": "quadric error metrics (fast-simplification)"})
    return out
