"""Gestures that make the character act, and the system that plays the actions they ask for
(docs/actions.md).

JumpGesture, KickGesture (stage "gesture", after walking and running in place): on every fresh
frame they measure the user's jump and kick cues (game.motion.actions, once per frame for both) and
score the decision points with the fitted models (assets/recogniser/actions.json); a DP at or above
its threshold asks for the action ("jump"; "kick" with the foot that kicked) through an "action"
event (GestureSystem.act), at most once per ActionSettings.refractory.

ActionSystem plays what is asked, in two stages:
- ActionDirector ("action", after the gestures, before navigation): takes this tick's requests: a
  request for an action the character has (its clip set's clips.json: ActionClips) starts it,
  unless an uninterruptible one plays; a request while an interruptible one plays replaces it,
  crossfading from the one shown. So NavigationSystem knows this tick that an action plays: while
  one does, and for a locomotion gesture that began with it, the character does not walk.
- ActionPerformer ("perform", after locomotion, before foot locking): plays the clip: its pose over
  the pipeline's (the whole body, or the lower body under the live upper body, as the clip
  declares), blended in and out over sp.transition_time of the two poses and held back by the
  splice's governor (sp.governed_weight) where a blended joint would turn faster than the clip's
  own 99th percentile and both sources' own speeds: the bounds walking's transitions keep; its root
  motion turned onto the character's heading at the start and moved through the level (collisions
  kept), the lower sole kept at the height between the two poses' lowest soles the blend weight
  gives (a blend of a straight leg and a bent one otherwise put a sole in the floor, and the foot
  lock's ground contact bent the knee at 10-25 rad/s to lift it); then back to whatever the
  pipeline shows (puppetry, or walking if the user walks again).

Reads: Puppet, Contact, SensorInput, Character, Skeleton, Gestures (gestures); Gestures, ActionClips,
Locomotion (director); Pose, Locomotion, Character, Skeleton, ActionClips, Gait (performer).
Writes: Gestures (events), GestureState (gestures); Action (director, performer); Pose, Locomotion
(position and speed while an action moves the character), Gait.plants and Gait.contacts (cleared while an action
holds the legs: the mocap's stance feet are not the feet shown) (performer).
"""

from __future__ import annotations

import math

import esper
import numpy as np

from components.action import Action, ActionClips
from components.character import Character
from components.gesture import Gestures, GestureState
from components.locomotion import Locomotion
from components.pose import Pose
from components.skeleton import Skeleton
from components.splice import Gait
from game.motion import actions as ac
from game.motion import contact as ct
from game.motion import kernels
from game.motion import kinematics, quat
from game.motion import splice as sp
from systems.gesture import GestureSystem, GestureView
from systems.static import remembered

CUES_KEY = "actions:cues"           # GestureState entry of the cues both action gestures share
RAW_JOINTS = (9, 10, 13, 14)        # sensor joints: left and right hip, left and right foot (game.sensor.frame)


def _joints(char: Character, sk: Skeleton) -> np.ndarray:
    """The puppet rows an ActionFrame reads: feet, knees, hips (left, right), the root and the spine
    top (made once per skeleton and joint arrays: systems.static.remembered)."""
    return remembered("action joints", (char.feet, char.knees, char.hips, sk), lambda: np.array(
        [*char.feet.tolist(), *char.knees.tolist(), *char.hips.tolist(), 0, ct.spine_top(sk.parents, sk.offsets)]))


def action_row(view: GestureView) -> list[float] | None:
    """This tick's ActionFrame of a character as the kernel's row (ac.frame_row's layout; None
    without a sensor frame): what measure_cues gathers for every character without building the
    frame itself."""
    frame = view.sensor.frame
    if frame is None:
        return None
    rows = _joints(esper.component_for_entity(view.entity, Character),
                   esper.component_for_entity(view.entity, Skeleton))
    p, c, puppet = frame.positions, view.contact, view.puppet
    (down_l, down_r), (h_l, h_r) = np.asarray(c.in_contact, dtype=bool).tolist(), np.asarray(c.height).tolist()
    return [float(view.t), float(down_l), float(down_r), float(h_l), float(h_r), float(puppet.airborne),
            *puppet.positions[rows].ravel().tolist(), 0.5 * (float(p[RAW_JOINTS[0], 1]) + float(p[RAW_JOINTS[1], 1])),
            float(p[RAW_JOINTS[2], 1]), float(p[RAW_JOINTS[3], 1]), float(puppet.ratio), float(puppet.facing_yaw)]


def shared_cues(view: GestureView, settings: ac.ActionSettings, gate: float) -> tuple:
    """This fresh frame's action decision points (game.motion.actions.cues_update), measured once
    per frame for every action gesture of the character (kept in GestureState under CUES_KEY;
    `measure_cues` has usually measured them already, for every character at once)."""
    states = esper.component_for_entity(view.entity, GestureState).states
    t, cues, dps = states.get(CUES_KEY, (math.nan, None, ()))
    if t == view.puppet.t:              # (measured already: the usual case)
        return dps
    if kernels.AVAILABLE:
        measure_cues([view], settings, gate)
        t, cues, dps = states.get(CUES_KEY, (math.nan, None, ()))
        if t == view.puppet.t:
            return dps
    row = None if kernels.AVAILABLE else action_row(view)
    if row is None:                     # no sensor frame (or not a fresh one: measure_cues skipped it)
        return ()
    cues, dps = ac.cues_update(ac.ActionCues() if cues is None else cues, ac.ActionFrame.from_row(row), settings, gate)
    states[CUES_KEY] = (view.puppet.t, cues, dps)
    return dps


def measure_cues(views: list[GestureView], settings: ac.ActionSettings, gate: float) -> None:
    """`shared_cues` of every character with a fresh frame not yet measured, in one compiled call
    (ac.cues_update_many; per character, Python on tuples cost ~20 us a frame). Without numba it
    leaves them to shared_cues (the Python reference, one character at a time)."""
    if not kernels.AVAILABLE:
        return
    todo, frames, rows = [], [], []
    for view in views:
        if not view.fresh:
            continue
        states = esper.component_for_entity(view.entity, GestureState).states
        t, cues, _ = states.get(CUES_KEY, (math.nan, None, ()))
        if t == view.puppet.t:
            continue
        row = action_row(view)
        if row is None:
            continue
        todo.append((view, states))
        frames.append(row)
        rows.append(ac.cue_rows(1)[0] if cues is None else cues)
    if not todo:
        return
    new, dps = ac.cues_update_many(np.array(rows), frames, settings, gate)
    for c, (view, states) in enumerate(todo):
        states[CUES_KEY] = (view.puppet.t, new[c], dps[c])


class ActionGesture(GestureSystem):
    """A gesture that asks for an action when its fitted model says the user performs it.

    kind:   which decision points and model it uses (game.motion.actions.KINDS)
    action: the action it asks for (a name in the clip set's clips.json)
    Its state (GestureState under its name): {"dps": this frame's decision points (kept for
    fitting: game.recogniser), "last": when it last asked}.
    """

    kind = ""
    action = ""

    def __init__(self, clock=None, settings: ac.ActionSettings | None = None, gate: float | None = None) -> None:
        super().__init__(clock)
        self.settings = settings or ac.ActionSettings()
        self.gate = ct.ContactSettings().flight_height if gate is None else float(gate)
        self._scored: dict[int, tuple[float, np.ndarray]] = {}     # prepare's probabilities, per entity
        self._kept: dict[int, tuple[float, tuple]] = {}            # prepare's decision points (_mine), per entity

    def configure(self, config) -> None:
        """Take the simulation's settings: [settings.actions] and the contacts' flight height."""
        self.settings = config.actions
        self.gate = config.contact.flight_height

    def _models(self) -> dict | None:
        """The models of the settings, read once for this system (ac.models_of reads the file's
        modification time per call: ~20 us a frame)."""
        key = self.settings.model
        if getattr(self, "_models_for", None) != key:
            self._models_for, self._loaded = key, ac.models_of(self.settings)
        return self._loaded

    def _mine(self, view: GestureView) -> tuple:
        """This frame's decision points of this gesture's kind (kept from `prepare` for `update`)."""
        kept = self._kept.get(view.entity)
        if kept is not None and kept[0] == view.t:
            return kept[1]
        return tuple(d for d in shared_cues(view, self.settings, self.gate) if d[0] == self.kind)

    def prepare(self, views: list[GestureView]) -> None:
        """Every character's cues in one call (measure_cues), then the model's probability of
        every character's decision points that `update` will score, in one more."""
        measure_cues(views, self.settings, self.gate)
        self._scored, self._kept = {}, {}
        fresh = [view for view in views if view.fresh]
        for view in fresh:
            self._kept[view.entity] = (view.t, self._mine(view))
        models = self._models()
        model = None if models is None else models.get(self.kind)
        if model is None:
            return
        asked = []
        for view in fresh:
            if view.t - (self.state(view) or {"last": -math.inf})["last"] >= self.settings.refractory:
                mine = self._kept[view.entity][1]
                if mine:
                    asked.append((view, mine))
        if not asked:
            return
        p = model.probability(np.array([d[4] for _, mine in asked for d in mine]))
        k = 0
        for view, mine in asked:
            self._scored[view.entity] = (view.t, p[k:k + len(mine)])
            k += len(mine)

    def update(self, view: GestureView) -> None:
        if not view.fresh:
            return
        mine = self._mine(view)
        st = self.state(view) or {"dps": (), "last": -math.inf}
        st["dps"] = mine
        models = self._models() if mine else None
        if models is not None and self.kind in models and view.t - st["last"] >= self.settings.refractory:
            model = models[self.kind]
            scored = self._scored.get(view.entity)
            p = scored[1] if scored is not None and scored[0] == view.t else \
                model.probability(np.array([d[4] for d in mine]))
            hit = np.flatnonzero(p >= model.threshold)
            if len(hit):
                d = mine[int(hit[0])]
                self.ask(view, d, float(p[hit[0]]))
                st["last"] = view.t
        self.set_state(view, st)

    def ask(self, view: GestureView, dp: tuple, p: float) -> None:
        self.act(view, self.action, since=float(dp[5]), p=round(p, 4))


class JumpGesture(ActionGesture):
    """The user jumps (both feet off the ground together, with flight): the character jumps."""

    name = "jump"
    kind = "jump"
    action = "jump"


class KickGesture(ActionGesture):
    """The user kicks (a foot thrown forward and up while the other carries): the character kicks
    with the same leg."""

    name = "kick"
    kind = "kick"
    action = "kick"

    def ask(self, view: GestureView, dp: tuple, p: float) -> None:
        self.act(view, self.action, foot=ac.FOOT_NAMES[dp[1]], since=float(dp[5]), p=round(p, 4))


# -------------------------------------------------------------------------------------------------
# Playing them

QUIET_BEFORE = ac.JUMP_BEFORE     # s before an action's episode began from which a locomotion start is its own
# ... and after it was asked for: a jump's landing comes within 0.5 s of its decision, a kick's within
# 0.6 s, and a step the walking recogniser takes them for within another 0.4 s. A walk that starts
# later is the user's own: it drives once the action is over
QUIET_AFTER = 1.0


def find_clip(clips: dict, name: str, foot: str = ""):
    """The ActionClip of an action for a foot: that foot's, else the action's own (one without a
    foot, or the one its clips.json declares), else None (the character has no such action)."""
    if (name, foot) in clips:
        return clips[(name, foot)]
    if (name, "") in clips:
        return clips[(name, "")]
    return next((c for (n, f), c in clips.items() if n == name and f == getattr(c, "foot", f)), None)


def start_action(action: Action, clip, gesture: str, foot: str, t: float, since: float, heading: float,
                 shown: np.ndarray | None = None) -> None:
    """Action starts playing `clip` at simulation time t (what it played before, if anything, is
    crossfaded from: ActionPerformer). shown: the pose the character showed last tick (Pose's
    locals, the root's world rotation), the blend governor's previous pose on the first tick."""
    action.prior = (action.clip, action.t, action.weight, action.heading) if action.playing else None
    action.name, action.clip, action.foot, action.gesture = clip.name, clip, clip.foot or foot, gesture
    action.t, action.started, action.ramp, action.ramp_s, action.fading = 0.0, t, 0.0, 0.0, False
    action.held_s, action.last_rows = 0.0, None
    action.shown_before = None if shown is None else np.array(shown, dtype=float)
    action.heading = heading
    action.quiet_from = min(since, t) - QUIET_BEFORE if math.isfinite(since) else t - QUIET_BEFORE
    action.quiet_to = t + QUIET_AFTER
    action.last, action.last_t, action.last_foot = clip.name, t, clip.foot
    action.counts[clip.name] = action.counts.get(clip.name, 0) + 1
    action.started_now = True


class ActionDirector(esper.Processor):
    """Takes this tick's action requests (module docstring)."""

    stage = "action"

    def __init__(self, clock=None) -> None:
        from game.clock import Clock

        self.clock = clock or Clock()

    def process(self, dt: float) -> None:  # noqa: ARG002 (esper's signature)
        for ent, (gestures, action, clips, loc) in esper.get_components(Gestures, Action, ActionClips, Locomotion):
            action.started_now = False
            for ev in gestures.events:
                if ev.kind != "action":
                    continue
                clip = find_clip(clips.clips, str(ev.data.get("action", "")), str(ev.data.get("foot", "") or ""))
                if clip is None or (action.playing and not action.clip.interruptible):
                    continue
                # (Pose still holds last tick's pose here: this stage runs before splicing writes it)
                pose = esper.try_component(ent, Pose)
                start_action(action, clip, ev.name, str(ev.data.get("foot", "") or ""), self.clock.t,
                             float(ev.data.get("since", math.nan)), loc.heading,
                             None if pose is None else pose.rotations)


def _body_rows(char: Character, body: str) -> np.ndarray:
    """The joints (root first) an action of this body part poses: all, or the lower body."""
    n = len(char.lower_body)
    mask = np.ones(n, dtype=bool) if body == "whole" else np.asarray(char.lower_body, dtype=bool).copy()
    mask[0] = True
    return np.flatnonzero(mask)


def lowest_sole(sk: Skeleton, char: Character, rotations: np.ndarray, root: np.ndarray) -> float:
    """The lower sole's height (m) of a pose (locals, the root's world rotation; the root's world
    position), by forward kinematics."""
    pos = np.array(sk.offsets, dtype=float)
    pos[0] = root
    _, g = kinematics.forward(rotations, pos, sk.parents, sk.levels)
    return float(np.min(g[char.feet, 1] - np.asarray(char.sole_height, dtype=float)))


def clip_rows(clip, t: float, rows: np.ndarray, heading: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows (R, 4), root track (3,)) of a clip at time t: the posed joints' locals, the root's world
    rotation (the clip's start frame turned onto `heading`) first."""
    rot, root = clip.sample(t)
    out = rot[rows]
    out[0] = quat.mul(quat.from_yaw(heading), rot[0])
    return out, root


class ActionPerformer(esper.Processor):
    """Plays the action under way over the pose (module docstring)."""

    stage = "perform"

    def __init__(self, splice, level=None, radius: float = 0.25) -> None:
        self.settings = splice            # SpliceSettings: the transitions' bounds (walking's)
        self.level = level
        self.radius = radius

    def process(self, dt: float) -> None:
        for ent, (action, pose, loc, char, sk) in esper.get_components(Action, Pose, Locomotion, Character,
                                                                       Skeleton):
            action.under = action.pose = action.rows = action.reference = None     # (kept for the tick they were made)
            if action.playing:
                self.update(action, pose, loc, char, dt, sk)
                if action.weight > 0.0:
                    gait = esper.try_component(ent, Gait)
                    if gait is not None:
                        gait.plants = gait.contacts = gait.landing = np.zeros(2, dtype=bool)
            action.previous_position = np.array(loc.position, dtype=float)

    def update(self, action: Action, pose: Pose, loc: Locomotion, char: Character, dt: float,
               sk: Skeleton | None = None) -> None:
        s = self.settings
        clip = action.clip
        rows = _body_rows(char, clip.body)
        t_prev = action.t
        if not action.started_now:
            action.t = min(action.t + dt, clip.duration)
        before = (np.array(pose.rotations, dtype=float), np.array(pose.root_position, dtype=float))
        pipe = np.array(pose.rotations, dtype=float)[rows]            # the pipeline's pose (root: world)
        prior = action.prior
        if prior is not None:                                          # crossfading from the action it replaced
            pclip, pt, pw, ph = prior
            prow = _body_rows(char, pclip.body)
            pt = min(pt + dt, pclip.duration)
            action.prior = (pclip, pt, pw, ph)
            under, _ = clip_rows(pclip, pt, prow, ph)
            shared = np.isin(rows, prow)
            pipe[shared] = quat.slerp(pipe[shared], under[np.isin(prow, rows)], pw)
        target, root = clip_rows(clip, action.t, rows, action.heading)
        if action.ramp_s == 0.0:                                        # the blend in is timed on its first pose
            action.ramp_s = sp.transition_time(pipe, target, clip.reference[rows], s.transition_s, s.transition_max_s)
        if not action.fading:
            left = clip.duration - action.t
            end, _ = clip_rows(clip, clip.duration, rows, action.heading)
            out_s = sp.transition_time(end, pipe, clip.reference[rows], s.transition_s, s.transition_max_s)
            if left <= out_s + 1e-9 and action.ramp >= 1.0:
                # the blend out is a transition of its own, with its own time held back: sharing the
                # blend in's left a jump's fade-out ungoverned (p290's shoulder at 1.14x)
                action.fading, action.ramp_s, action.held_s = True, out_s, 0.0
        w_prev = action.weight
        action.ramp = sp.transition_ramp(action.ramp, not action.fading, dt, max(action.ramp_s, s.transition_s))
        w = float(sp.smoothstep(action.ramp))
        last = action.last_rows
        if last is None and action.shown_before is not None and len(action.shown_before) == len(pose.rotations):
            # the first tick: the pose shown last tick was the pipeline's, and the clip had not moved.
            # Ungoverned, the first step of the ramp (1-2% of the way) spun a knee the grounded
            # puppet already turned at its bound 1.025x past it (p290's kick)
            shown = action.shown_before[rows]
            last = (shown, target, shown)
        if s.transition_governor and last is not None and w != w_prev and len(last[0]) == len(rows):
            w = self._governed(action, w_prev, w, last, pipe, target, clip.reference[rows], dt)
        action.weight = w
        out = quat.slerp(pipe, target, w)
        rot = np.array(pose.rotations, dtype=float)
        action.under, action.pose, action.rows, action.reference = rot.copy(), rot.copy(), rows, clip.reference
        action.under[rows], action.pose[rows] = pipe, target
        rot[rows] = out
        pose.rotations = rot
        self._move(action, pose, loc, clip, t_prev, root, w, dt)
        if sk is not None and 0.0 < w < 1.0:
            full = np.array(before[0])
            full[rows] = target
            placed = np.array([loc.position[0], root[1], loc.position[2]])
            low = (1.0 - w) * lowest_sole(sk, char, *before) + w * lowest_sole(sk, char, full, placed)
            shift = low - lowest_sole(sk, char, rot, pose.root_position)
            pose.root_position = np.asarray(pose.root_position) + np.array([0.0, shift, 0.0])
        action.last_rows = (pipe, target, out)
        if prior is not None and action.ramp >= 1.0:
            action.prior = None
        if action.fading and action.ramp <= 0.0:
            action.name, action.clip, action.foot, action.weight = "", None, "", 0.0
            action.prior, action.last_rows = None, None

    def _governed(self, action: Action, w_prev: float, w: float, last: tuple, pipe: np.ndarray, target: np.ndarray,
                  reference: np.ndarray, dt: float) -> float:
        """The blend's weight held back where it would turn a joint faster than the clip's own 99th
        percentile and both sources' own speeds (sp.governed_weight; the ramp then goes on from the
        weight shown), for at most SpliceSettings.transition_hold_s per blend (in, and out)."""
        held = action.held_s
        if held >= self.settings.transition_hold_s:
            return w
        step = max(dt, 1e-9)
        bound = np.maximum.reduce([reference, quat.angle_between(last[0], pipe) / step,
                                   quat.angle_between(last[1], target) / step])
        g = sp.governed_weight(w_prev, w, last[2], pipe, target, bound, dt)
        if g != w:
            action.held_s = held + dt * (1.0 - (g - w_prev) / (w - w_prev))
            action.ramp = sp.smoothstep_inverse(g)
        return g

    def _move(self, action: Action, pose: Pose, loc: Locomotion, clip, t_prev: float, root: np.ndarray, w: float,
              dt: float) -> None:
        """The clip's root motion this tick, weighted, turned onto the action's heading and moved
        through the level; the root placed over the character's ground point at the clip's height."""
        _, before = clip.sample(t_prev)
        d = (root - before) if not action.started_now else np.zeros(3)
        disp = w * quat.rotate(quat.from_yaw(action.heading), d * np.array([1.0, 0.0, 1.0]))
        start = np.array(loc.position, dtype=float)
        if self.level is not None:
            new, hit, _ = self.level.move(start, disp, self.radius)
            loc.collided = bool(loc.collided or hit)
        else:
            new = start + disp
        loc.position = np.asarray(new, dtype=float)
        prev = action.previous_position
        if prev is not None and np.any(disp != 0.0):
            loc.speed = float(math.hypot(loc.position[0] - prev[0], loc.position[2] - prev[2]) / max(dt, 1e-9))
        placed = np.array([loc.position[0], root[1], loc.position[2]])
        pose.root_position = np.asarray(pose.root_position, dtype=float) + w * (placed - np.asarray(pose.root_position))
