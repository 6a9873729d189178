"""Verdicts a user can trust (issue 23): real-number semantics (`undefined`, never a `holds` or `fails` on a claim
found undefined; one-line refusal of a claim undefined everywhere) and refutations that are proofs (a rigorous Arb
check of every candidate, in every method; identities never refuted)."""

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from flint import arb

from nnstab_sym.verification import claim_language as cl
from nnstab_sym.verification import intervals as iv
from nnstab_sym.verification import lyapunov_claims as lc
from nnstab_sym.verification import methods as V

x, y = sp.symbols("x y", real=True)


def claim(margin, box, premise=None, strict=True, **kw):
    vs = tuple(sorted(margin.free_symbols | (premise.free_symbols if premise is not None else set()) | {x},
                      key=str))
    return V.Inequality("c", (), str(margin), vs, margin, tuple(box[:len(vs)]), premise=premise, strict=strict, **kw)


def stated(text, variables, premise=None, **kw):
    t = {"id": "c", "margin": text, "variables": variables, **kw}
    if premise is not None:
        t["premise"] = premise
    return cl.build(t, lc.parameter_values())


# ---------------------------------------------------------------- interval rules sound for the real function
@pytest.mark.parametrize("expr,box,status", [
    (sp.sqrt(x), (-1, -0.5), iv.UNDEFINED), (sp.sqrt(x), (-1, 1), iv.MAYBE), (sp.sqrt(x), (0.25, 1), iv.DEFINED),
    (x ** sp.Rational(1, 3), (-2, -1), iv.UNDEFINED), (x ** sp.Rational(-1, 2), (0, 1), iv.MAYBE),
    (sp.log(x), (-1, -0.5), iv.UNDEFINED), (sp.log(x), (0, 1), iv.MAYBE), (sp.log(x), (0.5, 1), iv.DEFINED),
    (1 / x, (-1, 1), iv.MAYBE), (1 / x, (0.5, 1), iv.DEFINED), (sp.tan(x), (1, 2), iv.MAYBE),
    (sp.tan(x), (0, 1), iv.DEFINED), (sp.sqrt(x**2 + 1), (-1, 1), iv.DEFINED),
])
def test_enclosure_status(expr, box, status):
    f = iv.compile_enclosure(expr, [x])
    ball, st = f([iv.interval(*box)])
    assert st == status, (expr, box, ball, st)
    if status != iv.DEFINED:  # no caller can certify or refute from the plain ball there
        g = iv.compile_interval(expr, [x])([iv.interval(*box)])
        assert not (g > -1e300) and not (g < 1e300)


def test_atan2_at_the_origin_is_undefined_and_maybe_around_it():
    f = iv.compile_enclosure(sp.atan2(y, x), [x, y])
    assert f([arb(0), arb(0)])[1] == iv.UNDEFINED
    assert f([iv.interval(-1, 1), iv.interval(-1, 1)])[1] == iv.MAYBE
    assert f([iv.interval(0.5, 1), iv.interval(-1, 1)])[1] == iv.DEFINED


def test_a_sign_of_the_box_proves_the_domain_without_per_box_checks():
    f = iv.compile_enclosure(sp.sqrt(x) + sp.log(y), [x, y], domain=[(0, 0.3), (1e-9, 2)])
    assert f([iv.interval(0, 0.3), iv.interval(1e-9, 2)])[1] == iv.DEFINED  # x ≥ 0 and y > 0 on this box
    g = iv.compile_enclosure(sp.sqrt(x), [x])  # no box: [0, 0.3]'s ball reaches below 0 by rounding
    assert g([iv.interval(0, 0.3)])[1] == iv.MAYBE


@pytest.mark.parametrize("expr", [sp.sqrt(x - y), sp.log(x * y + sp.Rational(1, 2)), x / (x - y + sp.Rational(1, 3)),
                                  (x + 1) ** sp.Rational(3, 2) - y, sp.atan2(y, x) * sp.sqrt(y + 1),
                                  sp.tan(2 * x) + y ** sp.Rational(-1, 3)])
def test_enclosure_holds_every_defined_value_and_status_is_honest(expr):
    f = iv.compile_enclosure(expr, [x, y])
    g = sp.lambdify((x, y), expr, "numpy")
    rng = np.random.default_rng(1)
    for _ in range(60):
        lo = rng.uniform(-1.5, 1.5, 2)
        hi = lo + rng.uniform(0, 1, 2)
        ball, st = f([iv.interval(lo[0], hi[0]), iv.interval(lo[1], hi[1])])
        pts = rng.uniform(lo, hi, size=(300, 2))
        with np.errstate(all="ignore"):
            vals = np.asarray(g(pts[:, 0], pts[:, 1]), dtype=float)
        if st == iv.DEFINED:
            assert np.isfinite(vals).all(), (expr, lo, hi)
            assert float(ball.lower()) <= vals.min() + 1e-12 and vals.max() - 1e-12 <= float(ball.upper())
        if st == iv.UNDEFINED:
            assert not np.isfinite(vals).any(), (expr, lo, hi)


# ---------------------------------------------------------------- no method says holds or fails where undefined
@pytest.mark.parametrize("text,variables", [
    ("sqrt(x) <= 0.1", {"x": [-1, -0.5]}), ("sqrt(x) >= 0", {"x": [-1, 1]}), ("x**0.5 >= 0", {"x": [-1, 1]}),
    ("sqrt(x) < -1", {"x": [-1, -0.5]}), ("log(x) > -100", {"x": [-1, 1]}), ("x**(1/3) > -2", {"x": [-1, 1]}),
    ("atan2(y, x) > -4", {"x": [-1, 1], "y": [-1, 1]}), ("1/x > -1e9", {"x": [-1, 1]}),
])
def test_undefined_claims_are_undefined_from_every_method(text, variables):
    """Undefined on a part of the box with interior, or at its centre or its point nearest to 0 (which sampling and
    falsification check): every method says `undefined`, naming a point where it is (re-checked here)."""
    c = stated(text, variables)
    for r in V.verify(c, 4000, 0, max_boxes=5000):
        assert r.verdict == "undefined", (text, r.method, r.detail)
        if "point" in r.undefined:
            assert V.undefined_at(c, [r.undefined["point"][str(v)] for v in c.variables])


@pytest.mark.parametrize("text,variables", [("1/(x - 0.3) > -1e9", {"x": [-1, 1]}), ("tan(x) > -1e9", {"x": [1, 2]}),
                                            ("1/(x**2 + y - 0.7) > -1e9", {"x": [-1, 1], "y": [0, 1]})])
def test_a_pole_inside_the_box_is_found_by_the_certificate(text, variables):
    """No sample falls on x = 0.3 or π/2: the statistical methods may miss the pole (never `fails` without a confirmed
    counterexample), the certificate proves a zero of the denominator in a small sub-box (intermediate values)."""
    c = stated(text, variables)
    *others, cert = V.verify(c, 4000, 0, max_boxes=5000)
    assert cert.verdict == "undefined" and "box" in cert.undefined, cert.detail
    assert all(b - a < 1e-6 for a, b in cert.undefined["box"].values()), cert.undefined
    for r in others:
        assert r.verdict != "fails" or V.is_counterexample(c, [r.counterexample[str(v)] for v in c.variables])


def test_issue_example_is_undefined_from_all_three_methods():
    c = stated("sqrt(x) <= 0.1", {"x": [-1, -0.5]})
    assert [r.verdict for r in V.verify(c, 2000, 0)] == ["undefined"] * 3
    r = V.certificate(c)  # on its own: the whole box is undefined
    assert r.verdict == "undefined" and r.undefined == {"box": {"x": [-1.0, -0.5]}}, r.detail


def test_a_premise_guards_the_domain():
    c = stated("log(x) > -10", {"x": [-1, 1]}, premise="x > 0.001")
    assert [r.verdict for r in V.verify(c, 4000, 0)] == ["holds"] * 3
    c = stated("sqrt(x) >= 0", {"x": [-1, 1]}, premise="x >= 0")
    assert V.certificate(c).verdict == "holds"


def test_an_undefined_premise_makes_the_claim_undefined():
    c = stated("x**2 + 1 > 0", {"x": [-1, 1]}, premise="sqrt(x) > 0.5")
    assert [r.verdict for r in V.verify(c, 2000, 0)] == ["undefined"] * 3


def test_origin_excluded_by_homogeneous_is_not_undefined():
    c = stated("x*y/(x**2 + y**2) + 1 > 0", {"x": [-1, 1], "y": [-1, 1]}, homogeneous=True)
    assert all(r.verdict == "holds" for r in V.verify(c, 4000, 0)), [r.detail for r in V.verify(c, 4000, 0)]
    c = stated("x*y/(x**2 + y**2) + 1 > 0", {"x": [-1, 1], "y": [-1, 1]})  # the origin is part of it
    assert V.certificate(c).verdict == "undefined"


@pytest.mark.parametrize("text", ["1/(x-x) > 0", "log(x-x) > 0", "sqrt(-1) + x > 0", "atan2(0,0) + x > 0",
                                  "x + (-8)**(1/3) > 0"])
def test_claims_undefined_everywhere_are_refused_in_one_line(tmp_path, text):
    f = tmp_path / "c.toml"
    f.write_text(f'name = "u"\nmutants = false\n[[claim]]\nid = "u"\nmargin = "{text}"\n'
                 'variables = { x = [-1, 1] }\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "-q", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "undefined for every value" in p.stderr, p.stderr
    assert not (tmp_path / "o").exists()


def test_a_range_that_contradicts_a_symbols_sign_is_refused():
    with pytest.raises(Exception, match="positive .* but its range"):
        V.verify(stated("k1 + x > -5", {"x": [0, 1]}, parameters={"k1": [-1, 1]}), 100, 0)
    n = sp.Symbol("n", integer=True)
    with pytest.raises(ValueError, match="integer"):
        V.Inequality("c", (), "", (n,), sp.sin(sp.pi * n) + 1, ((-1.0, 1.0),)).check()


def test_cli_exit_4_for_an_undefined_claim_without_casadi_noise(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('name = "u"\nsamples = 2000\nmutants = false\n[[claim]]\nid = "u"\nmargin = "sqrt(x) <= 0.1"\n'
                 'variables = { x = [-1, -0.5] }\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "-q", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 4, p.stdout + p.stderr
    assert "NaN detected" not in p.stderr and p.stderr.count("\n") <= 1, p.stderr
    assert p.stdout.count("undefined") == 3
    assert 'Undefined at: {"point": {"x": -1.0}}' in (tmp_path / "o" / "report.md").read_text()


# ---------------------------------------------------------------- every refutation is a proof
IDENTITIES = [sp.cosh(x) ** 2 - sp.sinh(x) ** 2 - 1, sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1,
              sp.cosh(x + y) - sp.cosh(x) * sp.cosh(y) - sp.sinh(x) * sp.sinh(y)]


@pytest.mark.parametrize("expr", IDENTITIES)
def test_identities_are_never_refuted(expr):
    c = claim(expr, ((-3.0, 3.0), (-3.0, 3.0)), strict=False)
    for r in V.verify(c, 20_000, 0, max_boxes=3000):
        assert r.verdict != "fails", (r.method, r.detail)
        assert r.worst_margin is None or r.worst_margin >= 0, (r.method, r.worst_margin)


@pytest.mark.parametrize("margin,box", [(x**2 - sp.log(1 + x**2), (-1.0, 1.0)), (sp.Rational(1, 1000) + 0 * x,
                                                                                  (-1.0, 1.0))])
def test_sampling_does_not_refute_true_claims_near_zero(margin, box):
    c = claim(margin, (box,), strict=False)
    r = V.sampling(c, 200_000, 0)
    assert r.verdict == "holds" and r.violations == 0 and r.worst_margin >= 0, r.detail


def test_sampling_verdict_agrees_with_its_worst_margin():
    for m in (x**2 - y**2 + sp.Rational(1, 10**12), x - y, sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1 - y**2):
        r = V.sampling(claim(m, ((-1.0, 1.0),) * 2, strict=False), 50_000, 0)
        assert (r.verdict == "fails") == (r.worst_margin < 0), (m, r.verdict, r.worst_margin)
        if r.verdict == "fails":
            assert V.is_counterexample(r.claim, [r.counterexample[str(v)] for v in r.claim.variables])


def test_a_point_value_is_not_a_refutation():
    """An identity's exact 0 evaluated to 4096 bits is a tiny number of either sign; Arb's ball holds 0."""
    c = claim(IDENTITIES[1], ((-3.0, 3.0),), strict=False)
    pts = [[-2.1034118937335555], [0.3], [2.9]]
    assert not any(V.is_counterexample(c, p) for p in pts)
    assert all(V.classify_point(c, p) is None for p in pts)  # neither: the balls cannot tell


def test_the_certificate_tests_the_falsifications_counterexample_first():
    """(54) with k3 > 1/8 (the derived condition is k3 > 1/4) and ranged gains: undecided at the certificate's box
    cap on its own, `fails` once given falsification's confirmed counterexample (issue 23)."""
    c = stated("-terms_54", {"e1": [-1, 1], "e3": [-1, 1], "e4": [-1, 1], "e5": [-1, 1]},
               premise=["e1**2 + e3**2 + e4**2 + e5**2 > 1/4", "k1 > k2/4", "k3 > 1/8"],
               parameters={"k1": [0.01, 10], "k2": [0.01, 10], "k3": [0.01, 10]})
    s, f, cert = V.verify(c, 5000, 0, max_boxes=2000)
    assert f.verdict == "fails" and cert.verdict == "fails", (f.detail, cert.detail)
    assert cert.technique == "a given counterexample, checked with Arb"
    assert V.is_counterexample(c, [cert.counterexample[str(v)] for v in c.variables])
    assert V.certificate(c, max_boxes=2000).verdict == "undecided"


# ---------------------------------------------------------------- honest output
def test_counterexamples_are_written_exactly_and_inside_their_box():
    c = V.Inequality("c", (), "", (x,), sp.sin(x) - sp.Rational(1, 2), ((0.0, float(sp.pi)),), expected="fails")
    for r in V.verify(c, 2000, 0):
        if r.verdict == "fails":
            v = r.to_json()["counterexample"]["x"]
            assert 0.0 <= v <= float(sp.pi) and v == r.counterexample["x"]  # the float checked, to 17 digits
            assert V.is_counterexample(c, [v])


@pytest.mark.parametrize("toml,needle", [
    ('margin = "e1^2 > 0"\nvariables = { e1 = [-1, 1] }', "use ** for powers"),
    ('margin = "x + 1 > 0"\nvariables = { x = [0, inf] }', "claim[0].variables.x[1] must be finite, got inf"),
    ('margin = "x + 1 > 0"\nvariables = { x = [nan, 1] }', "claim[0].variables.x[0] must be finite, got nan"),
    ('margin = "x + 1 > 0"\nvariables = { x = [1, 0] }', "variables.x is inverted"),
])
def test_bad_claims_are_one_plain_line(tmp_path, toml, needle):
    f = tmp_path / "c.toml"
    f.write_text(f'name = "b"\nmutants = false\n[[claim]]\nid = "c"\n{toml}\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "-q", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and needle in p.stderr, p.stderr
    assert "tuple[" not in p.stderr and "constrained" not in p.stderr


def test_a_point_range_is_a_range():
    c = stated("x*y + 1 > 0", {"x": [0.5, 0.5], "y": [-1, 1]})
    assert [r.verdict for r in V.verify(c, 2000, 0)] == ["holds"] * 3
    c = stated("x*y + 0.25 > 0", {"x": [0.5, 0.5], "y": [-1, 1]})
    assert [r.verdict for r in V.verify(c, 2000, 0)] == ["fails"] * 3


# ---------------------------------------------------------------- the certificate decides more
@pytest.mark.parametrize("margin,verdict", [
    (x**2 - 2 * x * y + y**2, "holds"), (x**2 - 3 * x * y + y**2, "fails"), (x * y, "fails"),
    (-(y**2) + 0 * x, "fails"),  # leading minors 0, 0 (both ≥ 0), yet not semidefinite: every principal minor counts
    (x**2 + 2 * x * y + y**2 + (x - y) ** 2, "holds"), (x**2 - sp.Rational(1, 10**12) * y**2, "fails"),
])
def test_non_strict_quadratic_forms_are_decided_exactly(margin, verdict):
    c = V.Inequality("c", (), "", (x, y), sp.expand(margin), ((-1.0, 1.0),) * 2, strict=False)
    r = V.certificate(c)  # (a sign proof or an elimination may come first)
    assert r.verdict == verdict and (r.technique.endswith("principal minors, exact")
                                     or r.technique == "SymPy sign proof"), r.detail
    if verdict == "fails":
        assert V.is_counterexample(c, [r.counterexample["x"], r.counterexample["y"]])
    t = V.certificate(c, exact=False)  # the branch and bound alone: never the wrong way
    assert t.verdict in (verdict, "undecided")
