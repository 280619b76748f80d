"""The level file format (TOML, read with tomllib) and its validation.

A level file is parsed into a tree of frozen dataclasses (`LevelSpec` and its parts); every
problem raises `LevelError(path, reason, line)` with the line of the offending key or table where
it can be found. Geometry (trimesh meshes, footprints) is built from the spec in `level.py`.

Coordinates (SPEC.md §2): metres, +Y up, ground y = 0. Points on the ground are written [x, z];
a 3-number point is [x, y, z]. Angles in the file are degrees (converted to radians here, once):
heading 0 faces +Z and positive heading turns +Z toward +X (the same for obstacle yaw).
docs/levels.md documents every key.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from game.errors import LevelError

FORMAT_VERSION = 1
PATTERNS = ("checker", "grid", "plain")

DEFAULT_COLORS = {
    "box": (0.55, 0.35, 0.75),        # purple
    "cylinder": (0.20, 0.62, 0.66),   # teal
    "mesh": (0.75, 0.30, 0.50),       # rose
    "boundary": (0.55, 0.50, 0.45),   # grey-brown kerb
}
GROUND_COLORS = ((0.80, 0.80, 0.78), (0.64, 0.64, 0.62))


# No number in a level (metres, degrees, colours) needs more: larger ones are typos or garbage,
# and geometry on them overflows (an obstacle at 1e308 m broke the convex hull).
MAX_MAGNITUDE = 1.0e6

@dataclass(frozen=True)
class Ground:
    """The walkable floor: a rectangle `size` (x, z) centred at `center` (x, z)."""

    size: tuple[float, float]
    center: tuple[float, float] = (0.0, 0.0)
    pattern: str = "checker"
    cell: float = 1.0
    colors: tuple[tuple[float, float, float], tuple[float, float, float]] = GROUND_COLORS
    boundary: bool = True           # low kerbs around the edge that block the character
    boundary_height: float = 0.4


@dataclass(frozen=True)
class Start:
    position: tuple[float, float]   # x, z
    heading: float = 0.0            # radians (degrees in the file)


@dataclass(frozen=True)
class Goal:
    center: tuple[float, float]     # x, z
    radius: float


@dataclass(frozen=True)
class Waypoints:
    points: tuple[tuple[float, float], ...] = ()   # x, z, in order
    radius: float = 0.75                           # "reached" within this distance (m)


@dataclass(frozen=True)
class Collision:
    """The vertical band an obstacle must reach into to block the character (m above ground)."""

    min_height: float = 0.05
    max_height: float = 1.8


@dataclass(frozen=True)
class Box:
    center: tuple[float, float, float]   # the box's centre (y = size_y / 2 when written [x, z])
    size: tuple[float, float, float]     # x, y, z extents before yaw
    yaw: float = 0.0                     # radians
    color: tuple[float, float, float] = DEFAULT_COLORS["box"]
    name: str = ""
    line: int | None = None
    kind: str = "box"


@dataclass(frozen=True)
class Cylinder:
    center: tuple[float, float, float]   # axis centre (y = height / 2 when written [x, z])
    radius: float
    height: float
    sections: int = 32
    color: tuple[float, float, float] = DEFAULT_COLORS["cylinder"]
    name: str = ""
    line: int | None = None
    kind: str = "cylinder"


@dataclass(frozen=True)
class Mesh:
    file: Path                            # resolved (absolute) path
    position: tuple[float, ...]           # [x, z]: lowest point on the ground; [x, y, z]: exact
    yaw: float = 0.0                      # radians
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    up: str = "y"
    color: tuple[float, float, float] = DEFAULT_COLORS["mesh"]
    name: str = ""
    line: int | None = None
    kind: str = "mesh"


Obstacle = Box | Cylinder | Mesh


@dataclass(frozen=True)
class LevelSpec:
    name: str
    description: str
    source: str                           # the file (or "<dict>") the level came from
    ground: Ground
    start: Start
    goal: Goal | None
    waypoints: Waypoints
    collision: Collision
    obstacles: tuple[Obstacle, ...]


def boundary_boxes(ground: Ground, thickness: float = 0.3) -> list[Box]:
    """Four kerbs just outside the ground's edge (their inner faces on the edge)."""
    (sx, sz), (cx, cz), h = ground.size, ground.center, ground.boundary_height
    t = thickness
    color = DEFAULT_COLORS["boundary"]
    sides = [("south", (cx, cz - sz / 2 - t / 2), (sx + 2 * t, t)),
             ("north", (cx, cz + sz / 2 + t / 2), (sx + 2 * t, t)),
             ("west", (cx - sx / 2 - t / 2, cz), (t, sz)),
             ("east", (cx + sx / 2 + t / 2, cz), (t, sz))]
    return [Box((x, h / 2, z), (w, h, d), 0.0, color, f"boundary {side}", None, "boundary")
            for side, (x, z), (w, d) in sides]


# -- reading ----------------------------------------------------------------------------------------

def read_level_file(path: Path) -> LevelSpec:
    """Read and validate a level file (UTF-8 TOML)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise LevelError(path, f"cannot read the level file: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise LevelError(path, f"not UTF-8 text (byte 0x{raw[e.start]:02x}); save the level as UTF-8",
                         line) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        line = int(m.group(1)) if m else None
        reason = re.sub(r"\s*\(at line \d+, column \d+\)", "", msg) or "invalid TOML"
        raise LevelError(path, f"invalid TOML: {reason}", line) from None
    return parse_level(data, source=path, base_dir=path.parent, text=text)


def parse_level(data: dict[str, Any], source: str | Path = "<dict>", base_dir: Path | None = None,
                text: str | None = None) -> LevelSpec:
    """Validate a level given as the dict tomllib returns; `text` (the file) locates error lines."""
    return _Parser(str(source), base_dir, text).level(data)


# -- validation ------------------------------------------------------------------------------------

_TOP = {"name", "description", "format", "ground", "start", "goal", "waypoints", "collision",
        "box", "cylinder", "mesh"}
_KEYS = {
    "ground": {"size", "center", "pattern", "cell", "colors", "boundary", "boundary_height"},
    "start": {"position", "heading"},
    "goal": {"center", "radius"},
    "waypoints": {"points", "radius"},
    "collision": {"min_height", "max_height"},
    "box": {"center", "size", "yaw", "color", "name"},
    "cylinder": {"center", "radius", "height", "sections", "color", "name"},
    "mesh": {"file", "position", "yaw", "scale", "up", "color", "name"},
}


class _Parser:
    """Checks one level dict; `where` strings like "box[2].size" name the offending key."""

    def __init__(self, source: str, base_dir: Path | None, text: str | None) -> None:
        self.source = source
        self.base_dir = base_dir
        self.lines = text.splitlines() if text is not None else None

    # errors -----------------------------------------------------------------------------------
    def fail(self, table: str | None, index: int | None, key: str | None, reason: str) -> LevelError:
        where = table or ""
        if index is not None:
            where += f"[{index + 1}]"
        if key:
            where = f"{where}.{key}" if where else key
        msg = f"{where}: {reason}" if where else reason
        return LevelError(self.source, msg, self._line(table, index, key))

    def _line(self, table: str | None, index: int | None, key: str | None) -> int | None:
        """The 1-based line of `key` in [table] (or the index-th [[table]]), when it can be found."""
        if self.lines is None:
            return None
        start = 0
        if table is not None:
            found = self._header(table, index)
            if found is None:
                return None
            if key is None:
                return found + 1
            start = found + 1
        if key:
            keypat = re.compile(rf"^\s*{re.escape(key)}\s*=")
            for i in range(start, len(self.lines)):
                if re.match(r"^\s*\[", self.lines[i]):
                    break
                if keypat.match(self.lines[i]):
                    return i + 1
        if key and table is not None:          # a sub-table such as [ground.extra]
            sub = re.compile(rf"^\s*\[\[?\s*{re.escape(table)}\s*\.\s*{re.escape(key)}\b")
            for i, line in enumerate(self.lines):
                if sub.match(line):
                    return i + 1
        return start if table is not None else None

    def _header(self, table: str, index: int | None) -> int | None:
        """0-based line of the [table] header, or of the index-th [[table]] header."""
        header = re.compile(rf"^\s*\[\[?\s*{re.escape(table)}\s*\]\]?\s*(#.*)?$")
        count = 0
        for i, line in enumerate(self.lines or ()):
            if header.match(line):
                if index is None or count == index:
                    return i
                count += 1
        return None

    # typed getters ----------------------------------------------------------------------------
    def number(self, d: dict, key: str, t: str | None, i: int | None, default: float | None = None, *,
               positive: bool = False, nonneg: bool = False, required: bool = False) -> float:
        if key not in d:
            if required:
                raise self.fail(t, i, None, f"missing required key '{key}'")
            return default  # type: ignore[return-value]
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(t, i, key, f"expected a number, got {_kind(v)}")
        v = float(v) if isinstance(v, float) or abs(v) <= 10 ** 308 else math.inf
        if not math.isfinite(v):
            raise self.fail(t, i, key, f"must be finite, got {v}")
        if abs(v) > MAX_MAGNITUDE:
            raise self.fail(t, i, key, f"must be within ±{MAX_MAGNITUDE:g}, got {v:g}")
        if positive and v <= 0:
            raise self.fail(t, i, key, f"must be > 0, got {v:g}")
        if nonneg and v < 0:
            raise self.fail(t, i, key, f"must be >= 0, got {v:g}")
        return v

    def vector(self, d: dict, key: str, t: str | None, i: int | None, lengths: tuple[int, ...],
               default: tuple | None = None, *, positive: bool = False, required: bool = False,
               unit: bool = False) -> tuple[float, ...]:
        if key not in d:
            if required:
                raise self.fail(t, i, None, f"missing required key '{key}'")
            return default  # type: ignore[return-value]
        v = d[key]
        want = " or ".join(str(n) for n in lengths)
        if not isinstance(v, list) or len(v) not in lengths:
            raise self.fail(t, i, key, f"expected an array of {want} numbers, got {_kind(v)}")
        out = []
        for x in v:
            if isinstance(x, bool) or not isinstance(x, int | float):
                raise self.fail(t, i, key, f"expected numbers, got {_kind(x)}")
            x = float(x) if isinstance(x, float) or abs(x) <= 10 ** 308 else math.inf
            if not math.isfinite(x):
                raise self.fail(t, i, key, f"values must be finite, got {x}")
            if abs(x) > MAX_MAGNITUDE:
                raise self.fail(t, i, key, f"values must be within ±{MAX_MAGNITUDE:g}, got {x:g}")
            if positive and x <= 0:
                raise self.fail(t, i, key, f"values must be > 0, got {x:g}")
            if unit and not 0.0 <= x <= 1.0:
                raise self.fail(t, i, key, f"colour components must be in [0, 1], got {x:g}")
            out.append(x)
        return tuple(out)

    def string(self, d: dict, key: str, t: str | None, i: int | None, default: str | None = None, *,
               choices: tuple[str, ...] | None = None, required: bool = False) -> str:
        if key not in d:
            if required:
                raise self.fail(t, i, None, f"missing required key '{key}'")
            return default  # type: ignore[return-value]
        v = d[key]
        if not isinstance(v, str):
            raise self.fail(t, i, key, f"expected a string, got {_kind(v)}")
        if choices and v not in choices:
            raise self.fail(t, i, key, f"must be one of {', '.join(choices)}, got {v!r}")
        return v

    def boolean(self, d: dict, key: str, t: str | None, i: int | None, default: bool) -> bool:
        if key not in d:
            return default
        v = d[key]
        if not isinstance(v, bool):
            raise self.fail(t, i, key, f"expected true or false, got {_kind(v)}")
        return v

    def table(self, data: dict, key: str, *, required: bool = False) -> dict | None:
        if key not in data:
            if required:
                raise self.fail(None, None, None, f"missing required table [{key}]")
            return None
        v = data[key]
        if not isinstance(v, dict):
            raise self.fail(None, None, key, f"expected a table [{key}], got {_kind(v)}")
        self.known(v, key, None)
        return v

    def tables(self, data: dict, key: str) -> list[dict]:
        if key not in data:
            return []
        v = data[key]
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.fail(None, None, key, f"expected [[{key}]] tables, got {_kind(v)}")
        for i, x in enumerate(v):
            self.known(x, key, i)
        return v

    def known(self, d: dict, t: str | None, i: int | None) -> None:
        allowed = _TOP if t is None else _KEYS[t]
        for k in d:
            if k not in allowed:
                hint = f" (known keys: {', '.join(sorted(allowed))})"
                raise self.fail(t, i, k, f"unknown key '{k}'{hint}")

    # the level -----------------------------------------------------------------------------------
    def level(self, data: dict) -> LevelSpec:
        if not isinstance(data, dict):
            raise self.fail(None, None, None, "a level must be a TOML table")
        self.known(data, None, None)
        fmt = self.number(data, "format", None, None, FORMAT_VERSION)
        if fmt != FORMAT_VERSION:
            raise self.fail(None, None, "format", f"unsupported level format {fmt:g} (this wipnav reads "
                                                  f"format {FORMAT_VERSION})")
        stem = Path(self.source).stem if self.source != "<dict>" else "level"
        name = self.string(data, "name", None, None, stem)
        description = self.string(data, "description", None, None, "")
        ground = self.ground(self.table(data, "ground", required=True))
        start = self.start(self.table(data, "start", required=True))
        g = self.table(data, "goal")
        goal = None if g is None else Goal(
            self.vector(g, "center", "goal", None, (2,), required=True),
            self.number(g, "radius", "goal", None, positive=True, required=True))
        w = self.table(data, "waypoints") or {}
        points = w.get("points", [])
        if not isinstance(points, list):
            raise self.fail("waypoints", None, "points",
                            f"expected an array of [x, z] points, got {_kind(points)}")
        pts = tuple(self.vector({"points": p}, "points", "waypoints", None, (2,)) for p in points)
        waypoints = Waypoints(pts, self.number(w, "radius", "waypoints", None, 0.75, positive=True))
        c = self.table(data, "collision") or {}
        collision = Collision(self.number(c, "min_height", "collision", None, 0.05, nonneg=True),
                              self.number(c, "max_height", "collision", None, 1.8, positive=True))
        if collision.max_height <= collision.min_height:
            raise self.fail("collision", None, "max_height", "must be greater than min_height")
        obstacles: list[Obstacle] = []
        obstacles += [self.box(b, i) for i, b in enumerate(self.tables(data, "box"))]
        obstacles += [self.cylinder(b, i) for i, b in enumerate(self.tables(data, "cylinder"))]
        obstacles += [self.mesh(b, i) for i, b in enumerate(self.tables(data, "mesh"))]
        spec = LevelSpec(name, description, self.source, ground, start, goal, waypoints, collision,
                         tuple(obstacles))
        self.inside_ground(spec)
        return spec

    def ground(self, g: dict) -> Ground:
        t = "ground"
        size = self.vector(g, "size", t, None, (2,), positive=True, required=True)
        center = self.vector(g, "center", t, None, (2,), (0.0, 0.0))
        pattern = self.string(g, "pattern", t, None, "checker", choices=PATTERNS)
        cell = self.number(g, "cell", t, None, 1.0, positive=True)
        colors = GROUND_COLORS
        if "colors" in g:
            cs = g["colors"]
            if not isinstance(cs, list) or len(cs) != 2:
                raise self.fail(t, None, "colors", f"expected two [r, g, b] colours, got {_kind(cs)}")
            colors = tuple(self.vector({"colors": c}, "colors", t, None, (3,), unit=True) for c in cs)
        boundary = self.boolean(g, "boundary", t, None, True)
        bh = self.number(g, "boundary_height", t, None, 0.4, positive=True)
        return Ground(size, center, pattern, cell, colors, boundary, bh)  # type: ignore[arg-type]

    def start(self, s: dict) -> Start:
        pos = self.vector(s, "position", "start", None, (2,), required=True)
        heading = self.number(s, "heading", "start", None, 0.0)
        return Start(pos, math.radians(heading))  # type: ignore[arg-type]

    def _center(self, d: dict, t: str, i: int, half_height: float) -> tuple[float, float, float]:
        c = self.vector(d, "center", t, i, (2, 3), required=True)
        return (c[0], half_height, c[1]) if len(c) == 2 else c  # type: ignore[return-value]

    def _common(self, d: dict, t: str, i: int) -> dict:
        return {"color": self.vector(d, "color", t, i, (3,), DEFAULT_COLORS[t], unit=True),
                "name": self.string(d, "name", t, i, f"{t}[{i + 1}]"),
                "line": self._line(t, i, None)}

    def box(self, d: dict, i: int) -> Box:
        size = self.vector(d, "size", "box", i, (3,), positive=True, required=True)
        center = self._center(d, "box", i, size[1] / 2)
        yaw = math.radians(self.number(d, "yaw", "box", i, 0.0))
        return Box(center, size, yaw, **self._common(d, "box", i))  # type: ignore[arg-type]

    def cylinder(self, d: dict, i: int) -> Cylinder:
        t = "cylinder"
        radius = self.number(d, "radius", t, i, positive=True, required=True)
        height = self.number(d, "height", t, i, positive=True, required=True)
        sections = self.number(d, "sections", t, i, 32.0)
        if sections != int(sections) or not 6 <= sections <= 256:
            raise self.fail(t, i, "sections", f"must be a whole number in [6, 256], got {sections:g}")
        center = self._center(d, t, i, height / 2)
        return Cylinder(center, radius, height, int(sections), **self._common(d, t, i))

    def mesh(self, d: dict, i: int) -> Mesh:
        t = "mesh"
        file = self.string(d, "file", t, i, required=True)
        path = Path(file)
        if not path.is_absolute():
            path = (self.base_dir or Path.cwd()) / path
        if not path.is_file():
            raise self.fail(t, i, "file", f"mesh file not found: {path}")
        position = self.vector(d, "position", t, i, (2, 3), (0.0, 0.0))
        yaw = math.radians(self.number(d, "yaw", t, i, 0.0))
        if "scale" in d and isinstance(d["scale"], int | float) and not isinstance(d["scale"], bool):
            s = self.number(d, "scale", t, i, positive=True)
            scale = (s, s, s)
        else:
            scale = self.vector(d, "scale", t, i, (3,), (1.0, 1.0, 1.0), positive=True)
        up = self.string(d, "up", t, i, "y", choices=("y", "z"))
        return Mesh(path.resolve(), position, yaw, scale, up, **self._common(d, t, i))  # type: ignore[arg-type]

    def inside_ground(self, spec: LevelSpec) -> None:
        """Start, goal and waypoints must lie on the ground."""
        lo = np.subtract(spec.ground.center, np.divide(spec.ground.size, 2))
        hi = np.add(spec.ground.center, np.divide(spec.ground.size, 2))

        def on_ground(p: tuple[float, float]) -> bool:
            return bool(np.all(np.asarray(p) >= lo) and np.all(np.asarray(p) <= hi))

        if not on_ground(spec.start.position):
            extent = f"x in [{lo[0]:g}, {hi[0]:g}], z in [{lo[1]:g}, {hi[1]:g}]"
            where = list(spec.start.position)
            raise self.fail("start", None, "position", f"{where} is off the ground ({extent})")
        if spec.goal is not None and not on_ground(spec.goal.center):
            raise self.fail("goal", None, "center", f"{list(spec.goal.center)} is off the ground")
        for p in spec.waypoints.points:
            if not on_ground(p):
                raise self.fail("waypoints", None, "points", f"waypoint {list(p)} is off the ground")


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, int | float):
        return f"a number ({v})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, list):
        return f"an array of {len(v)}"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__
