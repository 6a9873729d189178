"""The claim language: claims stated as data, parsed without executing anything, and what the certificate
decides on them (Gram reduction, exact elimination, sign proofs, gain regions)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import lyapunov as ly
from nnstab_sym.model.symbols import k1, k2, k3
from nnstab_sym.verification import campaign
from nnstab_sym.verification import claim_language as L
from nnstab_sym.verification import gain_regions as G
from nnstab_sym.verification import lyapunov_claims as lc
from nnstab_sym.verification import methods as V

ROOT = Path(__file__).resolve().parents[2]
VALUES = {"k1": 10.0, "k2": 5.0, "k3": 4.0, "K4min": 25.0, "C0": 2.0, "C1": 1.0, "kappa": 0.1, "Z_M": 10.0,
          "slack": 0.01}
E4 = {"e1": [-1, 1], "e3": [-1, 1], "e4": [-1, 1], "e5": [-1, 1]}


def claim(**table) -> V.Inequality:
    return L.build(dict({"id": "c"}, **table), VALUES, "c.toml")


def test_default_campaign_states_the_paper_claims_of_the_package():
    default = tomllib.loads((ROOT / "verify/campaigns/default.toml").read_text())["claim"]
    package = tomllib.loads(lc.PAPER_CLAIMS.read_text())["claim"]
    assert default == package and {t["id"] for t in default} == set(lc.paper_tables())


def test_the_when_of_54_is_the_derived_condition():
    from nnstab_sym.model import expressions
    names = {"k1": k1, "k2": k2, "k3": k3}
    cond, strict = expressions.parse_condition(lc.paper_tables()["t1.54"].when, names)
    assert strict is True and cond == sp.Min(*lc.DERIVED_54)
    assert tuple(ly.negative_definite_conditions()) == lc.DERIVED_54


def test_language_claims_are_the_derivation_quantities():
    c = lc.claim_67(VALUES)
    assert sp.expand(c.margin + ly.V_dot_closed_loop().xreplace({k1: 10, k2: 5, k3: 4})) == 0
    assert c.homogeneous and c.expected == "holds" and c.variables == tuple(sp.symbols("e1 e3 e4 e5", real=True))
    assert lc.claim_67(dict(VALUES, k1=1.0)).expected is None  # outside the derived condition nothing is predicted
    assert lc.claim_54(dict(VALUES, k3=0.25)).expected == "fails"
    c55 = lc.claim_55_57({k: VALUES[k] for k in ("K4min", "C0", "C1", "kappa", "Z_M")}, 0.01)
    kap, zm = sp.Symbol("kappa", positive=True), sp.Symbol("Z_M", positive=True)
    bc = float(ly.b_c().xreplace({ly.K4min: 25, ly.C0: 2, ly.C1: 1, kap: sp.Rational(1, 10), zm: 10}))
    assert c55.domain[0] == (0.0, pytest.approx(10 * bc, rel=1e-15))


@pytest.mark.parametrize("text, message", [
    ('__import__("os")', "unknown function '__import__'"),
    ('__import__("os").system("true")', "only a function name may be called"),
    ("e1.real", "Attribute is not allowed"),
    ("e1 + foo", "unknown name 'foo'"),
    ("e1 > e3 > 0", "a comparison must be one of"),
    ("e1 > 0 and e3 >= 0", "mixes strict"),
    ("(e1 > 0) + 1", "only at the top of a condition"),
    ("'text'", "str is not allowed"),
    ("e1 ** 100", "numeric exponent"),
])
def test_bad_margins_are_one_line_errors_with_a_column(text, message):
    with pytest.raises(UsageError, match="column") as err:
        claim(margin=text, variables=E4)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("table, message", [
    ({"margin": "fro(A) + A", "variables": {"A": {"shape": [2, 2]}}}, "cannot add"),
    ({"margin": "tr(A)", "variables": {"A": {"shape": [2, 3]}}}, "not square"),
    ({"margin": "fro(A @ A)", "variables": {"A": {"shape": [2, 3]}}}, "cannot multiply a 2×3 matrix"),
    ({"margin": "A", "variables": {"A": {"shape": [2, 2]}}}, "needs a scalar, got a 2×2 matrix"),
    ({"margin": "e4", "variables": {"e1": [-1, 1]}}, "base variable e4"),
    ({"margin": "r_c", "variables": {"r_c": [-1, 1]}}, "is a norm"),
    ({"margin": "V_dot", "variables": {"V": [-1, 1]}}, "reserved name"),
    ({"margin": "x", "variables": {"x": [1, -1]}}, "inverted"),
    ({"margin": "x", "variables": {"x": [0, "b_q"]}}, "unknown name 'b_q'"),
    ({"margin": "x", "variables": {"A": {"shape": [1000, 1000]}, "x": [0, 1]}}, "more than 1000"),
    ({"margin": "x", "variables": {"x": [0, 1]}, "when": "k1 > 1"}, "`when` needs `expected`"),
    ({"margin": "x", "variables": {"x": [0, 1]}, "strict": False, "premise": "x > 0", "margin2": 1}, "margin2"),
    ({"margin": "x >= 0", "strict": True, "variables": {"x": [0, 1]}}, "contradicts"),
])
def test_bad_claims_are_refused_before_any_work(table, message):
    with pytest.raises(UsageError) as err:
        claim(**table)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_false_homogeneous_flag_is_not_trusted():
    c = claim(margin="x**2 + y**2 - 1/2", premise="x**2 + y**2 > 1/100", homogeneous=True,
              variables={"x": [-1, 1], "y": [-1, 1]})
    r = V.certificate(c)
    assert r.verdict == "fails" and V.is_counterexample(c, list(r.counterexample.values()))


@pytest.mark.parametrize("variables", [
    {"Zt": {"shape": [2, 1]}, "Z": {"shape": [2, 1]}},
    {"Zt": {"blocks": [[11, 2], [7, 10]]}, "Z": {"blocks": [[11, 2], [7, 10]]}},
    {"Zt": {"shape": [12, 12], "box": [-5, 5]}, "Z": {"shape": [12, 12], "box": [-5, 5]}},
])
def test_50_is_proved_at_any_shape_and_its_mutant_refuted(variables):
    good = claim(margin="fro(Zt)*fro(Z) - fro(Zt)**2 >= tr(transpose(Zt) @ (Z - Zt))", variables=variables)
    r = V.certificate(good)
    assert r.verdict == "holds" and r.technique.startswith("Gram reduction"), r.detail
    bad = claim(margin="fro(Zt)*fro(Z) - 2*fro(Zt)**2 >= tr(transpose(Zt) @ (Z - Zt))", variables=variables)
    r = V.certificate(bad)
    assert r.verdict == "fails", r.detail
    assert V.is_counterexample(bad, [r.counterexample[str(v)] for v in bad.variables])


def test_a_mutated_claim_drops_the_reduction_of_the_original():
    from dataclasses import replace
    good = claim(margin="fro(Zt)*fro(Z) - fro(Zt)**2 >= tr(transpose(Zt) @ (Z - Zt))",
                 variables={"Zt": {"shape": [3, 2]}, "Z": {"shape": [3, 2]}})
    nzt2 = sum(v**2 for v in good.variables[:6])
    r = V.certificate(replace(good, margin=good.margin - nzt2))  # (50) with −2‖Z̃‖²: must not reuse the proof
    assert r.verdict != "holds"


def test_61_67_is_certified_directly_over_its_6d_box_and_its_mutant_fails():
    c = lc.claim_61(VALUES)
    assert len(c.variables) == 6
    r = V.certificate(c)
    assert r.verdict == "holds" and r.technique.startswith("elimination of e2, v_r"), r.detail
    from dataclasses import replace
    r = V.certificate(replace(c, margin=-c.margin))
    assert r.verdict == "fails" and V.is_counterexample(replace(c, margin=-c.margin),
                                                        [r.counterexample[str(v)] for v in c.variables])


def test_box_ends_and_parameters_from_expressions():
    c = claim(margin="brace_55", premise=["r_c > (1 + slack)*b_c", "z >= 0"], variables={"r_c": [0, "10*b_c"],
                                                                                         "z": [0, "3*b_z"]},
              parameters={"K4min": 50.0})
    bc = c.domain[0][1] / 10
    assert bc == pytest.approx(float(ly.b_c().xreplace({ly.K4min: 50, ly.C0: 2, ly.C1: 1,
                                                         sp.Symbol("kappa", positive=True): sp.Rational(1, 10),
                                                         sp.Symbol("Z_M", positive=True): 10})))
    assert V.certificate(c).verdict == "holds"


def test_every_language_function_has_an_interval_rule():
    for fn in ("sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "atan", "sinh", "cosh", "abs"):
        c = claim(margin=f"{fn}(x) + 10", variables={"x": [0.5, 1]})
        assert V.certificate(c).verdict == "holds", fn
    c = claim(margin="atan2(x, y) + 4 > 0", variables={"x": [0.5, 1], "y": [0.5, 1]})
    assert V.certificate(c).verdict == "holds"
    c = claim(margin="max(x, y) - min(x, y) + norm(x, y) > 0", variables={"x": [0.5, 1], "y": [0.5, 1]})
    assert V.certificate(c).verdict == "holds"


def test_gain_region_of_54_is_proved_up_to_the_derived_boundary():
    r = G.gain_region(lc.paper_tables()["t1.54"], {"k3": 4.0}, {"k1": (0.1, 3.0), "k2": (0.1, 10.0)}, n=6, depth=3)
    assert r["contradicts"] == 0 and r["fractions"]["undecided"] < 0.1
    assert set(r["techniques"]) <= {"Sylvester in the gains", "undecided"}
    for x0, x1, y0, y1, verdict, _ in r["cells"]:
        corners = [a - b / 4 for a in (x0, x1) for b in (y0, y1)]
        if verdict == 0:  # only cells that straddle or touch k1 = k2/4 stay undecided
            assert min(corners) <= 1e-12 and max(corners) >= -1e-12, (x0, x1, y0, y1)
        else:
            assert all((c > 0) == (verdict == 1) for c in corners)
    f = r["fractions"]
    assert abs(f["certified"] + f["refuted"] + f["undecided"] - 1) < 1e-5  # each rounded to 6 digits


def test_gain_region_of_a_user_claim():
    t = L.validate({"id": "u", "margin": "k1*x**2 + 1 - k2", "variables": {"x": [-1, 1]}}, "u.toml")
    r = G.gain_region(t, {}, {"k1": (0.1, 2.0), "k2": (0.1, 2.0)}, n=4, depth=2, max_boxes=200, samples=500)
    for _x0, _x1, y0, y1, verdict, _ in r["cells"]:
        if verdict == 1:
            assert y1 <= 1.0  # holds iff k2 < 1
        if verdict == -1:
            assert y0 >= 1.0
    assert r["fractions"]["certified"] > 0.3 and r["fractions"]["refuted"] > 0.3


def _campaign(tables, **extra):
    return campaign.parse(dict({"name": "x", "samples": 2000, "mutants": False, "claim": tables}, **extra), "c.toml")


def test_a_campaign_of_stated_claims_and_its_exit_codes():
    holds = {"id": "a", "margin": "x**2 + 1", "variables": {"x": [-1, 1]}}
    fails = {"id": "b", "margin": "x", "variables": {"x": [-1, 1]}}
    unknown = {"id": "c", "margin": "x**2 + 1e-30 > 0", "strict": True, "variables": {"x": [-1, 1]},
               "methods": ["certificate"]}
    c = _campaign([holds])
    assert c.claims == [] and campaign.run(c).exit_code == 0
    assert campaign.run(_campaign([holds, fails])).exit_code == 1
    assert campaign.run(_campaign([dict(fails, expected="fails")])).exit_code == 0
    cr = campaign.run(_campaign([unknown]), )
    assert cr.exit_code in (0, 3)
    md = campaign.markdown(campaign.run(_campaign([holds])))
    assert "Stated as: margin `x**2 + 1`" in md


def test_campaign_refuses_bad_claim_tables():
    with pytest.raises(UsageError, match="two \\[\\[claim\\]\\] tables"):
        _campaign([{"id": "a", "margin": "1", "variables": {"x": [0, 1]}}] * 2)
    with pytest.raises(UsageError, match="also listed in claims"):
        _campaign([{"id": "t1.54", "margin": "1", "variables": {"x": [0, 1]}}], claims=["t1.54"])
    with pytest.raises(UsageError, match="unknown field"):
        _campaign([{"id": "a", "margin": "1", "variables": {"x": [0, 1]}, "colour": 1}])
    with pytest.raises(UsageError, match="gain_map.claim"):
        _campaign([], gain_map={"claim": "nope"})


def test_the_example_campaign_of_stated_claims_runs_clean():
    c = campaign.load(ROOT / "examples/own_claims.toml")
    cr = campaign.run(c)
    assert cr.exit_code == 0, [(r.claim.id, r.method, r.verdict) for r in cr.results]
    assert {r.claim.id for r in cr.results} == {"mine.vdot", "mine.cauchy-schwarz", "mine.ranged"}
    assert cr.gain_map["fractions"]["certified"] > 0.2 and cr.gain_map["fractions"]["refuted"] > 0.2
