"""Re-syncs by a step wait for the legs to pass each other (SpliceSettings.swap_error, swap_gaits).

The phase lock keeps the avatar's landings on the user's; a user landing far out of phase restarts
the cycle led by that foot instead (resync_error). When the avatar is a step off, that restart
swaps which leg is ahead: at a landing the legs are a step apart, and the inertialized swap slid
each foot a step along the floor (0.3-0.4 m, on the dev recordings' fast walks). Where the legs
pass each other (mid-swing, sp.legs_pass) the swap moves the feet up and down instead."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from game.character import default_character
from game.config import SimConfig, SpliceSettings
from game.motion import metrics
from game.motion import splice as sp
from tests.systems import splice_scenarios as sc


def test_the_legs_pass_at_the_middle_of_the_swing():
    assert sp.legs_pass(0.60, 0.66, 0.3)              # (0.3 + 1) / 2 = 0.65 crossed this tick
    assert sp.legs_pass(0.60, 0.65, 0.3)              # reached on the tick
    assert not sp.legs_pass(0.65, 0.70, 0.3)          # crossed on the tick before
    assert not sp.legs_pass(0.40, 0.50, 0.3)          # not yet
    assert sp.legs_pass(0.0, 0.6, 0.2)                # lift-off at 0.2: the middle at 0.6


def test_a_swap_goes_to_the_users_phase():
    assert sp.swap_phase(0.3) == pytest.approx((0, 0.3))
    assert sp.swap_phase(1.25) == pytest.approx((1, 0.25))
    assert sp.swap_phase(2.5) == pytest.approx((0, 0.5))              # mod 2 steps
    assert sp.swap_phase(-0.25) == pytest.approx((1, 0.75))


def test_the_swap_settings_are_checked_and_read_from_a_scenario_table():
    from game.config import from_dict
    from game.errors import ScenarioError

    assert SpliceSettings().swap_gaits == ("walk",)
    with pytest.raises(ValueError, match="swap_error"):
        SpliceSettings(swap_error=1.5)
    with pytest.raises(ValueError, match="swap_gaits"):
        SpliceSettings(swap_gaits="walk")
    config = from_dict({"splice": {"swap_error": 0.5, "swap_gaits": ["walk", "run"]}}, "s.toml")
    assert config.splice.swap_error == 0.5
    assert config.splice.swap_gaits == ("walk", "run")
    with pytest.raises(ScenarioError, match="swap_error"):
        from_dict({"splice": {"swap_error": -0.1}}, "s.toml")


@functools.lru_cache(maxsize=4)
def _performer(swap_error: float) -> sc.Recording:
    config = SimConfig()
    config = dataclasses.replace(config, splice=dataclasses.replace(config.splice, swap_error=swap_error))
    return sc.run([(0.0, "stand"), (1.0, "walk", {"cadence": 2.7}), (8.0, "stand")], 8.0,
                  character=default_character(), config=config)


def _steady_walk(rec: sc.Recording) -> tuple[float, float]:
    """(foot sliding, planted skating) over the steady walking ticks after the first steps."""
    a = rec.arrays()
    on = (a["gait"] == "walk") & (a["weight"] >= 0.999) & (a["t"] > 2.5)
    sole = metrics.sole_points(a["feet"], rec.sole_height)
    return (metrics.foot_sliding(sole, rec.dt, on),
            metrics.planted_skating_ratio(sole, rec.dt, a["contacts"], on))


@pytest.mark.slow
def test_a_walk_faster_than_the_clips_can_step_slides_less_when_its_re_syncs_wait():
    """The performer walks in place at 2.7 steps/s: the walk clips step at most 1.58 x 1.4 = 2.2
    steps/s, so the avatar falls behind and is re-synced by about half a step every few steps.
    With every re-sync waiting for the legs to pass (swap_error = resync_error) its feet slide a
    fifth less and skate less while planted than with every one at the landing (swap off); the
    seams stay within the mocap's own joint speeds. (The default waits only for a step's re-sync:
    the avatar's landings then stay nearer the user's, measured below on real recordings.)"""
    waited, landed = _performer(0.5), _performer(0.0)
    slide_w, skate_w = _steady_walk(waited)
    slide_l, skate_l = _steady_walk(landed)
    print(f"\nwaited: sliding {slide_w:.4f} skating {skate_w:.4f}; at the landing: {slide_l:.4f} {skate_l:.4f}")
    assert slide_w <= 0.8 * slide_l                   # 0.192 against 0.311 m/s
    assert skate_w < skate_l
    f = sc.figures(waited)
    assert f["seam_ratio"] <= 1.0
    assert f["upper_deg"] <= 0.5


@pytest.mark.realdata
@pytest.mark.slow
@pytest.mark.parametrize("name", ["p106_18"])
def test_a_users_fast_walk_a_step_off_swaps_its_legs_where_they_pass(name):
    """A dev recording of walking in place "as fast as you can" in which the avatar is a step off
    the user twice or more: re-synced at the landings, its walking feet slid 0.42 m/s (5x its
    clips' own figure); with the swap where the legs pass, half that or less, the planted feet no
    worse, and the avatar's landings within two frames of the user's (median). (p565_18 was the
    other until the harvest took each decision point once: its walk now starts where the avatar is
    never a step off, and the swap changes nothing there; of the 16 dev walks only p106_18 has it.)"""
    from game.scenario import run_scenario, scenario_for
    from tests.conftest import kinder_gator

    (path,) = kinder_gator(name)
    scenario = scenario_for(f"replay:{path}")
    off = dataclasses.replace(scenario.config, splice=dataclasses.replace(scenario.config.splice, swap_error=0.0))
    m = run_scenario(scenario).metrics
    m0 = run_scenario(scenario.replace(config=off)).metrics
    print(f"\n{name}: walking sliding {m0['foot_sliding_mps']['walking']:.4f} -> "
          f"{m['foot_sliding_mps']['walking']:.4f}, "
          f"planted skating {m0['skating_ratio_planted']} -> {m['skating_ratio_planted']}, "
          f"phase {m0['phase_error_detected_frames']} -> {m['phase_error_detected_frames']}")
    assert m["foot_sliding_mps"]["walking"] <= 0.55 * m0["foot_sliding_mps"]["walking"]
    assert m["skating_ratio_planted"] <= m0["skating_ratio_planted"]
    assert m["phase_error_detected_frames"] <= 2.0
    assert m["upper_body_max_error_deg"] <= 0.1
    assert np.isfinite(m["seam_ratio"])
    assert m["seam_ratio"] <= 1.0
