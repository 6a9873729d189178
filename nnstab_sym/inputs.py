"""Reading users' files: TOML as data, one line for every way a file can be unreadable.

A file is read only when it is a regular file (a FIFO, a device such as ``/dev/zero`` or a folder is
refused without blocking: it is checked with ``stat`` and opened non-blocking) of at most
:meth:`.limits.Limits.input_bytes` bytes (1 MiB; ``--allow-long`` 64 MiB), read no further than that.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

from . import limits
from .errors import UsageError, one_line

_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _not_regular(mode: int, path: Path, what: str) -> UsageError:
    if stat.S_ISDIR(mode):
        return UsageError(f"{what} file {path} is a folder, not a file")
    kind = next((k for test, k in _KINDS if test(mode)), "not a regular file")
    return UsageError(f"{what} file {path} is {kind}, not a regular file; give a file")


def _too_big(path: Path, what: str, size: str, limit: int) -> UsageError:
    hint = "" if limits.current().long else " (--allow-long raises it where the command has it)"
    return UsageError(f"{what} file {path} is {size} bytes, over the limit of {limit} bytes for an input "
                      f"file{hint}")


def read_bounded(path: str | Path, what: str) -> bytes:
    """The bytes of the user's file `path` (a `what` file: design, campaign, ...), checked to be a regular file
    under the size limit in force before it is read; every failure is one :class:`UsageError` line.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages.

    Returns
    -------
    bytes
        The file's content.
    """
    path = Path(path)
    limit = limits.current().input_bytes()
    try:
        st = os.stat(path)  # follows a symbolic link; never blocks
        if not stat.S_ISREG(st.st_mode):
            raise _not_regular(st.st_mode, path, what)
        if st.st_size > limit:
            raise _too_big(path, what, str(st.st_size), limit)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise UsageError(f"{what} file not found: {path}") from None
    except NotADirectoryError:
        raise UsageError(f"{what} file not found: {path} (a part of the path is a file)") from None
    except OSError as exc:
        raise UsageError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # replaced between the stat and the open
            raise _not_regular(st.st_mode, path, what)
        chunks, n = [], 0
        while n <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - n))
            if not chunk:
                break
            chunks.append(chunk)
            n += len(chunk)
        if n > limit:  # grew after the stat
            raise _too_big(path, what, f"more than {limit}", limit)
        return b"".join(chunks)
    except OSError as exc:
        raise UsageError(f"cannot read {what} {path}: {exc.strerror}") from None
    finally:
        os.close(fd)


def read_toml(path: str | Path, what: str) -> dict:
    """A TOML file as a dict; a missing, unreadable, irregular, oversized, non-UTF-8 or malformed file is one line."""
    path = Path(path)
    raw = read_bounded(path, what)
    try:
        text = raw.decode("utf-8")
        text = text.removeprefix("\ufeff")  # a byte-order mark (some Windows editors write one): not content
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise UsageError(f"{path}: malformed TOML: nested too deeply") from None
    check_lists(data, str(path))
    return data


def _printable(key: object) -> str:
    """A key of a file for a one-line message: control characters escaped."""
    return one_line(key)


def check_lists(data: object, src: str) -> None:
    """Refuse (one line naming `src` and the key) a list anywhere in `data` longer than
    :attr:`.limits.Limits.max_list_entries`: before any validation looks at its entries.

    Parameters
    ----------
    data : object
        A parsed file (tables, lists, values).
    src : str
        The file, for the message.
    """
    limit = limits.current().max_list_entries
    stack: list[tuple[str, object]] = [("", data)]
    while stack:  # iterative: a deeply nested file cannot exhaust the stack here
        key, v = stack.pop()
        if isinstance(v, dict):
            stack += [(f"{key}.{_printable(k)}" if key else _printable(k), x) for k, x in v.items()]
        elif isinstance(v, list):
            if len(v) > limit:
                raise UsageError(f"{src}: {key or 'the file'} holds {len(v)} entries, over the limit of {limit} "
                                 "for a list in an input file")
            stack += [(f"{key}[{i}]", x) for i, x in enumerate(v)]
