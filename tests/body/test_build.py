"""The body asset: its conversion from ../shared (reproducible), its format and its contents."""

from __future__ import annotations

import numpy as np
import pytest

from game.body.asset import ARRAYS, BodyAsset, load_body, save_body
from game.body.build import build_bodies, roll_frame, top_influences, triangulate
from game.errors import InputError
from tests.conftest import shared


@pytest.fixture(scope="module")
def shipped() -> BodyAsset:
    return load_body()


@pytest.mark.realdata
def test_rebuilding_from_shared_reproduces_the_shipped_bodies():
    source = shared("mesh", "makehuman-cc0")
    rebuilt = build_bodies(source)
    for name in ("default", "full"):
        ours, theirs = load_body(name), rebuilt[name]
        for key in ARRAYS:
            a, b = getattr(ours, key), getattr(theirs, key)
            if key == "bone_names":
                assert a == b
            else:
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"{name}: {key}")
        assert ours.meta == theirs.meta


def test_shipped_body_is_metres_standing_on_the_floor_facing_plus_z(shipped):
    p = shipped.positions
    assert abs(p[:, 1].min()) < 1e-3                             # decimation moves it by 0.1 mm
    assert 1.6 < p[:, 1].max() < 1.75                            # a person's height in metres
    # the left hand (bone hand_l) is toward +X; the toes (ball_l) ahead of the ankle (+Z)
    assert shipped.bone_heads[shipped.bone("hand_l"), 0] > 0.3
    assert shipped.bone_tails[shipped.bone("ball_l"), 2] > shipped.bone_heads[shipped.bone("foot_l"), 2] + 0.1
    assert shipped.bone_heads[shipped.bone("head"), 1] > shipped.bone_heads[shipped.bone("pelvis"), 1] + 0.5


def test_shipped_body_is_within_budget_closed_and_outward(shipped):
    import trimesh

    assert len(shipped.faces) <= 10000
    assert shipped.meta["triangles"] == len(shipped.faces)
    mesh = trimesh.Trimesh(shipped.positions, shipped.faces, process=False)
    assert mesh.is_watertight
    assert 0.045 < mesh.volume < 0.08                                  # m^3: outward faces, a body's volume
    n = np.linalg.norm(shipped.normals, axis=1)
    np.testing.assert_allclose(n, 1.0, atol=1e-5)
    # normals point out: away from the centre of the triangle fan they close
    assert np.mean(np.einsum("vi,vi->v", shipped.normals, mesh.vertex_normals)) > 0.95


def test_at_most_four_influences_renormalised_each_on_a_bone(shipped):
    assert shipped.joints.shape[1] == 4
    np.testing.assert_allclose(shipped.weights.sum(axis=1), 1.0, atol=1e-6)
    assert np.all(shipped.weights >= 0)
    assert shipped.joints.max() < len(shipped.bone_names)
    # weights sorted, largest first; unused slots are zero on bone 0
    assert np.all(np.diff(shipped.weights, axis=1) <= 1e-7)
    assert np.all(shipped.joints[shipped.weights == 0] == 0)


def test_rest_bone_frames_are_rotations_along_the_bones(shipped):
    f = shipped.bone_frames.astype(float)
    np.testing.assert_allclose(np.einsum("bji,bjk->bik", f, f), np.tile(np.eye(3), (len(f), 1, 1)), atol=1e-5)
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-5)
    along = shipped.bone_tails - shipped.bone_heads
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    np.testing.assert_allclose(f[:, :, 1], along, atol=1e-5)


def test_roll_frame_follows_blenders_convention():
    # a bone along +Y with no roll is the identity; a roll of 90 degrees turns x onto -z
    np.testing.assert_allclose(roll_frame(np.zeros(3), np.array([0.0, 1.0, 0.0]), 0.0), np.eye(3), atol=1e-12)
    f = roll_frame(np.zeros(3), np.array([0.0, 2.0, 0.0]), np.pi / 2)
    np.testing.assert_allclose(f[:, 0], [0.0, 0.0, -1.0], atol=1e-12)
    # a bone along +Z: the shortest turn from +Y carries z onto -y
    f = roll_frame(np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.0)
    np.testing.assert_allclose(f[:, 1], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(f[:, 2], [0.0, -1.0, 0.0], atol=1e-12)


def test_top_influences_keep_the_four_largest_and_renormalise():
    dense = np.array([[0.1, 0.2, 0.3, 0.05, 0.35], [0.0, 0.0, 1.0, 0.0, 0.0]])
    j, w = top_influences(dense)
    assert j[0].tolist() == [4, 2, 1, 0]
    np.testing.assert_allclose(w[0], np.array([0.35, 0.3, 0.2, 0.1]) / 0.95, rtol=1e-6)
    assert j[1].tolist() == [2, 0, 0, 0]
    assert w[1].tolist() == [1.0, 0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="no skinning weight"):
        top_influences(np.zeros((1, 5)))


def test_quads_split_into_two_triangles_and_triangles_stay_one():
    tris = triangulate(np.array([[0, 1, 2, 3], [4, 5, 6, 6]]))
    assert sorted(map(tuple, tris.tolist())) == [(0, 1, 2), (0, 2, 3), (4, 5, 6)]


def test_a_malformed_body_file_is_one_error_naming_it(tmp_path, shipped):
    bad = tmp_path / "bad.npz"
    np.savez(bad, positions=np.zeros((3, 3)))
    with pytest.raises(InputError, match="bad.npz: not a body file: missing"):
        load_body(bad)
    with pytest.raises(InputError, match="no such body file"):
        load_body(tmp_path / "nothing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="junk.npz: cannot read"):
        load_body(tmp_path / "junk.npz")
    # a round trip keeps every array
    path = save_body(shipped, tmp_path / "again.npz")
    again = load_body(path)
    np.testing.assert_array_equal(again.positions, shipped.positions)
    assert again.bone_names == shipped.bone_names
    assert again.meta == shipped.meta


def test_missing_source_is_one_error_naming_the_file(tmp_path):
    with pytest.raises(InputError, match="base.obj: missing"):
        build_bodies(tmp_path)
