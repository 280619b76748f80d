"""Feet the tracker labels the other way round (contact.feet_swapped) and SensorSettings.unswap_feet:
known answers on constructed skeletons, the persistence rule on constructed frames, and MSR Action3D's
subject 3, whose tracker swaps the feet for whole recordings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from components.sensor import SensorInput
from game.config import SensorSettings, SimConfig, from_dict
from game.motion import contact as ct
from game.sensor.frame import INDEX, NUM_JOINTS, SensorFrame
from systems.sensor import SensorSystem


def skeleton(left_knee_x=0.1, right_knee_x=-0.1, left_foot_x=0.1, right_foot_x=-0.1) -> np.ndarray:
    """A standing user's 15 joints, the left side at +x (the hips 0.3 m apart, the shoulders 0.4 m)."""
    P = np.zeros((NUM_JOINTS, 3))
    P[:, 2] = 2.0
    for name, x, y in (("head", 0.0, 1.6), ("neck", 0.0, 1.45), ("torso", 0.0, 1.2),
                       ("left_shoulder", 0.2, 1.45), ("right_shoulder", -0.2, 1.45),
                       ("left_elbow", 0.25, 1.2), ("right_elbow", -0.25, 1.2),
                       ("left_hand", 0.25, 0.95), ("right_hand", -0.25, 0.95),
                       ("left_hip", 0.15, 0.95), ("right_hip", -0.15, 0.95),
                       ("left_knee", left_knee_x, 0.5), ("right_knee", right_knee_x, 0.5),
                       ("left_foot", left_foot_x, 0.08), ("right_foot", right_foot_x, 0.08)):
        P[INDEX[name], :2] = x, y
    return P


def test_feet_crossed_under_uncrossed_knees_are_swapped_labels():
    assert not ct.feet_swapped(skeleton())
    swapped = skeleton(left_foot_x=-0.1, right_foot_x=0.1)
    assert ct.feet_swapped(swapped)
    assert ct.legs_crossed(swapped)                  # held as crossed legs, as before, when not repaired
    # the whole legs crossed (knees too) are a swap of the legs, not of the feet
    assert not ct.feet_swapped(skeleton(-0.1, 0.1, -0.1, 0.1))
    # feet together, within the margin: no swap
    assert not ct.feet_swapped(skeleton(left_foot_x=-0.01, right_foot_x=0.01))
    # knees together (inside the margin) over crossed feet: nothing to tell the feet by
    assert not ct.feet_swapped(skeleton(0.01, -0.01, -0.1, 0.1))
    missing = skeleton(left_foot_x=-0.1, right_foot_x=0.1)
    missing[INDEX["left_foot"]] = np.nan
    assert not ct.feet_swapped(missing)


def test_with_feet_swapped_exchanges_the_feet_rows_only():
    P = skeleton(left_foot_x=-0.1, right_foot_x=0.1)
    C = np.linspace(0.1, 1.0, NUM_JOINTS)
    Q = np.tile([1.0, 0.0, 0.0, 0.0], (NUM_JOINTS, 1)) * np.arange(1, NUM_JOINTS + 1)[:, None]
    P2, C2, Q2 = ct.with_feet_swapped(P, C, Q)
    lf, rf = INDEX["left_foot"], INDEX["right_foot"]
    others = [j for j in range(NUM_JOINTS) if j not in (lf, rf)]
    for a, b in ((P, P2), (C, C2), (Q, Q2)):
        assert np.array_equal(b[lf], a[rf])
        assert np.array_equal(b[rf], a[lf])
        assert np.array_equal(b[others], a[others])
    assert not ct.feet_swapped(P2)
    assert ct.with_feet_swapped(P, C, None)[2] is None
    assert P[lf, 0] == -0.1                          # copies: the source's frame is untouched


def _frames(swapped_from: int, swapped_to: int, n: int, fps: float = 30.0) -> list[SensorFrame]:
    good, bad = skeleton(), skeleton(left_foot_x=-0.1, right_foot_x=0.1)
    return [SensorFrame(k / fps, bad if swapped_from <= k < swapped_to else good, np.ones(NUM_JOINTS))
            for k in range(n)]


def test_a_swap_that_lasts_is_exchanged_back_after_unswap_after_and_a_brief_one_never():
    system = SensorSystem(clock=None, settings=SensorSettings(unswap_feet=True, unswap_after=0.3))
    inp = SensorInput()
    frames = _frames(5, 25, 35)                  # 20 frames (0.67 s) swapped, from t = 5/30 s
    acted = [system._unswap(inp, f) for f in frames]  # noqa: SLF001
    repaired = [a is not f for a, f in zip(acted, frames, strict=True)]
    # held as they come for the swap's first 0.3 s (frames 5..13), exchanged back from 0.3 s on
    assert repaired == [False] * 14 + [True] * 11 + [False] * 10
    assert inp.feet_unswapped == 11
    assert all(not ct.feet_swapped(a.positions) for a in acted[14:])
    assert np.array_equal(acted[20].confidence, frames[20].confidence)
    assert acted[20].timestamp == frames[20].timestamp
    assert np.isnan(inp.feet_swapped_since)      # the swap ended
    # "lasted unswap_after": a frame exactly that long into the swap is exchanged back
    exact = SensorSystem(clock=None, settings=SensorSettings(unswap_feet=True, unswap_after=0.5))
    at = [SensorFrame(ts, skeleton(left_foot_x=-0.1, right_foot_x=0.1), np.ones(NUM_JOINTS)) for ts in (1.0, 1.25, 1.5)]
    edge = SensorInput()
    assert [exact._unswap(edge, f) is not f for f in at] == [False, False, True]  # noqa: SLF001
    back = SensorInput(feet_swapped_since=50.0)  # a source whose clock went back (a replay restarted)
    assert system._unswap(back, frames[6]) is frames[6]  # noqa: SLF001  (the swap's time starts again)
    assert back.feet_swapped_since == frames[6].timestamp
    brief = SensorInput()
    assert all(system._unswap(brief, f) is f for f in _frames(3, 11, 20))  # noqa: SLF001  (0.27 s)
    assert brief.feet_unswapped == 0


def test_the_setting_is_checked_and_read_from_a_table():
    with pytest.raises(ValueError, match="unswap_after"):
        SensorSettings(unswap_after=-0.1)
    with pytest.raises(ValueError, match="unswap_after"):
        SensorSettings(unswap_after=float("nan"))
    cfg = from_dict({"sensor": {"unswap_feet": True, "unswap_after": 0.5}})
    assert cfg.sensor.unswap_feet
    assert cfg.sensor.unswap_after == 0.5
    assert not SensorSettings().unswap_feet      # off by default (docs/contacts.md: measured, mixed)


@pytest.mark.realdata
def test_msr_subject_3s_jog_walks_only_with_its_feet_exchanged_back():
    """MSR Action3D a16_s03_e01 (jogging in place): the tracker labels the feet the other way round in
    37 of its 42 frames. Held as crossed legs, no foot lands and the walk has no decision point;
    exchanged back, its steps land and come to the verifier (which of them it accepts is the fitted
    model's, docs/recogniser.md: not what this checks)."""
    from components.contact import Contact
    from components.gesture import GestureState
    from game.sensor.formats import read_recording
    from game.sensor.replay import ReplaySource
    from game.simulation import Simulation
    from tests.conftest import shared

    seq = read_recording(shared("kinect", "msr-action3d-dev", "a16_s03_e01_skeleton3D.txt"))
    landings, dps, repaired = {}, {}, {}
    for on in (False, True):
        config = dataclasses.replace(SimConfig(), sensor=SensorSettings(unswap_feet=on))
        with Simulation(ReplaySource(seq), config=config) as sim:
            landings[on], dps[on], last = 0, 0, None
            for _ in range(int(seq.timestamps[-1] * 30) + 30):
                sim.tick()
                landings[on] += int(sim.get(Contact).landed.sum())
                w = sim.get(GestureState).states.get("walk_in_place")
                dps[on] += len(w.dps) if w is not None and w is not last else 0
                last = w
            repaired[on] = sim.get(SensorInput).feet_unswapped
    assert landings[False] == 0
    assert dps[False] == 0
    assert repaired[False] == 0
    assert landings[True] >= 3
    assert dps[True] >= 2
    assert 25 <= repaired[True] <= 37
