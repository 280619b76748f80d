"""`wipnav bench`: its JSON is the issue's shape, its figures are consistent, bad arguments are refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from game import bench
from game.cli import main


def test_bench_json_rows_are_the_issue_shape_and_consistent(capsys):
    assert main(["bench", "--avatars", "1", "2", "--ticks", "6", "--repeat", "1", "--no-live", "--no-extras",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["results"]
    assert [r["avatars"] for r in rows] == [1, 2]
    for r in rows:
        assert set(r) == {"avatars", "ticks", "us_per_avatar_tick", "realtime_factor"}
        assert r["ticks"] == 6
        assert r["us_per_avatar_tick"] > 0
        # character-ticks per second over N x 30 Hz
        assert r["realtime_factor"] == pytest.approx(1e6 / r["us_per_avatar_tick"] / (r["avatars"] * 30.0))
    scale = out["scaling"]
    assert scale["baseline_avatars"] == 1
    assert scale["ratio"]["1"] == 1.0
    assert scale["ratio"]["2"] == pytest.approx(rows[1]["us_per_avatar_tick"] / rows[0]["us_per_avatar_tick"])
    for r in rows:      # the characters served: the real-time factor x N, rounded down
        assert scale["served_per_row"][str(r["avatars"])] == int(r["realtime_factor"] * r["avatars"] + 1e-9)
    assert scale["served"] == scale["served_per_row"]["2"]
    assert scale["served_at"] == 2
    systems = out["systems_us_per_avatar_tick"]["1"]
    assert {"RetargetSystem", "ContactSystem", "WalkInPlaceSystem", "SpliceSystem", "LocomotionSystem",
            "FootLockSystem"} <= set(systems)
    assert sum(systems.values()) <= rows[0]["us_per_avatar_tick"] * 1.0001      # parts of the whole
    medians = out["systems_median_us_per_avatar_tick"]["2"]
    assert set(medians) == set(out["systems_us_per_avatar_tick"]["2"])
    assert all(v > 0 for v in medians.values())
    assert out["machine"]["cores"] >= 1


def test_bench_times_the_collections_inside_the_timed_ticks():
    import gc

    import esper

    class Collector(esper.Processor):
        stage = "output"

        def process(self, dt: float) -> None:
            gc.collect()

    quiet = bench.run_pipeline(1, 4, repeats=1, warmup_s=0.2)
    collecting = bench.run_pipeline(1, 4, repeats=1, warmup_s=0.2,
                                    setup=lambda sim: sim.add_system(Collector()))
    assert quiet.gc_share == 0.0            # the tick pauses the collector; the loop allocates nothing it tracks
    assert 0.0 < collecting.gc_share < 1.0  # a full collection every tick: a share of the tick, not all of it


def test_bench_refuses_bad_arguments_in_one_line(capsys):
    assert main(["bench", "--avatars", "0", "--no-extras"]) == 2
    err = capsys.readouterr().err
    assert "positive" in err
    assert len(err.strip().splitlines()) == 1


def test_bench_timeline_walks_in_place_and_turns_both_ways():
    tl = bench.bench_timeline(12.0)
    actions = [a for _, a, *_ in tl]
    assert "walk" in actions
    yaws = [p["yaw_deg"] for _, a, p in (e for e in tl if len(e) == 3) if a == "turn"]
    assert max(yaws) > 0 > min(yaws)


def test_bench_characters_walk_on_mocap_after_the_warmup():
    """The timed ticks are the full per-tick path: every character walks on mocap by then."""
    from components.splice import Gait
    from game.sensor.replay import ReplaySource

    frames = bench.performer_frames(2, bench.WARMUP_S + 0.5, seed=3)
    sim = bench.make_simulation([ReplaySource(f) for f in frames])
    try:
        sim.run(bench.WARMUP_S)
        assert all(sim.get(Gait, e).weight == 1.0 for e in sim.entities)
        xs = [sim.locomotion.position, sim.get(type(sim.locomotion), sim.entities[1]).position]
        assert abs(xs[0][0] - xs[1][0]) > 1.0                  # side by side, not on top of each other
    finally:
        sim.close()


def test_characters_beyond_the_distinct_performers_replay_them_shifted(monkeypatch):
    monkeypatch.setattr(bench, "DISTINCT_PERFORMERS", 2)
    frames = bench.bench_frames(5, 1.0, seed=4)
    assert len(frames) == 5
    k = bench.SHIFT_FRAMES
    np.testing.assert_array_equal(frames[2].positions, frames[0].positions[k:])         # copy 1 of performer 0
    np.testing.assert_array_equal(frames[4].positions, frames[0].positions[2 * k:])     # copy 2
    np.testing.assert_array_equal(frames[3].positions, frames[1].positions[k:])
    assert not np.array_equal(frames[0].positions[:10], frames[1].positions[:10])       # two performers
    for f in frames:                                     # each long enough for the run it is made for
        assert f.timestamps[-1] - f.timestamps[0] >= 1.0 - 1e-9
        assert len(f.positions) == len(f.timestamps) == len(f.confidence)


def test_shifted_copies_walk_on_mocap_after_their_warmup(monkeypatch):
    """The timed ticks of a large N are the full per-tick path too: the copies, which start mid-walk
    at different points, all walk on mocap by the end of the warm-up."""
    from components.splice import Gait
    from game.sensor.replay import ReplaySource

    monkeypatch.setattr(bench, "DISTINCT_PERFORMERS", 1)
    warmup = bench.warmup_for(4)
    assert warmup > bench.WARMUP_S
    sim = bench.make_simulation([ReplaySource(f) for f in bench.bench_frames(4, warmup + 0.5, seed=3)])
    try:
        sim.run(warmup)
        assert [sim.get(Gait, e).weight for e in sim.entities] == [1.0] * 4
    finally:
        sim.close()


def test_the_long_bvh_is_a_real_clip_repeated_to_7000_frames(tmp_path):
    from game.motion.bvh import load_bvh
    from game.paths import ROOT, asset

    path, made_from = bench.long_bvh(tmp_path)
    long = load_bvh(path)
    assert long.num_frames == bench.LONG_BVH_FRAMES
    cmu = ROOT.parent / "shared" / "data" / "mocap" / "cmu" / made_from
    clip = load_bvh(cmu if cmu.is_file() else asset("motions", made_from))
    assert long.skeleton.names == clip.skeleton.names
    n = clip.num_frames
    np.testing.assert_array_equal(long.rotations[n:2 * n], clip.rotations)   # the motion, repeated


def test_vmc_streaming_is_timed_as_its_own_system_against_the_tick():
    v = bench.time_vmc_streaming(ticks=10, repeats=1)
    assert v["sent"] > 10                          # warm-up and timed ticks: one bundle each
    assert v["failed"] == 0
    assert 0 < v["us_per_tick"] < v["tick_us"]
    assert v["percent_of_tick"] == pytest.approx(100 * v["us_per_tick"] / (1e6 / 30))
    assert v["percent_of_pipeline"] == pytest.approx(100 * v["us_per_tick"] / v["pipeline_us_per_tick"])


def test_the_start_up_that_bench_times_imports_neither_scipy_ndimage_nor_scipy_spatial(tmp_path):
    """Their imports took 0.1-0.3 s and about 0.1 s of the warm start-up (issue 23: <= 1.0 s to
    the first tick): the heading track's moving average and the blend space's convex hull are
    NumPy's, and the contact labels and the noise statistics import ndimage where they run (a warm
    start reads the first from the cache and needs none of the second)."""
    import os
    import subprocess
    import sys

    from game.paths import ROOT

    env = {**os.environ, "WIPNAV_CACHE": str(tmp_path / "cache")}
    script = bench.STARTUP_SCRIPT.replace(
        "os._exit(0)", "print(sorted({'scipy.ndimage', 'scipy.spatial'} & set(sys.modules))); os._exit(0)")
    runs = [subprocess.run([sys.executable, "-c", "import sys\n" + script], cwd=ROOT, env=env, capture_output=True,
                           text=True, check=True, timeout=300) for _ in range(2)]
    assert "scipy.ndimage" in runs[0].stdout, runs[0].stdout + runs[0].stderr    # cold: the clips' contacts
    assert runs[1].stdout.strip() == "[]", runs[1].stdout + runs[1].stderr                   # warm
