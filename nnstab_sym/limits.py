"""Size limits of a run, in one place. Every size is checked when a scenario or campaign is
validated, before anything is built; a run over a limit is refused with one line (exit 2).

- memory: the estimated peak of ``nnstab simulate`` (all of a scenario's controllers, its
  integration checks, figures and CSV) must stay under ``max_memory_gib``; the CLI flag
  ``--max-memory GIB`` overrides it.
- input files: a design, campaign, study, theorem design or platform file must be a regular file
  of at most ``max_input_bytes`` (checked before it is read, without blocking on a FIFO or device);
  ``--allow-long`` raises that to ``max_input_bytes_long``; no list in it may hold more than
  ``max_list_entries`` entries (10⁶ waypoints are refused before they are validated).
- run length: RK4 steps, hidden neurons, samples and certificate boxes are bounded so that a
  typo (``horizon = 1e9``, ``samples = 1e12``) is not a run of hours; ``--allow-long`` lifts
  these bounds (memory is still checked).

The memory model is measured: peak ``ru_maxrss`` of a child process running
``simulation.report.run`` on paper-smooth variants (N_h = 10 and 40; 1 or 4 controllers, with and
without the integration checks; logged rows 3 000 to 30 000, steps per row 10 to 30 000). Per state
entry and logged row: ``ROW_BYTES`` + ``ROW_BYTES_PER_CONTROLLER`` per controller +
``ROW_BYTES_CHECKS`` with the integration checks; per state entry and RK4 step between two logged
rows: ``STEP_BYTES`` (twice that with the checks, which rerun at dt/2); ``BASE_BYTES`` on top.
Measured peak (estimate), MiB: N_h = 10, 1 controller, 30 000 rows: 568 (633), with the checks
750 (846); 3 000 rows: 182 (225); 4 controllers with the checks, 12 000 rows: 678 (684); one row of
30 000 steps: 568 (605); the same at N_h = 40: 1 771 (1 764).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, replace

GIB = 1 << 30

#: peak RSS of a run with one logged row (interpreter, NumPy, CasADi, SymPy, matplotlib, the model)
BASE_BYTES = 180 * (1 << 20)
ROW_BYTES = 90
ROW_BYTES_PER_CONTROLLER = 70
ROW_BYTES_CHECKS = 75
STEP_BYTES = 150


@dataclass(frozen=True)
class Limits:
    """The size limits of a run (defaults here; :func:`override` puts the CLI's --max-memory and --allow-long in
    force)."""
    max_memory_gib: float = 4.0
    """estimated peak memory of a simulation (``--max-memory``)"""
    max_steps: int = 10_000_000
    """RK4 steps of one controller (the committed scenarios take 30 000; about 30 µs a step measured)"""
    max_n_hidden: int = 100
    """hidden neurons N_h (building the model took 1.3 s at N_h = 10, 9.7 s at 40, 59 s at 100)"""
    max_samples: int = 100_000_000
    """samples per claim of a campaign (the committed campaign takes 10⁶; 0.65–1.1 s per 10⁶ measured)"""
    max_boxes: int = 2_000_000
    """certificate boxes per claim (the committed campaign allows 2·10⁵; 10⁵ boxes took 30 s and 15 MiB)"""
    max_starts: int = 1000
    """IPOPT starts per claim (the committed campaign takes 8)"""
    max_grid: int = 100
    """points per axis of a campaign's gain map (the committed one has 12)"""
    max_study_steps: int = 1_000_000_000
    """robot-steps of a whole study, runs × RK4 steps of a run (the committed studies take up to 2·10⁶; the batched
    C measured 6·10⁶ a second on two threads: 10⁹ is about 3 minutes, the VM takes hours)"""
    max_input_bytes: int = 1 << 20
    """bytes of one input file (the committed ones are under 10 KiB; a 50 MB design took 56 s and 403 MB)"""
    max_input_bytes_long: int = 16 << 20
    """bytes of one input file under ``--allow-long`` (parsing 16 MiB of TOML took 20 s)"""
    max_list_entries: int = 10_000
    """entries of any one list (array) in an input file, checked before the file is validated (the longest
    committed one has 8; waypoints allow 200): not lifted by ``--allow-long``"""
    long: bool = False
    """``--allow-long``: lift every bound above except memory (input files: up to ``max_input_bytes_long``)"""

    def input_bytes(self) -> int:
        """The size limit of an input file in force (``max_input_bytes``, or the long one under ``--allow-long``)."""
        return self.max_input_bytes_long if self.long else self.max_input_bytes


_current = Limits()


def current() -> Limits:
    """The limits in force (the defaults, or those of the innermost :func:`override` block)."""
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
    RK4 steps between two rows, with or without the integration checks."""
    per_row = ROW_BYTES + ROW_BYTES_PER_CONTROLLER * controllers + (ROW_BYTES_CHECKS if checks else 0)
    return int(BASE_BYTES + per_row * n_state * rows + STEP_BYTES * n_state * per_log * (2 if checks else 1))


def gib(n_bytes: float) -> str:
    """A byte count in GiB to three significant digits, e.g. '1.5 GiB' (for messages)."""
    return f"{n_bytes / GIB:.3g} GiB"
