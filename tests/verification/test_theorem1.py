"""Theorem 1 in numbers (issue #13): committed reports fresh, the numbers move with the plant, the sound
pieces cover what sampling sees, the claim (55)–(57) is decided by the certificate and its mutant refused."""

from __future__ import annotations

import json
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.cli import THEOREM_SCENARIOS, main
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design
from nnstab_sym.verification import theorem1 as T
from nnstab_sym.verification import theorem1_report as R
from nnstab_sym.verification.methods import certificate

COMMITTED = verify_dir() / "theorem1"


def _load(name: str):
    return design.load(verify_dir() / "designs" / f"{name}.toml")


@cache
def _result(name: str) -> T.Theorem1Result:
    return T.theorem1(_load(name))


def _on(name: str) -> pytest.MarkDecorator:
    """The tests that read one design's Theorem 1 result run on one worker (``--dist loadgroup``), so the result is
    computed once per design, not once per worker."""
    return pytest.mark.xdist_group(f"theorem1-{name}")


#: every committed design, each in its own worker group
DESIGNS = [pytest.param(n, marks=_on(n)) for n in THEOREM_SCENARIOS]


@pytest.mark.parametrize("name", DESIGNS)
def test_committed_theorem1_report_is_fresh(name):
    files = R.files(_result(name))
    assert set(files) == set(R.FILES)
    for fname, data in files.items():
        committed = COMMITTED / name / fname
        want = data.encode() if isinstance(data, str) else data
        assert committed.is_file(), f"{committed} missing: run `nnstab theorem {name}`"
        assert committed.read_bytes() == want, f"{committed} is stale: run `nnstab theorem {name}`"


def test_no_unexpected_files_in_committed_theorem1():
    present = {p.relative_to(COMMITTED).as_posix() for p in COMMITTED.rglob("*")
               if p.is_file() and p.relative_to(COMMITTED).parts[0] != "kinematic-bound"}  # its own test file
    assert present == {f"{n}/{f}" for n in THEOREM_SCENARIOS for f in R.FILES}


@pytest.mark.parametrize("name", DESIGNS)
def test_every_constant_has_a_method_and_a_label_and_the_claim_holds(name):
    r = _result(name)
    for c in (*r.constants.values(), *r.bounds.values()):
        assert c.method and c.equations and c.guarantee in T.WEAKEST, c
    # ε_N is the smallest ε̄ the certificate proved (sound), above the sampled + IPOPT lower bound; a bound is no
    # stronger than its weakest input, and the claim at the constants is proved
    eps = r.constants["ε_N"]
    assert eps.guarantee == "sound" and eps.value >= r.eps.lower.value
    assert [c.verdict for _, c in r.eps.attempts][:-1] == ["holds"] * (len(r.eps.attempts) - 1)
    assert eps.value == min(b for b, c in r.eps.attempts if c.verdict == "holds")
    assert r.bounds["b_c"].guarantee == T.weakest(eps.guarantee, r.constants["C1"].guarantee, "exact") == T.IN_P
    assert r.claim.method == "certificate" and r.claim.guarantee == "sound" and r.claim.verdict == "holds"
    # the bound is vacuous on the set: said so, with its dominating term
    assert any("vacuous" in f and "dominating term" in f for f in r.findings)
    data = json.loads((COMMITTED / name / "results.json").read_text())
    assert data["constants"]["C0"]["guarantee"] == T.IN_P  # sound only under the stated assumption: in P


@pytest.mark.parametrize("name", DESIGNS)
def test_the_run_stays_inside_U_x_and_a_shrunk_set_does_not_hold_it(name):
    r = _result(name)

    def contains(box, env):
        return all(lo <= a and b <= hi for (lo, hi), (a, b) in zip(box, env, strict=True))

    assert contains(r.cset.U_x, r.envelope)
    names = list(r.cset.primitives)
    assert contains([r.cset.primitives[n] for n in names], [r.run["primitives"][n] for n in names])
    shrunk = [(lo / 20, hi / 20) for lo, hi in r.cset.U_x]  # mutant: the set without its margin
    assert not contains(shrunk, r.envelope)


def test_lemma1_constants_cover_samples_of_the_set():
    """c1, c2 (Arb, sound) are ≥ what seeded samples of P give; a mutant c1 at a quarter of the value is not."""
    sc = _load("paper-smooth")
    p = T.design_values(sc)
    spec = T.SetSpec()
    cs = T.compact_set(sc, p, spec)
    xm = T.input_map(p)
    names = [s for s in T.P_SYMS if s != T.s_d]
    f0 = sp.lambdify(names, list(xm.xreplace({T.e4: 0, T.e5: 0})), modules=[T.NUMPY_FUNCS, "numpy"])
    fL = sp.lambdify(names, list(xm.jacobian([T.e4, T.e5])), modules=[T.NUMPY_FUNCS, "numpy"])
    rng = np.random.default_rng(3)
    X = T.sample_box(rng, [cs.primitives[str(s)] for s in names], 20_000)
    n = len(X)
    x0 = np.column_stack([np.broadcast_to(c, (n,)) for c in f0(*X.T)])
    L = np.column_stack([np.broadcast_to(c, (n,)) for c in fL(*X.T)])
    c1_sampled = float(np.sqrt(1 + (x0**2).sum(axis=1)).max())
    c2_sampled = float(np.sqrt((L**2).sum(axis=1)).max())
    assert c1_sampled <= cs.c1.value and c2_sampled <= cs.c2.value
    assert not c1_sampled <= cs.c1.value / 4  # mutant: a c1 too small by 4 (the enclosure is ≈ 2× loose)


def test_a_worse_fit_makes_epsilon_N_and_the_bounds_grow():
    """Perturb the plant (heavier, centre of mass ahead of the axle: a bilinear V̄_m(ω)ν_c term, larger f):
    the fit's residual, ε_N, C0 and the bounds grow — the numbers are computed, not constants."""
    spec = T.SetSpec(eps_samples=20_000, cert_boxes=20)
    base = _load("paper-smooth")
    hard = replace(base, params={**base.params, "m": 30.0, "I": 15.0, "d": 0.3})
    _, _, fit0, eps0, c0, b0 = T.constants(base, spec)
    _, _, fit1, eps1, c1, b1 = T.constants(hard, spec)
    assert fit1.rms > fit0.rms
    assert eps1.lower.value > eps0.lower.value
    assert c1["C0"].value > c0["C0"].value
    for k in ("b_c", "b_z", "b13"):
        assert b1[k].value > b0[k].value, k


@_on("paper-smooth")
def test_scaled_claim_55_57_holds_and_its_mutant_fails():
    r = _result("paper-smooth")
    k = r.constants
    consts = {"K4min": k["K4min"].value, "C0": k["C0"].value, "C1": k["C1"].value, "kappa": k["κ"].value,
              "Z_M": k["Z_M"].value}
    claim = T.claim_55_57_scaled(consts, 0.01)
    assert certificate(claim).verdict == "holds"
    # mutant: ‖Z̃‖_F > b_z/2 alone is claimed to make the brace positive (u_z = ‖Z̃‖_F/b_z)
    mutant = replace(claim, premise=T.u_z - sp.Rational(1, 2), expected="fails")
    bad = certificate(mutant)
    assert bad.verdict == "fails" and bad.counterexample is not None


@_on("paper-smooth")
def test_design_direction_follows_56():
    r = _result("paper-smooth")
    d = r.design
    k = r.constants
    assert d["kappa_star"] == pytest.approx(k["C1"].value / k["Z_M"].value, rel=1e-5)
    want = (k["Z_M"].value * k["C1"].value + k["C0"].value) / r.spec.target_bc
    assert d["K4min_at_kappa_star"] == pytest.approx(want, rel=1e-5)
    assert d["K4min_at_kappa_star"] <= d["K4min_at_design_kappa"]


@pytest.mark.parametrize("argv", [["theorem", "no-such-scenario"], ["theorem", "paper-smooth", "--target", "-1"],
                                  ["theorem", "paper-exponential"]])
def test_theorem_bad_input_is_one_line(argv, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nnstab: error: ")


@_on("paper-smooth")
def test_epsilon_certificate_refutes_a_bound_below_the_error():
    """Mutant: ε̄ at a tenth of the sampled lower bound is refuted by the same certificate (a counterexample)."""
    r = _result("paper-smooth")
    f, _ = T.true_f(r.values)
    err2 = sum(v**2 for v in f - T.nn_symbolic(r.fit))
    bound = sp.Rational(float(f"{r.eps.lower.value / 10:.3g}"))
    claim = T.Inequality("mut.eps", ("12",), "‖f − NN‖ < ε̄/10", T.X_SYMS, bound**2 - err2, tuple(r.cset.U_x),
                         expected="fails")
    res = certificate(claim, max_boxes=2000)
    assert res.verdict == "fails" and res.counterexample is not None


@pytest.mark.parametrize("name", DESIGNS)
def test_the_vacuity_is_structural(name):
    """Any weights within ‖f‖/2 (or ‖f‖/10) of f on U_x give, through Lemma 3's C1 = c1·Z_M/2, a b_c far above E_c:
    no better fit makes the bound non-vacuous on this set."""
    r = _result(name)
    k = r.constants
    args = (r.cset.c1_sampled, r.scenario.n_hidden, k["κ"].value, k["K4min"].value)
    _, floor10 = T.structural_floor(r.eps.f_max, r.eps.f_max / 10, *args)
    _, floor2 = T.structural_floor(r.eps.f_max, r.eps.f_max / 2, *args)
    assert floor10 > floor2 > 1e6 * r.spec.ec_max
    assert any(f.startswith("what is structural") and "not by structure" in f for f in r.findings)


# ---------------------------------------------------------------- issue #27: labels, ultimate bounds, beside
@pytest.mark.parametrize("name", DESIGNS)
def test_ultimate_bounds_are_the_level_sets_of_V1_not_b_c(name):
    """b_c, b_z are radii of the region where V̇ < 0 may fail; the ultimate bound of ‖e_c‖ is V1's level set through
    it, ≥ √(λmax/λmin(M̄))·b_c (Arb encloses numpy's eigenvalues of M̄). Mutant: the old reading (b_c itself as the
    ultimate bound) is below the floor."""
    r = _result(name)
    b = r.bounds
    lo, hi = T.inertia_eigenvalues(r.values)
    ev = np.linalg.eigvalsh(np.array(T.paper_model().Mbar.xreplace(
        {s: r.values[str(s)] for s in T.paper_model().Mbar.free_symbols}), dtype=float))
    assert lo <= ev.min() and ev.max() <= hi and hi / lo < 1.0001 * ev.max() / ev.min()
    floor, ult = b["√(λmax/λmin)·b_c"].value, b["‖e_c‖ ultimate"].value
    assert ult >= floor >= np.sqrt(hi / lo) * b["b_c"].value * (1 - 1e-12) and not b["b_c"].value >= floor
    assert all(b[k].guarantee == T.IN_P for k in R.ULTIMATE) and "may fail" in b["b_c"].method
    assert "‖e_c‖ vs its ultimate bound" in r.run["rows"]


@pytest.mark.parametrize("name", DESIGNS)
def test_beside_the_paper_separate_norms_and_scaled_inputs_shrink_b_c(name):
    """Separate W, V norms cut C1 (c1(W_M + V_M)/4 < c1·Z_M/2), the scaled inputs cut c1: b_c is smaller for each;
    recomputing the paper's row gives the report's b_c. Mutant: separate norms computed with Z_M for both give the
    paper's C1, not a smaller one."""
    r = _result(name)
    paper, sep, scaled, both = r.alternatives
    assert paper.b_c == pytest.approx(r.bounds["b_c"].value, rel=1e-12)
    assert sep.b_c < paper.b_c and scaled.b_c < paper.b_c / 100 and both.b_c < scaled.b_c
    assert scaled.c1 < paper.c1 and scaled.eps_guarantee == "sound"
    mutant = T.separate_norm_constants(paper.eps_N, r.constants["d_M"].value, paper.Z_M, paper.Z_M, paper.c1,
                                       paper.c2, r.scenario.n_hidden)
    assert mutant["C1"] == pytest.approx(r.constants["C1"].value) and not sep.C1 >= mutant["C1"]


@_on("paper-smooth-switch")
def test_switch_jumps_at_the_paper_switch_and_not_with_the_smooth_one():
    """ν_c of the committed paper-smooth run jumps at the switches of (23c) (per logged step, several times what it
    moves elsewhere); with the smooth switch there is no switch, and its steepest step (the blend over w = 0.025 m
    is steep, not a jump) stays below the paper's jump."""
    j = _result("paper-smooth").run["jumps"]
    assert j["switches"] > 0 and j["max_jump_nuc_at_switch"] > 5 * j["max_jump_nuc_elsewhere"]
    r = _result("paper-smooth-switch")
    k = r.run["jumps"]
    assert k["switches"] == 0 and k["max_jump_nuc_elsewhere"] < j["max_jump_nuc_at_switch"]
    assert k["max_jump_nuc_at_switch"] is None


def test_smooth_switch_widens_the_g_dot_box():
    """With the smooth switch |ġ| ≤ 1 + (3/2)·sup‖ė_p‖/w (not 1): the box of ġ grows as w shrinks."""
    sc = _load("paper-smooth-switch")
    p = T.design_values(sc)
    box, _ = T.primitive_box(sc, p, T.SetSpec())
    wide, _ = T.primitive_box(sc, p | {"switch_width": p["switch_width"] / 2}, T.SetSpec())
    assert box["c_g"][1] > 1 and wide["c_g"][1] > 1.9 * box["c_g"][1] - 1


@_on("paper-smooth")
def test_ipopt_larger_error_only_when_confirmed():
    """'IPOPT found a larger error' only for one beyond the 4-digit rounding; a 1e-15 margin is not one (issue #27
    item 5)."""
    r = _result("paper-smooth")
    sampled = T.round_down(r.eps.sampled, 4)
    tiny = replace(r, eps=replace(r.eps, search=replace(r.eps.search, value=sampled + 1e-15)))
    assert "no error larger" in R._larger(replace(r, eps=replace(r.eps, search=replace(r.eps.search,
                                                                                        value=sampled))))
    assert "no error larger" in R._larger(tiny)  # mutant: comparing the unrounded values says "confirmed" here
    big = replace(r, eps=replace(r.eps, search=replace(r.eps.search, value=sampled * 1.01)))
    assert "confirmed" in R._larger(big)
