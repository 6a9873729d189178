"""Simulation of the closed loop: fixed-step RK4 without a Python loop per step (CasADi
`mapaccum`), CVODES as the reference, metrics per controller."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from ..cache import key as cache_key
from ..cache import memo
from ..errors import UsageError
from ..model import lowering
from ..model.references import Reference
from ..model.symbols import t as t_sym
from .closed_loop import MODES, ClosedLoopModel, build, build_tracking, platform_of, switches, tracking_parts
from .scenario import Design


@dataclass(frozen=True)
class Compiled:
    """The lowered CasADi functions of one closed loop: its model, the right-hand side (x, t, p) -> ẋ, the outputs
    (x, t, p) -> τ, e_p, …, and the RK4 step (x, t, dt, p) -> x_next."""
    model: ClosedLoopModel
    rhs: ca.Function  # (x, t, p) -> xdot
    outputs: ca.Function  # (x, t, p) -> tau, e_p, e_c, nu_c, V, Z_norm, g
    step: ca.Function  # (x, t, dt, p) -> x_next, one RK4 step


def rk4(rhs: ca.Function, name: str = "closed_loop_step") -> ca.Function:
    """One classical RK4 step of ``rhs`` as a CasADi Function (x, t, dt, p) -> x + h/6(k1 + k4) + h/3(k2 + k3),
    with what the stages share merged."""
    n, n_p = rhs.size1_in(0), rhs.size1_in(2)
    X, T, DT, P = ca.SX.sym("x", n), ca.SX.sym("t"), ca.SX.sym("dt"), ca.SX.sym("p", n_p)
    k1 = rhs(X, T, P)
    k2 = rhs(X + DT / 2 * k1, T + DT / 2, P)
    k3 = rhs(X + DT / 2 * k2, T + DT / 2, P)
    k4 = rhs(X + DT * k3, T + DT, P)
    # ca.cse merges what the four stages share: the parameter-only terms, sin/cos of t + dt/2
    return ca.Function(name, [X, T, DT, P], [ca.cse(X + DT / 6 * (k1 + k4) + DT / 3 * (k2 + k3))],
                       ["x", "t", "dt", "p"], ["x_next"])


@cache
def compiled(law: str, n_hidden: int, reference: Reference | None = None,
             input_scale: tuple[float, ...] | None = None) -> Compiled:
    """The lowered functions of the closed loop for a law, N_h, (for ``tracking``) the reference curve and the NN's
    input scaling (None: the paper's input) (cached: lowering runs once per process, and its functions are kept on
    disk: :mod:`nnstab_sym.cache`)."""
    parts = (law, n_hidden, reference) if input_scale is None else (law, n_hidden, reference, input_scale)
    return _lowered(build(law, n_hidden, reference, input_scale), "integrate.compiled", parts)


def _lowered(m: ClosedLoopModel, kind: str, parts: tuple) -> Compiled:
    """:func:`lower` of m, its three functions from the disk when the inputs ``parts`` that m was built from were
    lowered before (CasADi functions pickle as their serialization)."""
    fns = memo(kind, parts, lambda: _functions(lower(m)))
    return Compiled(m, *fns)


def _functions(c: Compiled) -> tuple[ca.Function, ca.Function, ca.Function]:
    return c.rhs, c.outputs, c.step


def lower(m: ClosedLoopModel) -> Compiled:
    """A closed loop lowered to CasADi: its right-hand side, its outputs and the RK4 step."""
    ins = [("x", m.state), ("t", [t_sym]), ("p", m.params)]
    rhs = lowering.function("closed_loop_rhs", ins, [("xdot", m.rhs)], m.stages)
    outs = lowering.function("closed_loop_outputs", ins, list(m.outputs.items()), m.stages)
    return Compiled(m, rhs, outs, rk4(rhs))


def compiled_for(sc: Design) -> Compiled:
    """The lowered functions of a scenario's closed loop (its law, N_h, reference and NN input scaling)."""
    if not sc.platform_decl.paper_base:
        return compiled_platform(sc.platform_ref, sc.n_hidden, sc.curve)
    return compiled(sc.law, sc.n_hidden, sc.curve, sc.input_scale)


_COMPILED: dict[str, Compiled] = {}


def compiled_platform(platform: str, n_hidden: int, reference: Reference) -> Compiled:
    """The lowered functions of the NN tracking loop on another platform (:func:`build_tracking`), kept in memory and
    on disk by the platform's content (a platform file edited since is lowered again)."""
    parts = tracking_parts(platform, n_hidden, reference)
    k = cache_key("integrate.compiled_platform", parts)
    if k not in _COMPILED:
        _COMPILED[k] = _lowered(build_tracking(platform, n_hidden, reference), "integrate.compiled_platform", parts)
    return _COMPILED[k]


def param_vector(sc: Design, mode: str) -> np.ndarray:
    """The closed-loop parameter vector p of a scenario for one controller (order of ``params_spec()``; the
    controller switches c_nn, c_or, c_ff, c_fb, c_rob set by the mode)."""
    values = sc.param_values()
    values.update({k: float(v) for k, v in switches(mode).items()})
    return np.array([values[p.name] for p in sc.spec()], dtype=float)


def initial_state(sc: Design) -> np.ndarray:
    """The initial closed-loop state of a scenario: pose, ν, x_r, Ŵ(0) = 0, V̂(0) uniform in ±V_scale (seeded)."""
    rng = np.random.default_rng(sc.weights_seed)
    nh, n = sc.n_hidden, len(sc.velocity)
    W0 = np.zeros((nh + 1) * n)  # Ŵ(0) = 0
    V0 = rng.uniform(-sc.V_scale, sc.V_scale, (1 + 3 * n) * nh)  # V̂(0) small and random
    # the law's states (the paper's loop keeps x_r of (23b); path following the target's path parameter λ there),
    # each from the scenario attribute its law names
    extra = [getattr(sc, name) for name in sc.shape.extra_initial]
    return np.concatenate([sc.pose, sc.velocity, extra, W0, V0])


@dataclass
class Trajectory:
    """One simulated run of one controller, logged every ``log_every`` steps (initial state included).

    Every series also has one name, the same in ``columns()``, ``to_pandas()``, ``trajectory.csv`` and ``tr["x"]`` /
    ``signal()``: ``t``, ``x``, ``y``, ``theta``, the velocities and law state by their state names (``lambda`` for the
    path parameter), the torques by ``tau_names``, ``e1``–``e3``, the velocity errors ``e4``, ``e5`` on the paper's base
    (``ec_1``, … elsewhere), ``V``, ``Z_norm``, ``g``, the weights ``W_i_j``, ``V_i_j`` and any other output as
    ``<name>_<i>`` (``nu_c_1``); ``units`` gives their SI units.

    Attributes
    ----------
    mode : str
        The controller (a name of ``MODES``).
    t : numpy.ndarray
        Logged times (s), shape (n,).
    X : numpy.ndarray
        The closed-loop state, shape (n, n_state), in the order of ``state_names``: the pose ``x_c``, ``y_c`` (m),
        ``theta`` (rad), the velocities ``v_L`` (m/s) and ``omega`` (rad/s), ``x_r`` of (23b), then Ŵ and V̂ row-major
        as ``W_i_j``, ``V_i_j``.
    out : dict of str to numpy.ndarray
        Each output of the loop (``tau`` (N m), ``e_p`` (19), ``e_c`` (24), ``nu_c`` (21), ``V`` (45), ``Z_norm``
        (‖Ẑ‖_F), ``g`` (23c)) as an (n, k) array.
    state_names : tuple of str
        The names of the columns of ``X``.
    tau_names : tuple of str
        The platform's actuators (``tau_R``, ``tau_L`` on the paper's base).
    """

    mode: str
    t: np.ndarray  # (n,)
    X: np.ndarray  # (n, n_state)
    out: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (n, k)
    state_names: tuple[str, ...] = ()
    tau_names: tuple[str, ...] = ()

    def _paper_base(self) -> bool:
        """The paper's base: two torques, the loop's own state x_r (or the path's λ) after pose and ν."""
        n = self.out["tau"].shape[1] if "tau" in self.out else 0
        return n == 2 and len(self.state_names) > 5 and self.state_names[5] in ("x_r", "lambda_p")

    def _state_columns(self) -> list[str]:
        names = list(self.state_names or (f"x{i}" for i in range(self.X.shape[1])))
        if self.state_names:
            names[:3] = ["x", "y", "theta"][:len(names)]
            names = ["lambda" if n == "lambda_p" else n for n in names]
        return names

    def _output_columns(self, name: str, k: int) -> list[str]:
        if name == "tau":
            return list(self.tau_names) if len(self.tau_names) == k else [f"tau_{j + 1}" for j in range(k)]
        if name == "e_p" and k == 3:
            return ["e1", "e2", "e3"]
        if name == "e_c":
            return ["e4", "e5"] if self._paper_base() else [f"ec_{j + 1}" for j in range(k)]
        if k == 1 and name in ("V", "Z_norm", "g"):
            return [name]
        return [f"{name}_{j + 1}" for j in range(k)]

    def columns(self) -> dict[str, np.ndarray]:
        """Every logged series by its name (the class docstring lists them): ``t``, the state, the outputs.

        Returns
        -------
        dict
            Name -> (n,) array, in the order: t, the state, the outputs.
        """
        cols = {"t": self.t} | {n: self.X[:, i] for i, n in enumerate(self._state_columns())}
        for k, v in self.out.items():
            cols |= dict(zip(self._output_columns(k, v.shape[1]), v.T, strict=True))
        return cols

    def csv_columns(self) -> list[str]:
        """The columns of ``trajectory.csv`` (``nnstab simulate``), in order.

        Returns
        -------
        list of str
            t, the coordinates, ν and the law's own state, the torques, e_p, e_c, V, ‖Ẑ‖ and g (names as in
            ``columns()``).
        """
        n = self.out["tau"].shape[1]
        lead = 6 if self._paper_base() else self.state_names.index("W_0_0")
        names = ["t", *self._state_columns()[:lead]]
        for k in ("tau", "e_p", "e_c", "V", "Z_norm", "g"):
            names += self._output_columns(k, self.out[k].shape[1] if k in self.out else n)
        return names

    @property
    def units(self) -> dict[str, str]:
        """The SI unit of each series of ``columns()`` whose unit the loop fixes (``""``: a pure number); a name
        missing here has no unit stated (a velocity or weight of a platform file).
        """
        u = {"t": "s", "x": "m", "y": "m", "theta": "rad", "e1": "m", "e2": "m", "e3": "rad", "g": "",
             "Z_norm": ""}
        u |= {n: "N m" for n in self._output_columns("tau", self.out["tau"].shape[1])} if "tau" in self.out else {}
        return {k: v for k, v in u.items() if k in self.columns()}

    def signal(self, name: str) -> np.ndarray:
        """One logged series by its name (``tr.signal("tau_R")``; also ``tr["tau_R"]``).

        Parameters
        ----------
        name : str
            A name of ``columns()``.

        Returns
        -------
        numpy.ndarray
            The (n,) series along ``t``.

        Raises
        ------
        KeyError
            For a name the run does not have (the message lists the known ones).
        """
        cols = self.columns()
        if name not in cols:
            raise KeyError(f"no signal {name!r} in this run (known: {', '.join(cols)})")
        return cols[name]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signal(name)

    def plot(self, *names: str, ax=None):
        """The series ``names`` (default: x, y, theta) against t on one set of axes, labelled with their units.

        Parameters
        ----------
        *names : str
            Names of ``columns()``.
        ax : matplotlib.axes.Axes, optional
            Where to draw; default a new Figure's (no pyplot: the caller's backend is left alone).

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on (``ax.figure`` is its Figure).
        """
        from matplotlib.figure import Figure

        names = names or ("x", "y", "theta")
        if ax is None:
            ax = Figure(figsize=(6, 3.2), layout="constrained").subplots()
        units = self.units
        for n in names:
            ax.plot(self.t, self.signal(n), lw=0.9, label=f"{n} ({units[n]})" if units.get(n) else n)
        ax.set_xlabel("t (s)")
        ax.set_title(f"{self.mode} controller")
        ax.legend(fontsize=7)
        return ax

    def to_pandas(self):
        """The run as a ``pandas.DataFrame``; needs pandas installed.

        Returns
        -------
        pandas.DataFrame
            One row per logged time, the columns of ``columns()``, units in ``df.attrs["units"]``.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Trajectory.to_pandas needs pandas (pip install pandas)") from None
        df = pd.DataFrame(self.columns())
        df.attrs["units"] = self.units
        return df


def actuator_names(sc: Design) -> tuple[str, ...]:
    """The platform's actuators as series names (its τ symbols: ``tau_R``, ``tau_L`` on the paper's base,
    ``tau_d``, ``tau_s`` on the tricycle)."""
    return tuple(str(s).lstrip("\\").replace("\\", "") for s in platform_of(sc.platform_ref).tau)


def _chunked(step: ca.Function, per_log: int, n_logs: int) -> ca.Function:
    n, n_p = step.size1_in(0), step.size1_in(3)
    x, t0, dt, p = ca.MX.sym("x", n), ca.MX.sym("t0"), ca.MX.sym("dt"), ca.MX.sym("p", n_p)
    inner = step.mapaccum("inner", per_log)
    grid = t0 + dt * ca.DM(np.arange(per_log)).T
    X = inner(x, grid, dt, p)
    chunk = ca.Function("chunk", [x, t0, dt, p], [X[:, -1]])
    return chunk.mapaccum("sim", n_logs)


@cache
def _sim_function(step: ca.Function, per_log: int, n_logs: int) -> ca.Function:
    return _chunked(step, per_log, n_logs)


def state_names(model: ClosedLoopModel) -> tuple[str, ...]:
    """Names of the closed-loop state entries, in order (``W_i_j``, ``V_i_j`` for the weights)."""
    return tuple(str(v) for v in model.state)


def evaluate_outputs(comp: Compiled, t: np.ndarray, X: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """The named outputs (τ, e_p, e_c, ν_c, V, ‖Ẑ‖, g) along a logged trajectory: name -> (n, k) array."""
    names = comp.outputs.name_out()
    out = {name: np.empty((len(t), comp.outputs.size1_out(i))) for i, name in enumerate(names)}
    for a in range(0, len(t), LOG_CHUNK):  # in chunks of rows: memory flat in the horizon
        b = min(a + LOG_CHUNK, len(t))
        res = _outputs_map(comp.outputs, b - a)(X[a:b].T, t[None, a:b], p)
        for i, name in enumerate(names):
            out[name][a:b] = np.array(res[i]).T
    return out


#: logged rows per CasADi call of simulate and evaluate_outputs: the functions' memory is that of a
#: chunk, not of the horizon (the results are the same numbers: each step has the same inputs)
LOG_CHUNK = 1000


@cache
def _outputs_map(outputs: ca.Function, n: int) -> ca.Function:
    return outputs.map(n)


def simulate(sc: Design, mode: str, dt: float | None = None, step: ca.Function | None = None) -> Trajectory:
    """Simulate one controller of a scenario: RK4 at ``sc.dt`` (or ``dt``, s), logging every
    ``sc.log_every`` steps; the initial state is logged too.

    ``mode`` is one of the scenario's controllers (a name of ``MODES``, listed below).
    ``step`` replaces CasADi's VM for the RK4 step (x, t, dt, p) -> x_next, e.g. the generated C
    loaded by :func:`nnstab_sym.codegen.steps.compiled_step`.
    """
    dt = sc.dt if dt is None else dt
    per_log = sc.log_every if dt == sc.dt else max(1, int(round(sc.log_every * sc.dt / dt)))
    n_logs = max(1, int(round(sc.horizon / dt)) // per_log)
    comp = compiled_for(sc)
    p, x0 = param_vector(sc, mode), initial_state(sc)
    t_logs = dt * per_log * np.arange(n_logs)
    fn = comp.step if step is None else step
    X = np.empty((n_logs + 1, len(x0)))  # filled chunk by chunk: memory flat in the horizon, one copy
    X[0], x = x0, x0
    for a in range(0, n_logs, LOG_CHUNK):
        b = min(a + LOG_CHUNK, n_logs)
        X[a + 1:b + 1] = np.array(_sim_function(fn, per_log, b - a)(x, t_logs[None, a:b], dt, p)).T
        x = X[b]
    t = np.concatenate([[0.0], t_logs + dt * per_log])
    return Trajectory(mode, t, X, evaluate_outputs(comp, t, X, p), state_names(comp.model), actuator_names(sc))


#: the controllers' names as a docstring lists them, from the registry :data:`~.closed_loop.MODES`
CONTROLLERS_TEXT = ", ".join(f"``{m}``" for m in MODES)
simulate.__doc__ += f"\n    Controllers (``MODES``): {CONTROLLERS_TEXT}.\n"  # from the registry, not by hand


def reference(sc: Design, mode: str, t: np.ndarray) -> np.ndarray:
    """CVODES on the same right-hand side at the times t (the states there, (len(t), n)): Adams–Moulton with
    functional (fixed-point) iteration, tolerances 1e-14, no Jacobian, in chunks of REFERENCE_CHUNK times."""
    comp = compiled_for(sc)
    x, tt, p = ca.SX.sym("x", comp.model.n_state), ca.SX.sym("t"), ca.SX.sym("p", len(comp.model.params))
    # Adams + functional iteration because the loop is not stiff: max |λ| of ∂f/∂x along paper-smooth is ~20 /s at
    # N_h = 10 and 50 (check_step refuses runs RK4 is unstable on at dt), and CVODES steps ~1 ms here. CVODES's
    # default, BDF + Newton, spent its time in the Newton matrix: on paper-smooth's first 3 s at N_h = 50 (458 states)
    # 232 setups of the Jacobian and CasADi's sparse QR on its pattern (7589 nonzeros), 12-16 s against 0.2 s for
    # RK4; GMRES or BiCGStab (preconditioned by the same matrix) and csparse were no faster. Adams + functional: 0.1 s
    # solving, 0.3 s building; the whole paper-smooth run at N_h = 50: 3.9 s for both checks against 292 s, RK4 3.5 s.
    # (A stiff run would end in CVODES's too-much-work error, which the checks report, not in a wrong number.)
    # Tolerances 1e-14 (were 1e-12, ~2x the steps): within 7e-13 of RK4 at dt/16 on the pose of the committed
    # scenarios (1e-12 at N_h = 50 on 3 s), where BDF at 1e-12 was 6e-11 to 1.3e-10 off, up to half the RK4 error
    # the check reports (and 6x it at N_h = 50 on 3 s).
    # The output grid in chunks of REFERENCE_CHUNK times, CVODES restarted from its own state at each: one call
    # over 30 000 output times (300 s of paper-smooth) held ~200 MiB inside the integrator.
    t = np.asarray(t, dtype=float)
    x0, pv = initial_state(sc), param_vector(sc, mode)
    rows, xk = [x0[None, :]], x0
    for a in range(0, len(t) - 1, REFERENCE_CHUNK):
        b = min(a + REFERENCE_CHUNK, len(t) - 1)
        tc = ca.SX.sym("t_c")  # the chunk's start time, a parameter: every full chunk shares one integrator
        key = (id(comp.rhs), tuple(np.round(t[a + 1:b + 1] - t[a], 12)))
        if key not in _REFERENCE:
            if len(_REFERENCE) > 16:
                _REFERENCE.clear()
            chunk = {"x": x, "t": tt, "p": ca.vertcat(p, tc), "ode": comp.rhs(x, tc + tt, p)}
            _REFERENCE[key] = ca.integrator("reference", "cvodes", chunk, 0.0, list(key[1]), REFERENCE_OPTS)
        sol = _REFERENCE[key](x0=xk, p=np.concatenate([pv, [t[a]]]))
        xs = np.array(sol["xf"]).T
        rows.append(xs)
        xk = xs[-1]
    return np.vstack(rows)


#: CVODES's options for the references (:func:`reference`, :func:`~.hybrid.hybrid_reference`): Adams-Moulton with
#: functional iteration, tolerances 1e-14, no Jacobian (the reasons in :func:`reference`)
REFERENCE_OPTS = {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
                  "abstol": 1e-14, "reltol": 1e-14, "max_num_steps": 20_000}
#: output times per CVODES call of :func:`reference` (memory flat in the horizon)
REFERENCE_CHUNK = 1000
_REFERENCE: dict[tuple, ca.Function] = {}


#: the metrics of point stabilisation (the paper's laws): about the ε-ball, the origin and the switch g (23c);
#: a tracking or path-following run has its own (:func:`tracking_metrics`, :func:`path_metrics`) instead
POINT_METRICS = ("time_enter_eps_ball", "time_stays_in_eps_ball", "final_distance_to_origin", "final_abs_theta",
                 "g_switches")


def metrics(sc: Design, tr: Trajectory) -> dict[str, float | bool | None]:
    """Per-run metrics: final ‖e_p‖, max |τ| (N m), max ‖Ẑ‖, RMS ‖e_c‖ and whether everything stayed finite;
    point stabilisation adds the times of entering and of staying in the ε-ball (s), final distance and |θ| and
    the number of switches of g (:data:`POINT_METRICS`), tracking and path following their own."""
    eps = sc.param_values().get("eps", 0.0)  # no ε-ball on a tracking-only platform
    ep = np.linalg.norm(tr.out["e_p"], axis=1)
    ec = np.linalg.norm(tr.out["e_c"], axis=1)
    inside = ep < eps if eps > 0 else np.zeros_like(ep, dtype=bool)
    enter = float(tr.t[np.argmax(inside)]) if inside.any() else None
    stays = None
    if inside.any() and inside[-1]:
        last_out = np.where(~inside)[0]
        stays = float(tr.t[last_out[-1] + 1]) if len(last_out) else 0.0
    finite = bool(np.isfinite(tr.X).all() and all(np.isfinite(v).all() for v in tr.out.values()))
    m = {
        "final_ep_norm": float(ep[-1]),
        "time_enter_eps_ball": enter,
        "time_stays_in_eps_ball": stays,
        "final_distance_to_origin": float(np.hypot(tr.X[-1, 0], tr.X[-1, 1])),
        "final_abs_theta": float(abs(tr.X[-1, 2])),
        "max_abs_tau": float(np.abs(tr.out["tau"]).max()),
        "max_Z_norm": float(tr.out["Z_norm"].max()),
        "rms_ec_norm": float(np.sqrt(np.mean(ec**2))),
        "g_switches": int(np.count_nonzero(np.diff((tr.out["g"][:, 0] != 0).astype(int)))),
        "finite": finite,
    }
    if sc.law == "tracking":
        return {k: v for k, v in m.items() if k not in POINT_METRICS} | tracking_metrics(sc, tr) | range_metrics(sc, tr)
    if sc.law == "path":
        return {k: v for k, v in m.items() if k not in POINT_METRICS} | path_metrics(sc, tr) | range_metrics(sc, tr)
    return m | range_metrics(sc, tr)


def _ranges_of(platform_ref: str) -> tuple[tuple[int, str, float, float], ...]:
    """The declared coordinate ranges of a scenario's platform: (column of the state, name, lo, hi) in the order
    of q (the coordinates are the state's first entries); cached by the platform file's content, not its path (a
    file edited since is read again)."""
    path = Path(platform_ref)
    return _ranges_from(platform_ref, path.read_bytes() if platform_ref.endswith(".toml") and path.is_file() else b"")


@cache
def _ranges_from(platform_ref: str, content: bytes) -> tuple[tuple[int, str, float, float], ...]:
    plat = platform_of(platform_ref)
    return tuple((i, str(s), float(plat.ranges[s][0]), float(plat.ranges[s][1]))
                 for i, s in enumerate(plat.q) if s in plat.ranges)


def range_metrics(sc: Design, tr: Trajectory) -> dict[str, object]:
    """On a platform that declares coordinate ranges (its model and claims hold only there): ``coordinate_extents``
    (name -> [min, max] over the logged samples) and ``left_range``, None while every logged sample is inside each
    range, else the first exit: {coordinate, t (s), value, range}. Nothing on a platform without ranges."""
    ref = getattr(sc, "platform_ref", None)  # a study's stand-in for a point-stabilization scenario has none
    ranges = _ranges_of(ref) if ref is not None else ()
    if not ranges:
        return {}
    extents, exits = {}, []
    for i, name, lo, hi in ranges:
        x = tr.X[:, i]
        extents[name] = [float(np.nanmin(x)), float(np.nanmax(x))]
        out = ~((x >= lo) & (x <= hi))  # nan counts as out
        if out.any():
            k = int(np.argmax(out))
            exits.append({"coordinate": name, "t": float(tr.t[k]), "value": float(x[k]), "range": [lo, hi]})
    first = min(exits, key=lambda e: e["t"]) if exits else None
    return {"coordinate_extents": extents, "left_range": first}


def tracking_metrics(sc: Design, tr: Trajectory) -> dict[str, float | None]:
    """Tracking of a reference curve: the position error ‖(e1, e2)‖ (m) of (19) — RMS and max after the
    transient, the time from which it stays within the band — and max |e3| (rad) after the transient."""
    ref = sc.curve
    pos = np.hypot(tr.out["e_p"][:, 0], tr.out["e_p"][:, 1])
    after = tr.t >= ref_transient(sc)
    within = _time_within(tr.t, pos, ref_band(sc))
    return {"rms_position_error_after_transient": float(np.sqrt(np.mean(pos[after] ** 2))) if after.any() else None,
            "max_position_error_after_transient": float(pos[after].max()) if after.any() else None,
            "max_abs_e3_after_transient": float(np.abs(tr.out["e_p"][after, 2]).max()) if after.any() else None,
            "time_within_band": within, "reference_kind": ref.name}


def _time_within(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """The time from which err stays below band to the end (None: not below it at the end)."""
    out_band = np.nonzero(err >= band)[0]
    if not len(out_band):
        return 0.0
    return None if out_band[-1] == len(err) - 1 else float(t[out_band[-1] + 1])


def path_metrics(sc: Design, tr: Trajectory) -> dict[str, float | None]:
    """Path following: the cross-track error |y1| (m) — RMS and max after the transient, the time from which it
    stays within the band —, the RMS along-track error |s1| (m) and max |θ̃| (rad) after the transient, and the
    mean speed along the path (m/s, the target's arc length over the time after the transient)."""
    ep = tr.out["e_p"]
    cross = np.abs(ep[:, 1])
    after = tr.t >= ref_transient(sc)
    within = _time_within(tr.t, cross, ref_band(sc))
    if not after.any():
        return {"rms_cross_track_error_after_transient": None, "max_cross_track_error_after_transient": None,
                "rms_along_track_error_after_transient": None, "max_abs_heading_error_after_transient": None,
                "time_within_band": within, "mean_path_speed_after_transient": None, "reference_kind": sc.curve.name}
    f = sc.curve.numeric()
    lam = tr.X[after, 5]
    xy = np.column_stack([f["x"](lam), f["y"](lam)])
    length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    span = float(tr.t[after][-1] - tr.t[after][0])
    return {"rms_cross_track_error_after_transient": float(np.sqrt(np.mean(cross[after] ** 2))),
            "max_cross_track_error_after_transient": float(cross[after].max()),
            "rms_along_track_error_after_transient": float(np.sqrt(np.mean(ep[after, 0] ** 2))),
            "max_abs_heading_error_after_transient": float(np.abs(ep[after, 2]).max()),
            "time_within_band": within,
            "mean_path_speed_after_transient": length / span if span > 0 else None,
            "reference_kind": sc.curve.name}


def ref_transient(sc: Design) -> float:
    """The transient (s) after which tracking errors are measured (the design's ``[task] transient``)."""
    return sc.transient


def ref_band(sc: Design) -> float:
    """The band (m) for ``time_within_band`` (the design's ``[task] band``)."""
    return sc.band


#: |1 + z + z²/2 + z³/6 + z⁴/24| = 1 on the negative real axis at z ≈ −2.785
RK4_REAL_LIMIT = 2.785


def check_step(sc: Design) -> float:
    """Refuse a step dt that makes RK4 unstable for the fastest mode of the closed loop linearised
    at the start (the eigenvalues λ of ∂f/∂x at x(0), t = 0, each controller); returns max |λ|·dt.
    Builds the model (seconds): call it after :meth:`Design.check_sizes`, before simulating.

    Parameters
    ----------
    sc : Design
        The design, its sizes already checked.

    Returns
    -------
    float
        max |λ|·dt over the controllers (below 2.785 for every mode RK4 damps).
    """
    src = sc.source or "<scenario>"
    comp = compiled_for(sc)
    x, t, p = ca.SX.sym("x", comp.model.n_state), ca.SX.sym("t"), ca.SX.sym("p", comp.rhs.size1_in(2))
    jac = ca.Function("rk4_jacobian", [x, t, p], [ca.jacobian(comp.rhs(x, t, p), x)])
    worst = 0.0
    for mode in sc.controllers:
        x0, p0 = initial_state(sc), param_vector(sc, mode)
        if not np.isfinite(np.array(comp.rhs(x0, 0.0, p0))).all():
            raise UsageError(f"{src}: the {mode} loop's right-hand side is not finite at the start "
                             "(initial.pose, initial.velocity or params too large?)")
        J = np.array(jac(x0, 0.0, p0))
        if not np.isfinite(J).all():  # e.g. exp overflow in a derivative: CVODES would fail on it too
            raise UsageError(f"{src}: the Jacobian of the {mode} loop is not finite at the start "
                             "(initial.pose, initial.velocity or params too large?)")
        lam = np.linalg.eigvals(J)
        z = lam * sc.dt
        growth = np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
        unstable = (growth > 1 + 1e-9) & (lam.real < 0)
        if unstable.any():
            fast = float(np.abs(lam[unstable]).max())
            raise UsageError(f"{src}: sim.dt = {sc.dt} makes RK4 unstable for the fastest mode of the {mode} loop at "
                             f"the start (|λ| = {fast:.3g} 1/s): take sim.dt < {RK4_REAL_LIMIT / fast:.3g}")
        worst = max(worst, float(np.abs(z).max()))
    return worst
