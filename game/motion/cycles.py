"""Step-cycle preprocessing of mocap walks (paper §3.3.1, Table 1; SPEC §3.5).

Foot contacts are detected in a clip, the clip is cut into single steps, and each step is kept
as a **left-leading** cycle (from a left-foot landing to the next right-foot landing) or a
**right-leading** one (right landing to the next left landing), with its duration, speed, turn
rate and contact key times. The result is cached so the next start is fast.

Glossary:
    foot point   a point whose height and speed decide contact: the ankle joint and the toe
                 (a toe joint, or the ankle's end site); a foot is in contact when any of its
                 points is
    h            a point's height above its own planted level (a low percentile of its height
                 over the clip), so the ground need not be at y = 0 and ankles sit where they sit
    v            a point's speed, |dp/dt| (central differences), m/s
    contact run  consecutive contact frames of one foot; its start is a landing, its end a lift-off
    key times    k0 = lead foot lands, k1 = the lift-off between (the trailing foot's toe-off in a
                 walk; the lead foot's own in a run, whose trailing foot is already airborne),
                 k2 = the other foot lands; fractional frames of the clip
    pelvis       the lowest common ancestor of the two ankles: the joint whose travel is the
                 character's (the root, or Bandai's Hips under a static joint_Root)
    heading      yaw of the pelvis facing, forward = (left hip - right hip) x up, in quat.yaw's
                 convention: 0 faces +Z, positive turns +Z toward +X, i.e. toward the character's
                 left; turn_rate > 0 turns left

Frames of looped clips (DeepMimic "wrap", one stride each) are cyclic: a cycle may run past the
last frame, into the next loop (Clip.sample carries the root on by the loop transform).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from game import paths as game_paths
from game.errors import ClipError, WipnavError
from game.motion import kinematics, quat
from game.motion.clip import Clip, end_site_positions
from game.motion.skeleton import Skeleton

log = logging.getLogger(__name__)

CODE_VERSION = 1        # bump when the detection or the cache layout changes
SIDES = ("left", "right")

# Length units a BVH may be in, metres per unit. "cmu" is the CMU database's ASF unit as the
# cgspeed BVH conversion keeps it: 1/0.45 inch (ASF "length 0.45"), 0.0254 / 0.45 m.
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048,
         "cmu": 0.0254 / 0.45}
# Adult hip-to-ankle length (the thigh plus the shank), metres: 0.75-1.0 m (a typical adult's
# is about 0.83 m, the DeepMimic humanoid's 0.83 m, Bandai's 0.80 m).
LEG_RANGE = (0.6, 1.15)
LEG_TYPICAL = 0.83


@dataclass(frozen=True)
class ContactParams:
    """Thresholds of the offline contact detector (metres, m/s, seconds).

    A foot is in contact while its heel or its toe is:
    heel:       the ankle is within heel_height of its planted level and slower than heel_speed.
                The speed limit is loose on purpose: from heel strike to foot flat the ankle
                rolls forward about the heel at 1-2.5 m/s (measured on the Bandai walks), while
                the swing foot passes low at 3-5 m/s.
    toe:        the toe within toe_height and slower than toe_speed: it ends the contact at
                toe-off, when the toe speeds up.
    percentile: the planted level of a point is this percentile of its height over the clip
    median_s:   width of the median filter on the contact labels
    min_gap_s:  shorter gaps inside a contact are closed (a swing is never this short; the
                DeepMimic loops jump a planted foot by a few cm at their seam)
    min_run_s:  shorter contacts (after closing gaps) are dropped
    max_step_s: a landing-to-landing step longer than this is not a step (the paper's
                walking-in-place gap T = 2.0 s)
    event_tol_s: events closer than this are simultaneous (k1 of a step whose lift-off falls
                just outside it, as when a jog has no flight and no double support)
    """

    heel_height: float = 0.02
    heel_speed: float = 2.5
    toe_height: float = 0.05
    toe_speed: float = 1.0
    percentile: float = 5.0
    median_s: float = 0.1
    min_gap_s: float = 0.15
    min_run_s: float = 0.08
    max_step_s: float = 2.0
    event_tol_s: float = 0.07


@dataclass(frozen=True)
class Feet:
    """The joints that make the feet. ankle/knee/hip: joint indices per side (left, right);
    toe: a toe joint index, or -1 - e for end site e hanging from the ankle, or None."""

    ankle: tuple[int, int]
    toe: tuple[int | None, int | None]
    knee: tuple[int, int]
    hip: tuple[int, int]
    pelvis: int

    def names(self, skeleton: Skeleton) -> dict[str, list[str]]:
        """{"left": [ankle, toe], ...}; an end-site toe is named "<ankle>/End Site"."""
        out = {}
        for k, side in enumerate(SIDES):
            ankle, toe = skeleton.names[self.ankle[k]], self.toe[k]
            out[side] = [ankle] + ([] if toe is None else
                                   [skeleton.names[toe] if toe >= 0 else f"{ankle}/End Site"])
        return out


@dataclass(eq=False)
class StepCycle:
    """One step cut from a clip, for motion blending (SPEC §3.5).

    file:        the file it came from (as given, or relative to the repository for the
                 default set)
    lead:        "left" (a left landing to the next right landing) or "right"
    start_frame, end_frame: round(k0), round(k2), frames of `clip`; for looped clips end_frame
                 (and, never negative, start_frame) may pass the last frame: frame f + P is
                 frame f of the next loop (P = clip.period)
    key_times:   (3,) fractional frames k0 < k1 < k2 (see the module glossary); they are the
                 knots of the time normalisation: generic time g in [0, 1] maps piecewise
                 linearly onto them, and the clip is sampled at the frame for g
    key_events:  what each key time is, e.g. ("left_landing", "right_liftoff", "right_landing")
    duration_s:  (k2 - k0) / fps
    speed_mps:   horizontal pelvis travel from k0 to k2 / duration_s
    turn_rate:   heading change per second, rad/s, + turns left (heading in quat.yaw's sign),
                 measured over the stride (two steps) around the cycle, so the pelvis's own
                 yaw swing cancels
    clip:        the whole clip in metres (its `loop` says whether frames wrap)
    unit, scale: the length unit detected (or "given") and the factor applied to the file
    pelvis:      joint index whose travel is the speed
    """

    file: str
    lead: str
    start_frame: int
    end_frame: int
    key_times: np.ndarray
    key_events: tuple[str, ...]
    duration_s: float
    speed_mps: float
    turn_rate: float
    clip: Clip = field(repr=False)
    unit: str = "m"
    scale: float = 1.0
    pelvis: int = 0

    @property
    def fps(self) -> float:
        return self.clip.fps

    def frames(self) -> np.ndarray:
        """The integer frames start_frame .. end_frame (inclusive)."""
        return np.arange(self.start_frame, self.end_frame + 1)

    def sample(self, frame: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local rotations (..., J, 4) and local positions (..., J, 3) at fractional clip frames
        (loop-aware; see Clip.sample)."""
        return self.clip.sample(frame)

    def rotations(self) -> np.ndarray:
        """(n, J, 4) local rotations over frames()."""
        return self.sample(self.frames())[0]

    def local_positions(self) -> np.ndarray:
        """(n, J, 3) local translations over frames() (root entry: root world position)."""
        return self.sample(self.frames())[1]

    def root_positions(self) -> np.ndarray:
        """(n, 3) the root's world positions over frames()."""
        return self.local_positions()[:, 0]

    def to_json(self) -> dict:
        """The `wipnav clips --json` record: the required keys first, then extras."""
        return {"file": self.file, "lead": self.lead, "start_frame": int(self.start_frame),
                "end_frame": int(self.end_frame), "duration_s": round(float(self.duration_s), 4),
                "speed_mps": round(float(self.speed_mps), 4), "turn_rate": round(float(self.turn_rate), 4),
                "key_times": [round(float(k), 3) for k in self.key_times],
                "key_events": list(self.key_events), "fps": round(self.fps, 4), "unit": self.unit}


@dataclass(eq=False)
class ClipAnalysis:
    """Everything the preprocessing found in one clip.

    clip:     the clip in metres
    feet:     the foot joints used
    contacts: (N, 2) bool, left/right contact per frame (N = period for loops, else F)
    ground:   estimated floor height (the lowest planted foot point), metres
    cycles:   the step cycles, in time order
    """

    clip: Clip
    file: str
    unit: str
    scale: float
    feet: Feet
    contacts: np.ndarray
    ground: float
    cycles: list[StepCycle]


# -- finding the feet ------------------------------------------------------------------------

_HELPER = {"rigmesh", "helper", "twist", "roll", "end", "nub", "ik", "target", "dummy", "null"}
_ANKLE = {"foot", "ankle"}
_TOE = {"toe", "toes", "toebase", "ball", "toesend"}


def _tokens(name: str) -> list[str]:
    """'Character1_LeftToeBase' -> ['character1', 'left', 'toe', 'base']; 'lfoot' -> ['l', 'foot']."""
    name = name.split(":")[-1]
    words = re.sub(r"([a-z0-9])([A-Z])", r"\1 \2", name)
    out = []
    for w in re.split(r"[^A-Za-z0-9]+", words):
        w = w.lower()
        if not w:
            continue
        m = re.fullmatch(r"([lr])(foot|ankle|toes?|toebase|hip|femur|tibia|upleg|leg)", w)
        out += [m.group(1), m.group(2)] if m else [w]
    return out


def _side(tokens: list[str]) -> str | None:
    if "left" in tokens or "l" in tokens:
        return "left"
    if "right" in tokens or "r" in tokens:
        return "right"
    return None


def find_feet(skeleton: Skeleton, names: dict[str, str | list[str]] | None = None,
              source: str = "<skeleton>") -> Feet:
    """The ankles (and toes) by name, or by an explicit override.

    names: optional {"left": ankle or [ankle, toe], "right": ...} joint names. Without it, an
    ankle is the shallowest joint named like a foot/ankle on that side (left/l/L_/_L/Left.. and
    foot/ankle tokens: LeftFoot, lfoot, Foot_L, left_ankle, Character1_LeftFoot) with two
    ancestors, skipping helper joints (…_RIGMESH, twist, roll, end); a toe is a descendant named
    toe/toes/ToeBase, else the ankle's end site. Raises ClipError(source, ...) naming the joints
    if an ankle is not found or has fewer than two ancestors (a knee and a hip).
    """
    depth = np.zeros(len(skeleton), dtype=int)
    for i in range(1, len(skeleton)):
        depth[i] = depth[skeleton.parents[i]] + 1
    kids = kinematics.children(skeleton.parents)
    ankles, toes = [], []
    for side in SIDES:
        given = None if names is None else names.get(side)
        if given is not None:
            given = [given] if isinstance(given, str) else list(given)
            try:
                ankle = skeleton.index(given[0])
                toe = skeleton.index(given[1]) if len(given) > 1 else None
            except ValueError as e:
                raise ClipError(source, str(e)) from None
            if depth[ankle] < 2:
                raise ClipError(source, f"{side} ankle {given[0]!r} needs a knee and a hip above it")
        else:
            cand = []
            for i, n in enumerate(skeleton.names):
                t = _tokens(n)
                if _side(t) == side and _ANKLE & set(t) and not _HELPER & set(t) and not _TOE & set(t) \
                        and depth[i] >= 2:
                    cand.append(i)
            if not cand:
                raise ClipError(source, f"no {side} foot/ankle joint among: {', '.join(skeleton.names)}"
                                " (name the ankles with --feet)")
            ankle = min(cand, key=lambda i: (depth[i], i))
            toe = None
        if toe is None:
            stack = list(kids[ankle])
            while stack and toe is None:
                i = stack.pop(0)
                t = _tokens(skeleton.names[i])
                if _TOE & set(t) and not _HELPER & set(t):
                    toe = i
                stack += kids[i]
            if toe is None:
                ends = np.flatnonzero(skeleton.end_parents == ankle)
                if len(ends):
                    far = int(ends[np.argmax(np.linalg.norm(skeleton.end_offsets[ends], axis=1))])
                    toe = -1 - far
        ankles.append(ankle)
        toes.append(toe)
    knee = (int(skeleton.parents[ankles[0]]), int(skeleton.parents[ankles[1]]))
    hip = (int(skeleton.parents[knee[0]]), int(skeleton.parents[knee[1]]))
    return Feet((ankles[0], ankles[1]), (toes[0], toes[1]), knee, hip,
                _common_ancestor(skeleton.parents, ankles[0], ankles[1]))


def _common_ancestor(parents: np.ndarray, a: int, b: int) -> int:
    up = set()
    while a >= 0:
        up.add(a)
        a = int(parents[a])
    while b not in up:
        b = int(parents[b])
    return b


# -- units -------------------------------------------------------------------------------------

def leg_length(clip: Clip, feet: Feet) -> float:
    """Mean hip-to-ankle length (thigh + shank) of the two legs, in the clip's units."""
    pos = clip.positions
    lengths = [np.median(np.linalg.norm(pos[:, feet.ankle[k]], axis=-1))
               + np.median(np.linalg.norm(pos[:, feet.knee[k]], axis=-1)) for k in range(2)]
    return float(np.mean(lengths))


def detect_unit(leg: float, source: str = "<skeleton>") -> tuple[str, float]:
    """(unit name, metres per unit) that makes a hip-to-ankle length `leg` an adult's.

    Of the units in UNITS whose result lies in LEG_RANGE, the one closest to LEG_TYPICAL (in
    ratio); if none does, ("other", LEG_TYPICAL / leg), which assumes an adult-sized skeleton.
    """
    if not (np.isfinite(leg) and leg > 0):
        raise ClipError(source, f"cannot detect units: leg length {leg} (give --scale)")
    fits = [(abs(np.log(leg * s / LEG_TYPICAL)), name, s) for name, s in UNITS.items()
            if LEG_RANGE[0] <= leg * s <= LEG_RANGE[1]]
    if fits:
        _, name, s = min(fits)
        return name, s
    return "other", LEG_TYPICAL / leg


# -- contacts ----------------------------------------------------------------------------------

def _foot_points(g_rot: np.ndarray, g_pos: np.ndarray, skeleton: Skeleton, feet: Feet) -> np.ndarray:
    """(..., 2, 2, 3): per side the ankle and the toe (the ankle again when there is no toe)."""
    ends = end_site_positions(g_rot, g_pos, skeleton) if len(skeleton.end_parents) else None
    pts = []
    for k in range(2):
        a = g_pos[..., feet.ankle[k], :]
        t = feet.toe[k]
        if t is None:
            toe = a
        elif t >= 0:
            toe = g_pos[..., t, :]
        else:
            assert ends is not None
            toe = ends[..., -1 - t, :]
        pts.append(np.stack([a, toe], axis=-2))
    return np.stack(pts, axis=-3)


def _world(clip: Clip, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rot, pos = clip.sample(frames)
    return kinematics.forward(rot, pos, clip.skeleton.parents, clip.skeleton.levels)


def _odd(n: float) -> int:
    n = max(int(round(n)), 1)
    return n if n % 2 else n + 1


def _runs(mask: np.ndarray, cyclic: bool) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends (exclusive) of True runs; for cyclic masks a run may wrap (end > N)."""
    m = mask.astype(np.int8)
    if cyclic:
        if m.all():
            return np.zeros(0, int), np.zeros(0, int)
        shift = int(np.flatnonzero(m == 0)[0])         # start the scan at a False frame
        s, e = _runs(np.roll(m, -shift).astype(bool), cyclic=False)
        return s + shift, e + shift
    d = np.diff(np.concatenate([[0], m, [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _set_runs(mask: np.ndarray, starts: np.ndarray, ends: np.ndarray, value: bool) -> np.ndarray:
    out = mask.copy()
    n = len(mask)
    for s, e in zip(starts, ends, strict=True):
        out[np.arange(s, e) % n] = value
    return out


def clean_contacts(raw: np.ndarray, fps: float, params: ContactParams, cyclic: bool) -> np.ndarray:
    """Median filter, then close gaps shorter than min_gap_s, then drop runs shorter than
    min_run_s; per foot, (N, 2) bool in and out."""
    # (imported here: scipy.ndimage takes 0.1-0.3 s to import, and a warm start reads the clips'
    # contacts from the cache)
    from scipy import ndimage

    out = np.empty_like(raw)
    mode = "wrap" if cyclic else "nearest"
    for k in range(raw.shape[1]):                  # two feet
        m = ndimage.median_filter(raw[:, k].astype(np.uint8), size=_odd(params.median_s * fps), mode=mode) > 0
        s, e = _runs(~m, cyclic)
        short = (e - s) < params.min_gap_s * fps
        if not cyclic:                             # a gap at a clip end is not a gap
            short &= (s > 0) & (e < len(m))
        m = _set_runs(m, s[short], e[short], True)
        s, e = _runs(m, cyclic)
        m = _set_runs(m, s[(e - s) < params.min_run_s * fps], e[(e - s) < params.min_run_s * fps], False)
        out[:, k] = m
    return out


def detect_contacts(clip: Clip, feet: Feet, params: ContactParams = ContactParams()
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Foot contacts of a clip in metres: (contacts (N, 2) bool, score (N, 2), ground).

    A foot point is in contact when h and v are under its limits (ContactParams: heel limits for
    the ankle, toe limits for the toe); a foot when either of its points is; then
    `clean_contacts`. score = min over the foot's points of max(h / h_limit, v / v_limit), < 1 in
    contact before filtering (used to place events between frames). N = clip.period for looped
    clips (frames taken cyclically), else clip.num_frames.
    """
    n = clip.period if clip.loop else clip.num_frames
    frames = np.arange(-1, n + 1, dtype=float)
    if not clip.loop:
        frames = np.clip(frames, 0, n - 1)
    pts = _foot_points(*_world(clip, frames), clip.skeleton, feet)      # (n+2, 2, 2, 3)
    y = pts[1:-1, ..., 1]
    level = np.percentile(y, params.percentile, axis=0)                 # (2, 2) planted heights
    h = y - level
    span = (frames[2:] - frames[:-2])[:, None, None]                    # central differences
    v = np.linalg.norm(pts[2:] - pts[:-2], axis=-1) * clip.fps / np.where(span > 0, span, np.inf)
    limit_h = np.array([params.heel_height, params.toe_height])        # per point: ankle, toe
    limit_v = np.array([params.heel_speed, params.toe_speed])
    score = np.min(np.maximum(h / limit_h, v / limit_v), axis=-1)      # (n, 2)
    contacts = clean_contacts(score < 1.0, clip.fps, params, cyclic=clip.loop)
    return contacts, score, float(level.min())


def _event_time(score: np.ndarray, before: int, after: int, n: int) -> float:
    """Fractional frame between frames `before` and `after` = before + 1 where the score crosses 1
    (linear interpolation), else the midpoint."""
    a, b = score[before % n], score[after % n]
    if (a - 1.0) * (b - 1.0) < 0:
        return before + float((a - 1.0) / (a - b))
    return before + 0.5


def contact_events(contacts: np.ndarray, score: np.ndarray, cyclic: bool
                   ) -> dict[tuple[str, str], np.ndarray]:
    """Landing and lift-off times (fractional frames) per foot: {(side, "landing"|"liftoff"): times}.

    Non-cyclic clips: a contact run that starts at frame 0 has no observed landing, one that
    reaches the last frame no observed lift-off. Cyclic clips: times in [0, N).
    """
    n = len(contacts)
    out = {}
    for k, side in enumerate(SIDES):
        s, e = _runs(contacts[:, k], cyclic)
        if not cyclic:
            s, e = s[s > 0], e[e < n]
        land = np.array([_event_time(score[:, k], i - 1, i, n) for i in s])
        lift = np.array([_event_time(score[:, k], i - 1, i, n) for i in e])
        out[(side, "landing")] = land % n if cyclic else land
        out[(side, "liftoff")] = lift % n if cyclic else lift
    return out


# -- cycles ------------------------------------------------------------------------------------

def cut_cycles(events: dict[tuple[str, str], np.ndarray], n: int, fps: float, cyclic: bool,
               params: ContactParams = ContactParams()) -> list[tuple[str, np.ndarray, tuple[str, ...]]]:
    """Single steps from contact events: [(lead, key_times (3,), key_events)], in time order.

    A lead-foot landing k0, the other foot's next landing k2 (with no second lead landing
    before it, and k2 - k0 <= max_step_s), and k1 the lift-off between: the other foot's if it
    lifts in (k0, k2), else the lead foot's. Cyclic: events repeat every n frames and every
    landing in [0, n) starts one cycle.
    """
    def times(side: str, kind: str) -> np.ndarray:
        t = np.sort(events[(side, kind)])
        return np.concatenate([t - n, t, t + n]) if cyclic else t

    out: list[tuple[str, np.ndarray, tuple[str, ...]]] = []
    for lead, other in (("left", "right"), ("right", "left")):
        lead_land, other_land = times(lead, "landing"), times(other, "landing")
        other_lift, lead_lift = times(other, "liftoff"), times(lead, "liftoff")
        for k0 in lead_land:
            if cyclic and not 0 <= k0 < n:
                continue
            nxt = other_land[other_land > k0]
            if not len(nxt):
                continue
            k2 = nxt[0]
            if np.any((lead_land > k0) & (lead_land < k2)) or (k2 - k0) / fps > params.max_step_s:
                continue
            k1, kind = _lift_between(k0, k2, other_lift, lead_lift, params.event_tol_s * fps)
            if k1 is None:
                continue
            lifted = other if kind == "other" else lead
            out.append((lead, np.array([k0, k1, k2]),
                        (f"{lead}_landing", f"{lifted}_liftoff", f"{other}_landing")))
    out.sort(key=lambda c: c[1][0])
    return out


def _lift_between(k0: float, k2: float, other_lift: np.ndarray, lead_lift: np.ndarray,
                  tol: float) -> tuple[float | None, str]:
    """k1 of a step k0..k2: the other foot's last lift-off inside (walks), else the lead foot's
    first (runs). Where a walk turns into a run the two feet swap within the detector's
    precision: a lift-off up to `tol` frames outside the step is taken as simultaneous with its
    end and clamped just inside (2% of the step)."""
    inside = other_lift[(other_lift > k0) & (other_lift < k2)]
    if len(inside):
        return float(inside[-1]), "other"
    inside = lead_lift[(lead_lift > k0) & (lead_lift < k2)]
    if len(inside):
        return float(inside[0]), "lead"
    eps = 0.02 * (k2 - k0)
    near = other_lift[(other_lift <= k0) & (other_lift > k0 - tol)]
    if len(near):
        return k0 + eps, "other"
    near = lead_lift[(lead_lift >= k2) & (lead_lift < k2 + tol)]
    if len(near):
        return k2 - eps, "lead"
    return None, ""


def _heading(g_pos: np.ndarray, feet: Feet) -> np.ndarray:
    """Yaw of the hip line's forward direction, (..., J, 3) -> (...,), quat.yaw's convention."""
    across = g_pos[..., feet.hip[0], :] - g_pos[..., feet.hip[1], :]     # left hip - right hip
    fwd = quat.cross(across, np.array([0.0, 1.0, 0.0]))
    return np.arctan2(fwd[..., 0], fwd[..., 2])


def measure_cycles(clip: Clip, feet: Feet, steps: list[tuple[str, np.ndarray, tuple[str, ...]]],
                   file: str, unit: str, scale: float) -> list[StepCycle]:
    """Duration, speed and turn rate of each step (clip in metres).

    speed = |horizontal pelvis travel from k0 to k2| / (k2 - k0) * fps.
    turn rate = heading change over the stride around the step / its time, the stride being
    from k0 to the lead foot's next landing (the next step's k2) if there is one, else from
    the previous step's k0 to this k2, else the step itself.
    """
    if not steps:
        return []
    k = np.array([s[1] for s in steps])                           # (C, 3)
    lead = [s[0] for s in steps]
    stride = np.stack([k[:, 0], k[:, 2]], axis=1)
    for i in range(len(steps)):                       # a few dozen steps per clip: not per tick
        if clip.loop:                                 # a loop is a whole number of strides
            stride[i] = (k[i, 0], k[i, 0] + clip.period)
            continue
        nxt = [j for j in range(len(steps)) if lead[j] != lead[i] and abs(k[j, 0] - k[i, 2]) < 1e-6]
        prv = [j for j in range(len(steps)) if lead[j] != lead[i] and abs(k[j, 2] - k[i, 0]) < 1e-6]
        if nxt:
            stride[i] = (k[i, 0], k[nxt[0], 2])
        elif prv:
            stride[i] = (k[prv[0], 0], k[i, 2])
    times = np.concatenate([k[:, 0], k[:, 2], stride[:, 0], stride[:, 1]])
    g = _world(clip, times)[1]
    c = len(steps)
    pel = g[:, feet.pelvis]
    travel = pel[c:2 * c] - pel[:c]
    dur = (k[:, 2] - k[:, 0]) / clip.fps
    speed = np.linalg.norm(travel[:, [0, 2]], axis=1) / dur
    head = _heading(g, feet)
    dh = (head[3 * c:] - head[2 * c:3 * c] + np.pi) % (2 * np.pi) - np.pi
    if clip.loop:                       # frame f + P is frame f turned by the loop's yaw (may pass pi)
        dh = np.full(c, clip.loop_transform.yaw)
    turn = dh / ((stride[:, 1] - stride[:, 0]) / clip.fps)
    out = []
    for i, (ld, keys, names) in enumerate(steps):
        out.append(StepCycle(file, ld, int(round(keys[0])), int(round(keys[2])), keys, names,
                             float(dur[i]), float(speed[i]), float(turn[i]), clip, unit, scale, feet.pelvis))
    return out


def analyse_clip(clip: Clip, file: str = "", scale: str | float = "auto",
                 feet: dict[str, str | list[str]] | None = None,
                 params: ContactParams = ContactParams()) -> ClipAnalysis:
    """Units, contacts and step cycles of one clip (pure: no file or cache access).

    scale: "auto" (from the leg length, `detect_unit`) or metres per file unit.
    """
    source = file or clip.source or clip.name
    found = find_feet(clip.skeleton, feet, source)
    if scale == "auto":
        unit, s = detect_unit(leg_length(clip, found), source)
    else:
        unit, s = "given", float(scale)
        if not (np.isfinite(s) and s > 0):
            raise ClipError(source, f"scale must be positive, not {scale!r}")
    m = clip.scaled(s)
    contacts, score, ground = detect_contacts(m, found, params)
    events = contact_events(contacts, score, m.loop)
    steps = cut_cycles(events, len(contacts), m.fps, m.loop, params)
    cycles = measure_cycles(m, found, steps, file or clip.source, unit, s)
    return ClipAnalysis(m, file or clip.source, unit, s, found, contacts, ground, cycles)


def clip_foot_sliding(analysis: ClipAnalysis) -> float:
    """SPEC §4 (b) of a clip played as captured (one loop of a looped clip, at its own rate),
    re-grounded as the splice plays it (blend.ground_offset: the median of its ankles' planted
    levels on the floor): metrics.foot_sliding of its ankles' sole points, m/s. The floor a splice
    of its steps is held to."""
    from game.motion import blend, kinematics, metrics

    clip = analysis.clip
    # a loop's first frame comes after its last (the root moved on by a loop): with it, every
    # frame of the loop has its speed (the first's backward difference needs the frame before)
    n = clip.period + 1 if clip.loop else clip.num_frames
    rot, pos = clip.sample(np.arange(n, dtype=float))
    _, g_pos = kinematics.forward(rot, pos, clip.skeleton.parents, clip.skeleton.levels)
    feet = tuple(analysis.feet.ankle)
    level = float(np.median(blend.ankle_level(g_pos, feet)))
    return metrics.foot_sliding(metrics.sole_points(g_pos[:, list(feet)], np.full(2, level)), 1.0 / clip.fps)


# -- files, cache ------------------------------------------------------------------------------

def _manifest_loop(path: Path) -> bool:
    """Whether a clips.json beside a BVH file marks it as a closed loop (the shipped set)."""
    for d in (path.parent, path.parent.parent):
        manifest = d / "clips.json"
        if manifest.is_file():
            try:
                doc = json.loads(manifest.read_text(encoding="utf-8"))
                rel = path.resolve().relative_to(d.resolve()).as_posix()
                return any(c.get("file") == rel and c.get("loop") for c in doc.get("clips", []))
            except (ValueError, OSError, AttributeError):
                return False
    return False


def _sniff(path: Path) -> str:
    """'bvh' or 'deepmimic' from the content's first characters, else from the extension."""
    with open(path, "rb") as f:
        head = f.read(256).lstrip(b"\xef\xbb\xbf \t\r\n")
    if head[:9].upper() == b"HIERARCHY":
        return "bvh"
    if head[:1] == b"{":
        return "deepmimic"
    if path.suffix.lower() == ".bvh":
        return "bvh"
    raise ClipError(str(path), "not a BVH or DeepMimic JSON motion (unknown content)")


def is_motion_file(path: str | Path) -> bool:
    """Whether a file looks like a motion `load_motion` reads: a BVH, or JSON with DeepMimic's
    "Frames" near its start (a folder's clips.json or LICENSE.txt beside the clips is not one)."""
    try:
        kind = _sniff(Path(path))
        if kind == "bvh":
            return True
        with open(path, "rb") as f:
            return b'"Frames"' in f.read(4096)
    except (ClipError, OSError):
        return False


def load_motion(path: str | Path, loop: bool | None = None) -> Clip:
    """A BVH or DeepMimic JSON motion, in file units.

    loop: None takes it from the file (DeepMimic's "Loop": "wrap"; for a BVH, a clips.json
    beside it or one folder up listing it with "loop": true, as assets/motions/clips.json does);
    True/False overrides.
    """
    from game.motion.bvh import load_bvh
    from game.motion.deepmimic import load_deepmimic

    path = Path(path)
    if _sniff(path) == "bvh":
        clip = load_bvh(path)
        looped = _manifest_loop(path) if loop is None else loop
    else:
        clip = load_deepmimic(path)
        looped = clip.loop if loop is None else loop
    clip.loop = bool(looped) and clip.num_frames >= 2
    return clip


def _cache_key(path: Path, scale, feet, params: ContactParams, loop: bool | None) -> str:
    h = hashlib.sha256(path.read_bytes())
    extra = []
    if _sniff(path) == "deepmimic":
        from game.motion.deepmimic import find_character

        char = find_character(path)
        if char is not None:
            extra.append(hashlib.sha256(char.read_bytes()).hexdigest())
    else:
        extra.append(str(_manifest_loop(path)))
    h.update(json.dumps({"v": CODE_VERSION, "scale": scale, "feet": feet, "params": asdict(params),
                         "loop": loop, "extra": extra}, sort_keys=True).encode())
    return h.hexdigest()[:40]


def _save_cache(file: Path, a: ClipAnalysis) -> None:
    c, sk = a.clip, a.clip.skeleton
    meta = {"file": a.file, "unit": a.unit, "scale": a.scale, "ground": a.ground, "fps": c.fps,
            "name": c.name, "source": c.source, "loop": c.loop, "names": list(sk.names),
            "channels": None if c.channels is None else [list(x) for x in c.channels],
            "feet": asdict(a.feet),
            "cycles": [{"lead": s.lead, "key_times": s.key_times.tolist(), "key_events": list(s.key_events),
                        "start": s.start_frame, "end": s.end_frame, "duration": s.duration_s,
                        "speed": s.speed_mps, "turn": s.turn_rate} for s in a.cycles]}
    tmp = file.with_name(f"{file.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, rotations=c.rotations, positions=c.positions, parents=sk.parents, offsets=sk.offsets,
                 end_parents=sk.end_parents, end_offsets=sk.end_offsets, contacts=a.contacts,
                 meta=np.array(json.dumps(meta)))
    os.replace(tmp, file)


def _load_cache(file: Path) -> ClipAnalysis:
    with np.load(file, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        sk = Skeleton(tuple(meta["names"]), z["parents"], z["offsets"], z["end_parents"], z["end_offsets"])
        channels = None if meta["channels"] is None else tuple(tuple(x) for x in meta["channels"])
        clip = Clip(sk, z["rotations"], z["positions"], meta["fps"], meta["name"], meta["source"],
                    channels, bool(meta["loop"]))
        contacts = np.array(z["contacts"], dtype=bool)
    f = meta["feet"]
    feet = Feet(tuple(f["ankle"]), tuple(f["toe"]), tuple(f["knee"]), tuple(f["hip"]), int(f["pelvis"]))
    cycles = [StepCycle(meta["file"], s["lead"], int(s["start"]), int(s["end"]), np.array(s["key_times"]),
                        tuple(s["key_events"]), float(s["duration"]), float(s["speed"]), float(s["turn"]),
                        clip, meta["unit"], float(meta["scale"]), feet.pelvis) for s in meta["cycles"]]
    return ClipAnalysis(clip, meta["file"], meta["unit"], float(meta["scale"]), feet, contacts,
                        float(meta["ground"]), cycles)


def analyse_file(path: str | Path, scale: str | float = "auto", feet: dict | None = None,
                 params: ContactParams = ContactParams(), cache: bool = True,
                 display: str | None = None, loop: bool | None = None) -> ClipAnalysis:
    """analyse_clip of a BVH or DeepMimic file (`load_motion`), cached in paths.cache_dir() under
    a key of the file's content hash, the parameters and CODE_VERSION; an unreadable cache entry
    is ignored and rebuilt. display: the file name to report (default: the path as given)."""
    path = Path(path)
    display = display or str(path)
    entry = None
    if cache:
        entry = game_paths.cache_dir() / f"cycles-{_cache_key(path, scale, feet, params, loop)}.npz"
        if entry.is_file():
            try:
                a = _load_cache(entry)
                a.file = display
                for c in a.cycles:
                    c.file = display
                return a
            except (OSError, ValueError, KeyError, TypeError, IndexError, EOFError, zipfile.BadZipFile,
                    WipnavError) as e:
                log.info("ignoring unreadable cache entry %s (%s)", entry, e)
    a = analyse_clip(load_motion(path, loop), display, scale, feet, params)
    if entry is not None:
        try:
            _save_cache(entry, a)
        except OSError as e:
            log.info("could not write cache entry %s (%s)", entry, e)
    return a


def _display(path: Path) -> str:
    try:
        return path.resolve().relative_to(game_paths.ROOT).as_posix()
    except ValueError:
        return str(path)


def analyse_set(paths: list[str | Path] | None = None, scale: str | float = "auto",
                feet: dict | None = None, params: ContactParams = ContactParams(),
                cache: bool = True, loop: bool | None = None) -> list[ClipAnalysis]:
    """`analyse_file` of each given file, or of the default clip set (reported relative to the
    repository, e.g. assets/motions/humanoid3d_walk.bvh)."""
    from game.motion.clip import default_clip_paths

    files = [Path(p) for p in paths] if paths else default_clip_paths()
    return [analyse_file(p, scale, feet, params, cache, display=str(p) if paths else _display(p), loop=loop)
            for p in files]


def load_clip_set(paths: list[str | Path] | None = None, scale: str | float = "auto",
                  feet: dict | None = None, params: ContactParams = ContactParams(),
                  cache: bool = True, loop: bool | None = None) -> list[StepCycle]:
    """The step cycles of the default clip set (no paths) or of the given BVH / DeepMimic JSON
    files (told apart by content, then extension), in file order then time order."""
    return [c for a in analyse_set(paths, scale, feet, params, cache, loop) for c in a.cycles]
