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

:func:`parse` and :func:`load` read a design straight into a :class:`~.scenario.Design`, and every error names
the design's own key; :func:`to_dict` and :func:`dumps` write a Design back as a design file; :func:`json_schema`
is the format's JSON Schema. Which table a value belongs to is decided once, in :mod:`.design_keys`.
"""

from __future__ import annotations

import json
import math
import os
from functools import cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from ..errors import UsageError
from ..inputs import read_toml
from ..model.references import kind_names
from .closed_loop import PAPER_LAWS, SWITCHES
from .design_keys import (  # noqa: F401  (key_of, section_of and the parameter lists: read here by the docs)
    CONTROLLER_PARAMS,
    FIELD_KEYS,
    LAW_PARAMS,
    TASK_IN_REFERENCE,
    TASK_PARAMS,
    dotted,
    key_of,
    key_text,
    section_of,
)
from .scenario import PLATFORMS, Chosen, Design, RefValue, Text, all_params, field_info

#: the task kinds and the laws each one takes (the first is the default when it is the only one)
TASKS = {"point": PAPER_LAWS, "tracking": ("tracking",), "path": ("path",)}
#: [law] switch: the paper's switch of (23c) (default) or the smooth one (the Design's law smooth-blend)
SWITCHES_OF_G = ("paper", "smooth")

TOP = {"name", "description", "controllers", "platform", "task", "law", "controller", "plant", "initial", "sim",
       "chosen"}
TASK_KEYS = {"kind", "reference", *TASK_IN_REFERENCE, *TASK_PARAMS}
PLATFORM_KEYS = {"name", "file"}


def _fields_in(table: str) -> list[str]:
    """The Design fields a design file writes in ``[table]`` (``initial``: pose, velocity, x_r)."""
    return [k for k, key in FIELD_KEYS.items() if len(key) == 2 and key[0] == table and k not in ("law",
                                                                                                  "reference",
                                                                                                  "chosen")]


INITIAL_KEYS = set(_fields_in("initial"))
SIM_KEYS = set(_fields_in("sim"))
#: the controller's own keys (the rest of [controller] are its gains, and [controller.nominal])
CONTROLLER_KEYS = set(_fields_in("controller"))


@cache
def _known() -> frozenset[str]:
    """Every parameter name of a built-in platform's loop (a platform file's own are checked by the Design)."""
    return frozenset(p.name for p in all_params())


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


def _platform(data: dict, src: str) -> str:
    """The [platform] table (or its short form, a string) as the Design's platform: a built-in name or a file."""
    plat = data.get("platform", {})
    if isinstance(plat, str):  # the short form: platform = "omni" or platform = "robot.toml"
        plat = {"file": plat} if plat.endswith(".toml") else {"name": plat}
    elif not isinstance(plat, dict):
        raise _fail(src, f"platform must be a table (name = ... or file = ...) or a string, got {_short(plat)}")
    _unknown(plat, PLATFORM_KEYS, "platform", src)
    if "name" in plat and "file" in plat:
        raise _fail(src, "platform: give name (a built-in platform) or file (a platform file), not both")
    if "file" in plat:
        file = plat["file"]
        if not isinstance(file, str) or not file.endswith(".toml") or any(ord(c) < 32 or ord(c) == 127 for c in file):
            raise _fail(src, f"platform.file must name a .toml platform file (one line), got {_short(file)}")
        return plat["file"]
    name = plat.get("name", "diffdrive")
    if not isinstance(name, str) or name not in PLATFORMS:
        raise _fail(src, f"platform.name must be one of {', '.join(PLATFORMS)} (a platform file is "
                         f"platform.file), got {_short(name)}")
    return name


def _law(task_kind: str, law: dict, src: str) -> str:
    """The Design's law from [law] kind and switch (``smooth-blend``: the smooth law with the smooth switch)."""
    law_kind = law.pop("kind", TASKS[task_kind][0] if len(TASKS[task_kind]) == 1 else None)
    if law_kind is not None and not isinstance(law_kind, str):
        raise _fail(src, f"law.kind must be a string, got {_short(law_kind)}")
    if law_kind is None:
        raise _fail(src, f"law.kind is needed for task.kind = {task_kind!r}: one of {', '.join(TASKS[task_kind])}")
    if law_kind not in TASKS[task_kind]:
        raise _fail(src, f"law.kind must be one of {', '.join(TASKS[task_kind])} for task.kind = {task_kind!r}, "
                         f"got {_short(law_kind)}")
    switch = law.pop("switch", "paper")
    if not isinstance(switch, str) or switch not in SWITCHES_OF_G:
        raise _fail(src, f"law.switch must be one of {', '.join(SWITCHES_OF_G)}, got {_short(switch)}")
    if switch == "smooth":
        if law_kind != "smooth":
            raise _fail(src, f"law.switch = 'smooth' is for law.kind = 'smooth' (the switch of (23c)), "
                             f"got law.kind = {law_kind!r}")
        return "smooth-blend"
    if "switch_width" in law:
        raise _fail(src, "law.switch_width is for law.switch = 'smooth'")
    return law_kind


def _reference(kind: str, task: dict, src: str) -> dict | None:
    """The Design's reference table: [task.reference] with the task's transient, band and lambda0."""
    ref = task.get("reference")
    if kind == "point":
        for k in ("reference", *TASK_IN_REFERENCE, *TASK_PARAMS):
            if k in task:
                raise _fail(src, f"task.{k} is for task.kind = 'tracking' or 'path'")
        return None
    if ref is None:
        raise _fail(src, f"task.kind = {kind!r} needs a [task.reference] table (kind = {kind_names(' | ')})")
    if not isinstance(ref, dict):
        raise _fail(src, f"task.reference must be a table, got {_short(ref)}")
    odd = sorted((k for k in ref if not isinstance(k, str)), key=str)
    if odd:  # a key from Python
        raise _fail(src, f"unknown field task.reference.{key_text(odd[0])}")
    for k in TASK_IN_REFERENCE:
        if k in ref:
            raise _fail(src, f"unknown field task.reference.{k} ({k} belongs to [task])")
    if "lambda0" in task and kind != "path":
        raise _fail(src, "task.lambda0 is for task.kind = 'path' (where the virtual target starts)")
    for k in TASK_PARAMS:
        if k in task and kind != "path":
            raise _fail(src, f"task.{k} is for task.kind = 'path' (the commanded speed along the path)")
    return dict(ref) | {k: task[k] for k in TASK_IN_REFERENCE if k in task}


def _chosen(data: dict, src: str) -> str:
    """[chosen] notes (a table with one key, notes; or the notes as a string)."""
    chosen = data.get("chosen", "")
    if isinstance(chosen, dict):
        _unknown(chosen, {"notes"}, "chosen", src)
        return chosen.get("notes", "")
    return chosen  # a string; the Design checks the type


class _Params:
    """The closed-loop parameters of a design, gathered from the tables they are written in."""

    def __init__(self, src: str) -> None:
        self.src = src
        self.values: dict[str, Any] = {}
        #: parameters written outside their table whose names only a platform file can know: (name, key written)
        self.elsewhere: list[tuple[str, tuple[str, ...]]] = []

    def put(self, table: dict, where: tuple[str, ...]) -> None:
        """Each parameter of a table, checked to be in its own table (``key_of``)."""
        for k, v in table.items():
            written = (*where, k)
            if not isinstance(k, str):  # a key from Python: named as written, never as a list index
                raise _fail(self.src, f"unknown field {dotted(where)}.{key_text(k)}")
            if k in SWITCHES:
                raise _fail(self.src, f"unknown field {dotted(written)} (the switches c_* are set by controllers)")
            name = f"{k}_n" if where == ("controller", "nominal") else k
            if key_of(name) != written:
                if name in _known():
                    raise _fail(self.src, _misplaced(name, written))
                self.elsewhere.append((name, written))  # the platform says whether it knows the name at all
            self.values[name] = v


def _misplaced(name: str, written: tuple[str, ...]) -> str:
    home = key_of(name)
    return f"{dotted(written)} belongs in [{dotted(home[:-1])}] (as {dotted(home)})"


def parse(data: dict, src: str = "<design>") -> Design:
    """A design from the dict of a design file, validated.

    Parameters
    ----------
    data : dict
        The tables of a design file, as ``tomllib.load`` gives them.
    src : str, optional
        How messages name the input; also the folder a platform file is relative to.

    Returns
    -------
    Design
        The validated design.

    Raises
    ------
    UsageError
        One line naming the design's key (``plant.m must be positive, got -1.0``).
    """
    if not isinstance(data, dict):
        raise _fail(src, f"a design is a table, got {_short(data)}")
    extra = sorted((k for k in data if k not in TOP), key=str)
    older = " (the older flat scenario layout is no longer read: docs/file-formats.md gives its design tables)"
    if extra:
        old = {"params", "nn", "reference"} & set(extra)
        raise _fail(src, f"unknown field {key_text(extra[0])} (a design has the tables platform, task, law, "
                         f"controller, plant, initial, sim, chosen){older if old else ''}")
    if isinstance(data.get("law"), str):  # law = "smooth" before any table: the older layout's
        raise _fail(src, f"law must be a table ([law] kind = ...), got {_short(data['law'])}{older}")
    values: dict[str, Any] = {k: data[k] for k in ("name", "description", "controllers") if k in data}
    values["platform"] = _platform(data, src)
    task = _table(data, "task", src, required=True)
    _unknown(task, TASK_KEYS, "task", src)
    kind = task.get("kind")
    if not isinstance(kind, str) or kind not in TASKS:
        raise _fail(src, f"task.kind must be one of {', '.join(TASKS)}, got {_short(kind)}")
    law = dict(_table(data, "law", src))
    values["law"] = _law(kind, law, src)
    values["reference"] = _reference(kind, task, src)

    params = _Params(src)
    params.put(law, ("law",))
    params.put({k: task[k] for k in TASK_PARAMS if k in task}, ("task",))
    ctrl = dict(_table(data, "controller", src))
    nominal = ctrl.pop("nominal", {})
    if not isinstance(nominal, dict):
        raise _fail(src, f"controller.nominal must be a table, got {_short(nominal)}")
    values |= {k: ctrl.pop(k) for k in CONTROLLER_KEYS if k in ctrl}
    params.put(ctrl, ("controller",))
    params.put(nominal, ("controller", "nominal"))
    params.put(_table(data, "plant", src), ("plant",))

    initial = _table(data, "initial", src)
    _unknown(initial, INITIAL_KEYS, "initial", src)
    if "x_r" in initial and kind != "point":
        raise _fail(src, "initial.x_r is the state of (23b), for task.kind = 'point' only")
    if "pose" not in initial:
        raise _fail(src, "missing field initial.pose")
    sim = _table(data, "sim", src)
    _unknown(sim, SIM_KEYS, "sim", src)
    if "name" not in data:
        raise _fail(src, "missing field name")
    values |= dict(initial) | dict(sim)
    values.setdefault("description", "")
    values.setdefault("controllers", ["nn"])
    chosen = _chosen(data, src)
    if params.elsewhere:  # names only a platform may know, outside their table: known to it, or not at all?
        sc = Design(**values, params={k: v for k, v in params.values.items()
                                      if k not in dict(params.elsewhere)}, chosen=chosen, source=src)
        name, written = params.elsewhere[0]
        if name in {p.name for p in sc.spec()}:
            raise _fail(src, _misplaced(name, written))
        raise _fail(src, sc.unknown_field(dotted(written)))
    return Design(**values, params=params.values, chosen=chosen, source=src)


def load(path: str | Path) -> Design:
    """A design file, validated.

    Parameters
    ----------
    path : str or pathlib.Path
        The design file (TOML); a platform file it names is relative to it.

    Returns
    -------
    Design
        The validated design.

    Raises
    ------
    UsageError
        One line for a missing, unreadable or bad file.
    """
    return parse(read_toml(path, "design"), str(path))


# ------------------------------------------------------------------------------ the JSON Schema
_STRICT = ConfigDict(extra="forbid")


@cache
def file_model() -> type[BaseModel]:
    """The design file's tables as a pydantic model (the JSON Schema of the format; the reader is :func:`parse`):
    the Design's fields where :data:`FIELD_KEYS` puts them, and each closed-loop parameter in its table
    (:func:`key_of`); the tables of parameters admit a platform file's own names."""
    by_table: dict[tuple[str, ...], dict[str, Any]] = {}
    for p in all_params():
        try:
            key = key_of(p.name)
        except KeyError:
            continue
        typ = Annotated[float | None, Field(description=p.doc)]
        by_table.setdefault(key[:-1], {})[key[-1]] = (typ, None)

    def table(name: str, fields: dict, extra: bool = False, doc: str = "") -> tuple:
        model = create_model(f"Design_{name}", __config__=ConfigDict(extra="allow" if extra else "forbid"),
                             **fields)
        return (model, Field(default_factory=model, description=doc))

    reference = (dict[str, RefValue] | None, Field(None, description=f"the curve: kind = {kind_names(' | ')}"))
    task = {"kind": (Literal[tuple(TASKS)], Field(..., description="point, tracking or path")),
            "reference": reference, "transient": (float | None, None), "band": (float | None, None),
            "lambda0": (float | None, None), **by_table.get(("task",), {})}
    law = {"kind": (Literal[tuple(dict.fromkeys(x for laws in TASKS.values() for x in laws))] | None, None),
           "switch": (Literal[SWITCHES_OF_G], "paper"), **by_table.get(("law",), {})}
    nominal = table("nominal", by_table.get(("controller", "nominal"), {}), extra=True,
                    doc="the model the controller believes")
    controller = {**{k: field_info(k) for k in sorted(CONTROLLER_KEYS)}, **by_table.get(("controller",), {}),
                  "nominal": nominal}
    platform = (dict[Literal["name", "file"], Text] | Text, Field("diffdrive", description="name = a built-in "
                f"platform ({', '.join(PLATFORMS)}) or file = a platform file"))
    return create_model(
        "DesignFile", __config__=_STRICT, **{k: field_info(k) for k in ("name", "description", "controllers")},
        platform=platform, task=(create_model("Design_task", __config__=_STRICT, **task), Field(...)),
        law=table("law", law), controller=table("controller", controller),
        plant=table("plant", by_table.get(("plant",), {}), extra=True, doc="the true robot"),
        initial=(create_model("Design_initial", __config__=_STRICT,
                              **{k: field_info(k) for k in sorted(INITIAL_KEYS)}), Field(...)),
        sim=table("sim", {k: field_info(k) for k in sorted(SIM_KEYS)}),
        chosen=(Chosen | Text, Field(default_factory=Chosen)))


def json_schema() -> dict:
    """The JSON Schema of the design file format.

    Returns
    -------
    dict
        JSON Schema (draft 2020-12) of a design file's tables.
    """
    return file_model().model_json_schema()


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

