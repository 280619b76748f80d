"""The error types that reach users.

Every reader and source raises a subclass of `WipnavError` for bad input or a missing runtime;
the CLI prints `str(error)` as one line and exits with status 2. Anything else escaping is a bug.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path


class WipnavError(Exception):
    """Base of every user-facing error: one line, naming the file or source and the reason."""


class InputError(WipnavError):
    """A file (or stream) that cannot be read: names the source, the line if known, the reason."""

    def __init__(self, source: str | Path, reason: str, line: int | None = None) -> None:
        self.source = str(source)
        self.reason = reason
        self.line = line
        where = f"{self.source}:{line}" if line is not None else self.source
        super().__init__(f"{where}: {reason}")

    def __reduce__(self) -> tuple:
        # raised in a worker process (game.analysis.run_jobs, Ray), it is pickled to the parent:
        # rebuilt from its own arguments, not from the one-line message
        return type(self), (self.source, self.reason, self.line)


class BVHError(InputError):
    """A malformed BVH file (truncated, wrong channel count, non-numeric value, missing MOTION...)."""


class ClipError(InputError):
    """A malformed motion clip in another format (DeepMimic JSON), or a clip unusable for its purpose."""


class RecordingError(InputError):
    """An unreadable skeleton recording (wipnav's own format or an imported public format)."""


class LevelError(InputError):
    """An invalid level file."""


class ScenarioError(InputError):
    """An invalid scenario file."""


class SensorUnavailable(WipnavError):
    """A live sensor or its native runtime is missing; the message says what and how to install it."""


class GestureError(InputError):
    """A gesture that cannot be loaded: an unknown name, no such module or class, a class that is not
    a GestureSystem, or a constructor that raised (names the spec and the reason)."""
