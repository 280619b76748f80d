"""Sensor faults and noise for the virtual performer: what a Kinect + NiTE does to a clean skeleton.

Each kind is switched and scaled on its own (Noise), and draws from its own random stream seeded
from (seed, kind): turning one kind on or off leaves every other kind's realisation unchanged.
Rates are events per minute; an event starts in a frame with probability rate * dt / 60.

    jitter            per-joint AR(1) noise (correlation 0.6 frame to frame), standard deviation
                      JITTER_M per joint at jitter = 1: 6 mm on the feet (ankles), 5 on hands and knees,
                      2-3 on the trunk; orientations get ~1.5 degrees
    spikes            one foot or hand thrown 4-10 cm off for 1-3 frames (a wrong depth pixel)
    confidence_drops  a limb joint drops to 0.5 ("inferred": jitter doubled) or 0 ("lost": the
                      position freezes where it was) for 0.1-0.8 s
    foot_swaps        left and right foot (and half the time the knees) exchanged for 3-10 frames
    freezes           the whole frame repeats for 2-6 frames (the tracker stalls; time goes on)
    nan_bursts        some joints (feet, hands or all) NaN with confidence 0 for 1-6 frames
    dropouts          the user is lost (tracked = False) for 0.2-1 s

NiTE itself never gives NaN; nan_bursts and dropouts are off in the "realistic" preset and on in
"harsh", for the reliability tests.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from game.errors import ScenarioError
from game.motion import quat
from game.sensor.frame import INDEX, JOINTS, NUM_JOINTS, FrameSequence

def _jitter_sd(joint: str) -> float:
    if joint.endswith("foot"):
        return 0.006
    if joint.endswith(("hand", "knee")):
        return 0.005
    if joint.endswith("elbow"):
        return 0.004
    return 0.002 if joint == "torso" else 0.0025      # head, neck, shoulders, hips


JITTER_M = np.array([_jitter_sd(j) for j in JOINTS])
JITTER_RHO = 0.6
ORIENTATION_JITTER = np.radians(1.5)

LIMBS = np.array([INDEX[j] for j in JOINTS if j.endswith(("foot", "knee", "hand", "elbow"))])
EXTREMITIES = np.array([INDEX[j] for j in ("left_foot", "right_foot", "left_hand", "right_hand")])
FEET = np.array([INDEX["left_foot"], INDEX["right_foot"]])
HANDS = np.array([INDEX["left_hand"], INDEX["right_hand"]])
KNEES = np.array([INDEX["left_knee"], INDEX["right_knee"]])

KINDS = ("jitter", "spikes", "confidence_drops", "foot_swaps", "freezes", "nan_bursts", "dropouts")
# how many frames a random event of each kind lasts (uniform, inclusive)
EVENT_FRAMES = {"spikes": (1, 3), "confidence_drops": (3, 24), "foot_swaps": (3, 10), "freezes": (2, 6),
                "nan_bursts": (1, 6), "dropouts": (6, 30)}


@dataclass(frozen=True)
class Noise:
    """Which faults the performer's sensor has: jitter is a scale (0 = off), the rest events/minute."""

    jitter: float = 1.0
    spikes: float = 3.0
    confidence_drops: float = 6.0
    foot_swaps: float = 1.0
    freezes: float = 2.0
    nan_bursts: float = 0.0
    dropouts: float = 0.0

    @classmethod
    def off(cls) -> Noise:
        return cls(**dict.fromkeys(KINDS, 0.0))

    @classmethod
    def realistic(cls) -> Noise:
        return cls()

    @classmethod
    def harsh(cls) -> Noise:
        return cls(jitter=1.5, spikes=8.0, confidence_drops=15.0, foot_swaps=4.0, freezes=6.0,
                   nan_bursts=4.0, dropouts=2.0)

    @classmethod
    def parse(cls, value: Any) -> Noise:
        """A Noise from a preset name ("off", "realistic"/"on", "harsh"), a bool, a dict, or a Noise.

        A dict may start from a preset: {"preset": "off", "jitter": 1.0} is jitter alone.
        """
        if isinstance(value, Noise):
            return value
        if value is None or value is True:
            return cls.realistic()
        if value is False:
            return cls.off()
        if isinstance(value, str):
            presets = {"off": cls.off, "none": cls.off, "realistic": cls.realistic, "on": cls.realistic,
                       "harsh": cls.harsh}
            if value not in presets:
                raise ScenarioError("performer noise", f"unknown noise preset {value!r} (off, realistic, harsh)")
            return presets[value]()
        if isinstance(value, dict):
            d = dict(value)
            base = cls.parse(d.pop("preset", "realistic"))
            known = {f.name for f in fields(cls)}
            for k, v in d.items():
                if k not in known:
                    raise ScenarioError("performer noise", f"unknown noise kind {k!r} (known: {', '.join(KINDS)})")
                if isinstance(v, bool):
                    v = getattr(cls.realistic() if v else cls.off(), k)
                if not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                    raise ScenarioError("performer noise", f"noise {k} must be a number >= 0, not {v!r}")
                base = replace(base, **{k: float(v)})
            return base
        raise ScenarioError("performer noise", f"noise must be a preset name, a table or a bool, not {value!r}")


@dataclass
class _Event:
    kind: str
    frames_left: int
    joints: np.ndarray
    level: float = 0.0
    offset: np.ndarray | None = None
    held: np.ndarray | None = None


class SensorNoise:
    """Applies Noise to one clean frame after another (stateful: AR jitter, running events)."""

    def __init__(self, noise: Noise, seed: int, fps: float) -> None:
        self.noise = noise
        self.dt = 1.0 / fps
        self.rng = {k: np.random.default_rng([int(seed) & 0xFFFFFFFF, 101 + i])
                    for i, k in enumerate((*KINDS, "orientation"))}
        self._ar = np.zeros((NUM_JOINTS, 3))
        self._events: dict[str, list[_Event]] = {k: [] for k in KINDS}
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray | None, bool] | None = None
        self.active: set[str] = set()        # kinds acting on the last frame (for ground truth)

    def inject(self, kind: str, duration: float, joints: list[str] | None = None) -> None:
        """Start a fault now for `duration` seconds (a timeline "fault" entry), whatever the rates."""
        if kind not in KINDS[1:]:
            raise ScenarioError("performer fault", f"unknown fault kind {kind!r} (known: {', '.join(KINDS[1:])})")
        n = max(1, int(round(duration / self.dt)))
        js = np.array([INDEX[j] for j in joints]) if joints else None
        self._events[kind].append(self._new_event(kind, n, js))

    def _start(self, kind: str, frames: tuple[int, int]) -> None:
        """Maybe start a random event of `kind` (one draw per frame keeps the stream in step)."""
        rate = getattr(self.noise, kind)
        if rate <= 0.0:
            return
        r = self.rng[kind]
        u = r.random()
        if u < rate * self.dt / 60.0 and not self._events[kind]:
            self._events[kind].append(self._new_event(kind, int(r.integers(frames[0], frames[1] + 1)), None))

    def _new_event(self, kind: str, n: int, joints: np.ndarray | None) -> _Event:
        r = self.rng[kind]
        if kind == "spikes":
            j = joints if joints is not None else np.array([r.choice(EXTREMITIES)])
            v = r.normal(size=3)
            return _Event(kind, n, j, offset=v / np.linalg.norm(v) * r.uniform(0.04, 0.10))
        if kind == "confidence_drops":
            j = joints if joints is not None else np.array([r.choice(LIMBS)])
            return _Event(kind, n, j, level=0.5 if r.random() < 0.7 else 0.0)
        if kind == "foot_swaps":
            with_knees = bool(r.random() < 0.5)
            return _Event(kind, n, np.concatenate([FEET, KNEES]) if with_knees else FEET)
        if kind == "nan_bursts":
            if joints is None:
                u = r.random()
                joints = FEET if u < 0.4 else HANDS if u < 0.7 else np.arange(NUM_JOINTS)
            return _Event(kind, n, joints)
        return _Event(kind, n, np.arange(NUM_JOINTS) if joints is None else joints)

    def apply(self, positions: np.ndarray, confidence: np.ndarray, orientations: np.ndarray | None,
              tracked: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool]:
        """One clean frame -> the frame the sensor reports (new arrays)."""
        pos = positions.copy()
        conf = confidence.copy()
        ori = None if orientations is None else orientations.copy()
        for kind, frames in EVENT_FRAMES.items():
            self._start(kind, frames)
        self.active = {k for k, ev in self._events.items() if ev}
        ori = self._jitter(pos, ori)
        self._joint_faults(pos, conf, ori)
        if self._events["dropouts"]:
            tracked = False
        if not tracked:
            pos[:] = np.nan
            conf[:] = 0.0
            if ori is not None:
                ori[:] = np.nan
        if self._events["freezes"] and self._last is not None:
            p, c, o, tr = self._last
            out = (p.copy(), c.copy(), None if o is None else o.copy(), tr)
        else:
            out = (pos, conf, ori, tracked)
        self._last = (out[0].copy(), out[1].copy(), None if out[2] is None else out[2].copy(), out[3])
        for evs in self._events.values():
            for ev in evs:
                ev.frames_left -= 1
            evs[:] = [ev for ev in evs if ev.frames_left > 0]
        return out

    def _jitter(self, pos: np.ndarray, ori: np.ndarray | None) -> np.ndarray | None:
        """AR(1) jitter in place on pos (doubled on "inferred" joints); orientation jitter."""
        if self.noise.jitter <= 0.0:
            return ori
        innov = self.rng["jitter"].standard_normal((NUM_JOINTS, 3)) * np.sqrt(1.0 - JITTER_RHO ** 2)
        self._ar = JITTER_RHO * self._ar + innov      # advanced every frame: its own stream
        inferred = np.zeros(NUM_JOINTS)
        for ev in self._events["confidence_drops"]:
            inferred[ev.joints] = 1.0 if ev.level > 0 else 0.0
        pos += self._ar * (JITTER_M * self.noise.jitter * (1.0 + inferred))[:, None]
        if ori is None:
            return None
        rv = self.rng["orientation"].standard_normal((NUM_JOINTS, 3)) * ORIENTATION_JITTER * self.noise.jitter
        return quat.mul(quat.from_rotvec(rv), ori)

    def _joint_faults(self, pos: np.ndarray, conf: np.ndarray, ori: np.ndarray | None) -> None:
        """Spikes, confidence drops, foot swaps and NaN bursts, in place."""
        for ev in self._events["spikes"]:
            pos[ev.joints] += ev.offset
        for ev in self._events["confidence_drops"]:
            conf[ev.joints] = np.minimum(conf[ev.joints], ev.level)
            if ev.level == 0.0:                        # lost: the tracker holds the last position
                if ev.held is None:
                    ev.held = pos[ev.joints].copy()
                pos[ev.joints] = ev.held
        for ev in self._events["foot_swaps"]:
            pairs = [(a, b) for a, b in (FEET, KNEES) if a in ev.joints]
            for a, b in pairs:
                pos[[a, b]] = pos[[b, a]]
                conf[[a, b]] = conf[[b, a]]
                if ori is not None:
                    ori[[a, b]] = ori[[b, a]]
        for ev in self._events["nan_bursts"]:
            pos[ev.joints] = np.nan
            conf[ev.joints] = 0.0


def add_noise(seq: FrameSequence, noise: Any, seed: int = 0) -> FrameSequence:
    """A copy of a recording with sensor faults added, frame by frame (fault injection for any
    recording: the performer's clean truth, a real Kinect session...). Invalid frames stay invalid."""
    fps = float(seq.meta.get("nominal_fps") or 30.0)
    sn = SensorNoise(Noise.parse(noise), seed, fps)
    f = len(seq)
    pos = np.empty_like(seq.positions)
    conf = np.empty_like(seq.confidence)
    ori = None if seq.orientations is None else np.empty_like(seq.orientations)
    tracked = np.empty(f, dtype=bool)
    for i in range(f):
        p, c, o, tr = sn.apply(seq.positions[i], seq.confidence[i],
                               None if ori is None else seq.orientations[i], bool(seq.tracked[i]))
        pos[i], conf[i], tracked[i] = p, c, tr
        if ori is not None:
            ori[i] = o
    conf[~seq.valid] = 0.0
    meta = {**seq.meta, "noise": repr(sn.noise), "noise_seed": seed}
    feet = None if seq.reference_feet is None else seq.reference_feet.copy()
    return FrameSequence(seq.timestamps.copy(), pos, conf, ori, tracked, seq.valid.copy(), meta, seq.user_ids.copy(),
                         feet)
