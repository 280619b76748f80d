"""Parameter sweeps: a set of settings x recordings or scenarios x an objective (`wipnav sweep`).

    from game.sweep import load_sweep, run_sweep
    sweep = load_sweep("my-sweep.toml")
    result = run_sweep(sweep, jobs=2)          # or ray="auto" / ray="" (a local Ray)
    result.rows                                # one dict per settings point, sorted by the objective
    result.markdown(), result.csv()

A sweep file (TOML, format 1; docs/sweeps.md):

    format = 1
    name = "knee cue"
    [data]
    recordings = ["../shared/data/kinect/kinder-gator-dev"]    # labelled folders or files (relative
    # scenarios = ["straight", "curve"]                        #   to this file), or scenarios
    # duration = 10.0                                          #   (cut short to 10 s)
    mode = "adaptive"                                          # the preset the settings go onto
    cv = "participant"                                         # recordings: score each person unseen
    [objective]
    name = "targets_met"                                       # FIGURES (recordings) or a metric
    goal = "max"                                               # max | min
    [grid]                                                     # every combination, in this order
    "contact.knee_fraction" = [0.3, 0.4]
    "walk.T" = [1.5, 2.0]
    [[points]]                                                 # and/or a list of points
    "walk.start_rule" = "lift"

A setting is any SimConfig field by section ("walk.T", "splice.max_time_scale"; "dt"), checked
as a scenario's [settings] is. Recordings are scored as `wipnav eval` scores them
(game.analysis.evaluate's pieces, summarize and target_rows); with cv = "participant" as `wipnav
eval --cv participant` does (game.recogniser.harvest's jobs, cross_validate, then each participant's
recordings with the verifier fitted without them), for the points whose start rule is the
verified one. Scenarios are run as `wipnav run` runs them (the settings over the scenario's own),
their numeric metrics averaged over the scenarios that have them (a stop latency needs a stop).

Every (point, recording) is one job, and all of a phase's jobs go to one executor: the local
process pool (game.analysis.run_jobs) or a Ray cluster (`ray_jobs`). A job is a pure function of
its arguments, so the table is the same on either, with any number of workers.
"""

from __future__ import annotations

import csv
import glob
import io
import itertools
import math
import tomllib
from collections.abc import Callable, Sequence  # noqa: TC003
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from game import analysis as an
from game.errors import InputError, WipnavError

FORMAT = 1

# The figures a sweep over labelled recordings reports, each from game.analysis.Summary (or
# target_rows): name -> (what, the better direction).
FIGURES: dict[str, tuple[str, str]] = {
    "targets_met": ("the recognition issue's targets met (analysis.target_rows)", "max"),
    "detected": ("share of walking/running in place that moved (Kinder-Gator)", "max"),
    "msr_detected": ("share of MSR jogging in place that moved", "max"),
    "false_starts": ("share of every negative recording that moved", "min"),
    "still": ("false starts, no-motion actions", "min"),
    "hard": ("false starts, hard actions", "min"),
    "wide_still": ("false starts, the wide set's no-motion actions", "min"),
    "wide_legs": ("false starts, the wide set's actions with the legs", "min"),
    "msr_other": ("false starts, MSR's other actions", "min"),
    "longest_false_start_s": ("the longest span of forward motion in any negative (s)", "min"),
    "latency_median_s": ("start latency after the first lift, median (s)", "min"),
    "latency_p90_s": ("start latency, 90th percentile (s)", "min"),
    "stop_median_s": ("stop latency after the last landing, median (s)", "min"),
}
# scenario metrics that are no result of the settings (wall_s: the machine's) or not numbers
SCENARIO_SKIP = ("wall_s",)


class SweepError(InputError):
    """An invalid sweep file."""


@dataclass(frozen=True)
class Sweep:
    """A loaded, validated sweep (module docstring)."""

    name: str
    points: tuple[dict[str, Any], ...]         # {"walk.T": 1.5, ...} each, in the file's order
    objective: str
    goal: str                                  # "max" | "min"
    recordings: tuple[str, ...] = ()           # labelled recordings (absolute paths), sorted per folder
    scenarios: tuple[Any, ...] = ()            # game.scenario.Scenario
    mode: str = "adaptive"
    cv: str = "none"
    description: str = ""
    path: str = ""
    keys: tuple[str, ...] = field(default=())  # the settings swept, in order

    @property
    def kind(self) -> str:
        return "recordings" if self.recordings else "scenarios"


def setting_table(point: dict[str, Any]) -> dict[str, Any]:
    """{"walk.T": 1.5, "dt": 0.02} as SimConfig.with_overrides' nested table."""
    table: dict[str, Any] = {}
    for key, value in point.items():
        section, _, name = key.partition(".")
        if name:
            table.setdefault(section, {})[name] = value
        else:
            table[section] = value
    return table


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; SweepError (one line, naming the file) if it is not one."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SweepError(path, f"cannot read the sweep file: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise SweepError(path, "not UTF-8 text") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(path, f"invalid TOML: {e}") from None
    return sweep_from_dict(data, path)


def sweep_from_dict(data: dict[str, Any], path: str | Path = "<sweep>") -> Sweep:  # noqa: C901 (one check each)
    base = Path(path).parent if str(path) != "<sweep>" else Path.cwd()

    def fail(reason: str) -> SweepError:
        return SweepError(path, reason)

    known = {"format", "name", "description", "data", "objective", "grid", "points"}
    if unknown := sorted(set(data) - known):
        raise fail(f"unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    if data.get("format", FORMAT) != FORMAT:
        raise fail(f"format {data.get('format')!r}: this wipnav reads format {FORMAT}")
    d = data.get("data")
    if not isinstance(d, dict):
        raise fail("needs a [data] table with recordings or scenarios")
    if unknown := sorted(set(d) - {"recordings", "scenarios", "mode", "cv", "duration"}):
        raise fail(f"unknown key data.{unknown[0]} (known: recordings, scenarios, mode, cv, duration)")
    if ("recordings" in d) == ("scenarios" in d):
        raise fail("[data] takes recordings or scenarios (one of them)")
    mode, cv = d.get("mode", "adaptive"), d.get("cv", "none")
    if mode not in an.MODES:
        raise fail(f"data.mode must be one of {', '.join(an.MODES)}, not {mode!r}")
    if cv not in ("none", "participant"):
        raise fail(f"data.cv must be 'none' or 'participant', not {cv!r}")
    items = d.get("recordings", d.get("scenarios"))
    if not isinstance(items, list) or not items or not all(isinstance(x, str) for x in items):
        raise fail("data.recordings / data.scenarios must be a non-empty list of strings")
    recordings: list[str] = []
    scenarios: list[Any] = []
    if "recordings" in d:
        recordings = _recordings(items, base, fail)
    else:
        if cv != "none":
            raise fail("data.cv is for recordings (scenarios have no participants)")
        scenarios = _scenarios(items, base, fail)
        if "duration" in d:
            limit = d["duration"]
            if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0:
                raise fail(f"data.duration must be a positive number of seconds, not {limit!r}")
            scenarios = [sc.replace(duration=min(sc.duration, float(limit))) for sc in scenarios]
    if "duration" in d and recordings:
        raise fail("data.duration is for scenarios (a recording is analysed whole)")
    points = _points(data, fail)
    o = data.get("objective", {})
    if not isinstance(o, dict) or "name" not in o:
        raise fail("needs an [objective] table with a name (" + ", ".join(FIGURES) + ", or a scenario metric)")
    name = o["name"]
    names = FIGURES if recordings else _scenario_figures()
    if name not in names:
        raise fail(f"unknown objective {name!r} (known: {', '.join(names)})")
    goal = o.get("goal", FIGURES[name][1] if name in FIGURES else "min")
    if goal not in ("max", "min"):
        raise fail(f"objective.goal must be 'max' or 'min', not {goal!r}")
    keys = tuple(dict.fromkeys(k for p in points for k in p))
    return Sweep(str(data.get("name") or Path(path).stem), tuple(points), name, goal, tuple(recordings),
                 tuple(scenarios), mode, cv, str(data.get("description", "")), str(path), keys)


def _recordings(items: list[str], base: Path, fail: Callable[[str], SweepError]) -> list[str]:
    out: list[str] = []
    for item in items:
        p = Path(item) if Path(item).is_absolute() else base / item
        if p.is_dir():
            found = sorted(x for x in p.rglob("*") if x.is_file() and an.label_recording(x) is not None)
            if not found:
                raise fail(f"{item}: no labelled recordings in it (Kinder-Gator or MSR Action3D names)")
            out += [str(x.resolve()) for x in found]
        elif p.is_file():
            if an.label_recording(p) is None:
                raise fail(f"{item}: not a labelled recording's name (Kinder-Gator or MSR Action3D)")
            out.append(str(p.resolve()))
        else:
            raise fail(f"{item}: no such folder or file")
    return out


def _scenarios(items: list[str], base: Path, fail: Callable[[str], SweepError]) -> list[Any]:
    """Shipped scenarios by name, scenario files, and "replay:PATTERN": every recording the glob
    pattern matches (relative to the sweep file), each replayed in the corridor as `wipnav run
    replay:FILE` runs it (game.scenario.scenario_for)."""
    from game.scenario import load_scenario, scenario_for

    out = []
    for item in items:
        if item.startswith("replay:"):
            pattern = Path(item.removeprefix("replay:"))
            found = sorted(Path(p) for p in glob.glob(str(pattern if pattern.is_absolute() else base / pattern),
                                                      recursive=True) if Path(p).is_file())
            if not found:
                raise fail(f"{item}: no recording matches it")
            out += [scenario_for(f"replay:{p.resolve()}") for p in found]
            continue
        local = base / item
        out.append(load_scenario(local if local.suffix == ".toml" and local.is_file() else item))
    return out


# figures of a scenario sweep's row besides the metrics' means: the continuity ratios' worst (a
# ratio over 1 is a pop, which a mean over the scenarios hides) and the runs whose walking slides
# more than its clips as the blend played them (issue 21's target, per run)
SCENARIO_EXTRA = {
    "seam_ratio_max": ("the largest seam_ratio of the scenarios", "min"),
    "transition_ratio_max": ("the largest transition_ratio of the scenarios", "min"),
    "sliding_over_clips": ("scenarios whose walking foot sliding is over their clips' own", "min"),
}


def _scenario_figures() -> dict[str, tuple[str, str]]:
    from game.scenario import METRIC_KEYS, METRIC_PARTS

    figures = {"expectations_met": ("scenarios whose [expect]ations are all met", "max")}
    for k in METRIC_KEYS:
        if k in SCENARIO_SKIP:
            continue
        parts = METRIC_PARTS.get(k, ())
        if parts is None:           # (a table of any parts: the actions played)
            continue
        for name in [f"{k}.{p}" for p in parts] or [k]:
            figures[name] = (f"{name}, the mean over the scenarios", "min")
    figures.update(SCENARIO_EXTRA)
    return figures


def _points(data: dict[str, Any], fail: Callable[[str], SweepError]) -> list[dict[str, Any]]:
    from game.config import SimConfig

    grid = data.get("grid", {})
    listed = data.get("points", [])
    if not isinstance(grid, dict) or not isinstance(listed, list):
        raise fail("grid must be a table of lists and points a list of tables ([[points]])")
    points: list[dict[str, Any]] = []
    if grid:
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise fail(f"grid.{key} must be a non-empty list of values")
        keys = list(grid)
        points += [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]
    for i, p in enumerate(listed):
        if not isinstance(p, dict):
            raise fail(f"points[{i}] must be a table of settings")
        points.append(_flatten(p))
    if not points:
        raise fail("needs settings to sweep: a [grid] table or [[points]]")
    for p in points:
        try:
            SimConfig().with_overrides(setting_table(p), "<point>")
        except WipnavError as e:
            raise fail(str(e).removeprefix("<point>: ")) from None
    return points


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """[[points]] written as nested tables (walk = { T = 1.5 }) or dotted keys, flattened."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


# -- running -----------------------------------------------------------------------------------------

Executor = Callable[[Callable[[Any], Any], list, Callable[[int, int], None] | None], list]


def pool_executor(jobs: int) -> Executor:
    """The local process pool of `jobs` workers (game.analysis.run_jobs)."""
    def run(fn, work, progress):
        return an.run_jobs(fn, work, jobs, progress)
    return run


def ray_executor(address: str | None, jobs: int | None = None) -> Executor:
    """A Ray cluster at `address` ("auto", "ray://HOST:PORT", "HOST:PORT"); None or "": a local Ray
    started for the sweep with `jobs` CPUs (every core when None)."""
    def run(fn, work, progress):
        return ray_jobs(fn, work, address, progress, jobs)
    return run


def ray_jobs(fn: Callable[[Any], Any], work: Sequence[Any], address: str | None = None,
             progress: Callable[[int, int], None] | None = None, cpus: int | None = None) -> list:
    """[fn(w) for w in work] as Ray tasks, in input order; progress(done, total) as they finish.

    Connects to the cluster at `address`, or starts a local Ray (of `cpus` CPUs) and stops it
    after. `fn` must be a module-level function of an installed package (the workers import it),
    and the paths in `work` must be visible to every node (absolute; a shared file system or the
    same checkout on each)."""
    try:
        import ray
    except ImportError:
        raise WipnavError("--ray needs Ray, an optional extra: pip install 'wipnav[ray]'") from None
    total = len(work)
    if not total:
        return []
    started = not ray.is_initialized()
    if started:
        import logging

        options: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING,
                                   "log_to_driver": False}
        if address:
            options["address"] = address
        else:
            options["num_cpus"] = cpus
        try:
            ray.init(**options)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise WipnavError(f"ray {address or '(local)'}: cannot start or reach the cluster: {e}") from None
    try:
        task = ray.remote(fn)
        refs = [task.remote(w) for w in work]
        index = {ref: i for i, ref in enumerate(refs)}
        results: list[Any] = [None] * total
        pending, done = list(refs), 0
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                results[index[ref]] = ray.get(ref)
                done += 1
                if progress is not None:
                    progress(done, total)
        return results
    finally:
        if started:
            ray.shutdown()


@dataclass
class SweepResult:
    """A sweep's table: one row per point ({"point": i, settings..., figures...}), sorted by the
    objective (the better first; ties and NaN in the file's order, NaN last)."""

    sweep: Sweep
    rows: list[dict[str, Any]]
    columns: list[str]

    def csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([_csv_value(r.get(c)) for c in self.columns])
        return out.getvalue()

    def markdown(self) -> str:
        """The table as markdown, without the figures no row has (the CSV keeps every column)."""
        s = self.sweep
        head = [f"Sweep `{s.name}`: {len(s.points)} points x {len(s.recordings or s.scenarios)} {s.kind}"
                + (f" ({s.mode}" + (", cross-validated by participant" if s.cv == "participant" else "") + ")"
                   if s.recordings else "")
                + f", sorted by {s.objective} ({s.goal}).", ""]
        shown = [c for c in self.columns
                 if c in ("point", *s.keys) or any(_md_value(r.get(c)) != "-" for r in self.rows)]
        lines = ["| " + " | ".join(shown) + " |", "|" + "|".join("---:" for _ in shown) + "|"]
        lines += ["| " + " | ".join(_md_value(r.get(c)) for c in shown) + " |" for r in self.rows]
        return "\n".join(head + lines) + "\n"


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


def _md_value(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def run_sweep(sweep: Sweep, executor: Executor | None = None,
              progress: Callable[[str], Callable[[int, int], None] | None] | None = None) -> SweepResult:
    """Every point of the sweep over its data, scored (module docstring); `executor` runs each
    phase's jobs (default: one process); progress(label) gives a phase's progress callback."""
    executor = executor or pool_executor(1)
    bar = progress or (lambda _label: None)
    if sweep.recordings:
        figures = _recording_figures(sweep, executor, bar)
    else:
        figures = _scenario_results(sweep, executor, bar)
    rows = [{"point": i + 1, **{k: p.get(k) for k in sweep.keys}, **f}
            for i, (p, f) in enumerate(zip(sweep.points, figures, strict=True))]
    columns = ["point", *sweep.keys, *dict.fromkeys(k for f in figures for k in f)]
    rows = sort_rows(rows, sweep.objective, sweep.goal)
    return SweepResult(sweep, rows, columns)


def sort_rows(rows: list[dict[str, Any]], objective: str, goal: str) -> list[dict[str, Any]]:
    """The rows by the objective, the better first; NaN (or missing) last; ties as they came."""
    def key(r: dict[str, Any]) -> tuple:
        v = r.get(objective)
        v = float(v) if isinstance(v, (int, float)) else math.nan
        return (0, -v if goal == "max" else v) if math.isfinite(v) else (1, 0.0)
    return sorted(rows, key=key)


def _tables(sweep: Sweep) -> list[dict[str, Any]]:
    return [an.merge_settings(an.MODES[sweep.mode], setting_table(p)) for p in sweep.points]


def _recording_figures(sweep: Sweep, executor: Executor, bar) -> list[dict[str, Any]]:
    """Per point, the eval's figures over the sweep's recordings (cross-validated where asked)."""
    from game.config import SimConfig

    labelled = an.labelled_paths(sweep.recordings)
    tables = _tables(sweep)
    cv = [sweep.cv == "participant" and SimConfig().with_overrides(t).walk.start_rule == "verified" for t in tables]
    verifiers: dict[int, dict[str, tuple[dict, dict]]] = {}
    if any(cv):
        verifiers = _cross_validated(labelled, tables, cv, executor, bar)
    work = [(path, tables[i], (), *(verifiers[i][lab[0]] if cv[i] else (None, None)))
            for i in range(len(tables)) for path, lab in labelled]
    analyses = executor(an._analyze_job, work, bar("recordings"))  # noqa: SLF001
    n = len(labelled)
    return [summary_figures(an.summarize(an.outcomes_of(labelled, analyses[i * n:(i + 1) * n])))
            for i in range(len(tables))]


def _cross_validated(labelled: list, tables: list[dict], cv: list[bool], executor: Executor,
                     bar) -> dict[int, dict[str, tuple[dict, dict]]]:
    """{point: {participant: (the verifier, the jump and kick models) fitted without them, as
    JSON}} for the points to cross-validate: `wipnav eval --cv participant`'s procedure
    (game.recogniser.harvest's jobs, then cross_validate and cross_validate_actions, one job per
    point)."""
    from game import recogniser as rc

    points = [i for i, c in enumerate(cv) if c]
    work = [(path, tables[i]) for i in points for path, _ in labelled]
    harvests = executor(rc._harvest_job, work, bar("decision points"))  # noqa: SLF001
    n = len(labelled)
    folds = executor(_folds_job, [harvests[k * n:(k + 1) * n] for k in range(len(points))], bar("cross-validation"))
    return dict(zip(points, folds, strict=True))


def _folds_job(harvests: list) -> dict[str, tuple[dict, dict]]:
    """game.recogniser.cross_validate and cross_validate_actions of one point's harvests, each
    participant's verifier and action models as their JSON documents."""
    from game import recogniser as rc
    from game.motion import actions as ac

    try:
        folds = rc.cross_validate(harvests)
        actions = rc.cross_validate_actions(harvests)
    except ValueError as e:             # a fold without stepping or without other actions
        raise WipnavError(f"cross-validation by participant: {e}") from None
    return {p: (v.to_json(), ac.models_json(actions[p])) for p, v in folds.items()}


def summary_figures(s: an.Summary) -> dict[str, Any]:
    """FIGURES of one evaluation's Summary."""
    negatives = [s.still, s.hard, s.wide_still, s.wide_legs, s.msr_other]
    neg_n = sum(c.n for c in negatives)
    rows = an.target_rows(s)
    return {
        "targets_met": sum(met for *_, met in rows), "targets": len(rows),
        "detected": s.detected.rate, "msr_detected": s.msr_detected.rate,
        "false_starts": sum(c.k for c in negatives) / neg_n if neg_n else math.nan,
        "still": s.still.rate, "hard": s.hard.rate, "wide_still": s.wide_still.rate,
        "wide_legs": s.wide_legs.rate, "msr_other": s.msr_other.rate,
        "longest_false_start_s": float(s.longest_false_start), "latency_median_s": s.latency_median,
        "latency_p90_s": s.latency_p90, "stop_median_s": s.stop_median,
    }


def _scenario_results(sweep: Sweep, executor: Executor, bar) -> list[dict[str, Any]]:
    """Per point, the scenarios run with its settings over their own: the mean of each numeric
    metric over the scenarios, and how many met their expectations."""
    tables = [setting_table(p) for p in sweep.points]
    work = [sc.replace(config=sc.config.with_overrides(t, "<point>")) for t in tables for sc in sweep.scenarios]
    results = executor(_scenario_job, work, bar("scenarios"))
    n = len(sweep.scenarios)
    out = []
    for i in range(len(tables)):
        group = results[i * n:(i + 1) * n]
        row: dict[str, Any] = {"expectations_met": sum(ok for _, ok in group), "scenarios": n}
        for key in dict.fromkeys(k for m, _ in group for k in m):
            values = [m[key] for m, _ in group if key in m and math.isfinite(m[key])]
            row[key] = float(np.mean(values)) if values else math.nan     # (over the scenarios that have it)
        for key in ("seam_ratio", "transition_ratio"):
            values = [m[key] for m, _ in group if math.isfinite(m.get(key, math.nan))]
            row[f"{key}_max"] = float(max(values)) if values else math.nan
        row["sliding_over_clips"] = sum(
            m.get("foot_sliding_mps.walking", math.nan) > m.get("clip_foot_sliding_mps.walking", math.nan)
            for m, _ in group)          # (NaN on either side compares False: a run that never walked)
        out.append(row)
    return out


def _scenario_job(scenario) -> tuple[dict[str, Any], bool]:
    """One scenario run (game.scenario.run_scenario): its metrics less the machine's (wall_s), the
    tables of figures by part ("foot_sliding_mps.walking": scenario.METRIC_PARTS) and without the
    other non-numeric ones, and whether its expectations were met."""
    from game.scenario import METRIC_PARTS, run_scenario

    result = run_scenario(scenario)
    metrics = {}
    for k, v in result.metrics.items():
        if k in SCENARIO_SKIP:
            continue
        if isinstance(v, dict) and METRIC_PARTS.get(k):
            metrics.update({f"{k}.{p}": math.nan if v.get(p) is None else float(v[p]) for p in METRIC_PARTS[k]})
        elif v is None or isinstance(v, (bool, int, float)):
            metrics[k] = math.nan if v is None else float(v)
    return metrics, result.ok


# -- writing -----------------------------------------------------------------------------------------

def save_sweep(result: SweepResult, out_dir: str | Path) -> list[Path]:
    """sweep.csv, sweep.md and sweep.png (the objective over the settings) into out_dir."""
    from game.paths import output_folder

    out = output_folder(out_dir)
    paths = [out / "sweep.csv", out / "sweep.md", out / "sweep.png"]
    paths[0].write_text(result.csv(), encoding="utf-8")
    paths[1].write_text(result.markdown(), encoding="utf-8")
    plot_sweep(result, paths[2])
    return paths


def plot_sweep(result: SweepResult, path: str | Path) -> None:
    """The objective against the first swept setting, a line per value of the second (one or two
    numeric settings); else a bar per point, in the table's order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result.sweep
    keys = list(s.keys)
    rows = sorted(result.rows, key=lambda r: r["point"])
    numeric = bool(keys) and all(isinstance(r.get(keys[0]), (int, float)) and not isinstance(r.get(keys[0]), bool)
                                 for r in rows)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    if numeric and len(keys) <= 2:
        groups: dict[Any, list] = {}
        for r in rows:
            groups.setdefault(r.get(keys[1]) if len(keys) == 2 else None, []).append(r)
        for g, rs in groups.items():
            rs = sorted(rs, key=lambda r: r[keys[0]])
            ax.plot([r[keys[0]] for r in rs], [_num(r.get(s.objective)) for r in rs], marker="o",
                    label=None if g is None else f"{keys[1]} = {g}")
        ax.set_xlabel(keys[0])
        if len(groups) > 1:
            ax.legend()
    else:
        ordered = result.rows
        ax.bar(range(len(ordered)), [_num(r.get(s.objective)) for r in ordered])
        ax.set_xticks(range(len(ordered)), [f"#{r['point']}" for r in ordered])
        ax.set_xlabel("point (the table's order)")
    ax.set_ylabel(f"{s.objective} ({'higher' if s.goal == 'max' else 'lower'} is better)")
    ax.set_title(f"sweep {s.name}")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _num(v: Any) -> float:
    return float(v) if isinstance(v, (int, float)) and v is not None else math.nan
