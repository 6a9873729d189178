"""Inequality claims of the proofs, as data for the verification engine, and their mutants.

The paper's inequality claims are tables of the claim language in ``paper_claims.toml``, whose
names are the derivation's quantities (lyapunov.py); the structural claims are built here from
dynamics.py. The numbers substituted (gains, the constants of Lemma 3) come from the campaign file.

Expectations: a claim whose truth the derivation predicts carries ``expected``; where the
gains leave the derivation's hypotheses (its table's ``when``), the expectation is the derived exact
condition's (t1.54) or none at all (ly.67, ly.61-67), so a verdict at user gains is never a "false alarm".
The SymPy work that does not depend on the numbers is done once per process (cached).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import sympy as sp

from ..inputs import read_toml
from ..model import lyapunov as ly
from ..model.dynamics import derive, time_derivative
from ..model.matrix_norms import vec_norm
from ..model.platforms import get_platform
from ..model.symbols import Z_M, e3, k1, k2, k3, kappa
from . import claim_language
from .claim_language import ClaimTable
from .methods import Inequality


def gain_values(g: dict[str, float]) -> dict[sp.Symbol, float]:
    """The campaign's gains {'k1', 'k2', 'k3'} keyed by the symbols k1, k2, k3."""
    return {k1: g["k1"], k2: g["k2"], k3: g["k3"]}


#: ly.negative_definite_conditions() (each > 0), as derived; written out because deriving them takes
#: a second per process; the tests check that they are the derived ones and that the `when` of t1.54
#: in paper_claims.toml is this condition
DERIVED_54 = (k1 - k2 / 4, k3 - sp.Rational(1, 4))


PAPER_CLAIMS = Path(__file__).with_name("paper_claims.toml")


@cache
def paper_tables() -> dict[str, ClaimTable]:
    """The paper's claims in the claim language (``paper_claims.toml`` beside this module): id -> table."""
    tables = read_toml(PAPER_CLAIMS, "claims")["claim"]
    return {t["id"]: claim_language.validate(t, str(PAPER_CLAIMS)) for t in tables}


def parameter_values(gains: dict[str, float] | None = None, constants: dict[str, float] | None = None,
                     slack: float | None = None) -> dict[str, float]:
    """The claim language's parameter values from a campaign's gains, constants and slack."""
    out = dict(gains or {})
    out.update(constants or {})
    if slack is not None:
        out["slack"] = slack
    return out


@cache
def _paper_claim(cid: str, items: tuple[tuple[str, float], ...]) -> Inequality:
    return claim_language.build(paper_tables()[cid], dict(items), str(PAPER_CLAIMS))


def paper_claim(cid: str, values: dict[str, float]) -> Inequality:
    """The paper's claim `cid` of ``paper_claims.toml`` at these parameter values (cached)."""
    return _paper_claim(cid, tuple(sorted((k, float(v)) for k, v in values.items())))


def claim_54(gains: dict[str, float]) -> Inequality:
    """(54): the first four terms are negative away from 0 (margin = −terms).  Expected: what the
    derived exact condition says at these gains."""
    return paper_claim("t1.54", gains)


def claim_54_assumption4() -> Inequality:
    """(54) under Assumption 4 alone: the gains are variables of the claim, K > 0 only."""
    return paper_claim("t1.54-A4", {})


def claim_55_57(constants: dict[str, float], slack: float) -> Inequality:
    """(55)–(57): the brace is positive once ‖e_c‖ > (1+slack)b_c or ‖Z̃‖_F > (1+slack)b_z."""
    return paper_claim("t1.55-57", parameter_values(constants=constants, slack=slack))


@cache
def _radii() -> tuple[sp.Expr, sp.Expr]:
    return ly.b_c(), ly.b_z()


def claim_67(gains: dict[str, float]) -> Inequality:
    """(62)–(67): V̇ < 0 wherever ‖e13‖ > b13(‖e_c‖)."""
    return paper_claim("ly.67", gains)


def claim_61(gains: dict[str, float]) -> Inequality:
    """(61)–(67) over the 6-D box in (e1, e2, e3, e4, e5, v_r), V̇ as ∇V·ė_p with (59), unsimplified."""
    return paper_claim("ly.61-67", gains)


def claim_50() -> Inequality:
    """(50): tr{Z̃ᵀ(Z − Z̃)} ≤ ‖Z̃‖_F‖Z‖_F − ‖Z̃‖²_F for Z = diag(Ŵ, V̂) of the paper's shapes."""
    return paper_claim("nn.50", {})


@cache
def _model(platform: str):
    return derive(get_platform(platform))


def _coordinate_box(p, v: sp.Symbol, other: tuple[float, float]) -> tuple[float, float]:
    """The box of a claim's variable `v`: its declared range (``p.ranges``), else a period for an angle, else
    `other`."""
    if v in p.ranges:
        return (float(p.ranges[v][0]), float(p.ranges[v][1]))
    return (-float(sp.pi), float(sp.pi)) if v in p.angles else other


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
    box = tuple(_coordinate_box(p, v, (-2.0, 2.0)) for v in variables)
    return Inequality(f"struct.{platform}.skew", ("§2.2",), f"dM̄/dt − 2V̄_m of {platform} is skew-symmetric",
                      variables, margin, box, strict=False, tol=1e-12, expected="holds",
                      assumptions=("default parameters",),
                      methods=("sampling", "falsification"),
                      note="N assembled from the unsimplified products, so the zero is reached numerically; the "
                           "exact zero is proven symbolically by `nnstab derive` (claim <platform>.skew)")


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
                      tuple(_coordinate_box(p, v, (-float(sp.pi), float(sp.pi))) for v in variables), expected="holds",
                      assumptions=("default parameters",))


def true_claims(gains: dict[str, float], constants: dict[str, float], slack: float) -> list[Inequality]:
    """The paper's claims (no mutants) at these gains and constants: (54), (55)–(57), (67), (61)–(67), (50), M̄ ≻ 0
    (9) and the skew-symmetry of §2.2 on the tricycle and the diffdrive."""
    return [claim_54(gains), claim_55_57(constants, slack), claim_67(gains), claim_61(gains), claim_50(),
            claim_mbar_spd("tricycle"), claim_mbar_spd("diffdrive"), claim_skew("tricycle"),
            claim_skew("diffdrive")]


def _mutants_67(gains: dict[str, float]) -> list[Inequality]:
    c67 = claim_67(gains)
    vdot = -c67.margin
    b13 = vec_norm(ly.e13()) - c67.premise
    return [
        replace(c67, id="mut.67-flipped-sign", statement="V̇ with its sign flipped", margin=vdot, expected="fails"),
        replace(c67, id="mut.67-dropped-term", statement="V̇ without −k3e3²",
                margin=-(vdot + gain_values(gains)[k3] * e3**2), expected="fails"),
        replace(c67, id="mut.67-small-b13", statement="b13 replaced by b13/10",
                premise=vec_norm(ly.e13()) - b13 / 10, expected="fails"),
    ]


def _mutant_54(gains: dict[str, float]) -> Inequality:
    weak = dict(gains, k1=gains["k2"] / 5)  # k1 > k2/8 holds, k1 > k2/4 does not
    return replace(claim_54(weak), id="mut.54-weak-gain",
                   statement=f"(54) at k1 = {weak['k1']:g} admitted by a weakened condition k1 > k2/8",
                   expected="fails")


def _mutant_57(constants: dict[str, float], slack: float) -> Inequality:
    return replace(claim_55_57(constants, slack), id="mut.57-small-bz",
                   statement="‖Z̃‖_F > b_z/2 alone claimed to make the brace positive",
                   premise=ly.z - _bz(constants) / 2, expected="fails")


def _mutant_skew() -> Inequality:
    return replace(claim_skew("tricycle", symmetric_error=True), id="mut.skew-symmetric-term",
                   statement="the tricycle's V̄_m with an added symmetric ν1·I", expected="fails")


def _mutant_50() -> Inequality:
    c50 = claim_50()
    nzt = sp.sqrt(sum(v**2 for v in c50.variables[: len(c50.variables) // 2]))
    return replace(c50, id="mut.50-too-strong", statement="(50) with −2‖Z̃‖²_F", margin=c50.margin - nzt**2,
                   expected="fails")


#: the mutants: id -> builder at (gains, constants, slack); the three of (67) come from one builder
_MUTANTS = {
    "mut.67-flipped-sign": lambda g, c, s: _mutants_67(g)[0],
    "mut.67-dropped-term": lambda g, c, s: _mutants_67(g)[1],
    "mut.67-small-b13": lambda g, c, s: _mutants_67(g)[2],
    "mut.54-weak-gain": lambda g, c, s: _mutant_54(g),
    "mut.57-small-bz": lambda g, c, s: _mutant_57(c, s),
    "mut.skew-symmetric-term": lambda g, c, s: _mutant_skew(),
    "mut.50-too-strong": lambda g, c, s: _mutant_50(),
}

#: the ids of :func:`mutants`, in order (known before anything is built)
MUTANT_IDS = tuple(_MUTANTS)


def needs_platform(cid: str) -> bool:
    """Whether building claim `cid` derives a platform's dynamics (seconds of SymPy): the structural claims and the
    skew mutant; the campaign runs those beside the rest."""
    return cid.startswith("struct.") or cid == "mut.skew-symmetric-term"


def mutants(gains: dict[str, float], constants: dict[str, float], slack: float,
            ids: tuple[str, ...] = MUTANT_IDS) -> list[Inequality]:
    """Wrong claims the engine must reject, each with a counterexample (`ids`, by default all of
    :data:`MUTANT_IDS`, in that order)."""
    return [_MUTANTS[i](gains, constants, slack) for i in ids]


def _bz(constants: dict[str, float]) -> sp.Expr:
    sub = {ly.C0: constants["C0"], ly.C1: constants["C1"], kappa: constants["kappa"], Z_M: constants["Z_M"]}
    return _radii()[1].xreplace(sub)
