"""Kinematic control law (21)–(23) and torque law (36), (41) (paper §3.1, §3.3)."""

from __future__ import annotations

import sympy as sp

from .functions import Sinc
from .symbols import e1, e2, e3, k1, k2, k3, k5, v_r, vdot_r, x_r


def errors() -> sp.Matrix:
    """e_p = (e1, e2, e3) of (19) as symbols."""
    return sp.Matrix([e1, e2, e3])


def nu_c() -> sp.Matrix:
    """(21): ν_c = f_c(e_p, v_r, K); sin e3/e3 as Sinc (value 1 at e3 = 0)."""
    return sp.Matrix([v_r * sp.cos(e3) + k1 * e1, k2 * v_r * Sinc(e3) * e2 + k3 * e3])


def nu_c_dot(ep_dot: sp.Matrix) -> sp.Matrix:
    """(22) by the chain rule: ∂ν_c/∂v_r · v̇_r + ∂ν_c/∂e_p · ė_p."""
    f = nu_c()
    return f.diff(v_r) * vdot_r + f.jacobian(errors()) * ep_dot


def v_ref(g: sp.Expr) -> sp.Expr:
    """(23a): v_r = −k5 x_r + g(e_p, t)."""
    return -k5 * x_r + g


def v_ref_dot(g_dot: sp.Expr) -> sp.Expr:
    """v̇_r along (23b): −k5 ẋ_r + ġ with ẋ_r = v_r (18)."""
    return -k5 * v_r + g_dot


def robustifying_term(Z_hat_norm: sp.Expr, ec: sp.Matrix) -> sp.Matrix:
    """(41): γ = −K_z(‖Ẑ‖_F + Z_M) e_c − e_c."""
    from .symbols import Z_M, K_z

    return -K_z * (Z_hat_norm + Z_M) * ec - ec
