"""The generated C RK4 step of a design as a CasADi Function: generated (like `nnstab codegen`) when missing or stale,
built with :mod:`.cbuild` and loaded; the paper's laws at N_h = 10 from generated/ itself."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import casadi as ca

from ..errors import UsageError
from ..output import write_set
from ..paths import generated_dir, verify_dir
from ..simulation import design
from .cbuild import external, make
from .design_c import DESIGN_LAWS
from .generate import generate
from .paper_c import LAWS, refuse_input_scale


@cache
def compiled_step(law: str, n_hidden: int = 10) -> ca.Function:
    """The generated C RK4 step ``nnstab_step_<law>`` from generated/build (built if needed), as a
    CasADi Function with the signature of the VM's step: (x, t, dt, p) -> x_next.

    Pass it as ``step=`` to :func:`nnstab_sym.simulation.integrate.simulate`."""
    if law not in LAWS:
        raise UsageError(f"the generated C is for the paper's laws {' and '.join(LAWS)}, not {law!r}")
    if n_hidden == 10:
        build = make(generated_dir(), generated_dir() / "build")
    else:  # another N_h: generated (like `nnstab codegen`) and built under generated/build/nh<N_h>/ (not committed)
        build = make(generated_for(n_hidden), generated_dir() / "build" / f"nh{n_hidden}" / "build")
    return external(f"nnstab_step_{law}", build)


def generated_for(n_hidden: int) -> Path:
    """The C of the paper loop at N_h = `n_hidden` (the demo on paper-smooth at that N_h), generated into
    generated/build/nh<N_h>/src when missing or stale; returns that folder."""
    sc = replace(design.load(verify_dir() / "designs" / "paper-smooth.toml"), n_hidden=n_hidden)
    src = generated_dir() / "build" / f"nh{n_hidden}" / "src"
    files = generate(sc)
    if not all((src / n).is_file() and (src / n).read_text() == t for n, t in files.items()):
        src.parent.mkdir(parents=True, exist_ok=True)
        write_set(src, files)
    return src


def compiled_step_for(sc) -> ca.Function:
    """The generated C RK4 step of a scenario's closed loop as a CasADi Function (x, t, dt, p) -> x_next: the paper's
    laws through :func:`compiled_step`; a tracking or path design generated (like `nnstab codegen`) into
    generated/build/design-<name>-nh<N_h>/src when missing or stale and built beside it (not committed)."""
    if sc.law not in DESIGN_LAWS:
        refuse_input_scale(sc)
        return compiled_step(sc.law, sc.n_hidden)
    root = generated_dir() / "build" / f"design-{_slug(sc.name)}-nh{sc.n_hidden}"
    src = root / "src"
    files = generate(sc)
    if not all((src / n).is_file() and (src / n).read_text() == t for n, t in files.items()):
        src.mkdir(parents=True, exist_ok=True)
        write_set(src, files)
    return external(f"nnstab_step_{sc.law}", make(src, root / "build"))


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:60]
