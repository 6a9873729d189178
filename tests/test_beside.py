"""The forked second half of a campaign (nnstab_sym.beside): its results, errors and fallbacks, and a campaign
whose results are the same, in the same order, forked or sequential."""

from __future__ import annotations

import os
import threading

import pytest
import sympy as sp

from nnstab_sym.beside import Beside, parallel_allowed
from nnstab_sym.errors import UsageError


def _pid_and(x):
    return os.getpid(), x * 2


def _raises():
    raise UsageError("c.toml: one clear line")


def _dies():
    os._exit(7)


def _unpicklable():
    return lambda: None


def test_the_function_runs_in_another_process_and_its_value_comes_back():
    assert parallel_allowed()
    pid, v = Beside(_pid_and, 21).result()
    assert v == 42 and pid != os.getpid()


def test_sequential_when_asked(monkeypatch):
    monkeypatch.setenv("NNSTAB_WORKERS", "1")
    assert not parallel_allowed()
    assert Beside(_pid_and, 1).result() == (os.getpid(), 2)


def test_errors_come_back_as_they_were_raised():
    with pytest.raises(UsageError, match="^c.toml: one clear line") as info:
        Beside(_raises).result()
    assert str(info.value) == "c.toml: one clear line"  # what the CLI prints: the child's traceback is a note
    with pytest.raises(RuntimeError, match="died .exit code 7"):
        Beside(_dies).result()
    with pytest.raises(RuntimeError, match="could not be sent back"):
        Beside(_unpicklable).result()


def test_cancel_stops_a_running_child():
    import time

    b = Beside(time.sleep, 30)
    t0 = time.perf_counter()
    b.cancel()
    assert time.perf_counter() - t0 < 5 and not b._proc.is_alive()


def _summary(cr):
    from nnstab_sym.verification import campaign

    return campaign.results_json(cr), [(r.claim.id, r.method, r.verdict) for r in cr.results + cr.mutant_results]


def test_a_campaign_forked_equals_it_sequential(monkeypatch):
    """Claims of both halves (a structural claim derives a platform; the skew mutant too), stated claims, a
    Python claim and the mutants: the results and their order do not depend on the fork."""
    from nnstab_sym.verification import campaign
    from nnstab_sym.verification.methods import Inequality

    x = sp.Symbol("x", real=True)
    extra = Inequality("mine.true", ("—",), "x² + 1 > 0", (x,), x**2 + 1, ((-1.0, 1.0),), expected="holds")
    c = campaign.parse({"name": "x", "samples": 2000, "claims": ["struct.diffdrive.Mbar-spd", "t1.54"],
                        "claim": [{"id": "a", "margin": "x**2 + 1", "variables": {"x": [-1, 1]}}]}, "c.toml")
    forked = _summary(campaign.run(c, extra_claims=(extra,)))
    monkeypatch.setenv("NNSTAB_WORKERS", "1")
    sequential = _summary(campaign.run(c, extra_claims=(extra,)))
    assert forked == sequential
    ids = [i for i, _m, _v in forked[1]]
    assert ids.index("struct.diffdrive.Mbar-spd") < ids.index("t1.54") < ids.index("a") < ids.index("mine.true")
    assert ids.index("mut.57-small-bz") < ids.index("mut.skew-symmetric-term") < ids.index("mut.50-too-strong")


class _Odd(Exception):
    """An exception that cannot travel: its __init__ differs from its args (plain pickle cannot rebuild it) and it
    holds a lock (no reducer can pickle it: libraries such as dask make exceptions of the first kind picklable once
    imported, so the lock keeps the test independent of what ran before in the process)."""

    def __init__(self, a, b):
        super().__init__(f"{a} {b}")
        self.lock = threading.Lock()


def _raises_odd():
    raise _Odd(1, 2)


def _fails_fast():
    raise UsageError("c.toml: found early")


def test_an_exception_that_cannot_be_rebuilt_is_one_runtime_error_and_tracebacks_are_kept():
    with pytest.raises(RuntimeError, match="could not be sent back"):
        Beside(_raises_odd).result()
    try:
        Beside(_dies_in_a_function).result()
    except ZeroDivisionError as exc:
        assert any("_dies_in_a_function" in n for n in exc.__notes__)


def _dies_in_a_function():
    return 1 / 0


def test_check_raises_as_soon_as_the_child_has_failed():
    import time

    b = Beside(_fails_fast)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 10:
        try:
            b.check()
        except UsageError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError("check() never raised")
    with pytest.raises(UsageError):
        b.result()
