"""Trajectory tracking on the paper's base (§3.1's reference cart (17) in general, §5's "redefining ν_c").

The reference cart (17) moves on any curve: q_r = (x_r, y_r, θ_r), ν_r = (v_r, ω_r). The error is
still (19), e_p = T_e(q_r − q), now with y_r, θ_r ≠ 0; its rate along (7) and (17) is derived here (not
typed), and is (20) with the extra ω_r:

    ė_p = [ω e2 − v_L + v_r cos e3,  −ω e1 + v_r sin e3,  ω_r − ω].

The tracking law is (21) with the reference's turn rate added (it reduces to (21) when ω_r = 0):

    ν_c = [v_r cos e3 + k1 e1,  ω_r + k2 v_r (sin e3 / e3) e2 + k3 e3],

the tracking law of Kanayama et al. (1990) — the paper's source for (19) — in the form of (21). Along
ν = ν_c, V of (60) has V̇ = −k1 k2 e1² − k3 e3² (checked by :func:`lyapunov_rate_at_nu_c`).
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from .dynamics import ReducedModel
from .error_model import T_e
from .functions import Sinc, simplify_sinc
from .kinematics import paper_model, pose, time_derivative
from .lyapunov import V

# the reference cart (17) as symbols (x_ref, ..., w_r and the rates of v_r, ω_r), the tricycle law's k_phi and L_n,
# and the built-in platforms' tracking laws: declared in platform_laws (the platforms state them; re-exported here)
from .platform_laws import (
    L_n,
    k_phi,
    omni_nu_c,
    th_ref,
    tricycle_nu_c,
    vddot_r,
    vdot_r,
    w_r,
    wddot_r,
    wdot_r,
    x_ref,
    y_ref,
)
from .symbols import e1, e2, e3, k1, k2, k3, omega, t, v_r, vL


def q_ref() -> sp.Matrix:
    """(17): the reference pose q_r = (x_r, y_r, θ_r) as symbols."""
    return sp.Matrix([x_ref, y_ref, th_ref])


def e_p() -> sp.Matrix:
    """(19) for a general reference: e_p = T_e(q_r − q)."""
    return T_e() * (q_ref() - pose())


@cache
def ep_dot() -> sp.Matrix:
    """ė_p along q̇ = Sν (7) of the paper's base and the reference cart (17), in the errors e1, e2, e3."""
    return planar_error_rate(paper_model())


def nu_c() -> sp.Matrix:
    """The tracking law: (21) with ω_r added to its second row."""
    return sp.Matrix([v_r * sp.cos(e3) + k1 * e1, w_r + k2 * v_r * Sinc(e3) * e2 + k3 * e3])


def nu_c_dot(ep_rate: sp.Matrix) -> sp.Matrix:
    """ν̇_c by the chain rule, as (22): ∂ν_c/∂(v_r, ω_r)·(v̇_r, ω̇_r) + ∂ν_c/∂e_p · ė_p."""
    return law_rate(nu_c(), ep_rate)


def lyapunov_rate_at_nu_c() -> sp.Expr:
    """V̇ of (60) along ė_p with ν = ν_c (perfect velocity tracking): −k1 k2 e1² − k3 e3²."""
    rate = ep_dot().subs({vL: nu_c()[0], omega: nu_c()[1]})
    grad = sp.Matrix([V()]).jacobian([e1, e2, e3])
    return simplify_sinc((grad * rate)[0])


def planar_error_rate(model: ReducedModel) -> sp.Matrix:
    """ė_p of e_p = T_e(q_r − q) (19) for any planar platform whose q starts with (x, y, θ), along
    q̇ = S(q)ν (7) of its derived model and the reference cart (17), in the errors e1, e2, e3."""
    q = model.platform.q
    px, py, pth = q[:3]
    c, s = sp.cos(pth), sp.sin(pth)
    err = sp.Matrix([[c, s, 0], [-s, c, 0], [0, 0, 1]]) * (q_ref() - sp.Matrix([px, py, pth]))
    rates = dict(zip(q, model.qdot, strict=True))
    rates |= {x_ref: v_r * sp.cos(th_ref), y_ref: v_r * sp.sin(th_ref), th_ref: w_r}
    raw = time_derivative(err, rates)
    back = {x_ref: px + c * e1 - s * e2, y_ref: py + s * e1 + c * e2, th_ref: pth + e3}
    return raw.subs(back).applyfunc(lambda v: sp.simplify(sp.expand_trig(sp.expand(v))))


def omni_lyapunov_rate() -> sp.Expr:
    """V̇ of V = ½(e1² + e2² + e3²) along the omnidirectional base's derived ė_p (:func:`planar_error_rate` of its
    reduced model) with ν = ν_c of :func:`omni_nu_c` (perfect velocity tracking): −k1 e1² − k2 e2² − k3 e3²."""
    from .dynamics import derive
    from .platforms import get_platform

    model = derive(get_platform("omni"))
    rate = planar_error_rate(model).subs(dict(zip(model.platform.nu, omni_nu_c(), strict=True)))
    grad = sp.Matrix([[e1, e2, e3]])
    return sp.expand(sp.simplify((grad * rate)[0]))


def law_rate(nu_c: sp.Matrix, ep_rate: sp.Matrix, rates: dict[sp.Symbol, sp.Expr] | None = None) -> sp.Matrix:
    """ν̇_c of a tracking law ν_c(e_p, v_r, ω_r) by the chain rule along ė_p and (v̇_r, ω̇_r); a law that also
    uses v̇_r, ω̇_r gets their rates v̈_r, ω̈_r, and one that uses other states (the tricycle's steering angle)
    gets theirs from `rates` (symbol -> its rate)."""
    out = nu_c.diff(v_r) * vdot_r + nu_c.diff(w_r) * wdot_r + nu_c.jacobian([e1, e2, e3]) * ep_rate
    for sym, rate in ({vdot_r: vddot_r, wdot_r: wddot_r} | dict(rates or {})).items():
        if nu_c.has(sym):
            out += nu_c.diff(sym) * rate
    return out


REFERENCE_SYMBOLS = (x_ref, y_ref, th_ref, v_r, w_r, vdot_r, wdot_r, vddot_r, wddot_r)
"""The reference's symbols that a concrete reference replaces by functions of t."""

__all__ = ["L_n", "REFERENCE_SYMBOLS", "e_p", "ep_dot", "k_phi", "law_rate", "lyapunov_rate_at_nu_c", "nu_c",
           "nu_c_dot", "omni_lyapunov_rate", "omni_nu_c", "planar_error_rate", "q_ref", "t", "tricycle_nu_c"]
