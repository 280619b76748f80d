"""`Level`: a validated level with its obstacle meshes, footprints and collision queries.

Positions in this API are world points (3,) or (N, 3) (metres, +Y up); collision works in the
ground plane, so the y of a position and of a displacement pass through unchanged (the character
stays on flat ground). See `game.level.collision` for the model and `docs/levels.md` for the format.
"""

from __future__ import annotations

import hashlib
import logging
import os
import zipfile
from dataclasses import dataclass
from functools import cached_property
from importlib import util
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from game.errors import LevelError
from game.level import collision
from game.level.format import LevelSpec, Mesh, Obstacle, boundary_boxes, parse_level, read_level_file
from game.paths import asset, cache_dir

if TYPE_CHECKING:
    import trimesh

log = logging.getLogger(__name__)

CHARACTER_RADIUS = 0.25   # m: half a shoulder width (about 0.2 m for an adult) plus a hand's margin
LEVELS_DIR = asset("levels")


@dataclass(frozen=True, eq=False)
class Level:
    """A level ready to play.

    spec:       the validated file contents (name, ground, start, goal, waypoints, obstacles)
    obstacles:  the spec's obstacles, then the ground's boundary kerbs (if enabled)
    footprints: convex (n, 2) [x, z] polygons that block the character
    owner:      (len(footprints),) the obstacle index each footprint belongs to
    polygons:   the footprints stacked for the vectorised queries
    meshes:     (one per obstacle) world-space trimesh meshes: drawn, and the source of the
                footprints; built on first use (a headless run from cached footprints never
                imports trimesh, which is a third of start-up)
    """

    spec: LevelSpec
    obstacles: tuple[Obstacle, ...]
    footprints: tuple[np.ndarray, ...]
    owner: np.ndarray
    polygons: collision.Polygons

    @cached_property
    def meshes(self) -> tuple[trimesh.Trimesh, ...]:
        from game.level.geometry import obstacle_mesh

        return tuple(obstacle_mesh(ob) for ob in self.obstacles)

    # -- facts ---------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def description(self) -> str:
        return self.spec.description

    @property
    def start_position(self) -> np.ndarray:
        """(3,) the start point on the ground."""
        x, z = self.spec.start.position
        return np.array([x, 0.0, z])

    @property
    def start_heading(self) -> float:
        """Radians; 0 faces +Z, positive turns +Z toward +X."""
        return self.spec.start.heading

    @property
    def waypoints(self) -> np.ndarray:
        """(W, 3) waypoints on the ground, in order (W may be 0)."""
        pts = np.array(self.spec.waypoints.points, dtype=float).reshape(-1, 2)
        return np.stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]], axis=1)

    @property
    def goal_center(self) -> np.ndarray | None:
        if self.spec.goal is None:
            return None
        x, z = self.spec.goal.center
        return np.array([x, 0.0, z])

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Ground rectangle: (x_min, z_min), (x_max, z_max)."""
        g = self.spec.ground
        half = np.asarray(g.size) / 2
        return np.asarray(g.center) - half, np.asarray(g.center) + half

    # -- collision -----------------------------------------------------------------------------
    def move(self, position: np.ndarray, displacement: np.ndarray, radius: float = CHARACTER_RADIUS
             ) -> tuple[np.ndarray, bool, np.ndarray]:
        """Move a character (a disc of `radius` on the ground) by `displacement`, continuously.

        Returns (new_position (3,), collided, normal (3,)): it stops at an obstacle or slides along
        it; normal is the last contact's unit normal (pointing away from the obstacle; zero if none).
        """
        p, c, n = self.move_many(np.reshape(position, (1, 3)), np.reshape(displacement, (1, 3)), radius)
        return p[0], bool(c[0]), n[0]

    def move_many(self, positions: np.ndarray, displacements: np.ndarray,
                  radius: float | np.ndarray = CHARACTER_RADIUS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`move` for N characters at once: (N, 3), (N, 3), radius scalar or (N,)."""
        pos = np.asarray(positions, dtype=float).reshape(-1, 3)
        disp = np.asarray(displacements, dtype=float).reshape(-1, 3)
        new2, collided, n2 = collision.move(pos[:, [0, 2]], disp[:, [0, 2]], radius, self.polygons)
        out = pos + disp
        out[:, 0], out[:, 2] = new2[:, 0], new2[:, 1]
        normal = np.zeros_like(out)
        normal[:, 0], normal[:, 2] = n2[:, 0], n2[:, 1]
        return out, collided, normal

    def penetration(self, position: np.ndarray, radius: float = CHARACTER_RADIUS) -> float:
        """How deep (m) a character at `position` overlaps an obstacle (0 when clear)."""
        return float(self.penetration_many(np.reshape(position, (1, 3)), radius)[0])

    def penetration_many(self, positions: np.ndarray, radius: float | np.ndarray = CHARACTER_RADIUS
                         ) -> np.ndarray:
        pos = np.asarray(positions, dtype=float).reshape(-1, 3)
        return collision.penetration(pos[:, [0, 2]], radius, self.polygons)

    def clearance(self, positions: np.ndarray) -> np.ndarray:
        """Signed distance (m) from ground points (3,) or (N, 3) to the nearest footprint (< 0 inside)."""
        pos = np.asarray(positions, dtype=float)
        flat = pos.reshape(-1, 3)
        sd, _ = collision.signed_distance(flat[:, [0, 2]], self.polygons)
        out = sd.min(axis=1) if sd.shape[1] else np.full(len(flat), np.inf)
        return out.reshape(pos.shape[:-1])

    def obstacle_at(self, position: np.ndarray, radius: float = 0.0) -> Obstacle | None:
        """The obstacle a disc at `position` overlaps most, or None."""
        p = np.asarray(position, dtype=float).reshape(1, 3)[:, [0, 2]]
        sd, _ = collision.signed_distance(p, self.polygons)
        if sd.shape[1] == 0 or sd.min() >= radius:
            return None
        return self.obstacles[int(self.owner[int(np.argmin(sd[0]))])]

    def in_goal(self, position: np.ndarray) -> bool:
        """Whether a ground point is inside the goal region (False when the level has no goal)."""
        return bool(self.in_goal_many(np.reshape(position, (1, 3)))[0])

    def in_goal_many(self, positions: np.ndarray) -> np.ndarray:
        pos = np.asarray(positions, dtype=float).reshape(-1, 3)
        if self.spec.goal is None:
            return np.zeros(len(pos), dtype=bool)
        d = pos[:, [0, 2]] - np.asarray(self.spec.goal.center)
        return np.einsum("nj,nj->n", d, d) <= self.spec.goal.radius ** 2


def build_level(spec: LevelSpec, cache: bool = True) -> Level:
    """Meshes, footprints and checks for a parsed level (start/goal/waypoints not inside obstacles).

    The footprints are cached in paths.cache_dir() under a key of the obstacles, the collision
    band, the mesh files' contents, the installed trimesh and FOOTPRINT_VERSION; an unreadable entry
    is ignored and rebuilt. With a cache hit the meshes wait until something draws them."""
    obstacles: tuple[Obstacle, ...] = spec.obstacles
    if spec.ground.boundary:
        obstacles = obstacles + tuple(boundary_boxes(spec.ground))
    entry = cache_dir() / f"footprints-{_footprint_key(spec, obstacles)}.npz" if cache else None
    found = _load_footprints(entry) if entry is not None else None
    meshes = None
    if found is None:
        from game.level.geometry import footprints, obstacle_mesh

        meshes = tuple(obstacle_mesh(ob) for ob in obstacles)
        prints, owner = [], []
        for i, mesh in enumerate(meshes):
            for fp in footprints(mesh, spec.collision):
                prints.append(fp)
                owner.append(i)
        found = (prints, owner)
        if entry is not None:
            _save_footprints(entry, prints, owner)
    prints, owner = found
    level = Level(spec, obstacles, tuple(prints), np.array(owner, dtype=int), collision.stack_polygons(prints))
    if meshes is not None:
        level.__dict__["meshes"] = meshes       # made already: the cached property's slot
    _check_placement(level)
    return level


FOOTPRINT_VERSION = 1     # bump when geometry.footprints or the cache layout changes


def _footprint_key(spec: LevelSpec, obstacles: tuple[Obstacle, ...]) -> str:
    """What the footprints depend on: the obstacles (their repr: frozen dataclasses of numbers and
    names), the collision band, each mesh file's bytes, and the installed trimesh (its
    tessellation): its package file's path, size and time, which an upgrade changes (0.5 ms;
    importlib.metadata.version takes ~40 ms, a twentieth of the start-up)."""
    h = hashlib.sha256(repr((FOOTPRINT_VERSION, spec.collision, obstacles)).encode())
    spec_tm = util.find_spec("trimesh")
    if spec_tm is not None and spec_tm.origin:
        st = os.stat(spec_tm.origin)
        h.update(f"{spec_tm.origin}:{st.st_size}:{st.st_mtime_ns}".encode())
    for ob in obstacles:
        if isinstance(ob, Mesh):
            try:
                h.update(hashlib.sha256(Path(ob.file).read_bytes()).digest())
            except OSError:
                h.update(b"unreadable")     # the build then reports the file
    return h.hexdigest()[:40]


def _load_footprints(entry: Path) -> tuple[list[np.ndarray], list[int]] | None:
    if not entry.is_file():
        return None
    try:
        with np.load(entry, allow_pickle=False) as z:
            points, sizes, owner = z["points"], z["sizes"], z["owner"]
        if points.ndim != 2 or points.shape[1] != 2 or sizes.sum() != len(points) or len(sizes) != len(owner):
            raise ValueError("inconsistent arrays")
        return list(np.split(points, np.cumsum(sizes)[:-1])) if len(sizes) else [], owner.tolist()
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        log.info("ignoring unreadable cache entry %s (%s)", entry, e)
        return None


def _save_footprints(entry: Path, prints: list[np.ndarray], owner: list[int]) -> None:
    tmp = entry.with_name(f"{entry.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, points=np.concatenate(prints) if prints else np.zeros((0, 2)),
                     sizes=np.array([len(p) for p in prints], dtype=int), owner=np.array(owner, dtype=int))
        os.replace(tmp, entry)
    except OSError as e:
        log.info("could not write cache entry %s (%s)", entry, e)


def _check_placement(level: Level) -> None:
    spec = level.spec
    checks = [("start.position", level.start_position)]
    if spec.goal is not None:
        checks.append(("goal.center", level.goal_center))
    checks += [(f"waypoints.points[{i + 1}]", w) for i, w in enumerate(level.waypoints)]
    for where, point in checks:
        ob = level.obstacle_at(point)
        if ob is not None:
            raise LevelError(spec.source, f"{where}: {list(np.round(point[[0, 2]], 3))} is inside {ob.name}",
                             getattr(ob, "line", None))


def shipped_levels() -> list[str]:
    """Names of the levels in assets/levels, sorted."""
    return sorted(p.stem for p in LEVELS_DIR.glob("*.toml"))


def level_path(name_or_path: str | Path) -> Path:
    """A shipped level's file by name, or the given path (LevelError if neither exists)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists() or "/" in str(name_or_path):
        if not path.is_file():
            raise LevelError(path, "no such level file")
        return path
    shipped = LEVELS_DIR / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise LevelError(str(name_or_path), f"no such level; shipped levels: {', '.join(shipped_levels())}")


def load_level(name_or_path: str | Path) -> Level:
    """Load a shipped level by name (e.g. "corridor") or a level file by path."""
    return build_level(read_level_file(level_path(name_or_path)))


def level_from_dict(data: dict, source: str = "<dict>", base_dir: Path | None = None) -> Level:
    """Build a level from a dict shaped like the TOML file (for scripts and tests)."""
    return build_level(parse_level(data, source=source, base_dir=base_dir))


__all__ = ["CHARACTER_RADIUS", "Level", "build_level", "level_from_dict", "level_path", "load_level",
           "shipped_levels"]
