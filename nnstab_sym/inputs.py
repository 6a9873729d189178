"""Reading users' files: TOML as data, one line for every way a file can be unreadable."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import UsageError


def read_toml(path: str | Path, what: str) -> dict:
    """A TOML file as a dict; a missing, unreadable, non-UTF-8 or malformed file is one line."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UsageError(f"{what} file not found: {path}") from None
    except IsADirectoryError:
        raise UsageError(f"{what} file {path} is a folder, not a file") from None
    except OSError as exc:
        raise UsageError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: malformed TOML: {exc}") from None
    except RecursionError:
        raise UsageError(f"{path}: malformed TOML: nested too deeply") from None
