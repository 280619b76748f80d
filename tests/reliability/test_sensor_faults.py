"""Sensor faults through the whole Simulation (game.faults): the game keeps running with finite
poses; navigation stops within 0.5 s when the user is lost and starts again when they are back;
no fault starts navigation by itself. On a real walking-in-place recording and a real waving one
(Kinder-Gator), and on the virtual performer walking, standing and walking out of view.

`wipnav faults` runs the full matrix (every fault in every context) for docs/reliability.md.
"""

from __future__ import annotations

import math

import pytest

from game.faults import (FAULT_CASES, Fault, FaultySource, every, measure, performer_context, recording_context,
                         run_case, run_trace)
from tests.conftest import shared

CASES = {c.name: c for c in FAULT_CASES}
LOSS = [c for c in FAULT_CASES if c.loses_user and not c.performer_leave]
INJECTED = [c for c in FAULT_CASES if not c.performer_leave]
# faults of the clock, and a blink shorter than the loss threshold, must not interrupt walking
HARMLESS = ["dropout 0.15 s", "timestamp jump +5 s", "timestamp jump -2 s", "timestamp repeats 1 s"]
STOP_WITHIN = 0.5      # s (issue 8)


@pytest.fixture(scope="module")
def real_walk():
    return recording_context("p565 walk", shared("kinect", "kinder-gator-dev", "Adults",
                                                 "POSE-p565_17-Walk-in-place-1469182674379.csv"), walking=True)


@pytest.fixture(scope="module")
def real_wave():
    return recording_context("p103 wave", shared("kinect", "kinder-gator-dev", "Children",
                                                 "POSE-p103_03-Wave-your-hand-1455370172442.csv"), walking=False)


def _ran_cleanly(o) -> None:
    assert o.error == ""
    assert o.nonfinite == 0


@pytest.mark.realdata
@pytest.mark.parametrize("case", LOSS, ids=lambda c: c.name)
def test_losing_the_user_stops_navigation_within_half_a_second_and_walking_resumes(real_walk, case):
    o = run_case(case, real_walk)
    _ran_cleanly(o)
    assert o.navigating_at_fault
    assert 0.0 <= o.stopped_after <= STOP_WITHIN, o
    assert o.tracked_again
    assert math.isfinite(o.resumed_after), o                     # walking recognised after the return


@pytest.mark.realdata
@pytest.mark.parametrize("case", [c for c in INJECTED if not c.loses_user], ids=lambda c: c.name)
def test_faults_that_keep_the_user_keep_the_game_running(real_walk, case):
    o = run_case(case, real_walk)
    _ran_cleanly(o)
    assert o.navigating_at_fault
    if case.name in HARMLESS:
        assert not math.isfinite(o.stopped_after), o             # kept walking
    elif math.isfinite(o.stopped_after):
        assert math.isfinite(o.resumed_after), o                 # an interruption, not the end


@pytest.mark.realdata
@pytest.mark.parametrize("case", INJECTED, ids=lambda c: c.name)
def test_no_fault_starts_navigation_on_a_waving_user(real_wave, case):
    o = run_case(case, real_wave)
    _ran_cleanly(o)
    assert o.starts == 0, o


def test_performer_walking_dropout_stops_then_walks_again():
    o = run_case(CASES["dropout 1 s"], performer_context("performer walking", True, seconds=12.0, fault_at=6.0))
    _ran_cleanly(o)
    assert o.navigating_at_fault
    assert o.stopped_after <= STOP_WITHIN
    assert o.resumed_after < 2.5


def test_performer_standing_through_every_kind_of_fault_never_walks():
    """One standing performer (waving, posing, turning the torso) with every fault kind, again and again."""
    kinds = [("dropout", 0.6, {}), ("nan_joints", 0.4, {}), ("nan_all", 0.4, {}), ("freeze", 0.6, {}),
             ("foot_swap", 0.3, {}), ("spike", 0.1, {"joints": ("right_foot",)}), ("facing_flip", 0.5, {}),
             ("time_jump", 0.1, {"offset": 3.0}), ("time_repeat", 0.5, {}), ("confidence_drop", 0.5, {})]
    faults = [f for k, (kind, d, kw) in enumerate(kinds) for f in every(kind, 0.6 + 0.13 * k, 1.4, 15.0, d, **kw)]
    faults.append(Fault("out_of_view", 9.0, 1.5))
    ctx = performer_context("performer standing", False)
    trace = run_trace(FaultySource(ctx.make([]), faults, seed=2), 16.0)
    o = measure(trace, faults, case="all faults", context=ctx.name, walking=False)
    _ran_cleanly(o)
    assert len(trace) == 480
    assert o.starts == 0
    assert o.tracked_again


def test_performer_walks_out_of_view_and_back():
    o = run_case(CASES["walks out of view and back (performer)"], performer_context("performer walking", True))
    _ran_cleanly(o)
    assert math.isfinite(o.loss_at)
    assert o.stopped_after <= STOP_WITHIN                       # not navigating while out of view
    assert o.tracked_again
    assert math.isfinite(o.resumed_after)                        # walking recognised after the return


@pytest.mark.realdata
def test_foot_swaps_do_not_turn_a_few_real_weight_shifts_into_walking():
    # fixed in the recogniser (issue 4): crossed-leg frames are held by ContactSystem, and a swing with
    # a swap in it is never a strong step (the filter's transition frames showed the other leg's height)
    ctx = recording_context("p106 raise hand", shared("kinect", "kinder-gator-dev", "Children",
                                                       "POSE-p106_01-Raise-your-hand-1455361122579.csv"), walking=False)
    case = CASES["left/right foot swap 0.3 s"]
    starts = [run_case(case, ctx, seed=seed).starts for seed in (0, 1, 3)]
    assert starts == [0, 0, 0]


@pytest.mark.realdata
def test_a_facing_flip_does_not_turn_the_walking_character(real_walk):
    """NiTE's front/back confusion turns the skeleton 180 degrees for a few frames: the heading
    must not follow (before the guard: up to 55 degrees of turn in the fault matrix)."""
    o = run_case(CASES["180° facing flip 0.5 s"], real_walk)
    _ran_cleanly(o)
    assert o.starts == 0 or o.navigating_at_fault
    assert math.degrees(o.heading_change) < 10.0
    p = run_case(CASES["180° facing flip 0.5 s"], performer_context("performer walking", True, seconds=12.0,
                                                                     fault_at=6.0))
    _ran_cleanly(p)
    assert p.navigating_at_fault
    assert math.degrees(p.heading_change) < 10.0
