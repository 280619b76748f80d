"""Motion splicing (paper §3.3, Fig. 4): the splice itself, step sync, the playback rate, the library."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from game.character import default_character
from game.config import SpliceSettings
from game.motion import quat, splice as sp
from tests.conftest import assert_same_rotation, random_quats


def test_fig4_splice_keeps_every_upper_body_joint_of_the_puppet_exactly(rng):
    puppet, mocap = random_quats(rng, (13,)), random_quats(rng, (13,))
    lower = np.zeros(13, dtype=bool)
    lower[[7, 8, 9, 10, 11, 12]] = True
    for w in (0.0, 0.4, 1.0):
        out = sp.splice_pose(puppet, mocap, lower, w)
        np.testing.assert_array_equal(out[~lower], puppet[~lower])
    assert_same_rotation(sp.splice_pose(puppet, mocap, lower, 1.0)[lower], mocap[lower])
    assert_same_rotation(sp.splice_pose(puppet, mocap, lower, 0.5)[lower],
                         quat.slerp(puppet[lower], mocap[lower], 0.5))


def test_transition_ramp_takes_transition_s_and_the_weight_eases_in_and_out():
    ramp, dt, ts = 0.0, 1 / 30, 0.3
    ramps = []
    for _ in range(12):
        ramp = sp.transition_ramp(ramp, True, dt, ts)
        ramps.append(ramp)
    assert ramps[7] < 1.0
    assert ramps[8] == pytest.approx(1.0)
    assert ramps[-1] == 1.0
    w = sp.smoothstep(np.array(ramps))
    assert np.all(np.diff(w) >= 0)
    assert w[0] < 0.05
    assert sp.transition_ramp(1.0, False, 0.15, ts) == pytest.approx(0.5)


def test_transition_time_is_as_long_as_the_travel_needs_within_its_bounds():
    legs = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.2]))
    ref = np.array([4.0, 4.0, 8.0])
    assert sp.transition_time(legs, legs, ref, 0.3, 0.8) == pytest.approx(0.3)      # the same pose
    # d rad at a 4 rad/s joint: 1.5 d / (0.3 x 4) = 1.25 d s: 0.2 rad -> the shortest, 0.4 -> 0.5,
    # 0.8 -> 1.0, capped at the longest
    for angle, want in ((0.2, 0.3), (0.4, 0.5), (0.8, 0.8)):
        other = quat.mul(legs, quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array([angle, 0.0, 0.0])))
        assert sp.transition_time(legs, other, ref, 0.3, 0.8) == pytest.approx(want)
    # uncapped, the peak of the blend's own term, 1.5 d / T, is the allowance x the reference
    other = quat.mul(legs, quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array([0.5, 0.0, 0.0])))
    t = sp.transition_time(legs, other, ref, 0.1, 5.0, allowance=0.3)
    assert 1.5 * 0.5 / t == pytest.approx(0.3 * 4.0)


def test_a_gait_crossfade_covers_the_mixed_step_length():
    """A walk's 0.6 m steps into a run's 1.4 m: the run's root path is scaled to the walk's step
    at 0 (3/7), the run's own at 1, 1.0 m halfway; and back, the walk's to the run's at 0."""
    assert sp.crossfade_length_ratio(0.6, 1.4, 0.0) == pytest.approx(0.6 / 1.4)
    assert sp.crossfade_length_ratio(0.6, 1.4, 1.0) == pytest.approx(1.0)
    assert sp.crossfade_length_ratio(0.6, 1.4, 0.5) == pytest.approx(1.0 / 1.4)
    assert sp.crossfade_length_ratio(1.4, 0.6, 0.0) == pytest.approx(1.4 / 0.6)


def test_a_gait_crossfades_pose_slerps_from_the_old_gaits_and_plants_the_feet_both_plant():
    rng = np.random.default_rng(4)
    old = (random_quats(rng, (5,)), random_quats(rng, ()), np.array([0.0, 0.9, 0.0]), np.array([True, True]))
    new = (random_quats(rng, (5,)), random_quats(rng, ()), np.array([0.0, 1.0, 0.2]), np.array([True, False]))
    at0, at1 = sp.mix_blends(old, new, 0.0), sp.mix_blends(old, new, 1.0)
    assert_same_rotation(at0[0], old[0])
    assert_same_rotation(at1[1], new[1])
    np.testing.assert_allclose(at1[2], new[2])
    half = sp.mix_blends(old, new, 0.5)
    np.testing.assert_allclose(quat.angle_between(half[0], old[0]), quat.angle_between(half[0], new[0]), atol=1e-9)
    np.testing.assert_allclose(half[2], [0.0, 0.95, 0.1])
    assert sp.mix_blends(old, new, 0.1)[3].tolist() == [True, False]     # not the walk's double support
    assert sp.mix_blends(old, new, 0.9)[3].tolist() == [True, False]


def test_smoothstep_inverse_finds_where_the_ramp_stands_for_a_weight():
    x = np.linspace(0.0, 1.0, 101)
    back = np.array([sp.smoothstep_inverse(float(y)) for y in sp.smoothstep(x)])
    np.testing.assert_allclose(back, x, atol=1e-9)
    assert sp.smoothstep_inverse(-0.2) == 0.0
    assert sp.smoothstep_inverse(1.3) == 1.0


def test_a_negative_transition_hold_is_refused_by_name():
    with pytest.raises(ValueError, match="transition_hold_s"):
        SpliceSettings(transition_hold_s=-0.1)
    with pytest.raises(ValueError, match="gait_crossfade"):
        SpliceSettings(gait_crossfade=-0.1)


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_a_landing_hold_must_be_a_whole_number_of_ticks(bad):
    with pytest.raises(ValueError, match="landing_hold"):
        SpliceSettings(landing_hold=bad)


def _about_z(angles):
    return quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.asarray(angles, dtype=float))


def test_governed_weight_takes_the_ramps_step_where_every_joint_stays_within_its_bound():
    dt = 1 / 30
    previous = _about_z([0.0, 0.0])
    puppet = _about_z([0.02, 0.0])              # the puppet turns 0.6 rad/s, the mocap is 0.5 rad away
    mocap = _about_z([0.5, 0.5])
    bound = np.array([4.0, 4.0])
    # w 0 -> 0.05 turns joint 0 by 0.02 + 0.05 x 0.48 rad in a tick (1.3 rad/s): within 4
    assert sp.governed_weight(0.0, 0.05, previous, puppet, mocap, bound, dt) == 0.05
    assert sp.governed_weight(0.3, 0.3, previous, puppet, mocap, bound, dt) == 0.3


def test_governed_weight_holds_where_the_puppet_is_at_its_bound_and_the_fade_would_add_to_it():
    dt = 1 / 30
    previous = _about_z([0.0, 0.0])
    puppet = _about_z([0.1, 0.0])               # joint 0 turns at 3 rad/s, its bound
    mocap = _about_z([-0.4, 0.6])               # the mocap lies behind it; joint 1's lies ahead
    bound = np.array([3.0, 3.0])
    # toward the mocap joint 0 slows (the blend pulls it back), but joint 1 starts from rest: w 0.2
    # would turn it 0.6 x 0.2 = 0.12 rad in a tick (3.6 rad/s); of the candidates (eighths of the
    # step) the furthest within 3 rad/s is 0.15 (0.09 rad, 2.7 rad/s)
    w = sp.governed_weight(0.0, 0.2, previous, puppet, mocap, bound, dt)
    assert w == pytest.approx(0.15)
    out = quat.slerp(puppet, mocap, w)
    assert np.all(quat.angle_between(out, previous) / dt <= bound + 1e-9)
    # the same step with a bound the ramp fits within is taken in full
    assert sp.governed_weight(0.0, 0.2, previous, puppet, mocap, np.array([4.0, 4.0]), dt) == 0.2
    # fading out the same way (from 0.2 toward 0): joint 1 would jump back 0.12 rad: held too
    prev_out = quat.slerp(_about_z([0.0, 0.0]), mocap, 0.2)
    w = sp.governed_weight(0.2, 0.0, prev_out, _about_z([0.0, 0.0]), mocap, bound, dt)
    assert 0.0 < w < 0.2
    assert np.all(quat.angle_between(quat.slerp(_about_z([0.0, 0.0]), mocap, w), prev_out) / dt <= bound + 1e-9)


def test_governed_weight_takes_the_least_excess_where_no_step_fits_and_at_least_its_floor():
    dt = 1 / 30
    previous = _about_z([0.0])
    puppet = _about_z([0.2])                    # 6 rad/s against a bound of 3: nothing fits
    mocap = _about_z([0.0])                     # the mocap stays where the output was
    bound = np.array([3.0])
    assert sp.governed_weight(0.0, 0.4, previous, puppet, mocap, bound, dt) == pytest.approx(0.4)
    # with the mocap ahead, going toward it only adds: the least excess is to stay
    assert sp.governed_weight(0.0, 0.4, previous, puppet, _about_z([1.0]), bound, dt) == 0.0
    assert sp.governed_weight(0.0, 0.4, previous, puppet, _about_z([1.0]), bound, dt, least=0.5) == \
        pytest.approx(0.2)


def test_the_continuity_reference_is_each_gaits_own():
    """The default set's run turns its knees faster than any walk: the pooled 99th percentile is
    the run's, and a walk measured against it would have its spikes excused."""
    lib = sp.library_for(default_character())
    walk, run = lib.reference("walk"), lib.reference("run")
    np.testing.assert_allclose(walk, sp.reference_angular_speed({"walk": lib.spaces["walk"]}, lib.joints))
    assert np.min(walk / lib.reference_speed) < 0.6             # the walks' own ankles: about half
    assert np.max(run / walk) > 1.5
    np.testing.assert_array_equal(lib.reference("crawl"), lib.reference_speed)   # no such space: pooled


def test_phase_error_wraps_into_plus_minus_one_step():
    assert sp.phase_error(0.1, 1.9) == pytest.approx(0.2)        # avatar 0.2 step ahead, across the wrap
    assert sp.phase_error(1.9, 0.1) == pytest.approx(-0.2)
    assert sp.phase_error(1.0, 0.0) == pytest.approx(1.0)        # the wrong foot: one step off
    assert sp.avatar_phase(1, 0.25) == pytest.approx(1.25)


def test_user_phase_advances_from_the_last_landing_and_is_unknown_when_overdue():
    ll = np.array([10.0, 10.5])                                  # right landed last
    assert sp.user_phase(ll, 10.5, 0.5) == pytest.approx(1.0)
    assert sp.user_phase(ll, 10.75, 0.5) == pytest.approx(1.5)
    assert np.isnan(sp.user_phase(ll, 12.0, 0.5))               # 3 steps overdue: stopping or lost
    assert np.isnan(sp.user_phase(np.full(2, np.nan), 1.0, 0.5))



def test_user_phase_takes_the_foot_np_nanargmax_takes():
    """The foot of the last landing as np.nanargmax picks it: the later finite one, the left on a tie."""
    for ll in ([10.0, 10.5], [10.5, 10.0], [10.0, 10.0], [np.nan, 10.0], [10.0, np.nan], [10.0, -np.inf]):
        f = int(np.nanargmax(ll))
        assert sp.user_phase(np.array(ll), ll[f], 0.5) == f
        assert sp.user_phase(np.array(ll), 0.0, float("nan")) == f

def test_user_phase_is_continuous_before_a_landing_stamped_after_t():
    """A landing detected this tick is stamped this tick while the phase is compared at the last
    one: just before it the user is just short of that foot's phase, not already on it (the
    clamped phase made a one-tick phase error of dt / step and a speed spike)."""
    ll = np.array([10.5, 9.9])                                   # left landed at 10.5, as predicted
    assert sp.user_phase(ll, 10.5 - 1 / 30, 0.6) == pytest.approx(2.0 - (1 / 30) / 0.6)
    before = sp.user_phase(np.array([np.nan, 9.9]), 10.5 - 1 / 30, 0.6)     # the prediction before it
    assert sp.phase_error(before, sp.user_phase(ll, 10.5 - 1 / 30, 0.6)) == pytest.approx(0.0, abs=1e-9)


def test_user_step_time_predicts_the_same_legs_step_for_an_asymmetric_user():
    # steps alternate 0.6 / 0.8 s: after a 0.8 s step the next one is 0.6 s again
    history = (0.0, 0.6, 1.4, 2.0, 2.8)
    assert sp.user_step_time(history, 0.0) == pytest.approx(0.6)
    assert sp.user_step_time(history[:2], 0.0) == pytest.approx(0.6)
    # the gesture's cadence counts as one more sample (a jittery single step is tempered)
    assert sp.user_step_time(history[:2], 1.0 / 0.7) == pytest.approx(0.65)
    assert sp.user_step_time(history[:1], 2.0) == pytest.approx(0.5)      # one landing: the cadence
    assert np.isnan(sp.user_step_time((), 2.0))            # none yet: a "lift" start's cadence is not trusted
    assert np.isnan(sp.user_step_time((), 0.0))


def test_user_step_time_averages_the_same_legs_steps_over_several_strides():
    """Frame-quantised detections jitter a step by +-1 frame: one same-leg sample made the rate
    jump 6-12% at every landing; the mean of four strides' does not follow a single step."""
    steps = np.array([0.6, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6 + 1 / 30, 0.6])
    history = tuple(np.concatenate([[0.0], np.cumsum(steps)]))
    assert sp.user_step_time(history, 0.0) == pytest.approx(0.6 + 1 / 30 / 4)


def test_filter_landing_takes_part_of_the_surprise():
    est = np.array([10.0, 10.6])                                 # right landed last (estimated)
    out = sp.filter_landing(est, 0, 11.3, 0.6, 0.7)              # left predicted at 11.2, seen at 11.3
    assert out[0] == pytest.approx(11.2 + 0.7 * 0.1)
    assert out[1] == est[1]
    assert sp.filter_landing(est, 0, 11.3, 0.6, 1.0)[0] == pytest.approx(11.3)
    assert sp.filter_landing(est, 0, 11.9, 0.6, 0.7)[0] == pytest.approx(11.9)   # half a step off: taken as seen
    assert sp.filter_landing(est, 1, 11.3, 0.6, 0.7)[1] == pytest.approx(11.3)   # the same foot again: as seen


def test_sync_horizon_is_the_users_steps_to_the_avatars_next_landing():
    assert sp.sync_horizon(0.2, 0.05) == pytest.approx(0.85)      # avatar ahead: the user has further to go
    assert sp.sync_horizon(0.9, -0.05) == pytest.approx(1.05)     # the user is 0.05 steps from it: the next one
    assert sp.sync_horizon(0.9, -0.2) == pytest.approx(0.9)       # the user is past it: the landing after
    assert sp.sync_horizon(0.5, 0.0) == pytest.approx(0.5)
    assert sp.sync_horizon(0.5, np.nan) == 1.0


def _lock(e0: float, step: float = 0.6, duration: float = 0.6, dt: float = 1 / 30) -> tuple[list, float]:
    """Simulate the phase lock from an avatar landing with phase error e0 (user at a constant step
    time): the rates of the cycle and the error when the avatar lands next."""
    g, phi_u, rates = 0.0, -e0, []
    kw = {"max_time_scale": 1.4, "sync_band": 0.15, "priority": "phase", "phase_band": 0.25}
    while g < 1.0:
        e = sp.phase_error(g, phi_u)
        r = sp.playback_rate(1.0, 1.0, duration, 1.0 / step, e, horizon=sp.sync_horizon(g, e), **kw)
        rates.append(r)
        g += dt * r / duration
        phi_u += dt / step
    return rates, sp.phase_error(g, phi_u)


def test_phase_lock_rate_is_constant_through_a_step_and_lands_with_the_user():
    """The root-speed sawtooth: a proportional lock (r = c D (1 - 2 e)) slowed the avatar by ~2e at
    the start of each step and relaxed through it. Closing the error by the next landing keeps
    the rate (and the speed) constant over the step."""
    for e0 in (0.06, -0.06):
        rates, e_end = _lock(e0)
        assert np.ptp(rates) < 1e-9 * max(rates)
        assert abs(e_end) < 0.02
        assert (rates[0] < 1.0) == (e0 > 0)                      # ahead: slower; behind: faster


def test_playback_rate_phase_lock_slows_an_avatar_that_is_ahead():
    kw = {"max_time_scale": 1.4, "sync_band": 0.15, "priority": "phase"}
    base = sp.playback_rate(1.0, 1.0, 0.6, 1.0 / 0.6, 0.0, **kw)
    assert base == pytest.approx(1.0)                             # steps as often as the user
    assert sp.playback_rate(1.0, 1.0, 0.6, 1.0 / 0.6, 0.1, **kw) < base
    assert sp.playback_rate(1.0, 1.0, 0.6, 1.0 / 0.6, -0.1, **kw) > base
    assert sp.playback_rate(1.0, 1.0, 0.6, 1.0 / 0.6, 0.5, horizon=0.5, **kw) == pytest.approx(1 / 1.25)
    assert sp.playback_rate(1.0, 1.0, 0.6, 0.0, 0.0, **kw) == 1.0   # no step time yet: as captured
    speed_first = sp.playback_rate(1.0, 1.0, 0.6, 1.0 / 0.3, 0.0, **{**kw, "priority": "speed"})
    assert speed_first == pytest.approx(1.15)                     # the band bounds what sync may cost


def test_playback_rate_phase_band_binds_only_a_blend_chosen_for_the_step():
    """A Bandai start: the first cycle's blend was picked for the speed (0.75 m/s: the step time
    unknown then), the target has since risen to 1.08 and the avatar is 0.26 steps ahead. Chosen
    for the step, the band would hold the rate at r_speed / 1.25 = 1.12, so the avatar ran further
    ahead; picked for the speed, only the time scale bounds the lock: it slows (0.76)."""
    kw = {"max_time_scale": 1.4, "sync_band": 0.15, "priority": "phase", "phase_band": 0.25, "horizon": 1.99}
    bound = sp.playback_rate(1.08, 0.75, 0.551, 1.0 / 0.633, 0.26, **kw)
    free = sp.playback_rate(1.08, 0.75, 0.551, 1.0 / 0.633, 0.26, chosen_for_step=False, **kw)
    assert bound == pytest.approx(1.4 / 1.25)
    assert free == pytest.approx(0.551 / 0.633 * (1 - 0.26 / 1.99))
    assert sp.playback_rate(1.08, 0.75, 0.551, 1.0 / 0.633, 0.5, chosen_for_step=False,
                            **{**kw, "horizon": 0.6}) == pytest.approx(1 / 1.4)    # the time scale still binds


def test_a_held_tick_plays_half_the_swing_left_so_the_foot_lands_a_tick_later():
    """Last tick at g = 0.97, a tick advancing 0.05: the held tick shows 0.985, short of the
    landing, and the tick after it lands (g >= 1), as it would have one tick earlier."""
    held = sp.held_phase(0.97)
    assert held == pytest.approx(0.985)
    assert 0.97 < held < 1.0
    assert held + 0.05 >= 1.0


def test_the_avatar_lands_with_the_user_only_on_the_tick_the_user_lands_that_foot():
    assert sp.lands_with_user(1.02, 0, 0)              # both land the left on this tick
    assert not sp.lands_with_user(0.98, 0, 0)          # the avatar does not land on this tick
    assert not sp.lands_with_user(1.02, 1, 0)          # the user landed the other foot
    assert not sp.lands_with_user(1.02, -1, 0)         # no user landing on this tick


def test_hold_landing_waits_for_a_user_landing_not_yet_seen_and_no_longer_than_allowed():
    """The avatar landed its right foot at 10.0 s; about to land its left, it waits while the
    user's last left landing is older than that (less half a step), for at most `most` ticks."""
    assert sp.hold_landing(9.4, 10.0, 0.6, held=0, most=1)              # the user's left: before
    assert not sp.hold_landing(10.05, 10.0, 0.6, held=0, most=1)        # it has landed: go
    assert not sp.hold_landing(9.75, 10.0, 0.6, held=0, most=1)         # the user ahead: go
    assert not sp.hold_landing(9.4, 10.0, 0.6, held=1, most=1)          # waited enough
    assert sp.hold_landing(9.4, 10.0, 0.6, held=1, most=2)
    assert not sp.hold_landing(9.4, 10.0, 0.6, held=0, most=0)          # off
    assert not sp.hold_landing(9.4, float("nan"), 0.6, held=0, most=1)  # no landing of its own yet
    assert sp.hold_landing(float("nan"), 10.0, float("nan"), held=0, most=1)   # the user none yet
    assert not sp.hold_landing(9.75, 10.0, float("nan"), held=0, most=1)       # 0.3 s when unknown


def test_playback_rate_follows_a_braking_target_below_the_time_scale_bound():
    """The quick stop ramps the target to 0: phase sync gives way, the speed follows it (the rate
    stays within the band above the target's, below 1 / max_time_scale if need be)."""
    kw = {"max_time_scale": 1.4, "sync_band": 0.15, "priority": "phase", "phase_band": 0.25}
    for target in (0.5, 0.2, 0.05, 0.0):
        r = sp.playback_rate(target, 1.0, 0.6, 1.0 / 0.6, 0.0, **kw)
        assert r * 1.0 <= target * 1.25 + 1e-12
    assert sp.playback_rate(0.0, 1.0, 0.6, 0.0, np.nan, sync=False, **kw) == 0.0


def test_stance_of_walk_and_run_cycles():
    np.testing.assert_array_equal(sp.stance(0, 0.2, False, 0.3), [True, True])
    np.testing.assert_array_equal(sp.stance(0, 0.6, False, 0.3), [True, False])
    np.testing.assert_array_equal(sp.stance(1, 0.2, True, 0.3), [False, True])
    np.testing.assert_array_equal(sp.stance(1, 0.6, True, 0.3), [False, False])


@pytest.fixture(scope="module")
def library():
    return sp.library_for(default_character())


def test_default_library_has_a_walk_over_speed_and_turn_rate_and_a_run(library):
    walk, run = library.spaces["walk"], library.spaces["run"]
    assert walk.dims == 2
    assert not walk.lead_lifts
    assert run.lead_lifts
    assert run.examples[0].speed[0] > 3.0
    for ex in walk.examples:
        assert len(ex) >= 4
        assert ex.turn.min() < -0.5
        assert ex.turn.max() > 0.4
    assert library.reference_speed.shape == (len(library.joints) + 1,)
    assert np.all(library.reference_speed > 0)


def test_a_curved_query_weights_the_turning_clips(library):
    walk = library.spaces["walk"]
    ex = walk.examples[0]
    w_straight, _ = walk.query(0, 0.9, 0.0)
    w_left, _ = walk.query(0, 0.9, 0.6)
    assert w_left @ ex.turn > 0.4
    assert abs(w_straight @ ex.turn) < 0.1


def test_step_length_query_stays_within_the_time_scale_bounds(library):
    walk = library.spaces["walk"]
    ex = walk.examples[1]
    w, _ = walk.query_step_length(1, 0.55, 0.0, step_time=0.62, max_time_scale=1.4)
    assert abs(float(w @ ex.length) - 0.55) < 0.06
    assert 1 / 1.4 <= float(w @ ex.duration) / 0.62 <= 1.4


def test_step_choice_takes_the_blend_that_mixes_turns_least_of_those_that_reach_the_step():
    lengths, durations = np.array([0.48, 0.52, 0.56, 0.62]), np.full(4, 0.62)
    mixed = np.array([0.77, 0.6, 0.3, 0.0])            # turn spreads: the slow end mixes turns
    # its own step lengths only: the nearest (0.52 for 0.53)
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4) == 1
    # shortened to 0.8 at most, 0.56 and 0.62 reach 0.53 exactly (0.52 is never lengthened); of
    # them, the one that mixes turns least
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4, 0.8, mixed) == 3
    # no spreads, or spreads alike (within MIX_TOLERANCE): the nearest blend's own step, unwarped
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4, min_stride=0.8) == 1
    alike = np.array([0.04, 0.0, 0.0, 0.01])
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4, 0.8, alike) == 1
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4, 0.8, alike + [0, 0.03, 0, 0]) == 1
    # less mixed by more than the tolerance only at 0.56: that one, though 0.62 mixes less still
    # and also reaches (of those within the tolerance of the least, the least warped)
    assert sp.step_choice(lengths, durations, 0.53, float("nan"), 1.4, 0.8, np.array([0.3, 0.3, 0.02, 0.0])) == 2
    # 0.62 x 0.8 = 0.496 does not reach 0.45: 0.56 x 0.8 = 0.448 does
    assert sp.step_choice(lengths, durations, 0.45, float("nan"), 1.4, 0.8, mixed) == 2
    # never lengthened: a step longer than every blend's is the longest blend's
    assert sp.step_choice(lengths, durations, 0.7, float("nan"), 1.4, 0.8, mixed) == 3
    # a blend that cannot keep in step (time scale 0.62 / 0.4 = 1.55 > 1.4) loses to one that can
    quick = np.array([0.62, 0.62, 0.5, 0.62])
    assert sp.step_choice(lengths, quick, 0.53, 0.4, 1.4, 0.8, mixed) == 2
    assert sp.step_choice(lengths, quick, 0.53, 0.4, 1.4) == 2          # so too without the warp
    # never lengthened: 0.48 and 0.52 do not reach 0.58 however little they mix turns, so the
    # nearest (0.56) stays, 0.62 (which reaches it) mixing no less
    assert sp.step_choice(lengths, durations, 0.58, float("nan"), 1.4, 0.8, np.array([0.0, 0.6, 0.6, 0.6])) == 2
    # no step time (NaN or 0): no time-scale penalty
    for step_time in (float("nan"), 0.0):
        assert sp.step_choice(lengths, quick, 0.53, step_time, 1.4) == 1


def test_turn_spread_is_how_far_a_blend_mixes_turns():
    turns = np.array([0.0, 0.76, -0.77])
    w = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.5, 0.5], [0.5, 0.5, 0.0]])
    np.testing.assert_allclose(sp.turn_spread(w, turns), [0.0, 0.0, 0.765, 0.38])


def test_the_walks_shortened_step_is_the_straight_walk_not_a_mix_of_turns(library):
    """The default set's straight blends shorter than its straight walk (0.62 m) mix a left and a
    right turn; with the stride warp the query keeps the straight walk for a 0.53 m step."""
    walk = library.spaces["walk"]
    for lead in (0, 1):
        ex = walk.examples[lead]
        straight = int(np.argmin(np.abs(ex.turn)))
        mixed, _ = walk.query_step_length(lead, 0.53, 0.0, step_time=0.62)
        warped, _ = walk.query_step_length(lead, 0.53, 0.0, step_time=0.62, min_stride=0.8)
        assert mixed[straight] < 0.5
        assert warped[straight] > 0.9
        assert 0.53 / 0.8 >= float(warped @ ex.length) >= 0.53


def test_a_start_counts_the_landing_of_a_foot_the_user_has_down():
    nan = float("nan")
    # the valid steps' last landings (the right's at 2.1 s) and the left's contact run from 2.3 s
    out = sp.start_landings(np.array([1.8, 2.1]), np.array([True, True]), np.array([2.3, 2.1]))
    np.testing.assert_allclose(out, [2.3, 2.1])
    # a foot that is up: its contact run is over and counts for nothing
    np.testing.assert_allclose(sp.start_landings(np.array([1.8, 2.1]), np.array([False, True]),
                                                 np.array([2.3, 2.1])), [1.8, 2.1])
    # no valid step yet: the contact runs alone; neither: NaN
    np.testing.assert_allclose(sp.start_landings(np.array([nan, nan]), np.array([True, False]),
                                                 np.array([0.5, nan])), [0.5, nan])
    # an older contact run (standing on it since before the last step) does not move the step's
    np.testing.assert_allclose(sp.start_landings(np.array([1.8, 2.1]), np.array([True, True]),
                                                 np.array([0.0, 2.1])), [1.8, 2.1])


def test_cycle_gait_tells_runs_from_walks(library):
    from game.motion.cycles import load_clip_set

    gaits = {sp.cycle_gait(c) for c in load_clip_set() if "run" in c.file}
    assert gaits == {"run"}
    assert {sp.cycle_gait(c) for c in load_clip_set() if "walk" in c.file} == {"walk"}
    # the gait is the key events' (a flight or a double support), not the speed
    jog = dataclasses.make_dataclass("C", ["lead", "key_events", "speed_mps"])
    assert sp.cycle_gait(jog("left", ("left_landing", "left_liftoff", "right_landing"), 1.3)) == "run"
    assert sp.cycle_gait(jog("left", ("left_landing", "right_liftoff", "right_landing"), 2.4)) == "walk"


def test_speed_bounds_are_what_both_leads_can_walk_in_step(library):
    """Cycles alternate leads, so a speed only one lead's blends reach is not walked in step:
    the upper bound is the smaller of the leads' highs (Bandai's left-leading walks reach 0.8 m
    steps at 1.6 steps/s, the right-leading only 0.68 m: the target asked for the left's)."""
    walk = library.spaces["walk"]
    c = 1.6
    lo, hi = walk.speed_bounds(c, 1.3)
    lengths, durations = walk.candidate_steps(0.0)
    highs = []
    for length, duration in zip(lengths, durations, strict=True):
        fits = np.abs(np.log(duration * c)) <= np.log(1.3)
        highs.append(float(np.max(length[fits])) * c)
    assert hi == pytest.approx(min(highs))
    assert lo <= hi
    short = dataclasses.replace(walk.examples[1], length=walk.examples[1].length * 0.8)
    lo2, hi2 = dataclasses.replace(walk, examples=(walk.examples[0], short)).speed_bounds(c, 1.3)
    assert hi2 == pytest.approx(0.8 * highs[1])


def test_reachable_speeds_hand_worked_in_step_and_out_of_it():
    """Speed = cadence x step length for blends whose step time scales to the user's (1 / 1.6 =
    0.625 s: 0.5 s and 0.6 s do within 1.3, 1.2 s does not); with none in step, each blend at the
    step time nearest the user's (cadence 3: every step time shortened by 1.3, v = 1.3 L / D)."""
    length, duration = np.array([0.5, 0.6, 0.8]), np.array([0.5, 0.6, 1.2])
    assert sp.reachable_speeds(length, duration, 1.6, 1.3) == pytest.approx((0.8, 0.96))
    assert sp.reachable_speeds(length, duration, 3.0, 1.3) == pytest.approx((1.3 * 0.8 / 1.2, 1.3))


def test_in_step_bounds_take_the_range_both_leads_walk():
    durations = np.full((2, 2), 0.6)
    assert sp.in_step_bounds(np.array([[0.4, 0.7], [0.5, 0.6]]), durations, 1.5, 1.3) == pytest.approx((0.75, 0.9))
    # disjoint ranges: the one speed both come nearest, the smaller high
    assert sp.in_step_bounds(np.array([[0.4, 0.5], [0.6, 0.7]]), durations, 1.5, 1.3) == pytest.approx((0.75, 0.75))



def test_in_step_bounds_equal_reachable_speeds_per_lead():
    """The one pass over both leads gives reachable_speeds' values exactly, also where one lead
    has no blend in step (then all its blends count)."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        lengths, durations = rng.uniform(0.2, 0.9, (2, 17)), rng.uniform(0.3, 1.2, (2, 17))
        cadence = float(rng.uniform(0.2, 5.0))
        lows, highs = zip(*(sp.reachable_speeds(lengths[k], durations[k], cadence, 1.3) for k in range(2)),
                          strict=True)
        assert sp.in_step_bounds(lengths, durations, cadence, 1.3) == (min(max(lows), min(highs)), min(highs))

def test_speed_bounds_fall_with_the_turn_rate_to_the_turning_examples_steps(library):
    """The reachable speed depends on the turn rate: the hull of the examples at that turn rate.
    Beyond the sharpest left turn (clamped to it) the hull is that example alone, so the bound
    is c x its step length (the shorter of the two leads'); straight on, the straight walk's
    longer steps are reachable; between, the bound falls as the turning clips take over."""
    walk = library.spaces["walk"]
    c = 1.6
    expected = []
    for ex in walk.examples:
        i = int(np.argmax(ex.turn))
        assert abs(np.log(ex.duration[i] * c)) <= np.log(1.3)          # in step at this cadence
        expected.append(c * float(ex.length[i]))
    hi_sharp = walk.speed_bounds(c, 1.3, turn=5.0)[1]
    assert hi_sharp == pytest.approx(min(expected))
    his = [walk.speed_bounds(c, 1.3, turn=t)[1] for t in (0.0, 0.3, 0.6, 5.0)]
    assert all(a > b for a, b in zip(his, his[1:], strict=False))
    assert his[0] > 1.15 * hi_sharp
    lo, hi = walk.speed_bounds(c, 1.3, turn=-0.5)
    assert lo <= hi < his[0]


def test_the_step_length_query_reaches_the_speed_bound_at_its_turn_rate(library):
    """A target at the bound is one the phase-first query can walk at that turn rate: the bound and
    the query share their candidate blends, so the lead whose steps set the bound picks a blend
    exactly that long, the other one within a candidate's spacing, and both in step. (Where the
    leads' ranges do not overlap, at -1 rad/s in this set, the other lead walks its nearest.)"""
    walk = library.spaces["walk"]
    c = 1.6
    for turn in (-0.4, 0.0, 0.5):
        lo, hi = walk.speed_bounds(c, 1.3, turn=turn)
        assert lo < hi
        walked = []
        for lead, ex in enumerate(walk.examples):
            w, _ = walk.query_step_length(lead, hi / c, turn, step_time=1 / c)
            walked.append(c * float(w @ ex.length))
            assert abs(np.log(float(w @ ex.duration) * c)) <= np.log(1.3) + 1e-9
        assert min(abs(v - hi) for v in walked) < 1e-9
        assert max(abs(v - hi) for v in walked) < 0.02 * hi



def test_a_sampled_plant_holds_on_the_pose_shown_once_the_foot_has_come_down_to_it():
    planted = np.array([True, False])
    # the shown foot 3 cm over the sample's (an inertialization offset still decaying): not yet
    assert not sp.shown_plants(planted, np.array([0.08, 0.2]), np.array([0.05, 0.05])).any()
    # within the clip's plant height of it: planted; a foot the sample lifts stays lifted
    assert sp.shown_plants(planted, np.array([0.065, 0.05]), np.array([0.05, 0.05])).tolist() == [True, False]
    # lower than the sample (the ground contact's business): planted
    assert sp.shown_plants(planted, np.array([0.0, 0.0]), np.array([0.05, 0.05])).tolist() == [True, False]


def test_the_offsets_bound_bounds_how_far_they_move_a_foot():
    """sp.offset_bound is an upper bound (SpliceSystem skips the shown-plant FK under it): random
    poses and offsets on every joint of the default skeleton (the rows of sp.foot_chains, the
    root's last, as the splice's pelvis) never move a foot further, and it is not loose by orders
    of magnitude."""
    from game.motion import kinematics

    spec = default_character()
    sk = spec.skeleton
    joints = np.arange(1, len(sk))
    chains = sp.foot_chains(sk.parents, sk.offsets, spec.feet, joints)
    assert all(0.7 < reach[-1] < 1.3 for _, reach in chains)     # a person's root-to-ankle chain (m)
    rng = np.random.default_rng(7)
    ratios = []
    for _ in range(200):
        rot = random_quats(rng, (len(sk),))
        off = rng.normal(size=(len(sk), 3)) * rng.uniform(0.001, 0.3)     # rows: joints 1.., then the root
        dpos = rng.normal(size=3) * rng.uniform(0.0, 0.02)
        pos = np.array(sk.offsets, dtype=float)
        _, g0 = kinematics.forward(rot, pos, sk.parents, sk.levels)
        pos[0] += dpos
        turn = np.concatenate([off[-1:], off[:-1]])
        _, g1 = kinematics.forward(quat.mul(quat.from_rotvec(turn), rot), pos, sk.parents, sk.levels)
        for f, chain in zip(spec.feet, chains, strict=True):
            moved = np.linalg.norm(g1[f] - g0[f])
            bound = sp.offset_bound(off, dpos, *chain)
            assert moved <= bound + 1e-9
            ratios.append(moved / bound)
    assert np.median(ratios) > 0.2
