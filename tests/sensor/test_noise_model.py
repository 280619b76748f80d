"""The performer's sensor noise fitted to real Kinect v1 recordings (game/sensor/noise_stats.py,
noise_fit.py, kinect_v1_noise.json; docs/sensor.md, "Noise"): the figures measured the same way
on both, the model file, dropped frames."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from game.errors import InputError
from game.sensor import noise, noise_fit, noise_stats
from game.sensor.frame import INDEX, FrameSequence
from game.sensor.performer import VirtualPerformer
from tests.conftest import shared
from tests.sensor.samples import standing_joints

TOLERANCE = 0.30          # issue 21: `realistic` within +-30% of the real recordings on each figure
CHECK_SEEDS = (5, 6, 7, 8)  # the fit's performances are seeds 1-4 (noise_fit.FIT_SEEDS): others here


def _still(frames: int, fps: float = 30.0) -> FrameSequence:
    pos = np.tile(standing_joints(), (frames, 1, 1))
    return FrameSequence(np.arange(frames) / fps, pos, np.ones(pos.shape[:2]), meta={"nominal_fps": fps})


def test_jitter_is_zero_for_motion_at_a_constant_velocity_and_a_spike_shows_twice():
    seq = _still(60)
    seq.positions[:, INDEX["left_foot"], 2] += 0.02 * np.arange(60)        # 0.6 m/s, steadily
    j = noise_stats.jitter(seq.positions)
    assert np.isnan(j[[0, -1]]).all()
    np.testing.assert_allclose(j[1:-1], 0.0, atol=1e-12)
    seq.positions[30, INDEX["left_hand"], 1] += 0.06                       # one frame 6 cm off
    j = noise_stats.jitter(seq.positions)[:, INDEX["left_hand"]]
    np.testing.assert_allclose(j[[29, 30, 31]], [0.06, 0.12, 0.06])


def test_dropped_frames_count_gaps_invalid_and_untracked_frames():
    seq = _still(100)
    keep = np.ones(100, dtype=bool)
    keep[[10, 40, 41]] = False                                              # a gap of 1, one of 2
    seq = FrameSequence(seq.timestamps[keep], seq.positions[keep], seq.confidence[keep],
                        meta=seq.meta)
    seq.valid[50] = False
    seq.tracked[60] = False
    assert noise_stats.dropped_frames(seq) == 5
    s = noise_stats.statistics([(seq, False)])
    assert s.dropouts == pytest.approx(5 / (97 / 30.0 / 60.0))


def test_standing_and_stepping_frames_by_the_legs_span():
    """A still body is standing (every group still); legs that step in a recording of stepping in
    place are stepping, in another recording they count for neither."""
    seq, _ = VirtualPerformer(2, [(0.0, "stand"), (2.0, "walk"), (6.0, "stand")], noise="off").generate(8.0)
    ok = np.ones(len(seq), dtype=bool)
    span = noise_stats.span(seq.positions, 30.0, ok)
    legs = span[:, noise_stats.LEGS].max(axis=1)
    assert (legs[:30] < noise_stats.STILL_M).all()
    assert (legs[100:160] > noise_stats.STEPPING_M).mean() > 0.8
    on = noise_stats.statistics([(seq, True)])
    off = noise_stats.statistics([(seq, False)])
    assert on.minutes[("stepping", "feet")] > 0.05
    assert off.minutes[("stepping", "feet")] == 0.0
    assert off.minutes[("standing", "feet")] == on.minutes[("standing", "feet")] > 0.05


def test_a_dropped_frame_never_comes_from_poll_and_is_invalid_in_generate():
    many = {"preset": "off", "frame_drops": 600.0}                         # one frame in three
    p = VirtualPerformer(4, [(0.0, "stand")], noise=many)
    got = [p.poll(k / 30.0) for k in range(90)]
    assert 10 < sum(f is None for f in got) < 60
    assert all(f.valid for f in got if f is not None)
    seq, truth = VirtualPerformer(4, [(0.0, "stand")], noise=many).generate(3.0)
    assert len(seq) == len(truth.t) == 90                                    # frame for frame with the truth
    gone = ~seq.valid
    assert [f is None for f in got] == gone.tolist()
    assert np.all(seq.confidence[gone] == 0.0)
    assert all("frame_drops" in truth.faults[k] for k in np.flatnonzero(gone))


def test_the_model_file_is_read_and_bad_ones_are_one_line_errors():
    data = json.loads(noise.MODEL_FILE.read_text(encoding="utf-8"))
    m = noise.model_from_dict(data)
    assert m.sd.shape == m.level_sd.shape == (15,)
    assert m.spike_weights.sum() == pytest.approx(1.0)
    assert m.rates["frame_drops"] > 0
    assert m.rates["spikes"] > 0
    assert noise.Noise.realistic() == noise.Noise.fitted(noise.kinect_v1())
    assert noise.Noise.harsh().jitter == noise.HARSH_JITTER * noise.Noise.realistic().jitter
    for bad, words in (({**data, "format": 2}, "format 2"), ({**data, "jitter": {}}, "not a sensor model"),
                       ({**data, "jitter": {**data["jitter"], "feet": {**data["jitter"]["feet"], "rho": 1.0}}},
                        "rho < 1")):
        with pytest.raises(InputError, match=words):
            noise.model_from_dict(bad, "x.json")


def test_harsh_jitter_is_twice_the_realistic():
    """Every part of the jitter scales with Noise.jitter, drawn from the same streams: harsh's
    (HARSH_JITTER = 2) is exactly twice realistic's, frame for frame, on a walking performer."""
    clean, _ = VirtualPerformer(5, [(0.0, "stand"), (1.0, "walk")], noise="off").generate(4.0)

    def offsets(preset):
        n = {"preset": "off", "jitter": noise.Noise.parse(preset).jitter}
        return noise.add_noise(clean, n, seed=3).positions - clean.positions

    real, harsh = offsets("realistic"), offsets("harsh")
    assert np.abs(real).max() > 1e-3
    np.testing.assert_allclose(harsh, noise.HARSH_JITTER * real, atol=1e-12)


@functools.lru_cache(maxsize=1)
def _real() -> noise_stats.Statistics:
    root = shared("kinect")
    folders = [root / "kinder-gator-dev", root / "kinder-gator-dev-wide"]
    return noise_stats.statistics(noise_fit.real_recordings(folders))


@pytest.mark.realdata
def test_the_model_file_holds_the_figures_of_the_recordings_it_was_fitted_to():
    """The file tools/fit_sensor_noise.py wrote is of these recordings and these figures: measured
    again now, they are the ones it holds (a change to the data or the measures needs a refit)."""
    data = json.loads(noise.MODEL_FILE.read_text(encoding="utf-8"))
    assert data["recordings"]["files"] == 308
    assert _real().to_json() == data["real"]


@pytest.mark.realdata
@pytest.mark.slow
def test_realistic_noise_is_the_real_kinects_within_thirty_percent():
    """Issue 21: per joint group the jitter's median and 90th percentile while standing and while
    stepping in place, the jumps and the dropped frames, of the performer's realistic noise (on
    performances the fit did not see) within +-30% of the Kinder-Gator recordings'. The rare
    events from 20 minutes of standing noise: a few performances hold a handful of them."""
    real = _real()
    performer = noise_stats.statistics(noise_fit.performer_recordings(CHECK_SEEDS))
    events = noise_stats.statistics([(noise_fit.standing_noise("realistic", seed=6), False)])
    ratios = noise_stats.ratios(performer, real, events)
    assert len(ratios) == 2 * 2 * len(noise_stats.GROUPS) + 2
    off = {k: round(v, 3) for k, v in ratios.items() if not (1 - TOLERANCE <= v <= 1 + TOLERANCE)}
    assert off == {}, off
    # and the standing feet's speed, which a standing avatar's feet inherit (0.03 m/s, not 0.20)
    assert performer.speed["feet"][0] == pytest.approx(real.speed["feet"][0], rel=TOLERANCE)
