"""The kind of a printed difference is decided by the reading the checker finds, not by a list:
each kind has a mutant that must be classified as that kind (and one that must not)."""

from dataclasses import replace

import pytest
import sympy as sp

from nnstab_sym.audit import audit_claims as ac
from nnstab_sym.audit import marks as mk
from nnstab_sym.audit import printed as pr
from nnstab_sym.audit.checkers import run
from nnstab_sym.audit.claims import Claim, Kind, Verdict
from nnstab_sym.model.symbols import e3, k1, v_r

x, y = sp.symbols("x y", real=True)


@pytest.fixture(scope="module")
def claims(paper_model):
    return {c.id: c for c in ac.all_audit_claims(paper_model)}


def _with(claim: Claim, **data) -> Claim:
    return replace(claim, data={**claim.data, **data})


# ---------------------------------------------------------------- the classification
@pytest.fixture(scope="module")
def results(claims):
    ids = ("paper.skew-2.2", "em.eq58", "ly.eq66", "t1.assumption4", "cf.eq69", "nn.eq10a", "nn.eq27-dims",
           "nn.eq44-in-43a", "nn.eq43b-dims", "nn.F-G-dims", "nn.eq37c", "nn.eq38")
    return {i: run(claims[i]) for i in ids}


def test_findings_by_kind(results):
    kinds = {i: (str(r.verdict), r.kind and str(r.kind)) for i, r in results.items()}
    assert kinds == {
        "paper.skew-2.2": ("printed-differs", "notation"), "nn.eq37c": ("printed-differs", "notation"),
        "nn.eq38": ("printed-differs", "notation"),
        "em.eq58": ("printed-differs", "mathematics"), "ly.eq66": ("printed-differs", "mathematics"),
        "nn.eq43b-dims": ("printed-differs", "mathematics"), "nn.F-G-dims": ("printed-differs", "notation"),
        "t1.assumption4": ("fails", "mathematics"),
        "nn.eq10a": ("printed-differs", "minor"), "nn.eq44-in-43a": ("printed-differs", "minor"),
        "cf.eq69": ("holds", None), "nn.eq27-dims": ("holds", None),
    }
    assert all(r.as_expected for r in results.values())


def test_convention_is_cited(results):
    r = results["nn.eq27-dims"]
    assert r.holds_under.startswith("§2.3 (seed line 96)") and "augmented" in r.holds_under


def test_undefined_symbol_is_reported_not_mapped(results):
    r = results["nn.eq38"]
    assert r.undefined == ["\\tilde{\\sigma}'"] and "defined nowhere" in r.detail
    assert r.residual is None  # no value as printed
    assert "$\\tilde{\\sigma}'$ read as $\\hat{\\sigma}'$" in r.correction


# ---------------------------------------------------------------- mathematics: a sign mutant
def test_sign_mutant_of_a_correct_equation_is_mathematics(claims):
    c = claims["em.eq21"]
    assert run(c).verdict == Verdict.HOLDS
    lhs = c.data["lhs"].as_mutable()
    lhs[0] = v_r * sp.cos(e3) - k1 * sp.Symbol("e1", real=True)
    r = run(_with(c, lhs=lhs))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.MATHEMATICS
    assert r.correction.startswith("flip the sign") or r.correction.startswith("replace")


def test_a_sign_is_not_a_mark():
    r = run(Claim("t", ("0",), "sign", "identity", {"lhs": x - y, "rhs": x + y}, printed=True))
    assert r.kind == Kind.MATHEMATICS and r.correction == "replace y by −y"


# ---------------------------------------------------------------- notation: a dropped dot
def test_dot_restored_makes_the_skew_property_hold(claims, paper_model):
    c = claims["paper.skew-2.2"]
    Mb, Mb_dot, Vb = pr.mbar_symbols(paper_model.Mbar.rows)
    r = run(_with(c, matrix=Mb_dot - 2 * Vb))
    assert r.verdict == Verdict.HOLDS and r.kind is None


def test_dropped_dot_in_eq22_is_notation(claims):
    c = claims["em.eq22"]
    e_dot = ac._ep_dot_symbols()
    mutant = pr.eq22(sp.Matrix([e_dot[0], e_dot[1], e3]))  # ė3 printed as e3 (both places)
    r = run(_with(c, lhs=mutant))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.NOTATION
    assert r.correction.count("(the dot restored)") == 2 and "$e_{3}$" in r.correction


def test_swapped_hat_in_37b_is_notation(claims):
    s = pr.nn_symbols()
    swapped = sp.MatAdd(s["Wtilde"].T * s["sigmahat"], s["W"].T * s["sigmahat"])  # σ̃ printed as σ̂
    c = replace(claims["nn.eq37c"], id="t", expected=Verdict.HOLDS, expected_kind=None)
    r = run(_with(c, printed_expr=swapped))
    assert r.kind == Kind.NOTATION and "hat read as tilde" in r.correction
    right = sp.MatAdd(s["Wtilde"].T * s["sigmahat"], s["W"].T * s["sigmatilde"])
    assert run(_with(c, printed_expr=right)).verdict == Verdict.HOLDS


def test_prime_changing_the_shape_is_not_a_reading():
    s = pr.nn_symbols()
    defined = mk.glyph_index(s.values())
    assert s["sigmahat'"] not in mk.variants_of(s["sigmahat"], defined)
    assert mk.variants_of(s["sigmatilde'"], defined) == [s["sigmahat'"]]


# ---------------------------------------------------------------- convention: holds, cited
def test_stated_convention_makes_eq27_hold_and_without_it_it_differs(claims):
    c = claims["nn.eq27-dims"]
    assert run(c).verdict == Verdict.HOLDS
    r = run(_with(c, conventions=()))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind != Kind.NOTATION and r.holds_under is None


def test_convention_does_not_rescue_a_dimension_error(claims):
    """§4's F = G = diag{10, 10} conforms with (43) only as shorthand for 10·I: notation (issue #27), through the
    correction's stated kind; without that kind the same correction is a difference of mathematics."""
    c = claims["nn.F-G-dims"]
    r = run(c)
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.NOTATION and "10·I" in r.correction
    plain = replace(c, corrections=tuple(replace(k, kind=None) for k in c.corrections))
    assert run(plain).kind == Kind.MATHEMATICS


# ---------------------------------------------------------------- glyph readings of undefined symbols
def test_undefined_glyph_without_a_defined_twin_does_not_hold():
    q = mk.UndefinedSymbol("q1", real=True)
    r = run(Claim("t", ("0",), "undefined", "identity", {"lhs": x * q, "rhs": x * y}, printed=True))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.undefined == ["q_{1}"] and r.holds_under is None


def test_eq69_needs_eta1_defined(claims):
    c = claims["cf.eq69"]
    nu2 = sp.Symbol("nu2", real=True)
    r = run(_with(c, rhs=c.data["rhs"].subs(sp.Symbol("eta1", real=True), 2 * nu2)))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.undefined == ["n_{1}"]


# ---------------------------------------------------------------- minor: index placement, zero padding
def test_eq10a_with_theta_outside_the_sum_holds_and_a_sign_error_is_mathematics(claims):
    c = claims["nn.eq10a"]
    def outside(e):  # the θ_wi term (free of j) moved out of the sum
        free = sum(t for t in e.function.args if not t.has(e.limits[0][0]))
        return sp.Sum(e.function - free, e.limits[0]) + free

    fixed = c.data["lhs"].applyfunc(outside)
    assert run(_with(c, lhs=fixed)).verdict == Verdict.HOLDS
    r = run(_with(c, lhs=-fixed))
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.kind == Kind.MATHEMATICS


def test_eq44_padding_is_minor_and_the_padded_form_holds(claims):
    c = claims["nn.eq44-in-43a"]
    r = run(c)
    assert r.kind == Kind.MINOR and "zero first row" in r.correction and "§2.3" in r.correction
    padded = sp.Matrix.vstack(sp.zeros(1, ac.NH), c.data["env"][pr.SIG_HAT_PRIME])
    assert run(_with(c, env={**c.data["env"], pr.SIG_HAT_PRIME: padded})).verdict == Verdict.HOLDS


def test_expected_kind_is_checked(claims):
    r = run(replace(claims["em.eq58"], expected_kind=Kind.NOTATION))
    assert r.kind == Kind.MATHEMATICS and not r.as_expected


# ---------------------------------------------------------------- the readings come from the symbols themselves
def test_glyphs_are_parsed_from_the_names():
    assert mk.parse(r"\dot{\bar{M}}") == mk.Glyph("bar{M}", dot=True)
    assert mk.parse(r"\hat{\sigma}'") == mk.Glyph("sigma", accent="hat", prime=True)
    assert mk.parse(r"\dot{e}_1") == mk.Glyph("e", "1", dot=True) and mk.parse("e1") == mk.Glyph("e", "1")
    assert mk.parse("eta1") == mk.Glyph("eta", "1") and mk.parse("nu_c1") == mk.Glyph("nu", "c1")


def test_a_dropped_dot_on_a_fresh_claim_is_notation_without_any_list():
    xd = sp.Symbol(r"\dot{x}", real=True)
    r = run(Claim("t", ("0",), "dot", "identity", {"lhs": 2 * x + y, "rhs": 2 * xd + y}, printed=True))
    assert r.kind == Kind.NOTATION and r.correction == "$x$ read as $\\dot{x}$ (the dot restored)"
    r = run(Claim("t", ("0",), "glyph", "identity", {"lhs": sp.Symbol("n2", real=True) * y,
                                                       "rhs": sp.Symbol("eta2", real=True) * y}, printed=True))
    assert r.kind == Kind.NOTATION and "glyph n2 read as η2" in r.correction  # a defined n2: not the transcription's
