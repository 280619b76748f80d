"""Constructed footwork for the walking-in-place tests (test_gesture.py, test_verifier.py): the
Footwork observations ContactSystem would hand the recogniser, each foot up during given spans."""

import numpy as np

from game.motion import gesture as gs

DT = 1.0 / 30.0


def footwork(left, right, seconds, *, lift=0.10, height=0.03, flex=0.10, flight=(), yaw=None, tilt=0.0,
             reach=0.0, lost=(), swing_angles=False):
    """Footwork frames at 30 Hz: each foot is up during its (start, end) spans (seconds), with
    the given lift cue, sole height and knee flexion while up; `flight` spans have both feet off.
    swing_angles: the sensor-skeleton angles (hip flexion, abduction, knee flexion) rise and fall
    through each swing (the verified start rule reads them); zero otherwise."""
    n = int(round(seconds / DT))
    t = np.arange(n) * DT
    up = np.zeros((n, 2), dtype=bool)
    progress = np.zeros((n, 2))                   # 0 -> 1 through each swing
    for f, spans in enumerate((left, right)):
        for a, b in spans:
            inside = (t >= a - 1e-9) & (t < b - 1e-9)
            up[inside, f] = True
            progress[inside, f] = (t[inside] - a) / (b - a)
    fl = np.zeros(n, dtype=bool)
    for a, b in flight:
        fl[(t >= a - 1e-9) & (t < b - 1e-9)] = True
    gone = np.zeros(n)
    for a, b in lost:
        inside = (t >= a) & (t < b)
        gone[inside] = t[inside] - a + DT
    out, prev = [], np.zeros(2, dtype=bool)
    for i in range(n):
        contact = ~up[i]
        feet = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
        feet[:, 2] += np.where(up[i], reach, 0.0)
        angles = (np.sin(np.pi * progress[i])[:, None] * np.array([0.5, 0.0, 0.9]) if swing_angles
                  else np.zeros((2, 3)))
        out.append(gs.Footwork(
            t=float(t[i]), in_contact=contact, landed=contact & prev, lifted=~contact & ~prev,
            lift=np.where(up[i], lift, 0.0), height=np.where(up[i], height, 0.0), feet=feet,
            flexion=np.where(up[i], flex, 0.0), flight=bool(fl[i]),
            yaw=0.0 if yaw is None else float(yaw(t[i])), tilt=float(tilt), lost_for=float(gone[i]),
            angles=angles))
        prev = ~contact
    return out
