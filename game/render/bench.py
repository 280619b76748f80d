"""`wipnav bench --render`: frames per second of the renderer with the skinned body and the
capsules, for 1 and 10 characters (loads GL: a window under X11/Xvfb, else headless EGL).

The poses are a recorded run of the `straight` scenario (game.scenario), replayed; the extra
characters walk beside the first, each a few frames further on in the run. A frame is what the
window does for each drawn frame: the snapshots, `Renderer.update` (the bone matrices on the CPU
for the skinned body, the capsule triangles for the capsules), `draw` (level, characters,
shadows, trail, HUD, inset), `glFinish` and the buffer flip. frame_ms is the median of the timed
frames after a warm-up; fps = 1000 / frame_ms.
"""

from __future__ import annotations

import time

import numpy as np

WARMUP = 10


def _scene(seconds: float):
    from game.scenario import load_scenario, run_scenario

    sc = load_scenario("straight")
    result = run_scenario(sc.replace(duration=seconds))
    return result.trace, sc.level


def render_bench(bodies=("skinned", "capsules"), characters=(1, 10), frames: int = 120,
                 size: tuple[int, int] = (1280, 720), headless: bool | None = None) -> list[dict]:
    """[{"body", "characters", "fps", "frame_ms"}] for each body and number of characters."""
    from game.export import TraceDriver
    from game.render import context

    headless = (not context.has_display()) if headless is None else headless
    trace, level = _scene(8.0)
    window = context.create_window(*size, headless=headless, caption="wipnav bench")
    from pyglet import gl

    from game.render.scene import Renderer

    rows = []
    try:
        window.switch_to()
        if hasattr(window, "set_vsync"):
            window.set_vsync(False)
        driver = TraceDriver(trace, level, text="bench")
        start = 60                                            # into the walk
        for body in bodies:
            for n in characters:
                renderer = Renderer(level, body=body)
                times = []
                for f in range(frames + WARMUP):
                    t0 = time.perf_counter()
                    driver.time = (start + f % (len(trace) - start - 10 * n)) * trace.dt
                    snap = driver.snapshot()
                    others = []
                    for k in range(1, n):
                        driver.time += trace.dt
                        o = driver.snapshot()
                        shift = np.array([(k % 2 * 2 - 1) * 0.8 * ((k + 1) // 2), 0.0, 0.4 * k])
                        o.positions = o.positions + shift
                        o.end_sites = o.end_sites + shift
                        others.append(o)
                    renderer.update(snap, trace.dt, others)
                    w, h = window.get_framebuffer_size()
                    window.dispatch_events()
                    renderer.draw(w, h)
                    gl.glFinish()
                    window.flip()
                    if f >= WARMUP:
                        times.append(time.perf_counter() - t0)
                renderer.delete()
                ms = 1e3 * float(np.median(times))
                rows.append({"body": body, "characters": n, "fps": round(1e3 / ms, 1), "frame_ms": round(ms, 2)})
    finally:
        window.close()
    return rows
