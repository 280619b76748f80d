"""How noisy a skeleton stream is, measured the same way on real Kinect recordings and on the
virtual performer (the figures `noise.py`'s presets are fitted to; docs/sensor.md, "Noise").

Glossary:
    group       joints measured together: feet (the ankles, as the importers map them), knees,
                hips, trunk (torso, neck, head, shoulders), hands (the wrists)
    span        a joint's 10th-to-90th percentile span of position over the second around a frame
                (3-D, metres): how much it moves then
    standing    frames whose legs are still (no knee or foot spans more than STILL_M); a group's
                standing frames are also frames its own joints are still (a waving hand is not
                sensor jitter)
    stepping    frames whose legs step (a knee or foot spans more than STEPPING_M), in recordings
                of stepping in place
    jitter      the second difference |p(t+1) - 2 p(t) + p(t-1)| of a joint's position, mm: how much
                its frame-to-frame step changes from one frame to the next. Zero for any motion at
                a constant velocity, so what a moving body adds is only its accelerations (a
                landing foot's, a swinging hand's), and on a still joint it is the sensor's alone
    jumps       standing frames per joint-minute whose jitter exceeds JUMP_M (a tracker's outlier)
    dropouts    frames per minute that did not arrive (a timestamp gap of more than 1.5 frames,
                counted in frames), were invalid, or had no tracked user
    swaps       times per minute of standing or stepping that the left foot is seen right of the
                right one (the tracker exchanged the feet: a user standing or stepping in place
                facing the sensor never crosses them)
    speed       frame-to-frame displacement / dt of a standing joint, m/s (the figure a standing
                avatar's feet inherit)

Everything is vectorised per recording; `statistics` pools frames over recordings (a long
recording counts more than a short one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from game.sensor.frame import INDEX

if TYPE_CHECKING:
    from collections.abc import Iterable

    from game.sensor.frame import FrameSequence

GROUPS: dict[str, tuple[str, ...]] = {
    "feet": ("left_foot", "right_foot"),
    "knees": ("left_knee", "right_knee"),
    "hips": ("left_hip", "right_hip"),
    "trunk": ("torso", "neck", "head", "left_shoulder", "right_shoulder"),
    "hands": ("left_hand", "right_hand"),
}
GROUP_INDEX = {g: np.array([INDEX[j] for j in js]) for g, js in GROUPS.items()}
PHASES = ("standing", "stepping")
LEGS = np.array([INDEX[j] for j in ("left_knee", "right_knee", "left_foot", "right_foot")])

WINDOW_S = 1.0            # s around a frame over which a joint's span is taken
STILL_M = 0.03            # m: a joint spanning less is still
STEPPING_M = 0.08         # m: legs with a knee or foot spanning more are stepping
JUMP_M = 0.05             # m: a standing joint's jitter over this is a jump
PERCENTILES = (50.0, 90.0)


def _filled(positions: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(F, J, 3) with the frames not `ok` (and NaN joints) replaced by the last good value before
    them (the first good one at the start), so window filters see no NaN."""
    p = np.array(positions, dtype=float)
    good = ok[:, None] & np.isfinite(p).all(axis=-1)
    f = len(p)
    idx = np.where(good, np.arange(f)[:, None], -1)
    idx = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(good, axis=0)                     # the first good frame of each joint
    idx = np.where(idx < 0, first[None, :], idx)
    out = p[idx, np.arange(p.shape[1])[None, :]]
    return np.where(good.any(axis=0)[None, :, None], out, 0.0)


def span(positions: np.ndarray, fps: float, ok: np.ndarray | None = None) -> np.ndarray:
    """(F, J) each joint's 10th-to-90th percentile span of position over the WINDOW_S around each
    frame (the norm of the per-axis spans, m)."""
    from scipy import ndimage          # (here: its import takes 0.1-0.3 s, and the performer's start needs none)

    ok = np.ones(len(positions), dtype=bool) if ok is None else np.asarray(ok, dtype=bool)
    p = _filled(positions, ok)
    size = (max(3, int(round(WINDOW_S * fps)) | 1), 1, 1)
    hi = ndimage.percentile_filter(p, 90, size=size, mode="nearest")
    lo = ndimage.percentile_filter(p, 10, size=size, mode="nearest")
    return np.linalg.norm(hi - lo, axis=-1)


def jitter(positions: np.ndarray) -> np.ndarray:
    """(F, J) the second difference |p(t+1) - 2 p(t) + p(t-1)| (m); NaN at both ends."""
    p = np.asarray(positions, dtype=float)
    out = np.full(p.shape[:2], np.nan)
    out[1:-1] = np.linalg.norm(p[2:] - 2.0 * p[1:-1] + p[:-2], axis=-1)
    return out


def fps_of(seq: FrameSequence) -> float:
    """The recording's frame rate from its median frame interval (the nominal one if none)."""
    dt = np.diff(seq.timestamps)
    dt = dt[np.isfinite(dt) & (dt > 0)]
    return 1.0 / float(np.median(dt)) if len(dt) else float(seq.meta.get("nominal_fps") or 30.0)


def dropped_frames(seq: FrameSequence) -> int:
    """Frames that did not arrive or arrived unusable: each timestamp gap of more than 1.5 frames
    counts the frames it skipped; invalid frames and frames without a tracked user count one."""
    t = seq.timestamps
    dt = np.diff(t)
    ok = np.isfinite(dt) & (dt > 0)
    step = float(np.median(dt[ok])) if ok.any() else 1.0 / 30.0
    gaps = np.where(ok & (dt > 1.5 * step), np.round(dt / step) - 1.0, 0.0)
    return int(np.sum(gaps)) + int(np.sum(~np.asarray(seq.valid, dtype=bool) | ~np.asarray(seq.tracked, dtype=bool)))


@dataclass
class Samples:
    """What `collect` gathers from recordings, pooled: per (phase, group) the jitter values (m), the
    joint-minutes of each phase and group, the standing joints' speeds (m/s), and the frames and
    minutes seen and dropped."""

    jitter: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)
    speed: dict[str, list[np.ndarray]] = field(default_factory=dict)
    joint_minutes: dict[tuple[str, str], float] = field(default_factory=dict)
    jumps: dict[str, int] = field(default_factory=dict)
    swaps: int = 0
    swap_minutes: float = 0.0
    minutes: float = 0.0
    dropped: int = 0
    frames: int = 0


def collect(seq: FrameSequence, stepping_in_place: bool, into: Samples | None = None) -> Samples:
    """Add one recording's samples. `stepping_in_place`: whether its stepping frames count (a
    recording of walking or running in place; a kick or a lunge moves the legs too)."""
    out = Samples() if into is None else into
    fps = fps_of(seq)
    ok = np.asarray(seq.valid, dtype=bool) & np.asarray(seq.tracked, dtype=bool)
    ok &= np.isfinite(seq.positions).all(axis=(1, 2))
    out.frames += len(seq)
    out.dropped += dropped_frames(seq)
    out.minutes += (len(seq) + 0.0) / fps / 60.0
    if len(seq) < 3:
        return out
    s = span(seq.positions, fps, ok)
    j = jitter(seq.positions)
    # a frame's jitter needs it and both neighbours
    both = ok.copy()
    both[1:-1] &= ok[:-2] & ok[2:]
    both[[0, -1]] = False
    legs = s[:, LEGS].max(axis=1)
    standing = both & (legs < STILL_M)
    stepping = both & (legs > STEPPING_M) & bool(stepping_in_place)
    upright = standing | stepping
    crossed = np.concatenate([[False], upright & (seq.positions[:, INDEX["left_foot"], 0]
                                                  > seq.positions[:, INDEX["right_foot"], 0])])
    out.swaps += int(np.sum(crossed[1:] & ~crossed[:-1]))
    out.swap_minutes += upright.sum() / fps / 60.0
    d1 = np.full(j.shape, np.nan)
    d1[1:] = np.linalg.norm(np.diff(np.asarray(seq.positions, dtype=float), axis=0), axis=-1) * fps
    for g, idx in GROUP_INDEX.items():
        still = standing & (s[:, idx].max(axis=1) < STILL_M)
        for phase, m in (("standing", still), ("stepping", stepping)):
            vals = j[m][:, idx].ravel()
            out.jitter.setdefault((phase, g), []).append(vals)
            out.joint_minutes[(phase, g)] = out.joint_minutes.get((phase, g), 0.0) + m.sum() * len(idx) / fps / 60.0
            if phase == "standing":
                out.jumps[g] = out.jumps.get(g, 0) + int(np.sum(vals > JUMP_M))
                out.speed.setdefault(g, []).append(d1[m][:, idx].ravel())
    return out


@dataclass(frozen=True)
class Statistics:
    """The figures of a set of recordings (docs/sensor.md, "Noise").

    jitter:   (phase, group) -> (median, 90th percentile) of the jitter, mm
    jumps:    group -> standing frames per joint-minute with jitter over JUMP_M
    dropouts: frames per minute that did not arrive, were invalid or had no tracked user
    swaps:    feet seen exchanged, times per minute of standing or stepping
    speed:    group -> (median, 90th percentile) of a standing joint's frame-to-frame speed, m/s
    minutes:  (phase, group) -> joint-minutes measured
    """

    jitter: dict[tuple[str, str], tuple[float, float]]
    jumps: dict[str, float]
    dropouts: float
    swaps: float
    speed: dict[str, tuple[float, float]]
    minutes: dict[tuple[str, str], float]
    recorded_minutes: float

    def to_json(self) -> dict:
        """A plain dict: jitter and speed as {phase: {group: [median, p90]}} (mm; m/s)."""
        return {
            "jitter_mm": {p: {g: [round(v, 3) for v in self.jitter[(p, g)]] for g in GROUPS} for p in PHASES},
            "jumps_per_joint_minute": {g: round(v, 3) for g, v in self.jumps.items()},
            "dropouts_per_minute": round(self.dropouts, 3),
            "swaps_per_minute": round(self.swaps, 3),
            "standing_speed_mps": {g: [round(v, 4) for v in self.speed[g]] for g in GROUPS},
            "joint_minutes": {p: {g: round(self.minutes[(p, g)], 2) for g in GROUPS} for p in PHASES},
            "recorded_minutes": round(self.recorded_minutes, 2),
        }


def summarise(samples: Samples) -> Statistics:
    """The Statistics of collected samples (NaN where a phase and group has none)."""
    def pct(chunks: list[np.ndarray], scale: float) -> tuple[float, float]:
        v = np.concatenate(chunks) if chunks else np.zeros(0)
        v = v[np.isfinite(v)]
        if not len(v):
            return (float("nan"), float("nan"))
        a, b = np.percentile(v, PERCENTILES)
        return (float(a) * scale, float(b) * scale)

    jit = {(p, g): pct(samples.jitter.get((p, g), []), 1000.0) for p in PHASES for g in GROUPS}
    minutes = {(p, g): float(samples.joint_minutes.get((p, g), 0.0)) for p in PHASES for g in GROUPS}
    jumps = {g: samples.jumps.get(g, 0) / minutes[("standing", g)] if minutes[("standing", g)] > 0 else float("nan")
             for g in GROUPS}
    speed = {g: pct(samples.speed.get(g, []), 1.0) for g in GROUPS}
    drop = samples.dropped / samples.minutes if samples.minutes > 0 else float("nan")
    swaps = samples.swaps / samples.swap_minutes if samples.swap_minutes > 0 else float("nan")
    return Statistics(jit, jumps, drop, swaps, speed, minutes, samples.minutes)


def statistics(recordings: Iterable[tuple[FrameSequence, bool]]) -> Statistics:
    """The Statistics of (recording, stepping in place) pairs, frames pooled."""
    samples = Samples()
    for seq, stepping in recordings:
        collect(seq, stepping, samples)
    return summarise(samples)



def ratios(performer: Statistics, real: Statistics, events: Statistics | None = None) -> dict[str, float]:
    """Each figure of `performer` over the same of `real`, by name ("standing feet median", ...,
    "jumps", "dropouts"): what the ±30% check reads. The rare events (jumps, dropped frames) are
    `events`' (a long run: a few performances hold a handful of them; default `performer`); the
    jumps pooled over the groups weighted by the real recordings' joint-minutes (the groups' rates
    differ, and how long each is still differs between a performance and the recordings)."""
    events = performer if events is None else events
    out = {}
    for p in PHASES:
        for g in GROUPS:
            for k, name in enumerate(("median", "p90")):
                out[f"{p} {g} {name}"] = performer.jitter[(p, g)][k] / real.jitter[(p, g)][k]
    out["jumps"] = pooled_jumps(events, real) / pooled_jumps(real, real)
    out["dropouts"] = events.dropouts / real.dropouts
    return out


def pooled_jumps(s: Statistics, weights: Statistics) -> float:
    """The jumps per joint-minute of `s` pooled over the groups, each weighted by its standing
    joint-minutes in `weights`."""
    w = {g: weights.minutes[("standing", g)] for g in GROUPS if math.isfinite(s.jumps[g])}
    return sum(s.jumps[g] * w[g] for g in w) / max(sum(w.values()), 1e-9)


def table(real: Statistics, performer: Statistics, events: Statistics | None = None) -> str:
    """The markdown table of docs/sensor.md: real against performer, figure by figure (the rare
    events from `events`, as `ratios` takes them)."""
    events = performer if events is None else events
    rows = ["| phase | group | real median / p90 (mm) | performer median / p90 (mm) | ratio |",
            "|---|---|---|---|---|"]
    for p in PHASES:
        for g in GROUPS:
            r, q = real.jitter[(p, g)], performer.jitter[(p, g)]
            rows.append(f"| {p} | {g} | {r[0]:.2f} / {r[1]:.2f} | {q[0]:.2f} / {q[1]:.2f} | "
                        f"{q[0] / r[0]:.2f} / {q[1] / r[1]:.2f} |")
    a, b = pooled_jumps(real, real), pooled_jumps(events, real)
    rows.append(f"| standing | jumps (jitter over {1000 * JUMP_M:.0f} mm, per joint-minute) | {a:.2f} | {b:.2f} | "
                f"{b / a:.2f} |")
    rows.append(f"| all | dropped frames per minute | {real.dropouts:.2f} | {events.dropouts:.2f} | "
                f"{events.dropouts / real.dropouts:.2f} |")
    rows.append(f"| standing, stepping | feet seen exchanged per minute | {real.swaps:.2f} | {performer.swaps:.2f} | |")
    for g in ("feet", "hands"):
        r, q = real.speed[g], performer.speed[g]
        rows.append(f"| standing | {g}' speed median / p90 (m/s) | {r[0]:.3f} / {r[1]:.3f} | {q[0]:.3f} / {q[1]:.3f} | "
                    f"{q[0] / r[0]:.2f} / {q[1] / r[1]:.2f} |")
    return "\n".join(rows)
