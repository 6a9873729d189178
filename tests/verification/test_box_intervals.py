"""The vectorised interval arithmetic encloses the true values (issue #27: a certified number is checked soundly)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from flint import arb, ctx

from nnstab_sym.model.functions import Sinc, SincD
from nnstab_sym.verification import box_intervals as bi


def _boxes(rng, n, lo=-4.9, hi=4.9, width=1.0):
    a = rng.uniform(lo, hi, n)
    w = rng.uniform(0, width, n) * rng.integers(0, 2, n)  # half of them points
    return np.minimum(a, a + w), np.minimum(a + w, hi)


def _sinc(x):
    return np.where(x == 0, 1.0, np.sin(x) / np.where(x == 0, 1, x))


def _sincd(x):
    """(x cos x − sin x)/x² from Arb (the float formula cancels near 0)."""
    def one(v):
        if v == 0:
            return 0.0
        a = arb(v)
        return float(((a * a.cos() - a.sin()) / (a * a)).mid())
    old = ctx.prec
    ctx.prec = 200
    try:
        return np.vectorize(one)(x)
    finally:
        ctx.prec = old


@pytest.mark.parametrize("name, fn, ref", [("sinc", bi.sinc, _sinc), ("sincd", bi.sincd, _sincd),
                                           ("cos", bi.cos, np.cos), ("sin", bi.sin, np.sin)])
def test_elementary_enclosures_hold_the_values(name, fn, ref):
    """At 20 points of each of 2000 seeded boxes (half of them points), the value is inside the enclosure, with
    a 1e-15 allowance for the float reference only."""
    rng = np.random.default_rng(1)
    lo, hi = _boxes(rng, 2000)
    iv = fn(bi.Interval(lo, hi))
    assert np.all(iv.lo <= iv.hi)
    for _ in range(20):
        x = lo + rng.uniform(0, 1, lo.shape) * (hi - lo)
        v = ref(x)
        assert np.all(iv.lo <= v + 1e-15) and np.all(v - 1e-15 <= iv.hi), name


def test_point_enclosures_hold_the_arb_values():
    """At points, the enclosure holds Arb's value (a rigorous reference): the remainder term matters, since
    dropping it (a mutant) leaves 1 − s/6 + s²/120 ≥ sinc above the true value."""
    for x in (0.3, 1.0, 2.5, 4.9, -3.1):
        iv = bi.sinc(bi.Interval.point(x))
        assert iv.lo <= float(arb(x).sinc().lower()) and float(arb(x).sinc().upper()) <= iv.hi, x
        iv = bi.cos(bi.Interval.point(x))
        assert iv.lo <= float(arb(x).cos().lower()) and float(arb(x).cos().upper()) <= iv.hi, x
    x = 2.5
    s = x * x
    no_remainder = 1 - s / 6 + s * s / 120
    assert no_remainder > float(arb(x).sinc().upper())  # what the test catches if the remainder is dropped


def test_compiled_expression_encloses_and_refuses_what_it_does_not_know():
    x, y = sp.symbols("x y", real=True)
    e = x**2 * y - sp.Rational(1, 3) * x * Sinc(y) + 7 * SincD(x) * y**3 + sp.cos(x * y)
    f = bi.compile_intervals(e, (x, y))
    num = sp.lambdify((x, y), e.xreplace({}).replace(Sinc, lambda a: sp.sin(a) / a)
                      .replace(SincD, lambda a: (a * sp.cos(a) - sp.sin(a)) / a**2), "numpy")
    rng = np.random.default_rng(2)
    xl, xh = _boxes(rng, 500, -2, 2, 0.5)
    yl, yh = _boxes(rng, 500, 0.1, 2, 0.5)
    iv = f([bi.Interval(xl, xh), bi.Interval(yl, yh)])
    for _ in range(20):
        px = xl + rng.uniform(0, 1, xl.shape) * (xh - xl)
        py = yl + rng.uniform(0, 1, yl.shape) * (yh - yl)
        px = np.where(px == 0, 1e-9, px)
        v = num(px, py)
        assert np.all(iv.lo <= v + 1e-12) and np.all(v - 1e-12 <= iv.hi)
    with pytest.raises(ValueError, match="does not know"):
        bi.compile_intervals(sp.exp(x), (x,))
    with pytest.raises(ValueError, match="beyond"):
        bi.sinc(bi.Interval.point(5.5))


def test_outward_rounding():
    """1/10 is not a float: its interval has two different ends around it, and a sum is widened outward."""
    tenth = bi.Interval.rational(1, 10)
    assert tenth.lo < 0.1 < tenth.hi or (tenth.lo < tenth.hi and tenth.lo <= 0.1 <= tenth.hi)
    s = bi.Interval.point(0.1) + bi.Interval.point(0.2)
    assert s.lo < 0.1 + 0.2 < s.hi
