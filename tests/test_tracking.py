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
                "sin(t, 1)", "foo(t)", "x + 1", "sin(x=t)", "t; t", "1 < t"):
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
