"""The `nnstab` command line."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from . import errors
from .paths import verify_dir
from .reports import summary_lines, write_all


def cmd_derive(args: argparse.Namespace) -> int:
    from .derivation import platform_names, run_derivation

    out = Path(args.out) if args.out else verify_dir() / "derivation"
    files: dict[Path, str] = {}
    ok = True
    for name in platform_names(args.platform):
        d = run_derivation(name)
        files |= d.files(out)
        ok &= d.ok
        print("\n".join(summary_lines(name, d.results)))
    write_all(files)
    print(f"wrote {len(files)} files under {out}")
    return 0 if ok else 1


def scenario_files() -> list[Path]:
    return sorted((verify_dir() / "scenarios").glob("*.toml"))


def _t(v: float | None) -> str:
    return "— (not inside at the end)" if v is None else f"{v:.3g} s"


def cmd_simulate(args: argparse.Namespace) -> int:
    from . import scenario, scenario_report

    sc = scenario.load(args.scenario)
    for w in sc.warnings():
        print(f"warning: {w}", file=sys.stderr)
    out = Path(args.out) if args.out else Path(args.scenario).with_suffix("")
    t0 = time.perf_counter()
    files, result = scenario_report.run(sc)
    write_all({out / name: data for name, data in files.items()})
    elapsed = time.perf_counter() - t0
    for mode, m in result["controllers"].items():
        print(f"{sc.name} [{mode}]: final ‖e_p‖ = {m['final_ep_norm']:.4g}, max |τ| = {m['max_abs_tau']:.4g}, "
              f"in the ε-ball from t = {_t(m['time_stays_in_eps_ball'])}")
    for k, v in result["integration"].items():
        print(f"{sc.name}: {k} = {v:.3g}")
    print(f"wrote {len(files)} files under {out} ({elapsed:.1f} s)")
    return 0 if all(m["finite"] for m in result["controllers"].values()) else 1


def cmd_reproduce(args: argparse.Namespace) -> int:
    status = cmd_derive(argparse.Namespace(platform=None, out=None))
    for path in scenario_files():
        status = max(status, cmd_simulate(argparse.Namespace(scenario=str(path), out=None)))
    return status


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nnstab", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("derive", help="derive the reduced dynamics and audit the paper's equations")
    d.add_argument("--platform", help="one built-in platform (default: all)")
    d.add_argument("--out", help="output folder (default: verify/derivation)")
    d.set_defaults(func=cmd_derive)
    s = sub.add_parser("simulate", help="simulate a scenario file (TOML) and write figures, metrics, CSV")
    s.add_argument("scenario", help="scenario file, e.g. verify/scenarios/paper-smooth.toml")
    s.add_argument("--out", help="output folder (default: beside the scenario, named after it)")
    s.set_defaults(func=cmd_simulate)
    r = sub.add_parser("reproduce", help="the main job: refresh every committed artifact")
    r.set_defaults(func=cmd_reproduce)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except errors.USER_ERRORS as exc:
        print(f"nnstab: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("nnstab: interrupted; earlier reports are unchanged", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
