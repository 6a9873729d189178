# ruff: noqa: E501  (the C template below)
"""`nnstab bench`: measured speeds, written to a committed table (machine-dependent, dated).

Everything here is a measurement on the machine that runs it; nothing is asserted in tests.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from ..errors import UsageError
from ..model import lowering
from ..model.functions import NUMPY_FUNCS
from ..model.symbols import t as t_sym
from ..paths import generated_dir, verify_dir
from ..simulation import integrate
from ..simulation.design import load
from ..simulation.integrate import compiled, compiled_for, initial_state, param_vector, reference, simulate
from . import batched as batched_mod
from . import c_files, cbuild, templates

BENCH_C = "bench.c"  # template in codegen/templates/

C_RUNS = 7  # rounds of separate processes: this machine's slow phases can outlast one process's repeats
#: the C benchmark's builds (key -> options after -std=c99), run interleaved in the same rounds: their ratios
#: (-fPIC against not, -O3 against -O2) are measured under the same load
C_BUILDS = {"c_O2": "-O2", "c_O3_native": "-O3 -march=native", "c_O2_fPIC": "-O2 -fPIC",
            "c_O2_shipped": "-O2 -fPIC -fno-semantic-interposition"}


def _c_exe(opt: str, tmp: Path) -> Path:
    """The C benchmark (templates/bench.c and generated/'s scalar sources) built with ``-std=c99 opt``."""
    cc = cbuild.compiler()
    src = tmp / "bench.c"
    src.write_text(templates.render(BENCH_C))
    exe = tmp / f"bench-{len(list(tmp.glob('bench-*')))}"
    srcs = [str(p) for p in sorted(generated_dir().glob("nnstab*.c")) if not p.name.startswith("nnstab_batch")]
    p = subprocess.run([cc, "-std=c99", *opt.split(), "-I", str(generated_dir()), str(src), *srcs, "-lm", "-o",
                        str(exe)], capture_output=True, text=True)
    if p.returncode:
        raise UsageError(f"building the C benchmark failed: {cbuild.first_error(p, cc)}")
    return exe


def _c_benches(builds: dict[str, str], timers: dict, runs: int = C_RUNS) -> dict:
    """Run the C benchmark of every build in `builds` (key -> options) and the Python `timers` (key -> a function
    returning seconds) in the same `runs` rounds, in alternating order; the best of each over the rounds.

    Parameters
    ----------
    builds : dict
        Key -> compiler options of a build of templates/bench.c.
    timers : dict
        Key -> a function of no arguments returning a time (the best of its own repeats), timed once a round.
    runs : int
        Rounds.

    Returns
    -------
    dict
        Key -> for a build its best ``step_us``, ``raw_step_us``, ``control_us``, ``scenario_s`` and ``ops_ns``
        over the rounds, for a timer its best time.
    """
    with tempfile.TemporaryDirectory() as tmp:
        exes = {k: _c_exe(opt, Path(tmp)) for k, opt in builds.items()}
        got: dict[str, list] = {k: [] for k in [*builds, *timers]}
        order = list(got)
        for i in range(runs):
            for k in order if i % 2 == 0 else order[::-1]:
                if k in exes:
                    out = subprocess.run([str(exes[k])], capture_output=True, text=True, check=True).stdout
                    got[k].append(json.loads(out))
                else:
                    got[k].append(timers[k]())
    res: dict = {}
    for k in builds:
        runs_k = got[k]
        best = {q: min(r[q] for r in runs_k) for q in ("step_us", "raw_step_us", "control_us", "scenario_s")}
        best["ops_ns"] = [min(r["ops_ns"][i] for r in runs_k) for i in range(len(runs_k[0]["ops_ns"]))]
        res[k] = best
    res.update({k: min(got[k]) for k in timers})
    return res


REPEATS = 7


def _timeit(fn, n: int, repeats: int = REPEATS) -> float:
    """Seconds per call, the best of `repeats` runs of n calls (as in the C bench)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def run() -> dict:
    """Measure every benchmark row (C at -O2 and -O3 -march=native, the CasADi VM, the fair NumPy baseline,
    sampling and the certificate) and return the table as a dict; machine-dependent."""
    sc = load(verify_dir() / "designs" / "paper-smooth.toml")
    comp = compiled(sc.law, sc.n_hidden)
    x, p = initial_state(sc), param_vector(sc, "nn")
    res: dict = {"date": time.strftime("%Y-%m-%d"), "machine": _machine(), "versions": _versions()}
    res["c_flags"] = dict(C_BUILDS)
    res["law"] = sc.law
    m = comp.model
    rhs, rhs_default = (_numpy_rhs(m, p, scalar) for scalar in (True, False))

    def np_step(xx, tt=0.0, dt=1e-3, rhs=rhs):
        k1 = rhs(tt, xx)
        k2 = rhs(tt + dt / 2, xx + dt / 2 * k1)
        k3 = rhs(tt + dt / 2, xx + dt / 2 * k2)
        k4 = rhs(tt + dt, xx + dt * k3)
        return xx + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    near = np.concatenate([[1e-3, 0.0, 0.0], x[3:]])  # ‖e_p‖ < ε: g of (23c) off; e3 = 0: the series of sin x/x
    for tt, xx in ((0.0, x), (12.7, near)):  # the two printings compute the same numbers
        if not np.allclose(rhs(tt, xx), rhs_default(tt, xx), rtol=1e-13, atol=1e-15):
            raise RuntimeError("the NumPy baselines disagree")
    # the C builds and the NumPy baselines in the same rounds: the speed-up over NumPy is a ratio under one load
    c = _c_benches(C_BUILDS, {"numpy_step_us": lambda: 1e6 * _timeit(lambda: np_step(x), 100, 3),
                              "numpy_default_step_us": lambda: 1e6 * _timeit(lambda: np_step(x, rhs=rhs_default),
                                                                             100, 3)})
    res.update(c)
    res["c_isa"] = {k: isa(opt) for k, opt in C_BUILDS.items()}  # after the builds: a failing compiler says so there
    res["vm_call_us"] = 1e6 * _timeit(lambda: comp.step(x, 0.0, 1e-3, p), 2000)
    simulate(sc, "nn")  # builds the mapaccum function once
    res["vm_mapaccum_scenario_s"] = _timeit(lambda: simulate(sc, "nn"), 1)
    res["vm_mapaccum_step_us"] = 1e6 * res["vm_mapaccum_scenario_s"] / sc.n_steps
    from scipy.integrate import solve_ivp

    sol = solve_ivp(rhs, (0.0, 1.0), x, method="RK45", rtol=1e-8, atol=1e-10)
    res["scipy_1s_s"] = _timeit(lambda: solve_ivp(rhs, (0.0, 1.0), x, method="RK45", rtol=1e-8, atol=1e-10), 1)
    res["scipy_nfev"] = int(sol.nfev)
    res["scipy_rhs_us"] = 1e6 * res["scipy_1s_s"] / sol.nfev
    classes = c_files.op_classes(_step_fn(sc.law))
    costs = dict(zip(["add/sub", "mul", "div", "exp/log", "sin/cos", "sqrt"], res["c_O2"]["ops_ns"], strict=True))
    costs["sin/cos"] /= 2  # the loop does one sin and one cos
    costs["compare/select"] = costs["add/sub"]
    bound = sum(classes[k] * costs[k] for k in costs) / 1e3  # µs; memory ops counted as free
    res["op_costs_ns"] = costs
    res["op_classes"] = classes
    res["bound_us"] = bound
    res["batched"] = _batched(sc)
    from . import jax_bench

    if jax_bench.available():  # the optional bench extra
        res["jax"] = jax_bench.run()
    res["cvodes_reference"] = _reference_bench(sc)
    res.update(_verification())
    return res


REF_N_HIDDEN, REF_HORIZON, REF_REPEATS = 50, 3.0, 3  # the CVODES reference row: paper-smooth's first 3 s at N_h = 50


def _reference_bench(sc) -> dict:
    """The CVODES reference of the integration checks against the RK4 run it checks, in one process, on the first
    REF_HORIZON s of the scenario at N_h = REF_N_HIDDEN: RK4 warm (mapaccum built), the reference as the checks call
    it (integrator built and run); the best of REF_REPEATS each, the two interleaved (the ratio under one load)."""
    s = replace(sc, n_hidden=REF_N_HIDDEN, horizon=REF_HORIZON)
    compiled_for(s)  # lowering (seconds at N_h = 50), not timed
    tr = simulate(s, "nn")
    rk4, ref = [], []
    for _ in range(REF_REPEATS):
        rk4.append(_timed(lambda: simulate(s, "nn")))
        integrate._REFERENCE.clear()  # its integrators, kept for the next call: the checks build theirs once
        ref.append(_timed(lambda: reference(s, "nn", tr.t)))
    rk4_s, ref_s = min(rk4), min(ref)
    diff = float(np.abs(reference(s, "nn", tr.t)[:, :3] - tr.X[:, :3]).max())
    return {"n_hidden": s.n_hidden, "n_state": s.n_state, "horizon_s": s.horizon, "rk4_s": rk4_s,
            "reference_s": ref_s, "pose_max_abs": diff}


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


BATCH_ROBOTS = 64  # robots per timed call of the kernel: whole blocks (of 4 or 8), no tail
BATCH_SEGMENT_S = 4e-3  # each timed segment, of the scalar step and of the kernel alike, lasts about this long
BATCH_ROUNDS = 120  # rounds of segments, every variant once a round in alternating order; the best of each counts
ALL_CORES_ROBOTS, ALL_CORES_STEPS, ALL_CORES_REPEATS = 256, 2000, 15
#: the kernel as the studies built it before its block width depended on the target and GCC scheduled it
BEFORE_OPT = "-O3 -march=native -ffp-contract=off -fno-math-errno -fno-trapping-math -DNNSTAB_LANES=8"
UNSCHEDULED_OPT = batched_mod.NATIVE_OPT.replace(batched_mod.GCC_SCHEDULE, "").strip()
#: the batched builds timed: key -> (options, the class of scalar builds it is compared with, whether the metrics
#: are accumulated at every logged row as a study does, or only at the start and the end); the studies' build
#: and, beside it, what it was chosen against: other block widths, without GCC's scheduling, the build before
KERNELS = {"portable": (batched_mod.PORTABLE_OPT, "portable", True),
           "O3_native": (batched_mod.NATIVE_OPT, "native", True),
           "O3_native_step_only": (batched_mod.NATIVE_OPT, "native", False),
           "O3_native_unscheduled": (UNSCHEDULED_OPT, "native", True),
           "O3_native_lanes_8": (f"{batched_mod.NATIVE_OPT} -DNNSTAB_LANES=8", "native", True),
           "O3_native_lanes_16": (f"{batched_mod.NATIVE_OPT} -DNNSTAB_LANES=16", "native", True),
           "O3_native_before": (BEFORE_OPT, "native", True)}
#: the scalar generated step's builds of each class; the fastest one is the baseline of that class's kernels
SCALAR_OPTS = {"portable": ("-O2", "-O3", batched_mod.PORTABLE_OPT),
               "native": ("-O2 -march=native", "-O3 -march=native", batched_mod.NATIVE_OPT)}

#: n steps of the scalar generated function, for timing it in this process beside the batched kernel
_SCALAR_LOOP = """#include <string.h>
#include "nnstab_step_@{law}.h"
void nnstab_bench_scalar(long n, double *x, const double *p, double dt)
{
  static double w[100000];
  casadi_int iw[16];
  double y[@{nx}], tk;
  const double *arg[4];
  double *res[1];
  long k;
  for (k = 0; k < n; ++k) {
    tk = dt * (double)k; arg[0] = x; arg[1] = &tk; arg[2] = &dt; arg[3] = p; res[0] = y;
    nnstab_step_@{law}(arg, res, iw, w, 0);
    memcpy(x, y, sizeof y);
  }
}
"""


def _scalar_flags(opt: str) -> list[str]:
    """The compiler flags of the scalar step's library built with `opt` (as a shared library, with
    -fno-semantic-interposition: as fast as without -fPIC, see the shipped-flags rows)."""
    cc = cbuild.compiler()
    keep = [f for f in batched_mod.compile_flags(opt, cc) if f not in ("-Wall", "-Wextra", "-Werror", "-pedantic")]
    return [*keep[:-1], "-fno-semantic-interposition", keep[-1]]


def _scalar_library(law: str, opt: str, nx: int, tmp: Path):
    """The generated scalar step nnstab_step_<law> and a loop over it (nnstab_bench_scalar), built with `opt`
    (:func:`_scalar_flags`) as a shared library, and loaded."""
    import ctypes

    cc = cbuild.compiler()
    src = tmp / "scalar_loop.c"
    src.write_text(templates.CTemplate(_SCALAR_LOOP).substitute(law=law, nx=nx))
    so = tmp / f"libscalar-{len(list(tmp.glob('libscalar-*')))}.so"
    p = subprocess.run([cc, *_scalar_flags(opt), "-I", str(generated_dir()), str(src),
                        str(generated_dir() / f"nnstab_step_{law}.c"), "-lm", "-o", str(so)],
                       capture_output=True, text=True)
    if p.returncode:
        raise UsageError(f"building the C benchmark failed: {cbuild.first_error(p, cc)}")
    lib = ctypes.CDLL(str(so))
    dp = ctypes.POINTER(ctypes.c_double)
    lib.nnstab_bench_scalar.argtypes = [ctypes.c_long, dp, dp, ctypes.c_double]
    return lib


def time_scalar(lib, x0: np.ndarray, p: np.ndarray, dt: float, n: int) -> tuple[float, np.ndarray]:
    """n steps of the scalar step from x0, timed.

    Every call starts from x0 itself: the loop steps a copy in place (`np.ascontiguousarray` of a contiguous
    float array would be x0, which then advanced on every repeat).

    Parameters
    ----------
    lib : ctypes.CDLL
        A library of :func:`_scalar_library`.
    x0, p : numpy.ndarray
        The start state and the parameters.
    dt : float
        The step.
    n : int
        Steps.

    Returns
    -------
    seconds : float
        Wall time of the n steps.
    x : numpy.ndarray
        The state after them.
    """
    x = np.array(x0, dtype=float, copy=True)
    pp = np.ascontiguousarray(p, dtype=float)
    t0 = time.perf_counter()
    lib.nnstab_bench_scalar(n, batched_mod._ptr(x), batched_mod._ptr(pp), dt)
    return time.perf_counter() - t0, x


def _interleaved(segments: dict, rounds: int) -> dict[str, float]:
    """The best time per unit of each segment over `rounds` rounds (each segment once a round, the order
    reversed every other round, so that none always runs after another).

    Parameters
    ----------
    segments : dict
        Key -> (function of no arguments returning seconds, units it does).
    rounds : int
        Rounds.

    Returns
    -------
    dict
        Key -> the best seconds per unit.
    """
    best = {k: float("inf") for k in segments}
    order = list(segments)
    for i in range(rounds):
        for k in order if i % 2 == 0 else order[::-1]:
            fn, units = segments[k]
            best[k] = min(best[k], fn() / units)
    return best


def _batched(sc) -> dict:
    """The batched kernel per core against the scalar generated step, in this process.

    Every build of :data:`KERNELS` (one thread, :data:`BATCH_ROBOTS` robots, metrics accumulated) and of
    :data:`SCALAR_OPTS` runs in segments of about :data:`BATCH_SEGMENT_S` (the same for all: on a loaded
    machine a short segment is likelier to run undisturbed than a long one), all interleaved over
    :data:`BATCH_ROUNDS` rounds; the best segment of each counts, and a kernel's ratio is against the fastest
    scalar build of its class.  Then the default build on all cores (one thread per core), as a study runs it.

    Returns
    -------
    dict
        The measurements, the flags and block widths of the builds (bench.json's ``batched``).
    """
    from concurrent.futures import ThreadPoolExecutor

    x0, p = initial_state(sc), param_vector(sc, "nn")
    eps = sc.param_values()["eps"]
    n_rob = BATCH_ROBOTS
    X, P = np.tile(x0, (n_rob, 1)), np.tile(p, (n_rob, 1))
    xt, pt = np.ascontiguousarray(X.T), np.ascontiguousarray(P.T)
    metrics = np.empty((len(batched_mod.METRICS), n_rob))
    cc = cbuild.compiler()
    out: dict = {"robots": n_rob, "segment_s": BATCH_SEGMENT_S, "rounds": BATCH_ROUNDS, "kernels": {}, "scalar": {}}
    with tempfile.TemporaryDirectory() as tmp:
        scalar = {(cls, opt): _scalar_library(sc.law, opt, len(x0), Path(tmp)) for cls, opts in SCALAR_OPTS.items()
                  for opt in opts}
        kernels = {k: batched_mod.library(sc.law, opt) for k, (opt, _, _) in KERNELS.items()}

        def kernel_segment(lib, steps, every_row):
            fn = getattr(lib, f"nnstab_batch_simulate_{sc.law}")
            n_logs, log_every = (steps // sc.log_every, sc.log_every) if every_row else (1, steps)

            def run():
                t0 = time.perf_counter()
                rc = fn(n_rob, batched_mod._ptr(xt), batched_mod._ptr(pt), n_rob, sc.dt, n_logs, log_every, eps,
                        batched_mod._ptr(metrics), None)
                dt = time.perf_counter() - t0
                if rc:
                    raise RuntimeError(f"nnstab_batch_simulate_{sc.law} returned {rc}")
                return dt
            return run

        segments = {}
        for key, lib in scalar.items():  # calibrated: about BATCH_SEGMENT_S each, from the best of 5 shorter runs
            per = min(time_scalar(lib, x0, p, sc.dt, 500)[0] for _ in range(5)) / 500
            n = max(100, round(BATCH_SEGMENT_S / per))
            segments[key] = (lambda lib=lib, n=n: time_scalar(lib, x0, p, sc.dt, n)[0], n)
        for key, lib in kernels.items():
            every_row, calib = KERNELS[key][2], 5 * sc.log_every
            per = min(kernel_segment(lib, calib, every_row)() for _ in range(5)) / (n_rob * calib)
            steps = sc.log_every * max(1, round(BATCH_SEGMENT_S / per / n_rob / sc.log_every))
            segments[key] = (kernel_segment(lib, steps, every_row), n_rob * steps)
        best = _interleaved(segments, BATCH_ROUNDS)
    for (cls, opt), _ in scalar.items():
        out["scalar"].setdefault(cls, {})[opt] = {"step_us": 1e6 * best[(cls, opt)],
                                                  "flags": " ".join(_scalar_flags(opt)),
                                                  "isa": isa(opt), "steps": segments[(cls, opt)][1],
                                                  "segment_s": best[(cls, opt)] * segments[(cls, opt)][1]}
    for key, (opt, cls, every_row) in KERNELS.items():
        out["kernels"][key] = {"opt": opt, "class": cls, "flags": " ".join(batched_mod.compile_flags(opt, cc)),
                               "isa": isa(opt), "lanes": batched_mod.lanes(opt), "metrics_every_row": every_row,
                               "robot_step_us": 1e6 * best[key], "steps": segments[key][1] // n_rob,
                               "segment_s": best[key] * segments[key][1]}
    lib = batched_mod.library(sc.law)
    n_threads = os.cpu_count() or 1
    per = ALL_CORES_ROBOTS // n_threads
    XA, PA = np.tile(x0, (ALL_CORES_ROBOTS, 1)), np.tile(p, (ALL_CORES_ROBOTS, 1))
    best_all = float("inf")
    for _ in range(ALL_CORES_REPEATS):
        t0 = time.perf_counter()
        with ThreadPoolExecutor(n_threads) as pool:
            list(pool.map(lambda i: batched_mod.simulate_many(sc.law, XA[i * per:(i + 1) * per],
                                                              PA[i * per:(i + 1) * per], sc.dt,
                                                              ALL_CORES_STEPS // 10, 10, eps, lib=lib),
                          range(n_threads)))
        best_all = min(best_all, time.perf_counter() - t0)
    out["all_cores_robot_steps_per_s"] = per * n_threads * ALL_CORES_STEPS / best_all
    out["threads"] = n_threads
    return out


def isa(opt: str) -> str:
    """The widest x86 vector ISA the compiler targets with the options `opt` (its predefined macros).

    Parameters
    ----------
    opt : str
        Compiler options.

    Returns
    -------
    str
        ``AVX-512F``, ``AVX2``, ``AVX``, ``SSE2``, or ``no x86 SIMD`` (another architecture).
    """
    m = batched_mod._predefined(cbuild.compiler(), opt)
    for macro, name in (("__AVX512F__", "AVX-512F"), ("__AVX2__", "AVX2"), ("__AVX__", "AVX"), ("__SSE2__", "SSE2")):
        if macro in m:
            return name
    return "no x86 SIMD"


class _ScalarNumPyPrinter(NumPyPrinter):
    """NumPy code for one state at a time: Piecewise as `a if c else b` (np.select costs
    ~9 µs a call on a scalar), comparisons as Python's."""

    _print_Piecewise = PythonCodePrinter._print_Piecewise
    _print_Relational = PythonCodePrinter._print_Relational


def _scalar_sinc(f):
    """sin x / x and its derivatives for a scalar, from the lowering's own formulas."""
    series, quotient = lowering.SINC_FAMILY[f]
    return lambda x: quotient(x, x, np.sin(x), np.cos(x)) if abs(x) >= lowering.SINC_SWITCH else series(x)


def _numpy_rhs(m, p: np.ndarray, scalar: bool):
    """Plain NumPy on the straight-line program (stages and CSE) that the C is lowered from.
    scalar=False: SymPy's default NumPy printing (np.select, the checkers' array helpers);
    scalar=True: the same program printed for one state, which is what a person would write."""
    args = [m.state, [t_sym], m.params]
    cse = lambda exprs: lowering.program(exprs, m.stages)  # noqa: E731
    if scalar:
        funcs = {f.__name__: _scalar_sinc(f) for f in lowering.SINC_FAMILY}
        printer = _ScalarNumPyPrinter({"fully_qualified_modules": False, "inline": True,
                                       "allow_unknown_functions": True, "user_functions": {k: k for k in funcs}})
        f = sp.lambdify(args, list(m.rhs), modules=[funcs, "numpy"], cse=cse, printer=printer)
    else:
        f = sp.lambdify(args, list(m.rhs), modules=[NUMPY_FUNCS, "numpy"], cse=cse)

    def rhs(tt, xx):
        return np.array(f(xx, [tt], p), dtype=float)

    return rhs


def _step_fn(law: str) -> ca.Function:
    return compiled(law, 10).step


#: the certificate's targets of issue 23 in the claim language (gains and Lemma 3 constants of the default campaign)
BENCH_CLAIMS = {
    "54_ranged": {"id": "bench.54-ranged", "margin": "-terms_54", "premise": "k1 >= k2/4 + 0.001",
                  "homogeneous": ["e1", "e3", "e4", "e5"],
                  "variables": {"e1": [-1, 1], "e3": [-1, 1], "e4": [-1, 1], "e5": [-1, 1]},
                  "parameters": {"k1": [0.1, 10], "k2": [0.1, 10], "k3": 4}},
    "54_k3_eighth": {"id": "bench.54-k3-eighth", "margin": "-terms_54", "premise": ["k1 > k2/4", "k3 > 1/8"],
                     "homogeneous": ["e1", "e3", "e4", "e5"],
                     "variables": {"e1": [-1, 1], "e3": [-1, 1], "e4": [-1, 1], "e5": [-1, 1]},
                     "parameters": {"k1": [0.1, 10], "k2": [0.1, 10], "k3": [0.01, 10]}},
    "56": {"id": "bench.56", "margin": "brace_55", "premise": "r_c > b_c",
           "variables": {"r_c": [0, "10*b_c"], "z": [0, "3*b_z"]}},
    "56_ge": {"id": "bench.56-ge", "margin": "brace_55 >= 0", "premise": "r_c >= b_c",
              "variables": {"r_c": [0, "10*b_c"], "z": [0, "3*b_z"]}},
}
ONE_CLAIM_CAMPAIGN = """name = "one-claim"
seed = 0
samples = 100000
mutants = false

[[claim]]
id = "one"
margin = "x**2 - x*y + y**2 + 1/10"
variables = { x = [-1, 1], y = [-1, 1] }
"""


def _verification() -> dict:
    from ..verification import lyapunov_claims as lc
    from ..verification.methods import certificate, sampling

    out = _one_claim_campaign()  # first: before this process holds 10^7 samples
    claim = lc.claim_67({"k1": 10.0, "k2": 5.0, "k3": 4.0})
    r = sampling(claim, 10_000_000, 0)
    out["sampling_67_evals_per_s"] = r.samples / r.seconds
    c = certificate(claim)
    out["certificate_67_s"], out["certificate_67_boxes"] = c.seconds, c.samples
    out.update(_certificate_targets())
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "verify", "--out", tempfile.mkdtemp()],
                       capture_output=True, text=True,
                       cwd=verify_dir().parent)
    out["default_campaign_s"] = time.perf_counter() - t0
    out["default_campaign_exit"] = p.returncode
    return out


def _certificate_targets() -> dict:
    """The certificate on issue 23's targets: each verdict, technique and time (the CPU time of the certificate
    alone, after a warm-up run of SymPy's derivations), and the soundness corpus counted."""
    from ..verification import claim_language, soundness_corpus
    from ..verification import methods as vm

    values = {"k1": 10.0, "k2": 5.0, "k3": 4.0, "K4min": 25.0, "C0": 2.0, "C1": 1.0, "kappa": 0.1, "Z_M": 10.0}
    out: dict = {}
    for key, table in BENCH_CLAIMS.items():
        claim = claim_language.build(table, values, "bench")
        points = []
        if key == "54_k3_eighth":  # the certificate given the other methods' counterexamples, as verify() does
            rs = vm.verify(claim, 100_000, 0, methods=("sampling", "falsification"))
            points = [r.extra.get("counterexample_point") for r in rs if r.extra.get("counterexample_point")]
        t0 = time.process_time()
        r = vm.certificate(claim, points=points)
        out[f"cert_{key}"] = {"verdict": r.verdict, "technique": r.technique, "s": time.process_time() - t0,
                              "worst_margin": r.worst_margin}
    poly = next(c for c in soundness_corpus.corpus() if c.id == "cert.sos6").claim()
    t0 = time.process_time()
    r = vm.certificate(poly)
    out["cert_poly6"] = {"verdict": r.verdict, "technique": r.technique, "s": time.process_time() - t0,
                         "terms": len(poly.margin.args)}
    t0 = time.process_time()
    out["corpus"] = soundness_corpus.tally()
    out["corpus"]["s"] = time.process_time() - t0
    return out


#: what each fresh process of the one-claim bench inherits from none of its caches
_CACHE_ENV = ("NNSTAB_CACHE_DIR", "NNSTAB_NO_CACHE", "PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")


def _one_claim_campaign(runs: int = 5) -> dict:
    """Wall seconds of `nnstab verify` on :data:`ONE_CLAIM_CAMPAIGN`, each run a fresh process, the median of `runs`:

    - ``one_claim_campaign_s`` (warm): the bench's own derivation cache holds what one run before wrote (margins.png
      and the certificate's sign proof: :mod:`nnstab_sym.verification.figure_cache`, :func:`~nnstab_sym.cache.memo`),
      and Python's bytecode of every module is cached (in a PYTHONPYCACHEPREFIX of the bench's, written by that run:
      as an installed package has it);
    - ``one_claim_campaign_cold_s``: an empty derivation cache each run (matplotlib imported and the figure drawn,
      the sign proof derived), the bytecode cached;
    - ``one_claim_campaign_env``: warm derivation cache, the environment's own bytecode setting (its ``s``, and
      ``no_bytecode``: PYTHONDONTWRITEBYTECODE set, so nnstab-sym's modules are compiled in every process unless
      their ``__pycache__`` exists)."""
    where = Path(tempfile.mkdtemp())
    (where / "one.toml").write_text(ONE_CLAIM_CAMPAIGN)
    plain = {k: v for k, v in os.environ.items() if k not in _CACHE_ENV}
    bytecode = dict(plain, PYTHONPYCACHEPREFIX=str(where / "pycache"))

    def wall(env: dict) -> float:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "nnstab_sym", "verify", str(where / "one.toml"), "--out",
                            str(where / "out")], capture_output=True, text=True, cwd=verify_dir().parent, env=env)
        seconds = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(f"the one-claim campaign exited {p.returncode}: {p.stderr.strip()[-300:]}")
        return seconds

    warm = dict(bytecode, NNSTAB_CACHE_DIR=str(where / "cache"))
    wall(warm)  # fills the derivation cache and the bytecode prefix
    out = {"one_claim_campaign_s": float(np.median([wall(warm) for _ in range(runs)])),
           "one_claim_campaign_cold_s": float(np.median([wall(dict(bytecode, NNSTAB_CACHE_DIR=str(where / f"cold{i}")))
                                                         for i in range(runs)]))}
    inherited = {k: v for k, v in os.environ.items() if k not in ("NNSTAB_CACHE_DIR", "NNSTAB_NO_CACHE")}
    out["one_claim_campaign_env"] = {
        "s": float(np.median([wall(dict(inherited, NNSTAB_CACHE_DIR=str(where / "cache"))) for _ in range(runs)])),
        "no_bytecode": bool(os.environ.get("PYTHONDONTWRITEBYTECODE"))}
    return out


def verifier_only(previous: dict) -> dict:
    """`nnstab bench --only verifier`: the verifier's rows measured again, every other row kept from `previous` (the
    committed bench.json); the date and machine are this run's."""
    r = dict(previous)
    r.update(_verification())
    r["verifier_date"] = time.strftime("%Y-%m-%d")
    r["verifier_machine"] = _machine()
    return r


#: /proc/cpuinfo flags reported in bench.md (the vector ISA levels)
ISA_FLAGS = (("sse2", "SSE2"), ("avx", "AVX"), ("avx2", "AVX2"), ("fma", "FMA"), ("avx512f", "AVX-512F"))


def cpu_info(text: str) -> dict:
    """The first processor of a /proc/cpuinfo text: its model name, vendor, family, model, stepping and which of
    the vector ISA levels of :data:`ISA_FLAGS` its flags list.

    Parameters
    ----------
    text : str
        The contents of /proc/cpuinfo (Linux).

    Returns
    -------
    dict
        ``model_name``, ``vendor``, ``family``, ``model``, ``stepping`` (``"?"`` when absent) and ``isa``
        (flag -> present), empty when the text lists no flags.
    """
    fields: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if fields:
                break  # the first processor only
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    flags = set(fields.get("flags", "").split())
    return {"model_name": fields.get("model name", "?"), "vendor": fields.get("vendor_id", "?"),
            "family": fields.get("cpu family", "?"), "model": fields.get("model", "?"),
            "stepping": fields.get("stepping", "?"), "isa": {f: f in flags for f, _ in ISA_FLAGS} if flags else {}}


def _march_native(cc: str) -> str:
    """What ``-march=native`` means to the compiler `cc` here (GCC's ``-Q --help=target``), or ``"?"``."""
    p = subprocess.run([cc, "-march=native", "-Q", "--help=target"], capture_output=True, text=True)
    for line in p.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == "-march=":
            return parts[1]
    return "?"


def _machine() -> dict:
    """The CPU (/proc/cpuinfo where there is one), its cores and system, and -march=native's target."""
    try:
        info = cpu_info(Path("/proc/cpuinfo").read_text())
    except OSError:
        info = cpu_info("")
    return dict(info, cores=os.cpu_count(), system=f"{platform.system()} {platform.machine()}",
                compiler=cbuild.compiler(), march_native=_march_native(cbuild.compiler()))


def machine_text(m: dict | str) -> str:
    """bench.md's description of the machine (:func:`_machine`'s dict; a bench.json from before has a string).

    Parameters
    ----------
    m : dict or str
        The ``machine`` entry of bench.json.

    Returns
    -------
    str
        Model name, vendor, family, model and stepping, cores, system, the vector ISA levels present and
        absent, and what -march=native means to the compiler.
    """
    if isinstance(m, str):
        return m
    out = (f"{m['model_name']} ({m['vendor']}, family {m['family']}, model {m['model']}, stepping {m['stepping']}), "
           f"{m['cores']} cores, {m['system']}")
    if m["isa"]:
        names = dict(ISA_FLAGS)
        have = [names[f] for f, on in m["isa"].items() if on]
        lack = [names[f] for f, on in m["isa"].items() if not on]
        out += f"; vector ISA (/proc/cpuinfo): {', '.join(have) or 'none'} present"
        out += f", {', '.join(lack)} absent" if lack else ""
    return out + f"; `{m['compiler']} -march=native` targets {m['march_native']}"


def _versions() -> str:
    import flint
    import scipy

    gcc = subprocess.run([cbuild.compiler(), "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return (f"Python {platform.python_version()}, CasADi {ca.__version__}, NumPy {np.__version__}, SciPy "
            f"{scipy.__version__}, SymPy {sp.__version__}, python-flint {flint.__version__}, {gcc}")


TARGET_RATIO = 4.0  # the batched kernel per core against the scalar generated step (issue 22)
KERNEL_LABELS = {"portable": "portable flags (no -march)", "O3_native": "-O3 -march=native, the studies' build",
                 "O3_native_step_only": "the studies' build without the metrics (logged at the start and the end "
                                        "only)",
                 "O3_native_unscheduled": "the studies' build without GCC's scheduling",
                 "O3_native_lanes_8": "the studies' build at 8 robots per block",
                 "O3_native_lanes_16": "the studies' build at 16 robots per block (more in flight per call)",
                 "O3_native_before": "-O3 -march=native, 8 robots per block, without GCC's scheduling (the studies' "
                                     "build before)"}
#: what a vector register holds and how many there are, per ISA (x86-64; for the explanation of a missed target)
ISA_REGISTERS = {"SSE2": (2, 16), "AVX": (4, 16), "AVX2": (4, 16), "AVX-512F": (8, 32)}


def _c_build(r: dict, key: str) -> str:
    """The build column of a row of the C benchmark: its flags and the vector ISA they target."""
    return f"`-std=c99 {r['c_flags'][key]}` ({r['c_isa'][key]})"


def _batched_rows(r: dict) -> list[tuple[str, str, str, str]]:
    """Rows of the shipped build flags, of the batched kernel against the scalar step, of the kernel on all cores,
    and JAX's."""
    pic, shipped, o2 = r["c_O2_fPIC"]["raw_step_us"], r["c_O2_shipped"]["raw_step_us"], r["c_O2"]["raw_step_us"]
    rows = [("generated C, -O2 -fPIC (the shipped build before): one RK4 step", f"{pic:.3g} µs",
             f"{pic / o2:.2f}× the -O2 step without -fPIC (interleaved runs)", _c_build(r, "c_O2_fPIC")),
            ("generated C, the shipped Makefile/CMake build: one RK4 step", f"{shipped:.3g} µs",
             f"{shipped / o2:.2f}× the -O2 step without -fPIC (interleaved runs)", _c_build(r, "c_O2_shipped"))]
    b = r["batched"]
    for cls, opts in b["scalar"].items():
        best = min(opts, key=lambda o: opts[o]["step_us"])
        others = "; ".join(f"`{o}` {v['step_us']:.3g} µs" for o, v in opts.items() if o != best)
        rows.append((f"scalar generated step (nnstab_step_{r.get('law', 'smooth')}), the {cls} builds, timed in the "
                     "kernel's rounds: one step", f"{opts[best]['step_us']:.3g} µs",
                     f"the fastest of the class, the baseline of the rows below; {others}",
                     f"`{opts[best]['flags']}` ({opts[best]['isa']})"))
    for key, k in b["kernels"].items():
        opts = b["scalar"][k["class"]]
        best = min(opts, key=lambda o: opts[o]["step_us"])
        us, base = k["robot_step_us"], opts[best]["step_us"]
        ratio = base / us
        verdict = ""
        if key == "O3_native":
            verdict = f"target ≥ {TARGET_RATIO:g}×: {'met' if ratio >= TARGET_RATIO else 'not met'}; "
            if ratio < TARGET_RATIO and k["isa"] in ISA_REGISTERS:
                doubles, regs = ISA_REGISTERS[k["isa"]]
                verdict += (f"on {k['isa']} a vector register holds {doubles} doubles and there are {regs} of them "
                            "(AVX-512F: 8 and 32); the rows below are the alternatives, timed in the same rounds; ")
        rows.append((f"batched C, {KERNEL_LABELS.get(key, key)}: one robot-step, one core ({k['lanes']} robots per "
                     "block, metrics in the kernel)", f"{us:.3g} µs",
                     f"{1e6 / us:.3g} robot-steps/s per core; {ratio:.2f}× the scalar step ({base:.3g} µs at "
                     f"`{best}`); {verdict}the best of {b['rounds']} interleaved segments of {b['robots']} robots × "
                     f"{k['steps']} steps ({1e3 * k['segment_s']:.2g} ms; the scalar's {1e3 * opts[best]['segment_s']:.2g} "
                     "ms)", f"`{k['flags']}` ({k['isa']})"))
    rate = b["all_cores_robot_steps_per_s"]
    rows.append((f"batched C, the studies' build, on {b['threads']} threads ({ALL_CORES_ROBOTS} robots)",
                 f"{rate:.3g} robot-steps/s", f"at this rate 10 000 runs of 30 s at 1 ms (3e8 robot-steps) take "
                 f"{3e8 / rate:.3g} s (target < 90 s; extrapolated, not a run)",
                 f"`{b['kernels']['O3_native']['flags']}`"))
    from . import jax_bench

    rows += jax_bench.rows(r)  # "not measured" without JAX
    return rows


def _certificate_rows(r: dict) -> list[tuple[str, str, str, str]]:
    """The rows of issue 23's certificate targets ("not measured" in a table from before them)."""
    if "cert_54_ranged" not in r:
        return [("certificate targets of issue 23", "not measured", "rerun `nnstab bench --only verifier`", "—")]

    def cert(key: str, what: str, target: str) -> tuple[str, str, str, str]:
        c = r[key]
        return (f"certificate of {what}", f"{c['s']:.3g} s",
                f"{c['verdict']} ({c['technique']}){'; ' + target if target else ''}", "—")

    c54 = r["cert_54_k3_eighth"]
    k = r["corpus"]
    rows = [
        cert("cert_54_ranged", "(54) over ranged gains k1, k2 ∈ [0.1, 10], k1 ≥ k2/4 + 1e-3, k3 = 4, for e ≠ 0 "
             "(`homogeneous = [\"e1\", \"e3\", \"e4\", \"e5\"]`)", "target < 10 s"),
        cert("cert_54_k3_eighth", "the (54) variant k1 > k2/4, k3 > 1/8 (gains ranged), given sampling's and "
             "falsification's counterexamples", f"margin {c54['worst_margin']:.3g} in Arb at the exact point"),
        cert("cert_56", "(56): brace of (55) > 0 where ‖e_c‖ > b_c", ""),
        cert("cert_56_ge", "(56) in its `>=` form", ""),
        cert("cert_poly6", f"a true 6-variable degree-4 polynomial written expanded ({r['cert_poly6']['terms']} "
             "terms; corpus case cert.sos6)", "target < 10 s"),
        (f"soundness corpus ({k['claims']} claims of known truth, tests/verification/test_soundness_corpus.py), the "
         "certificate's verdicts", f"{k['holds']} sound holds, {k['fails']} sound fails, {k['undecided']} undecided, "
         f"{k['undefined']} undefined", f"{k['broken']} wrong verdicts; the whole corpus through the three methods "
         f"in {k['s']:.3g} s of CPU", "—"),
        ("one-claim campaign (`nnstab verify`, a fresh process), wall", f"{r['one_claim_campaign_s']:.3g} s",
         _one_claim_note(r), "—"),
    ]
    return rows


def _one_claim_note(r: dict) -> str:
    """The one-claim row's note: what warm means, and the cold and the environment's figures when measured."""
    if "one_claim_campaign_cold_s" not in r:  # a table from before the warm/cold split
        return "the median of 5 (target < 1.5 s)"
    env = r["one_claim_campaign_env"]
    return (f"the median of 5, warm: the cache holds what a run before wrote (margins.png, the sign proof) and Python's "
            f"bytecode is cached (target < 1.5 s); cold, an empty cache: {r['one_claim_campaign_cold_s']:.3g} s; warm "
            f"in this environment's bytecode setting"
            + (" (PYTHONDONTWRITEBYTECODE=1: nnstab-sym compiled in every process)" if env["no_bytecode"] else "")
            + f": {env['s']:.3g} s")


def markdown(r: dict) -> str:
    """The committed bench table (``verify/bench/bench.md``) rendered from :func:`run`'s dict."""
    o2, o3 = r["c_O2"], r["c_O3_native"]
    ratio, ratio3 = r["numpy_step_us"] / o2["raw_step_us"], r["numpy_step_us"] / o3["raw_step_us"]
    ratio_api = r["numpy_step_us"] / o2["step_us"]
    n_instr = sum(r["op_classes"].values())
    b2, b3, none = _c_build(r, "c_O2"), _c_build(r, "c_O3_native"), "—"
    rows = [
        ("generated C, -O2: one RK4 step of the 98-state loop (the generated function)", f"{o2['raw_step_us']:.3g} µs",
         f"{1e6 / o2['raw_step_us']:.3g} steps/s", b2),
        ("generated C, -O3 -march=native: one RK4 step (the generated function)", f"{o3['raw_step_us']:.3g} µs",
         f"{1e6 / o3['raw_step_us']:.3g} steps/s", b3),
        ("generated C, -O2: one RK4 step through `nnstab_step`", f"{o2['step_us']:.3g} µs",
         "the API: finiteness checks on the 132 inputs and 98 outputs, a copy", b2),
        ("generated C, -O3 -march=native: one RK4 step through `nnstab_step`", f"{o3['step_us']:.3g} µs", "", b3),
        ("generated C, -O2: one controller call", f"{o2['control_us']:.3g} µs", "", b2),
        ("generated C, -O3 -march=native: one controller call", f"{o3['control_us']:.3g} µs", "", b3),
        ("CasADi VM called from Python, one step", f"{r['vm_call_us']:.3g} µs", "", none),
        ("CasADi VM in mapaccum (no Python loop), per step", f"{r['vm_mapaccum_step_us']:.3g} µs", "", none),
        ("plain NumPy (RK4 on the right-hand side's program, lambdified for one state), one step",
         f"{r['numpy_step_us']:.3g} µs", "the baseline of the speed-up below (timed in the C runs' rounds)", none),
        ("the same with SymPy's default NumPy printing, one step", f"{r['numpy_default_step_us']:.3g} µs",
         "np.select for Piecewise and array helpers for sin x/x: a slower baseline, not used for the target", none),
        ("SciPy solve_ivp RK45 on the same right-hand side, per evaluation", f"{r['scipy_rhs_us']:.3g} µs",
         f"1 s of simulated time: {r['scipy_1s_s']:.3g} s, {r['scipy_nfev']} evaluations", none),
        ("30 s paper scenario (30 000 steps), generated C -O2", f"{o2['scenario_s']:.3g} s", "target < 0.2 s", b2),
        ("30 s paper scenario, generated C -O3 -march=native", f"{o3['scenario_s']:.3g} s", "", b3),
        ("30 s paper scenario, CasADi VM (mapaccum)", f"{r['vm_mapaccum_scenario_s']:.3g} s", "", none),
        ("per-op bound for one step (op histogram × measured op costs)", f"{r['bound_us']:.3g} µs",
         f"C -O2 at {100 * r['bound_us'] / o2['raw_step_us']:.0f}% of the bound (target ≥ 50%)", b2),
        ("speed-up of the generated step over plain NumPy", f"{ratio:.0f}× (-O2), {ratio3:.0f}× (-O3 -march=native)",
         f"target ≥ 300×; through the checked API at -O2: {ratio_api:.0f}×", f"{b2}, {b3}"),
        ("time per SX instruction of the step (plain NumPy / C -O2)",
         f"{1e3 * r['numpy_step_us'] / n_instr:.3g} ns / {1e3 * o2['raw_step_us'] / n_instr:.3g} ns",
         f"{n_instr} instructions; the same computation in both", b2),
        ("sampling (62)–(67), evaluations per second, one core", f"{r['sampling_67_evals_per_s']:.3g}",
         "target ≥ 1e7", none),
        ("certificate of (67), Arb branch and bound", f"{r['certificate_67_s']:.3g} s",
         f"{r['certificate_67_boxes']} boxes (4-D faces; target < 60 s)", none),
        ("default campaign (`nnstab verify`)", f"{r['default_campaign_s']:.3g} s",
         f"exit {r['default_campaign_exit']} (target < 120 s)", none),
    ]
    rows += _certificate_rows(r)
    rows += _batched_rows(r)
    c = r["cvodes_reference"]
    rows.append((f"CVODES reference of the integration checks against the RK4 run (CasADi VM), "
                 f"N_h = {c['n_hidden']} ({c['n_state']} states), first {c['horizon_s']:g} s of the paper scenario",
                 f"{c['reference_s']:.3g} s vs {c['rk4_s']:.3g} s",
                 f"{c['reference_s'] / c['rk4_s']:.2g}× the RK4 run (target ≤ 5×; CVODES built and run as a check calls it, "
                 f"RK4 warm, interleaved); pose difference "
                 f"{c['pose_max_abs']:.2g} m", none))
    ops = ", ".join(f"{k} {v:.3g} ns" for k, v in r["op_costs_ns"].items())
    verifier = "" if "verifier_date" not in r else (
        f" The verifier's rows (sampling, certificates, corpus, campaigns) were measured again by `nnstab bench --only "
        f"verifier` on {r['verifier_date']}: {machine_text(r['verifier_machine'])}.")
    out = ["# Benchmarks", "", f"Measured by `nnstab bench` on {r['date']}: {machine_text(r['machine'])}; "
           f"{r['versions']}. These are measurements on that machine, not results a test checks; rerun "
           "`nnstab bench` to refresh. A ratio is of times measured in the same rounds, interleaved, the best of "
           "each; the build column gives a row's compiler flags and the vector ISA they target." + verifier,
           "", "| what | measured | note | build |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    out += ["", f"Op costs (throughput, -O2): {ops}. Op classes of the step: "
            + ", ".join(f"{k} {v}" for k, v in r["op_classes"].items()) + ".", ""]
    return "\n".join(out)
