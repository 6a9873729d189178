"""The verification engine: interval soundness, mutants killed by every method, no false alarms, bad input."""

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model.functions import Sinc
from nnstab_sym.verification import lyapunov_claims as lc
from nnstab_sym.verification import methods as V
from nnstab_sym.verification.campaign import parse
from nnstab_sym.verification.intervals import compile_interval, interval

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
        for r in V.verify(m, _n(m), 0, max_boxes=50_000):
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
    with pytest.raises(ValueError, match="empty or inverted"):
        bad.check()


@pytest.mark.parametrize("data,needle", [
    ({"name": "x", "claims": ["ly.99"]}, "unknown claim id"),
    ({"name": "x", "samples": 0}, "samples must be positive"),
    ({"name": "x", "samples": -5}, "samples must be positive"),
    ({"name": "x", "claims": ["ly.67"], "domains": {"ly.67": {"e1": [1.0, -1.0]}}}, "empty or inverted"),
    ({"name": "x", "claims": ["ly.67"], "domains": {"ly.67": {"e1": [0.5, 0.5]}}}, "empty or inverted"),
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
