"""`wipnav play`: the game window (or, with no screen, the demo scenario run headless)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from game.commands.run import BODY_CHOICES, BODY_HELP, CHARACTER_HELP, VMC_HELP

if TYPE_CHECKING:
    import argparse

HELP = "play a level in a window, walking in place (the virtual performer by default: no sensor needed)"
DESCRIPTION = """Play a level: the character walks where you walk in place.

  wipnav play                                  the demo level, the virtual performer on the keyboard
  wipnav play --level curve --autopilot        the performer walks and steers itself round the bend
  wipnav play --source replay:session.wnr      a recording drives the character
  wipnav play --source openni                  a live depth sensor (OpenNI2 + NiTE2)
  wipnav play --source vmc:39540 --vmc 39539   a VMC tracker in, the character out to a VMC app
  wipnav play --frames 150 --screenshot x.png  150 frames, save the last one, exit
  wipnav play --headless --frames 150 --screenshot x.png    the same through EGL, no display
  wipnav play --body capsules                  the debug figure (capsules) instead of the skinned body

Keys (performer): W walk in place / stop, F run in place, S stop, LEFT/RIGHT turn the torso,
C torso to the front, UP/DOWN cadence, V / shift+V wave right / left, J jump, K / shift+K kick
with the right / left leg, A autopilot. --gesture NAME|MODULE:CLASS (repeatable) runs a gesture
system of your own too (`wipnav gestures` lists the installed ones).
Window: P or space pause, . single step, R restart, N or 1-9 switch level, Esc quit.

With no display (DISPLAY and WAYLAND_DISPLAY unset) and no --headless, play runs the demo
scenario headless instead (wipnav run demo) and names the folder it wrote (--out, default
runs/demo); --frames renders through EGL instead."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--level", metavar="NAME|PATH", help="a shipped level's name or a level file (default demo)")
    parser.add_argument("--source", default="performer", metavar="SPEC",
                        help="performer[:SEED] (default), replay:FILE, openni[:URI] or vmc:[HOST:]PORT (a VMC "
                             "tracker sending to this port)")
    parser.add_argument("--frames", type=int, metavar="N", help="run N frames, then exit")
    parser.add_argument("--screenshot", metavar="PNG", help="with --frames: save the last frame")
    parser.add_argument("--video", metavar="FILE", help="with --frames: save every frame as .gif or .mp4")
    parser.add_argument("--headless", action="store_true", help="render through EGL with no display (needs --frames)")
    parser.add_argument("--size", default="1280x720", metavar="WxH", help="window size (default 1280x720)")
    parser.add_argument("--heading", choices=("rate", "absolute"), default="rate",
                        help="how turning the torso steers: rate (default; keep turned to keep turning) or "
                             "absolute (the character walks at the torso's angle)")
    parser.add_argument("--autopilot", action="store_true",
                        help="the performer walks in place and steers toward the level's waypoints (key A)")
    parser.add_argument("--character", metavar="SPEC", help="the character to walk: " + CHARACTER_HELP)
    parser.add_argument("--vmc", metavar="[HOST:]PORT", help=VMC_HELP)
    parser.add_argument("--body", choices=BODY_CHOICES, default="skinned", help=BODY_HELP)
    parser.add_argument("--out", metavar="DIR",
                        help="with no display: the headless demo run's folder (default runs/demo)")
    from game.commands._gestures import add_gesture_argument
    from game.commands._settings import add_settings_argument

    add_gesture_argument(parser)
    add_settings_argument(parser)


def has_screen() -> bool:
    """A display server to open a window on (X11 or Wayland)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args: argparse.Namespace) -> int:
    from game.commands.run import parse_size, vmc_sender, vmc_setup
    from game.errors import InputError

    size = parse_size(args.size, "--size")
    if args.frames is not None and args.frames < 1:
        raise InputError("--frames", f"must be at least 1, not {args.frames}")
    if args.frames is None and (args.screenshot or args.video):
        raise InputError("--screenshot" if args.screenshot else "--video", "needs --frames N")
    if args.headless and args.frames is None:
        raise InputError("--headless", "renders a fixed number of frames: give --frames N (and --screenshot PNG)")
    if args.frames is None and not has_screen() and not args.headless:
        return _headless_demo(args)
    sender = vmc_sender(args.vmc) if args.vmc else None
    try:
        return _play(args, size, vmc_setup(sender) if sender else None)
    finally:
        if sender is not None:
            sender.close()


def _play(args: argparse.Namespace, size: tuple[int, int], setup) -> int:
    import dataclasses
    from pathlib import Path

    from game.app import AppOptions
    from game.app import run as run_app
    from game.commands._gestures import checked_gestures
    from game.commands._settings import settings_table
    from game.commands.run import character_arg, compile_notice
    from game.config import SimConfig
    from game.driver import SimDriver
    from game.level import load_level

    level = load_level(args.level or "demo")
    base = SimConfig()
    config = dataclasses.replace(base, locomotion=dataclasses.replace(base.locomotion, heading_mode=args.heading))
    config = config.with_overrides(settings_table(args.settings), "--set")
    character = character_arg(args.character, build=True) if args.character is not None else None
    if compile_notice("play"):
        _warm_up(character)                  # before the window opens, not frozen inside it
    driver = SimDriver(level, args.source, config=config, autopilot=args.autopilot,    # opens the source
                       character=character, setup=setup, gestures=checked_gestures(args.gesture))
    headless = True if args.headless else (None if args.frames is not None else False)
    if args.frames is not None and not args.headless and not os.environ.get("DISPLAY"):
        print("wipnav play: no display: rendering the frames through EGL")  # noqa: T201
    try:
        run_app(driver, AppOptions(width=size[0], height=size[1], headless=headless, frames=args.frames,
                                   screenshot=Path(args.screenshot) if args.screenshot else None,
                                   video=Path(args.video) if args.video else None, step=config.dt,
                                   title=f"wipnav - {level.name}", body=args.body))
    finally:
        driver.close()
    for what in (args.screenshot, args.video):
        if what:
            print(f"wrote {what}")  # noqa: T201
    return 0


def _warm_up(character) -> None:
    """A few seconds of walking, headless: every kernel the window's ticks call gets compiled."""
    from game.sensor.sources import open_source
    from game.simulation import Simulation

    timeline = [{"t": 0.0, "action": "stand"}, {"t": 0.5, "action": "walk"}, {"t": 3.0, "action": "stand"}]
    with Simulation(open_source("performer:0", timeline=timeline), character=character) as sim:
        sim.run(4.0)


def _headless_demo(args: argparse.Namespace) -> int:
    """No screen: the demo scenario (on --level, from --source) through the scenario runner."""
    from pathlib import Path

    from game.commands._settings import with_settings
    from game.commands.run import compile_notice, run_with_progress, summary, with_character, with_gestures
    from game.errors import WipnavError
    from game.scenario import load_scenario, save_result

    if args.source.split(":")[0] == "openni":
        from game.sensor.sources import open_source

        open_source(args.source).close()             # a missing runtime: its own one-line error first
        raise WipnavError("no display (DISPLAY and WAYLAND_DISPLAY are unset): live play needs a window; "
                          "record a session instead (wipnav record --source openni --out me.wnr)")
    scenario = load_scenario("demo")
    if args.level and args.level != "demo":
        from game.level import load_level

        scenario = scenario.replace(name=f"demo-{Path(args.level).stem}", level=load_level(args.level), expect={})
    if args.source != "performer":
        spec = args.source if ":" in args.source else f"replay:{args.source}"
        if spec.startswith("performer"):
            scenario = scenario.replace(source=spec)
        else:
            scenario = scenario.replace(source=spec, options={}, pilot=None, expect={})
    if args.character is not None:
        scenario = with_character(scenario, args.character)
    scenario = with_settings(with_gestures(scenario, args.gesture), args.settings)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    print(f"wipnav play: no display (DISPLAY and WAYLAND_DISPLAY are unset), so the {scenario.level.name} level "  # noqa: T201
          f"runs headless (the '{scenario.name}' scenario); its metrics, trace and plots go to {out}/", flush=True)
    compile_notice("play")
    from game.commands.run import vmc_sender, vmc_setup

    sender = vmc_sender(args.vmc) if args.vmc else None
    try:
        result = run_with_progress(scenario, setup=vmc_setup(sender) if sender else None)
    finally:
        if sender is not None:
            sender.close()
    paths = save_result(result, out)
    print(summary(result, paths))  # noqa: T201
    return 0 if result.ok else 1
