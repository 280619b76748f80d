"""Reading skeleton recordings: format detection, dispatch, and the rules every reader shares.

Formats (name -> parser; each parser takes the file's bytes and returns a FrameSequence):
    wipnav          wipnav's own recording format (docs/recording-format.md)
    kinect-v1-csv   Kinect SDK v1 20-joint CSV (Kinder-Gator)
    msr-skeleton    MSR Action3D `*_skeleton3D.txt`
    utk-joints      UTKinect-Action3D `joints_sXX_eYY.txt`

Two kinds of badness, handled differently (docs/sensor.md, "Bad input"):
- an unreadable file (empty, binary, wrong encoding, bad header, missing columns, wrong field
  counts, non-numeric values, wrong forced format) raises RecordingError(path, reason, line);
- a bad frame inside a readable file is kept but marked invalid (valid=False, confidence 0):
  a literal NaN/inf value, an absurd coordinate (|c| > ABSURD_M or z < 0), a timestamp that is not
  finite or does not increase past every earlier one (repeats and backward steps). A single joint
  that is simply absent (an empty field, or (0, 0, 0), the Kinect SDK's "not tracked") becomes
  NaN with confidence 0 and leaves the frame valid.
A final line without a newline that does not parse (a torn write) is dropped, not an error.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from game.errors import RecordingError
from game.sensor.frame import JOINTS, NUM_JOINTS, FrameSequence

# Depth sensors of this kind see 0.5-8 m; a joint further than this from the sensor is garbage.
ABSURD_M = 10.0

_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


@dataclass(frozen=True)
class Line:
    """One line of a text recording: 1-based number, text without the newline, whether it ended."""

    number: int
    text: str
    terminated: bool


def decode_text(data: bytes, source: str) -> str:
    """Bytes -> text, or RecordingError for empty, binary, UTF-16 or non-UTF-8 input."""
    if not data.strip():
        raise RecordingError(source, "empty file")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise RecordingError(source, "UTF-16 text is not supported: save the file as UTF-8 or ASCII", 1)
    nul = data.find(b"\x00")
    if nul >= 0:
        raise RecordingError(source, "binary data (NUL byte), not a text recording",
                             data.count(b"\n", 0, nul) + 1)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise RecordingError(source, f"not UTF-8 text (byte 0x{data[e.start]:02x})",
                             data.count(b"\n", 0, e.start) + 1) from None
    if not text.strip():                    # a UTF-8 byte-order mark and nothing else
        raise RecordingError(source, "empty file")
    bad = _CONTROL.search(text)
    if bad:
        raise RecordingError(source, f"binary data (control character {bad.group()!r}), not a text recording",
                             text.count("\n", 0, bad.start()) + 1)
    return text


def split_lines(text: str) -> list[Line]:
    """Lines with their numbers; blank lines are skipped; the last one may be unterminated."""
    parts = text.split("\n")
    terminated_all = parts[-1] == ""
    if terminated_all:
        parts.pop()
    out = []
    for i, raw in enumerate(parts):
        s = raw.rstrip("\r")
        if s.strip():
            out.append(Line(i + 1, s, terminated_all or i < len(parts) - 1))
    return out


def parse_floats(tokens: list[str], source: str, line: int, what: str = "value") -> np.ndarray:
    """Tokens -> float array; a non-numeric token raises RecordingError naming it.

    'nan' and 'inf' parse (they mark the frame invalid later, they do not make the file unreadable).
    """
    try:
        return np.array(tokens, dtype=float)
    except ValueError:
        for k, tok in enumerate(tokens):
            try:
                float(tok)
            except ValueError:
                shown = tok if len(tok) <= 24 else tok[:21] + "..."
                raise RecordingError(source, f"non-numeric {what} {shown!r} (field {k + 1})", line) from None
        raise RecordingError(source, f"non-numeric {what}", line) from None


def finalize(timestamps: np.ndarray, positions: np.ndarray, confidence: np.ndarray, *,
             orientations: np.ndarray | None = None, tracked: np.ndarray | None = None,
             bad_values: np.ndarray | None = None, valid: np.ndarray | None = None,
             user_ids: np.ndarray | None = None, meta: dict | None = None,
             reference_feet: np.ndarray | None = None) -> FrameSequence:
    """Apply the shared bad-frame rules (module docstring) and build the FrameSequence.

    bad_values: (F,) bool, frames where the file held a literal NaN/inf joint value (the parser
    knows what "missing" looks like in its format; this flags everything else).
    valid:      (F,) bool, validity already stated by the file (wipnav's own format).
    reference_feet: (F, 2, 3) the file's own foot joints (FrameSequence.reference_feet), NaN where
                the frame is invalid or the joint missing.
    """
    timestamps = np.asarray(timestamps, dtype=float).reshape(-1)
    f = len(timestamps)
    positions = np.array(positions, dtype=float).reshape(f, NUM_JOINTS, 3)
    confidence = np.array(confidence, dtype=float).reshape(f, NUM_JOINTS)
    ok = np.ones(f, dtype=bool) if valid is None else np.asarray(valid, dtype=bool).copy()
    if bad_values is not None:
        ok &= ~np.asarray(bad_values, dtype=bool)

    # absurd coordinates (finite but impossible for a depth sensor) -> the frame is garbage
    finite = np.isfinite(positions)
    with np.errstate(invalid="ignore"):
        absurd = np.any(finite & (np.abs(positions) > ABSURD_M), axis=(1, 2))
        absurd |= np.any(finite[..., 2] & (positions[..., 2] < 0.0), axis=1)
        absurd |= np.any(~np.isfinite(confidence) | (confidence < 0.0) | (confidence > 1.0), axis=1)
    ok &= ~absurd

    # per joint: anything not finite, or exactly (0, 0, 0), is a missing joint
    missing = ~np.all(finite, axis=2) | np.all(positions == 0.0, axis=2)
    positions[missing] = np.nan
    confidence = np.where(missing, 0.0, np.nan_to_num(confidence, nan=0.0))

    # timestamps: finite and strictly past every earlier finite one
    ok &= _increasing(timestamps)

    confidence[~ok] = 0.0
    confidence = np.clip(confidence, 0.0, 1.0)
    if orientations is not None:
        orientations = _clean_quats(np.asarray(orientations, dtype=float).reshape(f, NUM_JOINTS, 4))
    meta = dict(meta or {})
    meta.setdefault("joints", list(JOINTS))
    meta["has_orientations"] = orientations is not None
    if reference_feet is not None:
        reference_feet = np.array(reference_feet, dtype=float).reshape(f, 2, 3)
        reference_feet[~ok | np.all(reference_feet == 0.0, axis=2).any(axis=1)] = np.nan
    return FrameSequence(timestamps, positions, confidence, orientations,
                         np.ones(f, dtype=bool) if tracked is None else np.asarray(tracked, dtype=bool),
                         ok, meta, np.zeros(0, dtype=int) if user_ids is None else np.asarray(user_ids, dtype=int),
                         reference_feet)


def corrupt_rows(joints: np.ndarray) -> np.ndarray:
    """(F,) frames of a file's raw (F, K, 3) joints holding NaN/inf or an absurd coordinate.

    For the importers, whose files have joints we do not use: garbage in any of them means the
    frame is not to be trusted.
    """
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(joints) | (np.abs(joints) > ABSURD_M)
        bad[..., 2] |= joints[..., 2] < 0.0
    return np.any(bad, axis=(1, 2))


def _increasing(t: np.ndarray) -> np.ndarray:
    """True where t is finite and greater than every earlier finite value."""
    fin = np.isfinite(t)
    prev = np.maximum.accumulate(np.where(fin, t, -np.inf))
    before = np.concatenate([[-np.inf], prev[:-1]])
    return fin & (t > before)


def _clean_quats(q: np.ndarray) -> np.ndarray:
    """Normalise finite quaternions; anything non-finite or near zero becomes NaN (missing)."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    good = np.all(np.isfinite(q), axis=-1, keepdims=True) & (n > 1e-6)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(good, q / np.where(good, n, 1.0), np.nan)


def measured_fps(seq: FrameSequence) -> float:
    """Frames per second from the median interval between valid timestamps, else the nominal rate."""
    t = seq.timestamps[seq.valid & np.isfinite(seq.timestamps)]
    d = np.diff(t)
    d = d[d > 0]
    if len(d):
        return float(1.0 / np.median(d))
    return float(seq.meta.get("nominal_fps", 0.0))


def duration(seq: FrameSequence) -> float:
    """Seconds from the first to the last finite timestamp (0 for fewer than two)."""
    t = seq.timestamps[np.isfinite(seq.timestamps)]
    return float(t.max() - t.min()) if len(t) > 1 else 0.0


# ------------------------------------------------------------------------------------------ dispatch

Parser = Callable[[bytes, str], FrameSequence]


def _parsers() -> dict[str, Parser]:
    from game.sensor import importers, recording

    return {
        "wipnav": recording.parse_wnr,
        "kinect-v1-csv": importers.parse_kinect_v1_csv,
        "msr-skeleton": importers.parse_msr_skeleton,
        "utk-joints": importers.parse_utk_joints,
    }


FORMATS: tuple[str, ...] = ("wipnav", "kinect-v1-csv", "msr-skeleton", "utk-joints")


def sniff(data: bytes) -> str | None:
    """The format the content looks like (from its first lines), or None."""
    head = data[:65536].decode("utf-8-sig", errors="replace")
    lines = [ln.strip() for ln in head.splitlines() if ln.strip()][:5]
    if not lines:
        return None
    first = lines[0]
    if first.startswith("# wipnav-recording"):
        return "wipnav"
    if first.startswith("Timestamp,") and "HipCenterX" in first:
        return "kinect-v1-csv"
    # numeric line formats: decided by the first line and most of the next ones (a broken line
    # further on is the parser's to report, with its number)
    tokens = [ln.split() for ln in lines]
    for n, fmt in ((4, "msr-skeleton"), (61, "utk-joints")):
        if len(tokens[0]) == n and _numeric(tokens[0]) and \
                sum(len(t) == n for t in tokens) * 2 >= len(tokens):
            return fmt
    return None


def _numeric(tokens: list[str]) -> bool:
    try:
        [float(t) for t in tokens]
    except ValueError:
        return False
    return True


def recordings_in(folder: str | Path, format: str | None = None) -> list[Path]:  # noqa: A002
    """Every file under `folder` (recursively, hidden files and folders left out, in sorted path
    order) whose content looks like a recording (`sniff` of its first 64 KiB; of `format` where
    one is forced): the files `wipnav analyze DIR` runs. READMEs, label files and the like are
    passed over; a file that looks like a recording but does not parse is the parser's to report."""
    root = Path(folder)
    out = []
    for path in sorted(root.rglob("*")):
        if not path.is_file() or any(part.startswith(".") for part in path.relative_to(root).parts):
            continue
        try:
            with path.open("rb") as f:
                fmt = sniff(f.read(65536))
        except OSError:
            continue
        if fmt is not None and (format is None or fmt == format):
            out.append(path)
    return out


def detect_format(path: str | Path) -> str:
    """The format of a recording file, from its content (RecordingError if none fits)."""
    data = Path(path).read_bytes()
    decode_text(data, str(path))          # empty / binary / encoding errors first, clearly
    fmt = sniff(data)
    if fmt is None:
        raise RecordingError(str(path), f"unrecognised recording format (known: {', '.join(FORMATS)})", 1)
    return fmt


def parse_recording(data: bytes, source: str, format: str | None = None) -> FrameSequence:  # noqa: A002
    """Bytes of a recording -> FrameSequence, format auto-detected unless forced."""
    parsers = _parsers()
    if format is not None and format not in parsers:
        raise RecordingError(source, f"unknown format {format!r} (known: {', '.join(FORMATS)})")
    decode_text(data, source)
    detected = sniff(data)
    fmt = format or detected
    if fmt is None:
        raise RecordingError(source, f"unrecognised recording format (known: {', '.join(FORMATS)})", 1)
    try:
        seq = parsers[fmt](data, source)
    except RecordingError as e:
        if format is not None and detected not in (None, format):
            raise RecordingError(source, f"not a {format} file ({e.reason}; it looks like {detected})",
                                 e.line) from None
        raise
    seq.meta["format"] = fmt
    seq.meta.setdefault("source", source)
    return seq


def read_recording(path: str | Path, format: str | None = None) -> FrameSequence:  # noqa: A002
    """A whole recording file into arrays (any known format; `format` forces one)."""
    path = Path(path)
    return parse_recording(path.read_bytes(), str(path), format)


def summarize(seq: FrameSequence) -> dict:
    """The facts `wipnav inspect --json` reports (and a few more for its text report)."""
    t = seq.timestamps
    fin = np.isfinite(t)
    prev = np.concatenate([[-np.inf], np.maximum.accumulate(np.where(fin, t, -np.inf))[:-1]])
    feet = seq.positions[:, [JOINTS.index("left_foot"), JOINTS.index("right_foot")], 1]
    good = seq.valid[:, None] & np.isfinite(feet)
    return {
        "format": str(seq.meta.get("format", "")),
        "frames": int(len(seq)),
        "fps": round(measured_fps(seq), 3),
        "duration_s": round(duration(seq), 3),
        "joints": list(JOINTS),
        "has_orientations": seq.orientations is not None,
        "valid_fraction": round(float(np.mean(seq.valid)) if len(seq) else 0.0, 4),
        # text report only
        "tracked_fraction": float(np.mean(seq.tracked)) if len(seq) else 0.0,
        "repeated_timestamps": int(np.sum(fin & (t == prev))),
        "backward_timestamps": int(np.sum(fin & (t < prev))),
        "nominal_fps": float(seq.meta.get("nominal_fps", 0.0)),
        "missing_joint_fraction": float(np.mean(~np.isfinite(seq.positions[..., 0]))) if len(seq) else 0.0,
        "mean_confidence": float(np.mean(seq.confidence)) if len(seq) else 0.0,
        "floor_y": float(np.percentile(feet[good], 2)) if good.any() else float("nan"),
        "notes": str(seq.meta.get("notes", "")),
    }
