"""--jobs on analyze, eval and run: the same results as one process, in the order given.

Each recording or scenario is its own fresh Simulation in whichever process runs it, so nothing a
worker did before can change a result; these tests hold the commands to it on real recordings
and shipped scenarios (a worker pool of 2 against --jobs 1).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from game import analysis as an
from game.cli import main
from tests.conftest import kinder_gator
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

# four Kinder-Gator dev recordings: walking, running and two that must not move, out of name order
PICKS = ("p565_18-Walk-in-place-as-fast", "p103_0", "p565_17-Walk-in-place-1", "p106_19-Run-in-place")


def _recordings() -> list[Path]:
    return kinder_gator(*PICKS)


@pytest.mark.realdata
def test_analyze_gives_the_same_json_in_the_same_order_with_any_jobs(capsys):
    files = [str(p) for p in _recordings()]
    outputs = []
    for jobs in ("1", "2"):
        assert main(["analyze", "--json", "--jobs", jobs, *files]) == 0
        outputs.append(json.loads(capsys.readouterr().out))
    one, two = outputs
    assert [a["file"] for a in one] == files               # input order, not finishing order
    assert one == two
    assert any(a["intervals"] for a in one)
    assert not all(a["intervals"] for a in one)


@pytest.mark.realdata
def test_eval_gives_the_same_outcomes_with_any_jobs(tmp_path, capsys):
    for p in _recordings():
        (tmp_path / p.name).symlink_to(p.resolve())
    outputs = []
    for jobs in ("1", "2"):
        assert main(["eval", str(tmp_path), "--json", "--mode", "adaptive", "--jobs", jobs]) == 0
        outputs.append(json.loads(capsys.readouterr().out))
    assert outputs[0] == outputs[1]
    assert [o["file"] for o in outputs[0]["adaptive"]] == sorted(str(p) for p in tmp_path.iterdir())


def test_run_jobs_keeps_the_input_order_and_reports_progress():
    seen = []
    out = an.run_jobs(_slow_square, [3, 0, 2, 1], jobs=2, progress=lambda done, total: seen.append((done, total)))
    assert out == [9, 0, 4, 1]
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]


def _slow_square(x: int) -> int:
    import time

    time.sleep(0.05 * x)               # the first job finishes last
    return x * x


def test_a_failing_job_is_raised_in_the_parent():
    with pytest.raises(ValueError, match="job 2"):
        an.run_jobs(_fails_on_two, [1, 2, 3], jobs=2)


def _fails_on_two(x: int) -> int:
    if x == 2:
        raise ValueError("job 2")
    return x


@pytest.mark.slow
def test_run_several_scenarios_writes_the_same_results_with_any_jobs(tmp_path, capsys):
    dirs = {}
    for jobs in ("1", "2"):
        dirs[jobs] = tmp_path / f"jobs{jobs}"
        code = main(["run", "straight", "walk_into_wall", "--duration", "4", "--out", str(dirs[jobs]),
                     "--jobs", jobs])
        assert code == 1                        # 4 s reach no goal: the expectations fail, and say so
        text = capsys.readouterr().out
        assert text.index("straight:") < text.index("walk_into_wall:")       # the order given
        assert text.count("EXPECTATION NOT MET") >= 2
    for name in ("straight", "walk_into_wall"):
        m1, m2 = (json.loads((dirs[j] / name / "metrics.json").read_text()) for j in ("1", "2"))
        m1.pop("wall_s"), m2.pop("wall_s")
        assert m1 == m2
        with np.load(dirs["1"] / name / "trace.npz") as t1, np.load(dirs["2"] / name / "trace.npz") as t2:
            assert sorted(t1.files) == sorted(t2.files)
            for k in t1.files:
                np.testing.assert_array_equal(t1[k], t2[k], err_msg=f"{name}: {k}")


def test_run_refuses_one_scenario_options_with_several(capsys):
    assert main(["run", "straight", "curve", "--bvh", "x.bvh"]) == 2
    err = capsys.readouterr().err
    assert "--bvh" in err
    assert "one scenario" in err
    assert err.count("\n") == 1
    assert main(["run", "straight", "straight"]) == 2
    assert "one folder" in capsys.readouterr().err


def test_jobs_must_not_be_negative(capsys):
    assert main(["analyze", "--jobs", "-1", "x.csv"]) == 2
    assert "--jobs" in capsys.readouterr().err
