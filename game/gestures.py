"""Gesture systems by name or by MODULE:CLASS (docs/gestures.md, "Adding a gesture").

    from game.gestures import load_gesture, installed
    load_gesture("kick")                    # a shipped gesture, or an installed package's, by name
    load_gesture("my_pkg.moves:Wave")       # any importable GestureSystem subclass
    installed()                             # what `wipnav gestures` lists

Where names come from: the gestures wipnav ships (BUILTIN), then the entry-point group
`wipnav.gestures` of every installed distribution (importlib.metadata): a package declares

    [project.entry-points."wipnav.gestures"]
    hand_raise = "wipnav_hand_raise:HandRaise"

and `wipnav play --gesture hand_raise`, a scenario's `gestures = ["hand_raise"]` and
`Simulation(gestures=[load_gesture("hand_raise")])` find it. A spec that cannot be loaded (an unknown
name, no such module, no such class, a class that is not a systems.gesture.GestureSystem, a
constructor that raises) is a GestureError naming the spec and the reason: one line, exit status 2.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from importlib import metadata
from typing import TYPE_CHECKING

from game.errors import GestureError

if TYPE_CHECKING:
    from collections.abc import Iterable

GROUP = "wipnav.gestures"
# the gestures wipnav ships that a simulation runs only when asked (the shipped action gestures run
# by default: [settings.actions] gestures); walking and running in place always run
BUILTIN = {"jump": "systems.actions:JumpGesture", "kick": "systems.actions:KickGesture"}
ALWAYS_ON = {"walk_in_place": "systems.gesture:WalkInPlaceSystem", "run_in_place": "systems.gesture:RunInPlaceSystem"}


@dataclass(frozen=True)
class GestureInfo:
    """One gesture `wipnav gestures` lists: its name, MODULE:CLASS, one-line description, origin."""

    name: str
    spec: str
    description: str
    origin: str


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=GROUP)}


def _import(spec: str, what: str):
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise GestureError(what, "a gesture is a name (wipnav gestures lists them) or MODULE:CLASS")
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise GestureError(what, f"no module {module!r} ({e})") from None
    obj = mod
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise GestureError(what, f"module {module!r} has no {attr!r}")
        obj = getattr(obj, part)
    return obj


def gesture_class(spec: str) -> type:
    """The GestureSystem subclass a spec names (GestureError if it names none)."""
    from systems.gesture import GestureSystem

    spec = str(spec).strip()
    if ":" in spec:
        cls = _import(spec, spec)
    elif spec in BUILTIN:
        cls = _import(BUILTIN[spec], spec)
    else:
        eps = _entry_points()
        if spec not in eps:
            known = ", ".join(sorted({*BUILTIN, *eps})) or "none"
            raise GestureError(spec, f"unknown gesture (installed: {known}; or give MODULE:CLASS)")
        try:
            cls = eps[spec].load()
        except Exception as e:          # noqa: BLE001 (an installed package's import may raise anything)
            raise GestureError(spec, f"its entry point {eps[spec].value!r} cannot be loaded: "
                                     f"{type(e).__name__}: {e}") from None
    if not (inspect.isclass(cls) and issubclass(cls, GestureSystem)):
        raise GestureError(spec, f"{getattr(cls, '__qualname__', cls)!s} is not a gesture system "
                                 "(a subclass of systems.gesture.GestureSystem)")
    return cls


def load_gesture(spec: str):
    """A new instance of the gesture a spec names (module docstring); GestureError if it cannot be built."""
    cls = gesture_class(spec)
    try:
        return cls()
    except Exception as e:              # noqa: BLE001 (a plug-in's constructor may raise anything)
        raise GestureError(spec, f"{cls.__qualname__}() raised {type(e).__name__}: {e}") from None


def load_gestures(specs: Iterable[str], running: Iterable[str] = ()) -> list:
    """Instances of the gestures the specs name, in order, leaving out those the simulation runs
    anyway (`running`: the names of the shipped action gestures its config runs) and repeats; two
    different gestures of one name are a GestureError (they would share one state and one event name)."""
    out, names = [], {}
    for spec in specs:
        cls = gesture_class(spec)
        name = getattr(cls, "name", "")
        if name in names:
            if names[name] is cls:
                continue
            raise GestureError(spec, f"its name {name!r} is also {names[name].__module__}.{names[name].__qualname__}'s")
        names[name] = cls
        if name in set(running) and spec in (name, BUILTIN.get(name)):
            continue
        out.append(load_gesture(spec))
    return out


def _description(cls: type) -> str:
    """A gesture class's one-line description: the first sentence of its docstring."""
    doc = (inspect.getdoc(cls) or "").strip()
    first = " ".join(doc.split("\n\n")[0].split())
    return first.split(". ")[0].rstrip(".") if first else ""


def installed() -> list[GestureInfo]:
    """Every gesture a name can give: the shipped ones (always on, and on by default) and those of
    the installed packages' `wipnav.gestures` entry points; an entry point that cannot be loaded is
    listed with the reason."""
    out = []
    for name, spec in ALWAYS_ON.items():
        out.append(GestureInfo(name, spec, _description(_import(spec, name)), "wipnav (always on)"))
    for name, spec in BUILTIN.items():
        out.append(GestureInfo(name, spec, _description(_import(spec, name)), "wipnav (on by default)"))
    for name, ep in sorted(_entry_points().items()):
        dist = ep.dist.name if getattr(ep, "dist", None) is not None else "?"
        try:
            desc = _description(gesture_class(name))
        except GestureError as e:
            desc = f"cannot be loaded: {e.reason}"
        out.append(GestureInfo(name, ep.value, desc, dist))
    return out
