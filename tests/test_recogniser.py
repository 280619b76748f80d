"""Fitting the walk verifier (game.recogniser) and its participant-level cross-validation.

The unit tests fit constructed decision points with known answers. The real-data tests harvest
the three dev folders once (about 25 s on two cores), check that the shipped verifier is exactly
what `wipnav fit-recogniser` fits from them, and assert the cross-validated figures per folder:
each participant scored by a verifier fitted on everybody else (docs/evaluation.md has them all).
Where the issue's target is met the test asserts the target; where it is not, the figure measured
(docs/recogniser.md says which), so that a change that loses ground fails.
"""

import dataclasses
import json

import numpy as np
import pytest

from game import analysis as an
from game import recogniser as rc
from game.motion import actions as ac
from game.motion import gesture as gs
from game.motion import verifier as vf
from game.paths import ACTION_MODELS, VERIFIER
from tests.conftest import shared

F = len(vf.FEATURE_NAMES)
NAMES = list(vf.FEATURE_NAMES)


def _harvest(participant, category, t, kind, confirm, X, first_lift=1.0, last_landing=9.0):
    action = {"walking": "Walk-in-place", "still": "Bow"}[category]
    return rc.Harvest(f"{participant}-{action}.csv", participant, action, category, first_lift, last_landing, 10.0,
                      np.asarray(t, dtype=float), np.asarray(kind), np.asarray(confirm, dtype=float),
                      np.asarray(X, dtype=float).reshape(len(t), F))


def _dp(knee, tilt=0.1, dur=0.3):
    x = np.zeros(F)
    x[NAMES.index("is_lift")] = 1.0
    x[NAMES.index("a_dur")] = dur
    x[NAMES.index("b_dur")] = 2 / 30
    x[NAMES.index("a_knee_flex")] = knee
    x[NAMES.index("a_tilt")] = tilt
    return x


def _toy(seed=0):
    """Two participants: walking DPs with the knee bent (0.5-1.0 rad), bows with it straight; lift
    DPs at every confirm time of the grid."""
    rng = np.random.default_rng(seed)
    out = []
    for p in ("p1", "p2", "p3"):
        for cat, lo, hi in (("walking", 0.5, 1.0), ("still", 0.0, 0.2)):
            rows = [(t, c, _dp(rng.uniform(lo, hi))) for t in np.arange(2.0, 6.0, 0.5) for c in gs.CONFIRM_GRID]
            out.append(_harvest(p, cat, [r[0] for r in rows], ["lift"] * len(rows), [r[1] for r in rows],
                                [r[2] for r in rows]))
    return out


def test_labels_follow_the_category_and_the_reference_span():
    h = _harvest("p1", "walking", [0.1, 1.0, 5.0, 9.05, 9.5], ["lift"] * 5, [0.1] * 5, np.zeros((5, F)))
    assert list(h.labels()) == [-1, 1, 1, 1, -1]          # 0.8 s before the first lift, 0.1 s after the last landing
    bow = dataclasses.replace(h, category="still")
    assert list(bow.labels()) == [0] * 5


def test_a_fitted_verifier_separates_the_toy_and_starts_no_negative():
    hs = _toy()
    v = rc.fit_verifier(hs, command="test")
    pool = rc._pool(hs)
    p = v.probability(pool.X)
    neg = pool.y == 0
    assert p[neg].max() < min(v.threshold.values())         # step 5: above every negative
    assert min(v.threshold.values()) >= rc.MIN_THRESHOLD
    starts = rc.first_starts(v, pool)
    assert {hs[i].category for i in starts} == {"walking"}
    assert v.confirm in gs.CONFIRM_GRID
    assert v.fitted["participants"] == ["p1", "p2", "p3"]
    assert v.fitted["command"] == "test"
    # the envelope: the 99.5th percentile of the positives' trunk tilt (all 0.1 here)
    assert v.envelope["a_tilt"][1] == pytest.approx(0.1)
    assert v.probability(_dp(0.8, tilt=0.5)) == 0.0            # a bowed trunk is out of it
    assert v.min_swing == pytest.approx(0.3)
    assert v.probability(_dp(0.8, dur=0.1)) == 0.0             # shorter than the shortest step


def test_cross_validation_never_sees_the_held_out_participant():
    folds = rc.cross_validate(_toy())
    assert sorted(folds) == ["p1", "p2", "p3"]
    for held, v in folds.items():
        assert held not in v.fitted["participants"]
        assert len(v.fitted["participants"]) == 2


def test_fitting_needs_both_walking_and_other_actions():
    walking_only = [h for h in _toy() if h.category == "walking"]
    with pytest.raises(ValueError, match="both walking and other actions"):
        rc.fit_verifier(walking_only)


def test_fit_recogniser_rejects_a_folder_without_labelled_recordings(tmp_path, capsys):
    from game.cli import main

    assert main(["fit-recogniser", str(tmp_path), "--out", str(tmp_path / "v.json")]) == 2
    assert "no labelled recordings" in capsys.readouterr().err


# ------------------------------------------------------------------------------ real data

DEV = ("kinder-gator-dev", "kinder-gator-dev-wide", "msr-action3d-dev")


@pytest.fixture(scope="module")
def dev_harvests():
    from game.commands.eval import labelled_recordings

    paths = labelled_recordings([str(shared("kinect", d)) for d in DEV])
    return paths, rc.harvest(paths, jobs=2)


@pytest.fixture(scope="module")
def cross_validated(dev_harvests, tmp_path_factory):
    """Each participant scored with a verifier and jump and kick models fitted without them."""
    paths, hs = dev_harvests
    folds = rc.cross_validate(hs)
    action_folds = rc.cross_validate_actions(hs)
    tmp = tmp_path_factory.mktemp("folds")
    files, models = {}, {}
    for p, v in folds.items():
        files[p] = str(tmp / f"{p}.json")
        vf.write_verifier(v, files[p])
        models[p] = str(tmp / f"{p}-actions.json")
        ac.write_models(action_folds[p], models[p])
    return an.evaluate(paths, "adaptive", jobs=2, verifiers=files, action_models=models)


@pytest.mark.realdata
@pytest.mark.slow
def test_the_shipped_verifier_is_what_fit_recogniser_fits_from_the_dev_folders(dev_harvests):
    """Nothing in the shipped file is set by hand: refitting from the dev folders gives it back."""
    _, hs = dev_harvests
    refit = rc.fit_verifier(hs)
    shipped = vf.load_verifier(VERIFIER)
    assert refit.confirm == shipped.confirm
    assert refit.threshold == pytest.approx(shipped.threshold, abs=1e-9)
    assert refit.min_swing == pytest.approx(shipped.min_swing, abs=1e-12)
    np.testing.assert_allclose(refit.coef, shipped.coef, atol=1e-6)
    np.testing.assert_allclose(refit.mean, shipped.mean, atol=1e-9)
    assert refit.envelope.keys() == shipped.envelope.keys()
    for k, (lo, hi) in refit.envelope.items():
        assert lo is None
        assert shipped.envelope[k][0] is None
        assert hi == pytest.approx(shipped.envelope[k][1], abs=1e-9), k
    assert shipped.fitted["command"].startswith("wipnav fit-recogniser")
    assert shipped.fitted["recordings"] == len(hs)
    json.dumps(shipped.to_json())


@pytest.mark.realdata
@pytest.mark.slow
def test_a_decision_point_is_harvested_once_whatever_the_frame_rate(dev_harvests):
    """MSR Action3D's 15 frames/s leave every other 30 Hz tick without a fresh frame, and the walk's
    state (its DPs with it) as it was: each DP is taken on the tick that measured it, not again."""
    _, hs = dev_harvests
    msr = [h for h in hs if h.participant.startswith("msr")]
    assert sum(len(h.t) for h in msr) > 200
    for h in hs:
        again = [i for i in range(1, len(h.t)) if h.kind[i] == h.kind[i - 1] and h.confirm[i] == h.confirm[i - 1]
                 and np.array_equal(h.X[i], h.X[i - 1])]
        assert not again, (h.file, h.t[again[:3]])


def _of(outcomes, folder):
    return [o for o in outcomes if f"/{folder}/" in o.file.replace("\\", "/")]


@pytest.mark.realdata
@pytest.mark.slow
def test_cross_validated_kinder_gator_dev(cross_validated):
    """Kinder-Gator's 8 dev participants, each scored without having been fitted on. Measured:
    walking 30/32 detected (p577 3/4: soles up 0.5-1.2 cm; p290 3/4; the issue asks >= 98% of
    everybody's), 0/64 no-motion false starts (target 0; 1/64 when a DP was harvested twice), 1/48
    hard (target <= 3%), start latency 0.60 s median (target 0.45 s), stop 0.33 s (target 0.35 s;
    0.48 s before the root's stop, LocomotionSettings.stop_s), faster asks for more 16/16 pairs."""
    s = an.summarize(_of(cross_validated, "kinder-gator-dev"))
    assert s.detected.n == 32
    assert s.detected.k >= 30
    assert s.still.k == 0
    assert s.hard.rate <= an.TARGET_HARD_FALSE
    assert s.latency_median <= 0.65
    assert s.stop_median <= an.TARGET_STOP_S
    assert s.faster >= s.pairs * 0.7


@pytest.mark.realdata
@pytest.mark.slow
def test_cross_validated_kinder_gator_wide(cross_validated):
    """The 39 other actions of four participants, every one a negative: 0/76 no-motion (target
    <= 1%) and 2/80 with the legs (target <= 5%)."""
    s = an.summarize(_of(cross_validated, "kinder-gator-dev-wide"))
    assert s.wide_still.n == 76
    assert s.wide_legs.n == 80
    assert s.wide_still.rate <= an.TARGET_WIDE_STILL_FALSE
    assert s.wide_legs.rate <= an.TARGET_WIDE_LEGS_FALSE


@pytest.mark.realdata
@pytest.mark.slow
def test_cross_validated_msr_action3d(cross_validated):
    """MSR Action3D at 15 fps, short clips that start mid-motion: jogging 5/8 (target 80%: its
    subject 3's feet cross in the tracker's skeleton most of the time), other actions 1/164
    (target <= 2%)."""
    s = an.summarize(_of(cross_validated, "msr-action3d-dev"))
    assert s.msr_detected.n == 8
    assert s.msr_detected.k >= 5
    assert s.msr_other.rate <= an.TARGET_MSR_FALSE


@pytest.mark.realdata
@pytest.mark.slow
def test_cross_validated_false_starts_end_within_half_a_second(cross_validated):
    """Over all three folders, every negative's longest span of forward motion: 0.47 s measured
    (p290's Jump; p734's make-the-letter-X 0.37 s, 0.70 s while the standing fence needed three
    double supports kept from before the bout)."""
    s = an.summarize(cross_validated)
    assert 0.0 < s.longest_false_start <= an.TARGET_FALSE_START_S


@pytest.mark.realdata
@pytest.mark.slow
def test_a_user_who_enters_the_view_already_stepping_is_recognised():
    """The Kinder-Gator walks and runs cut to begin a second after the first lift: no standing
    phase to calibrate on (the leg ratio's window is the first second of stepping) and the steps
    already under way. Measured: 12 of the 15 that navigate whole (p577's and p290's runs, a second
    in, do not: each has 1-2 steps the contacts see in its first two seconds; nor p290's walk, which
    whole starts on its fourth lift, at 4.0 s: cut at 3.1 s, that lift has no swing before it)."""
    from game.sensor.formats import read_recording

    root = shared("kinect", "kinder-gator-dev")
    found = whole = 0
    for path in sorted(root.glob("*/*-in-place-[0-9]*.csv")):
        seq = read_recording(path)
        first = an.first_lift(seq)
        full = an.analyze_sequence(seq, str(path))
        if not (np.isfinite(first) and full.intervals):
            continue
        t = seq.timestamps - seq.timestamps[0]
        cut = t >= first + 1.0
        mid = dataclasses.replace(seq, timestamps=seq.timestamps[cut], positions=seq.positions[cut],
                                  confidence=seq.confidence[cut], tracked=seq.tracked[cut], valid=seq.valid[cut],
                                  user_ids=seq.user_ids[cut], reference_feet=seq.reference_feet[cut])
        whole += 1
        found += bool(an.analyze_sequence(mid, str(path)).intervals)
    assert whole >= 15
    assert found >= 12


# ------------------------------------------------------------------------------ the action models


def _action_harvest(participant, action, kind, episodes):
    """A harvest of one recording whose action DPs are `episodes`: [(episode, [feature vectors])]."""
    n = len(ac.FEATURES[kind])
    rows = [(ep, x) for ep, xs in episodes for x in xs]
    X = np.array([x for _, x in rows], dtype=float).reshape(len(rows), n)
    size = X[:, 0]
    dps = (np.arange(len(rows)) / 30.0, np.ones(len(rows), dtype=int), np.array([ep for ep, _ in rows]), size, X)
    return rc.Harvest(f"{participant}-{action}.csv", participant, action, an.category(action), 1.0, 9.0, 10.0,
                      np.zeros(0), np.zeros(0, dtype=str), np.zeros(0), np.zeros((0, F)), {kind: dps})


def _kick(ahead, n=4, speed=3.0):
    v = np.zeros(len(ac.KICK_FEATURES))
    v[ac.KICK_FEATURES.index("support")] = 1.0
    v[ac.KICK_FEATURES.index("speed")] = speed
    return [v + np.eye(len(v))[0] * ahead * (k + 1) / n for k in range(n)]


def test_action_labels_the_largest_episode_of_a_kick_recording_from_the_dp_that_reaches_its_size():
    h = _action_harvest("p1", "Kick-a-ball", "kick", [(0, _kick(0.2)), (1, _kick(0.7)), (2, _kick(0.3))])
    # the second swing (ahead 0.7) from its last DP (where its reach is largest) is the kick
    assert list(h.action_labels("kick")) == [-1] * 4 + [-1, -1, -1, 1] + [-1] * 4
    bow = _action_harvest("p1", "Bow", "kick", [(0, _kick(0.7))])
    assert list(bow.action_labels("kick")) == [0] * 4
    side = _action_harvest("msr-s01", "msr-a15-side-kick", "kick", [(0, _kick(0.7))])
    assert list(side.action_labels("kick")) == [-1] * 4       # a kick of another kind: left out


def test_a_fitted_action_model_fires_on_no_negative_and_its_envelope_comes_from_the_positives_fences():
    hs = [_action_harvest(p, "Kick-a-ball", "kick", [(0, _kick(0.6 + 0.05 * i))]) for i, p in enumerate("abc")]
    # walking swings as far ahead but slow: inside the envelope, the model tells them apart
    hs += [_action_harvest(p, "Walk-in-place", "kick", [(0, _kick(0.65, speed=0.4))]) for p in "abc"]
    m = rc.fit_action(hs, "kick", command="test")
    X = np.concatenate([h.actions["kick"][4] for h in hs])
    y = np.concatenate([h.action_labels("kick") for h in hs])
    assert m.probability(X[y == 0]).max() < m.threshold <= 1.0
    assert (m.probability(X[y == 1]) >= m.threshold).all()
    q1, q3 = np.quantile(X[y == 1, 0], [0.25, 0.75])
    assert m.envelope["ahead"][0] == pytest.approx(q1 - rc.ACTION_FENCE * (q3 - q1))
    assert m.fitted["participants"] == ["a", "b", "c"]
    folds = rc.cross_validate_actions(hs)
    assert sorted(folds) == ["a", "b", "c"]
    assert all(p not in folds[p]["kick"].fitted["participants"] for p in folds)


@pytest.mark.realdata
@pytest.mark.slow
def test_the_shipped_action_models_are_what_fit_recogniser_fits_from_the_dev_folders(dev_harvests):
    _, hs = dev_harvests
    refit = rc.fit_actions(hs)
    shipped = ac.load_models(ACTION_MODELS)
    assert set(shipped) == set(refit) == set(ac.KINDS)
    for kind, m in refit.items():
        s = shipped[kind]
        assert m.threshold == pytest.approx(s.threshold, abs=1e-9)
        np.testing.assert_allclose(m.coef, s.coef, atol=1e-6)
        np.testing.assert_allclose(m.mean, s.mean, atol=1e-9)
        assert m.envelope.keys() == s.envelope.keys()
        for k, (lo, hi) in m.envelope.items():
            assert (lo is None) == (s.envelope[k][0] is None)
            assert (hi is None) == (s.envelope[k][1] is None)
            assert lo is None or lo == pytest.approx(s.envelope[k][0], abs=1e-9)
            assert hi is None or hi == pytest.approx(s.envelope[k][1], abs=1e-9)
        assert s.fitted["recordings"] == len(hs)


@pytest.mark.realdata
@pytest.mark.slow
def test_cross_validated_jumps_and_kicks_meet_the_issues_targets(cross_validated):
    """Every participant scored by jump and kick models (and a verifier) fitted without them.
    Measured: jumps 11/12 (p290's "Jump": a child's 4 cm bounce), kicks 17/20 with the leg the name
    says in 15/17, no action in the 40 walking and running recordings nor the 140 no-motion ones,
    one jump or kick recording that also walks (p290's Jump, 1/32)."""
    s = an.summarize(cross_validated)
    assert s.jumps.n == 12
    assert s.jumps.rate >= an.TARGET_JUMP
    assert s.kicks.n == 20
    assert s.kicks.rate >= an.TARGET_KICK
    assert s.kick_leg.rate >= an.TARGET_KICK_LEG
    assert s.walking_acted.n == 40
    assert s.walking_acted.k == 0
    assert s.still_acted.n == 140
    assert s.still_acted.k == 0
    assert s.action_walked.n == 32
    assert s.action_walked.rate <= an.TARGET_ACTION_WALKS
    assert s.other_acted.rate <= 0.02
