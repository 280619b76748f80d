"""The window and the main loop: the only place that creates a pyglet window and schedules the tick.

A *driver* is what runs behind the picture (the simulation, or the demo driver): anything with

    level: Level                       the level being played
    tick(dt) -> None                   advance by one fixed step of dt seconds
    snapshot() -> RenderSnapshot       what to draw now
    on_key(symbol, modifiers) -> bool  keys the app does not use (pyglet key codes); True if used
    restart() -> None                  back to the level's start
    switch_level(level) -> None        optional: play another level (N and number keys)

Main loop (STYLE.md §4): one scheduled `tick(dt)` clamps dt to `max_dt`, accumulates it and runs
the driver in fixed steps of `step` seconds; drawing happens once per displayed frame from the
driver's latest snapshot. Keys: P or space pause, period single-steps while paused, R restarts,
N (or 1-9) switches level, Esc quits; every other key goes to the driver.

`run(..., frames=N)` instead runs exactly N frames of one fixed step each (deterministic, for
tests and captures), saves the last as `screenshot` and/or all of them as `video`, and returns.
`headless=True` renders through EGL with no display; `None` picks EGL when there is no display.

Run it on its own with the demo driver:  python -m game.app [--level demo] [--frames N --screenshot x.png]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from game.errors import WipnavError

if TYPE_CHECKING:
    import numpy as np

    from game.level import Level
    from game.render.snapshot import RenderSnapshot


@runtime_checkable
class Driver(Protocol):
    level: Level

    def tick(self, dt: float) -> None: ...

    def snapshot(self) -> RenderSnapshot: ...

    def on_key(self, symbol: int, modifiers: int) -> bool | None: ...

    def restart(self) -> None: ...


@dataclass
class AppOptions:
    width: int = 1280
    height: int = 720
    headless: bool | None = None          # None: EGL when there is no display
    frames: int | None = None             # run this many frames, then return
    screenshot: Path | None = None        # with frames: save the last frame here (PNG)
    video: Path | None = None             # with frames: save every frame here (GIF or MP4)
    video_fps: float = 30.0
    step: float = 1.0 / 60.0              # s, the fixed simulation step
    max_dt: float = 0.2                   # s, longer frames are clamped (a stall does not jump the world)
    max_steps: int = 12                   # fixed steps per tick at most (no spiral of death)
    inset: bool = True
    body: str = "skinned"                 # the character: "skinned", "full" (every vertex) or "capsules"
    title: str = "wipnav"
    levels: list[str] = field(default_factory=list)   # for N / 1-9 (default: the shipped levels)


class App:
    """Glue between a window, a renderer and a driver (no drawing or simulation of its own)."""

    def __init__(self, driver: Driver, window, renderer, options: AppOptions) -> None:
        self.driver, self.window, self.renderer, self.options = driver, window, renderer, options
        self.paused = False
        self.accumulator = 0.0
        self.fps = math.nan
        self._last_draw: float | None = None
        self.message = ""
        if not options.levels:
            from game.level import shipped_levels

            options.levels = shipped_levels()

    # -- simulation ----------------------------------------------------------------------------
    def tick(self, dt: float) -> None:
        """The one scheduled callback: clamp dt, run fixed steps (none while paused)."""
        if self.paused:
            self.accumulator = 0.0
            return
        self.accumulator += min(dt, self.options.max_dt)
        steps = 0
        while self.accumulator >= self.options.step and steps < self.options.max_steps:
            self.driver.tick(self.options.step)
            self.accumulator -= self.options.step
            steps += 1
        if steps == self.options.max_steps:
            self.accumulator = 0.0

    # -- drawing -------------------------------------------------------------------------------
    def draw(self, dt: float | None = None) -> None:
        """Draw the driver's current snapshot; dt (s) drives the camera (measured if None)."""
        now = time.perf_counter()
        if dt is None:
            dt = 0.0 if self._last_draw is None else now - self._last_draw
        self._last_draw = now
        if dt > 0:
            rate = 1.0 / dt
            self.fps = rate if not math.isfinite(self.fps) else self.fps + (rate - self.fps) * (1 - 2 ** (-dt / 0.5))
        snap = self.driver.snapshot()
        snap.hud.fps = self.fps
        snap.hud.paused = self.paused
        if self.message:
            snap.hud.text = f"{snap.hud.text}\n{self.message}" if snap.hud.text else self.message
        self.renderer.update(snap, min(dt, self.options.max_dt))
        width, height = self.window.get_framebuffer_size()
        self.renderer.draw(width, height, (self.window.width, self.window.height))

    def on_draw(self) -> None:
        self.window.clear()
        self.draw()

    def capture(self) -> np.ndarray:
        from game.render.capture import read_pixels

        return read_pixels(*self.window.get_framebuffer_size())

    # -- input ---------------------------------------------------------------------------------
    def on_key_press(self, symbol: int, modifiers: int):
        from pyglet.window import key

        if symbol == key.ESCAPE:
            self.window.close()
        elif symbol in (key.P, key.SPACE):
            self.paused = not self.paused
        elif symbol == key.PERIOD:
            self.paused = True
            self.driver.tick(self.options.step)
        elif symbol == key.R:
            self.driver.restart()
            self.renderer.camera = None
        elif symbol == key.N:
            self.switch_level(+1)
        elif symbol in (digits := [getattr(key, f"_{i}") for i in range(1, 10)]):
            self.switch_level(index=digits.index(symbol))
        else:
            self.driver.on_key(symbol, modifiers)
        return True          # handled: keeps pyglet's default (Esc closes) out of the way

    def switch_level(self, step: int = 0, index: int | None = None) -> None:
        from game.level import load_level

        names = self.options.levels
        if not names or not hasattr(self.driver, "switch_level"):
            self.message = "this driver cannot switch levels"
            return
        if index is None:
            current = self.driver.level.name
            index = (names.index(current) + step) % len(names) if current in names else 0
        if index >= len(names):
            return
        try:
            level = load_level(names[index])
        except WipnavError as e:
            self.message = str(e)
            return
        self.message = ""
        self.driver.switch_level(level)
        self.renderer.set_level(level)


def run(driver: Driver, options: AppOptions | None = None, **kwargs) -> np.ndarray | None:
    """Open a window (or an EGL surface) on `driver` and run it; see the module docstring.

    With `frames`, returns the last frame's pixels (H, W, 4) uint8 after saving the requested
    files; otherwise runs until the window closes and returns None.
    """
    from game.render import context

    options = options or AppOptions(**kwargs)
    headless = (not context.has_display()) if options.headless is None else options.headless
    if not headless and not context.has_display():
        raise WipnavError(f"no display: DISPLAY is not set; {context.NO_DISPLAY_HELP}")
    try:
        window = context.create_window(options.width, options.height, headless=headless,
                                       caption=options.title)
    except WipnavError as e:
        if headless and options.headless is None:
            raise WipnavError(f"no display (DISPLAY is not set) and headless EGL rendering is unavailable: "
                              f"{e}") from None
        raise
    from game.render.scene import Renderer

    try:
        window.switch_to()
        renderer = Renderer(driver.level, inset=options.inset, body=options.body)
        app = App(driver, window, renderer, options)
        if options.frames is not None:
            return _run_frames(app, options)
        import pyglet

        window.push_handlers(on_draw=app.on_draw, on_key_press=app.on_key_press)
        pyglet.clock.schedule_interval(app.tick, options.step)
        try:
            pyglet.app.run(1 / 60)
        finally:
            pyglet.clock.unschedule(app.tick)
        return None
    finally:
        if window.context is not None:          # not yet closed (Esc closes it first)
            window.close()


def _run_frames(app: App, options: AppOptions) -> np.ndarray:
    """N deterministic frames: one fixed step, then one draw, per frame."""
    from game.render.capture import save_png, write_video

    frames = []
    last = None
    for i in range(max(int(options.frames), 1)):
        app.window.dispatch_events()
        if i > 0:
            app.tick(options.step)
        app.draw(options.step)
        if options.video is not None or i == options.frames - 1 or options.frames <= 1:
            last = app.capture()
            if options.video is not None:
                frames.append(last)
        app.window.flip()
    if options.screenshot is not None:
        save_png(last, options.screenshot)
    if options.video is not None:
        write_video(frames, options.video, options.video_fps)
    return last


def record(driver: Driver, path: str | Path, frames: int, **kwargs) -> Path:
    """Render `frames` frames of a driver offscreen into a GIF or MP4 at `path` (run(..., video=path))."""
    run(driver, AppOptions(frames=frames, video=Path(path), **kwargs))
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    """`python -m game.app`: the demo driver in a window (or headless with --frames)."""
    parser = argparse.ArgumentParser(prog="python -m game.app", description=__doc__.split("\n\n")[0])
    parser.add_argument("--level", default="demo", help="a shipped level's name or a level file (default demo)")
    parser.add_argument("--frames", type=int, help="run this many frames, then exit")
    parser.add_argument("--screenshot", type=Path, help="with --frames: save the last frame as PNG")
    parser.add_argument("--video", type=Path, help="with --frames: save all frames as GIF or MP4")
    parser.add_argument("--headless", action="store_true", default=None, help="render through EGL, no display")
    parser.add_argument("--size", default="1280x720", help="window size WxH (default 1280x720)")
    parser.add_argument("--no-inset", action="store_true", help="hide the raw sensor inset")
    parser.add_argument("--body", choices=("skinned", "full", "capsules"), default="skinned",
                        help="the character's body (the demo walker has no joint rotations: capsules)")
    parser.add_argument("--motion", default="clip",
                        help="the demo body: 'clip' (the shipped walk BVH), 'procedural', or a BVH file")
    args = parser.parse_args(argv)
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        parser.error(f"--size must look like 1280x720, got {args.size!r}")
    try:
        from game.level import load_level
        from game.render.demo_driver import DemoDriver

        driver = DemoDriver(load_level(args.level), motion=args.motion)
        run(driver, AppOptions(width=w, height=h, headless=args.headless, frames=args.frames,
                               screenshot=args.screenshot, video=args.video, inset=not args.no_inset,
                               body=args.body))
    except WipnavError as e:
        print(f"wipnav: {e}", file=sys.stderr)  # noqa: T201
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
