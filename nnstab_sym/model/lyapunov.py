"""Lyapunov functions and their derivatives: (45)–(47), (53)–(57) and (60)–(67)."""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..cache import on_disk
from .error_model import ep_dot, ep_dot_closed_loop, nu_closed_loop, velocity_error
from .functions import simplify_sinc
from .matrix_norms import lambda_min, spectral_norm, vec_norm
from .symbols import Z_M, e1, e2, e3, e4, e5, k1, k2, k3, k5, kappa, omega, vL

# norms and constants of the proof: r_13 = ‖e13‖, r_c = ‖e_c‖, z = ‖Z̃‖_F
r13, r_c, z = sp.symbols("r_13 r_c z", nonnegative=True)
K4min, C0, C1 = sp.symbols("K_4min C_0 C_1", positive=True)


def V() -> sp.Expr:
    """(60), and the kinematic part of (45)."""
    return k2 / 2 * (e1**2 + e2**2) + e3**2 / 2


def V_dot(ep_rate: sp.Matrix) -> sp.Expr:
    """(47)/(61): V̇ = ∇V · ė_p."""
    return (sp.Matrix([V()]).jacobian([e1, e2, e3]) * ep_rate)[0]


@cache
@on_disk("lyapunov.V_dot_closed_loop")
def V_dot_closed_loop() -> sp.Expr:
    """(62): V̇ along (59), simplified."""
    return simplify_sinc(V_dot(ep_dot_closed_loop()))


def e13() -> sp.Matrix:
    """e13 = (e1, e3), the errors that (63)–(67) bound."""
    return sp.Matrix([e1, e3])


@cache
@on_disk("lyapunov.Q_P")
def Q_P() -> tuple[sp.Matrix, sp.Matrix]:
    """(63): read Q and P off (62) as V̇ = −e13ᵀQe13 + e13ᵀPe_c (coefficients, not typed)."""
    vd = V_dot_closed_loop()
    Q = -sp.hessian(vd, list(e13())) / 2
    P = sp.Matrix(2, 2, lambda i, j: sp.diff(vd, e13()[i], velocity_error()[j]))
    return Q.applyfunc(sp.simplify), P.applyfunc(sp.simplify)


def lambda_min_Q() -> sp.Expr:
    """λ_min(Q) of (64) for the Q read off (62)–(63), in the gains."""
    return lambda_min(Q_P()[0])


def norm2_P() -> sp.Expr:
    """‖P‖₂ of (65) (spectral norm) for the P read off (62)–(63)."""
    return spectral_norm(Q_P()[1])


def bound_65() -> sp.Expr:
    """(64) applied to (63): −e13ᵀQe13 + ‖e13‖‖P‖₂‖e_c‖."""
    Q, _ = Q_P()
    return (-e13().T * Q * e13())[0] + vec_norm(e13()) * norm2_P() * vec_norm(velocity_error())


def bound_66(r: sp.Expr = r13, rc: sp.Expr = r_c) -> sp.Expr:
    """Rayleigh: −e13ᵀQe13 ≤ −λ_min(Q)‖e13‖², so V̇ ≤ −λ_min‖e13‖² + ‖e13‖‖P‖‖e_c‖."""
    return -lambda_min_Q() * r**2 + r * norm2_P() * rc


def b13() -> sp.Expr:
    """(67): the positive root of (66) in ‖e13‖."""
    roots = [s for s in sp.solve(sp.Eq(bound_66(), 0), r13) if s != 0]
    (root,) = roots
    return sp.simplify(root)


# ---------------------------------------------------------------- Theorem 1 (53)-(57)
def kinematic_53() -> sp.Expr:
    """First terms of (53): ∇V·ė_p with (20) in (v_L, ω), minus e_cᵀe_c."""
    ec = velocity_error()
    return sp.expand(V_dot(ep_dot()) - (ec.T * ec)[0])


@cache
@on_disk("lyapunov.kinematic_54")
def kinematic_54() -> sp.Expr:
    """(53) with (52) substituted: v_L = ν_c1 − e4, ω = ν_c2 − e5."""
    sub = dict(zip((vL, omega), nu_closed_loop(), strict=True))
    return simplify_sinc(kinematic_53().subs(sub))


def quadratic_variables() -> list[sp.Symbol]:
    """The variables (e1, e4, e3, e5) of (54)'s quadratic part, in the order of its Hessian."""
    return [e1, e4, e3, e5]


def hessian_54() -> sp.Matrix:
    """The Hessian of (54)'s first four terms in (e1, e4, e3, e5): a constant matrix in the gains."""
    return sp.hessian(kinematic_54(), quadratic_variables())


def negative_definite_conditions() -> list[sp.Expr]:
    """Exact gain conditions for (54)'s first four terms to be a negative definite form:
    Sylvester on −H; factors already positive under K > 0 are dropped. Each returned
    expression must be > 0."""
    return list(_negative_definite_conditions())


@cache
@on_disk("lyapunov.negative_definite_conditions")
def _negative_definite_conditions() -> tuple[sp.Expr, ...]:
    H = -hessian_54()
    conds: list[sp.Expr] = []
    for k in range(1, H.rows + 1):
        minor = sp.factor(H[:k, :k].det())
        _, factors = sp.factor_list(minor)
        for f, _mult in factors:
            if f.is_positive or f.has(e1, e2, e3):
                continue
            f = sp.simplify(f / sp.Poly(f, *sorted(f.free_symbols, key=str)).LC()) if f.free_symbols else f
            if not any(sp.simplify(f - c) == 0 for c in conds):
                conds.append(f)
    return tuple(conds)


def gains() -> tuple[sp.Symbol, ...]:
    """The kinematic gains K = (k1, k2, k3, k5) of Assumption 4."""
    return (k1, k2, k3, k5)


# (55)-(57): the term in braces, its completed square, and the radii b_c, b_z
def brace_55() -> sp.Expr:
    """The term in braces of (55): K4min‖e_c‖ + κ‖Z̃‖(‖Z̃‖ − Z_M) − C0 − C1‖Z̃‖."""
    return K4min * r_c + kappa * z * (z - Z_M) - C0 - C1 * z


def C3() -> sp.Expr:
    """C3 = (Z_M + C1/κ)/2 of (56), where the completed square of (55) is least."""
    return (Z_M + C1 / kappa) / 2


def completed_square_55() -> sp.Expr:
    """(55)'s brace with the square in ‖Z̃‖ completed around C3."""
    return K4min * r_c + kappa * (z - C3()) ** 2 - C0 - kappa * C3() ** 2


def b_c() -> sp.Expr:
    """(56): ‖e_c‖ at which the completed square is positive for every z (worst z = C3)."""
    (root,) = sp.solve(sp.Eq(completed_square_55().subs(z, C3()), 0), r_c)
    return sp.simplify(root)


def b_z() -> sp.Expr:
    """(57): the larger root in z of the completed square at ‖e_c‖ = 0."""
    roots = sp.solve(sp.Eq(completed_square_55().subs(r_c, 0), 0), z)
    return max(roots, key=lambda s: float(s.subs({C0: 1, C1: 1, kappa: 1, Z_M: 1})))
