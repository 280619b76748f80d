"""`wipnav clips`: the step cycles of mocap walks, as in the paper's Table 1."""

from __future__ import annotations

import argparse

import numpy as np

HELP = "list the step cycles (left/right-leading, speed) of the default clip set or of mocap files"
DESCRIPTION = """\
Cut mocap walks into single steps (paper §3.3.1, Table 1): foot contacts are detected, each step
from a left landing to the next right landing is a left-leading cycle (and vice versa), and each
cycle's duration, speed (pelvis travel / time) and turn rate (rad/s, + = left) are measured.
Each clip's foot sliding as captured (SPEC §4, Zhang et al. 2018: its ankles' horizontal speed
weighted by their nearness to the floor, m/s) is the floor a splice of it is held to.
Without PATH: the shipped default clip set (assets/motions). Files: BVH or DeepMimic JSON.
Lengths are converted to metres from the leg length unless --scale is given. Results are
cached (see docs/clips.md).

  wipnav clips
  wipnav clips ../shared/data/mocap/bandai/dataset-2/dataset-2_walk_normal_001.bvh --json
"""


def _scale(text: str) -> str | float:
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be 'auto' or a number, not {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, not {text!r}")
    return value


def _feet(text: str) -> dict[str, str]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError("give the two ankle joints as LEFT,RIGHT")
    return {"left": parts[0], "right": parts[1]}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="*", metavar="PATH", help="BVH or DeepMimic JSON files (default: "
                        "the shipped clip set)")
    parser.add_argument("--scale", type=_scale, default="auto", metavar="auto|FLOAT",
                        help="metres per file unit, or 'auto' (from the leg length; default)")
    parser.add_argument("--json", action="store_true", help='print {"cycles": [...]} as JSON')
    parser.add_argument("--feet", type=_feet, default=None, metavar="LEFT,RIGHT",
                        help="the ankle joints, when their names are not recognised")
    parser.add_argument("--loop", choices=("auto", "yes", "no"), default="auto",
                        help="treat the clips as closed loops (default: as the file says)")
    parser.add_argument("--no-cache", action="store_true", help="recompute, do not read or write the cache")


def format_table(analyses, sliding: list[float] | None = None) -> str:
    """The Table-1-like text: one row per cycle, then a line per file (with its foot sliding as
    captured, `sliding` per analysis) and one per file without cycles."""
    width = min(max([len(a.file) for a in analyses] + [4]), 72)
    head = (f"{'#':>3}  {'cycle type':<13} {'speed m/s':>9}  {'file':<{width}} {'frames':>9} "
            f"{'dur s':>6} {'turn rad/s':>10}")
    rows = [head, "-" * len(head)]
    n = 0
    empty = []
    for a in analyses:
        if not a.cycles:
            empty.append(a)
        for c in a.cycles:
            n += 1
            frames = f"{c.start_frame}-{c.end_frame}"
            name = _short(c.file, width)
            rows.append(f"{n:>3}  {c.lead + '-leading':<13} {c.speed_mps:>9.3f}  {name:<{width}} "
                        f"{frames:>9} {c.duration_s:>6.3f} {c.turn_rate:>+10.3f}")
    cycles = [c for a in analyses for c in a.cycles]
    left = sum(c.lead == "left" for c in cycles)
    rows.append(f"{len(cycles)} cycles ({left} left-leading, {len(cycles) - left} right-leading) "
                f"from {len(analyses)} file(s)")
    for k, a in enumerate(analyses):
        loop = ", looped" if a.clip.loop else ""
        plural = "" if len(a.cycles) == 1 else "s"
        slide = f", foot sliding {sliding[k]:.4f} m/s" if sliding is not None and np.isfinite(sliding[k]) else ""
        rows.append(f"  {a.file}: {a.clip.num_frames} frames at {a.clip.fps:.4g} fps{loop}, "
                    f"unit {a.unit} ({a.scale:.6g} m), {len(a.cycles)} cycle{plural}{slide}")
    for a in empty:
        rows.append(f"no step cycles found in {a.file}")
    return "\n".join(rows)


def _short(text: str, width: int) -> str:
    return text if len(text) <= width else "…" + text[-(width - 1):]


def run(args: argparse.Namespace) -> int:
    import json

    from game.motion.cycles import analyse_set, clip_foot_sliding

    loop = {"auto": None, "yes": True, "no": False}[args.loop]
    analyses = analyse_set(args.paths or None, args.scale, args.feet, cache=not args.no_cache, loop=loop)
    sliding = [clip_foot_sliding(a) for a in analyses]
    if args.json:
        clips = [{"file": a.file, "foot_sliding_mps": round(s, 5) if np.isfinite(s) else None}
                 for a, s in zip(analyses, sliding, strict=True)]
        print(json.dumps({"cycles": [c.to_json() for a in analyses for c in a.cycles], "clips": clips},  # noqa: T201
                         indent=1))
    else:
        print(format_table(analyses, sliding))  # noqa: T201
    return 0
