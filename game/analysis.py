"""When did the character navigate? The whole headless pipeline over recordings, and its evaluation.

    from game.analysis import analyze_file
    a = analyze_file("POSE-p565_17-Walk-in-place-1469182674379.csv")
    a.intervals        # (Interval("walk_in_place", 2.30, 8.37),)
    a.to_json()        # what `wipnav analyze --json` prints

Pieces, each usable alone:
- `analyze_sequence` / `analyze_file`: a `Simulation` over a replay source, ticked at config.dt
  until the recording ends; per tick it keeps the character's speed (Locomotion.speed), the
  winning gesture and target speed (Navigation) and the user's landings (Contact.landed).
- `motion_intervals`: spans in which the character moves forward (speed > MOVING_SPEED), each
  labelled with the gesture that drove it (split where the gesture changes). They come from the
  character's actual motion as the pipeline produced it (splice transition and locomotion
  spring included), not from a separate classifier. The ticks an action plays (a jump's own root
  motion: docs/actions.md) are not forward motion by a gesture: the actions played are listed apart.
- `first_lift` / `last_landing`: reference times of the user's first foot lift and last landing,
  from the raw sensor joints, independent of the recogniser (docs/evaluation.md defines them).
- `label_kinder_gator`, `evaluate`, `action_rows`, `format_text`, `format_markdown`: labelled
  sets (the Kinder-Gator file names carry the action) and the per-action tables of `wipnav eval`.

Times are seconds from the recording's first frame (ReplaySource plays frame i at T_i - T_0 on
the simulation clock, and the simulation starts at t = 0).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Sequence  # noqa: TC003
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from game.config import SimConfig
from game.sensor.frame import INDEX, FrameSequence

MOVING_SPEED = 0.05     # m/s: "forward motion" (SPEC §4: start latency, stop latency, false starts)
TAIL_S = 0.0            # extra simulated time after the last frame (the recording's end is the end)

# Contact / recogniser presets compared by `wipnav eval` (docs/evaluation.md).
MODES: dict[str, dict[str, dict[str, Any]]] = {
    "adaptive": {},
    "faithful": {"contact": {"mode": "faithful"}, "walk": {"start_rule": "landing"}},
}
# The other start rules docs/evaluation.md compares with the verified one (adaptive contacts).
LATENCY_VARIANTS: dict[str, dict[str, dict[str, Any]]] = {
    "hand rules (lift after a checked step: the default before the verifier)": {"walk": {"start_rule": "lift"}},
    "paper timing (second checked landing)": {"walk": {"start_rule": "step"}},
}


def config_for(mode: str | dict, base: SimConfig | None = None) -> SimConfig:
    """A SimConfig for a preset name of MODES (or a nested override table)."""
    table = MODES[mode] if isinstance(mode, str) else mode
    return (base or SimConfig()).with_overrides(table, "<mode>")


# --------------------------------------------------------------------------------------------
# One recording through the pipeline


@dataclass(frozen=True)
class Interval:
    """A span of forward motion: the gesture that drove it, start and end (s)."""

    gesture: str
    start: float
    end: float


@dataclass(frozen=True)
class Landing:
    """A landing of the user's foot as ContactSystem saw it (a contact run's start)."""

    foot: str
    t: float


@dataclass(frozen=True)
class Played:
    """An action the character played: its name, when it started (s), its foot ("" none) and the
    gesture that asked for it."""

    action: str
    t: float
    foot: str = ""
    gesture: str = ""


@dataclass(frozen=True, eq=False)
class Trace:
    """Per-tick record of one run: arrays over ticks (N,)."""

    t: np.ndarray
    speed: np.ndarray          # Locomotion.speed (m/s)
    target_speed: np.ndarray   # Navigation.target_speed (m/s), 0 when not navigating
    gesture: tuple[str, ...]   # Navigation.gesture ("" when not navigating)
    events: tuple = ()         # (t, gesture, kind, data) of every gesture event


@dataclass(frozen=True, eq=False)
class Analysis:
    """What `wipnav analyze` reports about one recording."""

    file: str
    frames: int
    duration_s: float
    landings: tuple[Landing, ...]
    intervals: tuple[Interval, ...]
    mean_target_speed_mps: float
    trace: Trace | None = None
    first_lift: float = float("nan")      # reference times (first_lift / last_landing)
    last_landing: float = float("nan")
    events: tuple = ()                     # (t, gesture, kind) of every gesture event
    actions: tuple[Played, ...] = ()       # the actions the character played

    @property
    def navigated(self) -> bool:
        return bool(self.intervals)

    def played(self, action: str) -> tuple[Played, ...]:
        """The times the character played `action`."""
        return tuple(p for p in self.actions if p.action == action)

    def to_json(self, with_file: bool = False) -> dict:
        """The JSON object of `wipnav analyze --json`: frames, duration_s, landings, intervals,
        mean_target_speed_mps, events (every gesture event: gesture, kind, t)."""
        out: dict[str, Any] = {"file": self.file} if with_file else {}
        out.update({
            "frames": int(self.frames),
            "duration_s": round(float(self.duration_s), 4),
            "landings": [{"foot": x.foot, "t": round(float(x.t), 4)} for x in self.landings],
            "intervals": [{"gesture": i.gesture, "start": round(float(i.start), 4), "end": round(float(i.end), 4)}
                          for i in self.intervals],
            "mean_target_speed_mps": round(float(self.mean_target_speed_mps), 4),
            "events": [{"gesture": g, "kind": k, "t": round(float(t), 4)} for t, g, k in self.events],
        })
        return out


def motion_intervals(t: np.ndarray, speed: np.ndarray, gesture: Sequence[str],
                     threshold: float = MOVING_SPEED) -> tuple[Interval, ...]:
    """Spans where speed > threshold, labelled by the gesture driving them.

    A span starts at the first tick above the threshold and ends at the first tick at or under it
    (or the last tick). It is split where the driving gesture changes (walk -> run); ticks with
    no gesture (the character slowing after the user stopped) keep the label of the span.
    """
    t = np.asarray(t, dtype=float)
    moving = np.asarray(speed, dtype=float) > threshold
    out: list[Interval] = []
    start, label = None, ""
    for i in range(len(t)):                       # once per recording, not per tick
        g = gesture[i]
        if moving[i]:
            if start is None:
                start, label = t[i], g or "walk_in_place"
            elif g and g != label:
                out.append(Interval(label, float(start), float(t[i])))
                start, label = t[i], g
        elif start is not None:
            out.append(Interval(label, float(start), float(t[i])))
            start = None
    if start is not None:
        out.append(Interval(label, float(start), float(t[-1])))
    return tuple(out)


def analyze_sequence(seq: FrameSequence, name: str = "recording", config: SimConfig | None = None, *,
                     keep_trace: bool = False, on_tick: Callable[[Any], None] | None = None,
                     gestures: Sequence[str] = ()) -> Analysis:
    """Run the pipeline (a headless Simulation) over a recording held in memory, without its last
    stage, foot locking: nothing measured here reads the shown legs (Simulation's final_pose),
    and the results are the same with it (tests/test_analyze.py), in 0.89 of the time (the 152
    Kinder-Gator dev recordings, docs/performance.md).

    on_tick(sim) is called after every tick (for tests and traces that need more than the Trace).
    gestures: more gesture systems by name or MODULE:CLASS (game.gestures), besides those the
    config runs.
    """
    from components.action import Action
    from components.contact import Contact
    from components.gesture import Gestures
    from components.locomotion import Locomotion
    from components.navigation import Navigation
    from game.sensor.formats import duration
    from game.gestures import load_gestures
    from game.sensor.replay import ReplaySource
    from game.simulation import Simulation

    config = config or SimConfig()
    plugins = load_gestures(gestures, config.actions.gestures)
    source = ReplaySource(seq, name=f"replay:{name}")
    ts, speed, target, gest, events, lands, acting, played = [], [], [], [], [], [], [], []
    length = duration(seq)
    with Simulation(source, config=config, gestures=plugins, final_pose=False) as sim:
        ent = sim.entities[0]
        loc, nav = sim.get(Locomotion, ent), sim.get(Navigation, ent)
        contact, gestures_c, action = sim.get(Contact, ent), sim.get(Gestures, ent), sim.get(Action, ent)

        def record(s: Simulation) -> None:
            ts.append(s.t)
            speed.append(loc.speed)
            target.append(nav.target_speed if nav.active else 0.0)
            gest.append(nav.gesture)
            acting.append(action.weight > 0.0)
            if action.started_now:
                played.append(Played(action.name, s.t, action.foot, action.gesture))
            if contact.landed.any():
                lands.extend(Landing(("left", "right")[f], contact.t) for f in np.flatnonzero(contact.landed))
            for ev in gestures_c.events:
                events.append((ev.t, ev.name, ev.kind, dict(ev.data)))
            if on_tick is not None:
                on_tick(s)

        sim.run(length + TAIL_S + 2 * config.dt, on_tick=record)
    t = np.array(ts)
    sp = np.array(speed)
    within = t <= length + 1e-9             # the recording's span (the last tick may pass its end)
    t, sp, target = t[within], sp[within], np.array(target)[within]
    gest = [g for g, w in zip(gest, within, strict=True) if w]
    # an action's own root motion (a jump forward) is not forward motion by a locomotion gesture
    by_gesture = np.where(np.array(acting, dtype=bool)[within], 0.0, sp)
    intervals = motion_intervals(t, by_gesture, gest)
    moving = by_gesture > MOVING_SPEED
    mean_target = float(np.mean(target[moving])) if moving.any() else 0.0
    trace = Trace(t, sp, target, tuple(gest), tuple(events)) if keep_trace else None
    return Analysis(name, len(seq), length, tuple(lands), intervals, mean_target, trace,
                    first_lift(seq), last_landing(seq),
                    tuple((e[0], e[1], e[2]) for e in events if e[0] <= length + 1e-9),
                    tuple(p for p in played if p.t <= length + 1e-9))


def analyze_file(path: str | Path, config: SimConfig | None = None, format: str | None = None,  # noqa: A002
                 keep_trace: bool = False, gestures: Sequence[str] = ()) -> Analysis:
    """Read a recording (any known format; `format` forces one) and analyze it."""
    from game.sensor.formats import read_recording

    return analyze_sequence(read_recording(path, format=format), str(path), config, keep_trace=keep_trace,
                            gestures=gestures)


# --------------------------------------------------------------------------------------------
# Reference times from the raw sensor joints (independent of the recogniser)

REF_PERCENTILE = 10      # SPEC §4: each foot against its own 10th-percentile height over the file
REF_LIFT = 0.04          # a lift: the foot this far above it (m) ...
REF_LIFT_FRAMES = 2      # ... on this many consecutive frames
REF_LANDED = 0.015       # a landing: the foot back within this of it (m)


def reference_foot_heights(seq: FrameSequence) -> tuple[np.ndarray, np.ndarray]:
    """(t, h): the time of each usable frame (s from the first frame, as ReplaySource plays it) and
    each foot's height above its own 10th percentile over the file (F, 2), from the file's own
    foot joints (Kinect v1 FootLeft / FootRight: FrameSequence.reference_feet), the model's feet
    (the ankles) where a format has none. Frames without both feet finite are left out."""
    t = np.asarray(seq.timestamps, dtype=float)
    feet = seq.reference_feet
    y = (seq.positions[:, [INDEX["left_foot"], INDEX["right_foot"]], 1] if feet is None else feet[:, :, 1])
    keep = seq.valid & seq.tracked & np.isfinite(t) & np.all(np.isfinite(y), axis=1)
    if keep.sum() < 2:
        return np.zeros(0), np.zeros((0, 2))
    t0 = t[np.isfinite(t)][0]
    y = y[keep]
    return t[keep] - t0, y - np.percentile(y, REF_PERCENTILE, axis=0)


def _lift_frames(h: np.ndarray) -> np.ndarray:
    """(F, 2) bool: frames that begin a lift of each foot (REF_LIFT above its level on
    REF_LIFT_FRAMES consecutive frames) or continue one."""
    up = h >= REF_LIFT
    run = up.copy()
    for k in range(1, REF_LIFT_FRAMES):        # a handful of shifted ANDs, once per recording
        run[:-k] &= up[k:]
        run[-k:] = False
    return run


def first_lift(seq: FrameSequence) -> float:
    """SPEC §4's first lift: the earliest frame at which either raw foot joint is REF_LIFT (4 cm) or
    more above its own 10th-percentile height on two consecutive frames (s from the first frame);
    NaN if neither ever is."""
    t, h = reference_foot_heights(seq)
    if not len(t):
        return float("nan")
    lifts = np.flatnonzero(_lift_frames(h).any(axis=1))
    return float(t[lifts[0]]) if len(lifts) else float("nan")


def last_landing(seq: FrameSequence) -> float:
    """SPEC §4's last landing: after each foot's last lift, the first frame at which that foot is
    back within REF_LANDED (1.5 cm) of its level; the later of the two feet (s). A foot that never
    lifts does not count; NaN if neither lifts, or a lifted foot never comes back down."""
    t, h = reference_foot_heights(seq)
    if not len(t):
        return float("nan")
    lifts = _lift_frames(h)
    out = float("nan")
    for f in range(2):
        starts = np.flatnonzero(lifts[:, f])
        if not len(starts):
            continue
        after = np.flatnonzero(h[starts[-1]:, f] <= REF_LANDED)
        if not len(after):
            return float("nan")
        land = float(t[starts[-1] + after[0]])
        out = land if not np.isfinite(out) else max(out, land)
    return out


# --------------------------------------------------------------------------------------------
# Labelled sets and the evaluation tables

WALKING_ACTIONS = ("Walk-in-place", "Walk-in-place-as-fast-as-you-can", "Run-in-place",
                   "Run-in-place-as-fast-as-you-can")
STILL_ACTIONS = ("Wave-your-hand", "Raise-your-hand", "Point-at-the-camera", "Signal-someone-to-stop",
                 "Punch", "Bow", "Put-your-hands-on-your-hips-and-twist", "Touch-your-toes")
HARD_ACTIONS = ("Bend-your-knee-while-raising-your-leg", "Lift-your-leg-to-one-side", "Kick-a-ball",
                "Do-a-forward-lunge", "Jump", "Do-two-jumping-jacks")
# Kinder-Gator's other 39 actions (kinder-gator-dev-wide), every one a negative: those that move the
# legs (a knee bend, leg lifts, kicks, a jump, the letters made with the whole body, throws with a
# step, leaning onto one leg) and those that do not (arms, drawing in the air, miming)
WIDE_LEG_ACTIONS = (
    "Bend-your-other-knee-while-raising-your-leg", "Lift-your-leg-to-the-other-side", "Jump-as-high-as-you-can",
    "Kick-a-ball-as-far-as-you-can", "Kick-a-ball-as-far-as-you-can-with-the-other-leg",
    "Kick-a-ball-with-the-other-leg", *(f"Make-the-letter-{c}" for c in "ACKMPTXY"),
    "Throw-a-ball-", "Throw-a-ball-as-far-as-you-can", "Throw-a-ball-as-far-as-you-can-with-the-other-arm",
    "Throw-a-ball-with-your-other-arm", "Put-your-hands-on-your-hips-and-lean-to-the-side",
    "Put-your-hands-on-your-hips-and-lean-to-the-other-side")
WIDE_STILL_ACTIONS = (
    "Raise-your-other-hand", "Wave-your-other-hand", "Raise-your-arm-to-one-side", "Raise-your-arm-to-the-other-side",
    *(f"Draw-a-{s}" for s in ("circle", "square", "triangle")), *(f"Draw-the-letter-{c}" for c in "ACKMX"),
    "Fly-like-a-bird", "Fly-like-an-airplane", "Push-an-imaginary-button-in-front-of-you",
    "Signal-someone-to-come-here", "Swim", "Swipe-across-an-imaginary-screen-in-front-of-you-from-left-to-right",
    "Swipe-across-an-imaginary-screen-in-front-of-you-from-right-to-left")
# MSR Action3D's 20 actions (Li et al. 2010); a16 jogging (in place) is the one positive
MSR_ACTIONS = ("high arm wave", "horizontal arm wave", "hammer", "hand catch", "forward punch", "high throw",
               "draw x", "draw tick", "draw circle", "hand clap", "two hand wave", "side boxing", "bend",
               "forward kick", "side kick", "jogging", "tennis swing", "tennis serve", "golf swing",
               "pick up and throw")
MSR_JOGGING = "msr-a16-jogging"
CATEGORIES = {"walking": WALKING_ACTIONS, "msr-jog": (MSR_JOGGING,), "still": STILL_ACTIONS, "hard": HARD_ACTIONS,
              "wide-still": WIDE_STILL_ACTIONS, "wide-legs": WIDE_LEG_ACTIONS}
POSITIVE = ("walking", "msr-jog")           # the categories in which the character should move
# The recordings of a jump or a kick (the action gestures' positives, docs/actions.md), and of
# actions that do one in another way (left out of its labels): jumping jacks are jumps, MSR's
# side kick a kick to the side
JUMP_ACTIONS = ("Jump", "Jump-as-high-as-you-can")
KICK_ACTIONS = ("Kick-a-ball", "Kick-a-ball-as-far-as-you-can", "Kick-a-ball-with-the-other-leg",
                "Kick-a-ball-as-far-as-you-can-with-the-other-leg", "msr-a14-forward-kick")
ACTION_LEFT_OUT = {"jump": ("Do-two-jumping-jacks",), "kick": ("msr-a15-side-kick",)}
NEGATIVE = ("still", "hard", "wide-still", "wide-legs", "msr-other")     # ... and those in which it must not
# the targets (docs/evaluation.md)
TARGET_DETECTION = 0.98
TARGET_LATENCY_S = 0.45
TARGET_STOP_S = 0.35
TARGET_HARD_FALSE = 0.03
TARGET_WIDE_STILL_FALSE = 0.01
TARGET_WIDE_LEGS_FALSE = 0.05
TARGET_FALSE_START_S = 0.5
TARGET_MSR_DETECTION = 0.80
TARGET_MSR_FALSE = 0.02
# issue 22's (docs/actions.md)
TARGET_JUMP = 0.90              # Jump / Jump-as-high recordings with a jump action
TARGET_KICK = 0.80              # Kick-a-ball recordings with a kick action
TARGET_KICK_LEG = 0.80          # ... with the leg the file name says, of those whose name says one
TARGET_ACTION_WALKS = 0.05      # jump and kick recordings that also walk

_KG_NAME = re.compile(r"^POSE-(?P<participant>p\d+)_(?P<take>\d+)-(?P<action>.+)-(?P<stamp>\d+)\.csv$", re.I)
_MSR_NAME = re.compile(r"^a(?P<action>\d\d)_s(?P<subject>\d\d)_e(?P<take>\d\d)_skeleton3D\.txt$", re.I)


def label_kinder_gator(path: str | Path) -> tuple[str, str] | None:
    """(participant, action) from a Kinder-Gator file name, e.g. POSE-p565_17-Walk-in-place-1469182674379.csv."""
    m = _KG_NAME.match(Path(path).name)
    return (m["participant"], m["action"]) if m else None


def label_msr(path: str | Path) -> tuple[str, str] | None:
    """(participant, action) from an MSR Action3D file name: a16_s02_e01_skeleton3D.txt ->
    ("msr-s02", "msr-a16-jogging"). MSR's subjects are named apart from Kinder-Gator's participants."""
    m = _MSR_NAME.match(Path(path).name)
    if not m or not 1 <= int(m["action"]) <= len(MSR_ACTIONS):
        return None
    name = MSR_ACTIONS[int(m["action"]) - 1].replace(" ", "-")
    return f"msr-s{m['subject']}", f"msr-a{m['action']}-{name}"


def label_recording(path: str | Path) -> tuple[str, str] | None:
    """(participant, action) of a labelled recording of either dataset the evaluation knows."""
    return label_kinder_gator(path) or label_msr(path)


def category(action: str) -> str:
    """"walking" (Kinder-Gator's walking and running in place), "msr-jog" (MSR's jogging in place),
    "still" / "wide-still" (no forward motion allowed), "hard" / "wide-legs" (the legs move: a few
    percent at most), "msr-other" (MSR's other actions) or "other" (not in the issue's lists: the
    imaginary ladder's alternating knee lifts, walking in place to the recogniser)."""
    for name, actions in CATEGORIES.items():
        if action in actions:
            return name
    return "msr-other" if action.startswith("msr-") else "other"


def performed_action(action: str) -> str | None:
    """"jump" or "kick" for a recording of that action (JUMP_ACTIONS, KICK_ACTIONS), else None."""
    return "jump" if action in JUMP_ACTIONS else "kick" if action in KICK_ACTIONS else None


def kicking_foot(action: str) -> str | None:
    """The leg a Kinder-Gator kick recording's name says: "with the other leg" is the left (the dev
    participants are right-handed: the dataset's README), the others the right; None where the name
    does not say (MSR's forward kick) or it is no kick."""
    if action not in KICK_ACTIONS or action.startswith("msr-"):
        return None
    return "left" if action.endswith("with-the-other-leg") else "right"


@dataclass(frozen=True, eq=False)
class Outcome:
    """One labelled recording's analysis and its evaluation measures."""

    file: str
    participant: str
    action: str
    category: str
    analysis: Analysis

    @property
    def navigated(self) -> bool:
        return self.analysis.navigated

    @property
    def start_latency(self) -> float:
        """First forward motion minus the first-lift reference (s); NaN without either."""
        a = self.analysis
        return a.intervals[0].start - a.first_lift if a.intervals else float("nan")

    @property
    def stop_latency(self) -> float:
        """Speed under MOVING_SPEED minus the last-landing reference (s); NaN when not measurable
        (no motion, no landing reference, or still moving when the recording ends)."""
        a = self.analysis
        if not a.intervals or not np.isfinite(a.last_landing):
            return float("nan")
        end = a.intervals[-1].end
        if end >= a.duration_s - 1e-6 or end < a.last_landing - 1.0:
            return float("nan")
        return end - a.last_landing

    @property
    def moving_s(self) -> float:
        return float(sum(i.end - i.start for i in self.analysis.intervals))

    @property
    def longest_s(self) -> float:
        """The longest span of forward motion (s); 0 without any."""
        return float(max((i.end - i.start for i in self.analysis.intervals), default=0.0))

    @property
    def performed(self) -> str | None:
        """"jump" or "kick" for a recording of that action (performed_action), else None."""
        return performed_action(self.action)

    @property
    def acted(self) -> bool:
        """The character played any action."""
        return bool(self.analysis.actions)

    def did(self, action: str) -> bool:
        """The character played `action`."""
        return bool(self.analysis.played(action))

    @property
    def kick_foot(self) -> str | None:
        """The foot of the character's first kick, or None."""
        kicks = self.analysis.played("kick")
        return kicks[0].foot if kicks else None

    @property
    def run_fraction(self) -> float:
        """Fraction of the moving time driven by run_in_place."""
        total = self.moving_s
        run = sum(i.end - i.start for i in self.analysis.intervals if i.gesture == "run_in_place")
        return run / total if total > 0 else float("nan")


def _analyze_job(job: tuple) -> Analysis:
    """(path, settings table[, gestures[, verifier[, action models]]]): gestures by name or
    MODULE:CLASS (game.gestures); the verifier and the action models as their JSON documents (fitted
    ones shipped to the worker, which may be on another machine: game.sweep on Ray) go into
    walk.verifier and actions.model as files of this process's."""
    path, table, *more = job
    gestures = more[0] if more else ()
    if len(more) > 1 and more[1] is not None:
        table = merge_settings(table, {"walk": {"verifier": verifier_file(more[1])}})
    if len(more) > 2 and more[2] is not None:
        table = merge_settings(table, {"actions": {"model": verifier_file(more[2])}})
    return analyze_file(path, config_for(table), gestures=gestures)


_VERIFIER_DIR: list[str] = []


def verifier_file(data: dict) -> str:
    """A verifier's (or action models') JSON document as a file of this process (named by its
    content, so the same one is one file and one load: the loaders cache by path), in a temporary
    folder removed when the process exits."""
    import atexit
    import hashlib
    import json
    import shutil
    import tempfile

    text = json.dumps(data, indent=1) + "\n"
    if not _VERIFIER_DIR:
        _VERIFIER_DIR.append(tempfile.mkdtemp(prefix="wipnav-verifiers-"))
        atexit.register(shutil.rmtree, _VERIFIER_DIR[0], ignore_errors=True)
    path = Path(_VERIFIER_DIR[0]) / f"{hashlib.sha1(text.encode()).hexdigest()[:20]}.json"
    if not path.is_file():
        path.write_text(text, encoding="utf-8")
    return str(path)


def _analyze_sequence_job(job: tuple[str, FrameSequence | None, str | None, dict, tuple]) -> Analysis:
    from game.sensor.formats import read_recording

    name, seq, fmt, table, gestures = job
    return analyze_sequence(read_recording(name, format=fmt) if seq is None else seq, name, config_for(table),
                            gestures=gestures)


def analyze_sequences(items: Sequence[tuple[str, FrameSequence | None]], mode: str | dict = "adaptive",
                      jobs: int = 1, progress: Callable[[int, int], None] | None = None,
                      format: str | None = None,  # noqa: A002 (read_recording's name)
                      gestures: Sequence[str] = ()) -> list[Analysis]:
    """analyze_sequence of every (name, recording) pair, on `jobs` worker processes, in input order
    (what `wipnav analyze` runs). A recording None is the file `name`, read by the worker that
    analyses it (`format` forces its format; a file that cannot be read raises its one-line
    RecordingError here, and the jobs not started yet are not run). Each analysis is its own fresh
    Simulation, so the results do not depend on `jobs`. gestures: more gesture systems by name or
    MODULE:CLASS (game.gestures)."""
    table = MODES[mode] if isinstance(mode, str) else mode
    specs = tuple(gestures)
    return run_jobs(_analyze_sequence_job, [(name, seq, format, table, specs) for name, seq in items], jobs,
                    progress)


def run_jobs(fn: Callable[[Any], Any], work: Sequence[Any], jobs: int = 1,
             progress: Callable[[int, int], None] | None = None) -> list:
    """[fn(w) for w in work], on `jobs` worker processes when jobs > 1, in input order whatever
    order they finish in; progress(done, total) after each one."""
    total = len(work)
    if jobs <= 1 or total <= 1:
        out = []
        for i, w in enumerate(work):
            out.append(fn(w))
            if progress is not None:
                progress(i + 1, total)
        return out
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: list[Any] = [None] * total
    with ProcessPoolExecutor(max_workers=min(jobs, total)) as pool:
        futures = {pool.submit(fn, w): i for i, w in enumerate(work)}
        try:
            for done, fut in enumerate(as_completed(futures), start=1):
                results[futures[fut]] = fut.result()
                if progress is not None:
                    progress(done, total)
        except BaseException:
            # a job failed (a bad file's one-line error) or the user interrupted: the others still
            # queued are not run for nothing before the error is reported
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results


def evaluate(paths: Iterable[str | Path], mode: str | dict = "adaptive", jobs: int = 1,
             labeller: Callable[[str | Path], tuple[str, str] | None] = label_recording,
             verifiers: dict[str, str] | None = None,
             progress: Callable[[int, int], None] | None = None, action_models: dict[str, str] | None = None,
             gestures: Sequence[str] = ()) -> list[Outcome]:
    """Analyze every labelled recording (files the labeller does not recognise are skipped), in
    input order. verifiers: {participant: verifier file}: each participant's recordings run with
    their own (walk.verifier), e.g. one fitted without them (cross-validation); action_models the
    same for the jump and kick models (actions.model). gestures: more gesture systems by name or
    MODULE:CLASS (game.gestures)."""
    labelled = labelled_paths(paths, labeller)
    table = MODES[mode] if isinstance(mode, str) else mode
    specs = tuple(gestures)

    def job(path: str, participant: str) -> tuple[str, dict, tuple]:
        own = table
        if verifiers is not None:
            own = merge_settings(own, {"walk": {"verifier": str(verifiers[participant])}})
        if action_models is not None:
            own = merge_settings(own, {"actions": {"model": str(action_models[participant])}})
        return path, own, specs

    analyses = run_jobs(_analyze_job, [job(p, lab[0]) for p, lab in labelled], jobs, progress)
    return outcomes_of(labelled, analyses)


def labelled_paths(paths: Iterable[str | Path],
                   labeller: Callable[[str | Path], tuple[str, str] | None] = label_recording,
                   ) -> list[tuple[str, tuple]]:
    """[(path, (participant, action))] of the recordings the labeller knows, in input order."""
    return [(str(p), lab) for p in paths if (lab := labeller(p)) is not None]


def outcomes_of(labelled: Sequence[tuple[str, tuple]], analyses: Sequence[Analysis]) -> list[Outcome]:
    """The Outcomes of labelled recordings (labelled_paths) and their analyses, in that order."""
    return [Outcome(p, lab[0], lab[1], category(lab[1]), a) for (p, lab), a in zip(labelled, analyses, strict=True)]


def merge_settings(table: dict, extra: dict) -> dict:
    """Two nested override tables in one, `extra`'s settings over `table`'s: sections merged field by
    field, a top-level value (dt) replaced; neither table is changed."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in table.items()}
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k].update(v)
        else:
            out[k] = dict(v) if isinstance(v, dict) else v
    return out


@dataclass(frozen=True)
class ActionRow:
    """One line of the per-action table."""

    action: str
    category: str
    n: int
    navigated: int
    latency_median: float
    latency_max: float
    stop_median: float
    mean_speed: float
    run_fraction: float
    participants: tuple[str, ...] = field(default=())
    acted: dict = field(default_factory=dict)     # {action: recordings in which the character played it}

    @property
    def rate(self) -> float:
        return self.navigated / self.n if self.n else float("nan")


def _nanmedian(x: list[float]) -> float:
    x = [v for v in x if np.isfinite(v)]
    return float(np.median(x)) if x else float("nan")


_ORDER = [*WALKING_ACTIONS, MSR_JOGGING, *STILL_ACTIONS, *HARD_ACTIONS, *WIDE_STILL_ACTIONS, *WIDE_LEG_ACTIONS]


def action_rows(outcomes: Sequence[Outcome]) -> list[ActionRow]:
    """Per action: recordings, how many navigated, start latency (median, max), stop latency
    (median), mean target speed while moving (over recordings that moved), time share of running."""
    actions = sorted({o.action for o in outcomes}, key=lambda a: (_ORDER.index(a) if a in _ORDER else len(_ORDER), a))
    rows = []
    for a in actions:
        group = [o for o in outcomes if o.action == a]
        moved = [o for o in group if o.navigated]
        lat = [o.start_latency for o in moved]
        rows.append(ActionRow(
            action=a, category=group[0].category, n=len(group), navigated=len(moved),
            latency_median=_nanmedian(lat), latency_max=max([v for v in lat if np.isfinite(v)], default=float("nan")),
            stop_median=_nanmedian([o.stop_latency for o in moved]),
            mean_speed=float(np.mean([o.analysis.mean_target_speed_mps for o in moved])) if moved else float("nan"),
            run_fraction=_nanmedian([o.run_fraction for o in moved]),
            participants=tuple(sorted(o.participant for o in moved)),
            acted={k: n for k in sorted({p.action for o in group for p in o.analysis.actions})
                   if (n := sum(o.did(k) for o in group))}))
    return rows


@dataclass(frozen=True)
class Count:
    """k of n recordings."""

    k: int
    n: int

    @property
    def rate(self) -> float:
        return self.k / self.n if self.n else float("nan")

    def __str__(self) -> str:
        return f"{self.k}/{self.n}" + (f" ({100 * self.rate:.1f}%)" if self.n else "")


@dataclass(frozen=True)
class Summary:
    """The recognition issue's figures, measured over one set of outcomes (SPEC §4's definitions)."""

    detected: Count                          # Kinder-Gator walking / running in place that moved
    per_participant: dict[str, Count]        # ... per participant
    msr_detected: Count                      # MSR jogging in place that moved
    still: Count                             # false starts: Kinder-Gator no-motion actions
    hard: Count                              # ... the hard actions
    wide_still: Count                        # ... the wide set's no-motion actions
    wide_legs: Count                         # ... the wide set's actions with the legs
    msr_other: Count                         # ... MSR's other actions
    other: Count                             # not in the lists (the ladder): moved
    longest_false_start: float               # s, the longest span of forward motion in any negative
    latency_median: float                    # s, start latency after the first lift (Kinder-Gator walking)
    latency_p90: float
    stop_median: float                       # s, stop latency after the last landing
    stops: int                               # recordings whose stop was measurable
    faster: int                              # participant-gait pairs where "as fast as you can" asked for more
    pairs: int
    faster_participants: tuple[str, ...]     # participants for whom it did in every gait
    # the action gestures' (docs/actions.md)
    jumps: Count = Count(0, 0)               # Kinder-Gator Jump / Jump-as-high recordings with a jump
    kicks: Count = Count(0, 0)               # Kinder-Gator Kick-a-ball recordings with a kick
    kick_leg: Count = Count(0, 0)            # ... of those kicked whose name says the leg: with that leg
    walking_acted: Count = Count(0, 0)       # walking / running / jogging in place with any action
    still_acted: Count = Count(0, 0)         # no-motion (Kinder-Gator's, the wide set's) with any action
    action_walked: Count = Count(0, 0)       # Kinder-Gator jump and kick recordings that also walk
    msr_kicks: Count = Count(0, 0)           # MSR forward kicks with a kick
    other_acted: Count = Count(0, 0)         # every other negative with any action (jumping jacks aside)
    jacks_jumped: Count = Count(0, 0)        # jumping jacks with a jump (they are jumps)

    @property
    def participants(self) -> int:
        return len(self.per_participant)


def fast_vs_normal(outcomes: Sequence[Outcome]) -> dict[str, dict[str, tuple[float, float]]]:
    """Per participant, per gait: (normal, as fast as you can) mean target speed (NaN if absent)."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    speed = {(o.participant, o.action): o.analysis.mean_target_speed_mps for o in outcomes}
    for p in sorted({o.participant for o in outcomes if o.category == "walking"}):
        out[p] = {}
        for gait, base in (("walk", "Walk-in-place"), ("run", "Run-in-place")):
            out[p][gait] = (speed.get((p, base), float("nan")),
                            speed.get((p, f"{base}-as-fast-as-you-can"), float("nan")))
    return out


def _count(outcomes: Sequence[Outcome], cat: str) -> Count:
    group = [o for o in outcomes if o.category == cat]
    return Count(sum(o.navigated for o in group), len(group))


def summarize(outcomes: Sequence[Outcome]) -> Summary:
    walking = [o for o in outcomes if o.category == "walking"]
    lat = [o.start_latency for o in walking if o.navigated and np.isfinite(o.start_latency)]
    stops = [o.stop_latency for o in walking if np.isfinite(o.stop_latency)]
    fvn = fast_vs_normal(outcomes)
    measured = {p: [(n, f) for n, f in g.values() if np.isfinite(n) and np.isfinite(f)] for p, g in fvn.items()}
    negatives = [o for o in outcomes if o.category in NEGATIVE]
    per = {p: Count(sum(o.navigated for o in walking if o.participant == p),
                    sum(1 for o in walking if o.participant == p)) for p in sorted({o.participant for o in walking})}
    kg_acts = [o for o in outcomes if o.performed and not o.action.startswith("msr-")]
    kg_kicks = [o for o in kg_acts if o.performed == "kick"]
    said = [o for o in kg_kicks if o.did("kick") and kicking_foot(o.action)]
    left_out = {a for v in ACTION_LEFT_OUT.values() for a in v}
    others = [o for o in negatives if not o.performed and o.action not in left_out and o.category not in
              ("still", "wide-still")]
    return Summary(
        jumps=Count(sum(o.did("jump") for o in kg_acts if o.performed == "jump"),
                    sum(o.performed == "jump" for o in kg_acts)),
        kicks=Count(sum(o.did("kick") for o in kg_kicks), len(kg_kicks)),
        kick_leg=Count(sum(o.kick_foot == kicking_foot(o.action) for o in said), len(said)),
        walking_acted=Count(sum(o.acted for o in outcomes if o.category in POSITIVE),
                            sum(o.category in POSITIVE for o in outcomes)),
        still_acted=Count(sum(o.acted for o in outcomes if o.category in ("still", "wide-still")),
                          sum(o.category in ("still", "wide-still") for o in outcomes)),
        action_walked=Count(sum(o.navigated for o in kg_acts), len(kg_acts)),
        msr_kicks=Count(sum(o.did("kick") for o in outcomes if o.action == "msr-a14-forward-kick"),
                        sum(o.action == "msr-a14-forward-kick" for o in outcomes)),
        other_acted=Count(sum(o.acted for o in others), len(others)),
        jacks_jumped=Count(sum(o.did("jump") for o in outcomes if o.action == "Do-two-jumping-jacks"),
                           sum(o.action == "Do-two-jumping-jacks" for o in outcomes)),
        detected=_count(outcomes, "walking"), per_participant=per, msr_detected=_count(outcomes, "msr-jog"),
        still=_count(outcomes, "still"), hard=_count(outcomes, "hard"), wide_still=_count(outcomes, "wide-still"),
        wide_legs=_count(outcomes, "wide-legs"), msr_other=_count(outcomes, "msr-other"),
        other=_count(outcomes, "other"),
        longest_false_start=max((o.longest_s for o in negatives), default=0.0),
        latency_median=_nanmedian(lat), latency_p90=float(np.percentile(lat, 90)) if lat else float("nan"),
        stop_median=_nanmedian(stops), stops=len(stops),
        faster=sum(f > n for v in measured.values() for n, f in v), pairs=sum(len(v) for v in measured.values()),
        faster_participants=tuple(p for p, v in measured.items() if v and all(f > n for n, f in v)))


# --------------------------------------------------------------------------------------------
# Formatting


def _f(x: float, spec: str = ".2f", none: str = "-") -> str:
    return format(x, spec) if np.isfinite(x) else none


def table(headers: list[str], rows: list[list[str]], markdown: bool) -> str:
    """A table as markdown or as aligned plain text (first column left-aligned)."""
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*headers), "-" * (sum(widths) + 2 * (len(widths) - 1))]
                     + [fmt.format(*r) for r in rows])


_KIND = {"walking": "walk", "msr-jog": "jog (MSR)", "still": "no motion", "hard": "hard",
         "wide-still": "no motion (wide)", "wide-legs": "legs (wide)", "msr-other": "MSR other", "other": "other"}


def action_table(outcomes: Sequence[Outcome], markdown: bool = False) -> str:
    """The per-action table (detection rate / false starts, latencies, mean speed)."""
    headers = ["action", "kind", "navigated", "start latency s (median / max)", "stop latency s",
               "mean target speed m/s", "run share", "actions played"]
    rows = []
    for r in action_rows(outcomes):
        nav = f"{r.navigated}/{r.n}"
        positive = r.category in POSITIVE
        if positive:
            nav += f" ({100 * r.rate:.0f}%)"
        elif r.navigated:
            nav += " (" + ", ".join(r.participants) + ")"
        lat = f"{_f(r.latency_median)} / {_f(r.latency_max)}" if positive else "-"
        acted = ", ".join(f"{k} {n}/{r.n}" for k, n in r.acted.items()) or "-"
        rows.append([r.action, _KIND[r.category], nav, lat, _f(r.stop_median) if positive else "-", _f(r.mean_speed),
                     _f(r.run_fraction, ".0%") if positive else "-", acted])
    return table(headers, rows, markdown)


def target_rows(s: Summary) -> list[tuple[str, str, str, bool]]:
    """(measure, measured, target, met) for each of the recognition issue's targets that the outcomes
    have recordings for."""
    rows: list[tuple[str, str, str, bool]] = []
    if s.detected.n:
        worst = min(s.per_participant.items(), key=lambda kv: kv[1].rate)
        rows.append(("walking/running in place detected", f"{s.detected}; lowest {worst[0]} {worst[1].k}/{worst[1].n}",
                     f">= {100 * TARGET_DETECTION:.0f}%, every participant",
                     all(c.rate >= TARGET_DETECTION for c in s.per_participant.values())))
    for name, c, limit in (("false starts, no-motion actions", s.still, 0.0),
                           ("false starts, hard actions", s.hard, TARGET_HARD_FALSE),
                           ("false starts, wide no-motion actions", s.wide_still, TARGET_WIDE_STILL_FALSE),
                           ("false starts, wide actions with the legs", s.wide_legs, TARGET_WIDE_LEGS_FALSE),
                           ("false starts, MSR's other actions", s.msr_other, TARGET_MSR_FALSE)):
        if c.n:
            rows.append((name, str(c), "0" if limit == 0 else f"<= {100 * limit:.0f}%", c.rate <= limit + 1e-12))
    if any(c.n for c in (s.still, s.hard, s.wide_still, s.wide_legs, s.msr_other)):
        rows.append(("longest false start", f"{s.longest_false_start:.2f} s", f"<= {TARGET_FALSE_START_S} s",
                     s.longest_false_start <= TARGET_FALSE_START_S))
    if s.detected.n:
        rows.append(("start latency after the first foot lift (median)",
                     f"{_f(s.latency_median)} s (90th pct {_f(s.latency_p90)} s)", f"<= {TARGET_LATENCY_S} s",
                     s.latency_median <= TARGET_LATENCY_S))
        rows.append(("stop latency after the last landing (median)", f"{_f(s.stop_median)} s over {s.stops}",
                     f"<= {TARGET_STOP_S} s", s.stop_median <= TARGET_STOP_S))
    if s.msr_detected.n:
        rows.append(("MSR jogging in place detected", str(s.msr_detected), f">= {100 * TARGET_MSR_DETECTION:.0f}%",
                     s.msr_detected.rate >= TARGET_MSR_DETECTION))
    if s.pairs:
        rows.append(("faster stepping asks for more speed", f"{len(s.faster_participants)} of {s.participants} "
                     f"participants ({s.faster}/{s.pairs} participant-gait pairs)", "every participant",
                     len(s.faster_participants) == s.participants))
    return rows + action_target_rows(s)


def action_target_rows(s: Summary) -> list[tuple[str, str, str, bool]]:
    """(measure, measured, target, met) of issue 22's action targets the outcomes have recordings for
    (docs/actions.md); the rows without a target ("-") are reported as measured."""
    rows: list[tuple[str, str, str, bool]] = []
    for name, c, limit in (("Jump recordings with a jump action", s.jumps, TARGET_JUMP),
                           ("Kick-a-ball recordings with a kick action", s.kicks, TARGET_KICK),
                           ("... kicked with the leg the name says", s.kick_leg, TARGET_KICK_LEG)):
        if c.n:
            rows.append((name, str(c), f">= {100 * limit:.0f}%", c.rate >= limit - 1e-12))
    for name, c, limit in (("walking/running in place with any action", s.walking_acted, 0.0),
                           ("no-motion recordings with any action", s.still_acted, 0.0),
                           ("jump or kick recordings that also walk", s.action_walked, TARGET_ACTION_WALKS)):
        if c.n:
            rows.append((name, str(c), "0" if limit == 0 else f"<= {100 * limit:.0f}%", c.rate <= limit + 1e-12))
    for name, c in (("MSR forward kicks with a kick action", s.msr_kicks), ("jumping jacks with a jump action",
                                                                              s.jacks_jumped),
                    ("other actions (legs, arms, MSR) with any action", s.other_acted)):
        if c.n:
            rows.append((name, str(c), "-", True))
    return rows


def summary_lines(s: Summary) -> list[str]:
    ok = lambda b: "yes" if b else "NO"   # noqa: E731
    return [f"{m}: {v} (target {t}: {ok(met)})" if t != "-" else f"{m}: {v}" for m, v, t, met in target_rows(s)]


def speed_table(outcomes: Sequence[Outcome], markdown: bool = False) -> str:
    headers = ["participant", "walk: normal / fast m/s", "run: normal / fast m/s"]
    rows = [[p, *(f"{_f(n)} / {_f(f)}" for n, f in (g["walk"], g["run"]))]
            for p, g in fast_vs_normal(outcomes).items()]
    return table(headers, rows, markdown)


def format_text(results: dict[str, list[Outcome]]) -> str:
    """The plain-text report of `wipnav eval`: per run (mode, or mode and cross-validation), the
    action table and the targets."""
    parts = []
    for name, outcomes in results.items():
        parts += [f"== {name} ({len(outcomes)} recordings)", action_table(outcomes), "",
                  *summary_lines(summarize(outcomes)), ""]
        if any(o.category == "walking" for o in outcomes):
            parts += [speed_table(outcomes), ""]
    return "\n".join(parts)


def outcomes_json(outcomes: Sequence[Outcome]) -> list[dict]:
    return [{"file": o.file, "participant": o.participant, "action": o.action, "category": o.category,
             "start_latency_s": None if not np.isfinite(o.start_latency) else round(o.start_latency, 4),
             "stop_latency_s": None if not np.isfinite(o.stop_latency) else round(o.stop_latency, 4),
             "first_lift_s": None if not np.isfinite(o.analysis.first_lift) else round(o.analysis.first_lift, 4),
             "last_landing_s": None if not np.isfinite(o.analysis.last_landing) else round(o.analysis.last_landing, 4),
             "actions": [{"action": p.action, "t": round(p.t, 4), "foot": p.foot or None} for p in o.analysis.actions],
             **o.analysis.to_json()} for o in outcomes]


def replace_config(config: SimConfig, **sections: dict) -> SimConfig:
    """A copy of config with some fields of some sections replaced (replace_config(c, walk={...}))."""
    return dataclasses.replace(config, **{k: dataclasses.replace(getattr(config, k), **v) for k, v in sections.items()})
