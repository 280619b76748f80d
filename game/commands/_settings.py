"""`--set SECTION.FIELD=VALUE`: any SimConfig setting on top of a command's mode (analyze, eval), a
scenario's settings (run) or the defaults (play), checked before anything runs (the keys a sweep
file's grid takes: docs/sweeps.md)."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)
import tomllib
from typing import Any


def add_settings_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="a setting of game.config.SimConfig over the command's own, e.g. "
                             "sensor.unswap_feet=true or walk.start_rule=lift (repeatable, applied last; the "
                             "value as in TOML, a bare word a string)")


def settings_table(items: list[str]) -> dict[str, Any]:
    """The nested override table of `--set` items; InputError (one line, exit 2) for an item that is
    not SECTION.FIELD=VALUE, an unknown setting or a value of the wrong type."""
    from game.config import SimConfig
    from game.errors import InputError
    from game.sweep import setting_table

    point: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip() or not text.strip():
            raise InputError("--set", f"{item!r} is not SECTION.FIELD=VALUE")
        point[key.strip()] = _value(text.strip())
    table = setting_table(point)
    SimConfig().with_overrides(table, "--set")         # the bad key or value, named, before any work
    return table


def _value(text: str) -> Any:
    """A TOML value (0.3, true, "lift", [1, 2]); a bare word that is not one is the string itself."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def with_settings(scenario, items: list[str]):
    """The scenario with `--set` items over its own settings (bad items: one line, exit 2)."""
    table = settings_table(items)
    return scenario.replace(config=scenario.config.with_overrides(table, "--set")) if table else scenario


def on_mode(mode: str, table: dict[str, Any]) -> str | dict[str, Any]:
    """The mode's preset (game.analysis.MODES) with the table over it; the name alone if it is empty."""
    from game import analysis as an

    return an.merge_settings(an.MODES[mode], table) if table else mode
