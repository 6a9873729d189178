"""The `nnstab` command line."""

from __future__ import annotations

import argparse
import sys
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


def cmd_reproduce(args: argparse.Namespace) -> int:
    status = cmd_derive(argparse.Namespace(platform=None, out=None))
    return status


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nnstab", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("derive", help="derive the reduced dynamics and audit the paper's equations")
    d.add_argument("--platform", help="one built-in platform (default: all)")
    d.add_argument("--out", help="output folder (default: verify/derivation)")
    d.set_defaults(func=cmd_derive)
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
