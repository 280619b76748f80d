"""Jumps and kicks from the user's skeleton (pure): the per-frame cues, the decision points, the fitted model.

A gesture that makes the character act (systems.actions: JumpGesture, KickGesture) asks for an
action when the user performs it; this module says when. Like the walking recogniser's verifier
(game.motion.verifier), it decides at *decision points* (DPs) with a model fitted from labelled
recordings (`ActionModel`, fitted by game.recogniser.fit_actions, `wipnav fit-recogniser`;
docs/actions.md), and nothing in the decision is set by hand.

Glossary:
    standing level  the height of the user's raw hip centre and of each raw foot joint while the
                    user stands on both feet (sensor metres), tracked with `ActionSettings.standing_halflife`
    rise            a raw joint's height above its standing level times the user's calibrated leg
                    ratio (character metres: a child's and an adult's jumps measure alike), the median
                    of the last three frames (a one-frame tracker spike is no jump)
    lift            min(hip rise, left foot rise, right foot rise): the whole body up, both feet
                    off the ground together
    flight          an episode of lift above `gate` (ContactSettings.flight_height, what "both feet
                    off the ground" means to the contacts): a jump's candidate
    swing           one foot off the ground (the Contact component's run of frames without
                    contact): a kick's candidate
    DP              every frame of a flight from its second frame (a jump DP), or of a swing that has
                    lasted `min_swing` with the other foot on the ground (a kick DP, per foot): the
                    features so far (running maxima), which the model scores
    size            the measure that labels an episode for fitting: a flight's peak lift, a swing's
                    peak forward reach (game.recogniser: the largest episode of a jump or kick
                    recording, from the DP at which it reaches its size, is the positive)

Every distance is in the character domain (the puppet is scaled to the character by the calibrated
leg ratio); angles are the puppet's (from the retargeted sensor skeleton) and do not depend on size.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from game.motion import kernels
from game.motion import verifier as vf

FORMAT = "wipnav-action-models"
VERSION = 1
KINDS = ("jump", "kick")
FOOT_NAMES = ("left", "right")

# A jump DP's features (all over the flight so far unless said): the peak lift; the peaks of the
# hip rise and of each foot's rise (the lower of the two feet); the largest difference between the
# feet's rises (a jump lifts both, a hop or a running step one); how long the flight has lasted; the
# crouch before it (the hips' largest drop below standing in the JUMP_BEFORE s before it began: a
# jump's counter-movement); the retargeting's airborne height; the trunk's largest tilt; the higher
# puppet foot's largest height (both feet near the ground in the character: together); the feet's
# largest sideways distance apart (a jumping jack spreads them); the body's largest angle from the
# user's own neutral facing (Puppet.facing_yaw: the jumps and kicks of the recordings face the sensor,
# and a user walking across the room, turned away, throws a foot ahead at every step)
JUMP_FEATURES = ("lift", "hip_rise", "feet_rise", "asym", "dur", "crouch", "air", "tilt", "foot_h", "spread",
                 "facing")
# A kick DP's features (over the swing so far): how far the foot went ahead of the standing foot
# along the pelvis' facing; its largest height; the thigh's and the shank's largest forward
# elevation from straight down (a kick raises both: the leg extends; a knee raise lifts the thigh
# alone) and the shank's at the farthest reach; the thigh's angle out of the sagittal plane (a leg
# lifted to the side) and the foot's sideways distance from the standing foot; the swing's duration and the
# share of it the other foot carried; the airborne height; the landings in the KICK_BEFORE s before
# the lift that ended a swing of min_swing or more (a stepping rhythm; the contacts' one-frame flicker
# is none); the trunk's tilt; the hips' drop (a lunge, a squat); the standing
# foot's height; the foot's fastest forward speed (a kick is thrown); the knee's bend at the
# farthest reach (thigh minus shank elevation); the body's largest angle from the neutral facing
KICK_FEATURES = ("ahead", "height", "thigh", "shank", "shank_at", "side", "lat", "dur", "support", "air", "steps",
                 "tilt", "drop", "other_h", "speed", "bend", "facing")
FEATURES = {"jump": JUMP_FEATURES, "kick": KICK_FEATURES}
# the features that enter the model as log(x + 1 cm): distances (a 2 cm and a 4 cm lift differ as
# much as 20 and 40 cm)
LOG_FEATURES = frozenset(("lift", "hip_rise", "feet_rise", "asym", "crouch", "air", "foot_h", "spread", "height",
                          "lat", "drop", "other_h"))
LOG_OFFSET = 0.01
# the envelope (game.recogniser.fit_actions): features a DP must not exceed, and features it must
# reach, beyond the fences of the positives' own values. A jump lifts the body at least as a jump
# does and keeps the feet together and the trunk up; a kick throws the foot ahead and up with the
# thigh and shank raised while the other foot carries, and neither squats, bows nor hops much.
ENVELOPE_UPPER = {"jump": ("asym", "tilt", "foot_h", "spread", "facing"),
                  "kick": ("shank", "side", "lat", "air", "tilt", "drop", "other_h", "facing")}
ENVELOPE_LOWER = {"jump": ("lift",), "kick": ("ahead", "height", "thigh", "shank", "support")}
JUMP_BEFORE = 0.6          # s before a flight searched for the crouch (a counter-movement takes 0.2-0.5 s)
KICK_BEFORE = 1.5          # s before a swing's lift-off whose landings count as a stepping rhythm
SMOOTH = 3                 # frames of the causal median the cues take


@dataclass(frozen=True)
class ActionSettings:
    """Jumps and kicks (docs/actions.md); [settings.actions] in a scenario.

    gestures:       the shipped action gestures a simulation runs (names `wipnav gestures` lists):
                    both by default; [] runs neither (a plug-in's are added with --gesture)
    model:          "default" (the shipped models, assets/recogniser/actions.json), a path to a
                    model file, or "off" (decision points measured, never acted on: for fitting)
    standing_halflife: how fast the standing levels follow the user (s); they are updated only
                    while both feet are down and the body is not lifted
    min_swing:      a swing is a kick's candidate once the foot has been up this long (s): the
                    walking recogniser's shortest confirm time (two frames at 30 Hz)
    refractory:     after asking for an action, a gesture asks for none for this long (s): one jump
                    is one action, however many of its DPs score above the threshold
    """

    gestures: tuple[str, ...] = ("jump", "kick")
    model: str = "default"
    standing_halflife: float = 2.0
    min_swing: float = 2.0 / 30.0
    refractory: float = 0.8

    def __post_init__(self) -> None:
        if isinstance(self.gestures, str) or not all(isinstance(g, str) for g in self.gestures):
            raise ValueError(f"gestures must be a list of gesture names, not {self.gestures!r}")
        object.__setattr__(self, "gestures", tuple(self.gestures))
        if not self.standing_halflife > 0:
            raise ValueError(f"standing_halflife must be positive, not {self.standing_halflife!r}")


DEFAULT_MODEL = "default"
NO_MODEL = "off"


# --------------------------------------------------------------------------------------------
# One frame in


@dataclass(frozen=True, eq=False)
class ActionFrame:
    """What the action recognisers see of one fresh sensor frame.

    t:           time (s)
    in_contact:  (2,) the Contact component's feet on the ground
    height:      (2,) the puppet's sole heights (m)
    airborne:    the retargeting's lower sole above the standing level (m)
    feet, knees, hips: (2, 3) the puppet's ankles, knees and hips (left, right), character space
    root, top:   (3,) the puppet's root and spine top
    raw:         (3,) the raw sensor frame's hip centre height and left and right foot heights (m)
    ratio:       the calibrated character / user leg-length ratio
    facing:      the body's angle from the user's own neutral facing (Puppet.facing_yaw, rad)
    """

    t: float
    in_contact: np.ndarray
    height: np.ndarray
    airborne: float
    feet: np.ndarray
    knees: np.ndarray
    hips: np.ndarray
    root: np.ndarray
    top: np.ndarray
    raw: np.ndarray
    ratio: float = 1.0
    facing: float = 0.0

    @classmethod
    def from_row(cls, row) -> ActionFrame:
        """The frame of a kernel row (`frame_row`'s layout, kernels.ACTION_FRAME values)."""
        r = np.asarray(row, dtype=float)
        return cls(float(r[0]), r[1:3] != 0.0, r[3:5].copy(), float(r[5]), r[6:12].reshape(2, 3).copy(),
                   r[12:18].reshape(2, 3).copy(), r[18:24].reshape(2, 3).copy(), r[24:27].copy(), r[27:30].copy(),
                   r[30:33].copy(), float(r[33]), float(r[34]))


# A bone's angles (frame_cues): its forward elevation in the sagittal plane from straight down (0
# hanging, pi/2 horizontal ahead), and its angle out of that plane (0 in it, pi/2 straight out to the
# side: an abduction, measured so that a thigh raised ahead with a little outward lean is not one).


def frame_cues(frame: ActionFrame) -> np.ndarray:
    """This frame's raw values (the row `ActionCues` smooths): the raw heights (3), the airborne
    height, the trunk tilt, the root's height, per foot its height, its reach ahead of and its
    sideways distance from the other foot, its thigh's and shank's forward and the thigh's sideways
    angles (`_elevation`), its distance along the facing (for its forward speed), and the body's
    angle from the neutral facing. The puppet's facing comes from its hips. On floats: the NumPy
    form of the same arithmetic on (2, 3) arrays cost about four times as long per frame."""
    (hl, hr), (kl, kr), (fl, fr) = frame.hips.tolist(), frame.knees.tolist(), frame.feet.tolist()
    lx, lz = hl[0] - hr[0], hl[2] - hr[2]
    # (a square root, not math.hypot: CPython's hypot and the C library's, which the compiled
    # cues call, differ in the last bit in about 1 case in 160, and kernels.action_frames must
    # give these values bit for bit)
    n = math.sqrt(lx * lx + lz * lz)
    lx, lz = (lx / n, lz / n) if n > 1e-9 else (1.0, 0.0)
    fx, fz = -lz, lx                                          # forward: the left turned a quarter right
    dx, dz = fl[0] - fr[0], fl[2] - fr[2]
    ahead = dx * fx + dz * fz
    side = abs(dx * lx + dz * lz)
    angles = []
    for (ax, ay, az), (bx, by, bz) in ((hl, kl), (hr, kr), (kl, fl), (kr, fr)):
        vx, vy, vz = bx - ax, by - ay, bz - az
        norm = max(math.sqrt(vx * vx + vy * vy + vz * vz), 1e-9)
        angles.append((math.atan2(vx * fx + vz * fz, -vy), math.asin(min(abs(vx * lx + vz * lz) / norm, 1.0))))
    (tx, ty, tz), (rx, ry, rz) = frame.top.tolist(), frame.root.tolist()
    vx, vy, vz = tx - rx, ty - ry, tz - rz
    r = math.sqrt(vx * vx + vy * vy + vz * vz)
    tilt = math.acos(min(max(vy / r, -1.0), 1.0)) if r > 1e-9 else 0.0
    h = frame.height.tolist()
    raw = frame.raw.tolist()
    return np.array([*raw, frame.airborne, tilt, ry, h[0], h[1], ahead, -ahead, side, side,
                     angles[0][0], angles[1][0], angles[2][0], angles[3][0], angles[0][1], angles[1][1],
                     fl[0] * fx + fl[2] * fz, fr[0] * fx + fr[2] * fz, abs(float(frame.facing))])


_ROW = 21
# columns of a frame_cues row
_RAW, _AIR, _TILT, _ROOT, _H, _AHEAD, _SIDE, _THIGH, _SHANK, _THIGH_S, _FWD, _FACING = (
    slice(0, 3), 3, 4, 5, slice(6, 8), slice(8, 10), slice(10, 12), slice(12, 14), slice(14, 16), slice(16, 18),
    slice(18, 20), 20)


@dataclass(frozen=True, eq=False)
class ActionCues:
    """What the action recognisers remember between frames (replaced every frame).

    recent:     the last SMOOTH frame_cues rows (raw), newest last
    standing:   (3,) the standing levels of the raw hip centre and feet (m), NaN before the first frame
    rest_root:  the puppet root's standing height (m), NaN before the first frame
    t:          the last frame's time (s)
    lifts:      ((t, lift, hip rise), ...) of the last JUMP_BEFORE s (the crouch before a flight)
    landings:   landing times of the last KICK_BEFORE s of swings that lasted min_swing
    was_down:   (2,) whether each foot was down on the last frame
    up_since:   (2,) when each foot last left the ground (s), NaN while it has not
    flight:     the flight under way: (episode, start t, crouch, running maxima (dict)), or None
    swings:     per foot, the swing under way: (episode, lift-off t, steps before, frames, carried
                frames, running maxima (dict), the last forward position of the foot), or None
    episodes:   episodes begun so far (their ids)
    """

    recent: tuple = ()
    standing: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    rest_root: float = math.nan
    t: float = math.nan
    lifts: tuple = ()
    landings: tuple = ()
    flight: tuple | None = None
    swings: tuple = (None, None)
    episodes: int = 0
    was_down: tuple = (True, True)
    up_since: tuple = (math.nan, math.nan)


def _median(rows: tuple) -> np.ndarray:
    """The elementwise median of the last three rows (median(a, b, c) = max(min(a, b), min(max(a,
    b), c)): np.median of a stack costs ~15 us a frame), the newest row while there are fewer."""
    if len(rows) < SMOOTH:
        return rows[-1]
    a, b, c = rows
    return np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))


def _recent(events: tuple, t: float, window: float) -> tuple:
    """The time-ordered events (each a time or a tuple that starts with one) of the last `window` s
    before t: the old ones drop off the front."""
    k = 0
    for e in events:
        if t - (e[0] if isinstance(e, tuple) else e) <= window:
            break
        k += 1
    return events[k:]


def cues_update(cues: ActionCues, frame: ActionFrame, settings: ActionSettings, gate: float
                ) -> tuple[ActionCues, tuple]:
    """One fresh frame: the new state and this frame's decision points, a tuple of
    (kind, foot, episode, size, vector, start) (foot -1 for a jump; vector in FEATURES[kind] order;
    start: when the episode began, s).

    gate: the lift above which both feet are off the ground (ContactSettings.flight_height, m).
    A frame ContactSystem held for crossed legs is taken in like any other: a kick swings its leg
    across the other, and the tracker's crossing test holds a kick's farthest frames (leaving them
    out, 11 of the 20 Kinder-Gator kicks were detected cross-validated by participant, 17 with them).
    """
    # per frame on floats where the values are a handful (NumPy's per-call cost dominated here)
    t = float(frame.t)
    dt = t - cues.t if math.isfinite(cues.t) and t > cues.t else 0.0
    row = frame_cues(frame)
    recent = (*cues.recent, row)[-SMOOTH:]
    c = _median(recent).tolist()        # (indexed as floats below: a NumPy scalar costs ~0.1 us a read)
    raw = c[_RAW]
    seen = all(math.isfinite(x) for x in raw)
    standing = cues.standing.tolist()
    if not all(math.isfinite(x) for x in standing):
        standing = raw if seen else standing
    known = seen and all(math.isfinite(x) for x in standing)
    ratio = float(frame.ratio)
    rise = [(a - b) * ratio for a, b in zip(raw, standing, strict=True)]
    # (a missing hip or foot joint: no lift can be measured, so none is a flight)
    lift = min(rise) if known else -math.inf
    root_y = c[_ROOT]
    rest_root = cues.rest_root if math.isfinite(cues.rest_root) else root_y
    down_l, down_r = bool(frame.in_contact[0]), bool(frame.in_contact[1])
    if down_l and down_r and lift < gate and dt > 0 and known:
        # standing on both feet, the body not lifted: the levels follow the user (who may shift,
        # or be tracked a little higher or lower as they move about), by dt of an exponential
        a = 1.0 - 2.0 ** (-dt / settings.standing_halflife)
        standing = [s + a * (x - s) for s, x in zip(standing, raw, strict=True)]
        rest_root += a * (root_y - rest_root)
    lifts = _recent(cues.lifts, t, JUMP_BEFORE) + (((t, lift, rise[0]),) if known else ())
    was_l, was_r = cues.was_down
    up_l, up_r = cues.up_since
    stepped = sum(1 for now, was, up in ((down_l, was_l, up_l), (down_r, was_r, up_r))
                  if now and not was and t - up >= settings.min_swing - 1e-9)
    landings = _recent(cues.landings, t, KICK_BEFORE) + (t,) * stepped
    up_since = tuple(t if not now and was else (math.nan if now else up)
                     for now, was, up in ((down_l, was_l, up_l), (down_r, was_r, up_r)))
    down = (down_l, down_r)
    standing = np.array(standing)
    episodes = cues.episodes
    dps: list[tuple] = []
    flight, episodes = _flight_update(cues, c, rise, lift, gate, t, episodes, dps)
    swings, episodes = _swings_update(cues, c, down, t, dt, rest_root, episodes, settings, dps)
    new = ActionCues(recent, standing, rest_root, t, lifts, landings, flight, swings, episodes, down, up_since)
    return new, tuple(dps)


def cue_rows(n: int) -> np.ndarray:
    """(n, kernels.ACTION_STATE) fresh ActionCues as the rows `cues_update_many` keeps (the kernel's
    layout: kernels.action_frames)."""
    return kernels.action_rows(n)


def frame_row(frame: ActionFrame) -> list[float]:
    """An ActionFrame as the kernel's row (kernels.ACTION_FRAME values)."""
    return [float(frame.t), *np.asarray(frame.in_contact, dtype=float).tolist(), *frame.height.tolist(),
            float(frame.airborne), *frame.feet.ravel().tolist(), *frame.knees.ravel().tolist(),
            *frame.hips.ravel().tolist(), *frame.root.tolist(), *frame.top.tolist(), *frame.raw.tolist(),
            float(frame.ratio), float(frame.facing)]


def cues_update_many(rows: np.ndarray, frames, settings: ActionSettings, gate: float
                     ) -> tuple[np.ndarray, list[tuple]]:
    """`cues_update` of several characters' fresh frames in one compiled call (kernels.action_frames;
    the reference is cues_update, which tests/motion/test_actions.py checks it against on real
    recordings): rows (C, ACTION_STATE) their cues (`cue_rows`), frames (C, ACTION_FRAME) their
    frames as rows (`frame_row`). Returns the new rows and each character's decision points, as
    cues_update gives them."""
    new, jump, kick = kernels.action_frames(
        np.ascontiguousarray(rows, dtype=float), np.array(frames, dtype=float),
        float(gate), float(settings.standing_halflife), float(settings.min_swing), JUMP_BEFORE, KICK_BEFORE)
    dps: list[tuple] = []
    for c in range(len(frames)):
        out = []
        if jump[c, 0]:
            out.append(("jump", -1, int(jump[c, 1]), float(jump[c, 2]), jump[c, 4:].copy(), float(jump[c, 3])))
        for f in (0, 1):
            if kick[c, f, 0]:
                out.append(("kick", f, int(kick[c, f, 1]), float(kick[c, f, 2]), kick[c, f, 4:].copy(),
                            float(kick[c, f, 3])))
        dps.append(tuple(out))
    return new, dps


def _flight_update(cues: ActionCues, c: list, rise: list, lift: float, gate: float, t: float,
                   episodes: int, dps: list) -> tuple[tuple | None, int]:
    """The flight under way one frame on (None when the lift is under the gate), its DP appended."""
    if lift < gate:
        return None, episodes
    flight = cues.flight
    if flight is None:
        crouch = max(0.0, -min((x[2] for x in cues.lifts), default=0.0))
        flight = (episodes, t, crouch, dict.fromkeys(("lift", "hip_rise", "feet_rise", "asym", "air", "tilt", "foot_h",
                                                      "spread", "facing"), -math.inf))
        episodes += 1
    ep, start, crouch, peak = flight
    now = {"lift": lift, "hip_rise": float(rise[0]), "feet_rise": float(min(rise[1], rise[2])),
           "asym": abs(float(rise[1] - rise[2])), "air": float(c[_AIR]), "tilt": float(c[_TILT]),
           "foot_h": float(max(c[_H])), "spread": float(c[_SIDE][0]), "facing": float(c[_FACING])}
    peak = {k: max(peak[k], v) for k, v in now.items()}
    if t > start:                     # (its second frame on: one frame of lift is no flight)
        v = {**peak, "dur": t - start, "crouch": crouch}
        dps.append(("jump", -1, ep, peak["lift"], np.array([v[k] for k in JUMP_FEATURES]), start))
    return (ep, start, crouch, peak), episodes


_KICK_PEAKS = ("ahead", "height", "thigh", "shank", "side", "lat", "air", "tilt", "drop", "other_h", "speed", "facing")


def _swings_update(cues: ActionCues, c: list, down: tuple, t: float, dt: float, rest_root: float,
                   episodes: int, settings: ActionSettings, dps: list) -> tuple[tuple, int]:
    """Each foot's swing one frame on (None while the foot is down), its DP appended once the swing
    has lasted min_swing with the other foot down."""
    swings = list(cues.swings)
    for f in (0, 1):
        if down[f]:
            swings[f] = None
            continue
        sw = swings[f]
        fwd = float(c[_FWD][f])
        if sw is None:
            steps = sum(1 for x in cues.landings if t - x <= KICK_BEFORE)
            sw = (episodes, t, steps, 0, 0, dict.fromkeys((*_KICK_PEAKS, "shank_at", "bend"), -math.inf), fwd)
            episodes += 1
        ep, start, steps, frames, carried, peak, last_fwd = sw
        frames += 1
        carried += int(down[1 - f])
        speed = (fwd - last_fwd) / dt if dt > 0 else 0.0
        now = {"ahead": float(c[_AHEAD][f]), "height": float(c[_H][f]), "thigh": float(c[_THIGH][f]),
               "shank": float(c[_SHANK][f]), "side": float(c[_THIGH_S][f]), "lat": float(c[_SIDE][f]),
               "air": float(c[_AIR]), "tilt": float(c[_TILT]), "drop": max(0.0, rest_root - float(c[_ROOT])),
               "other_h": float(c[_H][1 - f]), "speed": speed, "facing": float(c[_FACING])}
        farther = now["ahead"] > peak["ahead"]
        peak = {k: max(peak[k], now[k]) for k in _KICK_PEAKS} | {
            "shank_at": now["shank"] if farther else peak["shank_at"],
            "bend": now["thigh"] - now["shank"] if farther else peak["bend"]}
        swings[f] = (ep, start, steps, frames, carried, peak, fwd)
        if t - start >= settings.min_swing - 1e-9 and down[1 - f]:
            v = {**peak, "dur": t - start, "support": carried / frames, "steps": float(steps)}
            dps.append(("kick", f, ep, peak["ahead"], np.array([v[k] for k in KICK_FEATURES]), start))
    return tuple(swings), episodes


# --------------------------------------------------------------------------------------------
# The model


def transform(kind: str, X: np.ndarray) -> np.ndarray:
    """The model's inputs from raw DP vectors (..., F) of `kind`: distances as log(x + 1 cm);
    non-finite values as 0."""
    X = np.array(X, dtype=float)
    X = np.where(np.isfinite(X), X, 0.0)
    cols = _log_columns(kind)
    X[..., cols] = np.log(np.maximum(X[..., cols], 0.0) + LOG_OFFSET)
    return X


@lru_cache(maxsize=4)
def _log_columns(kind: str) -> np.ndarray:
    return np.array([n in LOG_FEATURES for n in FEATURES[kind]])


@dataclass(frozen=True, eq=False)
class ActionModel(vf.LogisticModel):
    """A fitted decision for one kind of action (docs/actions.md): an envelope, a logistic model
    over the standardised transformed vector, a threshold.

    kind:        "jump" or "kick"
    features:    FEATURES[kind] it was fitted with (a file of other features is refused)
    mean, scale, coef, intercept: the standardisation and the logistic regression
    envelope:    {feature: (lower, upper)} bounds of raw values (None: open): a DP outside scores 0
    threshold:   the probability at or above which a DP asks for the action
    fitted:      provenance (command, data, participants, library versions)
    """

    kind: str
    threshold: float
    fitted: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown action kind {self.kind!r} (known: {', '.join(KINDS)})")
        if tuple(self.features) != FEATURES[self.kind]:
            raise ValueError(f"the {self.kind} model's features are not this version's (refit it: "
                             "wipnav fit-recogniser)")
        object.__setattr__(self, "_envelope", vf.Envelope.of(self.features, self.envelope))

    def inside(self, x: np.ndarray) -> np.ndarray:
        """Whether raw DP vectors (..., F) lie within the envelope (NaN counts as inside)."""
        return self._envelope.inside(x)

    def probability(self, x: np.ndarray) -> np.ndarray:
        """P(action) of raw DP vectors (..., F); 0 outside the envelope."""
        p = vf.logistic(transform(self.kind, x), self.mean, self.scale, self.coef, self.intercept)
        return np.where(self.inside(x), p, 0.0)

    def to_json(self) -> dict:
        return {"kind": self.kind, "features": list(self.features), "mean": vf.json_floats(self.mean),
                "scale": vf.json_floats(self.scale), "coef": vf.json_floats(self.coef),
                "intercept": float(self.intercept),
                "envelope": {k: [vf.json_bound(lo), vf.json_bound(hi)] for k, (lo, hi) in self.envelope.items()},
                "threshold": float(self.threshold), "fitted": self.fitted}

    @classmethod
    def from_json(cls, data: dict, source: str = "model") -> ActionModel:
        try:
            return cls(tuple(data["features"]), np.array(data["mean"], dtype=float),
                       np.array(data["scale"], dtype=float), np.array(data["coef"], dtype=float),
                       float(data["intercept"]), {k: (v[0], v[1]) for k, v in data["envelope"].items()},
                       kind=str(data["kind"]), threshold=float(data["threshold"]), fitted=dict(data.get("fitted", {})))
        except (KeyError, TypeError, IndexError) as exc:
            raise ValueError(f"{source}: malformed action model ({exc})") from None


def models_json(models: dict[str, ActionModel]) -> dict:
    """The JSON document of a dict {kind: ActionModel} (what write_models writes)."""
    return {"format": FORMAT, "version": VERSION, "models": {k: m.to_json() for k, m in models.items()}}


def write_models(models: dict[str, ActionModel], path: str | Path) -> None:
    """The models of a dict {kind: ActionModel} as one JSON file."""
    Path(path).write_text(json.dumps(models_json(models), indent=1) + "\n", encoding="utf-8")


@lru_cache(maxsize=16)
def _models(path: str, data_id: int) -> dict[str, ActionModel]:  # noqa: ARG001 (the cache key: the JSON read)
    doc = vf.read_json(path, "action models")
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if fmt != FORMAT:
        raise ValueError(f"{path}: not an action model file (format {fmt!r})")
    if doc.get("version") != VERSION:
        raise ValueError(f"{path}: action model version {doc.get('version')!r}, this wipnav reads {VERSION}")
    models = doc.get("models")
    if not isinstance(models, dict):
        raise ValueError(f"{path}: malformed action models (no \"models\" table)")
    return {k: ActionModel.from_json(v, f"{path}: {k}") for k, v in models.items()}


def load_models(path: str | Path) -> dict[str, ActionModel]:
    """An action model file, read once per path and modification time."""
    return _models(str(path), id(vf.read_json(path, "action models")))


def models_of(settings: ActionSettings) -> dict[str, ActionModel] | None:
    """The models a simulation's action gestures use (None: "off", decision points only)."""
    if settings.model == NO_MODEL:
        return None
    if settings.model == DEFAULT_MODEL:
        from game.paths import ACTION_MODELS

        return load_models(ACTION_MODELS)
    return load_models(settings.model)
