"""Symbolic norms used by the printed and the derived forms alike."""

from __future__ import annotations

import sympy as sp


def vec_norm(v: sp.Matrix) -> sp.Expr:
    """Euclidean norm ‖v‖₂."""
    return sp.sqrt(sum(c**2 for c in v))


def spectral_norm(M: sp.Matrix) -> sp.Expr:
    """‖M‖₂ = largest singular value."""
    return sp.Max(*[sp.sqrt(ev) for ev in (M.T * M).eigenvals()])


def lambda_min(M: sp.Matrix) -> sp.Expr:
    """The smallest eigenvalue of a symmetric 2×2 (or diagonal) symbolic matrix, in closed form."""
    return sp.Min(*M.eigenvals())
