"""Posture error (19)–(20), velocity error (24)/(52) and the closed loop (58)–(59) (§3.1, §3.4)."""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..cache import on_disk
from . import control_laws as cl
from .kinematics import pose, qdot, time_derivative, velocity
from .symbols import e1, e2, e3, e4, e5, omega, theta, v_r, vL, x, x_r, y


def T_e() -> sp.Matrix:
    """(19): rotation into the frame of the platform."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def q_ref() -> sp.Matrix:
    """(18): the reference cart moves on the x-axis, q_r = [x_r 0 0]."""
    return sp.Matrix([x_r, 0, 0])


def e_p() -> sp.Matrix:
    """(19): e_p = T_e (q_r − q)."""
    return T_e() * (q_ref() - pose())


@cache
def pose_from_errors() -> dict[sp.Symbol, sp.Expr]:
    """Invert (19) for (x, y, θ) given (e1, e2, e3, x_r)."""
    th = -e3
    c, s = sp.cos(th), sp.sin(th)
    dx, dy = c * e1 - s * e2, s * e1 + c * e2  # T_e^T restricted to the plane
    return {x: x_r - dx, y: -dy, theta: th}


def in_errors(expr):
    """Rewrite an expression in the pose (x, y, θ) and x_r into the errors e1, e2, e3 of (19), simplified."""
    return sp.simplify(expr.subs(pose_from_errors()))


@cache
@on_disk("error_model.ep_dot")
def ep_dot() -> sp.Matrix:
    """(20): ė_p along q̇ = Sν (7) and ẋ_r = v_r (18), expressed in the errors."""
    rates = dict(zip(pose(), qdot(), strict=True)) | {x_r: v_r}
    return in_errors(time_derivative(e_p(), rates)).applyfunc(sp.trigsimp)


def e_c() -> sp.Matrix:
    """(24)/(52): e_c = ν_c − ν."""
    return cl.nu_c() - velocity()


def velocity_error() -> sp.Matrix:
    """e_c = (e4, e5) of (24)/(52) as symbols."""
    return sp.Matrix([e4, e5])


def nu_closed_loop() -> sp.Matrix:
    """ν = ν_c − e_c, from (24)."""
    return cl.nu_c() - velocity_error()


@cache
def qdot_closed_loop() -> sp.Matrix:
    """(58): q̇ = S(ν_c − e_c), with ν_c kept as the symbols ν_c1, ν_c2."""
    nc = sp.Matrix(sp.symbols("nu_c1 nu_c2", real=True))
    return qdot(nc - velocity_error())


@cache
def ep_dot_closed_loop() -> sp.Matrix:
    """(59): (20) with ν = ν_c − e_c."""
    sub = dict(zip((vL, omega), nu_closed_loop(), strict=True))
    return sp.expand(ep_dot().subs(sub))


@cache
def nu_c_dot_closed_loop() -> sp.Matrix:
    """(22) along the motion: ė_p from (20) with the measured ν (the NN input (27))."""
    return cl.nu_c_dot(ep_dot())
