"""`--set SECTION.FIELD=VALUE` on `wipnav analyze` and `wipnav eval`: parsed as TOML values, checked
before any work (one line, exit 2), and applied on top of the mode."""

from __future__ import annotations

import dataclasses
import json

import pytest

from game.cli import main
from game.analysis import merge_settings
from game.commands._settings import on_mode, settings_table
from game.errors import InputError
from tests.conftest import shared

JOG = ("kinect", "msr-action3d-dev", "a16_s03_e01_skeleton3D.txt")


def test_items_are_read_as_toml_values_into_the_sections_table():
    table = settings_table(["sensor.unswap_feet=true", "walk.start_rule=lift", "splice.swap_error = 0.5",
                            'splice.swap_gaits=["walk", "run"]', "sensor.unswap_after=1"])
    assert table == {"sensor": {"unswap_feet": True, "unswap_after": 1},
                     "walk": {"start_rule": "lift"},
                     "splice": {"swap_error": 0.5, "swap_gaits": ["walk", "run"]}}
    assert settings_table([]) == {}
    assert on_mode("adaptive", {}) == "adaptive"
    assert on_mode("faithful", {"sensor": {"unswap_feet": True}}) == {
        "contact": {"mode": "faithful"}, "walk": {"start_rule": "landing"}, "sensor": {"unswap_feet": True}}
    assert on_mode("faithful", settings_table(["walk.T=1.5", "dt=0.02"])) == {
        "contact": {"mode": "faithful"}, "walk": {"start_rule": "landing", "T": 1.5}, "dt": 0.02}
    base = {"walk": {"T": 1.0}, "dt": 0.05}
    assert merge_settings(base, {"walk": {"T": 2.0}, "dt": 0.02}) == {"walk": {"T": 2.0}, "dt": 0.02}
    assert base == {"walk": {"T": 1.0}, "dt": 0.05}        # neither table changed


@pytest.mark.parametrize(("item", "reason"), [
    ("unswap", "is not SECTION.FIELD=VALUE"),
    ("=true", "is not SECTION.FIELD=VALUE"),
    ("sensor.unswap_feet=", "is not SECTION.FIELD=VALUE"),
    ("sensor.unswap=true", "unknown setting sensor.unswap"),
    ("sensors.unswap_feet=true", "unknown settings section 'sensors'"),
    ("sensor.unswap_feet=maybe", "must be true or false"),
    ("sensor.unswap_after=-1", "unswap_after must be a time"),
])
def test_a_bad_item_is_named_in_one_line(item, reason):
    with pytest.raises(InputError, match=reason) as raised:
        settings_table([item])
    assert str(raised.value).startswith("--set: ")       # the source it names: the option


def test_a_bad_item_is_exit_2_before_any_work(tmp_path, capsys):
    assert main(["analyze", "--set", "walk.nope=1", str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "--set" in err
    assert "unknown setting walk.nope" in err
    assert main(["eval", str(tmp_path), "--set", "walk.start_rule"]) == 2
    assert "is not SECTION.FIELD=VALUE" in capsys.readouterr().err


@pytest.mark.realdata
def test_analyze_applies_the_settings(capsys):
    """MSR's subject 3 jogs with its feet labelled the other way round: held as crossed legs, no foot
    ever lands; with sensor.unswap_feet (docs/contacts.md) its steps land (whether the fitted
    verifier then starts a walk is the model's: not what this checks)."""
    path = str(shared(*JOG))
    assert main(["analyze", "--json", path]) == 0
    assert json.loads(capsys.readouterr().out)["landings"] == []
    assert main(["analyze", "--json", "--set", "sensor.unswap_feet=true", path]) == 0
    assert len(json.loads(capsys.readouterr().out)["landings"]) >= 3


@pytest.mark.realdata
def test_eval_applies_the_settings_and_says_so(tmp_path, capsys):
    folder = tmp_path / "msr"
    folder.mkdir()
    for e in (1, 2, 3):
        name = f"a16_s03_e0{e}_skeleton3D.txt"
        (folder / name).symlink_to(shared("kinect", "msr-action3d-dev", name))
    # the feet exchanged back and the paper's start rule (nothing fitted: the figures do not hang on
    # the shipped verifier): every one of subject 3's jogs walks, against one as the mode has it
    both = ["--set", "sensor.unswap_feet=true", "--set", "walk.start_rule=landing"]
    assert main(["eval", str(folder), "--mode", "adaptive", "--json"]) == 0
    off = json.loads(capsys.readouterr().out)["adaptive"]
    assert main(["eval", str(folder), "--mode", "adaptive", "--json", *both]) == 0
    on = json.loads(capsys.readouterr().out)["adaptive"]
    moved = {name: [bool(o["intervals"]) for o in runs] for name, runs in (("off", off), ("on", on))}
    assert moved["on"] == [True, True, True]
    assert sum(moved["off"]) < 3
    assert main(["eval", str(folder), "--mode", "adaptive", *both]) == 0
    assert capsys.readouterr().out.startswith(
        "settings on top of the modes: sensor.unswap_feet=true, walk.start_rule=landing")


def test_run_puts_the_settings_over_the_scenarios_own():
    from game.cli import build_parser
    from game.commands.run import prepared

    parser, _ = build_parser()
    args = parser.parse_args(["run", "stop_and_go", "--set", "splice.swap_error=0", "--set", "walk.T=1.5"])
    scenario = prepared("stop_and_go", args)
    assert scenario.config.splice.swap_error == 0.0
    assert scenario.config.walk.T == 1.5
    plain = prepared("stop_and_go", parser.parse_args(["run", "stop_and_go"]))
    # the scenario's own settings stay under the ones set
    assert scenario.config.locomotion == plain.config.locomotion
    assert scenario.config.splice == dataclasses.replace(plain.config.splice, swap_error=0.0)


def test_play_refuses_a_bad_setting_before_opening_anything(capsys):
    assert main(["play", "--frames", "2", "--headless", "--set", "locomotion.heading_mode=sideways"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "heading_mode" in err


def test_a_runs_folder_records_the_settings_it_was_run_with(tmp_path, capsys):
    out = tmp_path / "run"
    main(["run", "stop_and_go", "--duration", "1", "--quiet", "--out", str(out), "--set", "splice.swap_error=0.25"])
    settings = json.loads((out / "settings.json").read_text())
    assert settings["splice"]["swap_error"] == 0.25
    assert settings["locomotion"]["heading_mode"] == "absolute"      # the rest as the scenario had it
