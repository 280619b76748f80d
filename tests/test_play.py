"""`wipnav play` and its SimDriver: the keys drive the performer, the HUD and snapshot come from the
simulation's components; real windows (Xvfb) and EGL show the character, the obstacles and a contact
colour; with no display it runs the demo scenario headless; a missing OpenNI runtime is one line."""

from __future__ import annotations

import dataclasses
import json
import math
import textwrap

import numpy as np
import pytest

from game.config import SimConfig
from game.driver import KEY_HELP, SimDriver
from game.level import load_level
from game.body.fit import COLOURS
from game.render.geometry import BODY, CONTACT
from tests.render.conftest import display  # noqa: F401  (the Xvfb fixture)
from tests.render.helpers import colour_mask, load_png, run_python

SIZE = (640, 400)


def ticks(driver: SimDriver, seconds: float) -> None:
    for _ in range(int(round(seconds / driver.config.dt))):
        driver.tick(driver.config.dt)


# -- the driver, without a window ------------------------------------------------------------------

def test_keys_drive_the_performer_and_the_hud_reads_the_simulation():
    d = SimDriver(load_level("corridor"), "performer:3")
    p = d.source
    try:
        assert d.press("w")
        ticks(d, 3.0)
        loc = d.sim.locomotion
        assert loc.state == "walking"
        assert loc.position[2] > load_level("corridor").start_position[2] + 0.8
        assert d.press("left")
        ticks(d, 1.0)
        assert math.degrees(p.state["torso_yaw"] - p.state["heading"]) == pytest.approx(15.0, abs=3.0)
        assert d.press("c")
        before = p.ground_truth().target_cadence[-1]
        assert d.press("up")
        ticks(d, 0.1)
        assert p.ground_truth().target_cadence[-1] == pytest.approx(before + 0.2)
        assert d.press("v")
        ticks(d, 0.2)
        assert p.state["waving"]
        snap = d.snapshot()
        hud = snap.hud
        assert hud.state == "walking"
        assert hud.target_speed > 0.5
        assert hud.speed > 0.3
        assert 1.0 < hud.cadence < 3.0
        assert np.all(np.isfinite(hud.p_max))
        assert np.all(np.isfinite(hud.v_max))
        assert hud.time == pytest.approx(d.sim.t)
        assert "performer:3: walking in place" in hud.text
        assert KEY_HELP in hud.text
        assert "walk_in_place start" in hud.text
        assert snap.sensor is not None
        assert len(snap.trail) > 5
        np.testing.assert_allclose(snap.position, loc.position)
        assert d.press("w")                                     # again: stop (from the next frame)
        ticks(d, 0.1)
        assert p.mode == "stand"
        assert not d.press("x")
    finally:
        d.close()


def test_the_hud_shows_no_cadence_for_a_standing_user():
    d = SimDriver(load_level("demo"), "performer:0")
    try:
        shown = []
        for _ in range(10):                     # the performer stands still, swaying, for 10 s
            ticks(d, 1.0)
            shown.append(d.snapshot().hud.cadence)
        assert d.sim.locomotion.state != "walking"
        assert all(math.isnan(c) for c in shown[3:]), shown     # stray lift-offs are no cadence
        assert d.press("w")
        ticks(d, 3.0)
        assert 1.0 < d.snapshot().hud.cadence < 3.0
        assert d.press("w")
        ticks(d, 4.0)
        assert math.isnan(d.snapshot().hud.cadence)             # stopped: "-" again
    finally:
        d.close()


def test_restart_and_switch_level_start_a_fresh_simulation():
    d = SimDriver(load_level("corridor"), "performer:3")
    try:
        d.press("w")
        ticks(d, 2.0)
        first = d.source
        d.restart()
        assert d.sim.t == 0.0
        assert d.source is not first
        assert len(d.trail) == 1
        assert d.source.mode == "stand"
        d.switch_level(load_level("wall"))
        assert d.level.name == "wall"
        np.testing.assert_allclose(d.sim.locomotion.position, load_level("wall").start_position)
    finally:
        d.close()


def test_autopilot_walks_and_steers_toward_the_waypoints():
    config = SimConfig()
    config = dataclasses.replace(config, locomotion=dataclasses.replace(config.locomotion, heading_mode="rate"))
    d = SimDriver(load_level("slalom"), "performer:3", config=config, autopilot=True)
    try:
        assert "autopilot ON" in d.hud_text()
        ticks(d, 7.0)
        assert d.source.mode == "walk"
        x, z = d.sim.locomotion.position[[0, 2]]
        assert z > -10.0
        assert x > 0.3                                          # toward the first side waypoint (1.5, -8)
        assert d.press("a")                                     # off: the torso comes back to the front
        assert d.pilot is None
        assert "autopilot ON" not in d.hud_text()
    finally:
        d.close()


def test_a_recording_drives_the_window_but_takes_no_keys(tmp_path):
    from game.sensor.performer import VirtualPerformer
    from game.sensor.recording import write_recording

    rec = tmp_path / "walk.wnr"
    write_recording(rec, VirtualPerformer(seed=2, timeline=[(0, "stand"), (0.5, "walk")]).generate(2.0)[0])
    d = SimDriver(load_level("corridor"), f"replay:{rec}")
    try:
        assert not d.steerable
        assert not d.press("w")
        ticks(d, 2.5)
        assert "(ended: R restarts)" in d.hud_text()
        assert d.snapshot().sensor is not None
    finally:
        d.close()


# -- real windows, EGL, no display ---------------------------------------------------------------------

def assert_scene(path, level_name: str) -> dict[str, int]:
    """The picture shows the character (the skinned body's shirt, play's default), the level's
    obstacle colours and a sole in contact green."""
    img = load_png(path)
    assert img.shape == (SIZE[1], SIZE[0], 4)
    body = colour_mask(img, COLOURS["shirt"], hue_tol=6)
    obstacles = np.zeros(img.shape[:2], dtype=bool)
    for ob in load_level(level_name).obstacles:
        if ob.kind != "boundary":
            obstacles |= colour_mask(img, ob.color)
    contact = colour_mask(img, CONTACT)
    counts = {"body": int(body.sum()), "obstacles": int(obstacles.sum()), "contact": int(contact.sum())}
    assert counts["body"] > 300, counts
    assert counts["obstacles"] > 1000, counts
    assert counts["contact"] > 4, counts                       # the soles' rims seen from behind
    assert colour_mask(img, BODY, min_sat=0.7).sum() < 50        # not the capsules
    by, bx = np.nonzero(body)
    cy, cx = np.nonzero(contact)
    assert cy.mean() > by.mean()                                # the green is under the body (a foot)
    assert bx.min() - 10 <= cx.mean() <= bx.max() + 10
    return counts


PLAY = ["-m", "game.cli", "play", "--autopilot", "--frames", "100", "--size", f"{SIZE[0]}x{SIZE[1]}"]


@pytest.mark.window
def test_play_in_a_window_screenshot_shows_character_obstacles_and_contact(display, tmp_path):  # noqa: F811
    shot = tmp_path / "play.png"
    r = run_python([*PLAY, "--screenshot", str(shot)], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    assert f"wrote {shot}" in r.stdout
    assert_scene(shot, "demo")


@pytest.mark.window
def test_play_headless_through_egl(tmp_path):
    shot = tmp_path / "egl.png"
    r = run_python([*PLAY, "--headless", "--level", "corridor", "--screenshot", str(shot)],
                   {"DISPLAY": None, "WAYLAND_DISPLAY": None})
    if r.returncode == 2 and "EGL" in r.stderr:
        pytest.skip(f"EGL cannot make a context here: {r.stderr.strip()}")
    assert r.returncode == 0, r.stderr
    assert_scene(shot, "corridor")


@pytest.mark.window
def test_keyboard_in_a_real_window(display):  # noqa: F811
    script = textwrap.dedent("""
        import json, math
        from game.render import context
        context.configure(False)
        window = context.create_window(320, 200, headless=False)
        from pyglet.window import key
        from game.app import App, AppOptions
        from game.driver import SimDriver
        from game.level import load_level
        from game.render.scene import Renderer
        driver = SimDriver(load_level("corridor"), "performer:3")
        app = App(driver, window, Renderer(driver.level), AppOptions(step=1 / 30, levels=["corridor", "wall"]))
        out = {}
        app.on_key_press(key.W, 0)
        for _ in range(75):
            app.tick(1 / 30)
        app.draw(1 / 30)
        out["state"] = driver.sim.locomotion.state
        app.on_key_press(key.LEFT, 0)
        for _ in range(30):
            app.tick(1 / 30)
        s = driver.source.state
        out["torso"] = math.degrees(s["torso_yaw"] - s["heading"])
        app.on_key_press(key.V, key.MOD_SHIFT)
        app.tick(1 / 30)
        out["waving"] = driver.source.state["waving"]
        app.on_key_press(key.P, 0); t = driver.sim.t; app.tick(0.5); out["paused"] = driver.sim.t == t
        app.on_key_press(key.PERIOD, 0); out["stepped"] = driver.sim.t - t
        app.on_key_press(key.R, 0); out["restart_t"] = driver.sim.t
        app.on_key_press(key.N, 0); out["level"] = [driver.level.name, app.renderer.level.name]
        app.draw(1 / 30)
        app.on_key_press(key.ESCAPE, 0); out["closed"] = window.context is None
        driver.close()
        print(json.dumps(out))
    """)
    r = run_python(["-c", script], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["state"] == "walking"
    assert out["torso"] == pytest.approx(15.0, abs=3.0)
    assert out["waving"] is True
    assert out["paused"] is True
    assert out["stepped"] == pytest.approx(1 / 30)
    assert out["restart_t"] == 0.0
    assert out["level"] == ["wall", "wall"]
    assert out["closed"] is True


@pytest.mark.slow
def test_no_display_runs_the_demo_scenario_headless_and_names_its_folder(tmp_path):
    out = tmp_path / "demo"
    r = run_python(["-m", "game.cli", "play", "--out", str(out)], {"DISPLAY": None, "WAYLAND_DISPLAY": None},
                   timeout=300)
    assert r.returncode == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert first.startswith("wipnav play: no display")
    assert str(out) in first
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["reached_goal"] is True
    assert metrics["collisions"] == 0
    assert (out / "path.png").is_file()
    assert (out / "trace.npz").is_file()


def test_missing_openni_runtime_is_one_line_and_exit_2(tmp_path):
    for env in ({}, {"DISPLAY": None, "WAYLAND_DISPLAY": None}):
        r = run_python(["-m", "game.cli", "play", "--source", "openni", "--frames", "2", "--screenshot",
                        str(tmp_path / "x.png")], {"OPENNI2_REDIST64": str(tmp_path), **env})
        if r.returncode == 0:
            pytest.skip("an OpenNI2 runtime and device are present here: nothing is missing")
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1, r.stderr
        assert lines[0].startswith("wipnav: openni")
        assert "Traceback" not in r.stderr


@pytest.mark.realdata
def test_the_driver_walks_the_character_it_is_given():
    """`wipnav play --character` reaches the window's driver: a restart keeps the character."""
    from game.character import character_from_spec
    from tests.conftest import shared

    clips = shared("mocap", "bandai", "dataset-2") / "dataset-2_walk_normal_00*.bvh"
    d = SimDriver(load_level("corridor"), "performer:3", character=character_from_spec(f"bandai:{clips}"))
    try:
        assert d.sim.components()["Skeleton"].names[0] == "joint_Root"
        d.press("w")
        ticks(d, 3.0)
        assert d.sim.locomotion.position[2] > load_level("corridor").start_position[2] + 0.3   # it walked
        d.restart()
        assert d.sim.components()["Skeleton"].names[0] == "joint_Root"
    finally:
        d.close()


def test_play_argument_errors_are_one_line():
    for args, words in ((["--headless"], "--headless: renders a fixed number of frames"),
                        (["--screenshot", "x.png"], "--screenshot: needs --frames N"),
                        (["--size", "big"], "--size: must look like"),
                        (["--frames", "0"], "--frames: must be at least 1"),
                        (["--frames", "1", "--character", "robot"], "--character: robot: a character is 'default'"),
                        (["--character", "bandai:nowhere/*.bvh"], "--character: bandai:nowhere/*.bvh: no BVH file")):
        r = run_python(["-m", "game.cli", "play", *args], {})
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.strip() == f"wipnav: {words}" or r.stderr.strip().startswith(f"wipnav: {words}"), r.stderr
