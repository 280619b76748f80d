"""The snapshot contract: validation, bones and points, foot membership, building from components."""

from __future__ import annotations

import numpy as np
import pytest

from components import Character, Contact, GlobalPose, Locomotion
from game.motion import kinematics, quat
from game.render.snapshot import HudInfo, RenderSnapshot, SensorView, foot_mask, from_components
from game.sensor.frame import BONE_INDEX, NUM_JOINTS, SensorFrame


def test_bones_and_points_list_joints_then_end_sites():
    snap = RenderSnapshot(np.zeros((3, 3)), [-1, 0, 1], [1, 2], [True, False], np.zeros(3), 0.0,
                          end_sites=[[0, 1, 0]], end_parents=[2])
    np.testing.assert_array_equal(snap.bones, [[0, 1], [1, 2], [2, 3]])
    assert snap.points.shape == (4, 3)
    assert snap.in_contact.dtype == bool


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"parents": [0, 0, 1]}, "parents\\[0\\] must be -1"),
    ({"parents": [-1, 0]}, "parents must be"),
    ({"parents": [-1, 5, 1]}, "parents\\[0\\] must be -1 and every other parent"),
    ({"feet": [0, 3]}, "foot indices"),
    ({"end_sites": [[0, 0, 0]], "end_parents": []}, "same length"),
    ({"end_sites": [[0, 0, 0]], "end_parents": [7]}, "end_parents must be joint indices"),
])
def test_inconsistent_snapshots_are_refused(kwargs, match):
    base = {"positions": np.zeros((3, 3)), "parents": [-1, 0, 1], "feet": [1, 2], "in_contact": [True, True],
            "position": np.zeros(3)}
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        RenderSnapshot(**base)


def test_foot_mask_takes_the_foot_and_everything_below_it():
    parents = np.array([-1, 0, 1, 2, 0, 4, 5])          # pelvis, l hip/knee/foot, r hip/knee/foot
    mask = foot_mask(parents, np.array([3, 6, 0]), np.array([3, 6]))
    np.testing.assert_array_equal(np.flatnonzero(mask[0]), [3, 7])      # left foot + its toe end site
    np.testing.assert_array_equal(np.flatnonzero(mask[1]), [6, 8])
    assert not mask[:, 9].any()                                          # the pelvis end site


def test_sensor_view_defaults_to_the_sensor_bones():
    view = SensorView(np.zeros((NUM_JOINTS, 3)), np.ones(NUM_JOINTS))
    np.testing.assert_array_equal(view.bones, BONE_INDEX)


def test_snapshot_from_components(chain):
    # the 4-joint chain with an end site 0.5 m along the last joint's +X, bent 90 deg about Z at "b"
    from game.motion.skeleton import Skeleton

    sk = Skeleton(chain.names, chain.parents, chain.offsets, end_parents=[3], end_offsets=[[0.5, 0.0, 0.0]])
    local = quat.identity((4,))
    local[2] = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    rot, pos = kinematics.forward(local, sk.offsets, sk.parents, sk.levels)
    contact = Contact(in_contact=np.array([False, True]), p_max=0.04, v_max=0.6)
    loco = Locomotion(position=np.array([1.0, 0.0, 2.0]), heading=0.3, speed=1.1, target_speed=1.2,
                      state="walking", collided=True)
    frame = SensorFrame(0.0, np.ones((NUM_JOINTS, 3)), np.full(NUM_JOINTS, 0.5))
    character = Character(name="c", feet=np.array([2, 3]), hips=np.array([1, 1]), knees=np.array([1, 2]),
                          sole_height=np.zeros(2), lower_body=np.ones(4, dtype=bool))
    snap = from_components(sk, GlobalPose(rot, pos), character, contact,
                           loco, trail=np.zeros((5, 3)), sensor=frame, hud=HudInfo(cadence=1.9, text="hi"))
    # the end site: joint 3 at (-1, 2, 0) after the bend, its +X now points along +Y
    np.testing.assert_allclose(pos[3], [-1.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(snap.end_sites, [[-1.0, 2.5, 0.0]], atol=1e-12)
    np.testing.assert_array_equal(snap.feet, [2, 3])
    np.testing.assert_array_equal(snap.in_contact, [False, True])
    assert snap.heading == 0.3
    assert (snap.hud.state, snap.hud.speed, snap.hud.target_speed, snap.hud.collided) == ("walking", 1.1, 1.2, True)
    assert (snap.hud.cadence, snap.hud.text) == (1.9, "hi")
    np.testing.assert_allclose(snap.hud.p_max, [0.04, 0.04])          # the paper's shared threshold
    np.testing.assert_allclose(snap.hud.v_max, [0.6, 0.6])
    assert snap.sensor is not None
    np.testing.assert_allclose(snap.sensor.confidence, 0.5)
    assert snap.trail.shape == (5, 3)
    # the skinned body's inputs: the world rotations; the planted feet are the contacts in puppetry
    np.testing.assert_allclose(snap.rotations, rot)
    np.testing.assert_array_equal(snap.planted, [False, True])
    assert snap.rig is None
    # ... and the mocap's while it drives the legs
    from components.splice import Gait

    mocap = from_components(sk, GlobalPose(rot, pos), character, contact, loco,
                            gait=Gait(weight=0.8, contacts=np.array([True, False])), rig="r")
    np.testing.assert_array_equal(mocap.planted, [True, False])
    assert mocap.rig == "r"
    with pytest.raises(ValueError, match="rotations must be"):
        RenderSnapshot(pos, sk.parents, [2, 3], [True, True], np.zeros(3), rotations=np.zeros((2, 4)))
