"""The keys of a design file: which table each value of a :class:`~.scenario.Design` is written in.

Decided once, here, from names: a closed-loop parameter's table by its name (:func:`key_of`), a field of the
design by :data:`FIELD_KEYS`. The reader (:mod:`.design`) puts each value where these say, and the Design's own
checks name each key as these say, so a message names the key as the file writes it.
"""

from __future__ import annotations

import json
import re
from typing import Any

from .closed_loop import SWITCHES  # set by `controllers` (each controller a setting of them), not by a file

#: the kinematic law's parameters (the rest of [law] is `kind` and `switch`)
LAW_PARAMS = ("k1", "k2", "k3", "k5", "eps", "switch_width", "k_phi", "theta_a", "k_delta")
#: the NN controller's gains (besides n_hidden, input_scale, weights_seed, V_scale and [controller.nominal])
CONTROLLER_PARAMS = ("kappa", "K_z", "Z_M", "nn_F", "nn_G")
#: the task's parameters (path following: the commanded speed)
TASK_PARAMS = ("u_d",)

#: a Design field -> its key in a design file
FIELD_KEYS: dict[str, tuple[str, ...]] = {
    "name": ("name",), "description": ("description",), "controllers": ("controllers",),
    "platform": ("platform",), "law": ("law", "kind"), "reference": ("task", "reference"),
    "pose": ("initial", "pose"), "velocity": ("initial", "velocity"), "x_r": ("initial", "x_r"),
    "weights_seed": ("controller", "weights_seed"), "V_scale": ("controller", "V_scale"),
    "n_hidden": ("controller", "n_hidden"), "input_scale": ("controller", "input_scale"),
    "horizon": ("sim", "horizon"), "dt": ("sim", "dt"), "log_every": ("sim", "log_every"),
    "reference_check": ("sim", "reference_check"), "chosen": ("chosen", "notes"), "source": ("source",),
}
#: the task's own keys that a Design keeps in its reference table (the metrics' window, the path's start)
TASK_IN_REFERENCE = ("transient", "band", "lambda0")

_BARE = re.compile(r"[A-Za-z0-9_.+-]+")


def key_text(k: Any) -> str:
    """A key as written in TOML: bare when it can be, else quoted (so a message stays one line)."""
    k = str(k)
    return k if _BARE.fullmatch(k) else json.dumps(k)


def dotted(parts: tuple) -> str:
    """The parts of a key (strings, list indices) as written in a message: ``initial.pose[0]``, ``plant."a b"``."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{key_text(p)}" if out else key_text(p))
    return out


def key_of(name: str) -> tuple[str, ...]:
    """The design key of a closed-loop parameter, as its parts.

    Parameters
    ----------
    name : str
        The parameter's name in the closed loop (``k1``, ``k4_1``, ``m_n``, ``u_d``, ``m``).

    Returns
    -------
    tuple of str
        ``("law", "k1")``, ``("controller", "k4_1")``, ``("controller", "nominal", "m")`` (for ``m_n``),
        ``("task", "u_d")`` or ``("plant", "m")``.

    Raises
    ------
    KeyError
        For a controller switch ``c_*``, which no file sets.
    """
    if name in SWITCHES:
        raise KeyError(name)
    if name in LAW_PARAMS:
        return ("law", name)
    if name in TASK_PARAMS:
        return ("task", name)
    if name in CONTROLLER_PARAMS or re.fullmatch(r"k4_\d+", name):
        return ("controller", name)
    if name.endswith("_n") and len(name) > 2:
        return ("controller", "nominal", name[:-2])
    return ("plant", name)


def section_of(name: str) -> str:
    """The design key of a closed-loop parameter as written: ``law.k1``, ``controller.k4_1``,
    ``controller.nominal.m`` (for ``m_n``), ``task.u_d`` or ``plant.m``; a switch ``c_*`` has none (KeyError)."""
    return dotted(key_of(name))


def design_key(parts: tuple) -> tuple:
    """The design file's key of a Design value, from the value's path in the Design.

    Parameters
    ----------
    parts : tuple
        The field, then keys or indices inside it: ``("pose", 0)``, ``("params", "m_n")``, ``("reference", "a")``.

    Returns
    -------
    tuple
        ``("initial", "pose", 0)``, ``("controller", "nominal", "m")``, ``("task", "reference", "a")``; a path
        this module does not know is returned unchanged.
    """
    if not parts:
        return parts
    head, rest = parts[0], tuple(parts[1:])
    if head == "params" and rest and isinstance(rest[0], str):
        try:
            return key_of(rest[0]) + rest[1:]
        except KeyError:
            return parts
    if head == "reference" and rest and rest[0] in TASK_IN_REFERENCE:
        return ("task", *rest)
    if head in FIELD_KEYS:
        return FIELD_KEYS[head] + rest
    return parts
