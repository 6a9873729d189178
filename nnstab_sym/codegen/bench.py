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
from ..simulation.integrate import compiled, compiled_for, initial_state, param_vector, reference, simulate
from ..simulation.scenario import load
from . import cbuild, templates
from . import generate as codegen

BENCH_C = "bench.c"  # template in codegen/templates/



C_RUNS = 5  # separate processes: this machine's slow phases can outlast one process's repeats


def _c_bench(opt: str) -> dict:
    cc = cbuild.compiler()
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "bench.c"
        src.write_text(templates.render(BENCH_C))
        exe = Path(tmp) / "bench"
        srcs = [str(p) for p in sorted(generated_dir().glob("nnstab*.c")) if not p.name.startswith("nnstab_batch")]
        p = subprocess.run([cc, "-std=c99", *opt.split(), "-I", str(generated_dir()), str(src), *srcs, "-lm", "-o",
                            str(exe)], capture_output=True, text=True)
        if p.returncode:
            raise UsageError(f"building the C benchmark failed: {cbuild.first_error(p, cc)}")
        runs = [json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
                for _ in range(C_RUNS)]
    best = {k: min(r[k] for r in runs) for k in ("step_us", "raw_step_us", "control_us", "scenario_s")}
    best["ops_ns"] = [min(r["ops_ns"][i] for r in runs) for i in range(len(runs[0]["ops_ns"]))]
    return best


REPEATS = 7


def _timeit(fn, n: int) -> float:
    """Seconds per call, the best of REPEATS runs of n calls (as in the C bench)."""
    best = float("inf")
    for _ in range(REPEATS):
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
    res["c_O2"] = _c_bench("-O2")
    res["c_O3_native"] = _c_bench("-O3 -march=native")
    res["vm_call_us"] = 1e6 * _timeit(lambda: comp.step(x, 0.0, 1e-3, p), 2000)
    simulate(sc, "nn")  # builds the mapaccum function once
    res["vm_mapaccum_scenario_s"] = _timeit(lambda: simulate(sc, "nn"), 1)
    res["vm_mapaccum_step_us"] = 1e6 * res["vm_mapaccum_scenario_s"] / sc.n_steps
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
    res["numpy_default_step_us"] = 1e6 * _timeit(lambda: np_step(x, rhs=rhs_default), 300)
    res["numpy_step_us"] = 1e6 * _timeit(lambda: np_step(x), 300)
    from scipy.integrate import solve_ivp

    sol = solve_ivp(rhs, (0.0, 1.0), x, method="RK45", rtol=1e-8, atol=1e-10)
    res["scipy_1s_s"] = _timeit(lambda: solve_ivp(rhs, (0.0, 1.0), x, method="RK45", rtol=1e-8, atol=1e-10), 1)
    res["scipy_nfev"] = int(sol.nfev)
    res["scipy_rhs_us"] = 1e6 * res["scipy_1s_s"] / sol.nfev
    classes = codegen.op_classes(_step_fn(sc.law))
    costs = dict(zip(["add/sub", "mul", "div", "exp/log", "sin/cos", "sqrt"], res["c_O2"]["ops_ns"], strict=True))
    costs["sin/cos"] /= 2  # the loop does one sin and one cos
    costs["compare/select"] = costs["add/sub"]
    bound = sum(classes[k] * costs[k] for k in costs) / 1e3  # µs; memory ops counted as free
    res["op_costs_ns"] = costs
    res["op_classes"] = classes
    res["bound_us"] = bound
    res["c_O2_fPIC"] = _c_bench("-O2 -fPIC")  # the flags the shipped Makefile/CMake had
    res["c_O2_shipped"] = _c_bench(SHIPPED)  # the flags they have now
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
    it (integrator built and run); the best of REF_REPEATS each."""
    s = replace(sc, n_hidden=REF_N_HIDDEN, horizon=REF_HORIZON)
    compiled_for(s)  # lowering (seconds at N_h = 50), not timed
    tr = simulate(s, "nn")
    rk4_s = min(_timed(lambda: simulate(s, "nn")) for _ in range(REF_REPEATS))
    ref_s = min(_timed(lambda: reference(s, "nn", tr.t)) for _ in range(REF_REPEATS))
    diff = float(np.abs(reference(s, "nn", tr.t)[:, :3] - tr.X[:, :3]).max())
    return {"n_hidden": s.n_hidden, "n_state": s.n_state, "horizon_s": s.horizon, "rk4_s": rk4_s,
            "reference_s": ref_s, "pose_max_abs": diff}


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


SHIPPED = "-O2 -fPIC -fno-semantic-interposition"  # generated/Makefile, CMakeLists.txt
BATCH_ROBOTS = 256
BATCH_STEPS = 2000
BATCH_REPEATS = 15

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


def _scalar_library(law: str, opt: str, nx: int, tmp: Path):
    """The generated scalar step nnstab_step_<law> and a loop over it, built with `opt` as a shared library
    (with -fPIC -fno-semantic-interposition: as fast as without -fPIC, see the shipped-flags rows)."""
    import ctypes

    cc = cbuild.compiler()
    src = tmp / "scalar_loop.c"
    src.write_text(templates.CTemplate(_SCALAR_LOOP).substitute(law=law, nx=nx))
    so = tmp / f"libscalar-{abs(hash(opt))}.so"
    p = subprocess.run([cc, "-std=c99", *opt.split(), "-fPIC", "-fno-semantic-interposition", "-shared", "-I",
                        str(generated_dir()), str(src), str(generated_dir() / f"nnstab_step_{law}.c"), "-lm", "-o",
                        str(so)], capture_output=True, text=True)
    if p.returncode:
        raise UsageError(f"building the C benchmark failed: {cbuild.first_error(p, cc)}")
    lib = ctypes.CDLL(str(so))
    dp = ctypes.POINTER(ctypes.c_double)
    lib.nnstab_bench_scalar.argtypes = [ctypes.c_long, dp, dp, ctypes.c_double]
    return lib


def _batched(sc) -> dict:
    """The batched kernel per core (one thread, BATCH_ROBOTS robots, BATCH_STEPS steps, metrics accumulated)
    and the scalar generated step, both in this process and interleaved (the best of BATCH_REPEATS rounds
    each: the ratio is measured under the same load), at the portable build flags (no -march) and at
    -O3 -march=native; and the -O3 build on all cores (one thread per core, the robots split between
    them), as a study runs it."""
    from concurrent.futures import ThreadPoolExecutor

    from . import batched

    x0, p = initial_state(sc), param_vector(sc, "nn")
    X, P = np.tile(x0, (BATCH_ROBOTS, 1)), np.tile(p, (BATCH_ROBOTS, 1))
    out: dict = {"lanes": batched.LANES, "robots": BATCH_ROBOTS, "steps": BATCH_STEPS, "repeats": BATCH_REPEATS}
    eps = sc.param_values()["eps"]
    n_scalar = 5000
    with tempfile.TemporaryDirectory() as tmp:
        for key, opt, scalar_opt in (("portable", batched.PORTABLE_OPT, "-O2"),
                                     ("O3_native", batched.NATIVE_OPT, "-O3 -march=native")):
            lib = batched.library(sc.law, opt)
            slib = _scalar_library(sc.law, scalar_opt, len(x0), Path(tmp))
            best, best_scalar = float("inf"), float("inf")
            for _ in range(BATCH_REPEATS):
                xs = np.ascontiguousarray(x0, dtype=float)
                t0 = time.perf_counter()
                slib.nnstab_bench_scalar(n_scalar, batched._ptr(xs), batched._ptr(np.ascontiguousarray(p)), sc.dt)
                best_scalar = min(best_scalar, time.perf_counter() - t0)
                t0 = time.perf_counter()
                batched.simulate_many(sc.law, X, P, sc.dt, BATCH_STEPS // 10, 10, eps, lib=lib)
                best = min(best, time.perf_counter() - t0)
            out[f"robot_step_us_{key}"] = 1e6 * best / (BATCH_ROBOTS * BATCH_STEPS)
            out[f"scalar_step_us_{key}"] = 1e6 * best_scalar / n_scalar
            out[f"flags_{key}"] = opt
    lib = batched.library(sc.law)
    n_threads = os.cpu_count() or 1
    per = BATCH_ROBOTS // n_threads
    best = float("inf")
    for _ in range(BATCH_REPEATS):
        t0 = time.perf_counter()
        with ThreadPoolExecutor(n_threads) as pool:
            list(pool.map(lambda i: batched.simulate_many(sc.law, X[i * per:(i + 1) * per], P[i * per:(i + 1) * per],
                                                          sc.dt, BATCH_STEPS // 10, 10, eps, lib=lib),
                          range(n_threads)))
        best = min(best, time.perf_counter() - t0)
    out["all_cores_robot_steps_per_s"] = per * n_threads * BATCH_STEPS / best
    out["threads"] = n_threads
    return out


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


def _verification() -> dict:
    from ..verification import lyapunov_claims as lc
    from ..verification.methods import certificate, sampling

    out = {}
    claim = lc.claim_67({"k1": 10.0, "k2": 5.0, "k3": 4.0})
    r = sampling(claim, 10_000_000, 0)
    out["sampling_67_evals_per_s"] = r.samples / r.seconds
    c = certificate(claim)
    out["certificate_67_s"], out["certificate_67_boxes"] = c.seconds, c.samples
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "verify", "--out", tempfile.mkdtemp()],
                       capture_output=True, text=True,
                       cwd=verify_dir().parent)
    out["default_campaign_s"] = time.perf_counter() - t0
    out["default_campaign_exit"] = p.returncode
    return out


def _machine() -> str:
    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}"


def _versions() -> str:
    import flint
    import scipy

    gcc = subprocess.run([cbuild.compiler(), "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return (f"Python {platform.python_version()}, CasADi {ca.__version__}, NumPy {np.__version__}, SciPy "
            f"{scipy.__version__}, SymPy {sp.__version__}, python-flint {flint.__version__}, {gcc}")


def _batched_rows(r: dict) -> list[tuple[str, str, str]]:
    """Rows of the batched kernel and of the shipped build flags (bench.json files from before have none)."""
    rows = []
    if "c_O2_shipped" in r:
        pic, shipped, o2 = r["c_O2_fPIC"]["raw_step_us"], r["c_O2_shipped"]["raw_step_us"], r["c_O2"]["raw_step_us"]
        rows += [("generated C, -O2 -fPIC (the shipped build before): one RK4 step", f"{pic:.3g} µs",
                  f"{pic / o2:.2f}× the -O2 step without -fPIC"),
                 (f"generated C, {SHIPPED} (the shipped Makefile/CMake now): one RK4 step", f"{shipped:.3g} µs",
                  f"{shipped / o2:.2f}× the -O2 step without -fPIC")]
    b = r.get("batched")
    if b:
        for key, label in (("portable", "portable flags (no -march: SSE2 on x86-64)"),
                           ("O3_native", "-O3 -march=native")):
            if f"scalar_step_us_{key}" not in b:  # bench.json from before the kernel had its own exp, sin, cos
                continue
            us, scalar = b[f"robot_step_us_{key}"], b[f"scalar_step_us_{key}"]
            slabel = "-O2" if key == "portable" else "-O3 -march=native"
            rows.append((f"batched C ({b['lanes']} lanes, metrics in the kernel), {label} (`{b[f'flags_{key}']}`): "
                         "one robot-step, one core", f"{us:.3g} µs",
                         f"{1e6 / us:.3g} robot-steps/s per core; {scalar / us:.2f}× the scalar generated step at "
                         f"{slabel} ({scalar:.3g} µs, timed in the same process, interleaved; target ≥ 4×, "
                         "≥ 2.5e6/s)"))
        rows.append((f"batched C -O3 -march=native on {b['threads']} threads ({b['robots']} robots)",
                     f"{b['all_cores_robot_steps_per_s']:.3g} robot-steps/s",
                     f"10 000 runs of 30 s at 1 ms (3e8 robot-steps): "
                     f"{3e8 / b['all_cores_robot_steps_per_s']:.3g} s (target < 90 s)"))
        from . import jax_bench

        rows += jax_bench.rows(r)  # "not measured" without JAX
    return rows


def markdown(r: dict) -> str:
    """The committed bench table (``verify/bench/bench.md``) rendered from :func:`run`'s dict."""
    o2, o3 = r["c_O2"], r["c_O3_native"]
    ratio, ratio3 = r["numpy_step_us"] / o2["raw_step_us"], r["numpy_step_us"] / o3["raw_step_us"]
    ratio_api = r["numpy_step_us"] / o2["step_us"]
    n_instr = sum(r["op_classes"].values())
    rows = [
        ("generated C, -O2: one RK4 step of the 98-state loop (the generated function)", f"{o2['raw_step_us']:.3g} µs",
         f"{1e6 / o2['raw_step_us']:.3g} steps/s"),
        ("generated C, -O3 -march=native: one RK4 step (the generated function)", f"{o3['raw_step_us']:.3g} µs",
         f"{1e6 / o3['raw_step_us']:.3g} steps/s"),
        ("generated C, -O2: one RK4 step through `nnstab_step`", f"{o2['step_us']:.3g} µs",
         "the API: finiteness checks on the 132 inputs and 98 outputs, a copy"),
        ("generated C, -O3 -march=native: one RK4 step through `nnstab_step`", f"{o3['step_us']:.3g} µs", ""),
        ("generated C, -O2: one controller call", f"{o2['control_us']:.3g} µs", ""),
        ("generated C, -O3 -march=native: one controller call", f"{o3['control_us']:.3g} µs", ""),
        ("CasADi VM called from Python, one step", f"{r['vm_call_us']:.3g} µs", ""),
        ("CasADi VM in mapaccum (no Python loop), per step", f"{r['vm_mapaccum_step_us']:.3g} µs", ""),
        ("plain NumPy (RK4 on the right-hand side's program, lambdified for one state), one step",
         f"{r['numpy_step_us']:.3g} µs", "the baseline of the speed-up below"),
        ("the same with SymPy's default NumPy printing, one step", f"{r['numpy_default_step_us']:.3g} µs",
         "np.select for Piecewise and array helpers for sin x/x: a slower baseline, not used for the target"),
        ("SciPy solve_ivp RK45 on the same right-hand side, per evaluation", f"{r['scipy_rhs_us']:.3g} µs",
         f"1 s of simulated time: {r['scipy_1s_s']:.3g} s, {r['scipy_nfev']} evaluations"),
        ("30 s paper scenario (30 000 steps), generated C -O2", f"{o2['scenario_s']:.3g} s", "target < 0.2 s"),
        ("30 s paper scenario, generated C -O3 -march=native", f"{o3['scenario_s']:.3g} s", ""),
        ("30 s paper scenario, CasADi VM (mapaccum)", f"{r['vm_mapaccum_scenario_s']:.3g} s", ""),
        ("per-op bound for one step (op histogram × measured op costs)", f"{r['bound_us']:.3g} µs",
         f"C -O2 at {100 * r['bound_us'] / o2['raw_step_us']:.0f}% of the bound (target ≥ 50%)"),
        ("speed-up of the generated step over plain NumPy", f"{ratio:.0f}× (-O2), {ratio3:.0f}× (-O3 -march=native)",
         f"target ≥ 300×; through the checked API at -O2: {ratio_api:.0f}×"),
        ("time per SX instruction of the step (plain NumPy / C -O2)",
         f"{1e3 * r['numpy_step_us'] / n_instr:.3g} ns / {1e3 * o2['raw_step_us'] / n_instr:.3g} ns",
         f"{n_instr} instructions; the same computation in both"),
        ("sampling (62)–(67), evaluations per second, one core", f"{r['sampling_67_evals_per_s']:.3g}",
         "target ≥ 1e7"),
        ("certificate of (67), Arb branch and bound", f"{r['certificate_67_s']:.3g} s",
         f"{r['certificate_67_boxes']} boxes (4-D faces; target < 60 s)"),
        ("default campaign (`nnstab verify`)", f"{r['default_campaign_s']:.3g} s",
         f"exit {r['default_campaign_exit']} (target < 120 s)"),
    ]
    rows += _batched_rows(r)
    if "cvodes_reference" in r:  # bench.json files from before have none
        c = r["cvodes_reference"]
        rows.append((f"CVODES reference of the integration checks against the RK4 run (CasADi VM), "
                     f"N_h = {c['n_hidden']} ({c['n_state']} states), first {c['horizon_s']:g} s of the paper scenario",
                     f"{c['reference_s']:.3g} s vs {c['rk4_s']:.3g} s",
                     f"{c['reference_s'] / c['rk4_s']:.2g}× the RK4 run (target ≤ 5×); pose difference "
                     f"{c['pose_max_abs']:.2g} m"))
    ops = ", ".join(f"{k} {v:.3g} ns" for k, v in r["op_costs_ns"].items())
    out = ["# Benchmarks", "", f"Measured by `nnstab bench` on {r['date']}: {r['machine']}; {r['versions']}. "
           "These are measurements on that machine, not results a test checks; rerun `nnstab bench` to refresh.",
           "", "| what | measured | note |", "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    out += ["", f"Op costs (throughput, -O2): {ops}. Op classes of the step: "
            + ", ".join(f"{k} {v}" for k, v in r["op_classes"].items()) + ".", ""]
    return "\n".join(out)
