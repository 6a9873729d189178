"""Size limits of a run, in one place. Every size is checked when a scenario or campaign is
validated, before anything is built; a run over a limit is refused with one line (exit 2).

- memory: the estimated peak of ``nnstab simulate`` (all of a scenario's controllers, its
  integration checks, figures and CSV) must stay under ``max_memory_gib``; the CLI flag
  ``--max-memory GIB`` overrides it.
- run length: RK4 steps, hidden neurons, samples and certificate boxes are bounded so that a
  typo (``horizon = 1e9``, ``samples = 1e12``) is not a run of hours; ``--allow-long`` lifts
  these bounds (memory is still checked).

The memory model is measured (``/usr/bin/time``-free: ``ru_maxrss`` of a child running
``simulation.report.run`` on paper-smooth variants, N_h = 10 and 40; see the README): about
``BYTES_PER_STATE_ROW`` per state entry per logged row and ``BYTES_PER_STATE_STEP`` per state
entry per RK4 step between two logged rows, on top of ``BASE_BYTES``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, replace

GIB = 1 << 30

#: peak RSS of a run with one logged row (interpreter, NumPy, CasADi, SymPy, matplotlib loaded)
BASE_BYTES = 200 * (1 << 20)
#: per state entry and logged row, with the integration checks (RK4 at dt/2, CVODES, ε = 0 twin)
BYTES_PER_STATE_ROW = 240
#: per state entry and RK4 step inside one logging interval (CasADi's map over the interval)
BYTES_PER_STATE_STEP = 160


@dataclass(frozen=True)
class Limits:
    max_memory_gib: float = 4.0
    """estimated peak memory of a simulation (``--max-memory``)"""
    max_steps: int = 20_000_000
    """RK4 steps of one controller (the committed scenarios take 30 000)"""
    max_n_hidden: int = 100
    """hidden neurons N_h (the symbolic model grows as N_h²; the paper uses 10)"""
    max_samples: int = 100_000_000
    """samples per claim of a campaign (the committed campaign takes 10⁶)"""
    max_boxes: int = 10_000_000
    """certificate boxes per claim (the committed campaign allows 2·10⁵)"""
    max_grid: int = 100
    """points per axis of a campaign's gain map (the committed one has 12)"""
    long: bool = False
    """``--allow-long``: lift every bound above except memory"""


_current = Limits()


def current() -> Limits:
    return _current


@contextlib.contextmanager
def override(max_memory_gib: float | None = None, allow_long: bool = False) -> Iterator[Limits]:
    """The limits in force inside the block (the CLI's ``--max-memory`` and ``--allow-long``)."""
    global _current
    old = _current
    new = old
    if max_memory_gib is not None:
        new = replace(new, max_memory_gib=float(max_memory_gib))
    if allow_long:
        new = replace(new, long=True)
    _current = new
    try:
        yield new
    finally:
        _current = old


def simulation_bytes(n_state: int, rows: int, per_log: int, controllers: int, checks: bool) -> int:
    """Estimated peak memory of simulating `controllers` runs of `rows` logged rows with `per_log`
    RK4 steps between rows (the integration checks double the steps per row and add two runs)."""
    runs = controllers + (2 if checks else 0)
    return int(BASE_BYTES + BYTES_PER_STATE_ROW * n_state * rows * runs
               + BYTES_PER_STATE_STEP * n_state * per_log * (2 if checks else 1))


def gib(n_bytes: float) -> str:
    return f"{n_bytes / GIB:.3g} GiB"
