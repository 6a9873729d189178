"""The paper's named symbols, shared by the derivation and the printed equations."""

from __future__ import annotations

import sympy as sp

# pose (Fig. 1) and velocities (6); the same names and assumptions as platforms.differential_drive
x, y, theta = sp.symbols("x_c y_c theta", real=True)
vL, omega = sp.symbols("v_L omega", real=True)
t = sp.Symbol("t", real=True)

# reference cart (17)-(18), (23)
x_r, v_r, vdot_r = sp.symbols(r"x_r v_r \dot{v}_r", real=True)
eps = sp.Symbol("varepsilon", positive=True)

# errors (19), (24), (52)
e1, e2, e3, e4, e5 = sp.symbols("e1:6", real=True)

# gains: Assumption 4, K = [k1 k2 k3 k5] > 0; Assumption 5, K4 = k4 I
k1, k2, k3, k5, k4 = sp.symbols("k1 k2 k3 k5 k4", positive=True)

# chained form (68)-(71)
eta1, eta2, eta3 = sp.symbols("eta1:4", real=True)
nu1, nu2 = sp.symbols("nu1 nu2", real=True)

# NN (10)-(16), (41)-(44)
kappa, K_z, Z_M = sp.symbols("kappa K_z Z_M", positive=True)
