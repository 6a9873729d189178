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
                    params={m: 1.0, Iz: 0.1}, angles=(th,))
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

