"""The humanoid between VMC bones and the 15 sensor joints: the standard proportions are the
virtual performer's, a sender's skeleton is used as sent (or scaled), and a recording played as a
Performer comes back as its own joints."""

from __future__ import annotations

import numpy as np
import pytest

from game.motion import quat
from game.sensor import body
from game.sensor.frame import INDEX as S
from game.sensor.frame import FrameSequence
from game.sensor.performer import VirtualPerformer
from game.vmc import humanoid as hu
from game.vmc.bones import BODY_BONES
from game.vmc.osc import DecodedFrame, VmcDecoder
from game.vmc.performer import RecordingPerformer
from game.vmc.source import VmcSource
from tests.conftest import assert_same_rotation

H = 1.75


def tpose_frame(names=BODY_BONES, height=H, rotations=None, positions=None) -> DecodedFrame:
    n = len(names)
    pos = hu.default_local_positions(tuple(names), height) if positions is None else positions
    rot = quat.identity((n,)) if rotations is None else rotations
    return DecodedFrame(0.0, True, tuple(names), pos, rot, np.zeros(3), quat.identity())


def test_the_standard_humanoid_in_the_t_pose_has_the_virtual_performers_joints():
    joints, ori = hu.sensor_joints(tpose_frame())
    rest = body.build_skeleton(H).rest_positions()[body.SENSOR_NODE]       # the performer's T-pose
    np.testing.assert_allclose(joints, rest, atol=1e-12)
    assert_same_rotation(ori, quat.identity((15,)), atol=1e-12)          # NiTE: identity in the T-pose
    assert joints[S["left_hand"], 0] > 0.6                                # wipnav: the left at +X


def test_the_joints_are_read_off_the_bones_a_sender_has():
    # VRM without Chest, UpperChest, Neck or shoulders: torso <- Spine, neck <- Head
    names = ("Hips", "Spine", "Head", *(f"{s}{b}" for s in ("Left", "Right") for b in (
        "UpperLeg", "LowerLeg", "Foot")), *(f"{s}{b}" for s in ("Left", "Right") for b in (
            "UpperArm", "LowerArm", "Hand")))
    names = tuple(n for n in BODY_BONES if n in names)
    f = tpose_frame(names)
    joints, _ = hu.sensor_joints(f)
    pos = hu.default_local_positions(names, H)
    np.testing.assert_allclose(joints[S["torso"]], pos[0] + pos[1])
    np.testing.assert_allclose(joints[S["neck"]], pos[0] + pos[1] + pos[2])


def test_knee_plus_90_about_x_swings_the_foot_back_to_minus_z_and_orients_the_knee_joint():
    names = BODY_BONES
    rot = quat.identity((len(names),))
    knee = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.pi / 2)      # the shank (-Y) turns to -Z
    rot[names.index("LeftLowerLeg")] = knee
    joints, ori = hu.sensor_joints(tpose_frame(rotations=rot))
    shank = joints[S["left_foot"]] - joints[S["left_knee"]]
    np.testing.assert_allclose(shank / np.linalg.norm(shank), [0.0, 0.0, -1.0], atol=1e-12)
    assert_same_rotation(ori[S["left_knee"]], knee, atol=1e-12)


def test_a_sender_of_rotations_only_gets_the_standard_proportions_at_the_height_asked():
    zeros = np.zeros((len(BODY_BONES), 3))
    joints, _ = hu.sensor_joints(tpose_frame(positions=zeros), height=1.60)
    rest = body.build_skeleton(1.60).rest_positions()[body.SENSOR_NODE]
    np.testing.assert_allclose(joints, rest, atol=1e-12)


def test_height_scales_the_senders_own_skeleton():
    f = tpose_frame(height=1.9)
    assert hu.standing_height(f.names, f.positions) == pytest.approx(1.9)
    joints, _ = hu.sensor_joints(f, height=1.5)
    np.testing.assert_allclose(joints, body.build_skeleton(1.5).rest_positions()[body.SENSOR_NODE], atol=1e-12)


def performer_walk(seconds=6.0, noise="realistic", seed=5) -> FrameSequence:
    tl = [{"t": 0.0, "action": "stand"}, {"t": 1.0, "action": "walk"}, {"t": 3.0, "action": "arms", "pose": "t"},
          {"t": 4.0, "action": "turn", "yaw_deg": 40}]
    return VirtualPerformer(seed=seed, timeline=tl, noise=noise, has_orientations=False).generate(seconds)[0]


def through_vmc(seq: FrameSequence, rigid=False, **source) -> FrameSequence:
    """seq -> RecordingPerformer bundles -> VmcDecoder -> VmcSource's sensor frames, no socket."""
    perf = RecordingPerformer(seq, rigid=rigid)
    src = VmcSource(0, threaded=False, **source)
    try:
        d = VmcDecoder()
        frames = [src.sensor_frame(f) for k, b in enumerate(perf.bundles()) for f in d.feed(b, now=k / 30)]
    finally:
        src.close()
    return FrameSequence.from_frames(frames)


def test_a_recording_played_as_a_performer_comes_back_as_its_own_joints():
    seq = performer_walk(noise="off")
    out = through_vmc(seq)
    assert len(out) == len(seq)
    np.testing.assert_allclose(out.timestamps, seq.timestamps - seq.timestamps[0], atol=1e-6)
    # the room is placed in the sensor frame the performer's way (3 m out, the sensor 0.8 m up):
    # the floor and the starting place are estimates, so compare up to one offset
    offset = np.median((out.positions - seq.positions).reshape(-1, 3), axis=0)
    assert np.abs(offset).max() < 0.05
    np.testing.assert_allclose(out.positions - offset, seq.positions, atol=2e-5)


def test_unusable_frames_come_back_untracked_and_missing_joints_with_stale_bones_never_nan():
    seq = performer_walk(noise="harsh", seed=11)
    pos, conf = seq.positions.copy(), seq.confidence.copy()
    valid, tracked = seq.valid.copy(), seq.tracked.copy()
    valid[10:15] = False
    tracked[40:50] = False
    pos[60:70, S["left_foot"]] = np.nan
    conf[60:70, S["left_foot"]] = 0.0
    pos[80:85, S["torso"]] = np.nan
    seq = FrameSequence(seq.timestamps, pos, conf, None, tracked, valid, dict(seq.meta))
    out = through_vmc(seq)
    usable = np.array([seq.frame(i).usable for i in range(len(seq))])
    assert (~usable).sum() >= 20
    np.testing.assert_array_equal(out.tracked, usable)           # unusable frames: untracked
    assert np.all(np.isfinite(out.positions[out.tracked]))
    full = usable & np.all(np.isfinite(seq.positions), axis=(1, 2))
    offset = np.median((out.positions[full] - seq.positions[full]).reshape(-1, 3), axis=0)
    np.testing.assert_allclose(out.positions[full] - offset, seq.positions[full], atol=2e-5)


def test_rigid_sends_the_calibrated_bone_lengths_every_frame():
    seq = performer_walk(noise="realistic")
    perf = RecordingPerformer(seq, rigid=True)
    lengths = np.linalg.norm(perf.positions[:, 1:], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape))
    out = through_vmc(seq, rigid=True)
    shin = np.linalg.norm(out.positions[:, S["left_foot"]] - out.positions[:, S["left_knee"]], axis=-1)
    np.testing.assert_allclose(shin, shin[0], atol=1e-5)
    # the performer's own shin: SHANK of its height
    assert shin[0] == pytest.approx(body.SHANK * 1.75, rel=0.05)


def test_orientations_are_given_when_asked_and_identity_for_the_t_posed_user():
    src = VmcSource(0, threaded=False, orientations=True)
    try:
        f = src.sensor_frame(tpose_frame())
        plain = VmcSource(0, threaded=False).sensor_frame(tpose_frame())
    finally:
        src.close()
    assert src.has_orientations
    assert_same_rotation(f.orientations, quat.identity((15,)), atol=1e-12)
    assert plain.orientations is None
    # the sensor frame: the user 3 m out facing the sensor, the left hand at -X, the floor 0.8 m down
    assert f.positions[S["torso"], 2] == pytest.approx(3.0)
    assert f.positions[S["left_hand"], 0] < -0.6
    assert f.positions[S["head"], 1] == pytest.approx(0.92 * H - 0.8)
