"""When the foot lock holds a foot: through the splice's fades, the feet both sources plant
(systems.footlock.lock_mode, FootLockSettings.fade_lock), fading out counting the feet the
halted animation has on the floor (fade_low); walking, with touch_height set (off by default), a
foot from the moment it comes down onto the ground (systems.footlock.touching). Known answers;
on the shipped `straight` walk the held feet standing still and the walking foot sliding each
takes off; on `jump_and_kick` the stops' fade outs, and the joints within their sources after them
whatever the chase's share (chase_share; its own known answers are in tests/systems/test_ground.py);
on the dev recordings the release hold (release_clear: tests/systems/test_splice_system.py has its
known answers)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from components.splice import FootLock
from game.config import FootLockSettings
from game.motion import metrics
from game.scenario import load_scenario, run_scenario, scenario_for
from systems.footlock import CAUGHT_UP, SINKING, fading_stance, held_where_it_was, lock_mode, near_floor, touching
from tests.conftest import kinder_gator

T, F = True, False


def _lock(locked=(F, F), anchor=((0.0, 0.0, 0.0), (0.3, 0.0, 0.0)), previous=None, weight=(1.0, 1.0)) -> FootLock:
    anchor = np.array(anchor, dtype=float)
    previous = anchor.copy() if previous is None else np.array(previous, dtype=float)
    return FootLock(np.array(locked), anchor, np.array(weight, dtype=float), np.zeros(2), previous, np.zeros(2, bool))


def _mode(weight, plants, user, lock, acting=False, fading_in=False, low=(F, F), **settings):
    return [m.tolist() for m in lock_mode(weight, np.array(plants), np.array(user), lock, FootLockSettings(**settings),
                                          acting, fading_in, np.array(low))]


def _replay(name: str):
    """The scenario that replays the Kinder-Gator dev recording `name` (skips without ../shared)."""
    (path,) = kinder_gator(name)
    return scenario_for(f"replay:{path}")


def _holding_lowers_the_walks_sliding(name: str, field: str, held: float, unheld: float, factor: float) -> None:
    """The dev recording `name` replayed with FootLockSettings.`field` at `held` slides its walk's
    feet less than `factor` x at `unheld`, and at neither does a transition outrun its sources."""
    sc = _replay(name)
    runs = []
    for value in (held, unheld):
        cfg = dataclasses.replace(sc.config, footlock=dataclasses.replace(sc.config.footlock, **{field: value}))
        runs.append(run_scenario(sc.replace(config=cfg)).metrics)
    sliding = [m["foot_sliding_mps"]["walking"] for m in runs]
    assert sliding[0] < factor * sliding[1], sliding
    assert all(m["transition_ratio"] <= 1.0 for m in runs), [m["transition_ratio"] for m in runs]


def test_walking_locks_the_mocaps_stance_feet():
    assert _mode(0.8, (T, F), (F, T), _lock()) == [[T, F], [F, F], [F, F]]


def test_fading_locks_only_the_feet_both_sources_plant():
    assert _mode(0.3, (T, T), (T, F), _lock()) == [[T, F], [F, T], [T, F]]
    assert _mode(0.5, (T, T), (T, F), _lock()) == [[T, F], [F, T], [T, F]]      # 0.5 still fades
    assert _mode(0.55, (T, T), (T, F), _lock()) == [[T, T], [F, F], [F, F]]     # above it the mocap's plants
    # while an action plays over the pose, its clip has the legs: nothing held
    assert _mode(0.3, (T, T), (T, T), _lock(), acting=True) == [[F, F], [T, T], [F, F]]
    assert _mode(0.3, (T, T), (T, F), _lock(), fade_lock=False) == [[F, F], [T, T], [F, F]]


def test_a_fade_ins_first_quarter_holds_every_foot_the_user_has_down():
    assert _mode(0.2, (F, T), (T, T), _lock(), fading_in=True) == [[T, T], [F, F], [T, T]]
    assert _mode(0.25, (F, F), (T, F), _lock(), fading_in=True) == [[T, F], [F, T], [T, F]]
    # past fade_in_hold, fading out, or with it off: the feet both sources plant
    assert _mode(0.3, (F, T), (T, T), _lock(), fading_in=True) == [[F, T], [T, F], [F, T]]
    assert _mode(0.2, (F, T), (T, T), _lock()) == [[F, T], [T, F], [F, T]]
    assert _mode(0.2, (F, T), (T, T), _lock(), fading_in=True, fade_in_hold=0.0) == [[F, T], [T, F], [F, T]]
    # an action's clip has the legs
    assert _mode(0.2, (F, T), (T, T), _lock(), acting=True, fading_in=True) == [[F, F], [T, T], [F, F]]


def test_a_fade_ins_first_quarter_also_holds_a_foot_near_the_floor():
    # the user's left foot up (landing or lifting) but its sole within fade_in_low: held with the right
    assert _mode(0.2, (F, F), (F, T), _lock(), fading_in=True, low=(T, F)) == [[T, T], [F, F], [T, T]]
    assert _mode(0.2, (F, F), (F, F), _lock(), fading_in=True, low=(T, F)) == [[T, F], [F, T], [T, F]]
    # not in the first quarter, not fading in, or an action playing: the low foot is not held
    assert _mode(0.3, (F, F), (F, T), _lock(), fading_in=True, low=(T, F)) == [[F, F], [T, T], [F, F]]
    assert _mode(0.2, (F, F), (F, T), _lock(), low=(T, F)) == [[F, F], [T, T], [F, F]]
    assert _mode(0.2, (F, F), (F, T), _lock(), acting=True, fading_in=True, low=(T, F)) == [[F, F], [T, T], [F, F]]


def test_a_foot_near_the_floor_is_one_whose_sole_is_under_the_height():
    sole = np.array([0.04, 0.04])
    anim = np.array([[0.1, 0.06, 0.0], [0.2, 0.07, 0.0]])            # soles 2 and 3 cm up
    assert near_floor(anim, sole, 0.025).tolist() == [T, F]
    assert near_floor(anim, sole, 0.04).tolist() == [T, T]
    assert near_floor(anim - [0, 0.05, 0], sole, 0.025).tolist() == [T, T]     # sunk into the floor: on it
    assert near_floor(anim - [0, 0.05, 0], sole, 0.0).tolist() == [F, F]       # 0: off, whatever the soles


def test_a_fade_ins_hold_starts_where_the_animation_had_the_foot_last_tick():
    lock = _lock(locked=(F, T), anchor=((0.0, 0.0, 0.0), (0.3, 0.0, 0.0)),
                 previous=((0.02, 0.01, 0.0), (0.35, 0.0, 0.0)))
    locked, anchor = held_where_it_was(lock, np.array([T, T]))
    assert locked.tolist() == [T, T]
    assert anchor.tolist() == [[0.02, 0.01, 0.0], [0.3, 0.0, 0.0]]     # a foot already locked keeps its anchor
    assert lock.locked.tolist() == [F, T]                               # (pure: the lock is not changed)
    # not held, released this stance already, or no last tick: as it was
    for held, spent, previous in (((F, F), (F, F), None), ((T, F), (T, F), None),
                                  ((T, F), (F, F), ((np.nan,) * 3, (0.3, 0.0, 0.0)))):
        lk = _lock(previous=previous)
        lk.spent = np.array(spent)
        locked, anchor = held_where_it_was(lk, np.array(held))
        assert locked.tolist() == [F, F]
        assert np.array_equal(anchor, lk.anchor)


def test_a_foot_held_as_the_fade_ends_stays_held_until_the_user_lifts_it():
    held = _lock(locked=(T, T))
    assert _mode(0.0, (F, F), (T, F), held) == [[T, F], [F, T], [T, F]]
    assert _mode(0.0, (F, F), (T, F), held, grounded=False) == [[F, F], [T, T], [F, F]]
    # puppetry starts no lock of its own: grounding holds the puppet's feet
    assert _mode(0.0, (F, F), (T, T), _lock()) == [[F, F], [T, T], [F, F]]


def test_a_released_foot_chases_until_it_has_caught_up():
    behind = _lock(previous=((0.1, 0.0, 0.0), (0.3 + 0.5 * CAUGHT_UP, 0.0, 0.0)))
    assert _mode(0.0, (F, F), (F, F), behind) == [[F, F], [F, T], [T, F]]
    # fading, it is carried: the fade's joints are held to its sources' speeds, and a chase's IK is not
    assert _mode(0.3, (F, F), (F, F), behind) == [[F, F], [T, T], [F, F]]
    # the offset already blended out (weight 0): nothing to chase
    assert _mode(0.0, (F, F), (F, F), _lock(previous=((0.1, 0, 0), (0.3, 0, 0)), weight=(0.0, 0.0)))[2] == [F, F]
    # ... beside a foot still held (so the mode looks at the lock's offsets at all)
    spent = _lock(locked=(T, F), previous=((0.0, 0, 0), (0.4, 0, 0)), weight=(1.0, 0.0))
    assert _mode(0.0, (F, F), (T, F), spent) == [[T, F], [F, T], [T, F]]


def test_fading_out_a_foot_the_halted_animation_has_on_the_floor_counts_as_the_mocaps():
    assert fading_stance([F, F], [0.004, 0.02], 0.01).tolist() == [T, F]
    assert fading_stance([F, T], [0.004, 0.02], 0.01).tolist() == [T, T]       # its plants stay
    assert fading_stance([F, F], [0.004, 0.02], 0.0).tolist() == [F, F]        # off
    assert fading_stance([F, F], [np.nan, -0.001], 0.01).tolist() == [F, T]    # (a sole under the floor is on it)


def test_the_settings_refuse_a_share_or_a_height_out_of_range():
    for bad in ({"fade_low": -0.01}, {"fade_low": 0.05}, {"chase_share": 0.0}, {"chase_share": 1.5},
                {"fade_in_hold": -0.1}, {"fade_in_hold": 0.6}, {"fade_in_low": -0.01}, {"fade_in_low": 0.05}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            FootLockSettings(**bad)


def test_no_locking_no_mode():
    assert _mode(0.8, (T, T), (T, T), _lock(), enabled=False) == [[F, F], [T, T], [F, F]]


def test_a_foot_touches_down_when_its_sole_comes_under_the_touch_height():
    sole = np.array([0.04, 0.04])
    anim = np.array([[0.1, 0.049, 0.0], [0.1, 0.049, 0.0]])        # both soles 9 mm up
    prev = np.array([[0.0, 0.055, 0.0], [0.0, 0.049 + 0.5 * SINKING, 0.0]])
    assert touching(anim, prev, sole, 0.01).tolist() == [T, F]     # the second is all but still
    assert touching(anim, prev[::-1], sole, 0.01).tolist() == [F, T]
    assert touching(anim + [0, 0.002, 0], prev + [0, 0.002, 0], sole, 0.01).tolist() == [F, F]   # 11 mm up
    assert touching(anim, anim - [0, 0.004, 0], sole, 0.01).tolist() == [F, F]                  # rising
    assert touching(anim, np.full((2, 3), np.nan), sole, 0.01).tolist() == [F, F]              # no last tick
    assert touching(anim, anim, sole, 0.01).tolist() == [F, F]                                 # standing low


VARIANTS = {"shipped": {}, "no fade lock": {"fade_lock": False}, "no touch lock": {"touch_height": 0.0},
            "no heel rise": {"heel_rise": False}}


def _variants(scenario: str, variants: dict) -> dict:
    """{variant: (trace, metrics)} of a shipped scenario run with each variant's FootLockSettings."""
    sc = load_scenario(scenario)
    out = {}
    for name, kw in variants.items():
        cfg = dataclasses.replace(sc.config, footlock=dataclasses.replace(sc.config.footlock, **kw))
        r = run_scenario(sc.replace(config=cfg))
        out[name] = (r.trace, r.metrics)
    return out


@pytest.fixture(scope="module")
def straight() -> dict:
    return _variants("straight", VARIANTS)


def _fading_both_down(trace) -> np.ndarray:
    """(F, 2) the fade ticks (splice weight in (0, 0.5]) whose foot both the user and the mocap have
    down on that tick and the one before."""
    both = np.asarray(trace.in_contact, bool) & np.asarray(trace.mocap_contacts, bool)
    fading = (trace.weight > 0.0) & (trace.weight <= 0.5)
    pick = both & fading[:, None]
    pick[1:] &= both[:-1] & fading[:-1, None]
    pick[0] = False
    return pick


def test_the_fades_hold_the_feet_both_sources_plant(straight):
    speeds = {k: metrics.horizontal_speed(tr.feet, tr.dt)[_fading_both_down(tr)] for k, (tr, _) in straight.items()}
    assert len(speeds["shipped"]) >= 10
    assert speeds["shipped"].max() < 0.002, speeds["shipped"]
    assert np.median(speeds["no fade lock"]) > 0.05      # unheld: the root's start and the blend's drift


def test_each_lock_lowers_the_walking_foot_sliding_and_keeps_the_seams(straight):
    sliding = {k: m["foot_sliding_mps"]["walking"] for k, (_, m) in straight.items()}
    assert sliding["shipped"] < sliding["no fade lock"] - 0.001, sliding
    # the touch-down lock: 0.081 -> 0.062, the clips' own 0.086
    assert sliding["shipped"] < sliding["no touch lock"] - 0.01, sliding
    assert sliding["shipped"] < straight["shipped"][1]["clip_foot_sliding_mps"]["walking"] - 0.01
    for _, m in straight.values():
        assert m["seam_ratio"] <= 1.0, m
        assert m["transition_ratio"] <= 1.0, m
    for tr, _ in straight.values():             # the standing feet after the fades still stand still
        pup = tr.state == "puppetry"
        held = np.asarray(tr.in_contact, bool) & pup[:, None]
        held[1:] &= held[:-1]
        held[0] = False
        assert np.percentile(metrics.horizontal_speed(tr.feet, tr.dt)[held], 95) < 0.03


STOPS = {"shipped": {}, "no fade_low": {"fade_low": 0.0}, "full chase": {"chase_share": 1.0}}


@pytest.fixture(scope="module")
def jump_and_kick() -> dict:
    return {name: m for name, (_, m) in _variants("jump_and_kick", STOPS).items()}


def test_the_stops_fade_outs_hold_the_feet_and_the_chase_after_them_keeps_the_joints_within_their_sources(
        jump_and_kick):
    # without fade_low the six stops' fade outs slide both feet at 0.6-1.5 m/s for 6-8 ticks each;
    # at either chase share the joints after them stay within their sources
    sliding = {k: m["foot_sliding_mps"]["walking"] for k, m in jump_and_kick.items()}
    assert sliding["shipped"] < sliding["no fade_low"] - 0.015, sliding
    for m in jump_and_kick.values():
        assert m["transition_ratio"] <= 1.0, m
    for m in jump_and_kick.values():
        assert m["puppetry_foot_slide_cmps"]["p95"] <= 3.0
        assert m["actions"] == {"jump": 1, "kick": 2}


def test_a_chasing_foot_closes_only_while_the_user_has_it_up():
    from systems.footlock import foot_lock_update

    lock = _lock(previous=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), anchor=((0.1, 0.0, 0.0), (0.1, 0.0, 0.0)))
    anim = np.array([[0.0, 0.002, 0.0], [0.0, 0.002, 0.0]])      # both animated feet risen 2 mm this tick
    new, _ = foot_lock_update(lock, np.array([F, F]), anim, 1 / 30, FootLockSettings(), chase=np.array([T, T]),
                              share=np.array([0.5, 0.0]))
    closed = 0.1 - new.anchor[:, 0]
    assert closed[0] == pytest.approx(0.5 * 0.002, abs=1e-12)   # half the room the animated step leaves
    assert closed[1] == 0.0                                     # a foot the user has down holds its offset
    assert new.weight.tolist() == [1.0, 1.0]                    # (both still chasing: held at full weight)


@pytest.mark.realdata
def test_grounded_puppetry_no_longer_slides_a_chasing_foot_along_the_floor():
    # p290's climbing of an imaginary ladder: a false start's fade leaves a foot behind, which then
    # chased the puppet's foot on every tick, on the ground too (the closing move from the grounded
    # foot's jitter): its standing feet's 95th percentile was 2.2 cm/s; 0.006 closing only while up
    m = run_scenario(_replay("p290_25")).metrics
    assert m["puppetry_foot_slide_cmps"]["p95"] <= 0.5
    assert m["puppetry_foot_slide_cmps"]["median"] <= 0.5


@pytest.mark.realdata
def test_a_halting_fade_out_holds_the_feet_within_the_sliding_band():
    """p290's ladder (a child): its fade outs halt with soles 1-2.5 cm up, which at fade_low 0.01
    neither source held, and the blend slid them to the user's feet (walking 0.148 m/s); at the
    default 0.025 they are held (0.101), with no transition outrunning its sources."""
    assert FootLockSettings().fade_low == 0.025
    _holding_lowers_the_walks_sliding("p290_25", "fade_low", 0.025, 0.01, 0.8)


@pytest.mark.realdata
def test_a_runs_fade_out_holds_only_what_the_run_plants():
    # fade_low is for a walk's stop: with a run's fade outs too, p103's run in place skated planted
    # feet (skating_ratio_planted 0.0057 -> 0.017; 0.0101 -> 0.0202 since the harvest takes each
    # decision point once, which moved where its walk starts): a running clip's low foot is not a
    # stance. The 0.0057 (0 before the run's stride warp, which moves where its fade out halts) is the
    # halted run's planted left foot, which the lock lets go to the user's lifted one once the weight
    # is under 0.5 (lock_mode), gliding 4 cm a tick at 5-8 cm over the floor for three ticks
    m = run_scenario(_replay("p103_54")).metrics
    assert m["foot_sliding_mps"]["running"] is not None
    assert m["skating_ratio_planted"] <= 0.015


@pytest.mark.realdata
def test_a_fade_ins_first_quarter_holds_the_users_standing_feet():
    """p169's run in place as fast as it can: its walk is only the fade in before the run, where
    the pose is nearly the user's. With fade_in_hold every foot the user has down (on this tick
    and the one before) while the weight is in (0, 0.25] stands still, and the walk's foot
    sliding falls (0.110 m/s unheld, 0 held; the clips' own 0.087); unheld, the blend moved the
    user's standing foot at up to 0.17 m/s."""
    sc = _replay("p169_20")
    runs = {}
    for name, hold in (("held", sc.config.footlock.fade_in_hold), ("unheld", 0.0)):
        cfg = dataclasses.replace(sc.config, footlock=dataclasses.replace(sc.config.footlock, fade_in_hold=hold))
        runs[name] = run_scenario(sc.replace(config=cfg))
    assert runs["held"].trace.weight.max() > 0.0
    speeds = {}
    for name, r in runs.items():
        tr = r.trace
        down = np.asarray(tr.in_contact, bool)
        early = (tr.weight > 0.0) & (tr.weight <= 0.25) & (tr.target_speed > 0.0)
        pick = down & early[:, None]
        pick[1:] &= down[:-1] & early[:-1, None]
        pick[0] = False
        speeds[name] = metrics.horizontal_speed(tr.feet, tr.dt)[pick]
    assert len(speeds["held"]) >= 3
    assert speeds["held"].max() < 0.002, speeds["held"]
    assert speeds["unheld"].max() > 0.1, speeds["unheld"]
    held, unheld = (runs[k].metrics["foot_sliding_mps"]["walking"] for k in ("held", "unheld"))
    assert held < 0.7 * unheld, (held, unheld)
    for r in runs.values():
        assert r.metrics["transition_ratio"] <= 1.0


@pytest.mark.realdata
def test_a_fade_in_holds_a_foot_the_kinect_moves_along_the_floor():
    """p290's run in place (a child): its walk is the two fade-in ticks before the run. The user's
    contacts have the left foot up, but its sole stays under 1 cm and the Kinect moves it 1.5 cm a
    tick along the floor. With fade_in_low a foot that low is held in the fade's first quarter, so
    the walk's foot sliding falls (0.239 m/s with fade_in_low at 0, 0 held) and no transition
    outruns its sources."""
    _holding_lowers_the_walks_sliding("p290_54", "fade_in_low", FootLockSettings().fade_in_low, 0.0, 0.7)


@pytest.mark.realdata
def test_a_fade_ins_first_tick_holds_the_feet_where_they_were():
    """p290's fast walk in place (a child): its walk is one tick, the fade in's first, before the
    run takes over. The user's left foot comes down with its sole under 1 cm, moving 2.6 cm that
    tick; a lock that started where the foot was on that tick let the tick's step through, and the
    walk slid 0.357 m/s (its clips' 0.086). Held where it was the tick before, the walk's feet
    stand still."""
    m = run_scenario(_replay("p290_53")).metrics
    walking, clips = m["foot_sliding_mps"]["walking"], m["clip_foot_sliding_mps"]["walking"]
    assert walking <= 0.5 * clips, (walking, clips)
    assert m["transition_ratio"] <= 1.0


@pytest.mark.realdata
def test_the_fade_outs_hold_only_what_both_sources_plant():
    """fade_in_hold is for the fade ins: holding every foot the user has down in the fade outs as
    well (to 0.25 of the weight), the released foot's IK turned p169's ladder's joints faster than
    their sources (transition 1.00 -> 1.02)."""
    m = run_scenario(_replay("p169_39")).metrics
    assert m["foot_sliding_mps"]["walking"] is not None
    assert m["transition_ratio"] <= 1.0


@pytest.mark.realdata
def test_a_walk_that_starts_on_a_landing_leads_with_that_foot():
    """p169's fast run in place starts walking on the tick the user lands the left foot, before
    the recogniser counts that step (sp.start_landings): the mocap leads with the left, so through
    the fade in it plants no foot the user has up (from the valid steps alone it planted the
    right, which the user was lifting, for the fade's first five ticks), and the walk slides no
    more than its clips."""
    r = run_scenario(_replay("p169_20"))
    tr = r.trace
    start = int(np.flatnonzero(tr.weight > 0.0)[0])
    fade = np.arange(start, start + int(np.argmax(tr.weight[start:] >= 0.5)))
    assert len(fade) >= 4
    plants, user = np.asarray(tr.mocap_contacts, bool)[fade], np.asarray(tr.in_contact, bool)[fade]
    assert not (plants & ~user).any(), (plants.astype(int).tolist(), user.astype(int).tolist())
    assert plants.any()
    walking, clips = r.metrics["foot_sliding_mps"]["walking"], r.metrics["clip_foot_sliding_mps"]["walking"]
    assert walking <= clips, (walking, clips)


@pytest.mark.realdata
def test_the_release_hold_takes_a_fast_walk_within_its_clips():
    """p106's fast walk in place (a child, the walk played up to 1.4x): at each toe-off the clip
    slides the lifted foot along the floor at up to 1.9 m/s. Held where it stood until its sole
    clears the floor, and gliding back on the arc (FootLockSettings.release_clear), the walk slides
    its feet less than its clips do (0.104 -> 0.079 m/s, the clips' 0.087), and no joint outruns
    its sources at a seam or a transition either way."""
    sc = _replay("p106_18")
    shipped = sc.config.footlock.release_clear
    assert shipped > 0.0
    runs = {}
    for clear in (shipped, 0.0):
        cfg = dataclasses.replace(sc.config, footlock=dataclasses.replace(sc.config.footlock, release_clear=clear))
        runs[clear] = run_scenario(sc.replace(config=cfg)).metrics
    held, unheld = (runs[c]["foot_sliding_mps"]["walking"] for c in (shipped, 0.0))
    assert held < 0.85 * unheld, (held, unheld)
    assert held <= runs[shipped]["clip_foot_sliding_mps"]["walking"], runs[shipped]["clip_foot_sliding_mps"]
    for m in runs.values():
        assert m["seam_ratio"] <= 1.0, m["seam_ratio"]
        assert m["transition_ratio"] <= 1.0, m["transition_ratio"]


@pytest.mark.realdata
def test_the_release_hold_leaves_a_resyncs_jump_alone():
    """p106's run in place walked: the user lands the left foot again while the avatar's left is
    late in its stance, and the re-sync restarts the left's cycle, whose inertialization slides
    the mocap's left foot 23 cm along the floor. Gait.jumped is set on that tick (a cycle that
    ends into the next is no jump), so the hold does not take that foot: held, then let go at the
    spring's speed, it turned the knee 1.3x faster than the clips do at that seam."""
    from components.splice import Gait

    rows = []
    r = run_scenario(_replay("p106_19"), on_tick=lambda sim: rows.append(
        (sim.get(Gait).lead, sim.get(Gait).phase, sim.get(Gait).jumped, sim.get(Gait).weight)))
    lead, phase, jumped, weight = (np.array(c) for c in zip(*rows, strict=True))
    walking = weight >= 1.0
    back = np.flatnonzero(walking[1:] & walking[:-1] & (lead[1:] == lead[:-1]) & (phase[1:] < phase[:-1])) + 1
    assert len(back) >= 1                                   # the re-sync (the test's premise)
    assert jumped[back].all()
    ends = np.flatnonzero(walking[1:] & walking[:-1] & (lead[1:] != lead[:-1]) & (phase[:-1] > 0.8)
                          & (phase[1:] < 0.2)) + 1          # cycles that ended into the next
    assert len(ends) >= 4
    assert not jumped[ends].any()
    assert jumped[walking].mean() < 0.05
    assert r.metrics["seam_ratio"] <= 1.0, r.metrics["seam_ratio"]
