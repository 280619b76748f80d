"""Gesture systems (paper §3.2.2): the base for plug-ins, walking in place, running in place.

Adding a gesture needs no edit to the existing systems: subclass `GestureSystem`, give it a
`name`, implement `update(view)`, and pass an instance to `Simulation(gestures=[...])` (or
`Simulation.add_system`). It runs in the "gesture" stage, after ContactSystem and before
NavigationSystem, in the order the gestures were added; a locomotion gesture declares itself
active with `set_active(view, GestureActivity(locomotion=True, ...))` and NavigationSystem picks
the active one of highest precedence. See docs/gestures.md.

Reads: Puppet, Contact, SensorInput, Gestures, GestureState, Retargeting, Motion and (last tick's
turn rate, for the speed bound) Locomotion.
Writes: Gestures (events and activity under the system's name), GestureState (its own entry),
Stepping (WalkInPlaceSystem).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import esper
import numpy as np

from components.character import Character
from components.contact import Contact
from components.gesture import GestureActivity, GestureEvent, Gestures, GestureState, Stepping
from components.locomotion import Locomotion
from components.puppet import Puppet, Retargeting
from components.sensor import SensorInput
from components.splice import Motion
from components.skeleton import Skeleton
from game.clock import Clock
from game.config import RunSettings, SpliceSettings  # noqa: TC001 (constructor annotations)
from game.motion import contact as ct
from game.motion import gesture as gs
from game.motion import splice as sp
from game.motion import verifier as vf
from systems.static import remembered

HISTORY_LIMIT = 512    # events kept in Gestures.history
NO_FEET = np.zeros(2, dtype=bool)    # (read, never written: no landings or lift-offs this tick)
NO_TRAVEL = np.zeros(2)
NO_ANGLES = np.full((2, 3), np.nan)


@dataclass
class GestureView:
    """What a gesture's `update` sees of one character this tick."""

    entity: int
    t: float
    dt: float
    puppet: Puppet
    contact: Contact
    sensor: SensorInput
    gestures: Gestures
    fresh: bool          # a new sensor frame was retargeted this tick


class GestureSystem(esper.Processor):
    """Base of gesture recognisers.

    name:        the gesture's name (event and activity key)
    locomotion:  whether its activity asks the character to move
    precedence:  among active locomotion gestures, the highest wins
    """

    stage = "gesture"
    name = "gesture"
    locomotion = False
    precedence = 0

    def __init__(self, clock: Clock | None = None) -> None:
        self.clock = clock or Clock()

    # -- helpers for subclasses ----------------------------------------------------------------
    def emit(self, view: GestureView, kind: str, **data: Any) -> GestureEvent:
        """Record an event of this gesture for this tick."""
        ev = GestureEvent(self.name, kind, view.t, data)
        view.gestures.events.append(ev)
        view.gestures.history.append(ev)
        if len(view.gestures.history) > HISTORY_LIMIT:
            del view.gestures.history[: len(view.gestures.history) - HISTORY_LIMIT]
        return ev

    def act(self, view: GestureView, action: str, **data: Any) -> GestureEvent:
        """Ask for an action: a clip of the character's clip set by name (its clips.json; the
        shipped set has "jump" and "kick", with foot="left" or "right"): an "action" event, which
        the ActionSystem plays unless the character has no such clip or an uninterruptible action
        plays (docs/actions.md). `since`: when the movement that asked for it began (s), so that a
        locomotion start it caused is not walked."""
        return self.emit(view, "action", action=action, **data)

    def configure(self, config: Any) -> None:
        """Called with the simulation's SimConfig when the gesture is added to it (a plug-in that
        needs settings reads them here); nothing by default."""

    def set_active(self, view: GestureView, activity: GestureActivity | None) -> None:
        """Declare this gesture active (with its parameters) or inactive (None)."""
        if activity is None:
            view.gestures.active.pop(self.name, None)
        else:
            view.gestures.active[self.name] = activity

    def state(self, view: GestureView, default: Any = None) -> Any:
        """This gesture's private per-character state (kept in the GestureState component)."""
        gstate = esper.component_for_entity(view.entity, GestureState)
        return gstate.states.get(self.name, default)

    def set_state(self, view: GestureView, value: Any) -> None:
        esper.component_for_entity(view.entity, GestureState).states[self.name] = value

    # -- the loop ------------------------------------------------------------------------------
    def process(self, dt: float) -> None:
        t = self.clock.t
        views = [GestureView(ent, t, dt, puppet, contact, sensor, gestures, puppet.updated)
                 for ent, (puppet, contact, sensor, gestures) in esper.get_components(Puppet, Contact, SensorInput,
                                                                                     Gestures)]
        self.prepare(views)
        for view in views:
            self.update(view)

    def prepare(self, views: list[GestureView]) -> None:
        """Called each tick with every character's view before `update` is called on each: a
        gesture whose per-frame measures can be taken for all characters at once (one vectorised or
        compiled call, as the action gestures' cues are: systems.actions) takes them here and keeps
        them in each character's GestureState for `update`. Nothing by default."""

    def update(self, view: GestureView) -> None:
        raise NotImplementedError


def user_height(retargeting: Retargeting, ratio: float) -> float:
    """The user's height from the calibrated leg length: one leg (pelvis to ankle) is about 0.49 of
    an adult's height (Drillis & Contini's segment proportions)."""
    leg = retargeting.plan.leg_length / 2.0 / max(ratio, 1e-6)
    return float(leg / 0.49)


def _cue_joints(char: Character, sk: Skeleton) -> np.ndarray:
    """The pose rows `footwork` reads: the knees, the feet (left, right), the root and the spine top
    (contact.spine_top; static: found once per skeleton and joint arrays, not per tick:
    systems.static.remembered)."""
    return remembered("cue joints", (char.knees, char.feet, sk), lambda: np.array(
        [*char.knees.tolist(), *char.feet.tolist(), 0, ct.spine_top(sk.parents, sk.offsets)]))


def footwork(view: GestureView, lift_source: str, fresh: bool, body: tuple | None = None) -> gs.Footwork:
    """The walking recogniser's input from this tick's Contact and puppet pose.

    A tick without a fresh frame carries no contact events (landings, lift-offs). `lost_for` is the
    longer of the time since the user was last tracked and the time the sensor has been frozen
    (bit-identical frames): a stalled sensor must not keep the character walking. The joint angles
    of the verifier's cues are the sensor skeleton's (verifier.body_angles; `body`: those of
    view.sensor.frame already measured, (angles, pitch), as WalkInPlaceSystem does for every
    character at once).
    """
    c = view.contact
    joints = _cue_joints(esper.component_for_entity(view.entity, Character),
                         esper.component_for_entity(view.entity, Skeleton))
    kl, kr, fl, fr, root, top = view.puppet.positions.take(joints, axis=0).tolist()   # (take: ~0.6 us less)
    yaw, flexion, tilt = gs.pose_cues(view.puppet.global_rotations[0].tolist(), (kl, kr), (fl, fr), root, top)
    frame = view.sensor.frame
    if body is not None:
        angles, pitch = body
    else:
        angles, pitch = vf.body_angles(frame.positions) if frame is not None else (NO_ANGLES, 0.0)
    return gs.footwork_of(
        t=view.t, in_contact=c.in_contact, landed=c.landed if fresh else NO_FEET,
        lifted=c.lifted if fresh else NO_FEET, lift=c.lift if lift_source == "knee" else c.height,
        height=c.height, feet=c.feet, travel=c.travel if fresh else NO_TRAVEL, flexion=np.array(flexion),
        flight=bool(c.flight), yaw=yaw, tilt=tilt, lost_for=lost_for(view.sensor), trusted=bool(c.trusted),
        knee=c.knee, root=np.array(root), facing=np.array([math.sin(yaw), 0.0, math.cos(yaw)]), angles=angles,
        pitch=pitch)


def lost_for(sensor: SensorInput) -> float:
    """How long the user has been lost or the sensor frozen, whichever is longer (s)."""
    return max(float(sensor.lost_for), float(sensor.frozen_for))


class WalkInPlaceSystem(GestureSystem):
    """Walking in place: the paper's alternation rule (or the earlier "lift" start), a quick stop
    and continuous recognition; also the stepping measures (Stepping)."""

    name = "walk_in_place"
    locomotion = True
    precedence = 1

    def __init__(self, clock: Clock, settings: gs.WalkSettings, lift_source: str = "knee",
                 splice: SpliceSettings | None = None) -> None:
        super().__init__(clock)
        self.settings = settings
        self.lift_source = lift_source     # "knee" (adaptive contacts) or "height" (faithful)
        self.stride = stride_bound(splice, "walk")

    def process(self, dt: float) -> None:
        """Every character's tick, the numeric part of all of them first: the verifier's joint
        angles of every character that builds a footwork this tick in one call
        (verifier.body_angles_of), and with two or more characters their swings' and cues'
        measures in one more (gesture.walk_measures); then each one's recogniser."""
        t = self.clock.t
        views = [GestureView(ent, t, dt, puppet, contact, sensor, gestures, puppet.updated)
                 for ent, (puppet, contact, sensor, gestures) in esper.get_components(Puppet, Contact, SensorInput,
                                                                                      Gestures)]
        todo = [v for v in views if v.fresh or lost_for(v.sensor) >= self.settings.lost_stop]
        seen = [v for v in todo if v.sensor.frame is not None]
        bodies: dict[int, tuple] = {}
        if seen:
            P = seen[0].sensor.frame.positions[None] if len(seen) == 1 else \
                np.array([v.sensor.frame.positions for v in seen])
            angles, pitch = vf.body_angles_of(P)
            bodies = {id(v): (angles[k], float(pitch[k])) for k, v in enumerate(seen)}
        if len(todo) < 2:
            for v in todo:
                self.update(v, bodies.get(id(v)))
            return
        frames = [footwork(v, self.lift_source, v.fresh, bodies.get(id(v))) for v in todo]
        states = [esper.component_for_entity(v.entity, GestureState).states for v in todo]
        prevs = [st.get(self.name) or gs.WalkState() for st in states]
        for v, obs, prev, m in zip(todo, frames, prevs, gs.walk_measures(prevs, frames, self.settings), strict=True):
            self.update(v, obs=obs, prev=prev, measured=m)

    def update(self, view: GestureView, body: tuple | None = None, *, obs: gs.Footwork | None = None,
               prev: gs.WalkState | None = None, measured: tuple | None = None) -> None:
        """One character's tick (`body`: its joint angles already measured; `obs`, `prev`,
        `measured`: its footwork, last state and frame measures, from `process`'s batch)."""
        if not view.fresh and lost_for(view.sensor) < self.settings.lost_stop:
            return                         # (before building the footwork it would not use)
        if obs is None:
            obs = footwork(view, self.lift_source, view.fresh, body)
        states = esper.component_for_entity(view.entity, GestureState).states    # (self.state, set_state)
        if prev is None:
            prev = states.get(self.name) or gs.WalkState()
        w = states[self.name] = gs.walk_update(prev, self.settings, obs, measured)
        stepping = esper.component_for_entity(view.entity, Stepping)
        if w.last_step is not None and w.last_step is not prev.last_step:
            record_step(stepping, w.last_step)
        stepping.cadence = stepping_cadence(w, view.t, self.settings)
        rtg = esper.component_for_entity(view.entity, Retargeting)
        stepping.user_height = user_height(rtg, view.puppet.ratio)
        stepping.brake = gs.brake_factor(w, view.t, self.settings)
        if w.phase == "walking":
            wanted = gs.speed_from_cadence(stepping.cadence or gs.PREFERRED_CADENCE, stepping.user_height, "walk")
            stepping.target_speed = stepping.brake * in_step_speed(view, "walk", stepping.cadence, wanted,
                                                                   self.stride)
        else:
            stepping.target_speed = 0.0         # not walking: no speed is asked for
        if w.event == "start" and w.last_step is not None and w.last_step.t == view.t:
            # started on a landing (the verified rule's "land" DP, the "step" rule): it is a step too
            self.emit(view, "start", foot=gs.FOOT_NAMES[w.last_step.foot], cadence=stepping.cadence)
        elif w.event == "start":
            self.emit(view, "start", cadence=stepping.cadence)
        elif w.event == "step":
            self.emit(view, "step", foot=gs.FOOT_NAMES[w.last_step.foot], cadence=stepping.cadence)
        elif w.event.startswith("stop:"):
            self.emit(view, "stop", reason=w.event[5:])
        if w.phase == "walking":
            self.set_active(view, GestureActivity(True, "walk", stepping.target_speed, stepping.cadence,
                                                  w.started_t, self.precedence, stepping.brake))
        else:
            self.set_active(view, None)


def stepping_cadence(w: gs.WalkState, t: float, settings: gs.WalkSettings) -> float:
    """Stepping.cadence (steps/s) for walk state `w` at time t: while walking, from its landings
    (or, just after a "lift" start, its lift-offs); otherwise from landings alone, and only while
    the last is at most T old (0 else). A standing user's sway lifts a foot off its contact
    every few tenths of a second, and the cadence of those lift-offs read 3-10 steps/s; one stray
    valid step kept a stale one for good."""
    if w.phase == "walking":
        period = gs.current_period(w)
    elif w.landings and t - w.landings[-1][0] <= settings.T:
        period = gs.landing_period(w)
    else:
        period = math.nan
    return 1.0 / period if math.isfinite(period) and period > 0 else 0.0


def stride_bound(splice: SpliceSettings | None, gait: str) -> float:
    """How far the splice may shorten `gait`'s strides (SpliceSettings.min_stride_scale where the gait
    is one of its stride_gaits, else 1): the low speed bound of `in_step_speed` falls by it."""
    return 1.0 if splice is None else splice.shortest_stride(gait)


def in_step_speed(view: GestureView, gait: str, cadence: float, wanted: float, stride: float = 1.0) -> float:
    """The speed asked for, bounded to what the character's own clips can walk while stepping with
    the user at the turn rate it walks (speed = cadence x step length, within the step lengths
    and time scales of the blends at that turn rate: `BlendSpace.speed_bounds`).

    Without the bound a user stepping in place at an ordinary 1.6 steps/s would ask for 1.35 m/s,
    a 0.84 m step the mocap never takes at that cadence, and the splice could keep either the
    speed or the feet in step with the user, not both (issue 5 asks for both). The turn rate is
    the one LocomotionSystem asked for on the last tick, which the splice blends for: a turning
    blend takes shorter steps, and a bound that ignored the turn asked a weaving walk for the
    straight walk's speed (slalom: 0.113 m/s steady RMSE).

    `stride`: the shortest stride the splice may warp the gait's to (`stride_bound`): the bounds
    widen to [stride x lo, hi]. The shipped run is one clip, so without the warp its bounds are
    one speed at each cadence (1.39 m x the cadence, time-scaled within 1.3): every run stepped
    faster than 3.29 steps/s asked for the same 4.56 m/s, whatever the user's height.
    """
    motion = esper.try_component(view.entity, Motion)
    lib = getattr(motion, "library", None)
    space = lib.spaces.get(gait) if lib is not None and getattr(lib, "spaces", None) else None
    if space is None or not cadence > 0:
        return wanted
    loc = esper.try_component(view.entity, Locomotion)
    lo, hi = _speed_bounds(space, cadence, loc.turn_rate if loc is not None else 0.0)
    return float(min(max(wanted, lo * stride), hi))


# the time scale the bound allows: the splice's max_time_scale less a margin for the phase lock
SPEED_BOUND_TIME_SCALE = 1.3
# rad/s between the turn rates at which the bounds are computed and remembered (linear between):
# the turn axis's unit is at least 0.3 rad/s (game.motion.splice.build_space), so 0.05 rad/s
# nodes sample the hull's slices finely; a node costs ~0.4 ms once, a tick a dict look-up or two
BOUND_TURN_STEP = 0.05


@dataclass
class _SpaceBounds:
    """What `_speed_bounds` remembers of one blend space: its turn range (rad/s), the candidate
    blends' steps per turn node (`BlendSpace.candidate_steps`) and the bounds per (cadence, node)."""

    space: Any
    turn_range: tuple[float, float]
    steps: dict[int, tuple[np.ndarray, np.ndarray]]
    bounds: dict[tuple[float, int], tuple[float, float]]


_BOUNDS: dict[int, _SpaceBounds] = {}


def _speed_bounds(space: Any, cadence: float, turn: float = 0.0) -> tuple[float, float]:
    """space.speed_bounds(cadence, SPEED_BOUND_TIME_SCALE, turn), linear between turn nodes
    BOUND_TURN_STEP apart, remembered per blend space, node and cadence (a pure function of them;
    the cadence changes only when a step lands, the turn rate a little per tick). One node for a
    speed-only space; the turn rate is clamped to the examples' range, where the hull stops."""
    entry = _BOUNDS.get(id(space))
    if entry is None or entry.space is not space:
        if len(_BOUNDS) > 64:
            _BOUNDS.clear()
        if space.dims > 1:
            rng = (min(float(b.lo[-1] * b.scale[-1]) for b in space.bases),
                   max(float(b.hi[-1] * b.scale[-1]) for b in space.bases))
        else:
            rng = (0.0, 0.0)
        entry = _BOUNDS[id(space)] = _SpaceBounds(space, rng, {}, {})
    x = min(max(float(turn), entry.turn_range[0]), entry.turn_range[1]) / BOUND_TURN_STEP
    k = math.floor(x)
    lo0, hi0 = _node_bounds(entry, cadence, k)
    f = x - k
    if f <= 0.0:
        return lo0, hi0
    lo1, hi1 = _node_bounds(entry, cadence, k + 1)
    return lo0 + f * (lo1 - lo0), hi0 + f * (hi1 - hi0)


def _node_bounds(entry: _SpaceBounds, cadence: float, node: int) -> tuple[float, float]:
    key = (cadence, node)
    out = entry.bounds.get(key)
    if out is None:
        steps = entry.steps.get(node)
        if steps is None:
            steps = entry.steps[node] = entry.space.candidate_steps(node * BOUND_TURN_STEP)
        if len(entry.bounds) > 4096:
            entry.bounds.clear()
        out = entry.bounds[key] = sp.in_step_bounds(*steps, cadence, SPEED_BOUND_TIME_SCALE)
    return out


def record_step(stepping: Stepping, step: gs.Step) -> None:
    """Copy the measures of a new valid step into Stepping (§3.3.2: D, Δt, v = D / Δt, lift)."""
    stepping.lift = step.peak
    stepping.height = step.height
    stepping.duration = step.duration
    stepping.travel = step.travel
    stepping.step_speed = gs.stepping_speed(step.travel, step.duration)
    stepping.last_landing = np.where(np.arange(2) == step.foot, step.t, stepping.last_landing)
    stepping.steps += 1


class RunInPlaceSystem(GestureSystem):
    """Running in place (the paper's discussion): walking-in-place stepping with flight phases or a
    running cadence (game.motion.gesture.run_evidence).

    Built on the public output of walking in place (its activity and step events) and the
    contacts' flight flag; it never touches the contact thresholds (ContactSystem skips eq. (5)'s
    raise in flight, so flight cannot corrupt them).
    """

    name = "run_in_place"
    locomotion = True
    precedence = 2

    def __init__(self, clock: Clock, settings: RunSettings, splice: SpliceSettings | None = None) -> None:
        super().__init__(clock)
        self.settings = settings
        self.precedence = settings.precedence
        self.stride = stride_bound(splice, "run")

    def update(self, view: GestureView) -> None:
        s = self.settings
        st = self.state(view) or {"flight": False, "steps": (), "running": False}
        if view.fresh and view.contact.flight:
            st["flight"] = True
        walk = view.gestures.active.get("walk_in_place")
        for ev in view.gestures.events:
            if ev.name == "walk_in_place" and ev.kind in ("step", "start"):
                st["steps"] = (*st["steps"], st["flight"])[-s.window:]
                st["flight"] = False
        # the cadence is trusted once two steps have been seen (at a "lift" start it comes from lift-offs)
        cadence = walk.cadence if walk is not None and len(st["steps"]) >= 2 else 0.0
        running = walk is not None and gs.run_evidence(st["steps"], cadence, s.cadence, s.flight_steps,
                                                       st["running"], s.exit_steps)
        if running and not st["running"]:
            self.emit(view, "start", cadence=walk.cadence)
        elif st["running"] and not running:
            self.emit(view, "stop")
            st["steps"] = ()        # its flights are spent: running again takes new ones
        st["running"] = running
        if walk is None:
            st["steps"] = ()
        self.set_state(view, st)
        if running:
            stepping = esper.component_for_entity(view.entity, Stepping)
            wanted = gs.speed_from_cadence(walk.cadence, stepping.user_height, "run")
            speed = stepping.brake * in_step_speed(view, "run", walk.cadence, wanted, self.stride)
            self.set_active(view, GestureActivity(True, "run", speed, walk.cadence, walk.since, self.precedence,
                                                  stepping.brake))
        else:
            self.set_active(view, None)
