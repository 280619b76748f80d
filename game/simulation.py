"""`Simulation`: the Python API for scripted, headless runs (and what the window drives).

    from game.simulation import Simulation
    from game.sensor.sources import open_source

    with Simulation(open_source("performer:7"), level="corridor") as sim:
        sim.run(10.0)                                  # 10 s at the default 30 Hz
        print(sim.locomotion.position, sim.events())

One Simulation owns one esper world (a uniquely named one), so several simulations never share
state; `close()` deletes it. Characters are entities; the first one added is the default for the
convenience properties. Gesture plug-ins (subclasses of systems.gesture.GestureSystem) are passed
as `gestures=[...]` or added later with `add_system`.
"""

from __future__ import annotations

import gc
from pathlib import Path
from typing import Any, TypeVar, TYPE_CHECKING

import esper
import numpy as np

from components.gesture import GestureEvent, Gestures
from components.locomotion import Locomotion
from game.character import CharacterSpec, default_character
from game.clock import Clock
from game.config import SimConfig
from game.world import character_components, default_systems, new_world_name, stage_priority

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

T = TypeVar("T")
MAX_DT = 0.2           # ticks longer than this are clamped (Minecraft's min(dt, 0.2))


class Simulation:
    """A world with one or more characters, ticked with a given dt.

    source:    the sensor source of the first character (None: add characters later)
    character: a CharacterSpec, or None for the default character
    level:     a game.level Level, a shipped level's name, a path, or None (open ground)
    config:    SimConfig (defaults if None)
    gestures:  extra gesture systems (run after walking/running in place)
    final_pose: run the last stage, foot locking (FootLockSystem: the shown legs' foot locks and
               IK, and GlobalPose, which it alone writes). Nothing a gesture, the splice or
               locomotion reads comes from it, so a run that measures only motion and events
               (game.analysis) leaves it out: without it GlobalPose stays the rest pose
    """

    def __init__(self, source=None, *, character: CharacterSpec | None = None, level: Any = None,
                 config: SimConfig | None = None, gestures: Iterable[esper.Processor] = (),
                 position: np.ndarray | None = None, heading: float | None = None,
                 name: str | None = None, final_pose: bool = True) -> None:
        self.config = config or SimConfig()
        self.level = _as_level(level)
        self.clock = Clock()
        self.name = name or new_world_name()
        self._stage_counts: dict[str, int] = {}
        self._previous_world = esper.current_world
        self._closed = False
        self.entities: list[int] = []
        self.sources: list[Any] = []
        self._default_character = character
        with self._in_world():
            for system in default_systems(self.clock, self.config, self.level, final_pose):
                self._add(system)
            for g in gestures:
                self._add(g)
        if source is not None:
            self.add_character(source, character, position=position, heading=heading)

    # -- building --------------------------------------------------------------------------------
    def add_character(self, source, character: CharacterSpec | None = None, *,
                      position: np.ndarray | None = None, heading: float | None = None) -> int:
        """Add a character driven by `source`; returns its entity id."""
        spec = character or self._default_character or default_character()
        if self._default_character is None:
            self._default_character = spec
        if position is None:
            position = self.level.start_position if self.level is not None else np.zeros(3)
        if heading is None:
            heading = self.level.start_heading if self.level is not None else 0.0
        with self._in_world():
            ent = esper.create_entity(*character_components(spec, source, self.config, position, heading))
        self.entities.append(ent)
        self.sources.append(source)
        return ent

    def add_system(self, system: esper.Processor, stage: str | None = None) -> None:
        """Add a processor in a stage of game.world.SYSTEM_ORDER (default: its `stage` attribute,
        else "gesture"); within a stage, systems run in the order they were added."""
        self._add(system, stage)

    def _add(self, system: esper.Processor, stage: str | None = None) -> None:
        stage = stage or getattr(system, "stage", "gesture")
        if getattr(system, "clock", None) is not None and hasattr(system, "name") and stage == "gesture":
            system.clock = self.clock         # plug-in gestures share the simulation's clock
            configure = getattr(system, "configure", None)
            if callable(configure):
                configure(self.config)        # ... and its settings (systems.gesture.GestureSystem.configure)
        index = self._stage_counts.get(stage, 0)
        self._stage_counts[stage] = index + 1
        with self._in_world():
            esper.add_processor(system, priority=stage_priority(stage, index))

    # -- running -----------------------------------------------------------------------------------
    def tick(self, dt: float | None = None) -> None:
        """Advance one tick of dt seconds (default config.dt; clamped to 0.2 s).

        Python's cyclic garbage collector is paused for the tick and resumed after it (left as the
        caller had it), so its collections fall between ticks; reference cycles made in a tick are
        collected after it."""
        dt = self.config.dt if dt is None else float(dt)
        if not dt > 0:
            raise ValueError(f"dt must be positive, not {dt}")
        # A tick of N characters holds O(N) short-lived objects at once (the batched systems'
        # views and rows). With the collector on, at N=1000 they set off ~29 young collections a
        # tick, each promoting the temporaries still alive, and the old generation filled with them:
        # a full collection (~150 ms, walking every object of the world) every ~4 ticks, 11% of the
        # tick (docs/performance.md). Paused, the temporaries die by their reference counts before
        # the next young collection, which finds only what outlives the tick.
        collecting = gc.isenabled()
        if collecting:
            gc.disable()
        try:
            with self._in_world():
                esper.process(min(dt, MAX_DT))
        finally:
            if collecting:
                gc.enable()

    def run(self, seconds: float, dt: float | None = None,
            on_tick: Callable[[Simulation], bool | None] | None = None) -> int:
        """Tick for `seconds` of simulated time; `on_tick(sim)` returning True stops early.

        Also stops when every source is finished (a recording played to its end). Returns ticks run.
        """
        dt = self.config.dt if dt is None else float(dt)
        n = int(round(seconds / dt))
        done = 0
        for _ in range(n):
            self.tick(dt)
            done += 1
            if on_tick is not None and on_tick(self):
                break
            if self.sources and all(getattr(s, "finished", False) for s in self.sources):
                break
        return done

    @property
    def t(self) -> float:
        """Time of the last tick (s)."""
        return self.clock.t

    @property
    def ticks(self) -> int:
        return self.clock.tick

    # -- reading -----------------------------------------------------------------------------------
    def get(self, component: type[T], entity: int | None = None) -> T:
        """A component of a character (the first one by default)."""
        ent = self.entities[0] if entity is None else entity
        with self._in_world():
            return esper.component_for_entity(ent, component)

    def events(self, entity: int | None = None) -> list[GestureEvent]:
        """This tick's gesture events."""
        return list(self.get(Gestures, entity).events)

    @property
    def locomotion(self) -> Locomotion:
        return self.get(Locomotion)

    def components(self, entity: int | None = None) -> dict[str, Any]:
        """All components of a character by class name (for exploration and traces)."""
        ent = self.entities[0] if entity is None else entity
        with self._in_world():
            return {type(c).__name__: c for c in esper.components_for_entity(ent)}

    # -- lifetime ------------------------------------------------------------------------------------
    def close(self) -> None:
        """Close the sources and delete the world (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for s in self.sources:
            close = getattr(s, "close", None)
            if close is not None:
                close()
        if esper.current_world == self.name:
            esper.switch_world("default" if self._previous_world == self.name else self._previous_world)
        if self.name in esper.list_worlds():
            esper.delete_world(self.name)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _in_world(self) -> _WorldScope:
        return _WorldScope(self.name)


class _WorldScope:
    """Switch esper to a world for a block and back to whichever was current before."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.previous = "default"

    def __enter__(self) -> None:
        self.previous = esper.current_world
        if self.previous != self.name:
            esper.switch_world(self.name)

    def __exit__(self, *exc: object) -> None:
        if esper.current_world != self.previous:
            esper.switch_world(self.previous)


def _as_level(level: Any):
    if level is None:
        return None
    if isinstance(level, (str, Path)):
        from game.level.level import load_level

        return load_level(level)
    return level
