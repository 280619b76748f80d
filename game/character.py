"""Characters: a skeleton, how the sensor drives it, and which of its joints the splice replaces."""

from __future__ import annotations

import functools
import glob
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from game.motion import retarget as rt

if TYPE_CHECKING:
    from collections.abc import Callable

    from game.motion.skeleton import Skeleton

DEFAULT_SOLE_HEIGHT = 0.055   # m: the default humanoid's ankle height over its sole, measured as
                              # the lowest ankle height in the shipped walks (0.053-0.062 m)


@dataclass(frozen=True, eq=False)
class CharacterSpec:
    """Everything static about one character.

    name:       label
    skeleton:   its joint hierarchy (metres, facing +Z)
    joint_map:  how the 15 sensor joints drive it (game.motion.retarget.JointMap)
    plan:       the compiled retargeting plan
    lower_body: (J,) bool: joints the splice takes from mocap (root, hips, knees, ankles, toes)
    feet, hips, knees: (2,) joint indices, left then right
    clips:      motion files of its clip set (they share its skeleton, or clip_adapter brings
                them onto it)
    clip_adapter: a function taking a clip of the set (in metres, as game.motion.cycles loads it)
                onto this skeleton, or None when the clips already use it (the default set)
    """

    name: str
    skeleton: Skeleton
    joint_map: rt.JointMap
    plan: rt.RetargetPlan
    lower_body: np.ndarray
    feet: np.ndarray
    hips: np.ndarray
    knees: np.ndarray
    clips: tuple[Path, ...] = ()
    clip_adapter: Callable | None = None

    @property
    def sole_height(self) -> np.ndarray:
        return self.plan.sole_height


def lower_body_mask(skeleton: Skeleton, root: str, hips: tuple[str, str]) -> np.ndarray:
    """The root and every joint below either hip."""
    mask = np.zeros(len(skeleton), dtype=bool)
    mask[skeleton.index(root)] = True
    for h in hips:
        mask[skeleton.index(h)] = True
    for j in range(1, len(skeleton)):          # once per character
        if mask[skeleton.parents[j]] and skeleton.parents[j] != skeleton.index(root):
            mask[j] = True
    return mask


def make_character(name: str, skeleton: Skeleton, joint_map: rt.JointMap, clips: tuple[Path, ...] = (),
                   sole_height: float | None = None, clip_adapter: Callable | None = None) -> CharacterSpec:
    plan = rt.compile_plan(skeleton, joint_map, sole_height)
    jm = joint_map
    knees = np.array([skeleton.parents[skeleton.index(f)] for f in jm.feet])
    return CharacterSpec(name, skeleton, jm, plan, lower_body_mask(skeleton, jm.root, jm.hips),
                         skeleton.indices(jm.feet), skeleton.indices(jm.hips), knees, tuple(clips),
                         clip_adapter)


def default_character() -> CharacterSpec:
    """The DeepMimic humanoid with the shipped clip set."""
    from game.motion.clip import default_clip_paths, default_skeleton

    return make_character("default", default_skeleton(), rt.deepmimic_map(), tuple(default_clip_paths()),
                          DEFAULT_SOLE_HEIGHT)


# Bone directions of the Bandai character's rest pose (game.motion.rebase.straightened_pose): the
# DeepMimic humanoid's, legs and arms hanging, spine up, facing +Z; the feet keep their captured
# pitch (marker 0.0) and point forward.
_BANDAI_REST = {
    "joint_Root": (0.0, 1.0, 0.0), "Spine": (0.0, 1.0, 0.0), "Chest": (0.0, 1.0, 0.0),
    "Neck": (0.0, 1.0, 0.0),
    "Shoulder_L": (1.0, 0.0, 0.0), "UpperArm_L": (0.0, -1.0, 0.0), "LowerArm_L": (0.0, -1.0, 0.0),
    "Shoulder_R": (-1.0, 0.0, 0.0), "UpperArm_R": (0.0, -1.0, 0.0), "LowerArm_R": (0.0, -1.0, 0.0),
    "UpperLeg_L": (0.0, -1.0, 0.0), "LowerLeg_L": (0.0, -1.0, 0.0), "Foot_L": 0.0,
    "UpperLeg_R": (0.0, -1.0, 0.0), "LowerLeg_R": (0.0, -1.0, 0.0), "Foot_R": 0.0,
}


class _BandaiAdapter:
    """Brings a Bandai clip (metres) onto the Bandai character: fold the static root onto the
    pelvis, then rebase onto the character's rest pose (a picklable, comparable callable)."""

    def __init__(self, g_ref: np.ndarray) -> None:
        self.g_ref = g_ref

    def __call__(self, clip):
        from game.motion.rebase import fold_static_root, rebase

        return rebase(fold_static_root(clip), self.g_ref)


def bandai_character(paths: list[str | Path] | tuple[str | Path, ...], name: str = "bandai") -> CharacterSpec:
    """A character on the Bandai Namco dataset-2 skeleton walking with the given BVH files.

    The skeleton is the dataset's 22 joints with its static joint_Root folded onto the pelvis
    (Hips: zero offset, identity rotation) and rebased onto a standing rest pose facing +Z,
    straightened from the first frame of the first file (game.motion.rebase); every clip of the
    set is brought onto it the same way when the motion library is built. The ankle's height over
    the sole is measured on that clip: its planted level (5th percentile) over the capture's floor
    y = 0 (the toe joints sit 4 cm above it, so the skeleton itself cannot tell). The files are
    read where they are (the dataset may not be copied into the repository).
    """
    from game.motion import blend, cycles
    from game.motion.rebase import fold_static_root, straightened_pose

    paths = tuple(Path(p) for p in paths)
    if not paths:
        raise ValueError("bandai_character needs at least one BVH file")
    a = cycles.analyse_file(paths[0])
    folded = fold_static_root(a.clip)
    g_rot, g_pos = folded.global_pose()
    feet = a.feet
    across = g_pos[0, feet.hip[0]] - g_pos[0, feet.hip[1]]
    fwd = np.cross(across, [0.0, 1.0, 0.0])
    g_ref = straightened_pose(g_rot[0], g_pos[0], folded.skeleton,
                              {k: np.asarray(v) for k, v in _BANDAI_REST.items()},
                              float(np.arctan2(fwd[0], fwd[2])))
    adapter = _BandaiAdapter(g_ref)
    skeleton = adapter(folded.slice(0, 1)).skeleton
    sole = float(np.median(blend.ankle_level(g_pos, feet.ankle)))
    return make_character(name, skeleton, rt.bandai_map(), paths, sole, adapter)


# -- characters by spec (scenarios' `character`, `wipnav run --character`) --------------------
# A spec is "default" (the DeepMimic humanoid with the shipped clips), "default:CLIPS" (the same
# humanoid with other clips of its skeleton: BVH or DeepMimic motion files) or "bandai:CLIPS" (the
# Bandai Namco dataset-2 skeleton walking with CLIPS, BVH files). CLIPS is a file, a folder or a
# glob.

CLIP_SUFFIXES = {"default": (".bvh", ".txt", ".json"), "bandai": (".bvh",)}


def clip_files(pattern: str, base_dir: Path | None = None, suffixes: tuple[str, ...] = (".bvh",)) -> tuple[Path, ...]:
    """The motion files a clip pattern names, sorted: a file, a folder (its files with one of
    `suffixes` that hold a motion: a LICENSE.txt beside the clips is not one) or a glob (`**`
    too); a relative pattern is taken from base_dir (default: the working directory)."""
    from game.motion.cycles import is_motion_file

    p = Path(pattern).expanduser()
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    if p.is_dir():
        return tuple(sorted(f for f in p.iterdir()
                            if f.is_file() and f.suffix.lower() in suffixes and is_motion_file(f)))
    if p.is_file():
        return (p,)
    return tuple(sorted(Path(f) for f in glob.glob(str(p), recursive=True) if Path(f).is_file()))


def resolve_character(spec: str, base_dir: Path | None = None) -> tuple[str, tuple[Path, ...]]:
    """(kind, clip files) of a character spec (above), checked: InputError naming the
    spec when its kind is unknown or its pattern names no BVH file. Reads no clip."""
    from game.errors import InputError

    kind, sep, pattern = spec.strip().partition(":")
    if kind == "default" and not sep:
        return "default", ()
    if kind not in CLIP_SUFFIXES:
        raise InputError(spec, "a character is 'default', 'default:CLIPS' or 'bandai:CLIPS' (a file, a folder or "
                               "a glob of motion clips)")
    if not pattern:
        raise InputError(spec, f"{kind}: needs its clips: {kind}:FILE, {kind}:FOLDER or {kind}:GLOB")
    suffixes = CLIP_SUFFIXES[kind]
    files = tuple(f.resolve() for f in clip_files(pattern, base_dir, suffixes) if f.suffix.lower() in suffixes)
    if not files:
        where = Path(pattern) if base_dir is None or Path(pattern).is_absolute() else base_dir / pattern
        names = " or ".join(x.lstrip(".").upper() for x in suffixes)
        raise InputError(spec, f"no {names} file matches {str(where)!r}")
    return kind, files


def absolute_character(spec: str, base_dir: Path | None = None) -> str:
    """The same spec with a relative clip pattern taken from base_dir, checked (resolve_character):
    it then means the same from any working directory."""
    kind, files = resolve_character(spec, base_dir)
    if not files:
        return kind
    pattern = Path(spec.strip().partition(":")[2]).expanduser()
    if not pattern.is_absolute():
        pattern = (base_dir or Path.cwd()) / pattern
    return f"{kind}:{pattern}"


def character_from_spec(spec: str, base_dir: Path | None = None) -> CharacterSpec:
    """The CharacterSpec a spec names (above), its motion library built and checked: an
    InputError (one line, naming the spec) when the clips are not of the kind's skeleton or hold
    no walking step of each foot, as a BVHError names a malformed file. Built once per
    (kind, files) in a process, so scenarios of one character share its library."""
    return _character(*resolve_character(spec, base_dir), spec)


@functools.lru_cache(maxsize=8)
def _build(kind: str, files: tuple[Path, ...]) -> CharacterSpec:
    if kind == "bandai":
        return bandai_character(files)
    if not files:
        return default_character()
    return default_with_clips(files)


def default_with_clips(paths: tuple[Path, ...]) -> CharacterSpec:
    """The DeepMimic humanoid walking with other clips of its skeleton (BVH or DeepMimic motion
    files: the same joints by name); ValueError naming the first clip that is not."""
    from game.motion import cycles
    from game.motion.clip import default_skeleton

    skeleton = default_skeleton()
    for path in paths:
        names = cycles.analyse_file(path).clip.skeleton.names
        if tuple(names) != tuple(skeleton.names):
            raise ValueError(f"{Path(path).name} has joints {', '.join(names[:6])}..., not the humanoid's "
                             f"{', '.join(skeleton.names)}")
    return make_character("default", skeleton, rt.deepmimic_map(), tuple(paths), DEFAULT_SOLE_HEIGHT)


def _character(kind: str, files: tuple[Path, ...], spec: str) -> CharacterSpec:
    from game.errors import InputError
    from game.motion.splice import library_for

    try:
        character = _build(kind, files)
    except ValueError as e:                   # a joint the kind's joint map names is not there
        raise InputError(spec, f"not the {kind} skeleton: {e}") from None
    if "walk" not in library_for(character).spaces:
        raise InputError(spec, f"its clips ({len(files)} file{'s' * (len(files) != 1)}) hold no walking step "
                               "cycle of each foot: the character cannot walk")
    return character
