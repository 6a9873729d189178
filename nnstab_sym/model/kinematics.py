"""Steering system (4)/(6)–(7) of the paper's base, taken from the derived model."""

from __future__ import annotations

from functools import cache

import sympy as sp

from .dynamics import ReducedModel, derive
from .platforms import differential_drive
from .symbols import omega, theta, vL, x, y


@cache
def paper_model() -> ReducedModel:
    """The derived reduced model of the differential-drive base (d symbolic)."""
    return derive(differential_drive())


def pose() -> sp.Matrix:
    """The pose q = (x, y, θ) of Fig. 1 as a column."""
    return sp.Matrix([x, y, theta])


def velocity() -> sp.Matrix:
    """The reduced velocities ν = (v_L, ω) of (6) as a column."""
    return sp.Matrix([vL, omega])


def qdot(nu: sp.Matrix | None = None) -> sp.Matrix:
    """q̇ = S(q)ν (7) with the derived S; ν defaults to (v_L, ω)."""
    S = paper_model().S
    return S * (velocity() if nu is None else nu)


def time_derivative(expr, rates: dict[sp.Symbol, sp.Expr]):
    """d/dt of expr along the given rates of its symbols (chain rule)."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: time_derivative(e, rates))
    return sum((sp.diff(expr, s) * r for s, r in rates.items()), sp.S.Zero)
