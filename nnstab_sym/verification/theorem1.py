"""Theorem 1 in numbers: the compact set U_x, the ideal weights (Assumption 1), ε_N of (12), d_M of
Assumption 2, C0–C2 of Lemmas 1–3 / (40), and the ultimate bounds b_c, b_z (56)–(57) and b13 (67)
of one design (a scenario), held against its simulated run.

Every constant carries the method that produced it and a guarantee label: ``exact`` (closed form
or a computed value of a known object), ``sound`` (Arb enclosure or the engine's certificate),
``statistical`` (seeded sampling, with IPOPT polishing), ``falsification``. A bound inherits the
weakest label of its inputs.

The set (a stated choice, see :class:`SetSpec`): the position error in the level set of (60)
through e_p(0); x_r, v_r, v̇_r within what (23) allows for |g| ≤ 1, |ġ| ≤ 1; |e4|, |e5| ≤ E_c.
U_x is the box hull (Arb, sound) of the NN input (27) over that set.  The NN's target is
f(x) of (26) without the Coulomb part of the friction, which is bounded and goes into d_M with
τ̄_d (a sigmoid net fits tanh(v/v_s) only with weights of order 1/v_s, which Z_M would pay for).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cache

import numpy as np
import sympy as sp
from scipy.optimize import least_squares

from ..errors import UsageError
from ..model import control_laws as cl
from ..model import error_model as em
from ..model import lyapunov as ly
from ..model.functions import NUMPY_FUNCS, SincD
from ..model.kinematics import paper_model
from ..model.symbols import Z_M, e1, e2, e3, e4, e5, k1, k2, k3, k5, kappa, omega, v_r, vdot_r, vL
from ..simulation.integrate import Trajectory, simulate
from ..simulation.scenario import Design
from .intervals import compile_interval, interval
from .lyapunov_claims import claim_55_57
from .methods import Inequality, MaximumSearch, MethodResult, certificate, maximum_search, round_down, sample_box

#: a constant of (40) onwards holds for the run only while the state stays in the box P (Lemma 1's c1, c2 and ε_N's
#: certificate are over P and U_x): sound under that stated assumption, which nothing proves
IN_P = "sound if the state stays in P"
WEAKEST = ("exact", "sound", IN_P, "statistical", "falsification")  # the order of trust: a bound takes the last


def weakest(*labels: str) -> str:
    """The weakest of the guarantee labels in the order of WEAKEST (exact, sound, statistical, falsification): what a
    bound computed from them inherits."""
    return max(labels, key=WEAKEST.index)


@dataclass(frozen=True)
class SetSpec:
    """The stated choices behind U_x and the fit (the defaults are the committed reports')."""
    ec_max: float = 2.5  # |e4|, |e5| ≤ E_c (m/s, rad/s): a choice, checked against b_c and the runs afterwards
    level: float = 1.0  # e_p in {V60 ≤ level·V60(e_p(0))}
    fit_samples: int = 1000
    fit_seed: int = 0
    ridge: float = 1e-6  # Tikhonov weight on Z in the fit (keeps Z_M from growing without gain)
    eps_samples: int = 100_000
    eps_starts: int = 4
    cert_boxes: int = 1000  # cap of each ε_N certificate (6-D)
    cert_factors: tuple[float, ...] = (2, 4, 8, 16, 32, 64, 128)  # ε̄ = factor·(lower bound) tried, largest first
    grid: int = 4  # splits of e3 (2 of the others) for the Arb enclosures of U_x and Lemma 1
    slack: float = 0.01  # claim (55)–(57) at (1 + slack)·b_c, b_z
    target_bc: float = 0.1  # design direction: b_c below this (m/s)


@dataclass
class Const:
    """One number of the theorem with where it comes from."""
    name: str
    value: float
    method: str
    guarantee: str
    equations: str
    formula: str = ""

    def to_json(self) -> dict:
        """The constant as results.json records it (value to 6 digits, None when not finite)."""
        return {"name": self.name, "value": _round(self.value), "method": self.method, "guarantee": self.guarantee,
                "equations": self.equations, "formula": self.formula}


def _round(v: float, digits: int = 6) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return float(f"{v:.{digits}g}")


# ------------------------------------------------------------------------------ the design's numbers
def design_values(sc: Design) -> dict[str, float]:
    """The parameter values of a scenario's design; refuses (UsageError) a law other than the smooth (21), or true R,
    r that differ from the nominal ones, where (25) and so Theorem 1's constants do not hold."""
    if sc.law not in ("smooth", "smooth-blend"):
        raise UsageError(f"scenario {sc.name!r}: Theorem 1 is stated for the smooth law (21), not {sc.law!r}")
    p = sc.param_values()
    if (p["R"], p["r"]) != (p["R_n"], p["r_n"]):
        raise UsageError(f"scenario {sc.name!r}: the true R, r differ from the nominal ones, so τ̄ reaches the plant "
                         "as B̄B̄ₙ⁻¹τ̄ and (25) does not hold; Theorem 1's constants are not defined for it")
    return p


X_NAMES = ("v_L", "omega", "nu_c1", "nu_c2", "nuc_dot1", "nuc_dot2")
X_SYMS = sp.symbols("x1:7", real=True)
s_d, c_g = sp.symbols("s_D c_g", real=True)  # s_D stands for SincD(e3); c_g for ġ ∈ [−1, 1]
P_SYMS = (e1, e2, e3, v_r, c_g, s_d, e4, e5)


@cache
def _input_map_symbolic():
    """x of (27) (without the leading 1) in the primitives (e1, e2, e3, v_r, ġ, e4, e5): ν_c by (21),
    ν = ν_c − e_c by (24), ν̇_c by (22) with ė_p of (20) at the measured ν and v̇_r = −k5 v_r + ġ."""
    nuc = cl.nu_c()
    nu = nuc - em.velocity_error()
    nucdot = cl.nu_c_dot(em.ep_dot()).xreplace({vL: nu[0], omega: nu[1], vdot_r: -k5 * v_r + c_g})
    return sp.Matrix.vstack(nu, nuc, nucdot)


def input_map(p: dict[str, float]) -> sp.Matrix:
    """x of (27) without its leading 1 (6 entries: ν, ν_c, ν̇_c) in the primitives P_SYMS, at the design's gains k1,
    k2, k3, k5 (exact rationals)."""
    gains = {k: sp.nsimplify(p[str(k)]) for k in (k1, k2, k3, k5)}
    return _input_map_symbolic().xreplace(gains)


def true_f(p: dict[str, float]) -> tuple[sp.Matrix, sp.Matrix]:
    """f(x) of (26) at the true plant, in x = X_SYMS: M̄ν̇_c + V̄_m(ω)ν_c + F̄_visc(ν) (the NN's target),
    and the Coulomb part F̄_C(ν) (bounded by |fc|, counted in d_M)."""
    model = paper_model()
    syms = {str(s): s for s in model.Mbar.free_symbols | model.Vbar.free_symbols}
    true = {syms[k]: sp.nsimplify(p[k]) for k in ("m", "I", "d") if k in syms}
    x = X_SYMS
    Mb, Vb = model.Mbar.xreplace(true), model.Vbar.xreplace(true).xreplace({omega: x[1]})
    nuc, nucdot = sp.Matrix(x[2:4]), sp.Matrix(x[4:6])
    visc = sp.Matrix([sp.nsimplify(p["fv_1"]) * x[0], sp.nsimplify(p["fv_2"]) * x[1]])
    coul = sp.Matrix([sp.nsimplify(p["fc_1"]) * sp.tanh(x[0] / sp.nsimplify(p["v_s"])),
                      sp.nsimplify(p["fc_2"]) * sp.tanh(x[1] / sp.nsimplify(p["v_s"]))])
    return Mb * nucdot + Vb * nuc + visc, coul


# ------------------------------------------------------------------------------ 1. the compact set
@dataclass
class CompactSet:
    """Step 1: the box P of the primitives, the sound box hull U_x of x (27) over it, Lemma 1's c1, c2 (34), the
    level of (60) and the number of Arb boxes."""
    primitives: dict[str, tuple[float, float]]  # the box P of the primitives (s_D: the SincD stand-in)
    U_x: list[tuple[float, float]]  # sound box hull of x over P
    c1: Const
    c2: Const
    level: float
    boxes: int
    c1_sampled: float = 0.0  # sup ‖[1; x0]‖ over seeded samples of P: every valid c1 is at least this
    #: per grid box, the Arb upper ends of |x0_i| and |∂x_i/∂e_c| (Lemma 1 for a net with scaled inputs)
    uppers: list[tuple[list[float], list[float]]] = field(default_factory=list)

    def scaled_lemma1(self, h: Sequence[float]) -> tuple[float, float]:
        """c1, c2 of Lemma 1 (34) for the input x_s = diag(1/h)·x (each entry divided by h_i): sup ‖[1; x0_s]‖ and
        sup ‖∂x_s/∂e_c‖_F over P, from the same Arb enclosures (upper ends divided by h_i, rounded up)."""
        c1sq = c2sq = 0.0
        for u0, uL in self.uppers:
            c1sq = max(c1sq, 1 + sum((a / hi) ** 2 for a, hi in zip(u0, h, strict=True)))
            c2sq = max(c2sq, sum((uL[2 * i] / hi) ** 2 + (uL[2 * i + 1] / hi) ** 2 for i, hi in enumerate(h)))
        return math.sqrt(c1sq) * (1 + 1e-12), math.sqrt(c2sq) * (1 + 1e-12)

    def scaled_consts(self, h: Sequence[float]) -> tuple[Const, Const]:
        """c1, c2 of :meth:`scaled_lemma1` as the constants of a design whose net takes x_s = x/h
        (controller.input_scale), with the guarantees of the unscaled ones (the same enclosures)."""
        c1, c2 = self.scaled_lemma1(h)
        return (Const("c1", c1, f"{self.c1.method}, each |x0_i| upper end divided by h_i", self.c1.guarantee,
                      self.c1.equations, "x0_s = x0/h: (27) at e_c = 0, divided by the design's input scale"),
                Const("c2", c2, f"{self.c2.method}, each |∂x_i/∂e_c| upper end divided by h_i", self.c2.guarantee,
                      self.c2.equations, "∂x_s/∂e_c = diag(1/h)·∂x/∂e_c"))


def primitive_box(sc: Design, p: dict[str, float], spec: SetSpec) -> tuple[dict[str, tuple[float, float]], float]:
    """P: e_p in the box around the level set {V60 ≤ L} with L = level·V60(e_p(0)); |x_r| ≤ max(|x_r(0)|, 1/k5)
    by (23b) with |g| ≤ 1, so |v_r| ≤ k5·x_M + 1 (23a) and v̇_r = −k5v_r + ġ, |ġ| ≤ 1; |SincD(e3)| ≤ |e3|/3."""
    x0, y0, th0 = sc.pose
    c, s = math.cos(th0), math.sin(th0)
    dx, dy = sc.x_r - x0, -y0
    ep0 = (c * dx + s * dy, -s * dx + c * dy, -th0)
    L = spec.level * (p["k2"] / 2 * (ep0[0] ** 2 + ep0[1] ** 2) + ep0[2] ** 2 / 2)
    if L <= 0:
        raise UsageError(f"scenario {sc.name!r}: e_p(0) = 0, the level set of (60) is a point; give a start error")
    a12, a3 = math.sqrt(2 * L / p["k2"]), math.sqrt(2 * L)
    xM = max(abs(sc.x_r), 1 / p["k5"])
    vM = p["k5"] * xM + 1
    E = spec.ec_max
    box = {"e1": (-a12, a12), "e2": (-a12, a12), "e3": (-a3, a3), "v_r": (-vM, vM), "c_g": (-1.0, 1.0),
           "s_D": (-a3 / 3, a3 / 3), "e4": (-E, E), "e5": (-E, E)}
    if sc.law == "smooth-blend":  # ġ = h'(u)(d‖e_p‖/dt)/w·sin t + h·cos t, |h'| ≤ 3/2, |d‖e_p‖/dt| ≤ ‖ė_p‖
        gd = float(f"{1 + 1.5 * ep_rate_bound(p, box, spec) / p['switch_width']:.6g}") * (1 + 1e-6)
        box["c_g"] = (-gd, gd)
    return box, L


def ep_rate_bound(p: dict[str, float], box: dict[str, tuple[float, float]], spec: SetSpec) -> float:
    """An upper bound of ‖ė_p‖ of (59) over the box P (Arb on the grid of :func:`compact_set`): what bounds
    d‖e_p‖/dt in ġ of the smooth switch."""
    gains = {k: sp.nsimplify(p[str(k)]) for k in (k1, k2, k3)}
    rate = em.ep_dot_closed_loop().xreplace(gains)
    P = [box[str(s)] for s in P_SYMS]
    splits = [2, 2, spec.grid, 2, 1, 1, 1, 1]
    worst = 0.0
    for balls in _balls_on_grid(list(rate), P, splits):
        worst = max(worst, math.sqrt(sum(_abs_upper(b) ** 2 for b in balls)))
    return worst


def _grid_boxes(box: list[tuple[float, float]], splits: list[int]):
    edges = [np.linspace(lo, hi, n + 1) for (lo, hi), n in zip(box, splits, strict=True)]
    for idx in itertools.product(*[range(n) for n in splits]):
        yield [(float(edges[i][j]), float(edges[i][j + 1])) for i, j in enumerate(idx)]


def _balls_on_grid(exprs: list[sp.Expr], box: list[tuple[float, float]], splits: list[int]):
    """Arb balls of each expression on every sub-box of a uniform grid (a number is its own ball)."""
    fs = [None if e.is_number else compile_interval(e, P_SYMS) for e in exprs]
    consts = [interval(float(e), float(e)) if e.is_number else None for e in exprs]
    for sub in _grid_boxes(box, splits):
        balls = [interval(a, b) for a, b in sub]
        yield [c if f is None else f(balls) for f, c in zip(fs, consts, strict=True)]


def _abs_upper(b) -> float:
    return float(b.abs_upper())


def _sampled_lemma1(x0: sp.Matrix, Lm: sp.Matrix, box, seed: int, n: int = 20_000) -> tuple[float, float]:
    """sup ‖[1; x0]‖ and sup ‖L‖_F over seeded samples of P (what the sound enclosure is compared with)."""
    names = [s for s in P_SYMS if s != s_d]
    f = sp.lambdify(names, list(x0) + list(Lm), modules=[NUMPY_FUNCS, "numpy"])
    X = sample_box(np.random.default_rng(seed + 2), [box[str(s)] for s in names], n)
    cols = np.column_stack([np.broadcast_to(c, (n,)) for c in f(*X.T)])
    c1 = float(np.sqrt(1 + (cols[:, :6] ** 2).sum(axis=1)).max())
    return c1, float(np.sqrt((cols[:, 6:] ** 2).sum(axis=1)).max())


def compact_set(sc: Design, p: dict[str, float], spec: SetSpec) -> CompactSet:
    """Step 1: the box P of the primitives, the sound box hull U_x of x (27) over P (Arb on a grid, with x = x0 +
    L·e_c) and Lemma 1's c1, c2 (34)."""
    box, L = primitive_box(sc, p, spec)
    P = [box[str(s)] for s in P_SYMS]
    xm = input_map(p).xreplace({SincD(e3): s_d})
    # x = x0 + L·e_c exactly (e_c enters (27) linearly): enclose x0 and L on the grid, e_c ∈ [−E_c, E_c]²
    x0 = xm.xreplace({e4: 0, e5: 0})
    Lm = xm.jacobian([e4, e5])
    splits = [2, 2, spec.grid, 2, 2, 2, 1, 1]  # e3 most: it enters through cos, sin, Sinc
    E = interval(-spec.ec_max, spec.ec_max)
    lo, hi = [math.inf] * 6, [-math.inf] * 6
    c1sq = c2sq = 0.0
    n = 0
    uppers = []
    for balls in _balls_on_grid(list(x0) + list(Lm), P, splits):
        n += 1
        b0, bL = balls[:6], balls[6:]
        for i in range(6):
            xi = b0[i] + bL[2 * i] * E + bL[2 * i + 1] * E
            lo[i], hi[i] = min(lo[i], float(xi.lower())), max(hi[i], float(xi.upper()))
        # Lemma 1 (34): ‖[1; x]‖ ≤ ‖[1; x0]‖ + ‖L‖₂‖e_c‖ ≤ c1 + c2‖e_c‖, with ‖L‖₂ ≤ ‖L‖_F
        c1sq = max(c1sq, 1 + sum(_abs_upper(b) ** 2 for b in b0))
        c2sq = max(c2sq, sum(_abs_upper(b) ** 2 for b in bL))
        uppers.append(([_abs_upper(b) for b in b0], [_abs_upper(b) for b in bL]))
    hull = list(zip(lo, hi, strict=True))
    s1, s2 = _sampled_lemma1(x0.xreplace({s_d: SincD(e3)}), Lm.xreplace({s_d: SincD(e3)}), box, spec.fit_seed)
    c1 = Const("c1", math.sqrt(c1sq), f"Arb enclosure of sup ‖[1; x0]‖ over P on a grid of {n} boxes "
               f"(seeded samples of P reach {s1:.4g})", "sound", "34, 27, 21, 22", "x0 = x of (27) at e_c = 0")
    c2 = Const("c2", math.sqrt(c2sq), f"Arb enclosure of sup ‖∂x/∂e_c‖_F over P on a grid of {n} boxes "
               f"(seeded samples reach {s2:.4g})", "sound", "34, 24, 22, 20",
               "∂x/∂e_c = [−I; 0; −(∂ν_c/∂e_p)(∂ė_p/∂ν)]")
    return CompactSet(box, hull, c1, c2, L, n, s1, uppers)


# ------------------------------------------------------------------------------ 2. ideal weights
def _net(theta: np.ndarray, X: np.ndarray, nh: int):
    W = theta[: (nh + 1) * 2].reshape(nh + 1, 2)
    V = theta[(nh + 1) * 2:].reshape(7, nh)
    Xa = np.hstack([np.ones((len(X), 1)), X])
    Z = Xa @ V
    S = 1 / (1 + np.exp(-Z))
    H = np.hstack([np.ones((len(X), 1)), S])
    return H @ W, W, V, Xa, S, H


@dataclass
class Fit:
    """Step 2: the fitted ideal weights of (12), W ((N_h+1) × 2) and V (7 × N_h), their RMS error on the samples, the
    function evaluations, and Z_M = ‖Z‖_F (Assumption 1)."""
    W: np.ndarray  # (N_h+1) × 2
    V: np.ndarray  # 7 × N_h
    rms: float
    nfev: int
    Z_M: Const

    @property
    def theta(self) -> np.ndarray:
        """W and V flattened into one vector (W, then V, row by row): the layout of Ŵ, V̂ in the closed-loop state."""
        return np.concatenate([self.W.ravel(), self.V.ravel()])


def _f_numpy(p: dict[str, float]):
    f, _ = true_f(p)
    return sp.lambdify(X_SYMS, list(f), modules=["numpy"])


def fit_weights(p: dict[str, float], U_x, nh: int, spec: SetSpec, scale: Sequence[float] | None = None) -> Fit:
    """W, V of (12) by SciPy least squares (Levenberg–Marquardt, analytic Jacobian) on seeded uniform samples of
    U_x, with a small ridge on Z; V starts seeded, W by linear least squares at that V; the weights are rounded to 6
    significant digits (the same net on any CPU). With `scale` h the net's input is x_s = x/h (entrywise) and U_x
    is the box of x_s: the target is f(h·x_s)."""
    rng = np.random.default_rng(spec.fit_seed)
    h_given = scale
    X = sample_box(rng, U_x, spec.fit_samples, 0.1)
    h = np.ones(6) if scale is None else np.asarray(scale, dtype=float)
    F = np.column_stack([np.broadcast_to(v, (len(X),)) for v in _f_numpy(p)(*(X * h).T)])
    half = np.array([(hi - lo) / 2 for lo, hi in U_x])
    mid = np.array([(hi + lo) / 2 for lo, hi in U_x])
    V0 = np.vstack([np.zeros((1, nh)), rng.normal(0, 1, (6, nh)) / half[:, None] / math.sqrt(6)])
    V0[0] = -mid @ V0[1:] + rng.uniform(-1, 1, nh)
    _, _, _, _, _, H = _net(np.concatenate([np.zeros((nh + 1) * 2), V0.ravel()]), X, nh)
    W0 = np.linalg.lstsq(H, F, rcond=None)[0]
    lam = math.sqrt(spec.ridge)
    n = len(X)
    scale = 1 / math.sqrt(n)

    def res(th):
        Y, *_ = _net(th, X, nh)
        return np.concatenate([((Y - F) * scale).ravel(), lam * th])

    def jac(th):
        Y, W, V, Xa, S, H = _net(th, X, nh)
        nw = (nh + 1) * 2
        J = np.zeros((n, 2, len(th)))
        for k in range(2):
            J[:, k, k:nw:2] = H  # ∂y_k/∂W_{jk}
            dS = S * (1 - S) * W[1:, k]  # ∂y_k/∂z_j
            J[:, k, nw:] = (Xa[:, :, None] * dS[:, None, :]).reshape(n, -1)  # ∂y_k/∂V_{ij}
        return np.vstack([J.reshape(2 * n, -1) * scale, lam * np.eye(len(th))])

    sol = least_squares(res, np.concatenate([W0.ravel(), V0.ravel()]), jac=jac, method="lm", max_nfev=60,
                        xtol=1e-10, ftol=1e-10)
    # the fit's trailing digits are the CPU's rounding (BLAS kernels differ between AVX2 and AVX-512): the weights
    # are rounded to 6 significant digits, and everything after (ε_N, Z_M, the report) is of the rounded net
    th = np.array([float(f"{v:.6g}") + 0.0 for v in sol.x])
    Y, W, V, *_ = _net(th, X, nh)
    rms = float(np.sqrt(np.mean(np.sum((Y - F) ** 2, axis=1))))
    zm = float(np.linalg.norm(th))
    return Fit(W.copy(), V.copy(), rms, int(sol.nfev),
               Const("Z_M", zm, f"‖Z‖_F of the fitted ideal weights (SciPy least_squares, {spec.fit_samples} seeded "
                     f"samples of {'U_x' if h_given is None else 'the box of x_s = x/h'}, seed {spec.fit_seed}, "
                     f"ridge {spec.ridge:g})", "exact", "A1, 12",
                     "Z = diag{W, V}, ‖Z‖_F² = ‖W‖_F² + ‖V‖_F²"))


def nn_symbolic(fit: Fit) -> sp.Matrix:
    """The fitted net Wᵀσ(Vᵀ[1; x]) with sigmoid hidden units and a leading 1, as a SymPy 2-vector in X_SYMS."""
    xa = sp.Matrix([1, *X_SYMS])
    z = sp.Matrix(fit.V).T * xa
    h = sp.Matrix([1, *[1 / (1 + sp.exp(-zi)) for zi in z]])
    return sp.Matrix(fit.W).T * h


# ------------------------------------------------------------------------------ 3. ε_N
@dataclass
class EpsResult:
    """Step 3, ε_N of (12) on U_x: the sampled max of ‖f − NN‖, the IPOPT lower bound, the certificate tries (ε̄
    largest first), the value the bounds use, and the sampled max ‖f‖."""
    sampled: float
    lower: Const  # sampling + IPOPT
    search: MaximumSearch  # the IPOPT ascent behind `lower`
    attempts: list[tuple[float, MethodResult]]  # (ε̄, certificate of ‖f − NN‖ < ε̄), largest ε̄ first
    value: Const  # what the bounds use
    f_max: float = 0.0  # max ‖f(x)‖ over the samples of U_x (attained: a lower bound of sup ‖f‖)

    @property
    def cert_seconds(self) -> float:
        """Seconds spent in the ε_N certificates, all tries (measured)."""
        return sum(c.seconds for _, c in self.attempts)


def epsilon_N(p: dict[str, float], U_x, fit: Fit, nh: int, spec: SetSpec,
              scale: Sequence[float] | None = None) -> EpsResult:
    """Step 3: ε_N of (12) on U_x: a lower bound from seeded samples and IPOPT rounds, then the smallest ε̄ =
    factor·(lower bound) the Arb certificate proves (sound), or the lower bound (statistical) when none is. With
    `scale` h the net's input is x/h (a net fitted by :func:`fit_weights` with that scale); U_x stays the box of x
    (where the branch and bound splits the widest side, ν̇_c's, first)."""
    fn = _f_numpy(p)
    rng = np.random.default_rng(spec.fit_seed + 1)
    X = sample_box(rng, U_x, spec.eps_samples)
    hv = np.ones(6) if scale is None else np.asarray(scale, dtype=float)
    F = np.column_stack([np.broadcast_to(v, (len(X),)) for v in fn(*X.T)])
    Y, *_ = _net(fit.theta, X / hv, nh)
    err = np.linalg.norm(Y - F, axis=1)
    order = np.argsort(-err)
    sampled = float(err[order[0]])
    f, _ = true_f(p)
    net = nn_symbolic(fit)
    if scale is not None:
        net = net.xreplace({x: x / sp.Rational(str(hi)) for x, hi in zip(X_SYMS, scale, strict=True)})
    r = f - net
    err2 = sum(v**2 for v in r)
    base = Inequality("t1.eps", ("12",), "‖f(x) − Wᵀσ(Vᵀx)‖ < ε on U_x", X_SYMS, sp.Float(sampled**2) - err2,
                      tuple(U_x), expected=None)
    # IPOPT ascent of ‖f − NN‖ from the worst samples: each end point, written canonically, is a point of U_x whose
    # error Arb encloses, so the best is a lower bound of ε_N; rounded down to 4 digits, the same on any CPU
    search = maximum_search(sp.sqrt(err2), X_SYMS, U_x, [X[i] for i in order[: spec.eps_starts]])
    lower = max(search.value, round_down(sampled, 4))
    lo = Const("ε_N (lower)", lower, f"max of {spec.eps_samples} seeded samples of U_x, then {search.detail}",
               "statistical", "12")
    # sound upper bound: the certificate of ‖f − NN‖ < ε̄ for ε̄ = factor·(lower bound), largest factor first; the
    # smallest ε̄ proved before the first failure (within the box cap) is the bound
    attempts: list[tuple[float, MethodResult]] = []
    proved: tuple[float, MethodResult] | None = None
    for fct in sorted(spec.cert_factors, reverse=True):
        bound = float(f"{fct * lower:.3g}")
        claim = replace(base, id="t1.eps-cert", statement=f"‖f(x) − Wᵀσ(Vᵀx)‖ < {bound:g} on U_x",
                        margin=sp.Rational(bound) ** 2 - err2, expected="holds")
        cert = certificate(claim, max_boxes=spec.cert_boxes)
        attempts.append((bound, cert))
        if cert.verdict != "holds":
            break
        proved = (bound, cert)
    tried = "; ".join(f"ε̄ = {b:g}: {c.verdict} ({c.samples} boxes)" for b, c in attempts)
    if proved is not None:
        bound, cert = proved
        value = Const("ε_N", bound, f"Arb branch and bound (`methods.certificate`, cap {spec.cert_boxes} boxes per "
                      f"try): ‖f − NN‖ < ε̄ proved on U_x for ε̄ = {bound:g} in {cert.samples} boxes; tries, largest "
                      f"first: {tried}", "sound", "12")
    else:
        cert = attempts[-1][1]
        value = Const("ε_N", lower, f"the sampled lower bound: the Arb certificate is undecided on the 6-D U_x even "
                      f"for the largest ε̄ tried ({tried})", "statistical", "12")
    return EpsResult(sampled, lo, search, attempts, value, float(np.linalg.norm(F, axis=1).max()))


# ------------------------------------------------------------------------------ 4.–5. constants and bounds
def d_M(p: dict[str, float]) -> Const:
    """d_M of Assumption 2: sup ‖τ̄_d(t)‖ of the scenario's disturbance plus the Coulomb friction's bound ‖(fc_1,
    fc_2)‖ (exact)."""
    dist = max(abs(p["dist_1"]), abs(p["dist_2"]))  # ‖(a sin ωt, b cos ωt)‖ ≤ max(|a|, |b|), reached
    coul = math.hypot(p["fc_1"], p["fc_2"])  # |fc tanh(·)| < |fc|
    return Const("d_M", dist + coul, "sup_t ‖τ̄_d(t)‖ = max(|dist_1|, |dist_2|) plus ‖(fc_1, fc_2)‖ (Coulomb "
                 "friction, not in the NN's target)", "exact", "A2, 9",
                 f"{dist:g} + √({p['fc_1']:g}² + {p['fc_2']:g}²)")


def lemma_constants(eps: Const, dM: Const, ZM: Const, c1: Const, c2: Const, nh: int) -> dict[str, Const]:
    """Lemmas 2–3 as in Lewis et al. (1996): ‖σ(Vᵀx) − σ(V̂ᵀx)‖ ≤ √N_h (each hidden output in (0, 1), the bias
    entries cancel), ‖σ̂′‖₂ ≤ 1/4 (44), ‖W‖_F, ‖V‖_F ≤ Z_M, ‖W̃‖_F, ‖Ṽ‖_F ≤ ‖Z̃‖_F and Lemma 1's ‖x‖ ≤ c1 + c2‖e_c‖:
    ‖O‖ ≤ c3 + (1/4)‖Z̃‖_F(c1 + c2‖e_c‖) (35), ‖W̃ᵀσ̂′Vᵀx‖ ≤ (1/4)Z_M‖Z̃‖_F(c1 + c2‖e_c‖), so (40) holds with
    C0 = ε_N + d_M + c3Z_M, C1 = c1Z_M/2, C2 = c2Z_M/2."""
    c3 = math.sqrt(nh)
    g = weakest(eps.guarantee, dM.guarantee, ZM.guarantee, IN_P)  # ε_N on U_x, Lemma 1 on P: for the run, in P
    gc = weakest(ZM.guarantee, c1.guarantee, c2.guarantee, IN_P)
    return {
        "c3": Const("c3", c3, "√N_h: the N_h hidden outputs differ by less than 1 each", "exact", "35, 32, 10b",
                    "√N_h"),
        "c4": Const("c4", c1.value / 4, "c1·‖σ̂′‖₂ with ‖σ̂′‖₂ ≤ 1/4", gc, "35, 44, 34", "c1/4"),
        "c5": Const("c5", c2.value / 4, "c2·‖σ̂′‖₂", gc, "35, 44, 34", "c2/4"),
        "C0": Const("C0", eps.value + dM.value + c3 * ZM.value, "Lemma 3", g, "40, 39, 12, A2",
                    f"ε_N + d_M + c3·Z_M = {eps.value:.4g} + {dM.value:.4g} + {c3:.4g}·{ZM.value:.4g}"),
        "C1": Const("C1", c1.value * ZM.value / 2, "Lemma 3: (1/4)Z_M c1 from W̃ᵀσ̂′Vᵀx and from WᵀO", gc, "40, 39",
                    f"c1·Z_M/2 = {c1.value:.4g}·{ZM.value:.4g}/2"),
        "C2": Const("C2", c2.value * ZM.value / 2, "Lemma 3: (1/4)Z_M c2, twice", gc, "40, 39",
                    f"c2·Z_M/2 = {c2.value:.4g}·{ZM.value:.4g}/2"),
    }


def bounds(K: Const, kap: float, C0: Const, C1: Const, ZM: Const, p: dict[str, float]) -> dict[str, Const]:
    """Step 5: C3 and the ultimate bounds b_c (56), b_z (57) at these constants, b13/‖e_c‖ of (67) at the gains and
    b13 at ‖e_c‖ = b_c, each with the weakest guarantee of its inputs."""
    sub = {ly.K4min: K.value, ly.C0: C0.value, ly.C1: C1.value, kappa: kap, Z_M: ZM.value}
    g = weakest(C0.guarantee, C1.guarantee, ZM.guarantee)
    C3 = float(ly.C3().xreplace(sub))
    bc = float(ly.b_c().xreplace(sub))
    bz = float(ly.b_z().xreplace(sub))
    gains = {k1: p["k1"], k2: p["k2"], k3: p["k3"]}
    b13_per = float(ly.b13().xreplace(gains).xreplace({ly.r_c: 1}))
    return {
        "C3": Const("C3", C3, "(56)", g, "56", f"(Z_M + C1/κ)/2 = ({ZM.value:.4g} + {C1.value:.4g}/{kap:g})/2"),
        "b_c": Const("b_c", bc, "(56): the radius in ‖e_c‖ of the region where V̇ < 0 may fail (not an ultimate "
                     "bound: see the level-set bounds)", g, "56",
                     f"(κC3² + C0)/K4min = ({kap:g}·{C3:.4g}² + {C0.value:.4g})/{K.value:g}"),
        "b_z": Const("b_z", bz, "(57): the radius in ‖Z̃‖_F of the region where V̇ < 0 may fail (not an ultimate "
                     "bound)", g, "57",
                     f"C3 + √(C3² + C0/κ) = {C3:.4g} + √({C3:.4g}² + {C0.value:.4g}/{kap:g})"),
        "b13/‖e_c‖": Const("b13/‖e_c‖", b13_per, "(67) with the Q, P read off (62)–(63)", "exact", "63, 67",
                           f"‖P‖₂/λ_min(Q) = {float(ly.norm2_P().xreplace(gains)):g}/"
                           f"{float(ly.lambda_min_Q().xreplace(gains)):g}"),
        "b13": Const("b13", b13_per * bc, "(67) at ‖e_c‖ = b_c", g, "67, 56", f"{b13_per:.4g}·b_c"),
    }


def separate_norm_constants(eps: float, dM: float, W_M: float, V_M: float, c1: float, c2: float,
                            nh: int) -> dict[str, float]:
    """C0, C1, C2 of (40) with separate bounds ‖W‖_F ≤ W_M, ‖V‖_F ≤ V_M (Assumption 1's first form) instead of one
    Z_M: ‖W̃ᵀσ̂′Vᵀx‖ ≤ (1/4)V_M‖Z̃‖_F(c1 + c2‖e_c‖) and ‖WᵀO‖ ≤ W_M(c3 + (1/4)‖Z̃‖_F(c1 + c2‖e_c‖)), so
    C0 = ε_N + d_M + c3W_M, C1 = c1(W_M + V_M)/4, C2 = c2(W_M + V_M)/4."""
    return {"C0": eps + dM + math.sqrt(nh) * W_M, "C1": c1 * (W_M + V_M) / 4, "C2": c2 * (W_M + V_M) / 4}


def b_c_of(K: float, kap: float, C0: float, C1: float, ZM: float) -> float:
    """(56) at these constants: (κC3² + C0)/K4min with C3 = (Z_M + C1/κ)/2."""
    C3 = (ZM + C1 / kap) / 2
    return (kap * C3**2 + C0) / K


def inertia_eigenvalues(p: dict[str, float]) -> tuple[float, float]:
    """Sound bounds (λ_min lower, λ_max upper) of the eigenvalues of M̄ of (9) at the true plant, by Arb: M̄ of the
    paper's base is a constant 2 × 2 matrix (no state in it; a state-dependent M̄ is refused)."""
    import flint

    model = paper_model()
    syms = {str(x): x for x in model.Mbar.free_symbols}
    M = model.Mbar.xreplace({syms[k]: sp.nsimplify(p[k]) for k in ("m", "I", "d") if k in syms})
    if M.free_symbols or M.shape != (2, 2):
        raise UsageError("Theorem 1's ultimate bounds need M̄ constant and 2 × 2 (the paper's base)")
    a, b, c = (flint.arb(int(sp.Rational(v).p)) / int(sp.Rational(v).q) for v in (M[0, 0], M[0, 1], M[1, 1]))
    mid, rad = (a + c) / 2, (((a - c) / 2) ** 2 + b**2).sqrt()
    lo, hi = mid - rad, mid + rad
    return math.nextafter(float(lo.lower()), -math.inf), math.nextafter(float(hi.upper()), math.inf)


def ultimate_bounds(bnds: dict[str, Const], p: dict[str, float]) -> dict[str, Const]:
    """The ultimate bounds of ‖e_c‖ and ‖Z̃‖_F from the level sets of V1 (46): V̇1 ≤ (51) < 0 outside B = {‖e_c‖ ≤
    b_c, ‖Z̃‖_F ≤ b_z}, and λ_min‖e_c‖² + ‖Z̃‖²/f_max ≤ 2V1 ≤ λ_max‖e_c‖² + ‖Z̃‖²/f_min (λ of M̄, F = nn_F·I, G =
    nn_G·I), so the solutions end in {2V1 ≤ λ_max b_c² + b_z²/f_min}: ‖e_c‖ ≤ √((λ_max b_c² + b_z²/f_min)/λ_min) —
    at least √(λ_max/λ_min)·b_c — and ‖Z̃‖_F ≤ √(f_max(λ_max b_c² + b_z²/f_min))."""
    lmin, lmax = inertia_eigenvalues(p)
    fmin, fmax = min(p["nn_F"], p["nn_G"]), max(p["nn_F"], p["nn_G"])
    bc, bz = bnds["b_c"].value, bnds["b_z"].value
    g = weakest(bnds["b_c"].guarantee, bnds["b_z"].guarantee, "sound")
    level = (lmax * bc**2 + bz**2 / fmin) * (1 + 1e-12)  # rounded up: the floats' rounding is far below this
    lam = f"λ(M̄) ∈ [{lmin:.6g}, {lmax:.6g}] (Arb), f = nn_F, nn_G ∈ [{fmin:g}, {fmax:g}]"
    floor = math.sqrt(lmax / lmin) * bc
    return {
        "b_c floor": Const("√(λmax/λmin)·b_c", floor,
                           f"the least ultimate bound of ‖e_c‖ a level set of V1 through B gives; {lam}", g,
                           "46, 56", f"√({lmax:.4g}/{lmin:.4g})·b_c"),
        "e_c ultimate": Const("‖e_c‖ ultimate", max(math.sqrt(level / lmin), floor),
                              f"level set of V1 (46) through B = {{‖e_c‖ ≤ b_c, ‖Z̃‖_F ≤ b_z}}; {lam}", g,
                              "46, 51, 56, 57",
                              "√((λmax b_c² + b_z²/f_min)/λmin)"),
        "Z ultimate": Const("‖Z̃‖_F ultimate", math.sqrt(fmax * level),
                            f"level set of V1 (46) through B; {lam}", g, "46, 51, 56, 57",
                            "√(f_max(λmax b_c² + b_z²/f_min))"),
    }


u_c, u_z = sp.symbols("u_c u_z", nonnegative=True)


def claim_55_57_scaled(consts: dict[str, float], slack: float) -> Inequality:
    """`lyapunov_claims.claim_55_57` in the scaled variables u_c = ‖e_c‖/b_c, u_z = ‖Z̃‖_F/b_z and with its margin
    divided by κC3² + C0 (exact binary rationals: the same claim, a bijection of its box), so that the branch and
    bound splits the box evenly however large b_c and b_z are (it splits the widest side first)."""
    base = claim_55_57(consts, slack)
    (_, hi_c), (_, hi_z) = base.domain
    sc_c, sc_z = sp.Rational(hi_c / 10), sp.Rational(hi_z / 3)
    sub = {ly.r_c: sc_c * u_c, ly.z: sc_z * u_z}
    norm = sp.Rational(consts["kappa"] * float(ly.C3().xreplace(
        {Z_M: consts["Z_M"], ly.C1: consts["C1"], kappa: consts["kappa"]})) ** 2 + consts["C0"])
    return replace(base, variables=(u_c, u_z), margin=sp.expand(base.margin.xreplace(sub) / norm),
                   premise=base.premise.xreplace(sub), domain=((0.0, 10.0), (0.0, 3.0)),
                   expected="holds",
                   statement=base.statement + " (in u_c = ‖e_c‖/b_c, u_z = ‖Z̃‖_F/b_z, margin ÷ (κC3² + C0))")


@dataclass
class Alternative:
    """b_c of (56) for another choice than the paper's, beside it: the net (its inputs as the paper's or scaled to
    U_x) and the norm of Assumption 1 (one Z_M, or W_M and V_M)."""
    label: str
    c1: float
    c2: float
    W_M: float
    V_M: float
    Z_M: float
    eps_N: float
    eps_guarantee: str
    C0: float
    C1: float
    C2: float
    b_c: float

    def to_json(self) -> dict:
        """The alternative as results.json records it (6 digits)."""
        return {k: (_round(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def scaled_fit_box(U_x, h: Sequence[float]) -> list[tuple[float, float]]:
    """Where a net with input x_s = x/h is fitted (:func:`fit_weights`): [−1, 1]⁶, widened per entry to cover U_x/h
    (so exactly [−1, 1]⁶ for h = :func:`input_scale_of` of U_x, which maps U_x into it)."""
    out = []
    for (lo, hi), hi_ in zip(U_x, h, strict=True):
        m = max(1.0, max(abs(lo), abs(hi)) / hi_)
        out.append((-m, m))
    return out


def input_scale_of(U_x) -> list[float]:
    """The scale h that maps U_x into [−1, 1]⁶: each entry's max(|lo|, |hi|), rounded up to 4 significant digits
    (a canonical number, the same on any CPU)."""
    out = []
    for lo, hi in U_x:
        v = max(abs(lo), abs(hi))
        r = float(f"{v:.4g}")
        out.append(r if r >= v else float(f"{v * (1 + 1e-3):.4g}"))  # 4 digits lose < 5e-4 of v·1.001
    return out


def alternatives(p: dict[str, float], cset: CompactSet, fit: Fit, eps: EpsResult, nh: int, spec: SetSpec,
                 K: float, kap: float, dM: float, scale: Sequence[float] | None = None
                 ) -> tuple[list[Alternative], list[float], Fit, EpsResult]:
    """b_c beside the paper's choice: the same net with separate W and V norms; a net fitted on the inputs scaled to
    U_x (x_s = x/h, :func:`input_scale_of`), with one Z_M and with separate norms. Returns the rows, h, and the
    scaled net's fit and ε_N. For a design with its own input scale h (`scale`; `fit`, `eps` are then its scaled
    net's), the scaled rows are the design's own and the paper's rows are of a net fitted on the unscaled inputs
    (as §2–3 fit one)."""
    if scale is not None:
        h = list(scale)
        pfit = fit_weights(p, cset.U_x, nh, spec)
        peps = epsilon_N(p, cset.U_x, pfit, nh, spec)
        c1s, c2s = cset.scaled_lemma1(h)
        nets = (("paper's inputs", (cset.c1.value, cset.c2.value), pfit, peps),
                ("the design's inputs x/h", (c1s, c2s), fit, eps))
        return _rows(nets, nh, K, kap, dM), h, fit, eps
    h = input_scale_of(cset.U_x)
    sfit = fit_weights(p, scaled_fit_box(cset.U_x, h), nh, spec, scale=h)
    # the certificate tries only the factor that proved the paper's net (cheaper; its ε̄ is sound, maybe not least)
    proved = [f for f in spec.cert_factors if eps.value.guarantee == "sound"
              and float(f"{f * eps.lower.value:.3g}") == eps.value.value]
    seps = epsilon_N(p, cset.U_x, sfit, nh, replace(spec, cert_factors=tuple(proved[:1]) or spec.cert_factors),
                     scale=h)
    if proved and seps.value.guarantee != "sound":  # not proved at that factor: the whole ladder of §3
        seps = epsilon_N(p, cset.U_x, sfit, nh, spec, scale=h)
    c1s, c2s = cset.scaled_lemma1(h)
    nets = (("paper's inputs", (cset.c1.value, cset.c2.value), fit, eps), ("inputs scaled to U_x", (c1s, c2s), sfit,
                                                                             seps))
    return _rows(nets, nh, K, kap, dM), h, sfit, seps


def _rows(nets, nh: int, K: float, kap: float, dM: float) -> list[Alternative]:
    """The rows of :func:`alternatives`: per net (label, (c1, c2), fit, ε_N), one Z_M and W_M, V_M."""
    rows = []
    for label, (c1, c2), f, e in nets:
        W_M, V_M, ZM = float(np.linalg.norm(f.W)), float(np.linalg.norm(f.V)), f.Z_M.value
        ev = e.value.value
        one = {"C0": ev + dM + math.sqrt(nh) * ZM, "C1": c1 * ZM / 2, "C2": c2 * ZM / 2}
        sep = separate_norm_constants(ev, dM, W_M, V_M, c1, c2, nh)
        for norms, k in (("one Z_M", one), ("W_M and V_M", sep)):
            rows.append(Alternative(f"{label}, {norms}", c1, c2, W_M, V_M, ZM, ev, e.value.guarantee, k["C0"],
                                    k["C1"], k["C2"], b_c_of(K, kap, k["C0"], k["C1"], ZM)))
    return rows


def dominating(bc_terms: dict[str, float]) -> str:
    """The name of the largest of `bc_terms` (term name -> value)."""
    return max(bc_terms, key=bc_terms.get)


# ------------------------------------------------------------------------------ 6. against the run
def run_inputs(sc: Design, p: dict[str, float], tr: Trajectory) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """x of (27) along the run (ν from the state, ν_c from the outputs, ν̇_c from (22) at the logged e_p, v_r), and
    the primitives of P along it."""
    ep = tr.out["e_p"]
    xr = tr.X[:, 5]
    if sc.law == "smooth-blend":  # g = h(u) sin t, ġ = h'(u)(d‖e_p‖/dt)/w·sin t + h(u) cos t
        n, w = np.linalg.norm(ep, axis=1), p["switch_width"]
        u = np.clip((n - p["eps"] + w) / w, 0.0, 1.0)
        hu, dh = 3 * u**2 - 2 * u**3, 6 * u - 6 * u**2
        g = hu * np.sin(tr.t)
        vr = -p["k5"] * xr + g
        rate = sp.lambdify((e1, e2, e3, vL, omega, v_r), list(em.ep_dot()), modules=[NUMPY_FUNCS, "numpy"])
        epd = np.column_stack([np.broadcast_to(c, (len(tr.t),)) for c in
                               rate(ep[:, 0], ep[:, 1], ep[:, 2], tr.X[:, 3], tr.X[:, 4], vr)])
        ndot = np.where(dh > 0, np.sum(ep * epd, axis=1) / np.maximum(n, 1e-300), 0.0)
        gd = dh * ndot / w * np.sin(tr.t) + hu * np.cos(tr.t)
    else:
        on = np.linalg.norm(ep, axis=1) >= p["eps"] if p["eps"] > 0 else np.ones(len(tr.t), bool)
        g = np.where(on, np.sin(tr.t), 0.0)
        gd = np.where(on, np.cos(tr.t), 0.0)
        vr = -p["k5"] * xr + g
    ec = tr.out["e_c"]
    f = sp.lambdify(P_SYMS[:5] + P_SYMS[6:], list(input_map(p)), modules=[NUMPY_FUNCS, "numpy"])
    cols = f(ep[:, 0], ep[:, 1], ep[:, 2], vr, gd, ec[:, 0], ec[:, 1])
    prims = {"e1": ep[:, 0], "e2": ep[:, 1], "e3": ep[:, 2], "v_r": vr, "c_g": gd,
             "s_D": NUMPY_FUNCS["SincD"](ep[:, 2]), "e4": ec[:, 0], "e5": ec[:, 1]}
    return np.column_stack([np.broadcast_to(c, (len(tr.t),)) for c in cols]), prims


def switch_jumps(sc: Design, p: dict[str, float], tr: Trajectory) -> dict:
    """The jumps of e_c and ν_c per logged step of the run at the switches of (23c)'s g (a step where g's branch
    changes) and elsewhere (the largest ‖Δe_c‖, ‖Δν_c‖ of each): Assumption 3's smooth ν_c measured. With the smooth
    switch there is no switch, and only `elsewhere` is given."""
    ep, ec, nuc = tr.out["e_p"], tr.out["e_c"], tr.out["nu_c"]
    dec = np.linalg.norm(np.diff(ec, axis=0), axis=1)
    dnu = np.linalg.norm(np.diff(nuc, axis=0), axis=1)
    if sc.law == "smooth" and p["eps"] > 0:
        on = np.linalg.norm(ep, axis=1) >= p["eps"]
        at = on[1:] != on[:-1]
    else:
        at = np.zeros(len(dec), bool)
    out = {"log_dt": _round(float(tr.t[1] - tr.t[0])), "switches": int(at.sum()),
           "first_switch_t": _round(float(tr.t[1:][at][0])) if at.any() else None,
           "last_switch_t": _round(float(tr.t[1:][at][-1])) if at.any() else None,
           "max_jump_ec_at_switch": _round(float(dec[at].max())) if at.any() else None,
           "max_jump_nuc_at_switch": _round(float(dnu[at].max())) if at.any() else None,
           "max_jump_ec_elsewhere": _round(float(dec[~at].max())),
           "max_jump_nuc_elsewhere": _round(float(dnu[~at].max()))}
    return out


def _stays_after(t: np.ndarray, inside: np.ndarray) -> float | None:
    if not inside[-1]:
        return None
    out = np.where(~inside)[0]
    return float(t[out[-1] + 1]) if len(out) else 0.0


def against_run(tr: Trajectory, fit: Fit, nh: int, bc: float, bz: float, b13_per: float,
                ultimate: dict[str, Const] | None = None) -> dict:
    """The bounds held against the run: ‖e_c‖ vs b_c, ‖Z̃‖_F vs b_z (Z̃ = Ẑ − fitted Z), ‖e13‖ vs b13(‖e_c(t)‖), and
    ‖e_c‖, ‖Z̃‖_F vs the ultimate bounds of V1's level sets (`ultimate`); per row the max, the fraction inside, the
    time it stays inside from; and the series."""
    ecn = np.linalg.norm(tr.out["e_c"], axis=1)
    nw = (nh + 1) * 2
    Zhat = tr.X[:, 6:6 + nw + 7 * nh]
    zt = np.linalg.norm(Zhat - fit.theta[None, :], axis=1)
    e13 = np.linalg.norm(tr.out["e_p"][:, [0, 2]], axis=1)
    b13t = b13_per * ecn
    rows = {}
    cmp = [("‖e_c‖ vs b_c", ecn, np.full_like(ecn, bc)), ("‖Z̃‖_F vs b_z", zt, np.full_like(zt, bz)),
           ("‖e13‖ vs b13(‖e_c(t)‖)", e13, b13t)]
    if ultimate is not None:
        cmp += [("‖e_c‖ vs its ultimate bound", ecn, np.full_like(ecn, ultimate["e_c ultimate"].value)),
                ("‖Z̃‖_F vs its ultimate bound", zt, np.full_like(zt, ultimate["Z ultimate"].value))]
    for name, actual, bound in cmp:
        inside = actual <= bound
        ratio = np.where(bound > 0, actual / np.where(bound > 0, bound, 1), np.nan)  # where the bound is 0: none
        half = tr.t >= tr.t[-1] / 2
        rows[name] = {"max_actual": _round(float(actual.max())), "stays_inside_after": _stays_after(tr.t, inside),
                      "fraction_inside": _round(float(inside.mean()), 4),
                      "max_ratio": _round(float(np.nanmax(ratio))),
                      "max_ratio_second_half": _round(float(np.nanmax(ratio[half])))}
    return {"rows": rows, "max_abs_ec": [_round(float(v)) for v in np.abs(tr.out["e_c"]).max(axis=0)],
            "series": {"t": tr.t, "ec": ecn, "zt": zt, "e13": e13, "b13": b13t}}


# ------------------------------------------------------------------------------ the whole theorem
@dataclass
class Theorem1Result:
    """Everything `nnstab theorem` reports for one design: set, fit, ε_N, constants, bounds, the certificate of
    (55)–(57), the findings, and the run and design direction (None without the simulation)."""
    scenario: Design
    spec: SetSpec
    values: dict[str, float]
    cset: CompactSet
    envelope: list[tuple[float, float]]
    fit: Fit
    eps: EpsResult
    constants: dict[str, Const]
    bounds: dict[str, Const]
    claim: MethodResult | None
    findings: list[str]
    run: dict | None
    design: dict | None
    seconds: dict[str, float] = field(default_factory=dict)  # measured, printed, never committed
    alternatives: list[Alternative] = field(default_factory=list)  # b_c beside the paper's choice
    input_scale: list[float] = field(default_factory=list)  # h of the scaled-input net (x_s = x/h)
    scaled_eps: EpsResult | None = None  # ε_N of the scaled-input net


def constants(sc: Design, spec: SetSpec = SetSpec(), seconds: dict | None = None):
    """Steps 1–5 without the simulation: the set, the fit, ε_N and the constants (fast enough for tests)."""
    seconds = {} if seconds is None else seconds
    p = design_values(sc)
    nh = sc.n_hidden
    t0 = time.perf_counter()
    cset = compact_set(sc, p, spec)
    seconds["set"] = time.perf_counter() - t0
    h = sc.input_scale  # the design's net takes x/h (controller.input_scale), the paper's x
    t0 = time.perf_counter()
    fit = fit_weights(p, cset.U_x if h is None else scaled_fit_box(cset.U_x, h), nh, spec, scale=h)
    seconds["fit"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    eps = epsilon_N(p, cset.U_x, fit, nh, spec, scale=h)
    seconds["eps_lower"] = eps.search.seconds
    seconds["eps_certificate"] = eps.cert_seconds
    seconds["eps"] = time.perf_counter() - t0
    dM = d_M(p)
    K = Const("K4min", min(p["k4_1"], p["k4_2"]), "smallest singular value of K4 = diag(k4_1, k4_2)", "exact", "51, A5")
    kap = Const("κ", p["kappa"], "the design's e-modification gain", "exact", "43")
    c1, c2 = (cset.c1, cset.c2) if h is None else cset.scaled_consts(h)
    consts = {"c1": c1, "c2": c2, "Z_M": fit.Z_M, "ε_N": eps.value, "d_M": dM, "K4min": K, "κ": kap}
    consts |= lemma_constants(eps.value, dM, fit.Z_M, c1, c2, nh)
    bnds = bounds(K, p["kappa"], consts["C0"], consts["C1"], fit.Z_M, p)
    bnds |= {c.name: c for c in ultimate_bounds(bnds, p).values()}
    return p, cset, fit, eps, consts, bnds


def theorem1(sc: Design, spec: SetSpec = SetSpec(), simulate_run: bool = True) -> Theorem1Result:
    """Theorem 1 in numbers for a scenario: the constants of steps 1–5, the certificate of (55)–(57) at them, the
    findings, and with `simulate_run` the run against the bounds and the design direction."""
    seconds: dict[str, float] = {}
    p, cset, fit, eps, consts, bnds = constants(sc, spec, seconds)
    nh = sc.n_hidden
    K, kap, ZM, C0, C1, C2 = (consts[k].value for k in ("K4min", "κ", "Z_M", "C0", "C1", "C2"))
    bc, bz, b13_per = bnds["b_c"].value, bnds["b_z"].value, bnds["b13/‖e_c‖"].value
    t0 = time.perf_counter()
    cres = certificate(claim_55_57_scaled({"K4min": K, "C0": C0, "C1": C1, "kappa": kap, "Z_M": ZM}, spec.slack))
    seconds["claim_55_57"] = time.perf_counter() - t0
    findings = _findings(p, consts, bnds, cset, spec)
    t0 = time.perf_counter()
    alts, h, _, seps = alternatives(p, cset, fit, eps, nh, spec, K, kap, consts["d_M"].value, sc.input_scale)
    seconds["alternatives"] = time.perf_counter() - t0
    findings.append(_structural_finding(eps, cset, consts, nh, alts, spec))
    ult = {k: bnds[c.name] for k, c in ultimate_bounds(bnds, p).items()}
    env, run, design = None, None, None
    if simulate_run:
        t0 = time.perf_counter()
        tr = simulate(sc, "nn")
        xs, prims = run_inputs(sc, p, tr)
        env = [(float(a), float(b)) for a, b in zip(xs.min(axis=0), xs.max(axis=0), strict=True)]
        run = against_run(tr, fit, nh, bc, bz, b13_per, ult)
        run["jumps"] = switch_jumps(sc, p, tr)
        run["primitives"] = {k: (float(v.min()), float(v.max())) for k, v in prims.items()}
        run["max_ec"] = float(run["series"]["ec"].max())
        seconds["run"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        design = design_direction(sc, consts, bnds, spec)
        seconds["design"] = time.perf_counter() - t0
    return Theorem1Result(sc, spec, p, cset, env or [], fit, eps, consts, bnds, cres, findings, run, design, seconds,
                          alts, h, seps)


def structural_floor(f_max: float, eps: float, c1_min: float, nh: int, kap: float, K: float) -> tuple[float, float]:
    """For any weights with ‖f − Wᵀσ(Vᵀx)‖ ≤ ε on U_x: at a point x* with ‖f(x*)‖ = f_max, ‖W‖_F·√(N_h+1) ≥
    ‖Wᵀσ‖ ≥ f_max − ε (‖σ‖ ≤ √(N_h+1) with the leading 1), so Z_M ≥ (f_max − ε)/√(N_h+1); with Lemma 3's
    C1 = c1·Z_M/2 and c1 ≥ c1_min, (56) gives b_c ≥ κC3²/K4min ≥ C1²/(4κK4min). Returns (Z_M floor, b_c floor)."""
    zm = max(f_max - eps, 0.0) / math.sqrt(nh + 1)
    return zm, (c1_min * zm / 2) ** 2 / (4 * kap * K)


def _structural_finding(eps: EpsResult, cset: CompactSet, consts: dict[str, Const], nh: int,
                        alts: list[Alternative], spec: SetSpec) -> str:
    kap, K = consts["κ"].value, consts["K4min"].value
    parts = []
    for div in (10, 2):
        zm, floor = structural_floor(eps.f_max, eps.f_max / div, cset.c1_sampled, nh, kap, K)
        parts.append(f"at ε = ‖f‖/{div} = {eps.f_max / div:.4g}: Z_M ≥ {zm:.4g}, b_c ≥ {floor:.4g}")
    base = alts[0].b_c
    beside = "; ".join(f"{a.label}: b_c = {a.b_c:.4g} ({base / a.b_c:.3g}× smaller)" for a in alts[1:])
    still = all(a.b_c >= spec.ec_max for a in alts)
    return ("what is structural: for the paper's choices (the net's inputs unscaled, one Z_M for W and V), no fit "
            f"helps: ‖f‖ reaches {eps.f_max:.4g} on U_x (a sample), so any weights within ε of f on U_x have "
            f"Z_M ≥ (‖f‖ − ε)/√(N_h+1), and with any valid c1 (≥ {cset.c1_sampled:.4g}, sampled) Lemma 3's "
            f"C1 = c1·Z_M/2 gives b_c ≥ C1²/(4κK4min): " + "; ".join(parts) + ". What is not: the choices "
            f"themselves; beside the paper's b_c = {base:.4g} (this table's recomputation): {beside}"
            + (f"; still ≥ E_c = {spec.ec_max:g} at K4min = {K:g}, so vacuous, but not by structure" if still
               else f"; below E_c = {spec.ec_max:g} for some choice"))


def _findings(p, consts, bnds, cset: CompactSet, spec: SetSpec) -> list[str]:
    out = []
    K, kap, ZM = consts["K4min"].value, consts["κ"].value, consts["Z_M"].value
    C0, C1, C2 = consts["C0"].value, consts["C1"].value, consts["C2"].value
    C3 = bnds["C3"].value
    bc, bz = bnds["b_c"].value, bnds["b_z"].value
    terms = {"κ·(Z_M/2)²/K4min": kap * (ZM / 2) ** 2 / K, "κ·(C1/(2κ))²/K4min": C1**2 / (4 * kap) / K,
             "cross term Z_M·C1/(2K4min)": ZM * C1 / 2 / K, "C0/K4min": C0 / K}
    dom = dominating(terms)
    c0_terms = {"ε_N": consts["ε_N"].value, "d_M": consts["d_M"].value, "c3·Z_M": consts["c3"].value * ZM}
    if bc >= spec.ec_max:
        out.append(f"b_c = {bc:.4g} ≥ E_c = {spec.ec_max:g}, the bound on ‖e_c‖ that U_x was built with: the bound is "
                   f"vacuous on this set (the argument does not close); dominating term of b_c: {dom} = "
                   f"{terms[dom]:.4g} (C3 = {C3:.4g}, C1/κ = {C1 / kap:.4g}); of C0: {dominating(c0_terms)}")
    else:
        out.append(f"b_c = {bc:.4g} < E_c = {spec.ec_max:g}: the bound closes on the set; largest term {dom}")
    out.append(f"b_z = {bz:.4g} against ‖Z‖_F = Z_M = {ZM:.4g} of the fitted weights: "
               + ("vacuous (larger than the distance from Ẑ = 0 to Z by a factor "
                  f"{bz / ZM:.3g})" if bz > ZM else "below Z_M"))
    if p["K_z"] <= C2:
        out.append(f"(42) K_z > C2 fails: the design's K_z = {p['K_z']:g}, C2 = {C2:.4g}; Theorem 1's hypothesis "
                   "is not met by the design, so its conclusion is not guaranteed for the simulated run")
    if p["Z_M"] < ZM:
        out.append(f"the design's Z_M = {p['Z_M']:g} in (41) is below ‖Z‖_F = {ZM:.4g} of the fitted ideal weights "
                   "(Assumption 1 asks Z_M ≥ ‖Z‖_F)")
    return out


# ------------------------------------------------------------------------------ 7. design direction
def design_direction(sc: Design, consts: dict[str, Const], bnds: dict[str, Const], spec: SetSpec) -> dict:
    """(56) in K4min and κ: κC3² = (κZ_M² + 2Z_MC1 + C1²/κ)/4 is least at κ* = C1/Z_M, where it is Z_M·C1;
    so b_c < target needs K4min > (κC3² + C0)/target at the design's κ, and > (Z_MC1 + C0)/target at κ*."""
    ZM, C0, C1, C2, kap = (consts[k].value for k in ("Z_M", "C0", "C1", "C2", "κ"))
    target = spec.target_bc
    k_star = C1 / ZM
    K_design_kappa = (kap * bnds["C3"].value ** 2 + C0) / target
    K_best = (ZM * C1 + C0) / target
    out = {"target_b_c": target, "kappa_star": _round(k_star), "K4min_at_design_kappa": _round(K_design_kappa),
           "K4min_at_kappa_star": _round(K_best), "K_z_needed": _round(C2),
           "formula": "κ* = C1/Z_M; K4min > (Z_M·C1 + C0)/target (56)"}
    # a simulation at that gain: RK4 with dt·(K4min + K_z(‖Ẑ‖ + Z_M))/min(m, I) ≤ 1, horizon 1 s, within 50 000 steps
    p = sc.param_values()
    stiff = (K_best + C2 * 1.01 * (2 * ZM)) / min(p["m"], p["I"] + p["d"] ** 2 * p["m"])
    dt = min(sc.dt, 1.0 / stiff)
    horizon = 1.0
    steps = horizon / dt
    if steps > 50_000:
        out["simulation"] = {"done": False, "reason": f"the gain needs dt ≤ {dt:.3g} s for RK4 (stiffness "
                             f"{stiff:.3g} 1/s), {steps:.3g} steps for 1 s: beyond the 50 000-step budget"}
    else:
        from dataclasses import replace as dc_replace
        params = dict(sc.params) | {"k4_1": K_best, "k4_2": K_best, "kappa": k_star, "K_z": 1.01 * C2, "Z_M": ZM}
        s2 = dc_replace(sc, params=params, horizon=horizon, dt=dt, log_every=max(1, int(round(0.01 / dt))))
        tr = simulate(s2, "nn")
        ecn = np.linalg.norm(tr.out["e_c"], axis=1)
        out["simulation"] = {"done": True, "dt": _round(dt), "horizon": horizon, "max_ec": _round(float(ecn.max())),
                             "final_ec": _round(float(ecn[-1])),
                             "finite": bool(np.isfinite(tr.X).all())}
    return out
