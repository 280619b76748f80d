#!/usr/bin/env python3
"""Where a scenario's walking foot sliding comes from (issue 21's unmet target).

    .venv/bin/python tools/sliding_phases.py [SCENARIO | replay:FILE ...]      (default: every shipped one)

Runs each scenario headless and splits metrics.json's `foot_sliding_mps["walking"]` (SPEC §4 (b),
game.motion.metrics.foot_sliding) by where it is made:
- steady: the splice weight at 1 and no walk <-> run crossfade, against the fades (weight < 1),
  split into the fade ins (a target speed asked for) and the fade outs (none), and the
  crossfades;
- on the steady ticks, the feet shown planted (Gait.contacts) and the free ones, the tick a plant
  begins, and the four ticks before one (the landing's approach);
- the pose before foot locking (Trace.feet_animated) and the clips' own figure as the blend
  played them (Trace.clip_sliding), also times the playback rate (the floor the splice is held
  to is the clips as captured, at rate 1; the splice plays them at the user's cadence);
- on the steady ticks, by the foot lock's state (FootLock, read on each tick): locked, released
  and still held at full weight (the release hold), gliding back onto the animation (the lock's
  weight between 0 and 1), and free (the approach's four ticks, and the rest).

Each contribution is its share of the walking figure (they add up to it), in m/s. It measures;
it changes nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from components.splice import FootLock  # noqa: E402
from game.errors import WipnavError  # noqa: E402
from game.motion import metrics  # noqa: E402
from game.scenario import run_scenario, scenario_for, shipped_scenarios  # noqa: E402
from game.trace import acting  # noqa: E402

BEFORE = 4      # ticks before a plant counted as its approach


def sliding(feet: np.ndarray, dt: float) -> np.ndarray:
    """(F, 2) each foot-tick's term of metrics.foot_sliding (0 on frame 0)."""
    v = metrics.horizontal_speed(feet, dt)
    h = feet[..., 1]
    s = np.where(h < metrics.SLIDE_HEIGHT, v * (2.0 - np.exp2(h / metrics.SLIDE_HEIGHT)), 0.0)
    s[0] = 0.0
    return s


def ticks_to_plant(planted: np.ndarray) -> np.ndarray:
    """(F, 2) ticks until each foot's next planted tick (0 on one; large where none follows)."""
    out = np.full(planted.shape, 10**6)
    nxt = np.full(planted.shape[1], 10**6)
    for i in range(len(planted) - 1, -1, -1):
        nxt = np.where(planted[i], 0, nxt + 1)
        out[i] = nxt
    return out


def phases(name: str) -> dict[str, float]:
    """The split of one scenario's walking foot sliding (m/s; see the module docstring)."""
    states: list[tuple[np.ndarray, np.ndarray]] = []

    def lock_state(sim) -> None:
        lock = sim.get(FootLock)
        states.append((np.array(lock.locked, dtype=bool), np.array(lock.weight, dtype=float)))

    tr = run_scenario(scenario_for(name), on_tick=lock_state).trace
    locked, weight = (np.array(a) for a in zip(*states, strict=True))
    return phases_of(tr, locked, weight)


GLIDING = 1e-3      # a released foot's lock weight above this (and under 1): still gliding back


def phases_of(tr, locked: np.ndarray | None = None, weight: np.ndarray | None = None) -> dict[str, float]:
    """The split of a run's walking foot sliding (m/s), from its trace, and by the foot lock's
    state where `locked` and `weight` ((F, 2): FootLock's on each tick) are given."""
    # (as metrics.json's figure: not the ticks an action's clip plays over the legs)
    walking = (tr.state == "walking") & ~acting(tr)
    walking[0] = False
    n = 2 * walking.sum()
    s, planted = sliding(tr.feet, tr.dt), np.asarray(tr.mocap_contacts, dtype=bool)
    steady = walking & (tr.weight >= 0.999) & (tr.crossfade == "")
    fading = walking & (tr.weight < 0.999)
    begins = planted & ~np.vstack([np.zeros((1, 2), bool), planted[:-1]])
    approach = ~planted & (ticks_to_plant(planted) <= BEFORE)

    def share(ticks: np.ndarray, feet: np.ndarray | None = None) -> float:
        pick = ticks[:, None] & (np.ones_like(planted) if feet is None else feet)
        return float(s[pick].sum() / n)

    def mean(x: np.ndarray, ticks: np.ndarray) -> float:
        return float(np.nanmean(x[ticks])) if ticks.any() else float("nan")

    by_lock = {}
    if locked is not None:
        held = ~locked & (weight >= 1.0)
        gliding = ~locked & (weight > GLIDING) & (weight < 1.0)
        free = ~locked & ~held & ~gliding
        by_lock = {"steady locked": share(steady, locked), "steady held at release": share(steady, held),
                   "steady gliding back": share(steady, gliding),
                   "steady free, approach": share(steady, free & approach),
                   "steady free, rest": share(steady, free & ~approach)}
    return {
        "walking": float(s[walking].sum() / n), "clips": mean(tr.clip_sliding, walking),
        "steady": share(steady), "fades": share(fading),
        "fade ins": share(fading & (tr.target_speed > 0.0)), "fade outs": share(fading & ~(tr.target_speed > 0.0)),
        "crossfades": share(walking & (tr.weight >= 0.999) & (tr.crossfade != "")),
        "steady planted, held": share(steady, planted & ~begins), "steady plant begins": share(steady, begins),
        "steady approach": share(steady, approach), "steady free, other": share(steady, ~planted & ~approach),
        "steady alone": mean(s.mean(axis=1), steady),
        "steady before locking": mean(sliding(tr.feet_animated, tr.dt).mean(axis=1), steady),
        "steady clips": mean(tr.clip_sliding, steady), "steady clips x rate": mean(tr.clip_sliding * tr.rate, steady),
        "steady rate": mean(tr.rate, steady), "fade ticks": float(fading.sum()),
    } | by_lock


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*",
                    help="shipped scenario names, files, or replay:FILE (a recording in the corridor; "
                         "default: all shipped)")
    names = ap.parse_args(argv).scenarios or shipped_scenarios()
    try:
        rows = {name: phases(name) for name in names}
    except WipnavError as e:            # a bad scenario or recording: one line, as the CLI does
        sys.stderr.write(f"sliding_phases: {e}\n")
        return 2
    keys = list(next(iter(rows.values())))
    lines = ["| scenario | " + " | ".join(keys) + " |", "|---|" + "---:|" * len(keys)]
    lines += [f"| {Path(name).name} | " + " | ".join(f"{r[k]:.4g}" for k in keys) + " |" for name, r in rows.items()]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
