"""Tunables of one simulation, as frozen dataclasses (one per system), with TOML loading.

Every number here is a setting a user may change from a scenario's `[settings]` table, e.g.

    [settings.contact]
    mode = "faithful"
    [settings.walk]
    start_rule = "landing"
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from game.errors import ScenarioError
from game.motion.actions import ActionSettings
from game.motion.contact import ContactSettings
from game.motion.gesture import WalkSettings
from game.motion.retarget import RetargetSettings


@dataclass(frozen=True)
class SensorSettings:
    """lost_after: a user unseen this long (s) counts as lost (tracking dropped).
    unswap_feet: a user whose feet the tracker has labelled the other way round (crossed under
                 uncrossed knees, `contact.feet_swapped`) for `unswap_after` seconds on end is acted
                 on with the feet's rows exchanged back until the frames stop showing it
                 (SensorInput.feet_unswapped counts those frames); off, or before that long, such
                 frames are held as crossed legs (docs/contacts.md).
    unswap_after: s: longer than the swing of a step or a kick (0.2-0.35 s), so a leg that crosses
                 for a moment is not relabelled: on the Kinder-Gator recordings (Kinect v1 SDK) the
                 longest such crossing is 0.16 s (a swim); MSR Action3D's tracker keeps the feet
                 swapped for 0.67-2.9 s in 20 of its 172 recordings (18 of them subject 3's), whole
                 ones among them.
    level:       undo the sensor's tilt (game.sensor.level): every usable frame is turned about the
                 sensor's X axis so that the user's body axis (the neck over the feet), the median
                 of its pitch over the first `level_s` of frames, stands upright; off (the
                 default), the skeleton is taken in the sensor's frame as it comes
                 (RetargetSettings.pitch_deg undoes a known tilt either way). Off because the
                 shipped verifier and action models are fitted on unlevelled recordings; refitted
                 on levelled ones, the jump model no longer knows the virtual performer's jump
                 (docs/sensor.md, "Levelling the sensor")
    level_s:     s of frames (with the neck and feet seen) the tilt is measured over, then kept
    level_max_deg: the largest tilt undone (degrees): a user who leans or bows through the whole
                 of level_s is not a tilted sensor (Kinect v1's motor tilts +-27 degrees; the dev
                 recordings' body axes are within about 10)"""

    lost_after: float = 0.2
    unswap_feet: bool = False
    unswap_after: float = 0.3
    level: bool = False
    level_s: float = 1.0
    level_max_deg: float = 15.0

    def __post_init__(self) -> None:
        if not self.unswap_after >= 0.0:
            raise ValueError(f"unswap_after must be a time of 0 s or more, not {self.unswap_after!r}")
        if not self.level_s >= 0.0:
            raise ValueError(f"level_s must be a time of 0 s or more, not {self.level_s!r}")
        if not 0.0 <= self.level_max_deg <= 45.0:
            raise ValueError(f"level_max_deg must be in [0, 45] degrees, not {self.level_max_deg!r}")


@dataclass(frozen=True)
class RunSettings:
    """Running in place (SPEC §3.4), on top of walking in place: the stepping shows flight (both
    feet off the ground, Contact.flight) in `flight_steps` of the last `window` steps, or a cadence
    of at least `cadence` steps/s (walking over ground tops out near 2.5 steps/s; on the
    Kinder-Gator recordings normal walking in place runs at 1.6 and running in place at 3-5).
    exit_steps: once running, it ends after this many consecutive steps without flight (and the
                cadence under `cadence`): a missed flight now and then does not end a run, and a
                user who slows to a walk is walking again at the second step without flight
    precedence: among active locomotion gestures the highest wins (walking in place has 1)."""

    cadence: float = 2.8
    flight_steps: int = 2
    window: int = 4
    exit_steps: int = 2
    precedence: int = 2

    def __post_init__(self) -> None:
        if not 1 <= self.exit_steps <= self.window:
            raise ValueError(f"exit_steps must be between 1 and window ({self.window}), not {self.exit_steps!r}")


@dataclass(frozen=True)
class LocomotionSettings:
    """How the character moves in the level (§3.3.3).

    heading_mode:   "absolute" (the character walks at the user's body angle off the start
                    heading) or "rate" (turning the body turns the character at a rate)
    turn_gain:      rate mode: rad/s of turning per rad of body angle beyond the dead zone
    dead_zone_deg:  rate mode: body angles under this do not turn (degrees)
    absolute_dead_zone_deg: absolute mode: body angles under this keep the heading (degrees)
    heading_halflife: smoothing of the body angle (s)
    heading_time:   absolute mode: the heading closes its gap to the body angle at gap / this (s)
    max_turn_rate:  the character never turns faster than this (rad/s)
    max_facing_step_deg: a body angle that jumps by more than this between two ticks is a tracker
                    flip (NiTE's front/back confusion), not a turn, and is not followed (degrees)
    flip_accept_s:  ... unless it stays there this long: then it is the user's (s)
    speed_halflife: smoothing of the reported speed (s)
    radius:         the character's collision radius (m)
    stop_s:         once walking has stopped (no action taking over), the root's brake falls on to
                    zero at 1/stop_s per second: from full speed the character halts within this
                    long (s). Held instead through the splice's fade out (0.3-0.8 s), it drifted on
                    0.1-0.3 s after the user was seen to stand (docs/recogniser.md, "Stopping")
    """

    heading_mode: str = "absolute"
    turn_gain: float = 1.5
    dead_zone_deg: float = 10.0
    absolute_dead_zone_deg: float = 5.0
    heading_halflife: float = 0.15
    heading_time: float = 0.4
    max_turn_rate: float = 1.5
    max_facing_step_deg: float = 60.0
    flip_accept_s: float = 1.0
    speed_halflife: float = 0.2
    radius: float = 0.25
    stop_s: float = 0.1

    def __post_init__(self) -> None:
        if not self.stop_s >= 0:
            raise ValueError(f"stop_s must be zero or more, not {self.stop_s!r}")
        if self.heading_mode not in ("absolute", "rate"):
            raise ValueError(f"heading_mode must be 'absolute' or 'rate', not {self.heading_mode!r}")


@dataclass(frozen=True)
class SpliceSettings:
    """Motion splicing (§3.3; docs/splicing.md).

    transition_s:   blend time between puppetry and walking, in and out (s); the weight is a
                    smoothstep over it, so it starts and ends with zero slope
    transition_max_s: a transition takes longer where the two poses differ, so the blend
                    turns no leg joint (nor the pelvis) faster than 0.3 x the mocap's own
                    99th-percentile speed (game.motion.splice.transition_time), up to this long (s)
    max_time_scale: outside the examples' speeds, playback is time-scaled by at most this factor
                    (and at least its inverse) to reach the target speed; beyond it the character
                    walks at the scaled clip's speed (slower or faster than asked)
    step_sync:      lock the avatar's steps to the user's landings (SPEC §3.5)
    sync_priority:  when the user's cadence and the target speed ask for different rates:
                    "speed" keeps the speed (the lock moves the rate at most sync_band off it),
                    "phase" keeps the steps in phase and picks the blend whose step length gives
                    the speed at the user's cadence (slower or faster where no example has it)
    sync_band:      "speed" priority: the phase lock moves the rate at most this fraction off the
                    rate that reaches the target speed
    phase_band:     "phase" priority: the same bound (either way, as a factor): the gesture asks
                    for speeds the clips can walk in step, so it binds only where the target is
                    out of step (the quick stop's braking ramp, which the speed then follows)
    sync_correction: the phase lock closes the phase error by the avatar's next landing where that
                    corrects the rate by at most this fraction, else by the landing after (news
                    of a landing just before the avatar's own asks for no burst)
    landing_gain:   how much of a detected landing's surprise (detected - predicted time) the
                    phase lock's estimate of the user's landings takes (a fixed-gain Kalman
                    update: detection jitters by a frame, step times vary by a few %); 1 takes
                    the detected time as it is
    landing_hold:   ticks the avatar may slow the end of a swing by, for a user landing of that foot
                    it has not seen yet (the user a little slower than predicted): a held tick plays
                    half the swing left (sp.held_phase), its root moving on as on the tick before;
                    0: it lands when its own cycle says
    land_with_user: an avatar landing that falls on the tick the user lands that foot comes at the
                    tick itself (the user's landing time), not part way through it, and a held
                    landing comes on the tick the user's does (sp.lands_with_user); the root goes
                    on as on the tick before
    resync_error:   a user landing more than this out of phase (steps) restarts the cycle led by
                    that foot (inertialized) instead of waiting for the phase lock
    swap_error:     in the gaits of `swap_gaits`, a user landing at least this far out of phase
                    (steps; the avatar a whole step off, or nearly) is re-synced where the avatar's
                    legs pass each other (mid-swing, sp.legs_pass), by swapping the two legs' roles
                    there (sp.swap_phase), instead of at the landing; 0 turns it off. At the landing
                    the legs are a step apart, and a re-sync by a step moves each foot a step along
                    the floor while the inertialization decays (0.3-0.4 m on the dev recordings' fast
                    walks, whose cadence the walk clips cannot follow); passing each other, they
                    trade places by their height
    swap_gaits:     the gaits whose re-syncs by a step wait for the legs to pass: the walk (the
                    run's flight puts neither foot under the body then: measured worse)
    inertialization_halflife: decay of the offsets that hide cycle, gait and re-sync switches (s)
    gait_crossfade: a walk <-> run switch crossfades the two gaits' blends over this long (s), in
                    step: both play at one generic time (their contact keys line up) at the new
                    gait's timing, the root covering the mixed step length, so the root speed
                    ramps with the legs instead of jumping; 0: the new gait at once (inertialized)
    query_halflife: the blend query (target speed, turn rate) follows its target with this
                    halflife (s): the target changes in steps at the user's landings
    transition_governor: a transition's weight is held back on a tick where the ramp's step would
                    turn a blended joint (legs, pelvis) faster than the gait's 99th percentile and
                    both its sources' own speeds (game.motion.splice.governed_weight)
    transition_hold_s: a transition is held back this long in all at most (s), then goes on
                    as the ramp has it
    stride_gaits:   the gaits whose strides are shortened to the target speed (sp.stride_scale):
                    the root covers k x the clip's step, and FootLockSystem places each foot k x as
                    far ahead of or behind the pelvis, so a stance foot stays put. For a gait whose
                    blend space has one step length at a cadence (the shipped run is one clip: 1.39
                    m at 2.53 steps/s), the only way a user stepping in step with it can ask for a
                    slower speed. The walks' blends have shorter steps, but the default set's are
                    a left and a right turn mixed, whose feet slide: warped, the step-length query
                    takes a blend that reaches the step mixing turns less (sp.step_choice)
    min_stride_scale: the shortest stride, k in [min_stride_scale, 1]; 1 turns the warp off. Strides
                    are never lengthened: the run's legs are all but straight at toe-off and
                    landing, and a lengthened stride solved them straight there (its knee then
                    snapped back: seams 1.1-1.4 on a child's fast run); lengthening wants the pelvis
                    lowered as well, which is not built
    """

    transition_s: float = 0.3
    transition_max_s: float = 0.8
    max_time_scale: float = 1.4
    step_sync: bool = True
    sync_priority: str = "phase"
    sync_band: float = 0.15
    phase_band: float = 0.25
    sync_correction: float = 0.1
    landing_gain: float = 0.7
    landing_hold: int = 1
    land_with_user: bool = True
    resync_error: float = 0.5
    swap_error: float = 0.75
    swap_gaits: tuple[str, ...] = ("walk",)
    inertialization_halflife: float = 0.08
    gait_crossfade: float = 0.4
    query_halflife: float = 0.15
    transition_governor: bool = True
    transition_hold_s: float = 0.3
    stride_gaits: tuple[str, ...] = ("run", "walk")
    min_stride_scale: float = 0.8

    def __post_init__(self) -> None:
        if isinstance(self.stride_gaits, str) or not all(isinstance(g, str) for g in self.stride_gaits):
            raise ValueError(f"stride_gaits must be a list of gait names, not {self.stride_gaits!r}")
        object.__setattr__(self, "stride_gaits", tuple(self.stride_gaits))     # (a TOML list)
        if isinstance(self.swap_gaits, str) or not all(isinstance(g, str) for g in self.swap_gaits):
            raise ValueError(f"swap_gaits must be a list of gait names, not {self.swap_gaits!r}")
        object.__setattr__(self, "swap_gaits", tuple(self.swap_gaits))
        if not 0.0 <= self.swap_error <= 1.0:
            raise ValueError(f"swap_error must be in [0, 1] steps (0: off), not {self.swap_error!r}")
        if not 0.0 < self.min_stride_scale <= 1.0:
            raise ValueError(f"min_stride_scale must be in (0, 1], not {self.min_stride_scale!r}")
        if not self.transition_s > 0:
            raise ValueError(f"transition_s must be positive, not {self.transition_s!r}")
        if not self.transition_hold_s >= 0:
            raise ValueError(f"transition_hold_s must be zero or more, not {self.transition_hold_s!r}")
        if not self.gait_crossfade >= 0:
            raise ValueError(f"gait_crossfade must be zero or more, not {self.gait_crossfade!r}")
        if not self.max_time_scale >= 1.0:
            raise ValueError(f"max_time_scale must be at least 1, not {self.max_time_scale!r}")
        if not 0.0 <= self.sync_band < 1.0:
            raise ValueError(f"sync_band must be in [0, 1), not {self.sync_band!r}")
        if isinstance(self.landing_hold, bool) or not isinstance(self.landing_hold, int) or self.landing_hold < 0:
            raise ValueError(f"landing_hold must be a whole number of ticks >= 0, not {self.landing_hold!r}")
        if not 0.0 < self.landing_gain <= 1.0:
            raise ValueError(f"landing_gain must be in (0, 1], not {self.landing_gain!r}")
        if not 0.0 < self.sync_correction < 1.0:
            raise ValueError(f"sync_correction must be in (0, 1), not {self.sync_correction!r}")
        if self.sync_priority not in ("speed", "phase"):
            raise ValueError(f"sync_priority must be 'speed' or 'phase', not {self.sync_priority!r}")

    def shortest_stride(self, gait: str) -> float:
        """How far `gait`'s strides may be shortened: min_stride_scale for a gait of stride_gaits,
        else 1 (its clips' own steps only)."""
        return float(self.min_stride_scale) if gait in self.stride_gaits else 1.0


@dataclass(frozen=True)
class FootLockSettings:
    """Foot locking of stance feet with two-bone IK (docs/splicing.md).

    enabled:         lock the mocap's stance feet where they landed
    halflife:        the lock's blend in and out (s): a critically damped spring on its weight
    unlock_distance: a locked foot is never further than this from its animated position (m):
                     beyond it the anchor is dragged along, so the IK never stretches the leg
    settle_speed:    a stance foot locks once its animated speed is under this (m/s); the
                     default locks at the landing itself, before the mocap's heel roll (and the
                     shipped walk's 7 cm sideways jump of the landed foot)
    ground:          the ground contact: a sole the animation puts below the ground (y = 0; the
                     shipped run's heel strikes dip 2.2 cm under it, re-grounded: blend.ground_offset)
                     is lifted by the leg IK onto a soft floor
                     (`ik.soft_floor`), locked or not; soles above the ground are left as they are
    ground_allowance: how deep that soft floor lets a sole go at most (m): the lift eases in
                     (C1) from the ground down, so it starts without a kink; 0 is a hard clamp
    carry_from, carry_full: m/s: a released foot whose animation leaves faster than carry_from
                     carries its anchor along with it (in full from carry_full), so the lock's weight
                     blends out the offset held at release rather than pulling the foot back to
                     where it stood. A run's toe-off leaves at 1.3-1.7 m/s: held back from a fixed
                     anchor, the leg straightened and snapped after it for three ticks (1.18x the
                     mocap's largest lower-body angular speed). Below SPEC's skating speed (0.5 m/s)
                     a released foot is still held, as the walks' toe-offs want
    straighten_deg:  a lock never straightens a knee below this bend (degrees), or below the
                     animation's own where that is less: where holding the anchor would, the anchor
                     is dragged toward the animated foot instead. Pinned straight while the body
                     moved on, the knee snapped back to the animation's bend on release (8.2 rad/s
                     at a Kinect recording's seam, 1.22x the walks' 99th percentile)
    heel_rise:       a locked foot that would straighten the knee below that bend is raised to
                     where the leg keeps it (its heel rises, as a stance's does before toe-off)
                     rather than pulled along the ground after the body; pulled only where raising
                     cannot reach. Pulled in one tick, it skated at 0.52-0.58 m/s (the Bandai
                     walks' splice test, the dev replays' planted skating: 0.0040 -> 0.0012 mean
                     over docs/scenarios.md's 48 runs, seams and transitions as they were)
    grounded:        grounded puppetry (systems.ground.GroundSystem): a foot the user has on the
                     ground (Contact.in_contact) stays planted where it landed in the puppet's
                     own space, by the same lock and IK, before the splice takes the puppet's
                     legs; a foot the user lifts chases the puppet's foot, never faster than it
                     moves, so it gets there without a pop. The user's standing feet carry the
                     sensor's jitter into the puppet (1.7-8.3 cm/s median on the Kinect
                     recordings: a standing avatar that shuffles); grounded, they stand still
    forward_knees:   with `grounded`, a puppet knee bent backward (the sensor's knee joint behind
                     the hip-ankle line: 38% of the Kinder-Gator legs' frames by more than 5
                     degrees) is mirrored across that line to the front before grounding, the
                     feet where they were (systems.ground.forward_knees): a fade that blended it
                     with the mocap's forward knee passed straight, and the lock's IK flipped the
                     knee from one side to the other in a tick (p604_52: transition 1.90, now 0.85)
    fade_lock:       through the splice's fades in and out (weight 0 to 0.5, where the lower body
                     is mostly the puppet's and the mocap's plants lock nothing), a foot both the
                     mocap and the user have down is held where it is (`lock_mode`); with
                     `grounded`, a foot held as a fade out ends stays held until the user lifts
                     it, then chases the puppet's foot as grounding does. Unheld, the foot both
                     sources plant slid 0.1-0.6 m/s with the root's start and the blend's drift
                     toward the puppet's (two fifths of the fades' foot sliding on the shipped walks)
    touch_height:    m, 0 for off: the touch-down lock. Walking (not running, nor in a walk <-> run
                     crossfade), a foot coming down whose sole is under this on the tick before the
                     mocap plants it (Gait.landing) locks then (`touching`): the clips' plants begin
                     once the ankle is slow (blend.PLANT_SPEED), and on that last tick the sole
                     skims the floor at 1-2 m/s. 0.02 is the clips' own plant height
                     (blend.PLANT_HEIGHT). With heel_rise it took the shipped walks' foot sliding
                     0.074-0.092 -> 0.055-0.070 m/s, under their clips' on all eight
                     (docs/scenarios.md, "The touch-down lock and the heel rise"). Held from the
                     touch itself to the plant (3-6 ticks of the Bandai walks' heel roll, up to 25
                     cm), the ankle turned the knee faster than the clip does (seams 1.04-1.08x)
                     and slid planted feet
    fade_in_hold:    splice weight, 0 for off: fading in (navigating), up to this weight every foot
                     the user has down is held, the mocap's plants or not (`lock_mode`). At a fade
                     in's first ticks the pose is nearly all the user's, whose landing or lifting
                     foot the Kinect moves 1-1.5 m/s along the floor, and the mocap's swing of a
                     foot the user stands on blends that along too (docs/scenarios.md, "A fade in's
                     first quarter holds the user's standing feet"). Held to 0.5, the released
                     foot's IK outran its sources in walk -> run switches (transitions 1.05 and 1.32
                     on two dev replays); none did at 0.35, and 0.25 keeps a margin under that.
                     These holds start where the animation had the foot on the tick before
                     (`held_where_it_was`), so a fade's first tick lets no step of the user's through
    fade_in_low:     m, 0 for off: up to fade_in_hold of a fade in, a foot whose shown sole is within
                     this of the floor is held too, whatever the user's contacts say. The Kinect moves
                     a foot the user is landing, lifting or shuffling along the floor at 0.5-1 m/s
                     while its sole is still down there and the contacts have it up: unheld, a
                     child's fade in slid 0.3 m/s (docs/scenarios.md, "A fade in holds a foot near
                     the floor"). 0.025 is the band the foot-sliding measure weighs (H, Zhang et al.
                     2018); 0.04 gave the same figures, 0.01 half the gain
    fade_low:        m, 0 for off: fading out of a walk (the walk stopped), a foot whose animated
                     sole is under this counts as one the mocap has down, for `fade_lock`. The
                     playback slows to a halt as the fade goes on and can stop at a phase whose
                     contact labels plant neither foot with both on the floor (the left's plant
                     ended, the right's not begun): unheld, the blend then slid both to the user's
                     feet at 0.6-1.5 m/s for the fade's last 6-8 ticks (`jump_and_kick`, every stop).
                     0.025 (the band the foot-sliding measure weighs, as fade_in_low's); at 0.01 the
                     feet a halting fade left 1-2.5 cm up slid along to the user's (p290's ladder
                     0.148 m/s walking, 0.101 now); 0.04 gained nothing more and raised transitions
    chase_share:     a chasing foot closes its offset by this share of the most that keeps its step
                     within the animated foot's (`chase_step`): at 1, a foot held 20 cm from the
                     user's as a fade out ended, chased as the user lifted it to kick, turned the
                     knee 1.26x faster than either source (measured on `jump_and_kick`, whose stops
                     no longer meet a kick since the verifier bounds A's duration); at 0.5 the
                     chase takes about twice the ticks and no joint outruns its sources
    swing_clearance: m, 0 for off: fading in, a foot the mocap has in the air is kept clear of
                     the floor by the fade's share of the mocap's own clearance, up to this
                     (`swing_floor`). The splice blends the legs' rotations, and the user's
                     planted leg blended with the mocap's swinging one puts the foot lower than
                     either pose weighs: it skimmed the floor under 1 cm at the mocap's 2 m/s for
                     the ticks before the mocap's landing (`straight`'s first fade in: the mocap's
                     sole 2.1 cm up at weight 0.74, the blend's 0.7 cm). Unbounded, the lift
                     followed a mid-swing mocap foot 20 cm up from a fade in's first ticks and
                     turned a knee 1.11x faster than either source (p604's ladder); at 10 cm no
                     joint outran its sources on the 48 runs of docs/sweeps/swing-clearance.toml,
                     and 5 cm keeps half of that as a margin
    release_clear:   m, 0 for off: walking at full weight (a run -> walk crossfade too; not in a
                     fade or an action, nor on a tick the splice jumped: Gait.jumped), the release
                     hold and the glide's arc. A foot the clip lifts is held where it stood while its animated
                     sole is under this (a toe-off lifts before the foot swings), at full weight,
                     while the leg reaches it within unlock_distance; and once it glides back onto
                     the animation its sole is kept up on a 45-degree arc, at most this high
                     (`systems.footlock.glide_rise`). At a fast walk's 1.2-1.4x rate the clip's toe-off
                     slides the lifted foot along the floor at up to 1.9 m/s; unheld it skated
                     there (docs/scenarios.md, "The release hold"). 0.02 is the clips' own plant
                     height (blend.PLANT_HEIGHT), as touch_height's; at 0.025 (the foot-sliding
                     measure's band) the foot caught up so late, with the touch-down lock off,
                     that a knee outran the clips at a seam (1.002x)
    """

    enabled: bool = True
    halflife: float = 0.06
    unlock_distance: float = 0.12
    settle_speed: float = 3.0
    ground: bool = True
    ground_allowance: float = 0.005
    carry_from: float = 0.5
    carry_full: float = 1.0
    straighten_deg: float = 10.0
    heel_rise: bool = True
    grounded: bool = True
    forward_knees: bool = True
    fade_lock: bool = True
    touch_height: float = 0.02
    fade_in_hold: float = 0.25
    fade_in_low: float = 0.025
    fade_low: float = 0.025
    chase_share: float = 0.5
    swing_clearance: float = 0.05
    release_clear: float = 0.02

    def __post_init__(self) -> None:
        if not 0.0 <= self.swing_clearance <= 0.5:
            raise ValueError(f"swing_clearance must be in [0, 0.5] m, not {self.swing_clearance!r}")
        if not 0.0 <= self.release_clear <= 0.1:
            raise ValueError(f"release_clear must be in [0, 0.1] m, not {self.release_clear!r}")
        if not 0.0 <= self.touch_height < 0.05:
            raise ValueError(f"touch_height must be in [0, 0.05) m, not {self.touch_height!r}")
        if not 0.0 <= self.fade_in_hold <= 0.5:
            raise ValueError(f"fade_in_hold must be in [0, 0.5] (a splice weight), not {self.fade_in_hold!r}")
        if not 0.0 <= self.fade_in_low < 0.05:
            raise ValueError(f"fade_in_low must be in [0, 0.05) m, not {self.fade_in_low!r}")
        if not 0.0 <= self.fade_low < 0.05:
            raise ValueError(f"fade_low must be in [0, 0.05) m, not {self.fade_low!r}")
        if not 0.0 < self.chase_share <= 1.0:
            raise ValueError(f"chase_share must be in (0, 1], not {self.chase_share!r}")
        if not 0.0 <= self.straighten_deg <= 180.0:
            raise ValueError(f"straighten_deg must be in [0, 180] degrees, not {self.straighten_deg!r}")
        if not 0.0 <= self.carry_from < self.carry_full:
            raise ValueError(f"carry_from ({self.carry_from}) must be >= 0 and under carry_full "
                             f"({self.carry_full})")


@dataclass(frozen=True)
class SimConfig:
    """All the settings of a simulation."""

    sensor: SensorSettings = field(default_factory=SensorSettings)
    retarget: RetargetSettings = field(default_factory=RetargetSettings)
    contact: ContactSettings = field(default_factory=ContactSettings)
    walk: WalkSettings = field(default_factory=WalkSettings)
    run: RunSettings = field(default_factory=RunSettings)
    splice: SpliceSettings = field(default_factory=SpliceSettings)
    locomotion: LocomotionSettings = field(default_factory=LocomotionSettings)
    footlock: FootLockSettings = field(default_factory=FootLockSettings)
    actions: ActionSettings = field(default_factory=ActionSettings)
    dt: float = 1.0 / 30.0

    def with_overrides(self, table: dict[str, Any], source: str = "<settings>") -> SimConfig:
        """A copy with a nested dict of overrides applied (unknown keys are errors)."""
        return from_dict(table, source, base=self)


def from_dict(table: dict[str, Any], source: str = "<settings>", base: SimConfig | None = None) -> SimConfig:
    """Build a SimConfig from a TOML-like nested table; ScenarioError names the bad key."""
    base = base or SimConfig()
    changes: dict[str, Any] = {}
    names = {f.name: f for f in dataclasses.fields(SimConfig)}
    for key, value in table.items():
        if key not in names:
            raise ScenarioError(source, f"unknown settings section {key!r} (known: {', '.join(names)})")
        current = getattr(base, key)
        if not dataclasses.is_dataclass(current):
            try:
                changes[key] = type(current)(value)
            except (TypeError, ValueError):
                raise ScenarioError(source, f"settings.{key} must be a number, not {value!r}") from None
            continue
        if not isinstance(value, dict):
            raise ScenarioError(source, f"settings.{key} must be a table")
        sub = {f.name: f for f in dataclasses.fields(current)}
        kw = {}
        for k, v in value.items():
            if k not in sub:
                raise ScenarioError(source, f"unknown setting {key}.{k} (known: {', '.join(sub)})")
            old = getattr(current, k)
            if isinstance(old, bool) and not isinstance(v, bool):
                raise ScenarioError(source, f"settings.{key}.{k} must be true or false, not {v!r}")
            if isinstance(old, (int, float)) and not isinstance(old, bool):
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ScenarioError(source, f"settings.{key}.{k} must be a number, not {v!r}")
                v = type(old)(v) if isinstance(old, float) else v
            if isinstance(old, str) and not isinstance(v, str):
                raise ScenarioError(source, f"settings.{key}.{k} must be a string, not {v!r}")
            kw[k] = v
        try:
            changes[key] = dataclasses.replace(current, **kw)
        except (TypeError, ValueError) as e:
            raise ScenarioError(source, f"settings.{key}: {e}") from None
    return dataclasses.replace(base, **changes)
