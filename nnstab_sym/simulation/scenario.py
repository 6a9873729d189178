"""The one design type, :class:`Design`: what to simulate, validated on construction with one-line errors.

Its fields are declared once (:data:`FIELDS`, pydantic v2): they validate a Design read from a design file
(:mod:`.design`, the file format), built or copied in Python (``Design(...)``, ``dataclasses.replace``), and
every message names the key as a design file writes it (:mod:`.design_keys`). Types are strict (a boolean is a
TOML boolean, an integer a TOML integer), values are range-checked, and the sizes of the run are checked against
:mod:`nnstab_sym.limits` before anything is built.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import sympy as sp
from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict, ValidationError, create_model

from .. import limits
from ..errors import PlatformError, UsageError
from ..inputs import read_toml  # noqa: F401  (re-exported: campaign and study read through it)
from ..model.platforms import BUILTIN, Platform
from ..model.references import from_spec, kind_names
from .closed_loop import (
    BLEND_PARAMS,
    LAW_RECORDS,
    MODES,
    PATH_PARAMS,
    SWITCHES,
    TASK_LAWS,
    StateShape,
    law_params,
    loop_shape,
    params_spec,
    platform_laws,
    platform_of,
    platform_params,
    tracking_law_of,
)
from .design_keys import design_key, dotted, key_of, key_text  # noqa: F401  (key_text: re-exported for the formats)

PLATFORMS = tuple(BUILTIN)  # the built-in platforms (each has a closed loop)


def platform_spec(name: str) -> list:
    """The closed-loop parameters on a platform: the paper's ``params_spec()`` on diffdrive, else
    :func:`~nnstab_sym.simulation.closed_loop.platform_params` of the built-in platform or of the platform file
    (a path ending in ``.toml``, read each time: a file edited since counts)."""
    if name.endswith(".toml"):
        return platform_params(platform_of(name))
    return _builtin_spec(name)


@cache
def _builtin_spec(name: str) -> list:
    plat = platform_of(name)
    return params_spec() if plat.paper_base else platform_params(plat)


def all_params() -> list:
    """Every parameter name any platform's loop has (first definition wins), for the ``[params]`` schema."""
    seen: dict = {}
    for name in PLATFORMS:
        for p in platform_spec(name):
            seen.setdefault(p.name, p)
    for p in (*PATH_PARAMS, *BLEND_PARAMS):
        seen.setdefault(p.name, p)
    return list(seen.values())

# ------------------------------------------------------------------------------ value types
Real = Annotated[float, Strict(), AllowInfNan(False)]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]

#: |x|, |y| of the pose and x_r (m), |θ| (rad): beyond, CVODES and the figures lose meaning
POSE_MAX = 1e3
VELOCITY_MAX = 1e2  # m/s, rad/s
V_SCALE_MAX = 10.0  # initial first-layer weights uniform in ±V_scale
PARAM_MAX = 1e6  # every closed-loop parameter
HORIZON_MAX = 1e6  # s (the step count is bounded separately)
DT_MIN = 1e-9  # s

Coord = Annotated[Real, Field(ge=-POSE_MAX, le=POSE_MAX)]
#: a list in a reference table (waypoints, their times): its entries are checked by the curve's parser
RefList = Annotated[list[Any], Field(max_length=10_000)]
RefValue = Real | Text | Bool | RefList
#: a name is printed in reports and messages: one line, no control characters
#: what a name may not hold: control characters (C0, DEL, C1) and the bidirectional controls (U+202A–U+202E,
#: U+2066–U+2069, U+200E, U+200F, U+061C) that make a name read differently from what it is
NAME_FORBIDDEN = "\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069"
NAME_PATTERN = f"^[^{NAME_FORBIDDEN}]*$"
Name = Annotated[Text, Field(min_length=1, max_length=200, pattern=NAME_PATTERN)]
Speed = Annotated[Real, Field(ge=-VELOCITY_MAX, le=VELOCITY_MAX)]
#: a platform file named in a scenario: a relative or absolute path ending in .toml, one line
PlatformFile = Annotated[Text, Field(min_length=6, max_length=500, pattern=r"^[^\x00-\x1f\x7f]*\.toml$")]

#: Design field -> (type, default, description); `...` = required; its key in a file: design_keys.FIELD_KEYS
FIELDS: dict[str, tuple[Any, Any, str]] = {
    "name": (Name, ..., "name of the run"),
    "platform": (Literal[tuple(PLATFORMS)] | PlatformFile, "diffdrive", "the robot: diffdrive (the paper's base, "
                 "Fig. 1), omni or tricycle (tracking only), or a platform file (TOML, path relative to the "
                 "design file) that states a tracking_law (tracking only)"),
    "description": (Text, "", "one paragraph for the report"),
    "law": (Literal[tuple(TASK_LAWS)], ..., "kinematic law: smooth (21), (23) or exponential (70) "
            "(point stabilization), smooth-blend (the smooth law with law.switch = 'smooth'), tracking (§5: (21) "
            "with the reference's ω_r, on [task.reference]), or path (following the curve of [task.reference] as a "
            "geometric path at task.u_d; Soetanto, Lapierre & Pascoal 2003; diffdrive)"),
    "reference": (dict[str, RefValue] | None, None, "the reference curve of a tracking or path task "
                  f"([task.reference]: kind = {kind_names(' | ')}, its fields), with [task]'s transient (s), band "
                  "(m) of the tracking metrics and, for a path, lambda0, where the virtual target starts (default "
                  "0; the curve's parameter t is then the path parameter λ)"),
    "controllers": (Annotated[list[Literal[tuple(MODES)]], Field(min_length=1, max_length=len(MODES))],
                    ["nn"], "controllers simulated on the same plant; the first is the main run"),
    "pose": (Annotated[tuple[Coord, ...], Field(min_length=3, max_length=6)], ...,
             "start pose (x, y, θ) in m, m, rad, then the platform's other coordinates (the tricycle's steering "
             "angle φ, rad)"),
    "velocity": (Annotated[tuple[Speed, ...], Field(min_length=2, max_length=3)] | None, None,
                 "start velocity ν: (v_L, ω) on diffdrive, (v_x, v_y, ω) on omni; default at rest"),
    "x_r": (Coord, 0.0, "start of x_r of (23b)"),
    "weights_seed": (Annotated[Int, Field(ge=0, lt=2**32)], 0, "seed of V̂(0)"),
    "V_scale": (Annotated[Real, Field(ge=0, le=V_SCALE_MAX)], 0.1, "V̂(0) uniform in ±V_scale"),
    "horizon": (Annotated[Real, Field(gt=0, le=HORIZON_MAX)], 30.0, "simulated time (s)"),
    "dt": (Annotated[Real, Field(gt=0)], 1e-3, "RK4 step (s)"),
    "log_every": (Annotated[Int, Field(ge=1)], 10, "log one row every this many steps"),
    "reference_check": (Bool, True, "compare RK4 with CVODES and with RK4 at dt/2"),
    "n_hidden": (Annotated[Int, Field(ge=1)], 10, "hidden neurons N_h"),
    "input_scale": (Annotated[tuple[Annotated[Real, Field(gt=0, le=PARAM_MAX)], ...],
                          Field(min_length=6, max_length=6)] | None, None,
                    "the NN's input scaling h (diffdrive): 6 numbers > 0, the net's input is x_s = x/h entrywise, "
                    "x = [ν, ν_c, ν̇_c] of (27), i.e. σ(Vᵀ[1; Dx]) with D = diag(1/h); default none (the paper's "
                    "unscaled input)"),
}
VECTORS = {"pose": "3 (x, y, θ; the tricycle: 4, with φ)", "velocity": "2 (diffdrive, tricycle) or 3 (omni)"}


_STRICT = ConfigDict(extra="forbid")


@cache
def params_model() -> type[BaseModel]:
    """The ``[params]`` table: one optional number per closed-loop parameter."""
    fields: dict[str, Any] = {}
    for p in all_params():
        bounds = {"gt": 0} if p.positive else ({"ge": 0} if p.name == "eps" else {"ge": -PARAM_MAX})
        fields[p.name] = (Annotated[Real | None, Field(le=PARAM_MAX, description=p.doc, **bounds)], None)
    # a platform file's own parameters are not known here: extra keys pass, and Design checks them
    return create_model("Params", __config__=ConfigDict(extra="allow"), **fields)


class Chosen(BaseModel):
    """The ``[chosen]`` table: notes on what the scenario chose that the paper does not give."""
    model_config = _STRICT
    notes: Text = Field("", description="what was chosen here that the paper does not give")


def field_info(name: str) -> tuple:
    """A Design field as a pydantic field definition ``(type, FieldInfo)``, for the models built on
    :data:`FIELDS` (this module's and the design file's, :mod:`.design`)."""
    typ, default, doc = FIELDS[name]
    return (typ, Field(default, description=doc))


@cache
def _fields_model() -> type[BaseModel]:
    return create_model("DesignFields", __config__=_STRICT, **{k: field_info(k) for k in FIELDS},
                        params=(params_model(), Field(default_factory=params_model())), chosen=(Text, ""),
                        source=(Text, ""))


# ------------------------------------------------------------------------------ errors
def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


_UNION_TAGS = {"Chosen", "str", "float"}  # pydantic names the member of a union in the location: not a key


#: how a format names a key from its parts (``("params", "m")`` -> ``("plant", "m")``), before any message is
#: written; None: as the parts are
KeyNames = Callable[[tuple], tuple]


def _where(loc: tuple, names: KeyNames | None = None) -> tuple:
    parts = [p for p in loc if p not in _UNION_TAGS and not (isinstance(p, str) and p.startswith("literal["))]
    return names(tuple(parts)) if names is not None else tuple(parts)


def _message(err: dict, names: KeyNames | None = None) -> str:
    """One pydantic error as one line, its key named by ``names`` (None: as pydantic's location has it)."""
    loc, typ, ctx, got = tuple(err["loc"]), err["type"], err.get("ctx") or {}, err.get("input")
    parts = _where(loc, names)
    key = dotted(parts)
    vec = next((v for v in VECTORS if v in parts[:2]), None)
    if vec and typ in ("missing", "too_long", "too_short", "tuple_type") and len(parts) <= 3:
        whole = dotted(parts[:parts.index(vec) + 1])
        return f"{whole} must be a list of {VECTORS[vec]} numbers, got {_short(got)}"
    if typ == "extra_forbidden":
        return f"unknown field {key}"
    if typ == "missing":
        return f"missing field {key}"
    if typ in ("model_type", "model_attributes_type", "dict_type"):
        return f"{key} must be a table, got {_short(got)}"
    if typ == "literal_error":
        if loc and loc[0] == "controllers":
            return f"unknown controller {_short(got)} (known: {', '.join(MODES)})"
        return f"{key} must be one of {ctx.get('expected', '')}, got {_short(got)}"
    if typ == "too_short" and ctx.get("min_length") == 1 and loc and loc[0] == "controllers":
        return "controllers must be a non-empty list"
    if typ == "finite_number":
        return f"{key} must be finite, got {_short(got)}"
    if typ in ("float_type", "float_parsing"):
        return f"{key} must be a number, got {_short(got)}"
    if typ in ("int_type", "int_parsing", "int_from_float"):
        return f"{key} must be an integer, got {_short(got)}"
    if typ in ("bool_type", "bool_parsing"):
        return f"{key} must be true or false (a TOML boolean), got {_short(got)}"
    if typ in ("string_type",):
        return f"{key} must be a string, got {_short(got)}"
    if typ in ("list_type", "tuple_type"):
        return f"{key} must be a list, got {_short(got)}"
    if typ == "greater_than":
        return (f"{key} must be positive, got {_short(got)}" if ctx.get("gt") == 0
                else f"{key} must be greater than {ctx.get('gt')}, got {_short(got)}")
    if typ == "greater_than_equal":
        ge = ctx.get("ge")
        return (f"{key} must be non-negative, got {_short(got)}" if ge == 0
                else f"{key} must be at least {ge}, got {_short(got)}")
    if typ == "less_than":  # a strict bound: "at most 2**32, got 2**32" would contradict itself
        return f"{key} must be less than {ctx.get('lt')}, got {_short(got)}"
    if typ == "less_than_equal":
        return f"{key} must be at most {ctx.get('le')}, got {_short(got)}"
    if typ == "string_pattern_mismatch":
        return f"{key} must be one line without control or bidirectional-override characters, got {_short(got)}"
    if typ in ("too_long", "too_short") and "actual_length" in ctx:
        bound = ("at most", ctx.get("max_length")) if typ == "too_long" else ("at least", ctx.get("min_length"))
        return f"{key} must hold {bound[0]} {bound[1]} entries, got {ctx['actual_length']}"
    if typ in ("too_long", "too_short", "string_too_long", "string_too_short"):
        return f"{key}: {err['msg'].lower()}"
    return f"{key}: {err['msg']}"


def _fail(src: str, msg: str) -> UsageError:
    return UsageError(f"{src}: {msg}")


def validation_error(src: str, exc: ValidationError, names: KeyNames | None = None) -> UsageError:
    """The first error of a pydantic validation as one line ``src: key ... , got value`` (its key named by
    ``names``, when given)."""
    errs = exc.errors(include_url=False)
    first = errs[0]
    # a value of a union (a reference's number, string, boolean or list) fails once per member, each error under
    # the member's tag: when it has the type of one member, that member's error says more than "must be a number"
    n = len(first["loc"])
    union = [e for e in errs if len(e["loc"]) == n and tuple(e["loc"][:-1]) == tuple(first["loc"][:-1])]
    if first["type"].endswith("_type") and len(union) > 1:
        fit = next((e for e in union if not e["type"].endswith("_type")), None)
        if fit is not None:
            first = {**fit, "loc": first["loc"]}  # named as the first: its member tag is not a key
    return _fail(src, _message(first, names))


# ------------------------------------------------------------------------------ the scenario
@dataclass
class Design:
    """One design (a scenario): validated on construction (and by ``dataclasses.replace``) exactly like a file.

    A design file's tables are read into these fields (``load_design``); lengths in m, angles in rad, times in s.

    Attributes
    ----------
    name : str
        The scenario's name (its report's title).
    description : str
        One paragraph for the report.
    law : str
        The kinematic law: ``smooth`` ((21), (23)), ``smooth-blend`` ((21) with g of (23c) blended over
        ‖e_p‖ ∈ [ε − w, ε]), ``exponential`` ((70) of §3.5), ``tracking`` (§5 on ``[task.reference]``) or ``path``
        (path following).
    controllers : list of str
        Controllers simulated on the same plant, names of the registry ``MODES``; the first is the main run.
    pose : tuple of float
        Start pose (x, y, θ) in m, m, rad, then the platform's other coordinates.
    velocity : tuple of float, optional
        Start velocity ν ((v_L, ω) on the paper's base, m/s and rad/s); None: at rest.
    x_r : float
        Start of x_r of (23b).
    weights_seed : int
        Seed of V̂(0).
    V_scale : float
        V̂(0) uniform in ±V_scale; Ŵ(0) = 0.
    horizon : float
        Simulated time (s).
    dt : float
        RK4 step (s).
    log_every : int
        Log one row every this many steps.
    reference_check : bool
        Compare RK4 with CVODES and with RK4 at dt/2 (the report's integration checks).
    n_hidden : int
        Hidden neurons N_h of (10a).
    input_scale : tuple of float, optional
        The NN's input scaling h (the paper's base): 6 numbers > 0, the net's input is x/h entrywise, x = [ν, ν_c, ν̇_c]
        of (27); None: the paper's unscaled input.
    reference : dict, optional
        The ``[task.reference]`` table (kind = circle, lemniscate, line, expression, waypoints, and its fields),
        with [task]'s transient, band and lambda0, of law ``tracking`` or ``path``.
    platform : str
        A built-in platform's name or a platform file's path (relative to the design file).
    params : dict of str to float
        Closed-loop parameters that differ from their defaults (gains, true plant, friction; SI units).
    chosen : str
        Notes on what the scenario chose that the paper does not give.
    source : str
        The file it was read from (messages name it); empty for a design made in Python.

    Every message names a value by its key in a design file (``plant.m``, ``initial.pose[0]``;
    ``design_keys.design_key``), whether the Design was read from a file or made in Python.
    """

    name: str
    description: str
    law: str
    controllers: list[str]
    pose: tuple[float, ...]
    velocity: tuple[float, ...] | None = None  # None: at rest
    x_r: float = 0.0
    weights_seed: int = 0
    V_scale: float = 0.1
    horizon: float = 30.0
    dt: float = 1e-3
    log_every: int = 10
    reference_check: bool = True
    n_hidden: int = 10
    input_scale: tuple[float, ...] | None = None  # the NN's input divided by these (None: the paper's input)
    reference: dict | None = None  # tracking, path: [task.reference] and the task's keys (the curve: self.curve)
    platform: str = "diffdrive"
    params: dict[str, float] = field(default_factory=dict)
    chosen: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "<design>"
        values = {k: getattr(self, k) for k in (*FIELDS, "params", "chosen", "source")}
        if isinstance(values["params"], dict):
            values["params"] = dict(values["params"])
        try:
            m = _fields_model().model_validate(values)
        except ValidationError as exc:
            raise validation_error(src, exc, names=design_key) from None
        for k in FIELDS:
            setattr(self, k, getattr(m, k))
        self.controllers = list(self.controllers)
        self.params = m.params.model_dump(exclude_unset=True)  # a platform file's own: checked in _set_platform
        self._set_platform(src)
        self._set_reference(src)
        if len(set(self.controllers)) != len(self.controllers):
            raise _fail(src, f"controllers lists one twice: {self.controllers}")
        if self.horizon < self.dt:
            raise _fail(src, f"sim.horizon {self.horizon} is shorter than one step dt = {self.dt}")
        if self.dt < DT_MIN:
            raise _fail(src, f"sim.dt must be at least {DT_MIN} s, got {self.dt}")
        self.check_sizes()

    @staticmethod
    def _key(*parts: Any) -> str:
        """A value's path in the Design (``"params", "m"``) as a design file names it (``plant.m``)."""
        return dotted(design_key(parts))

    def spec(self) -> list:
        """The closed-loop parameters of this scenario's platform.

        Returns
        -------
        list of Param
            ``params_spec()`` on the paper's base (with the path-following law's u_d, θ_a, k_δ for law = path), each
            with
            its name, default, unit and meaning.
        """
        return platform_spec(self.platform_ref) + law_params(self.law)

    @property
    def platform_ref(self) -> str:
        """The platform as the closed loop names it: the built-in name, or the platform file's resolved path."""
        return self._platform_ref

    def _set_platform(self, src: str) -> None:
        """Check the law, the velocity's length and the parameter names against the platform (a platform file
        is loaded here, relative to the scenario file, and must state a tracking law with B̄ square)."""
        self._platform_ref = self.platform
        if self.platform.endswith(".toml"):
            path = Path(self.platform)
            if not path.is_absolute() and self.source:
                path = Path(self.source).parent / path
            self._platform_ref = str(path)
        try:
            plat = platform_of(self._platform_ref)
        except (PlatformError, UsageError) as exc:
            raise _fail(src, f"platform {self.platform}: {exc}") from None
        n, n_q = len(plat.nu), len(plat.q)
        if self.platform.endswith(".toml"):
            names = [q.name for q in platform_params(plat)]
            clash = sorted({k for k in names if names.count(k) > 1})
            if clash:
                raise _fail(src, f"platform {self.platform}: its parameter {clash[0]} (or its nominal copy <name>_n) "
                                 "has the name of a parameter of the NN loop; rename it")
            for k in (str(s) for s in plat.params):  # its own parameters are written in [plant]
                home = key_of(k) if k not in SWITCHES else ("controllers",)
                if home != ("plant", k):
                    raise _fail(src, f"platform {self.platform}: its parameter {k} has the name of the design's "
                                     f"{dotted(home)}, so a design could not write it in [plant]; rename it")
            if tracking_law_of(self._platform_ref, plat) is None:
                raise _fail(src, f"platform {self.platform} states no tracking_law (the NN loop needs ν_c)")
            if len(plat.tau) != n:
                raise _fail(src, f"platform {self.platform}: {len(plat.tau)} inputs for {n} reduced velocities: the "
                                 "NN computed torque needs B̄ square (structural claim Bbar-invertible)")
        self._platform_decl = plat
        if self.law not in platform_laws(plat):
            raise _fail(src, f"platform {self.platform} has only the tracking law ({self._key('law')} = 'tracking'), "
                             f"got {self.law!r}")
        self.lambda0 = 0.0
        if self.x_r != 0.0 and "x_r" not in {st.name for st in LAW_RECORDS[self.law].states}:
            raise _fail(src, f"{self._key('x_r')} is the state of (23b), for the point-stabilization laws only "
                             f"({self._key('law')} {self.law} has none), got {self.x_r:g}")
        if len(self.pose) != n_q:
            raise _fail(src, f"initial.pose must be a list of {n_q} numbers on {self.platform} (its coordinates), "
                             f"got {list(self.pose)}")
        for i, q in enumerate(plat.q):  # the model holds only in the platform's declared ranges: start there
            if q in plat.ranges and not plat.ranges[q][0] <= self.pose[i] <= plat.ranges[q][1]:
                lo, hi = plat.ranges[q]
                raise _fail(src, f"initial.pose[{i}] = {self.pose[i]:g} ({q}) is outside the declared range "
                                 f"ranges.{q} = [{lo:g}, {hi:g}] of platform {self.platform}, where its model holds")
        if self.velocity is None:
            self.velocity = (0.0,) * n
        if self.input_scale is not None:
            if not plat.paper_base:
                raise _fail(src, f"{self._key('input_scale')} is for the paper's base (platform diffdrive), not "
                                 f"{self.platform}")
            self.input_scale = tuple(float(h) for h in self.input_scale)
        if len(self.velocity) != n:
            raise _fail(src, f"initial.velocity must be a list of {n} numbers on {self.platform}, "
                             f"got {list(self.velocity)}")
        spec = {p.name: p for p in self.spec()}
        switch = sorted(set(self.params) & set(SWITCHES), key=str)
        if switch:
            raise _fail(src, f"{switch[0]} is not a parameter of a design (the switches c_* are set by controllers)")
        unread = [k for k in LAW_RECORDS[self.law].unread if k in self.params] if plat.paper_base else []
        if unread:
            raise _fail(src, f"{self._key('params', unread[0])} is not read by {self._key('law')} {self.law} "
                             "(it would change nothing)")
        extra = sorted(set(self.params) - set(spec), key=str)
        if extra:
            raise _fail(src, self.unknown_field(self._key('params', extra[0])))
        for k, v in self.params.items():  # the bounds of this platform's own Param (a file's `positive` too)
            bad = isinstance(v, bool) or not isinstance(v, int | float)
            if not bad and isinstance(v, int) and abs(v) > PARAM_MAX:
                bad = True  # an integer too large for a float
            if bad or not math.isfinite(v) or abs(v) > PARAM_MAX or (spec[k].positive and not v > 0):
                raise _fail(src, f"{self._key('params', k)} must be a finite number"
                                 f"{' > 0' if spec[k].positive else ''} "
                                 f"within ±{PARAM_MAX:g}, got {_short(v)}")
        self.params = {k: float(v) for k, v in self.params.items()}
        if self.law == "smooth-blend":
            v = self.param_values()
            if not 0 < v["switch_width"] < v["eps"]:
                raise _fail(src, f"{self._key('params', 'switch_width')} must be in (0, eps) = (0, {v['eps']:g}) for "
                                 "the smooth switch "
                                 f"(g blends over ‖e_p‖ ∈ [ε − w, ε]), got {v['switch_width']:g}")

    def unknown_field(self, key: str) -> str:
        """The message for a parameter this design's platform and law do not have, written at ``key``.

        Parameters
        ----------
        key : str
            The key as written (``plant.k7``).

        Returns
        -------
        str
            ``unknown field plant.k7 for platform diffdrive and law.kind smooth`` (the law named on the paper's
            base, whose parameters depend on it).
        """
        return (f"unknown field {key} for platform {self.platform}"
                + (f" and {self._key('law')} {self.law}" if self._platform_decl.paper_base else ""))

    def _set_reference(self, src: str) -> None:
        """Validate the reference table against the law; keep the curve (:attr:`curve`)."""
        self.curve = None
        if self.law not in ("tracking", "path"):
            if self.reference is not None:
                raise _fail(src, f"{self._key('reference')} is for {self._key('law')} = 'tracking' or 'path' (this "
                                 f"design's is {self.law!r})")
            return
        if self.reference is None:
            raise _fail(src, f"{self._key('law')} = {self.law!r} needs a [task.reference] table (kind = "
                             f"{kind_names(' | ')})")
        spec = dict(self.reference)
        if "lambda0" in spec and self.law != "path":
            raise _fail(src, f"{self._key('reference', 'lambda0')} is for {self._key('law')} = 'path' (where the "
                             "virtual target starts)")
        for key in ("transient", "band", "lambda0"):
            v = spec.get(key, 0.0)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise _fail(src, f"{self._key('reference', key)} must be a number, got {_short(v)}")
        self.transient = float(spec.pop("transient", 10.0))
        self.band = float(spec.pop("band", 0.05))
        self.lambda0 = float(spec.pop("lambda0", 0.0))
        if not abs(self.lambda0) <= POSE_MAX:
            raise _fail(src, f"{self._key('reference', 'lambda0')} must lie within ±{POSE_MAX:g}, got {self.lambda0}")
        if not (0 <= self.transient < self.horizon) or not self.band > 0:
            raise _fail(src, f"{self._key('reference', 'transient')} must be in [0, sim.horizon) and "
                             f"{self._key('reference', 'band')} > 0, got "
                             f"{self.transient}, {self.band}")
        self.curve = from_spec(spec, f"{src}: {self._key('reference')}")
        with np.errstate(all="ignore"), warnings.catch_warnings():  # a value not finite is a problem, said once
            warnings.simplefilter("ignore", RuntimeWarning)
            problems = self._curve_problems()
        if problems:
            raise _fail(src, problems[0])

    def _curve_problems(self) -> list[str]:
        """What makes the curve unusable over this design's run (a path: on both sides of λ0)."""
        if self.law == "path":  # λ may run either way: checked on both sides here, and along each run (report)
            problems = self.curve.check(20 * self.horizon, start=self.lambda0 - 10 * self.horizon, n=80001)
            problems = [re.sub(r" at t = (\S+) s", r" at λ = \1", m.replace("v_r", "|p'(λ)|")) for m in problems]
            theta_a = self.param_values()["theta_a"]
            if not theta_a < math.pi / 2:
                problems.append(f"{self._key('params', 'theta_a')} = {theta_a:g} must be below π/2 (the approach "
                                "angle δ of the path-following law)")
        else:
            problems = self.curve.check(self.horizon)
        return problems

    def param_values(self) -> dict[str, float]:
        """Every closed-loop parameter's value: the scenario's ``[params]`` over the defaults.

        Returns
        -------
        dict of str to float
            Parameter name -> value (SI units).
        """
        values = {p.name: p.default for p in self.spec()}
        values.update(self.params)
        return values

    @property
    def n_steps(self) -> int:
        """RK4 steps of one run: horizon / dt."""
        return int(round(self.horizon / self.dt))

    @property
    def n_state(self) -> int:
        """Closed-loop state size: pose, ν (n), the law's states (x_r on the paper's base), Ŵ ((N_h + 1)·n), V̂
        ((1 + 3n)·N_h)."""
        return self.shape.n_state

    @property
    def platform_decl(self) -> Platform:
        """The platform's declaration (the built-in's, or the platform file's as read when the scenario was
        checked)."""
        return self._platform_decl

    @property
    def shape(self) -> StateShape:
        """The closed loop's state layout (names, law states, sizes), from the platform's declaration and the law:
        nothing is built (``closed_loop.loop_shape``)."""
        return loop_shape(self._platform_decl, self.law, self.n_hidden)

    def memory_bytes(self) -> int:
        """Estimated peak memory of ``nnstab simulate`` on this scenario (see ``nnstab_sym.limits``).

        Returns
        -------
        int
            Bytes.
        """
        return limits.simulation_bytes(self.n_state, self.n_rows, self.log_every, len(self.controllers),
                                       self.reference_check)

    @property
    def n_rows(self) -> int:
        """Logged rows of one run (the initial state included), as ``nnstab_sym.simulation.integrate.simulate`` logs
        them.
        """
        return max(1, self.n_steps // self.log_every) + 1

    def check_sizes(self) -> None:
        """Refuse a run over the limits in force (``nnstab_sym.limits.current``), before anything is built.

        Raises
        ------
        UsageError
            One line: N_h or the number of RK4 steps over its limit, ``log_every`` beyond the run, or the estimated
            memory over ``--max-memory``.
        """
        lim, src = limits.current(), self.source or "<design>"
        if not lim.long:
            if self.n_hidden > lim.max_n_hidden:
                raise _fail(src, f"{self._key('n_hidden')} = {self.n_hidden} is over the limit of "
                                 f"{lim.max_n_hidden} "
                                 "(--allow-long lifts it)")
            if self.n_steps > lim.max_steps:
                raise _fail(src, f"sim.horizon / sim.dt = {self.n_steps:.3g} RK4 steps is over the limit of "
                                 f"{lim.max_steps:.3g} per controller (--allow-long lifts it)")
        if self.log_every > max(1, self.n_steps):
            raise _fail(src, f"sim.log_every = {self.log_every} is more than the run's {self.n_steps} steps "
                             "(nothing would be logged but the start)")
        need = self.memory_bytes()
        if need > lim.max_memory_gib * limits.GIB:
            raise _fail(src, f"the run needs about {limits.gib(need)} of memory ({self.n_steps:.3g} steps, "
                             f"{self.n_rows:.3g} logged rows of {self.n_state} states), over the limit of "
                             f"{lim.max_memory_gib:g} GiB (raise sim.log_every, or --max-memory GIB)")

    def warnings(self) -> list[str]:
        """Gains that break the proof's conditions are allowed, but said.

        Returns
        -------
        list of str
            One line per condition of (54)'s quadratic part being negative definite that the gains k1, k2, k3, k5
            violate
            (empty for the tracking and path laws).
        """
        from ..model.lyapunov import negative_definite_conditions

        if self.law in ("tracking", "path"):
            return []
        v = self.param_values()
        out = []
        subs = {sp.Symbol(k, positive=True): v[k] for k in ("k1", "k2", "k3", "k5")}
        for c in negative_definite_conditions():
            if not float(c.subs(subs)) > 0:
                out.append(f"scenario {self.name}: gains violate the condition {sp.sstr(c)} > 0 of (54)")
        return out


def __getattr__(name: str) -> Any:
    """``Scenario``, the old name of :class:`Design`: still given, with a DeprecationWarning."""
    if name == "Scenario":
        warnings.warn("scenario.Scenario is deprecated: use nnstab_sym.simulation.scenario.Design (the same class)",
                      DeprecationWarning, stacklevel=2)
        return Design
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
