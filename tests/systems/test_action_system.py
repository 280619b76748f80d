"""The ActionSystem (systems.actions): an action asked for plays over the pose, blended in and out,
moves the character through the level, and holds walking meanwhile; and the shipped action gestures
on the virtual performer's jumps and kicks."""

import math

import esper
import numpy as np
import pytest

from components.action import Action
from components.gesture import GestureActivity, Gestures
from components.navigation import Navigation
from components.pose import GlobalPose
from game.config import SimConfig
from game.sensor.sources import open_source
from game.simulation import Simulation
from game.trace import TraceRecorder, compute_metrics
from systems.gesture import GestureSystem, GestureView
from systems.navigation import NavigationSystem

OFF = SimConfig().with_overrides({"actions": {"gestures": []}})      # only the scripted asks below


class Asker(GestureSystem):
    """A plug-in that asks for actions at given times: [(t, action, foot), ...]."""

    name = "asker"

    def __init__(self, plan=()) -> None:
        super().__init__()
        self.plan = list(plan)

    def update(self, view: GestureView) -> None:
        while self.plan and view.t >= self.plan[0][0] - 1e-9:
            _, action, foot = self.plan.pop(0)
            self.act(view, action, **({"foot": foot} if foot else {}))


def _run(plan, seconds, timeline=None, level="corridor", heading=None, position=None, config=OFF, record=None):
    """Tick a performer with the Asker's plan; rows (t, action, weight, position, pelvis height,
    navigation, started); `record`: a list given the largest joint move of each tick (m, relative
    to the character's ground point)."""
    src = open_source("performer:3", timeline=timeline or [{"t": 0, "action": "stand"}])
    sim = Simulation(src, level=level, config=config, gestures=[Asker(plan)], heading=heading, position=position)
    rows, last = [], None
    for _ in range(int(round(seconds / sim.config.dt))):
        sim.tick()
        a, loc, g = sim.get(Action), sim.locomotion, sim.get(GlobalPose)
        local = g.positions - loc.position
        if record is not None and last is not None:
            record.append(float(np.max(np.linalg.norm(local - last, axis=1))))
        last = local
        rows.append((sim.t, a.name, a.weight, loc.position.copy(), float(g.positions[0, 1]),
                     sim.get(Navigation).gesture, a.started_now))
    return sim, rows


def test_a_jump_asked_for_plays_blended_in_and_out_and_moves_the_character_along_its_heading():
    sim, rows = _run([(1.0, "jump", "")], 4.0, heading=math.radians(90.0), position=np.array([0.0, 0.0, -10.0]))
    try:
        names = [r[1] for r in rows]
        w = np.array([r[2] for r in rows])
        assert "jump" in names
        on = np.flatnonzero(np.array(names) == "jump")
        assert rows[on[0]][0] == pytest.approx(1.0, abs=sim.config.dt)       # it starts on the tick it is asked
        assert w.max() == pytest.approx(1.0)
        assert np.all(np.abs(np.diff(w)) < 0.2)                               # blended, never switched
        assert names[-1] == ""                                                # and over: back to puppetry
        # heading 90 degrees faces +X: the broad jump goes its metre along +X, the pelvis rises in the flight
        travel = rows[-1][3] - rows[0][3]
        assert 0.9 < travel[0] < 1.1
        assert abs(travel[2]) < 0.1
        standing = rows[0][4]
        assert max(r[4] for r in rows) > standing + 0.15
        assert sim.get(Action).counts == {"jump": 1}
        assert sim.get(Action).last == "jump"
    finally:
        sim.close()


def test_the_root_motion_keeps_the_levels_collisions():
    # facing an obstacle 0.2 m beyond the character's disc: the jump's metre is cut short there
    sim, rows = _run([(0.5, "jump", "")], 3.0, heading=math.radians(90.0), position=np.array([0.65, 0.0, 0.0]))
    try:
        radius = sim.config.locomotion.radius
        assert float(sim.level.clearance(np.array([[0.65, 0.0, 0.0]]))[0]) < radius + 0.25
        positions = np.array([r[3] for r in rows])
        assert np.all(sim.level.clearance(positions) >= radius - 1e-6)        # never into it
        assert 0.15 < positions[-1, 0] - 0.65 < 0.5                           # stopped well short of 1 m
    finally:
        sim.close()


def test_an_uninterruptible_action_ignores_new_requests_and_an_interruptible_one_is_replaced():
    sim, rows = _run([(0.5, "jump", ""), (0.8, "jump", ""), (1.0, "kick", "right")], 3.0)
    try:
        assert sim.get(Action).counts == {"jump": 1}
    finally:
        sim.close()
    steps = []
    sim, rows = _run([(0.5, "kick", "right"), (0.9, "kick", "left")], 3.5, record=steps)
    try:
        a = sim.get(Action)
        assert a.counts == {"kick": 2}
        started = [r for r in rows if r[6]]
        assert [r[0] for r in started] == pytest.approx([0.5, 0.9], abs=sim.config.dt)
        # the new kick crossfades from the one shown: on the tick it replaces it no joint moves more
        # than the kicks' own motion moves one on the ticks around it
        i = [k for k, r in enumerate(rows) if r[6]][1]
        assert steps[i - 1] <= max(*steps[i - 4:i - 1], *steps[i:i + 3])
        assert a.last_foot == "left"
    finally:
        sim.close()


def test_an_action_the_character_has_no_clip_for_is_ignored():
    sim, rows = _run([(0.5, "backflip", ""), (0.6, "kick", "")], 2.5)
    try:
        a = sim.get(Action)
        assert a.counts == {"kick": 1}                 # no foot given: the clip's own (the right)
        assert a.last_foot == "right"
    finally:
        sim.close()


def test_walking_waits_while_an_action_plays_and_goes_on_after_it():
    timeline = [{"t": 0, "action": "stand"}, {"t": 0.5, "action": "walk", "cadence": 1.7}]
    sim, rows = _run([(4.0, "kick", "right")], 8.0, timeline=timeline)
    try:
        t = np.array([r[0] for r in rows])
        nav = np.array([r[5] for r in rows])
        acting = np.array([r[1] == "kick" for r in rows])
        assert (nav[(t > 3.0) & (t < 3.95)] == "walk_in_place").all()        # walking before it
        assert (nav[acting] == "").all()                                      # none while it plays
        assert (nav[t > t[acting][-1] + 1.0] == "walk_in_place").any()        # walking again after
    finally:
        sim.close()


def test_a_locomotion_gesture_that_started_with_an_action_drives_nothing_after_it():
    name = "action-test"
    esper.switch_world(name)
    try:
        ent = esper.create_entity(Gestures(), Navigation(), Action())
        nav_sys = NavigationSystem()
        gestures, action = esper.component_for_entity(ent, Gestures), esper.component_for_entity(ent, Action)
        action.quiet_from, action.quiet_to = 4.0, 6.0                        # an action 4.6 - 6.0 s, begun 0.6 s before
        gestures.active["walk_in_place"] = GestureActivity(True, "walk", 1.0, 1.6, 5.5, 1)
        nav_sys.process(1 / 30)
        assert esper.component_for_entity(ent, Navigation).gesture == ""    # began with the action
        gestures.active["walk_in_place"] = GestureActivity(True, "walk", 1.0, 1.6, 3.0, 1)
        nav_sys.process(1 / 30)
        assert esper.component_for_entity(ent, Navigation).gesture == "walk_in_place"   # the user walking on
        action.name = "kick"
        nav_sys.process(1 / 30)
        assert esper.component_for_entity(ent, Navigation).gesture == ""    # none while one plays
    finally:
        esper.switch_world("default")
        esper.delete_world(name)


# -- the shipped action gestures on the virtual performer -----------------------------------------

TIMELINE = [{"t": 0, "action": "stand"}, {"t": 1.5, "action": "jump", "height": 0.15},
            {"t": 4.5, "action": "kick", "foot": "right"}, {"t": 7.0, "action": "walk", "cadence": 1.7},
            {"t": 11.0, "action": "run", "cadence": 2.8}, {"t": 14.0, "action": "stand"}]


@pytest.mark.parametrize("seed", [0, 3])
def test_the_performer_jumping_and_kicking_makes_the_character_jump_and_kick_and_walking_neither(seed):
    src = open_source(f"performer:{seed}", timeline=TIMELINE)
    with Simulation(src, level="corridor") as sim:
        rec = TraceRecorder(sim)
        asked = []
        for _ in range(int(16.0 / sim.config.dt)):
            sim.tick()
            rec.record(sim)
            asked += [(e.t, e.data["action"], e.data.get("foot")) for e in sim.events() if e.kind == "action"]
        trace = rec.finish()
        m = compute_metrics(trace, sim.level, src.ground_truth())
    moves = src.ground_truth().moves
    assert [a[1:] for a in asked] == [("jump", None), ("kick", "right")]    # none while walking or running
    (j0, j1, _, _), (k0, k1, _, _) = moves
    assert j0 < asked[0][0] < j1
    assert k0 < asked[1][0] < k1
    assert m["actions"] == {"jump": 1, "kick": 1}
    assert m["action_seam_ratio"] <= 1.0 + 1e-6
    assert m["upper_body_max_error_deg"] <= 0.5                            # but while the whole-body jump plays


def test_the_hud_shows_the_last_action():
    from game.driver import SimDriver
    from game.level import load_level

    driver = SimDriver(load_level("corridor"), "performer:3")
    try:
        assert driver.press("j")
        for _ in range(60):
            driver.tick(1 / 30)
        assert "last action: jump" in driver.hud_text()
    finally:
        driver.close()


@pytest.mark.realdata
def test_on_the_real_jump_and_kick_recordings_the_blends_keep_within_the_clips_own_speeds():
    """Every Kinder-Gator jump and kick recording replayed: each action's blends in and out turn no
    joint faster than the clip's own 99th percentile or both sources' speeds (action_seam_ratio).
    Before the governor took the first tick of a blend in (from the pose shown the tick before) and
    gave the blend out a hold time of its own, p290's kick read 1.025 and its jump 1.019."""
    from pathlib import Path

    from game import analysis as an
    from game.sensor.formats import read_recording
    from game.sensor.replay import ReplaySource
    from game.trace import action_seams, actions_played
    from tests.conftest import shared

    folders = [Path(shared("kinect", d)) for d in ("kinder-gator-dev", "kinder-gator-dev-wide")]
    paths = [p for d in folders for p in sorted(d.rglob("*.csv"))
             if (lab := an.label_recording(p)) and an.performed_action(lab[1])]
    assert len(paths) == 32
    worst, played = 0.0, 0
    for path in paths:
        with Simulation(ReplaySource(read_recording(path), name=str(path)), level="corridor") as sim:
            rec = TraceRecorder(sim)
            sim.run(60.0, on_tick=rec.record)
            trace = rec.finish()
        ratio = action_seams(trace)
        played += bool(actions_played(trace))
        worst = max(worst, ratio or 0.0)
    assert played >= 29
    assert worst <= 1.0 + 1e-6


def _asked(seeds, seconds, monkeypatch=None):
    """Each performer's action events [(t, action, foot, p)] and the action gestures' decision
    points per tick, with every seed's character in one simulation."""
    sources = [open_source(f"performer:{s}", timeline=TIMELINE) for s in seeds]
    with Simulation(sources[0], level="corridor") as sim:
        ents = [sim.entities[0]] + [sim.add_character(src, position=np.array([2.0 * k, 0.0, 0.0]))
                               for k, src in enumerate(sources[1:], 1)]
        asked = {e: [] for e in ents}
        for _ in range(int(seconds / sim.config.dt)):
            sim.tick()
            for e in ents:
                asked[e] += [(round(ev.t, 6), ev.data["action"], ev.data.get("foot"), ev.data["p"])
                             for ev in sim.events(e) if ev.kind == "action"]
    return [asked[e] for e in ents]


def test_characters_scored_together_ask_for_what_each_asks_for_alone():
    # prepare() scores every character's decision points in one model call; alone, each character
    # is one row of it. Three performers jumping and kicking at their own times
    together = _asked([0, 3, 5], 9.0)
    alone = [_asked([s], 9.0)[0] for s in (0, 3, 5)]
    assert together == alone
    assert all({a[1] for a in asked} == {"jump", "kick"} for asked in together)
