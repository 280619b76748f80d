"""A rich progress bar over files for the commands that work through many recordings.

    with progress_bar() as bar:
        an.evaluate(paths, progress=bar("recordings"))     # bar(label) -> progress(done, total)

It draws on standard error only when that is a terminal: redirected or in CI, the commands print
nothing but their results.
"""

from __future__ import annotations

import contextlib
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator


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
