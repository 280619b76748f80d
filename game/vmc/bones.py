"""Unity's humanoid bones, the change of axes between wipnav and Unity, and a character's bone rig.

Axes (SPEC §2 against Unity). wipnav: right-handed, metres, +Y up; a character at heading 0 faces
+Z with its left toward +X. Unity, as VMC speaks it: left-handed, metres, +Y up, +Z forward, +X to
the right. A body facing +Z has its left at +X in wipnav and at -X in Unity, so the change of axes
is the reflection M = diag(-1, 1, 1): a position p becomes M p = (-x, y, z), a rotation R becomes
M R M, which for a quaternion (w, x, y, z) is (w, x, -y, -z); VMC writes quaternions (x, y, z, w).
M is its own inverse. `to_unity` / `from_unity` are the only place wipnav converts VMC's axes.

The T-pose. A VMC bone's rotation is local (relative to its parent bone) and relative to the VRM
T-pose: the normalised VRM humanoid standing, facing +Z, legs straight down, arms straight out to
the sides with the palms down, every bone's local rotation identity. A bone's position is its
local position (its offset from the parent bone, in the parent's frame) in that pose; Hips' is
the body's position relative to the root (/VMC/Ext/Root/Pos).

Glossary:
    B        bones sent for a character;  J its joints
    S_j      the T-pose swing of joint j: the global rotation taking the character's rest pose
             (every local identity: wipnav characters stand with the arms hanging) onto the
             T-pose; identity where the rest already is one (legs, spine)
    G_j      a joint's global rotation in wipnav;  V_b = G_j · S_j^-1 the bone's global rotation
             relative to the T-pose;  a bone's VMC rotation is V_parent^-1 · V_b (Hips: Y^-1 · V,
             Y the root's heading)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.motion import kinematics, quat
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.motion.retarget import JointMap
    from game.motion.skeleton import Skeleton

SIDES = ("Left", "Right")

# The body bones of Unity's HumanBodyBones with their parents, parents first (the rest, eyes, jaw
# and fingers, wipnav neither sends nor reads). A bone a sender leaves out is skipped: its
# children hang from the nearest ancestor it sent (Unity's rule: Chest, UpperChest, Neck, the
# shoulders and the toes are optional).
BODY_PARENT: dict[str, str | None] = {"Hips": None, "Spine": "Hips", "Chest": "Spine", "UpperChest": "Chest",
                                      "Neck": "UpperChest", "Head": "Neck"}
for _s in SIDES:
    BODY_PARENT.update({f"{_s}UpperLeg": "Hips", f"{_s}LowerLeg": f"{_s}UpperLeg", f"{_s}Foot": f"{_s}LowerLeg",
                        f"{_s}Toes": f"{_s}Foot"})
for _s in SIDES:
    BODY_PARENT.update({f"{_s}Shoulder": "UpperChest", f"{_s}UpperArm": f"{_s}Shoulder",
                        f"{_s}LowerArm": f"{_s}UpperArm", f"{_s}Hand": f"{_s}LowerArm"})
BODY_BONES: tuple[str, ...] = tuple(BODY_PARENT)
BODY_INDEX = {name: i for i, name in enumerate(BODY_BONES)}

# The bones Unity requires of a humanoid: a frame without all of them is partial.
REQUIRED: frozenset[str] = frozenset(("Hips", "Spine", "Head", *(f"{s}{b}" for s in SIDES for b in (
    "UpperLeg", "LowerLeg", "Foot", "UpperArm", "LowerArm", "Hand"))))


def present_parents(names: tuple[str, ...]) -> np.ndarray:
    """For bones listed parents first (a subsequence of BODY_BONES), the index of each one's
    nearest present ancestor (-1 for Hips)."""
    where = {n: i for i, n in enumerate(names)}
    out = np.full(len(names), -1, dtype=int)
    for i, n in enumerate(names):                # once per set of bones (cached by the callers)
        p = BODY_PARENT[n]
        while p is not None and p not in where:
            p = BODY_PARENT[p]
        out[i] = -1 if p is None else where[p]
    return out


# --------------------------------------------------------------------------------------------
# The change of axes (module docstring): the only place it happens

def to_unity(positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """wipnav positions (..., 3) and rotations (..., 4) wxyz -> Unity positions and (x, y, z, w)."""
    p = np.array(positions, dtype=float)
    p[..., 0] = -p[..., 0]
    q = np.asarray(rotations, dtype=float)
    out = np.empty(q.shape)
    out[..., 0], out[..., 1], out[..., 2], out[..., 3] = q[..., 1], -q[..., 2], -q[..., 3], q[..., 0]
    return p, out


def from_unity(positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unity positions (..., 3) and rotations (x, y, z, w) -> wipnav positions and wxyz (unit)."""
    p = np.array(positions, dtype=float)
    p[..., 0] = -p[..., 0]
    q = np.asarray(rotations, dtype=float)
    out = np.empty(q.shape)
    out[..., 0], out[..., 1], out[..., 2], out[..., 3] = q[..., 3], q[..., 0], -q[..., 1], -q[..., 2]
    return p, quat.normalize(out)


# --------------------------------------------------------------------------------------------
# A character as VMC bones

_SWING_TARGET = {"Spine": (0.0, 1.0, 0.0), "Chest": (0.0, 1.0, 0.0), "UpperChest": (0.0, 1.0, 0.0),
                 "Neck": (0.0, 1.0, 0.0)}
for _k, _s in enumerate(SIDES):
    _x = 1.0 if _k == 0 else -1.0                # wipnav: the left is +X
    _SWING_TARGET.update({f"{_s}Shoulder": (_x, 0.0, 0.0), f"{_s}UpperArm": (_x, 0.0, 0.0),
                          f"{_s}LowerArm": (_x, 0.0, 0.0), f"{_s}UpperLeg": (0.0, -1.0, 0.0),
                          f"{_s}LowerLeg": (0.0, -1.0, 0.0)})
# the bone each swung bone points at (the first of them the character has)
_NEXT = {"Spine": ("Chest", "UpperChest", "Neck"), "Chest": ("UpperChest", "Neck"), "UpperChest": ("Neck",),
         "Neck": ("Head",)}
for _s in SIDES:
    _NEXT.update({f"{_s}Shoulder": (f"{_s}UpperArm",), f"{_s}UpperArm": (f"{_s}LowerArm",),
                  f"{_s}LowerArm": (f"{_s}Hand",), f"{_s}UpperLeg": (f"{_s}LowerLeg",),
                  f"{_s}LowerLeg": (f"{_s}Foot",)})


@dataclass(frozen=True, eq=False)
class CharacterRig:
    """A character's joints as VMC bones (`character_rig`).

    bones:          B HumanBodyBones names, parents first (Hips first)
    joint:          (B,) the character joint of each bone; -1 for a bone added at an end site (a
                    character without head or hand joints still sends the Head and hands Unity
                    requires: at the neck's end site's midpoint, at the forearm's end site)
    source:         (B,) the joint whose global rotation the bone takes (an added bone: its
                    parent's joint, so its local rotation is identity)
    parent:         (B,) the bone's VMC parent (index into bones; -1 for Hips)
    local_position: (B, 3) T-pose offsets from the parent bone, wipnav axes (Hips: 0; per tick)
    source_swing_inv: (B, 4) S^-1 of each bone's source joint
    swing:          (J, 4) S_j of every joint (unmapped joints: their parent's)
    carrier:        (J,) the nearest mapped joint at or above each joint (unmapped joints follow it
                    rigidly: they keep their rest local rotation)
    bone_of:        (J,) the bone of each joint's carrier
    root:           the character's root joint (Hips)
    unmapped:       names of joints no bone carries (they must keep their rest rotation for a
                    receiver's FK to match the character)
    """

    bones: tuple[str, ...]
    joint: np.ndarray
    source: np.ndarray
    parent: np.ndarray
    local_position: np.ndarray
    source_swing_inv: np.ndarray
    swing: np.ndarray
    carrier: np.ndarray
    bone_of: np.ndarray
    root: int
    unmapped: tuple[str, ...]


def humanoid_names(skeleton: Skeleton, jmap: JointMap) -> dict[int, str]:
    """Which character joint is which HumanBodyBones bone, found from the retargeting joint map:
    the root is Hips; the map's hips, feet and shoulders (upper-arm joints) anchor the limbs,
    the joints between and below them are the lower legs, toes, forearms and hands; the joint of
    the "head" segment is Neck and its child Head; the joints between the root and Neck (those
    with a length: a zero-offset joint is no bone) are Spine, Chest, UpperChest; an upper arm's
    parent off that chain is its Shoulder (clavicle)."""
    sk = skeleton
    kids = kinematics.children(sk.parents)
    root = sk.index(jmap.root)
    out = {root: "Hips"}
    chain: list[int] = []
    neck = next((sk.index(s.joint) for s in jmap.segments if s.kind == "head"), None)
    if neck is not None:
        out[neck] = "Neck"
        j = int(sk.parents[neck])
        while j >= 0 and j != root:           # once per character
            chain.insert(0, j)
            j = int(sk.parents[j])
        chain = [j for j in chain if np.linalg.norm(sk.offsets[j]) > 1e-6]
        if len(chain) > 3:
            chain = [chain[0], chain[1], chain[-1]]
        out.update(zip(chain, ("Spine", "Chest", "UpperChest"), strict=False))
        if kids[neck]:
            out[kids[neck][0]] = "Head"
    for k, side in enumerate(SIDES):
        hip, foot = sk.index(jmap.hips[k]), sk.index(jmap.feet[k])
        out[hip], out[foot] = f"{side}UpperLeg", f"{side}Foot"
        if sk.parents[foot] != hip:
            out[int(sk.parents[foot])] = f"{side}LowerLeg"
        if kids[foot]:
            out[kids[foot][0]] = f"{side}Toes"
        upper = sk.index(jmap.shoulders[k])
        out[upper] = f"{side}UpperArm"
        if kids[upper]:
            elbow = kids[upper][0]
            out[elbow] = f"{side}LowerArm"
            if kids[elbow]:
                out[kids[elbow][0]] = f"{side}Hand"
        clavicle = int(sk.parents[upper])
        if clavicle not in out and clavicle != root and clavicle not in chain:
            out[clavicle] = f"{side}Shoulder"
    return out


def character_rig(skeleton: Skeleton, jmap: JointMap) -> CharacterRig:
    """The VMC rig of a character (CharacterRig): its bones, T-pose swings and offsets."""
    sk = skeleton
    J = len(sk)
    names = humanoid_names(sk, jmap)
    rest = sk.rest_positions()                       # rest globals are identity: these are world
    index_of = {name: j for j, name in names.items()}

    def end_site(j: int) -> np.ndarray | None:
        e = np.flatnonzero(sk.end_parents == j)
        return sk.end_offsets[e[0]] if len(e) else None

    # the T-pose swing of every joint, parents first (once per character)
    swing = quat.identity((J,))
    for j in range(J):
        name = names.get(j)
        target = _SWING_TARGET.get(name or "")
        nxt = next((index_of[n] for n in _NEXT.get(name or "", ()) if n in index_of), None)
        d = rest[nxt] - rest[j] if nxt is not None else end_site(j)
        if target is not None and d is not None and np.linalg.norm(d) > 1e-6:
            swing[j] = quat.between(d, np.asarray(target))
        elif j > 0:
            swing[j] = swing[sk.parents[j]]
    tpose = rest.copy()                              # T-pose positions: P_j = P_p + S_p offset_j
    for j in range(1, J):
        p = sk.parents[j]
        tpose[j] = tpose[p] + quat.rotate(swing[p], sk.offsets[j])

    carrier = np.arange(J)
    for j in range(1, J):
        if j not in names:
            carrier[j] = carrier[sk.parents[j]]
    joints = sorted(names)
    bones = [names[j] for j in joints]
    src, pos_t = list(joints), [tpose[j] for j in joints]
    # Unity's required Head and hands, at end sites, where the character has no such joints
    for side_bone, anchor, frac in (("Head", "Neck", 0.5),
                                    *((f"{s}Hand", f"{s}LowerArm", 1.0) for s in SIDES)):
        j = index_of.get(anchor)
        e = end_site(j) if j is not None else None
        if side_bone not in index_of and j is not None and e is not None:
            bones.append(side_bone)
            src.append(j)
            joints.append(-1)
            pos_t.append(tpose[j] + frac * quat.rotate(swing[j], e))
    order = sorted(range(len(bones)), key=lambda b: BODY_INDEX.get(bones[b], len(BODY_BONES)))
    bones = [bones[b] for b in order]
    joint = np.array([joints[b] for b in order])
    source = np.array([src[b] for b in order])
    pos_t = np.array([pos_t[b] for b in order])
    parent = present_parents(tuple(bones))
    local = pos_t - pos_t[np.maximum(parent, 0)]
    local[0] = 0.0
    bone_index = {int(j): b for b, j in enumerate(joint) if j >= 0}
    bone_of = np.array([bone_index[int(c)] for c in carrier])
    unmapped = tuple(sk.names[j] for j in range(J) if j not in names)
    return CharacterRig(tuple(bones), joint, source, parent, local, quat.conj(swing[source]), swing, carrier,
                        bone_of, sk.index(jmap.root), unmapped)


def pose_to_bones(rig: CharacterRig, g_rot: np.ndarray, g_pos: np.ndarray, root_position: np.ndarray,
                  heading: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A character's world pose (GlobalPose: (J, 4), (J, 3)) as VMC values in wipnav axes:
    (root position (3,), root rotation (4,), bone local positions (B, 3), bone local rotations
    (B, 4)). The root is the character's ground point turned by its heading."""
    Y = quat.from_yaw(heading)
    V = quat.mul(g_rot[rig.source], rig.source_swing_inv)
    parent_rot = V[np.maximum(rig.parent, 0)]
    parent_rot[0] = Y
    local = quat.inv_mul(parent_rot, V)
    pos = rig.local_position.copy()
    pos[0] = quat.inv_rotate(Y, g_pos[rig.root] - root_position)
    return np.asarray(root_position, dtype=float), Y, pos, local


def bones_to_pose(rig: CharacterRig, skeleton: Skeleton, root_position: np.ndarray, root_rotation: np.ndarray,
                  positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of `pose_to_bones` on the character's own skeleton: VMC values (wipnav axes,
    the rig's bones in order) -> the character's world rotations and positions (J, 4), (J, 3),
    by FK of its local rotations over its rest offsets."""
    levels = kinematics.depth_levels(rig.parent)
    local_rot = np.array(rotations, dtype=float)
    local_pos = np.array(positions, dtype=float)
    local_rot[0] = quat.mul(root_rotation, local_rot[0])
    local_pos[0] = root_position + quat.rotate(root_rotation, local_pos[0])
    V, P = kinematics.forward(local_rot, local_pos, rig.parent, levels)
    G = quat.mul(V[rig.bone_of], rig.swing[rig.carrier])
    local = kinematics.local_rotations(G, skeleton.parents)
    offsets = np.array(skeleton.offsets, dtype=float)
    offsets[rig.root] = P[0]
    return kinematics.forward(local, offsets, skeleton.parents, skeleton.levels)
