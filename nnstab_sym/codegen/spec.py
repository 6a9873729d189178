"""One generated C function as the code generator lists it (:mod:`.generate`, :mod:`.design_c`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class Spec:
    """One generated C function: its name (prefix nnstab_), its one-line description in REPORT.md, and the builder of
    its CasADi Function."""
    name: str
    doc: str
    build: Callable[[], ca.Function]
