"""Moving in the ground plane (paper §3.3.3, Fig. 6, 7): heading mappings and the root transform."""

from __future__ import annotations

import math

import numpy as np
import pytest

from game.config import LocomotionSettings
from game.motion import locomotion as lm
from game.motion import quat


def test_clip_delta_in_its_heading_frame_turns_onto_the_characters_heading():
    d = lm.clip_delta_to_world(np.array([0.0, 0.02, 1.0]), np.pi / 2)
    np.testing.assert_allclose(d, [1.0, 0.0, 0.0], atol=1e-12)       # forward at heading 90° is +X


def test_absolute_mapping_closes_the_gap_to_the_body_angle_with_a_dead_zone():
    s = LocomotionSettings(heading_mode="absolute", heading_time=0.5, absolute_dead_zone_deg=5.0,
                           max_turn_rate=10.0)
    assert lm.desired_turn_rate(0.0, 0.0, np.radians(3.0), s) == 0.0             # inside the dead zone
    w = lm.desired_turn_rate(0.0, 0.0, np.radians(25.0), s)
    assert w == pytest.approx(np.radians(20.0) / 0.5)
    assert lm.desired_turn_rate(np.radians(20.0), 0.0, np.radians(25.0), s) == pytest.approx(0.0, abs=1e-12)


def test_rate_mapping_turns_while_the_body_is_turned_beyond_the_dead_zone():
    s = LocomotionSettings(heading_mode="rate", turn_gain=1.5, dead_zone_deg=10.0, max_turn_rate=10.0)
    assert lm.desired_turn_rate(1.0, 0.0, np.radians(8.0), s) == 0.0
    assert lm.desired_turn_rate(1.0, 0.0, np.radians(-30.0), s) == pytest.approx(-1.5 * np.radians(20.0))
    # independent of the heading reached so far: the body angle is a rate command
    assert lm.desired_turn_rate(3.0, 0.0, np.radians(30.0), s) == lm.desired_turn_rate(0.0, 0.0, np.radians(30.0), s)


def test_turn_rate_is_bounded():
    s = LocomotionSettings(heading_mode="absolute", heading_time=0.1, max_turn_rate=1.5)
    assert lm.desired_turn_rate(0.0, 0.0, np.radians(90.0), s) == pytest.approx(1.5)


def test_idle_heading_is_where_the_character_would_set_off():
    a = LocomotionSettings(heading_mode="absolute", absolute_dead_zone_deg=5.0)
    r = LocomotionSettings(heading_mode="rate")
    assert lm.idle_heading(0.5, np.radians(3.0), a) == pytest.approx(0.5)
    assert lm.idle_heading(0.5, 0.2, r) == pytest.approx(0.7)


def test_place_root_carries_an_offset_and_rotation_onto_the_ground_frame():
    p, q = lm.place_root(np.array([1.0, 0.0, 2.0]), np.pi / 2, np.array([0.1, 0.9, 0.0]), quat.identity())
    np.testing.assert_allclose(p, [1.0, 0.9, 2.0 - 0.1], atol=1e-12)         # +X turned by 90° is -Z
    assert quat.yaw(q) == pytest.approx(np.pi / 2)


def test_settings_reject_an_unknown_heading_mode():
    with pytest.raises(ValueError, match="heading_mode"):
        LocomotionSettings(heading_mode="sideways")


def test_float_forms_give_the_array_forms_values(rng):
    """The per-tick float forms of place_root and clip_delta_to_world: the same values (the
    rotation to within an ulp: quat.mul sums by a matmul)."""
    for _ in range(200):
        pos, off, delta = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        yaw = float(rng.uniform(-4, 4))
        rot = quat.normalize(rng.normal(size=4))
        p, q = lm.place_root(pos, yaw, off, rot)
        pf, qf = lm.place_root_floats(pos.tolist(), yaw, off.tolist(), rot.tolist())
        assert p.tolist() == pf
        np.testing.assert_allclose(qf, q, rtol=0, atol=1e-15)
        d = lm.clip_delta_to_world(delta, yaw)
        assert lm.clip_delta_to_world_floats(float(delta[0]), float(delta[2]), yaw) == (d[0], d[2])


def test_a_body_angle_jump_is_a_tracker_flip_unless_it_lasts():
    from game.motion.locomotion import reject_facing_flip

    step, after, dt = math.radians(60.0), 1.0, 1 / 30
    assert reject_facing_flip(0.1, 0.3, 0.0, dt, step, after) == (0.3, 0.0)             # a turn: followed
    followed, held = reject_facing_flip(0.1, 0.1 + math.pi, 0.0, dt, step, after)       # a flip: held
    assert (followed, held) == (0.1, pytest.approx(dt))
    for _ in range(10):                                                                  # 1/3 s of flip
        followed, held = reject_facing_flip(followed, 0.1 + math.pi, held, dt, step, after)
    assert followed == 0.1
    assert reject_facing_flip(followed, 0.15, held, dt, step, after) == (0.15, 0.0)     # back: followed
    # the same angle for accept_after: the user really faces there now (tracking came back turned)
    followed, held = 0.0, 0.0
    for _ in range(31):
        followed, held = reject_facing_flip(followed, 2.0, held, dt, step, after)
    assert (followed, held) == (2.0, 0.0)
    # across +-pi: a small turn, not a jump
    assert reject_facing_flip(math.pi - 0.05, -math.pi + 0.05, 0.0, dt, step, after)[0] == -math.pi + 0.05
    assert reject_facing_flip(0.4, float("nan"), 0.2, dt, step, after) == (0.4, 0.2)
