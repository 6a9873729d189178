"""Studies: fleets of runs of one scenario (`nnstab study FILE`).

A study file (TOML, read as data) names a design file (:mod:`.design`) and varies its initial pose,
plant parameters (mismatch, friction, disturbance) and gains over grids and seeded distributions::

    name = "basin-paper-smooth"
    design = "../designs/paper-smooth.toml"     # relative to the study file (older name: scenario)
    controllers = ["nn"]                          # each design point runs under each controller
    seed = 0                                      # run i draws from default_rng([seed, i])
    samples = 1                                   # random draws per grid point
    [sim]                                         # overrides of the scenario's [sim] (horizon, dt, log_every)
    horizon = 20.0
    [vary]                                        # pose x, y, theta; v_L, omega, x_r; weights_seed; any parameter
    x = { grid = [-1.5, 1.5, 7] }                 # linspace(a, b, n); the grids form a full product
    theta = { values = [0.0, 1.5708] }
    m = { uniform = [5.0, 15.0] }                 # or normal = [mean, sd], loguniform = [a, b]
    [dask]                                        # optional: run the chunks on a Dask cluster
    scheduler = "tcp://host:8786"

Each run's random draws come from its own generator (seed, run index), so the table does not depend
on the chunking or on where the chunks run.  The runs go through a runner (law, X0, P, dt, n_logs,
log_every, eps) -> metrics in the order of :data:`METRIC_NAMES`: the batched C of
:mod:`nnstab_sym.codegen.batched` (injected by the CLI / API: this stage does not import codegen),
or :func:`vm_runner`, CasADi's VM run by run (slow; for checks).
"""

from __future__ import annotations

import io
import math
import os
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from .. import limits
from ..errors import UsageError
from ..paths import display_path
from . import design as design_mod
from . import scenario as scenario_mod
from .closed_loop import LAW_RECORDS, MODES, PAPER_LAWS, SWITCHES, params_spec
from .integrate import initial_state, param_vector

METRIC_NAMES = ("final_ep_norm", "time_enter_eps_ball", "time_stays_in_eps_ball", "final_distance_to_origin",
                "final_abs_theta", "max_abs_tau", "max_Z_norm", "rms_ec_norm", "g_switches", "finite")
#: the metrics of a study of a tracking design (law = "tracking"), in the order of its runner's columns: those of
#: integrate.tracking_metrics, with final ||e_p||, max |tau_i|, max ||Z^|| and finiteness of integrate.metrics
TRACKING_METRIC_NAMES = ("rms_position_error_after_transient", "max_position_error_after_transient",
                         "max_abs_e3_after_transient", "time_within_band", "final_ep_norm", "max_abs_tau",
                         "max_Z_norm", "finite")
STATE_VARS = {"x": 0, "y": 1, "theta": 2, "v_L": 3, "omega": 4, "x_r": 5}
KINDS = ("grid", "values", "uniform", "normal", "loguniform")
TOP_KEYS = {"name", "description", "design", "scenario", "controllers", "seed", "samples", "chunk", "sim", "vary",
            "dask", "worst"}
SIM_KEYS = {"horizon", "dt", "log_every"}
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Variable:
    """One varied quantity: a grid / list of values (part of the full product) or a distribution."""
    name: str
    kind: str
    args: tuple

    @property
    def is_grid(self) -> bool:
        """True for a grid or a list of values (an axis of the full product), False for a distribution."""
        return self.kind in ("grid", "values")

    def points(self) -> np.ndarray:
        """The values of a grid (linspace(a, b, n)) or of a list of values."""
        if self.kind == "grid":
            a, b, n = self.args
            return np.linspace(a, b, int(n))
        return np.array(self.args, dtype=float)

    def draw(self, rng: np.random.Generator) -> float:
        """One draw of a distribution from `rng`: uniform(a, b), normal(mean, sd) or loguniform(a, b)."""
        a, b = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a, b))
        if self.kind == "normal":
            return float(rng.normal(a, b))
        return float(np.exp(rng.uniform(math.log(a), math.log(b))))


@dataclass
class Study:
    """A study, validated: the scenario it varies (with its [sim] overrides), the controllers, seed, draws per grid
    point, runs per chunk, the varied quantities, the Dask scheduler and how many worst runs to replay."""
    name: str
    description: str
    scenario: scenario_mod.Design
    scenario_path: Path
    controllers: list[str]
    seed: int = 0
    samples: int = 1
    chunk: int = 64
    variables: list[Variable] = field(default_factory=list)
    scheduler: str | None = None
    worst: int = 5
    source: str = "<study>"

    @property
    def n_logs(self) -> int:
        """Logged rows of one run after the initial state: n_steps // log_every, at least 1."""
        sc = self.scenario
        return max(1, sc.n_steps // sc.log_every)

    @property
    def tracking(self) -> bool:
        """True for a study of a tracking design (law = "tracking": tracking metrics and success), False for the
        paper's point stabilization."""
        return self.scenario.law == "tracking"

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The names of the runner's metric columns: METRIC_NAMES, or TRACKING_METRIC_NAMES for a tracking design."""
        return TRACKING_METRIC_NAMES if self.tracking else METRIC_NAMES

    @property
    def n_runs(self) -> int:
        """Runs of the study: samples × controllers × the product of the grid sizes."""
        n = self.samples * len(self.controllers)
        for v in self.variables:
            if v.is_grid:
                n *= len(v.points())
        return n


def _fail(src: str, msg: str) -> UsageError:
    return UsageError(f"{src}: {msg}")


def _number(src: str, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _fail(src, f"{key} must be a finite number, got {v!r}")
    return float(v)


def _int(src: str, key: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise _fail(src, f"{key} must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def state_vars(sc: scenario_mod.Design) -> dict[str, int]:
    """The initial-state quantities a study of `sc` varies, by name -> index in the closed-loop state: the paper's
    x, y, theta, v_L, omega, x_r; for a tracking design the platform's coordinates and velocities by the model's
    names (x_c, y_c, theta, v_L, omega on diffdrive; v_x, v_y on omni; ...); not the inert x_r slot of the paper
    loop under the tracking law (varying it would change nothing)."""
    if sc.law != "tracking":
        return dict(STATE_VARS)
    own = {st.name for st in LAW_RECORDS[sc.law].states}  # the paper loop's inert x_r slot is not one of them
    names = sc.shape.names[:sc.shape.i_w]
    return {n: i for i, n in enumerate(names) if i < sc.shape.i_extra or n in own}


def _variable(src: str, name: str, spec: Any, sc: scenario_mod.Design | None = None) -> Variable:
    paper = sc is not None and sc.platform_decl.paper_base
    unread = set(LAW_RECORDS[sc.law].unread) if paper else set()  # gains the law does not read
    if sc is None or sc.law != "tracking":
        known = set(STATE_VARS) | {"weights_seed"} | {p.name for p in params_spec()} - set(SWITCHES) - {"eps"} - unread
        if name not in known:
            raise _fail(src, f"vary.{name}: unknown quantity (known: pose x, y, theta, v_L, omega, x_r, "
                             "weights_seed, or a closed-loop parameter the design's law reads but eps and the "
                             "switches c_*)")
    else:
        states = list(state_vars(sc))
        known = set(states) | {"weights_seed"} | {p.name for p in sc.spec()} - set(SWITCHES) - unread
        if name not in known:
            raise _fail(src, f"vary.{name}: unknown quantity for {sc.platform} (known: {', '.join(states)}, "
                             "weights_seed, or a parameter of the design but the switches c_*)")
    key = f"vary.{name}"
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in KINDS:
        raise _fail(src, f"{key} must be a table with one of {', '.join(KINDS)}, got {spec!r}")
    kind, args = next(iter(spec.items()))
    if not isinstance(args, list):
        raise _fail(src, f"{key}.{kind} must be a list, got {args!r}")
    if kind == "grid":
        if len(args) != 3:
            raise _fail(src, f"{key}.grid must be [start, stop, count], got {args!r}")
        a, b = _number(src, key, args[0]), _number(src, key, args[1])
        n = _int(src, f"{key}.grid count", args[2], 1, 10_000)
        out = (a, b, n)
    elif kind == "values":
        if not args:
            raise _fail(src, f"{key}.values must not be empty")
        out = tuple(_number(src, key, a) for a in args)
    else:
        if len(args) != 2:
            raise _fail(src, f"{key}.{kind} must be a list of 2 numbers, got {args!r}")
        a, b = _number(src, key, args[0]), _number(src, key, args[1])
        if kind in ("uniform", "loguniform") and not a < b:
            raise _fail(src, f"{key}.{kind} needs low < high, got {args!r}")
        if kind == "loguniform" and a <= 0:
            raise _fail(src, f"{key}.loguniform needs positive bounds, got {args!r}")
        if kind == "normal" and b < 0:
            raise _fail(src, f"{key}.normal needs a standard deviation >= 0, got {args!r}")
        out = (a, b)
    if name == "weights_seed" and kind != "values":
        raise _fail(src, f"{key}: weights_seed takes values = [integers]")
    if name == "weights_seed" and not all(float(v).is_integer() and 0 <= v < 2**32 for v in out):
        raise _fail(src, f"{key}: seeds must be integers in [0, 2**32)")
    return Variable(name, kind, out)


def parse(data: dict, src: str = "<study>", base: Path | None = None) -> Study:
    """A study from the dict of a study file, validated (one-line :class:`UsageError`)."""
    if not isinstance(data, dict):
        raise _fail(src, "a study is a table")
    extra = set(data) - TOP_KEYS
    if extra:
        raise _fail(src, f"unknown field {sorted(extra)[0]}")
    if "design" in data and "scenario" in data:
        raise _fail(src, "give design (the design file it varies), not both design and scenario")
    key = "scenario" if "scenario" in data else "design"  # scenario: the older name of the key
    for k in ("name", key):
        if k not in data:
            raise _fail(src, f"missing field {k}")
        if not isinstance(data[k], str) or not data[k]:
            raise _fail(src, f"{k} must be a non-empty string")
        if not re.fullmatch(scenario_mod.NAME_PATTERN, data[k]):
            raise _fail(src, f"{k} must be one line without control or bidirectional-override characters, got "
                             f"{data[k][:60]!r}")
    if not isinstance(data.get("description", ""), str):
        raise _fail(src, "description must be a string")
    base = base or Path(".")
    sc_path = (base / data[key]) if not Path(data[key]).is_absolute() else Path(data[key])
    sc = design_mod.load(sc_path)
    if (sc.law not in PAPER_LAWS or not sc.platform_decl.paper_base) and sc.law != "tracking":
        raise _fail(src, f"studies run the paper's base with its point-stabilization laws ({', '.join(PAPER_LAWS)}) or "
                         f"a tracking design (task.kind = 'tracking'); {display_path(sc_path)} is {sc.platform} with "
                         f"law {sc.law!r}")
    if sc.input_scale is not None:  # its runners and the batched kernel are one loop per law, on the unscaled input
        raise _fail(src, f"studies run the NN on the paper's unscaled input; {display_path(sc_path)} sets "
                         "controller.input_scale")
    sim = data.get("sim", {})
    if not isinstance(sim, dict) or set(sim) - SIM_KEYS:
        bad = sorted(set(sim) - SIM_KEYS)[0] if isinstance(sim, dict) else sim
        raise _fail(src, f"sim: unknown field {bad} (known: {', '.join(sorted(SIM_KEYS))})")
    if sim:
        try:
            sc = replace(sc, **sim, reference_check=False)  # validated as a scenario would be
        except UsageError as exc:  # the study's [sim] is at fault (the design alone passed): name the study file
            msg, design = str(exc), f"{sc.source or '<scenario>'}: "
            raise _fail(src, msg[len(design):] if msg.startswith(design) else msg) from None
    controllers = data.get("controllers", [sc.controllers[0]])
    if not isinstance(controllers, list) or not controllers or any(c not in MODES for c in controllers) \
            or len(set(controllers)) != len(controllers):
        raise _fail(src, f"controllers must be a list of distinct controllers from {', '.join(MODES)}, "
                         f"got {controllers!r}")
    vary = data.get("vary", {})
    if not isinstance(vary, dict):
        raise _fail(src, "vary must be a table")
    dask = data.get("dask", {})
    if not isinstance(dask, dict) or set(dask) - {"scheduler"}:
        raise _fail(src, "dask must be a table with one key, scheduler = \"tcp://host:port\"")
    scheduler = dask.get("scheduler")
    if scheduler is not None and (not isinstance(scheduler, str) or "://" not in scheduler):
        raise _fail(src, f"dask.scheduler must be an address like tcp://host:8786, got {scheduler!r}")
    st = Study(name=data["name"], description=data.get("description", ""), scenario=sc, scenario_path=sc_path,
               controllers=list(controllers), seed=_int(src, "seed", data.get("seed", 0), 0, 2**32 - 1),
               samples=_int(src, "samples", data.get("samples", 1), 1, MAX_RUNS),
               chunk=_int(src, "chunk", data.get("chunk", 64), 1, 1 << 20),
               variables=[_variable(src, k, v, sc) for k, v in vary.items()], scheduler=scheduler,
               worst=_int(src, "worst", data.get("worst", 5), 0, 100), source=src)
    if st.n_runs > MAX_RUNS:
        raise _fail(src, f"the design has {st.n_runs} runs, over the limit of {MAX_RUNS}")
    lim = limits.current()
    if not lim.long and st.n_runs * sc.n_steps > lim.max_study_steps:
        raise _fail(src, f"samples × grid points × controllers × sim.horizon / sim.dt = {st.n_runs} runs × "
                         f"{sc.n_steps} steps = {st.n_runs * sc.n_steps:.3g} robot-steps, over the limit of "
                         f"{lim.max_study_steps:.3g} (hours of work; --allow-long lifts it)")
    return st


def load(path: str | Path) -> Study:
    """A study file (TOML), validated; its scenario path is relative to the file."""
    path = Path(path)
    return parse(scenario_mod.read_toml(path, "study"), str(path), path.parent)


# ------------------------------------------------------------------------------ the design
@dataclass
class Design:
    """The runs of a study: one row each, the varied inputs and the controller."""
    run: np.ndarray  # (n,) run index
    mode: list[str]
    values: dict[str, np.ndarray]  # variable name -> (n,) value


def design(st: Study) -> Design:
    """The runs of the study, controller by controller, grid point by grid point, draw by draw: grid values from the
    full product, the distributions drawn from default_rng([seed, run])."""
    grids = [v for v in st.variables if v.is_grid]
    rand = [v for v in st.variables if not v.is_grid]
    axes = [v.points() for v in grids]
    mesh = np.meshgrid(*axes, indexing="ij") if axes else []
    points = [m.ravel() for m in mesh]
    n_points = len(points[0]) if points else 1
    rows: dict[str, list[float]] = {v.name: [] for v in st.variables}
    modes, run = [], 0
    for mode in st.controllers:
        for j in range(n_points):
            for _s in range(st.samples):
                for v, pts in zip(grids, points, strict=True):
                    rows[v.name].append(float(pts[j]))
                rng = np.random.default_rng([st.seed, run])
                for v in rand:
                    rows[v.name].append(v.draw(rng))
                modes.append(mode)
                run += 1
    return Design(np.arange(run), modes, {k: np.array(v, dtype=float) for k, v in rows.items()})


def _weights0(sc, seed: int) -> np.ndarray:

    return initial_state(replace(sc, weights_seed=seed))


def inputs(st: Study, d: Design) -> tuple[np.ndarray, np.ndarray]:
    """The initial states X0 (n, n_state) and parameter vectors P (n, n_p) of the runs."""
    sc = st.scenario
    spec_list = sc.spec() if st.tracking else params_spec()
    names = [p.name for p in spec_list]
    states = state_vars(sc)
    base_p = {mode: param_vector(sc, mode) for mode in st.controllers}
    n = len(d.run)
    P = np.vstack([base_p[m] for m in d.mode]) if n else np.zeros((0, len(names)))
    seeds = d.values.get("weights_seed")
    if seeds is None:
        X0 = np.tile(initial_state(sc), (n, 1))
    else:
        cache = {s: _weights0(sc, int(s)) for s in np.unique(seeds)}
        X0 = np.vstack([cache[s] for s in seeds])
    for k, v in d.values.items():
        if k in states:
            X0[:, states[k]] = v
        elif k != "weights_seed":
            P[:, names.index(k)] = v
    spec = {p.name: p for p in spec_list}
    for k, v in d.values.items():
        if k in spec and spec[k].positive and not (v > 0).all():
            raise _fail(st.source, f"vary.{k} draws a value <= 0 ({v[~(v > 0)][0]:.3g}); {k} must be positive")
    return X0, P


# ------------------------------------------------------------------------------ running
def vm_runner(law: str, X0: np.ndarray, P: np.ndarray, dt: float, n_logs: int, log_every: int, eps: float,
              n_hidden: int = 10, scenario: scenario_mod.Design | None = None) -> np.ndarray:
    """The metrics of each run by CasADi's VM and :func:`~nnstab_sym.simulation.integrate.metrics`
    (as `nnstab simulate` computes them), run by run.  A tracking design is passed as `scenario` (its loop,
    transient and band): the columns are then TRACKING_METRIC_NAMES."""
    from .integrate import Trajectory, _sim_function, compiled, compiled_for, evaluate_outputs, metrics

    if law == "tracking":
        if scenario is None:
            raise UsageError("the VM runner needs the scenario of a tracking design")
        comp = compiled_for(scenario)
        sim = _sim_function(comp.step, log_every, n_logs)
        t_logs = dt * log_every * np.arange(n_logs)
        t = np.concatenate([[0.0], t_logs + dt * log_every])
        out = np.empty((len(X0), len(TRACKING_METRIC_NAMES)))
        for i, (x0, p) in enumerate(zip(X0, P, strict=True)):
            X = np.vstack([x0, np.array(sim(x0, t_logs[None, :], dt, p)).T])
            m = metrics(scenario, Trajectory("run", t, X, evaluate_outputs(comp, t, X, p)))
            out[i] = [np.nan if m[k] is None else float(m[k]) for k in TRACKING_METRIC_NAMES]
        return out
    comp = compiled(law, n_hidden)
    sim = _sim_function(comp.step, log_every, n_logs)
    t_logs = dt * log_every * np.arange(n_logs)
    t = np.concatenate([[0.0], t_logs + dt * log_every])
    out = np.empty((len(X0), len(METRIC_NAMES)))
    for i, (x0, p) in enumerate(zip(X0, P, strict=True)):
        X = np.vstack([x0, np.array(sim(x0, t_logs[None, :], dt, p)).T])
        tr = Trajectory("run", t, X, evaluate_outputs(comp, t, X, p))
        m = metrics(SimpleNamespace(param_values=lambda: {"eps": eps}, law=law), tr)
        out[i] = [np.nan if m[k] is None else float(m[k]) for k in METRIC_NAMES]
    return out


def _chunk(runner, law, X0, P, dt, n_logs, log_every, eps, scenario=None):
    if scenario is None:
        return runner(law, X0, P, dt, n_logs, log_every, eps)
    return runner(law, X0, P, dt, n_logs, log_every, eps, scenario=scenario)


@dataclass
class StudyResult:
    """The runs of a study and their metrics, (n, len(METRIC_NAMES)) in the order of METRIC_NAMES, and where they
    ran."""
    study: Study
    design: Design
    metrics: np.ndarray  # (n, len(METRIC_NAMES))
    where: str = "in-process"

    def column(self, name: str) -> np.ndarray:
        """One metric of every run, (n,), by its name in the study's metric_names."""
        return self.metrics[:, self.study.metric_names.index(name)]

    @property
    def success(self) -> np.ndarray:
        """Point stabilization: finite, and inside the ε-ball from some time to the end of the horizon.  Tracking:
        finite, and the RMS position error over the logged rows after the transient below the band."""
        if self.study.tracking:
            rms = self.column("rms_position_error_after_transient")
            with np.errstate(invalid="ignore"):
                return (self.column("finite") == 1) & (rms < self.study.scenario.band)
        return (self.column("finite") == 1) & ~np.isnan(self.column("time_stays_in_eps_ball"))


def run(st: Study, runner=vm_runner, scheduler: str | None = None, workers: int | None = None) -> StudyResult:
    """Every run of the study, in chunks of ``st.chunk`` runs: on ``workers`` threads in this process
    (default: all cores; the C runner releases the GIL), or on the Dask cluster at ``scheduler``
    (or the study's ``[dask]``).  The result does not depend on the chunking or on where it ran."""
    d = design(st)
    X0, P = inputs(st, d)
    sc = st.scenario
    eps = sc.param_values().get("eps", 0.0)
    bounds = [(i, min(i + st.chunk, len(d.run))) for i in range(0, len(d.run), st.chunk)]
    extra = (sc,) if st.tracking else ()
    args = [(runner, sc.law, X0[a:b], P[a:b], sc.dt, st.n_logs, sc.log_every, eps, *extra) for a, b in bounds]
    scheduler = scheduler or st.scheduler
    if scheduler and "://" not in scheduler:
        raise UsageError(f"the Dask scheduler must be an address like tcp://host:8786, got {scheduler!r}")
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise UsageError("--scheduler needs Dask distributed: pip install 'nnstab-sym[dask]'") from None
        try:
            client = Client(scheduler, timeout=10)
        except OSError as exc:
            raise UsageError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        try:
            futures = [client.submit(_chunk, *a, pure=False) for a in args]
            parts = client.gather(futures)
        finally:
            client.close()
        where = f"Dask at {scheduler}"
    else:
        n = workers or os.cpu_count() or 1
        if n == 1 or len(args) == 1:
            parts = [_chunk(*a) for a in args]
        else:
            with ThreadPoolExecutor(max_workers=n) as pool:
                parts = list(pool.map(lambda a: _chunk(*a), args))
        where = f"in-process, {n} thread{'s' if n > 1 else ''}"
    m = np.vstack(parts) if parts else np.zeros((0, len(st.metric_names)))
    return StudyResult(st, d, m, where)


# ------------------------------------------------------------------------------ the output set
STUDY_FILES = ("report.md", "results.csv", "basin.png", "histograms.png", "success_rates.png", "worst/*")
#: the entries of a study's folder (`worst` is a folder of scenario files)
STUDY_ENTRIES = tuple(n.split("/")[0] for n in STUDY_FILES)


def _g(v: float) -> str:
    return "" if math.isnan(v) else f"{v:.12g}"


def csv_text(r: StudyResult) -> str:
    """One row per run: run, controller, the varied inputs (exact), the metrics (12 digits), success."""
    names = list(r.design.values)
    out = io.StringIO()
    out.write(",".join(["run", "controller", *names, *r.study.metric_names, "success"]) + "\n")
    ok = r.success
    for i in range(len(r.design.run)):
        vals = [repr(float(r.design.values[k][i])) if k != "weights_seed" else str(int(r.design.values[k][i]))
                for k in names]
        ms = [_g(v) for v in r.metrics[i]]
        out.write(",".join([str(i), r.design.mode[i], *vals, *ms, "1" if ok[i] else "0"]) + "\n")
    return out.getvalue()


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a proportion k/n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def bins(r: StudyResult, v: Variable, n_bins: int = 8) -> list[tuple[str, np.ndarray]]:
    """Runs grouped by value of `v`: each grid value, or n_bins equal-width bins of a distribution."""
    col = r.design.values[v.name]
    if v.is_grid:
        return [(f"{x:.4g}", col == x) for x in np.unique(col)]
    lo, hi = float(col.min()), float(col.max())
    edges = np.linspace(lo, hi, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, col, side="right") - 1, 0, n_bins - 1)
    return [(f"[{edges[i]:.3g}, {edges[i + 1]:.3g}]", idx == i) for i in range(n_bins)]


def _scenario_toml(r: StudyResult, i: int) -> str:
    """The scenario file of run i: `nnstab simulate --backend batch` replays it through the study's kernel (its
    metrics are the study's row)."""
    st, sc, d = r.study, r.study.scenario, r.design
    pose = list(sc.pose)
    vel = list(sc.velocity)
    x_r = sc.x_r
    ws = sc.weights_seed
    params = dict(sc.params)
    states = state_vars(sc)  # pose, then velocity, then x_r
    for k, v in d.values.items():
        val = float(v[i])
        if k in states and states[k] < len(pose):
            pose[states[k]] = val
        elif k in states and states[k] < len(pose) + len(vel):
            vel[states[k] - len(pose)] = val
        elif k == "x_r":
            x_r = val
        elif k == "weights_seed":
            ws = int(val)
        else:
            params[k] = val

    replay = replace(sc, name=f"{st.name}-run-{i}", controllers=[d.mode[i]], pose=tuple(pose), velocity=tuple(vel),
                     x_r=x_r, weights_seed=ws, params=params, reference_check=False,  # source kept: a platform file
                     # resolves as in the design (and is written by its absolute path)
                     description=f"Run {i} of the study {st.name} ({display_path(st.source)}), replayed: "
                                 "`nnstab simulate --backend batch` gives the study's row for it.", chosen="")
    return design_mod.dumps(design_mod.to_dict(replay), header=f"replay: nnstab simulate run-{i}.toml --backend batch "
                                                        "(the study's kernel: its metrics are the row)")


def worst_runs(r: StudyResult) -> list[int]:
    """The study's worst runs: failures first, then by final ‖e_p‖ (tracking: by the RMS position error after the
    transient), largest first; ties by run index."""
    ep = np.nan_to_num(r.column("rms_position_error_after_transient" if r.study.tracking else "final_ep_norm"),
                       nan=np.inf)
    order = sorted(range(len(ep)), key=lambda i: (bool(r.success[i]), -ep[i], i))
    return order[:r.study.worst]


def report_md(r: StudyResult, figures_made: list[str], out_name: str) -> str:
    """report.md of a study: the design, the success rate with Wilson intervals (overall, per controller, per bin),
    the metrics' ranges and the worst runs with their replay files."""
    st, sc, d = r.study, r.study.scenario, r.design
    n, ok = len(d.run), r.success
    lo, hi = wilson(int(ok.sum()), n)
    on = f" on {sc.platform}" if st.tracking else ""
    lines = [f"# Study {st.name}", "", st.description, "",
             f"Design file `{display_path(st.scenario_path)}` ({sc.law} law{on}), "
             f"controllers {', '.join(st.controllers)}; "
             f"{n} runs of {sc.horizon:g} s at dt = {sc.dt:g} s ({n * st.n_logs * sc.log_every:.3g} robot-steps), "
             f"metrics at every {sc.log_every}th step as `nnstab simulate` logs them; seed {st.seed}, "
             f"{st.samples} draw(s) per grid point.", "", "## Design", "",
             "| quantity | varied as |", "|---|---|"]
    for v in st.variables:
        desc = (f"grid {v.args[0]:g} … {v.args[1]:g}, {v.args[2]} points" if v.kind == "grid"
                else f"values {', '.join(f'{a:g}' for a in v.args)}" if v.kind == "values"
                else f"{v.kind}({v.args[0]:g}, {v.args[1]:g}), per run")
        lines.append(f"| `{v.name}` | {desc} |")
    if st.tracking:
        rule = (f"A run succeeds when it stays finite and the RMS of its position error ‖(e1, e2)‖ over the logged "
                f"rows from the transient (t ≥ {sc.transient:g} s) to the end is below the band ({sc.band:g} m).")
    else:
        rule = (f"A run succeeds when it stays finite and is inside the ε-ball (‖e_p‖ < ε = "
                f"{sc.param_values()['eps']:g}) from some time to the end of the horizon.")
    lines += ["", "## Success", "", rule, "",
              f"**{int(ok.sum())} of {n} runs succeed: {ok.mean() if n else 0:.1%} "
              f"(95 % Wilson interval {lo:.1%} – {hi:.1%}).**", "", "| controller | runs | success | Wilson 95 % |",
              "|---|---|---|---|"]
    for mode in st.controllers:
        sel = np.array([m == mode for m in d.mode])
        k, nn = int(ok[sel].sum()), int(sel.sum())
        a, b = wilson(k, nn)
        lines.append(f"| {mode} | {nn} | {k / nn:.1%} | {a:.1%} – {b:.1%} |")
    for v in st.variables:
        if v.name == "weights_seed":
            continue
        lines += ["", f"Success by `{v.name}`:", "", "| bin | runs | success | Wilson 95 % |", "|---|---|---|---|"]
        for label, sel in bins(r, v):
            k, nn = int(ok[sel].sum()), int(sel.sum())
            a, b = wilson(k, nn)
            lines.append(f"| {label} | {nn} | {k / nn if nn else 0:.1%} | {a:.1%} – {b:.1%} |")
    lines += ["", "## Metrics", "", "| metric | min | median | max |", "|---|---|---|---|"]
    shown = (("rms_position_error_after_transient", "max_position_error_after_transient",
               "max_abs_e3_after_transient", "time_within_band", "final_ep_norm", "max_abs_tau", "max_Z_norm")
             if st.tracking else ("time_enter_eps_ball", "time_stays_in_eps_ball", "final_ep_norm", "max_abs_tau",
                                  "max_Z_norm", "rms_ec_norm"))
    for name in shown:
        c = r.column(name)
        c = c[~np.isnan(c)]
        stats = " | ".join(f"{v:.4g}" for v in (c.min(), np.median(c), c.max())) if len(c) else "— | — | —"
        lines.append(f"| {name} | {stats} |")
    order = "the RMS position error after the transient" if st.tracking else "final ‖e_p‖"
    lines += ["", "## Worst runs", "",
              f"Failures first, then by {order}. `nnstab simulate "
              f"{out_name}/worst/run-<i>.toml --backend batch --out FOLDER` replays run i through the study's "
              "kernel and its metrics.json gives the row of results.csv (the default `--backend vm` runs "
              "CasADi's VM with libm's exp, sin, cos: the same run to rounding, not always to the row's last "
              "digit).", "",
              ("| run | controller | inputs | RMS error after transient | within band from | max abs τ | replay |"
               if st.tracking else
               "| run | controller | inputs | final ‖e_p‖ | stays in ball from | max abs τ | replay |"),
              "|---|---|---|---|---|---|---|"]
    err_col, stay_col = (("rms_position_error_after_transient", "time_within_band") if st.tracking
                         else ("final_ep_norm", "time_stays_in_eps_ball"))
    for i in worst_runs(r):
        ins = ", ".join(f"{k} = {d.values[k][i]:.6g}" for k in d.values)
        stay = r.column(stay_col)[i]
        lines.append(f"| {i} | {d.mode[i]} | {ins} | {_g(r.column(err_col)[i])} | "
                     f"{'—' if math.isnan(stay) else f'{stay:.4g} s'} | {_g(r.column('max_abs_tau')[i])} | "
                     f"`worst/run-{i}.toml` |")
    lines += ["", "Figures: " + ", ".join(f"`{f}`" for f in figures_made) + "; one row per run in `results.csv`.", ""]
    return "\n".join(lines)

