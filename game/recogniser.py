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

The same harvest keeps the action gestures' decision points (game.motion.actions: every frame of a
flight, every frame of a swing), and `fit_actions` fits the jump and kick models from them by one
fixed procedure per kind (docs/actions.md):

1. *Labels*: in a recording of that action (analysis.performed_action: Kinder-Gator's Jump and
   Jump-as-high-as-you-can; its Kick-a-ball recordings and MSR's forward kick) the largest episode
   (the flight of the highest lift, the swing of the farthest reach) is the action: its DPs from
   the first that reaches its size are positives, its earlier ones and the recording's other
   episodes are left out; every DP of every other recording is a negative, but for those that do
   the action in another way (ACTION_LEFT_OUT: jumping jacks are jumps, MSR's side kick a kick).
2. *Envelope*: per ENVELOPE_UPPER / ENVELOPE_LOWER feature (game.motion.actions), Tukey's far-out
   fence of the positives' values (q3 + ACTION_FENCE IQR above, q1 - ACTION_FENCE IQR below): a
   DP beyond a fence is not the action. The positives are few (12 jumps, 29 kicks): a quantile of
   them is their extreme, which a new person passes.
3. *Model*: a logistic regression (C = LR_C, classes balanced) over the standardised transformed
   vectors of the labelled DPs inside the envelope.
4. *Threshold*: just above the highest probability of any negative DP, and at least MIN_THRESHOLD.

`cross_validate_actions` refits both per participant.
"""

from __future__ import annotations

import dataclasses
import datetime
from collections.abc import Callable, Iterable, Sequence  # noqa: TC003
from dataclasses import dataclass

import numpy as np

from game import analysis as an
from game.motion import actions as ac
from game.motion import gesture as gs
from game.motion import verifier as vf
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

REF_BEFORE = 0.8          # s before the first lift that may already be stepping (the lift's reference is 4 cm up)
REF_AFTER = 0.1           # s after the last landing
# (and A's duration: the other foot's swing before this one, when it was held up for seconds, is a
# leg raised, not a step; the logistic model, linear in it, cannot say that a long one is worse.
# B's duration bounded too was measured: no DP of the dev folders differs)
ENVELOPE = (*(f"{p}{n}" for p in ("a_", "b_") for n in (
    "tilt", "twist", "pitch", "reach", "lat", "fwd", "hip_abd", "other_move", "drop", "rise", "other_hip_flex",
    "other_hip_abd")), "a_dur")
ENVELOPE_QUANTILE = 0.995
# the shortest step: this quantile of the stepping DPs' finished swings (A's, and B's at land
# DPs). Lower than that are the contacts' flickers a standing user's sway makes (one or two frames)
MIN_SWING_QUANTILE = 0.05
LR_C = 0.3
# never start on a DP the model finds less likely walking than not (its balanced decision
# boundary), however far below it every negative of the training data lies: input unlike any of
# it (a synthetic performer's sway) is not walking by default
MIN_THRESHOLD = 0.5
# Tukey's far-out fence (3 IQR) of the positives' own values bounds the action models' envelopes;
# the inner fence (1.5 IQR) was measured too: cross-validated by participant it detected 15 of the
# 20 Kinder-Gator kicks against 17 (jumps 11/12 either way, no other difference)
ACTION_FENCE = 3.0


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
    # the action gestures' DPs per kind: (t, foot, episode, size, X) arrays (game.motion.actions)
    actions: dict = dataclasses.field(default_factory=dict)

    def labels(self) -> np.ndarray:
        """(N,) 1 positive, 0 negative, -1 left out (module docstring, step 2)."""
        if self.category in an.NEGATIVE:
            return np.zeros(len(self.t), dtype=int)
        if self.category not in an.POSITIVE:
            return np.full(len(self.t), -1, dtype=int)
        lo = self.first_lift - REF_BEFORE if np.isfinite(self.first_lift) else -np.inf
        hi = self.last_landing + REF_AFTER if np.isfinite(self.last_landing) else np.inf
        return np.where((self.t >= lo) & (self.t <= hi), 1, -1)

    def action_labels(self, kind: str) -> np.ndarray:
        """(N_kind,) 1 positive, 0 negative, -1 left out of the action DPs (module docstring, actions 1)."""
        t, _, episode, size, _ = self.actions.get(kind, _NO_ACTION_DPS)
        if an.performed_action(self.action) == kind:
            if not len(t):
                return np.zeros(0, dtype=int)
            best = episode[int(np.argmax(size))]
            mine = episode == best
            first = int(np.flatnonzero(mine & (size >= size[mine].max() - 1e-12))[0])
            return np.where(mine & (np.arange(len(t)) >= first), 1, -1)
        if self.action in an.ACTION_LEFT_OUT.get(kind, ()):
            return np.full(len(t), -1, dtype=int)
        return np.zeros(len(t), dtype=int)


_NO_ACTION_DPS = (np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros((0, 0)))


def _harvest_job(job: tuple[str, dict]) -> Harvest:
    path, table = job
    rows: list[tuple] = []
    acts: dict[str, list] = {k: [] for k in ac.KINDS}

    last = None

    def collect(sim) -> None:
        from components.gesture import GestureState

        nonlocal last
        states = sim.get(GestureState).states
        w = states.get("walk_in_place")
        # a tick without a fresh frame leaves the walk's state as it was, its DPs with it: they were
        # taken on the tick that measured them (at 15 frames/s every DP came twice, and a fit
        # weighted MSR Action3D's double)
        if w is not None and w is not last:
            rows.extend((sim.t, kind, c, x) for kind, c, x, _ in w.dps)
        last = w
        for k in ac.KINDS:
            st = states.get(k)
            if st is not None and st["dps"]:
                acts[k].extend((sim.t, *d) for d in st["dps"])      # (t, kind, foot, episode, size, X, start)
                st["dps"] = ()          # (kept by the gesture for the tick it measured them)

    config = an.config_for(table).with_overrides({"walk": {"start_rule": "verified", "verifier": gs.NO_VERIFIER},
                                                  "actions": {"model": ac.NO_MODEL}}, "<harvest>")
    from game.sensor.formats import read_recording

    seq = read_recording(path)
    a = an.analyze_sequence(seq, path, config, on_tick=collect)
    participant, action = an.label_recording(path)
    F = len(vf.FEATURE_NAMES)
    actions = {k: (np.array([d[0] for d in v], dtype=float), np.array([d[2] for d in v], dtype=int),
                   np.array([d[3] for d in v], dtype=int), np.array([d[4] for d in v], dtype=float),
                   np.array([d[5] for d in v], dtype=float).reshape(len(v), len(ac.FEATURES[k])))
               for k, v in acts.items()}
    return Harvest(path, participant, action, an.category(action), a.first_lift, a.last_landing, a.duration_s,
                   np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=str),
                   np.array([r[2] for r in rows], dtype=float),
                   np.array([r[3] for r in rows], dtype=float).reshape(len(rows), F), actions)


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


# ------------------------------------------------------------------------------------ actions


def _logistic(Z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(mean, scale, coef, intercept) of the balanced logistic regression (C = LR_C) of labels y on
    the standardised rows of Z."""
    from sklearn.linear_model import LogisticRegression

    mean, scale = Z.mean(axis=0), Z.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    lr = LogisticRegression(C=LR_C, class_weight="balanced", max_iter=5000)
    lr.fit((Z - mean) / scale, y)
    return mean, scale, lr.coef_[0].copy(), float(lr.intercept_[0])


def _action_pool(harvests: Sequence[Harvest], kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(X, y) of one kind's DPs over the harvests (module docstring, actions 1)."""
    n = len(ac.FEATURES[kind])
    parts = [(h.actions[kind][4].reshape(-1, n), h.action_labels(kind)) for h in harvests if kind in h.actions]
    if not parts:
        return np.zeros((0, n)), np.zeros(0, dtype=int)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def fit_action(harvests: Sequence[Harvest], kind: str, command: str = "") -> ac.ActionModel:
    """One kind's model by the procedure of the module docstring (actions 2-4)."""
    import sklearn

    X, y = _action_pool(harvests, kind)
    if not (y == 1).any() or not (y == 0).any():
        raise ValueError(f"cannot fit the {kind} model: the recordings need {kind}s and other actions")
    names = list(ac.FEATURES[kind])
    q1, q3 = np.quantile(X[y == 1], 0.25, axis=0), np.quantile(X[y == 1], 0.75, axis=0)
    fence = ACTION_FENCE * (q3 - q1)
    envelope: dict[str, tuple[float | None, float | None]] = {}
    for k in ac.ENVELOPE_UPPER[kind]:
        envelope[k] = (None, float(q3[names.index(k)] + fence[names.index(k)]))
    for k in ac.ENVELOPE_LOWER[kind]:
        envelope[k] = (float(q1[names.index(k)] - fence[names.index(k)]), envelope.get(k, (None, None))[1])
    zeros = np.zeros(len(names))
    probe = ac.ActionModel(ac.FEATURES[kind], zeros, np.ones(len(names)), zeros, 0.0, envelope, kind=kind,
                           threshold=1.0)
    use = (y >= 0) & probe.inside(X)
    if len(set(y[use].tolist())) < 2:          # the envelope alone separates them: the model sees all
        use = y >= 0
    mean, scale, coef, intercept = _logistic(ac.transform(kind, X[use]), y[use])
    model = dataclasses.replace(probe, mean=mean, scale=scale, coef=coef, intercept=intercept)
    threshold = min(max(float(model.probability(X[y == 0]).max()) + 1e-3, MIN_THRESHOLD), 1.0)
    participants = sorted({h.participant for h in harvests})
    fitted = {"command": command, "date": datetime.date.today().isoformat(), "recordings": len(harvests),
              "participants": participants, "decision_points": int(len(y)), "positives": int((y == 1).sum()),
              "negatives": int((y == 0).sum()), "scikit_learn": sklearn.__version__}
    return dataclasses.replace(model, threshold=threshold, fitted=fitted)


def fit_actions(harvests: Sequence[Harvest], command: str = "") -> dict[str, ac.ActionModel]:
    """{kind: ActionModel} of every action kind the recordings have positives and negatives of
    (module docstring); ValueError if they have none."""
    out = {}
    for k in ac.KINDS:
        _, y = _action_pool(harvests, k)
        if (y == 1).any() and (y == 0).any():
            out[k] = fit_action(harvests, k, command)
    if not out:
        raise ValueError("cannot fit the action models: the recordings need jumps or kicks and other actions")
    return out


def cross_validate_actions(harvests: Sequence[Harvest]) -> dict[str, dict[str, ac.ActionModel]]:
    """The action models per participant, each fitted on every other participant's recordings."""
    return {p: fit_actions([h for h in harvests if h.participant != p])
            for p in sorted({h.participant for h in harvests})}
