"""`wipnav eval`: `wipnav analyze` over folders of labelled recordings, tabulated per action, and
cross-validated by participant."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)

HELP = "evaluate walking-in-place recognition on folders of labelled recordings (Kinder-Gator, MSR Action3D)"
DESCRIPTION = """\
Every recording under the folders whose file name carries its action (Kinder-Gator:
POSE-<participant>_<take>-<Action>-<stamp>.csv; MSR Action3D: aAA_sSS_eEE_skeleton3D.txt) is run
through the whole pipeline. Per action: how many recordings made the character move forward
(detection for walking/running/jogging in place, false starts for the rest), the start latency
from the first foot lift and the stop latency from the last landing (SPEC §4's reference events,
taken from the raw foot joints), the mean target speed while moving, and the share of running.
Then the recognition issue's targets, checked, and the action gestures': the jump and kick
recordings in which the character jumped or kicked (with the leg the file name says), and the
walking, running and no-motion recordings in which it played any action (docs/actions.md).

--cv participant also scores each participant's recordings with a verifier and jump and kick
models fitted without them (the whole fitting procedure of `wipnav fit-recogniser` rerun per
participant on everybody else's recordings) and reports those cross-validated figures next to the
shipped files'.
--mode both (default) does it for the adaptive recogniser and for the paper's rule (faithful
contacts + start on the second landing: nothing in it is fitted, so it is measured once).

  wipnav eval ../shared/data/kinect/kinder-gator-dev
  wipnav eval ../shared/data/kinect/{kinder-gator-dev,kinder-gator-dev-wide,msr-action3d-dev} --cv participant
  wipnav eval DIR... --cv participant --markdown --write docs/evaluation.md
  wipnav eval DIR... --cv participant --set sensor.unswap_feet=true    # any setting on top of the modes
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from game.commands._gestures import add_gesture_argument
    from game.commands._progress import add_jobs_argument
    from game.commands._settings import add_settings_argument

    parser.add_argument("dirs", nargs="+", metavar="DIR", help="folders of labelled recordings (searched recursively)")
    parser.add_argument("--mode", choices=("adaptive", "faithful", "both"), default="both",
                        help="contact and start rules to evaluate (default both)")
    parser.add_argument("--cv", choices=("none", "participant"), default="none",
                        help="participant: also cross-validate the fitted verifier by participant")
    parser.add_argument("--markdown", action="store_true",
                        help="print the whole docs/evaluation.md (also measures the other start rules)")
    parser.add_argument("--write", metavar="PATH", default=None, help="write the report to PATH instead of stdout")
    parser.add_argument("--json", action="store_true", help="print per-recording results as JSON")
    add_jobs_argument(parser)
    add_gesture_argument(parser)
    add_settings_argument(parser)



def labelled_recordings(dirs: list[str]) -> list:
    """The labelled recordings under the folders, sorted; InputError for a folder that is not one
    or a set with none."""
    from pathlib import Path

    from game import analysis as an
    from game.errors import InputError

    paths = []
    for d in dirs:
        root = Path(d)
        if not root.is_dir():
            raise InputError(d, "not a folder")
        paths += sorted(p for p in root.rglob("*") if p.is_file() and an.label_recording(p) is not None)
    if not paths:
        raise InputError(" ".join(dirs), "no labelled recordings (Kinder-Gator names: POSE-p565_17-Walk-in-place-"
                                         "....csv, MSR Action3D names: a16_s01_e01_skeleton3D.txt)")
    return paths


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from game import analysis as an
    from game.commands._progress import jobs_of, progress_bar

    from game.commands._gestures import checked_gestures
    from game.commands._settings import on_mode, settings_table

    gestures = checked_gestures(args.gesture)
    settings = settings_table(args.settings)
    paths = labelled_recordings(args.dirs)
    modes = ("adaptive", "faithful") if args.mode == "both" else (args.mode,)
    jobs = jobs_of(args)
    results: dict[str, list] = {}
    folds: dict = {}
    with progress_bar() as bar:
        for m in modes:
            mode = on_mode(m, settings)
            results[m] = an.evaluate(paths, mode, jobs=jobs, progress=bar(f"{m}: recordings"), gestures=gestures)
            if args.cv == "participant" and an.config_for(mode).walk.start_rule == "verified":
                results[f"{m}, cross-validated"], folds = cross_validated(paths, mode, jobs, bar, gestures, m)
        variants = {}
        if args.markdown and "adaptive" in modes:
            variants = {name: an.evaluate(paths, an.merge_settings(table, settings), jobs=jobs,
                                          progress=bar(f"{name}: recordings"), gestures=gestures)
                        for name, table in an.LATENCY_VARIANTS.items()}
    if args.json:
        text = json.dumps({m: an.outcomes_json(o) for m, o in results.items()})
    elif args.markdown:
        from game.evaluation_report import markdown_report

        text = markdown_report(args.dirs, results, variants, folds, args.settings)
    else:
        text = an.format_text(results)
        if args.settings:
            text = f"settings on top of the modes: {', '.join(args.settings)}\n\n{text}"
    if args.write:
        Path(args.write).write_text(text + ("" if text.endswith("\n") else "\n"), encoding="utf-8")
    else:
        print(text)  # noqa: T201
    return 0


def cross_validated(paths: list, mode: str | dict, jobs: int, bar,
                    gestures: tuple[str, ...] = (), name: str | None = None) -> tuple[list, dict]:
    """Each participant's recordings scored by a verifier and jump and kick models fitted on
    everybody else's: the outcomes, and {participant: that verifier}."""
    import tempfile
    from pathlib import Path

    from game import analysis as an
    from game import recogniser as rc
    from game.motion import actions as ac
    from game.motion import verifier as vf

    name = name or str(mode)                      # (a settings table: the mode's name, for the bars)
    harvests = rc.harvest(paths, mode, jobs=jobs, progress=bar(f"{name}: decision points"))
    folds = rc.cross_validate(harvests)
    action_folds = rc.cross_validate_actions(harvests)
    with tempfile.TemporaryDirectory(prefix="wipnav-cv-") as tmp:
        files, models = {}, {}
        for participant, v in folds.items():
            files[participant] = str(Path(tmp) / f"{participant}.json")
            vf.write_verifier(v, files[participant])
            models[participant] = str(Path(tmp) / f"{participant}-actions.json")
            ac.write_models(action_folds[participant], models[participant])
        outcomes = an.evaluate(paths, mode, jobs=jobs, verifiers=files, action_models=models,
                               progress=bar(f"{name}: cross-validated"), gestures=gestures)
    return outcomes, folds
