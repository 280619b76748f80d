"""Importers on the real recordings in ../shared/data/kinect (Kinder-Gator, MSR Action3D, UTKinect).

Also the evidence for the choices in docs/sensor.md: the axes of each format, MSR's joint order,
UTKinect's frame-number clock, and why our feet are the Ankle joints and our hands the Wrists.
"""

from __future__ import annotations

import numpy as np
import pytest

from game.sensor.formats import detect_format, measured_fps, read_recording
from game.sensor.frame import INDEX
from game.sensor.importers import KINECT_V1_JOINTS
from tests.conftest import shared

pytestmark = pytest.mark.realdata


def kinder_gator_files() -> list:
    root = shared("kinect", "kinder-gator-dev")
    files = sorted(root.glob("*/*.csv"))
    assert len(files) >= 140, "Kinder-Gator dev set should have ~150 recordings"
    return files


def _data_rows(path) -> int:
    return sum(1 for line in path.read_text().splitlines()[1:] if line.strip())


def test_every_kinder_gator_recording_loads_with_all_rows_at_about_31_fps():
    files = kinder_gator_files()
    assert {f.parent.name for f in files} == {"Adults", "Children"}
    for path in files:
        seq = read_recording(path)
        assert seq.meta["format"] == "kinect-v1-csv"
        assert len(seq) == _data_rows(path), path.name
        assert 29.0 <= measured_fps(seq) <= 33.0, path.name
        assert seq.orientations is None
        assert not seq.meta["has_orientations"]
        assert seq.valid.mean() > 0.98, path.name
        assert np.all(np.isfinite(seq.positions[seq.valid])), path.name


def test_kinder_gator_is_already_in_the_sensor_frame():
    """+Y up (head above feet), +Z away (the user ~3 m out), the user's right hand toward +X.

    The hip line's sign is what is checked: a child's Kinect hips are as little as 7.6 cm apart."""
    for path in kinder_gator_files():
        p = read_recording(path).positions
        assert np.median(p[:, INDEX["head"], 1] - p[:, INDEX["left_foot"], 1]) > 0.5      # (a child: 0.69 m)
        assert 2.0 < np.median(p[:, INDEX["torso"], 2]) < 4.5
        assert np.median(p[:, INDEX["right_shoulder"], 0] - p[:, INDEX["left_shoulder"], 0]) > 0.15
        assert np.median(p[:, INDEX["right_hip"], 0] - p[:, INDEX["left_hip"], 0]) > 0.04


def test_kinder_gator_repeated_timestamps_become_invalid_frames():
    path = shared("kinect", "kinder-gator-dev", "Adults", "POSE-p577_17-Walk-in-place-1469806851121.csv")
    seq = read_recording(path)
    t = np.loadtxt(path, delimiter=",", skiprows=1, usecols=[0]) / 1000.0
    repeats = np.flatnonzero(np.diff(t) <= 0) + 1
    assert len(repeats) == 1
    assert list(np.flatnonzero(~seq.valid)) == list(repeats)
    assert np.all(seq.confidence[repeats] == 0)


def _raw_kinect(path) -> np.ndarray:
    a = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(1, 61))
    return a.reshape(len(a), 20, 3)


def test_ankle_and_wrist_are_steadier_than_foot_and_hand_in_kinect_v1():
    """Why feet <- Ankle and hands <- Wrist: while people stand still (raise a hand, point, stop),
    the Ankle joints jitter far less than the Foot joints, and the Wrists less than the Hands."""
    ratios_foot, ratios_hand = [], []
    root = shared("kinect", "kinder-gator-dev")
    for pattern in ("*Raise-your-hand*", "*Point-at-the-camera*", "*Signal-someone-to-stop*"):
        for path in sorted(root.glob(f"*/{pattern}")):
            j = _raw_kinect(path)
            jerk = np.median(np.linalg.norm(j[2:] - 2 * j[1:-1] + j[:-2], axis=2), axis=0)
            k = KINECT_V1_JOINTS.index
            ratios_foot.append((jerk[k("AnkleLeft")] + jerk[k("AnkleRight")]) /
                               (jerk[k("FootLeft")] + jerk[k("FootRight")]))
            ratios_hand.append((jerk[k("WristLeft")] + jerk[k("WristRight")]) /
                               (jerk[k("HandLeft")] + jerk[k("HandRight")]))
    assert len(ratios_foot) >= 12
    assert np.median(ratios_foot) < 0.6
    assert np.median(ratios_hand) < 0.85


def msr_files() -> list:
    files = sorted(shared("kinect", "format-samples", "msr-action3d").glob("*_skeleton3D.txt"))
    assert len(files) == 3
    return files


def test_msr_samples_load_at_15_fps_twenty_lines_a_frame():
    for path in msr_files():
        assert detect_format(path) == "msr-skeleton"
        seq = read_recording(path)
        lines = sum(1 for line in path.read_text().splitlines() if line.strip())
        assert len(seq) == lines // 20
        assert measured_fps(seq) == pytest.approx(15.0)
        assert seq.valid.all()
        assert seq.orientations is None
        assert np.all(seq.confidence[:, [INDEX["neck"], INDEX["torso"]]] >= 0.5)   # derived joints


def test_msr_axes_and_joint_order_from_the_data():
    """Y up in metres (head ~1.7 m above the feet), Z depth ~2.6 m, the feet in front of the ankles
    (the user faces the sensor), and in a01 (high arm wave, done with the right arm as MSR asked its
    subjects) the raised arm is the one we map to right_*, at +X of the left one."""
    for path in msr_files():
        p = read_recording(path).positions
        assert np.median(p[:, INDEX["head"], 1] - p[:, INDEX["left_foot"], 1]) > 1.2
        assert 2.0 < np.median(p[:, INDEX["torso"], 2]) < 3.5
        assert np.median(p[:, INDEX["right_shoulder"], 0] - p[:, INDEX["left_shoulder"], 0]) > 0.2
    wave = read_recording(next(f for f in msr_files() if f.name.startswith("a01"))).positions
    rise = np.ptp(wave[:, :, 1], axis=0)
    assert rise[INDEX["right_hand"]] > 0.5 > rise[INDEX["left_hand"]] * 3
    raw = np.loadtxt(next(f for f in msr_files() if f.name.startswith("a01"))).reshape(-1, 20, 4)
    ankles, feet = raw[:, [15, 16], 2], raw[:, [17, 18], 2]   # MSR order: ankles 16-17, feet 18-19
    assert np.all(np.median(feet, axis=0) < np.median(ankles, axis=0))


def utk_file():
    return shared("kinect", "format-samples", "utkinect", "joints_s01_e01.txt")


def test_utk_sample_loads_with_its_frame_clock_and_marks_repeats():
    path = utk_file()
    assert detect_format(path) == "utk-joints"
    seq = read_recording(path)
    numbers = np.loadtxt(path, usecols=[0])
    assert len(seq) == len(numbers) == 560
    assert 5.0 <= measured_fps(seq) <= 16.0
    assert seq.timestamps[-1] - seq.timestamps[0] == pytest.approx((numbers[-1] - numbers[0]) / 30.0)
    bad = np.flatnonzero(np.diff(numbers) <= 0) + 1
    assert len(bad) > 5
    assert set(np.flatnonzero(~seq.valid)) == set(bad)
    assert np.all(seq.confidence[bad] == 0)


def test_utk_frame_numbers_count_30_hz():
    """In the labelled 'walk' (frames 252-390) the left ankle lifts about every 33 frame numbers:
    a 1.1 s stride if the numbers count 30 Hz frames, an implausible 2.2 s at 15 Hz."""
    labels = shared("kinect", "format-samples", "utkinect", "actionLabel.txt").read_text()
    assert "walk: 252 390" in labels
    seq = read_recording(utk_file())
    n = seq.meta["frame_numbers"]
    walk = (n >= 252) & (n <= 400) & seq.valid
    y = seq.positions[walk, INDEX["left_foot"], 1]
    peaks = n[walk][1:-1][(y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > np.median(y) + 0.05)]
    stride = np.median(np.diff(peaks))
    assert 25 <= stride <= 45
    assert 0.8 <= stride / 30.0 <= 1.5


def test_utk_is_in_the_sensor_frame():
    p = read_recording(utk_file()).positions
    assert np.median(p[:, INDEX["head"], 1] - p[:, INDEX["left_foot"], 1]) > 1.0
    assert np.nanmedian(p[:, INDEX["right_shoulder"], 0] - p[:, INDEX["left_shoulder"], 0]) > 0.1


def test_recordings_in_a_folder_are_found_by_content_in_path_order(tmp_path):
    from game.sensor.formats import recordings_in

    frame = "\n".join("0.1 0.2 2.5 1" for _ in range(20)) + "\n"
    (tmp_path / "z").mkdir()
    (tmp_path / "z" / "a01_s01_e01_skeleton3D.txt").write_text(frame * 3)
    (tmp_path / "b.dat").write_text(frame * 3)                      # any name: the content decides
    (tmp_path / "README.txt").write_text("MSR Action3D, subjects 1-3\n")
    (tmp_path / ".cache").mkdir()
    (tmp_path / ".cache" / "c.txt").write_text(frame)               # hidden folders are passed over
    assert recordings_in(tmp_path) == [tmp_path / "b.dat", tmp_path / "z" / "a01_s01_e01_skeleton3D.txt"]
    assert recordings_in(tmp_path, "msr-skeleton") == recordings_in(tmp_path)
    assert recordings_in(tmp_path, "kinect-v1-csv") == []
