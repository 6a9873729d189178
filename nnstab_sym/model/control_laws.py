"""Kinematic control law (21)–(23) and torque law (36), (41) (paper §3.1, §3.3)."""

from __future__ import annotations

import sympy as sp

from .functions import Sinc
from .symbols import e1, e2, e3, k1, k2, k3, k5, t, v_r, vdot_r, x_r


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


def g_switch(ep_norm: sp.Expr, eps: sp.Expr) -> sp.Expr:
    """(23c): g = sin t while ‖e_p‖ ≥ ε, else 0."""
    return sp.Piecewise((sp.sin(t), ep_norm >= eps), (0, True))


def smooth_step(u: sp.Expr) -> sp.Expr:
    """The C¹ smooth step h(u): 0 for u ≤ 0, 3u² − 2u³ on (0, 1), 1 for u ≥ 1 (h' = 0 at both ends)."""
    return sp.Piecewise((0, u <= 0), (3 * u**2 - 2 * u**3, u < 1), (1, True))


def g_blend(ep_norm: sp.Expr, eps: sp.Expr, width: sp.Expr) -> sp.Expr:
    """(23c) blended (not in the paper): g = h((‖e_p‖ − ε + w)/w)·sin t with the C¹ smooth step h over the width
    w: sin t where ‖e_p‖ ≥ ε (as (23c)), 0 where ‖e_p‖ ≤ ε − w, so that ν_c of (21) is C¹ (Assumption 3)."""
    return smooth_step((ep_norm - eps + width) / width) * sp.sin(t)


def g_blend_dot(ep_norm: sp.Expr, ep_norm_dot: sp.Expr, eps: sp.Expr, width: sp.Expr) -> sp.Expr:
    """ġ of :func:`g_blend` along a motion: h'(u)·(d‖e_p‖/dt)/w·sin t + h(u)·cos t."""
    u = sp.Symbol("u_blend", real=True)
    h = smooth_step(u)
    at = {u: (ep_norm - eps + width) / width}
    return (sp.diff(h, u).xreplace(at) * ep_norm_dot / width * sp.sin(t) + h.xreplace(at) * sp.cos(t))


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
