"""Generated C: strict builds, sanitizers, no allocation or globals, equivalence C = VM = SymPy, the demo."""

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.codegen import cbuild, steps
from nnstab_sym.codegen import paper_c as codegen
from nnstab_sym.model.functions import NUMPY_FUNCS
from nnstab_sym.model.symbols import t as t_sym
from nnstab_sym.paths import generated_dir, verify_dir
from nnstab_sym.simulation import integrate as sim
from nnstab_sym.simulation.closed_loop import params_spec
from nnstab_sym.simulation.design import load
from nnstab_sym.simulation.scenario import Design

GEN = generated_dir()
HARNESS = Path(__file__).parent / "c" / "harness.c"
STRICT = "-std=c99 -Wall -Wextra -Werror -pedantic"
INSTRUCTIONS = {"nnstab_step_smooth": 5118, "nnstab_step_exponential": 5315, "nnstab_controller_smooth": 1272,
                "nnstab_controller_exponential": 1326, "nnstab_law_smooth": 83, "nnstab_law_exponential": 159}
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return cbuild.make(GEN, tmp_path_factory.mktemp("build"))


def _sources(batched: bool = True):
    """The generated C sources; without the batched kernel (tests/codegen/test_batched.py builds it) for the
    tests of the scalar API, whose harnesses do not call it (it takes ~16 s of CPU per file at -O2)."""
    return [str(p) for p in sorted(GEN.glob("nnstab*.c")) if batched or not p.name.startswith("nnstab_batch")]


def test_instruction_counts_are_guarded():
    counts = codegen.instruction_counts()
    for name, n in counts.items():
        assert n <= 1.15 * INSTRUCTIONS[name], f"{name}: {n} SX instructions, the lowering blew up"


def test_strict_gcc_build_and_objects(build):
    objs = sorted(build.glob("*.o"))
    assert len(objs) == len(_sources())
    for o in objs:
        undefined = subprocess.run(["nm", "-u", str(o)], capture_output=True, text=True).stdout.split()
        assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), o.name
        table = subprocess.run(["nm", str(o)], capture_output=True, text=True).stdout.splitlines()
        writable = [ln for ln in table if len(ln.split()) == 3 and ln.split()[1] in "BbDdGgSs"]
        assert writable == [], f"{o.name} has global mutable state: {writable}"


@pytest.mark.skipif(shutil.which("clang") is None, reason="clang not installed")
def test_strict_clang_build(tmp_path):
    p = subprocess.run(["clang", *STRICT.split(), "-O2", "-c", *_sources()], cwd=tmp_path, capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr


def _states(law, n, rng):
    comp = sim.compiled(law, 10)
    X = np.zeros((n, comp.model.n_state))
    X[:, :3] = rng.uniform(-1.5, 1.5, (n, 3))
    X[:, 3:5] = rng.uniform(-1, 1, (n, 2))
    X[:, 5] = rng.uniform(-1, 1, n)
    X[:, 6:] = rng.uniform(-0.5, 0.5, (n, comp.model.n_state - 6))
    return X


def _params(law):
    return sim.param_vector(Design("x", "", law, ["nn"], (0, 1, 0),
                                   params={"fv_1": 1.0, "fc_1": 0.5, "dist_1": 0.5, "d": 0.1}), "nn")


def _close(a, b, rel=1e-12):
    scale = np.maximum(np.abs(b), np.abs(b).max(axis=0, keepdims=True))
    return float(np.max(np.abs(a - b) / np.maximum(scale, 1e-300)))


@pytest.mark.parametrize("law", codegen.LAWS)
def test_c_vm_and_sympy_agree_on_10k_states(build, law):
    n = 10_000
    rng = np.random.default_rng(7)
    X, T = _states(law, n, rng), rng.uniform(0, 20, n)
    p, dt = _params(law), 1e-3
    vm = np.array(sim.compiled(law, 10).step.map(n)(X.T, T[None, :], dt, p)).T
    c = np.array(cbuild.external(f"nnstab_step_{law}", build).map(n)(X.T, T[None, :], dt, p)).T
    m = sim.compiled(law, 10).model
    f = sp.lambdify([m.state, [t_sym], m.params], list(m.rhs_explicit), modules=[NUMPY_FUNCS, "numpy"], cse=True)

    def rhs(x, tt):
        return np.array(f(x.T, [tt], p), dtype=float).T

    k1 = rhs(X, T)
    k2 = rhs(X + dt / 2 * k1, T + dt / 2)
    k3 = rhs(X + dt / 2 * k2, T + dt / 2)
    k4 = rhs(X + dt * k3, T + dt)
    ref = X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)  # RK4 on SymPy's own numeric code
    assert _close(c, vm) <= 1e-12
    assert _close(c, ref) <= 1e-12


def test_controller_matches_the_closed_loop(build):
    law = "smooth"
    rng = np.random.default_rng(3)
    comp = sim.compiled(law, 10)
    x = _states(law, 1, rng)[0]
    p = _params(law)
    tt, dt = 0.7, 1e-3
    names = [str(s) for s in codegen.controller_params(law)]
    pc = np.array([p[[q.name for q in params_spec()].index(nm)] for nm in names])
    ctrl = cbuild.external("nnstab_controller_smooth", build)
    tau, xr_next, W_next, V_next = (np.array(o).ravel() for o in
                                    ctrl(x[0:3], x[3:5], tt, x[5], x[6:28], x[28:98], dt, pc))
    tau_cl = np.array(comp.outputs(x, tt, p)[0]).ravel()
    xdot = np.array(comp.rhs(x, tt, p)).ravel()
    assert np.allclose(tau, tau_cl, rtol=1e-12, atol=1e-14)
    assert np.allclose(np.concatenate([xr_next.ravel(), W_next, V_next]), x[5:] + dt * xdot[5:], rtol=1e-12,
                       atol=1e-14)


def _trap_records(law):
    sc = Design("x", "", law, ["nn"], (0, 1, 0))
    x0, p = sim.initial_state(sc), sim.param_vector(sc, "nn")
    eps = sc.param_values()["eps"]
    comp = sim.compiled(law, 10)
    recs = []
    for pose, tt in (([0.3, 0.2, 0.0], 0.7), ([0, 0, 0], 0.0), ([eps, 0, 0], 1.0)):  # e3 = 0, ρ = 0, ‖e_p‖ = ε
        s = x0.copy()
        s[:3] = pose
        if pose == [0, 0, 0]:
            s[5] = 0.0
        recs.append((s, tt))
    s = x0.copy()
    s[3:5] = np.array(comp.outputs(s, 0.3, p)[3]).ravel()  # e_c = 0
    recs.append((s, 0.3))
    return recs, p


def test_sanitizer_build_random_and_singular_states(tmp_path):
    exe = tmp_path / "harness"
    cmd = ["gcc", *STRICT.split(), "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
           "-I", str(GEN), str(HARNESS), *_sources(batched=False), "-lm", "-o", str(exe)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rng = np.random.default_rng(11)
    blobs, expect = [], []
    for code, law in enumerate(codegen.LAWS):
        recs, pv = _trap_records(law)
        recs += [(x, float(rng.uniform(0, 20))) for x in _states(law, 200, rng)]
        for x, tt in recs:
            blobs.append(np.concatenate([[code, tt, 1e-3], x, pv]))
            expect.append(np.array(sim.compiled(law, 10).step(x, tt, 1e-3, pv)).ravel())
    bad = np.concatenate([[0, 0.0, 1e-3], np.full(98, np.nan), _params("smooth")])
    data = np.concatenate(blobs + [bad]).astype(np.float64).tobytes()
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1", UBSAN_OPTIONS="halt_on_error=1")
    r = subprocess.run([str(exe)], input=data, capture_output=True, env=env)
    assert r.returncode == 0, r.stderr.decode()[-2000:]
    out = np.frombuffer(r.stdout, dtype=np.float64).reshape(-1, 99)
    assert len(out) == len(expect) + 1
    assert np.all(out[:-1, 0] == 0) and np.isfinite(out[:-1, 1:]).all()
    assert np.allclose(out[:-1, 1:], np.array(expect), rtol=1e-12, atol=1e-13)
    assert out[-1, 0] == 1 and np.all(out[-1, 1:] == -12345.0)  # non-finite input: status 1, outputs untouched


def test_c_api_rejects_non_finite_and_leaves_outputs(build):
    lib = ctypes.CDLL(str(build / "libnnstab.so"))
    D = ctypes.POINTER(ctypes.c_double)
    lib.nnstab_step.argtypes = [ctypes.c_int, D, ctypes.c_double, ctypes.c_double, D, D]
    x = np.zeros(98)
    p = _params("smooth")
    out = np.full(98, 7.0)
    status = lib.nnstab_step(0, x.ctypes.data_as(D), float("inf"), 1e-3, p.ctypes.data_as(D), out.ctypes.data_as(D))
    assert status == 1 and np.all(out == 7.0)
    status = lib.nnstab_step(0, x.ctypes.data_as(D), 0.0, 1e-3, p.ctypes.data_as(D), out.ctypes.data_as(D))
    assert status == 0 and np.isfinite(out).all()


def test_c_api_finds_a_non_finite_entry_at_any_position(build):
    """The branch-free check runs four entries at a time and then the tail: every position of
    W (22) and V (70) and of q (3, tail only), NaN and ±inf refused; finite extremes are inputs."""
    lib = ctypes.CDLL(str(build / "libnnstab.so"))
    D = ctypes.POINTER(ctypes.c_double)
    lib.nnstab_control.argtypes = [ctypes.c_int, D, D, ctypes.c_double, ctypes.c_double, D, D, ctypes.c_double, D,
                                   D, D, D, D]
    npc = len(codegen.controller_params("smooth"))
    base = {"q": np.array([0.1, 1.0, 0.2]), "W": np.zeros(22), "V": np.full(70, 0.01)}
    outs = [np.full(2, 7.0), np.full(1, 7.0), np.full(22, 7.0), np.full(70, 7.0)]

    def status(q, W, V):
        args = [q.ctypes.data_as(D), np.zeros(2).ctypes.data_as(D), 0.5, 0.0, W.ctypes.data_as(D),
                V.ctypes.data_as(D), 1e-3, np.ones(npc).ctypes.data_as(D), *[o.ctypes.data_as(D) for o in outs]]
        return lib.nnstab_control(0, *args)

    assert status(**base) == 0
    for name, arr in base.items():
        for i in range(len(arr)):
            for bad in (np.nan, np.inf, -np.inf):
                a = arr.copy()
                a[i] = bad
                for o in outs:
                    o[:] = 7.0
                assert status(**{**base, name: a}) == 1, (name, i, bad)
                assert all(np.all(o == 7.0) for o in outs)
            for extreme in (np.finfo(float).max, -np.finfo(float).max, 5e-324, -0.0):
                a = arr.copy()
                a[i] = extreme
                assert status(**{**base, name: a}) != 1, (name, i, extreme)


def test_demo_matches_python_simulation(build, tmp_path):
    demo = cbuild.run_demo(build, tmp_path / "demo.csv")
    sc = load(verify_dir() / "designs" / "paper-smooth.toml")
    ref = sim.simulate(sc, "nn")
    assert demo.shape[0] == len(ref.t)
    assert np.abs(demo[:, 1:7] - ref.X[:, :6]).max() < 1e-9


CONSUMER = r"""
#include <stdio.h>
#include "nnstab.h"
#include "nnstab_scenario.h"
int main(void) {
  double y[NNSTAB_NX];
  printf("%d %d\n", nnstab_step(SCENARIO_LAW, scenario_x0, 0.0, 1e-3, scenario_p, y),
         nnstab_step(SCENARIO_LAW, scenario_x0, 0.0, 1.0 / 0.0, scenario_p, y));
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_builds_the_demo_and_serves_a_consumer_project(build, tmp_path):
    """CMakeLists.txt through add_subdirectory from a user's project that links the nnstab target; the
    demo it builds on the way gives the Makefile build's CSV."""
    def cmake(src, out):
        for cmd in (["cmake", "-S", str(src), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release",
                     "-DCMAKE_C_FLAGS_RELEASE=-O1"],  # -O1: the batched kernel compiles in a fraction of -O3
                    ["cmake", "--build", str(out), "-j2"]):
            p = subprocess.run(cmd, capture_output=True, text=True)
            assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]

    user = tmp_path / "user"
    user.mkdir()
    (user / "main.c").write_text(CONSUMER)
    (user / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(user C)\n"
        f"add_subdirectory({GEN.as_posix()} nnstab)\nadd_executable(user main.c)\ntarget_link_libraries(user nnstab)\n")
    cmake(user, tmp_path / "user-build")  # builds the nnstab targets, the demo among them, once
    out = subprocess.run([str(tmp_path / "user-build" / "user")], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["0", "1"]  # a step, then dt = inf refused
    demo_cmake = cbuild.run_demo(tmp_path / "user-build" / "nnstab", tmp_path / "cmake.csv")
    demo_make = cbuild.run_demo(build, tmp_path / "make.csv")
    assert np.abs(demo_cmake - demo_make).max() < 1e-12


def test_simulate_can_use_the_c_backend():
    sc = Design("x", "", "smooth", ["nn"], (0, 1, 0), horizon=2.0)
    a, b = sim.simulate(sc, "nn"), sim.simulate(sc, "nn", step=steps.compiled_step(sc.law))
    assert np.abs(a.X - b.X).max() < 1e-12


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "nnstab_sym.cli", *args], capture_output=True, text=True, env=env)


def test_codegen_bad_input_exit_2_committed_untouched(tmp_path):
    before = {p.name: p.read_bytes() for p in GEN.glob("*.[ch]")}
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for args, needle, env in (
        (["codegen", "--out", str(blocker / "sub")], "cannot write", None),
        (["codegen", "--only", "nnstab_warp_drive", "--out", str(tmp_path / "o")], "unknown function", None),
        (["codegen", "--build", "--out", str(tmp_path / "o2")], "not found", dict(os.environ, CC="no-such-cc")),
    ):
        p = _cli(*args, env=env)
        assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert {p.name: p.read_bytes() for p in GEN.glob("*.[ch]")} == before


@pytest.mark.parametrize("std", ["", "-std=gnu99", "-std=gnu11", "-std=c11", "-std=gnu17"])
def test_builds_in_other_c_dialects(tmp_path, std):
    """Users compile with their own flags: the sources must not clash with a libc name in any
    dialect (gnu modes declare BSD names such as finite())."""
    # -O0: a clash of names is a compile error at any level; every source, the batched kernel too
    p = subprocess.run(["gcc", *std.split(), "-Wall", "-Wextra", "-Werror", "-O0", "-c", *_sources()], cwd=tmp_path,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
