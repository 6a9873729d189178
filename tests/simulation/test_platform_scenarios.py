"""A platform that is not built in, from a file, through the NN loop: its tracking law is data, it loads relative
to the scenario file, and each way of getting it wrong is one line."""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import pytest

from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "wheeled.toml"
SCENARIO = verify_dir() / "designs" / "wheeled-tracking.toml"


def _put(data: dict, params: dict) -> None:
    """Parameters into the design tables their names belong to (plant.m, controller.nominal.m for m_n, ...)."""
    from nnstab_sym.simulation.design import section_of

    for name, v in params.items():
        home = section_of(name)
        if home.startswith("controller.nominal."):
            data.setdefault("controller", {}).setdefault("nominal", {})[name[:-2]] = v
        else:
            data.setdefault(home.split(".")[0], {})[name] = v


def _load(tmp_path, platform_text: str | None = None, **changes):
    from nnstab_sym.simulation import design

    (tmp_path / "robot.toml").write_text(EXAMPLE.read_text() if platform_text is None else platform_text)
    data = tomllib.loads(SCENARIO.read_text())
    data["platform"] = {"file": "robot.toml"}
    data["sim"]["horizon"] = 12.0
    for k, v in changes.items():
        if k == "params":
            _put(data, v)
        elif k == "law":
            data["task"] = {"kind": "point"}
            data["law"] = {"kind": v}
        else:
            data[k] = v
    return design.parse(data, str(tmp_path / "s.toml"))


def test_the_file_platform_loads_beside_the_scenario_and_its_loop_is_the_paper_one_without_wheels(tmp_path):
    """With the wheel inertia at (almost) 0 the file's platform and tracking law give the paper base's tracking loop:
    the same right-hand side as the built-in diffdrive at the same state."""
    import numpy as np

    from nnstab_sym.simulation import design
    from nnstab_sym.simulation import integrate as sim

    sc = _load(tmp_path, params={"I_w": 1e-12, "I_w_n": 1e-12})
    assert sc.platform_ref == str(tmp_path / "robot.toml") and len(sc.velocity) == 2
    ref = tomllib.loads((verify_dir() / "designs" / "tracking-figure-eight.toml").read_text())
    paper = design.parse(ref, "t.toml")
    a, b = sim.compiled_for(sc), sim.compiled_for(paper)
    x_paper = sim.initial_state(paper)
    x_file = np.delete(x_paper, 5)  # the paper's base carries x_r; the file platform does not
    rng = np.random.default_rng(0)
    x_paper[:5] = x_file[:5] = rng.uniform(-0.5, 0.5, 5)
    xa = np.array(a.rhs(x_file, 3.0, sim.param_vector(sc, "nn"))).ravel()
    xb = np.delete(np.array(b.rhs(x_paper, 3.0, sim.param_vector(paper, "nn"))).ravel(), 5)
    assert np.allclose(xa, xb, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("edit, needle", [
    (lambda t: t.replace('tracking_law = ["v_r*cos(e3) + k1*e1", "omega_r + k2*v_r*sinc(e3)*e2 + k3*e3"]', ""),
     "states no tracking_law"),
    (lambda t: t.replace('"omega_r + k2*v_r*sinc(e3)*e2 + k3*e3"]', ']'), "tracking_law must be a list of 2"),
    (lambda t: t.replace("k3*e3\"]", "k4*e3\"]"), "unknown name 'k4'"),
    (lambda t: t.replace("sinc(e3)", "__import__(e3)"), "tracking_law"),
    (lambda t: t.replace("sinc(e3)", "sin(e3)/e3"), r"tracking_law\[1\]: ν_c divides by zero on the reference"),
    (lambda t: t.replace("k1*e1", "k1*e1/sqrt(e1**2 + e2**2)"), r"tracking_law\[0\]: ν_c divides by zero"),
    (lambda t: t.replace("k1*e1", "k1*sqrt(e1**2 + e2**2)"), r"tracking_law\[0\]: ∂ν_c/∂e1 divides by zero"),
])
def test_bad_platform_files_are_one_line(tmp_path, edit, needle):
    with pytest.raises(UsageError, match=needle):
        _load(tmp_path, edit(EXAMPLE.read_text()))


@pytest.mark.parametrize("changes, needle", [
    ({"platform": "missing.toml"}, "platform missing.toml"),
    ({"params": {"I_w": "heavy"}}, "plant.I_w must be a finite number"),
    ({"params": {"I_w": -1.0}}, "plant.I_w must be a finite number > 0"),
    ({"params": {"I_w_n": -1.0}}, "controller.nominal.I_w must be a finite number > 0"),
    ({"params": {"k7": 1.0}}, "unknown field plant.k7 for platform robot.toml"),
    ({"law": "smooth"}, r"has only the tracking law \(law.kind = 'tracking'\)"),
])
def test_bad_scenarios_on_a_file_platform_are_one_line(tmp_path, changes, needle):
    if "platform" in changes:  # a missing file
        from nnstab_sym.simulation import design

        d = tomllib.loads(SCENARIO.read_text())
        d["platform"] = {"file": changes["platform"]}
        with pytest.raises(UsageError, match=needle):
            design.parse(d, str(tmp_path / "s.toml"))
        return
    with pytest.raises(UsageError, match=needle):
        _load(tmp_path, **changes)


def test_cli_simulates_a_file_platform(tmp_path):
    import subprocess
    import sys

    shutil.copy(EXAMPLE, tmp_path / "robot.toml")
    text = SCENARIO.read_text().replace('"../../examples/wheeled.toml"', '"robot.toml"')
    text = text.replace("horizon = 40.0", "horizon = 11.0").replace('controllers = ["nn", "pd", "oracle", "kinematic"]',
                                                                    'controllers = ["nn"]')
    (tmp_path / "s.toml").write_text(text)
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "simulate", str(tmp_path / "s.toml"), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "RMS position error after 10 s" in p.stdout and (tmp_path / "out" / "report.md").is_file()


def test_the_tricycle_law_realises_the_rear_axle_law_through_the_steering():
    """At φ = φ_d the front wheel's speed and angle give the rear axle the tracking law's (v_d, ω_d)."""
    import numpy as np
    import sympy as sp

    from nnstab_sym.model import tracking as tk
    from nnstab_sym.model.functions import Sinc
    from nnstab_sym.model.symbols import e1, e2, e3, k1, k2, k3, v_r

    phi = sp.Symbol("phi", real=True)
    law = tk.tricycle_nu_c(phi)
    v_d = v_r * sp.cos(e3) + k1 * e1
    w_d = tk.w_r + k2 * v_r * Sinc(e3) * e2 + k3 * e3
    phi_d = sp.atan2(tk.L_n * w_d, v_d)
    rng = np.random.default_rng(0)
    for _ in range(20):
        vals = {e1: rng.uniform(-0.3, 0.3), e2: rng.uniform(-0.3, 0.3), e3: rng.uniform(-0.5, 0.5),
                v_r: rng.uniform(0.2, 1.0), tk.w_r: rng.uniform(-1, 1), tk.vdot_r: 0.1, tk.wdot_r: -0.2,
                k1: 2.0, k2: 20.0, k3: 2.0, tk.k_phi: 5.0, tk.L_n: 0.6}
        at = float(phi_d.subs(vals))
        vf = float(law[0].subs(vals | {phi: at}))
        assert abs(vf * np.cos(at) - float(v_d.subs(vals))) < 1e-12
        assert abs(vf * np.sin(at) / 0.6 - float(w_d.subs(vals))) < 1e-12
        # away from φ_d the steering rate pulls φ towards it
        assert float(law[1].subs(vals | {phi: at + 0.1})) < float(law[1].subs(vals | {phi: at}))


def test_the_tricycle_needs_its_steering_angle_in_the_pose(tmp_path):
    from nnstab_sym.simulation import design

    data = tomllib.loads((verify_dir() / "designs" / "tricycle-tracking.toml").read_text())
    assert design.parse(data, "t.toml").n_state == 4 + 2 + 2 * 11 + 7 * 10
    data["initial"]["pose"] = [0.0, -0.3, 0.6]
    with pytest.raises(UsageError, match="initial.pose must be a list of 4 numbers on tricycle"):
        design.parse(data, "t.toml")


@pytest.mark.parametrize("params, needle", [
    ({"foo": 10**400}, "unknown field plant.foo"),
    ({"I_w": 10**400}, "plant.I_w must be a finite number > 0"),
    ({"a\nb": 1.0}, 'unknown field plant."a\\\\nb"'),
    ({"foo": True}, "unknown field plant.foo"),
])
def test_params_of_a_file_platform_are_checked_in_one_line(tmp_path, params, needle):
    with pytest.raises(UsageError, match=needle) as info:
        _load(tmp_path, params=params)
    assert "\n" not in str(info.value)


def test_a_file_parameter_named_like_a_loop_parameter_is_refused(tmp_path):
    text = EXAMPLE.read_text().replace("[parameters]\n", "[parameters]\nkappa = 1.0\n")
    with pytest.raises(UsageError, match="its parameter kappa .* has the name of a parameter of the NN loop"):
        _load(tmp_path, text)


def test_a_file_parameters_positive_bound_is_its_own(tmp_path):
    """`d` is a built-in name (any sign on diffdrive); declared positive in a file, it must be > 0 there."""
    text = EXAMPLE.read_text().replace("[parameters]\n", "[parameters]\nd = 0.1\n").replace(
        'positive = ["m", "I", "I_w", "R", "r"]', 'positive = ["m", "I", "I_w", "R", "r", "d"]')
    with pytest.raises(UsageError, match="plant.d must be a finite number > 0"):
        _load(tmp_path, text, params={"d": -5.0})


def test_a_missing_platform_file_says_so(tmp_path):
    from nnstab_sym.simulation import design

    d = tomllib.loads(SCENARIO.read_text())
    d["platform"] = "../nowhere.toml"
    with pytest.raises(UsageError, match="platform ../nowhere.toml: .*not found"):
        design.parse(d, str(tmp_path / "s.toml"))


def test_a_path_run_whose_target_reaches_a_singular_point_is_refused(tmp_path):
    """x = t², y = 0 stops at λ = 0: a robot behind the target drives λ back through it."""
    from nnstab_sym.simulation import design, report

    data = {"name": "p", "controllers": ["nn"],
            "task": {"kind": "path", "u_d": 0.3, "lambda0": 1.0, "transient": 1.0,
                     "reference": {"kind": "expression", "x": "t*t", "y": "0"}},
            "initial": {"pose": [-1.0, 0.0, 0.0]}, "sim": {"horizon": 2.0, "reference_check": False}}
    try:
        sc = design.parse(data, str(tmp_path / "p.toml"))
    except UsageError as exc:  # refused already by the static check of the path's regularity, on both sides of λ0
        assert "not finite at λ = 0" in str(exc) or "|p'(λ)|" in str(exc)
        return
    with pytest.raises(UsageError, match="virtual target reached λ"):
        report.run(sc)
