"""Verification of inequality claims by three methods, each labelled with its guarantee.

A claim says: margin(v) > 0 (or ≥ 0 when not strict) for every v in the box where
premise(v) > 0 (and v ≠ 0 when the claim is flagged ``homogeneous``), with real-number
semantics: the claim is *undefined* at a point where its premise is undefined, or where the
premise holds and its margin is undefined (sqrt, log, a division, ... outside its real domain,
:mod:`.intervals`).  Every point is decided rigorously by :func:`classify_point` (Arb balls at
53 up to 4096 bits: undefined, violates, satisfies, or cannot tell).  Verdicts: ``holds``,
``fails`` (always with a counterexample that :func:`is_counterexample` confirms; a point whose
ball holds the bound is none, so identities are never refuted), ``undefined`` (with a point or a
sub-box where the claim is undefined; never ``holds`` or ``fails`` once one is known) and
``undecided`` (the certificate).  Methods:

- ``sampling`` (guarantee ``statistical``): seeded uniform and boundary-biased samples,
  vectorised with NumPy; its worst candidate violations and its samples that are not finite in
  floats are re-checked rigorously; count, violations, worst sample, margin histogram.
- ``falsification`` (guarantee ``falsification``): minimise the margin with IPOPT (CasADi
  ``nlpsol``) subject to the premise, multistart from the worst samples; a candidate counts
  only once confirmed rigorously beyond a noise floor δ.  The worst margin it reports is over
  points that satisfy the premise only.
- ``certificate`` (guarantee ``sound``): the other methods' counterexamples and undefined
  points checked first; then branch and bound over boxes with Arb enclosures that carry a
  definedness status; reports the certified, refuted and undecided volume fractions, and when
  undecided what is left and why.  The face reduction (certify the faces of the box only) is
  used only once SymPy has *proved* margin(λv) = λᵖ·margin(v) and premise(λv) = λ^q·premise(v)
  for every λ > 0 (see `homogeneity`); a ``homogeneous`` flag alone is never trusted, it only
  excludes v = 0 from the claim.  A quadratic form with rational coefficients and no premise is
  decided exactly first: by Sylvester's criterion (strict, origin excluded, 0 inside the box)
  or by all principal minors (non-strict).  The result's ``technique`` says which decided.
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

import flint
import numpy as np
import sympy as sp

from ..cache import memo
from ..model import function_table
from ..model.expressions import undefined_constant, undefined_text  # noqa: F401  (the one checker, shared)
from ..model.functions import SINC_FAMILY, simplify_sinc
from .intervals import DEFINED, UNDEFINED, compile_enclosure, compile_interval, interval
from .nlp import solve as nlp_solve  # every IPOPT solve: Ctrl-C inside one ends the run (130)
from .numpy_lambdify import lambdify_numpy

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


_CHECKED: set[tuple] = set()


def _assumption_clash(v: sp.Symbol, lo: float, hi: float) -> str:
    """Why variable v's SymPy assumptions do not fit its range [lo, hi] ("" when they do)."""
    if v.is_integer or v.is_rational:
        return "is assumed integer or rational by SymPy: a claim's variables range over the reals"
    for name, holds in (("positive", lo > 0), ("nonnegative", lo >= 0), ("negative", hi < 0),
                        ("nonpositive", hi <= 0)):
        if getattr(v, f"is_{name}") and not holds:
            return f"is {name} (a SymPy assumption) but its range is [{lo:g}, {hi:g}]"
    return ""


@dataclass(frozen=True)
class Inequality:
    """A claim: margin(v) > 0 (≥ −tol when not strict) for every v in the box ``domain`` where premise(v) > 0.

    With ``homogeneous``, v ≠ 0 (or the named variables not all 0). The claim carries its equations, statement,
    expectation and the methods to run; ``verify_claim`` checks it.

    Attributes
    ----------
    id : str
        A short name (``t1.54``), unique in a campaign.
    equations : tuple of str
        The paper's equation numbers the claim is about (``("54",)``).
    statement : str
        The claim in words, for the report.
    variables : tuple of sympy.Symbol
        The variables v, real symbols.
    margin : sympy.Expr
        The expression that must be > 0 (≥ −tol when not ``strict``).
    domain : tuple of (float, float)
        One finite range [lo, hi] per variable, in the order of ``variables``.
    premise : sympy.Expr, optional
        Where the claim is stated: points with premise(v) > 0; None: the whole box.
    strict : bool
        ``margin > 0`` (True, default) or ``margin ≥ −tol``.
    homogeneous : bool or tuple of str
        True: the claim excludes v = 0; a tuple of variable names: the points where those are all 0 ("for all gains,
        for e ≠ 0"); False (default): nothing excluded.
    expected : {"holds", "fails", "undefined", None}
        The expectation; None: the verdict itself decides the exit code.
    assumptions : tuple of str
        The paper's assumptions the claim takes (``("Assumption 4",)``), for the report.
    methods : tuple of str
        Which of ``sampling``, ``falsification``, ``certificate`` run, in that order.
    note : str
        A remark for the report.
    tol : float
        The tolerance of a non-strict claim (floating-point zeros), default 0.
    reduction : Reduction, optional
        For the certificate: decide this equivalent claim instead (not part of equality).
    source : dict, optional
        The claim language's text, if the claim came from a campaign file (not part of equality).
    """
    id: str
    equations: tuple[str, ...]
    statement: str
    variables: tuple[sp.Symbol, ...]
    margin: sp.Expr
    domain: tuple[tuple[float, float], ...]
    premise: sp.Expr | None = None
    strict: bool = True
    # the claim excludes v = 0 (True), or the points where the named variables are all 0 (a tuple of names: "for
    # all gains, for e ≠ 0"); see `homogeneity` for what the certificate does with it
    homogeneous: bool | tuple[str, ...] = False
    expected: str | None = None  # holds | fails | None (no expectation: the verdict itself decides the exit code)
    assumptions: tuple[str, ...] = ()
    methods: tuple[str, ...] = ("sampling", "falsification", "certificate")
    note: str = ""
    tol: float = 0.0  # a non-strict claim tolerates margin ≥ −tol (floating-point zeros)
    reduction: Reduction | None = field(default=None, compare=False, hash=False)  # certificate: decide this
    source: dict | None = field(default=None, compare=False, hash=False)  # the claim language's text, if any

    def check(self) -> None:
        """Refuse a malformed claim (ValueError, one line).

        Refused: not one finite range [lo, hi] (lo ≤ hi) per variable, a symbol outside ``variables``, ``expected`` not
        ``holds``, ``fails``, ``undefined`` or None; a margin or premise with a part undefined for every value of the
        variables (1/0, log(0), sqrt(-1), atan2(0, 0): ``undefined_constant``); a variable whose SymPy assumptions
        contradict
        its range (a positive symbol over [-1, 1]) or that is assumed integer or rational (SymPy would simplify with it:
        sin(pi*n) = 0).

        Raises
        ------
        ValueError
            Naming the claim and what is wrong.
        """
        key = fingerprint(self) + (self.id, self.expected)
        if key in _CHECKED:
            return
        if len(self.domain) != len(self.variables):
            raise ValueError(f"claim {self.id}: {len(self.domain)} ranges for {len(self.variables)} variables")
        for (lo, hi), v in zip(self.domain, self.variables, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(f"claim {self.id}: the range of {v} must be finite: [{lo}, {hi}]")
            if not lo <= hi:  # a point [a, a] is a range too
                raise ValueError(f"claim {self.id}: inverted range for {v}: [{lo}, {hi}]")
            clash = _assumption_clash(v, lo, hi)
            if clash:
                raise ValueError(f"claim {self.id}: variable {v} {clash}")
        extra = (self.margin.free_symbols | (self.premise.free_symbols if self.premise is not None else set())) \
            - set(self.variables)
        if extra:
            raise ValueError(f"claim {self.id}: unbound symbols {sorted(map(str, extra))}")
        if self.expected not in (None, "holds", "fails", "undefined"):
            raise ValueError(f"claim {self.id}: expected must be 'holds', 'fails', 'undefined' or None, "
                             f"got {self.expected!r}")
        for what, e in (("margin", self.margin), ("premise", self.premise)):
            bad = None if e is None else undefined_constant(e)
            if bad is not None:
                raise ValueError(f"claim {self.id}: the {what} is undefined for every value of the variables: "
                                 f"{undefined_text(bad)}")
        if len(_CHECKED) > 4096:
            _CHECKED.clear()
        _CHECKED.add(key)

    def homogeneous_indices(self) -> tuple[int, ...]:
        """The positions of the variables the claim is homogeneous in.

        Returns
        -------
        tuple of int
            All positions for ``homogeneous = True``, those of the named variables for a tuple of names, none for False.
        """
        if self.homogeneous is True:
            return tuple(range(len(self.variables)))
        if not self.homogeneous:
            return ()
        names = [str(v) for v in self.variables]
        return tuple(names.index(n) for n in self.homogeneous if n in names)

    def excludes(self, point) -> bool:
        """Whether the claim is not stated at a point.

        Parameters
        ----------
        point : sequence of float
            A value of the variables, in the order of ``variables``.

        Returns
        -------
        bool
            True at the origin of a claim flagged ``homogeneous = True`` (v ≠ 0), or where every variable that
            ``homogeneous`` names is 0.
        """
        idx = self.homogeneous_indices()
        return bool(idx) and all(float(point[i]) == 0.0 for i in idx)


@dataclass
class MethodResult:
    """One method's outcome on one claim.

    Attributes
    ----------
    claim : Inequality
        The claim.
    method : str
        ``sampling``, ``falsification``, ``certificate`` or ``trajectory``.
    verdict : {"holds", "fails", "undecided", "undefined"}
        What the method found.
    samples : int
        Points evaluated (sampling), starts (falsification) or boxes visited (certificate).
    violations : int
        Points where the margin violated the claim.
    worst_margin : float, optional
        The smallest margin seen (in the margin's own units).
    counterexample : dict of str to float, optional
        A point where the claim fails, by variable name (checked with Arb).
    detail : str
        One line for the report.
    fractions : dict of str to float, optional
        The certificate's fractions of the box: ``certified``, ``vacuous``, ``refuted``, ``undecided``.
    histogram : tuple of (list of float, list of int), optional
        Bin edges and counts of the sampled margins.
    seconds : float
        Time the method took (s); measured, never written into committed reports.
    extra : dict
        What else the method found (its worst point, an undefined point, …), for the other methods.
    technique : str
        How a certificate decided: ``Arb B&B, box``, ``Arb B&B, faces``, ``Sylvester, exact``, …
    undefined : dict, optional
        With verdict ``undefined``: ``{"point": {name: x}}`` or ``{"box": {name: [lo, hi]}}``.
    """
    claim: Inequality
    method: str
    verdict: str  # holds | fails | undecided | undefined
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
    undefined: dict | None = None  # verdict undefined: {"point": {name: x}} or {"box": {name: [lo, hi]}}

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
        """ok (as expected) | undecided | undefined (the claim is undefined somewhere it is stated) | failed (a
        verdict that contradicts the expectation, or a `fails` where nothing was expected)."""
        if self.as_expected:
            return "ok"
        return self.verdict if self.verdict in ("undecided", "undefined") else "failed"

    @property
    def false_alarm(self) -> bool:
        """A claim expected to hold comes back `fails`."""
        return self.claim.expected == "holds" and self.verdict == "fails"

    def to_json(self) -> dict:
        """The result as ``results.json`` records it.

        Returns
        -------
        dict
            The claim's id, equations and statement, the method, its guarantee and verdict, counts, the worst margin to
            7
            digits, the counterexample's floats exactly (17 significant digits at most), no timings.
        """
        c = self.claim
        return {
            "id": c.id, "equations": list(c.equations), "statement": c.statement, "method": self.method,
            "guarantee": self.guarantee, "verdict": self.verdict, "expected": c.expected,
            "samples": self.samples, "violations": self.violations,
            "worst_margin": None if self.worst_margin is None else float(f"{self.worst_margin:.6e}"),
            "counterexample": None if self.counterexample is None  # the exact float checked: inside its box
            else {k: float(v) for k, v in self.counterexample.items()},
            "fractions": self.fractions, "technique": self.technique or None, "detail": self.detail,
            "assumptions": list(c.assumptions),
            **({} if self.undefined is None else {"undefined": _undefined_json(self.undefined)}),
        }


def _undefined_json(u: dict) -> dict:
    if "point" in u:
        return {"point": {k: float(v) for k, v in u["point"].items()}}
    return {"box": {k: [float(a), float(b)] for k, (a, b) in u["box"].items()}}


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
        _NUMPY[key] = lambdify_numpy(claim.variables, exprs, function_table.numpy_namespace(), cse=True)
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


UNDEFINED_CHECKS = 32  # sample points whose margin or premise is not finite in floats, re-checked with Arb
VIOLATION_CHECKS = 64  # the worst candidate violations re-checked with Arb


def _float_odd(claim: Inequality, X: np.ndarray, mg: np.ndarray, pr: np.ndarray) -> np.ndarray:
    """Rows where the floats cannot tell: the premise not finite, or not clearly false and the margin not finite
    (NaN for sqrt or log of a negative number, ±inf for a division by 0 or log(0), or a mere overflow)."""
    odd = ~np.isfinite(pr) | ((pr > 0) & ~np.isfinite(mg))
    if claim.homogeneous:
        odd &= np.any(X[:, list(claim.homogeneous_indices())] != 0, axis=1)
    return odd


def sampling(claim: Inequality, n: int, seed: int, batch: int = 1 << 18,
             functions: Callable | None = None, exact_worst: bool = True) -> MethodResult:
    """Seeded uniform and boundary-biased samples of the box, evaluated in floats (NumPy).  A candidate violation
    (a float margin at or within rounding of the bound, the :data:`VIOLATION_CHECKS` worst) counts only once
    :func:`is_counterexample` confirms it rigorously; a sample whose margin or premise is not finite in floats is
    re-checked the same way (the first :data:`UNDEFINED_CHECKS`), and one where the claim is undefined
    (:func:`undefined_at`) makes the verdict `undefined`, naming the point.  Otherwise `fails` with the worst
    confirmed violation, else `holds`.  `functions`: the claim's (margin, premise) as a NumPy function, when the
    caller has it already (the gain map evaluates one function of the variables and the gains).
    `exact_worst=False` keeps the float worst margin and skips the re-checks (the gain map uses float verdicts
    only)."""
    claim.check()
    f = functions or numpy_functions(claim)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    bound = 0.0 if claim.strict else -claim.tol
    done = viol = odd_count = 0
    worst, worst_x = math.inf, None
    keep: list[np.ndarray] = []
    odd_pts: list[np.ndarray] = []
    cands: list[tuple[float, int, np.ndarray]] = []  # (float margin, sample index, point): the worst candidates
    while done < n:
        m = min(batch, n - done)
        X = sample_box(rng, claim.domain, m)
        with np.errstate(all="ignore"):
            mg, pr = (np.broadcast_to(np.asarray(a, dtype=float), (m,)) for a in f(*X.T))
        odd = _float_odd(claim, X, mg, pr)
        n_odd = int(np.count_nonzero(odd))
        if n_odd:
            odd_count += n_odd
            if len(odd_pts) < UNDEFINED_CHECKS:
                odd_pts += list(X[odd][:UNDEFINED_CHECKS - len(odd_pts)])
        active = (pr > 0) & np.isfinite(mg)
        if claim.homogeneous:
            active &= np.any(X[:, list(claim.homogeneous_indices())] != 0, axis=1)
        mg_a = np.where(active, mg, np.inf)
        viol += int(np.count_nonzero(active & _violates(mg, claim.strict, claim.tol)))
        i = int(np.argmin(mg_a))
        if mg_a[i] < worst:
            worst, worst_x = float(mg_a[i]), X[i].copy()
        if exact_worst:
            scale = float(np.max(np.abs(mg_a), where=np.isfinite(mg_a), initial=1.0))
            cand = np.nonzero(mg_a <= bound + NOISE * scale)[0]
            if cand.size:
                best = cand[np.argsort(mg_a[cand], kind="stable")[:VIOLATION_CHECKS]]
                cands = sorted(cands + [(float(mg_a[j]), done + int(j), X[j].copy()) for j in best],
                               key=lambda c: (c[0], c[1]))[:VIOLATION_CHECKS]
        if sum(len(k) for k in keep) < 200_000:
            keep.append(mg[active][:50_000])
        done += m
    margins = np.concatenate(keep) if keep else np.array([])
    hist = None
    if margins.size:
        counts, edges = np.histogram(margins[np.isfinite(margins)], bins=40)
        hist = ([float(e) for e in edges], [int(c) for c in counts])
    names = [str(v) for v in claim.variables]
    worst_point = None if worst_x is None else list(map(float, worst_x))
    if not exact_worst:
        seconds = time.perf_counter() - t0
        ce = dict(zip(names, map(float, worst_x), strict=True)) if (viol and worst_x is not None) else None
        return MethodResult(claim, "sampling", "fails" if viol else "holds", samples=n, violations=viol,
                            worst_margin=None if worst == math.inf else worst, counterexample=ce, histogram=hist,
                            seconds=seconds, detail=f"{n} seeded samples (seed {seed}), 25% on the box faces; {viol} "
                                                    "violations in floats; worst margin in floats",
                            extra={"worst_point": worst_point})
    undefined_pt, odd_violations = None, []
    for p in special_points(claim):  # where a pole or atan2(0, 0) often sits: no sample falls on it
        if undefined_at(claim, p):
            undefined_pt = canonical_undefined(claim, p)
            break
    for p in odd_pts if undefined_pt is None else ():  # in sample order
        kind = classify_point(claim, p)
        if kind == UNDEFINED_AT:
            undefined_pt = canonical_undefined(claim, p)
            break
        if kind == VIOLATES:
            odd_violations.append(p)
    ce = None
    for _, _, p in cands:  # the worst float margin first
        if is_counterexample(claim, p):
            ce = p
            break
    if ce is None and odd_violations:
        ce = odd_violations[0]
    if exact_worst and worst_x is not None and math.isfinite(worst):
        exact = point_margin(claim, worst_x)  # the worst sample found in floats, its margin exactly
        worst = exact if math.isfinite(exact) else worst
    within = ""
    if ce is not None:
        m_ce = point_margin(claim, ce)
        worst = min(worst, m_ce) if math.isfinite(m_ce) else worst
    elif worst_x is not None and math.isfinite(worst) and _violates(worst, claim.strict, claim.tol):
        # the worst sample's ball holds the bound: not a violation that can be confirmed, the bound within rounding
        worst, within = bound + 0.0, f" (its ball holds {bound:g}: the margin is {bound:g} within Arb's precision)"
    seconds = time.perf_counter() - t0
    detail = f"{n} seeded samples (seed {seed}), 25% on the box faces; "
    if undefined_pt is not None:
        verdict = "undefined"
        detail += (f"{odd_count} samples where the margin or premise is not finite in floats; the claim is undefined "
                   f"at {_point_text(undefined_pt, names)} (checked with Arb balls)")
    elif ce is not None:
        verdict = "fails"
        detail += f"{viol} violations in floats, the worst confirmed rigorously with Arb balls"
    else:
        verdict = "holds"
        viol = 0
        detail += "0 violations" + (f" (the worst samples within rounding of the bound, at most {VIOLATION_CHECKS}, "
                                    "re-checked with Arb balls: none is a violation)" if cands else "")
    if odd_count and undefined_pt is None:
        detail += f"; {odd_count} samples not finite in floats, none undefined once re-checked with Arb"
    detail += ("; worst margin: the exact value at the worst sample" + within if worst_x is not None
               else "; no sample where the margin is finite and the premise holds")
    res = MethodResult(claim, "sampling", verdict, samples=n, violations=max(viol, int(ce is not None)),
                       worst_margin=None if worst == math.inf else worst,
                       counterexample=None if ce is None or verdict != "fails"
                       else dict(zip(names, map(float, ce), strict=True)),
                       histogram=hist, seconds=seconds, detail=detail,
                       extra={"worst_point": worst_point})
    if undefined_pt is not None:
        res.violations = 0
        res.undefined = {"point": dict(zip(names, undefined_pt, strict=True))}
        res.extra["undefined_point"] = list(undefined_pt)
    if ce is not None:
        res.extra["counterexample_point"] = list(map(float, ce))
    return res


def special_points(claim: Inequality) -> list[list[float]]:
    """The box's centre and its point nearest to the origin (0 clipped into each range): where a pole such as 1/x or
    atan2(y, x)'s (0, 0) usually sits in a claim's box, and no random sample falls. Sampling and falsification check
    them for undefinedness only (rigorously); they never enter a worst margin or a counterexample."""
    centre = [(lo + hi) / 2 for lo, hi in claim.domain]
    near = [min(max(0.0, lo), hi) for lo, hi in claim.domain]
    out = [centre] + ([near] if near != centre else [])
    return [p for p in out if not claim.excludes(p)]


def _point_text(point, names) -> str:
    return "(" + ", ".join(f"{n} = {float(x)!r}" for n, x in zip(names, point, strict=True)) + ")"


# ---------------------------------------------------------------- exact re-check
def exact_margin(claim: Inequality, point: Sequence[float]) -> tuple[sp.Float, sp.Float]:
    """Margin and premise at a point given as exact binary fractions, in 50-digit arithmetic."""
    sub = {v: sp.Rational(float(x)) for v, x in zip(claim.variables, point, strict=True)}
    m = sp.N(claim.margin.xreplace(sub), 50)
    p = sp.N(claim.premise.xreplace(sub), 50) if claim.premise is not None else sp.Float(1)
    return m, p


_ARB: dict[tuple, tuple[Callable, Callable | None] | None] = {}


def interval_functions(claim: Inequality, inside: bool = True) -> tuple[Callable, Callable | None] | None:
    """(margin, premise) compiled to Arb enclosures (:func:`~.intervals.compile_enclosure`: each maps balls to
    (ball, status)), cached; None without an interval rule. `inside`: the balls lie in the claim's box (the domain
    conditions SymPy proves from the signs of its ranges are then not checked)."""
    key = (claim.margin, claim.premise, claim.variables, claim.domain if inside else None)
    if key not in _ARB:
        if len(_ARB) > 512:
            _ARB.clear()
        dom = claim.domain if inside else None
        try:
            _ARB[key] = (compile_enclosure(claim.margin, claim.variables, dom),
                         compile_enclosure(claim.premise, claim.variables, dom) if claim.premise is not None
                         else None)
        except TypeError:
            _ARB[key] = None
    return _ARB[key]


ARB_PRECISIONS = (53, 256, 1024, 4096)  # bits of the rigorous point checks, lowest first
VIOLATES, SATISFIES, UNDEFINED_AT = "violates", "satisfies", "undefined"  # what a point is, decided rigorously


def _inside(claim: Inequality, point) -> bool:
    return all(lo <= float(x) <= hi for x, (lo, hi) in zip(point, claim.domain, strict=True))


def _not_real(x: sp.Expr) -> bool:
    """SymPy's 50-digit value is not a real number (nan, zoo, ±oo, or a non-negligible imaginary part)."""
    if x.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        return True
    re, im = x.as_real_imag()
    return bool(im != 0 and abs(im) > 1e-30 * (1 + abs(re)))


def classify_point(claim: Inequality, point, delta: float | None = None) -> str | None:
    """What the exact point is for the claim, decided rigorously with Arb balls at 53 up to 4096 bits:
    :data:`UNDEFINED_AT` (the premise is undefined there, or it holds and the margin is undefined),
    :data:`VIOLATES` (the premise holds and the margin's ball lies on the violating side: ≤ 0 for a strict claim,
    < −tol otherwise; with `delta`, below −delta, resp. −tol − delta), :data:`SATISFIES` (the premise's ball is ≤ 0,
    or the margin's ball is on the right side), or None when the balls cannot tell (an identity's exact 0 stays inside
    every ball). A point excluded by the claim (the origin of a homogeneous one) satisfies it. Only an expression
    with no interval rule is evaluated by SymPy to 50 digits instead, and then decided only away from the bound."""
    if claim.excludes(point):
        return SATISFIES
    plain = delta is None
    bound = (0.0 if claim.strict else -claim.tol) - (delta or 0.0)
    fs = interval_functions(claim, _inside(claim, point))
    if fs is None:
        m, p = exact_margin(claim, point)
        if _not_real(p):
            return UNDEFINED_AT
        if p <= 0:
            return SATISFIES
        if _not_real(m):
            return UNDEFINED_AT
        if abs(m - bound) <= 1e-30 * (1 + abs(m)):
            return None
        bad = (m <= 0) if (claim.strict and plain) else (m < bound)
        return VIOLATES if bad else SATISFIES
    mf, pf = fs
    old = flint.ctx.prec
    try:
        for prec in ARB_PRECISIONS:
            flint.ctx.prec = prec
            balls = [flint.arb(float(x)) for x in point]
            P, ps = pf(balls) if pf else (None, DEFINED)
            if ps == UNDEFINED:
                return UNDEFINED_AT
            if ps == DEFINED and P is not None and P <= 0:
                return SATISFIES
            M, ms = mf(balls)
            b = flint.arb(bound)
            ok = (M > 0) if (claim.strict and plain) else (M >= b)
            bad = (M <= 0) if (claim.strict and plain) else (M < b)
            if ms == DEFINED and ok and ps == DEFINED:
                return SATISFIES
            if ps == DEFINED and (P is None or P > 0):
                if ms == UNDEFINED:
                    return UNDEFINED_AT
                if ms == DEFINED and bad:
                    return VIOLATES
    finally:
        flint.ctx.prec = old
    return None


def point_margin(claim: Inequality, point) -> float:
    """The margin at a point as a float (from a 256-bit Arb ball, or SymPy to 50 digits); NaN where it is undefined."""
    fs = interval_functions(claim, _inside(claim, point))
    if fs is not None:
        old = flint.ctx.prec
        try:
            flint.ctx.prec = 256
            M, status = fs[0]([flint.arb(float(x)) for x in point])
            if status == UNDEFINED:
                return math.nan
            if status == DEFINED and M.is_finite() and M.rad() < 1e-30 * (1 + abs(float(M.mid()))):
                return float(M.mid()) + 0.0  # no −0
        finally:
            flint.ctx.prec = old
    m = exact_margin(claim, point)[0]
    return math.nan if _not_real(m) else float(m) + 0.0


def is_counterexample(claim: Inequality, point) -> bool:
    """The point violates the claim, decided rigorously (:func:`classify_point`): Arb balls at the point, 53 up to 4096
    bits. Where the balls cannot tell, the point is not a counterexample (a margin that is exactly 0, as an identity's,
    stays inside every ball); nor is a point where the claim is undefined."""
    return classify_point(claim, point) == VIOLATES


def undefined_at(claim: Inequality, point) -> bool:
    """The claim is undefined at the point, decided rigorously (:func:`classify_point`): its premise is undefined
    there, or the premise holds and the margin is undefined (sqrt, log, a division, ... outside its real domain)."""
    return classify_point(claim, point) == UNDEFINED_AT


def confirmed_margin(claim: Inequality, point, delta: float) -> float | None:
    """The margin at the point when the point is a counterexample by more than the noise floor `delta`, else None:
    decided rigorously (:func:`classify_point`), the margin's Arb ball lies below −delta (below −tol − delta for a
    non-strict claim) and the premise's ball above 0, at 53 up to 4096 bits (SymPy to 50 digits only for an expression
    with no interval rule). A violation smaller than `delta` is rounding noise of the search, not a refutation."""
    if classify_point(claim, point, delta) != VIOLATES:
        return None
    return point_margin(claim, point)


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


def canonical_undefined(claim: Inequality, point) -> list[float]:
    """A point where the claim is undefined (:func:`undefined_at`), written canonically like a counterexample
    (:func:`canonical_counterexample`): snapped to the box's bounds and 0, rounded to 6 significant digits, then each
    coordinate set to the first of 0, the lower bound, the upper bound, or its value to 1…5 significant digits that
    keeps the claim undefined there (decided rigorously each time). The input point must be such a point."""
    lo, hi = (list(a) for a in np.array(claim.domain, dtype=float).T)
    cur = [float(x) for x in point]
    trial = [_snapped(short(_snapped(x, a, b), 6), a, b) for x, a, b in zip(cur, lo, hi, strict=True)]
    if undefined_at(claim, trial):
        cur = trial
    if len(cur) > SIMPLIFY_MAX_VARIABLES:
        return cur
    for i in range(len(cur)):
        for c in [0.0, lo[i], hi[i]] + [short(cur[i], d) for d in range(1, 6)]:
            if c == cur[i]:
                break
            if not lo[i] <= c <= hi[i]:
                continue
            trial = cur[:i] + [c] + cur[i + 1:]
            if undefined_at(claim, trial):
                cur = trial
                break
    return [x + 0.0 for x in cur]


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
    the noise floor).  Both verdict and point are then the same on any CPU and under a small shift of the starts.
    A start or end point where the margin or premise is not finite in floats is re-checked with Arb: where the claim
    is undefined (:func:`undefined_at`; the starts first, then the end points) the verdict is `undefined`, naming
    the point written canonically (:func:`canonical_undefined`).  CasADi's per-evaluation NaN warnings are off; the
    detail says how many IPOPT runs met an invalid number."""
    import casadi as ca  # CasADi (and IPOPT) only for the methods that search: a campaign without one loads neither

    from ..model import lowering

    claim.check()
    t0 = time.perf_counter()
    names = [str(v) for v in claim.variables]
    x = ca.SX.sym("v", len(claim.variables))
    env = {v: x[i] for i, v in enumerate(claim.variables)}
    margin, premise = lowering.lower([claim.margin, claim.premise if claim.premise is not None else sp.S.One], env)
    lo, hi = (list(a) for a in np.array(claim.domain).T)
    nlp = {"x": x, "f": margin, "g": premise}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": MAX_ITER,
            "error_on_fail": False, "show_eval_warnings": False}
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

    def odd(point) -> bool:
        """The floats cannot tell at the point: premise not finite, or margin not finite where the premise holds."""
        with np.errstate(all="ignore"):
            m, p = (float(np.asarray(a, dtype=float)) for a in f(*np.asarray(point, dtype=float)))
        return not claim.excludes(point) and (not math.isfinite(p) or (p > 0 and not math.isfinite(m)))

    found: list[tuple[float, int, list[float], str]] = []  # (margin to 3 digits, order, point, how)
    ends, converged, invalid = [], 0, 0
    for k, s in enumerate(pts):
        sol = nlp_solve(solver, x0=s, lbx=lo, ubx=hi, lbg=PREMISE_MARGIN, ubg=math.inf)
        xs = np.clip(np.array(sol["x"]).ravel(), lo, hi)
        ends.append(xs)
        converged += bool(solver.stats()["success"])
        invalid += solver.stats().get("return_status") in ("Invalid_Number_Detected", "Error_In_Step_Computation")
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
    nan_note = f"; {invalid} IPOPT runs met an invalid number (NaN or inf)" if invalid else ""
    undefined_pt = None
    for label, group in (("start", pts), ("end point", ends), ("special point", special_points(claim))):
        for k, point in enumerate(group):
            if (label == "special point" or odd(point)) and undefined_at(claim, point):
                where_u = (f"its {label} {k}" if label != "special point" else
                           ("the box's centre", "the box's point nearest to 0")[k])
                undefined_pt = canonical_undefined(claim, point)
                break
        if undefined_pt is not None:
            break
    if undefined_pt is not None:
        return MethodResult(claim, "falsification", "undefined", samples=len(pts), seconds=time.perf_counter() - t0,
                            undefined={"point": dict(zip(names, undefined_pt, strict=True))},
                            extra={"undefined_point": undefined_pt},
                            detail=f"IPOPT from {len(pts)} starts; the claim is undefined at {where_u} (the margin "
                                   "or premise outside its real domain, checked with Arb balls), written "
                                   f"canonically: {_point_text(undefined_pt, names)}{nan_note}")
    if found:
        _, k, point, how = min(found, key=lambda c: (c[0], c[1]))
        point, m = canonical_counterexample(claim, point, delta)
        return MethodResult(claim, "falsification", "fails", samples=len(pts), violations=len(found),
                            worst_margin=m, counterexample=dict(zip(names, point, strict=True)),
                            seconds=time.perf_counter() - t0,
                            extra={"counterexample_point": list(point)},
                            detail=how.format(k=k) + "; written canonically (short coordinates keeping at least "
                            f"{KEEP:.0%} of the violation, confirmed rigorously); noise floor δ = {delta:.2g}"
                            + nan_note)
    where = " (its exact value, rounded up to 4 digits)"
    if best_x is not None:
        exact = point_margin(claim, best_x)
        best = exact if math.isfinite(exact) else best
    floor = round_up(delta, 2)
    if not math.isfinite(best):
        where = ("; none of the points it evaluated satisfies the premise" if claim.premise is not None
                 else "; the margin is finite at none of the points it evaluated")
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
                               f"end points that satisfy the premise{where}{nan_note}")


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
    import casadi as ca

    from ..model import lowering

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
    key = (claim.margin, claim.premise, claim.variables, claim.domain, claim.strict, claim.tol,
           isinstance(claim.homogeneous, tuple) and claim.homogeneous)
    if key in _HOMOGENEITY:
        return _HOMOGENEITY[key]
    vs, dom = claim.variables, claim.domain
    if isinstance(claim.homogeneous, tuple):  # homogeneous in the named variables, the others fixed
        idx = claim.homogeneous_indices()
        vs, dom = tuple(claim.variables[i] for i in idx), tuple(claim.domain[i] for i in idx)
        if not (claim.margin.is_polynomial(*vs) and (claim.premise is None or claim.premise.is_polynomial(*vs))):
            h = Homogeneity(False, reason="homogeneity in some of the variables is proved for polynomials only")
            _HOMOGENEITY[key] = h
            return h
    p, why = homogeneous_degree(claim.margin, vs, dom)
    if p is None:
        h = Homogeneity(False, reason=f"the margin is not proved homogeneous ({why})")
    elif not claim.strict and claim.tol > 0 and p < 0:  # margin ≥ −tol does not survive scaling up
        h = Homogeneity(False, reason=f"a tolerance with a margin of negative degree {p}")
    elif claim.premise is None:
        h = Homogeneity(True, p, None)
    else:
        q, why = homogeneous_degree(claim.premise, vs, dom)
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
            and claim.homogeneous is True and all(lo < 0 < hi for lo, hi in claim.domain)
            and claim.margin.is_polynomial(*claim.variables)):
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


SEMIDEFINITE_MAX_VARIABLES = 12  # 2^n − 1 principal minors


def _semidefinite(claim: Inequality, hom: Homogeneity) -> tuple[str, list[float] | None, str] | None:
    """A non-strict claim margin(v) ≥ −tol whose margin is a quadratic form with rational coefficients and no premise:
    decided exactly. It holds if the Hessian is positive semidefinite, i.e. all its 2^n − 1 principal minors are ≥ 0
    (rational arithmetic); otherwise it fails where an eigenvector of the least eigenvalue, scaled to the largest
    power of 2 that keeps it in the box (0 inside the box), has a margin below −tol in rational arithmetic."""
    if not (not claim.strict and claim.premise is None and hom.proved and hom.margin_degree == 2
            and not isinstance(claim.homogeneous, tuple) and len(claim.variables) <= SEMIDEFINITE_MAX_VARIABLES
            and claim.margin.is_polynomial(*claim.variables)):
        return None
    vs = claim.variables
    poly = sp.Poly(claim.margin, *vs)
    if not all(c.is_Rational for c in poly.coeffs()):
        return None
    H = _hessian(poly, len(vs))
    n = len(vs)
    negative = next((S for k in range(1, n + 1) for S in itertools.combinations(range(n), k)
                     if H.extract(list(S), list(S)).det() < 0), None)
    text = f"the principal minors of the quadratic form's Hessian (all {2**n - 1}, rational arithmetic)"
    if negative is None:
        return "holds", None, text + " are ≥ 0: positive semidefinite"
    if not all(lo < 0 < hi for lo, hi in claim.domain):
        return None
    lo, hi = np.array(claim.domain).T
    w, vecs = np.linalg.eigh(np.array(H, dtype=float))
    d = vecs[:, int(np.argmin(w))]
    big = float(np.max(np.abs(d)))
    scale = 2.0 ** math.floor(math.log2(float(min(np.min(-lo), np.min(hi))) / big))
    point = [float(x) * scale for x in d]
    exact = poly(*[sp.Rational(x) for x in point])
    if exact < -sp.Rational(claim.tol):
        return "fails", point, text + f": the minor on {[str(vs[i]) for i in negative]} is < 0; counterexample from " \
            f"an eigenvector (its margin, in rational arithmetic: {float(exact):.4g})"
    return None


def _hessian(poly: sp.Poly, n: int) -> sp.Matrix:
    """The Hessian of a quadratic form from its coefficients."""
    H = sp.zeros(n, n)
    for mono, c in poly.terms():
        i, j = [i for i, k in enumerate(mono) for _ in range(k)]
        H[i, j] += c if i != j else 2 * c
        if i != j:
            H[j, i] += c
    return H


# ---------------------------------------------------------------- certificate (branch and bound)
def _faces(domain, indices: Sequence[int] | None = None) -> list[list[tuple[float, float]]]:
    """The faces of a box around 0 that a ray from 0 can leave through (a face at 0 is none); with `indices`, the
    rays in those coordinates only (the others keep their ranges)."""
    faces = []
    for i, (lo, hi) in enumerate(domain):
        if indices is not None and i not in indices:
            continue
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


SOS_AFTER_BOXES = 4000  # a polynomial claim the branch and bound leaves undecided after this many boxes gets an SOS try


def certificate(claim: Inequality, max_boxes: int = 200_000, min_width: float = 1e-9,
                exact: bool = True, points: Sequence[Sequence[float]] = (), sos: bool = True) -> MethodResult:
    """Sound verdict: `holds` is a proof on the box (without the origin for a claim flagged homogeneous) that the
    claim is defined and true there; `fails` comes with a counterexample checked rigorously (:func:`is_counterexample`);
    `undefined` names a point (checked rigorously, :func:`undefined_at`) or a sub-box (every point of it, by the
    enclosures' status) where the claim is undefined; anything else is `undecided` with what is left and why.
    `points` (the other methods' counterexamples and undefined points) are checked first: a confirmed one decides.
    Before the branch and bound: a reduction the claim carries (Gram, from the claim language), variables that drop
    out exactly, a sign proof by SymPy's assumptions, the exact decision of quadratic forms (the last three only where
    SymPy proves every domain condition on the box); `exact=False` skips the last two (pure interval method). A
    polynomial claim the branch and bound leaves undecided after :data:`SOS_AFTER_BOXES` boxes is then tried as a sum
    of squares (:mod:`.sos`: Clarabel's SDP, rounded and checked in exact rational arithmetic; technique
    ``SOS, exact check``) before the branch and bound goes on to `max_boxes`; `sos=False` skips it."""
    claim.check()
    t0 = time.perf_counter()
    names = [str(v) for v in claim.variables]
    pts = [list(map(float, p)) for p in points if p is not None and len(p) == len(names) and _inside(claim, p)]
    given = _given_undefined(claim, pts, names, t0)
    if given is not None:
        return given
    if pts and defined_on_box(claim):
        given = _given_counterexample(claim, pts, names, t0)
        if given is not None:
            return given
    elif pts:  # the claim may be undefined somewhere: the search for where comes before a given counterexample
        r = certificate(claim, max_boxes, min_width, exact)
        if r.verdict == "undecided":
            given = _given_counterexample(claim, pts, names, t0)
            if given is not None:
                given.detail += f" (after the branch and bound: {r.detail})"
                return given
        return r
    if claim.reduction is not None and claim.reduction.claim is not None and claim.reduction.of == fingerprint(claim):
        red = claim.reduction
        return _via_reduction(claim, red.claim, red.lift, red.text, "Gram reduction", max_boxes, min_width, exact)
    defined = defined_on_box(claim)
    eliminated = _eliminated(claim) if defined else None
    if eliminated is not None:
        return _via_reduction(claim, *eliminated, max_boxes, min_width, exact)
    proof = _sign_proof(claim) if exact and defined else None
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
        if isinstance(claim.homogeneous, tuple) and not claim.homogeneous_indices():
            faces = False
        elif not claim.homogeneous and all(lo <= 0 <= hi for lo, hi in claim.domain):
            # the origin is part of the claim (the faces do not cover it): decide it exactly first
            origin = [0.0] * len(names)
            kind = classify_point(claim, origin)
            if kind == UNDEFINED_AT:
                return MethodResult(claim, "certificate", "undefined", technique="exact at the origin",
                                    undefined={"point": dict.fromkeys(names, 0.0)}, seconds=time.perf_counter() - t0,
                                    detail=f"{notes[0]}; the claim is undefined at the origin (checked with Arb balls)")
            if kind == VIOLATES:
                return MethodResult(claim, "certificate", "fails", samples=0, violations=1,
                                    worst_margin=point_margin(claim, origin),
                                    counterexample=dict.fromkeys(names, 0.0), technique="exact at the origin",
                                    seconds=time.perf_counter() - t0,
                                    detail=f"{notes[0]}; the origin violates the claim (exact)")
            if kind is None:
                faces = False
                notes.append("the origin cannot be decided exactly, so the faces are not used")
            else:
                notes.append("the origin satisfies the claim (exact)")
    elif claim.homogeneous:
        notes.append(f"the homogeneous flag is not used: {hom.reason}")
    if exact and defined:
        decided, how = _sylvester(claim, hom), "Sylvester, exact"
        if decided is None:
            decided, how = _semidefinite(claim, hom), "principal minors, exact"
        if decided is not None:
            verdict, ce, text = decided
            res = MethodResult(claim, "certificate", verdict, samples=0, violations=int(ce is not None),
                               counterexample=None if ce is None else dict(zip(names, ce, strict=True)),
                               technique=how, seconds=time.perf_counter() - t0,
                               detail="; ".join(notes + [text]))
            if ce is not None:
                res.worst_margin = point_margin(claim, ce)
            return res
    if sos and exact and defined and _sos_eligible(claim):
        quick = certificate(claim, min(max_boxes, SOS_AFTER_BOXES), min_width, exact, sos=False)
        if quick.verdict != "undecided":
            return quick
        from . import sos as sos_mod

        hvars = [claim.variables[i] for i in claim.homogeneous_indices()]
        proof = sos_mod.certify(claim.margin, claim.variables, claim.domain, claim.premise, claim.strict, claim.tol,
                                hvars)
        if proof is not None:
            return MethodResult(claim, "certificate", "holds", samples=quick.samples, technique="SOS, exact check",
                                fractions={"certified": 1.0, "vacuous": 0.0, "refuted": 0.0, "undecided": 0.0},
                                seconds=time.perf_counter() - t0,
                                detail="; ".join(notes + [f"Arb branch and bound undecided after {quick.samples} "
                                                          f"boxes; {proof.text}"]),
                                extra={"sos_blocks": proof.blocks, "sos_unknowns": proof.unknowns})
        notes.append("no sum-of-squares certificate passed the exact check")
        if max_boxes <= SOS_AFTER_BOXES:
            quick.detail = "; ".join(notes + [quick.detail])
            return quick
    try:
        mf = compile_enclosure(claim.margin, claim.variables, claim.domain)
        pf = compile_enclosure(claim.premise, claim.variables, claim.domain) if claim.premise is not None else None
    except TypeError as exc:  # a function without an outward-rounded rule: the certificate declines
        return MethodResult(claim, "certificate", "undecided", technique="declined", seconds=time.perf_counter() - t0,
                            detail="; ".join(notes + [f"declined: {exc} (no sound enclosure)"]),
                            extra={"declined": str(exc)})
    poles = _poles(claim)
    sub = claim.homogeneous_indices() if isinstance(claim.homogeneous, tuple) else None
    roots = _faces(claim.domain, sub) if faces else [list(claim.domain)]
    total = sum(_measure(b) for b in roots)
    contract = None
    if claim.premise is not None and defined:  # the premise defined on the box: its ≤ 0 part is vacuous, cut off
        from .contraction import compile_contractor

        contract = compile_contractor(claim.premise, claim.variables)
    cuts = 0  # boxes the contraction shrank
    vol = {"certified": 0.0, "vacuous": 0.0, "refuted": 0.0, "undecided": 0.0}
    stack = deque((b, -math.inf) for b in roots)  # breadth first: the largest boxes come first
    boxes = 0
    ce = None
    undefined: dict | None = None  # where the claim is undefined: {"box": ...} or {"point": ...}, with `why`
    tiny = tiny_vol = indeterminate = maybe = 0
    worst: tuple[float, list] | None = None  # the undecided box with the lowest lower bound of the margin

    def note_worst(bound: float, box) -> None:
        nonlocal worst
        if worst is None or bound < worst[0]:
            worst = (bound, box)

    while stack and boxes < max_boxes:
        box, _ = stack.popleft()
        boxes += 1
        if contract is not None:
            cut = contract(box)
            if cut is None:  # no point of the box satisfies the premise
                vol["vacuous"] += _measure(box)
                continue
            cut = [tuple(b) for b in cut]
            if cut != [tuple(b) for b in box] and all((a < b) == (lo < hi) for (a, b), (lo, hi)
                                                      in zip(cut, box, strict=True)):
                vol["vacuous"] += _measure(box) - _measure(cut)  # (a box cut to a lower dimension stays whole)
                box = cut
                cuts += 1
        balls = [interval(lo, hi) for lo, hi in box]
        P, ps = pf(balls) if pf else (None, DEFINED)
        if ps == UNDEFINED:  # the premise is undefined at every point of the box
            undefined = {"box": box, "why": "the premise is undefined at every point of the box"}
            break
        if ps == DEFINED and P is not None and P <= 0:
            vol["vacuous"] += _measure(box)
            continue
        M, ms = mf(balls)
        premise_all = ps == DEFINED and (P is None or P > 0)
        if premise_all and ms == UNDEFINED:
            undefined = {"box": box, "why": "the premise holds and the margin is undefined at every point of the box"}
            break
        ok = (M > 0) if claim.strict else (M >= -claim.tol)
        bad = (M <= 0) if claim.strict else (M < -claim.tol)
        if ok and ms == DEFINED and ps == DEFINED:  # positive on the whole box, wherever the premise holds or not
            vol["certified"] += _measure(box)
            continue
        if premise_all and ms == DEFINED and bad:
            vol["refuted"] += _measure(box)
            if ce is None:
                ce = [(lo + hi) / 2 for lo, hi in box]
            break
        mid = [(lo + hi) / 2 for lo, hi in box]
        if ms != DEFINED or ps != DEFINED:
            maybe += 1
            if undefined_at(claim, mid):
                undefined = {"point": mid, "why": "the claim is undefined at a box midpoint (checked with Arb balls)"}
                break
            zero = _pole_in_box(poles, box, mid, premise_all)
            if zero is not None:
                undefined = zero
                break
        if ce is None and is_counterexample_fast(claim, mf, pf, mid) and is_counterexample(claim, mid):
            ce = mid
            break  # a verified counterexample decides the claim
        lower = float(M.lower()) if (ms == DEFINED and M.is_finite()) else -math.inf
        indeterminate += ms == DEFINED and not M.is_finite()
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
    where = f"on the {len(roots)} faces of the box away from 0" if faces else "on the box"
    technique = "Arb B&B, faces" if faces else "Arb B&B, box"
    if cuts:
        notes.append(f"{cuts} boxes shrunk by contraction with the premise (forward–backward interval propagation, "
                     "the part cut off, where the premise is ≤ 0, counted vacuous)")
    if undefined is not None:
        u = ({"point": dict(zip(names, map(float, undefined["point"]), strict=True))} if "point" in undefined
             else {"box": {n: [float(a), float(b)] for n, (a, b) in zip(names, undefined["box"], strict=True)}})
        shown = (_point_text(undefined["point"], names) if "point" in undefined
                 else _box_text(undefined["box"], names))
        return MethodResult(claim, "certificate", "undefined", samples=boxes, technique=technique, undefined=u,
                            seconds=time.perf_counter() - t0,
                            detail="; ".join(notes + [f"Arb branch and bound {where}: {boxes} boxes; stopped where "
                                                      f"the claim is undefined: {undefined['why']}: {shown}"]))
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
        if maybe:
            why.append(f"on {maybe} boxes the margin or premise may be undefined (a ball reaching outside the "
                       "domain of sqrt, log, a division, ...)")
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


def _sos_eligible(claim: Inequality) -> bool:
    """A polynomial margin and premise (Min/Max of polynomials) in at most :data:`.sos.MAX_VARIABLES` variables."""
    if len(claim.variables) > 8 or not claim.margin.is_polynomial(*claim.variables):
        return False
    if claim.premise is None:
        return True
    parts = [claim.premise]
    while parts:
        e = parts.pop()
        if isinstance(e, sp.Min | sp.Max):
            parts.extend(e.args)
        elif not e.is_polynomial(*claim.variables):
            return False
    return True


def _poles(claim: Inequality) -> list[tuple[str, str, Callable]]:
    """The denominators of the margin and premise (and cos of a tan's argument) that are continuous where defined (no
    atan2 in them), as (where, text, Arb enclosure): a sign change of one on a box is a zero of it there."""
    out = []
    for where, e in (("margin", claim.margin), ("premise", claim.premise)):
        for kind, arg in domain_conditions(e) if e is not None else []:
            if kind == "function":  # the continuous functions whose zeros are its poles (tan: cos of its argument)
                rec = function_table.BY_HEAD[arg.func]
                gs = rec.poles(*arg.args) if rec.poles is not None else []
            else:
                gs = [arg] if kind == "nonzero" else []
            for g in gs:
                if g.has(sp.atan2):
                    continue
                try:
                    out.append((where, sp.sstr(g)[:80], compile_enclosure(g, claim.variables, claim.domain)))
                except TypeError:
                    continue
    return out


def _pole_in_box(poles, box, mid, premise_all: bool, steps: int = 60) -> dict | None:
    """A sub-box of `box` where a denominator is 0 (so the claim is undefined there), proved by intermediate values:
    the denominator is defined (so continuous) on the box and its Arb balls at two of the box's points (its corners
    and midpoint) have opposite signs; the segment between them is then bisected (each sign decided with Arb) to a
    short one. A zero of the margin's denominators counts only where the premise holds on the whole box."""
    balls = [interval(lo, hi) for lo, hi in box]
    pts = [[lo for lo, _ in box], [hi for _, hi in box], mid]
    for where, text, g in poles:
        if where == "margin" and not premise_all:
            continue
        if g(balls)[1] != DEFINED:
            continue

        def sign(p, g=g):
            b, st = g([flint.arb(float(x)) for x in p])
            return 0 if st != DEFINED else 1 if b > 0 else -1 if b < 0 else 0

        signs = [sign(p) for p in pts]
        pair = next(((a, b) for a, b in itertools.combinations(range(3), 2) if signs[a] * signs[b] < 0), None)
        if pair is None:
            continue
        a, b = pts[pair[0]], pts[pair[1]]
        sa = signs[pair[0]]
        for _ in range(steps):
            m = [(u + v) / 2 for u, v in zip(a, b, strict=True)]
            if m == a or m == b:
                break
            sm = sign(m)
            if sm == 0:
                break
            if sm == sa:
                a = m
            else:
                b = m
        sub = [(min(u, v), max(u, v)) for u, v in zip(a, b, strict=True)]
        return {"box": sub, "why": f"the {where}'s denominator {text} changes sign between two points of this box "
                                   "(Arb balls), so it is 0 somewhere in it (intermediate values)"}
    return None


def _given_undefined(claim: Inequality, pts, names, t0) -> MethodResult | None:
    """`undefined` at the first of the other methods' points where the claim is undefined (checked rigorously)."""
    for p in pts:
        if undefined_at(claim, p):
            return MethodResult(claim, "certificate", "undefined", technique="a given point, checked with Arb",
                                undefined={"point": dict(zip(names, p, strict=True))},
                                seconds=time.perf_counter() - t0,
                                detail=f"the claim is undefined at {_point_text(p, names)} (a point of the other "
                                       "methods, checked rigorously with Arb balls)")
    return None


def _given_counterexample(claim: Inequality, pts, names, t0) -> MethodResult | None:
    """`fails` at the most violating of the other methods' points that is a counterexample (checked rigorously)."""
    confirmed = [(point_margin(claim, p), k, p) for k, p in enumerate(pts) if is_counterexample(claim, p)]
    if not confirmed:
        return None
    m, _, p = min(confirmed, key=lambda c: (c[0], c[1]))
    return MethodResult(claim, "certificate", "fails", violations=1, worst_margin=m,
                        counterexample=dict(zip(names, p, strict=True)),
                        technique="a given counterexample, checked with Arb", seconds=time.perf_counter() - t0,
                        detail="a counterexample of the other methods, checked rigorously with Arb balls (the "
                               "premise's ball above 0, the margin's on the violating side of the bound)")


def domain_conditions(expr: sp.Expr) -> list[tuple[str, sp.Expr]]:
    """The real-domain conditions of `expr`: (nonnegative | positive | nonzero, argument) for each sqrt, fractional
    or negative power in it, and ("function", call) for each call of a function whose record
    (:mod:`~nnstab_sym.model.function_table`) has a domain of its own (log, tan, atan2, ...)."""
    out: list[tuple[str, sp.Expr]] = []
    for e in sp.preorder_traversal(expr):
        if isinstance(e, sp.Pow) and not (e.exp.is_Integer and e.exp >= 0):
            if e.exp.is_Integer:
                out.append(("nonzero", e.base))
            elif e.exp.is_Rational and e.exp > 0:
                out.append(("nonnegative", e.base))
            else:
                out.append(("positive", e.base))
        elif (rec := function_table.BY_HEAD.get(e.func)) is not None and rec.proves_defined is not None:
            out.append(("function", e))
    return out


_DEFINED: dict[tuple, bool] = {}


def defined_on_box(claim: Inequality) -> bool:
    """SymPy's assumptions prove every domain condition of the margin and premise on the claim's box (variables
    carrying the signs of their ranges): the claim is then defined at every point of it. Cached."""
    key = (claim.margin, claim.premise, claim.variables, claim.domain)
    if key not in _DEFINED:
        from .intervals import _assumed, _proved

        sub = {v: _assumed(v, b) for v, b in zip(claim.variables, claim.domain, strict=True)}
        conds = domain_conditions(claim.margin) + (domain_conditions(claim.premise) if claim.premise is not None
                                                   else [])
        ok = True
        for kind, arg in conds:
            if kind == "function":  # its record's proof, on the arguments with the box's signs
                rec = function_table.BY_HEAD[arg.func]
                ok = rec.proves_defined(*(a.xreplace(sub) for a in arg.args))
            else:
                ok = _proved(arg.xreplace(sub), kind)
            if not ok:
                break
        if len(_DEFINED) > 512:
            _DEFINED.clear()
        _DEFINED[key] = ok
    return _DEFINED[key]


_SIMPLIFIED: dict[sp.Expr, sp.Expr] = {}
SIGN_PROOF_OPS = 200  # count_ops above which the sign proof is not tried
SIGN_PROOF_FORMS = 16


def _sign_proof(claim: Inequality) -> str | None:
    """The margin's sign on the whole box from SymPy's assumptions: each variable x in [lo, hi] is written
    lo + s or hi − s with s ≥ 0 (an identity on the box); if the margin is then provably positive (≥ 0 for a
    non-strict claim) the claim holds everywhere, premise or not. Exact where SymPy's sign rules decide, a
    refusal (None) otherwise; tried on small margins with few forms only. Symbolic work on the claim's text alone
    (a tenth of a second of SymPy's assumptions even when it refuses): kept in the derivation cache, keyed by the
    margin, variables, box and strictness (:func:`nnstab_sym.cache.memo`)."""
    return memo("sign-proof", (claim.margin, claim.variables, claim.domain, claim.strict),
                lambda: _sign_proof_now(claim))


def _sign_proof_now(claim: Inequality) -> str | None:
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


ELIMINATION_MAX_NODES = 250  # expression-tree nodes above which no exact elimination of variables is tried


def _small(expr: sp.Expr, limit: int) -> bool:
    """The expression tree has at most `limit` nodes (counted with an early stop)."""
    for n, _ in enumerate(sp.preorder_traversal(expr)):
        if n >= limit:
            return False
    return True


def _eliminated(claim: Inequality) -> tuple[Inequality, Callable, str, str] | None:
    """Variables that drop out of the margin and premise once simplified exactly (``expand``; through the Sinc
    family's quotients with `simplify_sinc`): the claim on the others, with the lift that puts back a non-zero
    value for each dropped one (the reduced claim keeps its origin, so nothing is lost by dropping them)."""
    if len(claim.variables) > 16 or not _small(claim.margin, ELIMINATION_MAX_NODES):
        return None  # expanding a large expression (a fitted net's error: tens of seconds) is not worth the try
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
    if r.verdict == "undefined":
        u = r.undefined or {}
        at = ([u["point"][str(v)] for v in reduced.variables] if "point" in u
              else [sum(u["box"][str(v)]) / 2 for v in reduced.variables] if "box" in u else None)
        point = None if at is None else lift(at)
        if point is not None and undefined_at(claim, point):
            res.undefined = {"point": dict(zip(names, map(float, point), strict=True))}
            res.detail += f"; lifted to {_point_text(point, names)}, where the claim is undefined (checked with Arb)"
        else:
            res.verdict = "undecided"
            res.detail += "; the reduced claim is undefined at a point not realised as a point of the claim where " \
                          "it is undefined, so the reduction decides nothing"
    res.seconds = time.perf_counter() - t0
    return res


def is_counterexample_fast(claim, mf, pf, point) -> bool:
    """A one-sided screen before :func:`is_counterexample`: True only when the Arb enclosures (ball, status) of the
    compiled margin mf and premise pf at the point prove a violation (the origin is not excluded here)."""
    balls = [interval(x, x) for x in point]
    P, ps = pf(balls) if pf else (None, DEFINED)
    if ps != DEFINED or (P is not None and not P > 0):
        return False
    M, ms = mf(balls)
    return ms == DEFINED and (bool(M <= 0) if claim.strict else bool(M < -claim.tol))


# ---------------------------------------------------------------- one claim, all its methods
def verify(claim: Inequality, samples: int, seed: int, starts: int = 8, max_boxes: int = 200_000,
           methods: Sequence[str] | None = None) -> list[MethodResult]:
    """The claim's methods (or `methods`), in order: sampling of `samples` points, falsification from the sampling's
    worst point and the `starts` worst of a separate seeded sample (points where the floats are not finite first),
    the certificate within `max_boxes` boxes, given the other two's counterexamples and undefined points to check
    first."""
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
        found = [r.extra.get(k) for r in out + ([sampled] if sampled is not None else [])
                 for k in ("undefined_point", "counterexample_point")]
        out.append(certificate(claim, max_boxes=max_boxes, points=[p for p in found if p is not None]))
    return out


def _worst_starts(claim: Inequality, k: int, seed: int, n: int = 20_000) -> list[np.ndarray]:
    f = numpy_functions(claim)
    X = sample_box(np.random.default_rng(seed + 1), claim.domain, n)
    with np.errstate(all="ignore"):
        mg, pr = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in f(*X.T))
    score = np.where(_float_odd(claim, X, mg, pr), -np.inf, np.where(pr > 0, mg, np.inf))
    return [X[i] for i in np.argsort(score, kind="stable")[:k]]


@lru_cache(maxsize=4096)
def exact_number(v: float) -> sp.Expr:
    """The SymPy number a float stands for in a claim (``nsimplify``: 0.1 is 1/10), cached."""
    return sp.nsimplify(v)
