"""Claims checked along simulated trajectories (guarantee: ``trajectory``, one run)."""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..model import chained_form as cf
from ..model import lyapunov as ly
from ..model.matrix_norms import vec_norm
from ..model.symbols import e1, e3, e4, e5, k1, k2, k3
from ..simulation.integrate import Trajectory, simulate
from ..simulation.scenario import Design
from .methods import Inequality, MethodResult


def _placeholder(cid: str, eqs: tuple[str, ...], statement: str) -> Inequality:
    return Inequality(cid, eqs, statement, (), sp.S.Zero, (), expected="holds", methods=("trajectory",))


def lyapunov_along(sc: Design, tr: Trajectory | None = None) -> MethodResult:
    """V of (60) decreases whenever ‖e13(t)‖ > b13(‖e_c(t)‖), along the scenario's NN run."""
    claim = _placeholder("traj.67", ("60", "62", "67"),
                         f"along {sc.name}: V̇ < 0 whenever ‖e13(t)‖ > b13(‖e_c(t)‖)")
    tr = tr or simulate(sc, "nn")
    g = sc.param_values()
    gains = {k1: g["k1"], k2: g["k2"], k3: g["k3"]}
    vdot = sp.lambdify((e1, e3, e4, e5), ly.V_dot_closed_loop().subs(gains), "numpy")
    b13 = sp.lambdify((e4, e5), ly.b13().subs(ly.r_c, vec_norm(sp.Matrix([e4, e5]))).subs(gains), "numpy")
    ep, ec = tr.out["e_p"], tr.out["e_c"]
    vd = np.asarray(vdot(ep[:, 0], ep[:, 2], ec[:, 0], ec[:, 1]), dtype=float)
    premise = np.hypot(ep[:, 0], ep[:, 2]) > b13(ec[:, 0], ec[:, 1])
    viol = premise & (vd >= 0)
    V = tr.out["V"][:, 0]
    dVdt = np.gradient(V, tr.t)
    inner = slice(1, -1)
    consistency = float(np.max(np.abs(dVdt[inner] - vd[inner])) / max(1e-12, float(np.max(np.abs(vd)))))
    i = int(np.argmax(np.where(premise, vd, -np.inf))) if premise.any() else 0
    return MethodResult(claim, "trajectory", "fails" if viol.any() else "holds", samples=int(premise.sum()),
                        violations=int(viol.sum()), worst_margin=float(-vd[i]) if premise.any() else None,
                        counterexample={"t": float(tr.t[i])} if viol.any() else None,
                        detail=f"{len(tr.t)} logged states, the premise holds at {int(premise.sum())}; "
                               f"V̇ from (62) against dV/dt by central differences: largest difference "
                               f"{consistency:.2g} of max |V̇|",
                        extra={"t": tr.t, "V": V, "premise": premise, "vdot": vd})


def rho_decay(sc: Design, tr: Trajectory | None = None) -> MethodResult:
    """ρ(η(t)) ≤ C e^{−λt} on the approach (until ‖e_p‖ first enters the ε-ball)."""
    claim = _placeholder("traj.rho", ("70", "71"), f"along {sc.name}: ρ(η(t)) ≤ C e^(−λt) with λ > 0")
    tr = tr or simulate(sc, "nn")
    rho_f = sp.lambdify(sp.symbols("x_c y_c theta", real=True),
                        cf.rho().subs(cf.eta_in_pose()), "numpy")
    rho = np.asarray(rho_f(tr.X[:, 0], tr.X[:, 1], tr.X[:, 2]), dtype=float)
    eps = sc.param_values()["eps"]
    inside = np.linalg.norm(tr.out["e_p"], axis=1) < eps
    end = int(np.argmax(inside)) if inside.any() else len(rho)
    t, r = tr.t[:end], rho[:end]
    lam = float(-np.polyfit(t, np.log(r), 1)[0]) if end > 2 else float("nan")
    C = float(np.max(r * np.exp(lam * t))) if end > 2 else float("nan")
    ok = bool(np.isfinite(lam) and lam > 0)
    return MethodResult(claim, "trajectory", "holds" if ok else "fails", samples=end, worst_margin=lam,
                        detail=f"fit on t ∈ [0, {t[-1]:.3g}] s (until ‖e_p‖ < ε): λ = {lam:.4g} 1/s, C = {C:.4g} "
                               "(C the smallest constant with ρ ≤ C e^(−λt) on the logged states)",
                        extra={"t": t, "rho": r, "lambda": lam, "C": C})
