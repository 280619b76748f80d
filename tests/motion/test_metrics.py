"""SPEC §4 measures as pure functions, on hand-made recordings with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from game.motion import metrics, quat

DT = 1 / 30


def _feet(frames=10):
    return np.zeros((frames, 2, 3))


def test_sole_points_subtract_the_rest_height():
    p = _feet(2)
    p[..., 1] = 0.06
    np.testing.assert_allclose(metrics.sole_points(p, np.array([0.06, 0.05]))[0, :, 1], [0.0, 0.01])


def test_skating_ratio_counts_low_fast_foot_frames_only():
    p = _feet(10)
    p[6:, 0, 0] = np.arange(1, 5) * 0.05             # left slides 1.5 m/s on frames 6-9, on the ground
    p[:, 1, 1] = 0.2                                  # right is high (swinging) ...
    p[:, 1, 2] = np.arange(10) * 0.1                  # ... and fast: not skating
    assert metrics.skating_ratio(p, DT) == pytest.approx(4 / 20)
    p[:, 0, 1] = 0.06                                 # lift the slide above 5 cm: no longer counted
    assert metrics.skating_ratio(p, DT) == 0.0


def test_averaged_skating_ignores_a_one_frame_jump():
    p = _feet(20)
    p[10:, 0, 0] = 0.05                               # one 5 cm jump: 1.5 m/s for one frame
    assert metrics.skating_ratio(p, DT, window=1) == pytest.approx(1 / 40)
    assert metrics.skating_ratio(p, DT, window=5) == 0.0
    assert metrics.skating_ratio(p, DT) == 0.0        # SPEC: instantaneous and averaged, both


def test_skating_ratio_needs_both_the_instantaneous_and_the_averaged_speed(rng):
    """SPEC §4's "instantaneous and averaged over 5 frames": a standing foot jittering by sensor
    noise (2 cm a frame: 0.6 m/s tick to tick, ~0.1 m/s over 5 frames) is not skating, a steady
    0.9 m/s slide is; either test alone miscounts one of them."""
    p = _feet(60)
    p[:, 0, [0, 2]] = rng.normal(0.0, 0.02, (60, 2))            # left: standing, noisy
    p[:, 1, 2] = np.arange(60) * 0.03                            # right: slides at 0.9 m/s
    assert metrics.skating_ratio(p, DT, window=1) > 0.7          # the noise counts instantaneously
    both = metrics.skating_ratio(p, DT)
    assert both == pytest.approx(0.5, abs=0.03)                  # only the slide
    q = _feet(20)
    q[::2, 0, 0] = 0.0
    q[1::2, 0, 0] = 0.04                                          # a 4 cm flicker: 1.2 m/s every frame
    assert metrics.skating_ratio(q, DT, window=1) > 0.4
    assert metrics.skating_ratio(q, DT) == 0.0


def test_planted_skating_counts_only_feet_planted_now_and_on_the_last_frame():
    p = _feet(10)
    p[:, 0, 0] = np.arange(10) * 0.05                 # left slides 1.5 m/s, low, all along
    p[:, 1, 2] = np.arange(10) * 0.05                 # right too
    planted = np.zeros((10, 2), dtype=bool)
    planted[3:8, 0] = True                            # the motion has the left planted on frames 3-7
    ratio = metrics.planted_skating_ratio(p, DT, planted)
    assert ratio == pytest.approx(4 / 20)             # frames 4-7 (3 is the landing's own approach)
    assert metrics.skating_ratio(p, DT) > ratio       # the literal ratio counts the swing foot too
    frames = np.zeros(10, dtype=bool)
    frames[:5] = True
    assert metrics.planted_skating_ratio(p, DT, planted, frames) == pytest.approx(1 / 10)


def test_foot_sliding_is_zhangs_speed_weighted_by_nearness_to_the_floor():
    """SPEC §4 (b), Zhang et al. 2018: mean over frames (after the first) and feet of
    v (2 - 2^(h / H)), H = 2.5 cm, 0 at or above H. Hand-worked: the left sole slides 0.3 m/s on
    the floor (weight 1), the right moves 1 m/s at H / 2 (weight 2 - sqrt 2) for two frames and at
    3 cm (weight 0) for two."""
    dt = 0.1
    sole = np.zeros((5, 2, 3))
    sole[:, 0, 0] = 0.03 * np.arange(5)
    sole[:, 1, 2] = 0.1 * np.arange(5)
    sole[:, 1, 1] = [0.0125, 0.0125, 0.0125, 0.03, 0.03]
    w = 2.0 - np.sqrt(2.0)
    assert metrics.foot_sliding(sole, dt) == pytest.approx((4 * 0.3 + 2 * 1.0 * w) / 8)
    frames = np.array([True, True, False, False, False])           # frame 0 never counts: no speed
    assert metrics.foot_sliding(sole, dt, frames) == pytest.approx((0.3 + w) / 2)
    assert np.isnan(metrics.foot_sliding(sole, dt, np.zeros(5, dtype=bool)))
    sunk = sole.copy()
    sunk[:, 0, 1] = -0.025                                         # below the floor: weight 1.5
    assert metrics.foot_sliding(sunk, dt, frames) == pytest.approx((1.5 * 0.3 + w) / 2)


def test_planted_speeds_are_of_feet_planted_now_and_on_the_frame_before():
    dt = 0.1
    sole = np.zeros((4, 2, 3))
    sole[:, 0, 0] = [0.0, 0.01, 0.03, 0.06]
    planted = np.array([[True, False], [True, False], [False, True], [True, True]])
    np.testing.assert_allclose(metrics.planted_speeds(sole, dt, planted), [0.1, 0.0])   # left f1; right f3
    np.testing.assert_allclose(metrics.planted_speeds(sole, dt, planted, np.array([False, True, True, True])),
                               [0.0])                               # f1 needs f0 selected too


def test_stance_drift_is_the_largest_slide_of_each_contact_in_cm():
    p = _feet(30)
    p[:, 1, 1] = 0.3                                  # right foot up: no contact
    p[:, 0, 0] = np.linspace(0.0, 0.02, 30)           # left creeps 2 cm over the contact
    np.testing.assert_allclose(metrics.stance_drift(p, DT), [2.0], atol=1e-9)
    assert len(metrics.stance_runs(p, DT)) == 1


def test_speed_rmse_hand_worked():
    assert metrics.speed_rmse(np.array([1.0, 1.2, 0.8]), np.full(3, 1.0)) == pytest.approx(np.sqrt(0.08 / 3))


def test_upper_body_error_in_degrees_over_the_upper_joints_only():
    a = quat.identity((2, 3))
    b = a.copy()
    b[:, 2] = quat.from_axis_angle(np.array([0, 1.0, 0]), np.radians(10))
    b[:, 0] = quat.from_axis_angle(np.array([1.0, 0, 0]), np.radians(40))   # lower body: ignored
    assert metrics.upper_body_error(b, a, np.array([False, True, True])) == pytest.approx(10.0)


def test_angular_speeds_of_a_steady_spin_and_the_peak_in_a_window():
    ang = np.arange(10) * 0.1
    q = quat.from_axis_angle(np.array([0, 0, 1.0]), ang)[:, None]
    w = metrics.angular_speeds(q, DT)
    np.testing.assert_allclose(w[1:, 0], 3.0)
    assert w[0, 0] == 0.0
    np.testing.assert_allclose(metrics.peak_angular_speed(q, DT, np.arange(2, 5), np.array([0])), [3.0])
    np.testing.assert_allclose(metrics.angular_speed_reference(q[:, :, :], 30.0), [3.0])


def test_landing_phase_error_in_frames_signed_per_foot():
    user = [(1.0, 0), (1.5, 1), (2.0, 0)]
    avatar = [(1.0 + 1 / 30, 0), (1.5 - 2 / 30, 1), (3.0, 1)]
    np.testing.assert_allclose(metrics.landing_phase_error(user, avatar), [1.0, -2.0, -30.0 + 1.0])
    assert np.isnan(metrics.landing_phase_error([(1.0, 0)], [(1.0, 1)])[0])


def test_median_phase_error_over_the_scored_landings():
    user = [(1.0, 0), (1.5, 1), (2.0, 0), (2.5, 1)]
    avatar = [(1.0 + 1 / 30, 0), (1.5 - 2 / 30, 1), (2.0 + 4 / 30, 0)]     # no right landing near 2.5
    assert metrics.median_phase_error(user, avatar) == pytest.approx(np.median([1.0, 2.0, 4.0, 30.0 - 2.0]))
    assert np.isnan(metrics.median_phase_error([], avatar))
    assert np.isnan(metrics.median_phase_error([(1.0, 0)], [(1.0, 1)]))     # nothing of that foot


def test_landings_at_the_scored_ticks_only():
    ticks = np.arange(30, 60) * DT                     # 1.0 s to 1.97 s
    landings = [(0.5, 0), (1.2, 1), (1.97 + 0.5 * DT, 0), (2.5, 1)]
    assert metrics.landings_at(landings, ticks, DT) == [(1.2, 1), (1.97 + 0.5 * DT, 0)]
    assert metrics.landings_at(landings, np.zeros(0), DT) == []


def test_ticks_near_events_and_transition_ticks():
    t = np.arange(10) * DT
    np.testing.assert_array_equal(np.flatnonzero(metrics.ticks_near(t, [2 * DT, 8.5 * DT], range(0, 4))),
                                  [2, 3, 4, 5, 9])                    # clipped at the end
    np.testing.assert_array_equal(np.flatnonzero(metrics.ticks_near(t, [0.0], range(-1, 2))), [0, 1])
    assert not metrics.ticks_near(t, [], range(3)).any()
    w = np.array([0, 0, 0, 0, 0.3, 0.7, 1, 1, 1, 1.0])
    np.testing.assert_array_equal(np.flatnonzero(metrics.transition_ticks(w, pad=1)), [3, 4, 5, 6])
    np.testing.assert_array_equal(np.flatnonzero(metrics.transition_ticks(np.r_[0.5, np.zeros(9)], pad=2)), [1, 2])
    assert not metrics.transition_ticks(np.ones(5)).any()
    # all mocap on a tick and the one before is walking, not the transition; the puppet's side
    # keeps its pad (the locks blend out after a fade out)
    np.testing.assert_array_equal(np.flatnonzero(metrics.transition_ticks(w, pad=2)), [2, 3, 4, 5, 6])
    fade_out = np.array([1, 1, 1, 0.6, 0.2, 0, 0, 0, 0, 0.0])
    np.testing.assert_array_equal(np.flatnonzero(metrics.transition_ticks(fade_out, pad=2)), [3, 4, 5, 6])


def test_continuity_ratio_is_the_speed_over_the_rate_scaled_reference_or_the_puppets():
    speeds = np.array([[2.0, 3.0], [4.0, 3.0], [4.0, 3.0]])
    ref = np.full((3, 2), 2.0)
    rate = np.array([0.8, 1.0, 2.0])                # played slower than captured: bound as captured
    np.testing.assert_allclose(metrics.continuity_ratio(speeds, ref, rate), [[1.0, 1.5], [2.0, 1.5], [1.0, 0.75]])
    floor = np.array([[0.0, 6.0], [0.0, 0.0], [0.0, 0.0]])
    allow = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(metrics.continuity_ratio(speeds, ref, rate, floor, allow),
                               [[1.0, 0.5], [1.0, 1.5], [1.0, 0.75]])


def _spin(rate_rad_s, frames=12, joints=2):
    ang = np.arange(frames) * DT * rate_rad_s
    return np.repeat(quat.from_axis_angle(np.array([1.0, 0, 0]), ang)[:, None], joints, axis=1)


def test_splice_continuity_ratio_picks_each_ticks_gait_and_landing_references():
    """Joints spinning at 3 rad/s: over a walk's reference of 2 (1.5), a run's of 6 (0.5), near a
    landing the walk's larger landing reference of 3 (1.0); the pelvis (last) spins at 3 rad/s
    too, with the heading's own turning (1 rad/s) added to its bound."""
    f = 12
    t = np.arange(f) * DT
    local = _spin(3.0, f, 3)                        # root, two blended joints
    refs = {"walk": (np.full(3, 2.0), np.full(3, 3.0), np.full(3, 4.0)),
            "run": (np.full(3, 6.0), np.full(3, 6.0), np.full(3, 9.0))}
    gaits = np.array(["walk"] * 6 + ["run"] * 6)
    puppet = np.repeat(quat.identity((f, 1)), 3, axis=1)
    r = metrics.splice_continuity_ratio(local, local[:, 0], t * 1.0, puppet, np.ones(f), gaits, t, DT,
                                        [3 * DT], np.array([1, 2]), refs)
    assert r.shape == (f, 3)
    np.testing.assert_allclose(r[1, :2], 1.5)
    np.testing.assert_allclose(r[3, :2], 1.0)       # within a tick of the landing
    np.testing.assert_allclose(r[8, :2], 0.5)
    np.testing.assert_allclose(r[1, 2], 3.0 / (2.0 + 1.0))
    r_max = metrics.splice_continuity_ratio(local, local[:, 0], t * 0.0, puppet, np.ones(f), gaits, t, DT,
                                            [3 * DT], np.array([1, 2]), refs, largest=True)
    np.testing.assert_allclose(r_max[1], 0.75)
    # a puppet whose own legs turn faster sets the bound
    fast = _spin(6.0, f, 3)
    r_p = metrics.splice_continuity_ratio(local, local[:, 0], t * 0.0, fast, np.ones(f), gaits, t, DT,
                                          [], np.array([1, 2]), refs)
    np.testing.assert_allclose(r_p[1], 0.5)
    # so does the mocap being blended in, where given (transitions), but not where there is none
    mocap = _spin(4.5, f, 3)
    mocap[:4] = np.nan
    r_m = metrics.splice_continuity_ratio(local, local[:, 0], t * 0.0, puppet, np.ones(f), gaits, t, DT,
                                          [], np.array([1, 2]), refs, mocap=mocap)
    np.testing.assert_allclose(r_m[2], 1.5)         # no mocap yet: the walk's reference
    np.testing.assert_allclose(r_m[5], 3.0 / 4.5)   # its own 4.5 rad/s


def test_a_gait_crossfade_is_bounded_by_the_faster_of_its_two_gaits_references():
    """Joints spinning at 3 rad/s, labelled walk (reference 2: 1.5): on ticks a crossfade from the
    run (reference 6) shows, the pose mixes both gaits and the run's bound holds (0.5)."""
    f = 12
    t = np.arange(f) * DT
    local = _spin(3.0, f, 3)
    refs = {"walk": (np.full(3, 2.0), np.full(3, 2.0), np.full(3, 4.0)),
            "run": (np.full(3, 6.0), np.full(3, 6.0), np.full(3, 9.0))}
    puppet = np.repeat(quat.identity((f, 1)), 3, axis=1)
    crossfade = np.array([""] * 4 + ["run"] * 4 + [""] * 4)
    args = (local, local[:, 0], t * 0.0, puppet, np.ones(f), np.array(["walk"] * f), t, DT, [], np.array([1, 2]),
            refs)
    r = metrics.splice_continuity_ratio(*args, crossfade=crossfade)
    np.testing.assert_allclose(r[2], 1.5)
    np.testing.assert_allclose(r[5], 0.5)
    np.testing.assert_allclose(r[10], 1.5)
    np.testing.assert_allclose(metrics.splice_continuity_ratio(*args)[5], 1.5)


def test_a_seam_is_not_blamed_for_the_clips_own_speed_in_the_blend_shown():
    """Joints spinning at 3 rad/s over a walk's reference of 2 (1.5): where the clips' own blend
    turns as fast on a tick that continues the tick before's blend, they set the bound (1.0); not
    on a cycle's first tick, whose change is a switch between blends (1.5 again)."""
    f = 12
    t = np.arange(f) * DT
    local = _spin(3.0, f, 3)
    refs = {"walk": (np.full(3, 2.0), np.full(3, 2.0), np.full(3, 4.0))}
    puppet = np.repeat(quat.identity((f, 1)), 3, axis=1)
    continues = np.ones(f, dtype=bool)
    continues[6] = False                            # a cycle starts on tick 6
    own = metrics.own_speeds(_spin(3.0, f, 3), continues, DT)
    assert np.isnan(own[6]).all()
    np.testing.assert_allclose(own[5], 3.0)
    args = (local, local[:, 0], t * 0.0, puppet, np.ones(f), np.array(["walk"] * f), t, DT, [], np.array([1, 2]),
            refs)
    r = metrics.splice_continuity_ratio(*args, own=own)
    np.testing.assert_allclose(r[5], 1.0)
    np.testing.assert_allclose(r[6], 1.5)
    np.testing.assert_allclose(metrics.splice_continuity_ratio(*args)[5], 1.5)


def test_penetrations_count_overlapping_ticks():
    assert metrics.penetrations(np.array([0.0, 0.0, 0.01, 0.0, 0.2])) == 2
