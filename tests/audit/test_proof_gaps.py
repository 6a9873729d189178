"""The gaps of Theorem 1's proof as audit claims (issue #27, item 1): each decided with evidence, each failing on a
mutant of its data."""

from __future__ import annotations

from dataclasses import replace

import pytest
import sympy as sp

from nnstab_sym.audit import audit_claims as ac
from nnstab_sym.audit.checkers import run
from nnstab_sym.audit.claims import Kind, Verdict
from nnstab_sym.model import control_laws as cl
from nnstab_sym.model.symbols import e2, eps, t


@pytest.fixture(scope="module")
def gaps():
    return {c.id: c for c in ac.proof_gaps_audit()}


def _with(claim, **data):
    return replace(claim, data={**claim.data, **data})


def _without_evidence(claim):
    return replace(claim, data={k: v for k, v in claim.data.items() if k != "evidence"})


# ---------------------------------------------------------------- (i) e2 is not in V̇
def test_vdot_without_e2_is_not_negative_outside_a_compact_set(gaps):
    r = run(_without_evidence(gaps["t1.gap-e2"]))
    assert r.verdict == Verdict.FAILS and r.kind == Kind.MATHEMATICS and r.as_expected
    assert "e2 axis" in r.detail and r.counterexample["e2"] == 1e6


def test_an_e2_term_in_vdot_makes_it_hold(gaps):
    """Mutant: V̇ − e2² (as if V̇ had an e2 term) is a negative definite form in e_p plus input terms: holds."""
    c = _without_evidence(gaps["t1.gap-e2"])
    r = run(_with(c, vdot=c.data["vdot"] - e2**2))
    assert r.verdict == Verdict.HOLDS and not r.as_expected


def test_e2_grows_past_b13_without_excitation_and_stays_bounded_with_it():
    off, on = ac.e2_runs()
    h = ac.E2_RUN["horizon"]
    b13 = 1.25 * ac.E2_RUN["amp"]  # ‖P‖₂/λ_min(Q) = 5/4 at §4's gains
    assert off.at(h) > b13 and off.at(h) > 1.5 * off.at(h / 2) > 0  # past b13 and still rising
    half = on.t >= h / 2
    assert abs(on.e2).max() < b13 and abs(on.e2[half]).max() <= 1.01 * abs(on.e2[~half]).max()


# ---------------------------------------------------------------- (ii) ν_c jumps at the switch
def test_switch_of_23c_makes_nu_c_jump(gaps):
    r = run(gaps["t1.gap-switch"])
    assert r.verdict == Verdict.FAILS and r.as_expected
    assert r.counterexample["jump_nu_c1"] == 1.0 and r.counterexample["n_e_p"] == 0.05


def test_a_continuous_g_makes_the_jump_disappear(gaps):
    """Mutants: g continuous across the switch (both branches sin t) holds; a C⁰ ramp still fails (ν̇_c jumps)."""
    c = gaps["t1.gap-switch"]
    n = c.data["var"]
    assert run(_with(c, g=sp.Piecewise((sp.sin(t), n >= eps), (sp.sin(t), True)))).verdict == Verdict.HOLDS
    ramp = sp.Piecewise((0, n <= eps / 2), (2 * n / eps - 1, n < eps), (1, True)) * sp.sin(t)
    r = run(_with(c, g=ramp))
    assert r.verdict == Verdict.FAILS and "∂g/∂‖e_p‖" in r.detail


def test_the_smooth_switch_law_option_is_c1(gaps):
    r = run(gaps["t1.smooth-switch"])
    assert r.verdict == Verdict.HOLDS and r.as_expected
    assert gaps["t1.smooth-switch"].data["g"] == cl.g_blend(gaps["t1.smooth-switch"].data["var"], eps,
                                                             sp.Symbol("w", positive=True))


# ---------------------------------------------------------------- (iii) (51)'s first line
def test_eq51_as_printed_does_not_follow_at_zhat_zero(gaps):
    r = run(gaps["t1.eq51-robust"])
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.MATHEMATICS and r.as_expected
    assert r.counterexample["‖Ẑ‖_F"] == 0.0 and r.residual == -1.0
    assert "undecidable from the text" in r.detail


def test_eq51_with_zhat_holds_and_the_valid_step_holds(gaps):
    """Mutant: (51) printed with ‖Ẑ‖_F, as (41) has it, holds; the valid step −K_z‖Z̃‖_F‖e_c‖² holds symbolically."""
    c = gaps["t1.eq51-robust"]
    a, b = (next(s for s in c.data["lhs"].free_symbols | c.data["rhs"].free_symbols if str(s) == n)
            for n in ("‖Ẑ‖_F", "‖Z̃‖_F"))
    rhs_hat = c.data["rhs"].xreplace({b: a})
    assert run(_with(c, rhs=rhs_hat)).verdict == Verdict.HOLDS
    v = run(gaps["t1.eq51-valid"])
    assert v.verdict == Verdict.HOLDS and v.method == "symbolic" and v.as_expected
