"""The gaps of Theorem 1's proof as checkers: what (51), (55)–(57) and (60)–(67) need and do not show.

Three checkers, each deciding a step of the proof (the claims are data, in :mod:`.audit_claims`):

``negative-outside-compact``
    "V̇ is negative outside a compact set" of the full error state, for V̇ written in the state and a bounded
    input: *fails* when V̇ vanishes along a whole axis of the state (at input 0) — then no compact set has V̇ < 0
    outside it; *holds* when V̇ is a quadratic form in the state, negative definite, plus terms linear in the state
    times the input (V̇ ≤ −λ‖x‖² + c‖x‖‖u‖ < 0 outside a ball). Evidence beside the verdict: the kinematic loop
    (59) integrated under a rotating input of fixed norm (:func:`kinematic_run`).
``c1-in-time``
    Assumption 3's smooth ν_c against a switched g of (23): ν_c = f(e_p, v_r) with v_r = −k5x_r + g(‖e_p‖, t) is C¹
    along solutions only if g and ∂g/∂‖e_p‖ are continuous across every boundary of the switch; a jump of g is a
    jump of ν_c by ∂ν_c/∂v_r·Δg, exhibited at an exact point.
``step-under-premises``
    a step lhs ≤ rhs of an inequality chain in norms, under premises written as a parametrization by nonnegative
    slacks (the triangle inequality ‖Z̃‖ ≤ ‖Ẑ‖ + Z_M): *holds* when SymPy proves the margin nonnegative in the
    slacks; *fails* at a witness point (exact rationals) where the margin is negative.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from ..model import lowering
from ..model.functions import explicit
from .claims import Claim, Kind, Result, Verdict, latex


def _zero(e: sp.Expr) -> bool:
    return sp.simplify(explicit(e)) == 0


# ------------------------------------------------------------------ (i) V̇ < 0 outside a compact set
def check_negative_outside_compact(claim: Claim) -> Result:
    """Checker ``negative-outside-compact``: data ``vdot`` (V̇ in the state and the inputs), ``state``, ``inputs``,
    optionally ``evidence`` (a callable returning (text, numbers) of a run) and ``values`` (gain values for the
    counterexample's V̇)."""
    vdot, state, inputs = claim.data["vdot"], tuple(claim.data["state"]), tuple(claim.data["inputs"])
    at0 = {u: 0 for u in inputs}
    derived = latex(vdot)
    detail, numbers = "", None
    if "evidence" in claim.data:
        detail, numbers = claim.data["evidence"]()
    for s in state:
        ray = vdot.xreplace(at0 | {o: 0 for o in state if o != s})
        if _zero(ray) or sp.simplify(explicit(ray)).is_nonnegative:
            ce = {str(o): 0.0 for o in state} | {str(s): 1e6} | {str(u): 0.0 for u in inputs}
            names = ", ".join(map(str, state))
            why = (f"V̇ = {sp.sstr(sp.simplify(explicit(ray)))} along the {s} axis (the other errors and the input 0) "
                   f"for every value of {s}: V̇ is not negative outside any compact set of ({names}); (67) bounds "
                   "only the errors V̇'s negative part contains")
            return Result(claim, Verdict.FAILS, "symbolic", 0.0, None, derived,
                          detail=why + (f". {detail}" if detail else ""), counterexample=ce | (numbers or {}),
                          kind=Kind.MATHEMATICS)
    poly = sp.Poly(sp.expand(explicit(vdot)), *state, *inputs) if _polynomial(vdot, state, inputs) else None
    if poly is not None and poly.total_degree() <= 2 and all(sum(m[len(state):]) <= 1 or sum(m[:len(state)]) == 0
                                                              for m in poly.monoms()):
        H = -sp.hessian(vdot.xreplace(at0), list(state)) / 2
        minors = [sp.factor(H[:k, :k].det()) for k in range(1, H.rows + 1)]
        if all(m.is_positive for m in minors):
            return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, derived,
                          detail="V̇ = −xᵀQx + (terms linear in x times the input) + (input terms) with Q > 0 "
                                 "(leading minors " + ", ".join(f"${sp.latex(m)}$" for m in minors) + "): V̇ < 0 "
                                 "outside a ball whose radius grows with the input's bound"
                                 + (f". {detail}" if detail else ""))
    return Result(claim, Verdict.UNDECIDED, "symbolic", None, None, derived,
                  detail="V̇ is not a quadratic form in the state decided negative definite, nor zero along an axis")


def _polynomial(e: sp.Expr, state, inputs) -> bool:
    try:
        return explicit(e).is_polynomial(*state, *inputs)
    except (AttributeError, TypeError):
        return False


@dataclass(frozen=True)
class KinematicRun:
    """One run of the kinematic loop (59) with ẋ_r = v_r = −k5x_r + g under e_c(t) = a(cos Ωt, sin Ωt): the
    logged times and e2, max ‖e13‖, and what g was."""
    label: str
    t: np.ndarray
    e2: np.ndarray
    e13_max: float

    def at(self, time: float) -> float:
        """e2 at the logged time nearest `time`."""
        return float(self.e2[int(np.argmin(np.abs(self.t - time)))])


def kinematic_run(rhs: Sequence[sp.Expr], syms: tuple, g: sp.Expr, t: sp.Symbol, amp: float, omega: float,
                  horizon: float, dt: float = 0.01, log_dt: float = 1.0, label: str = "") -> KinematicRun:
    """RK4 (CasADi) of ė_p = `rhs` in ``syms`` = (e1, e2, e3, v_r, e4, e5) with v_r = −x_r + g(t) (k5 = 1 is folded
    into `rhs`' caller: pass g and the loop integrates ẋ_r = −x_r + g), e_p(0) = 0, x_r(0) = 0, and the rotating
    input e_c = amp·(cos Ωt, sin Ωt); e2 logged every `log_dt`."""
    e1, e2, e3, v_r, e4, e5 = syms
    xr = sp.Symbol("x_r_run", real=True)
    vr = -xr + g
    field = [r.xreplace({v_r: vr, e4: amp * sp.cos(omega * t), e5: amp * sp.sin(omega * t)}) for r in rhs]
    field.append(vr)
    X = ca.SX.sym("x", 5)  # e1, e2, e3, x_r, t (time in the state: fold and mapaccum carry the first input only)
    (f,) = lowering.lower([sp.Matrix(field)], {e1: X[0], e2: X[1], e3: X[2], xr: X[3], t: X[4]})
    F = ca.Function("f", [X], [ca.vertcat(f, 1)])
    k1 = F(X)
    k2 = F(X + dt / 2 * k1)
    k3 = F(X + dt / 2 * k2)
    k4 = F(X + dt * k3)
    step = ca.Function("step", [X], [X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    per = int(round(log_dt / dt))
    n = int(round(horizon / log_dt))
    xs = np.array(step.fold(per).mapaccum("acc", n)(ca.DM.zeros(5)))
    ts = log_dt * np.arange(1, n + 1)  # the logged times (t in the state drifts by rounding only)
    e13 = np.hypot(xs[0], xs[2])
    return KinematicRun(label, np.concatenate([[0.0], ts]), np.concatenate([[0.0], xs[1]]), float(e13.max()))


# ------------------------------------------------------------------ (ii) ν_c C¹ in time
def check_c1_in_time(claim: Claim) -> Result:
    """Checker ``c1-in-time``: data ``nu_c`` (in e1, e2, e3, v_r), ``v_r`` (v_r in g), ``g`` (a function of the
    switch variable ``var`` = ‖e_p‖ and t), ``var``, ``at`` (exact values of the other symbols for the
    counterexample, e.g. t = π/2, e2 = 0, e3 = 0). Continuity of g and of ∂g/∂var across each boundary of g's
    Piecewise: ν_c = f(e_p, v_r) with v_r affine in g is then C¹ along solutions."""
    nuc, g, var, vr_of_g = claim.data["nu_c"], claim.data["g"], claim.data["var"], claim.data["v_r"]
    gsym = claim.data["g_symbol"]
    at = claim.data.get("at", {})
    derived = latex(g)
    pieces = list(g.atoms(sp.Piecewise))
    if not pieces:
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, derived, detail="g has no switch (not a Piecewise)")
    dnuc_dvr = sp.diff(nuc, claim.data["v_r_symbol"])  # ν_c of (21) is affine in v_r
    # branch i of a Piecewise (conditions in order) meets branch i + 1 where condition i's relation is an equality
    bounds, jumps = [], []
    for pw in pieces:
        for (ei, ci), (ej, _) in zip(pw.args, pw.args[1:], strict=False):
            if not isinstance(ci, sp.core.relational.Relational):
                return Result(claim, Verdict.UNDECIDED, "symbolic", None, None, derived,
                              detail=f"a condition of the switch is not one relation: {sp.sstr(ci)}")
            gi, gj = g.xreplace({pw: ei}), g.xreplace({pw: ej})
            for bnd in sp.solve(sp.Eq(ci.lhs, ci.rhs), var):
                bounds.append(bnd)
                for order in (0, 1):
                    d = sp.simplify((sp.diff(gi - gj, var, order)).subs(var, bnd))
                    if d != 0:
                        jumps.append((bnd, order, d))
    if not jumps:
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, None, derived,
                      detail="g and ∂g/∂‖e_p‖ are continuous across every boundary of the switch ("
                             + ", ".join(f"‖e_p‖ = {sp.sstr(b)}" for b in sorted(bounds, key=sp.sstr))
                             + "): ν_c = f(e_p, v_r(g)) is C¹ along solutions")
    b, order, d = jumps[0]
    what = "g" if order == 0 else "∂g/∂‖e_p‖"
    if order == 0:
        dv = sp.diff(vr_of_g, gsym) * d
        jump = (dnuc_dvr * dv).xreplace(at)
        val = [sp.nsimplify(v) for v in jump]
        ce = {str(k): float(v) for k, v in at.items()} | {str(var): float(b.xreplace(at))} | \
             {f"jump_nu_c{i + 1}": float(v) for i, v in enumerate(val)}
        where = ", ".join(f"{k} = {v}" for k, v in at.items())
        detail = (f"{what} jumps by ${sp.latex(d)}$ at ‖e_p‖ = ${sp.latex(b)}$, so ν_c jumps by ∂ν_c/∂v_r·Δg = "
                  f"${sp.latex(sp.simplify(dnuc_dvr * dv))}$ there: at {where} "
                  f"the jump is ({', '.join(sp.sstr(v) for v in val)}); ν_c is not continuous in time, against "
                  "Assumption 3 (a smooth ν_c)")
    else:
        ce = {str(var): float(b.xreplace(at))}
        detail = f"{what} jumps by ${sp.latex(d)}$ at ‖e_p‖ = ${sp.latex(b)}$: ν̇_c jumps, ν_c is not C¹"
    return Result(claim, Verdict.FAILS, "counterexample", float(abs(sp.N(d.xreplace(at)))), None, derived,
                  detail=detail, counterexample=ce, kind=Kind.MATHEMATICS)


# ------------------------------------------------------------------ (iii) a step in norms under premises
def check_step_under_premises(claim: Claim) -> Result:
    """Checker ``step-under-premises``: data ``lhs``, ``rhs`` (the step lhs ≤ rhs), ``slacks`` (a substitution that
    writes the premises with nonnegative slack symbols: the margin's sign there is decided for a superset of the
    premise set, so a proof is sound), ``witnesses`` (exact points of the premise set, each with its label) and
    ``note`` (what a reading of the marks would give, reported, not assumed)."""
    lhs, rhs = claim.data["lhs"], claim.data["rhs"]
    margin = sp.expand(rhs - lhs)
    in_slacks = sp.factor(sp.expand(margin.xreplace(claim.data["slacks"])))
    shown = f"${sp.latex(lhs)} \\le {sp.latex(rhs)}$"
    note = claim.data.get("note", "")
    if in_slacks == 0 or in_slacks.is_nonnegative:
        return Result(claim, Verdict.HOLDS, "symbolic", 0.0, shown if claim.printed else None, shown,
                      detail=f"margin rhs − lhs = ${sp.latex(in_slacks)}$ ≥ 0 with the premises written in "
                             "nonnegative slacks")
    for label, point in claim.data.get("witnesses", ()):
        v = sp.nsimplify(margin.xreplace(point))
        if v.is_number and v < 0:
            ce = {str(k): float(x) for k, x in point.items()}
            verdict = Verdict.PRINTED_DIFFERS if claim.printed else Verdict.FAILS
            return Result(claim, verdict, "counterexample", float(v), shown if claim.printed else None, shown,
                          detail=f"does not follow: at {label} the margin rhs − lhs = {sp.sstr(v)} < 0 (exact); "
                                 f"in the slacks it is ${sp.latex(in_slacks)}$" + (f". {note}" if note else ""),
                          counterexample=ce, kind=Kind.MATHEMATICS,
                          correction=claim.corrections[0].text if claim.corrections else None)
    return Result(claim, Verdict.UNDECIDED, "symbolic", None, shown if claim.printed else None, shown,
                  detail=f"margin in the slacks ${sp.latex(in_slacks)}$: sign not decided, no witness violates it")


CHECKS: dict[str, Callable[[Claim], Result]] = {
    "negative-outside-compact": check_negative_outside_compact,
    "c1-in-time": check_c1_in_time,
    "step-under-premises": check_step_under_premises,
}
