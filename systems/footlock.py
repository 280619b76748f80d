"""FootLockSystem: the last pose step: forward kinematics, then the stance feet held where they
landed by two-bone IK on the legs, into GlobalPose.

Reads: Pose (world), Skeleton, Character, Gait (the mocap's stance feet and the splice weight), Contact
(the user's, for the fades), Action (whether one plays).
Writes: GlobalPose (the only writer), FootLock.

A foot locks when the mocap has it down (Gait.plants, with the lower body mostly from mocap),
or on the walk's tick before that plant (Gait.landing) when it is already coming down onto
the ground (its sole under settings.touch_height: `touching`), and slower than `settle_speed`:
its anchor is where it is at that instant, so locking starts without a jump. While locked, the
leg (hip, knee) is solved so the foot joint keeps the anchor's ground position (its height
follows the animation, so the heel still rises), the foot keeping its animated world rotation.
An anchor further than `unlock_distance` from the animated foot (a sharp turn, an inertialized
switch) is dragged after it by the excess, so the leg never stretches; one that would straighten
the knee rises at the heel instead (`heel_rise`; where raising cannot reach, it yields toward
the animation: `reach_limit`). The foot is released when the mocap lifts it: the lock's weight then
springs to zero with the halflife, so the foot glides back onto the animation (no pop); it locks
again in its next stance. Walking at full weight, not on a tick the splice jumped (Gait.jumped;
settings.release_clear), a released foot is first held where it stood until its animated sole
clears the clips' plant height (a toe-off lifts before it swings), and one that glides all the
same keeps its sole up on a 45-degree arc (`glide_rise`).
A released foot the animation takes away fast (a run's toe-off: carry_from, carry_full) carries
its anchor along, so it does not lag the animation and snap the leg after it.

The same lock grounds the puppet upstream (systems.ground.GroundSystem, settings.grounded): the
feet the user has on the ground held where they landed, in the puppet's own space, before the
splice blends the puppet's legs. Here, with the lower body mostly the puppet's (the splice's
fades, settings.fade_lock), only the feet both the mocap and the user have down lock, and one
still held as the fade out ends stays held until the user lifts it, then chases the puppet's foot
as grounding's do (`lock_mode`); every other released foot is carried.

Fading in (settings.swing_clearance), a foot the mocap has in the air is first lifted, by the
same IK, to at least the fade's share of the mocap's own height over the floor (`swing_floor`):
the blend of the user's planted leg with the mocap's swinging one otherwise skims the floor.

The ground contact (settings.ground), locked or not: a foot whose sole (the foot joint less the
character's sole_height) the animation puts below the ground (the shipped run's heel strikes
dip 2.2 cm under its stance, which re-grounding (blend.ground_offset) puts on the floor, and a
gait switch's inertialization adds to it) has its target raised onto
`ik.soft_floor` and its leg solved by the same IK: the knee bends to absorb the landing. Soles on
or above the ground are untouched, and the lift eases in from zero, so it never pops.
"""

from __future__ import annotations

import esper
import numpy as np

from components.action import Action
from components.character import Character
from components.contact import Contact
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose, Pose
from components.skeleton import Skeleton
from components.splice import FootLock, Gait
from game.config import FootLockSettings
from game.motion import ik, kernels, kinematics, springs


GROUND_PLANE = np.array([1.0, 0.0, 1.0])     # keeps a vector's horizontal (x, z) part


def reach_limit(target: np.ndarray, anim: np.ndarray, anchor: np.ndarray, hips: np.ndarray,
                thigh: np.ndarray, shin: np.ndarray, straighten: float | np.ndarray,
                lift: bool | np.ndarray = False, held: bool | np.ndarray = False) -> tuple[np.ndarray, np.ndarray]:
    """(target, anchor) with every leg's target (..., 3) pulled horizontally toward its animated
    foot `anim` just enough that the leg (hip `hips`, bone lengths `thigh`, `shin` (...,)) keeps
    its knee bent at least `straighten` (rad), or the animation's own bend where that is less;
    the anchor moves with it (the lock yields rather than pin the leg straight). Where `lift`
    (..., bool), a target the leg cannot reach is raised instead, straight up to where it can
    (its ground position kept: the hip rose from a foot still held down, as in a bounce the
    contacts missed, and the foot leaves the ground rather than slide on it); pulled only where
    even that is too far. So is a `held` foot (..., bool: locked this tick,
    FootLockSettings.heel_rise): late in a stance the body has moved on from the foot, and its
    heel rises rather than the foot skate after the body.

    A knee bent by b puts the foot at sqrt(thigh^2 + shin^2 + 2 thigh shin cos b) from the hip; the
    pull s in [0, 1] along (anim - target), horizontal, is the first root of |u + s v| = that
    distance (at s = 1 the target is at the animation's own distance, so a root exists)."""
    u = target - hips
    v = (anim - target) * GROUND_PLANE
    d_max2 = reach2(anim, hips, thigh, shin, straighten)
    a = np.sum(v * v, axis=-1)
    b = 2.0 * np.sum(u * v, axis=-1)
    c = np.sum(u * u, axis=-1) - d_max2
    root = (-b - np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))) / np.maximum(2.0 * a, 1e-12)
    h2 = u[..., 0] ** 2 + u[..., 2] ** 2
    raise_ = (np.asarray(lift, dtype=bool) | np.asarray(held, dtype=bool)) & (c > 0.0) & (h2 < d_max2)
    pull = np.where((c > 0.0) & (a > 1e-12) & ~raise_, np.clip(root, 0.0, 1.0), 0.0)[..., None]
    out = target + pull * v
    out[..., 1] = np.where(raise_, np.maximum(out[..., 1], hips[..., 1] - np.sqrt(np.maximum(d_max2 - h2, 0.0))),
                           out[..., 1])
    return out, anchor + pull * (anim - anchor) * GROUND_PLANE


def reach2(anim: np.ndarray, hips: np.ndarray, thigh, shin, straighten) -> np.ndarray:
    """(...,) the squared distance from the hip at which a leg (bone lengths `thigh`, `shin`) keeps
    its knee bent at least `straighten` (rad), or the animation's own bend (its foot `anim`) where
    that is less: how far a lock may hold the foot (`reach_limit`)."""
    l1, l2 = np.asarray(thigh, dtype=float), np.asarray(shin, dtype=float)
    d_a2 = np.sum((anim - hips) ** 2, axis=-1)
    bend = np.arccos(np.clip((d_a2 - l1 * l1 - l2 * l2) / np.maximum(2.0 * l1 * l2, 1e-12), -1.0, 1.0))
    return np.maximum(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(np.minimum(bend, straighten)), d_a2)


def glide_rise(offset, weight, clear) -> np.ndarray:
    """(...,) how high (m) a released foot's sole is kept while it glides back onto the animation
    (walking, FootLockSettings.release_clear): the shorter of the way it has come and the way left
    (its held `offset`, m, times 1 - `weight` and `weight`, the lock's), up to `clear`: a 45-degree
    arc from where it stood onto the animated foot, none at either end. Gliding at floor level (the
    clip's toe-off at a fast walk's 1.4x rate, the animation itself up to 3 m/s there) it skated."""
    w = np.asarray(weight, dtype=float)
    return np.minimum(clear, np.asarray(offset, dtype=float) * np.minimum(w, 1.0 - w))


def raised_sole(anim_y: np.ndarray, sole, rise) -> np.ndarray:
    """(...,) the foot joint's height with its sole (anim_y less `sole`) raised to `rise` (m) over
    the floor: by the rise itself where the sole is below the floor (the soft floor's dip is
    kept), not at all where it is already higher (so no rise of 0 floors a foot)."""
    h = np.asarray(anim_y, dtype=float) - np.asarray(sole, dtype=float)
    return anim_y + np.maximum(0.0, np.asarray(rise, dtype=float) - np.maximum(h, 0.0))


def swing_floor(swing_heights: np.ndarray, sole_height, share: float, clearance: float) -> np.ndarray:
    """(2,) the lowest foot-joint height (m) a fade in's blended foot is shown at: where the mocap has
    the foot in the air (`swing_heights`, Gait's: foot joints over the ground), its sole `share` of
    the mocap's sole height over the floor, that height taken up to `clearance`
    (FootLockSettings.swing_clearance); -inf elsewhere (NaN there: a planted foot, or no fade in).

    The splice blends the legs' rotations, and the user's planted leg blended with the mocap's
    swinging one is not a leg part of the way up: its foot comes out lower than the weights would
    put it (FootLockSettings.swing_clearance), and it skims the floor at the mocap's speed for the
    ticks before the mocap's landing. The floor is the sole heights' own blend with the user's foot
    down, (1 - s) * 0 + s * the mocap's, the clearance bounded: continuous in the fade's share
    (none at its start, the mocap's own at its end) and at the mocap's lift-off and landing (its
    sole on the floor there), and never more than `clearance` up, so it only lifts a foot off the
    floor and never follows a swing up."""
    sole = np.asarray(sole_height, dtype=float)
    h = np.asarray(swing_heights, dtype=float)
    return np.where(np.isfinite(h), sole + share * np.clip(h - sole, 0.0, clearance), -np.inf)


def foot_lock_update(lock: FootLock, contacts: np.ndarray, anim: np.ndarray, dt: float,
                     settings: FootLockSettings, sole_height: np.ndarray | None = None,
                     carried: np.ndarray | None = None, reach: tuple | None = None,
                     chase: np.ndarray | None = None, share=None,
                     release: tuple | None = None) -> tuple[FootLock, np.ndarray]:
    """Pure: the new lock state and the (2, 3) foot targets, from the stance feet `contacts` (2,)
    (the mocap's; the user's in grounded puppetry) and the animated foot joint positions `anim`
    (2, 3); or of C characters at once (a FootLock of (C, 2) arrays, contacts (C, 2), anim (C, 2, 3)).

    A stance foot locks once it is slower than settle_speed, at the position it has then, so the
    lock starts without a jump; it is held while the stance lasts, and released when it ends (a
    released foot the animation takes away faster than carry_from carries its anchor along, in
    full from carry_full, so the weight blends out only the offset it held at release; a slower
    one is held where it stood). An anchor more
    than unlock_distance from the animated foot is dragged after it (by the excess), so the leg
    never has to stretch. The lock holds the foot's ground position; its height follows the
    animation (the heel still rises before toe-off). With `sole_height` ((2,) or (C, 2): the feet's
    rest heights over their soles) and settings.ground, a target whose sole is below the ground is
    raised onto ik.soft_floor.
    `carried` ((2,) or (C, 2) bool): released feet carried in full whatever their speed.
    `chase` ((2,) or (C, 2) bool): released feet chase the animation instead (grounded puppetry):
    the anchor moves with the animated foot and closes the offset it holds as fast as keeps the
    foot shown no faster than the animated one (`chase_step`), so it reaches the user's foot
    without a pop, its leg moving as the user's; the lock's weight stays 1 meanwhile, and once
    caught up the foot simply follows. `share` (a float, or per foot (2,) or (C, 2)): of the
    closing move (`chase_step`), default settings.chase_share.
    `reach` (hips (..., 2, 3), thigh and shin lengths (..., 2), and optionally the knee bend (rad)
    below which no lock straightens a leg, (..., 2) or a float, default settings.straighten_deg,
    and whether an unreachable target is raised rather than pulled, (..., 2) bool): the lock
    yields rather than straighten a knee below it (or the animation's bend, if less: `reach_limit`).
    `release` ((clear, sole), (2,) or (C, 2) m each: FootLockSettings.release_clear per foot, 0
    where off, and the feet's sole heights): the release hold, a foot released at full weight whose
    animated sole is still under `clear` held where it stood (at full weight, the spring not started)
    while the leg reaches it (with `reach`) within unlock_distance; and once it glides, its sole kept
    up on `glide_rise`'s arc.
    """
    contacts = np.asarray(contacts, dtype=bool)
    seen = np.isfinite(lock.previous).all(axis=-1)
    prev = np.where(seen[..., None], lock.previous, anim)
    base = np.where(seen[..., None], lock.anchor, anim)       # before its first tick a lock is at the animation
    lock = FootLock(lock.locked, base, lock.weight, lock.velocity, lock.previous, lock.spent)
    step = anim - prev
    speed = np.linalg.norm(step[..., [0, 2]], axis=-1) / max(dt, 1e-6)
    start = contacts & ~lock.locked & ~lock.spent & (speed < settings.settle_speed)
    locked = contacts & (lock.locked | start)
    anchor = np.where(start[..., None], anim, lock.anchor)
    chasing = ~locked & (np.zeros_like(locked) if chase is None else np.asarray(chase, dtype=bool))
    keep = np.zeros_like(locked)
    if release is not None:         # the release hold: where it stood until the animated sole clears
        clear, rsole = (np.asarray(a, dtype=float) for a in release)
        keep = (~locked & ~chasing & (np.asarray(lock.weight) >= 1.0) & (np.asarray(lock.velocity) == 0.0)
                & (clear > 0.0) & (anim[..., 1] - rsole < clear)
                & (np.sum(((lock.anchor - anim) * GROUND_PLANE) ** 2, axis=-1) <= settings.unlock_distance ** 2))
        if reach is not None and keep.any():    # (not where holding it would straighten the knee)
            bend = reach[3] if len(reach) > 3 else np.radians(settings.straighten_deg)
            stood = lock.anchor.copy()
            stood[..., 1] = anim[..., 1]
            keep &= np.sum((stood - reach[0]) ** 2, axis=-1) <= reach2(anim, reach[0], reach[1], reach[2], bend)
    # a released foot leaving fast carries its anchor with it (settings.carry_from, carry_full):
    # what the weight then blends out is the offset held at release, not the way back to where
    # it stood
    lo, hi = settings.carry_from, settings.carry_full
    carry = np.clip((speed - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
    if carried is not None:
        carry = np.where(carried, 1.0, carry)
    carry = carry * ~locked * ~chasing * ~keep
    anchor = anchor + step * GROUND_PLANE * carry[..., None]
    # a chasing foot moves with the animated one and closes the offset it holds by as much as keeps
    # its own (horizontal) step within the animation's (3-D) step this tick: never faster than the
    # user's foot, and the leg moves as the user's does, the offset shrinking as the foot moves
    anchor = anchor + step * GROUND_PLANE * chasing[..., None]
    share = settings.chase_share if share is None else share
    anchor = anchor + chase_step(anchor - anim, step, share) * chasing[..., None]
    # an anchor left further than unlock_distance behind is dragged along (by the excess only):
    # the leg never stretches, and the foot slides only as much as the animation insists. Not a
    # grounded foot the user has down: the user's foot is where it was (the puppet's has wandered
    # off with the sensor, or the contacts missed a step); held, its leg reaches or is raised
    # (reach_limit), and its chase begins when the user lifts it
    d = (anchor - anim) * GROUND_PLANE
    dist = np.linalg.norm(d, axis=-1)
    grounded = np.zeros_like(locked) if chase is None else np.asarray(chase, dtype=bool)
    excess = np.maximum(dist - settings.unlock_distance, 0.0) / np.maximum(dist, 1e-9) * ~(locked & grounded)
    anchor = anchor - d * excess[..., None]
    held = locked & lock.locked
    spent = contacts & (lock.spent | (lock.locked & ~locked))
    # held and chasing feet stay at 1; new locks start at 1 (anchor == animation); released ones decay to 0
    w_dec, v_dec = springs.decay_spring(lock.weight, lock.velocity, settings.halflife, dt)
    weight = np.where(locked | chasing | keep, 1.0, np.clip(w_dec, 0.0, 1.0))
    velocity = np.where(locked | held | chasing | keep, 0.0, v_dec)
    target = anim + (anchor - anim) * weight[..., None] * GROUND_PLANE
    if release is not None:         # the glide's arc
        gliding = (clear > 0.0) & ~locked & ~chasing & ~keep & (weight < 1.0)
        rise = glide_rise(np.linalg.norm(((anchor - anim) * GROUND_PLANE), axis=-1), weight, clear)
        target[..., 1] = np.where(gliding, raised_sole(anim[..., 1], rsole, rise), target[..., 1])
    if reach is not None:
        bend = reach[3] if len(reach) > 3 else np.radians(settings.straighten_deg)
        target, anchor = reach_limit(target, anim, anchor, *reach[:3], bend, reach[4] if len(reach) > 4 else False,
                                     held=locked & settings.heel_rise)
    if sole_height is not None and settings.ground:
        sole = np.asarray(sole_height, dtype=float)
        target[..., 1] = sole + ik.soft_floor(target[..., 1] - sole, settings.ground_allowance)
    return FootLock(locked, anchor, weight, velocity, anim.copy(), spent), target


def chase_step(offset: np.ndarray, step: np.ndarray, share: float = 1.0) -> np.ndarray:
    """(..., 3) the horizontal move that closes a chasing foot's `offset` (its anchor less the
    animated foot, (..., 3), already carried by the animation's `step`) the most while the foot's
    own step this tick (step's horizontal part plus the move) stays within |step| (3-D): the
    largest c with |step_h + c u| <= |step|, u the unit vector against the offset, times `share`
    (FootLockSettings.chase_share), at most the offset's length (the root of a quadratic;
    |step| >= |step_h|, so it is real)."""
    o = offset * GROUND_PLANE
    d = np.linalg.norm(o, axis=-1)
    u = -o / np.maximum(d, 1e-12)[..., None]
    a = step * GROUND_PLANE
    au = np.sum(a * u, axis=-1)
    room = np.sum(step * step, axis=-1) - np.sum(a * a, axis=-1)
    c = np.clip((-au + np.sqrt(np.maximum(au * au + room, 0.0))) * share, 0.0, d)
    return u * c[..., None]


def fading_stance(plants: np.ndarray, sole: np.ndarray, fade_low: float) -> np.ndarray:
    """Pure: (2,) bool, the feet the mocap has down fading out of a walk (FootLockSettings.fade_low):
    its plants (Gait.plants), and the feet whose animated sole `sole` (2,) (m over the floor) is
    under fade_low (none at 0). The halting playback can freeze at a phase whose labels plant
    neither foot with both on the floor."""
    with np.errstate(invalid="ignore"):
        return np.asarray(plants, dtype=bool) | (np.asarray(sole, dtype=float) < fade_low)


def near_floor(anim: np.ndarray, sole_height, height: float) -> np.ndarray:
    """Pure: (2,) bool, the animated feet (foot joints `anim` (2, 3)) whose sole (less `sole_height`)
    is under `height` m over the floor (FootLockSettings.fade_in_low); none at 0 (off), a sole sunk
    below the floor included."""
    if height <= 0.0:
        return NO_FEET
    with np.errstate(invalid="ignore"):
        return np.asarray(anim, dtype=float)[:, 1] - np.asarray(sole_height, dtype=float) < height


def held_where_it_was(lock: FootLock, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pure: the lock's (locked, anchor) with each foot of `held` (2,) bool that is not locked yet
    (nor spent this stance) locked where the animation had it on the last tick (lock.previous;
    none before a first tick). A lock otherwise starts where the foot is on this tick, and the
    tick's own step (up to 2.6 cm on a fade in's first tick, the Kinect moving the user's foot)
    is not held."""
    new = (np.asarray(held, dtype=bool) & ~np.asarray(lock.locked, dtype=bool) & ~np.asarray(lock.spent, dtype=bool)
           & np.isfinite(lock.previous).all(axis=-1))
    if not new.any():
        return lock.locked, lock.anchor
    return np.asarray(lock.locked, dtype=bool) | new, np.where(new[:, None], lock.previous, lock.anchor)


NO_FEET = np.zeros(2, dtype=bool)
BOTH_FEET = np.ones(2, dtype=bool)
CAUGHT_UP = 1e-3        # m: a chasing foot this close to its animation has caught up


def lock_mode(weight: float, plants: np.ndarray, user: np.ndarray, lock: FootLock,
              settings: FootLockSettings, acting: bool = False,
              fading_in: bool = False, low: np.ndarray = NO_FEET) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pure: (contacts, carried, chase), (2,) bool each, of one character's feet for
    `foot_lock_update`, from the splice weight, the mocap's stance feet `plants` (Gait.plants),
    the user's `user` (Contact.in_contact) and its lock.

    - Lower body mostly the mocap's (weight > 0.5): the mocap's stance feet lock; released ones
      are carried by their speed (settings.carry_from, carry_full).
    - Fading (0 < weight <= 0.5, settings.fade_lock): the feet both sources have down lock (the
      puppet's planted foot moves with the character's root as the walk starts, and the blend
      drifts from the mocap's landing toward the puppet's as it ends: held, it does neither).
      Fading in (`fading_in`: navigating) up to settings.fade_in_hold, every foot the user has
      down locks, and every foot `low` (2,) bool, the shown sole within settings.fade_in_low of
      the floor: the pose is still nearly the user's, the mocap's swing of a foot the user stands
      on moved it along the floor, and so did the Kinect's of a foot the user is landing or lifting.
    - Not walking (weight 0), grounded: a foot still locked from the fade stays locked while the
      user has it down (the puppet's own, grounded upstream, is elsewhere: letting go would slide
      the foot there); no new lock starts (GroundSystem grounds the puppet).
    - While an action plays over the pose (`acting`), none of the two above: the legs are its
      clip's (a kick's or a jump's feet are not the ones the user stands on).
    - Below weight 0.5 the held feet are the user's as grounding's are (`chase` set): never
      dragged after the animated foot (the blend's drifts toward the puppet's, the user's has not
      moved), raised where the leg cannot reach. Not walking, a foot released from them that
      still holds an offset chases the animation (never faster than it moves) until it has caught
      up; every other released foot is carried in full (the lower body is the puppet's, its feet
      the user's: a stance anchor means nothing), its lock's weight decaying as before. Fading,
      every released foot is carried: a chase's leg, solved by IK, turns faster than either
      source does, and the fade's joints are held to them (Bandai's fade in read 2.1x).
    """
    s = settings
    plants, user = np.asarray(plants, dtype=bool), np.asarray(user, dtype=bool)
    if not s.enabled:
        return NO_FEET, BOTH_FEET, NO_FEET
    if weight > 0.5:
        return plants, NO_FEET, NO_FEET
    if not s.fade_lock or acting:
        return NO_FEET, BOTH_FEET, NO_FEET
    if weight > 0.0:
        held = user | np.asarray(low, dtype=bool) if fading_in and weight <= s.fade_in_hold else plants & user
        return held, ~held, held
    locked = np.asarray(lock.locked, dtype=bool)
    if not s.grounded or not (locked.any() or (np.asarray(lock.weight) > 1e-4).any()):
        return NO_FEET, BOTH_FEET, NO_FEET          # (puppetry's every tick: nothing held or left to close)
    held = locked & user
    offset = np.linalg.norm((lock.anchor - lock.previous)[..., [0, 2]], axis=-1)    # (NaN before a first tick)
    behind = ~held & (np.asarray(lock.weight) > 1e-4) & (offset > CAUGHT_UP)
    return held, ~held & ~behind, behind | held


SINKING = 1e-4          # m a tick: a foot lower than last tick by more than this is coming down


def touching(anim: np.ndarray, previous: np.ndarray, sole_height, touch_height: float) -> np.ndarray:
    """(2,) bool: the animated feet (their foot joints `anim` (2, 3), last tick's `previous`)
    touching down: the sole (foot joint less `sole_height`) under `touch_height` and coming down
    (lower than last tick by SINKING: a foot standing still is not landing, however the rounding
    goes). FootLockSystem locks such a foot on the tick before the mocap's plant (Gait.landing)."""
    sole = anim[:, 1] - np.asarray(sole_height, dtype=float)
    with np.errstate(invalid="ignore"):
        return (sole < touch_height) & (previous[:, 1] - anim[:, 1] > SINKING)


def stride_targets(feet: np.ndarray, centre: np.ndarray, forward: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Each foot (..., 2, 3) moved along the ground direction `forward` (..., 3, unit) so that it is
    `scale` (...,) times as far ahead of (or behind) `centre` (..., 3, or one per foot; the pelvis)
    as it was: the
    legs' half of the splice's stride warp (game.motion.splice.stride_scale), whose root covers
    `scale` x the clip's step. Height and sideways placement are kept.

    About the pelvis, not each hip: a stance foot goes back from the pelvis at the root's speed,
    so scaled with it that foot stands exactly still; from a hip, which swings about the pelvis
    as it turns, it would move by (scale - 1) x the hip's swing."""
    f = np.asarray(forward, dtype=float)[..., None, :]
    along = np.add.reduce((feet - centre) * f, axis=-1, keepdims=True)      # (np.sum's sum, without its wrapper)
    return feet + (np.asarray(scale, dtype=float)[..., None, None] - 1.0) * along * f


def _stacked(arrays: list[np.ndarray]) -> np.ndarray:
    """np.array(arrays) with the characters' batch axis; for one character a view with that axis
    (no copy: kernels.foot_lock only reads its inputs)."""
    return arrays[0][None] if len(arrays) == 1 else np.array(arrays)


class FootLockSystem(esper.Processor):
    stage = "footlock"

    def __init__(self, settings: FootLockSettings | None = None) -> None:
        self.settings = settings or FootLockSettings()
        self._below: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._legs: dict[tuple[int, int], tuple] = {}
        self._leg_batches: dict[tuple, tuple] = {}
        self._offsets: dict[int, tuple] = {}     # skeleton id: (skel, offsets, parents, {n: local_pos})
        self._clear = (np.zeros(2), np.full(2, self.settings.release_clear))    # (off, on): read only

    def _subtrees(self, skel: Skeleton, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(joints, foot side) of every joint strictly below each foot (static, once per skeleton)."""
        key = id(skel)
        if key not in self._below:
            side = np.full(len(skel), -1)
            for k, f in enumerate(feet):
                side[f] = k
            for j in range(1, len(skel)):           # once per skeleton
                if side[j] < 0 and side[skel.parents[j]] >= 0:
                    side[j] = side[skel.parents[j]]
            side[feet] = -1
            below = np.flatnonzero(side >= 0)
            self._below[key] = (below, side[below])
        return self._below[key]

    def process(self, dt: float) -> None:
        groups: dict[int, list] = {}
        for ent, (skel, pose, gpose) in esper.get_components(Skeleton, Pose, GlobalPose):
            groups.setdefault(id(skel), []).append((ent, skel, pose, gpose))
        for rows in groups.values():          # characters sharing a skeleton: one FK, one lock update
            self._process_group(rows, dt)

    def _process_group(self, rows: list, dt: float) -> None:
        s = self.settings
        skel = rows[0][1]
        offsets = self._offsets.get(id(skel))
        if offsets is None or offsets[0] is not skel:       # (the entry holds skel: its id stays its own)
            offsets = self._offsets[id(skel)] = (skel, np.asarray(skel.offsets, dtype=float),
                                                 np.asarray(skel.parents, dtype=np.int64), {})
        local_pos = offsets[3].get(len(rows))
        if local_pos is None:       # the rest offsets of len(rows) characters, kept: only the roots change
            local_pos = offsets[3][len(rows)] = np.empty((len(rows), *offsets[1].shape))
            local_pos[:] = offsets[1]
        local_pos[:, 0] = [pose.root_position for _, _, pose, _ in rows]
        local_rot = np.array([pose.rotations for _, _, pose, _ in rows], dtype=float)
        if kernels.AVAILABLE and local_rot.shape[1] > 0:
            # kinematics.forward's kernel call on arrays already in its shape (it copies its inputs,
            # so the kept local_pos is never handed out), without its checks and reshapes
            g_rot, g_pos = kernels.forward(local_rot, local_pos, offsets[2])
        else:
            g_rot, g_pos = kinematics.forward(local_rot, local_pos.copy(), skel.parents, skel.levels)
        gaits = [esper.try_component(ent, Gait) for ent, *_ in rows]      # (the warp's and the lock's)
        self._warp_strides(rows, gaits, skel, g_rot, g_pos)
        self._lift_swings(rows, gaits, skel, g_rot, g_pos)
        out = [(g_rot[k], g_pos[k]) for k in range(len(rows))]
        if s.enabled or s.ground:
            locking, modes = [], []
            for k, (ent, _, _, _) in enumerate(rows):
                lock = esper.try_component(ent, FootLock)
                if lock is None:
                    continue
                char = esper.component_for_entity(ent, Character)
                contacts, mode = self._mode(ent, lock, gaits[k], g_pos[k, char.feet], char.sole_height)
                locking.append((k, lock, char, contacts))
                modes.append(mode)
            if locking:
                self.lock_feet(locking, skel, g_rot, g_pos, out, dt, *(list(m) for m in zip(*modes, strict=True)))
        for (_, _, _, gpose), (rot, pos) in zip(rows, out, strict=True):
            gpose.rotations, gpose.positions = rot, pos

    def _warp_strides(self, rows: list, gaits: list, skel: Skeleton, g_rot: np.ndarray, g_pos: np.ndarray) -> None:
        """The legs of every character whose splice warps its stride (Gait.stride, by its weight:
        the puppet's legs are not warped) solved onto `stride_targets` by two-bone IK, in place,
        before the lock: the lock then holds the warped stance feet, which stand still."""
        warped, chars, forward, scale = [], [], [], []
        for k, ((ent, *_), gait) in enumerate(zip(rows, gaits, strict=True)):
            if gait is None or gait.stride == 1.0 or gait.weight <= 0.0:
                continue
            loc = esper.try_component(ent, Locomotion)
            heading = loc.heading if loc is not None else 0.0
            warped.append(k)
            chars.append(esper.component_for_entity(ent, Character))
            forward.append((np.sin(heading), 0.0, np.cos(heading)))
            scale.append(1.0 + (gait.stride - 1.0) * gait.weight)
        if warped:
            self._place_rows(skel, g_rot, g_pos, warped, chars, lambda anim: stride_targets(
                anim, g_pos[warped, 0][:, None], np.array(forward, dtype=float), np.array(scale, dtype=float)))

    def _lift_swings(self, rows: list, gaits: list, skel: Skeleton, g_rot: np.ndarray, g_pos: np.ndarray) -> None:
        """On a fade in's ticks, the legs of every character with a blended foot below its `swing_floor`
        solved up onto it by two-bone IK, in place, before the lock (its ground position kept)."""
        if self.settings.swing_clearance <= 0.0:
            return
        lifted, chars, floors = [], [], []
        for k, ((ent, *_), gait) in enumerate(zip(rows, gaits, strict=True)):
            if gait is None or gait.swing_share <= 0.0 or not np.isfinite(gait.swing_heights).any():
                continue
            action = esper.try_component(ent, Action)
            if action is not None and action.weight > 0.0:      # an action's clip plays over the legs
                continue
            char = esper.component_for_entity(ent, Character)
            floor = swing_floor(gait.swing_heights, char.sole_height, gait.swing_share, self.settings.swing_clearance)
            if (g_pos[k, char.feet, 1] < floor).any():
                lifted.append(k)
                chars.append(char)
                floors.append(floor)
        if lifted:
            def onto_floor(anim: np.ndarray) -> np.ndarray:
                target = anim.copy()
                target[..., 1] = np.maximum(anim[..., 1], np.array(floors, dtype=float))
                return target
            self._place_rows(skel, g_rot, g_pos, lifted, chars, onto_floor)

    def _place_rows(self, skel: Skeleton, g_rot: np.ndarray, g_pos: np.ndarray, rows: list[int],
                    chars: list[Character], targets) -> None:
        """The legs of the characters at `rows` of the batch solved by two-bone IK onto
        targets(their feet's positions (R, 2, 3)), in place: one compiled call for all of them
        (kernels.place_legs_rows), else ik.place_legs each."""
        if kernels.AVAILABLE:
            hips, knees, feet, knee_off, foot_off, _, below, side = self._leg_batch(skel, chars)
            at = np.array(rows, dtype=np.int64)
            kernels.place_legs_rows(g_rot, g_pos, at, hips, knees, feet, knee_off, foot_off,
                                    np.ascontiguousarray(targets(g_pos[at[:, None], feet]), dtype=float), below, side)
            return
        anim = np.array([g_pos[k, char.feet] for k, char in zip(rows, chars, strict=True)])
        target = targets(anim)
        for i, (k, char) in enumerate(zip(rows, chars, strict=True)):
            below, side = self._subtrees(skel, char.feet)
            g_rot[k], g_pos[k] = ik.place_legs(g_rot[k], g_pos[k], skel.parents[char.knees], char.knees, char.feet,
                                               skel.offsets, target[i], below, side)

    def _mode(self, ent: int, lock: FootLock, gait: Gait | None, anim: np.ndarray,
              sole_height) -> tuple[np.ndarray, tuple]:
        """(contacts, (carried, chase, straighten, share, clear)) of one character this tick
        (`lock_mode` of its splice weight, the mocap's and the user's stance feet and its lock;
        `share` (2,) of a chase's closing move; `clear` (2,) m, the release hold's and the glide
        arc's height, 0 where they are off)."""
        s = self.settings
        user, acting = NO_FEET, False
        if gait is None or gait.weight <= 0.5:      # (above it lock_mode reads neither: walking's ticks skip them)
            contact, action = esper.try_component(ent, Contact), esper.try_component(ent, Action)
            user = np.asarray(contact.in_contact, dtype=bool) if contact is not None else NO_FEET
            acting = action is not None and action.weight > 0.0
        # fading (in or out) only: a walking tick's lock reads no navigation
        nav = esper.try_component(ent, Navigation) if gait is not None and gait.weight < 1.0 else None
        if gait is None:
            contacts, carried, chase = lock_mode(0.0, NO_FEET, user, lock, s, acting)
        else:
            plants = gait.plants
            if s.fade_low > 0.0 and 0.0 < gait.weight < 1.0 and gait.gait == "walk":
                if nav is not None and not nav.active:              # fading out: the walk has stopped
                    plants = fading_stance(plants, anim[:, 1] - np.asarray(sole_height, dtype=float), s.fade_low)
            fading_in = nav is not None and nav.active
            holding = fading_in and 0.0 < gait.weight <= s.fade_in_hold
            low = near_floor(anim, sole_height, s.fade_in_low) if holding else NO_FEET
            contacts, carried, chase = lock_mode(gait.weight, plants, user, lock, s, acting, fading_in, low)
            if holding:         # (with an action playing, or fade_lock off, the contacts hold nothing)
                lock.locked, lock.anchor = held_where_it_was(lock, contacts)
            # the touch-down lock: a walking foot coming down, on the tick before its plant (a
            # walk <-> run crossfade's mixed foot dips and rises again; the run is left as it was)
            if (gait.weight > 0.5 and s.touch_height > 0.0 and gait.gait == "walk" and not gait.crossfade
                    and gait.landing.any()):
                contacts = contacts | (touching(anim, lock.previous, sole_height, s.touch_height) & gait.landing)
        # a chasing foot closes its offset only while the user has the foot up: on the ground, the
        # puppet's foot all but still, the closing move would slide it a centimetre or so a second
        # the release hold and the glide's arc: walking (or crossfading into the walk) at full weight,
        # not through a fade or an action, nor on a tick the splice jumped: a re-sync's
        # inertialization slides the mocap's foot along the floor, and the hold held it back and
        # then let it go at the spring's speed (a knee 1.3x the clips' at p106_19's re-sync)
        release = (s.release_clear > 0.0 and gait is not None and gait.weight >= 1.0 and gait.gait == "walk"
                   and not gait.jumped)
        if release:
            action = esper.try_component(ent, Action)
            release = action is None or action.weight <= 0.0
        clear = self._clear[release]
        return contacts, (carried, chase, np.radians(s.straighten_deg), s.chase_share * ~user, clear)

    def lock_feet(self, locking: list, skel: Skeleton, g_rot: np.ndarray, g_pos: np.ndarray, out: list,
                  dt: float, carried: list | None = None, chase: list | None = None,
                  straighten: list | None = None, share: list | float | None = None,
                  clear: list | None = None, ground: bool | None = None) -> None:
        """The lock update of every locking character at once (foot_lock_update over (L, 2)), then
        the legs of those with a lock in force or a sole lifted off the ground's soft floor solved
        onto their targets (ik.place_legs). Per locking character: `carried`, (2,) bool, released
        feet carried in full; `chase`, (2,) bool, released feet chasing the animation (grounded
        puppetry); `straighten`, the knee bend (rad) below which a lock yields (default
        settings.straighten_deg); `share`, (2,) or one for all, of a chase's closing move (default
        settings.chase_share). `ground`: the ground contact (default settings.ground)."""
        s = self.settings
        fields = ("locked", "anchor", "weight", "velocity", "previous", "spent")
        n = len(locking)
        carry = np.array(carried, dtype=bool) if carried is not None else np.zeros((n, 2), dtype=bool)
        chasing = np.array(chase, dtype=bool) if chase is not None else np.zeros((n, 2), dtype=bool)
        bend = (np.array(straighten, dtype=float) if straighten is not None
                else np.full(n, np.radians(s.straighten_deg)))
        ground = s.ground if ground is None else ground
        shares = np.empty((n, 2))     # (an assignment broadcasts a float or n rows at a tenth of broadcast_to's cost)
        shares[:] = np.asarray(s.chase_share if share is None else share, dtype=float)
        clears = np.array(clear, dtype=float) if clear is not None else np.zeros((n, 2))
        if kernels.AVAILABLE:                  # the same step in one compiled call (kernels.foot_lock)
            if len(locking) == 1:               # _stacked of one: each array with the batch axis
                lock, c = locking[0][1], locking[0][3]
                batch = FootLock(lock.locked[None], lock.anchor[None], lock.weight[None], lock.velocity[None],
                                 lock.previous[None], lock.spent[None])
                contacts = np.asarray(c, dtype=bool)[None]
            else:
                batch = FootLock(*(_stacked([getattr(lock, f) for _, lock, _, _ in locking]) for f in fields))
                contacts = _stacked([np.asarray(c, dtype=bool) for *_, c in locking])
            self._lock_feet_compiled(locking, skel, g_rot, g_pos, out, dt, batch, contacts, carry, chasing, bend,
                                     ground, shares, clears)
            return
        batch = FootLock(*(np.array([getattr(lock, f) for _, lock, _, _ in locking]) for f in fields))
        contacts = np.array([c for *_, c in locking], dtype=bool)
        anim = np.array([g_pos[k, char.feet] for k, _, char, _ in locking])
        sole = np.array([np.asarray(char.sole_height, dtype=float) for _, _, char, _ in locking])
        legs = [self._leg_arrays(skel, char) for _, _, char, _ in locking]    # hips, ..., bone lengths
        hips = np.array([g_pos[k, leg[0]] for (k, *_), leg in zip(locking, legs, strict=True)])
        thigh = np.array([leg[8] for leg in legs])
        shin = np.array([leg[9] for leg in legs])
        lift = chasing.any(axis=-1, keepdims=True) & np.ones((1, 2), dtype=bool)       # grounded characters
        new, target = foot_lock_update(batch, contacts, anim, dt, s, sole if ground else None, carry,
                                       (hips, thigh, shin, bend[:, None], lift), chasing, shares, (clears, sole))
        weight_on = ((new.weight > 1e-4) | (target[..., 1] > anim[..., 1])).any(axis=-1).tolist()
        for i, (k, lock, char, _) in enumerate(locking):
            lock.locked, lock.anchor, lock.weight = new.locked[i], new.anchor[i], new.weight[i]
            lock.velocity, lock.previous, lock.spent = new.velocity[i], new.previous[i], new.spent[i]
            if weight_on[i]:
                feet, knees = char.feet, char.knees
                below, side = self._subtrees(skel, feet)
                out[k] = ik.place_legs(g_rot[k], g_pos[k], skel.parents[knees], knees, feet, skel.offsets, target[i],
                                       below, side)

    def _lock_feet_compiled(self, locking: list, skel: Skeleton, g_rot: np.ndarray, g_pos: np.ndarray, out: list,
                            dt: float, batch: FootLock, contacts: np.ndarray, carried: np.ndarray, chase: np.ndarray,
                            straighten: np.ndarray, ground: bool, share: np.ndarray, clear: np.ndarray) -> None:
        """`lock_feet` by kernels.foot_lock: foot_lock_update and ik.place_legs of every locking
        character in one call (tests/motion/test_kernels.py checks it against them)."""
        s = self.settings
        rows = [k for k, *_ in locking]
        hips, knees, feet, knee_off, foot_off, sole, below, side = self._leg_batch(
            skel, [char for _, _, char, _ in locking])
        if rows != list(range(len(g_pos))):       # (the kernel copies what it is given: all, as they are)
            g_rot, g_pos = g_rot[rows], g_pos[rows]
        rot, pos, *state = kernels.foot_lock(
            g_rot, g_pos, hips, knees, feet, knee_off, foot_off, below, side,
            batch.locked, batch.anchor, batch.weight, batch.velocity, batch.previous, batch.spent,
            contacts, float(dt), float(s.settle_speed), float(s.unlock_distance), float(s.halflife),
            sole, bool(ground), float(s.ground_allowance), float(s.carry_from), float(s.carry_full), carried,
            chase, np.ascontiguousarray(straighten, dtype=float), share, bool(s.heel_rise), clear)
        locked, anchor, weight, velocity, previous, spent = state
        for i, (k, lock, _, _) in enumerate(locking):
            lock.locked, lock.anchor, lock.weight = locked[i], anchor[i], weight[i]
            lock.velocity, lock.previous, lock.spent = velocity[i], previous[i], spent[i]
            out[k] = (rot[i], pos[i])

    def _leg_batch(self, skel: Skeleton, chars: list[Character]) -> tuple:
        """The static leg arrays of these characters stacked for the kernel (hips, knees, feet, knee
        offsets, foot offsets, sole heights: (C, 2) and (C, 2, 3)) and the skeleton's below/side: made once per
        skeleton and set of characters (the entry holds them, so their ids stay theirs)."""
        key = (id(skel), *map(id, chars))
        hit = self._leg_batches.get(key)
        if hit is None or hit[0] is not skel or any(a is not b for a, b in zip(hit[1], chars, strict=True)):
            if len(self._leg_batches) >= 64:
                self._leg_batches.clear()
            legs = [self._leg_arrays(skel, char) for char in chars]
            arrays = (*(np.array([leg[i] for leg in legs]) for i in range(6)), legs[0][6], legs[0][7])
            hit = self._leg_batches[key] = (skel, list(chars), arrays)
        return hit[2]

    def _leg_arrays(self, skel: Skeleton, char: Character) -> tuple:
        """The static leg arrays kernels.foot_lock reads, made once per skeleton and character:
        hips, knees, feet (int64), the knees' and feet's rest offsets, the feet's sole heights, the
        joints below the feet and which foot each follows; then the thigh and shin lengths (2,)."""
        key = (id(skel), id(char))
        if key not in self._legs:
            knees, feet = np.asarray(char.knees, dtype=np.int64), np.asarray(char.feet, dtype=np.int64)
            offsets = np.asarray(skel.offsets, dtype=float)
            below, side = self._subtrees(skel, char.feet)
            self._legs[key] = (np.asarray(skel.parents, dtype=np.int64)[knees], knees, feet, offsets[knees],
                               offsets[feet], np.asarray(char.sole_height, dtype=float).reshape(2),
                               below.astype(np.int64), side.astype(np.int64),
                               np.linalg.norm(offsets[knees], axis=-1), np.linalg.norm(offsets[feet], axis=-1))
        return self._legs[key]
