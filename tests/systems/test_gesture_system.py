"""Gesture and navigation systems in fresh worlds, and a plug-in gesture added without editing them."""

import esper
import numpy as np
import pytest

from components.contact import Contact
from components.gesture import GestureActivity, GestureEvent, Gestures, Stepping
from components.navigation import Navigation
from components.puppet import Puppet
from components.sensor import SensorInput
from game.character import make_character
from game.clock import Clock
from game.config import RunSettings, SimConfig
from game.motion import gesture as gs
from game.motion import retarget as rt
from game.world import character_components
from systems.gesture import GestureSystem, RunInPlaceSystem, WalkInPlaceSystem
from systems.navigation import NavigationSystem, choose
from tests.conftest import humanoid_skeleton

DT = 1.0 / 30.0


def _character():
    spec = make_character("test", humanoid_skeleton(), rt.deepmimic_map(), sole_height=0.05)
    return esper.create_entity(*character_components(spec, None, SimConfig(), np.zeros(3), 0.0))


def _drive(ent, clock, left, right, seconds, lift=0.10):
    """Tick the world with a scripted Contact: each foot up during its (start, end) spans."""
    contact = esper.component_for_entity(ent, Contact)
    puppet = esper.component_for_entity(ent, Puppet)
    events, prev = [], np.ones(2, dtype=bool)
    for i in range(int(round(seconds / DT))):
        t = i * DT
        up = np.array([any(a - 1e-9 <= t < b - 1e-9 for a, b in spans) for spans in (left, right)])
        now = ~up
        contact.in_contact, contact.landed, contact.lifted = now, now & ~prev, ~now & prev
        contact.lift, contact.height = np.where(up, lift, 0.0), np.where(up, 0.03, 0.0)
        prev = now
        clock.t, puppet.t, puppet.updated = t, t, True
        esper.process(DT)
        events += [(round(t, 3), e.name, e.kind) for e in esper.component_for_entity(ent, Gestures).events]
        esper.component_for_entity(ent, Gestures).events = []
    return events


WALK = [(1.0, 1.4), (2.2, 2.6), (3.4, 3.8)], [(1.6, 2.0), (2.8, 3.2)]


# the system's plumbing on constructed contacts, under the hand rules (the verified rule needs a
# sensor skeleton: test_the_verified_rule_starts_the_performer_and_not_its_standing)
HAND_RULES = gs.WalkSettings(start_rule="lift", stand_fence=False)


def test_walk_in_place_system_starts_steps_and_measures(world):
    clock = Clock()
    esper.add_processor(WalkInPlaceSystem(clock, HAND_RULES))
    ent = _character()
    events = _drive(ent, clock, *WALK, 3.5)
    kinds = [(t, k) for t, n, k in events if n == "walk_in_place"]
    assert kinds[0] == (pytest.approx(1.7), "start")
    assert [k for _, k in kinds[1:]] == ["step", "step", "step"]
    active = esper.component_for_entity(ent, Gestures).active["walk_in_place"]
    st = esper.component_for_entity(ent, Stepping)
    assert active.locomotion
    assert active.gait == "walk"
    assert active.precedence == 1
    assert st.cadence == pytest.approx(1 / 0.6, rel=0.06)            # landings 0.6 s apart
    assert st.lift == pytest.approx(0.10)
    assert st.duration == pytest.approx(0.4, abs=DT)
    assert st.steps == 4
    assert np.all(np.isfinite(st.last_landing))
    assert active.speed == pytest.approx(gs.speed_from_cadence(st.cadence, st.user_height))


def test_walk_in_place_system_stops_when_the_user_is_lost(world):
    clock = Clock()
    esper.add_processor(WalkInPlaceSystem(clock, HAND_RULES))
    ent = _character()
    _drive(ent, clock, *WALK, 2.5)
    assert "walk_in_place" in esper.component_for_entity(ent, Gestures).active
    sensor = esper.component_for_entity(ent, SensorInput)
    puppet = esper.component_for_entity(ent, Puppet)
    stopped = None
    for i in range(15):                                 # no fresh frames; lost_for grows
        clock.t = 2.5 + i * DT
        sensor.lost_for, puppet.updated = (i + 1) * DT, False
        esper.process(DT)
        if any(e.kind == "stop" for e in esper.component_for_entity(ent, Gestures).events):
            stopped = sensor.lost_for
            break
    assert stopped == pytest.approx(0.25, abs=DT)
    assert "walk_in_place" not in esper.component_for_entity(ent, Gestures).active


def test_walk_in_place_system_treats_a_frozen_sensor_as_lost(world):
    clock = Clock()
    esper.add_processor(WalkInPlaceSystem(clock, gs.WalkSettings()))
    ent = _character()
    _drive(ent, clock, *WALK, 2.5)
    sensor = esper.component_for_entity(ent, SensorInput)
    sensor.frozen_for = 0.3                             # bit-identical frames for 0.3 s
    clock.t = 2.5
    esper.process(DT)
    stops = [e for e in esper.component_for_entity(ent, Gestures).events if e.kind == "stop"]
    assert stops
    assert stops[0].data["reason"] == "lost"


def test_run_in_place_system_takes_over_at_a_running_cadence(world):
    clock = Clock()
    esper.add_processor(RunInPlaceSystem(clock, RunSettings()))
    ent = _character()
    g = esper.component_for_entity(ent, Gestures)
    g.active["walk_in_place"] = GestureActivity(True, "walk", 2.0, 3.2, 1.0, 1)
    for i in range(2):
        g.events = [GestureEvent("walk_in_place", "step", i * DT, {"foot": "left"})]
        clock.t = i * DT
        esper.process(DT)
    run = g.active["run_in_place"]
    assert run.gait == "run"
    assert run.precedence == 2
    assert run.speed == pytest.approx(gs.speed_from_cadence(3.2, esper.component_for_entity(ent, Stepping).user_height,
                                                           "run"))
    assert [e.kind for e in g.events if e.name == "run_in_place"] == ["start"]


def _run_steps(ent, clock, flights, t0=0.0, step=0.35):
    """Walking-in-place steps at a walking cadence (2 steps/s), each after a tick whose fresh
    contact shows flight or not (flights: a flag per step); the run gesture's events (t, kind)."""
    contact = esper.component_for_entity(ent, Contact)
    puppet = esper.component_for_entity(ent, Puppet)
    g = esper.component_for_entity(ent, Gestures)
    g.active["walk_in_place"] = GestureActivity(True, "walk", 1.5, 2.0, 0.0, 1)
    out = []
    for k, flight in enumerate(flights):
        for j, (fl, ev) in enumerate(((flight, []), (False, [GestureEvent("walk_in_place", "step", 0.0, {})]))):
            clock.t = puppet.t = t0 + k * step + j * DT
            contact.flight, puppet.updated, g.events = fl, True, list(ev)
            esper.process(DT)
            out += [(k, e.kind) for e in g.events if e.name == "run_in_place"]
    return out


def test_run_in_place_goes_on_through_a_missed_flight_and_ends_on_the_second_step_without(world):
    """Hysteresis (RunSettings.exit_steps): a run's flights missed every other step keep it
    running; two steps in a row without flight end it there, and the flights it had are spent:
    it does not start again on the next tick from them (a tick-by-tick flicker), only on new ones."""
    clock = Clock()
    esper.add_processor(RunInPlaceSystem(clock, RunSettings()))
    ent = _character()
    flights = [True, True, False, True, False, True, True, False, False, False, True, True]
    events = _run_steps(ent, clock, flights)
    # (a count of 2 flights in the last 4 steps alone: the stop at step 9; without the flights
    # spent, a start again on the tick after the stop)
    assert events == [(1, "start"), (8, "stop"), (11, "start")]


def test_run_in_place_needs_two_steps_before_trusting_the_cadence(world):
    clock = Clock()
    esper.add_processor(RunInPlaceSystem(clock, RunSettings()))
    ent = _character()
    g = esper.component_for_entity(ent, Gestures)
    g.active["walk_in_place"] = GestureActivity(True, "walk", 2.0, 3.2, 1.0, 1)
    g.events = [GestureEvent("walk_in_place", "start", 0.0, {})]
    esper.process(DT)
    assert "run_in_place" not in g.active


def test_navigation_picks_the_highest_precedence_and_passes_landings(world):
    esper.add_processor(NavigationSystem())
    ent = _character()
    g = esper.component_for_entity(ent, Gestures)
    g.active = {"walk_in_place": GestureActivity(True, "walk", 1.2, 1.6, 1.0, 1),
                "run_in_place": GestureActivity(True, "run", 3.0, 3.2, 1.5, 2),
                "hands_up": GestureActivity(False, "", 0.0, 0.0, 0.0, 9)}
    g.events = [GestureEvent("walk_in_place", "step", 2.0, {"foot": "right"})]
    esper.process(DT)
    nav = esper.component_for_entity(ent, Navigation)
    assert (nav.gesture, nav.gait, nav.target_speed, nav.landed) == ("run_in_place", "run", 3.0, 1)
    assert nav.since == 1.5
    g.active = {}
    esper.process(DT)
    assert not nav.active
    assert nav.target_speed == 0.0


def test_choose_ignores_non_locomotion_gestures():
    assert choose({"a": GestureActivity(False, precedence=5)}) is None
    assert choose({"a": GestureActivity(True, precedence=1), "b": GestureActivity(True, precedence=3)})[0] == "b"


def test_precedence_is_not_esper_priority(world):
    """esper overwrites a processor's `priority` with its run order: the gesture's own ranking is
    `precedence` and survives add_processor."""
    sys = RunInPlaceSystem(Clock(), RunSettings())
    esper.add_processor(sys, priority=4999)
    assert sys.priority == 4999
    assert sys.precedence == 2


# ------------------------------------------------------------------------------ a plug-in gesture

class HandsUp(GestureSystem):
    """Both hands above the head (the sensor's own joints): a start event, then a stop event."""

    name = "hands_up"

    def update(self, view):
        frame = view.sensor.frame
        if frame is None or not view.fresh:
            return
        from game.sensor.frame import INDEX

        p = frame.positions
        up = bool(min(p[INDEX["left_hand"], 1], p[INDEX["right_hand"], 1]) > p[INDEX["head"], 1])
        was = bool(self.state(view, False))
        if up != was:
            self.emit(view, "start" if up else "stop")
            self.set_active(view, GestureActivity(False) if up else None)
        self.set_state(view, up)


class LeanToWalk(GestureSystem):
    """A locomotion plug-in of higher precedence: while the hands are up, walk at 0.5 m/s."""

    name = "lean_to_walk"
    locomotion = True
    precedence = 5

    def update(self, view):
        on = "hands_up" in view.gestures.active
        self.set_active(view, GestureActivity(True, "walk", 0.5, 1.0, view.t, self.precedence) if on else None)


def test_a_plug_in_gesture_needs_no_edit_to_the_existing_systems():
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    timeline = [{"t": 0.0, "action": "stand"}, {"t": 1.0, "action": "arms", "pose": "up"},
                {"t": 2.5, "action": "arms", "pose": "down"}]
    with Simulation(open_source("performer:3", timeline=timeline, noise="off"),
                    gestures=[HandsUp(), LeanToWalk()]) as sim:
        seen, navigating = [], []

        def watch(s):
            seen.extend((round(e.t, 2), e.name, e.kind) for e in s.events())
            navigating.append((s.t, s.get(Navigation).gesture))

        sim.run(4.0, on_tick=watch)
    hands = [(t, k) for t, n, k in seen if n == "hands_up"]
    assert [k for _, k in hands] == ["start", "stop"]
    assert 1.0 < hands[0][0] < 2.0
    assert 2.5 < hands[1][0] < 3.5
    driven = {g for t, g in navigating if hands[0][0] < t < hands[1][0]}
    assert driven == {"lean_to_walk"}                            # NavigationSystem picked it up
    assert not any(n == "walk_in_place" for _, n, _ in seen)     # standing: no walking


@pytest.fixture(scope="module")
def walk_space():
    from game.character import default_character
    from game.motion.splice import library_for

    return library_for(default_character()).spaces["walk"]


def test_the_remembered_speed_bound_is_the_blend_spaces_own_at_any_turn_rate(walk_space):
    """The gesture's per-tick bound (nodes BOUND_TURN_STEP apart, linear between, remembered) is
    BlendSpace.speed_bounds: exactly at a node, within 1 cm/s between, clamped beyond the
    examples' turn range."""
    from systems import gesture as gsys

    for c in (1.4, 1.6, 1.9):
        for turn in (-3.0, -1.3, -0.52, -0.05, 0.37, 0.74, 3.0):
            exact = walk_space.speed_bounds(c, gsys.SPEED_BOUND_TIME_SCALE, turn)
            assert gsys._speed_bounds(walk_space, c, turn) == pytest.approx(exact, abs=0.01)
        node = 6 * gsys.BOUND_TURN_STEP
        assert gsys._speed_bounds(walk_space, c, node) == pytest.approx(
            walk_space.speed_bounds(c, gsys.SPEED_BOUND_TIME_SCALE, node), abs=1e-12)
    assert gsys._speed_bounds(walk_space, 1.6, 9.0) == gsys._speed_bounds(walk_space, 1.6, 3.0)


def test_in_step_speed_asks_a_turning_character_for_the_shorter_steps_it_can_walk(world, walk_space):
    """A weaving walk blends the turning clips, whose steps are shorter: the target is bounded by
    what the character can walk at the turn rate LocomotionSystem asked for (the slalom's target
    used to be the straight walk's, 0.113 m/s steady RMSE)."""
    from components.locomotion import Locomotion
    from components.splice import Motion
    from game.motion.splice import MotionLibrary
    from systems.gesture import SPEED_BOUND_TIME_SCALE, GestureView, in_step_speed

    loc = Locomotion()
    ent = esper.create_entity(Motion(MotionLibrary({"walk": walk_space})), loc)
    view = GestureView(ent, 0.0, DT, None, None, None, None, True)
    c = 1.6
    straight = in_step_speed(view, "walk", c, 5.0)
    assert straight == pytest.approx(walk_space.speed_bounds(c, SPEED_BOUND_TIME_SCALE, 0.0)[1], abs=0.01)
    loc.turn_rate = 0.7
    turning = in_step_speed(view, "walk", c, 5.0)
    assert turning == pytest.approx(walk_space.speed_bounds(c, SPEED_BOUND_TIME_SCALE, 0.7)[1], abs=0.01)
    assert turning < 0.92 * straight
    assert in_step_speed(view, "walk", c, 0.1) == pytest.approx(walk_space.speed_bounds(c, 1.3, 0.7)[0], abs=0.01)
    assert in_step_speed(view, "walk", 0.0, 0.3) == 0.3              # no cadence: no bound


def test_footwork_fills_every_field_like_the_constructor(world):
    """footwork builds its Footwork without __init__ (gs.footwork_of): every field given, the
    constructor's values, still frozen."""
    import dataclasses

    from systems.gesture import GestureView, footwork

    ent = _character()
    view = GestureView(ent, 0.5, DT, esper.component_for_entity(ent, Puppet), esper.component_for_entity(ent, Contact),
                       esper.component_for_entity(ent, SensorInput), esper.component_for_entity(ent, Gestures), True)
    for fresh in (True, False):
        obs = footwork(view, "knee", fresh)
        names = [f.name for f in dataclasses.fields(gs.Footwork)]
        assert sorted(vars(obs)) == sorted(names)
        ref = gs.Footwork(**vars(obs))
        assert all(getattr(ref, n) is getattr(obs, n) for n in names)
        with pytest.raises(dataclasses.FrozenInstanceError):
            obs.t = 1.0


def test_a_standing_user_has_no_cadence_and_asks_for_no_speed():
    """The performer standing with realistic noise sways a foot off its contact every few tenths
    of a second; the cadence of those lift-offs read 3-10 steps/s and the target 1.27 m/s, with
    one stray valid step kept for good. Standing, both are 0; stepping, the first cadence is
    measured within the bout (not from that stray step 10 s before)."""
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    cadence, target, t = [], [], []
    with Simulation(open_source("performer:7", timeline=[(0.0, "stand"), (12.0, "walk")])) as sim:
        for _ in range(30 * 16):
            sim.tick(1 / 30)
            st = sim.get(Stepping)
            cadence.append(st.cadence), target.append(st.target_speed), t.append(sim.t)
    cadence, target, t = np.array(cadence), np.array(target), np.array(t)
    standing = t < 12.0
    assert np.all(cadence[standing] == 0.0)
    assert np.all(target[standing] == 0.0)
    stepping = cadence[t > 13.5]
    assert np.all((stepping > 1.3) & (stepping < 2.1))        # the performer's 1.7 steps/s, not 0.16


def test_recent_events_keep_one_bout_of_stepping():
    ev = ((1.0, 0), (1.5, 1))
    assert gs.recent_events(ev, (2.0, 0), 6, 2.0) == ((1.0, 0), (1.5, 1), (2.0, 0))
    assert gs.recent_events(ev, (9.0, 0), 6, 2.0) == ((9.0, 0),)          # after a pause: a new bout
    long = tuple((0.5 * k, k % 2) for k in range(6))
    assert gs.recent_events(long, (3.0, 0), 6, 2.0) == (*long[1:], (3.0, 0))


def _walk_record(sim, ent):
    from components.gesture import GestureState

    w = sim.get(GestureState, ent).states.get("walk_in_place")
    if w is None:
        return None
    return (w.phase, w.event, w.landings, w.supports, tuple((k, c, x.tolist(), p) for k, c, x, p in w.dps),
            *(getattr(w.swings, f).tolist() for f in ("frames", "support", "peak", "height", "twist", "tilt",
                                                       "travel", "flex", "reach", "carried_since", "held")),
            w.swings.start.tolist(), w.cues.origin.tolist(), w.cues.peak.tolist(), w.cues.frames.tolist(),
            w.cues.support.tolist())


@pytest.mark.realdata
def test_walking_in_place_of_many_characters_at_once_is_each_one_alone():
    """WalkInPlaceSystem measures two or more characters' frames in one call (gesture.walk_measures):
    every tick's walk state (swings, cues, decision points, phase, events) of each of three real
    Kinect recordings in one world is, bit for bit, what it is in a world of its own."""
    from game.sensor.formats import read_recording
    from game.sensor.replay import ReplaySource
    from game.simulation import Simulation
    from tests.conftest import shared

    root = shared("kinect", "kinder-gator-dev")
    names = ("p565_17-Walk-in-place-1", "p106_19-Run-in-place", "p103_16-Kick")
    seqs = [read_recording(sorted(root.rglob(f"POSE-{n}*.csv"))[0]) for n in names]
    together = Simulation()
    ents = [together.add_character(ReplaySource(s)) for s in seqs]
    alone = [Simulation(ReplaySource(s)) for s in seqs]
    try:
        dps = events = 0
        for _ in range(int(5.0 / DT)):
            together.tick()
            for sim, ent in zip(alone, ents, strict=True):
                sim.tick()
                a, b = _walk_record(together, ent), _walk_record(sim, sim.entities[0])
                assert repr(a) == repr(b)               # (repr: every float exactly, NaN equal to NaN)
                dps += bool(a and a[4])
                events += bool(a and a[1])
        assert dps > 0
        assert events > 0
    finally:
        together.close()
        for sim in alone:
            sim.close()
