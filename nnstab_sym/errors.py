"""Errors that the CLI reports as one line with exit status 2 (the lowest floor: every stage may raise them)."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad input from the user (a file, a field, a value)."""


class PlatformError(ValueError):
    """A platform declaration that cannot be used (one line, for the CLI)."""


class OutputError(OSError):
    """The output folder cannot be written (one line, for the CLI)."""


def one_line(text: object) -> str:
    """`text` for a one-line message: control characters (a newline in a path), bidirectional overrides and other
    unprintable characters escaped (``\\n``, ``\\u202e``).

    Parameters
    ----------
    text : object
        What to show (``str()`` of it).

    Returns
    -------
    str
        The text with every unprintable character written as its Python escape.
    """
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


USER_ERRORS: tuple[type[BaseException], ...] = (UsageError, PlatformError, OutputError)
