"""The verified start rule's pieces (game.motion.verifier, gesture's decision points and support
fence) on constructed input with known answers."""

import dataclasses
import json
import math

import numpy as np
import pytest

from game.motion import gesture as gs
from game.motion import verifier as vf
from game.sensor.frame import INDEX
from tests.motion.footwork import DT, footwork

F = len(vf.FEATURE_NAMES)


# ------------------------------------------------------------------------------ body angles

def _standing(thigh=0.45, shank=0.45, width=0.1):
    """A sensor skeleton standing upright facing the sensor (-Z): +Y up, the left leg at -X."""
    P = np.zeros((15, 3))
    P[INDEX["neck"]] = [0.0, 0.5, 2.5]
    for side, x in (("left", -width), ("right", width)):
        P[INDEX[f"{side}_hip"]] = [x, 0.0, 2.5]
        P[INDEX[f"{side}_knee"]] = [x, -thigh, 2.5]
        P[INDEX[f"{side}_foot"]] = [x, -thigh - shank, 2.5]
    return P


def test_standing_straight_has_no_flexion_abduction_or_pitch():
    angles, pitch = vf.body_angles(_standing())
    np.testing.assert_allclose(angles, 0.0, atol=1e-9)
    assert pitch == pytest.approx(0.0, abs=1e-9)


def test_thigh_raised_forward_toward_the_sensor_is_hip_flexion_and_the_hanging_shank_knee_flexion():
    P = _standing()
    P[INDEX["left_knee"]] = [-0.1, 0.0, 2.5 - 0.45]          # thigh horizontal, toward the sensor
    P[INDEX["left_foot"]] = [-0.1, -0.45, 2.5 - 0.45]        # shank hanging down
    angles, _ = vf.body_angles(P)
    assert angles[0, 0] == pytest.approx(math.pi / 2)        # hip flexion 90 deg
    assert angles[0, 2] == pytest.approx(math.pi / 2)        # knee flexion 90 deg
    np.testing.assert_allclose(angles[1], 0.0, atol=1e-9)    # the right leg still


def test_abduction_is_outward_for_either_leg_and_angles_do_not_depend_on_size():
    P = _standing()
    P[INDEX["left_knee"]] = [-0.1 - 0.45 * math.sin(0.3), -0.45 * math.cos(0.3), 2.5]    # left leg out
    P[INDEX["right_knee"]] = [0.1 + 0.45 * math.sin(0.2), -0.45 * math.cos(0.2), 2.5]    # right leg out
    P[INDEX["left_foot"]] = P[INDEX["left_knee"]] + [-0.45 * math.sin(0.3), -0.45 * math.cos(0.3), 0.0]
    P[INDEX["right_foot"]] = P[INDEX["right_knee"]] + [0.45 * math.sin(0.2), -0.45 * math.cos(0.2), 0.0]
    angles, _ = vf.body_angles(P)
    assert angles[0, 1] == pytest.approx(0.3)
    assert angles[1, 1] == pytest.approx(0.2)
    child, _ = vf.body_angles(0.6 * P)
    np.testing.assert_allclose(child, angles, atol=1e-12)


def test_a_missing_joint_gives_nan_angles_not_an_error():
    P = _standing()
    P[INDEX["left_knee"]] = np.nan
    angles, _ = vf.body_angles(P)
    assert np.isnan(angles[0]).all()


# ------------------------------------------------------------------------------ swing cues

def _raw(lift=(0.0, 0.0), height=(0.0, 0.0), feet=((0.1, 0, 0), (-0.1, 0, 0)), root=(0, 0.9, 0), yaw=0.0,
         angles=((0.0,) * 3,) * 2, pitch=0.0):
    facing = np.array([math.sin(yaw), 0.0, math.cos(yaw)])
    return vf.frame_cues(np.array(lift), np.array(height), np.array(feet, dtype=float), np.array(root, dtype=float),
                         facing, np.zeros(2), np.zeros(2), 0.0, yaw, np.asarray(angles, dtype=float), pitch), facing


def _col(name):
    return vf.CUE_NAMES.index(name)


def test_cues_keep_peaks_gains_and_changes_from_the_lift_off():
    sc = vf.SwingCues()
    up, _down = np.array([True, False]), np.array([False, True])
    raw, fc = _raw(lift=(0.02, 0), root=(0, 0.9, 0), angles=[[0.1, 0, 0.2], [0.0, 0.0, 0.5]])
    sc = vf.cues_update(sc, raw, fc, lifted=up, up=up, carried=up, landed=np.zeros(2, bool))   # left lifts
    raw, fc = _raw(lift=(0.10, 0), height=(0.05, 0), feet=((0.1, 0, 0.2), (-0.1, 0, 0)), root=(0, 0.95, 0),
                   angles=[[0.6, 0, 0.9], [0.0, 0.0, 0.3]])
    sc = vf.cues_update(sc, raw, fc, lifted=np.zeros(2, bool), up=up, carried=up, landed=np.zeros(2, bool))
    raw, fc = _raw(lift=(0.04, 0), feet=((0.1, 0, 0.05), (-0.1, 0, 0)), root=(0, 0.9, 0),
                   angles=[[0.2, 0, 0.3], [0.0, 0.0, 0.5]])
    sc = vf.cues_update(sc, raw, fc, lifted=np.zeros(2, bool), up=up, carried=up, landed=np.zeros(2, bool))
    left = sc.peak[0]
    assert left[_col("lift")] == pytest.approx(0.10)                    # peak
    assert left[_col("height")] == pytest.approx(0.05)
    assert left[_col("reach")] == pytest.approx(0.2)                    # from where it lifted
    assert left[_col("fwd")] == pytest.approx(0.2)                      # gain along the facing
    assert left[_col("rise")] == pytest.approx(0.05)                    # the root rose 5 cm
    assert left[_col("hip_flex")] == pytest.approx(0.5)                 # 0.6 - 0.1
    assert left[_col("knee_flex")] == pytest.approx(0.7)                # 0.9 - 0.2
    assert left[_col("other_knee_flex")] == pytest.approx(0.2)          # |0.3 - 0.5|: either way
    v = vf.swing_vector(sc, 0, 0.1, raw)
    assert v[0] == pytest.approx(0.1)                                   # duration
    assert v[1] == pytest.approx(1.0)                                   # carried all along
    assert v[2] == pytest.approx(0.05)                                  # net: 5 cm from the lift-off spot


def test_twist_wraps_around_pi():
    sc = vf.SwingCues()
    up = np.array([True, False])
    raw, fc = _raw(yaw=math.radians(179.0))
    sc = vf.cues_update(sc, raw, fc, lifted=up, up=up, carried=up, landed=np.zeros(2, bool))
    raw, fc = _raw(yaw=math.radians(-179.0))
    sc = vf.cues_update(sc, raw, fc, lifted=np.zeros(2, bool), up=up, carried=up, landed=np.zeros(2, bool))
    assert sc.peak[0, _col("twist")] == pytest.approx(math.radians(2.0))


def test_dp_vector_and_transform():
    a, b = np.arange(len(vf.SWING_NAMES), dtype=float), np.zeros(len(vf.SWING_NAMES))
    x = vf.dp_vector("lift", 3.0, 5, a, b)
    assert x.shape == (F,)
    z = vf.transform(x)
    assert z[vf.FEATURE_NAMES.index("is_lift")] == 1.0
    assert z[vf.FEATURE_NAMES.index("gap")] == 2.0                      # clipped
    assert z[vf.FEATURE_NAMES.index("chain")] == 3.0                    # capped
    i = vf.FEATURE_NAMES.index("a_lift")
    assert z[i] == pytest.approx(math.log(x[i] + vf.LOG_OFFSET))
    assert z[vf.FEATURE_NAMES.index("a_dur")] == x[vf.FEATURE_NAMES.index("a_dur")]     # durations as they are


# ------------------------------------------------------------------------------ the model and its file

def _verifier(coef=None, intercept=0.0, envelope=None, threshold=0.5, confirm=2 / 30, min_swing=0.1):
    return vf.Verifier(vf.FEATURE_NAMES, np.zeros(F), np.ones(F), np.zeros(F) if coef is None else coef,
                       intercept, envelope or {}, {"lift": threshold, "land": threshold}, confirm, min_swing)


def _x(**values):
    x = np.zeros(F)
    x[vf.FEATURE_NAMES.index("a_dur")] = 0.3
    x[vf.FEATURE_NAMES.index("b_dur")] = 0.3
    for k, v in values.items():
        x[vf.FEATURE_NAMES.index(k)] = v
    return x


def test_probability_is_the_logistic_of_the_standardised_transform():
    coef = np.zeros(F)
    coef[vf.FEATURE_NAMES.index("a_knee_flex")] = 2.0
    v = _verifier(coef, intercept=-1.0)
    assert v.probability(_x(a_knee_flex=1.0)) == pytest.approx(1 / (1 + math.exp(-1.0)))
    assert v.starts("lift", _x(a_knee_flex=1.0)) == (True, pytest.approx(0.7310585786))
    assert v.starts("land", _x(a_knee_flex=0.0))[0] is False


def test_outside_the_envelope_or_a_swing_too_short_scores_zero():
    v = _verifier(intercept=5.0, envelope={"a_tilt": (None, 0.5)})
    assert v.probability(_x(a_tilt=0.4)) > 0.99
    assert v.probability(_x(a_tilt=0.6)) == 0.0
    assert v.probability(_x(a_dur=0.05)) == 0.0                          # A's swing: a flicker
    assert v.probability(_x(is_lift=0.0, b_dur=0.05)) == 0.0             # a land DP's B swing too
    assert v.probability(_x(is_lift=1.0, b_dur=0.05)) > 0.99             # a lift DP's B is under way


def test_the_verifier_file_round_trips_and_rejects_others(tmp_path):
    v = _verifier(np.linspace(-1, 1, F), 0.3, {"a_tilt": (None, 0.5), "b_reach": (0.01, 0.4)}, 0.61)
    path = tmp_path / "v.json"
    vf.write_verifier(v, path)
    w = vf.load_verifier(path)
    np.testing.assert_array_equal(w.coef, v.coef)
    assert w.envelope == v.envelope
    assert w.threshold == v.threshold
    assert w.min_swing == v.min_swing
    data = json.loads(path.read_text())
    for bad, why in (({**data, "format": "x"}, "not a walk verifier"), ({**data, "version": 99}, "version 99"),
                     ({**data, "features": ["is_lift"]}, "features"), ({k: v for k, v in data.items() if k != "coef"},
                                                                       "malformed")):
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=why):
            vf.load_verifier(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="cannot read"):
        vf.load_verifier(tmp_path / "missing.json")


# ------------------------------------------------------------------------------ decision points

def _frames(left, right, seconds, lift=0.10):
    """Footwork at 30 Hz, each foot up during its (start, end) spans, with sensor-skeleton angles."""
    return footwork(left, right, seconds, lift=lift, height=0.05, flex=0.0, swing_angles=True)


def _run(frames, **settings):
    s = gs.WalkSettings(**{"start_rule": "verified", "verifier": gs.NO_VERIFIER, **settings})
    st, dps, events = gs.WalkState(), [], []
    for obs in frames:
        st = gs.walk_update(st, s, obs)
        dps += [(round(obs.t, 3), k, round(c, 3), x) for k, c, x, _ in st.dps]
        if st.event:
            events.append((round(obs.t, 3), st.event))
    return dps, events, st


WALK = [(1.0, 1.4), (2.2, 2.6)], [(1.6, 2.0), (2.8, 3.2)]     # left, right swings: 0.4 s, 0.2 s double supports


def test_decision_points_come_at_the_second_foot_lift_and_landing():
    dps, events, _ = _run(_frames(*WALK, 3.5))
    assert events == []                                        # the verifier off: never starts
    kinds = [(t, k, c) for t, k, c, _ in dps]
    # the right lifts at 1.6 after the left's swing: lift DPs 2 and 3 frames on; it lands at 2.0
    assert kinds[:3] == [(1.667, "lift", 0.067), (1.7, "lift", 0.1), (2.0, "land", 0.0)]
    assert [t for t, k, c in kinds if k == "land"] == [2.0, 2.6, 3.2]
    x = dict(zip(vf.FEATURE_NAMES, dps[2][3], strict=True))
    assert x["gap"] == pytest.approx(0.2)                      # the left landed at 1.4, the right lifted at 1.6
    assert x["a_dur"] == pytest.approx(0.4)
    assert x["b_dur"] == pytest.approx(0.4)
    # the swings' joint angles rise from 0 at lift-off (sampled at 1/30 s: the sine's top within 1%)
    assert x["a_knee_flex"] == pytest.approx(0.9, rel=0.01)
    assert x["b_hip_flex"] == pytest.approx(0.5, rel=0.01)
    assert [dict(zip(vf.FEATURE_NAMES, d[3], strict=True))["chain"] for d in dps if d[1] == "land"] == [0, 1, 2]


def test_no_decision_point_for_one_foot_alone_a_flicker_or_a_user_who_was_lost(tmp_path):
    dps, _, _ = _run(_frames([(1.0, 1.4), (2.0, 2.4)], [], 3.0))
    assert dps == []                                            # one leg lifted twice: no alternation
    path = tmp_path / "v.json"
    vf.write_verifier(_verifier(threshold=1.0), path)            # (confirm 2/30 s)
    dps, _, _ = _run(_frames([(1.0, 1.4)], [(1.6, 1.633)], 2.5), verifier=str(path))
    assert dps == []                                            # a one-frame right "swing": not up for confirm
    dps, _, _ = _run(_frames([(1.0, 1.4)], [(1.6, 1.7)], 2.5), verifier=str(path))
    assert [(t, k) for t, k, _, _ in dps] == [(1.667, "lift"), (1.7, "land")]
    frames = _frames(*WALK, 3.5)
    frames = [dataclasses.replace(f, lost_for=0.1) if 1.45 < f.t < 1.55 else f for f in frames]
    dps, _, _ = _run(frames)
    assert dps[0][0] >= 2.2                                     # the left's swing before the loss leads nowhere


def test_the_verified_rule_starts_on_the_first_decision_point_its_verifier_accepts(tmp_path):
    coef = np.zeros(F)
    coef[vf.FEATURE_NAMES.index("b_knee_flex")] = 4.0           # B's knee bending: walking
    path = tmp_path / "v.json"
    vf.write_verifier(_verifier(coef, intercept=-2.0, threshold=0.6), path)
    _, events, st = _run(_frames(*WALK, 3.5), verifier=str(path))
    # at the right's lift (confirm 2/30 s) B's knee has flexed 0.45 rad (p = 1 / (1 + e^0.2) = 0.45);
    # at its landing 0.9 rad: p = 1 / (1 + e^-1.6) = 0.83
    assert events[0] == (2.0, "start")
    assert st.phase == "walking"
    vf.write_verifier(_verifier(coef, intercept=-2.0, threshold=0.9), path)
    _, events, _ = _run(_frames(*WALK, 3.5), verifier=str(path))
    assert events == []


# ------------------------------------------------------------------------------ the support fence

def test_support_fence_is_tukeys_with_the_frames_resolution():
    assert math.isnan(gs.support_quartiles((0.1,))[1])                            # fewer than two
    assert math.isnan(gs.support_quartiles((0.1, 0.2), count=3)[1])
    q3, fence = gs.support_quartiles((0.07, 0.1))                                # two: q1 0.0775, q3 0.0925
    assert q3 == pytest.approx(0.0925)
    assert fence == pytest.approx(0.0925 + 1.5 * gs.SUPPORT_RESOLUTION)
    q3, fence = gs.support_quartiles((0.1, 0.1, 0.1, 0.1))
    assert q3 == pytest.approx(0.1)
    assert fence == pytest.approx(0.1 + 1.5 * gs.SUPPORT_RESOLUTION)
    q3, fence = gs.support_quartiles((0.0, 0.1, 0.2, 0.3, 0.4))
    assert q3 == pytest.approx(0.3)
    assert fence == pytest.approx(0.3 + 1.5 * 0.2)


def test_standing_stops_at_the_users_own_fence():
    s = gs.WalkSettings(start_rule="lift")
    left = [(1.0, 1.4), (2.2, 2.6), (3.4, 3.8)]
    right = [(1.6, 2.0), (2.8, 3.2), (4.0, 4.4)]
    st, stop = gs.WalkState(), None
    for obs in _frames(left, right, 6.0):
        st = gs.walk_update(st, s, obs)
        if st.event.startswith("stop"):
            stop = (obs.t, st.event)
    # double supports of 0.2 s: q3 0.2, fence 0.2 + 1.5 x two frames = 0.3 s after the last landing (4.4)
    assert st.supports[-3:] == pytest.approx((0.2, 0.2, 0.2), abs=1e-9)
    assert stop[1] == "stop:standing"
    assert stop[0] == pytest.approx(4.4 + 0.3, abs=1.5 * DT)


def test_a_pause_of_two_seconds_or_more_starts_the_next_bouts_double_supports_afresh():
    *_, st = _run(_frames([(0.5, 0.7)], [(1.5, 1.7)], 2.5))
    assert st.supports == pytest.approx((0.5, 0.8))             # both down 0-0.5, then 0.7-1.5
    *_, st = _run(_frames([(0.5, 0.7)], [(3.0, 3.2)], 4.0))
    assert st.supports == ()                                    # 0.7-3.0 is a pause, not a step's support


def test_two_double_supports_of_a_bout_set_the_standing_deadline():
    """The first steps' own rhythm ends a walk that stops after them (the make-the-letter-X false
    start of docs/recogniser.md: two supports of 0.07 and 0.1 s, then both feet down), where the
    period's deadline would wait 0.45 s or more."""
    s = gs.WalkSettings()
    assert gs.standing_deadline(0.6, s, (0.07, 0.1)) == pytest.approx(0.0925 + 1.5 * gs.SUPPORT_RESOLUTION)
    assert gs.standing_deadline(0.6, s, (0.1,)) == pytest.approx(max(s.stand_min, s.stand_factor * 0.6))
    three = dataclasses.replace(s, fence_supports=3)
    assert gs.standing_deadline(0.6, three, (0.07, 0.1)) == pytest.approx(max(s.stand_min, s.stand_factor * 0.6))


def test_brake_starts_two_frames_past_the_third_quartile_and_ends_at_the_fence():
    s = gs.WalkSettings()
    st = gs.WalkState(phase="walking", both_down_since=0.0, supports=(0.05, 0.1, 0.15, 0.2))
    q3, fence = 0.1625, 0.1625 + 1.5 * 0.075                   # IQR 0.075
    start = q3 + gs.SUPPORT_RESOLUTION
    assert gs.standing_deadline(0.6, s, st.supports) == pytest.approx(fence)
    assert gs.brake_factor(st, start - 0.01, s) == 1.0
    mid = 0.5 * (start + fence)
    assert gs.brake_factor(st, mid, s) == pytest.approx(0.5)
    assert gs.brake_factor(st, fence, s) == pytest.approx(0.0)
    far = dataclasses.replace(st, supports=(0.3, 0.6, 0.9))     # a user whose feet linger: capped
    assert gs.standing_deadline(0.6, s, far.supports) == pytest.approx(s.stand_min)
