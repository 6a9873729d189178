"""Building generated/ with its Makefile, running the C demo, loading the library."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
from contextlib import contextmanager
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import UsageError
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
    """`make` in src with objects and binaries in build, one process at a time per build folder; returns build
    (absolute: make runs in src, so a relative build folder would land inside it)."""
    build = Path(build).absolute()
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
