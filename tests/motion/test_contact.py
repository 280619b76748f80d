"""Foot contacts (paper §3.2.1): eq. (4), eq. (5), the knee cue, and the two threshold modes."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game.motion import contact as ct
from game.motion import quat
from tests.conftest import humanoid_skeleton

DT = 1.0 / 30.0


# ------------------------------------------------------------------------------ eq. (4), (5), test

def test_eq4_speed_is_distance_over_dt_rounded_to_n_decimals():
    prev = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    now = np.array([[0.03, 0.04, 0.0], [1.0, 0.0123, 0.0]])      # 0.05 m and 0.0123 m in 1/30 s
    assert_allclose(ct.eq4_foot_speed(now, prev, DT, 1), [1.5, 0.4])     # 1.5 m/s, 0.369 -> 0.4
    assert_allclose(ct.eq4_foot_speed(now, prev, DT, 2), [1.5, 0.37])
    assert_allclose(ct.eq4_foot_speed(now, prev, 0.1, 1), [0.5, 0.1])    # 0.123 m/s -> 0.1


def test_eq5_raise_is_min_plus_delta_per_quantity():
    p_max, v_max = ct.eq5_raise(np.array([0.05, 0.08]), np.array([0.7, 0.3]), 0.02, 0.1)
    assert p_max == pytest.approx(0.07)
    assert v_max == pytest.approx(0.4)


def test_contact_needs_both_height_and_speed_under_threshold():
    got = ct.contact_test(np.array([0.01, 0.01, 0.09, 0.09]), np.array([0.1, 0.9, 0.1, 0.9]), 0.05, 0.5)
    assert got.tolist() == [True, False, False, False]


def test_faithful_rule_raises_when_no_foot_is_down():
    s = ct.ContactSettings(mode="faithful")
    contact, p_max, v_max = ct.faithful_contacts(np.array([0.10, 0.20]), np.array([0.0, 0.3]), 0.04, 0.5, s)
    assert p_max == pytest.approx(0.12)
    assert v_max == pytest.approx(0.1)
    assert contact.tolist() == [True, False]
    kept = ct.faithful_contacts(np.array([0.01, 0.20]), np.array([0.0, 0.3]), 0.04, 0.5, s)
    assert kept[0].tolist() == [True, False]
    assert kept[1:] == (0.04, 0.5)


# ------------------------------------------------------------------------------ helpers

def test_decay_toward_is_frame_rate_independent():
    one = ct.decay_toward(1.0, 0.0, 0.1, 0.5)
    x = 1.0
    for _ in range(10):
        x = ct.decay_toward(x, 0.0, 0.01, 0.5)
    assert_allclose(x, one)
    assert_allclose(ct.decay_toward(1.0, 0.0, 0.5, 0.5), 0.5)               # one halflife halves it


def test_lower_envelope_follows_drops_and_rises_slowly():
    base = np.array([0.1, 0.1])
    out = ct.lower_envelope(base, np.array([0.05, 0.3]), 1.0, 1.0)
    assert_allclose(out, [0.05, 0.2])                                          # drop at once; rise by half


def test_decaying_peak_jumps_up_and_decays():
    assert_allclose(ct.decaying_peak(np.array([0.1, 0.1]), np.array([0.3, 0.0]), 2.0, 2.0), [0.3, 0.05])


def test_knee_travel_is_along_the_pelvis_facing():
    hips, knees = np.array([0, 1]), np.array([2, 3])
    pos = np.array([[0.1, 0.9, 0.0], [-0.1, 0.9, 0.0], [0.1, 0.5, 0.12], [-0.05, 0.5, 0.0]])
    assert_allclose(ct.knee_travel(pos, hips, knees, quat.identity()), [0.12, 0.0], atol=1e-12)
    turned = quat.from_yaw(np.pi / 2)          # facing +X: the right knee's +0.05 in X is forward
    assert_allclose(ct.knee_travel(pos, hips, knees, turned), [0.0, 0.05], atol=1e-12)


def test_knee_flexion_is_foot_behind_knee():
    pos = np.array([[0.1, 0.5, 0.15], [-0.1, 0.5, 0.0], [0.1, 0.1, 0.02], [-0.1, 0.1, 0.05]])
    assert_allclose(ct.knee_flexion(pos, np.array([0, 1]), np.array([2, 3]), quat.identity()), [0.13, -0.05])


def test_spine_top_of_the_humanoid_is_the_neck_not_a_shoulder():
    sk = humanoid_skeleton()
    assert sk.names[ct.spine_top(sk.parents, sk.offsets)] == "neck"


def test_trunk_tilt_from_vertical():
    pos = np.array([[0.0, 1.0, 0.0], [0.0, 1.5, 0.0]])
    assert ct.trunk_tilt(pos, 0, 1) == pytest.approx(0.0)
    pos[1] = [0.0, 1.0 + 0.5 * np.cos(np.radians(40)), 0.5 * np.sin(np.radians(40))]
    assert ct.trunk_tilt(pos, 0, 1) == pytest.approx(np.radians(40))


def test_knee_lift_needs_the_knee_ahead_of_its_low_and_of_the_other_knee():
    base = np.array([0.0, 0.0, 0.0])
    lift, _ = ct.knee_lift(np.array([0.10, 0.0]), base, 0.0, 2.0, 4.0)
    assert_allclose(lift, [0.10, 0.0])
    lift, _ = ct.knee_lift(np.array([0.10, 0.10]), base, 0.0, 2.0, 4.0)       # both forward: a squat
    assert_allclose(lift, [0.0, 0.0])
    lift, _ = ct.knee_lift(np.array([0.0, -0.08]), base, 0.0, 2.0, 4.0)       # the other knee goes back
    assert_allclose(lift, [0.0, 0.0])                                          # (a kick's plant leg)
    lift, new = ct.knee_lift(np.array([0.03, 0.01]), None, DT, 2.0, 4.0)       # first frame: its own base
    assert_allclose(lift, [0.0, 0.0]) and assert_allclose(new, [0.03, 0.01, 0.02])


def test_runs_update_marks_landings_and_lift_offs():
    landed, lifted, start = ct.runs_update(np.array([True, False]), np.array([False, True]), 2.5,
                                           np.array([np.nan, 1.0]))
    assert landed.tolist() == [True, False]
    assert lifted.tolist() == [False, True]
    assert_allclose(start, [2.5, 1.0])


# ------------------------------------------------------------------------------ the two modes

def _run(settings, heights, knees=None, airborne=None):
    """Feed per-frame sole heights (F, 2) (feet still in the ground plane, so speed 0)."""
    st = ct.ContactState.initial(settings)
    out = []
    for i, h in enumerate(heights):
        feet = np.array([[0.1, h[0] + 0.055, 0.0], [-0.1, h[1] + 0.055, 0.0]])
        k = np.zeros(2) if knees is None else knees[i]
        a = 0.0 if airborne is None else airborne[i]
        st = ct.contact_update(st, settings, feet, np.asarray(h), k, a, i * DT, DT)
        out.append(st)
    return out


def test_adaptive_thresholds_come_back_down_after_a_noisy_frame_and_faithful_ones_stay_up():
    """The known flaw of eq. (5): one frame with both feet "up" (a glitch) raises p_max for ever in
    the faithful mode, and a real 10 cm step is never seen again; the adaptive mode decays back."""
    n = 150
    heights = np.zeros((n, 2))
    heights[30] = [0.30, 0.30]                       # the glitch
    heights[120:135, 0] = 0.10                       # a real step of the left foot, 3 s later
    faithful = _run(ct.ContactSettings(mode="faithful", decimals=1), heights)
    adaptive = _run(ct.ContactSettings(mode="adaptive", knee=False), heights)
    assert faithful[31].p_max == pytest.approx(0.32)
    assert faithful[-1].p_max == pytest.approx(0.32)
    assert all(s.in_contact[0] for s in faithful[120:135])              # blind: the step is missed
    assert adaptive[30].p_max == pytest.approx(0.32)
    assert adaptive[31].p_max < 0.32
    assert adaptive[119].p_max < 0.10                                   # ...and back down
    assert not adaptive[125].in_contact[0]
    assert adaptive[125].in_contact[1]
    assert any(s.lifted[0] for s in adaptive[118:125])
    assert any(s.landed[0] for s in adaptive[133:140])


def test_adaptive_knee_cue_lifts_a_foot_whose_sole_barely_rises_with_hysteresis():
    s = ct.ContactSettings()
    n = 60
    knees = np.zeros((n, 2))
    knees[20:30, 0] = [0.01, 0.03, 0.05, 0.06, 0.06, 0.05, 0.03, 0.02, 0.012, 0.0]
    states = _run(s, np.full((n, 2), 0.005), knees)       # soles 5 mm up: the height test passes
    up = [not x.in_contact[0] for x in states]
    assert up[21]
    assert up[26]
    assert up[27]                                          # 2 cm: above release (0.6 x threshold)
    assert not up[29]
    assert all(x.in_contact[1] for x in states)
    assert states[25].knee_threshold[0] == pytest.approx(0.4 * 0.06, abs=1e-3)    # 0.4 x its own peak
    assert states[25].knee_threshold[1] == pytest.approx(0.022)                  # the other: the floor


def test_flight_does_not_raise_the_adaptive_thresholds():
    s = ct.ContactSettings()
    n = 10
    knees = np.zeros((n, 2))
    heights = np.zeros((n, 2))
    heights[5] = [0.3, 0.3]                         # both soles up (a jump) ...
    air = np.zeros(n)
    air[5] = 0.10                                   # ... and the body is airborne
    states = _run(s, heights, knees, air)
    assert states[5].flight
    assert not states[5].in_contact.any()
    decayed = ct.decay_toward(states[4].p_max, s.p_floor, DT, s.threshold_halflife)
    assert states[5].p_max == pytest.approx(float(decayed))
    no_flight = _run(s, heights, knees, None)
    assert no_flight[5].p_max == pytest.approx(0.32)                 # the same frame without flight raises


def test_contact_update_does_not_change_its_input():
    s = ct.ContactSettings()
    st = ct.ContactState.initial(s)
    before = dataclasses.asdict(st)
    ct.contact_update(st, s, np.zeros((2, 3)), np.zeros(2), np.zeros(2), 0.0, 0.0, DT)
    after = dataclasses.asdict(st)
    assert all(np.array_equal(before[k], after[k], equal_nan=True) if isinstance(before[k], np.ndarray)
               else before[k] == after[k] for k in before)


def test_unknown_mode_is_an_error():
    with pytest.raises(ValueError, match="adaptive"):
        ct.ContactSettings(mode="fancy")


def test_contact_updates_fill_every_field_like_the_constructor():
    """contact_updates builds its states without __init__: every field present, nothing more."""
    import dataclasses

    from game.motion import contact as ct

    s = ct.ContactSettings()
    st = ct.ContactState.initial(s)
    foot = np.array([[[0.1, 0.05, 0.0], [-0.1, 0.0, 0.0]]])
    for trusted in (True, False):
        new = ct.contact_updates([st], s, foot, foot[:, :, 1], np.zeros((1, 2)), [0.0], [0.1], [1 / 30], [trusted])[0]
        assert set(vars(new)) == {f.name for f in dataclasses.fields(ct.ContactState)}
        assert new.trusted is trusted
        assert isinstance(new.p_max, float)
        assert isinstance(new.flight, bool)


def test_kernel_params_follow_each_settings_object():
    """_params is found by the settings' identity: equal settings give equal numbers, other settings
    their own, whatever was asked before."""
    from game.motion import contact as ct

    a, b = ct.ContactSettings(), ct.ContactSettings(knee_floor=0.03)
    assert ct._params(a) is ct._params(a)
    assert np.array_equal(ct._params(a), ct._params(ct.ContactSettings()))
    assert ct._params(b)[8] == 0.03
    assert ct._params(a)[8] == 0.022
    for i in range(40):                   # more settings than the memo keeps
        assert ct._params(ct.ContactSettings(decimals=i % 3))[0] == i % 3
    assert ct._params(b)[8] == 0.03
