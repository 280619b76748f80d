"""LocomotionSystem on hand-built components (no world): the heading and the puppet's frame."""

from __future__ import annotations

import math

import numpy as np
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import Pose
from components.puppet import Puppet
from components.splice import Gait
from game.config import LocomotionSettings
from game.motion import quat
from systems.locomotion import LocomotionSystem

DT = 1.0 / 30.0


def _puppet(facing_deg: float) -> Puppet:
    turn = quat.from_yaw(math.radians(facing_deg))
    return Puppet(rotations=turn[None].copy(), root_position=np.array([0.0, 0.9, 0.0]),
                  global_rotations=turn[None].copy(), positions=np.zeros((1, 3)), facing_yaw=math.radians(facing_deg))


def _root_yaw(pose: Pose) -> float:
    return math.degrees(float(quat.yaw(pose.rotations[0])))


def test_rate_heading_walking_again_during_a_fade_out_does_not_turn_the_character_at_once():
    """Rate heading: walking with the torso turned 30 degrees, the walk stops (a missed step) and
    the fade out begins; the user turns the torso back to the front; walking resumes before the
    fade has ended. The character's yaw moves with the body through the fade and does not jump
    when walking resumes (the heading was frozen through the fade and the frame reset on the
    restart: the placement turned by the 30 degrees the body had turned, in one tick)."""
    system = LocomotionSystem(LocomotionSettings(heading_mode="rate"))
    loc, gait = Locomotion(), Gait(weight=1.0, gait="walk")
    nav = Navigation(gesture="walk_in_place", gait="walk", target_speed=1.0)
    pose = Pose(rotations=np.array([[1.0, 0.0, 0.0, 0.0]]))
    yaws = []

    def tick(facing_deg: float) -> None:
        pose.rotations = _puppet(facing_deg).rotations.copy()
        system.update(pose, _puppet(facing_deg), nav, gait, loc, DT)
        yaws.append(_root_yaw(pose))

    for _ in range(60):                             # walking, torso turned: the heading turns
        tick(30.0)
    nav.gesture = ""                                # the walk stops
    for k in range(12):                             # fading out while the torso comes back
        gait.weight = 1.0 - 0.07 * (k + 1)
        tick(30.0 - 30.0 * (k + 1) / 12)
    nav.gesture = "walk_in_place"                   # walking resumes mid-fade (w 0.16)
    for _ in range(3):
        tick(0.0)
    steps = np.degrees(np.abs(np.diff(np.unwrap(np.radians(yaws)))))
    fade, restart = steps[60:71], steps[71]         # yaws[72] is walking's first tick again
    assert yaws[71] < yaws[59] - 20.0               # through the fade the character turned with the body
    assert fade.max() < 3.5                         # at the body's pace (2.5 degrees a tick, smoothed)
    assert restart < fade.max()                     # and not at once on the restart (16 degrees before)
