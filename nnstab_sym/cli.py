"""The `nnstab` command line."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import __version__, cache, errors, limits, progress
from .beside import Beside
from .output import check_target, interrupted_message, write_set
from .paths import generated_dir, verify_dir


def cmd_derive(args: argparse.Namespace) -> int:
    """`nnstab derive`: derive the reduced dynamics of the built-in platforms (all, one, or a platform file's) and
    audit the paper's equations; writes report.md, derivation.json per platform. Exit 0 when every check holds, else
    1."""
    from .audit.derivation import derive_platform, platform_names, run_derivation
    from .audit.report import summary_lines

    if args.platform and args.platform.endswith(".toml"):  # a platform file: its report beside it
        from .model.platform_file import load_platform

        user = load_platform(args.platform)
        out = Path(args.out) if args.out else Path(args.platform).parent
        names, derive_one = [user.name], (lambda _name: derive_platform(user))
    else:
        out = Path(args.out) if args.out else verify_dir() / "derivation"
        names, derive_one = platform_names(args.platform), run_derivation
    files: dict[Path, str] = {}
    ok = True
    for name in names:  # each platform's folder is one output set, checked before any work
        check_target(out / name, DERIVATION_FILES)
    for name in names:
        with progress.stage(f"derive {name}"):
            d = derive_one(name)
        files |= d.files(out)
        ok &= d.ok
        print("\n".join(summary_lines(name, d.results)))
    for name in names:
        write_set(out / name, {p.name: data for p, data in files.items() if p.parent == out / name})
    print(f"wrote {len(files)} files under {out}")
    return 0 if ok else 1


DERIVATION_FILES = ("report.md", "derivation.json")
SCENARIO_FILES = ("trajectory.png", "weights.png", "torques.png", "errors.png", "metrics.json", "trajectory.csv",
                  "report.md")
CAMPAIGN_FILES = ("report.md", "results.json", "vdot_plane.png", "margins.png", "trajectories.png", "gain_map.png")
MAX_MEMORY_HELP = (f"refuse runs estimated to need more memory than this (default "
                   f"{limits.Limits.max_memory_gib:g} GiB; the estimate is in nnstab_sym/limits.py)")
ALLOW_LONG_HELP = ("lift the bounds on steps, N_h, samples, boxes and grid points that stop a typo from "
                   "becoming a run of hours, and raise the input-file size limit (memory is still checked)")


def _gib(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of GiB, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive number of GiB, got {text!r}")
    return value


def scenario_files() -> list[Path]:
    """The committed design files, verify/designs/*.toml, sorted."""
    return sorted((verify_dir() / "designs").glob("*.toml"))


def _t(v: float | None) -> str:
    return "— (not inside at the end)" if v is None else f"{v:.3g} s"


def cmd_simulate(args: argparse.Namespace) -> int:
    """`nnstab simulate`: run a scenario file under each of its controllers (CasADi's VM, the generated C step or the
    batched kernel) and write its figures, metrics, CSV and report. Exit 0 when every run stays finite (and, on a
    platform that declares coordinate ranges, inside them), else 1."""
    from .simulation import design, integrate
    from .simulation import report as scenario_report

    sc = design.load(args.scenario)  # sizes checked against the limits (--max-memory, --allow-long)
    out = Path(args.out) if args.out else Path(args.scenario).with_suffix("")
    check_target(out, SCENARIO_FILES)
    integrate.check_step(sc)
    for w in sc.warnings():
        print(f"warning: {errors.one_line(w)}", file=sys.stderr)
    t0 = time.perf_counter()
    step = None  # auto: the C step when a C compiler is found, else the VM (said in one line)
    if args.backend == "c":
        from .codegen.steps import compiled_step_for

        step = compiled_step_for(sc)
    elif args.backend == "vm":
        from .simulation.integrate import compiled_for

        step = compiled_for(sc).step
    with progress.stage(f"simulate {sc.name} ({', '.join(sc.controllers)})"):
        if args.backend == "batch":
            from .codegen.batch_runs import trajectory

            files, result = scenario_report.render(sc, {mode: trajectory(sc, mode) for mode in sc.controllers})
        else:
            files, result = scenario_report.run(sc, step=step)
    write_set(out, files, ours=SCENARIO_FILES)
    elapsed = time.perf_counter() - t0
    for mode, m in result["controllers"].items():
        if sc.law == "path":
            print(f"{sc.name} [{mode}]: RMS cross-track error after {sc.transient:g} s = "
                  f"{m['rms_cross_track_error_after_transient']:.4g} m, max |τ| = {m['max_abs_tau']:.4g}, "
                  f"within {sc.band:g} m from t = {_t(m['time_within_band'])}")
            continue
        if sc.law == "tracking":
            print(f"{sc.name} [{mode}]: RMS position error after {sc.transient:g} s = "
                  f"{m['rms_position_error_after_transient']:.4g} m, max |τ| = {m['max_abs_tau']:.4g}, "
                  f"within {sc.band:g} m from t = {_t(m['time_within_band'])}")
            continue
        print(f"{sc.name} [{mode}]: final ‖e_p‖ = {m['final_ep_norm']:.4g}, max |τ| = {m['max_abs_tau']:.4g}, "
              f"in the ε-ball from t = {_t(m['time_stays_in_eps_ball'])}")
    for k, v in result["integration"].items():
        print(f"{sc.name}: {k} = {v if isinstance(v, bool | int) else format(v, '.3g')}")
    print(f"wrote {len(files)} files under {out} ({elapsed:.1f} s)")
    left = {mode: m["left_range"] for mode, m in result["controllers"].items() if m.get("left_range")}
    for mode, e in left.items():  # the model holds only in the platform's declared ranges
        print(f"warning: {sc.name} [{mode}]: left the model's domain: {e['coordinate']} = {e['value']:.4g} at t = "
              f"{e['t']:.4g} s, outside its declared range [{e['range'][0]:g}, {e['range'][1]:g}]; exit status 1",
              file=sys.stderr)
    return 0 if all(m["finite"] for m in result["controllers"].values()) and not left else 1


def cmd_verify(args: argparse.Namespace) -> int:
    """`nnstab verify`: run a campaign file (default verify/campaigns/default.toml; --samples, --seed override it)
    and write its report. Exit code of :attr:`~.campaign.CampaignResult.exit_code` (0, 1, 4 undefined, 3
    undecided)."""
    from .verification import campaign

    path = Path(args.campaign) if args.campaign else verify_dir() / "campaigns" / "default.toml"
    c = campaign.load(path)
    if args.samples is not None:
        if args.samples <= 0:
            raise errors.UsageError(f"--samples must be positive, got {args.samples}")
        c.samples = args.samples
    if args.seed is not None:
        if not 0 <= args.seed < 2**32:
            raise errors.UsageError(f"--seed must be an integer in [0, 2**32), got {args.seed}")
        c.seed = args.seed
    out = Path(args.out) if args.out else path.with_suffix("")
    with _cwd(verify_dir().parent):
        c.check_sizes()
    check_target(out, CAMPAIGN_FILES)
    with _cwd(verify_dir().parent):  # trajectory scenarios are named relative to the project
        t0 = time.perf_counter()
        cr = campaign.run(c)
    write_set(out, campaign.files(cr), ours=CAMPAIGN_FILES)
    s = cr.summary()
    for r in cr.results:
        verdict = f"{r.verdict} (expected)" if r.verdict == "fails" and r.as_expected else r.verdict
        flag = "" if r.status == "ok" or r.claim.expected is None else f"   (expected {r.claim.expected})"
        print(f"{r.claim.id:28s} {r.method:13s} {r.guarantee:13s} {verdict}{flag}")
    print(f"mutants: {s['mutants_killed']}/{s['mutant_methods']} method runs killed; false alarms "
          f"{s['false_alarms']}/{s['true_claim_methods']}")
    print(f"wrote the report under {out} ({time.perf_counter() - t0:.1f} s)")
    return cr.exit_code  # 0 as expected, 1 a contradicted expectation or an unexpected fails, 4 undefined, 3 undecided


@contextlib.contextmanager
def _cwd(path: Path):
    old = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def cmd_codegen(args: argparse.Namespace) -> int:
    """`nnstab codegen [SCENARIO]`: generate the C (steps, controllers, laws, wrapper, the batched kernel at N_h = 10)
    for the scenario's N_h into generated/ (the default, paper-smooth) or beside the scenario; with --build, build it,
    run the demo on the scenario and compare with the VM (exit 1 beyond 1e-9 in the state)."""
    from .codegen import cbuild
    from .codegen import generate as codegen
    from .simulation import design

    default = verify_dir() / "designs" / "paper-smooth.toml"
    path = Path(args.scenario) if getattr(args, "scenario", None) else default
    sc = design.load(path)  # a design the C does not cover: generate() refuses it, before anything is written
    sc.check_sizes()
    # generated/ holds the paper-smooth design (N_h = 10); another design's C goes beside its file by default
    out = Path(args.out) if args.out else generated_dir() if path.resolve() == default.resolve() \
        else path.with_name(f"{path.stem}-c")
    ours = codegen.file_names(sc)  # the generator's own list (a design no C covers: one line, before any work)
    check_target(out, ours, keep=("build",))
    with progress.stage("codegen: lower and generate C"):
        # REPORT.md's build line names the folder as given (relative to where the command ran)
        files = codegen.generate(sc, args.only, folder="generated" if out == generated_dir() else str(out))
    # --only regenerates just those files: the set's other files stay as they are
    others = tuple(n for n in ours if n not in files) if args.only else ()
    write_set(out, files, keep=("build", *others), ours=ours)
    print(f"wrote {len(files)} files under {out}")
    if not args.build:
        return 0
    with progress.stage("codegen: build with make"):
        build = cbuild.make(out, out / "build")
    t0 = time.perf_counter()
    demo = cbuild.run_demo(build, build / "demo.csv")
    print(f"built with make; the C demo ran in {time.perf_counter() - t0:.2f} s (including writing its CSV)")
    from .simulation.integrate import simulate

    ref = simulate(sc, "nn")
    diff = float(np.abs(demo[:, 1:] - ref.X[:, :demo.shape[1] - 1]).max())  # the demo's columns: t, then the state
    print(f"C demo vs `nnstab simulate` (CasADi VM) on {sc.name}: max abs state difference {diff:.3g}")
    return 0 if diff < 1e-9 else 1


def study_runner(backend: str):
    """The runner of a study: the batched C of generated/ (default) or CasADi's VM run by run."""
    from .simulation.study import vm_runner

    if backend == "vm":
        return vm_runner
    from .codegen.batch_runs import runner

    return runner()


def cmd_study(args: argparse.Namespace) -> int:
    """`nnstab study`: run a study file (batched C or the VM, in threads or on Dask) and write its report, CSV,
    figures and worst-run scenarios. Exit 0."""
    from . import progress
    from .paths import display_path
    from .simulation import study, study_report

    st = study.load(args.study)
    out = Path(args.out) if args.out else Path(args.study).with_suffix("")
    check_target(out, study.STUDY_FILES)
    if args.workers is not None and args.workers < 1:
        raise errors.UsageError(f"--workers must be at least 1, got {args.workers}")
    t0 = time.perf_counter()
    with progress.stage(f"study {st.name}: {st.n_runs} runs"):
        r = study.run(st, study_runner(args.backend), scheduler=args.scheduler, workers=args.workers)
    files = study_report.files(r, out_name=display_path(out))
    write_set(out, files, ours=study.STUDY_ENTRIES)
    ok = r.success
    print(f"{st.name}: {int(ok.sum())}/{len(ok)} runs succeed ({r.where}, {time.perf_counter() - t0:.1f} s)")
    print(f"wrote {len(files)} files under {out}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """`nnstab bench`: measure speeds and write bench.md, bench.json (machine-dependent). Exit 0."""
    import json

    from .codegen import bench

    out = Path(args.out) if args.out else verify_dir() / "bench"
    check_target(out, ("bench.md", "bench.json"))
    if getattr(args, "only", None) == "verifier":  # the verifier's rows again, the others from the committed table
        committed = verify_dir() / "bench" / "bench.json"
        if not committed.exists():
            raise errors.UsageError(f"--only verifier keeps the other rows of {committed}, which does not exist")
        r = bench.verifier_only(json.loads(committed.read_text()))
    else:
        r = bench.run()
    write_set(out, {"bench.md": bench.markdown(r), "bench.json": json.dumps(r, indent=2) + "\n"})
    print(bench.markdown(r))
    return 0


THEOREM_SCENARIOS = ("paper-smooth", "mismatch", "paper-smooth-switch")  # committed under verify/theorem1/


def cmd_theorem(args: argparse.Namespace) -> int:
    """`nnstab theorem`: Theorem 1's constants and bounds for a scenario (a file, or a committed one by name), held
    against its run; writes verify/theorem1/<scenario>/. Exit 0 when (55)–(57) holds at those constants, else 1."""
    from . import progress
    from .simulation import design
    from .verification import theorem1, theorem1_report

    path = Path(args.scenario)
    if path.suffix != ".toml" and not path.exists():  # a committed scenario by name
        path = verify_dir() / "designs" / f"{args.scenario}.toml"
    sc = design.load(path)
    if args.target is not None and not (np.isfinite(args.target) and args.target > 0):
        raise errors.UsageError(f"--target must be a positive number, got {args.target}")
    spec = theorem1.SetSpec() if args.target is None else theorem1.SetSpec(target_bc=args.target)
    out = Path(args.out) if args.out else verify_dir() / "theorem1" / path.stem
    check_target(out, theorem1_report.FILES)
    t0 = time.perf_counter()
    with progress.stage(f"theorem 1 for {sc.name}"):
        r = theorem1.theorem1(sc, spec)
    write_set(out, theorem1_report.files(r), ours=theorem1_report.FILES)
    print("\n".join(theorem1_report.summary_lines(r)))
    print(f"wrote the report under {out} ({time.perf_counter() - t0:.1f} s)")
    return 0 if r.claim is not None and r.claim.verdict == "holds" else 1


def cmd_kinematic_bound(args: argparse.Namespace) -> int:
    """`nnstab kinematic-bound`: the certified invariant set of the kinematic loop (59) under ‖e_c‖ ≤ ē, for ē up
    to the committed run's ‖e_c‖ (verify/theorem1/<design>/results.json); writes verify/theorem1/kinematic-bound/.
    Exit 0 when every ē is certified, else 1."""
    from .simulation import design
    from .verification import kinematic_bound as kb
    from .verification import kinematic_bound_report as kbr
    from .verification.theorem1 import design_values
    from .verification.theorem1_closure import closure

    name = args.scenario
    sc = design.load(verify_dir() / "designs" / f"{name}.toml")
    src = verify_dir() / "theorem1" / name / "results.json"
    key = "‖e_c‖ vs b_c"
    try:
        committed = json.loads(src.read_text())
        ebar = float(committed["run"][key]["max_actual"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise errors.UsageError(f"{src}: no run.{key}.max_actual to read ē from ({exc}); run `nnstab theorem "
                                f"{name}` first") from None
    out = Path(args.out) if args.out else verify_dir() / "theorem1" / "kinematic-bound"
    check_target(out, kbr.FILES)
    t0 = time.perf_counter()
    r = kb.kinematic_bound(name, design_values(sc), ebar, f"the simulated max ‖e_c‖ = {ebar:g} of the committed "
                           f"{name} run (verify/theorem1/{name}/results.json)")
    try:
        r.closure = closure(sc, committed, ebar)
    except KeyError as exc:
        raise errors.UsageError(f"{src}: no {exc} to build the closure search from") from None
    write_set(out, kbr.files(r), ours=kbr.FILES)
    print("\n".join(kbr.summary_lines(r)))
    print(f"wrote the report under {out} ({time.perf_counter() - t0:.1f} s)")
    return 0 if all(row["verdict"] == "holds" for row in r.rows) else 1


def _designs_and_theorems() -> int:
    """Every committed design's outputs, then the Theorem 1 reports: the half of `nnstab reproduce` that runs beside
    the other (it does not use generated/); the worst exit status."""
    status = 0
    for path in scenario_files():
        status = max(status, cmd_simulate(argparse.Namespace(scenario=str(path), out=None, backend="auto")))
    for name in THEOREM_SCENARIOS:
        status = max(status, cmd_theorem(argparse.Namespace(scenario=name, out=None, target=None)))
    status = max(status, cmd_kinematic_bound(argparse.Namespace(scenario="paper-smooth", out=None)))
    return status


def cmd_reproduce(args: argparse.Namespace) -> int:
    """`nnstab reproduce`: refresh every committed artifact (codegen with --build, derive, every design, the campaigns
    of verify/campaigns/, the studies, the Theorem 1 reports); the worst exit status of them.

    The designs and Theorem 1 run in a forked child on the second core (`beside.Beside`; in this process when
    NNSTAB_WORKERS=1; their C steps are built in the cache folder, not in generated/) while this process generates
    and builds the C, derives, verifies and runs the studies (after codegen: they run its batched C). Every stage
    writes its own output set from seeded inputs, so the bytes are those of a sequential run."""
    other = Beside(_designs_and_theorems)
    status = cmd_codegen(argparse.Namespace(out=None, only=None, build=True))
    status = max(status, cmd_derive(argparse.Namespace(platform=None, out=None)))
    for path in sorted((verify_dir() / "campaigns").glob("*.toml")):  # the default campaign, the task laws' claims
        status = max(status, cmd_verify(argparse.Namespace(campaign=str(path), out=None, samples=None, seed=None)))
    for path in sorted((verify_dir() / "studies").glob("*.toml")):  # after codegen: they run its batched C
        status = max(status, cmd_study(argparse.Namespace(study=str(path), out=None, scheduler=None, workers=None,
                                                          backend="c")))
    return max(status, other.result())


def cmd_cache(args: argparse.Namespace) -> int:
    """`nnstab cache`: where the derivation cache is, how many entries and bytes it holds; with --clear, empty it."""
    where = cache.cache_dir()
    if args.clear:
        n = cache.clear()
        print(f"cleared the derivation cache in {where} ({n} entries)")
        return 0
    entries, size = cache.size()
    state = "off (NNSTAB_NO_CACHE)" if not cache.enabled() else "on"
    print(f"derivation cache: {where}, {entries} entries, {size / 2**20:.1f} MiB; {state}")
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``nnstab: error: ...``, exit 2), not usage and message."""

    def error(self, message: str) -> NoReturn:
        """Print the error as one line naming the command's --help, and exit 2."""
        msg = " ".join(message.split())  # argparse's messages may hold newlines (choices, a path)
        self.exit(2, f"nnstab: error: {msg} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The `nnstab` argument parser: --version, -q/-v, and one subcommand per stage bound to its cmd_* function."""
    from .model.platforms import BUILTIN

    p = _Parser(prog="nnstab", description=__doc__)
    p.add_argument("--version", action="version", version=f"nnstab {__version__}")
    loud = p.add_mutually_exclusive_group()
    loud.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const=-1, default=0,
                      help="print only results and errors (no progress or stage times)")
    loud.add_argument("-v", "--verbose", dest="verbosity", action="store_const", const=1,
                      help="also print debug messages")
    p.add_argument("--no-cache", action="store_true",
                   help="derive everything afresh: no derivation is read from or written to the cache on disk "
                        "(as NNSTAB_NO_CACHE=1; `nnstab cache` says where it is)")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("derive", help="derive the reduced dynamics and audit the paper's equations")
    d.add_argument("--platform", help=f"one built-in platform: {', '.join(BUILTIN)} (default: all), or a "
                   "platform file (TOML, e.g. examples/wheeled.toml; its report goes beside it)")
    d.add_argument("--out", help="output folder (default: verify/derivation)")
    d.set_defaults(func=cmd_derive)
    s = sub.add_parser("simulate", help="simulate a design file (TOML) and write figures, metrics, CSV")
    s.add_argument("scenario", metavar="DESIGN", help="design file, e.g. verify/designs/paper-smooth.toml")
    s.add_argument("--out", help="output folder (default: beside the design, named after it)")
    s.add_argument("--backend", choices=["auto", "vm", "c", "batch"], default="auto",
                   help="RK4 step: auto (default: the loop's C step, built once per source in the cache folder "
                        "(nnstab cache), when a C compiler is found, else CasADi's VM), vm, the generated C "
                        "of generated/ (c), or the batched kernel of the studies (batch; one robot: replays a study's "
                        "run exactly)")
    s.add_argument("--max-memory", type=_gib, metavar="GIB", help=MAX_MEMORY_HELP)
    s.add_argument("--allow-long", action="store_true", help=ALLOW_LONG_HELP)
    s.set_defaults(func=cmd_simulate)
    v = sub.add_parser("verify", help="run a verification campaign (default: verify/campaigns/default.toml)")
    v.add_argument("campaign", nargs="?", help="campaign file (TOML)")
    v.add_argument("--out", help="output folder (default: beside the campaign, named after it)")
    v.add_argument("--samples", type=int, help="samples per claim (overrides the campaign)")
    v.add_argument("--seed", type=int, help="seed (overrides the campaign)")
    v.add_argument("--max-memory", type=_gib, metavar="GIB", help=MAX_MEMORY_HELP)
    v.add_argument("--allow-long", action="store_true", help=ALLOW_LONG_HELP)
    v.set_defaults(func=cmd_verify)
    c = sub.add_parser("codegen", help="generate the C code into generated/ (and build it with --build)")
    c.add_argument("scenario", nargs="?", metavar="DESIGN", help="the design file (the paper's laws, or a tracking or "
                   "path design; its N_h and its run for the demo; default verify/designs/paper-smooth.toml)")
    c.add_argument("--out", help="output folder (default: generated/ for the default scenario, else "
                   "<design>-c/ beside the design file)")
    c.add_argument("--only", nargs="+", metavar="NAME", help="only these functions (no wrapper, demo or build files)")
    c.add_argument("--build", action="store_true", help="build with the Makefile, run the demo, compare with Python")
    c.set_defaults(func=cmd_codegen)
    st = sub.add_parser("study", help="run a study (TOML): many runs of a design; report, CSV, figures")
    st.add_argument("study", help="study file, e.g. verify/studies/basin-paper-smooth.toml")
    st.add_argument("--out", help="output folder (default: beside the study, named after it)")
    st.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on a Dask cluster (tcp://host:port)")
    st.add_argument("--workers", type=int, help="threads in this process (default: all cores)")
    st.add_argument("--allow-long", action="store_true", help="lift the bound on the study's robot-steps (runs × "
                    "steps) and the input-file size limit that stop a typo from becoming hours of work")
    st.add_argument("--backend", choices=["c", "vm"], default="c",
                    help="the batched C of generated/ (default; the scalar step to ~1e-15 per step, replayed "
                         "exactly by `nnstab simulate --backend batch`) or CasADi's VM run by run (slow)")
    st.set_defaults(func=cmd_study)
    b = sub.add_parser("bench", help="measure speeds; writes verify/bench/bench.md (machine-dependent)")
    b.add_argument("--out", help="output folder (default: verify/bench)")
    b.add_argument("--only", choices=["verifier"], help="measure only the verifier's rows (sampling, certificates, "
                                                         "the corpus, campaigns), keep the others of bench.json")
    b.set_defaults(func=cmd_bench)
    th = sub.add_parser("theorem", help="Theorem 1 in numbers: ε_N, C0–C2, b_c, b_z, b13 of a design, "
                        "held against its run; writes verify/theorem1/<design>/")
    th.add_argument("scenario", metavar="DESIGN", help="design file or the name of one in verify/designs, e.g. "
                    "paper-smooth")
    th.add_argument("--out", help="output folder (default: verify/theorem1/<scenario>)")
    th.add_argument("--target", type=float, help="design direction: the b_c (m/s) to reach (default 0.1)")
    th.set_defaults(func=cmd_theorem)
    kb = sub.add_parser("kinematic-bound", help="a certified bound on all of e_p for the kinematic loop (59) under "
                        "‖e_c‖ ≤ ē; writes verify/theorem1/kinematic-bound/")
    kb.add_argument("scenario", nargs="?", default="paper-smooth", metavar="DESIGN",
                    help="a committed design whose Theorem 1 run gives ē (default paper-smooth)")
    kb.add_argument("--out", help="output folder (default: verify/theorem1/kinematic-bound)")
    kb.set_defaults(func=cmd_kinematic_bound)
    r = sub.add_parser("reproduce", help="the main job: refresh every committed artifact")
    r.set_defaults(func=cmd_reproduce)
    ca = sub.add_parser("cache", help="where the derivation cache is and what it holds; --clear empties it")
    ca.add_argument("--clear", action="store_true", help="remove every cached derivation")
    ca.set_defaults(func=cmd_cache)
    return p


def configure_logging(verbosity: int) -> None:
    """Progress and stage times on stderr through the ``nnstab`` logger: -q warnings only, default
    one line per stage, -v debug."""
    level = {-1: logging.WARNING, 0: logging.INFO}.get(verbosity, logging.DEBUG)
    log = logging.getLogger("nnstab")
    log.handlers[:] = []
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("nnstab: %(message)s"))
    log.addHandler(handler)
    log.setLevel(level)
    log.propagate = False


def _escape_unencodable() -> None:
    """Let stdout and stderr write what their encoding cannot hold as escapes (``PYTHONIOENCODING=ascii``, a C
    locale): a name in Japanese is then ``\\u30ed...`` on the terminal, never a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError, TypeError):
                reconfigure(errors="backslashreplace")


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    """Python's warnings (a library's, e.g. matplotlib's missing glyphs) as one line on stderr, without the
    source line that warnings.showwarning adds."""
    print(f"nnstab: warning: {errors.one_line(message)} ({category.__name__})", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """The `nnstab` command: parse `argv` and run the subcommand under --max-memory / --allow-long; a user error or a
    CVODES failure is one line and exit 2, Ctrl-C exit 130. Library warnings are one line each, none under -q;
    output the terminal's encoding cannot hold is escaped."""
    _escape_unencodable()
    args = build_parser().parse_args(argv)
    configure_logging(args.verbosity)
    with warnings.catch_warnings():
        if args.verbosity < 0:
            warnings.simplefilter("ignore")
        else:
            warnings.showwarning = _one_line_warning
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        from . import environment

        for w in environment.check():
            print(f"nnstab: warning: {w}", file=sys.stderr)
        with limits.override(getattr(args, "max_memory", None), getattr(args, "allow_long", False)), \
                (cache.disabled() if args.no_cache else contextlib.nullcontext()):
            return args.func(args)
    except errors.USER_ERRORS as exc:
        print(f"nnstab: error: {errors.one_line(exc)}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # CVODES giving up on a run the checks let through: the input's, said in one line
        if "CVode returned" not in str(exc):
            raise
        code = str(exc).split('CVode returned "')[-1].split('"')[0]
        print(f"nnstab: error: the CVODES reference of the integration checks failed ({code}): the run is too "
              "stiff or diverges; set sim.reference_check = false to skip the checks", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(interrupted_message(), file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
