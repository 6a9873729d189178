"""The tracking laws ν_c that the built-in platforms other than the paper's base state (their declarations in
:mod:`~nnstab_sym.model.platforms` set ``tracking_law`` to these, as a platform file states its own), and the
reference cart's symbols they read (re-exported by :mod:`~nnstab_sym.model.tracking`, which derives their
properties). Apart from the platforms and the derivations so that a platform can state its law without an import
cycle.
"""

from __future__ import annotations

import sympy as sp

from .functions import Sinc
from .symbols import e1, e2, e3, k1, k2, k3, v_r

# the reference cart (17) as symbols: pose and velocities, and the velocities' rates (first and second)
x_ref, y_ref, th_ref = sp.symbols("x_ref y_ref theta_ref", real=True)
w_r = sp.Symbol("omega_r", real=True)
vdot_r, wdot_r = sp.symbols(r"\dot{v}_r \dot{\omega}_r", real=True)
vddot_r, wddot_r = sp.symbols(r"\ddot{v}_r \ddot{\omega}_r", real=True)
#: the tricycle law's steering-angle feedback gain, and the controller's nominal wheelbase L_n
k_phi = sp.Symbol("k_phi", positive=True)
L_n = sp.Symbol("L_n", positive=True)


def omni_nu_c() -> sp.Matrix:
    """A tracking law for the omnidirectional base (body velocities v_x, v_y, ω): the reference's
    velocity in the body frame plus proportional feedback on the body-frame error,
    ν_c = [v_r cos e3 + k1 e1,  v_r sin e3 + k2 e2,  ω_r + k3 e3]. Along ν = ν_c, V = ½‖e_p‖² has
    V̇ = −k1 e1² − k2 e2² − k3 e3² (checked in the tests)."""
    return sp.Matrix([v_r * sp.cos(e3) + k1 * e1, v_r * sp.sin(e3) + k2 * e2, w_r + k3 * e3])


def tricycle_nu_c(phi: sp.Symbol) -> sp.Matrix:
    """A tracking law for the front-wheel driven and steered tricycle (ν = (v_f, ς): front-wheel speed, steering
    rate; rear-axle midpoint as reference, wheelbase L): a cascade around published parts, no closed-loop proof
    claimed. The rear axle, a unicycle (v = v_f cos φ, ω = v_f sin φ / L), is asked for the velocities of the
    tracking law (Kanayama et al. 1990; the paper's (21) with ω_r) v_d = v_r cos e3 + k1 e1,
    ω_d = ω_r + k2 v_r (sin e3/e3) e2 + k3 e3, realised through the front-wheel-drive car geometry (De Luca,
    Oriolo & Samson 1998): the steering angle φ_d = atan2(L ω_d, v_d) and, at the actual φ, the front speed of
    least squares v_fc = v_d cos φ + L ω_d sin φ (= √(v_d² + L²ω_d²) at φ = φ_d); the steering rate
    ς_c = φ̇_d + k_φ(φ_d − φ), with φ̇_d along the rear axle's desired motion (so that ν_c does not depend on
    the measured ν). L is the controller's nominal L_n."""
    v_d = v_r * sp.cos(e3) + k1 * e1
    w_d = w_r + k2 * v_r * Sinc(e3) * e2 + k3 * e3
    phi_d = sp.atan2(L_n * w_d, v_d)
    desired = sp.Matrix([w_d * e2 - v_d + v_r * sp.cos(e3), -w_d * e1 + v_r * sp.sin(e3), w_r - w_d])  # (20) + ω_r
    phi_d_dot = (sp.Matrix([phi_d]).jacobian([e1, e2, e3]) * desired)[0] + phi_d.diff(v_r) * vdot_r \
        + phi_d.diff(w_r) * wdot_r
    return sp.Matrix([v_d * sp.cos(phi) + L_n * w_d * sp.sin(phi), phi_d_dot + k_phi * (phi_d - phi)])


__all__ = ["L_n", "k_phi", "omni_nu_c", "th_ref", "tricycle_nu_c", "vddot_r", "vdot_r", "w_r", "wddot_r", "wdot_r",
           "x_ref", "y_ref"]
