"""Two-bone IK (foot locking): reaches, keeps bone lengths, keeps the knee's bend, vectorised."""

from __future__ import annotations

import numpy as np
import pytest

from game.motion import ik, quat


def _leg(rng, n):
    ga = quat.normalize(rng.normal(size=(n, 4)) * 0.2 + [1, 0, 0, 0])
    gb = quat.normalize(rng.normal(size=(n, 4)) * 0.3 + [1, 0, 0, 0])
    a = rng.normal(size=(n, 3)) * 0.1
    ob, oc = np.array([0.0, -0.42, 0.0]), np.array([0.0, -0.41, 0.0])
    b = a + quat.rotate(ga, ob)
    c = b + quat.rotate(gb, oc)
    return a, b, c, ga, gb, ob, oc


def _fk(a, ga, gb, ob, oc):
    b = a + quat.rotate(ga, ob)
    return b, b + quat.rotate(gb, oc)


def test_reachable_targets_are_reached_with_bone_lengths_kept(rng):
    a, b, c, ga, gb, ob, oc = _leg(rng, 50)
    t = c + rng.normal(size=c.shape) * 0.05
    na, nb = ik.two_bone_ik(a, b, c, t, ga, gb)
    b2, c2 = _fk(a, na, nb, ob, oc)
    reach = np.linalg.norm(t - a, axis=-1) < 0.83 - 1e-3
    np.testing.assert_allclose(c2[reach], t[reach], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(b2 - a, axis=-1), 0.42)
    np.testing.assert_allclose(np.linalg.norm(c2 - b2, axis=-1), 0.41)


def test_batched_equals_looped(rng):
    a, b, c, ga, gb, _, _ = _leg(rng, 8)
    t = c + rng.normal(size=c.shape) * 0.05
    na, nb = ik.two_bone_ik(a, b, c, t, ga, gb)
    for i in range(8):
        ia, ib = ik.two_bone_ik(a[i], b[i], c[i], t[i], ga[i], gb[i])
        np.testing.assert_allclose(quat.canonical(ia), quat.canonical(na[i]), atol=1e-12)
        np.testing.assert_allclose(quat.canonical(ib), quat.canonical(nb[i]), atol=1e-12)


def test_out_of_reach_target_straightens_the_leg_toward_it():
    a, ga, gb = np.zeros(3), quat.identity(), quat.from_axis_angle(np.array([1.0, 0, 0]), -0.5)
    ob, oc = np.array([0.0, -0.4, 0.0]), np.array([0.0, -0.4, 0.0])
    b, c = _fk(a, ga, gb, ob, oc)
    t = np.array([0.0, -2.0, 0.5])
    na, nb = ik.two_bone_ik(a, b, c, t, ga, gb)
    _, c2 = _fk(a, na, nb, ob, oc)
    d = (c2 - a) / np.linalg.norm(c2 - a)
    np.testing.assert_allclose(d, (t - a) / np.linalg.norm(t - a), atol=1e-3)
    assert np.linalg.norm(c2 - a) == pytest.approx(0.8, abs=1e-3)


def test_knee_keeps_bending_forward_when_the_target_comes_closer():
    """A knee bent forward (+Z) stays bent forward: the solver bends in the leg's own plane."""
    a, ga = np.zeros(3), quat.identity()
    gb = quat.from_axis_angle(np.array([1.0, 0, 0]), -0.4)    # shin swings back: knee points +Z
    ob, oc = np.array([0.0, -0.4, 0.0]), np.array([0.0, -0.4, 0.0])
    ga = quat.from_axis_angle(np.array([1.0, 0, 0]), 0.2) * 1.0
    b, c = _fk(a, ga, gb, ob, oc)
    t = a + (c - a) * 0.8
    na, nb = ik.two_bone_ik(a, b, c, t, ga, gb)
    b2, c2 = _fk(a, na, nb, ob, oc)
    np.testing.assert_allclose(c2, t, atol=1e-6)
    knee_side = np.sign(np.dot(np.cross(c - a, b - a), [1, 0, 0]))
    assert np.sign(np.dot(np.cross(c2 - a, b2 - a), [1, 0, 0])) == knee_side


def test_soft_floor_leaves_soles_above_the_ground_and_catches_sinking_ones_smoothly():
    a = 0.005
    s = np.linspace(-0.1, 0.05, 3001)
    f = ik.soft_floor(s, a)
    np.testing.assert_array_equal(f[s >= 0], s[s >= 0])               # on or above the ground: untouched
    assert f.min() >= -a                                              # never deeper than the allowance
    assert f[0] == pytest.approx(-a, abs=1e-9)
    assert np.all(f >= s)                                             # only lifts
    assert np.all(np.diff(f) > 0)                                     # keeps the order
    slope = np.diff(f) / np.diff(s)
    assert np.max(np.abs(np.diff(slope))) < 0.01                      # C1: no kink at the ground
    np.testing.assert_array_equal(ik.soft_floor(s, 0.0), np.maximum(s, 0.0))


def test_a_straight_leg_asked_to_bend_bends_its_knee_forward():
    """place_legs on a leg exactly straight (hip, knee, ankle in a line: its plane undefined) bends
    about the hip's -X, the characters' knee hinge: the knee comes forward (+Z), the foot reaches.
    About +X, as it once did, the knee went 14 cm backward."""
    offsets = np.array([[0.0, 0.9, 0.0], [0.0, -0.45, 0.0], [0.0, -0.45, 0.0]])
    g_rot = quat.identity((3,))
    g_pos = np.array([[0.0, 0.9, 0.0], [0.0, 0.45, 0.0], [0.0, 0.0, 0.0]])
    target = np.array([[0.0, 0.05, 0.0]])
    rot, pos = ik.place_legs(g_rot, g_pos, np.array([0]), np.array([1]), np.array([2]), offsets, target,
                             np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    np.testing.assert_allclose(pos[2], target[0], atol=1e-6)
    assert pos[1, 2] > 0.1
    numpy_rot, numpy_pos = ik.place_legs_numpy(g_rot, g_pos, np.array([0]), np.array([1]), np.array([2]), offsets,
                                               target, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    np.testing.assert_allclose(numpy_pos, pos, atol=1e-9)
