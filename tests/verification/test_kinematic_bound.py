"""The certified invariant set of the kinematic loop (59) under ‖e_c‖ ≤ ē (issue #27 item 3a), re-checked
independently: trajectories from its boundary stay inside, the committed level re-proves, a law with a wrong sign
does not, and the committed numbers are consistent with the run they are read from."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.paths import project_root, verify_dir
from nnstab_sym.verification import kinematic_bound as kb
from nnstab_sym.verification import kinematic_bound_report as kbr

COMMITTED = verify_dir() / "theorem1" / "kinematic-bound"
K1, K2, K3, K5 = 10.0, 5.0, 4.0, 1.0  # the paper's gains (§4), those of paper-smooth


@pytest.fixture(scope="module")
def committed() -> dict:
    return json.loads((COMMITTED / "results.json").read_text(encoding="utf-8"))


def _row(data: dict, ebar: float) -> dict:
    return next(r for r in data["rows"] if r["ebar"] == ebar)


# --- an independent float model: (59) as printed, v_r on its orbit, W as in the module's docstring ---------------
def _vr(t):
    return (np.sin(t) + K5 * np.cos(t)) / (1 + K5**2), (np.cos(t) - K5 * np.sin(t)) / (1 + K5**2)


def _sinc(x):
    return np.sinc(x / np.pi)


def _rhs59(e, ec, t, k2=K2):
    e1, e2, e3 = e
    e4, e5 = ec
    vr, _ = _vr(t)
    s = _sinc(e3)
    return np.array([-K1 * e1 + k2 * vr * s * e2**2 + K3 * e2 * e3 + e4 - e2 * e5,
                     -k2 * vr * s * e1 * e2 - K3 * e1 * e3 + vr * np.sin(e3) + e1 * e5,
                     -k2 * vr * s * e2 - K3 * e3 + e5])


def _W(e, t, alpha):
    vr, vrd = _vr(t)
    e1, e2, e3 = e
    return 0.5 * (K2 * e1**2 + K2 * e2**2 + e3**2) + alpha * vr * e2 * e3 - alpha * K2 / 2 * vr * vrd * e2**2


def _grad_W(e, t, alpha):
    vr, vrd = _vr(t)
    e1, e2, e3 = e
    return np.array([K2 * e1, K2 * e2 + alpha * vr * e3 - alpha * K2 * vr * vrd * e2, e3 + alpha * vr * e2])


def _from_boundary(ebar, alpha, c, n=48, periods=2, steps=300, seed=0):
    """Max of W(e(t), t)/c and of |e_i| over runs of (59) from n seeded points of {W(·, t0) = c} under greedy-Ẇ,
    random bang-bang and e5 = ē·sign v_r disturbances (RK4, e_c held over a step)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(3, n))
    t0 = rng.uniform(0, 2 * np.pi, n)
    e = u * np.sqrt(c / _W(u, t0, alpha))
    e = np.concatenate([e, e, e], axis=1)
    t = np.concatenate([t0, t0, t0])
    kind = np.repeat([0, 1, 2], n)
    dt = 2 * np.pi / steps
    worst_w, peak = 0.0, np.zeros(3)
    for _ in range(periods * steps):
        g = _grad_W(e, t, alpha)
        b = np.array([g[0], -e[1] * g[0] + e[0] * g[1] + g[2]])  # Bᵀ∇W of (59)
        greedy = b / np.maximum(np.linalg.norm(b, axis=0), 1e-300)
        ang = rng.uniform(0, 2 * np.pi, e.shape[1])
        rand = np.array([np.cos(ang), np.sin(ang)])
        sign = np.array([np.zeros_like(t), np.where(_vr(t)[0] >= 0, 1.0, -1.0)])
        ec = ebar * np.where(kind == 0, greedy, np.where(kind == 1, rand, sign))
        k_1 = _rhs59(e, ec, t)
        k_2 = _rhs59(e + dt / 2 * k_1, ec, t + dt / 2)
        k_3 = _rhs59(e + dt / 2 * k_2, ec, t + dt / 2)
        k_4 = _rhs59(e + dt * k_3, ec, t + dt)
        e = e + dt / 6 * (k_1 + 2 * k_2 + 2 * k_3 + k_4)
        t = t + dt
        worst_w = max(worst_w, float(np.max(_W(e, t, alpha) / c)))
        peak = np.maximum(peak, np.abs(e).max(axis=1))
    return worst_w, peak


@pytest.mark.parametrize("which", ["first", "last"])
def test_trajectories_from_the_certified_boundary_stay_inside(committed, which):
    """From the surface {W = c} of a committed certificate, no disturbance of the three kinds lifts W above c or
    any |e_i| above its certified bound; at c/8 (not certified) the greedy disturbance does lift W out, so the
    check has teeth."""
    row = committed["rows"][0 if which == "first" else -1]
    assert row["verdict"] == "holds"
    alpha = float(sp.Rational(row["alpha"]))
    ebar = row["ebar"]
    c = float(sp.Rational(row["c_over_ebar2"])) * ebar**2
    worst_w, peak = _from_boundary(ebar, alpha, c)
    assert worst_w <= 1 + 1e-6, worst_w
    for i, name in enumerate(("e1", "e2", "e3")):
        assert peak[i] <= row["certified"][name], (name, peak[i])
    escaped, _ = _from_boundary(ebar, alpha, c / 8, n=8, periods=1)
    assert escaped > 1.01, escaped


def test_the_committed_level_re_proves_and_the_radii_hold_samples(committed):
    """The branch and bound at the first row's (α, c) holds again within its box count; seeded points of
    {W ≤ c} respect the certified component bounds."""
    row = committed["rows"][0]
    g = kb.Gains(*(sp.Rational(committed["gains"][k]) for k in ("k1", "k2", "k3", "k5")))
    alpha = sp.Rational(row["alpha"])
    c = float(sp.Rational(row["c_over_ebar2"])) * row["ebar"] ** 2
    r = kb.radii(g, alpha, c)
    chk = kb.check_level(kb._compiled(g, alpha), r[:3], c, row["ebar"], max_boxes=row["boxes"])
    assert chk.verdict == "holds" and chk.boxes == row["boxes"]
    rng = np.random.default_rng(3)
    u = rng.normal(size=(3, 20000))
    t = rng.uniform(0, 2 * np.pi, 20000)
    e = u * np.sqrt(c / _W(u, t, float(alpha))) * rng.uniform(0, 1, 20000) ** (1 / 3)
    for i, name in enumerate(("e1", "e2", "e3")):
        assert np.abs(e[i]).max() <= row["certified"][name]
    assert np.linalg.norm(e, axis=0).max() <= row["certified"]["e_p"]


def test_a_wrong_sign_in_the_law_makes_the_certificate_fail(committed):
    """k2 → −k2 in (21)'s ω (the mutant): at the first row's level and box budget the branch and bound does not
    prove invariance (the excitation now pumps e2 instead of damping it)."""
    row = committed["rows"][0]
    g = kb.Gains(*(sp.Rational(committed["gains"][k]) for k in ("k1", "k2", "k3", "k5")))
    alpha = sp.Rational(row["alpha"])
    c = float(sp.Rational(row["c_over_ebar2"])) * row["ebar"] ** 2
    r = kb.radii(g, alpha, c)
    chk = kb.check_level(kb._compiled(g, alpha, -1), r[:3], c, row["ebar"], max_boxes=row["boxes"])
    assert chk.verdict == "undecided"


def test_committed_numbers_are_consistent(committed):
    """ē runs to the committed run's ‖e_c‖; every row holds; certified ≥ simulated (a bound below a simulated
    value would be false) and the ‖e_p‖ ratio meets the issue's 10×."""
    run = json.loads((verify_dir() / "theorem1" / "paper-smooth" / "results.json").read_text(encoding="utf-8"))
    ebar_max = run["run"]["‖e_c‖ vs b_c"]["max_actual"]
    assert committed["rows"][-1]["ebar"] == ebar_max and committed["rows"][0]["ebar"] == 1e-3
    for row in committed["rows"]:
        assert row["verdict"] == "holds"
        for k in ("e1", "e2", "e3", "e_p"):
            assert row["certified"][k] >= row["simulated"][k] > 0, (row["ebar"], k)
        assert 1 <= row["ratio"]["e_p"] <= 10
        assert math.isclose(row["ratio"]["e_p"], row["certified"]["e_p"] / row["simulated"]["e_p"], rel_tol=2e-3)
    assert set(p.name for p in COMMITTED.iterdir()) == set(kbr.FILES)


@pytest.mark.slow
def test_committed_kinematic_bound_is_fresh_and_portable(tmp_path):
    """`nnstab kinematic-bound` regenerated with NumPy's SIMD cut to its baseline gives the committed bytes (~25 s
    of CPU: marked slow)."""
    from tests.project.test_portability import extra_cpu_features

    env = dict(os.environ)
    if extra_cpu_features():
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(extra_cpu_features())
    run = subprocess.run([sys.executable, "-m", "nnstab_sym", "-q", "kinematic-bound", "--out", str(tmp_path)],
                         cwd=project_root(), env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    for name in kbr.FILES:
        assert (tmp_path / name).read_bytes() == (COMMITTED / name).read_bytes(), \
            f"{name} is stale: run `nnstab kinematic-bound`"


# --- item 3b: the closure search ---------------------------------------------------------------------------------
def test_closure_numbers_recompute_and_sup_f_bounds_samples(committed):
    """Each b_c of family (ii) is (sup‖f‖ + d_M)/K4 and of family (i) (Z_M·C1 + C0)/K4 (recomputed here); sup‖f‖
    is above ‖f‖ at 20 000 seeded points of U_x (a float lambdify of theorem1.true_f, independent of the Arb
    enclosure); 'closes' is b_c ≤ E_c and ratio ≤ 100. A sup‖f‖ halved (a mutant) fails the sample check."""
    from nnstab_sym.simulation import design
    from nnstab_sym.verification.theorem1 import X_SYMS, design_values, true_f

    c = committed["closure"]
    run = json.loads((verify_dir() / "theorem1" / "paper-smooth" / "results.json").read_text(encoding="utf-8"))
    p = design_values(design.load(verify_dir() / "designs" / "paper-smooth.toml"))
    f, _ = true_f(p)
    fn = sp.lambdify(X_SYMS, list(f), "numpy")
    rng = np.random.default_rng(4)
    box = np.array([run["set"]["U_x"][k] for k in ("v_L", "omega", "nu_c1", "nu_c2", "nuc_dot1", "nuc_dot2")])
    X = box[:, 0, None] + rng.uniform(0, 1, (6, 20000)) * (box[:, 1] - box[:, 0])[:, None]
    corners = np.array([[box[i, (j >> i) & 1] for i in range(6)] for j in range(64)]).T
    X = np.concatenate([X, corners], axis=1)
    fmax = float(np.max(np.linalg.norm(np.array([np.broadcast_to(v, X[0].shape) for v in fn(*X)]), axis=0)))
    assert fmax <= c["sup_f"] and not fmax <= c["sup_f"] / 2, fmax
    fit = c["fitted"]
    for row in c["rows"]:
        K4 = row["K4"]
        assert math.isclose(row["b_c_zero_weights"], (c["sup_f"] + c["d_M"]) / K4, rel_tol=2e-3)
        assert math.isclose(row["b_c_fitted_min_over_kappa"], (fit["Z_M"] * fit["C1"] + fit["C0"]) / K4, rel_tol=2e-3)
        for fam in ("zero_weights", "fitted"):
            bc = row["b_c_fitted_min_over_kappa" if fam == "fitted" else "b_c_zero_weights"]
            want = bc <= c["E_c"] and bc / row["simulated_max_ec"] <= 100 and row["finite"]
            assert row[f"closes_{fam}"] == want, (K4, fam)


def test_refuses_a_design_without_committed_results(capsys):
    """A design name with no file: one line, exit 2, no traceback."""
    from nnstab_sym.cli import main

    assert main(["kinematic-bound", "no-such-design"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-design" in err[0]
