"""`wipnav sweep`: the file, the points, the table (the eval's own figures), the pool and Ray alike."""

from __future__ import annotations

import csv
import importlib.util
import io
import math

import pytest

from game import analysis as an
from game import sweep as sw
from game.cli import main
from tests.conftest import kinder_gator, shared
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

# two participants, each walking in place and doing something else: enough for a participant fold
PICKS = ("p565_17-Walk-in-place-1", "p565_05-Bow", "p103_01-Raise-your-hand", "p103_52-Walk-in-place-1")


def _recordings() -> list[str]:
    return [str(p.resolve()) for p in kinder_gator(*PICKS)]


def _plain(rows):
    """Rows with NaN as None (NaN == NaN is False: the tables are compared value by value)."""
    one = isinstance(rows, dict)
    out = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
           for r in ([rows] if one else rows)]
    return out[0] if one else out


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _recordings_toml(files: list[str], body: str, data: str = "") -> str:
    listed = ", ".join(f'"{f}"' for f in files)
    return f'format = 1\nname = "t"\n[data]\nrecordings = [{listed}]\n{data}\n{body}'


def test_a_grid_is_every_combination_in_order_and_points_come_after(tmp_path):
    (tmp_path / "POSE-p1_01-Bow-1.csv").write_text("")          # a labelled name (never read here)
    path = _write(tmp_path, '''format = 1
[data]
recordings = ["."]
[objective]
name = "false_starts"
[grid]
"walk.T" = [1.5, 2.0]
"contact.knee" = [true, false]
[[points]]
walk = { start_rule = "lift" }
''')
    s = sw.load_sweep(path)
    assert s.points == ({"walk.T": 1.5, "contact.knee": True}, {"walk.T": 1.5, "contact.knee": False},
                        {"walk.T": 2.0, "contact.knee": True}, {"walk.T": 2.0, "contact.knee": False},
                        {"walk.start_rule": "lift"})
    assert s.keys == ("walk.T", "contact.knee", "walk.start_rule")
    assert s.goal == "min"
    assert s.name == "sweep"
    assert sw.setting_table({"walk.T": 1.5, "dt": 0.02}) == {"walk": {"T": 1.5}, "dt": 0.02}


@pytest.mark.parametrize(("body", "words"), [
    ('[objective]\nname = "detected"\n[grid]\n"walk.nope" = [1]', "unknown setting walk.nope"),
    ('[objective]\nname = "detected"\n[grid]\n"walk.T" = ["x"]', "settings.walk.T must be a number"),
    ('[objective]\nname = "detected"\n[grid]\n"walk.T" = []', "non-empty list"),
    ('[objective]\nname = "nope"\n[grid]\n"walk.T" = [1.0]', "unknown objective 'nope'"),
    ('[objective]\nname = "detected"\ngoal = "up"\n[grid]\n"walk.T" = [1.0]', "goal must be 'max' or 'min'"),
    ('[objective]\nname = "detected"', "needs settings to sweep"),
    ('[grid]\n"walk.T" = [1.0]', "needs an [objective]"),
    ('[objective]\nname = "detected"\n[grid]\n"walk.T" = [1.0]\n[extra]', "unknown key 'extra'"),
])
def test_bad_sweep_files_are_one_line_errors_naming_the_file(tmp_path, capsys, body, words):
    (tmp_path / "POSE-p1_01-Bow-1.csv").write_text("")
    path = _write(tmp_path, _recordings_toml([str(tmp_path / "POSE-p1_01-Bow-1.csv")], body))
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert str(path) in err, err
    assert words in err, err


def test_an_input_error_raised_in_a_worker_reaches_the_parent_as_itself():
    import pickle

    from game.errors import RecordingError

    e = pickle.loads(pickle.dumps(RecordingError("x.csv", "truncated", 3)))
    assert type(e) is RecordingError
    assert str(e) == "x.csv:3: truncated"


def test_data_is_checked(tmp_path, capsys):
    for data, words in (('recordings = ["missing"]', "no such folder or file"),
                        ('recordings = ["."]', "no labelled recordings"),
                        ('scenarios = ["straight"]\ncv = "participant"', "cv is for recordings"),
                        ('scenarios = ["nope"]', "no such scenario"),
                        ('recordings = ["."]\nscenarios = ["straight"]', "one of them")):
        path = _write(tmp_path, f'[data]\n{data}\n[objective]\nname = "detected"\n[grid]\n"walk.T" = [1.0]')
        assert main(["sweep", str(path)]) == 2
        err = capsys.readouterr().err
        assert words in err, err
        assert err.count("\n") == 1, err


def test_rows_are_sorted_by_the_objective_with_nan_last_and_ties_in_order():
    rows = [{"point": 1, "x": 0.5}, {"point": 2, "x": math.nan}, {"point": 3, "x": 0.9}, {"point": 4, "x": 0.5}]
    assert [r["point"] for r in sw.sort_rows(rows, "x", "max")] == [3, 1, 4, 2]
    assert [r["point"] for r in sw.sort_rows(rows, "x", "min")] == [1, 4, 3, 2]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A two-point sweep over four real recordings, on a pool of 2."""
    tmp = tmp_path_factory.mktemp("sweep")
    files = _recordings()
    path = _write(tmp, _recordings_toml(files, '[objective]\nname = "false_starts"\n'
                                               '[grid]\n"walk.start_rule" = ["verified", "landing"]\n'
                                               '"contact.mode" = ["adaptive"]'))
    sweep = sw.load_sweep(path)
    return sweep, sw.run_sweep(sweep, sw.pool_executor(2)), files


@pytest.mark.realdata
def test_a_sweep_row_is_the_eval_of_its_settings(small):
    sweep, result, files = small
    assert result.rows[0]["false_starts"] <= result.rows[1]["false_starts"]         # sorted: min first
    for row in result.rows:
        table = {"walk": {"start_rule": row["walk.start_rule"]}, "contact": {"mode": row["contact.mode"]}}
        summary = an.summarize(an.evaluate(files, table))
        assert _plain(row) == _plain({"point": row["point"], "walk.start_rule": row["walk.start_rule"],
                                      "contact.mode": row["contact.mode"], **sw.summary_figures(summary)})
    assert {r["walk.start_rule"] for r in result.rows} == {"verified", "landing"}


@pytest.mark.realdata
def test_a_sweep_writes_its_csv_markdown_and_plot(small, tmp_path):
    _, result, _ = small
    paths = sw.save_sweep(result, tmp_path / "out")
    assert [p.name for p in paths] == ["sweep.csv", "sweep.md", "sweep.png"]
    rows = list(csv.DictReader(io.StringIO(paths[0].read_text())))
    assert [int(r["point"]) for r in rows] == [r["point"] for r in result.rows]
    assert float(rows[0]["false_starts"]) == result.rows[0]["false_starts"]        # full precision
    md = paths[1].read_text()
    assert md.count("\n| ") == len(result.rows) + 1
    assert "sorted by false_starts (min)" in md
    assert paths[2].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.realdata
@pytest.mark.slow
def test_a_cross_validated_sweep_scores_as_eval_cv_participant(tmp_path):
    """One point, the defaults: its figures are `wipnav eval --cv participant`'s (the verifier of
    each participant's recordings fitted on the other's)."""
    from game.commands._progress import progress_bar
    from game.commands.eval import cross_validated

    # four whole participants: a fold's model needs other actions' decision points inside the
    # envelope of the stepping ones (three people's), which fewer recordings do not give
    people = ("p103", "p106", "p565", "p604")
    files = sorted(str(p.resolve()) for name in people
                   for p in shared("kinect", "kinder-gator-dev").rglob(f"POSE-{name}_*.csv"))
    assert len(files) == 76
    path = _write(tmp_path, _recordings_toml(files, '[objective]\nname = "detected"\n[grid]\n"walk.T" = [2.0]',
                                             'cv = "participant"'))
    row = sw.run_sweep(sw.load_sweep(path), sw.pool_executor(2)).rows[0]
    with progress_bar(False) as bar:
        outcomes, folds = cross_validated(files, "adaptive", 2, bar)
    assert sorted(folds) == list(people)
    assert _plain(row) == _plain({"point": 1, "walk.T": 2.0, **sw.summary_figures(an.summarize(outcomes))})


@pytest.mark.slow
def test_a_scenario_sweep_averages_the_metrics_and_counts_the_expectations(tmp_path):
    path = _write(tmp_path, '''[data]
scenarios = ["straight"]
duration = 4.0
[objective]
name = "speed_rmse_mps"
[grid]
"splice.max_time_scale" = [1.2, 1.4]
''')
    result = sw.run_sweep(sw.load_sweep(path), sw.pool_executor(2))
    assert sorted(r["splice.max_time_scale"] for r in result.rows) == [1.2, 1.4]
    assert result.rows[0]["speed_rmse_mps"] <= result.rows[1]["speed_rmse_mps"]
    for r in result.rows:
        assert r["expectations_met"] == 0
        assert r["scenarios"] == 1
        assert r["ticks"] == 120.0
        assert "wall_s" not in r


@pytest.mark.realdata
def test_a_scenario_sweep_names_replays_by_pattern_and_the_metric_tables_by_part(tmp_path, capsys):
    """"replay:PATTERN" is every recording the glob matches (relative to the file); the tables of
    figures (foot_sliding_mps ...) are columns per part, any of them an objective; a row has the
    continuity ratios' worst and the runs sliding over their clips."""
    rec = kinder_gator("p565_17-Walk-in-place-1")[0]
    (tmp_path / "recs").mkdir()
    for name in ("a", "b"):
        (tmp_path / "recs" / f"{name}-{rec.name}").write_bytes(rec.read_bytes())
    path = _write(tmp_path, """[data]
scenarios = ["replay:recs/*.csv"]
duration = 5.0
[objective]
name = "foot_sliding_mps.walking"
[grid]
"footlock.swing_clearance" = [0.0, 0.05]
""")
    sweep = sw.load_sweep(path)
    assert [sc.source for sc in sweep.scenarios] == [f"replay:{(tmp_path / 'recs' / n).resolve()}"
                                                     for n in (f"a-{rec.name}", f"b-{rec.name}")]
    result = sw.run_sweep(sweep, sw.pool_executor(2))
    for r in result.rows:
        assert r["scenarios"] == 2
        for key in ("foot_sliding_mps.walking", "foot_sliding_mps.puppetry", "clip_foot_sliding_mps.walking",
                    "puppetry_foot_slide_cmps.p95", "seam_ratio_max", "transition_ratio_max"):
            assert math.isfinite(r[key]), key
        assert "foot_sliding_mps" not in r
        assert r["transition_ratio_max"] >= r["transition_ratio"]
        # the two copies replay alike, so both or neither slide over their clips
        assert r["sliding_over_clips"] == 2 * (r["foot_sliding_mps.walking"] > r["clip_foot_sliding_mps.walking"])
    assert result.rows[0]["foot_sliding_mps.walking"] < result.rows[1]["foot_sliding_mps.walking"]
    assert result.rows[0]["footlock.swing_clearance"] == 0.05
    bad = _write(tmp_path, '[data]\nscenarios = ["replay:none/*.csv"]\n[objective]\nname = "ticks"\n'
                           '[grid]\n"walk.T" = [1.0]')
    assert main(["sweep", str(bad)]) == 2
    assert "replay:none/*.csv: no recording matches it" in capsys.readouterr().err


@pytest.mark.realdata
@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="ray is not installed (the optional extra: pip install 'wipnav[ray]'; CI installs it)")
def test_a_sweep_on_a_local_ray_gives_exactly_the_pools_table(small):
    sweep, pooled, _ = small
    on_ray = sw.run_sweep(sweep, sw.ray_executor(None, 2))
    assert _plain(on_ray.rows) == _plain(pooled.rows)
    assert on_ray.csv() == pooled.csv()


def test_ray_missing_is_one_line_naming_the_extra(monkeypatch):
    import sys

    from game.errors import WipnavError

    monkeypatch.setitem(sys.modules, "ray", None)          # import ray raises ImportError
    with pytest.raises(WipnavError, match=r"pip install 'wipnav\[ray\]'"):
        sw.ray_jobs(abs, [1, 2])
