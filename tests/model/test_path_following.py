"""Path following (§5; Soetanto, Lapierre & Pascoal 2003): the derived Frenet error rates, the Lyapunov rate of
the law proved (and a wrong law refused), ν̇_c of the closed loop against finite differences, and the scenario
fields."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import path_following as pf
from nnstab_sym.model.symbols import e1, e2, e3, omega, vL

SCENARIO = """name = "p"
controllers = ["nn"]
[task]
kind = "path"
u_d = 0.3
transient = 1.0
{extra}
[task.reference]
kind = "lemniscate"
a = 1.5
period = 40.0
[law]
{params}
[initial]
pose = [0.0, -0.3, 0.6]
[sim]
horizon = 2.0
"""


def _scenario(tmp_path, extra="", params="", **kw):
    from nnstab_sym.simulation import design

    f = tmp_path / "p.toml"
    f.write_text(SCENARIO.format(extra=extra, params=params, **kw))
    return design.load(f)


def test_error_rates_are_derived_and_are_the_frenet_equations():
    k, sd = pf.kappa_p, pf.s_dot
    typed = sp.Matrix([-sd * (1 - k * e2) + vL * sp.cos(e3), -k * sd * e1 + vL * sp.sin(e3), omega - k * sd])
    assert (pf.error_rates() - typed).applyfunc(sp.simplify) == sp.zeros(3, 1)


def test_the_lyapunov_rate_is_proved_and_is_not_positive():
    closed = pf.lyapunov_rate()
    f = sp.lambdify((e1, e2, e3, pf.u_d, pf.theta_a, pf.k_delta, *sorted(closed.free_symbols - {
        e1, e2, e3, pf.u_d, pf.theta_a, pf.k_delta}, key=str)), closed, "numpy")
    rng = np.random.default_rng(0)
    X = rng.uniform(-2, 2, (20000, 3))
    vals = f(*X.T, 0.3, 0.8, 2.0, 10.0, 5.0, 4.0)  # k1, k2, k3 sorted by name
    assert np.all(vals <= 1e-15)


def test_a_wrong_law_is_refused_by_the_proof(monkeypatch):
    """A mutant ω_c without the δ̇ term: V̇ is no longer the closed form, and lyapunov_rate says so."""
    right = pf.omega_law

    def wrong(kappa=pf.kappa_p):
        d_dot = sp.diff(pf.delta(), e2) * (-kappa * pf.target_rate() * e1 + pf.u_d * sp.sin(e3))
        return right(kappa) - d_dot

    monkeypatch.setattr(pf, "omega_law", wrong)
    pf.lyapunov_rate.cache_clear()
    pf.lyapunov_rate_at_nu_c.cache_clear()
    try:
        with pytest.raises(RuntimeError, match="not the closed form"):
            pf.lyapunov_rate()
    finally:
        pf.lyapunov_rate.cache_clear()
        pf.lyapunov_rate_at_nu_c.cache_clear()


def test_nu_c_dot_of_the_loop_is_the_rate_of_nu_c_along_the_motion(tmp_path):
    from nnstab_sym.model import lowering
    from nnstab_sym.simulation import integrate as sim
    from nnstab_sym.simulation.closed_loop import build

    sc = _scenario(tmp_path)
    m = build("path", sc.n_hidden, sc.curve)
    stage = {str(s): s for s, _e in m.stages}
    assert "_nu_c_0" not in stage and "_nu_c_dot_0" not in stage  # ν_c1 = u_d, a parameter: its rate is 0
    nuc, nucdot = [stage["_nu_c_1"]], [stage["_nu_c_dot_1"]]
    f = lowering.function("nuc", [("x", m.state), ("t", [sp.Symbol("t", real=True)]), ("p", m.params)],
                          [("nuc", sp.Matrix(nuc)), ("nucdot", sp.Matrix(nucdot))], m.stages)
    comp = sim.compiled_for(sc)
    p = sim.param_vector(sc, "nn")
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = sim.initial_state(sc)
        x[:6] = [rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-0.5, 0.5),
                 rng.uniform(-1, 1), rng.uniform(0, 40)]
        xd = np.array(comp.rhs(x, 0.0, p)).ravel()
        h = 1e-6
        fd = (np.array(f(x + h * xd, 0.0, p)[0]) - np.array(f(x - h * xd, 0.0, p)[0])) / (2 * h)
        assert abs(float(fd[0, 0]) - float(np.array(f(x, 0.0, p)[1])[0, 0])) < 1e-5


@pytest.mark.parametrize("extra, params, needle", [
    ("", "theta_a = 1.6", "theta_a = 1.6 must be below π/2"),
    ("lambda0 = 2e9", "", "lambda0 must lie within"),
])
def test_bad_path_fields_are_one_line(tmp_path, extra, params, needle):
    with pytest.raises(UsageError, match=needle):
        _scenario(tmp_path, extra, params)


def test_path_is_for_the_paper_base_and_needs_a_curve(tmp_path):
    import tomllib

    from nnstab_sym.simulation import design

    text = SCENARIO.format(extra="", params="")
    with pytest.raises(UsageError, match="only the tracking law"):
        design.parse(tomllib.loads(text.replace('name = "p"', 'name = "p"\nplatform = "omni"')), "p")
    no_ref = text.split("[task.reference]")[0] + "[law]" + text.split("[law]")[1]
    with pytest.raises(UsageError, match="needs a .task.reference. table"):
        design.parse(tomllib.loads(no_ref), "p")
    tracking = text.replace('kind = "path"', 'kind = "tracking"')
    with pytest.raises(UsageError, match="task.u_d is for task.kind = 'path'"):
        design.parse(tomllib.loads(tracking), "p")
    tracking = tracking.replace("u_d = 0.3", "lambda0 = 1.0")
    with pytest.raises(UsageError, match="task.lambda0 is for task.kind = 'path'"):
        design.parse(tomllib.loads(tracking), "p")


def test_a_run_whose_target_leaves_the_regular_path_is_refused(tmp_path):
    """The runtime guard of report.run: λ(t) through a point where |p'(λ)| = 0 is one line, not a report."""
    import sympy as sp

    from nnstab_sym.model.references import Reference
    from nnstab_sym.simulation import report
    from nnstab_sym.simulation.integrate import Trajectory

    sc = _scenario(tmp_path)
    t = sp.Symbol("t", real=True)
    sc.curve = Reference("expression", t * t, sp.S.Zero)  # stops at λ = 0
    X = np.zeros((11, 6))
    X[:, 5] = np.linspace(1.0, -1.0, 11)
    tr = Trajectory("nn", np.linspace(0, 1, 11), X)
    with pytest.raises(UsageError, match="virtual target reached λ = 0 at t = 0.5 s"):
        report._check_target(sc, tr)
    X[:, 5] = np.linspace(1.0, 2.0, 11)
    report._check_target(sc, Trajectory("nn", np.linspace(0, 1, 11), X))  # regular there: passes
