"""CVODES on a switched closed loop as a hybrid system: the reference of the integration checks over the whole run.

The smooth law switches g of (23c) between sin t (``‖e_p‖ ≥ ε``) and 0: the right-hand side is discontinuous on the
surface ``gap(x) = ‖e_p‖ − ε = 0``, and CVODES, which assumes a smooth right-hand side, cannot step across it (it
stopped with too much work where the switch chatters). Here CVODES integrates one mode at a time, with g fixed
(the loop's SymPy right-hand side with the switch's condition replaced by a mode, :func:`switching`), and each
switch is an event: the first of the sample times (every RK4 step, :data:`SAMPLES_PER_STEP`) at which the mode's
condition fails brackets it, a root-finder (Illinois regula falsi on CVODES's own solution, each try integrated from the
bracket's left end) locates it to a few ulps of t, and CVODES restarts there in the new mode.

Where both modes' vector fields point into the surface (the rate of the gap is negative with g on and positive
with g off) the switching system is Zeno: a switch-by-switch solution cannot pass that point in bounded work (each
switch is followed by another after a time that tends to 0). There the reference follows Filippov's sliding
solution, the convex combination ``α f_on + (1 − α) f_off`` that keeps the gap's rate 0 (the limit of the
chattering of any fixed-step scheme, RK4 included, as dt → 0), until one field turns (α reaches 0 or 1), and says
so: :class:`HybridRun` counts the switches, the sliding stretches and their total time. The number of events is
bounded (``max_events``); a run that reaches the bound stops there and says how far it got
(``complete`` false, ``t_reached``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import sympy as sp

from ..model import lowering
from ..model.symbols import t as t_sym
from .integrate import REFERENCE_OPTS, Compiled, compiled_for, initial_state, param_vector
from .scenario import Design

#: the sign of the switch function is checked this many times per RK4 step of the scenario: once, at the times RK4
#: steps to (CVODES's own steps are ~1 ms here; the samples are interpolated outputs and do not shorten them)
SAMPLES_PER_STEP = 1
#: at most this many events (switches, entries into and exits from sliding) per run: bounded work
MAX_EVENTS = 2000
ON, OFF, SLIDE = "on", "off", "slide"
#: samples per CVODES call: short after an event, growing while none comes (a call that runs past the next event
#: integrates the mode's field in vain up to its end); capped at _WINDOW_DOUBLES states per call (8 MiB)
_WINDOWS = (16, 128, 1024)
_WINDOW_DOUBLES = 2**20
_ROOT_ITER = 80
_MAP = 1024  # states per evaluation of the switch function (or the rates) by a CasADi map
#: CVODES's options here: the references' (Adams, 1e-14), at most 2000 steps per sample interval (one RK4 step:
#: a window that runs past an event into a field that does not apply there gives up soon and is retried shorter),
#: SUNDIALS's own messages off (such a retry is not an error of the run; a real failure is raised as before)
_OPTS = REFERENCE_OPTS | {"max_num_steps": 2000, "disable_internal_warnings": True}


@dataclass(frozen=True)
class Switching:
    """The lowered functions of a switched loop as a hybrid system: the switch function (≥ 0: g on), the right-hand
    side in a fixed mode (σ > 0: g on, else off), the rates of the switch function along each mode's field and
    Filippov's sliding field."""
    gap: ca.Function  # (x, t, p) -> ‖e_p‖ − ε
    rhs: ca.Function  # (x, sigma, t, p) -> xdot with g fixed by the mode
    rates: ca.Function  # (x, t, p) -> (d_on, d_off): d gap / dt along f_on and f_off
    slide: ca.Function  # (x, t, p) -> xdot = α f_on + (1 − α) f_off, α = d_off / (d_off − d_on)


_SWITCHING: dict[int, Switching] = {}


def switching(comp: Compiled) -> Switching | None:
    """The hybrid form of a loop whose law switches (:attr:`~.closed_loop.ClosedLoopModel.switch`), lowered from
    the same SymPy right-hand side with the switch's condition replaced by the mode σ > 0; None for a loop without
    a switch (cached per loop)."""
    m = comp.model
    if m.switch is None:
        return None
    if id(comp.rhs) not in _SWITCHING:
        sigma = sp.Symbol("sigma_mode", real=True)
        staged = m.stages.specialised({m.switch: sigma > 0})
        ins = [("x", m.state), ("t", [t_sym]), ("p", m.params)]
        rhs = lowering.function("closed_loop_rhs_mode", [ins[0], ("sigma", [sigma]), *ins[1:]], [("xdot", m.rhs)],
                                staged)
        gap = lowering.function("switch_gap", ins, [("gap", m.switch.gts - m.switch.lts)], m.stages)
        x, tt, p = ca.SX.sym("x", m.n_state), ca.SX.sym("t"), ca.SX.sym("p", len(m.params))
        f_on, f_off, g = rhs(x, 1, tt, p), rhs(x, -1, tt, p), gap(x, tt, p)
        gx, gt = ca.jacobian(g, x), ca.jacobian(g, tt)
        d_on, d_off = gx @ f_on + gt, gx @ f_off + gt
        # α = d_off / (d_off − d_on) in (0, 1) while sliding; clamped outside, where CVODES may try states past an
        # exit (the field is then f_on or f_off, continuous across d_off − d_on = 0; the window after the exit is
        # not used)
        den = d_off - d_on
        alpha = ca.if_else(den > 0, ca.fmin(ca.fmax(d_off / ca.if_else(den > 0, den, 1), 0), 1),
                           ca.if_else(d_off > 0, 1, 0))
        rates = ca.Function("switch_rates", [x, tt, p], [d_on, d_off], ["x", "t", "p"], ["d_on", "d_off"])
        slide = ca.Function("closed_loop_rhs_sliding", [x, tt, p], [ca.cse(alpha * f_on + (1 - alpha) * f_off)],
                            ["x", "t", "p"], ["xdot"])
        _SWITCHING[id(comp.rhs)] = Switching(gap, rhs, rates, slide)
    return _SWITCHING[id(comp.rhs)]


@dataclass
class HybridRun:
    """CVODES on a switched loop at the requested times: ``X`` (rows for the times up to ``t_reached``), the switches
    of g between on and off (transversal crossings of the surface), the sliding stretches (Zeno as a switching
    system: Filippov's solution there) with their total time and first entry, the events in order (t, from mode,
    to mode), and whether the whole horizon was covered within ``max_events``."""
    X: np.ndarray
    switches: int
    slides: int
    slide_time: float
    t_reached: float
    complete: bool
    max_events: int
    events: list[tuple[float, str, str]] = field(default_factory=list)
    #: the rates (d_on, d_off) of the switch function along the two modes' fields where sliding first begins
    slide_rates: tuple[float, float] | None = None

    @property
    def first_slide(self) -> float | None:
        """The time the run first enters sliding (None: never)."""
        return next((t for t, _a, b in self.events if b == SLIDE), None)


class _Hybrid:
    """One hybrid integration: CVODES calls per mode, the event search and the bookkeeping."""

    def __init__(self, comp: Compiled, sw: Switching, pv: np.ndarray) -> None:
        self.comp, self.sw, self.pv = comp, sw, pv
        self.n = comp.model.n_state
        self._maps: dict[tuple[int, int], _Buffered] = {}
        self._integrators: dict[tuple, _Buffered] = {}

    # ---- CVODES
    def _integrator(self, mode: str, grid: tuple[float, ...]) -> _Buffered:
        """CVODES in a mode over [0, grid[-1]] in units of a span, from t_a (parameters t_a, span, σ after p)."""
        kind = SLIDE if mode == SLIDE else "switched"
        key = (kind, grid)
        if key not in self._integrators:  # one run's: freed with it (they hold ~2 MiB each at N_h = 10)
            x, tt = ca.SX.sym("x", self.n), ca.SX.sym("t")
            p, (ta, span, sigma) = ca.SX.sym("p", len(self.pv)), (ca.SX.sym(n) for n in ("t_a", "span", "sigma"))
            at = ta + span * tt
            f = self.sw.slide(x, at, p) if mode == SLIDE else self.sw.rhs(x, sigma, at, p)
            dae = {"x": x, "t": tt, "p": ca.vertcat(p, ta, span, sigma), "ode": span * f}
            self._integrators[key] = _Buffered(ca.integrator(f"hybrid_{kind}", "cvodes", dae, 0.0, list(grid), _OPTS))
        return self._integrators[key]

    def _run(self, mode: str, ta: float, xa: np.ndarray, span: float, grid: tuple[float, ...]) -> np.ndarray:
        out = np.empty((len(grid), self.n))  # row-major (k, n): CasADi's column-major n x k, written in place
        p = np.concatenate([self.pv, [ta, span, 1.0 if mode == ON else -1.0]])
        self._integrator(mode, grid)({0: np.ascontiguousarray(xa, dtype=float), 2: p}, {0: out})
        return out

    def hop(self, mode: str, ta: float, xa: np.ndarray, tb: float) -> np.ndarray:
        """The state at tb from xa at ta in a mode (one CVODES call over [ta, tb])."""
        return self._run(mode, ta, xa, tb - ta, (1.0,))[0]

    def window(self, mode: str, ta: float, xa: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """The states at the times ts (after ta) from xa at ta in a mode, (len(ts), n) (one CVODES call; on a
        uniform grid in units of its spacing, so that the windows of one length share an integrator)."""
        h = float(ts[-1] - ta) / len(ts)  # the mean spacing: ts[1] - ts[0] is off by an ulp of t, k of them by k ulps
        rel = (ts - ta) / h
        steps = np.arange(1, len(ts) + 1, dtype=float)
        grid = tuple(steps) if np.abs(rel - steps).max() <= 1e-9 * len(ts) else tuple(np.round(rel, 12))
        return self._run(mode, ta, xa, h, grid)

    def margin(self, mode: str, X: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """How far each state is inside the mode's region (valid: ≥ 0 for on, > 0 for off and slide), evaluated in
        chunks of at most :data:`_MAP` states (a CasADi map over 42 799 states held 128 MiB)."""
        f = self.sw.rates if mode == SLIDE else self.sw.gap
        X, ts = np.ascontiguousarray(X, dtype=float), np.ascontiguousarray(ts, dtype=float)
        outs = [np.empty(len(ts)) for _ in range(f.n_out())]
        for a in range(0, len(ts), _MAP):
            k = min(_MAP, len(ts) - a)
            if (id(f), k) not in self._maps:
                self._maps[(id(f), k)] = _Buffered(f.map(f"{f.name()}_map", "serial", k, [2], []))  # p not mapped
            chunk = {i: np.empty(k) for i in range(f.n_out())}
            self._maps[(id(f), k)]({0: X[a:a + k], 1: ts[a:a + k], 2: self.pv}, chunk)
            for i in range(f.n_out()):
                outs[i][a:a + k] = chunk[i]
        if mode == SLIDE:
            return np.minimum(-outs[0], outs[1])
        return outs[0] if mode == ON else -outs[0]

    def valid(self, mode: str, X: np.ndarray, ts: np.ndarray) -> np.ndarray:
        m = self.margin(mode, X, ts)
        return m >= 0 if mode == ON else m > 0

    def locate(self, mode: str, ta: float, xa: np.ndarray, tb: float, xb: np.ndarray) -> tuple[float, np.ndarray]:
        """The event in (ta, tb] of a mode valid at ta and not at tb: the first time (to a few ulps) at which its
        condition fails, and the state there (Illinois regula falsi, each try integrated from ta)."""
        lo, hi = ta, tb
        f_lo = float(self.margin(mode, xa[None, :], np.array([ta]))[0])
        f_hi = float(self.margin(mode, xb[None, :], np.array([tb]))[0])
        x_hi, side = xb, 0
        for _ in range(_ROOT_ITER):
            if hi - lo <= 4 * math.ulp(hi):
                break
            denom = f_lo - f_hi
            mid = hi - f_hi * (hi - lo) / denom if denom > 0 and np.isfinite(denom) else 0.5 * (lo + hi)
            if not (lo < mid < hi):
                mid = 0.5 * (lo + hi)
            xm = self.hop(mode, ta, xa, mid)
            fm = float(self.margin(mode, xm[None, :], np.array([mid]))[0])
            ok = fm >= 0 if mode == ON else fm > 0
            if ok:
                lo, f_lo = mid, fm
                if side == 1:
                    f_hi /= 2
                side = 1
            else:
                hi, f_hi, x_hi = mid, fm, xm
                if side == -1:
                    f_lo /= 2
                side = -1
        return hi, x_hi

    def next_mode(self, mode: str, t: float, x: np.ndarray, sliding: bool) -> tuple[str, tuple[float, float]]:
        """The mode after an event of `mode` at (t, x): sliding where both fields point into the surface, else the
        mode on the side the state went to; with the rates (d_on, d_off) of the switch function there."""
        d_on, d_off = (float(v) for v in self.sw.rates(x, t, self.pv))
        if mode == SLIDE:
            return (ON if -d_on <= d_off else OFF), (d_on, d_off)
        if sliding and d_on < 0 < d_off:
            return SLIDE, (d_on, d_off)
        return (OFF if mode == ON else ON), (d_on, d_off)


class _Buffered:
    """A CasADi Function evaluated on NumPy arrays in place (:meth:`casadi.Function.buffer`): no conversion of
    its inputs and outputs (a DM to NumPy copy took ~50 ms for a window of 4096 states)."""

    def __init__(self, f: ca.Function) -> None:
        self.f = f
        self.buf, self.run = f.buffer()

    def __call__(self, args: dict[int, np.ndarray], outs: dict[int, np.ndarray]) -> None:
        """Evaluate with the inputs `args` (index -> contiguous float64 array, the rest zero) into `outs`."""
        for i, a in args.items():
            self.buf.set_arg(i, memoryview(a))
        for i, a in outs.items():
            self.buf.set_res(i, memoryview(a))
        self.run()




def samples(t: np.ndarray, h_max: float) -> tuple[np.ndarray, np.ndarray]:
    """The sample times of the event search over the output times t (each interval cut into equal parts no longer
    than h_max; the output times included) and the index of each output time among them."""
    ts, at = [np.array([t[0]])], [0]
    for a, b in zip(t[:-1], t[1:], strict=True):
        k = max(1, math.ceil((b - a) / h_max - 1e-9))
        ts.append(a + (b - a) * np.arange(1, k + 1) / k)
        at.append(at[-1] + k)
    out = np.concatenate(ts)
    out[np.array(at)] = t  # the output times exactly
    return out, np.array(at)


def hybrid_reference(sc: Design, mode: str, t: np.ndarray, max_events: int = MAX_EVENTS,
                     sliding: bool = True, keep: int | None = None) -> HybridRun:
    """CVODES (the options of :func:`~.integrate.reference`) on a switched loop as a hybrid system at the times t
    (t[0] = 0, the start): each switch of g located as an event and integrated across with the mode changed; where
    the switching is Zeno, Filippov's sliding solution (``sliding``; else the run stops in bounded work at
    ``max_events``). ``t`` is increasing, from the start (t[0], where the initial state is); ``keep``: how many
    leading entries of the state ``X`` holds (all by default; the pose, 3, is what the checks compare: memory at
    long horizons). A loop without a switch is a ValueError (:func:`~.integrate.reference` is its reference)."""
    comp = compiled_for(sc)
    sw = switching(comp)
    if sw is None:
        raise ValueError(f"{sc.name}: the {sc.law} law does not switch")
    t = np.asarray(t, dtype=float)
    pv, x0 = param_vector(sc, mode), initial_state(sc)
    H = _Hybrid(comp, sw, pv)
    ts, out_at = samples(t, sc.dt / SAMPLES_PER_STEP)
    row_of = np.full(len(ts), -1, dtype=np.int32)
    row_of[out_at] = np.arange(len(out_at))
    nk = H.n if keep is None else keep
    X = np.empty((len(t), nk))  # the states at the output times, filled as the run gets there (rows copied)
    X[0], filled = x0[:nk], 1
    run_mode = ON if float(sw.gap(x0, t[0], pv)) >= 0 else OFF
    events: list[tuple[float, str, str]] = []
    slide_time, slide_from = 0.0, None
    slide_rates: tuple[float, float] | None = None
    windows = tuple(min(k, max(_WINDOWS[0], _WINDOW_DOUBLES // H.n)) for k in _WINDOWS)
    i, x, w = 0, x0, len(windows) - 1
    complete, t_reached = True, float(ts[-1])

    def event(te: float, frm: str, to: str) -> None:
        nonlocal slide_time, slide_from
        events.append((te, frm, to))
        if to == SLIDE:
            slide_from = te
        if frm == SLIDE and slide_from is not None:
            slide_time += te - slide_from
            slide_from = None

    while i < len(ts) - 1 and complete:
        j_end = min(i + windows[w], len(ts) - 1)
        try:
            Xw = H.window(run_mode, ts[i], x, ts[i + 1:j_end + 1])
        except RuntimeError:  # CVODES gave up past an event (the mode's field continued where it does not apply)
            if w == 0:
                raise
            w -= 1  # a shorter window: the event, if there is one, is found in it
            continue
        ok = H.valid(run_mode, Xw, ts[i + 1:j_end + 1])
        bad = int(np.argmin(ok)) if not ok.all() else len(ok)
        rows = row_of[i + 1:i + 1 + bad]  # the samples before the event (all of the window when none comes)
        X[rows[rows >= 0]] = Xw[:bad][rows >= 0, :nk]
        filled = max(filled, int(rows.max()) + 1) if bad else filled
        if bad == len(ok):
            i, x, w = j_end, Xw[-1], min(w + 1, len(windows) - 1)
            continue
        j = i + 1 + bad  # the first sample where the mode's condition fails
        ta, xa = (ts[j - 1], Xw[bad - 1]) if bad else (ts[i], x)
        tb, xb = ts[j], Xw[bad]
        while True:  # events in (ta, ts[j]] until the state reaches ts[j] in a valid mode
            te, xe = H.locate(run_mode, ta, xa, tb, xb)
            new, rates = H.next_mode(run_mode, te, xe, sliding)
            if new == SLIDE and slide_rates is None:
                slide_rates = rates
            event(te, run_mode, new)
            run_mode = new
            if len(events) >= max_events:
                complete, t_reached = False, te
                break
            xb = H.hop(run_mode, te, xe, ts[j]) if te < ts[j] else xe
            ta, xa, tb = te, xe, ts[j]
            if te >= ts[j] or H.valid(run_mode, xb[None, :], ts[j:j + 1])[0]:
                break
        if not complete:
            break
        if row_of[j] >= 0:
            X[row_of[j]], filled = xb[:nk], row_of[j] + 1
        i, x, w = j, xb, 0
    if slide_from is not None:  # still sliding where the run ends
        slide_time += (ts[-1] if complete else t_reached) - slide_from
    X = X[:filled]
    switches = sum(1 for _t, a, b in events if {a, b} == {ON, OFF})
    slides = sum(1 for _t, _a, b in events if b == SLIDE)
    return HybridRun(X, switches, slides, slide_time, t_reached if not complete else float(t[-1]), complete,
                     max_events, events, slide_rates)
