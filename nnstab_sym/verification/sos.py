"""Sum-of-squares certificates of polynomial claims, checked in exact rational arithmetic.

A claim margin(v) > 0 (≥ −tol) on the box where premise(v) > 0, with a polynomial margin and a premise that is a
polynomial, a conjunction (``and``: SymPy's Min) or a disjunction (``or``: Max, each branch on its own) of
polynomials, is proved by a Positivstellensatz identity

    margin − t_a·s − t_b·g₁ (+ tol) = σ₀ + Σ_j σ_j·h_j,

where the h_j are the premise's polynomials g_j (> 0 where the claim is stated), the box's sides x − lo ≥ 0,
hi − x ≥ 0, and pairwise products of these linear constraints; σ₀, σ_j are sums of squares m_jᵀ·Q_j·m_j (Gram
matrices Q_j ⪰ 0 over monomial vectors m_j); t_a, t_b ≥ 0; s = 1, or Σ x² over the variables `homogeneous` names.
On the claim's region every h_j ≥ 0, so margin ≥ t_a·s + t_b·g₁ (− tol), which is > 0 (strict claims: t_a > 0 with
s > 0 there, or t_b > 0 with g₁ > 0) or ≥ −tol (non-strict).

The SDP is solved by Clarabel (imported only here, when a polynomial claim reaches the certificate). Its floating
point solution is **not** the proof: t_a, t_b and the multipliers' Gram matrices are rounded to rationals, σ₀'s Gram
matrix is rounded and then projected exactly (rational arithmetic) onto the affine space where the identity holds
coefficient by coefficient, and every Gram matrix is checked positive semidefinite by an exact LDLᵀ factorisation
(python-flint ``fmpq``). Only a certificate that passes these exact checks is reported, as ``SOS, exact check``;
a numerical SOS that fails them decides nothing (:func:`certify` returns None). A certificate never refutes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp
from flint import fmpq

MAX_VARIABLES = 8
MAX_DEGREE = 4
MAX_UNKNOWNS = 20_000  # Gram entries of one SDP

Mono = tuple[int, ...]
Poly = dict[Mono, fmpq]


@dataclass(frozen=True)
class SOSProof:
    """An exactly checked certificate: its text (what was proved, how) and its size."""
    text: str
    blocks: int
    unknowns: int


def _q(x) -> fmpq:
    """A rational as fmpq (SymPy Rational, int, Fraction)."""
    x = sp.Rational(x) if not isinstance(x, Fraction) else x
    return fmpq(int(x.numerator if isinstance(x, Fraction) else x.p), int(x.denominator if isinstance(x, Fraction)
                                                                          else x.q))


def _poly(e: sp.Expr, vs: Sequence[sp.Symbol]) -> Poly | None:
    """The polynomial of `e` in `vs` with rational coefficients, as {exponents: coefficient}; None otherwise."""
    try:
        p = sp.Poly(sp.expand(e), *vs)
    except (sp.PolynomialError, sp.GeneratorsNeeded, ValueError):
        return None
    out: Poly = {}
    for mono, c in p.terms():
        if not c.is_Rational:
            return None
        out[tuple(int(k) for k in mono)] = _q(c)
    return out


def _mul(a: Poly, b: Poly) -> Poly:
    out: Poly = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            m = tuple(x + y for x, y in zip(ma, mb, strict=True))
            out[m] = out.get(m, fmpq(0)) + ca * cb
    return {m: c for m, c in out.items() if c != 0}


def _degree(p: Poly) -> int:
    return max((sum(m) for m in p), default=0)


def _monomials(n: int, d: int) -> list[Mono]:
    """The monomials in n variables of degree ≤ d (graded)."""
    out = []
    for k in range(d + 1):
        for c in itertools.combinations_with_replacement(range(n), k):
            m = [0] * n
            for i in c:
                m[i] += 1
            out.append(tuple(m))
    return out


def _branches(premise: sp.Expr | None) -> list[list[sp.Expr]] | None:
    """The premise as a disjunction of conjunctions of expressions (each > 0): [[g1, g2], [g3]] for
    Max(Min(g1, g2), g3) > 0; [[]] without a premise."""
    if premise is None:
        return [[]]
    if isinstance(premise, sp.Max):
        out = []
        for a in premise.args:
            b = _branches(a)
            if b is None:
                return None
            out += b
        return out
    if isinstance(premise, sp.Min):
        parts: list[sp.Expr] = []
        for a in premise.args:
            b = _branches(a)
            if b is None or len(b) != 1:
                return None
            parts += b[0]
        return [parts]
    if premise.has(sp.Min, sp.Max):
        return None
    return [[premise]]


# ------------------------------------------------------------------------------------- exact checks
def psd_exact(Q: list[list[fmpq]]) -> bool:
    """True iff the symmetric rational matrix Q is positive semidefinite: an exact LDLᵀ with symmetric
    elimination (a zero pivot needs its row to be zero)."""
    A = [list(r) for r in Q]
    n = len(A)
    for k in range(n):
        d = A[k][k]
        if d < 0:
            return False
        if d == 0:
            if any(A[k][j] != 0 for j in range(k + 1, n)):
                return False
            continue
        for i in range(k + 1, n):
            if A[i][k] == 0:
                continue
            f = A[i][k] / d
            row_k = A[k]
            row_i = A[i]
            for j in range(k + 1, n):
                if row_k[j] != 0:
                    row_i[j] -= f * row_k[j]
    return True


def _gram_poly(Q: list[list[fmpq]], basis: Sequence[Mono]) -> Poly:
    out: Poly = {}
    n = len(basis)
    for i in range(n):
        for j in range(n):
            if Q[i][j] != 0:
                m = tuple(a + b for a, b in zip(basis[i], basis[j], strict=True))
                out[m] = out.get(m, fmpq(0)) + Q[i][j]
    return out


def _rational(x: float, den: int | None) -> fmpq:
    f = Fraction(x) if den is None else Fraction(x).limit_denominator(den)
    return fmpq(f.numerator, f.denominator)


def _round_matrix(X: np.ndarray, den: int | None, zero: float) -> list[list[fmpq]]:
    n = X.shape[0]
    R = [[fmpq(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (X[i, j] + X[j, i])
            r = fmpq(0) if abs(v) <= zero else _rational(v, den)
            R[i][j] = R[j][i] = r
    return R


def _project(Q: list[list[fmpq]], basis: Sequence[Mono], target: Poly) -> list[list[fmpq]] | None:
    """The orthogonal projection (Frobenius) of the symmetric Q onto {Q : m(v)ᵀ Q m(v) = target}, exact: for each
    monomial α the entries with m_i·m_j = α share the difference equally. None when target has a monomial
    that no product of the basis makes."""
    pairs: dict[Mono, list[tuple[int, int]]] = {}
    for i, bi in enumerate(basis):
        for j, bj in enumerate(basis):
            pairs.setdefault(tuple(a + b for a, b in zip(bi, bj, strict=True)), []).append((i, j))
    if any(m not in pairs for m, c in target.items() if c != 0):
        return None
    Q = [list(r) for r in Q]
    for m, ps in pairs.items():
        s = sum((Q[i][j] for i, j in ps), fmpq(0))
        diff = target.get(m, fmpq(0)) - s
        if diff != 0:
            share = diff / len(ps)
            for i, j in ps:
                Q[i][j] += share
    return Q


# ------------------------------------------------------------------------------------- the SDP
def _svec_index(n: int) -> list[tuple[int, int]]:
    """Clarabel's order of a PSD triangle cone's entries: the upper triangle by columns."""
    return [(i, j) for j in range(n) for i in range(j + 1)]


@dataclass
class _Block:
    mult: Poly  # the polynomial the SOS multiplies (1 for σ₀)
    basis: list[Mono]
    name: str


def _solve(target: Poly, blocks: list[_Block], extras: list[Poly], mu_on: str | None, fixed: list[float] | None):
    """The SDP target = Σ_b mult_b·m_bᵀQ_bm_b + Σ_k t_k·extras_k, Q_b ⪰ 0, t_k ≥ 0. Maximise Σ t_k (t_k ≤ 1), or,
    with `fixed` t values, maximise μ with Q_0 ⪰ μ·I (`mu_on` "first") or every Q_b ⪰ μ·I ("all"), μ ≤ 1.
    Returns (t, μ, [Q_b]) as floats, or None when Clarabel does not solve it."""
    import clarabel
    from scipy import sparse

    nt = len(extras)
    offsets, col = [], nt + 1  # x = [t..., μ, Gram entries...]
    for b in blocks:
        offsets.append(col)
        col += len(b.basis) * (len(b.basis) + 1) // 2
    nx = col
    rows: dict[Mono, int] = {}
    A_eq: list[tuple[int, int, float]] = []

    def row(m: Mono) -> int:
        if m not in rows:
            rows[m] = len(rows)
        return rows[m]

    for k, e in enumerate(extras):
        for m, c in e.items():
            A_eq.append((row(m), k, float(c)))
    for b, off in zip(blocks, offsets, strict=True):
        for idx, (i, j) in enumerate(_svec_index(len(b.basis))):
            mij = tuple(x + y for x, y in zip(b.basis[i], b.basis[j], strict=True))
            w = 1.0 if i == j else 2.0
            for g, c in b.mult.items():
                A_eq.append((row(tuple(x + y for x, y in zip(mij, g, strict=True))), off + idx, w * float(c)))
    for m in target:
        row(m)
    neq = len(rows)
    beq = np.zeros(neq)
    for m, c in target.items():
        beq[rows[m]] = float(c)
    r, c, v = zip(*A_eq, strict=True) if A_eq else ((), (), ())
    A = [sparse.csc_matrix((v, (r, c)), shape=(neq, nx))]
    b = [beq]
    cones = [clarabel.ZeroConeT(neq)]
    if fixed is None:  # 0 ≤ t_k ≤ 1, μ = 0
        A += [sparse.vstack([-sparse.eye(nt, nx), sparse.eye(nt, nx)]).tocsc()]
        b += [np.concatenate([np.zeros(nt), np.ones(nt)])]
        cones += [clarabel.NonnegativeConeT(2 * nt)]
        A += [sparse.csc_matrix(([1.0], ([0], [nt])), shape=(1, nx))]
        b += [np.zeros(1)]
        cones += [clarabel.ZeroConeT(1)]
    else:  # t fixed, μ ≤ 1
        A += [sparse.eye(nt, nx).tocsc()]
        b += [np.asarray(fixed, dtype=float)]
        cones += [clarabel.ZeroConeT(nt)]
        A += [sparse.csc_matrix(([1.0], ([0], [nt])), shape=(1, nx))]
        b += [np.ones(1)]
        cones += [clarabel.NonnegativeConeT(1)]
    for k, (blk, off) in enumerate(zip(blocks, offsets, strict=True)):
        idx = _svec_index(len(blk.basis))
        rr, cc, vv = [], [], []
        for t, (i, j) in enumerate(idx):
            rr.append(t)
            cc.append(off + t)
            vv.append(-(1.0 if i == j else math.sqrt(2.0)))
            if i == j and (mu_on == "all" or (mu_on == "first" and k == 0)):
                rr.append(t)
                cc.append(nt)
                vv.append(1.0)
        A.append(sparse.csc_matrix((vv, (rr, cc)), shape=(len(idx), nx)))
        b.append(np.zeros(len(idx)))
        cones.append(clarabel.PSDTriangleConeT(len(blk.basis)))
    q = np.zeros(nx)
    if fixed is None:
        q[:nt] = -1.0
    else:
        q[nt] = -1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    settings.max_iter = 200
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nx, nx)), q, sparse.vstack(A).tocsc(), np.concatenate(b),
                                    cones, settings)
    sol = solver.solve()
    if str(sol.status) not in ("Solved", "AlmostSolved", "SolvedStatus.Solved"):
        if "Solved" not in str(sol.status):
            return None
    x = np.asarray(sol.x)
    Qs = []
    for blk, off in zip(blocks, offsets, strict=True):
        n = len(blk.basis)
        Q = np.zeros((n, n))
        for t, (i, j) in enumerate(_svec_index(n)):
            Q[i, j] = Q[j, i] = x[off + t]
        Qs.append(Q)
    return x[:nt], x[nt], Qs


def _exact(target: Poly, blocks: list[_Block], extras: list[Poly], t: np.ndarray, Qs: list[np.ndarray],
           den: int | None) -> tuple[list[fmpq], list] | None:
    """The rounded, projected certificate if it passes the exact checks, else None."""
    scale = max(1.0, max(float(np.max(np.abs(Q))) if Q.size else 0.0 for Q in Qs))
    zero = 1e-9 * scale
    ts = [fmpq(0) if x <= 1e-12 else _rational(float(x), den) for x in t]
    rest = dict(target)
    for tk, e in zip(ts, extras, strict=True):
        for m, c in e.items():
            rest[m] = rest.get(m, fmpq(0)) - tk * c
    mats = []
    for blk, Q in zip(blocks[1:], Qs[1:], strict=True):
        R = _round_matrix(Q, den, zero)
        if not psd_exact(R):  # a nearly singular multiplier: rebuild it as L·Lᵀ from a rounded factor
            w, V = np.linalg.eigh(Q)
            L = V * np.sqrt(np.clip(w, 0, None))
            Lr = [[fmpq(0) if abs(L[i, k]) <= 1e-12 else _rational(float(L[i, k]), den) for k in range(L.shape[1])]
                  for i in range(L.shape[0])]
            n = len(Lr)
            R = [[sum((Lr[i][k] * Lr[j][k] for k in range(n)), fmpq(0)) for j in range(n)] for i in range(n)]
        mats.append(R)
        for m, c in _mul(blk.mult, _gram_poly(R, blk.basis)).items():
            rest[m] = rest.get(m, fmpq(0)) - c
    rest = {m: c for m, c in rest.items() if c != 0}
    Q0 = _project(_round_matrix(Qs[0], den, zero), blocks[0].basis, rest)
    if Q0 is None or not psd_exact(Q0) or not all(psd_exact(R) for R in mats):
        return None
    # the identity, re-checked from scratch: target = Σ t_k·extras_k + Σ mult_b·m_bᵀQ_bm_b
    total: Poly = {}
    for tk, e in zip(ts, extras, strict=True):
        for m, c in e.items():
            total[m] = total.get(m, fmpq(0)) + tk * c
    for blk, R in zip(blocks, [Q0] + mats, strict=True):
        for m, c in _mul(blk.mult, _gram_poly(R, blk.basis)).items():
            total[m] = total.get(m, fmpq(0)) + c
    if {m: c for m, c in total.items() if c != 0} != {m: c for m, c in target.items() if c != 0}:
        return None
    return ts, [Q0] + mats


DENOMINATORS = (10**3, 10**6, 2**30, None)  # rounding attempts: small denominators first (exact singular Grams)


def certify(margin: sp.Expr, variables: Sequence[sp.Symbol], domain, premise: sp.Expr | None, strict: bool,
            tol: float, homogeneous: Sequence[sp.Symbol] = ()) -> SOSProof | None:
    """An exactly checked SOS certificate of the claim (see the module's docstring), or None (not polynomial,
    too large, the SDP failed, or no rounding of its solution passed the exact checks). Never a refutation."""
    vs = list(variables)
    fixed = {v: sp.Rational(lo) for v, (lo, hi) in zip(vs, domain, strict=True) if lo == hi}
    free = [(v, (lo, hi)) for v, (lo, hi) in zip(vs, domain, strict=True) if lo != hi]
    if not free or len(free) > MAX_VARIABLES:
        return None
    fvs = [v for v, _ in free]
    n = len(fvs)
    p = _poly(margin.xreplace(fixed), fvs)
    branches = _branches(premise)
    if p is None or branches is None or not p:
        return None
    d = _degree(p)
    if d > MAX_DEGREE:
        return None
    if not strict and tol > 0:
        p = dict(p)
        p[(0,) * n] = p.get((0,) * n, fmpq(0)) + _q(sp.Rational(tol))
    # the claim is stated where not every `homogeneous` variable is 0; one fixed at a value ≠ 0 (a point range)
    # excludes nothing, so none is excluded; those fixed at 0 drop out of the sum Σx²
    H = [] if any(fixed.get(v, 0) != 0 for v in homogeneous) else [fvs.index(v) for v in homogeneous if v in fvs]
    if homogeneous and not H and all(v in fixed for v in homogeneous):
        return None  # every excluded variable fixed at 0: the claim excludes its whole box
    texts = []
    unknowns = blocks_total = 0
    for branch in branches:
        gs = []
        for g in branch:
            gp = _poly(g.xreplace(fixed), fvs)
            if gp is None or _degree(gp) > MAX_DEGREE:
                return None
            gs.append(gp)
        proof = _branch(p, n, gs, free, strict, H, d)
        if proof is None:
            return None
        texts.append(proof[0])
        blocks_total += proof[1]
        unknowns += proof[2]
    where = "" if premise is None else (" on the premise" if len(branches) == 1
                                        else f" on each of the premise's {len(branches)} alternatives")
    return SOSProof(f"sum-of-squares certificate{where} ({'; '.join(texts)}), Clarabel's SDP solution rounded to "
                    "rationals, σ₀'s Gram matrix projected exactly onto the identity, every Gram matrix positive "
                    "semidefinite by an exact LDLᵀ (rational arithmetic)", blocks_total, unknowns)


def _pruned(basis: list[Mono], target: Poly, extras: list[Poly]) -> list[Mono]:
    """The monomials of a global SOS's basis that can appear in it: m goes when m² is not a monomial of the target
    (or of the extras) and no other pair of the basis makes m² (its diagonal entry is then 0, its row too)."""
    present = set(target) | {m for e in extras for m in e}
    basis = list(basis)
    while True:
        made: dict[Mono, int] = {}
        for a, b in itertools.combinations(basis, 2):
            m = tuple(x + y for x, y in zip(a, b, strict=True))
            made[m] = made.get(m, 0) + 1
        keep = [m for m in basis if tuple(2 * x for x in m) in present or made.get(tuple(2 * x for x in m), 0)]
        if len(keep) == len(basis):
            return basis
        basis = keep


def _hdeg(m: Mono, H: list[int]) -> int:
    return sum(m[i] for i in H)


def _times_h(monos: list[Mono], H: list[int], n: int) -> list[Mono]:
    """Each monomial times each variable of H (the basis of a quadratic form in H)."""
    out = []
    for i in H:
        for m in monos:
            out.append(tuple(m[k] + (1 if k == i else 0) for k in range(n)))
    return out


def _branch(p: Poly, n: int, gs: list[Poly], free, strict: bool, H: list[int], d: int):
    """One conjunction of premise polynomials: (text, blocks, unknowns) of an exact certificate, or None."""
    one = {(0,) * n: fmpq(1)}
    D = max(1, (max([d] + [_degree(g) for g in gs]) + 1) // 2)
    # a quadratic form in the homogeneous variables whose coefficients and premise do not involve them: the SOS
    # is sought in bases of degree 1 in them (each σ a quadratic form in them), the box's sides in the others only
    hq = bool(H) and all(_hdeg(m, H) == 2 for m in p) and all(_hdeg(m, H) == 0 for g in gs for m in g)
    sides = []
    for i, (_, (lo, hi)) in enumerate(free):
        if hq and i in H:
            continue
        e = tuple(1 if k == i else 0 for k in range(n))
        sides.append({e: fmpq(1), (0,) * n: -_q(sp.Rational(lo))})
        sides.append({e: fmpq(-1), (0,) * n: _q(sp.Rational(hi))})
    extras: list[Poly] = []
    if strict:
        extras.append({tuple(2 if k == i else 0 for k in range(n)): fmpq(1) for i in H} if H else one)
        if gs and not hq:
            extras.append(gs[0])
    others = [i for i in range(n) if i not in H]

    def basis(k: int) -> list[Mono]:
        """Monomials of a multiplier of degree ≤ 2k (its Gram basis)."""
        if not hq:
            return _monomials(n, k) if k >= 0 else []
        if k < 1:
            return []
        sub = _monomials(len(others), k - 1)
        lifted = [tuple(m[others.index(j)] if j in others else 0 for j in range(n)) for m in sub]
        return _times_h(lifted, H, n)

    boxes = [_mul(sides[k], sides[k + 1]) for k in range(0, len(sides), 2)] if D >= 2 else []  # (x−lo)(hi−x)
    attempts = [[], gs + sides + boxes]
    if D >= 2 and gs:  # the premise's linear constraints times the box's sides
        attempts.append(gs + sides + boxes + [_mul(a, b) for a in gs if _degree(a) == 1 for b in sides])
    for hs in attempts:
        if not hs and gs:
            continue  # without the premise's constraints only a global SOS, tried when there is no premise
        b0 = basis(D)
        if not hs:
            b0 = _pruned(b0, p, extras)
        blocks = [_Block(one, b0, "σ0")]
        for h in hs:
            bb = basis((2 * D - _degree(h)) // 2)
            if bb:
                blocks.append(_Block(h, bb, "σ"))
        size = sum(len(b.basis) * (len(b.basis) + 1) // 2 for b in blocks)
        if size > MAX_UNKNOWNS or not b0:
            continue
        sol = _solve(p, blocks, extras, None, None)
        if sol is None:
            continue
        t, _, Qs = sol
        if strict and float(np.sum(t)) <= 1e-9:
            continue
        tfix = [x / 2 for x in t]
        cands = []
        for mu_on in ("all", "first"):  # the interior: Q ⪰ μI (every block, or σ₀ alone) with μ as large as it goes
            sol2 = _solve(p, blocks, extras, mu_on, tfix)
            if sol2 is not None and sol2[1] < 1e-7 and mu_on == "first":  # Q₀ singular: drop what it does not use
                diag = np.diag(sol2[2][0])
                keep = [m for m, dv in zip(blocks[0].basis, diag, strict=True)
                        if dv > 1e-7 * max(1.0, float(diag.max()))]
                if 0 < len(keep) < len(blocks[0].basis):
                    blocks = [_Block(one, keep, "σ0")] + blocks[1:]
                    sol2 = _solve(p, blocks, extras, mu_on, tfix)
            if sol2 is not None:
                cands.append((np.asarray(tfix), sol2[2], list(blocks)))
                if sol2[1] > 1e-7:
                    break
        cands.append((t, Qs, list(blocks)))
        for tt, QQ, bl in cands:
            if len(QQ) != len(bl):
                continue
            for den in DENOMINATORS:
                ex = _exact(p, bl, extras, tt, QQ, den)
                if ex is None:
                    continue
                ts, _ = ex
                if strict and all(x == 0 for x in ts):
                    continue
                # the text names the certificate's form, not the SDP's numbers: the report is the same on every CPU
                what = []
                if strict and ts[0] != 0:
                    what.append("margin ≥ t·Σx² over the homogeneous variables" if H else "margin ≥ t")
                if strict and len(ts) > 1 and ts[-1] != 0:
                    what.append("margin ≥ t·premise")
                if what:
                    what[-1] += ", t > 0 rational"
                products = len(hs) > len(gs) + len(sides) + len(boxes)
                how = "global SOS" if not hs else ("multipliers of the premise and the box's sides"
                                                   + (" and their products" if products else ""))
                if hq:
                    how += ", quadratic forms in the homogeneous variables"
                return "; ".join([how] + what), len(bl), size
    return None
