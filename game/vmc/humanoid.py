"""The humanoid between VMC bones and the 15 sensor joints, both ways.

In (a Marionette, game.vmc.source): forward kinematics of the received bones on the sender's own
skeleton (their local positions, which a tracker calibrates to its user), scaled to `height`
when one is given; a sender that sends rotations only (every local position zero) gets wipnav's
standard proportions (game.sensor.body's, the virtual performer's) for `height` (default
1.70 m). The 15 joints are then read off the bones:

    torso  <- Chest (Spine without one)        shoulders <- UpperArm    hips  <- UpperLeg
    neck   <- Neck (the Head bone without one) elbows    <- LowerArm    knees <- LowerLeg
    head   <- Head, carried on by the Neck -> Head vector: VRM's Head bone is at the base of
              the skull, the sensor's head joint at its centre
    hands  <- Hand (the wrist, as the importers map Kinect's)    feet <- Foot (the ankle)

and their orientations (NiTE's convention, game.sensor.performer: the global rotation of the
segment that starts at the joint, identity in the T-pose facing the sensor) are the bones'
global rotations relative to the T-pose, which is what VMC rotations are.

Out (a Performer, game.vmc.performer): PERFORMER_BONES with the user's proportions measured on
the recording (`calibrate`), posed each frame by the retargeting solver
(game.motion.retarget.solve_from_positions: bone directions from the joints, twists from the hip
and shoulder lines and the knee and elbow planes), so that FK on the other side gives the joints
back up to the frame's noise in bone length.

The room frame of both: wipnav axes, metres, the floor at y = 0, the user's home spot at the
origin, +Z toward the sensor (the virtual performer's room, game.sensor.body); body.to_sensor
takes it into the sensor frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from game.motion import kinematics, quat
from game.motion import retarget as rt
from game.motion.skeleton import Skeleton
from game.sensor import body
from game.sensor.frame import INDEX as S
from game.sensor.frame import NUM_JOINTS
from game.vmc.bones import BODY_BONES, SIDES, present_parents

if TYPE_CHECKING:
    from game.sensor.frame import FrameSequence
    from game.vmc.osc import DecodedFrame

DEFAULT_HEIGHT = 1.70      # m: the body height a rotations-only sender is given
HEAD_SPAN = 0.87           # head centre over ankle, in body heights (body.py: 0.92 H - 0.05 H)
ANKLE = 0.05               # ankle height, body heights (body.py)

# wipnav's standard humanoid in the T-pose, as fractions of the body height (wipnav axes: the
# left at +X, facing +Z, floor at 0): body.py's proportions, with the VRM bones between its nodes
# (Spine and UpperChest halfway, the Head bone halfway from the neck to the head's centre).
_TPOSE = {"Hips": (0.0, body.PELVIS_HEIGHT, 0.0), "Spine": (0.0, body.PELVIS_HEIGHT + body.TORSO / 2, 0.0),
          "Chest": (0.0, body.PELVIS_HEIGHT + body.TORSO, 0.0)}
_NECK_Y = body.PELVIS_HEIGHT + body.TORSO + body.NECK
_TPOSE.update({"UpperChest": (0.0, _NECK_Y - body.NECK / 2, 0.0), "Neck": (0.0, _NECK_Y, 0.0),
               "Head": (0.0, _NECK_Y + body.HEAD / 2, 0.0)})
for _k, _s in enumerate(SIDES):
    _x = 1.0 if _k == 0 else -1.0
    _arm_y = _NECK_Y + body.SHOULDER[1]
    _TPOSE.update({
        f"{_s}Shoulder": (_x * body.SHOULDER[0] / 4, _arm_y, 0.0),
        f"{_s}UpperArm": (_x * body.SHOULDER[0], _arm_y, 0.0),
        f"{_s}LowerArm": (_x * (body.SHOULDER[0] + body.UPPER_ARM), _arm_y, 0.0),
        f"{_s}Hand": (_x * (body.SHOULDER[0] + body.UPPER_ARM + body.FOREARM), _arm_y, 0.0),
        f"{_s}UpperLeg": (_x * body.HIP[0], body.PELVIS_HEIGHT + body.HIP[1], 0.0),
        f"{_s}LowerLeg": (_x * body.HIP[0], body.PELVIS_HEIGHT + body.HIP[1] - body.THIGH, 0.0),
        f"{_s}Foot": (_x * body.HIP[0], ANKLE, 0.0),
        f"{_s}Toes": (_x * body.HIP[0], ANKLE - body.FOOT[0], body.FOOT[1]),
    })
DEFAULT_TPOSE = np.array([_TPOSE[n] for n in BODY_BONES])        # (22, 3), body heights


def default_local_positions(names: tuple[str, ...], height: float = DEFAULT_HEIGHT) -> np.ndarray:
    """Local positions (B, 3) of the standard humanoid's bones `names` (parents first) for a body
    height: T-pose offsets from each bone's nearest present ancestor; Hips: its height."""
    idx = [BODY_BONES.index(n) for n in names]
    p = DEFAULT_TPOSE[idx] * float(height)
    parents = present_parents(names)
    out = p - p[np.maximum(parents, 0)]
    out[0] = p[0]
    return out


# --------------------------------------------------------------------------------------------
# In: received bones -> the 15 sensor joints

@dataclass(frozen=True, eq=False)
class _Layout:
    """Index arrays of one set of received bones (made once per set, cached)."""

    parents: np.ndarray
    levels: tuple[np.ndarray, ...]
    joint_bone: np.ndarray      # (15,) bone whose position each sensor joint takes
    ori_bone: np.ndarray        # (15,) bone whose global rotation is each joint's orientation
    head: int                   # the Head bone
    head_reach: float           # the head's centre: Head + V_head (0, reach * |Head's local position|, 0)
    feet: np.ndarray            # the Foot bones


def _first(names: tuple[str, ...], *candidates: str) -> int:
    return next(names.index(c) for c in candidates if c in names)


@lru_cache(maxsize=32)
def _layout(names: tuple[str, ...]) -> _Layout:
    parents = present_parents(names)
    torso = _first(names, "Chest", "Spine")
    neck = _first(names, "Neck", "Head")
    head = names.index("Head")
    jb = np.zeros(NUM_JOINTS, dtype=int)
    ob = np.zeros(NUM_JOINTS, dtype=int)
    jb[S["torso"]], ob[S["torso"]] = torso, torso
    jb[S["neck"]], ob[S["neck"]] = neck, torso         # NiTE: the neck turns with the torso
    jb[S["head"]], ob[S["head"]] = head, head
    for s, side in (("left", "Left"), ("right", "Right")):
        for joint, bone in (("shoulder", "UpperArm"), ("elbow", "LowerArm"), ("hand", "Hand"),
                            ("hip", "UpperLeg"), ("knee", "LowerLeg"), ("foot", "Foot")):
            jb[S[f"{s}_{joint}"]] = ob[S[f"{s}_{joint}"]] = names.index(side + bone)
    # without a Neck bone the Head's offset spans the whole neck and more: carry on less of it
    reach = 1.0 if "Neck" in names else 0.4
    return _Layout(parents, kinematics.depth_levels(parents), jb, ob, head, reach,
                   np.array([names.index("LeftFoot"), names.index("RightFoot")]))


def rotations_only(positions: np.ndarray) -> bool:
    """Whether a sender sent no skeleton: every bone below Hips at a zero local position."""
    return bool(np.all(np.abs(positions[1:]) < 1e-6))


def standing_height(names: tuple[str, ...], positions: np.ndarray) -> float:
    """The body height of a skeleton given by its local positions (parents first): the head's
    centre over the ankles in the T-pose (every rotation identity), over HEAD_SPAN."""
    lay = _layout(names)
    p = kinematics.forward_positions(quat.identity((len(names),)), positions, lay.parents, lay.levels)
    head = p[lay.head] + lay.head_reach * np.array([0.0, np.linalg.norm(positions[lay.head]), 0.0])
    return float((head[1] - np.min(p[lay.feet, 1])) / HEAD_SPAN)


def sensor_joints(frame: DecodedFrame, height: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A decoded frame's 15 joints (15, 3) and orientations (15, 4) in the room frame (module
    docstring): FK of its bones after the root transform; `height` scales the sender's skeleton
    to that body height (or gives a rotations-only sender wipnav's proportions at it)."""
    names = frame.names
    lay = _layout(names)
    pos = np.array(frame.positions, dtype=float)
    if rotations_only(pos):
        hips = pos[0].copy()
        pos = default_local_positions(names, height or DEFAULT_HEIGHT)
        if np.linalg.norm(hips) > 1e-6:             # its Hips moves: keep that
            pos[0] = hips
    elif height:
        pos *= float(height) / max(standing_height(names, pos), 1e-6)
    rot = np.array(frame.rotations, dtype=float)
    rot[0] = quat.mul(frame.root_rotation, rot[0])
    pos_head = float(np.linalg.norm(pos[lay.head]))
    pos[0] = frame.root_position + quat.rotate(frame.root_rotation, pos[0])
    V, P = kinematics.forward(rot, pos, lay.parents, lay.levels)
    joints = P[lay.joint_bone]
    joints[S["head"]] = P[lay.head] + quat.rotate(V[lay.head], np.array([0.0, lay.head_reach * pos_head, 0.0]))
    return joints, V[lay.ori_bone]


# --------------------------------------------------------------------------------------------
# Out: the Performer's humanoid, with the user's proportions

PERFORMER_BONES: tuple[str, ...] = tuple(n for n in BODY_BONES if n in {
    "Hips", "Spine", "Neck", "Head", *(f"{s}{b}" for s in SIDES for b in (
        "UpperLeg", "LowerLeg", "Foot", "UpperArm", "LowerArm", "Hand"))})


def performer_map() -> rt.JointMap:
    """How the 15 joints pose PERFORMER_BONES (the retargeting solver's segments): the pelvis
    from the hip line, the trunk (Spine, at the torso joint) from torso -> neck and the shoulder
    line, the neck from neck -> head, the limbs from their bones and hinge planes, the feet level."""
    segs: tuple[rt.Segment, ...] = (
        rt.Segment("Hips", "Spine", ("right_hip", "left_hip"), "pelvis"),
        rt.Segment("Spine", "Neck", ("torso", "neck"), "chest"),
        rt.Segment("Neck", "end:Head", ("neck", "head"), "head"),
    )
    for side, s in zip(("left", "right"), SIDES, strict=True):
        segs += rt.limb_segments(side, hip=f"{s}UpperLeg", knee=f"{s}LowerLeg", ankle=f"{s}Foot",
                                 shoulder=f"{s}UpperArm", elbow=f"{s}LowerArm", wrist_end=f"{s}Hand")
    return rt.JointMap("Hips", ("LeftUpperLeg", "RightUpperLeg"), ("LeftFoot", "RightFoot"),
                       ("LeftUpperArm", "RightUpperArm"), segs)


@dataclass(frozen=True, eq=False)
class Calibration:
    """The user's humanoid measured on a recording (`calibrate`).

    offsets:  (16, 3) T-pose local positions of PERFORMER_BONES (wipnav axes; Hips: its rest height)
    height:   the user's body height estimate (m)
    floor:    the floor's height in the sensor frame (m)
    home:     (x, z) of the user's hips in the sensor frame at the start (the room's origin)
    frames:   how many frames it was measured on (0: the standard proportions were used)
    """

    offsets: np.ndarray
    height: float
    floor: float
    home: tuple[float, float]
    frames: int

    def skeleton(self) -> Skeleton:
        """PERFORMER_BONES as a Skeleton in the T-pose, with end sites at the head's centre, past
        the wrists and at the toes (for the solver's rest directions)."""
        names = PERFORMER_BONES
        h = self.height
        ends = [names.index("Head"), *(names.index(f"{s}Hand") for s in SIDES),
                *(names.index(f"{s}Foot") for s in SIDES)]
        head = self.offsets[names.index("Head")]
        end_off = [head, [body.HAND * h, 0.0, 0.0], [-body.HAND * h, 0.0, 0.0],
                   [0.0, -body.FOOT[0] * h, body.FOOT[1] * h], [0.0, -body.FOOT[0] * h, body.FOOT[1] * h]]
        return Skeleton(names, present_parents(names), self.offsets, np.array(ends), np.array(end_off))


def _med(x: np.ndarray) -> np.ndarray:
    return np.median(x, axis=0)


def _length(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.median(np.linalg.norm(b - a, axis=-1)))


def calibrate(seq: FrameSequence, min_frames: int = 5) -> Calibration:
    """The user's humanoid from the frames of a recording where every joint is present and
    trusted: median bone lengths per side; the torso's and the shoulders' places as medians in
    the pelvis's and the chest's frames (the frames the solver will pose them with, so FK puts
    them back); the shoulders' depth averaged over both sides (the chest's rest shoulder line
    must be lateral, or the solver's twist would differ from the frames measured). With fewer
    than `min_frames` such frames, the standard proportions for the height of the frames there
    are (else 1.70 m)."""
    P_all = np.asarray(seq.positions, dtype=float)
    good = (np.asarray(seq.valid) & np.asarray(seq.tracked) & np.all(np.isfinite(P_all), axis=(1, 2))
            & np.all(np.asarray(seq.confidence) >= 0.5, axis=1))
    feet = P_all[:, [S["left_foot"], S["right_foot"]], 1]
    usable = np.asarray(seq.valid) & np.all(np.isfinite(P_all[:, [S["left_hip"], S["right_hip"], S["torso"]]]),
                                            axis=(1, 2))
    spans = P_all[:, S["head"], 1] - np.min(feet, axis=1)
    spans = spans[usable & np.isfinite(spans)]
    height = float(np.median(spans) / HEAD_SPAN) if len(spans) else DEFAULT_HEIGHT
    low = np.min(feet, axis=1)
    low = low[usable & np.isfinite(low)]
    floor = float(np.percentile(low, 2)) - ANKLE * height if len(low) else -0.8
    hips_s = 0.5 * (P_all[:, S["left_hip"]] + P_all[:, S["right_hip"]])
    start = hips_s[usable][: max(1, int(round(float(seq.meta.get("nominal_fps") or 30.0))))]
    home = (float(np.median(start[:, 0])), float(np.median(start[:, 2]))) if len(start) else (0.0, 3.0)
    if good.sum() < min_frames:
        offsets = default_local_positions(PERFORMER_BONES, height)
        return Calibration(offsets, height, floor, home, 0)
    P = P_all[good] @ rt.sensor_to_world().T               # room axes (translation does not matter)

    def j(name: str) -> np.ndarray:
        return P[:, S[name]]

    X, Y = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    hips = 0.5 * (j("left_hip") + j("right_hip"))
    pelvis = rt.triad(j("left_hip") - j("right_hip"), j("torso") - hips, X, Y)
    chest = rt.triad(j("neck") - j("torso"), j("left_shoulder") - j("right_shoulder"), Y, X)
    off = {"Spine": _med(quat.inv_rotate(pelvis, j("torso") - hips)) * [1.0, 1.0, 0.0],
           "Neck": np.array([0.0, _length(j("torso"), j("neck")), 0.0]),
           "Head": np.array([0.0, _length(j("neck"), j("head")) / 2, 0.0])}
    shoulders = [_med(quat.inv_rotate(chest, j(f"{s}_shoulder") - j("torso"))) for s in ("left", "right")]
    depth = 0.5 * (shoulders[0][2] + shoulders[1][2])
    for k, (s, side) in enumerate(zip(("left", "right"), SIDES, strict=True)):
        x = 1.0 if k == 0 else -1.0
        off[f"{side}UpperLeg"] = np.array([x * _length(hips, j(f"{s}_hip")), 0.0, 0.0])
        off[f"{side}LowerLeg"] = np.array([0.0, -_length(j(f"{s}_hip"), j(f"{s}_knee")), 0.0])
        off[f"{side}Foot"] = np.array([0.0, -_length(j(f"{s}_knee"), j(f"{s}_foot")), 0.0])
        off[f"{side}UpperArm"] = np.array([shoulders[k][0], shoulders[k][1], depth])
        off[f"{side}LowerArm"] = np.array([x * _length(j(f"{s}_shoulder"), j(f"{s}_elbow")), 0.0, 0.0])
        off[f"{side}Hand"] = np.array([x * _length(j(f"{s}_elbow"), j(f"{s}_hand")), 0.0, 0.0])
    leg = -0.5 * (off["LeftLowerLeg"][1] + off["LeftFoot"][1] + off["RightLowerLeg"][1] + off["RightFoot"][1])
    off["Hips"] = np.array([0.0, leg + ANKLE * height, 0.0])
    return Calibration(np.array([off[n] for n in PERFORMER_BONES]), height, floor, home, int(good.sum()))
