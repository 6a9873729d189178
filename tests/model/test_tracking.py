"""§5's tracking task on the paper's base: safe expressions, references, the derived error model and law."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import expressions, references, tracking
from nnstab_sym.model.functions import Sinc
from nnstab_sym.model.symbols import e1, e2, e3, k1, k2, k3, omega, t, v_r, vL


def test_expressions_are_parsed_not_executed():
    assert expressions.parse("2*sin(t)**2 + 0.5", {"t": t}) == 2 * sp.sin(t) ** 2 + sp.Rational(1, 2)
    assert expressions.parse("atan2(1, t) - pi", {"t": t}) == sp.atan2(1, t) - sp.pi
    for bad in ("__import__('os').system('true')", "t.real", "(lambda: 1)()", "[t]", "'t'", "t if t else 1",
                "sin(t, 1)", "foo(t)", "x + 1", "sin(x=t)", "t; t", "1 < t", "9**9**9**9", "t**1000"):
        with pytest.raises(UsageError):
            expressions.parse(bad, {"t": t}, "reference.x")
    with pytest.raises(UsageError, match=r"reference\.y: unknown name 'u' .*column 5"):
        expressions.parse("t + u", {"t": t}, "reference.y")
    with pytest.raises(UsageError):
        expressions.parse("t+" * 2000 + "t", {"t": t})


def test_reference_kinematics_match_finite_differences():
    ref = references.from_spec({"kind": "lemniscate", "a": 1.5, "period": 40})
    f = ref.numeric()
    ts = np.linspace(0.3, 39.7, 50)
    h = 1e-5
    dx = (f["x"](ts + h) - f["x"](ts - h)) / (2 * h)
    dy = (f["y"](ts + h) - f["y"](ts - h)) / (2 * h)
    assert np.allclose(f["v"](ts), np.hypot(dx, dy), atol=1e-8)
    assert np.allclose(np.cos(f["theta"](ts)), dx / np.hypot(dx, dy), atol=1e-8)
    dth = np.angle(np.exp(1j * (f["theta"](ts + h) - f["theta"](ts - h))))  # the difference, wrapped
    assert np.allclose(f["omega"](ts), dth / (2 * h), atol=1e-5)
    assert np.allclose(f["v_dot"](ts), (f["v"](ts + h) - f["v"](ts - h)) / (2 * h), atol=1e-6)
    assert ref.check(40.0) == []


def test_a_reference_that_stops_is_refused_with_where():
    ref = references.from_spec({"kind": "expression", "x": "sin(t)", "y": "0"})
    problems = ref.check(10.0)
    assert problems and "comes near 0" in problems[0]
    with pytest.raises(UsageError):
        references.from_spec({"kind": "expression", "x": "abs(t - 1)", "y": "t"})
    with pytest.raises(UsageError):
        references.from_spec({"kind": "circle", "radius": -1})
    with pytest.raises(UsageError):
        references.from_spec({"kind": "circle", "speed": 1})


def test_tracking_error_rate_is_derived_and_is_20_with_omega_r():
    expected = sp.Matrix([omega * e2 - vL + v_r * sp.cos(e3), -omega * e1 + v_r * sp.sin(e3), tracking.w_r - omega])
    assert sp.simplify(tracking.ep_dot() - expected) == sp.zeros(3, 1)
    # mutant: the wrong sign of ω_r would not be what the derivation gives
    assert sp.simplify(tracking.ep_dot() - expected.subs(tracking.w_r, -tracking.w_r)) != sp.zeros(3, 1)


def test_the_tracking_law_makes_V_of_60_decrease():
    assert sp.expand(tracking.lyapunov_rate_at_nu_c() + k1 * k2 * e1**2 + k3 * e3**2) == 0
    # mutant: the law without ω_r leaves an indefinite term
    wrong = sp.Matrix([v_r * sp.cos(e3) + k1 * e1, k2 * v_r * Sinc(e3) * e2 + k3 * e3])
    rate = tracking.ep_dot().subs({vL: wrong[0], omega: wrong[1]})
    from nnstab_sym.model.lyapunov import V

    vdot = (sp.Matrix([V()]).jacobian([e1, e2, e3]) * rate)[0]
    assert sp.simplify(vdot + k1 * k2 * e1**2 + k3 * e3**2) != 0


def test_the_error_rate_is_derived_for_any_planar_platform_and_the_omni_law_decreases_V():
    from nnstab_sym.model.dynamics import derive
    from nnstab_sym.model.platforms import get_platform

    m = derive(get_platform("omni"))
    rate = tracking.planar_error_rate(m)
    vx, vy, w = m.platform.nu
    assert sp.simplify(rate - sp.Matrix([w * e2 - vx + v_r * sp.cos(e3), -w * e1 + v_r * sp.sin(e3) - vy,
                                         tracking.w_r - w])) == sp.zeros(3, 1)
    law = tracking.omni_nu_c()
    at = rate.subs(dict(zip(m.platform.nu, law, strict=True)))
    vdot = sp.simplify(e1 * at[0] + e2 * at[1] + e3 * at[2])
    assert sp.expand(vdot + k1 * e1**2 + k2 * e2**2 + k3 * e3**2) == 0
    # mutant: a law that forgets the reference's lateral term v_r sin e3 does not decrease V
    bad = law + sp.Matrix([0, -v_r * sp.sin(e3), 0])
    at = rate.subs(dict(zip(m.platform.nu, bad, strict=True)))
    assert sp.expand(sp.simplify(e1 * at[0] + e2 * at[1] + e3 * at[2]) + k1 * e1**2 + k2 * e2**2 + k3 * e3**2) != 0


def test_the_nn_loop_runs_on_the_omni_platform_and_reports_the_error_it_defines():
    import casadi as ca

    from nnstab_sym.model import lowering
    from nnstab_sym.model.platforms import get_platform
    from nnstab_sym.model.symbols import t as t_sym
    from nnstab_sym.simulation.closed_loop import MODES, build_tracking, platform_params
    from nnstab_sym.simulation.integrate import rk4

    ref = references.from_spec({"kind": "circle", "radius": 1.0, "period": 20})
    m = build_tracking("omni", 3, ref)
    assert m.n_state == 3 + 3 + 4 * 3 + 10 * 3  # pose, ν, Ŵ (N_h+1)×3, V̂ 10×N_h
    ins = [("x", m.state), ("t", [t_sym]), ("p", m.params)]
    step = rk4(lowering.function("rhs", ins, [("xdot", m.rhs)], m.stages))
    outs = lowering.function("outs", ins, list(m.outputs.items()), m.stages)
    vals = {p.name: p.default for p in platform_params(get_platform("omni"))}
    vals |= dict(zip(("c_nn", "c_or", "c_ff", "c_fb", "c_rob"), MODES["nn"], strict=True)) | {"m": 15.0}
    p = np.array([vals[str(s)] for s in m.params])
    x = np.concatenate([[0.2, -1.3, 0.3], np.zeros(3 + 12), np.full(30, 0.05)])
    for k in range(500):
        x = np.array(step(x, 1e-3 * k, 1e-3, p)).ravel()
    assert np.isfinite(x).all()
    ep = np.array(outs(x, 0.5, p)[1]).ravel()
    f = ref.numeric()
    c, s = np.cos(x[2]), np.sin(x[2])
    dx, dy = f["x"](0.5) - x[0], f["y"](0.5) - x[1]
    e3 = np.angle(np.exp(1j * (f["theta"](0.5) - x[2])))
    assert np.allclose(ep, [c * dx + s * dy, -s * dx + c * dy, e3], atol=1e-12)
    assert isinstance(step, ca.Function)


def test_a_platform_without_a_square_invertible_bbar_or_a_law_is_refused(tmp_path):
    from pathlib import Path

    from nnstab_sym.simulation.closed_loop import build_tracking

    ref = references.from_spec({"kind": "circle"})
    text = (Path(__file__).resolve().parents[2] / "examples" / "wheeled.toml").read_text()
    no_law = "\n".join(ln for ln in text.splitlines() if not ln.startswith("tracking_law"))
    (tmp_path / "no_law.toml").write_text(no_law)
    with pytest.raises(ValueError, match="no tracking law"):
        build_tracking(str(tmp_path / "no_law.toml"), 3, ref)
    b_old = 'B = [["cos(theta)/r", "cos(theta)/r"],\n     ["sin(theta)/r", "sin(theta)/r"],\n     ["R/r", "-R/r"]]'
    assert b_old in text
    one_input = text.replace('inputs = ["tau_R", "tau_L"]', 'inputs = ["tau_R"]').replace(
        b_old, 'B = [["cos(theta)/r"], ["sin(theta)/r"], ["R/r"]]')
    (tmp_path / "one_input.toml").write_text(one_input)
    with pytest.raises(ValueError, match="B̄ is .2, 1. or singular"):
        build_tracking(str(tmp_path / "one_input.toml"), 3, ref)


def test_tracking_scenarios_are_validated_like_any_file():
    from nnstab_sym.simulation.design import parse

    base = {"name": "t", "task": {"kind": "tracking"}, "initial": {"pose": [0, 0, 0]}, "sim": {"horizon": 20.0}}

    def task(ref, **more):
        return base | {"task": {"kind": "tracking", **({"reference": ref} if ref is not None else {}), **more}}

    sc = parse(task({"kind": "circle", "radius": 1.0}, transient=5.0))
    assert sc.curve.name == "circle" and sc.transient == 5.0 and sc.band == 0.05 and sc.warnings() == []
    for data, msg in ((task(None), "needs a \\[task.reference\\] table"),
                      (task({"kind": "bogus"}), "task.reference.kind"),
                      (task({"kind": "circle", "radius": True}), "task.reference.radius must be a (finite )?number"),
                      (task({"kind": "expression", "x": "sin(t)", "y": "0"}), "comes near 0"),
                      (task({"kind": "circle"}, transient=30.0), "task.transient must be in"),
                      (task({"kind": "circle", "transient": 3.0}), "transient belongs to \\[task\\]")):
        with pytest.raises(UsageError, match=msg):
            parse(data)
    with pytest.raises(UsageError, match="task.reference is for task.kind = 'tracking' or 'path'"):
        parse(base | {"task": {"kind": "point", "reference": {"kind": "circle"}}, "law": {"kind": "smooth"}})


def test_tracking_metrics_are_measured_on_the_error_the_loop_defines():
    import nnstab_sym as ns

    sc = ns.parse_design({"name": "t", "controllers": ["nn"], "initial": {"pose": [0, -1.2, 0.3]},
                          "sim": {"horizon": 3.0, "reference_check": False},
                          "task": {"kind": "tracking", "transient": 1.0, "band": 0.5,
                                   "reference": {"kind": "circle", "radius": 1.0, "period": 20.0}}})
    tr = ns.simulate(sc)
    f = sc.curve.numeric()
    pos = np.hypot(f["x"](tr.t) - tr.X[:, 0], f["y"](tr.t) - tr.X[:, 1])  # rotation keeps the length
    m = ns.run_design(sc).metrics["nn"]
    after = tr.t >= 1.0
    assert np.isclose(m["rms_position_error_after_transient"], np.sqrt(np.mean(pos[after] ** 2)), rtol=1e-9)
    assert np.isclose(m["max_position_error_after_transient"], pos[after].max(), rtol=1e-9)


def test_omni_scenarios_go_through_the_same_pipeline():
    from nnstab_sym.simulation import integrate
    from nnstab_sym.simulation import report as scenario_report
    from nnstab_sym.simulation.design import parse

    base = {"name": "o", "platform": "omni", "controllers": ["nn", "pd"],
            "initial": {"pose": [0.0, -1.2, 0.3]}, "sim": {"horizon": 2.0, "reference_check": False},
            "task": {"kind": "tracking", "transient": 1.0,
                     "reference": {"kind": "circle", "radius": 1.0, "period": 20.0}}}
    for bad, msg in (({"task": {"kind": "point"}, "law": {"kind": "smooth"}}, "only the tracking law"),
                     ({"initial": {"pose": [0, 0, 0], "velocity": [0, 0]}}, "3 numbers on omni"),
                     ({"law": {"eps": 0.1}}, "unknown field law.eps for platform omni")):
        with pytest.raises(UsageError, match=msg):
            parse(base | bad)
    sc = parse(base | {"plant": {"m": 15.0}})
    assert sc.velocity == (0.0, 0.0, 0.0) and sc.n_state == 3 + 3 + 3 * 11 + 10 * 10
    x0 = integrate.initial_state(sc)
    assert x0.shape == (sc.n_state,)
    files, result = scenario_report.run(sc)
    header = files["trajectory.csv"].splitlines()[0].split(",")
    assert header[:7] == ["t", "x", "y", "theta", "v_x", "v_y", "omega"] and "tau_3" in header
    m = result["controllers"]
    assert m["nn"]["finite"] and m["pd"]["finite"] and m["nn"]["rms_position_error_after_transient"] is not None
    assert "unknown" not in files["report.md"] and "`k4_3`" in files["report.md"]


def test_the_omni_claims_quantity_is_the_derived_rate():
    """V_dot_omni of the claim language is derived from omni's own ė_p (not typed): −k1 e1² − k2 e2² − k3 e3²
    (the wrong claim track.omni.k1-decay in verify/campaigns/tasks.toml is the verifier's mutant)."""
    import sympy as sp

    from nnstab_sym.model import tracking as tk
    from nnstab_sym.model.symbols import e1, e2, e3, k1, k2, k3
    from nnstab_sym.verification.quantities import quantity

    assert sp.expand(quantity("V_dot_omni") - (-k1 * e1**2 - k2 * e2**2 - k3 * e3**2)) == 0
    assert sp.expand(tk.omni_lyapunov_rate() - quantity("V_dot_omni")) == 0
