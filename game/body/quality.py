"""How well the skinned body follows the pose it is drawn from (docs/rendering.md, "Quality").

Measured per frame, from the character's final pose, on the CPU skinning (game.body.skinning):

- joint centres: a joint's centre on the skinned mesh is the weighted mean of its ring (the
  vertices its two bones share, game.body.fit). MakeHuman's rings sit 2-5 cm off the joints'
  centres at rest (the knee's a little below it, the shoulder's on the deltoid), so each frame
  the ring's centre is compared with the skeleton's joint plus that rest offset turned by the
  joint's halfway rotation (between its two bones'): what is left is how far the mesh's joint
  is from the skeleton's (a bone-length misfit, a wrong twist, LBS's collapse), in cm;
- planted soles: the lowest vertex of each planted foot (shoe and toes), above the floor (y = 0), cm;
- sections: the area of the knee's and elbow's cross-section (the limb sliced through the joint
  across the bisector of its two bones) over its area at rest: the candy-wrapper check (a
  twisting limb's section collapses under LBS). A bend makes that slice an ellipse, larger than
  the rest section (a rigid limb mitred at the joint shows 1 / cos(bend / 2) of it), which
  hides part of LBS's loss on the inside of a deep bend; `section_ratio_rigid` is the stricter
  ratio against that mitred limb, reported beside it.
"""

from __future__ import annotations

import numpy as np

from game.body.skinning import bone_matrices, skin, skin_dq
from game.motion import quat

SKIN_KEYS = ("joint_error_cm_p95", "planted_sole_cm_min", "planted_sole_cm_max", "section_ratio_min",
             "section_ratio_rigid_min")
CHUNK = 128          # frames skinned at once (bounds the memory of the (frames, vertices) arrays)


def _cut(verts: np.ndarray, tris: np.ndarray, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(F,) area of the closed section of a surface (verts (F, V, 3), outward triangles (S, 3))
    by the planes through origin (F, 3) with unit normal (F, 3): each triangle the plane crosses
    adds its segment's signed area about the origin, the segment oriented by the face normal, so
    no loop needs to be traced."""
    a, b, c = (verts[:, tris[:, k]] for k in range(3))                   # (F, S, 3)
    d = np.stack([np.einsum("fsi,fi->fs", p - origin[:, None], normal) for p in (a, b, c)], axis=-1)
    pts = (a, b, c)
    cross = []
    for e0, e1 in ((0, 1), (1, 2), (2, 0)):
        d0, d1 = d[..., e0], d[..., e1]
        t = d0 / np.where(d0 == d1, 1.0, d0 - d1)
        hit = (d0 > 0) != (d1 > 0)
        cross.append((hit, pts[e0] + t[..., None] * (pts[e1] - pts[e0])))
    hits = np.stack([h for h, _ in cross], axis=-1)                      # (F, S, 3)
    pts_e = np.stack([p for _, p in cross], axis=-2)                     # (F, S, 3 edges, 3)
    two = hits.sum(-1) == 2
    first = np.argmax(hits, axis=-1)
    second = 2 - np.argmax(hits[..., ::-1], axis=-1)
    p1 = np.take_along_axis(pts_e, first[..., None, None], axis=-2)[..., 0, :]
    p2 = np.take_along_axis(pts_e, second[..., None, None], axis=-2)[..., 0, :]
    face = np.cross(b - a, c - a)
    along = np.cross(normal[:, None], face)                              # the loop's direction here
    sign = np.sign(np.einsum("fsi,fsi->fs", p2 - p1, along))
    area = 0.5 * np.einsum("fsi,fi->fs", np.cross(p1 - origin[:, None], p2 - origin[:, None]), normal)
    return np.sum(np.where(two, sign * area, 0.0), axis=-1)


def _near(tris: np.ndarray, keep: np.ndarray) -> np.ndarray:
    return tris[np.all(keep[tris], axis=1)]


class SkinProbe:
    """What the measures skin: only the vertices of the rings, the feet and the sections (a few
    hundred of the body's thousands), so a run's metrics cost a fraction of the run."""

    def __init__(self, body, feet: tuple[int, int], radius: float = 0.15) -> None:
        self.body = body
        weights = np.zeros((len(body.positions), len(body.bone_names)))
        np.add.at(weights, (np.arange(len(body.positions))[:, None], body.joints.astype(int)), body.weights)
        names = body.bone_names
        sole = [np.flatnonzero(weights[:, [names.index(f"foot{s}"), names.index(f"ball{s}")]].sum(1) > 0.5)
                for s in ("_l", "_r")]
        self.feet_joints = feet
        self.sections = {}
        section_verts = []
        for name, (limb, up, lo) in body.sections.items():
            joint_at = body.head[lo]
            near = np.zeros(len(body.positions), dtype=bool)
            near[limb] = np.linalg.norm(body.positions[limb] - joint_at, axis=1) < radius
            tris = _near(body.faces, near)
            self.sections[name] = (tris, up, lo)
            section_verts.append(np.unique(tris))
        ring_verts = [r[1] for r in body.rings.values()]
        self.vertices = np.unique(np.concatenate([*ring_verts, *sole, *section_verts]))
        local = np.full(len(body.positions), -1)
        local[self.vertices] = np.arange(len(self.vertices))
        self.local = local
        self.sole = [local[s] for s in sole]
        self.rest_area = {}
        rest = body.positions.astype(float)[None]
        for name, (tris, up, lo) in self.sections.items():
            o, n, cos = self._plane(up, lo)
            self.rest_area[name] = (float(_cut(rest, tris, o, n)[0]), float(np.sqrt((1.0 + cos[0]) / 2.0)))
        self.sections = {k: (local[t], up, lo) for k, (t, up, lo) in self.sections.items()}

    def _plane(self, up: int, lo: int, matrices: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3) origins and unit normals of the slicing planes at a joint (at rest if no
        matrices): through the joint, across the bisector of its two bones' directions."""
        body = self.body
        joint_at = body.head[lo]
        up_dir = joint_at - body.head[up]
        lo_dir = body.tail[lo] - joint_at
        up_dir, lo_dir = up_dir / np.linalg.norm(up_dir), lo_dir / np.linalg.norm(lo_dir)
        if matrices is None:
            n = up_dir + lo_dir
            return joint_at[None], (n / np.linalg.norm(n))[None], np.array([up_dir @ lo_dir])
        r_up, r_lo, t_lo = matrices[:, up, :, :3], matrices[:, lo, :, :3], matrices[:, lo, :, 3]
        o = np.einsum("fij,j->fi", r_lo, joint_at) + t_lo
        u, v = np.einsum("fij,j->fi", r_up, up_dir), np.einsum("fij,j->fi", r_lo, lo_dir)
        n = u + v
        return o, n / np.linalg.norm(n, axis=1, keepdims=True), np.einsum("fi,fi->f", u, v)

    def measure(self, rotations: np.ndarray, positions: np.ndarray, points: np.ndarray,
                planted: np.ndarray | None = None, *, dual_quaternion: bool = False) -> dict[str, np.ndarray]:
        """Per frame: {"joint_error_cm": (F, R), "sole_cm": (F, 2), "section_ratio": (F, S),
        "section_ratio_rigid": (F, S)} (rings, feet and sections in the body's order).

        rotations (F, J, 4), positions (F, J, 3): world joints; points (F, J + E, 3): joints then
        end sites (the rings' targets)."""
        out: dict[str, list] = {"joint_error_cm": [], "sole_cm": [], "section_ratio": [], "section_ratio_rigid": []}
        body = self.body
        rest = body.positions.astype(float)[self.vertices]
        joints, weights = body.joints[self.vertices].astype(int), body.weights[self.vertices].astype(float)
        for s in range(0, len(rotations), CHUNK):
            m = bone_matrices(body, rotations[s:s + CHUNK], positions[s:s + CHUNK],
                              None if planted is None else planted[s:s + CHUNK])
            v = (skin_dq if dual_quaternion else skin)(rest, joints, weights, m)
            errors = []
            for name, (point, ring, w, other, offset) in body.rings.items():
                i = body.bone_names.index(name)
                centre = np.einsum("frk,r->fk", v[:, self.local[ring]], w / w.sum())
                q = quat.slerp(quat.from_matrix(m[:, other, :, :3]), quat.from_matrix(m[:, i, :, :3]), 0.5)
                expected = points[s:s + CHUNK, point] + quat.rotate(q, offset)
                errors.append(100.0 * np.linalg.norm(centre - expected, axis=1))
            out["joint_error_cm"].append(np.stack(errors, axis=1))
            out["sole_cm"].append(100.0 * np.stack([v[:, idx, 1].min(axis=1) for idx in self.sole], axis=1))
            ratios, rigid = [], []
            for name, (tris, up, lo) in self.sections.items():
                o, n, cos = self._plane(up, lo, m)
                area, half_cos = self.rest_area[name]
                ratios.append(_cut(v, tris, o, n) / area)
                rigid.append(ratios[-1] * np.sqrt((1.0 + cos) / 2.0) / half_cos)
            out["section_ratio"].append(np.stack(ratios, axis=1))
            out["section_ratio_rigid"].append(np.stack(rigid, axis=1))
        return {k: np.concatenate(val) for k, val in out.items()}


def skin_metrics(trace, body=None, *, dual_quaternion: bool = False) -> dict[str, float | None]:
    """metrics.json's `skin` of a run (docs/scenarios.md): the 95th percentile of the joint-centre
    errors over every frame and checked joint, the lowest planted sole's height (min and max over
    the planted foot-frames) and the smallest knee/elbow section ratio. `body`: a FittedBody for
    the trace's skeleton (fitted from the default body asset and the trace's character if None)."""
    if body is None:
        body = fitted_for(trace)
    if body is None or not len(trace):
        return dict.fromkeys(SKIN_KEYS)
    points = np.concatenate([trace.positions, trace.end_sites], axis=1)
    probe = SkinProbe(body, tuple(trace.foot_joints))
    planted = planted_feet(trace)
    r = probe.measure(trace.rotations, trace.positions, points, planted, dual_quaternion=dual_quaternion)
    sole = r["sole_cm"][planted]
    return {"joint_error_cm_p95": float(np.percentile(r["joint_error_cm"], 95)),
            "planted_sole_cm_min": float(sole.min()) if len(sole) else None,
            "planted_sole_cm_max": float(sole.max()) if len(sole) else None,
            "section_ratio_min": float(r["section_ratio"].min()),
            "section_ratio_rigid_min": float(r["section_ratio_rigid"].min())}


def planted_feet(trace) -> np.ndarray:
    """(F, 2) bool: the feet planted on each frame: the mocap's contacts while the mocap drives the
    legs (splice weight > 0.5, where foot locking holds them), the user's (the puppet's supporting
    foot is put on the ground) otherwise; while an action plays over the legs (docs/actions.md),
    the shown feet that stand: soles under 5 cm that move slower than 0.5 m/s (SPEC §4's stance)."""
    from game.motion import metrics

    mocap = trace.weight > 0.5
    out = np.where(mocap[:, None], trace.mocap_contacts, trace.in_contact)
    acting = getattr(trace, "action_weight", None)
    if acting is not None and np.any(acting > 0.0):
        standing = (trace.feet[..., 1] < metrics.SKATE_HEIGHT) & \
            (metrics.horizontal_speed(trace.feet, trace.dt, metrics.SKATE_WINDOW) < metrics.SKATE_SPEED)
        out = np.where((acting > 0.0)[:, None], standing, out)
    return out


def fitted_for(trace, body: str = "default"):
    """The shipped body fitted to the trace's skeleton (with the shipped joint map it fits), or None."""
    from game.body import fitted_body, rig_for_skeleton

    return fitted_body(rig_for_skeleton(trace.skeleton, trace.sole_height), body)
