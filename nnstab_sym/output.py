"""Writing outputs.

An *output set* is the folder of files one command writes (``verify/designs/<name>/``,
``verify/campaigns/<name>/``, ``verify/derivation/<platform>/``, ``generated/``, ``verify/bench/``).
:func:`write_set` writes the whole set into a hidden sibling folder and swaps it in with one
rename (``renameat2(RENAME_EXCHANGE)`` on Linux): a reader, a kill (even SIGKILL), an interrupt or
a write error at any moment leaves either the complete old set or the complete new one, never a
mix. Hidden temporaries left by a killed run are removed by the next run that writes beside them.

A temporary is named ``.<name>.nnstab-tmp-<pid>-<token>-<n>`` (``.old`` appended for an old set parked
between two renames): a fixed prefix of this tool, the writing process, a random token drawn once per
run (16 hex digits) and a counter. Only names of exactly that form are ever taken for leftovers: an
editor's ``.report.md.swp`` or any other hidden file is the user's, and makes the folder foreign.

A folder is only swapped when everything in it is ours (a file of the new set, a name the command
may write, or an entry to keep such as ``generated/build/``): a user's unrelated files are never
deleted; an ``--out`` folder holding them is refused with one line.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import os
import re
import secrets
import shutil
import signal
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputError

#: Output folders completed by this process (for a truthful message after an interrupt).
written: list[Path] = []

_TMP = "nnstab-tmp-"  # temporaries: .<name>.nnstab-tmp-<pid>-<token>-<n>[.old]
_TOKEN = secrets.token_hex(8)  # drawn once per run: with the prefix and the pid, a name nobody else uses
_COUNT = itertools.count()
_TMP_RE = re.compile(r"\.(?P<name>.+)\." + re.escape(_TMP) + r"(?P<pid>\d+)-[0-9a-f]{16}-\d+(?P<old>\.old)?", re.S)


def _tmp_name(name: str) -> str:
    """A fresh temporary's name for the entry `name` (see the module's docstring)."""
    return f".{name}.{_TMP}{os.getpid()}-{_TOKEN}-{next(_COUNT)}"


def temporary_of(entry: str) -> tuple[str, int, bool] | None:
    """``(name, pid, parked old set)`` when `entry` is the name of one of our temporaries, else None."""
    m = _TMP_RE.fullmatch(entry)
    return (m["name"], int(m["pid"]), bool(m["old"])) if m else None


def _create(folder: Path, *, directory: bool, name: str) -> tuple[Path, int | None]:
    """Create a fresh temporary for `name` in `folder` (a folder, or a file opened for writing: its fd)."""
    while True:
        tmp = folder / _tmp_name(name)
        try:
            if directory:
                os.mkdir(tmp, 0o700)
                return tmp, None
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600)
        except FileExistsError:
            continue


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write to a temporary file beside `path`, then rename: a failed run leaves the old file."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp, fd = _create(path.parent, directory=False, name=path.name)
    except OSError as exc:
        raise OutputError(f"cannot write to {path.parent}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_all(files: dict[Path, str | bytes]) -> None:
    """Each file replaced atomically, one by one (not as a set: prefer :func:`write_set`)."""
    for path, data in files.items():
        write_atomic(path, data)


# ------------------------------------------------------------------------------ output sets
def _top(names: Iterable[str]) -> set[str]:
    return {Path(n).parts[0] for n in names}


def check_target(folder: Path, names: Iterable[str], *, keep: Iterable[str] = (), ours: Iterable[str] = ()) -> Path:
    """Refuse (one line, before any work) an output folder that cannot receive the set `names`:
    a file in its place, an unwritable parent, or entries that are not ours. Returns the folder
    with symbolic links resolved (the set replaces the link's target)."""
    folder = Path(folder)
    if folder.is_symlink():
        folder = folder.resolve()
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"cannot write to {folder}: it is a file, not a folder")
    parent = folder.parent
    probe = parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"cannot write to {folder}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write to {folder}: permission denied on {probe}")
    if folder.is_dir():
        names = list(names)
        files = _top(names)
        dirs = {Path(n).parts[0] for n in names if len(Path(n).parts) > 1}
        allowed = files | set(keep) | set(ours)
        try:
            entries = sorted(os.scandir(folder), key=lambda e: e.name)
        except OSError as exc:
            raise OutputError(f"cannot write to {folder}: {exc.strerror}") from None
        for e in entries:
            t = temporary_of(e.name)
            if t is not None and t[0] in allowed and not t[2] and e.is_file(follow_symlinks=False):
                continue  # a temporary of write_atomic left by a killed run: goes with the old set
            is_dir = e.is_dir(follow_symlinks=False)
            mismatch = e.name not in allowed or (e.name in files and is_dir != (e.name in dirs))
            if mismatch and e.name not in set(keep):
                raise OutputError(f"cannot write to {folder}: it holds {e.name!r}, which is not one of the files "
                                  "nnstab writes there (give an empty or new folder; nothing was written)")
    return folder


_EXCHANGE = None


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported here."""
    global _EXCHANGE
    if _EXCHANGE is None:
        try:
            f = ctypes.CDLL(None, use_errno=True).renameat2
            f.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
            _EXCHANGE = f
        except (OSError, AttributeError, TypeError):  # no renameat2 (not Linux, old glibc)
            _EXCHANGE = False
    if not _EXCHANGE:
        return False
    at_fdcwd, rename_exchange = -100, 2
    if _EXCHANGE(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the file system cannot exchange
        return False
    raise OSError(err, os.strerror(err), str(b))


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(folder: Path, keep: Iterable[str] = ()) -> None:
    """Remove the temporaries of killed runs beside `folder` (only those whose process is gone).
    An old set parked by a run killed between its two renames (no atomic exchange) is put back;
    entries to keep (``build/``) found in a temporary are moved back into the folder."""
    folder = Path(folder)
    try:
        entries = list(os.scandir(folder.parent))
    except OSError:
        return
    stale = [Path(e.path) for e in entries if (t := temporary_of(e.name)) and t[0] == folder.name
             and not _alive(t[1]) and e.is_dir(follow_symlinks=False)]
    for s in sorted(stale, key=lambda p: not p.name.endswith(".old")):
        if s.name.endswith(".old") and not folder.exists():
            os.rename(s, folder)  # the old set, parked by a run killed before it put the new one in place
            continue
        if folder.is_dir():
            for k in keep:
                if (s / k).exists() and not (folder / k).exists():
                    os.rename(s / k, folder / k)
        shutil.rmtree(s, ignore_errors=True)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the swap and its bookkeeping are done."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, ValueError, OSError):
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_set(folder: Path, files: dict[str, str | bytes], *, keep: Iterable[str] = (),
              ours: Iterable[str] = ()) -> Path:
    """Replace the output set in `folder` by `files` (relative name -> content) as one unit.

    `keep`: entries of the folder that are not part of the set but stay (``build``); `ours`: other
    names this command may write (e.g. a figure the new set does not have), removed with the old
    set. Anything else already in the folder makes it refuse (:func:`check_target`).
    Raises :class:`OutputError` (one line) when the folder cannot be written; the old set is then
    intact. Returns the folder written."""
    keep, ours = tuple(keep), tuple(ours)
    folder = check_target(folder, files, keep=keep, ours=ours)
    parent = folder.parent
    tmp: Path | None = None
    try:
        try:
            parent.mkdir(parents=True, exist_ok=True)
            clean_stale(folder, keep)
            with _signals_deferred():  # an interrupt between mkdir and the assignment would leak it
                tmp = _create(parent, directory=True, name=folder.name)[0]
        except OSError as exc:
            raise OutputError(f"cannot write to {folder}: {exc.strerror}") from None
        _write_and_swap(folder, tmp, files, keep)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            old = tmp.with_name(tmp.name + ".old")
            if old.exists() and folder.exists():
                shutil.rmtree(old, ignore_errors=True)
    return folder


def _keep_time_if_same(before: Path, path: Path, raw: bytes) -> None:
    """Give `path` the modification time of `before` when it holds the same bytes: an unchanged file of a rewritten
    set stays as old as it was (make then rebuilds only what changed, e.g. generated/'s objects)."""
    try:
        st = before.stat()
        if st.st_size == len(raw) and before.is_file() and before.read_bytes() == raw:
            os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    except OSError:
        pass


def _write_and_swap(folder: Path, tmp: Path, files: dict[str, str | bytes], keep: tuple[str, ...]) -> None:
    """Write the set into `tmp`, then swap it with `folder` (signals deferred); `tmp` ends holding the old set."""
    old = tmp.with_name(tmp.name + ".old")
    try:
        for name, data in files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            raw = data.encode() if isinstance(data, str) else data
            with open(path, "xb") as fh:
                fh.write(raw)
            os.chmod(path, 0o644)
            _keep_time_if_same(folder / name, path, raw)
        for sub in sorted({p.parent for p in tmp.rglob("*") if p.is_file()} - {tmp}):
            os.chmod(sub, 0o777 & ~_umask())
        os.chmod(tmp, folder.stat().st_mode & 0o7777 if folder.is_dir() else 0o777 & ~_umask())
    except OSError as exc:
        raise OutputError(f"cannot write to {folder}: {exc.strerror}; its previous files are unchanged") from None
    with _signals_deferred():
        try:
            if not folder.exists():
                os.rename(tmp, folder)
            elif not _exchange(tmp, folder):
                os.rename(folder, old)  # no atomic exchange here: a kill now leaves the old set parked
                os.rename(tmp, folder)  # in `old`, which the next run puts back (clean_stale)
                os.rename(old, tmp)
        except OSError as exc:
            raise OutputError(f"cannot write to {folder}: {exc.strerror}") from None
        written.append(folder)
        for k in keep:  # tmp now holds the old set
            if (tmp / k).exists() and not (folder / k).exists():
                os.rename(tmp / k, folder / k)
        shutil.rmtree(tmp, ignore_errors=True)


def interrupted_message() -> str:
    """The one line printed after an interrupt: which output sets this run completed, if any."""
    if not written:
        return "nnstab: interrupted; nothing was written, earlier outputs are unchanged"
    return (f"nnstab: interrupted; new complete output in {', '.join(map(str, written))}; "
            "every other output is unchanged")
