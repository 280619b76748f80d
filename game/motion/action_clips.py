"""Action clips (pure): what a clip set's clips.json lists as actions, loaded onto the character's
skeleton, mirrored for the other foot, sampled as the character plays them.

Glossary:
    start frame   the clip's first frame: its ground point (the root's projection on y = 0) and its
                  yaw (the root rotation's) make the frame the whole clip is expressed in
    turn          the root's yaw from the start to the last frame, taken out of the clip evenly over
                  its frames (`facing_tables`): an action plays facing the way the character faces
                  and ends so (the shipped kick turns the pelvis 150 degrees by its end: kept, the
                  character ended turned away from the user, and the blend back to the user's pose
                  crossed nearly opposite rotations)
    root track    (F, 3) the root's position in that frame: x to the clip's left, y its height, z
                  ahead; its ground part (x, z) is the action's root motion, turned onto the
                  character's heading and moved through the level by the ActionSystem
    reference     (J,) the clip's own 99th-percentile angular speed of each joint (locals, the root's
                  relative to the start frame), rad/s: the bound its blends in and out keep
                  (game.motion.metrics, docs/actions.md)

clips.json's "actions" entries (docs/actions.md): {"name", "file" (relative to clips.json),
"body": "whole" | "lower" (under the live upper body), "interruptible": bool (a new request may
replace it), "foot": "left" | "right" | null (the leg a kick kicks with: the other leg plays it
mirrored), optional "start" / "end" (s: the part of the file played)}.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from game.errors import ClipError
from game.motion import blend, kinematics, metrics, quat

if TYPE_CHECKING:
    from game.motion.clip import Clip
    from game.motion.skeleton import Skeleton

BODY_PARTS = ("whole", "lower")
REFERENCE_PERCENTILE = 99.0


@dataclass(frozen=True, eq=False)
class ActionClip:
    """One action, ready to play (module glossary).

    name:          the action's name (what a gesture asks for)
    body:          "whole" or "lower"
    interruptible: a new request may replace it while it plays
    foot:          "left" / "right": the leg it kicks with, or "" (none)
    fps:           frames per second of the tables
    rotations:     (F, J, 4) local rotations; the root's relative to the start frame's yaw
    root:          (F, 3) the root track
    reference:     (J,) rad/s, the clip's own 99th-percentile angular speeds
    source:        the file it came from
    """

    name: str
    body: str
    interruptible: bool
    foot: str
    fps: float
    rotations: np.ndarray
    root: np.ndarray
    reference: np.ndarray
    source: str = ""

    @property
    def duration(self) -> float:
        return (len(self.rotations) - 1) / self.fps

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (J, 4), root (3,)) at clip time t (s), clamped to the clip."""
        f = min(max(float(t) * self.fps, 0.0), len(self.rotations) - 1.0)
        i0 = min(int(f), len(self.rotations) - 2) if len(self.rotations) > 1 else 0
        i1 = min(i0 + 1, len(self.rotations) - 1)
        a = f - i0
        rot = quat.slerp(self.rotations[i0], self.rotations[i1], a)
        return rot, self.root[i0] + (self.root[i1] - self.root[i0]) * a


def start_frame_tables(clip: Clip) -> tuple[np.ndarray, np.ndarray]:
    """(rotations (F, J, 4), root (F, 3)) of a clip expressed in its start frame (module glossary)."""
    rot = np.array(clip.rotations, dtype=float)
    root = np.array(clip.positions[:, 0], dtype=float)
    yaw0 = float(quat.yaw(rot[0, 0]))
    inv = quat.from_yaw(-yaw0)
    ground = root[0] * np.array([1.0, 0.0, 1.0])
    rot[:, 0] = quat.mul(inv, rot[:, 0])
    return rot, quat.rotate(inv, root - ground)


def facing_tables(rotations: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tables (start frame) with the clip's turn taken out (module glossary): frame f's root
    rotation and each step of its ground track turned back by f / (F - 1) of the root's net yaw
    (unwrapped over the frames), so the last frame faces as the first and the twists in between
    stay."""
    yaw = np.unwrap(np.array([float(quat.yaw(q)) for q in rotations[:, 0]]))
    back = -(yaw[-1] - yaw[0]) * np.linspace(0.0, 1.0, len(yaw))
    rot = np.array(rotations, dtype=float)
    rot[:, 0] = quat.mul(quat.from_yaw(back), rot[:, 0])
    steps = np.diff(root * np.array([1.0, 0.0, 1.0]), axis=0)
    turned = quat.rotate(quat.from_yaw(0.5 * (back[1:] + back[:-1])), steps)
    out = np.array(root, dtype=float)
    out[1:, [0, 2]] = np.cumsum(turned, axis=0)[:, [0, 2]] + root[0, [0, 2]]
    return rot, out


def mirror_tables(rotations: np.ndarray, root: np.ndarray, skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """The same motion mirrored across the character's sagittal plane (x -> -x, its left and right
    swapped): every joint takes its mirror joint's rotation reflected, (w, x, y, z) -> (w, x, -y, -z),
    and the root track's x changes sign. The humanoid's left and right offsets mirror each other."""
    names = list(skeleton.names)
    swap = [names.index(_mirror_name(n)) if _mirror_name(n) in names else i for i, n in enumerate(names)]
    rot = np.array(rotations, dtype=float)[:, swap]
    rot[..., 2:] *= -1.0
    out = np.array(root, dtype=float)
    out[:, 0] *= -1.0
    return rot, out


def _mirror_name(name: str) -> str:
    for a, b in (("left", "right"), ("Left", "Right"), ("_L", "_R"), ("L_", "R_")):
        if a in name:
            return name.replace(a, b)
        if b in name:
            return name.replace(b, a)
    return name


def clip_reference(rotations: np.ndarray, fps: float) -> np.ndarray:
    """(J,) the clip's own REFERENCE_PERCENTILE angular speed of each joint (rad/s)."""
    if len(rotations) < 3:
        return np.zeros(rotations.shape[1])
    return metrics.angular_speed_reference(rotations, fps, REFERENCE_PERCENTILE)


def action_from_clip(clip: Clip, entry: dict, source: str, feet: tuple[int, int] | None = None,
                     sole_height: np.ndarray | None = None) -> ActionClip:
    """An ActionClip from a loaded clip (metres, the character's skeleton) and its clips.json entry,
    trimmed to the entry's start / end, re-grounded onto the character's sole height like the walks
    (blend.ground_offset) where the feet are given."""
    fps = clip.fps
    lo = int(round(float(entry.get("start") or 0.0) * fps))
    hi = clip.num_frames if entry.get("end") is None else int(round(float(entry["end"]) * fps)) + 1
    if not 0 <= lo < hi - 1 <= clip.num_frames - 1:
        raise ClipError(source, f"action {entry['name']!r}: start / end outside the clip ({clip.duration:.2f} s)")
    part = clip.slice(lo, hi)
    rot, root = facing_tables(*start_frame_tables(part))
    if feet is not None and sole_height is not None:
        root[:, 1] += blend.ground_offset(part, feet, sole_height)
    return ActionClip(str(entry["name"]), str(entry.get("body", "whole")), bool(entry.get("interruptible", False)),
                      str(entry.get("foot") or ""), fps, rot, root, clip_reference(rot, fps), source)


def mirrored(action: ActionClip, skeleton: Skeleton) -> ActionClip:
    """The action played with the other leg (foot swapped)."""
    rot, root = mirror_tables(action.rotations, action.root, skeleton)
    foot = {"left": "right", "right": "left"}.get(action.foot, action.foot)
    return ActionClip(action.name, action.body, action.interruptible, foot, action.fps, rot, root,
                      clip_reference(rot, action.fps), action.source)


def read_manifest(path: str | Path) -> list[dict]:
    """The checked "actions" entries of a clips.json (ClipError naming the file and the entry)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ClipError(str(path), f"cannot read the clip set's manifest ({exc})") from None
    entries = doc.get("actions", []) if isinstance(doc, dict) else None
    if not isinstance(entries, list):
        raise ClipError(str(path), "\"actions\" must be a list")
    out = []
    for i, e in enumerate(entries):
        where = f"actions[{i}]"
        if not isinstance(e, dict) or not isinstance(e.get("name"), str) or not isinstance(e.get("file"), str):
            raise ClipError(str(path), f"{where}: needs a \"name\" and a \"file\"")
        if e.get("body", "whole") not in BODY_PARTS:
            raise ClipError(str(path), f"{where}: body must be one of {', '.join(BODY_PARTS)}, not {e.get('body')!r}")
        if e.get("foot") not in (None, "left", "right"):
            raise ClipError(str(path), f"{where}: foot must be \"left\", \"right\" or null, not {e.get('foot')!r}")
        if not isinstance(e.get("interruptible", False), bool):
            raise ClipError(str(path), f"{where}: interruptible must be true or false")
        if not (path.parent / e["file"]).is_file():
            raise ClipError(str(path), f"{where}: no such clip {e['file']!r}")
        out.append(e)
    return out


def load_actions(manifest: str | Path, skeleton: Skeleton, adapt=None, feet: tuple[int, int] | None = None,
                 sole_height: np.ndarray | None = None) -> dict[tuple[str, str], ActionClip]:
    """{(name, foot): ActionClip} of a clips.json's actions on `skeleton` (clips of its joints by
    name, in metres as game.motion.cycles.load_motion and analyse_file load them; `adapt` brings
    another skeleton's clip onto it); a kick declared for one foot is also there for the other,
    mirrored. foot is "" for an action without one."""
    from game.motion.cycles import detect_unit, find_feet, leg_length, load_motion

    manifest = Path(manifest)
    out: dict[tuple[str, str], ActionClip] = {}
    for e in read_manifest(manifest):
        path = manifest.parent / e["file"]
        clip = load_motion(path, loop=False)
        _, scale = detect_unit(leg_length(clip, find_feet(clip.skeleton, None, str(path))), str(path))
        clip = clip.scaled(scale) if scale != 1.0 else clip        # metres, as the walks are read
        if adapt is not None:
            clip = adapt(clip)
        if tuple(clip.skeleton.names) != tuple(skeleton.names):
            raise ClipError(str(path), f"action {e['name']!r}: not the character's skeleton")
        action = action_from_clip(clip, e, str(path), feet, sole_height)
        out[(action.name, action.foot)] = action
        if action.foot:
            other = mirrored(action, skeleton)
            out[(other.name, other.foot)] = other
    return out


def global_positions(action: ActionClip, skeleton: Skeleton) -> np.ndarray:
    """(F, J, 3) the clip's joints in its start frame (forward kinematics; for tests and plots)."""
    pos = np.broadcast_to(np.asarray(skeleton.offsets, dtype=float), (len(action.rotations), len(skeleton), 3)).copy()
    pos[:, 0] = action.root
    return kinematics.forward(action.rotations, pos, skeleton.parents, skeleton.levels)[1]


MANIFEST = "clips.json"


def manifest_of(files) -> Path | None:
    """The clips.json of a clip set (its files' folders, then the folder above them), or None."""
    folders = []
    for f in files:
        for d in (Path(f).parent, Path(f).parent.parent):
            if d not in folders:
                folders.append(d)
    return next((d / MANIFEST for d in folders if (d / MANIFEST).is_file()), None)


@functools.lru_cache(maxsize=8)
def actions_for(spec) -> dict[tuple[str, str], ActionClip]:
    """The action clips of a game.character.CharacterSpec's clip set: its clips.json's actions
    (`load_actions`) on its skeleton, brought onto it by its clip adapter; empty when its clip set
    has no clips.json or lists none (built once per spec)."""
    manifest = manifest_of(spec.clips)
    if manifest is None:
        return {}
    from game.motion.cycles import find_feet

    feet = find_feet(spec.skeleton).ankle
    return load_actions(manifest, spec.skeleton, spec.clip_adapter, feet, spec.sole_height)
