"""Walking in place (paper §3.2.2): walk_update on constructed contact sequences, and the pieces."""

import dataclasses

import numpy as np
import pytest

from game.motion import gesture as gs
from tests.motion.footwork import DT, footwork

WALK = [(1.0, 1.4), (2.2, 2.6), (3.4, 3.8)], [(1.6, 2.0), (2.8, 3.2), (4.0, 4.4)]   # left, right swings


HAND_RULES = {"start_rule": "lift", "stand_fence": False}


def run(frames, **settings):
    """The recogniser over frames; the hand rules ("lift", the standing deadline from the step
    period) unless the settings say otherwise: these are their known-answer tests (the verified
    rule's and the support fence's are in test_verifier.py)."""
    s = gs.WalkSettings(**{**HAND_RULES, **settings})
    st = gs.WalkState()
    events, states = [], []
    for obs in frames:
        st = gs.walk_update(st, s, obs)
        states.append(st)
        if st.event:
            events.append((round(obs.t, 3), st.event))
    return events, states


def starts(events):
    return [t for t, e in events if e == "start"]


# ------------------------------------------------------------------------------ starting

def test_lift_rule_starts_when_the_other_foot_has_been_up_for_confirm_after_a_strong_step():
    events, _ = run(footwork(*WALK, 5.0))
    assert starts(events) == [pytest.approx(1.7)]          # right lifts at 1.6, confirmed 0.1 s later
    assert ("step" in {e for _, e in events})


def test_step_rule_and_the_paper_start_on_the_second_landing():
    assert starts(run(footwork(*WALK, 5.0), start_rule="step")[0]) == [pytest.approx(2.0)]
    assert starts(run(footwork(*WALK, 5.0), start_rule="landing")[0]) == [pytest.approx(2.0)]


def test_first_rule_starts_on_the_first_confirmed_lift():
    assert starts(run(footwork(*WALK, 5.0), start_rule="first")[0]) == [pytest.approx(1.1)]


def test_weak_steps_need_two_steps_and_a_lift():
    events, _ = run(footwork(*WALK, 5.0, lift=0.03, height=0.0, flex=0.0))
    assert starts(events) == [pytest.approx(2.3)]           # L (1) + R (1) + the left lift (1)


def test_a_straight_leg_swing_is_weak_a_flexed_one_strong():
    step = gs.Step(foot=0, t=1.0, duration=0.4, support=1.0, peak=0.10, height=0.0, twist=0.0, tilt=0.0,
                   reach=0.1, travel=0.1, flex=0.0)
    s = gs.WalkSettings()
    assert gs.step_weight(step, s) == 1.0                   # knee forward, foot forward with it
    assert gs.step_weight(dataclasses.replace(step, flex=0.05), s) == 2.0
    assert gs.step_weight(dataclasses.replace(step, peak=0.0, height=0.03), s) == 2.0


def test_jumps_do_not_start_walking():
    both = [(1.0, 1.4), (2.0, 2.4), (3.0, 3.4)]
    events, _ = run(footwork(both, both, 5.0, flight=both))
    assert starts(events) == []
    # the paper's rule does start: left and right runs start less than T apart (at the same time)
    assert starts(run(footwork(both, both, 5.0, flight=both), start_rule="landing")[0])[:1] == [pytest.approx(1.4)]


def test_an_asymmetric_take_off_is_not_confirmed():
    """A step, then the other foot lifts as the body takes off (a jumping jack)."""
    left, right = [(1.0, 1.4)], [(1.6, 2.0)]
    events, _ = run(footwork(left, right, 3.0, flight=[(1.62, 2.0)]))
    assert starts(events) == []


def test_one_leg_lifted_again_and_again_is_not_walking():
    events, _ = run(footwork([(1.0, 1.4), (2.0, 2.4), (3.0, 3.4), (4.0, 4.4)], [], 5.0))
    assert starts(events) == []


def test_twist_tilt_and_reach_reject_steps():
    twist = lambda t: np.radians(50.0) * np.sin(2 * np.pi * t / 1.2)   # noqa: E731
    assert starts(run(footwork(*WALK, 5.0, yaw=twist))[0]) == []
    assert starts(run(footwork(*WALK, 5.0, tilt=np.radians(45)))[0]) == []
    assert starts(run(footwork(*WALK, 5.0, reach=0.5))[0]) == []
    assert starts(run(footwork(*WALK, 5.0, reach=0.2))[0]) == [pytest.approx(1.7)]   # Kinect jitter passes


def test_too_long_or_short_swings_are_not_steps():
    long_walk = [(1.0, 1.9), (3.0, 3.9)], [(2.0, 2.9), (4.0, 4.9)]
    assert starts(run(footwork(*long_walk, 6.0))[0]) == []
    short = [(1.0, 1.07), (1.6, 1.67), (2.2, 2.27)], [(1.3, 1.37), (1.9, 1.97), (2.5, 2.57)]
    assert starts(run(footwork(*short, 3.0))[0]) == []


def test_no_start_while_the_user_is_lost():
    events, _ = run(footwork(*WALK, 5.0, lost=[(0.9, 2.1)]))
    assert starts(events) == [pytest.approx(2.9)] or starts(events)[0] > 2.1


# ------------------------------------------------------------------------------ stopping

def test_standing_stops_walking_after_the_standing_deadline():
    events, states = run(footwork(*WALK, 6.0))
    stop = [t for t, e in events if e.startswith("stop")]
    assert [e for _, e in events if e.startswith("stop")] == ["stop:standing"]
    period = 0.6                                            # landings 0.6 s apart, alternating
    assert stop[0] == pytest.approx(4.4 + max(0.45, 0.9 * period), abs=2 * DT)
    assert states[-1].phase == "idle"


def test_brake_ramps_the_target_down_before_the_standing_stop():
    s = gs.WalkSettings(**HAND_RULES)
    _, states = run(footwork(*WALK, 6.0))
    t = np.arange(len(states)) * DT
    brake = np.array([gs.brake_factor(st, ti, s) for st, ti in zip(states, t, strict=True)])
    assert np.all(brake[(t > 2.0) & (t < 4.4)] == 1.0)                   # stepping: no braking
    i_half = np.searchsorted(t, 4.4 + 0.25 + (0.54 - 0.25) / 2)
    assert 0.3 < brake[i_half] < 0.7                                     # halfway down the ramp
    assert brake[np.searchsorted(t, 4.4 + 0.5)] < 0.2


def test_a_foot_held_up_stops_walking():
    left, right = WALK[0][:2] + [(3.4, 5.0)], WALK[1][:2]
    events, _ = run(footwork(left, right, 5.5))
    assert "stop:held" in [e for _, e in events]
    held = [t for t, e in events if e == "stop:held"][0]
    assert held == pytest.approx(3.4 + 0.75, abs=2 * DT)


def test_losing_the_user_stops_walking_within_lost_stop():
    events, _ = run(footwork(*WALK, 5.0, lost=[(3.0, 5.0)]))
    stop = [(t, e) for t, e in events if e.startswith("stop")][0]
    assert stop[1] == "stop:lost"
    assert stop[0] == pytest.approx(3.0 + 0.25, abs=1.5 * DT)


def test_overdue_landing_stops_walking():
    state = gs.WalkState(phase="walking", landings=((1.0, 0), (1.5, 1), (2.0, 0)), started_t=1.2)
    s = gs.WalkSettings()
    up = np.array([False, False])          # both feet up and no landing: e.g. the tracker lost the feet
    assert gs.stop_reason(state, up, 3.2, 0.0, s) == ""
    assert gs.stop_reason(state, up, 2.0 + 1.26, 0.0, s) == "overdue"    # 2.5 x 0.5 s


def test_continuous_recognition_survives_a_bad_step():
    left, right = [(1.0, 1.4), (2.2, 2.6), (3.4, 3.8)], [(1.6, 2.0), (2.8, 2.85), (4.0, 4.4)]   # a 0.05 s flicker
    events, states = run(footwork(left, right, 4.6))
    assert starts(events) == [pytest.approx(1.7)]
    assert not any(e.startswith("stop") for _, e in events)
    assert all(st.phase == "walking" for st in states[52:137])


# ------------------------------------------------------------------------------ pieces

def test_paper_alternation_is_a_gap_under_t_window():
    assert gs.paper_alternation(1.0, 2.5, 2.0)
    assert not gs.paper_alternation(1.0, 3.0, 2.0)
    assert not gs.paper_alternation(np.nan, 1.0, 2.0)


def test_heading_deviation_wraps_around_pi():
    dev, avg = gs.heading_deviation(np.radians(179.0), np.radians(-179.0), 0.0, 2.0)
    assert dev == pytest.approx(np.radians(2.0))
    assert avg == pytest.approx(np.radians(179.0))
    dev, avg = gs.heading_deviation(np.nan, 0.3, DT, 2.0)
    assert dev == 0.0
    assert avg == 0.3


def test_step_period_uses_opposite_feet_only():
    assert gs.step_period(((0.0, 0), (0.5, 1), (1.0, 1), (1.6, 0))) == pytest.approx(0.55)
    assert np.isnan(gs.step_period(((0.0, 0), (0.5, 0))))
    st = gs.WalkState(lifts=((1.0, 0), (1.4, 1)))
    assert gs.current_period(st) == pytest.approx(0.4)      # before two landings: from lift-offs


@pytest.mark.parametrize("cadence", [1.7, 2.2, 2.4, 2.63])
def test_step_period_is_not_quantised_to_sensor_frames(cadence):
    """Landings come on 30 Hz frames: at 2.63 steps/s the gaps are 11 and 12 frames, and their
    median (the old estimate) is one of the two, 2-4% off at these cadences; the mean of the gaps
    near it is within 1%."""
    t = np.ceil(np.arange(6) / cadence * 30.0 + 0.5) / 30.0 + 5.0
    landings = tuple((float(x), k % 2) for k, x in enumerate(t))
    assert 1.0 / gs.step_period(landings) == pytest.approx(cadence, rel=0.01)


def test_step_period_ignores_a_missed_or_an_extra_landing():
    t = [0.0, 0.4, 0.8, 1.2, 2.0, 2.4]            # one landing missed between 1.2 and 2.0
    landings = tuple((x, k % 2) for k, x in enumerate(t))
    assert gs.step_period(landings) == pytest.approx(0.4)
    t = [0.0, 0.4, 0.8, 0.85, 1.2, 1.6]           # a spurious one at 0.85
    landings = tuple((x, k % 2) for k, x in enumerate(t))
    assert gs.step_period(landings) == pytest.approx(0.4)
    assert gs.step_period(((1.0, 0), (1.0, 1))) == 0.0      # two events on one frame: no division by 0


def test_the_stop_rules_time_their_deadlines_by_the_median_step():
    """A user slowing down to stop takes longer last steps: the mean of the gaps near the median
    takes them in, the median does not (the deadlines scaled by the mean stopped 0.1 s later)."""
    t = [0.0, 0.5, 1.0, 1.5, 2.05, 2.6]                 # the last two steps 10% longer
    landings = tuple((x, k % 2) for k, x in enumerate(t))
    assert gs.step_period(landings, 1.0) == pytest.approx(0.5)            # the median
    assert gs.step_period(landings) == pytest.approx(0.52)                # the mean near it
    st = gs.WalkState(landings=landings)
    assert gs.current_period(st, 1.0) == pytest.approx(0.5)
    s = gs.WalkSettings()
    st = dataclasses.replace(st, phase="walking", both_down_since=3.0)
    end = gs.standing_deadline(0.5, s)
    assert gs.brake_factor(st, 3.0 + end - 1e-3, s) > 0.0
    assert gs.brake_factor(st, 3.0 + end + 1e-3, s) == 0.0                # at the median's deadline


def test_extend_chain_keeps_alternating_steps_of_the_last_t_window():
    def step(t, foot):
        return gs.Step(foot=foot, t=t, duration=0.3, support=1, peak=0.1, height=0.0, twist=0, tilt=0, reach=0,
                       travel=0, flex=0.1)
    chain = gs.extend_chain((), step(1.0, 0), 2.0, 2.0)
    chain = gs.extend_chain(chain, step(1.5, 1), 1.0, 2.0)
    assert [c[1] for c in chain] == [0, 1]
    assert [c[1] for c in gs.extend_chain(chain, step(2.0, 1), 1.0, 2.0)] == [1]      # same foot again
    assert [c[0] for c in gs.extend_chain(chain, step(3.2, 0), 1.0, 2.0)] == [1.5, 3.2]  # 1.0 is too old


@pytest.mark.parametrize(("change", "reason"), [
    ({"duration": 0.05}, "short"), ({"duration": 0.9}, "long"), ({"support": 0.1}, "jump"),
    ({"twist": np.radians(40)}, "twist"), ({"tilt": np.radians(40)}, "tilt"), ({"reach": 0.5}, "reach"),
    ({}, ""),
])
def test_step_check_names_the_reason(change, reason):
    step = gs.Step(foot=0, t=1.0, duration=0.4, support=1.0, peak=0.1, height=0.02, twist=0.1, tilt=0.1,
                   reach=0.1, travel=0.12, flex=0.08)
    assert gs.step_check(dataclasses.replace(step, **change), gs.WalkSettings()) == reason


def test_stepping_speed_is_travel_over_duration():
    assert gs.stepping_speed(0.24, 0.4) == pytest.approx(0.6)
    assert gs.stepping_speed(0.24, 0.0) == 0.0


def test_speed_from_cadence_hand_worked():
    # walking: 1.35 (H / 1.75) (c / 1.6)^2, clamped to [0.4, 2.0]
    assert gs.speed_from_cadence(1.6, 1.75) == pytest.approx(1.35)
    assert gs.speed_from_cadence(1.2, 1.75) == pytest.approx(1.35 * 0.5625)
    assert gs.speed_from_cadence(1.6, 1.4) == pytest.approx(1.35 * 0.8)
    assert gs.speed_from_cadence(3.0, 1.75) == pytest.approx(2.0)          # the walk-run transition
    assert gs.speed_from_cadence(0.5, 1.75) == pytest.approx(0.4)
    # running: 0.6 H c, clamped to [2.0, 6.0 H / 1.75]
    assert gs.speed_from_cadence(3.0, 1.75, "run") == pytest.approx(3.15)
    assert gs.speed_from_cadence(5.0, 1.75, "run") == pytest.approx(5.25)
    assert gs.speed_from_cadence(6.0, 1.75, "run") == pytest.approx(6.0)
    assert gs.speed_from_cadence(6.0, 1.4, "run") == pytest.approx(6.0 * 0.8)
    assert gs.speed_from_cadence(1.5, 1.75, "run") == pytest.approx(2.0)
    assert gs.speed_from_cadence(0.0, 1.75) == 0.0
    assert gs.speed_from_cadence(np.nan, 1.75) == 0.0


def test_speed_grows_with_cadence():
    c = np.linspace(0.8, 3.0, 23)
    v = [gs.speed_from_cadence(x, 1.7) for x in c]
    assert np.all(np.diff(v) >= 0)
    assert v[-1] > v[0]


def test_run_evidence_from_flight_or_cadence():
    assert gs.run_evidence((True, False, True), 2.0, 2.8, 2)
    assert not gs.run_evidence((True, False, False), 2.0, 2.8, 2)
    assert gs.run_evidence((), 3.0, 2.8, 2)


def test_run_evidence_has_hysteresis_once_running():
    """Once running, a run goes on through a missed flight and ends at the second step in a row
    without one (exit_steps 2), where the count over the recent steps alone would end it at a
    lone miss or only at the third."""
    alternating = (True, False, True, False)
    assert gs.run_evidence(alternating, 2.0, 2.8, 2, running=True)
    assert gs.run_evidence((True, False, True, False)[-3:], 2.0, 2.8, 2, running=True)
    assert gs.run_evidence((True, True, True, False), 2.0, 2.8, 2, running=True)
    assert not gs.run_evidence((True, True, False, False), 2.0, 2.8, 2, running=True)
    assert gs.run_evidence((True, True, False, False), 2.0, 2.8, 2, running=False)   # entry: 2 of the recent
    assert gs.run_evidence((True, False, False), 2.0, 2.8, 2, running=True, exit_steps=3)
    assert gs.run_evidence((False, False), 3.0, 2.8, 2, running=True)               # a running cadence
    assert gs.run_evidence((False,), 2.0, 2.8, 2, running=True)                     # too few steps to end it


def test_walk_update_does_not_change_its_input_state():
    frames = footwork(*WALK, 2.0)
    s = gs.WalkSettings()
    st = gs.WalkState()
    for obs in frames[:40]:
        st = gs.walk_update(st, s, obs)
    snapshot = (st.phase, st.chain, st.landings, st.swings.frames.copy())
    gs.walk_update(st, s, frames[40])
    assert (st.phase, st.chain, st.landings) == snapshot[:3]
    np.testing.assert_array_equal(st.swings.frames, snapshot[3])


def test_unknown_start_rule_is_an_error():
    with pytest.raises(ValueError, match="start_rule"):
        gs.WalkSettings(start_rule="soon")


def test_a_swing_with_swapped_legs_is_never_strong_and_its_held_frames_are_not_measured():
    s = gs.WalkSettings()
    frames = footwork([(1.0, 1.4)], [], 1.6, lift=0.02, height=0.0, flex=0.0)
    held = []
    for obs in frames:                      # the tracker swaps the legs for 0.1 s mid-swing
        if 1.2 <= obs.t < 1.3:
            obs = dataclasses.replace(obs, trusted=False, height=np.array([0.3, 0.0]), flexion=np.array([0.3, 0.0]))
        held.append(obs)
    st = gs.WalkState()
    for obs in held:
        st = gs.walk_update(st, s, obs)
    step = st.last_step
    assert step is not None
    assert step.held == 3
    assert step.height == 0.0
    assert step.flex == 0.0
    assert gs.step_weight(step, s) == 1.0
    assert gs.step_weight(dataclasses.replace(step, height=0.05, held=0), s) == 2.0
    assert gs.step_weight(dataclasses.replace(step, height=0.05), s) == 1.0


def test_pose_cues_equal_the_array_forms():
    from game.motion import contact as ct
    from game.motion import quat

    rng = np.random.default_rng(3)
    for _ in range(200):
        pos = rng.normal(size=(6, 3))
        q = quat.normalize(rng.normal(size=4))
        yaw, flexion, tilt = gs.pose_cues(q.tolist(), pos[[1, 2]].tolist(), pos[[3, 4]].tolist(),
                                          pos[0].tolist(), pos[5].tolist())
        assert yaw == float(quat.yaw(q))
        assert tilt == ct.trunk_tilt(pos, 0, 5)
        np.testing.assert_allclose(flexion, ct.knee_flexion(pos, np.array([1, 2]), np.array([3, 4]), q),
                                   rtol=0, atol=1e-14)
    assert gs.pose_cues([1.0, 0.0, 0.0, 0.0], ([0, 0, 0],) * 2, ([0, 0, 0],) * 2, [0, 0, 0], [0, 0, 0])[2] == 0.0


def test_swing_update_from_its_own_output_equals_from_a_rebuilt_swings():
    """swing_update hands its last output's stack back to the kernel; a Swings rebuilt field by field
    (no stack kept) gives the same measures."""
    frames = footwork(*WALK, 3.0, reach=0.05)
    kept = rebuilt = gs.Swings()
    for i, obs in enumerate(frames):
        kept = gs.swing_update(kept, obs, 0.01 * i)
        rebuilt = gs.swing_update(dataclasses.replace(rebuilt), obs, 0.01 * i)
        for f in dataclasses.fields(gs.Swings):
            np.testing.assert_array_equal(getattr(kept, f.name), getattr(rebuilt, f.name))
    assert kept.frames.max() > 0


def test_the_per_frame_copies_equal_the_dataclass_constructors():
    """walk_update copies its state with `_next_frame` and swing_update builds Swings from the
    kernel's stack without the frozen __init__: the same objects as replace / the constructor."""
    st = gs.WalkState(phase="armed", armed_foot=1, armed_t=0.5, landings=((0.5, 1),), t=0.6, yaw_avg=0.1)
    changes = {"t": 0.7, "event": "", "both_down_since": 0.65, "swings": gs.Swings(frames=np.ones(2))}
    fast, slow = gs._next_frame(st, **changes), dataclasses.replace(st, **changes)
    assert type(fast) is gs.WalkState
    assert vars(fast) == vars(slow)
    assert {f.name for f in dataclasses.fields(gs.WalkState)} == set(vars(fast))
    m, start = np.arange(24.0).reshape(12, 2), np.ones((2, 3))
    sw = gs._swings_from_stack(m, start)
    ref = gs.Swings(**dict(zip(gs._SWING_FIELDS, m, strict=True)), start=start)
    assert set(vars(sw)) == set(vars(ref)) | {"_stack"}
    for f in dataclasses.fields(gs.Swings):
        np.testing.assert_array_equal(getattr(sw, f.name), getattr(ref, f.name))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sw.frames = np.zeros(2)


def test_the_period_is_remembered_with_the_state_and_follows_its_landings():
    """current_period keeps its answer on the state while the landings and lifts are the same
    objects (asked several times a frame); the next frame's new landings are measured afresh."""
    a = tuple((0.5 * k, k % 2) for k in range(5))
    st = gs.WalkState(landings=a)
    assert gs.current_period(st) == gs.step_period(a) == pytest.approx(0.5)
    assert gs.current_period(st, 1.0) == gs.step_period(a, 1.0)
    nxt = gs._next_frame(st, landings=tuple((0.4 * k, k % 2) for k in range(5)))   # copies the memo along
    assert gs.current_period(nxt) == gs.step_period(nxt.landings) == pytest.approx(0.4)
    assert gs.current_period(st) == pytest.approx(0.5)
    assert np.isnan(gs.landing_period(gs._next_frame(nxt, landings=())))


def test_support_quartiles_are_numpys_percentiles_bit_for_bit(rng):
    for _ in range(2000):
        x = rng.random(int(rng.integers(3, 9))) * 0.5
        if rng.random() < 0.5:
            x = np.round(x * 30.0) / 30.0                     # frame multiples: ties
        q1, q3 = np.percentile(x, [25, 75])
        got = gs.support_quartiles(tuple(x.tolist()))
        assert got == (float(q3), float(q3 + gs.TUKEY_K * max(q3 - q1, gs.SUPPORT_RESOLUTION)))


def test_the_verifier_is_read_once_per_settings_object(tmp_path, monkeypatch):
    from game.motion import verifier as vf

    calls = []
    real = vf.load_verifier
    monkeypatch.setattr(vf, "load_verifier", lambda p: calls.append(p) or real(p))
    s = gs.WalkSettings()
    v = gs.verifier_of(s)
    assert gs.verifier_of(s) is v
    assert len(calls) == 1
    assert gs.verifier_of(gs.WalkSettings()) is v
    assert len(calls) == 2
    assert gs.verifier_of(gs.WalkSettings(verifier=gs.NO_VERIFIER)) is None
