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
  spring included), not from a separate classifier.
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
# Further start rules measured for the latency section of docs/evaluation.md (adaptive contacts).
LATENCY_VARIANTS: dict[str, dict[str, dict[str, Any]]] = {
    "paper timing (second valid landing)": {"walk": {"start_rule": "step"}},
    "default (lift after a step)": {},
    "first lift": {"walk": {"start_rule": "first"}},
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

    @property
    def navigated(self) -> bool:
        return bool(self.intervals)

    def to_json(self, with_file: bool = False) -> dict:
        """The JSON object of the issue: frames, duration_s, landings, intervals, mean_target_speed_mps."""
        out: dict[str, Any] = {"file": self.file} if with_file else {}
        out.update({
            "frames": int(self.frames),
            "duration_s": round(float(self.duration_s), 4),
            "landings": [{"foot": x.foot, "t": round(float(x.t), 4)} for x in self.landings],
            "intervals": [{"gesture": i.gesture, "start": round(float(i.start), 4), "end": round(float(i.end), 4)}
                          for i in self.intervals],
            "mean_target_speed_mps": round(float(self.mean_target_speed_mps), 4),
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
                     keep_trace: bool = False, on_tick: Callable[[Any], None] | None = None) -> Analysis:
    """Run the whole pipeline (a headless Simulation) over a recording held in memory.

    on_tick(sim) is called after every tick (for tests and traces that need more than the Trace).
    """
    from components.contact import Contact
    from components.gesture import Gestures
    from components.locomotion import Locomotion
    from components.navigation import Navigation
    from game.sensor.formats import duration
    from game.sensor.replay import ReplaySource
    from game.simulation import Simulation

    config = config or SimConfig()
    source = ReplaySource(seq, name=f"replay:{name}")
    ts, speed, target, gest, events, lands = [], [], [], [], [], []
    length = duration(seq)
    with Simulation(source, config=config) as sim:
        ent = sim.entities[0]
        loc, nav = sim.get(Locomotion, ent), sim.get(Navigation, ent)
        contact, gestures = sim.get(Contact, ent), sim.get(Gestures, ent)

        def record(s: Simulation) -> None:
            ts.append(s.t)
            speed.append(loc.speed)
            target.append(nav.target_speed if nav.active else 0.0)
            gest.append(nav.gesture)
            if contact.landed.any():
                lands.extend(Landing(("left", "right")[f], contact.t) for f in np.flatnonzero(contact.landed))
            for ev in gestures.events:
                events.append((ev.t, ev.name, ev.kind, dict(ev.data)))
            if on_tick is not None:
                on_tick(s)

        sim.run(length + TAIL_S + 2 * config.dt, on_tick=record)
    t = np.array(ts)
    sp = np.array(speed)
    within = t <= length + 1e-9             # the recording's span (the last tick may pass its end)
    t, sp, target = t[within], sp[within], np.array(target)[within]
    gest = [g for g, w in zip(gest, within, strict=True) if w]
    intervals = motion_intervals(t, sp, gest)
    moving = sp > MOVING_SPEED
    mean_target = float(np.mean(target[moving])) if moving.any() else 0.0
    trace = Trace(t, sp, target, tuple(gest), tuple(events)) if keep_trace else None
    return Analysis(name, len(seq), length, tuple(lands), intervals, mean_target, trace,
                    first_lift(seq), last_landing(seq))


def analyze_file(path: str | Path, config: SimConfig | None = None, format: str | None = None,  # noqa: A002
                 keep_trace: bool = False) -> Analysis:
    """Read a recording (any known format; `format` forces one) and analyze it."""
    from game.sensor.formats import read_recording

    return analyze_sequence(read_recording(path, format=format), str(path), config, keep_trace=keep_trace)


# --------------------------------------------------------------------------------------------
# Reference times from the raw sensor joints (independent of the recogniser)

REF_STANDING_S = 0.5     # the recording's first half second is the standing reference
REF_FRACTION = 0.3       # a lift counts once it reaches this fraction of the recording's 95th percentile
REF_FLOOR = 0.02         # ... and at least this much (m)
REF_SMOOTH = 5           # frames of median filter against Kinect spikes


def stepping_signal(seq: FrameSequence) -> tuple[np.ndarray, np.ndarray]:
    """(t, s): how far the legs are from their standing configuration, from the raw sensor joints.

    Per frame, s = max(|(k_l - k_r) - (k_l - k_r)_0|, |(y_l - y_r) - (y_l - y_r)_0|): k the forward
    distance of each knee from its hip (perpendicular to the hip line, horizontal, toward the
    sensor), y the height of each ankle, and _0 their medians over the first REF_STANDING_S seconds
    (standing). Differences between the legs: lifting one foot moves one side only, while a
    squat, a bow or a sway moves both. Median-filtered over REF_SMOOTH frames. Frames without
    finite hips, knees and ankles are left out.
    """
    from scipy.ndimage import median_filter

    p = seq.positions
    keep = seq.valid & seq.tracked
    t = np.asarray(seq.timestamps, dtype=float)
    idx = [INDEX[j] for j in ("left_hip", "right_hip", "left_knee", "right_knee", "left_foot", "right_foot")]
    finite_t = np.isfinite(t)
    keep &= np.all(np.isfinite(p[:, idx]), axis=(1, 2)) & finite_t
    if keep.sum() < 2:
        return np.zeros(0), np.zeros(0)
    t, p = t[keep] - t[finite_t][0], p[keep]          # from the first frame, as ReplaySource plays it
    lateral = p[:, INDEX["left_hip"]] - p[:, INDEX["right_hip"]]
    fwd = np.stack([lateral[:, 2], np.zeros(len(p)), -lateral[:, 0]], axis=1)     # up x lateral
    fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
    fwd = np.where(fwd[:, 2:3] > 0, -fwd, fwd)                                   # toward the sensor (-Z)
    knee = np.stack([np.einsum("ij,ij->i", p[:, INDEX[f"{s}_knee"]] - p[:, INDEX[f"{s}_hip"]], fwd)
                     for s in ("left", "right")], axis=1)
    ankle = p[:, [INDEX["left_foot"], INDEX["right_foot"]], 1]
    dk, da = knee[:, 0] - knee[:, 1], ankle[:, 0] - ankle[:, 1]
    stand = t < t[0] + REF_STANDING_S
    s = np.maximum(np.abs(dk - np.median(dk[stand])), np.abs(da - np.median(da[stand])))
    return t, median_filter(s, REF_SMOOTH, mode="nearest")


def _lift_threshold(s: np.ndarray) -> float:
    return max(REF_FRACTION * float(np.percentile(s, 95)), REF_FLOOR)


def first_lift(seq: FrameSequence) -> float:
    """Reference time of the user's first foot lift (s from the first frame): the first frame
    whose stepping signal exceeds max(0.3 x its 95th percentile, 2 cm). NaN if it never does."""
    t, s = stepping_signal(seq)
    if not len(s):
        return float("nan")
    above = np.flatnonzero(s > _lift_threshold(s))
    return float(t[above[0]]) if len(above) else float("nan")


def last_landing(seq: FrameSequence) -> float:
    """Reference time of the user's last landing: the last frame at which the stepping signal falls
    back under the first_lift threshold. NaN if it never rises, or is still up at the end."""
    t, s = stepping_signal(seq)
    if not len(s):
        return float("nan")
    up = s > _lift_threshold(s)
    falls = np.flatnonzero(up[:-1] & ~up[1:])
    if not len(falls) or up[-1]:
        return float("nan")
    return float(t[falls[-1] + 1])


# --------------------------------------------------------------------------------------------
# Labelled sets and the evaluation tables

WALKING_ACTIONS = ("Walk-in-place", "Walk-in-place-as-fast-as-you-can", "Run-in-place",
                   "Run-in-place-as-fast-as-you-can")
STILL_ACTIONS = ("Wave-your-hand", "Raise-your-hand", "Point-at-the-camera", "Signal-someone-to-stop",
                 "Punch", "Bow", "Put-your-hands-on-your-hips-and-twist", "Touch-your-toes")
HARD_ACTIONS = ("Bend-your-knee-while-raising-your-leg", "Lift-your-leg-to-one-side", "Kick-a-ball",
                "Do-a-forward-lunge", "Jump", "Do-two-jumping-jacks")
CATEGORIES = {"walking": WALKING_ACTIONS, "still": STILL_ACTIONS, "hard": HARD_ACTIONS}
# the targets (docs/evaluation.md)
TARGET_DETECTION = 0.95
TARGET_LATENCY_S = 0.8
TARGET_HARD_FALSE = 0.10

_KG_NAME = re.compile(r"^POSE-(?P<participant>p\d+)_(?P<take>\d+)-(?P<action>.+)-(?P<stamp>\d+)\.csv$", re.I)


def label_kinder_gator(path: str | Path) -> tuple[str, str] | None:
    """(participant, action) from a Kinder-Gator file name, e.g. POSE-p565_17-Walk-in-place-1469182674379.csv."""
    m = _KG_NAME.match(Path(path).name)
    return (m["participant"], m["action"]) if m else None


def category(action: str) -> str:
    """"walking", "still" (no forward motion allowed), "hard" (at most 10%) or "other"."""
    for name, actions in CATEGORIES.items():
        if action in actions:
            return name
    return "other"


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
    def run_fraction(self) -> float:
        """Fraction of the moving time driven by run_in_place."""
        total = self.moving_s
        run = sum(i.end - i.start for i in self.analysis.intervals if i.gesture == "run_in_place")
        return run / total if total > 0 else float("nan")


def _analyze_job(job: tuple[str, dict]) -> Analysis:
    path, table = job
    return analyze_file(path, config_for(table))


def evaluate(paths: Iterable[str | Path], mode: str | dict = "adaptive", jobs: int = 1,
             labeller: Callable[[str | Path], tuple[str, str] | None] = label_kinder_gator) -> list[Outcome]:
    """Analyze every labelled recording (files the labeller does not recognise are skipped)."""
    labelled = [(str(p), lab) for p in paths if (lab := labeller(p)) is not None]
    table = MODES[mode] if isinstance(mode, str) else mode
    work = [(p, table) for p, _ in labelled]
    if jobs > 1 and len(work) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            analyses = list(pool.map(_analyze_job, work, chunksize=2))
    else:
        analyses = [_analyze_job(w) for w in work]
    return [Outcome(p, lab[0], lab[1], category(lab[1]), a) for (p, lab), a in zip(labelled, analyses, strict=True)]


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

    @property
    def rate(self) -> float:
        return self.navigated / self.n if self.n else float("nan")


def _nanmedian(x: list[float]) -> float:
    x = [v for v in x if np.isfinite(v)]
    return float(np.median(x)) if x else float("nan")


def action_rows(outcomes: Sequence[Outcome]) -> list[ActionRow]:
    """Per action: recordings, how many navigated, start latency (median, max), stop latency
    (median), mean target speed while moving (over recordings that moved), time share of running."""
    order = [*WALKING_ACTIONS, *STILL_ACTIONS, *HARD_ACTIONS]
    actions = sorted({o.action for o in outcomes}, key=lambda a: (order.index(a) if a in order else len(order), a))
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
            participants=tuple(sorted(o.participant for o in moved))))
    return rows


@dataclass(frozen=True)
class Summary:
    """The issue's targets, measured."""

    walking: int
    walking_navigated: int
    latency_median: float
    still: int
    still_false: int
    hard: int
    hard_false: int
    other: int
    other_navigated: int
    faster: int              # participants whose "as fast as you can" asked for more speed (walk, run)
    participants: int

    @property
    def detection(self) -> float:
        return self.walking_navigated / self.walking if self.walking else float("nan")

    @property
    def hard_rate(self) -> float:
        return self.hard_false / self.hard if self.hard else float("nan")


def fast_vs_normal(outcomes: Sequence[Outcome]) -> dict[str, dict[str, tuple[float, float]]]:
    """Per participant, per gait: (normal, as fast as you can) mean target speed (NaN if absent)."""
    out: dict[str, dict[str, tuple[float, float]]] = {}
    speed = {(o.participant, o.action): o.analysis.mean_target_speed_mps for o in outcomes}
    for p in sorted({o.participant for o in outcomes}):
        out[p] = {}
        for gait, base in (("walk", "Walk-in-place"), ("run", "Run-in-place")):
            out[p][gait] = (speed.get((p, base), float("nan")),
                            speed.get((p, f"{base}-as-fast-as-you-can"), float("nan")))
    return out


def summarize(outcomes: Sequence[Outcome]) -> Summary:
    by = {c: [o for o in outcomes if o.category == c] for c in ("walking", "still", "hard", "other")}
    fvn = fast_vs_normal(outcomes)
    faster = sum(1 for p in fvn.values() for n, f in p.values() if np.isfinite(n) and np.isfinite(f) and f > n)
    pairs = sum(1 for p in fvn.values() for n, f in p.values() if np.isfinite(n) and np.isfinite(f))
    return Summary(
        walking=len(by["walking"]), walking_navigated=sum(o.navigated for o in by["walking"]),
        latency_median=_nanmedian([o.start_latency for o in by["walking"] if o.navigated]),
        still=len(by["still"]), still_false=sum(o.navigated for o in by["still"]),
        hard=len(by["hard"]), hard_false=sum(o.navigated for o in by["hard"]),
        other=len(by["other"]), other_navigated=sum(o.navigated for o in by["other"]),
        faster=faster, participants=pairs)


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


def action_table(outcomes: Sequence[Outcome], markdown: bool = False) -> str:
    """The per-action table (detection rate / false starts, latencies, mean speed)."""
    headers = ["action", "kind", "navigated", "start latency s (median / max)", "stop latency s",
               "mean target speed m/s", "run share"]
    rows = []
    for r in action_rows(outcomes):
        nav = f"{r.navigated}/{r.n}"
        if r.category == "walking":
            nav += f" ({100 * r.rate:.0f}%)"
        elif r.navigated:
            nav += " (" + ", ".join(r.participants) + ")"
        lat = f"{_f(r.latency_median)} / {_f(r.latency_max)}" if r.category == "walking" else "-"
        rows.append([r.action, {"walking": "walk", "still": "no motion", "hard": "hard", "other": "other"}[r.category],
                     nav, lat, _f(r.stop_median) if r.category == "walking" else "-", _f(r.mean_speed),
                     _f(r.run_fraction, ".0%") if r.category == "walking" else "-"])
    return table(headers, rows, markdown)


def summary_lines(s: Summary) -> list[str]:
    ok = lambda b: "yes" if b else "NO"   # noqa: E731
    return [
        f"walking/running in place navigated: {s.walking_navigated}/{s.walking} ({100 * s.detection:.0f}%; "
        f"target >= {100 * TARGET_DETECTION:.0f}%: {ok(s.detection >= TARGET_DETECTION)})",
        f"median start latency after the first foot lift: {_f(s.latency_median)} s "
        f"(target <= {TARGET_LATENCY_S} s: {ok(s.latency_median <= TARGET_LATENCY_S)})",
        f"no-motion actions with any forward motion: {s.still_false}/{s.still} (target 0: {ok(s.still_false == 0)})",
        f"hard cases with any forward motion: {s.hard_false}/{s.hard} ({100 * s.hard_rate:.0f}%; "
        f"target <= {100 * TARGET_HARD_FALSE:.0f}%: {ok(s.hard_rate <= TARGET_HARD_FALSE)})",
        f"other actions (not in the issue's lists) that navigated: {s.other_navigated}/{s.other}",
        f"'as fast as you can' asked for more speed than normal stepping: {s.faster}/{s.participants} "
        "participant-gait pairs",
    ]


def speed_table(outcomes: Sequence[Outcome], markdown: bool = False) -> str:
    headers = ["participant", "walk: normal / fast m/s", "run: normal / fast m/s"]
    rows = [[p, *(f"{_f(n)} / {_f(f)}" for n, f in (g["walk"], g["run"]))]
            for p, g in fast_vs_normal(outcomes).items()]
    return table(headers, rows, markdown)


def format_text(results: dict[str, list[Outcome]]) -> str:
    """The plain-text report of `wipnav eval`: per mode, the action table and the targets."""
    parts = []
    for mode, outcomes in results.items():
        parts += [f"== {mode} ({len(outcomes)} recordings)", action_table(outcomes), "",
                  *summary_lines(summarize(outcomes)), "", speed_table(outcomes), ""]
    return "\n".join(parts)


def outcomes_json(outcomes: Sequence[Outcome]) -> list[dict]:
    return [{"file": o.file, "participant": o.participant, "action": o.action, "category": o.category,
             "start_latency_s": None if not np.isfinite(o.start_latency) else round(o.start_latency, 4),
             "stop_latency_s": None if not np.isfinite(o.stop_latency) else round(o.stop_latency, 4),
             "first_lift_s": None if not np.isfinite(o.analysis.first_lift) else round(o.analysis.first_lift, 4),
             **o.analysis.to_json()} for o in outcomes]


def replace_config(config: SimConfig, **sections: dict) -> SimConfig:
    """A copy of config with some fields of some sections replaced (replace_config(c, walk={...}))."""
    return dataclasses.replace(config, **{k: dataclasses.replace(getattr(config, k), **v) for k, v in sections.items()})
