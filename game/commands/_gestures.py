"""`--gesture NAME|MODULE:CLASS` for play, run, analyze and eval (game.gestures)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

GESTURE_HELP = ("also run this gesture system (repeatable): a name `wipnav gestures` lists (a shipped gesture, or an "
                "installed package's), or a GestureSystem subclass as MODULE:CLASS")


def add_gesture_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--gesture", action="append", default=[], metavar="NAME|MODULE:CLASS", help=GESTURE_HELP)


def checked_gestures(specs: list[str]) -> tuple[str, ...]:
    """--gesture specs, each loaded once now: a bad one is its one-line error (exit 2) before any work."""
    from game.config import SimConfig
    from game.gestures import load_gestures

    load_gestures(specs, SimConfig().actions.gestures)
    return tuple(specs)
