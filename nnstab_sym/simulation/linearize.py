"""The closed loop of a design linearised about an operating point: A, B, C, D from its own expressions.

The loop is the one the simulator integrates (:func:`~nnstab_sym.simulation.integrate.compiled_for`), with one
change: the design's disturbance τ̄_d(t) of (9) is taken out (its amplitudes ``dist_i`` set to 0) and becomes the
input u, one torque per velocity channel (``tau_d_i`` acts where ``dist_i`` does: ν̇ = M̄⁻¹(B̄τ − V̄_mν − F̄ − u)).
The outputs are the errors: e_p (``e1``–``e3``) and e_c = ν_c − ν (``e4``, ``e5`` on the paper's base, ``ec_i``
elsewhere). Friction stays in the plant (its Coulomb term fc·tanh(ν/v_s) has slope fc/v_s at ν = 0).

- Point stabilisation (law ``smooth``, ``exponential``, ``smooth-blend``): about the origin, pose 0, ν = 0, x_r = 0,
  the weights at a given value (default the design's Ŵ(0) = 0, V̂(0)); with Ŵ = 0 and u = 0 it is an equilibrium
  up to the e-modification's drift −κ‖e_c‖GV̂ at the smoothed ‖e_c‖ = 10⁻¹² (see ``xdot0``).
- Tracking (``tracking``): about the reference at time t, the pose on the reference cart (17), ν = ν_c there (so
  e_p = 0, e_c = 0), a linear time-varying model A(t), B(t) at that t. The reference is a trajectory of the loop
  only when the NN cancels f(x) exactly; ``xdot0`` is the loop's own rate there.
- Path following (``path``): about the target point at path parameter λ = t, with ν = ν_c (e_p = 0, e_c = 0).

A = ∂f/∂x and C = ∂y/∂x are CasADi's exact Jacobians of the lowered right-hand side and outputs, the very functions
the simulator steps; B = ∂f/∂u is ∂f/∂dist_i of the SymPy right-hand side with the disturbance's sin/cos(dist_w·t)
put to 1 (f is linear in τ̄_d), lowered by the same lowering; D = 0 (no output reads τ̄_d). Where the loop is not
differentiable the Jacobian is that of its smoothing: ‖e_c‖ of the e-modification is √(‖e_c‖² + 10⁻²⁴), with
derivative 0 at e_c = 0 (the limit of central differences); the ρ-exponential law (70), not differentiable at
η = 0, is refused there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import sympy as sp

from ..errors import UsageError
from ..model import chained_form as cf
from ..model import lowering
from ..model.symbols import t as t_sym
from ..model.symbols import theta, x, y
from .closed_loop import LAWS as POINT_LAWS
from .closed_loop import MODES, RHO_FLOOR, ClosedLoopModel
from .integrate import Compiled, compiled_for, initial_state, param_vector
from .scenario import Design


@dataclass(frozen=True, eq=False)  # arrays: compared by identity, not by an ambiguous ==
class Linearization:
    """A linear model ẋ ≈ ẋ0 + A δx + B u, y ≈ y0 + C δx + D u of a design's closed loop about an operating point
    x0 (δx = x − x0; ``to_statespace()`` is the model in δx without the constant terms ẋ0, y0).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        (n, n), (n, m), (k, n), (k, m): the Jacobians of the loop's right-hand side and outputs at the point.
    state_names, input_names, output_names : tuple of str
        The state entries (the loop's: ``x_c``, ``y_c``, ``theta``, ν, ``x_r``, ``W_i_j``, ``V_i_j``; without the
        weights when they are frozen), the inputs ``tau_d_i`` and the outputs ``e1``, … in the order of the rows.
    x0 : numpy.ndarray
        The operating point, the full closed-loop state (weights included even when frozen).
    t : float
        The time of the point (s; for path following also the path parameter λ).
    xdot0 : numpy.ndarray
        The loop's right-hand side at the point with u = 0, in the order of ``state_names`` (≈ 0 at an
        equilibrium; the affine term of the model otherwise).
    y0 : numpy.ndarray
        The outputs at the point (0 on the reference).
    kind : str
        ``"equilibrium"`` (point stabilisation) or ``"reference"`` (tracking, path following).
    design, controller : str
        The design's name and the controller (a mode of ``MODES``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    x0: np.ndarray = field(repr=False)
    t: float = 0.0
    xdot0: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    y0: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    kind: str = "equilibrium"
    design: str = ""
    controller: str = "nn"

    def to_statespace(self):
        """The model as a python-control state-space system, with the state, input and output names.

        Returns
        -------
        control.StateSpace
            ``StateSpace(A, B, C, D)`` named ``<design>-<controller>``, its ``state_labels``, ``input_labels``
            and ``output_labels`` those of this model.

        Raises
        ------
        ImportError
            When python-control is not installed (``pip install 'nnstab-sym[control]'``).
        """
        try:
            import control
        except ImportError:
            raise ImportError("Linearization.to_statespace needs python-control: pip install 'nnstab-sym[control]' "
                              "(or pip install control)") from None
        return control.StateSpace(self.A, self.B, self.C, self.D, states=list(self.state_names),
                                  inputs=list(self.input_names), outputs=list(self.output_names),
                                  name=f"{self.design}-{self.controller}" if self.design else None)


def operating_point(sc: Design, t: float = 0.0, c: Compiled | None = None, controller: str = "nn") -> np.ndarray:
    """The default operating point of a design: the origin (point stabilisation) or the reference at t (tracking;
    path following: the target at λ = t), with ν = ν_c (e_c = 0), the weights at Ŵ(0) = 0, V̂(0) of the design and
    any other coordinate (a steering angle) at its initial value.

    Parameters
    ----------
    sc : Design
        The design.
    t : float
        The time on the reference (s), or the path parameter λ for path following; unused at an equilibrium.
    c : Compiled, optional
        The design's lowered loop (default :func:`~nnstab_sym.simulation.integrate.compiled_for`).
    controller : str
        The controller whose parameters evaluate ν_c (ν_c does not depend on them on the built-in loops).

    Returns
    -------
    numpy.ndarray
        The full closed-loop state.
    """
    c = c or compiled_for(sc)
    x0 = initial_state(sc)
    names = [str(s) for s in c.model.state]
    n_nu = len(sc.velocity)
    n_q = c.model.shape.n_q
    if sc.law in POINT_LAWS:
        x0[:n_q + n_nu + 1] = 0.0  # pose, ν, x_r
        return x0
    f = sc.curve.numeric()
    x0[:3] = [float(f[k](t)) for k in ("x", "y", "theta")]
    if sc.law == "path":
        x0[names.index("lambda_p")] = t
    p = _params(sc, controller)
    x0[n_q:n_q + n_nu] = np.array(c.outputs(x=x0, t=t, p=p)["nu_c"]).ravel()  # ν = ν_c: ν_c does not read ν
    return x0


def _rho_base(pose: np.ndarray) -> float:
    """η1⁴ + η2⁴ + η3² of (71) at a pose (ρ⁴; the loop floors it at RHO_FLOOR⁴, where (70) is not differentiable)."""
    base = cf.rho().args[0].subs(cf.eta_in_pose())
    return float(base.subs(dict(zip((x, y, theta), map(float, pose), strict=True))))


def _params(sc: Design, controller: str) -> np.ndarray:
    """The loop's parameter vector for a controller, the disturbance's amplitudes set to 0 (u takes its place)."""
    if controller not in MODES:
        raise UsageError(f"unknown controller {controller!r} (known: {', '.join(MODES)})")
    p = param_vector(sc, controller)
    names = [q.name for q in sc.spec()]
    for i in range(len(sc.velocity)):
        p[names.index(f"dist_{i + 1}")] = 0.0
    return p


#: the functions of :func:`_functions` by the id of the lowered loop (kept with it: the loops are kept per process)
_FUNCTIONS: dict[int, tuple[Compiled, ca.Function, ca.Function, ca.Function]] = {}


def _functions(c: Compiled) -> tuple[ca.Function, ca.Function, ca.Function]:
    """(x, t, p) -> (A = ∂ẋ/∂x, ẋ), (x, t, p) -> (∂e_p/∂x, ∂e_c/∂x, e_p, e_c) of a lowered loop by CasADi, and
    (x, t, p) -> B, :func:`disturbance_gain` lowered; made once per loop."""
    if id(c) not in _FUNCTIONS:
        m = c.model
        A = c.rhs.factory("rhs_jacobian", ["x", "t", "p"], ["jac:xdot:x", "xdot"])
        C = c.outputs.factory("outputs_jacobian", ["x", "t", "p"], ["jac:e_p:x", "jac:e_c:x", "e_p", "e_c"])
        ins = [("x", m.state), ("t", [t_sym]), ("p", m.params)]
        B = lowering.function("input_gain", ins, [("B", disturbance_gain(m))], m.stages)
        _FUNCTIONS[id(c)] = (c, A, C, B)
    return _FUNCTIONS[id(c)][1:]


def disturbance_gain(m: ClosedLoopModel) -> sp.Matrix:
    """∂ẋ/∂τ̄_d of a closed loop: the derivative of its right-hand side by each disturbance amplitude ``dist_i``,
    with the disturbance's time factor sin/cos(dist_w·t) put to 1 (the loop is linear in τ̄_d = dist_i·sin/cos).

    Parameters
    ----------
    m : ClosedLoopModel
        The loop (:func:`~nnstab_sym.simulation.closed_loop.build`, ``build_tracking``).

    Returns
    -------
    sympy.Matrix
        (n_state, n_velocities), in the loop's state, t and parameters (and its stages).
    """
    P = {str(s): s for s in m.params}
    dists = [P[f"dist_{i + 1}"] for i in range(sum(1 for k in P if k.startswith("dist_") and k != "dist_w"))]
    touched = set(dists) | {P["dist_w"]}
    if any(e.free_symbols & touched for _, e in m.stages):  # stages are held fixed by the derivative below
        raise ValueError("a stage of the loop reads the disturbance: its derivative needs the stages substituted")
    w = P["dist_w"]
    unit = {sp.sin(w * t_sym): sp.S.One, sp.cos(w * t_sym): sp.S.One}
    gain = sp.Matrix.hstack(*[m.rhs.diff(d).xreplace(unit) for d in dists])
    if gain.has(w) or gain.has(*dists):
        raise ValueError("the loop is not linear in the disturbance dist_i·sin/cos(dist_w·t)")
    return gain


def output_names(sc: Design, n_ep: int, n_ec: int) -> tuple[str, ...]:
    """The outputs' names: e_p as ``e1``, ``e2``, ``e3``; e_c as ``e4``, ``e5`` on the paper's base (as in a
    run's columns, :meth:`~nnstab_sym.simulation.integrate.Trajectory.columns`), ``ec_i`` elsewhere."""
    ep = [f"e{j + 1}" for j in range(n_ep)] if n_ep == 3 else [f"e_p_{j + 1}" for j in range(n_ep)]
    paper = sc.platform_decl.paper_base and n_ec == 2
    return tuple(ep + ([f"e{j + 4}" for j in range(n_ec)] if paper else [f"ec_{j + 1}" for j in range(n_ec)]))


def linearize(sc: Design, t: float = 0.0, *, controller: str = "nn",
              state: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
              weights: Sequence[float] | np.ndarray | None = None, freeze_weights: bool = False) -> Linearization:
    """A design's closed loop linearised about its equilibrium or its reference at time t.

    Parameters
    ----------
    sc : Design
        The design (:func:`~nnstab_sym.simulation.design.load`).
    t : float
        The time (s) of the point on the reference (tracking: A(t), B(t) of the time-varying model); the path
        parameter λ for path following; the loop's time at an equilibrium (where nothing depends on it while
        ‖e_p‖ < ε switches the smooth law's g off).
    controller : str
        A controller of ``MODES`` (``nn``, ``pd``, ``oracle``, ``kinematic``).
    state : mapping or sequence of float, optional
        The operating point: a full closed-loop state, or values by state name (``{"theta": 0.1}``) that replace
        those of the default point (:func:`operating_point`).
    weights : sequence of float, optional
        Ŵ then V̂, row-major as in the state (``W_i_j``, ``V_i_j``); default the design's Ŵ(0) = 0, V̂(0).
    freeze_weights : bool
        Hold the weights at their values (parameters of the model): the state is pose, ν and the law's own state,
        and A the corresponding block; default False (the tuning laws (43) are linearised too).

    Returns
    -------
    Linearization
        A, B, C, D with their names; ``.to_statespace()`` gives a ``control.StateSpace``.
    """
    c = compiled_for(sc)
    names = tuple(str(s) for s in c.model.state)
    n = len(names)
    x0 = operating_point(sc, t, c, controller)
    first_weight = names.index("W_0_0")
    if weights is not None:
        w = np.asarray(weights, dtype=float).ravel()
        if w.size != n - first_weight:
            raise UsageError(f"weights: {n - first_weight} values (Ŵ then V̂) expected, got {w.size}")
        x0[first_weight:] = w
    if isinstance(state, Mapping):
        for k, v in state.items():
            if k not in names:
                raise UsageError(f"state: no entry {k!r} (known: {', '.join(names[:first_weight])}, W_i_j, V_i_j)")
            x0[names.index(k)] = float(v)
    elif state is not None:
        s = np.asarray(state, dtype=float).ravel()
        if s.size != n:
            raise UsageError(f"state: {n} values expected, got {s.size}")
        x0 = s.copy()
    if not np.isfinite(x0).all():
        raise UsageError("the operating point is not finite")
    if sc.law == "exponential" and _rho_base(x0[:3]) <= RHO_FLOOR**4:
        raise UsageError("the ρ-exponential law (70) is not differentiable where η = 0 (the origin of the pose): "
                         "linearise it at another pose (state={...})")
    p = _params(sc, controller)
    jac_f, jac_y, gain = _functions(c)
    A, xdot0 = (np.array(v) for v in jac_f(x0, t, p))
    Cp, Cc, ep, ec = (np.array(v) for v in jac_y(x0, t, p))
    B = np.array(gain(x0, t, p))
    C = np.vstack([Cp, Cc])
    keep = slice(0, first_weight) if freeze_weights else slice(0, n)
    A, B, C, xdot0 = A[keep, keep], B[keep], C[:, keep], xdot0.ravel()[keep]
    D = np.zeros((C.shape[0], B.shape[1]))  # no output reads τ̄_d
    return Linearization(
        A=A, B=B, C=C, D=D, state_names=names[keep],
        input_names=tuple(f"tau_d_{i + 1}" for i in range(B.shape[1])),
        output_names=output_names(sc, Cp.shape[0], Cc.shape[0]), x0=x0, t=float(t), xdot0=xdot0,
        y0=np.concatenate([ep.ravel(), ec.ravel()]), kind="equilibrium" if sc.law in POINT_LAWS else "reference",
        design=sc.name, controller=controller)
