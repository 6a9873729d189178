"""A user's platform declaration: the traps that would silently give wrong dynamics are one clear line."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

import nnstab_sym as ns
from nnstab_sym.errors import PlatformError


def unicycle(**changes) -> ns.Platform:
    x, y, th = sp.symbols("x y theta", real=True)
    xd, yd, thd = sp.symbols("xd yd thd", real=True)
    m, Iz = sp.symbols("m I", positive=True)
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2
    A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])
    B = sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 1]])
    p = ns.Platform(name="uni", title="unicycle", q=(x, y, th), qd=(xd, yd, thd), nu=sp.symbols("v w", real=True),
                    tau=sp.symbols("F N", real=True), kinetic_energy=T, A=A, B=B, positive=(m, Iz),
                    params={m: 1.0, Iz: 0.1}, angles=(th,), nu_def=sp.Matrix([xd * sp.cos(th) + yd * sp.sin(th), thd]))
    return dataclasses.replace(p, **changes)


def test_the_declaration_without_traps_derives():
    assert ns.check_platform(unicycle()).structural_ok


@pytest.mark.parametrize("change, message", [
    ({"q": ("x", "y", "theta")}, "is a str, not a sympy Symbol"),
    ({"q": sp.symbols("x y theta")}, "coordinate x is not declared real"),
    ({"qd": sp.symbols("xd yd thd")}, "velocity xd is not declared real"),
    ({"A": [[0, 0, 1]]}, "A must be a sympy Matrix"),
    ({"B": np.eye(3)[:, :2]}, "B must be a sympy Matrix"),
    ({"kinetic_energy": 1.0}, "kinetic energy must be a sympy expression"),
])
def test_each_trap_is_one_line(change, message):
    with pytest.raises(PlatformError, match=message):
        ns.platform(unicycle(**change))


def test_a_velocity_missing_from_T_is_refused():
    p = unicycle()
    xd = p.qd[0]
    with pytest.raises(PlatformError, match=f"velocity {xd} does not appear"):
        ns.platform(dataclasses.replace(p, kinetic_energy=p.kinetic_energy.subs(xd, 0)))



def test_a_platform_file_is_data_and_derives_like_a_declared_platform(tmp_path):
    from pathlib import Path

    from nnstab_sym.cli import main

    root = Path(__file__).resolve().parents[2]
    p = ns.load_platform(root / "examples" / "wheeled.toml")
    d = ns.check_platform(p)
    assert d.structural_ok
    m, Iz, Iw, R, r = (next(s for s in p.params if str(s) == n) for n in ("m", "I", "I_w", "R", "r"))
    assert sp.simplify(d.model.Mbar - sp.diag(m + 2 * Iw / r**2, Iz + 2 * Iw * R**2 / r**2)) == sp.zeros(2, 2)
    assert main(["-q", "derive", "--platform", str(root / "examples" / "wheeled.toml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "wheeled" / "report.md").is_file()


@pytest.mark.parametrize("change, message", [
    ({"colour": "red"}, "unknown field colour"),
    ({"name": None}, "missing field name"),
    ({"coordinates": "x"}, "coordinates must be a list of names"),
    ({"coordinates": ["x c", "y", "theta"]}, "is not a name"),
    ({"kinetic_energy": "m*v_L**2"}, "unknown name 'v_L'"),
    ({"kinetic_energy": "open('f')"}, "unknown function 'open'"),
    ({"A": [["0", "1"], ["0"]]}, "rows of different lengths"),
    ({"angles": ["phi"]}, "phi is not a coordinate"),
    ({"positive": ["mass"]}, "mass is not a parameter"),
    ({"parameters": {"m": "heavy"}}, "parameters.m must be a finite number"),
    ({"B": [["1", "0"], ["0", "1"]]}, "input map B has shape"),
])
def test_a_bad_platform_file_is_one_line(change, message):
    from nnstab_sym.errors import UsageError
    from nnstab_sym.model.platform_file import parse_platform

    data = {"name": "uni", "coordinates": ["x", "y", "theta"], "velocities": ["xd", "yd", "thd"],
            "reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)", "w": "thd"},
            "inputs": ["F", "N"], "angles": ["theta"], "positive": ["m"],
            "parameters": {"m": 1.0}, "kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2",
            "A": [["-sin(theta)", "cos(theta)", "0"]], "B": [["cos(theta)", "0"], ["sin(theta)", "0"], ["0", "1"]]}
    assert parse_platform(data).n == 3
    data = {k: v for k, v in (data | change).items() if v is not None}
    with pytest.raises((PlatformError, UsageError), match=message):
        parse_platform(data)
