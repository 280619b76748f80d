"""Retargeting the 15-joint sensor skeleton onto a character (paper §3.1, SPEC §3.2)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game.motion import kinematics, quat
from game.motion import retarget as rt
from game.sensor.frame import INDEX as S
from game.sensor.frame import NUM_JOINTS
from tests.conftest import assert_same_rotation

# character point that each sensor joint corresponds to on the stand-in humanoid
CORRESPOND = {"head": "end:neck", "neck": "neck", "torso": "chest",
              "left_shoulder": "left_shoulder", "right_shoulder": "right_shoulder",
              "left_elbow": "left_elbow", "right_elbow": "right_elbow",
              "left_hand": "end:left_elbow", "right_hand": "end:right_elbow",
              "left_hip": "left_hip", "right_hip": "right_hip", "left_knee": "left_knee",
              "right_knee": "right_knee", "left_foot": "left_ankle", "right_foot": "right_ankle"}


def points(sk, g_rot, g_pos):
    """Character positions of the 15 corresponding points (15, 3)."""
    out = np.zeros((NUM_JOINTS, 3))
    for name, target in CORRESPOND.items():
        if target.startswith("end:"):
            j = sk.index(target[4:])
            e = int(np.flatnonzero(sk.end_parents == j)[0])
            out[S[name]] = g_pos[j] + quat.rotate(g_rot[j], sk.end_offsets[e])
        else:
            out[S[name]] = g_pos[sk.index(target)]
    return out


def random_pose(sk, rng, scale=0.5):
    """Plausible random local rotations: ball joints anywhere within `scale` rad, knees and
    elbows as hinges about +X (knees flex back, elbows forward)."""
    rot = quat.from_rotvec(rng.normal(scale=scale, size=(len(sk), 3)))
    for side in ("left", "right"):
        rot[sk.index(f"{side}_knee")] = quat.from_axis_angle([1, 0, 0], rng.uniform(0.0, 1.8))
        rot[sk.index(f"{side}_elbow")] = quat.from_axis_angle([1, 0, 0], -rng.uniform(0.0, 1.8))
    return rot


def to_sensor(P_char, R, at=(0.0, -0.8, 2.6)):
    """Character-space points -> the sensor frame (inverse of P @ R.T), standing in front of it."""
    return P_char @ R + np.asarray(at)


@pytest.fixture
def plan(humanoid):
    return rt.compile_plan(humanoid, rt.deepmimic_map())


def test_rest_pose_of_the_user_gives_identity_locals(plan, humanoid):
    R = rt.sensor_to_world()
    P = points(humanoid, quat.identity((len(humanoid),)), humanoid.rest_positions()) @ R.T @ R
    g = rt.solve_from_positions(plan, P)
    assert_same_rotation(rt.locals_from_segments(plan, g), quat.identity((len(humanoid),)), atol=1e-9)


def test_user_facing_the_sensor_maps_to_character_facing_plus_z():
    R = rt.sensor_to_world()
    # the user's right hand is at +X in the sensor frame; the character's right is -X
    assert_allclose(np.array([1.0, 0.0, 0.0]) @ R.T, [-1.0, 0.0, 0.0])
    # the user faces the sensor, i.e. -Z in the sensor frame: the character faces +Z
    assert_allclose(np.array([0.0, 0.0, -1.0]) @ R.T, [0.0, 0.0, 1.0])
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.isclose(np.linalg.det(rt.sensor_to_world(mirror=True)), -1.0)


def test_positions_round_trip_through_retarget_and_fk(plan, humanoid, rng):
    """A pose of the character itself, seen by the sensor, is reproduced joint for joint."""
    sk = humanoid
    for _ in range(50):
        rot = random_pose(sk, rng)
        g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
        P = points(sk, g_rot, g_pos)
        g = rt.solve_from_positions(plan, P)
        local = rt.locals_from_segments(plan, g)
        g_rot2, g_pos2 = kinematics.forward(local, sk.offsets, sk.parents, sk.levels)
        P2 = points(sk, g_rot2, g_pos2)
        assert_allclose(P2, P, atol=1e-6)


def test_bent_knee_is_a_pure_hinge(plan, humanoid):
    sk = humanoid
    rot = quat.identity((len(sk),))
    rot[sk.index("left_knee")] = quat.from_axis_angle([1, 0, 0], 1.0)
    g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
    local = rt.locals_from_segments(plan, rt.solve_from_positions(plan, points(sk, g_rot, g_pos)))
    assert_same_rotation(local[sk.index("left_knee")], rot[sk.index("left_knee")], atol=1e-9)
    assert_same_rotation(local[sk.index("left_hip")], quat.identity(), atol=1e-9)


def test_feet_stay_level_and_follow_the_knee_heading(plan, humanoid):
    sk = humanoid
    rot = quat.identity((len(sk),))
    rot[0] = quat.from_yaw(0.5)
    rot[sk.index("right_knee")] = quat.from_axis_angle([1, 0, 0], 0.8)
    g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
    g = rt.solve_from_positions(plan, points(sk, g_rot, g_pos))
    local = rt.locals_from_segments(plan, g)
    g_rot2, _ = kinematics.forward(local, sk.offsets, sk.parents, sk.levels)
    for side in ("left", "right"):
        foot = g_rot2[sk.index(f"{side}_ankle")]
        assert_allclose(quat.rotate(foot, [0, 1, 0]), [0, 1, 0], atol=1e-9)     # level
        assert np.isclose(quat.yaw(foot), 0.5, atol=1e-6)                        # heading


def test_orientation_input_with_calibration_reproduces_the_pose(plan, humanoid, rng):
    """Eq. (1) path: NiTE-like global orientations (identity in the T-pose) give the same pose."""
    sk = humanoid
    R = rt.sensor_to_world()
    C = rt.calibration_from_reference(plan, rt.reference_tpose(), R)
    rot = random_pose(sk, rng, scale=0.3)
    g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
    P = points(sk, g_rot, g_pos)
    g_seg = rt.solve_from_positions(plan, P)
    # what a sensor would report: Q (sensor frame) with R Q R^-1 C = g
    Q_world = np.tile(quat.identity(), (NUM_JOINTS, 1))
    has = plan.orient_joint >= 0
    Q_world[plan.orient_joint[has]] = quat.mul(g_seg[has], quat.conj(C[has]))
    Q_sensor = quat.from_matrix(R.T @ quat.to_matrix(Q_world) @ R)
    g2 = rt.solve_from_orientations(plan, rt.orientations_to_world(Q_sensor, R), C, P)
    assert_same_rotation(g2, g_seg, atol=1e-7)


def test_tpose_with_identity_orientations_puts_arms_out(plan, humanoid):
    sk = humanoid
    R = rt.sensor_to_world()
    C = rt.calibration_from_reference(plan, rt.reference_tpose(), R)
    P = rt.reference_tpose() @ R.T
    Q = np.tile(quat.identity(), (NUM_JOINTS, 1))
    g = rt.solve_from_orientations(plan, rt.orientations_to_world(Q, R), C, P)
    local = rt.locals_from_segments(plan, g)
    g_rot, g_pos = kinematics.forward(local, sk.offsets, sk.parents, sk.levels)
    hand = points(sk, g_rot, g_pos)
    # hands level with the shoulders, the left one out toward +X
    assert np.isclose(hand[S["left_hand"], 1], g_pos[sk.index("left_shoulder"), 1], atol=1e-6)
    assert hand[S["left_hand"], 0] > g_pos[sk.index("left_shoulder"), 0] + 0.4


def test_eq2_ratio_is_character_over_user_unsquared():
    P0, Pl, Pr = np.zeros(3), np.array([0.1, -0.9, 0.0]), np.array([-0.1, -0.9, 0.0])
    user = 2 * np.hypot(0.1, 0.9)
    assert np.isclose(rt.eq2_leg_ratio(1.6, P0, Pl, Pr), 1.6 / user)


def test_eq3_moves_character_with_the_user_scaled():
    R = rt.sensor_to_world()
    p0 = np.array([0.0, 0.9, 0.0])
    # the user steps 0.2 m toward the sensor (-Z sensor): the character steps forward (+Z)
    p = rt.eq3_root_position(p0, 0.5, R, np.array([0.0, 0.0, 2.5]), np.array([0.0, 0.0, 2.3]))
    assert_allclose(p, [0.0, 0.9, 0.1])


def test_robust_ratio_ignores_lifted_legs():
    P0 = np.zeros((10, 3))
    Pl = np.tile([0.1, -0.9, 0.0], (10, 1))
    Pr = Pl * [-1, 1, 1]
    Pl[::3, 1] = -0.5   # a bent, lifted left leg in some frames
    r = rt.robust_leg_ratio(1.6, P0, Pl, Pr)
    assert np.isclose(r, 1.6 / (2 * np.hypot(0.1, 0.9)))


def test_ground_offset_never_sinks_and_does_not_float():
    off = rt.ground_offset_update(0.0, -0.03, 1 / 30, 0.5)
    assert np.isclose(off, 0.03)                     # lifted at once
    off = 0.0
    for _ in range(90):                              # 3 s floating 5 cm up
        off = rt.ground_offset_update(off, 0.05, 1 / 30, 0.5)
    assert np.isclose(0.05 + off, 0.0, atol=1e-3)
    one = rt.ground_offset_update(0.0, 0.05, 1 / 30, 0.5)
    assert 0.05 + one > 0.045                        # a short flight keeps most of its height


def test_mirror_swaps_sides():
    P = rt.reference_tpose()
    P[S["right_hand"], 1] += 0.5                     # the user raises the right hand
    R = rt.sensor_to_world(mirror=True)
    Pc = rt.mirror_labels(P) @ R.T
    assert Pc[S["left_hand"], 1] > Pc[S["right_hand"], 1]     # the mirror image raises its left
    assert Pc[S["left_hand"], 0] > 0                           # and it is on its left (+X)


def test_one_euro_smooths_jitter_and_follows_motion(rng):
    dt = 1 / 30
    x = np.zeros((1, 3))
    dx = np.zeros((1, 3))
    out = []
    for _ in range(300):
        x, dx = rt.one_euro(rng.normal(scale=0.01, size=(1, 3)), x, dx, dt, 2.0, 0.8)
        out.append(x[0, 0])
    assert np.std(out[30:]) < 0.5 * 0.01
    x = np.zeros((1, 3))
    dx = np.zeros((1, 3))
    for i in range(60):                               # a 1 m/s ramp: the lag stays small
        x, dx = rt.one_euro(np.array([[i * dt, 0.0, 0.0]]), x, dx, dt, 2.0, 0.8)
    assert (59 * dt - x[0, 0]) < 0.05


def test_retarget_frame_keeps_last_good_rotation_for_untrusted_joints(plan, humanoid, rng):
    sk = humanoid
    R = rt.sensor_to_world()
    settings = rt.RetargetSettings(filter=False)
    state = rt.RetargetState()
    rot = random_pose(sk, rng, scale=0.3)
    g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
    P = to_sensor(points(sk, g_rot, g_pos), R)
    conf = np.ones(NUM_JOINTS)
    out1, state = rt.retarget_frame(plan, settings, state, P, conf, None, 1 / 30)
    # the left arm moves, but its elbow is not trusted any more
    rot2 = rot.copy()
    rot2[sk.index("left_shoulder")] = quat.from_axis_angle([0, 0, 1], 1.2)
    g_rot, g_pos = kinematics.forward(rot2, sk.offsets, sk.parents, sk.levels)
    P2 = to_sensor(points(sk, g_rot, g_pos), R)
    conf[S["left_elbow"]] = 0.0
    out2, state = rt.retarget_frame(plan, settings, state, P2, conf, None, 1 / 30)
    j = sk.index("left_shoulder")
    assert_same_rotation(out2.rotations[j], out1.rotations[j], atol=1e-9)
    assert not out2.segment_ok.all()


def test_retarget_frame_stands_on_the_ground_and_scales_to_the_user(plan, humanoid):
    sk = humanoid
    R = rt.sensor_to_world()
    settings = rt.RetargetSettings(filter=False)
    state = rt.RetargetState()
    # a user 1.2x the character's size, standing still in the rest pose
    g_rot, g_pos = kinematics.forward(quat.identity((len(sk),)), sk.offsets, sk.parents, sk.levels)
    P = to_sensor(1.2 * points(sk, g_rot, g_pos), R)
    for _ in range(40):
        out, state = rt.retarget_frame(plan, settings, state, P, np.ones(NUM_JOINTS), None, 1 / 30)
    assert state.calibrated
    assert np.isclose(out.ratio, 1 / 1.2, rtol=1e-6)
    soles = out.positions[plan.feet, 1] - plan.sole_height
    assert np.min(soles) > -1e-9
    assert np.min(soles) < 0.01
    assert abs(out.facing_yaw) < 1e-6


def test_eq1_local_is_the_parent_inverse_times_the_global():
    """Eq. (1): q^i = (q^j)^-1 · Q^i, hand-worked: parent turned 90° about +Y, child 90° about +X
    in the world; the child's local rotation is the world X turn seen from the parent's frame."""
    parent = quat.from_axis_angle([0, 1, 0], np.pi / 2)
    child_global = quat.mul(quat.from_axis_angle([1, 0, 0], np.pi / 2), parent)
    local = rt.eq1_local_from_global(parent, child_global)
    assert_same_rotation(quat.mul(parent, local), child_global, atol=1e-12)
    # the parent maps its +Z onto the world +X: the local turn is 90° about the parent's +Z
    assert_same_rotation(local, quat.from_axis_angle([0, 0, 1], np.pi / 2), atol=1e-12)


def test_retarget_frame_builds_output_and_state_like_their_constructors(plan, humanoid):
    """_finish_frames fills the frozen dataclasses' instance dicts: every field, nothing more,
    the same values as the constructors give, and still frozen."""
    import dataclasses

    P = rt.reference_tpose()
    state = rt.RetargetState()
    for _ in range(40):                   # through the calibration window and past it
        out, state = rt.retarget_frame(plan, rt.RetargetSettings(), state, P, np.ones(NUM_JOINTS), None, 1 / 30)
    assert state.calibrated
    for obj, cls in ((out, rt.RetargetOutput), (state, rt.RetargetState)):
        names = [f.name for f in dataclasses.fields(cls)]
        assert list(vars(obj)) == names
        ref = cls(**vars(obj))
        assert all(getattr(ref, n) is getattr(obj, n) for n in names)
        with pytest.raises(dataclasses.FrozenInstanceError):
            obj.ratio = 2.0


def test_kernel_settings_follow_each_settings_object():
    """_kernel_settings is found by the settings' identity: equal settings pack equal numbers,
    other settings their own, whatever was asked before."""
    from game.motion import kernels

    a, b = rt.RetargetSettings(), rt.RetargetSettings(confidence=0.9, pitch_deg=10.0)
    assert rt._kernel_settings(a) is rt._kernel_settings(a)
    assert np.array_equal(rt._kernel_settings(a), rt._kernel_settings(rt.RetargetSettings()))
    assert not np.array_equal(rt._kernel_settings(a), rt._kernel_settings(b))
    for i in range(40):                   # more settings than the memo keeps
        c = rt.RetargetSettings(filter_beta=0.1 * i)
        assert rt._kernel_settings(c)[2] == c.filter_beta
    R, r_quat = rt._world_basis(b.mirror, b.pitch_deg)
    ref = kernels.pack_settings(b.filter, b.filter_min_cutoff, b.filter_beta, b.confidence, R, r_quat)
    assert np.array_equal(rt._kernel_settings(b), ref)


@pytest.mark.parametrize("joint_map", [rt.deepmimic_map, rt.bandai_map])
def test_every_shipped_joint_map_solves_the_pelvis_from_the_hip_line(joint_map):
    """NiTE reports no pelvis orientation: its torso joint's turns with the chest, so a pelvis
    that took it twisted with every turn of the torso (the Bandai map did: steering a slalom by
    the torso then failed the walk gesture's twist check, 35-58 degrees, and walking stopped
    mid-course). The chest takes the torso's orientation, the neck the neck's."""
    by_kind = {seg.kind: seg for seg in joint_map().segments}
    assert by_kind["pelvis"].orientation is None
    assert by_kind["chest"].orientation == "torso"
    assert by_kind["head"].orientation == "neck"
