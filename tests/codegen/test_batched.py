"""The batched C kernel (generated/nnstab_batch_<law>.c): each lane is the scalar step to 1e-12 (its own
exp, tanh, sin, cos within a few ulp of glibc's, over the whole range, and a changed coefficient is
caught), a lane does not depend on its block, the metrics accumulated in the kernel are those of
`nnstab simulate`, and a run replayed through the kernel is the kernel's run bit for bit."""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import math
import platform
import re
import subprocess

import numpy as np
import pytest

from nnstab_sym.codegen import batched, cbuild
from nnstab_sym.paths import generated_dir, verify_dir
from nnstab_sym.simulation.design import load
from nnstab_sym.simulation.integrate import compiled, initial_state, metrics, param_vector, simulate

B = 2 * batched.LANES + 3  # two vectorised blocks and a scalar tail of three


@pytest.fixture(scope="module")
def libs():
    return {law: batched.library(law) for law in batched.LAWS}


def _states(law: str, n: int, seed: int = 1):
    sc = load(verify_dir() / "designs" / f"paper-{law}.toml")
    rng = np.random.default_rng(seed)
    x0 = initial_state(sc)
    x = x0 + 0.3 * rng.standard_normal((n, len(x0)))
    x[:, 2] = rng.uniform(-3, 3, n)
    x[:3, 2] = [0.0, 1e-4, -1e-4]  # e3 = 0 and near it: the series branch of sin x/x
    p = np.tile(param_vector(sc, "nn"), (n, 1))
    p[:, [i for i, q in enumerate(compiled(law, 10).model.params) if str(q) == "m"][0]] *= rng.uniform(0.5, 1.5, n)
    return sc, x, p


def _scalar(law, x, t, p):
    step = compiled(law, 10).step
    return np.array([np.array(step(x[i], t, 1e-3, p[i])).ravel() for i in range(len(x))])


def _assert_lanes_close(got, ref):
    """Each lane within 1e-12 of the scalar step, relative to the lane's largest entry (at least 1)."""
    scale = np.maximum(1.0, np.abs(ref).max(axis=1, initial=0.0, where=np.isfinite(ref)))
    assert np.array_equal(np.isnan(got), np.isnan(ref)) and np.array_equal(np.isinf(got), np.isinf(ref))
    fin = np.isfinite(ref)
    err = np.where(fin, np.abs(np.where(fin, got, 0.0) - np.where(fin, ref, 0.0)), 0.0).max(axis=1) / scale
    assert err.max() <= 1e-12, (int(err.argmax()), float(err.max()))


@pytest.mark.parametrize("law", batched.LAWS)
def test_every_lane_equals_the_scalar_step_to_1e_12(law, libs):
    _, x, p = _states(law, B)
    got = batched.batch_step(law, x, 0.37, 1e-3, p, lib=libs[law])
    ref = _scalar(law, x, 0.37, p)
    assert np.abs(got - ref).max() <= 1e-12 * max(1.0, np.abs(ref).max())
    _assert_lanes_close(got, ref)


@pytest.mark.parametrize("law", batched.LAWS)
def test_lanes_equal_the_scalar_step_over_wide_ranges(law, libs):
    """States far from the paper's run that drive the kernel's exp over its whole range (arguments up to
    ~1e15 either way: the sigmoids saturate, exp underflows and overflows), tanh, sin and cos (headings
    up to 1e5, and past NN_TRIG_MAX, where the block is redone with libm's sin, cos).  The scale of the
    weights and positions is kept where the step is well conditioned: one ulp more on an input moves
    the scalar step itself by ~1e-12 when both are ~100 times the paper's."""
    _, x, p = _states(law, 4 * batched.LANES + 5, seed=2)
    rng = np.random.default_rng(7)
    n = len(x)
    x[:, 6:] *= 10.0 ** rng.uniform(0, 2, (n, 1))  # the NN weights Ŵ, V̂
    x[:, 2] = rng.choice([-1, 1], n) * 10.0 ** rng.uniform(-8, 5, n)  # headings from 1e-8 to 1e5
    x[:, :2] *= 10.0 ** rng.uniform(-3, 1, (n, 1))
    x[3, 2], x[11, 2], x[n - 1, 2] = 3e6, -4.2e6, 1e300  # beyond NN_TRIG_MAX: libm's sin, cos for that lane
    x[20, 2] = np.inf  # sin, cos of inf: NaN, as libm's
    for t in (0.37, 123.456):
        got = batched.batch_step(law, x, t, 1e-3, p, lib=libs[law])
        ref = _scalar(law, x, t, p)
        assert np.isnan(ref).any() and (np.isfinite(ref).all(axis=1)).sum() > n // 2  # both kinds of lanes
        _assert_lanes_close(got, ref)


def test_a_lane_does_not_depend_on_its_block(libs):
    lib = libs["smooth"]
    _, x, p = _states("smooth", B)
    whole = batched.batch_step("smooth", x, 0.1, 1e-3, p, lib=lib)
    alone = np.vstack([batched.batch_step("smooth", x[i:i + 1], 0.1, 1e-3, p[i:i + 1], lib=lib) for i in (0, 9, B - 1)])
    assert np.array_equal(whole[[0, 9, B - 1]], alone)
    shifted = batched.batch_step("smooth", x[5:], 0.1, 1e-3, p[5:], lib=lib)
    assert np.array_equal(whole[5:], shifted)
    # a lane with a heading beyond NN_TRIG_MAX: its block is redone lane by lane, the same bits for all
    x[2, 2] = 1e7
    whole = batched.batch_step("smooth", x, 0.1, 1e-3, p, lib=lib)
    alone = np.vstack([batched.batch_step("smooth", x[i:i + 1], 0.1, 1e-3, p[i:i + 1], lib=lib) for i in range(8)])
    assert np.array_equal(whole[:8], alone)


# ------------------------------------------------------------------------------ the kernel's own functions
_HARNESS = """
void t_exp(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_exp(x[i]); }
void t_tanh(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_tanh(x[i]); }
void t_sin(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_sincos_fast(x[i], 0); }
void t_cos(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_sincos_fast(x[i], 1); }
void t_sin_exact(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_sin(x[i]); }
void t_cos_exact(long n, const double *x, double *y) { long i; for (i = 0; i < n; ++i) y[i] = nn_cos(x[i]); }
"""
_FUNCS = ("exp", "tanh", "sin", "cos", "sin_exact", "cos_exact")


def _math_source() -> str:
    """The kernel's own functions: generated/nnstab_batch_smooth.c up to its lane bodies."""
    text = (generated_dir() / "nnstab_batch_smooth.c").read_text()
    return text[:text.index("/* Each function reads input entry")] + _HARNESS


def _build_math(tmp_path, source: str, name: str):
    src, so = tmp_path / f"{name}.c", tmp_path / f"lib{name}.so"
    src.write_text(source)
    p = subprocess.run([cbuild.compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                        *batched.NATIVE_OPT.split(), "-fPIC", "-shared", "-I", str(generated_dir()), str(src), "-lm",
                        "-o", str(so)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lib = ctypes.CDLL(str(so))
    dp = ctypes.POINTER(ctypes.c_double)
    fns = {}
    for f in _FUNCS:
        fn = getattr(lib, f"t_{f}")
        fn.argtypes = [ctypes.c_long, dp, dp]

        def call(x, fn=fn):
            x = np.ascontiguousarray(x, dtype=float)
            y = np.empty_like(x)
            fn(len(x), batched._ptr(x), batched._ptr(y))
            return y

        fns[f] = call
    return fns


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in units in the last place (ordered bit patterns; 0 for two NaNs)."""
    def ordered(v):
        i = v.view(np.int64)
        return np.where(i < 0, np.int64(-(2**63)) - i, i)

    d = np.abs(ordered(a).astype(object) - ordered(b).astype(object)).astype(float)
    return np.where(np.isnan(a) & np.isnan(b), 0.0, d)


def _libm(name: str, x: np.ndarray) -> np.ndarray:
    f = {"exp": math.exp, "tanh": math.tanh, "sin": math.sin, "cos": math.cos}[name]

    def one(v):
        try:
            return f(v)
        except OverflowError:
            return math.inf
        except ValueError:  # sin, cos of inf
            return math.nan

    return np.array([one(float(v)) for v in x])


def _grid(name: str) -> np.ndarray:
    """Arguments over the whole range the kernel meets: exp from underflow (subnormal results) to
    overflow, tanh from 1e-300 to saturation, sin and cos up to NN_TRIG_MAX and at multiples of pi/2."""
    rng = np.random.default_rng(11)
    tiny = 10.0 ** rng.uniform(-300, 0, 3000) * rng.choice([-1, 1], 3000)
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan])
    if name == "exp":
        x = np.concatenate([rng.uniform(-760, 720, 20000), rng.uniform(-1, 1, 5000), rng.uniform(-745.2, -708, 3000),
                            rng.uniform(700, 709.8, 1000), np.arange(-1100, 1100) * math.log(2) / 2, tiny])
    elif name == "tanh":
        x = np.concatenate([rng.uniform(-25, 25, 20000), rng.uniform(-1, 1, 5000), tiny])
    else:
        big = 1647099.0
        x = np.concatenate([rng.uniform(-10, 10, 20000), rng.uniform(-big, big, 10000), tiny,
                            np.arange(-2000, 2000) * (math.pi / 2), np.arange(1, 200) * (math.pi / 2) + 1e-9])
    return np.concatenate([x, special])


#: max ulp distance from glibc's (measured: 1 for exp, sin, cos; 3 for tanh, from e^x - 1 and a division;
#: each within ~1 ulp of the exact value, tanh ~2), with a margin of one ulp for another libm
ULP_BOUND = {"exp": 2.0, "tanh": 4.0, "sin": 2.0, "cos": 2.0}


def _worst_ulps(fns) -> dict[str, float]:
    out = {}
    for name in ULP_BOUND:
        x = _grid(name)
        out[name] = float(_ulps(fns[name](x), _libm(name, x)).max())
    return out


def test_the_kernels_exp_tanh_sin_cos_are_within_a_few_ulp_of_libm(tmp_path):
    fns = _build_math(tmp_path, _math_source(), "math")
    worst = _worst_ulps(fns)
    assert all(worst[k] <= ULP_BOUND[k] for k in worst), worst
    # the values at the ends: overflow to inf, underflow through the subnormals to 0, NaN passes
    e = fns["exp"](np.array([710.0, 1e308, -746.0, -1e308, -745.13, np.nan, -0.0]))
    assert e[0] == e[1] == np.inf and e[2] == e[3] == 0.0 and e[4] == 5e-324 and np.isnan(e[5]) and e[6] == 1.0
    th = fns["tanh"](np.array([np.inf, -np.inf, -0.0, 30.0, np.nan]))
    assert th[0] == 1.0 and th[1] == -1.0 and th[2] == 0.0 and math.copysign(1, th[2]) < 0 and th[3] == 1.0
    assert np.isnan(th[4])
    # beyond NN_TRIG_MAX the exact functions are libm's, bit for bit
    far = np.array([1647100.0, -3e6, 1e22, -1e300, 2.0**60])
    assert np.array_equal(fns["sin_exact"](far), _libm("sin", far))
    assert np.array_equal(fns["cos_exact"](far), _libm("cos", far))
    near = _grid("sin")
    assert np.array_equal(fns["sin_exact"](near), fns["sin"](near), equal_nan=True)


@pytest.mark.parametrize("define, factor", [("NN_E5", 1 + 1e-6),       # exp: one coefficient (~1e-13 relative)
                                            ("NN_E9", 1 + 1e-2),       # exp: the second highest, by 1 %
                                            ("NN_S3", 1 + 1e-8),       # sin: one coefficient
                                            ("NN_C2", 1 + 1e-10),      # cos: one coefficient
                                            ("NN_PIO2_2", 1 + 1e-10),  # the reduction's pi/2, second part
                                            ("NN_LN2LO", 1 + 1e-5)])   # exp's ln 2, low part
def test_a_changed_constant_of_the_kernels_functions_is_caught(tmp_path, define, factor):
    """Mutants of the kernel's functions: one constant scaled by `factor` must fail the ulp check of
    test_the_kernels_exp_tanh_sin_cos_are_within_a_few_ulp_of_libm (most of these change a result by
    less than the 1e-12 the lane checks allow)."""
    text = _math_source()
    pattern = re.compile(rf"^#define {define} (\S+)", re.M)
    (value,) = pattern.findall(text)
    mutant = repr(float(value) * factor)
    assert float(mutant) != float(value)
    fns = _build_math(tmp_path, pattern.sub(f"#define {define} {mutant}", text), f"mutant_{define}")
    worst = _worst_ulps(fns)
    assert any(worst[k] > ULP_BOUND[k] for k in worst), (define, worst)


QUARTERS = (-1.75, -1.25, -1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.25, 2.0, 3.0)


def test_x_to_a_quarter_power_by_sqrt_is_pow(tmp_path):
    """x^c for c in quarters (the exponential law's V^(-1/4), ...): a product of sqrt within 4 ulp of pow,
    and pow's values at 0, -0, inf, -inf, negative x and NaN; a subnormal x^c for c < 0 is 0 (the product
    overflows)."""
    body = "".join(f"void t_pow{i}(long n, const double *x, double *y) {{ long k; for (k = 0; k < n; ++k) "
                   f"y[k] = {batched._quarter_power('x[k]', c)}; }}\n" for i, c in enumerate(QUARTERS))
    src, so = tmp_path / "pow.c", tmp_path / "libpow.so"
    text = (generated_dir() / "nnstab_batch_exponential.c").read_text()
    src.write_text(text[:text.index("/* Each function reads input entry")] + body)
    p = subprocess.run([cbuild.compiler(), "-std=c99", "-Wall", "-Werror", *batched.NATIVE_OPT.split(), "-fPIC",
                        "-shared", "-I", str(generated_dir()), str(src), "-lm", "-o", str(so)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lib = ctypes.CDLL(str(so))
    rng = np.random.default_rng(5)
    x = np.concatenate([10.0 ** rng.uniform(-300, 300, 5000), rng.uniform(0, 10, 2000), [1e-36, 1.0]])
    special = np.array([0.0, -0.0, np.inf, -np.inf, -2.0, -1e-300, np.nan])
    dp = ctypes.POINTER(ctypes.c_double)
    libm_pow = ctypes.CDLL(ctypes.util.find_library("m")).pow  # C's pow (NumPy's differs at -0, -inf)
    libm_pow.argtypes, libm_pow.restype = [ctypes.c_double, ctypes.c_double], ctypes.c_double
    for i, c in enumerate(QUARTERS):
        fn = getattr(lib, f"t_pow{i}")
        fn.argtypes = [ctypes.c_long, dp, dp]
        for xs, exact in ((x, False), (special, True)):
            xs = np.ascontiguousarray(xs)
            y = np.empty_like(xs)
            fn(len(xs), batched._ptr(xs), batched._ptr(y))
            want = np.array([libm_pow(v, c) for v in xs])
            ok = np.isfinite(want) & (np.abs(want) >= 2.2250738585072014e-308)
            if exact:
                assert np.array_equal(y, want, equal_nan=True), (c, y, want)
            else:
                assert _ulps(y[ok], want[ok]).max() <= 4, c
                sub = ~ok & np.isfinite(want)
                assert np.array_equal(y[~ok & ~sub], want[~ok & ~sub])
                assert np.abs(y[sub] - want[sub]).max(initial=0.0) < 2.3e-308


# ------------------------------------------------------------------------------ runs
@pytest.mark.parametrize("law", batched.LAWS)
def test_kernel_metrics_equal_simulate_metrics(law, libs):
    lib = libs[law]
    sc = dataclasses.replace(load(verify_dir() / "designs" / f"paper-{law}.toml"), horizon=1.5)
    tr = simulate(sc, "nn")
    ref = metrics(sc, tr)
    x0, p = initial_state(sc), param_vector(sc, "nn")
    m, xf = batched.simulate_many(law, np.tile(x0, (B, 1)), np.tile(p, (B, 1)), sc.dt, len(tr.t) - 1,
                                  sc.log_every, sc.param_values()["eps"], lib=lib, final_state=True)
    assert np.array_equal(xf[-1], xf[0])  # the tail lane and a block's lane: the same bits
    assert np.allclose(xf[0], tr.X[-1], rtol=1e-12, atol=1e-14)  # 1500 steps of the VM
    for i, (name, _) in enumerate(batched.METRICS):
        want = ref[name]
        want = np.nan if want is None else float(want)
        got = m[:, i]
        assert np.allclose(got, want, rtol=1e-12, atol=0, equal_nan=True), (name, got[0], want)


def test_the_finite_metric_is_0_exactly_for_the_lanes_that_met_inf_or_nan(libs):
    """finite: 0 for a robot whose state or outputs were inf or NaN at a logged row, in a block or in the tail
    (a NaN, an inf, a -inf in one entry each), 1 for the others."""
    _, x, p = _states("smooth", B)
    bad = {2: (50, np.nan), 9: (7, np.inf), B - 1: (97, -np.inf)}
    for lane, (j, v) in bad.items():
        x[lane, j] = v
    m = batched.simulate_many("smooth", x, p, 1e-3, 2, 3, 0.05, lib=libs["smooth"])
    finite = m[:, [n for n, _ in batched.METRICS].index("finite")]
    assert [i for i in range(B) if finite[i] != 1.0] == sorted(bad) and np.all(finite[sorted(bad)] == 0.0)


def test_kernel_times_of_the_ball(libs):
    """A run that enters the ε-ball: the enter / stay times equal simulate's (ε large enough)."""
    lib = libs["smooth"]
    sc = load(verify_dir() / "designs" / "paper-smooth.toml")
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


@pytest.mark.parametrize("law", batched.LAWS)
def test_a_run_replayed_through_the_kernel_is_its_run_bit_for_bit(law, libs):
    """batched.trajectory (`nnstab simulate --backend batch`): the kernel's own run of one robot, logged; its
    final state is the lane's of simulate_many in a block, and its metrics are the kernel's."""
    sc = dataclasses.replace(load(verify_dir() / "designs" / f"paper-{law}.toml"), horizon=1.2,
                             params=dict(load(verify_dir() / "designs" / f"paper-{law}.toml").params, eps=0.9))
    tr = batched.trajectory(sc, "nn", lib=libs[law])
    x0, p = initial_state(sc), param_vector(sc, "nn")
    m, xf = batched.simulate_many(law, np.tile(x0, (B, 1)), np.tile(p, (B, 1)), sc.dt, len(tr.t) - 1,
                                  sc.log_every, 0.9, lib=libs[law], final_state=True)
    assert np.array_equal(tr.X[-1], xf[0]) and np.array_equal(tr.X[-1], xf[-1])
    assert np.array_equal(tr.X[0], x0) and np.array_equal(tr.t, simulate(sc, "nn").t)
    ref = metrics(sc, tr)
    for i, (name, _) in enumerate(batched.METRICS):
        want = np.nan if ref[name] is None else float(ref[name])
        if name == "rms_ec_norm":  # NumPy sums pairwise, the kernel in order
            assert np.allclose(m[0, i], want, rtol=1e-15, atol=0), name
        else:
            assert m[0, i] == want or (np.isnan(m[0, i]) and np.isnan(want)), (name, m[0, i], want)


def test_generated_batch_sources_are_the_committed_ones():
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


def test_the_portable_build_at_another_block_width_gives_the_same_bits(libs):
    """-O2 without -march (SSE2 on x86-64: 2 doubles per vector), without GCC's scheduling and at a block
    width other than the native build's (8 robots per block where that one has 4, as on AVX2, else 4): IEEE
    operations in program order give every lane the same bits, in a block or in the tail."""
    native = batched.lanes(batched.NATIVE_OPT)
    other = batched.LANES if native != batched.LANES else batched.LANES_AVX2
    opt = f"{batched.PORTABLE_OPT} -DNNSTAB_LANES={other}"
    assert batched.lanes(opt) == other != native
    generic = batched.library("smooth", opt)
    _, x, p = _states("smooth", B)
    assert np.array_equal(batched.batch_step("smooth", x, 0.3, 1e-3, p, lib=generic),
                          batched.batch_step("smooth", x, 0.3, 1e-3, p, lib=libs["smooth"]))
    runs = [batched.simulate_many("smooth", x, p, 1e-3, 3, 5, 0.05, lib=lib, final_state=True)
            for lib in (generic, libs["smooth"])]
    assert np.array_equal(runs[0][1], runs[1][1]) and np.array_equal(runs[0][0], runs[1][0], equal_nan=True)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 target options")
def test_the_block_width_is_4_on_avx2_without_avx512_else_8():
    """NNSTAB_LANES as generated/nnstab_batch.h sets it for a build's target (the preprocessor only)."""
    assert batched.lanes("-march=haswell") == batched.lanes("-march=znver3") == batched.LANES_AVX2 == 4
    assert batched.lanes("-march=skylake-avx512") == batched.lanes("-O2") == batched.LANES == 8
    assert batched.lanes("-march=znver3 -DNNSTAB_LANES=16") == 16


def test_gccs_scheduling_options_only_go_to_gcc(monkeypatch):
    """GCC_SCHEDULE is GCC's (clang warns on it, an error under -Werror): left out for another compiler."""
    sched = batched.GCC_SCHEDULE.split()
    monkeypatch.setattr(batched, "is_gcc", lambda cc: True)
    assert all(f in batched.compile_flags(batched.NATIVE_OPT, "cc") for f in sched)
    monkeypatch.setattr(batched, "is_gcc", lambda cc: False)
    flags = batched.compile_flags(batched.NATIVE_OPT, "cc")
    assert not any(f in flags for f in sched) and "-march=native" in flags and flags[-2:] == ["-fPIC", "-shared"]


def test_the_batched_kernel_refuses_to_compile_under_fast_math(tmp_path):
    """Its lanes are IEEE operations in program order and its finite metric needs IEEE NaN/inf: -ffast-math
    would silently break both, so it is a compile error with a message."""
    import shutil as _shutil

    if _shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    src = generated_dir() / "nnstab_batch_smooth.c"
    p = subprocess.run(["gcc", "-std=c99", "-O0", "-ffast-math", "-I", str(generated_dir()), "-c", str(src),
                        "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert p.returncode != 0 and "build without -ffast-math" in p.stderr
