"""NavigationSystem: the winning locomotion gesture becomes the navigation intent.

Reads: Gestures.  Writes: Navigation.
The active locomotion gesture with the highest precedence wins (running beats walking); the
user's landings of this tick (walk_in_place "step" events, and a "start" on a landing) are passed
on for step sync.
"""

from __future__ import annotations

import esper

from components.gesture import Gestures
from components.navigation import Navigation


def choose(active: dict) -> tuple[str, object] | None:
    """The (name, activity) of the active locomotion gesture of highest precedence, or None."""
    best = None
    for name, act in active.items():
        if act.locomotion and (best is None or act.precedence > best[1].precedence):
            best = (name, act)
    return best


class NavigationSystem(esper.Processor):
    stage = "navigation"

    def process(self, dt: float) -> None:  # noqa: ARG002 (esper's signature)
        for _ent, (gestures, nav) in esper.get_components(Gestures, Navigation):
            best = choose(gestures.active)
            if best is None:
                nav.gesture, nav.gait, nav.target_speed, nav.cadence = "", "", 0.0, 0.0
                nav.since, nav.brake = float("nan"), 1.0
            else:
                name, act = best
                if not nav.gesture:
                    nav.since = act.since
                nav.gesture, nav.gait, nav.target_speed, nav.cadence = name, act.gait, act.speed, act.cadence
                nav.brake = act.brake
            for ev in gestures.events:
                if ev.name == "walk_in_place" and ev.kind in ("step", "start") and "foot" in ev.data:
                    nav.landed = 0 if ev.data["foot"] == "left" else 1
