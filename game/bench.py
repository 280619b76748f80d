"""What `wipnav bench` measures: the whole pipeline's cost per character per tick, and start-up.

The pipeline figure. N characters in one world (one Simulation), each driven by its own virtual
performer (seeds 0..N-1) walking in place and turning the torso left and right (so the splice
blends curved walks and the heading turns). The performer is the stand-in for the hardware, not
part of the pipeline: its frames are generated before timing (`VirtualPerformer.generate`) and
replayed by a ReplaySource, so the timed ticks run the systems only (tick, sensor, retarget,
contact, gestures, navigation, splice, locomotion, foot lock). After a warm-up (until every
character walks on mocap) T ticks are timed with perf_counter, each on its own; each repeat
builds a fresh world over the same frames, and the figure is the median over repeats of

    us_per_avatar_tick = elapsed / (T * N) * 1e6
    realtime_factor    = (T * N / elapsed) / (N * 30)    achieved character-ticks/s over N x 30 Hz,
                                                      i.e. simulated seconds per wall second

Also the median and the 10th percentile of single ticks (over all repeats): on a shared machine
other processes' bursts inflate the mean; these show the pipeline's own cost.

`live=True` does the same with the performers generating their frames inside the ticks (the
figure a user of `Simulation(open_source("performer"))` sees: about 1 ms per frame more).

`gc_share` is the share of the timed ticks spent in Python's cyclic garbage collector (timed by
`gc.callbacks`; `Simulation.tick` pauses it for the tick, so collections set off by the caller's
allocations between ticks, or by a system that collects on purpose, are what it shows).

Per-system figures come from a shim around each processor's `process` (a few hundred ns per
call, counted in the total like any caller's overhead).

Many characters. Generating a performer's frames costs ~1 ms a frame, so 1000 distinct performers
would take minutes before any tick is timed. Up to DISTINCT_PERFORMERS characters each get their
own performer; beyond that, character i replays performer i mod DISTINCT_PERFORMERS from
SHIFT_FRAMES x (i div DISTINCT_PERFORMERS) frames in (`bench_frames`): its steps fall on other
ticks than its twin's, so no character's work is a repeat of another's on the same tick (the
per-character caches, keyed by landing times, see different keys), and the warm-up is long
enough for every one to walk on mocap. Each row also gives its per-character cost as a ratio to
the smallest N's (N=1 when timed) and the characters one process serves at 30 Hz at that cost
(`served`: the real-time factor times N, rounded down).

Also: the BVH load of a long file, clip preprocessing (contact detection, cycle cutting) of the
shipped clip set without the cache, and start-up to the first tick (a fresh interpreter that
builds a Simulation with the performer in the demo level and ticks once) with warm caches, a
cold clip cache, and a cold kernel cache (numba compiling game.motion.kernels, as on the first
run after installing).
"""

from __future__ import annotations

import gc
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from game.sensor.frame import FrameSequence

FPS = 30.0
TURN_PERIOD = 6.0          # s: the torso turns left, back, right, back, one turn every TURN_PERIOD / 4
TURN_DEG = 35.0            # how far it turns (the curved clips' turn rates are reached)
WALK_FROM = 0.5            # s: standing, then walking in place
WARMUP_S = 3.0             # s of ticks before timing: the walk is recognised and on mocap by then


def bench_timeline(seconds: float, turn_deg: float = TURN_DEG) -> list[tuple]:
    """A performer timeline: stand, then walk in place at 1.7 steps/s, turning the torso to
    +turn_deg, 0, -turn_deg, 0, ... every TURN_PERIOD / 4 s from 1.5 s on."""
    tl: list[tuple] = [(0.0, "stand"), (WALK_FROM, "walk", {"cadence": 1.7})]
    yaws = (turn_deg, 0.0, -turn_deg, 0.0)
    t, k = 1.5, 0
    while t < seconds:
        tl.append((t, "turn", {"yaw_deg": yaws[k % 4]}))
        t, k = t + TURN_PERIOD / 4, k + 1
    return tl


def performer(seed: int, seconds: float):
    from game.sensor.performer import VirtualPerformer

    return VirtualPerformer(seed=seed, timeline=bench_timeline(seconds))


def performer_frames(n: int, seconds: float, seed: int = 0) -> list[FrameSequence]:
    """The frames of n performers (seeds seed..seed+n-1) over `seconds`, made before timing."""
    return [performer(seed + i, seconds).generate(seconds)[0] for i in range(n)]


DISTINCT_PERFORMERS = 25   # characters beyond this many replay one of them, shifted (module docstring)
SHIFT_FRAMES = 2           # frames a copy starts later into its performer's recording than the one before


def bench_frames(n: int, seconds: float, seed: int = 0) -> list[FrameSequence]:
    """The recordings n characters replay over `seconds`: n performers up to DISTINCT_PERFORMERS,
    then shifted copies of them (module docstring); every one `seconds` long."""
    k = min(n, DISTINCT_PERFORMERS)
    copies = -(-n // k)
    lead = (copies - 1) * SHIFT_FRAMES / FPS
    base = performer_frames(k, seconds + lead + 1.0 / FPS, seed)
    return [shifted(base[i % k], SHIFT_FRAMES * (i // k)) for i in range(n)]


def shifted(seq: FrameSequence, frames: int) -> FrameSequence:
    """The recording from frame `frames` on (a replay plays it from its new first frame at t = 0)."""
    import dataclasses

    if frames <= 0:
        return seq
    cut = slice(frames, None)
    return dataclasses.replace(
        seq, timestamps=seq.timestamps[cut], positions=seq.positions[cut], confidence=seq.confidence[cut],
        orientations=None if seq.orientations is None else seq.orientations[cut], tracked=seq.tracked[cut],
        valid=seq.valid[cut], user_ids=seq.user_ids[cut],
        reference_feet=None if seq.reference_feet is None else seq.reference_feet[cut])


def warmup_for(n: int) -> float:
    """Seconds of ticks before timing n characters: WARMUP_S, and a second more for shifted copies
    (a copy that starts mid-step may take an extra step or two to be recognised)."""
    return WARMUP_S + (1.0 if n > DISTINCT_PERFORMERS else 0.0)


@dataclass
class PipelineResult:
    """One `wipnav bench` row: medians over the repeats (`runs` holds each repeat's µs/char-tick)."""

    avatars: int
    ticks: int
    us_per_avatar_tick: float
    realtime_factor: float
    runs: list[float] = field(default_factory=list)
    systems: dict[str, float] = field(default_factory=dict)     # mean µs per character per tick (median of runs)
    systems_median: dict[str, float] = field(default_factory=dict)   # median of single ticks, all runs
    live: bool = False
    tick_median_us: float = float("nan")     # median of single ticks (µs per character): robust to
    tick_p10_us: float = float("nan")        # other processes' bursts on a shared machine; p10 likewise
    gc_share: float = float("nan")           # share of the timed ticks in garbage collections (median of runs)

    def row(self) -> dict[str, Any]:
        """The issue's JSON row."""
        return {"avatars": self.avatars, "ticks": self.ticks, "us_per_avatar_tick": self.us_per_avatar_tick,
                "realtime_factor": self.realtime_factor}

    @property
    def served(self) -> int:
        """Characters one process serves in real time at 30 Hz at this row's cost per character."""
        return characters_served(self.us_per_avatar_tick)


def characters_served(us_per_avatar_tick: float, rate: float = FPS) -> int:
    """How many characters fit in one tick of a real-time run at `rate` at this cost each: the
    real-time factor times N, rounded down (1e6 / (cost x rate))."""
    return int(1e6 / (us_per_avatar_tick * rate)) if us_per_avatar_tick > 0 else 0


def scaling(results: Sequence[PipelineResult]) -> dict[str, Any]:
    """The rows' per-character costs against the smallest N's (N=1 when timed); the characters one
    process serves in real time on this machine, `served`, at the largest N's cost per character
    (the cost of a full world: it falls or stays flat with N), and `served_measured`, the largest N
    timed at 1x real time or more."""
    if not results:
        return {"baseline_avatars": None, "ratio": {}, "served": 0, "served_at": None, "served_measured": 0}
    base = min(results, key=lambda r: r.avatars)
    top = max(results, key=lambda r: r.avatars)
    return {"baseline_avatars": base.avatars,
            "ratio": {str(r.avatars): r.us_per_avatar_tick / base.us_per_avatar_tick for r in results},
            "served": top.served, "served_at": top.avatars,
            "served_measured": max((r.avatars for r in results if r.realtime_factor >= 1.0), default=0)}


def realtime_factor(us_per_avatar_tick: float, avatars: int, rate: float = FPS) -> float:
    """Achieved character-ticks per second over the N x rate a real-time run of N characters needs."""
    return 1e6 / us_per_avatar_tick / (avatars * rate)


def _timed_processors(sim) -> dict[str, list[int]]:
    """Wrap each processor's process in a timer (instance attribute; esper looks it up per call):
    the ns of each call, per processor class."""
    import esper

    times: dict[str, list[int]] = {}
    with sim._in_world():  # noqa: SLF001 (read-only: the processors in run order)
        procs = list(esper._processors)  # noqa: SLF001
    for p in procs:
        name = type(p).__name__
        bucket = times.setdefault(name, [])
        inner = p.process

        def timed(dt: float, _inner: Callable = inner, _bucket: list[int] = bucket) -> None:
            t0 = time.perf_counter_ns()
            _inner(dt)
            _bucket.append(time.perf_counter_ns() - t0)

        p.process = timed
    return times


def make_simulation(sources: Sequence[Any], level: str | None = None):
    """A Simulation with one character per source, side by side 2 m apart on the level's start line."""
    from game.simulation import Simulation

    sim = Simulation(level=level)
    start = sim.level.start_position if sim.level is not None else np.zeros(3)
    heading = sim.level.start_heading if sim.level is not None else 0.0
    side = np.array([np.cos(heading), 0.0, -np.sin(heading)])
    for i, src in enumerate(sources):
        sim.add_character(src, position=start + side * 2.0 * (i - (len(sources) - 1) / 2), heading=heading)
    return sim


def run_pipeline(n: int, ticks: int, *, repeats: int = 3, level: str | None = None, live: bool = False,
                 seed: int = 0, frames: list[FrameSequence] | None = None,
                 warmup_s: float | None = None, setup: Callable[[Any], None] | None = None) -> PipelineResult:
    """Time `ticks` ticks of n characters (module docstring), median of `repeats` fresh worlds,
    after `warmup_s` of ticks (default `warmup_for(n)`); setup(sim) adds to each world before it
    ticks (time_vmc_streaming's VmcOutSystem)."""
    from game.sensor.replay import ReplaySource

    if warmup_s is None:
        warmup_s = warmup_for(n)
    seconds = warmup_s + ticks / FPS + 1.0
    if not live and frames is None:
        frames = bench_frames(n, seconds, seed)
    runs, per_system, ticks_us, gc_shares = [], [], [], []
    per_call: dict[str, list[int]] = {}
    for _ in range(max(1, repeats)):
        sources = ([performer(seed + i, seconds) for i in range(n)] if live
                   else [ReplaySource(f, name=f"bench:{seed + i}") for i, f in enumerate(frames or [])])
        sim = make_simulation(sources, level)
        if setup is not None:
            setup(sim)
        try:
            sim.run(warmup_s)
            times = _timed_processors(sim)
            collecting = _CollectionTimer()
            one = np.empty(ticks)
            gc.callbacks.append(collecting)
            try:
                for k in range(ticks):
                    t0 = time.perf_counter()
                    sim.tick()
                    one[k] = time.perf_counter() - t0
            finally:
                gc.callbacks.remove(collecting)
            elapsed = float(one.sum())
        finally:
            sim.close()
        gc_shares.append(collecting.seconds / elapsed)
        runs.append(elapsed / (ticks * n) * 1e6)
        ticks_us.append(one / n * 1e6)
        per_system.append({k: sum(v) / (ticks * n) / 1e3 for k, v in times.items()})
        for k, v in times.items():
            per_call.setdefault(k, []).extend(v)
    us = statistics.median(runs)
    systems = {k: statistics.median(d[k] for d in per_system) for k in per_system[0]}
    all_ticks = np.concatenate(ticks_us)
    medians = {k: float(np.median(v)) / n / 1e3 for k, v in per_call.items()}
    return PipelineResult(n, ticks, us, realtime_factor(us, n), runs, systems, medians, live,
                          float(np.median(all_ticks)), float(np.percentile(all_ticks, 10)),
                          statistics.median(gc_shares))


class _CollectionTimer:
    """A gc.callbacks entry: `seconds` spent in collections while it is registered."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._start = 0.0

    def __call__(self, phase: str, _info: dict) -> None:
        if phase == "start":
            self._start = time.perf_counter()
        else:
            self.seconds += time.perf_counter() - self._start


# -- the separate timings ----------------------------------------------------------------------------

def time_vmc_streaming(ticks: int = 300, repeats: int = 3) -> dict[str, Any]:
    """The cost of `--vmc`: the pipeline of one character with systems.vmc.VmcOutSystem sending
    every tick's bundle to a loopback port that reads nothing (once its buffer is full the kernel
    drops the datagrams; the send costs the same). The system's own time per tick (mean of a run,
    median of runs; and the median of single ticks), against the 30 Hz tick and the pipeline's."""
    import socket

    from game.vmc.sender import VmcSender
    from systems.vmc import VmcOutSystem

    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    try:
        with VmcSender("127.0.0.1", sink.getsockname()[1]) as sender:
            r = run_pipeline(1, ticks, repeats=repeats,
                             setup=lambda sim: sim.add_system(VmcOutSystem(sender, sim.clock)))
    finally:
        sink.close()
    us, median = r.systems["VmcOutSystem"], r.systems_median["VmcOutSystem"]
    return {"us_per_tick": us, "median_us_per_tick": median, "tick_us": 1e6 / FPS,
            "percent_of_tick": 100.0 * us / (1e6 / FPS),
            "percent_of_pipeline": 100.0 * us / max(r.us_per_avatar_tick - us, 1e-9),
            "pipeline_us_per_tick": r.us_per_avatar_tick - us, "sent": sender.sent, "failed": sender.failed}


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time of fn() over repeats calls (s)."""
    out = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


LONG_BVH_FRAMES = 7000


def long_bvh(folder: Path) -> tuple[Path, str]:
    """A long BVH written into `folder`: a real clip's motion repeated to LONG_BVH_FRAMES frames
    (issue 2's 7,000 frames of ~30 joints): CMU 12_01 (31 joints) from ../shared/data when present,
    else the shipped DeepMimic walk. Returns (path, what it was made from)."""
    from game.paths import ROOT, asset

    cmu = ROOT.parent / "shared" / "data" / "mocap" / "cmu" / "12_01.bvh"
    source = cmu if cmu.is_file() else asset("motions", "humanoid3d_walk.bvh")
    text = source.read_text(encoding="utf-8", errors="replace")
    head, _, motion = text.partition("MOTION")
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    rows = [ln for ln in lines if not ln.lstrip().startswith(("Frames", "Frame Time"))]
    frame_time = next(ln for ln in lines if ln.lstrip().startswith("Frame Time"))
    reps = -(-LONG_BVH_FRAMES // len(rows))
    out = folder / f"long-{source.stem}.bvh"
    out.write_text(f"{head}MOTION\nFrames: {LONG_BVH_FRAMES}\n{frame_time.strip()}\n"
                   + "\n".join((rows * reps)[:LONG_BVH_FRAMES]) + "\n", encoding="utf-8")
    return out, source.name


def time_bvh_load(path: Path, repeats: int = 5) -> dict[str, Any]:
    from game.motion.bvh import load_bvh

    clip = load_bvh(path)
    return {"file": str(path), "frames": int(clip.num_frames), "joints": len(clip.skeleton),
            "seconds": median_time(lambda: load_bvh(path), repeats)}


def time_clip_preprocessing(repeats: int = 3) -> dict[str, Any]:
    """Contact detection and cycle cutting of the default character's clip set, cache off."""
    from game.character import default_character
    from game.motion import cycles

    paths = list(default_character().clips)
    return {"clips": len(paths),
            "seconds": median_time(lambda: cycles.analyse_set(paths, cache=False), repeats)}


STARTUP_SCRIPT = """
import os
from game.simulation import Simulation
from game.sensor.sources import open_source
sim = Simulation(open_source("performer:0"), level="demo")
sim.tick()
os._exit(0)
"""


def time_startup(cached: bool, repeats: int = 3, kernels_cold: bool = False) -> float:
    """Median wall time (s) of a fresh interpreter to the end of its first tick (STARTUP_SCRIPT),
    with a warm clip cache (primed by one untimed run) or an empty one each time. kernels_cold:
    also an empty numba cache each time (NUMBA_CACHE_DIR), i.e. the first run after installing,
    when every kernel of game.motion.kernels is compiled."""
    from game.paths import ROOT

    out = []
    with tempfile.TemporaryDirectory(prefix="wipnav-bench-") as tmp:
        env = dict(os.environ)
        cmd = [sys.executable, "-c", STARTUP_SCRIPT]
        if cached:
            env["WIPNAV_CACHE"] = str(Path(tmp) / "warm")
            subprocess.run(cmd, cwd=ROOT, env=env, check=True)
        for i in range(max(1, repeats)):
            if not cached:
                env["WIPNAV_CACHE"] = str(Path(tmp) / f"cold-{i}")
            if kernels_cold:
                env["NUMBA_CACHE_DIR"] = str(Path(tmp) / f"numba-{i}")
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=ROOT, env=env, check=True)
            out.append(time.perf_counter() - t0)
    return statistics.median(out)


def machine() -> dict[str, Any]:
    """CPU model, cores, Python and NumPy versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__}
