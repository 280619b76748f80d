"""A run's record, tick by tick (`TraceRecorder` -> `Trace`), and the metrics of metrics.json.

The recorder reads a Simulation's first character after every tick and keeps plain arrays; the
trace is what the plots, the BVH and video exports and `compute_metrics` work from. The metric
definitions (SPEC §4) are in docs/scenarios.md; the measures themselves are game.motion.metrics'.

Glossary:
    sole point   the foot joint minus its rest height above the sole (game.motion.metrics)
    bout         one spell of the performer stepping in place: from the first lift-off to the last
                 landing of consecutive walking or running steps (its ground truth `gait` label)
    at rest      the character's root speed under REST_SPEED (0.05 m/s, SPEC §4)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from components.action import Action
from components.character import Character
from components.contact import Contact
from components.gesture import Gestures, Stepping
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose
from components.puppet import Grounding, Puppet
from components.sensor import SensorInput
from components.skeleton import Skeleton
from components.splice import Gait, Motion, SpliceState
from game.motion import kinematics, metrics, quat
from game.motion.splice import continuity_references
from game.sensor.frame import NUM_JOINTS

if TYPE_CHECKING:
    from game.level import Level
    from game.simulation import Simulation

REST_SPEED = 0.05          # m/s, SPEC §4: the character has stopped under this speed
NPZ_KEYS = ("t", "positions", "joint_names", "feet", "root_speed", "target_speed", "state")


@dataclass(eq=False)
class Trace:
    """Per tick (F frames) of one character, plus its static facts.

    t (F,) s;  positions (F, J, 3) world joints of the final pose;  rotations (F, J, 4) their world
    rotations;  end_sites (F, E, 3);  feet (F, 2, 3) left/right sole points;  root_position (F, 3)
    the ground point (Locomotion.position);  heading (F,) rad;  root_speed, target_speed (F,) m/s;
    state (F,) "puppetry" | "walking" | "running";  collided (F,) bool;  in_contact (F, 2) the
    user's contacts (ContactSystem);  mocap_contacts (F, 2) the blended clip's;  weight (F,) the
    splice's transition weight;  weights (F, K) the blend weights of the examples (NaN-padded);
    cadence (F,) steps/s;  p_max, v_max (F, 2) contact thresholds;  puppet (F, J, 4) the
    retargeted sensor locals as the splice takes them (the legs grounded: GroundSystem);
    sensor (F, 15, 3), confidence (F, 15) the raw sensor frame (NaN /
    0 before the first);  gait (F,) the gait the mocap plays ("walk", "run"; puppetry keeps the
    last);  crossfade (F,) the gait a walk <-> run crossfade comes from on that tick ("" none);
    rate (F,) its playback rate;  events: (t, gesture, kind, data) of every gesture event;
    avatar_landings, user_landings: (t, foot 0 left / 1 right) of every landing of the avatar's
    feet (the splice's cycle starts and re-syncs) and of the user's as the ContactSystem detected
    them (their contact-run starts).
    Static: the skeleton, its joint names, parents and end-site parents, the foot joints (left,
    right), their sole heights and the lower-body mask (the joints the splice takes from mocap);
    the joints the blends pose (`blend_joints`) and the library's continuity references per gait
    (game.motion.splice.continuity_references; empty without clips).
    feet_animated (F, 2, 3): the sole points less what grounding moved them by (in puppetry, the
    raw puppet's: the standing feet before grounding); clip_sliding (F,): the clips' own foot
    sliding (m/s, blend.Examples.sliding) weighted as the blend played them that tick, NaN in
    puppetry (the floor a splice's foot sliding is held to).
    mocap (F, Jl + 1, 4): the mocap the splice blended in on each tick, before the splice: the
    blend joints' locals and (last) its root's world rotation as walking places it; NaN while
    there is none (puppetry). blend (F, Jl + 1, 4): the same before the inertialization offsets
    (the clips' own blend); blend_continues (F,) bool: that blend continues the tick before's (the
    same cycle and weights), so its change is the clips' own motion (metrics.own_speeds).
    action (F,) str the action playing ("" none); action_weight (F,) its blend weight;
    action_started (F,) bool it started on that tick; action_under, action_pose (F, J, 4) the pose it
    was blended over and the clip's own (locals, the root's world rotation; NaN without one);
    action_reference (F, J) the clip's own 99th-percentile joint speeds (rad/s, NaN without one);
    action_mask (F, J) bool the joints it posed.
    """

    dt: float
    skeleton: Skeleton
    joint_names: tuple[str, ...]
    parents: np.ndarray
    end_parents: np.ndarray
    foot_joints: np.ndarray
    sole_height: np.ndarray
    lower_body: np.ndarray
    t: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    end_sites: np.ndarray
    feet: np.ndarray
    root_position: np.ndarray
    heading: np.ndarray
    root_speed: np.ndarray
    target_speed: np.ndarray
    state: np.ndarray
    collided: np.ndarray
    in_contact: np.ndarray
    mocap_contacts: np.ndarray
    weight: np.ndarray
    weights: np.ndarray
    cadence: np.ndarray
    p_max: np.ndarray
    v_max: np.ndarray
    puppet: np.ndarray
    sensor: np.ndarray
    confidence: np.ndarray
    gait: np.ndarray
    rate: np.ndarray
    events: list[tuple[float, str, str, dict]] = field(default_factory=list)
    avatar_landings: list[tuple[float, int]] = field(default_factory=list)
    user_landings: list[tuple[float, int]] = field(default_factory=list)
    blend_joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    references: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)
    mocap: np.ndarray | None = None
    blend: np.ndarray | None = None
    blend_continues: np.ndarray | None = None
    crossfade: np.ndarray | None = None
    feet_animated: np.ndarray | None = None
    clip_sliding: np.ndarray | None = None
    action: np.ndarray | None = None
    action_weight: np.ndarray | None = None
    action_started: np.ndarray | None = None
    action_under: np.ndarray | None = None
    action_pose: np.ndarray | None = None
    action_reference: np.ndarray | None = None
    action_mask: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    @property
    def local_rotations(self) -> np.ndarray:
        """(F, J, 4) local rotations of the final pose (what is shown, after foot locking)."""
        return kinematics.local_rotations(self.rotations, self.parents)

    def npz_arrays(self) -> dict[str, np.ndarray]:
        """Exactly the arrays of trace.npz (docs/scenarios.md)."""
        return {"t": self.t, "positions": self.positions, "joint_names": np.array(self.joint_names, dtype=str),
                "feet": self.feet, "root_speed": self.root_speed, "target_speed": self.target_speed,
                "state": np.asarray(self.state, dtype=str)}


def _placed(active: bool, rotations: np.ndarray | None, pelvis: np.ndarray, heading: float,
            joints: int) -> np.ndarray:
    """(joints + 1, 4): the blend joints' locals and (last) the root's world rotation as walking
    places it (heading, then the pelvis); NaN while the splice plays none."""
    if not active or rotations is None:
        return np.full((joints + 1, 4), np.nan)
    root = quat.mul(quat.from_yaw(heading), np.asarray(pelvis, dtype=float))
    return np.concatenate([np.asarray(rotations, dtype=float), root[None]], axis=0)


def mocap_source(state: SpliceState, gait: Gait, heading: float, joints: int) -> np.ndarray:
    """(joints + 1, 4) the mocap the splice blends in this tick, before the splice (`_placed`)."""
    return _placed(state.active, state.mocap, gait.pelvis_rotation, heading, joints)


def blend_source(state: SpliceState, heading: float, joints: int) -> np.ndarray:
    """(joints + 1, 4) the clips' blend this tick before the inertialization offsets, laid out as
    `mocap_source`."""
    return _placed(state.active, state.blend, state.blend_pelvis, heading, joints)


class TraceRecorder:
    """Records a Simulation's first character after every tick (`record(sim)`), then `finish()`."""

    def __init__(self, sim: Simulation) -> None:
        sk = sim.get(Skeleton)
        char = sim.get(Character)
        self.skeleton = sk
        self.character = char
        self.dt = sim.config.dt
        self.rows: dict[str, list] = {k: [] for k in (
            "t", "positions", "rotations", "root_position", "heading", "root_speed", "target_speed", "state",
            "collided", "in_contact", "mocap_contacts", "weight", "weights", "cadence", "p_max", "v_max",
            "puppet", "sensor", "confidence", "gait", "rate", "mocap", "blend", "blend_continues", "crossfade",
            "animated", "clip_sliding", "action", "action_weight", "action_started", "action_under", "action_pose",
            "action_reference", "action_mask")}
        self.events: list[tuple[float, str, str, dict]] = []
        self.avatar_landings: list[tuple[float, int]] = []
        self.user_landings: list[tuple[float, int]] = []
        lib = sim.get(Motion).library
        self.library = lib
        self.blend_joints = np.asarray(lib.joints, dtype=int)
        self.references = continuity_references(lib) if lib.spaces else {}
        self._no_sensor = (np.full((NUM_JOINTS, 3), np.nan), np.zeros(NUM_JOINTS))

    def record(self, sim: Simulation) -> None:
        get = sim.get
        g, loc, contact, gait = get(GlobalPose), get(Locomotion), get(Contact), get(Gait)
        nav, stepping = get(Navigation), get(Stepping)
        r = self.rows
        r["t"].append(sim.t)
        r["positions"].append(np.array(g.positions, dtype=float))
        r["rotations"].append(np.array(g.rotations, dtype=float))
        r["root_position"].append(np.array(loc.position, dtype=float))
        r["heading"].append(loc.heading)
        r["root_speed"].append(loc.speed)
        r["target_speed"].append(loc.target_speed)
        r["state"].append(loc.state)
        r["collided"].append(loc.collided)
        r["in_contact"].append(np.array(contact.in_contact, dtype=bool))
        r["mocap_contacts"].append(np.array(gait.contacts, dtype=bool))
        r["weight"].append(gait.weight)
        r["weights"].append(np.array(gait.weights, dtype=float))
        r["cadence"].append(nav.cadence if nav.active else stepping.cadence)
        r["p_max"].append(np.broadcast_to(np.asarray(contact.p_max, dtype=float), (2,)).copy())
        r["v_max"].append(np.broadcast_to(np.asarray(contact.v_max, dtype=float), (2,)).copy())
        puppet, ground = get(Puppet), get(Grounding)
        # the puppet the splice takes (its legs grounded): the upper body's reference and the continuity floor
        r["puppet"].append(np.array(puppet.rotations if ground.rotations is None else ground.rotations, dtype=float))
        raw = get(SensorInput).raw
        pos, conf = self._no_sensor if raw is None else (raw.positions, raw.confidence)
        r["sensor"].append(np.array(pos, dtype=float))
        r["confidence"].append(np.array(conf, dtype=float))
        r["gait"].append(gait.gait)
        r["crossfade"].append(gait.crossfade)
        r["rate"].append(gait.rate)
        state = get(SpliceState)
        r["mocap"].append(mocap_source(state, gait, loc.heading, len(self.blend_joints)))
        r["blend"].append(blend_source(state, loc.heading, len(self.blend_joints)))
        r["blend_continues"].append(bool(state.active and state.blend_continues))
        r["animated"].append(self._ungrounded_feet(g, puppet, ground))
        r["clip_sliding"].append(self._clip_sliding(gait))
        self._record_action(get(Action), len(r["t"]) - 1)
        self.events += [(e.t, e.name, e.kind, dict(e.data)) for e in get(Gestures).events]
        if gait.landed >= 0:
            self.avatar_landings.append((float(gait.landed_t), int(gait.landed)))
        if nav.landed >= 0:
            self.user_landings.append((float(stepping.last_landing[nav.landed]), int(nav.landed)))

    def _ungrounded_feet(self, g: GlobalPose, puppet: Puppet, ground: Grounding) -> np.ndarray:
        """(2, 3) the shown feet less what grounding moved them by (the puppet's own feet less the
        grounded puppet's, turned into the world as the character's root is placed): the feet as
        the raw puppet had them wherever the legs are the puppet's (puppetry)."""
        feet = self.character.feet
        shown = np.array(g.positions[feet], dtype=float)
        if ground.positions is None:
            return shown
        place = quat.mul(g.rotations[0], quat.conj(puppet.global_rotations[0]))
        return shown + quat.rotate(place, puppet.positions[feet] - ground.positions[feet])

    def _clip_sliding(self, gait: Gait) -> float:
        """The blend's clips' own foot sliding this tick (their weights), NaN without one."""
        if gait.weight <= 0.0 or not gait.gait or gait.weights is None or not self.library.spaces:
            return math.nan
        ex = self.library.space(gait.gait).examples[gait.lead]
        w = np.asarray(gait.weights, dtype=float)
        if ex.sliding is None or len(w) != len(ex):
            return math.nan
        return float(w @ ex.sliding)
    def _record_action(self, action: Action, _tick: int) -> None:
        r, j = self.rows, len(self.skeleton)
        playing = action.pose is not None
        r["action"].append(action.name if action.playing else "")
        r["action_weight"].append(action.weight if action.playing else 0.0)
        r["action_started"].append(bool(action.started_now))
        nan = np.full((j, 4), np.nan)
        r["action_under"].append(np.array(action.under, dtype=float) if playing else nan)
        r["action_pose"].append(np.array(action.pose, dtype=float) if playing else nan)
        ref = np.full(j, np.nan)
        mask = np.zeros(j, dtype=bool)
        if playing:
            ref = np.asarray(action.reference, dtype=float)
            mask[action.rows] = True
        r["action_reference"].append(ref)
        r["action_mask"].append(mask)

    def finish(self) -> Trace:
        r = self.rows
        sk, char = self.skeleton, self.character
        j = len(sk)
        f = len(r["t"])
        pos = np.array(r["positions"], dtype=float).reshape(f, j, 3)
        rot = np.array(r["rotations"], dtype=float).reshape(f, j, 4)
        ends = np.zeros((f, 0, 3))
        if len(sk.end_parents):
            ends = pos[:, sk.end_parents] + quat.rotate(rot[:, sk.end_parents], sk.end_offsets)
        k = max((len(w) for w in r["weights"]), default=0)
        weights = np.full((f, k), np.nan)
        for i, w in enumerate(r["weights"]):        # once per run: example counts differ by lead foot
            weights[i, : len(w)] = w
        return Trace(
            dt=self.dt, skeleton=sk, joint_names=tuple(sk.names), parents=np.asarray(sk.parents),
            end_parents=np.asarray(sk.end_parents),
            foot_joints=np.asarray(char.feet), sole_height=np.asarray(char.sole_height, dtype=float),
            lower_body=np.asarray(char.lower_body, dtype=bool),
            t=np.array(r["t"], dtype=float), positions=pos, rotations=rot, end_sites=ends,
            feet=metrics.sole_points(pos[:, char.feet], char.sole_height),
            root_position=np.array(r["root_position"], dtype=float).reshape(f, 3),
            heading=np.array(r["heading"], dtype=float), root_speed=np.array(r["root_speed"], dtype=float),
            target_speed=np.array(r["target_speed"], dtype=float), state=np.array(r["state"], dtype=str),
            collided=np.array(r["collided"], dtype=bool), in_contact=np.array(r["in_contact"]).reshape(f, 2),
            mocap_contacts=np.array(r["mocap_contacts"]).reshape(f, 2), weight=np.array(r["weight"], dtype=float),
            weights=weights, cadence=np.array(r["cadence"], dtype=float),
            p_max=np.array(r["p_max"]).reshape(f, 2), v_max=np.array(r["v_max"]).reshape(f, 2),
            puppet=np.array(r["puppet"], dtype=float).reshape(f, j, 4),
            sensor=np.array(r["sensor"], dtype=float).reshape(f, NUM_JOINTS, 3),
            confidence=np.array(r["confidence"], dtype=float).reshape(f, NUM_JOINTS),
            gait=np.array(r["gait"], dtype=str), rate=np.array(r["rate"], dtype=float), events=list(self.events),
            avatar_landings=list(self.avatar_landings), user_landings=list(self.user_landings),
            blend_joints=self.blend_joints, references=self.references,
            mocap=np.array(r["mocap"], dtype=float).reshape(f, len(self.blend_joints) + 1, 4),
            blend=np.array(r["blend"], dtype=float).reshape(f, len(self.blend_joints) + 1, 4),
            blend_continues=np.array(r["blend_continues"], dtype=bool).reshape(f),
            crossfade=np.array(r["crossfade"], dtype=str).reshape(f),
            feet_animated=metrics.sole_points(np.array(r["animated"], dtype=float).reshape(f, 2, 3), char.sole_height),
            clip_sliding=np.array(r["clip_sliding"], dtype=float).reshape(f),
            action=np.array(r["action"], dtype=str).reshape(f), action_weight=np.array(r["action_weight"], dtype=float),
            action_started=np.array(r["action_started"], dtype=bool).reshape(f),
            action_under=np.array(r["action_under"], dtype=float).reshape(f, j, 4),
            action_pose=np.array(r["action_pose"], dtype=float).reshape(f, j, 4),
            action_reference=np.array(r["action_reference"], dtype=float).reshape(f, j),
            action_mask=np.array(r["action_mask"], dtype=bool).reshape(f, j))


# ------------------------------------------------------------------------------------ metrics

def stepping_bouts(truth: Any) -> list[tuple[float, float, bool]]:
    """The performer's bouts of stepping in place: (first lift-off, last landing, ended) each, from
    its ground truth; `ended` is False for a bout still going at the end of the truth window."""
    t = np.asarray(truth.t, dtype=float)
    if len(t) == 0:
        return []
    stepping = np.isin(np.asarray(truth.gait), ("walk", "run"))
    x = np.concatenate([[False], stepping, [False]]).astype(int)
    starts = np.flatnonzero(np.diff(x) == 1)
    ends = np.flatnonzero(np.diff(x) == -1) - 1
    frame = float(np.median(np.diff(t))) if len(t) > 1 else 1.0 / 30.0
    lifts = np.array(sorted(e.t for e in truth.liftoffs if e.kind in ("walk", "run")))
    lands = np.array(sorted(e.t for e in truth.landings if e.kind in ("walk", "run")))
    out = []
    for s, e in zip(starts, ends, strict=True):
        lo, hi = t[s] - frame, t[e] + frame
        a = lifts[(lifts >= lo) & (lifts <= hi)]
        b = lands[(lands >= lo) & (lands <= hi)]
        if len(a) and len(b):
            out.append((float(a[0]), float(b[-1]), bool(e < len(t) - 1)))
    return out


def start_latency(t: np.ndarray, speed: np.ndarray, lift: float, until: float = math.inf) -> float:
    """SPEC §4 start latency of one bout: from the first in-place lift-off to the character's first
    forward motion (root speed above REST_SPEED) before `until`; NaN if it never moves."""
    moving = np.flatnonzero((t >= lift) & (t < until) & (speed > REST_SPEED))
    return float(t[moving[0]] - lift) if len(moving) else math.nan


def stop_latency(t: np.ndarray, speed: np.ndarray, landing: float) -> float:
    """SPEC §4 stop latency of one bout: from the user's last landing to the character's speed
    falling under REST_SPEED; NaN if it was not moving at the landing or never stopped."""
    i = int(np.searchsorted(t, landing))
    if i >= len(t) or speed[max(i - 1, 0)] < REST_SPEED:
        return math.nan
    still = np.flatnonzero((t >= landing) & (speed < REST_SPEED))
    return float(t[still[0]] - landing) if len(still) else math.nan


def latencies(trace: Trace, truth: Any) -> tuple[list[float], list[float]]:
    """Start and stop latencies (s) of every bout of the performer's ground truth (finite ones)."""
    if truth is None:
        return [], []
    bouts = stepping_bouts(truth)
    starts, stops = [], []
    for k, (lift, land, ended) in enumerate(bouts):
        nxt = bouts[k + 1][0] if k + 1 < len(bouts) else math.inf
        starts.append(start_latency(trace.t, trace.root_speed, lift, until=nxt))
        if ended:
            stops.append(stop_latency(trace.t, trace.root_speed, land))
    return [x for x in starts if math.isfinite(x)], [x for x in stops if math.isfinite(x)]


def path_length(points: np.ndarray) -> float:
    """Length (m) of a path of ground points (F, 3) in the ground plane."""
    p = np.asarray(points, dtype=float)[:, [0, 2]]
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) if len(p) > 1 else 0.0


STEADY_S = 1.0             # s of the lower body fully from mocap before speed tracking counts as steady


def steady_walking(trace: Trace, settle: float = STEADY_S) -> np.ndarray:
    """(F,) bool: ticks at which the lower body has been fully from mocap in one gait (walking or
    running) for at least `settle` seconds: the start's transition and first step, and a switch
    between walking and running (the speed changes 2-3x), are not steady-state tracking."""
    full = trace.weight >= 0.999
    since = np.zeros(len(trace))
    run = 0.0
    for i, on in enumerate(full):            # once per run
        same = i > 0 and trace.state[i] == trace.state[i - 1]
        run = run + trace.dt if on and same else 0.0
        since[i] = run
    return full & (since >= settle)


def mocap_driven(trace: Trace) -> np.ndarray:
    """(F,) bool: ticks at which the lower body is mostly from mocap (splice weight > 0.5): where
    the mocap's foot plants hold and foot locking acts."""
    return trace.weight > 0.5


def true_landings(truth: Any) -> list[tuple[float, int]]:
    """The performer's true landings of its walking and running steps (t, foot 0 / 1)."""
    return [(float(e.t), 0 if e.foot == "left" else 1) for e in truth.landings if e.kind in ("walk", "run")]


def continuity(trace: Trace, local: np.ndarray | None = None) -> tuple[float | None, float | None]:
    """SPEC §4 continuity of a run: the largest lower-body joint angular speed at cycle seams and at
    transitions over the mocap's own 99th percentile at the playback rate (or the live puppet's
    own speed where larger, and at transitions the speed of the mocap being blended in, if larger:
    a crossfade never outruns both its sources; game.motion.metrics.splice_continuity_ratio);
    None where the run has no seam or transition, or the character no clips. `local`:
    trace.local_rotations, if at hand."""
    if not trace.references or not len(trace):
        return None, None
    landings = [t for t, _ in trace.avatar_landings]
    local = trace.local_rotations if local is None else local
    args = (local, trace.rotations[:, 0], trace.heading, trace.puppet, trace.rate, trace.gait, trace.t, trace.dt,
            landings, trace.blend_joints, trace.references)
    # the ticks an action plays over the legs show its clip, not the splice (action_seams measures them)
    own = ~acting(trace)
    seams = metrics.ticks_near(trace.t, landings, range(metrics.SEAM_TICKS + 1)) & own
    trans = metrics.transition_ticks(trace.weight) & own
    # a seam is bounded by the clips' own speed in the blend shown too (their toe-off a few ticks
    # after a landing is theirs, not the seam's)
    own_speed = (metrics.own_speeds(trace.blend, trace.blend_continues, trace.dt)
           if trace.blend is not None and trace.blend_continues is not None else None)
    seam = (float(np.max(metrics.splice_continuity_ratio(*args, own=own_speed, crossfade=trace.crossfade)[seams]))
            if seams.any() else None)
    # a transition blends two sources: it is bounded by the faster of them (as the governor holds it)
    transition = (float(np.max(metrics.splice_continuity_ratio(*args, mocap=trace.mocap,
                                                               crossfade=trace.crossfade)[trans]))
                  if trans.any() else None)
    return seam, transition


STATES = ("puppetry", "walking", "running")


def foot_sliding(trace: Trace) -> dict[str, float | None]:
    """SPEC §4 (b) of a run: metrics.foot_sliding of the shown soles over every tick ("all") and
    over each state's ticks but those an action plays over (None where the run has none)."""
    out = {"all": metrics.foot_sliding(trace.feet, trace.dt)}
    quiet = ~acting(trace)           # an action's clip slides its feet as captured: not the state's
    for state in STATES:
        out[state] = metrics.foot_sliding(trace.feet, trace.dt, (trace.state == state) & quiet)
    return {k: (v if math.isfinite(v) else None) for k, v in out.items()}


def clip_foot_sliding(trace: Trace) -> dict[str, float | None]:
    """The clips' own foot sliding as the blend played them (Trace.clip_sliding), averaged over
    the walking and the running ticks: the floor `foot_sliding` is held to (None without them)."""
    out: dict[str, float | None] = {}
    c = trace.clip_sliding if trace.clip_sliding is not None else np.full(len(trace), np.nan)
    for state in STATES[1:]:
        v = c[(trace.state == state) & np.isfinite(c)]
        out[state] = float(np.mean(v)) if len(v) else None
    return out


def puppetry_foot_slide(trace: Trace) -> dict[str, float | None]:
    """SPEC §4 (a) while not walking: the median and 95th percentile (cm/s) of the shown soles'
    speed on the puppetry ticks whose foot the user has on the ground (the ContactSystem's
    contacts) on that tick and the one before, but while an action plays (None without such ticks)."""
    # (not while an action plays over the pose: a jump's or a kick's feet are the clip's, not stood on)
    v = 100.0 * metrics.planted_speeds(trace.feet, trace.dt, trace.in_contact,
                                       (trace.state == "puppetry") & ~acting(trace))
    if not len(v):
        return {"median": None, "p95": None}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}


def _rounded(v: Any) -> Any:
    if isinstance(v, float):
        return round(v, 4)
    if isinstance(v, dict):
        return {k: _rounded(x) for k, x in v.items()}
    return v


def acting(trace: Trace) -> np.ndarray:
    """(F,) bool: the ticks an action is blended over the pose (its weight > 0), and the tick after
    each (whose speed is measured from one)."""
    if trace.action_weight is None:
        return np.zeros(len(trace), dtype=bool)
    on = trace.action_weight > 0.0
    return on | np.concatenate([[False], on[:-1]])


def actions_played(trace: Trace) -> dict[str, int]:
    """{action: times it started} over a run."""
    if trace.action is None:
        return {}
    out: dict[str, int] = {}
    for name in trace.action[trace.action_started]:
        out[str(name)] = out.get(str(name), 0) + 1
    return dict(sorted(out.items()))


def action_seams(trace: Trace, local: np.ndarray | None = None) -> float | None:
    """The largest continuity ratio of the joints an action posed over its blends in and out (the
    ticks its weight is strictly between 0 and 1, and metrics.TRANSITION_PAD either side): each
    joint's angular speed in the pose shown (locals; the root's world rotation) over the clip's own
    99th-percentile speed of it, or, where larger, the speed of the pose it was blended over or of
    the clip itself on that tick (a blend cannot outrun both its sources: the metric the splice's
    transitions are held to). None without a blend."""
    if trace.action_weight is None or not len(trace):
        return None
    w = trace.action_weight
    mask = trace.action_mask
    ticks = metrics.transition_ticks(w) & mask.any(axis=1)
    if not ticks.any():
        return None
    local = trace.local_rotations if local is None else local
    shown = np.array(local, dtype=float)
    shown[:, 0] = trace.rotations[:, 0]
    speed = metrics.angular_speeds(shown, trace.dt)
    # the sources' own speeds: the pose blended over, the clip, the live puppet. Off an action the
    # pose shown is the pipeline's (puppetry or walking, grounded), the one an action blends over:
    # so an action's first tick reads that pose's speed from the last pose shown, and the tick after
    # it ends the pipeline's own speed (the floor there was the raw puppet's alone)
    under = np.where(np.isnan(trace.action_under), shown, trace.action_under)
    floor = np.fmax(np.fmax(metrics.angular_speeds(under, trace.dt),
                            metrics.angular_speeds(trace.action_pose, trace.dt)),
                    metrics.angular_speeds(trace.puppet, trace.dt))
    ratio = metrics.continuity_ratio(speed, np.nan_to_num(trace.action_reference, nan=np.inf), np.ones(len(w)),
                                     np.nan_to_num(floor))
    sel = ratio[ticks][mask[ticks]]
    return float(np.max(sel)) if sel.size else None


def compute_metrics(trace: Trace, level: Level | None, truth: Any = None, *, wall_s: float = math.nan,
                    radius: float = 0.25) -> dict[str, Any]:
    """metrics.json (docs/scenarios.md defines each key)."""
    dt = trace.dt
    asked = trace.target_speed > 0
    # an obstacle that stops or deflects the character sets its speed there, not the splice
    stepping = asked & steady_walking(trace)
    steady = stepping & ~trace.collided
    upper = ~trace.lower_body
    # the ticks an action poses the upper body too (a whole-body jump) show the clip's, by design
    live = ~(trace.action_mask[:, upper].any(axis=1)) if trace.action_mask is not None else np.ones(len(trace), bool)
    drift = metrics.stance_drift(trace.feet, dt)
    starts, stops = latencies(trace, truth)
    scored = trace.t[stepping]            # the phase is scored on the landings at these ticks
    phase = metrics.median_phase_error(metrics.landings_at(true_landings(truth), scored, dt),
                                       trace.avatar_landings) if truth is not None else math.nan
    phase_detected = metrics.median_phase_error(metrics.landings_at(trace.user_landings, scored, dt),
                                                trace.avatar_landings)
    local = trace.local_rotations
    seam, transition = continuity(trace, local)
    depth = level.penetration_many(trace.root_position, radius) if level is not None else np.zeros(len(trace))
    reached = bool(level is not None and level.goal_center is not None
                   and np.any(level.in_goal_many(trace.root_position)))
    out = {
        "reached_goal": reached,
        "collisions": metrics.penetrations(depth),
        "skating_ratio": metrics.skating_ratio(trace.feet, dt),
        "skating_ratio_planted": metrics.planted_skating_ratio(trace.feet, dt, trace.mocap_contacts,
                                                               mocap_driven(trace)),
        "stance_drift_cm": float(np.mean(drift)) if len(drift) else 0.0,
        "foot_sliding_mps": foot_sliding(trace),
        "clip_foot_sliding_mps": clip_foot_sliding(trace),
        "puppetry_foot_slide_cmps": puppetry_foot_slide(trace),
        "speed_rmse_mps": metrics.speed_rmse(trace.root_speed[asked], trace.target_speed[asked]),
        "speed_rmse_steady_mps": metrics.speed_rmse(trace.root_speed[steady], trace.target_speed[steady]),
        "upper_body_max_error_deg": metrics.upper_body_error(local[live], trace.puppet[live], upper),
        "phase_error_frames": phase if math.isfinite(phase) else None,
        "phase_error_detected_frames": phase_detected if math.isfinite(phase_detected) else None,
        "seam_ratio": seam,
        "transition_ratio": transition,
        "start_latency_s": float(np.mean(starts)) if starts else None,
        "stop_latency_s": float(np.mean(stops)) if stops else None,
        "path_length_m": path_length(trace.root_position),
        "ticks": len(trace),
        "wall_s": float(wall_s),
        "actions": actions_played(trace),
        "action_seam_ratio": action_seams(trace, local),
    }
    return {k: _rounded(v) for k, v in out.items()}
