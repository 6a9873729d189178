"""Reference trajectories for the tracking task (§5: "tracking a reference trajectory ... redefining ν_c").

A reference is a planar curve (x_r(t), y_r(t)) given analytically in t. A file's ``[reference]`` table names its
*kind*, one of :data:`KINDS` (one :class:`CurveKind` subclass each, added by :func:`register`): ``circle``,
``lemniscate``, ``line``, ``expression`` (the user's own expressions, parsed without executing code,
:mod:`nnstab_sym.model.expressions`) or ``waypoints`` (a quintic spline, :func:`spline`, a Piecewise of polynomials
in t); :func:`from_spec` builds it. The reference cart (17) that follows it has

    θ_r = atan2(ẏ_r, ẋ_r),   v_r = √(ẋ_r² + ẏ_r²),   ω_r = (ẋ_r ÿ_r − ẏ_r ẍ_r) / v_r²,

all derived here symbolically, with their time derivatives (the computed torque needs ν̇_c, so the
reference must be three times differentiable with v_r bounded away from 0 — Assumption 2 asks for a
bounded reference; :func:`check` samples one period or horizon and says where it fails).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np
import sympy as sp

from ..errors import UsageError
from . import function_table
from .expressions import parse
from .symbols import t

#: the ``waypoints`` spline: its degree (quintic: C⁴, so ω̇_r, which needs the third derivative, is continuous,
#: and so is ω̈_r of laws that use v̇_r, ω̇_r), and the bounds on its points (each point is one polynomial piece
#: per coordinate and derivative in the lowered loop, all evaluated at every step)
SPLINE_DEGREE = 5
WAYPOINTS_MIN, WAYPOINTS_MAX = 3, 200
#: ``speed`` re-timing: the largest relative deviation |v_r/speed − 1| of the re-timed spline (measured on
#: :data:`SPEED_SAMPLES` points of its whole span; a file's ``speed`` promises 1 %)
SPEED_TOLERANCE = 0.008
SPEED_SAMPLES = 20_001


@dataclass(frozen=True)
class Reference:
    """A reference curve x_r(t), y_r(t) (m, t in s) and its name."""

    name: str
    x: sp.Expr
    y: sp.Expr
    #: where x, y are defined, (t_start, t_end) in s; None: every t (an open ``waypoints`` spline ends)
    span: tuple[float, float] | None = None
    #: the derivatives ((x', y'), (x'', y''), ...) written out, when sp.diff of x, y would be slow (a spline's
    #: long Piecewise): the rates below are then derived on generic X(t), Y(t) and these substituted
    derivatives: tuple[tuple[sp.Expr, sp.Expr], ...] = field(default=(), compare=False, repr=False)

    def _given(self, name: str) -> sp.Expr:
        """The property ``name`` derived on generic X(t), Y(t), with :attr:`derivatives` put in."""
        X, Y = _GENERIC.x, _GENERIC.y
        at = {X: self.x, Y: self.y}
        for k, (dx, dy) in enumerate(self.derivatives, 1):
            at |= {sp.Derivative(X, (t, k)): dx, sp.Derivative(Y, (t, k)): dy}
        expr = getattr(_GENERIC, name)
        if any(isinstance(d, sp.Derivative) and d not in at for d in expr.atoms(sp.Derivative)):
            raise ValueError(f"reference {self.name}: {name} needs more derivatives than the {len(self.derivatives)} "
                             "given")
        return expr.xreplace(at)

    @cached_property
    def xd(self) -> tuple[sp.Expr, sp.Expr]:
        """(ẋ_r, ẏ_r)."""
        if self.derivatives:
            return self.derivatives[0]
        return sp.diff(self.x, t), sp.diff(self.y, t)

    @cached_property
    def xdd(self) -> tuple[sp.Expr, sp.Expr]:
        """(ẍ_r, ÿ_r)."""
        if self.derivatives:
            return self.derivatives[1]
        return sp.diff(self.x, t, 2), sp.diff(self.y, t, 2)

    @cached_property
    def theta(self) -> sp.Expr:
        """θ_r = atan2(ẏ_r, ẋ_r) (17)."""
        return sp.atan2(self.xd[1], self.xd[0])

    @cached_property
    def v(self) -> sp.Expr:
        """v_r = √(ẋ_r² + ẏ_r²) (17), m/s."""
        return sp.sqrt(self.xd[0] ** 2 + self.xd[1] ** 2)

    @cached_property
    def omega(self) -> sp.Expr:
        """ω_r = (ẋ_r ÿ_r − ẏ_r ẍ_r)/v_r² (17), rad/s."""
        (a, b), (c, d) = self.xd, self.xdd
        return (a * d - b * c) / (a**2 + b**2)

    @cached_property
    def v_dot(self) -> sp.Expr:
        """v̇_r = (ẋ_r ẍ_r + ẏ_r ÿ_r)/v_r, m/s²."""
        (a, b), (c, d) = self.xd, self.xdd
        return (a * c + b * d) / self.v

    @cached_property
    def omega_dot(self) -> sp.Expr:
        """ω̇_r, rad/s²."""
        if self.derivatives:
            return self._given("omega_dot")
        return sp.diff(self.omega, t)

    @cached_property
    def v_ddot(self) -> sp.Expr:
        """v̈_r, m/s³ (for laws whose ν_c uses v̇_r)."""
        if self.derivatives:
            return self._given("v_ddot")
        return sp.diff(self.v_dot, t)

    @cached_property
    def omega_ddot(self) -> sp.Expr:
        """ω̈_r, rad/s³ (for laws whose ν_c uses ω̇_r)."""
        if self.derivatives:
            return self._given("omega_ddot")
        return sp.diff(self.omega_dot, t)

    def numeric(self) -> dict[str, object]:
        """NumPy functions of t for x, y, θ, v, ω, v̇, ω̇ (for checks and figures; lambdified once per curve)."""
        return dict(self._numeric)

    @cached_property
    def _numeric(self) -> dict[str, object]:
        names = ("x", "y", "theta", "v", "omega", "v_dot", "omega_dot")
        if self.derivatives:
            return self._numeric_given(names)
        exprs = {k: getattr(self, k) for k in names}
        return {k: np.vectorize(sp.lambdify(t, e, "numpy"), otypes=[float]) for k, e in exprs.items()}

    def _numeric_given(self, names: tuple[str, ...]) -> dict[str, object]:
        """Array functions of t from the derivatives written out: each derivative lambdified once on arrays, the
        formulas of _GENERIC on them (lambdifying ω̇_r of a long Piecewise whole would take seconds, and
        np.vectorize calls it point by point)."""
        X, Y = _GENERIC.x, _GENERIC.y
        rows = [(X, Y, self.x, self.y)] + [(sp.Derivative(X, (t, k)), sp.Derivative(Y, (t, k)), dx, dy)
                                           for k, (dx, dy) in enumerate(self.derivatives, 1)]
        syms, parts, at = [], [], {}
        for k, (gx, gy, ex, ey) in enumerate(rows):
            for c, g, e in (("x", gx, ex), ("y", gy, ey)):
                s = sp.Symbol(f"_{c}{k}", real=True)
                syms.append(s)
                parts.append(e)
                at[g] = s
        each = sp.lambdify(t, parts, "numpy", cse=True)  # a closed curve's phase once, not in every piece

        def values(ts: np.ndarray) -> list[np.ndarray]:
            return [np.broadcast_to(np.asarray(v, dtype=float), ts.shape) for v in each(ts)]

        def make(formula):
            g = sp.lambdify(syms, formula, "numpy")

            def fn(ts):
                ts = np.asarray(ts, dtype=float)
                flat = np.atleast_1d(ts).ravel()
                out = np.broadcast_to(np.asarray(g(*values(flat)), dtype=float), flat.shape)
                return out.reshape(ts.shape).copy()
            return fn

        return {k: make(getattr(_GENERIC, k).xreplace(at)) for k in names}

    def check(self, horizon: float, v_min: float = 1e-3, n: int = 4001, start: float = 0.0) -> list[str]:
        """Problems with the reference on [start, start + horizon] (sampled at n points): where v_r comes near 0
        (θ_r, ω_r undefined there) or a value is not finite. Empty when it is usable."""
        if self.span is not None:
            a, b = self.span
            if start < a or start + horizon > b:
                if start == 0.0:
                    return [f"reference {self.name}: defined on [{a:g}, {b:g}] s (the waypoints' times), the "
                            f"horizon is {horizon:g} s"]
                return [f"reference {self.name}: defined on t in [{a:g}, {b:g}] only (an open spline ends at its "
                        f"first and last waypoints), needed on [{start:g}, {start + horizon:g}] (closed = true "
                        f"repeats the curve)"]
        ts = np.linspace(start, start + horizon, n)
        f = self.numeric()
        out = []
        vals = {k: fn(ts) for k, fn in f.items()}
        for k, arr in vals.items():
            if not np.isfinite(arr).all():
                i = int(np.argmax(~np.isfinite(arr)))
                out.append(f"reference {self.name}: {k}_r is not finite at t = {ts[i]:.4g} s")
        v = vals["v"]
        if np.isfinite(v).all() and v.min() < v_min:
            i = int(np.argmin(v))
            out.append(f"reference {self.name}: v_r = {v[i]:.3g} m/s at t = {ts[i]:.4g} s comes near 0 "
                       f"(θ_r and ω_r are undefined where the reference stops)")
        return out

    def bounds(self, horizon: float, n: int = 4001) -> dict[str, float]:
        """Sampled sup |·| over [0, horizon] of v_r, ω_r, v̇_r, ω̇_r (the bounds Assumption 2 asks for)."""
        ts = np.linspace(0.0, horizon, n)
        f = self.numeric()
        return {k: float(np.abs(f[k](ts)).max()) for k in ("v", "omega", "v_dot", "omega_dot")}


#: the reference on generic X(t), Y(t): its formulas, into which a spline's written-out derivatives are put
_GENERIC = Reference("generic", sp.Function("X_r")(t), sp.Function("Y_r")(t))


@dataclass(frozen=True)
class Key:
    """One key of a curve kind's table: what it is (:attr:`doc`, shown in messages and the docs table), its unit, its
    default (None: none), whether a number must be positive, whether the key is required."""

    doc: str
    unit: str = ""
    default: object = None
    positive: bool = False
    required: bool = False


class CurveKind:
    """A kind of reference curve, ``kind = "<name>"`` in a ``[reference]`` (``[task.reference]``) table.

    A new kind is one subclass: set :attr:`name`, :attr:`doc` and :attr:`keys`, write :meth:`build`, and decorate
    the class with :func:`register`. :func:`from_spec` then dispatches to it (after refusing a key not in
    :attr:`keys` and a missing required one, in one line), the messages that list the kinds read :data:`KINDS`,
    and so does the docs table of kinds (``docs/hooks.py``).
    """

    #: the value of ``kind``
    name: ClassVar[str]
    #: the curve, in words (the docs table)
    doc: ClassVar[str]
    #: the keys of the table besides ``kind``, in the order the docs list them
    keys: ClassVar[Mapping[str, Key]] = {}

    def number(self, spec: Mapping, key: str, where: str) -> float:
        """The number ``spec[key]`` (the key's default when absent), checked finite, and positive when the key
        says so (one-line :class:`UsageError`)."""
        k = self.keys[key]
        v = spec.get(key, k.default)
        if not _finite(v):
            raise UsageError(f"{where}.{key} must be a finite number, got {v!r}")
        if k.positive and not v > 0:
            raise UsageError(f"{where}.{key} must be positive, got {v!r}")
        return float(v)

    def exact(self, spec: Mapping, key: str, where: str) -> sp.Expr:
        """:meth:`number` as an exact SymPy number (``nsimplify``: 0.5 is 1/2)."""
        return sp.nsimplify(self.number(spec, key, where))

    def build(self, spec: Mapping, where: str) -> Reference:
        """The curve of the table `spec` (keys checked against :attr:`keys` already); `where` names the table in
        messages.

        Parameters
        ----------
        spec : Mapping
            The table, ``kind`` included.
        where : str
            The table's place, for one-line messages (``"design.toml: task.reference"``).

        Returns
        -------
        Reference
            The curve x_r(t), y_r(t).
        """
        raise NotImplementedError


#: the curve kinds by name, in the order the messages and the docs list them (:func:`register` adds one)
KINDS: dict[str, CurveKind] = {}


def register(cls: type[CurveKind]) -> type[CurveKind]:
    """Add the curve kind `cls` to :data:`KINDS` (a class decorator); a name already taken is refused.

    Parameters
    ----------
    cls : type[CurveKind]
        The subclass, with its ``name``, ``doc`` and ``keys``.

    Returns
    -------
    type[CurveKind]
        `cls` itself.
    """
    if not isinstance(getattr(cls, "name", None), str) or not getattr(cls, "doc", ""):
        raise TypeError(f"{cls.__name__}: a curve kind needs a name and a doc")
    if cls.name in KINDS:
        raise ValueError(f"curve kind {cls.name!r} is registered already")
    if "kind" in cls.keys:
        raise ValueError(f"{cls.__name__}: `kind` is not a key of its own")
    KINDS[cls.name] = cls()
    return cls


def kind_names(sep: str = ", ") -> str:
    """The registered kinds' names joined by `sep` (for messages)."""
    return sep.join(KINDS)


def from_spec(spec: Mapping, where: str = "reference") -> Reference:
    """A reference from a file's table: ``kind`` names one of :data:`KINDS` (``circle``, ``lemniscate``, ``line``,
    ``expression``, ``waypoints`` and any registered later), the other keys are that kind's (:attr:`CurveKind.keys`).

    Parameters
    ----------
    spec : Mapping
        The ``[reference]`` table.
    where : str
        Its place, for one-line messages.

    Returns
    -------
    Reference
        The curve, built by its kind's :meth:`CurveKind.build`.
    """
    if not isinstance(spec, Mapping):
        raise UsageError(f"{where} must be a table")
    kind = spec.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        raise UsageError(f"{where}.kind must be one of {kind_names()}, got {kind!r}")
    k = KINDS[kind]
    extra = sorted(set(spec) - set(k.keys) - {"kind"})
    if extra:
        raise UsageError(f"{where}: unknown field {extra[0]} for kind = {kind!r}")
    for name, key in k.keys.items():
        if key.required and name not in spec:
            raise UsageError(f"{where}: missing field {name} ({key.doc})")
    return k.build(spec, where)


@register
class Circle(CurveKind):
    """x_r = cx + R sin(2πt/T), y_r = cy − R cos(2πt/T)."""

    name = "circle"
    doc = "a circle of `radius` run once every `period`, centred at (`cx`, `cy`), counter-clockwise from (cx, cy − R)"
    keys = {"radius": Key("the radius", "m", 1.0, positive=True), "period": Key("one lap", "s", 20.0, positive=True),
            "cx": Key("the centre's x", "m", 0.0), "cy": Key("the centre's y", "m", 0.0)}

    def build(self, spec: Mapping, where: str) -> Reference:
        """The circle (see :meth:`CurveKind.build`)."""
        R, T = self.exact(spec, "radius", where), self.exact(spec, "period", where)
        cx, cy = self.exact(spec, "cx", where), self.exact(spec, "cy", where)
        w = 2 * sp.pi / T
        return Reference("circle", cx + R * sp.sin(w * t), cy - R * sp.cos(w * t))


@register
class Lemniscate(CurveKind):
    """The figure-eight of Gerono: x_r = a sin(2πt/T), y_r = a sin(2πt/T) cos(2πt/T)."""

    name = "lemniscate"
    doc = "the figure-eight of Gerono, x = a sin ωt, y = a sin ωt cos ωt with ω = 2π/`period`"
    keys = {"a": Key("the half-width", "m", 1.0, positive=True), "period": Key("one figure-eight", "s", 40.0,
                                                                            positive=True)}

    def build(self, spec: Mapping, where: str) -> Reference:
        """The figure-eight (see :meth:`CurveKind.build`)."""
        a, T = self.exact(spec, "a", where), self.exact(spec, "period", where)
        w = 2 * sp.pi / T
        return Reference("lemniscate", a * sp.sin(w * t), a * sp.sin(w * t) * sp.cos(w * t))


@register
class Line(CurveKind):
    """x_r = s cos(h) t, y_r = s sin(h) t."""

    name = "line"
    doc = "a straight line from the origin at `speed` along `heading`"
    keys = {"speed": Key("the speed", "m/s", 0.5, positive=True), "heading": Key("the direction", "rad", 0.0)}

    def build(self, spec: Mapping, where: str) -> Reference:
        """The line (see :meth:`CurveKind.build`)."""
        s, h = self.exact(spec, "speed", where), self.exact(spec, "heading", where)
        return Reference("line", s * sp.cos(h) * t, s * sp.sin(h) * t)


@register
class Expression(CurveKind):
    """x_r, y_r given as expressions in t."""

    name = "expression"
    doc = ("`x` and `y`: expressions in `t`, parsed by a whitelist (never executed); smooth functions only (the "
           "computed torque needs ν̇_c: the functions the table of functions marks not smooth are refused)")
    keys = {"x": Key("an expression in t", required=True), "y": Key("an expression in t", required=True)}

    def build(self, spec: Mapping, where: str) -> Reference:
        """The curve of the two expressions (see :meth:`CurveKind.build`)."""
        ref = Reference("expression", parse(spec["x"], {"t": t}, f"{where}.x"),
                        parse(spec["y"], {"t": t}, f"{where}.y"))
        names, heads = function_table.non_smooth()
        for k, e in (("x", ref.x), ("y", ref.y)):
            if e.has(*heads):
                raise UsageError(f"{where}.{k}: {'/'.join(names)} make the reference non-smooth; the computed torque "
                                 "needs ν̇_c, so the reference must be three times differentiable")
        return ref


@register
class Waypoints(CurveKind):
    """The quintic spline of :func:`spline` through waypoints."""

    name = "waypoints"
    doc = ("the quintic interpolating spline through `points` (natural ends when open, defined between the first and "
           "last times only; periodic and repeated for every t when `closed`); give exactly one of `times`, "
           "`duration`, `speed`")
    keys = {"points": Key(f"[[x, y], ...], {WAYPOINTS_MIN} to {WAYPOINTS_MAX}, no point repeated consecutively",
                          "m"),
            "times": Key("one per point, strictly increasing", "s"),
            "duration": Key("the times spread by chord length from 0", "s", positive=True),
            "speed": Key("constant: re-timed by arc length (constant_speed)", "m/s", positive=True),
            "closed": Key("a closed curve's points end at the first", default=False)}

    def build(self, spec: Mapping, where: str) -> Reference:
        """The spline (see :meth:`CurveKind.build`)."""
        return spline(*_waypoint_data(spec, where))


def _finite(v: object) -> bool:
    """A finite number that a float holds (a TOML integer may have 400 digits: math.isfinite would overflow)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    return abs(v) <= 1e300 if isinstance(v, int) else math.isfinite(v)


def _waypoint_data(spec: Mapping, where: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """The checked points (n × 2), their times (n) and ``closed`` of a ``waypoints`` table (one-line errors)."""
    pts = spec.get("points")
    if not isinstance(pts, list | tuple) or not all(isinstance(p, list | tuple) and len(p) == 2 for p in pts):
        raise UsageError(f"{where}.points must be a list of [x, y] pairs (m), got {_short(pts)}")
    bad = next((i for i, p in enumerate(pts) if not (_finite(p[0]) and _finite(p[1]))), None)
    if bad is not None:
        raise UsageError(f"{where}.points must hold finite numbers, point {bad} is {_short(pts[bad])}")
    closed = spec.get("closed", False)
    if not isinstance(closed, bool):
        raise UsageError(f"{where}.closed must be a boolean (true or false), got {_short(closed)}")
    lo = WAYPOINTS_MIN + closed  # a closed curve repeats its first point last
    if not lo <= len(pts) <= WAYPOINTS_MAX:
        raise UsageError(f"{where}.points must hold {lo} to {WAYPOINTS_MAX} points"
                         f"{' (the first repeated last)' if closed else ''}, got {len(pts)}")
    P = np.array(pts, dtype=float)
    chord = np.hypot(*np.diff(P, axis=0).T)
    if (chord == 0).any():
        i = int(np.argmin(chord))
        raise UsageError(f"{where}.points must not repeat a point consecutively (zero chord), points {i} and {i + 1} "
                         f"are both {_short(pts[i])}")
    if closed and not (P[0] == P[-1]).all():
        raise UsageError(f"{where}.points of a closed curve must end at its first point (repeat {_short(pts[0])} "
                         f"last), got {_short(pts[-1])}")
    if sum(k in spec for k in ("times", "duration", "speed")) != 1:
        raise UsageError(f"{where}: waypoints need exactly one of times (s, one per point), duration (s, spread by "
                         "chord length) or speed (m/s, constant: re-timed by arc length)")
    if "speed" in spec:
        P, ts = constant_speed(P, KINDS["waypoints"].number(spec, "speed", where), closed, where)
        return P, ts, closed
    if "duration" in spec:
        T = KINDS["waypoints"].number(spec, "duration", where)
        s = np.concatenate([[0.0], np.cumsum(chord)])
        ts = T * s / s[-1]
        ts[-1] = T  # exactly: the span's end
        return P, ts, closed
    ts = spec["times"]
    if not isinstance(ts, list | tuple) or len(ts) != len(pts) or not all(_finite(v) for v in ts):
        raise UsageError(f"{where}.times must be a list of {len(pts)} finite numbers (s, one per point), got "
                         f"{_short(ts)}")
    ts = np.array(ts, dtype=float)
    if not (np.diff(ts) > 0).all():
        i = int(np.argmax(~(np.diff(ts) > 0)))
        raise UsageError(f"{where}.times must be strictly increasing, times[{i}] = {ts[i]:g} and "
                         f"times[{i + 1}] = {ts[i + 1]:g}")
    return P, ts, closed


def _fit(points: np.ndarray, times: np.ndarray, closed: bool) -> list:
    """The quintic interpolating splines x(t), y(t) of :func:`spline` (SciPy BSplines), before they are written."""
    from scipy.interpolate import make_interp_spline

    bc = "periodic" if closed else ([(3, 0.0), (4, 0.0)], [(3, 0.0), (4, 0.0)])
    return [make_interp_spline(times, points[:, j], k=SPLINE_DEGREE, bc_type=bc) for j in range(2)]


def speed_deviation(points: np.ndarray, times: np.ndarray, closed: bool, speed: float,
                    n: int = SPEED_SAMPLES) -> float:
    """max |v_r/speed − 1| of the spline through `points` at `times`, on `n` points of its whole span."""
    fx, fy = _fit(points, times, closed)
    u = np.linspace(times[0], times[-1], n)
    return float(np.max(np.abs(np.hypot(fx(u, 1), fy(u, 1)) / speed - 1)))


def constant_speed(points: np.ndarray, speed: float, closed: bool,
                   where: str = "reference") -> tuple[np.ndarray, np.ndarray]:
    """Points and times of a spline through `points` that runs at `speed` (m/s) to :data:`SPEED_TOLERANCE`.

    The chord-length spline through the waypoints is cut, between each two of them, into k_i arcs of equal length
    (its arc length by the trapezoid rule on a fine grid); the ends of the arcs, the waypoints among them, get the
    times arc length / speed. Each k_i starts at 1 and grows by one while the spline of :func:`spline` through
    these points leaves speed by more than :data:`SPEED_TOLERANCE` between waypoints i and i + 1 (measured on
    :data:`SPEED_SAMPLES` points of the whole span; no ramp: it runs at `speed` from the first time to the last).
    A one-line :class:`UsageError` when :data:`WAYPOINTS_MAX` points do not reach it. The result is data for
    :func:`spline`: the re-timed reference is the same Piecewise of polynomials in t in every back end (SymPy,
    CasADi, C)."""
    chord = np.hypot(*np.diff(points, axis=0).T)
    u = np.concatenate([[0.0], np.cumsum(chord)])
    fx, fy = _fit(points, u, closed)
    fine = []  # per interval: the chord-length parameter on a fine grid and the arc length along it
    for i in range(len(points) - 1):
        g = np.linspace(u[i], u[i + 1], 4097)
        v = np.hypot(fx(g, 1), fy(g, 1))
        fine.append((g, np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(g))])))
    start = np.concatenate([[0.0], np.cumsum([S[-1] for _, S in fine])])
    splits = [1] * len(fine)
    while True:
        P, ts = [points[:1]], [np.zeros(1)]
        for i, ((g, S), k) in enumerate(zip(fine, splits, strict=True)):
            part = S[-1] * np.arange(1, k) / k
            at = np.interp(part, S, g)
            P += [np.column_stack([fx(at), fy(at)]), points[i + 1:i + 2]]
            ts += [(start[i] + part) / speed, start[i + 1:i + 2] / speed]
        P, ts = np.concatenate(P), np.concatenate(ts)
        gx, gy = _fit(P, ts, closed)
        tt = np.linspace(ts[0], ts[-1], SPEED_SAMPLES)
        dev = np.abs(np.hypot(gx(tt, 1), gy(tt, 1)) / speed - 1)
        if dev.max() <= SPEED_TOLERANCE:
            return P, ts
        piece = np.clip(np.searchsorted(start / speed, tt, side="right") - 1, 0, len(fine) - 1)
        over = sorted({int(i) for i in piece[dev > SPEED_TOLERANCE]})
        if len(P) + len(over) > WAYPOINTS_MAX:
            raise UsageError(f"{where}.speed: the re-timed spline's speed still varies by {100 * dev.max():.2g} % "
                             f"(more than {100 * SPEED_TOLERANCE:g} %) at {WAYPOINTS_MAX} points; add waypoints where "
                             "the curve turns sharply, or give duration or times")
        for i in over:
            splits[i] += 1


def _short(v: object, n: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= n else r[:n - 3] + "..."


def _float(c: float) -> sp.Float:
    """A coefficient written with 17 significant digits: its text reads back to the same double."""
    return sp.Float(float(c), 17)


def _piecewise(breaks: np.ndarray, coef: np.ndarray, var: sp.Expr) -> sp.Expr:
    """Piecewise((p_i(var − b_i), var < b_{i+1}), ..., (p_last, True)) of the PPoly pieces (coef: highest power first,
    one column per interval), each polynomial in Horner form."""
    pieces = []
    for i in range(coef.shape[1]):
        tau = var - _float(breaks[i])
        poly = _float(coef[0, i])
        for c in coef[1:, i]:
            poly = _float(c) + tau * poly
        cond = sp.true if i == coef.shape[1] - 1 else var < _float(breaks[i + 1])
        pieces.append((poly, cond))
    return sp.Piecewise(*pieces)


def spline(points: np.ndarray, times: np.ndarray, closed: bool = False) -> Reference:
    """The ``waypoints`` reference: the quintic interpolating spline through ``points`` (n × 2, m) at ``times`` (s),
    written as a Piecewise of polynomials in t, one per interval between consecutive times.

    Open: the natural quintic (x‴ = x⁗ = 0 at both ends), defined on [times[0], times[-1]] only (:attr:`span`).
    Closed (points[-1] = points[0]): the periodic quintic (every derivative continuous across the seam), repeated
    for every t through the phase τ = t₀ + ((t − t₀) mod T), T = times[-1] − times[0], written as
    τ = t₀ + T/2 + (T/2π)·atan2(−sin(2π(t − t₀)/T), −cos(2π(t − t₀)/T)), smooth in t except at the seam where the
    spline's own periodicity makes x, y and their derivatives continuous."""
    from scipy.interpolate import PPoly

    k = SPLINE_DEGREE
    t0, t1 = float(times[0]), float(times[-1])
    if closed:
        T = t1 - t0
        w = 2 * sp.pi * (t - _float(t0)) / _float(T)
        var = _float(t0 + T / 2) + _float(T / (2 * math.pi)) * sp.atan2(-sp.sin(w), -sp.cos(w))
    else:
        var = t
    out = []  # per derivative order 0..k-1, (x, y)
    for fit in _fit(points, times, closed):
        pp = PPoly.from_spline(fit)
        keep = [i for i in range(len(pp.x) - 1) if pp.x[i] >= t0 and pp.x[i + 1] <= t1 and pp.x[i + 1] > pp.x[i]]
        breaks = pp.x[keep + [keep[-1] + 1]]
        out.append([_piecewise(breaks, (pp.derivative(d) if d else pp).c[:, keep], var) for d in range(k)])
    derivs = tuple(zip(out[0][1:], out[1][1:], strict=True))
    return Reference("waypoints", out[0][0], out[1][0], None if closed else (t0, t1), derivs)
