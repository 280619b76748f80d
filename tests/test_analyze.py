"""`wipnav analyze` / `wipnav eval` and the recogniser on real Kinect recordings (Kinder-Gator dev set).

The whole dev set goes through the pipeline once per test session (the module-scoped `dev_set`
fixture); the targets of issue 4 are asserted on it. Bad input is injected into real recordings.
"""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from game import analysis as an
from game.cli import main
from game.sensor.frame import INDEX, FrameSequence
from tests.conftest import shared

KG = ("kinect", "kinder-gator-dev")


def kg(name: str) -> Path:
    root = shared(*KG)
    hits = sorted(root.rglob(f"POSE-{name}*.csv"))
    assert hits, f"no Kinder-Gator recording matches {name}"
    return hits[0]


def read(name: str) -> FrameSequence:
    from game.sensor.formats import read_recording

    return read_recording(kg(name))


# ------------------------------------------------------------------------------ pure pieces

def test_motion_intervals_split_by_gesture_and_keep_the_label_while_slowing():
    t = np.arange(12) * 0.1
    speed = np.array([0, 0, 0.5, 1, 1, 1, 1, 0.5, 0.2, 0.01, 0, 0.3])
    gest = ["", "", "walk_in_place", "walk_in_place", "run_in_place", "run_in_place", "run_in_place", "", "", "", "",
            "walk_in_place"]
    iv = an.motion_intervals(t, speed, gest)
    assert [(i.gesture, round(i.start, 2), round(i.end, 2)) for i in iv] == [
        ("walk_in_place", 0.2, 0.4), ("run_in_place", 0.4, 0.9), ("walk_in_place", 1.1, 1.1)]
    assert an.motion_intervals(t, np.zeros(12), gest) == ()


def test_kinder_gator_and_msr_labels_and_categories():
    assert an.label_kinder_gator("x/POSE-p565_17-Walk-in-place-1469182674379.csv") == ("p565", "Walk-in-place")
    assert an.label_kinder_gator("POSE-p103_58-Do-two-jumping-jacks-1455370745456.csv") == (
        "p103", "Do-two-jumping-jacks")
    assert an.label_kinder_gator("walk.wnr") is None
    assert an.label_recording("d/a16_s02_e01_skeleton3D.txt") == ("msr-s02", "msr-a16-jogging")
    assert an.label_recording("a01_s10_e03_skeleton3D.txt") == ("msr-s10", "msr-a01-high-arm-wave")
    assert an.label_recording("a21_s01_e01_skeleton3D.txt") is None          # MSR has 20 actions
    assert an.category("Run-in-place-as-fast-as-you-can") == "walking"
    assert an.category("msr-a16-jogging") == "msr-jog"
    assert an.category("msr-a14-forward-kick") == "msr-other"
    assert an.category("Bow") == "still"
    assert an.category("Kick-a-ball") == "hard"
    assert an.category("Make-the-letter-X") == "wide-legs"
    assert an.category("Draw-the-letter-X") == "wide-still"
    assert an.category("Climb-and-imaginary-ladder") == "other"
    assert len(an.WIDE_LEG_ACTIONS) + len(an.WIDE_STILL_ACTIONS) == 39     # Kinder-Gator's other actions


def _standing_then_lift(lift_at: float, land_at: float, n: int = 90) -> FrameSequence:
    """A synthetic user at 30 Hz: standing, the left knee and ankle rise between two times."""
    t = np.arange(n) / 30.0
    p = np.zeros((n, 15, 3))
    for side, x in (("left", 0.1), ("right", -0.1)):
        p[:, INDEX[f"{side}_hip"]] = [x, 0.0, 2.5]
        p[:, INDEX[f"{side}_knee"]] = [x, -0.45, 2.5]
        p[:, INDEX[f"{side}_foot"]] = [x, -0.9, 2.5]
    up = (t >= lift_at) & (t < land_at)
    p[up, INDEX["left_knee"], 2] -= 0.12           # the knee forward, toward the sensor
    p[up, INDEX["left_foot"], 1] += 0.06
    return FrameSequence(t + 100.0, p, np.ones((n, 15)))


def test_first_lift_and_last_landing_references():
    """SPEC §4: a foot 4 cm above its own 10th percentile on two consecutive frames lifts; after its
    last lift, back within 1.5 cm it has landed; times from the first frame."""
    seq = _standing_then_lift(1.0, 1.6)
    assert an.first_lift(seq) == pytest.approx(1.0, abs=1e-6)
    assert an.last_landing(seq) == pytest.approx(1.6, abs=1e-6)
    still = _standing_then_lift(9.0, 9.5)
    assert np.isnan(an.first_lift(still))
    assert np.isnan(an.last_landing(still))


def test_references_need_two_frames_up_and_read_the_files_own_feet():
    seq = _standing_then_lift(1.0, 1.6)
    p = seq.positions.copy()
    p[20, INDEX["right_foot"], 1] += 0.3                 # a one-frame spike is no lift
    spiky = dataclasses.replace(seq, positions=p)
    assert an.first_lift(spiky) == pytest.approx(1.0, abs=1e-6)
    # where the format keeps its own foot joints (Kinect v1 FootLeft/FootRight), those are the reference
    feet = seq.positions[:, [INDEX["left_foot"], INDEX["right_foot"]]].copy()
    feet[:, 0, 1] = -0.9                                 # ... and these never rise
    assert np.isnan(an.first_lift(dataclasses.replace(seq, reference_feet=feet)))


def test_analysis_json_shape():
    a = an.Analysis("x.csv", 10, 0.3, (an.Landing("left", 0.1),), (an.Interval("walk_in_place", 0.1, 0.3),), 1.234567)
    assert a.to_json() == {"frames": 10, "duration_s": 0.3, "landings": [{"foot": "left", "t": 0.1}],
                           "intervals": [{"gesture": "walk_in_place", "start": 0.1, "end": 0.3}],
                           "mean_target_speed_mps": 1.2346, "events": []}
    b = dataclasses.replace(a, events=((0.1234567, "walk_in_place", "start"), (0.2, "jump", "action")))
    assert b.to_json()["events"] == [{"gesture": "walk_in_place", "kind": "start", "t": 0.1235},
                                     {"gesture": "jump", "kind": "action", "t": 0.2}]
    assert list(a.to_json(with_file=True))[0] == "file"


# ------------------------------------------------------------------------------ the commands

@pytest.mark.realdata
@pytest.mark.parametrize("name", ["p565_17", "p565_21", "p565_49"])     # a walk in place, a jump, a kick
def test_an_analysis_without_the_final_pose_is_the_analysis_with_it(name, monkeypatch):
    """analyze_sequence leaves out foot locking (the shown legs only): its analysis, landings,
    intervals, events and actions, is the same as with the whole pipeline, and the final pose is
    indeed never computed (GlobalPose stays where the character started)."""
    from components.pose import GlobalPose
    from game import simulation

    seq = read(name)
    poses = []
    lean = an.analyze_sequence(seq, name, on_tick=lambda s: poses.append(s.get(GlobalPose).positions.copy()))
    assert all(np.array_equal(p, poses[0]) for p in poses)

    class Whole(simulation.Simulation):
        def __init__(self, *args, **kw):
            kw["final_pose"] = True
            super().__init__(*args, **kw)

    monkeypatch.setattr(simulation, "Simulation", Whole)
    moved = []
    whole = an.analyze_sequence(seq, name, on_tick=lambda s: moved.append(s.get(GlobalPose).positions.copy()))
    assert not all(np.array_equal(p, moved[0]) for p in moved)
    assert repr(whole) == repr(lean)            # (every float to its last digit; NaN == NaN)
    assert lean.intervals or lean.actions


@pytest.mark.realdata
def test_analyze_json_one_file(capsys):
    path = kg("p565_17-Walk-in-place")
    assert main(["analyze", "--json", str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"frames", "duration_s", "landings", "intervals", "mean_target_speed_mps", "events"}
    assert {(e["gesture"], e["kind"]) for e in out["events"]} >= {("walk_in_place", "start"), ("walk_in_place", "step")}
    assert all(set(e) == {"gesture", "kind", "t"} for e in out["events"])
    assert [e["t"] for e in out["events"]] == sorted(e["t"] for e in out["events"])
    assert out["frames"] == 252
    assert out["duration_s"] == pytest.approx(8.375, abs=0.01)
    assert out["intervals"]
    assert out["intervals"][0]["gesture"] == "walk_in_place"
    assert 1.6 < out["intervals"][0]["start"] < 2.6
    assert out["intervals"][-1]["end"] <= out["duration_s"] + 1e-6
    assert {x["foot"] for x in out["landings"]} == {"left", "right"}
    assert 0.5 < out["mean_target_speed_mps"] < 2.0


@pytest.mark.realdata
def test_analyze_json_several_files_is_an_array_with_file_keys(capsys):
    a, b = str(kg("p565_17-Walk-in-place")), str(kg("p565_03-Wave"))
    assert main(["analyze", "--json", a, b]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [o["file"] for o in out] == [a, b]
    assert out[0]["intervals"]
    assert out[1]["intervals"] == []
    assert out[1]["mean_target_speed_mps"] == 0.0


@pytest.mark.realdata
def test_analyze_text_report(capsys):
    assert main(["analyze", str(kg("p565_03-Wave"))]) == 0
    assert "did not move" in capsys.readouterr().out


def test_analyze_unreadable_file_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "broken.csv"
    bad.write_bytes(b"Timestamp,HipCenterX\n1,2,3\n")
    assert main(["analyze", "--json", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "broken.csv" in err
    assert main(["analyze", str(tmp_path / "missing.csv")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.realdata
def test_analyze_a_folder_runs_every_recording_under_it_in_path_order(tmp_path, capsys):
    import shutil

    walk, wave = kg("p565_17-Walk-in-place"), kg("p565_03-Wave")
    (tmp_path / "b").mkdir()
    shutil.copy(walk, tmp_path / "b" / walk.name)
    shutil.copy(wave, tmp_path / wave.name)
    (tmp_path / "README.md").write_text("# not a recording\n")
    (tmp_path / ".hidden").mkdir()
    shutil.copy(wave, tmp_path / ".hidden" / wave.name)
    assert main(["analyze", "--json", "--jobs", "1", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [o["file"] for o in out] == [str(tmp_path / wave.name), str(tmp_path / "b" / walk.name)]
    assert main(["analyze", "--json", "--jobs", "1", str(wave), str(walk)]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert [{k: v for k, v in o.items() if k != "file"} for o in out] == \
        [{k: v for k, v in o.items() if k != "file"} for o in direct]
    # one recording in the folder: still an array (a script over folders reads one shape)
    shutil.rmtree(tmp_path / "b")
    assert main(["analyze", "--json", str(tmp_path)]) == 0
    assert [o["file"] for o in json.loads(capsys.readouterr().out)] == [str(tmp_path / wave.name)]


def test_analyze_a_folder_without_recordings_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "README.md").write_text("# a folder of notes\n")
    assert main(["analyze", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert str(tmp_path) in err
    assert "no recording" in err


def test_eval_rejects_a_folder_without_labelled_recordings(tmp_path, capsys):
    assert main(["eval", str(tmp_path)]) == 2
    assert "no labelled recordings" in capsys.readouterr().err


# ------------------------------------------------------------------------------ the dev set, once

@pytest.fixture(scope="module")
def dev_set():
    """Every Kinder-Gator dev recording through the whole pipeline (adaptive mode), once."""
    root = shared(*KG)
    outcomes = an.evaluate(sorted(root.rglob("POSE-*.csv")), "adaptive", jobs=2)
    assert len(outcomes) == 152
    return outcomes


# The shipped verifier was fitted on these recordings: these are its figures on its own training
# data (the cross-validated ones, on people it never saw, are tests/test_recogniser.py's).

@pytest.mark.realdata
@pytest.mark.slow
def test_walking_and_running_in_place_navigate(dev_set):
    """31/32 (the issue's target is 98%): p290's slow, irregular "Walk in place" (a child, 1-2 s
    between steps) never makes a decision point the verifier accepts."""
    s = an.summarize(dev_set)
    assert s.detected.n == 32
    assert s.detected.k >= 31, [o.file for o in dev_set if o.category == "walking" and not o.navigated]


@pytest.mark.realdata
@pytest.mark.slow
def test_start_and_stop_latencies_against_spec_references(dev_set):
    """SPEC §4's references (raw foot joints). Measured on the shipped verifier: start 0.70 s median
    (the issue's target is 0.45 s: not met, see docs/recogniser.md), stop 0.36 s (target 0.35 s,
    met cross-validated: 0.33 s; 0.50 s before the root's stop, LocomotionSettings.stop_s)."""
    s = an.summarize(dev_set)
    assert s.latency_median <= 0.75
    assert s.stop_median <= 0.40
    lat = [o.start_latency for o in dev_set if o.category == "walking" and o.navigated]
    assert min(v for v in lat if np.isfinite(v)) > -1.0     # never long before the reference


@pytest.mark.realdata
@pytest.mark.slow
def test_no_forward_motion_at_all_in_the_still_and_hard_actions(dev_set):
    moved = [(o.participant, o.action, o.analysis.intervals) for o in dev_set
             if o.category in ("still", "hard") and o.navigated]
    assert moved == []


@pytest.mark.realdata
@pytest.mark.slow
def test_as_fast_as_you_can_asks_for_more_speed_for_most_participants(dev_set):
    s = an.summarize(dev_set)
    assert s.faster > s.pairs / 2


@pytest.mark.realdata
@pytest.mark.slow
def test_running_in_place_is_recognised_as_running(dev_set):
    runs = [o for o in dev_set if o.action.startswith("Run-in-place") and o.navigated]
    share = np.median([o.run_fraction for o in runs])
    assert share > 0.5
    walks = [o for o in dev_set if o.action == "Walk-in-place" and o.navigated]
    assert np.median([o.run_fraction for o in walks]) < 0.5


@pytest.mark.realdata
@pytest.mark.slow
def test_action_table_and_report_render(dev_set):
    text = an.format_text({"adaptive": dev_set})
    assert "Walk-in-place" in text
    assert "(target >= 98%, every participant:" in text
    md = an.action_table(dev_set, markdown=True)
    assert md.startswith("| action |")
    assert md.count("\n") == 1 + 19


# ------------------------------------------------------------------------------ faithful baseline

@pytest.mark.realdata
def test_the_paper_rule_false_starts_where_the_adaptive_one_does_not():
    """Touching the toes moves the feet and knees alternately: the paper's rule on Kinect feet starts
    walking (for all four dev participants), the adaptive recogniser does not."""
    seq = read("p577_13-Touch-your-toes")
    assert an.analyze_sequence(seq, "toes", an.config_for("faithful")).navigated
    assert not an.analyze_sequence(seq, "toes", an.config_for("adaptive")).navigated


# ------------------------------------------------------------------------------ bad input

def _times(seq: FrameSequence) -> np.ndarray:
    return seq.timestamps - seq.timestamps[0]


def invalid_frames(seq: FrameSequence, every: int = 4, rng=None) -> FrameSequence:
    """Every `every`-th frame invalid (a corrupt row), and bursts of NaN feet."""
    valid = seq.valid.copy()
    valid[::every] = False
    pos = seq.positions.copy()
    conf = seq.confidence.copy()
    t = _times(seq)
    for start in np.arange(0.7, t[-1], 1.1):
        burst = (t >= start) & (t < start + 0.15)
        feet = [INDEX["left_foot"], INDEX["right_foot"]]
        pos[np.ix_(burst, feet)] = np.nan
        conf[np.ix_(burst, feet)] = 0.0
    return dataclasses.replace(seq, valid=valid, positions=pos, confidence=conf)


def leaves_view(seq: FrameSequence, start: float, end: float) -> FrameSequence:
    """The user is gone (untracked, no joints) between two times, then comes back."""
    gone = (_times(seq) >= start) & (_times(seq) < end)
    pos, conf, tracked = seq.positions.copy(), seq.confidence.copy(), seq.tracked.copy()
    pos[gone], conf[gone], tracked[gone] = np.nan, 0.0, False
    return dataclasses.replace(seq, positions=pos, confidence=conf, tracked=tracked)


def frozen(seq: FrameSequence, every: float = 1.0, length: float = 0.4) -> FrameSequence:
    """The tracker stalls: the whole frame repeats for `length` seconds, every `every` seconds."""
    pos = seq.positions.copy()
    t = _times(seq)
    for start in np.arange(0.5, t[-1], every):
        idx = np.flatnonzero((t >= start) & (t < start + length))
        if len(idx):
            pos[idx] = pos[idx[0]]
    return dataclasses.replace(seq, positions=pos)


def foot_swaps(seq: FrameSequence, every: float = 0.7, frames: int = 6, knees: bool = True) -> FrameSequence:
    """Left and right feet (and knees) exchanged for a few frames, again and again."""
    pos = seq.positions.copy()
    t = _times(seq)
    pairs = [("left_foot", "right_foot")] + ([("left_knee", "right_knee")] if knees else [])
    for start in np.arange(0.4, t[-1], every):
        idx = np.flatnonzero(t >= start)[:frames]
        for a, b in pairs:
            pos[np.ix_(idx, [INDEX[a], INDEX[b]])] = pos[np.ix_(idx, [INDEX[b], INDEX[a]])]
    return dataclasses.replace(seq, positions=pos)


STILL = ["p565_03-Wave", "p103_01-Raise", "p106_25-Signal", "p577_12-Put-your-hands"]


@pytest.mark.parametrize("name", STILL)
@pytest.mark.parametrize("fault", ["invalid", "leaves", "frozen", "swap", "swap_feet_only"])
@pytest.mark.realdata
def test_faults_in_still_recordings_do_not_start_navigation(name, fault):
    seq = read(name)
    dur = _times(seq)[-1]
    bad = {"invalid": lambda s: invalid_frames(s), "leaves": lambda s: leaves_view(s, dur * 0.3, dur * 0.6),
           "frozen": lambda s: frozen(s), "swap": lambda s: foot_swaps(s),
           "swap_feet_only": lambda s: foot_swaps(s, knees=False)}[fault](seq)
    a = an.analyze_sequence(bad, f"{name}+{fault}")
    assert a.intervals == (), a.intervals


@pytest.mark.realdata
def test_a_dropout_while_walking_stops_within_half_a_second_and_recovers():
    seq = read("p565_17-Walk-in-place")
    a = an.analyze_sequence(leaves_view(seq, 4.0, 5.0), "dropout")
    before = [i for i in a.intervals if i.start < 4.0]
    after = [i for i in a.intervals if i.start >= 5.0]
    assert before
    assert before[-1].end <= 4.0 + 0.5 + 1e-6
    assert not [i for i in a.intervals if 4.5 < i.start < 5.0]      # nothing while the user is gone
    assert after
    assert after[0].start < 5.0 + 1.5


@pytest.mark.realdata
def test_frozen_sensor_while_walking_stops_navigation():
    seq = read("p565_17-Walk-in-place")
    t = _times(seq)
    pos = seq.positions.copy()
    idx = np.flatnonzero((t >= 4.0) & (t < 5.5))
    pos[idx] = pos[idx[0]]
    a = an.analyze_sequence(dataclasses.replace(seq, positions=pos), "frozen")
    moving = [i for i in a.intervals if i.start < 5.5 and i.end > 4.0 + 0.9]
    assert moving == [], a.intervals


# ------------------------------------------------------------------------------ eval's reports

def _outcome(action, start, lift, participant="p1", speed=1.0):
    iv = () if start is None else (an.Interval("walk_in_place", start, start + 2.0),)
    a = an.Analysis(f"POSE-{participant}_1-{action}-1.csv", 100, 5.0, (), iv, speed if iv else 0.0,
                    first_lift=lift, last_landing=float("nan"))
    return an.Outcome(a.file, participant, action, an.category(action), a)


def test_markdown_report_states_the_targets_per_run_and_the_start_rules():
    from game.evaluation_report import markdown_report

    ok = [_outcome("Walk-in-place", 2.0, 1.4), _outcome("Walk-in-place-as-fast-as-you-can", 1.5, 1.0, speed=2.0),
          _outcome("Bow", None, float("nan")), _outcome("Kick-a-ball", 3.0, 2.5)]
    cv = [_outcome("Walk-in-place", 2.2, 1.4), _outcome("Walk-in-place-as-fast-as-you-can", None, 1.0),
          _outcome("Bow", 1.0, float("nan")), _outcome("Kick-a-ball", None, 2.5)]
    hand = [_outcome("Walk-in-place", 2.3, 1.4), _outcome("Walk-in-place-as-fast-as-you-can", 1.9, 1.0),
            _outcome("Bow", None, float("nan")), _outcome("Kick-a-ball", None, 2.5)]
    md = markdown_report(["DIR"], {"adaptive": ok, "adaptive, cross-validated": cv}, {"hand rules": hand})
    assert "## The targets" in md
    assert "| start latency after the first foot lift (median) | <= 0.45 s | 0.55 s" in md    # (0.6 + 0.5) / 2
    assert "| false starts, hard actions | <= 3% | 1/1 (100.0%) **(no)** | 0/1 (0.0%) |" in md
    assert "## Per participant (adaptive, cross-validated)" in md
    assert "## Start rules compared" in md
    assert "| hand rules | 2/2 (100.0%) | 0.90 |" in md                              # 2.3 - 1.4, 1.9 - 1.0


def test_summary_counts_the_longest_false_start_and_every_participants_detection():
    outs = [_outcome("Walk-in-place", 2.0, 1.4, participant="p1"), _outcome("Walk-in-place", None, 1.4,
            participant="p2"), _outcome("Bow", 1.0, float("nan"), participant="p2")]
    s = an.summarize(outs)
    assert s.detected == an.Count(1, 2)
    assert s.per_participant == {"p1": an.Count(1, 1), "p2": an.Count(0, 1)}
    assert s.longest_false_start == pytest.approx(2.0)          # _outcome's spans are 2 s long
    met = {m: ok for m, _, _, ok in an.target_rows(s)}
    assert met["walking/running in place detected"] is False
    assert met["false starts, no-motion actions"] is False


@pytest.mark.realdata
def test_eval_command_text_and_json_on_a_small_folder(tmp_path, capsys):
    for name in ("p565_17-Walk-in-place", "p565_03-Wave"):
        src = kg(name)
        (tmp_path / src.name).symlink_to(src)
    (tmp_path / "notes.txt").write_text("not a recording")
    assert main(["eval", str(tmp_path), "--mode", "adaptive"]) == 0
    text = capsys.readouterr().out
    assert "== adaptive (2 recordings)" in text
    assert "Walk-in-place" in text
    assert "1/1 (100%)" in text
    assert main(["eval", str(tmp_path), str(tmp_path / "missing")]) == 2     # a folder that is not one
    assert main(["eval", str(tmp_path), "--mode", "faithful", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["faithful"]
    assert {o["action"] for o in out["faithful"]} == {"Walk-in-place", "Wave-your-hand"}


# ------------------------------------------------------------------------------ against ground truth

def _performer_run(seed, timeline, seconds):
    from components.contact import Contact
    from components.locomotion import Locomotion
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    src = open_source(f"performer:{seed}", timeline=timeline)
    rows, lands = [], []
    with Simulation(src) as sim:
        def watch(s):
            rows.append((s.t, s.get(Locomotion).speed))
            c = s.get(Contact)
            lands.extend((c.t, int(f)) for f in np.flatnonzero(c.landed))
        sim.run(seconds, on_tick=watch)
    return np.array(rows), lands, src.ground_truth()


@pytest.mark.parametrize("seed", [1, 2])
def test_landings_match_the_performers_true_landings(seed):
    """Step detection (SPEC §4): detected landings against the virtual performer's true ones. A
    landing during one of the noise's leg swaps (held frames: contact.legs_crossed) is found when the
    hold ends, up to 0.2 s late (seed 2 at 6.96 s: 11 of 13 within 0.15 s)."""
    _, lands, truth = _performer_run(seed, [{"t": 0, "action": "stand"}, {"t": 1.0, "action": "walk"}], 8.0)
    true = [(x.t, 0 if x.foot == "left" else 1) for x in truth.landings if 1.5 < x.t < 7.8]
    found = [(t, f) for t, f in lands if 1.5 < t < 7.8]
    hit = sum(any(f == g and abs(t - u) <= 0.15 for u, g in found) for t, f in true)
    precise = sum(any(f == g and abs(t - u) <= 0.15 for u, g in true) for t, f in found)
    assert len(true) >= 8
    assert hit / len(true) >= 0.9                    # recall
    assert precise / len(found) >= 0.8               # precision


@pytest.mark.parametrize(("seed", "action"), [(1, "walk"), (2, "run")])
def test_stop_latency_from_the_true_last_landing(seed, action):
    """Stop latency (SPEC §4): the performer's true last landing to the character's speed < 0.05 m/s:
    the standing rule (beyond the fence of the user's own double supports), the root braking into
    it, then the splice fade. 0.10-0.35 s on these seeds (0.67-0.78 s before the support fence)."""
    rows, _, truth = _performer_run(seed, [{"t": 0, "action": "stand"}, {"t": 1.5, "action": action},
                                           {"t": 6.0, "action": "stand"}], 9.0)
    last = max(x.t for x in truth.landings)
    t, speed = rows[:, 0], rows[:, 1]
    assert speed[(t > 3.0) & (t < last)].min() > an.MOVING_SPEED     # it was moving until then
    stopped = t[(t > last) & (speed <= an.MOVING_SPEED)][0]
    assert 0.0 < stopped - last <= 0.6
