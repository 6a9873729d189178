"""The closed loop of Fig. 3 as one SymPy vector field, assembled from the derived pieces.

State (98 for N_h = 10): pose q (3), ν = [v_L, ω] (2), reference cart x_r (1), Ŵ ((N_h+1)×2,
row-major), V̂ (7×N_h, row-major).  The plant is the derived reduced model (9) with the true
parameters plus what the controller does not know: friction F̄(ν) and a disturbance τ̄_d(t).
Which torque terms are on is set by parameters, so the NN controller and the baselines share
one step function:

    τ̄ = c_nn·f̂ + c_or·f(x) + c_ff·(M̄ν̇_c + V̄_mν_c)_nominal + c_fb·K4e_c − c_rob·γ   (36), (41), (26)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache, cached_property

import sympy as sp

from ..cache import key as cache_key
from ..cache import memo, on_disk
from ..errors import UsageError
from ..model import chained_form as cf
from ..model import control_laws as cl
from ..model import error_model as em
from ..model import neural_net as nn
from ..model import path_following as pf
from ..model import tracking as tk
from ..model.dynamics import ReducedModel, derive
from ..model.kinematics import paper_model, pose, time_derivative
from ..model.lyapunov import V as lyapunov_V
from ..model.platforms import BUILTIN, Platform, get_platform
from ..model.references import Reference
from ..model.staging import Stages
from ..model.symbols import Z_M, K_z, e1, e2, e3, k1, k2, k3, k5, kappa, omega, t, theta, v_r, vdot_r, vL, x, x_r, y

NORM_FLOOR = 1e-12  # ‖e_c‖ and ‖Ẑ‖_F as sqrt(‖·‖² + floor²): finite derivatives at 0
RHO_FLOOR = 1e-9  # ρ(η) floored inside (70): the law is extended by continuity (0) at η = 0

PAPER_LAWS = ("smooth", "exponential")  # the paper's point-stabilization laws, (21)–(23) and (70)–(71)
LAWS = (*PAPER_LAWS, "smooth-blend")  # point stabilization (smooth-blend: (23c) blended)
TASK_LAWS = (*LAWS, "tracking", "path")  # and §5's tracking of a reference curve and path following


@dataclass(frozen=True)
class LawState:
    """A state a kinematic law adds to the loop (after ν): its symbol, and the :class:`Scenario` attribute its
    initial value is read from."""
    symbol: sp.Symbol
    initial: str
    doc: str

    @property
    def name(self) -> str:
        """Its name in the loop's state (the symbol's)."""
        return str(self.symbol)


#: the reference cart's x_r of (23b) (the paper's point laws; inert, rate 0, in the paper's tracking loop)
X_R = LawState(x_r, "x_r", "x_r of (23b)")
#: the virtual target's path parameter λ of path following, from the scenario's reference.lambda0
LAMBDA = LawState(pf.lam, "lambda0", "the path parameter λ of the virtual target")


@dataclass(frozen=True)
class Law:
    """A kinematic law of the loop: its name (a Design's ``law``), the states it adds after ν, and the gains of the
    paper loop's parameter vector (one vector for every law) that its loop does not read, so that a design giving
    one would change nothing (``tests/simulation/test_builtin_laws.py`` checks them against the built loops)."""
    name: str
    states: tuple[LawState, ...]
    unread: tuple[str, ...] = ()


#: the laws by name, in the order of :data:`TASK_LAWS`, with the states each adds to the loop; ε of the exponential
#: law is not read by its loop either, but it is its metrics' ε-ball
LAW_RECORDS = {law.name: law for law in (
    Law("smooth", (X_R,)), Law("exponential", (X_R,), unread=("k1", "k2", "k3")), Law("smooth-blend", (X_R,)),
    Law("tracking", (), unread=("k5", "eps")), Law("path", (LAMBDA,), unread=("k5", "eps")),
)}
assert tuple(LAW_RECORDS) == TASK_LAWS  # one list of laws: the records are the same laws in the same order
#: the controller switches of the loop's parameter vector, in the order of :attr:`Controller.switches`
SWITCHES = ("c_nn", "c_or", "c_ff", "c_fb", "c_rob")


@dataclass(frozen=True)
class Controller:
    """One controller of the loop: a setting of :data:`SWITCHES` (the same plant and loop for every controller),
    and what it is (messages, docs)."""
    name: str
    switches: tuple[int, int, int, int, int]
    doc: str


#: the controllers, the one registry of them: design files' ``controllers``, studies, messages and docs read it
CONTROLLERS = {c.name: c for c in (
    Controller("nn", (1, 0, 0, 1, 1), "NN computed torque (36), (41), (43)"),
    Controller("pd", (0, 0, 0, 1, 0), "the same K4 feedback, no NN"),
    Controller("oracle", (0, 1, 0, 1, 0), "computed torque with the exact plant"),
    Controller("kinematic", (0, 0, 1, 0, 0), "the perfect-velocity-tracking torque"),
)}
#: the controllers' switch settings by name (c_nn, c_or, c_ff, c_fb, c_rob), from :data:`CONTROLLERS`
MODES = {name: c.switches for name, c in CONTROLLERS.items()}


def switches(mode: str) -> dict[str, int]:
    """The values of :data:`SWITCHES` for the controller `mode` (a name of :data:`MODES`).

    Parameters
    ----------
    mode : str
        The controller, e.g. ``"nn"``.

    Returns
    -------
    dict[str, int]
        Switch name -> 0 or 1.
    """
    return dict(zip(SWITCHES, MODES[mode], strict=True))


@dataclass(frozen=True)
class Param:
    """One numeric parameter of the closed loop: its name in scenario files and in the C vector p, its default (the
    paper's value where it gives one), a description, and whether it must be > 0."""
    name: str
    default: float
    doc: str
    positive: bool = False
    unit: str = ""  # SI unit of the value ("" for a pure number)


def params_spec() -> list[Param]:
    """Every numeric parameter of the closed loop, with the paper's values as defaults (§4)."""
    return [
        Param("k1", 10.0, "gain k1 (§4: K = [10 5 4 1])", True, unit="1/s"),
        Param("k2", 5.0, "gain k2", True, unit="rad/m²"),
        Param("k3", 4.0, "gain k3", True, unit="1/s"),
        Param("k5", 1.0, "gain k5", True, unit="1/s"),
        Param("k4_1", 25.0, "K4 = diag(25, 25) (§4)", True, unit="N s/m"),
        Param("k4_2", 25.0, "K4, second entry", True, unit="N m s/rad"),
        Param("kappa", 0.1, "e-modification κ (§4)", True),
        Param("K_z", 0.1, "robustifying gain K_z of (41) (not in the paper: chosen)", True),
        Param("Z_M", 10.0, "bound Z_M on the ideal weights (not in the paper: chosen)", True),
        Param("nn_F", 10.0, "F = nn_F·I_{N_h+1} (§4: 10)", True),
        Param("nn_G", 10.0, "G = nn_G·I_7 (§4: 10)", True),
        Param("eps", 0.05, "ε of (23c): g is off inside ‖e_p‖ < ε (not in the paper: chosen; 0: never off)", False),
        Param("c_nn", 1.0, "NN term on (mode)"),
        Param("c_or", 0.0, "exact f(x) on (oracle mode)"),
        Param("c_ff", 0.0, "nominal perfect-velocity-tracking torque on (kinematic mode)"),
        Param("c_fb", 1.0, "K4 e_c feedback on"),
        Param("c_rob", 1.0, "robustifying term γ on"),
        Param("m", 10.0, "true mass (§4)", True, unit="kg"),
        Param("I", 5.0, "true inertia about the centre of mass (§4)", True, unit="kg m²"),
        Param("R", 0.5, "true half axle length (§4)", True, unit="m"),
        Param("r", 0.05, "true wheel radius (§4)", True, unit="m"),
        Param("d", 0.0, "true centre-of-mass offset ahead of C (paper: 0)", unit="m"),
        Param("m_n", 10.0, "controller's nominal mass (oracle/kinematic baselines)", True, unit="kg"),
        Param("I_n", 5.0, "controller's nominal inertia", True, unit="kg m²"),
        Param("R_n", 0.5, "controller's nominal R (for τ = B̄⁻¹τ̄)", True, unit="m"),
        Param("r_n", 0.05, "controller's nominal r", True, unit="m"),
        Param("fv_1", 0.0, "viscous friction on v_L", unit="N s/m"),
        Param("fv_2", 0.0, "viscous friction on ω", unit="N m s/rad"),
        Param("fc_1", 0.0, "Coulomb friction on v_L (smooth: fc·tanh(v/v_s))", unit="N"),
        Param("fc_2", 0.0, "Coulomb friction on ω", unit="N m"),
        Param("v_s", 0.01, "Coulomb smoothing speed", True, unit="m/s"),
        Param("dist_1", 0.0, "disturbance amplitude on the force channel", unit="N"),
        Param("dist_2", 0.0, "disturbance amplitude on the torque channel", unit="N m"),
        Param("dist_w", 1.0, "disturbance frequency (rad/s)", unit="rad/s"),
    ]


@dataclass(frozen=True)
class StateShape:
    """The closed loop's state, by name, as it is laid out: pose q, velocities ν, the law's states, Ŵ ((N_h + 1) × n,
    row-major), V̂ ((1 + 3n) × N_h, row-major); with where each law state's initial value comes from (a
    :class:`Scenario` attribute)."""
    pose: tuple[str, ...]
    nu: tuple[str, ...]
    extra: tuple[str, ...]
    extra_initial: tuple[str, ...]
    n_hidden: int

    @property
    def n_q(self) -> int:
        """Coordinates q."""
        return len(self.pose)

    @property
    def n_nu(self) -> int:
        """Reduced velocities ν."""
        return len(self.nu)

    @property
    def n_extra(self) -> int:
        """The law's states."""
        return len(self.extra)

    @property
    def i_extra(self) -> int:
        """Index of the first law state (of Ŵ's first entry when there is none)."""
        return self.n_q + self.n_nu

    @property
    def i_w(self) -> int:
        """Index of Ŵ's first entry."""
        return self.i_extra + self.n_extra

    @property
    def n_w(self) -> int:
        """Entries of Ŵ."""
        return (self.n_hidden + 1) * self.n_nu

    @property
    def n_v(self) -> int:
        """Entries of V̂."""
        return (1 + 3 * self.n_nu) * self.n_hidden

    @property
    def n_state(self) -> int:
        """The size of the state."""
        return self.i_w + self.n_w + self.n_v

    @property
    def names(self) -> tuple[str, ...]:
        """Every state entry's name, in order (``W_i_j``, ``V_i_j`` for the weights)."""
        W, V = weight_symbols(self.n_hidden, self.n_nu)
        return (*self.pose, *self.nu, *self.extra, *(str(s) for s in (*W, *V)))


def platform_laws(platform: Platform) -> tuple[str, ...]:
    """The laws a platform's loop runs: every law of :data:`TASK_LAWS` on the paper's base (its own loop,
    :func:`build`), the NN tracking loop of the platform's tracking law elsewhere (:func:`build_tracking`)."""
    return TASK_LAWS if platform.paper_base else ("tracking",)


def loop_law_states(law: str, paper_loop: bool) -> tuple[LawState, ...]:
    """The states the loop of `law` carries after ν: the law's own (:data:`LAW_RECORDS`); the paper's loop
    (`paper_loop`, :func:`build`: on a platform that is the :attr:`~Platform.paper_base`) keeps x_r's slot under a
    law without one (tracking: x_r with rate 0), so that its state is the paper's for every law."""
    own = LAW_RECORDS[law].states
    return own or ((X_R,) if paper_loop else ())


def loop_shape(platform: Platform, law: str, n_hidden: int) -> StateShape:
    """The shape of the loop of `law` with N_h = `n_hidden` on `platform`, from the declarations alone (nothing
    derived or built): the built loop's :attr:`ClosedLoopModel.shape` is this.

    Parameters
    ----------
    platform : Platform
        The platform's declaration.
    law : str
        A law of :func:`platform_laws` of the platform.
    n_hidden : int
        N_h.

    Returns
    -------
    StateShape
        The state's names and sizes.
    """
    states = loop_law_states(law, platform.paper_base)
    return StateShape(tuple(str(q) for q in platform.q), tuple(str(v) for v in platform.nu),
                      tuple(s.name for s in states), tuple(s.initial for s in states), n_hidden)


@dataclass(frozen=True)
class ClosedLoopModel:
    """The closed loop of Fig. 3 in SymPy: the state (pose, ν, x_r, Ŵ, V̂ row-major), the parameters, the right-
    hand side in terms of the stages, the named outputs (τ, e_p, e_c, ν_c, V, ‖Ẑ‖, g) and the stages
    themselves."""
    law: str
    n_hidden: int
    state: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    rhs: sp.Matrix  # in the state, t, the parameters and the stages
    outputs: dict[str, sp.Matrix]
    stages: Stages  # e_p, ν_c, ν̇_c, e_c, z, σ̂, f̂, ‖Ẑ‖, γ, τ̄, τ …, each computed once
    shape: StateShape  # the state's layout by name (:func:`loop_shape` gives it without building)
    #: the condition of the law's switch, (23c)'s ‖e_p‖ ≥ ε under the smooth law (g = sin t where it holds, 0
    #: elsewhere), in the stages; None for a law that does not switch
    switch: sp.core.relational.GreaterThan | None = None

    @cached_property
    def rhs_explicit(self) -> sp.Matrix:
        """The right-hand side in the state, t and the parameters alone (stages substituted)."""
        return self.stages.explicit(self.rhs)

    @property
    def n_state(self) -> int:
        """The size of the closed-loop state."""
        return len(self.state)

    def index(self, name: str) -> int:
        """The position of a state entry by name (e.g. ``theta``, ``W_0_1``)."""
        return [str(s) for s in self.state].index(name)


def _sym(name: str, positive: bool = False) -> sp.Symbol:
    known = {"k1": k1, "k2": k2, "k3": k3, "k5": k5, "kappa": kappa, "K_z": K_z, "Z_M": Z_M}
    if name in known:
        return known[name]
    return sp.Symbol(name, positive=True) if positive else sp.Symbol(name, real=True)


def smooth_norm(v: sp.Matrix) -> sp.Expr:
    """√(‖v‖² + floor²): a norm that is smooth at 0 (used where (41)'s γ divides by ‖e_c‖)."""
    return sp.sqrt(sum(c**2 for c in v) + NORM_FLOOR**2)


def weight_symbols(n_hidden: int, n: int = 2) -> tuple[sp.Matrix, sp.Matrix]:
    """The NN weights as symbols for n velocities: Ŵ ((N_h + 1) × n, augmented with the bias row) and
    V̂ ((1 + 3n) × N_h) of (10), (27) (for the paper's base, n = 2: 11 × 2 and 7 × N_h)."""
    W = sp.Matrix(n_hidden + 1, n, lambda i, j: sp.Symbol(f"W_{i}_{j}", real=True))
    V = sp.Matrix(1 + 3 * n, n_hidden, lambda i, j: sp.Symbol(f"V_{i}_{j}", real=True))
    return W, V


def kinematic_law(law: str, P: dict[str, sp.Symbol], stages: Stages, reference: Reference | None = None):
    """ν_c, ν̇_c (along the measured motion), e_p, ẋ_r and g for the chosen law, as stages (for ``path``, the
    extra state is the path parameter λ instead of x_r, and ẋ_r is λ̇)."""
    if law == "tracking":
        return _tracking_law(reference, stages)
    if law == "path":
        return _path_law(reference, stages)
    ep = stages.define("e_p", em.e_p())  # (19)
    if law in ("smooth", "smooth-blend"):
        n = stages.define("ep_norm", sp.sqrt(sum(c**2 for c in ep)))
        if law == "smooth":
            on = n >= P["eps"]
            g = stages.define("g", sp.Piecewise((sp.sin(t), on), (0, True)))  # (23c)
            g_dot = stages.define("g_dot", sp.Piecewise((sp.cos(t), on), (0, True)))
            vr = stages.define("v_r", cl.v_ref(g))  # (23a)
        else:  # (23c) blended by a C¹ step over ‖e_p‖ ∈ [ε − w, ε]: ġ through d‖e_p‖/dt along (20)
            w = P["switch_width"]
            g = stages.define("g", cl.g_blend(n, P["eps"], w))
            vr = stages.define("v_r", cl.v_ref(g))  # (23a)
            ep_rate = em.ep_dot().xreplace({e1: ep[0], e2: ep[1], e3: ep[2], v_r: vr})
            # ‖e_p‖ ≥ ε − w > 0 where h' ≠ 0; the floor keeps 0/0 out of the branch that is not selected
            n_dot = stages.define("ep_norm_dot", (ep.T * ep_rate)[0] / sp.Max(n, (P["eps"] - w) / 2))
            g_dot = stages.define("g_dot", cl.g_blend_dot(n, n_dot, P["eps"], w))
        vr_dot = stages.define("vdot_r", cl.v_ref_dot(g_dot).xreplace({v_r: vr}))
        at = {e1: ep[0], e2: ep[1], e3: ep[2], v_r: vr, vdot_r: vr_dot}
        nuc = stages.define("nu_c", cl.nu_c().xreplace(at))  # (21)
        nucdot = stages.define("nu_c_dot", cl.nu_c_dot(em.ep_dot()).xreplace(at))  # (22), (20)
        return nuc, nucdot, ep, vr, g
    if law == "exponential":
        law_q = cf.robot_velocity_law().subs(cf.eta_in_pose())  # (70) via the input transformation
        rates = dict(zip(pose(), paper_model().S * sp.Matrix([vL, omega]), strict=True)) | {t: 1}
        nucdot = time_derivative(law_q, rates)
        base = cf.rho().args[0].subs(cf.eta_in_pose())
        safe = {base: sp.Max(base, RHO_FLOOR**4)}
        nuc = stages.define("nu_c", law_q.xreplace(safe))
        return nuc, stages.define("nu_c_dot", nucdot.xreplace(safe)), ep, -k5 * x_r, sp.S.Zero
    raise ValueError(f"unknown law '{law}'")


def _tracking_law(reference: Reference | None, stages: Stages, law: sp.Matrix | None = None,
                  ep_rate: sp.Matrix | None = None, pose_syms: tuple[sp.Symbol, ...] = (x, y, theta),
                  rates: dict[sp.Symbol, sp.Expr] | None = None):
    """§5's tracking: (19) against the reference cart (17) on the given curve, a tracking law ν_c(e_p,
    v_r, ω_r) (default: the paper base's, :func:`nnstab_sym.model.tracking.nu_c`) and ν̇_c along the
    measured motion (ė_p = ``ep_rate``, other states' rates in ``rates``) and the reference's rates."""
    if reference is None:
        raise ValueError("the tracking law needs a reference")
    law = tk.nu_c() if law is None else law
    ep_rate = tk.ep_dot() if ep_rate is None else ep_rate
    r = reference
    px, py, pth = pose_syms
    vr, wr = stages.define("v_r", r.v), stages.define("omega_r", r.omega)
    cr, sr = stages.define("cos_theta_r", r.xd[0] / vr), stages.define("sin_theta_r", r.xd[1] / vr)
    c, s = sp.cos(pth), sp.sin(pth)
    dx, dy = r.x - px, r.y - py
    # e3 = θ_r − θ wrapped into (−π, π]: continuous where atan2(ẏ_r, ẋ_r) would jump by 2π
    e3w = sp.atan2(sr * c - cr * s, cr * c + sr * s)
    ep = stages.define("e_p", sp.Matrix([c * dx + s * dy, -s * dx + c * dy, e3w]))
    at = {e1: ep[0], e2: ep[1], e3: ep[2], v_r: vr, tk.w_r: wr,
          tk.vdot_r: stages.define("vdot_r", r.v_dot), tk.wdot_r: stages.define("omegadot_r", r.omega_dot)}
    if law.has(tk.vdot_r, tk.wdot_r):  # the law uses the reference's accelerations: ν̇_c needs their rates
        at |= {tk.vddot_r: stages.define("vddot_r", r.v_ddot), tk.wddot_r: stages.define("omegaddot_r", r.omega_ddot)}
    nuc = stages.define("nu_c", law.xreplace(at))
    nucdot = stages.define("nu_c_dot", tk.law_rate(law, ep_rate, rates).xreplace(at))
    return nuc, nucdot, ep, sp.S.Zero, sp.S.Zero


def _path_law(path: Reference | None, stages: Stages):
    """Path following (:mod:`nnstab_sym.model.path_following`) on the curve of ``path`` with its parameter t read
    as the path parameter λ: e_p = (s1, y1, θ̃) against the target p(λ), ν_c = (u_d, ω_c), ν̇_c by the chain rule
    along the derived error rates with the measured ν and the target's λ̇ = (v_L cos θ̃ + k_s s1)/|p'(λ)|."""
    if path is None:
        raise ValueError("the path-following law needs a path")
    if path.derivatives:  # a spline: on generic X(λ), Y(λ), then its written-out derivatives put in (sp.diff of
        # its long Piecewise took about a minute for 10 waypoints)
        X, Y = sp.Function("X_path")(pf.lam), sp.Function("Y_path")(pf.lam)
        put = {F: e.subs(t, pf.lam) for F, e in ((X, path.x), (Y, path.y))}
        for k, (dx, dy) in enumerate(path.derivatives, 1):
            put |= {sp.Derivative(X, (pf.lam, k)): dx.subs(t, pf.lam),
                    sp.Derivative(Y, (pf.lam, k)): dy.subs(t, pf.lam)}
    else:
        X, Y, put = path.x.subs(t, pf.lam), path.y.subs(t, pf.lam), {}
    _c, _s, sigma, kap = pf.frenet(X, Y, pf.lam)
    ep = stages.define("e_p", pf.errors_of(X, Y).xreplace(put))
    kap_s = stages.define("kappa_path", kap.xreplace(put))
    kap_rate = stages.define("kappa_path_rate", sp.diff(kap, pf.lam).xreplace(put))
    sigma = sigma.xreplace(put)
    at = {e1: ep[0], e2: ep[1], e3: ep[2], pf.kappa_p: kap_s}
    s_dot = stages.define("s_dot", pf.target_rate(vL).xreplace(at))
    lam_dot = stages.define("lambda_dot", s_dot / sigma)
    law = pf.nu_c()
    rates = pf.error_rates().subs({pf.s_dot: s_dot}).xreplace(at)
    nuc = stages.define("nu_c", law.xreplace(at))
    nucdot = law.jacobian([e1, e2, e3]).xreplace(at) * rates + law.diff(pf.kappa_p).xreplace(at) * kap_rate * lam_dot
    return nuc, stages.define("nu_c_dot", nucdot), ep, lam_dot, sp.S.Zero


#: the parameters the path-following law adds to the paper's (its gains k_s, γ, k_ω are k1, k2, k3)
PATH_PARAMS = (
    Param("u_d", 0.5, "path following: commanded forward speed u_d (m/s)", unit="m/s"),
    Param("theta_a", 0.8, "path following: bound θ_a of the approach angle δ (rad, below π/2)", True, unit="rad"),
    Param("k_delta", 2.0, "path following: steepness k_δ of δ = −θ_a tanh(k_δ u_d y1) (s/m²)", True, unit="s/m²"),
)


#: the parameter the blended switch adds (law = smooth-blend, a design's [law] switch = "smooth")
BLEND_PARAMS = (
    Param("switch_width", 0.025, "width w of the smooth switch: g blends from 0 at ‖e_p‖ = ε − w to sin t at "
          "‖e_p‖ = ε (0 < w < ε; not in the paper)", True, unit="m"),
)


def law_params(law: str) -> list[Param]:
    """The parameters a law adds to :func:`params_spec` (the path law's, the smooth switch's width)."""
    return list(PATH_PARAMS) if law == "path" else list(BLEND_PARAMS) if law == "smooth-blend" else []


def platform_params(platform: Platform, gains: tuple[str, ...] = ("k1", "k2", "k3")) -> list[Param]:
    """The parameters of the NN tracking loop on a platform with n velocities: the law's gains, K4 = diag
    (25, …), the NN's (as §4), the controller switches, each platform parameter (true) with its nominal
    ``<name>_n`` (both the platform's default), and friction/disturbance per channel (0 by default)."""
    n = len(platform.nu)
    paper = {p.name: p for p in params_spec()}
    out = [paper[g] for g in gains] + [Param(g.name, g.default, g.doc, g.positive, unit=g.unit)
                                       for g in platform.law_gains]
    if platform.tracking_law is not None and platform.tracking_law.has(tk.k_phi) \
            and not any(p.name == "k_phi" for p in out):
        out.append(STEERING_GAIN)
    out += [Param(f"k4_{i + 1}", 25.0, f"K4 entry {i + 1}", True) for i in range(n)]
    out += [paper[k] for k in ("kappa", "K_z", "Z_M", "nn_F", "nn_G", *SWITCHES)]
    positive = set(platform.positive)
    read = law_parameters(platform)
    for sym, value in platform.params.items():
        out.append(Param(str(sym), float(value), f"true {sym} of {platform.name}", sym in positive))
    for sym, value in platform.params.items():
        doc = f"controller's nominal {sym}" + (" (read by the platform's tracking law)" if sym in read else "")
        out.append(Param(f"{sym}_n", float(value), doc, sym in positive))
    for i in range(n):
        out += [Param(f"fv_{i + 1}", 0.0, f"viscous friction on ν_{i + 1}"),
                Param(f"fc_{i + 1}", 0.0, f"Coulomb friction on ν_{i + 1} (fc·tanh(ν/v_s))")]
    out.append(paper["v_s"])
    out += [Param(f"dist_{i + 1}", 0.0, f"disturbance amplitude on channel {i + 1}") for i in range(n)]
    out.append(paper["dist_w"])
    return out


#: k_φ of a tracking law that a platform states without declaring it among its ``law_gains`` (a platform file's
#: ``tracking_law`` may name k_phi)
STEERING_GAIN = Param("k_phi", 5.0, "the platform's tracking law: its gain k_phi", True)


def law_parameters(platform: Platform) -> tuple[sp.Symbol, ...]:
    """The platform parameters that its stated tracking law reads (in the loop: their nominal copies
    ``<name>_n``, the controller's belief), in the platform's order; () without a stated law."""
    law = platform.tracking_law
    return () if law is None else tuple(s for s in platform.params if law.has(s))


def platform_of(name: str) -> Platform:
    """A platform by scenario name: a built-in (``diffdrive``, ``omni``, ``tricycle``) or the path of a platform
    file (``*.toml``, parsed as data: :func:`~nnstab_sym.model.platform_file.load_platform`)."""
    if name.endswith(".toml"):
        from ..model.platform_file import load_platform

        return load_platform(name)
    return get_platform(name)


def tracking_law_of(name: str, platform: Platform) -> sp.Matrix | None:
    """The tracking law ν_c of a platform: the one its declaration states (a built-in's as a platform file's,
    ``Platform.tracking_law``); None when it states none. ``name`` (how the
    scenario names the platform) is not read: kept for the callers' signature."""
    return platform.tracking_law


def tracking_parts(platform_name: str, n_hidden: int, reference: Reference) -> tuple:
    """What the tracking loop of :func:`build_tracking` depends on: the platform's declaration (a file's parsed
    content, never its path; a built-in's states its law as a file's does), its name when it is a built-in, N_h
    and the reference."""
    builtin = None if platform_name.endswith(".toml") else platform_name
    return (builtin, platform_of(platform_name), n_hidden, reference)


_TRACKING: dict[str, ClosedLoopModel] = {}


def build_tracking(platform_name: str, n_hidden: int, reference: Reference) -> ClosedLoopModel:
    """The NN tracking loop on a platform (:func:`platform_of`: a built-in name or a platform file): the paper's
    base through :func:`build`, the others through :func:`assemble` with the platform's tracking law
    (:func:`tracking_law_of`). A platform whose B̄ is not square and invertible is refused (the torque (36) needs
    B̄⁻¹). Kept in memory and on disk by content (:func:`tracking_parts`): a platform file edited since is read
    and derived again."""
    parts = tracking_parts(platform_name, n_hidden, reference)
    if parts[1].paper_base:
        return build("tracking", n_hidden, reference)
    k = cache_key("closed_loop.build_tracking", parts)
    if k not in _TRACKING:
        _TRACKING[k] = memo("closed_loop.build_tracking", parts,
                            lambda: _build_tracking(platform_name, parts[1], n_hidden, reference))
    return _TRACKING[k]


def _build_tracking(platform_name: str, platform: Platform, n_hidden: int, reference: Reference) -> ClosedLoopModel:
    law = tracking_law_of(platform_name, platform)
    if law is None:
        stating = [n for n in BUILTIN if get_platform(n).tracking_law is not None]
        raise UsageError(f"no tracking law for platform {platform_name!r} (built-in: diffdrive, "
                         f"{', '.join(stating)}; a platform file states one as tracking_law)")
    model = derive(platform)
    if model.Bbar.rows != model.Bbar.cols or sp.simplify(model.Bbar.det()) == 0:
        raise UsageError(f"platform {platform_name}: B̄ is {model.Bbar.shape} or singular; the NN computed "
                         "torque needs B̄ square and invertible (structural claim Bbar-invertible)")
    P = {p.name: _sym(p.name, p.positive) for p in platform_params(model.platform)}
    # the platform's own symbols for its parameters (same names and assumptions)
    P |= {str(s): s for s in model.platform.params}
    # the controller's side (ν_c and ν̇_c) sees the platform's parameters as it believes them: a parameter in a
    # stated law, and in the kinematics q̇ = Sν along which ν̇_c is taken, is its nominal copy <name>_n
    nominal = {s: P[f"{s}_n"] for s in model.platform.params if f"{s}_n" in P}
    law = law.xreplace(nominal)
    S = Stages()
    pose_syms = model.platform.q[:3]
    # coordinates that the law reads (the tricycle's steering angle, any of a stated law's): their rates along
    # q̇ = Sν, for ν̇_c by the chain rule
    rates = {q: r.xreplace(nominal) for q, r in zip(model.platform.q, model.qdot, strict=True) if law.has(q)}
    law_out = _tracking_law(reference, S, law, tk.planar_error_rate(model).xreplace(nominal), pose_syms, rates)
    shape = LoopShape(pose=tuple(model.platform.q), nu=tuple(model.platform.nu),
                      extra=loop_law_states("tracking", paper_loop=False), errors=(e1, e2, e3),
                      lyapunov=(e1**2 + e2**2 + e3**2) / 2)
    return assemble("tracking", n_hidden, P, model, shape, law_out, S)


@cache
@on_disk("closed_loop.build")
def build(law: str = "smooth", n_hidden: int = 10, reference: Reference | None = None,
          input_scale: tuple[float, ...] | None = None) -> ClosedLoopModel:
    """The closed loop of the paper's base for a kinematic law (``smooth``: (21)–(23), ``exponential``:
    (70)–(71), ``tracking``: §5 with a reference curve, ``path``: following the curve ``reference`` as a
    geometric path, :mod:`~nnstab_sym.model.path_following`) and N_h hidden neurons, assembled in stages
    from the derived pieces: plant (9), law, NN controller (36), (41), tuning (43); ``input_scale`` h: the NN's
    input divided by h (:func:`assemble`)."""
    spec = params_spec() + law_params(law)
    P = {p.name: _sym(p.name, p.positive) for p in spec}
    S = Stages()
    law_out = kinematic_law(law, P, S, reference)
    model = paper_model()
    extra = loop_law_states(law, paper_loop=True)
    lyap = pf.V() if law == "path" else lyapunov_V()
    loop = assemble(law, n_hidden, P, model, LoopShape(pose=(x, y, theta), nu=(vL, omega), extra=extra,
                                                        errors=(e1, e2, e3), lyapunov=lyap), law_out, S,
                    input_scale)
    return replace(loop, switch=switch_of(S, law_out[4]))


def switch_of(stages: Stages, g: sp.Expr) -> sp.core.relational.GreaterThan | None:
    """The switch of a law's g (the condition of the Piecewise that defines the stage ``g``, ``‖e_p‖ ≥ ε`` of
    (23c)), or None when g is not switched (a constant, or not a Piecewise of one ≥ condition)."""
    for s, e in stages:
        if s == g and isinstance(e, sp.Piecewise):
            conds = {c for _, c in e.args if c is not sp.true}
            if len(conds) == 1 and isinstance(c := conds.pop(), sp.core.relational.GreaterThan):
                return c
    return None


@dataclass(frozen=True)
class LoopShape:
    """What the assembly needs to know of a platform's loop: the pose and velocity symbols (the state
    starts with them), extra law states (the paper's x_r, :func:`loop_law_states`), and the error symbols that the
    Lyapunov function ``lyapunov`` (reported as output V) is written in."""

    pose: tuple[sp.Symbol, ...]
    nu: tuple[sp.Symbol, ...]
    extra: tuple[LawState, ...]
    errors: tuple[sp.Symbol, ...]
    lyapunov: sp.Expr


def assemble(law: str, n_hidden: int, P: dict[str, sp.Symbol], model: ReducedModel, shape: LoopShape,
             law_out: tuple, S: Stages, input_scale: tuple[float, ...] | None = None) -> ClosedLoopModel:
    """The NN computed-torque loop (Fig. 3) for any platform of form (9) with B̄ square and invertible:
    the law's ν_c, ν̇_c (``law_out`` = ν_c, ν̇_c, e_p, rates of the extra states, g), the NN of (10)–(13)
    on the input (27), the torque (36) with (41), the plant (7), (9) with the true parameters, friction
    and disturbance, and the tuning laws (43). ``P`` names every parameter: the gains ``k4_i``, the NN's
    ``kappa``, ``K_z``, ``Z_M``, ``nn_F``, ``nn_G``, the switches ``c_*``, each platform parameter with
    its nominal ``<name>_n`` (a parameter without one is 0 for the controller), friction ``fv_i``,
    ``fc_i``, ``v_s`` and disturbance ``dist_i``, ``dist_w`` per velocity channel i = 1..n. ``input_scale`` h
    divides the NN's input entrywise (:func:`~nnstab_sym.model.neural_net.nn_input`); None: the paper's input."""
    nuc, nucdot, ep, xr_dot, g = law_out
    n = len(shape.nu)
    W, V = weight_symbols(n_hidden, n)
    nu = sp.Matrix(shape.nu)
    ec = S.define("e_c", nuc - nu)  # (24)
    xin = nn.nn_input(nu, nuc, nucdot, input_scale)  # (27), scaled by the design's h if any
    sig = S.define("sigma", S.define("z", V.T * xin).applyfunc(nn.sigmoid))  # (10b) at z = V̂ᵀx
    sig_prime = nn.sigma_prime_of(S.define("sigma_d", nn.sigmoid_slope(sig)))  # (44)
    f_hat = S.define("f_hat", W.T * nn.augment(sig))  # (13)
    Zn = S.define("Z_norm", smooth_norm(sp.Matrix(list(W) + list(V))))
    ecn = S.define("ec_norm", smooth_norm(ec))
    gamma = S.define("gamma", cl.robustifying_term(Zn, ec))  # (41)
    K4 = sp.diag(*[P[f"k4_{i + 1}"] for i in range(n)])

    plant_syms = {str(s): s for s in model.Mbar.free_symbols | model.Bbar.free_symbols | model.Vbar.free_symbols}
    names = [str(s) for s in model.platform.params]
    true = {plant_syms[k]: P[k] for k in names if k in plant_syms}
    nominal = {plant_syms[k]: P[k + "_n"] for k in names if k in plant_syms and k + "_n" in P}
    nominal |= {plant_syms[k]: 0 for k in names if k in plant_syms and k + "_n" not in P}
    Mb, Vb, Bb = (model.Mbar.subs(true), model.Vbar.subs(true), model.Bbar.subs(true))
    Mn, Vn, Bn = (model.Mbar.subs(nominal), model.Vbar.subs(nominal), model.Bbar.subs(nominal))
    Fbar = sp.Matrix([P[f"fv_{i + 1}"] * v + P[f"fc_{i + 1}"] * sp.tanh(v / P["v_s"]) for i, v in enumerate(nu)])
    taud = sp.Matrix([P[f"dist_{i + 1}"] * (sp.sin if i % 2 == 0 else sp.cos)(P["dist_w"] * t) for i in range(n)])
    at_c = dict(zip(shape.nu, nuc, strict=True))
    f_exact = Mb * nucdot + Vb.subs(at_c) * nuc + Fbar  # (26), V̄_m at ν_c (oracle)
    f_ff = Mn * nucdot + Vn.subs(at_c) * nuc  # (8) with ν = ν_c, nominal, no friction
    taubar = S.define("tau_bar", P["c_nn"] * f_hat + P["c_or"] * f_exact + P["c_ff"] * f_ff
                      + P["c_fb"] * K4 * ec - P["c_rob"] * gamma)  # (36)
    tau = S.define("tau", Bn.inv() * taubar)  # τ = B̄⁻¹τ̄ (nominal geometry)
    nu_dot = Mb.inv() * (Bb * tau - Vb * nu - Fbar - taud)  # (9)
    q_dot = model.S * nu  # (7)
    # (43), switched by c_nn: c_nn·Ŵ̇(F) = Ŵ̇(c_nn·F), the laws being linear in F and G
    W_dot, V_dot = nn.tuning(W, V, xin, ec, P["c_nn"] * P["nn_F"] * sp.eye(n_hidden + 1),
                             P["c_nn"] * P["nn_G"] * sp.eye(1 + 3 * n), kappa, ecn, nn.augment(sig), sig_prime,
                             S.define)
    extra_dot = [xr_dot] if shape.extra else []
    rhs = sp.Matrix.vstack(q_dot, nu_dot, sp.Matrix(extra_dot) if extra_dot else sp.zeros(0, 1),
                           W_dot.reshape((n_hidden + 1) * n, 1), V_dot.reshape((1 + 3 * n) * n_hidden, 1))
    state = (*shape.pose, *shape.nu, *(s.symbol for s in shape.extra), *list(W), *list(V))
    layout = StateShape(tuple(str(q) for q in shape.pose), tuple(str(v) for v in shape.nu),
                        tuple(s.name for s in shape.extra), tuple(s.initial for s in shape.extra), n_hidden)
    ep_sub = dict(zip(shape.errors, ep, strict=True))
    outputs = {
        "tau": tau, "e_p": ep, "e_c": ec, "nu_c": nuc, "V": sp.Matrix([shape.lyapunov.subs(ep_sub)]),
        "Z_norm": sp.Matrix([Zn]), "g": sp.Matrix([g]),
    }
    return ClosedLoopModel(law, n_hidden, state, tuple(P.values()), rhs, outputs, S, layout)
