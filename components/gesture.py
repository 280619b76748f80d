"""Gesture events and activity, and the walking-in-place recogniser's state."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class GestureEvent:
    """Something a gesture system noticed this tick.

    name: the gesture ("walk_in_place", "run_in_place", or a plug-in's own name)
    kind: "start", "stop", "step", or a plug-in's own word
    t:    simulation time (s)
    data: details (e.g. {"foot": "left"} for a step, {"reason": "overdue"} for a stop)
    """

    name: str
    kind: str
    t: float
    data: dict = field(default_factory=dict)


@dataclass
class GestureActivity:
    """A gesture that is going on now.

    locomotion: the gesture asks the character to move (walk_in_place, run_in_place); the
                NavigationSystem picks the one with the highest precedence
    gait:       "walk" or "run" (which blend space the splice uses)
    speed:      the speed it asks for (m/s)
    cadence:    steps per second of the user
    since:      when it started (s)
    precedence: higher wins among active locomotion gestures (not `priority`: esper overwrites a
                processor's `priority` attribute with its run order)
    brake:      the quick stop's ramp (1 while stepping, toward 0 as the user is seen to stand):
                the character's root slows with it
    """

    locomotion: bool = False
    gait: str = "walk"
    speed: float = 0.0
    cadence: float = 0.0
    since: float = 0.0
    precedence: int = 0
    brake: float = 1.0


@dataclass(eq=False)
class Gestures:
    """Gesture activity and this tick's events, per character.

    Written by gesture systems (each under its own name); `events` is cleared at the start of
    every tick by TickSystem, so readers see exactly this tick's events. Read by NavigationSystem,
    the HUD, traces and user scripts.
    """

    active: dict[str, GestureActivity] = field(default_factory=dict)
    events: list[GestureEvent] = field(default_factory=list)
    history: list[GestureEvent] = field(default_factory=list)   # every event so far (bounded)


@dataclass(eq=False)
class Stepping:
    """Measures of the user's stepping (paper §3.3.2). Written by WalkInPlaceSystem.

    cadence:     steps per second (from the intervals between landings of opposite feet:
                 game.motion.gesture.step_period), within the current bout of stepping; 0 when
                 not walking in place and no landing came in the last T (systems.gesture.stepping_cadence)
    lift:        peak lift of the last step (m; knee lift in adaptive contact mode, sole height in
                 faithful mode)
    height:      peak sole height of the last step (m)
    duration:    foot-off time of the last step (s)
    travel:      D, the foot's path length over the last step (m)
    step_speed:  D / Δt of the last step (the paper's stepping speed, §3.3.2; reported, not used)
    target_speed: the walking speed that this stepping asks for (speed_from_cadence x brake,
                 bounded to what the clips walk in step); 0 when not walking in place
    brake:       the quick stop's ramp (1 while stepping, toward 0 when both feet stay down)
    user_height: the user's height estimate (m) used by the mapping
    last_landing: (2,) time of each foot's last valid landing (s), NaN if none
    steps:       valid steps so far
    """

    cadence: float = 0.0
    lift: float = 0.0
    height: float = 0.0
    duration: float = 0.0
    travel: float = 0.0
    step_speed: float = 0.0
    target_speed: float = 0.0
    brake: float = 1.0
    user_height: float = 1.7
    last_landing: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    steps: int = 0


@dataclass(eq=False)
class GestureState:
    """Per-entity state of one gesture system, kept by name (gesture systems' private memory)."""

    states: dict[str, Any] = field(default_factory=dict)
