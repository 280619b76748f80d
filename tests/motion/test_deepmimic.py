"""DeepMimic JSON clips: a hand-made character, bad input, and the shipped default clip set."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game import paths
from game.errors import ClipError
from game.motion import quat
from game.motion.bvh import load_bvh
from game.motion.clip import DEFAULT_CLIPS, default_clip_paths, default_skeleton
from game.motion.cycles import load_motion
from game.motion.deepmimic import load_deepmimic, read_character
from tests.conftest import shared

TINY_URDF = """<robot name="tiny">
  <link name="base"/>
  <link name="root"/>
  <joint name="root" type="fixed"><parent link="base"/><child link="root"/>
    <origin rpy="0 0 0" xyz="0 0 0"/></joint>
  <link name="hip"/>
  <joint name="hip" type="spherical"><parent link="root"/><child link="hip"/>
    <origin rpy="0 0 0" xyz="0 0 0.4"/></joint>
  <link name="knee"/>
  <joint name="knee" type="revolute"><parent link="hip"/><child link="knee"/>
    <origin rpy="0 0 0" xyz="0 -2 0"/><axis xyz="0 0 1"/></joint>
  <link name="ankle"><collision><origin rpy="0 0 0" xyz="0.2 -0.1 0"/>
    <geometry><box size="0.8 0.2 0.4"/></geometry></collision></link>
  <joint name="ankle" type="spherical"><parent link="knee"/><child link="ankle"/>
    <origin rpy="0 0 0" xyz="0 -2 0"/></joint>
</robot>
"""


def _frame(knee: float = 0.0, dt: float = 0.05) -> list[float]:
    # dt, root pos (3), root quat (4), hip quat (4), knee angle (1), ankle quat (4)
    return [dt, 0.0, 1.0, 0.0, 1, 0, 0, 0, 1, 0, 0, 0, knee, 1, 0, 0, 0]


def _write(tmp_path, frames, loop="wrap", raw: str | None = None):
    (tmp_path / "humanoid.urdf").write_text(TINY_URDF)
    body = raw if raw is not None else (
        '{\n"Loop": "%s",\n"Frames":\n[\n' % loop + ",\n".join(json.dumps(f) for f in frames) + "\n]\n}\n")
    path = tmp_path / "clip.txt"
    path.write_text(body)
    return path


def test_tiny_character_offsets_are_urdf_origins_times_a_quarter_and_toe_from_the_foot_box(tmp_path):
    _write(tmp_path, [_frame()])
    char = read_character(tmp_path / "humanoid.urdf")
    sk = char.skeleton
    assert sk.names == ("root", "hip", "knee", "ankle")
    assert_allclose(sk.offsets, [[0, 0, 0], [0, 0, 0.1], [0, -0.5, 0], [0, -0.5, 0]])
    # toe: the box centre (0.2, -0.1, 0) x 0.25 moved half its longest side (0.8 x 0.25 / 2) along x
    assert list(sk.end_parents) == [3]
    assert_allclose(sk.end_offsets, [[0.15, -0.025, 0.0]])
    assert char.frame_length == 17
    assert char.dofs == ((0, 7), (1, 4), (2, 1), (3, 4))


def test_revolute_knee_plus_90_about_z_swings_the_shank_forward_then_to_plus_z_after_facing_z(tmp_path):
    path = _write(tmp_path, [_frame(knee=np.pi / 2), _frame(knee=np.pi / 2)])
    # DeepMimic frame (faces +X): Rz(90) (0, -0.5, 0) = (0.5, 0, 0), the ankle swings forward (+X)
    raw = load_deepmimic(path, face_z=False).global_positions()[0]
    assert_allclose(raw, [[0, 1, 0], [0, 1, 0.1], [0, 0.5, 0.1], [0.5, 0.5, 0.1]], atol=1e-12)
    # facing +Z (yaw -90: (x, y, z) -> (-z, y, x)): forward is +Z, the DeepMimic right (+Z) is -X
    g = load_deepmimic(path).global_positions()[0]
    assert_allclose(g, [[0, 1, 0], [-0.1, 1, 0], [-0.1, 0.5, 0], [-0.1, 0.5, 0.5]], atol=1e-12)


def test_loop_flag_fps_and_root_position(tmp_path):
    clip = load_deepmimic(_write(tmp_path, [_frame(), _frame(dt=0.0)]))
    assert clip.loop
    assert clip.fps == pytest.approx(20.0)                  # dt 0.05; the last frame's dt unused
    assert not load_deepmimic(_write(tmp_path, [_frame(), _frame()], loop="none")).loop


@pytest.mark.parametrize(("frames", "raw", "reason", "line"), [
    (None, '{\n"Loop": "wrap",\n"Frames": [\n[0.1, 2,\n}', r"bad JSON", 5),
    ([_frame(), _frame()[:-1]], None, r"frame 1 has 16 values, humanoid.urdf needs 17", 6),
    ([_frame(), _frame()[:8] + ["x"] + _frame()[9:]], None, r"frame 1: non-numeric", 6),
    (None, '{"Loop": "wrap",\n"Frames": [\n' + json.dumps(_frame()) + ",\n" +
     json.dumps(_frame()).replace("0.05", "NaN", 1) + "\n]}", r"frame 1: non-finite", 4),
    ([_frame(), [0.05, 0, 1, 0, 0, 0, 0, 0] + _frame()[8:]], None, r"quaternion of 'root' is not unit", 6),
    (None, '{"Loop": "wrap"}', r'no "Frames" list', None),
    (None, "[1, 2, 3]", r'no "Frames" list', None),
    ([_frame(dt=0.05), _frame(dt=0.1), _frame()], None, r"frame durations", None),
])
def test_bad_deepmimic_files_raise_cliperror_with_the_reason_and_line(tmp_path, frames, raw, reason, line):
    path = _write(tmp_path, frames, raw=raw)
    with pytest.raises(ClipError, match=reason) as info:
        load_deepmimic(path)
    assert info.value.source == str(path)
    assert info.value.line == line


def test_missing_character_file_is_a_cliperror(tmp_path):
    path = tmp_path / "sub" / "deeper" / "far" / "clip.txt"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"Loop": "wrap", "Frames": [_frame()]}))
    with pytest.raises(ClipError, match="no character definition"):
        load_deepmimic(path)


def test_a_broken_urdf_is_a_cliperror(tmp_path):
    path = _write(tmp_path, [_frame()])
    (tmp_path / "humanoid.urdf").write_text(TINY_URDF.replace("</robot>", ""))
    with pytest.raises(ClipError, match="bad URDF XML"):
        load_deepmimic(path)


# -- the shipped default clip set (in the repository) -----------------------------------------

def test_shipped_clips_load_without_the_reference_data_as_closed_loops():
    manifest = json.loads(paths.asset("motions", "clips.json").read_text())
    assert [c["file"] for c in manifest["clips"]] == list(DEFAULT_CLIPS)
    for p in default_clip_paths():
        clip = load_motion(p)
        assert clip.loop
        assert clip.skeleton.names == default_skeleton().names
        assert clip.fps == pytest.approx(30.0, rel=1e-3)
        assert 25 <= clip.num_frames <= 39
        assert clip.channels[0][:3] == ("Xposition", "Yposition", "Zposition")
        assert all(c == ("Zrotation", "Xrotation", "Yrotation") for c in clip.channels[1:])
    assert "zlib" in paths.asset("motions", "LICENSE.txt").read_text().lower()
    readme = paths.asset("README.md").read_text()
    for words in ("pybullet==3.2.7", "tools/convert_deepmimic.py", "+Z", "zlib"):
        assert words in readme


def test_shipped_knees_and_elbows_turn_about_the_joint_x_axis_only():
    for p in default_clip_paths():
        clip = load_bvh(p)
        idx = clip.skeleton.indices(["right_knee", "left_knee", "right_elbow", "left_elbow"])
        r = quat.to_rotvec(clip.rotations[:, idx])
        assert np.abs(r[..., 1:]).max() < 1e-6                      # no y or z part
        assert np.abs(r[..., 0]).max() > 0.3                         # but they do bend


def test_shipped_walk_faces_plus_z_and_travels_along_plus_z():
    clip = load_bvh(default_clip_paths()[0])
    rest = clip.skeleton.rest_positions()
    assert rest[clip.skeleton.index("left_hip"), 0] > 0.08
    root = clip.root_positions
    travel = root[-1] - root[0]
    assert travel[2] > 1.2
    assert abs(travel[0]) < 0.01
    # the character faces where it walks: the root's +Z axis points along the travel
    fwd = quat.rotate(clip.rotations[:, 0], np.array([0.0, 0.0, 1.0]))
    assert np.all(fwd[:, 2] > 0.9)


# -- against the DeepMimic originals (../shared; skipped with a reason without it) -------------

@pytest.mark.realdata
def test_urdf_and_deepmimic_character_file_give_the_same_skeleton():
    a = read_character(shared("mocap", "pybullet-deepmimic", "humanoid.urdf"))
    b = read_character(shared("mocap", "deepmimic", "humanoid3d_character.txt"))
    assert a.skeleton.names == b.skeleton.names
    assert a.dofs == b.dofs
    assert_allclose(a.skeleton.offsets, b.skeleton.offsets, atol=1e-6)
    assert list(a.skeleton.end_parents) == list(b.skeleton.end_parents)
    assert_allclose(a.skeleton.end_offsets, b.skeleton.end_offsets, atol=1e-6)
    # and it is the default skeleton turned to face +Z
    r = quat.from_yaw(-np.pi / 2)
    assert a.skeleton.names == default_skeleton().names
    assert_allclose(quat.rotate(r, a.skeleton.offsets), default_skeleton().offsets, atol=1e-6)


@pytest.mark.realdata
def test_converted_rest_pose_has_left_hip_at_plus_x_toes_to_plus_z_and_walks_along_plus_z():
    clip = load_deepmimic(shared("mocap", "pybullet-deepmimic", "humanoid3d_walk.txt"))
    sk = clip.skeleton
    rest = sk.rest_positions()
    assert rest[sk.index("left_hip"), 0] == pytest.approx(0.084887, abs=1e-6)
    toes = [e for e, p in enumerate(sk.end_parents) if sk.names[p] == "left_ankle"]
    assert sk.end_offsets[toes[0], 2] == pytest.approx(0.1335, abs=1e-6)
    travel = clip.root_positions[-1] - clip.root_positions[0]
    assert travel[2] == pytest.approx(1.23859, abs=1e-5)           # the JSON's +X travel
    assert abs(travel[0]) < 1e-6


@pytest.mark.realdata
@pytest.mark.parametrize("name", DEFAULT_CLIPS)
def test_each_shipped_bvh_equals_the_deepmimic_json_it_came_from(name):
    src = shared("mocap", "pybullet-deepmimic", *(name[:-4] + ".txt").split("/"))
    ref = load_deepmimic(src)
    bvh = load_bvh(paths.asset("motions", *name.split("/")))
    assert bvh.skeleton.names == ref.skeleton.names
    assert bvh.num_frames == ref.num_frames
    assert bvh.fps == pytest.approx(ref.fps, rel=1e-6)
    assert np.abs(bvh.global_positions() - ref.global_positions()).max() < 1e-3     # 1 mm
    assert np.abs(bvh.end_positions() - ref.end_positions()).max() < 1e-3
    assert bvh.loop is False                                          # BVH cannot say; clips.json does
    assert load_motion(paths.asset("motions", *name.split("/"))).loop == ref.loop


@pytest.mark.realdata
def test_the_convert_tool_reproduces_the_shipped_files_byte_for_byte(tmp_path):
    source = shared("mocap", "pybullet-deepmimic")
    script = paths.ROOT / "tools" / "convert_deepmimic.py"
    spec = importlib.util.spec_from_file_location("convert_deepmimic", script)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.main(["--source", str(source), "--out", str(tmp_path)]) == 0
    actions = ["actions/humanoid3d_jump.bvh", "actions/humanoid3d_kick.bvh"]
    for name in [*DEFAULT_CLIPS, *actions, "clips.json", "LICENSE.txt"]:
        assert (tmp_path / name).read_bytes() == paths.asset("motions", *name.split("/")).read_bytes(), name
    assert (tmp_path / "LICENSE.txt").read_bytes() == (source / "LICENSE.txt").read_bytes()
