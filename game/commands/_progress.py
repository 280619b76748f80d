"""A rich progress bar over files, and the --jobs option, for the commands that work through many
recordings or scenarios (analyze, eval, fit-recogniser, run, sweep).

    with progress_bar() as bar:
        an.evaluate(paths, jobs=jobs_of(args), progress=bar("recordings"))   # bar(label) -> progress(done, total)

The bar draws on standard error only when that is a terminal: redirected or in CI, the commands
print nothing but their results.
"""

from __future__ import annotations

import contextlib
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from collections.abc import Callable, Iterator

JOBS_HELP = "worker processes (default 0: every core); the results are the same whatever the number"


def add_jobs_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--jobs", type=int, default=0, metavar="N", help=JOBS_HELP)


def jobs_of(args: argparse.Namespace) -> int:
    """--jobs as a number of worker processes: 0 is every core; a negative number is refused."""
    import os

    from game.errors import InputError

    if args.jobs < 0:
        raise InputError("--jobs", f"must be 0 (every core) or a number of worker processes, not {args.jobs}")
    return max(1, int(args.jobs) or os.cpu_count() or 1)


def _no_progress(label: str) -> None:  # noqa: ARG001 (the factory's signature)
    return None


@contextlib.contextmanager
def progress_bar(enabled: bool | None = None) -> Iterator[Callable[[str], Callable[[int, int], None] | None]]:
    """A factory of progress callbacks, one task each, drawn while the block runs."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield _no_progress
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as prog:
        def task(label: str) -> Callable[[int, int], None]:
            tid = prog.add_task(label, total=None)

            def update(done: int, total: int) -> None:
                prog.update(tid, completed=done, total=total)

            return update

        yield task
