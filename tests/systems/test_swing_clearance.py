"""A fade in keeps the feet the mocap has in the air off the floor (FootLockSettings.swing_clearance,
systems.footlock.swing_floor, systems.splice.fade_share): known answers; on the shipped `straight`
walk's first fade in, every such foot is shown at least at its floor, and the walking foot sliding
falls with it; and a fade in that turns a fade out back adds nothing on its first tick."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from components.character import Character
from components.pose import GlobalPose
from components.splice import Gait
from game.scenario import load_scenario, run_scenario
from systems.footlock import swing_floor
from systems.splice import fade_share

SOLE = np.array([0.06, 0.06])


def test_the_floor_is_the_fades_share_of_the_mocaps_clearance_up_to_the_bound():
    up = np.array([0.06 + 0.02, 0.06 + 0.30])                 # soles 2 cm and 30 cm up
    assert np.allclose(swing_floor(up, SOLE, 0.5, 0.05), [0.06 + 0.01, 0.06 + 0.025])
    assert np.allclose(swing_floor(up, SOLE, 1.0, 0.05), [0.08, 0.11])    # at the end, the mocap's (bounded)
    assert np.allclose(swing_floor(up, SOLE, 0.0, 0.05), SOLE)            # at the start, the floor itself
    # a planted foot (NaN) has none; a mocap sole below the floor asks for no more than the floor
    assert swing_floor(np.array([np.nan, 0.05]), SOLE, 0.7, 0.05).tolist() == [-np.inf, 0.06]


def test_the_share_counts_from_the_weight_the_fade_in_began_at():
    assert fade_share(0.3, 0.0) == pytest.approx(0.3)
    assert fade_share(0.44, 0.44) == 0.0                      # a fade out turned back: nothing on its first tick
    assert fade_share(0.72, 0.44) == pytest.approx(0.5)
    assert fade_share(1.0, 0.44) == 1.0
    assert fade_share(0.2, 0.44) == 0.0                       # (never below 0)


def _straight(clearance: float, seconds: float = 3.0) -> tuple:
    """`straight` cut to its first fade in, with this swing_clearance: (metrics, per tick (weight,
    share, swing_heights, the shown soles' heights))."""
    sc = load_scenario("straight")
    cfg = dataclasses.replace(sc.config, footlock=dataclasses.replace(sc.config.footlock, swing_clearance=clearance))
    rows = []

    def record(sim):
        ent = sim.entities[0]
        gait, gpose, char = sim.get(Gait, ent), sim.get(GlobalPose, ent), sim.get(Character, ent)
        soles = gpose.positions[char.feet, 1] - np.asarray(char.sole_height, dtype=float)
        rows.append((gait.weight, gait.swing_share, np.array(gait.swing_heights) - char.sole_height, soles))

    r = run_scenario(sc.replace(config=cfg, duration=seconds), on_tick=record)
    return r.metrics, rows


@pytest.fixture(scope="module")
def runs() -> dict:
    return {c: _straight(c) for c in (0.0, 0.05)}


def test_a_fade_in_shows_each_foot_the_mocap_has_up_at_least_at_its_floor(runs):
    _, rows = runs[0.05]
    fading = [(s, h, soles) for w, s, h, soles in rows if 0.0 < w < 1.0 and np.isfinite(h).any()]
    assert len(fading) >= 8, "no fade in within the run"
    lifted = 0
    for share, h, soles in fading:
        floor = share * np.clip(h, 0.0, 0.05)
        up = np.isfinite(h)
        assert (soles[up] >= floor[up] - 2e-4).all(), (share, h, soles)
        lifted += int((np.abs(soles[up] - floor[up]) < 1e-3).sum())
    assert lifted >= 3            # the floor held some foot up (else the test measures nothing)
    # off, the blend of the user's planted leg with the mocap's swinging one skims lower
    _, off = runs[0.0]
    skims = [soles[np.isfinite(h)] - s * np.clip(h[np.isfinite(h)], 0.0, 0.05)
             for (_, s, h, soles) in ((r[0], r[1], r[2], r[3]) for r in off) if np.isfinite(h).any()]
    assert min(x.min() for x in skims) < -0.005


def test_it_takes_off_the_fade_ins_foot_sliding(runs):
    on, off = runs[0.05][0], runs[0.0][0]
    assert on["foot_sliding_mps"]["walking"] < off["foot_sliding_mps"]["walking"] - 0.003
    assert on["transition_ratio"] <= max(off["transition_ratio"], 1.0)
    assert on["upper_body_max_error_deg"] <= 0.1
