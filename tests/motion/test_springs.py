"""Halflife springs and inertialization offsets: frame-rate independent, continuous."""

from __future__ import annotations

import numpy as np
import pytest

from game.motion import springs
from tests.conftest import assert_same_rotation, random_quats


def test_decay_spring_halves_in_about_a_halflife_and_is_frame_rate_independent():
    x30, v30 = np.array([1.0]), np.array([0.0])
    for _ in range(30):
        x30, v30 = springs.decay_spring(x30, v30, 0.2, 1 / 30)
    x120, v120 = np.array([1.0]), np.array([0.0])
    for _ in range(120):
        x120, v120 = springs.decay_spring(x120, v120, 0.2, 1 / 120)
    np.testing.assert_allclose(x30, x120, atol=1e-9)
    x, _ = springs.decay_spring(np.array([1.0]), np.array([0.0]), 0.2, 1.0)
    assert abs(x[0]) < 0.01


def test_spring_to_reaches_its_goal_without_overshoot():
    x, v = np.array([0.0]), np.array([0.0])
    xs = []
    for _ in range(60):
        x, v = springs.spring_to(x, v, np.array([1.0]), 0.1, 1 / 30)
        xs.append(float(x[0]))
    assert xs[-1] == pytest.approx(1.0, abs=1e-3)
    assert max(xs) <= 1.0 + 1e-9


def test_rotation_offset_applied_to_the_destination_gives_the_source(rng):
    src, dst = random_quats(rng, (9,)), random_quats(rng, (9,))
    off = springs.rotation_offset(src, dst)
    assert_same_rotation(springs.apply_rotation_offset(off, dst), src, atol=1e-9)
    assert_same_rotation(springs.apply_rotation_offset(np.zeros((9, 3)), dst), dst)
    assert np.all(np.linalg.norm(off, axis=-1) <= np.pi + 1e-9)


def test_spring_to_float_is_spring_to_of_one_float(rng):
    for _ in range(50):
        x, v, goal = rng.normal(size=3)
        h = float(rng.uniform(0.01, 1.0))
        xa, va = springs.spring_to(np.array([x]), np.array([v]), np.array([goal]), h, 1 / 30)
        assert springs.spring_to_float(float(x), float(v), float(goal), h, 1 / 30) == (xa[0], va[0])
