"""Moving the character in the ground plane (paper §3.3.3): heading, speed, displacement.

Glossary:
    heading    the direction the character walks (yaw about +Y; 0 faces +Z)
    facing     the user's body angle relative to facing the sensor (Fig. 7), smoothed
    frame_yaw  the yaw that carries the puppet (character space) into the level:
               the puppet shows the user's own facing, so heading = frame_yaw + facing
"""

from __future__ import annotations

import math

import numpy as np

from game.motion import quat
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Sequence

LN2 = float(np.log(2.0))


def wrap_angle(a: float) -> float:
    """Into (-pi, pi]."""
    return float((a + math.pi) % (2.0 * math.pi) - math.pi)


def smooth_angle(current: float, target: float, dt: float, halflife: float) -> float:
    """Exponential approach along the shorter way round (frame-rate independent)."""
    d = wrap_angle(target - current)
    return wrap_angle(current + d * (1.0 - 2.0 ** (-dt / max(halflife, 1e-6))))


def reject_facing_flip(followed: float, raw: float, flip_for: float, dt: float, max_step: float,
                       accept_after: float) -> tuple[float, float]:
    """(the body angle to follow, how long a jump has lasted) for a new body angle `raw` (rad).

    A person turns at most a few rad/s (~0.2 rad a 30 Hz frame); a jump of more than `max_step`
    from the angle followed so far is the tracker flipping front and back (NiTE's 180 degree
    confusion), so the old angle is kept, unless the new one lasts `accept_after` seconds (then it
    is the user's: tracking came back with the user turned). A non-finite angle is ignored."""
    if not math.isfinite(raw):
        return followed, flip_for
    if abs(wrap_angle(raw - followed)) <= max_step:
        return raw, 0.0
    flip_for += dt
    return (raw, 0.0) if flip_for >= accept_after else (followed, flip_for)


def turn_rate(facing: float, gain: float, dead_zone: float) -> float:
    """Rate mapping: rad/s of turning for a body angle `facing`, zero inside the dead zone."""
    excess = max(abs(facing) - dead_zone, 0.0)
    return _sign(facing) * gain * excess


def _sign(x: float) -> float:
    """np.sign of a float (0 for 0, NaN for NaN) without a NumPy call."""
    return 1.0 if x > 0 else -1.0 if x < 0 else float(x) * 0.0


def dead_zone(angle: float, width: float) -> float:
    """Soft dead zone: angles within `width` of zero give zero, larger ones are shifted toward it."""
    return _sign(angle) * max(abs(angle) - width, 0.0)


def desired_turn_rate(heading: float, frame_yaw: float, facing: float, settings) -> float:
    """The turn rate (rad/s, + left) the heading mapping asks for while walking (Fig. 7).

    "absolute": the character walks at the user's body angle off the frame: the heading closes
                its gap to frame_yaw + dead_zone(facing) at gap / heading_time (a small dead zone
                keeps postural sway from wandering);
    "rate":     the body angle beyond a dead zone turns the heading at turn_gain x the excess.
    Both are bounded by max_turn_rate.
    """
    if settings.heading_mode == "rate":
        w = turn_rate(facing, settings.turn_gain, math.radians(settings.dead_zone_deg))
    else:
        goal = frame_yaw + dead_zone(facing, math.radians(settings.absolute_dead_zone_deg))
        w = wrap_angle(goal - heading) / max(settings.heading_time, 1e-6)
    return float(min(max(w, -settings.max_turn_rate), settings.max_turn_rate))


def idle_heading(frame_yaw: float, facing: float, settings) -> float:
    """The heading while the character stands (puppetry): where it would set off walking."""
    if settings.heading_mode == "rate":
        return wrap_angle(frame_yaw + facing)
    return wrap_angle(frame_yaw + dead_zone(facing, math.radians(settings.absolute_dead_zone_deg)))


def place_root(position: np.ndarray, yaw: float, offset: np.ndarray, rotation: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """§3.3.3, Fig. 6: a root posed relative to a ground frame (offset (3,) with y its height,
    rotation (4,)) carried to the frame at `position` turned by `yaw`: (world position, rotation)."""
    turn = quat.from_yaw(yaw)
    ox, oy, oz = np.asarray(offset, dtype=float).tolist()
    c, s = math.cos(yaw), math.sin(yaw)            # quat.rotate(from_yaw(yaw), (ox, 0, oz))
    px, py, pz = np.asarray(position, dtype=float).tolist()
    p = np.array([px + c * ox + s * oz, py + oy, pz - s * ox + c * oz])
    return p, quat.mul(turn, rotation)


def place_root_floats(position: Sequence[float], yaw: float, offset: Sequence[float], rotation: Sequence[float]
                      ) -> tuple[list[float], list[float]]:
    """`place_root` on floats (three, three and four), as lists: the same position; the rotation
    written out for a yaw turn (w, 0, sin, 0), which equals quat.mul's to the last bit or two (its
    matmul sums in BLAS order)."""
    ox, oy, oz = offset
    px, py, pz = position
    c, s = math.cos(yaw), math.sin(yaw)
    ch, sh = math.cos(0.5 * yaw), math.sin(0.5 * yaw)          # quat.from_yaw(yaw)
    rw, rx, ry, rz = rotation
    return ([px + c * ox + s * oz, py + oy, pz - s * ox + c * oz],
            [ch * rw - sh * ry, ch * rx + sh * rz, ch * ry + sh * rw, ch * rz - sh * rx])


def halflife_to_damping(halflife: float, eps: float = 1e-5) -> float:
    """Holden's `halflife_to_damping`: damping of a critically damped spring with that halflife."""
    return (4.0 * LN2) / (halflife + eps)


def speed_damper(x: float, accel: float, target: float, dt: float, halflife: float) -> tuple[float, float]:
    """A critically damped spring on speed (Holden's spring_character_update on one axis).

    `accel` is the spring's velocity (the speed's rate of change). Exact for any dt, so the same
    motion results at 30 and 120 Hz. Returns (speed, accel).
    """
    y = halflife_to_damping(halflife) / 2.0
    j0 = x - target
    j1 = accel + j0 * y
    e = math.exp(-y * dt)
    return float(e * (j0 + j1 * dt) + target), float(e * (accel - j1 * y * dt))


def stopping_brake(brake: float, dt: float, stop_s: float) -> float:
    """The root's brake on a tick after navigation ended with the user standing: it falls on from
    where the quick stop left it to 0 at 1/stop_s per second, so from full speed the character
    halts within stop_s (s), not at the end of the splice's fade out (transition_s or longer)."""
    return max(brake - dt / stop_s, 0.0) if stop_s > 0 else 0.0


def ground_displacement(heading: float, distance: float) -> np.ndarray:
    """(3,) displacement of `distance` metres along the heading, in the ground plane."""
    return np.array([math.sin(heading) * distance, 0.0, math.cos(heading) * distance])


def clip_delta_to_world_floats(x: float, z: float, heading: float) -> tuple[float, float]:
    """`clip_delta_to_world` of (x, ., z) as the two ground floats (x, z): the same values."""
    c, s = math.cos(heading), math.sin(heading)
    return c * x + s * z, -s * x + c * z


def clip_delta_to_world(delta_local: np.ndarray, heading: float) -> np.ndarray:
    """§3.3.3: a root translation in the clip's heading frame, turned onto the character's heading
    (the 2D transform of Fig. 6); y is dropped (the character stays on the ground)."""
    x, _, z = np.asarray(delta_local, dtype=float).tolist()
    c, s = math.cos(heading), math.sin(heading)    # quat.rotate(from_yaw(heading), delta), y dropped
    return np.array([c * x + s * z, 0.0, -s * x + c * z])
