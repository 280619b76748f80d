"""State of the motion splice (paper §3.3) and of foot locking."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Gait:
    """What the lower body is doing. Written by SpliceSystem; read by LocomotionSystem,
    FootLockSystem, the HUD, traces and metrics.

    weight:      0 = pure puppetry, 1 = the lower body fully from mocap (smoothstep of the ramp)
    phase:       generic time g in [0, 1) of the current step cycle (time normalisation)
    lead:        the foot leading the current cycle (0 left, 1 right)
    gait:        "walk" or "run" blend space in use ("" in puppetry)
    crossfade:   the gait a walk <-> run crossfade comes from while it runs ("" otherwise): the
                 pose mixes both (SpliceSettings.gait_crossfade)
    root_delta:  (3,) this tick's root (heading-frame) translation, in the clip's heading frame (m)
    yaw_delta:   this tick's heading change of the blended clip (rad; curved clips turn)
    weights:     blend weights of the current lead's examples (for plots)
    pelvis_position: (3,) the blended pelvis in the heading frame (x lateral, y height, z ahead)
    pelvis_rotation: (4,) the blended pelvis rotation relative to the heading frame
    plants:      (2,) bool, the feet the sampled blend has on the ground: the ones the foot lock holds
    contacts:    (2,) bool, the feet planted on the pose shown: `plants`, but for a foot an
                 inertialization offset still holds above the sample's stance (sp.shown_plants). The
                 trace, the quality measures and the sole colours take these; the lock holds a
                 plant from the sample's first tick, so the foot does not slide while it comes down
    landing:     (2,) bool, the feet the sampled blend plants on the next tick (at this tick's rate)
                 and not on this one: FootLockSystem's touch-down lock holds a foot coming down onto
                 the floor only on that tick before its plant (FootLockSettings.touch_height)
    jumped:      the splice jumped this tick: a start, a re-sync or a swap (to the user's phase), a
                 gait switch; not a cycle's end into the next. The pose shown is then carried by
                 the inertialization offsets, not the clips' own motion: FootLockSystem's release
                 hold is off on such a tick (FootLockSettings.release_clear)
    rate:        playback rate (clip seconds per second)
    clip_speed:  speed of the blended clip at this rate (m/s)
    phase_error: step phase error to the user, in steps (+: avatar ahead), NaN if unknown
    landed:      the foot the avatar landed this tick (0 left, 1 right, -1 none), for step sync
                 metrics; landed_t its (sub-tick) time (s)
    stride:      the stride warp k of this tick (SpliceState.stride): clip_speed includes it,
                 root_delta by the weight (1 + (k - 1) w); FootLockSystem places the feet as much
                 nearer the pelvis along the heading
    swing_heights: (2,) on a fade in's tick (0 < weight < 1, navigating), the height (m, foot
                 joint over the ground) of each foot the mocap shown has in the air; NaN for a
                 planted one and on every other tick. swing_share: how far the fade in has come
                 from the weight it began at, 0 to 1. FootLockSystem keeps a blended swing foot
                 clear of the floor by that share of the mocap's clearance
                 (systems.footlock.swing_floor)
    """

    weight: float = 0.0
    phase: float = 0.0
    lead: int = 0
    gait: str = ""
    crossfade: str = ""
    root_delta: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_delta: float = 0.0
    weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pelvis_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pelvis_rotation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    plants: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    contacts: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    landing: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    jumped: bool = False
    rate: float = 1.0
    clip_speed: float = 0.0
    phase_error: float = float("nan")
    landed: int = -1
    landed_t: float = float("nan")
    stride: float = 1.0
    swing_heights: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    swing_share: float = 0.0


@dataclass(eq=False)
class SpliceState:
    """The splice's memory between ticks (SpliceSystem's own; nothing else writes it).

    ramp:        the linear transition ramp (Gait.weight = smoothstep(ramp))
    ramp_s:      the time of the transition under way (s; sp.transition_time: a fade out's as it
                 starts, a fade in's on its first pose, 0 until then)
    fading:      a fade out is under way; fade_rate the playback rate when it started (the stride
                 then slows to a halt)
    fade_in_from: the weight the fade in under way began at (0 from puppetry; more where it
                 turned a fade out back)
    active:      a mocap cycle is playing (navigating, or fading out)
    speed, turn: the blend query (target speed and turn rate, smoothed; kept while fading out);
                 query_vel their spring's velocity
    goal:        the target speed as it stands (not smoothed): the "phase" priority picks a
                 cycle's step length for it, once, as the cycle starts
    cadence:     the user's last known cadence (steps/s)
    offset_rot:  (Jl + 1, 3) inertialization offsets (rotation vectors) of the lower-body joints
                 and, last, the pelvis; offset_vel their velocities
    offset_pos:  (3,) pelvis position offset; offset_pos_vel its velocity
    mocap:       (Jl, 4) last blended lower-body rotations (with offsets), pelvis (4,), (3,)
    blend, blend_pelvis: (Jl, 4), (4,) this tick's blend of the clips before the inertialization
                 offsets (the pelvis relative to its heading frame); blend_continues: it continues
                 last tick's blend (track_key's lead and weights the same, the phase not back), so
                 its change since is the clips' own motion at the playback rate (the seams' floor:
                 game.motion.metrics.own_speeds)
    weights:     the current cycle's blend weights ("phase" priority picks them once per cycle,
                 so a cycle never changes its examples halfway), or None
    by_speed:    those weights were picked for the speed, the user's step time being unknown then
                 (the first cycle of a start), not for the step length
    landed_at:   time of the avatar's last landing (s; from a start, the user's last landing of the
                 lead foot, where the avatar's cycle starts; NaN if none)
    held:        ticks the avatar has waited at the end of this swing (sp.hold_landing)
    swap:        a re-sync by a step waits for the avatar's legs to pass each other
                 (SpliceSettings.swap_error)
    landings:    times of the user's last landings (s, oldest first, at most 9): step prediction
    track, track_key: the examples' heading frames sampled at the end of the last tick, and for
                 which (lead, blend, g) (a cache: next tick's root motion starts there)
    user_landing: (2,) the user's last landing time of each foot as the phase lock estimates it
                 (detected landings filtered against the predicted ones, s; NaN if none)
    fade_t:      time since the fade out began (s): the stride halts over transition_s from then
    held_s:      how long the transition under way has been held back by the governor (s)
    last:        last tick's puppet rotations, puppet frame yaw, mocap lower body, pelvis, heading
                 and weight (references), which the governor measures this tick's turn from
    xfade_from:  the gait a walk <-> run crossfade comes from (its BlendSpace), None when none runs;
                 xfade_t its time so far (s); xfade_weights that gait's blend weights per lead
                 (None until its cycle of that lead comes); xfade_speed the speed they are for
    stride:      the stride warp in force (sp.stride_scale, smoothed; 1 = the clips' own steps);
                 stride_vel its spring's velocity
    """

    ramp: float = 0.0
    ramp_s: float = 0.0
    fading: bool = False
    fade_in_from: float = 0.0
    fade_rate: float = 0.0
    active: bool = False
    speed: float = 0.0
    goal: float = 0.0
    turn: float = 0.0
    query_vel: np.ndarray = field(default_factory=lambda: np.zeros(2))
    cadence: float = 0.0
    offset_rot: np.ndarray | None = None
    offset_vel: np.ndarray | None = None
    offset_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    offset_pos_vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    mocap: np.ndarray | None = None
    pelvis_rot: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    pelvis_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    blend: np.ndarray | None = None
    blend_pelvis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    blend_continues: bool = False
    weights: np.ndarray | None = None
    by_speed: bool = False
    landed_at: float = float("nan")
    swap: bool = False
    held: int = 0
    landings: tuple = ()
    track: np.ndarray | None = None
    track_key: tuple = ()
    user_landing: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    fade_t: float = 0.0
    stride: float = 1.0
    stride_vel: float = 0.0
    held_s: float = 0.0
    last: tuple | None = None
    xfade_from: object | None = None
    xfade_t: float = 0.0
    xfade_weights: list = field(default_factory=lambda: [None, None])
    xfade_speed: float = 0.0


@dataclass(frozen=True, eq=False)
class Motion:
    """The character's motion library (game.motion.splice.MotionLibrary; static, shared by every
    character of one kind). Written at world construction; read by SpliceSystem."""

    library: object


@dataclass(eq=False)
class FootLock:
    """Foot locking state, per foot (left, right). Written and read by FootLockSystem only.

    locked:   (2,) bool, the foot is held at its anchor
    anchor:   (2, 3) world position where the foot joint settled
    weight:   (2,) how much of the lock applies (a spring toward 1 when locked, 0 when released)
    velocity: (2,) that spring's velocity
    previous: (2, 3) the animated foot joints of the last tick (their speed decides settling),
              NaN before the first
    spent:    (2,) bool, the foot was released during this stance (it locks again only in the
              next one)
    """

    locked: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    anchor: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    weight: np.ndarray = field(default_factory=lambda: np.zeros(2))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    previous: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))
    spent: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
