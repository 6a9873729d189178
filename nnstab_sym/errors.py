"""Errors that the CLI reports as one line with exit status 2 (the lowest floor: every stage may raise them)."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad input from the user (a file, a field, a value)."""


class PlatformError(ValueError):
    """A platform declaration that cannot be used (one line, for the CLI)."""


class OutputError(OSError):
    """The output folder cannot be written (one line, for the CLI)."""


USER_ERRORS: tuple[type[BaseException], ...] = (UsageError, PlatformError, OutputError)
