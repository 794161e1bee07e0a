"""Progress bars for long work (tqdm, on standard error): shown only when standard error is a
terminal and ``FREEMESH_PROGRESS`` is not ``0``, so logs, pipes and CI stay clean."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def enabled() -> bool:
    """Whether bars are drawn here (a terminal, not switched off)."""
    return os.environ.get("FREEMESH_PROGRESS", "1") != "0" and sys.stderr.isatty()


def counter(total: int, desc: str, unit: str = "it"):
    """A bar to advance by hand (``update``, ``close``), or None when not :func:`enabled`."""
    if not enabled():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False)


def progress(
    items: Iterable[T], desc: str, total: int | None = None, unit: str = "it"
) -> Iterator[T]:
    """``items`` as they come, with a bar named ``desc`` when :func:`enabled`."""
    if not enabled():
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, desc=desc, total=total, unit=unit, file=sys.stderr, leave=False)
