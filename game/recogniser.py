"""Fitting the walk verifier from labelled recordings, and its participant-level cross-validation.

    from game.recogniser import harvest, fit_verifier
    hs = harvest(paths, jobs=2)            # every decision point of every labelled recording
    v = fit_verifier(hs)                   # a game.motion.verifier.Verifier (docs/recogniser.md)

The procedure (`fit_verifier`), every step a fixed rule, nothing set by looking at results:

1. *Harvest*: each labelled recording runs through the whole pipeline with the verifier off
   (walk.verifier = "off": the decision points are measured, walking never starts), and every
   decision point is kept with its time, kind and vector (`harvest`).
2. *Labels*: a DP of a walking, running or jogging recording (analysis.POSITIVE) is a positive
   when it lies in the user's stepping, from REF_BEFORE s before SPEC §4's first lift to
   REF_AFTER s after the last landing; a DP of a recording whose action is not walking
   (analysis.NEGATIVE: still, hard, wide, MSR's others) is a negative; the rest (a walking
   recording's standing, the imaginary ladder) is left out.
3. *Envelope*: per ENVELOPE feature, the ENVELOPE_QUANTILE of the positives' values: a DP beyond
   any bound is not walking (a trunk bowed, a foot thrown far, both legs bent at once, ...); and
   the shortest swing, the MIN_SWING_QUANTILE of the positives' finished swings: a DP with a
   shorter one is the contacts' flicker, not a step.
4. *Model*: a logistic regression (scikit-learn, C = LR_C, classes balanced) over the
   standardised, transformed vectors of the labelled DPs inside the envelope.
5. *Thresholds*: per DP kind, just above the highest probability of any negative DP (on the
   data it was fitted on, no recording of another action starts walking), and at least
   MIN_THRESHOLD, the model's own decision boundary.
6. *Confirm time*: steps 3-5 for every lift-DP confirm time of CONFIRM_GRID; the one that
   detects the most walking recordings, then the one with the lowest median start (DP time
   minus the first lift), is kept.

`cross_validate` refits it once per participant on everybody else's DPs.
"""

from __future__ import annotations

import dataclasses
import datetime
from collections.abc import Callable, Iterable, Sequence  # noqa: TC003
from dataclasses import dataclass

import numpy as np

from game import analysis as an
from game.motion import gesture as gs
from game.motion import verifier as vf
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

REF_BEFORE = 0.8          # s before the first lift that may already be stepping (the lift's reference is 4 cm up)
REF_AFTER = 0.1           # s after the last landing
ENVELOPE = tuple(f"{p}{n}" for p in ("a_", "b_") for n in (
    "tilt", "twist", "pitch", "reach", "lat", "fwd", "hip_abd", "other_move", "drop", "rise", "other_hip_flex",
    "other_hip_abd"))
ENVELOPE_QUANTILE = 0.995
# the shortest step: this quantile of the stepping DPs' finished swings (A's, and B's at land
# DPs). Lower than that are the contacts' flickers a standing user's sway makes (one or two frames)
MIN_SWING_QUANTILE = 0.05
LR_C = 0.3
# never start on a DP the model finds less likely walking than not (its balanced decision
# boundary), however far below it every negative of the training data lies: input unlike any of
# it (a synthetic performer's sway) is not walking by default
MIN_THRESHOLD = 0.5


@dataclass(frozen=True, eq=False)
class Harvest:
    """Every decision point of one labelled recording (the verifier off), with its labels."""

    file: str
    participant: str
    action: str
    category: str
    first_lift: float
    last_landing: float
    duration: float
    t: np.ndarray           # (N,) s
    kind: np.ndarray        # (N,) "lift" | "land"
    confirm: np.ndarray     # (N,) s (0 for "land")
    X: np.ndarray           # (N, F) raw DP vectors (verifier.FEATURE_NAMES)

    def labels(self) -> np.ndarray:
        """(N,) 1 positive, 0 negative, -1 left out (module docstring, step 2)."""
        if self.category in an.NEGATIVE:
            return np.zeros(len(self.t), dtype=int)
        if self.category not in an.POSITIVE:
            return np.full(len(self.t), -1, dtype=int)
        lo = self.first_lift - REF_BEFORE if np.isfinite(self.first_lift) else -np.inf
        hi = self.last_landing + REF_AFTER if np.isfinite(self.last_landing) else np.inf
        return np.where((self.t >= lo) & (self.t <= hi), 1, -1)


def _harvest_job(job: tuple[str, dict]) -> Harvest:
    path, table = job
    rows: list[tuple] = []

    def collect(sim) -> None:
        from components.gesture import GestureState

        w = sim.get(GestureState).states.get("walk_in_place")
        if w is not None:
            rows.extend((sim.t, kind, c, x) for kind, c, x, _ in w.dps)

    config = an.config_for(table).with_overrides({"walk": {"start_rule": "verified", "verifier": gs.NO_VERIFIER}},
                                                  "<harvest>")
    from game.sensor.formats import read_recording

    seq = read_recording(path)
    a = an.analyze_sequence(seq, path, config, on_tick=collect)
    participant, action = an.label_recording(path)
    F = len(vf.FEATURE_NAMES)
    return Harvest(path, participant, action, an.category(action), a.first_lift, a.last_landing, a.duration_s,
                   np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=str),
                   np.array([r[2] for r in rows], dtype=float),
                   np.array([r[3] for r in rows], dtype=float).reshape(len(rows), F))


def harvest(paths: Iterable[str | Path], mode: str | dict = "adaptive", jobs: int = 1,
            progress: Callable[[int, int], None] | None = None) -> list[Harvest]:
    """Step 1: the decision points of every labelled recording (an.label_recording), in input order."""
    work = [(str(p), an.MODES[mode] if isinstance(mode, str) else mode) for p in paths
            if an.label_recording(p) is not None]
    return an.run_jobs(_harvest_job, work, jobs, progress)


@dataclass(frozen=True, eq=False)
class _Pool:
    """The DPs of several harvests stacked, with what fitting and scoring need."""

    X: np.ndarray
    y: np.ndarray
    kind: np.ndarray
    confirm: np.ndarray
    t: np.ndarray
    rec: np.ndarray          # (N,) index into `harvests`
    harvests: Sequence[Harvest]


def _pool(harvests: Sequence[Harvest]) -> _Pool:
    F = len(vf.FEATURE_NAMES)
    parts = [(h.X, h.labels(), h.kind, h.confirm, h.t, np.full(len(h.t), i)) for i, h in enumerate(harvests)]
    cat = (lambda k, e: np.concatenate([p[k] for p in parts]) if parts else e)   # noqa: E731
    return _Pool(cat(0, np.zeros((0, F))).reshape(-1, F), cat(1, np.zeros(0, int)), cat(2, np.zeros(0, str)),
                 cat(3, np.zeros(0)), cat(4, np.zeros(0)), cat(5, np.zeros(0, int)), harvests)


def _fit_at(pool: _Pool, confirm: float) -> vf.Verifier | None:
    """Steps 3-5 at one confirm time (None when the data has no positive or no negative DP)."""
    from sklearn.linear_model import LogisticRegression

    use = _at_confirm(pool, confirm)
    pos = use & (pool.y == 1)
    if not pos.any() or not (use & (pool.y == 0)).any():
        return None
    names = list(vf.FEATURE_NAMES)
    envelope = {k: (None, float(np.quantile(pool.X[pos, names.index(k)], ENVELOPE_QUANTILE))) for k in ENVELOPE}
    swings = np.concatenate([pool.X[pos, names.index("a_dur")],
                             pool.X[pos & (pool.kind == "land"), names.index("b_dur")]])
    min_swing = float(np.quantile(swings, MIN_SWING_QUANTILE))
    probe = vf.Verifier(vf.FEATURE_NAMES, np.zeros(len(names)), np.ones(len(names)), np.zeros(len(names)), 0.0,
                        envelope, dict.fromkeys(vf.DP_KINDS, 1.0), confirm, min_swing)
    fit = use & (pool.y >= 0) & probe.inside(pool.X)
    Z = vf.transform(pool.X[fit])
    mean, scale = Z.mean(axis=0), Z.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    lr = LogisticRegression(C=LR_C, class_weight="balanced", max_iter=5000)
    lr.fit((Z - mean) / scale, pool.y[fit])
    model = dataclasses.replace(probe, mean=mean, scale=scale, coef=lr.coef_[0].copy(),
                                intercept=float(lr.intercept_[0]))
    p = model.probability(pool.X)
    threshold = {}
    for k in vf.DP_KINDS:
        neg = use & (pool.y == 0) & (pool.kind == k)
        top = float(p[neg].max()) + 1e-3 if neg.any() else 0.0
        threshold[k] = min(max(top, MIN_THRESHOLD), 1.0)
    return dataclasses.replace(model, threshold=threshold)


_B_DUR = vf.FEATURE_NAMES.index("b_dur")


def _at_confirm(pool: _Pool, confirm: float) -> np.ndarray:
    """The DPs a verifier of this confirm time sees: its lift DPs, and the land DPs whose swing
    lasted at least that long (gesture._decision_points)."""
    return np.where(pool.kind == "land", pool.X[:, _B_DUR] >= confirm - 1e-9, np.isclose(pool.confirm, confirm))


def first_starts(v: vf.Verifier, pool: _Pool) -> dict[int, float]:
    """{recording index: time of its first DP at or above its kind's threshold} under verifier v."""
    use = _at_confirm(pool, v.confirm)
    p = v.probability(pool.X)
    hit = use & (p >= np.array([v.threshold[k] for k in pool.kind]))
    out: dict[int, float] = {}
    for i in np.flatnonzero(hit):
        r = int(pool.rec[i])
        out[r] = min(out.get(r, np.inf), float(pool.t[i]))
    return out


def _training_score(v: vf.Verifier, pool: _Pool) -> tuple[int, float]:
    st = first_starts(v, pool)
    walking = [i for i, h in enumerate(pool.harvests) if h.category in an.POSITIVE]
    lat = [st[i] - pool.harvests[i].first_lift for i in walking if i in st and np.isfinite(pool.harvests[i].first_lift)]
    return sum(i in st for i in walking), -float(np.median(lat)) if lat else -np.inf


def fit_verifier(harvests: Sequence[Harvest], command: str = "") -> vf.Verifier:
    """The whole procedure (module docstring) on these recordings' decision points."""
    import sklearn

    pool = _pool(harvests)
    best, key = None, None
    for c in gs.CONFIRM_GRID:
        v = _fit_at(pool, c)
        if v is None:
            continue
        k = _training_score(v, pool)
        if key is None or k > key:
            best, key = v, k
    if best is None:
        raise ValueError("cannot fit a verifier: the recordings need both walking and other actions")
    participants = sorted({h.participant for h in harvests})
    fitted = {"command": command, "date": datetime.date.today().isoformat(), "recordings": len(harvests),
              "participants": participants, "decision_points": int(len(pool.t)),
              "positives": int((pool.y == 1).sum()), "negatives": int((pool.y == 0).sum()),
              "scikit_learn": sklearn.__version__, "training_detected": key[0] if key else 0}
    return dataclasses.replace(best, fitted=fitted)


def cross_validate(harvests: Sequence[Harvest]) -> dict[str, vf.Verifier]:
    """One verifier per participant, each fitted on every other participant's recordings."""
    return {p: fit_verifier([h for h in harvests if h.participant != p])
            for p in sorted({h.participant for h in harvests})}
