"""The batched C kernel: B robots per call, structure-of-arrays, vectorised across robots.

Generated from the very CasADi Functions the scalar C comes from (the RK4 step and the loop's
outputs of :func:`nnstab_sym.simulation.integrate.compiled`): CasADi's SX instruction list is
walked and emitted as one loop over a block of ``LANES`` robots whose iteration computes the
straight-line program for one robot in locals, so that the compiler vectorises it across robots
with no intrinsics.  The same body is emitted once more with one lane for the robots left over (the
scalar tail).  libm's exp, tanh, sin and cos do not vectorise: the kernel has its own (branch-free
plain C in ``templates/nnstab_batch.c``, within ~2 ulp of glibc's), sqrt is an instruction, and
divisions by one denominator share its reciprocal; the instructions are list-scheduled so that
independent chains interleave.  A lane therefore equals the scalar step to ~1e-15 relative per
step, not bit for bit (``tests/codegen/test_batched.py`` checks 1e-12); it is still IEEE operations in
program order, so a lane does not depend on its block, on the other lanes or on the CPU.

``nnstab_batch_simulate_<law>`` runs n_logs * log_every steps for B robots and accumulates the
per-run metrics of :func:`nnstab_sym.simulation.integrate.metrics` inside the kernel, at the rows
``nnstab simulate`` logs, without storing a trajectory.  :func:`runner` loads it (ctypes, which
releases the GIL, so chunks run on all cores from threads) for :mod:`nnstab_sym.simulation.study`.
A study's run is replayed exactly through the same kernel (:func:`trajectory`, one robot:
``nnstab simulate --backend batch``).
"""

from __future__ import annotations

import ctypes
import hashlib
import heapq
import math
import os
import re
import subprocess
import threading
from functools import cache

import casadi as ca
import numpy as np

from ..errors import UsageError
from ..paths import generated_dir
from ..simulation.closed_loop import PAPER_LAWS
from ..simulation.integrate import Trajectory, actuator_names, compiled, initial_state, param_vector, state_names
from . import templates

LANES = 8  # robots per vectorised block: the default of the C (NNSTAB_LANES; see templates/nnstab_batch_lanes.h)
LANES_AVX2 = 4  # ... and its value on AVX2 without AVX-512 (:func:`lanes` gives a build's)
LAWS = PAPER_LAWS  # the paper's laws, one kernel each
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
           ca.OP_AND: "(double)({a} != 0.0) * (double)({b} != 0.0)",
           ca.OP_OR: "nn_if((double)({a} != 0.0), 1.0, (double)({b} != 0.0))", ca.OP_POW: "pow({a}, {b})",
           ca.OP_CONSTPOW: "pow({a}, {b})", ca.OP_FMIN: "nn_fmin({a}, {b})", ca.OP_FMAX: "nn_fmax({a}, {b})",
           ca.OP_ATAN2: "atan2({a}, {b})", ca.OP_COPYSIGN: "copysign({a}, {b})", ca.OP_FMOD: "fmod({a}, {b})",
           ca.OP_IF_ELSE_ZERO: "nn_select({a}, {b})", ca.OP_HYPOT: "hypot({a}, {b})"}
_UNARY = {ca.OP_ASSIGN: "{a}", ca.OP_NEG: "-{a}", ca.OP_SQ: "{a} * {a}", ca.OP_TWICE: "2.0 * {a}",
          ca.OP_INV: "1.0 / {a}", ca.OP_NOT: "(double)({a} == 0.0)",
          ca.OP_SIGN: "nn_if((double)({a} < 0), -1.0, nn_if((double)({a} > 0), 1.0, {a}))",
          **{getattr(ca, f"OP_{n.upper()}"): f"{n}({{a}})" for n in
             ("exp", "log", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "fabs", "floor", "ceil",
              "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "erf", "log1p", "expm1")}}
#: the kernel's own exp, tanh, sin, cos (static inline in the template: branch-free plain C the compiler
#: vectorises, within ~2 ulp of libm); lane-uniform values (of t, dt and constants) still call libm
_OWN = {ca.OP_EXP: "nn_exp({a})", ca.OP_TANH: "nn_tanh({a})", ca.OP_SIN: "NN_SIN({a})", ca.OP_COS: "NN_COS({a})"}


def _const(v: float) -> str:
    if not math.isfinite(v):
        raise RuntimeError(f"a non-finite constant {v} in the program")
    return repr(float(v))


#: operations that are library calls: each gets a loop of its own (a loop with a call does not vectorise).
#: exp, tanh, sin, cos are the kernel's own (_OWN), sqrt is an instruction (with -fno-math-errno), fmin and
#: fmax selects, and x^c for c in quarters a product of sqrt: none of those cuts the loop
_CALLS = {getattr(ca, f"OP_{n.upper()}") for n in
          ("log", "tan", "asin", "acos", "atan", "sinh", "cosh", "asinh", "acosh", "atanh", "erf", "log1p",
           "expm1", "pow", "constpow", "atan2", "hypot", "fmod", "floor", "ceil")}


def _quarter_power(a: str, c: float) -> str | None:
    """a^c without pow for c = m/4, 0 < |m| <= 16: a product of a, sqrt(a) and sqrt(sqrt(a)) (each
    correctly rounded: within ~3 ulp of pow), with pow's values at -0, -inf and negative a (NaN for a
    non-integer c); for c < 0, 1 / the product, which is 0 where pow's result is subnormal (< 2.3e-308).
    None for another c (pow is called)."""
    m = c * 4
    if not m.is_integer() or m == 0 or abs(m) > 16:
        return None
    m = int(m)
    whole, quarters = divmod(abs(m), 4)
    if quarters:
        s = f"nn_pow_base({a})"  # -0 -> +0, -inf -> +inf: pow's results there; a < 0 -> sqrt gives NaN
        factors = [s] * whole + [f"sqrt({s})"] * (quarters >> 1) + [f"sqrt(sqrt({s}))"] * (quarters & 1)
    else:
        factors = [a] * whole
    e = " * ".join(factors)
    return f"(1.0 / ({e}))" if m < 0 else f"({e})"


#: issue-order latencies (cycles, roughly those of a current x86 core) for the list scheduler
_LATENCY = {ca.OP_INPUT: 5, ca.OP_OUTPUT: 0, ca.OP_DIV: 14, ca.OP_INV: 14, ca.OP_SQRT: 18, ca.OP_EXP: 110,
            ca.OP_TANH: 130, ca.OP_SIN: 90, ca.OP_COS: 90, ca.OP_CONSTPOW: 45}
SCHEDULE = True  # False: CasADi's order, for comparison (4-6 % slower per robot-step on the bench machine)
ISSUE_WIDTH = 2


def _schedule(ops: list[int], uses: list[list[int]], uni: list[bool]) -> list[int]:
    """The lane-varying instructions in a list-scheduled order: each cycle issues up to ISSUE_WIDTH
    instructions whose operands are ready, the one with the longest path to the end first.  CasADi's
    order finishes one chain before it starts the next, farther apart than an out-of-order core looks
    ahead; interleaving independent chains (the hidden units' exp, the four sin/cos) hides their latency.
    An input is read just before its first use (not scheduled: read early, it would only take a register)."""
    n = len(ops)
    lat = [_LATENCY.get(op, 4) for op in ops]
    users: list[list[int]] = [[] for _ in range(n)]
    n_deps = [0] * n
    for k in range(n):
        if uni[k] or ops[k] == ca.OP_INPUT:
            continue
        for d in set(uses[k]):
            if not uni[d] and ops[d] != ca.OP_INPUT:
                users[d].append(k)
                n_deps[k] += 1
    height = [0] * n
    for k in range(n - 1, -1, -1):
        if not uni[k]:
            height[k] = lat[k] + max((height[u] for u in users[k]), default=0)
    ready_at = [0] * n
    waiting = [(-height[k], k) for k in range(n) if not uni[k] and ops[k] != ca.OP_INPUT and n_deps[k] == 0]
    heapq.heapify(waiting)
    pending: list[tuple[int, int, int]] = []  # (cycle the operands are ready, -height, k)
    order: list[int] = []
    read: set[int] = set()
    cycle = 0
    while waiting or pending:
        while pending and pending[0][0] <= cycle:
            _, h, k = heapq.heappop(pending)
            heapq.heappush(waiting, (h, k))
        for _ in range(ISSUE_WIDTH):
            if not waiting:
                break
            _, k = heapq.heappop(waiting)
            for d in uses[k]:
                if ops[d] == ca.OP_INPUT and not uni[d] and d not in read:
                    read.add(d)
                    order.append(d)
            order.append(k)
            for u in users[k]:
                ready_at[u] = max(ready_at[u], cycle + lat[k])
                n_deps[u] -= 1
                if n_deps[u] == 0:
                    heapq.heappush(pending, (ready_at[u], -height[u], u))
        cycle += 1
    return order


def lane_body(f: ca.Function, inputs: list[str | None], out_row: list[int], block: bool = True) -> str:
    """The body of a block function for ``f``: the SX instructions as one loop over NL lanes.

    Each iteration computes the straight-line program for one lane in locals, so that the compiler
    vectorises it across lanes.  exp, tanh, sin, cos are the kernel's own inline functions and sqrt an
    instruction, so the loop is cut only at a remaining library call (log, pow of another exponent, ...):
    a call is a loop of its own, and a value used beyond its run goes through ``w[slot][lane]``
    (CasADi's work-vector slots).  Divisions by one denominator share its reciprocal (a * (1/b): one
    division instead of several, within 1.5 ulp of a / b), computed once per call for a lane-uniform one.

    block: the vectorised body (sin and cos by their fast reduction, valid for |x| <= NN_TRIG_MAX; the
    function returns nonzero when a lane had a larger finite argument, and its caller redoes the block
    with the exact body); otherwise the exact body (NN_SIN, NN_COS call libm beyond NN_TRIG_MAX), used
    for one lane at a time.

    ``inputs[i]`` names the C array of input i (entry j of lane l at ``name[j * ld + l]``) or is None
    for a scalar input broadcast to all lanes (the C parameter ``s<i>``); output k, entry j is row
    ``out_row[k] + j`` of the output array ``o`` (``o[row][lane]``)."""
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
    # the reaching definition of every operand
    last: dict[int, int] = {}
    uses: list[list[int]] = []
    for k in range(n):
        nin = reads.get(ops[k], 2 if ops[k] in _BINARY else 1)
        uses.append([last[a] for a in ins[k][:nin]])
        if ops[k] != ca.OP_OUTPUT:
            last[outs[k][0]] = k
    # x^c by sqrt for c in quarters (the exponent is a constant of the program)
    qpow: dict[int, str] = {}
    for k in range(n):
        if ops[k] == ca.OP_CONSTPOW and not uni[k] and ops[uses[k][1]] == ca.OP_CONST:
            e = _quarter_power("{a}", float(f.instruction_constant(uses[k][1])))
            if e is not None:
                qpow[k] = e
    calls = {k for k in range(n) if not uni[k] and ops[k] in _CALLS and k not in qpow}
    # runs: maximal ranges of non-call instructions; a call is a run of its own
    seg, s = [], 0
    for k in range(n):
        if uni[k]:
            seg.append(-1)
        elif k in calls:
            s += 1
            seg.append(s)
            s += 1
        else:
            seg.append(s)
    escapes = {d for k in range(n) for d in uses[k]
               if not uni[d] and (seg[d] != seg[k] or k in calls or d in calls)}
    # shared reciprocals: a denominator of two or more lane-varying divisions (or 1/b) in one run
    den_uses: dict[tuple[int, int], int] = {}
    for k in range(n):
        if uni[k]:
            continue
        d = uses[k][1] if ops[k] == ca.OP_DIV else uses[k][0] if ops[k] == ca.OP_INV else None
        if d is not None:
            key = (d, -1 if uni[d] else seg[k])
            den_uses[key] = den_uses.get(key, 0) + 1
    shared = {key for key, c in den_uses.items() if c >= 2}
    written = set()
    n_out = sum(f.nnz_out(k) for k in range(f.n_out()))
    for k in range(n):
        if ops[k] == ca.OP_OUTPUT:
            kk, nz = outs[k]
            sp_out = f.sparsity_out(kk)
            written.add(out_row[kk] + (nz if sp_out.is_dense() else sp_out.row()[nz]))
    trig = block and any(not uni[k] and ops[k] in (ca.OP_SIN, ca.OP_COS) for k in range(n))
    lines = ["  int l;"]
    if escapes:
        lines.insert(0, f"  double w[{max(int(f.sz_w()), 1)}][NL];")
    if trig:
        lines.insert(0, "  double big[NL], any = 0.0;")
    lines += [f"  LOOP o[{j}][l] = 0.0;" for j in range(n_out) if j not in written]
    if trig:
        lines.append("  LOOP big[l] = 0.0;")

    def val(d: int, k: int) -> str:
        if uni[d]:
            return f"u{d}"
        slot = outs[d][0]
        return f"w[{slot}][l]" if (seg[d] != seg[k] or d in calls or k in calls) else f"a{d}"

    body: list[str] = []

    def close():
        if body:
            lines.append("  LOOP {")
            lines.extend(body)
            lines.append("  }")
            body.clear()

    head = len(lines)
    prev = None
    recips: set[tuple[int, int]] = set()
    flagged: set[int] = set()
    order = list(range(n))
    if SCHEDULE and not calls:  # one loop of SSA locals: any order that respects the uses is the same program
        order = [k for k in range(n) if uni[k]] + _schedule(ops, uses, uni)
    for k in order:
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
            body.append(f"    o[{row}][l] = {a[0]};")
            continue
        den = None
        if not uni[k] and op in (ca.OP_DIV, ca.OP_INV):
            d = uses[k][1] if op == ca.OP_DIV else uses[k][0]
            key = (d, -1 if uni[d] else seg[k])
            if key in shared:
                den = f"r{d}"
                if key not in recips:
                    recips.add(key)
                    if uni[d]:
                        lines.insert(head, f"  const double r{d} = 1.0 / u{d};")
                        head += 1
                    else:
                        body.append(f"    const double r{d} = 1.0 / {val(d, k)};")
        if op == ca.OP_INPUT:
            i, nz = ins[k]
            e = f"s{i}" if inputs[i] is None else f"{inputs[i]}[{nz} * ld + l]"
        elif op == ca.OP_CONST:
            e = _const(f.instruction_constant(k))
        elif den is not None:
            e = f"{a[0]} * {den}" if op == ca.OP_DIV else den
        elif k in qpow:
            e = qpow[k].format(a=a[0])
        elif not uni[k] and op in _OWN:
            e = _OWN[op].format(a=a[0])
            if trig and op in (ca.OP_SIN, ca.OP_COS) and uses[k][0] not in flagged:
                flagged.add(uses[k][0])
                body.append(f"    big[l] += nn_trig_big({a[0]});")
        elif op in _BINARY:
            e = _BINARY[op].format(a=a[0], b=a[1])
        elif op in _UNARY:
            e = _UNARY[op].format(a=a[0])
        else:
            raise RuntimeError(f"{f.name()}: SX operation {op} has no batched C form")
        if uni[k]:
            lines.insert(head, f"  const double u{k} = {e};")
            head += 1
        elif k in calls:
            body.append(f"    w[{outs[k][0]}][l] = {e};")
        else:
            body.append(f"    const double a{k} = {e};")
            if k in escapes:
                body.append(f"    w[{outs[k][0]}][l] = a{k};")
    close()
    if trig:
        lines += ["  LOOP any += big[l];", "  return any != 0.0;"]
    else:
        lines.append("  return 0;")
    return "\n".join(_drop_unused(lines))


def _drop_unused(lines: list[str]) -> list[str]:
    """Without the lane-uniform values nothing reads (an exponent of x^c done by sqrt, a denominator whose
    reciprocal replaced it): unused variables are an error under -Werror."""
    defs = re.compile(r"^  const double ((?:u|r)\d+) = ")
    while True:
        text = "\n".join(lines)
        counts: dict[str, int] = {}
        for name in re.findall(r"\b[ur]\d+\b", text):
            counts[name] = counts.get(name, 0) + 1
        keep = [ln for ln in lines if not ((m := defs.match(ln)) and counts[m.group(1)] == 1)]
        if len(keep) == len(lines):
            return lines
        lines = keep


def _out_rows(f: ca.Function) -> dict[str, int]:
    rows, r = {}, 0
    for k in range(f.n_out()):
        rows[f.name_out(k)] = r
        r += f.nnz_out(k)
    return rows


def core(law: str, step: ca.Function, outs: ca.Function) -> str:
    """The lane functions of a loop (``templates/nnstab_batch_core.c``): the kernel's own exp, tanh, sin,
    cos and selects, and the RK4 step and the loop's outputs for a block of lanes and for one lane, from
    the SX instruction lists of `step` (x, t, dt, p) and `outs` (x, t, p)."""
    rows = _out_rows(outs)
    out_rows = [rows[outs.name_out(k)] for k in range(outs.n_out())]
    return templates.render(
        "nnstab_batch_core.c", law=law, nx=step.size1_in(0), n_p=step.size1_in(3),
        n_o=sum(outs.nnz_out(k) for k in range(outs.n_out())),
        step_block=lane_body(step, ["x", None, None, "p"], [0]),
        step_one=lane_body(step, ["x", None, None, "p"], [0], block=False),
        out_block=lane_body(outs, ["x", None, "p"], out_rows),
        out_one=lane_body(outs, ["x", None, "p"], out_rows, block=False))


def kernel_source(about: str, preamble: str, lane_functions: str, metrics: str, metric_args: tuple[str, ...],
                  names: str, metric_doc: str) -> str:
    """The C of one batched kernel (``templates/nnstab_batch.c``), the same for every kernel but for its metrics.

    Parameters
    ----------
    about : str
        The file's opening comment.
    preamble : str
        What comes after the system includes (the kernels' header, or the lane-count rule).
    lane_functions : str
        The loop's lane functions (:func:`core`).
    metrics : str
        The metrics' C: ``lane_acc``, ``acc_start``, ``observe`` and ``acc_metrics`` (a
        ``templates/nnstab_batch_metrics_*.c`` fragment).
    metric_args : tuple of str
        The names of the metrics' double arguments (``eps``; ``transient``, ``band``).
    names : str
        The exported functions' names with ``{}`` for step, simulate and trajectory.
    metric_doc : str
        What the metrics' arguments are, for the simulate function's comment.

    Returns
    -------
    str
        The C source.
    """
    return templates.render(
        "nnstab_batch.c", about=about, preamble=preamble, core=lane_functions, metrics=metrics,
        metric_params=", ".join(f"double {a}" for a in metric_args), metric_args=", ".join(metric_args),
        fn_step=names.format("step"), fn_simulate=names.format("simulate"), fn_trajectory=names.format("trajectory"),
        metric_doc=metric_doc)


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
        metrics = templates.fragment("nnstab_batch_metrics_point.c", row_tau=rows["tau"], row_ep=rows["e_p"],
                                     row_ec=rows["e_c"], row_z=rows["Z_norm"], row_g=rows["g"])
        files[f"nnstab_batch_{law}.c"] = kernel_source(
            f"/* The batched kernel of the {law} loop (see nnstab_batch.h).\n * Generated by `nnstab codegen` from "
            f"the SX instruction lists of nnstab_step_{law} and of the\n * loop's outputs; do not edit. */",
            '#include "nnstab_batch.h"', core(law, step, outs), metrics, ("eps",), f"nnstab_batch_{{}}_{law}",
            "eps (m) the radius of the ball of the metrics")
        protos.append(templates.render("nnstab_batch_proto.h", law=law, n_o=sum(sizes.values())))
    metric_lines = "\n".join(f" *   {i}  {n}: {d}" for i, (n, d) in enumerate(METRICS))
    files["nnstab_batch.h"] = templates.render("nnstab_batch.h", lanes=lanes_rule(), nx=nx, n_p=n_p, nm=len(METRICS),
                                               metric_lines=metric_lines, prototypes="\n".join(protos))
    return files


def lanes_rule() -> str:
    """The C that sets NNSTAB_LANES (``templates/nnstab_batch_lanes.h``), for the kernels' header and the
    design kernel's source.

    Returns
    -------
    str
        The preprocessor lines, without a final newline.
    """
    return templates.render("nnstab_batch_lanes.h", lanes=LANES, lanes_avx2=LANES_AVX2).rstrip("\n")


def names() -> list[str]:
    """The generated C sources' stems (for the Makefile and CMake lists)."""
    return [f"nnstab_batch_{law}" for law in LAWS]


def file_names() -> list[str]:
    """The files :func:`sources` writes into generated/."""
    return [f"{n}.c" for n in names()] + ["nnstab_batch.h"]


# ------------------------------------------------------------------------------ loading the kernel
#: the build of generated/ the studies and the bench load: optimised for this CPU; the results do
#: not depend on it (IEEE operations in program order, no contraction, no fast-math).  -fno-math-errno
#: makes sqrt an instruction and -fno-trapping-math lets gcc if-convert the selects on SSE2/AVX2
#: targets; neither changes a result.  GCC_SCHEDULE: GCC's instruction scheduling before register
#: allocation, register-pressure aware (it reorders, it changes no result): measured faster on AVX2
#: (`nnstab bench` times the kernel without it too); :func:`compile_flags` drops it for a compiler that
#: is not GCC (clang warns on it)
GCC_SCHEDULE = "-fschedule-insns -fsched-pressure"
PORTABLE_OPT = "-O2 -ffp-contract=off -fno-math-errno -fno-trapping-math"
NATIVE_OPT = f"-O3 -march=native -ffp-contract=off -fno-math-errno -fno-trapping-math {GCC_SCHEDULE}"

_LOCK = threading.Lock()


@cache
def _predefined(cc: str, opt: str, header: str | None = None) -> dict[str, str]:
    """The macros the compiler `cc` defines with the options `opt` (and after including `header`)."""
    src = f'#include "{header}"\n' if header else ""
    p = subprocess.run([cc, *opt.split(), "-I", str(generated_dir()), "-dM", "-E", "-x", "c", "-"], input=src,
                       capture_output=True, text=True)
    if p.returncode:
        from . import cbuild

        raise UsageError(f"the C compiler refused the options '{opt}': {cbuild.first_error(p, cc)}")
    macros = {}
    for line in p.stdout.splitlines():
        parts = line.split(None, 2)
        if len(parts) >= 2 and parts[0] == "#define":
            macros[parts[1]] = parts[2] if len(parts) == 3 else ""
    return macros


def is_gcc(cc: str) -> bool:
    """Whether the compiler `cc` is GCC (not clang or another compiler that defines ``__GNUC__`` too).

    Parameters
    ----------
    cc : str
        The compiler's command.

    Returns
    -------
    bool
        False too when `cc` does not run as a C compiler.
    """
    try:
        m = _predefined(cc, "")
    except UsageError:  # not a working compiler: the build that follows says so, in its own words
        return False
    return "__GNUC__" in m and not any(k in m for k in ("__clang__", "__INTEL_COMPILER", "__INTEL_LLVM_COMPILER"))


def compile_flags(opt: str, cc: str, openmp: bool = False) -> list[str]:
    """The flags of a batched kernel's shared library built with `opt`.

    Parameters
    ----------
    opt : str
        The optimisation options (:data:`NATIVE_OPT`, :data:`PORTABLE_OPT`, ...); the options of
        :data:`GCC_SCHEDULE` are left out for a compiler that is not GCC.
    cc : str
        The compiler's command.
    openmp : bool
        Whether to add ``-fopenmp``.

    Returns
    -------
    list of str
        Strict C99 and its warnings as errors, the options, ``-fPIC -shared``.
    """
    gcc_only = set(GCC_SCHEDULE.split())
    options = [f for f in opt.split() if is_gcc(cc) or f not in gcc_only]
    return ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *options, "-fPIC", "-shared",
            *(["-fopenmp"] if openmp else [])]


def lanes(opt: str = NATIVE_OPT) -> int:
    """The robots per vectorised block (NNSTAB_LANES) of the kernels built with `opt` by this compiler.

    Parameters
    ----------
    opt : str
        The build's options (``-march=native``, ``-DNNSTAB_LANES=n``, ...).

    Returns
    -------
    int
        NNSTAB_LANES as generated/nnstab_batch.h sets it for that build.
    """
    from . import cbuild

    cc = cbuild.compiler()
    options = " ".join(f for f in compile_flags(opt, cc) if f not in ("-shared", "-Werror"))
    return int(_predefined(cc, options, "nnstab_batch.h")["NNSTAB_LANES"])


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
    flags = compile_flags(opt, cc, openmp)
    libs = ["-lm"]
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
    tr = getattr(lib, f"nnstab_batch_trajectory_{law}")
    tr.argtypes = [dp, dp, ctypes.c_double, lg, lg, dp, dp]
    tr.restype = ctypes.c_int
    return lib


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def call_step(fn, X: np.ndarray, t: float, dt: float, P: np.ndarray) -> np.ndarray:
    """One RK4 step for B robots through a kernel's step function `fn` (ctypes): X (B, nx), P (B, np) ->
    X_next (B, nx). Shared by every batched kernel (the paper's laws', a design's)."""
    x = np.ascontiguousarray(np.asarray(X, dtype=float).T)
    p = np.ascontiguousarray(np.asarray(P, dtype=float).T)
    out = np.empty_like(x)
    rc = fn(x.shape[1], _ptr(x), t, dt, _ptr(p), x.shape[1], _ptr(out))
    if rc:
        raise RuntimeError(f"{fn.__name__} returned {rc}")
    return out.T.copy()


def call_simulate(fn, X0: np.ndarray, P: np.ndarray, n_metrics: int, args: tuple, final_state: bool = False):
    """A kernel's whole runs for B robots from X0 (B, nx) with P (B, np) through its simulate function `fn`
    (ctypes), which takes `args` (dt, n_logs, log_every and its metrics' own) between the robots and the
    outputs: the metrics (B, n_metrics), and the final states (B, nx) when asked."""
    x = np.ascontiguousarray(np.asarray(X0, dtype=float).T)
    p = np.ascontiguousarray(np.asarray(P, dtype=float).T)
    b = x.shape[1]
    m = np.empty((n_metrics, b))
    xf = np.empty_like(x) if final_state else None
    rc = fn(b, _ptr(x), _ptr(p), b, *args, _ptr(m), _ptr(xf))
    if rc:
        raise RuntimeError(f"{fn.__name__} returned {rc}")
    return (m.T.copy(), xf.T.copy()) if final_state else m.T.copy()


def call_trajectory(fn, sc, mode: str, comp) -> Trajectory:
    """One run of design `sc` under controller `mode` through a kernel's trajectory function `fn` (ctypes; one
    robot: the scalar tail, equal to any lane of a block bit for bit), logged as
    :func:`nnstab_sym.simulation.integrate.simulate` logs it: the state and the loop's outputs of `comp` (the
    compiled loop the kernel was generated from) at the rows t = 0, log_every * dt, ..."""
    per_log = sc.log_every
    n_logs = max(1, sc.n_steps // per_log)
    x0 = np.ascontiguousarray(initial_state(sc), dtype=float)
    p = np.ascontiguousarray(param_vector(sc, mode), dtype=float)
    outs = comp.outputs
    n_o = sum(outs.nnz_out(k) for k in range(outs.n_out()))
    X = np.empty((n_logs + 1, len(x0)))
    O = np.empty((n_logs + 1, n_o))  # noqa: E741
    rc = fn(_ptr(x0), _ptr(p), sc.dt, n_logs, per_log, _ptr(X), _ptr(O))
    if rc:
        raise RuntimeError(f"{fn.__name__} returned {rc}")
    rows = _out_rows(outs)
    out = {outs.name_out(k): O[:, rows[outs.name_out(k)]:rows[outs.name_out(k)] + outs.nnz_out(k)].copy()
           for k in range(outs.n_out())}
    t_logs = sc.dt * per_log * np.arange(n_logs)
    t = np.concatenate([[0.0], t_logs + sc.dt * per_log])
    return Trajectory(mode, t, X, out, state_names(comp.model), actuator_names(sc))


def batch_step(law: str, X: np.ndarray, t: float, dt: float, P: np.ndarray, lib: ctypes.CDLL | None = None
               ) -> np.ndarray:
    """One RK4 step for B robots: X (B, nx), P (B, np) -> X_next (B, nx)."""
    return call_step(getattr(lib or library(law), f"nnstab_batch_step_{law}"), X, t, dt, P)


def simulate_many(law: str, X0: np.ndarray, P: np.ndarray, dt: float, n_logs: int, log_every: int, eps: float,
                  lib: ctypes.CDLL | None = None, final_state: bool = False):
    """n_logs * log_every RK4 steps for B robots from X0 (B, nx) with P (B, np): the metrics (B, NM) in
    the order of METRICS, and the final states (B, nx) when asked."""
    return call_simulate(getattr(lib or library(law), f"nnstab_batch_simulate_{law}"), X0, P, len(METRICS),
                         (dt, n_logs, log_every, eps), final_state)


def trajectory(sc, mode: str, lib: ctypes.CDLL | None = None) -> Trajectory:
    """One run of a scenario through the batched kernel (:func:`call_trajectory`). A study's row is this run's
    metrics, so replaying a run this way reproduces the row exactly. A tracking design runs through its own
    kernel (:func:`.batched_design.trajectory`; :func:`.batch_runs.trajectory` picks)."""
    if sc.law not in LAWS or not sc.platform_decl.paper_base or sc.n_hidden != N_HIDDEN or sc.curve is not None \
            or sc.input_scale is not None:
        raise UsageError(f"{sc.name}: the batched kernel is for the paper's base with the laws "
                         f"{', '.join(LAWS)}, N_h = {N_HIDDEN} and the unscaled NN input, or a tracking design")
    lib = lib or library(sc.law)
    return call_trajectory(getattr(lib, f"nnstab_batch_trajectory_{sc.law}"), sc, mode, compiled(sc.law, N_HIDDEN))
