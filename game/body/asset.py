"""`BodyAsset`: a skinned mesh and its rig, as the renderer and the fitting read it.

Metres, SPEC §2 axes (+Y up, the body faces +Z with its left toward +X), the rest pose standing
on y = 0. Arrays (V vertices, T triangles, B bones):

    positions (V, 3) float32   rest-pose vertices (MakeHuman's A-pose)
    normals   (V, 3) float32   unit vertex normals (area-weighted over the triangles)
    faces     (T, 3) int32     counter-clockwise seen from outside
    bone_names (B,) str, bone_parents (B,) int (-1 for the root; parents before children)
    bone_heads, bone_tails (B, 3) float32   the rest-pose bone ends
    bone_frames (B, 3, 3) float32          rest-pose bone frames: columns x, y (head -> tail), z,
                                           Blender's bone roll convention carried into SPEC axes
    joints (V, 4) uint8, weights (V, 4) float32   at most 4 influences per vertex, summing to 1
                                           (unused slots: joint 0, weight 0)
    meta: dict   where it was converted from and how (source files' sha256, decimation budget)

Stored as one .npz (`save_body` / `load_body`); a malformed file is one `InputError` naming it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from game.errors import InputError
from game.paths import asset

DEFAULT_BODY = "default"          # assets/body/default.npz: decimated to the renderer's budget
FULL_BODY = "full"                # assets/body/full.npz: every vertex of MakeHuman's body group
ARRAYS = ("positions", "normals", "faces", "bone_names", "bone_parents", "bone_heads", "bone_tails",
          "bone_frames", "joints", "weights")


@dataclass(frozen=True, eq=False)
class BodyAsset:
    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    bone_names: tuple[str, ...]
    bone_parents: np.ndarray
    bone_heads: np.ndarray
    bone_tails: np.ndarray
    bone_frames: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        v, b = len(self.positions), len(self.bone_names)
        shapes = {"positions": (v, 3), "normals": (v, 3), "bone_parents": (b,), "bone_heads": (b, 3),
                  "bone_tails": (b, 3), "bone_frames": (b, 3, 3), "joints": (v, 4), "weights": (v, 4)}
        for name, shape in shapes.items():
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f"{name} must be {shape}, got {got}")
        faces = np.asarray(self.faces)
        if faces.ndim != 2 or faces.shape[1] != 3 or (len(faces) and (faces.min() < 0 or faces.max() >= v)):
            raise ValueError("faces must be (T, 3) vertex indices")
        parents = np.asarray(self.bone_parents)
        if b and (parents[0] != -1 or np.any(parents[1:] >= np.arange(1, b)) or np.any(parents[1:] < 0)):
            raise ValueError("bone_parents must put every parent before its child, the root first (-1)")
        if np.any(np.asarray(self.joints) >= b):
            raise ValueError("joints must index bones")

    def __len__(self) -> int:
        return len(self.positions)

    def bone(self, name: str) -> int:
        try:
            return self.bone_names.index(name)
        except ValueError:
            raise ValueError(f"no bone named {name!r} in the body's rig") from None

    def dense_weights(self) -> np.ndarray:
        """(V, B) float64 weights (zero where a bone does not influence a vertex)."""
        w = np.zeros((len(self), len(self.bone_names)))
        np.add.at(w, (np.arange(len(self))[:, None], self.joints.astype(int)), self.weights)
        return w


def body_path(name: str = DEFAULT_BODY) -> Path:
    """A shipped body by name (assets/body/NAME.npz), or a path to an .npz as given."""
    p = Path(name)
    return p if p.suffix == ".npz" else asset("body", f"{name}.npz")


def save_body(body: BodyAsset, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: getattr(body, k) for k in ARRAYS}
    arrays["bone_names"] = np.array(body.bone_names)
    np.savez_compressed(path, meta=np.array(json.dumps(body.meta, sort_keys=True)), **arrays)
    return path


def load_body(name: str | Path = DEFAULT_BODY) -> BodyAsset:
    """Read a body .npz (a shipped one by name: "default", "full"); InputError naming the file if
    it is missing or malformed."""
    path = body_path(str(name))
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in (*ARRAYS, "meta") if k not in z.files]
            if missing:
                raise InputError(path, f"not a body file: missing {', '.join(missing)}")
            d = {k: z[k] for k in ARRAYS}
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise InputError(path, "no such body file (rebuild it with: wipnav build-body)") from None
    except (OSError, ValueError, KeyError) as e:
        raise InputError(path, f"cannot read the body file: {e}") from None
    try:
        return BodyAsset(d["positions"].astype(np.float32), d["normals"].astype(np.float32),
                         d["faces"].astype(np.int32), tuple(str(n) for n in d["bone_names"]),
                         d["bone_parents"].astype(int), d["bone_heads"].astype(np.float32),
                         d["bone_tails"].astype(np.float32), d["bone_frames"].astype(np.float32),
                         d["joints"].astype(np.uint8), d["weights"].astype(np.float32), meta)
    except ValueError as e:
        raise InputError(path, f"malformed body: {e}") from None
