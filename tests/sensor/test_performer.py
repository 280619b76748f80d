"""The virtual performer: deterministic, a rigid body, stepping like a person, noisy like a Kinect."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game.errors import ScenarioError
from game.motion import quat
from game.sensor import body
from game.sensor.formats import read_recording
from game.sensor.frame import BONE_INDEX, INDEX, FrameSequence, SensorSource
from game.sensor.noise import Noise, add_noise
from game.sensor.performer import VirtualPerformer, parse_timeline
from tests.conftest import shared
from tests.sensor.samples import standing_joints

WALK = [{"t": 0, "action": "stand"}, {"t": 1, "action": "walk", "cadence": 1.8, "lift": 0.12},
        {"t": 13, "action": "stop"}]
RICH = [{"t": 0.5, "action": "walk"}, {"t": 5, "action": "run"}, {"t": 9, "action": "stop"},
        {"t": 9.5, "action": "wave", "duration": 2.0}, {"t": 12, "action": "turn", "yaw_deg": 35},
        {"t": 13.5, "action": "turn", "yaw_deg": -20, "body": True}, {"t": 16, "action": "arms", "pose": "t"},
        {"t": 17, "action": "leave", "side": "right"}, {"t": 22, "action": "return"}]


TIMELINES = {"walk": WALK, "rich": RICH}


def _gen(timeline, seconds, seed=1, **kw):
    p = VirtualPerformer(seed, timeline, **kw)
    return p, *p.generate(seconds)


@functools.lru_cache(maxsize=16)
def _cached(name: str, seconds: float, seed: int = 1, noise: tuple | str = "realistic"):
    """A run shared by several tests (read-only): timeline by name, noise as a preset or items."""
    return _gen(TIMELINES[name], seconds, seed, noise=dict(noise) if isinstance(noise, tuple) else noise)


def test_it_is_a_sensor_source_polled_on_its_own_clock():
    p = VirtualPerformer(3, noise="off")
    assert isinstance(p, SensorSource)
    assert not p.finished
    assert p.has_orientations
    f0 = p.poll(0.0)
    assert f0.timestamp == 0.0
    assert p.poll(0.01) is None                       # the next frame is due at 1/30 s
    f = p.poll(0.2)
    assert f.timestamp == pytest.approx(6 / 30)       # the newest of the frames due by then
    assert p.poll(0.2) is None


def test_deterministic_from_the_seed_whatever_the_polling():
    _, a, _ = _cached("rich", 12.0, 5)
    q = VirtualPerformer(5, RICH)
    rng = np.random.default_rng(0)
    t, got = 0.0, {}
    while t < 12.0:
        f = q.poll(t)
        if f is not None:
            got[round(f.timestamp * 30)] = f
        t += rng.uniform(0.0, 0.2)
    for k, f in got.items():
        assert_allclose(f.positions, a.positions[k], equal_nan=True)
        assert_allclose(f.confidence, a.confidence[k])
        assert_allclose(f.orientations, a.orientations[k], equal_nan=True)
    _, b, _ = _cached("rich", 12.0, 6)
    assert not np.allclose(a.positions, b.positions, equal_nan=True)


def test_bone_lengths_are_constant_before_noise():
    _, _, truth = _cached("rich", 26.0, noise="off")
    pos = truth.positions[truth.in_view]
    lengths = np.linalg.norm(pos[:, BONE_INDEX[:, 1]] - pos[:, BONE_INDEX[:, 0]], axis=-1)
    assert len(pos) > 500
    assert np.max(np.ptp(lengths, axis=0)) < 1e-9
    assert np.all(lengths > 0.05)


def test_child_sized_performer():
    _, seq, truth = _gen([{"t": 0.5, "action": "walk", "lift": 0.08}], 4.0, height=1.2, noise="off")
    p = truth.positions
    head_over_floor = p[:, INDEX["head"], 1] + 0.8
    assert 1.0 < np.median(head_over_floor) < 1.15                  # head centre ~0.92 H
    assert np.median(p[:, INDEX["left_foot"], 1]) == pytest.approx(-0.8 + 0.05 * 1.2, abs=0.01)


def test_placed_like_the_real_kinect_users():
    """Floor at y = -0.8 (sensor 0.8 m up), user ~3 m away, right side at +x, like Kinder-Gator."""
    _, seq, truth = _gen([], 2.0, noise="off")
    p = truth.positions[0]
    assert p[INDEX["left_foot"], 1] == pytest.approx(-0.8 + 0.05 * 1.75, abs=0.005)
    assert 2.5 <= p[INDEX["torso"], 2] <= 3.3
    assert p[INDEX["right_shoulder"], 0] > p[INDEX["left_shoulder"], 0] + 0.25
    assert p[INDEX["head"], 1] > p[INDEX["neck"], 1] > p[INDEX["torso"], 1] > p[INDEX["left_hip"], 1]


def test_landings_alternate_at_the_scripted_cadence_but_not_like_a_metronome():
    _, _, truth = _cached("walk", 14.0)
    lands = [x for x in truth.landings if x.kind == "walk"]
    feet = [x.foot for x in lands]
    assert len(lands) >= 18
    assert all(a != b for a, b in zip(feet, feet[1:], strict=False))              # strictly alternating
    steady = np.diff([x.t for x in lands])[3:]
    assert 1.0 / np.mean(steady) == pytest.approx(1.8, rel=0.05)
    cv = np.std(steady) / np.mean(steady)
    assert 0.01 < cv < 0.08                                          # variable, yet regular
    walking = (truth.t > 4) & (truth.t < 12)
    assert np.all(truth.gait[walking] == "walk")
    assert_allclose(np.median(truth.cadence[walking]), 1.8, rtol=0.05)
    assert np.all(truth.target_cadence[walking] == 1.8)
    # contacts: the true landing instants are when a foot comes down
    for x in lands[2:8]:
        k = int(np.ceil(x.t * 30 - 1e-9))
        side = 0 if x.foot == "left" else 1
        assert truth.contact[k, side]
        assert not truth.contact[k - 2, side]


def test_smooth_onset_and_stop():
    _, seq, truth = _cached("walk", 15.0, noise="off")
    lands = [x for x in truth.landings if x.kind == "walk"]
    lifts = []
    for x in lands:
        side = 0 if x.foot == "left" else 1
        window = (truth.t > x.t - 0.6) & (truth.t <= x.t)
        lifts.append(truth.foot_height[window, side].max())
    assert lifts[0] < 0.75 * np.median(lifts)                        # the first step is lower
    assert np.diff([x.t for x in lands])[0] > np.median(np.diff([x.t for x in lands]))   # and slower
    assert truth.gait[-1] == "stand"
    assert truth.t[truth.gait == "walk"].max() < 13.8
    v = np.linalg.norm(np.diff(truth.positions, axis=0), axis=-1) * 30
    assert v.max() < 4.0                                             # no jumps anywhere


def _stride_hz(t, y):
    y = y - y.mean()
    n = len(y)
    dt = np.median(np.diff(t))
    freq = np.fft.rfftfreq(8 * n, dt)
    spec = np.abs(np.fft.rfft(y * np.hanning(n), 8 * n))
    band = (freq > 0.4) & (freq < 3.0)
    return freq[band][np.argmax(spec[band])]


@pytest.mark.realdata
def test_walking_in_place_feet_look_like_kinder_gator():
    """Left-foot (ankle) height peak-to-peak and step rate of the default walk vs the real walks."""
    real_p2p, real_rate = [], []
    for path in sorted(shared("kinect", "kinder-gator-dev").glob("*/*-Walk-in-place-[0-9]*.csv")):
        seq = read_recording(path)
        y = seq.positions[seq.valid, INDEX["left_foot"], 1]
        real_p2p.append(np.percentile(y, 98) - np.percentile(y, 2))
        real_rate.append(2 * _stride_hz(seq.timestamps[seq.valid], y))
    assert len(real_p2p) >= 4                          # one per participant
    _, seq, _ = _gen([{"t": 0.0, "action": "walk"}], 12.0)
    t, y = seq.timestamps[60:], seq.positions[60:, INDEX["left_foot"], 1]
    p2p = np.percentile(y, 98) - np.percentile(y, 2)
    assert min(real_p2p) <= p2p <= max(real_p2p)
    assert 0.5 * np.median(real_p2p) <= p2p <= 2.0 * np.median(real_p2p)
    rate = 2 * _stride_hz(t, y)
    assert rate == pytest.approx(np.median(real_rate), rel=0.25)
    assert 1.4 <= np.median(real_rate) <= 1.8                         # the brief's ~1.6 steps/s


def test_running_has_flight_phases_and_walking_none():
    tl = [{"t": 0.5, "action": "walk"}, {"t": 6, "action": "run", "cadence": 2.8}, {"t": 12, "action": "stop"}]
    _, seq, truth = _gen(tl, 13.0, noise="off")
    airborne = ~truth.contact[:, 0] & ~truth.contact[:, 1]
    run = (truth.t > 8) & (truth.t < 11.5)
    walk = (truth.t > 2) & (truth.t < 6)
    assert np.all(truth.gait[run] == "run")
    assert airborne[run].mean() > 0.15
    assert not airborne[walk].any()
    lifted = truth.foot_height[airborne]
    assert np.all(lifted > 0.0)
    assert np.median(lifted.min(axis=1)) > 0.02
    pelvis = truth.positions[:, INDEX["torso"], 1]
    assert np.ptp(pelvis[run]) > 2.5 * np.ptp(pelvis[walk])         # bouncing, not gliding
    run_lands = [x for x in truth.landings if x.kind == "run" and 8 < x.t < 11.5]
    assert 1.0 / np.mean(np.diff([x.t for x in run_lands])) == pytest.approx(2.8, rel=0.06)


def test_weight_shift_knee_lift_and_counter_arm_swing():
    _, _, truth = _cached("walk", 15.0, noise="off")
    p = truth.positions
    t = truth.t
    walking = (t > 3) & (t < 12)
    left_up = walking & (truth.foot_height[:, 0] > 0.06)
    right_up = walking & (truth.foot_height[:, 1] > 0.06)
    # the pelvis moves over the standing foot (the user's right is +x)
    assert p[left_up, INDEX["torso"], 0].mean() > p[right_up, INDEX["torso"], 0].mean() + 0.015
    # knee lift with hip flexion: the lifted side's knee comes forward (toward the sensor) and up
    assert np.mean(p[left_up, INDEX["left_knee"], 2] - p[left_up, INDEX["right_knee"], 2]) < -0.08
    assert np.mean(p[left_up, INDEX["left_knee"], 1] - p[left_up, INDEX["right_knee"], 1]) > 0.03
    # counter arm swing: with the left knee up the right hand is forward
    assert np.mean(p[left_up, INDEX["right_hand"], 2] - p[left_up, INDEX["left_hand"], 2]) < -0.04
    assert np.mean(p[right_up, INDEX["left_hand"], 2] - p[right_up, INDEX["right_hand"], 2]) < -0.04


def _foot_toe_up(orientations):
    """Toe direction's height component of the feet (rest: toes toward the sensor, -Z)."""
    toes = quat.rotate(orientations[:, [INDEX["left_foot"], INDEX["right_foot"]]], np.array([0.0, 0.0, -1.0]))
    return toes[..., 1]


def test_heel_first_landings_when_walking():
    _, seq, truth = _cached("walk", 15.0, noise="off")
    up = _foot_toe_up(seq.orientations)
    at_landing = [up[int(np.floor(x.t * 30)), 0 if x.foot == "left" else 1]
                  for x in truth.landings if x.kind == "walk"]
    assert np.median(at_landing) > np.sin(np.radians(5))             # toes up: the heel lands first
    off = [up[int(np.ceil(x.t * 30)), 0 if x.foot == "left" else 1] for x in truth.liftoffs if x.kind == "walk"]
    assert np.median(off) < -np.sin(np.radians(3))                   # toes down at push-off


def test_orientations_turn_the_rest_pose_into_the_current_pose():
    p, seq, truth = _cached("rich", 26.0, noise="off")
    rest, _ = body.to_sensor(p.skeleton.rest_positions()[body.SENSOR_NODE], None, p.distance, p.sensor_height)
    segments = [("torso", "neck", "torso"), ("neck", "head", "head"),
                ("left_shoulder", "left_elbow", "left_shoulder"), ("right_elbow", "right_hand", "right_elbow"),
                ("left_hip", "left_knee", "left_hip"), ("right_knee", "right_foot", "right_knee")]
    seen = seq.tracked
    assert seen.sum() > 500
    for a, b, owner in segments:
        r = rest[INDEX[b]] - rest[INDEX[a]]
        now = truth.positions[seen, INDEX[b]] - truth.positions[seen, INDEX[a]]
        assert_allclose(quat.rotate(seq.orientations[seen, INDEX[owner]], r), now, atol=1e-9)


def test_positions_only_option():
    _, seq, _ = _gen(WALK, 2.0, has_orientations=False)
    assert seq.orientations is None
    assert VirtualPerformer(0, has_orientations=False).poll(0.0).orientations is None


def _noise_run(**kinds):
    return _cached("walk", 20.0, 2, tuple(sorted({"preset": "off", **kinds}.items())))


def test_noise_off_gives_the_clean_truth():
    _, seq, truth = _noise_run()
    assert_allclose(seq.positions, truth.positions)
    assert np.all(seq.confidence == 1.0)
    assert seq.tracked.all()


def test_jitter_is_centimetres_on_the_feet_and_less_on_the_torso():
    _, seq, truth = _noise_run(jitter=1.0)
    err = seq.positions - truth.positions
    sd = err.std(axis=0).mean(axis=1)
    assert 0.003 < sd[INDEX["left_foot"]] < 0.015
    assert sd[INDEX["left_foot"]] > 2.0 * sd[INDEX["torso"]]
    assert np.isfinite(seq.positions).all()
    assert np.all(seq.confidence == 1.0)


def test_each_fault_kind_shows_only_when_switched_on():
    """The kinds one at a time on the performer's clean walk (add_noise runs the performer's own
    SensorNoise over a recording: the same code, without re-simulating the body)."""
    _, _, truth = _cached("walk", 15.0, 2, "off")
    clean = FrameSequence(truth.t, truth.positions, np.ones(truth.positions.shape[:2]), meta={"nominal_fps": 30.0})

    def only(**kinds):
        return add_noise(clean, {"preset": "off", **kinds}, seed=2)

    assert_allclose(only().positions, clean.positions)
    frozen = np.all(np.diff(only(freezes=30.0).positions, axis=0) == 0, axis=(1, 2))
    assert frozen.any()
    assert not np.all(np.diff(clean.positions, axis=0) == 0, axis=(1, 2)).any()

    seq = only(foot_swaps=10.0)
    lf, rf = INDEX["left_foot"], INDEX["right_foot"]
    swapped = np.all(seq.positions[:, lf] == clean.positions[:, rf], axis=1)
    assert 0 < swapped.sum() < 0.2 * len(seq)

    seq = only(nan_bursts=10.0)
    gone = np.isnan(seq.positions[..., 0])
    assert gone.any()
    assert np.all(seq.confidence[gone] == 0)

    assert set(np.unique(only(confidence_drops=20.0).confidence)) >= {0.5, 1.0}
    assert (~only(dropouts=6.0).tracked).any()
    assert np.linalg.norm(only(spikes=10.0).positions - clean.positions, axis=-1).max() > 0.04


def test_faults_can_be_added_to_a_real_recording():
    seq = FrameSequence(np.arange(300) / 30.0, np.tile(standing_joints(), (300, 1, 1)), np.ones((300, 15)),
                        meta={"nominal_fps": 30.0})
    noisy = add_noise(seq, "harsh", seed=4)
    assert noisy.meta["noise_seed"] == 4
    assert np.nanstd(noisy.positions - seq.positions) > 0.003
    assert (~noisy.tracked).any() or np.isnan(noisy.positions).any()
    assert_allclose(add_noise(seq, "harsh", seed=4).positions, noisy.positions, equal_nan=True)


def test_fault_streams_are_independent():
    """Switching freezes on changes only the frozen frames, not the jitter anywhere else."""
    _, a, _ = _noise_run(jitter=1.0)
    _, b, truth = _noise_run(jitter=1.0, freezes=10.0)
    frozen = np.concatenate([[False], np.all(np.diff(b.positions, axis=0) == 0, axis=(1, 2))])
    assert frozen.any()
    assert_allclose(a.positions[~frozen], b.positions[~frozen])
    assert any("freezes" in f for f in truth.faults)


def test_scripted_faults_from_the_timeline():
    tl = WALK + [{"t": 3.0, "action": "fault", "kind": "nan_bursts", "duration": 0.2, "joints": ["left_foot"]},
                 {"t": 5.0, "action": "fault", "kind": "dropouts", "duration": 0.5}]
    _, seq, _ = _gen(tl, 7.0, noise="off")
    k = int(3.0 * 30)
    assert np.isnan(seq.positions[k, INDEX["left_foot"]]).all()
    assert np.isfinite(seq.positions[k, INDEX["head"]]).all()
    assert not seq.tracked[int(5.1 * 30)]
    assert seq.tracked[int(6.0 * 30)]


def test_turns_waves_and_arm_poses():
    tl = [{"t": 0.5, "action": "turn", "yaw_deg": 40}, {"t": 3, "action": "turn", "yaw_deg": 0},
          {"t": 4, "action": "wave", "duration": 2}, {"t": 7, "action": "turn", "yaw_deg": -60, "body": True},
          {"t": 11, "action": "arms", "pose": "up"}]
    _, seq, truth = _gen(tl, 13.0, noise="off")
    p = truth.positions
    k = int(2.5 * 30)
    assert np.degrees(truth.torso_yaw[k]) == pytest.approx(40, abs=2)
    # turned to its left: seen from the sensor the right shoulder comes forward (smaller z)
    assert p[k, INDEX["right_shoulder"], 2] < p[k, INDEX["left_shoulder"], 2] - 0.15
    assert abs(p[k, INDEX["left_hip"], 2] - p[k, INDEX["right_hip"], 2]) < 0.05     # the pelvis stays
    k = int(5 * 30)
    assert truth.waving[k]
    assert p[k, INDEX["right_hand"], 1] > p[k, INDEX["head"], 1]
    k = int(10.5 * 30)
    assert np.degrees(truth.heading[k]) == pytest.approx(-60, abs=3)
    assert p[k, INDEX["left_hip"], 2] < p[k, INDEX["right_hip"], 2] - 0.05         # the whole body turned
    assert "shuffle" in set(truth.gait)                                             # by stepping round
    k = int(12.5 * 30)
    assert p[k, INDEX["left_hand"], 1] > p[k, INDEX["head"], 1]
    assert p[k, INDEX["right_hand"], 1] > p[k, INDEX["head"], 1]


def test_leaves_the_view_and_comes_back_as_a_new_user():
    tl = [{"t": 0.5, "action": "leave", "side": "left"}, {"t": 7, "action": "return"}]
    _, seq, truth = _gen(tl, 16.0)
    assert seq.tracked[0]
    assert seq.tracked[-1]
    away = ~truth.in_view
    assert away.sum() > 60
    assert not seq.tracked[away].any()
    assert np.isnan(seq.positions[away]).all()
    assert np.all(seq.confidence[away] == 0)
    ids = seq.user_ids[seq.tracked]
    assert ids[0] == 1
    assert ids[-1] == 2
    gone = np.flatnonzero(away)
    # it left to its own left, which is -x seen from the sensor
    assert truth.positions[gone[0] - 1, INDEX["torso"], 0] < -1.0
    assert truth.moving[gone[0] - 5]
    back = truth.positions[-1, INDEX["torso"]]
    assert abs(back[0]) < 0.05
    assert abs(np.degrees(truth.heading[-1])) < 3


def test_live_commands_drive_it():
    p = VirtualPerformer(4, noise="off")
    p.poll(1.0)
    p.command("walk", cadence=2.0)
    p.poll(6.0)
    assert p.state["gait"] == "walk"
    p.command("turn", +1)
    p.command("turn", +1)
    p.command("wave")
    p.poll(8.0)
    assert np.degrees(p.state["torso_yaw"]) == pytest.approx(30, abs=2)
    assert p.state["waving"]
    p.command("stop")
    p.poll(10.0)
    truth = p.ground_truth()
    assert p.state["gait"] == "stand"
    walk_lands = [x for x in truth.landings if x.kind == "walk"]
    assert 1.0 / np.mean(np.diff([x.t for x in walk_lands[3:]])) == pytest.approx(2.0, rel=0.06)
    assert walk_lands[-1].t < 8.0 + 1.0
    p.command("faster")
    assert p._walk["cadence"] == 2.0            # applied at the next frame, not at once
    p.poll(10.1)
    assert p._walk["cadence"] == pytest.approx(2.2)
    for bad in (lambda: p.command("jog"), lambda: p.command("walk", cadence=9.0),
                lambda: p.command("turn", "left"), lambda: p.command("arms", "sideways"),
                lambda: p.command("stop", 1)):
        with pytest.raises(ScenarioError):
            bad()


def test_timeline_forms_and_errors():
    toml_like = [{"t": 0, "action": "stand"}, {"t": 2, "action": "walk", "cadence": 1.8, "lift": 0.12},
                 {"t": 8, "action": "turn", "yaw_deg": 30}]
    tuples = [(0, "stand"), (2, "walk", {"cadence": 1.8, "lift": 0.12}), (8.0, "turn", {"yaw_deg": 30})]
    assert parse_timeline(toml_like) == parse_timeline(tuples)
    assert [e[0] for e in parse_timeline([(5, "stop"), (1, "walk")])] == [1.0, 5.0]
    for bad, words in [([{"t": 1, "action": "fly"}], "unknown action"),
                       ([{"t": -1, "action": "walk"}], "t must be"),
                       ([{"action": "walk"}], "t must be"),
                       ([{"t": 1, "action": "walk", "speed": 3}], "no parameter 'speed'"),
                       ([{"t": 1, "action": "walk", "cadence": "fast"}], "cadence must be a number"),
                       ([{"t": 1, "action": "turn", "body": 1}], "true or false"),
                       ([{"t": 1, "action": "fault", "kind": "fire"}], "kind must be one of"),
                       ([{"t": 1, "action": "fault", "kind": "nan_bursts", "joints": ["tail"]}], "unknown joint"),
                       ("walk", "must be a list"), ([42], "expected a table")]:
        with pytest.raises(ScenarioError, match=words) as e:
            parse_timeline(bad)
        assert "\n" not in str(e.value)


def test_noise_option_forms():
    assert Noise.parse("off") == Noise.off()
    assert Noise.parse(False) == Noise.off()
    assert Noise.parse(None) == Noise.realistic() == Noise.parse("realistic")
    assert Noise.parse({"preset": "off", "jitter": 2.0}) == Noise(**{**Noise.off().__dict__, "jitter": 2.0})
    assert Noise.parse({"nan_bursts": True}).nan_bursts == Noise.harsh().nan_bursts * 0 + Noise.realistic().nan_bursts
    for bad in ("loud", {"sparkles": 1.0}, {"jitter": -1.0}, 3):
        with pytest.raises(ScenarioError):
            Noise.parse(bad)


def test_ground_truth_memory_is_bounded():
    p = VirtualPerformer(0, [{"t": 0, "action": "walk"}], truth_window=2.0, noise="off")
    p.poll(10.0)
    truth = p.ground_truth()
    assert len(truth) == 61
    assert truth.t[0] == pytest.approx(8.0)
    assert all(x.t >= 8.0 for x in truth.landings)
