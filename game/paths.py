"""Where wipnav finds its shipped assets and keeps its cache."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT / "assets"
# the shipped walk verifier (game.motion.verifier; refit with `wipnav fit-recogniser`)
VERIFIER = ASSETS / "recogniser" / "walk-verifier.json"
ACTION_MODELS = ASSETS / "recogniser" / "actions.json"        # the jump and kick models (docs/actions.md)


def cache_dir() -> Path:
    """$WIPNAV_CACHE, else $XDG_CACHE_HOME/wipnav, else ~/.cache/wipnav (created on demand)."""
    env = os.environ.get("WIPNAV_CACHE")
    if env:
        path = Path(env)
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        path = base / "wipnav"
    path.mkdir(parents=True, exist_ok=True)
    return path


def asset(*parts: str) -> Path:
    return ASSETS.joinpath(*parts)


def output_folder(path: str | Path, error: type | None = None) -> Path:
    """The folder `path`, made if missing; `error` (an InputError class, InputError by default)
    naming it and the reason if it cannot be."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        from game.errors import InputError

        raise (error or InputError)(out, f"cannot create the output folder: {e.strerror or e}") from None
    return out
