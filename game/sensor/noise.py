"""Sensor faults and noise for the virtual performer: what a Kinect + NiTE does to a clean skeleton.

Each kind is switched and scaled on its own (Noise), and draws from its own random stream seeded
from (seed, kind): turning one kind on or off leaves every other kind's realisation unchanged.
Rates are events per minute; an event starts in a frame with probability rate * dt / 60.

    jitter            the Kinect v1 model fitted to real recordings (kinect_v1_noise.json, made by
                      tools/fit_sensor_noise.py; docs/sensor.md, "Noise"), per joint group: a small
                      AR(1) noise, an offset that holds and now and then jumps to a new level (a
                      standing Kinect joint sits still to a tenth of a millimetre and then moves by
                      a few millimetres at once), and a noise in proportion to the joint's own speed
                      (a stepping foot's error grows with it). `jitter` scales all three. The
                      orientations follow the noisy bones (NiTE fits them to its joints)
    spikes            one joint thrown 4-10 cm off for 1-3 frames (a wrong depth pixel); which joint
                      as often as the real recordings jump per group (a scripted one, `inject`, a
                      foot or a hand unless it names joints)
    confidence_drops  a limb joint drops to 0.5 ("inferred": jitter doubled) or 0 ("lost": the
                      position freezes where it was) for 0.1-0.8 s
    foot_swaps        left and right foot (and half the time the knees) exchanged for 3-10 frames
    freezes           the whole frame repeats for 2-6 frames (the tracker stalls; time goes on)
    nan_bursts        some joints (feet, hands or all) NaN with confidence 0 for 1-6 frames
    dropouts          the user is lost (tracked = False) for 0.2-1 s
    frame_drops       one frame never arrives (the next comes a frame later)

The "realistic" preset is the fitted Kinect v1: its jitter, spikes, foot swaps and frame drops
are the real recordings' (confidence drops, which the recordings cannot show, are NiTE's usual);
the real recordings show no freezes, NaN joints or lost users, so those are off in it and on in
"harsh", for the reliability tests.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from game.errors import InputError, ScenarioError
from game.motion import quat
from game.sensor.frame import INDEX, JOINTS, NUM_JOINTS, FrameSequence

MODEL_FILE = Path(__file__).with_name("kinect_v1_noise.json")
MODEL_FORMAT = 1
MODEL_FPS = 30.0            # the rates and correlations of the model file are per frame at this rate
JITTER_PARAMS = ("sd_m", "rho", "level_rate", "level_sd_m", "motion_s")
# the elbows are in no measured group: they take the mean of the trunk's and the hands' parameters
ELBOWS = ("left_elbow", "right_elbow")

LIMBS = np.array([INDEX[j] for j in JOINTS if j.endswith(("foot", "knee", "hand", "elbow"))])
EXTREMITIES = np.array([INDEX[j] for j in ("left_foot", "right_foot", "left_hand", "right_hand")])
FEET = np.array([INDEX["left_foot"], INDEX["right_foot"]])
HANDS = np.array([INDEX["left_hand"], INDEX["right_hand"]])
KNEES = np.array([INDEX["left_knee"], INDEX["right_knee"]])
# the bone each joint's orientation follows (the segment that starts at it; hands and feet, which
# have no sensor joint beyond them, the one that ends at them; the neck is rigid with the torso)
ORIENTATION_BONES = np.array([[INDEX[a], INDEX[b]] for a, b in (
    ("neck", "head"), ("torso", "neck"),
    ("left_shoulder", "left_elbow"), ("right_shoulder", "right_elbow"), ("left_elbow", "left_hand"),
    ("right_elbow", "right_hand"), ("left_elbow", "left_hand"), ("right_elbow", "right_hand"),
    ("torso", "neck"),
    ("left_hip", "left_knee"), ("right_hip", "right_knee"), ("left_knee", "left_foot"),
    ("right_knee", "right_foot"), ("left_knee", "left_foot"), ("right_knee", "right_foot"))])

KINDS = ("jitter", "spikes", "confidence_drops", "foot_swaps", "freezes", "nan_bursts", "dropouts", "frame_drops")
# how many frames a random event of each kind lasts (uniform, inclusive)
EVENT_FRAMES = {"spikes": (1, 3), "confidence_drops": (3, 24), "foot_swaps": (3, 10), "freezes": (2, 6),
                "nan_bursts": (1, 6), "dropouts": (6, 30), "frame_drops": (1, 1)}


@dataclass(frozen=True, eq=False)
class SensorModel:
    """The fitted Kinect v1 noise (the model file, read once): per joint (15,) the jitter's AR(1)
    standard deviation `sd` (m) and correlation `rho` per frame, the chance per frame that its
    held offset jumps to a new level (`level_rate`) and that level's standard deviation
    (`level_sd`, m), and the standard deviation per m/s of the joint's own speed (`motion`, s);
    the event rates of the realistic preset (per minute) and how the spikes fall on the joints
    (`spike_weights`, (15,), summing to 1). `source`: the model file's provenance and figures."""

    sd: np.ndarray
    rho: np.ndarray
    level_rate: np.ndarray
    level_sd: np.ndarray
    motion: np.ndarray
    rates: dict[str, float]
    spike_weights: np.ndarray
    source: dict

    def per_frame(self, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """(rho, level_rate) for frames at `fps` (the file's are at MODEL_FPS): the same decay and
        the same chance of a jump per second."""
        k = MODEL_FPS / float(fps)
        return self.rho ** k, 1.0 - (1.0 - self.level_rate) ** k


def model_from_dict(data: dict, where: str = "sensor model") -> SensorModel:
    """A SensorModel from the model file's content (InputError naming `where` when it is not one)."""
    from game.sensor.noise_stats import GROUPS

    try:
        if data.get("format") != MODEL_FORMAT:
            raise InputError(where, f"format {data.get('format')!r} is not {MODEL_FORMAT}")
        groups = data["jitter"]
        per = {k: np.zeros(NUM_JOINTS) for k in JITTER_PARAMS}
        for g, joints in GROUPS.items():
            for k in JITTER_PARAMS:
                per[k][[INDEX[j] for j in joints]] = float(groups[g][k])
        for k in JITTER_PARAMS:
            per[k][[INDEX[j] for j in ELBOWS]] = 0.5 * (float(groups["trunk"][k]) + float(groups["hands"][k]))
        weights = np.zeros(NUM_JOINTS)
        for g, joints in GROUPS.items():
            weights[[INDEX[j] for j in joints]] = float(data["spike_groups"][g]) / len(joints)
        rates = {k: float(v) for k, v in data["events_per_minute"].items()}
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(where, f"not a sensor model ({type(e).__name__}: {e})") from None
    if weights.sum() > 0:
        weights = weights / weights.sum()
    if not all(np.all(np.isfinite(v)) and np.all(v >= 0) for v in per.values()) or np.any(per["rho"] >= 1):
        raise InputError(where, "jitter parameters must be finite, >= 0 and rho < 1")
    return SensorModel(per["sd_m"], per["rho"], per["level_rate"], per["level_sd_m"], per["motion_s"], rates,
                       weights, data)


@functools.lru_cache(maxsize=1)
def kinect_v1() -> SensorModel:
    """The model the performer's presets use (MODEL_FILE)."""
    try:
        return model_from_dict(json.loads(MODEL_FILE.read_text(encoding="utf-8")), str(MODEL_FILE))
    except (OSError, json.JSONDecodeError) as e:
        raise InputError(str(MODEL_FILE), f"cannot read the sensor model: {e}") from None


def _fitted(kind: str) -> float:
    return kinect_v1().rates.get(kind, 0.0)


@dataclass(frozen=True)
class Noise:
    """Which faults the performer's sensor has: jitter is a scale (0 = off), the rest events/minute.
    The defaults are the realistic preset (the fitted Kinect v1)."""

    jitter: float = 1.0
    spikes: float = _fitted("spikes")
    confidence_drops: float = _fitted("confidence_drops")
    foot_swaps: float = _fitted("foot_swaps")
    freezes: float = 0.0
    nan_bursts: float = 0.0
    dropouts: float = 0.0
    frame_drops: float = _fitted("frame_drops")

    @classmethod
    def off(cls) -> Noise:
        return cls(**dict.fromkeys(KINDS, 0.0))

    @classmethod
    def realistic(cls) -> Noise:
        return cls()

    @classmethod
    def fitted(cls, model: SensorModel) -> Noise:
        """The realistic preset of another sensor model: its jitter and its event rates."""
        return cls(**{k: model.rates.get(k, 0.0) for k in KINDS[1:]}, jitter=1.0)

    @classmethod
    def harsh(cls) -> Noise:
        """Twice the real sensor's jitter (every jitter figure doubles) and three times its
        spikes and frame drops, with the faults the reliability tests need on top (the real
        recordings show few or none of them)."""
        r = cls()
        return cls(jitter=HARSH_JITTER, spikes=HARSH_EVENTS * r.spikes, confidence_drops=15.0, foot_swaps=4.0,
                   freezes=6.0, nan_bursts=4.0, dropouts=2.0, frame_drops=HARSH_EVENTS * r.frame_drops)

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


HARSH_JITTER = 2.0          # harsh's jitter, a multiple of the real sensor's
HARSH_EVENTS = 3.0          # harsh's spikes and frame drops, a multiple of the real sensor's


@dataclass
class _Event:
    kind: str
    frames_left: int
    joints: np.ndarray
    level: float = 0.0
    offset: np.ndarray | None = None
    held: np.ndarray | None = None


def turned_with_bones(orientations: np.ndarray, clean: np.ndarray, noisy: np.ndarray) -> np.ndarray:
    """(15, 4) each joint's orientation turned by the shortest arc that takes its bone
    (ORIENTATION_BONES) from the clean positions' direction to the noisy ones': orientations as a
    tracker fits them to the joints it reports (no twist about the bone is added)."""
    a, b = ORIENTATION_BONES[:, 0], ORIENTATION_BONES[:, 1]
    turn = quat.between(clean[b] - clean[a], noisy[b] - noisy[a])
    turn = np.where(np.isfinite(turn).all(axis=-1, keepdims=True), turn, quat.identity((NUM_JOINTS,)))
    return quat.normalize(quat.mul(turn, orientations))


class SensorNoise:
    """Applies Noise to one clean frame after another (stateful: the jitter's AR part and held
    levels, the last clean frame for the joints' speeds, running events)."""

    def __init__(self, noise: Noise, seed: int, fps: float, model: SensorModel | None = None) -> None:
        self.noise = noise
        self.model = kinect_v1() if model is None else model
        self.dt = 1.0 / fps
        self.rng = {k: np.random.default_rng([int(seed) & 0xFFFFFFFF, 101 + i])
                    for i, k in enumerate((*KINDS, "orientation", "levels", "motion"))}
        self._rho, self._level_rate = self.model.per_frame(fps)
        self._ar = np.zeros((NUM_JOINTS, 3))
        self._level = np.zeros((NUM_JOINTS, 3))
        self._clean: np.ndarray | None = None          # the last clean frame (for the joints' speeds)
        self._events: dict[str, list[_Event]] = {k: [] for k in KINDS}
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray | None, bool] | None = None
        self.active: set[str] = set()        # kinds acting on the last frame (for ground truth)
        self.dropped = False                 # the last frame never arrives (frame_drops)

    def inject(self, kind: str, duration: float, joints: list[str] | None = None) -> None:
        """Start a fault now for `duration` seconds (a timeline "fault" entry), whatever the rates."""
        if kind not in KINDS[1:]:
            raise ScenarioError("performer fault", f"unknown fault kind {kind!r} (known: {', '.join(KINDS[1:])})")
        n = max(1, int(round(duration / self.dt)))
        js = np.array([INDEX[j] for j in joints]) if joints else None
        if kind == "spikes" and js is None:             # a scripted spike: a foot or a hand, as ever
            js = np.array([self.rng[kind].choice(EXTREMITIES)])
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
            j = joints if joints is not None else np.array([r.choice(NUM_JOINTS, p=self.model.spike_weights)])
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
        self.dropped = bool(self._events["frame_drops"])
        for evs in self._events.values():
            for ev in evs:
                ev.frames_left -= 1
            evs[:] = [ev for ev in evs if ev.frames_left > 0]
        return out

    def _jitter(self, pos: np.ndarray, ori: np.ndarray | None) -> np.ndarray | None:
        """The fitted jitter in place on pos (doubled on "inferred" joints): the AR(1) part, the
        held level (a new one drawn on a jump), the part in proportion to the joint's speed since
        the last clean frame; the orientations turned with their noisy bones."""
        clean = pos.copy()
        speed = np.zeros(NUM_JOINTS)
        if self._clean is not None:
            speed = np.nan_to_num(np.linalg.norm(clean - self._clean, axis=-1) / self.dt)
        self._clean = clean
        if self.noise.jitter <= 0.0:
            return ori
        m = self.model
        innov = self.rng["jitter"].standard_normal((NUM_JOINTS, 3))
        self._ar = self._rho[:, None] * self._ar + np.sqrt(1.0 - self._rho ** 2)[:, None] * innov
        r = self.rng["levels"]
        jump = r.random(NUM_JOINTS) < self._level_rate
        fresh = r.standard_normal((NUM_JOINTS, 3)) * m.level_sd[:, None]
        self._level = np.where(jump[:, None], fresh, self._level)
        moving = self.rng["motion"].standard_normal((NUM_JOINTS, 3)) * (m.motion * speed)[:, None]
        inferred = np.zeros(NUM_JOINTS)
        for ev in self._events["confidence_drops"]:
            inferred[ev.joints] = 1.0 if ev.level > 0 else 0.0
        scale = self.noise.jitter * (1.0 + inferred)
        pos += (m.sd[:, None] * self._ar + self._level + moving) * scale[:, None]
        if ori is None:
            return None
        return turned_with_bones(ori, clean, pos)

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


def add_noise(seq: FrameSequence, noise: Any, seed: int = 0, model: SensorModel | None = None) -> FrameSequence:
    """A copy of a recording with sensor faults added, frame by frame (fault injection for any
    recording: the performer's clean truth, a real Kinect session...). Invalid frames stay invalid;
    a dropped frame (frame_drops) becomes invalid, as a reader marks a frame that did not come.
    `model`: another sensor's jitter (default the fitted Kinect v1)."""
    fps = float(seq.meta.get("nominal_fps") or 30.0)
    sn = SensorNoise(Noise.parse(noise), seed, fps, model)
    f = len(seq)
    pos = np.empty_like(seq.positions)
    conf = np.empty_like(seq.confidence)
    ori = None if seq.orientations is None else np.empty_like(seq.orientations)
    tracked = np.empty(f, dtype=bool)
    valid = seq.valid.copy()
    for i in range(f):
        p, c, o, tr = sn.apply(seq.positions[i], seq.confidence[i],
                               None if ori is None else seq.orientations[i], bool(seq.tracked[i]))
        pos[i], conf[i], tracked[i] = p, c, tr
        valid[i] &= not sn.dropped
        if ori is not None:
            ori[i] = o
    conf[~valid] = 0.0
    meta = {**seq.meta, "noise": repr(sn.noise), "noise_seed": seed}
    feet = None if seq.reference_feet is None else seq.reference_feet.copy()
    return FrameSequence(seq.timestamps.copy(), pos, conf, ori, tracked, valid, meta, seq.user_ids.copy(), feet)
