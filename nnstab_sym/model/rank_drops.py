"""Where the constraints lose rank: the common zeros of A(q)'s maximal minors, found exactly when the system is small.

:mod:`~nnstab_sym.model.platform_checks` checks rank(A) = m at generic points; A may still lose rank on a locus
(a steering angle where two wheels' constraints coincide). There the reduced model (7)–(9) does not hold: S(q)
loses rank or is undefined. This module looks for that locus at the parameters' defaults:

- each declared angle θ becomes two variables s_θ = sin θ, c_θ = cos θ with s_θ² + c_θ² = 1 (trigonometric sums
  expanded first); the other coordinates are variables as they are;
- the numerators of the m × m minors of A and those relations generate an ideal; its reduced Gröbner basis is
  {1} exactly when the minors have no common zero, real or complex: rank(A) = m at every q (a proof);
- otherwise the basis is the locus, written back in sin and cos (``sin(phi) = 0``).

The effort is bounded before anything is computed (:data:`MAX_MINORS` minors, :data:`MAX_VARIABLES` variables,
:data:`MAX_TERMS` terms in all, :data:`MAX_DEGREE`): beyond, or when an entry is not polynomial in sin, cos and the
coordinates (exp, sqrt, an undeclared angle), the answer is ``not searched`` with the reason: never a guess.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp

if TYPE_CHECKING:
    from .platforms import Platform

MAX_MINORS = 20
MAX_VARIABLES = 8
MAX_TERMS = 400
MAX_DEGREE = 6


@dataclass(frozen=True)
class RankDrops:
    """Where rank(A) < m: ``status`` is ``never`` (proved: no common zero of the maximal minors), ``locus`` (the
    equations in ``where``) or ``not searched`` (``where`` says why: the effort bound or an entry it cannot
    handle); ``none`` when A has no rows."""
    status: str
    where: str = ""

    def line(self) -> str:
        """One line for reports and warnings."""
        if self.status == "none":
            return "no constraints (m = 0)"
        if self.status == "never":
            return ("rank(A) = m at every q (the m × m minors of A have no common zero: their Gröbner basis with "
                    "sin² + cos² = 1 is {1}; at the parameters' defaults)")
        if self.status == "locus":
            return (f"rank(A) < m where {self.where} (at the parameters' defaults): the reduced model does not hold "
                    "there")
        return f"where rank(A) drops was not searched ({self.where})"


class _Unsupported(ValueError):
    pass


def _polynomial(e: sp.Expr, trig: dict[sp.Symbol, tuple[sp.Symbol, sp.Symbol]]) -> sp.Expr:
    """`e` with sin θ, cos θ of each declared angle θ as the variables (s_θ, c_θ)."""
    e = sp.expand_trig(sp.expand(e))
    rep = {}
    for f in e.atoms(sp.sin, sp.cos):
        arg = f.args[0]
        if arg not in trig:
            raise _Unsupported(f"{f} is not the sine or cosine of a declared angle")
        s, c = trig[arg]
        rep[f] = s if isinstance(f, sp.sin) else c
    out = e.xreplace(rep)
    bad = [a for a in out.atoms(sp.Function)] + [a for a in out.atoms(sp.Pow) if not a.exp.is_Integer]
    if bad:
        raise _Unsupported(f"{bad[0]} is not polynomial in sin, cos and the coordinates")
    return out


def rank_drops(p: Platform) -> RankDrops:
    """Where rank(A(q)) drops below its number of rows m, at the parameters' defaults (see the module's docstring).

    Parameters
    ----------
    p : Platform
        A checked declaration.

    Returns
    -------
    RankDrops
        ``never``, ``locus`` with its equations, or ``not searched`` with the reason.
    """
    A, m, n = p.A, p.A.rows, p.n
    if m == 0:
        return RankDrops("none")
    if math.comb(n, m) > MAX_MINORS:
        return RankDrops("not searched", f"{math.comb(n, m)} maximal minors, more than {MAX_MINORS}")
    from .platform_checks import _exact

    values = {s: _exact(v) for s, v in p.params.items()}
    trig = {a: (sp.Symbol(f"_s_{a}"), sp.Symbol(f"_c_{a}")) for a in p.angles}
    try:
        entries = A.xreplace(values).applyfunc(lambda e: _polynomial(e, trig))
    except _Unsupported as exc:
        return RankDrops("not searched", str(exc))
    others = [s for s in p.q if s not in trig]
    gens = [v for pair in trig.values() for v in pair] + others
    minors = []
    for cols in itertools.combinations(range(n), m):
        d = sp.expand(sp.together(entries[:, list(cols)].det(method="berkowitz")))
        num = sp.expand(sp.fraction(sp.together(d))[0])
        if num != 0:
            minors.append(num)
    if not minors:
        return RankDrops("locus", "every q (all maximal minors vanish)")
    in_minors = set().union(*(f.free_symbols for f in minors)) & set(gens)
    relations = [s**2 + c**2 - 1 for s, c in trig.values() if {s, c} & in_minors]
    used = sorted(in_minors | {v for s, c in trig.values() if {s, c} & in_minors for v in (s, c)}, key=str)
    if len(used) > MAX_VARIABLES:
        return RankDrops("not searched", f"{len(used)} variables, more than {MAX_VARIABLES}")
    terms = sum(len(sp.Add.make_args(f)) for f in minors)
    degree = max((sp.Poly(f, *used).total_degree() if used else 0) for f in minors)
    if terms > MAX_TERMS or degree > MAX_DEGREE:
        return RankDrops("not searched", f"minors of {terms} terms and degree {degree}, more than {MAX_TERMS} terms "
                                         f"or degree {MAX_DEGREE}")
    if not used:  # constant, nonzero minors
        return RankDrops("never")
    G = sp.groebner(minors + relations, *used, order="grevlex")
    if list(G.exprs) == [1]:
        return RankDrops("never")
    back = {v: f(a) for a, (s, c) in trig.items() for v, f in ((s, sp.sin), (c, sp.cos))}
    eqs = [g for g in G.exprs if g not in relations]
    for g in list(eqs):  # drop an equation the others and the circle relations already imply
        rest = [h for h in eqs if h is not g] + relations
        if rest and sp.reduced(g, rest, *used)[1] == 0:
            eqs.remove(g)
    text = ", ".join(f"{sp.sstr(sp.factor(g).xreplace(back))} = 0" for g in eqs) or "a subset of the circle relations"
    return RankDrops("locus", text if len(text) <= 200 else text[:199] + "…")
