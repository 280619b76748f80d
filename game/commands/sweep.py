"""`wipnav sweep`: settings x recordings or scenarios x an objective, on the local pool or on Ray."""

from __future__ import annotations

import argparse  # noqa: TC003 (used at run time by the CLI)

HELP = "sweep settings over recordings or scenarios and rank them by an objective (local pool or Ray)"
DESCRIPTION = """\
A sweep file (TOML; docs/sweeps.md) names settings to try (a [grid] of values per setting, every
combination, and/or a list of [[points]]; any SimConfig field by section: "walk.T",
"contact.knee_fraction", "splice.max_time_scale"), the data (labelled recordings, scored as `wipnav
eval` scores them, with cv = "participant" as `eval --cv participant` does; or scenarios, scored by
their metrics) and an objective (one of the eval's figures or a scenario metric, max or min).
Writes sweep.csv, sweep.md (the table, sorted by the objective) and sweep.png (the objective
against the settings) into --out (default runs/sweep-NAME) and prints the table.

  wipnav sweep docs/sweeps/knee-cue.toml                  # every core of this machine
  wipnav sweep my-sweep.toml --jobs 1 --out /tmp/sweep
  wipnav sweep my-sweep.toml --ray                        # a local Ray (pip install 'wipnav[ray]')
  wipnav sweep my-sweep.toml --ray auto                   # the Ray cluster this machine belongs to
  wipnav sweep my-sweep.toml --ray ray://head:10001       # a remote cluster's client address

The table is the same on the pool and on Ray, with any number of workers. On a cluster, every
node needs wipnav installed and the recordings at the same absolute paths."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from game.commands._progress import add_jobs_argument

    parser.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument("--out", metavar="DIR", help="output folder (default runs/sweep-NAME)")
    parser.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                        help="run the jobs on Ray: a cluster's address, or none for a local Ray")
    add_jobs_argument(parser)


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from game import sweep as sw
    from game.commands._progress import jobs_of, progress_bar

    jobs = jobs_of(args)
    sweep = sw.load_sweep(args.sweep)
    if args.ray is not None:
        executor = sw.ray_executor(args.ray or None, jobs if not args.ray else None)
    else:
        executor = sw.pool_executor(jobs)
    n = len(sweep.recordings or sweep.scenarios)
    where = f"Ray ({args.ray or 'local'})" if args.ray is not None else f"{jobs} worker process(es)"
    print(f"wipnav sweep: {sweep.name}: {len(sweep.points)} points x {n} {sweep.kind} on {where}",  # noqa: T201
          file=sys.stderr, flush=True)
    with progress_bar() as bar:
        result = sw.run_sweep(sweep, executor, bar)
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{_slug(sweep.name)}"
    paths = sw.save_sweep(result, out)
    print(result.markdown())  # noqa: T201
    print(f"wrote {', '.join(str(p) for p in paths)}")  # noqa: T201
    return 0


def _slug(name: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "sweep"
