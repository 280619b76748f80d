"""game.motion.action_clips: the shipped action clips, their start frame, mirroring, the manifest."""

import json

import numpy as np
import pytest

from game import paths
from game.character import default_character
from game.errors import ClipError
from game.motion import action_clips as acl
from game.motion import quat
from game.motion.clip import default_skeleton


@pytest.fixture(scope="module")
def shipped():
    return acl.actions_for(default_character())


def test_the_shipped_clip_set_has_a_whole_body_jump_and_a_lower_body_kick_for_each_foot(shipped):
    assert set(shipped) == {("jump", ""), ("kick", "right"), ("kick", "left")}
    jump, kick = shipped[("jump", "")], shipped[("kick", "right")]
    assert (jump.body, jump.interruptible, jump.foot) == ("whole", False, "")
    assert (kick.body, kick.interruptible) == ("lower", True)
    assert jump.fps == pytest.approx(60.0, rel=1e-3)
    assert 1.7 < jump.duration < 1.8
    assert 1.5 < kick.duration < 1.6
    # the start frame: the clip begins over its ground point, facing +Z
    for a in shipped.values():
        assert a.root[0, [0, 2]] == pytest.approx([0.0, 0.0], abs=1e-9)
        assert float(quat.yaw(a.rotations[0, 0])) == pytest.approx(0.0, abs=1e-9)
    # the broad jump goes about a metre ahead and rises 0.25 m over its start
    assert jump.root[-1, 2] == pytest.approx(1.07, abs=0.02)
    assert jump.root[:, 1].max() - jump.root[0, 1] == pytest.approx(0.25, abs=0.02)


def test_the_left_kick_is_the_right_one_mirrored_its_left_ankle_kicking(shipped):
    sk = default_skeleton()
    right, left = shipped[("kick", "right")], shipped[("kick", "left")]
    la, ra = sk.index("left_ankle"), sk.index("right_ankle")
    g_r, g_l = acl.global_positions(right, sk), acl.global_positions(left, sk)
    assert g_r[:, ra, 1].max() > 1.0 > g_r[:, la, 1].max()
    np.testing.assert_allclose(g_l[:, la], g_r[:, ra] * [-1.0, 1.0, 1.0], atol=1e-9)
    rot, root = acl.mirror_tables(*acl.mirror_tables(right.rotations, right.root, sk), sk)
    np.testing.assert_allclose(rot, right.rotations, atol=1e-12)     # mirroring twice is the identity
    np.testing.assert_allclose(root, right.root, atol=1e-12)


def test_sampling_interpolates_and_clamps_to_the_clip(shipped):
    jump = shipped[("jump", "")]
    rot, root = jump.sample(1.0 / jump.fps)
    np.testing.assert_allclose(root, jump.root[1])
    _, end = jump.sample(99.0)
    np.testing.assert_allclose(end, jump.root[-1])
    _, mid = jump.sample(0.5 / jump.fps)
    np.testing.assert_allclose(mid, 0.5 * (jump.root[0] + jump.root[1]))
    assert rot.shape == (len(default_skeleton()), 4)


def test_the_reference_is_the_clips_own_99th_percentile_joint_speed(shipped):
    jump = shipped[("jump", "")]
    from game.motion import metrics

    w = metrics.angular_speeds(jump.rotations, 1.0 / jump.fps)[1:]
    np.testing.assert_allclose(jump.reference, np.percentile(w, 99, axis=0))


def _manifest(tmp_path, entry):
    (tmp_path / "clip.bvh").write_bytes(paths.asset("motions", "actions", "humanoid3d_kick.bvh").read_bytes())
    (tmp_path / "clips.json").write_text(json.dumps({"clips": [], "actions": [entry]}))
    return tmp_path / "clips.json"


@pytest.mark.parametrize(("entry", "words"), [
    ({"name": "kick", "file": "nope.bvh"}, "no such clip"),
    ({"name": "kick", "file": "clip.bvh", "body": "upper"}, "body must be one of"),
    ({"name": "kick", "file": "clip.bvh", "foot": "both"}, "foot must be"),
    ({"file": "clip.bvh"}, "needs a \"name\""),
    ({"name": "kick", "file": "clip.bvh", "start": 9.0}, "outside the clip"),
])
def test_a_bad_manifest_entry_is_a_clip_error_naming_the_file(tmp_path, entry, words):
    path = _manifest(tmp_path, entry)
    with pytest.raises(ClipError, match=words) as e:
        acl.load_actions(path, default_skeleton())
    assert str(path) in str(e.value) or "clip.bvh" in str(e.value)


def test_a_trimmed_action_plays_the_part_of_the_file_its_entry_gives(tmp_path):
    path = _manifest(tmp_path, {"name": "kick", "file": "clip.bvh", "foot": "right", "start": 0.3, "end": 1.2})
    kick = acl.load_actions(path, default_skeleton())[("kick", "right")]
    assert kick.duration == pytest.approx(0.9, abs=1.0 / 30)


def test_a_clip_set_without_a_manifest_has_no_actions(tmp_path):
    assert acl.manifest_of([tmp_path / "walk.bvh"]) is None
