"""`wipnav run`: a scenario ticked headless, with its metrics, trace, plots and exports."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

HELP = "run a scenario headless and write its metrics, trace and plots (optionally BVH and video)"
DESCRIPTION = """Tick a scenario (docs/scenarios.md) headless and write, in --out DIR (default runs/NAME):
metrics.json (with the skinned body's measures, taken after the run from the recorded poses),
trace.npz, contact_timeline.png, blend_weights.png, path.png, speed.png.

  wipnav run straight                       a shipped scenario by name
  wipnav run curve --out /tmp/curve --bvh /tmp/curve.bvh --video /tmp/curve.gif
  wipnav run my_scenario.toml
  wipnav run straight --character 'bandai:../shared/data/mocap/bandai/dataset-2/dataset-2_walk_*.bvh'
                                            another character and clip set (into runs/straight-bandai)
  wipnav run straight --vmc 39539 --realtime    also stream the character to a VMC app on this machine
  wipnav run straight --gesture hand_raise  also run a gesture (a name `wipnav gestures` lists, or MODULE:CLASS)
  wipnav run straight curve slalom --jobs 2     several scenarios on 2 worker processes (default: every
                                            core), each into runs/NAME (with --out DIR: DIR/NAME)

Shipped scenarios: straight, curve, slalom, stop_and_go, wave_while_walking, walk_into_wall, demo,
jump_and_kick.
Several scenarios: a progress bar over them, then each one's summary in the order given; their
results do not depend on --jobs; --bvh, --video and --vmc take one scenario.
Exit status: 0 when the [expect]ations are met (of every scenario), 1 when one is not, 2 on bad input."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from game.commands._progress import add_jobs_argument

    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                        help="a shipped scenario's name or a scenario file (several: each into its own folder)")
    parser.add_argument("--out", metavar="DIR",
                        help="output folder (default runs/NAME; several scenarios: DIR/NAME each)")
    parser.add_argument("--bvh", metavar="FILE", help="also write the synthesized motion as BVH")
    parser.add_argument("--video", metavar="FILE", help="also render the run offscreen into a .gif or .mp4")
    parser.add_argument("--video-size", default="640x360", metavar="WxH", help="video size (default 640x360)")
    parser.add_argument("--body", choices=BODY_CHOICES, default="skinned", help="with --video: " + BODY_HELP)
    parser.add_argument("--duration", type=float, metavar="S", help="run at most this long (default: the scenario's)")
    parser.add_argument("--character", metavar="SPEC", help="walk this character instead of the scenario's: "
                        + CHARACTER_HELP)
    parser.add_argument("--vmc", metavar="[HOST:]PORT", help=VMC_HELP)
    parser.add_argument("--realtime", action="store_true",
                        help="tick on the wall clock (to watch a --vmc stream in an avatar app), not as fast as "
                             "it goes")
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    from game.commands._gestures import add_gesture_argument
    from game.commands._settings import add_settings_argument

    add_gesture_argument(parser)
    add_settings_argument(parser)
    add_jobs_argument(parser)


VMC_HELP = ("also stream the character to a VMC Marionette (VSeeFace, EVMC4U, VMC4UE, VMC4B, ...), one OSC bundle "
            "per tick (host 127.0.0.1 when omitted; VMC's usual port is 39539; docs/vmc.md)")


def vmc_sender(address: str, what: str = "--vmc", blocking: bool = False):
    """A game.vmc.sender.VmcSender to [HOST:]PORT that reports a failure once on stderr."""
    import sys

    from game.vmc.address import parse_address
    from game.vmc.sender import VmcSender

    host, port = parse_address(address, what)
    return VmcSender(host, port, blocking=blocking, report=lambda m: print(f"wipnav {m}", file=sys.stderr))  # noqa: T201


def vmc_setup(sender):
    """run_scenario's / SimDriver's setup: the simulation streams its character through `sender`."""
    def setup(sim) -> None:
        from systems.vmc import VmcOutSystem

        sim.add_system(VmcOutSystem(sender, sim.clock))
    return setup


BODY_CHOICES = ("skinned", "full", "capsules")
BODY_HELP = ("the character's body: skinned (default: the MakeHuman body, decimated), full (every vertex of it) "
             "or capsules (the debug figure)")
CHARACTER_HELP = ("default; default:CLIPS (the default humanoid with other clips of its skeleton); or bandai:CLIPS "
                  "(the Bandai Namco dataset-2 skeleton with its BVH takes). CLIPS: a file, a folder or a glob; with "
                  "runs among them the character runs in place too")


def character_arg(spec: str, build: bool = False):
    """--character SPEC checked: the spec with its clip pattern made absolute
    (game.character.absolute_character), or with `build` the CharacterSpec it names; a bad one is
    a one-line error naming the option."""
    from game.character import absolute_character, character_from_spec
    from game.errors import InputError

    try:
        return character_from_spec(spec) if build else absolute_character(spec)
    except InputError as e:
        raise InputError("--character", str(e)) from None


def with_character(scenario, spec: str):
    """The scenario walking the character --character names, its name suffixed by the kind (so
    its default folder is runs/NAME-bandai, beside the scenario's own)."""
    character = character_arg(spec)
    return scenario.replace(character=character, name=f"{scenario.name}-{character.partition(':')[0]}")


def with_gestures(scenario, specs: list[str]):
    """The scenario running the --gesture specs too (each checked now: game.commands._gestures)."""
    from game.commands._gestures import checked_gestures

    return scenario.replace(gestures=(*scenario.gestures, *checked_gestures(specs))) if specs else scenario


def compile_notice(prog: str) -> bool:
    """Say on stderr that the first run compiles the kernels (the run seems stuck meanwhile);
    whether it had to."""
    import sys

    from game.motion.kernels import compiled_on_disk

    if compiled_on_disk():
        return False
    print(f"wipnav {prog}: compiling the motion kernels (the first run only, about 20 s) ...",  # noqa: T201
          file=sys.stderr, flush=True)
    return True


def parse_size(text: str, what: str) -> tuple[int, int]:
    from game.errors import InputError

    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(what, f"must look like 640x360, not {text!r}") from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320):
        raise InputError(what, f"{w}x{h} is out of range (16x16 to 7680x4320)")
    return w, h


def run_with_progress(scenario, quiet: bool = False, setup=None, realtime: bool = False):
    """run_scenario (with the skinned body's measures) with a rich progress bar when stderr is a terminal."""
    import sys

    from game.scenario import run_scenario

    if quiet or not sys.stderr.isatty():
        return run_scenario(scenario, setup=setup, realtime=realtime, skin=True)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn(f"[bold]{scenario.name}[/]"), BarColumn(), TextColumn("{task.fields[t]:6.1f} s simulated"),
               TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("run", total=scenario.duration, t=0.0)
        return run_scenario(scenario, progress=lambda t, _d: bar.update(task, completed=t, t=t), setup=setup,
                            realtime=realtime, skin=True)


def summary(result, paths) -> str:
    lines = [f"{result.scenario.name}: {len(result.trace)} ticks, {result.trace.t[-1]:.1f} s simulated in "
             f"{result.metrics['wall_s']:.1f} s"]
    lines += [f"  {k:26s} {v}" for k, v in result.metrics.items()]
    lines.append(f"  wrote {', '.join(str(p) for p in paths)}")
    lines += [f"  EXPECTATION NOT MET: {f}" for f in result.failures]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from game.commands._progress import jobs_of
    from game.scenario import save_result

    jobs = jobs_of(args)
    scenarios = [prepared(spec, args) for spec in args.scenarios]
    size = parse_size(args.video_size, "--video-size")
    if len(scenarios) > 1:
        return run_several(scenarios, args, jobs)
    scenario = scenarios[0]
    if args.video:
        from game.export import check_video_path

        check_video_path(args.video)                  # before the run, not after it
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    sender = vmc_sender(args.vmc) if args.vmc else None
    compile_notice("run")
    try:
        result = run_with_progress(scenario, args.quiet, vmc_setup(sender) if sender else None, args.realtime)
    finally:
        if sender is not None:
            sender.close()
    paths = save_result(result, out)
    if args.bvh:
        from game.export import save_trace_bvh

        paths.append(save_trace_bvh(result.trace, args.bvh, name=scenario.name))
    if args.video:
        from game.export import save_video

        paths.append(save_video(result.trace, scenario.level, args.video, size=size, text=f"scenario {scenario.name}",
                                body=args.body))
    if not args.quiet:
        print(summary(result, paths))  # noqa: T201
        if sender is not None:
            print(f"  vmc: {sender.sent} bundles sent to {sender.where}"  # noqa: T201
                  + (f", {sender.failed} could not be ({sender.error})" if sender.failed else ""))
    return 0 if result.ok else 1


def prepared(spec: str, args: argparse.Namespace):
    """The scenario SPEC names with --duration, --character, --gesture and --set applied (bad input:
    one line)."""
    from game.commands._settings import with_settings
    from game.errors import InputError
    from game.scenario import load_scenario

    scenario = load_scenario(spec)
    if args.duration is not None:
        if not args.duration > 0:
            raise InputError("--duration", f"must be a positive number of seconds, not {args.duration}")
        scenario = scenario.replace(duration=float(args.duration))
    if args.character is not None:
        scenario = with_character(scenario, args.character)
    return with_settings(with_gestures(scenario, args.gesture), args.settings)


def run_several(scenarios: list, args: argparse.Namespace, jobs: int) -> int:
    """Several scenarios, each run and saved (into --out/NAME, or runs/NAME) by a worker process
    (game.analysis.run_jobs, in the order given); then each one's summary in that order."""
    from pathlib import Path

    from game.analysis import run_jobs
    from game.commands._progress import progress_bar
    from game.errors import InputError

    for option in ("bvh", "video", "vmc"):
        if getattr(args, option):
            raise InputError(f"--{option}", "takes one scenario; run the others without it")
    names = [sc.name for sc in scenarios]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(" ".join(args.scenarios), f"two scenarios would write one folder ({', '.join(twice)}): "
                                                     "run them apart with --out")
    root = Path(args.out) if args.out else Path("runs")
    compile_notice("run")
    with progress_bar(None if not args.quiet else False) as bar:
        done = run_jobs(_run_job, [(sc, str(root / sc.name)) for sc in scenarios], jobs, bar("scenarios"))
    if not args.quiet:
        print("\n".join(text for text, _ in done))  # noqa: T201
    return 0 if all(ok for _, ok in done) else 1


def _run_job(job: tuple) -> tuple[str, bool]:
    """One scenario of `run_several` in a worker: run, save, and its summary and whether its
    expectations were met (what the parent prints; the trace stays in the worker)."""
    from game.scenario import run_scenario, save_result

    scenario, out = job
    result = run_scenario(scenario, skin=True)
    return summary(result, save_result(result, out)), result.ok
