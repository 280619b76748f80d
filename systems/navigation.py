"""NavigationSystem: the winning locomotion gesture becomes the navigation intent.

Reads: Gestures, Action.  Writes: Navigation.
The active locomotion gesture with the highest precedence wins (running beats walking); the
user's landings of this tick (walk_in_place "step" events, and a "start" on a landing) are passed
on for step sync. While an action plays (a jump, a kick: components.action.Action, started by
ActionDirector this tick or before) no gesture wins, and afterwards neither does one that started
with it (`Action.quiets`: a jump's take-off or a kick's swing can look like a step to the walking
recogniser); one that started before it, the user walking on, wins again (docs/actions.md).
When navigation ends with no action to take over (the user stopped, or a false start was
undone), the root's brake falls on to zero within `stop_s` (lm.stopping_brake): the character
halts with the user instead of drifting on through the splice's fade out; an action holds it.
"""

from __future__ import annotations

import esper

from components.action import Action
from components.gesture import Gestures
from components.navigation import Navigation
from game.config import LocomotionSettings
from game.motion import locomotion as lm


def choose(active: dict) -> tuple[str, object] | None:
    """The (name, activity) of the active locomotion gesture of highest precedence, or None."""
    best = None
    for name, act in active.items():
        if act.locomotion and (best is None or act.precedence > best[1].precedence):
            best = (name, act)
    return best


class NavigationSystem(esper.Processor):
    stage = "navigation"

    def __init__(self, stop_s: float | None = None) -> None:
        self.stop_s = LocomotionSettings().stop_s if stop_s is None else stop_s

    def process(self, dt: float) -> None:
        for ent, (gestures, nav) in esper.get_components(Gestures, Navigation):
            best = choose(gestures.active)
            action = esper.try_component(ent, Action)
            # an action plays, or the winner is a gesture it began: the action first (module docstring)
            acting = action is not None and (action.playing or (best is not None and action.quiets(best[1].since)))
            if acting:
                best = None
            if best is None:
                nav.gesture, nav.gait, nav.target_speed, nav.cadence = "", "", 0.0, 0.0
                nav.since = float("nan")
                if not acting:                # (an action holds the brake)
                    nav.brake = lm.stopping_brake(nav.brake, dt, self.stop_s)
            else:
                name, act = best
                if not nav.gesture:
                    nav.since = act.since
                nav.gesture, nav.gait, nav.target_speed, nav.cadence = name, act.gait, act.speed, act.cadence
                nav.brake = act.brake
            for ev in gestures.events:
                if ev.name == "walk_in_place" and ev.kind in ("step", "start") and "foot" in ev.data:
                    nav.landed = 0 if ev.data["foot"] == "left" else 1
