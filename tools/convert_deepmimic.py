#!/usr/bin/env python3
"""Make wipnav's default clip set: pybullet's DeepMimic humanoid clips converted to BVH.

    .venv/bin/python tools/convert_deepmimic.py [--source DIR] [--urdf FILE] [--out assets/motions]

DIR holds the clips as the PyPI wheel pybullet==3.2.7 ships them in pybullet_data/data/motions/
(humanoid3d_walk.txt, humanoid3d_run.txt, walker/*.txt, and the actions humanoid3d_jump.txt and
humanoid3d_kick.txt, which this project's reference data keeps in an actions/ folder); FILE is the wheel's
pybullet_data/humanoid/humanoid.urdf (default: found beside the clips or up to two folders up;
in this project's reference data both sit in ../shared/data/mocap/pybullet-deepmimic/).

Each clip is read with game.motion.deepmimic.load_deepmimic (offsets from the URDF × 0.25, turned
to face +Z: offsets rotated, every local rotation conjugated by the yaw, root positions rotated)
and written with game.motion.bvh.save_bvh: the root with `Xposition Yposition Zposition
Zrotation Xrotation Yrotation`, every other joint with `Zrotation Xrotation Yrotation`, metres,
degrees, 6 decimals. The 1-DOF knees and elbows become 3-channel joints whose rotation is about
one axis only (the URDF's z axis, which the -90° yaw turns onto -X). The output is deterministic:
rerunning the script reproduces the shipped files byte for byte. It also writes clips.json (which
files are closed loops, their source; the actions with their name, body part, whether a new request
may interrupt them and the foot a kick kicks with: docs/actions.md) and copies the source's
LICENSE.txt (zlib). The jump's "Loop": "wrap" is not kept: an action plays once.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from game.motion.bvh import save_bvh  # noqa: E402
from game.motion.clip import DEFAULT_CLIPS  # noqa: E402
from game.motion.deepmimic import load_deepmimic  # noqa: E402

WHEEL = "pybullet==3.2.7"
# The actions a gesture can ask for (docs/actions.md): the shipped file, the wheel's source file (in
# the reference data's actions/ folder), and what clips.json says of each. "body": "whole" plays the
# whole clip; "lower" plays its lower body under the user's live upper body. "foot": the leg the
# clip kicks with (a kick with the other leg plays it mirrored).
ACTIONS = (
    {"name": "jump", "file": "actions/humanoid3d_jump.bvh", "source": "actions/humanoid3d_jump.txt",
     "body": "whole", "interruptible": False, "foot": None},
    {"name": "kick", "file": "actions/humanoid3d_kick.bvh", "source": "actions/humanoid3d_kick.txt",
     "body": "lower", "interruptible": True, "foot": "right"},
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    shared = ROOT.parent / "shared" / "data" / "mocap" / "pybullet-deepmimic"
    parser.add_argument("--source", type=Path, default=shared,
                        help="folder with humanoid3d_walk.txt, humanoid3d_run.txt, walker/*.txt")
    parser.add_argument("--urdf", type=Path, default=None, help="humanoid.urdf (default: beside the clips)")
    parser.add_argument("--out", type=Path, default=ROOT / "assets" / "motions")
    args = parser.parse_args(argv)

    entries = []
    for name in DEFAULT_CLIPS:                       # e.g. "walker/turn_left0.bvh"
        rel_src = name[:-len(".bvh")] + ".txt"
        src = args.source / rel_src
        clip = load_deepmimic(src, character=args.urdf)
        dst = args.out / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        save_bvh(dst, clip, order="zxy", decimals=6)
        entries.append({"file": name, "loop": clip.loop, "frames": clip.num_frames,
                        "fps": round(clip.fps, 4),
                        "source": f"{WHEEL}: pybullet_data/data/motions/{rel_src}"})
        print(f"{src} -> {dst} ({clip.num_frames} frames, loop={clip.loop})")  # noqa: T201
    actions = []
    for a in ACTIONS:
        src = args.source / a["source"]
        clip = load_deepmimic(src, character=args.urdf)
        dst = args.out / a["file"]
        dst.parent.mkdir(parents=True, exist_ok=True)
        save_bvh(dst, clip, order="zxy", decimals=6)
        actions.append({"name": a["name"], "file": a["file"], "body": a["body"], "interruptible": a["interruptible"],
                        "foot": a["foot"], "frames": clip.num_frames, "fps": round(clip.fps, 4),
                        "source": f"{WHEEL}: pybullet_data/data/motions/{Path(a['source']).name}"})
        print(f"{src} -> {dst} ({clip.num_frames} frames, action {a['name']})")  # noqa: T201
    manifest = {"about": "wipnav's default clip set; see assets/README.md. 'loop': a closed loop "
                         "(DeepMimic \"Loop\": \"wrap\"): the last frame starts the next stride. 'actions': "
                         "clips a gesture can ask for (docs/actions.md): 'body' whole or lower (under the live "
                         "upper body), 'interruptible' (a new request may cut it short), 'foot' the leg it kicks "
                         "with (the other leg plays it mirrored).",
                "clips": entries, "actions": actions}
    (args.out / "clips.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    shutil.copyfile(args.source / "LICENSE.txt", args.out / "LICENSE.txt")
    return 0


if __name__ == "__main__":
    sys.exit(main())
