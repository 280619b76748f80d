"""`[HOST:]PORT` arguments (--vmc, vmc-send --to, the vmc: source): host 127.0.0.1 when omitted."""

from __future__ import annotations

from game.errors import InputError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 39539          # the Marionette port VMC applications use by default


def parse_address(text: str, what: str, allow_zero: bool = False) -> tuple[str, int]:
    """(host, port) of "PORT", "HOST:PORT" or "[IPV6]:PORT"; an InputError naming `what` if bad.
    Port 0 (any free port) only where `allow_zero` (a listener)."""
    raw = str(text).strip()
    host, sep, port_text = raw.rpartition(":")
    if not sep:
        host, port_text = DEFAULT_HOST, raw
    host = host.strip("[]") or DEFAULT_HOST
    try:
        port = int(port_text)
    except ValueError:
        raise InputError(what, f"{raw!r} is not [HOST:]PORT (e.g. {DEFAULT_PORT} or "
                               f"192.168.1.20:{DEFAULT_PORT})") from None
    low = 0 if allow_zero else 1
    if not low <= port <= 65535:
        raise InputError(what, f"port {port} is out of range ({low}-65535)")
    return host, port
