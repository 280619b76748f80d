"""Retargeting: the 15-joint sensor skeleton -> local rotations and root position of a character.

Paper §3.1, SPEC §3.2. Two inputs, one output:

- orientation input (NiTE gives a global orientation per joint): eq. (1), with a per-segment
  calibration from the sensor's reference pose to the character's rest pose;
- position-only input (Kinect SDK v1 CSVs, MSR, UTK, ...): each segment's global rotation is solved
  from bone directions: a primary direction (the bone) and a secondary one for the twist (the hip
  or shoulder line, or the plane in which a knee or elbow bends).

Glossary (the paper's symbols; capitals are the user / sensor, small letters the character):
    Q^i      sensor global orientation of joint i (sensor frame)
    q^i      character local rotation of joint i;  q^j the parent's character-space global rotation
    P^0      user's root (the midpoint of the two hips) in the sensor frame; P^l, P^r the feet
    p^0      character root in character space; p^l, p^r the character's feet
    R        the sensor-to-world rotation (the sensor faces the user: a 180° turn about +Y)
    r        character leg length over user leg length (SPEC §3.2's corrected eq. 2)

Character space: the puppet stands at the origin on the ground (y = 0) facing +Z when the user
faces the sensor. LocomotionSystem later places it in the level.

Every per-tick function is vectorised over the character's segments: a handful of passes (root
and chest, upper limbs, lower limbs, feet), never a loop over joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import math
from functools import lru_cache

from game.motion import kernels, kinematics, quat
from game.sensor.frame import INDEX as S
from game.sensor.frame import NUM_JOINTS
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.motion.skeleton import Skeleton

UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])
LEFT = np.array([1.0, 0.0, 0.0])


# --------------------------------------------------------------------------------------------
# Sensor -> world transform


def sensor_to_world(mirror: bool = False, pitch: float = 0.0) -> np.ndarray:
    """3x3 matrix taking sensor-frame vectors into character space.

    The user faces the sensor (-Z in the sensor frame) and the character faces +Z, so the base is
    a 180° turn about +Y: (x, y, z) -> (-x, y, -z); the user's right hand (+X in the sensor frame)
    lands on the character's right (-X). `pitch` (radians) first undoes a sensor tilted down by
    that angle. With `mirror`, X is reflected as well, so the character moves like a mirror image
    (apply `mirror_labels` to the joints too, or its left and right would be swapped).
    """
    c, s = np.cos(pitch), np.sin(pitch)
    untilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    turn = np.diag([-1.0, 1.0, -1.0])
    m = turn @ untilt
    if mirror:
        m = np.diag([-1.0, 1.0, 1.0]) @ m
    return m


MIRROR_PERMUTATION = np.array([S[n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")]
                               for n in S], dtype=int)


def mirror_labels(positions: np.ndarray) -> np.ndarray:
    """Swap left and right joints over the joint axis (..., 15, k) (for mirror mode)."""
    return positions[..., MIRROR_PERMUTATION, :]


def orientations_to_world(Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Sensor-frame global orientations -> character space: R · Q · R^-1 (a change of basis),
    canonical (w >= 0).

    With r the quaternion of R this is r · Q · r^-1. A mirroring R (det -1) is -R' with R' a
    rotation, and R M R^T = R' M R'^T, so r is then R''s quaternion: both cases are exact. (The
    conjugation keeps w, so canonical input stays canonical.)
    """
    r = _basis_quat(R)
    return quat.canonical(quat.mul(quat.mul(r, Q), quat.conj(r)))


def _basis_quat(R: np.ndarray) -> np.ndarray:
    """The quaternion of R, or of -R when R reflects (det -1)."""
    R = np.asarray(R, dtype=float)
    return quat.from_matrix(-R if np.linalg.det(R) < 0.0 else R)


# --------------------------------------------------------------------------------------------
# The joint map: which sensor joints drive which character segments


@dataclass(frozen=True)
class Segment:
    """One character joint whose global rotation is solved from the sensor.

    joint:   character joint rotated
    rest_to: character joint (or "end:<joint>" for that joint's first end site) whose rest
             position, seen from `joint`, is the segment's rest primary direction
    sensor:  sensor joints (a, b): the observed primary direction is P_b - P_a
    kind:    "pelvis" | "chest" | "upper" | "lower" | "foot" | "head"
    third:   for "upper": the sensor joint beyond b (the hinge plane is a, b, third)
    bend:    for "upper"/"lower": +1 if the child segment swings forward when the joint flexes
             (elbow), -1 if backward (knee)
    orientation: sensor joint whose NiTE orientation drives this segment (orientation input)
    """

    joint: str
    rest_to: str
    sensor: tuple[str, str]
    kind: str
    third: str | None = None
    bend: float = 0.0
    orientation: str | None = None


@dataclass(frozen=True)
class JointMap:
    """How the 15 sensor joints drive one character skeleton.

    root:   the character's root (pelvis) joint
    hips:   (left, right) character hip joints (the lateral axis of the pelvis; leg length)
    feet:   (left, right) character foot (ankle) joints
    shoulders: (left, right) character shoulder joints (the chest's lateral axis)
    segments: every solved segment; unmapped joints keep the rest (identity) local rotation
    """

    root: str
    hips: tuple[str, str]
    feet: tuple[str, str]
    shoulders: tuple[str, str]
    segments: tuple[Segment, ...]


def limb_segments(side: str, *, hip: str, knee: str, ankle: str, shoulder: str, elbow: str,
                  wrist_end: str, toe_end: str | None = None) -> tuple[Segment, ...]:
    """The five segments of one side (thigh, shin, foot, upper arm, forearm)."""
    del toe_end  # feet are kept level: the 15-joint model has no toes
    s = side
    return (
        Segment(hip, knee, (f"{s}_hip", f"{s}_knee"), "upper", third=f"{s}_foot", bend=-1.0,
                orientation=f"{s}_hip"),
        Segment(knee, ankle, (f"{s}_knee", f"{s}_foot"), "lower", bend=-1.0, orientation=f"{s}_knee"),
        Segment(ankle, ankle, (f"{s}_knee", f"{s}_foot"), "foot"),
        Segment(shoulder, elbow, (f"{s}_shoulder", f"{s}_elbow"), "upper", third=f"{s}_hand", bend=1.0,
                orientation=f"{s}_shoulder"),
        Segment(elbow, wrist_end, (f"{s}_elbow", f"{s}_hand"), "lower", bend=1.0,
                orientation=f"{s}_elbow"),
    )


def deepmimic_map() -> JointMap:
    """The joint map of the default character (the DeepMimic humanoid, almost one-to-one)."""
    segs: tuple[Segment, ...] = (
        # NiTE has no pelvis orientation: the pelvis is always solved from the hip line
        Segment("root", "chest", ("right_hip", "left_hip"), "pelvis"),
        Segment("chest", "neck", ("torso", "neck"), "chest", orientation="torso"),
        Segment("neck", "end:neck", ("neck", "head"), "head", orientation="neck"),
    )
    for side in ("left", "right"):
        segs += limb_segments(side, hip=f"{side}_hip", knee=f"{side}_knee", ankle=f"{side}_ankle",
                              shoulder=f"{side}_shoulder", elbow=f"{side}_elbow",
                              wrist_end=f"end:{side}_elbow")
    return JointMap("root", ("left_hip", "right_hip"), ("left_ankle", "right_ankle"),
                    ("left_shoulder", "right_shoulder"), segs)


def bandai_map() -> JointMap:
    """The joint map of the Bandai Namco Research Motion Dataset skeleton (22 joints; game.character
    .bandai_character folds its static joint_Root onto the pelvis, so joint_Root is the pelvis).
    Spine, the clavicles (Shoulder_*) and the toes are unmapped: they keep their rest rotation."""
    segs: tuple[Segment, ...] = (
        # as the default map's: NiTE has no pelvis orientation (its torso joint's turns with the
        # chest), so the pelvis is solved from the hip line
        Segment("joint_Root", "Spine", ("right_hip", "left_hip"), "pelvis"),
        Segment("Chest", "Neck", ("torso", "neck"), "chest", orientation="torso"),
        Segment("Neck", "Head", ("neck", "head"), "head", orientation="neck"),
    )
    for side, s in (("left", "L"), ("right", "R")):
        segs += limb_segments(side, hip=f"UpperLeg_{s}", knee=f"LowerLeg_{s}", ankle=f"Foot_{s}",
                              shoulder=f"UpperArm_{s}", elbow=f"LowerArm_{s}", wrist_end=f"Hand_{s}")
    return JointMap("joint_Root", ("UpperLeg_L", "UpperLeg_R"), ("Foot_L", "Foot_R"),
                    ("UpperArm_L", "UpperArm_R"), segs)


# --------------------------------------------------------------------------------------------
# Compiled plan: index arrays for the vectorised solver


@dataclass(frozen=True, eq=False)
class RetargetPlan:
    """A JointMap compiled against a Skeleton: index arrays and rest directions, built once."""

    skeleton: Skeleton
    jmap: JointMap
    seg_joint: np.ndarray            # (N,) character joint of each segment
    seg_a: np.ndarray                # (N,) sensor joint a
    seg_b: np.ndarray                # (N,) sensor joint b
    rest_primary: np.ndarray         # (N, 3) unit rest direction (character space)
    rest_hinge: np.ndarray           # (N, 3) unit rest hinge / lateral axis
    kinds: tuple[str, ...]
    groups: dict = field(repr=False)  # kind -> indices into the segment arrays
    pass_index: tuple = field(repr=False)  # segments solved in passes 1, 2, 3
    third: np.ndarray = field(repr=False)        # (N,) sensor joint beyond b (-1 if none)
    upper_of: np.ndarray = field(repr=False)     # (N,) for "lower"/"foot": segment index of the upper
    parent_seg: np.ndarray = field(repr=False)   # (N,) segment solving the nearest mapped ancestor
    owner: np.ndarray = field(repr=False)        # (J,) segment whose global rotation joint j takes
    orient_joint: np.ndarray = field(repr=False)  # (N,) sensor joint for orientation input (-1 none)
    rest_pos: np.ndarray = field(repr=False)     # (J, 3) rest positions
    root: int = 0
    hips: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=int))
    feet: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=int))
    leg_length: float = 0.0          # rest (|p0-pl| + |p0-pr|) of the character
    sole_height: np.ndarray = field(default_factory=lambda: np.zeros(2))  # foot joints above the soles
    p0: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rest root, soles on the ground
    kernel_args: tuple = field(default=(), repr=False)  # the plan for kernels.solve_segments
    kernel_plan: tuple = field(default=(), repr=False)  # kernels.pack_plan: (ints, floats) of the whole plan


def _rest_point(sk: Skeleton, rest_pos: np.ndarray, name: str) -> np.ndarray:
    if name.startswith("end:"):
        j = sk.index(name[4:])
        ends = np.flatnonzero(sk.end_parents == j)
        if len(ends) == 0:
            raise ValueError(f"joint {name[4:]!r} has no end site")
        return rest_pos[j] + sk.end_offsets[ends[0]]     # rest rotations are identity
    return rest_pos[sk.index(name)]


def _unit(v: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), eps)


def estimate_sole_height(skeleton: Skeleton, foot: int, leg_length: float) -> float:
    """Rest height of a foot joint above its sole: down to the lowest joint or end site below it,
    or, where the skeleton ends at the ankle, 6% of one leg's length (an adult ankle is ~5 cm up)."""
    rest = skeleton.rest_positions()
    below = [foot]
    for j in range(foot + 1, len(skeleton)):
        if skeleton.parents[j] in below:
            below.append(j)
    ys = [rest[j, 1] for j in below]
    ys += [rest[p, 1] + o[1] for p, o in zip(skeleton.end_parents, skeleton.end_offsets, strict=False) if p in below]
    drop = rest[foot, 1] - min(ys)
    return float(drop) if drop > 0.01 * leg_length else 0.06 * leg_length / 2.0


def compile_plan(skeleton: Skeleton, jmap: JointMap, sole_height: float | None = None) -> RetargetPlan:
    """Resolve names to indices and rest directions once per character."""
    sk = skeleton
    rest_pos = sk.rest_positions()
    n = len(jmap.segments)
    seg_joint = np.array([sk.index(s.joint) for s in jmap.segments])
    seg_a = np.array([S[s.sensor[0]] for s in jmap.segments])
    seg_b = np.array([S[s.sensor[1]] for s in jmap.segments])
    third = np.array([S[s.third] if s.third else -1 for s in jmap.segments])
    orient = np.array([S[s.orientation] if s.orientation else -1 for s in jmap.segments])
    hips = sk.indices(jmap.hips)
    shoulders = sk.indices(jmap.shoulders)
    lateral_hips = _unit(rest_pos[hips[0]] - rest_pos[hips[1]])
    lateral_shoulders = _unit(rest_pos[shoulders[0]] - rest_pos[shoulders[1]])
    primary = np.zeros((n, 3))
    hinge = np.zeros((n, 3))
    for k, s in enumerate(jmap.segments):      # once per character, not per tick
        start = rest_pos[seg_joint[k]]
        if s.kind == "pelvis":
            primary[k] = lateral_hips
            hinge[k] = _unit(_rest_point(sk, rest_pos, s.rest_to) - start)   # up the spine
        elif s.kind == "chest":
            primary[k] = _unit(_rest_point(sk, rest_pos, s.rest_to) - start)
            hinge[k] = lateral_shoulders
        elif s.kind == "foot":
            primary[k] = FORWARD
            hinge[k] = UP
        else:
            primary[k] = _unit(_rest_point(sk, rest_pos, s.rest_to) - start)
            if s.kind == "head":
                hinge[k] = lateral_shoulders
            else:
                # the axis about which a flexion swings the child toward `bend` * forward
                hinge[k] = _unit(quat.cross(primary[k], s.bend * FORWARD))
    kinds = tuple(s.kind for s in jmap.segments)
    groups = {kind: np.array([k for k, kk in enumerate(kinds) if kk == kind], dtype=int)
              for kind in ("pelvis", "chest", "head", "upper", "lower", "foot")}
    passes = tuple(np.concatenate([groups[a] for a in names])
                   for names in (("pelvis", "chest"), ("head", "upper"), ("lower", "foot")))
    # owner[j]: the segment whose global rotation joint j carries (its own, or its nearest mapped
    # ancestor's: unmapped joints keep identity local rotations)
    seg_of_joint = {int(j): k for k, j in enumerate(seg_joint)}
    owner = np.full(len(sk), -1)
    for j in range(len(sk)):
        owner[j] = seg_of_joint.get(j, owner[sk.parents[j]] if j else -1)
    if owner[0] < 0:
        raise ValueError("the joint map must solve the root joint")
    parent_seg = np.array([owner[sk.parents[j]] if j else -1 for j in seg_joint])
    upper_of = np.full(n, -1)
    for k, s in enumerate(jmap.segments):
        if s.kind in ("lower", "foot"):
            upper_of[k] = parent_seg[k] if s.kind == "lower" else parent_seg[parent_seg[k]]
    feet = sk.indices(jmap.feet)
    root = sk.index(jmap.root)
    leg = float(np.linalg.norm(rest_pos[root] - rest_pos[feet], axis=-1).sum())
    soles = np.array([sole_height if sole_height is not None else estimate_sole_height(sk, int(f), leg)
                      for f in feet])
    p0 = np.array([0.0, rest_pos[root, 1] - float(np.min(rest_pos[feet, 1] - soles)), 0.0])
    special = np.array([S[n] for n in ("left_hip", "right_hip", "torso", "left_shoulder", "right_shoulder")])
    kind_code = np.array([kernels.KIND_CODE[k] for k in kinds], dtype=np.int64)
    kernel_args = (kind_code,
                   *(np.ascontiguousarray(a, dtype=np.int64) for a in (seg_a, seg_b, third, parent_seg, upper_of)),
                   np.ascontiguousarray(primary), np.ascontiguousarray(hinge), special.astype(np.int64))
    kernel_plan = kernels.pack_plan(kind_code, seg_a, seg_b, third, parent_seg, upper_of, orient, special, owner,
                                    sk.parents, root, feet, primary, hinge, sk.offsets, p0, soles)
    return RetargetPlan(sk, jmap, seg_joint, seg_a, seg_b, primary, hinge, kinds, groups, passes, third,
                        upper_of, parent_seg, owner, orient, rest_pos, root, hips, feet, leg, soles, p0,
                        kernel_args, kernel_plan)


# --------------------------------------------------------------------------------------------
# Pure solvers


def triad(a_obs: np.ndarray, b_obs: np.ndarray, a_rest: np.ndarray, b_rest: np.ndarray) -> np.ndarray:
    """Rotation taking the rest pair (a_rest, b_rest) onto the observed pair (a_obs, b_obs).

    The primary directions a map exactly; the secondary b fixes the twist about a (TRIAD /
    two-vector alignment). All (..., 3); returns (..., 4).
    """
    def frame(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        e1 = _unit(a)
        e2 = _unit(b - np.sum(b * e1, axis=-1, keepdims=True) * e1)
        e3 = quat.cross(e1, e2)
        return np.stack([e1, e2, e3], axis=-1)          # columns

    m = frame(a_obs, b_obs) @ np.swapaxes(frame(a_rest, b_rest), -1, -2)
    return quat.from_matrix(m)


def hinge_axis(u: np.ndarray, lower: np.ndarray, fallback: np.ndarray,
               straight: float = np.radians(10.0), bent: float = np.radians(25.0)) -> np.ndarray:
    """Bend axis of a two-segment limb (upper u, lower), falling back when the limb is straight.

    The observed axis u × lower is undefined for a straight limb, so it is blended with `fallback`
    (the rest axis carried by the parent) by a smoothstep of the bend angle between `straight` and
    `bent`; its sign is chosen to agree with the fallback (knees and elbows bend one way only).
    """
    c = quat.cross(u, lower)
    n = np.linalg.norm(c, axis=-1, keepdims=True)
    ang = np.arctan2(n, np.sum(u * lower, axis=-1, keepdims=True))
    x = np.clip((ang - straight) / (bent - straight), 0.0, 1.0)
    w = x * x * (3.0 - 2.0 * x)
    c = c / np.maximum(n, 1e-9)
    c = np.where(np.sum(c * fallback, axis=-1, keepdims=True) < 0.0, -c, c)
    return _unit(w * c + (1.0 - w) * fallback)


def solve_from_positions(plan: RetargetPlan, P: np.ndarray) -> np.ndarray:
    """Global rotations (..., N, 4) of every segment from sensor positions P (..., 15, 3) in
    character space (leading axes: characters or frames).

    Three passes, one `triad` call each: (1) pelvis and chest, from the hip and shoulder lines;
    (2) head and upper limbs, twisting with the hinge plane of the limb or, when it is straight,
    with the parent's axis; (3) lower limbs, which take the hinge carried by the upper segment, and
    feet, kept level and turned with the knee's axis (the 15-joint model has no toes).
    Runs the compiled kernel (game.motion.kernels.solve_segments, ~80x faster per frame) where
    numba is installed, else `solve_from_positions_numpy`; both give the same rotations.
    """
    P = np.asarray(P, dtype=float)
    if not kernels.AVAILABLE or not plan.kernel_args:
        if P.ndim == 2:
            return solve_from_positions_numpy(plan, P)
        flat = P.reshape(-1, *P.shape[-2:])
        return np.stack([solve_from_positions_numpy(plan, p) for p in flat]).reshape(*P.shape[:-2], -1, 4)
    g = kernels.solve_segments(np.ascontiguousarray(P.reshape(-1, *P.shape[-2:])), *plan.kernel_args)
    return g.reshape(*P.shape[:-2], -1, 4)


def solve_from_positions_numpy(plan: RetargetPlan, P: np.ndarray) -> np.ndarray:
    """`solve_from_positions` of one frame (15, 3) in NumPy (the compiled kernel's reference)."""
    n = len(plan.seg_joint)
    g = quat.identity((n,))
    a_obs = P[plan.seg_b] - P[plan.seg_a]
    b_obs = np.zeros((n, 3))
    G = plan.groups

    # pass 1: pelvis (primary: hip line; secondary: up the spine) and chest (up; shoulder line)
    hips_mid = 0.5 * (P[S["left_hip"]] + P[S["right_hip"]])
    b_obs[G["pelvis"]] = P[S["torso"]] - hips_mid
    b_obs[G["chest"]] = P[S["left_shoulder"]] - P[S["right_shoulder"]]
    k1 = plan.pass_index[0]
    g[k1] = triad(a_obs[k1], b_obs[k1], plan.rest_primary[k1], plan.rest_hinge[k1])

    # pass 2: head (twist with the chest) and upper limbs (hinge plane, else the parent's axis)
    k = G["head"]
    b_obs[k] = quat.rotate(g[plan.parent_seg[k]], plan.rest_hinge[k])
    k = G["upper"]
    fallback = quat.rotate(g[plan.parent_seg[k]], plan.rest_hinge[k])
    b_obs[k] = hinge_axis(a_obs[k], P[plan.third[k]] - P[plan.seg_b[k]], fallback)
    k2 = plan.pass_index[1]
    g[k2] = triad(a_obs[k2], b_obs[k2], plan.rest_primary[k2], plan.rest_hinge[k2])

    # pass 3: lower limbs (the upper segment's hinge) and feet (level; forward = knee axis × up)
    k = G["lower"]
    b_obs[k] = quat.rotate(g[plan.upper_of[k]], plan.rest_hinge[plan.upper_of[k]])
    k = G["foot"]
    axis = quat.rotate(g[plan.upper_of[k]], plan.rest_hinge[plan.upper_of[k]])
    a_obs[k] = quat.cross(axis, UP)
    b_obs[k] = UP
    k3 = plan.pass_index[2]
    g[k3] = triad(a_obs[k3], b_obs[k3], plan.rest_primary[k3], plan.rest_hinge[k3])
    return g


def calibration_from_reference(plan: RetargetPlan, reference_P: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Per-segment calibration C (N, 4) for orientation input: g = (R Q R^-1) · C.

    The sensor reports identity orientations in its reference pose (NiTE: a T-pose facing the
    sensor). Solving the positions of that reference pose gives the character's global rotations
    g_ref there, so C = g_ref (the reference orientations being identity).
    """
    return solve_from_positions(plan, reference_P @ R.T)


def solve_from_orientations(plan: RetargetPlan, Q_world: np.ndarray, C: np.ndarray,
                            P: np.ndarray) -> np.ndarray:
    """Global rotations (N, 4) from sensor orientations already in character space.

    Segments with an orientation joint take (R Q R^-1) · C; feet (no orientation in NiTE) are
    solved from positions as in `solve_from_positions`.
    """
    g = solve_from_positions(plan, P)
    has = plan.orient_joint >= 0
    g[..., has, :] = quat.mul(Q_world[..., plan.orient_joint[has], :], C[has])
    return g


def eq1_local_from_global(parent_global: np.ndarray, joint_global: np.ndarray) -> np.ndarray:
    """Eq. (1), §3.1.1: q^i = (q^j)^-1 · Q^i — local rotation from the parent's global rotation."""
    return quat.inv_mul(parent_global, joint_global)


def locals_from_segments(plan: RetargetPlan, g_seg: np.ndarray) -> np.ndarray:
    """Character local rotations (J, 4): every joint takes its owner segment's global rotation,
    and eq. (1) turns globals into locals (the root's local is its global)."""
    g_joint = g_seg[plan.owner]
    local = g_joint.copy()
    local[1:] = eq1_local_from_global(g_joint[plan.skeleton.parents[1:]], g_joint[1:])
    return local


def segment_valid(plan: RetargetPlan, confidence: np.ndarray, P: np.ndarray,
                  threshold: float) -> np.ndarray:
    """(N,) bool: every sensor joint a segment reads is finite and at least `threshold` confident."""
    ok = (confidence >= threshold) & np.all(np.isfinite(P), axis=-1)
    v = ok[plan.seg_a] & ok[plan.seg_b]
    has3 = plan.third >= 0
    v[has3] &= ok[plan.third[has3]]
    kinds = plan.groups
    if len(kinds["pelvis"]):
        v[kinds["pelvis"]] &= ok[S["torso"]]
    if len(kinds["chest"]):
        v[kinds["chest"]] &= ok[S["left_shoulder"]] & ok[S["right_shoulder"]]
    return v


# --------------------------------------------------------------------------------------------
# Root position: eq. (2) and (3), corrected


def eq2_leg_ratio(char_leg_length: float, P0: np.ndarray, Pl: np.ndarray, Pr: np.ndarray) -> np.ndarray:
    """Eq. (2), §3.1.2, corrected (SPEC §3.2): r = (|p0-pl| + |p0-pr|) / (|P0-Pl| + |P0-Pr|).

    The paper divides squared user distances by squared character distances, but eq. (3) needs
    character over user, unsquared. `char_leg_length` is the character's |p0-pl| + |p0-pr|; the
    user's positions broadcast over leading axes (frames), returning one ratio per frame.
    """
    user = np.linalg.norm(P0 - Pl, axis=-1) + np.linalg.norm(P0 - Pr, axis=-1)
    return char_leg_length / np.maximum(user, 1e-6)


def eq3_root_position(p0: np.ndarray, r: float | np.ndarray, R: np.ndarray, P0: np.ndarray,
                      Pt: np.ndarray) -> np.ndarray:
    """Eq. (3), §3.1.2, corrected (SPEC §3.2): p_t = p_0 + r · R (P_t - P_0).

    The paper writes (P_0 - P_t), which moves the character opposite to the user.
    """
    return p0 + r * ((Pt - P0) @ R.T)


def robust_leg_ratio(char_leg_length: float, P0: np.ndarray, Pl: np.ndarray, Pr: np.ndarray,
                     percentile: float = 75.0) -> float:
    """Eq. (2) over a calibration window (F frames): the ratio at a high percentile of user leg
    length, so frames with a bent, lifted leg (stepping during calibration) do not shrink it."""
    user = np.linalg.norm(P0 - Pl, axis=-1) + np.linalg.norm(P0 - Pr, axis=-1)
    user = user[np.isfinite(user)]
    if len(user) == 0:
        return 1.0
    return float(char_leg_length / max(np.percentile(user, percentile), 1e-6))


def ground_offset_update(offset: float, lowest_sole: float, dt: float, halflife: float) -> float:
    """Keep the character on the ground: a new vertical offset for the root.

    If the lower sole (with the current offset) is below the ground, lift at once (never sink);
    if above, come down with the given halflife (no floating, yet a jump or a running flight phase
    keeps most of its height).
    """
    e = lowest_sole + offset
    if e < 0.0:
        return offset - e
    return offset - e * (1.0 - 2.0 ** (-dt / max(halflife, 1e-6)))


# --------------------------------------------------------------------------------------------
# Jitter filter


def one_euro_alpha(cutoff: np.ndarray | float, dt: float) -> np.ndarray:
    """Smoothing factor of a first-order low-pass with the given cutoff (Hz) at step dt."""
    tau = 1.0 / (2.0 * np.pi * np.asarray(cutoff))
    return 1.0 / (1.0 + tau / max(dt, 1e-6))


def one_euro(x: np.ndarray, x_prev: np.ndarray, dx_prev: np.ndarray, dt: float, min_cutoff: float,
             beta: float, d_cutoff: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """One Euro filter step (Casiez et al. 2012) over any array: returns (x_hat, dx_hat).

    The cutoff rises with the speed |dx| so that slow jitter is smoothed and fast motion lags
    little: cutoff = min_cutoff + beta·|dx| (per joint, speed over the last axis).
    """
    dx = (x - x_prev) / max(dt, 1e-6)
    a_d = one_euro_alpha(d_cutoff, dt)
    dx_hat = dx_prev + a_d * (dx - dx_prev)
    speed = np.linalg.norm(dx_hat, axis=-1, keepdims=True)
    a = one_euro_alpha(min_cutoff + beta * speed, dt)
    return x_prev + a * (x - x_prev), dx_hat


def reference_tpose(height: float = 1.75, distance: float = 2.5, floor: float = -0.8) -> np.ndarray:
    """A T-pose facing the sensor in the sensor frame (15, 3): NiTE's identity-orientation pose."""
    h = height
    y0 = floor
    pts = {
        "head": (0.0, 0.93 * h, 0.0), "neck": (0.0, 0.82 * h, 0.0), "torso": (0.0, 0.65 * h, 0.0),
        "left_shoulder": (-0.11 * h, 0.82 * h, 0.0), "right_shoulder": (0.11 * h, 0.82 * h, 0.0),
        "left_elbow": (-0.27 * h, 0.82 * h, 0.0), "right_elbow": (0.27 * h, 0.82 * h, 0.0),
        "left_hand": (-0.42 * h, 0.82 * h, 0.0), "right_hand": (0.42 * h, 0.82 * h, 0.0),
        "left_hip": (-0.055 * h, 0.53 * h, 0.0), "right_hip": (0.055 * h, 0.53 * h, 0.0),
        "left_knee": (-0.055 * h, 0.285 * h, 0.0), "right_knee": (0.055 * h, 0.285 * h, 0.0),
        "left_foot": (-0.055 * h, 0.04 * h, 0.0), "right_foot": (0.055 * h, 0.04 * h, 0.0),
    }
    # the user faces the sensor (-Z); their left hand is at -X in the sensor frame
    out = np.zeros((NUM_JOINTS, 3))
    for name, (x, y, z) in pts.items():
        out[S[name]] = (x, y + y0, z + distance)
    return out


# --------------------------------------------------------------------------------------------
# One sensor frame -> one puppet pose (the whole of RetargetSystem's work)


@dataclass(frozen=True)
class RetargetSettings:
    """Tunables of retargeting (defaults documented in docs/retarget.md).

    confidence:  joints under this confidence are not trusted (NiTE: 0 lost, 0.5 inferred, 1 tracked)
    mirror:      move like a mirror image (see `sensor_to_world`)
    pitch_deg:   sensor tilt to undo (degrees, positive = sensor looks down)
    calibration_s: length of the window over which r and P^0 are estimated
    filter:      apply the One Euro filter to sensor positions
    filter_min_cutoff, filter_beta: its parameters (Hz, s/m)
    ground_halflife: how fast the standing level that `airborne` is measured from rises (s)
    use_orientations: use sensor orientations (eq. 1) when the source has them
    facing_from: "shoulders" or "hips": the body direction used for heading (Fig. 7)
    calibrate_facing: measure the body angle from the user's own neutral facing (its median over
                 the calibration window) rather than from squarely facing the sensor
    """

    confidence: float = 0.5
    mirror: bool = False
    pitch_deg: float = 0.0
    calibration_s: float = 1.0
    filter: bool = True
    filter_min_cutoff: float = 2.0
    filter_beta: float = 0.8
    ground_halflife: float = 1.0
    use_orientations: bool = True
    facing_from: str = "shoulders"
    calibrate_facing: bool = True


@dataclass(frozen=True, eq=False)
class RetargetState:
    """What retargeting remembers between frames (lives in a component; replaced, never mutated)."""

    calib: tuple = ()                     # (P0, Pl, Pr) samples of the calibration window
    calib_time: float = 0.0               # seconds of usable frames seen so far
    ratio: float = 1.0                    # r
    P0: np.ndarray | None = None          # the user's calibrated root (sensor frame)
    calibrated: bool = False
    x_prev: np.ndarray | None = None      # filter state (15, 3)
    dx_prev: np.ndarray | None = None
    last_local: np.ndarray | None = None  # last good local rotations (J, 4)
    ground_offset: float = 0.0
    facing_yaw: float = 0.0
    C: np.ndarray | None = None           # orientation calibration (computed on first use)
    facing_samples: tuple = ()            # body angles of the calibration window
    facing_zero: float = 0.0              # the user's neutral body angle


@dataclass(frozen=True, eq=False)
class RetargetOutput:
    """The puppet pose of one frame, in character space."""

    rotations: np.ndarray        # (J, 4) local
    root_position: np.ndarray    # (3,)
    global_rotations: np.ndarray  # (J, 4)
    positions: np.ndarray        # (J, 3) global joint positions
    facing_yaw: float            # body direction relative to facing the sensor (Fig. 7), radians
    segment_ok: np.ndarray       # (N,) bool: segments updated this frame (others kept)
    ratio: float
    calibrated: bool
    airborne: float = 0.0        # lower sole above the standing level by eq. (3) (m), >= 0


def facing_yaw(P_char: np.ndarray, root_char_dir_to_sensor: np.ndarray, facing_from: str) -> float:
    """Fig. 7: the angle between the user→sensor direction and the direction the body faces.

    Both in character space; positive when the body turns from facing the sensor toward +X
    (the character's left). The body direction is perpendicular to the shoulder (or hip) line.
    """
    if facing_from == "hips":
        lateral = P_char[S["left_hip"]] - P_char[S["right_hip"]]
    else:
        lateral = P_char[S["left_shoulder"]] - P_char[S["right_shoulder"]]
    # lateral x up = (-lateral_z, 0, lateral_x): the body's forward direction on the ground
    t = root_char_dir_to_sensor
    a = math.atan2(-float(lateral[2]), float(lateral[0])) - math.atan2(float(t[0]), float(t[2]))
    return float((a + math.pi) % (2.0 * math.pi) - math.pi)


@lru_cache(maxsize=16)
def _world_basis(mirror: bool, pitch_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """sensor_to_world and its quaternion (orientations_to_world's r), made once per setting
    (shared: never written; writable arrays, so the kernels keep one compiled signature)."""
    R = sensor_to_world(mirror, np.radians(pitch_deg))
    r = _basis_quat(R)
    return R, r


def retarget_frame(plan: RetargetPlan, settings: RetargetSettings, state: RetargetState,
                   positions: np.ndarray, confidence: np.ndarray, orientations: np.ndarray | None,
                   dt: float) -> tuple[RetargetOutput, RetargetState]:
    """Retarget one usable sensor frame; returns the puppet pose and the new state.

    Steps: optional jitter filter; sensor -> character space (R, mirror); per-segment global
    rotations (positions, or orientations with calibration C); confidence gating (a segment that
    reads an untrusted joint keeps its last good local rotation); eq. (1) to locals; eq. (2) ratio
    over the calibration window; eq. (3) root; FK; ground offset (never sink, no float).
    `retarget_frames` does the same for many characters' frames at once.
    """
    return retarget_frames(plan, settings, [state], [positions], [confidence], [orientations], [dt])[0]


def retarget_frames(plan: RetargetPlan, settings: RetargetSettings, states: list[RetargetState],
                    positions: list[np.ndarray], confidence: list[np.ndarray],
                    orientations: list[np.ndarray | None], dts: list[float]) -> list[tuple[RetargetOutput,
                                                                                          RetargetState]]:
    """`retarget_frame` of B characters sharing one plan and settings (one frame each): the pose
    (filter, segments, eq. 1, gating) in one batched call, then each character's root, FK and
    ground. Frames with and without orientations may be mixed."""
    R, r_quat = _world_basis(settings.mirror, settings.pitch_deg)
    B = len(states)
    stack = _stack_one if B == 1 else _stack      # (one character: views of its arrays, no copies)
    P_s = stack(positions).reshape(B, NUM_JOINTS, 3)
    conf = stack(confidence).reshape(B, NUM_JOINTS)
    with_q = [q is not None for q in orientations]
    use_q = settings.use_orientations and any(with_q)
    Q = (stack([q if q is not None else quat.identity((NUM_JOINTS,)) for q in orientations])
         if use_q else np.zeros((B, 0, 4)))
    if settings.mirror:
        P_s, conf = mirror_labels(P_s), conf[:, MIRROR_PERMUTATION]
        Q = Q[:, MIRROR_PERMUTATION] if use_q else Q
    x_prev = stack([P_s[b] if st.x_prev is None else st.x_prev for b, st in enumerate(states)])
    dx_prev = stack([np.zeros((NUM_JOINTS, 3)) if st.dx_prev is None else st.dx_prev for st in states])
    J = len(plan.skeleton)
    has_last = np.array([st.last_local is not None for st in states])
    last = stack([st.last_local if st.last_local is not None else quat.identity((J,)) for st in states])
    dt = np.array(dts, dtype=float)
    C = next((st.C for st in states if st.C is not None), None)
    if C is None and use_q:
        C = _calibration(plan, settings.mirror, settings.pitch_deg)
    pose = retarget_pose_kernel if kernels.AVAILABLE and plan.kernel_args else retarget_pose_numpy
    P_f, x_new, dx_new, ok, P_safe, local = pose(
        plan, settings, R, r_quat, P_s, conf, Q, x_prev, dx_prev, dt, last, has_last,
        C if C is not None else np.zeros((len(plan.seg_joint), 4)))
    if use_q and not all(with_q):          # frames without orientations: solved from positions
        plain = np.flatnonzero(~np.array(with_q))
        _, _, _, _, _, local[plain] = pose(
            plan, settings, R, r_quat, P_s[plain], conf[plain], np.zeros((len(plain), 0, 4)), x_prev[plain],
            dx_prev[plain], dt[plain], last[plain], has_last[plain],
            np.zeros((len(plan.seg_joint), 4)))
    if not settings.filter:
        x_new, dx_new = [st.x_prev for st in states], [st.dx_prev for st in states]
    return _finish_frames(plan, settings, R, states, P_f, x_new, dx_new, ok, P_safe, local,
                          dt, [C if with_q[b] and use_q else states[b].C for b in range(B)])


def _stack(arrays: list) -> np.ndarray:
    """The frames' (or states') arrays stacked on a batch axis, as floats."""
    return np.array(arrays, dtype=float)


def _stack_one(arrays: list) -> np.ndarray:
    """`_stack` of one character's array: a view with the batch axis where it is a contiguous,
    writable float array already (the pose and placement kernels and their NumPy references only
    read their inputs; a writable C-contiguous view keeps the kernels' one compiled signature),
    else a copy."""
    a = arrays[0]
    if type(a) is np.ndarray and a.dtype == _FLOAT:
        flags = a.flags
        if flags.c_contiguous and flags.writeable:
            return a[None]
    return np.array(arrays, dtype=float)


_FLOAT = np.dtype(np.float64)


@lru_cache(maxsize=16)
def _calibration_cached(plan_id: int, plan: RetargetPlan, mirror: bool, pitch_deg: float) -> np.ndarray:
    del plan_id
    return calibration_from_reference(plan, reference_tpose(), _world_basis(mirror, pitch_deg)[0])


def _calibration(plan: RetargetPlan, mirror: bool, pitch_deg: float) -> np.ndarray:
    """The orientation calibration C of a plan and sensor basis (computed once, then shared)."""
    return _calibration_cached(id(plan), plan, mirror, pitch_deg)


_PACKED: dict[int, tuple[RetargetSettings, np.ndarray]] = {}


def _kernel_settings(settings: RetargetSettings) -> np.ndarray:
    """The settings' numbers and sensor basis packed for the retargeting kernels (kernels.pack_settings),
    made once per settings object: found by identity (asked twice a frame; an lru_cache would hash
    the eleven fields each time, ~0.25 us)."""
    hit = _PACKED.get(id(settings))
    if hit is None:                 # (the entry holds the settings, so their id is not reused while it lives)
        if len(_PACKED) >= 16:
            _PACKED.clear()
        R, r_quat = _world_basis(settings.mirror, settings.pitch_deg)
        hit = _PACKED[id(settings)] = (settings, kernels.pack_settings(
            settings.filter, settings.filter_min_cutoff, settings.filter_beta, settings.confidence, R, r_quat))
    return hit[1]


def retarget_pose_kernel(plan: RetargetPlan, settings: RetargetSettings, R: np.ndarray, r_quat: np.ndarray,
                         P_s: np.ndarray, conf: np.ndarray, Q: np.ndarray, x_prev: np.ndarray,
                         dx_prev: np.ndarray, dt: np.ndarray, last: np.ndarray, has_last: np.ndarray,
                         C: np.ndarray) -> tuple:
    """`retarget_pose_numpy` by the compiled kernel (game.motion.kernels.retarget_pose). R and r_quat
    are the settings' basis (`_world_basis`), which the packed settings carry."""
    del R, r_quat
    positions, ok, local = kernels.retarget_pose(P_s, conf, Q, x_prev, dx_prev, dt, last, has_last, C,
                                                 _kernel_settings(settings), *plan.kernel_plan)
    return positions[0], positions[1], positions[2], ok, positions[3], local


def retarget_pose_numpy(plan: RetargetPlan, settings: RetargetSettings, R: np.ndarray, r_quat: np.ndarray,
                        P_s: np.ndarray, conf: np.ndarray, Q: np.ndarray, x_prev: np.ndarray,
                        dx_prev: np.ndarray, dt: np.ndarray, last: np.ndarray, has_last: np.ndarray,
                        C: np.ndarray) -> tuple:
    """The pose part of `retarget_frames` for B frames (NumPy, frame by frame; the kernel's
    reference): jitter filter, sensor -> character space, segment validity, segment rotations
    (orientations where Q (B, 15, 4) has them, else positions), eq. (1), confidence gating.
    Returns (P_s filtered, x_prev, dx_prev, ok (B, N), P_safe (B, 15, 3), local (B, J, 4))."""
    out = []
    for b in range(len(P_s)):
        P = P_s[b]
        finite = np.all(np.isfinite(P), axis=-1)
        xp, dxp = x_prev[b], dx_prev[b]
        if settings.filter:
            x_in = np.where(finite[:, None], P, xp)
            filt, dx_new = one_euro(x_in, xp, dxp, float(dt[b]), settings.filter_min_cutoff, settings.filter_beta)
            filt = np.where(np.isfinite(filt), filt, x_in)
            xp, dxp = filt, np.where(np.isfinite(dx_new), dx_new, 0.0)
            P = np.where(finite[:, None], filt, P)
        P_c = P @ R.T
        ok = segment_valid(plan, conf[b], P, settings.confidence)
        P_safe = np.where(np.isfinite(P_c), P_c, 0.0)
        if Q.shape[1]:
            Q_world = quat.canonical(quat.mul(quat.mul(r_quat, Q[b]), quat.conj(r_quat)))
            g = solve_from_orientations(plan, Q_world, C, P_safe)
        else:
            g = solve_from_positions(plan, P_safe)
        local = locals_from_segments(plan, g)
        bad = ~ok[plan.owner]
        if has_last[b]:
            local = np.where(bad[:, None], last[b], local)
        elif not np.all(ok):
            local[bad] = quat.identity()
        out.append((P, xp, dxp, ok, P_safe, local))
    return tuple(np.array([o[k] for o in out]) for k in range(6))


def _lateral(settings: RetargetSettings) -> tuple[str, str]:
    return ("left_hip", "right_hip") if settings.facing_from == "hips" else ("left_shoulder", "right_shoulder")


def _place_kernel(plan: RetargetPlan, settings: RetargetSettings, R: np.ndarray, local: np.ndarray, P_s: np.ndarray,
                  P_safe: np.ndarray, P0: np.ndarray, ratio: np.ndarray) -> tuple:
    """`_place_numpy` by the compiled kernel (game.motion.kernels.retarget_place); R is the settings'
    basis, which the packed settings carry."""
    del R
    per_frame, g_rot, g_pos = kernels.retarget_place(
        np.ascontiguousarray(local), P_s, P_safe, np.ascontiguousarray(P0, dtype=float), ratio,
        _kernel_settings(settings), *plan.kernel_plan, _PLACE_SPECIAL[settings.facing_from == "hips"])
    return per_frame[:, 0:3], per_frame[:, 3:6], g_rot, g_pos, per_frame[:, 6], per_frame[:, 7]


# sensor joints retarget_place reads: the hips, then the lateral line of the body angle (shoulders or hips)
_PLACE_SPECIAL = tuple(np.array([S["left_hip"], S["right_hip"], S[f"left_{j}"], S[f"right_{j}"]], dtype=np.int64)
                       for j in ("shoulder", "hip"))


def _place_numpy(plan: RetargetPlan, settings: RetargetSettings, R: np.ndarray, local: np.ndarray, P_s: np.ndarray,
                 P_safe: np.ndarray, P0: np.ndarray, ratio: np.ndarray) -> tuple:
    """Eq. (3), FK, the ground snap and the raw body angle of B frames (the kernel's reference).
    Returns (the hips' middle (B, 3), root (B, 3), g_rot, g_pos, lowest (B,), raw body angle (B,))."""
    hips_mid = 0.5 * (P_s[:, S["left_hip"]] + P_s[:, S["right_hip"]])
    root = eq3_root_position(plan.p0, ratio[:, None], R, P0, hips_mid)
    root = np.where(np.isfinite(root).all(axis=-1, keepdims=True), root, plan.p0)
    sk = plan.skeleton
    local_pos = np.repeat(np.asarray(sk.offsets, dtype=float)[None], len(local), axis=0)
    local_pos[:, plan.root] = root
    g_rot, g_pos = kinematics.forward_numpy(local, local_pos, sk.parents, sk.levels)
    # keep it on the ground (SPEC §3.2): the supporting (lower) sole is snapped to y = 0, so the
    # puppet neither sinks nor floats whatever the calibration; what eq. (3) says beyond that is
    # kept as `airborne` (both feet off the ground: a jump or a running flight phase), measured
    # against a slowly tracked standing level so that calibration bias does not count as flight.
    lowest = np.min(g_pos[:, plan.feet, 1] - plan.sole_height, axis=-1)
    root[:, 1] -= lowest
    g_pos[:, :, 1] -= lowest[:, None]
    to_sensor = -(hips_mid @ R.T)
    side = _lateral(settings)
    lateral = P_safe[:, S[side[0]]] - P_safe[:, S[side[1]]]
    # facing_yaw for the batch: lateral x up = (-lateral_z, 0, lateral_x) against the direction to the sensor
    a = np.arctan2(-lateral[:, 2], lateral[:, 0]) - np.arctan2(to_sensor[:, 0], to_sensor[:, 2])
    return hips_mid, root, g_rot, g_pos, lowest, (a + np.pi) % (2.0 * np.pi) - np.pi


def _finish_frames(plan: RetargetPlan, settings: RetargetSettings, R: np.ndarray, states: list[RetargetState],  # noqa: C901
                   P_s: np.ndarray, x_prev, dx_prev, ok: np.ndarray, P_safe: np.ndarray, local: np.ndarray,
                   dts: np.ndarray, Cs: list) -> list[tuple[RetargetOutput, RetargetState]]:
    """The rest of `retarget_frame` after the pose, for the B frames at once: eq. (2) over the
    calibration window (per character, only while calibrating), eq. (3), FK, the ground offset
    and the body angle."""
    B = len(states)
    calib = [st.calib for st in states]
    calib_time = [st.calib_time for st in states]
    ratio = [st.ratio for st in states]
    P0 = [st.P0 for st in states]
    calibrated = [st.calibrated for st in states]
    if all(calibrated) and all(p is not None for p in P0):     # every frame after the first second
        P0_arr = (_stack_one if B == 1 else _stack)(P0)
    else:                                               # eq. (2) over the calibration window
        hips_mid = 0.5 * (P_s[:, S["left_hip"]] + P_s[:, S["right_hip"]])         # (B, 3)
        hips_finite: list[bool] = np.asarray(np.isfinite(hips_mid).all(axis=-1)).tolist()
        pelvis_ok: list[bool] = np.asarray(ok[:, plan.groups["pelvis"]].all(axis=-1)).tolist()
        for b in range(B):
            if calibrated[b] or not (hips_finite[b] and pelvis_ok[b]):
                continue
            Pl, Pr = P_s[b, S["left_foot"]], P_s[b, S["right_foot"]]
            if np.all(np.isfinite(Pl)) and np.all(np.isfinite(Pr)):
                calib[b] = (*calib[b], np.stack([hips_mid[b], Pl, Pr]))
                calib_time[b] += float(dts[b])
                arr = np.array(calib[b])
                ratio[b] = robust_leg_ratio(plan.leg_length, arr[:, 0], arr[:, 1], arr[:, 2])
                P0[b] = np.median(arr[:, 0], axis=0)
                if calib_time[b] >= settings.calibration_s:
                    calibrated[b], calib[b] = True, ()
        P0_arr = np.array([hips_mid[b] if P0[b] is None else P0[b] for b in range(B)])
    place = _place_kernel if kernels.AVAILABLE and plan.kernel_args else _place_numpy
    hips, root, g_rot, g_pos, lowest, raw = place(plan, settings, R, local, P_s, P_safe, P0_arr, np.array(ratio))
    finite = [math.isfinite(x) and math.isfinite(y) and math.isfinite(z) for x, y, z in hips.tolist()]
    lowest = lowest.tolist()
    raw = raw.tolist()
    out = []
    for b, st in enumerate(states):
        offset = ground_offset_update(st.ground_offset, lowest[b], float(dts[b]), settings.ground_halflife)
        airborne = max(0.0, lowest[b] + offset)
        raw_yaw = raw[b] if finite[b] else st.facing_yaw + st.facing_zero
        samples, zero = st.facing_samples, st.facing_zero
        if settings.calibrate_facing and not st.calibrated:
            samples = (*samples, raw_yaw)
            zero = float(np.median(samples))
            if calibrated[b]:
                samples = ()
        yaw = float((raw_yaw - zero + math.pi) % (2 * math.pi) - math.pi)
        # the two frozen dataclasses by filling their instance dicts (every field; neither has a
        # __post_init__): the objects their constructors would build, without __init__'s frozen
        # setattr per field (~4 us a frame)
        pose = object.__new__(RetargetOutput)
        pose.__dict__.update(rotations=local[b], root_position=root[b], global_rotations=g_rot[b],
                             positions=g_pos[b], facing_yaw=yaw, segment_ok=ok[b], ratio=ratio[b],
                             calibrated=calibrated[b], airborne=airborne)
        state = object.__new__(RetargetState)
        state.__dict__.update(calib=calib[b], calib_time=calib_time[b], ratio=ratio[b], P0=P0[b],
                              calibrated=calibrated[b], x_prev=x_prev[b], dx_prev=dx_prev[b], last_local=local[b],
                              ground_offset=offset, facing_yaw=yaw, C=Cs[b], facing_samples=samples,
                              facing_zero=zero)
        out.append((pose, state))
    return out
