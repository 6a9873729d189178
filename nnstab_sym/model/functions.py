"""Special functions with removable singularities, kept as named SymPy functions.

The kinematic law (21) contains sin(e3)/e3 and its derivative (22) contains
(e3 cos e3 - sin e3)/e3**2.  Writing them as named functions keeps the value at
e3 = 0 exact (1 and 0) and lets the lowering emit a series branch near 0 instead
of 0/0.  ``explicit`` rewrites them into the printed quotient forms for audits.
"""

from __future__ import annotations

import numpy as np
import sympy as sp


def _evalf_quotient(f, prec):
    """Numeric value through the quotient form, with extra working precision for the
    cancellation near 0 (the value at exactly 0 is set at construction)."""
    x = f.args[0]
    if not x.is_number:
        return None
    return f.rewrite(sp.sin).evalf(prec + 60, subs=None)._eval_evalf(prec) if x != 0 else None


class Sinc(sp.Function):
    """sin(x)/x with Sinc(0) = 1."""

    nargs = 1

    @classmethod
    def eval(cls, x):
        """Sinc(0) = 1 and Sinc(−x) = Sinc(x); other arguments stay unevaluated."""
        if x.is_zero:
            return sp.S.One
        if x.could_extract_minus_sign():
            return cls(-x)

    def fdiff(self, argindex=1):
        """d/dx Sinc = SincD."""
        return SincD(self.args[0])

    def _eval_rewrite_as_sin(self, x, **kwargs):
        return sp.sin(x) / x

    def _eval_evalf(self, prec):
        return _evalf_quotient(self, prec)

    def _eval_is_real(self):
        return self.args[0].is_real


class SincD(sp.Function):
    """d/dx sin(x)/x = (x cos x - sin x)/x**2 with SincD(0) = 0 (odd)."""

    nargs = 1

    @classmethod
    def eval(cls, x):
        """SincD(0) = 0 and SincD(−x) = −SincD(x)."""
        if x.is_zero:
            return sp.S.Zero
        if x.could_extract_minus_sign():
            return -cls(-x)

    def fdiff(self, argindex=1):
        """d/dx SincD = SincDD."""
        return SincDD(self.args[0])

    def _eval_rewrite_as_sin(self, x, **kwargs):
        return (x * sp.cos(x) - sp.sin(x)) / x**2

    def _eval_evalf(self, prec):
        return _evalf_quotient(self, prec)

    def _eval_is_real(self):
        return self.args[0].is_real


class SincDD(sp.Function):
    """d²/dx² sin(x)/x = ((2 - x²) sin x - 2x cos x)/x**3 with SincDD(0) = -1/3."""

    nargs = 1

    @classmethod
    def eval(cls, x):
        """SincDD(0) = −1/3 and SincDD(−x) = SincDD(x)."""
        if x.is_zero:
            return sp.Rational(-1, 3)
        if x.could_extract_minus_sign():
            return cls(-x)

    def _eval_rewrite_as_sin(self, x, **kwargs):
        return ((2 - x**2) * sp.sin(x) - 2 * x * sp.cos(x)) / x**3

    def _eval_evalf(self, prec):
        return _evalf_quotient(self, prec)


SINC_FAMILY = (Sinc, SincD, SincDD)


def explicit(expr):
    """Rewrite the Sinc family into the quotients the paper prints."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(explicit)
    return expr.rewrite(sp.sin) if expr.has(*SINC_FAMILY) else expr


def simplify_sinc(expr):
    """Simplify through the explicit quotients; keep the result only if no e3 is left in a
    denominator (so the removable singularity stays hidden in the Sinc family)."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(simplify_sinc)
    args = {f.args[0] for f in expr.atoms(*SINC_FAMILY)}
    if not args:
        return sp.expand(sp.simplify(expr))
    e = sp.expand(sp.simplify(explicit(expr)))
    den = sp.denom(sp.together(e))
    if any(den.has(a) for a in args):
        return sp.expand(expr)
    return e


# ---------------------------------------------------------------- NumPy versions (for lambdify)
def _np_sinc(x):
    return np.sinc(np.asarray(x, dtype=float) / np.pi)


def _np_sincd(x):
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-3
    xs = np.where(small, 1.0, x)
    return np.where(small, -x / 3 + x**3 / 30, (xs * np.cos(xs) - np.sin(xs)) / xs**2)


def _np_sincdd(x):
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-3
    xs = np.where(small, 1.0, x)
    full = ((2 - xs**2) * np.sin(xs) - 2 * xs * np.cos(xs)) / xs**3
    return np.where(small, -1 / 3 + x**2 / 10, full)


#: NumPy implementations of the Sinc family, for ``sympy.lambdify(..., modules=[NUMPY_FUNCS, "numpy"])``.
NUMPY_FUNCS = {"Sinc": _np_sinc, "SincD": _np_sincd, "SincDD": _np_sincdd}
