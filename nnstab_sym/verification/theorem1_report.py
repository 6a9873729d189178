"""`nnstab theorem`: the files of one design's Theorem 1 report (report.md, results.json, figures)."""

from __future__ import annotations

import json

import numpy as np

from ..simulation.figures import STYLE, png_bytes, subplots
from .theorem1 import IN_P, X_NAMES, Theorem1Result, _round

#: the audit claims of the proof's gaps (verify/derivation/diffdrive/report.md decides them)
GAP_CLAIMS = ("t1.gap-e2", "t1.gap-switch", "t1.smooth-switch", "t1.eq51-robust", "t1.eq51-valid")
ULTIMATE = ("√(λmax/λmin)·b_c", "‖e_c‖ ultimate", "‖Z̃‖_F ultimate")

FILES = ("report.md", "results.json", "bounds.png", "set.png")


def _g(v: float | None) -> str:
    return "—" if v is None else f"{v:.4g}"


def _pair(v) -> str:
    return "—" if v is None else f"[{v[0]:.4g}, {v[1]:.4g}]"


def _t(v: float | None) -> str:
    return "never (outside at the end)" if v is None else f"{v:.3g} s"


def results_json(r: Theorem1Result) -> dict:
    """results.json of a Theorem 1 report as a dict: the set, U_x and the run's envelope, the fit, ε_N, the constants
    and bounds, the (55)–(57) certificate, the findings, the run and the design direction."""
    c = r.claim
    return {
        "scenario": r.scenario.name,
        "set": {"spec": {k: getattr(r.spec, k) for k in r.spec.__dataclass_fields__},
                "primitives": {k: [_round(a), _round(b)] for k, (a, b) in r.cset.primitives.items()},
                "level_V60": _round(r.cset.level), "enclosure_boxes": r.cset.boxes,
                "U_x": {n: [_round(a), _round(b)] for n, (a, b) in zip(X_NAMES, r.cset.U_x, strict=True)},
                "visited": {n: [_round(a), _round(b)] for n, (a, b) in zip(X_NAMES, r.envelope, strict=True)}},
        "fit": {"rms": _round(r.fit.rms), "nfev": r.fit.nfev, "W": np.round(r.fit.W, 8).tolist(),
                "V": np.round(r.fit.V, 8).tolist()},
        "epsilon_N": {"sampled_max": _round(r.eps.sampled), "lower": r.eps.lower.to_json(),
                      "search": r.eps.search.to_json(),
                      "certificates": [{"bound": b, **c.to_json()} for b, c in r.eps.attempts],
                      "used": r.eps.value.to_json()},
        "constants": {k: v.to_json() for k, v in r.constants.items()},
        "bounds": {k: v.to_json() for k, v in r.bounds.items()},
        "claim_55_57": None if c is None else c.to_json(),
        "beside": {"input_scale": r.input_scale, "rows": [a.to_json() for a in r.alternatives],
                   "scaled_epsilon_N": None if r.scaled_eps is None else
                   {"lower": r.scaled_eps.lower.to_json(), "used": r.scaled_eps.value.to_json(),
                    "certificates": [{"bound": b, **c.to_json()} for b, c in r.scaled_eps.attempts]}},
        "findings": r.findings,
        "run": None if r.run is None else {"max_abs_ec": r.run["max_abs_ec"], **r.run["rows"],
                                           "jumps": r.run["jumps"],
                                           "primitives": {k: [_round(a), _round(b)]
                                                          for k, (a, b) in r.run["primitives"].items()}},
        "design_direction": r.design,
    }


def _larger(r: Theorem1Result) -> str:
    """Whether IPOPT found a larger error than the samples: only when confirmed, the Arb lower end at its end point
    above the samples' max once both are rounded down to the same 4 digits (never a margin of rounding)."""
    from .methods import round_down

    sampled, found = round_down(r.eps.sampled, 4), round_down(r.eps.search.value, 4)
    if found > sampled:
        return (f"IPOPT found a larger error than the samples, confirmed: {found:.4g} > {sampled:.4g} "
                "(Arb lower end, both rounded down to 4 digits)")
    return f"IPOPT found no error larger than the samples' {sampled:.4g} beyond the 4-digit rounding"


def _const_rows(items) -> list[str]:
    rows = ["| constant | value | formula | equations | method | guarantee |", "|---|---|---|---|---|---|"]
    for c in items:
        rows.append(f"| {c.name} | {c.value:.4g} | {c.formula or '—'} | {c.equations} | {c.method} | `{c.guarantee}` |")
    return rows


def markdown(r: Theorem1Result) -> str:
    """report.md of a Theorem 1 report: the set U_x, the ideal weights, ε_N, the other constants, the bounds, the run
    against them and the design direction, each with its method and guarantee."""
    sc, s = r.scenario, r.spec
    k = r.constants
    b = r.bounds
    L = [f"# Theorem 1 in numbers: {sc.name}", "",
         f"{sc.description}", "",
         "Every constant of Theorem 1 (§3.3) computed for this design, with its method and guarantee label "
         "(`exact`, `sound`, `statistical`, `falsification`); a bound takes the weakest label of its inputs. "
         "Reproduce with `nnstab theorem " + sc.name + "` (the timings are printed, not committed).", "",
         "## 1. The compact set U_x (Lemma 1, (34))", "",
         f"Primitives P (stated choices): e_p in the box around the level set V(60) ≤ {r.cset.level:.4g} through "
         f"e_p(0) (level factor {s.level:g}); |x_r| ≤ max(|x_r(0)|, 1/k5) by (23b) with |g| ≤ 1, hence "
         "|v_r| ≤ k5·max(|x_r(0)|, 1/k5) + 1 (23a) and v̇_r = −k5v_r + ġ with |ġ| ≤ 1; "
         f"|e4|, |e5| ≤ E_c = {s.ec_max:g} (a choice, checked against b_c below); SincD(e3) of (22) enclosed by "
         "|SincD(e3)| ≤ |e3|/3.", "",
         "| primitive | range |", "|---|---|"]
    what = {"c_g": "ġ of (23c), v̇_r = −k5v_r + ġ", "s_D": "stands for SincD(e3) in (22)"}
    L[-2:] = ["| primitive | range | visited by the run | note |", "|---|---|---|---|"]
    seen = r.run["primitives"] if r.run is not None else {}
    L += [f"| {n} | [{lo:.4g}, {hi:.4g}] | {_pair(seen.get(n))} | {what.get(n, '')} |"
          for n, (lo, hi) in r.cset.primitives.items()]
    L += ["", f"U_x is the box hull of x = [ν, ν_c, ν̇_c] of (27) over P, enclosed with Arb balls on a grid of "
          f"{r.cset.boxes} boxes (`sound`; x is linear in e_c, so e_c is not split). Beside it, the envelope the "
          "simulated run of the NN controller visits:", "",
          "| x | U_x (sound hull) | visited by the run | visited / U_x half-width |", "|---|---|---|---|"]
    for n, (lo, hi), (a, bb) in zip(X_NAMES, r.cset.U_x, r.envelope or [(np.nan, np.nan)] * 6, strict=True):
        frac = max(abs(a), abs(bb)) / max(abs(lo), abs(hi))
        L.append(f"| {n} | [{lo:.4g}, {hi:.4g}] | [{a:.4g}, {bb:.4g}] | {frac:.3g} |")
    L += ["", "## 2. Ideal weights W, V (Assumption 1)", "",
          f"The NN target is f(x) of (26) at the true plant without its Coulomb part: M̄ν̇_c + V̄_m(ω)ν_c + F̄_visc(ν) "
          f"(the Coulomb friction |fc·tanh(v/v_s)| < |fc| is bounded and counted in d_M). Fitted with the design's "
          f"N_h = {sc.n_hidden} sigmoid neurons and the layout of (10), (27) by SciPy `least_squares` (Levenberg–"
          f"Marquardt, analytic Jacobian) on {s.fit_samples} seeded uniform samples of "
          + ("U_x" if sc.input_scale is None else "the box [−1, 1]⁶ (widened where U_x/h is wider) of the design's "
             "scaled input x_s = x/h, h = [" + ", ".join(f"{v:g}" for v in sc.input_scale) + "] "
             "(controller.input_scale; its ε_N below is on U_x, c1, c2 are of x_s)")
          + f" (seed {s.fit_seed}), "
          f"ridge {s.ridge:g} on Z: "
          f"{r.fit.nfev} evaluations, RMS residual {r.fit.rms:.4g}, Z_M = ‖Z‖_F = {k['Z_M'].value:.4g} (`exact`: "
          "the norm of the weights that the next step measures ε_N for).", "",
          "## 3. ε_N of (12) on U_x", "",
          f"- lower bound: max of {s.eps_samples} seeded samples of U_x = {r.eps.sampled:.4g}, then IPOPT's ascent "
          f"of ‖f − NN‖ (`methods.maximum_search`) from the {s.eps_starts} worst samples, {r.eps.search.converged} of "
          f"them converged: {r.eps.lower.value:.4g} (`statistical`: the error at a point of U_x, enclosed by Arb and "
          "rounded down to 4 digits, so a lower bound of ε_N whatever the CPU); " + _larger(r),
          "- sound upper bound: `methods.certificate` (Arb branch and bound) of ‖f − NN‖ < ε̄ on the 6-D U_x, "
          f"ε̄ = factor·(lower bound), largest factor first, at most {s.cert_boxes} boxes per try:", ""]
    L += ["| ε̄ | verdict | boxes | certified fraction | undecided fraction |", "|---|---|---|---|---|"]
    L += [f"| {bnd:g} | **{c.verdict}** | {c.samples} | {(c.fractions or {}).get('certified', 0):.3g} | "
          f"{(c.fractions or {}).get('undecided', 0):.3g} |" for bnd, c in r.eps.attempts]
    L += ["",
          f"- used: ε_N = {k['ε_N'].value:.4g}, `{k['ε_N'].guarantee}` — {k['ε_N'].method}", "",
          "## 4. The other constants (Lemmas 1–3, (40))", "",
          "Lemma 2 and 3 as in Lewis et al. (1996): ‖σ(Vᵀx) − σ(V̂ᵀx)‖ ≤ √N_h, ‖σ̂′‖₂ ≤ 1/4 (44), ‖W‖_F, ‖V‖_F ≤ Z_M, "
          "‖W̃‖_F, ‖Ṽ‖_F ≤ ‖Z̃‖_F and Lemma 1's ‖x‖ ≤ c1 + c2‖e_c‖ give ‖O(Ṽᵀx)‖ ≤ c3 + c4‖Ṽ‖_F + c5‖Ṽ‖_F‖e_c‖ (35) "
          "and, term by term in w of (39), ‖w‖ ≤ C0 + C1‖Z̃‖_F + C2‖Z̃‖_F‖e_c‖ (40) with C0 = ε_N + d_M + c3Z_M, "
          "C1 = c1Z_M/2, C2 = c2Z_M/2.", ""]
    L += _const_rows(k[n] for n in ("c1", "c2", "Z_M", "ε_N", "d_M", "c3", "c4", "c5", "C0", "C1", "C2", "K4min", "κ"))
    L += ["", "## 5. The bounds (56), (57), (67) and the ultimate bounds", "",
          "What each number is: b_c and b_z are the radii of the region B = {‖e_c‖ ≤ b_c, ‖Z̃‖_F ≤ b_z} outside "
          "which V̇ < 0 by (55)–(57); inside B, V̇ < 0 may fail. They are not ultimate bounds: a solution that leaves "
          "B can rise until V1's level set through B, so the ultimate bounds are those of that level set, "
          "at least √(λmax(M̄)/λmin(M̄))·b_c for ‖e_c‖ (λ of M̄ enclosed by Arb). "
          f"The label `{IN_P}` says what these bounds rest on: Lemma 1's c1, c2 and the certificate of ε_N hold on "
          "the box P (and U_x); that the state stays in P is assumed, not proved (the run is checked against it "
          "in §1). They are Theorem 1's, so they also need (42), checked in the findings.", ""]
    L += _const_rows(b[n] for n in ("C3", "b_c", "b_z", "b13/‖e_c‖", "b13", *ULTIMATE) if n in b)
    L += ["", "For ‖e_p‖: (67) bounds e13 = (e1, e3) only, ultimately ‖e13‖ ≤ b13(‖e_c‖) ≤ b13(b_c) as the paper "
          "reads it; e2 is not in V̇'s negative part, so (67) says nothing of it (audit claim `t1.gap-e2`).", ""]
    if r.alternatives:
        hs = ', '.join(f'{v:g}' for v in r.input_scale)
        L += ["### Beside the paper's choice: what is and is not structural", "",
              ("The same constants with the net's inputs scaled to U_x (x_s = x/h with h_i = max|x_i| over U_x, "
               f"h = [{hs}], a net fitted as in §2 on the scaled inputs, its "
               "ε_N certified as in §3, first at the factor ε̄/(lower bound) that proved the paper's net alone, "
               "Lemma 1's c1, c2 of x_s from the same Arb enclosures)" if sc.input_scale is None else
               f"This design's net takes x_s = x/h (controller.input_scale, h = [{hs}]): its rows are §2–5's "
               "constants. Beside them, the paper's choice: a net on the unscaled inputs, fitted as in §2 on U_x, "
               "its ε_N certified as in §3, Lemma 1's c1, c2 of x")
              + ", and with separate "
              "norms ‖W‖_F ≤ W_M, ‖V‖_F ≤ V_M in Lemma 3 (C0 = ε_N + d_M + c3W_M, C1 = c1(W_M + V_M)/4, C2 = "
              "c2(W_M + V_M)/4; the e-modification keeps Z_M), at the design's K4min and κ. "
              + ("These are the constants of a controller whose net takes x_s (computed here, not simulated: the run "
                 "of §6 is the design's):" if sc.input_scale is None else
                 "The paper's rows are computed, not simulated (the run of §6 is the design's):"), "",
              "| choice | c1 | c2 | W_M | V_M | Z_M | ε_N | C0 | C1 | C2 | b_c (56) | b_c / paper's |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        base = r.alternatives[0].b_c
        for a in r.alternatives:
            L.append(f"| {a.label} | {a.c1:.4g} | {a.c2:.4g} | {a.W_M:.4g} | {a.V_M:.4g} | {a.Z_M:.4g} | "
                     f"{a.eps_N:.4g} (`{a.eps_guarantee}`) | {a.C0:.4g} | {a.C1:.4g} | {a.C2:.4g} | {a.b_c:.4g} | "
                     f"{a.b_c / base:.3g} |")
        L.append("")
    L += ["Findings:", ""]
    L += [f"- {f}" for f in r.findings]
    if r.claim is not None:
        c = r.claim
        L += ["", f"Claim `{c.claim.id}` — {c.claim.statement} — through the sound certificate "
              f"(`methods.certificate`, {c.technique}): **{c.verdict}** ({c.detail}).", ""]
    if r.run is not None:
        L += ["## 6. Held against the simulated run (NN controller)", "",
              "‖Z̃(t)‖_F is measured against the fitted Z (ideal weights are not unique: any permutation of the hidden "
              "neurons is as ideal). Ratio = actual/bound (how conservative the theorem is), where the bound is > 0. "
              f"The run's max |e4|, |e5| = {r.run['max_abs_ec'][0]:.4g}, {r.run['max_abs_ec'][1]:.4g}: "
              + ("inside" if max(r.run["max_abs_ec"]) <= s.ec_max else "**outside**")
              + f" the box |e4|, |e5| ≤ E_c = {s.ec_max:g} that U_x assumes. (67) does not say that ‖e13(t)‖ stays "
              "below b13(‖e_c(t)‖), only that V of (60) decreases while it is above; the row shows how often it is.",
              "",
              "| comparison | max actual | stays inside after | fraction of time inside | max ratio | "
              "max ratio, second half |", "|---|---|---|---|---|---|"]
        for name, row in r.run["rows"].items():
            L.append(f"| {name} | {_g(row['max_actual'])} | {_t(row['stays_inside_after'])} | "
                     f"{row['fraction_inside']:.3g} | {_g(row['max_ratio'])} | {_g(row['max_ratio_second_half'])} |")
        L += ["", "![bounds](bounds.png)", "", "![set](set.png)", ""]
        L += _gaps(r)
    if r.design is not None:
        d = r.design
        L += ["## 8. Design direction", "",
              f"K4 does not enter C0–C2 (U_x is fixed by the set's choices), so (56) gives b_c < {d['target_b_c']:g} "
              f"for K4min > (κC3² + C0)/target = {_g(d['K4min_at_design_kappa'])} at the design's κ; "
              f"κC3² is least at κ* = C1/Z_M = {_g(d['kappa_star'])}, where it is Z_M·C1, so the smallest gain is "
              f"K4min > (Z_M·C1 + C0)/target = {_g(d['K4min_at_kappa_star'])} at κ*; (42) then needs "
              f"K_z > C2 = {_g(d['K_z_needed'])}.", ""]
        sim = d["simulation"]
        if sim["done"]:
            L.append(f"Simulated at that gain for {sim['horizon']:g} s with dt = {sim['dt']:.3g} s: max ‖e_c‖ = "
                     f"{_g(sim['max_ec'])}, final ‖e_c‖ = {_g(sim['final_ec'])}, finite: {sim['finite']}.")
        else:
            L.append(f"Not simulated: {sim['reason']}.")
        L.append("")
    return "\n".join(L)


def _gaps(r: Theorem1Result) -> list[str]:
    """§ The gaps of the proof: the audit claims that decide them, and this run's measured jumps of e_c, ν_c."""
    j = r.run["jumps"]
    law = r.scenario.law
    L = ["## 7. The gaps of the proof, in this run", "",
         "The audit decides three gaps of Theorem 1's proof (`nnstab derive`, verify/derivation/diffdrive/report.md, "
         "claims " + ", ".join(f"`{c}`" for c in GAP_CLAIMS) + "): (i) V̇ of (60)–(62) has no e2 term, so 'V̇ is "
         "negative outside a compact set' fails in the full error state and (67) bounds only e13 — e2 is bounded by "
         "the excitation v_r = sin t, which the proof never uses; (ii) with ε > 0 the switch of (23c) makes ν_c jump "
         "in time, against Assumption 3's smooth ν_c (the law option `[law] switch = \"smooth\"` blends g by a C¹ "
         "step and makes it hold); (iii) (51)'s first line as printed does not follow from (41) (Ẑ = 0 is a "
         "counterexample); the valid step −K_z‖Z̃‖_F‖e_c‖² does, and still closes with (42).", ""]
    if j["switches"]:
        L.append(f"Measured in this run (logged every {j['log_dt']:g} s): g of (23c) switches {j['switches']} times, "
                 f"between {j['first_switch_t']:g} s and {j['last_switch_t']:g} s; per logged step ‖Δe_c‖ reaches "
                 f"{j['max_jump_ec_at_switch']:.4g} at a switch and {j['max_jump_ec_elsewhere']:.4g} elsewhere, "
                 f"‖Δν_c‖ {j['max_jump_nuc_at_switch']:.4g} at a switch and {j['max_jump_nuc_elsewhere']:.4g} "
                 "elsewhere.")
    else:
        what = "the smooth switch (no switch of g)" if law == "smooth-blend" else "no switch of g"
        L.append(f"Measured in this run (logged every {j['log_dt']:g} s), with {what}: the largest ‖Δe_c‖ per logged "
                 f"step is {j['max_jump_ec_elsewhere']:.4g}, ‖Δν_c‖ {j['max_jump_nuc_elsewhere']:.4g}.")
    return L + [""]


def bounds_png(r: Theorem1Result) -> bytes:
    """bounds.png: ‖e_c(t)‖ against b_c, ‖Z̃(t)‖_F against b_z and ‖e13(t)‖ against b13(‖e_c(t)‖) of (67), log scale,
    along the run."""
    import matplotlib

    s = r.run["series"]
    t = s["t"]
    with matplotlib.rc_context(STYLE):
        fig, axs = subplots(3, 1, figsize=(6, 7), sharex=True)
        axs[0].semilogy(t, np.maximum(s["ec"], 1e-12), lw=0.9, label="‖e_c(t)‖")
        axs[0].axhline(r.bounds["b_c"].value, color="r", ls="--", lw=0.9, label=f"b_c = {r.bounds['b_c'].value:.3g}")
        axs[1].semilogy(t, s["zt"], lw=0.9, label="‖Z̃(t)‖_F (fitted Z)")
        axs[1].axhline(r.bounds["b_z"].value, color="r", ls="--", lw=0.9, label=f"b_z = {r.bounds['b_z'].value:.3g}")
        axs[2].semilogy(t, np.maximum(s["e13"], 1e-12), lw=0.9, label="‖e13(t)‖")
        axs[2].semilogy(t, np.maximum(s["b13"], 1e-12), "r--", lw=0.9, label="b13(‖e_c(t)‖) of (67)")
        for ax in axs:
            ax.legend(fontsize=7, loc="best")
        axs[2].set_xlabel("t (s)")
        axs[0].set_title(f"{r.scenario.name}: Theorem 1's bounds against the run")
        return png_bytes(fig)


def set_png(r: Theorem1Result) -> bytes:
    """set.png: each entry of x (27) over U_x (grey) and over the run (blue), as fractions of U_x's half-width."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        fig, ax = subplots(figsize=(6, 3.2))
        y = np.arange(len(X_NAMES))
        for i, ((lo, hi), (a, b)) in enumerate(zip(r.cset.U_x, r.envelope, strict=True)):
            h = max(abs(lo), abs(hi))
            ax.plot([lo / h, hi / h], [i, i], color="0.7", lw=8, solid_capstyle="butt")
            ax.plot([a / h, b / h], [i, i], color="tab:blue", lw=4, solid_capstyle="butt")
        ax.set_yticks(y, X_NAMES)
        ax.set_xlabel("fraction of U_x's half-width (grey: U_x, blue: visited by the run)")
        ax.set_title(f"{r.scenario.name}: the compact set U_x and the run's envelope")
        return png_bytes(fig)


def files(r: Theorem1Result) -> dict[str, str | bytes]:
    """The report set in memory, name -> content: report.md, results.json, and bounds.png, set.png when the run was
    simulated."""
    out: dict[str, str | bytes] = {"report.md": markdown(r),
                                   "results.json": json.dumps(results_json(r), indent=2, ensure_ascii=False) + "\n"}
    if r.run is not None:
        out |= {"bounds.png": bounds_png(r), "set.png": set_png(r)}
    return out


def summary_lines(r: Theorem1Result) -> list[str]:
    """What `nnstab theorem` prints: the constants, the bounds, the claim, the findings and the timings."""
    name = r.scenario.name
    out = [f"{name}: {c.name} = {c.value:.4g} [{c.guarantee}]" for c in (*r.constants.values(), *r.bounds.values())]
    if r.claim is not None:
        out.append(f"{name}: claim {r.claim.claim.id} (55)–(57) at these constants: {r.claim.verdict} "
                   f"[{r.claim.guarantee}, {r.claim.technique}, {r.claim.samples} boxes]")
    out += [f"{name}: ε_N certificate ‖f − NN‖ < {b:g}: {c.verdict} after {c.samples} boxes ({c.seconds:.2f} s)"
            for b, c in r.eps.attempts]
    out += [f"{name}: finding: {f}" for f in r.findings]
    out.append(f"{name}: times (s): " + ", ".join(f"{k} {v:.2f}" for k, v in r.seconds.items()))
    return out
