"""`wipnav analyze`: run the whole headless pipeline over recordings and say when the character navigated."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)

HELP = "run the pipeline over recordings and report when the character walked or ran"
DESCRIPTION = """\
Each recording (any format `wipnav inspect` reads; --format forces one) is replayed through the
whole pipeline (sensor, retarget, contacts, gestures, navigation, splice, locomotion) headless at
the simulation rate. Reported: the user's landings as ContactSystem saw them, and the intervals
in which the character moved forward (speed > 0.05 m/s) with the gesture that drove them. Times
are seconds from the recording's first frame.

  wipnav analyze ../shared/data/kinect/kinder-gator-dev/Adults/POSE-p565_17-Walk-in-place-1469182674379.csv
  wipnav analyze --json A.csv B.csv          # a JSON array, one object per file with its "file"
  wipnav analyze --mode faithful A.csv       # the paper's contact rule and start rule
  wipnav analyze --set sensor.unswap_feet=true A.txt    # any setting on top of the mode
  wipnav analyze --jobs 2 DIR/*.csv          # on 2 worker processes (default: every core); the
                                             # results and their order do not depend on it
  wipnav analyze ../shared/data/kinect/msr-action3d-dev    # a folder: every recording under it
                                             # (by content, in path order; READMEs passed over)
  wipnav analyze vmc:39539 --seconds 30      # a VMC tracker's stream (docs/vmc.md): recorded until
                                             # 30 s of it have come or it is silent for 2 s
  wipnav analyze A.csv --gesture my_pkg.moves:Wave    # and a gesture of your own (repeatable)

The actions the character played (a jump, a kick: docs/actions.md) are listed after the intervals;
their own root motion is not an interval.

JSON (one file: one object; several, or a folder: an array, each object with "file" first):
  {"frames": int, "duration_s": float, "landings": [{"foot": "left"|"right", "t": float}, ...],
   "intervals": [{"gesture": "walk_in_place"|"run_in_place", "start": float, "end": float}, ...],
   "mean_target_speed_mps": float,
   "events": [{"gesture": str, "kind": str, "t": float}, ...]}      every gesture event, in time order
                                                                   (an action asked for: kind "action")
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from game.commands._progress import add_jobs_argument
    from game.sensor.formats import FORMATS

    parser.add_argument("recordings", nargs="+", metavar="RECORDING",
                        help="recording files, folders of them, or vmc:[HOST:]PORT: a VMC Performer's stream "
                             "to this port")
    parser.add_argument("--seconds", type=float, metavar="S",
                        help="vmc: stop after S seconds of the stream (else when it is silent for 2 s)")
    parser.add_argument("--format", choices=FORMATS, default=None, help="force the recording format")
    parser.add_argument("--json", action="store_true", help="print JSON (see above)")
    parser.add_argument("--mode", choices=("adaptive", "faithful"), default="adaptive",
                        help="contact and start rules: adaptive (default) or the paper's (faithful)")
    from game.commands._gestures import add_gesture_argument
    from game.commands._settings import add_settings_argument

    add_settings_argument(parser)
    add_gesture_argument(parser)
    add_jobs_argument(parser)


def format_analysis(a) -> str:
    lines = [f"{a.file}: {a.frames} frames, {a.duration_s:.2f} s, {len(a.landings)} landings"]
    if not a.intervals:
        lines.append("  the character did not move")
    for i in a.intervals:
        lines.append(f"  {i.gesture:<14} {i.start:7.2f} - {i.end:7.2f} s  ({i.end - i.start:.2f} s)")
    if a.intervals:
        lines.append(f"  mean target speed while moving: {a.mean_target_speed_mps:.2f} m/s")
    for p in a.actions:
        name = p.action + (f" ({p.foot})" if p.foot else "")
        lines.append(f"  action {name:<14} {p.t:7.2f} s  (asked by {p.gesture})")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from game.analysis import analyze_sequences
    from game.commands._gestures import checked_gestures
    from game.commands._progress import jobs_of, progress_bar
    from game.commands._settings import on_mode, settings_table
    from game.errors import InputError
    from game.sensor.formats import read_recording

    if args.seconds is not None and not args.seconds > 0:
        raise InputError("--seconds", f"must be a positive number of seconds, not {args.seconds}")
    gestures = checked_gestures(args.gesture)
    mode = on_mode(args.mode, settings_table(args.settings))
    streams = [p for p in args.recordings if p.startswith("vmc:")]
    if args.seconds is not None and not streams:
        raise InputError("--seconds", "is for vmc:[HOST:]PORT streams (a recording is analysed whole)")
    jobs = jobs_of(args)
    recordings, folder = expand_folders(args.recordings, args.format)
    files = [p for p in recordings if p not in streams]
    missing = next((p for p in files if not Path(p).is_file()), None)
    if missing is not None:                       # (before any work: the commonest mistake, a path)
        read_recording(missing, format=args.format)
    # the streams are recorded first, here; each file is read by the worker that analyses it (a
    # file that cannot be read: its one line, exit 2, and no results printed)
    seqs = {p: record_stream(p, args.seconds) for p in streams}
    with progress_bar() as bar:
        results = analyze_sequences([(p, seqs.get(p)) for p in recordings], mode, jobs,
                                    bar("recordings") if len(recordings) > 1 else None, format=args.format,
                                    gestures=gestures)
    if args.json:
        if len(results) == 1 and not folder:
            out = results[0].to_json()
        else:
            out = [a.to_json(with_file=True) for a in results]
        print(json.dumps(out))  # noqa: T201
    else:
        print("\n".join(format_analysis(a) for a in results))  # noqa: T201
    return 0


def expand_folders(paths: list[str], format: str | None = None) -> tuple[list[str], bool]:  # noqa: A002
    """The recordings to analyse: each folder among `paths` replaced by the recordings under it
    (game.sensor.formats.recordings_in), and whether there was a folder (its results are then an
    array, however many it holds). A folder with none is an InputError that names it."""
    from pathlib import Path

    from game.errors import InputError
    from game.sensor.formats import FORMATS, recordings_in

    out, folder = [], False
    for p in paths:
        if p.startswith("vmc:") or not Path(p).is_dir():
            out.append(p)
            continue
        found = recordings_in(p, format)
        if not found:
            kind = format or ", ".join(FORMATS)
            raise InputError(p, f"no recording in this folder (looked for {kind} files by their content)")
        out.extend(str(f) for f in found)
        folder = True
    return out, folder


VMC_SILENCE_S = 2.0      # a VMC stream that sends nothing this long has ended
VMC_FIRST_WAIT_S = 30.0  # how long to wait for a VMC stream to start


def record_stream(spec: str, seconds: float | None):
    """A VMC stream as a FrameSequence: every frame until `seconds` of it (sender time) or
    VMC_SILENCE_S without a datagram; InputError if nothing came in VMC_FIRST_WAIT_S."""
    import sys

    from game.errors import InputError
    from game.sensor.sources import open_source

    source = open_source(spec)
    print(f"wipnav analyze: listening on {source.name} (until {f'{seconds:g} s of the stream or ' if seconds else ''}"  # noqa: T201
          f"{VMC_SILENCE_S:g} s without a datagram)", file=sys.stderr, flush=True)
    try:
        seq = source.collect(seconds, silence=VMC_SILENCE_S, first_wait=VMC_FIRST_WAIT_S)
    finally:
        source.close()
    if not len(seq) or not seq.tracked.any():
        d = source.decoder
        got = (f"{d.datagrams} datagrams, {d.malformed} malformed, {d.partial} partial" if d.datagrams
               else f"nothing in {VMC_FIRST_WAIT_S:g} s")
        raise InputError(spec, f"no tracked VMC frame received ({got})")
    return seq
