"""VmcOutSystem: streams one character to a VMC Marionette, one OSC bundle per tick (docs/vmc.md).

Reads: Skeleton, GlobalPose (the final pose), Locomotion (the root: ground point and heading),
Retargeting (its joint map, once, for the character's bone rig), SensorInput (tracked).
Writes: nothing in the world; a datagram per tick (game.vmc.sender.VmcSender, which never raises).
Runs in the "output" stage, after FootLockSystem, so it sends the pose the tick ended with.
One VMC stream carries one avatar: the system streams `entity`, or the first character.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import esper

from components.locomotion import Locomotion
from components.pose import GlobalPose
from components.puppet import Retargeting
from components.sensor import SensorInput
from components.skeleton import Skeleton
from game.vmc.bones import CharacterRig, character_rig
from game.vmc.sender import character_bundle

if TYPE_CHECKING:
    from game.clock import Clock
    from game.vmc.sender import VmcSender


class VmcOutSystem(esper.Processor):
    stage = "output"

    def __init__(self, sender: VmcSender, clock: Clock, entity: int | None = None) -> None:
        self.sender = sender
        self.clock = clock
        self.entity = entity
        self._rigs: dict[int, tuple[Skeleton, CharacterRig]] = {}

    def rig(self, skeleton: Skeleton, retargeting: Retargeting) -> CharacterRig:
        """The character's bone rig, made once per skeleton (the entry holds it: its id stays its own)."""
        hit = self._rigs.get(id(skeleton))
        if hit is None or hit[0] is not skeleton:
            hit = self._rigs[id(skeleton)] = (skeleton, character_rig(skeleton, retargeting.plan.jmap))
        return hit[1]

    def process(self, dt: float) -> None:  # noqa: ARG002 - the bundle carries the clock's time
        for ent, (skel, gpose, loc, rtg, inp) in esper.get_components(Skeleton, GlobalPose, Locomotion, Retargeting,
                                                                      SensorInput):
            if self.entity is not None and ent != self.entity:
                continue
            self.sender.send(character_bundle(self.rig(skel, rtg), gpose, loc, self.clock.t, inp.tracked))
            return
