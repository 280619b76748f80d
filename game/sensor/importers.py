"""Importers of public Kinect v1 skeleton recordings, mapped onto the 15-joint sensor model.

All three datasets use the Kinect SDK v1's 20 joints; they differ in file layout and joint order.
Their coordinates are already the sensor frame of game.sensor.frame (metres, +Y up, +Z away from
the sensor, +X toward the right hand of a user facing it): checked on the data, see
docs/sensor.md ("Importers"), which also gives the reasons for the 20 -> 15 mapping below.

20 -> 15 (the same for every format, by Kinect SDK joint name):
    head <- Head             neck <- ShoulderCenter     torso <- Spine
    *_shoulder <- Shoulder*  *_elbow <- Elbow*          *_hand <- Wrist*   (steadier than Hand*)
    *_hip <- Hip*            *_knee <- Knee*            *_foot <- Ankle*   (steadier than Foot*;
                                                         NiTE's FOOT joint sits near the ankle)
HipCenter, Hand*, Foot* are not used. None of the formats carries orientations.
"""

from __future__ import annotations

import numpy as np

from game.errors import RecordingError
from game.sensor.formats import corrupt_rows, decode_text, finalize, parse_floats, split_lines
from game.sensor.frame import JOINTS, FrameSequence

# Kinect SDK v1 joint names in NUI_SKELETON_POSITION_INDEX order (Kinder-Gator's and UTKinect's order).
KINECT_V1_JOINTS: tuple[str, ...] = (
    "HipCenter", "Spine", "ShoulderCenter", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
)

# MSR Action3D's own order of the same 20 joints (found on the data: docs/sensor.md).
MSR_JOINTS: tuple[str, ...] = (
    "ShoulderLeft", "ShoulderRight", "ShoulderCenter", "Spine",
    "HipLeft", "HipRight", "HipCenter",
    "ElbowLeft", "ElbowRight", "WristLeft", "WristRight", "HandLeft", "HandRight",
    "KneeLeft", "KneeRight", "AnkleLeft", "AnkleRight", "FootLeft", "FootRight",
    "Head",
)

# Our 15 joints (game.sensor.frame.JOINTS order) <- Kinect SDK v1 joint names.
FROM_KINECT_V1: dict[str, str] = {
    "head": "Head", "neck": "ShoulderCenter",
    "left_shoulder": "ShoulderLeft", "right_shoulder": "ShoulderRight",
    "left_elbow": "ElbowLeft", "right_elbow": "ElbowRight",
    "left_hand": "WristLeft", "right_hand": "WristRight",
    "torso": "Spine",
    "left_hip": "HipLeft", "right_hip": "HipRight",
    "left_knee": "KneeLeft", "right_knee": "KneeRight",
    "left_foot": "AnkleLeft", "right_foot": "AnkleRight",
}


def _take(order: tuple[str, ...]) -> np.ndarray:
    """Index array: for each of our 15 joints, its position in a 20-joint `order`."""
    return np.array([order.index(FROM_KINECT_V1[j]) for j in JOINTS], dtype=int)


KINECT_V1_TAKE = _take(KINECT_V1_JOINTS)
MSR_TAKE = _take(MSR_JOINTS)
# FootLeft, FootRight: kept beside the 15 joints for SPEC §4's reference events (FrameSequence.reference_feet)
KINECT_V1_FEET = np.array([KINECT_V1_JOINTS.index("FootLeft"), KINECT_V1_JOINTS.index("FootRight")])
MSR_FEET = np.array([MSR_JOINTS.index("FootLeft"), MSR_JOINTS.index("FootRight")])


MSR_FPS = 15.0          # MSR Action3D: 15 frames per second, no timestamps in the file
UTK_FRAME_RATE = 30.0   # UTKinect frame numbers count 30 Hz sensor frames (docs/sensor.md)


# ----------------------------------------------------------------------------------- kinect-v1-csv

def parse_kinect_v1_csv(data: bytes, source: str) -> FrameSequence:
    """Kinect SDK v1 CSV: `Timestamp,HipCenterX,...,FootRightZ,User-ID,Action,` then one row per frame.

    Timestamps in milliseconds; joints in metres. Columns are found by name (any order); an empty
    joint field is a missing joint; 'nan'/'inf' values mark the frame invalid.
    """
    lines = split_lines(decode_text(data, source))
    header = [h.strip() for h in lines[0].text.split(",")]
    if not header or header[0] != "Timestamp":
        raise RecordingError(source, "not a Kinect v1 CSV: the header must start with 'Timestamp,'", lines[0].number)
    index = {name: k for k, name in enumerate(header) if name}
    needed = [f"{j}{a}" for j in KINECT_V1_JOINTS for a in "XYZ"]
    missing = [c for c in needed if c not in index]
    if missing:
        shown = ", ".join(missing[:4]) + (f" and {len(missing) - 4} more" if len(missing) > 4 else "")
        raise RecordingError(source, f"missing columns: {shown}", lines[0].number)
    cols = np.array([index[c] for c in needed])
    n_fields = len(header)
    trailing_blank = header[-1] == ""
    user_col = index.get("User-ID")

    rows = []
    dropped_torn = False
    for ln in lines[1:]:
        fields = ln.text.split(",")
        if len(fields) == n_fields - 1 and trailing_blank:
            fields.append("")
        if len(fields) != n_fields:
            if not ln.terminated:
                dropped_torn = True
                break
            raise RecordingError(source, f"wrong column count: {len(fields)} instead of {n_fields}", ln.number)
        rows.append((ln.number, fields))
    if not rows:
        raise RecordingError(source, "no frames after the header", lines[0].number)

    f = len(rows)
    t = np.full(f, np.nan)
    raw = np.full((f, 60), np.nan)
    bad = np.zeros(f, dtype=bool)
    users = np.zeros(f, dtype=int)
    for i, (num, fields) in enumerate(rows):
        ts = fields[0].strip()
        if ts:
            t[i] = parse_floats([ts], source, num, "timestamp")[0] / 1000.0
        vals = [fields[c].strip() for c in cols]
        present = np.array([v != "" for v in vals])
        if present.any():
            raw[i, present] = parse_floats([v for v in vals if v], source, num)
        bad[i] = bool(np.any(~np.isfinite(raw[i, present])))
        if user_col is not None:
            u = fields[user_col].strip()
            users[i] = int(u) if u.isascii() and u.isdigit() and len(u) <= 18 else 0
    joints20 = raw.reshape(f, 20, 3)
    bad |= corrupt_rows(np.where(np.isnan(joints20) & ~bad[:, None, None], 0.0, joints20))  # empty = missing
    pos = joints20[:, KINECT_V1_TAKE]
    conf = np.where(np.all(np.isfinite(pos), axis=2), 1.0, 0.0)
    action = ""
    if "Action" in index and rows:
        action = rows[0][1][index["Action"]].strip()
    meta = {"nominal_fps": 30.0, "notes": f"action: {action}" if action else "", "action": action,
            "user_id": int(users[0]) if f else 0, "dropped_torn_line": dropped_torn}
    return finalize(t, pos, conf, bad_values=bad, user_ids=users, meta=meta,
                    reference_feet=joints20[:, KINECT_V1_FEET])


# ------------------------------------------------------------------------------------ msr-skeleton

def parse_msr_skeleton(data: bytes, source: str) -> FrameSequence:
    """MSR Action3D `*_skeleton3D.txt`: 20 lines `x y z c` per frame, metres, 15 fps, no timestamps.

    c is the tracker's per-joint score in [0, 1], not NiTE's tracking state: a joint with a finite
    position becomes 0.5 + 0.5 c (inferred to tracked). Five joints (ShoulderCenter, Spine,
    HipCenter and both Foot joints) carry c = 0 in 90-100 % of the frames of every sample while
    their positions are as steady as the scored joints' (the tracker does not score the joints it
    derives), and subject 3's hips score 0.02 all through its clips.
    """
    lines = split_lines(decode_text(data, source))
    for ln in lines:
        n = len(ln.text.split())
        if n != 4:
            if not ln.terminated and ln is lines[-1]:
                raise RecordingError(source, f"truncated: the last line has {n} values, not 4", ln.number)
            raise RecordingError(source, f"wrong column count: {n} fields where a line has 4 (x y z confidence)",
                                 ln.number)
    if len(lines) % 20:
        raise RecordingError(source, f"truncated: {len(lines)} joint lines is not a whole number of "
                                     f"20-joint frames (the last frame has {len(lines) % 20})", lines[-1].number)
    values = np.empty((len(lines), 4))
    for k, ln in enumerate(lines):
        values[k] = parse_floats(ln.text.split(), source, ln.number)
    f = len(lines) // 20
    frames = values.reshape(f, 20, 4)
    bad = np.any(~np.isfinite(frames), axis=(1, 2)) | corrupt_rows(frames[..., :3])
    pos = frames[:, MSR_TAKE, :3]
    c = frames[:, MSR_TAKE, 3]
    # MSR's c is its tracker's per-joint fit score, not NiTE's tracking state (0 lost, 0.5 inferred,
    # 1 tracked): a joint whose position is there is tracked or inferred, so c in [0, 1] becomes
    # 0.5 + 0.5 c. Left as scored, a fifth of the leg joints fell under the retargeting's
    # confidence gate, whole clips of them (subject 3's hips score 0.02): the legs were held and
    # no step was seen. A score outside [0, 1] stays as it is (the shared rules mark the frame).
    finite = np.all(np.isfinite(pos), axis=2)
    in_range = (c >= 0.0) & (c <= 1.0)
    conf = np.where(finite & in_range, 0.5 + 0.5 * c, np.where(finite, c, 0.0))
    t = np.arange(f) / MSR_FPS
    meta = {"nominal_fps": MSR_FPS, "has_timestamps": False}
    return finalize(t, pos, conf, bad_values=bad, meta=meta, reference_feet=frames[:, MSR_FEET, :3])


# -------------------------------------------------------------------------------------- utk-joints

def parse_utk_joints(data: bytes, source: str) -> FrameSequence:
    """UTKinect-Action3D `joints_sXX_eYY.txt`: `frame x1 y1 z1 ... x20 y20 z20` per line, metres.

    Frame numbers count 30 Hz sensor frames (timestamp = number / 30 s); they are sparse (about
    every 4th number is present), and sometimes repeat or step back: those lines become invalid
    frames (the shared timestamp rule).
    """
    lines = split_lines(decode_text(data, source))
    rows = []
    dropped_torn = False
    for ln in lines:
        tokens = ln.text.split()
        if len(tokens) != 61:
            if not ln.terminated:
                dropped_torn = True
                break
            raise RecordingError(source, f"wrong column count: {len(tokens)} values instead of 61 "
                                         "(frame number + 20 joints x y z)", ln.number)
        rows.append((ln.number, tokens))
    f = len(rows)
    if f == 0:
        raise RecordingError(source, "no complete frame", lines[0].number)
    values = np.empty((f, 61))
    for i, (num, tokens) in enumerate(rows):
        values[i] = parse_floats(tokens, source, num)
        if np.isfinite(values[i, 0]) and values[i, 0] != np.round(values[i, 0]):
            raise RecordingError(source, f"frame number {tokens[0]!r} is not an integer", num)
    numbers = values[:, 0]
    joints20 = values[:, 1:].reshape(f, 20, 3)
    bad = corrupt_rows(joints20)
    pos = joints20[:, KINECT_V1_TAKE]
    conf = np.where(np.all(np.isfinite(pos), axis=2), 1.0, 0.0)
    meta = {"nominal_fps": 15.0, "frame_numbers": numbers, "frame_number_rate": UTK_FRAME_RATE,
            "dropped_torn_line": dropped_torn}
    return finalize(numbers / UTK_FRAME_RATE, pos, conf, bad_values=bad, meta=meta,
                    reference_feet=joints20[:, KINECT_V1_FEET])
