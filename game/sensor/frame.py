"""The 15-joint sensor model, the SensorFrame every source yields, and the source protocol.

Sensor frame (documented once, used by every source): right-handed, metres, origin at the
sensor, +Y up, +Z from the sensor into the room (depth), +X to the sensor's left, which is the
right-hand side of a user who faces the sensor. This is the Kinect SDK's skeleton space; each
source converts into it at its boundary (NiTE millimetres, other datasets' axes) and nowhere else.

Joints follow NiTE2's JointType order. Left and right are the user's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

JOINTS: tuple[str, ...] = (
    "head", "neck",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_hand", "right_hand",
    "torso",
    "left_hip", "right_hip", "left_knee", "right_knee", "left_foot", "right_foot",
)
INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}
NUM_JOINTS = len(JOINTS)

# A tree over the 15 joints rooted at the torso, for drawing and for bone-length checks.
# (Not root-first in index order: use BONES, not kinematics.forward, on sensor data.)
BONES: tuple[tuple[str, str], ...] = (
    ("torso", "neck"), ("neck", "head"),
    ("neck", "left_shoulder"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_hand"),
    ("torso", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_foot"),
    ("torso", "right_hip"), ("right_hip", "right_knee"), ("right_knee", "right_foot"),
)
BONE_INDEX = np.array([[INDEX[a], INDEX[b]] for a, b in BONES], dtype=int)

# The joints a usable frame must have: torso, left_hip, right_hip, consecutive in NiTE's order, so
# `SensorFrame.usable` reads them as one slice.
_CORE = slice(INDEX["torso"], INDEX["right_hip"] + 1)
assert JOINTS[_CORE] == ("torso", "left_hip", "right_hip")

# Confidence levels as NiTE reports them.
CONFIDENCE_NONE, CONFIDENCE_INFERRED, CONFIDENCE_TRACKED = 0.0, 0.5, 1.0


@dataclass(eq=False)
class SensorFrame:
    """One skeleton sample of one user, in the sensor frame.

    timestamp:    seconds (the source's clock, increasing within a source)
    positions:    (15, 3) metres; NaN where a joint is missing
    confidence:   (15,) in [0, 1]; 0 where missing or invalid
    orientations: (15, 4) global orientations (w, x, y, z) in the sensor frame, or None when the
                  source gives positions only
    tracked:      False when the source has no tracked user (positions then carry no meaning)
    user_id:      the source's id of the user
    valid:        False for a frame the reader had to mark invalid (corrupt values, bad timestamp)
    """

    timestamp: float
    positions: np.ndarray
    confidence: np.ndarray
    orientations: np.ndarray | None = None
    tracked: bool = True
    user_id: int = 0
    valid: bool = True

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float).reshape(NUM_JOINTS, 3)
        self.confidence = np.asarray(self.confidence, dtype=float).reshape(NUM_JOINTS)
        if self.orientations is not None:
            self.orientations = np.asarray(self.orientations, dtype=float).reshape(NUM_JOINTS, 4)

    @classmethod
    def _of_rows(cls, timestamp: float, positions: np.ndarray, confidence: np.ndarray,
                 orientations: np.ndarray | None, tracked: bool, user_id: int, valid: bool) -> SensorFrame:
        """A frame of arrays known to be float (15, 3), (15,) and (15, 4) or None already (the rows
        of a checked FrameSequence): the constructor without __post_init__'s conversions."""
        f = object.__new__(cls)
        f.timestamp, f.positions, f.confidence, f.orientations = timestamp, positions, confidence, orientations
        f.tracked, f.user_id, f.valid = tracked, user_id, valid
        return f

    @property
    def usable(self) -> bool:
        """A frame the pipeline may act on: valid, tracked, and with finite torso and hips."""
        # math.isfinite over the nine floats: ~10x cheaper than np.isfinite on a fancy-indexed copy
        return self.valid and self.tracked and all(map(math.isfinite, self.positions[_CORE].ravel().tolist()))


@runtime_checkable
class SensorSource(Protocol):
    """What SensorSystem sees of any source.

    poll(t) never blocks: it returns the newest frame available at simulation time t (seconds since
    the source was opened; live sources ignore t and return their newest frame), or None when no
    new frame has arrived since the last call.
    """

    name: str                 # e.g. "performer", "replay:path.wnr", "openni"
    has_orientations: bool
    nominal_fps: float

    def poll(self, t: float) -> SensorFrame | None: ...

    @property
    def finished(self) -> bool: ...          # True when a finite source has no more frames

    def close(self) -> None: ...


def empty_frame(timestamp: float, tracked: bool = False) -> SensorFrame:
    """A frame with no joints (NaN positions, zero confidence)."""
    return SensorFrame(timestamp, np.full((NUM_JOINTS, 3), np.nan), np.zeros(NUM_JOINTS), None, tracked)


@dataclass(eq=False)
class FrameSequence:
    """A whole recording in memory: arrays over F frames (what readers return and writers take).

    timestamps (F,), positions (F, 15, 3), confidence (F, 15), orientations (F, 15, 4) or None,
    tracked (F,) bool, valid (F,) bool; meta: source, format, nominal fps, notes.
    user_ids (F,) int: the user id of each frame (defaults to meta["user_id"], else 0).
    reference_feet (F, 2, 3) or None: the file's own foot joints (Kinect v1 FootLeft, FootRight),
    which the 15-joint model does not use (its feet are the steadier ankles) but SPEC §4's
    reference events are taken from; None where a format has none (then the model's feet stand in).
    """

    timestamps: np.ndarray
    positions: np.ndarray
    confidence: np.ndarray
    orientations: np.ndarray | None = None
    tracked: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    valid: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    meta: dict = field(default_factory=dict)
    user_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    reference_feet: np.ndarray | None = None
    # (positions, confidence, orientations, whether their rows are frames as SensorFrame makes them):
    # `frame` checks the arrays once, not per frame, while the same arrays stay in place
    _checked: tuple | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        f = len(self.timestamps)
        if len(self.tracked) != f:
            self.tracked = np.ones(f, dtype=bool)
        if len(self.valid) != f:
            self.valid = np.ones(f, dtype=bool)
        if len(self.user_ids) != f:
            self.user_ids = np.full(f, int(self.meta.get("user_id", 0)), dtype=int)

    def __len__(self) -> int:
        return len(self.timestamps)

    def frame(self, i: int) -> SensorFrame:
        p, c, o = self.positions, self.confidence, self.orientations
        if self._checked is None or self._checked[0] is not p or self._checked[1] is not c \
                or self._checked[2] is not o:
            self._checked = (p, c, o, _float_rows(p, 3) and _float_rows(c) and (o is None or _float_rows(o, 4)))
        make = SensorFrame._of_rows if self._checked[3] else SensorFrame     # noqa: SLF001 (rows known valid)
        return make(float(self.timestamps[i]), p[i], c[i], None if o is None else o[i],
                    bool(self.tracked[i]), int(self.user_ids[i]), bool(self.valid[i]))

    @classmethod
    def from_frames(cls, frames: list[SensorFrame], meta: dict | None = None) -> FrameSequence:
        """Stack SensorFrames into arrays (orientations kept only if every frame has them)."""
        n = len(frames)
        with_ori = n > 0 and all(f.orientations is not None for f in frames)
        return cls(
            timestamps=np.array([f.timestamp for f in frames], dtype=float),
            positions=np.array([f.positions for f in frames], dtype=float).reshape(n, NUM_JOINTS, 3),
            confidence=np.array([f.confidence for f in frames], dtype=float).reshape(n, NUM_JOINTS),
            orientations=np.array([f.orientations for f in frames], dtype=float) if with_ori else None,
            tracked=np.array([f.tracked for f in frames], dtype=bool),
            valid=np.array([f.valid for f in frames], dtype=bool),
            meta=dict(meta or {}),
            user_ids=np.array([f.user_id for f in frames], dtype=int),
        )


def _float_rows(a: object, *width: int) -> bool:
    """Whether every a[i] is a float array of the shape SensorFrame gives it: (15, *width)."""
    return isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape[1:] == (NUM_JOINTS, *width)
