"""Closed loop: lowering against SymPy evaluation, numerical traps, integration, outcomes, bad input."""

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import lowering
from nnstab_sym.model.symbols import t as t_sym
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import closed_loop as cl
from nnstab_sym.simulation import integrate as sim
from nnstab_sym.simulation.design import load, parse
from nnstab_sym.simulation.scenario import Design

SCEN = verify_dir() / "designs"
RHS_INSTRUCTIONS = {"smooth": 1208, "exponential": 1251, "smooth-blend": 1252}  # measured with the staged closed loop


def _point(model, rng, law):
    x = np.zeros(model.n_state)
    x[:3] = rng.uniform(-1, 1, 3)
    x[3:5] = rng.uniform(-0.5, 0.5, 2)
    x[5] = rng.uniform(-0.5, 0.5)
    x[6:] = rng.uniform(-0.3, 0.3, model.n_state - 6)
    return x


def _mp_funcs():
    import mpmath as mp

    return {"Sinc": lambda x: mp.sin(x) / x if x != 0 else mp.mpf(1),
            "SincD": lambda x: (x * mp.cos(x) - mp.sin(x)) / x**2 if x != 0 else mp.mpf(0),
            "SincDD": lambda x: ((2 - x**2) * mp.sin(x) - 2 * x * mp.cos(x)) / x**3 if x != 0 else mp.mpf(-1) / 3}


@pytest.mark.parametrize("law", cl.LAWS)
def test_lowered_rhs_matches_sympy_evaluation(law):
    """CasADi (our lowering) against SymPy's own printer in 30-digit mpmath, on random states."""
    import mpmath as mp

    comp = sim.compiled(law, 10)
    m = comp.model
    f = sp.lambdify([m.state, [t_sym], m.params], list(m.rhs_explicit), modules=[_mp_funcs(), "mpmath"], cse=True)
    rng = np.random.default_rng(1)
    p = sim.param_vector(Design("x", "", law, ["nn"], (0, 1, 0),
                                params={"fv_1": 1.0, "fc_1": 0.5, "dist_1": 0.3, "d": 0.1}), "nn")
    mp.mp.dps = 30
    for _ in range(3):
        x, tt = _point(m, rng, law), float(rng.uniform(0, 10))
        ours = np.array(comp.rhs(x, tt, p)).ravel()
        ref = np.array([float(v) for v in f([mp.mpf(v) for v in x], [mp.mpf(tt)], [mp.mpf(v) for v in p])])
        assert np.allclose(ours, ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("law", cl.LAWS)
def test_instruction_count_guard(law):
    n = sim.compiled(law, 10).rhs.n_instructions()
    assert n <= 1.15 * RHS_INSTRUCTIONS[law], f"lowering blew up: {n} SX instructions"


def test_naive_lowering_is_much_larger():
    """The whole closed loop: a plain tree walk of the explicit right-hand side is over 8x larger
    (measured: 144,976 against 1,208 SX instructions, 120x)."""
    m = cl.build("smooth")
    ins = [("x", m.state), ("t", [t_sym]), ("p", m.params)]
    naive = lowering.function_naive("naive", ins, [("xdot", m.rhs_explicit)]).n_instructions()
    assert naive >= 8 * sim.compiled("smooth", 10).rhs.n_instructions()


def _trap_states(law):
    comp = sim.compiled(law, 10)
    sc = Design("x", "", law, ["nn"], (0, 1, 0))
    x0 = sim.initial_state(sc)
    p = sim.param_vector(sc, "nn")
    eps = sc.param_values()["eps"]
    states = []
    s = x0.copy()
    s[:3] = [0.3, 0.2, 0.0]  # e3 = 0
    states.append((s, 0.7))
    s = x0.copy()
    s[:6] = 0.0  # ρ(η) = 0 at the origin, e_p = 0
    states.append((s, 0.0))
    s = x0.copy()
    s[:3] = [eps, 0.0, 0.0]  # ‖e_p‖ = ε exactly (x_r = 0, θ = 0)
    states.append((s, 1.0))
    s = x0.copy()  # e_c = 0: ν = ν_c
    nuc = np.array(comp.outputs(s, 0.3, p)[3]).ravel()
    s[3:5] = nuc
    states.append((s, 0.3))
    return comp, p, states


@pytest.mark.parametrize("law", cl.LAWS)
def test_step_is_finite_at_the_numerical_traps(law):
    comp, p, states = _trap_states(law)
    for x, tt in states:
        nxt = np.array(comp.step(x, tt, 1e-3, p)).ravel()
        assert np.isfinite(nxt).all()
        out = [np.array(o).ravel() for o in comp.outputs(x, tt, p)]
        assert all(np.isfinite(o).all() for o in out)
    # derivatives at e_c = 0 (the norm ‖e_c‖ is floored): CVODES needs a finite Jacobian
    X = ca.SX.sym("x", comp.model.n_state)
    J = ca.Function("J", [X], [ca.jacobian(comp.rhs(X, 0.3, p), X)])
    assert np.isfinite(np.array(J(states[-1][0]))).all()


def test_rk4_agrees_with_cvodes_without_switching():
    sc = Design("x", "", "smooth", ["nn"], (0, 1, 0), horizon=3.0,
                params={"eps": 0.0, "fv_1": 1.0, "fc_1": 0.5, "dist_1": 0.5})
    tr = sim.simulate(sc, "nn")
    ref = sim.reference(sc, "nn", tr.t)
    assert np.abs(ref[:, :3] - tr.X[:, :3]).max() < 1e-9  # measured 1.3e-10: RK4's error at 1 ms
    # the reference itself: within 1e-11 of RK4 at dt/8 (whose own error is ~4000x below RK4's at dt); measured
    # 2.4e-13 (CVODES BDF + Newton at 1e-12, the reference before, was 7.6e-11 off here)
    fine = sim.simulate(sc, "nn", dt=sc.dt / 8)
    assert np.abs(ref[:, :3] - fine.X[:, :3]).max() < 1e-11


@pytest.fixture(scope="module")
def paper_runs():
    sc = load(SCEN / "paper-smooth.toml")
    ex = load(SCEN / "paper-exponential.toml")
    return sc, sim.simulate(sc, "nn"), ex, sim.simulate(ex, "nn")


def test_paper_smooth_run_enters_the_eps_ball_and_stays(paper_runs):
    sc, tr, _, _ = paper_runs
    m = sim.metrics(sc, tr)
    assert m["finite"] and m["time_stays_in_eps_ball"] is not None and m["time_stays_in_eps_ball"] < 20
    assert m["max_abs_tau"] < 10 and m["max_Z_norm"] < 50


def test_exponential_run_manoeuvres_forward_and_backward(paper_runs):
    _, _, ex, tr = paper_runs
    v = tr.X[:, 3]
    moving = v[np.abs(v) > 1e-3]
    assert np.count_nonzero(np.diff(np.sign(moving))) >= 2
    assert sim.metrics(ex, tr)["time_stays_in_eps_ball"] is not None


def test_kinematic_baseline_is_worse_than_the_nn(paper_runs):
    sc, tr, _, _ = paper_runs
    kin = sim.metrics(sc, sim.simulate(sc, "kinematic"))
    assert kin["final_ep_norm"] > sim.metrics(sc, tr)["final_ep_norm"]


# ---------------------------------------------------------------- bad scenarios
BASE = {"name": "b", "task": {"kind": "point"}, "law": {"kind": "smooth"}, "initial": {"pose": [0, 1, 0]}}


@pytest.mark.parametrize("change,needle", [
    ({"law": {"kind": "smooth", "k1": -1.0}}, "law.k1 must be positive"),
    ({"law": {"kind": "smooth", "k2": 0.0}}, "law.k2 must be positive"),
    ({"controller": {"n_hidden": 0}}, "controller.n_hidden must be at least 1"),
    ({"sim": {"dt": 0.0}}, "sim.dt must be positive"),
    ({"sim": {"dt": 0.1, "horizon": 0.05}}, "shorter than one step"),
    ({"initial": {"pose": [0, float("nan"), 0]}}, "initial.pose[1] must be finite"),
    ({"law": {"kind": "bang-bang"}}, "law.kind must be one of smooth, exponential for task.kind = 'point'"),
    ({"controllers": ["nn", "magic"]}, "unknown controller"),
    ({"plant": {"k7": 1.0}}, "unknown field plant.k7 for platform diffdrive and law.kind smooth"),
    ({"plant": {"k1": 1.0}}, "plant.k1 belongs in [law] (as law.k1)"),
    ({"params": {"k1": 1.0}}, "the older flat scenario layout is no longer read"),
])
def test_bad_scenario_fields(change, needle):
    with pytest.raises(UsageError) as err:
        parse({**BASE, **change}, "b.toml")
    assert str(err.value).startswith("b.toml: ") and needle in str(err.value), str(err.value)


def test_gains_breaking_the_proof_are_warned_about():
    sc = parse({**BASE, "law": {"kind": "smooth", "k1": 1.0}})  # k1 < k2/4 = 1.25
    assert any("k1 - k2/4" in w for w in sc.warnings())
    assert parse(BASE).warnings() == []


def test_cli_bad_scenario_exit_2_nothing_overwritten(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\n[task]\nkind = "point"\n[law]\nkind = "smooth"\n[initial]\npose = [0, 1, 0]\n'
                   '[sim]\ndt = -1.0\n')
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("old")
    for args in (["simulate", str(bad), "--out", str(out)], ["simulate", str(tmp_path / "missing.toml")]):
        p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", *args], capture_output=True, text=True)
        assert p.returncode == 2 and "Traceback" not in p.stderr and p.stderr.count("\n") == 1
        assert "sim.dt must be positive" in p.stderr or "missing.toml" in p.stderr, p.stderr
    assert (out / "metrics.json").read_text() == "old"
    malformed = tmp_path / "m.toml"
    malformed.write_text("name = \n")
    p = subprocess.run([sys.executable, "-m", "nnstab_sym.cli", "simulate", str(malformed)], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "malformed TOML" in p.stderr


# ---------------------------------------------------------------- the C step (simulate's default)
def test_c_step_equals_the_vm_bit_for_bit():
    """The C step (portable flags: -O2, no -march, -ffp-contract=off) runs the VM's operations in the VM's order:
    the same bits on a 2 s run (measured: the same on every committed design's 30-40 s runs)."""
    from dataclasses import replace

    from nnstab_sym.simulation import cstep

    sc = replace(load(SCEN / "paper-smooth.toml"), horizon=2.0)
    c = sim.simulate(sc, "nn", step=cstep.c_step_for(sc))
    vm = sim.simulate(sc, "nn")
    assert np.array_equal(c.X, vm.X) and all(np.array_equal(c.out[k], vm.out[k]) for k in vm.out)


_BUILD = """
import sys
from pathlib import Path
from nnstab_sym.simulation import cstep
print(cstep.library(sys.argv[2], "gcc" if len(sys.argv) < 4 else sys.argv[3], Path(sys.argv[1])))
"""


def test_c_step_build_is_content_hashed_and_safe_under_concurrent_processes(tmp_path):
    """Two processes building the same source into one folder both get the one library (built in a temporary
    folder each, renamed into place); another source is another file; nothing half-written is left."""
    src = "double nnstab_twice(double x) { return 2 * x; }\n"
    procs = [subprocess.Popen([sys.executable, "-c", _BUILD, str(tmp_path), src], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = {p.communicate()[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs) and len(outs) == 1
    other = subprocess.run([sys.executable, "-c", _BUILD, str(tmp_path), src.replace("2 *", "3 *")],
                           capture_output=True, text=True).stdout.strip()
    assert other not in outs
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        {n for o in (*outs, other) for n in (Path(o).name, Path(o).with_suffix(".c").name)})


def test_c_step_build_failure_is_one_line(tmp_path):
    from nnstab_sym.simulation import cstep

    with pytest.raises(UsageError, match="building the C step failed: .*error") as exc:
        cstep.library("this is not C\n", "gcc", tmp_path)
    assert "\n" not in str(exc.value)
    assert not any(tmp_path.iterdir())


def test_without_a_compiler_simulate_says_so_in_one_line_and_uses_the_vm(tmp_path, monkeypatch, capsys):
    from nnstab_sym.cli import main
    from nnstab_sym.simulation import cstep

    monkeypatch.setenv("CC", "no-such-cc-nnstab")
    monkeypatch.setattr(cstep, "_WARNED", set())
    sc = load(SCEN / "paper-smooth.toml")
    assert cstep.default_step(sc) is sim.compiled_for(sc).step
    monkeypatch.setattr(cstep, "_WARNED", set())  # the CLI's own line below, once for two runs
    design = tmp_path / "d.toml"
    design.write_text((SCEN / "paper-smooth.toml").read_text().replace("horizon = 30.0", "horizon = 0.2")
                      .replace("reference_check = true", "reference_check = false"))
    capsys.readouterr()
    for _ in range(2):
        assert main(["simulate", str(design), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert err.count("no C compiler found ('no-such-cc-nnstab'") == 1, err


# ---------------------------------------------------------------- the hybrid reference
@pytest.fixture(scope="module")
def smooth_14s():
    """paper-smooth over its first 14 s (both sliding stretches of the switch of (23c)) by RK4 at dt and dt/2 and
    the hybrid CVODES reference."""
    from dataclasses import replace

    from nnstab_sym.simulation import cstep
    from nnstab_sym.simulation.hybrid import hybrid_reference

    sc = replace(load(SCEN / "paper-smooth.toml"), horizon=14.0)
    step = cstep.default_step(sc)
    tr, half = sim.simulate(sc, "nn", step=step), sim.simulate(sc, "nn", dt=sc.dt / 2, step=step)
    return sc, tr, half, hybrid_reference(sc, "nn", tr.t)


def test_hybrid_reference_covers_the_switching_run_and_rk4_converges_to_it(smooth_14s):
    """CVODES as a hybrid system reaches the end of the run across switches and sliding (where the switching is
    Zeno), and RK4 converges to it at first order in dt (a reference that took the wrong mode in the sliding
    stretches would stay O(1e-2) off: RK4 at dt/2 would not halve the difference). Before the first event both
    agree to RK4's own error on the smooth stretch."""
    sc, tr, half, ref = smooth_14s
    assert ref.complete and ref.t_reached == tr.t[-1] and len(ref.X) == len(tr.t)
    assert ref.switches >= 2 and ref.slides >= 1 and 0 < ref.slide_time < 5
    d_on, d_off = ref.slide_rates
    assert d_on < 0 < d_off  # both fields point into the surface where sliding begins
    err = np.abs(tr.X[:, :3] - ref.X[:, :3]).max()
    err_half = np.abs(half.X[:, :3] - ref.X[:, :3]).max()
    assert 1e-5 < err < 1e-2 and 0.35 < err_half / err < 0.65  # measured 1.37e-3 and 0.46
    before = tr.t < ref.events[0][0]
    assert np.abs(tr.X[before, :3] - ref.X[before, :3]).max() < 1e-9  # measured 1.2e-10


def test_switch_by_switch_the_loop_is_zeno_where_it_slides(smooth_14s):
    """Without the sliding mode each switch is followed by another ever sooner: the bound on events is reached at
    the point where sliding begins, and said (complete false, t_reached)."""
    from nnstab_sym.simulation.hybrid import hybrid_reference

    sc, tr, _, ref = smooth_14s
    zeno = hybrid_reference(sc, "nn", tr.t, max_events=40, sliding=False)
    assert not zeno.complete and len(zeno.events) == 40 and zeno.slides == 0
    assert abs(zeno.t_reached - ref.first_slide) < 1e-9
    assert zeno.events[-1][0] - zeno.events[0][0] < 1e-9  # 40 switches within a nanosecond
    assert len(zeno.X) < len(tr.t)


def test_the_report_says_when_the_bound_on_events_was_reached():
    from nnstab_sym.simulation import report

    sc = load(SCEN / "paper-smooth.toml")
    checks = {"cvodes_switches": 39, "cvodes_sliding_stretches": 0, "cvodes_sliding_time": 0.0,
              "cvodes_events_bound": 40, "cvodes_complete": False, "rk4_vs_cvodes_pose_max_abs": 1.2e-10,
              "cvodes_compared_until_t": 10.59, "rk4_dt_vs_dt_half_pose_max_abs": 7.8e-4}
    text = "\n".join(report._checks_markdown(sc, checks))
    assert "bound was reached at t = 10.59 s: CVODES covers the run only up to there" in text
    assert "whole horizon was covered" not in text
    assert "whole horizon was covered" in "\n".join(report._checks_markdown(sc, checks | {"cvodes_complete": True}))


def test_smooth_switch_in_its_blend_band():
    """Inside the band ‖e_p‖ ∈ (ε − w, ε) the lowered g is h(u)·sin t (h(1/2) = 1/2) and the right-hand side
    matches SymPy's in 30-digit mpmath (where random states rarely fall); at the band's ends g is continuous.
    Mutant: the paper's switch gives g = 0 at u = 1/2."""
    import mpmath as mp

    comp = sim.compiled("smooth-blend", 10)
    m = comp.model
    sc = Design("x", "", "smooth-blend", ["nn"], (0, 1, 0))
    p = sim.param_vector(sc, "nn")
    v = sc.param_values()
    eps, w = v["eps"], v["switch_width"]
    names = [str(s) for s in m.state]
    g_of = list(m.outputs).index("g")
    f = sp.lambdify([m.state, [t_sym], m.params], list(m.rhs_explicit), modules=[_mp_funcs(), "mpmath"], cse=True)
    mp.mp.dps = 30
    tt = 0.9
    for norm, want in ((eps - w / 2, 0.5 * np.sin(tt)), (eps - w, 0.0), (eps, np.sin(tt))):
        x = sim.initial_state(sc)
        x[:3], x[names.index("x_r")] = [-norm, 0.0, 0.0], 0.0  # e_p = (x_r − x, −y, −θ) = (norm, 0, 0)
        x[3:5] = [0.2, -0.1]
        g = float(np.array(comp.outputs(x, tt, p)[g_of]).ravel()[0])
        assert abs(g - want) < 1e-12
        ours = np.array(comp.rhs(x, tt, p)).ravel()
        ref = np.array([float(r) for r in f([mp.mpf(c) for c in x], [mp.mpf(tt)], [mp.mpf(c) for c in p])])
        assert np.allclose(ours, ref, rtol=1e-10, atol=1e-12)
