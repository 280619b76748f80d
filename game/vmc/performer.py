"""A recording played as a VMC Performer (`wipnav vmc-send`): joint positions -> bone rotations.

The user's humanoid is measured on the recording (game.vmc.humanoid.calibrate), each frame's
joints are taken into the room frame (the floor at y = 0, the user's starting place at the
origin, +Z toward the sensor) and posed by the retargeting solver; the bundle of a frame carries
/VMC/Ext/OK, /VMC/Ext/T (the frame's time from the recording's first frame, as ReplaySource plays
it), the root at the origin and the humanoid's bones with the solved rotations: Hips at the
user's pelvis (the middle of the hips), the others at their local positions.

Which local positions. By default the frame's own: each joint where the sensor saw it, as an
offset in its parent bone's posed frame, so a Marionette's FK gives back exactly the recorded
joints (a Kinect's bone lengths vary by 1-2 cm s.d. from frame to frame, and the recogniser sees
that noise either way: through VMC the same as from the file). With `rigid`, the calibrated
T-pose offsets every frame, as a tracker driving an avatar sends them: a Marionette that applies
bone positions (EVMC4U's "bone position sync") then keeps the bones' lengths; the joints come
back with the calibrated lengths (on the dev recordings, the feet 2-5 cm from where they were).

A frame the pipeline could not use (invalid, untracked, no finite torso and hips) is sent as
/VMC/Ext/OK with tracking status 0 and its T, without bones (the receiver makes it an untracked
frame). A bone that reads a missing or untrusted joint keeps its last good rotation, as
retargeting does (identity before the first).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from game.motion import kinematics
from game.motion import retarget as rt
from game.sensor.frame import INDEX as S
from game.sensor.replay import due_times
from game.vmc import osc
from game.vmc.bones import to_unity
from game.vmc.humanoid import PERFORMER_BONES, Calibration, calibrate, performer_map

if TYPE_CHECKING:
    from collections.abc import Callable

    from game.sensor.frame import FrameSequence
    from game.vmc.sender import VmcSender

ROOT = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))    # the root at the room's origin, unturned
# the sensor joint each bone sits at (Hips: the middle of the hips; Head: halfway to the head)
SEEN = {"Spine": "torso", "Neck": "neck"}
for _s, _side in (("left", "Left"), ("right", "Right")):
    SEEN.update({f"{_side}UpperLeg": f"{_s}_hip", f"{_side}LowerLeg": f"{_s}_knee", f"{_side}Foot": f"{_s}_foot",
                 f"{_side}UpperArm": f"{_s}_shoulder", f"{_side}LowerArm": f"{_s}_elbow", f"{_side}Hand": f"{_s}_hand"})


class RecordingPerformer:
    """The VMC frames of a recording (module docstring), all computed at once.

    calibration: the user's humanoid (measured on the recording if None)
    rigid:       send the calibrated offsets, not each frame's (module docstring)
    times:       (F,) each frame's /VMC/Ext/T (s)
    usable:      (F,) frames sent with bones
    local:       (F, B, 4) bone rotations; positions (F, B, 3) local positions (wipnav axes)
    """

    def __init__(self, seq: FrameSequence, calibration: Calibration | None = None, rigid: bool = False) -> None:
        self.seq = seq
        self.calibration = calibration or calibrate(seq)
        cal = self.calibration
        self.skeleton = cal.skeleton()
        self.plan = rt.compile_plan(self.skeleton, performer_map())
        self.times = due_times(seq.timestamps)
        P_s = np.asarray(seq.positions, dtype=float)
        core = P_s[:, [S["torso"], S["left_hip"], S["right_hip"]]]
        self.usable = (np.asarray(seq.valid) & np.asarray(seq.tracked) & np.all(np.isfinite(core), axis=(1, 2)))
        origin = np.array([cal.home[0], cal.floor, cal.home[1]])
        P = (P_s - origin) @ rt.sensor_to_world().T          # the room frame
        self.hips = 0.5 * (P[:, S["left_hip"]] + P[:, S["right_hip"]])
        self.local = self._solve(P, np.asarray(seq.confidence, dtype=float))
        rest = np.broadcast_to(self.skeleton.offsets, (len(P), len(PERFORMER_BONES), 3))
        self.positions = rest.copy() if rigid else self._measured(P, rest)
        self.positions[:, 0] = self.hips

    def _measured(self, P: np.ndarray, rest: np.ndarray) -> np.ndarray:
        """(F, B, 3) each frame's joints as local positions in the posed bones (kinematics.to_local
        of the solved rotations and the seen joints); a joint not seen: its calibrated offset."""
        sk = self.skeleton
        seen = np.stack([0.5 * (P[:, S["neck"]] + P[:, S["head"]]) if n == "Head" else P[:, S[SEEN.get(n, "torso")]]
                         for n in PERFORMER_BONES], axis=1)
        seen[:, 0] = self.hips
        G, _ = kinematics.forward(self.local, rest.copy(), sk.parents, sk.levels)
        _, local = kinematics.to_local(G, seen, sk.parents)
        return np.where(np.isfinite(local), local, rest)

    def _solve(self, P: np.ndarray, conf: np.ndarray) -> np.ndarray:
        """(F, B, 4) local rotations: every frame solved at once, then the gating frame by frame."""
        plan = self.plan
        finite = np.isfinite(P)
        g = rt.solve_from_positions(plan, np.where(finite, P, 0.0))
        local = kinematics.local_rotations(g[:, plan.owner], self.skeleton.parents)
        last = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (len(PERFORMER_BONES), 1))
        for f in range(len(P)):                  # once per recording
            if not self.usable[f]:
                continue
            bad = ~rt.segment_valid(plan, conf[f], P[f], 0.5)[plan.owner]
            local[f] = np.where(bad[:, None], last, local[f])
            last = local[f]
        return local

    def __len__(self) -> int:
        return len(self.times)

    def bundle(self, i: int) -> bytes:
        """Frame i as one VMC bundle."""
        t = float(self.times[i])
        if not self.usable[i]:
            return osc.frame_bundle(t, False)
        p, q = to_unity(self.positions[i], self.local[i])
        return osc.frame_bundle(t, True, PERFORMER_BONES, p, q, ROOT)

    def bundles(self) -> list[bytes]:
        return [self.bundle(i) for i in range(len(self))]


def send_recording(performer: RecordingPerformer, sender: VmcSender, realtime: bool = False,
                   clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> int:
    """Send every frame (paced by its time with `realtime`, else as fast as the socket takes
    them); returns how many datagrams went out."""
    start = clock()
    sent = 0
    for i in range(len(performer)):
        data = performer.bundle(i)
        if realtime:
            wait = start + float(performer.times[i]) - clock()
            if wait > 0:
                sleep(wait)
        sent += sender.send(data)
    return sent
