"""The ``NNSTAB_*`` environment variables, checked before any work (one line each, exit 2 from the CLI).

- ``NNSTAB_WORKERS``: a positive integer (1: no parallel child; :mod:`.beside`);
- ``NNSTAB_NO_CACHE``: empty, ``0``/``false``/``no``/``off`` (cache on) or ``1``/``true``/``yes``/``on`` (off;
  :mod:`.cache`);
- ``NNSTAB_CACHE_DIR``: a path on one line, not an existing file (:mod:`.cache`);
- ``NNSTAB_PERTURB_STARTS``: a number of magnitude below 1e-3 (a probe of the artifacts' robustness used by the
  tests: :func:`.verification.methods.perturbation`).

Any other variable whose name starts with ``NNSTAB_`` is a typo of one of these, most likely: it gives one
warning line naming the known ones.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from .beside import check_workers_env
from .cache import ENV_DIR, ENV_OFF
from .errors import UsageError, one_line

KNOWN = ("NNSTAB_WORKERS", ENV_OFF, ENV_DIR, "NNSTAB_PERTURB_STARTS")
_SWITCH = {"", "0", "false", "no", "off", "1", "true", "yes", "on"}
PERTURB_MAX = 1e-3  # a larger shift is not a perturbation: verification.methods ignores it


def check() -> list[str]:
    """Refuse (one :class:`~.errors.UsageError` line naming the variable and its value) an ``NNSTAB_*`` variable
    of the environment with a value its reader would misread or ignore.

    Returns
    -------
    list of str
        Warnings (one line each) for ``NNSTAB_*`` variables that nothing reads.
    """
    env = os.environ
    check_workers_env()
    raw = env.get(ENV_OFF)
    if raw is not None and raw.strip().lower() not in _SWITCH:
        raise UsageError(f"environment variable {ENV_OFF} must be 1, true, yes or on (no cache) or empty, 0, false, "
                         f"no or off (the cache in use), got {one_line(repr(raw))}")
    raw = env.get(ENV_DIR)
    if raw is not None and raw.strip():
        if not raw.strip().isprintable():
            raise UsageError(f"environment variable {ENV_DIR} must be a path on one line without control characters, "
                             f"got {one_line(repr(raw))}")
        where = Path(raw.strip()).expanduser()
        if where.exists() and not where.is_dir():
            raise UsageError(f"environment variable {ENV_DIR} names {one_line(where)}, which is not a folder")
    raw = env.get("NNSTAB_PERTURB_STARTS")
    if raw is not None and raw.strip():
        try:
            v = float(raw)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and abs(v) < PERTURB_MAX):
            raise UsageError(f"environment variable NNSTAB_PERTURB_STARTS must be a number of magnitude below "
                             f"{PERTURB_MAX:g} (a relative shift of the search's starts), got {one_line(repr(raw))}")
    unknown = sorted(k for k in env if k.startswith("NNSTAB_") and k not in KNOWN)
    return [f"environment variable {one_line(k)} is not read by nnstab (known: {', '.join(KNOWN)})"
            for k in unknown]
