"""Shared fixtures: seeded rng, isolated esper worlds, tiny skeletons, and the reference data."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import numpy as np
import pytest

from game.motion.skeleton import Skeleton

TESTS = Path(__file__).parent
DATA = TESTS / "data"
SHARED_DATA = Path(os.environ.get("WIPNAV_SHARED_DATA", TESTS.parent.parent / "shared" / "data"))

_names = itertools.count()


def shared(*parts: str) -> Path:
    """A path under ../shared/data; skips the test with the reason when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"reference data not found: {path} (a fresh clone has no ../shared; CI has it)")
    return path


def kinder_gator(*names: str) -> list[Path]:
    """The first Kinder-Gator dev recording whose name starts POSE-<name>, for each name (skips
    without the reference data)."""
    root = shared("kinect", "kinder-gator-dev")
    out = []
    for name in names:
        hits = sorted(root.rglob(f"POSE-{name}*.csv"))
        assert hits, f"no Kinder-Gator recording matches {name}"
        out.append(hits[0])
    return out


@pytest.fixture
def shared_data() -> Path:
    return shared()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def world():
    """A fresh, uniquely named esper world; the default world is restored afterwards."""
    import esper

    name = f"test-{next(_names)}"
    esper.switch_world(name)
    yield name
    esper.switch_world("default")
    esper.delete_world(name)


@pytest.fixture
def chain() -> Skeleton:
    """A 4-joint chain along +Y with unit bones: root at the origin, then 1 m links."""
    return Skeleton(("root", "a", "b", "c"), np.array([-1, 0, 1, 2]),
                    np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]))


@pytest.fixture
def branchy() -> Skeleton:
    """A 6-joint tree with two branches (root-first order, non-trivial levels)."""
    return Skeleton(("root", "spine", "l_leg", "head", "r_leg", "l_foot"),
                    np.array([-1, 0, 0, 1, 0, 2]),
                    np.array([[0.0, 1.0, 0.0], [0.0, 0.3, 0.0], [0.1, -0.1, 0.0],
                              [0.0, 0.4, 0.0], [-0.1, -0.1, 0.0], [0.0, -0.8, 0.1]]))


def random_quats(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    q = rng.normal(size=(*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def assert_same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-6) -> None:
    """Quaternions equal up to sign, within atol radians of rotation."""
    from game.motion import quat

    err = quat.angle_between(a, b)
    assert np.all(err <= atol), f"rotations differ by up to {np.max(err):.3g} rad"


def humanoid_skeleton() -> Skeleton:
    """A stand-in for the default character (the DeepMimic humanoid's offsets, facing +Z,
    left at +X), written out by hand so retargeting tests do not depend on the asset files."""
    names = ("root", "chest", "neck", "right_hip", "right_knee", "right_ankle", "right_shoulder",
             "right_elbow", "left_hip", "left_knee", "left_ankle", "left_shoulder", "left_elbow")
    parents = np.array([-1, 0, 1, 0, 3, 4, 1, 6, 0, 8, 9, 1, 11])
    offsets = np.array([
        [0.0, 0.9, 0.0], [0.0, 0.2362, 0.0], [0.0, 0.2239, 0.0],
        [-0.0849, 0.0, 0.0], [0.0, -0.4215, 0.0], [0.0, -0.4099, 0.0],
        [-0.1831, 0.2435, -0.024], [0.0, -0.2748, 0.0],
        [0.0849, 0.0, 0.0], [0.0, -0.4215, 0.0], [0.0, -0.4099, 0.0],
        [0.1831, 0.2435, -0.024], [0.0, -0.2748, 0.0]])
    end_parents = np.array([2, 5, 7, 10, 12])
    end_offsets = np.array([[0.0, 0.175, 0.0], [0.0, -0.05, 0.045], [0.0, -0.2589, 0.0],
                            [0.0, -0.05, 0.045], [0.0, -0.2589, 0.0]])
    return Skeleton(names, parents, offsets, end_parents, end_offsets)


@pytest.fixture
def humanoid() -> Skeleton:
    return humanoid_skeleton()
