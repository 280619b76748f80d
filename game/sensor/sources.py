"""open_source(spec): the one way every command gets a SensorSource.

Specs:
    performer            the virtual performer, seed 0
    performer:SEED       the virtual performer with an integer seed
    replay:FILE          a recording (any known format, detected from content; format= forces one)
    openni               the first OpenNI2 device, skeletons from NiTE2
    openni:URI           a given OpenNI2 device URI, or an .oni file recorded by OpenNI
    vmc:[HOST:]PORT      a VMC Performer (a tracker) sending to this port (game.vmc.source; host
                         127.0.0.1 when omitted)
    FILE                 a plain path to an existing recording: the same as replay:FILE

Options are keyword arguments of the source's constructor (VirtualPerformer, ReplaySource plus
`format`, OpenNISource); an unknown option is an error naming the accepted ones.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import TYPE_CHECKING, Any

from game.errors import InputError
from game.sensor.formats import FORMATS, detect_format, measured_fps, read_recording

if TYPE_CHECKING:
    from game.sensor.frame import SensorSource

__all__ = ["FORMATS", "detect_format", "measured_fps", "open_source", "read_recording", "SPEC_HELP"]

SPEC_HELP = "performer[:SEED], replay:FILE, openni[:URI], vmc:[HOST:]PORT or a recording file"


def _check_options(spec: str, cls: type, options: dict[str, Any], extra: tuple[str, ...] = ()) -> None:
    accepted = [p for p in inspect.signature(cls).parameters if p not in ("self",)] + list(extra)
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise InputError(spec, f"unknown option {unknown[0]!r} for this source (accepted: {', '.join(accepted)})")


def open_source(spec: str, **options: Any) -> SensorSource:
    """A SensorSource from a spec string (module docstring)."""
    spec = str(spec).strip()
    kind, _, arg = spec.partition(":")
    if kind == "performer":
        from game.sensor.performer import VirtualPerformer

        _check_options(spec, VirtualPerformer, options)
        if arg:
            try:
                options["seed"] = int(arg)
            except ValueError:
                raise InputError(spec, f"the performer's seed must be an integer, not {arg!r}") from None
        return VirtualPerformer(**options)
    if kind == "openni":
        from game.sensor.openni import OpenNISource

        _check_options(spec, OpenNISource, options)
        if arg:
            options["uri"] = arg
        return OpenNISource(**options)
    if kind == "vmc":
        from game.vmc.address import parse_address
        from game.vmc.source import VmcSource

        if {"port", "host"} & set(options):
            raise InputError(spec, "the host and port come from the spec: vmc:[HOST:]PORT")
        _check_options(spec, VmcSource, options)
        if not arg:
            raise InputError(spec, "vmc needs a port: vmc:[HOST:]PORT (VMC's usual port is 39539)")
        host, port = parse_address(arg, spec, allow_zero=True)
        return VmcSource(port, host, **options)
    if kind == "replay":
        if not arg:
            raise InputError(spec, "replay needs a file: replay:FILE")
        return _replay(spec, Path(arg), options)
    if Path(spec).exists():
        return _replay(spec, Path(spec), options)
    raise InputError(spec, f"unknown source (use {SPEC_HELP})")


def _replay(spec: str, path: Path, options: dict[str, Any]) -> SensorSource:
    from game.sensor.replay import ReplaySource

    _check_options(spec, ReplaySource, {k: v for k, v in options.items() if k not in ("seq", "name")},
                   extra=("format",))
    fmt = options.pop("format", None)
    seq = read_recording(path, format=fmt)
    return ReplaySource(seq, name=f"replay:{path}", **options)
