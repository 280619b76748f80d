"""The run's stride warp (SpliceSettings.stride_gaits, min_stride_scale): the shipped run is one clip
of one step length, so at the user's cadence it runs one speed; the splice shortens its strides to
the speed the user's stepping asks for (game.motion.splice.stride_scale), the root covering the
shorter step and FootLockSystem placing the feet as much nearer the pelvis
(systems.footlock.stride_targets), so the stance feet stay put."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from game.character import default_character
from game.config import SimConfig, SpliceSettings
from game.motion import metrics
from game.motion import splice as sp
from systems.footlock import stride_targets
from systems.gesture import stride_bound
from tests.systems import splice_scenarios as sc


def test_stride_scale_takes_the_clip_speed_down_to_the_target_and_never_lengthens():
    assert sp.stride_scale(3.6, 4.0, 0.8) == pytest.approx(0.9)
    assert sp.stride_scale(3.0, 4.0, 0.8) == pytest.approx(0.8)        # 0.75, at the bound
    assert sp.stride_scale(5.0, 4.0, 0.8) == 1.0                       # faster: the time scale's
    assert sp.stride_scale(0.0, 4.0, 0.8) == 1.0                       # no target
    assert sp.stride_scale(3.0, 0.0, 0.8) == 1.0                       # no clip speed
    assert sp.stride_scale(3.0, 4.0, 1.0) == 1.0                       # the warp off


def test_stride_targets_scale_each_foot_about_the_pelvis_along_the_heading_only():
    feet = np.array([[0.10, 0.08, 0.30], [-0.10, 0.40, -0.20]])
    pelvis = np.array([[0.0, 0.9, 0.0], [0.0, 0.9, 0.0]])
    out = stride_targets(feet, pelvis, np.array([0.0, 0.0, 1.0]), np.asarray(0.8))
    np.testing.assert_allclose(out, [[0.10, 0.08, 0.24], [-0.10, 0.40, -0.16]])
    # heading +x: the same feet turned a quarter round scale along x, keep z
    turned = feet[:, [2, 1, 0]]
    out = stride_targets(turned, pelvis, np.array([1.0, 0.0, 0.0]), np.asarray(0.8))
    np.testing.assert_allclose(out, [[0.24, 0.08, 0.10], [-0.16, 0.40, -0.10]])
    # one scale per character: (C, 2, 3) feet
    both = stride_targets(np.stack([feet, feet]), np.stack([pelvis, pelvis]), np.array([[0.0, 0.0, 1.0]] * 2),
                          np.array([1.0, 0.5]))
    np.testing.assert_allclose(both[0], feet)
    np.testing.assert_allclose(both[1, :, 2], [0.15, -0.10])


def test_the_speed_bound_widens_for_the_gaits_the_splice_warps():
    s = SpliceSettings()
    assert stride_bound(s, "run") == stride_bound(s, "walk") == s.min_stride_scale < 1.0
    assert stride_bound(dataclasses.replace(s, stride_gaits=("run",)), "walk") == 1.0
    assert stride_bound(None, "run") == 1.0
    assert stride_bound(dataclasses.replace(s, stride_gaits=()), "run") == 1.0
    with pytest.raises(ValueError, match="min_stride_scale"):
        SpliceSettings(min_stride_scale=1.2)
    with pytest.raises(ValueError, match="stride_gaits"):
        SpliceSettings(stride_gaits="run")


@functools.lru_cache(maxsize=8)
def _run(cadence: float, min_stride: float) -> sc.Recording:
    config = SimConfig()
    config = dataclasses.replace(config, splice=dataclasses.replace(config.splice, min_stride_scale=min_stride))
    return sc.run([(0.0, "stand"), (1.0, "walk", {"cadence": 1.8}), (3.0, "run", {"cadence": cadence}),
                   (9.0, "stand")], 9.0, character=default_character(), config=config)


def _steady_running(rec: sc.Recording) -> np.ndarray:
    a = rec.arrays()
    return (a["gait"] == "run") & (a["weight"] >= 0.999) & (a["crossfade"] == "") & (a["t"] > 6.0)


def _sliding(rec: sc.Recording, ticks: np.ndarray) -> float:
    a = rec.arrays()
    return metrics.foot_sliding(metrics.sole_points(a["feet"], rec.sole_height), rec.dt, ticks)


@pytest.mark.slow
def test_a_shortened_run_goes_at_the_target_with_its_stance_feet_held():
    """The performer (about 1.55 m tall, as the calibration reads it) runs in place at 3 steps/s:
    0.6 H c asks for ~2.8 m/s, and in step with it the clip runs 1.39 m steps, 4.3 m/s. Shortened
    (to 0.8 at most), the character runs at about the target (the phase lock's rate still moves
    it by a few %: 5% over, measured, against 7% over a target of 4.05 m/s unwarped), a fifth
    slower than unwarped, with its stance feet held where they landed, and its running feet slide
    less (Zhang et al.'s measure)."""
    warped, plain = _run(3.0, 0.8), _run(3.0, 1.0)
    for rec in (warped, plain):
        assert _steady_running(rec).sum() > 60
    a, b = warped.arrays(), plain.arrays()
    on_a, on_b = _steady_running(warped), _steady_running(plain)
    speed, target = a["speed"][on_a].mean(), a["target"][on_a].mean()
    print(f"\nwarped: speed {speed:.3f} target {target:.3f} sliding {_sliding(warped, on_a):.4f}; plain: speed "
          f"{b['speed'][on_b].mean():.3f} target {b['target'][on_b].mean():.3f} sliding {_sliding(plain, on_b):.4f}")
    assert abs(speed / target - 1.0) <= 0.07
    assert target <= 0.85 * b["target"][on_b].mean()
    assert speed <= 0.85 * b["speed"][on_b].mean()
    assert _sliding(warped, on_a) <= 0.95 * _sliding(plain, on_b)      # 0.160 against 0.175 m/s
    sole = a["feet"][..., [0, 2]]
    for foot in (0, 1):                   # every steady running stance held where it was planted
        on = a["contacts"][:, foot] & on_a
        for s0 in np.flatnonzero(on & ~np.concatenate([[False], on[:-1]])):
            e = s0 + int(np.argmin(on[s0:])) if not on[s0:].all() else len(on)
            assert np.linalg.norm(sole[s0:e, foot] - sole[s0, foot], axis=-1).max() <= 0.005
    f = sc.figures(warped)
    assert f["upper_deg"] <= 0.5
    assert f["seam_ratio"] <= 1.0
    # the legs' half of the warp: the stance feet the lock holds are where the shortened stride
    # has them, so the lock has nothing to drag (0.83 cm median stance drift; 3.1 with the root's
    # step shortened and the legs not)
    assert f["drift_cm"] <= 1.5


@pytest.mark.slow
def test_running_in_place_faster_than_the_clip_can_step_asks_for_more_speed():
    """Past 3.29 steps/s the clip's time scale is at its bound (1.3 x its 2.53 steps/s) and
    without the warp every run asked for its 4.56 m/s whatever the cadence (issue 20's "faster
    stepping asks for more speed"); shortened, a faster run asks for more."""
    slow, fast = _run(3.5, 0.8), _run(4.0, 0.8)
    slow_plain, fast_plain = _run(3.5, 1.0), _run(4.0, 1.0)
    target = {k: r.arrays()["target"][_steady_running(r)].mean()
              for k, r in (("slow", slow), ("fast", fast), ("slow_plain", slow_plain), ("fast_plain", fast_plain))}
    assert abs(target["fast_plain"] / target["slow_plain"] - 1.0) <= 0.01
    assert target["fast"] >= 1.02 * target["slow"]


def test_the_stride_settings_read_from_a_scenario_table():
    from game.config import from_dict
    from game.errors import ScenarioError

    config = from_dict({"splice": {"stride_gaits": ["run", "walk"], "min_stride_scale": 0.9}}, "s.toml")
    assert config.splice.stride_gaits == ("run", "walk")
    assert stride_bound(config.splice, "walk") == 0.9
    with pytest.raises(ScenarioError, match="stride_gaits"):
        from_dict({"splice": {"stride_gaits": "run"}}, "s.toml")
    with pytest.raises(ScenarioError, match="min_stride_scale"):
        from_dict({"splice": {"min_stride_scale": 0.0}}, "s.toml")
