"""Real windows (Xvfb or the session's display) and headless EGL: render the demo driver, check the
pictures. Each test runs the app in a subprocess (see conftest.py) and takes a few seconds."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from game.level import load_level
from game.render.geometry import BODY, CONTACT
from tests.render.helpers import colour_mask, load_png, run_python

pytestmark = pytest.mark.window

SIZE = (640, 400)


def check_scene(img: np.ndarray, level_name: str = "demo") -> dict[str, int]:
    """The picture shows the character, the obstacles and a foot in the contact colour."""
    assert img.shape == (SIZE[1], SIZE[0], 4)
    assert np.all(img[..., 3] == 255)
    body = colour_mask(img, BODY)
    level = load_level(level_name)
    obstacles = np.zeros(img.shape[:2], dtype=bool)
    for ob in level.obstacles:
        if ob.kind != "boundary":
            obstacles |= colour_mask(img, ob.color)
    contact = colour_mask(img, CONTACT)
    counts = {"body": int(body.sum()), "obstacles": int(obstacles.sum()), "contact": int(contact.sum())}
    assert counts["body"] > 400, counts
    assert counts["obstacles"] > 1000, counts
    assert counts["contact"] > 15, counts
    # the contact colour is on a foot: under the body's centre, within its width
    by, bx = np.nonzero(body)
    cy, cx = np.nonzero(contact)
    assert cy.mean() > by.mean()
    assert bx.min() - 10 <= cx.mean() <= bx.max() + 10
    assert cy.max() <= by.max() + 15
    return counts


@pytest.fixture(scope="module")
def demo_shot(display, tmp_path_factory):
    path = tmp_path_factory.mktemp("window") / "demo.png"
    r = run_python(["-m", "game.app", "--level", "demo", "--frames", "60", "--screenshot", str(path),
                    "--size", f"{SIZE[0]}x{SIZE[1]}"], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    return load_png(path)


def test_window_screenshot_shows_character_obstacles_and_a_contact_foot(demo_shot):
    check_scene(demo_shot)


def test_window_screenshot_has_the_hud_and_the_sensor_inset(demo_shot):
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(demo_shot[..., :3] / 255.0)
    bright_grey = (hsv[..., 1] < 0.15) & (hsv[..., 2] > 0.85)
    # HUD text: bright pixels on the dark panel, top left
    hud = demo_shot[:90, :320, :3].mean(axis=2)
    assert (hud < 80).mean() > 0.3
    assert bright_grey[:90, :320].sum() > 300
    # inset: a dark rectangle at the bottom right with the light raw skeleton inside
    h = int(SIZE[1] * 0.32)
    w = int(h * 0.75)
    inset = demo_shot[SIZE[1] - h:, SIZE[0] - w:, :3].mean(axis=2)
    assert (inset < 60).mean() > 0.5
    light_grey = (hsv[..., 1] < 0.15) & (hsv[..., 2] > 0.6)          # the tracked joints' near-white
    assert light_grey[SIZE[1] - h:, SIZE[0] - w:].sum() > 80


def test_keyboard_pause_step_restart_switch_level_and_pass_through(display):
    script = textwrap.dedent("""
        import json
        from game.render import context
        context.configure(False)
        window = context.create_window(320, 240, headless=False)
        from pyglet.window import key
        from game.app import App, AppOptions
        from game.level import load_level
        from game.render.demo_driver import DemoDriver
        from game.render.scene import Renderer
        driver = DemoDriver(load_level("corridor"))
        app = App(driver, window, Renderer(driver.level), AppOptions(levels=["corridor", "slalom"]))
        out = {}
        for _ in range(30):
            app.tick(app.options.step)
        app.draw(app.options.step)
        out["t0"] = driver.time
        app.on_key_press(key.P, 0); app.tick(0.5); out["paused_t"] = driver.time
        app.on_key_press(key.PERIOD, 0); out["stepped_t"] = driver.time
        app.on_key_press(key.SPACE, 0); app.tick(0.1); out["resumed_t"] = driver.time
        app.on_key_press(key.R, 0); out["restart_t"] = driver.time
        app.on_key_press(key.N, 0); out["after_n"] = [driver.level.name, app.renderer.level.name]
        app.draw(app.options.step)
        app.on_key_press(key._1, 0); out["after_1"] = driver.level.name
        speed = driver.speed; app.on_key_press(key.UP, 0); out["speed_up"] = driver.speed - speed
        app.on_key_press(key.ESCAPE, 0); out["closed"] = window.context is None
        print(json.dumps(out))
    """)
    r = run_python(["-c", script], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    step = 1 / 60
    assert out["t0"] == pytest.approx(30 * step)
    assert out["paused_t"] == out["t0"]
    assert out["stepped_t"] == pytest.approx(out["t0"] + step)
    assert out["resumed_t"] > out["stepped_t"]
    assert out["restart_t"] == 0.0
    assert out["after_n"] == ["slalom", "slalom"]
    assert out["after_1"] == "corridor"
    assert out["speed_up"] == pytest.approx(0.2)
    assert out["closed"] is True


def test_frames_to_an_animated_gif(display, tmp_path):
    from PIL import Image

    path = tmp_path / "walk.gif"
    r = run_python(["-m", "game.app", "--level", "corridor", "--frames", "12", "--video", str(path),
                    "--size", "320x200"], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    with Image.open(path) as gif:
        assert gif.n_frames == 12
        assert gif.size == (320, 200)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB")).astype(int)
        gif.seek(11)
        last = np.asarray(gif.convert("RGB")).astype(int)
    assert np.abs(first - last).sum() > 0                   # the walker moved


def test_headless_egl_renders_without_a_display(tmp_path):
    path = tmp_path / "egl.png"
    r = run_python(["-m", "game.app", "--headless", "--level", "demo", "--frames", "60", "--screenshot", str(path),
                    "--size", f"{SIZE[0]}x{SIZE[1]}"], {"DISPLAY": None})
    if r.returncode == 2 and "EGL" in r.stderr:
        pytest.skip(f"EGL cannot make a context here: {r.stderr.strip()}")
    assert r.returncode == 0, r.stderr
    check_scene(load_png(path))


def test_no_display_and_no_egl_is_one_clear_error(tmp_path):
    # glvnd finds EGL drivers through vendor files; pointing it at none leaves EGL without a device
    r = run_python(["-m", "game.app", "--level", "demo", "--frames", "2", "--screenshot", str(tmp_path / "x.png")],
                   {"DISPLAY": None, "__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "none.json")})
    if r.returncode == 0:
        pytest.skip("EGL still worked with no vendor files (not a glvnd EGL): cannot provoke the failure here")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "no display" in lines[0]
    assert "EGL" in lines[0]
    assert "Traceback" not in r.stderr


def test_interactive_loop_ticks_in_real_time_and_draws(display):
    script = textwrap.dedent("""
        import json, time
        import pyglet
        from game.app import run
        from game.level import load_level
        from game.render.demo_driver import DemoDriver

        class Timed(DemoDriver):
            draws = 0
            wall_at_1s = None
            def tick(self, dt):
                if Timed.wall_at_1s is not None:
                    return                  # exit requested; catch-up steps in the same callback
                super().tick(dt)
                if self.time >= 1.0 - 1e-9:
                    Timed.wall_at_1s = time.perf_counter() - start
                    pyglet.app.exit()
            def snapshot(self):
                Timed.draws += 1
                return super().snapshot()

        driver = Timed(load_level("corridor"), motion="procedural")
        start = time.perf_counter()
        run(driver, width=320, height=240, headless=False)
        print(json.dumps({"wall": Timed.wall_at_1s, "sim": driver.time, "draws": Timed.draws}))
    """)
    r = run_python(["-c", script], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    # The fixed steps stop at the first one reaching 1 s (a stalled frame's catch-up steps after
    # the exit request are ignored: they made this flaky, 1.05 on a busy CI machine).
    assert out["sim"] == pytest.approx(1.0, abs=1.5 / 60)
    assert 0.8 < out["wall"] < 6.0                       # real time (plus start-up), not as fast as possible
    assert out["draws"] > 10


def test_two_windows_one_after_the_other_in_one_process(display):
    script = textwrap.dedent("""
        import json
        from game.app import run
        from game.level import load_level
        from game.render.demo_driver import DemoDriver
        a = run(DemoDriver(load_level("demo")), width=160, height=100, frames=3, headless=False)
        b = run(DemoDriver(load_level("wall")), width=200, height=120, frames=3, headless=False)
        print(json.dumps({"a": list(a.shape), "b": list(b.shape), "a_std": float(a[..., :3].std()),
                          "b_std": float(b[..., :3].std())}))
    """)
    r = run_python(["-c", script], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["a"] == [100, 160, 4]
    assert out["b"] == [120, 200, 4]
    assert out["a_std"] > 10                                 # both drew a scene, not a blank buffer
    assert out["b_std"] > 10
