"""GroundSystem: grounded puppetry: the puppet's feet that the user has on the ground held where
they landed, by the foot lock and two-bone IK walking uses (systems.footlock), before the splice
takes the puppet's legs.

Reads: Puppet, Contact (the user's feet on the ground), Character, Skeleton.  Writes: Grounding.

The puppet carries whatever the sensor does to the user's standing feet (a Kinect v1's ankles
jitter by 1.7-8.3 cm/s median, 5-29 cm/s at the 95th percentile, on the Kinder-Gator
recordings): a standing avatar that shuffles. Here a foot the ContactSystem has down (computed
from the raw puppet upstream: recognition never sees the grounding) locks where it is shown as
it lands, in the puppet's own space (the character space LocomotionSystem places in the level,
so in puppetry the world); its leg is solved onto it, its height following the puppet's (the
heel still rises). A foot the user lifts is released into a chase: it moves with the puppet's
foot and closes the offset it held no faster than keeps its own step within the puppet foot's
step (`footlock.chase_step`), so it never outruns the user's foot and gets there without a pop.
A foot held down whose leg cannot reach it (the hips rose from a foot the contacts still hold)
is raised to where the leg reaches rather than slid; a held foot is never dragged after a
wandering puppet foot (the user's is where it landed; the chase begins when it lifts).

First (settings.forward_knees), a knee the sensor puts behind its hip-ankle line is mirrored to the
front, the foot kept (`forward_knees`): the splice's fades blend these legs with the mocap's, whose
knees bend forward, and the lock's IK must not meet a blend that passes straight.

The root, the upper body and every other joint are the puppet's exactly: only the hips', knees'
and feet's local rotations change (the feet keep their world rotations). The splice blends the
grounded puppet's legs (Grounding.rotations) wherever it blends the puppet's; FootLockSystem then
locks the mocap's stance feet as before. Runs on fresh puppet poses only (the sensor's rate).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import esper
import numpy as np

from components.character import Character
from components.contact import Contact
from components.puppet import Grounding, Puppet
from components.skeleton import Skeleton
from game.motion import kernels, quat
from systems.footlock import BOTH_FEET, NO_FEET, FootLockSystem

if TYPE_CHECKING:
    from game.config import FootLockSettings


class GroundSystem(FootLockSystem):
    stage = "ground"

    def __init__(self, settings: FootLockSettings | None = None) -> None:
        super().__init__(settings)
        self._joints: dict[int, tuple] = {}       # _solved's cache

    def process(self, dt: float) -> None:
        s = self.settings
        groups: dict[int, list] = {}
        for ent, (puppet, ground, skel) in esper.get_components(Puppet, Grounding, Skeleton):
            if not (s.enabled and s.grounded):
                ground.rotations = None
                continue
            if puppet.updated or ground.rotations is None:
                groups.setdefault(id(skel), []).append((ent, puppet, ground, skel))
        for rows in groups.values():          # characters sharing a skeleton: one lock update
            self._ground(rows, dt)

    def _ground(self, rows: list, dt: float) -> None:
        skel = rows[0][3]
        if len(rows) == 1:            # one character: its arrays with a batch axis (the kernel copies them)
            g_rot, g_pos = rows[0][1].global_rotations[None], rows[0][1].positions[None]
        else:
            g_rot = np.array([p.global_rotations for _, p, _, _ in rows], dtype=float)
            g_pos = np.array([p.positions for _, p, _, _ in rows], dtype=float)
        chars = [esper.component_for_entity(ent, Character) for ent, _, _, _ in rows]
        if self.settings.forward_knees:          # (characters sharing a skeleton share its leg joints)
            legs = self._solved(chars[0])
            g_rot, g_pos = forward_knees(g_rot, g_pos, legs[0:2], legs[2:4], legs[4:6])
        out = [(g_rot[k], g_pos[k]) for k in range(len(rows))]
        locking = []
        for k, ((ent, _, ground, _), char) in enumerate(zip(rows, chars, strict=True)):
            contact = esper.try_component(ent, Contact)
            down = np.array(contact.in_contact, dtype=bool) if contact is not None else np.zeros(2, dtype=bool)
            locking.append((k, ground.lock, char, down))
        n = len(locking)
        # no sole lifted onto the floor here: the puppet already stands on it (RetargetSystem), and the
        # final pose's ground contact is FootLockSystem's
        # its chase closes at the full share: the puppet's own feet, which no fade's joints are held to
        # (FootLockSettings.chase_share is for the shown legs after a fade)
        self.lock_feet(locking, skel, g_rot, g_pos, out, dt, [NO_FEET] * n, [BOTH_FEET] * n, [0.0] * n, 1.0,
                       ground=False)
        parents = np.asarray(skel.parents, dtype=np.int64)
        for (_, puppet, ground, _), char, (rot, pos) in zip(rows, chars, out, strict=True):
            ground.rotations = grounded_locals(puppet.rotations, rot, parents, self._solved(char))
            ground.positions = pos

    def _solved(self, char: Character) -> np.ndarray:
        """The joints the leg IK solves (hips, knees, feet), once per character."""
        key = id(char)
        hit = self._joints.get(key)
        if hit is None or hit[0] is not char:
            hit = self._joints[key] = (char, np.concatenate([char.hips, char.knees, char.feet]).astype(np.int64))
        return hit[1]


def forward_knees(g_rot: np.ndarray, g_pos: np.ndarray, hips: np.ndarray, knees: np.ndarray,
                  feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pure: (g_rot, g_pos) (..., J, 4), (..., J, 3) world pose with every knee bent backward
    (hyperextended) mirrored across its hip-ankle line to the front: hips (2,), knees (2,), feet (2,)
    joints; the hip and knee world rotations turned in the leg's own plane, the knee re-placed, the
    foot joint (and everything under it) where it was, its world rotation kept. A knee already bent
    forward is left bit for bit. New arrays.

    Why: the sensor's knee joints scatter either side of the hip-ankle line (Kinect v1: 38% of the
    Kinder-Gator legs' frames more than 5 degrees back), so the puppet stands with knees bent
    backward. A fade blends such a knee with the mocap's forward one; where the blend passes
    straight while a held foot needs the knee bent, the foot lock's IK, which bends in the animated
    leg's plane, jumped from one side to the other in one tick (p604_52's fade out: 23 degrees,
    1.9x the walk's 99th percentile knee speed). Mirroring is continuous (a straight knee is its
    own mirror), keeps the feet, and leaves a knee only one way to bend: forward, about its hip's
    kernels.KNEE_HINGE (every bent knee the clips walk with turns that way).
    One compiled call where numba is installed (kernels.forward_knees); `forward_knees_numpy` is
    its reference."""
    if kernels.AVAILABLE:
        g_rot = np.array(g_rot, dtype=float, order="C")
        g_pos = np.array(g_pos, dtype=float, order="C")
        kernels.forward_knees(g_rot.reshape(-1, *g_rot.shape[-2:]), g_pos.reshape(-1, *g_pos.shape[-2:]),
                              *(np.asarray(x, dtype=np.int64) for x in (hips, knees, feet)))
        return g_rot, g_pos
    return forward_knees_numpy(g_rot, g_pos, hips, knees, feet)


def forward_knees_numpy(g_rot: np.ndarray, g_pos: np.ndarray, hips: np.ndarray, knees: np.ndarray,
                        feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`forward_knees` in NumPy (the kernel's reference)."""
    g_rot, g_pos = np.array(g_rot, dtype=float), np.array(g_pos, dtype=float)
    a, b, c = g_pos[..., hips, :], g_pos[..., knees, :], g_pos[..., feet, :]
    hinge = quat.rotate(g_rot[..., hips, :], kernels.KNEE_HINGE)
    back = np.sum(quat.cross(a - b, c - b) * hinge, axis=-1) < 0.0
    if not back.any():
        return g_rot, g_pos
    u = c - a
    u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-12)
    mirrored = 2.0 * (a + np.sum((b - a) * u, axis=-1, keepdims=True) * u) - b
    turn_hip = quat.between(b - a, mirrored - a)
    turn_knee = quat.between(quat.rotate(turn_hip, c - b), c - mirrored)
    hip_rot = quat.normalize(quat.mul(turn_hip, g_rot[..., hips, :]))
    knee_rot = quat.normalize(quat.mul(turn_knee, quat.mul(turn_hip, g_rot[..., knees, :])))
    g_rot[..., hips, :] = np.where(back[..., None], hip_rot, g_rot[..., hips, :])
    g_rot[..., knees, :] = np.where(back[..., None], knee_rot, g_rot[..., knees, :])
    g_pos[..., knees, :] = np.where(back[..., None], mirrored, b)
    return g_rot, g_pos


def grounded_locals(rotations: np.ndarray, g_rot: np.ndarray, parents: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(J, 4) the puppet's local rotations with those of `joints` (the legs the IK solved) taken
    from the solved world rotations `g_rot` (J, 4); every other joint's local kept bit for bit.
    One compiled call where numba is installed (kernels.local_rows)."""
    if kernels.AVAILABLE:
        return kernels.local_rows(np.asarray(rotations, dtype=float), np.ascontiguousarray(g_rot, dtype=float),
                                  np.asarray(parents, dtype=np.int64), np.asarray(joints, dtype=np.int64))
    return grounded_locals_numpy(rotations, g_rot, parents, joints)


def grounded_locals_numpy(rotations: np.ndarray, g_rot: np.ndarray, parents: np.ndarray,
                          joints: np.ndarray) -> np.ndarray:
    """`grounded_locals` in NumPy (the kernel's reference)."""
    out = np.array(rotations, dtype=float)
    j = np.asarray(joints, dtype=int)
    out[j] = quat.inv_mul(g_rot[np.asarray(parents)[j]], g_rot[j])
    return out
