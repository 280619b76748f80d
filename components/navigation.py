"""What the character has been asked to do by the winning locomotion gesture."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(eq=False)
class Navigation:
    """The navigation intent. Written by NavigationSystem; read by SpliceSystem and LocomotionSystem.

    gesture:      name of the winning locomotion gesture, or "" (puppetry)
    gait:         "walk" or "run" ("" when not navigating)
    target_speed: m/s
    cadence:      the user's steps per second
    landed:       foot the user landed this tick (0 left, 1 right, -1 none): the splice starts a
                  cycle led by that foot (step sync)
    since:        time the current navigation started (s), NaN when idle
    brake:        the root's brake: the winning gesture's quick-stop ramp (GestureActivity.brake);
                  once navigation ends, falling on to 0 within LocomotionSettings.stop_s
                  (lm.stopping_brake), or held while an action plays; 1 before any navigation
    """

    gesture: str = ""
    gait: str = ""
    target_speed: float = 0.0
    cadence: float = 0.0
    landed: int = -1
    since: float = float("nan")
    brake: float = 1.0

    @property
    def active(self) -> bool:
        return bool(self.gesture)
