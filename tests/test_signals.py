"""Ctrl-C during an IPOPT solve ends the run with 130 (issue 25, item 4): CasADi catches the KeyboardInterrupt of a
SIGINT that arrives while IPOPT iterates and returns a status (NonIpopt_Exception_Thrown with CasADi 3.8), so a
bare ``solver(...)`` goes on to the next start and the command exits 0; nnstab_sym.verification.nlp.solve re-raises
it, and every IPOPT solve of the package goes through it."""

from __future__ import annotations

import ast
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = textwrap.dedent("""
    import os, signal, sys, time
    # Ctrl-C's default handler, as an interactive run has it: a child of a background job starts with SIGINT ignored
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import casadi as ca
    import numpy as np
    from nnstab_sym.verification.nlp import solve
    n = 300  # about a second a solve, nearly all of it inside IPOPT
    x = ca.SX.sym("x", n)
    f = ca.sumsqr(ca.sin(x * ca.DM(np.arange(1, n + 1))) + x**2) + ca.sum1(ca.cos(3 * x) * x) ** 2
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f}, {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                       "ipopt.tol": 1e-300, "ipopt.acceptable_iter": 0, "error_on_fail": False})
    call = (lambda **a: solver(**a)) if os.environ.get("BARE") else (lambda **a: solve(solver, **a))
    print("ready", flush=True)
    try:
        for k in range(3 if os.environ.get("BARE") else 20):
            print("solving", k, flush=True)
            call(x0=np.linspace(-3, 3, n) * (1 + k / 100))
    except KeyboardInterrupt:
        sys.exit(130)
    print("finished", flush=True)
""")


def _interrupted(env: dict[str, str]) -> tuple[int, str, float]:
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT), **env})
    assert p.stdout.readline().strip() == "ready"
    assert p.stdout.readline().startswith("solving")
    time.sleep(0.3)  # inside the first solve
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=300)
    return p.returncode, out + err, time.perf_counter() - t0


def test_sigint_inside_an_ipopt_solve_exits_130():
    code, out, seconds = _interrupted({})
    assert code == 130 and "finished" not in out, out
    assert seconds < 15, seconds  # at the end of the interrupted solve, not after the other 19


def test_the_signal_test_catches_a_bare_solver_call():
    """The mutant (the old code's bare call): CasADi swallows the interrupt, the loop finishes, exit 0."""
    code, out, _seconds = _interrupted({"BARE": "1"})
    assert code == 0 and "finished" in out and "KeyboardInterrupt" in out, (code, out)


def test_every_ipopt_solve_goes_through_the_helper():
    """No nlpsol solver is called directly: each call of a name bound to ca.nlpsol(...) is nlp.solve's."""
    for path in (ROOT / "nnstab_sym").rglob("*.py"):
        if path.name == "nlp.py":
            continue
        tree = ast.parse(path.read_text())
        solvers = {t.id for node in ast.walk(tree) if isinstance(node, ast.Assign)
                   and isinstance(node.value, ast.Call) and getattr(node.value.func, "attr", "") == "nlpsol"
                   for t in node.targets if isinstance(t, ast.Name)}
        bare = [node.lineno for node in ast.walk(tree) if isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name) and node.func.id in solvers]
        assert not bare, f"{path}: IPOPT called without nlp.solve at lines {bare}"
