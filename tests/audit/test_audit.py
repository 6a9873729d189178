"""The audit of the printed equations: verdicts, corrections, and mutants that must flip them."""

from dataclasses import replace

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.audit import audit_claims as ac
from nnstab_sym.audit import printed as pr
from nnstab_sym.audit.checkers import run
from nnstab_sym.audit.claims import Claim, Kind, Verdict
from nnstab_sym.model import control_laws as cl
from nnstab_sym.model import error_model as em
from nnstab_sym.model import lyapunov as ly
from nnstab_sym.model import neural_net as nn
from nnstab_sym.model.functions import NUMPY_FUNCS
from nnstab_sym.model.symbols import e1, e2, e3, eta1, k1, k2, k3, omega, v_r, vdot_r, vL


@pytest.fixture(scope="module")
def audit(paper_model):
    claims = ac.all_audit_claims(paper_model)
    return {c.id: c for c in claims}, {c.id: run(c) for c in claims}


def test_every_audit_verdict_is_the_expected_one(audit):
    _, results = audit
    assert {k: str(r.verdict) for k, r in results.items() if not r.as_expected} == {}


@pytest.mark.parametrize("cid", ["em.eq20", "em.eq21", "em.eq22", "em.eq59", "ly.eq61", "ly.eq62", "ly.eq63",
                                 "ly.eq65", "ly.eq67", "t1.eq53", "t1.eq54", "t1.eq56", "t1.eq57", "cf.eq68"])
def test_printed_equations_that_hold_are_decided_symbolically(audit, cid):
    assert audit[1][cid].verdict == Verdict.HOLDS and audit[1][cid].method == "symbolic"


def test_eq58_sign_contradicts_24_and_59(audit):
    r = audit[1]["em.eq58"]
    assert r.verdict == Verdict.PRINTED_DIFFERS
    assert "contradicting (24)" in r.correction and r.counterexample


def test_eq66_lost_its_minus_sign(audit):
    r = audit[1]["ly.eq66"]
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.correction.startswith("flip the sign of the term")
    assert "Min(k3, k1*k2)" in r.correction


def test_eq69_n1_is_the_transcriptions_eta1(audit):
    r = audit[1]["cf.eq69"]
    assert r.verdict == Verdict.HOLDS and r.undefined == ["n_{1}"] and r.correction is None
    assert "$n_{1}$ (defined nowhere) is $\\eta_{1}$" in r.holds_under


def test_skew_property_printed_without_the_dot(audit):
    r = audit[1]["paper.skew-2.2"]
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.NOTATION
    assert r.correction == "$\\bar{M}$ read as $\\dot{\\bar{M}}$ (the dot restored)"


def test_assumption4_alone_is_refuted_with_an_exact_counterexample(audit):
    r = audit[1]["t1.assumption4"]
    assert r.verdict == Verdict.FAILS and r.residual > 0
    ce = {k: sp.Rational(str(v)) for k, v in r.counterexample.items()}
    sym = {str(s): s for s in ly.kinematic_54().free_symbols}
    assert ly.kinematic_54().subs({sym[k]: v for k, v in ce.items() if k in sym}) > 0
    assert ce["k1"] > 0 and ce["k2"] > 0 and ce["k3"] > 0


def test_derived_gain_conditions_are_exact():
    conds = ly.negative_definite_conditions()
    assert sp.simplify(conds[0] - (k1 - k2 / 4)) == 0 and sp.simplify(conds[1] - (k3 - sp.Rational(1, 4))) == 0


def test_nn_findings(audit):
    res = audit[1]
    assert res["nn.eq10a"].kind == Kind.MINOR and "belongs outside" in res["nn.eq10a"].correction
    assert res["nn.eq43b-dims"].kind == Kind.MATHEMATICS and "σ̂'ᵀ" in res["nn.eq43b-dims"].correction
    assert res["nn.eq38"].kind == res["nn.eq37c"].kind == Kind.NOTATION
    assert res["nn.eq38"].correction and res["nn.eq37c"].correction
    assert res["nn.eq49"].verdict == Verdict.HOLDS and res["nn.eq48"].verdict == Verdict.HOLDS


# ---------------------------------------------------------------- mutants
def _mutate(claim: Claim, **data) -> Claim:
    return replace(claim, data={**claim.data, **data})


def test_mutant_flipped_sign_in_nu_c(audit):
    flipped = cl.nu_c().as_mutable()
    flipped[0] = v_r * sp.cos(e3) - k1 * e1
    assert run(_mutate(audit[0]["em.eq21"], rhs=flipped)).verdict == Verdict.PRINTED_DIFFERS


def test_mutant_dropped_term_in_eq20(audit):
    dropped = em.ep_dot().as_mutable()
    dropped[0] = dropped[0] - omega * e2
    r = run(_mutate(audit[0]["em.eq20"], rhs=dropped))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.counterexample


def test_mutant_weakened_gain_condition(audit):
    weak = [k1 - k2 / 8, k2, k3 - sp.Rational(1, 4)]
    r = run(_mutate(audit[0]["t1.gains"], stated=weak))
    assert r.verdict == Verdict.FAILS and r.counterexample["k1"] < r.counterexample["k2"] / 4


def test_mutant_too_small_b13(audit):
    r = run(_mutate(audit[0]["ly.eq67"], rhs=ly.b13() / 2))
    assert r.verdict == Verdict.PRINTED_DIFFERS


def test_mutant_tuning_without_the_novel_term_breaks_49(audit):
    def no_middle(What, Vhat, x_aug, ec, F, G, kappa, ec_norm, sig_hat, sig_prime):
        W_dot, V_dot = nn.tuning(What, Vhat, x_aug, ec, F, G, kappa, ec_norm, sig_hat, sig_prime)
        return W_dot + F * sig_prime * Vhat.T * x_aug * ec.T, V_dot

    r = run(_mutate(audit[0]["nn.eq49"], instance=lambda rng: ac._inst_49(rng, tuning=no_middle)))
    assert r.verdict == Verdict.FAILS


def test_dimension_checker_rejects_a_mis_shaped_expression():
    c = Claim("x", ("0",), "mis-shaped", "conforms",
              {"build": lambda: sp.ones(2, 3) * sp.ones(2, 1), "shape": (2, 1)}, printed=True)
    r = run(c)
    assert r.verdict == Verdict.PRINTED_DIFFERS and "do not conform" in r.detail


def test_mutant_non_homogeneous_law(audit):
    from nnstab_sym.model import chained_form as cf

    bad = cf.nu_c_chained() + sp.Matrix([eta1**2, 0])
    c = audit[0]["cf.law-homogeneous"]
    r = run(_mutate(c, lhs=cf.dilate(bad), rhs=cf.lam * bad))
    assert r.verdict == Verdict.FAILS


# ---------------------------------------------------------------- singular points
def test_nu_c_dot_is_finite_at_e3_zero():
    f = sp.lambdify([e1, e2, e3, v_r, vdot_r, vL, omega, k1, k2, k3], em.nu_c_dot_closed_loop(),
                    modules=[NUMPY_FUNCS, "numpy"])
    for e3v in (0.0, 1e-9, -1e-5, 1e-3):
        val = np.asarray(f(0.3, -0.2, e3v, 0.5, 0.1, 0.2, -0.1, 10, 5, 4), dtype=float)
        assert np.all(np.isfinite(val))
    near = np.asarray(f(0.3, -0.2, 1e-7, 0.5, 0.1, 0.2, -0.1, 10, 5, 4), dtype=float)
    at = np.asarray(f(0.3, -0.2, 0.0, 0.5, 0.1, 0.2, -0.1, 10, 5, 4), dtype=float)
    assert np.allclose(near, at, rtol=0, atol=1e-6)


def test_printed_module_is_only_used_by_the_audit():
    import pathlib

    pkg = pathlib.Path(pr.__file__).parent
    users = sorted(p.name for p in pkg.glob("*.py") if "printed" in p.read_text() and "import printed" in
                   p.read_text().replace("from . import printed as pr", "import printed"))
    assert users == ["audit_claims.py"]
