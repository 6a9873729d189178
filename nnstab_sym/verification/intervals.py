"""Rigorous enclosures of SymPy expressions over boxes, with Arb balls (python-flint).

Ball arithmetic is outward-rounded; what midpoint-radius balls do poorly we do from
endpoints: even powers and |x| from |x|'s lower and upper bounds, min/max from bounds.
sin x / x uses Arb's own ``sinc`` (rigorous through 0); a division by a ball containing 0
gives an indeterminate ball, which the branch and bound treats as undecided.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import sympy as sp
from flint import arb

from ..model.functions import Sinc

Env = Mapping[sp.Symbol, arb]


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


def _abs(x: arb) -> arb:
    return _from_bounds(x.abs_lower(), x.abs_upper())


def _min(a: arb, b: arb) -> arb:
    return _from_bounds(a.lower().min(b.lower()), a.upper().min(b.upper()))


def _max(a: arb, b: arb) -> arb:
    return _from_bounds(a.lower().max(b.lower()), a.upper().max(b.upper()))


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


def _log(x: arb) -> arb:
    return x.log()  # Arb gives an indeterminate ball where x may be ≤ 0: the branch and bound splits or gives up


UNARY = {sp.sin: arb.sin, sp.cos: arb.cos, sp.exp: arb.exp, sp.tanh: arb.tanh, sp.Abs: _abs, Sinc: arb.sinc,
         sp.tan: arb.tan, sp.log: _log, sp.atan: arb.atan, sp.sinh: arb.sinh, sp.cosh: arb.cosh}


def _fold(parts: list[Callable], comb: Callable[[arb, arb], arb]) -> Callable[[list], arb]:
    """The enclosure of an n-ary node: `comb` folded over its compiled arguments, left to right."""
    def run(v):
        out = parts[0](v)
        for p in parts[1:]:
            out = comb(out, p(v))
        return out
    return run


def compile_interval(expr: sp.Expr, symbols: Sequence[sp.Symbol]) -> Callable[[Sequence[arb]], arb]:
    """Compile once; the result maps a list of balls (in the order of `symbols`) to a ball."""
    replacements, (reduced,) = sp.cse([expr], symbols=sp.numbered_symbols("_iv"), order="none")
    index = {s: i for i, s in enumerate(symbols)}
    steps: list[tuple[int, Callable]] = []
    slot: dict[sp.Symbol, int] = dict(index)

    def node(e) -> Callable[[list], arb]:
        if isinstance(e, sp.Symbol):
            i = slot[e]
            return lambda v: v[i]
        if e.is_Rational:
            c = arb(sp.Rational(e).p) / arb(sp.Rational(e).q)
            return lambda v: c
        if e.is_Number:
            c = arb(float(e))  # a float constant is taken as exact
            return lambda v: c
        if e is sp.pi:
            c = arb.pi()
            return lambda v: c
        f = e.func
        if f in UNARY:
            g, a = UNARY[f], node(e.args[0])
            return lambda v: g(a(v))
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
                return lambda v: _pow(base(v), k)
            if ex == sp.S.Half:
                return lambda v: base(v).nonnegative_part().sqrt()
            if ex.is_Rational:
                p, q = int(ex.p), int(ex.q)
                return lambda v: _pow(base(v).nonnegative_part().root(q), p)
        if isinstance(e, sp.atan2):
            yf, xf = node(e.args[0]), node(e.args[1])
            return lambda v: arb.atan2(yf(v), xf(v))
        if isinstance(e, sp.Min | sp.Max):
            return _fold([node(a) for a in e.args], _min if isinstance(e, sp.Min) else _max)
        raise TypeError(f"no interval rule for {f.__name__}")

    for sym, sub in replacements:
        slot[sym] = len(slot)
        steps.append((slot[sym], node(sub)))
    final = node(reduced)
    n = len(slot)

    def run(values: Sequence[arb]) -> arb:
        v = list(values) + [None] * (n - len(values))
        for i, f in steps:
            v[i] = f(v)
        return final(v)

    return run
