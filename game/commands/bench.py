"""`wipnav bench`: microseconds per character per tick of the whole pipeline, and start-up times."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import argparse

HELP = "time the whole pipeline per character per tick (N characters), clip loading and start-up"
DESCRIPTION = """\
Builds a world with N characters, each driven by its own virtual performer walking in place and
turning its torso, and runs T ticks of the whole pipeline headless (tick, sensor, retarget,
contact, gestures, navigation, splice, locomotion, foot lock). The performers' frames are made
before timing and replayed (the performer stands in for the sensor; it is not part of the
pipeline; beyond 25 characters the 26th on replay the first 25 performers' frames shifted by a
few frames each). Prints per N the microseconds per character per tick, its ratio to the smallest
N's (N=1), the real-time factor at 30 Hz (character-ticks per second over N x 30) and the characters
one process serves in real time at that cost, the median of --repeat fresh worlds; then the figure
with the performers generating their frames live (up to 100 characters: a live performer costs
~1 ms a frame), the cost per system, and separately: loading a long
BVH file (a real clip repeated to 7,000 frames), preprocessing the clip set (no cache),
start-up to the first tick (fresh interpreters) with warm caches, an empty wipnav cache (clips,
level footprints), and a cold kernel cache (numba compiling), and the cost of streaming the
character over VMC (--vmc: one OSC bundle per tick to a loopback port).

  wipnav bench                          # 1 and 100 characters, 300 ticks
  wipnav bench --avatars 1 10 100 --ticks 150 --repeat 5
  wipnav bench --avatars 1 100 1000 --no-live --no-extras
  wipnav bench --avatars 1 --json --no-extras
  wipnav bench --render --json          # drawing: fps of the skinned body and the capsules, 1 and 10 characters

Targets (docs/performance.md): one character <= 150 us per tick; the cost per character at N=100
<= 0.35 x N=1's, at N=1000 <= 1.1 x N=100's; 1000 characters >= 1x real time; start-up <= 1.0 s with
a warm cache; VMC streaming <= 5% of the tick."""

LIVE_MAX = 100      # characters: beyond it the live performers alone take longer than the ticks (~1 ms a frame each)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--avatars", type=int, nargs="+", default=[1, 100], metavar="N",
                        help="numbers of characters (default 1 100)")
    parser.add_argument("--ticks", type=int, default=300, help="timed ticks per run (default 300, 10 s)")
    parser.add_argument("--repeat", type=int, default=3, help="fresh worlds per N; the median is shown (default 3)")
    parser.add_argument("--level", default=None, help="a level to walk in (default: open ground)")
    parser.add_argument("--no-live", dest="live", action="store_false",
                        help="skip the figure with the performers generating frames live")
    parser.add_argument("--no-extras", dest="extras", action="store_false",
                        help="skip the BVH, clip preprocessing, start-up and VMC streaming timings")
    parser.add_argument("--bvh", default=None,
                        help="the long BVH file to time (default: a real clip repeated to 7,000 frames)")
    parser.add_argument("--render", action="store_true",
                        help="time drawing instead: frames per second of the skinned body and the capsules at 1 and "
                             "10 characters (a window, or headless EGL without a display)")
    parser.add_argument("--frames", type=int, default=120, help="with --render: timed frames per case (default 120)")
    parser.add_argument("--size", default="1280x720", metavar="WxH", help="with --render: the frame size")
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    from game import bench
    from game.errors import InputError

    if any(n < 1 for n in args.avatars) or args.ticks < 1 or args.repeat < 1:
        raise InputError("bench", "--avatars, --ticks and --repeat must be positive")
    if args.render:
        return _render(args)
    results = [bench.run_pipeline(n, args.ticks, repeats=args.repeat, level=args.level) for n in args.avatars]
    live = ([bench.run_pipeline(n, args.ticks, repeats=args.repeat, level=args.level, live=True)
             for n in args.avatars if n <= LIVE_MAX] if args.live else [])
    scale = bench.scaling(results)
    extras: dict[str, Any] = {}
    if args.extras:
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory(prefix="wipnav-bench-") as tmp:
            path, made_from = (Path(args.bvh), None) if args.bvh else bench.long_bvh(Path(tmp))
            extras["bvh_load"] = {**bench.time_bvh_load(path), "made_from": made_from}
        extras["clip_preprocessing"] = bench.time_clip_preprocessing()
        extras["startup_cached_s"] = bench.time_startup(cached=True)
        extras["startup_uncached_s"] = bench.time_startup(cached=False)
        extras["startup_kernels_cold_s"] = bench.time_startup(cached=True, repeats=1, kernels_cold=True)
        extras["vmc_streaming"] = bench.time_vmc_streaming(args.ticks, args.repeat)
    if args.json:
        out: dict[str, Any] = {"results": [r.row() for r in results]}
        out["scaling"] = {**scale, "served_per_row": {str(r.avatars): r.served for r in results}}
        out["live"] = [r.row() for r in live]
        out["single_ticks_us_per_avatar"] = {str(r.avatars): {"median": r.tick_median_us, "p10": r.tick_p10_us}
                                             for r in results}
        out["gc_share"] = {str(r.avatars): r.gc_share for r in results}
        out["systems_us_per_avatar_tick"] = {str(r.avatars): r.systems for r in results}
        out["systems_median_us_per_avatar_tick"] = {str(r.avatars): r.systems_median for r in results}
        out.update(extras)
        out["machine"] = bench.machine()
        print(json.dumps(out, indent=2))  # noqa: T201
        return 0
    m = bench.machine()
    lines: list[str] = []
    lines.append(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, NumPy {m['numpy']}")
    lines.append(f"pipeline, frames replayed (median of {args.repeat} runs of {args.ticks} ticks):")
    base = f"vs N={scale['baseline_avatars']}"
    lines.append(f"  {'avatars':>7}  {'us/avatar/tick':>14}  {base:>8}  {'realtime x':>10}  {'served':>7}  "
                 f"{'single ticks: median':>20}  {'p10':>6}  {'gc %':>5}")
    for r in results:
        lines.append(f"  {r.avatars:>7}  {r.us_per_avatar_tick:>14.1f}  {scale['ratio'][str(r.avatars)]:>8.3f}  "
                     f"{r.realtime_factor:>10.2f}  {r.served:>7}  {r.tick_median_us:>20.1f}  {r.tick_p10_us:>6.1f}"
                     f"  {100 * r.gc_share:>5.1f}")
    lines.append(f"characters served in real time at 30 Hz by one process on this machine: {scale['served']} at "
                 f"N={scale['served_at']}'s cost per character ('served': the real-time factor x N); timed at 1x "
                 f"or more: N={scale['served_measured']}")
    if live:
        lines.append("with the performers generating their frames live (performer included):")
        for r in live:
            lines.append(f"  {r.avatars:>7}  {r.us_per_avatar_tick:>14.1f}  {'':>8}  {r.realtime_factor:>10.2f}  "
                         f"{r.served:>7}")
        if any(n > LIVE_MAX for n in args.avatars):
            lines.append(f"  (not timed live above {LIVE_MAX} characters: the performers alone take ~1 ms a frame "
                         "each)")
    lines.append("per system, us per avatar per tick (mean of a run; median of single ticks):")
    names = list(results[0].systems)
    lines.append("  " + f"{'system':<20}" + "".join(f"{'N=' + str(r.avatars):>16}" for r in results))
    for name in names:
        lines.append("  " + f"{name:<20}" + "".join(
            f"{r.systems.get(name, float('nan')):>9.1f}{r.systems_median.get(name, float('nan')):>7.1f}"
            for r in results))
    if extras:
        b = extras["bvh_load"]
        what = f"{b['made_from']} repeated" if b["made_from"] else b["file"]
        lines.append(f"BVH load: {b['seconds'] * 1e3:.1f} ms ({b['frames']} frames, {b['joints']} joints: {what})")
        c = extras["clip_preprocessing"]
        lines.append(f"clip preprocessing (no cache): {c['seconds'] * 1e3:.0f} ms ({c['clips']} clips)")
        lines.append(f"start-up to the first tick: {extras['startup_cached_s']:.2f} s warm cache, "
                     f"{extras['startup_uncached_s']:.2f} s cold cache (clips, level), "
                     f"{extras['startup_kernels_cold_s']:.1f} s cold kernel cache (first run after install: "
                     "numba compiles the kernels)")
        v = extras["vmc_streaming"]
        lines.append(f"VMC out (--vmc, one character): {v['us_per_tick']:.1f} us per tick (single ticks: median "
                     f"{v['median_us_per_tick']:.1f}), {v['percent_of_tick']:.2f}% of the {v['tick_us'] / 1e3:.1f} ms "
                     f"tick at 30 Hz, {v['percent_of_pipeline']:.0f}% of the pipeline's "
                     f"{v['pipeline_us_per_tick']:.0f} us")
    print("\n".join(lines))  # noqa: T201
    return 0


def _render(args: argparse.Namespace) -> int:
    from game import bench
    from game.commands.run import parse_size
    from game.errors import InputError
    from game.render.bench import render_bench

    if args.frames < 1:
        raise InputError("--frames", f"must be at least 1, not {args.frames}")
    size = parse_size(args.size, "--size")
    rows = render_bench(frames=args.frames, size=size)
    m = bench.machine()
    if args.json:
        print(json.dumps({"render": rows, "size": list(size), "machine": m}, indent=2))  # noqa: T201
        return 0
    lines = [f"machine: {m['cpu']}, {m['cores']} cores; drawing {size[0]}x{size[1]} (median of {args.frames} frames)",
             f"  {'body':<10} {'characters':>10} {'fps':>8} {'frame ms':>9}"]
    lines += [f"  {r['body']:<10} {r['characters']:>10} {r['fps']:>8.1f} {r['frame_ms']:>9.2f}" for r in rows]
    print("\n".join(lines))  # noqa: T201
    return 0
