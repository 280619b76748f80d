"""Bad input for every recording reader: unreadable files raise RecordingError (one line, file, line,
reason); bad frames inside readable files become invalid frames; the CLI says it in one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from game.cli import main
from game.errors import RecordingError
from game.sensor.formats import read_recording
from game.sensor.frame import INDEX
from game.sensor.importers import KINECT_V1_JOINTS
from tests.sensor.samples import joints20, kinect_csv, msr_text, utk_text

J20 = joints20()


def _err(path, fmt=None) -> RecordingError:
    with pytest.raises(RecordingError) as e:
        read_recording(path, format=fmt)
    msg = str(e.value)
    assert "\n" not in msg
    assert str(path) in msg
    return e.value


# ------------------------------------------------------------------------------ every format

SAMPLES = {
    "kinect-v1-csv": lambda: kinect_csv([(1000.0 + 33 * i, J20) for i in range(4)]),
    "msr-skeleton": lambda: msr_text(3),
    "utk-joints": lambda: utk_text([10, 12, 16, 20]),
}


@pytest.mark.parametrize("fmt", list(SAMPLES))
def test_empty_and_blank_files(write, fmt):
    for content in ("", "\n\n  \n", "\ufeff", "\ufeff\n \n"):     # also a UTF-8 byte-order mark alone
        e = _err(write("empty.txt", content), fmt)
        assert e.reason == "empty file"


@pytest.mark.parametrize("fmt", list(SAMPLES))
def test_binary_garbage_and_wrong_encodings(write, fmt, rng):
    good = SAMPLES[fmt]()
    cases = {
        "garbage.bin": bytes(rng.integers(0, 256, 400, dtype=np.uint8)),
        "utf16.txt": good.encode("utf-16"),
        "latin1.txt": good.encode("ascii")[:80] + "é".encode("latin-1") + good.encode("ascii")[80:],
        "nul.txt": good.encode()[:50] + b"\x00" + good.encode()[50:],
    }
    for name, data in cases.items():
        e = _err(write(name, data), fmt)
        assert any(w in e.reason for w in ("binary", "UTF-16", "UTF-8")), (name, e.reason)
        assert e.line is not None


@pytest.mark.parametrize("fmt", list(SAMPLES))
def test_each_sample_reads(write, fmt):
    seq = read_recording(write("ok.txt", SAMPLES[fmt]()))
    assert seq.meta["format"] == fmt
    assert seq.valid.all()


@pytest.mark.parametrize("fmt", list(SAMPLES))
def test_a_wrong_forced_format_is_one_clear_line(write, fmt):
    path = write("ok.txt", SAMPLES[fmt]())
    for other in SAMPLES:
        if other != fmt:
            e = _err(path, other)
            assert f"not a {other} file" in e.reason
            assert f"looks like {fmt}" in e.reason


def test_unknown_and_unrecognised_formats(write):
    path = write("notes.txt", "walk: 252 390\nsitDown: 572 686\n")
    assert "unrecognised recording format" in _err(path).reason
    assert "unknown format" in _err(path, "bvh").reason


@pytest.mark.parametrize("fmt", list(SAMPLES))
def test_non_numeric_value_names_the_line(write, fmt):
    lines = SAMPLES[fmt]().splitlines()
    k = 2
    lines[k] = lines[k].replace("0.", "x.", 1)
    e = _err(write("nn.txt", "\n".join(lines) + "\n"), fmt)
    assert "non-numeric" in e.reason
    assert e.line == k + 1


# ------------------------------------------------------------------------------ kinect-v1-csv

def test_kinect_missing_columns(write):
    cols = ["Timestamp"] + [f"{j}{a}" for j in KINECT_V1_JOINTS for a in "XYZ" if j != "KneeLeft"] + ["User-ID", ""]
    text = ",".join(cols) + "\n" + "1.0," + ",".join(["0.5"] * (len(cols) - 3)) + ",1,\n"
    e = _err(write("m.csv", text))
    assert "missing columns: KneeLeftX, KneeLeftY, KneeLeftZ" in e.reason
    assert e.line == 1


def test_kinect_wrong_column_count(write):
    lines = SAMPLES["kinect-v1-csv"]().splitlines()
    lines[2] = lines[2].replace(",", ",,", 3)
    e = _err(write("c.csv", "\n".join(lines) + "\n"))
    assert "wrong column count" in e.reason
    assert e.line == 3


def test_kinect_header_only_and_truncated(write):
    text = SAMPLES["kinect-v1-csv"]()
    assert "no frames" in _err(write("h.csv", text.splitlines()[0] + "\n")).reason
    seq = read_recording(write("t.csv", text[: text.rstrip().rfind("\n") + 100]))   # torn last row
    assert len(seq) == 3
    assert seq.meta["dropped_torn_line"]


def test_kinect_bad_frames_are_invalid_not_fatal(write):
    nan = J20.copy()
    nan[14] = np.nan                          # AnkleLeft NaN
    inf = J20.copy()
    inf[3, 1] = np.inf                        # Head inf
    absurd = J20.copy()
    absurd[5] = (40.0, 1.0, 3.0)              # an elbow 40 m to the side
    behind = J20.copy()
    behind[:, 2] = -3.0                       # behind the sensor
    rows = [(1000.0, J20), (1033.0, nan), (1066.0, inf), (1100.0, absurd), (1133.0, behind),
            (1133.0, J20), (1120.0, J20), (1166.0, J20)]
    text = kinect_csv(rows).replace("inf", "inf")
    seq = read_recording(write("bad.csv", text))
    assert list(seq.valid) == [True, False, False, False, False, False, False, True]
    assert np.all(seq.confidence[~seq.valid] == 0)
    assert np.all(np.isnan(seq.positions[1, INDEX["left_foot"]]))


def test_kinect_empty_field_is_a_missing_joint_in_a_valid_frame(write):
    lines = SAMPLES["kinect-v1-csv"]().splitlines()
    k = 1 + 3 * KINECT_V1_JOINTS.index("WristRight")
    fields = lines[2].split(",")
    fields[k:k + 3] = ["", "", ""]
    lines[2] = ",".join(fields)
    seq = read_recording(write("e.csv", "\n".join(lines) + "\n"))
    assert seq.valid.all()
    assert np.all(np.isnan(seq.positions[1, INDEX["right_hand"]]))
    assert seq.confidence[1, INDEX["right_hand"]] == 0
    assert seq.confidence[1, INDEX["left_hand"]] == 1


# ------------------------------------------------------------------------------- msr-skeleton

def test_msr_truncated_and_wrong_counts(write):
    text = msr_text(3)
    e = _err(write("t.txt", "\n".join(text.splitlines()[:45]) + "\n"))
    assert "truncated" in e.reason
    e = _err(write("t2.txt", text[:-12]), "msr-skeleton")
    assert "truncated" in e.reason
    lines = text.splitlines()
    lines[7] += " 0.5"
    e = _err(write("c.txt", "\n".join(lines) + "\n"), "msr-skeleton")
    assert "wrong column count" in e.reason
    assert e.line == 8


def test_msr_bad_values_mark_frames_invalid(write):
    lines = msr_text(3).splitlines()
    lines[20 + 4] = "nan nan nan 1.0"        # frame 1
    lines[40 + 2] = "0.1 0.2 3.0 7.5"        # frame 2: confidence out of range
    seq = read_recording(write("b.txt", "\n".join(lines) + "\n"))
    assert list(seq.valid) == [True, False, False]


# --------------------------------------------------------------------------------- utk-joints

def test_utk_repeats_and_steps_back_are_invalid(write):
    seq = read_recording(write("u.txt", utk_text([10, 12, 12, 16, 14, 20])))
    assert list(seq.valid) == [True, True, False, True, False, True]
    assert seq.timestamps[1] == pytest.approx(12 / 30)


def test_utk_nan_inf_and_absurd_values_mark_frames_invalid(write):
    lines = utk_text([10, 12, 16, 20]).splitlines()
    fields = lines[1].split()
    fields[2] = "nan"
    lines[1] = " ".join(fields)
    fields = lines[2].split()
    fields[5] = "inf"
    lines[2] = " ".join(fields)
    fields = lines[3].split()
    fields[1] = "1e6"
    lines[3] = " ".join(fields)
    seq = read_recording(write("n.txt", "\n".join(lines) + "\n"))
    assert list(seq.valid) == [True, False, False, False]
    assert np.all(seq.confidence[1:] == 0)


def test_utk_wrong_counts_non_integer_frames_and_truncation(write):
    lines = utk_text([10, 12, 16]).splitlines()
    bad = lines.copy()
    bad[1] = bad[1].rsplit(maxsplit=3)[0]
    e = _err(write("c.txt", "\n".join(bad) + "\n"))
    assert "wrong column count" in e.reason
    assert e.line == 2
    bad = lines.copy()
    bad[1] = "12.5" + bad[1][2:]
    assert "not an integer" in _err(write("f.txt", "\n".join(bad) + "\n")).reason
    seq = read_recording(write("t.txt", "\n".join(lines)[:-200]))
    assert len(seq) == 2
    assert seq.meta["dropped_torn_line"]


# ------------------------------------------------------------------------------------ the CLI

def test_cli_prints_one_line_and_exits_2(write, capsys):
    path = write("garbage.csv", b"\x89PNG\r\n\x1a\n\x00\x00\x00")
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert err.startswith("wipnav: ")
    assert str(path) in err
    ok = write("ok.txt", SAMPLES["msr-skeleton"]())
    assert main(["inspect", str(ok), "--format", "utk-joints"]) == 2
    err = capsys.readouterr().err.strip()
    assert "not a utk-joints file" in err
    assert err.count("\n") == 0
    assert main(["inspect", str(write("no.txt", "x").parent / "missing.wnr")]) == 2
