"""The audit: each printed equation (printed.py) against the derived one, as claims.

Expected verdicts record what the derivation found when the audit was written; a
change in the derivation that changes a verdict makes `nnstab derive` exit 1.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..model import chained_form as cf
from ..model import control_laws as cl
from ..model import error_model as em
from ..model import lyapunov as ly
from ..model import neural_net as nn
from ..model.dynamics import ReducedModel
from ..model.symbols import Z_M, K_z, e1, e2, e3, e4, e5, eps, eta1, eta3, k1, k2, k3, kappa, nu1, nu2, t, v_r, vL
from . import printed as pr
from . import proof_gaps as gaps
from .claims import Claim, Correction, Kind, Verdict

PD, H, F_ = Verdict.PRINTED_DIFFERS, Verdict.HOLDS, Verdict.FAILS
MATH, NOTATION, MINOR = Kind.MATHEMATICS, Kind.NOTATION, Kind.MINOR
NH = 10  # paper's N_h
N_IN = 7  # (27) augmented: [1, ν, ν_c, ν̇_c]


def dynamics_audit(model: ReducedModel) -> list[Claim]:
    """§2.1–2.2 printed forms for the differential-drive base."""
    p = model.platform
    nu = sp.Matrix(p.nu)
    nu_dot = sp.Matrix(sp.symbols(f"nudot1:{len(p.nu) + 1}", real=True))
    tau = sp.Matrix(p.tau)
    on = model.on_motion
    eq1 = model.lagrange_residual(nu_dot, tau)
    g = "printed §2"
    Mb, Mb_dot, Vb = pr.mbar_symbols(model.Mbar.rows)
    return [
        Claim("paper.eq5", ("5",), "printed constraint (5) equals A(q)q̇ of the declared rolling constraint",
              "identity", {"lhs": pr.eq5(p.qd[0], p.qd[1]), "rhs": (p.A * sp.Matrix(p.qd))[0]},
              group=g, printed=True),
        Claim("paper.eq6", ("6",), "printed S(q) equals the derived basis of null(A)", "identity",
              {"lhs": pr.eq6_S(), "rhs": model.S}, group=g, printed=True),
        Claim("paper.eq8", ("8",), "printed (8) equals Sᵀ·(1) along q̇ = Sν", "identity",
              {"lhs": pr.eq8(model.M, model.Vm.subs(on), model.S, model.S_dot, model.F.subs(on), model.tau_d,
                             p.B, nu, nu_dot, tau), "rhs": model.S.T * eq1}, group=g, printed=True),
        Claim("paper.skew-2.2", ("§2.2",), "printed: 'M̄ − 2V̄_m is skew symmetric'", "skew",
              {"matrix": pr.skew_matrix_22(model.Mbar.rows), "derived": model.Mbar_dot - 2 * model.Vbar,
               "meaning": {Mb: model.Mbar, Mb_dot: model.Mbar_dot, Vb: model.Vbar}},
              group=g, printed=True, expected=PD, expected_kind=NOTATION),
    ]


def _ep_dot_symbols() -> sp.Matrix:
    return sp.Matrix(sp.symbols(r"\dot{e}_1 \dot{e}_2 \dot{e}_3", real=True))


def error_model_audit() -> list[Claim]:
    """Claims auditing §3.1's error model and law: (19)–(24), (52), (58)–(59) as printed against the derivation."""
    g = "error model §3.1, §3.4"
    gsym = sp.Function("g")(e1, e2, e3, t)
    nc1, nc2 = sp.symbols("nu_c1 nu_c2", real=True)
    sinc_box = {"e3": (-3.0, 3.0)}
    return [
        Claim("em.eq19", ("19",), "posture error e_p = T_e(q_r − q)", "identity",
              {"lhs": pr.eq19(), "rhs": em.e_p()}, group=g, printed=True),
        Claim("em.eq20", ("20",), "ė_p along (7) and (18)", "identity",
              {"lhs": pr.eq20(), "rhs": em.ep_dot()}, group=g, printed=True),
        Claim("em.eq21", ("21",), "auxiliary velocity ν_c", "identity",
              {"lhs": pr.eq21(), "rhs": cl.nu_c()}, group=g, printed=True, domain=sinc_box),
        Claim("em.eq21-e3=0", ("21",), "sin e3/e3 → 1 as e3 → 0 (ν_c is smooth at e3 = 0)", "limit",
              {"expr": sp.sin(e3) / e3, "var": e3, "point": 0, "value": 1}, group=g),
        Claim("em.eq22", ("22",), "ν̇_c by the chain rule, ė_p kept symbolic", "identity",
              {"lhs": pr.eq22(_ep_dot_symbols()), "rhs": cl.nu_c_dot(_ep_dot_symbols())},
              group=g, printed=True, domain=sinc_box),
        Claim("em.eq22-e3=0", ("22",), "(e3 cos e3 − sin e3)/e3² → 0 as e3 → 0", "limit",
              {"expr": (e3 * sp.cos(e3) - sp.sin(e3)) / e3**2, "var": e3, "point": 0, "value": 0}, group=g),
        Claim("em.eq23", ("18", "23a", "23b"), "(23b) is (18) ẋ_r = v_r with v_r of (23a)", "identity",
              {"lhs": pr.eq23b(gsym), "rhs": cl.v_ref(gsym)}, group=g, printed=True),
        Claim("em.eq52", ("24", "52"), "e_c = ν_c − ν written out", "identity",
              {"lhs": pr.eq52(), "rhs": em.e_c()}, group=g, printed=True, domain=sinc_box),
        Claim("em.eq58", ("58", "24"), "closed-loop kinematics q̇ = S(ν_c − e_c)", "identity",
              {"lhs": pr.eq58(nc1, nc2), "rhs": em.qdot_closed_loop()}, group=g, printed=True, expected=PD,
              expected_kind=MATH,
              corrections=(Correction("(58) uses e_c = ν − ν_c (e4 → −e4, e5 → −e5), contradicting (24) "
                                      "and (59); the derivation supports (24)/(59)",
                                      pr.eq58(nc1, nc2).subs({e4: -e4, e5: -e5}, simultaneous=True)),)),
        Claim("em.eq59", ("59",), "ė_p of (20) with ν = ν_c − e_c", "identity",
              {"lhs": pr.eq59(), "rhs": em.ep_dot_closed_loop()}, group=g, printed=True, domain=sinc_box),
    ]


def lyapunov_audit() -> list[Claim]:
    """Claims auditing the Lyapunov derivative (60)–(67) as printed against the derivation."""
    g = "Lyapunov §3.4"
    Q, P = ly.Q_P()
    e13 = ly.e13()
    lhs64, rhs64 = pr.eq64()
    return [
        Claim("ly.eq60", ("60",), "Lyapunov candidate", "identity", {"lhs": pr.eq60(), "rhs": ly.V()},
              group=g, printed=True),
        Claim("ly.eq61", ("61",), "V̇ = ∇V · ė_p with (59)", "identity",
              {"lhs": pr.eq61(), "rhs": ly.V_dot(em.ep_dot_closed_loop())}, group=g, printed=True),
        Claim("ly.eq62", ("62",), "V̇ after cancellation", "identity",
              {"lhs": pr.eq62(), "rhs": ly.V_dot_closed_loop()}, group=g, printed=True),
        Claim("ly.eq63-QP", ("63",), "Q and P read off (62)", "identity",
              {"lhs": sp.Matrix.hstack(*pr.eq63_QP()), "rhs": sp.Matrix.hstack(Q, P)}, group=g, printed=True),
        Claim("ly.eq63", ("62", "63"), "V̇ = −e13ᵀQe13 + e13ᵀPe_c", "identity",
              {"lhs": pr.eq63(), "rhs": ly.V_dot_closed_loop()}, group=g, printed=True),
        Claim("ly.eq64", ("64",), "|e13ᵀPe_c| ≤ ‖e13‖₂‖P‖₂‖e_c‖₂", "inequality",
              {"lhs": lhs64, "rhs": rhs64}, group=g, printed=True),
        Claim("ly.eq65", ("65",), "bound (65) from (63) and (64)", "identity",
              {"lhs": pr.eq65_rhs(), "rhs": ly.bound_65()}, group=g, printed=True),
        Claim("ly.rayleigh", ("65", "66"), "−e13ᵀQe13 ≤ −λ_min(Q)‖e13‖²", "inequality",
              {"lhs": (-e13.T * Q * e13)[0], "rhs": -ly.lambda_min_Q() * (e1**2 + e3**2)}, group=g),
        Claim("ly.eq66", ("66",), "bound (66) in ‖e13‖ = r_13, ‖e_c‖ = r_c", "identity",
              {"lhs": pr.eq66_rhs(ly.r13, ly.r_c), "rhs": ly.bound_66()}, group=g, printed=True, expected=PD,
              expected_kind=MATH),
        Claim("ly.eq67", ("67",), "radius b13: the positive root of (66)", "identity",
              {"lhs": pr.eq67(ly.r_c), "rhs": ly.b13()}, group=g, printed=True),
    ]


def theorem1_audit() -> list[Claim]:
    """Claims auditing Theorem 1's algebra (53)–(57), with the exact gain conditions of (54)."""
    g = "Theorem 1"
    gains = ly.gains()[:3]
    cond = {"derived": ly.negative_definite_conditions(), "gains": gains, "hessian": ly.hessian_54() / 2,
            "form": ly.kinematic_54(), "variables": ly.quadratic_variables()}
    return [
        Claim("t1.eq53", ("53",), "kinematic terms of (53): ∇V·ė_p with (20), minus e_cᵀe_c", "identity",
              {"lhs": pr.eq53_kinematic(), "rhs": ly.kinematic_53()}, group=g, printed=True),
        Claim("t1.eq54", ("52", "54"), "(53) with (52) equals the completed squares of (54)", "identity",
              {"lhs": pr.eq54_kinematic(), "rhs": ly.kinematic_54()}, group=g, printed=True),
        Claim("t1.gains", ("54",), "k1 > k2/4, k2 > 0, k3 > 1/4 make (54)'s first four terms negative definite",
              "gain-conditions", {**cond, "stated": pr.theorem1_conditions()}, group=g, printed=True),
        Claim("t1.assumption4", ("54", "A4"), "Assumption 4 alone (K > 0) makes them non-positive",
              "gain-conditions", {**cond, "stated": pr.assumption4_conditions()}, group=g, expected=F_,
              assumptions=("Assumption 4",)),
        Claim("t1.eq55-square", ("55",), "completing the square in ‖Z̃‖_F with C3 = (Z_M + C1/κ)/2",
              "identity", {"lhs": pr.eq55_completed(ly.K4min, ly.r_c, ly.z, ly.C0, ly.C1), "rhs": ly.brace_55()},
              group=g, printed=True),
        Claim("t1.eq56", ("56",), "b_c: the brace is positive for every ‖Z̃‖ once ‖e_c‖ > b_c", "identity",
              {"lhs": pr.eq56(ly.K4min, ly.C0, ly.C1), "rhs": ly.b_c()}, group=g, printed=True),
        Claim("t1.eq57", ("57",), "b_z: the brace is positive once ‖Z̃‖_F > b_z", "identity",
              {"lhs": pr.eq57(ly.C0, ly.C1), "rhs": ly.b_z()}, group=g, printed=True),
    ]


#: the kinematic runs behind the e2 claim (i): ‖e_c‖ = 0.05 rotating at Ω, §4's gains, e_p(0) = 0, x_r(0) = 0
E2_RUN = {"amp": 0.05, "omega": 4.0, "horizon": 2000.0, "dt": 0.01, "gains": {k1: 10, k2: 5, k3: 4}}


def e2_runs() -> tuple[gaps.KinematicRun, gaps.KinematicRun]:
    """The kinematic loop (59) under the rotating input of :data:`E2_RUN`: with g ≡ 0 (so v_r ≡ 0, the branch of
    (23c) below ε) and with the excitation g = sin t."""
    rhs = list(em.ep_dot_closed_loop().xreplace(E2_RUN["gains"]))
    kw = {k: E2_RUN[k] for k in ("amp", "omega", "horizon", "dt")}
    syms = (e1, e2, e3, v_r, e4, e5)
    return (gaps.kinematic_run(rhs, syms, sp.S.Zero, t, label="g ≡ 0 (v_r ≡ 0)", **kw),
            gaps.kinematic_run(rhs, syms, sp.sin(t), t, label="g = sin t", **kw))


def _e2_evidence() -> tuple[str, dict[str, float]]:
    off, on = e2_runs()
    r = E2_RUN
    b13 = float((ly.b13().xreplace(r["gains"])).xreplace({ly.r_c: r["amp"]}))
    h = r["horizon"]
    half = on.t >= h / 2
    nums = {"b13_at_input": b13, "e2_off_half": off.at(h / 2), "e2_off_end": off.at(h),
            "e2_on_max_first_half": float(np.abs(on.e2[~half]).max()),
            "e2_on_max_second_half": float(np.abs(on.e2[half]).max())}
    nums = {k: float(f"{v:.4g}") for k, v in nums.items()}
    text = (f"Evidence (simulated, RK4 at dt = {r['dt']:g} s in CasADi, §4's gains, e_p(0) = 0, x_r(0) = 0, e_c(t) = "
            f"{r['amp']:g}·(cos {r['omega']:g}t, sin {r['omega']:g}t), b13(‖e_c‖ = {r['amp']:g}) = "
            f"{nums['b13_at_input']:.4g}): with g ≡ 0 (v_r ≡ 0) e2 = {nums['e2_off_half']:.4g} at "
            f"t = {h / 2:g} s and {nums['e2_off_end']:.4g} at {h:g} s, past b13 and still growing; with the "
            f"excitation g = sin t, max |e2| = {nums['e2_on_max_first_half']:.4g} over the first half and "
            f"{nums['e2_on_max_second_half']:.4g} over the second: bounded by the excitation, which the proof never "
            "uses")
    return text, nums


def proof_gaps_audit() -> list[Claim]:
    """Claims auditing Theorem 1's proof beyond its algebra: (i) "V̇ negative outside a compact set" against the e2
    that V̇ of (60)–(62) lacks; (ii) Assumption 3's smooth ν_c against the switch of (23c), and the smooth switch of
    the law option; (iii) (51)'s first line against (41), and the valid step."""
    g = "proof of Theorem 1"
    n, gs, w = sp.Symbol("n_e_p", nonnegative=True), sp.Symbol("g", real=True), sp.Symbol("w", positive=True)
    a, b, r, s = (sp.Symbol(x, nonnegative=True) for x in ("‖Ẑ‖_F", "‖Z̃‖_F", "‖e_c‖", "s"))
    ec = sp.Matrix([r, 0])  # γ of (41) is a multiple of e_c: e_cᵀγ depends on ‖e_c‖ only
    lhs51 = (ec.T * cl.robustifying_term(a, ec))[0]
    c1_data = {"nu_c": cl.nu_c(), "v_r": cl.v_ref(gs), "g_symbol": gs, "v_r_symbol": v_r, "var": n,
               "at": {t: sp.pi / 2, e2: 0, e3: 0, eps: sp.Rational(1, 20)}}
    premises = {b: a + Z_M - s}  # ‖Z̃‖ ≤ ‖Ẑ‖ + ‖Z‖ ≤ ‖Ẑ‖ + Z_M (triangle inequality, Assumption 1)
    witness = [("Ẑ = 0, ‖Z̃‖_F = ‖Z‖_F = Z_M = 10, K_z = 1/10, ‖e_c‖ = 1",
                {a: 0, b: 10, Z_M: 10, K_z: sp.Rational(1, 10), r: 1})]
    return [
        Claim("t1.gap-e2", ("60", "62", "67", "§3.3"), "'V̇ is negative outside a compact set' of the full error state "
              "(e1, e2, e3) for a bounded e_c (the step from (55)–(57), (62)–(67) to the boundedness of e_p)",
              "negative-outside-compact", {"vdot": ly.V_dot_closed_loop(), "state": (e1, e2, e3), "inputs": (e4, e5),
                                           "evidence": _e2_evidence},
              group=g, expected=F_),
        Claim("t1.gap-switch", ("23c", "A3"), "Assumption 3 (a smooth ν_c) holds for (21) with g of (23c), ε > 0",
              "c1-in-time", c1_data | {"g": cl.g_switch(n, eps)}, group=g, expected=F_),
        Claim("t1.smooth-switch", ("23c", "A3"), "with the law option switch = 'smooth' (g blended by a C¹ step "
              "over ‖e_p‖ ∈ [ε − w, ε]) Assumption 3's ν_c is C¹", "c1-in-time",
              c1_data | {"g": cl.g_blend(n, eps, w)}, group=g),
        Claim("t1.eq51-robust", ("41", "51"), "(51), first line: e_cᵀγ ≤ −K_z(‖Z̃‖_F + Z_M)‖e_c‖² − e_cᵀe_c with γ "
              "of (41)", "step-under-premises",
              {"lhs": lhs51, "rhs": pr.eq51_robust_term(b, Z_M, K_z, r), "slacks": premises, "witnesses": witness,
               "note": "Printed as −K_z(‖Z̃‖_F + Z_M)‖e_c‖²; the reading ‖Ẑ‖_F (one mark, tilde → hat) makes it "
                       "(41) itself; transcription or author — undecidable from the text"},
              group=g, printed=True, expected=PD, expected_kind=MATH,
              corrections=(Correction("printed as −K_z(‖Z̃‖_F + Z_M)‖e_c‖²; what follows from (41) and ‖Z̃‖_F ≤ "
                                      "‖Ẑ‖_F + Z_M is −K_z‖Z̃‖_F‖e_c‖² (`t1.eq51-valid`), enough for (42); "
                                      "transcription or author — undecidable from the text", None),)),
        Claim("t1.eq51-valid", ("41", "51"), "the valid step: e_cᵀγ ≤ −K_z‖Z̃‖_F‖e_c‖² − e_cᵀe_c (‖Z̃‖_F ≤ ‖Ẑ‖_F + "
              "Z_M), which with (42) K_z > C2 still absorbs C2‖Z̃‖_F‖e_c‖²", "step-under-premises",
              {"lhs": lhs51, "rhs": -K_z * b * r**2 - r**2, "slacks": premises, "witnesses": witness}, group=g),
    ]


def chained_audit() -> list[Claim]:
    """Claims auditing §3.5: the chained form (68)–(69), the input transformation, the law (70)–(71) and its
    homogeneity."""
    g = "chained form §3.5"
    rho = cf.rho()
    box = {"eta1": (-2.0, 2.0), "eta2": (-2.0, 2.0), "eta3": (-2.0, 2.0)}
    return [
        Claim("cf.eq68", ("68",), "change of coordinates", "identity",
              {"lhs": pr.eq68(), "rhs": cf.eta_of_pose()}, group=g, printed=True),
        Claim("cf.eq69", ("69",), "chained form: η̇ along (6) with the input transformation", "identity",
              {"lhs": pr.eq69(), "rhs": cf.chained_system()}, group=g, printed=True),
        Claim("cf.inputs", ("6", "69"), "(v_L, ω) = (ν1 + η3ν2, ν2) maps (6) onto η̇ = (ν1, ν2, η1ν2)",
              "identity", {"lhs": cf.eta_dot().subs({vL: nu1 + eta3 * nu2, sp.Symbol("omega", real=True): nu2}),
                           "rhs": sp.Matrix([nu1, nu2, eta1 * nu2])}, group=g),
        Claim("cf.eq70", ("70", "71"), "ρ-exponential law", "identity",
              {"lhs": pr.eq70_71(), "rhs": cf.nu_c_chained()}, group=g, printed=True, domain=box),
        Claim("cf.rho-homogeneous", ("71",), "ρ(δ_λη) = λρ(η), δ_λ(η) = (λη1, λη2, λ²η3)", "identity",
              {"lhs": cf.dilate(rho), "rhs": cf.lam * rho}, group=g),
        Claim("cf.law-homogeneous", ("70",), "ν_c(δ_λη) = λν_c(η): the law is homogeneous of degree 1",
              "identity", {"lhs": cf.dilate(cf.nu_c_chained()), "rhs": cf.lam * cf.nu_c_chained()}, group=g),
        Claim("cf.origin", ("70", "71"), "|η3|/ρ + η3²/ρ³ ≤ 2ρ, so ν_c → 0 as η → 0 (extend by 0 at ρ = 0)",
              "inequality", {"lhs": sp.Abs(eta3) / rho + eta3**2 / rho**3, "rhs": 2 * rho}, group=g, domain=box),
    ]


# ------------------------------------------------------------------ NN (exact rational instances)
def _rat(rng, rows, cols, scale=9):
    return sp.Matrix(rows, cols, lambda i, j: sp.Rational(int(rng.integers(-scale, scale + 1)),
                                                          int(rng.integers(1, scale + 1))))


def _pos_diag(rng, n):
    return sp.diag(*[sp.Rational(int(rng.integers(1, 20)), int(rng.integers(1, 5))) for _ in range(n)])


def _nn_instance(rng):
    W, Wh = _rat(rng, NH + 1, 2), _rat(rng, NH + 1, 2)
    V, Vh = _rat(rng, N_IN, NH), _rat(rng, N_IN, NH)
    sig = sp.Matrix.vstack(sp.Matrix([[1]]), _rat(rng, NH, 1))  # σ(Vᵀx), augmented
    sig_h = sp.Matrix.vstack(sp.Matrix([[1]]), _rat(rng, NH, 1))  # σ̂
    sig_p = sp.Matrix.vstack(sp.zeros(1, NH), _pos_diag(rng, NH) / 7)  # σ̂', augmented gradient
    x = sp.Matrix.vstack(sp.Matrix([[1]]), _rat(rng, N_IN - 1, 1))
    ec = _rat(rng, 2, 1)
    return dict(W=W, Wh=Wh, V=V, Vh=Vh, sig=sig, sig_h=sig_h, sig_p=sig_p, x=x, ec=ec,
                Wt=W - Wh, Vt=V - Vh, sig_t=sig - sig_h)


def _inst_37b(rng):
    d = _nn_instance(rng)
    rhs = d["W"].T * d["sig"] - d["Wh"].T * d["sig_h"]
    return pr.eq37b(d["Wt"], d["sig_h"], d["W"], d["sig_t"]), rhs, ("(37b)", "(37a)"), {}


def _nn_env(rng):
    """An instance: every typeset NN symbol the text defines, with its value (O from (33c)), and
    the NN terms of (37a), Wᵀσ − Ŵᵀσ̂."""
    d = _nn_instance(rng)
    s = pr.nn_symbols()
    O = d["sig_t"] - d["sig_p"] * d["Vt"].T * d["x"]  # (33c) defines the higher-order term
    env = {s["W"]: d["W"], s["What"]: d["Wh"], s["Wtilde"]: d["Wt"], s["V"]: d["V"], s["Vhat"]: d["Vh"],
           s["Vtilde"]: d["Vt"], s["sigma"]: d["sig"], s["sigmahat"]: d["sig_h"], s["sigmatilde"]: d["sig_t"],
           s["sigmahat'"]: d["sig_p"], s["x"]: d["x"], s["O"]: O}
    return env, d["W"].T * d["sig"] - d["Wh"].T * d["sig_h"]


def _inst_48(rng):
    """(48) from V̇1 of (46) with the corrected error system (38); W̃̇, Ṽ̇ arbitrary."""
    d = _nn_instance(rng)
    F, G = _pos_diag(rng, NH + 1), _pos_diag(rng, N_IN)
    Mb_dot, Vb, K4 = _rat(rng, 2, 2), _rat(rng, 2, 2), _pos_diag(rng, 2)
    w_g = _rat(rng, 2, 1)  # w + γ
    Wt_dot, Vt_dot = _rat(rng, NH + 1, 2), _rat(rng, N_IN, NH)
    ec, x = d["ec"], d["x"]
    Mb_ec_dot = (-(K4 + Vb) * ec + d["Wt"].T * (d["sig_h"] - d["sig_p"] * d["Vh"].T * x)
                 + d["Wh"].T * d["sig_p"] * d["Vt"].T * x + w_g)  # (38), corrected
    lhs = (ec.T * Mb_ec_dot + ec.T * Mb_dot * ec / 2)[0] + (d["Wt"].T * F.inv() * Wt_dot).trace() \
        + (d["Vt"].T * G.inv() * Vt_dot).trace()
    rhs = (-ec.T * K4 * ec + ec.T * (Mb_dot - 2 * Vb) * ec / 2 + ec.T * w_g)[0] + pr.eq48_traces(
        d["Wt"], d["Vt"], F.inv(), G.inv(), Wt_dot, Vt_dot, d["sig_h"], d["sig_p"], d["Vh"], d["Wh"], x, ec)
    return sp.Matrix([[lhs]]), sp.Matrix([[rhs]]), ("(48)", r"\dot V_1 \text{ of (46) with (38)}"), {}


def _inst_49(rng, tuning=nn.tuning):
    d = _nn_instance(rng)
    F, G = _pos_diag(rng, NH + 1), _pos_diag(rng, N_IN)
    kap, s = sp.Rational(1, 10), sp.Rational(int(rng.integers(1, 30)), 7)  # κ and ‖e_c‖
    W_dot, V_dot = tuning(d["Wh"], d["Vh"], d["x"], d["ec"], F, G, kap, s, d["sig_h"], d["sig_p"])
    lhs = pr.eq48_traces(d["Wt"], d["Vt"], F.inv(), G.inv(), -W_dot, -V_dot, d["sig_h"], d["sig_p"], d["Vh"],
                         d["Wh"], d["x"], d["ec"])
    Z, Zt = sp.diag(d["W"], d["V"]), sp.diag(d["Wt"], d["Vt"])  # Definition 4
    rhs = pr.eq49_traces(Zt, Z, s).subs(kappa, kap)
    return sp.Matrix([[lhs]]), sp.Matrix([[rhs]]), ("(48) with (43)", "(49)"), {}


def _nn_symbolic():
    """Small symbolic net (n = 2, N_h = 3, m = 2) for (10a) against (11)."""
    n, nh, m = 2, 3, 2
    w = sp.Matrix(m, nh, lambda i, j: sp.Symbol(f"w_{i + 1}{j + 1}", real=True))
    v = sp.Matrix(nh, n, lambda j, k: sp.Symbol(f"v_{j + 1}{k + 1}", real=True))
    th_v = sp.Matrix(sp.symbols(f"theta_v1:{nh + 1}", real=True))
    th_w = sp.Matrix(sp.symbols(f"theta_w1:{m + 1}", real=True))
    xin = sp.Matrix(sp.symbols(f"x1:{n + 1}", real=True))
    W = sp.Matrix.vstack(th_w.T, w.T)  # thresholds as the first row (§2.3)
    V = sp.Matrix.vstack(th_v.T, v.T)
    ix = pr.NN_INDEXED
    meaning = {ix["w"]: w, ix["v"]: v, ix["theta_v"]: th_v, ix["theta_w"]: th_w, ix["x"]: xin}
    return pr.eq10a(m, nh, n, nn.sigmoid), nn.net(W, V, xin), meaning


def _shapes_43(F, sig_prime_nh):
    sig_h = nn.augment(sp.ones(NH, 1) / 2)
    Vh, Wh = sp.ones(N_IN, NH), sp.ones(NH + 1, 2)
    x, ec = nn.augment(sp.ones(N_IN - 1, 1)), sp.ones(2, 1)
    return dict(F=F, sig_hat=sig_h, sig_prime=sig_prime_nh, Vhat=Vh, x_aug=x, ec=ec, What=Wh, ec_norm=1)


def _operands_43(gain, sig_prime):
    """The operands of (43) as the text prints them: x of (27) (6 entries), σ̂ = σ(V̂ᵀx) of (11)
    (N_h entries), V̂ ∈ R^{7×N_h}, Ŵ ∈ R^{(N_h+1)×2}, the given σ̂' and gain F (or G)."""
    return {"F": gain, "G": gain, pr.SIG_HAT: sp.ones(NH, 1) / 2, pr.SIG_HAT_PRIME: sig_prime,
            pr.V_HAT: sp.ones(N_IN, NH), pr.W_HAT: sp.ones(NH + 1, 2), "x": sp.ones(N_IN - 1, 1),
            "e_c": sp.ones(2, 1), pr.EC_NORM: 1}


def neural_net_audit() -> list[Claim]:
    """Claims auditing the NN pieces (10)–(16), (27), (37)–(49), including their dimensions."""
    g = "neural network §2.3, §3.3"
    p10, d11, meaning10 = _nn_symbolic()
    z = sp.Symbol("z", real=True)
    zs = sp.Matrix(sp.symbols("z1:4", real=True))
    sig = zs.applyfunc(nn.sigmoid)
    half = nn.augment(sp.ones(NH, 1) / 2)
    Vh, Wh = sp.ones(N_IN, NH), sp.ones(NH + 1, 2)
    x7, ec = nn.augment(sp.ones(N_IN - 1, 1)), sp.ones(2, 1)
    sp_printed = pr.eq16_44(sp.ones(NH, 1) / 2)  # N_h x N_h
    sp_aug = sp.Matrix.vstack(sp.zeros(1, NH), sp_printed)
    F10, G10 = 10 * sp.eye(NH + 1), 10 * sp.eye(N_IN)
    d37 = r"W^T\sigma - \hat W^T\hat\sigma \text{ (37a)}"
    shapes = (rf"\hat W\in\mathbb R^{{{NH + 1}\times 2}},\ \hat V\in\mathbb R^{{{N_IN}\times {NH}}},"
              rf"\ x\in\mathbb R^{N_IN}")
    return [
        Claim("nn.eq10a", ("10a", "11"), "(10a) equals the augmented matrix form (11) (n = 2, N_h = 3, m = 2)",
              "identity", {"lhs": p10, "rhs": d11, "meaning": meaning10}, group=g, printed=True, expected=PD,
              expected_kind=MINOR),
        Claim("nn.eq15", ("15",), "σ' = σ(1 − σ) for the sigmoid (10b)", "identity",
              {"lhs": pr.eq15(nn.sigmoid(z)), "rhs": sp.diff(nn.sigmoid(z), z)}, group=g, printed=True),
        Claim("nn.eq16", ("16", "44"), "diag{σ}[I − diag{σ}] is the Jacobian of σ(z) (N_h = 3)", "identity",
              {"lhs": pr.eq16_44(sig), "rhs": sig.jacobian(zs)}, group=g, printed=True),
        Claim("nn.eq27-dims", ("27", "§2.3"), "V̂ᵀx with V̂ ∈ R^{7×N_h} and x of (27)", "conforms",
              {"build": pr.eq27_in_Vx, "env": {pr.V_HAT: Vh, "x": sp.ones(N_IN - 1, 1)}, "shape": (NH, 1),
               "shapes": shapes, "conventions": (pr.AUGMENTED,)}, group=g, printed=True),
        Claim("nn.eq44-in-43a", ("43a", "44"), "(43a) with σ̂' of (44)", "conforms",
              {"build": pr.eq43a_of, "env": _operands_43(F10, sp_printed), "shape": (NH + 1, 2),
               "shapes": shapes, "conventions": (pr.AUGMENTED,)}, group=g, printed=True, expected=PD,
              expected_kind=MINOR),
        Claim("nn.eq43b-dims", ("43b",), "(43b) as printed, with σ̂ᵀ", "conforms",
              {"build": pr.eq43b_of, "env": _operands_43(G10, sp_printed), "shape": (N_IN, NH), "shapes": shapes,
               "conventions": (pr.AUGMENTED,)}, group=g, printed=True, expected=PD, expected_kind=MATH,
              corrections=(Correction("σ̂'ᵀ (the gradient), as in (14) and as (48) needs",
                                      lambda: pr.eq43b(G10, sp_aug, Wh, Vh, x7, ec, 1)),)),
        Claim("nn.F-G-dims", ("§4", "43"), "§4's F = G = diag{10, 10} in (43)", "conforms",
              {"build": pr.eq43a_of, "env": _operands_43(pr.section4_F_G(), sp_aug), "shape": (NH + 1, 2),
               "shapes": shapes, "conventions": (pr.AUGMENTED,)}, group=g, printed=True, expected=PD,
              expected_kind=NOTATION,
              corrections=(Correction("F = 10·I_{N_h+1}, G = 10·I_7: diag{10, 10} read as shorthand for 10·I (a "
                                      "notation of the text, not an error)",
                                      lambda: pr.eq43a(**_shapes_43(F10, sp_aug)), kind=NOTATION),)),
        Claim("nn.eq43-dims", ("43a", "43b"), "the derived tuning laws give Ŵ̇, V̂̇ of the weights' shapes",
              "conforms", {"build": lambda: nn.tuning(Wh, Vh, x7, ec, F10, G10, sp.Rational(1, 10), 1, half, sp_aug),
                           "shape": (Wh.shape, Vh.shape), "shapes": shapes}, group=g),
        Claim("nn.eq37b", ("37a", "37b"), "adding and subtracting Wᵀσ̂", "exact-instances",
              {"instance": _inst_37b, "instances": 4}, group=g, printed=True),
        Claim("nn.eq37c", ("37c",), "adding and subtracting Ŵᵀσ̃", "exact-instances",
              {"printed_expr": pr.eq37c(), "instance": _nn_env, "instances": 4, "derived_tex": d37},
              group=g, printed=True, expected=PD, expected_kind=NOTATION),
        Claim("nn.eq38", ("33c", "38", "39"), "error system (38) with w of (39), O from (33c)",
              "exact-instances", {"printed_expr": pr.eq38_39(), "instance": _nn_env, "instances": 4,
                                  "derived_tex": d37}, group=g, printed=True, expected=PD, expected_kind=NOTATION),
        Claim("nn.eq48", ("46", "48"), "V̇1 of (46) along the corrected (38) is (48)", "exact-instances",
              {"instance": _inst_48, "instances": 4}, group=g, printed=True),
        Claim("nn.eq49", ("43", "48", "49"), "(48) with the tuning laws (43) reduces to (49), any W, V",
              "exact-instances", {"instance": _inst_49, "instances": 6}, group=g),
    ]


def all_audit_claims(model: ReducedModel) -> list[Claim]:
    """Every audit claim of the paper's platform (§2–§3.5), for its derived model."""
    return (dynamics_audit(model) + error_model_audit() + lyapunov_audit() + theorem1_audit()
            + proof_gaps_audit() + chained_audit() + neural_net_audit())

