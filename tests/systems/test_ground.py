"""Grounded puppetry (systems/ground.py): the feet the user has on the ground stand still while not
walking, a lifted foot reaches the user's again no faster than it moves, the root and the upper
body are the puppet's; on the performer and on real Kinect recordings."""

from __future__ import annotations

import numpy as np
import pytest

from components.character import Character
from components.contact import Contact
from components.pose import GlobalPose
from components.puppet import Grounding, Puppet
from game.config import FootLockSettings, SimConfig
from game.motion.gesture import WalkSettings
from components.skeleton import Skeleton
from game.motion import kernels, kinematics, quat
from game.scenario import run_scenario, scenario_for
from game.sensor.sources import open_source
from game.simulation import Simulation
from systems.footlock import chase_step, reach_limit
from tests.conftest import shared

# standing, then re-planting the feet in small steps without walking (a turn of the whole body on
# the spot), then standing: puppetry throughout, with lifts
SHUFFLE = [{"t": 0.0, "action": "stand"}, {"t": 2.0, "action": "turn", "yaw_deg": 60, "body": True},
           {"t": 5.0, "action": "turn", "yaw_deg": 0, "body": True}]


def _run(grounded: bool, seconds: float = 8.0, seed: int = 4) -> dict[str, np.ndarray]:
    """Tick by tick: the shown feet (world), the puppet's and the grounded puppet's (character
    space), the user's contacts, the shown upper body and root (world). Recognised by the hand
    rules, whose twist check keeps the turn's shuffle in puppetry (the verified rule takes some of
    its steps for walking: a shuffle that turns the body is stepping on the spot to it)."""
    config = SimConfig(footlock=FootLockSettings(grounded=grounded), walk=WalkSettings(start_rule="lift"))
    rows: dict[str, list] = {k: [] for k in ("feet", "raw", "ground", "down", "pose", "root", "state", "locals",
                                             "puppet")}
    with Simulation(open_source(f"performer:{seed}", timeline=SHUFFLE), config=config) as sim:
        char = sim.get(Character)
        parents = sim.get(Skeleton).parents

        def tick(s: Simulation) -> None:
            g, p, gr = s.get(GlobalPose), s.get(Puppet), s.get(Grounding)
            rows["feet"].append(g.positions[char.feet].copy())
            rows["raw"].append(p.positions[char.feet].copy())
            rows["ground"].append((gr.positions if gr.positions is not None else p.positions)[char.feet].copy())
            rows["down"].append(np.array(s.get(Contact).in_contact, dtype=bool))
            rows["pose"].append(g.positions.copy())
            rows["root"].append(g.positions[0].copy())
            rows["state"].append(s.locomotion.state)
            rows["locals"].append(kinematics.local_rotations(g.rotations[None], parents)[0])
            rows["puppet"].append(p.rotations.copy())

        sim.run(seconds, on_tick=tick)
        out = {k: np.array(v) for k, v in rows.items()}
        out["upper"] = ~np.asarray(char.lower_body, dtype=bool)
    return out


@pytest.fixture(scope="module")
def grounded():
    return _run(True)


@pytest.fixture(scope="module")
def free():
    return _run(False)


def _puppetry(r: dict) -> np.ndarray:
    """(F - 1,) the ticks after the first in puppetry, as was the tick before."""
    p = r["state"] == "puppetry"
    return p[1:] & p[:-1]


def _planted_speed(r: dict) -> np.ndarray:
    v = np.linalg.norm(np.diff(r["feet"][..., [0, 2]], axis=0), axis=-1) * 30.0 * 100.0      # cm/s
    held = r["down"][1:] & r["down"][:-1] & _puppetry(r)[:, None]
    return v[held]


def test_the_standing_feet_stand_still(grounded, free):
    """The performer standing and turning on the spot (puppetry, but for a few steps the walk
    gesture takes for walking): the feet it has on the ground move a median 0 cm/s (95th
    percentile under 0.1) shown, against the puppet's jitter ungrounded."""
    assert _puppetry(grounded).mean() > 0.6
    g, f = _planted_speed(grounded), _planted_speed(free)
    assert len(g) > 300
    assert np.median(g) < 0.01
    assert np.percentile(g, 95) < 0.1
    assert np.median(f) > 1.0                          # the sensor's jitter, before grounding


def test_the_root_and_the_upper_body_are_the_puppets(grounded, free):
    """In puppetry the root is where it is ungrounded; the upper body's local rotations are the
    puppet's, exactly, on every tick (walking too)."""
    both = np.concatenate([[False], _puppetry(grounded) & _puppetry(free)])
    # (within 0.1 mm: a walk's fade out times itself on the legs it blends from, grounded or not,
    # and the heading frame it leaves behind can differ by a few micrometres at the root)
    np.testing.assert_allclose(grounded["root"][both], free["root"][both], atol=1e-4)
    up = grounded["upper"]
    err = quat.angle_between(grounded["locals"][:, up], grounded["puppet"][:, up])
    assert np.degrees(err.max()) < 1e-6


def test_a_lifted_foot_reaches_the_users_no_faster_than_it_moves(grounded):
    """While the user has a foot up, the grounded foot's step (horizontal) never exceeds the
    puppet's foot's step (3-D) that tick; by the time the user puts it down it has (nearly)
    reached it, so the lock holds it where the user's landed."""
    lifted = ~grounded["down"][1:] & _puppetry(grounded)[:, None]
    assert lifted.sum() > 20                            # the shuffle's steps
    shown = np.linalg.norm(np.diff(grounded["ground"][..., [0, 2]], axis=0), axis=-1)
    user = np.linalg.norm(np.diff(grounded["raw"], axis=0), axis=-1)
    assert np.all(shown[lifted] <= user[lifted] + 1e-9)
    offset = np.linalg.norm((grounded["ground"] - grounded["raw"])[..., [0, 2]], axis=-1)
    landed = np.flatnonzero((grounded["down"][1:] & ~grounded["down"][:-1]).any(axis=1)) + 1
    assert len(landed) >= 4
    assert np.median(offset[1:][lifted]) < 0.02                 # caught up for most of the swing
    assert np.median([offset[k][grounded["down"][k]].max() for k in landed]) < 0.02


def test_the_grounding_kernel_equals_numpy(monkeypatch, grounded):
    fast = grounded
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    slow = _run(True)
    np.testing.assert_allclose(fast["pose"], slow["pose"], atol=1e-9)


def test_chase_step_closes_the_most_within_the_animations_step(rng):
    for _ in range(200):
        offset = rng.normal(scale=0.05, size=3) * np.array([1.0, 0.0, 1.0])
        step = rng.normal(scale=0.02, size=3)
        move = chase_step(offset, step)
        assert move[1] == 0.0
        own = step * np.array([1.0, 0.0, 1.0]) + move
        assert np.linalg.norm(own) <= np.linalg.norm(step) + 1e-12
        assert np.linalg.norm(move) <= np.linalg.norm(offset) + 1e-12
        # against the offset, and as far as it can go: at the bound unless the offset is closed
        if np.linalg.norm(move) > 1e-12:
            assert np.dot(move, offset) < 0
        assert np.linalg.norm(move) >= np.linalg.norm(offset) - 1e-12 or \
            np.linalg.norm(own) == pytest.approx(np.linalg.norm(step), abs=1e-12)


def test_a_chase_share_closes_that_share_of_the_room(rng):
    for _ in range(200):
        offset = rng.normal(scale=0.2, size=3) * np.array([1.0, 0.0, 1.0])     # far: the room binds, not the offset
        step = rng.normal(scale=0.02, size=3)
        full, half = chase_step(offset, step), chase_step(offset, step, 0.5)
        if np.linalg.norm(full) < np.linalg.norm(offset) - 1e-9:
            np.testing.assert_allclose(half, 0.5 * full, atol=1e-15)


def test_an_unreachable_held_foot_is_raised_not_slid():
    """reach_limit with `lift`: a leg of 0.45 + 0.45 m whose hip rose to 0.95 m over its held foot
    (0.1 m to the side): the target rises to where the leg reaches, its ground position kept;
    without `lift` it slides toward the animation instead."""
    hip = np.array([0.0, 0.95, 0.0])
    held = np.array([0.1, 0.0, 0.0])
    anim = np.array([0.0, 0.1, 0.0])
    target, anchor = reach_limit(held.copy(), anim, held.copy(), hip, 0.45, 0.45, 0.0, lift=True)
    np.testing.assert_allclose(target[[0, 2]], held[[0, 2]])
    np.testing.assert_allclose(anchor, held)
    assert np.linalg.norm(target - hip) == pytest.approx(0.9, abs=1e-9)
    assert target[1] > 0.04
    slid, _ = reach_limit(held.copy(), anim, held.copy(), hip, 0.45, 0.45, 0.0)
    assert slid[0] < 0.1
    assert slid[1] == 0.0


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["Adults/POSE-p565_17-Walk-in-place-1469182674379.csv",
                                  "Children/POSE-p290_55-Run-in-place-as-fast-as-you-can-1455357379935.csv"])
def test_real_kinect_standing_feet_stand_still(name):
    """Replays of Kinder-Gator recordings (an adult walking in place; a child running in place as
    fast as it can, the noisiest): issue 21's targets for the planted feet while not walking
    (median <= 0.5 cm/s, 95th percentile <= 3; 1.7-8.3 and 5-29 cm/s before grounding on the
    walking recordings), the upper body exact."""
    path = shared("kinect", "kinder-gator-dev", name)
    m = run_scenario(scenario_for(f"replay:{path}")).metrics
    assert m["puppetry_foot_slide_cmps"]["median"] <= 0.5
    assert m["puppetry_foot_slide_cmps"]["p95"] <= 3.0
    assert m["upper_body_max_error_deg"] <= 0.1


def test_grounded_locals_kernel_equals_numpy(rng):
    from systems.ground import grounded_locals, grounded_locals_numpy

    def unit(q):
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    parents = np.array([-1, 0, 1, 2, 0, 4, 5], dtype=np.int64)
    for _ in range(20):
        local, g_rot = unit(rng.normal(size=(7, 4))), unit(rng.normal(size=(7, 4)))
        joints = np.array([1, 2, 5], dtype=np.int64)
        got = grounded_locals(local, g_rot, parents, joints)
        np.testing.assert_allclose(got, grounded_locals_numpy(local, g_rot, parents, joints), atol=1e-14)
        keep = np.setdiff1d(np.arange(7), joints)
        assert np.array_equal(got[keep], local[keep])           # every other joint bit for bit


# ------------------------------------------------------------------------------ forward knees

# pelvis, then per leg hip - knee - ankle - toe; +Z forward, so a knee bent about its hip's +X by a
# positive angle swings the shin back (a forward knee: ba x bc along -X, the character's hinge)
LEGS_PARENTS = np.array([-1, 0, 1, 2, 3, 0, 5, 6, 7], dtype=np.int64)
LEGS_OFFSETS = np.array([[0.0, 0.9, 0.0], [0.1, 0.0, 0.0], [0.0, -0.42, 0.0], [0.0, -0.4, 0.0], [0.0, -0.06, 0.12],
                         [-0.1, 0.0, 0.0], [0.0, -0.42, 0.0], [0.0, -0.4, 0.0], [0.0, -0.06, 0.12]])
HIPS, KNEES, FEET = np.array([1, 5]), np.array([2, 6]), np.array([3, 7])


def _legs(knee_deg: tuple[float, float], hip_deg: float = 8.0, ankle_deg: float = -5.0):
    """World rotations and positions of the two-leg skeleton: each hip flexed hip_deg about X,
    each knee knee_deg (negative: bent backward), each ankle ankle_deg."""
    local = quat.identity((9,))
    for leg, k in enumerate(knee_deg):
        local[HIPS[leg]] = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(-hip_deg))
        local[KNEES[leg]] = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(k))
        local[FEET[leg]] = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(ankle_deg))
    return kinematics.forward(local, LEGS_OFFSETS, LEGS_PARENTS, kinematics.depth_levels(LEGS_PARENTS))


def _knee_flex_deg(g_rot: np.ndarray) -> np.ndarray:
    """Each knee's local rotation about X (deg; positive: bent forward)."""
    local = kinematics.local_rotations(g_rot, LEGS_PARENTS)[..., KNEES, :]
    return np.degrees(2.0 * np.arctan2(local[..., 1], local[..., 0]))


def test_forward_knees_mirrors_a_backward_knee_and_keeps_the_foot():
    from systems.ground import forward_knees

    g_rot, g_pos = _legs((-12.0, 20.0))               # the left bent 12 degrees backward, the right forward
    rot, pos = forward_knees(g_rot, g_pos, HIPS, KNEES, FEET)
    np.testing.assert_allclose(_knee_flex_deg(rot), [12.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(pos[[3, 4, 7, 8]], g_pos[[3, 4, 7, 8]], atol=1e-12)    # feet and toes stay
    np.testing.assert_allclose(rot[[3, 4]], g_rot[[3, 4]], atol=1e-12)                 # the foot's world turn
    # the pose is a pose of the skeleton: its locals put every joint where it is
    again = kinematics.forward(kinematics.local_rotations(rot, LEGS_PARENTS), LEGS_OFFSETS, LEGS_PARENTS,
                               kinematics.depth_levels(LEGS_PARENTS))
    np.testing.assert_allclose(again[1], pos, atol=1e-12)
    assert pos[2, 2] > g_pos[2, 2]                                    # the knee in front now
    assert np.array_equal(rot[5:], g_rot[5:])                         # the forward leg bit for bit
    assert np.array_equal(pos[5:], g_pos[5:])


def test_forward_knees_is_continuous_through_straight():
    from systems.ground import forward_knees

    flex = []
    for k in np.linspace(-3.0, 3.0, 61):
        rot, _ = forward_knees(*_legs((k, k)), HIPS, KNEES, FEET)
        flex.append(_knee_flex_deg(rot))
    flex = np.array(flex)
    np.testing.assert_allclose(flex[:, 0], np.abs(np.linspace(-3.0, 3.0, 61)), atol=1e-7)
    assert np.abs(np.diff(flex, axis=0)).max() < 0.11                 # 0.1 degree steps in, no jump out


def test_forward_knees_kernel_equals_numpy(rng):
    from systems.ground import forward_knees, forward_knees_numpy

    for _ in range(10):
        g_rot, g_pos = _legs(tuple(rng.uniform(-25.0, 40.0, 2)), rng.uniform(-20.0, 40.0), rng.uniform(-20.0, 20.0))
        turn = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), rng.uniform(-np.pi, np.pi))
        g_rot, g_pos = quat.mul(turn, g_rot), quat.rotate(turn, g_pos)
        a, b = forward_knees(g_rot[None], g_pos[None], HIPS, KNEES, FEET), \
            forward_knees_numpy(g_rot[None], g_pos[None], HIPS, KNEES, FEET)
        np.testing.assert_allclose(a[0], b[0], atol=1e-12)
        np.testing.assert_allclose(a[1], b[1], atol=1e-12)
    g_rot, g_pos = _legs((-12.0, 20.0))
    g_pos[2] = np.nan                                                 # a knee the pose does not have
    for got in (forward_knees(g_rot, g_pos, HIPS, KNEES, FEET), forward_knees_numpy(g_rot, g_pos, HIPS, KNEES, FEET)):
        assert np.array_equal(got[0], g_rot)                          # left as it is, not made NaN
        np.testing.assert_array_equal(got[1], g_pos)


@pytest.mark.realdata
def test_a_fade_out_over_a_backward_knee_does_not_flip_it():
    """p604_52 (an adult walking in place; the Kinect's left knee 13.5 degrees back while standing):
    its fade out blended that knee with the mocap's forward one, and where the blend passed straight
    with the left foot held the IK flipped the knee 23 degrees in one tick (transition 1.90, the
    largest of the 48 runs). With the puppet's knees mirrored forward, 0.85."""
    path = shared("kinect", "kinder-gator-dev", "Adults/POSE-p604_52-Walk-in-place-1468578116750.csv")
    m = run_scenario(scenario_for(f"replay:{path}")).metrics
    assert m["transition_ratio"] <= 1.0
