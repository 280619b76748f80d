"""VMC out: the character streamed one bundle per tick; a Marionette's FK of the bones is the
character's pose; a sender that cannot send says so once and the simulation runs on."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer

from components.pose import GlobalPose
from game.cli import main
from game.motion import kinematics, quat
from game.sensor.sources import open_source
from game.simulation import Simulation
from game.vmc import bones as vb
from game.vmc.osc import VmcDecoder
from game.vmc.sender import VmcSender
from systems.vmc import VmcOutSystem
from tests.conftest import shared
from tests.vmc.loopback import free_port

WALK = [{"t": 0.0, "action": "stand"}, {"t": 0.5, "action": "walk"}, {"t": 2.5, "action": "turn", "yaw_deg": 30}]


class ListSender:
    """A stand-in for VmcSender that keeps the datagrams."""

    def __init__(self) -> None:
        self.datagrams: list[bytes] = []

    def send(self, data: bytes) -> bool:
        self.datagrams.append(data)
        return True


def marionette_fk(decoded) -> dict[str, np.ndarray]:
    """What a Marionette with the sender's skeleton computes: the world position of every bone by
    FK of the received local positions and rotations under the root (Unity's hierarchy)."""
    parents = vb.present_parents(decoded.names)
    rot = np.array(decoded.rotations)
    pos = np.array(decoded.positions)
    rot[0] = quat.mul(decoded.root_rotation, rot[0])
    pos[0] = decoded.root_position + quat.rotate(decoded.root_rotation, pos[0])
    _, p = kinematics.forward(rot, pos, parents, kinematics.depth_levels(parents))
    return dict(zip(decoded.names, p, strict=True))


def check_ticks(sim, sender, rig, skeleton, ticks: int) -> float:
    """Tick and compare every tick's bundle with the pose; the largest joint error (m)."""
    decoder, worst = VmcDecoder(), 0.0
    for k in range(ticks):
        sim.tick()
        assert len(sender.datagrams) == k + 1                 # one bundle per tick
        (frame,) = decoder.feed(sender.datagrams[-1], now=float(k))
        assert frame.t == pytest.approx(sim.t, abs=1e-5)
        assert frame.names == rig.bones
        g = sim.get(GlobalPose)
        _, positions = vb.bones_to_pose(rig, skeleton, frame.root_position, frame.root_rotation, frame.positions,
                                        frame.rotations)
        worst = max(worst, float(np.abs(positions - g.positions).max()))
        seen = marionette_fk(frame)
        for b, j in zip(rig.bones, rig.joint, strict=True):
            if j >= 0:
                worst = max(worst, float(np.abs(seen[b] - g.positions[j]).max()))
    return worst


def test_every_tick_is_one_bundle_and_fk_of_its_bones_is_the_characters_pose():
    from components.puppet import Retargeting
    from components.skeleton import Skeleton

    sender = ListSender()
    with Simulation(open_source("performer:4", timeline=WALK), level="corridor") as sim:
        system = VmcOutSystem(sender, sim.clock)
        sim.add_system(system)
        skeleton = sim.get(Skeleton)
        worst = check_ticks(sim, sender, system.rig(skeleton, sim.get(Retargeting)), skeleton, 120)
    assert worst < 1e-4          # 0.1 mm: OSC's 32-bit floats at a few metres


@pytest.mark.realdata
def test_the_bandai_character_streams_its_pose_too():
    from components.puppet import Retargeting
    from components.skeleton import Skeleton
    from game.character import character_from_spec

    clip = shared("mocap", "bandai", "dataset-2", "dataset-2_walk_normal_001.bvh")
    sender = ListSender()
    with Simulation(open_source("performer:4", timeline=WALK), character=character_from_spec(f"bandai:{clip}"),
                    level="corridor") as sim:
        system = VmcOutSystem(sender, sim.clock)
        sim.add_system(system)
        skeleton = sim.get(Skeleton)
        worst = check_ticks(sim, sender, system.rig(skeleton, sim.get(Retargeting)), skeleton, 90)
    assert worst < 1e-4


class Marionette:
    """A test Marionette: python-osc's blocking UDP server on an ephemeral loopback port, one
    datagram at a time (so the bundles' messages arrive in order), on a daemon thread."""

    def __init__(self) -> None:
        self.frames: list[dict] = []
        d = Dispatcher()
        d.map("/VMC/Ext/OK", self._ok)
        d.map("/VMC/Ext/T", self._t)
        d.map("/VMC/Ext/Root/Pos", self._root)
        d.map("/VMC/Ext/Bone/Pos", self._bone)
        self.server = BlockingOSCUDPServer(("127.0.0.1", 0), d)
        self.server.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    def _ok(self, _addr, *args):
        self.frames.append({"ok": args, "bones": {}})

    def _t(self, _addr, t):
        self.frames[-1]["t"] = t

    def _root(self, _addr, _name, *v):
        self.frames[-1]["root"] = v

    def _bone(self, _addr, name, *v):
        self.frames[-1]["bones"][name] = v

    def wait_for(self, n: int, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while len(self.frames) < n and time.monotonic() < deadline:
            time.sleep(0.01)

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=2.0)


def test_run_straight_vmc_into_a_marionette_receives_every_tick_in_order_and_the_pose(tmp_path, capsys):
    from game.character import default_character

    m = Marionette()
    try:
        assert main(["run", "straight", "--vmc", f"127.0.0.1:{m.port}", "--out", str(tmp_path), "--quiet"]) == 0
        trace = np.load(tmp_path / "trace.npz")
        ticks = len(trace["t"])
        m.wait_for(ticks)
    finally:
        m.close()
    assert capsys.readouterr().err == ""
    assert len(m.frames) == ticks > 300                              # 100%: every tick
    t = np.array([f["t"] for f in m.frames])
    np.testing.assert_allclose(t, trace["t"], atol=1e-5)              # in order, each tick's time
    assert np.all(np.diff(t) > 0)
    spec = default_character()
    rig = vb.character_rig(spec.skeleton, spec.joint_map)
    worst = 0.0
    for f, positions in zip(m.frames, trace["positions"], strict=True):
        assert f["ok"] == (1, 3, 0, 1)
        raw = np.array([f["bones"][b] for b in rig.bones])
        p, q = vb.from_unity(raw[:, :3], raw[:, 3:])
        rp, rq = vb.from_unity(np.array(f["root"][:3]), np.array(f["root"][3:]))
        _, fk = vb.bones_to_pose(rig, spec.skeleton, rp, rq, p, q)
        worst = max(worst, float(np.linalg.norm(fk - positions, axis=-1).max()))
    print(f"run straight --vmc: {ticks} ticks received, FK vs pose at most {worst * 1e3:.4f} mm")  # noqa: T201
    assert worst <= 1e-3                                               # the 1 mm


def test_a_sender_that_cannot_send_says_so_once_and_the_simulation_runs_on():
    said: list[str] = []
    sender = VmcSender("127.0.0.1", free_port(), report=said.append)      # nobody listens there
    with Simulation(open_source("performer:1", timeline=WALK)) as sim:
        sim.add_system(VmcOutSystem(sender, sim.clock))
        assert sim.run(2.0) == 60
    sender.close()
    assert sender.failed > 0
    assert sender.sent + sender.failed == 60
    assert len(said) == 1
    assert "refused" in said[0].lower()
    assert "goes on" in said[0]


def test_bad_vmc_addresses_are_one_line_and_exit_2(capsys):
    for bad in ("70000", "localhost:x", "no-such-host.invalid:39539"):
        assert main(["run", "straight", "--vmc", bad, "--quiet", "--duration", "0.1"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert err.startswith("wipnav: "), err


def test_the_play_driver_streams_every_tick_and_again_after_a_restart():
    from game.commands.run import vmc_setup
    from game.driver import SimDriver
    from game.level import load_level

    sender = ListSender()
    driver = SimDriver(load_level("corridor"), "performer:2", setup=vmc_setup(sender))
    try:
        for _ in range(5):
            driver.tick(1 / 30)
        driver.restart()
        for _ in range(3):
            driver.tick(1 / 30)
    finally:
        driver.close()
    decoder = VmcDecoder()
    times = [f.t for k, d in enumerate(sender.datagrams) for f in decoder.feed(d, now=float(k))]
    assert times == pytest.approx([k / 30 for k in range(5)] + [k / 30 for k in range(3)], abs=1e-6)
