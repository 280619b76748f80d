"""Scenarios: what to run headless (a TOML file), its loader, the waypoint pilot and the runner.

    from game.scenario import load_scenario, run_scenario
    sc = load_scenario("straight")             # a shipped scenario's name, or a path
    result = run_scenario(sc)                  # ticks it headless; result.trace, result.metrics
    sim = sc.simulation()                      # or just the Simulation, to tick it yourself

A scenario names a level, a source (a performer timeline or a recording), a duration and a tick dt,
`[settings]` overrides for SimConfig, optionally a start other than the level's, a pilot that steers
the performer toward the level's waypoints and goal, and `[expect]`ations on the metrics
(docs/scenarios.md gives the format and defines every metric). Every problem in a file is a
one-line `ScenarioError` "file:line: where: reason".

The pilot plays the part of a player watching the screen: every `period` seconds it compares the
direction the character walks (Locomotion.heading) with the direction of its next waypoint and
turns the performer's torso through `performer.command("turn", yaw_deg=...)`, closed loop, so the
character reaches targets round curves whatever the heading mapping (it knows which mapping the
game uses, as a player soon does): with "absolute" heading it turns the torso further by a share of
the error it sees (integral control: the body angle that points the character at the target is
found, not assumed); with "rate" heading it holds the torso turned in proportion to the error, past
the dead zone (proportional control: the character turns until it points at the target, then the
torso comes back to the front). On entering the goal it stops the performer.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from game.config import SimConfig, from_dict
from game.errors import InputError, ScenarioError
from game.level.level import CHARACTER_RADIUS
from game.paths import asset

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

    from game.character import CharacterSpec
    from game.level import Level
    from game.sensor.frame import SensorSource
    from game.simulation import Simulation
    from game.trace import Trace

SCENARIOS_DIR = asset("scenarios")
FORMAT = 1
REST_SPEED = 0.05          # m/s: under this the character is at rest (SPEC §4's stop threshold)
REST_TIME = 0.5            # s at rest inside the goal before a run that ends at the goal ends
LOOKAHEAD_MIN_M = 1.5      # m: the pilot looks at least this far ahead for obstacles
LOOKAHEAD_STEP_M = 0.25    # m between the points it tests along a bearing
AVOID_STEP_DEG = 10.0      # degrees between the bearings it tries round an obstacle
AVOID_MAX_DEG = 90.0       # and at most this far either side of the target's
METRIC_KEYS = ("reached_goal", "collisions", "skating_ratio", "skating_ratio_planted", "stance_drift_cm",
               "foot_sliding_mps", "clip_foot_sliding_mps", "puppetry_foot_slide_cmps", "speed_rmse_mps",
               "speed_rmse_steady_mps", "upper_body_max_error_deg", "phase_error_frames",
               "phase_error_detected_frames", "seam_ratio", "transition_ratio", "start_latency_s",
               "stop_latency_s", "path_length_m", "ticks", "wall_s", "actions", "action_seam_ratio")
# the metrics that are tables of figures, and their parts: an [expect] names a part as
# `foot_sliding_mps.walking = { max = ... }` (TOML's dotted key: a table of parts); None: any name
# (the actions played, `actions.jump = 1`: one not played counts 0)
METRIC_PARTS: dict[str, tuple[str, ...] | None] = {
    "foot_sliding_mps": ("all", "puppetry", "walking", "running"), "clip_foot_sliding_mps": ("walking", "running"),
    "puppetry_foot_slide_cmps": ("median", "p95"), "actions": None}


# ----------------------------------------------------------------------------------- the format

@dataclass(frozen=True)
class PilotSettings:
    """The waypoint pilot (module docstring).

    period:       seconds between the pilot's corrections (a player's reaction time)
    gain:         "absolute" heading: the share of the seen heading error added to the torso angle
                  per correction; "rate": degrees of torso per degree of error (past the dead zone).
                  None: 0.3 (absolute) or 1.0 (rate)
    max_yaw_deg:  the furthest the pilot turns the torso (the performer twists 60 degrees at most)
    stop_at_goal: stop walking in place on entering the goal region
    avoid:        steer round obstacles on the way to the target (`Pilot.clear_bearing`), as a
                  player would, rather than into them and along them
    lookahead_s:  how far ahead it looks for them: this many seconds at the character's speed
                  (at least LOOKAHEAD_MIN_M, at most to the target)
    margin_m:     the clearance it keeps from them beyond the character's radius
    """

    period: float = 0.2
    gain: float | None = None
    max_yaw_deg: float = 60.0
    stop_at_goal: bool = True
    avoid: bool = True
    lookahead_s: float = 1.5
    margin_m: float = 0.3


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded, validated scenario (docs/scenarios.md).

    source:          a source spec (game.sensor.sources.open_source) and its options (the
                     performer's timeline and settings, a replay's options)
    start_position, start_heading: where the character starts (the level's start by default)
    end_at_goal:     end the run once the character reached the goal and came to rest there
    expect:          metric name -> a value it must equal, or (min, max) bounds (None: open)
    character:       "default", "default:CLIPS" or "bandai:CLIPS" (game.character.resolve_character),
                     the clip pattern absolute
    gestures:        more gesture systems it runs, by name or MODULE:CLASS (game.gestures), checked
    """

    name: str
    level: Level
    source: str
    options: dict[str, Any]
    duration: float
    dt: float
    config: SimConfig
    description: str = ""
    settings: dict[str, Any] = field(default_factory=dict)
    pilot: PilotSettings | None = None
    start_position: np.ndarray | None = None
    start_heading: float | None = None
    end_at_goal: bool = True
    expect: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    character: str = "default"
    gestures: tuple[str, ...] = ()

    def open_source(self) -> SensorSource:
        """A fresh source as the scenario describes it (each run needs its own)."""
        from game.sensor.sources import open_source

        options = dict(self.options)
        if self.source.startswith("performer"):
            options.setdefault("truth_window", self.duration + 10.0)
        return open_source(self.source, **options)

    def simulation(self, gestures: Iterable[Any] = (), source: SensorSource | None = None) -> Simulation:
        """A Simulation of this scenario's level, source, settings, start and gestures (its own, then
        `gestures`), not yet ticked."""
        from game.gestures import load_gestures
        from game.simulation import Simulation

        own = load_gestures(self.gestures, self.config.actions.gestures)
        src = self.open_source() if source is None else source
        return Simulation(src, character=self.character_spec(), level=self.level, config=self.config,
                          gestures=[*own, *gestures], position=self.start_position, heading=self.start_heading)

    def character_spec(self) -> CharacterSpec | None:
        """The CharacterSpec this scenario walks (None: the default character), built once per
        process (game.character.character_from_spec: its clips are read, its library built)."""
        from game.character import character_from_spec

        return None if self.character == "default" else character_from_spec(self.character)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (e.g. a shorter duration, another level)."""
        return dataclasses.replace(self, **changes)


def shipped_scenarios() -> list[str]:
    """Names of the scenarios in assets/scenarios, sorted."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """A shipped scenario's file by name, or the given path (ScenarioError if neither exists)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or "/" in str(name_or_path) or path.exists():
        if not path.is_file():
            raise ScenarioError(path, "no such scenario file")
        return path
    shipped = SCENARIOS_DIR / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise ScenarioError(str(name_or_path), f"no such scenario; shipped scenarios: {', '.join(shipped_scenarios())}")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a shipped scenario by name (e.g. "straight") or a scenario file by path."""
    path = scenario_path(name_or_path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ScenarioError(path, f"cannot read the scenario file: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise ScenarioError(path, f"not UTF-8 text (byte 0x{raw[e.start]:02x}); save it as UTF-8", line) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        reason = re.sub(r"\s*\(at line \d+, column \d+\)", "", msg) or "invalid TOML"
        raise ScenarioError(path, f"invalid TOML: {reason}", int(m.group(1)) if m else None) from None
    return scenario_from_dict(data, source=path, base_dir=path.parent, text=text)


def scenario_for(name: str, level: str = "corridor", duration: float = 60.0) -> Scenario:
    """A shipped scenario by name, a scenario file by path, or "replay:FILE": that recording
    replayed in `level` for at most `duration` seconds (what the analysis tools take)."""
    if name.startswith("replay:"):
        return scenario_from_dict({"format": 1, "name": "replay", "level": level, "duration": duration,
                                   "source": {"spec": name}})
    return load_scenario(name)


def scenario_from_dict(data: dict[str, Any], source: str | Path = "<dict>", base_dir: Path | None = None,
                       text: str | None = None) -> Scenario:
    """Validate a scenario given as the dict tomllib returns (`text`, the file, locates error lines)."""
    return _Parser(source, base_dir, text).scenario(data)


def finite(v: Any) -> float | None:
    """v as a finite float, or None (not a number, a bool, NaN, infinite, or an integer beyond float range)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:
        return None
    return f if math.isfinite(f) else None


def _short(v: Any, limit: int = 40) -> str:
    text = repr(v)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_TOP = {"format", "name", "description", "level", "character", "duration", "dt", "end_at_goal", "source",
        "pilot", "settings", "start", "expect", "gestures"}


class _Parser:
    def __init__(self, source: str | Path, base_dir: Path | None, text: str | None) -> None:
        self.source = str(source)
        self.base_dir = base_dir or Path.cwd()
        self.lines = text.splitlines() if text is not None else []
        self.stem = Path(self.source).stem if self.source != "<dict>" else "scenario"

    # -- errors with the line of the key -------------------------------------------------------
    def fail(self, where: str, reason: str, line: int | None = None) -> ScenarioError:
        return ScenarioError(self.source, f"{where}: {reason}", line if line is not None else self.line(where))

    def line(self, where: str) -> int | None:
        """The line of a dotted key (`source.seed`, `settings.walk.T`), else of its table header."""
        parts = where.split(".")
        for cut in range(len(parts), 0, -1):
            table, key = ".".join(parts[: cut - 1]), parts[cut - 1]
            found = self._key_line(table, key)
            if found is not None:
                return found
            header = self._header_line(".".join(parts[:cut]))
            if header is not None:
                return header
        return None

    def _key_line(self, table: str, key: str) -> int | None:
        current = ""
        pattern = re.compile(rf"^\s*{re.escape(key)}\s*[=.]")      # (key = ..., or a dotted key.part = ...)
        for i, raw in enumerate(self.lines, start=1):
            head = re.match(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?", raw)
            if head:
                current = head.group(1).replace('"', "").replace(" ", "")
                continue
            if current == table and pattern.match(raw):
                return i
        return None

    def _header_line(self, table: str) -> int | None:
        for i, raw in enumerate(self.lines, start=1):
            head = re.match(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?", raw)
            if head and head.group(1).replace('"', "").replace(" ", "") == table:
                return i
        return None

    # -- typed values --------------------------------------------------------------------------
    def number(self, d: dict, key: str, where: str, default: float | None = None, *, positive: bool = False,
               minimum: float | None = None) -> float:
        if key not in d:
            if default is None:
                raise self.fail(where, "required")
            return default
        v = finite(d[key])
        if v is None:
            raise self.fail(where, f"must be a finite number, not {_short(d[key])}")
        if positive and not v > 0:
            raise self.fail(where, f"must be > 0, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.fail(where, f"must be >= {minimum:g}, got {v!r}")
        return float(v)

    def string(self, d: dict, key: str, where: str, default: str | None = None) -> str:
        if key not in d:
            if default is None:
                raise self.fail(where, "required")
            return default
        if not isinstance(d[key], str):
            raise self.fail(where, f"must be a string, not {d[key]!r}")
        return d[key]

    def boolean(self, d: dict, key: str, where: str, default: bool) -> bool:
        if key not in d:
            return default
        if not isinstance(d[key], bool):
            raise self.fail(where, f"must be true or false, not {d[key]!r}")
        return d[key]

    def table(self, d: dict, key: str) -> dict | None:
        if key not in d:
            return None
        if not isinstance(d[key], dict):
            raise self.fail(key, "must be a table")
        return d[key]

    def known(self, d: dict, allowed: set[str], where: str) -> None:
        for k in d:
            if k not in allowed:
                name = f"{where}.{k}" if where else k
                raise self.fail(name, f"unknown key (known: {', '.join(sorted(allowed))})")

    # -- the scenario --------------------------------------------------------------------------
    def scenario(self, data: dict) -> Scenario:
        self.known(data, _TOP, "")
        fmt = data.get("format", FORMAT)
        if fmt != FORMAT or isinstance(fmt, bool):
            raise self.fail("format", f"unsupported format {fmt!r} (this wipnav reads format {FORMAT})")
        name = self.string(data, "name", "name", self.stem)
        description = self.string(data, "description", "description", "")
        level = self.level(data)
        character = self.character(data)
        duration = self.number(data, "duration", "duration", positive=True)
        dt = self.number(data, "dt", "dt", SimConfig().dt, positive=True)
        if dt > 0.2:
            raise self.fail("dt", f"must be at most 0.2 s (ticks are clamped there), got {dt:g}")
        if duration < dt:
            raise self.fail("duration", f"shorter than one tick of {dt:g} s")
        settings = self.table(data, "settings") or {}
        config = self.config(settings, dt)
        spec, options = self.sensor_source(data)
        pilot = self.pilot(data, spec)
        position, heading = self.start(data, level, config)
        end_at_goal = self.boolean(data, "end_at_goal", "end_at_goal", True)
        expect = self.expect(data)
        gestures = self.gestures(data)
        path = Path(self.source) if self.source != "<dict>" else None
        return Scenario(name, level, spec, options, duration, dt, config, description, settings, pilot, position,
                        heading, end_at_goal, expect, path, character, gestures)

    def gestures(self, data: dict) -> tuple[str, ...]:
        """`gestures = ["name", "pkg.mod:Class", ...]`, each loaded once now (game.gestures)."""
        from game.errors import GestureError
        from game.gestures import gesture_class

        specs = data.get("gestures", [])
        if not isinstance(specs, list) or not all(isinstance(g, str) for g in specs):
            raise self.fail("gestures", f"must be a list of gesture names or MODULE:CLASS strings, not {_short(specs)}")
        for g in specs:
            try:
                gesture_class(g)
            except GestureError as e:
                raise self.fail("gestures", f"{g}: {e.reason}") from None
        return tuple(specs)

    def character(self, data: dict) -> str:
        """The scenario's character spec, checked (its clips exist; they are read at run time), a
        relative clip pattern made absolute from the scenario's folder."""
        from game.character import absolute_character

        spec = self.string(data, "character", "character", "default")
        try:
            return absolute_character(spec, self.base_dir)
        except InputError as e:
            raise self.fail("character", e.reason) from None

    def level(self, data: dict) -> Level:
        from game.errors import LevelError
        from game.level import load_level

        ref = self.string(data, "level", "level")
        looks_like_path = ref.endswith(".toml") or "/" in ref
        target: str | Path = (self.base_dir / ref) if looks_like_path else ref
        try:
            return load_level(target)
        except LevelError as e:
            if e.source in (str(target), ref):        # the level itself is missing: this file's error
                raise self.fail("level", e.reason) from None
            raise                                    # a bad level file: its own file:line

    def config(self, settings: dict, dt: float) -> SimConfig:
        for section, table in settings.items():          # numbers SimConfig cannot hold (nan, 1e400, 10**400)
            for key, v in (table.items() if isinstance(table, dict) else ()):
                if isinstance(v, (int, float)) and not isinstance(v, bool) and finite(v) is None:
                    raise self.fail(f"settings.{section}.{key}", f"must be a finite number, not {_short(v)}")
        try:
            config = from_dict(settings, self.source)
        except ScenarioError as e:
            m = re.search(r"(?:setting |settings\.)([A-Za-z_]+)(?:\.([A-Za-z_]+))?", e.reason)
            where = "settings" + (f".{m.group(1)}" if m else "") + (f".{m.group(2)}" if m and m.group(2) else "")
            section = re.search(r"unknown settings section '([^']+)'", e.reason)
            if section:
                where = f"settings.{section.group(1)}"
            raise ScenarioError(self.source, e.reason, self.line(where)) from None
        return dataclasses.replace(config, dt=dt)

    def sensor_source(self, data: dict) -> tuple[str, dict[str, Any]]:
        from game.sensor.performer import parse_timeline
        from game.sensor.sources import open_source

        table = self.table(data, "source")
        if table is None:
            raise self.fail("source", "required: a [source] table with spec = \"performer[:SEED]\" or \"replay:FILE\"",
                            line=None)
        options = {k: v for k, v in table.items() if k != "spec"}
        spec = self.string(table, "spec", "source.spec", "performer")
        kind, _, arg = spec.partition(":")
        if kind not in ("performer", "replay", "vmc"):
            raise self.fail("source.spec", f"a scenario plays a performer[:SEED], a replay:FILE or a live "
                                           f"vmc:[HOST:]PORT, not {spec!r}")
        if kind == "vmc" and "timeline" in options:
            raise self.fail("source.timeline", "a VMC stream plays what its sender sends: no timeline")
        if kind == "replay":
            if not arg:
                raise self.fail("source.spec", "replay needs a file: replay:FILE")
            file = Path(arg) if Path(arg).is_absolute() else self.base_dir / arg
            if not file.is_file():
                raise self.fail("source.spec", f"no such recording {file}")
            if "timeline" in options:
                raise self.fail("source.timeline", "a recording plays as it was recorded: no timeline")
            spec = f"replay:{file}"
        elif kind == "performer":
            try:
                parse_timeline(options.get("timeline"))
            except ScenarioError as e:
                m = re.match(r"entry (\d+): (.*)", e.reason)
                line = self.timeline_line(int(m.group(1))) if m else self.line("source.timeline")
                raise ScenarioError(self.source, f"source.timeline: {e.reason}", line) from None
        try:
            open_source(spec, **options).close()          # every option checked now, not at run time
        except InputError as e:
            raise self.fail("source", e.reason) from None
        return spec, options

    def timeline_line(self, n: int) -> int | None:
        """The line of the n-th timeline entry ([[source.timeline]] headers or inline tables)."""
        headers = [i for i, raw in enumerate(self.lines, start=1)
                   if re.match(r"^\s*\[\[\s*source\.timeline\s*\]\]", raw)]
        if headers:
            return headers[n - 1] if n <= len(headers) else None
        start = self._key_line("source", "timeline")
        if start is None:
            return None
        seen = 0
        for i in range(start, len(self.lines) + 1):
            seen += self.lines[i - 1].count("action")
            if seen >= n:
                return i
        return start

    def pilot(self, data: dict, spec: str) -> PilotSettings | None:
        table = self.table(data, "pilot")
        if table is None:
            return None
        allowed = {f.name for f in dataclasses.fields(PilotSettings)} | {"enabled"}
        self.known(table, allowed, "pilot")
        if not self.boolean(table, "enabled", "pilot.enabled", True):
            return None
        if not spec.startswith("performer"):
            raise self.fail("pilot", "the pilot steers the virtual performer: it needs source.spec = \"performer\"")
        d = PilotSettings()
        gain = self.number(table, "gain", "pilot.gain", positive=True) if "gain" in table else None
        return PilotSettings(period=self.number(table, "period", "pilot.period", d.period, positive=True),
                             gain=gain,
                             max_yaw_deg=self.number(table, "max_yaw_deg", "pilot.max_yaw_deg", d.max_yaw_deg,
                                                     positive=True),
                             stop_at_goal=self.boolean(table, "stop_at_goal", "pilot.stop_at_goal", d.stop_at_goal),
                             avoid=self.boolean(table, "avoid", "pilot.avoid", d.avoid),
                             lookahead_s=self.number(table, "lookahead_s", "pilot.lookahead_s", d.lookahead_s,
                                                     positive=True),
                             margin_m=self.number(table, "margin_m", "pilot.margin_m", d.margin_m, positive=True))

    def start(self, data: dict, level: Level, config: SimConfig) -> tuple[np.ndarray | None, float | None]:
        table = self.table(data, "start")
        if table is None:
            return None, None
        self.known(table, {"position", "heading"}, "start")
        position = None
        if "position" in table:
            p = table["position"]
            if (not isinstance(p, list) or len(p) != 2
                    or any(finite(x) is None for x in p)):
                raise self.fail("start.position", f"must be [x, z] in metres, not {_short(p)}")
            position = np.array([float(p[0]), 0.0, float(p[1])])
            lo, hi = level.bounds
            if np.any(position[[0, 2]] < lo) or np.any(position[[0, 2]] > hi):
                raise self.fail("start.position", f"{p} is off the level's ground")
            if level.penetration(position, config.locomotion.radius) > 0:
                raise self.fail("start.position", f"{p} is inside an obstacle")
        heading = None
        if "heading" in table:
            heading = math.radians(self.number(table, "heading", "start.heading"))
        return position, heading

    def expect(self, data: dict) -> dict[str, Any]:
        table = self.table(data, "expect") or {}
        out: dict[str, Any] = {}
        for k, v in table.items():
            where = f"expect.{k}"
            if k not in METRIC_KEYS:
                raise self.fail(where, f"unknown metric (known: {', '.join(METRIC_KEYS)})")
            if k in METRIC_PARTS:
                parts = METRIC_PARTS[k]
                if not isinstance(v, dict) or not v or (parts is not None and not set(v) <= set(parts)):
                    named = ", ".join(parts) if parts is not None else "by name"
                    raise self.fail(where, f"a table of its parts ({named}), e.g. {k}.{(parts or ('jump',))[0]} = "
                                           "{ max = ... }")
                for part, want in v.items():
                    out[f"{k}.{part}"] = self.expectation(want, f"{where}.{part}")
            else:
                out[k] = self.expectation(v, where)
        return out

    def expectation(self, v: Any, where: str) -> Any:
        """One expectation: a value the metric must equal, or (min, max) bounds."""
        if isinstance(v, dict):
            self.known(v, {"min", "max"}, where)
            if not v:
                raise self.fail(where, "give min, max or both")
            lo = self.number(v, "min", where, -math.inf)
            hi = self.number(v, "max", where, math.inf) if "max" in v else math.inf
            if lo > hi:
                raise self.fail(where, f"min {lo:g} is above max {hi:g}")
            return (lo, hi)
        if isinstance(v, bool):
            return v
        if finite(v) is not None:
            return int(v) if isinstance(v, int) else float(v)
        raise self.fail(where, f"must be a value or a {{min, max}} table, not {_short(v)}")


def check_expectations(metrics: dict[str, Any], expect: dict[str, Any]) -> list[str]:
    """The expectations a run's metrics miss, one readable line each (empty: all met)."""
    failures = []
    for k, want in expect.items():
        name, _, part = k.partition(".")
        got = metrics.get(name)
        if part:
            default = 0 if METRIC_PARTS.get(name, ()) is None else None    # an action not played: 0 times
            got = got.get(part, default) if isinstance(got, dict) else default
        if isinstance(want, tuple):
            lo, hi = want
            if got is None or not (lo <= got <= hi):
                bounds = " and ".join(s for s in ((f">= {lo:g}" if math.isfinite(lo) else ""),
                                                  (f"<= {hi:g}" if math.isfinite(hi) else "")) if s)
                failures.append(f"{k} = {got} (expected {bounds})")
        elif got != want:
            failures.append(f"{k} = {got} (expected {want})")
    return failures


# ------------------------------------------------------------------------------------- the pilot

def bearing(origin: np.ndarray, target: np.ndarray) -> float:
    """Heading (rad, 0 faces +Z, + turns toward +X) from origin to target in the ground plane."""
    d = np.asarray(target, dtype=float) - np.asarray(origin, dtype=float)
    return math.atan2(d[0], d[2])


def wrap_angle(a: float) -> float:
    """Into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def route(level: Level) -> np.ndarray:
    """(N, 3) what a pilot walks to: the level's waypoints, then its goal (if it is not the last)."""
    pts = list(level.waypoints)
    goal = level.goal_center
    if goal is not None and (not pts or np.linalg.norm((pts[-1] - goal)[[0, 2]]) > 1e-6):
        pts.append(goal)
    return np.array(pts, dtype=float).reshape(-1, 3)


def first_target(points: np.ndarray, level_start: np.ndarray, start: np.ndarray) -> int:
    """Index of the route point to steer for first from `start`: the end of the segment of the
    path level start -> points[0] -> points[1] ... that passes nearest to it (a scenario may start
    the character part-way along the route)."""
    if len(points) == 0:
        return 0
    path = np.concatenate([np.asarray(level_start, dtype=float)[None], points])[:, [0, 2]]
    a, b = path[:-1], path[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", start[[0, 2]] - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
                0.0, 1.0)
    d = np.linalg.norm(a + u[:, None] * ab - start[[0, 2]], axis=1)
    return int(np.argmin(d))


def passed(position: np.ndarray, previous: np.ndarray, target: np.ndarray) -> bool:
    """The position is past the target along the segment previous -> target (beyond its normal)."""
    seg = (target - previous)[[0, 2]]
    n = float(np.linalg.norm(seg))
    return n > 1e-9 and float(np.dot((position - target)[[0, 2]], seg / n)) > 0.0


class Pilot:
    """Steers a performer's torso toward a level's waypoints, then its goal (module docstring).

    level, performer: the level walked and the VirtualPerformer steered (its `command`)
    heading_mode:    the simulation's LocomotionSettings.heading_mode ("absolute" or "rate")
    dead_zone_deg:   the heading mapping's dead zone (the rate controller turns past it)
    """

    def __init__(self, level: Level, performer: Any, settings: PilotSettings | None = None,
                 heading_mode: str = "absolute", dead_zone_deg: float = 5.0,
                 start: np.ndarray | None = None, radius: float = CHARACTER_RADIUS) -> None:
        self.level = level
        self.radius = radius
        self.performer = performer
        self.settings = settings or PilotSettings()
        self.mode = heading_mode
        self.dead_zone = dead_zone_deg
        self.gain = self.settings.gain if self.settings.gain is not None else (0.3 if heading_mode == "absolute"
                                                                               else 1.0)
        self.route = route(level)
        self.reach = float(level.spec.waypoints.radius)
        here = level.start_position if start is None else np.asarray(start, dtype=float)
        self.index = first_target(self.route, level.start_position, here)
        self.previous = here.copy()
        self.yaw = 0.0               # the torso angle commanded (degrees, + to the performer's left)
        self.sent = math.nan
        self.next_update = 0.0
        self.arrived = False
        self.side = 1.0              # the side it last went round an obstacle (+ left), tried first

    @property
    def target(self) -> np.ndarray | None:
        """The point steered for now, or None (no route, or arrived)."""
        return None if self.index >= len(self.route) else self.route[self.index]

    def update(self, t: float, position: np.ndarray, heading: float, speed: float = 1.0) -> None:
        """Advance along the route and, every `period` seconds, correct the torso angle (speed, m/s:
        the character's, for how far ahead to look for obstacles)."""
        if self.arrived:
            return
        if self.level.goal_center is not None and self.level.in_goal(position):
            self.arrived = True
            if self.settings.stop_at_goal:
                self.performer.command("stop")
            self._send(0.0)
            return
        while self.target is not None and self.index < len(self.route) - 1 and (
                np.linalg.norm((self.target - position)[[0, 2]]) < self.reach
                or passed(position, self.previous, self.target)):
            self.previous = self.target.copy()
            self.index += 1
        if self.target is None or t + 1e-9 < self.next_update:
            return
        self.next_update = t + self.settings.period
        way = bearing(position, self.target)
        if self.settings.avoid:
            way = self.clear_bearing(position, way, speed)
        error = math.degrees(wrap_angle(way - heading))
        self._send(self.correction(error))

    def clear_bearing(self, position: np.ndarray, way: float, speed: float) -> float:
        """The bearing (rad) to walk for the target at bearing `way`: the target's own if the way
        ahead is clear, else the nearest bearing that is (up to AVOID_MAX_DEG either side, the side
        last taken first, so it does not dither), else `way`.

        A bearing is clear if the straight line ahead along it, out to `lookahead_s` at `speed`
        (at least LOOKAHEAD_MIN_M, no further than the target), keeps the character's disc
        `margin_m` off every obstacle, or at least no closer to one than it already is (so a
        character already brushing an obstacle can still leave it). Without it the pilot walked
        the demo tour's fast run wide and then into the boulder, sliding along it for a second.
        """
        s = self.settings
        if self.level.polygons.count == 0 or self.target is None:
            return way
        here = np.asarray(position, dtype=float)
        far = float(np.linalg.norm((self.target - here)[[0, 2]]))
        reach = min(max(LOOKAHEAD_MIN_M, speed * s.lookahead_s), far)
        if reach <= 1e-6:
            return way
        steps = np.arange(1, int(math.ceil(reach / LOOKAHEAD_STEP_M)) + 1) * LOOKAHEAD_STEP_M
        steps = np.minimum(steps, reach)
        mags = np.arange(0.0, AVOID_MAX_DEG + 1e-9, AVOID_STEP_DEG)
        offsets = np.radians(np.concatenate([[0.0], np.ravel(np.column_stack([mags[1:] * self.side,
                                                                             -mags[1:] * self.side]))]))
        angles = way + offsets                                                   # (K,)
        d = np.stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)], axis=-1)   # (K, 3)
        points = here[None, None] + steps[None, :, None] * d[:, None, :]        # (K, S, 3)
        need = min(self.radius + s.margin_m, float(self.level.clearance(here)))
        clear = np.all(self.level.clearance(points) >= need - 1e-9, axis=1)     # (K,)
        if not clear.any():
            return way
        k = int(np.argmax(clear))                                                # the first clear one
        if offsets[k] != 0.0:
            self.side = math.copysign(1.0, offsets[k])
        return float(angles[k])

    def correction(self, error: float) -> float:
        """The torso angle (degrees) for a seen heading error (degrees, + the target is to the left)."""
        limit = self.settings.max_yaw_deg
        if self.mode == "rate":
            past = self.dead_zone * min(abs(error) / 5.0, 1.0)            # ease in over the first 5 degrees
            yaw = math.copysign(past + self.gain * abs(error), error)
        else:
            yaw = self.yaw + self.gain * error
        return float(np.clip(yaw, -limit, limit))

    def _send(self, yaw: float) -> None:
        self.yaw = yaw
        if not math.isfinite(self.sent) or abs(yaw - self.sent) >= 0.5:
            self.performer.command("turn", yaw_deg=round(yaw, 2))
            self.sent = yaw


def make_pilot(scenario: Scenario, performer: Any) -> Pilot | None:
    """The scenario's pilot bound to its performer, or None."""
    if scenario.pilot is None:
        return None
    loc = scenario.config.locomotion
    dz = loc.dead_zone_deg if loc.heading_mode == "rate" else loc.absolute_dead_zone_deg
    return Pilot(scenario.level, performer, scenario.pilot, loc.heading_mode, dz, scenario.start_position,
                 radius=loc.radius)


# ------------------------------------------------------------------------------------ the runner

@dataclass(eq=False)
class ScenarioResult:
    """What a run leaves: the trace, the metrics (METRIC_KEYS), the unmet expectations, the
    performer's ground truth (None for a recording) and the source (for its landings)."""

    scenario: Scenario
    trace: Trace
    metrics: dict[str, Any]
    failures: list[str]
    truth: Any = None

    @property
    def ok(self) -> bool:
        return not self.failures


def run_scenario(scenario: Scenario, *, gestures: Iterable[Any] = (),
                 progress: Callable[[float, float], None] | None = None,
                 on_tick: Callable[[Simulation], bool | None] | None = None,
                 setup: Callable[[Simulation], None] | None = None, realtime: bool = False,
                 skin: bool = False) -> ScenarioResult:
    """Tick a scenario headless to its end; record every tick and compute the metrics.

    progress(t, duration) is called after every tick; on_tick(sim) returning True ends the run;
    setup(sim) once before the first tick (to add systems that need the simulation, such as
    systems.vmc.VmcOutSystem). The run ends at `duration`, when a recording ends, or
    (end_at_goal) once the character has reached the goal and been at rest for REST_TIME. With
    `realtime`, or a live source (one with `live` true: a VMC stream), tick k waits for k * dt of
    the wall clock.

    skin: also measure the skinned body against the recorded poses, after the run (metrics'
    `skin`: game.body.quality.skin_metrics; `wipnav run` does); the ticks never skin.
    """
    from game.trace import TraceRecorder, compute_metrics

    source = scenario.open_source()
    pilot = make_pilot(scenario, source)
    live = realtime or bool(getattr(source, "live", False))
    start = time.perf_counter()
    with scenario.simulation(gestures=gestures, source=source) as sim:
        if setup is not None:
            setup(sim)
        recorder = TraceRecorder(sim)
        reached = False
        rest = 0.0
        n = int(round(scenario.duration / scenario.dt))
        for k in range(n):
            if live:
                time.sleep(max(0.0, start + k * scenario.dt - time.perf_counter()))
            sim.tick(scenario.dt)
            loc = sim.locomotion
            if pilot is not None:
                pilot.update(sim.t, loc.position, loc.heading, loc.speed)
            recorder.record(sim)
            if progress is not None:
                progress(sim.t, scenario.duration)
            if scenario.level.goal_center is not None and scenario.level.in_goal(loc.position):
                reached = True
            rest = rest + scenario.dt if loc.speed < REST_SPEED else 0.0
            # (asked on every recorded tick, the one that ends the run at the goal too)
            stop = on_tick is not None and bool(on_tick(sim))
            if scenario.end_at_goal and reached and rest >= REST_TIME:
                break
            if stop:
                break
            if getattr(source, "finished", False):
                break
        truth = source.ground_truth() if hasattr(source, "ground_truth") else None
    wall = time.perf_counter() - start
    trace = recorder.finish()
    metrics = compute_metrics(trace, scenario.level, truth, wall_s=wall, radius=scenario.config.locomotion.radius)
    if skin:
        from game.body.quality import skin_metrics

        metrics["skin"] = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in skin_metrics(trace).items()}
    return ScenarioResult(scenario, trace, metrics, check_expectations(metrics, scenario.expect), truth)


def save_result(result: ScenarioResult, out_dir: str | Path) -> list[Path]:
    """Write a run's metrics.json, settings.json, trace.npz and plots (game.plots.PLOT_FILES) into
    out_dir."""
    import json

    from game.plots import save_plots

    from game.paths import output_folder

    out = output_folder(out_dir, ScenarioError)
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(result.metrics, indent=2) + "\n", encoding="utf-8")
    sc = result.scenario
    # every setting the run used (the file's, the command line's --set, the defaults), as the nested
    # tables game.config.from_dict reads back: a run's folder says what made it
    settings_path = out / "settings.json"
    settings_path.write_text(json.dumps(dataclasses.asdict(sc.config), indent=2) + "\n", encoding="utf-8")
    trace_path = out / "trace.npz"
    np.savez_compressed(trace_path, **result.trace.npz_arrays())
    plots = save_plots(result.trace, sc.level, out, truth=result.truth, title=sc.name,
                       radius=sc.config.locomotion.radius)
    return [metrics_path, settings_path, trace_path, *plots]
