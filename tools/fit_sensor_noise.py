#!/usr/bin/env python3
"""Fit the virtual performer's sensor noise to real Kinect v1 recordings.

    .venv/bin/python tools/fit_sensor_noise.py [FOLDER ...] [--out game/sensor/kinect_v1_noise.json]

FOLDER: folders of recordings (any format wipnav reads; default the Kinder-Gator ones,
../shared/data/kinect/kinder-gator-dev and kinder-gator-dev-wide). Recordings whose file name
holds "in-place" (Walk-in-place, Run-in-place, ...) count their stepping frames; every
recording counts its standing frames. The figures (game.sensor.noise_stats) and the search
(game.sensor.noise_fit) are documented in docs/sensor.md, "Noise". Writes the model file (the
performer's "realistic" preset reads it) with the real figures and the performer's beside them,
and prints the table docs/sensor.md shows. Deterministic: the same recordings give the same file.
Takes a few minutes on one core.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DEFAULT_FOLDERS = [ROOT.parent / "shared" / "data" / "kinect" / "kinder-gator-dev",
                   ROOT.parent / "shared" / "data" / "kinect" / "kinder-gator-dev-wide"]


def main(argv: list[str] | None = None) -> int:
    from game.sensor import noise, noise_fit, noise_stats

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="*", type=Path, default=DEFAULT_FOLDERS, metavar="FOLDER")
    ap.add_argument("--out", type=Path, default=noise.MODEL_FILE, help="the model file to write")
    args = ap.parse_args(argv)
    missing = [str(f) for f in args.folders if not f.is_dir()]
    if missing:
        print(f"fit_sensor_noise: no such folder: {', '.join(missing)}", file=sys.stderr)  # noqa: T201
        return 2
    recordings = noise_fit.real_recordings(args.folders)
    if not recordings:
        print("fit_sensor_noise: no recordings in the folders", file=sys.stderr)  # noqa: T201
        return 2
    real = noise_stats.statistics(recordings)
    data = noise_fit.fit(real)
    model = noise.model_from_dict(data)
    fitted = noise.Noise.fitted(model)
    performer = noise_stats.statistics(noise_fit.performer_recordings(noise=fitted, model=model))
    events = noise_stats.statistics([(noise_fit.standing_noise(fitted, model), False)])
    data["recordings"] = {"folders": [_shown(f) for f in args.folders], "files": len(recordings),
                          "minutes": round(real.recorded_minutes, 2)}
    data["real"] = real.to_json()
    data["performer"] = performer.to_json()
    data["performer_standing_noise"] = events.to_json()
    args.out.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(noise_stats.table(real, performer, events))  # noqa: T201
    print(f"wrote {_shown(args.out)}")  # noqa: T201
    return 0


def _shown(path: Path) -> str:
    """The path as seen from the repository (../shared/... for the reference data)."""
    return os.path.relpath(os.path.abspath(path), ROOT)


if __name__ == "__main__":
    sys.exit(main())
