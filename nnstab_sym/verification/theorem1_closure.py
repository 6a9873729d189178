"""Issue #27 item 3b: do constants exist that make Theorem 1's argument close with b_c within 100× of the simulated
‖e_c‖? A search over K4 with κ, Z_M, N_h and the input scaling where the bound can be minimised over them in closed
form, using theorem1.py's constants code read-only.

Two families. (i) The paper's route, the fitted ideal weights (Z_M = ‖Z‖_F of the fit): whatever κ, N_h and input
scaling, κC3² ≥ Z_M·C1 (AM–GM on κZ_M²/4 + Z_M C1/2 + C1²/(4κ)), so b_c ≥ (Z_M·C1 + C0)/K4min, exact. (ii) Ideal
weights Z = 0 (allowed: Assumption 1 asks only some Z with ‖f − Wᵀσ(Vᵀx)‖ ≤ ε_N on U_x): then C1 = C2 = c3·Z_M = 0
in Lemma 3, (42) is K_z > 0, b_c = (ε_N + d_M)/K4min for every κ, N_h and input scaling, with ε_N = sup_{U_x}‖f‖
enclosed by Arb over U_x (sound). The argument closes when b_c ≤ E_c (the e_c box U_x was built with); the ratio is
b_c over the max ‖e_c‖ of the design's NN run simulated at that K4 (the design's Z_M = 10 in (41): with Z = 0
the argument holds for any Z_M ≥ 0 there, the term only adds −K_z Z_M‖e_c‖² to V̇).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from flint import arb

from ..simulation.integrate import simulate
from ..simulation.scenario import Design
from .intervals import compile_interval, interval
from .theorem1 import X_SYMS, Const, d_M, design_values, lemma_constants, true_f

K4_LADDER = (25.0, 100.0, 400.0, 1600.0, 6400.0)
TARGET_RATIO = 100.0


def sup_f(p: dict[str, float], U_x: list[tuple[float, float]]) -> float:
    """A sound upper bound of sup ‖f(x)‖ over the box U_x: Arb enclosures of each entry of f over the box (f is
    affine in ν̇_c and bilinear in ω, ν_c, so one box is tight enough), ‖f‖ ≤ √Σ sup|f_i|², rounded up."""
    f, _ = true_f(p)
    box = [interval(lo, hi) for lo, hi in U_x]
    sq = arb(0)
    for fi in f:
        b = compile_interval(fi, X_SYMS)(box)
        m = b.abs_upper()
        sq += m * m
    return float(np.nextafter(float(sq.sqrt().upper()), np.inf))


def _bc(K4: float, kap: float, C0: float, C1: float, ZM: float) -> float:
    """b_c of (56), (κC3² + C0)/K4min with C3 = (Z_M + C1/κ)/2."""
    C3 = (ZM + C1 / kap) / 2
    return (kap * C3**2 + C0) / K4


def closure(sc: Design, committed: dict, ebar_design: float) -> dict:
    """The search over the K4 ladder for both families, from the committed Theorem 1 results of the design
    (U_x, c1, c2, ε_N, Z_M of the fit)."""
    p = design_values(sc)
    nh = sc.n_hidden
    U_x = [tuple(committed["set"]["U_x"][k]) for k in ("v_L", "omega", "nu_c1", "nu_c2", "nuc_dot1", "nuc_dot2")]
    cs = committed["constants"]
    Ec = committed["set"]["spec"]["ec_max"]
    dM = d_M(p)
    c1 = Const("c1", cs["c1"]["value"], "committed", cs["c1"]["guarantee"], "34")
    c2 = Const("c2", cs["c2"]["value"], "committed", cs["c2"]["guarantee"], "34")
    eps_fit = Const("ε_N", cs["ε_N"]["value"], "committed", cs["ε_N"]["guarantee"], "12")
    Z_fit = Const("Z_M", cs["Z_M"]["value"], "committed", "exact", "A1")
    L_fit = lemma_constants(eps_fit, dM, Z_fit, c1, c2, nh)
    F = sup_f(p, U_x)
    L_zero = lemma_constants(Const("ε_N", F, "Arb: sup ‖f‖ over U_x", "sound", "12"), dM,
                             Const("Z_M", 0.0, "Z = 0", "exact", "A1"), c1, c2, nh)
    kap_star = L_fit["C1"].value / Z_fit.value
    # family (ii) closes b_c ≤ E_c from K4 = (ε_N + d_M)/E_c on: that rung, 1 % above and rounded up to 3 digits
    threshold = _sig(1.01 * L_zero["C0"].value / Ec, 3, up=True)
    rows = []
    for K4 in sorted({*K4_LADDER, threshold}):
        bc_fit = _bc(K4, kap_star, L_fit["C0"].value, L_fit["C1"].value, Z_fit.value)
        bc_zero = _bc(K4, 1.0, L_zero["C0"].value, 0.0, 0.0)
        s2 = replace(sc, params=dict(sc.params) | {"k4_1": K4, "k4_2": K4})
        tr = simulate(s2, "nn")
        ec = float(np.linalg.norm(tr.out["e_c"], axis=1).max())
        finite = bool(np.isfinite(tr.X).all())
        stiff = K4 / min(p["m"], p["I"] + p["d"] ** 2 * p["m"]) * sc.dt  # RK4 is stable on the real axis to 2.78
        rows.append({"K4": K4, "b_c_fitted_min_over_kappa": _sig(bc_fit, up=True),
                     "b_c_zero_weights": _sig(bc_zero, up=True), "simulated_max_ec": _sig(ec),
                     "finite": finite, "dt_times_stiffness": _sig(stiff, 3),
                     "ratio_zero_weights": _sig(bc_zero / ec, up=True),
                     "ratio_fitted": _sig(bc_fit / ec, up=True),
                     "closes_zero_weights": bool(bc_zero <= Ec and bc_zero / ec <= TARGET_RATIO and finite),
                     "closes_fitted": bool(bc_fit <= Ec and bc_fit / ec <= TARGET_RATIO and finite)})
    return {"E_c": Ec, "K4_threshold_zero_weights": threshold, "sup_f": _sig(F, up=True),
            "d_M": _sig(dM.value, up=True), "N_h": nh,
            "fitted": {"Z_M": Z_fit.value, "C0": L_fit["C0"].value, "C1": L_fit["C1"].value,
                       "kappa_star": _sig(kap_star), "eps_N": eps_fit.value},
            "ebar_design": ebar_design, "target_ratio": TARGET_RATIO, "rows": rows}


def _sig(v: float, digits: int = 4, up: bool = False) -> float:
    """v to ``digits`` significant digits (rounded up when ``up``: a bound stays a bound)."""
    if v == 0 or not math.isfinite(v):
        return v
    e = math.floor(math.log10(abs(v))) - digits + 1
    q = v / 10**e
    q = math.ceil(q) if up else round(q)
    return float(f"{q * 10**e:.{digits}g}") if not up else float(f"{q}e{e}")
