"""NavigationSystem: the winning gesture, and the root's brake once navigation ends."""

from __future__ import annotations

import esper
import pytest

from components.action import Action
from components.gesture import GestureActivity, Gestures
from components.navigation import Navigation
from game.config import LocomotionSettings
from game.motion import locomotion as lm
from systems.navigation import NavigationSystem

DT = 1 / 30


def test_stopping_brake_falls_at_one_over_stop_s_to_zero():
    assert lm.stopping_brake(1.0, DT, 0.1) == pytest.approx(1.0 - 1.0 / 3.0)
    assert lm.stopping_brake(0.2, DT, 0.1) == 0.0          # never below zero
    assert lm.stopping_brake(0.5, DT, 0.0) == 0.0          # 0: at once
    assert lm.stopping_brake(0.0, DT, 0.1) == 0.0


def test_stop_s_must_not_be_negative():
    with pytest.raises(ValueError, match="stop_s"):
        LocomotionSettings(stop_s=-0.1)


def _walking(world, brake: float, stop_s: float = 0.1):  # noqa: ARG001 (the fixture isolates the world)
    ent = esper.create_entity(Gestures(), Navigation(), Action())
    nav_sys = NavigationSystem(stop_s)
    gestures = esper.component_for_entity(ent, Gestures)
    gestures.active["walk_in_place"] = GestureActivity(True, "walk", 1.0, 1.6, 0.5, 1, brake)
    nav_sys.process(DT)
    return ent, nav_sys, gestures, esper.component_for_entity(ent, Navigation)


def test_the_brake_falls_on_from_the_quick_stop_when_walking_ends(world):
    ent, nav_sys, gestures, nav = _walking(world, brake=0.6)
    assert nav.active
    assert nav.brake == 0.6                                # the gesture's own ramp while it wins
    del gestures.active["walk_in_place"]
    seen = []
    for _ in range(4):
        nav_sys.process(DT)
        seen.append(nav.brake)
    assert not nav.active
    assert seen == pytest.approx([0.6 - 1 / 3, 0.0, 0.0, 0.0])


def test_an_action_taking_over_holds_the_brake(world):
    ent, nav_sys, gestures, nav = _walking(world, brake=1.0)
    esper.component_for_entity(ent, Action).name = "jump"  # a jump out of the walk: it moves the root
    for _ in range(5):
        nav_sys.process(DT)
    assert not nav.active
    assert nav.brake == 1.0
    del gestures.active["walk_in_place"]                   # ... also once the walk itself has ended
    nav_sys.process(DT)
    assert nav.brake == 1.0
