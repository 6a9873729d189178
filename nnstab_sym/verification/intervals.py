"""Rigorous enclosures of SymPy expressions over boxes, with Arb balls (python-flint), sound for the *real* function.

Ball arithmetic is outward-rounded; what midpoint-radius balls do poorly we do from
endpoints: even powers and |x| from |x|'s lower and upper bounds, min/max from bounds.
sin x / x uses Arb's own ``sinc`` (rigorous through 0).

Real domains. Every function of the claim language is a real function with a domain: the operators'
(``a**r`` for a non-integer r needs a ≥ 0, a > 0 when r < 0; ``1/a`` and ``a**(-k)`` need a ≠ 0) are here, each
function's is its record's (:mod:`nnstab_sym.model.function_table`: ``sqrt(a)`` needs a ≥ 0, ``log(a)`` a > 0,
``tan(a)`` cos a ≠ 0, ``atan2(y, x)`` (y, x) ≠ (0, 0); the others are defined everywhere), as is its Arb rule. An
enclosure over a box (:func:`compile_enclosure`) is a ball holding the values at the points of the box where the
expression is defined, with a *status*: :data:`DEFINED` (defined at every point of the box), :data:`MAYBE` (it may
be undefined at some point) or :data:`UNDEFINED` (undefined at every point of the box). Nothing outside a domain is
clipped into it: sqrt of [−1, −0.5] is UNDEFINED, not 0. A domain condition SymPy's assumptions prove for every
real value (or every value of the box, from the signs of its ranges, when the box is given) is not checked per box.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import sympy as sp
from flint import arb

from ..model import function_table
from ..model.function_table import DEFINED, MAYBE, UNDEFINED  # noqa: F401  (the statuses of an enclosure)
from ..model.function_table import check_nonnegative as _check_nonnegative
from ..model.function_table import check_nonzero as _check_nonzero
from ..model.function_table import check_positive as _check_positive


def interval(lo: float, hi: float) -> arb:
    """The ball that encloses [lo, hi]."""
    return arb(lo).union(arb(hi)) if lo != hi else arb(lo)


def _from_bounds(lo: arb, hi: arb) -> arb:
    return lo.union(hi)


def _even_power(x: arb, k: int) -> arb:
    lo, hi = x.abs_lower(), x.abs_upper()
    return _from_bounds(lo**k, hi**k)


def _pow(x: arb, k: int) -> arb:
    if k == 0:
        return arb(1)
    if k < 0:
        return 1 / _pow(x, -k)
    if k % 2 == 0:
        return _even_power(x, k)
    return x**k


def _mul(a: arb, b: arb) -> arb:
    """a·b; for two wide balls from the four endpoint products (ball arithmetic loses r_a·r_b, which matters where a
    product touches 0, e.g. [0, 1]·[0, 1] would reach −1/2)."""
    if a.rad() == 0 or b.rad() == 0 or not (a.is_finite() and b.is_finite()):
        return a * b
    ends = [x * y for x in (a.lower(), a.upper()) for y in (b.lower(), b.upper())]
    lo, hi = ends[0].lower(), ends[0].upper()
    for e in ends[1:]:
        lo, hi = lo.min(e.lower()), hi.max(e.upper())
    return _from_bounds(lo, hi)


NAN = arb.nan()


def _assumed(v: sp.Symbol, box: tuple[float, float] | None) -> sp.Dummy:
    """A dummy for variable v with the sign its range gives (real only without a range)."""
    if box is None:
        return sp.Dummy(str(v), real=True)
    lo, hi = box
    if lo > 0:
        return sp.Dummy(str(v), positive=True)
    if lo >= 0:
        return sp.Dummy(str(v), nonnegative=True)
    if hi < 0:
        return sp.Dummy(str(v), negative=True)
    if hi <= 0:
        return sp.Dummy(str(v), nonpositive=True)
    return sp.Dummy(str(v), real=True)


_proved = function_table.proved  # the domain conditions of the operators, proved as the records' are


def compile_enclosure(expr: sp.Expr, symbols: Sequence[sp.Symbol],
                      domain: Sequence[tuple[float, float]] | None = None) -> Callable[[Sequence[arb]], tuple]:
    """Compile once; the result maps a list of balls (in the order of `symbols`) to (ball, status): the ball holds
    the expression's values where it is defined on the box of the balls; the status is :data:`DEFINED`,
    :data:`MAYBE` or :data:`UNDEFINED` (see the module's docstring). `domain`, when given, is the box the balls
    will lie in: domain conditions SymPy proves from the signs of its ranges are then not checked per box.
    Raises TypeError for a function without an interval rule."""
    replacements, (reduced,) = sp.cse([expr], symbols=sp.numbered_symbols("_iv"), order="none")
    index = {s: i for i, s in enumerate(symbols)}
    steps: list[tuple[int, Callable]] = []
    slot: dict[sp.Symbol, int] = dict(index)
    boxes = list(domain) if domain is not None else [None] * len(symbols)
    expanded: dict[sp.Symbol, sp.Expr] = {s: _assumed(s, b) for s, b in zip(symbols, boxes, strict=True)}
    n_slots = [len(symbols) + len(replacements)]  # the status lives in the slot after the values

    def full(e: sp.Expr) -> sp.Expr:
        return e.xreplace(expanded)

    def guarded(arg: sp.Expr, need: str, check: Callable[[arb], int], rule: Callable[[arb], arb],
                a: Callable) -> Callable[[list], arb]:
        st = n_slots[0]
        if _proved(full(arg), need):
            return lambda v: rule(a(v))

        def run(v):
            x = a(v)
            s = check(x)
            if s:
                v[st] = max(v[st], s)
                if s == UNDEFINED:
                    return NAN
            return rule(x)
        return run

    def record(rec: function_table.Function, e: sp.Expr) -> Callable[[list], arb]:
        """The enclosure of a function of :mod:`~nnstab_sym.model.function_table` by its record's Arb rule (an n-ary
        head folded pairwise); where its domain is not proved (:attr:`proves_defined`), checked per ball
        (:attr:`arb_domain`): the status is raised, and an UNDEFINED ball gives NaN."""
        rule, parts = function_table.arb_rule(rec), [node(a) for a in e.args]
        if rec.arity < 0:
            return _fold(parts, rule)
        if rec.arb_domain is None or rec.proves_defined(*(full(a) for a in e.args)):
            if len(parts) == 1:
                a = parts[0]
                return lambda v: rule(a(v))
            return lambda v: rule(*(p(v) for p in parts))
        check, st = rec.arb_domain, n_slots[0]

        def run(v):
            xs = [p(v) for p in parts]
            s = check(*xs)
            if s:
                v[st] = max(v[st], s)
                if s == UNDEFINED:
                    return NAN
            return rule(*xs)
        return run

    def node(e) -> Callable[[list], arb]:
        if isinstance(e, sp.Symbol):
            i = slot[e]
            return lambda v: v[i]
        if e.is_Rational:
            c = arb(sp.Rational(e).p) / arb(sp.Rational(e).q)
            return lambda v: c
        if e.is_Number:
            if not e.is_finite or not e.is_extended_real:
                raise TypeError(f"no interval rule for the constant {e}")
            c = arb(float(e))  # a float constant is taken as exact
            return lambda v: c
        if e is sp.pi:
            c = arb.pi()
            return lambda v: c
        rec = function_table.BY_HEAD.get(e.func)
        if rec is not None:
            return record(rec, e)
        if isinstance(e, sp.Add):
            parts = [node(a) for a in e.args]
            return lambda v: sum((p(v) for p in parts[1:]), parts[0](v))
        if isinstance(e, sp.Mul):
            return _fold([node(a) for a in e.args], _mul)
        if isinstance(e, sp.Pow):
            b, ex = e.args
            base = node(b)
            if ex.is_Integer:
                k = int(ex)
                if k >= 0:
                    return lambda v: _pow(base(v), k)
                return guarded(b, "nonzero", _check_nonzero, lambda x: _pow(x, k), base)
            if ex == sp.S.Half:
                return guarded(b, "nonnegative", _check_nonnegative, lambda x: x.nonnegative_part().sqrt(), base)
            if ex.is_Rational:
                p, q = int(ex.p), int(ex.q)
                if p > 0:
                    return guarded(b, "nonnegative", _check_nonnegative,
                                   lambda x: _pow(x.nonnegative_part().root(q), p), base)
                return guarded(b, "positive", _check_positive,
                               lambda x: _pow(x.root(q), p) if x > 0 else NAN, base)
        raise TypeError(f"no interval rule for {e.func.__name__}")

    for sym, sub in replacements:
        slot[sym] = len(slot)
        steps.append((slot[sym], node(sub)))
        expanded[sym] = full(sub)
    final = node(reduced)
    n = n_slots[0]

    def run(values: Sequence[arb]) -> tuple[arb, int]:
        v = list(values) + [None] * (n - len(values)) + [DEFINED]
        for i, f in steps:
            v[i] = f(v)
        out = final(v)
        return out, v[n]

    return run


def compile_interval(expr: sp.Expr, symbols: Sequence[sp.Symbol],
                     domain: Sequence[tuple[float, float]] | None = None) -> Callable[[Sequence[arb]], arb]:
    """Compile once; the result maps a list of balls (in the order of `symbols`) to a ball holding the expression's
    values on their box; where the expression may be undefined somewhere on the box (:func:`compile_enclosure`'s
    status is not DEFINED) the ball is indeterminate (NaN: every comparison with it is false), so no caller can
    certify or refute anything there. Raises TypeError for a function without an interval rule."""
    f = compile_enclosure(expr, symbols, domain)

    def run(values: Sequence[arb]) -> arb:
        ball, status = f(values)
        return ball if status == DEFINED else NAN

    return run


def _fold(parts: list[Callable], comb: Callable[[arb, arb], arb]) -> Callable[[list], arb]:
    """The enclosure of an n-ary node: `comb` folded over its compiled arguments, left to right."""
    def run(v):
        out = parts[0](v)
        for p in parts[1:]:
            out = comb(out, p(v))
        return out
    return run
