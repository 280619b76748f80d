"""Headless walking scenarios with the virtual performer, recorded tick by tick, and the SPEC §4
figures computed from the recording (shared by the splice/locomotion/footlock tests)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from components.character import Character
from components.gesture import Stepping
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose, Pose
from components.puppet import Puppet
from components.splice import Gait, Motion, SpliceState
from game.config import SimConfig
from game.motion import kinematics, metrics
from game.motion.splice import continuity_references, reference_angular_speed
from game.sensor.sources import open_source
from game.simulation import Simulation
from game.trace import blend_source, mocap_source

@dataclass
class Recording:
    """Per tick: time, final world pose, locals, puppet locals, placement, splice state."""

    dt: float
    t: list = field(default_factory=list)
    feet: list = field(default_factory=list)           # (2, 3) final foot joints
    g_rot: list = field(default_factory=list)          # (J, 4) final world rotations
    pose: list = field(default_factory=list)           # (J, 4) Pose locals (before foot locking)
    puppet: list = field(default_factory=list)         # (J, 4) retargeted locals
    position: list = field(default_factory=list)
    speed: list = field(default_factory=list)
    target: list = field(default_factory=list)
    weight: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    navigating: list = field(default_factory=list)
    heading: list = field(default_factory=list)
    penetration: list = field(default_factory=list)
    rate: list = field(default_factory=list)
    gait: list = field(default_factory=list)
    crossfade: list = field(default_factory=list)      # the gait a walk <-> run crossfade comes from ("" none)
    mocap: list = field(default_factory=list)          # (Jl + 1, 4) the mocap blended in (game.trace.mocap_source)
    blend: list = field(default_factory=list)          # the same before its offsets (game.trace.blend_source)
    blend_continues: list = field(default_factory=list)  # that blend continues the tick before's
    blend_turn: list = field(default_factory=list)     # turn rate of the blended examples (rad/s)
    avatar_landings: list = field(default_factory=list)
    detected_landings: list = field(default_factory=list)   # the user's landings as detected
    seen_landings: list = field(default_factory=list)       # (the tick they were detected on, foot)
    user_landings: list = field(default_factory=list)   # ground truth (t, foot)
    sole_height: np.ndarray | None = None
    lower: np.ndarray | None = None
    parents: np.ndarray | None = None
    reference_max: np.ndarray | None = None             # the examples' own largest speeds (rad/s)
    gait_references: dict = field(default_factory=dict)  # gait: (99th pct, near landings, max), each (Jl + 1,)
    joints: np.ndarray | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.__dict__.items() if isinstance(v, list)}


@functools.lru_cache(maxsize=8)
def reference_max(lib) -> np.ndarray:
    """(Jl + 1,) the examples' own largest angular speeds, lower-body joints and pelvis (rad/s),
    remembered per library (reference_angular_speed at the 100th percentile; a MotionLibrary
    hashes by identity)."""
    return reference_angular_speed(lib.spaces, lib.joints, 30.0, 100.0)


def run(timeline: list, seconds: float, *, character=None, level=None, config: SimConfig | None = None,
        seed: int = 3, performer: dict | None = None, source: str | None = None) -> Recording:
    """Run the performer's timeline in a Simulation and record every tick; or a `source` spec (a
    recording: "replay:PATH"), the timeline unused, until it ends or `seconds` (no true landings)."""
    src = open_source(source) if source else open_source(f"performer:{seed}", timeline=timeline, **(performer or {}))
    config = config or SimConfig()
    rec = Recording(config.dt)
    with Simulation(src, character=character, level=level, config=config) as sim:
        char = sim.get(Character)
        rec.sole_height, rec.lower = char.sole_height, char.lower_body
        rec.parents = sim.components()["Skeleton"].parents
        lib = sim.get(Motion).library
        rec.joints = lib.joints
        rec.reference_max = reference_max(lib)
        rec.gait_references = continuity_references(lib)
        lv = sim.level

        def tick(s: Simulation) -> None:
            gp, gait, loc = s.get(GlobalPose), s.get(Gait), s.get(Locomotion)
            rec.t.append(s.t)
            rec.feet.append(gp.positions[char.feet].copy())
            rec.g_rot.append(gp.rotations.copy())
            rec.pose.append(s.get(Pose).rotations.copy())
            rec.puppet.append(s.get(Puppet).rotations.copy())
            rec.position.append(loc.position.copy())
            rec.speed.append(loc.speed)
            rec.target.append(loc.target_speed)
            rec.weight.append(gait.weight)
            rec.contacts.append(gait.plants.copy())       # the plants the foot lock holds
            rec.navigating.append(s.get(Navigation).active)
            rec.heading.append(loc.heading)
            rec.penetration.append(lv.penetration(loc.position, config.locomotion.radius) if lv is not None else 0.0)
            rec.rate.append(gait.rate)
            rec.gait.append(gait.gait)
            rec.crossfade.append(gait.crossfade)
            state = s.get(SpliceState)
            rec.mocap.append(mocap_source(state, gait, loc.heading, len(lib.joints)))
            rec.blend.append(blend_source(state, loc.heading, len(lib.joints)))
            rec.blend_continues.append(bool(state.active and state.blend_continues))
            space = lib.spaces.get(gait.gait)
            ex = space.examples[gait.lead] if space is not None else None
            rec.blend_turn.append(float(gait.weights @ ex.turn) if ex is not None and len(gait.weights) == len(ex)
                                  else 0.0)
            if gait.landed >= 0:
                rec.avatar_landings.append((gait.landed_t, gait.landed))
            nav = s.get(Navigation)
            if nav.landed >= 0:
                rec.detected_landings.append((float(s.get(Stepping).last_landing[nav.landed]), nav.landed))
                rec.seen_landings.append((s.t, nav.landed))

        sim.run(seconds, on_tick=tick)
    truth = src.ground_truth() if hasattr(src, "ground_truth") else None
    rec.user_landings = [(x.t, 0 if x.foot == "left" else 1) for x in truth.landings] if truth else []
    return rec


def figures(rec: Recording, settle: float = 1.0, until: float = np.inf, gait: str | None = None
            ) -> dict[str, float]:
    """The SPEC §4 figures of a recording. Walking frames: the lower body fully from mocap (and,
    with `gait`, of that gait's blend space: "run" for the running ticks alone); steady: walking
    for at least `settle` seconds (speed and phase figures); user landings after `until` (the
    performer's stopping steps) are not scored for phase. The continuity ratios are over the whole
    recording either way."""
    a = rec.arrays()
    dt = rec.dt
    walk = a["weight"] >= 0.999
    if gait is not None:
        walk &= a["gait"] == gait
    steady = walk.copy()
    run_len = 0
    for i, wk in enumerate(walk):
        run_len = run_len + 1 if wk and a["navigating"][i] else 0
        steady[i] = run_len * dt >= settle
    sole = metrics.sole_points(a["feet"], rec.sole_height)
    v = metrics.horizontal_speed(sole, dt)
    out = {"walk_s": float(walk.sum() * dt)}
    w = np.flatnonzero(walk)
    out["skate_spec"] = metrics.skating_ratio(sole[w], dt) if len(w) else float("nan")
    out["skate_spec5"] = metrics.skating_ratio(sole[w], dt, 5) if len(w) else float("nan")
    # planted skating: SPEC's low-and-fast test on foot-frames the mocap has on the ground on this
    # tick and the one before (a landing's own approach is not a slide)
    c = a["contacts"] & np.concatenate([np.zeros((1, 2), bool), a["contacts"][:-1]])
    low_fast = (sole[..., 1] < metrics.SKATE_HEIGHT) & (v > metrics.SKATE_SPEED)
    out["skate_planted"] = float(np.mean((c & low_fast)[w])) if len(w) else float("nan")
    drift = metrics.stance_drift(sole[w], dt) if len(w) else np.zeros(0)
    out["drift_cm"] = float(np.median(drift)) if len(drift) else float("nan")
    s = np.flatnonzero(steady)
    out["speed_rmse"] = metrics.speed_rmse(a["speed"][s], a["target"][s]) if len(s) else float("nan")
    # walking speed as gait analysis measures it: over a stride (two steps, ~1 s)
    k = max(int(round(1.0 / dt)), 1)
    stride = np.convolve(a["speed"], np.ones(k) / k, mode="same")
    inner = s[(s >= k // 2) & (s < len(stride) - k // 2)]
    out["speed_rmse_stride"] = metrics.speed_rmse(stride[inner], a["target"][inner]) if len(inner) else float("nan")
    out["speed_mean"] = float(np.mean(a["speed"][s])) if len(s) else float("nan")
    out["target_mean"] = float(np.mean(a["target"][s])) if len(s) else float("nan")
    upper = ~rec.lower
    final_local = kinematics.local_rotations(a["g_rot"], rec.parents)
    out["upper_deg"] = metrics.upper_body_error(final_local, a["puppet"], upper)
    # landings of the user while the avatar walked steadily
    t_steady = a["t"][s]
    user = [x for x in metrics.landings_at(rec.user_landings, t_steady, dt) if x[0] <= until]
    out["phase_median_frames"] = metrics.median_phase_error(user, rec.avatar_landings)
    out["phase_landings"] = float(len(user))
    det = [x for x in metrics.landings_at(rec.detected_landings, t_steady, dt) if x[0] <= until]
    out["phase_detected_frames"] = metrics.median_phase_error(det, rec.avatar_landings)
    out["phase_detected_errors"] = metrics.landing_phase_error(det, rec.avatar_landings)   # per landing
    # continuity: lower-body local angular speeds of the final pose at transitions (the weight
    # between 0 and 1, +-2 ticks) and cycle seams (an avatar landing's tick and SEAM_TICKS after),
    # over the larger of the mocap's own 99th percentile at the playback rate (its percentile
    # near landings within a tick of one) and the puppet's own speed
    landings = [x for x, _ in rec.avatar_landings]
    args = (final_local, a["g_rot"][:, 0], a["heading"], a["puppet"], a["rate"], a["gait"], a["t"], dt,
            landings, rec.joints, rec.gait_references)
    # seams: also over the clips' own speed in the blend shown (game.trace.continuity)
    own = metrics.own_speeds(a["blend"], a["blend_continues"], dt)
    xf = a["crossfade"]         # a gait crossfade's pose mixes both gaits: the larger reference
    ratio = metrics.splice_continuity_ratio(*args, own=own, crossfade=xf)
    # against the mocap's own maximum (SPEC §4's wording; the issue's is the 99th percentile)
    ratio_max = metrics.splice_continuity_ratio(*args, largest=True, own=own, crossfade=xf)
    # a transition is bounded by the faster of its two sources (game.trace.continuity)
    ratio_t = metrics.splice_continuity_ratio(*args, mocap=a["mocap"], crossfade=xf)
    ratio_t_max = metrics.splice_continuity_ratio(*args, largest=True, mocap=a["mocap"], crossfade=xf)
    trans = np.flatnonzero(metrics.transition_ticks(a["weight"]))
    seams = np.flatnonzero(metrics.ticks_near(a["t"], landings, range(metrics.SEAM_TICKS + 1)))
    out["transition_ratio"] = float(np.max(ratio_t[trans])) if len(trans) else float("nan")
    out["seam_ratio"] = float(np.max(ratio[seams])) if len(seams) else float("nan")
    out["transition_ratio_max"] = float(np.max(ratio_t_max[trans])) if len(trans) else float("nan")
    out["seam_ratio_max"] = float(np.max(ratio_max[seams])) if len(seams) else float("nan")
    out["penetrations"] = float(metrics.penetrations(a["penetration"]))
    out["distance"] = float(np.linalg.norm(a["position"][-1] - a["position"][0]))
    return out


def mocap_skating(character) -> float:
    """SPEC §4's skating ratio of the character's own walk clips as captured (the floor any splice
    of them starts from: the literal test also counts swing feet skimming under 5 cm)."""
    from game.motion.cycles import analyse_file
    from game.motion.splice import cycle_gait

    ratios = []
    for path in character.clips:
        a = analyse_file(path)
        if not a.cycles or cycle_gait(a.cycles[0]) != "walk":
            continue
        clip = character.clip_adapter(a.clip) if character.clip_adapter else a.clip
        frames = np.arange(0, clip.period * 2 + 1 if clip.loop else clip.num_frames, dtype=float)
        rot, pos = clip.sample(frames)
        g = kinematics.forward_positions(rot, pos, clip.skeleton.parents, clip.skeleton.levels)
        ratios.append(metrics.skating_ratio(metrics.sole_points(g[:, character.feet], character.sole_height),
                                            1.0 / clip.fps))
    return float(np.mean(ratios))
