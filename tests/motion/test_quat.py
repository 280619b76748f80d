"""Quaternion maths: hand-worked values, properties, batched equals looped."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from game.motion import quat
from tests.conftest import assert_same_rotation, random_quats

finite = st.floats(-10, 10, allow_nan=False)
quats = arrays(float, 4, elements=st.floats(-1, 1, allow_nan=False)).filter(
    lambda q: np.linalg.norm(q) > 0.1).map(lambda q: q / np.linalg.norm(q))


def test_rotate_90_about_y_takes_plus_z_to_plus_x():
    q = quat.from_axis_angle([0, 1, 0], np.pi / 2)
    assert_allclose(quat.rotate(q, [0, 0, 1]), [1, 0, 0], atol=1e-12)


def test_mul_composes_right_to_left():
    qa = quat.from_axis_angle([0, 0, 1], np.pi / 2)   # z 90
    qb = quat.from_axis_angle([1, 0, 0], np.pi / 2)   # x 90
    v = np.array([0.0, 1.0, 0.0])
    # b first (y -> z), then a (z stays z)
    assert_allclose(quat.rotate(quat.mul(qa, qb), v), quat.rotate(qa, quat.rotate(qb, v)), atol=1e-12)
    assert_allclose(quat.rotate(quat.mul(qa, qb), v), [0, 0, 1], atol=1e-12)


def test_inverse_undoes(rng):
    q = random_quats(rng, (50,))
    assert_same_rotation(quat.mul(q, quat.inv(q)), quat.identity((50,)))


def test_matrix_matches_scipy(rng):
    q = random_quats(rng, (100,))
    ref = Rotation.from_quat(quat.to_xyzw(q)).as_matrix()
    assert_allclose(quat.to_matrix(q), ref, atol=1e-12)
    assert_same_rotation(quat.from_matrix(ref), q, atol=1e-9)


def test_from_matrix_handles_180_degree_rotations():
    for axis in np.eye(3):
        q = quat.from_axis_angle(axis, np.pi)
        assert_same_rotation(quat.from_matrix(quat.to_matrix(q)), q, atol=1e-9)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
def test_euler_matches_scipy_intrinsic(order, rng):
    e = rng.uniform(-np.pi, np.pi, size=(200, 3))
    ref = Rotation.from_euler(order.upper(), e).as_quat()   # upper case = intrinsic in scipy
    assert_same_rotation(quat.from_euler(e, order), quat.from_xyzw(ref), atol=1e-10)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
def test_euler_round_trip_all_orders(order, rng):
    q = random_quats(rng, (500,))
    assert_same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, atol=1e-7)


@pytest.mark.parametrize("order", quat.EULER_ORDERS)
def test_euler_round_trip_at_gimbal_lock(order):
    e = np.array([[0.3, np.pi / 2, -0.7], [1.1, -np.pi / 2, 0.2]])
    q = quat.from_euler(e, order)
    assert_same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, atol=1e-6)


def test_bvh_zxy_is_rz_rx_ry_on_column_vectors():
    e = np.radians([30.0, 45.0, 60.0])
    rz = quat.to_matrix(quat.from_axis_angle([0, 0, 1], e[0]))
    rx = quat.to_matrix(quat.from_axis_angle([1, 0, 0], e[1]))
    ry = quat.to_matrix(quat.from_axis_angle([0, 1, 0], e[2]))
    assert_allclose(quat.to_matrix(quat.from_euler(e, "zxy")), rz @ rx @ ry, atol=1e-12)


def test_unknown_euler_order_is_rejected():
    with pytest.raises(ValueError, match="Euler order"):
        quat.from_euler(np.zeros(3), "xxy")


def test_slerp_halfway_is_half_angle():
    a = quat.identity()
    b = quat.from_axis_angle([0, 1, 0], 1.0)
    assert_same_rotation(quat.slerp(a, b, 0.5), quat.from_axis_angle([0, 1, 0], 0.5), atol=1e-12)


def test_slerp_takes_shorter_arc():
    a = quat.from_axis_angle([0, 1, 0], 0.1)
    b = -quat.from_axis_angle([0, 1, 0], 0.3)   # same rotation as +, other hemisphere
    assert_same_rotation(quat.slerp(a, b, 0.5), quat.from_axis_angle([0, 1, 0], 0.2), atol=1e-12)


def test_slerp_matches_scipy(rng):
    from scipy.spatial.transform import Slerp

    a, b = random_quats(rng, (2,))
    t = np.linspace(0, 1, 11)
    ref = Slerp([0, 1], Rotation.from_quat(quat.to_xyzw(np.stack([a, b]))))(t).as_quat()
    assert_same_rotation(quat.slerp(a, b, t), quat.from_xyzw(ref), atol=1e-9)


def test_slerp_of_equal_rotations_is_stable():
    a = quat.from_axis_angle([1, 0, 0], 0.4)
    out = quat.slerp(a, a, 0.3)
    assert np.all(np.isfinite(out))
    assert_same_rotation(out, a)


def test_nlerp_and_blend_align_hemispheres():
    a = quat.from_axis_angle([0, 0, 1], 0.2)
    b = -quat.from_axis_angle([0, 0, 1], 0.4)
    assert_same_rotation(quat.nlerp(a, b, 0.5), quat.from_axis_angle([0, 0, 1], 0.3), atol=1e-3)
    out = quat.blend(np.stack([a, b]), np.array([0.5, 0.5]))
    assert_same_rotation(out, quat.from_axis_angle([0, 0, 1], 0.3), atol=1e-3)


def test_blend_with_one_hot_weights_returns_that_example(rng):
    q = random_quats(rng, (5, 7))                 # 5 examples, 7 joints
    w = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    assert_same_rotation(quat.blend(q, w), q[2])


def test_blend_over_other_axis(rng):
    q = random_quats(rng, (7, 3))                 # 7 joints, 3 examples
    w = np.array([0.2, 0.5, 0.3])
    assert_allclose(quat.blend(q, w, axis=1), quat.blend(np.swapaxes(q, 0, 1), w), atol=1e-12)


def test_rotvec_round_trip_and_small_angles(rng):
    r = rng.normal(size=(100, 3))
    r = r / np.linalg.norm(r, axis=-1, keepdims=True) * rng.uniform(0, np.pi - 1e-3, size=(100, 1))
    assert_allclose(quat.to_rotvec(quat.from_rotvec(r)), r, atol=1e-9)
    tiny = np.array([1e-9, -2e-9, 0.0])
    assert_allclose(quat.to_rotvec(quat.from_rotvec(tiny)), tiny, atol=1e-15)
    ref = Rotation.from_rotvec(r).as_quat()
    assert_same_rotation(quat.from_rotvec(r), quat.from_xyzw(ref), atol=1e-12)


def test_between_maps_u_onto_v_including_opposite(rng):
    u = rng.normal(size=(50, 3))
    v = rng.normal(size=(50, 3))
    v[0] = -u[0]
    q = quat.between(u, v)
    got = quat.rotate(q, u / np.linalg.norm(u, axis=-1, keepdims=True))
    assert_allclose(got, v / np.linalg.norm(v, axis=-1, keepdims=True), atol=1e-9)


def test_yaw_convention_plus_z_is_zero_plus_x_is_plus_half_pi():
    assert_allclose(quat.yaw(quat.identity()), 0.0)
    assert_allclose(quat.yaw(quat.from_yaw(np.pi / 2)), np.pi / 2)
    assert_allclose(quat.rotate(quat.from_yaw(np.pi / 2), [0, 0, 1]), [1, 0, 0], atol=1e-12)


def test_swing_twist_recomposes(rng):
    q = random_quats(rng, (30,))
    axis = np.array([0.0, 1.0, 0.0])
    swing, twist = quat.swing_twist(q, axis)
    assert_same_rotation(quat.mul(swing, twist), q, atol=1e-9)
    # twist is about the axis only; swing moves the axis exactly as q does
    assert_allclose(twist[:, [1, 3]], 0.0, atol=1e-12)
    assert_allclose(quat.rotate(swing, axis), quat.rotate(q, axis), atol=1e-9)


def test_normalize_zero_is_identity():
    assert_allclose(quat.normalize(np.zeros(4)), [1, 0, 0, 0])


def test_batched_equals_looped(rng):
    a = random_quats(rng, (4, 6))
    b = random_quats(rng, (4, 6))
    v = rng.normal(size=(4, 6, 3))
    batched = quat.rotate(quat.mul(a, b), v)
    looped = np.array([[quat.rotate(quat.mul(a[i, j], b[i, j]), v[i, j]) for j in range(6)]
                       for i in range(4)])
    assert_allclose(batched, looped, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(q=quats, v=arrays(float, 3, elements=finite))
def test_rotation_preserves_length(q, v):
    assert np.isclose(np.linalg.norm(quat.rotate(q, v)), np.linalg.norm(v), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(q=quats, order=st.sampled_from(quat.EULER_ORDERS))
def test_euler_round_trip_property(q, order):
    assert_same_rotation(quat.from_euler(quat.to_euler(q, order), order), q, atol=1e-6)


def test_slerp_floats_is_slerp_of_two_quaternions(rng):
    for _ in range(200):
        a, b = quat.normalize(rng.normal(size=4)), quat.normalize(rng.normal(size=4))
        t = float(rng.uniform(0, 1))
        assert quat.slerp_floats(a.tolist(), b.tolist(), t) == quat.slerp(a, b, t).tolist()
        assert quat.slerp_floats(a.tolist(), a.tolist(), t) == quat.slerp(a, a, t).tolist()
