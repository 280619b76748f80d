"""Where the character is in the level and how it moves."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Locomotion:
    """Character placement in the level.

    Written by LocomotionSystem; read by SpliceSystem (next tick), the camera, HUD and metrics.
    position:      (3,) world position of the character's ground point (y = 0 on flat ground)
    heading:       yaw about +Y, radians (0 faces +Z)
    speed:         horizontal root speed achieved this tick (m/s)
    target_speed:  speed the gesture asked for (m/s)
    state:         "puppetry", "walking", "running" (what the lower body is doing)
    collided:      True when an obstacle stopped or deflected the motion this tick
    facing:        the user's body angle relative to the sensor, smoothed (rad)
    facing_raw:    the last body angle followed (rad); flip_for: how long the puppet's has been a
                   jump away from it (s; 0 when none): lm.reject_facing_flip
    frame_yaw:     yaw carrying the puppet into the level (heading = frame_yaw + facing)
    speed_state, accel: the reported speed smoothed by a spring, and its rate (m/s, m/s^2)
    turn_rate:     the turn rate the heading mapping asks for this tick (rad/s; + turns left);
                   SpliceSystem blends curved clips for it on the next tick
    brake:         the quick stop's brake on the root: Navigation.brake while walking is blended in
                   (after a stop it falls on to 0 within LocomotionSettings.stop_s, so the root does
                   not drift on through the fade out; held while an action plays), 1 again when
                   walking fades in
    blocked:       an obstacle ahead stops walking along the heading (a probe step would make
                   less than a third of its way): SpliceSystem returns to puppetry until it clears
    """

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    heading: float = 0.0
    speed: float = 0.0
    target_speed: float = 0.0
    state: str = "puppetry"
    collided: bool = False
    facing: float = 0.0
    facing_raw: float = 0.0
    flip_for: float = 0.0
    frame_yaw: float = 0.0
    speed_state: float = 0.0
    accel: float = 0.0
    turn_rate: float = 0.0
    blocked: bool = False
    brake: float = 1.0
