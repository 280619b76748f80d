"""Exports of a run: the synthesized motion as BVH, and an offscreen-rendered video (GIF or MP4).

    from game.export import save_trace_bvh, save_video
    save_trace_bvh(result.trace, "walk.bvh")           # opens in Blender (File > Import > BVH)
    save_video(result.trace, level, "walk.gif")        # EGL, no display needed

The BVH is the final pose as shown (after splicing, locomotion and foot locking): the root's world
position and rotation every frame (the root motion through the level) and every other joint's
local rotation, in metres, +Y up, at the run's tick rate (Frame Time = dt). The video replays the
trace through the window's renderer (`TraceDriver`, a game.app driver) on an EGL surface.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from game.errors import WipnavError

if TYPE_CHECKING:
    from game.level import Level
    from game.motion.clip import Clip
    from game.render.snapshot import RenderSnapshot
    from game.trace import Trace

TRAIL_STEP = 0.1          # m between the trail's points (as in the live driver)


def trace_clip(trace: Trace, name: str = "wipnav") -> Clip:
    """The trace's final pose as a Clip: local rotations from the world ones, the skeleton's
    offsets, and the root's world position (its translation through the level)."""
    from game.motion.clip import Clip

    sk = trace.skeleton
    local = trace.local_rotations
    positions = np.broadcast_to(np.asarray(sk.offsets, dtype=float), trace.positions.shape).copy()
    positions[:, 0] = trace.positions[:, 0]
    return Clip(sk, local, positions, fps=1.0 / trace.dt, name=name)


def save_trace_bvh(trace: Trace, path: str | Path, name: str = "wipnav") -> Path:
    """Write the synthesized motion as BVH (root: 3 positions + ZXY rotations, joints: ZXY)."""
    from game.motion.bvh import save_bvh

    if len(trace) == 0:
        raise WipnavError(f"{path}: the run has no frames to export")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_bvh(path, trace_clip(trace, name))
    return path


# ------------------------------------------------------------------------------------- video

def trail_indices(points: np.ndarray, step: float = TRAIL_STEP) -> np.ndarray:
    """Frames at which the trail gets a point: the first, then each one `step` from the last kept."""
    keep = [0]
    last = points[0]
    for i in range(1, len(points)):          # once per export, not per tick
        if np.linalg.norm((points[i] - last)[[0, 2]]) > step:
            keep.append(i)
            last = points[i]
    return np.array(keep, dtype=int)


def snapshot_at(trace: Trace, i: int, trail_frames: np.ndarray | None = None, text: str = "",
                planted: np.ndarray | None = None, rig=None) -> RenderSnapshot:
    """The RenderSnapshot of frame i of a trace (what the window showed then); `planted` (F, 2):
    game.body.quality.planted_feet(trace), `rig`: what the skinned body is fitted to."""
    from game.driver import action_line
    from game.render.snapshot import HudInfo, RenderSnapshot, SensorView

    if trace.action_started is not None and trace.action_started[: i + 1].any():
        k = int(np.flatnonzero(trace.action_started[: i + 1])[-1])         # the HUD's last action, as play shows it
        text = "\n".join(x for x in (text, action_line(str(trace.action[k]), "", float(trace.t[k]),
                                                          bool(trace.action[i]))) if x)
    hud = HudInfo(state=str(trace.state[i]), target_speed=float(trace.target_speed[i]),
                  speed=float(trace.root_speed[i]), cadence=float(trace.cadence[i]), p_max=trace.p_max[i].copy(),
                  v_max=trace.v_max[i].copy(), time=float(trace.t[i]), collided=bool(trace.collided[i]), text=text)
    frames = trail_frames if trail_frames is not None else trail_indices(trace.root_position)
    trail = trace.root_position[frames[frames <= i]]
    sensor = None
    if np.any(np.isfinite(trace.sensor[i])):
        sensor = SensorView(np.nan_to_num(trace.sensor[i], nan=0.0), trace.confidence[i])
    return RenderSnapshot(trace.positions[i], trace.parents, trace.foot_joints, trace.in_contact[i],
                          trace.root_position[i], float(trace.heading[i]), trace.end_sites[i], trace.end_parents,
                          trail, hud, sensor, trace.rotations[i], None if planted is None else planted[i], rig)


class TraceDriver:
    """Replays a trace in the window or offscreen (a game.app driver): tick(dt) moves on in time
    (time 0 shows the trace's first frame)."""

    def __init__(self, trace: Trace, level: Level, text: str = "") -> None:
        self.trace = trace
        self.level = level
        self.text = text
        self.trail_frames = trail_indices(trace.root_position)
        self.time = 0.0
        from game.body import rig_for_skeleton
        from game.body.quality import planted_feet

        self.planted = planted_feet(trace)
        self.rig = rig_for_skeleton(trace.skeleton, trace.sole_height)

    @property
    def frame(self) -> int:
        return int(min(round(self.time / self.trace.dt), len(self.trace) - 1))

    def tick(self, dt: float) -> None:
        self.time += dt

    def snapshot(self) -> RenderSnapshot:
        return snapshot_at(self.trace, self.frame, self.trail_frames, self.text, self.planted, self.rig)

    def on_key(self, symbol: int, modifiers: int) -> bool:  # noqa: ARG002
        return False

    def restart(self) -> None:
        self.time = 0.0


VIDEO_SUFFIXES = (".gif", ".mp4", ".mov", ".mkv", ".webm")


def check_video_path(path: str | Path) -> Path:
    """The path, if game.render.capture can write its format here (else WipnavError: an unknown
    suffix, or MP4 without imageio-ffmpeg), so a run is not wasted on a video that cannot be written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise WipnavError(f"{path}: unknown video format {suffix!r} (use .gif or .mp4)")
    if suffix != ".gif":
        try:
            import imageio  # noqa: F401
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise WipnavError(f"{path}: writing {suffix} needs imageio and imageio-ffmpeg; install them with: "
                              "pip install 'wipnav[video]' (or write a .gif)") from None
    return path


def save_video(trace: Trace, level: Level, path: str | Path, *, size: tuple[int, int] = (640, 360),
               fps: float | None = None, text: str = "", headless: bool | None = True, body: str = "skinned") -> Path:
    """Render the trace offscreen (EGL) into a GIF (PIL; 15 fps by default) or an MP4 (imageio-ffmpeg,
    the `video` extra; the tick rate by default). One frame per 1/fps s of the run. `body`: the
    character as "skinned" (default), "full" or "capsules" (game.render.scene.BODIES)."""
    from game.app import AppOptions, run

    path = check_video_path(path)
    suffix = path.suffix.lower()
    if len(trace) == 0:
        raise WipnavError(f"{path}: the run has no frames to render")
    rate = 1.0 / trace.dt
    fps = float(fps) if fps else (min(15.0, rate) if suffix == ".gif" else rate)
    step = 1.0 / fps
    frames = int(np.floor((trace.t[-1] - trace.t[0]) / step)) + 1
    driver = TraceDriver(trace, level, text)
    run(driver, AppOptions(width=size[0], height=size[1], headless=headless, frames=frames, video=path,
                           video_fps=fps, step=step, title="wipnav export", body=body))
    return path
