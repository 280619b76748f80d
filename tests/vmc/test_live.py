"""A VMC stream as a scenario's source: ticked on the wall clock while a Performer sends."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from game.errors import ScenarioError
from game.scenario import run_scenario, scenario_from_dict
from game.vmc.performer import RecordingPerformer, send_recording
from game.vmc.sender import VmcSender
from tests.vmc.test_humanoid import performer_walk


def vmc_scenario(duration: float, **source) -> dict:
    return {"format": 1, "level": "corridor", "duration": duration, "source": {"spec": "vmc:127.0.0.1:0", **source}}


def test_a_scenario_on_a_vmc_stream_ticks_on_the_wall_clock_and_poses_from_the_stream():
    scenario = scenario_from_dict(vmc_scenario(1.2))
    perf = RecordingPerformer(performer_walk(seconds=1.5))
    threads = []

    def setup(sim) -> None:          # the source listens now: start the Performer at its port
        port = sim.sources[0].port

        def send() -> None:
            with VmcSender("127.0.0.1", port, blocking=True) as sender:
                send_recording(perf, sender, realtime=True)
        threads.append(threading.Thread(target=send, daemon=True))
        threads[0].start()

    start = time.perf_counter()
    result = run_scenario(scenario, setup=setup)
    wall = time.perf_counter() - start
    threads[0].join(timeout=5.0)
    assert len(result.trace.t) == 36
    assert wall >= 1.1                                          # real time, not as fast as it goes
    received = np.isfinite(result.trace.sensor[:, :, 0]).all(axis=1)
    assert received[5:].all()                                   # posed from the stream after its start
    assert result.trace.sensor[-1, 0, 2] == pytest.approx(3.0, abs=0.5)     # the user 3 m out


def test_a_vmc_scenario_source_takes_the_sources_options_and_no_timeline():
    with pytest.raises(ScenarioError, match="no timeline"):
        scenario_from_dict(vmc_scenario(1.0, timeline=[{"t": 0, "action": "walk"}]))
    with pytest.raises(ScenarioError, match="unknown option 'cadence'"):
        scenario_from_dict(vmc_scenario(1.0, cadence=1.5))
    s = scenario_from_dict(vmc_scenario(1.0, height=1.6, orientations=True))
    assert s.source == "vmc:127.0.0.1:0"
    assert s.options == {"height": 1.6, "orientations": True}


def test_run_realtime_ticks_on_the_wall_clock():
    from game.scenario import load_scenario

    start = time.perf_counter()
    result = run_scenario(load_scenario("straight").replace(duration=0.4), realtime=True)
    assert len(result.trace.t) == 12
    assert time.perf_counter() - start >= 0.36
