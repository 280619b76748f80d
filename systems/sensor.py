"""SensorSystem: pulls the newest frame from each character's source, without blocking.

Reads: SensorLink.  Writes: SensorInput.
A frame that is untracked, invalid or without a finite torso and hips is not acted on; the last
usable frame is kept, and `lost_for` says for how long the user has been gone. A usable frame whose
feet the tracker has labelled the other way round for a while (contact.feet_swapped) is passed on
with them exchanged back (SensorSettings.unswap_feet, unswap_after), and every usable frame turned
upright by the sensor's tilt, measured on the user's standing body over their first second
(SensorSettings.level, game.sensor.level).
"""

from __future__ import annotations

import dataclasses
import math

import esper

from components.sensor import SensorInput, SensorLink
from game.motion import contact as ct
from game.sensor import level as lv
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.config import SensorSettings
    from game.sensor.frame import SensorFrame
    from game.clock import Clock


def frame_dt(prev_timestamp: float | None, timestamp: float, fallback: float) -> float:
    """Time between two usable frames by the source's stamps, or `fallback` if the stamps are off
    (missing, repeated, backwards, or a gap of more than half a second)."""
    if prev_timestamp is None:
        return fallback
    d = timestamp - prev_timestamp
    return d if 1e-4 < d < 0.5 else fallback


def _unswapped(frame: SensorFrame) -> SensorFrame:
    """The frame with its feet's rows exchanged (contact.with_feet_swapped); the rest shared."""
    positions, confidence, orientations = ct.with_feet_swapped(frame.positions, frame.confidence,
                                                              frame.orientations)
    return dataclasses.replace(frame, positions=positions, confidence=confidence, orientations=orientations)


class SensorSystem(esper.Processor):
    stage = "sensor"

    def __init__(self, clock: Clock, settings: SensorSettings) -> None:
        self.clock = clock
        self.settings = settings

    def process(self, dt: float) -> None:
        t = self.clock.t
        for _ent, (link, inp) in esper.get_components(SensorLink, SensorInput):
            frame = link.source.poll(t)
            inp.fresh = False
            usable = None
            if frame is not None:
                inp.raw = frame
                usable = frame.usable
                if usable:
                    if self.settings.unswap_feet:
                        frame = self._unswap(inp, frame)
                    prev = inp.frame
                    if self.settings.level:
                        frame = self._level(inp, frame, prev)
                    inp.dt = frame_dt(None if prev is None else prev.timestamp, frame.timestamp, dt)
                    # both (15, 3) floats (SensorFrame): np.array_equal's shape checks skipped
                    same = prev is not None and bool((prev.positions == frame.positions).all())
                    inp.frozen_for = inp.frozen_for + inp.dt if same else 0.0
                    inp.frame, inp.fresh, inp.frames, inp.last_usable_t = frame, True, inp.frames + 1, t
                else:
                    inp.dropped += 1
            inp.lost_for = 0.0 if inp.fresh else (t - inp.last_usable_t if math.isfinite(inp.last_usable_t)
                                                   else t + dt)
            if usable is None:                     # no new frame: the last one's status
                usable = inp.raw is not None and inp.raw.usable
            inp.tracked = usable and inp.lost_for < self.settings.lost_after

    def _level(self, inp: SensorInput, frame: SensorFrame, prev: SensorFrame | None) -> SensorFrame:
        """The frame turned upright by the sensor's tilt (game.sensor.level): measured on this frame
        too while the frames measured span less than settings.level_s."""
        s = self.settings
        if inp.tilt_time < s.level_s or not inp.tilt_samples:
            pitch = lv.body_pitch(frame.positions)
            if math.isfinite(pitch):
                if inp.tilt_samples and prev is not None:
                    inp.tilt_time += frame_dt(prev.timestamp, frame.timestamp, 0.0)
                inp.tilt_samples.append(pitch)
                inp.tilt = lv.tilt_estimate(inp.tilt_samples, math.radians(s.level_max_deg))
        if inp.tilt == 0.0:
            return frame
        positions, orientations = lv.level_rows(frame.positions, frame.orientations, inp.tilt)
        return dataclasses.replace(frame, positions=positions, orientations=orientations)

    def _unswap(self, inp: SensorInput, frame: SensorFrame) -> SensorFrame:
        """The frame to act on: `frame`, or its feet exchanged back once the tracker has labelled them
        the other way round for settings.unswap_after on end (SensorSettings)."""
        if not ct.feet_swapped(frame.positions):
            inp.feet_swapped_since = math.nan
            return frame
        if not inp.feet_swapped_since <= frame.timestamp:     # the first (NaN), or the source's clock went back
            inp.feet_swapped_since = frame.timestamp
        if frame.timestamp - inp.feet_swapped_since < self.settings.unswap_after:
            return frame
        inp.feet_unswapped += 1
        return _unswapped(frame)
