"""`vmc:[HOST:]PORT`: a VMC Performer (a webcam or VR tracker, or `wipnav vmc-send`) as the sensor.

VmcSource listens as a Marionette on a UDP port (host 127.0.0.1 by default: give vmc:0.0.0.0:PORT
to take a tracker on another machine; port 0 picks a free one, `port` says which). A background
thread reads the datagrams, groups them into frames (game.vmc.osc.VmcDecoder: malformed and
partial bundles counted and skipped, never raised), and turns each frame into the 15 sensor joints
(game.vmc.humanoid.sensor_joints, then game.sensor.body.to_sensor: the user `distance` m in front
of a sensor `sensor_height` m above the floor, the virtual performer's defaults). Frames carry the
sender's time stamps; confidence is 1 (VMC has none); orientations only with `orientations=True`
(the bones' rotations, which retargeting then uses instead of the joint positions).

poll(t) never blocks: the newest frame since the last call (frames in between are dropped, as a
live sensor drops them), or None. A sender that goes silent is the user leaving the view: poll
returns None (SensorSystem's lost_for grows: gestures stop, docs/reliability.md), and after
`silence_s` one untracked frame (status "silent ..."); tracking resumes with the sender.
`collect(seconds, silence)` records the stream instead (what `wipnav analyze vmc:PORT` does).
"""

from __future__ import annotations

import collections
import math
import socket
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from game.errors import SensorUnavailable
from game.sensor.body import to_sensor
from game.sensor.frame import NUM_JOINTS, FrameSequence, SensorFrame, empty_frame
from game.vmc.address import DEFAULT_HOST, DEFAULT_PORT
from game.vmc.humanoid import sensor_joints
from game.vmc.osc import VmcDecoder

if TYPE_CHECKING:
    from collections.abc import Callable

    from game.vmc.osc import DecodedFrame

RECEIVE_BUFFER = 4 << 20       # bytes asked of the kernel (capped by net.core.rmem_max): a second of a
                               # sender replaying faster than real time fits while the thread catches up
MAX_DATAGRAM = 65535
QUEUE = 20000                  # frames held for poll / collect (~11 min at 30 Hz)
VMC_USER_ID = 1                # one VMC stream is one user


class VmcSource:
    """A SensorSource over a VMC stream (module docstring).

    port, host:     where to listen ([HOST:]PORT of the spec)
    orientations:   give the bones' rotations as joint orientations (has_orientations)
    height:         scale the sender's skeleton to this body height (m); None: as sent
    distance, sensor_height: where the sensor frame puts the user (m)
    silence_s:      no datagram this long: one untracked frame
    threaded:       read on a background thread (False: poll() reads what has arrived itself)
    clock:          the wall clock of arrivals and silence (tests inject one)
    """

    nominal_fps = 30.0
    live = True                  # frames come when the sender sends them: tick on the wall clock

    def __init__(self, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST, *, orientations: bool = False,
                 height: float | None = None, distance: float = 3.0, sensor_height: float = 0.8,
                 silence_s: float = 0.5, threaded: bool = True, clock: Callable[[], float] = time.monotonic) -> None:
        self.has_orientations = bool(orientations)
        self.height = None if height is None else float(height)
        self.distance, self.sensor_height = float(distance), float(sensor_height)
        self.silence_s = float(silence_s)
        self.clock = clock
        self.decoder = VmcDecoder()
        self._lock = threading.Lock()
        self._frames: collections.deque[SensorFrame] = collections.deque(maxlen=QUEUE)
        self._stop = threading.Event()
        self._last_arrival = float("nan")
        self._last_stamp = 0.0                 # the newest frame's time stamp
        self._silent = False
        self.status = "waiting"
        try:
            info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
            self._sock = socket.socket(info[0][0], socket.SOCK_DGRAM)
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
            self._sock.bind(info[0][4])
        except (OSError, UnicodeError) as e:
            reason = getattr(e, "strerror", None) or str(e)
            raise SensorUnavailable(f"vmc:{host}:{port}: cannot listen ({reason})") from None
        self.host, self.port = host, int(self._sock.getsockname()[1])
        self.name = f"vmc:{host}:{self.port}"
        self._thread: threading.Thread | None = None
        if threaded:
            self._sock.settimeout(0.1)
            self._thread = threading.Thread(target=self._run, name="wipnav-vmc", daemon=True)
            self._thread.start()
        else:
            self._sock.setblocking(False)

    # -- receiving -------------------------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._sock.recv(MAX_DATAGRAM)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue                       # (an ICMP error reported on a UDP socket: read on)
            self._take(data)

    def _drain(self) -> None:
        """Unthreaded: read whatever has arrived."""
        while True:
            try:
                data = self._sock.recv(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            self._take(data)

    def _take(self, data: bytes) -> None:
        now = self.clock()
        frames = [self.sensor_frame(f) for f in self.decoder.feed(data, now)]
        with self._lock:
            self._last_arrival = now
            self._frames.extend(frames)
            if frames:
                self._last_stamp = frames[-1].timestamp

    def sensor_frame(self, f: DecodedFrame) -> SensorFrame:
        """A decoded frame as a SensorFrame in the sensor frame (module docstring)."""
        if not f.tracked:
            frame = empty_frame(f.t)
            frame.user_id = VMC_USER_ID
            return frame
        joints, ori = sensor_joints(f, self.height)
        pos, q = to_sensor(joints, ori if self.has_orientations else None, self.distance, self.sensor_height)
        return SensorFrame(f.t, pos, np.ones(NUM_JOINTS), q, True, VMC_USER_ID)

    # -- the SensorSource protocol ---------------------------------------------------------------
    def poll(self, t: float) -> SensorFrame | None:  # noqa: ARG002 - live: t is ignored
        """The newest frame since the last call, or None; one untracked frame after `silence_s`."""
        if self._thread is None and not self._stop.is_set():
            self._drain()
        now = self.clock()
        with self._lock:
            newest = self._frames[-1] if self._frames else None
            self._frames.clear()
            last, stamp = self._last_arrival, self._last_stamp
        if newest is not None:
            self._silent = False
            self.status = "receiving"
            return newest
        if not self._silent and now - last > self.silence_s:      # (last is NaN before the first: never)
            self._silent = True
            self.status = f"silent for more than {self.silence_s:g} s"
            return empty_frame(stamp + (now - last))
        return None

    @property
    def finished(self) -> bool:
        """True once closed: a live stream has no end of its own (silence is not one)."""
        return self.status == "closed"

    def close(self) -> None:
        self._stop.set()
        self._sock.close()                 # the reader's recv fails or times out, and it sees the stop
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.status = "closed"

    # -- recording the stream --------------------------------------------------------------------
    def collect(self, seconds: float | None = None, silence: float = 2.0, first_wait: float = 30.0,
                count: int | None = None, step: float = 0.01) -> FrameSequence:
        """Every frame until `seconds` of the stream (sender time, from its first frame) or `count`
        frames have arrived, or `silence` s pass without a datagram; before the first datagram,
        wait at most `first_wait` s. An empty FrameSequence when nothing came."""
        frames: list[SensorFrame] = []
        start = self.clock()
        while not self.finished:
            if self._thread is None:
                self._drain()
            with self._lock:
                frames.extend(self._frames)
                self._frames.clear()
                last = self._last_arrival
            now = self.clock()
            started = not math.isnan(last)
            if seconds is not None and frames and frames[-1].timestamp - frames[0].timestamp >= seconds:
                frames = [f for f in frames if f.timestamp - frames[0].timestamp <= seconds]
                break
            if count is not None and len(frames) >= count:
                frames = frames[:count]
                break
            if (now - last > silence) if started else (now - start > first_wait):
                break
            time.sleep(step)
        d = self.decoder
        meta = {"source": self.name, "format": "vmc", "nominal_fps": self.nominal_fps,
                "notes": (f"{d.datagrams} datagrams, {d.frames} frames, {d.malformed} malformed, "
                          f"{d.partial} partial, {d.untracked} untracked")}
        return FrameSequence.from_frames(frames, meta)
