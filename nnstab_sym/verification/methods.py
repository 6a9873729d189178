"""Verification of inequality claims by three methods, each labelled with its guarantee.

A claim says: margin(v) > 0 (or ≥ 0 when not strict) for every v in the box where
premise(v) > 0.  Methods:

- ``sampling`` (guarantee ``statistical``): seeded uniform and boundary-biased samples,
  vectorised with NumPy; count, violations, worst sample, margin histogram.
- ``falsification`` (guarantee ``falsification``): minimise the margin with IPOPT (CasADi
  ``nlpsol``) subject to the premise, multistart from the worst samples; a candidate is
  re-checked in 50-digit arithmetic before it counts.
- ``certificate`` (guarantee ``sound``): branch and bound over boxes with Arb balls; reports
  the certified, refuted and undecided volume fractions.  For positively homogeneous claims
  (margin and premise scale with a positive power along rays) it suffices, and is what is
  done, to certify the surface of a box around 0.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
import sympy as sp

from ..model import lowering
from ..model.functions import NUMPY_FUNCS
from .intervals import compile_interval, interval

PREMISE_MARGIN = 1e-6  # IPOPT keeps premise ≥ this, so its optimum survives the exact re-check

GUARANTEE = {"sampling": "statistical", "falsification": "falsification", "certificate": "sound",
             "trajectory": "trajectory", "random-matrices": "statistical"}


@dataclass(frozen=True)
class Inequality:
    id: str
    equations: tuple[str, ...]
    statement: str
    variables: tuple[sp.Symbol, ...]
    margin: sp.Expr
    domain: tuple[tuple[float, float], ...]
    premise: sp.Expr | None = None
    strict: bool = True
    homogeneous: bool = False
    expected: str = "holds"
    assumptions: tuple[str, ...] = ()
    methods: tuple[str, ...] = ("sampling", "falsification", "certificate")
    note: str = ""
    tol: float = 0.0  # a non-strict claim tolerates margin ≥ −tol (floating-point zeros)

    def check(self) -> None:
        if len(self.domain) != len(self.variables):
            raise ValueError(f"claim {self.id}: {len(self.domain)} ranges for {len(self.variables)} variables")
        for (lo, hi), v in zip(self.domain, self.variables, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
                raise ValueError(f"claim {self.id}: empty or inverted range for {v}: [{lo}, {hi}]")
        extra = (self.margin.free_symbols | (self.premise.free_symbols if self.premise is not None else set())) \
            - set(self.variables)
        if extra:
            raise ValueError(f"claim {self.id}: unbound symbols {sorted(map(str, extra))}")


@dataclass
class MethodResult:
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

    @property
    def guarantee(self) -> str:
        return GUARANTEE[self.method]

    @property
    def as_expected(self) -> bool:
        return self.verdict == self.claim.expected

    def to_json(self) -> dict:
        c = self.claim
        return {
            "id": c.id, "equations": list(c.equations), "statement": c.statement, "method": self.method,
            "guarantee": self.guarantee, "verdict": self.verdict, "expected": c.expected,
            "samples": self.samples, "violations": self.violations,
            "worst_margin": None if self.worst_margin is None else float(f"{self.worst_margin:.6e}"),
            "counterexample": None if self.counterexample is None
            else {k: float(f"{v:.12g}") for k, v in self.counterexample.items()},
            "fractions": self.fractions, "detail": self.detail, "assumptions": list(c.assumptions),
        }


def _violates(m, strict: bool, tol: float = 0.0):
    return m <= 0 if strict else m < -tol


# ---------------------------------------------------------------- sampling
def numpy_functions(claim: Inequality) -> Callable:
    exprs = [claim.margin, claim.premise if claim.premise is not None else sp.S.One]
    return sp.lambdify(claim.variables, exprs, modules=[NUMPY_FUNCS, "numpy"], cse=True)


def sample_box(rng, domain, n: int, boundary_fraction: float = 0.25) -> np.ndarray:
    lo, hi = np.array(domain).T
    X = rng.uniform(lo, hi, size=(n, len(lo)))
    k = int(n * boundary_fraction)
    if k:
        cols = rng.integers(0, len(lo), k)
        side = rng.integers(0, 2, k)
        X[np.arange(k), cols] = np.where(side == 1, hi[cols], lo[cols])
    return X


def sampling(claim: Inequality, n: int, seed: int, batch: int = 1 << 18) -> MethodResult:
    claim.check()
    f = numpy_functions(claim)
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
    return MethodResult(claim, "sampling", "fails" if viol else "holds", samples=n, violations=viol,
                        worst_margin=None if worst == math.inf else worst,
                        counterexample=ce, histogram=hist, seconds=seconds,
                        detail=f"{n} seeded samples (seed {seed}), 25% on the box faces; {viol} violations",
                        extra={"worst_point": None if worst_x is None else list(map(float, worst_x))})


# ---------------------------------------------------------------- exact re-check
def exact_margin(claim: Inequality, point: Sequence[float]) -> tuple[sp.Float, sp.Float]:
    """Margin and premise at a point given as exact binary fractions, in 50-digit arithmetic."""
    sub = {v: sp.Rational(float(x)) for v, x in zip(claim.variables, point, strict=True)}
    m = sp.N(claim.margin.xreplace(sub), 50)
    p = sp.N(claim.premise.xreplace(sub), 50) if claim.premise is not None else sp.Float(1)
    return m, p


def is_counterexample(claim: Inequality, point) -> bool:
    m, p = exact_margin(claim, point)
    return bool(p > 0 and (m <= 0 if claim.strict else m < -claim.tol))


# ---------------------------------------------------------------- falsification
def falsification(claim: Inequality, starts: Sequence[Sequence[float]], seed: int) -> MethodResult:
    claim.check()
    t0 = time.perf_counter()
    names = [str(v) for v in claim.variables]
    x = ca.SX.sym("v", len(claim.variables))
    env = {v: x[i] for i, v in enumerate(claim.variables)}
    margin, premise = lowering.lower([claim.margin, claim.premise if claim.premise is not None else sp.S.One], env)
    lo, hi = (list(a) for a in np.array(claim.domain).T)
    nlp = {"x": x, "f": margin, "g": premise}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300,
            "error_on_fail": False}
    solver = ca.nlpsol("falsify", "ipopt", nlp, opts)
    rng = np.random.default_rng(seed)
    pts = [np.asarray(s, dtype=float) for s in starts] + list(sample_box(rng, claim.domain, 4, 0.0))
    best, best_x = math.inf, None

    def found(point, detail: str) -> MethodResult:
        m, _ = exact_margin(claim, point)
        return MethodResult(claim, "falsification", "fails", samples=len(pts), violations=1, worst_margin=float(m),
                            counterexample=dict(zip(names, map(float, point), strict=True)),
                            seconds=time.perf_counter() - t0, detail=detail)

    for s in pts:
        sol = solver(x0=s, lbx=lo, ubx=hi, lbg=PREMISE_MARGIN, ubg=math.inf)
        xs = np.clip(np.array(sol["x"]).ravel(), lo, hi)
        val = float(sol["f"])
        if val < best:
            best, best_x = val, xs
        if is_counterexample(claim, xs):
            return found(xs, f"IPOPT from {len(pts)} starts; counterexample re-checked in 50 digits")
    for k, s in enumerate(pts):  # IPOPT found none: a start point that violates still is a counterexample
        if is_counterexample(claim, s):
            return found(s, f"IPOPT did not end at a violation; start {k} (a worst sample) violates "
                            "(re-checked in 50 digits)")
    return MethodResult(claim, "falsification", "holds", samples=len(pts), worst_margin=None if best_x is None
                        else best, seconds=time.perf_counter() - t0,
                        detail=f"IPOPT from {len(pts)} starts (worst samples first) found no counterexample; "
                               "this is not a proof")


# ---------------------------------------------------------------- certificate (branch and bound)
def _faces(domain) -> list[list[tuple[float, float]]]:
    faces = []
    for i, (lo, hi) in enumerate(domain):
        for side in (lo, hi):
            face = list(domain)
            face[i] = (side, side)
            faces.append(face)
    return faces


def _measure(box) -> float:
    w = [hi - lo for lo, hi in box if hi > lo]
    return float(np.prod(w)) if w else 0.0


def certificate(claim: Inequality, max_boxes: int = 200_000, min_width: float = 1e-9) -> MethodResult:
    claim.check()
    t0 = time.perf_counter()
    mf = compile_interval(claim.margin, claim.variables)
    pf = compile_interval(claim.premise, claim.variables) if claim.premise is not None else None
    if claim.homogeneous:
        lo_hi = np.array(claim.domain)
        if not (lo_hi[:, 0] < 0).all() or not (lo_hi[:, 1] > 0).all():
            raise ValueError(f"claim {claim.id}: a homogeneous claim needs a box around 0")
    roots = _faces(claim.domain) if claim.homogeneous else [list(claim.domain)]
    total = sum(_measure(b) for b in roots)
    vol = {"certified": 0.0, "vacuous": 0.0, "refuted": 0.0, "undecided": 0.0}
    stack = deque(roots)  # breadth first: the largest boxes, spread over the domain, come first
    boxes = 0
    ce = None
    while stack and boxes < max_boxes:
        box = stack.popleft()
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
        widths = [hi - lo for lo, hi in box]
        j = int(np.argmax(widths))
        if widths[j] < min_width:
            vol["undecided"] += _measure(box)
            continue
        lo, hi = box[j]
        m = (lo + hi) / 2
        for half in ((lo, m), (m, hi)):
            nb = list(box)
            nb[j] = half
            stack.append(nb)
    vol["undecided"] += sum(_measure(b) for b in stack)
    frac = {k: (v / total if total else 0.0) for k, v in vol.items()}
    names = [str(v) for v in claim.variables]
    if ce is not None and is_counterexample(claim, ce):
        verdict = "fails"
    elif frac["undecided"] == 0 and frac["refuted"] == 0:
        verdict = "holds"
    else:
        verdict = "undecided"
    where = "on the 2n faces of the box (homogeneous claim)" if claim.homogeneous else "on the box"
    res = MethodResult(claim, "certificate", verdict, samples=boxes, violations=int(ce is not None),
                       counterexample=dict(zip(names, map(float, ce), strict=True)) if verdict == "fails" else None,
                       fractions={k: float(f"{v:.6g}") for k, v in frac.items()}, seconds=time.perf_counter() - t0,
                       detail=f"Arb branch and bound {where}: {boxes} boxes; "
                              + ("stopped at a counterexample (a box midpoint, re-checked in 50 digits)"
                                 if verdict == "fails" else "volume fractions "
                                 + ", ".join(f"{k} {v:.4g}" for k, v in frac.items())))
    if verdict == "fails":
        res.worst_margin = float(exact_margin(claim, ce)[0])
    return res


def is_counterexample_fast(claim, mf, pf, point) -> bool:
    balls = [interval(x, x) for x in point]
    P = pf(balls) if pf else None
    if P is not None and not P > 0:
        return False
    M = mf(balls)
    return bool(M <= 0) if claim.strict else bool(M < -claim.tol)


# ---------------------------------------------------------------- one claim, all its methods
def verify(claim: Inequality, samples: int, seed: int, starts: int = 8, max_boxes: int = 200_000,
           methods: Sequence[str] | None = None) -> list[MethodResult]:
    out: list[MethodResult] = []
    methods = claim.methods if methods is None else methods
    sampled = None
    if "sampling" in methods or "falsification" in methods:
        sampled = sampling(claim, samples, seed)
        if "sampling" in methods:
            out.append(sampled)
    if "falsification" in methods:
        worst = _worst_starts(claim, starts, seed)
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


def with_values(claim: Inequality, values: dict[sp.Symbol, float], **changes) -> Inequality:
    """The claim with some symbols fixed to numbers (gains, constants)."""
    sub = {k: sp.nsimplify(v) for k, v in values.items()}
    return replace(claim, margin=claim.margin.xreplace(sub),
                   premise=None if claim.premise is None else claim.premise.xreplace(sub), **changes)
