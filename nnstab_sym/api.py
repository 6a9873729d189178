"""The public API for scripts: one function per thing a user does, each composing the stages.

Everything here is re-exported from `nnstab_sym` (``import nnstab_sym as ns``). The CLI is a thin layer over the
same stages, so a script and ``nnstab`` give the same numbers and files.

User stories (runnable versions in ``examples/``):

- own platform: declare a ``Platform``, ``check_platform(p)`` derives (7)–(9) and checks the structural claims of
  §2.2;
- own plant: ``load_design(...)``, ``with_params(design, m=15.0)``, ``simulate(...)`` gives a ``Trajectory``
  (arrays, ``.to_pandas()``), ``run_design`` all controllers with metrics and figures;
- own claim: an ``Inequality`` through ``verify_claim`` (sampling, falsification, certificate) or through a
  campaign's report (``run_campaign(c, extra_claims=[...])``);
- own controller C: ``generate_c(design)`` with the design's gains, ``write_files`` and ``build_c``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import casadi as ca
from matplotlib.figure import Figure

from .audit.claims import Result
from .audit.derivation import PAPER_PLATFORM, Derivation, derive_platform, run_derivation
from .codegen import batch_runs as _batch_runs
from .codegen import cbuild
from .codegen import generate as _generate
from .codegen import steps as _steps
from .errors import UsageError
from .model.dynamics import ReducedModel
from .model.dynamics import derive as _derive
from .model.platform_file import load_platform as _load_platform
from .model.platforms import BUILTIN, Platform, get_platform
from .output import write_set
from .paths import verify_dir
from .simulation import cstep as _cstep
from .simulation import design as _design
from .simulation import report as _scenario_report
from .simulation import study as _study
from .simulation.integrate import Trajectory, compiled_for, metrics
from .simulation.integrate import check_step as _check_step
from .simulation.integrate import simulate as _simulate
from .simulation.linearize import Linearization
from .simulation.linearize import linearize as _linearize
from .simulation.scenario import Design
from .verification import campaign as _campaign
from .verification.methods import Inequality, MethodResult
from .verification.methods import verify as _verify


# ------------------------------------------------------------------------------ model and audit
def platform(name_or_platform: str | Platform) -> Platform:
    """A built-in platform by name, or a user's platform checked for shape errors.

    Parameters
    ----------
    name_or_platform : str or Platform
        A name of ``builtin_platforms()`` (``diffdrive``, ``tricycle``, ``omni``), or a ``Platform`` declared in
        Python, which is checked by ``Platform.check``.

    Returns
    -------
    Platform
        The built-in platform, or the argument itself once checked.

    Raises
    ------
    UsageError
        When the argument is neither a string nor a ``Platform``, or names no built-in platform.
    """
    if isinstance(name_or_platform, Platform):
        name_or_platform.check()
        return name_or_platform
    if not isinstance(name_or_platform, str):
        raise UsageError(f"a platform is a built-in name or a Platform, got {type(name_or_platform).__name__}")
    return get_platform(name_or_platform)


def platform_text(p: Platform) -> str:
    """A platform declared in Python as the text of a platform file (TOML).

    Symbols whose names are not file names (e.g. LaTeX ``\\dot{x}_c``) are renamed. Written to ``robot.toml``, a
    design names it as ``[platform] file = "robot.toml"``, and ``nnstab derive --platform robot.toml`` reads it, with no
    code executed.

    Parameters
    ----------
    p : str or Platform
        The platform (a built-in name or a declaration, as for ``platform``).

    Returns
    -------
    str
        The TOML text of the platform file.
    """
    from .model.platform_file import dumps

    return dumps(platform(p))


def derive(p: str | Platform) -> ReducedModel:
    """Derive the reduced dynamics (7)–(9) of a platform.

    M(q) is the Hessian of the kinetic energy T in q̇ (1), V_m(q, q̇) comes from its Christoffel symbols, S(q) is a
    smooth basis of null(A(q)) (3), and the reduced model is M̄ = SᵀMS, V̄_m = Sᵀ(MṠ + V_mS), B̄ = SᵀB (8)–(9).

    Parameters
    ----------
    p : str or Platform
        A built-in platform's name or a declaration (see ``platform``).

    Returns
    -------
    ReducedModel
        The symbolic matrices (SymPy), of sizes n × n (M, V_m), n × (n − m) (S) and (n − m) × (n − m) (M̄, V̄_m, B̄).
    """
    return _derive(platform(p))


def check_platform(p: str | Platform) -> Derivation:
    """Derive a platform and check its structural claims (§2.2).

    The claims: SᵀAᵀ = 0, M̄ ≻ 0, dM̄/dt − 2V̄_m skew-symmetric, B̄ invertible, boundedness. For the paper's platform
    (``diffdrive`` by name) the audit of the printed equations of §2–§3.5 runs too.

    Parameters
    ----------
    p : str or Platform
        A built-in platform's name or a declaration (see ``platform``).

    Returns
    -------
    Derivation
        ``.results`` holds one ``Result`` per claim; ``.ok`` is True when every verdict is the expected one;
        ``.files(out)`` renders ``report.md`` and ``derivation.json``.
    """
    if isinstance(p, str) and p == PAPER_PLATFORM:
        return run_derivation(p)
    return derive_platform(platform(p))


def load_platform(path: str | Path) -> Platform:
    """Read a platform file (TOML).

    The file declares names, parameters, T, A(q) and B(q) as expressions; it is parsed as data, never executed
    (example: ``examples/wheeled.toml``).

    Parameters
    ----------
    path : str or pathlib.Path
        The platform file.

    Returns
    -------
    Platform
        The declaration, checked (its ``source`` is the file's path).
    """
    return _load_platform(path)


def builtin_platforms() -> list[str]:
    """Names of the built-in platforms.

    Returns
    -------
    list of str
        ``diffdrive`` (the paper's base), ``tricycle`` and ``omni``, in that order.
    """
    return list(BUILTIN)


# ------------------------------------------------------------------------------ simulation
def load_design(path: str | Path) -> Design:
    """Read a design file (TOML), validated, as the ``Design`` every stage takes.

    The file's tables are platform, task, law, controller, plant, initial and sim (see the docs' file formats page).

    Parameters
    ----------
    path : str or pathlib.Path
        The design file.

    Returns
    -------
    Design
        The validated design (its ``source`` is the file's path).
    """
    return _design.load(path)


def load_scenario(path: str | Path) -> Design:
    """Deprecated name of ``load_design`` (the same result, with a DeprecationWarning).

    Parameters
    ----------
    path : str or pathlib.Path
        The design file.

    Returns
    -------
    Design
        The validated design (its ``source`` is the file's path).
    """
    warnings.warn("nnstab_sym.load_scenario is deprecated: use load_design", DeprecationWarning, stacklevel=2)
    return load_design(path)


def parse_design(data: dict, source: str = "<design>") -> Design:
    """A design from a dict with the tables of a design file, validated like a file.

    Parameters
    ----------
    data : dict
        The tables of a design file, as ``tomllib.load`` would give them (``design_dict`` makes them).
    source : str, optional
        How error messages name the input (default ``<design>``); also the folder a platform file is relative to.

    Returns
    -------
    Design
        The validated design.
    """
    return _design.parse(data, source)


def parse_scenario(data: dict, source: str = "<design>") -> Design:
    """Deprecated name of ``parse_design`` (the same result, with a DeprecationWarning).

    Parameters
    ----------
    data : dict
        The tables of a design file.
    source : str, optional
        How error messages name the input.

    Returns
    -------
    Design
        The validated design.
    """
    warnings.warn("nnstab_sym.parse_scenario is deprecated: use parse_design (a design file's tables)",
                  DeprecationWarning, stacklevel=2)
    return parse_design(data, source)


def design_dict(design: Design, dest: str | Path | None = None) -> dict:
    """The design as the tables of a design file, which ``parse_design`` reads back to the same design.

    Parameters
    ----------
    design : Design
        The design.
    dest : str or pathlib.Path, optional
        The file the tables will be written to: a platform file is named relative to it. None: by its absolute
        path.

    Returns
    -------
    dict
        The tables ``[platform]``, ``[task]``, ``[law]``, ``[controller]``, ``[plant]``, …; ``design_text`` writes them
        as TOML.
    """
    return _design.to_dict(design, dest)


def design_text(design: Design, dest: str | Path | None = None) -> str:
    """The design as the text of a design file (TOML), which ``load_design`` reads back to the same design.

    Parameters
    ----------
    design : Design
        The design.
    dest : str or pathlib.Path, optional
        The file the text will be written to: a platform file is named relative to it. None: by its absolute path.

    Returns
    -------
    str
        The TOML text.
    """
    return _design.dumps(_design.to_dict(design, dest))


def with_params(design: Design, **values: float) -> Design:
    """A copy of a design with some closed-loop parameters replaced, validated like a design file's.

    Parameters
    ----------
    design : Design
        The design.
    **values : float
        New values by name (SI units): the gains ``k1``, ``k2``, ``k3``, ``k5``, ``k4_1``, ``k4_2``, ``kappa``, …, the
        true plant's mass ``m`` (kg), inertia ``I`` (kg m²), half axle ``R`` (m), centre-of-mass offset ``d`` (m),
        friction ``fv_1`` (N s/m), …, the nominal model's ``m_n``, …; the docs' parameter table (file formats) lists
        every name and the table it is written in.

    Returns
    -------
    Design
        The new design; ``design`` is unchanged.
    """
    return replace(design, params={**design.params, **values})


def scenario_dict(design: Design) -> dict:
    """Deprecated name of ``design_dict``: the design file's tables (no longer the older flat layout).

    Parameters
    ----------
    design : Design
        The design.

    Returns
    -------
    dict
        The tables of a design file.
    """
    warnings.warn("nnstab_sym.scenario_dict is deprecated: use design_dict (it gives a design file's tables; the "
                  "older flat layout is no longer read)", DeprecationWarning, stacklevel=2)
    return design_dict(design)


BACKENDS = ("auto", "vm", "c", "batch")


def _step(backend: str, design: Design) -> ca.Function | None:
    """The RK4 step of a backend (None for batch, which runs its own kernel)."""
    if backend == "auto":
        return _cstep.default_step(design)
    if backend == "vm":
        return compiled_for(design).step
    if backend == "c":
        return _steps.compiled_step_for(design)
    if backend == "batch":
        return None
    raise UsageError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")


def _run(design: Design, controller: str, backend: str, dt: float | None = None,
         step: ca.Function | None = None) -> Trajectory:
    if backend == "batch":
        if dt is not None and dt != design.dt:
            raise UsageError("the batch backend runs at the scenario's dt")
        return _batch_runs.trajectory(design, controller)
    return _simulate(design, controller, dt=dt, step=step if step is not None else _step(backend, design))


def simulate(design: Design, controller: str = "nn", *, backend: str = "auto", dt: float | None = None) -> Trajectory:
    """Simulate one controller of a scenario on the scenario's plant by RK4.

    Parameters
    ----------
    design : Design
        The scenario (its platform, law, plant, initial state, horizon and step).
    controller : str, optional
        A name of the controller registry ``MODES``: ``nn`` (default; the NN controller (36), (41), (43)), ``pd`` (the
        same K4 feedback only), ``oracle`` (computed torque with the exact plant), ``kinematic`` (the
        perfect-velocity torque the paper criticises).
    backend : {"auto", "vm", "c", "batch"}, optional
        ``"auto"`` (default) runs the loop's C step (built once per source in the cache folder's ``step/``) when a C
        compiler is found, else CasADi's VM (said in one line on stderr); ``"vm"`` CasADi's VM; ``"c"`` the generated
        C of ``generated/`` (built on first use); ``"batch"`` the batched kernel of the studies (one robot: a study's
        run replayed exactly).
    dt : float, optional
        The RK4 step (s); default ``design.dt``. Not with ``backend="batch"``.

    Returns
    -------
    Trajectory
        The run, logged every ``design.log_every`` steps (initial state included).
    """
    _check_step(design)
    return _run(design, controller, backend, dt)


@dataclass
class DesignRun:
    """Every controller of a design simulated on the same plant, with metrics and figures (``run_design``).

    Attributes
    ----------
    design : Design
        The design that was run.
    trajectories : dict of str to Trajectory
        One run per controller of ``design.controllers``, by name.
    metrics : dict of str to dict
        The metrics of each run (the report's table: settling times in s, final ‖e_p‖, RMS ‖e_c‖, max |τ| in N m, …).
    files : dict of str to str or bytes
        The output set ``nnstab simulate`` writes (``report.md``, ``metrics.json``, ``trajectory.csv``, PNGs).
    result : dict
        What ``metrics.json`` holds, integration checks included.
    """

    design: Design
    trajectories: dict[str, Trajectory]
    metrics: dict[str, dict]
    files: dict[str, str | bytes] = field(repr=False)
    result: dict = field(repr=False)

    @property
    def scenario(self) -> Design:
        """Deprecated name of ``design`` (the same object, with a DeprecationWarning)."""
        warnings.warn("DesignRun.scenario is deprecated: use .design", DeprecationWarning, stacklevel=2)
        return self.design

    def figures(self) -> dict[str, Figure]:
        """Figs 5–8 and the error plots of the first controller, as matplotlib Figures (those of the report).

        Each has the constrained layout engine so that its labels fit when it is shown or saved (the report's PNGs are
        cropped to their drawing instead). Made without pyplot, so no backend is switched: ``fig.savefig(...)`` writes
        one.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            By the report's file name.
        """
        figs = _scenario_report.figure_set(self.design, self.trajectories)
        for fig in figs.values():
            fig.set_layout_engine("constrained")
        return figs

    def write(self, out: str | Path) -> list[Path]:
        """Write the output set (``report.md``, ``metrics.json``, ``trajectory.csv``, PNGs) under a folder.

        Parameters
        ----------
        out : str or pathlib.Path
            The folder: new, empty, or holding only such a set (written as one unit, see ``write_files``).

        Returns
        -------
        list of pathlib.Path
            The files written, sorted.
        """
        write_set(Path(out), self.files)
        return sorted(Path(out) / name for name in self.files)


def run_design(design: Design, *, backend: str = "auto") -> DesignRun:
    """Every controller of the design, its metrics table, integration checks and report files.

    What ``nnstab simulate`` writes.

    Parameters
    ----------
    design : Design
        The design.
    backend : {"auto", "vm", "c", "batch"}, optional
        As in ``simulate``; the checks' reruns use the same step (the C step or the VM by ``"auto"`` for
        ``"batch"``).

    Returns
    -------
    DesignRun
        The runs, their metrics and the output set.
    """
    _check_step(design)
    step = _step(backend, design)
    trajs = {mode: _run(design, mode, backend, step=step) for mode in design.controllers}
    files, result = _scenario_report.render(design, trajs, step=step)
    return DesignRun(design, trajs, {m: metrics(design, tr) for m, tr in trajs.items()}, files, result)


def run_scenario(design: Design, *, backend: str = "auto") -> DesignRun:
    """Deprecated name of ``run_design`` (the same result, with a DeprecationWarning).

    Parameters
    ----------
    design : Design
        The design.
    backend : {"auto", "vm", "c", "batch"}, optional
        As in ``run_design``.

    Returns
    -------
    DesignRun
        The runs, their metrics and the output set.
    """
    warnings.warn("nnstab_sym.run_scenario is deprecated: use run_design", DeprecationWarning, stacklevel=2)
    return run_design(design, backend=backend)


def run_study(study: str | Path | _study.Study, *, backend: str = "c", scheduler: str | None = None,
              workers: int | None = None) -> _study.StudyResult:
    """Run a study: every run's metrics, in this process or on a Dask cluster.

    Parameters
    ----------
    study : str or pathlib.Path or Study
        A study file, or a loaded ``nnstab_sym.simulation.study.Study``.
    backend : {"c", "vm"}, optional
        The batched C of ``generated/`` (``"c"``, default) or CasADi's VM (``"vm"``, slow).
    scheduler : str, optional
        The address of a Dask scheduler to run the chunks on; None (default): in this process.
    workers : int, optional
        Threads in this process; default all cores.

    Returns
    -------
    nnstab_sym.simulation.study.StudyResult
        The result's ``metrics`` ((runs, metrics) array), ``success`` and ``design``;
        ``nnstab_sym.simulation.study_report.files(result)`` renders it.
    """
    st = study if isinstance(study, _study.Study) else _study.load(study)
    if backend not in ("c", "vm"):
        raise UsageError(f"backend must be 'c' or 'vm', got {backend!r}")
    from .codegen.batch_runs import runner

    return _study.run(st, runner() if backend == "c" else _study.vm_runner, scheduler=scheduler, workers=workers)


def linearize(design: Design, t: float = 0.0, *, controller: str = "nn",
              state: dict[str, float] | Sequence[float] | None = None, weights: Sequence[float] | None = None,
              freeze_weights: bool = False) -> Linearization:
    """A design's closed loop linearised about its equilibrium (point stabilisation: the origin, the weights at
    Ŵ(0) = 0, V̂(0)) or its reference at time t (tracking: A(t), B(t); path following: the target at λ = t).

    The input u is the torque disturbance τ̄_d, one per velocity channel (``tau_d_1``, …; it replaces the
    design's τ̄_d(t)); the outputs are the errors e_p and e_c (``e1``–``e5`` on the paper's base). A and C are
    CasADi's exact Jacobians of the simulator's own lowered loop, B comes from the same SymPy expressions,
    D = 0.

    Parameters
    ----------
    design : Design
        The design (``load_design``).
    t : float
        The time on the reference (s); the path parameter for path following; at an equilibrium the loop's time.
    controller : str
        ``nn`` (default), ``pd``, ``oracle`` or ``kinematic``.
    state : dict or sequence of float, optional
        The operating point: values by state name replacing those of the default point, or a full state.
    weights : sequence of float, optional
        Ŵ then V̂ row-major (default the design's initial weights).
    freeze_weights : bool
        Hold the weights fixed: A is then the block of pose, ν and the law's own state.

    Returns
    -------
    Linearization
        ``A``, ``B``, ``C``, ``D`` (NumPy) with ``state_names``, ``input_names``, ``output_names``, the point
        ``x0`` and the rate ``xdot0`` there; ``.to_statespace()`` gives a ``control.StateSpace`` (needs the
        optional extra ``nnstab-sym[control]``).
    """
    return _linearize(design, t, controller=controller, state=state, weights=weights, freeze_weights=freeze_weights)


# ------------------------------------------------------------------------------ verification
def verify_claim(claim: Inequality, samples: int = 20_000, seed: int = 0, *, starts: int = 8,
                 max_boxes: int = 200_000) -> list[MethodResult]:
    """Check an inequality claim with the three methods.

    Seeded sampling (``statistical``), IPOPT falsification from the worst points (``falsification``) and the Arb
    branch-and-bound certificate (``sound``), each as far as the claim's ``methods`` ask.

    Parameters
    ----------
    claim : Inequality
        The claim, checked first (``Inequality.check``).
    samples : int, optional
        Points of the seeded sampling (default 20 000).
    seed : int, optional
        Seed of the sampling and of the falsification's starts.
    starts : int, optional
        IPOPT starts besides the sampling's worst point: the worst of a separate seeded sample (default 8).
    max_boxes : int, optional
        The certificate's budget of boxes (default 200 000); beyond it the verdict is undecided.

    Returns
    -------
    list of MethodResult
        One per method, in the order sampling, falsification, certificate, each with its verdict and guarantee
        label.
    """
    claim.check()
    return _verify(claim, samples, seed, starts, max_boxes)


def load_campaign(path: str | Path | None = None) -> _campaign.Campaign:
    """Read a campaign file (TOML).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The file; default ``verify/campaigns/default.toml``.

    Returns
    -------
    nnstab_sym.verification.campaign.Campaign
        The validated campaign.
    """
    return _campaign.load(path or verify_dir() / "campaigns" / "default.toml")


def run_campaign(c: _campaign.Campaign, extra_claims: Sequence[Inequality] = ()) -> _campaign.CampaignResult:
    """Run a campaign: its claims, trajectory claims, mutants and gain map.

    Parameters
    ----------
    c : nnstab_sym.verification.campaign.Campaign
        The campaign (``load_campaign``).
    extra_claims : sequence of Inequality, optional
        Claims built in Python, verified and reported like the campaign's own.

    Returns
    -------
    nnstab_sym.verification.campaign.CampaignResult
        The method results of the claims and mutants and the gain map; render with ``campaign_files``.
    """
    if extra_claims:
        return _campaign.run(c, extra_claims=tuple(extra_claims))
    return _campaign.run(c)


def campaign_files(cr: _campaign.CampaignResult) -> dict[str, str | bytes]:
    """The campaign report set.

    Parameters
    ----------
    cr : nnstab_sym.verification.campaign.CampaignResult
        What ``run_campaign`` returned.

    Returns
    -------
    dict of str to str or bytes
        ``report.md``, ``results.json`` and the figures, as file name -> content.
    """
    return _campaign.files(cr)


def theorem1(design: Design | str | Path, *, target_bc: float = 0.1):
    """Theorem 1 in numbers for a design.

    The compact set U_x, the fitted ideal weights and Z_M, ε_N (sampled and IPOPT lower bound, Arb certificate), d_M,
    C0–C2 (45)–(47), b_c (56), b_z (57), b13, the claim (55)–(57) through the sound certificate, the comparison with
    the simulated run and the gain K4min (and κ) that brings b_c below ``target_bc``. Each constant carries its method
    and guarantee label.

    Parameters
    ----------
    design : Design or str or pathlib.Path
        A design, a design file, or the name of a committed design (``paper-smooth`` is
        ``verify/designs/paper-smooth.toml``).
    target_bc : float, optional
        The design direction's target for b_c (m/s, default 0.1).

    Returns
    -------
    nnstab_sym.verification.theorem1.Theorem1Result
        The constants, the certificate and the run; ``nnstab_sym.verification.theorem1_report.files(result)``
        renders what ``nnstab theorem`` writes.
    """
    from .verification import theorem1 as _theorem1

    if not isinstance(design, Design):
        path = Path(design)
        if path.suffix != ".toml" and not path.exists():
            path = verify_dir() / "designs" / f"{design}.toml"
        design = _design.load(path)
    return _theorem1.theorem1(design, _theorem1.SetSpec(target_bc=target_bc))


# ------------------------------------------------------------------------------ C
def generate_c(design: Design | None = None, only: Sequence[str] | None = None, *,
               folder: str | Path = "generated") -> dict[str, str]:
    """Every generated C file, as file name -> text; nothing is written.

    The step, controller and laws (for both of the paper's laws, or the design's own), the wrapper ``nnstab.h/.c``,
    ``nnstab_scenario.h`` with the scenario's initial state and parameters, the demo, Makefile, CMakeLists.txt and
    REPORT.md.

    Parameters
    ----------
    design : Design, optional
        The scenario whose gains, plant and initial state the C carries; default
        ``verify/designs/paper-smooth.toml``.
    only : sequence of str, optional
        Generate only these files (names as in the result); default all.
    folder : str or pathlib.Path, optional
        Where the files will be written (``write_files``): REPORT.md's build line says ``make -C <folder>``;
        default ``generated``.

    Returns
    -------
    dict of str to str
        File name -> C, header or build text.
    """
    design = design or _design.load(verify_dir() / "designs" / "paper-smooth.toml")
    return _generate.generate(design, list(only) if only else None, folder=str(folder))


def write_files(files: dict[str, str | bytes], out: str | Path) -> list[Path]:
    """Write a set of files under a folder as one unit: a reader sees the old set or the new one, never a mix.

    Parameters
    ----------
    files : dict of str to str or bytes
        File name (relative, may hold ``/``) -> content.
    out : str or pathlib.Path
        The folder: new, empty or holding only such a set (its ``build/`` is kept).

    Returns
    -------
    list of pathlib.Path
        The files written, sorted.
    """
    write_set(Path(out), files, keep=("build",))
    return sorted(Path(out) / name for name in files)


def build_c(src: str | Path, build: str | Path | None = None) -> Path:
    """Build a generated folder with its Makefile (gcc or ``$CC``, and make, needed).

    Parameters
    ----------
    src : str or pathlib.Path
        The folder ``generate_c``'s files were written to.
    build : str or pathlib.Path, optional
        Where objects and binaries go; default ``src/build``.

    Returns
    -------
    pathlib.Path
        The build folder (absolute), holding ``libnnstab.a``, ``libnnstab.so`` and ``nnstab_demo``.
    """
    src = Path(src)
    return cbuild.make(src, Path(build) if build else src / "build")


__all__ = [
    "Derivation", "Inequality", "MethodResult", "Platform", "ReducedModel", "Result", "Design", "DesignRun",
    "Trajectory", "build_c", "builtin_platforms", "campaign_files", "check_platform", "derive", "design_dict",
    "design_text", "generate_c", "load_campaign", "load_design", "load_platform", "load_scenario", "parse_design",
    "parse_scenario",
    "platform", "platform_text", "run_campaign",
    "run_design", "run_scenario",
    "run_study", "scenario_dict", "simulate", "verify_claim", "with_params", "write_files",
    "theorem1", "Linearization", "linearize",
]


def __getattr__(name: str) -> object:
    """``Scenario``, the old name of ``Design``: still given, with a DeprecationWarning."""
    if name == "Scenario":
        warnings.warn("the name Scenario is deprecated: use nnstab_sym.Design (the same class)", DeprecationWarning,
                      stacklevel=2)
        return Design
    if name == "ScenarioRun":
        warnings.warn("the name ScenarioRun is deprecated: use nnstab_sym.DesignRun (the same class)",
                      DeprecationWarning, stacklevel=2)
        return DesignRun
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
