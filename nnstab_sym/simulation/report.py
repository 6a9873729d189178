"""`nnstab simulate`: run a scenario's controllers, check the integration, render the files."""

from __future__ import annotations

import io
import json

import casadi as ca
import matplotlib
import numpy as np
import sympy as sp

from ..paths import display_path
from . import figures
from .cstep import default_step
from .hybrid import SAMPLES_PER_STEP, hybrid_reference, switching
from .integrate import Trajectory, compiled_for, metrics, reference, simulate
from .scenario import Design


def _csv(tr) -> str:
    names = tr.csv_columns()  # the names of Trajectory.columns(): one set for the DataFrame and this file
    cols = tr.columns()
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([cols[n] for n in names]), delimiter=",", fmt="%.10g", header=",".join(names),
               comments="")
    return buf.getvalue()


#: the longest expression of a reference curve a report prints whole; a longer one (a waypoint spline's Piecewise
#: of thousands of characters) is summarised by :func:`curve_text`
CURVE_TEXT_MAX = 160


def curve_text(e: sp.Expr, var: str = "t") -> str:
    """A reference coordinate as a report prints it: the expression when short, else a one-line summary (the number
    of pieces of a spline, the operations of a long expression).

    Parameters
    ----------
    e : sympy.Expr
        x_r(t) or y_r(t) (or of λ).
    var : str
        The curve's variable as the summary names it.

    Returns
    -------
    str
        At most about :data:`CURVE_TEXT_MAX` characters.
    """
    text = str(e)
    if len(text) <= CURVE_TEXT_MAX:
        return text
    if isinstance(e, sp.Piecewise):
        return f"a piecewise function of {var} in {len(e.args)} pieces (the spline, not printed)"
    return f"an expression in {var} of {sp.count_ops(e)} operations (not printed)"


def integration_checks(sc: Design, main, step: ca.Function | None = None) -> dict:
    """RK4 against CVODES over the whole run (a switched loop as a hybrid system, :mod:`.hybrid`) and RK4 at dt
    against dt/2 with the same step (``step``; None: :func:`~.cstep.default_step`)."""
    out: dict = {}
    mode = main.mode
    try:
        if switching(compiled_for(sc)) is not None:
            hyb = hybrid_reference(sc, mode, main.t, keep=3)  # the pose is compared
            ref = hyb.X
            out["cvodes_switches"] = hyb.switches
            out["cvodes_sliding_stretches"] = hyb.slides
            out["cvodes_sliding_time"] = hyb.slide_time
            if hyb.slide_rates is not None:
                out["cvodes_first_sliding_t"] = hyb.first_slide
                out["cvodes_first_sliding_rate_on"], out["cvodes_first_sliding_rate_off"] = hyb.slide_rates
            out["cvodes_events_bound"] = hyb.max_events
            out["cvodes_complete"] = hyb.complete
        else:
            ref = reference(sc, mode, main.t)
        out["rk4_vs_cvodes_pose_max_abs"] = float(np.abs(ref[:, :3] - main.X[:len(ref), :3]).max())
        out["cvodes_compared_until_t"] = float(main.t[len(ref) - 1])
    except RuntimeError:
        out["rk4_vs_cvodes_pose_max_abs"] = float("nan")  # CVODES gave up (too much work)
    half = simulate(sc, mode, dt=sc.dt / 2, step=step if step is not None else default_step(sc))
    out["rk4_dt_vs_dt_half_pose_max_abs"] = float(np.abs(half.X[:, :3] - main.X[:, :3]).max())
    return out


def run(sc: Design, step: ca.Function | None = None) -> tuple[dict[str, str | bytes], dict]:
    """Simulate every controller of the scenario and render its output set in memory:
    figure PNGs, ``metrics.json``, ``trajectory.csv`` and ``report.md`` (file name -> content),
    with the metrics as a dict.  ``step`` is the RK4 step (x, t, dt, p) -> x_next of the runs and of the
    integration checks' reruns; None: :func:`~.cstep.default_step` (the C step when a C compiler is found,
    else CasADi's VM, said in one line); ``compiled_for(sc).step`` for the VM."""
    step = default_step(sc) if step is None else step
    runs, table = {}, {}
    for mode in sc.controllers:  # the baselines kept only as far as the figures need them: memory
        tr = simulate(sc, mode, step=step)
        if sc.law == "path":
            _check_target(sc, tr)
        table[mode] = metrics(sc, tr)
        runs[mode] = tr if mode == sc.controllers[0] else slim(tr)
    return render(sc, runs, table, step)


def _check_target(sc: Design, tr: Trajectory, v_min: float = 1e-3) -> None:
    """Path following: the virtual target's λ(t) must stay where the path is regular (|p'(λ)| ≥ v_min), or the
    run is refused in one line (its errors would be measured against an undefined frame)."""
    from ..errors import UsageError

    speed = sc.curve.numeric()["v"](tr.X[:, 5])
    bad = ~np.isfinite(speed) | (speed < v_min)
    if bad.any():
        i = int(np.argmax(bad))
        raise UsageError(f"{display_path(sc.source) or sc.name}: the {tr.mode} run's virtual target reached λ = "
                         f"{tr.X[i, 5]:.4g} at t = {tr.t[i]:.4g} s, where |p'(λ)| = {speed[i]:.3g} (the path is "
                         "not regular there: its frame is undefined)")


def slim(tr: Trajectory) -> Trajectory:
    """A run reduced to what the figures of a baseline show: t, the pose and e_p."""
    return Trajectory(tr.mode, tr.t, tr.X[:, :3].copy(), {"e_p": tr.out["e_p"]}, tr.state_names[:3])


def figure_set(sc: Design, runs: dict) -> dict[str, object]:
    """Figs 5–8 and the error plots of a scenario's runs (controller -> Trajectory) as matplotlib
    Figures, by file stem: ``trajectory``, ``weights``, ``torques``, ``errors``."""
    main = runs[sc.controllers[0]]
    # the ε-ball is point stabilisation's (none on a tracking-only platform, none drawn for tracking or a path)
    eps = 0.0 if sc.law in ("tracking", "path") else sc.param_values().get("eps", 0.0)
    nh, n = sc.n_hidden, len(sc.velocity)
    w0 = sc.shape.i_w  # Ŵ follows pose, ν and the law's states (the paper's x_r)
    W = main.X[:, w0:w0 + n * (nh + 1)]
    ref_xy = None
    if sc.curve is not None:
        f = sc.curve.numeric()
        # path following: the path over the stretch the virtual target covered (λ is the law's state)
        lam = main.X[:, sc.shape.i_extra]
        at = np.linspace(lam.min(), lam.max(), 2001) if sc.law == "path" else main.t
        ref_xy = np.column_stack([f["x"](at), f["y"](at)])
    with matplotlib.rc_context(figures.STYLE):
        return {
            "trajectory": figures.trajectory_figure(main.t, main.X, f"{sc.name}: {LAW_TEXT[sc.law]}",
                                                    {m: tr.X for m, tr in runs.items() if tr is not main},
                                                    reference=ref_xy),
            "weights": figures.weights_figure(main.t, W, f"{sc.name}: NN weights Ŵ (Fig. 6)"),
            "torques": figures.torques_figure(main.t, main.out["tau"], f"{sc.name}: wheel torques (Fig. 7)",
                                              main.tau_names),
            "errors": figures.errors_figure(main.t, main.out["e_p"], main.out["e_c"], main.out["V"][:, 0], eps,
                                            {m: np.linalg.norm(tr.out["e_p"], axis=1) for m, tr in runs.items()}),
        }


def render(sc: Design, runs: dict, table: dict | None = None,
           step: ca.Function | None = None) -> tuple[dict[str, str | bytes], dict]:
    """The output set of a scenario from its runs (controller -> Trajectory; the baselines may be :func:`slim`
    when their metrics come in `table`), in memory; ``step`` is that of the integration checks' reruns (None:
    :func:`~.cstep.default_step`)."""
    main = runs[sc.controllers[0]]
    table = table if table is not None else {mode: metrics(sc, tr) for mode, tr in runs.items()}
    checks = integration_checks(sc, main, step) if sc.reference_check else {}
    result = {"scenario": sc.name, "law": sc.law, "controllers": table, "integration": checks,
              "dt": sc.dt, "horizon": sc.horizon, "log_every": sc.log_every}
    with matplotlib.rc_context(figures.STYLE):
        files: dict[str, str | bytes] = {f"{k}.png": figures.png_bytes(fig) for k, fig in figure_set(sc, runs).items()}
    files |= {"metrics.json": json.dumps(result, indent=2) + "\n", "trajectory.csv": _csv(main)}
    files["report.md"] = markdown(sc, table, checks)
    return files, result


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f"{v:.4g}"


LAW_TEXT = {"smooth": "smooth law (21)", "smooth-blend": "smooth law (21), smooth switch",
            "exponential": "ρ-exponential law (70)",
            "tracking": "tracking law ((21) with ω_r)", "path": "path following (Soetanto, Lapierre & Pascoal 2003)"}

CONTROLLER_TEXT = {
    "nn": "NN controller (36), (41), (43)",
    "pd": "PD only: τ̄ = K4 e_c (NN off)",
    "oracle": "computed torque with the exact plant f(x) of (26) + K4 e_c (oracle)",
    "kinematic": "perfect velocity tracking: τ̄ from (8) with ν = ν_c, nominal model, no feedback",
}


def _tracking_finding(table: dict, key: str = "rms_position_error_after_transient",
                      what: str = "RMS position error") -> list[str]:
    """One sentence comparing the NN controller's RMS error (`key`) with PD's, whichever way it comes out."""
    if "nn" not in table or "pd" not in table or table["nn"][key] is None or table["pd"][key] is None:
        return []
    nn_, pd_ = table["nn"][key], table["pd"][key]
    verdict = "below" if nn_ < pd_ else "not below"
    return [f"Finding: the NN controller's {what} after the transient ({nn_:.4g} m) is {verdict} "
            f"PD's ({pd_:.4g} m), ratio {nn_ / pd_:.3g}.", ""]


def _every(k: int) -> str:
    return "at every RK4 step" if k == 1 else f"every dt/{k}"


def _checks_markdown(sc: Design, checks: dict) -> list[str]:
    """The integration checks: the table of pose differences and, for a switched loop, what the hybrid reference
    met (switches, sliding, the bound on events)."""
    hybrid = "cvodes_switches" in checks
    what = " as a hybrid system (below)" if hybrid else ""
    names = {"rk4_vs_cvodes_pose_max_abs": f"RK4 (dt) vs CVODES (Adams, tol 1e-14), this run{what}",
             "cvodes_compared_until_t": "(time up to which CVODES was compared, s)",
             "rk4_dt_vs_dt_half_pose_max_abs": "RK4 at dt vs RK4 at dt/2, this run"
                                               + (" (step-size convergence across the switching of (23c))"
                                                  if checks.get("cvodes_switches") or checks.get(
                                                      "cvodes_sliding_stretches") else "")}
    out = ["## Integration checks", "", "| check | max abs pose difference |", "|---|---|"]
    out += [f"| {text} | {checks[k]:.3g} |" for k, text in names.items() if k in checks]
    out.append("")
    if not hybrid:
        return out
    n, horizon = checks["cvodes_switches"], checks.get("cvodes_compared_until_t", float("nan"))
    text = (f"CVODES integrates the switching of (23c) as a hybrid system: g fixed between events, each crossing of "
            f"‖e_p‖ = ε located as a root of ‖e_p‖ − ε (its sign checked {_every(SAMPLES_PER_STEP)}, the root to "
            f"a few ulps of t) and integrated across with g changed, CVODES restarted there: {n} switch"
            f"{'' if n == 1 else 'es'} of g over {horizon:.4g} s.")
    k = checks["cvodes_sliding_stretches"]
    if k:
        text += (f" In {k} stretch{'' if k == 1 else 'es'} ({checks['cvodes_sliding_time']:.4g} s in all, the first "
                 f"from t = {checks['cvodes_first_sliding_t']:.5g} s, where the rate of ‖e_p‖ − ε is "
                 f"{checks['cvodes_first_sliding_rate_on']:.3g} m/s with g on and "
                 f"{checks['cvodes_first_sliding_rate_off']:.3g} m/s with g off) both modes push the state into "
                 "the surface: the switching is Zeno there (each switch is followed by another after a time that "
                 "tends to 0, so no switch-by-switch solution gets past the first such point in bounded work) and "
                 "CVODES follows Filippov's sliding solution (the convex combination of the two fields tangent to "
                 "the surface, the limit of RK4's chattering as dt → 0) until one field turns.")
    else:
        text += " The switching is nowhere Zeno (no sliding along ‖e_p‖ = ε)."
    bound = checks["cvodes_events_bound"]
    text += (f" Events were bounded at {bound}; the whole horizon was covered." if checks["cvodes_complete"] else
             f" Events were bounded at {bound}, and the bound was reached at t = {horizon:.5g} s: CVODES covers the "
             "run only up to there.")
    return [*out, text, ""]


def _domain_lines(table: dict) -> list[str]:
    """The platform's declared ranges against each run (none without ranges): a warning per run that left one."""
    runs = {mode: m for mode, m in table.items() if "left_range" in m}
    if not runs:
        return []
    out = [""]
    for mode, m in runs.items():
        e = m["left_range"]
        if e is not None:
            lo, hi = e["range"]
            out.append(f"**Warning: the {CONTROLLER_TEXT[mode]} run left the model's domain**: {e['coordinate']} = "
                       f"{e['value']:.4g} at t = {e['t']:.4g} s, outside its declared range [{lo:g}, {hi:g}] (the "
                       "platform's model and claims hold only inside it): its results from then on are not results "
                       "of the model.")
    mode, m = next(iter(runs.items()))
    ext = ", ".join(f"{k} ∈ [{a:.4g}, {b:.4g}]" for k, (a, b) in m["coordinate_extents"].items())
    if all(m["left_range"] is None for m in runs.values()):
        out.append(f"Every run stayed inside the platform's declared ranges (logged samples; {CONTROLLER_TEXT[mode]} "
                   f"run: {ext}).")
    return out


def markdown(sc: Design, table: dict, checks: dict) -> str:
    """The scenario report: the baseline table, the integration checks and every parameter with its source."""
    values = sc.param_values()
    spec = {p.name: p for p in sc.spec()}
    cols = ["final_ep_norm", "time_enter_eps_ball", "time_stays_in_eps_ball", "final_distance_to_origin",
            "max_abs_tau", "max_Z_norm", "rms_ec_norm", "finite"]
    if sc.law == "tracking":
        cols = ["rms_position_error_after_transient", "max_position_error_after_transient",
                "max_abs_e3_after_transient", "time_within_band", "final_ep_norm", "max_abs_tau", "max_Z_norm",
                "rms_ec_norm", "finite"]
    if sc.law == "path":
        cols = ["rms_cross_track_error_after_transient", "max_cross_track_error_after_transient",
                "rms_along_track_error_after_transient", "max_abs_heading_error_after_transient", "time_within_band",
                "mean_path_speed_after_transient", "max_abs_tau", "max_Z_norm", "rms_ec_norm", "finite"]
    out = [f"# Scenario `{sc.name}`", "",
           f"Generated by `nnstab simulate {display_path(sc.source)}`; do not edit by hand.", "",
           sc.description, "",
           f"Law: **{sc.law}**. Start pose (x, y, θ) = {tuple(sc.pose)}, ν(0) = {tuple(sc.velocity)}"
           + ("" if sc.law == "tracking" else f", λ(0) = {sc.lambda0}" if sc.law == "path" else f", x_r(0) = {sc.x_r}")
           + f". Ŵ(0) = 0, V̂(0) uniform in ±{sc.V_scale} (seed {sc.weights_seed}). "
           f"N_h = {sc.n_hidden}"
           + ("" if sc.input_scale is None else ", the NN's input x = [ν, ν_c, ν̇_c] of (27) divided entrywise by h = "
              f"[{', '.join(f'{h:g}' for h in sc.input_scale)}] (controller.input_scale)")
           + f". RK4 with dt = {sc.dt} s over {sc.horizon} s, logged every {sc.log_every} steps.",
           ""]
    if sc.chosen:
        out += [f"Chosen here (not given in the paper): {sc.chosen}", ""]
    out += ["## Controllers on the same plant", "",
            "| controller | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for mode, m in table.items():
        out.append(f"| {CONTROLLER_TEXT[mode]} | " + " | ".join(_fmt(m[c]) for c in cols) + " |")
    out += _domain_lines(table)
    if sc.law == "tracking":
        r = sc.curve
        out += ["", f"Times in s, lengths in m, angles in rad, torques in N m. Reference: {r.name}, "
                f"x_r(t) = {curve_text(r.x)}, y_r(t) = {curve_text(r.y)}; "
                "position error ‖(e1, e2)‖ of (19) against it, measured after the "
                f"transient of {sc.transient:g} s; 'within band' is the time from which it stays below "
                f"{sc.band:g} m (— if it does not). Sampled bounds of the reference over the run (Assumption 2): "
                + ", ".join(f"sup |{k}_r| = {v:.4g}" for k, v in r.bounds(sc.horizon).items()) + ".", ""]
        out += _tracking_finding(table)
    elif sc.law == "path":
        r, v = sc.curve, sc.param_values()
        out += ["", f"Times in s, lengths in m, angles in rad, torques in N m. Path: {r.name}, (X(λ), Y(λ)) = "
                f"({curve_text(r.x.subs('t', 'λ'), 'λ')}, {curve_text(r.y.subs('t', 'λ'), 'λ')}), "
                f"followed at u_d = {v['u_d']:g} m/s by the law of "
                "Soetanto, Lapierre & Pascoal (2003, CDC) with a virtual target p(λ): e_p = (s1, y1, θ̃) are the "
                "along-track, cross-track and heading errors in the path's frame at the target; gains k_s = k1 = "
                f"{v['k1']:g}, γ = k2 = {v['k2']:g}, k_ω = k3 = {v['k3']:g}, θ_a = {v['theta_a']:g} rad, k_δ = "
                f"{v['k_delta']:g}. Errors measured after the transient of {sc.transient:g} s; 'within band' is the "
                f"time from which |y1| stays below {sc.band:g} m (— if it does not); the path speed is the target's "
                "arc length over the time after the transient.", ""]
        out += _tracking_finding(table, "rms_cross_track_error_after_transient", "RMS cross-track error")
    else:
        out += ["", "Times in s, lengths in m, torques in N m; ε-ball: ‖e_p‖ < ε; 'stays' is the start of the "
                "final stretch inside the ball (— if it is not inside at the end).", ""]
    if checks:
        out += _checks_markdown(sc, checks)
    out += ["## Figures", "", "![trajectory](trajectory.png)", "", "![errors](errors.png)", "",
            "![weights](weights.png)", "", "![torques](torques.png)", "", "## Parameters", "",
            "| name | value | meaning |", "|---|---|---|"]
    for name in spec:
        mark = " (scenario)" if name in sc.params else ""
        out.append(f"| `{name}` | {values[name]:g}{mark} | {spec[name].doc} |")
    return "\n".join(out) + "\n"
