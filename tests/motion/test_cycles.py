"""Step-cycle preprocessing (paper §3.3.1, Table 1): contacts, cycles, units, cache, `wipnav clips`."""

from __future__ import annotations

import glob
import json
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game.cli import main
from game.errors import ClipError
from game.motion import cycles as cy
from game.motion.bvh import load_bvh, save_bvh
from game.motion.clip import DEFAULT_CLIPS, default_clip_paths, default_skeleton
from game.motion.cycles import (ContactParams, analyse_clip, analyse_file, clean_contacts, contact_events,
                                cut_cycles, detect_unit, find_feet, leg_length, load_clip_set, load_motion)
from game.motion.skeleton import Skeleton
from tests.conftest import shared


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("WIPNAV_CACHE", str(tmp_path / "cache"))


# -- cutting steps from contact events (hand-made events) --------------------------------------

def _events(**kw) -> dict:
    out = {(s, k): np.array([], dtype=float) for s in ("left", "right") for k in ("landing", "liftoff")}
    for key, times in kw.items():
        side, kind = key.split("_")
        out[(side, kind)] = np.array(times, dtype=float)
    return out


def test_a_walk_gives_alternating_left_and_right_leading_steps_with_the_trailing_toe_off_as_k1():
    ev = _events(left_landing=[10, 50], right_liftoff=[13, 53], right_landing=[30], left_liftoff=[33])
    steps = cut_cycles(ev, 60, 30.0, cyclic=False)
    assert [(s[0], list(s[1])) for s in steps] == [("left", [10, 13, 30]), ("right", [30, 33, 50])]
    assert steps[0][2] == ("left_landing", "right_liftoff", "right_landing")


def test_a_run_takes_the_lead_foot_lift_off_as_k1_because_the_other_foot_is_already_airborne():
    ev = _events(right_liftoff=[5, 27], left_landing=[10], left_liftoff=[17], right_landing=[22])
    (lead, keys, names), = cut_cycles(ev, 40, 30.0, cyclic=False)
    assert lead == "left"
    assert list(keys) == [10, 17, 22]
    assert names == ("left_landing", "left_liftoff", "right_landing")


def test_a_cyclic_clip_gives_one_step_per_landing_even_across_the_seam():
    ev = _events(left_landing=[35], right_liftoff=[38], right_landing=[15], left_liftoff=[18])
    steps = cut_cycles(ev, 40, 30.0, cyclic=True)
    assert [(s[0], list(s[1])) for s in steps] == [("right", [15, 18, 35]), ("left", [35, 38, 55])]


def test_a_second_lead_landing_before_the_other_foot_lands_is_not_a_step():
    ev = _events(left_landing=[10, 20], right_liftoff=[22], right_landing=[40])
    steps = cut_cycles(ev, 60, 30.0, cyclic=False)
    assert [list(s[1]) for s in steps] == [[20, 22, 40]]


def test_steps_longer_than_max_step_s_are_not_steps():
    ev = _events(left_landing=[0.5], right_liftoff=[10], right_landing=[70])        # 2.3 s at 30 fps
    assert cut_cycles(ev, 100, 30.0, cyclic=False) == []
    assert len(cut_cycles(ev, 100, 30.0, cyclic=False, params=ContactParams(max_step_s=3.0))) == 1


def test_a_lift_off_just_before_the_landing_counts_as_simultaneous():
    # a jog without flight or double support: right lifts 0.5 frame before the left lands
    ev = _events(right_liftoff=[9.5], left_landing=[10], left_liftoff=[31], right_landing=[30])
    (lead, keys, names), = cut_cycles(ev, 40, 30.0, cyclic=False)
    assert_allclose(keys, [10, 10 + 0.02 * 20, 30])
    assert names[1] == "right_liftoff"
    far = _events(right_liftoff=[5.0], left_landing=[10], left_liftoff=[33], right_landing=[30])
    assert cut_cycles(far, 40, 30.0, cyclic=False) == []


# -- cleaning contact labels and placing events between frames ---------------------------------

def test_clean_contacts_drops_blips_closes_short_gaps_and_keeps_runs_across_a_cyclic_seam():
    fps = 30.0
    raw = np.zeros((40, 2), dtype=bool)
    raw[5:20, 0] = True
    raw[12, 0] = False                 # a one-frame dropout inside a contact (median filter)
    raw[30, 0] = True                  # a one-frame blip in the air
    raw[:8, 1] = True                  # right: a contact across the seam of a loop ...
    raw[35:, 1] = True
    raw[20:22, 1] = True               # ... and a 2-frame (0.067 s) contact: shorter than min_run_s
    out = clean_contacts(raw, fps, ContactParams(), cyclic=True)
    assert out[5:20, 0].all()
    assert not out[20:, 0].any()
    assert not out[:5, 0].any()
    assert out[:8, 1].all()
    assert out[35:, 1].all()
    assert not out[9:34, 1].any()


def test_clean_contacts_closes_a_gap_shorter_than_min_gap():
    raw = np.zeros((60, 2), dtype=bool)
    raw[10:20, 0] = raw[24:40, 0] = True        # a 4-frame (0.13 s) gap at 30 fps: closed
    raw[10:20, 1] = raw[26:40, 1] = True        # a 6-frame (0.2 s) gap: a real swing, kept
    out = clean_contacts(raw, 30.0, ContactParams(), cyclic=False)
    assert out[10:40, 0].all()
    assert not out[21:25, 1].any()


def test_events_sit_where_the_score_crosses_one_between_frames():
    contacts = np.array([0, 0, 1, 1, 1, 0, 0], dtype=bool)[:, None].repeat(2, axis=1)
    score = np.array([3.0, 2.0, 0.5, 0.2, 0.5, 1.5, 3.0])[:, None].repeat(2, axis=1)
    ev = contact_events(contacts, score, cyclic=False)
    assert_allclose(ev[("left", "landing")], [1 + (2 - 1) / (2 - 0.5)])        # 1.667
    assert_allclose(ev[("left", "liftoff")], [4.5])
    # a contact that begins at frame 0 of a clip has no observed landing
    contacts[:2] = True
    assert len(contact_events(contacts, score, cyclic=False)[("left", "landing")]) == 0
    # but in a loop it is a run that wraps: landing before frame 0 = at the end
    contacts = np.array([1, 1, 0, 0, 0, 0, 1, 1], dtype=bool)[:, None].repeat(2, axis=1)
    ev = contact_events(contacts, np.where(contacts, 0.1, 3.0), cyclic=True)
    assert_allclose(ev[("left", "landing")], [5 + (3.0 - 1) / (3.0 - 0.1)])
    assert_allclose(ev[("left", "liftoff")], [1 + (0.1 - 1) / (0.1 - 3.0)])


# -- units and feet ------------------------------------------------------------------------------

@pytest.mark.parametrize(("leg", "unit"), [
    (0.83, "m"), (83.0, "cm"), (831.0, "mm"), (32.7, "in"), (8.3, "dm"), (2.72, "ft"),
    (14.0, "cmu"),      # CMU cgspeed BVH: 1/0.45 inch units, a 14-unit leg is 0.79 m
])
def test_units_are_detected_from_an_adult_leg_length(leg, unit):
    name, scale = detect_unit(leg)
    assert name == unit
    assert 0.6 <= leg * scale <= 1.15


def test_an_unrecognisable_leg_length_scales_to_a_typical_adult_leg():
    name, scale = detect_unit(5.0)
    assert name == "other"
    assert 5.0 * scale == pytest.approx(cy.LEG_TYPICAL)
    with pytest.raises(ClipError, match="leg length"):
        detect_unit(0.0)


def _leg_skeleton(names: list[str]) -> Skeleton:
    """hips + two legs (hip, knee, ankle, toe) named as given: [hips, l_hip, l_knee, l_ankle,
    l_toe, r_hip, r_knee, r_ankle, r_toe, *extra children of the left ankle]."""
    parents = [-1, 0, 1, 2, 3, 0, 5, 6, 7] + [3] * (len(names) - 9)
    extra = [[0, 0, 0.05]] * (len(names) - 9)
    offsets = np.array([[0, 1, 0], [0.1, 0, 0], [0, -0.4, 0], [0, -0.4, 0], [0, -0.05, 0.1],
                        [-0.1, 0, 0], [0, -0.4, 0], [0, -0.4, 0], [0, -0.05, 0.1]] + extra)
    return Skeleton(tuple(names), np.array(parents), offsets)


@pytest.mark.parametrize("names", [
    ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
     "RightToeBase"],                                                        # CMU cgspeed
    ["root", "lfemur", "ltibia", "lfoot", "ltoes", "rfemur", "rtibia", "rfoot", "rtoes"],   # CMU ASF
    ["Hips", "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L", "UpperLeg_R", "LowerLeg_R", "Foot_R",
     "Toes_R"],                                                              # Bandai
    ["Character1_Hips", "Character1_LeftUpLeg", "Character1_LeftLeg", "Character1_LeftFoot",
     "Character1_LeftToeBase", "Character1_RightUpLeg", "Character1_RightLeg", "Character1_RightFoot",
     "Character1_RightToeBase", "L_Talus_RIGMESH"],                          # MASS, with a helper joint
    ["root", "left_hip", "left_knee", "left_ankle", "left_toe", "right_hip", "right_knee", "right_ankle",
     "right_toe"],
])
def test_feet_are_found_by_name_in_every_naming_convention(names):
    feet = find_feet(_leg_skeleton(names))
    assert feet.ankle == (3, 7)
    assert feet.toe == (4, 8)
    assert feet.knee == (2, 6)
    assert feet.hip == (1, 5)
    assert feet.pelvis == 0


def test_the_default_skeleton_uses_its_toe_end_sites_and_the_root_as_pelvis():
    sk = default_skeleton()
    feet = find_feet(sk)
    assert [sk.names[i] for i in feet.ankle] == ["left_ankle", "right_ankle"]
    assert all(t is not None and t < 0 for t in feet.toe)                  # end sites
    assert feet.names(sk)["left"] == ["left_ankle", "left_ankle/End Site"]
    assert feet.pelvis == sk.index("root")
    clip = load_bvh(default_clip_paths()[0])
    assert leg_length(clip, feet) == pytest.approx(0.8314, abs=1e-3)


def test_feet_can_be_named_explicitly_and_missing_feet_are_a_cliperror():
    sk = _leg_skeleton(["pelvis", "a", "b", "c", "d", "e", "f", "g", "h"])
    with pytest.raises(ClipError, match="no left foot/ankle joint"):
        find_feet(sk, source="x.bvh")
    feet = find_feet(sk, {"left": "c", "right": ["g", "h"]})
    assert feet.ankle == (3, 7)
    assert feet.toe == (None, 8)
    with pytest.raises(ClipError, match="no joint named 'zz'"):
        find_feet(sk, {"left": "zz", "right": "g"})
    with pytest.raises(ClipError, match="needs a knee and a hip"):
        find_feet(sk, {"left": "a", "right": "g"})


# -- the default clip set (shipped; no ../shared needed) --------------------------------------

@pytest.fixture(scope="module")
def default_analyses():
    return [analyse_clip(load_motion(p), name) for p, name in zip(default_clip_paths(), DEFAULT_CLIPS,
                                                                     strict=True)]


def test_each_default_clip_gives_one_left_and_one_right_leading_cycle(default_analyses):
    for a in default_analyses:
        assert sorted(c.lead for c in a.cycles) == ["left", "right"], a.file
        assert a.unit == "m"
        assert a.clip.loop
        for c in a.cycles:
            k0, k1, k2 = c.key_times
            assert k0 < k1 < k2
            assert 0 <= k0 < a.clip.period
            assert c.start_frame == round(k0)
            assert c.end_frame == round(k2)
            assert c.duration_s == pytest.approx((k2 - k0) / a.clip.fps)
        # the two steps make the stride: together they last one loop
        total = sum(c.duration_s for c in a.cycles)
        assert total == pytest.approx(a.clip.duration, abs=1.0 / a.clip.fps)


def test_default_walks_go_0_98_and_the_run_3_56_metres_per_second(default_analyses):
    speeds = {a.file: [c.speed_mps for c in a.cycles] for a in default_analyses}
    for name in ("humanoid3d_walk.bvh", "walker/0walk_forward.bvh"):
        assert_allclose(speeds[name], 0.98, rtol=0.03)
    assert_allclose(speeds["humanoid3d_run.bvh"], 3.56, rtol=0.03)


def test_turn_rates_are_positive_to_the_left_and_match_the_loop_turn(default_analyses):
    for a in default_analyses:
        rates = [c.turn_rate for c in a.cycles]
        assert_allclose(rates, a.clip.loop_transform.yaw / a.clip.duration, rtol=1e-9)
        if "turn_left" in a.file:
            assert min(rates) > 0.3
        elif "turn_right" in a.file:
            assert max(rates) < -0.3
        elif "walk" in a.file:
            assert max(abs(r) for r in rates) < 0.1


def test_a_turn_left_clip_really_curves_toward_the_characters_left(default_analyses):
    a = next(a for a in default_analyses if a.file == "walker/turn_left1.bvh")
    root = a.clip.root_positions
    # faces +Z with its left at +X: turning left bends the path toward +X
    assert root[-1, 0] - root[0, 0] > 0.3


def test_a_cycle_gives_its_frames_rotations_and_root_positions(default_analyses):
    a = default_analyses[0]
    c = a.cycles[1]                                           # runs past the end of the loop
    assert c.end_frame > a.clip.num_frames - 1
    n = c.end_frame - c.start_frame + 1
    assert c.rotations().shape == (n, 13, 4)
    assert c.local_positions().shape == (n, 13, 3)
    root = c.root_positions()
    travel = np.linalg.norm((root[-1] - root[0])[[0, 2]])
    assert travel == pytest.approx(c.speed_mps * (c.end_frame - c.start_frame) / c.fps, rel=0.1)
    r, p = c.sample(c.key_times[0])
    r2, p2 = a.clip.sample(c.key_times[0])
    assert_allclose(p, p2)
    record = c.to_json()
    assert list(record)[:6] == ["file", "lead", "start_frame", "end_frame", "duration_s", "speed_mps"]


def test_load_clip_set_without_paths_is_the_default_set():
    cycles = load_clip_set()
    assert len(cycles) == 14
    assert {c.file for c in cycles} == {f"assets/motions/{n}" for n in DEFAULT_CLIPS}
    assert all(c.clip.loop for c in cycles)


# -- the cache -----------------------------------------------------------------------------------

def test_the_second_load_comes_from_the_cache_and_a_corrupt_entry_is_rebuilt(tmp_path, monkeypatch):
    path = default_clip_paths()[0]
    first = analyse_file(path)
    entries = list((tmp_path / "cache").glob("cycles-*.npz"))
    assert len(entries) == 1

    def boom(*_a, **_k):
        raise AssertionError("recomputed instead of using the cache")

    monkeypatch.setattr(cy, "analyse_clip", boom)
    second = analyse_file(path)
    assert [c.key_times.tolist() for c in second.cycles] == [c.key_times.tolist() for c in first.cycles]
    assert [c.speed_mps for c in second.cycles] == [c.speed_mps for c in first.cycles]
    assert_allclose(second.clip.rotations, first.clip.rotations)
    assert second.clip.loop
    assert second.clip.skeleton.names == first.clip.skeleton.names
    assert_allclose(second.cycles[1].root_positions(), first.cycles[1].root_positions())

    for garbage in (b"not a zip file", entries[0].read_bytes()[:200]):
        entries[0].write_bytes(garbage)
        with pytest.raises(AssertionError, match="recomputed"):
            analyse_file(path)                                 # corrupt: ignored, recomputed
    monkeypatch.undo()
    monkeypatch.setenv("WIPNAV_CACHE", str(tmp_path / "cache"))
    rebuilt = analyse_file(path)
    assert [c.speed_mps for c in rebuilt.cycles] == [c.speed_mps for c in first.cycles]
    assert cy._load_cache(entries[0]).cycles[0].lead == first.cycles[0].lead     # a good entry again


def test_the_cache_key_changes_with_parameters_and_content(tmp_path):
    src = default_clip_paths()[0]
    copy = tmp_path / "walk.bvh"
    copy.write_bytes(src.read_bytes())
    keys = {cy._cache_key(copy, "auto", None, ContactParams(), None),
            cy._cache_key(copy, 0.5, None, ContactParams(), None),
            cy._cache_key(copy, "auto", None, ContactParams(toe_speed=0.9), None),
            cy._cache_key(copy, "auto", None, ContactParams(), True)}
    copy.write_bytes(src.read_bytes() + b"\n")
    keys.add(cy._cache_key(copy, "auto", None, ContactParams(), None))
    assert len(keys) == 5


# -- `wipnav clips` ------------------------------------------------------------------------------

def test_clips_json_prints_exactly_the_documented_record(capsys):
    assert main(["clips", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["cycles", "clips"]
    assert len(doc["cycles"]) == 14
    types = {"file": str, "lead": str, "start_frame": int, "end_frame": int, "duration_s": float,
             "speed_mps": float}
    for c in doc["cycles"]:
        for key, t in types.items():
            assert isinstance(c[key], t), key
        assert c["lead"] in ("left", "right")
        assert c["end_frame"] > c["start_frame"]
    assert {c["file"] for c in doc["cycles"]} == {f"assets/motions/{n}" for n in DEFAULT_CLIPS}
    assert [c["file"] for c in doc["clips"]] == [f"assets/motions/{n}" for n in DEFAULT_CLIPS]
    assert all(0.0 < c["foot_sliding_mps"] < 0.5 for c in doc["clips"])


def test_clips_table_is_like_the_papers_table_1(capsys):
    assert main(["clips"]) == 0
    out = capsys.readouterr().out
    first = r"^\s+1\s+(left|right)-leading\s+0\.9\d\d\s+assets/motions/humanoid3d_walk\.bvh"
    assert re.search(first, out, re.M)
    assert "14 cycles (7 left-leading, 7 right-leading) from 7 file(s)" in out
    assert out.count("-leading") >= 14


def test_clips_with_a_given_scale_and_a_bad_file(tmp_path, capsys):
    cm = tmp_path / "run_cm.bvh"                   # the shipped run in centimetres, not a loop
    save_bvh(cm, load_bvh(default_clip_paths()[-1]).scaled(100.0))
    assert main(["clips", "--json", "--loop", "yes", str(cm)]) == 0
    auto = json.loads(capsys.readouterr().out)["cycles"]
    assert {c["unit"] for c in auto} == {"cm"}
    assert main(["clips", "--json", "--loop", "yes", "--scale", "0.01", str(cm)]) == 0
    given = json.loads(capsys.readouterr().out)["cycles"]
    assert {c["unit"] for c in given} == {"given"}
    assert [c["speed_mps"] for c in given] == [c["speed_mps"] for c in auto]
    assert_allclose([c["speed_mps"] for c in given], 3.56, rtol=0.03)
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT x\n{\n")
    assert main(["clips", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"wipnav: {bad}:")
    assert main(["clips", "--feet", "nope,nada", str(default_clip_paths()[0])]) == 2
    assert "no joint named 'nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["clips", "--scale", "big"])
    assert info.value.code == 2


# -- real mocap (../shared; skipped with a reason without it) ------------------------------------

def _pelvis_speed(a, cycles) -> float:
    """Mean horizontal pelvis speed over the span the cycles cover, from the positions alone."""
    g = a.clip.global_positions()[:, a.feet.pelvis, :]
    i0 = int(round(min(c.key_times[0] for c in cycles)))
    i1 = int(round(max(c.key_times[2] for c in cycles)))
    path = np.linalg.norm(np.diff(g[i0:i1 + 1][:, [0, 2]], axis=0), axis=1).sum()
    return float(path / ((i1 - i0) / a.clip.fps))


def _weighted_speed(cycles) -> float:
    w = np.array([c.duration_s for c in cycles])
    return float(np.sum(w * [c.speed_mps for c in cycles]) / w.sum())


# SOURCES.md: mean root speeds of the Bandai dataset-2 walks
BANDAI_WALK = {"elderly": 0.71, "exhausted": 0.95, "normal": 1.09, "active": 1.39}


@pytest.mark.realdata
@pytest.mark.parametrize("style", sorted(BANDAI_WALK))
def test_bandai_walks_give_several_cycles_of_both_leads_at_the_takes_speed(style):
    folder = shared("mocap", "bandai", "dataset-2")
    takes = sorted(glob.glob(str(folder / f"dataset-2_walk_{style}_*.bvh")))
    assert len(takes) == 6
    speeds = []
    for take in takes:
        a = analyse_clip(load_motion(take), take)
        assert a.unit == "cm"
        leads = [c.lead for c in a.cycles]
        assert leads.count("left") >= 4
        assert leads.count("right") >= 4
        assert _weighted_speed(a.cycles) == pytest.approx(_pelvis_speed(a, a.cycles), rel=0.05)
        assert all(0.15 < c.duration_s < 1.0 for c in a.cycles)
        assert all(abs(c.turn_rate) < 0.5 for c in a.cycles)           # straight walks
        speeds.append(_weighted_speed(a.cycles))
    assert np.mean(speeds) == pytest.approx(BANDAI_WALK[style], rel=0.08)


@pytest.mark.realdata
def test_bandai_runs_give_cycles_of_both_leads_with_flight_keys():
    folder = shared("mocap", "bandai", "dataset-2")
    for take in sorted(glob.glob(str(folder / "dataset-2_run_normal_*.bvh"))):
        a = analyse_clip(load_motion(take), take)
        leads = [c.lead for c in a.cycles]
        assert "left" in leads
        assert "right" in leads
        assert _weighted_speed(a.cycles) == pytest.approx(_pelvis_speed(a, a.cycles), rel=0.06)
        # a run: the trailing foot is airborne when the lead lands, so k1 is the lead's lift-off
        assert sum(c.key_events[1] == f"{c.lead}_liftoff" for c in a.cycles) >= len(a.cycles) - 1


@pytest.mark.realdata
@pytest.mark.parametrize(("rel", "unit"), [("cmu/12_01.bvh", "cmu"), ("cmu/16_15.bvh", "cm")])
def test_cmu_walks_are_cut_into_cycles_in_the_right_units(rel, unit):
    a = analyse_clip(load_motion(shared("mocap", *rel.split("/"))), rel)
    assert a.unit == unit
    assert 0.7 < leg_length(a.clip, a.feet) < 1.0
    leads = [c.lead for c in a.cycles]
    assert leads.count("left") >= 2
    assert leads.count("right") >= 2
    assert _weighted_speed(a.cycles) == pytest.approx(_pelvis_speed(a, a.cycles), rel=0.05)


@pytest.mark.realdata
def test_mass_walk_one_stride_gives_a_cycle():
    a = analyse_clip(load_motion(shared("mocap", "mass", "walk.bvh")), "walk.bvh")
    assert a.unit == "cm"
    assert [s.names(a.clip.skeleton) for s in [a.feet]][0]["left"][0] == "Character1_LeftFoot"
    assert len(a.cycles) >= 1
    assert _weighted_speed(a.cycles) == pytest.approx(_pelvis_speed(a, a.cycles), rel=0.05)


@pytest.mark.realdata
@pytest.mark.parametrize("name", DEFAULT_CLIPS)
def test_the_deepmimic_json_and_its_shipped_bvh_give_the_same_cycles(name):
    src = shared("mocap", "pybullet-deepmimic", *(name[:-4] + ".txt").split("/"))
    from_json = load_clip_set([src])
    from_bvh = load_clip_set([default_clip_paths()[DEFAULT_CLIPS.index(name)]])
    assert [c.lead for c in from_json] == [c.lead for c in from_bvh]
    for a, b in zip(from_json, from_bvh, strict=True):
        assert_allclose(a.key_times, b.key_times, atol=0.05)
        assert a.speed_mps == pytest.approx(b.speed_mps, rel=5e-3)
        assert a.turn_rate == pytest.approx(b.turn_rate, abs=1e-3)


def test_a_clips_foot_sliding_is_zhangs_measure_of_its_ankles_as_captured():
    """cycles.clip_foot_sliding: metrics.foot_sliding of the clip's ankles over one loop (the loop's
    first frame after its last, so every frame has its speed), re-grounded as the splice plays it.
    The shipped walk: its left ankle's landing jumps 9 cm in one frame 3 mm over the floor, about
    a third of its figure; with the loop's wrap-around frame its right ankle's counts too (0.056
    m/s without it)."""
    from game.motion import blend, kinematics, metrics
    from game.motion.cycles import analyse_set, clip_foot_sliding

    walk = analyse_set(None)[0]
    clip = walk.clip
    assert clip.loop
    got = clip_foot_sliding(walk)
    rot, pos = clip.sample(np.arange(clip.period + 1, dtype=float))
    _, g = kinematics.forward(rot, pos, clip.skeleton.parents, clip.skeleton.levels)
    feet = list(walk.feet.ankle)
    sole = g[:, feet].copy()
    sole[..., 1] -= np.median(blend.ankle_level(g, tuple(feet)))
    v = np.linalg.norm(np.diff(sole[..., [0, 2]], axis=0), axis=-1) * clip.fps
    h = sole[1:, :, 1]
    by_hand = np.mean(np.where(h < 0.025, v * (2.0 - 2.0 ** (h / 0.025)), 0.0))
    assert got == pytest.approx(by_hand, rel=1e-12)
    assert 0.08 < got < 0.095
    one_loop_less = metrics.foot_sliding(sole[:-1], 1.0 / clip.fps)
    assert one_loop_less < 0.7 * got
