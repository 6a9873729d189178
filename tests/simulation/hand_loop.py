"""The paper's closed loop (smooth law (21)–(23), NN (10)–(13), (27), torque (36) with (41), plant (7), (9), tuning
(43)) written by hand in CasADi SX, the way a CasADi user would write it: the plant matrices typed in, ν̇_c by
forward AD (``jtimes``) along the motion, the tuning laws as matrix products. Independent of nnstab_sym's SymPy
and lowering: the tests compare the two right-hand sides numerically and the instruction counts."""

from __future__ import annotations

import casadi as ca

from nnstab_sym.simulation.closed_loop import params_spec

SINC_SWITCH = 1e-3
FLOOR = 1e-12


def _sinc(x):
    return ca.if_else(ca.fabs(x) < SINC_SWITCH, 1 - x**2 / 6 + x**4 / 120,
                      ca.sin(x) / ca.if_else(ca.fabs(x) < SINC_SWITCH, 1, x))


def hand_rhs(n_hidden: int) -> ca.Function:
    """ẋ = f(x, t, p) of the smooth-law loop with N_h hidden neurons; x and p in nnstab_sym's order."""
    nh = n_hidden
    nx = 6 + 2 * (nh + 1) + 7 * nh
    X, t = ca.SX.sym("x", nx), ca.SX.sym("t")
    names = [q.name for q in params_spec()]
    p = ca.SX.sym("p", len(names))
    P = {n: p[i] for i, n in enumerate(names)}
    px, py, th, vL, w, xr = (X[i] for i in range(6))
    W = ca.reshape(X[6:6 + 2 * (nh + 1)], 2, nh + 1).T  # (N_h+1) x 2, stored row-major
    V = ca.reshape(X[6 + 2 * (nh + 1):], nh, 7).T  # 7 x N_h, stored row-major

    # kinematic law (19), (21), (23)
    c, s = ca.cos(th), ca.sin(th)
    dx, dy = xr - px, -py
    e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, -th
    on = ca.sqrt(e1**2 + e2**2 + e3**2) >= P["eps"]
    g = ca.if_else(on, ca.sin(t), 0)
    vr = -P["k5"] * xr + g
    nuc = ca.vertcat(vr * ca.cos(e3) + P["k1"] * e1, P["k2"] * vr * _sinc(e3) * e2 + P["k3"] * e3)
    nu = ca.vertcat(vL, w)
    qdot = ca.vertcat(c * vL, s * vL, w)
    nucdot = ca.jtimes(nuc, ca.vertcat(px, py, th, xr, t), ca.vertcat(qdot, vr, 1))

    # NN (10)-(13), (27); torque (36), (41)
    ec = nuc - nu
    xin = ca.vertcat(1, nu, nuc, nucdot)
    sig = 1 / (1 + ca.exp(-(V.T @ xin)))
    sig_aug = ca.vertcat(1, sig)
    f_hat = W.T @ sig_aug
    Zn = ca.sqrt(ca.sumsqr(W) + ca.sumsqr(V) + FLOOR**2)
    ecn = ca.sqrt(ca.sumsqr(ec) + FLOOR**2)
    gamma = -P["K_z"] * (Zn + P["Z_M"]) * ec - ec
    K4 = ca.diag(ca.vertcat(P["k4_1"], P["k4_2"]))

    # plant (9) with the true parameters, the controller's nominal ones
    m, I, R, r, d = P["m"], P["I"], P["R"], P["r"], P["d"]
    Mb = ca.vertcat(ca.horzcat(m, 0), ca.horzcat(0, I + d**2 * m))
    Vb = ca.vertcat(ca.horzcat(0, -d * m * w), ca.horzcat(d * m * w, 0))
    Bb = ca.vertcat(ca.horzcat(1 / r, 1 / r), ca.horzcat(R / r, -R / r))
    Mn = ca.diag(ca.vertcat(P["m_n"], P["I_n"]))
    Bn = ca.vertcat(ca.horzcat(1 / P["r_n"], 1 / P["r_n"]), ca.horzcat(P["R_n"] / P["r_n"], -P["R_n"] / P["r_n"]))
    Vb_c = ca.substitute(Vb, w, nuc[1])
    Fb = ca.vertcat(P["fv_1"] * vL + P["fc_1"] * ca.tanh(vL / P["v_s"]),
                    P["fv_2"] * w + P["fc_2"] * ca.tanh(w / P["v_s"]))
    taud = ca.vertcat(P["dist_1"] * ca.sin(P["dist_w"] * t), P["dist_2"] * ca.cos(P["dist_w"] * t))
    f_exact = Mb @ nucdot + Vb_c @ nuc + Fb
    f_ff = Mn @ nucdot
    taubar = (P["c_nn"] * f_hat + P["c_or"] * f_exact + P["c_ff"] * f_ff + P["c_fb"] * (K4 @ ec)
              - P["c_rob"] * gamma)
    tau = ca.solve(Bn, taubar)
    nudot = ca.solve(Mb, Bb @ tau - Vb @ nu - Fb - taud)

    # tuning (43) with σ̂' of (44)
    F, G = P["c_nn"] * P["nn_F"], P["c_nn"] * P["nn_G"]
    slope = sig * (1 - sig)
    sig_prime = ca.vertcat(ca.DM.zeros(1, nh), ca.diag(slope))
    Wdot = F * (sig_aug - sig_prime @ (V.T @ xin)) @ ec.T - P["kappa"] * ecn * F * W
    Vdot = (G * xin) @ (sig_prime.T @ (W @ ec)).T - P["kappa"] * ecn * G * V
    xdot = ca.vertcat(qdot, nudot, vr, ca.reshape(Wdot.T, -1, 1), ca.reshape(Vdot.T, -1, 1))
    return ca.Function("hand_rhs", [X, t, p], [xdot], ["x", "t", "p"], ["xdot"])
