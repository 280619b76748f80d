"""`wipnav gestures`: the gesture systems a name can give (shipped, and installed packages')."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)

HELP = "list the gesture systems --gesture and a scenario's gestures can name, with what each does"
DESCRIPTION = """\
Every gesture a name gives: the ones wipnav ships (walking and running in place always run; the
jump and kick action gestures run by default, [settings.actions] gestures) and those of installed
packages, which declare them in the entry-point group `wipnav.gestures`:

  [project.entry-points."wipnav.gestures"]
  hand_raise = "wipnav_hand_raise:HandRaise"

(examples/hand_raise is such a package: pip install examples/hand_raise). Any GestureSystem
subclass can also be named as MODULE:CLASS without installing it (docs/gestures.md).

  wipnav gestures
  wipnav gestures --json
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print a JSON array of {name, spec, description, origin}")


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import json

    from game.gestures import installed

    found = installed()
    if args.json:
        print(json.dumps([dataclasses.asdict(g) for g in found]))  # noqa: T201
        return 0
    width = max(len(g.name) for g in found)
    for g in found:
        print(f"{g.name:<{width}}  {g.description}")  # noqa: T201
        print(f"{'':<{width}}  {g.origin}: {g.spec}")  # noqa: T201
    return 0
