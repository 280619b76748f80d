"""SpliceSystem, LocomotionSystem and FootLockSystem: one system in a fresh world (Bevy style), then
headless Simulations with the virtual performer for the figures of issue 5 (SPEC §4).

Scenario figures print with `pytest -s`; docs/splicing.md quotes them.
"""

from __future__ import annotations

import dataclasses

import esper
import numpy as np
import pytest

from components.character import Character
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose, Pose
from components.puppet import Puppet
from components.splice import FootLock, Gait, Motion, SpliceState
from game.character import default_character
from game.config import FootLockSettings, LocomotionSettings, SimConfig, SpliceSettings
from game.motion import metrics, quat
from game.motion.splice import library_for
from systems.footlock import FootLockSystem
from systems.locomotion import LocomotionSystem
from systems.splice import SpliceSystem
from tests.conftest import shared
from tests.systems import splice_scenarios as sc

DT = 1 / 30
CADENCE = 1.6          # steps/s: the performer's (and Kinder-Gator's) normal in-place pace
WALK = ("walk", {"cadence": CADENCE})


@pytest.fixture(scope="module")
def spec():
    return default_character()


def _puppet(spec) -> Puppet:
    j = len(spec.skeleton)
    rest = quat.identity((j,))
    return Puppet(rest, spec.plan.p0.copy(), rest.copy(), spec.skeleton.rest_positions())


def _entity(spec, nav: Navigation) -> int:
    return esper.create_entity(_puppet(spec), nav, Gait(), Pose(quat.identity((len(spec.skeleton),))),
                               SpliceState(), Motion(library_for(spec)), Locomotion())


def test_splice_system_passes_the_puppet_through_when_not_navigating(world, spec):
    ent = _entity(spec, Navigation())
    esper.add_processor(SpliceSystem(SpliceSettings()))
    esper.process(DT)
    pose, puppet = esper.component_for_entity(ent, Pose), esper.component_for_entity(ent, Puppet)
    np.testing.assert_array_equal(pose.rotations, puppet.rotations)
    assert esper.component_for_entity(ent, Gait).weight == 0.0


def test_splice_system_blends_the_lower_body_in_over_transition_s_and_keeps_the_upper(world, spec):
    nav = Navigation(gesture="walk_in_place", gait="walk", target_speed=1.0, cadence=1.6)
    ent = _entity(spec, nav)
    # the ramp itself: not lengthened by the poses' travel (transition_max_s) nor held back (the
    # governor); those have their own tests
    esper.add_processor(SpliceSystem(SpliceSettings(transition_s=0.3, transition_max_s=0.3, transition_governor=False)))
    weights = []
    for _ in range(12):
        esper.process(DT)
        weights.append(esper.component_for_entity(ent, Gait).weight)
    assert 0.0 < weights[0] < 0.1
    assert weights[8] == pytest.approx(1.0)
    assert np.all(np.diff(weights) >= 0)
    pose, puppet = esper.component_for_entity(ent, Pose), esper.component_for_entity(ent, Puppet)
    lower = spec.lower_body.copy()
    lower[0] = False
    np.testing.assert_array_equal(pose.rotations[~spec.lower_body], puppet.rotations[~spec.lower_body])
    assert np.max(quat.angle_between(pose.rotations[lower], puppet.rotations[lower])) > 0.1
    gait = esper.component_for_entity(ent, Gait)
    assert gait.gait == "walk"
    assert gait.clip_speed > 0.5
    assert gait.root_delta[2] > 0


def _fade_in(spec, settings: SpliceSettings, ticks: int) -> tuple[list, list]:
    """A fade in from a still rest puppet, in a world of its own: the weights, and per tick the
    blended legs' largest turn over the bound SpliceSystem keeps them within (the mocap's 99th
    percentile at the playback rate; the puppet stands still)."""
    name = f"fade-in-{id(settings)}"
    esper.switch_world(name)
    try:
        nav = Navigation(gesture="walk_in_place", gait="walk", target_speed=1.0, cadence=1.6)
        ent = _entity(spec, nav)
        puppet = esper.component_for_entity(ent, Puppet)       # the user's knees up, bent 100 deg
        puppet.rotations = puppet.rotations.copy()
        puppet.rotations[spec.knees] = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(100.0))
        esper.add_processor(SpliceSystem(settings))
        lib = esper.component_for_entity(ent, Motion).library
        standing = dataclasses.replace(nav, gesture="", gait="")
        esper.add_component(ent, standing)
        esper.process(DT)                                       # a tick of puppetry first
        esper.add_component(ent, nav)
        legs = [esper.component_for_entity(ent, Pose).rotations[lib.joints].copy()]
        weights, ratios = [], []
        for _ in range(ticks):
            esper.process(DT)
            gait = esper.component_for_entity(ent, Gait)
            weights.append(gait.weight)
            legs.append(esper.component_for_entity(ent, Pose).rotations[lib.joints].copy())
            turn = quat.angle_between(legs[-1], legs[-2]) / DT
            ratios.append(float(np.max(turn / (lib.reference(gait.gait)[:-1] * max(gait.rate, 1.0)))))
    finally:
        esper.switch_world("default")
        esper.delete_world(name)
    return weights, ratios


def test_a_fade_in_too_quick_for_the_legs_is_held_back_and_still_ends(spec):
    """A 0.07 s fade from bent knees to walking would swing the legs at several times the
    mocap's 99th-percentile speed: the governed weight takes longer, within that speed, and still
    reaches walking (held back transition_hold_s at most)."""
    quick = {"transition_s": 0.07, "transition_max_s": 0.07}
    weights, ratios = _fade_in(spec, SpliceSettings(**quick, transition_governor=False), 20)
    assert max(ratios) > 2.0                        # the ramp's own: 2.2x the mocap's speed
    assert weights[2] == 1.0
    settings = SpliceSettings(**quick)
    weights, ratios = _fade_in(spec, settings, 20)
    assert max(ratios) <= 1.0                       # governed: within it (0.91 at most)
    done = weights.index(1.0)
    assert 2 < done <= round((0.07 + settings.transition_hold_s) / DT)
    assert np.all(np.diff(weights[:done + 1]) > 0.0)    # held back, never stalled


def test_a_gait_switch_back_during_the_crossfade_turns_it_round_without_a_jump(world, spec):
    """Walking, then the run asked for 4 ticks, then the walk again: the crossfade from the walk
    starts, and the switch back turns it round from where it stood (4 ticks back to the walk, not
    the whole 0.4 s); no tick over both switches turns a leg joint faster than the faster gait's
    own 99th percentile (0.77 of it at most: the run's legs coming in)."""
    nav = Navigation(gesture="walk_in_place", gait="walk", target_speed=1.0, cadence=1.6)
    ent = _entity(spec, nav)
    esper.add_processor(SpliceSystem(SpliceSettings(transition_governor=False)))
    lib = esper.component_for_entity(ent, Motion).library
    legs, fades, rates = [], [], []

    def tick(n: int) -> None:
        for _ in range(n):
            esper.process(DT)
            gait = esper.component_for_entity(ent, Gait)
            legs.append(esper.component_for_entity(ent, Pose).rotations[lib.joints].copy())
            fades.append(gait.crossfade)
            rates.append(gait.rate)

    tick(30)
    esper.add_component(ent, dataclasses.replace(nav, gesture="run_in_place", gait="run", target_speed=3.0,
                                                 cadence=2.5))
    tick(4)
    esper.add_component(ent, nav)
    tick(14)
    assert fades[:30] == [""] * 30
    assert fades[30:34] == ["walk"] * 4                 # from the walk, toward the run
    # turned round: from the run back to the walk, as far as it had come (4 ticks; the 4th all walk)
    assert fades[34:37] == ["run"] * 3
    assert fades[37:] == [""] * len(fades[37:])
    assert esper.component_for_entity(ent, Gait).gait == "walk"
    bound = np.maximum(lib.reference("walk"), lib.reference("run"))[:-1] * DT
    ratios = [float(np.max(quat.angle_between(legs[k - 1], legs[k]) / (bound * max(rates[k], 1.0))))
              for k in range(30, 45)]
    assert max(ratios) <= 1.0, np.round(ratios, 2)


def test_locomotion_system_turns_the_clip_motion_onto_the_heading_and_stops_at_walls(world, spec):
    from game.level.level import load_level

    level = load_level("wall")
    loc = Locomotion(position=np.array([0.0, 0.0, -0.6]), heading=0.0)
    gait = Gait(weight=1.0, gait="walk", root_delta=np.array([0.0, 0.0, 0.05]), pelvis_position=np.array([0, 0.9, 0]))
    pose = Pose(quat.identity((len(spec.skeleton),)), np.zeros(3))
    esper.create_entity(pose, _puppet(spec), Navigation(gesture="walk_in_place", gait="walk", target_speed=1.5),
                        gait, loc)
    esper.add_processor(LocomotionSystem(LocomotionSettings(), level))
    for _ in range(20):
        gait.root_delta = np.array([0.0, 0.0, 0.05])
        esper.process(DT)
        assert level.penetration(loc.position, 0.25) < 1e-6
    assert loc.position[2] == pytest.approx(-0.15 - 0.25, abs=0.01)     # the wall's face less the radius
    assert loc.collided
    assert loc.blocked
    assert pose.root_position[1] == pytest.approx(0.9)


def _locking(spec, hips: float = 0.3, knees: float = -0.6, rise: float = 0.0, **gait) -> tuple[int, Pose, Gait]:
    """A character for FootLockSystem alone, in the current world: its hips and knees bent by these
    angles (rad, about X; the default leaves the legs slack to reach), its root `rise` (m) over the
    plan's start, the lower body fully from mocap (Gait(weight=1, **gait)). (entity, pose, gait)."""
    sk = spec.skeleton
    j = len(sk)
    rot = quat.identity((j,))
    rot[spec.hips] = quat.from_axis_angle(np.array([1.0, 0, 0]), hips)
    rot[spec.knees] = quat.from_axis_angle(np.array([1.0, 0, 0]), knees)
    pose = Pose(rot, spec.plan.p0 + np.array([0.0, rise, 0.0]))
    g = Gait(weight=1.0, **gait)
    ent = esper.create_entity(sk, pose, GlobalPose(quat.identity((j,)), np.zeros((j, 3))), FootLock(), g,
                              Character("t", spec.feet, spec.hips, spec.knees, spec.sole_height, spec.lower_body))
    return ent, pose, g


def test_footlock_system_holds_a_planted_foot_while_the_body_moves_on(world, spec):
    sk = spec.skeleton
    ent, pose, _ = _locking(spec, plants=np.array([True, False]))
    esper.add_processor(FootLockSystem(FootLockSettings()))
    esper.process(DT)
    planted = esper.component_for_entity(ent, GlobalPose).positions[spec.feet].copy()
    for k in range(1, 4):                 # the body moves on
        pose.root_position = spec.plan.p0 + np.array([0.0, 0.0, 0.02 * k])
        esper.process(DT)
    feet = esper.component_for_entity(ent, GlobalPose).positions[spec.feet]
    np.testing.assert_allclose(feet[0, [0, 2]], planted[0, [0, 2]], atol=1e-6)   # held
    assert feet[1, 2] - planted[1, 2] == pytest.approx(0.06, abs=1e-6)           # free foot follows
    gp = esper.component_for_entity(ent, GlobalPose)
    bones = np.linalg.norm(gp.positions[1:] - gp.positions[sk.parents[1:]], axis=-1)
    rest = np.linalg.norm(sk.offsets[1:], axis=-1)
    np.testing.assert_allclose(bones, rest, atol=1e-9)



@pytest.mark.parametrize(("gait", "landing", "locks"), [
    ({"gait": "walk"}, (True, False), (True, False)),      # the tick before the clip plants the left foot
    ({"gait": "walk"}, (False, False), (False, False)),    # not landing next tick: left to the animation
    ({"gait": "run"}, (True, True), (False, False)),       # the run is left as it was
    ({"gait": "walk", "crossfade": "run"}, (True, True), (False, False)),   # a crossfade's mixed feet dip and rise
])
def test_the_touch_down_lock_holds_a_walking_foot_coming_down_on_the_tick_before_its_plant(world, spec, gait,
                                                                                        landing, locks):
    ent, pose, g = _locking(spec, 0.0, 0.0, rise=0.01, **gait)                     # soles 1 cm up
    esper.add_processor(FootLockSystem(FootLockSettings()))
    esper.process(DT)
    assert not esper.component_for_entity(ent, FootLock).locked.any()
    g.landing = np.array(landing)
    pose.root_position = spec.plan.p0 + np.array([0.0, 0.005, 0.03])    # coming down (and forward)
    esper.process(DT)
    assert esper.component_for_entity(ent, FootLock).locked.tolist() == list(locks)



def test_gait_landing_foretells_the_walks_plants_a_tick_ahead():
    """Gait.landing (the touch-down lock's lookahead) on `straight`'s steady walking: it names a foot
    the blend does not plant yet, and nearly every plant that begins was named on the tick before
    (the rest follow a rate change or a re-sync between the two ticks)."""
    from game.scenario import load_scenario, run_scenario

    rows = []
    run_scenario(load_scenario("straight"), on_tick=lambda sim: rows.append(
        (sim.get(Gait).plants.copy(), sim.get(Gait).landing.copy(), sim.get(Gait).weight)))
    plants = np.array([p for p, _, _ in rows])
    landing = np.array([n for _, n, _ in rows])
    steady = np.array([w for _, _, w in rows]) >= 1.0
    assert not (landing & plants).any()
    begins = plants[1:] & ~plants[:-1] & (steady[1:] & steady[:-1])[:, None]
    assert begins.sum() >= 40
    assert (landing[:-1] & begins).sum() >= 0.9 * begins.sum()
    assert (landing[:-1] & ~begins & steady[:-1, None]).sum() <= 0.1 * begins.sum()     # and little else

def test_footlock_system_lifts_a_sole_below_the_ground_onto_the_floor_by_bending_the_knee(world, spec):
    sk = spec.skeleton
    ent, pose, _ = _locking(spec)
    # (no touch-down lock: the ground contact alone, for a foot no lock holds)
    esper.add_processor(FootLockSystem(FootLockSettings(touch_height=0.0)))
    esper.process(DT)
    gp = esper.component_for_entity(ent, GlobalPose)
    rest = gp.positions[spec.feet].copy()
    sole = rest[:, 1] - spec.sole_height
    for depth in (0.005, 0.04):           # the pelvis sinks: the animated soles 0.5 and 4 cm into the ground
        pose.root_position = spec.plan.p0 - np.array([0.0, depth + sole.max(), 0.0])
        esper.process(DT)
        feet = gp.positions[spec.feet]
        got = feet[:, 1] - spec.sole_height
        assert np.all(got < 0.0)                                          # eased in, not snapped up
        assert np.all(got >= -FootLockSettings().ground_allowance)
        np.testing.assert_allclose(feet[:, [0, 2]], rest[:, [0, 2]], atol=1e-3)   # lifted, not moved
        assert not esper.component_for_entity(ent, FootLock).locked.any()
        bones = np.linalg.norm(gp.positions[1:] - gp.positions[sk.parents[1:]], axis=-1)
        np.testing.assert_allclose(bones, np.linalg.norm(sk.offsets[1:], axis=-1), atol=1e-9)
    pose.root_position = spec.plan.p0.copy()                  # above the ground again: the animation
    esper.process(DT)
    np.testing.assert_allclose(gp.positions[spec.feet], rest, atol=1e-12)


# -- scenarios ------------------------------------------------------------------------------------

def _report(name: str, f: dict) -> None:
    keys = ("skate_spec", "skate_planted", "drift_cm", "speed_rmse", "speed_rmse_stride", "speed_mean",
            "target_mean", "upper_deg", "phase_median_frames", "phase_detected_frames", "transition_ratio",
            "seam_ratio", "penetrations", "distance")
    print(f"\n{name}: " + ", ".join(f"{k}={f[k]:.3f}" for k in keys if k in f))


@pytest.fixture(scope="module")
def straight_run(spec):
    # to 10.5 s: the fade back to puppetry after the stop is in the transition figures
    return sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 10.5, character=spec)


@pytest.fixture(scope="module")
def straight(spec, straight_run):
    return sc.figures(straight_run, until=8.9), sc.mocap_skating(spec)


def _check_walk(f: dict, own_skating: float) -> None:
    assert f["upper_deg"] <= 0.5                          # upper body = retargeted sensor joints
    assert f["skate_planted"] <= 0.005                    # planted feet do not slide (foot locking)
    assert f["phase_detected_frames"] <= 1.0              # in step with the user's detected landings
    assert f["phase_median_frames"] <= 1.5                # and with the performer's true ones
    assert f["transition_ratio"] <= 1.05                  # the mocap's 99th percentile, 5% for the
    assert f["seam_ratio"] <= 1.05                        # puppet's own jitter the blend carries
    assert f["transition_ratio_max"] <= 1.05              # (and its maximum, SPEC §4's wording)
    assert f["speed_rmse"] <= 0.10                        # issue 5: tracking the target, in step


def test_straight_walk_default_clips(straight):
    f, own = straight
    _report("straight/default", {**f, "mocap_skating": own})
    _check_walk(f, own)
    assert f["distance"] > 5.0


def test_root_speed_has_no_sawtooth_within_a_step(straight_run):
    """The phase lock used to slow the avatar by ~2x its phase error just after every landing and
    relax through the step: the root speed dropped ~25% in two ticks at each cycle switch and
    climbed back (a sawtooth, 10% median range per step). Closing the error by the next landing
    at a constant rate leaves the speed flat within a step; it changes at landings only."""
    a = straight_run.arrays()
    t, v = a["t"], a["speed"]
    landings = np.sort([x for x, _ in straight_run.avatar_landings])
    ranges = []
    for t0, t1 in zip(landings[:-1], landings[1:], strict=True):
        within = (t > t0 + 0.07) & (t < t1) & (t > 3.0) & (t < 8.5)   # a landing's news settles in 2 ticks
        if within.sum() > 5:
            ranges.append(np.ptp(v[within]) / np.mean(v[within]))
    assert len(ranges) >= 8
    assert np.median(ranges) <= 0.05


def test_braking_is_followed_and_stopping_never_speeds_up(spec):
    """The quick stop ramps the target to 0 while the avatar would still step at the user's
    cadence: the speed follows the target (the root brakes with it); fading out to puppetry it only
    slows down. The ramp runs from two frames past the user's own third quartile of double
    supports to their fence: a few ticks for the performer's regular steps."""
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (5.0, "stand")], 7.0, character=spec)
    a = rec.arrays()
    t, v, target, nav = a["t"], a["speed"], a["target"], a["navigating"]
    braking = nav & (t > 5.0) & (np.diff(target, prepend=target[0]) < -1e-6)
    assert braking.sum() >= 1
    assert np.all(v[braking] <= 1.25 * target[braking] + 0.03)
    fading = np.flatnonzero(~nav & (t > 5.0) & (a["weight"] > 0.0))
    assert len(fading) >= 3
    assert np.all(np.diff(v[fading[0] - 1:]) <= 1e-3)


def test_the_character_halts_within_stop_s_of_the_stop_while_the_legs_still_fade(spec):
    """Once walking stops, the root's brake falls on to zero within LocomotionSettings.stop_s
    (lm.stopping_brake). Held through the fade out instead (0.3-0.8 s), the character drifted on:
    on the Kinder-Gator walks 0.1-0.3 s past the stop at over 0.05 m/s. Here the user is lost
    mid-walk, so no quick-stop ramp has slowed the root before the stop."""
    from game.faults import Fault, FaultySource
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    src = FaultySource(open_source("performer:3", timeline=[{"t": 0.0, "action": "stand"},
                                                            {"t": 0.5, "action": "walk"}]),
                       [Fault("dropout", at=7.0, duration=1.0)])
    speeds, navigating, weights = [], [], []
    with Simulation(src, character=spec) as sim:
        for _ in range(int(8.0 / DT)):
            sim.tick(DT)
            speeds.append(sim.get(Locomotion).speed)
            navigating.append(sim.get(Navigation).active)
            weights.append(sim.get(Gait).weight)
    v, nav, w = np.array(speeds), np.array(navigating), np.array(weights)
    stop = int(np.flatnonzero(nav)[-1]) + 1
    halted = stop + int(np.ceil(LocomotionSettings().stop_s / DT))
    assert v[stop - 1] > 0.5                                # at walking speed when it stopped
    assert w[halted] > 0.5                                  # the legs are still fading out ...
    assert np.all(v[halted:] < 1e-6)                        # ... the root has stopped


def test_a_dropout_stop_never_speeds_the_character_up(spec):
    """The user lost mid-step: phase sync gives way when the next landing is overdue and the fade
    keeps the last rate, never the (higher) rate for the target speed (0.9 -> 1.0 m/s before)."""
    from game.faults import Fault, FaultySource
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    src = FaultySource(open_source("performer:3", timeline=[{"t": 0.0, "action": "stand"},
                                                            {"t": 0.5, "action": "walk"}]),
                       [Fault("dropout", at=7.0, duration=1.0)])
    speeds, navigating = [], []
    with Simulation(src, character=spec) as sim:
        for _ in range(int(8.0 / DT)):
            sim.tick(DT)
            speeds.append(sim.get(Locomotion).speed)
            navigating.append(sim.get(Navigation).active)
    v, nav = np.array(speeds), np.array(navigating)
    stop = int(np.flatnonzero(nav)[-1]) + 1
    assert 6.9 / DT < stop < 7.6 / DT
    assert np.all(np.diff(v[stop - 1:]) <= 1e-3)
    assert v[-1] < 0.05


@pytest.mark.realdata
def test_bandai_curved_walk_fades_back_to_puppetry_without_a_spike():
    """Stopping out of a curved walk, the Bandai hips used to spin at 1.37x the mocap's 99th
    percentile as a fixed 0.3 s fade swung them from mid-stride to the user's standing legs; the
    fade now takes as long as that travel needs (sp.transition_time), while the stride still
    slows to a halt in 0.3 s."""
    from game.character import bandai_character

    folder = shared("mocap", "bandai", "dataset-2")
    bandai = bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh")))
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (3.5, "turn", {"yaw_deg": 35.0}), (9.0, "stand")], 11.0,
                 character=bandai)
    f = sc.figures(rec, settle=1.0, until=8.9)
    _report("curve-stop/bandai", f)
    assert f["transition_ratio"] <= 1.05
    assert f["speed_rmse"] <= 0.10          # on the curve too (0.109 with the smoothed target's choice)
    a = rec.arrays()
    t, v = a["t"], a["speed"]
    assert t[(t > 9.0) & (v < 0.05)][0] < 10.0                  # and it still comes to rest promptly


@pytest.mark.realdata
def test_straight_walk_bandai_multi_speed_set():
    from game.character import bandai_character

    folder = shared("mocap", "bandai", "dataset-2")
    bandai = bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh")))
    # to 10.5 s, with the fade out: the blend weights re-queried by speed when the user's step
    # time was forgotten, mid-stance, spun the hips at 1.65x the mocap's 99th percentile there
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 10.5, character=bandai)
    # steady state from 1 s of walking, as for the default clips: over this performer's first
    # steps the target moves from step to step (0.76-1.18 m/s); a cycle's step length chosen for the
    # smoothed target (a step behind: the user's landing changes the target a tick or two before
    # the cycle starts) tracked them to 0.101 m/s RMSE
    f = sc.figures(rec, settle=1.0, until=8.9)
    own = sc.mocap_skating(bandai)
    _report("straight/bandai", {**f, "mocap_skating": own})
    _check_walk(f, own)


def test_the_trace_keeps_the_clips_blend_before_its_offsets_and_where_it_continues():
    """The blend the seams' floor is measured on (game.trace.blend_source): the mocap shown less
    its inertialization offsets, so equal to it until the first landing makes offsets, and not
    after; it does not continue the tick before's on an avatar landing's tick (a cycle starts)
    and does on the ticks between."""
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 6.0)
    a = rec.arrays()
    t = a["t"]
    active = ~np.isnan(a["blend"][:, 0, 0])
    first_landing = rec.avatar_landings[0][0]
    before = active & (t < first_landing - 1e-9)
    assert before.sum() >= 5
    np.testing.assert_allclose(np.abs(np.sum(a["blend"][before] * a["mocap"][before], axis=-1)), 1.0, atol=1e-9)
    after = active & (t > first_landing + 1e-9) & (t < first_landing + 0.1)
    assert np.max(quat.angle_between(a["blend"][after], a["mocap"][after])) > 1e-3
    cont = np.asarray(a["blend_continues"], dtype=bool)
    landing_ticks = sorted({int(np.searchsorted(t, x - 1e-9)) for x, _ in rec.avatar_landings})
    assert len(landing_ticks) >= 6
    assert not cont[landing_ticks].any()
    between = active & ~np.isin(np.arange(len(t)), landing_ticks)
    between[: int(np.argmax(active)) + 1] = False    # the walk's first tick continues nothing
    assert cont[between].all()


def _on_the_users_tick(rec: sc.Recording) -> tuple[int, int]:
    """(avatar landings that fall on the tick a user landing of the same foot is detected, how
    many of them come at that tick's time exactly). The tick it is detected on, not the time it
    is stamped with (a landing in a frame the sensor dropped is seen a tick after its stamp); an
    avatar landing within a microsecond of the tick before is that tick's (interpolated to the
    very end of it: the float rounding of g crossing 1 there)."""
    on = exact = 0
    for t_user, foot in rec.seen_landings:
        for t, f in rec.avatar_landings:
            if f == foot and t_user - rec.dt + 1e-6 < t <= t_user + 1e-9:
                on += 1
                exact += abs(t - t_user) < 1e-9
    return on, exact


def test_the_avatar_lands_on_the_tick_the_user_lands_that_foot():
    """Performer seed 3 walking 18 s: an avatar landing that falls on the tick the user's landing
    of that foot is seen comes at the tick itself, with it, not part way through the tick before
    (SpliceSettings.land_with_user; after a held tick this is the landing it waited for): 8 of 27
    landings, none of them at the tick without the rule. Against the performer's true landings
    the phase is then nearer (0.61 frames, 0.83 without), and the speed tracks as well."""
    timeline = [(0.0, "stand"), (1.0, *WALK), (19.0, "stand")]
    on = sc.run(timeline, 19.0)
    off = sc.run(timeline, 19.0, config=SimConfig(splice=SpliceSettings(land_with_user=False)))
    n_on, exact_on = _on_the_users_tick(on)
    n_off, exact_off = _on_the_users_tick(off)
    assert n_on >= 6
    assert exact_on == n_on
    assert n_off >= 6
    assert exact_off == 0
    f_on, f_off = sc.figures(on, until=18.9), sc.figures(off, until=18.9)
    assert f_on["phase_median_frames"] < f_off["phase_median_frames"]
    assert f_on["speed_rmse"] <= f_off["speed_rmse"] + 0.01


def test_a_walks_first_landing_may_be_held_for_the_users():
    """Performer seeds 1-8 starting to walk: the avatar's first landing, before any step time is
    known, came up to 3.6 frames before the user's (seed 3) while only later landings could be
    held; the walk starts at the user's last landing of the lead foot, so the first may be held
    as well (SpliceState.landed_at): at most 2.8 frames early, and two of them with the user's.
    The verified start rule starts a frame sooner (its fitted confirm time: 0.067 s, the hand
    rules' 0.1 s), so the first cycle is a frame shorter of what it knows: seed 3 lands 3.8 frames
    early."""
    firsts = []
    for seed in range(1, 9):
        rec = sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 4.0, seed=seed)
        start = rec.t[int(np.argmax(np.asarray(rec.weight) > 0))]
        user = [(t, f) for t, f in rec.detected_landings if t > start][:1]
        firsts.append(float(metrics.landing_phase_error(user, rec.avatar_landings)[0]))
    assert min(firsts) >= -4.0, firsts
    assert sum(abs(e) < 1e-6 for e in firsts) >= 2, firsts


@pytest.mark.realdata
def test_a_bandai_start_locks_on_within_three_steps():
    """Performer seed 8: Bandai's quick cycles (0.51-0.56 s) against the user's 0.63 s steps, the
    first cycle's blend picked for the speed. Its phase band held the rate at 1.12 while the
    avatar was already ahead, and the second to fourth landings came 8.3, 5.9 and 4.0 frames
    early; bound by the time scale alone there, 2.7, 1.3 and 1.0 (sp.playback_rate's
    chosen_for_step)."""
    from game.character import bandai_character

    folder = shared("mocap", "bandai", "dataset-2")
    bandai = bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh")))
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 5.0, character=bandai, seed=8)
    start = rec.t[int(np.argmax(np.asarray(rec.weight) > 0))]
    user = [(t, f) for t, f in rec.detected_landings if t > start][:4]
    errors = metrics.landing_phase_error(user, rec.avatar_landings)
    assert len(errors) == 4
    assert np.all(np.abs(errors[1:]) <= 3.0), errors


@pytest.mark.realdata
def test_bandai_fades_turn_no_joint_faster_than_the_puppet_or_the_mocap_for_eight_performers():
    """A fade's first and last ticks, at weights 0.01-0.07, spun Bandai joints at up to 1.03x the
    larger of the mocap's 99th percentile and the puppet's own speed: the performer's pelvis
    steps in place at up to 1.7x the mocap's, and any weight change adds to it. The governed
    fade (sp.governed_weight) holds the weight a tick there (1.004 left: the foot lock's release
    glide, which the splice does not see), and the feet the fade releases follow the animation
    (FootLockSystem's `carried`): 1.000, the puppet's own speed."""
    from game.character import bandai_character

    folder = shared("mocap", "bandai", "dataset-2")
    bandai = bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh")))
    worst = max(sc.figures(sc.run([(0.0, "stand"), (1.0, *WALK), (9.0, "stand")], 10.5, character=bandai,
                                  seed=seed), until=8.9)["transition_ratio"] for seed in range(1, 9))
    print(f"\nBandai seeds 1-8, worst transition ratio {worst:.4f}")
    assert worst <= 1.001


@pytest.mark.parametrize("character", ["default", "bandai"])
def test_speed_tracking_without_step_sync(character, spec):
    """The blend and its time scale reach the target speed when the phase lock does not compete
    (cadence 1.4 asks 0.93 m/s, inside both sets' range)."""
    if character == "bandai":
        from game.character import bandai_character

        folder = shared("mocap", "bandai", "dataset-2")
        spec = bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh")))
    config = dataclasses.replace(SimConfig(), splice=SpliceSettings(step_sync=False))
    rec = sc.run([(0.0, "stand"), (1.0, "walk", {"cadence": 1.4}), (9.0, "stand")], 9.0, character=spec,
                 config=config)
    f = sc.figures(rec)
    _report(f"speed/{character}", f)
    assert f["speed_rmse_stride"] <= 0.10
    assert f["speed_rmse"] <= 0.12
    assert f["skate_planted"] <= 0.005


def test_curved_walk_by_turning_the_torso_absolute_mapping(spec):
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (3.5, "turn", {"yaw_deg": 35.0}), (8.0, "stand")], 8.5,
                 character=spec)
    f = sc.figures(rec, until=7.9)
    _report("curve/absolute", f)
    heading = np.array(rec.heading)
    assert np.degrees(heading[-1] - heading[60]) > 25.0            # turned toward the body angle
    turn = np.array(rec.blend_turn)
    assert turn[:100].max() < 0.2
    # the blend's own turn rate: 0.35 when the target asked for the straight walk's speed, 0.27 now
    # that it is bounded to the shorter steps the turning blends can take at this turn rate
    assert turn.max() > 0.25
    assert f["skate_planted"] <= 0.005
    assert f["upper_deg"] <= 0.5
    path = np.array(rec.position)
    assert path[-1, 0] > 1.0                                       # curved off the start line


def test_curved_walk_rate_mapping_keeps_turning_while_the_torso_is_turned(spec):
    config = dataclasses.replace(SimConfig(), locomotion=LocomotionSettings(heading_mode="rate"))
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (3.0, "turn", {"yaw_deg": 30.0}), (8.0, "stand")], 8.5,
                 character=spec, config=config)
    f = sc.figures(rec, until=7.9)
    _report("curve/rate", f)
    heading = np.unwrap(np.array(rec.heading))
    assert np.degrees(heading[-1] - heading[90]) > 90.0
    assert np.median(np.array(rec.blend_turn)[150:230]) > 0.2       # turning mocap while turning
    assert f["skate_planted"] <= 0.005


def test_walking_into_a_wall_never_passes_it_and_falls_back_to_puppetry(spec):
    rec = sc.run([(0.0, "stand"), (1.0, *WALK)], 11.0, character=spec, level="wall")
    f = sc.figures(rec)
    _report("wall", f)
    a = rec.arrays()
    assert f["penetrations"] == 0
    assert a["position"][:, 2].max() <= -0.15 - 0.25 + 1e-6
    assert a["navigating"][-1]
    assert a["weight"][-1] == 0.0
    assert f["skate_planted"] <= 0.005


@pytest.mark.parametrize("level", ["corridor", "curve", "slalom", "demo"])
def test_no_penetration_walking_diagonally_through_the_shipped_levels(level, spec):
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (2.5, "turn", {"yaw_deg": 40.0}), (5.0, "turn", {"yaw_deg": -40.0})],
                 8.0, character=spec, level=level)
    assert sc.metrics.penetrations(np.array(rec.penetration)) == 0
    assert np.linalg.norm(rec.position[-1] - rec.position[0]) > 1.0


def test_waving_while_walking_keeps_the_live_arm(spec):
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (2.5, "wave", {"side": "right", "duration": 4.0}),
                  (8.0, "stand")], 8.0, character=spec)
    f = sc.figures(rec)
    _report("wave", f)
    a = rec.arrays()
    walking = a["weight"] >= 0.999
    elbow = spec.skeleton.index("right_elbow")
    swing = quat.angle_between(a["puppet"][walking, elbow], a["puppet"][walking, elbow][:1])
    assert np.degrees(swing.max()) > 20.0                           # the arm really waves
    assert f["upper_deg"] <= 0.5


def test_stop_and_go(spec):
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (4.0, "stand"), (6.5, *WALK), (9.5, "stand")], 10.0, character=spec)
    a = rec.arrays()
    t = a["t"]
    stopped = (t > 5.5) & (t < 6.5)
    assert np.all(a["speed"][stopped] < 0.05)                      # stopped within 1.5 s of the stand
    assert np.all(a["weight"][stopped] == 0.0)
    moving_again = (t > 8.0) & (t < 9.0)
    assert np.mean(a["speed"][moving_again]) > 0.6
    f = sc.figures(rec, until=9.4)
    _report("stop-go", f)
    assert f["transition_ratio"] <= 1.15
    assert f["skate_planted"] <= 0.005


@pytest.fixture(scope="module")
def walk_run(spec):
    return sc.run([(0.0, "stand"), (1.0, *WALK), (4.0, "run", {"cadence": 3.0}), (8.0, "stand")], 8.0,
                  character=spec)


def test_running_in_place_switches_to_the_run_blend_space_without_a_pop(walk_run, spec):
    from game.motion.splice import library_for

    rec = walk_run
    a = rec.arrays()
    running = a["gait"] == "run"
    assert running[-30:].all()
    assert not running[:100].any()
    assert np.all(a["weight"][np.flatnonzero(running)[0] - 5:] == 1.0)     # no fade through puppetry
    assert np.mean(a["speed"][-30:]) > 2.5
    # a second after the switch the run steps with the user: the step prediction no longer
    # averages the walk's longer steps (it lagged ~2 s and missed by 10%). Measured against the
    # user's true steps (the avatar's step time D / rate), not the gesture's target speed: that
    # follows the recogniser's cadence, which on this performer reads 2.8 steps/s for its 3.0
    # (the avatar, in step, then runs 12% over the target, with the sensor noise fitted to the
    # real Kinect and with none; the 5% this once read was the old noise's realisation)
    late = np.arange(len(running)) >= np.flatnonzero(running)[0] + 30
    step = float(np.mean(library_for(spec).space("run").examples[0].duration))
    user = np.diff([t for t, _ in rec.user_landings if t > rec.t[np.flatnonzero(late)[0]] - 0.5])
    assert len(user) >= 3
    assert abs(np.mean(step / a["rate"][late]) / np.mean(user) - 1.0) <= 0.08
    f = sc.figures(rec)
    _report("walk-run", f)
    assert f["upper_deg"] <= 0.5
    assert f["seam_ratio"] <= 1.15                                          # the switch is inertialized


def test_running_in_place_keeps_the_soles_on_the_ground(walk_run):
    """The shipped run clip lands its ankles 4 cm under its own ground (and a walk-to-run switch's
    inertialization adds ~1.5 cm): the foot IK's ground contact holds every sole within its soft
    floor's allowance of the ground (was -3.9 cm here, -7.2 cm in the hour-long soak)."""
    a = walk_run.arrays()
    sole = a["feet"][..., 1] - walk_run.sole_height
    running = a["gait"] == "run"
    assert running.sum() > 30
    assert sole[running].min() >= -0.01
    assert sole.min() >= -0.01
    # the knee bend that lifts the landing foot is no pop: the lower body's angular speed at the
    # avatar's landings stays within the mocap's own (as test_running_in_place_... checks, <= 1.15)
    assert sc.figures(walk_run)["seam_ratio"] <= 1.15


def test_running_in_place_locks_the_stance_feet(walk_run):
    """The run clip's plants (blend.planted_feet, from its stance height: its heel strike dips the
    ankle under the stance that follows) reach the foot lock: every running stance of the avatar
    has its foot planted, and a planted foot stays where it was planted. Before, no run frame
    was labelled planted, so no running foot was locked (and the planted skating of the running
    ticks was 0 only because nothing counted); the same stances unlocked slide up to 10 cm (the
    first after the walk-to-run switch), 0.017 by that ratio."""
    a = walk_run.arrays()
    running = (a["gait"] == "run") & (a["weight"] >= 0.999)
    assert running.sum() > 30
    landed = sorted(int(np.searchsorted(a["t"], t)) for t, _ in walk_run.avatar_landings)
    stances = [(i, foot, next((j for j in landed if j > i), len(running)))
               for i, foot in ((int(np.searchsorted(a["t"], t)), f) for t, f in walk_run.avatar_landings)
               if running[i] and i + 10 < len(running)]
    assert len(stances) >= 4
    for i, foot, end in stances:                     # each stance, to the next landing: planted
        assert a["contacts"][i:end, foot].any(), (i, foot)
    sole = a["feet"][..., [0, 2]]
    for foot in (0, 1):                              # held where it was planted (the lock's anchor)
        on = a["contacts"][:, foot] & running
        starts = np.flatnonzero(on & ~np.concatenate([[False], on[:-1]]))
        for s0 in starts:
            e = s0 + int(np.argmin(on[s0:])) if not on[s0:].all() else len(on)
            slide = np.linalg.norm(sole[s0:e, foot] - sole[s0, foot], axis=-1).max()
            assert slide <= 0.005, (s0, foot, slide)
    f = sc.figures(walk_run, gait="run")
    _report("walk-run, running ticks", f)
    assert f["skate_planted"] <= 0.005


def _largest_running_slide(rec) -> float:
    """The furthest any running stance's sole moves from where it was planted (m)."""
    a = rec.arrays()
    running = (a["gait"] == "run") & (a["weight"] >= 0.999)
    sole = a["feet"][..., [0, 2]]
    worst = 0.0
    for foot in (0, 1):
        on = a["contacts"][:, foot] & running
        for s0 in np.flatnonzero(on & ~np.concatenate([[False], on[:-1]])):
            e = s0 + int(np.argmin(on[s0:])) if not on[s0:].all() else len(on)
            worst = max(worst, float(np.linalg.norm(sole[s0:e, foot] - sole[s0, foot], axis=-1).max()))
    return worst


@pytest.mark.parametrize("seed", [1, 6, 8])
def test_the_walk_to_run_crossfade_plants_the_feet_both_gaits_plant(spec, seed):
    """Over the walk-to-run crossfade a foot is planted only where the walk and the run both plant
    it (sp.mix_blends): one planted in the other gait's swing moves in the mixed pose, and planted
    as the dominant gait had it, these performers' running stances slid 2.3, 8.5 and 7.9 cm under
    the lock."""
    rec = sc.run([(0.0, "stand"), (1.0, *WALK), (4.0, "run", {"cadence": 3.0}), (8.0, "stand")], 8.0,
                 character=spec, seed=seed)
    assert any(rec.arrays()["crossfade"] == "walk")
    assert _largest_running_slide(rec) <= 0.005


def test_a_running_toe_off_leaves_the_lock_without_a_snap(walk_run):
    """A run's toe-off leaves at 1.3-1.7 m/s. Held back from a fixed anchor while the lock's weight
    decayed, the released foot lagged the animation and the leg snapped after it for three ticks:
    the largest lower-body angular speed while running was 1.18x the mocap's own largest (at the
    playback rate). Carried along by the animation as it leaves (FootLockSettings.carry_from,
    carry_full), the foot blends out only the offset held at release: 0.996 measured."""
    from game.motion import kinematics, metrics

    rec = walk_run
    a = rec.arrays()
    running = np.flatnonzero((a["gait"] == "run") & (a["weight"] >= 0.999))
    assert len(running) > 30
    local = kinematics.local_rotations(a["g_rot"], rec.parents)
    ang = metrics.angular_speeds(local, rec.dt)[:, rec.joints]
    ratio = ang / (rec.reference_max[None, :-1] * np.maximum(a["rate"], 1.0)[:, None])
    assert ratio[running].max() <= 1.02


def test_a_released_foot_is_held_while_slow_and_carried_once_it_leaves_fast():
    """systems.footlock.foot_lock_update after a release: a foot leaving slower than carry_from
    keeps its anchor (the walks' toe-off rolls on the spot); one leaving at 1.5 m/s carries it, so
    the offset from the animation only shrinks as the weight decays (with a fixed anchor it first
    grows: the lag that snapped the leg)."""
    from systems.footlock import foot_lock_update

    dt = 1.0 / 30.0

    def release(speed: float, settings: FootLockSettings) -> tuple[list[float], np.ndarray]:
        lock = FootLock()
        anim = np.array([[0.0, 0.1, 0.0], [0.3, 0.1, 0.0]])
        lock, _ = foot_lock_update(lock, np.array([True, True]), anim, dt, settings)       # planted
        anim = anim + np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.0]])                      # slipped 1 cm
        lock, _ = foot_lock_update(lock, np.array([True, True]), anim, dt, settings)
        held = lock.anchor[0].copy()
        offsets = []
        for _ in range(8):                                # released: the left foot leaves along +z
            anim = anim + np.array([[0.0, 0.0, speed * dt], [0.0, 0.0, 0.0]])
            lock, target = foot_lock_update(lock, np.array([False, True]), anim, dt, settings)
            offsets.append(float(np.linalg.norm(target[0] - anim[0])))
        return offsets, lock.anchor[0] - held

    s = FootLockSettings()
    _, moved = release(0.3, s)
    assert np.allclose(moved, 0.0)                      # held where it stood
    fast, _ = release(1.5, s)
    assert fast[0] <= 0.0101                            # the 1 cm slip held at release, no more
    assert all(b <= a + 1e-12 for a, b in zip(fast, fast[1:], strict=False))
    fixed, _ = release(1.5, dataclasses.replace(s, carry_from=10.0, carry_full=11.0))
    assert max(fixed) > 3 * fast[0]                     # the lag a fixed anchor left behind


def _toe_off(step: np.ndarray, clear: float, ticks: int = 8, settings: FootLockSettings | None = None,
             reach: tuple | None = None) -> tuple[list[FootLock], list[np.ndarray], np.ndarray]:
    """The left foot planted (its sole on the floor, sole height 0.05), then released with its
    animation moving by `step` (3,) a tick: the lock states and targets of the `ticks` ticks after
    the release, with FootLockSettings.release_clear `clear` (0: off), and where it stood."""
    from systems.footlock import foot_lock_update

    dt, s = 1.0 / 30.0, settings or FootLockSettings()
    sole = np.array([0.05, 0.05])
    release = (np.array([clear, clear]), sole)
    lock, anim = FootLock(), np.array([[0.0, 0.05, 0.0], [0.3, 0.05, 0.0]])
    for _ in range(2):
        lock, _ = foot_lock_update(lock, np.array([True, True]), anim, dt, s, release=release, reach=reach)
    stood = lock.anchor[0].copy()
    locks, targets = [], []
    for _ in range(ticks):
        anim = anim + np.stack([step, np.zeros(3)])
        lock, target = foot_lock_update(lock, np.array([False, True]), anim, dt, s, release=release, reach=reach)
        locks.append(lock)
        targets.append(target[0])
    return locks, targets, stood


def test_the_release_hold_keeps_a_lifting_foot_where_it_stood_until_its_sole_clears_the_floor():
    """systems.footlock.foot_lock_update with `release`: a walking foot the clip lifts, leaving at
    1 m/s (faster than carry_from: not held without the hold) and rising 0.8 cm a tick, stays where
    it stood, at full weight, for the ticks its animated sole is under release_clear (2 cm): the
    first two; then its weight decays and it goes. Off (0), it is carried from the first tick."""
    step = np.array([0.0, 0.008, 1.0 / 30.0])
    locks, targets, stood = _toe_off(step, FootLockSettings().release_clear)
    for k in range(2):                              # soles 0.8, 1.6 cm: held
        assert np.allclose(targets[k][[0, 2]], stood[[0, 2]]), k
        assert locks[k].weight[0] == 1.0
        assert locks[k].velocity[0] == 0.0
        assert not locks[k].locked[0]
    assert locks[2].weight[0] < 1.0                 # 2.4 cm: the spring starts
    assert targets[5][2] > stood[2] + 0.01          # and the foot goes
    assert np.isclose(targets[0][1], 0.05 + 0.008)  # the height is the animation's throughout
    off, t_off, _ = _toe_off(step, 0.0)
    assert off[0].weight[0] < 1.0
    assert t_off[0][2] > stood[2] + 0.01


def test_the_release_hold_lets_go_beyond_the_unlock_distance_and_where_the_knee_would_straighten():
    """A foot the animation slides along the floor (a shuffle: its sole never clears) is held only
    while it is within unlock_distance of the animated foot; and never where holding it would
    straighten the knee (the leg's reach, `reach2`), where it goes as it would without the hold."""
    s = FootLockSettings()
    locks, _, _ = _toe_off(np.array([0.0, 0.0, 0.05]), s.release_clear, settings=s)   # 5 cm a tick on the floor
    kept = [bool(lk.weight[0] == 1.0) for lk in locks]
    assert kept[:2] == [True, True], kept
    assert not any(kept[3:]), kept                  # past 12 cm: let go
    hips = np.array([[0.0, 0.85, 0.2], [0.3, 0.85, 0.2]])          # a 0.4 + 0.4 m leg, the body 20 cm on
    reach = (hips, np.full(2, 0.4), np.full(2, 0.4))
    far, _, _ = _toe_off(np.array([0.0, 0.002, 0.03]), s.release_clear, settings=s, reach=reach)
    assert far[0].weight[0] < 1.0


def test_the_glide_rises_on_a_45_degree_arc_and_never_floors_a_foot():
    """glide_rise: none at the release (weight 1) and on arrival (weight 0), the shorter of the way
    come and the way left between (a 45-degree arc), up to the clearance; raised_sole lifts a sole
    to it, by the rise where the soft floor has it below y = 0, not at all where it is higher."""
    from systems.footlock import glide_rise, raised_sole

    w = np.array([1.0, 0.8, 0.5, 0.2, 0.0])
    assert np.allclose(glide_rise(0.04, w, 0.025), [0.0, 0.008, 0.02, 0.008, 0.0])
    assert glide_rise(0.2, 0.5, 0.025) == 0.025
    assert np.allclose(raised_sole(np.array([0.05, 0.047, 0.09]), 0.05, 0.01), [0.06, 0.057, 0.09])
    assert raised_sole(np.array([0.047]), 0.05, 0.0)[0] == 0.047         # a rise of 0 keeps the dip


def test_a_gliding_released_foot_is_raised_on_the_arc():
    """Released with its sole already clear (no hold), a foot held 10 cm from its animation glides
    back onto it with its sole kept on the arc though the animation puts it back on the floor;
    with release_clear 0 it glides along the floor."""
    s = FootLockSettings()

    def glide(clear: float) -> list[float]:
        from systems.footlock import foot_lock_update

        sole, dt = np.array([0.05, 0.05]), 1.0 / 30.0
        release = (np.array([clear, clear]), sole)
        lock = FootLock(np.array([True, True]), np.array([[0.0, 0.05, -0.1], [0.3, 0.05, 0.0]]), np.ones(2),
                        np.zeros(2), np.array([[0.0, 0.08, 0.0], [0.3, 0.05, 0.0]]), np.zeros(2, bool))
        heights = []
        for k in range(6):           # the clip's foot 3 cm up at the release, then back on the floor
            anim = np.array([[0.0, 0.08 if k == 0 else 0.05, 0.0], [0.3, 0.05, 0.0]])
            lock, target = foot_lock_update(lock, np.array([False, True]), anim, dt, s, release=release)
            heights.append(float(target[0, 1] - anim[0, 1]))
        return heights

    raised, flat = glide(s.release_clear), glide(0.0)
    assert max(flat) == 0.0
    assert 0.015 < max(raised) <= s.release_clear + 1e-9
    assert raised[-1] < 0.5 * max(raised)           # up, then down onto it


def test_reach_limit_lets_the_lock_yield_rather_than_pin_a_leg_straight():
    """systems.footlock.reach_limit: a leg of 0.45 + 0.45 m whose animation bends the knee 30 deg,
    its target held 20 cm behind: the target comes forward until the knee keeps 10 deg; a target
    that leaves the knee bent more is left where it is; a straighter animation keeps its own bend."""
    from systems.footlock import reach_limit

    l1 = l2 = 0.45
    hip = np.array([0.0, 0.9, 0.0])

    def foot_at(bend_deg: float, ahead: float = 0.0) -> np.ndarray:
        d = np.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(np.radians(bend_deg)))
        return hip + np.array([0.0, -np.sqrt(d * d - ahead * ahead), ahead])

    def bend_of(p: np.ndarray) -> float:
        d2 = float(np.sum((p - hip) ** 2))
        return float(np.degrees(np.arccos(np.clip((d2 - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))))

    anim = foot_at(30.0, 0.1)
    held = anim + np.array([0.0, 0.0, -0.35])                   # far behind: past full reach
    target, anchor = reach_limit(held, anim, held.copy(), hip, l1, l2, np.radians(10.0))
    assert bend_of(target) == pytest.approx(10.0, abs=1e-6)
    assert target[1] == held[1]                                 # pulled forward only
    assert 0.0 < target[2] - held[2] < 0.35
    np.testing.assert_allclose(anchor, target)                  # the anchor moved with it (weight 1)
    near = anim + np.array([0.0, 0.0, -0.03])                   # a little behind: the knee still bent
    target, anchor = reach_limit(near, anim, near.copy(), hip, l1, l2, np.radians(10.0))
    np.testing.assert_array_equal(target, near)
    straight = foot_at(4.0, 0.05)                               # the animation itself nearly straight
    target, _ = reach_limit(straight + np.array([0.0, 0.0, -0.2]), straight, straight, hip, l1, l2,
                            np.radians(10.0))
    assert bend_of(target) == pytest.approx(4.0, abs=1e-6)      # its own bend, not 10 deg



def test_a_held_foot_rises_at_the_heel_rather_than_slide_after_the_body():
    """reach_limit with `held` (FootLockSettings.heel_rise): the same leg, its target held 60 cm
    behind, keeps its ground position and is raised to where the knee keeps its 10 degrees; a
    foot not held is pulled forward, as before; and one that raising cannot help (past the leg's
    reach horizontally) is pulled as far as it must be."""
    from systems.footlock import reach_limit

    l1 = l2 = 0.45
    hip = np.array([0.0, 0.9, 0.0])
    d10 = np.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(np.radians(10.0)))
    anim = hip + np.array([0.0, -np.sqrt((2 * l1 * np.cos(np.radians(15.0))) ** 2 - 0.01), 0.1])
    held = anim + np.array([0.0, 0.0, -0.6])
    free, _ = reach_limit(held, anim, held.copy(), hip, l1, l2, np.radians(10.0))
    target, anchor = reach_limit(held, anim, held.copy(), hip, l1, l2, np.radians(10.0), held=True)
    np.testing.assert_array_equal(target[[0, 2]], held[[0, 2]])                # not slid
    assert target[1] > held[1] + 0.01                                         # the heel rose
    assert np.linalg.norm(target - hip) == pytest.approx(d10, abs=1e-9)       # to the 10 degrees' reach
    np.testing.assert_array_equal(anchor, held)                               # the lock holds on
    assert free[2] - held[2] > 0.1                                            # not held: pulled,
    assert free[1] == held[1]                                                 # not raised
    unheld, _ = reach_limit(held, anim, held.copy(), hip, l1, l2, np.radians(10.0), held=False)
    np.testing.assert_array_equal(unheld, free)
    far = anim + np.array([0.0, 0.0, -1.2])                                   # beyond the leg's reach
    target, _ = reach_limit(far, anim, far.copy(), hip, l1, l2, np.radians(10.0), held=True)
    assert target[2] - far[2] > 0.2
    assert target[1] == far[1]


@pytest.mark.parametrize("compiled", [True, False])
def test_footlock_system_keeps_a_held_foot_in_place_its_heel_rising_when_the_body_moves_on(world, spec, compiled,
                                                                                          monkeypatch):
    """The body moves on at 0.15 m/s from a locked foot whose knee is bent 11.5 degrees: within nine
    ticks the leg would straighten past 10 degrees, and from then on the foot stays where it is
    on the ground while its heel rises tick by tick (the unlock distance, 12 cm, is not reached);
    without the heel rise it slides after the body. The compiled lock step (kernels.foot_lock) and its
    NumPy reference agree."""
    from game.motion import kernels

    def run(use_kernels: bool, heel_rise: bool = True) -> np.ndarray:
        monkeypatch.setattr(kernels, "AVAILABLE", use_kernels and kernels.AVAILABLE)
        name = f"{world}-{use_kernels}-{heel_rise}"
        esper.switch_world(name)                             # each run in a world of its own
        ent, pose, _ = _locking(spec, 0.1, -0.2, plants=np.array([True, False]), gait="walk")
        esper.add_processor(FootLockSystem(FootLockSettings(heel_rise=heel_rise)))
        feet = []
        for k in range(20):
            pose.root_position = spec.plan.p0 + np.array([0.0, 0.0, 0.005 * k])
            esper.process(DT)
            feet.append(esper.component_for_entity(ent, GlobalPose).positions[spec.feet[0]].copy())
        esper.switch_world(world)
        esper.delete_world(name)
        return np.array(feet)

    def slides(feet: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.diff(feet[:, [0, 2]], axis=0), axis=-1) / DT

    feet = run(compiled)
    assert slides(feet).max() < 1e-9                         # held where it landed
    rise = np.diff(feet[:, 1])
    assert feet[-1, 1] > feet[0, 1] + 0.001                 # its heel rising
    assert (rise > 0.0).sum() >= 8                           # tick by tick
    assert (slides(run(compiled, heel_rise=False)) > 0.1).sum() >= 8        # without: it slides on
    if compiled:
        np.testing.assert_allclose(feet, run(False), atol=1e-9)


# the four Kinder-Gator participants issue 5's splice was built and measured on (the dev folder
# now has eight: the other four's figures are in docs/splicing.md, "On the real Kinect recordings")
ISSUE5_PARTICIPANTS = ("p565", "p577", "p103", "p106")


@pytest.mark.realdata
def test_the_splice_on_the_real_kinect_walk_and_run_recordings():
    """The 16 Kinder-Gator walk- and run-in-place recordings through the whole pipeline (default
    clips): the live upper body exactly, no penetration, no transition faster than its bound and
    no seam either (0.986 at most, p106 running; before the clips were re-grounded the run's
    soles stood 1.8 cm in the floor and the ground contact bent the knee at its landings: 1.015;
    the tick before a switch is not its seam: counted, p577's own toe-off at rate 1.29 the tick
    before a re-sync read 1.074) and the planted skating within 0.035 (the locks yield rather than pin a leg
    straight). Phase against the detected landings: per recording it is reported, not asserted
    (1-7 landings each; these users step irregularly and the detector misses steps:
    docs/splicing.md, "On the real Kinect recordings"); pooled, issue 5's <= 1 frame, over the
    walks and runs of all eight participants (the other four's recordings are scored for phase
    only: their transitions and seams are in docs/splicing.md)."""
    root = shared("kinect", "kinder-gator-dev")
    every = sorted(p for p in root.glob("*/*.csv") if "in-place" in p.name)
    files = [p for p in every if p.name[5:9] in ISSUE5_PARTICIPANTS]
    assert len(files) == 16
    assert len(every) == 32
    rows, pooled = [], []
    for path in every:
        f = sc.figures(sc.run([], 60.0, source=f"replay:{path}"))
        pooled.append(f["phase_detected_errors"])
        if path not in files:
            continue
        rows.append((path.name, f))
        assert f["upper_deg"] <= 0.5, path.name
        assert f["penetrations"] == 0, path.name
        # the quick stop (the fence of the user's own double supports) fades out mid-stride: a
        # locked stance leg blended toward the standing puppet turns its knee up to 9.5% over the
        # mocap's 99th percentile for a tick (p103, p106; 1.0 with the period's deadline), and two
        # runs' seams read 1.001-1.003 (docs/recogniser.md, "Stopping")
        assert f["transition_ratio"] <= 1.1, path.name
        assert f["seam_ratio"] <= 1.005, path.name
        assert not f["skate_planted"] > 0.035, path.name       # NaN: too little walking to score
    phases = np.array([f["phase_detected_frames"] for _, f in rows])
    print("\nreal recordings: phase vs detected, median frames", np.round(phases, 2))
    # issue 5's phase target (<= 1 frame), pooled over the steady landings of all 32 walks and
    # runs (0.57 frames, 127 landings): over issue 5's 16 alone (56 landings) one recording's start
    # moved the median by a third of a frame (p565_18 starting 0.2 s sooner, at a cadence the clips
    # reach only at their top time scale, lags 1.5-3.9 frames on its first steady landings)
    pooled = np.concatenate(pooled)
    assert np.isfinite(pooled).sum() >= 100
    assert np.median(np.abs(pooled[np.isfinite(pooled)])) <= 1.0 + 1e-6
    assert sum(f["walk_s"] > 1.0 for _, f in rows) >= 13


@pytest.mark.realdata
def test_a_locked_knee_is_never_pinned_straight_on_a_real_recording():
    """Kinder-Gator p577 walking in place (the detector misses every right landing, and each left
    one restarts the avatar's cycle): a locked left leg was held straight (1.8 deg of bend against
    the animation's 12-18) while the body moved on, then snapped back on release at 8.2 rad/s.
    Every walking tick now keeps each knee bent at least FootLockSettings.straighten_deg or the
    animation's own bend."""
    from game.motion import kinematics

    rec = sc.run([], 30.0, source="replay:" + str(shared(
        "kinect", "kinder-gator-dev", "Adults", "POSE-p577_17-Walk-in-place-1469806851121.csv")))
    a = rec.arrays()
    final = kinematics.local_rotations(a["g_rot"], rec.parents)
    knees = default_character().knees

    def bend(q):
        return np.degrees(2 * np.arccos(np.clip(np.abs(q[..., 0]), 0.0, 1.0)))

    floor = np.minimum(bend(a["pose"][:, knees]), FootLockSettings().straighten_deg)
    walking = a["weight"] > 0.5
    assert walking.sum() > 60
    assert np.all(bend(final[:, knees])[walking] >= floor[walking] - 0.5)


def test_a_foot_released_by_the_fade_to_puppetry_follows_the_animation_whatever_its_speed():
    """Fading out, FootLockSystem lets the stance feet go as the splice weight falls through 0.5
    while the blend moves them toward the user's standing feet, slowly: held where they stood,
    they lagged the animation and glided back after it as the lock's weight decayed, the Bandai
    hips turning 0.4% faster than the puppet's own 99th-percentile speed at the fade's last tick.
    `carried` feet keep only the offset they held at release."""
    from systems.footlock import foot_lock_update

    dt, s = 1.0 / 30.0, FootLockSettings()
    both = np.array([True, True])

    def fade(carried):
        lock = FootLock()
        anim = np.array([[0.0, 0.1, 0.0], [0.3, 0.1, 0.0]])
        lock, _ = foot_lock_update(lock, both, anim, dt, s)
        anim = anim + np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.0]])          # slipped 1 cm, locked
        lock, _ = foot_lock_update(lock, both, anim, dt, s)
        offsets = []
        for _ in range(8):                     # gated off; the blend takes the feet 0.3 m/s sideways
            anim = anim + np.array([[0.01, 0.0, 0.0], [0.01, 0.0, 0.0]])
            lock, target = foot_lock_update(lock, np.zeros(2, bool), anim, dt, s, carried=carried)
            offsets.append(np.linalg.norm((target - anim)[:, [0, 2]], axis=-1))
        return np.array(offsets)

    held, carried = fade(None), fade(both)
    assert held[:, 0].max() > 0.0115                 # a fixed anchor: the offset grows first
    assert held[:, 1].max() > 0.01                   # even for the foot that was on the animation
    assert carried[:, 0].max() <= 0.0101             # carried: the 1 cm held at release, no more
    assert np.all(np.diff(carried[:, 0]) <= 1e-12)   # and shrinking as the weight decays
    assert carried[:, 1].max() <= 1e-12              # the foot that had not slipped: on the animation
