"""The level footprint cache: a hit gives the footprints a fresh build gives, without trimesh;
a changed obstacle or mesh file misses; an unreadable entry is rebuilt."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from game.level import level
from game.level.format import read_level_file
from game.paths import ROOT, asset


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("WIPNAV_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _same(a: level.Level, b: level.Level) -> None:
    assert len(a.footprints) == len(b.footprints)
    for p, q in zip(a.footprints, b.footprints, strict=True):
        np.testing.assert_array_equal(p, q)
    np.testing.assert_array_equal(a.owner, b.owner)


@pytest.mark.parametrize("name", ["demo", "slalom", "wall"])
def test_a_cache_hit_gives_the_fresh_footprints(cache, name):
    spec = read_level_file(level.level_path(name))
    fresh = level.build_level(spec, cache=False)
    first = level.build_level(spec)             # miss: builds and writes
    assert len(list(cache.glob("footprints-*.npz"))) == 1
    hit = level.build_level(spec)
    _same(fresh, first)
    _same(fresh, hit)
    assert "meshes" not in vars(hit)            # not built until drawn
    assert len(hit.meshes) == len(hit.obstacles)
    np.testing.assert_allclose(hit.meshes[0].bounds, fresh.meshes[0].bounds)


def test_a_cache_hit_does_not_import_trimesh(cache):
    script = ("import sys; from game.level import load_level; lv = load_level('demo'); "
              "print(len(lv.footprints), 'trimesh' in sys.modules)")
    env = {"WIPNAV_CACHE": str(cache), "PATH": "/usr/bin:/bin"}
    first = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True,
                           check=True).stdout.split()
    again = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True,
                           check=True).stdout.split()
    assert first == [first[0], "True"]          # the miss builds the meshes
    assert again == [first[0], "False"]


def test_a_changed_mesh_file_misses(cache, tmp_path):
    folder = tmp_path / "lv"
    shutil.copytree(asset("levels", "meshes"), folder / "meshes")
    shutil.copy(asset("levels", "demo.toml"), folder / "demo.toml")
    spec = read_level_file(folder / "demo.toml")
    before = level.build_level(spec)
    rock = folder / "meshes" / "rock.obj"
    lines = rock.read_text().splitlines()
    scaled = [" ".join(["v"] + [f"{2 * float(x):.6f}" for x in ln.split()[1:4]]) if ln.startswith("v ") else ln
              for ln in lines]
    rock.write_text("\n".join(scaled) + "\n")
    after = level.build_level(read_level_file(folder / "demo.toml"))
    assert len(list(cache.glob("footprints-*.npz"))) == 2
    _same(after, level.build_level(read_level_file(folder / "demo.toml"), cache=False))
    rock_index = next(i for i, ob in enumerate(spec.obstacles) if getattr(ob, "file", None) == rock)
    area = [sum(_area(p) for p, o in zip(lv.footprints, lv.owner, strict=True) if o == rock_index)
            for lv in (before, after)]
    assert area[1] > 2 * area[0]                # twice the size, four times the area


def _area(p: np.ndarray) -> float:
    x, z = p[:, 0], p[:, 1]
    return abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1)))) / 2


@pytest.mark.parametrize("garbage", [b"", b"not a zip", b"PK\x03\x04 truncated"])
def test_an_unreadable_entry_is_rebuilt(cache, garbage):
    spec = read_level_file(level.level_path("wall"))
    level.build_level(spec)
    (entry,) = cache.glob("footprints-*.npz")
    entry.write_bytes(garbage)
    _same(level.build_level(spec), level.build_level(spec, cache=False))
    assert entry.stat().st_size > len(garbage)  # written again
