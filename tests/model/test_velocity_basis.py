"""Reduced velocities mean what they are called (issue 24, item 3): a platform defines each ν as an expression of
q̇ and S is derived in that basis ([A; Φ] S = [0; I]); without definitions or S the names are refused, not given to
whatever basis null(A) yields."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from nnstab_sym.errors import PlatformError, UsageError
from nnstab_sym.model.platform_file import parse_platform
from nnstab_sym.paths import verify_dir

#: x, y, θ and both wheel angles, 3 constraints (no slip, each wheel rolling): the reduced velocities defined
WHEEL_ANGLES = (Path(__file__).resolve().parents[2] / "examples" / "wheel-angles.toml").read_text()
DEFS = 'reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = "thd"}'
NAMES = 'reduced_velocities = ["v", "omega"]'
S_VW = 'S = [["cos(theta)", "0"], ["sin(theta)", "0"], ["0", "1"], ["1/r", "R/r"], ["1/r", "-R/r"]]'


def _text(defs: str = DEFS, s: str = "") -> str:
    assert DEFS in WHEEL_ANGLES
    return WHEEL_ANGLES.replace(DEFS, defs + ("\n" + s if s else ""))


def _parse(text: str):
    return parse_platform(tomllib.loads(text), "robot.toml")


def test_s_is_derived_in_the_basis_the_definitions_give():
    from nnstab_sym.model.dynamics import derive

    derived = derive(_parse(_text()))
    stated = derive(_parse(_text(NAMES, S_VW)))
    assert derived.S_derived and not stated.S_derived
    assert derived.S == stated.S and derived.Mbar == stated.Mbar and derived.Bbar == stated.Bbar


def test_the_wheel_angle_platform_with_definitions_tracks_exactly_as_with_its_stated_s(tmp_path):
    """The NN loop on the file with definitions and no S, and on the file with S stated in (v, ω): one trajectory."""
    from nnstab_sym.simulation import design
    from nnstab_sym.simulation import integrate as sim

    def run(text: str) -> np.ndarray:
        (tmp_path / "robot.toml").write_text(text)
        d = tomllib.loads((verify_dir() / "designs" / "wheeled-tracking.toml").read_text())
        d["platform"] = {"file": "robot.toml"}
        d["initial"]["pose"] = [0.0, -0.3, 0.6, 0.0, 0.0]
        d["sim"]["horizon"], d["task"]["transient"], d["controllers"] = 2.0, 1.0, ["nn"]
        sc = design.parse(d, str(tmp_path / "s.toml"))
        return np.asarray(sim.simulate(sc, "nn").X)

    a, b = run(_text()), run(_text(NAMES, S_VW))
    assert a.shape == b.shape and a.shape[0] > 100
    assert np.max(np.abs(a - b)) <= 1e-9
    assert np.max(np.abs(a[:, :2] - a[0, :2])) > 0.05  # it moved


def test_names_without_definitions_or_s_are_refused_in_one_line(tmp_path, capsys):
    """The old silent case: S derived from null(A) alone gave ν = (φ̇_R, φ̇_L)·r-ish under the names (v, ω)."""
    from nnstab_sym.cli import main

    with pytest.raises(PlatformError, match=r"robot.toml: reduced_velocities: S is not stated and the reduced "
                                            r"velocities \(v, omega\) are not defined"):
        _parse(_text(NAMES))
    path = tmp_path / "robot.toml"
    path.write_text(_text(NAMES))
    assert main(["-q", "derive", "--platform", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.toml: reduced_velocities: S is not stated" in err[0]


@pytest.mark.parametrize("defs, s, message", [
    # a stated S whose columns are swapped: A·S = 0 holds, but column 0 moves ω, not v
    (DEFS, 'S = [["0", "cos(theta)"], ["0", "sin(theta)"], ["1", "0"], ["R/r", "1/r"], ["-R/r", "1/r"]]',
     r"robot.toml: S: column 0 does not move v by one .* Φ S = I"),
    # S in the wheel-rate basis (what null(A) gives) against definitions in (v, ω)
    (DEFS, 'S = [["r*cos(theta)/2", "r*cos(theta)/2"], ["r*sin(theta)/2", "r*sin(theta)/2"], ["r/(2*R)", "-r/(2*R)"],'
           ' ["1", "0"], ["0", "1"]]', r"robot.toml: S: column 0 does not move v"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = "thd**2"}', "",
     r"robot.toml: reduced_velocities.omega: not linear in the velocities"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta) + 1", omega = "thd"}', "",
     r"robot.toml: reduced_velocities.v: not linear in the velocities"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = "2*xd*cos(theta) + 2*yd*sin(theta)"}', "",
     r"robot.toml: reduced_velocities.omega: depends on the constraints and the reduced velocities before it"),
    # -sin·ẋ + cos·ẏ is the no-slip constraint: zero on every motion
    ('reduced_velocities = {v = "-xd*sin(theta) + yd*cos(theta)", omega = "thd"}', "",
     r"robot.toml: reduced_velocities.v: depends on the constraints"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = "thd*c"}', "",
     r"robot.toml: reduced_velocities.omega: unknown name 'c'"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = 3}', "",
     r"robot.toml: reduced_velocities: a table of name"),
    ('reduced_velocities = {v = "xd*cos(theta) + yd*sin(theta)", omega = "sqrt(-1)*thd"}', "",
     r"robot.toml: reduced_velocities.omega: complex"),
])
def test_wrong_definitions_or_a_stated_s_against_them_are_one_line(defs, s, message):
    assert _parse(_text()).n == 5
    with pytest.raises((PlatformError, UsageError), match=message):
        _parse(_text(defs, s))


def test_the_examples_define_their_reduced_velocities():
    root = Path(__file__).resolve().parents[2]
    p = parse_platform(tomllib.loads((root / "examples" / "wheeled.toml").read_text()), "wheeled.toml")
    assert p.S is None and [str(e) for e in p.nu_def] == ["xd*cos(theta) + yd*sin(theta)", "thd"]


def test_the_tricycles_stated_s_is_in_the_basis_of_its_front_wheel_speed_and_steering_rate():
    """v_f = the front wheel's velocity along its heading, ς = φ̇: the built-in S satisfies Φ S = I; v_f of the rear
    axle instead (ẋ cos θ + ẏ sin θ = v_f cos φ) does not."""
    import dataclasses

    import sympy as sp

    from nnstab_sym.model.platforms import front_wheel_steered

    p = front_wheel_steered()
    x, y, th, phi = p.q
    xd, yd, thd, phid = p.qd
    L = next(s for s in p.params if str(s) == "L")
    front = xd * sp.cos(th + phi) + yd * sp.sin(th + phi) + L * thd * sp.sin(phi)
    dataclasses.replace(p, nu_def=sp.Matrix([front, phid])).check()
    with pytest.raises(PlatformError, match=r"platform tricycle: S: column 0 does not move v_f by one"):
        dataclasses.replace(p, nu_def=sp.Matrix([xd * sp.cos(th) + yd * sp.sin(th), phid])).check()
