"""Inequality claims of the proofs, as data for the verification engine, and their mutants.

Every margin and premise is taken from the derivation (lyapunov.py, dynamics.py); the
numbers substituted (gains, the constants of Lemma 3) come from the campaign file.

Expectations: a claim whose truth the derivation predicts carries ``expected``; where the
gains leave the derivation's hypotheses, the expectation is the derived exact condition's
(t1.54) or none at all (ly.67, ly.61-67), so a verdict at user gains is never a "false alarm".
The SymPy work that does not depend on the numbers is done once per process (cached).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import sympy as sp

from ..model import error_model as em
from ..model import lyapunov as ly
from ..model.dynamics import derive, time_derivative
from ..model.matrix_norms import vec_norm
from ..model.platforms import get_platform
from ..model.symbols import Z_M, e1, e2, e3, e4, e5, k1, k2, k3, kappa, v_r
from .methods import Inequality, exact_number, with_values

E4 = (e1, e3, e4, e5)
UNIT4 = ((-1.0, 1.0),) * 4


def gain_values(g: dict[str, float]) -> dict[sp.Symbol, float]:
    """The campaign's gains {'k1', 'k2', 'k3'} keyed by the symbols k1, k2, k3."""
    return {k1: g["k1"], k2: g["k2"], k3: g["k3"]}


#: ly.negative_definite_conditions() (each > 0), as derived; written out because deriving them takes
#: a second per process, and tests/test_verification.py checks that they are the derived ones
DERIVED_54 = (k1 - k2 / 4, k3 - sp.Rational(1, 4))


def _conditions() -> tuple[sp.Expr, ...]:
    return DERIVED_54


def gains_satisfy_conditions(gains: dict[str, float]) -> bool:
    """The derived exact condition for (54) (k1 > k2/4, k3 > 1/4 under K > 0), in exact arithmetic."""
    sub = {k: exact_number(float(v)) for k, v in gain_values(gains).items()}
    return all(bool(c.xreplace(sub) > 0) for c in _conditions())


@cache
def _base_54() -> Inequality:
    return Inequality("t1.54", ("53", "54"), "the first four terms of (54) are < 0 for e ≠ 0 at the given gains",
                      E4, -ly.kinematic_54(), UNIT4, homogeneous=True,
                      assumptions=("k1 > k2/4, k2 > 0, k3 > 1/4 (the derived exact condition)",))


def claim_54(gains: dict[str, float]) -> Inequality:
    """(54): the first four terms are negative away from 0 (margin = −terms).  Expected: what the
    derived exact condition says at these gains."""
    expected = "holds" if gains_satisfy_conditions(gains) else "fails"
    return with_values(_base_54(), gain_values(gains), expected=expected)


def claim_54_assumption4() -> Inequality:
    """(54) under Assumption 4 alone: the gains are variables of the claim, K > 0 only."""
    box = UNIT4 + ((0.01, 10.0),) * 3
    return Inequality("t1.54-A4", ("54", "A4"), "(54)'s first four terms are < 0 for ‖e‖ ≥ 1/2 under K > 0 alone",
                      E4 + (k1, k2, k3), _base_54().margin, box, premise=sum(v**2 for v in E4) - sp.Rational(1, 4),
                      expected="fails", assumptions=("Assumption 4 only",))


def claim_55_57(constants: dict[str, float], slack: float) -> Inequality:
    """(55)–(57): the brace is positive once ‖e_c‖ > (1+slack)b_c or ‖Z̃‖_F > (1+slack)b_z."""
    return _claim_55_57(tuple(constants.items()), slack)


@cache
def _radii() -> tuple[sp.Expr, sp.Expr]:
    return ly.b_c(), ly.b_z()


@cache
def _claim_55_57(items: tuple[tuple[str, float], ...], slack: float) -> Inequality:
    constants = dict(items)
    sub = {ly.K4min: constants["K4min"], ly.C0: constants["C0"], ly.C1: constants["C1"], kappa: constants["kappa"],
           Z_M: constants["Z_M"]}
    bc, bz = (r.xreplace(sub) for r in _radii())
    s = sp.nsimplify(1 + slack)
    premise = sp.Max(ly.r_c - s * bc, ly.z - s * bz)
    hi_rc, hi_z = 10 * float(bc), 3 * float(bz)
    base = Inequality("t1.55-57", ("55", "56", "57"),
                      f"the brace of (55) is > 0 where ‖e_c‖ > {float(s):g}·b_c or ‖Z̃‖_F > {float(s):g}·b_z",
                      (ly.r_c, ly.z), ly.brace_55(), ((0.0, hi_rc), (0.0, hi_z)), premise=premise, expected="holds",
                      assumptions=tuple(f"{k} = {v:g}" for k, v in constants.items()))
    return with_values(base, sub)


@cache
def _premise_67() -> sp.Expr:
    return vec_norm(ly.e13()) - ly.b13().subs(ly.r_c, vec_norm(sp.Matrix([e4, e5])))


def _theorem_expects(gains: dict[str, float]) -> str | None:
    """Theorem 1 predicts (67) under the derived gain condition; outside it, nothing is predicted."""
    return "holds" if gains_satisfy_conditions(gains) else None


@cache
def _base_67() -> Inequality:
    return Inequality("ly.67", ("62", "63", "64", "65", "66", "67"),
                      "V̇ of (60) is < 0 wherever ‖e13‖ > b13(‖e_c‖)", E4, -ly.V_dot_closed_loop(), UNIT4,
                      premise=_premise_67(), homogeneous=True)


def claim_67(gains: dict[str, float]) -> Inequality:
    """(62)–(67): V̇ < 0 wherever ‖e13‖ > b13(‖e_c‖)."""
    return with_values(_base_67(), gain_values(gains), expected=_theorem_expects(gains))


@cache
def _base_61() -> Inequality:
    premise = _premise_67()
    margin = -ly.V_dot(em.ep_dot_closed_loop())
    return Inequality("ly.61-67", ("59", "61", "67"),
                      "V̇ = ∇V·ė_p of (61) is < 0 wherever ‖e13‖ > b13(‖e_c‖), over (e1, e2, e3, e4, e5, v_r)",
                      (e1, e2, e3, e4, e5, v_r), margin, ((-1.0, 1.0),) * 6, premise=premise,
                      methods=("sampling", "falsification"),
                      note="the sound certificate runs on the equal 4-D form (62), claim ly.67; (61) = (62) "
                           "is the symbolic identity ly.eq62 of the derivation report")


def claim_61(gains: dict[str, float]) -> Inequality:
    """(61)–(67) over the 6-D box in (e1, e2, e3, e4, e5, v_r), V̇ as ∇V·ė_p with (59), unsimplified."""
    return with_values(_base_61(), gain_values(gains), expected=_theorem_expects(gains))


@cache
def _model(platform: str):
    return derive(get_platform(platform))


@cache
def claim_skew(platform: str, symmetric_error: bool = False) -> Inequality:
    """§2.2: dM̄/dt − 2V̄_m is skew (N + Nᵀ = 0) on sampled angles and velocities.
    With symmetric_error, V̄_m gets an added ν1·I (a mutant: no longer skew)."""
    model = _model(platform)
    p = model.platform
    values = {s: sp.nsimplify(v) for s, v in p.params.items()}
    on = dict(zip(p.qd, model.qdot, strict=True))
    Mbar = model.S.T * model.M * model.S  # unsimplified products: the cancellation happens numerically
    Mbar_dot = time_derivative(Mbar, p.q, model.qdot)
    Vbar = model.S.T * (model.M * model.S_dot + model.Vm.subs(on) * model.S)
    if symmetric_error:
        Vbar = Vbar + p.nu[0] * sp.eye(Vbar.rows)
    N = (Mbar_dot - 2 * Vbar).xreplace(values)
    margin = -sum(e**2 for e in (N + N.T))
    variables = tuple(sorted(N.free_symbols, key=str)) or (p.nu[0],)
    box = tuple((-float(sp.pi), float(sp.pi)) if v in p.angles else (-2.0, 2.0) for v in variables)
    return Inequality(f"struct.{platform}.skew", ("§2.2",), f"dM̄/dt − 2V̄_m of {platform} is skew-symmetric",
                      variables, margin, box, strict=False, tol=1e-12, expected="holds",
                      assumptions=("default parameters",),
                      methods=("sampling", "falsification"),
                      note="N assembled from the unsimplified products, so the zero is reached numerically; the "
                           "exact zero is proven symbolically by `nnstab derive` (claim <platform>.skew)")


@cache
def claim_50(n_hidden: int = 10, n_in: int = 7) -> Inequality:
    """(50): tr{Z̃ᵀ(Z − Z̃)} ≤ ‖Z̃‖_F‖Z‖_F − ‖Z̃‖²_F for matrices of the paper's shapes."""
    n = (n_hidden + 1) * 2 + n_in * n_hidden
    zt = sp.symbols(f"zt0:{n}", real=True)
    zz = sp.symbols(f"z0:{n}", real=True)
    inner = sum(a * (b - a) for a, b in zip(zt, zz, strict=True))  # tr{Z̃ᵀ(Z − Z̃)} over the blocks of Z
    nzt, nz = sp.sqrt(sum(a**2 for a in zt)), sp.sqrt(sum(b**2 for b in zz))
    margin = nzt * nz - nzt**2 - inner
    return Inequality("nn.50", ("50",), "tr{Z̃ᵀ(Z − Z̃)} ≤ ‖Z̃‖_F‖Z‖_F − ‖Z̃‖²_F (Ŵ 11×2, V̂ 7×10 blocks)",
                      zt + zz, margin, ((-1.0, 1.0),) * (2 * n), strict=False, expected="holds",
                      methods=("sampling", "falsification"), note="184 variables: no interval certificate")


@cache
def claim_mbar_spd(platform: str) -> Inequality:
    """(9): M̄ ≻ 0 over the platform's angles, at its default parameters (Sylvester minors)."""
    model = _model(platform)
    p = model.platform
    values = {s: sp.nsimplify(v) for s, v in p.params.items()}
    M = model.Mbar.xreplace(values)
    minors = [sp.simplify(M[:k, :k].det()) for k in range(1, M.rows + 1)]
    angles = tuple(a for a in p.angles if any(m.has(a) for m in minors))
    variables = angles or (p.angles[0],)
    return Inequality(f"struct.{platform}.Mbar-spd", ("9",), f"M̄ of {platform} is positive definite "
                      "(leading minors > 0) for every angle", variables, sp.Min(*minors),
                      ((-float(sp.pi), float(sp.pi)),) * len(variables), expected="holds",
                      assumptions=("default parameters",))


def true_claims(gains: dict[str, float], constants: dict[str, float], slack: float) -> list[Inequality]:
    """The paper's claims (no mutants) at these gains and constants: (54), (55)–(57), (67), (61)–(67), (50), M̄ ≻ 0
    (9) and the skew-symmetry of §2.2 on the tricycle and the diffdrive."""
    return [claim_54(gains), claim_55_57(constants, slack), claim_67(gains), claim_61(gains), claim_50(),
            claim_mbar_spd("tricycle"), claim_mbar_spd("diffdrive"), claim_skew("tricycle"),
            claim_skew("diffdrive")]


def mutants(gains: dict[str, float], constants: dict[str, float], slack: float) -> list[Inequality]:
    """Wrong claims the engine must reject, each with a counterexample."""
    c67 = claim_67(gains)
    g = gain_values(gains)
    vdot = (-_base_67().margin).xreplace({k: sp.nsimplify(v) for k, v in g.items()})
    b13 = (vec_norm(ly.e13()) - _premise_67()).xreplace({k: sp.nsimplify(v) for k, v in g.items()})
    c55 = claim_55_57(constants, slack)
    weak = dict(gains, k1=gains["k2"] / 5)  # k1 > k2/8 holds, k1 > k2/4 does not
    c50 = claim_50()
    nzt = sp.sqrt(sum(v**2 for v in c50.variables[: len(c50.variables) // 2]))
    return [
        replace(c67, id="mut.67-flipped-sign", statement="V̇ with its sign flipped", margin=vdot, expected="fails"),
        replace(c67, id="mut.67-dropped-term", statement="V̇ without −k3e3²",
                margin=-(vdot + g[k3] * e3**2), expected="fails"),
        replace(c67, id="mut.67-small-b13", statement="b13 replaced by b13/10",
                premise=vec_norm(ly.e13()) - b13 / 10, expected="fails"),
        replace(claim_54(weak), id="mut.54-weak-gain",
                statement=f"(54) at k1 = {weak['k1']:g} admitted by a weakened condition k1 > k2/8", expected="fails"),
        replace(c55, id="mut.57-small-bz", statement="‖Z̃‖_F > b_z/2 alone claimed to make the brace positive",
                premise=ly.z - _bz(constants) / 2, expected="fails"),
        replace(claim_skew("tricycle", symmetric_error=True), id="mut.skew-symmetric-term",
                statement="the tricycle's V̄_m with an added symmetric ν1·I", expected="fails"),
        replace(c50, id="mut.50-too-strong", statement="(50) with −2‖Z̃‖²_F",
                margin=c50.margin - nzt**2, expected="fails"),
    ]


def _bz(constants: dict[str, float]) -> sp.Expr:
    sub = {ly.C0: constants["C0"], ly.C1: constants["C1"], kappa: constants["kappa"], Z_M: constants["Z_M"]}
    return _radii()[1].xreplace(sub)
