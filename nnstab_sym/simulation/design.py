"""Design files (TOML): a design = platform + task + kinematic law + controller + plant, one table each.

The one file format of ``verify/designs/*.toml``, read as data (nothing in it is executed)::

    name = "tracking-figure-eight"
    description = "one paragraph for the report"
    controllers = ["nn", "pd", "oracle", "kinematic"]   # simulated on the same plant; the first is the main run

    [platform]        # name = "diffdrive" | "omni" | "tricycle", or file = "robot.toml" (relative to this file);
    name = "diffdrive" # short form: platform = "omni" or platform = "robot.toml" at the top

    [task]            # kind = "point" | "tracking" | "path"; transient (s), band (m) of the tracking metrics;
    kind = "tracking" # path: u_d (m/s), the commanded speed, and lambda0, where the virtual target starts
    transient = 10.0
    band = 0.05

    [task.reference]  # the curve (tracking: in time t; path: in the path parameter λ)
    kind = "lemniscate"
    a = 1.5
    period = 40.0

    [law]             # kind: point: "smooth" (21), (23) | "exponential" (70); tracking: "tracking"; path: "path"
    kind = "tracking" # (the default for tracking and path); its gains k1, k2, k3, k5, eps, k_phi, theta_a, k_delta
                      # switch = "smooth" (kind "smooth" only): g of (23c) blended over switch_width (C¹ ν_c)
    k1 = 10.0

    [controller]      # N_h, the NN's gains (F = nn_F·I, G = nn_G·I, κ, K4 = diag(k4_i), K_z, Z_M), V̂(0)
    n_hidden = 10
    weights_seed = 0
    V_scale = 0.1

    [controller.nominal]   # the model the controller believes (oracle and kinematic baselines, B̄⁻¹)
    m = 10.0

    [plant]           # the true robot: the platform's parameters, friction fv_i, fc_i, v_s, disturbance dist_i, dist_w
    m = 15.0

    [initial]         # pose (x, y, θ, then the platform's other coordinates), velocity ν, x_r of (23b)
    pose = [0.0, -0.3, 0.6]

    [sim]             # horizon (s), dt (s), log_every, reference_check
    horizon = 40.0

    [chosen]
    notes = "what was chosen that the paper does not give"

:func:`parse` maps a design onto the closed loop's flat parameter vector (:class:`~.scenario.Design`, validated
as before) and says every error in the design's own keys; :func:`to_dict` and :func:`dumps` write a Design back
as a design file. Which table a parameter belongs to is decided by its name (:func:`section_of`), once, here.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..model.references import kind_names
from .closed_loop import PAPER_LAWS, SWITCHES  # set by `controllers` (each controller a setting of them), not by a file
from .scenario import FIELDS, FORMATS, PLATFORMS, Design, dotted, key_text, parse_layout

TASKS = {"point": PAPER_LAWS, "tracking": ("tracking",), "path": ("path",)}
#: the kinematic law's parameters (the rest of [law] is `kind`)
LAW_PARAMS = ("k1", "k2", "k3", "k5", "eps", "switch_width", "k_phi", "theta_a", "k_delta")
#: [law] switch: the paper's switch of (23c) (default) or the smooth one (the scenario law smooth-blend)
SWITCHES_OF_G = ("paper", "smooth")
#: the NN controller's gains (besides n_hidden, weights_seed, V_scale and [controller.nominal])
CONTROLLER_PARAMS = ("kappa", "K_z", "Z_M", "nn_F", "nn_G")
TASK_PARAMS = ("u_d",)

TOP = {"name", "description", "controllers", "platform", "task", "law", "controller", "plant", "initial", "sim",
       "chosen"}
TASK_KEYS = {"kind", "reference", "transient", "band", "lambda0", *TASK_PARAMS}
PLATFORM_KEYS = {"name", "file"}
INITIAL_KEYS = {"pose", "velocity", "x_r"}
SIM_KEYS = {k for k, (sec, *_r) in FIELDS.items() if sec == "sim"}


def key_of(name: str) -> tuple[str, ...]:
    """The design key of a closed-loop parameter as its parts: ``("law", "k1")``, ``("controller", "k4_1")``,
    ``("controller", "nominal", "m")`` (for ``m_n``), ``("task", "u_d")`` or ``("plant", "m")``; a controller switch
    ``c_*`` has none (raises KeyError)."""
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
    """The design key of a closed-loop parameter: ``law.k1``, ``controller.k4_1``, ``controller.nominal.m`` (for
    ``m_n``), ``task.u_d`` or ``plant.m``; a controller switch ``c_*`` has none (raises KeyError)."""
    return dotted(key_of(name))


#: the design keys of the flat layout's keys that are not closed-loop parameters
_MOVED = {("nn", "n_hidden"): ("controller", "n_hidden"), ("nn", "input_scale"): ("controller", "input_scale"),
          ("initial", "weights_seed"): ("controller", "weights_seed"),
          ("initial", "V_scale"): ("controller", "V_scale"), ("law",): ("law", "kind"),
          ("reference",): ("task", "reference"), ("reference", "transient"): ("task", "transient"),
          ("reference", "band"): ("task", "band"), ("reference", "lambda0"): ("task", "lambda0")}


@dataclass(frozen=True)
class DesignKeys:
    """How a design names a key of the flat layout the closed loop validates (``Design(key_names=...)``): from
    the key's parts (``("params", "m")``, ``("nn", "n_hidden")``, ``("reference", "a")``) to the design's
    (``("plant", "m")``, ``("controller", "n_hidden")``, ``("task", "reference", "a")``), on the structured key,
    before any message is written.

    Attributes
    ----------
    params : dict of str to tuple of str
        Each parameter's design key as the design wrote it (a parameter only a platform file knows may sit in
        another table than :func:`key_of` says); the others are named by :func:`key_of`.
    """
    params: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def __call__(self, parts: tuple) -> tuple:
        """The design's key for the flat layout's ``parts`` (unchanged when the design has the same key)."""
        for n in (2, 1):
            if len(parts) >= n and parts[:n] in _MOVED:
                return _MOVED[parts[:n]] + parts[n:]
        if len(parts) >= 2 and parts[0] == "params" and isinstance(parts[1], str):
            if parts[1] in self.params:
                return self.params[parts[1]] + parts[2:]
            try:
                return key_of(parts[1]) + parts[2:]
            except KeyError:
                return parts
        if len(parts) >= 2 and parts[0] == "reference":
            return ("task", *parts)
        return parts


@cache
def _known() -> frozenset[str]:
    """Every parameter name of a built-in platform's loop (a platform file's own are checked by the scenario)."""
    from .scenario import all_params

    return frozenset(p.name for p in all_params())


def is_design(data: Any) -> bool:
    """True for a design file's table (a ``[task]``, or any of ``[platform]``, ``[law]``, ``[controller]``,
    ``[plant]`` as tables), False for the older flat scenario layout."""
    return isinstance(data, dict) and ("task" in data or any(isinstance(data.get(k), dict)
                                                             for k in ("platform", "law", "controller", "plant")))


def _fail(src: str, msg: str) -> UsageError:
    return UsageError(f"{src}: {msg}")


def _table(data: dict, key: str, src: str, required: bool = False) -> dict:
    if key not in data:
        if required:
            raise _fail(src, f"missing table [{key}]")
        return {}
    v = data[key]
    if not isinstance(v, dict):
        raise _fail(src, f"{key} must be a table, got {_short(v)}")
    return v


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _unknown(table: dict, known: set, where: str, src: str) -> None:
    extra = sorted((k for k in table if k not in known), key=str)
    if extra:
        raise _fail(src, f"unknown field {where}.{key_text(extra[0])}")


def to_flat(data: dict, src: str = "<design>") -> tuple[dict, DesignKeys, list[str]]:
    """A design's table as the flat scenario table, the design's names of the flat keys (:class:`DesignKeys`, for
    the messages), and the messages for parameters that are in the wrong table but whose names only the platform
    knows (said once the platform has checked them)."""
    if not isinstance(data, dict):
        raise _fail(src, f"a design is a table, got {_short(data)}")
    extra = sorted((k for k in data if k not in TOP), key=str)
    if extra:
        raise _fail(src, f"unknown field {key_text(extra[0])} (a design has the tables platform, task, law, "
                         "controller, plant, initial, sim, chosen)")
    flat: dict[str, Any] = {k: data[k] for k in ("name", "description", "controllers", "chosen") if k in data}
    keys = DesignKeys()

    plat = data.get("platform", {})
    if isinstance(plat, str):  # the short form: platform = "omni" or platform = "robot.toml"
        plat = {"file": plat} if plat.endswith(".toml") else {"name": plat}
    elif not isinstance(plat, dict):
        raise _fail(src, f"platform must be a table (name = ... or file = ...) or a string, got {_short(plat)}")
    _unknown(plat, PLATFORM_KEYS, "platform", src)
    if "name" in plat and "file" in plat:
        raise _fail(src, "platform: give name (a built-in platform) or file (a platform file), not both")
    if "file" in plat:
        flat["platform"] = plat["file"]
        if not isinstance(plat["file"], str) or not plat["file"].endswith(".toml"):
            raise _fail(src, f"platform.file must name a .toml platform file, got {_short(plat['file'])}")
    elif "name" in plat:
        flat["platform"] = plat["name"]
        if not isinstance(plat["name"], str) or plat["name"] not in PLATFORMS:
            raise _fail(src, f"platform.name must be one of {', '.join(PLATFORMS)} (a platform file is "
                             f"platform.file), got {_short(plat['name'])}")

    task = _table(data, "task", src, required=True)
    _unknown(task, TASK_KEYS, "task", src)
    kind = task.get("kind")
    if not isinstance(kind, str) or kind not in TASKS:
        raise _fail(src, f"task.kind must be one of {', '.join(TASKS)}, got {_short(kind)}")
    law = dict(_table(data, "law", src))
    law_kind = law.pop("kind", TASKS[kind][0] if len(TASKS[kind]) == 1 else None)
    if law_kind is not None and not isinstance(law_kind, str):
        raise _fail(src, f"law.kind must be a string, got {_short(law_kind)}")
    if law_kind is None:
        raise _fail(src, f"law.kind is needed for task.kind = {kind!r}: one of {', '.join(TASKS[kind])}")
    if law_kind not in TASKS[kind]:
        raise _fail(src, f"law.kind must be one of {', '.join(TASKS[kind])} for task.kind = {kind!r}, "
                         f"got {_short(law_kind)}")
    switch = law.pop("switch", "paper")
    if not isinstance(switch, str) or switch not in SWITCHES_OF_G:
        raise _fail(src, f"law.switch must be one of {', '.join(SWITCHES_OF_G)}, got {_short(switch)}")
    if switch == "smooth":
        if law_kind != "smooth":
            raise _fail(src, f"law.switch = 'smooth' is for law.kind = 'smooth' (the switch of (23c)), "
                             f"got law.kind = {law_kind!r}")
        law_kind = "smooth-blend"
    elif "switch_width" in law:
        raise _fail(src, "law.switch_width is for law.switch = 'smooth'")
    flat["law"] = law_kind

    params: dict[str, Any] = {}
    misplaced: list[str] = []

    def put(table: dict, where: str) -> None:
        """Each parameter of a table into the flat [params], checked to be in its own table."""
        for k, v in table.items():
            design_key = f"{where}.{key_text(k)}"
            if not isinstance(k, str):
                raise _fail(src, f"unknown field {design_key}")
            if k in SWITCHES:
                raise _fail(src, f"unknown field {design_key} (the switches c_* are set by controllers)")
            name = f"{k}_n" if where == "controller.nominal" else k
            home = section_of(name)
            if home != design_key:
                misplaced.append(f"{design_key} belongs in [{home.rsplit('.', 1)[0]}] (as {home})")
                if name in _known():  # else: the platform's check says first whether the name is known at all
                    raise _fail(src, misplaced[-1])
            params[name] = v
            keys.params[name] = (*where.split("."), k)

    put(law, "law")
    for k in TASK_PARAMS:
        if k in task and kind != "path":
            raise _fail(src, f"task.{k} is for task.kind = 'path' (the commanded speed along the path)")
        if k in task:
            params[k] = task[k]
    ctrl = dict(_table(data, "controller", src))
    nominal = ctrl.pop("nominal", {})
    if not isinstance(nominal, dict):
        raise _fail(src, f"controller.nominal must be a table, got {_short(nominal)}")
    nn = {k: ctrl.pop(k) for k in ("n_hidden", "input_scale") if k in ctrl}
    initial = dict(_table(data, "initial", src))
    _unknown(initial, INITIAL_KEYS, "initial", src)
    if "x_r" in initial and kind != "point":
        raise _fail(src, "initial.x_r is the state of (23b), for task.kind = 'point' only")
    for k in ("weights_seed", "V_scale"):
        if k in ctrl:
            initial[k] = ctrl.pop(k)
    put(ctrl, "controller")
    put(nominal, "controller.nominal")
    put(_table(data, "plant", src), "plant")
    flat["params"] = params
    if initial or "initial" in data:
        flat["initial"] = initial
    if nn:
        flat["nn"] = nn
    sim = _table(data, "sim", src)
    if "sim" in data:
        flat["sim"] = sim

    ref = task.get("reference")
    if kind == "point":
        for k in ("reference", "transient", "band", "lambda0", *TASK_PARAMS):
            if k in task:
                raise _fail(src, f"task.{k} is for task.kind = 'tracking' or 'path'")
    else:
        if ref is None:
            raise _fail(src, f"task.kind = {kind!r} needs a [task.reference] table (kind = "
                             f"{kind_names(' | ')})")
        if not isinstance(ref, dict):
            raise _fail(src, f"task.reference must be a table, got {_short(ref)}")
        for k in ("transient", "band", "lambda0"):
            if k in ref:
                raise _fail(src, f"unknown field task.reference.{k} ({k} belongs to [task])")
        if "lambda0" in task and kind != "path":
            raise _fail(src, "task.lambda0 is for task.kind = 'path' (where the virtual target starts)")
        flat["reference"] = dict(ref) | {k: task[k] for k in ("transient", "band", "lambda0") if k in task}
    return flat, keys, misplaced


def parse(data: dict, src: str = "<design>") -> Design:
    """A design from the dict of a design file, validated, as the closed loop's :class:`~.scenario.Design`
    (one-line :class:`UsageError` naming the design's key)."""
    flat, keys, misplaced = to_flat(data, src)
    sc = parse_layout(flat, src, names=keys)
    if misplaced:  # a platform file's parameter in the wrong table
        raise _fail(src, misplaced[0])
    return sc


# ------------------------------------------------------------------------------ writing a design
def to_dict(sc: Design, dest: str | Path | None = None) -> dict:
    """A scenario as the table of a design file that re-validates to the same scenario when written to ``dest``: a
    platform file is named relative to ``dest``'s folder, or by its absolute path when ``dest`` is None."""
    task = sc.law if sc.law in ("tracking", "path") else "point"
    out: dict[str, Any] = {"name": sc.name, "description": sc.description, "controllers": list(sc.controllers)}
    if sc.platform.endswith(".toml"):
        where = Path(sc.platform_ref).resolve()
        out["platform"] = {"file": (os.path.relpath(where, Path(dest).resolve().parent) if dest is not None
                                    else str(where))}
    else:
        out["platform"] = {"name": sc.platform}
    t: dict[str, Any] = {"kind": task}
    law = {"kind": "smooth", "switch": "smooth"} if sc.law == "smooth-blend" else {"kind": sc.law}
    tables: dict[str, dict] = {"law": law, "controller": {"n_hidden": sc.n_hidden,
                                                                      "weights_seed": sc.weights_seed,
                                                                      "V_scale": sc.V_scale,
                                                                      **({} if sc.input_scale is None else
                                                                         {"input_scale": list(sc.input_scale)})},
                               "plant": {}}
    nominal: dict[str, Any] = {}
    for name, v in sc.params.items():
        key = section_of(name).split(".")
        if key[0] == "task":
            t[key[1]] = v
        elif key[:2] == ["controller", "nominal"]:
            nominal[name[:-2]] = v
        else:
            tables[key[0]][name] = v
    if sc.reference is not None:
        ref = dict(sc.reference)
        for k in ("transient", "band", "lambda0"):
            if k in ref:
                t[k] = ref.pop(k)
        t["reference"] = ref
    out["task"] = t
    out |= tables
    if nominal:
        out["controller"]["nominal"] = nominal
    out["initial"] = {"pose": list(sc.pose), "velocity": list(sc.velocity)}
    if sc.law not in ("tracking", "path"):
        out["initial"]["x_r"] = sc.x_r  # the state of (23b): the point-stabilization laws only
    out["sim"] = {"horizon": sc.horizon, "dt": sc.dt, "log_every": sc.log_every,
                  "reference_check": sc.reference_check}
    out["chosen"] = {"notes": sc.chosen}
    return out


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"a design holds finite numbers only, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")  # TOML forbids a raw DEL
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a design file")


def dumps(data: dict, header: str = "") -> str:
    """A design's table (:func:`to_dict`) as TOML text: top-level keys, then one table per section (nested tables
    as ``[a.b]``), in the order given."""
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()]

    def emit(table: dict, path: str) -> None:
        plain = {k: v for k, v in table.items() if not isinstance(v, dict)}
        if path:
            lines.append("")
            lines.append(f"[{path}]")
        lines.extend(f"{key_text(k)} = {_value(v)}" for k, v in plain.items())
        for k, v in table.items():
            if isinstance(v, dict):
                emit(v, f"{path}.{key_text(k)}" if path else key_text(k))

    emit(data, "")
    return "\n".join(lines) + "\n"


FORMATS.append((is_design, parse))
