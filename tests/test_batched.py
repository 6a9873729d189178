"""The batched C kernel (generated/nnstab_batch_<law>.c): each lane is the scalar step, the metrics
accumulated in the kernel are those of `nnstab simulate`, and a lane does not depend on its block."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nnstab_sym.codegen import batched
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation.integrate import compiled, initial_state, metrics, param_vector, simulate
from nnstab_sym.simulation.scenario import load

B = 2 * batched.LANES + 3  # two vectorised blocks and a scalar tail of three


@pytest.fixture(scope="module")
def libs():
    return {law: batched.library(law) for law in batched.LAWS}


def _states(law: str, n: int, seed: int = 1):
    sc = load(verify_dir() / "scenarios" / f"paper-{law}.toml")
    rng = np.random.default_rng(seed)
    x0 = initial_state(sc)
    x = x0 + 0.3 * rng.standard_normal((n, len(x0)))
    x[:, 2] = rng.uniform(-3, 3, n)
    x[:3, 2] = [0.0, 1e-4, -1e-4]  # e3 = 0 and near it: the series branch of sin x/x
    p = np.tile(param_vector(sc, "nn"), (n, 1))
    p[:, [i for i, q in enumerate(compiled(law, 10).model.params) if str(q) == "m"][0]] *= rng.uniform(0.5, 1.5, n)
    return sc, x, p


@pytest.mark.parametrize("law", batched.LAWS)
def test_every_lane_equals_the_scalar_step(law, libs):
    lib = libs[law]
    _, x, p = _states(law, B)
    step = compiled(law, 10).step
    got = batched.batch_step(law, x, 0.37, 1e-3, p, lib=lib)
    ref = np.array([np.array(step(x[i], 0.37, 1e-3, p[i])).ravel() for i in range(B)])
    assert np.abs(got - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())
    # the same IEEE operations in the same order: equal bit for bit, in the blocks and in the tail
    assert np.array_equal(got, ref)


def test_vector_math_build_equals_the_scalar_step_to_1e_12():
    """With glibc's vector exp/sin/cos/tanh (-DNNSTAB_BATCH_VECMATH, libmvec) a lane is no longer bit for
    bit the scalar step, but within 1e-12."""
    try:
        lib = batched.library("smooth", batched.VECMATH_OPT)
    except Exception as exc:  # no libmvec (not glibc on x86-64): the option is not available here
        pytest.skip(f"vector math build not available: {exc}")
    _, x, p = _states("smooth", B)
    step = compiled("smooth", 10).step
    got = batched.batch_step("smooth", x, 0.37, 1e-3, p, lib=lib)
    ref = np.array([np.array(step(x[i], 0.37, 1e-3, p[i])).ravel() for i in range(B)])
    assert np.abs(got - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())


def test_a_lane_does_not_depend_on_its_block(libs):
    lib = libs["smooth"]
    _, x, p = _states("smooth", B)
    whole = batched.batch_step("smooth", x, 0.1, 1e-3, p, lib=lib)
    alone = np.vstack([batched.batch_step("smooth", x[i:i + 1], 0.1, 1e-3, p[i:i + 1], lib=lib) for i in (0, 9, B - 1)])
    assert np.array_equal(whole[[0, 9, B - 1]], alone)
    shifted = batched.batch_step("smooth", x[5:], 0.1, 1e-3, p[5:], lib=lib)
    assert np.array_equal(whole[5:], shifted)


@pytest.mark.parametrize("law", batched.LAWS)
def test_kernel_metrics_equal_simulate_metrics(law, libs):
    lib = libs[law]
    sc = dataclasses.replace(load(verify_dir() / "scenarios" / f"paper-{law}.toml"), horizon=1.5)
    tr = simulate(sc, "nn")
    ref = metrics(sc, tr)
    x0, p = initial_state(sc), param_vector(sc, "nn")
    m, xf = batched.simulate_many(law, np.tile(x0, (B, 1)), np.tile(p, (B, 1)), sc.dt, len(tr.t) - 1,
                                  sc.log_every, sc.param_values()["eps"], lib=lib, final_state=True)
    assert np.array_equal(xf[-1], tr.X[-1]) and np.array_equal(xf[0], tr.X[-1])
    for i, (name, _) in enumerate(batched.METRICS):
        want = ref[name]
        want = np.nan if want is None else float(want)
        got = m[:, i]
        assert np.allclose(got, want, rtol=1e-12, atol=0, equal_nan=True), (name, got[0], want)


def test_kernel_times_of_the_ball(libs):
    """A run that enters the ε-ball: the enter / stay times equal simulate's (ε large enough)."""
    lib = libs["smooth"]
    sc = load(verify_dir() / "scenarios" / "paper-smooth.toml")
    sc = dataclasses.replace(sc, horizon=3.0, params=dict(sc.params, eps=0.9))
    tr = simulate(sc, "nn")
    ref = metrics(sc, tr)
    assert ref["time_enter_eps_ball"] is not None and ref["time_stays_in_eps_ball"] is not None
    m = batched.simulate_many("smooth", initial_state(sc)[None, :], param_vector(sc, "nn")[None, :], sc.dt,
                              len(tr.t) - 1, sc.log_every, 0.9, lib=lib)
    names = [n for n, _ in batched.METRICS]
    assert m[0, names.index("time_enter_eps_ball")] == ref["time_enter_eps_ball"]
    assert m[0, names.index("time_stays_in_eps_ball")] == ref["time_stays_in_eps_ball"]
    assert m[0, names.index("g_switches")] == ref["g_switches"]


def test_generated_batch_sources_are_the_committed_ones():
    from nnstab_sym.paths import generated_dir

    for name, text in batched.sources().items():
        assert (generated_dir() / name).read_text() == text, f"generated/{name} is stale: run `nnstab codegen`"


def test_the_kernel_refuses_bad_sizes(libs):
    lib = libs["smooth"]
    x = np.zeros((98, 4))
    rc = lib.nnstab_batch_simulate_smooth(4, batched._ptr(x), batched._ptr(x), 3, 1e-3, 1, 1, 0.05,
                                          batched._ptr(x), None)
    assert rc == 3  # ld < n


def test_openmp_build_gives_the_same_metrics(libs):
    """Built with -fopenmp the blocks run in parallel threads: the same numbers as one thread."""
    try:
        omp = batched.library("smooth", batched.NATIVE_OPT, openmp=True)
    except Exception as exc:  # a compiler without OpenMP
        pytest.skip(f"OpenMP build not available: {exc}")
    sc, x, p = _states("smooth", B)
    one = batched.simulate_many("smooth", x, p, 1e-3, 3, 5, 0.05, lib=libs["smooth"])
    par = batched.simulate_many("smooth", x, p, 1e-3, 3, 5, 0.05, lib=omp)
    assert np.array_equal(one, par, equal_nan=True)


def test_the_batched_kernel_refuses_to_compile_under_fast_math(tmp_path):
    """Its lanes equal nnstab_step bit for bit and its finite metric needs IEEE NaN/inf: -ffast-math
    would silently break both, so it is a compile error with a message."""
    import shutil as _shutil
    import subprocess as _subprocess

    from nnstab_sym.paths import generated_dir

    if _shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    src = generated_dir() / "nnstab_batch_smooth.c"
    p = _subprocess.run(["gcc", "-std=c99", "-O0", "-ffast-math", "-I", str(generated_dir()), "-c", str(src),
                         "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert p.returncode != 0 and "build without -ffast-math" in p.stderr
