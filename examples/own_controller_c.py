"""User story 4 — your own controller in C: the paper's loop with your gains, as C you can embed.

The generated C comes from the same lowered expressions that simulation and verification use.
``nnstab_scenario.h`` carries your scenario (initial state and the 34 closed-loop parameters,
named in ``nnstab.h``); the controller function ``nnstab_control`` takes its gains at run time.
This script writes the C, builds it with its Makefile (gcc and make needed), runs the C demo and
compares it with the Python simulation of the same scenario.

Run: python examples/own_controller_c.py [OUT_DIR]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import nnstab_sym as ns
from nnstab_sym.paths import verify_dir


def main(out: Path) -> int:
    sc = ns.load_design(verify_dir() / "designs" / "paper-smooth.toml")
    mine = ns.with_params(sc, k1=12.0, k2=6.0, k3=5.0, k4_1=40.0, k4_2=40.0)   # k1 > k2/4, k3 > 1/4 hold
    data = ns.design_dict(mine)  # the tables of a design file: edited as data, validated like a file
    data["sim"]["horizon"] = 10.0
    mine = ns.parse_design(data, "<my gains>")
    files = ns.generate_c(mine)
    ns.write_files(files, out)
    build = ns.build_c(out)
    csv = build / "demo.csv"
    subprocess.run([str(build / "nnstab_demo"), str(csv)], check=True)
    c_rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    py = ns.simulate(mine)
    diff = float(np.abs(c_rows[:, 1:7] - py.X[:, :6]).max())
    print(f"wrote {len(files)} files under {out}; built {sorted(p.name for p in build.glob('libnnstab*'))}")
    print(f"C demo vs Python on {len(c_rows)} logged rows: max |Δ state| = {diff:.3g}")
    print(f"final pose (C): x = {c_rows[-1, 1]:.4f} m, y = {c_rows[-1, 2]:.4f} m, θ = {c_rows[-1, 3]:.4f} rad")
    return 0 if diff < 1e-9 else 1


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="nnstab-c-"))))
