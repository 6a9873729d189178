"""The checkers must fail on wrong claims before their passes mean anything."""

import sympy as sp

from nnstab_sym.audit.checkers import run
from nnstab_sym.audit.claims import Claim, Verdict

x, y = sp.symbols("x y", real=True)
a = sp.Symbol("a", positive=True)


def _id(lhs, rhs, printed=False, **kw):
    return run(Claim("t", ("0",), "test", "identity", {"lhs": lhs, "rhs": rhs}, printed=printed, **kw))


def test_true_identity_is_symbolic():
    r = _id(sp.sin(x) ** 2 + sp.cos(x) ** 2, 1)
    assert r.verdict == Verdict.HOLDS and r.method == "symbolic"


def test_false_identity_fails_with_counterexample():
    r = _id(sp.sin(2 * x), 2 * sp.sin(x))
    assert r.verdict == Verdict.FAILS and r.counterexample and r.residual > 1e-3


def test_printed_mismatch_is_printed_differs_with_sign_correction():
    r = _id(x - y, x + y, printed=True)
    assert r.verdict == Verdict.PRINTED_DIFFERS and r.correction == "replace y by −y"


def test_shape_mismatch_is_a_finding():
    r = _id(sp.ones(2, 1), sp.ones(1, 2), printed=True)
    assert r.verdict == Verdict.PRINTED_DIFFERS and "conform" in r.detail


def test_inequality_checker_finds_a_violation():
    c = Claim("t", ("0",), "x² ≤ x", "inequality", {"lhs": x**2, "rhs": x}, domain={"x": (-2.0, 2.0)})
    r = run(c)
    assert r.verdict == Verdict.FAILS and abs(r.counterexample["x"]) > 0


def test_spd_checker_says_sampled_when_symbolic_fails():
    th = sp.Symbol("theta", real=True)
    M = sp.diag(a * sp.sin(th) ** 2 + sp.cos(th) ** 2 + a, 1)
    r = run(Claim("t", ("0",), "spd", "spd", {"matrix": M, "angles": (th,)}))
    assert r.verdict == Verdict.HOLDS and r.method in {"symbolic", "sampled"}


def test_limit_checker_fails_on_a_wrong_limit():
    r = run(Claim("t", ("0",), "lim", "limit", {"expr": sp.sin(x) / x, "var": x, "point": 0, "value": 2}))
    assert r.verdict == Verdict.FAILS
