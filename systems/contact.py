"""ContactSystem: foot contacts of the puppet, in the character domain (paper §3.2.1).

Reads: Puppet (with the sensor frame's legs_crossed), Character.  Writes: Contact.
Runs on fresh puppet poses only (the sensor's rate); on other ticks `landed` and `lifted` are
cleared and everything else keeps the last frame's values. A frame whose feet or knees are
crossed (the tracker swapped left and right) is held, not acted on. The per-frame maths is
game.motion.contact.contact_updates, one call for every character with a fresh pose.
"""

from __future__ import annotations

import esper
import numpy as np

from components.character import Character
from components.contact import Contact
from components.puppet import Puppet
from game.clock import Clock  # noqa: TC001 (constructor annotation)
from game.motion import contact as ct

NO_FEET = np.zeros(2, dtype=bool)


class ContactSystem(esper.Processor):
    stage = "contact"

    def __init__(self, clock: Clock, settings: ct.ContactSettings) -> None:
        self.clock = clock
        self.settings = settings
        self._legs: dict[int, np.ndarray] = {}

    def _leg_joints(self, char: Character) -> np.ndarray:
        """(6,) feet, hips, knees (left, right) of a character (static: built once per Character)."""
        key = id(char)
        if key not in self._legs:
            self._legs[key] = np.concatenate([char.feet, char.hips, char.knees]).astype(int)
        return self._legs[key]

    def process(self, dt: float) -> None:
        rows = []
        for _ent, (puppet, char, contact) in esper.get_components(Puppet, Character, Contact):
            if not puppet.updated:
                if contact.landed.any() or contact.lifted.any():
                    contact.landed, contact.lifted = NO_FEET.copy(), NO_FEET.copy()
                continue
            rows.append((puppet, char, contact))
        if not rows:
            return
        if len(rows) == 1:                      # one character: its arrays with a batch axis, no list copies
            p, c, _ = rows[0]
            legs = p.positions.take(self._leg_joints(c), axis=0).reshape(1, 3, 2, 3)   # (take: ~0.8 us less)
            pelvis = p.global_rotations[:1]
            height = (legs[0, 0, :, 1] - c.sole_height)[None]
        else:
            legs = np.array([p.positions[self._leg_joints(c)] for p, c, _ in rows]).reshape(len(rows), 3, 2, 3)
            pelvis = np.array([p.global_rotations[0] for p, _, _ in rows])
            height = legs[:, 0, :, 1] - np.array([c.sole_height for _, c, _ in rows])
        feet, hips, knees = legs[:, 0], legs[:, 1], legs[:, 2]
        knee, _ = ct.leg_cues(feet, hips, knees, pelvis)        # (crossing: on the sensor skeleton, below)
        steps = [p.t - k.t if k.prev_foot is not None else dt for p, _, k in rows]
        new = ct.contact_updates([k for _, _, k in rows], self.settings, feet, height, knee,
                                 [p.airborne for p, _, _ in rows], [p.t for p, _, _ in rows],
                                 [s if s > 0 else dt for s in steps], [not p.legs_crossed for p, _, _ in rows])
        for (_, _, contact), state in zip(rows, new, strict=True):
            vars(contact).update(vars(state))       # the component keeps its identity; every field replaced
