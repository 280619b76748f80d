"""Helpers of the loopback tests (127.0.0.1 only)."""

from __future__ import annotations

import socket


def free_port() -> int:
    """A UDP port on 127.0.0.1 that nothing listens on (bound by the OS, then released)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port
