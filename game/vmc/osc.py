"""VMC messages on the wire: bundles built (FrameEncoder) and datagrams parsed with python-osc, and
the decoder that groups a Performer's datagrams into frames.

What wipnav sends per frame (one bundle, in this order), as the Marionette spec reads it:

    /VMC/Ext/OK        (int) loaded=1, (int) calibration state=3 (calibrated), (int) calibration
                       mode=0 (normal), (int) tracking status (1 tracked, 0 lost)   [VMC v2.7]
    /VMC/Ext/T         (float) the sender's time, seconds
    /VMC/Ext/Root/Pos  (string) "root", (float) p.x p.y p.z, (float) q.x q.y q.z q.w
    /VMC/Ext/Bone/Pos  (string) HumanBodyBones name, (float) p.x p.y p.z, (float) q.x q.y q.z q.w

Reading, Performers differ: some send everything in one bundle with T first, the reference
(Virtual Motion Capture) sends the bones in one bundle and OK and T as separate messages after
it, some split the bones over several datagrams. `VmcDecoder` therefore closes a frame when the
bones received since the last frame include every bone Unity requires (bones.REQUIRED): at a
/VMC/Ext/T message, or at the end of a datagram. Its time is the T of the same datagram, else the
last T received plus the time since it arrived (the sender's clock carried on), else the
receiver's clock. A frame that a new frame's bones (a bone repeated) or a T closes before it is
complete is *partial*: counted and skipped. A datagram that python-osc cannot parse, or with a
known message of the wrong arguments (types, count, NaN or infinite numbers, a zero quaternion,
a position beyond 10 km), is *malformed*: counted and skipped whole, so a frame never mixes good
and bad values. Other addresses (blend shapes, cameras, trackers, ...) and bones wipnav does not
use (eyes, fingers, names outside HumanBodyBones) are read past. /VMC/Ext/OK with loaded = 0 or
tracking status = 0 makes an untracked frame.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_bundle_builder import IMMEDIATELY
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.parsing import osc_types

from game.vmc.bones import BODY_BONES, BODY_INDEX, REQUIRED, from_unity

OK, TIME, ROOT, BONE = "/VMC/Ext/OK", "/VMC/Ext/T", "/VMC/Ext/Root/Pos", "/VMC/Ext/Bone/Pos"
MAX_POSITION = 1e4            # m: a bone or root further out than 10 km is a corrupt value
LOADED, CALIBRATED, NORMAL_MODE = 1, 3, 0


# --------------------------------------------------------------------------------------------
# Building

def message(address: str, *args: str | int | float) -> OscMessage:
    """One OSC message with typed arguments (python-osc): str -> s, int -> i, float -> f (VMC's
    32-bit float)."""
    b = OscMessageBuilder(address=address)
    for a in args:
        b.add_arg(a, "s" if isinstance(a, str) else "i" if isinstance(a, int) else "f")
    return b.build()


class FrameEncoder:
    """The bundles of one set of bones (module docstring's messages, in its order).

    python-osc builds each message's constant part once (address, type tags, the bone's name: all
    of it but the seven floats), and each frame's floats are packed into them as OSC writes them
    (big-endian 32-bit). Hand-written because python-osc's builders parse back every message and
    bundle they build (OscMessage(dgram), OscBundle(dgram)): a frame of 16 bones took 275 us with
    them, 6 us this way (the default character; `wipnav bench` times the whole of --vmc); the bytes are
    the builders' exactly (tests/vmc/test_osc.py compares them).
    """

    def __init__(self, names: tuple[str, ...]) -> None:
        zeros = [0.0] * 7
        self.names = names
        self._bones = [message(BONE, n, *zeros).dgram[:-28] for n in names]
        self._root = message(ROOT, "root", *zeros).dgram[:-28]
        self._time = message(TIME, 0.0).dgram[:-4]
        self._ok = {tracked: _sized(message(OK, LOADED, CALIBRATED, NORMAL_MODE, int(tracked)).dgram)
                    for tracked in (False, True)}
        self._head = b"#bundle\x00" + osc_types.write_date(IMMEDIATELY)

    def encode(self, t: float, tracked: bool, root: tuple[np.ndarray, np.ndarray] | None = None,
               positions: np.ndarray | None = None, rotations: np.ndarray | None = None) -> bytes:
        """One frame: root (p (3,), q (4,) x y z w) and the bones' (B, 3) positions and (B, 4)
        rotations, already in Unity's axes (bones.to_unity). Without a root: OK and T only."""
        parts = [self._head, self._ok[bool(tracked)], _sized(self._time + struct.pack(">f", float(t)))]
        if root is not None:
            values = np.empty((1 + len(self.names), 7), dtype=">f4")
            values[0, :3], values[0, 3:] = root
            if self.names:
                values[1:, :3], values[1:, 3:] = positions, rotations
            packed = values.tobytes()
            parts.append(_sized(self._root + packed[:28]))
            parts += [_sized(prefix + packed[28 * (b + 1):28 * (b + 2)]) for b, prefix in enumerate(self._bones)]
        return b"".join(parts)


def _sized(dgram: bytes) -> bytes:
    """A bundle element: its size (OSC int32), then the message."""
    return struct.pack(">i", len(dgram)) + dgram


@lru_cache(maxsize=16)
def encoder(names: tuple[str, ...]) -> FrameEncoder:
    """The FrameEncoder of a set of bones (made once per set)."""
    return FrameEncoder(names)


def frame_bundle(t: float, tracked: bool, names: tuple[str, ...] = (), positions: np.ndarray | None = None,
                 rotations: np.ndarray | None = None, root: tuple[np.ndarray, np.ndarray] | None = None) -> bytes:
    """One frame as one bundle (FrameEncoder.encode of the bones `names`)."""
    return encoder(tuple(names)).encode(t, tracked, root, positions, rotations)


# --------------------------------------------------------------------------------------------
# Parsing

class Malformed(ValueError):
    """A datagram the decoder skips whole (its reason is counted, never raised to callers)."""


def messages(dgram: bytes) -> list[OscMessage]:
    """The messages of one datagram, nested bundles flattened in order (python-osc parses).
    Raises Malformed for anything python-osc cannot read."""
    try:
        if OscBundle.dgram_is_bundle(dgram):
            out: list[OscMessage] = []
            _flatten(OscBundle(dgram), out, 0)
            return out
        if OscMessage.dgram_is_message(dgram):
            return [OscMessage(dgram)]
    except Malformed:
        raise
    except Exception as e:  # noqa: BLE001 - python-osc raises ParseError, but also IndexError, struct.error
        raise Malformed(f"not OSC ({type(e).__name__})") from None
    raise Malformed("neither an OSC message nor a bundle")


def _flatten(bundle: OscBundle, out: list[OscMessage], depth: int) -> None:
    if depth > 8:
        raise Malformed("bundles nested too deep")
    for content in bundle:
        if isinstance(content, OscBundle):
            _flatten(content, out, depth + 1)
        else:
            out.append(content)


def _numbers(args: list, start: int, count: int, what: str) -> list[float]:
    vals = args[start:start + count]
    if len(vals) != count or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        raise Malformed(f"{what}: needs {count} numbers")
    out = [float(v) for v in vals]
    if not all(math.isfinite(v) for v in out):
        raise Malformed(f"{what}: a value is not finite")
    return out


def _pose(args: list, what: str) -> tuple[list[float], list[float]]:
    """(p, q) of a Root/Pos or Bone/Pos message (Unity axes, q xyzw), checked."""
    if not args or not isinstance(args[0], str):
        raise Malformed(f"{what}: the first argument must be a name")
    p = _numbers(args, 1, 3, what)
    q = _numbers(args, 4, 4, what)
    if max(abs(v) for v in p) > MAX_POSITION:
        raise Malformed(f"{what}: position beyond {MAX_POSITION:g} m")
    if sum(v * v for v in q) < 1e-12:
        raise Malformed(f"{what}: zero quaternion")
    return p, q


@dataclass(frozen=True, eq=False)
class DecodedFrame:
    """One frame of a Performer, in wipnav's axes (bones.from_unity).

    t:               the sender's time (s; module docstring for frames without their own T)
    tracked:         False for /VMC/Ext/OK saying no model is loaded or tracking is lost
    names:           the body bones received, parents first (a subsequence of bones.BODY_BONES)
    positions:       (B, 3) local positions; rotations (B, 4) local rotations (w, x, y, z)
    root_position, root_rotation: the root transform (identity at the origin if never sent)
    """

    t: float
    tracked: bool
    names: tuple[str, ...] = ()
    positions: np.ndarray | None = None
    rotations: np.ndarray | None = None
    root_position: np.ndarray | None = None
    root_rotation: np.ndarray | None = None


class VmcDecoder:
    """Datagrams -> frames (module docstring); pure: the caller gives each datagram's arrival time.

    Counters: datagrams, frames, malformed, partial, untracked; `last_error` the last malformed
    reason.
    """

    def __init__(self) -> None:
        self.datagrams = self.frames = self.malformed = self.partial = self.untracked = 0
        self.last_error = ""
        self._pending: dict[str, tuple[list[float], list[float]]] = {}
        self._root: tuple[list[float], list[float]] = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
        self._last_t: tuple[float, float] | None = None        # (sender T, arrival time)

    def feed(self, dgram: bytes, now: float) -> list[DecodedFrame]:
        """The frames one datagram completes (usually none or one)."""
        self.datagrams += 1
        try:
            parsed = [self._check(m) for m in messages(dgram)]
        except Malformed as e:
            self.malformed += 1
            self.last_error = str(e)
            return []
        out: list[DecodedFrame] = []
        own_t: float | None = None
        lost = False
        for kind, value in parsed:
            if kind == TIME:
                own_t = float(value)
                self._last_t = (own_t, now)
                if self._pending:
                    self._close(own_t, not lost, out)
            elif kind == BONE:
                name, pose = value
                if name in self._pending:            # a new frame began before this one completed
                    self._drop_partial()
                self._pending[name] = pose
            elif kind == ROOT:
                self._root = value
            elif kind == OK:
                lost = lost or not value
        if self._pending and REQUIRED <= self._pending.keys():
            self._close(self._time(own_t, now), not lost, out)
        elif lost and not self._pending and not out:
            self.untracked += 1
            out.append(DecodedFrame(self._time(own_t, now), False))
        return out

    # -- helpers -----------------------------------------------------------------------------------
    def _check(self, m: OscMessage) -> tuple[str, object]:
        """(kind, value) of a message wipnav reads, ("", None) for one it reads past; Malformed
        for a known message with bad arguments."""
        addr, args = m.address, list(m.params)
        if addr == BONE:
            p, q = _pose(args, "Bone/Pos")
            name = args[0]
            # eyes, fingers and names outside HumanBodyBones (a sender's extras) are read past
            return (BONE, (name, (p, q))) if name in BODY_INDEX else ("", None)
        if addr == ROOT:
            return ROOT, _pose(args, "Root/Pos")
        if addr == TIME:
            return TIME, _numbers(args, 0, 1, "T")[0]
        if addr == OK:
            if not args or not all(isinstance(v, int) and not isinstance(v, bool) for v in args):
                raise Malformed("OK: needs integers")
            return OK, bool(args[0]) and (len(args) < 4 or bool(args[3]))
        return "", None

    def _time(self, own_t: float | None, now: float) -> float:
        if own_t is not None:
            return own_t
        if self._last_t is not None:
            return self._last_t[0] + (now - self._last_t[1])
        return now

    def _drop_partial(self) -> None:
        self.partial += 1
        self._pending = {}

    def _close(self, t: float, tracked: bool, out: list[DecodedFrame]) -> None:
        if not REQUIRED <= self._pending.keys():
            self._drop_partial()
            return
        names = tuple(n for n in BODY_BONES if n in self._pending)
        raw = [self._pending[n] for n in names]
        pos, rot = from_unity(np.array([p for p, _ in raw]), np.array([q for _, q in raw]))
        rp, rq = from_unity(np.array(self._root[0]), np.array(self._root[1]))
        self._pending = {}
        self.frames += 1
        if not tracked:
            self.untracked += 1
        out.append(DecodedFrame(float(t), tracked, names, pos, rot, rp, rq))
