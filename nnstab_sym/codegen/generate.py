"""`nnstab codegen`: the one front of the generated C, for any design a C target covers.

The design's C target (:mod:`.c_target`: the paper's laws, :mod:`.paper_c`; a tracking or path design,
:mod:`.design_c`) says which functions, wrapper, scenario header, demo and batched kernel its folder holds; what
every folder shares is made here, once: the registered C outputs (:mod:`.spec`), CasADi's sources (with one
deterministic post-pass that marks unused parameters, `(void)iw;` …, a known CasADi limitation, casadi#1875,
#2014, that otherwise breaks `-Wextra -Werror`), the Makefile, CMakeLists.txt and REPORT.md. The paper's
generated/ is what :func:`generate` makes for the paper-smooth design. :func:`file_names` is the generator's own
list of what it writes.
"""

from __future__ import annotations

from typing import Any

from ..errors import UsageError
from . import design_c, paper_c, templates  # noqa: F401  (the built-in C targets register themselves)
from .c_files import casadi_sources, cmakelists, makefile, report
from .c_target import CTarget, target_for
from .spec import Spec, extra_specs

#: the files of every generated folder besides each function's .c and .h and the batched kernel's
WRAPPER_FILES = ("nnstab.h", "nnstab.c", "nnstab_scenario.h", "demo.c", "Makefile", "CMakeLists.txt", "REPORT.md")


def _all_specs(target: CTarget) -> list[Spec]:
    built_in = target.specs()
    return built_in + extra_specs(target.sc, [s.name for s in built_in])  # the registered C outputs


def file_names(sc: Any) -> list[str]:
    """The files :func:`generate` writes for a design (nothing is generated).

    Parameters
    ----------
    sc : Design
        The design.

    Returns
    -------
    list of str
        Each function's ``.c`` and ``.h``, the wrapper, scenario header, demo, build files and REPORT.md, and the
        batched kernel's files where the target has them.

    Raises
    ------
    UsageError
        One line when no C target covers the design.
    """
    target = target_for(sc)
    return ([f"{s.name}.{ext}" for s in _all_specs(target) for ext in ("c", "h")] + list(WRAPPER_FILES)
            + target.batch_files())


def generate(sc: Any, only: list[str] | None = None, folder: str = "generated") -> dict[str, str]:
    """Every generated file's name and text for a design, computed in memory (nothing written).

    Parameters
    ----------
    sc : Design
        The design: its C target's functions at its N_h, its run as the demo's.
    only : list of str, optional
        Generate just these functions (their ``.c`` and ``.h``; no wrapper or build files).
    folder : str, optional
        The folder the files go to, as REPORT.md's build line names it (``make -C <folder>``).

    Returns
    -------
    dict of str to str
        File name -> text: the names of :func:`file_names` (those of `only` when given).

    Raises
    ------
    UsageError
        One line when no C target covers the design or its target refuses it, or for an unknown name in `only`.
    """
    target = target_for(sc)
    all_specs = _all_specs(target)
    known = [s.name for s in all_specs]
    for n in only or []:
        if n not in known:
            raise UsageError(f"unknown function '{n}' (known: {', '.join(known)})")
    wanted = [s for s in all_specs if not only or s.name in only]  # --only builds just those
    funcs = {s.name: s.build() for s in wanted}
    files = casadi_sources(funcs)
    if not only:
        h, c = target.wrapper(funcs)
        batch = [n for n in target.batch_files() if n.endswith(".c")]
        files |= {"nnstab.h": h, "nnstab.c": c, "nnstab_scenario.h": target.scenario_header(),
                  "demo.c": templates.render(target.demo), "Makefile": makefile(known, batch),
                  "CMakeLists.txt": cmakelists(known, batch),
                  "REPORT.md": report(funcs, {s.name: s.doc for s in all_specs}, notes=target.notes(),
                                      folder=folder)}
        files |= target.batch_sources()
    return files
