"""Structural claims of §2.2 about a derived ReducedModel, as data."""

from __future__ import annotations

import sympy as sp

from ..model.dynamics import ReducedModel
from .claims import Claim


def structural_claims(model: ReducedModel) -> list[Claim]:
    """The structural claims of §2.2 for a derived model: SᵀAᵀ = 0, S a basis, M ≻ 0, the reduced model, M̄ symmetric
    and ≻ 0, dM̄/dt − 2V̄_m skew, B̄ invertible, M̄ and V̄_m bounded."""
    p = model.platform
    nu_dot = sp.Matrix(sp.symbols(f"nudot1:{len(p.nu) + 1}", real=True))
    tau = sp.Matrix(p.tau)
    lam = sp.Matrix(sp.symbols(f"lambda1:{p.A.rows + 1}", real=True)) if p.A.rows else sp.zeros(0, 1)
    eq1 = model.lagrange_residual(nu_dot, tau, lam)  # (1) on the motion (4), with the constraint forces
    box = {"angles": p.angles}
    pre = p.name
    return [
        Claim(f"{pre}.M-spd", ("1",), "M(q) = ∂²T/∂q̇² is symmetric positive definite", "spd",
              {"matrix": model.M, **box}),
        Claim(f"{pre}.S-annihilates-A", ("3",), "Sᵀ(q)Aᵀ(q) = 0", "zero",
              {"expr": model.S.T * p.A.T if p.A.rows else sp.zeros(model.S.cols, 1)}),
        Claim(f"{pre}.S-basis", ("3", "4"), "S(q) is smooth and of full rank n − m for every q", "basis",
              {"matrix": model.S, **box}),
        Claim(f"{pre}.reduced-model", ("7", "8", "9"),
              "Sᵀ·(1) with q̈ = Sν̇ + Ṡν is M̄ν̇ + V̄_mν + F̄ + τ̄_d − B̄τ; the constraint force SᵀAᵀλ drops out",
              "identity", {"lhs": model.S.T * eq1, "rhs": model.reduced_residual(nu_dot, tau)}),
        Claim(f"{pre}.Mbar-symmetric", ("9",), "M̄ = SᵀMS is symmetric", "symmetric", {"matrix": model.Mbar}),
        Claim(f"{pre}.Mbar-spd", ("9",), "M̄ = SᵀMS is positive definite", "spd", {"matrix": model.Mbar, **box}),
        Claim(f"{pre}.skew", ("§2.2",), "dM̄/dt − 2V̄_m is skew-symmetric", "skew",
              {"matrix": model.Mbar_dot - 2 * model.Vbar}),
        Claim(f"{pre}.Bbar-invertible", ("9",), "B̄ = SᵀB is square and invertible", "invertible",
              {"matrix": model.Bbar, **box}),
        Claim(f"{pre}.Mbar-bounded", ("§2.2",), "M̄(q) is bounded for all q", "bounded",
              {"matrix": model.Mbar, "coordinates": p.q, **box}),
        Claim(f"{pre}.Vbar-bounded", ("§2.2",), "‖V̄_m(q, q̇)‖ is bounded on {q arbitrary, ‖ν‖ ≤ ν_max}",
              "bounded", {"matrix": model.Vbar, "coordinates": p.q, "velocities": p.nu, **box},
              domain={str(v): (-2.0, 2.0) for v in p.nu}),
    ]
