"""`wipnav fit-recogniser`: fit the walk verifier from folders of labelled recordings."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)

NAME = "fit-recogniser"
HELP = "fit the walking recogniser's verifier and the jump and kick models on labelled recordings (the shipped files)"
DESCRIPTION = """\
Runs every labelled recording under the folders (Kinder-Gator and MSR Action3D names, as
`wipnav eval` reads them) through the pipeline with the verifier off, keeps every decision point
(a foot's lift after the other foot's step, and the landings that follow), labels them from the
recordings' actions and SPEC §4's reference events, and fits the verifier by the procedure of
game.recogniser (docs/recogniser.md): an envelope of the stepping decision points' own
measures, a logistic regression (scikit-learn), a start threshold per decision-point kind above
every other action's decision points, the confirm time that detects the most walking soonest.
From the same decision points of the action gestures (every frame of a flight, every frame of a
swing) it fits the jump and kick models (docs/actions.md): the largest flight of a jump recording
and the farthest swing of a kick recording are the positives, every other recording's the
negatives; Tukey's far-out fences of the positives as an envelope, a logistic regression, a
threshold above every negative. Under a minute on the dev folders. The files it writes are what
`walk.verifier = "default"` and `actions.model = "default"` read.

  wipnav fit-recogniser ../shared/data/kinect/{kinder-gator-dev,kinder-gator-dev-wide,msr-action3d-dev}
  wipnav fit-recogniser DIR... --out my-verifier.json --actions-out my-actions.json
                                        # then: [settings.walk] verifier = ..., [settings.actions] model = ...
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dirs", nargs="+", metavar="DIR", help="folders of labelled recordings (searched recursively)")
    parser.add_argument("--out", metavar="PATH", default=None,
                        help="where to write the verifier (default: the shipped assets/recogniser/walk-verifier.json)")
    parser.add_argument("--actions-out", metavar="PATH", default=None,
                        help="where to write the jump and kick models (default: the shipped "
                             "assets/recogniser/actions.json)")
    from game.commands._progress import add_jobs_argument

    add_jobs_argument(parser)


def run(args: argparse.Namespace) -> int:
    import shlex
    import time
    from pathlib import Path

    from game import recogniser as rc
    from game.commands._progress import jobs_of, progress_bar
    from game.commands.eval import labelled_recordings
    from game.motion import actions as ac
    from game.motion import verifier as vf
    from game.paths import ACTION_MODELS, ROOT, VERIFIER

    paths = labelled_recordings(args.dirs)
    t0 = time.perf_counter()
    with progress_bar() as bar:
        harvests = rc.harvest(paths, jobs=jobs_of(args), progress=bar("decision points"))
    shown = [_relative(d, ROOT) for d in args.dirs]
    command = "wipnav fit-recogniser " + " ".join(shlex.quote(d) for d in shown)
    v = rc.fit_verifier(harvests, command=command)
    models = rc.fit_actions(harvests, command=command)
    out = Path(args.out) if args.out else VERIFIER
    out.parent.mkdir(parents=True, exist_ok=True)
    vf.write_verifier(v, out)
    f = v.fitted
    print(f"fitted on {f['recordings']} recordings of {len(f['participants'])} participants "  # noqa: T201
          f"({f['positives']} stepping and {f['negatives']} other decision points) in "
          f"{time.perf_counter() - t0:.1f} s: confirm {v.confirm:.3f} s, thresholds lift {v.threshold['lift']:.3f} "
          f"land {v.threshold['land']:.3f}; {f['training_detected']} walking recordings detected on its own data")
    print(f"wrote {out}")  # noqa: T201
    actions_out = Path(args.actions_out) if args.actions_out else ACTION_MODELS
    actions_out.parent.mkdir(parents=True, exist_ok=True)
    ac.write_models(models, actions_out)
    for kind, m in models.items():
        print(f"{kind}: {m.fitted['positives']} positive and {m.fitted['negatives']} negative decision points, "  # noqa: T201
              f"threshold {m.threshold:.3f}")
    print(f"wrote {actions_out}")  # noqa: T201
    return 0


def _relative(path: str, root) -> str:
    """A folder as the project root sees it (../shared/... rather than an absolute path), for the
    provenance line: the file should not depend on where it was fitted."""
    import os
    from pathlib import Path

    try:
        return os.path.relpath(Path(path).resolve(), root)
    except ValueError:
        return path
