"""open_source specs and the replay source's timing."""

from __future__ import annotations

import numpy as np
import pytest

from game.errors import InputError, RecordingError
from game.sensor.frame import NUM_JOINTS, FrameSequence, SensorSource
from game.sensor.performer import VirtualPerformer
from game.sensor.recording import write_recording
from game.sensor.replay import ReplaySource
from game.sensor.sources import open_source
from tests.sensor.samples import msr_text, standing_joints


def _seq(times, valid=None) -> FrameSequence:
    f = len(times)
    pos = np.repeat(standing_joints()[None], f, axis=0) + np.arange(f)[:, None, None] * 0.001
    return FrameSequence(np.asarray(times, dtype=float), pos, np.ones((f, NUM_JOINTS)),
                         valid=np.ones(f, bool) if valid is None else np.asarray(valid),
                         meta={"nominal_fps": 10.0})


def test_replay_plays_by_timestamps_from_the_first_frame():
    src = ReplaySource(_seq([100.0, 100.1, 100.2, 100.3]))
    assert isinstance(src, SensorSource)
    assert src.poll(-0.01) is None
    f = src.poll(0.0)
    assert f.timestamp == 0.0
    assert f.positions[0, 0] == pytest.approx(standing_joints()[0, 0])
    assert src.poll(0.05) is None                      # nothing new yet
    f = src.poll(0.25)                                 # frames 1 and 2 due: the newest wins
    assert f.timestamp == pytest.approx(0.2)
    assert not src.finished
    f = src.poll(0.31)
    assert f.timestamp == pytest.approx(0.3)
    assert src.finished
    assert src.poll(5.0) is None


def test_replay_keeps_invalid_frames_in_order_and_time_non_decreasing():
    seq = _seq([0.0, 0.1, 0.1, 0.05, 0.3], valid=[True, True, False, False, True])
    src = ReplaySource(seq)
    out = [src.poll(t) for t in np.arange(0.0, 0.4, 0.01)]
    got = [f for f in out if f is not None]
    stamps = [f.timestamp for f in got]
    assert stamps == sorted(stamps)
    assert got[-1].valid
    assert src.finished
    assert any(not f.valid for f in got)


def test_replay_loops_when_asked():
    src = ReplaySource(_seq([0.0, 0.1, 0.2]), loop=True)
    stamps = [f.timestamp for t in np.arange(0.0, 0.95, 0.05) if (f := src.poll(t)) is not None]
    assert not src.finished
    assert stamps[:3] == pytest.approx([0.0, 0.1, 0.2])
    assert stamps[3] == pytest.approx(0.3)             # second lap: shifted by length + a frame
    assert np.all(np.diff(stamps) > 0)


def test_open_source_specs(tmp_path):
    p = open_source("performer")
    assert isinstance(p, VirtualPerformer)
    assert p.seed == 0
    p7 = open_source("performer:7", noise="off")
    assert p7.seed == 7
    assert isinstance(p7, SensorSource)
    msr = tmp_path / "a16_skeleton3D.txt"
    msr.write_text(msr_text(4))
    for spec in (f"replay:{msr}", str(msr)):
        src = open_source(spec)
        assert isinstance(src, ReplaySource)
        assert src.nominal_fps == 15.0
        assert not src.has_orientations
        assert src.poll(10.0) is not None
        assert src.finished
    wnr = tmp_path / "x.wnr"
    write_recording(wnr, p7.generate(1.0)[0])
    src = open_source(str(wnr))
    assert src.has_orientations
    assert src.nominal_fps == 30.0
    with pytest.raises(RecordingError, match="not a utk-joints file"):
        open_source(f"replay:{msr}", format="utk-joints")


@pytest.mark.parametrize(("spec", "options", "reason"), [
    ("kinect", {}, "unknown source"),
    ("performer:x", {}, "seed must be an integer"),
    ("performer", {"colour": "red"}, "unknown option 'colour'"),
    ("replay:", {}, "needs a file"),
    ("replay:/nonexistent/file.wnr", {}, None),
])
def test_open_source_rejects_bad_specs(spec, options, reason):
    if reason is None:
        with pytest.raises(FileNotFoundError):
            open_source(spec, **options)
        return
    with pytest.raises(InputError, match=reason):
        open_source(spec, **options)


def test_sequence_frames_equal_the_constructors_whatever_the_arrays():
    """FrameSequence.frame skips SensorFrame's conversions only for rows that need none."""
    from game.sensor.frame import SensorFrame

    rng = np.random.default_rng(3)
    pos = rng.normal(size=(4, NUM_JOINTS, 3))
    conf = rng.random((4, NUM_JOINTS))
    ori = rng.normal(size=(4, NUM_JOINTS, 4))
    for p, c, o in ((pos, conf, ori), (pos, conf, None), (pos.astype(np.float32), conf, None),
                    (pos.reshape(4, -1), conf, ori), (pos, (conf > 0.5).astype(int), ori)):
        seq = FrameSequence(np.arange(4.0), p, c, o, user_ids=np.arange(4))
        for i in range(4):
            got = seq.frame(i)
            ref = SensorFrame(float(i), p[i], c[i], None if o is None else o[i], True, i, True)
            for name in ("positions", "confidence", "orientations"):
                a, b = getattr(got, name), getattr(ref, name)
                assert (a is None and b is None) or (a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b))
            assert (got.timestamp, got.tracked, got.user_id, got.valid) == (ref.timestamp, True, i, True)
    seq = FrameSequence(np.arange(4.0), pos, conf)
    seq.frame(0)
    seq.positions = pos.astype(np.float32)           # arrays replaced after a frame: checked again
    assert seq.frame(1).positions.dtype == np.float64


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_usable_needs_finite_torso_and_hips(value):
    from game.sensor.frame import INDEX, SensorFrame

    base = standing_joints()
    assert SensorFrame(0.0, base, np.ones(NUM_JOINTS)).usable
    for joint in ("torso", "left_hip", "right_hip"):
        for axis in range(3):
            p = base.copy()
            p[INDEX[joint], axis] = value
            assert not SensorFrame(0.0, p, np.ones(NUM_JOINTS)).usable
    p = base.copy()
    p[INDEX["head"]] = value                          # other joints may be missing
    assert SensorFrame(0.0, p, np.ones(NUM_JOINTS)).usable
    assert not SensorFrame(0.0, base, np.ones(NUM_JOINTS), tracked=False).usable
    assert not SensorFrame(0.0, base, np.ones(NUM_JOINTS), valid=False).usable
