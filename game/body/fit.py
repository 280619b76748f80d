"""Fitting the body's rig to a character's skeleton, so the skinned joints land on its joints.

`fit_body(asset, character)` returns a `FittedBody`: the rest mesh reshaped to the skeleton's
bone lengths (baked once per character, then skinned every frame as usual) and, for every rig
bone, which skeleton joint turns it. Why the mesh is fitted to the skeleton rather than the
other way round: the character's skeleton is what the clips, the splice, the IK and every
metric of the project are defined on; the mesh is only drawn.

The mapping comes from the character's JointMap (game.motion.retarget): each solved segment
names a skeleton joint and its kind, and each kind has one rig bone (`ROLE_BONES`). Rules for
the rest of the rig (its bones with no skeleton joint of their own), each following the nearest
mapped bone above it rigidly:
- spine_01, spine_02 (and Root) follow the pelvis: the skeleton bends its back at one joint (the
  chest), so the mesh bends there too; the weights blend it over the waist.
- the clavicles follow the chest (spine_03): the skeleton's shoulders hang from its chest.
- head follows neck_01; hands and fingers follow the forearm (no wrist joint: the DeepMimic
  humanoid's wrist is fixed), the fingers keep MakeHuman's relaxed rest curl; the toes (ball)
  follow the foot.

Fitting, bone by bone (rest pose, metres):
- the whole mesh is first scaled by `scale` = the skeleton's leg length (hip to sole) over the
  mesh's, so girths keep a person's proportions;
- limb bones (thighs, calves, upper arms, forearms) keep the mesh's A-pose directions and take
  the skeleton's lengths: the mesh is stretched along each bone only;
- joints that hang from the pelvis and the chest (hips; chest; shoulders) are put at the
  skeleton's rest offsets from them (the pelvis and chest of both stand upright facing +Z), the
  clavicles turned and stretched to reach the skeleton's shoulders;
- the foot is squashed vertically about the ankle so its sole lies the character's sole height
  below the ankle (5.5 cm for the default; MakeHuman's ankle stands 7 cm up);
- the neck keeps the mesh's own height above the shoulders (scaled). The skeleton's neck joint sits
  2 cm *below* its shoulders (a human's shoulder joints are ~9 cm below the base of the neck,
  C7): a mesh fitted onto it has no neck and its shoulders by its ears (the capsule figure's
  shrug). So the mesh's neck pivots at its own base, as high above the fitted shoulders as the
  mesh's, turned by the skeleton's neck joint: it stands `neck_offset` from the skeleton's neck
  joint (12 cm for the default humanoid); every other joint lands.

Each frame (game.body.skinning.bone_matrices) a mapped bone is turned by its joint's global
rotation times `align`, the rotation taking the bone's rest direction in the mesh onto the
skeleton's rest direction of that joint's segment (for the limbs; identity for the pelvis,
chest, neck and feet, whose rest frames agree: upright, facing +Z, soles flat), so its
direction meets the pose's bone direction and its twist is the pose's joint frame; it is placed
where its parent bone carries its head (forward kinematics on the fitted rig).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from game.body.build import vertex_normals
from game.motion import quat

if TYPE_CHECKING:
    from game.body.asset import BodyAsset

# segment kind (game.motion.retarget.Segment.kind) + sensor joint -> the rig bone it turns
TORSO_BONES = {"pelvis": "pelvis", "chest": "spine_03", "head": "neck_01"}
LIMB_BONES = {("upper", "hip"): "thigh", ("lower", "knee"): "calf", ("foot", "knee"): "foot",
              ("upper", "shoulder"): "upperarm", ("lower", "elbow"): "lowerarm"}
LIMBS = ("thigh", "calf", "upperarm", "lowerarm")   # aligned by direction (the rest, by frame)
# the rig bones whose heads are the joints the metric checks (skeleton joint = that bone's head),
# and, beside each, the rig bone on the other side of that joint (its ring of vertices)
RING_PAIRS = {"thigh": "pelvis", "calf": "thigh", "foot": "calf", "upperarm": "clavicle",
              "lowerarm": "upperarm", "hand": "lowerarm", "spine_03": "spine_02"}
# clothing, for a figure that reads as a person at a distance (`clothing`)
COLOURS = {"shirt": (0.20, 0.42, 0.70), "trousers": (0.22, 0.23, 0.28), "shoes": (0.12, 0.11, 0.10),
           "skin": (0.87, 0.68, 0.55), "hair": (0.23, 0.16, 0.11)}
SOLE_BAND = 0.028      # m: a shoe's sole, drawn in the contact colour (vertices this close to the floor at rest)
SHOE_TOP = 0.085       # m: the shoes reach this high at rest (MakeHuman's ankle stands 7 cm up)
WAIST = 0.09           # m above the pelvis bone's head: where the trousers end and the shirt begins


def _bone_kind(name: str) -> str:
    """'thigh_l' -> 'thigh', 'index_02_r' -> 'index', 'spine_03' -> 'spine_03'."""
    if name.startswith("spine_") or name.startswith("neck_"):
        return name
    return name.split("_")[0]


def _side(name: str) -> int:
    return {"l": 0, "r": 1}.get(name.rsplit("_", 1)[-1], -1)


@dataclass(frozen=True, eq=False)
class FittedBody:
    """A body fitted to one skeleton (module docstring). V vertices, B rig bones.

    positions, normals (V, 3) float32: the fitted rest mesh;  faces (T, 3);  joints, weights (V, 4)
    clothing (V, 5) float32: the clothes' fields (`clothing`);  sole (V,) int8: 0 left sole,
    1 right sole, -1 neither (where `ground_feet` finds the soles)
    bone_names (B,);  driver (B,): the mapped rig bone whose transform each bone shares (itself
    if mapped);  order: the mapped bones, parents first;  joint (B,): the skeleton joint turning
    each mapped bone (-1 otherwise);  parent (B,): each mapped bone's mapped parent (-1: the root)
    head, tail (B, 3): the fitted rest ends of each mapped bone (tail: where its segment ends);
    align (B, 4): its rest alignment
    rings: {bone: (skeleton point, (R,) vertices, (R,) weights, other bone, (3,) rest offset)}:
    each checked joint's ring (`_rings`) and how far its centre sits from the joint at rest;
    sections: {bone: ((S,) vertices, upper bone, lower bone)}: the knees' and elbows' limbs
    scale: the leg-length scale;  neck_offset: m the mesh's neck base stands above the skeleton's
    n_joints: the skeleton's joint count;  feet: the rig's (left, right) foot bones
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    clothing: np.ndarray
    sole: np.ndarray
    bone_names: tuple[str, ...]
    driver: np.ndarray
    order: np.ndarray
    joint: np.ndarray
    parent: np.ndarray
    head: np.ndarray
    tail: np.ndarray
    align: np.ndarray
    rings: dict
    sections: dict
    scale: float
    neck_offset: float
    n_joints: int
    feet: tuple[int, int]


def _map_bones(asset: BodyAsset, skeleton, jmap) -> dict[int, tuple[int, str]]:
    """{rig bone: (skeleton joint, rest_to)} for every segment of the joint map."""
    out: dict[int, tuple[int, str]] = {}
    for seg in jmap.segments:
        if seg.kind in TORSO_BONES:
            bone = TORSO_BONES[seg.kind]
        else:
            side, _, part = seg.sensor[0].partition("_")
            bone = f"{LIMB_BONES[(seg.kind, part)]}_{side[0]}"
        out[asset.bone(bone)] = (skeleton.index(seg.joint), seg.rest_to)
    return out


def _rest_point(skeleton, rest: np.ndarray, name: str) -> np.ndarray | None:
    """Rest position of a joint or of "end:<joint>" (that joint's first end site)."""
    if name.startswith("end:"):
        j = skeleton.index(name[4:])
        ends = np.flatnonzero(skeleton.end_parents == j)
        return rest[j] + skeleton.end_offsets[ends[0]] if len(ends) else None
    return rest[skeleton.index(name)]


def segment_affine(a: np.ndarray, b: np.ndarray, a2: np.ndarray, b2: np.ndarray, girth: float) -> np.ndarray:
    """(3, 4) affine taking the segment a -> b onto a2 -> b2: turned by the shortest rotation,
    stretched along it to the new length, scaled by `girth` across it."""
    u, u2 = b - a, b2 - a2
    length, length2 = np.linalg.norm(u), np.linalg.norm(u2)
    u = u / length
    stretch = girth * np.eye(3) + (length2 / length - girth) * np.outer(u, u)
    m = quat.to_matrix(quat.between(u, u2 / length2)) @ stretch
    return np.concatenate([m, (a2 - m @ a)[:, None]], axis=1)


def _uniform(a: np.ndarray, a2: np.ndarray, m: np.ndarray) -> np.ndarray:
    return np.concatenate([m, (a2 - m @ a)[:, None]], axis=1)


@dataclass(frozen=True, eq=False)
class BodyRig:
    """What fitting needs of a character (a game.character.CharacterSpec has the same fields)."""

    skeleton: object
    joint_map: object
    sole_height: np.ndarray


def joint_map_for(skeleton):
    """The shipped joint map whose joints the skeleton has (the default humanoid's, the Bandai
    skeleton's), or None."""
    from game.motion import retarget as rt

    for jmap in (rt.deepmimic_map(), rt.bandai_map()):
        wanted = {s.joint for s in jmap.segments}
        wanted |= {s.rest_to for s in jmap.segments if not s.rest_to.startswith("end:")}
        if wanted <= set(skeleton.names):
            return jmap
    return None


FINGERS = ("thumb", "index", "middle", "ring", "pinky")


class _Fit:
    """The steps of `fit_body`, sharing the rig, the skeleton and the mapping between them."""

    def __init__(self, asset: BodyAsset, character) -> None:
        self.asset, self.sk = asset, character.skeleton
        self.names = asset.bone_names
        self.kind = [_bone_kind(n) for n in self.names]
        self.b = {n: i for i, n in enumerate(self.names)}
        self.heads = asset.bone_heads.astype(float)
        self.rest = self.sk.rest_positions()
        self.mapped = _map_bones(asset, self.sk, character.joint_map)
        self.sole = np.broadcast_to(np.asarray(character.sole_height, dtype=float), (2,))
        self.pelvis = self.b["pelvis"]

    def leg_scale(self) -> float:
        """The skeleton's hip -> knee -> ankle -> sole over the mesh's, both legs' mean."""
        heads, rest, ratios = self.heads, self.rest, []
        for k, side in enumerate(("l", "r")):
            th, ca, fo = (self.b[f"{part}_{side}"] for part in ("thigh", "calf", "foot"))
            mesh = np.linalg.norm(heads[ca] - heads[th]) + np.linalg.norm(heads[fo] - heads[ca]) + heads[fo, 1]
            j = [self.mapped[i][0] for i in (th, ca, fo)]
            skel = np.linalg.norm(rest[j[1]] - rest[j[0]]) + np.linalg.norm(rest[j[2]] - rest[j[1]]) + self.sole[k]
            ratios.append(skel / mesh)
        return float(np.mean(ratios))

    def hierarchy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[int, list[int]]]:
        """driver (each bone shares the transform of the nearest mapped bone above it; the pelvis's
        for those above the pelvis: Root), the mapped bones parents first, their mapped parents, children."""
        parents, n = self.asset.bone_parents, len(self.names)
        driver = np.full(n, -1)
        for i in range(n):
            if i in self.mapped:
                driver[i] = i
            elif parents[i] >= 0 and driver[parents[i]] >= 0:
                driver[i] = driver[parents[i]]
        driver[driver < 0] = self.pelvis
        order = np.array(sorted(self.mapped), dtype=int)          # rig order: parents before children
        mparent = np.full(n, -1)
        children: dict[int, list[int]] = {}
        for i in order:
            if i != self.pelvis:
                mparent[i] = driver[parents[i]]
                children.setdefault(int(mparent[i]), []).append(int(i))
        return driver, order, mparent, children

    def tip(self, i: int, children: dict[int, list[int]]) -> int:
        """The rig bone whose head ends limb bone i's segment: its mapped child, or the hand."""
        kids = children.get(int(i), [])
        return kids[0] if kids else self.b[f"hand_{self.names[i][-1]}"]

    def heads_and_align(self, order, mparent, children, scale: float) -> tuple[np.ndarray, np.ndarray]:
        """The mapped bones' fitted rest heads and their rest alignments (module docstring)."""
        n, heads, rest = len(self.names), self.heads, self.rest
        head = np.zeros((n, 3))
        align = np.tile(quat.identity(()), (n, 1))
        head[self.pelvis] = heads[self.pelvis]
        for i in order:
            j, rest_to = self.mapped[i]
            if self.kind[i] in LIMBS:
                target = _rest_point(self.sk, rest, rest_to)
                align[i] = quat.between(heads[self.tip(i, children)] - heads[i], target - rest[j])
            if i == self.pelvis:
                continue
            p = int(mparent[i])
            if self.kind[i] == "neck_01":
                # the mesh's own neck above the fitted shoulders (module docstring)
                arms = [self.b["upperarm_l"], self.b["upperarm_r"]]
                head[i] = head[arms].mean(axis=0) + scale * (heads[i] - heads[arms].mean(axis=0))
            else:
                head[i] = head[p] + quat.inv_rotate(align[p], rest[j] - rest[self.mapped[p][0]])
        return head, align

    def affines(self, order, driver, children, head, scale: float) -> tuple[np.ndarray, np.ndarray, dict]:
        """(B, 3, 4) fitting affines (original rest -> fitted rest), the mapped bones' fitted
        tails, and the fitted wrists {hand bone: point}."""
        heads, names, kind, b = self.heads, self.names, self.kind, self.b
        affine = np.zeros((len(names), 3, 4))
        tail = head.copy()
        wrists: dict[int, np.ndarray] = {}
        for i in order:
            if children.get(int(i)):
                tail[i] = head[children[int(i)][0]]
            if kind[i] in LIMBS:
                tip_b = self.tip(i, children)
                j, rest_to = self.mapped[i]
                length = np.linalg.norm(_rest_point(self.sk, self.rest, rest_to) - self.rest[j])
                d = heads[tip_b] - heads[i]
                tail[i] = head[i] + length * d / np.linalg.norm(d)
                if kind[tip_b] == "hand":
                    wrists[tip_b] = tail[i]
                affine[i] = segment_affine(heads[i], heads[tip_b], head[i], tail[i], scale)
            elif kind[i] == "foot":
                squash = np.diag([scale, self.sole[0 if names[i].endswith("_l") else 1] / heads[i, 1], scale])
                affine[i] = _uniform(heads[i], head[i], squash)
            else:
                affine[i] = _uniform(heads[i], head[i], scale * np.eye(3))
        chest = b["spine_03"]
        for i in range(len(names)):
            k = kind[i]
            if i in self.mapped or k in FINGERS:
                continue
            if k == "clavicle":
                start = affine[chest] @ np.append(heads[i], 1.0)
                affine[i] = segment_affine(heads[i], heads[b[f"upperarm_{names[i][-1]}"]], start,
                                           head[b[f"upperarm_{names[i][-1]}"]], scale)
            elif k in ("spine_01", "spine_02"):
                # between the pelvis and the chest: the pelvis's scale, moved up by the share of
                # the chest's fitted displacement its height carries
                lift = head[chest] - affine[self.pelvis] @ np.append(heads[chest], 1.0)
                share = (heads[i, 1] - heads[self.pelvis, 1]) / (heads[chest, 1] - heads[self.pelvis, 1])
                affine[i] = affine[self.pelvis].copy()
                affine[i][:, 3] += share * lift
            elif k == "hand":
                affine[i] = _uniform(heads[i], wrists[i], scale * np.eye(3))
            else:
                affine[i] = affine[driver[i]]
        for i in range(len(names)):                             # fingers ride on their hand
            if kind[i] in FINGERS:
                affine[i] = affine[b[f"hand_{names[i][-1]}"]]
        return affine, tail, wrists

    def soles(self, dense: np.ndarray) -> np.ndarray:
        b = self.b
        mask = np.full(len(self.asset), -1, dtype=np.int8)
        band = self.asset.positions[:, 1] < SOLE_BAND              # the asset's rest pose stands on y = 0
        for side, s in enumerate(("l", "r")):
            mask[band & (dense[:, [b[f"foot_{s}"], b[f"ball_{s}"]]].sum(axis=1) > 0.5)] = side
        return mask


def fit_body(asset: BodyAsset, character) -> FittedBody:
    """The body fitted to a character: a CharacterSpec (game.character) or a BodyRig (its
    skeleton, joint map, sole height)."""
    f = _Fit(asset, character)
    scale = f.leg_scale()
    driver, order, mparent, children = f.hierarchy()
    head, align = f.heads_and_align(order, mparent, children, scale)
    neck = f.b["neck_01"]
    p = int(mparent[neck])
    offset = f.rest[f.mapped[neck][0]] - f.rest[f.mapped[p][0]]
    neck_offset = float(np.linalg.norm(head[neck] - head[p] - quat.inv_rotate(align[p], offset)))
    affine, tail, wrists = f.affines(order, driver, children, head, scale)
    dense = asset.dense_weights()
    fitted = np.einsum("vb,bij,vj->vi", dense, affine, np.c_[asset.positions.astype(float), np.ones(len(asset))])
    rings, sections = _rings(asset, f.sk, f.mapped, dense, f.b, f.kind)
    for name, (point, ring, w, other) in list(rings.items()):
        i = f.b[name]
        centre = (fitted[ring] * w[:, None]).sum(axis=0) / w.sum()
        rings[name] = (point, ring, w, other, centre - (head[i] if i in f.mapped else wrists[i]))
    joint = np.array([f.mapped[i][0] if i in f.mapped else -1 for i in range(len(f.names))])
    return FittedBody(fitted.astype(np.float32), vertex_normals(fitted, asset.faces).astype(np.float32), asset.faces,
                      asset.joints, asset.weights, clothing(asset, dense, f.kind), f.soles(dense),
                      f.names, driver, order, joint, mparent, head, tail, align, rings, sections, scale, neck_offset,
                      len(f.sk), (f.b["foot_l"], f.b["foot_r"]))


CLOTHING = ("shirt", "trousers", "shoes", "skin", "hair")     # the order of the shader's colours


def clothing(asset: BodyAsset, dense: np.ndarray, kind: list[str]) -> np.ndarray:
    """(V, 5) float32 signed fields whose zero lines are the clothes' edges: trousers (> 0 below
    a straight waist, off the arms), shoes (> 0 below SHOE_TOP on the feet), skin (> 0 on the
    forearms, hands, neck and head), hair (> 0 on the crown and the back of the head), sole
    (> 0 on a shoe's sole). Fields rather than colours: the shader interpolates them and picks
    each pixel's colour (game.render.shaders.SKIN_FRAGMENT), so an edge runs straight through
    the decimated mesh's large triangles instead of zigzagging along them. From the rest pose
    (standing on y = 0) and the weights (what is an arm, a hand, the head, a foot); `colours`
    evaluates them per vertex."""
    p = asset.positions.astype(float)

    def share(*kinds: str) -> np.ndarray:
        return dense[:, [i for i, k in enumerate(kind) if k in kinds]].sum(axis=1)

    arm = share("upperarm", "lowerarm", "hand", *FINGERS)
    bare = np.maximum(share("lowerarm", "hand", *FINGERS), share("head", "neck_01")) - 0.5
    head = share("head", "neck_01") - 0.5
    feet = share("foot", "ball")
    waist = asset.bone_heads[asset.bone("pelvis"), 1] + WAIST
    top = p[head > 0, 1].max()
    centre_z = asset.bone_heads[asset.bone("head"), 2]
    trousers = np.minimum(waist - p[:, 1], 0.5 - arm)
    shoes = np.minimum(SHOE_TOP - p[:, 1], feet - 0.3)
    crown = np.maximum(p[:, 1] - (top - 0.075), np.minimum(p[:, 1] - (top - 0.19), (centre_z - 0.02) - p[:, 2]))
    hair = np.minimum(head, crown)
    sole = np.minimum(SOLE_BAND - p[:, 1], feet - 0.5)
    return np.stack([trousers, shoes, bare, hair, sole], axis=1).astype(np.float32)


def colours(fields: np.ndarray) -> np.ndarray:
    """(V,) index into CLOTHING of each vertex's colour (the shader's rule, per vertex)."""
    out = np.zeros(len(fields), dtype=int)
    for index, k in ((1, 0), (2, 1), (3, 2), (4, 3)):      # trousers, shoes, skin, hair: later ones win
        out[fields[:, k] > 0] = index
    return out


def _rings(asset: BodyAsset, sk, mapped: dict, dense: np.ndarray, b: dict, kind: list) -> tuple[dict, dict]:
    """Each checked joint's ring, and the knee and elbow sections.

    A ring: the vertices both bones of the joint hold (the smaller of the two weights >= 0.2,
    together >= 0.8), each weighted by that smaller weight: {child bone: (skeleton point,
    vertices, weights, the other bone)}; the point numbers joints then end sites (the wrists are
    the forearms' end sites). The neck has none: its offset is by design (module docstring).
    A section: the limb's vertices (the two bones' weights >= 0.9 together) for slicing at the
    knee or elbow: {child bone: (vertices, upper bone, lower bone)}.
    """
    rings = {}
    for i, name in enumerate(asset.bone_names):
        k = kind[i]
        if k not in RING_PAIRS:
            continue
        other = b[RING_PAIRS[k] + (name[-2:] if RING_PAIRS[k] not in ("pelvis", "spine_02") else "")]
        if k == "hand":
            end = mapped[b[f"lowerarm{name[-2:]}"]][1]            # the forearm's end: the wrist end site
            ends = np.flatnonzero(sk.end_parents == sk.index(end[4:])) if end.startswith("end:") else []
            if not len(ends):
                continue
            point = len(sk) + int(ends[0])
        elif i in mapped:
            point = mapped[i][0]
        else:
            continue
        share = np.minimum(dense[:, i], dense[:, other])
        ring = np.flatnonzero((share >= 0.2) & (dense[:, i] + dense[:, other] >= 0.8))
        rings[name] = (point, ring, share[ring], other)
    sections = {}
    for lower, upper in (("calf", "thigh"), ("lowerarm", "upperarm")):
        for side in ("_l", "_r"):
            lo, up = b[lower + side], b[upper + side]
            sections[lower + side] = (np.flatnonzero(dense[:, lo] + dense[:, up] >= 0.9), up, lo)
    return rings, sections
