"""One generated C function as a C target lists it (:mod:`.c_target`), and the registry of C outputs a user adds
beside the built-in ones.

A new C output is one function of the design returning its :class:`Spec` records, registered with
:func:`register_output`; the one front (:mod:`.generate`, for every C target) then writes its ``.c`` and
``.h``, compile it into the library through the Makefile and CMakeLists.txt, and list it in REPORT.md::

    @register_output
    def energy(sc):
        x = ca.SX.sym("x", sc.n_state)
        return [Spec("nnstab_energy", "½‖ν‖²", lambda: ca.Function("nnstab_energy", [x], [...]))]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca


@dataclass(frozen=True)
class Spec:
    """One generated C function: its name (prefix nnstab_), its one-line description in REPORT.md, and the builder of
    its CasADi Function."""
    name: str
    doc: str
    build: Callable[[], ca.Function]


#: the C outputs added to every generated folder after the built-in functions, in registration order
OUTPUTS: list[Callable[[Any], list[Spec]]] = []


def register_output(make: Callable[[Any], list[Spec]]) -> Callable[[Any], list[Spec]]:
    """Add a C output: ``make(scenario)`` gives the :class:`Spec` records of the functions to generate for that design
    (an empty list where it does not apply). Usable as a decorator; returns `make`.

    Parameters
    ----------
    make : callable
        Called with the design (a ``Design``) each time C is generated.

    Returns
    -------
    callable
        `make` itself.
    """
    if make not in OUTPUTS:
        OUTPUTS.append(make)
    return make


def unregister_output(make: Callable[[Any], list[Spec]]) -> None:
    """Remove a C output added by :func:`register_output` (nothing when it is not registered).

    Parameters
    ----------
    make : callable
        The function given to :func:`register_output`.
    """
    if make in OUTPUTS:
        OUTPUTS.remove(make)


def extra_specs(sc: Any, taken: list[str]) -> list[Spec]:
    """The registered outputs' functions for design `sc`; a name that is taken (a built-in function's, another
    output's) or lacks the ``nnstab_`` prefix is a ValueError.

    Parameters
    ----------
    sc : Design
        The design C is generated for.
    taken : list of str
        The names of the built-in functions.

    Returns
    -------
    list of Spec
        In registration order.
    """
    out, names = [], set(taken)
    for make in OUTPUTS:
        for s in make(sc):
            if not s.name.startswith("nnstab_") or not s.name.isidentifier() or s.name in names:
                raise ValueError(f"C output {s.name!r}: a new C identifier starting with nnstab_ is needed")
            names.add(s.name)
            out.append(s)
    return out
