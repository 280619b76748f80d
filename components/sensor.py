"""What the sensor delivered to one character."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, TYPE_CHECKING


if TYPE_CHECKING:
    from game.sensor.frame import SensorFrame


@dataclass(eq=False)
class SensorLink:
    """The source that drives this character (a handle, not data: sources keep device state).

    Written at world construction; read by SensorSystem only.
    """

    source: Any   # a game.sensor.frame.SensorSource


@dataclass(eq=False)
class SensorInput:
    """The newest sensor frame and the tracking status.

    Written by SensorSystem; read by RetargetSystem, gesture systems (tracking loss), rendering
    (the raw inset) and traces.
    frame:       newest usable frame (kept while tracking is lost), or None before the first one
    raw:         newest frame of any kind (for the inset and diagnostics), or None
    fresh:       a new usable frame arrived this tick (RetargetSystem only works on fresh frames)
    tracked:     the user is currently tracked with a usable frame
    lost_for:    seconds since the last usable frame (0 while tracked)
    frames:      usable frames received so far
    dropped:     frames received but unusable (untracked, invalid, NaN torso)
    frozen_for:  seconds the usable frames have been bit-identical (a frozen sensor)
    dt:          time between the last two usable frames (s), as the source stamped them
    last_usable_t: simulation time of the last usable frame (s), NaN before the first
    feet_unswapped: usable frames whose feet's labels were exchanged back (SensorSettings.unswap_feet):
                 `frame` is then a copy of `raw` with the feet's rows exchanged
    feet_swapped_since: source timestamp of the first of the frames on end whose feet are labelled the
                 other way round (contact.feet_swapped), NaN while they are not
    tilt:        the sensor's tilt undone (rad, SensorSettings.level; game.sensor.level): `frame`
                 is then `raw` turned about the sensor's X axis by -tilt. tilt_samples: the body
                 pitches it is the median of; tilt_time: the seconds of frames they span (the
                 estimate is kept once it reaches level_s)
    """

    frame: SensorFrame | None = None
    raw: SensorFrame | None = None
    fresh: bool = False
    tracked: bool = False
    lost_for: float = 0.0
    frames: int = 0
    dropped: int = 0
    frozen_for: float = 0.0
    dt: float = 0.0
    last_usable_t: float = float("nan")
    feet_unswapped: int = 0
    feet_swapped_since: float = float("nan")
    tilt: float = 0.0
    tilt_samples: list = field(default_factory=list)
    tilt_time: float = 0.0
