"""IPOPT solves that honour Ctrl-C: every ``nlpsol`` call of the package goes through :func:`solve`.

CasADi checks for signals while IPOPT iterates; a SIGINT there runs Python's handler, whose
KeyboardInterrupt CasADi catches and turns into an IPOPT status (``NonIpopt_Exception_Thrown`` with
CasADi 3.8, ``User_Requested_Stop`` with others): the call returns normally and the run would go on
to exit 0. :func:`solve` notes a SIGINT delivered during the solve (its handler wraps the one in
force) and re-raises the interrupt once the solver returns, so the command ends with 130.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

#: IPOPT's statuses for a stop requested from outside (an interrupt), whatever else noticed it
INTERRUPTED = frozenset({"User_Requested_Stop"})


def solve(solver: Any, **args: Any) -> Any:
    """``solver(**args)`` for a CasADi ``nlpsol`` function, raising KeyboardInterrupt when a SIGINT came
    during the solve or IPOPT reports a user-requested stop.

    Parameters
    ----------
    solver : casadi.Function
        An ``nlpsol`` solver.
    **args
        Its inputs (``x0``, ``lbx``, ``ubx``, ``lbg``, ``ubg``, ...).

    Returns
    -------
    dict
        The solver's outputs (``x``, ``f``, ``g``, ...).

    Raises
    ------
    KeyboardInterrupt
        When the solve was interrupted, even if CasADi swallowed the interrupt.
    """
    hit: list[int] = []
    installed = False
    previous: Any = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.getsignal(signal.SIGINT)
        if callable(previous):  # a Python handler (the default one raises KeyboardInterrupt)
            def noted(signum: int, frame: Any) -> None:
                hit.append(signum)
                previous(signum, frame)

            signal.signal(signal.SIGINT, noted)
            installed = True
    try:
        sol = solver(**args)
    finally:
        if installed:
            signal.signal(signal.SIGINT, previous)
    if hit or solver.stats().get("return_status") in INTERRUPTED:
        raise KeyboardInterrupt
    return sol
