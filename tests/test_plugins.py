"""Gestures a user adds without touching the code (game.gestures): by MODULE:CLASS, by an installed
package's entry point, in a scenario; what a bad one says; `wipnav gestures`; and the example package
examples/hand_raise installed into a temporary environment and played by name."""

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from game.cli import main
from game.errors import GestureError, ScenarioError
from game.gestures import gesture_class, installed, load_gesture, load_gestures
from game.scenario import load_scenario, run_scenario
from systems.actions import JumpGesture
from systems.gesture import GestureSystem

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "hand_raise"
REC = "POSE-p565_21-Jump-1469182750416.csv"


class Raises(GestureSystem):
    """A gesture whose constructor raises."""

    name = "raises"

    def __init__(self) -> None:
        raise RuntimeError("no sensor calibration file")


class Waves(GestureSystem):
    """A gesture that notes every fresh frame: a "frame" event each."""

    name = "waves"

    def update(self, view):
        if view.fresh:
            self.emit(view, "frame")


class AlsoJump(GestureSystem):
    """Another gesture called jump."""

    name = "jump"


@pytest.mark.parametrize(("spec", "words"), [
    ("no_such_module_x:Thing", "no module 'no_such_module_x'"),
    ("game.gestures:Nothing", "module 'game.gestures' has no 'Nothing'"),
    ("game.config:SimConfig", "SimConfig is not a gesture system"),
    ("tests.test_plugins:Raises", "Raises() raised RuntimeError: no sensor calibration file"),
    ("flying_carpet", "unknown gesture (installed: jump, kick"),
    ("game.gestures:", "a gesture is a name"),
])
def test_a_bad_spec_is_a_gesture_error_naming_it(spec, words):
    with pytest.raises(GestureError) as e:
        load_gesture(spec)
    assert words in str(e.value)
    assert str(e.value).startswith(spec)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("command", [["analyze"], ["run", "straight", "--quiet", "--out", "OUT"],
                                     ["play", "--headless", "--frames", "2"], ["eval"]])
def test_every_command_says_a_bad_gesture_in_one_line_with_exit_2(command, tmp_path, capsys):
    args = [a.replace("OUT", str(tmp_path / "o")) for a in command]
    extra = [str(tmp_path)] if command[0] in ("analyze", "eval") else []
    assert main([*args, "--gesture", "tests.test_plugins:Raises", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wipnav: tests.test_plugins:Raises: Raises() raised RuntimeError: no sensor calibration file"


def test_names_classes_and_repeats():
    assert gesture_class("jump") is JumpGesture
    assert isinstance(load_gesture("tests.test_plugins:Waves"), Waves)
    # the shipped ones already run (config.actions.gestures): naming them adds nothing, nor does a repeat
    got = load_gestures(["jump", "tests.test_plugins:Waves", "tests.test_plugins:Waves"], ("jump", "kick"))
    assert [type(g) for g in got] == [Waves]
    with pytest.raises(GestureError, match="its name 'jump' is also systems.actions.JumpGesture's"):
        load_gestures(["jump", "tests.test_plugins:AlsoJump"], ())


def test_a_scenario_names_its_gestures_and_a_bad_one_is_its_line(tmp_path):
    base = textwrap.dedent("""
        level = "corridor"
        duration = 1.0
        gestures = GESTURES
        [source]
        spec = "performer:1"
    """)
    good = tmp_path / "good.toml"
    good.write_text(base.replace("GESTURES", '["tests.test_plugins:Waves"]'))
    sc = load_scenario(good)
    assert sc.gestures == ("tests.test_plugins:Waves",)
    result = run_scenario(sc)
    assert sum(1 for e in result.trace.events if e[1] == "waves") >= 25        # a frame event per 1/30 s
    bad = tmp_path / "bad.toml"
    bad.write_text(base.replace("GESTURES", '["flying_carpet"]'))
    with pytest.raises(ScenarioError) as e:
        load_scenario(bad)
    assert str(e.value).startswith(f"{bad}:4: gestures: flying_carpet: unknown gesture")
    bad.write_text(base.replace("GESTURES", '"jump"'))
    with pytest.raises(ScenarioError, match="must be a list of gesture names"):
        load_scenario(bad)


def test_wipnav_gestures_lists_the_shipped_ones_with_a_line_each(capsys):
    assert main(["gestures", "--json"]) == 0
    listed = {g["name"]: g for g in json.loads(capsys.readouterr().out)}
    assert {"walk_in_place", "run_in_place", "jump", "kick"} <= set(listed)
    assert listed["jump"]["description"].startswith("The user jumps")
    assert listed["kick"]["spec"] == "systems.actions:KickGesture"
    assert [g.name for g in installed()][:4] == ["walk_in_place", "run_in_place", "jump", "kick"]


@pytest.fixture(scope="module")
def installed_example(tmp_path_factory):
    """examples/hand_raise built and installed offline into a temporary site folder (pip --target,
    no index, no build isolation: the running environment's setuptools builds it)."""
    import setuptools

    if tuple(int(x) for x in setuptools.__version__.split(".")[:2]) < (70, 1):
        pytest.skip(f"setuptools {setuptools.__version__} cannot build a wheel alone: the test extra asks >= 70.1 "
                    "(./dev reinstalls it)")
    site = tmp_path_factory.mktemp("site")
    source = tmp_path_factory.mktemp("src") / "hand_raise"       # (a build writes beside its sources)
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                        "--no-build-isolation", "--disable-pip-version-check", "--target", str(site), str(source)],
                       capture_output=True, text=True, timeout=180, cwd=source.parent)
    assert r.returncode == 0, r.stderr
    assert (site / "wipnav_hand_raise" / "__init__.py").is_file()
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}


def _python(env, *args, timeout=300):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)


@pytest.mark.slow
def test_the_example_package_installed_is_found_by_name_and_plays_a_scenario(installed_example, tmp_path):
    env = installed_example
    listed = _python(env, "-m", "game", "gestures")
    assert listed.returncode == 0, listed.stderr
    assert re.search(r"^hand_raise\s+The right hand above the head", listed.stdout, re.M), listed.stdout
    assert "wipnav-hand-raise: wipnav_hand_raise:HandRaise" in listed.stdout
    # the example scenario names it (gestures = ["hand_raise"]): its events are in the run's trace
    code = textwrap.dedent(f"""
        from game.scenario import load_scenario, run_scenario
        r = run_scenario(load_scenario({str(EXAMPLE / 'wave.toml')!r}))
        print([(round(t, 2), k) for t, g, k, _ in r.trace.events if g == "hand_raise"], r.ok)
    """)
    played = _python(env, "-c", code)
    assert played.returncode == 0, played.stderr
    events, ok = played.stdout.strip().rsplit(" ", 1)
    kinds = [k for _, k in eval(events)]               # noqa: S307 (the list this test printed)
    assert kinds == ["raise", "lower"]
    assert ok == "True"
    run = _python(env, "-m", "game", "run", str(EXAMPLE / "wave.toml"), "--quiet", "--out", str(tmp_path / "o"))
    assert run.returncode == 0, run.stderr
    # and --gesture by name on another command
    rec = next(Path(ROOT / ".." / "shared").glob(f"data/kinect/kinder-gator-dev/*/{REC}"), None)
    if rec is not None:
        out = _python(env, "-m", "game", "analyze", "--json", "--gesture", "hand_raise", str(rec))
        assert out.returncode == 0, out.stderr
        assert {e["gesture"] for e in json.loads(out.stdout)["events"]} >= {"jump"}
