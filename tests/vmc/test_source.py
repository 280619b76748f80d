"""The vmc: source over loopback (127.0.0.1, ephemeral ports, every wait bounded): frames as sent,
newest-first polling, silence as the user leaving the view, bad datagrams counted, bad specs."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from components.locomotion import Locomotion
from components.navigation import Navigation
from game.errors import InputError, SensorUnavailable
from game.sensor.frame import FrameSequence
from game.sensor.performer import VirtualPerformer
from game.sensor.sources import open_source
from game.simulation import Simulation
from game.vmc.osc import VmcDecoder
from game.vmc.performer import RecordingPerformer, send_recording
from game.vmc.sender import VmcSender
from game.vmc.source import VmcSource
from tests.vmc.test_humanoid import performer_walk


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_frames_over_loopback_are_the_frames_decoded_in_process():
    seq = performer_walk(seconds=4.0)
    perf = RecordingPerformer(seq)
    src = VmcSource(0)                                  # port 0: a free one
    try:
        assert src.name == f"vmc:127.0.0.1:{src.port}"
        with VmcSender("127.0.0.1", src.port, blocking=True) as sender:
            assert send_recording(perf, sender) == len(seq)
        got = src.collect(count=len(seq), silence=1.0, first_wait=5.0)
    finally:
        src.close()
    d = VmcDecoder()
    local = FrameSequence.from_frames([src.sensor_frame(f) for k, b in enumerate(perf.bundles())
                                       for f in d.feed(b, now=float(k))])
    assert len(got) == len(seq)
    np.testing.assert_array_equal(got.timestamps, local.timestamps)
    np.testing.assert_array_equal(got.positions, local.positions)
    assert src.decoder.malformed == 0
    assert src.decoder.partial == 0


def test_poll_gives_the_newest_frame_and_silence_is_the_user_leaving_the_view():
    clock = FakeClock()
    seq = performer_walk(seconds=1.0)
    perf = RecordingPerformer(seq)
    src = VmcSource(0, threaded=False, clock=clock, silence_s=0.5)
    try:
        with VmcSender("127.0.0.1", src.port, blocking=True) as sender:
            assert src.poll(0.0) is None                    # nothing yet, and no silence before the first
            for i in range(3):
                sender.send(perf.bundle(i))
            f = src.poll(0.0)
            assert f.tracked
            assert f.timestamp == pytest.approx(perf.times[2])      # the newest; the two before dropped
            assert src.poll(0.0) is None
            clock.t = 0.4
            assert src.poll(0.0) is None
            clock.t = 0.6
            lost = src.poll(0.0)
            assert not lost.tracked                                 # once
            assert "silent" in src.status
            assert src.poll(0.0) is None
            sender.send(perf.bundle(3))                             # the sender is back
            assert src.poll(0.0).tracked
            assert src.status == "receiving"
    finally:
        src.close()


def test_malformed_and_partial_datagrams_over_the_socket_are_counted_never_raised():
    seq = performer_walk(seconds=0.5)
    perf = RecordingPerformer(seq)
    src = VmcSource(0, threaded=False)
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for junk in (b"", b"#bundle\x00\x00", b"\xff" * 40, perf.bundle(0)[:57]):
            raw.sendto(junk, ("127.0.0.1", src.port))
        raw.sendto(perf.bundle(1), ("127.0.0.1", src.port))
        f = src.poll(0.0)
    finally:
        raw.close()
        src.close()
    assert f.tracked
    assert src.decoder.datagrams == 5
    assert src.decoder.malformed == 4


def test_a_port_in_use_is_one_line():
    a = VmcSource(0)
    try:
        with pytest.raises(SensorUnavailable, match=r"vmc:127\.0\.0\.1:\d+: cannot listen"):
            VmcSource(a.port)
    finally:
        a.close()


@pytest.mark.parametrize(("spec", "options", "message"), [
    ("vmc:", {}, "needs a port"),
    ("vmc:abc", {}, "is not [HOST:]PORT"),
    ("vmc:99999", {}, "out of range"),
    ("vmc:0", {"speed": 2}, "unknown option 'speed'"),
    ("vmc:0", {"port": 5}, "come from the spec"),
])
def test_bad_vmc_specs_are_input_errors_naming_the_spec(spec, options, message):
    with pytest.raises(InputError) as e:
        open_source(spec, **options)
    assert message in str(e.value)
    assert spec in str(e.value)


def test_open_source_opens_a_marionette_with_its_options():
    src = open_source("vmc:127.0.0.1:0", orientations=True, height=1.6)
    try:
        assert isinstance(src, VmcSource)
        assert src.has_orientations
        assert src.live
        assert not src.finished
    finally:
        src.close()
    assert src.finished


def test_a_sender_stopped_mid_walk_stops_the_character_and_it_resumes_without_a_false_start():
    """Issue 9's stop bound through VMC: the Performer goes silent 4 s in, while the user walks;
    the character is still 0.5 s later; the user comes back standing at 5.5 s: no forward motion."""
    tl = [{"t": 0.0, "action": "stand"}, {"t": 1.0, "action": "walk"}, {"t": 5.0, "action": "stand"}]
    seq = VirtualPerformer(seed=3, timeline=tl, has_orientations=False).generate(9.0)[0]
    perf = RecordingPerformer(seq)
    clock = FakeClock()
    src = VmcSource(0, threaded=False, clock=clock)
    speeds, walking = [], []
    with VmcSender("127.0.0.1", src.port, blocking=True) as sender, Simulation(src) as sim:
        for i in range(len(seq)):                     # one frame per tick, as a live Performer sends them
            clock.t = i / 30
            if not 4.0 <= perf.times[i] < 5.5:
                sender.send(perf.bundle(i))
            sim.tick()
            speeds.append(sim.get(Locomotion).speed)
            walking.append(sim.get(Navigation).active)
    t = np.arange(len(seq)) / 30
    speeds = np.array(speeds)
    assert np.any(np.array(walking)[(t > 2.5) & (t < 4.0)])          # it walked before the silence
    assert np.all(speeds[(t >= 4.5) & (t < 5.5)] < 0.05)             # still within 0.5 s of it
    assert np.all(speeds[t >= 5.5] < 0.05)                           # back, standing: no false start
    assert src.status == "closed"
