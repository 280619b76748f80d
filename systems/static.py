"""Per-character constants the systems derive from a character's static arrays, made once.

The characters of one CharacterSpec share its arrays (feet, knees, hips) and its Skeleton, while
each has its own Character: keyed by those shared objects' identities (held in the entry, so their
ids stay theirs), a thousand characters of one spec share one entry. Caches keyed per Character
(an lru_cache of 64) were rebuilt on every tick once a world had more characters than entries.
"""

from __future__ import annotations

from typing import Any, Callable

_MADE: dict[tuple, tuple] = {}
LIMIT = 256         # entries before the table starts again (distinct specs x kinds: a handful)


def remembered(kind: str, arrays: tuple, make: Callable[[], Any]) -> Any:
    """make()'s value for these `arrays` (compared by identity), made on first asking."""
    key = (kind, *map(id, arrays))
    hit = _MADE.get(key)
    if hit is None or any(a is not b for a, b in zip(hit[0], arrays, strict=True)):
        if len(_MADE) >= LIMIT:
            _MADE.clear()
        hit = _MADE[key] = (arrays, make())
    return hit[1]
