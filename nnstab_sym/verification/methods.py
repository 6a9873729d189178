"""Verification of inequality claims by three methods, each labelled with its guarantee.

A claim says: margin(v) > 0 (or ≥ 0 when not strict) for every v in the box where
premise(v) > 0 (and v ≠ 0 when the claim is flagged ``homogeneous``).  Methods:

- ``sampling`` (guarantee ``statistical``): seeded uniform and boundary-biased samples,
  vectorised with NumPy; count, violations, worst sample, margin histogram.
- ``falsification`` (guarantee ``falsification``): minimise the margin with IPOPT (CasADi
  ``nlpsol``) subject to the premise, multistart from the worst samples; a candidate counts
  only once re-checked rigorously (Arb balls at the point; SymPy to 50 digits where they
  cannot tell).  The worst margin it reports is over points that satisfy the premise only.
- ``certificate`` (guarantee ``sound``): branch and bound over boxes with Arb balls; reports
  the certified, refuted and undecided volume fractions, and when undecided what is left and
  why.  The face reduction (certify the faces of the box only) is used only once SymPy has
  *proved* margin(λv) = λᵖ·margin(v) and premise(λv) = λ^q·premise(v) for every λ > 0 (see
  `homogeneity`); a ``homogeneous`` flag alone is never trusted, it only excludes v = 0 from
  the claim.  A strict claim whose margin is a quadratic form with rational coefficients (no
  premise, origin excluded, 0 inside the box) is decided exactly first, by Sylvester's
  criterion in rational arithmetic.  The result's ``technique`` says which of these decided.
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import flint
import numpy as np
import sympy as sp

from ..model import lowering
from ..model.functions import NUMPY_FUNCS, SINC_FAMILY, simplify_sinc
from .intervals import compile_interval, interval
from .nlp import solve as nlp_solve  # every IPOPT solve: Ctrl-C inside one ends the run (130)

PREMISE_MARGIN = 1e-6  # IPOPT keeps premise ≥ this, so its optimum survives the exact re-check
MAX_ITER = 100  # IPOPT iterations per start (the mutants fall in < 30; a true claim's search does not converge)

GUARANTEE = {"sampling": "statistical", "falsification": "falsification", "certificate": "sound",
             "trajectory": "trajectory", "random-matrices": "statistical"}


@dataclass(frozen=True)
class Reduction:
    """A claim in other variables that implies the original one (`claim`; None when no reduction applies,
    `text` then says why), with `lift` mapping a point of it to a point of the original (or None). `of` is the
    :func:`fingerprint` of the claim it was derived for: a claim changed since (``dataclasses.replace``, a
    mutant) no longer matches, and the certificate ignores the reduction."""
    claim: Inequality | None
    lift: Callable[[list[float]], list[float] | None] | None
    text: str
    of: tuple = ()


def fingerprint(claim: Inequality) -> tuple:
    """What a claim asserts: margin, premise, variables, box, strictness, tolerance, origin excluded."""
    return (claim.margin, claim.premise, claim.variables, claim.domain, claim.strict, claim.tol, claim.homogeneous)


@dataclass(frozen=True)
class Inequality:
    """A claim: margin(v) > 0 (≥ −tol when not strict) for every v in the box `domain` where premise(v) > 0 (v ≠ 0
    when homogeneous), with its equations, statement, expectation and the methods to run."""
    id: str
    equations: tuple[str, ...]
    statement: str
    variables: tuple[sp.Symbol, ...]
    margin: sp.Expr
    domain: tuple[tuple[float, float], ...]
    premise: sp.Expr | None = None
    strict: bool = True
    homogeneous: bool = False  # the claim excludes v = 0; see `homogeneity` for what the certificate does with it
    expected: str | None = None  # holds | fails | None (no expectation: the verdict itself decides the exit code)
    assumptions: tuple[str, ...] = ()
    methods: tuple[str, ...] = ("sampling", "falsification", "certificate")
    note: str = ""
    tol: float = 0.0  # a non-strict claim tolerates margin ≥ −tol (floating-point zeros)
    reduction: Reduction | None = field(default=None, compare=False, hash=False)  # certificate: decide this
    source: dict | None = field(default=None, compare=False, hash=False)  # the claim language's text, if any

    def check(self) -> None:
        """Refuse a malformed claim (ValueError): one finite, non-empty range per variable, no symbol outside
        `variables`, expected 'holds', 'fails' or None."""
        if len(self.domain) != len(self.variables):
            raise ValueError(f"claim {self.id}: {len(self.domain)} ranges for {len(self.variables)} variables")
        for (lo, hi), v in zip(self.domain, self.variables, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
                raise ValueError(f"claim {self.id}: empty or inverted range for {v}: [{lo}, {hi}]")
        extra = (self.margin.free_symbols | (self.premise.free_symbols if self.premise is not None else set())) \
            - set(self.variables)
        if extra:
            raise ValueError(f"claim {self.id}: unbound symbols {sorted(map(str, extra))}")
        if self.expected not in (None, "holds", "fails"):
            raise ValueError(f"claim {self.id}: expected must be 'holds', 'fails' or None, got {self.expected!r}")

    def excludes(self, point) -> bool:
        """True at the origin of a claim flagged homogeneous (stated for v ≠ 0)."""
        return self.homogeneous and all(float(x) == 0.0 for x in point)


@dataclass
class MethodResult:
    """One method's outcome on one claim: the verdict (holds, fails, undecided), counts, worst margin,
    counterexample, detail, and what the method measured (fractions, histogram, technique, seconds)."""
    claim: Inequality
    method: str
    verdict: str  # holds | fails | undecided
    samples: int = 0
    violations: int = 0
    worst_margin: float | None = None
    counterexample: dict[str, float] | None = None
    detail: str = ""
    fractions: dict[str, float] | None = None
    histogram: tuple[list[float], list[int]] | None = None
    seconds: float = 0.0  # measured, never written into committed reports
    extra: dict = field(default_factory=dict)
    technique: str = ""  # how a certificate decided: "Arb B&B, box", "Arb B&B, faces", "Sylvester, exact", ...

    @property
    def guarantee(self) -> str:
        """The method's guarantee label (GUARANTEE): statistical, falsification, sound or trajectory."""
        return GUARANTEE[self.method]

    @property
    def as_expected(self) -> bool:
        """The verdict is the expected one; with no expectation, `holds` is."""
        return self.verdict == (self.claim.expected or "holds")

    @property
    def status(self) -> str:
        """ok (as expected) | undecided | failed (a verdict that contradicts the expectation, or a
        `fails` where nothing was expected)."""
        if self.as_expected:
            return "ok"
        return "undecided" if self.verdict == "undecided" else "failed"

    @property
    def false_alarm(self) -> bool:
        """A claim expected to hold comes back `fails`."""
        return self.claim.expected == "holds" and self.verdict == "fails"

    def to_json(self) -> dict:
        """The result as results.json records it: worst margin to 7 digits, counterexample to 12, no timings."""
        c = self.claim
        return {
            "id": c.id, "equations": list(c.equations), "statement": c.statement, "method": self.method,
            "guarantee": self.guarantee, "verdict": self.verdict, "expected": c.expected,
            "samples": self.samples, "violations": self.violations,
            "worst_margin": None if self.worst_margin is None else float(f"{self.worst_margin:.6e}"),
            "counterexample": None if self.counterexample is None
            else {k: float(f"{v:.12g}") for k, v in self.counterexample.items()},
            "fractions": self.fractions, "technique": self.technique or None, "detail": self.detail,
            "assumptions": list(c.assumptions),
        }


def _violates(m, strict: bool, tol: float = 0.0):
    return m <= 0 if strict else m < -tol


# ---------------------------------------------------------------- sampling
_NUMPY: dict[tuple, Callable] = {}


def numpy_functions(claim: Inequality) -> Callable:
    """(margin, premise) as one NumPy function of the variables (cached: sampling, the worst starts and
    falsification of a claim share it)."""
    key = (claim.margin, claim.premise, claim.variables)
    if key not in _NUMPY:
        if len(_NUMPY) > 512:
            _NUMPY.clear()
        exprs = [claim.margin, claim.premise if claim.premise is not None else sp.S.One]
        _NUMPY[key] = sp.lambdify(claim.variables, exprs, modules=[NUMPY_FUNCS, "numpy"], cse=True)
    return _NUMPY[key]


def sample_box(rng, domain, n: int, boundary_fraction: float = 0.25) -> np.ndarray:
    """n seeded points of the box `domain`, (n, d): uniform, the first boundary_fraction·n of them with one
    coordinate moved to a face."""
    lo, hi = np.array(domain).T
    X = rng.uniform(lo, hi, size=(n, len(lo)))
    k = int(n * boundary_fraction)
    if k:
        cols = rng.integers(0, len(lo), k)
        side = rng.integers(0, 2, k)
        X[np.arange(k), cols] = np.where(side == 1, hi[cols], lo[cols])
    return X


def sampling(claim: Inequality, n: int, seed: int, batch: int = 1 << 18,
             functions: Callable | None = None, exact_worst: bool = True) -> MethodResult:
    """`functions`: the claim's (margin, premise) as a NumPy function, when the caller has it already
    (the gain map evaluates one function of the variables and the gains).  `exact_worst=False` keeps
    the float worst margin (the gain map uses verdicts only)."""
    claim.check()
    f = functions or numpy_functions(claim)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    done = viol = 0
    worst, worst_x = math.inf, None
    keep: list[np.ndarray] = []
    while done < n:
        m = min(batch, n - done)
        X = sample_box(rng, claim.domain, m)
        with np.errstate(all="ignore"):
            mg, pr = (np.broadcast_to(np.asarray(a, dtype=float), (m,)) for a in f(*X.T))
        active = pr > 0
        if claim.homogeneous:
            active &= np.any(X != 0, axis=1)
        mg_a = np.where(active, mg, np.inf)
        viol += int(np.count_nonzero(active & _violates(mg, claim.strict, claim.tol)))
        i = int(np.argmin(mg_a))
        if mg_a[i] < worst:
            worst, worst_x = float(mg_a[i]), X[i].copy()
        if sum(len(k) for k in keep) < 200_000:
            keep.append(mg[active][:50_000])
        done += m
    seconds = time.perf_counter() - t0
    margins = np.concatenate(keep) if keep else np.array([])
    hist = None
    if margins.size:
        counts, edges = np.histogram(margins[np.isfinite(margins)], bins=40)
        hist = ([float(e) for e in edges], [int(c) for c in counts])
    names = [str(v) for v in claim.variables]
    ce = dict(zip(names, map(float, worst_x), strict=True)) if (viol and worst_x is not None) else None
    if exact_worst and worst_x is not None and math.isfinite(worst):
        exact = point_margin(claim, worst_x)  # the worst sample found in floats, its margin exactly
        worst = exact if math.isfinite(exact) else worst
    return MethodResult(claim, "sampling", "fails" if viol else "holds", samples=n, violations=viol,
                        worst_margin=None if worst == math.inf else worst,
                        counterexample=ce, histogram=hist, seconds=seconds,
                        detail=f"{n} seeded samples (seed {seed}), 25% on the box faces; {viol} violations; "
                               + ("worst margin: the exact value at the worst sample" if exact_worst
                                  else "worst margin in floats"),
                        extra={"worst_point": None if worst_x is None else list(map(float, worst_x))})


# ---------------------------------------------------------------- exact re-check
def exact_margin(claim: Inequality, point: Sequence[float]) -> tuple[sp.Float, sp.Float]:
    """Margin and premise at a point given as exact binary fractions, in 50-digit arithmetic."""
    sub = {v: sp.Rational(float(x)) for v, x in zip(claim.variables, point, strict=True)}
    m = sp.N(claim.margin.xreplace(sub), 50)
    p = sp.N(claim.premise.xreplace(sub), 50) if claim.premise is not None else sp.Float(1)
    return m, p


_ARB: dict[tuple, tuple[Callable, Callable | None] | None] = {}


def interval_functions(claim: Inequality) -> tuple[Callable, Callable | None] | None:
    """(margin, premise) compiled to Arb ball functions (cached); None without an interval rule."""
    key = (claim.margin, claim.premise, claim.variables)
    if key not in _ARB:
        if len(_ARB) > 512:
            _ARB.clear()
        try:
            _ARB[key] = (compile_interval(claim.margin, claim.variables),
                         compile_interval(claim.premise, claim.variables) if claim.premise is not None else None)
        except TypeError:
            _ARB[key] = None
    return _ARB[key]


ARB_PRECISIONS = (53, 256, 1024, 4096)  # bits of the rigorous point checks, lowest first


def _point_balls(claim: Inequality, point) -> tuple[object, object] | None:
    """(margin, premise) as Arb balls at the exact point, at the lowest precision of ARB_PRECISIONS whose balls
    decide the margin's sign against 0 and −tol (or the highest); None without an interval rule."""
    fs = interval_functions(claim)
    if fs is None:
        return None
    mf, pf = fs
    old = flint.ctx.prec
    try:
        for prec in ARB_PRECISIONS:
            flint.ctx.prec = prec
            balls = [flint.arb(float(x)) for x in point]
            P = pf(balls) if pf else None
            M = mf(balls)
            signs = (M > 0 or M <= 0) if claim.strict else (M >= -claim.tol or M < -claim.tol)
            if signs and (P is None or P > 0 or P <= 0):
                break
        return M, P
    finally:
        flint.ctx.prec = old


def _decide_point(claim: Inequality, point) -> bool | None:
    """Is the point a counterexample, decided rigorously with Arb balls at the point (exact inputs, 53 up to 4096
    bits); None when the balls cannot tell (an identity's margin is an exact 0 inside every ball) or there is no
    interval rule."""
    balls = _point_balls(claim, point)
    if balls is None:
        return None
    M, P = balls
    if P is not None and P <= 0:
        return False
    if (M > 0) if claim.strict else (M >= -claim.tol):
        return False
    bad = (M <= 0) if claim.strict else (M < -claim.tol)
    if bad and (P is None or P > 0):
        return True
    return None


def point_margin(claim: Inequality, point) -> float:
    """The margin at a point as a float (from a 256-bit Arb ball, or SymPy to 50 digits)."""
    fs = interval_functions(claim)
    if fs is not None:
        old = flint.ctx.prec
        try:
            flint.ctx.prec = 256
            M = fs[0]([flint.arb(float(x)) for x in point])
            if M.is_finite() and M.rad() < 1e-30 * (1 + abs(float(M.mid()))):
                return float(M.mid()) + 0.0  # no −0
        finally:
            flint.ctx.prec = old
    return float(exact_margin(claim, point)[0]) + 0.0


def is_counterexample(claim: Inequality, point) -> bool:
    """The point violates the claim, decided rigorously: Arb balls at the point, 53 up to 4096 bits.  Where the balls
    cannot tell, the point is not a counterexample (a margin that is exactly 0, as an identity's, stays inside every
    ball); only an expression with no interval rule falls back to SymPy's evaluation to 50 digits."""
    if claim.excludes(point):
        return False
    decided = _decide_point(claim, point)
    if decided is not None:
        return decided
    if interval_functions(claim) is not None:
        return False
    m, p = exact_margin(claim, point)
    if not (m.is_real and p.is_real and m.is_finite and p.is_finite):
        return False
    return bool(p > 0 and (m <= 0 if claim.strict else m < -claim.tol))


def confirmed_margin(claim: Inequality, point, delta: float) -> float | None:
    """The margin at the point when the point is a counterexample by more than the noise floor `delta`, else None:
    decided rigorously, the margin's Arb ball lies below −delta (below −tol − delta for a non-strict claim) and the
    premise's ball above 0, at 53 up to 4096 bits (SymPy to 50 digits only for an expression with no interval rule).
    A violation smaller than `delta` is rounding noise of the search, not a refutation."""
    if claim.excludes(point):
        return None
    bound = (0.0 if claim.strict else -claim.tol) - delta
    fs = interval_functions(claim)
    if fs is None:
        m, p = exact_margin(claim, point)
        if not (m.is_real and p.is_real and m.is_finite and p.is_finite):
            return None
        return float(m) + 0.0 if (p > 0 and m < bound) else None
    mf, pf = fs
    old = flint.ctx.prec
    try:
        for prec in ARB_PRECISIONS:
            flint.ctx.prec = prec
            balls = [flint.arb(float(x)) for x in point]
            P = pf(balls) if pf else None
            if P is not None and P <= 0:
                return None
            M = mf(balls)
            if M >= flint.arb(bound):
                return None
            if M < flint.arb(bound) and (P is None or P > 0):
                return point_margin(claim, point)
    finally:
        flint.ctx.prec = old
    return None


# ---------------------------------------------------------------- canonical points
NOISE = 1e-9  # a violation below NOISE·(the margin's scale) is the search's rounding noise, not a refutation
KEEP = 0.5  # a simplified counterexample keeps at least this share of the violation found
SIMPLIFY_MAX_VARIABLES = 32  # more variables: the counterexample is only rounded to 6 digits


def short(x: float, digits: int) -> float:
    """x rounded to `digits` significant digits (a float that prints short), no −0."""
    return float(f"{x:.{digits}g}") + 0.0


def _snapped(x: float, lo: float, hi: float) -> float:
    """x clipped to [lo, hi], put on a bound or on 0 when within 1e-9 of the range's width of it."""
    x = min(max(float(x), lo), hi)
    eps = 1e-9 * (hi - lo)
    for c in (lo, hi, 0.0):
        if abs(x - c) <= eps and lo <= c <= hi:
            return c + 0.0
    return x


def canonical_counterexample(claim: Inequality, point, delta: float) -> tuple[list[float], float]:
    """A counterexample written canonically: a search's end point carries its rounding noise in the trailing digits
    and, on a flat valley of the margin, anywhere along the valley, which depends on the CPU.  The point is snapped to
    the box's bounds and 0, rounded to 6 significant digits, then each coordinate in turn is set to the first of 0,
    the lower bound, the upper bound, or its value to 1…5 significant digits that keeps the point a counterexample
    with at least KEEP of the violation (every step decided rigorously by :func:`confirmed_margin`).  Returns the
    point and its margin; the input point must be a confirmed counterexample."""
    lo, hi = (list(a) for a in np.array(claim.domain, dtype=float).T)
    cur = [float(x) for x in point]
    m_cur = confirmed_margin(claim, cur, delta)
    if m_cur is None:
        raise ValueError("canonical_counterexample needs a confirmed counterexample")
    trial = [_snapped(short(_snapped(x, a, b), 6), a, b) for x, a, b in zip(cur, lo, hi, strict=True)]
    m = confirmed_margin(claim, trial, delta)
    if m is not None:
        cur, m_cur = trial, m
    if len(cur) > SIMPLIFY_MAX_VARIABLES:
        return cur, m_cur
    target = KEEP * m_cur
    for i in range(len(cur)):
        options = [0.0, lo[i], hi[i]] + [short(cur[i], d) for d in range(1, 6)]
        seen: set[float] = set()
        for c in options:  # in this order whatever the current value: the first that works is the canonical one
            if c == cur[i]:
                break
            if c in seen or not lo[i] <= c <= hi[i]:
                continue
            seen.add(c)
            trial = cur[:i] + [c] + cur[i + 1:]
            m = confirmed_margin(claim, trial, delta)
            if m is not None and m <= target:
                cur, m_cur = trial, m
                break
    return cur, m_cur


def round_up(x: float, digits: int = 4) -> float:
    """x rounded up (towards +inf) to `digits` significant digits: an upper bound stays an upper bound."""
    if x == 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(abs(x))) - digits + 1
    q = sp.ceiling(sp.Rational(x) / sp.Rational(10) ** e)
    return float(q * sp.Rational(10) ** e) + 0.0


def round_down(x: float, digits: int = 4) -> float:
    """x rounded down (towards −inf) to `digits` significant digits: a lower bound stays a lower bound."""
    return -round_up(-x, digits)


def perturbation() -> float:
    """The relative shift of the search's start points asked for by NNSTAB_PERTURB_STARTS (0 when unset): a probe of
    the artifacts' robustness (the tests move the starts by 1e-12 and expect the same bytes), never a setting."""
    raw = os.environ.get("NNSTAB_PERTURB_STARTS", "")
    try:
        v = float(raw) if raw else 0.0
    except ValueError:
        return 0.0
    return v if math.isfinite(v) and abs(v) < 1e-3 else 0.0


def _starts(claim: Inequality, starts: Sequence[Sequence[float]], seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = [np.asarray(s, dtype=float) for s in starts] + list(sample_box(rng, claim.domain, 4, 0.0))
    jitter = perturbation()
    if jitter:
        lo, hi = np.array(claim.domain, dtype=float).T
        pts = [np.clip(p * (1 + jitter) + jitter * (hi - lo) * (p == 0), lo, hi) for p in pts]
    return pts


def noise_floor(claim: Inequality, points: Sequence[Sequence[float]]) -> float:
    """δ = NOISE·max(1, max |margin| over the points) (floats: only its order of magnitude matters): violations
    smaller than δ are the search's rounding noise."""
    f = numpy_functions(claim)
    scale = 1.0
    for point in points:
        with np.errstate(all="ignore"):
            m = float(np.asarray(f(*point)[0], dtype=float))
        if math.isfinite(m):
            scale = max(scale, abs(m))
    return NOISE * scale


# ---------------------------------------------------------------- falsification
def falsification(claim: Inequality, starts: Sequence[Sequence[float]], seed: int) -> MethodResult:
    """IPOPT minimises the margin subject to the premise from `starts` and 4 seeded points.  `fails` only with a
    counterexample confirmed rigorously to violate the claim by more than the noise floor δ (:func:`noise_floor`),
    the most violating end point over all starts, written canonically (:func:`canonical_counterexample`); else
    `holds` (not a proof) with the worst admissible margin rounded up to 4 digits (at most δ when the search reached
    the noise floor).  Both verdict and point are then the same on any CPU and under a small shift of the starts."""
    claim.check()
    t0 = time.perf_counter()
    names = [str(v) for v in claim.variables]
    x = ca.SX.sym("v", len(claim.variables))
    env = {v: x[i] for i, v in enumerate(claim.variables)}
    margin, premise = lowering.lower([claim.margin, claim.premise if claim.premise is not None else sp.S.One], env)
    lo, hi = (list(a) for a in np.array(claim.domain).T)
    nlp = {"x": x, "f": margin, "g": premise}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": MAX_ITER,
            "error_on_fail": False}
    if len(claim.variables) >= 16:  # an exact dense Hessian costs more to build than the whole search
        opts["ipopt.hessian_approximation"] = "limited-memory"
    solver = ca.nlpsol("falsify", "ipopt", nlp, opts)
    pts = _starts(claim, starts, seed)
    delta = noise_floor(claim, pts)
    f = numpy_functions(claim)
    best, best_x = math.inf, None  # the worst margin over evaluated points that satisfy the premise

    def admissible_margin(point) -> float:
        with np.errstate(all="ignore"):
            m, p = (float(np.asarray(a, dtype=float)) for a in f(*point))
        return m if (p > 0 and math.isfinite(m) and not claim.excludes(point)) else math.inf

    def candidate(point) -> bool:
        """Worth the rigorous re-check: in floats, the premise is not clearly false and the margin not clearly
        satisfied (a screen only; a counterexample always is the rigorous re-check's)."""
        with np.errstate(all="ignore"):
            m, p = (float(np.asarray(a, dtype=float)) for a in f(*point))
        slack = 1e-6 * (1 + abs(m))
        return not (p < -slack or m > (0 if claim.strict else -claim.tol) + slack)

    found: list[tuple[float, int, list[float], str]] = []  # (margin to 3 digits, order, point, how)
    ends, converged = [], 0
    for k, s in enumerate(pts):
        sol = nlp_solve(solver, x0=s, lbx=lo, ubx=hi, lbg=PREMISE_MARGIN, ubg=math.inf)
        xs = np.clip(np.array(sol["x"]).ravel(), lo, hi)
        ends.append(xs)
        converged += bool(solver.stats()["success"])
        # where IPOPT stops after MAX_ITER without converging depends on the CPU's rounding along its path: such an
        # end point still refutes when it violates (confirmed below), but only converged ones enter the worst margin
        for point in ((xs, s) if solver.stats()["success"] else (s,)):
            m = admissible_margin(point)
            if m < best:
                best, best_x = m, point
        if candidate(xs):
            m = confirmed_margin(claim, xs, delta)
            if m is not None:
                found.append((short(m, 3), k, list(xs), f"IPOPT from {len(pts)} starts; the most violating end "
                              "point (start {k}), re-checked rigorously"))
    if not found:  # IPOPT ended at no violation: a start point that violates still is a counterexample
        for k, s in enumerate(pts):
            if candidate(s):
                m = confirmed_margin(claim, s, delta)
                if m is not None:
                    found.append((short(m, 3), k, list(s), f"IPOPT did not end at a violation; start {k} (a worst "
                                  "sample) violates (re-checked rigorously)"))
                    break
    if found:
        _, k, point, how = min(found, key=lambda c: (c[0], c[1]))
        point, m = canonical_counterexample(claim, point, delta)
        return MethodResult(claim, "falsification", "fails", samples=len(pts), violations=len(found),
                            worst_margin=m, counterexample=dict(zip(names, point, strict=True)),
                            seconds=time.perf_counter() - t0,
                            detail=how.format(k=k) + "; written canonically (short coordinates keeping at least "
                            f"{KEEP:.0%} of the violation, confirmed rigorously); noise floor δ = {delta:.2g}")
    where = " (its exact value, rounded up to 4 digits)"
    if best_x is not None:
        exact = point_margin(claim, best_x)
        best = exact if math.isfinite(exact) else best
    floor = round_up(delta, 2)
    if not math.isfinite(best):
        where = "; none of the points it evaluated satisfies the premise"
        worst = None
    elif -delta <= best < floor:
        worst = floor
        where = f": within the noise floor, |margin| ≤ δ = {worst:.2g} (no violation beyond rounding noise)"
    else:
        worst = round_up(best)
        if best < 0:
            where += "; that point's violation could not be confirmed rigorously"
    return MethodResult(claim, "falsification", "holds", samples=len(pts), worst_margin=worst,
                        seconds=time.perf_counter() - t0, extra={"ends": [list(map(float, e)) for e in ends]},
                        detail=f"IPOPT from {len(pts)} starts (worst samples first, {converged} converged) found no "
                               "counterexample; this is not a proof; worst margin over the start points and converged "
                               f"end points that satisfy the premise{where}")


# ---------------------------------------------------------------- maximum search (a lower bound)
@dataclass
class MaximumSearch:
    """IPOPT ascent of an expression on a box: `value` is a lower bound of its maximum (Arb's lower end at the best
    end point written canonically, rounded down to `digits` significant digits), `point` that end point, `converged`
    how many of the `starts` IPOPT solved to its tolerance."""
    value: float
    point: dict[str, float]
    starts: int
    converged: int
    digits: int
    seconds: float = 0.0

    @property
    def detail(self) -> str:
        """How the bound was found, in one line."""
        return (f"IPOPT ascent from {self.starts} starts, {self.converged} converged; the best end point rounded to 6 "
                f"digits, its value's Arb lower end rounded down to {self.digits} digits")

    def to_json(self) -> dict:
        """The search as results.json records it (no timings)."""
        return {"value": self.value, "point": self.point, "starts": self.starts, "converged": self.converged,
                "detail": self.detail}


def maximum_search(expr: sp.Expr, variables: Sequence[sp.Symbol], domain, starts: Sequence[Sequence[float]],
                   digits: int = 4, max_iter: int = 1000) -> MaximumSearch:
    """A lower bound of max expr over the box `domain` that is the same on any CPU: IPOPT maximises from each start to
    convergence (tolerance 1e-10); each end point is rounded to 6 significant digits (the box's bounds and 0 snapped),
    the expression's Arb ball there (256 bits) gives a rigorous value at a point of the box, and the largest, rounded
    down to `digits` digits, is returned: a lower bound of the maximum whatever the CPU's rounding did to the path."""
    t0 = time.perf_counter()
    variables = tuple(variables)
    x = ca.SX.sym("v", len(variables))
    f = lowering.lower([expr], {v: x[i] for i, v in enumerate(variables)})[0]
    lo, hi = (list(a) for a in np.array(domain, dtype=float).T)
    solver = ca.nlpsol("maximise", "ipopt", {"x": x, "f": -f},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
                        "ipopt.tol": 1e-10, "error_on_fail": False})
    arb_f = compile_interval(expr, variables)
    jitter = perturbation()
    best, best_pt, converged = -math.inf, None, 0
    old = flint.ctx.prec
    try:
        flint.ctx.prec = 256
        for s in starts:
            s = np.asarray(s, dtype=float)
            if jitter:
                s = np.clip(s * (1 + jitter), lo, hi)
            sol = nlp_solve(solver, x0=s, lbx=lo, ubx=hi)
            converged += bool(solver.stats()["success"])
            end = [_snapped(short(_snapped(v, a, b), 6), a, b)
                   for v, a, b in zip(np.array(sol["x"]).ravel(), lo, hi, strict=True)]
            ball = arb_f([flint.arb(v) for v in end])
            low = math.nextafter(float(ball.lower()), -math.inf)  # float() rounds to nearest: step down
            if ball.is_finite() and low > best:
                best, best_pt = low, end
    finally:
        flint.ctx.prec = old
    names = [str(v) for v in variables]
    return MaximumSearch(round_down(best, digits), dict(zip(names, best_pt or [], strict=False)), len(starts),
                         converged, digits, time.perf_counter() - t0)


# ---------------------------------------------------------------- homogeneity, proved
@dataclass(frozen=True)
class Homogeneity:
    """Whether the face reduction is valid for a claim, with the proof's outcome in one line."""
    proved: bool
    margin_degree: sp.Rational | None = None
    premise_degree: sp.Rational | None = None  # None with proved = True: no premise
    reason: str = ""


def _degree_candidate(e: sp.Expr, vs: Sequence[sp.Symbol], domain) -> sp.Rational | None:
    """p from e(v/2)/e(v) = 2^−p at two seeded points of the box (a guess, proved afterwards)."""
    rng = np.random.default_rng(12345)
    found: list[sp.Rational] = []
    for _ in range(8):
        pt = [sp.Rational(float(x)) for x in rng.uniform(*np.array(domain).T)]
        try:
            a = sp.N(e.xreplace(dict(zip(vs, pt, strict=True))), 30)
            b = sp.N(e.xreplace({v: x / 2 for v, x in zip(vs, pt, strict=True)}), 30)
        except (TypeError, ValueError, ZeroDivisionError):
            continue
        if not (a.is_real and b.is_real and a.is_finite and b.is_finite) or a == 0 or b == 0 or (a > 0) != (b > 0):
            continue
        p = -math.log2(float(b / a))
        q = sp.Rational(p).limit_denominator(12)
        if abs(float(q) - p) > 1e-9:
            return None
        found.append(q)
        if len(found) == 2:
            return found[0] if found[0] == found[1] else None
    return None


def homogeneous_degree(expr: sp.Expr, variables: Sequence[sp.Symbol], domain) -> tuple[sp.Rational | None, str]:
    """p with expr(λv) = λ**p·expr(v) for every λ > 0 and real v, proved with SymPy; (None, why) otherwise.

    A polynomial is homogeneous iff all its terms have one total degree (exact).  Otherwise a degree
    p is guessed from two numeric ratios and then proved: expr(λv) − λ**p·expr(v), λ a positive
    symbol and v real symbols, must simplify to exactly 0."""
    if expr.is_polynomial(*variables):
        degrees = {sum(m) for m in sp.Poly(expr, *variables).monoms()}
        if len(degrees) == 1:
            return sp.Integer(degrees.pop()), ""
        return None, f"a polynomial with terms of degrees {sorted(degrees)}"
    real = {v: sp.Dummy(str(v), real=True) for v in variables}  # the claim is over real boxes
    e = expr.xreplace(real)
    vs = list(real.values())
    p = _degree_candidate(e, vs, domain)
    if p is None:
        return None, "no degree p with f(v/2) = 2^−p f(v) at sampled points"
    lam = sp.Dummy("lambda", positive=True)
    scaled = e.xreplace({v: lam * v for v in vs})
    try:
        d = sp.factor_terms(scaled) - lam**p * e
        if sp.expand(d) == 0 or sp.simplify(d) == 0:
            return p, ""
    except Exception as exc:  # noqa: BLE001 -- a failed proof is a refusal, never a crash or a yes
        return None, f"SymPy failed on f(λv) − λ^{p}·f(v): {type(exc).__name__}"
    return None, f"SymPy could not prove f(λv) = λ^{p}·f(v)"


_HOMOGENEITY: dict[tuple, Homogeneity] = {}


def homogeneity(claim: Inequality) -> Homogeneity:
    """Prove that margin and premise are positively homogeneous: then their signs are constant along
    each open ray from 0.  For v ≠ 0 in the box, {t > 0 : t·v in the box} is an interval containing 1
    (the box is convex) whose upper end t* ≥ 1 puts w = t*·v on a face whose fixed coordinate is a
    bound ≠ 0 (the one v's coordinate reaches first); so the claim on the box without the origin is the
    claim on those faces.  (margin ≥ −tol survives, for p ≥ 0: margin(v) = t*^−p·margin(w).)
    Cached per (margin, premise, variables, box, strictness, tolerance)."""
    key = (claim.margin, claim.premise, claim.variables, claim.domain, claim.strict, claim.tol)
    if key in _HOMOGENEITY:
        return _HOMOGENEITY[key]
    p, why = homogeneous_degree(claim.margin, claim.variables, claim.domain)
    if p is None:
        h = Homogeneity(False, reason=f"the margin is not proved homogeneous ({why})")
    elif not claim.strict and claim.tol > 0 and p < 0:  # margin ≥ −tol does not survive scaling up
        h = Homogeneity(False, reason=f"a tolerance with a margin of negative degree {p}")
    elif claim.premise is None:
        h = Homogeneity(True, p, None)
    else:
        q, why = homogeneous_degree(claim.premise, claim.variables, claim.domain)
        h = Homogeneity(q is not None, p, q, "" if q is not None else
                        f"the premise is not proved homogeneous ({why})")
    _HOMOGENEITY[key] = h
    return h


# ---------------------------------------------------------------- exact decision of quadratic forms
def _sylvester(claim: Inequality, hom: Homogeneity) -> tuple[str, list[float] | None, str] | None:
    """A strict claim margin(v) > 0 for v ≠ 0 whose margin is a quadratic form with rational
    coefficients, no premise, 0 inside the box: decided exactly (Sylvester's criterion on the
    Hessian, rational arithmetic); `fails` only with a counterexample re-checked rigorously."""
    if not (claim.strict and claim.premise is None and hom.proved and hom.margin_degree == 2
            and claim.homogeneous and all(lo < 0 < hi for lo, hi in claim.domain)):
        return None
    vs = claim.variables
    poly = sp.Poly(claim.margin, *vs)
    if not all(c.is_Rational for c in poly.coeffs()):
        return None
    n = len(vs)
    H = sp.zeros(n, n)
    for mono, c in poly.terms():  # the Hessian of a quadratic form from its coefficients
        idx = [i for i, k in enumerate(mono) for _ in range(k)]
        i, j = idx
        H[i, j] += c if i != j else 2 * c
        if i != j:
            H[j, i] += c
    minors = [H[:k, :k].det() for k in range(1, H.rows + 1)]
    text = "Sylvester's criterion on the Hessian of the quadratic form (rational arithmetic): leading minors " \
        + ", ".join(f"{float(m):.4g}" for m in minors)
    if all(m > 0 for m in minors):
        return "holds", None, text + ", all > 0: positive definite"
    lo, hi = np.array(claim.domain).T
    w, V = np.linalg.eigh(np.array(H, dtype=float))
    candidates = [V[:, int(np.argmin(w))]]
    if H.det() == 0:  # singular: a null vector with dyadic entries gives an exact zero of the margin
        for n in H.nullspace():
            n = n * sp.ilcm(*[sp.fraction(x)[1] for x in n])
            candidates.append(np.array([int(x) for x in n], dtype=float))
    for d in candidates:
        big = float(np.max(np.abs(d)))
        if big == 0:
            continue
        scale = 2.0 ** math.floor(math.log2(0.5 * float(min(np.min(-lo), np.min(hi))) / big))
        point = [float(x) * scale for x in d]
        exact = poly(*[sp.Rational(x) for x in point])  # the margin at the (binary) point, in rationals
        if not claim.excludes(point) and exact <= 0:
            return "fails", point, text + ": not positive definite; counterexample from an eigenvector " \
                f"(its margin, in rational arithmetic: {float(exact):.4g})"
    return None


# ---------------------------------------------------------------- certificate (branch and bound)
def _faces(domain) -> list[list[tuple[float, float]]]:
    """The faces of a box around 0 that a ray from 0 can leave through (a face at 0 is none)."""
    faces = []
    for i, (lo, hi) in enumerate(domain):
        for side in (lo, hi):
            if side == 0:
                continue
            face = list(domain)
            face[i] = (side, side)
            faces.append(face)
    return faces


def _measure(box) -> float:
    w = [hi - lo for lo, hi in box if hi > lo]
    return float(np.prod(w)) if w else 0.0


def _box_text(box, names) -> str:
    return "[" + ", ".join(f"{n} ∈ [{lo:.4g}, {hi:.4g}]" if lo != hi else f"{n} = {lo:.4g}"
                           for n, (lo, hi) in zip(names, box, strict=True)) + "]"


def certificate(claim: Inequality, max_boxes: int = 200_000, min_width: float = 1e-9,
                exact: bool = True) -> MethodResult:
    """Sound verdict: `holds` is a proof on the box (without the origin for a claim flagged homogeneous),
    `fails` comes with a counterexample re-checked rigorously, anything else is `undecided` with what is
    left and why.  Before the branch and bound: a reduction the claim carries (Gram, from the claim language),
    variables that drop out exactly, a sign proof by SymPy's assumptions, the exact decision of quadratic
    forms; `exact=False` skips the last two (pure interval method)."""
    claim.check()
    if claim.reduction is not None and claim.reduction.claim is not None and claim.reduction.of == fingerprint(claim):
        red = claim.reduction
        return _via_reduction(claim, red.claim, red.lift, red.text, "Gram reduction", max_boxes, min_width, exact)
    eliminated = _eliminated(claim)
    if eliminated is not None:
        return _via_reduction(claim, *eliminated, max_boxes, min_width, exact)
    t0 = time.perf_counter()
    names = [str(v) for v in claim.variables]
    proof = _sign_proof(claim) if exact else None
    if proof is not None:
        return MethodResult(claim, "certificate", "holds", technique="SymPy sign proof", detail=proof,
                            fractions={"certified": 1.0, "vacuous": 0.0, "refuted": 0.0, "undecided": 0.0},
                            seconds=time.perf_counter() - t0)
    hom = homogeneity(claim)
    notes: list[str] = []
    faces = hom.proved
    if hom.proved:
        deg = f"margin of degree {hom.margin_degree}" + ("" if claim.premise is None
                                                         else f", premise of degree {hom.premise_degree}")
        notes.append(f"homogeneity proved by SymPy ({deg})")
        if not claim.homogeneous and all(lo <= 0 <= hi for lo, hi in claim.domain):
            # the origin is part of the claim (the faces do not cover it): decide it exactly first
            origin = [0.0] * len(names)
            m0, p0 = exact_margin(claim, origin)
            if not all(x.is_real and x.is_finite for x in (m0, p0)):
                faces = False
                notes.append("the claim is undefined at the origin, so the faces are not used")
            elif is_counterexample(claim, origin):
                return MethodResult(claim, "certificate", "fails", samples=0, violations=1, worst_margin=float(m0),
                                    counterexample=dict.fromkeys(names, 0.0), technique="exact at the origin",
                                    seconds=time.perf_counter() - t0,
                                    detail=f"{notes[0]}; the origin violates the claim (exact)")
            else:
                notes.append("the origin satisfies the claim (exact)")
    elif claim.homogeneous:
        notes.append(f"the homogeneous flag is not used: {hom.reason}")
    if exact:
        decided = _sylvester(claim, hom)
        if decided is not None:
            verdict, ce, text = decided
            res = MethodResult(claim, "certificate", verdict, samples=0, violations=int(ce is not None),
                               counterexample=None if ce is None else dict(zip(names, ce, strict=True)),
                               technique="Sylvester, exact", seconds=time.perf_counter() - t0,
                               detail="; ".join(notes + [text]))
            if ce is not None:
                res.worst_margin = point_margin(claim, ce)
            return res
    try:
        mf = compile_interval(claim.margin, claim.variables)
        pf = compile_interval(claim.premise, claim.variables) if claim.premise is not None else None
    except TypeError as exc:  # a function without an outward-rounded rule: the certificate declines
        return MethodResult(claim, "certificate", "undecided", technique="declined", seconds=time.perf_counter() - t0,
                            detail="; ".join(notes + [f"declined: {exc} (no sound enclosure)"]),
                            extra={"declined": str(exc)})
    roots = _faces(claim.domain) if faces else [list(claim.domain)]
    total = sum(_measure(b) for b in roots)
    vol = {"certified": 0.0, "vacuous": 0.0, "refuted": 0.0, "undecided": 0.0}
    stack = deque((b, -math.inf) for b in roots)  # breadth first: the largest boxes come first
    boxes = 0
    ce = None
    tiny = tiny_vol = indeterminate = 0
    worst: tuple[float, list] | None = None  # the undecided box with the lowest lower bound of the margin

    def note_worst(bound: float, box) -> None:
        nonlocal worst
        if worst is None or bound < worst[0]:
            worst = (bound, box)

    while stack and boxes < max_boxes:
        box, _ = stack.popleft()
        boxes += 1
        balls = [interval(lo, hi) for lo, hi in box]
        P = pf(balls) if pf else None
        if P is not None and P <= 0:
            vol["vacuous"] += _measure(box)
            continue
        M = mf(balls)
        premise_all = P is None or P > 0
        ok = (M > 0) if claim.strict else (M >= -claim.tol)
        bad = (M <= 0) if claim.strict else (M < -claim.tol)
        if ok:  # the margin is positive on the whole box, wherever the premise holds or not
            vol["certified"] += _measure(box)
            continue
        if premise_all and bad:
            vol["refuted"] += _measure(box)
            if ce is None:
                ce = [(lo + hi) / 2 for lo, hi in box]
            break
        mid = [(lo + hi) / 2 for lo, hi in box]
        if ce is None and is_counterexample_fast(claim, mf, pf, mid) and is_counterexample(claim, mid):
            ce = mid
            break  # a verified counterexample decides the claim
        lower = float(M.lower()) if M.is_finite() else -math.inf
        indeterminate += not M.is_finite()
        widths = [hi - lo for lo, hi in box]
        j = int(np.argmax(widths))
        if widths[j] < min_width:
            vol["undecided"] += _measure(box)
            tiny += 1
            tiny_vol += _measure(box)
            note_worst(lower, box)
            continue
        lo, hi = box[j]
        m = (lo + hi) / 2
        for half in ((lo, m), (m, hi)):
            nb = list(box)
            nb[j] = half
            stack.append((nb, lower))
    left = len(stack)
    for b, bound in stack:
        vol["undecided"] += _measure(b)
        note_worst(bound, b)
    frac = {k: (v / total if total else 0.0) for k, v in vol.items()}
    if ce is not None and is_counterexample(claim, ce):
        verdict = "fails"
    elif frac["undecided"] == 0 and frac["refuted"] == 0:
        verdict = "holds"
    else:
        verdict = "undecided"
    where = f"on the {len(roots)} faces of the box away from 0" if faces else "on the box"
    technique = "Arb B&B, faces" if faces else "Arb B&B, box"
    text = f"Arb branch and bound {where}: {boxes} boxes; "
    if verdict == "fails":
        text += "stopped at a counterexample (a box midpoint, re-checked rigorously)"
    else:
        text += "volume fractions " + ", ".join(f"{k} {v:.4g}" for k, v in frac.items())
    extra: dict = {}
    if verdict == "undecided":
        why = []
        if left:
            why.append(f"cap of {max_boxes} boxes reached with {left} boxes left")
        if tiny:
            why.append(f"{tiny} boxes narrower than {min_width:g} still straddle 0 (the margin touches 0 there, "
                       f"e.g. where the premise's boundary meets the margin's zero set), "
                       f"{tiny_vol / total if total else 0:.3g} of the volume")
        if indeterminate:
            why.append(f"{indeterminate} enclosures were indeterminate (a division by a ball containing 0)")
        if worst is not None:
            why.append(f"worst box {_box_text(worst[1], names)} (margin ≥ {worst[0]:.4g})")
        text += f"; undecided {frac['undecided']:.4g} of the volume: " + "; ".join(why)
        extra = {"undecided_fraction": frac["undecided"], "cap_reached": bool(left), "boxes_left": left,
                 "tiny_boxes": tiny, "worst_box": None if worst is None else [list(b) for b in worst[1]]}
    res = MethodResult(claim, "certificate", verdict, samples=boxes, violations=int(ce is not None),
                       counterexample=dict(zip(names, map(float, ce), strict=True)) if verdict == "fails" else None,
                       fractions={k: float(f"{v:.6g}") for k, v in frac.items()}, seconds=time.perf_counter() - t0,
                       technique=technique, detail="; ".join(notes + [text]), extra=extra)
    if verdict == "fails":
        res.worst_margin = point_margin(claim, ce)
    return res


_SIMPLIFIED: dict[sp.Expr, sp.Expr] = {}
SIGN_PROOF_OPS = 200  # count_ops above which the sign proof is not tried
SIGN_PROOF_FORMS = 16


def _sign_proof(claim: Inequality) -> str | None:
    """The margin's sign on the whole box from SymPy's assumptions: each variable x in [lo, hi] is written
    lo + s or hi − s with s ≥ 0 (an identity on the box); if the margin is then provably positive (≥ 0 for a
    non-strict claim) the claim holds everywhere, premise or not. Exact where SymPy's sign rules decide, a
    refusal (None) otherwise; tried on small margins with few forms only."""
    if sp.count_ops(claim.margin) > SIGN_PROOF_OPS:
        return None
    choices = []
    for lo, hi in claim.domain:
        sides = [("lo", lo)] if lo == 0 else [("hi", hi)] if hi == 0 else [("lo", lo), ("hi", hi)]
        choices.append(sides)
    forms = list(itertools.islice(itertools.product(*choices), SIGN_PROOF_FORMS + 1))
    if len(forms) > SIGN_PROOF_FORMS:
        return None
    slack = [sp.Dummy(f"s_{v}", nonnegative=True) for v in claim.variables]
    for form in forms:
        sub = {v: exact_number(end) + s if side == "lo" else exact_number(end) - s
               for v, (side, end), s in zip(claim.variables, form, slack, strict=True)}
        m = claim.margin.xreplace(sub)
        sign = m.is_positive if claim.strict else m.is_nonnegative
        if sign:
            where = ", ".join(f"{v} = {float(end):g} {'+' if side == 'lo' else '−'} s"
                              for v, (side, end) in zip(claim.variables, form, strict=True))
            return f"SymPy proves the margin {'positive' if claim.strict else 'non-negative'} with {where}, s ≥ 0: " \
                   f"{sp.sstr(sp.factor(m) if m.is_polynomial() else m)[:200]}"
    return None


def _eliminated(claim: Inequality) -> tuple[Inequality, Callable, str, str] | None:
    """Variables that drop out of the margin and premise once simplified exactly (``expand``; through the Sinc
    family's quotients with `simplify_sinc`): the claim on the others, with the lift that puts back a non-zero
    value for each dropped one (the reduced claim keeps its origin, so nothing is lost by dropping them)."""
    if len(claim.variables) > 16:
        return None
    m = claim.margin
    if m not in _SIMPLIFIED:
        try:
            _SIMPLIFIED[m] = simplify_sinc(m) if m.atoms(*SINC_FAMILY) else sp.expand(m)
        except Exception:  # noqa: BLE001 -- no simplification is no reduction, never a crash
            _SIMPLIFIED[m] = m
    m = _SIMPLIFIED[m]
    used = m.free_symbols | (claim.premise.free_symbols if claim.premise is not None else set())
    keep = [i for i, v in enumerate(claim.variables) if v in used]
    if len(keep) == len(claim.variables) or not keep:
        return None
    dropped = [claim.variables[i] for i in range(len(claim.variables)) if i not in keep]
    reduced = replace(claim, id=f"{claim.id} (reduced)", variables=tuple(claim.variables[i] for i in keep),
                      domain=tuple(claim.domain[i] for i in keep), margin=m, homogeneous=False, reduction=None)
    fill = [hi if hi != 0 else lo for lo, hi in claim.domain]

    def lift(point: list[float]) -> list[float]:
        out = list(fill)
        for i, x in zip(keep, point, strict=True):
            out[i] = x
        return out

    text = f"exact simplification: {', '.join(map(str, dropped))} drop out of the margin and premise"
    return reduced, lift, text, f"elimination of {', '.join(map(str, dropped))}"


def _via_reduction(claim: Inequality, reduced: Inequality, lift: Callable, text: str, how: str, max_boxes: int,
                   min_width: float, exact: bool) -> MethodResult:
    """The certificate of `claim` decided on `reduced`, which implies it: `holds` carries over; a counterexample
    carries over once lifted to a point of `claim` and re-checked there; otherwise `undecided`."""
    t0 = time.perf_counter()
    r = certificate(reduced, max_boxes=max_boxes, min_width=min_width, exact=exact)
    names = [str(v) for v in claim.variables]
    res = MethodResult(claim, "certificate", r.verdict, samples=r.samples, fractions=r.fractions, extra=r.extra,
                       technique=f"{how} + {r.technique}", detail=f"{text}; {r.detail}")
    if r.verdict == "fails":
        point = lift([r.counterexample[str(v)] for v in reduced.variables])
        if point is not None and is_counterexample(claim, point):
            res.violations, res.counterexample = 1, dict(zip(names, map(float, point), strict=True))
            res.worst_margin = point_margin(claim, point)
        else:
            res.verdict = "undecided"
            res.detail += "; the reduced claim's counterexample is not realised by a point of the claim, so the " \
                          "reduction cannot refute it"
    res.seconds = time.perf_counter() - t0
    return res


def is_counterexample_fast(claim, mf, pf, point) -> bool:
    """A one-sided screen before :func:`is_counterexample`: True only when the Arb balls of the compiled margin mf
    and premise pf at the point prove a violation (the origin is not excluded here)."""
    balls = [interval(x, x) for x in point]
    P = pf(balls) if pf else None
    if P is not None and not P > 0:
        return False
    M = mf(balls)
    return bool(M <= 0) if claim.strict else bool(M < -claim.tol)


# ---------------------------------------------------------------- one claim, all its methods
def verify(claim: Inequality, samples: int, seed: int, starts: int = 8, max_boxes: int = 200_000,
           methods: Sequence[str] | None = None) -> list[MethodResult]:
    """The claim's methods (or `methods`), in order: sampling of `samples` points, falsification from the sampling's
    worst point and the `starts` worst of a separate seeded sample, the certificate within `max_boxes` boxes."""
    out: list[MethodResult] = []
    methods = claim.methods if methods is None else methods
    sampled = None
    if "sampling" in methods or "falsification" in methods:
        sampled = sampling(claim, samples, seed)
        if "sampling" in methods:
            out.append(sampled)
    if "falsification" in methods:
        worst = _worst_starts(claim, starts, seed)
        if sampled is not None and sampled.extra.get("worst_point") is not None:
            worst = [np.asarray(sampled.extra["worst_point"])] + worst  # the sampling's worst point first
        out.append(falsification(claim, worst, seed))
    if "certificate" in methods:
        out.append(certificate(claim, max_boxes=max_boxes))
    return out


def _worst_starts(claim: Inequality, k: int, seed: int, n: int = 20_000) -> list[np.ndarray]:
    f = numpy_functions(claim)
    X = sample_box(np.random.default_rng(seed + 1), claim.domain, n)
    with np.errstate(all="ignore"):
        mg, pr = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in f(*X.T))
    score = np.where(pr > 0, mg, np.inf)
    return [X[i] for i in np.argsort(score)[:k]]


@lru_cache(maxsize=4096)
def exact_number(v: float) -> sp.Expr:
    """The SymPy number a float stands for in a claim (``nsimplify``: 0.1 is 1/10), cached."""
    return sp.nsimplify(v)


def with_values(claim: Inequality, values: dict[sp.Symbol, float], **changes) -> Inequality:
    """The claim with some symbols fixed to numbers (gains, constants)."""
    sub = {k: exact_number(float(v)) for k, v in values.items()}
    return replace(claim, margin=claim.margin.xreplace(sub),
                   premise=None if claim.premise is None else claim.premise.xreplace(sub), **changes)
