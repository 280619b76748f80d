"""The virtual performer: a synthetic user in front of a virtual depth sensor (a SensorSource).

It stands, walks in place and runs in place (cadence, lift), turns the torso or the whole body,
waves and moves the arms, walks out of view and comes back; scripted by a timeline or driven live
by `command(...)`; deterministic from its seed. docs/sensor.md ("The virtual performer") describes
the actions, the timeline, the commands, the noise options and the ground truth.

How a frame is made (every 1/fps s of simulation time, frame k at t = k / fps):
    1. due timeline entries and live commands change the targets (mode, cadence, yaw, arm pose...)
    2. critically damped springs move the continuous state toward its targets (no jumps)
    3. the StepPlanner keeps the step schedule filled; steps land, feet are re-planted
    4. feet: planted, or in a swing (gait.Step); the pelvis sways toward the stance foot, bobs
       with the step phase, rotates and rolls with the swing leg; postural sway on top
    5. the body (game.sensor.body) is posed: FK for pelvis, trunk, head and arms, IK for the legs
       (knee lift with hip flexion), so bone lengths never change
    6. the clean 15 joints go to the sensor frame, then through SensorNoise
Ground truth (landings, gait state, contacts, cadence, clean positions...) is kept for tests.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from game.errors import ScenarioError
from game.motion import quat
from game.sensor import body, gait, moves
from game.sensor.frame import NUM_JOINTS, FrameSequence, SensorFrame
from game.sensor.noise import KINDS, Noise, SensorNoise

if TYPE_CHECKING:
    from game.motion.skeleton import Skeleton
    from game.sensor.noise import SensorModel

LN2 = math.log(2.0)
HALF_FOV = math.radians(28.5)       # Kinect v1: 57 degrees horizontal field of view
TRACK_RANGE = (0.8, 4.5)            # metres of depth in which NiTE tracks a skeleton
TRAVEL_ACCEL = 1.2                  # m/s^2, starting and stopping a walk out of (into) view
MAX_TURN = math.radians(90.0)       # rad/s, fastest whole-body turn
LEAVE_TO = 2.7                      # m sideways: out of the 57-degree view at 3 m (1.6 m half-width)
REACQUIRE_S = 0.6                   # in view this long before tracking resumes (a new user id)

# arm poses: (abduction, flexion, elbow flexion) in degrees
ARM_POSES = {"down": (8.0, 0.0, 12.0), "t": (90.0, 0.0, 5.0), "up": (170.0, 0.0, 5.0),
             "forward": (5.0, 90.0, 5.0), "hips": (40.0, -10.0, 100.0)}


def spring(x: np.ndarray | float, v: np.ndarray | float, goal: np.ndarray | float, halflife: float,
           dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Critically damped spring toward `goal`, exact over dt (Holden's spring_damper_exact).

    y = 2 ln 2 / halflife, j0 = x - goal, j1 = v + j0 y:
    x' = goal + e^{-y dt} (j0 + j1 dt),  v' = e^{-y dt} (v - j1 y dt). Frame-rate independent.
    """
    y = 2.0 * LN2 / max(halflife, 1e-6)
    j0 = np.asarray(x, dtype=float) - goal
    j1 = v + j0 * y
    e = math.exp(-y * dt)
    return goal + e * (j0 + j1 * dt), e * (v - j1 * y * dt)


class Landing(NamedTuple):
    """A true foot landing: time (s, simulation clock), foot ("left"/"right"), kind of step."""

    t: float
    foot: str
    kind: str


@dataclass(eq=False)
class GroundTruth:
    """What the performer really did, frame by frame (the retained window), for tests.

    t (F,) frame times; gait (F,) "stand" | "walk" | "run" | "shuffle" (small re-planting steps of
    a turn on the spot); contact (F, 2) left/right foot on the ground; foot_height (F, 2) ankle
    rise above standing (m); cadence (F,) steps/s of the step under way (0 standing);
    target_cadence (F,) the commanded cadence; heading (F,) whole-body yaw and torso_yaw (F,) yaw of
    the shoulders, radians, 0 facing the sensor, positive = turned to the performer's left;
    in_view, tracked (F,) bool; user_id (F,); waving (F,) bool; moving (F,) bool (the body travels:
    leaving or coming back); positions (F, 15, 3) clean sensor-frame joints before any noise;
    faults (F,) comma-separated noise kinds acting on the frame.
    landings / liftoffs: lists of Landing (exact times, not frame-rounded) in the window.
    moves: (start, end, kind, foot) of every jump and kick (game.sensor.moves) begun in the window;
    gait is "jump" or "kick" while one is under way.
    """

    t: np.ndarray
    gait: np.ndarray
    contact: np.ndarray
    foot_height: np.ndarray
    cadence: np.ndarray
    target_cadence: np.ndarray
    heading: np.ndarray
    torso_yaw: np.ndarray
    in_view: np.ndarray
    tracked: np.ndarray
    user_id: np.ndarray
    waving: np.ndarray
    moving: np.ndarray
    positions: np.ndarray
    faults: np.ndarray
    landings: list[Landing]
    liftoffs: list[Landing]
    moves: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.t)


class _TruthRing:
    """Fixed-size ring of per-frame truth (bounded memory in long sessions)."""

    SCALARS = {"t": float, "cadence": float, "target_cadence": float, "heading": float,
               "torso_yaw": float, "in_view": bool, "tracked": bool, "user_id": int, "waving": bool,
               "moving": bool}

    def __init__(self, capacity: int) -> None:
        self.cap = max(1, int(capacity))
        self.n = 0
        self.a = {k: np.zeros(self.cap, dtype=d) for k, d in self.SCALARS.items()}
        self.a["gait"] = np.zeros(self.cap, dtype="<U7")
        self.a["faults"] = np.zeros(self.cap, dtype=object)
        self.a["contact"] = np.zeros((self.cap, 2), dtype=bool)
        self.a["foot_height"] = np.zeros((self.cap, 2))
        self.a["positions"] = np.zeros((self.cap, NUM_JOINTS, 3))

    def add(self, **values: Any) -> None:
        i = self.n % self.cap
        for k, v in values.items():
            self.a[k][i] = v
        self.n += 1

    def ordered(self) -> dict[str, np.ndarray]:
        if self.n <= self.cap:
            return {k: v[:self.n].copy() for k, v in self.a.items()}
        i = self.n % self.cap
        return {k: np.concatenate([v[i:], v[:i]]) for k, v in self.a.items()}


# ---------------------------------------------------------------------------------------- timeline

_NUM = (int, float)
ACTIONS: dict[str, dict[str, Any]] = {
    "stand": {}, "stop": {},
    "walk": {"cadence": (0.5, 3.5), "lift": (0.0, 0.4)},
    "run": {"cadence": (1.2, 4.5), "lift": (0.02, 0.5)},
    "turn": {"yaw_deg": (-180.0, 180.0), "body": bool},
    "wave": {"side": ("right", "left"), "duration": (0.2, 600.0), "freq": (0.3, 4.0)},
    "arms": {"pose": tuple(ARM_POSES), "side": ("both", "left", "right")},
    "leave": {"side": ("left", "right"), "speed": (0.2, 2.5)},
    "return": {"speed": (0.2, 2.5)},
    "fault": {"kind": KINDS[1:], "duration": (0.03, 60.0), "joints": list},
    "jump": {"height": (0.03, 0.6)},
    "kick": {"foot": ("right", "left"), "reach": (0.2, 1.0), "lift": (0.05, 0.8)},
}


def _check_params(action: str, params: dict[str, Any], where: str) -> dict[str, Any]:
    if action not in ACTIONS:
        raise ScenarioError("performer timeline", f"{where}: unknown action {action!r} "
                                                  f"(known: {', '.join(ACTIONS)})")
    spec = ACTIONS[action]
    out = {}
    for k, v in params.items():
        if k not in spec:
            known = ", ".join(spec) or "none"
            raise ScenarioError("performer timeline", f"{where}: {action} has no parameter {k!r} (known: {known})")
        rule = spec[k]
        if rule is bool:
            if not isinstance(v, bool):
                raise ScenarioError("performer timeline", f"{where}: {k} must be true or false")
        elif rule is list:
            if not isinstance(v, (list, tuple)) or not all(isinstance(j, str) for j in v):
                raise ScenarioError("performer timeline", f"{where}: {k} must be a list of joint names")
            from game.sensor.frame import JOINTS

            bad = [j for j in v if j not in JOINTS]
            if bad:
                raise ScenarioError("performer timeline", f"{where}: unknown joint {bad[0]!r}")
        elif isinstance(rule[0], str):
            if v not in rule:
                raise ScenarioError("performer timeline", f"{where}: {k} must be one of {', '.join(rule)}")
        else:
            if isinstance(v, bool) or not isinstance(v, _NUM) or not (rule[0] <= v <= rule[1]):
                raise ScenarioError("performer timeline", f"{where}: {k} must be a number in "
                                                          f"[{rule[0]:g}, {rule[1]:g}], not {v!r}")
            v = float(v)
        out[k] = v
    return out


def parse_timeline(entries: Any) -> list[tuple[float, str, dict[str, Any]]]:
    """A timeline (list of {t, action, ...} tables, or (t, action[, params]) tuples), checked and sorted."""
    if entries is None:
        return []
    if not isinstance(entries, (list, tuple)):
        raise ScenarioError("performer timeline", "the timeline must be a list of entries")
    out = []
    for i, e in enumerate(entries):
        where = f"entry {i + 1}"
        if isinstance(e, dict):
            e = dict(e)
            t, action = e.pop("t", None), e.pop("action", None)
            params = e
        elif isinstance(e, (list, tuple)) and len(e) in (2, 3):
            t, action = e[0], e[1]
            params = dict(e[2]) if len(e) == 3 and e[2] else {}
        else:
            raise ScenarioError("performer timeline", f"{where}: expected a table with t and action")
        if isinstance(t, bool) or not isinstance(t, _NUM) or not 0 <= t <= 1e308:
            raise ScenarioError("performer timeline", f"{where}: t must be a number of seconds >= 0, not {t!r}")
        if not isinstance(action, str):
            raise ScenarioError("performer timeline", f"{where}: action must be a name, not {action!r}")
        out.append((float(t), action, _check_params(action, params, where)))
    out.sort(key=lambda x: x[0])
    return out


# --------------------------------------------------------------------------------------- performer

class VirtualPerformer:
    """A synthetic user; a SensorSource (poll / finished / close). See the module docstring.

    seed:              everything random (gait variability, sway, noise) follows from it
    timeline:          scripted actions (parse_timeline); none = stand still until commanded
    height:            body height in metres (1.75 adult; 1.1-1.4 for children)
    fps:               frame rate of the virtual sensor
    distance:          metres from the sensor to the home spot; sensor_height above the floor
                       (the floor is at y = -sensor_height in the sensor frame)
    has_orientations:  give NiTE-like global joint orientations (else positions only)
    noise:             Noise, a preset name ("off", "realistic", "harsh") or a table (noise.Noise.parse)
    cadence, lift:     defaults for "walk" (steps/s, metres); run_cadence, run_lift for "run"
    lead:              the foot that starts each bout ("left"/"right"); random when None
    truth_window:      seconds of per-frame ground truth kept (landings: the last 20000)
    skeleton:          a body of other proportions (body.build_skeleton_like); default: the
                       standard proportions for `height`
    sensor_model:      the jitter model and spike placement of another sensor (noise.SensorModel;
                       default: the fitted Kinect v1, noise.kinect_v1())
    """

    def __init__(self, seed: int = 0, timeline: Any = None, *, height: float = 1.75, fps: float = 30.0,
                 distance: float = 3.0, sensor_height: float = 0.8, has_orientations: bool = True,
                 noise: Any = "realistic", cadence: float = 1.7, lift: float = 0.10,
                 run_cadence: float = 2.7, run_lift: float = 0.17, lead: str | None = None,
                 truth_window: float = 120.0, skeleton: Skeleton | None = None,
                 sensor_model: SensorModel | None = None) -> None:
        if not (0.8 <= height <= 2.3):
            raise ScenarioError("performer", f"height must be 0.8-2.3 m, not {height!r}")
        if not (5.0 <= fps <= 240.0):
            raise ScenarioError("performer", f"fps must be 5-240, not {fps!r}")
        self.name = f"performer:{seed}"
        self.seed = int(seed)
        self.fps = float(fps)
        self.nominal_fps = self.fps
        self.has_orientations = bool(has_orientations)
        self.height = float(height)
        self.distance = float(distance)
        self.sensor_height = float(sensor_height)
        self.skeleton = body.build_skeleton(height) if skeleton is None else skeleton
        self._L1 = float(-self.skeleton.offsets[body.LEGS[0, 1], 1])
        self._L2 = float(-self.skeleton.offsets[body.LEGS[0, 2], 1])
        self._ankle_h = body.ankle_rest_height(self.skeleton)
        self._hip_drop = float(-self.skeleton.offsets[body.LEGS[0, 0], 1])   # pelvis -> hip, down
        self._half_stance = float(self.skeleton.offsets[body.LEGS[0, 0], 0]) + 0.005
        self._foot_len = float(np.hypot(*body.FOOT)) * self.height

        self._timeline = deque(parse_timeline(timeline))
        self._queue: deque[tuple[str, tuple, dict]] = deque()
        self._rng = np.random.default_rng([self.seed & 0xFFFFFFFF, 1])
        self.noise = SensorNoise(Noise.parse(noise), self.seed, self.fps, sensor_model)
        self._planner = gait.StepPlanner(self._rng, 1.0 + 0.05 * np.array([1.0, -1.0]) *
                                         self._rng.uniform(-1.0, 1.0))
        self._lead = {"left": 0, "right": 1, None: None}[lead]

        # postural sway: three sinusoids per channel (pelvis x, pelvis z, trunk lean), seeded
        self._sway_f = self._rng.uniform(0.08, 0.5, size=(3, 3))
        self._sway_p = self._rng.uniform(0, 2 * np.pi, size=(3, 3))
        self._sway_a = np.array([[0.004], [0.004], [math.radians(0.6)]]) * self._rng.uniform(0.5, 1.0, (3, 3))

        # commanded state
        self.mode = "stand"
        self._walk = {"cadence": float(cadence), "lift": float(lift)}
        self._run = {"cadence": float(run_cadence), "lift": float(run_lift)}
        self._heading_goal = 0.0
        self._twist_goal = 0.0
        self._arm_goal = np.array([ARM_POSES["down"], ARM_POSES["down"]], dtype=float)   # (2, 3) deg
        self._wave_until = np.array([-1.0, -1.0])
        self._wave_freq = 2.0
        self._travel: dict[str, Any] | None = None
        self._home = np.zeros(2)

        # continuous state (value, velocity)
        self._heading = np.zeros(2)
        self._heading_sp = 0.0
        self._twist = np.zeros(2)
        self._origin = np.zeros(2)
        self._origin_v = np.zeros(2)
        self._setpoint = np.zeros(2)
        self._arm = self._arm_goal.copy()
        self._arm_v = np.zeros_like(self._arm)
        self._wave_w = np.zeros(2)
        self._wave_wv = np.zeros(2)
        self._run_w = np.zeros(2)          # 0 walking posture .. 1 running posture

        # feet
        self._planted = np.array([[self._half_stance, 0.0], [-self._half_stance, 0.0]])
        self._planted_yaw = body.SIDE * 0.12
        self._landed_at = np.array([-np.inf, -np.inf])
        self._landed_pitch = np.zeros(2)

        # tracking
        self.user_id = 1
        self._tracked = True
        self._in_view_since = 0.0

        self._k = 0
        self._last: SensorFrame | None = None
        self.landings: deque[Landing] = deque(maxlen=20000)
        self.liftoffs: deque[Landing] = deque(maxlen=20000)
        self._pending_move: moves.Move | None = None     # asked for, waiting for both feet to be down
        self._move: moves.Move | None = None             # under way
        self.moves: deque[tuple] = deque(maxlen=2000)
        self._truth = _TruthRing(int(truth_window * self.fps) + 1)
        self.state: dict[str, Any] = {}

    # ----------------------------------------------------------------------------- protocol

    @property
    def finished(self) -> bool:
        return False

    def close(self) -> None:
        """Nothing to release."""

    def poll(self, t: float) -> SensorFrame | None:
        """The newest frame due by simulation time t (frames k/fps <= t), or None if none is new (a
        frame the sensor dropped, noise kind frame_drops, never comes)."""
        last_due = int(math.floor(t * self.fps + 1e-6))
        frame = None
        while self._k <= last_due:
            made = self._make_frame(self._k)
            if not self.noise.dropped:
                frame = made
            self._k += 1
        return frame

    def generate(self, seconds: float) -> tuple[FrameSequence, GroundTruth]:
        """Run for `seconds` more and return every frame made and the ground truth of that window
        (frame for frame: a frame the sensor dropped is kept, invalid with confidence 0, as a
        reader marks a frame that did not come; `poll` never returns it)."""
        frames = []
        start = self._k
        end = start + int(round(seconds * self.fps))
        while self._k < end:
            made = self._make_frame(self._k)
            if self.noise.dropped:
                made.valid, made.confidence = False, np.zeros_like(made.confidence)
            frames.append(made)
            self._k += 1
        seq = FrameSequence.from_frames(frames, {"format": "performer", "source": self.name,
                                                 "nominal_fps": self.fps})
        truth = self.ground_truth()
        keep = truth.t >= start / self.fps - 1e-9
        return seq, _slice_truth(truth, keep, start / self.fps)

    def ground_truth(self) -> GroundTruth:
        """The retained per-frame truth and the landings and lift-offs in that window."""
        a = self._truth.ordered()
        t0 = a["t"][0] if len(a["t"]) else 0.0
        lands = [x for x in self.landings if x.t >= t0 - 1e-9]
        offs = [x for x in self.liftoffs if x.t >= t0 - 1e-9]
        return GroundTruth(landings=lands, liftoffs=offs, moves=[m for m in self.moves if m[0] >= t0 - 1e-9], **a)

    # ------------------------------------------------------------------------------ commands

    def command(self, name: str, *args: Any, **params: Any) -> None:
        """Drive the performer live; applied smoothly from the next frame on.

        walk / run [cadence=, lift=], stop / stand, turn(+1 | -1 | 0) (torso 15 degrees left /
        right / back to the front), turn_body(+1 | -1) (the whole body 30 degrees, re-stepping),
        wave [side=, duration=], arms(pose) [side=], leave [side=], return, faster / slower
        (cadence +-0.2 steps/s), higher / lower (lift +-2 cm), fault(kind) [duration=, joints=],
        jump [height=] (stops stepping, then jumps in place), kick [foot=, reach=, lift=].
        """
        if args and name not in ("turn", "turn_body", "arms", "fault"):
            raise ScenarioError("performer command", f"{name} takes no positional argument")
        if name in ACTIONS:
            checked = _check_params(name, params, f"command {name}")
        elif name in ("turn_body", "faster", "slower", "higher", "lower"):
            if params:
                raise ScenarioError("performer command", f"{name} takes no parameters")
            checked = {}
        else:
            raise ScenarioError("performer command", f"unknown command {name!r} (known: "
                                f"{', '.join([*ACTIONS, 'turn_body', 'faster', 'slower', 'higher', 'lower'])})")
        if args:
            arg = args[0]
            if name == "arms" and arg not in ARM_POSES:
                raise ScenarioError("performer command", f"unknown arm pose {arg!r} ({', '.join(ARM_POSES)})")
            if name == "fault" and arg not in KINDS[1:]:
                raise ScenarioError("performer command", f"unknown fault kind {arg!r} ({', '.join(KINDS[1:])})")
            if name in ("turn", "turn_body") and (isinstance(arg, bool) or not isinstance(arg, _NUM)):
                raise ScenarioError("performer command", f"{name} takes +1, -1 or 0, not {arg!r}")
            checked["_arg"] = arg
        self._queue.append((name, (), checked))

    def _apply(self, t: float, action: str, p: dict[str, Any]) -> None:
        """Apply one checked action or command (they were validated when queued)."""
        handler = {"stand": self._do_stand, "stop": self._do_stand, "walk": self._do_gait, "run": self._do_gait,
                   "turn": self._do_turn, "turn_body": self._do_turn_body, "wave": self._do_wave,
                   "arms": self._do_arms, "leave": self._do_leave, "return": self._do_return,
                   "faster": self._do_adjust, "slower": self._do_adjust, "higher": self._do_adjust,
                   "lower": self._do_adjust, "fault": self._do_fault, "jump": self._do_move,
                   "kick": self._do_move}.get(action)
        if handler is None:
            raise ScenarioError("performer command", f"unknown command {action!r}")
        handler(t, action, p)

    def _do_stand(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        self.mode = "stand"

    def _do_gait(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        cfg = self._walk if action == "walk" else self._run
        cfg.update({k: float(v) for k, v in p.items() if k in ("cadence", "lift")})
        self.mode = action

    def _do_turn(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        limit = math.radians(60)
        if "_arg" in p:                      # live: 15 degrees more to the left (+1) or right (-1), 0 = front
            step = float(np.sign(p["_arg"]))
            self._twist_goal = 0.0 if step == 0 else float(np.clip(self._twist_goal + step * math.radians(15),
                                                                    -limit, limit))
            return
        yaw = math.radians(p.get("yaw_deg", 0.0))
        if p.get("body", False):
            self._heading_goal, self._twist_goal = yaw, 0.0
        else:
            self._twist_goal = float(np.clip(gait.wrap_angle(yaw - self._heading_goal), -limit, limit))

    def _do_turn_body(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        self._heading_goal += float(np.sign(p.get("_arg", 1))) * math.radians(30)

    def _do_wave(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        side = 0 if p.get("side", "right") == "left" else 1
        self._wave_until[side] = t + p.get("duration", 3.0)
        self._wave_freq = p.get("freq", 2.0)

    def _do_arms(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        pose = p.get("pose", p.get("_arg", "down"))
        side = p.get("side", "both")
        for s, nm in ((0, "left"), (1, "right")):
            if side in ("both", nm):
                self._arm_goal[s] = ARM_POSES[pose]

    def _do_leave(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        sign = 1.0 if p.get("side", "left") == "left" else -1.0     # the performer's left is room +x
        self.mode = "stand"
        self._twist_goal = 0.0
        self._travel = {"goal": np.array([sign * LEAVE_TO, 0.0]), "speed": p.get("speed", 0.9),
                        "then_heading": None}
        self._heading_goal = sign * math.pi / 2

    def _do_return(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        d = self._home - self._origin
        self.mode = "stand"
        self._travel = {"goal": self._home.copy(), "speed": p.get("speed", 0.9), "then_heading": 0.0}
        if np.linalg.norm(d) > 0.05:
            self._heading_goal = math.atan2(d[0], d[1])

    def _do_adjust(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        cfg = self._run if self.mode == "run" else self._walk
        if action in ("faster", "slower"):
            cfg["cadence"] = float(np.clip(cfg["cadence"] + (0.2 if action == "faster" else -0.2), 0.6, 4.0))
        else:
            cfg["lift"] = float(np.clip(cfg["lift"] + (0.02 if action == "higher" else -0.02), 0.02, 0.4))

    def _do_fault(self, t: float, action: str, p: dict[str, Any]) -> None:  # noqa: ARG002
        self.noise.inject(p.get("kind", p.get("_arg")), p.get("duration", 0.3), p.get("joints"))

    def _do_move(self, t: float, action: str, p: dict[str, Any]) -> None:
        """A jump or a kick (game.sensor.moves): the performer stops stepping and does it once both
        feet are down (a move under way is not interrupted: a new one waits for it)."""
        self.mode = "stand"
        if action == "jump":
            self._pending_move = moves.Move("jump", t, jump=float(p.get("height", 0.12)))
        else:
            self._pending_move = moves.Move("kick", t, foot=0 if p.get("foot", "right") == "left" else 1,
                                            reach=float(p.get("reach", 0.65)), lift=float(p.get("lift", 0.4)))

    def _update_move(self, t: float) -> None:
        """Start a pending move when no step is under way and none is; end the one whose time is up."""
        if self._move is not None and t - self._move.t0 >= self._move.duration:
            self._move = None
        if self._pending_move is not None and self._move is None and not any(s.started for s in self._planner.steps):
            m = self._pending_move
            self._move = moves.Move(m.kind, t, m.foot, m.jump, m.reach, m.lift)
            self._pending_move = None
            foot = ("left", "right")[m.foot] if m.kind == "kick" else ""
            self.moves.append((t, t + self._move.duration, m.kind, foot))

    def _apply_move(self, t: float, feet: np.ndarray, pelvis: np.ndarray, in_swing: np.ndarray) -> None:
        """The move under way's offsets added to the feet and the pelvis (in place: the frame's own arrays)."""
        m = self._move
        if m is None:
            return
        s = t - m.t0
        if m.kind == "jump":
            dp, df, air = moves.jump_offsets(m, s, self.height)
            pelvis[1] += dp
            feet[:, 1] += df
            in_swing[:] = in_swing | air
            return
        (ahead, up), _, up_now = moves.kick_offsets(m, s, self.height)
        h = float(self._heading[0])
        forward = np.array([math.sin(h), math.cos(h)])
        feet[m.foot, [0, 2]] += forward * ahead
        feet[m.foot, 1] += up
        in_swing[m.foot] = in_swing[m.foot] or up_now

    # ------------------------------------------------------------------------------ one frame

    def _make_frame(self, k: int) -> SensorFrame:
        t = k / self.fps
        dt = 0.0 if k == 0 else 1.0 / self.fps
        while self._timeline and self._timeline[0][0] <= t + 1e-9:
            _, action, params = self._timeline.popleft()
            self._apply(t, action, params)
        while self._queue:
            name, _, params = self._queue.popleft()
            self._apply(t, name, params)

        self._update_continuous(t, dt)
        self._update_steps(t)
        self._update_move(t)
        feet, foot_yaw, foot_pitch, lift_now, in_swing = self._feet(t)
        pelvis_pos, pelvis_q, yaw_osc, roll = self._pelvis(t, feet, in_swing)
        self._apply_move(t, feet, pelvis_pos, in_swing)
        local = self._upper_body(t, yaw_osc, roll, lift_now)
        local[0] = pelvis_q
        g_rot, g_pos = body.pose(self.skeleton, pelvis_pos, local, feet, foot_yaw, foot_pitch)
        nodes = body.SENSOR_NODE
        clean, ori = body.to_sensor(g_pos[nodes], g_rot[nodes] if self.has_orientations else None,
                                    self.distance, self.sensor_height)
        in_view = self._in_view(clean)
        self._update_tracking(t, in_view)
        conf = np.ones(NUM_JOINTS)
        pos, conf, ori_out, tracked = self.noise.apply(clean, conf, ori, self._tracked)
        frame = SensorFrame(t, pos, conf, ori_out if self.has_orientations else None, tracked,
                            self.user_id if tracked else 0)
        self._record_truth(t, clean, in_view, in_swing, feet)
        self._last = frame
        return frame

    def _update_continuous(self, t: float, dt: float) -> None:
        # travel (leave / return): a set point moving at `speed`, the body following it smoothly
        if self._travel is not None:
            goal = self._travel["goal"]
            d = goal - self._setpoint
            dist = float(np.linalg.norm(d))
            # accelerate and brake at TRAVEL_ACCEL: v <= sqrt(2 a dist)
            v = min(self._travel["speed"], self._travel.get("v", 0.0) + TRAVEL_ACCEL * dt,
                    math.sqrt(2.0 * TRAVEL_ACCEL * dist))
            self._travel["v"] = v
            step = max(v * dt, 1e-4)
            self._setpoint = goal.copy() if dist <= step else self._setpoint + d / dist * step
            if dist <= step and float(np.linalg.norm(goal - self._origin)) < 0.03:
                if self._travel["then_heading"] is not None:
                    self._heading_goal = self._travel["then_heading"]
                self._travel = None
        self._origin, self._origin_v = spring(self._origin, self._origin_v, self._setpoint, 0.25, dt)
        # the heading set point turns at most MAX_TURN rad/s (the feet must follow by stepping)
        gap = gait.wrap_angle(self._heading_goal - self._heading_sp)
        self._heading_sp += float(np.clip(gap, -MAX_TURN * dt, MAX_TURN * dt))
        h, hv = spring(self._heading[0], self._heading[1], self._heading_sp, 0.3, dt)
        self._heading = np.array([float(h), float(hv)])
        w, wv = spring(self._twist[0], self._twist[1], self._twist_goal, 0.25, dt)
        self._twist = np.array([float(w), float(wv)])
        self._arm, self._arm_v = spring(self._arm, self._arm_v, self._arm_goal, 0.18, dt)
        waving = (self._wave_until > t).astype(float)
        self._wave_w, self._wave_wv = spring(self._wave_w, self._wave_wv, waving, 0.12, dt)
        running = 1.0 if (self._planner.steps and self._planner.steps[-1].kind == "run") else 0.0
        r, rv = spring(self._run_w[0], self._run_w[1], running, 0.3, dt)
        self._run_w = np.array([float(r), float(rv)])

    def _landing_target(self, foot: int, t_land: float, t: float) -> tuple[np.ndarray, float]:
        """Where a foot should land: beside where the body will be in the middle of that foot's
        stance (so a travelling body is over its feet), turned with the heading."""
        period = self._planner.period or 0.55
        ahead = max(t_land - t, 0.0) + 0.6 * period
        origin = self._origin + self._origin_v * ahead
        if self._travel is not None:
            to_goal = self._travel["goal"] - self._origin
            if float(np.dot(origin - self._origin, origin - self._origin)) > float(np.dot(to_goal, to_goal)):
                origin = self._travel["goal"].copy()
        yaw = float(self._heading[0] + np.clip(gait.wrap_angle(self._heading_sp - self._heading[0]), -0.45, 0.45))
        side = body.SIDE[foot] * self._half_stance
        p = origin + np.array([side * math.cos(yaw), -side * math.sin(yaw)])
        return p, yaw + body.SIDE[foot] * 0.12

    def _update_steps(self, t: float) -> None:
        pl = self._planner
        travelling = self._travel is not None or float(np.linalg.norm(self._setpoint - self._origin)) > 0.03
        def target(foot: int, t_land: float) -> tuple[np.ndarray, float]:
            return self._landing_target(foot, t_land, t)
        moving = self._move is not None or self._pending_move is not None     # a jump or kick: no stepping
        if travelling:
            pl.plan(t, kind="walk", cadence=1.9, lift=0.08, target=target, lead=self._lead)
        elif self.mode in ("walk", "run") and not moving:
            cfg = self._walk if self.mode == "walk" else self._run
            pl.plan(t, kind=self.mode, cadence=cfg["cadence"], lift=cfg["lift"], target=target, lead=self._lead)
        else:
            pl.cancel_future(t)
            if not pl.steps and not moving:
                # feet left apart or turned (after a turn on the spot, or a bout): re-plant the worse one
                err = []
                for f in (0, 1):
                    p, yaw = target(f, t)
                    err.append(max(float(np.linalg.norm(p - self._planted[f])) / 0.05,
                                   abs(gait.wrap_angle(yaw - self._planted_yaw[f])) / 0.2))
                worst = int(np.argmax(err))
                if err[worst] > 1.0 and t - self._landed_at.max() > 0.15:
                    pl.plan_shuffle(t, worst, target)
        for s in pl.steps:
            # a foot still early in its swing steers toward where it is needed now
            if s.phase(t) < 0.6:
                p1, s.yaw1 = target(s.foot, s.t_land)
                s.p1 = p1 + (s.jitter if s.jitter is not None else 0.0)
        for s in list(pl.steps):
            if not s.started and s.t_off <= t + 1e-9:
                s.started = True
                s.p0 = self._planted[s.foot].copy()
                s.yaw0 = float(self._planted_yaw[s.foot])
                self.liftoffs.append(Landing(s.t_off, ("left", "right")[s.foot], s.kind))
            if s.started and s.t_land <= t + 1e-9:
                self._planted[s.foot] = s.p1
                self._planted_yaw[s.foot] = s.yaw1
                self._landed_at[s.foot] = s.t_land
                self._landed_pitch[s.foot] = s.landing_pitch
                self.landings.append(Landing(s.t_land, ("left", "right")[s.foot], s.kind))
                pl.land(s)

    def _feet(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Ankle targets (2, 3) room frame, foot yaw (2,), pitch (2,), normalised lift (2,), in swing (2,)."""
        feet = np.zeros((2, 3))
        yaw = self._planted_yaw.copy()
        pitch = np.zeros(2)
        lift_now = np.zeros(2)
        in_swing = np.zeros(2, dtype=bool)
        heel_pitch = -math.asin(gait.HEEL_RISE / (0.75 * self._foot_len))
        for f in (0, 1):
            swing = next((s for s in self._planner.steps if s.foot == f and s.started), None)
            if swing is not None:
                p, yw, h = swing.position(t)
                phi = swing.phase(t)
                pitch[f] = gait.swing_pitch(phi, heel_pitch, swing.landing_pitch)
                feet[f] = (p[0], self._ankle_h + h, p[1])
                yaw[f] = yw
                lift_now[f] = max(h - gait.HEEL_RISE * (1 - gait.smoothstep5(phi / 0.4)), 0.0) / max(swing.lift, 1e-6)
                in_swing[f] = True
                continue
            h = 0.0
            nxt = next((s for s in self._planner.steps if s.foot == f), None)
            if nxt is not None and 0.0 <= nxt.t_off - t < gait.HEEL_RISE_TIME:
                h = float(gait.heel_rise(nxt.t_off - t))
                pitch[f] = heel_pitch * h / gait.HEEL_RISE
            since = t - self._landed_at[f]
            if 0.0 <= since < gait.FLATTEN_TIME:
                pitch[f] += self._landed_pitch[f] * (1.0 - float(gait.smoothstep5(since / gait.FLATTEN_TIME)))
            feet[f] = (self._planted[f, 0], self._ankle_h + h, self._planted[f, 1])
        return feet, yaw, pitch, lift_now, in_swing

    def _sway(self, t: float, k: int) -> float:
        return float(np.sum(self._sway_a[k] * np.sin(2 * np.pi * self._sway_f[k] * t + self._sway_p[k])))

    def _pelvis(self, t: float, feet: np.ndarray, in_swing: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Pelvis position and rotation: sway toward the stance foot, bob with the step, postural sway."""
        shift = 0.0                    # weight shift along the body's +x (its left), toward the stance foot
        bob = 0.0
        steps = self._planner.steps
        for s in steps:
            start, end = s.t_off - 0.35 * s.period, s.t_land + 0.1 * s.period
            if start <= t <= end:
                amp = 0.01 if s.kind == "shuffle" else (0.012 if s.kind == "run" else 0.025)
                shift += -body.SIDE[s.foot] * amp * math.sin(math.pi * (t - start) / (end - start)) ** 2
        run_w = float(np.clip(self._run_w[0], 0.0, 1.0))
        if steps and steps[0].kind != "shuffle":
            s0 = steps[0]
            prev_land = s0.t_land - s0.period
            psi = float(np.clip((t - prev_land) / s0.period, 0.0, 1.0))
            amp = 0.006 + (0.03 - 0.006) * run_w
            bob = amp * gait.step_bob(psi, s0.duty) * min(1.0, self._planner.count / 2.0)
        heading = float(self._heading[0])
        c, s_ = math.cos(heading), math.sin(heading)
        lateral = np.array([c, -s_])          # the body's +x (left) in room x, z
        forward = np.array([s_, c])
        xz = self._origin + lateral * (shift + self._sway(t, 0)) + forward * self._sway(t, 1)
        hip_h = self._ankle_h + (self._L1 + self._L2) * (0.985 - 0.045 * run_w) + bob
        # the swing side's hip comes forward (yaw) and drops a little (roll), 3 and 2 degrees at full shift
        yaw_osc = math.radians(3.0) * shift / 0.025
        roll = math.radians(2.0) * shift / 0.025
        pitch = math.radians(2.0 + 6.0 * run_w)
        q = quat.from_euler(np.array([heading + yaw_osc, pitch * 0.3, roll]), "yxz")
        pelvis = np.array([xz[0], hip_h + self._hip_drop, xz[1]])
        # keep every standing foot reachable: the hip no higher than the straight leg allows
        hips = pelvis + quat.rotate(q, self.skeleton.offsets[body.LEGS[:, 0]])
        reach = 0.995 * (self._L1 + self._L2)
        horiz = np.hypot(*(feet[:, [0, 2]] - hips[:, [0, 2]]).T)
        max_up = feet[:, 1] + np.sqrt(np.maximum(reach ** 2 - horiz ** 2, 0.0)) - (hips[:, 1] - pelvis[1])
        stance = ~in_swing
        if stance.any():
            pelvis[1] = min(pelvis[1], float(np.min(max_up[stance])))
        return pelvis, q, yaw_osc, roll

    def _upper_body(self, t: float, yaw_osc: float, roll: float, lift_now: np.ndarray) -> np.ndarray:
        """Local rotations (J, 4) of trunk, head and arms (legs are filled in by the IK)."""
        local = quat.identity((len(body.NODES),))
        run_w = float(np.clip(self._run_w[0], 0.0, 1.0))
        twist = float(self._twist[0])
        lean = math.radians(1.5 + 5.0 * run_w) + self._sway(t, 2)
        # torso: counter-rotates the pelvis, leans, bends against the roll; head: looks back to the front
        local[[1, 3]] = quat.from_euler(np.array([[twist - 1.2 * yaw_osc, lean, -0.5 * roll],
                                                  [-0.5 * twist, -0.5 * lean, 0.0]]), "yxz")
        # arms: pose, counter-swing with the opposite leg, waving on top
        ang = np.radians(self._arm).copy()             # (2, 3): abduction, flexion, elbow
        stepping = 1.0 if self._planner.steps else 0.0
        swing_amp = math.radians(22.0 + 18.0 * run_w) * stepping
        down = np.allclose(self._arm_goal, ARM_POSES["down"])
        swing_amp *= 1.0 if down else 0.3
        opp = lift_now[::-1]
        ang[:, 1] += swing_amp * (opp - 0.6 * lift_now)
        ang[:, 2] += math.radians(8.0 + 75.0 * run_w) + math.radians(10.0) * opp
        wave = np.clip(self._wave_w, 0.0, 1.0)
        ph = 2 * np.pi * self._wave_freq * t
        wave_ang = np.radians([[140.0 + 18.0 * math.sin(ph), 15.0, 35.0 + 20.0 * math.sin(ph + np.pi / 2)]] * 2)
        ang = (1.0 - wave[:, None]) * ang + wave[:, None] * wave_ang
        # shoulder R_x(-flexion) R_z(+-(abduction - 90 deg)) from the T-pose; elbow about the arm's y
        local[[5, 8]] = quat.from_euler(np.stack([-ang[:, 1], body.SIDE * (ang[:, 0] - np.pi / 2),
                                                  np.zeros(2)], axis=-1), "xzy")
        local[[6, 9]] = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), -body.SIDE * ang[:, 2])
        return local

    def _in_view(self, clean: np.ndarray) -> bool:
        torso = clean[8]
        z = float(torso[2])
        return TRACK_RANGE[0] < z < TRACK_RANGE[1] and abs(float(torso[0])) < z * math.tan(HALF_FOV) - 0.2

    def _update_tracking(self, t: float, in_view: bool) -> None:
        if not in_view:
            self._tracked = False
            self._in_view_since = math.inf
            return
        if self._in_view_since == math.inf:
            self._in_view_since = t
        if not self._tracked and t - self._in_view_since >= REACQUIRE_S:
            self._tracked = True
            self.user_id += 1

    def _record_truth(self, t: float, clean: np.ndarray, in_view: bool, in_swing: np.ndarray,
                      feet: np.ndarray) -> None:
        steps = self._planner.steps
        active = [s for s in steps if s.started]
        label = "stand"
        cadence = 0.0
        if active or (steps and t - self._landed_at.max() < 1.5 * steps[0].period):
            s0 = active[0] if active else steps[0]
            label = s0.kind
            cadence = 1.0 / s0.period
        if self._move is not None:
            label = self._move.kind
        mode_cfg = self._walk if self.mode == "walk" else self._run if self.mode == "run" else None
        waving = bool(np.any(self._wave_until > t))
        self._truth.add(
            t=t, gait=label, contact=~in_swing, foot_height=feet[:, 1] - self._ankle_h,
            cadence=cadence, target_cadence=mode_cfg["cadence"] if mode_cfg else 0.0,
            heading=float(self._heading[0]), torso_yaw=float(self._heading[0] + self._twist[0]),
            in_view=in_view, tracked=self._tracked, user_id=self.user_id if self._tracked else 0,
            waving=waving, moving=bool(np.linalg.norm(self._origin_v) > 0.05),
            positions=clean, faults=",".join(sorted(self.noise.active)))
        self.state = {"t": t, "gait": label, "cadence": cadence, "mode": self.mode, "in_view": in_view,
                      "tracked": self._tracked, "torso_yaw": float(self._heading[0] + self._twist[0]),
                      "heading": float(self._heading[0]), "waving": waving}


def _slice_truth(truth: GroundTruth, keep: np.ndarray, t0: float) -> GroundTruth:
    kw = {}
    for name in GroundTruth.__dataclass_fields__:
        v = getattr(truth, name)
        if name in ("landings", "liftoffs"):
            kw[name] = [x for x in v if x.t >= t0 - 1e-9]
        elif name == "moves":
            kw[name] = [x for x in v if x[0] >= t0 - 1e-9]
        else:
            kw[name] = v[keep]
    return GroundTruth(**kw)
