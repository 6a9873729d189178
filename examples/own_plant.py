"""User story 2 — your own plant: the paper's controller against a heavier, rougher robot than it assumes.

The NN controller (36), (41), (43) is told nothing about the plant; the scenario's ``params`` set the
true mass, friction and disturbance that the simulation uses. Each controller runs on the same plant;
the PD controller is the fair baseline (same K4 feedback, no NN).

Run: python examples/own_plant.py [OUT_DIR]   (figures and the trajectory table land in OUT_DIR)
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import nnstab_sym as ns
from nnstab_sym.paths import verify_dir


def main(out: Path) -> int:
    sc = ns.load_design(verify_dir() / "designs" / "paper-smooth.toml")
    # 50 % heavier, viscous and Coulomb friction, a sinusoidal disturbance; a 5 s horizon keeps it quick
    heavy = replace(ns.with_params(sc, m=15.0, fv_1=1.0, fv_2=0.5, fc_1=0.5, dist_1=0.5),
                    name="heavy", controllers=["nn", "pd"], horizon=5.0, reference_check=False)
    run = ns.run_design(heavy)
    for controller, m in run.metrics.items():
        print(f"{controller:3s}: final ‖e_p‖ = {m['final_ep_norm']:.4f}, RMS ‖e_c‖ = {m['rms_ec_norm']:.4f}, "
              f"max |τ| = {m['max_abs_tau']:.2f} N m")
    tr = run.trajectories["nn"]
    print(f"{len(tr.t)} logged rows, state of {tr.X.shape[1]} entries; first: {tr.state_names[:6]}")
    figs = run.figures()
    out.mkdir(parents=True, exist_ok=True)
    figs["trajectory"].savefig(out / "heavy-trajectory.png")
    written = run.write(out / "heavy")
    print(f"wrote {len(written)} files under {out / 'heavy'} and {out / 'heavy-trajectory.png'}")
    try:
        df = tr.to_pandas()
        print(df[["t", "x", "y", "theta", "tau_R"]].tail(3).to_string(index=False))  # the names of trajectory.csv
    except ImportError:
        print("(pandas not installed: Trajectory.to_pandas skipped)")
    return 0 if all(m["finite"] for m in run.metrics.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="nnstab-"))))
