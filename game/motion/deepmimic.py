"""DeepMimic JSON motions (the pybullet / DeepMimic humanoid clips) read into a `Clip`.

Format (data/SOURCES.md): `{"Loop": "wrap" | "none", "Frames": [[dt, root_pos(3), root_quat(4),
then per non-root joint of the character, in its file order, a quaternion (4) for a spherical
joint or an angle (1) for a revolute one], ...]}`; quaternions w, x, y, z; metres; +Y up; the
humanoid faces +X with its right side toward +Z, and walks go along +X. A revolute joint's angle
is in radians about the joint's axis (z for the humanoid's knees and elbows). The last frame's
dt is not used (for "wrap" loops the last frame is the first pose again, moved on).

The skeleton comes from the character definition beside the clips, not from constants here:
pybullet's `humanoid.urdf` (joint origins × 0.25, the `globalScaling` its DeepMimic environment
loads it with) or DeepMimic's `humanoid3d_character.txt` (already at that scale). Fixed joints
(the wrists) become end sites; the head and toe end sites come from the link geometry (the head
sphere's centre; the front of the foot box).

wipnav's characters face +Z (SPEC §2), so by default the clip is turned by a constant yaw of
-90° (`Clip.reframed`): offsets rotated, every local rotation conjugated, root positions rotated.
The rest pose then faces +Z with its left hip at +X, and the walks go along +Z.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from game.errors import ClipError
from game.motion import quat
from game.motion.clip import Clip
from game.motion.skeleton import Skeleton

URDF_SCALE = 0.25          # pybullet's DeepMimic env: loadURDF(..., globalScaling=0.25)
FACE_Z = -0.5 * math.pi    # yaw taking the humanoid's +X facing onto wipnav's +Z
SKELETON_FILES = ("humanoid.urdf", "humanoid3d_character.txt")


@dataclass(frozen=True)
class DeepMimicCharacter:
    """A DeepMimic character: the skeleton and how a JSON frame is laid out.

    skeleton: joints in depth-first order of the character tree (root, chest, neck, shoulders,
              elbows, hips, knees, ankles for the humanoid), offsets in metres, facing +X
    dofs:     per joint in the *file's* frame order: (joint index, 7 root | 4 spherical | 1
              revolute)
    axes:     (J, 3) each joint's revolute axis in its own frame (unused for others)
    """

    skeleton: Skeleton
    dofs: tuple[tuple[int, int], ...]
    axes: np.ndarray

    @property
    def frame_length(self) -> int:
        return 1 + sum(n for _, n in self.dofs)


@dataclass
class _J:
    name: str
    parent: str | None
    kind: str              # root, spherical, revolute, fixed
    offset: np.ndarray
    axis: np.ndarray
    end: np.ndarray | None = None   # geometry end site (head, toe) in the joint's frame


# Durations, metres, radians and quaternion parts of a motion are all far below this; larger
# values are garbage and overflow later (a mean of 1e308 durations is inf).
MAX_VALUE = 1.0e6

def _vec(text: str | None, source: str, what: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in (text or "0 0 0").split()])
    except ValueError:
        raise ClipError(source, f"{what}: not three numbers: {text!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ClipError(source, f"{what}: not three finite numbers: {text!r}")
    return v


def _geometry_end(center: np.ndarray, shape: str, size: np.ndarray) -> np.ndarray | None:
    """End site from a link's collision shape: a sphere's centre (the head); a box's centre moved
    half its longest side along that side, away from the joint (the toes)."""
    if shape == "sphere":
        return center
    if shape == "box":
        k = int(np.argmax(size))
        tip = center.copy()
        tip[k] += math.copysign(0.5 * size[k], center[k] if center[k] != 0 else 1.0)
        return tip
    return None


def _child_attr(elem: ET.Element, child: str, attr: str) -> str | None:
    """elem/<child attr="..."> or None."""
    sub = elem.find(child)
    return None if sub is None else sub.get(attr)


def _read_urdf(path: Path) -> list[_J]:
    source = str(path)
    raw = path.read_bytes().rstrip(b"\x00 \t\r\n")   # pybullet's humanoid.urdf ends in a NUL byte
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise ClipError(source, f"bad URDF XML: {e}", e.position[0]) from None
    try:
        return _urdf_joints(root, source)
    except (ValueError, IndexError, TypeError) as e:
        raise ClipError(source, f"unreadable URDF ({e})") from None


def _urdf_joints(root: ET.Element, source: str) -> list[_J]:
    geometry: dict[str, np.ndarray] = {}
    for link in root.iter("link"):
        col = link.find("collision")
        shape = col.find("geometry") if col is not None else None
        if col is None or shape is None or not len(shape):
            continue
        center = _vec(_child_attr(col, "origin", "xyz"), source, f"link {link.get('name')} collision origin")
        kind = shape[0]
        if kind.tag == "sphere":
            end = _geometry_end(center * URDF_SCALE, "sphere", np.full(3, 2 * float(kind.get("radius", 0))))
        elif kind.tag == "box":
            size = _vec(kind.get("size"), source, "box size")
            end = _geometry_end(center * URDF_SCALE, "box", size * URDF_SCALE)
        else:
            continue
        if end is not None:
            geometry[link.get("name", "")] = end
    joints: list[_J] = []
    for j in root.iter("joint"):
        kind_name = j.get("type", "")
        rpy = _vec(_child_attr(j, "origin", "rpy"), source, "joint rpy")
        if np.any(rpy != 0):
            raise ClipError(source, f"joint {j.get('name')}: rotated joint frames (rpy) are not supported")
        offset = _vec(_child_attr(j, "origin", "xyz"), source, "joint origin") * URDF_SCALE
        axis = _vec(_child_attr(j, "axis", "xyz") or "0 0 1", source, "axis")
        if kind_name == "fixed" and not joints:
            kind_name = "root"                     # base -> root: the free root of the motion
        if kind_name not in ("root", "spherical", "revolute", "fixed"):
            raise ClipError(source, f"joint {j.get('name')}: unsupported type {kind_name!r}")
        child = _child_attr(j, "child", "link") or ""
        parent = _child_attr(j, "parent", "link") if kind_name != "root" else None
        joints.append(_J(child, parent, kind_name, offset, axis, geometry.get(child)))
    return joints


def _read_character(path: Path) -> list[_J]:
    source = str(path)
    doc = _load_json(path)
    try:
        spec = doc["Skeleton"]["Joints"]
        bodies = {b["ID"]: b for b in doc.get("BodyDefs", [])}
        names = {j["ID"]: j["Name"] for j in spec}
        joints = []
        for j in spec:
            kind = {"none": "root"}.get(j["Type"], j["Type"])
            if kind not in ("root", "spherical", "revolute", "fixed"):
                raise ClipError(source, f"joint {j['Name']}: unsupported type {kind!r}")
            if any(float(j.get(f"AttachTheta{a}", 0)) != 0 for a in "XYZ"):
                raise ClipError(source, f"joint {j['Name']}: rotated joint frames are not supported")
            offset = np.array([float(j[f"Attach{a}"]) for a in "XYZ"])
            parent = names[j["Parent"]] if j["Parent"] >= 0 else None
            jj = _J(j["Name"], parent, kind, offset, np.array([0.0, 0.0, 1.0]))
            b = bodies.get(j["ID"])
            if b is not None:
                center = np.array([float(b[f"Attach{a}"]) for a in "XYZ"])
                size = np.array([float(b[f"Param{k}"]) for k in range(3)])
                jj.end = _geometry_end(center, b["Shape"], size)
            joints.append(jj)
    except (KeyError, TypeError, ValueError) as e:
        raise ClipError(source, f"not a DeepMimic character file ({type(e).__name__}: {e})") from None
    return joints


def read_character(path: str | Path) -> DeepMimicCharacter:
    """The character (skeleton facing +X, metres, and the frame layout) from humanoid.urdf or a
    DeepMimic character .txt."""
    path = Path(path)
    joints = _read_urdf(path) if path.suffix.lower() == ".urdf" else _read_character(path)
    source = str(path)
    if not joints or joints[0].kind != "root":
        raise ClipError(source, "the first joint must be the root")
    movable = [j for j in joints if j.kind != "fixed"]
    kids: dict[str | None, list[_J]] = {}
    for j in movable:
        kids.setdefault(j.parent, []).append(j)
    order: list[_J] = []
    stack = [joints[0]]
    while stack:                                   # depth first, children in file order
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(kids.get(j.name, [])))
    if len(order) != len(movable):
        raise ClipError(source, "the joints do not form one tree under the root")
    index = {j.name: k for k, j in enumerate(order)}
    parents = np.array([-1] + [index[str(j.parent)] for j in order[1:]], dtype=int)
    offsets = np.array([np.zeros(3)] + [j.offset for j in order[1:]])
    end_parents, end_offsets = [], []
    for j in joints:
        if j.kind == "fixed" and j.parent in index:          # the wrists: hands
            end_parents.append(index[j.parent])
            end_offsets.append(j.offset)
    has_child = {j.parent for j in joints}
    for k, j in enumerate(order):
        if j.name not in has_child and j.end is not None:    # head, toes: from the link geometry
            end_parents.append(k)
            end_offsets.append(j.end)
    by_joint = np.argsort(end_parents, kind="stable")          # the order a BVH file lists them
    skeleton = Skeleton(tuple(j.name for j in order), parents, offsets,
                        np.array(end_parents, dtype=int)[by_joint],
                        np.array(end_offsets, dtype=float).reshape(-1, 3)[by_joint])
    size = {"root": 7, "spherical": 4, "revolute": 1}
    dofs = tuple((index[j.name], size[j.kind]) for j in movable)
    axes = np.array([j.axis / max(np.linalg.norm(j.axis), 1e-12) for j in order])
    return DeepMimicCharacter(skeleton, dofs, axes)


def find_character(clip_path: str | Path) -> Path | None:
    """humanoid.urdf or humanoid3d_character.txt in the clip's folder or up to two folders up."""
    folder = Path(clip_path).resolve().parent
    for d in (folder, folder.parent, folder.parent.parent):
        for name in SKELETON_FILES:
            if (d / name).is_file():
                return d / name
    return None


def _load_json(path: Path):
    source = str(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ClipError(source, f"not UTF-8 text (offset {e.start})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ClipError(source, f"bad JSON: {e.msg}", e.lineno) from None
    except RecursionError:
        raise ClipError(source, "bad JSON: nested too deeply") from None


def _frame_line(text: str, k: int) -> int | None:
    """1-based line of the k-th element of the "Frames" array (for error messages only)."""
    start = text.find('"Frames"')
    if start < 0:
        return None
    depth, count = 0, -1
    for i in range(text.find("[", start), len(text)):
        c = text[i]
        if c == "[":
            depth += 1
            if depth == 2:
                count += 1
                if count == k:
                    return text.count("\n", 0, i) + 1
        elif c == "]":
            depth -= 1
            if depth == 0:
                break
    return None


def _frame_values(frames: list, n: int, path: Path, char_name: str) -> np.ndarray:
    """The "Frames" list as an (F, n) float array, or ClipError naming the first bad frame's line:
    a wrong length, a non-numeric, non-finite or huge (beyond ±MAX_VALUE) value."""
    source = str(path)

    def fail(k: int, reason: str) -> ClipError:
        return ClipError(source, reason, _frame_line(path.read_text(encoding="utf-8", errors="replace"), k))

    for k, fr in enumerate(frames):
        if not isinstance(fr, list) or len(fr) != n:
            got = len(fr) if isinstance(fr, list) else "no"
            raise fail(k, f"frame {k} has {got} values, {char_name} needs {n}")
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in fr):
            raise fail(k, f"frame {k}: non-numeric value")
    try:
        data = np.array(frames, dtype=float)
    except (OverflowError, ValueError):
        raise ClipError(source, "a frame value is beyond the range of a float") from None
    if not np.all(np.isfinite(data)):
        k = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise fail(k, f"frame {k}: non-finite value")
    if np.any(np.abs(data) > MAX_VALUE):
        k = int(np.flatnonzero(np.any(np.abs(data) > MAX_VALUE, axis=1))[0])
        raise fail(k, f"frame {k}: a value beyond ±{MAX_VALUE:g}")
    return data


def load_deepmimic(path: str | Path, character: str | Path | None = None, face_z: bool = True) -> Clip:
    """Read a DeepMimic JSON motion into a Clip in metres (see the module docstring).

    character: humanoid.urdf or a DeepMimic character .txt; default: found beside the clip
               (`find_character`).
    face_z:    turn the clip by -90° about +Y so the humanoid faces +Z (wipnav's convention).
    Bad JSON, wrong frame lengths, non-finite or zero quaternions raise ClipError(path, reason, line).
    """
    path = Path(path)
    source = str(path)
    char_path = Path(character) if character is not None else find_character(path)
    if char_path is None:
        raise ClipError(source, f"no character definition ({' or '.join(SKELETON_FILES)}) beside the clip")
    char = read_character(char_path)
    doc = _load_json(path)
    frames = doc.get("Frames") if isinstance(doc, dict) else None
    if not isinstance(frames, list) or not frames:
        raise ClipError(source, "no \"Frames\" list (not a DeepMimic motion)")
    data = _frame_values(frames, char.frame_length, path, char_path.name)
    dt = data[:-1, 0] if len(data) > 1 else data[:, 0]
    if np.any(dt <= 0) or np.ptp(dt) > 0.01 * dt.mean():
        raise ClipError(source, "frame durations must be positive and equal (variable dt is not supported)")

    sk = char.skeleton
    f = len(data)
    rotations = quat.identity((f, len(sk)))
    positions = np.repeat(sk.offsets[None], f, axis=0)
    col = 1
    for j, size in char.dofs:                       # once per joint at load, vectorised over frames
        block = data[:, col:col + size]
        if size == 7:
            positions[:, j] = block[:, :3]
            block = block[:, 3:]
        if size == 1:
            rotations[:, j] = quat.from_axis_angle(char.axes[j], block[:, 0])
        else:
            norm = np.linalg.norm(block, axis=1)
            if np.any(norm < 0.5):
                k = int(np.flatnonzero(norm < 0.5)[0])
                raise ClipError(source, f"frame {k}: quaternion of {sk.names[j]!r} is not unit length",
                                _frame_line(path.read_text(encoding="utf-8", errors="replace"), k))
            rotations[:, j] = block / norm[:, None]
        col += size
    clip = Clip(sk, rotations, positions, 1.0 / float(dt.mean()), name=path.stem, source=source,
                loop=str(doc.get("Loop", "none")).lower() == "wrap" and f >= 2)
    return clip.reframed(quat.from_yaw(FACE_Z)) if face_z else clip
