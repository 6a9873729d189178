"""Chained form (68)–(69), its input transformation, and the ρ-exponential law (70)–(71) (§3.5)."""

from __future__ import annotations

from functools import cache

import sympy as sp

from .kinematics import pose, qdot, time_derivative
from .symbols import eta1, eta2, eta3, nu1, nu2, omega, t, theta, vL, x, y

lam = sp.Symbol("lambda", positive=True)


def eta() -> sp.Matrix:
    """(68): the chained-form coordinates η = (η1, η2, η3) as functions of the pose."""
    return sp.Matrix([eta1, eta2, eta3])


def eta_of_pose() -> sp.Matrix:
    """(68)."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, s, 0], [0, 0, 1], [s, -c, 0]]) * pose()


@cache
def pose_of_eta() -> dict[sp.Symbol, sp.Expr]:
    """Inverse of (68): θ = η2, (x, y) rotated back from (η1, η3)."""
    c, s = sp.cos(eta2), sp.sin(eta2)
    return {theta: eta2, x: eta1 * c + eta3 * s, y: eta1 * s - eta3 * c}


@cache
def eta_dot() -> sp.Matrix:
    """η̇ along (6), in the η coordinates and (v_L, ω)."""
    rates = dict(zip(pose(), qdot(), strict=True))
    return sp.simplify(time_derivative(eta_of_pose(), rates).subs(pose_of_eta()))


@cache
def input_transform() -> dict[sp.Symbol, sp.Expr]:
    """(v_L, ω) in terms of the chained inputs: ν1 := η̇1, ν2 := η̇2 solved for (v_L, ω)."""
    (sol,) = sp.solve([sp.Eq(nu1, eta_dot()[0]), sp.Eq(nu2, eta_dot()[1])], [vL, omega], dict=True)
    return sol


@cache
def chained_system() -> sp.Matrix:
    """(69) as derived: η̇ with (v_L, ω) from the input transformation."""
    return sp.simplify(eta_dot().subs(input_transform()))


def rho() -> sp.Expr:
    """(71): ρ(η) = (η1⁴ + η2⁴ + η3²)^{1/4}."""
    return (eta1**4 + eta2**4 + eta3**2) ** sp.Rational(1, 4)


def nu_c_chained() -> sp.Matrix:
    """(70): the ρ-exponential law in the chained inputs (undefined at η = 0, extended by 0)."""
    r = rho()
    return sp.Matrix([-eta1 + eta3 / r * sp.cos(t), -eta2 - eta3**2 / r**3 * sp.sin(t)])


def robot_velocity_law() -> sp.Matrix:
    """(70) as robot velocities (v_L, ω) via the input transformation."""
    sub = dict(zip((nu1, nu2), nu_c_chained(), strict=True))
    return sp.Matrix([input_transform()[vL], input_transform()[omega]]).subs(sub)


def dilate(expr, factor: sp.Expr = lam):
    """δ_λ(η) = (λη1, λη2, λ²η3)."""
    return expr.subs({eta1: factor * eta1, eta2: factor * eta2, eta3: factor**2 * eta3}, simultaneous=True)


def eta_in_pose() -> dict[sp.Symbol, sp.Expr]:
    """η as functions of the pose, (68)."""
    return dict(zip(eta(), eta_of_pose(), strict=True))
