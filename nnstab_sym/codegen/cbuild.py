"""Building generated/ with its Makefile, running the C demo, loading the library."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import UsageError
from ..paths import generated_dir
from ..simulation.cstep import find_compiler


def compiler() -> str:
    """The C compiler to use (``$CC``, default gcc: :func:`~nnstab_sym.simulation.cstep.find_compiler`); a missing
    compiler or make is a one-line UsageError."""
    cc = find_compiler()
    if cc is None:
        raise UsageError(f"C compiler '{os.environ.get('CC', 'gcc')}' not found (set CC or install gcc)")
    if shutil.which("make") is None:
        raise UsageError("'make' not found")
    return cc


@contextmanager
def _exclusive(folder: Path):
    """Hold an exclusive lock on `folder` (flock on the directory itself: no lock file is left behind), so two
    processes (two test workers, two commands) building into one folder take turns instead of mixing objects."""
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def make(src: Path, build: Path, opt: str = "-O2", extra_cflags: str = "") -> Path:
    """`make` in src with objects and binaries in build, one process at a time per build folder; returns build."""
    cc = compiler()
    cflags = f"-std=c99 -Wall -Wextra -Werror -pedantic {opt} {extra_cflags}".strip()
    jobs = f"-j{os.cpu_count() or 1}"  # the two batched kernels take ~16 s of CPU each: in parallel
    with _exclusive(Path(build)):
        p = subprocess.run(["make", "-s", jobs, "-C", str(src), f"BUILD={build}", f"CC={cc}", f"CFLAGS={cflags}"],
                           capture_output=True, text=True)
    if p.returncode != 0:
        raise UsageError(f"building generated C failed: {first_error(p, 'make')}")
    return build


def first_error(p: subprocess.CompletedProcess, tool: str) -> str:
    """The line of a failed build worth one line of output: the first that says 'error'."""
    lines = p.stderr.strip().splitlines() or [f"{tool} exited with status {p.returncode}"]
    return next((ln for ln in lines if "error" in ln), lines[-1]).strip()


def run_demo(build: Path, out_csv: Path) -> np.ndarray:
    """Run the built C demo, writing its CSV to ``out_csv``; returns the rows (t and the first six state entries)."""
    p = subprocess.run([str(build / "nnstab_demo"), str(out_csv)], capture_output=True, text=True)
    if p.returncode != 0:
        raise UsageError(f"the C demo failed: {p.stderr.strip()}")
    return np.loadtxt(out_csv, delimiter=",", skiprows=1)


def external(name: str, build: Path) -> ca.Function:
    """A generated function from the compiled shared library, as a CasADi Function."""
    return ca.external(name, str(build / "libnnstab.so"))


@cache
def compiled_step(law: str, n_hidden: int = 10) -> ca.Function:
    """The generated C RK4 step ``nnstab_step_<law>`` from generated/build (built if needed), as a
    CasADi Function with the signature of the VM's step: (x, t, dt, p) -> x_next.

    Pass it as ``step=`` to :func:`nnstab_sym.simulation.integrate.simulate`."""
    if law not in ("smooth", "exponential"):
        raise UsageError(f"the generated C is for the paper's laws smooth and exponential, not {law!r}")
    if n_hidden == 10:
        build = make(generated_dir(), generated_dir() / "build")
    else:  # another N_h: generated (like `nnstab codegen`) and built under generated/build/nh<N_h>/ (not committed)
        build = make(generated_for(n_hidden), generated_dir() / "build" / f"nh{n_hidden}" / "build")
    return external(f"nnstab_step_{law}", build)


def generated_for(n_hidden: int) -> Path:
    """The C of the paper loop at N_h = `n_hidden` (the demo on paper-smooth at that N_h), generated into
    generated/build/nh<N_h>/src when missing or stale; returns that folder."""
    from dataclasses import replace

    from ..output import write_set
    from ..paths import verify_dir
    from ..simulation import scenario
    from .generate import generate

    sc = replace(scenario.load(verify_dir() / "designs" / "paper-smooth.toml"), n_hidden=n_hidden)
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
    from .design_c import DESIGN_LAWS

    if sc.law not in DESIGN_LAWS:
        from .generate import refuse_input_scale

        refuse_input_scale(sc)
        return compiled_step(sc.law, sc.n_hidden)
    from ..output import write_set
    from .generate import generate

    root = generated_dir() / "build" / f"design-{_slug(sc.name)}-nh{sc.n_hidden}"
    src = root / "src"
    files = generate(sc)
    if not all((src / n).is_file() and (src / n).read_text() == t for n, t in files.items()):
        src.mkdir(parents=True, exist_ok=True)
        write_set(src, files)
    return external(f"nnstab_step_{sc.law}", make(src, root / "build"))


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:60]
