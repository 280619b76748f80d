"""The whole world, headless: build, tick, read components; two simulations never share state."""

import gc
import weakref

import esper
import numpy as np
import pytest

from components.gesture import Gestures
from components.locomotion import Locomotion
from components.pose import GlobalPose
from game.simulation import Simulation
from game.world import SYSTEM_ORDER, stage_priority
from tests.conftest import shared


def test_stage_priorities_follow_the_declared_order():
    prios = [stage_priority(s, 0) for s in SYSTEM_ORDER]
    assert prios == sorted(prios, reverse=True)
    assert stage_priority("gesture", 0) > stage_priority("gesture", 1) > stage_priority("navigation", 0)
    with pytest.raises(ValueError, match="unknown stage"):
        stage_priority("physics", 0)


def test_two_simulations_do_not_share_state():
    from game.sensor.sources import open_source

    a = Simulation(open_source("performer:1"))
    b = Simulation(open_source("performer:2"))
    try:
        a.run(1.0)
        assert a.ticks == 30
        assert b.ticks == 0
        assert a.name != b.name
        assert esper.current_world not in (a.name, b.name)
    finally:
        a.close()
        b.close()
    assert a.name not in esper.list_worlds()
    assert b.name not in esper.list_worlds()


class _Probe(esper.Processor):
    """Records whether the cyclic collector runs during the tick; makes one reference cycle a tick
    (its finalizer counts it freed), and raises on request."""

    stage = "locomotion"

    def __init__(self) -> None:
        self.collecting: list[bool] = []
        self.freed: list[int] = []
        self.fail = False

    def process(self, dt: float) -> None:
        self.collecting.append(gc.isenabled())
        node: dict = {}
        node["self"] = node
        holder = type("Cycle", (), {})()
        holder.node = node
        node["holder"] = holder
        weakref.finalize(holder, self.freed.append, len(self.collecting))
        if self.fail:
            raise RuntimeError("probe failed on purpose")


def test_the_collector_waits_for_the_end_of_a_tick_and_collects_its_cycles_after():
    sim, probe = Simulation(), _Probe()
    sim.add_system(probe)
    was = gc.isenabled()
    try:
        gc.enable()
        sim.run(0.1)
        assert probe.collecting == [False, False, False]
        assert gc.isenabled()
        # The tick's cycle is in the young generation: the collector's own next young pass, set off
        # by allocations after the tick (no gc.collect here), frees it.
        keep = [[] for _ in range(gc.get_threshold()[0] + 10)]
        assert sorted(probe.freed) == [1, 2, 3]
        del keep
        probe.fail = True
        with pytest.raises(RuntimeError, match="on purpose"):
            sim.tick()
        assert gc.isenabled()                # resumed after a failing tick too
        gc.disable()
        probe.fail = False
        sim.tick()
        assert not gc.isenabled()            # the caller's choice is left as it was
    finally:
        (gc.enable if was else gc.disable)()
        sim.close()


def test_real_walk_in_place_recording_moves_the_character_forward():
    from game.sensor.sources import open_source

    path = shared("kinect", "kinder-gator-dev", "Adults", "POSE-p565_17-Walk-in-place-1469182674379.csv")
    with Simulation(open_source(f"replay:{path}")) as sim:
        kinds = []
        sim.run(20.0, on_tick=lambda s: kinds.extend((e.name, e.kind) for e in s.events()))
        assert ("walk_in_place", "start") in kinds
        assert ("walk_in_place", "stop") in kinds
        loc = sim.get(Locomotion)
        assert np.linalg.norm(loc.position[[0, 2]]) > 2.0      # it walked a few metres
        assert np.all(np.isfinite(sim.get(GlobalPose).positions))
        assert sim.get(Gestures).events == [] or all(e.t == sim.t for e in sim.get(Gestures).events)
