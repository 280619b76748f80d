"""Levelling the sensor (game.sensor.level, SensorSettings.level): known answers on a constructed
skeleton seen by a tilted sensor, the estimate's window and bound in SensorSystem, and real
recordings whose skeletons stand off the vertical (MSR Action3D) coming out upright."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sensor import SensorInput
from game.config import SensorSettings
from game.motion import quat
from game.sensor import level as lv
from game.sensor.frame import INDEX, NUM_JOINTS, SensorFrame
from systems.sensor import SensorSystem
from tests.conftest import shared
from tests.sensor.test_unswap_feet import skeleton


def tilted(P: np.ndarray, pitch: float) -> np.ndarray:
    """P as a sensor tilted so that an upright body's axis reads `pitch` about its X axis (rad)."""
    c, s = math.cos(pitch), math.sin(pitch)
    out = P.copy()
    out[:, 1] = c * P[:, 1] - s * P[:, 2]
    out[:, 2] = s * P[:, 1] + c * P[:, 2]
    return out


def test_the_body_pitch_is_the_neck_over_the_feet():
    assert lv.body_pitch(skeleton()) == pytest.approx(0.0)
    assert lv.body_pitch(tilted(skeleton(), math.radians(7.0))) == pytest.approx(math.radians(7.0))
    assert lv.body_pitch(tilted(skeleton(), math.radians(-4.0))) == pytest.approx(math.radians(-4.0))
    missing = skeleton()
    missing[INDEX["right_foot"]] = np.nan
    assert math.isnan(lv.body_pitch(missing))
    # a small child's body (neck 0.8 m over the feet) is measured as an adult's is
    child = skeleton() * np.array([1.0, 0.6, 1.0])
    assert lv.body_pitch(tilted(child, math.radians(5.0))) == pytest.approx(math.radians(5.0))
    # a neck under the feet is no standing body (a tracker's flipped skeleton): nothing measured
    flipped = skeleton() * np.array([1.0, -1.0, 1.0])
    assert math.isnan(lv.body_pitch(flipped))


def test_levelling_undoes_the_tilt_of_positions_and_orientations():
    P = skeleton()
    seen = tilted(P, 0.12)
    upright, none = lv.level_rows(seen, None, 0.12)
    assert none is None
    assert np.allclose(upright, P)
    # an orientation the tilted sensor reports is the upright one turned by the tilt: undone the same way
    q_up = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.4)
    q_seen = quat.mul(quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), 0.12), q_up)
    _, q = lv.level_rows(seen, np.tile(q_seen, (NUM_JOINTS, 1)), 0.12)
    assert np.allclose(q, np.tile(q_up, (NUM_JOINTS, 1)))
    assert lv.tilt_estimate([0.1, 0.3, 0.2], math.radians(15.0)) == pytest.approx(0.2)
    assert lv.tilt_estimate([0.5, 0.6], math.radians(15.0)) == pytest.approx(math.radians(15.0))
    assert lv.tilt_estimate([], 1.0) == 0.0


def _feed(system: SensorSystem, inp: SensorInput, frames: list[SensorFrame]) -> list[SensorFrame]:
    out, prev = [], None
    for f in frames:
        prev = system._level(inp, f, prev)  # noqa: SLF001
        out.append(prev)
    return out


def test_the_tilt_is_the_median_over_the_first_second_then_kept():
    system = SensorSystem(clock=None, settings=SensorSettings(level=True, level_s=1.0))
    inp = SensorInput()
    pitch = math.radians(6.0)
    frames = [SensorFrame(k / 30.0, tilted(skeleton(), pitch), np.ones(NUM_JOINTS)) for k in range(45)]
    # a bow in the second half of the recording tilts the body axis: measured no more
    frames[40:] = [SensorFrame(k / 30.0, tilted(skeleton(), pitch + 0.5), np.ones(NUM_JOINTS)) for k in range(40, 45)]
    out = _feed(system, inp, frames)
    assert inp.tilt == pytest.approx(pitch)
    assert len(inp.tilt_samples) == 31                 # 1 s at 30 frames/s: frames 0..30
    assert np.allclose(out[10].positions, skeleton())  # upright from the first frame (its own estimate)
    assert lv.body_pitch(out[44].positions) == pytest.approx(0.5)
    assert out[0].timestamp == frames[0].timestamp
    assert np.array_equal(out[0].confidence, frames[0].confidence)


def test_frames_without_the_feet_wait_and_the_bound_holds():
    system = SensorSystem(clock=None, settings=SensorSettings(level=True, level_max_deg=10.0))
    inp = SensorInput()
    no_feet = skeleton()
    no_feet[INDEX["left_foot"]] = np.nan
    out = _feed(system, inp, [SensorFrame(0.0, no_feet, np.ones(NUM_JOINTS)),
                              SensorFrame(1 / 30, tilted(skeleton(), 0.5), np.ones(NUM_JOINTS))])
    assert np.array_equal(out[0].positions, no_feet, equal_nan=True)   # nothing known yet
    assert inp.tilt == pytest.approx(math.radians(10.0))      # 29 degrees seen: no sensor tilts that far


def test_off_the_frames_pass_as_they_come():
    frames = [SensorFrame(0.0, tilted(skeleton(), 0.1), np.ones(NUM_JOINTS))]

    class Source:
        name, has_orientations, nominal_fps, finished = "t", False, 30.0, False

        def poll(self, t):
            return frames[0]

        def close(self):
            pass

    import esper

    from components.sensor import SensorLink
    from game.clock import Clock

    for level, expect in ((False, frames[0].positions), (True, skeleton())):
        esper.switch_world(f"level-{level}")
        ent = esper.create_entity(SensorLink(Source()), SensorInput())
        SensorSystem(Clock(), SensorSettings(level=level)).process(1 / 30)
        got = esper.component_for_entity(ent, SensorInput).frame.positions
        esper.switch_world("default")
        esper.delete_world(f"level-{level}")
        assert np.allclose(got, expect)


@pytest.mark.realdata
def test_msr_skeletons_stand_upright_once_levelled():
    """MSR Action3D's skeletons stand 6-7 degrees off the vertical; levelled, within a degree over
    the rest of the clip (the estimate is the first second's)."""
    from game.sensor.formats import read_recording

    root = shared("kinect", "msr-action3d-dev")
    files = sorted(root.rglob("a0[1-3]_s0[1-3]_e01_skeleton3D.txt"))
    assert len(files) >= 6
    system = SensorSystem(clock=None, settings=SensorSettings(level=True))
    before, after = [], []
    for path in files:
        seq = read_recording(path)
        inp, prev, out = SensorInput(), None, []
        for k in range(len(seq.positions)):
            f = SensorFrame(float(seq.timestamps[k]), seq.positions[k], seq.confidence[k])
            if f.usable:
                prev = system._level(inp, f, prev)  # noqa: SLF001
                out.append(prev)
        raw = [lv.body_pitch(p) for p in seq.positions]
        before.append(np.nanmedian(raw))
        after.append(np.nanmedian([lv.body_pitch(f.positions) for f in out]))
    assert np.median(np.abs(np.degrees(before))) > 4.0
    assert np.median(np.abs(np.degrees(after))) < 1.0
