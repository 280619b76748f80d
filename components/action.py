"""The action the character plays (a jump, a kick: docs/actions.md) and the clips it can play."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True, eq=False)
class ActionClips:
    """The character's action clips: {(name, foot): game.motion.action_clips.ActionClip}, foot ""
    for an action without one (static, from the clip set's clips.json; empty when it lists none).
    Written at world construction; read by ActionSystem."""

    clips: dict = field(default_factory=dict)

    def names(self) -> tuple[str, ...]:
        return tuple(sorted({name for name, _ in self.clips}))


@dataclass(eq=False)
class Action:
    """The action under way and the last one played. Written by ActionSystem (its "action" stage
    decides, its "perform" stage poses); read by NavigationSystem (locomotion waits while an action
    plays), FootLockSystem (through Gait.plants, cleared while an action holds the legs), the HUD,
    traces and metrics.

    name:        the action playing ("" none); clip its ActionClip; foot its foot ("" none)
    gesture:     the gesture that asked for it
    t:           its clip time (s)
    started:     simulation time it started (s)
    weight:      its blend weight over the pose this tick (0 .. 1)
    ramp, ramp_s: the blend's linear ramp (weight = smoothstep(ramp)) and the time of the blend under
                 way (s: sp.transition_time of the two poses, at least the shortest)
    fading:      the blend out is under way
    heading:     the character's heading when it started (rad): the clip's start frame is turned onto it
    quiet_from, quiet_to: simulation times (s): a locomotion gesture that started between them began
                 with the action (a jump's take-off or landing, a kick's swing can look like a step) and
                 drives nothing until it ends (systems.actions.QUIET_BEFORE, QUIET_AFTER); none drives
                 while the action plays
    last, last_t, last_foot: the last action started, when (s), its foot ("" none)
    counts:      {name: actions started}
    prior:       while a new action crossfades from the one it replaced: (clip, its time, its weight,
                 its heading), else None
    last_rows:   last tick's (pipeline rows, clip rows, shown rows) of the posed joints (the root's
                 world rotation first): the blend governor compares this tick's with them
    held_s:      how long the blend under way has been held back by the governor (s)
    shown_before: (J, 4) the pose shown the tick before the action started (the governor's previous
                 pose on its first tick), else None
    previous_position: the character's ground point at the end of last tick (the root speed of a
                 tick the action moved it)
    started_now: the action started on this tick
    under, pose: (J, 4) this tick's pose before the action's blend and the clip's own (locals, the
                 root's world rotation), rows the joints the action poses, reference the clip's own
                 99th-percentile joint speeds: what its seams are measured against (game.trace); None
                 on a tick without an action (kept on the tick it ended)
    """

    name: str = ""
    clip: object | None = None
    foot: str = ""
    gesture: str = ""
    t: float = 0.0
    started: float = float("nan")
    weight: float = 0.0
    ramp: float = 0.0
    ramp_s: float = 0.0
    fading: bool = False
    heading: float = 0.0
    quiet_from: float = float("nan")
    quiet_to: float = float("nan")
    last: str = ""
    last_t: float = float("nan")
    last_foot: str = ""
    counts: dict = field(default_factory=dict)
    prior: tuple | None = None
    last_rows: tuple | None = None
    held_s: float = 0.0
    shown_before: np.ndarray | None = None
    previous_position: np.ndarray | None = None
    started_now: bool = False
    under: np.ndarray | None = None
    pose: np.ndarray | None = None
    rows: np.ndarray | None = None
    reference: np.ndarray | None = None

    @property
    def playing(self) -> bool:
        return bool(self.name)

    def quiets(self, since: float) -> bool:
        """Whether a locomotion gesture that started at `since` (s) is one the action began."""
        return bool(self.quiet_from <= since <= self.quiet_to)
