"""The verification engine: interval soundness, mutants killed by every method, no false alarms, bad input."""

import dataclasses
import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model.functions import Sinc
from nnstab_sym.verification import lyapunov_claims as lc
from nnstab_sym.verification import methods as V
from nnstab_sym.verification.campaign import parse
from nnstab_sym.verification.intervals import compile_interval, interval

replace = dataclasses.replace

GAINS = {"k1": 10.0, "k2": 5.0, "k3": 4.0}
CONST = {"K4min": 25.0, "C0": 2.0, "C1": 1.0, "kappa": 0.1, "Z_M": 10.0}
x, y = sp.symbols("x y", real=True)


@pytest.mark.parametrize("expr", [x**2 - 3 * x * y + y**4, Sinc(x) * y, sp.sqrt(x**2 + y**2) - x,
                                  sp.Min(x, y**2) + sp.Max(x * y, -1), (x**4 + y**2) ** sp.Rational(1, 4),
                                  sp.sin(x) * sp.cos(y) + sp.Abs(x - y), 1 / (2 + x**2)])
def test_interval_enclosure_contains_sampled_values(expr):
    f = compile_interval(expr, (x, y))
    g = sp.lambdify((x, y), expr.rewrite(sp.sin) if expr.has(Sinc) else expr, "numpy")
    rng = np.random.default_rng(0)
    for _ in range(40):
        lo = rng.uniform(-2, 2, 2)
        hi = lo + rng.uniform(0, 1.5, 2)
        ball = f([interval(lo[0], hi[0]), interval(lo[1], hi[1])])
        pts = rng.uniform(lo, hi, size=(200, 2))
        with np.errstate(all="ignore"):
            vals = np.asarray(g(pts[:, 0], pts[:, 1]), dtype=float)
        vals = vals[np.isfinite(vals)]
        assert float(ball.lower()) <= vals.min() + 1e-12 and vals.max() - 1e-12 <= float(ball.upper())


def test_sinc_enclosure_through_zero_is_finite():
    f = compile_interval(Sinc(x), (x,))
    b = f([interval(-0.1, 0.1)])
    lo_true = float(np.sinc(0.1 / np.pi))  # sinc is smallest at the ends of [-0.1, 0.1]
    assert b.is_finite() and float(b.lower()) <= lo_true and float(b.upper()) >= 1.0
    assert float(b.upper()) - float(b.lower()) < 0.02


@pytest.fixture(scope="module")
def true_claims():
    return lc.true_claims(GAINS, CONST, 0.01)


@pytest.fixture(scope="module")
def mutant_claims():
    return lc.mutants(GAINS, CONST, 0.01)


def _n(claim):
    return 20_000 if len(claim.variables) < 16 else 2_000


def test_no_false_alarms_on_true_claims(true_claims):
    for c in true_claims:
        for r in V.verify(c, _n(c), 0, max_boxes=50_000):
            assert r.verdict != "fails", (c.id, r.method, r.detail)
            if r.method == "certificate":
                assert r.verdict == "holds", (c.id, r.detail)


def test_every_method_kills_every_mutant(mutant_claims):
    for m in mutant_claims:
        # verify() gives the certificate the other methods' counterexamples; on its own it must refute them too
        for r in V.verify(m, _n(m), 0, max_boxes=50_000) + [V.certificate(m, max_boxes=50_000)]:
            assert r.verdict == "fails" and r.counterexample, (m.id, r.method, r.detail)
            point = [r.counterexample[str(v)] for v in m.variables]
            assert V.is_counterexample(m, point)  # every reported counterexample re-checks exactly


def test_certificate_refutes_assumption4_alone():
    r = V.certificate(lc.claim_54_assumption4(), max_boxes=50_000)
    assert r.verdict == "fails" and r.counterexample["k1"] < r.counterexample["k2"] / 4


def test_sampling_counts_and_is_seeded(true_claims):
    c = true_claims[2]
    a, b = V.sampling(c, 10_000, 3), V.sampling(c, 10_000, 3)
    assert a.samples == 10_000 and a.worst_margin == b.worst_margin and a.histogram == b.histogram


def test_inverted_domain_is_rejected():
    c = lc.claim_67(GAINS)
    bad = V.Inequality(c.id, c.equations, c.statement, c.variables, c.margin, ((1.0, -1.0),) * 4)
    with pytest.raises(ValueError, match="inverted"):
        bad.check()


@pytest.mark.parametrize("data,needle", [
    ({"name": "x", "claims": ["ly.99"]}, "unknown claim id"),
    ({"name": "x", "samples": 0}, "samples must be positive"),
    ({"name": "x", "samples": -5}, "samples must be positive"),
    ({"name": "x", "claims": ["ly.67"], "domains": {"ly.67": {"e1": [1.0, -1.0]}}}, "inverted"),
    ({"name": "x", "colour": 1}, "unknown field colour"),
    ({"claims": []}, "missing field name"),
])
def test_bad_campaigns(data, needle):
    with pytest.raises(UsageError, match=needle):
        parse(data, "c.toml")


def test_cli_verify_bad_input_exit_2_nothing_overwritten(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("old")
    cases = {"unknown.toml": 'name = "x"\nclaims = ["nope"]\n', "malformed.toml": "name = [\n"}
    for fname, text in cases.items():
        f = tmp_path / fname
        f.write_text(text)
        p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "verify", str(f), "--out", str(out)],
                           capture_output=True, text=True)
        assert p.returncode == 2 and "Traceback" not in p.stderr and p.stderr.count("\n") == 1, p.stderr
    good = tmp_path / "good.toml"
    good.write_text('name = "g"\nclaims = ["ly.67"]\nmutants = false\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "verify", str(good), "--samples", "0",
                        "--out", str(out)], capture_output=True, text=True)
    assert p.returncode == 2 and "--samples must be positive" in p.stderr
    assert (out / "report.md").read_text() == "old"


def test_cli_verify_small_campaign_writes_results(tmp_path):
    import json

    f = tmp_path / "c.toml"
    f.write_text('name = "small"\nsamples = 5000\nclaims = ["t1.54", "ly.67"]\nmutants = false\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    res = json.loads((tmp_path / "o" / "results.json").read_text())["results"]
    keys = {"id", "equations", "method", "guarantee", "verdict", "expected", "samples", "violations",
            "worst_margin", "counterexample"}
    assert all(keys <= set(r) for r in res) and {r["guarantee"] for r in res} == {"statistical", "falsification",
                                                                                  "sound"}


# ---------------------------------------------------------------- homogeneity: proved, never trusted
FALSE_HOMOGENEOUS = V.Inequality(
    "mut.false-homogeneous", (), "x² + y² − ½ > 0 wherever x² + y² > 1/100, flagged homogeneous", (x, y),
    x**2 + y**2 - sp.Rational(1, 2), ((-1.0, 1.0),) * 2, premise=x**2 + y**2 - sp.Rational(1, 100),
    homogeneous=True, expected="fails")


def test_false_claim_flagged_homogeneous_is_refuted():
    r = V.certificate(FALSE_HOMOGENEOUS)
    assert r.verdict == "fails" and r.technique == "Arb B&B, box", r.detail
    assert "homogeneous flag is not used" in r.detail
    assert V.is_counterexample(FALSE_HOMOGENEOUS, [r.counterexample["x"], r.counterexample["y"]])
    assert all(m.verdict == "fails" for m in V.verify(FALSE_HOMOGENEOUS, 20_000, 0))


def test_mutant_trusting_the_flag_is_unsound(monkeypatch):
    """The engine before the proof trusted the flag: with `homogeneity` replaced by a yes, the false claim
    comes back `holds` from the sound certificate -- the test above fails against that mutant."""
    monkeypatch.setattr(V, "homogeneity", lambda c: V.Homogeneity(True, sp.Integer(2), sp.Integer(2)))
    assert V.certificate(FALSE_HOMOGENEOUS).verdict == "holds"


@pytest.mark.parametrize("expr,degree", [
    (x**2 - 3 * x * y, 2), (x**2 + y**3, None), (x**2 + y**2 - sp.Rational(1, 2), None), (sp.S(3), 0),
    (sp.sqrt(x**2 + y**2) - 5 * sp.Abs(y) / 4, 1), (sp.sqrt(x**2 + y**2) + 1, None), (x * y / (x**2 + y**2), 0),
    (sp.Abs(x) ** 3 + y**2 * sp.Abs(y), 3), ((x**4 + y**4) ** sp.Rational(1, 4), 1), (x**3 / (1 + y**2), None),
    (sp.sin(x) * y, None), (Sinc(x) * x**2, None), (sp.sqrt(sp.Abs(x * y)), 1), (x / sp.sqrt(x**2 + y**2), 0),
])
def test_homogeneous_degree_is_proved_or_refused(expr, degree):
    p, why = V.homogeneous_degree(expr, (x, y), ((-1.0, 1.0),) * 2)
    assert p == degree, (p, why)
    assert (why == "") == (degree is not None)


def test_premise_must_be_homogeneous_too():
    c = V.Inequality("c", (), "", (x, y), x**2 + y**2, ((-1.0, 1.0),) * 2, premise=x**2 - sp.Rational(1, 4),
                     homogeneous=True)
    h = V.homogeneity(c)
    assert not h.proved and "premise" in h.reason
    assert V.homogeneity(replace(c, premise=sp.Abs(x) - y / 2)).proved


def test_unflagged_homogeneous_claim_decides_the_origin_exactly():
    c = V.Inequality("c", (), "x² + y² > 0 on the box (the origin included)", (x, y), x**2 + y**2,
                     ((-1.0, 1.0),) * 2)
    r = V.certificate(c)
    assert r.verdict == "fails" and r.counterexample == {"x": 0.0, "y": 0.0} and r.technique == "exact at the origin"
    r = V.certificate(replace(c, premise=x**2 + y**2))  # the premise excludes the origin
    assert r.verdict == "holds" and r.technique == "Arb B&B, faces", r.detail
    r = V.certificate(replace(c, homogeneous=True))  # the flag excludes it; a quadratic form: exact
    assert r.verdict == "holds" and r.technique == "Sylvester, exact", r.detail


def test_face_reduction_on_a_box_away_from_0():
    box = ((0.5, 2.0), (-0.25, 2.0))
    c = V.Inequality("c", (), "", (x, y), 2 * x - y, box)  # homogeneous; fails at (0.5, 2) on a face
    r = V.certificate(c)
    assert r.verdict == "fails" and r.technique == "Arb B&B, faces", r.detail
    assert V.is_counterexample(c, [r.counterexample["x"], r.counterexample["y"]])
    r = V.certificate(replace(c, margin=4 * x - y))  # ≥ 2 − 2 > 0? no: 4·0.5 − 2 = 0 is a violation
    assert r.verdict != "holds"
    r = V.certificate(replace(c, margin=5 * x - y), exact=False)
    assert r.verdict == "holds" and r.technique == "Arb B&B, faces", r.detail
    r = V.certificate(replace(c, margin=5 * x - y))  # linear and positive on the box: decided by signs first
    assert r.verdict == "holds" and r.technique == "SymPy sign proof", r.detail


# ---------------------------------------------------------------- exact decision of quadratic forms; undecided says why
@pytest.mark.parametrize("delta,verdict", [(1e-3, "holds"), (-1e-3, "fails")])
def test_54_next_to_the_derived_boundary_is_decided_in_seconds(delta, verdict):
    claim = lc.claim_54(dict(GAINS, k1=GAINS["k2"] / 4 * (1 + delta)))
    t0 = time.perf_counter()
    r = V.certificate(claim)
    assert time.perf_counter() - t0 < 5
    assert r.verdict == verdict == claim.expected and r.technique == "Sylvester, exact", r.detail
    if verdict == "fails":
        assert V.is_counterexample(claim, [r.counterexample[str(v)] for v in claim.variables])


def test_quadratic_form_mutants_are_refuted_exactly():
    box = ((-1.0, 1.0),) * 2
    singular = V.Inequality("m", (), "", (x, y), x**2 - 2 * x * y + y**2, box, homogeneous=True)  # 0 on x = y
    indefinite = replace(singular, margin=x**2 - 3 * x * y + y**2)
    definite = replace(singular, margin=x**2 - x * y + y**2)
    for c, want in ((singular, "fails"), (indefinite, "fails"), (definite, "holds")):
        r = V.certificate(c)
        assert r.verdict == want and r.technique == "Sylvester, exact", (c.margin, r.detail)
        if want == "fails":
            assert V.is_counterexample(c, [r.counterexample["x"], r.counterexample["y"]])


def test_undecided_certificate_says_what_is_left_and_why():
    claim = lc.claim_54(dict(GAINS, k1=GAINS["k2"] / 4 * 1.001))
    r = V.certificate(claim, max_boxes=20_000, exact=False)
    assert r.verdict == "undecided" and r.technique == "Arb B&B, faces"
    assert "cap of 20000 boxes reached" in r.detail and "worst box" in r.detail
    assert 0 < r.extra["undecided_fraction"] < 1e-2 and r.extra["cap_reached"] and r.extra["worst_box"]


# ---------------------------------------------------------------- honest reporting
def test_falsification_worst_margin_is_over_the_premise(true_claims):
    """ly.67 used to report IPOPT's objective at a point outside the premise (−0.0323)."""
    c67 = next(c for c in true_claims if c.id == "ly.67")
    starts = V._worst_starts(c67, 8, 0)
    r = V.falsification(c67, starts, 0)
    assert r.verdict == "holds" and r.worst_margin is not None and r.worst_margin >= 0, r.worst_margin
    pt = next(s for s in starts)
    m, p = V.exact_margin(c67, pt)
    # no larger than the margin at a start that satisfies it (the report rounds up to 4 digits: an upper bound of
    # the worst margin found stays one)
    assert p > 0 and r.worst_margin <= V.round_up(float(m), 4)


def _result(expected, verdict):
    return V.MethodResult(V.Inequality("c", (), "", (x,), x, ((0.0, 1.0),), expected=expected), "sampling", verdict)


@pytest.mark.parametrize("runs,code", [
    ([(None, "holds")], 0), ([(None, "fails")], 1), ([(None, "undecided")], 3), ([("fails", "fails")], 0),
    ([("holds", "fails")], 1), ([("fails", "holds")], 1), ([(None, "undecided"), (None, "fails")], 1),
    ([("holds", "holds"), ("holds", "undecided")], 3),
])
def test_exit_codes(runs, code):
    from nnstab_sym.verification.campaign import CampaignResult

    cr = CampaignResult(parse({"name": "x", "claims": []}, "c.toml"), [_result(*r) for r in runs], [], None)
    s = cr.summary()
    assert cr.exit_code == code and s["exit_code"] == code
    assert s["false_alarms"] == sum(e == "holds" and v == "fails" for e, v in runs)


def test_gains_that_break_54_are_a_right_fails_not_a_false_alarm():
    from nnstab_sym.verification import campaign

    c = parse({"name": "x", "samples": 5000, "claims": ["t1.54"], "mutants": False, "gains": {"k1": 1.0}}, "c.toml")
    cr = campaign.run(c)
    assert {r.verdict for r in cr.results} == {"fails"} and cr.exit_code == 0
    assert cr.summary()["false_alarms"] == 0 and cr.results[0].claim.expected == "fails"


def test_python_claims_in_the_campaign_report():
    from nnstab_sym.verification import campaign

    true = V.Inequality("mine.true", ("—",), "x² + y² + 1 > 0", (x, y), x**2 + y**2 + 1, ((-1.0, 1.0),) * 2,
                        expected="holds")
    false = V.Inequality("mine.false", ("—",), "x − y > 0", (x, y), x - y, ((-1.0, 1.0),) * 2, expected="fails")
    c = parse({"name": "x", "samples": 5000, "claims": [], "mutants": False}, "c.toml")
    cr = campaign.run(c, extra_claims=(true, false))
    verdicts = [(r.claim.id, r.verdict) for r in cr.results]
    assert verdicts == [("mine.true", "holds")] * 3 + [("mine.false", "fails")] * 3
    assert cr.exit_code == 0
    md = campaign.markdown(cr)
    assert "| `mine.true` | — | certificate (SymPy sign proof) | sound | **holds** | holds |" in md
    assert "| `mine.false` | — | certificate (a given counterexample, checked with Arb) | sound | **fails** | fails |" \
        in md  # the other methods' counterexample, checked first
    assert V.certificate(false).technique == "exact at the origin"  # on its own
    assert "**`mine.false`** — x − y > 0" in md
    assert campaign.run(c, extra_claims=(replace(false, expected=None),)).exit_code == 1
    with pytest.raises(UsageError, match="taken"):
        campaign.run(c, extra_claims=(true, true))


def test_cli_prints_fails_expected_and_exits_0(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('name = "a4"\nsamples = 5000\nclaims = ["t1.54-A4"]\nmutants = false\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("t1.54-A4")]
    assert len(lines) == 3 and all(ln.endswith("fails (expected)") for ln in lines), p.stdout


def test_the_written_out_54_conditions_are_the_derived_ones():
    from nnstab_sym.model import lyapunov as ly

    assert tuple(ly.negative_definite_conditions()) == lc.DERIVED_54
    assert lc.claim_54(GAINS).expected == "holds" and lc.claim_54(dict(GAINS, k3=0.25)).expected == "fails"
    assert lc.claim_67(dict(GAINS, k1=1.0)).expected is None  # Theorem 1 predicts nothing there


def test_cli_exits_3_when_a_certificate_is_undecided(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('name = "cap"\nsamples = 5000\ncertificate_max_boxes = 10\nclaims = ["t1.55-57"]\nmutants = false\n')
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "verify", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "undecided   (expected holds)" in p.stdout
    assert "cap of 10 boxes reached" in (tmp_path / "o" / "report.md").read_text()


def test_tolerance_and_negative_degree_refuse_the_faces():
    """margin ≥ −tol does not survive scaling when p < 0: x·y/(x²+y²)² (degree −2) is unbounded below
    near 0, however small it is on the faces."""
    c = V.Inequality("c", (), "", (x, y), x * y / (x**2 + y**2) ** 2, ((-1.0, 1.0),) * 2, strict=False, tol=1e-3,
                     homogeneous=True)
    h = V.homogeneity(c)
    assert not h.proved and "negative degree" in h.reason
    assert V.homogeneity(replace(c, tol=0.0)).proved  # with tol = 0 the sign alone matters: the faces are valid
