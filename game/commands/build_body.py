"""`wipnav build-body`: convert the MakeHuman CC0 body into assets/body/ (default.npz, full.npz)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse

NAME = "build-body"
HELP = "convert the MakeHuman CC0 body (mesh, game_engine rig, weights) into assets/body/"
DESCRIPTION = """Convert ../shared/data/mesh/makehuman-cc0 (base.obj's body group, the game_engine rig and its
weights) into the skinned bodies the renderer draws: metres, +Y up, facing +Z; at most 4 influences
per vertex; normals; the rest-pose bone frames (game/body/build.py says how, step by step).

  wipnav build-body                        assets/body/default.npz (10000 triangles) and full.npz
  wipnav build-body --triangles 6000       a lighter default body
  wipnav build-body --source DIR --out DIR

The licence (CC0 1.0) is copied beside them. Rebuilding reproduces the shipped arrays
(tests/body/test_build.py checks it)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--source", metavar="DIR",
                        help="the makehuman-cc0 folder (default ../shared/data/mesh/makehuman-cc0)")
    parser.add_argument("--out", metavar="DIR", help="where to write (default assets/body)")
    parser.add_argument("--triangles", type=int, metavar="N", help="the default body's triangle budget (default 10000)")


def run(args: argparse.Namespace) -> int:
    import shutil
    from pathlib import Path

    from game.body.asset import save_body
    from game.body.build import DEFAULT_TRIANGLES, build_bodies, default_source
    from game.errors import InputError
    from game.paths import asset

    triangles = DEFAULT_TRIANGLES if args.triangles is None else args.triangles
    if triangles < 500:
        raise InputError("--triangles", f"must be at least 500, not {triangles}")
    source = Path(args.source) if args.source else default_source()
    out = Path(args.out) if args.out else asset("body")
    bodies = build_bodies(source, triangles)
    for name, body in bodies.items():
        path = save_body(body, out / f"{name}.npz")
        print(f"wrote {path}: {body.meta['vertices']} vertices, {body.meta['triangles']} triangles, "  # noqa: T201
              f"{len(body.bone_names)} bones, {path.stat().st_size // 1024} KiB")
    shutil.copyfile(source / "LICENSE.md", out / "LICENSE.md")
    print(f"wrote {out / 'LICENSE.md'}")  # noqa: T201
    return 0
