"""The report of :mod:`.kinematic_bound`: report.md and results.json under verify/theorem1/kinematic-bound/."""

from __future__ import annotations

import json

from .kinematic_bound import ALPHA, MAX_BOXES, STEPS, KinematicBound

FILES = ("report.md", "results.json")


def _g(v: float) -> str:
    return f"{v:.4g}"


def results_json(r: KinematicBound) -> str:
    """The certified numbers (rounded outward), the simulated worst cases (rounded down) and their ratios."""
    data = {"scenario": r.scenario, "gains": r.gains, "ebar_source": r.ebar_source,
            "excitation": "epsilon = 0 (g = sin t), x_r on the periodic orbit of (23b): "
                          "v_r(t) = (sin t + k5 cos t)/(1 + k5^2)",
            "candidate": "W = (k2 e1^2 + k2 e2^2 + e3^2)/2 + alpha v_r e2 e3 - (alpha k2/2) v_r v_r' e2^2",
            "level": "c = c_over_ebar2 * ebar^2 (float product)", "rows": r.rows, "closure": r.closure}
    return json.dumps(data, indent=1, ensure_ascii=False, sort_keys=True) + "\n"


def markdown(r: KinematicBound) -> str:
    """report.md."""
    k = r.gains
    lines = [
        "# A certified bound on all of e_p for the kinematic loop (59)",
        "",
        f"Design `{r.scenario}`: k1 = {k['k1']:g}, k2 = {k['k2']:g}, k3 = {k['k3']:g}, k5 = {k['k5']:g}. "
        "Reproduce with `nnstab kinematic-bound` (the timings are printed, not committed).",
        "",
        "**The question.** (59) with the law (21)–(23) and an input ‖e_c‖ ≤ ē: is every e_p = (e1, e2, e3) bounded, "
        "and by how much? V of (60) cannot say: V̇ of (62) has no e2 term, so (67) bounds e13 = (e1, e3) only.",
        "",
        "**Stated excitation.** ε = 0 in (23c) (g ≡ sin t, the case the proof covers; the switch of ε > 0 is not "
        "covered) and x_r on the periodic orbit of (23b), so v_r(t) = (sin t + k5 cos t)/(1 + k5²), 2π-periodic. "
        "A start with x_r off the orbit adds a term decaying like e^(−k5 t) to v_r, which this certificate does not "
        "cover.",
        "",
        "**The certificate.** W(e, t) = ½(k2e1² + k2e2² + e3²) + α v_r e2e3 − (αk2/2) v_r v̇_r e2² "
        f"(α = {ALPHA}): V of (60) plus a cross term through which the excitation makes e2² decrease on average, "
        "and a periodic e2² term that removes the oscillating part of that decrease. Along (59), "
        "Ẇ ≤ F = ∇W·f0 + ∂W/∂t + ē‖Bᵀ∇W‖ for every ‖e_c‖ ≤ ē. F < 0 on the whole surface {W(·, t) = c}, "
        "t ∈ [0, 2π], is proved by branch and bound over boxes of (e1, e2, e3, t) in outward-rounded interval "
        "arithmetic (mean value forms; sin t, cos t from Arb balls; sin, sinc of e3 from Taylor polynomials with "
        "their remainder): then {W ≤ c} is forward invariant for every measurable e_c(t) with ‖e_c‖ ≤ ē, in "
        "particular from e_p(0) = 0. The bounds on |e1|, |e2|, |e3|, ‖e_p‖ over {W ≤ c} are enclosed from W's "
        f"matrix P(t) on 256 time cells, rounded up. Levels tried: c = ({', '.join(map(str, STEPS))})·ē², "
        f"smallest first, at most {MAX_BOXES} boxes each. `sound` is the label of every certified number below.",
        "",
        "**Simulated worst case.** (59) from e_p = 0 over 12 periods (RK4, 400 steps a period, e_c held over a "
        "step) under disturbances that seek the worst case: greedy feedbacks maximising d‖e_p‖²/dt and Ẇ, "
        "bang-bang e5 = ē·sign v_r (with e4 = ±ē too), 8 constant and 6 rotating directions of e_c; the largest "
        "over them, rounded down (a lower bound of the true worst case). "
        f"ē runs up to {r.ebar_source}.",
        "",
        "| ē | verdict | c/ē² | boxes | certified ‖e_p‖ | simulated ‖e_p‖ | ratio | certified \\|e2\\| | "
        "simulated \\|e2\\| | ratio | certified \\|e1\\|, \\|e3\\| | simulated \\|e1\\|, \\|e3\\| | worst policy |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in r.rows:
        s = row["simulated"]
        if row["verdict"] == "holds":
            c, q = row["certified"], row["ratio"]
            lines.append(f"| {_g(row['ebar'])} | **holds** | {row['c_over_ebar2']} | {row['boxes']} | {_g(c['e_p'])} "
                         f"| {_g(s['e_p'])} | {_g(q['e_p'])} | {_g(c['e2'])} | {_g(s['e2'])} | {_g(q['e2'])} | "
                         f"{_g(c['e1'])}, {_g(c['e3'])} | {_g(s['e1'])}, {_g(s['e3'])} | {row['worst_policy']} |")
        else:
            lines.append(f"| {_g(row['ebar'])} | **{row['verdict']}** | — | — | — | {_g(s['e_p'])} | — | — | "
                         f"{_g(s['e2'])} | — | — | {_g(s['e1'])}, {_g(s['e3'])} | {row['worst_policy']} |")
    held = [row for row in r.rows if row["verdict"] == "holds"]
    lines.append("")
    if held:
        worst = max(row["ratio"]["e_p"] for row in held)
        lines.append(f"Certified for {len(held)} of {len(r.rows)} values of ē; the largest ratio certified / "
                     f"simulated of ‖e_p‖ is {_g(worst)} (target ≤ 10). Every try is in results.json.")
    else:
        lines.append("Nothing certified.")
    lines += ["", "What this is not: a bound for the whole loop (e_c is an input here, not the NN loop's error), for "
              "the switch of ε > 0, or for v_r off its periodic orbit."]
    if r.closure is not None:
        lines += ["", *closure_lines(r.closure)]
    return "\n".join(lines) + "\n"


def closure_lines(c: dict) -> list[str]:
    """Section 2: the search of item 3b."""
    f = c["fitted"]
    out = [
        "## 2. Whole loop: constants that close Theorem 1's argument (item 3b)",
        "",
        "Theorem 1's constants from `verification/theorem1.py` (read-only) at the committed design's U_x, c1, c2, "
        "ε_N and fitted weights, over a ladder of K4 = k4·I, with κ, Z_M, N_h and the input scaling minimised out "
        "where the bound allows it in closed form:",
        "",
        f"- (i) the fitted ideal weights (Z_M = ‖Z‖_F = {f['Z_M']:.4g}, N_h = {c['N_h']}, inputs unscaled): for "
        f"every κ > 0, κC3² ≥ Z_M·C1 (AM–GM), so b_c ≥ (Z_M·C1 + C0)/K4min, reached at κ* = C1/Z_M = "
        f"{f['kappa_star']:.4g} (exact algebra on the committed constants; other N_h or input scalings need a new "
        "fit and are not searched here);",
        f"- (ii) ideal weights Z = 0, allowed by Assumption 1 with ε_N = sup‖f‖ over U_x ≤ {c['sup_f']:.4g} "
        "(Arb over the committed U_x box, `sound`): Lemma 3 gives C1 = C2 = c3·Z_M = 0, (42) is K_z > 0, and "
        f"b_c = (ε_N + d_M)/K4min with d_M = {c['d_M']:.4g}, the same for every κ, N_h and input scaling (and for "
        "any Z_M ≥ 0 in (41)).",
        "",
        f"The argument closes when b_c ≤ E_c = {c['E_c']:g} (the e_c box U_x was built with) and b_c is within "
        f"{c['target_ratio']:g}× of the max ‖e_c‖ of the design's NN run simulated at that K4 (`nnstab` RK4 at the "
        "design's dt; dt·K4/min(m, I + d²m) is shown, RK4 is stable below 2.78 on the real axis). The ladder "
        f"includes K4 = {c['K4_threshold_zero_weights']:g}, 1 % above (ε_N + d_M)/E_c, where b_c of (ii) first "
        "drops below E_c.",
        "",
        "| K4 | b_c (i), min over κ | b_c (ii), Z = 0 | simulated max ‖e_c‖ | dt·stiffness | ratio (i) | "
        "ratio (ii) | closes (i) | closes (ii) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in c["rows"]:
        out.append(f"| {row['K4']:g} | {row['b_c_fitted_min_over_kappa']:.4g} | {row['b_c_zero_weights']:.4g} | "
                   f"{row['simulated_max_ec']:.4g} | {row['dt_times_stiffness']:.3g} | {row['ratio_fitted']:.4g} | "
                   f"{row['ratio_zero_weights']:.4g} | {'**yes**' if row['closes_fitted'] else 'no'} | "
                   f"{'**yes**' if row['closes_zero_weights'] else 'no'} |")
    closing = [row["K4"] for row in c["rows"] if row["closes_zero_weights"] or row["closes_fitted"]]
    out += ["", (f"Closes at K4 = {', '.join(f'{k:g}' for k in closing)}, with Z = 0 only: the bound that closes is "
                 "the robust high-gain one, in which the NN's approximation plays no part." if closing else
                 "Closes nowhere on the ladder."),
            "",
            "Not proved here: that the run stays in the box P of primitives U_x was built from (e_p in the level "
            "box of (60), |v_r| ≤ 2); section 1 bounds e_p only for ε = 0 and v_r on its orbit. b_c is the radius "
            "where V̇ < 0 may fail, not yet an ultimate bound of the trajectory (that needs V's level sets)."]
    return out


def files(r: KinematicBound) -> dict[str, str]:
    """The committed files."""
    return {"report.md": markdown(r), "results.json": results_json(r)}


def summary_lines(r: KinematicBound) -> list[str]:
    """What the command prints."""
    out = []
    for row in r.rows:
        if row["verdict"] == "holds":
            out.append(f"ē = {row['ebar']:g}: holds, ‖e_p‖ ≤ {row['certified']['e_p']:g} (simulated "
                       f"{row['simulated']['e_p']:g}, ratio {row['ratio']['e_p']:g})")
        else:
            out.append(f"ē = {row['ebar']:g}: {row['verdict']}")
    return out
