"""SpliceSystem: the final local pose: the live upper body over (when navigating) the mocap lower
body, blended to the user's speed and in step with the user's landings (paper §3.3, SPEC §3.5).

Reads: Puppet (its legs grounded: Grounding), Navigation, Stepping, Locomotion (last tick's turn
rate, blocked flag and placement frames), Motion.
Writes: Pose (local rotations; root in character space, placed by LocomotionSystem), Gait,
SpliceState.

Each tick while navigating (or fading out): the blend weights of the current lead's examples for
(target speed, turn rate) (eq. 6, clamped to the hull), the playback rate (time scale to reach the
speed, phase-locked to the user's steps), the generic time advance g += dt · rate / D(w) (eq. 8,
9), a new cycle of the other lead at g = 1, the examples sampled at their own frames and blended;
cycle switches and step re-syncs are inertialized, a walk <-> run switch crossfades the two gaits'
blends in step (SpliceSettings.gait_crossfade, sp.mix_blends); transitions to and from puppetry
last as long as the two poses' difference needs (sp.transition_time), and a transition tick whose
step would turn a blended joint faster than the gait's 99th percentile and both its sources' own
speeds is held back (sp.governed_weight). Upper-body joints keep the puppet's rotations exactly.
One-tick lag: the turn rate comes from LocomotionSystem's last tick.
"""

from __future__ import annotations

import copy
import functools
import math

import esper
import numpy as np

from components.gesture import Stepping
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import Pose
from components.character import Character
from components.contact import Contact
from components.puppet import Grounding, Puppet
from components.skeleton import Skeleton
from components.splice import Gait, Motion, SpliceState
from game.clock import Clock
from game.motion import blend, quat, springs
from game.motion import splice as sp
from systems.static import remembered
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.config import SpliceSettings


def _blend(ex: blend.Examples, g: float, w: np.ndarray) -> tuple:
    return blend.sample_blend(ex, g, w)[0]


def _remember_blend(state: SpliceState, last_key: tuple, rot: np.ndarray, prot: np.ndarray,
                    mixing: bool = False) -> None:
    """Keep this tick's blend before its offsets, and whether it continues last tick's: the same
    lead and weights as `last_key` (last tick's track_key; the phase priority keeps one weights
    array per cycle, and _blend_constants' memo on the state holds it, so its id is not reused
    meanwhile), the
    phase not back, and no gait crossfade `mixing` (its weight moves: not the clips' own motion)."""
    key = state.track_key
    state.blend_continues = (not mixing and bool(last_key) and last_key[:2] == key[:2]
                             and key[2] >= last_key[2])
    state.blend, state.blend_pelvis = rot, prot


def _user_step_time(state: SpliceState) -> float:
    """sp.user_step_time of the state's landings and cadence, memoised: they change only at the
    user's landings, so per tick the same arguments come again (a lookup instead of ~5 us). Kept
    with the state (an attribute) while its landings are the same object and the cadence the same:
    the shared cache alone thrashed with hundreds of characters."""
    memo = state.__dict__.get("_step_memo")
    if memo is not None and memo[0] is state.landings and memo[1] == state.cadence:
        return memo[2]
    out = _step_time(tuple(state.landings), float(state.cadence))
    state.__dict__["_step_memo"] = (state.landings, state.cadence, out)
    return out


@functools.lru_cache(maxsize=256)
def _step_time(landings: tuple, cadence: float) -> float:
    return sp.user_step_time(landings, cadence)


def _shown_contacts(body: tuple | None, planted: np.ndarray, state: SpliceState, rotations: np.ndarray,
                    joints: np.ndarray, sampled: tuple) -> np.ndarray:
    """The sampled blend's plants judged on the pose shown (sp.shown_plants) while an
    inertialization offset decays; as sampled where the offsets cannot have lifted a planted foot
    out of tolerance (sp.offset_bound: no FK, which is ~8 us a tick) or without a skeleton to
    measure them on."""
    down = np.asarray(planted).tolist()
    if body is None or not any(down):
        return planted
    sk, feet = body
    chains = remembered("foot chains", (sk, feet, joints), lambda: sp.foot_chains(sk.parents, sk.offsets, feet, joints))
    offsets = state.offset_rot.tolist()
    if all(sp.offset_bound(offsets, state.offset_pos, *chains[f]) <= blend.PLANT_HEIGHT
           for f, on in enumerate(down) if on):
        return planted
    shown = sp.mocap_feet_heights(rotations, sk, joints, feet, state.mocap, state.pelvis_rot, state.pelvis_pos)
    return sp.shown_plants(planted, shown, sp.mocap_feet_heights(rotations, sk, joints, feet, *sampled))


NO_SWING = np.full(2, np.nan)
NO_SWING.flags.writeable = False


def _landing_next(ex, g_next: float, w: np.ndarray, knots: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Gait.landing: the feet the blend plants at g_next (the next tick's phase at this tick's
    rate) and not now; past the cycle's end, at its end (the next cycle's weights are not chosen
    yet, and its landing is the cycle's last row)."""
    return blend.plants_at(ex, min(g_next, 1.0), w, knots) & ~np.asarray(planted, dtype=bool)


def swing_heights(body: tuple, planted: np.ndarray, state: SpliceState, rotations: np.ndarray,
                  joints: np.ndarray) -> np.ndarray:
    """Gait.swing_heights: the foot joints' heights (m) of the mocap pose shown (its offsets
    applied), NaN for the feet its sampled blend plants."""
    sk, feet = body
    h = sp.mocap_feet_heights(rotations, sk, joints, feet, state.mocap, state.pelvis_rot, state.pelvis_pos)
    return np.where(np.asarray(planted, dtype=bool), np.nan, h)


def fade_share(weight: float, start: float) -> float:
    """How far a fade in at `weight` has come from the weight it began at (`start`), 0 to 1: a fade in
    that turned a fade out back begins part of the way, and what it adds must start from zero there."""
    return min(max((weight - start) / max(1.0 - start, 1e-9), 0.0), 1.0)


def grounded(puppet: Puppet, ground: Grounding | None) -> Puppet:
    """The puppet the splice takes: its legs grounded (GroundSystem) where there is grounding, every
    other joint as retargeted (a shallow copy: the puppet's own arrays are not touched)."""
    if ground is None or ground.rotations is None:
        return puppet
    shown = copy.copy(puppet)
    shown.rotations = ground.rotations
    return shown


# the stride warp's halflife (s): a target that changes at each landing moves it smoothly over
# about a step. The walks warp too, and at 0.3 s the cycle after a warped one, which needs no
# warp, lagged its target (steady speed RMSE over the dev replays above the unwarped walks'); at
# 0.1 s `slalom` slid more (docs/scenarios.md, "The walks' stride warped rather than their turns
# mixed"). A child's run once read seams of 1.03 at 0.15 s from the warp's own turn of the hips;
# tests/systems/test_stride.py keeps the run's under 1.
STRIDE_HALFLIFE = 0.15


class SpliceSystem(esper.Processor):
    stage = "splice"

    def __init__(self, settings: SpliceSettings, clock: Clock | None = None) -> None:
        self.settings = settings
        self.clock = clock or Clock()

    def process(self, dt: float) -> None:
        for ent, (puppet, nav, gait, pose, state) in esper.get_components(
                Puppet, Navigation, Gait, Pose, SpliceState):
            motion = esper.try_component(ent, Motion)
            lib = motion.library if motion is not None else None
            stepping = esper.try_component(ent, Stepping)
            loc = esper.try_component(ent, Locomotion)
            sk, char = esper.try_component(ent, Skeleton), esper.try_component(ent, Character)
            self.update(grounded(puppet, esper.try_component(ent, Grounding)), nav, gait, pose, state, lib, stepping,
                        loc, dt, None if sk is None or char is None else (sk, char.feet),
                        esper.try_component(ent, Contact))

    def update(self, puppet: Puppet, nav: Navigation, gait: Gait, pose: Pose, state: SpliceState,
               lib, stepping: Stepping | None, loc: Locomotion | None,
               dt: float, body: tuple | None = None, contact: Contact | None = None) -> None:
        """One tick of a character. body: (Skeleton, feet) to judge the sampled plants on the pose
        shown while an inertialization offset decays (sp.shown_plants); without it they stand.
        contact: the user's (a start's lead and phase count a landing the recogniser has not yet
        made a step: sp.start_landings)."""
        s = self.settings
        blocked = loc is not None and loc.blocked
        navigating = nav.active and lib is not None and bool(lib.spaces) and not blocked
        self._advance_ramp(state, navigating, puppet, lib, loc, dt, gait.gait)
        w_prev = gait.weight
        gait.weight = float(sp.smoothstep(state.ramp))
        gait.landed, gait.landed_t = -1, float("nan")
        gait.swing_heights, gait.swing_share = NO_SWING, 0.0
        pose.root_position = puppet.root_position
        governed = self._govern_fade_end(state, gait, puppet, lib, loc, navigating, w_prev, dt)
        if state.ramp <= 0.0 and not navigating:
            self._puppetry(state, gait, pose, puppet, loc)
            return
        t = self.clock.t
        if nav.active:
            self._follow_user(state, nav, stepping, loc, dt)
        else:
            state.landings = ()
        space = lib.space(nav.gait if navigating else gait.gait)
        last_landing = stepping.last_landing if stepping is not None else np.full(2, np.nan)
        joints = lib.joints
        switched = state.active and space.gait != gait.gait     # walk <-> run on this tick
        fresh = not state.active
        if not state.active:
            if contact is not None:
                last_landing = sp.start_landings(last_landing, contact.in_contact, contact.run_start)
            self._start(state, gait, space, last_landing, t, len(joints))
        elif switched:                                      # keep the phase
            self._switch(state, gait, lib.space(gait.gait), space)
            state.landings = state.landings[-1:]            # the other gait's steps predict nothing
        gait.gait = space.gait

        lead, g = gait.lead, gait.phase
        lead0, g0 = lead, g
        ex = space.examples[lead]
        step = _user_step_time(state)       # NaN until the cadence is known
        w = self._weights(space, lead, state, step, new_cycle=False)
        D, S, knots = self._blend_constants(ex, w, state)
        mixing = state.xfade_from is not None               # a gait crossfade runs (this tick at least)
        alpha = self._crossfade_alpha(state, dt)
        err, horizon = float("nan"), 1.0
        # not on a gait switch's tick: its phase is the old gait's, mapped, and its error against
        # the user's is no news of the new gait's (it asked the demo's run for 25% over the target
        # on that one tick, 3.47 m/s between 1.07 and 2.62): the rate reaches the target there
        if s.step_sync and navigating and not switched:
            # g is the phase shown at the last tick (t - dt): compare it with the user's then
            phi_u = sp.user_phase(state.user_landing, t - dt, step)
            err = sp.phase_error(sp.avatar_phase(lead, g), phi_u)
            horizon = sp.sync_horizon(g, err, s.sync_correction)
        cadence = 1.0 / step if step > 0 else 0.0
        # the rate follows the target itself (the smoothed query only picks the weights); fading
        # out, the last query, and never faster than the last tick: stopping never speeds up
        target = nav.target_speed if navigating else state.speed
        # the stride warp the target asks for at the user's cadence (SpliceSettings.stride_gaits):
        # the step the clip has at the rate the cadence asks for (not this tick's rate, which the
        # phase lock moves for a step or two) taken to the step the target asks for; none over a
        # gait crossfade, whose root covers the mixed step. The rate is then chosen for the warped
        # clip's speed, so the phase lock keeps the user's cadence: held to the unwarped clip's, a
        # target below it held the rate under the cadence (issue 5's phase, pooled over the 16
        # real recordings, went from 1.0 to 1.4 frames)
        nominal = min(max(cadence * D, 1.0 / s.max_time_scale), s.max_time_scale) if cadence > 0 else 1.0
        k_goal = self._stride_goal(space.gait, target if navigating and not mixing else 0.0, nominal * S)
        rate = sp.playback_rate(target, S * k_goal, D, cadence, err, max_time_scale=s.max_time_scale,
                                sync_band=s.sync_band, horizon=horizon, sync=s.step_sync and navigating,
                                priority=s.sync_priority, phase_band=s.phase_band,
                                chosen_for_step=not state.by_speed)
        if navigating:
            state.fade_rate = rate
        else:
            rate = self._fading_rate(state, rate)
        g_new = g + dt * rate / max(D, 1e-6)
        # the heading frames at g: last tick's sample when it was taken for this cycle and blend
        same = state.track is not None and state.track_key == (lead, id(w), round(g, 12))
        track_a = state.track if same else blend.sample_track(ex, g, knots)
        g_new, keep_root = self._landing_timing(state, stepping, nav, lead, g, g_new, step, navigating)
        if g_new >= 1.0:                                     # the other foot lands: its cycle starts
            gait.landed = 1 - lead
            gait.landed_t = t - dt + dt * (1.0 - g) / max(g_new - g, 1e-9)
            d1, y1 = blend.track_delta(track_a, blend.sample_track(ex, 1.0, knots), w)
            lead2, g2 = 1 - lead, g_new - 1.0
            ex2 = space.examples[lead2]
            w2 = self._weights(space, lead2, state, step)
            knots = blend.knots_for(ex2, w2)
            d2, y2 = blend.track_delta(blend.sample_track(ex2, 0.0, knots), blend.sample_track(ex2, g2, knots), w2)
            delta, yaw = blend.compose_deltas(d1, y1, d2, y2)
            self._inertialize(state, self._shown(state, ex, lead, g_new, w, alpha),
                              self._shown(state, ex2, lead2, g2, w2, alpha))
            lead, g, ex, w = lead2, g2, ex2, w2
        else:
            g = g_new
            delta = None        # from the final sample's heading frames (below) unless a re-sync comes
        natural = (lead, g)
        lead, g, ex, w, knots, motion = self._resync(
            state, gait, nav, space, step, alpha, t, (navigating, not switched and not mixing), (lead0, g0),
            (lead, g, ex, w, knots), track_a, None if delta is None else (delta, yaw))
        gait.jumped = fresh or switched or (lead, g) != natural
        if motion is not None:
            delta, yaw = motion
        sample, state.track = blend.sample_blend(ex, g, w, knots)
        rot, prot, ppos, planted = self._mix(state, sample, lead, g, alpha)
        last_key, state.track_key = state.track_key, (lead, id(w), round(g, 12))
        _remember_blend(state, last_key, rot, prot, mixing)
        # a held or slowed landing: the root goes on as on the tick before (the speed does not dip);
        # else from the same heading frames blend.sample_track(ex, g, knots) gives, unless set above
        # (a gait crossfade's: the new gait's path, as long as the mix's step)
        ratio = self._length_ratio(state, lead, D * S, alpha)
        k = self._stride(state, k_goal, dt)
        if keep_root:            # (last tick's root motion: its stride warp in it already)
            delta, yaw = np.array(gait.root_delta, dtype=float), float(gait.yaw_delta)
        else:
            delta, yaw = blend.track_delta(track_a, state.track, w) if delta is None else (delta, yaw)
            delta = delta * ratio if alpha < 1.0 else delta
            # by the weight, as FootLockSystem warps the blended legs: the root's share of the
            # mocap's step and the stance foot's go back by the same factor, so it stands still
            delta = delta * (1.0 + (k - 1.0) * gait.weight) if k != 1.0 else delta
        gait.lead, gait.phase, gait.weights = lead, g, w
        gait.crossfade = state.xfade_from.gait if state.xfade_from is not None else ""
        gait.root_delta, gait.yaw_delta = delta, yaw
        gait.rate, gait.clip_speed, gait.phase_error = rate, rate * S * ratio * k, err
        gait.stride = k
        gait.plants = planted
        gait.landing = _landing_next(ex, g + dt * rate / max(D, 1e-6), w, knots, planted)
        state.mocap, state.pelvis_rot, state.pelvis_pos = springs.decay_and_apply(   # (the offsets in place)
            state.offset_rot, state.offset_vel, state.offset_pos, state.offset_pos_vel,
            s.inertialization_halflife, dt, rot, prot, ppos)
        gait.contacts = _shown_contacts(body, planted, state, puppet.rotations, joints, (rot, prot, ppos))
        if body is not None and navigating and 0.0 < gait.weight < 1.0:     # a fade in
            gait.swing_heights = swing_heights(body, planted, state, puppet.rotations, joints)
            gait.swing_share = fade_share(gait.weight, state.fade_in_from)
        gait.pelvis_rotation, gait.pelvis_position = state.pelvis_rot, state.pelvis_pos
        if navigating and state.ramp_s == 0.0:      # a fade in's first pose: time it
            state.ramp_s = self._transition_time(puppet, state, lib, loc, gait.gait)
        self._govern(state, gait, puppet, lib, loc, w_prev, rate, dt, done=governed)
        self._remember(state, gait, puppet, loc)
        mocap = np.array(puppet.rotations, dtype=float)
        mocap[joints] = state.mocap
        if gait.weight >= 1.0:                  # splice_pose's result then: the legs from mocap
            pose.rotations = mocap
        else:
            legs = np.zeros(len(mocap), dtype=bool)
            legs[joints] = True
            pose.rotations = sp.splice_pose(puppet.rotations, mocap, legs, gait.weight)

    # -- helpers -------------------------------------------------------------------------------------
    def _resync(self, state: SpliceState, gait: Gait, nav: Navigation, space: sp.BlendSpace, step: float,
                alpha: float, t: float, flags: tuple[bool, bool], before: tuple, cycle: tuple, track_a,
                motion: tuple | None) -> tuple:
        """Step sync's re-syncs on this tick: a user landing more than resync_error out of phase
        restarts the cycle led by that foot (inertialized), unless the avatar is a step off (or
        nearly: swap_error) in a gait of swap_gaits on a steady tick (no gait switch or crossfade):
        that one waits for the avatar's legs to pass each other (state.swap, sp.legs_pass) and
        swaps them there. `flags`: (navigating, steady); `before`: last tick's
        (lead, g); `cycle`: this tick's (lead, g, examples, weights, knots); `motion`: this tick's
        (root delta, yaw) where already taken, else None. Returns the cycle and motion, changed by a
        re-sync (the root's motion this tick then taken from the old cycle up to g)."""
        s = self.settings
        lead, g, ex, w, knots = cycle
        navigating, steady = flags
        swapping = navigating and steady and s.step_sync and s.swap_error > 0.0 and space.gait in s.swap_gaits
        if s.step_sync and navigating and nav.landed >= 0:
            e = sp.phase_error(sp.avatar_phase(lead, g), float(nav.landed))
            state.swap = swapping and abs(e) > s.resync_error and abs(e) >= s.swap_error
            if abs(e) > s.resync_error and not state.swap:
                gait.landed, gait.landed_t = nav.landed, t
                return self._jump(state, space, step, alpha, cycle, track_a, motion, nav.landed, 0.0)
        state.swap = state.swap and swapping
        if state.swap and lead == before[0] and sp.legs_pass(before[1], g, float(knots[1])):
            # the swap that waited: to the user's phase now, unless the phase lock has closed the
            # error meanwhile
            state.swap = False
            phi_u = sp.user_phase(state.user_landing, t, step)
            if math.isfinite(phi_u) and abs(sp.phase_error(sp.avatar_phase(lead, g), phi_u)) > s.resync_error:
                lead_u, g_u = sp.swap_phase(phi_u)
                # the new cycle started at the user's landing of its lead (as a start's does): the
                # landing that ends it waits for the user's next one of the other foot (sp.hold_landing)
                state.landed_at, state.held = float(state.user_landing[lead_u]), 0
                return self._jump(state, space, step, alpha, cycle, track_a, motion, lead_u, g_u)
        return lead, g, ex, w, knots, motion

    def _jump(self, state: SpliceState, space: sp.BlendSpace, step: float, alpha: float, cycle: tuple, track_a,
              motion: tuple | None, lead_n: int, g_n: float) -> tuple:
        """A re-sync's jump from this tick's `cycle` (lead, g, examples, weights, knots) to phase g_n
        of the cycle led by lead_n, inertialized. Returns the new cycle and this tick's (root delta,
        yaw): the old cycle's up to g (`motion`, when already taken)."""
        lead, g, ex, w, knots = cycle
        if motion is None:
            motion = blend.track_delta(track_a, blend.sample_track(ex, g, knots), w)
        exn = space.examples[lead_n]
        wn = self._weights(space, lead_n, state, step)
        self._inertialize(state, self._shown(state, ex, lead, g, w, alpha),
                          self._shown(state, exn, lead_n, g_n, wn, alpha))
        return lead_n, g_n, exn, wn, blend.knots_for(exn, wn), motion

    def _landing_timing(self, state: SpliceState, stepping: Stepping | None, nav: Navigation, lead: int,
                        g: float, g_new: float, step: float, navigating: bool) -> tuple[float, bool]:
        """(g_new, keep_root) for a tick on which the avatar would land the other foot (g_new >= 1):
        a foot the user has not landed yet is held, the tick playing half the way left to the
        landing (sp.hold_landing, sp.held_phase, SpliceSettings.landing_hold); a foot the user
        lands on this tick lands at the tick itself, g_new = 1 (sp.lands_with_user,
        SpliceSettings.land_with_user). Either way the root goes on as on the tick before."""
        s = self.settings
        if not (g_new >= 1.0 and s.step_sync and navigating and stepping is not None):
            return g_new, False
        if sp.hold_landing(float(stepping.last_landing[1 - lead]), state.landed_at, step, state.held,
                           s.landing_hold):
            state.held += 1
            return sp.held_phase(g), True
        if s.land_with_user and sp.lands_with_user(g_new, nav.landed, 1 - lead):
            return 1.0, True
        return g_new, False

    def _follow_user(self, state: SpliceState, nav: Navigation, stepping: Stepping | None,
                     loc: Locomotion | None, dt: float) -> None:
        """While navigating: the blend query follows the target, and the user's landings of this tick
        go into the step prediction and the phase lock's estimate."""
        s = self.settings
        # the query follows the target with a halflife: the target changes in steps at the
        # user's landings, and eq. 6's weights must not jump halfway through a cycle
        goal_speed, goal_turn = float(nav.target_speed), float(loc.turn_rate) if loc is not None else 0.0
        if not state.active:
            state.speed, state.turn, state.query_vel = goal_speed, goal_turn, np.zeros(2)
        v_speed, v_turn = state.query_vel.tolist()     # two floats: spring_to's values, no NumPy calls
        state.speed, v_speed = springs.spring_to_float(state.speed, v_speed, goal_speed, s.query_halflife, dt)
        state.turn, v_turn = springs.spring_to_float(state.turn, v_turn, goal_turn, s.query_halflife, dt)
        state.query_vel = np.array([v_speed, v_turn])
        state.cadence = nav.cadence
        state.goal = goal_speed
        if nav.landed >= 0 and stepping is not None and math.isfinite(stepping.last_landing[nav.landed]):
            t_landed = float(stepping.last_landing[nav.landed])
            if state.active:        # the phase lock's estimate of the user's landings
                state.user_landing = sp.filter_landing(
                    state.user_landing, nav.landed, t_landed, _user_step_time(state),
                    s.landing_gain)
            state.landings = (*state.landings, t_landed)[-sp.LANDINGS_KEPT:]

    @staticmethod
    def _blend_constants(ex: blend.Examples, w: np.ndarray, state: SpliceState) -> tuple[float, float, np.ndarray]:
        """(D(w), S(w), knots) of the blend w of examples ex. The "phase" priority keeps one weight
        array for a whole cycle, so these are kept while the same array comes again: on the
        character's state (its last two blends; holding the arrays, so their ids cannot be reused
        by others meanwhile), not in a cache shared by every character (one of 256 entries
        thrashed beyond ~250 walking characters, each tick then ~10 us of knots again)."""
        memo = state.__dict__.get("_constants") or ()
        for hit in memo:
            if hit[0] is w and hit[1] is ex:
                return hit[2]
        out = (float(w @ ex.duration), float(w @ ex.speed), blend.knots_for(ex, w))
        state.__dict__["_constants"] = ((w, ex, out), *memo[:1])
        return out

    def _weights(self, space: sp.BlendSpace, lead: int, state: SpliceState, step_time: float = float("nan"),
                 new_cycle: bool = True) -> np.ndarray:
        """Blend weights by the sync priority: "speed": for the (smoothed) target speed, every tick
        (eq. 6 is continuous in it); "phase": once per cycle, for the step length that gives the
        target speed at the user's step time (a discrete choice, so never changed halfway through
        a cycle, not even when the step time becomes known or is forgotten as walking fades out:
        that jump, mid-stance, spun the Bandai hips at 1.9x the mocap's 99th percentile); by
        speed while the user's step time is unknown.

        The phase priority's choice is for the target as it stands (state.goal), not the smoothed
        query: the target changes at the user's landing, a tick or two before the avatar's cycle
        starts, when the spring (halflife 0.15 s) has covered a median 4% (Bandai) to 13% (default
        clips) of the change, so each step was walked for the step before's target.
        Where the target moves from step to step (performer seed 3's first detected steps take
        0.57-0.73 s, and the Bandai target goes 0.85, 1.02, 0.76, 1.02, 1.18 m/s), Bandai was
        tracked to 0.101 m/s RMSE straight and 0.109 curved from 1 s of walking; now 0.072, 0.095."""
        s = self.settings
        if s.sync_priority == "phase" and s.step_sync:
            n = len(space.examples[lead])
            if not new_cycle and state.weights is not None and len(state.weights) == n:
                return state.weights
            if step_time > 0:
                state.weights = space.query_step_length(lead, state.goal * step_time, state.turn, step_time,
                                                        min_stride=s.shortest_stride(space.gait))[0]
                state.by_speed = False
                return state.weights
        state.weights = space.query(lead, state.speed, state.turn)[0]
        state.by_speed = True
        return state.weights

    def _start(self, state: SpliceState, gait: Gait, space: sp.BlendSpace, last_landing: np.ndarray,
               t: float, n_joints: int) -> None:
        """Start the mocap at the user's phase: the foot that landed last leads, at g from the time
        since that landing, at most the blend's own lift-off (k_1): walking starts when the user's
        other foot lifts (the "lift" start rule) or lands ("landing": then the time since is ~0)."""
        lead = int(np.nanargmax(last_landing)) if np.any(np.isfinite(last_landing)) else 0
        ex = space.examples[lead]
        w = self._weights(space, lead, state)
        D = float(w @ ex.duration)
        lift = float(blend.knots_for(ex, w)[1])
        since = t - last_landing[lead] if np.isfinite(last_landing[lead]) else 0.0
        gait.lead, gait.phase = lead, float(np.clip(since / max(D, 1e-6), 0.0, lift))
        gait.gait = space.gait
        state.active, state.xfade_from = True, None
        # the cycle starts at the user's last landing of the lead: the first landing may be held
        # for the other foot like any other (sp.hold_landing)
        state.landed_at, state.held, state.swap = float(last_landing[lead]), 0, False
        state.user_landing = np.array(last_landing, dtype=float)
        state.offset_rot = np.zeros((n_joints + 1, 3))
        state.offset_vel = np.zeros((n_joints + 1, 3))
        state.offset_pos, state.offset_pos_vel = np.zeros(3), np.zeros(3)

    def _switch(self, state: SpliceState, gait: Gait, old: sp.BlendSpace | None, new: sp.BlendSpace) -> None:
        """A walk <-> run switch at the phase shown (the lead and g kept): the old gait's blend
        crossfades into the new one's over gait_crossfade, both at one generic time (the pose
        shown goes on as it was: the crossfade starts from the old gait); with no crossfade the
        new one comes at once, inertialized. A switch back during a crossfade turns it round."""
        if old is None:
            return
        lead, g, T = gait.lead, gait.phase, self.settings.gait_crossfade
        w0 = gait.weights if gait.weights is not None and len(gait.weights) == len(old.examples[lead]) else None
        w0 = old.query(lead, state.speed, state.turn)[0] if w0 is None else w0
        src = self._shown(state, old.examples[lead], lead, g, w0, self._alpha(state))
        back = state.xfade_from is new
        w1 = self._weights(new, lead, state)
        if T > 0:
            state.xfade_t = max(T - state.xfade_t, 0.0) if back else 0.0
            state.xfade_from, state.xfade_weights = old, [None, None]
            state.xfade_weights[lead] = w0
            state.xfade_speed = float(w0 @ old.examples[lead].speed)
        else:
            state.xfade_from = None
        self._inertialize(state, src, self._shown(state, new.examples[lead], lead, g, w1, self._alpha(state)))

    def _alpha(self, state: SpliceState) -> float:
        """The new gait's weight in the gait crossfade under way (1: none)."""
        if state.xfade_from is None:
            return 1.0
        return float(sp.smoothstep(state.xfade_t / self.settings.gait_crossfade))

    def _stride_goal(self, gait: str, target: float, clip_speed: float) -> float:
        """The stride warp the target asks for (sp.stride_scale of the target and the cycle's root
        speed `clip_speed`) for a gait of SpliceSettings.stride_gaits; 1 otherwise, and without a
        target (fading out: the stride goes back to the clip's own as the legs go to the user's)."""
        shortest = self.settings.shortest_stride(gait)
        if not (target > 0.0 and shortest < 1.0):
            return 1.0
        return sp.stride_scale(target, clip_speed, shortest)

    @staticmethod
    def _stride(state: SpliceState, goal: float, dt: float) -> float:
        """This tick's stride warp (SpliceState.stride): toward `goal` with STRIDE_HALFLIFE. Smoothed
        because the target changes in steps at the user's landings, and a step in the warp would
        move a swinging foot by a few cm in a tick."""
        if goal == 1.0 and state.stride == 1.0:
            return 1.0
        state.stride, state.stride_vel = springs.spring_to_float(state.stride, state.stride_vel, goal,
                                                                 STRIDE_HALFLIFE, dt)
        if goal == 1.0 and abs(state.stride - 1.0) < 1e-6:
            state.stride, state.stride_vel = 1.0, 0.0
        return state.stride

    def _crossfade_alpha(self, state: SpliceState, dt: float) -> float:
        """The gait crossfade one tick on: the new gait's weight this tick (1 once it is over)."""
        if state.xfade_from is None:
            return 1.0
        state.xfade_t += dt
        alpha = self._alpha(state)
        if alpha >= 1.0:
            state.xfade_from = None
        return alpha

    def _old_weights(self, state: SpliceState, lead: int) -> np.ndarray:
        """The crossfade's old gait's blend weights for `lead`: as it played at the switch, and for
        the other lead, when its cycle comes, eq. 6's for the speed those were for."""
        w = state.xfade_weights[lead]
        if w is None:
            w = state.xfade_weights[lead] = state.xfade_from.query(lead, state.xfade_speed, state.turn)[0]
        return w

    def _length_ratio(self, state: SpliceState, lead: int, length: float, alpha: float) -> float:
        """sp.crossfade_length_ratio of the old gait's step (its blend for `lead`) and the new
        one's, `length` (m), while a gait crossfade runs (alpha < 1); 1 otherwise."""
        if alpha >= 1.0:
            return 1.0
        w = self._old_weights(state, lead)
        ex = state.xfade_from.examples[lead]
        return sp.crossfade_length_ratio(float(w @ ex.speed) * float(w @ ex.duration), length, alpha)

    def _shown(self, state: SpliceState, ex: blend.Examples, lead: int, g: float, w: np.ndarray,
               alpha: float) -> tuple:
        """The blend shown at (lead, g): the playing gait's blend w of ex, mixed with the old
        gait's while a crossfade runs (sp.mix_blends)."""
        return self._mix(state, _blend(ex, g, w), lead, g, alpha)

    def _mix(self, state: SpliceState, sample: tuple, lead: int, g: float, alpha: float) -> tuple:
        """A blend `sample` of the playing gait at (lead, g), mixed as `_shown` says (alpha < 1: a
        crossfade runs; `_alpha` is 1 whenever none does)."""
        if alpha >= 1.0:
            return sample
        old = _blend(state.xfade_from.examples[lead], g, self._old_weights(state, lead))
        return sp.mix_blends(old, sample, alpha)

    def _advance_ramp(self, state: SpliceState, navigating: bool, puppet: Puppet, lib, loc: Locomotion | None,
                      dt: float, gait: str) -> None:
        """The transition ramp one tick on, toward 1 while navigating, else 0, over the time of the
        transition under way: a fade in is timed on its first pose (update, below), a fade out as
        it starts (sp.transition_time)."""
        begins = False
        if navigating:
            begins = state.fading or state.ramp <= 0.0
            if begins:
                state.ramp_s, state.held_s = 0.0, 0.0
            state.fading = False
        elif not state.fading and state.active and state.mocap is not None and lib is not None:
            state.fading = True
            state.ramp_s = self._transition_time(puppet, state, lib, loc, gait)
            state.fade_t, state.held_s = (1.0 - state.ramp) * self._ramp_time(state), 0.0
        if state.fading:
            state.fade_t += dt
        state.ramp = sp.transition_ramp(state.ramp, navigating, dt, self._ramp_time(state))
        if navigating and begins:    # (its first tick's weight: what the fade in adds starts from 0 there)
            state.fade_in_from = float(sp.smoothstep(state.ramp))

    @staticmethod
    def _rows(lib, rotations: np.ndarray, frame: float, mocap: np.ndarray | None = None,
              pelvis: np.ndarray | None = None, heading: float = 0.0, weight: float = 0.0) -> tuple:
        """The blended joints of a transition (the legs' locals, the pelvis's world rotation): the
        puppet's rows (rotations placed by `frame`), the mocap's (placed by `heading`; None where
        there is none) and the output's at `weight` between them."""
        p = np.concatenate([rotations[lib.joints], quat.mul(quat.from_yaw(frame), rotations[0])[None]], axis=0)
        if mocap is None:
            return p, None, p
        m = np.concatenate([mocap, quat.mul(quat.from_yaw(heading), pelvis)[None]], axis=0)
        out = p if weight <= 0.0 else m if weight >= 1.0 else quat.slerp(p, m, weight)
        return p, m, out

    @staticmethod
    def _remember(state: SpliceState, gait: Gait, puppet: Puppet, loc: Locomotion | None,
                  mocap: bool = True) -> None:
        """What the governor compares the next tick with: this tick's puppet and output (as
        references: the arrays are replaced each tick, never changed); without `mocap`, the
        puppet's alone (puppetry: the last mocap pose is stale)."""
        frame, heading = (loc.frame_yaw, loc.heading) if loc is not None else (0.0, 0.0)
        state.last = (puppet.rotations, frame, state.mocap if mocap else None, state.pelvis_rot, heading,
                      gait.weight if mocap else 0.0)
        if gait.landed >= 0:            # the avatar landed this tick: the next swing may wait again
            state.landed_at, state.held = gait.landed_t, 0

    @staticmethod
    def _puppetry(state: SpliceState, gait: Gait, pose: Pose, puppet: Puppet, loc: Locomotion | None) -> None:
        """No mocap: the pose is the puppet's (and the governor's last output)."""
        state.active, state.xfade_from, state.swap = False, None, False
        state.track_key, state.blend_continues = (), False
        gait.gait, gait.root_delta, gait.yaw_delta, gait.clip_speed = "", np.zeros(3), 0.0, 0.0
        gait.crossfade, gait.stride, state.stride, state.stride_vel = "", 1.0, 1.0, 0.0
        gait.plants = gait.contacts = gait.landing = np.zeros(2, dtype=bool)
        gait.phase_error, gait.jumped = float("nan"), False
        pose.rotations = puppet.rotations
        SpliceSystem._remember(state, gait, puppet, loc, mocap=False)

    def _govern_fade_end(self, state: SpliceState, gait: Gait, puppet: Puppet, lib, loc: Locomotion | None,
                         navigating: bool, w_prev: float, dt: float) -> bool:
        """The fade's last step, to puppetry, held like any other (against last tick's mocap pose);
        whether it was governed."""
        if navigating or state.ramp > 0.0 or not state.active or w_prev <= 0.0:
            return False
        return self._govern(state, gait, puppet, lib, loc, w_prev, gait.rate, dt)

    def _govern(self, state: SpliceState, gait: Gait, puppet: Puppet, lib, loc: Locomotion | None,
                w_prev: float, rate: float, dt: float, done: bool = False) -> bool:
        """The transition's weight this tick held back where the ramp's would turn a blended joint
        faster than the gait's own 99th percentile (at the playback rate) and the puppet's and the
        mocap's own speeds (sp.governed_weight); the ramp then goes on from the weight shown.
        Whether it was governed (a transition tick with the governor on; `done`: already, this
        tick)."""
        if done:
            return True
        if gait.weight in (0.0, 1.0):
            state.held_s = 0.0
        if not self.settings.transition_governor or gait.weight == w_prev:
            return False
        if state.last is None or state.held_s >= self.settings.transition_hold_s:   # held enough: it goes on
            return True
        prev_puppet, prev_mocap, prev_out = self._rows(lib, *state.last)
        frame, heading = (loc.frame_yaw, loc.heading) if loc is not None else (0.0, 0.0)
        turn = abs(loc.turn_rate) if loc is not None else 0.0
        now, m, _ = self._rows(lib, puppet.rotations, frame, state.mocap, state.pelvis_rot, heading)
        # each source's own speed this tick: the blend is held only where it would outrun both
        step = max(dt, 1e-9)
        bound = np.maximum(lib.reference(gait.gait) * max(rate, 1.0), quat.angle_between(prev_puppet, now) / step)
        if prev_mocap is not None:
            bound = np.maximum(bound, quat.angle_between(prev_mocap, m) / step)
        bound[-1] += turn
        w = sp.governed_weight(w_prev, gait.weight, prev_out, now, m, bound, dt)
        state.held_s += dt * (1.0 - (w - w_prev) / (gait.weight - w_prev))
        if w != gait.weight:
            gait.weight = w
            state.ramp = sp.smoothstep_inverse(w)
        return True

    def _ramp_time(self, state: SpliceState) -> float:
        """The time (s) the transition under way takes: its own (ramp_s), at least the shortest."""
        return max(state.ramp_s, self.settings.transition_s)

    def _fading_rate(self, state: SpliceState, rate: float) -> float:
        """Fading out: never faster than when the fade began, and slowing to a halt over the
        shortest transition time even when the legs take longer to settle (so the character stops
        as promptly as with a fixed fade: a lost user stops it within 0.5 s)."""
        s = self.settings
        gone = state.fade_t / s.transition_s
        return min(rate, state.fade_rate) * float(sp.smoothstep(max(0.0, 1.0 - gone)))

    def _transition_time(self, puppet: Puppet, state: SpliceState, lib, loc: Locomotion | None, gait: str) -> float:
        """sp.transition_time of the puppet's legs and pelvis (placed in the puppet's frame) and
        the mocap's (in the walking frame) as they are now."""
        s = self.settings
        frame, heading = (loc.frame_yaw, loc.heading) if loc is not None else (0.0, 0.0)
        a, b, _ = self._rows(lib, puppet.rotations, frame, state.mocap, state.pelvis_rot, heading)
        return sp.transition_time(a, b, lib.reference(gait), s.transition_s, s.transition_max_s)

    @staticmethod
    def _inertialize(state: SpliceState, src: tuple, dst: tuple) -> None:
        """Keep the output continuous across a jump from pose src to pose dst (rotations (Jl, 4),
        pelvis rotation (4,), pelvis position (3,)): the offsets absorb the difference and decay."""
        q_src = springs.apply_rotation_offset(state.offset_rot, np.concatenate([src[0], src[1][None]], axis=0))
        q_dst = np.concatenate([dst[0], dst[1][None]], axis=0)
        state.offset_rot = springs.rotation_offset(q_src, q_dst)
        state.offset_pos = state.offset_pos + src[2] - dst[2]
