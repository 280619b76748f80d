"""tools/sliding_phases.py: its split of a scenario's walking foot sliding adds up to the figure
metrics.json reports."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from game.scenario import load_scenario, run_scenario

TOOL = Path(__file__).resolve().parent.parent / "tools" / "sliding_phases.py"


def _tool():
    spec = importlib.util.spec_from_file_location("sliding_phases", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_sliding_phases_add_up_to_the_walking_foot_sliding():
    r = _tool().phases("stop_and_go")
    metrics = run_scenario(load_scenario("stop_and_go")).metrics
    assert r["walking"] == pytest.approx(metrics["foot_sliding_mps"]["walking"], abs=5e-5)   # (rounded to 4)
    assert r["clips"] == pytest.approx(metrics["clip_foot_sliding_mps"]["walking"], abs=5e-5)
    assert r["fade ticks"] > 0                                   # stop_and_go fades in and out twice
    assert r["fades"] > 0
    assert r["steady"] + r["fades"] + r["crossfades"] == pytest.approx(r["walking"], abs=1e-12)
    assert r["fade ins"] + r["fade outs"] == pytest.approx(r["fades"], abs=1e-12)
    assert r["fade ins"] > r["fade outs"] > 0          # measured: 0.0107 and 0.0024 (the stops hold the feet)
    parts = ("steady planted, held", "steady plant begins", "steady approach", "steady free, other")
    assert sum(r[k] for k in parts) == pytest.approx(r["steady"], abs=1e-12)
    assert r["steady approach"] > r["steady planted, held"]       # the landings slide, the held plants barely
    by_lock = ("steady locked", "steady held at release", "steady gliding back", "steady free, approach",
               "steady free, rest")
    assert sum(r[k] for k in by_lock) == pytest.approx(r["steady"], abs=1e-12)
    assert r["steady held at release"] == 0.0           # held where it stood: no horizontal motion
    assert r["steady gliding back"] > 0.0


def test_the_split_leaves_out_the_ticks_an_action_plays_as_the_metric_does():
    # jump_and_kick's jump and kicks play their clips over the legs: metrics.json's walking figure
    # leaves those ticks out (game.trace.acting), and so must its split (0.1012 with them, 0.0965 without)
    r = _tool().phases("jump_and_kick")
    metrics = run_scenario(load_scenario("jump_and_kick")).metrics
    assert r["walking"] == pytest.approx(metrics["foot_sliding_mps"]["walking"], abs=5e-5)
    assert r["steady"] + r["fades"] + r["crossfades"] == pytest.approx(r["walking"], abs=1e-12)


def test_a_scenario_it_cannot_read_is_one_line_and_exit_2(capsys, tmp_path):
    missing = tmp_path / "nothing.csv"
    assert _tool().main([f"replay:{missing}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "nothing.csv" in err[0]
