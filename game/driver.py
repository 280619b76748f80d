"""`SimDriver`: the simulation behind the window (a game.app driver), driven by the keyboard.

    from game.app import run
    from game.driver import SimDriver
    from game.level import load_level
    run(SimDriver(load_level("demo")), width=1280, height=720)       # what `wipnav play` does

One Simulation of one character on the level, fed by a source (the virtual performer by default,
so it plays with no hardware; a recording; a live OpenNI2 sensor). With the performer, keys drive
it as a user in front of the sensor would move (performer.command):

| key              | the performer                                   |
|------------------|-------------------------------------------------|
| W                | walks in place (again: stops)                   |
| F                | runs in place (again: back to walking)          |
| S                | stops and stands                                |
| LEFT / RIGHT     | turns the torso 15 degrees left / right         |
| C                | turns the torso back to the front               |
| UP / DOWN        | steps faster / slower (cadence +-0.2 steps/s)   |
| V / shift+V      | waves the right / left hand (3 s)               |
| J                | jumps (the character jumps: docs/actions.md)    |
| K / shift+K      | kicks with the right / left leg                 |
| A                | autopilot on/off: walks and steers the torso toward the level's waypoints (game.scenario.Pilot) |

The app's own keys (pause, single step, restart, switch level, quit) are handled by game.app;
restart and switching level start a new simulation with a fresh source. The HUD shows the state,
target and achieved speed, cadence, the contact thresholds, the source, the last gesture event and
the last action the character played.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from components.action import Action
from components.character import Character
from components.contact import Contact
from components.gesture import Stepping
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose
from components.sensor import SensorInput
from components.skeleton import Skeleton
from components.splice import Gait
from game.character import default_character
from game.config import SimConfig

if TYPE_CHECKING:
    from collections.abc import Callable

    from game.character import CharacterSpec
    from game.level import Level
    from game.render.snapshot import RenderSnapshot
    from game.simulation import Simulation

TRAIL_STEP = 0.1           # m between trail points
TRAIL_CAPACITY = 2000      # points kept (the renderer draws the last 2000)
KEY_HELP = "W walk  F run  S stop  LEFT/RIGHT torso  C centre  UP/DOWN cadence  V wave  J jump  K kick  A autopilot"

# key name (game.render.keys.key_name) -> performer command (name, args, params)
PERFORMER_KEYS: dict[str, tuple[str, tuple, dict]] = {
    "s": ("stop", (), {}),
    "left": ("turn", (1,), {}),
    "right": ("turn", (-1,), {}),
    "c": ("turn", (0,), {}),
    "up": ("faster", (), {}),
    "down": ("slower", (), {}),
    "v": ("wave", (), {"side": "right", "duration": 3.0}),
    "shift+v": ("wave", (), {"side": "left", "duration": 3.0}),
    "j": ("jump", (), {}),
    "k": ("kick", (), {"foot": "right"}),
    "shift+k": ("kick", (), {"foot": "left"}),
}


def action_line(name: str, foot: str, t: float, playing: bool) -> str:
    """The HUD's line for the last action the character played (docs/actions.md)."""
    return f"last action: {name}{f' ({foot})' if foot else ''} at {t:.1f} s" + ("   [playing]" if playing else "")


def hud_cadence(nav: Navigation, stepping: Stepping) -> float:
    """The cadence the HUD shows: the navigation's while walking, else the stepping's (0 unless the
    user stepped within the last T: systems.gesture.stepping_cadence), NaN (shown as "-") if none."""
    if nav.active:
        return nav.cadence
    return stepping.cadence if stepping.cadence > 0 else math.nan

class SimDriver:
    """A Simulation as a game.app driver (module docstring).

    level:     the level played
    source:    a source spec (game.sensor.sources.open_source): "performer", "performer:SEED",
               "replay:FILE", "openni"; opened afresh on every restart
    config:    SimConfig (defaults if None)
    autopilot: start with the autopilot on (the performer walks, the pilot steers)
    character: the CharacterSpec to walk (None: the default character)
    setup:     called with every new Simulation before it ticks (e.g. game.commands.run.vmc_setup:
               stream the character over VMC)
    gestures:  more gesture systems by name or MODULE:CLASS (game.gestures), built afresh on every restart
    options:   keyword options of the source (e.g. the performer's timeline, noise)
    """

    def __init__(self, level: Level, source: str = "performer", *, config: SimConfig | None = None,
                 autopilot: bool = False, character: CharacterSpec | None = None,
                 setup: Callable[[Simulation], None] | None = None, gestures: tuple[str, ...] = (),
                 **options: Any) -> None:
        self.setup = setup
        self.gestures = tuple(gestures)
        self.source_spec = source
        self.character = character
        self.options = options
        self.config = config or SimConfig()
        self.autopilot = autopilot
        self.sim: Simulation | None = None
        self.level = level
        self.restart()

    # -- driver contract -----------------------------------------------------------------------
    def restart(self) -> None:
        """A new simulation of the level with a freshly opened source."""
        from game.gestures import load_gestures
        from game.sensor.sources import open_source
        from game.simulation import Simulation

        self.close()
        self.source = open_source(self.source_spec, **self.options)
        self.sim = Simulation(self.source, character=self.character, level=self.level, config=self.config,
                              gestures=load_gestures(self.gestures, self.config.actions.gestures))
        if self.setup is not None:
            self.setup(self.sim)
        self.rig = self.character or default_character()      # what the skinned body is fitted to
        self.trail = [self.sim.locomotion.position.copy()]
        self.last_event = ""
        self.pilot = None
        if self.autopilot:
            self._pilot_on()

    def switch_level(self, level: Level) -> None:
        self.level = level
        self.restart()

    def tick(self, dt: float) -> None:
        sim = self.sim
        sim.tick(dt)
        loc = sim.locomotion
        if self.pilot is not None:
            self.pilot.update(sim.t, loc.position, loc.heading, loc.speed)
        for e in sim.events():
            if e.kind != "step":
                self.last_event = f"{e.name} {e.kind} at {e.t:.1f} s"
        if np.linalg.norm((loc.position - self.trail[-1])[[0, 2]]) > TRAIL_STEP:
            self.trail.append(loc.position.copy())
            del self.trail[: max(0, len(self.trail) - TRAIL_CAPACITY)]

    def on_key(self, symbol: int, modifiers: int) -> bool:
        """pyglet keys -> `press(name)`."""
        from game.render.keys import key_name

        return self.press(key_name(symbol, modifiers))

    def snapshot(self) -> RenderSnapshot:
        from game.render.snapshot import HudInfo, from_components

        g = self.sim.get
        nav, stepping = g(Navigation), g(Stepping)
        hud = HudInfo(cadence=hud_cadence(nav, stepping), time=self.sim.t, text=self.hud_text())
        return from_components(g(Skeleton), g(GlobalPose), g(Character), g(Contact), g(Locomotion),
                               trail=np.array(self.trail), sensor=g(SensorInput).raw, hud=hud, gait=g(Gait),
                               rig=self.rig)

    # -- keyboard ------------------------------------------------------------------------------
    @property
    def steerable(self) -> bool:
        """The source takes commands (the virtual performer)."""
        return hasattr(self.source, "command")

    def press(self, name: str) -> bool:
        """Act on a key by name ("w", "left", "shift+v"; module docstring); True if it was used."""
        if not self.steerable:
            return False
        performer = self.source
        mode = getattr(performer, "mode", "stand")
        if name == "w":
            performer.command("stop" if mode == "walk" else "walk")
        elif name == "f":
            performer.command("walk" if mode == "run" else "run")
        elif name == "a":
            if self.pilot is None:
                self._pilot_on()
            else:
                self.pilot = None
                self.autopilot = False
                performer.command("turn", 0)
        elif name in PERFORMER_KEYS:
            command, args, params = PERFORMER_KEYS[name]
            performer.command(command, *args, **params)
            if command == "turn":                      # steering by hand takes over from the autopilot
                self.pilot = None
                self.autopilot = False
        else:
            return False
        return True

    def _pilot_on(self) -> None:
        from game.scenario import Pilot

        if not self.steerable:
            return
        loc = self.config.locomotion
        dz = loc.dead_zone_deg if loc.heading_mode == "rate" else loc.absolute_dead_zone_deg
        self.pilot = Pilot(self.level, self.source, heading_mode=loc.heading_mode, dead_zone_deg=dz,
                           start=self.sim.locomotion.position, radius=loc.radius)
        self.autopilot = True
        if getattr(self.source, "mode", "stand") == "stand":
            self.source.command("walk")

    # -- HUD -----------------------------------------------------------------------------------
    def hud_text(self) -> str:
        lines = []
        src = self.source
        if self.steerable:
            state = getattr(src, "state", {}) or {}
            mode = getattr(src, "mode", "stand")
            cadence = float(state.get("cadence", math.nan))
            torso = math.degrees(state.get("torso_yaw", 0.0) - state.get("heading", 0.0))
            doing = {"walk": f"walking in place ({cadence:.1f} steps/s)",
                     "run": f"running in place ({cadence:.1f} steps/s)"}
            lines.append(f"{src.name}: {doing.get(mode, 'standing')}, torso {torso:+.0f} deg"
                         + ("   autopilot ON" if self.pilot is not None else ""))
            lines.append(KEY_HELP)
        else:
            ended = "   (ended: R restarts)" if getattr(src, "finished", False) else ""
            lines.append(f"source {getattr(src, 'name', self.source_spec)}{ended}")
        if self.last_event:
            lines.append(f"last gesture event: {self.last_event}")
        action = self.sim.get(Action)
        if action.last:
            lines.append(action_line(action.last, action.last_foot, action.last_t, action.playing))
        return "\n".join(lines)

    def close(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None
