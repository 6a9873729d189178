"""Run one function in a forked child process beside the caller's own work (the second core).

A campaign's work splits into two halves that share nothing but their inputs (the claims and the
gain map in the caller; the mutants and the trajectory claims beside it): :class:`Beside` starts the
second half in a ``fork`` child at once and hands its result back, pickled through a pipe, when
:meth:`Beside.result` is called. Each half is deterministic (seeded), so the results are the ones a
sequential run gives; ``tests/test_beside.py`` checks that they are equal.

Sequential instead (the function runs inside :meth:`Beside.result`) when fork is unavailable (not
Linux/BSD), inside a daemonic process (which may not have children), or when the environment
variable ``NNSTAB_WORKERS`` is ``1``. An exception in the child is raised again in the caller (a
user error keeps its one line); a child that dies (killed, out of memory) is a RuntimeError.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import sys
import traceback
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from .errors import UsageError

T = TypeVar("T")


def check_workers_env() -> None:
    """Refuse (one :class:`~.errors.UsageError` line) an ``NNSTAB_WORKERS`` that is set but not a positive integer."""
    raw = os.environ.get("NNSTAB_WORKERS")
    if raw is None or raw.strip() == "":
        return
    try:
        ok = int(raw.strip()) >= 1
    except ValueError:
        ok = False
    if not ok:
        raise UsageError(f"environment variable NNSTAB_WORKERS must be a positive integer (1: no parallel child), "
                         f"got {raw!r}")


def parallel_allowed() -> bool:
    """Whether :class:`Beside` forks: fork available, not a daemonic process, NNSTAB_WORKERS ≠ 1."""
    if os.environ.get("NNSTAB_WORKERS", "").strip() == "1":
        return False
    if "fork" not in mp.get_all_start_methods():
        return False
    return not mp.current_process().daemon


def _child(conn, fn: Callable[..., Any], args: tuple) -> None:
    try:
        payload = (True, fn(*args))
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller, KeyboardInterrupt too
        exc.add_note("in the forked worker:\n" + traceback.format_exc())
        payload = (False, exc)
    finally:  # the child ends in os._exit: what it printed must leave its buffers first
        sys.stdout.flush()
        sys.stderr.flush()
    try:
        data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        pickle.loads(data)  # what cannot be rebuilt in the caller is reported, not a confusing unpickling error
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or exception: say so in the caller
        what = repr(payload[1]) if not payload[0] else "result"
        data = pickle.dumps((False, RuntimeError(f"the {what} of {fn.__name__} could not be sent back: {exc}")))
    try:
        conn.send_bytes(data)
        conn.close()
    except OSError:  # the caller is gone (killed): nothing to report to
        pass


class Beside(Generic[T]):
    """``fn(*args)`` in a forked child, started now; :meth:`result` waits for it (sequential fallback:
    see the module's docstring)."""

    def __init__(self, fn: Callable[..., T], *args: Any):
        self._fn, self._args = fn, args
        self._proc, self._data = None, None
        if parallel_allowed():
            ctx = mp.get_context("fork")
            self._conn, child_end = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_child, args=(child_end, fn, args), daemon=True)
            self._proc.start()
            child_end.close()

    def check(self) -> None:
        """Raise now, without waiting, if the child has already finished with an exception (a user error found
        while building must not wait for the caller's own work); a finished child's value is kept for
        :meth:`result`."""
        if self._proc is not None and self._data is None and self._conn.poll():
            self._receive()
            ok, value = pickle.loads(self._data)
            if not ok:
                raise value

    def _receive(self) -> None:
        try:
            self._data = self._conn.recv_bytes()
        except EOFError:
            self._proc.join()
            raise RuntimeError(f"the worker running {self._fn.__name__} died (exit code {self._proc.exitcode})") \
                from None
        finally:
            self._conn.close()
        self._proc.join()

    def result(self) -> T:
        """The function's value (its exception raised here)."""
        if self._proc is None:
            return self._fn(*self._args)
        if self._data is None:
            self._receive()
        ok, value = pickle.loads(self._data)
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """Stop the child if it still runs (the caller failed first)."""
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
