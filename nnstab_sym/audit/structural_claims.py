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
    box = {"angles": p.angles, "ranges": dict(p.ranges)}
    ranged = {str(s): (float(lo), float(hi)) for s, (lo, hi) in p.ranges.items()}  # sampled in their ranges
    on = f" for every {p.domain_text()}" if p.ranges else ""  # the domain the claims are stated on
    every_q = f"for every {p.domain_text()}" if p.ranges else "for every q"
    all_q = f"for all {p.domain_text()}" if p.ranges else "for all q"
    q_set = p.domain_text() if p.ranges else "q arbitrary"
    pre = p.name
    return [
        Claim(f"{pre}.M-spd", ("1",), f"M(q) = ∂²T/∂q̇² is symmetric positive definite{on}", "spd",
              {"matrix": model.M, **box}, domain=ranged),
        Claim(f"{pre}.S-annihilates-A", ("3",), "Sᵀ(q)Aᵀ(q) = 0", "zero",
              {"expr": model.S.T * p.A.T if p.A.rows else sp.zeros(model.S.cols, 1)}, domain=ranged),
        Claim(f"{pre}.S-basis", ("3", "4"), f"S(q) is smooth and of full rank n − m {every_q}", "basis",
              {"matrix": model.S, **box}, domain=ranged),
        Claim(f"{pre}.reduced-model", ("7", "8", "9"),
              "Sᵀ·(1) with q̈ = Sν̇ + Ṡν is M̄ν̇ + V̄_mν + F̄ + τ̄_d − B̄τ; the constraint force SᵀAᵀλ drops out",
              "identity", {"lhs": model.S.T * eq1, "rhs": model.reduced_residual(nu_dot, tau)}, domain=ranged),
        Claim(f"{pre}.Mbar-symmetric", ("9",), "M̄ = SᵀMS is symmetric", "symmetric", {"matrix": model.Mbar},
              domain=ranged),
        Claim(f"{pre}.Mbar-spd", ("9",), f"M̄ = SᵀMS is positive definite{on}", "spd",
              {"matrix": model.Mbar, **box}, domain=ranged),
        Claim(f"{pre}.skew", ("§2.2",), "dM̄/dt − 2V̄_m is skew-symmetric", "skew",
              {"matrix": model.Mbar_dot - 2 * model.Vbar}, domain=ranged),
        Claim(f"{pre}.Bbar-invertible", ("9",), f"B̄ = SᵀB is square and invertible{on}", "invertible",
              {"matrix": model.Bbar, **box}, domain=ranged),
        Claim(f"{pre}.Mbar-bounded", ("§2.2",), f"M̄(q) is bounded {all_q}", "bounded",
              {"matrix": model.Mbar, "coordinates": p.q, **box}, domain=ranged),
        Claim(f"{pre}.Vbar-bounded", ("§2.2",), f"‖V̄_m(q, q̇)‖ is bounded on {{{q_set}, ‖ν‖ ≤ ν_max}}",
              "bounded", {"matrix": model.Vbar, "coordinates": p.q, "velocities": p.nu, **box},
              domain=ranged | {str(v): (-2.0, 2.0) for v in p.nu}),
    ]
