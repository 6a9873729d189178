"""Euler–Lagrange dynamics (1) and the reduced model (7)–(9), derived from a Platform.

M(q) is the Hessian of the kinetic energy in q̇, V_m(q, q̇) comes from the Christoffel
symbols, S(q) spans null(A) (3), and the reduced matrices are
M̄ = SᵀMS, V̄_m = Sᵀ(MṠ + V_mS), B̄ = SᵀB (8)–(9).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .. import cache
from .platform_checks import definition_matrix
from .platforms import Platform, PlatformError
from .rank_drops import RankDrops, rank_drops


@dataclass(frozen=True)
class ReducedModel:
    """A platform's derived dynamics: M(q), V_m(q, q̇) of (1), the basis S(q) of (3)–(4), and the reduced model (9).

    The reduced model is M̄ = SᵀMS, V̄_m = Sᵀ(MṠ + V_mS), B̄ = SᵀB, F̄, τ̄_d (8)–(9), with dM̄/dt along q̇ = Sν. Every
    matrix is a SymPy matrix in the platform's symbols; n coordinates, m constraints, r inputs.

    Attributes
    ----------
    platform : Platform
        The declaration it was derived from.
    M : sympy.Matrix
        The n × n inertia matrix of (1), the Hessian of T in q̇.
    Vm : sympy.Matrix
        The n × n centripetal/Coriolis matrix V_m(q, q̇) of (1), from the Christoffel symbols of M.
    S : sympy.Matrix
        The n × (n − m) basis of null(A) of (3)–(4).
    S_dot : sympy.Matrix
        Ṡ along q̇ = Sν.
    Mbar : sympy.Matrix
        M̄ = SᵀMS of (9), (n − m) × (n − m).
    Vbar : sympy.Matrix
        V̄_m = Sᵀ(MṠ + V_mS) of (8)–(9) with q̇ = Sν, (n − m) × (n − m).
    Bbar : sympy.Matrix
        B̄ = SᵀB of (9), (n − m) × r.
    Fbar : sympy.Matrix
        F̄ = SᵀF(Sν) of (9), (n − m) × 1.
    taud_bar : sympy.Matrix
        τ̄_d = Sᵀτ_d of (9), (n − m) × 1.
    Mbar_dot : sympy.Matrix
        dM̄/dt along q̇ = Sν (for the skew-symmetry claim of §2.2).
    F : sympy.Matrix
        The friction vector F(q̇) of (1), n × 1 of unknown functions.
    tau_d : sympy.Matrix
        The disturbance τ_d of (1), n × 1 of unknown symbols.
    S_derived : bool
        True when S came from null(A), not from the declaration.
    rank_drops : RankDrops
        Where rank(A) < m, searched exactly within a bounded effort (``nnstab_sym.model.rank_drops``).
    """
    platform: Platform
    M: sp.Matrix  # (1) inertia
    Vm: sp.Matrix  # (1) centripetal/Coriolis, V_m(q, q̇)
    S: sp.Matrix  # (3)-(4) basis of null(A)
    S_dot: sp.Matrix  # Ṡ along q̇ = Sν
    Mbar: sp.Matrix  # (9) SᵀMS
    Vbar: sp.Matrix  # (9) Sᵀ(MṠ + V_mS) with q̇ = Sν
    Bbar: sp.Matrix  # (9) SᵀB
    Fbar: sp.Matrix  # (9) SᵀF(Sν)
    taud_bar: sp.Matrix  # (9) Sᵀτ_d
    Mbar_dot: sp.Matrix  # d/dt M̄ along q̇ = Sν
    F: sp.Matrix  # friction vector F(q̇), unknown functions
    tau_d: sp.Matrix  # disturbance τ_d, unknown symbols
    S_derived: bool  # True when S came from null(A), not from the user
    #: where rank(A) < m, searched exactly within a bounded effort (:mod:`~nnstab_sym.model.rank_drops`)
    rank_drops: RankDrops = RankDrops("not searched", "not derived here")

    @property
    def qdot(self) -> sp.Matrix:
        """q̇ = S(q)ν (4), (7)."""
        return self.S * sp.Matrix(self.platform.nu)

    @property
    def on_motion(self) -> dict[sp.Symbol, sp.Expr]:
        """q̇ ↦ S(q)ν."""
        return dict(zip(self.platform.qd, self.qdot, strict=True))

    def lagrange_residual(self, nu_dot: sp.Matrix, tau: sp.Matrix, lam: sp.Matrix | None = None) -> sp.Matrix:
        """Left minus right side of (1) along (4), with q̈ = Sν̇ + Ṡν.

        Parameters
        ----------
        nu_dot : sympy.Matrix
            ν̇, (n − m) × 1.
        tau : sympy.Matrix
            τ, r × 1.
        lam : sympy.Matrix, optional
            The constraint forces λ, m × 1; None: the term Aᵀλ is left out.

        Returns
        -------
        sympy.Matrix
            Mq̈ + V_mq̇ + F + τ_d − Bτ (+ Aᵀλ), n × 1.
        """
        p, on = self.platform, self.on_motion
        nu = sp.Matrix(p.nu)
        out = self.M * (self.S * nu_dot + self.S_dot * nu) + self.Vm.subs(on) * self.qdot + self.F.subs(on) \
            + self.tau_d - p.B * tau
        return out + p.A.T * lam if lam is not None and p.A.rows else out

    def reduced_residual(self, nu_dot: sp.Matrix, tau: sp.Matrix) -> sp.Matrix:
        """Left minus right side of (9).

        Parameters
        ----------
        nu_dot : sympy.Matrix
            ν̇, (n − m) × 1.
        tau : sympy.Matrix
            τ, r × 1.

        Returns
        -------
        sympy.Matrix
            M̄ν̇ + V̄_mν + F̄ + τ̄_d − B̄τ, (n − m) × 1.
        """
        nu = sp.Matrix(self.platform.nu)
        return self.Mbar * nu_dot + self.Vbar * nu + self.Fbar + self.taud_bar - self.Bbar * tau


def _simp(m: sp.Matrix) -> sp.Matrix:
    return m.applyfunc(lambda e: sp.trigsimp(sp.simplify(e)))


def mass_matrix(T: sp.Expr, qd: tuple[sp.Symbol, ...]) -> sp.Matrix:
    """M(q) = ∂²T/∂q̇² for T = ½ q̇ᵀ M q̇; rejects a T that is not a quadratic form in q̇."""
    M = sp.hessian(T, qd).applyfunc(sp.simplify)
    v = sp.Matrix(qd)
    if sp.simplify(sp.expand(T - (v.T * M * v)[0] / 2)) != 0:
        raise PlatformError("kinetic energy is not a quadratic form in the velocities")
    if M.has(*qd):
        raise PlatformError("kinetic energy is not a quadratic form in the velocities")
    return M


def coriolis_matrix(M: sp.Matrix, q: tuple[sp.Symbol, ...], qd: tuple[sp.Symbol, ...]) -> sp.Matrix:
    """V_m with Christoffel symbols: V_kj = Σ_i ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k) q̇_i."""
    n = len(q)
    V = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            V[k, j] = sum(
                (sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j]) - sp.diff(M[i, j], q[k])) * qd[i] / 2
                for i in range(n)
            )
    return V.applyfunc(sp.simplify)


def time_derivative(expr: sp.Matrix, q: tuple[sp.Symbol, ...], qdot: sp.Matrix) -> sp.Matrix:
    """d/dt of expr(q) along q̇ (chain rule)."""
    return sum((sp.diff(expr, qi) * qdot[i] for i, qi in enumerate(q)), sp.zeros(*expr.shape))


def smooth_null_space(A: sp.Matrix, n: int) -> sp.Matrix:
    """A basis of null(A(q)) with denominators cleared.

    SymPy's ``nullspace`` pivots symbolically and returns e.g. (cot θ, 1, 0) for the
    rolling constraint (5), which is singular at θ = 0; multiplying each vector by
    its denominators gives (cos θ, sin θ, 0), the basis printed in (6).
    """
    if A.rows == 0:
        return sp.eye(n)
    cols = []
    for v in A.nullspace(simplify=True):
        v = v.applyfunc(sp.together)
        den = sp.Integer(1)
        for e in v:
            den = sp.lcm(den, sp.fraction(e)[1])
        v = (v * den).applyfunc(lambda e: sp.trigsimp(sp.cancel(e)))
        cols.append(v)
    return sp.Matrix.hstack(*cols)


def basis_in(A: sp.Matrix, Phi: sp.Matrix) -> sp.Matrix:
    """The S(q) of the reduced velocities ν = Φ(q) q̇: [A; Φ] S = [0; I], so that q̇ = S ν satisfies A q̇ = 0 and
    gives back Φ q̇ = ν (each column moves one reduced velocity by one and the others by zero)."""
    m, k = A.rows, Phi.rows
    rhs = sp.Matrix.vstack(sp.zeros(m, k), sp.eye(k))
    S = sp.Matrix.vstack(A, Phi).LUsolve(rhs)
    return S.applyfunc(lambda e: sp.trigsimp(sp.factor(sp.cancel(sp.trigsimp(e)))))


def check_basis(A: sp.Matrix, S: sp.Matrix, platform: Platform) -> None:
    """S must have full column rank n − m (generically) and satisfy A S = 0 (3), and Φ S = I when the reduced
    velocities are defined (ν = Φ q̇), checked symbolically."""
    if A.rows and not _simp(A * S).is_zero_matrix:
        raise PlatformError(f"{platform.label}: S(q) is not a basis of null(A): A·S ≠ 0")
    if platform.nu_def is not None:
        PS = _simp(definition_matrix(platform) * S)
        if PS != sp.eye(S.cols):
            raise PlatformError(f"{platform.label}: S(q) is not in the basis of the reduced velocities' "
                                f"definitions: Φ·S = {PS.tolist()} ≠ I")
    gram = sp.simplify((S.T * S).det())
    if gram == 0:
        raise PlatformError(f"{platform.label}: S(q) is not a basis of null(A): rank deficient")


def _key(platform: Platform) -> tuple[str, ...]:
    """The declaration as text, assumptions of every symbol included (``srepr``): equal keys, equal derivations."""
    return tuple(sp.srepr(v) if isinstance(v, sp.Basic | sp.MatrixBase) else repr(v) if not isinstance(v, tuple | dict)
                 else sp.srepr(sp.Tuple(*v)) if isinstance(v, tuple) and all(isinstance(x, sp.Basic) for x in v)
                 else repr(v) if isinstance(v, tuple) else sp.srepr(sp.Dict(v))
                 for v in (getattr(platform, f.name) for f in dataclasses.fields(platform)
                           if (f.name != "ranges" or platform.ranges)  # no ranges: the key it always had
                           and f.metadata.get("content", True)))  # its source path is not its content


_DERIVED: dict[tuple[str, ...], ReducedModel] = {}


def derive(platform: Platform) -> ReducedModel:
    """Derive M, V_m, S and the reduced model (7)–(9) from the platform declaration (once per process for equal
    declarations: the model is frozen; on disk across processes, keyed by the declaration: :mod:`nnstab_sym.cache`)."""
    platform.check()
    key = _key(platform)
    if key not in _DERIVED:
        # the declaration's own object goes into the model (an equal one came back from the disk)
        try:
            model = cache.memo("dynamics.derive", key, lambda: _derive(platform))
        except (np.linalg.LinAlgError, ArithmeticError, FloatingPointError) as exc:  # one line, not a traceback
            raise PlatformError(f"{platform.label}: the derivation failed numerically ({type(exc).__name__}: "
                                f"{str(exc).splitlines()[0] if str(exc) else 'no message'})") from None
        _DERIVED[key] = dataclasses.replace(model, platform=platform)
        if model.rank_drops.status == "locus":  # once per process and declaration
            logging.getLogger("nnstab").warning("%s: %s", platform.label, model.rank_drops.line())
    return _DERIVED[key]


def _derive(platform: Platform) -> ReducedModel:
    q, qd, nu = platform.q, platform.qd, sp.Matrix(platform.nu)
    M = mass_matrix(platform.kinetic_energy, qd)
    Vm = coriolis_matrix(M, q, qd)
    if platform.S is not None:
        S = platform.S
    elif platform.nu_def is not None:
        S = basis_in(platform.A, definition_matrix(platform))
    else:  # check() refuses this; kept for a Platform built around it
        S = smooth_null_space(platform.A, platform.n)
    if S.shape != (platform.n, len(platform.nu)):
        raise PlatformError(f"{platform.label}: null(A) has dimension {S.cols}, not {len(nu)}")
    check_basis(platform.A, S, platform)
    qdot = S * nu
    on_motion = dict(zip(qd, qdot, strict=True))
    S_dot = _simp(time_derivative(S, q, qdot))
    Mbar = _simp(S.T * M * S)
    Vbar = _simp(S.T * (M * S_dot + Vm.subs(on_motion) * S))
    Bbar = _simp(S.T * platform.B)
    F = sp.Matrix([sp.Function(f"F_{i + 1}")(*qd) for i in range(platform.n)])
    tau_d = sp.Matrix(sp.symbols(f"tau_d1:{platform.n + 1}", real=True))
    return ReducedModel(
        platform=platform, M=M, Vm=Vm, S=S, S_dot=S_dot, Mbar=Mbar, Vbar=Vbar, Bbar=Bbar,
        Fbar=(S.T * F.subs(on_motion)), taud_bar=S.T * tau_d,
        Mbar_dot=_simp(time_derivative(Mbar, q, qdot)), F=F, tau_d=tau_d,
        S_derived=platform.S is None, rank_drops=rank_drops(platform),
    )
