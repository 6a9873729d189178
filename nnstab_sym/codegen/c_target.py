"""The C targets: which generated C covers which designs, as a registry.

`nnstab codegen` has one front (:func:`nnstab_sym.codegen.generate.generate`) over shared cores (CasADi's
sources, the build files and REPORT.md: :mod:`.c_files`; the wrapper's parts: :mod:`.c_wrapper`). What differs
between designs is a :class:`CTarget`: the functions it generates, its wrapper, scenario header, demo, batched
kernel and report notes. Built in: the paper's point-stabilization laws (:mod:`.paper_c`, both laws in one folder,
chosen at run time) and a tracking or path-following design (:mod:`.design_c`). A new kind of design's C is one
subclass, registered with :func:`register_target`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import casadi as ca

from ..errors import UsageError
from ..paths import display_path
from .spec import Spec


class CTarget:
    """The C of one kind of design: a subclass per kind, an instance per design.

    Parameters
    ----------
    sc : Design
        The design the C is generated for (its demo's run, its N_h).

    Attributes
    ----------
    name : str
        What the target covers, as messages list it.
    demo : str
        The demo's template in ``codegen/templates/``.
    """

    name: ClassVar[str] = ""
    demo: ClassVar[str] = "demo.c"

    def __init__(self, sc: Any) -> None:
        self.sc = sc

    @classmethod
    def covers(cls, sc: Any) -> bool:
        """Whether this target generates the C of design `sc`."""
        raise NotImplementedError

    def check(self) -> None:
        """Refuse (one-line :class:`UsageError`) what the target covers but cannot generate; nothing by default."""

    def specs(self) -> list[Spec]:
        """The built-in generated functions, in the order of the folder's files."""
        raise NotImplementedError

    def wrapper(self, funcs: dict[str, ca.Function]) -> tuple[str, str]:
        """``nnstab.h`` and ``nnstab.c`` over the generated functions `funcs`."""
        raise NotImplementedError

    def scenario_header(self) -> str:
        """``nnstab_scenario.h``: the demo's run as C constants."""
        raise NotImplementedError

    def batch_files(self) -> list[str]:
        """The names of the batched kernel's files in this folder, its ``.c`` files built into the library (none
        by default); known without generating them."""
        return []

    def batch_sources(self) -> dict[str, str]:
        """The batched kernel's files by name, the names of :meth:`batch_files` (none by default)."""
        return {}

    def notes(self) -> list[str]:
        """REPORT.md's paragraphs after the table (none by default)."""
        return []


#: the C targets, tried in order: the first that covers a design generates its C
TARGETS: list[type[CTarget]] = []


def register_target(cls: type[CTarget]) -> type[CTarget]:
    """Add a C target (usable as a class decorator).

    Parameters
    ----------
    cls : type
        A subclass of :class:`CTarget`.

    Returns
    -------
    type
        `cls` itself.
    """
    if not (isinstance(cls, type) and issubclass(cls, CTarget)):
        raise TypeError(f"a C target is a CTarget subclass, got {cls!r}")
    if cls not in TARGETS:
        TARGETS.append(cls)
    return cls


def target_for(sc: Any) -> CTarget:
    """The C target of design `sc`, checked.

    Parameters
    ----------
    sc : Design
        The design.

    Returns
    -------
    CTarget
        The first registered target that covers it.

    Raises
    ------
    UsageError
        One line when no target covers the design, or its target refuses it.
    """
    for cls in TARGETS:
        if cls.covers(sc):
            target = cls(sc)
            target.check()
            return target
    raise UsageError(f"{display_path(sc.source)}: no generated C covers {sc.platform} with law {sc.law!r} (the C "
                     f"covers {'; '.join(c.name for c in TARGETS)})")
