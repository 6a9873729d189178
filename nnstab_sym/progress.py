"""Progress for steps that take more than a few seconds: a tqdm bar on a terminal, and one log
line per finished stage with its elapsed time always (also when stderr is not a terminal).

Messages go through the ``nnstab`` logger at INFO, so a script that does not configure logging
sees nothing, and ``nnstab -q`` silences them.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

log = logging.getLogger("nnstab")
T = TypeVar("T")


def _bars() -> bool:
    return log.isEnabledFor(logging.INFO) and sys.stderr.isatty()


def bar(items: Iterable[T], desc: str, total: int | None = None) -> Iterator[T]:
    """Iterate over `items`, with a progress bar on a terminal (nothing otherwise)."""
    if not _bars():
        yield from items
        return
    from tqdm import tqdm  # only for a bar on a terminal: a run without one does not load it

    with tqdm(items, desc=desc, total=total, leave=False, file=sys.stderr, dynamic_ncols=True) as it:
        yield from it


@contextlib.contextmanager
def stage(desc: str) -> Iterator[None]:
    """Log ``desc: <elapsed> s`` when the block finishes (INFO on the ``nnstab`` logger)."""
    t0 = time.perf_counter()
    yield
    log.info("%s: %.1f s", desc, time.perf_counter() - t0)
