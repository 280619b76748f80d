#!/usr/bin/env python3
"""Make the skinned body's pictures for the README and docs/rendering.md from the `curve` scenario.

    .venv/bin/python tools/body_media.py [--out docs/media]

Runs the shipped `curve` scenario headless (with the skin measures), then renders its trace
offscreen (EGL, or the display if there is one) with the skinned body:
- curve_skinned.gif: 4 s of the walk round the bend at 10 fps, 480x270, one 48-colour palette
  for all frames (so the GIF stays a few hundred KB);
- curve_frames.png: four moments of the walk at 1280x720, cropped round the character;
- skin_measures.png: one frame's skinned mesh seen from the side and the front with the skeleton
  over it, each checked joint's ring centre and where the skeleton puts it (game.body.quality),
  and the run's measures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

GIF_START, GIF_SECONDS, GIF_FPS, GIF_SIZE = 9.0, 4.0, 10.0, (480, 270)
MOMENTS = (4.0, 9.5, 14.0, 20.0)             # s into the run
FRAME_SIZE = (1280, 720)


class _From:
    """A TraceDriver starting at a time of the run."""

    def __init__(self, trace, level, start: float, text: str = "") -> None:
        from game.export import TraceDriver

        self.inner = TraceDriver(trace, level, text)
        self.start = start
        self.level = level
        self.inner.time = start

    def tick(self, dt: float) -> None:
        self.inner.tick(dt)

    def snapshot(self):
        return self.inner.snapshot()

    def on_key(self, symbol: int, modifiers: int) -> bool:  # noqa: ARG002 (the driver's interface: no keys here)
        return False

    def restart(self) -> None:
        self.inner.time = self.start


def gif(trace, level, path: Path) -> None:
    from PIL import Image

    from game.app import AppOptions, run

    tmp = path.with_suffix(".raw.gif")
    frames = int(GIF_SECONDS * GIF_FPS)
    run(_From(trace, level, GIF_START, "scenario curve"), AppOptions(
        width=GIF_SIZE[0], height=GIF_SIZE[1], frames=frames, video=tmp, video_fps=GIF_FPS, step=1.0 / GIF_FPS))
    with Image.open(tmp) as g:
        rgb = []
        for i in range(g.n_frames):
            g.seek(i)
            rgb.append(g.convert("RGB"))
    palette = rgb[len(rgb) // 2].quantize(colors=48, method=Image.Quantize.MEDIANCUT)
    images = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in rgb]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / GIF_FPS), loop=0,
                   optimize=True)
    tmp.unlink()


def moments(trace, level, path: Path) -> None:
    import numpy as np
    from PIL import Image

    from game.app import AppOptions, run

    tiles = []
    for t in MOMENTS:
        pixels = run(_From(trace, level, t), AppOptions(width=FRAME_SIZE[0], height=FRAME_SIZE[1], frames=1,
                                                        inset=False))
        w, h = FRAME_SIZE
        tiles.append(pixels[int(0.22 * h):int(0.78 * h), int(0.40 * w):int(0.60 * w), :3])
    Image.fromarray(np.concatenate(tiles, axis=1)).save(path, optimize=True)


def measures(trace, result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from game.body.quality import SkinProbe, fitted_for, planted_feet
    from game.body.skinning import bone_matrices, skin
    from game.motion import quat

    body = fitted_for(trace)
    i = int(np.searchsorted(trace.t, MOMENTS[1]))
    rot, pos = trace.rotations[i], trace.positions[i]
    planted = planted_feet(trace)
    m = bone_matrices(body, rot, pos, planted[i])
    v = skin(body.positions.astype(float), body.joints, body.weights, m)
    points = np.concatenate([pos, trace.end_sites[i]])
    probe = SkinProbe(body, tuple(trace.foot_joints))
    r = probe.measure(rot[None], pos[None], points[None], planted[i:i + 1])
    fig, axes = plt.subplots(1, 2, figsize=(9, 6.2))
    heading = float(trace.heading[i])
    fwd = np.array([np.sin(heading), 0.0, np.cos(heading)])
    side = np.cross([0.0, 1.0, 0.0], fwd)
    for ax, (axis, label) in zip(axes, ((fwd, "side: forward ->"), (side, "front: the character's left ->")),
                                 strict=True):
        ax.scatter((v - pos[0]) @ axis, v[:, 1], s=0.4, c="0.7", linewidths=0)
        p = (points - pos[0]) @ axis
        for j, parent in enumerate(trace.parents):
            if parent >= 0:
                ax.plot([p[parent], p[j]], [points[parent, 1], points[j, 1]], c="tab:orange", lw=2)
        for e, parent in enumerate(trace.end_parents):
            k = len(pos) + e
            ax.plot([p[parent], p[k]], [points[parent, 1], points[k, 1]], c="tab:orange", lw=2)
        for name, (point, ring, w, other, offset) in body.rings.items():
            centre = (v[ring] * (w / w.sum())[:, None]).sum(axis=0)
            q = quat.slerp(quat.from_matrix(m[other, :, :3]), quat.from_matrix(m[body.bone_names.index(name), :, :3]),
                           0.5)
            expected = points[point] + quat.rotate(q, offset)
            ax.plot((centre - pos[0]) @ axis, centre[1], "o", ms=6, mfc="none", mec="tab:blue")
            ax.plot((expected - pos[0]) @ axis, expected[1], "+", ms=8, c="tab:blue")
        ax.axhline(0.0, c="0.3", lw=1)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{label} (m)")
        ax.set_ylabel("height (m)")
    s = result.metrics["skin"]
    fig.suptitle(f"curve, t = {trace.t[i]:.1f} s: skinned mesh (grey), skeleton (orange), ring centres (o) and "
                 f"where the skeleton puts them (+);\nthis frame's worst joint {r['joint_error_cm'].max():.2f} cm. "
                 f"The run: joint p95 {s['joint_error_cm_p95']:.2f} cm, planted soles {s['planted_sole_cm_min']:.2f}-"
                 f"{s['planted_sole_cm_max']:.2f} cm, sections >= {s['section_ratio_min']:.2f}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "media")
    args = parser.parse_args()
    from game.scenario import load_scenario, run_scenario

    sc = load_scenario("curve")
    result = run_scenario(sc, skin=True)
    args.out.mkdir(parents=True, exist_ok=True)
    gif(result.trace, sc.level, args.out / "curve_skinned.gif")
    moments(result.trace, sc.level, args.out / "curve_frames.png")
    measures(result.trace, result, args.out / "skin_measures.png")
    for name in ("curve_skinned.gif", "curve_frames.png", "skin_measures.png"):
        p = args.out / name
        print(f"wrote {p} ({p.stat().st_size // 1024} KiB)")  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
