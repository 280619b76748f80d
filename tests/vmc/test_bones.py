"""VMC bones: Unity's axes, HumanBodyBones names of wipnav's characters, the T-pose, FK both ways."""

from __future__ import annotations

import numpy as np
import pytest

from game.motion import kinematics, quat
from game.motion import retarget as rt
from game.vmc import bones as vb
from tests.conftest import assert_same_rotation, random_quats, shared

M = np.diag([-1.0, 1.0, 1.0])          # wipnav -> Unity


def test_to_unity_mirrors_x_and_writes_the_same_rotation_in_the_mirrored_axes(rng):
    q = random_quats(rng, (50,))
    v = rng.normal(size=(50, 3))
    p_u, q_u = vb.to_unity(v, q)
    np.testing.assert_allclose(p_u, v @ M.T)
    # the rotation in Unity's coordinates rotates the mirrored vector onto the mirrored result
    np.testing.assert_allclose(quat.rotate(quat.from_xyzw(q_u), p_u), quat.rotate(q, v) @ M.T, atol=1e-12)
    back_p, back_q = vb.from_unity(p_u, q_u)
    np.testing.assert_allclose(back_p, v)
    assert_same_rotation(back_q, q, atol=1e-9)


def test_a_quarter_turn_to_the_left_is_minus_90_degrees_about_unity_y():
    # wipnav: +90 degrees about +Y turns a character from +Z to face +X, its left; in Unity +X is
    # the right, so it faces -X: -90 degrees about Unity's +Y, (x, y, z, w) = (0, -s, 0, c)
    _, q_u = vb.to_unity(np.zeros(3), quat.from_yaw(np.pi / 2))
    s = np.sqrt(0.5)
    np.testing.assert_allclose(q_u, [0.0, -s, 0.0, s], atol=1e-12)


def test_a_missing_bone_is_skipped_its_children_hang_from_the_nearest_ancestor_sent():
    names = ("Hips", "Spine", "Neck", "Head", "LeftUpperArm", "LeftLowerArm")
    parents = vb.present_parents(names)
    assert parents.tolist() == [-1, 0, 1, 2, 1, 4]          # no Chest, UpperChest or LeftShoulder


def test_the_default_characters_joints_as_humanoid_bones(humanoid):
    names = vb.humanoid_names(humanoid, rt.deepmimic_map())
    by_joint = {humanoid.names[j]: n for j, n in names.items()}
    assert by_joint == {
        "root": "Hips", "chest": "Spine", "neck": "Neck",
        "left_hip": "LeftUpperLeg", "left_knee": "LeftLowerLeg", "left_ankle": "LeftFoot",
        "right_hip": "RightUpperLeg", "right_knee": "RightLowerLeg", "right_ankle": "RightFoot",
        "left_shoulder": "LeftUpperArm", "left_elbow": "LeftLowerArm",
        "right_shoulder": "RightUpperArm", "right_elbow": "RightLowerArm"}
    rig = vb.character_rig(humanoid, rt.deepmimic_map())
    # Unity requires a Head and hands: the character has them as end sites only
    assert vb.REQUIRED <= set(rig.bones)
    added = [b for b, j in zip(rig.bones, rig.joint, strict=True) if j < 0]
    assert sorted(added) == ["Head", "LeftHand", "RightHand"]
    assert rig.unmapped == ()


@pytest.mark.realdata
def test_the_bandai_characters_joints_as_humanoid_bones():
    from game.character import character_from_spec

    clip = shared("mocap", "bandai", "dataset-2", "dataset-2_walk_normal_001.bvh")
    spec = character_from_spec(f"bandai:{clip}")
    rig = vb.character_rig(spec.skeleton, spec.joint_map)
    by_joint = {spec.skeleton.names[j]: b for b, j in zip(rig.bones, rig.joint, strict=True)}
    assert by_joint["joint_Root"] == "Hips"
    assert by_joint["Spine"] == "Spine"
    assert by_joint["Chest"] == "Chest"
    assert by_joint["Shoulder_L"] == "LeftShoulder"
    assert by_joint["Hand_R"] == "RightHand"
    assert by_joint["Toes_L"] == "LeftToes"
    assert by_joint["Head"] == "Head"
    assert rig.unmapped == ("Hips",)           # the folded static root: zero offset, identity rotation
    assert all(j >= 0 for j in rig.joint)      # every bone is a joint of its own


def test_in_the_t_pose_every_bone_rotation_is_identity_and_the_arms_point_sideways(humanoid):
    rig = vb.character_rig(humanoid, rt.deepmimic_map())
    offsets = np.array(humanoid.offsets)
    tpose_local = kinematics.local_rotations(rig.swing, humanoid.parents)
    g_rot, g_pos = kinematics.forward(tpose_local, offsets, humanoid.parents, humanoid.levels)
    _, _, pos, rot = vb.pose_to_bones(rig, g_rot, g_pos, np.zeros(3), 0.0)
    assert_same_rotation(rot, quat.identity((len(rig.bones),)), atol=1e-9)
    # Unity: the left arm along -X, the right along +X, the legs straight down
    pos_u, _ = vb.to_unity(pos, rot)
    lower = pos_u[rig.bones.index("LeftLowerArm")]
    assert lower[0] < -0.2
    assert abs(lower[1]) < 1e-9
    assert pos_u[rig.bones.index("RightLowerArm")][0] > 0.2
    foot = pos_u[rig.bones.index("LeftFoot")]
    assert foot[1] < -0.3
    assert abs(foot[0]) < 1e-9


def test_the_rest_pose_arms_hang_down_from_the_t_pose(humanoid):
    """wipnav's characters stand with the arms hanging: the upper arm's VMC rotation turns the
    T-pose's sideways arm (+X in wipnav for the left) down to -Y."""
    rig = vb.character_rig(humanoid, rt.deepmimic_map())
    g_rot, g_pos = kinematics.forward(quat.identity((len(humanoid),)), np.array(humanoid.offsets),
                                      humanoid.parents, humanoid.levels)
    _, _, _, rot = vb.pose_to_bones(rig, g_rot, g_pos, np.zeros(3), 0.0)
    arm = rot[rig.bones.index("LeftUpperArm")]
    np.testing.assert_allclose(quat.rotate(arm, [1.0, 0.0, 0.0]), [0.0, -1.0, 0.0], atol=1e-9)
    assert_same_rotation(rot[rig.bones.index("LeftUpperLeg")], quat.identity(), atol=1e-9)


def test_fk_of_the_bones_on_the_characters_skeleton_gives_its_pose_back(humanoid, rng):
    rig = vb.character_rig(humanoid, rt.deepmimic_map())
    for _ in range(20):
        local = quat.from_rotvec(rng.normal(scale=0.6, size=(len(humanoid), 3)))
        offsets = np.array(humanoid.offsets)
        offsets[0] = rng.normal(size=3) * [5.0, 0.1, 5.0] + [0.0, 0.9, 0.0]
        g_rot, g_pos = kinematics.forward(local, offsets, humanoid.parents, humanoid.levels)
        ground, heading = offsets[0] * [1.0, 0.0, 1.0], float(rng.uniform(-np.pi, np.pi))
        rp, rq, pos, rot = vb.pose_to_bones(rig, g_rot, g_pos, ground, heading)
        # through Unity's axes at OSC's 32-bit floats, and back
        (rp_u, rq_u), (p_u, q_u) = vb.to_unity(rp, rq), vb.to_unity(pos, rot)
        f32 = [a.astype(np.float32).astype(float) for a in (rp_u, rq_u, p_u, q_u)]
        (rp2, rq2), (p2, q2) = vb.from_unity(f32[0], f32[1]), vb.from_unity(f32[2], f32[3])
        r_back, p_back = vb.bones_to_pose(rig, humanoid, rp2, rq2, p2, q2)
        np.testing.assert_allclose(p_back, g_pos, atol=2e-6)
        assert_same_rotation(r_back, g_rot, atol=1e-5)
