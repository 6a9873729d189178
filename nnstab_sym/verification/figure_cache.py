"""Report figures kept in the derivation cache (:mod:`nnstab_sym.cache`), keyed by what they show and by what draws
them, so that a report written again needs no matplotlib (half a second to import, a quarter to draw a histogram).

A figure is its data and its code: :func:`png` keys the PNG bytes on the data (the caller's ``parts``: plain values),
on :func:`drawing_environment` (the versions of matplotlib, Pillow, NumPy and zlib, the text of every
``matplotlibrc`` matplotlib could read and its font lists) and, as every cache key does, on the package's own
source (the figure code and its style). The same key gives the same bytes a fresh drawing gives. A process that has
imported matplotlib already draws afresh, uncached: it may have changed ``rcParams``, which no key sees.
``nnstab --no-cache`` (or ``NNSTAB_NO_CACHE=1``) draws every figure.
"""

from __future__ import annotations

import hashlib
import os
import sys
import zlib
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

from .. import cache


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "absent"


def _rc_candidates() -> list[Path]:
    """Every file matplotlib may read its settings from besides its own defaults (``matplotlib_fname``'s search on
    any platform: the working directory, ``$MATPLOTLIBRC``, ``$MPLCONFIGDIR``, the XDG and home config folders)."""
    env = os.environ
    out = [Path("matplotlibrc")]
    if env.get("MATPLOTLIBRC"):
        out += [Path(env["MATPLOTLIBRC"]), Path(env["MATPLOTLIBRC"]) / "matplotlibrc"]
    if env.get("MPLCONFIGDIR"):
        out.append(Path(env["MPLCONFIGDIR"]) / "matplotlibrc")
    home = Path.home()
    out += [Path(env.get("XDG_CONFIG_HOME") or home / ".config") / "matplotlib" / "matplotlibrc",
            home / ".matplotlib" / "matplotlibrc"]
    return out


def _font_lists() -> list[Path]:
    """matplotlib's font lists (``fontlist-v*.json`` in its cache folder: ``$MPLCONFIGDIR``, else the XDG cache
    folder's ``matplotlib``), which decide the font a family name finds (they are rebuilt only when missing)."""
    env = os.environ
    home = Path.home()
    where = [Path(env["MPLCONFIGDIR"])] if env.get("MPLCONFIGDIR") else []
    where += [Path(env.get("XDG_CACHE_HOME") or home / ".cache") / "matplotlib", home / ".matplotlib"]
    out = []
    for folder in where:
        try:
            out += sorted(folder.glob("fontlist-v*.json"))
        except OSError:
            pass
    return out


def drawing_environment() -> tuple:
    """What besides the data and the package's code decides a figure's bytes: the versions of matplotlib (its
    renderer and bundled fonts), Pillow and zlib (the PNG encoder), NumPy and the platform, the path and text of
    each ``matplotlibrc`` that exists, and the SHA-256 of matplotlib's font lists.

    Returns
    -------
    tuple
        Plain values, for :func:`nnstab_sym.cache.content`.
    """
    rc = []
    for path in _rc_candidates():
        try:
            if path.is_file():
                rc.append((str(path.resolve()), path.read_text(errors="replace")))
        except OSError:
            rc.append((str(path), "unreadable"))
    fonts = []
    for path in _font_lists():
        try:
            fonts.append((str(path), hashlib.sha256(path.read_bytes()).hexdigest()))
        except OSError:
            fonts.append((str(path), "unreadable"))
    return (("matplotlib", _version("matplotlib")), ("pillow", _version("pillow")), ("numpy", _version("numpy")),
            ("zlib", zlib.ZLIB_RUNTIME_VERSION), ("platform", sys.platform), ("matplotlibrc", tuple(rc)),
            ("fontlists", tuple(fonts)))


def png(name: str, parts: Any, draw: Callable[[], bytes]) -> bytes:
    """The PNG bytes of figure `name` drawn by `draw()`, from the cache when the same figure was drawn before.

    Parameters
    ----------
    name : str
        The figure's file name (part of the key), e.g. ``"margins.png"``.
    parts : object
        Everything the figure shows, as plain values (tuples, lists, dicts, str, int, float): `draw` must depend on
        nothing else but the package's code and :func:`drawing_environment`.
    draw : callable
        Draws the figure and returns its PNG bytes.

    Returns
    -------
    bytes
        The PNG, the same bytes `draw()` returns.
    """
    if "matplotlib" in sys.modules or not cache.enabled():
        return draw()
    return cache.memo(f"figure:{name}", (parts, drawing_environment()), draw)
