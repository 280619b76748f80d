"""The learned verifier of walking in place: decision points, their features, the model that scores them.

The walking recogniser (game.motion.gesture, start rule "verified") decides to start at
*decision points* (DPs), moments where the user may have just begun stepping in place:

    "lift"  a foot (B) has been up for `confirm` seconds, carried by the other foot, after the
            other foot's swing (A) landed less than T ago: the second step is under way;
    "land"  B lands less than T after A landed: two alternating steps are done.

At each DP the verifier sees one vector (`dp_vector`): the kind, the gap between A's landing and
B's lift-off, how many alternating landings led up to A, and the measures of both swings (A's
as it landed, B's so far: `SWING_NAMES`). A swing's measures come from the character-domain
puppet (contacts, feet, root: already scaled to the character by the calibrated leg ratio) and
from the sensor skeleton's joint angles (`body_angles`: hip flexion and abduction, knee flexion
of both legs, the trunk's pitch), which are the same for a child and an adult.

The model (`Verifier`) is fitted from labelled recordings by a documented procedure
(`game.recogniser.fit_verifier`, `wipnav fit-recogniser`; docs/recogniser.md) and shipped as a small
JSON file (assets/recogniser/walk-verifier.json): an envelope of the stepping DPs' own measures
(a DP outside it is not walking, whatever else it shows), a logistic regression over the
standardised vector, and a start threshold per DP kind. Nothing in it is set by hand.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from game.motion import kernels

FORMAT = "wipnav-walk-verifier"
VERSION = 1
DP_KINDS = ("lift", "land")

# Per-frame cues accumulated over a swing of foot f (the other foot: g), and how:
#   peak     the largest value during the swing
#   gain     the largest rise above the value at lift-off
#   absgain  the largest change either way from the value at lift-off
CUES: tuple[tuple[str, str, str], ...] = (
    ("lift", "peak", "lift cue: knee lift or sole height (m)"),
    ("height", "peak", "sole height (m)"),
    ("reach", "peak", "horizontal distance of the foot from where it lifted (m)"),
    ("fwd", "gain", "the foot's forward distance from the root, along the pelvis' facing (m)"),
    ("lat", "peak", "sideways distance of the foot from where it lifted (m)"),
    ("other_h", "peak", "the other foot's sole height (m)"),
    ("other_move", "peak", "horizontal distance of the other foot from where it stood (m)"),
    ("rise", "gain", "the root's height (m)"),
    ("drop", "gain", "the root's depth: minus its height (m)"),
    ("knee", "gain", "the knee's forward travel from its hip (m)"),
    ("flex", "gain", "how far the foot hangs behind its knee (m)"),
    ("tilt", "peak", "the trunk's lean from the vertical (rad)"),
    ("twist", "peak", "the pelvis heading's turn since lift-off (rad)"),
    ("hip_flex", "gain", "hip flexion of the swinging leg, sensor skeleton (rad)"),
    ("hip_abd", "gain", "hip abduction of the swinging leg (rad)"),
    ("knee_flex", "gain", "knee flexion of the swinging leg (rad)"),
    ("other_hip_flex", "absgain", "hip flexion of the other leg (rad)"),
    ("other_hip_abd", "absgain", "hip abduction of the other leg (rad)"),
    ("other_knee_flex", "absgain", "knee flexion of the other leg (rad)"),
    ("pitch", "peak", "the trunk's pitch from the vertical, sensor skeleton (rad)"),
)
CUE_NAMES = tuple(c[0] for c in CUES)
SWING_NAMES = ("dur", "support", "net", *CUE_NAMES)
FEATURE_NAMES = ("is_lift", "gap", "chain", *(f"a_{n}" for n in SWING_NAMES), *(f"b_{n}" for n in SWING_NAMES))
# distances enter the model as log(x + 1 cm): a 2 cm and a 4 cm lift differ as much as 20 and 40 cm
LOG_SWING = frozenset(("net", "lift", "height", "reach", "fwd", "lat", "other_h", "other_move", "rise", "drop",
                       "knee", "flex"))
LOG_OFFSET = 0.01
GAP_RANGE = (-1.0, 2.0)      # s: gap clipped (a running flight makes it negative)
CHAIN_MAX = 3

_MODE = np.array([{"peak": 0, "gain": 1, "absgain": 2}[c[1]] for c in CUES])
_K = len(CUES)


def body_angles(P: np.ndarray) -> tuple[np.ndarray, float]:
    """(angles (2, 3), pitch) of one sensor skeleton P (15, 3), game.sensor.frame.JOINTS order:
    per leg (left, right) the hip flexion (thigh forward of the trunk's down direction), the hip
    abduction (thigh outward) and the knee flexion (angle between thigh and shank), and the
    trunk's pitch (hip centre to neck, from the sensor's vertical), radians. NaN where a joint
    is missing. Angles do not depend on the user's size."""
    P = np.asarray(P, dtype=float)
    lh, rh = P[9], P[10]
    up = P[1] - 0.5 * (lh + rh)
    up = up / max(float(np.linalg.norm(up)), 1e-9)
    left = lh - rh
    left = left - (left @ up) * up
    left = left / max(float(np.linalg.norm(left)), 1e-9)
    fwd = np.cross(left, up)
    thigh = P[[11, 12]] - P[[9, 10]]
    shank = P[[13, 14]] - P[[11, 12]]
    down = -(thigh @ up)
    out = np.empty((2, 3))
    out[:, 0] = np.arctan2(thigh @ fwd, down)
    out[:, 1] = np.arctan2((thigh @ left) * np.array([1.0, -1.0]), down)
    c = np.einsum("ij,ij->i", thigh, shank) / np.maximum(np.linalg.norm(thigh, axis=1) * np.linalg.norm(shank, axis=1),
                                                         1e-9)
    out[:, 2] = np.arccos(np.clip(c, -1.0, 1.0))
    pitch = math.acos(min(max(float(up[1]), -1.0), 1.0))
    return out, pitch


def body_angles_of(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`body_angles` of C skeletons P (C, 15, 3): angles (C, 2, 3), pitch (C,); one compiled call
    for all of them where numba is installed (kernels.body_angles), else `body_angles` each."""
    P = np.asarray(P, dtype=float)
    if kernels.AVAILABLE:
        return kernels.body_angles(np.ascontiguousarray(P))
    both = [body_angles(x) for x in P]
    return (np.array([a for a, _ in both]).reshape(len(P), 2, 3), np.array([b for _, b in both], dtype=float))


def frame_cues(lift: np.ndarray, height: np.ndarray, feet: np.ndarray, root: np.ndarray, facing: np.ndarray,
               knee: np.ndarray, flexion: np.ndarray, tilt: float, yaw: float, angles: np.ndarray,
               pitch: float) -> np.ndarray:
    """The raw per-frame values behind CUES, one row per foot (2, K): what each foot's swing
    would accumulate this frame. Positional cues (reach, lat, other_move) and the twist are
    relative to where things stood at the foot's lift-off and are finished by `cue_values`;
    here they carry the raw coordinates their rows need (see `_raw_rows`)."""
    raw = np.empty((2, _K + 4))
    fx, fz = float(facing[0]), float(facing[2])
    for f in (0, 1):
        g = 1 - f
        raw[f, :_K] = (lift[f], height[f], 0.0, (feet[f, 0] - root[0]) * fx + (feet[f, 2] - root[2]) * fz, 0.0,
                       height[g], 0.0, root[1], -root[1], knee[f], flexion[f], tilt, yaw,
                       angles[f, 0], angles[f, 1], angles[f, 2], angles[g, 0], angles[g, 1], angles[g, 2], pitch)
        raw[f, _K:] = (feet[f, 0], feet[f, 2], feet[g, 0], feet[g, 2])
    return raw


_REACH, _LAT, _OTHER_MOVE, _TWIST = CUE_NAMES.index("reach"), CUE_NAMES.index("lat"), \
    CUE_NAMES.index("other_move"), CUE_NAMES.index("twist")


def cue_values(raw: np.ndarray, origin: np.ndarray, facing: np.ndarray) -> np.ndarray:
    """This frame's value of every cue (2, K) given each foot's values at its lift-off (origin,
    same layout as `frame_cues`): peaks as they are, gains and absolute gains against the
    origin, the positional cues and the twist from the origin's coordinates and heading."""
    v = raw[:, :_K].copy()
    d = raw[:, :_K] - origin[:, :_K]
    v[:, _MODE == 1] = d[:, _MODE == 1]
    v[:, _MODE == 2] = np.abs(d[:, _MODE == 2])
    own = raw[:, _K:_K + 2] - origin[:, _K:_K + 2]
    other = raw[:, _K + 2:] - origin[:, _K + 2:]
    v[:, _REACH] = np.hypot(own[:, 0], own[:, 1])
    v[:, _LAT] = np.abs(own[:, 0] * facing[2] - own[:, 1] * facing[0])
    v[:, _OTHER_MOVE] = np.hypot(other[:, 0], other[:, 1])
    v[:, _TWIST] = np.abs((d[:, _TWIST] + math.pi) % (2.0 * math.pi) - math.pi)
    return v


@dataclass(frozen=True, eq=False)
class SwingCues:
    """Each foot's current (or last) swing as the verifier measures it: arrays over the two feet.

    origin: (2, K + 4) the frame values (`frame_cues`) at the foot's lift-off
    peak:   (2, K) the running maxima of `cue_values` since then
    frames, support: (2,) frames off the ground, and of them carried by the other foot
    """

    origin: np.ndarray = field(default_factory=lambda: np.zeros((2, _K + 4)))
    peak: np.ndarray = field(default_factory=lambda: np.zeros((2, _K)))
    frames: np.ndarray = field(default_factory=lambda: np.zeros(2))
    support: np.ndarray = field(default_factory=lambda: np.zeros(2))


def cues_update(sc: SwingCues, raw: np.ndarray, facing: np.ndarray, lifted: np.ndarray, up: np.ndarray,
                carried: np.ndarray, landed: np.ndarray) -> SwingCues:
    """One frame into each foot's swing: a foot that lifts this frame starts a new swing from this
    frame's values; a foot up (or landing this frame) takes this frame into its maxima."""
    lifted = np.asarray(lifted, dtype=bool)
    origin = np.where(lifted[:, None], raw, sc.origin)
    v = cue_values(raw, origin, facing)
    counting = (np.asarray(up, dtype=bool) | np.asarray(landed, dtype=bool))
    peak = np.where(lifted[:, None], v, np.where(counting[:, None], np.maximum(sc.peak, v), sc.peak))
    upf = np.asarray(up, dtype=float)
    frames = np.where(lifted, 0.0, sc.frames) + upf
    support = np.where(lifted, 0.0, sc.support) + upf * np.asarray(carried, dtype=float)
    return SwingCues(origin, peak, frames, support)


_REACH_COL, _LAT_COL, _OTHER_COL, _TWIST_COL = (int(_REACH), int(_LAT), int(_OTHER_MOVE), int(_TWIST))
CUE_COLUMNS = (_MODE, _REACH_COL, _LAT_COL, _OTHER_COL, _TWIST_COL)     # what the cue kernels take after the frame


def frame_update(sc: SwingCues, lift: np.ndarray, height: np.ndarray, feet: np.ndarray, root: np.ndarray,
                 facing: np.ndarray, knee: np.ndarray, flexion: np.ndarray, tilt: float, yaw: float,
                 angles: np.ndarray, pitch: float, lifted: np.ndarray, up: np.ndarray, carried: np.ndarray,
                 landed: np.ndarray) -> tuple[np.ndarray, SwingCues]:
    """(`frame_cues` of this frame, `cues_update` of the swings with it): one compiled call where
    numba is installed (kernels.cues_update), else the two NumPy functions (its reference)."""
    if not kernels.AVAILABLE:
        raw = frame_cues(lift, height, feet, root, facing, knee, flexion, tilt, yaw, angles, pitch)
        return raw, cues_update(sc, raw, facing, lifted, up, carried, landed)
    f = np.asarray
    raw, origin, peak, frames, support = kernels.cues_update(
        sc.origin, sc.peak, sc.frames, sc.support, f(lift, dtype=float), f(height, dtype=float),
        f(feet, dtype=float), f(root, dtype=float), f(facing, dtype=float), f(knee, dtype=float),
        f(flexion, dtype=float), float(tilt), float(yaw), f(angles, dtype=float), float(pitch), f(lifted, dtype=bool),
        f(up, dtype=bool), f(carried, dtype=bool), f(landed, dtype=bool), *CUE_COLUMNS)
    new = object.__new__(SwingCues)          # (the constructor would only set these four fields)
    new.__dict__.update(origin=origin, peak=peak, frames=frames, support=support)
    return raw, new


def swing_vector(sc: SwingCues, foot: int, duration: float, raw: np.ndarray) -> np.ndarray:
    """SWING_NAMES of `foot`'s swing now: its duration (s), the share of its frames carried by the
    other foot, its net displacement (the foot from where it lifted, m) and its cue maxima."""
    own = raw[foot, _K:_K + 2] - sc.origin[foot, _K:_K + 2]
    support = float(sc.support[foot] / sc.frames[foot]) if sc.frames[foot] > 0 else 1.0
    return np.concatenate([[duration, support, math.hypot(own[0], own[1])], sc.peak[foot]])


def dp_vector(kind: str, gap: float, chain: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The FEATURE_NAMES vector of one decision point (raw values: `Verifier` transforms them)."""
    return np.concatenate([[1.0 if kind == "lift" else 0.0, gap, float(chain)], a, b])


_LOG_COLUMNS = np.array([n[2:] in LOG_SWING for n in FEATURE_NAMES])
_GAP, _CHAIN = FEATURE_NAMES.index("gap"), FEATURE_NAMES.index("chain")
_IS_LIFT, _A_DUR, _B_DUR = FEATURE_NAMES.index("is_lift"), FEATURE_NAMES.index("a_dur"), FEATURE_NAMES.index("b_dur")


def transform(X: np.ndarray) -> np.ndarray:
    """The model's inputs from raw DP vectors (..., F): distances as log(x + 1 cm), the gap and the
    chain clipped; non-finite values (a missing joint's angle) as 0."""
    X = np.array(X, dtype=float)
    X = np.where(np.isfinite(X), X, 0.0)
    X[..., _LOG_COLUMNS] = np.log(np.maximum(X[..., _LOG_COLUMNS], 0.0) + LOG_OFFSET)
    X[..., _GAP] = np.clip(X[..., _GAP], *GAP_RANGE)
    X[..., _CHAIN] = np.minimum(X[..., _CHAIN], CHAIN_MAX)
    return X


@dataclass(frozen=True, eq=False)
class LogisticModel:
    """What a fitted decision of this kind holds (the walk verifier; the action models,
    game.motion.actions): the features it reads, the standardisation of their transformed values,
    the logistic regression's coefficients, and the envelope of raw values beyond which it scores 0."""

    features: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    coef: np.ndarray
    intercept: float
    envelope: dict[str, tuple[float | None, float | None]]


@dataclass(frozen=True, eq=False)
class Verifier(LogisticModel):
    """A fitted verifier (docs/recogniser.md): the envelope, the logistic model, the thresholds.

    features:   FEATURE_NAMES it was fitted with (a file of other features is refused)
    mean, scale: the standardisation of the transformed vector
    coef, intercept: the logistic regression on the standardised vector
    envelope:   {feature: (lower, upper)} bounds of raw values (None: open): a DP outside any
                scores 0
    threshold:  {kind: probability} a DP of that kind starts walking at or above
    confirm:    s a lift must have lasted to be a "lift" DP
    min_swing:  s, the shortest swing that is a step: a DP whose finished swings (A's, and B's at a
                "land" DP) are shorter scores 0
    fitted:     provenance (command, data, participants, library versions)
    """

    threshold: dict[str, float]
    confirm: float
    min_swing: float = 0.0
    fitted: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if tuple(self.features) != FEATURE_NAMES:
            raise ValueError("the verifier's features are not this version's (refit it: wipnav fit-recogniser)")
        object.__setattr__(self, "_envelope", Envelope.of(FEATURE_NAMES, self.envelope))

    def inside(self, x: np.ndarray) -> np.ndarray:
        """Whether raw DP vectors (..., F) lie within the envelope and their finished swings last
        min_swing (NaN counts as inside)."""
        x = np.asarray(x, dtype=float)
        short = (x[..., _A_DUR] < self.min_swing) | ((x[..., _IS_LIFT] < 0.5) & (x[..., _B_DUR] < self.min_swing))
        return self._envelope.inside(x) & ~short

    def probability(self, x: np.ndarray) -> np.ndarray:
        """P(walking) of raw DP vectors (..., F); 0 outside the envelope."""
        return np.where(self.inside(x), logistic(transform(x), self.mean, self.scale, self.coef, self.intercept), 0.0)

    def starts(self, kind: str, x: np.ndarray) -> tuple[bool, float]:
        """(start?, probability) of one DP."""
        p = float(self.probability(x))
        return p >= self.threshold[kind], p

    def to_json(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "features": list(self.features),
                "mean": json_floats(self.mean), "scale": json_floats(self.scale), "coef": json_floats(self.coef),
                "intercept": float(self.intercept),
                "envelope": {k: [json_bound(lo), json_bound(hi)] for k, (lo, hi) in self.envelope.items()},
                "threshold": {k: float(v) for k, v in self.threshold.items()}, "confirm_s": float(self.confirm),
                "min_swing_s": float(self.min_swing),
                "fitted": self.fitted}

    @classmethod
    def from_json(cls, data: dict, source: str = "verifier") -> Verifier:
        if data.get("format") != FORMAT:
            raise ValueError(f"{source}: not a walk verifier (format {data.get('format')!r})")
        if data.get("version") != VERSION:
            raise ValueError(f"{source}: verifier version {data.get('version')!r}, this wipnav reads {VERSION}")
        try:
            return cls(tuple(data["features"]), np.array(data["mean"], dtype=float),
                       np.array(data["scale"], dtype=float), np.array(data["coef"], dtype=float),
                       float(data["intercept"]), {k: (v[0], v[1]) for k, v in data["envelope"].items()},
                       {k: float(data["threshold"][k]) for k in DP_KINDS}, float(data["confirm_s"]),
                       float(data["min_swing_s"]), dict(data.get("fitted", {})))
        except (KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"{source}: malformed verifier ({exc})") from None


@dataclass(frozen=True, eq=False)
class Envelope:
    """Bounds of some of a vector's features: their columns and (lower, upper) bounds (inf: open)."""

    columns: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def of(cls, features: tuple[str, ...], bounds: dict[str, tuple[float | None, float | None]]) -> Envelope:
        idx = np.array([list(features).index(k) for k in bounds], dtype=int)
        b = np.array([[-np.inf if lo is None else lo, np.inf if hi is None else hi] for lo, hi in bounds.values()],
                     dtype=float).reshape(len(idx), 2)
        return cls(idx, b[:, 0], b[:, 1])

    def inside(self, x: np.ndarray) -> np.ndarray:
        """Whether raw vectors (..., F) lie within every bound (NaN counts as inside)."""
        v = np.asarray(x, dtype=float)[..., self.columns]
        return ~np.any((v > self.upper) | (v < self.lower), axis=-1)


def logistic(z: np.ndarray, mean: np.ndarray, scale: np.ndarray, coef: np.ndarray, intercept: float) -> np.ndarray:
    """The logistic model's probability of transformed vectors z (..., F), standardised by mean and scale."""
    return 1.0 / (1.0 + np.exp(-(((z - mean) / scale) @ coef + intercept)))


def json_bound(x: float | None) -> float | None:
    """A bound as JSON holds it: None for an open one."""
    return None if x is None or not np.isfinite(x) else float(x)


def json_floats(a: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(a).ravel()]


def write_verifier(v: Verifier, path: str | Path) -> None:
    Path(path).write_text(json.dumps(v.to_json(), indent=1) + "\n", encoding="utf-8")


@lru_cache(maxsize=32)
def _read(path: str, mtime: float, what: str) -> object:  # noqa: ARG001 (the cache key: a changed file is read again)
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc})") from None


def read_json(path: str | Path, what: str) -> object:
    """A model file's JSON, read once per path and modification time (ValueError naming the file
    and `what` it should hold)."""
    p = Path(path)
    try:
        mtime = p.stat().st_mtime
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    return _read(str(p), mtime, what)


@lru_cache(maxsize=16)
def _verifier(path: str, data_id: int) -> Verifier:  # noqa: ARG001 (the cache key: the JSON read)
    return Verifier.from_json(read_json(path, "verifier"), path)


def load_verifier(path: str | Path) -> Verifier:
    """A verifier file, read once per path and modification time."""
    return _verifier(str(path), id(read_json(path, "verifier")))
