"""Sending VMC: a UDP sender that never stops the simulation, and the character's bundle of a tick.

`VmcSender(host, port)` resolves the host once (an unknown host is bad input: InputError, exit 2
in the CLI) and sends each datagram on a connected UDP socket, so that the kernel reports what
it can: no route to the host, the network down, and (on the loopback and most LANs) a port
nobody listens on, as "connection refused" on a later send. A failure is counted, reported once
through `report` (the CLI prints it on stderr), and the next datagram is tried as if nothing had
happened: a Marionette started later starts receiving. In the simulation the socket is
non-blocking (a full send buffer drops the tick's bundle rather than stall the tick).
"""

from __future__ import annotations

import logging
import socket
from typing import TYPE_CHECKING

from game.errors import InputError
from game.vmc import osc
from game.vmc.bones import CharacterRig, pose_to_bones, to_unity

if TYPE_CHECKING:
    from collections.abc import Callable

    from components.locomotion import Locomotion
    from components.pose import GlobalPose

log = logging.getLogger("wipnav.vmc")


class VmcSender:
    """Datagrams to one Marionette (module docstring).

    sent, failed: counts; error: the first failure's reason ("" while none); report(message) is
    called once, at the first failure (default: a logging warning).
    """

    def __init__(self, host: str, port: int, *, blocking: bool = False,
                 report: Callable[[str], None] | None = None) -> None:
        self.host, self.port = host, int(port)
        self.where = f"{host}:{port}"
        self.report = report or log.warning
        self.sent = self.failed = 0
        self.error = ""
        try:
            info = socket.getaddrinfo(host, self.port, type=socket.SOCK_DGRAM)
        except (socket.gaierror, UnicodeError) as e:
            raise InputError(f"vmc {self.where}", f"cannot resolve the host ({e})") from None
        family, kind, proto, _, self.address = info[0]
        self._sock = socket.socket(family, kind, proto)
        self._sock.setblocking(blocking)
        self._connected = False
        self._connect()

    def _connect(self) -> None:
        try:
            self._sock.connect(self.address)
            self._connected = True
        except OSError as e:                 # no route now; sends retry the connect
            self._fail(e)

    def send(self, data: bytes) -> bool:
        """Send one datagram; False (counted, reported once) if it could not be sent."""
        if not self._connected:
            self._connect()
            if not self._connected:
                return False
        try:
            self._sock.send(data)
        except OSError as e:
            self._fail(e)
            return False
        self.sent += 1
        return True

    def _fail(self, e: OSError) -> None:
        self.failed += 1
        if not self.error:
            self.error = e.strerror or type(e).__name__
            self.report(f"vmc: cannot send to {self.where} ({self.error}); the simulation goes on, "
                        "and sending goes on trying")

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> VmcSender:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def character_bundle(rig: CharacterRig, gpose: GlobalPose, loc: Locomotion, t: float, tracked: bool) -> bytes:
    """The bundle of one tick of a character: its final pose (GlobalPose) as the rig's bones, its
    ground point and heading (Locomotion) as the root, the simulation time as /VMC/Ext/T."""
    root_p, root_q, pos, rot = pose_to_bones(rig, gpose.rotations, gpose.positions, loc.position, loc.heading)
    rp, rq = to_unity(root_p, root_q)
    bp, bq = to_unity(pos, rot)
    return osc.frame_bundle(t, tracked, rig.bones, bp, bq, (rp, rq))
