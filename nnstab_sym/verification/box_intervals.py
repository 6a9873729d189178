"""Vectorised interval arithmetic over many boxes at once (NumPy, outward rounded), for branch and bound.

Every operation moves its float result at least 1.5 ulp outward (:func:`_down`, :func:`_up`): IEEE 754 +, −, ·,
/ and √ are correctly rounded, so the exact result of the operation on the end points lies within half an ulp of
the float result and the interval holds the true range (finite values only). Nothing uses a library
``sin``/``cos``: sin, cos and sinc of an interval come from their Taylor polynomials with an alternating-series
remainder (SincD, sinc's derivative, too), evaluated with the operations above (valid for |x| ≤ 5, refused
beyond). Trigonometric functions of time are not evaluated here: the caller passes their enclosures (from Arb
balls, :func:`arb_enclosure`) as interval inputs.

SymPy expressions are compiled by :func:`compile_intervals` into a function of interval inputs; a product is
enclosed from the four end-point products, an even power from |x|'s bounds (so x² ≥ 0).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..model.functions import Sinc, SincD

_INF = np.inf


_REL = 2.0**-51  # ≥ 2 ulp(r)/|r| for a normal float r
_ABS = 2.0**-1070  # ≥ 2 ulp of a subnormal (and of 0)


def _widen(x: np.ndarray) -> np.ndarray:
    """A float δ ≥ 2·ulp(x) (exact: a power-of-two scaling, then an addition that rounds no lower)."""
    return np.abs(x) * _REL + _ABS


def _down(x: np.ndarray) -> np.ndarray:
    """A float ≤ every real within half an ulp of the float x: x − δ with δ ≥ 2 ulp(x) rounds to at most
    x − 1.5 ulp(x) (cheaper than ``np.nextafter``, a few ulps wider)."""
    return x - _widen(x)


def _up(x: np.ndarray) -> np.ndarray:
    """A float ≥ every real within half an ulp of the float x."""
    return x + _widen(x)


@dataclass(frozen=True)
class Interval:
    """Intervals [lo, hi] elementwise (NumPy arrays or floats); every operation encloses the exact range."""

    lo: np.ndarray
    hi: np.ndarray

    @staticmethod
    def point(v: float) -> Interval:
        """The interval of one real number given as a float (exact)."""
        return Interval(np.float64(v), np.float64(v))

    @staticmethod
    def rational(p: int, q: int) -> Interval:
        """An interval holding the rational p/q."""
        v = np.float64(p) / np.float64(q)
        if q == 1 and abs(p) < 2**53:
            return Interval(v, v)
        return Interval(_down(v), _up(v))

    def __add__(self, o: Interval) -> Interval:
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    def __sub__(self, o: Interval) -> Interval:
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __mul__(self, o: Interval) -> Interval:
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
        hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
        return Interval(_down(lo), _up(hi))

    def abs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of |x| (exact: no rounding needed)."""
        lo = np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))
        return lo, np.maximum(np.abs(self.lo), np.abs(self.hi))

    def square(self) -> Interval:
        """x², ≥ 0 always."""
        a, b = self.abs_bounds()
        return Interval(np.maximum(_down(a * a), 0.0), _up(b * b))

    def power(self, k: int) -> Interval:
        """x**k for an integer k ≥ 0."""
        if k == 0:
            return Interval.point(1.0)
        if k == 1:
            return self
        if k % 2 == 0:
            return self.square().power(k // 2)
        return self * self.power(k - 1)

    def sqrt(self) -> Interval:
        """√x of an interval with lo ≥ 0 (clipped at 0: a caller passes a sum of squares)."""
        return Interval(np.maximum(_down(np.sqrt(np.maximum(self.lo, 0.0))), 0.0), _up(np.sqrt(self.hi)))

    def width(self) -> np.ndarray:
        """hi − lo."""
        return self.hi - self.lo


def _series(s: Interval, coeffs: Sequence[tuple[int, int]]) -> Interval:
    """Σ c_j s^j for rational c_j = p/q, in Horner form."""
    acc = Interval.rational(*coeffs[-1])
    for c in reversed(coeffs[:-1]):
        acc = acc * s + Interval.rational(*c)
    return acc


_MAX_ABS = 5.0  # the series' terms decrease from the remainder on for x² < 28 (SincD); we ask |x| ≤ 5


def _check_range(x: Interval, what: str) -> None:
    _, b = x.abs_bounds()
    if np.any(b > _MAX_ABS):
        raise ValueError(f"{what} of an interval beyond |x| ≤ {_MAX_ABS}: the series remainder is not valid there")


def sinc(x: Interval) -> Interval:
    """sin(x)/x (1 at 0): 1 − s/6 + s²/120 − r with 0 ≤ r ≤ s³/5040, s = x² (alternating series)."""
    _check_range(x, "sinc")
    s = x.square()
    p = _series(s, [(1, 1), (-1, 6), (1, 120)])
    r = s.power(3) * Interval.rational(1, 5040)
    return Interval(_down(p.lo - r.hi), p.hi)


def cos(x: Interval) -> Interval:
    """cos x: 1 − s/2 + s²/24 − r with 0 ≤ r ≤ s³/720, s = x²."""
    _check_range(x, "cos")
    s = x.square()
    p = _series(s, [(1, 1), (-1, 2), (1, 24)])
    r = s.power(3) * Interval.rational(1, 720)
    return Interval(_down(p.lo - r.hi), p.hi)


def sincd(x: Interval) -> Interval:
    """d/dx (sin x / x) = x·q with q = −1/3 + s/30 − r, 0 ≤ r ≤ s²/840, s = x²."""
    _check_range(x, "SincD")
    s = x.square()
    p = _series(s, [(-1, 3), (1, 30)])
    r = s.square() * Interval.rational(1, 840)
    return x * Interval(_down(p.lo - r.hi), p.hi)


def sin(x: Interval) -> Interval:
    """sin x = x·sinc(x)."""
    return x * sinc(x)


def arb_enclosure(fn: Callable, lo: float, hi: float) -> tuple[float, float]:
    """Float bounds of an Arb function over [lo, hi] (one ulp outward of the ball's end points)."""
    from .intervals import interval

    b = fn(interval(lo, hi))
    return float(_down(np.float64(float(b.lower())))), float(_up(np.float64(float(b.upper()))))


def _number(e: sp.Expr) -> Interval:
    if e.is_Integer:
        return Interval.rational(int(e), 1)
    if e.is_Rational:
        return Interval.rational(int(e.p), int(e.q))
    if e.is_Float:
        v = np.float64(float(e))
        if sp.Rational(float(v)) == sp.Rational(e):
            return Interval(v, v)
        return Interval(_down(v), _up(v))
    raise ValueError(f"not a number the interval compiler knows: {e}")


def compile_intervals(expr: sp.Expr, symbols: Sequence[sp.Symbol]) -> Callable[[Sequence[Interval]], Interval]:
    """An interval function of ``symbols`` enclosing ``expr`` (+, ·, integer powers ≥ 0, rationals, sin, cos,
    Sinc and SincD); raises ValueError on anything else."""
    index = {s: i for s, i in zip(symbols, range(len(symbols)), strict=True)}
    unknown = expr.free_symbols - set(index)
    if unknown:
        raise ValueError(f"symbols without an interval: {sorted(map(str, unknown))}")

    def build(e: sp.Expr) -> Callable[[Sequence[Interval], dict], Interval]:
        if e.is_Symbol:
            i = index[e]
            return lambda xs, memo: xs[i]
        if e.is_Number:
            c = _number(e)
            return lambda xs, memo: c
        args = [build(a) for a in e.args]
        if e.is_Add:
            def op(xs, memo):
                acc = args[0](xs, memo)
                for a in args[1:]:
                    acc = acc + a(xs, memo)
                return acc
        elif e.is_Mul:
            def op(xs, memo):
                acc = args[0](xs, memo)
                for a in args[1:]:
                    acc = acc * a(xs, memo)
                return acc
        elif e.is_Pow:
            k = e.exp
            if not (k.is_Integer and k >= 0):
                raise ValueError(f"only integer powers ≥ 0 are compiled, got {e}")
            base = args[0]

            def op(xs, memo):
                return base(xs, memo).power(int(k))
        elif isinstance(e, Sinc):
            op = lambda xs, memo: sinc(args[0](xs, memo))  # noqa: E731
        elif isinstance(e, SincD):
            op = lambda xs, memo: sincd(args[0](xs, memo))  # noqa: E731
        elif isinstance(e, sp.sin):
            op = lambda xs, memo: sin(args[0](xs, memo))  # noqa: E731
        elif isinstance(e, sp.cos):
            op = lambda xs, memo: cos(args[0](xs, memo))  # noqa: E731
        else:
            raise ValueError(f"the interval compiler does not know {type(e).__name__}: {e}")

        def memoised(xs, memo, e=e, op=op):
            if e not in memo:
                memo[e] = op(xs, memo)
            return memo[e]
        return memoised

    root = build(sp.expand(expr))
    return lambda xs: root(list(xs), {})
