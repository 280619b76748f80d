"""Fitting the body to the skeleton, the bone matrices, CPU skinning, grounding and the measures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from game.body import fitted_body, rig_for_skeleton
from game.body.quality import SkinProbe, _cut, skin_metrics
from game.body.skinning import GROUND_BAND, bone_matrices, ground_feet, skin, skin_dq
from game.character import default_character
from game.motion import kinematics, quat


@pytest.fixture(scope="module")
def character():
    return default_character()


@pytest.fixture(scope="module")
def body(character):
    return fitted_body(character)


def posed(character, rng, spread: float = 0.6):
    """World rotations and positions of a random pose of a character's skeleton (and its end
    sites); the joints its joint map leaves unsolved keep their rest rotation, as the retargeting
    leaves them."""
    sk = character.skeleton
    local = quat.from_rotvec(rng.normal(0.0, spread, (len(sk), 3)))
    solved = {s.joint for s in character.joint_map.segments}
    local[[j for j, name in enumerate(sk.names) if name not in solved]] = quat.identity(())
    local[0] = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), rng.uniform(-3, 3))
    offsets = np.array(sk.offsets)
    offsets[0] = [rng.uniform(-2, 2), 0.9, rng.uniform(-2, 2)]
    rot, pos = kinematics.forward(local, offsets, sk.parents, sk.levels)
    ends = pos[sk.end_parents] + quat.rotate(rot[sk.end_parents], sk.end_offsets)
    return rot, pos, np.concatenate([pos, ends])


def test_every_mapped_bone_lands_on_its_joint_pointing_along_its_bone(character, body, rng):
    sk = character.skeleton
    for _ in range(5):
        rot, pos, points = posed(character, rng)
        m = bone_matrices(body, rot, pos)
        for i in body.order:
            head = m[i, :, :3] @ body.head[i] + m[i, :, 3]
            name = body.bone_names[i]
            if name == "neck_01":          # by design: the mesh's own neck base, above the skeleton's
                up = quat.rotate(rot[sk.index("chest")], [0.0, 1.0, 0.0])
                assert np.dot(head - pos[body.joint[i]], up) == pytest.approx(body.neck_offset, abs=0.03)
                continue
            np.testing.assert_allclose(head, pos[body.joint[i]], atol=1e-9, err_msg=name)
            tail = m[i, :, :3] @ body.tail[i] + m[i, :, 3]
            if np.linalg.norm(body.tail[i] - body.head[i]) > 1e-6 and not name.startswith("foot"):
                # the segment's far end is the skeleton's child joint (or the wrist end site)
                d = tail - head
                child = [p for p in range(len(points)) if np.linalg.norm(points[p] - tail) < 1e-6]
                assert child, f"{name}'s tail is on no joint of the skeleton"
                assert np.linalg.norm(d) == pytest.approx(np.linalg.norm(points[child[0]] - head), abs=1e-9)


def test_twist_is_the_pose_joints_frame_and_followers_share_their_bone(character, body, rng):
    rot, pos, _ = posed(character, rng)
    m = bone_matrices(body, rot, pos)
    names = body.bone_names
    for i in body.order:
        expected = quat.to_matrix(quat.mul(rot[body.joint[i]], body.align[i]))
        np.testing.assert_allclose(m[i, :, :3], expected, atol=1e-12)
    np.testing.assert_array_equal(m[names.index("index_02_l")], m[names.index("lowerarm_l")])
    np.testing.assert_array_equal(m[names.index("ball_r")], m[names.index("foot_r")])
    np.testing.assert_array_equal(m[names.index("spine_01")], m[names.index("pelvis")])
    np.testing.assert_array_equal(m[names.index("clavicle_l")], m[names.index("spine_03")])
    np.testing.assert_array_equal(m[names.index("head")], m[names.index("neck_01")])


def test_fit_stretches_the_limbs_to_the_skeleton_and_keeps_a_neck(character, body):
    sk = character.skeleton
    rest = sk.rest_positions()
    names = body.bone_names
    thigh, calf = names.index("thigh_l"), names.index("calf_l")
    assert np.linalg.norm(body.head[calf] - body.head[thigh]) == pytest.approx(
        np.linalg.norm(rest[sk.index("left_knee")] - rest[sk.index("left_hip")]), abs=1e-9)
    assert 1.0 < body.scale < 1.05                      # the DeepMimic legs are 2% longer than MakeHuman's
    assert 0.07 < body.neck_offset < 0.13
    # the fitted mesh is a person's shape: 1.7-1.8 m from its soles to the crown once the legs are straight
    assert 1.6 < float(np.ptp(body.positions[:, 1])) < 1.8
    # clothing and soles: every colour used, both soles marked at the bottom of the shoes
    from game.body.fit import colours

    assert set(colours(body.clothing).tolist()) == {0, 1, 2, 3, 4}      # shirt, trousers, shoes, skin, hair
    for side in (0, 1):
        sole = body.positions[body.sole == side]
        assert len(sole) > 20
        assert sole[:, 0].mean() * (1 if side == 0 else -1) > 0.05     # left sole toward +X


def test_skin_is_linear_blend_of_the_bones_matrices(rng):
    rest = rng.normal(size=(5, 3))
    normals = rng.normal(size=(5, 3))
    joints = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 1, 2, 0], [2, 0, 0, 0], [1, 2, 0, 0]])
    weights = np.array([[0.5, 0.5, 0, 0], [1, 0, 0, 0], [0.2, 0.3, 0.5, 0], [1, 0, 0, 0], [0.9, 0.1, 0, 0]])
    m = np.concatenate([quat.to_matrix(quat.from_rotvec(rng.normal(size=(3, 3)))), rng.normal(size=(3, 3, 1))], axis=2)
    out, n = skin(rest, joints, weights, m, normals)
    for v in range(5):
        blend = sum(weights[v, k] * m[joints[v, k]] for k in range(4))
        np.testing.assert_allclose(out[v], blend[:, :3] @ rest[v] + blend[:, 3], atol=1e-12)
        nv = blend[:, :3] @ normals[v]
        np.testing.assert_allclose(n[v], nv / np.linalg.norm(nv), atol=1e-12)
    # frames stack: (F, B, 3, 4) in, (F, V, 3) out
    assert skin(rest, joints, weights, np.stack([m, m]))[1].shape == (5, 3)
    # one bone per vertex: dual quaternions agree with linear blending
    single = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [2, 0, 0, 0]])
    one = np.array([[1.0, 0, 0, 0]] * 3)
    np.testing.assert_allclose(skin_dq(rest[:3], single, one, m), skin(rest[:3], single, one, m), atol=1e-12)


def test_dual_quaternions_keep_a_twisted_limbs_girth_where_lbs_collapses(rng):
    # a ring of radius 1 round the x axis, its vertices half on a bone twisted by 170 degrees
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.stack([np.zeros(16), np.cos(a), np.sin(a)], axis=1)
    twist = quat.to_matrix(quat.from_axis_angle(np.array([1.0, 0, 0]), np.radians(170)))
    m = np.stack([np.c_[np.eye(3), np.zeros(3)], np.c_[twist, np.zeros(3)]])
    joints = np.tile([0, 1, 0, 0], (16, 1))
    weights = np.tile([0.5, 0.5, 0, 0], (16, 1))
    r_lbs = np.linalg.norm(skin(ring, joints, weights, m)[:, 1:], axis=1)
    r_dq = np.linalg.norm(skin_dq(ring, joints, weights, m)[:, 1:], axis=1)
    assert r_lbs.max() < 0.1                        # the candy wrapper
    np.testing.assert_allclose(r_dq, 1.0, atol=1e-9)


def test_section_of_a_cylinder_is_its_disc_and_tilted_an_ellipse():
    import trimesh

    tube = trimesh.creation.cylinder(radius=0.05, height=0.5, sections=64)
    v = np.asarray(tube.vertices)[None]
    tris = np.asarray(tube.faces)
    disc = _cut(v, tris, np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]))
    polygon = 0.5 * 64 * 0.05 ** 2 * np.sin(2 * np.pi / 64)
    assert disc[0] == pytest.approx(polygon, rel=1e-9)
    tilt = np.radians(40)
    ellipse = _cut(v, tris, np.zeros((1, 3)), np.array([[np.sin(tilt), 0.0, np.cos(tilt)]]))
    assert ellipse[0] == pytest.approx(polygon / np.cos(tilt), rel=1e-3)


def test_a_planted_tilted_foot_is_put_on_the_floor_and_a_swinging_one_left_alone(character, body):
    sk = character.skeleton
    local = quat.identity((len(sk),))
    for j, pitch in (("left_ankle", 12.0), ("right_ankle", -12.0)):   # heel down / toes down
        local[sk.index(j)] = quat.from_axis_angle(np.array([1.0, 0, 0]), np.radians(pitch))
    offsets = np.array(sk.offsets)
    offsets[0] = [0.0, 0.8865, 0.0]                   # the ankles at their sole height
    rot, pos = kinematics.forward(local, offsets, sk.parents, sk.levels)
    lo, hi = GROUND_BAND
    for planted in ([True, True], [False, False]):
        m = bone_matrices(body, rot, pos, np.array(planted))
        v = skin(body.positions.astype(float), body.joints, body.weights, m)
        for side, _foot in enumerate(body.feet):
            low = v[body.sole == side, 1].min()
            if planted[side]:
                assert lo - 1e-3 <= low <= hi + 1e-3
            else:
                assert low < -0.005           # tilted 12 degrees about the ankle: an end through the floor
    # a planted foot hovering 2 cm up pivots on its toes to the floor
    offsets[0, 1] += 0.02
    local[:] = quat.identity((len(sk),))
    rot, pos = kinematics.forward(local, offsets, sk.parents, sk.levels)
    m = bone_matrices(body, rot, pos, np.array([True, False]))
    v = skin(body.positions.astype(float), body.joints, body.weights, m)
    assert lo - 1e-3 <= v[body.sole == 0, 1].min() <= hi + 1e-3
    assert v[body.sole == 1, 1].min() > 0.015
    m0 = np.zeros((1, len(body.bone_names), 3, 4))
    ground_feet(body, m0, np.zeros((1, 2), dtype=bool))         # nothing planted: nothing changes
    assert not m0.any()


@pytest.mark.slow
def test_skin_measures_of_a_walk_meet_the_targets():
    from game.scenario import load_scenario, run_scenario

    result = run_scenario(load_scenario("walk_into_wall"), skin=True)
    s = result.metrics["skin"]
    assert s["joint_error_cm_p95"] <= 2.0
    assert 0.0 <= s["planted_sole_cm_min"] <= s["planted_sole_cm_max"] <= 1.0
    assert s["section_ratio_min"] >= 0.7
    assert s["section_ratio_rigid_min"] <= s["section_ratio_min"]
    # the measures can fail: a body with the thighs 5 cm short misses the knees
    body = fitted_body(default_character())
    short = dataclasses.replace(body, head=body.head.copy())
    for side in ("calf_l", "calf_r"):
        i = body.bone_names.index(side)
        short.head[i] += [0.0, 0.05, 0.0]
    worse = skin_metrics(result.trace, short)
    assert worse["joint_error_cm_p95"] > 2.0


@pytest.mark.slow
def test_the_demos_running_soles_are_on_the_floor_where_planted():
    """The demo runs: a running landing just after a step-sync restart was counted planted while
    the pose shown still came down (1.48 cm at the mesh) before the splice judged its plants on
    the pose shown (sp.shown_plants)."""
    from game.scenario import load_scenario, run_scenario

    s = run_scenario(load_scenario("demo"), skin=True).metrics["skin"]
    assert 0.0 <= s["planted_sole_cm_min"] <= s["planted_sole_cm_max"] <= 1.0


def test_a_skeleton_without_a_known_joint_map_has_no_body(chain):
    assert rig_for_skeleton(chain, [0.05, 0.05]).joint_map is None
    assert fitted_body(rig_for_skeleton(chain, [0.05, 0.05])) is None


def test_probe_skins_only_a_few_hundred_vertices(body, character):
    probe = SkinProbe(body, tuple(character.feet))
    assert len(probe.vertices) < 0.5 * len(body.positions)


@pytest.mark.realdata
def test_the_body_fits_the_bandai_skeleton_too(rng):
    from game.character import bandai_character
    from tests.conftest import shared

    take = shared("mocap", "bandai", "dataset-2", "dataset-2_walk_normal_001.bvh")
    character = bandai_character([take])
    body = fitted_body(character)
    assert body is not None
    rot, pos, _ = posed(character, rng, spread=0.3)
    m = bone_matrices(body, rot, pos)
    for i in body.order:
        if body.bone_names[i] != "neck_01":
            np.testing.assert_allclose(m[i, :, :3] @ body.head[i] + m[i, :, 3], pos[body.joint[i]], atol=1e-9)
    assert 0.0 < body.neck_offset < 0.1                   # its neck joint sits nearer a person's
