#!/usr/bin/env python3
"""Issue 21's before/after figures: the standing feet and the foot sliding of every shipped
scenario and of replays of the Kinder-Gator walk- and run-in-place recordings.

    .venv/bin/python tools/grounding_figures.py OUT.json [--ungrounded] [--ladder] [NAME | replay:FILE ...]

Without names: the shipped scenarios and the 32 dev recordings (../shared/data/kinect/
kinder-gator-dev/*/*in-place*.csv, each replayed in the corridor); `--ladder` adds the 8
"climb an imaginary ladder" recordings (alternating knee lifts that walk): the "48 runs" the
docs compare. Per run: the planted feet's
speed while not walking (the user's contacts, median and 95th percentile, cm/s), the same over
soles under 1 cm (the measure issue 21 was filed with), foot sliding per state (Zhang et al.
2018; and the clips' own, where the code has it), seam and transition ratios, phase, steady
speed RMSE. The figures are computed from the trace here, so the same script measures another
commit of the code (PYTHONPATH=its tree): docs/scenarios.md's "before" column is commit ad81b1e.
`--ungrounded`: FootLockSettings.grounded off (where the code has it).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SLIDE_HEIGHT = 0.025
KEYS = ("seam_ratio", "transition_ratio", "phase_error_frames", "phase_error_detected_frames", "speed_rmse_steady_mps",
        "upper_body_max_error_deg", "stance_drift_cm", "skating_ratio_planted", "start_latency_s", "stop_latency_s")


def _sliding(sole: np.ndarray, dt: float, pick: np.ndarray) -> float | None:
    from game.motion import metrics

    v = metrics.horizontal_speed(sole, dt)
    h = sole[..., 1]
    s = np.where(h < SLIDE_HEIGHT, v * (2.0 - np.exp2(h / SLIDE_HEIGHT)), 0.0)
    pick = pick.copy()
    pick[0] = False
    return float(np.mean(s[pick])) if pick.any() else None


def _quiet(trace) -> np.ndarray:
    """(F,) bool: the ticks no action plays over the pose, as metrics.json counts them
    (game.trace.acting); every tick for a commit that has no actions."""
    try:
        from game.trace import acting
    except ImportError:
        return np.ones(len(trace), dtype=bool)
    return ~acting(trace) if getattr(trace, "action_weight", None) is not None else np.ones(len(trace), dtype=bool)


def figures(trace, m: dict) -> dict:
    """The figures of one run's trace and metrics. The ticks an action plays over the pose are
    left out, as metrics.json leaves them out (a jump's or a kick's feet are its clip's)."""
    from game.motion import metrics

    v = 100.0 * metrics.horizontal_speed(trace.feet, trace.dt)
    quiet = _quiet(trace)
    pup = (trace.state == "puppetry") & quiet
    held = trace.in_contact & pup[:, None]
    held[1:] &= held[:-1]
    held[0] = False
    low = (trace.feet[..., 1] < 0.01) & pup[:, None]
    low[1:] &= pup[:-1, None]
    low[0] = False
    out: dict = {}
    for name, sel in (("planted", held), ("low", low)):
        out[f"{name}_med"] = float(np.median(v[sel])) if sel.any() else None
        out[f"{name}_p95"] = float(np.percentile(v[sel], 95)) if sel.any() else None
    for state in ("puppetry", "walking", "running"):
        out[f"slide_{state}"] = _sliding(trace.feet, trace.dt, (trace.state == state) & quiet)
    own = getattr(trace, "clip_sliding", None)
    for state in ("walking", "running"):
        x = own[(trace.state == state) & np.isfinite(own)] if own is not None else np.zeros(0)
        out[f"clip_{state}"] = float(x.mean()) if len(x) else None
    out.update({k: m.get(k) for k in KEYS})
    out["ticks"] = len(trace)
    return out


def scenario_of(name: str):
    """game.scenario.scenario_for's, written out: the commits this script also measures
    (PYTHONPATH=TREE, the docs' "before") predate it."""
    from game.scenario import load_scenario, scenario_from_dict

    if name.startswith("replay:"):
        return scenario_from_dict({"format": 1, "name": "replay", "level": "corridor", "duration": 60.0,
                                   "source": {"spec": name}})
    return load_scenario(name)


def main(argv: list[str]) -> int:
    from game.scenario import run_scenario, shipped_scenarios

    if not argv or argv[0].startswith("-"):
        print(__doc__, file=sys.stderr)  # noqa: T201
        return 2
    out_path, names = Path(argv[0]), [a for a in argv[1:] if a not in ("--ungrounded", "--ladder")]
    if not names:
        dev = ROOT.parent / "shared" / "data" / "kinect" / "kinder-gator-dev"
        names = shipped_scenarios() + [f"replay:{p}" for p in sorted(dev.glob("*/*in-place*.csv"))]
        if "--ladder" in argv:
            names += [f"replay:{p}" for p in sorted(dev.glob("*/*Climb-and-imaginary-ladder*.csv"))]
    results = {}
    for name in names:
        sc = scenario_of(name)
        if "--ungrounded" in argv:
            cfg = sc.config
            sc = sc.replace(config=dataclasses.replace(cfg, footlock=dataclasses.replace(cfg.footlock, grounded=False)))
        r = run_scenario(sc)
        results[name] = figures(r.trace, r.metrics)
        shown = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in results[name].items()}
        print(Path(name).name[:40], shown, flush=True)  # noqa: T201
    out_path.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
