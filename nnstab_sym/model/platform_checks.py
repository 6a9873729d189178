"""Checks of a platform declaration that run before any derivation: a wrong model is refused in one line.

:meth:`Platform.check <nnstab_sym.model.platforms.Platform.check>` calls :func:`check_model` after its shape checks.
Each check is cheap (no simplification, no expansion), so it runs before the derivation and before the disk cache:

- every symbol of T, A, B, S is declared (T in q, q̇ and the parameters; A, B, S in q and the parameters);
- no ``nan``/``oo``/``zoo`` and no complex value: ``I`` (also what ``sqrt(-1)``, ``log(-1)``, ``(-1)**0.5``
  become), a power of a negative constant with a fractional exponent, a complex parameter value, or an entry that is
  complex at a sampled point (``sqrt(k)`` with ``k = -1``, ``sqrt(cos(theta) - 2)``);
- the size of each expression (:data:`MAX_OPS` operations, :data:`MAX_TERMS` terms once expanded: a power bomb
  ``(a + … + k)**64`` would not finish);
- T is a quadratic form in q̇ at sampled points (T(2q̇) = 4T(q̇) and the parallelogram law), checked numerically
  in 30 digits before the symbolic check of the derivation (a nested ``sinh`` of the velocities is refused at once);
- rank(A) = its number of rows at generic points (dependent rows are refused, naming one), and a stated S has
  A·S = 0 and full column rank n − rank(A) at those points (where rank(A) drops off the generic points is
  :mod:`~nnstab_sym.model.rank_drops`' question, answered in the derivation);
- the reduced velocities' definitions ``nu_def`` (required when S is not stated) are linear in q̇, determine q̇
  with A ([A; Φ] invertible at the points) and, with a stated S, satisfy Φ S = I there.

A coordinate with a declared range (``Platform.ranges``) is sampled inside it, angles included, and a root,
fractional power or logarithm of it must be real on the whole range (11 points, both ends); the range itself must
be a coordinate's, finite, lo < hi.

The points are exact where possible: each declared angle is atan(p) (+ π) with p from a Pythagorean triple, so its
sine and cosine are rational; the other coordinates and the velocities are small rationals, the parameters their
defaults. An entry that is not rational there (exp, sqrt, an undeclared angle) is evaluated in 30 digits.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import sympy as sp

from ..errors import PlatformError

if TYPE_CHECKING:
    from .platforms import Platform

#: operations in one declared expression (``sympy.count_ops``, unexpanded)
MAX_OPS = 2000
#: terms of one declared expression once products and integer powers of sums are expanded (an estimate)
MAX_TERMS = 20_000
#: sampled points of the rank and value checks
POINTS = 4
DIGITS = 30
_BAD = (sp.nan, sp.zoo, sp.oo, -sp.oo)


def check_model(p: Platform, where: str) -> None:
    """Raise a one-line :class:`PlatformError` (prefixed with `where`) for the first defect of the declaration
    `p` found by the checks of this module (see the module's docstring).

    Parameters
    ----------
    p : Platform
        A declaration whose types and shapes are already checked.
    where : str
        The prefix of the message: the platform file's path, or ``platform NAME``.
    """
    fields = list(_fields(p))
    _check_params(p, where)
    _check_ranges(p, where)
    if p.S is None and p.nu_def is None:
        names = ", ".join(map(str, p.nu))
        raise PlatformError(f"{where}: reduced_velocities: S is not stated and the reduced velocities ({names}) are "
                            "not defined, so a basis of null(A) would give these names to whatever velocities it "
                            "picks; define each as an expression of the velocities (in a file: [reduced_velocities] "
                            f"{p.nu[0]} = \"...\"; in Python: nu_def=) or state S")
    _check_symbols(p, fields, where)
    for key, e in fields:
        _check_finite_real(e, key, where)
        _check_size(e, key, where)
    values = {s: _exact(v) for s, v in p.params.items()}
    for key, e in fields:
        _check_finite_real(e.xreplace(values), key, where, with_defaults=True)
    points = _points(p)
    key = "kinetic_energy"
    try:
        for key, e in fields:
            _check_in_ranges(e, key, points[0], where, p.ranges)
            _check_real_at(e, key, points, where, set(p.q) - set(p.angles) - set(p.ranges))
            _check_domain(e, key, points[0], where, [s for s in p.q if s not in set(p.angles) | set(p.ranges)])
        key = "kinetic_energy"
        _check_quadratic(p, points, where)
        key = "A"
        _check_rank(p, points, where)
        key = "reduced_velocities"
        _check_definitions(p, points, where)
    except _Unevaluable as exc:
        raise PlatformError(f"{where}: {key}: cannot be evaluated at a sampled point of moderate size ({exc}: "
                            "it overflows); a kinetic energy, A, B and S must be finite there") from None


def _fields(p: Platform) -> Iterable[tuple[str, sp.Expr]]:
    yield "kinetic_energy", sp.sympify(p.kinetic_energy)
    if p.nu_def is not None:
        for s, e in zip(p.nu, p.nu_def, strict=True):
            yield f"reduced_velocities.{s}", sp.sympify(e)
    for name in ("A", "B", "S"):
        M = getattr(p, name)
        if M is None:
            continue
        for i in range(M.rows):
            for j in range(M.cols):
                yield f"{name}[{i}][{j}]", sp.sympify(M[i, j])


def _check_params(p: Platform, where: str) -> None:
    for s, v in p.params.items():
        ok = not isinstance(v, bool) and isinstance(v, int | float | sp.Number) and sp.sympify(v).is_real is True
        if not ok or not math.isfinite(float(v)):
            raise PlatformError(f"{where}: parameters.{s}: the value {v!r} is not a finite real number")


def _check_ranges(p: Platform, where: str) -> None:
    """Each declared range is a coordinate's, two finite real numbers lo < hi."""
    if not isinstance(p.ranges, dict):
        raise PlatformError(f"{where}: ranges must be a table coordinate = [lo, hi], got {type(p.ranges).__name__}")
    for s, r in p.ranges.items():
        if s not in set(p.q):
            raise PlatformError(f"{where}: ranges.{s}: {s} is not a coordinate (a range is declared for a "
                                "coordinate)")
        ok = isinstance(r, tuple | list) and len(r) == 2 and all(
            not isinstance(v, bool) and isinstance(v, int | float | sp.Number) and sp.sympify(v).is_real is True
            for v in r)
        if not ok or not all(math.isfinite(float(v)) for v in r):
            raise PlatformError(f"{where}: ranges.{s}: a range is [lo, hi], two finite numbers, got {r!r}")
        if not float(r[0]) < float(r[1]):
            raise PlatformError(f"{where}: ranges.{s}: lo < hi is required, got [{float(r[0]):g}, {float(r[1]):g}]")


def _check_symbols(p: Platform, fields: Sequence[tuple[str, sp.Expr]], where: str) -> None:
    declared_q = set(p.q) | set(p.params)
    declared_t = declared_q | set(p.qd)
    by_name: dict[str, list[sp.Symbol]] = {}
    for s in (*p.q, *p.qd, *p.nu, *p.tau, *p.params):
        by_name.setdefault(str(s), []).append(s)
    for key, e in fields:
        in_t = key == "kinetic_energy" or key.startswith("reduced_velocities.")
        allowed = declared_t if in_t else declared_q
        stray = sorted(e.free_symbols - allowed, key=str)
        if not stray:
            continue
        s = stray[0]
        lists = "coordinates, velocities or parameters" if in_t else "coordinates or parameters"
        hint = ""
        if s in set(p.qd):
            hint = f" ({s} is a velocity: {key[0]} may depend on q only)"
        elif s in set(p.nu) | set(p.tau):
            hint = f" ({s} is a reduced velocity or an input, which {key} may not contain)"
        elif str(s) in by_name:
            hint = f" (a symbol named {s} is declared, with other assumptions: declare one symbol and use it)"
        raise PlatformError(f"{where}: {key}: the symbol {s} is declared in none of the {lists}{hint}")


def _check_finite_real(e: sp.Expr, key: str, where: str, with_defaults: bool = False) -> None:
    at = " with the parameters' values" if with_defaults else ""
    if e.has(*_BAD):
        raise PlatformError(f"{where}: {key}: not a finite number{at} (nan, oo or a division by zero): {_short(e)}")
    if e.has(sp.I):
        raise PlatformError(f"{where}: {key}: complex{at} (contains the imaginary unit I; sqrt(-1), log(-1) and "
                            f"(-1)**0.5 are I): {_short(e)}; a model must be real")
    for a in e.atoms(sp.Pow):
        if a.base.is_number and a.base.is_negative and a.exp.is_number and not a.exp.is_integer:
            raise PlatformError(f"{where}: {key}: complex{at}: {_short(a)} is a fractional power of a negative "
                                "number; a model must be real")
    for a in e.atoms(sp.log):
        if a.args[0].is_number and a.args[0].is_negative:
            raise PlatformError(f"{where}: {key}: complex{at}: {_short(a)} is the logarithm of a negative number")


def _short(e: object, n: int = 80) -> str:
    text = str(e)
    return text if len(text) <= n else text[: n - 1] + "…"


def _terms(e: sp.Basic, cap: int) -> int:
    """An estimate of the number of terms of `e` once expanded (products and integer powers of sums), at most
    `cap` + 1; the arguments of other functions count as one term each (their own size is counted apart)."""
    if isinstance(e, sp.Add):
        return min(cap + 1, sum(_terms(a, cap) for a in e.args))
    if isinstance(e, sp.Mul):
        out = 1
        for a in e.args:
            out = min(cap + 1, out * _terms(a, cap))
        return out
    if isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp > 0:
        k, n = _terms(e.base, cap), int(e.exp)
        if k <= 1:
            return 1
        return min(cap + 1, math.comb(k + n - 1, n)) if k <= cap else cap + 1
    return 1


def _check_size(e: sp.Expr, key: str, where: str) -> None:
    ops = sp.count_ops(e)
    if ops > MAX_OPS:
        raise PlatformError(f"{where}: {key}: expression too large to derive ({ops} operations, at most {MAX_OPS})")
    inner = [e, *(a for f in e.atoms(sp.Function) for a in f.args)]
    terms = max(_terms(x, MAX_TERMS) for x in inner)
    if terms > MAX_TERMS:
        raise PlatformError(f"{where}: {key}: expression too large to derive (more than {MAX_TERMS} terms once "
                            "expanded, e.g. a power of a long sum)")


def _exact(v: object) -> sp.Rational:
    return sp.nsimplify(sp.Float(float(v), 17), rational=True) if not isinstance(v, sp.Rational) else v


def _pythagorean(rng: random.Random) -> sp.Rational:
    a, b = rng.randint(2, 9), 0
    b = rng.randint(1, a - 1)
    return sp.Rational(a * a - b * b, 2 * a * b) * rng.choice((1, -1))


def _points(p: Platform) -> list[dict[sp.Symbol, sp.Expr]]:
    """:data:`POINTS` fixed pseudo-random points of (q, q̇, parameters): see the module's docstring."""
    rng = random.Random(20240524)
    angles = set(p.angles)
    out = []
    for _ in range(POINTS):
        pt: dict[sp.Symbol, sp.Expr] = {}
        for s in p.q:
            if s in p.ranges:
                pt[s] = _in_range(rng, p.ranges[s], s in angles)
            elif s in angles:
                pt[s] = sp.atan(_pythagorean(rng)) + (sp.pi if rng.random() < 0.5 else 0)
            else:
                pt[s] = sp.Rational(rng.randint(-9, 9), rng.randint(5, 11))
        for s in p.qd:
            pt[s] = sp.Rational(rng.choice((-1, 1)) * rng.randint(1, 5), rng.randint(5, 11))
        pt |= {s: _exact(v) for s, v in p.params.items()}
        out.append(pt)
    return out


def _in_range(rng: random.Random, r: tuple[float, float], angle: bool) -> sp.Expr:
    """A point of the range `r`: for an angle atan(p) (+ π) with a Pythagorean p where one falls in it (so its sine
    and cosine stay rational), else an exact rational strictly inside."""
    lo, hi = (float(v) for v in r)
    if angle:
        for _ in range(50):
            a = sp.atan(_pythagorean(rng)) + (sp.pi if rng.random() < 0.5 else 0)
            for shift in (0, -2 * sp.pi, 2 * sp.pi):
                if lo < float(a + shift) < hi:
                    return a + shift
    return _exact(lo) + (_exact(hi) - _exact(lo)) * sp.Rational(rng.randint(1, 99), 100)


def _grid(r: tuple[float, float], n: int = 11) -> list[sp.Rational]:
    """`n` exact points of the range `r`, both ends included."""
    lo, hi = _exact(r[0]), _exact(r[1])
    return [lo + (hi - lo) * sp.Rational(k, n - 1) for k in range(n)]


class _Unevaluable(ArithmeticError):
    """An entry that overflows (or exhausts memory) at a sampled point."""


def _at(e: sp.Expr, pt: dict[sp.Symbol, sp.Expr]) -> sp.Expr:
    """`e` at `pt`: an exact rational where possible, else a 30-digit number (:class:`_Unevaluable` if it
    overflows: ``sinh(sinh(…))``)."""
    try:
        v = sp.expand_trig(sp.sympify(e).xreplace(pt))
        if v.is_Rational:
            return v
        v = sp.cancel(v) if v.is_number and not v.has(sp.Function, sp.Pow) else v
        v = v if v.is_Rational else sp.N(v, DIGITS)
        if not v.is_Rational:
            complex(v)  # a number, or a TypeError/OverflowError
        return v
    except (MemoryError, OverflowError, RecursionError, TypeError, ValueError) as exc:
        raise _Unevaluable(type(exc).__name__) from None


def _is_zero(v: sp.Expr, scale: float = 1.0) -> bool:
    if v.is_Rational:
        return v == 0
    return abs(complex(v)) <= 1e-20 * max(1.0, scale)


def _check_real_at(e: sp.Expr, key: str, points: list[dict], where: str,
                   lengths: set[sp.Symbol] = frozenset()) -> None:
    """`e` real and finite at each point; a complex value where `e` has a coordinate that is not an angle
    (`lengths`) says how to declare a bounded range (through an angle), since the claims are for every q."""
    if not e.free_symbols:
        return
    for pt in points:
        v = _at(e, pt)
        if v.is_Rational:
            continue
        z = complex(v)
        if not math.isfinite(z.real) or not math.isfinite(z.imag):
            raise PlatformError(f"{where}: {key}: not finite at {_show(pt, e)}: {_short(e)}")
        if abs(z.imag) > 1e-20 * max(1.0, abs(z.real)):
            hint = ""
            bounded = sorted(e.free_symbols & lengths, key=str)
            if bounded:
                hint = (f" for every value of {bounded[0]} (the claims are for every q; coordinates that are not "
                        f"angles are sampled in [-1.8, 1.8]): declare the range of {bounded[0]} (ranges = "
                        f"{{{bounded[0]} = [lo, hi]}}), or a coordinate of bounded range is written through an angle "
                        f"in angles, e.g. {bounded[0]} = sin(u) makes sqrt(1 - {bounded[0]}**2) cos(u)")
            raise PlatformError(f"{where}: {key}: complex at {_show(pt, e)} (= {z:.4g}): {_short(e)}; a model "
                                f"must be real{hint}")


#: values each coordinate that is not an angle takes, one at a time, in :func:`_check_domain`
FAR = (2, -2, 10, -10, 100, -100)


def _check_domain(e: sp.Expr, key: str, base: dict, where: str, lengths: list[sp.Symbol]) -> None:
    """A root, fractional power or logarithm whose argument depends on a coordinate that is not an angle must stay
    real away from the sampled box too (the claims are for every q): its argument is evaluated with each such
    coordinate at :data:`FAR` in turn (the rest at `base`), and a negative value is one line saying what to do."""
    atoms = [a for a in e.atoms(sp.Pow) if not a.exp.is_integer] + list(e.atoms(sp.log))
    for a in atoms:
        arg = a.base if isinstance(a, sp.Pow) else a.args[0]
        for s in sorted(arg.free_symbols & set(lengths), key=str):
            for far in FAR:
                v = _at(arg, base | {s: sp.Integer(far)})
                z = complex(v)
                if abs(z.imag) > 1e-20 * max(1.0, abs(z.real)) or z.real < 0 or (isinstance(a, sp.log) and z.real == 0):
                    raise PlatformError(
                        f"{where}: {key}: {_short(a, 40)} is not real for every {s} ({s} = {far} makes its argument "
                        f"{z.real:.4g}); the claims are for every q, so a coordinate of bounded range declares it "
                        f"(ranges = {{{s} = [lo, hi]}}) or is written through an angle in angles, e.g. {s} = "
                        f"sin(u), with which sqrt(1 - {s}**2) is cos(u)")


def _check_in_ranges(e: sp.Expr, key: str, base: dict, where: str, ranges: dict) -> None:
    """A root, fractional power or logarithm whose argument depends on a coordinate with a declared range must be
    real on the whole range: its argument is evaluated with each such coordinate at 11 points of its range, both
    ends included (the rest at `base`); a negative value (zero, for a logarithm) is one line naming the range."""
    atoms = [a for a in e.atoms(sp.Pow) if not a.exp.is_integer] + list(e.atoms(sp.log))
    for a in atoms:
        arg = a.base if isinstance(a, sp.Pow) else a.args[0]
        for s in sorted(arg.free_symbols & set(ranges), key=str):
            for x in _grid(ranges[s]):
                z = complex(_at(arg, base | {s: x}))
                if abs(z.imag) > 1e-20 * max(1.0, abs(z.real)) or z.real < 0 or (isinstance(a, sp.log) and z.real == 0):
                    lo, hi = ranges[s]
                    raise PlatformError(
                        f"{where}: {key}: {_short(a, 40)} is not real on the range of {s} ({s} = {float(x):g} in "
                        f"ranges.{s} = [{float(lo):g}, {float(hi):g}] makes its argument {z.real:.4g}); the claims "
                        f"are for every q in the declared ranges: narrow the range or change the expression")


def _show(pt: dict, e: sp.Expr) -> str:
    syms = sorted(e.free_symbols & set(pt), key=str)
    return ", ".join(f"{s} = {float(pt[s]):.4g}" for s in syms) or "the parameters' values"


def _check_quadratic(p: Platform, points: list[dict], where: str) -> None:
    """T(2q̇) = 4T(q̇) and T(q̇ + w) + T(q̇ − w) = 2T(q̇) + 2T(w) at each point (w: q̇ of the next point)."""
    T = sp.sympify(p.kinetic_energy)
    qd = p.qd
    for k, pt in enumerate(points):
        other = points[(k + 1) % len(points)]
        v = [pt[s] for s in qd]
        w = [other[s] for s in qd]

        def at(vel: Sequence[sp.Expr], pt: dict = pt) -> sp.Expr:
            return _at(T, pt | dict(zip(qd, vel, strict=True)))

        t_v, t_w = at(v), at(w)
        gaps = (at([2 * x for x in v]) - 4 * t_v,
                at([a + b for a, b in zip(v, w, strict=True)]) + at([a - b for a, b in zip(v, w, strict=True)])
                - 2 * t_v - 2 * t_w)
        scale = float(abs(complex(t_v)) + abs(complex(t_w)))
        if not all(_is_zero(sp.sympify(g), scale) for g in gaps):
            raise PlatformError(f"{where}: kinetic_energy: not a quadratic form in the velocities (T(2q̇) ≠ 4T(q̇) "
                                f"or the parallelogram law fails at {_show(pt, T)})")


def _rank(M: sp.Matrix) -> int:
    """The rank of a numeric matrix: exact if it is rational, else by SVD in 30 digits."""
    if M.rows == 0 or M.cols == 0:
        return 0
    if all(x.is_Rational for x in M):
        return M.rank()
    import mpmath

    with mpmath.workdps(DIGITS):
        A = mpmath.matrix([[mpmath.mpc(complex(x)) for x in row] for row in M.tolist()])
        sv = mpmath.svd_c(A, compute_uv=False)
        top = max((abs(s) for s in sv), default=0)
        return sum(1 for s in sv if abs(s) > mpmath.mpf(10) ** (-20) * max(1, top))


def _check_rank(p: Platform, points: list[dict], where: str) -> None:
    A, n = p.A, p.n
    if A.rows:
        values = [A.applyfunc(lambda e, pt=pt: _at(e, pt)) for pt in points]
        rank = max(_rank(V) for V in values)
        if rank < A.rows:
            V = values[0]
            row = next(i for i in range(A.rows) if _rank(V[: i + 1, :]) < i + 1)
            raise PlatformError(f"{where}: A: rank(A) = {rank} < {A.rows} rows at generic points: the constraint "
                                f"A[{row}] depends on the rows before it (state each constraint once)")
    if p.S is None:
        return
    S, m = p.S, A.rows
    for pt in points:
        if m:
            AS = (A * S).applyfunc(lambda e, pt=pt: _at(e, pt))
            bad = [(i, j) for i in range(AS.rows) for j in range(AS.cols) if not _is_zero(AS[i, j])]
            if bad:
                i, j = bad[0]
                raise PlatformError(f"{where}: S: A·S ≠ 0 (row {i} of A times column {j} of S is "
                                    f"{float(sp.re(AS[i, j])):.4g} at {_show(pt, A[i, :] * S[:, j])}): S is not a "
                                    "basis of null(A)")
    rank = max(_rank(S.applyfunc(lambda e, pt=pt: _at(e, pt))) for pt in points)
    if rank < n - m:
        raise PlatformError(f"{where}: S: rank deficient: rank(S) = {rank} < n − rank(A) = {n - m} at generic points, "
                            "so its columns are not a basis of null(A)")


def definition_matrix(p: Platform) -> sp.Matrix:
    """Φ(q) of the reduced velocities' definitions ν = Φ(q) q̇ (``p.nu_def``; checked linear in q̇ by
    :func:`check_model`)."""
    return sp.Matrix(p.nu_def).jacobian(sp.Matrix(p.qd))


def _check_definitions(p: Platform, points: list[dict], where: str) -> None:
    """Each definition is linear in q̇ (ν = Φ(q) q̇); [A; Φ] is invertible at generic points (the definitions and the
    constraints determine q̇); a stated S has Φ S = I (its columns are the motions of unit ν)."""
    if p.nu_def is None:
        return
    qd = set(p.qd)
    Phi = definition_matrix(p)
    zero = {s: 0 for s in p.qd}
    for i, s in enumerate(p.nu):
        key = f"reduced_velocities.{s}"
        if Phi[i, :].free_symbols & qd or any(not _is_zero(_at(sp.sympify(p.nu_def[i]).xreplace(zero), pt))
                                              for pt in points):
            raise PlatformError(f"{where}: {key}: not linear in the velocities ({_short(p.nu_def[i])}): a reduced "
                                "velocity is Φ(q) q̇, e.g. xd*cos(theta) + yd*sin(theta)")
    full = sp.Matrix.vstack(p.A, Phi)
    values = [full.applyfunc(lambda e, pt=pt: _at(e, pt)) for pt in points]
    if max(_rank(V) for V in values) < p.n:
        V = values[0]
        row = next(i for i in range(p.A.rows, p.n) if _rank(V[: i + 1, :]) < i + 1) - p.A.rows
        raise PlatformError(f"{where}: reduced_velocities.{p.nu[row]}: depends on the constraints and the reduced "
                            "velocities before it at generic points ([A; Φ] is singular): the definitions must "
                            "determine q̇ with A q̇ = 0")
    if p.S is None:
        return
    for pt in points:
        PS = (Phi * p.S).applyfunc(lambda e, pt=pt: _at(e, pt))
        for i in range(PS.rows):
            for j in range(PS.cols):
                if not _is_zero(PS[i, j] - (1 if i == j else 0)):
                    at = _show(pt, Phi[i, :] * p.S[:, j])
                    raise PlatformError(f"{where}: S: column {j} does not move {p.nu[j]} by one and the others by "
                                        f"zero: reduced_velocities.{p.nu[i]} of S[:, {j}] is "
                                        f"{float(sp.re(PS[i, j])):.4g} ≠ {int(i == j)} at {at} (S must satisfy "
                                        "Φ S = I for the stated definitions)")
