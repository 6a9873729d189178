"""C for tracking and path-following designs (`nnstab codegen DESIGN`): N_h = 5 over 2 s, built with make (and once
with CMake); the demo's trajectory equals `simulate` with the generated C step (1e-12) and the VM (1e-9); the
controller and law cut out of the loop equal the loop; the state initialiser draws V̂(0) as `initial_state`; the
parameter struct's defaults are the scenario's; the wrapper refuses NaN inputs with code 1, outputs untouched;
generating twice gives the same bytes."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnstab_sym.paths import verify_dir

#: the design files (another branch moves them to verify/designs/: fix this one constant on merge)
DESIGNS = verify_dir() / "designs"
FAST = "tracking-figure-eight"
SLOW = ("omni-tracking", "path-figure-eight", "tricycle-tracking")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")
D = ctypes.POINTER(ctypes.c_double)


def _short(name: str, tmp: Path) -> Path:
    """The design file over 2 s (transient 1 s) at N_h = 5, written to tmp."""
    text = (DESIGNS / f"{name}.toml").read_text()
    text = text.replace("horizon = 40.0", "horizon = 2.0").replace("transient = 10.0", "transient = 1.0")
    text = text.replace("n_hidden = 10", "n_hidden = 5")
    assert "horizon = 2.0" in text and "n_hidden = 5" in text
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module", params=[FAST, *(pytest.param(n, marks=pytest.mark.slow) for n in SLOW)])
def design(request, tmp_path_factory):
    """(scenario, generated files, source folder, make build) of one design at N_h = 5 over 2 s."""
    from nnstab_sym.codegen import cbuild
    from nnstab_sym.codegen.generate import generate
    from nnstab_sym.simulation import design

    tmp = tmp_path_factory.mktemp(request.param)
    sc = design.load(_short(request.param, tmp))
    assert sc.n_hidden == 5 and sc.law in ("tracking", "path")
    files = generate(sc)
    src = tmp / "c"
    src.mkdir()
    for n, text in files.items():
        (src / n).write_text(text)
    return sc, files, src, cbuild.make(src, src / "build", opt="-O1")


def test_demo_equals_simulate_with_the_c_step_and_the_vm(design):
    from nnstab_sym.codegen import cbuild
    from nnstab_sym.codegen.design_c import layout
    from nnstab_sym.simulation import integrate as sim

    sc, files, src, build = design
    L = layout(sc)
    assert not any(n.startswith("nnstab_batch") for n in files)  # the committed batched kernel is the paper's
    assert "a study of a tracking design generates and builds its own" in files["REPORT.md"]
    demo = cbuild.run_demo(build, build / "demo.csv")
    with_c = sim.simulate(sc, "nn", step=cbuild.external(f"nnstab_step_{sc.law}", build))
    vm = sim.simulate(sc, "nn")
    assert demo.shape == (len(vm.t), 1 + L.i_w)
    assert np.abs(demo[:, 0] - vm.t).max() <= 1e-12
    assert np.abs(demo[:, 1:] - with_c.X[:, :L.i_w]).max() <= 1e-12
    assert np.abs(with_c.X - vm.X).max() <= 1e-9
    assert np.abs(demo[:, 1:] - vm.X[:, :L.i_w]).max() <= 1e-9
    assert np.ptp(demo[:, 1]) > 1e-3  # the robot moved: the comparison is not of two constants


def _nn_point(sc, seed=1):
    """A state off the start (weights and velocities not zero) and the NN-mode p."""
    from nnstab_sym.simulation import integrate as sim

    rng = np.random.default_rng(seed)
    x = sim.initial_state(sc) + rng.uniform(-0.2, 0.2, len(sim.initial_state(sc)))
    return x, 0.7, sim.param_vector(sc, "nn")


def test_controller_and_law_are_the_loops_in_c(design):
    """The C controller's τ is the loop's τ output, its next s, Ŵ, V̂ are x + dt·ẋ of the loop's right-hand side; the
    C law's ν_c and e_p are the loop's outputs."""
    from nnstab_sym.codegen import cbuild
    from nnstab_sym.codegen.design_c import controller_params, layout
    from nnstab_sym.simulation import integrate as sim

    sc, _files, _src, build = design
    L = layout(sc)
    comp = sim.compiled_for(sc)
    x, t, p = _nn_point(sc)
    names = [q.name for q in sc.spec()]
    pc = np.array([p[names.index(n)] for n in controller_params(sc)])
    q, nu, s, W, V = (x[:L.n_q], x[L.n_q:L.i_extra], x[L.i_extra:L.i_w], x[L.i_w:L.i_w + L.n_w], x[L.i_w + L.n_w:])
    out = dict(zip(comp.outputs.name_out(), comp.outputs(x, t, p), strict=True))
    xdot = np.array(comp.rhs(x, t, p)).ravel()
    dt = 1e-3
    ctrl = cbuild.external(f"nnstab_controller_{sc.law}", build)
    tau, s_next, W_next, V_next = (np.array(v).ravel() for v in ctrl(q, nu, t, s, W, V, dt, pc))
    assert np.abs(tau - np.array(out["tau"]).ravel()).max() <= 1e-12 * max(1, np.abs(tau).max())
    assert np.abs(np.concatenate([s_next, W_next, V_next]) - (x[L.i_extra:] + dt * xdot[L.i_extra:])).max() <= 1e-12
    law = cbuild.external(f"nnstab_law_{sc.law}", build)
    nu_c, nu_c_dot, e_p = (np.array(v).ravel() for v in law(q, nu, t, s, pc))
    assert np.abs(nu_c - np.array(out["nu_c"]).ravel()).max() <= 1e-12
    assert np.abs(e_p - np.array(out["e_p"]).ravel()).max() <= 1e-12
    assert np.isfinite(nu_c_dot).all() and len(nu_c_dot) == L.n_nu


def test_init_state_draws_the_weights_as_simulate_does(design):
    from nnstab_sym.codegen.design_c import layout
    from nnstab_sym.simulation import integrate as sim

    sc, _files, _src, build = design
    L = layout(sc)
    lib = ctypes.CDLL(str(build / "libnnstab.so"))
    lib.nnstab_init_state.argtypes = [D, D, D, ctypes.c_ulong, ctypes.c_double, D]
    for seed, scale in ((sc.weights_seed, sc.V_scale), (12345, 0.7), (2**32 - 1, 2.0)):
        want = sim.initial_state(replace(sc, weights_seed=seed, V_scale=scale))
        q, nu, s = want[:L.n_q].copy(), want[L.n_q:L.i_extra].copy(), want[L.i_extra:L.i_w].copy()
        x = np.full(len(want), 7.0)
        args = [q.ctypes.data_as(D), nu.ctypes.data_as(D), s.ctypes.data_as(D) if L.n_extra else None, seed, scale,
                x.ctypes.data_as(D)]
        assert lib.nnstab_init_state(*args) == 0
        assert np.array_equal(x, want), (seed, scale)  # bit for bit, V̂(0) included
    x = np.full(len(want), 7.0)
    s_arg = None if not L.n_extra else s.ctypes.data_as(D)
    assert lib.nnstab_init_state(q.ctypes.data_as(D), nu.ctypes.data_as(D), s_arg,
                                 2**32, 0.1, x.ctypes.data_as(D)) == 3 and np.all(x == 7.0)


def test_the_params_struct_defaults_are_the_scenarios(design):
    """nnstab_params_default then nnstab_params_p is the scenario's p of the NN controller (its values over the
    defaults, the mode switches of nn), and the struct's fields say what each is."""
    from nnstab_sym.simulation import integrate as sim

    sc, files, _src, build = design
    lib = ctypes.CDLL(str(build / "libnnstab.so"))
    n_p = len(sc.spec())
    P, p = (ctypes.c_double * n_p)(), np.full(n_p, 7.0)  # the struct: n_p doubles, in the order of p
    lib.nnstab_params_default(P)
    lib.nnstab_params_p(P, p.ctypes.data_as(D))
    assert np.array_equal(p, sim.param_vector(sc, "nn"))
    assert f"#define NNSTAB_NP {n_p} " in files["nnstab.h"]
    k1 = next(i for i, q in enumerate(sc.spec()) if q.name == "k1")
    assert "  double k1; " in files["nnstab.h"] and f"/* p[{k1}]: gain k1 (§4: K = [10 5 4 1]) [1/s] */" \
        in files["nnstab.h"]


def test_the_wrapper_refuses_nan_and_leaves_outputs(design):
    from nnstab_sym.codegen.design_c import controller_params, layout

    sc, _files, _src, build = design
    L = layout(sc)
    lib = ctypes.CDLL(str(build / "libnnstab.so"))
    lib.nnstab_step.argtypes = [D, ctypes.c_double, ctypes.c_double, D, D]
    lib.nnstab_control.argtypes = [D, D, ctypes.c_double, D, D, D, ctypes.c_double, D, D, D, D, D]
    x, _t, p = _nn_point(sc)
    out = np.full(len(x), 7.0)
    for i in (0, L.n_q, L.i_w, len(x) - 1):  # pose, ν, Ŵ, V̂
        bad = x.copy()
        bad[i] = np.nan
        assert lib.nnstab_step(bad.ctypes.data_as(D), 0.0, 1e-3, p.ctypes.data_as(D), out.ctypes.data_as(D)) == 1
        assert np.all(out == 7.0)
    assert lib.nnstab_step(x.ctypes.data_as(D), float("nan"), 1e-3, p.ctypes.data_as(D), out.ctypes.data_as(D)) == 1
    assert np.all(out == 7.0)
    assert lib.nnstab_step(x.ctypes.data_as(D), 0.0, 1e-3, p.ctypes.data_as(D), out.ctypes.data_as(D)) == 0
    assert np.isfinite(out).all() and not np.all(out == 7.0)

    names = [q.name for q in sc.spec()]
    pc = np.array([p[names.index(n)] for n in controller_params(sc)])
    parts = [x[:L.n_q].copy(), x[L.n_q:L.i_extra].copy(), x[L.i_extra:L.i_w].copy(), x[L.i_w:L.i_w + L.n_w].copy(),
             x[L.i_w + L.n_w:].copy()]
    outs = [np.full(L.n_nu, 7.0), np.full(max(L.n_extra, 1), 7.0), np.full(L.n_w, 7.0), np.full(L.n_v, 7.0)]

    def control(q, nu, s, W, V, t=0.5):
        ptr = [a.ctypes.data_as(D) for a in (q, nu, s, W, V)]
        o = [a.ctypes.data_as(D) for a in outs]
        return lib.nnstab_control(ptr[0], ptr[1], t, ptr[2] if L.n_extra else None, ptr[3], ptr[4], 1e-3,
                                  pc.ctypes.data_as(D), o[0], o[1] if L.n_extra else None, o[2], o[3])

    for k, part in enumerate(parts):
        if not len(part):
            continue
        bad = [a.copy() for a in parts]
        bad[k][-1] = np.nan
        assert control(*bad) == 1 and all(np.all(o == 7.0) for o in outs), k
    assert control(*parts, t=float("nan")) == 1 and all(np.all(o == 7.0) for o in outs)
    assert control(*parts) == 0 and np.isfinite(outs[0]).all() and not np.all(outs[0] == 7.0)


def test_generating_twice_gives_the_same_bytes(design, tmp_path):
    """In another process through the CLI: the same bytes as the fixture's in-process generation."""
    sc, files, _src, _build = design
    if sc.name != FAST:
        pytest.skip("one design is enough for the CLI round")
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "codegen", sc.source, "--out", str(tmp_path / "c")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    again = {f.name: f.read_bytes() for f in (tmp_path / "c").iterdir() if f.is_file()}
    # REPORT.md's build line names the folder written (the fixture's: the default, generated)
    want = files | {"REPORT.md": files["REPORT.md"].replace("`make -C generated`", f"`make -C {tmp_path / 'c'}`")}
    assert want["REPORT.md"] != files["REPORT.md"]
    assert again == {n: t.encode() for n, t in want.items()}


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_builds_with_cmake_and_its_demo_equals_the_makefile_one(design, tmp_path):
    from nnstab_sym.codegen import cbuild

    sc, _files, src, build = design
    if sc.name != FAST:
        pytest.skip("one design is enough for CMake")
    out = tmp_path / "cmake-build"
    for cmd in (["cmake", "-S", str(src), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_C_FLAGS_RELEASE=-O1"],
                ["cmake", "--build", str(out), "-j2"]):
        p = subprocess.run(cmd, capture_output=True, text=True)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    a = cbuild.run_demo(build, tmp_path / "make.csv")
    b = cbuild.run_demo(out, tmp_path / "cmake.csv")
    assert np.abs(a - b).max() <= 1e-12


def test_the_strict_build_has_no_allocation_or_globals(design):
    sc, _files, _src, build = design
    for o in sorted(build.glob("*.o")):
        undefined = subprocess.run(["nm", "-u", str(o)], capture_output=True, text=True).stdout.split()
        assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), o.name
        table = subprocess.run(["nm", str(o)], capture_output=True, text=True).stdout.splitlines()
        assert [ln for ln in table if len(ln.split()) == 3 and ln.split()[1] in "BbDdGgSs"] == [], o.name


@pytest.mark.slow
def test_simulate_with_the_c_backend_runs_a_design(tmp_path):
    """`nnstab simulate --backend c` on a tracking design: its C step generated and built under generated/build."""
    from nnstab_sym.codegen import steps
    from nnstab_sym.simulation import design
    from nnstab_sym.simulation import integrate as sim

    sc = design.load(_short(FAST, tmp_path))
    step = steps.compiled_step_for(sc)
    assert step.name() == "nnstab_step_tracking"
    assert np.abs(sim.simulate(sc, "nn", step=step).X - sim.simulate(sc, "nn").X).max() <= 1e-9


def test_the_controller_reads_no_true_mass_or_inertia():
    """The NN controller's parameter vector holds gains and nominal values, and of the true plant only what the
    kinematics q̇ = S(q)ν need: never the true m, I, friction or disturbance."""
    from nnstab_sym.codegen.design_c import controller_params
    from nnstab_sym.simulation import design

    pc = controller_params(design.load(DESIGNS / "tracking-figure-eight.toml"))
    assert {"k1", "k4_1", "R_n", "r_n"} <= set(pc)  # B̄⁻¹ from the nominal geometry; the NN needs no m_n, I_n
    assert not {"m", "I", "R", "r", "d", "fv_1", "fc_1", "dist_1"} & set(pc)
