"""The batched C kernel of a tracking design (law = "tracking", on any platform the simulator takes).

The same machinery as :mod:`.batched` (the lane functions of ``templates/nnstab_batch_core.c``,
:func:`.batched.lane_body` on CasADi's SX instruction list) applied to the design's own closed loop
(:func:`nnstab_sym.simulation.integrate.compiled_for`: its platform, N_h and reference curve), with the
tracking metrics of :func:`nnstab_sym.simulation.integrate.tracking_metrics` accumulated inside the
kernel at the rows ``nnstab simulate`` logs (see :data:`METRICS`).  The source is generated on demand
and built into ``generated/build/batch_design/`` under a name hashed from the source and the flags (not
committed: the committed ``generated/`` stays the paper's).  A lane equals the VM's RK4 step to ~1e-15
relative per step (the kernel's own exp, tanh, sin, cos); a run is replayed exactly through the same
kernel by :func:`trajectory`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import threading

import numpy as np

from ..errors import UsageError
from ..paths import generated_dir
from ..simulation.integrate import Trajectory, compiled_for
from . import templates
from .batched import (
    NATIVE_OPT,
    _out_rows,
    call_simulate,
    call_step,
    call_trajectory,
    compile_flags,
    core,
    kernel_source,
    lanes_rule,
)

LAWS = ("tracking",)

#: the metrics the kernel accumulates, in the order of its output rows (names as integrate.metrics gives them)
METRICS = (
    ("rms_position_error_after_transient", "RMS of ||(e1, e2)|| over the logged rows with t >= transient (m)"),
    ("max_position_error_after_transient", "max ||(e1, e2)|| over the logged rows with t >= transient (m)"),
    ("max_abs_e3_after_transient", "max |e3| over the logged rows with t >= transient (rad)"),
    ("time_within_band", "t from which ||(e1, e2)|| < band to the end (NaN: not within it at the end)"),
    ("final_ep_norm", "||e_p|| at the last logged row"),
    ("max_abs_tau", "max |tau_i| over the logged rows (N m)"),
    ("max_Z_norm", "max ||Z^|| over the logged rows"),
    ("finite", "1 if every state and output stayed finite, else 0"),
)

_LOCK = threading.Lock()
_LIBS: dict[tuple, ctypes.CDLL] = {}
_SOURCES: dict[tuple, str] = {}


def _key(sc) -> tuple:
    return (sc.law, sc.platform_ref, sc.n_hidden, sc.curve, sc.input_scale)


def check(sc) -> None:
    """Refuse (one-line :class:`UsageError`) a design the design kernel does not cover."""
    if sc.law not in LAWS:
        raise UsageError(f"{sc.name}: the batched design kernel is for a tracking design (task.kind = 'tracking'; "
                         f"got law {sc.law!r})")


def source(sc) -> str:
    """The C source of the design's batched kernel (cached per law, platform, N_h and reference: it depends on
    nothing else, not on the design's name, horizon, transient or band, so the designs that share a loop share
    one build)."""
    check(sc)
    key = _key(sc)
    if key not in _SOURCES:
        comp = compiled_for(sc)
        step, outs = comp.step, comp.outputs
        rows = _out_rows(outs)
        sizes = {outs.name_out(k): outs.nnz_out(k) for k in range(outs.n_out())}
        if sizes.get("e_p") != 3 or sizes.get("Z_norm") != 1 or "tau" not in sizes:
            raise RuntimeError(f"{sc.name}: the loop's outputs {sizes} are not tau, e_p (3), Z_norm (1), ...")
        about = (f"/* The batched kernel of a design's loop (law {sc.law}, platform {sc.platform}, "
                 f"N_h = {sc.n_hidden}, its reference).\n * Generated on demand by nnstab_sym.codegen.batched_design "
                 "from the SX instruction lists of its RK4 step and\n * of its loop's outputs (built under "
                 "generated/build/, not committed); do not edit. */")
        metrics = templates.fragment("nnstab_batch_metrics_tracking.c", n_tau=sizes["tau"], row_ep=rows["e_p"],
                                     row_tau=rows["tau"], row_z=rows["Z_norm"])
        _SOURCES[key] = kernel_source(about, lanes_rule(), core(sc.law, step, outs), metrics, ("transient", "band"),
                                      "nnstab_batchd_{}", "transient (s) and band (m) as the design's [task]")
    return _SOURCES[key]


def library(sc, opt: str = NATIVE_OPT) -> ctypes.CDLL:
    """The design's batched kernel compiled with `opt` into generated/build/batch_design/ (named by the
    hash of the source and flags; a stale build is never loaded) and loaded."""
    from . import cbuild

    src = source(sc)
    cc = cbuild.compiler()
    flags = compile_flags(opt, cc)
    h = hashlib.sha256("\0".join([cc, *flags, src]).encode()).hexdigest()[:16]
    if (h, opt) in _LIBS:
        return _LIBS[(h, opt)]
    folder = generated_dir() / "build" / "batch_design"
    out = folder / f"libnnstab_batchd-{h}.so"
    with _LOCK:
        if not out.exists():
            folder.mkdir(parents=True, exist_ok=True)
            tag = f"{os.getpid()}.{threading.get_ident()}"
            c_file = folder / f"nnstab_batchd-{h}.c"
            tmp_c = folder / f".{c_file.name}.{tag}"
            tmp_c.write_text(src)
            os.replace(tmp_c, c_file)
            tmp = out.with_name(f".{out.name}.{tag}")
            p = subprocess.run([cc, *flags, str(c_file), "-lm", "-o", str(tmp)], capture_output=True, text=True)
            if p.returncode:
                tmp.unlink(missing_ok=True)
                raise UsageError(f"building the batched design kernel failed: {cbuild.first_error(p, cc)}")
            os.replace(tmp, out)
        lib = ctypes.CDLL(str(out))
        dp, lg, d = ctypes.POINTER(ctypes.c_double), ctypes.c_long, ctypes.c_double
        lib.nnstab_batchd_simulate.argtypes = [lg, dp, dp, lg, d, lg, lg, d, d, dp, dp]
        lib.nnstab_batchd_step.argtypes = [lg, dp, d, d, dp, lg, dp]
        lib.nnstab_batchd_trajectory.argtypes = [dp, dp, d, lg, lg, dp, dp]
        for f in (lib.nnstab_batchd_simulate, lib.nnstab_batchd_step, lib.nnstab_batchd_trajectory):
            f.restype = ctypes.c_int
        _LIBS[(h, opt)] = lib
    return lib


def batch_step(sc, X: np.ndarray, t: float, dt: float, P: np.ndarray, lib: ctypes.CDLL | None = None) -> np.ndarray:
    """One RK4 step of the design's loop for B robots: X (B, nx), P (B, np) -> X_next (B, nx)."""
    return call_step((lib or library(sc)).nnstab_batchd_step, X, t, dt, P)


def simulate_many(sc, X0: np.ndarray, P: np.ndarray, n_logs: int, lib: ctypes.CDLL | None = None,
                  final_state: bool = False):
    """n_logs * sc.log_every RK4 steps at sc.dt for B robots from X0 (B, nx) with P (B, np): the metrics
    (B, len(METRICS)) in the order of METRICS (transient and band of the design), and the final states
    (B, nx) when asked."""
    return call_simulate((lib or library(sc)).nnstab_batchd_simulate, X0, P, len(METRICS),
                         (sc.dt, n_logs, sc.log_every, sc.transient, sc.band), final_state)


def trajectory(sc, mode: str, lib: ctypes.CDLL | None = None) -> Trajectory:
    """One run of a tracking design through its batched kernel (:func:`.batched.call_trajectory`)."""
    return call_trajectory((lib or library(sc)).nnstab_batchd_trajectory, sc, mode, compiled_for(sc))
