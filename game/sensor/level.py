"""Levelling the sensor: the tilt of a sensor that looks up or down, measured on the user's own
standing body and undone at the edge, before anything reads the skeleton.

A depth sensor is rarely level (a Kinect on a shelf or a screen, tilted by its motor or by hand),
and its skeleton is in the sensor's frame: a user standing upright in front of a sensor tilted
down by 7 degrees leans back 7 degrees in it, and so does the puppet, and every measure of the
trunk's lean or pitch the recogniser reads (docs/recogniser.md) carries the installation's tilt
instead of the user's motion. MSR Action3D's skeletons stand 6-7 degrees off the vertical
(median over its three subjects), Kinder-Gator's -1 to +4; the verifier's trunk envelope, fitted
on both, put subject 3's jogs outside it.

The estimate: the pitch of the body's axis (the neck over the midpoint of the feet) in the sensor's
Y-Z plane, the median over the first `level_s` of frames in which those joints are seen
(SensorSettings). People stand to within a degree or two of upright and step in place about their
axis, so the median over a second is the sensor's tilt whatever the user does in it; one who
bows or leans through the whole second is bounded by `level_max_deg`. Only the pitch: the
sensors tilt about their own X axis (Kinect v1's motor, a sensor set on a shelf), and the roll of
the dev recordings' body axis is within 1.5 degrees.
"""

from __future__ import annotations

import math

import numpy as np

from game.motion import quat
from game.sensor.frame import INDEX

_NECK, _LEFT_FOOT, _RIGHT_FOOT = INDEX["neck"], INDEX["left_foot"], INDEX["right_foot"]


def body_pitch(positions: np.ndarray) -> float:
    """The pitch (rad) of the body's axis, neck over the feet's midpoint, about the sensor's X axis:
    positive where the axis leans toward +Z; NaN where the neck or a foot is not seen. (15, 3)."""
    p = np.asarray(positions, dtype=float)
    up = p[_NECK] - 0.5 * (p[_LEFT_FOOT] + p[_RIGHT_FOOT])
    y, z = float(up[1]), float(up[2])
    if not (math.isfinite(y) and math.isfinite(z)) or y <= 0.0:
        return math.nan
    return math.atan2(z, y)


def tilt_estimate(samples: list[float] | tuple[float, ...], max_rad: float) -> float:
    """The sensor's tilt (rad) from the body pitches measured so far: their median, within
    +-max_rad; 0 with none."""
    if not samples:
        return 0.0
    return float(min(max(float(np.median(samples)), -max_rad), max_rad))


def level_rows(positions: np.ndarray, orientations: np.ndarray | None, tilt: float
               ) -> tuple[np.ndarray, np.ndarray | None]:
    """A frame's positions (15, 3) and orientations ((15, 4) (w, x, y, z) or None) turned about
    the sensor's X axis by -tilt, so a body axis of pitch `tilt` stands along +Y (new arrays)."""
    turn = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), -tilt)
    out = quat.rotate(turn, np.asarray(positions, dtype=float))
    if orientations is None:
        return out, None
    return out, quat.mul(turn, np.asarray(orientations, dtype=float))     # on the left of each global one
