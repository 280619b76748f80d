"""VMC on the wire: bundles as the Marionette spec reads them, and the decoder's frames, partial
and malformed bundles (python-osc on both sides)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder

from game.vmc import osc
from game.vmc.bones import BODY_BONES, REQUIRED

IDENTITY = [0.0, 0.0, 0.0, 1.0]
BONES = [b for b in BODY_BONES if b in REQUIRED or b == "Neck"]


def bones_rows(names=BONES, y=0.0):
    return [(n, [0.0, y + 0.1 * k, 0.0], IDENTITY) for k, n in enumerate(names)]


def frame(t, names=BONES, y=0.0):
    rows = bones_rows(names, y)
    return osc.frame_bundle(t, True, tuple(names), np.array([p for _, p, _ in rows]), np.array([q for *_, q in rows]),
                            (np.zeros(3), np.array(IDENTITY)))


def bundle_of(*messages):
    bb = OscBundleBuilder(IMMEDIATELY)
    for m in messages:
        bb.add_content(m)
    return bb.build().dgram


def test_a_frame_is_one_bundle_ok_time_root_then_bones_typed_as_the_spec_says():
    b = OscBundle(frame(1.5))
    msgs = list(b)
    assert [m.address for m in msgs[:3]] == ["/VMC/Ext/OK", "/VMC/Ext/T", "/VMC/Ext/Root/Pos"]
    assert msgs[0].params == [1, 3, 0, 1]                       # loaded, calibrated, normal mode, tracked
    assert msgs[1].params == [1.5]
    assert msgs[2].params[0] == "root"
    assert len(msgs[2].params) == 8
    bones = msgs[3:]
    assert [m.address for m in bones] == ["/VMC/Ext/Bone/Pos"] * len(BONES)
    assert [m.params[0] for m in bones] == BONES
    # type tags: a string then seven 32-bit floats
    assert bones[0].dgram.split(b",")[1].startswith(b"sfffffff")


def test_the_encoders_bytes_are_python_oscs_builders_bytes(rng):
    """FrameEncoder packs the floats itself (python-osc's builders are slow): the same datagram."""
    names = tuple(BONES)
    p, q = rng.normal(size=(len(names), 3)), rng.normal(size=(len(names), 4))
    root = (rng.normal(size=3), rng.normal(size=4))
    bb = OscBundleBuilder(IMMEDIATELY)
    for m in (osc.message(osc.OK, 1, 3, 0, 1), osc.message(osc.TIME, 12.25),
              osc.message(osc.ROOT, "root", *root[0], *root[1]),
              *(osc.message(osc.BONE, n, *p[k], *q[k]) for k, n in enumerate(names))):
        bb.add_content(m)
    assert osc.frame_bundle(12.25, True, names, p, q, root) == bb.build().dgram
    lost = OscBundleBuilder(IMMEDIATELY)
    lost.add_content(osc.message(osc.OK, 1, 3, 0, 0))
    lost.add_content(osc.message(osc.TIME, 3.0))
    assert osc.frame_bundle(3.0, False) == lost.build().dgram


def test_one_bundle_per_frame_gives_one_frame_at_its_sender_time():
    d = osc.VmcDecoder()
    out = [f for k in range(3) for f in d.feed(frame(10.0 + k / 30), now=100.0 + k)]
    assert [f.t for f in out] == pytest.approx([10.0, 10.0 + 1 / 30, 10.0 + 2 / 30])
    assert out[0].names == tuple(BONES)
    assert out[0].tracked
    # Unity -> wipnav on the way in: a bone 0.1 m up stays up; x is mirrored
    assert out[0].positions[1, 1] == pytest.approx(0.1)
    assert d.frames == 3
    assert d.malformed == d.partial == 0


def test_bones_then_ok_and_t_as_separate_messages_like_the_reference_performer():
    """Virtual Motion Capture sends the bones in one bundle, then /VMC/Ext/OK and /VMC/Ext/T:
    a frame closes at the end of the bones' bundle, timed by the sender's clock carried on."""
    d = osc.VmcDecoder()
    bones = bundle_of(*(osc.message(osc.BONE, n, *p, *q) for n, p, q in bones_rows()))
    t_msg = osc.message(osc.TIME, 5.0).dgram
    assert d.feed(t_msg, now=1.0) == []
    first = d.feed(bones, now=1.04)
    assert d.feed(osc.message(osc.OK, 1).dgram, now=1.041) == []
    assert d.feed(osc.message(osc.TIME, 5.04).dgram, now=1.041) == []
    second = d.feed(bones, now=1.08)
    assert [f.t for f in first + second] == pytest.approx([5.04, 5.04 + (1.08 - 1.041)], abs=1e-6)
    assert d.partial == 0


def test_bones_split_over_two_datagrams_make_one_frame():
    d = osc.VmcDecoder()
    half = len(BONES) // 2
    a = bundle_of(osc.message(osc.TIME, 2.0), *(osc.message(osc.BONE, n, *p, *q) for n, p, q in bones_rows()[:half]))
    b = bundle_of(*(osc.message(osc.BONE, n, *p, *q) for n, p, q in bones_rows()[half:]))
    assert d.feed(a, now=0.0) == []
    out = d.feed(b, now=0.001)
    assert len(out) == 1
    assert out[0].t == pytest.approx(2.001)
    assert len(out[0].names) == len(BONES)


def test_a_partial_bundle_is_counted_and_skipped_and_the_next_frame_decodes():
    d = osc.VmcDecoder()
    missing = [n for n in BONES if n != "LeftFoot"]
    assert d.feed(frame(1.0, missing), now=0.0) == []            # waits: more bones may follow
    out = d.feed(frame(1.033), now=0.033)                        # ... but a new frame began
    assert d.partial == 1
    assert len(out) == 1
    assert out[0].t == pytest.approx(1.033)
    assert "LeftFoot" in out[0].names


def test_ok_saying_tracking_is_lost_makes_an_untracked_frame():
    d = osc.VmcDecoder()
    out = d.feed(osc.frame_bundle(3.0, False), now=0.0)
    assert len(out) == 1
    assert not out[0].tracked
    assert out[0].t == 3.0
    out = d.feed(osc.message(osc.OK, 0).dgram, now=0.1)          # v1: loaded = 0
    assert len(out) == 1
    assert not out[0].tracked
    assert d.untracked == 2


def test_other_addresses_and_bones_wipnav_does_not_use_are_read_past():
    d = osc.VmcDecoder()
    extra = bundle_of(osc.message("/VMC/Ext/Blend/Val", "A", 0.5), osc.message("/VMC/Ext/Blend/Apply"),
                      osc.message(osc.BONE, "LeftIndexProximal", 0.0, 0.0, 0.0, *IDENTITY),
                      osc.message(osc.BONE, "Tail", 0.0, 0.0, 0.0, *IDENTITY),
                      osc.message("/VMC/Ext/Cam", "Camera", 0.0, 0.0, 0.0, *IDENTITY, 60.0))
    assert d.feed(extra, now=0.0) == []
    assert d.malformed == 0
    assert len(d.feed(frame(1.0), now=0.1)) == 1


@pytest.mark.parametrize(("why", "dgram"), [
    ("garbage", b"\x00\x01garbage\xff" * 7),
    ("empty", b""),
    ("truncated", frame(1.0)[:-13]),
    ("NaN position", bundle_of(osc.message(osc.BONE, "Hips", float("nan"), 0.0, 0.0, *IDENTITY))),
    ("infinite quaternion", bundle_of(osc.message(osc.BONE, "Hips", 0.0, 0.0, 0.0, float("inf"), 0.0, 0.0, 1.0))),
    ("zero quaternion", bundle_of(osc.message(osc.BONE, "Hips", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))),
    ("too few numbers", bundle_of(osc.message(osc.BONE, "Hips", 0.0, 0.0, 0.0, 1.0))),
    ("a string for a number", bundle_of(osc.message(osc.BONE, "Hips", "x", 0.0, 0.0, *IDENTITY))),
    ("no name", bundle_of(osc.message(osc.BONE, 1.0, 0.0, 0.0, 0.0, *IDENTITY))),
    ("a position 1e9 m out", bundle_of(osc.message(osc.ROOT, "root", 1e9, 0.0, 0.0, *IDENTITY))),
    ("a time that is a string", bundle_of(osc.message(osc.TIME, "now"))),
    ("OK of a float", bundle_of(osc.message(osc.OK, 1.0))),
])
def test_a_malformed_datagram_is_counted_and_skipped_whole(why, dgram):
    d = osc.VmcDecoder()
    good = frame(2.0)
    # a bad datagram between the halves of nothing: it must not leave half a frame behind
    assert d.feed(dgram, now=0.0) == [], why
    assert d.malformed == 1
    assert d.last_error
    out = d.feed(good, now=0.1)
    assert len(out) == 1
    assert out[0].t == 2.0
    assert d.frames == 1


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_mutated_bundles_never_raise_and_never_give_a_non_finite_frame(data):
    good = frame(1.0)
    raw = bytearray(good)
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        i = data.draw(st.integers(0, max(0, len(raw) - 1)))
        if kind == "flip" and raw:
            raw[i] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "cut":
            del raw[i:]
        else:
            raw[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    d = osc.VmcDecoder()
    for f in d.feed(bytes(raw), now=0.0) + d.feed(good, now=0.1):
        if f.tracked:
            assert np.all(np.isfinite(f.positions))
            assert np.all(np.isfinite(f.rotations))
            np.testing.assert_allclose(np.linalg.norm(f.rotations, axis=1), 1.0, atol=1e-9)
        assert np.isfinite(f.t)
    assert d.datagrams == 2
