"""Fit the virtual performer's sensor noise to real recordings (tools/fit_sensor_noise.py writes
the result to game/sensor/kinect_v1_noise.json; docs/sensor.md, "Noise").

The figures matched are game.sensor.noise_stats': per joint group the jitter's median and 90th
percentile while standing and while stepping in place, a standing joint's frame-to-frame speed,
the jumps, the dropped frames and the exchanged feet. The performer's clean motion (FIT_TIMELINE:
standing spells between the four kinds of stepping the Kinder-Gator recordings hold) is made
once; per group, Nelder-Mead searches the jitter's five parameters (noise.SensorModel) with the
noise drawn once (common random numbers, so the search sees a smooth, deterministic objective),
the phases taken from the clean motion (the noise moves a joint's span by millimetres against
thresholds of centimetres). Then the spikes fill the jumps the jitter does not make, and the
rates of frame drops and foot swaps are the recordings' own. Every step is seeded: the same
recordings give the same file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize, signal

from game.sensor import noise_stats as ns
from game.sensor.noise import EVENT_FRAMES, JITTER_PARAMS, MODEL_FORMAT, MODEL_FPS

if TYPE_CHECKING:
    from collections.abc import Sequence

    from game.sensor.frame import FrameSequence

# what the performer does while its noise is fitted (and tested): standing between the four kinds
# of stepping in place of the recordings (walk, walk as fast as you can, run, run as fast as you can)
FIT_TIMELINE = [
    {"t": 0.0, "action": "stand"}, {"t": 3.0, "action": "walk", "cadence": 1.7},
    {"t": 11.0, "action": "stand"}, {"t": 14.0, "action": "walk", "cadence": 2.6},
    {"t": 20.0, "action": "stand"}, {"t": 23.0, "action": "run", "cadence": 2.7},
    {"t": 29.0, "action": "stand"}, {"t": 32.0, "action": "run", "cadence": 3.4},
    {"t": 38.0, "action": "stand"},
]
FIT_SECONDS = 41.0
FIT_SEEDS = (1, 2, 3, 4)
STEPPING_PATTERN = "in-place"      # Kinder-Gator's Walk-in-place..., Run-in-place... recordings
UNFITTED = {"confidence_drops": 6.0}  # the recordings carry no confidence: NiTE's usual rate
# weights of the figures in the search: the jitter's, and (half) a standing joint's speed, which
# also holds the real users' own sway
WEIGHTS = {"standing": 1.0, "stepping": 1.0, "speed": 0.5}


def real_recordings(folders: Sequence[str | Path], pattern: str = STEPPING_PATTERN) -> list[tuple[FrameSequence, bool]]:
    """Every recording (*.csv, *.wnr, ...: any format read_recording knows) under the folders, with
    whether it steps in place (its file name holds `pattern`), in name order."""
    from game.sensor.formats import read_recording

    files = sorted({p for f in folders for p in Path(f).rglob("*")
                    if p.is_file() and p.suffix.lower() in (".csv", ".wnr")})
    return [(read_recording(p), pattern in p.name) for p in files]


def performer_recordings(seeds: Sequence[int] = FIT_SEEDS, noise: object = "realistic",
                         model: object = None) -> list[tuple[FrameSequence, bool]]:
    """The performer's FIT_TIMELINE with this noise, one recording per seed (all of it stepping in
    place where its legs step)."""
    from game.sensor.performer import VirtualPerformer

    return [(VirtualPerformer(seed=s, timeline=FIT_TIMELINE, noise=noise, sensor_model=model).generate(FIT_SECONDS)[0],
             True) for s in seeds]


@dataclass
class _Clean:
    """One clean performance of a group's joints: positions (F, n, 3), speeds (F, n) m/s, the
    phases (standing (F,) for this group, stepping (F,)), the draws of its noise."""

    positions: np.ndarray
    speed: np.ndarray
    standing: np.ndarray
    stepping: np.ndarray
    draws: tuple


def _clean_group(seqs: list[FrameSequence], idx: np.ndarray, seed: int) -> list[_Clean]:
    out = []
    for k, seq in enumerate(seqs):
        p = np.asarray(seq.positions, dtype=float)
        fps = ns.fps_of(seq)
        span = ns.span(p, fps)
        legs = span[:, ns.LEGS].max(axis=1)
        inner = np.ones(len(p), dtype=bool)
        inner[[0, -1]] = False
        standing = inner & (legs < ns.STILL_M) & (span[:, idx].max(axis=1) < ns.STILL_M)
        stepping = inner & (legs > ns.STEPPING_M)
        q = p[:, idx]
        speed = np.zeros(q.shape[:2])
        speed[1:] = np.linalg.norm(np.diff(q, axis=0), axis=-1) * fps
        r = np.random.default_rng([seed, k])
        shape = q.shape
        draws = (r.standard_normal(shape), r.random(shape[:2]), r.standard_normal(shape), r.standard_normal(shape))
        out.append(_Clean(q, speed, standing, stepping, draws))
    return out


def simulate(clean: _Clean, params: np.ndarray) -> np.ndarray:
    """(F, n, 3) the group's clean positions with the jitter of `params` (sd, rho, level_rate,
    level_sd, motion) added, drawn from the performance's fixed draws (what SensorNoise does frame
    by frame, at MODEL_FPS)."""
    sd, rho, rate, level_sd, motion = params
    innov, u, fresh, eta = clean.draws
    ar = signal.lfilter([math.sqrt(1.0 - rho * rho)], [1.0, -rho], innov, axis=0)
    jump = u < rate
    f = len(u)
    last = np.maximum.accumulate(np.where(jump, np.arange(f)[:, None], -1), axis=0)
    n = np.arange(u.shape[1])[None, :]
    level = np.where((last >= 0)[..., None], fresh[np.maximum(last, 0), n] * level_sd, 0.0)
    return clean.positions + sd * ar + level + eta * (motion * clean.speed)[..., None]


def _figures(cleans: list[_Clean], params: np.ndarray, fps: float = MODEL_FPS) -> np.ndarray:
    """(6,) the group's standing jitter (median, p90), stepping jitter (median, p90) (m) and
    standing speed (median, p90) (m/s) of the simulated performances."""
    st, sp, v = [], [], []
    for c in cleans:
        p = simulate(c, params)
        j = np.full(p.shape[:2], np.nan)
        j[1:-1] = np.linalg.norm(p[2:] - 2.0 * p[1:-1] + p[:-2], axis=-1)
        d1 = np.full(p.shape[:2], np.nan)
        d1[1:] = np.linalg.norm(np.diff(p, axis=0), axis=-1) * fps
        st.append(j[c.standing].ravel())
        sp.append(j[c.stepping].ravel())
        v.append(d1[c.standing].ravel())
    a, b, d = (np.concatenate(x) for x in (st, sp, v))
    return np.concatenate([np.percentile(a, ns.PERCENTILES), np.percentile(b, ns.PERCENTILES),
                           np.percentile(d, ns.PERCENTILES)])


def _unpack(x: np.ndarray) -> np.ndarray:
    """Search space -> parameters: logs of the sizes, logits of rho (0 .. 0.95) and the jump rate."""
    sig = 1.0 / (1.0 + np.exp(-x[[1, 2]]))
    return np.array([math.exp(x[0]), 0.95 * sig[0], sig[1], math.exp(x[3]), math.exp(x[4])])


def fit_group(cleans: list[_Clean], target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(params, figures) of the group's jitter whose figures are nearest `target` (the six of
    `_figures`, real): the least sum of weighted squared log ratios, from three starts."""
    w = np.array([WEIGHTS["standing"]] * 2 + [WEIGHTS["stepping"]] * 2 + [WEIGHTS["speed"]] * 2)
    ok = np.isfinite(target) & (target > 0)

    def loss(x: np.ndarray) -> float:
        fig = _figures(cleans, _unpack(x))
        return float(np.sum(w[ok] * np.log(np.maximum(fig[ok], 1e-12) / target[ok]) ** 2))

    best = None
    for rho0 in (-1.0, 1.0, 2.5):
        x0 = np.array([math.log(0.5e-3), rho0, -1.8, math.log(3e-3), math.log(0.02)])
        r = optimize.minimize(loss, x0, method="Nelder-Mead",
                              options={"maxiter": 900, "xatol": 1e-3, "fatol": 1e-7})
        if best is None or r.fun < best.fun:
            best = r
    params = _unpack(best.x)
    return params, _figures(cleans, params)


def jumps_per_spike(seed: int = 0, n: int = 4000) -> float:
    """How many frames of jitter over JUMP_M one spike makes on a still joint (noise.SensorNoise's
    spikes: 4-10 cm in a random direction for 1-3 frames)."""
    r = np.random.default_rng(seed)
    lo, hi = EVENT_FRAMES["spikes"]
    total = 0
    for _ in range(n):
        frames = int(r.integers(lo, hi + 1))
        v = r.normal(size=3)
        x = np.zeros((frames + 4, 3))
        x[2:2 + frames] = v / np.linalg.norm(v) * r.uniform(0.04, 0.10)
        total += int(np.sum(ns.jitter(x[:, None])[1:-1, 0] > ns.JUMP_M))
    return total / n


def standing_noise(noise: object, model: object = None, minutes: float = 20.0, seed: int = 5) -> FrameSequence:
    """`minutes` of the performer standing (a minute of its clean standing, looped) through the
    sensor noise: enough frames to count the rare events (jumps, dropped frames) a handful of
    performances cannot."""
    from game.sensor.frame import FrameSequence
    from game.sensor.noise import add_noise
    from game.sensor.performer import VirtualPerformer

    clean, _ = VirtualPerformer(seed=seed, timeline=[{"t": 0.0, "action": "stand"}], noise="off").generate(60.0)
    n = int(round(minutes * 60.0 * MODEL_FPS))
    reps = -(-n // len(clean))
    pos = np.tile(clean.positions, (reps, 1, 1))[:n]
    seq = FrameSequence(np.arange(n) / MODEL_FPS, pos, np.ones(pos.shape[:2]), meta={"nominal_fps": MODEL_FPS})
    return add_noise(seq, noise, seed=seed, model=model)


def fit(real: ns.Statistics, seeds: Sequence[int] = FIT_SEEDS, seed: int = 21) -> dict:
    """The model file's content fitted to `real` (noise_stats.Statistics of the recordings), the
    performer performing FIT_TIMELINE with each of `seeds`."""
    from game.sensor.noise import Noise, model_from_dict

    clean = [seq for seq, _ in performer_recordings(seeds, noise="off")]
    jitter, fitted = {}, {}
    for g, idx in ns.GROUP_INDEX.items():
        target = np.array([*real.jitter[("standing", g)], *real.jitter[("stepping", g)]]) / 1000.0
        target = np.concatenate([target, real.speed[g]])
        params, figs = fit_group(_clean_group(clean, idx, seed), target)
        jitter[g] = {k: float(f"{v:.4g}") for k, v in zip(JITTER_PARAMS, params, strict=True)}
        fitted[g] = figs
    data = {
        "format": MODEL_FORMAT,
        "what": "the virtual performer's Kinect v1 sensor noise (game/sensor/noise.py), fitted to real recordings",
        "jitter": jitter,
        "spike_groups": dict.fromkeys(ns.GROUPS, 0.0),
        "events_per_minute": {"spikes": 0.0, "foot_swaps": round(_finite(real.swaps), 3),
                              "frame_drops": round(_finite(real.dropouts), 3), **UNFITTED},
    }
    # spikes: the jumps the rest of the noise leaves out (per joint-minute of standing), as events
    # over the body, each on a joint of a group as often as that group lacks jumps
    model = model_from_dict(data)
    own = ns.statistics([(standing_noise(Noise.fitted(model), model, seed=seed), False)])
    per_spike = jumps_per_spike(seed)
    need = {g: max(_finite(real.jumps[g]) - _finite(own.jumps[g]), 0.0) / per_spike * len(idx)
            for g, idx in ns.GROUP_INDEX.items()}
    # a spike of 3 frames can widen its joint's span past STILL_M and leave the standing frames
    # its jumps would count in (as a real outlier does): each group's rate is corrected by what the
    # same figure measures on the noise (two rounds)
    for _ in range(2):
        _set_spikes(data, need)
        model = model_from_dict(data)
        got = ns.statistics([(standing_noise(Noise.fitted(model), model, seed=seed), False)])
        need = {g: v * _finite(real.jumps[g]) / got.jumps[g] if got.jumps[g] > 0 else v for g, v in need.items()}
    _set_spikes(data, need)
    data["fit"] = {"timeline_seeds": list(seeds), "noise_seed": seed, "jumps_per_spike": round(per_spike, 3),
                   "search_figures": {g: [round(float(v), 6) for v in f] for g, f in fitted.items()}}
    return data


def _finite(x: float) -> float:
    return float(x) if math.isfinite(x) else 0.0


def _set_spikes(data: dict, need: dict[str, float]) -> None:
    """The model's spikes: `need` per group (spikes per minute) as a rate over the body and the
    share of each group."""
    total = sum(need.values())
    data["spike_groups"] = {g: round(v / total, 4) if total > 0 else 0.0 for g, v in need.items()}
    data["events_per_minute"]["spikes"] = round(total, 3)
