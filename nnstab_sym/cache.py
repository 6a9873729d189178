"""Derivations cached on disk, keyed by their content.

What a process derives before it can simulate or verify anything — the built-in platforms' declarations, a
platform's reduced model (M̄, V̄_m, B̄, S, …), the closed loop of a design and its lowered CasADi functions — takes
seconds of SymPy, and depends only on what went in and on the code. ``memo`` keeps each result in a
``diskcache.Cache`` (SQLite plus files: safe for concurrent processes) under the SHA-256 of

- what went in, as text (``content``): ``srepr`` of every SymPy object, so the assumptions of every symbol
  (``real=True``, ``positive=True``) are part of it, and a platform file's parsed declaration — never its path (a
  notebook that edits ``robot.toml`` gets the new dynamics);
- ``fingerprint``: nnstab-sym's version and a digest of its own source, and the versions of SymPy, CasADi and
  Python (a new release, or an edited module, misses every entry).

Where: ``cache_dir`` (``$NNSTAB_CACHE_DIR``, else the user's cache folder of ``platformdirs``). Off: the
environment variable ``NNSTAB_NO_CACHE=1`` (the command line's ``nnstab --no-cache`` sets it, for child processes
too). An entry that cannot be read back (truncated, corrupt, from an incompatible pickle) is derived again and
rewritten; a cache folder that cannot be opened is said once and the process derives without it. Values are
pickled; SymPy objects are rebuilt unevaluated (their stored arguments are already canonical), which gives back the
very same trees (``tests/test_cache.py`` compares ``srepr`` of what comes back with a fresh derivation).

The key sees the package's code as it is on disk, not a function patched at run time: code that patches a derivation
(a test's mutant) runs it under ``disabled``, or the mutant's result would be stored under the real key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import logging
import os
import pickle
import re
import shutil
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache, wraps
from importlib import metadata
from pathlib import Path
from typing import Any, TypeVar

import sympy as sp

ENV_DIR = "NNSTAB_CACHE_DIR"
ENV_OFF = "NNSTAB_NO_CACHE"
#: diskcache evicts the least recently stored entries beyond this many bytes
SIZE_LIMIT = 2 << 30
#: every stored value starts with this line and the SHA-256 of the pickle that follows
MAGIC = b"nnstab-sym cache 1\n"
_OFF_VALUES = {"1", "true", "yes", "on"}

T = TypeVar("T")
log = logging.getLogger("nnstab.cache")
_MISS = object()
_STORES: dict[tuple[int, str], Any] = {}
_LOCK = threading.Lock()


def cache_dir() -> Path:
    """The cache folder.

    Returns
    -------
    pathlib.Path
        ``$NNSTAB_CACHE_DIR`` when set, else ``platformdirs.user_cache_dir("nnstab-sym")`` (``~/.cache/nnstab-sym`` on
        Linux). It need not exist yet.
    """
    where = os.environ.get(ENV_DIR, "").strip()
    if where:
        return Path(where).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("nnstab-sym"))


def enabled() -> bool:
    """Whether derivations are read from and written to the cache.

    Returns
    -------
    bool
        True unless ``NNSTAB_NO_CACHE`` is set to 1, true, yes or on (any case).
    """
    return os.environ.get(ENV_OFF, "").strip().lower() not in _OFF_VALUES


@contextmanager
def disabled() -> Iterator[None]:
    """A context manager: within the block, no derivation is read from or written to the cache.

    It sets ``NNSTAB_NO_CACHE=1``, which the processes started meanwhile inherit; the previous value is restored on
    leaving.

    Yields
    ------
    None
    """
    before = os.environ.get(ENV_OFF)
    os.environ[ENV_OFF] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(ENV_OFF, None)
        else:
            os.environ[ENV_OFF] = before


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


@cache
def fingerprint() -> str:
    """What every key includes besides the inputs (computed once per process).

    Returns
    -------
    str
        The versions of nnstab-sym, SymPy, CasADi and Python, the pickle protocol, and the SHA-256 of the package's own
        source files (a derivation is its code's).
    """
    h = hashlib.sha256()
    pkg = Path(__file__).resolve().parent
    for path in sorted(pkg.rglob("*.py")):
        h.update(path.relative_to(pkg).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return (f"nnstab-sym {_version('nnstab-sym')}; sympy {sp.__version__}; casadi {_version('casadi')}; "
            f"python {sys.version_info[0]}.{sys.version_info[1]}; pickle {pickle.HIGHEST_PROTOCOL}; "
            f"source {h.hexdigest()}")


def content(obj: Any) -> str:
    """An input as text, equal for equal inputs.

    Parameters
    ----------
    obj : object
        ``None``, a bool, int, float, str or bytes (by ``repr``), a SymPy object or matrix (``srepr``: symbols with
        their
        assumptions), a dataclass such as a ``Platform`` or a ``Reference`` (field by field, fields left out of ``==``
        included unless their metadata says ``content=False``), or a tuple, list or dict of these (dicts in their
        order).

    Returns
    -------
    str
        The text the key is hashed from.

    Raises
    ------
    TypeError
        For anything else: a key must not depend on an object's address.
    """
    if obj is None or isinstance(obj, bool | int | float | str | bytes):
        return repr(obj)
    if isinstance(obj, sp.Basic | sp.MatrixBase):
        return sp.srepr(obj)
    if isinstance(obj, tuple | list):
        return f"{type(obj).__name__}({', '.join(content(v) for v in obj)})"
    if isinstance(obj, dict):
        return "dict(" + ", ".join(f"{content(k)}: {content(v)}" for k, v in obj.items()) + ")"
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = ", ".join(f"{f.name}={content(getattr(obj, f.name))}" for f in dataclasses.fields(obj)
                           if f.metadata.get("content", True))  # e.g. a platform's source path
        return f"{type(obj).__module__}.{type(obj).__qualname__}({fields})"
    raise TypeError(f"no content key for a {type(obj).__name__}")


def key(kind: str, parts: Any) -> str:
    """The cache key of a derivation.

    Parameters
    ----------
    kind : str
        What is derived (``lyapunov.Q_P``, …); it prefixes the key.
    parts : object
        The inputs, anything ``content`` accepts.

    Returns
    -------
    str
        ``kind:`` then the hex SHA-256 of the fingerprint, the kind and the content of ``parts``.
    """
    text = f"{fingerprint()}\n{kind}\n{content(parts)}"
    return f"{kind}:{hashlib.sha256(text.encode()).hexdigest()}"


def _store() -> Any:
    """This process's diskcache.Cache on :func:`cache_dir` (one per process: a forked child opens its own), or None
    when the folder cannot be used (said once)."""
    where = cache_dir()
    slot = (os.getpid(), str(where))
    with _LOCK:
        if slot not in _STORES:
            try:
                import diskcache

                _STORES[slot] = diskcache.Cache(str(where), size_limit=SIZE_LIMIT)
            except Exception as exc:  # noqa: BLE001 - an unusable cache is slower, never an error
                log.warning("the derivation cache in %s cannot be used (%s); deriving without it (nnstab cache "
                            "--clear empties it)", where, _one_line(exc))
                _STORES[slot] = None
        return _STORES[slot]


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0]


def _read(store: Any, k: str) -> Any:
    try:
        blob = store.get(k, default=None, retry=True)
    except Exception as exc:  # noqa: BLE001 - an unreadable entry is a miss
        log.warning("cache entry %s unreadable (%s): derived again", k, _one_line(exc))
        return _MISS
    if blob is None:
        return _MISS
    n = len(MAGIC)
    if not isinstance(blob, bytes) or blob[:n] != MAGIC or hashlib.sha256(blob[n + 32:]).digest() != blob[n:n + 32]:
        log.warning("cache entry %s corrupt: derived again", k)
        return _MISS
    try:
        with sp.evaluate(False):  # the stored trees are canonical already: rebuild them as they are
            return pickle.loads(blob[n + 32:])
    except Exception as exc:  # noqa: BLE001 - e.g. a class renamed since: a miss
        log.warning("cache entry %s cannot be loaded (%s): derived again", k, _one_line(exc))
        return _MISS


def _write(store: Any, k: str, value: Any) -> None:
    try:
        body = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        store.set(k, MAGIC + hashlib.sha256(body).digest() + body, retry=True)
    except Exception as exc:  # noqa: BLE001 - a full disk or an unpicklable value: not stored, still returned
        log.warning("cache entry %s not stored (%s)", k, _one_line(exc))


def memo(kind: str, parts: Any, compute: Callable[[], T]) -> T:
    """``compute()``, or what it returned before for the same inputs and code; stored when computed.

    Parameters
    ----------
    kind : str
        What is derived (see ``key``).
    parts : object
        The inputs the result depends on, anything ``content`` accepts.
    compute : callable
        Derives the value when it is not stored; called with no arguments.

    Returns
    -------
    object
        The stored or computed value. With the cache off (``enabled``) or unusable, just ``compute()``.
    """
    if not enabled():
        return compute()
    store = _store()
    if store is None:
        return compute()
    k = key(kind, parts)
    value = _read(store, k)
    if value is not _MISS:
        log.debug("cache: %s from %s", kind, cache_dir())
        return value
    value = compute()
    _write(store, k, value)
    return value


def lookup(kind: str, parts: Any) -> Any:
    """What was stored for these inputs and code, without computing anything.

    Parameters
    ----------
    kind : str
        What is stored (see ``key``).
    parts : object
        The inputs, anything ``content`` accepts.

    Returns
    -------
    object or None
        The stored value; None when there is none, or the cache is off or unusable.
    """
    store = _store() if enabled() else None
    if store is None:
        return None
    value = _read(store, key(kind, parts))
    return None if value is _MISS else value


def store(kind: str, parts: Any, value: Any) -> None:
    """Store ``value`` for these inputs and code (nothing when the cache is off or unusable).

    Parameters
    ----------
    kind : str
        What is stored (see ``key``).
    parts : object
        The inputs, anything ``content`` accepts.
    value : object
        Anything picklable, e.g. the bytes of a compiled object file.
    """
    where = _store() if enabled() else None
    if where is not None:
        _write(where, key(kind, parts), value)


def on_disk(kind: str, parts: Callable[..., Any] | None = None) -> Callable[[Callable[..., T]], Callable[..., T]]:
    """Decorator: the function's results cached on disk (``memo``).

    Stack ``functools.cache`` above it to keep them in memory too.

    Parameters
    ----------
    kind : str
        What is derived (see ``key``).
    parts : callable, optional
        ``parts(*args, **kwargs)`` gives the content the key is made of; default the arguments by name, defaults
        filled in (``f()`` and ``f(default)`` are one entry).

    Returns
    -------
    callable
        The decorator, which wraps a function into one with the same signature.
    """
    def wrap(fn: Callable[..., T]) -> Callable[..., T]:
        signature = inspect.signature(fn)

        @wraps(fn)
        def cached(*args: Any, **kwargs: Any) -> T:
            if parts is not None:
                what = parts(*args, **kwargs)
            else:  # by name, defaults filled in: f() and f(default) are one entry
                bound = signature.bind(*args, **kwargs)
                bound.apply_defaults()
                what = tuple(bound.arguments.items())
            return memo(kind, what, lambda: fn(*args, **kwargs))
        return cached
    return wrap


def _owned(where: Path) -> list[Path]:
    """What diskcache made in ``where``: its database files and its two-level folders of value files."""
    if not where.is_dir():
        return []
    out = [p for p in where.iterdir() if p.name.startswith("cache.db")]
    return out + [p for p in where.iterdir() if p.is_dir() and re.fullmatch(r"[0-9a-f]{2}", p.name)]


def size() -> tuple[int, int]:
    """The entries and bytes on disk of the cache folder.

    Returns
    -------
    tuple of (int, int)
        (entries, bytes); (0, 0) when the folder is empty or absent; the entry count is 0 when the database cannot be
        read.
    """
    where = cache_dir()
    files = [f for p in _owned(where) for f in ([p] if p.is_file() else p.rglob("*")) if f.is_file()]
    total = sum(f.stat().st_size for f in files)
    if not (where / "cache.db").is_file():
        return 0, total
    try:
        import diskcache

        with diskcache.Cache(str(where)) as c:
            return len(c), total
    except Exception:  # noqa: BLE001 - a corrupt database: no count
        return 0, total


def clear() -> int:
    """Empty the cache folder: every file diskcache made there, nothing else.

    The folder may be one the user named in ``NNSTAB_CACHE_DIR``: other files in it are left alone.

    Returns
    -------
    int
        The number of entries there were (0 if the database was unreadable).
    """
    where = cache_dir()
    entries = size()[0]
    with _LOCK:
        for slot in [s for s in _STORES if s[1] == str(where)]:
            store = _STORES.pop(slot)
            if store is not None and slot[0] == os.getpid():
                store.close()
    for p in _owned(where):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
    return entries
