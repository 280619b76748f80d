"""ReplaySource: plays a FrameSequence (any recording) by its timestamps, as if it were live."""

from __future__ import annotations

import bisect
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from game.sensor.frame import FrameSequence, SensorFrame


def due_times(timestamps: np.ndarray) -> np.ndarray:
    """When each frame of a recording is due, from its first frame (ReplaySource's clock): the
    timestamps less the first finite one, made non-decreasing (a repeated, backward or
    non-finite timestamp is due with the frame before it), all >= 0."""
    t = np.asarray(timestamps, dtype=float)
    finite = np.isfinite(t)
    t0 = t[finite][0] if finite.any() else 0.0
    rel = np.where(finite, t - t0, -np.inf)
    return np.maximum.accumulate(np.concatenate([[0.0], rel]))[1:]


class ReplaySource:
    """A SensorSource over a recording.

    Time: t = 0 is the first frame; frame i is due at s_i = T_i - T_0, T the recording's timestamps
    made non-decreasing (a frame whose timestamp repeats or steps back, which the readers mark
    invalid, is due together with the frame before it). poll(t) returns the newest frame due by
    t if any became due since the last call (frames passed over in between are dropped, as a live
    sensor drops them), else None. The frame's timestamp is its due time s_i, so frames come out on
    the simulation clock, non-decreasing. After the last frame `finished` is True (with loop=True
    the recording starts again, its times shifted by the recording's length plus one frame).
    """

    def __init__(self, seq: FrameSequence, name: str = "replay", loop: bool = False) -> None:
        self.seq = seq
        self.name = name
        self.loop = bool(loop)
        self.has_orientations = seq.orientations is not None
        self.nominal_fps = float(seq.meta.get("nominal_fps") or 30.0)
        self._due = due_times(seq.timestamps)
        self._due_list = self._due.tolist()     # for bisect per poll (np.searchsorted's index, 10x cheaper)
        period = 1.0 / self.nominal_fps
        self._length = (float(self._due[-1]) if len(self._due) else 0.0) + period
        self._next = 0          # index of the next frame not yet passed
        self._offset = 0.0      # loop offset
        self._done = len(seq) == 0

    @property
    def finished(self) -> bool:
        return self._done

    def poll(self, t: float) -> SensorFrame | None:
        if self._done:
            return None
        n = len(self.seq)
        picked: tuple[int, float] | None = None
        while True:
            k = bisect.bisect_right(self._due_list, t - self._offset)      # frames due by t
            if k > self._next:
                picked = (k - 1, self._offset)
                self._next = k
            if self._next < n:
                break
            if not self.loop:
                self._done = True
                break
            self._next = 0
            self._offset += self._length
            if t < self._offset:
                break
        if picked is None:
            return None
        i, offset = picked
        frame = self.seq.frame(i)
        frame.timestamp = self._due_list[i] + offset
        return frame

    def close(self) -> None:
        self._done = True
