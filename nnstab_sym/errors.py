"""Errors that the CLI reports as one line with exit status 2."""

from __future__ import annotations

from .platforms import PlatformError
from .reports import OutputError


class UsageError(ValueError):
    """Bad input from the user (a file, a field, a value)."""


USER_ERRORS: tuple[type[BaseException], ...] = (UsageError, PlatformError, OutputError)
