# ruff: noqa: T201  (an example script: it prints what it reads)
"""Script a walk with wipnav's Python API (docs/api.md), headless, in about two seconds.

    .venv/bin/python examples/script_walk.py

1. Build a Simulation from parts (a virtual performer with a timeline, a level, settings), attach a
   custom gesture system, tick it, and read components and gesture events as it goes.
2. The same from a shipped scenario, through the scenario runner, and read its metrics.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from components.gesture import Stepping
from components.locomotion import Locomotion
from game.config import SimConfig
from game.scenario import load_scenario, run_scenario
from game.sensor.sources import open_source
from game.simulation import Simulation

# the plug-in gesture of the installable example package examples/hand_raise (docs/gestures.md);
# importable from this folder without installing it
sys.path.insert(0, str(Path(__file__).resolve().parent / "hand_raise"))
from wipnav_hand_raise import HandRaise  # noqa: E402


def from_parts() -> None:
    timeline = [{"t": 0.0, "action": "stand"},
                {"t": 1.0, "action": "walk", "cadence": 1.7},
                {"t": 3.0, "action": "wave", "side": "right", "duration": 2.0},
                {"t": 6.0, "action": "stop"}]
    performer = open_source("performer:7", timeline=timeline)
    config = dataclasses.replace(SimConfig(), dt=1 / 30)
    with Simulation(performer, level="corridor", config=config, gestures=[HandRaise()]) as sim:
        start = sim.locomotion.position.copy()
        for _ in range(int(8.0 / config.dt)):
            sim.tick()
            for event in sim.events():                       # this tick's gesture events
                if event.kind != "step":
                    print(f"  t={event.t:4.1f} s  event {event.name} {event.kind} {event.data}")
            if sim.ticks % 60 == 0:                          # every 2 s: read some components
                loc = sim.get(Locomotion)
                cadence = sim.get(Stepping).cadence
                print(f"  t={sim.t:4.1f} s  {loc.state:9s} at x={loc.position[0]:+.2f} z={loc.position[2]:+.2f} m, "
                      f"{loc.speed:.2f} m/s (target {loc.target_speed:.2f}), cadence {cadence:.2f} steps/s")
        walked = float(np.linalg.norm((sim.locomotion.position - start)[[0, 2]]))
        print(f"from parts: walked {walked:.2f} m; components: {', '.join(sim.components())}")


def from_scenario() -> None:
    scenario = load_scenario("walk_into_wall").replace(duration=4.0)   # a shipped scenario, shortened
    result = run_scenario(scenario, gestures=[HandRaise()])
    m = result.metrics
    print(f"from a scenario: {scenario.name} for {result.trace.t[-1]:.1f} s: path {m['path_length_m']} m, "
          f"collisions {m['collisions']}, start latency {m['start_latency_s']} s")


if __name__ == "__main__":
    print("1. a Simulation from parts, with a custom gesture system")
    from_parts()
    print("2. a shipped scenario through the runner")
    from_scenario()
