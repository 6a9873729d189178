"""Building generated/ with its Makefile, running the C demo, loading the library."""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import subprocess
from contextlib import contextmanager
from functools import cache as _memoize
from pathlib import Path

import casadi as ca
import numpy as np

from .. import cache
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
    src = Path(src)
    with _exclusive(Path(build)):
        keys = _object_keys(src, cc, cflags)
        _restore_objects(keys, build)
        before = _mtimes(keys, build)
        p = subprocess.run(["make", "-s", jobs, "-C", str(src), f"BUILD={build}", f"CC={cc}", f"CFLAGS={cflags}"],
                           capture_output=True, text=True)
        if p.returncode == 0:
            _keep_objects(keys, build, before)
    if p.returncode != 0:
        raise UsageError(f"building generated C failed: {first_error(p, 'make')}")
    return build


_INCLUDE = re.compile(rb'^\s*#\s*include\s*"([^"]+)"', re.M)


@_memoize
def _compiler_id(cc: str) -> str:
    """The compiler's path and its first ``--version`` line: part of an object's cache key."""
    p = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return f"{shutil.which(cc) or cc}: {(p.stdout.splitlines() or [''])[0]}"


def _local_text(src: Path, name: str, seen: set[str]) -> bytes:
    """A source file's bytes followed by those of every header of the folder it includes (transitively)."""
    path = src / name
    if name in seen or not path.is_file():
        return b""
    seen.add(name)
    body = path.read_bytes()
    return (name.encode() + b"\0" + body + b"\0"
            + b"".join(_local_text(src, inc.decode(), seen) for inc in _INCLUDE.findall(body)))


def _object_keys(src: Path, cc: str, cflags: str) -> dict[str, tuple]:
    """The cache parts of each object `make` builds from a ``.c`` of `src`: the compiler, the flags (CFLAGS, the
    Makefile's own rules, OMP/OPT from the environment), the source and the folder's headers it includes. Equal parts
    give the same object, so a build of the same C elsewhere (a test's copy of generated/, an example's folder)
    reuses it instead of compiling the batched kernels again."""
    makefile = (src / "Makefile").read_bytes() if (src / "Makefile").is_file() else b""
    env = tuple(os.environ.get(v, "") for v in ("OMP", "OPT"))
    return {c.stem: ("c-object", _compiler_id(cc), cflags, env, makefile, _local_text(src, c.name, set()))
            for c in sorted(src.glob("*.c"))}


def _restore_objects(keys: dict[str, tuple], build: Path) -> None:
    """Put each missing object whose parts were built before into `build` (newer than its source, so make keeps
    it)."""
    for stem, parts in keys.items():
        obj = build / f"{stem}.o"
        if obj.exists():
            continue
        blob = cache.lookup("c-object", parts)
        if isinstance(blob, bytes):
            tmp = obj.with_name(f".{obj.name}.{os.getpid()}.tmp")
            tmp.write_bytes(blob)
            os.replace(tmp, obj)


def _mtimes(keys: dict[str, tuple], build: Path) -> dict[str, int | None]:
    """Each object's modification time in ns (None when absent): what make compiles afterwards has another."""
    return {stem: (obj.stat().st_mtime_ns if (obj := build / f"{stem}.o").is_file() else None) for stem in keys}


def _keep_objects(keys: dict[str, tuple], build: Path, before: dict[str, int | None]) -> None:
    """Store each object make compiled (its time differs from `before`), for the next build of the same C; objects it
    kept were restored from the cache or built before, and are not read again."""
    after = _mtimes(keys, build)
    for stem, parts in keys.items():
        if after[stem] is not None and after[stem] != before[stem]:
            cache.store("c-object", parts, (build / f"{stem}.o").read_bytes())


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
