"""What the certificate decides beyond the branch and bound (issue 23, item 3): the sum-of-squares certificate,
checked in exact rational arithmetic, on (54) over ranged gains at 10⁻³ from its boundary and on (56) in both its
forms; `homogeneous` naming the variables it holds in."""

from __future__ import annotations

import pytest
import sympy as sp
from flint import fmpq

from nnstab_sym.errors import UsageError
from nnstab_sym.verification import claim_language as L
from nnstab_sym.verification import methods as V
from nnstab_sym.verification import sos

VALUES = {"k1": 10.0, "k2": 5.0, "k3": 4.0, "K4min": 25.0, "C0": 2.0, "C1": 1.0, "kappa": 0.1, "Z_M": 10.0}
E = {"e1": [-1, 1], "e3": [-1, 1], "e4": [-1, 1], "e5": [-1, 1]}


def claim(**table) -> V.Inequality:
    return L.build(dict({"id": "c"}, **table), VALUES, "c.toml")


def test_homogeneous_names_the_variables_it_holds_in():
    c = claim(margin="-terms_54", homogeneous=["e1", "e3", "e4", "e5"], variables=E,
              parameters={"k1": [0.1, 10], "k2": [0.1, 10], "k3": 4})
    assert c.homogeneous == ("e1", "e3", "e4", "e5")
    gains = [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]  # (e1, e3, e4, e5, k1, k2): e = 0 is not stated, e ≠ 0 is
    assert c.excludes(gains) and not c.excludes([0.0, 0.5, 0.0, 0.0, 1.0, 2.0])
    every = claim(margin="x**2 + y**2", homogeneous=["x", "y"], variables={"x": [-1, 1], "y": [-1, 1]})
    assert every.homogeneous is True  # naming them all is `true`
    with pytest.raises(UsageError, match=r"c.toml: claim c: homogeneous names 'k3', which is not a scalar variable"):
        claim(margin="-terms_54", homogeneous=["e1", "k3"], variables=E)


def test_54_over_ranged_gains_near_its_boundary_is_proved_by_an_exact_sos():
    c = claim(margin="-terms_54", premise="k1 >= k2/4 + 0.001", homogeneous=["e1", "e3", "e4", "e5"], variables=E,
              parameters={"k1": [0.1, 10], "k2": [0.1, 10], "k3": 4})
    r = V.certificate(c)
    assert (r.verdict, r.technique) == ("holds", "SOS, exact check"), r.detail
    # the same claim with e = 0 stated (no homogeneous list): the margin is 0 there, a sound `fails`
    bad = V.certificate(claim(margin="-terms_54", premise="k1 >= k2/4 + 0.001", variables=E,
                              parameters={"k1": [0.1, 10], "k2": [0.1, 10], "k3": 4}))
    assert bad.verdict == "fails"


@pytest.mark.parametrize("margin, premise", [("brace_55", "r_c > b_c"), ("brace_55 >= 0", "r_c >= b_c")])
def test_56_is_decided_in_both_forms(margin, premise):
    c = claim(margin=margin, premise=premise, variables={"r_c": [0, "10*b_c"], "z": [0, "3*b_z"]})
    r = V.certificate(c)
    assert (r.verdict, r.technique) == ("holds", "SOS, exact check"), r.detail
    assert V.certificate(c, max_boxes=8000, sos=False).verdict == "undecided"  # B&B alone: 0 at (b_c, C3)


def test_the_exact_psd_check():
    q = fmpq
    assert sos.psd_exact([[q(1), q(-1)], [q(-1), q(1)]])  # singular, semidefinite
    assert not sos.psd_exact([[q(1), q(-1)], [q(-1), q(1) - q(1, 10**30)]])
    assert not sos.psd_exact([[q(0), q(1)], [q(1), q(5)]])
    assert sos.psd_exact([[q(2), q(1), q(0)], [q(1), q(2), q(1)], [q(0), q(1), q(2)]])


def test_a_false_polynomial_claim_gets_no_sos():
    """(x − y/3 − 1/7)² − 10⁻¹² ≥ 0 is false on a line; the SDP is solved within Clarabel's tolerances, but no
    rounding passes the exact check, so the certificate proves nothing."""
    x, y = sp.symbols("x y", real=True)
    e = sp.expand((x - y / 3 - sp.Rational(1, 7)) ** 2)
    box = [(-1.0, 1.0)] * 2
    assert sos.certify(e, (x, y), box, None, False, 0.0) is not None  # the true one is proved
    assert sos.certify(e - sp.Rational(1, 10**12), (x, y), box, None, False, 0.0) is None


def test_the_premise_contraction_keeps_every_point_where_the_premise_holds():
    """HC4-style contraction: every sampled point of the box with premise ≥ 0 stays in the contracted box, and a box
    without such points is cut away (None)."""
    import numpy as np

    from nnstab_sym.verification.contraction import compile_contractor

    x, y = sp.symbols("x y", real=True)
    rng = np.random.default_rng(0)
    premises = [x - sp.Rational(12, 25), sp.Min(x**2 + y**2 - 1, y - x), sp.sqrt(x**2 + y**2) - 1, x * y - 2,
                x**3 - y, (x - y) ** 2 - sp.Rational(1, 3), sp.sin(x) + y]
    for g in premises:
        c = compile_contractor(g, (x, y))
        f = sp.lambdify((x, y), g)
        for _ in range(40):
            lo = rng.uniform(-3, 3, 2)
            box = [(float(a), float(a + w)) for a, w in zip(lo, rng.uniform(0, 3, 2), strict=True)]
            cut = c(box)
            pts = rng.uniform([b[0] for b in box], [b[1] for b in box], (200, 2))
            inside = [p for p in pts if f(*p) >= 0]
            if cut is None:
                assert not inside, (g, box)
                continue
            for p in inside:
                assert all(a <= v <= b for v, (a, b) in zip(p, cut, strict=True)), (g, box, cut, p)
    assert compile_contractor(x - 5, (x, y))([(-1.0, 1.0), (-1.0, 1.0)]) is None


def test_the_contraction_saves_boxes(monkeypatch):
    """x² + y² − 9/10 > 0 where x² + y² > 1: with the contraction the branch and bound needs fewer boxes (the
    contractor replaced by the identity is the engine before it)."""
    from nnstab_sym.verification import contraction

    x, y = sp.symbols("x y", real=True)
    c = V.Inequality("c", (), "", (x, y), x**2 + y**2 - sp.Rational(9, 10), ((-2.0, 2.0), (-2.0, 2.0)),
                     premise=x**2 + y**2 - 1)
    with_cut = V.certificate(c, sos=False)
    monkeypatch.setattr(contraction, "compile_contractor", lambda g, vs: (lambda box: list(box)))
    without = V.certificate(c, sos=False)
    assert with_cut.verdict == without.verdict == "holds"
    assert with_cut.samples < without.samples, (with_cut.samples, without.samples)


def test_a_homogeneous_variable_fixed_away_from_0_excludes_nothing():
    """y ∈ [1, 1] named in `homogeneous`: no point is excluded, so x² > 0 (false at x = 0) gets no SOS (a proof of
    margin ≥ t·x² would not be one); with y ∈ [0, 0] every point is excluded."""
    x, y = sp.symbols("x y", real=True)
    assert sos.certify(x**2 + 0 * y, (x, y), [(-1.0, 1.0), (1.0, 1.0)], None, True, 0.0, (x, y)) is None
    assert sos.certify(x**2 + 0 * y, (x, y), [(-1.0, 1.0), (0.0, 0.0)], None, True, 0.0, (x, y)) is not None
