"""Checkers: each takes a Claim and returns a Result with a verdict and its method.

Order of evidence: a symbolic decision where SymPy reaches one (method ``symbolic``);
otherwise seeded sampling that reports the largest residual (method ``sampled``); a
nonzero residual at a sample is a counterexample (a printed form then ``printed-differs``,
a derivation step ``fails``).  Nothing is ``holds`` without one of these.

A printed form that differs is then read again, in this order (:mod:`.marks`): under each
convention the paper states (then it ``holds``, the convention cited); with each undefined
symbol read as its defined glyph twin (the transcription's reading: ``holds``, cited); with
at most three marks of its own symbols changed (``notation``); with a term moved out of a sum
it does not index, or an operand padded with the zero the dimensions force (``minor``).  If no
reading holds, the difference is ``mathematics`` and the smallest correction found is reported.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..model.functions import NUMPY_FUNCS, explicit
from . import marks as mk
from .claims import Claim, Kind, Result, Verdict, latex
from .proof_gaps import CHECKS as PROOF_CHECKS

TOL = 1e-9
N_SAMPLES = 64


def opaque(obj):
    """Replace each distinct application of an unknown function F(q̇) by its own plain symbol
    (its value is arbitrary, so an identity must hold for every value)."""
    apps = sorted(obj.atoms(AppliedUndef), key=sp.srepr)
    if not apps:
        return obj
    return obj.xreplace({a: sp.Symbol(f"_{a.func}_{i}", real=True) for i, a in enumerate(apps)})


def free_symbols(obj) -> list[sp.Symbol]:
    """The free symbols of an expression or matrix, unknown functions replaced by symbols (sorted by name)."""
    return sorted(opaque(obj).free_symbols, key=str)


def sample_points(symbols: Sequence[sp.Symbol], claim: Claim, n: int, seed: int = 0) -> dict:
    """Seeded samples: the claim's box where given, (0.1, 3) for positive symbols, (−2, 2) else."""
    rng = np.random.default_rng(seed)
    pts = {}
    for s in symbols:
        lo, hi = claim.domain.get(str(s), (0.1, 3.0) if s.is_positive else (-2.0, 2.0))
        pts[s] = rng.uniform(lo, hi, n)
    return pts


def evaluate(expr, symbols: Sequence[sp.Symbol], pts: dict) -> np.ndarray:
    """Vectorised evaluation of a scalar or matrix expression; returns shape (n, rows, cols)."""
    m = sp.Matrix(expr) if isinstance(expr, sp.MatrixBase) else sp.Matrix([[expr]])
    m = opaque(m)
    f = sp.lambdify(list(symbols), m, modules=[NUMPY_FUNCS, "numpy"])
    n = len(next(iter(pts.values()))) if pts else 1
    args = [pts[s] for s in symbols]
    out = np.empty((n, m.rows, m.cols))
    with np.errstate(all="ignore"):
        for i in range(n):  # small claim sets only; the verification engine is vectorised
            out[i] = np.asarray(f(*[a[i] for a in args]), dtype=float).reshape(m.rows, m.cols)
    return out


def _factor_powers(e):
    """(λ⁴a + λ⁴b)^p → λ^{4p}(a + b)^p: factor power bases, then split off the factors SymPy
    knows to be positive (expand_power_base without force, so it stays sound)."""
    factored = e.replace(lambda a: a.is_Pow and a.base.is_Add, lambda a: sp.Pow(sp.factor(a.base), a.exp))
    return sp.expand_power_base(factored)


def symbolic_zero(m) -> bool:
    """True when SymPy proves every entry of m zero (Sinc family written out)."""
    m = sp.Matrix(m) if isinstance(m, sp.MatrixBase) else sp.Matrix([[m]])
    m = explicit(m)
    for e in m:
        e = sp.simplify(e)
        if e == 0 or sp.simplify(sp.expand_trig(e)) == 0:
            continue
        if e.has(sp.Pow) and sp.simplify(_factor_powers(e)) == 0:
            continue
        return False
    return True


def residual_decision(diff, claim: Claim, n: int = N_SAMPLES):
    """(is_zero, method, max_abs_residual, worst point as {name: value})."""
    if symbolic_zero(diff):
        return True, "symbolic", 0.0, None
    syms = free_symbols(diff)
    pts = sample_points(syms, claim, n)
    vals = np.abs(evaluate(diff, syms, pts)).reshape(n, -1).max(axis=1)
    finite = np.isfinite(vals)
    if not finite.any():
        return None, "sampled", None, None
    i = int(np.nanargmax(np.where(finite, vals, -1)))
    worst = {str(s): float(pts[s][i]) for s in syms}
    if vals[i] <= TOL:
        return True, "sampled", float(vals[i]), None
    return False, "counterexample", float(vals[i]), worst


# ---------------------------------------------------------------- corrections
def _single_changes(expr, derived_syms: set) -> list[tuple[str, object]]:
    """Smallest edits of a printed form: overall sign, one symbol negated, one term's sign,
    one unknown symbol replaced by a symbol of the derivation."""
    m = sp.Matrix(expr) if isinstance(expr, sp.MatrixBase) else sp.Matrix([[expr]])
    out: list[tuple[str, object]] = [("negate the whole expression", -m)]
    syms = free_symbols(m)
    for s in syms:
        out.append((f"replace {s} by −{s}", m.subs(s, -s)))
    for i, j in itertools.product(range(m.rows), range(m.cols)):
        entry = m[i, j]
        if isinstance(entry, sp.Add):
            for term in entry.args:
                mm = m.copy()
                mm[i, j] = entry - 2 * term
                where = f"entry ({i + 1},{j + 1})" if m.shape != (1, 1) else "the expression"
                out.append((f"flip the sign of the term {sp.sstr(term)} in {where}", mm))
    unknown = [s for s in syms if s not in derived_syms]
    for s, t in itertools.product(unknown, sorted(derived_syms - set(syms), key=str)):
        out.append((f"read {s} as {t}", m.subs(s, t)))
    return out


def find_correction(claim: Claim, printed, derived) -> str | None:
    """The first candidate correction of a printed form (the claim's own, then single changes of the printed
    expression) that equals the derived one, or None."""
    d = sp.Matrix(derived) if isinstance(derived, sp.MatrixBase) else sp.Matrix([[derived]])
    candidates = [(c.text, c.expr) for c in claim.corrections]
    candidates += _single_changes(printed, set(free_symbols(d)))
    for text, cand in candidates:
        c = sp.Matrix(cand) if isinstance(cand, sp.MatrixBase) else sp.Matrix([[cand]])
        if c.shape != d.shape:
            continue
        ok, *_ = residual_decision(c - d, claim, n=16)
        if ok:
            return text
    return None


# ---------------------------------------------------------------- printed forms and their readings
def as_matrix(obj) -> sp.Matrix:
    """obj as a SymPy Matrix (a scalar becomes 1×1)."""
    return sp.Matrix(obj) if isinstance(obj, sp.MatrixBase) else sp.Matrix([[obj]])


def mat_eval(expr, env):
    """The value of a matrix expression over typeset symbols, each given its matrix in env
    (KeyError for a symbol without one, ShapeError when the operands do not conform)."""
    if isinstance(expr, sp.MatrixSymbol):
        return sp.Matrix(env[expr])
    if isinstance(expr, sp.MatAdd):
        parts = [mat_eval(a, env) for a in expr.args]
        out = parts[0]
        for p in parts[1:]:
            out = out + p
        return out
    if isinstance(expr, sp.MatMul):
        out = None
        scalar = sp.S.One
        for a in expr.args:
            if isinstance(a, sp.MatrixExpr):
                v = mat_eval(a, env)
                out = v if out is None else out * v
            else:
                scalar *= a.xreplace({k: v for k, v in env.items() if not isinstance(k, sp.MatrixSymbol)})
        return scalar * out
    if isinstance(expr, sp.Transpose):
        return mat_eval(expr.arg, env).T
    if isinstance(expr, sp.MatrixBase):
        return sp.Matrix(expr)
    raise TypeError(f"cannot evaluate {type(expr).__name__}")


def realize(expr, meaning):
    """A printed expression's value: sums done, typeset (and indexed) symbols given their meaning."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda a: realize(a, meaning))
    if isinstance(expr, sp.MatrixExpr):
        return mat_eval(expr, meaning)
    e = expr.doit() if expr.has(sp.Sum) else expr
    if not meaning:
        return e
    indexed = {k: sp.Matrix(v) for k, v in meaning.items() if isinstance(k, sp.IndexedBase)}
    if indexed:
        def known(a):
            return isinstance(a, sp.Indexed) and a.base in indexed and all(i.is_Integer for i in a.indices)

        def entry(a):
            at = tuple(int(i) - 1 for i in a.indices)
            return indexed[a.base][at if len(at) > 1 else at[0]]

        e = e.replace(known, entry)
    return e.xreplace({k: v for k, v in meaning.items() if isinstance(k, sp.Symbol)})


def _quick_nonzero(diff, claim: Claim) -> bool:
    """A cheap reject before the symbolic decision: nonzero at one of 4 seeded samples."""
    syms = free_symbols(diff)
    try:
        vals = np.abs(evaluate(diff, syms, sample_points(syms, claim, 4, seed=1))).reshape(4, -1)
    except (TypeError, ValueError, NameError, ZeroDivisionError):
        return False
    return bool(np.any(np.isfinite(vals) & (vals > 1e3 * TOL)))


def _judge(claim: Claim, printed, decide, defined, candidates, method_if_undefined: str) -> dict:
    """The verdict on a printed form and, if it differs, what kind of difference (see module doc).

    decide(expr, quick) -> (ok, method, residual, worst); candidates: the corrections to try last."""
    und = mk.undefined_symbols(printed)
    out: dict = {"undefined": [sp.latex(u) for u in und] or None}
    if und:
        ok, method, res, worst = False, method_if_undefined, None, None
    else:
        ok, method, res, worst = decide(printed, False)
        if ok:
            return {**out, "verdict": Verdict.HOLDS, "method": method, "residual": res}
        if ok is None:
            return {**out, "verdict": Verdict.UNDECIDED, "method": method, "residual": None}

    def first(readings):
        for r in readings:
            ok_, m_, res_, _ = decide(r.expr, True)
            if ok_:
                return r, m_, res_
        return None

    if hit := first(mk.glyph_readings(printed, defined)):
        return {**out, "verdict": Verdict.HOLDS, "method": hit[1], "residual": hit[2],
                "holds_under": "the transcription's reading: " + hit[0].text}
    differs = {**out, "verdict": Verdict.PRINTED_DIFFERS, "method": method, "residual": res,
               "counterexample": worst}
    if marks := _fewest(mk.mark_readings(printed, defined), decide):
        return {**differs, "kind": Kind.NOTATION, "correction": " — or: ".join(marks)}
    if hit := first(mk.index_placements(printed)):
        return {**differs, "kind": Kind.MINOR, "correction": hit[0].text}
    hit = first(candidates)
    return {**differs, "kind": Kind.MATHEMATICS, "correction": hit[0].text if hit else None}


def _fewest(readings, decide, most: int = 3) -> list[str]:
    """The texts of the distinct readings that hold with the fewest changed marks (at most `most`)."""
    found: dict[str, str] = {}
    size = None
    for r in readings:
        if size is not None and r.size > size:
            break
        key = mk.canonical(r.expr)
        if key in found or not decide(r.expr, True)[0]:
            continue
        found[key], size = r.text, r.size
    return list(found.values())[:most]


def _undefined_detail(undefined) -> str:
    return ("printed with " + ", ".join(f"${u}$" for u in undefined)
            + ", defined nowhere in the text: no value as printed") if undefined else ""


def _printed_identity(claim: Claim, printed, derived, meaning, transform=None, derived_tex=None) -> Result:
    """A printed form against the derived one (transform: applied to both before comparing)."""
    tf = transform or (lambda m: m)
    R = tf(as_matrix(derived))
    defined = mk.glyph_index(set(meaning) | mk.symbols_in(as_matrix(derived)))

    def value(expr):
        return tf(as_matrix(realize(expr, meaning)))

    def decide(expr, quick):
        if mk.undefined_symbols(expr):
            return False, "symbolic", None, None
        try:
            L = value(expr)
        except (KeyError, sp.ShapeError, TypeError, ValueError):
            return False, "symbolic", None, None
        if L.shape != R.shape:
            return False, "symbolic", None, None
        if quick and _quick_nonzero(L - R, claim):
            return False, "sampled", None, None
        return residual_decision(L - R, claim, n=16 if quick else N_SAMPLES)

    def candidates():
        for c in claim.corrections:
            yield mk.Reading(c.text, c.expr)
        try:
            L = as_matrix(realize(printed, meaning))
        except (KeyError, sp.ShapeError, TypeError, ValueError):
            return
        for text, cand in _single_changes(L, set(free_symbols(as_matrix(derived)))):
            yield mk.Reading(text, cand)

    p_tex, d_tex = latex(printed), derived_tex or latex(derived)  # before judging (SymPy's printing order)
    j = _judge(claim, printed, decide, defined, candidates(), "symbolic")
    detail = _undefined_detail(j["undefined"])
    if j["verdict"] == Verdict.PRINTED_DIFFERS and not j["undefined"]:
        L = value(printed)
        if L.shape != R.shape:
            detail = f"shapes do not conform: {L.shape} vs {R.shape}"
        else:
            detail = f"residual (printed − derived) = ${latex(sp.simplify(explicit(L - R)))}$"
    elif j.get("holds_under"):
        detail = (detail + "; " if detail else "") + "holds as read"
    return Result(claim, j["verdict"], j["method"], j["residual"], p_tex, d_tex, detail=detail,
                  correction=j.get("correction"), counterexample=j.get("counterexample"), kind=j.get("kind"),
                  holds_under=j.get("holds_under"), undefined=j["undefined"])


# ---------------------------------------------------------------- checkers
def _mismatch(claim: Claim) -> Verdict:
    return Verdict.PRINTED_DIFFERS if claim.printed else Verdict.FAILS


def check_identity(claim: Claim) -> Result:
    """lhs == rhs (for printed claims lhs is the printed form, rhs the derived one)."""
    lhs, rhs = claim.data["lhs"], claim.data["rhs"]
    if claim.printed:
        return _printed_identity(claim, lhs, rhs, claim.data.get("meaning", {}))
    printed = latex(lhs) if claim.printed else None
    derived = latex(rhs)
    L = sp.Matrix(lhs) if isinstance(lhs, sp.MatrixBase) else sp.Matrix([[lhs]])
    R = sp.Matrix(rhs) if isinstance(rhs, sp.MatrixBase) else sp.Matrix([[rhs]])
    if L.shape != R.shape:
        return Result(claim, _mismatch(claim), "symbolic", None, printed, derived,
                      detail=f"shapes do not conform: {L.shape} vs {R.shape}")
    ok, method, res, worst = residual_decision(L - R, claim)
    if ok is None:
        return Result(claim, Verdict.UNDECIDED, method, None, printed, derived,
                      detail="no finite sample of the residual")
    if ok:
        return Result(claim, Verdict.HOLDS, method, res, printed, derived)
    residual_tex = latex(sp.simplify(explicit(L - R)))
    correction = find_correction(claim, lhs, rhs) if claim.printed else None
    return Result(claim, _mismatch(claim), method, res, printed, derived,
                  detail=f"residual (printed − derived) = ${residual_tex}$" if claim.printed
                  else f"residual = ${residual_tex}$",
                  correction=correction, counterexample=worst)


def check_zero(claim: Claim) -> Result:
    """Checker: the claim's expression ``expr`` is identically zero."""
    expr = claim.data["expr"]
    zero = sp.zeros(*expr.shape) if isinstance(expr, sp.MatrixBase) else sp.S.Zero
    sub = Claim(**{**claim.__dict__, "data": {"lhs": expr, "rhs": zero}})
    r = check_identity(sub)
    r.claim, r.derived = claim, latex(sp.simplify(explicit(expr)) if r.verdict == Verdict.HOLDS else expr)
    return r


def check_skew(claim: Claim) -> Result:
    """Checker: the claim's matrix ``M`` is skew-symmetric (M + Mᵀ = 0)."""
    N = claim.data["matrix"]
    if claim.printed:
        derived = claim.data["derived"]
        r = _printed_identity(claim, N, sp.zeros(*derived.shape), claim.data.get("meaning", {}),
                              transform=lambda m: m + m.T, derived_tex=latex(derived))
        return r
    sub = Claim(**{**claim.__dict__, "data": {"lhs": N + N.T, "rhs": sp.zeros(*N.shape)},
                   "corrections": tuple(type(c)(c.text, c.expr + c.expr.T) for c in claim.corrections)})
    r = check_identity(sub)
    r.claim, r.derived = claim, latex(N)
    if claim.printed:
        r.printed, r.derived = latex(N), latex(claim.data.get("derived", N))
    return r


def check_symmetric(claim: Claim) -> Result:
    """Checker: the claim's matrix ``M`` is symmetric."""
    N = claim.data["matrix"]
    sub = Claim(**{**claim.__dict__, "data": {"lhs": N - N.T, "rhs": sp.zeros(*N.shape)}})
    r = check_identity(sub)
    r.claim, r.derived = claim, latex(N)
    return r


def _rewrite_trig(e):
    for f, g in ((sp.tan, lambda a: sp.sin(a) / sp.cos(a)), (sp.cot, lambda a: sp.cos(a) / sp.sin(a)),
                 (sp.sec, lambda a: 1 / sp.cos(a)), (sp.csc, lambda a: 1 / sp.sin(a))):
        e = e.replace(f, g)
    return e


def _interval(a: sp.Symbol, ranges: Mapping | None) -> sp.Interval:
    """Where a coordinate is searched: its declared range [lo, hi] (exact decimals), else an angle's [−π, π)."""
    if ranges and a in ranges:
        lo, hi = ranges[a]
        return sp.Interval(sp.Rational(repr(float(lo))), sp.Rational(repr(float(hi))))
    return sp.Interval.Ropen(-sp.pi, sp.pi)


def where_zero(expr, angles: Sequence[sp.Symbol], ranges: Mapping | None = None) -> list[str]:
    """Angles in [−π, π) (an angle or other coordinate with a declared range: in its range, `ranges`: symbol ->
    (lo, hi)) at which expr provably vanishes (solveset per coordinate).

    An equation SymPy cannot solve (a ConditionSet) proves nothing and is not reported;
    the callers then fall back to sampling and say so."""
    out = []
    for a in [*angles, *(s for s in (ranges or {}) if s not in set(angles))]:
        if not expr.has(a):
            continue
        sol = sp.solveset(sp.simplify(expr), a, _interval(a, ranges))
        if sol is sp.S.EmptySet or sol.has(sp.ConditionSet) or isinstance(sol, sp.ConditionSet):
            continue
        if ranges and a in ranges and sol.free_symbols - {a}:  # {-sin(phi)} ∩ [2, 3]: not shown to be in the box
            continue
        out.append(f"{a} ∈ {sp.sstr(sol)}")
    return out


def _sampled_min(expr, claim: Claim) -> tuple[float, dict]:
    syms = free_symbols(expr)
    pts = sample_points(syms, claim, 4 * N_SAMPLES)
    vals = evaluate(expr, syms, pts).reshape(-1)
    i = int(np.nanargmin(vals))
    return float(vals[i]), {str(s): float(pts[s][i]) for s in syms}


def singular_points(M: sp.Matrix, angles: Sequence[sp.Symbol], ranges: Mapping | None = None) -> list[str]:
    """Where entries of M have poles (vanishing denominators) on the angles (and the coordinates with a declared
    range, in it)."""
    where = []
    for e in M:
        den = sp.fraction(sp.together(_rewrite_trig(e)))[1]
        if den.free_symbols & (set(angles) | set(ranges or {})):
            where += where_zero(den, angles, ranges)
    return sorted(set(where))


def _nonzero_on(e, angles: set, ranges: Mapping, state: set) -> bool:
    """True when `e` provably has no zero on the box: each factor that depends on the state (`state`) depends on
    one coordinate only, an angle or one with a declared range, and has no zero in its interval (solveset gives
    the empty set). Anything else is not decided (False)."""
    _, factors = sp.factor_list(sp.together(e))
    for f, _ in factors:
        syms = f.free_symbols & state
        if not syms:
            continue
        if len(syms) != 1:
            return False
        (a,) = syms
        if a not in angles and a not in ranges:
            return False
        try:
            sol = sp.solveset(f, a, _interval(a, ranges))
        except (NotImplementedError, ValueError, TypeError):
            return False
        if sol is not sp.S.EmptySet:
            return False
    return True


def check_spd(claim: Claim) -> Result:
    """Symmetric positive definite: Sylvester's leading minors, decided under the symbols'
    assumptions; poles and zeros of the determinant are reported with where."""
    M, angles = claim.data["matrix"], claim.data.get("angles", ())
    ranges = claim.data.get("ranges", {})
    if not symbolic_zero(M - M.T):
        return Result(claim, Verdict.FAILS, "symbolic", None, None, latex(M), detail="not symmetric")
    poles = singular_points(M, angles, ranges)
    if poles:
        return Result(claim, Verdict.FAILS, "symbolic", None, None, latex(M),
                      detail="undefined (pole) at " + "; ".join(poles))
    minors = [sp.factor(sp.simplify(M[:k, :k].det())) for k in range(1, M.rows + 1)]
    decided = [mi.is_positive for mi in minors]
    if all(decided):
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, latex(M),
                      detail="leading minors " + ", ".join(f"${sp.latex(mi)}$" for mi in minors) + " > 0")
    zeros = where_zero(minors[-1], angles, ranges)
    if zeros:
        return Result(claim, Verdict.FAILS, "symbolic", 0.0, None, latex(M),
                      detail="singular at " + "; ".join(zeros))
    syms = free_symbols(M)
    pts = sample_points(syms, claim, N_SAMPLES)
    eig = np.array([np.linalg.eigvalsh(v).min() for v in evaluate(M, syms, pts)])
    i = int(np.argmin(eig))
    if eig[i] > 0:
        return Result(claim, Verdict.HOLDS, "sampled", float(eig[i]), None, latex(M),
                      detail=f"smallest eigenvalue over {len(eig)} samples: {eig[i]:.4g}")
    return Result(claim, Verdict.FAILS, "counterexample", float(eig[i]), None, latex(M),
                  counterexample={str(s): float(pts[s][i]) for s in syms},
                  detail=f"eigenvalue {eig[i]:.4g} ≤ 0")


def check_invertible(claim: Claim) -> Result:
    """Checker: the claim's square matrix ``M`` is invertible (its determinant is not identically zero, and sampled
    away from zero where it must be)."""
    Bm, angles = claim.data["matrix"], claim.data.get("angles", ())
    ranges = claim.data.get("ranges", {})
    if Bm.rows != Bm.cols:
        return Result(claim, Verdict.FAILS, "symbolic", None, None, latex(Bm),
                      detail=f"not square: {Bm.shape}")
    det = sp.factor(sp.simplify(Bm.det()))
    if det.is_zero is False:
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, latex(Bm), detail=f"det = ${sp.latex(det)}$ ≠ 0")
    if det == 0:
        return Result(claim, Verdict.FAILS, "symbolic", 0.0, None, latex(Bm), detail="det = 0 identically")
    zeros = where_zero(det, angles, ranges)
    if zeros:
        return Result(claim, Verdict.FAILS, "symbolic", 0.0, None, latex(Bm),
                      detail=f"det = ${sp.latex(det)}$ vanishes at " + "; ".join(zeros))
    return Result(claim, Verdict.UNDECIDED, "symbolic", None, None, latex(Bm),
                  detail=f"det = ${sp.latex(det)}$: sign not decided")


def check_basis(claim: Claim) -> Result:
    """S(q) smooth (no poles) and of full column rank for every q."""
    S, angles = claim.data["matrix"], claim.data.get("angles", ())
    ranges = claim.data.get("ranges", {})
    poles = singular_points(S, angles, ranges)
    if poles:
        return Result(claim, Verdict.FAILS, "symbolic", None, None, latex(S),
                      detail="S(q) undefined (pole) at " + "; ".join(poles) + "; M̄ = SᵀMS is undefined there")
    gram = sp.factor(sp.simplify((S.T * S).det()))
    zeros = where_zero(gram, angles, ranges)
    if zeros:
        return Result(claim, Verdict.FAILS, "symbolic", 0.0, None, latex(S),
                      detail="rank lost (det SᵀS = 0) at " + "; ".join(zeros) + "; M̄ = SᵀMS is singular there")
    if gram.is_positive:
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, latex(S), detail=f"det SᵀS = ${sp.latex(gram)}$")
    low, where = _sampled_min(gram, claim)
    if low > 0:
        return Result(claim, Verdict.HOLDS, "sampled", low, None, latex(S),
                      detail=f"det SᵀS = ${sp.latex(gram)}$: not decided symbolically; smallest value over "
                             f"{4 * N_SAMPLES} seeded samples {low:.4g} > 0")
    return Result(claim, Verdict.FAILS, "counterexample", low, None, latex(S),
                  detail=f"det SᵀS = ${sp.latex(gram)}$ = {low:.4g} ≤ 0", counterexample=where)


def check_bounded(claim: Claim) -> Result:
    """Entries continuous, depending on coordinates only through sin/cos of angles, and on
    `velocities` at most polynomially: then bounded on {q arbitrary, ‖ν‖ ≤ ν_max}."""
    M = claim.data["matrix"]
    angles = set(claim.data.get("angles", ()))
    coords = set(claim.data.get("coordinates", ()))
    vel = set(claim.data.get("velocities", ()))
    ranges = claim.data.get("ranges", {})
    ranged = set(ranges)
    poles = singular_points(M, tuple(angles), ranges)
    if poles:
        return Result(claim, Verdict.FAILS, "symbolic", None, None, latex(M),
                      detail="has poles at " + "; ".join(poles) if ranges else "has poles")
    bad = []
    for e in M:
        e = _rewrite_trig(e)
        den = sp.fraction(sp.together(e))[1]
        if den.free_symbols & (coords | vel) and not (ranges and _nonzero_on(den, angles, ranges, coords | vel)):
            bad.append("denominator depends on the state")
        for lg in e.atoms(sp.log):  # a logarithm is bounded on the box only where its argument stays off zero
            if lg.args[0].free_symbols & (coords | vel) and not _nonzero_on(lg.args[0], angles, ranges, coords | vel):
                bad.append("a logarithm's argument may vanish")
        for s in e.free_symbols & (coords - angles - ranged):
            bad.append(f"depends on the unbounded coordinate {s}")
        for a in e.free_symbols & (angles - ranged):
            stripped = e.replace(sp.sin, lambda x: sp.Integer(0)).replace(sp.cos, lambda x: sp.Integer(0))
            if a in stripped.free_symbols:
                bad.append(f"{a} appears outside sin/cos")
        if vel and not e.is_polynomial(*vel):
            bad.append("not polynomial in the velocities")
    if bad:
        return Result(claim, Verdict.UNDECIDED, "symbolic", None, None, latex(M), detail="; ".join(sorted(set(bad))))
    syms = free_symbols(M)
    pts = sample_points(syms, claim, N_SAMPLES)
    norms = np.linalg.norm(evaluate(M, syms, pts), ord=2, axis=(1, 2))
    return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, latex(M),
                  detail=("continuous on the declared ranges (no denominator vanishes there), " if ranges else "")
                  + "continuous, periodic in the angles, polynomial in the velocities; "
                         f"largest ‖·‖₂ over {len(norms)} samples of the stated box: {norms.max():.4g}")


def check_exact_instances(claim: Claim) -> Result:
    """An identity between matrix expressions, evaluated in exact rational arithmetic on seeded
    random instances (a polynomial identity that holds on random points: Schwartz–Zippel).

    ``data["instance"](rng)`` returns (lhs, rhs, (printed LaTeX, derived LaTeX), variants),
    variants mapping a correction's text to the corrected lhs on the same instance.

    A printed claim may instead give ``data["printed_expr"]`` (a matrix expression over typeset
    symbols) and ``data["instance"](rng)`` returning (env, rhs): env gives each defined typeset
    symbol its value on the instance; the printed form and its readings are evaluated on it."""
    build: Callable = claim.data["instance"]
    seed = claim.data.get("seed", 0)
    rng = np.random.default_rng(seed)
    count = claim.data.get("instances", 8)
    if "printed_expr" in claim.data:
        return _printed_instances(claim, [build(rng) for _ in range(count)], seed)
    printed = derived = None
    survivors: dict[str, bool] | None = None
    bad = None
    for k in range(count):
        lhs, rhs, (printed, derived), variants = build(rng)
        R = sp.Matrix(rhs)
        diff = sp.Matrix(lhs) - R
        if bad is None and not diff.is_zero_matrix:
            bad = (k, float(max(abs(v) for v in diff)))
        ok = {t: (sp.Matrix(v) - R).is_zero_matrix for t, v in variants.items()}
        survivors = ok if survivors is None else {t: survivors[t] and ok[t] for t in ok}
    if bad is None:
        return Result(claim, Verdict.HOLDS, "exact-instances", 0.0, printed, derived,
                      detail=f"exact zero on {count} random rational instances (seed {seed})")
    fix = next((t for t, good in (survivors or {}).items() if good), None)
    return Result(claim, _mismatch(claim), "exact-instances", bad[1], printed, derived,
                  detail=f"nonzero residual on instance {bad[0]} (exact rationals, seed {seed})",
                  correction=fix, counterexample={"instance": bad[0], "seed": seed})


def _printed_instances(claim: Claim, instances, seed: int) -> Result:
    printed = claim.data["printed_expr"]
    defined = mk.glyph_index(set(instances[0][0]))

    def decide(expr, quick):
        for k, (env, rhs) in enumerate(instances):
            try:
                diff = mat_eval(expr, env) - sp.Matrix(rhs)
            except (KeyError, sp.ShapeError):
                return False, "exact-instances", None, None
            if not diff.is_zero_matrix:
                return False, "exact-instances", float(max(abs(v) for v in diff)), {"instance": k, "seed": seed}
        return True, "exact-instances", 0.0, None

    cands = (mk.Reading(c.text, c.expr) for c in claim.corrections)
    j = _judge(claim, printed, decide, defined, cands, "exact-instances")
    n = len(instances)
    if j["verdict"] == Verdict.HOLDS:
        detail = f"exact zero on {n} random rational instances (seed {seed})"
        if j.get("holds_under"):
            detail += ", as read"
    elif j["undefined"]:
        detail = _undefined_detail(j["undefined"])
    elif j.get("counterexample"):
        detail = f"nonzero residual on instance {j['counterexample']['instance']} (exact rationals, seed {seed})"
    else:
        detail = "the printed form cannot be evaluated on the instances (a symbol without a value, or shapes)"
    return Result(claim, j["verdict"], j["method"], j["residual"], latex(printed), claim.data.get("derived_tex"),
                  detail=detail, correction=j.get("correction"), counterexample=j.get("counterexample"),
                  kind=j.get("kind"), holds_under=j.get("holds_under"), undefined=j["undefined"])


def _positive_multiple(a: sp.Expr, b: sp.Expr) -> bool:
    ratio = sp.simplify(a / b)
    return bool(ratio.is_number and ratio > 0)


def check_gain_conditions(claim: Claim) -> Result:
    """The stated gain conditions imply the derived exact ones (each > 0).

    Symbolic when every derived condition is a positive multiple of a stated one or
    positive by the symbols' assumptions; otherwise seeded sampling of the gains looks for
    a point that meets the stated conditions but not the derived ones, and exhibits a
    state at which the quadratic form is positive (an exact counterexample)."""
    derived, stated = list(claim.data["derived"]), list(claim.data["stated"])
    gains = sorted(set(claim.data["gains"]).union(*[c.free_symbols for c in stated + derived]), key=str)
    shown_p = " ,\\; ".join(f"{sp.latex(c)} > 0" for c in stated)
    shown_d = " ,\\; ".join(f"{sp.latex(c)} > 0" for c in derived)
    necessary = all(any(_positive_multiple(s_, d) for d in derived) or s_.is_positive for s_ in stated)
    if all(any(_positive_multiple(d, s_) for s_ in stated) or d.is_positive for d in derived):
        extra = " (and necessary)" if necessary else " (sufficient, not necessary)"
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, shown_p, shown_d,
                      detail="every derived condition is a positive multiple of a stated one" + extra)
    rng = np.random.default_rng(claim.data.get("seed", 0))
    box = claim.data.get("box", (0.01, 10.0))
    f_s = sp.lambdify(gains, stated, "numpy")
    f_d = sp.lambdify(gains, derived, "numpy")
    pts = rng.uniform(*box, size=(4096, len(gains)))
    for k in pts:
        if all(v > 0 for v in f_s(*k)) and not all(v > 0 for v in f_d(*k)):
            gain_pt = {str(g): float(round(v, 3)) for g, v in zip(gains, k, strict=True)}
            exact = {g: sp.Rational(str(gain_pt[str(g)])) for g in gains}
            H = claim.data["hessian"].subs(exact)
            evals = H.evalf().eigenvects()
            lam_, _, vecs = max(evals, key=lambda ev: ev[0])
            vec = [sp.nsimplify(round(float(c), 4)) for c in vecs[0]]
            state = dict(zip(claim.data["variables"], vec, strict=True))
            value = claim.data["form"].subs(exact).subs(state)
            ce = gain_pt | {str(v): float(c) for v, c in state.items()}
            return Result(claim, Verdict.FAILS, "counterexample", float(value), shown_p, shown_d,
                          detail=f"stated conditions hold but the form equals {float(value):.4g} > 0 there "
                                 "(exact rational evaluation)",
                          counterexample=ce)
    return Result(claim, Verdict.UNDECIDED, "sampled", None, shown_p, shown_d,
                  detail=f"no counterexample in {len(pts)} gain samples, implication not proven")


def check_limit(claim: Claim) -> Result:
    """lim_{var → point} expr == value (SymPy's limit, both sides)."""
    expr, var, point, value = (claim.data[k] for k in ("expr", "var", "point", "value"))
    e = explicit(expr)
    sides = [sp.limit(e, var, point, dir=d) for d in ("+", "-")]
    ok = all(sp.simplify(sv - value) == 0 for sv in sides)
    return Result(claim, Verdict.HOLDS if ok else Verdict.FAILS, "symbolic", 0.0 if ok else None,
                  None, latex(e), detail=f"one-sided limits: {', '.join(sp.sstr(sv) for sv in sides)}")


def check_conforms(claim: Claim) -> Result:
    """The expression can be formed with the stated shapes and has the expected shape."""
    def attempt(build):
        try:
            out = build()
        except (sp.ShapeError, ValueError, TypeError) as exc:
            return None, str(exc).splitlines()[0]
        if isinstance(out, tuple):
            shape = tuple(o.shape for o in out)
        else:
            shape = out.shape if isinstance(out, sp.MatrixBase) else (1, 1)
        want = claim.data["shape"]
        return (out, None) if shape == want else (None, f"result has shape {shape}, expected {want}")

    if "env" in claim.data:
        return _printed_conforms(claim, attempt)
    out, why = attempt(claim.data["build"])
    shapes = claim.data.get("shapes", "")
    if out is not None:
        return Result(claim, Verdict.HOLDS, "symbolic", None, None, shapes, detail="shapes conform")
    fix = None
    for c in claim.corrections:
        if attempt(c.expr)[0] is not None:
            fix = c.text
            break
    return Result(claim, _mismatch(claim), "symbolic", None, shapes, None,
                  detail=f"shapes do not conform: {why}", correction=fix)


def _printed_conforms(claim: Claim, attempt) -> Result:
    """A printed form of the dimensions: as printed; under each stated convention (holds, cited);
    with one operand zero-padded where the augmentation puts its 1 (minor); else mathematics."""
    build, env = claim.data["build"], claim.data["env"]
    conventions = claim.data.get("conventions", ())
    shapes = claim.data.get("shapes", "")

    def res(verdict, detail, **kw):
        return Result(claim, verdict, "symbolic", None, shapes, None, detail=detail, **kw)

    out, why = attempt(lambda: build(env))
    if out is not None:
        return res(Verdict.HOLDS, "shapes conform")
    env_c = dict(env)
    for conv in conventions:
        if attempt(lambda c=conv: build(c.apply(env)))[0] is not None:
            return res(Verdict.HOLDS, "shapes conform under the stated convention",
                       holds_under=f"{conv.cite}: {conv.text}")
        env_c = conv.apply(env_c)
    differs = f"shapes do not conform: {why.rstrip('.')}"
    under = ("with " + "; ".join(c.cite for c in conventions) + " applied, ") if conventions else ""
    if conventions:
        differs += f"; {under}{attempt(lambda: build(env_c))[1].rstrip('.')}"
    for r in mk.zero_paddings(env_c):
        if attempt(lambda e=r.expr: build(e))[0] is not None:
            return res(Verdict.PRINTED_DIFFERS, differs, kind=Kind.MINOR, correction=under + r.text)
    fix = next((c for c in claim.corrections if attempt(c.expr)[0] is not None), None)
    return res(Verdict.PRINTED_DIFFERS, differs, kind=(fix.kind if fix is not None and fix.kind else Kind.MATHEMATICS),
               correction=None if fix is None else fix.text)


def check_inequality(claim: Claim) -> Result:
    """lhs ≤ rhs on seeded samples of the claim's box (a statistical verdict, not a proof)."""
    lhs, rhs = claim.data["lhs"], claim.data["rhs"]
    diff = sp.Matrix([[rhs - lhs]])
    syms = free_symbols(diff)
    n = claim.data.get("samples", 2000)
    pts = sample_points(syms, claim, n, seed=claim.data.get("seed", 0))
    f = sp.lambdify(syms, opaque(rhs - lhs), modules=[NUMPY_FUNCS, "numpy"])
    with np.errstate(all="ignore"):
        margin = np.broadcast_to(np.asarray(f(*[pts[s] for s in syms]), dtype=float), (n,))
    i = int(np.nanargmin(margin))
    shown = f"${sp.latex(explicit(lhs))} \\le {sp.latex(explicit(rhs))}$"
    if margin[i] >= -TOL * max(1.0, float(np.nanmax(np.abs(margin)))):
        return Result(claim, Verdict.HOLDS, "sampled", float(margin[i]), shown if claim.printed else None, shown,
                      detail=f"{n} seeded samples, smallest margin {margin[i]:.3g}")
    return Result(claim, _mismatch(claim), "counterexample", float(margin[i]), shown if claim.printed else None,
                  shown, detail=f"violated by {-margin[i]:.4g}",
                  counterexample={str(s): float(pts[s][i]) for s in syms})


CHECKERS: dict[str, Callable[[Claim], Result]] = {
    "identity": check_identity,
    "zero": check_zero,
    "skew": check_skew,
    "symmetric": check_symmetric,
    "spd": check_spd,
    "invertible": check_invertible,
    "basis": check_basis,
    "bounded": check_bounded,
    "exact-instances": check_exact_instances,
    "gain-conditions": check_gain_conditions,
    "limit": check_limit,
    "conforms": check_conforms,
    "inequality": check_inequality,
    **PROOF_CHECKS,  # the gaps of Theorem 1's proof (proof_gaps.py)
}


def run(claim: Claim) -> Result:
    """The result of a claim by its checker (``claim.check``); a printed difference without a reading found is of kind
    ``mathematics``."""
    try:
        checker = CHECKERS[claim.check]
    except KeyError:
        raise ValueError(f"claim {claim.id}: unknown checker '{claim.check}'") from None
    r = checker(claim)
    if r.verdict in (Verdict.PRINTED_DIFFERS, Verdict.FAILS) and r.kind is None:
        r.kind = Kind.MATHEMATICS  # no reading of the marks was found (or tried) to remove it
    return r


def register(name: str, fn: Callable[[Claim], Result]) -> None:
    """Add a checker under a name, for claims whose ``check`` names it."""
    CHECKERS[name] = fn
