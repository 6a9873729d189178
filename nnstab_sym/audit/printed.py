"""The paper's equations AS PRINTED (Fierro & Lewis), transcribed once, with their numbers.

Used only by the audit (:mod:`nnstab_sym.audit.audit_claims`), which compares each with the
derived one.  The source is the text transcription ``../shared/seed/000_af63363f67c0feb2.txt``
of the typeset paper; its typos are transcribed faithfully and nothing here is corrected.
Where the marks matter (dots, hats, tildes, primes, glyphs) an equation is written in typeset
symbols, which the audit gives their meaning; a symbol the text never defines is an
:class:`~nnstab_sym.audit.marks.UndefinedSymbol` (or ``UndefinedMatrixSymbol``).  The
conventions the text states are :class:`~nnstab_sym.audit.marks.Convention` objects, cited.
"""

from __future__ import annotations

import sympy as sp

from ..model.matrix_norms import lambda_min, spectral_norm, vec_norm
from ..model.symbols import (
    Z_M,
    e1,
    e2,
    e3,
    e4,
    e5,
    eta1,
    eta2,
    eta3,
    k1,
    k2,
    k3,
    k5,
    kappa,
    nu1,
    nu2,
    omega,
    t,
    theta,
    v_r,
    vdot_r,
    vL,
    x,
    x_r,
    y,
)
from .marks import Convention, UndefinedMatrixSymbol, UndefinedSymbol, augment_leading_one

s3 = sp.sin(e3) / e3  # the printed quotient sin e3 / e3


# ------------------------------------------------------------------ §2.1–2.2
def eq5(xd, yd) -> sp.Expr:
    """(5): ẏ_c cos θ − ẋ_c sin θ = 0."""
    return yd * sp.cos(theta) - xd * sp.sin(theta)


def eq6_S() -> sp.Matrix:
    """(6): S(q)."""
    return sp.Matrix([[sp.cos(theta), 0], [sp.sin(theta), 0], [0, 1]])


def eq8(M, Vm, S, S_dot, F, tau_d, B, nu, nu_dot, tau) -> sp.Matrix:
    """(8): SᵀMSν̇ + Sᵀ(MṠ + V_mS)ν + F̄ + τ̄_d − SᵀBτ (left minus right)."""
    return S.T * M * S * nu_dot + S.T * (M * S_dot + Vm * S) * nu + S.T * F + S.T * tau_d - S.T * B * tau


def mbar_symbols(n: int) -> tuple[sp.MatrixSymbol, sp.MatrixSymbol, sp.MatrixSymbol]:
    """The typeset M̄, dM̄/dt (as (48) prints it) and V̄_m, n × n."""
    return (sp.MatrixSymbol(r"\bar{M}", n, n), sp.MatrixSymbol(r"\dot{\bar{M}}", n, n),
            sp.MatrixSymbol(r"\bar{V}_m", n, n))


def skew_matrix_22(n: int = 2) -> sp.MatrixExpr:
    """§2.2 (seed line 77): 'The matrix M̄ − 2V̄_m is skew symmetric' (no dot on M̄)."""
    Mbar, _, Vbar = mbar_symbols(n)
    return Mbar - 2 * Vbar


# ------------------------------------------------------------------ §3.1
def eq19() -> sp.Matrix:
    """(19): e_p = T_e(q_r − q)."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, s, 0], [-s, c, 0], [0, 0, 1]]) * sp.Matrix([x_r - x, -y, -theta])


def eq20() -> sp.Matrix:
    """(20)."""
    return sp.Matrix([omega * e2 - vL + v_r * sp.cos(e3), -omega * e1 + v_r * sp.sin(e3), -omega])


def eq21() -> sp.Matrix:
    """(21)."""
    return sp.Matrix([v_r * sp.cos(e3) + k1 * e1, k2 * v_r * s3 * e2 + k3 * e3])


def eq22(ep_dot: sp.Matrix) -> sp.Matrix:
    """(22), with ė_p left as given."""
    first = sp.Matrix([vdot_r * sp.cos(e3), k2 * vdot_r * s3 * e2])
    J = sp.Matrix([
        [k1, 0, -v_r * sp.sin(e3)],
        [0, k2 * v_r * s3, k2 * v_r * (e3 * sp.cos(e3) - sp.sin(e3)) / e3**2 * e2 + k3],
    ])
    return first + J * ep_dot


def eq23b(g) -> sp.Expr:
    """(23b): ẋ_r = −k5 x_r + g(e_p, t)."""
    return -k5 * x_r + g


def eq52() -> sp.Matrix:
    """(52): e_c = [e4 e5]ᵀ."""
    return sp.Matrix([v_r * sp.cos(e3) + k1 * e1 - vL, k2 * v_r * s3 * e2 + k3 * e3 - omega])


# ------------------------------------------------------------------ §3.4
def eq58(nu_c1, nu_c2) -> sp.Matrix:
    """(58): ẋ_c = (ν_c1 + e4) cos θ, ẏ_c = (ν_c1 + e4) sin θ, θ̇ = ν_c2 + e5."""
    return sp.Matrix([(nu_c1 + e4) * sp.cos(theta), (nu_c1 + e4) * sp.sin(theta), nu_c2 + e5])


def eq59() -> sp.Matrix:
    """(59)."""
    return sp.Matrix([
        -k1 * e1 + k2 * v_r * s3 * e2**2 + k3 * e2 * e3 + e4 - e2 * e5,
        -k2 * v_r * s3 * e1 * e2 - k3 * e1 * e3 + v_r * sp.sin(e3) + e1 * e5,
        -k2 * v_r * s3 * e2 - k3 * e3 + e5,
    ])


def eq60() -> sp.Expr:
    """(60)."""
    return k2 / 2 * (e1**2 + e2**2) + e3**2 / 2


def eq61() -> sp.Expr:
    """(61)."""
    return (k2 * e1 * (-k1 * e1 + k2 * v_r * s3 * e2**2 + k3 * e2 * e3 + e4 - e2 * e5)
            + k2 * e2 * (-k2 * v_r * s3 * e1 * e2 - k3 * e1 * e3 + v_r * sp.sin(e3) + e1 * e5)
            + e3 * (-k2 * v_r * s3 * e2 - k3 * e3 + e5))


def eq62() -> sp.Expr:
    """(62)."""
    return -k1 * k2 * e1**2 - k3 * e3**2 + k2 * e1 * e4 + e3 * e5


def eq63_QP() -> tuple[sp.Matrix, sp.Matrix]:
    """(63): Q and P."""
    return sp.diag(k1 * k2, k3), sp.diag(k2, 1)


def _e13():
    return sp.Matrix([e1, e3])


def eq63() -> sp.Expr:
    """(63): V̇ = −e13ᵀQe13 + e13ᵀPe_c."""
    Q, P = eq63_QP()
    return (-_e13().T * Q * _e13() + _e13().T * P * sp.Matrix([e4, e5]))[0]


def eq64() -> tuple[sp.Expr, sp.Expr]:
    """(64): |e13ᵀPe_c| ≤ ‖e13‖₂‖P‖₂‖e_c‖₂ (lhs, rhs)."""
    _, P = eq63_QP()
    ec = sp.Matrix([e4, e5])
    return sp.Abs((_e13().T * P * ec)[0]), vec_norm(_e13()) * spectral_norm(P) * vec_norm(ec)


def eq65_rhs() -> sp.Expr:
    """(65): right-hand side."""
    Q, P = eq63_QP()
    return (-_e13().T * Q * _e13())[0] + vec_norm(_e13()) * spectral_norm(P) * vec_norm(sp.Matrix([e4, e5]))


def eq66_rhs(r13, r_c) -> sp.Expr:
    """(66): V̇ ≤ λ_min(Q)‖e13‖² + ‖e13‖‖P‖‖e_c‖ (as printed, no minus sign)."""
    Q, P = eq63_QP()
    return lambda_min(Q) * r13**2 + r13 * spectral_norm(P) * r_c


def eq67(r_c) -> sp.Expr:
    """(67): b13 = ‖P‖₂‖e_c‖₂ / λ_min(Q)."""
    Q, P = eq63_QP()
    return spectral_norm(P) * r_c / lambda_min(Q)


# ------------------------------------------------------------------ Theorem 1
def eq53_kinematic() -> sp.Expr:
    """(53): the terms before the bracket: k2e1(ωe2 − v_L + v_r cos e3) + k2e2(−ωe1 + v_r sin e3)
    + e3(−ω) − e_cᵀe_c."""
    return (k2 * e1 * (omega * e2 - vL + v_r * sp.cos(e3)) + k2 * e2 * (-omega * e1 + v_r * sp.sin(e3))
            + e3 * (-omega) - (e4**2 + e5**2))


def eq54_kinematic() -> sp.Expr:
    """(54): the first four terms."""
    return (-k2 * (k1 - k2 / 4) * e1**2 - (k3 - sp.Rational(1, 4)) * e3**2
            - (e4 - k2 / 2 * e1) ** 2 - (e5 - e3 / 2) ** 2)


def theorem1_conditions() -> list[sp.Expr]:
    """Before (54): 'defining k1 > k2/4, k2 > 0, k3 > 1/4' (each expression > 0)."""
    return [k1 - k2 / 4, k2, k3 - sp.Rational(1, 4)]


def assumption4_conditions() -> list[sp.Expr]:
    """Assumption 4: K = [k1 k2 k3 k5]ᵀ positive."""
    return [k1, k2, k3, k5]


def eq55_completed(K4min, r_c, z, C0, C1) -> sp.Expr:
    """After (55): K4min‖e_c‖ + κ(‖Z̃‖ − C3)² − C0 − κC3², C3 = (Z_M + C1/κ)/2."""
    C3 = (Z_M + C1 / kappa) / 2
    return K4min * r_c + kappa * (z - C3) ** 2 - C0 - kappa * C3**2


def eq51_robust_term(Zt_norm, Z_M, K_z, ec_norm) -> sp.Expr:
    """(51), first line: the robustifying term's part, −K_z(‖Z̃‖_F + Z_M)‖e_c‖² − e_cᵀe_c, as printed (with the
    tilde: (41) has ‖Ẑ‖_F)."""
    return -K_z * (Zt_norm + Z_M) * ec_norm**2 - ec_norm**2


def eq56(K4min, C0, C1) -> sp.Expr:
    """(56): b_c = (κC3² + C0)/K4min."""
    C3 = (Z_M + C1 / kappa) / 2
    return (kappa * C3**2 + C0) / K4min


def eq57(C0, C1) -> sp.Expr:
    """(57): b_z = C3 + sqrt(C3² + C0/κ)."""
    C3 = (Z_M + C1 / kappa) / 2
    return C3 + sp.sqrt(C3**2 + C0 / kappa)


# ------------------------------------------------------------------ §3.5
n1 = UndefinedSymbol("n1", real=True)  # printed in (69); the text defines no n1 (η1 is defined in (68))


def eq68() -> sp.Matrix:
    """(68)."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, s, 0], [0, 0, 1], [s, -c, 0]]) * sp.Matrix([x, y, theta])


def eq69() -> sp.Matrix:
    """(69): η̇1 = ν1, η̇2 = ν2, η̇3 = n1ν2."""
    return sp.Matrix([nu1, nu2, n1 * nu2])


def eq70_71() -> sp.Matrix:
    """(70) with ρ of (71)."""
    rho = (eta1**4 + eta2**4 + eta3**2) ** sp.Rational(1, 4)
    return sp.Matrix([-eta1 + eta3 / rho * sp.cos(t), -eta2 - eta3**2 / rho**3 * sp.sin(t)])


# ------------------------------------------------------------------ §2.3 and §3.3 (NN)
NN_INDEXED = {name: sp.IndexedBase(name) for name in ("w", "v", "theta_v", "theta_w", "x")}


def eq10a(m: int, Nh: int, n: int, sigma) -> sp.Matrix:
    """(10a): y_i = Σ_j [w_ij σ(Σ_k v_jk x_k + θ_vj) + θ_wi] (θ_wi inside the sum, as printed),
    over the indexed symbols NN_INDEXED (indices from 1)."""
    w, v, th_v, th_w, x_ = (NN_INDEXED[k] for k in ("w", "v", "theta_v", "theta_w", "x"))
    j, k = sp.symbols("j k", integer=True, positive=True)
    return sp.Matrix([
        sp.Sum(w[i, j] * sigma(sp.Sum(v[j, k] * x_[k], (k, 1, n)) + th_v[j]) + th_w[i], (j, 1, Nh))
        for i in range(1, m + 1)
    ])


def eq15(sigma_z) -> sp.Expr:
    """(15): ∂σ/∂z = σ(z)[1 − σ(z)]."""
    return sigma_z * (1 - sigma_z)


AUGMENTED = Convention(
    "§2.3 (seed line 96)",
    "the thresholds are the first columns of the weight matrices, so x and σ(·) are augmented by "
    "placing a 1 as their first element",
    augment_leading_one(("x", "sigma")))


def eq16_44(sig: sp.Matrix) -> sp.Matrix:
    """(16)/(44): σ̂' = diag{σ(V̂ᵀx)}[I − diag{σ(V̂ᵀx)}]  (N_h × N_h)."""
    D = sp.diag(*sig)
    return D * (sp.eye(len(sig)) - D)


def eq43a(F, sig_hat, sig_prime, Vhat, x_aug, ec, What, ec_norm) -> sp.Matrix:
    """(43a): Ŵ̇ = Fσ̂e_cᵀ − Fσ̂'V̂ᵀxe_cᵀ − κF‖e_c‖Ŵ."""
    return F * sig_hat * ec.T - F * sig_prime * Vhat.T * x_aug * ec.T - kappa * ec_norm * F * What


def eq43b(G, sig_hat, What, Vhat, x_aug, ec, ec_norm) -> sp.Matrix:
    """(43b): V̂̇ = Gx(σ̂ᵀŴe_c)ᵀ − κG‖e_c‖V̂  (σ̂ᵀ as printed)."""
    return G * x_aug * (sig_hat.T * What * ec).T - kappa * ec_norm * G * Vhat


# The operands of (27), (43) and (44) by their typeset names (a printed form of the dimensions).
SIG_HAT, SIG_HAT_PRIME, V_HAT, W_HAT, EC_NORM = r"\hat{\sigma}", r"\hat{\sigma}'", r"\hat{V}", r"\hat{W}", r"\|e_c\|"


def eq27_in_Vx(env) -> sp.Matrix:
    """V̂ᵀx with x of (27): x ≡ [νᵀ ν_cᵀ ν̇_cᵀ]ᵀ."""
    return env[V_HAT].T * env["x"]


def eq43a_of(env) -> sp.Matrix:
    """(43a) on the operands F, σ̂, σ̂' (of (44)), V̂, x, e_c, Ŵ, ‖e_c‖."""
    return eq43a(env["F"], env[SIG_HAT], env[SIG_HAT_PRIME], env[V_HAT], env["x"], env["e_c"], env[W_HAT],
                 env[EC_NORM])


def eq43b_of(env) -> sp.Matrix:
    """(43b) on the operands G, σ̂, Ŵ, V̂, x, e_c, ‖e_c‖."""
    return eq43b(env["G"], env[SIG_HAT], env[W_HAT], env[V_HAT], env["x"], env["e_c"], env[EC_NORM])


def section4_F_G() -> sp.Matrix:
    """§4: F = G = diag{10, 10}."""
    return sp.diag(10, 10)


def nn_symbols() -> dict[str, sp.MatrixSymbol]:
    """The typeset NN symbols of §3.3 (Definitions 5, 6; (33)), with their shapes in N_h, n, m:
    W, Ŵ, W̃; V, V̂, Ṽ; σ, σ̂, σ̃ (augmented); σ̂' (augmented gradient); x; O (the higher-order
    terms O(Ṽᵀx)); and σ̃', which (38) prints but the text defines nowhere."""
    Nh, n, m = sp.symbols("N_h n m", integer=True, positive=True)
    out: dict[str, sp.MatrixSymbol] = {}
    for acc, tex in (("", "{}"), ("hat", r"\hat{{{}}}"), ("tilde", r"\tilde{{{}}}")):
        out["W" + acc] = sp.MatrixSymbol(tex.format("W"), Nh + 1, m)
        out["V" + acc] = sp.MatrixSymbol(tex.format("V"), n + 1, Nh)
        out["sigma" + acc] = sp.MatrixSymbol(tex.format(r"\sigma"), Nh + 1, 1)
    out["sigmahat'"] = sp.MatrixSymbol(r"\hat{\sigma}'", Nh + 1, Nh)
    out["sigmatilde'"] = UndefinedMatrixSymbol(r"\tilde{\sigma}'", Nh + 1, Nh)
    out["x"] = sp.MatrixSymbol("x", n + 1, 1)
    out["O"] = sp.MatrixSymbol("O", Nh + 1, 1)
    return out


def eq37c() -> sp.MatrixExpr:
    """(37c) NN terms: W̃ᵀσ̂ + Wᵀσ̂ + W̃ᵀσ̂ (as printed)."""
    s = nn_symbols()
    return sp.MatAdd(s["Wtilde"].T * s["sigmahat"], s["W"].T * s["sigmahat"], s["Wtilde"].T * s["sigmahat"])


def eq37b(Wt, sig_hat, W, sig_t) -> sp.Matrix:
    """(37b) NN terms: W̃ᵀσ̂ + Wᵀσ̃."""
    return Wt.T * sig_hat + W.T * sig_t


def eq38_39() -> sp.MatrixExpr:
    """(38) NN terms with w of (39) (ε, τ̄_d, γ left out): W̃ᵀ(σ̂ − σ̂'Ṽᵀx) + Wᵀσ̃'Ṽᵀx + w,
    w = W̃ᵀσ̂'Vᵀx + WᵀO(Ṽᵀx); σ̃' as printed (undefined)."""
    s = nn_symbols()
    Wt, W, sh, shp, stp, Vt, V, x_ = (s[k] for k in ("Wtilde", "W", "sigmahat", "sigmahat'", "sigmatilde'",
                                                     "Vtilde", "V", "x"))
    w = sp.MatAdd(Wt.T * shp * V.T * x_, W.T * s["O"])
    return sp.MatAdd(Wt.T * sp.MatAdd(sh, -shp * Vt.T * x_), W.T * stp * Vt.T * x_, w)


def eq48_traces(Wt, Vt, Finv, Ginv, Wt_dot, Vt_dot, sig_hat, sig_prime, Vhat, What, x_aug, ec) -> sp.Expr:
    """(48): the two trace terms of V̇1."""
    a = Wt.T * (Finv * Wt_dot + sig_hat * ec.T - sig_prime * Vhat.T * x_aug * ec.T)
    b = Vt.T * (Ginv * Vt_dot + x_aug * ec.T * What.T * sig_prime)
    return a.trace() + b.trace()


def eq49_traces(Zt, Z, ec_norm) -> sp.Expr:
    """(49): κ‖e_c‖ tr{Z̃ᵀ(Z − Z̃)}."""
    return kappa * ec_norm * (Zt.T * (Z - Zt)).trace()
