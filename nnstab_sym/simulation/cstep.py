"""The RK4 step of a closed loop as compiled C: CasADi's C of the very step function the VM runs
(:attr:`~.integrate.Compiled.step`), built once per source and loaded back as a CasADi Function.

Portable flags (:data:`FLAGS`): ``-O2`` with no ``-march`` and ``-ffp-contract=off``, so the compiler
emits the baseline instruction set of the target (SSE2 on x86-64, no FMA contraction) and the results
are the same bytes on any x86-64 machine, AVX2 or AVX-512.  The library is named by the hash of the
compiler's identity, the flags and the source, in the cache folder's ``step/`` (:func:`step_folder`), and
compiled in a private temporary folder, then moved into place with :func:`os.replace`: concurrent
processes building the same step each write their own file and the last rename wins with identical
bytes; a stale or half-written library is never loaded.

:func:`default_step` is what ``nnstab simulate`` and the API use by default: this C step when a C
compiler is found, else CasADi's VM, said in one line on the ``nnstab`` logger (stderr).
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import threading
from functools import cache
from pathlib import Path

import casadi as ca

from .. import cache as disk_cache
from ..errors import UsageError
from ..paths import generated_dir
from .integrate import compiled_for
from .scenario import Design

log = logging.getLogger("nnstab")

#: the compiler flags of the step: portable (no -march, no FMA contraction), position-independent, shared
FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
#: the name of the step in its library
NAME = "nnstab_loop_step"

_LOCK = threading.Lock()
_WARNED: set[str] = set()


def find_compiler() -> str | None:
    """The C compiler to use, ``$CC`` (default ``gcc``), or None when it is not on the PATH."""
    cc = os.environ.get("CC", "gcc")
    return cc if shutil.which(cc) is not None else None


@cache
def compiler_identity(cc: str) -> str:
    """The first line of ``cc --version`` (part of the build's hash: another compiler is another build)."""
    p = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return (p.stdout.splitlines() or [""])[0].strip()


def source(step: ca.Function) -> str:
    """The C source of a step function (x, t, dt, p) -> x_next by CasADi's CodeGenerator, named :data:`NAME`."""
    f = ca.Function(NAME, step.sx_in(), step.call(step.sx_in()), step.name_in(), step.name_out())
    cg = ca.CodeGenerator(f"{NAME}.c", {})
    cg.add(f)
    return cg.dump()


def step_folder() -> Path:
    """Where the C steps are built: ``step/`` in the cache folder (:func:`nnstab_sym.cache.cache_dir`), apart from
    ``generated/`` (whose output set `nnstab codegen` swaps as a whole, so a simulation beside it never loses its
    library); ``generated/build/step/`` when the cache folder cannot be made."""
    folder = disk_cache.cache_dir() / "step"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return generated_dir() / "build" / "step"
    return folder


def library(src: str, cc: str, folder: Path | None = None) -> Path:
    """The shared library of a C source built with `cc` and :data:`FLAGS` under `folder` (default
    :func:`step_folder`), named by the hash of the compiler, the flags and the source; built when
    missing (in a temporary folder beside it, then renamed into place). A failed build is a one-line
    :class:`UsageError`."""
    folder = folder or step_folder()
    h = hashlib.sha256("\0".join([cc, compiler_identity(cc), *FLAGS, src]).encode()).hexdigest()[:16]
    out = folder / f"libnnstab_step-{h}.so"
    if out.is_file():
        return out
    with _LOCK:
        if out.is_file():
            return out
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            c_file, so = Path(tmp, f"{NAME}.c"), Path(tmp, out.name)
            c_file.write_text(src)
            p = subprocess.run([cc, *FLAGS, str(c_file), "-lm", "-o", str(so)], capture_output=True, text=True)
            if p.returncode:
                lines = p.stderr.strip().splitlines() or [f"{cc} exited with status {p.returncode}"]
                raise UsageError("building the C step failed: "
                                 + next((ln for ln in lines if "error" in ln), lines[-1]).strip())
            os.replace(c_file, out.with_suffix(".c"))  # the source beside it, for reading
            os.replace(so, out)
    return out


_STEPS: dict[tuple[int, str], tuple[ca.Function, ca.Function]] = {}


def c_step(step: ca.Function, cc: str | None = None) -> ca.Function:
    """A step function compiled to C (:func:`library`) and loaded as a CasADi Function with the same
    signature (x, t, dt, p) -> x_next; once per step function and compiler in a process."""
    cc = cc or find_compiler()
    if cc is None:
        raise UsageError(f"C compiler '{os.environ.get('CC', 'gcc')}' not found (set CC or install gcc)")
    key = (id(step), cc)
    if key not in _STEPS:  # the VM's step kept beside its C: alive while its id is a key
        _STEPS[key] = (step, ca.external(NAME, str(library(source(step), cc))))
    return _STEPS[key][1]


def c_step_for(sc: Design) -> ca.Function:
    """The C step of a scenario's closed loop (:func:`c_step` of ``compiled_for(sc).step``)."""
    return c_step(compiled_for(sc).step)


def default_step(sc: Design) -> ca.Function:
    """The RK4 step ``nnstab simulate`` uses by default: the C step (:func:`c_step_for`) when a C compiler is
    found and builds it, else CasADi's VM (``compiled_for(sc).step``), said once per reason in one line on the
    ``nnstab`` logger (stderr)."""
    cc = find_compiler()
    reason = f"no C compiler found ('{os.environ.get('CC', 'gcc')}' is not on the PATH; set CC)"
    if cc is not None:
        try:
            return c_step_for(sc)
        except (UsageError, OSError) as exc:
            reason = str(exc)
    if reason not in _WARNED:
        _WARNED.add(reason)
        log.warning("%s: simulating with CasADi's VM (slower)", reason)
    return compiled_for(sc).step
