"""The batched C kernel: B robots per call, structure-of-arrays, vectorised across robots.

Generated from the very CasADi Functions the scalar C comes from (the RK4 step and the loop's
outputs of :func:`nnstab_sym.simulation.integrate.compiled`): CasADi's SX instruction list is
walked and each instruction is emitted as one loop over a block of ``LANES`` robots, ``w[i][l]``
holding work value i of lane l, so that the compiler vectorises the straight-line program across
robots with no intrinsics.  The same body is emitted once more with one lane for the robots left
over (the scalar tail).  Every lane does the IEEE operations of the scalar step in the same order,
so it equals it bit for bit (``tests/test_batched.py`` checks 1e-12 and equality).

``nnstab_batch_simulate_<law>`` runs n_logs * log_every steps for B robots and accumulates the
per-run metrics of :func:`nnstab_sym.simulation.integrate.metrics` inside the kernel, at the rows
``nnstab simulate`` logs, without storing a trajectory.  :func:`runner` loads it (ctypes, which
releases the GIL, so chunks run on all cores from threads) for :mod:`nnstab_sym.simulation.study`.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import subprocess
import threading
from functools import cache

import casadi as ca
import numpy as np

from ..errors import UsageError
from ..paths import generated_dir
from ..simulation.integrate import compiled
from . import templates

LANES = 8
LAWS = ("smooth", "exponential")
N_HIDDEN = 10

#: the metrics the kernel accumulates, in the order of its output rows (names as integrate.metrics)
METRICS = (
    ("final_ep_norm", "||e_p|| at the last logged row"),
    ("time_enter_eps_ball", "first logged t with ||e_p|| < eps (NaN: never, or eps = 0)"),
    ("time_stays_in_eps_ball", "t from which ||e_p|| < eps to the end (NaN: not inside at the end)"),
    ("final_distance_to_origin", "hypot(x, y) at the end"),
    ("final_abs_theta", "|theta| at the end"),
    ("max_abs_tau", "max |tau_i| over the logged rows (N m)"),
    ("max_Z_norm", "max ||Z^|| over the logged rows"),
    ("rms_ec_norm", "RMS of ||e_c|| over the logged rows"),
    ("g_switches", "number of switches of g (23c) between logged rows"),
    ("finite", "1 if every state and output stayed finite, else 0"),
)

_BINARY = {ca.OP_ADD: "{a} + {b}", ca.OP_SUB: "{a} - {b}", ca.OP_MUL: "{a} * {b}", ca.OP_DIV: "{a} / {b}",
           ca.OP_LT: "{a} < {b}", ca.OP_LE: "{a} <= {b}", ca.OP_EQ: "{a} == {b}", ca.OP_NE: "{a} != {b}",
           ca.OP_AND: "(double)(({a} != 0.0) & ({b} != 0.0))",
           ca.OP_OR: "(double)(({a} != 0.0) | ({b} != 0.0))", ca.OP_POW: "pow({a}, {b})",
           ca.OP_CONSTPOW: "pow({a}, {b})", ca.OP_FMIN: "fmin({a}, {b})", ca.OP_FMAX: "fmax({a}, {b})",
           ca.OP_ATAN2: "atan2({a}, {b})", ca.OP_COPYSIGN: "copysign({a}, {b})", ca.OP_FMOD: "fmod({a}, {b})",
           ca.OP_IF_ELSE_ZERO: "nn_select({a}, {b})", ca.OP_HYPOT: "hypot({a}, {b})"}
_UNARY = {ca.OP_ASSIGN: "{a}", ca.OP_NEG: "-{a}", ca.OP_SQ: "{a} * {a}", ca.OP_TWICE: "2.0 * {a}",
          ca.OP_INV: "1.0 / {a}", ca.OP_NOT: "(double)({a} == 0.0)",
          ca.OP_SIGN: "({a} < 0 ? -1.0 : {a} > 0 ? 1.0 : {a})",
          **{getattr(ca, f"OP_{n.upper()}"): f"{n}({{a}})" for n in
             ("exp", "log", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "fabs", "floor", "ceil",
              "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "erf", "log1p", "expm1")}}


def _const(v: float) -> str:
    if not math.isfinite(v):
        raise RuntimeError(f"a non-finite constant {v} in the program")
    return repr(float(v))


#: operations that are library calls: each gets a loop of its own (a loop with a call does not vectorise;
#: sqrt sets errno unless -fno-math-errno, which makes it a branch and a call)
_CALLS = {getattr(ca, f"OP_{n.upper()}") for n in
          ("exp", "log", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh",
           "atanh", "erf", "log1p", "expm1", "pow", "constpow", "fmin", "fmax", "atan2", "hypot", "fmod",
           "floor", "ceil")}


def lane_body(f: ca.Function, inputs: list[str | None], out_row: list[int]) -> str:
    """The body of a block function for ``f``: the SX instructions as loops over NL lanes.

    The straight-line program is cut at each library call (sin, exp, ...): a run of arithmetic
    between two calls is one loop over the lanes whose iteration computes the run for one lane in
    locals (the compiler vectorises it across lanes), each call is a loop of its own, and a value
    used beyond its run goes through ``w[slot][lane]`` (CasADi's work-vector slots).

    ``inputs[i]`` names the C array of input i (entry j of lane l at ``name[j * ld + l]``) or is None
    for a scalar input broadcast to all lanes (the C parameter ``s<i>``); output k, entry j is row
    ``out_row[k] + j`` of the one output array ``o`` (stride ``ldo``)."""
    for i in range(f.n_in()):
        if not f.sparsity_in(i).is_dense():
            raise RuntimeError(f"{f.name()}: input {i} is not dense")
    n = f.n_instructions()
    ops = [f.instruction_id(k) for k in range(n)]
    ins = [f.instruction_input(k) for k in range(n)]
    outs = [f.instruction_output(k) for k in range(n)]
    reads = {ca.OP_INPUT: 0, ca.OP_CONST: 0, ca.OP_OUTPUT: 1}
    # lane-uniform values (of the scalar inputs t, dt and constants only: sin t, t + dt/2, ...) are
    # computed once per call, before the loops
    uni: list[bool] = []
    slot_def: dict[int, int] = {}
    for k in range(n):
        if ops[k] == ca.OP_OUTPUT:
            uni.append(False)
            continue
        if ops[k] == ca.OP_INPUT:
            u = inputs[ins[k][0]] is None
        elif ops[k] == ca.OP_CONST:
            u = True
        else:
            nin = 2 if ops[k] in _BINARY else 1
            u = all(uni[slot_def[a]] for a in ins[k][:nin])
        uni.append(u)
        slot_def[outs[k][0]] = k
    # runs: maximal ranges of non-call instructions; a call is a run of its own
    seg, s = [], 0
    for k in range(n):
        if uni[k]:
            seg.append(-1)
        elif ops[k] in _CALLS:
            s += 1
            seg.append(s)
            s += 1
        else:
            seg.append(s)
    # the reaching definition of every operand, and which definitions are read outside their run
    last: dict[int, int] = {}
    uses: list[list[int]] = []
    escapes: set[int] = set()
    for k in range(n):
        nin = reads.get(ops[k], 2 if ops[k] in _BINARY else 1)
        defs = [last[a] for a in ins[k][:nin]]
        uses.append(defs)
        for d in defs:
            if not uni[d] and (seg[d] != seg[k] or ops[k] in _CALLS or ops[d] in _CALLS):
                escapes.add(d)
        if ops[k] != ca.OP_OUTPUT:
            last[outs[k][0]] = k
    n_out = sum(f.nnz_out(k) for k in range(f.n_out()))
    lines = [f"  double w[{max(int(f.sz_w()), 1)}][NL];", "  int l;",
             f"  LOOP {{ int j; for (j = 0; j < {n_out}; ++j) o[j * ldo + l] = 0.0; }}"]

    def val(d: int, k: int) -> str:
        if uni[d]:
            return f"u{d}"
        slot = outs[d][0]
        return f"w[{slot}][l]" if (seg[d] != seg[k] or ops[d] in _CALLS or ops[k] in _CALLS) else f"a{d}"

    body: list[str] = []

    def close():
        if body:
            lines.append("  LOOP {")
            lines.extend(body)
            lines.append("  }")
            body.clear()

    head = len(lines)
    prev = None
    for k in range(n):
        op = ops[k]
        if not uni[k] and prev is not None and seg[k] != prev:
            close()
        if not uni[k]:
            prev = seg[k]
        a = [val(d, k) for d in uses[k]]
        if op == ca.OP_OUTPUT:
            kk, nz = outs[k]
            sp_out = f.sparsity_out(kk)
            row = out_row[kk] + (nz if sp_out.is_dense() else sp_out.row()[nz])
            body.append(f"    o[{row} * ldo + l] = {a[0]};")
            continue
        if op == ca.OP_INPUT:
            i, nz = ins[k]
            e = f"s{i}" if inputs[i] is None else f"{inputs[i]}[{nz} * ld + l]"
        elif op == ca.OP_CONST:
            e = _const(f.instruction_constant(k))
        elif op in _BINARY:
            e = _BINARY[op].format(a=a[0], b=a[1])
        elif op in _UNARY:
            e = _UNARY[op].format(a=a[0])
        else:
            raise RuntimeError(f"{f.name()}: SX operation {op} has no batched C form")
        if uni[k]:
            lines.insert(head, f"  const double u{k} = {e};")
            head += 1
        elif op in _CALLS:
            body.append(f"    w[{outs[k][0]}][l] = {e};")
        else:
            body.append(f"    const double a{k} = {e};")
            if k in escapes:
                body.append(f"    w[{outs[k][0]}][l] = a{k};")
    close()
    return "\n".join(lines)


def _out_rows(f: ca.Function) -> dict[str, int]:
    rows, r = {}, 0
    for k in range(f.n_out()):
        rows[f.name_out(k)] = r
        r += f.nnz_out(k)
    return rows


def sources(laws=LAWS) -> dict[str, str]:
    """``nnstab_batch.h`` and ``nnstab_batch_<law>.c``: name -> text."""
    files, protos = {}, []
    nx = n_p = None
    for law in laws:
        comp = compiled(law, N_HIDDEN)
        step, outs = comp.step, comp.outputs
        nx, n_p = step.size1_in(0), step.size1_in(3)
        rows = _out_rows(outs)
        sizes = {outs.name_out(k): outs.nnz_out(k) for k in range(outs.n_out())}
        assert sizes["tau"] == 2 and sizes["e_p"] == 3 and sizes["e_c"] == 2 and sizes["Z_norm"] == 1
        files[f"nnstab_batch_{law}.c"] = templates.render(
            "nnstab_batch.c", law=law, nx=nx, n_p=n_p, n_o=sum(sizes.values()),
            step_body=lane_body(step, ["x", None, None, "p"], [0]),
            out_body=lane_body(outs, ["x", None, "p"], [rows[outs.name_out(k)] for k in range(outs.n_out())]),
            row_tau=rows["tau"], row_ep=rows["e_p"], row_ec=rows["e_c"], row_z=rows["Z_norm"], row_g=rows["g"])
        protos.append(templates.render("nnstab_batch_proto.h", law=law))
    metric_lines = "\n".join(f" *   {i}  {n}: {d}" for i, (n, d) in enumerate(METRICS))
    files["nnstab_batch.h"] = templates.render("nnstab_batch.h", lanes=LANES, nx=nx, n_p=n_p, nm=len(METRICS),
                                               metric_lines=metric_lines, prototypes="\n".join(protos))
    return files


def names() -> list[str]:
    """The generated C sources' stems (for the Makefile and CMake lists)."""
    return [f"nnstab_batch_{law}" for law in LAWS]


def file_names() -> list[str]:
    """The files :func:`sources` writes into generated/."""
    return [f"{n}.c" for n in names()] + ["nnstab_batch.h"]


# ------------------------------------------------------------------------------ loading the kernel
#: the build of generated/ the studies and the bench load: optimised for this CPU; the results do
#: not depend on it (IEEE operations in program order, no contraction, no fast-math)
NATIVE_OPT = "-O3 -march=native -ffp-contract=off -fno-math-errno"
#: the same with glibc's vector exp/sin/cos/tanh (libmvec): faster, equal to the scalar step to ~1e-15
#: rather than bit for bit; for the bench and for users who accept that (not for the committed studies)
VECMATH_OPT = NATIVE_OPT + " -fopenmp-simd -DNNSTAB_BATCH_VECMATH"

_LOCK = threading.Lock()


@cache
def library(law: str = "smooth", opt: str = NATIVE_OPT, openmp: bool = False) -> ctypes.CDLL:
    """The batched kernel of one law (generated/nnstab_batch_<law>.c alone) compiled with `opt` into a
    shared library named by the hash of the source and flags (generated/build/batch/), and loaded.
    A stale build is never loaded; concurrent builders (Dask workers) each write a private file and
    rename it into place."""
    from . import cbuild

    if law not in LAWS:
        raise UsageError(f"the batched kernel has no law '{law}' (known: {', '.join(LAWS)})")
    srcs = [generated_dir() / f"nnstab_batch_{law}.c"]
    missing = [p for p in srcs + [generated_dir() / "nnstab_batch.h"] if not p.exists()]
    if missing:
        raise UsageError(f"generated/ has no batched kernel ({missing[0].name}): run `nnstab codegen`")
    cc = cbuild.compiler()
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *opt.split(), "-fPIC", "-shared",
             *(["-fopenmp"] if openmp else [])]
    libs = ["-lmvec", "-lm"] if "NNSTAB_BATCH_VECMATH" in opt else ["-lm"]
    h = hashlib.sha256("\0".join([cc, *flags, *(p.read_text() for p in srcs),
                                   (generated_dir() / "nnstab_batch.h").read_text()]).encode()).hexdigest()[:16]
    out = generated_dir() / "build" / "batch" / f"libnnstab_batch_{law}-{h}.so"
    with _LOCK:
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = out.with_name(f".{out.name}.{os.getpid()}.{threading.get_ident()}")
            p = subprocess.run([cc, *flags, "-I", str(generated_dir()), *map(str, srcs), *libs, "-o", str(tmp)],
                               capture_output=True, text=True)
            if p.returncode:
                tmp.unlink(missing_ok=True)
                raise UsageError(f"building the batched kernel failed: {cbuild.first_error(p, cc)}")
            os.replace(tmp, out)
    lib = ctypes.CDLL(str(out))
    dp, lg = ctypes.POINTER(ctypes.c_double), ctypes.c_long
    sim = getattr(lib, f"nnstab_batch_simulate_{law}")
    sim.argtypes = [lg, dp, dp, lg, ctypes.c_double, lg, lg, ctypes.c_double, dp, dp]
    sim.restype = ctypes.c_int
    st = getattr(lib, f"nnstab_batch_step_{law}")
    st.argtypes = [lg, dp, ctypes.c_double, ctypes.c_double, dp, lg, dp]
    st.restype = ctypes.c_int
    return lib


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def batch_step(law: str, X: np.ndarray, t: float, dt: float, P: np.ndarray, lib: ctypes.CDLL | None = None
               ) -> np.ndarray:
    """One RK4 step for B robots: X (B, nx), P (B, np) -> X_next (B, nx)."""
    lib = lib or library(law)
    x = np.ascontiguousarray(np.asarray(X, dtype=float).T)
    p = np.ascontiguousarray(np.asarray(P, dtype=float).T)
    out = np.empty_like(x)
    rc = getattr(lib, f"nnstab_batch_step_{law}")(x.shape[1], _ptr(x), t, dt, _ptr(p), x.shape[1], _ptr(out))
    if rc:
        raise RuntimeError(f"nnstab_batch_step_{law} returned {rc}")
    return out.T.copy()


def simulate_many(law: str, X0: np.ndarray, P: np.ndarray, dt: float, n_logs: int, log_every: int, eps: float,
                  lib: ctypes.CDLL | None = None, final_state: bool = False):
    """n_logs * log_every RK4 steps for B robots from X0 (B, nx) with P (B, np): the metrics (B, NM) in
    the order of METRICS, and the final states (B, nx) when asked."""
    lib = lib or library(law)
    x = np.ascontiguousarray(np.asarray(X0, dtype=float).T)
    p = np.ascontiguousarray(np.asarray(P, dtype=float).T)
    b = x.shape[1]
    m = np.empty((len(METRICS), b))
    xf = np.empty_like(x) if final_state else None
    rc = getattr(lib, f"nnstab_batch_simulate_{law}")(b, _ptr(x), _ptr(p), b, dt, n_logs, log_every, eps, _ptr(m),
                                                       _ptr(xf))
    if rc:
        raise RuntimeError(f"nnstab_batch_simulate_{law} returned {rc}")
    return (m.T.copy(), xf.T.copy()) if final_state else m.T.copy()


class Runner:
    """The C runner of :mod:`nnstab_sym.simulation.study`: picklable (a Dask worker rebuilds/loads the
    library on first use), called as runner(law, X0, P, dt, n_logs, log_every, eps) -> metrics."""

    def __init__(self, opt: str = NATIVE_OPT):
        self.opt = opt

    def __call__(self, law, X0, P, dt, n_logs, log_every, eps):
        if law not in LAWS:
            raise UsageError(f"the batched kernel has no law '{law}'")
        return simulate_many(law, X0, P, dt, n_logs, log_every, eps, lib=library(law, self.opt))



def runner(opt: str = NATIVE_OPT) -> Runner:
    """The batched C runner of a study, its library built with the compiler options `opt` (NATIVE_OPT or
    VECMATH_OPT)."""
    return Runner(opt)



