"""`nnstab bench`'s JAX row: ``jax.jit(jax.vmap(step))`` of the closed loop's RK4 step, the same batch as the
batched C kernel (issue #14).

The right-hand side is the straight-line SymPy program the C is lowered from (the model's stages and one CSE,
:func:`nnstab_sym.model.lowering.program`), lambdified with ``modules="jax"``; the step is
:func:`nnstab_sym.simulation.integrate.rk4`'s, x + h/6(k1 + k4) + h/3(k2 + k3), in float64.  JAX is optional
(the ``bench`` extra): this module imports it only inside functions, and XLA's thread settings are fixed when JAX
is imported, so :func:`run` measures each setting in its own process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
import sympy as sp

from ..model import lowering
from ..model.symbols import t as t_sym
from ..paths import verify_dir
from ..simulation.design import load
from ..simulation.integrate import Compiled, compiled, initial_state, param_vector

BATCHES = (256, 1024)  # robots per vmapped call
STEPS = 500  # RK4 steps per timed call, all inside one jitted fori_loop
REPEATS = 5  # timed calls after the warm-up (compile) call; the best counts
SINGLE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"  # XLA_FLAGS of "one core"
#: key -> (XLA_FLAGS added, pinned to one CPU with sched_setaffinity before JAX is imported) of each measurement
SETTINGS = {"one_core": (SINGLE_THREAD, True), "default": ("", False)}


def available() -> bool:
    """Whether JAX is importable here (it is the optional ``bench`` extra)."""
    try:
        import jax  # noqa: F401
    except ImportError:
        return False
    return True


def _jax_sinc(f):
    """sin x / x or a derivative for JAX, from the lowering's own formulas: the series below SINC_SWITCH, the
    quotient with the denominator guarded above (both evaluated, as in the C)."""
    import jax.numpy as jnp

    series, quotient = lowering.SINC_FAMILY[f]

    def g(x):
        small = jnp.abs(x) < lowering.SINC_SWITCH
        return jnp.where(small, series(x), quotient(x, jnp.where(small, 1.0, x), jnp.sin(x), jnp.cos(x)))

    return g


def jax_step(comp: Compiled) -> Callable:
    """One RK4 step (x, t, dt, p) -> x_next of one robot in JAX, on the right-hand side's SymPy program."""
    import jax.numpy as jnp

    m = comp.model
    funcs = {f.__name__: _jax_sinc(f) for f in lowering.SINC_FAMILY}
    f = sp.lambdify([m.state, [t_sym], m.params], list(m.rhs), modules=[funcs, "jax"],
                    cse=lambda exprs: lowering.program(exprs, m.stages))

    def rhs(x, t, p):
        return jnp.stack([jnp.asarray(v, dtype=jnp.float64) for v in f(x, [t], p)])

    def step(x, t, dt, p):
        k1 = rhs(x, t, p)
        k2 = rhs(x + dt / 2 * k1, t + dt / 2, p)
        k3 = rhs(x + dt / 2 * k2, t + dt / 2, p)
        k4 = rhs(x + dt * k3, t + dt, p)
        return x + dt / 6 * (k1 + k4) + dt / 3 * (k2 + k3)

    return step


def _scenario(n_hidden: int | None = None):
    """The paper scenario (paper-smooth), at another N_h when asked, and its lowered functions."""
    sc = load(verify_dir() / "designs" / "paper-smooth.toml")
    sc = replace(sc, n_hidden=n_hidden or sc.n_hidden)
    return sc, compiled(sc.law, sc.n_hidden)


def _states(sc, n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """n states around the scenario's start (e3 = 0 and near it in the first lanes: the series branch), and P."""
    rng = np.random.default_rng(seed)
    x0 = initial_state(sc)
    x = x0 + 0.3 * rng.standard_normal((n, len(x0)))
    x[:, 2] = rng.uniform(-3, 3, n)
    x[:3, 2] = [0.0, 1e-4, -1e-4]
    return x, np.tile(param_vector(sc, "nn"), (n, 1))


def max_difference(n: int = 16, t: float = 0.37, dt: float = 1e-3, n_hidden: int | None = None) -> float:
    """Largest |JAX − CasADi| of one jitted, vmapped step over n lanes of varied states (float64), on the paper
    scenario (at N_h = n_hidden when given: the tests use a small one, XLA compiles the N_h = 10 step for ~30 s)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    sc, comp = _scenario(n_hidden)
    X, P = _states(sc, n)
    got = np.asarray(jax.jit(jax.vmap(jax_step(comp), in_axes=(0, None, None, 0)))(X, t, dt, P))
    ref = np.array([np.array(comp.step(X[i], t, dt, P[i])).ravel() for i in range(n)])
    return float(np.abs(got - ref).max())


def measure(batches: Sequence[int] = BATCHES, steps: int = STEPS, repeats: int = REPEATS) -> dict:
    """Robot-steps/s of ``jit(fori_loop(vmap(step)))`` from the scenario's start, per batch size, in this process
    (best of `repeats` after a compile call), with the CPU seconds per wall second of the best call; and, in the
    same rounds, of the batched C kernel (the studies' build, one thread) on the same robots and steps, run for
    about as long as the JAX call (the ratio under the same load and CPU affinity)."""
    import jax
    import jax.numpy as jnp

    from . import batched

    jax.config.update("jax_enable_x64", True)
    sc, comp = _scenario()
    vstep = jax.vmap(jax_step(comp), in_axes=(0, None, None, 0))
    lib = batched.library(sc.law)

    @jax.jit
    def many(X, P):
        return jax.lax.fori_loop(0, steps, lambda i, x: vstep(x, i * sc.dt, sc.dt, P), X)

    out: dict = {"steps": steps, "xla_flags": os.environ.get("XLA_FLAGS", ""), "jax": jax.__version__,
                 "devices": str(jax.devices()), "c_opt": batched.NATIVE_OPT}
    eps = sc.param_values()["eps"]
    for b in batches:
        x0, p = np.tile(initial_state(sc), (b, 1)), np.tile(param_vector(sc, "nn"), (b, 1))
        X, P = jnp.asarray(x0), jnp.asarray(p)
        t0 = time.perf_counter()
        many(X, P).block_until_ready()
        compile_s = time.perf_counter() - t0

        def c_run(x0=x0, p=p):
            t0 = time.perf_counter()
            batched.simulate_many(sc.law, x0, p, sc.dt, steps // sc.log_every, sc.log_every, eps, lib=lib)
            return time.perf_counter() - t0

        best, cpu, best_c = float("inf"), 0.0, float("inf")
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            many(X, P).block_until_ready()
            wall = time.perf_counter() - t0
            if wall < best:
                best, cpu = wall, (time.process_time() - c0) / wall
            c_calls = max(1, round(wall / c_run()))  # a C segment about as long as this JAX call
            t0 = time.perf_counter()
            for _ in range(c_calls):
                c_run()
            best_c = min(best_c, (time.perf_counter() - t0) / c_calls)
        out[str(b)] = {"robot_steps_per_s": b * steps / best, "cpu_per_wall": cpu, "first_call_s": compile_s,
                       "c_robot_steps_per_s": b * steps / best_c}
    return out


_CHILD = """import json, os, sys
if sys.argv[1] == "1" and hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
from nnstab_sym.codegen import jax_bench as j
print(json.dumps(dict(j.measure(), cpus=sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None)))
"""


def run(settings: dict[str, tuple[str, bool]] = SETTINGS) -> dict:
    """The JAX row's measurements: the step's max difference to CasADi's and, for each thread setting, a fresh
    process running :func:`measure` (XLA reads XLA_FLAGS once, at import; the CPU affinity is set before it)."""
    res: dict = {"max_abs_diff_vs_casadi": max_difference()}
    for key, (flags, pin) in settings.items():
        env = dict(os.environ, XLA_FLAGS=" ".join(f for f in (os.environ.get("XLA_FLAGS", ""), flags) if f))
        p = subprocess.run([sys.executable, "-c", _CHILD, str(int(pin))], env=env, capture_output=True, text=True,
                           check=True)
        res[key] = json.loads(p.stdout.strip().splitlines()[-1])
    return res


NOT_MEASURED = ("jax.vmap of the same right-hand side", "not measured", "JAX is not installed here", "—")


def rows(r: dict) -> list[tuple[str, str, str, str]]:
    """The bench table's JAX rows from :func:`run`'s dict (``r["jax"]``), each against the batched C kernel timed in
    the same process and rounds; the "not measured" row when JAX was not installed."""
    j = r.get("jax")
    if not j:
        return [NOT_MEASURED]
    out = []
    labels = {"one_core": f"pinned to one CPU, XLA_FLAGS {SINGLE_THREAD}", "default": "XLA's default threads"}
    for key, label in labels.items():
        if key not in j:
            continue
        for batch in BATCHES:
            s = j[key].get(str(batch))
            if s:
                rate, c = s["robot_steps_per_s"], s["c_robot_steps_per_s"]
                out.append((f"jax.vmap of the same right-hand side (B = {batch}), jit + fori_loop, float64, {label}",
                            f"{rate:.3g} robot-steps/s",
                            f"batched C (one thread, {c:.3g} robot-steps/s in the same rounds) / JAX: {c / rate:.3g}× "
                            f"(target ≥ 10×); {s['cpu_per_wall']:.2g} CPU s per s; step equals CasADi's to "
                            f"{j['max_abs_diff_vs_casadi']:.1g}",
                            f"XLA (JAX {j[key]['jax']}); C `{j[key]['c_opt']}`"))
    return out
