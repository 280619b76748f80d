"""`wipnav vmc-send`: play a recording as a VMC Performer (docs/vmc.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

NAME = "vmc-send"
HELP = "play a recording as a VMC Performer: its joints as humanoid bones to a VMC Marionette"
DESCRIPTION = """\
Plays any recording wipnav reads (wipnav inspect's formats) as a VMC Performer: the user's
humanoid is measured on the recording, every frame's joints become Unity HumanBodyBones rotations
relative to the VRM T-pose (Unity's axes), one OSC bundle per frame (/VMC/Ext/OK, /VMC/Ext/T with
the frame's time, /VMC/Ext/Root/Pos, /VMC/Ext/Bone/Pos per bone). Test a chain without a tracker:

  wipnav vmc-send session.wnr --to 39539 --realtime          into VSeeFace / EVMC4U on this machine
  wipnav vmc-send walk.csv --to 192.168.1.20:39539 --realtime --rigid
  wipnav analyze vmc:39540 --seconds 30 &  wipnav vmc-send walk.csv --to 39540

Without --realtime the frames go out as fast as the socket takes them (for wipnav's own
`analyze vmc:`, which reads the sender's time stamps). --rigid sends the calibrated bone lengths
every frame instead of each frame's own (for avatar apps that apply bone positions).
Exit status: 0 when every frame was sent, 1 when some could not be (said once), 2 on bad input."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from game.sensor.formats import FORMATS

    parser.add_argument("recording", metavar="RECORDING", help="a recording file (any format wipnav reads)")
    parser.add_argument("--to", required=True, metavar="[HOST:]PORT",
                        help="the Marionette's address (host 127.0.0.1 when omitted; VMC's usual port is 39539)")
    parser.add_argument("--realtime", action="store_true", help="pace the frames by their time stamps")
    parser.add_argument("--rigid", action="store_true",
                        help="send the calibrated bone lengths every frame (not each frame's own)")
    parser.add_argument("--format", choices=FORMATS, default=None, help="force the recording format")


def run(args: argparse.Namespace) -> int:
    import time

    from game.commands.run import vmc_sender
    from game.sensor.formats import read_recording
    from game.vmc.performer import RecordingPerformer, send_recording

    sender = vmc_sender(args.to, "--to", blocking=True)
    try:
        seq = read_recording(args.recording, format=args.format)
        performer = RecordingPerformer(seq, rigid=args.rigid)
        start = time.perf_counter()
        sent = send_recording(performer, sender, realtime=args.realtime)
    finally:
        sender.close()
    cal = performer.calibration
    length = float(performer.times[-1]) if len(performer) else 0.0
    humanoid = (f"the user's humanoid measured on {cal.frames} frames, {cal.height:.2f} m" if cal.frames
                else f"no frame with every joint: the standard humanoid at {cal.height:.2f} m")
    print(f"{args.recording}: sent {sent} of {len(performer)} frames ({length:.2f} s) to {sender.where} in "  # noqa: T201
          f"{time.perf_counter() - start:.2f} s; {humanoid}")
    return 0 if sent == len(performer) else 1
