"""A certified bound on all of e_p = (e1, e2, e3) for the kinematic loop (59) under an input ‖e_c‖ ≤ ē (issue #27).

The loop. (59) of the model (``error_model.ep_dot_closed_loop``): ė_p = f0(e_p, v_r) + B(e_p) e_c with the law (21),
ν = ν_c − e_c (24) and the gains of a design. V of (60) has V̇ = −k1k2e1² − k3e3² + k2e1e4 + e3e5 (62): no e2 term,
so V alone bounds e13 only (67). What bounds e2 is the excitation v_r of (23).

Stated excitation. ε = 0 in (23c) (g ≡ sin t, the case the proof covers) and x_r on the periodic orbit of (23b),
x_r(t) = (k5 sin t − cos t)/(1 + k5²), so v_r(t) = (sin t + k5 cos t)/(1 + k5²) and v̇_r = (cos t − k5 sin t)/(1 + k5²):
2π-periodic, v_r² + v̇_r² = 1/(1 + k5²).

The certificate. W(e, t) = ½(k2e1² + k2e2² + e3²) + α v_r e2e3 − (αk2/2) v_r v̇_r e2²: V of (60), a cross term that
turns the excitation into a decrease of e2², and a periodic e2² term whose derivative αk2(v_r² − ⟨v_r²⟩)e2² leaves
the mean −αk2⟨v_r²⟩e2² (d/dt(−v_r v̇_r/2) = v_r² − 1/(2(1 + k5²))). Along (59) with ‖e_c‖ ≤ ē,
Ẇ ≤ F(e, t) = ∇W·f0 + ∂W/∂t + ē‖Bᵀ∇W‖ (Cauchy–Schwarz, attained). If F < 0 at every point of the surface
{W(·, t) = c} for t ∈ [0, 2π], {W ≤ c} is forward invariant for every measurable ‖e_c(t)‖ ≤ ē, and
sup_{W ≤ c} |e_i| is a bound on every component for trajectories that start inside (from e_p = 0 in particular).

Soundness. F < 0 on the surface is proved by branch and bound over boxes of (e1, e2, e3, t) in outward-rounded
interval arithmetic (:mod:`.box_intervals`; sin t, cos t over a time cell from Arb balls): a box is dropped when its
W-interval misses c, accepted when its F-interval is < 0, split otherwise; the verdict is ``holds`` only when
every box is dropped or accepted. The component bounds are enclosed the same way from W's matrix P(t). α and the
level c come from a fixed ladder decided by the certificate itself, so the committed numbers do not depend on a
float solver or on the CPU.

Beside it, simulated runs of (59) from e_p = 0 under disturbances that seek the worst case (greedy feedbacks that
maximise d‖e_p‖²/dt or Ẇ, bang-bang e5 = ±ē sign v_r, constant and rotating e_c): the ratio certified / simulated
says how tight the certificate is.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import sympy as sp
from flint import arb

from ..model import error_model as em
from ..model.functions import NUMPY_FUNCS
from ..model.symbols import e1, e2, e3, e4, e5, k1, k2, k3, v_r
from .box_intervals import Interval, arb_enclosure, compile_intervals

st, ct = sp.symbols("s_t c_t", real=True)  # sin t, cos t
E = (e1, e2, e3)
T_END = float(np.nextafter(2 * math.pi, np.inf))  # a float ≥ 2π: the time cells cover a whole period

ALPHAS = (sp.Rational(1, 4), sp.Rational(1, 2), sp.Rational(3, 4), sp.Integer(1))  # the ladder of α
LEVEL_STEPS = tuple(sp.Rational(n, 16) for n in (8, 10, 12, 14, 16, 18, 20, 24, 28, 32, 40, 48, 64, 96, 128))
# the ladder of c/ē²: the smallest level that holds is used (monotone search from below, each try certified)


def _rat(v: float) -> sp.Rational:
    return sp.nsimplify(v, rational=True)


@dataclass(frozen=True)
class Gains:
    """k1, k2, k3 of (21) and k5 of (23), as exact rationals."""

    k1: sp.Rational
    k2: sp.Rational
    k3: sp.Rational
    k5: sp.Rational

    @staticmethod
    def of(p: dict[str, float]) -> Gains:
        """From a design's parameter values."""
        return Gains(*(_rat(p[k]) for k in ("k1", "k2", "k3", "k5")))

    def as_dict(self) -> dict[str, float]:
        """The gains as floats (for reports)."""
        return {k: float(getattr(self, k)) for k in ("k1", "k2", "k3", "k5")}


def excitation(g: Gains) -> tuple[sp.Expr, sp.Expr]:
    """v_r and v̇_r on the periodic orbit of (23b) with g = sin t, in s_t = sin t, c_t = cos t."""
    d = 1 + g.k5**2
    return (st + g.k5 * ct) / d, (ct - g.k5 * st) / d


def time_derivative(expr: sp.Expr) -> sp.Expr:
    """∂/∂t of an expression in s_t = sin t, c_t = cos t."""
    return ct * sp.diff(expr, st) - st * sp.diff(expr, ct)


def closed_loop(g: Gains, sign: int = 1) -> sp.Matrix:
    """(59) at the gains with v_r of :func:`excitation`; ``sign = -1`` flips k2's sign in the law (a mutant)."""
    vr, _ = excitation(g)
    f = em.ep_dot_closed_loop()
    return f.xreplace({k1: g.k1, k2: sign * g.k2, k3: g.k3, v_r: vr})


def candidate(g: Gains, alpha: sp.Rational) -> sp.Expr:
    """W(e, t) of the module docstring."""
    vr, vrd = excitation(g)
    half = sp.Rational(1, 2)
    return half * (g.k2 * e1**2 + g.k2 * e2**2 + e3**2) + alpha * vr * e2 * e3 - alpha * g.k2 * half * vr * vrd * e2**2


@dataclass(frozen=True)
class RateParts:
    """W, its drift rate ∇W·f0 + ∂W/∂t and Bᵀ∇W (the input's gain), as SymPy expressions in e1, e2, e3, s_t, c_t."""

    W: sp.Expr
    drift: sp.Expr
    gain: tuple[sp.Expr, sp.Expr]


def rate_parts(f: sp.Matrix, W: sp.Expr) -> RateParts:
    """Split Ẇ along ė_p = f into the part without e_c and the coefficient of e_c (f is affine in e4, e5)."""
    grad = sp.Matrix([W]).jacobian(E)
    f0 = f.xreplace({e4: 0, e5: 0})
    B = f.jacobian([e4, e5])
    if B.has(e4) or B.has(e5):
        raise ValueError("the closed loop is not affine in e_c")
    drift = (grad * f0)[0] + time_derivative(W)
    gain = B.T * grad.T
    return RateParts(W, drift, (gain[0], gain[1]))


# ------------------------------------------------------------------------------ time cells (Arb)
class TimeCells:
    """Enclosures of sin t, cos t over dyadic cells [j·T/2^L, (j+1)·T/2^L] of [0, T], T ≥ 2π (Arb, cached)."""

    def __init__(self) -> None:
        self._cache: dict[tuple[bool, int], tuple[float, float, float, float]] = {}

    def bounds(self, level: int, j: int) -> tuple[float, float]:
        """The cell's end points (the same floats for a cell and its two halves)."""
        h = T_END / 2**level
        return j * h, (j + 1) * h

    def ends(self, level: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each cell's end points and its midpoint (floats; the midpoint is a point inside the cell)."""
        h = T_END / np.exp2(level)
        lo, hi = j * h, (j + 1) * h
        return lo, hi, (lo + hi) / 2

    def _table(self, level: np.ndarray, j: np.ndarray, mid: bool) -> np.ndarray:
        keys = level.astype(np.int64) * (1 << 40) + j.astype(np.int64)
        uniq, inverse = np.unique(keys, return_inverse=True)
        rows = np.empty((len(uniq), 4))
        for i, key in enumerate(uniq.tolist()):
            ck = (mid, key)
            if ck not in self._cache:
                lev, jj = divmod(key, 1 << 40)
                lo, hi = self.bounds(lev, jj)
                if mid:
                    lo = hi = (lo + hi) / 2
                self._cache[ck] = (*arb_enclosure(arb.sin, lo, hi), *arb_enclosure(arb.cos, lo, hi))
            rows[i] = self._cache[ck]
        return rows[inverse.ravel()]

    def trig_mid(self, level: np.ndarray, j: np.ndarray) -> tuple[Interval, Interval]:
        """sin t and cos t at each cell's midpoint (the float of :meth:`ends`)."""
        out = self._table(level, j, True)
        return Interval(out[:, 0], out[:, 1]), Interval(out[:, 2], out[:, 3])

    def trig(self, level: np.ndarray, j: np.ndarray) -> tuple[Interval, Interval]:
        """sin t and cos t over each cell."""
        out = self._table(level, j, False)
        return Interval(out[:, 0], out[:, 1]), Interval(out[:, 2], out[:, 3])


# ------------------------------------------------------------------------------ the certificate
@dataclass
class LevelCheck:
    """The branch and bound's verdict that F < 0 on {W = c}."""

    verdict: str  # holds | undecided
    boxes: int  # boxes evaluated
    accepted: int
    seconds: float = field(compare=False, default=0.0)


@dataclass(frozen=True)
class Centered:
    """An interval function h of (e1, e2, e3, s_t, c_t) with its partials in e1, e2, e3 and t: over a box X with
    midpoint m, h(X) ⊂ h(m) + Σ ∂h(X)·(X − m) (mean value form), intersected with h's natural enclosure."""

    h: object
    partials: tuple[object, ...]

    @staticmethod
    def of(expr: sp.Expr) -> Centered:
        """Compile ``expr`` and its four partials."""
        syms = (*E, st, ct)
        parts = [sp.diff(expr, v) for v in E] + [time_derivative(expr)]
        return Centered(compile_intervals(expr, syms), tuple(compile_intervals(d, syms) for d in parts))

    def __call__(self, xs: list[Interval], mid: list[Interval], half: list[Interval]) -> Interval:
        """``xs``: the box (e1, e2, e3, s_t, c_t); ``mid``: its midpoint (same layout); ``half``: the half-widths
        [−h_i, h_i] of e1, e2, e3 and t."""
        acc = self.h(mid)
        for d, hw in zip(self.partials, half, strict=True):
            acc = acc + d(xs) * hw
        nat = self.h(xs)
        return Interval(np.maximum(acc.lo, nat.lo), np.minimum(acc.hi, nat.hi))


@dataclass(frozen=True)
class Compiled:
    """Centred interval functions of W, the drift and the input gain's two entries."""

    W: Centered
    drift: Centered
    gain: tuple[Centered, Centered]

    @staticmethod
    def of(parts: RateParts) -> Compiled:
        """Compile the three parts."""
        return Compiled(Centered.of(parts.W), Centered.of(parts.drift), tuple(Centered.of(b) for b in parts.gain))


def radii(g: Gains, alpha: sp.Rational, c: float, cells: int = 256) -> tuple[float, float, float, float]:
    """Sound upper bounds of sup |e1|, |e2|, |e3| and ‖e_p‖ over {W(·, t) ≤ c}, t ∈ [0, 2π], from W = eᵀP(t)e:
    |e_i| ≤ √(c (P⁻¹)_ii), ‖e‖ ≤ √(c/λmin(P)), P's entries enclosed over ``cells`` time cells. Infinite when P may
    fail to be positive definite."""
    W = candidate(g, alpha)
    H = sp.hessian(W, E) / 2
    if H[0, 1] != 0 or H[0, 2] != 0:
        raise ValueError("W couples e1 with e2, e3: not the candidate this bound is written for")
    tc = TimeCells()
    level = int(math.log2(cells))
    j = np.arange(cells)
    s, co = tc.trig(np.full(cells, level), j)
    zero = Interval(np.zeros(cells), np.zeros(cells))
    ent = {key: compile_intervals(H[key], (*E, st, ct))([zero, zero, zero, s, co]) for key in ((1, 1), (1, 2), (2, 2))}
    a, b, d = ent[(1, 1)], ent[(1, 2)], ent[(2, 2)]
    p11 = float(H[0, 0])
    det = a * d - b.square()
    if np.any(det.lo <= 0) or np.any(a.lo <= 0) or p11 <= 0:
        return (math.inf,) * 4
    cc = Interval(np.float64(c), np.float64(c))
    inv22 = _div_pos(d, det)
    inv33 = _div_pos(a, det)
    half = Interval.rational(1, 2)
    mean = (a + d) * half
    rad = ((a - d) * half).square() + b.square()
    lam = mean - rad.sqrt()
    if np.any(lam.lo <= 0):
        return (math.inf,) * 4
    r1 = math.sqrt(c / p11) * (1 + 1e-15)
    r2 = float(np.max((cc * inv22).sqrt().hi))
    r3 = float(np.max((cc * inv33).sqrt().hi))
    lam_min = min(float(np.min(lam.lo)), float(np.nextafter(p11, 0)))
    rn = float(np.nextafter(math.sqrt(c / lam_min), np.inf)) * (1 + 1e-15)
    return float(np.nextafter(r1, np.inf)), r2, r3, rn


def _div_pos(a: Interval, b: Interval) -> Interval:
    """a/b for a ≥ 0, b > 0."""
    return Interval(np.nextafter(a.lo / b.hi, -np.inf), np.nextafter(a.hi / b.lo, np.inf))


def check_level(comp: Compiled, box: tuple[float, float, float], c: float, ebar: float,
                max_boxes: int = 400_000, t_level: int = 5) -> LevelCheck:
    """Branch and bound of F = drift + ē‖gain‖ < 0 on {W = c} over the e-box [−r, r]³ × [0, T] (r a sound radius of
    {W ≤ c})."""
    t0 = time.perf_counter()
    tc = TimeCells()
    n0 = 2**t_level
    lo = np.tile(-np.asarray(box, dtype=float), (n0, 1))
    hi = np.tile(np.asarray(box, dtype=float), (n0, 1))
    lev = np.full(n0, t_level)
    jj = np.arange(n0)
    scale = np.asarray(box, dtype=float)
    ebar_iv = Interval(np.float64(ebar), np.float64(ebar))
    evaluated = accepted = 0
    while len(lo):
        evaluated += len(lo)
        if evaluated > max_boxes:
            return LevelCheck("undecided", evaluated, accepted, time.perf_counter() - t0)
        xs, mid, half = _box_args(tc, lo, hi, lev, jj)
        w = comp.W(xs, mid, half)
        near = (w.lo <= c) & (w.hi >= c)
        lo, hi, lev, jj = lo[near], hi[near], lev[near], jj[near]
        if not len(lo):
            break
        xs, mid, half = ([Interval(x.lo[near], x.hi[near]) for x in v] for v in (xs, mid, half))
        g1, g2 = comp.gain[0](xs, mid, half), comp.gain[1](xs, mid, half)
        F = comp.drift(xs, mid, half) + ebar_iv * (g1.square() + g2.square()).sqrt()
        ok = F.hi < 0
        accepted += int(ok.sum())
        lo, hi, lev, jj = lo[~ok], hi[~ok], lev[~ok], jj[~ok]
        # split along the widest side, relative to the box's radius; time's width relative to the period
        rel = np.column_stack([(hi - lo) / scale, 2.0 / 2**lev])
        k = np.argmax(rel, axis=1)
        split_t = k == 3
        mid = np.where(split_t[:, None], 0.0, (lo + hi) / 2)
        rows = np.arange(len(lo))
        ke = np.where(split_t, 0, k)
        lo_a, hi_a, lo_b, hi_b = lo.copy(), hi.copy(), lo.copy(), hi.copy()
        e_rows = rows[~split_t]
        hi_a[e_rows, ke[~split_t]] = mid[e_rows, ke[~split_t]]
        lo_b[e_rows, ke[~split_t]] = mid[e_rows, ke[~split_t]]
        lev_new = np.where(split_t, lev + 1, lev)
        j_a = np.where(split_t, 2 * jj, jj)
        j_b = np.where(split_t, 2 * jj + 1, jj)
        lo, hi = np.vstack([lo_a, lo_b]), np.vstack([hi_a, hi_b])
        lev, jj = np.concatenate([lev_new, lev_new]), np.concatenate([j_a, j_b])
    return LevelCheck("holds", evaluated, accepted, time.perf_counter() - t0)


def _box_args(tc: TimeCells, lo, hi, lev, jj):
    """The interval arguments of a batch of boxes: the box, its midpoint (e's midpoint exactly, t's cell midpoint
    as an Arb enclosure of sin, cos there) and the half-widths as intervals [−h, h]."""
    s, co = tc.trig(lev, jj)
    xs = [Interval(lo[:, i], hi[:, i]) for i in range(3)] + [s, co]
    m = (lo + hi) / 2  # a float inside the box: the mean value form holds for any point of the box
    ms, mc = tc.trig_mid(lev, jj)
    mid = [Interval(m[:, i], m[:, i]) for i in range(3)] + [ms, mc]
    half = [Interval(np.nextafter(lo[:, i] - m[:, i], -np.inf), np.nextafter(hi[:, i] - m[:, i], np.inf))
            for i in range(3)]
    t_lo, t_hi, t_mid = tc.ends(lev, jj)
    half.append(Interval(np.nextafter(t_lo - t_mid, -np.inf), np.nextafter(t_hi - t_mid, np.inf)))
    return xs, mid, half


@cache
def _compiled(g: Gains, alpha: sp.Rational, sign: int = 1) -> Compiled:
    return Compiled.of(rate_parts(closed_loop(g, sign), candidate(g, alpha)))


@dataclass
class Certified:
    """The certified invariant level for one ē (or the reason there is none)."""

    ebar: float
    verdict: str  # holds | undecided
    alpha: str | None = None
    level: float | None = None
    bounds: dict[str, float] | None = None  # sup |e1|, |e2|, |e3|, ‖e_p‖ over {W ≤ c}
    boxes: int = 0
    tries: list[dict] = field(default_factory=list)
    seconds: float = field(default=0.0, compare=False)


def certify(g: Gains, ebar: float, alphas=ALPHAS, steps=LEVEL_STEPS, max_boxes: int = 150_000,
            sign: int = 1) -> Certified:
    """The smallest ‖e_p‖ bound over the ladders of α and c/ē² whose level set is proved invariant.

    For each α the levels c = step·ē² are tried from the smallest up until one holds (each try a branch and bound,
    at most ``max_boxes`` boxes); the α with the smallest certified ‖e_p‖ is kept."""
    t0 = time.perf_counter()
    best: Certified | None = None
    tries: list[dict] = []
    for alpha in alphas:
        comp = _compiled(g, alpha, sign)
        for step in steps:
            c = float(step) * ebar**2
            r = radii(g, alpha, c)
            if not math.isfinite(r[3]):
                tries.append({"alpha": str(alpha), "c_over_ebar2": str(step), "verdict": "W not definite"})
                break
            if best is not None and best.bounds["e_p"] <= r[3]:
                break  # cannot improve on the best found
            chk = check_level(comp, r[:3], c, ebar, max_boxes=max_boxes)
            tries.append({"alpha": str(alpha), "c_over_ebar2": str(step), "verdict": chk.verdict,
                          "boxes": chk.boxes})
            if chk.verdict == "holds":
                best = Certified(ebar, "holds", str(alpha), c,
                                 {"e1": r[0], "e2": r[1], "e3": r[2], "e_p": r[3]}, chk.boxes)
                break
    out = best if best is not None else Certified(ebar, "undecided")
    out.tries = tries
    out.seconds = time.perf_counter() - t0
    return out


# ------------------------------------------------------------------------------ worst-case-seeking simulation
STRATEGIES = ("greedy ‖e_p‖²", "greedy W", "e5 = ē·sign v_r", "e_c = ē·(sin, sign v_r)/√2 ", "constant",
              "rotating")


def _numeric(g: Gains):
    vr, vrd = excitation(g)
    f = closed_loop(g)
    args = (*E, e4, e5, st, ct)
    fn = sp.lambdify(args, list(f), modules=[NUMPY_FUNCS, "numpy"])
    grad_w = sp.lambdify((*E, st, ct), list(sp.Matrix([candidate(g, sp.Rational(1, 2))]).jacobian(E)),
                         modules=[NUMPY_FUNCS, "numpy"])
    B = f.jacobian([e4, e5])
    Bf = sp.lambdify((*E, st, ct), [list(B.row(i)) for i in range(3)], modules=[NUMPY_FUNCS, "numpy"])
    vrf = sp.lambdify((st, ct), vr)
    return fn, grad_w, Bf, vrf


def _policies(n_const: int = 8, rotations=(0.5, 1.0, 2.0)) -> list[tuple[str, float]]:
    pol = [("greedy ‖e_p‖²", 0.0), ("greedy W", 0.0), ("e5 = ē·sign v_r", 0.0), ("e5 = ē·sign v_r, e4 = ±ē", 1.0),
           ("e5 = ē·sign v_r, e4 = ±ē", -1.0)]
    pol += [("constant", 2 * math.pi * i / n_const) for i in range(n_const)]
    pol += [("rotating", w) for w in rotations] + [("rotating", -w) for w in rotations]
    return pol


def worst_case(g: Gains, ebars: list[float], periods: int = 12, steps_per_period: int = 400,
               start: np.ndarray | None = None) -> dict:
    """Simulated max |e1|, |e2|, |e3|, ‖e_p‖ of (59) from e_p = ``start`` (0 by default) under each policy and ē
    (RK4, e_c held over a step); the worst over the policies per ē."""
    fn, grad_w, Bf, vrf = _numeric(g)
    pol = _policies()
    P, N = len(pol), len(ebars)
    eb = np.repeat(np.asarray(ebars, float), P)
    kind = [p[0] for p in pol] * N
    par = np.tile([p[1] for p in pol], N)
    x = np.zeros((3, P * N)) if start is None else np.tile(np.asarray(start, float)[:, None], (1, P * N))
    dt = 2 * math.pi / steps_per_period
    peak = np.abs(x).copy()
    peak_n = np.linalg.norm(x, axis=0)
    kinds = np.asarray(kind)

    def disturbance(x, t):
        s, c = math.sin(t), math.cos(t)
        B = np.asarray([[np.broadcast_to(np.asarray(b, float), x[0].shape) for b in row] for row in Bf(*x, s, c)])
        ec = np.zeros((2, x.shape[1]))
        for name, target in (("greedy ‖e_p‖²", x), ("greedy W", np.asarray(grad_w(*x, s, c), float))):
            m = kinds == name
            if m.any():
                d = np.einsum("ijn,in->jn", B[:, :, m], np.broadcast_to(target, x.shape)[:, m])
                nrm = np.linalg.norm(d, axis=0)
                d = np.where(nrm > 1e-300, d / np.where(nrm > 0, nrm, 1), np.asarray([[0.0], [1.0]]))
                ec[:, m] = d
        sv = np.sign(vrf(s, c)) or 1.0
        m = kinds == "e5 = ē·sign v_r"
        ec[1, m] = sv
        m = kinds == "e5 = ē·sign v_r, e4 = ±ē"
        ec[0, m], ec[1, m] = par[m] * sv / math.sqrt(2), sv / math.sqrt(2)
        m = kinds == "constant"
        ec[0, m], ec[1, m] = np.cos(par[m]), np.sin(par[m])
        m = kinds == "rotating"
        ec[0, m], ec[1, m] = np.cos(par[m] * t), np.sin(par[m] * t)
        return ec * eb

    def rhs(x, ec, t):
        return np.asarray([np.broadcast_to(np.asarray(v, float), x[0].shape)
                           for v in fn(*x, ec[0], ec[1], math.sin(t), math.cos(t))])

    t = 0.0
    for _ in range(periods * steps_per_period):
        ec = disturbance(x, t)
        a = rhs(x, ec, t)
        b = rhs(x + dt / 2 * a, ec, t + dt / 2)
        c_ = rhs(x + dt / 2 * b, ec, t + dt / 2)
        d = rhs(x + dt * c_, ec, t + dt)
        x = x + dt / 6 * (a + 2 * b + 2 * c_ + d)
        t += dt
        np.maximum(peak, np.abs(x), out=peak)
        np.maximum(peak_n, np.linalg.norm(x, axis=0), out=peak_n)
    out = {}
    for i, e in enumerate(ebars):
        sl = slice(i * P, (i + 1) * P)
        k = int(np.argmax(peak_n[sl]))
        out[e] = {"e1": float(peak[0, sl].max()), "e2": float(peak[1, sl].max()), "e3": float(peak[2, sl].max()),
                  "e_p": float(peak_n[sl].max()), "worst_policy": f"{pol[k][0]} ({pol[k][1]:g})"}
    return out


# ------------------------------------------------------------------------------ the whole computation
EBARS = (1e-3, 1e-2, 0.1, 0.5, 1.0)  # ē below the simulated ‖e_c‖, which is added as the last
ALPHA = sp.Rational(1, 2)  # W's cross-term weight (stated choice)
STEPS = (sp.Integer(2), sp.Integer(3), sp.Integer(4))  # c/ē² tried from the smallest up
MAX_BOXES = 250_000


def _up(v: float, digits: int = 4) -> float:
    """v rounded up to ``digits`` significant digits (a certified upper bound stays one)."""
    if v == 0 or not math.isfinite(v):
        return v
    e = math.floor(math.log10(abs(v))) - digits + 1
    return float(sp.ceiling(sp.Rational(v) / sp.Rational(10) ** e) * sp.Rational(10) ** e)


def _down(v: float, digits: int = 4) -> float:
    """v rounded down to ``digits`` significant digits (a simulated lower bound of the worst case stays one)."""
    if v == 0 or not math.isfinite(v):
        return v
    e = math.floor(math.log10(abs(v))) - digits + 1
    return float(sp.floor(sp.Rational(v) / sp.Rational(10) ** e) * sp.Rational(10) ** e)


@dataclass
class KinematicBound:
    """Certified invariant sets and simulated worst cases of (59) for each ē."""

    scenario: str
    gains: dict[str, float]
    ebar_source: str
    rows: list[dict]
    closure: dict | None = None  # item 3b: theorem1_closure.closure
    seconds: float = field(default=0.0, compare=False)


def kinematic_bound(name: str, p: dict[str, float], ebar_max: float, ebar_source: str,
                    ebars: tuple[float, ...] = EBARS, max_boxes: int = MAX_BOXES) -> KinematicBound:
    """For ē in ``ebars`` (those below ``ebar_max``) and ``ebar_max`` itself: the certified level set of W (α = ALPHA,
    c/ē² from STEPS), its sound bounds on |e1|, |e2|, |e3|, ‖e_p‖, the simulated worst case and their ratio."""
    t0 = time.perf_counter()
    g = Gains.of(p)
    es = [e for e in ebars if e < ebar_max] + [ebar_max]
    sim = worst_case(g, es)
    rows = []
    for e in es:
        cert = certify(g, e, alphas=(ALPHA,), steps=STEPS, max_boxes=max_boxes)
        s = sim[e]
        row = {"ebar": e, "verdict": cert.verdict, "tries": cert.tries,
               "simulated": {k: _down(s[k]) for k in ("e1", "e2", "e3", "e_p")},
               "worst_policy": s["worst_policy"]}
        if cert.verdict == "holds":
            b = {k: _up(v) for k, v in cert.bounds.items()}
            step = next(t["c_over_ebar2"] for t in cert.tries if t["verdict"] == "holds")
            row |= {"alpha": cert.alpha, "c_over_ebar2": step, "boxes": cert.boxes, "certified": b,
                    "ratio": {k: _up(b[k] / row["simulated"][k], 3) for k in b}}
        rows.append(row)
    return KinematicBound(name, Gains.of(p).as_dict(), ebar_source, rows, time.perf_counter() - t0)
