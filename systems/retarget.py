"""RetargetSystem: turns each fresh sensor frame into the puppet pose (paper §3.1).

Reads: SensorInput, Retargeting.  Writes: Puppet (and whether the frame's leg labels are
swapped: contact.legs_crossed, on the sensor skeleton), Retargeting.state.
Works only on fresh frames (sensor rate); between them the puppet keeps its last pose and
`Puppet.updated` is False, so the contact and gesture systems also run at the sensor's rate.
The characters with a fresh frame are retargeted together, one batched call per plan and
settings (game.motion.retarget.retarget_frames), so many characters cost far less than one each.
"""

from __future__ import annotations

import esper

from components.puppet import Puppet, Retargeting
from components.sensor import SensorInput
from game.motion import contact as ct
from game.motion import retarget as rt
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.clock import Clock


class RetargetSystem(esper.Processor):
    stage = "retarget"

    def __init__(self, clock: Clock) -> None:
        self.clock = clock

    def process(self, dt: float) -> None:
        rows = []
        for _ent, (inp, rtg, puppet) in esper.get_components(SensorInput, Retargeting, Puppet):
            puppet.updated = False
            if inp.fresh:
                rows.append((inp, rtg, puppet))
        if len(rows) > 1:
            groups: dict[tuple, list] = {}
            for row in rows:
                groups.setdefault((id(row[1].plan), row[1].settings), []).append(row)
            batches = list(groups.values())
        else:                               # (no character or one: nothing to group, no settings to hash)
            batches = [rows] if rows else []
        t = self.clock.t
        for batch in batches:
            plan, settings = batch[0][1].plan, batch[0][1].settings
            frames = [inp.frame for inp, _, _ in batch]
            results = rt.retarget_frames(plan, settings, [rtg.state for _, rtg, _ in batch],
                                         [f.positions for f in frames], [f.confidence for f in frames],
                                         [f.orientations for f in frames], [inp.dt or dt for inp, _, _ in batch])
            for (inp, rtg, puppet), (out, state) in zip(batch, results, strict=True):
                rtg.state = state
                puppet.rotations = out.rotations
                puppet.root_position = out.root_position
                puppet.global_rotations = out.global_rotations
                puppet.positions = out.positions
                puppet.facing_yaw = out.facing_yaw
                puppet.airborne = out.airborne
                puppet.segment_ok = out.segment_ok
                puppet.ratio = out.ratio
                puppet.legs_crossed = ct.legs_crossed(inp.frame.positions)
                puppet.t = t
                puppet.updated = True
