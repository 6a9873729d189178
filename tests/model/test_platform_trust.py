"""Models you can trust (issue 24): a complex, rank-deficient, undeclared or too large platform is one line,
before any derivation. Each case here derived (or hung) silently before these checks."""

from __future__ import annotations

import dataclasses
import time

import pytest
import sympy as sp

import nnstab_sym as ns
from nnstab_sym.errors import PlatformError, UsageError
from nnstab_sym.model.platform_file import parse_platform

x, y, th, phR, phL = sp.symbols("x y theta phi_R phi_L", real=True)
xd, yd, thd, phRd, phLd = sp.symbols("xd yd thd phid_R phid_L", real=True)
m, Iz, R, r = sp.symbols("m I R r", positive=True)


def unicycle(**changes) -> ns.Platform:
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2
    p = ns.Platform(name="uni", title="unicycle", q=(x, y, th), qd=(xd, yd, thd), nu=sp.symbols("v w", real=True),
                    tau=sp.symbols("F N", real=True), kinetic_energy=T, A=sp.Matrix([[-sp.sin(th), sp.cos(th), 0]]),
                    B=sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 1]]), positive=(m, Iz),
                    params={m: 1.0, Iz: 0.1}, angles=(th,), nu_def=sp.Matrix([xd * sp.cos(th) + yd * sp.sin(th), thd]))
    return dataclasses.replace(p, **changes)


def wheel_angles(third_row: sp.Matrix | None = None) -> ns.Platform:
    """x, y, θ and both wheel angles: no slip and each wheel rolling (3 constraints), S stated in (v, ω)."""
    c, s = sp.cos(th), sp.sin(th)
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + (phRd**2 + phLd**2) / 50
    A = sp.Matrix([[-s, c, 0, 0, 0], [c, s, R, -r, 0], [c, s, -R, 0, -r]])
    if third_row is not None:
        A[2, :] = third_row
    S = sp.Matrix([[c, 0], [s, 0], [0, 1], [1 / r, R / r], [1 / r, -R / r]])
    B = sp.Matrix([[0, 0], [0, 0], [0, 0], [1, 0], [0, 1]])
    return ns.Platform(name="wheels", title="wheel angles", q=(x, y, th, phR, phL), qd=(xd, yd, thd, phRd, phLd),
                       nu=sp.symbols("v omega", real=True), tau=sp.symbols("tau_R tau_L", real=True),
                       kinetic_energy=T, A=A, B=B, S=S, positive=(m, Iz, R, r),
                       params={m: 10.0, Iz: 5.0, R: 0.5, r: 0.05}, angles=(th, phR, phL))


def test_the_wheel_angle_platform_with_its_three_constraints_is_accepted():
    wheel_angles().check()


k = sp.Symbol("k", real=True)


@pytest.mark.parametrize("change, message", [
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + sp.I * xd**2}, "kinetic_energy: complex"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + sp.sqrt(-1) * xd**2}, "imaginary unit"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + sp.sqrt(sp.cos(th) - 2) * thd**2},
     "kinetic_energy: complex at"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + sp.sqrt(k) * thd**2, "params": {m: 1.0, Iz: 0.1, k: -1.0}},
     "complex with the parameters' values"),
    ({"params": {m: 1.0, Iz: 0.1, k: 1j}}, "parameters.k: the value 1j is not a finite real number"),
    ({"params": {m: 1.0, Iz: 0.1, k: sp.I}}, "parameters.k: the value I is not a finite real number"),
    ({"B": sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, sp.I]])}, r"B\[2\]\[1\]: complex"),
    ({"A": sp.Matrix([[-sp.sin(th), sp.cos(th), sp.Symbol("c", real=True)]])},
     r"A\[0\]\[2\]: the symbol c is declared in none of the coordinates or parameters"),
    ({"A": sp.Matrix([[-sp.sin(th), sp.cos(th), sp.Symbol("m", real=True)]])}, "other assumptions"),
    ({"B": sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, xd]])}, "xd is a velocity"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + sp.Symbol("g", real=True) * xd**2},
     "kinetic_energy: the symbol g is declared in none"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + sp.zoo * xd**2}, "not a finite number"),
    ({"kinetic_energy": m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + xd**3}, "not a quadratic form"),
])
def test_a_wrong_model_from_python_is_one_line_before_deriving(change, message):
    with pytest.raises(PlatformError, match=message):
        ns.platform(unicycle(**change))


def test_dependent_constraints_are_refused_even_with_s_stated():
    A = wheel_angles().A
    with pytest.raises(PlatformError, match=r"rank\(A\) = 2 < 3 rows .* A\[2\] depends on the rows before it"):
        wheel_angles(third_row=A[0, :] + A[1, :]).check()


def test_a_stated_s_is_checked_at_exact_points():
    p = wheel_angles()
    bad = p.S.copy()
    bad[3, 1] = 2 * R / r  # the right wheel's rate wrong for ω
    with pytest.raises(PlatformError, match="S: A·S ≠ 0"):
        dataclasses.replace(p, S=bad).check()
    flat = p.S.copy()
    flat[:, 1] = 2 * flat[:, 0]  # two parallel columns: A·S = 0 but rank 1
    with pytest.raises(PlatformError, match=r"rank\(S\) = 1 < n − rank\(A\) = 2"):
        dataclasses.replace(p, S=flat).check()


FILE = {"name": "uni", "coordinates": ["x", "y", "theta"], "velocities": ["xd", "yd", "thd"],
        "reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)", "w": "thd"},
        "inputs": ["F", "N"], "angles": ["theta"], "positive": ["m"],
        "parameters": {"m": 1.0, "k": -1.0}, "kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2",
        "A": [["-sin(theta)", "cos(theta)", "0"]], "B": [["cos(theta)", "0"], ["sin(theta)", "0"], ["0", "1"]]}
BASE_T = "m*(xd**2 + yd**2)/2 + thd**2/2"
SYMS11 = "(x + y + theta + xd + yd + thd + m + k + sin(x) + cos(y) + 1)"


@pytest.mark.parametrize("change, message", [
    ({"kinetic_energy": BASE_T + " + sqrt(-1)*xd**2"}, "robot.toml: kinetic_energy: complex"),
    ({"kinetic_energy": BASE_T + " + log(-1)*xd**2"}, "robot.toml: kinetic_energy: complex"),
    ({"kinetic_energy": BASE_T + " + (-1)**0.5*xd**2"}, "robot.toml: kinetic_energy: complex"),
    ({"kinetic_energy": BASE_T + " + (-2)**0.3*xd**2"}, "robot.toml: kinetic_energy: complex"),
    ({"kinetic_energy": BASE_T + " + sqrt(k)*xd**2"}, "robot.toml: kinetic_energy: complex with the parameters"),
    ({"kinetic_energy": BASE_T + " + sqrt(cos(theta) - 2)*xd**2"}, "robot.toml: kinetic_energy: complex at"),
    ({"A": [["-sin(theta)", "cos(theta)", "sqrt(-4)"]]}, r"robot.toml: A\[0\]\[2\]: complex"),
    ({"kinetic_energy": BASE_T + " + 1e999*xd**2"}, "robot.toml: kinetic_energy: a number too large"),
    ({"kinetic_energy": float("nan")}, "robot.toml: kinetic_energy: nan is not a finite number"),
    ({"kinetic_energy": BASE_T + " + 1/0*xd**2"}, "robot.toml: kinetic_energy"),
    ({"kinetic_energy": "sinh(sinh(sinh(sinh(sinh(sinh(sinh(sinh(xd**2 + yd**2 + thd**2))))))))"},
     "robot.toml: kinetic_energy: (not a quadratic form|cannot be evaluated)"),
    ({"kinetic_energy": BASE_T + f" + {SYMS11}**64*xd**2"}, "robot.toml: kinetic_energy: expression too large"),
    ({"kinetic_energy": f"{SYMS11}**64"}, "robot.toml: kinetic_energy: expression too large"),
])
def test_a_wrong_model_from_a_file_is_one_line_naming_file_and_key_in_seconds(change, message):
    assert parse_platform(FILE, "robot.toml").n == 3
    t0 = time.perf_counter()
    with pytest.raises((PlatformError, UsageError), match=message):
        parse_platform(FILE | change, "robot.toml")
    assert time.perf_counter() - t0 < 10


def _toml(data: dict) -> str:
    """The top-level keys of a platform file dict as TOML (tables inline; [parameters] left to the caller)."""
    import json

    def value(v):
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {json.dumps(x)}" for k, x in v.items()) + "}"
        return json.dumps(v)

    return "\n".join(f"{k} = {value(v)}" for k, v in data.items() if k != "parameters")


def test_the_cli_refuses_a_complex_platform_file_in_one_line_with_exit_2(tmp_path, capsys):

    from nnstab_sym.cli import main

    text = _toml(FILE)
    text = text.replace(BASE_T, BASE_T + " + sqrt(-1)*xd**2")
    path = tmp_path / "robot.toml"
    path.write_text(text + "\n[parameters]\nm = 1.0\nk = -1.0\n")
    assert main(["-q", "derive", "--platform", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.toml: kinetic_energy: complex" in err[0]


def test_a_numerical_failure_inside_the_claims_is_one_line_with_exit_2(tmp_path, capsys, monkeypatch):
    import numpy as np

    from nnstab_sym.audit import derivation
    from nnstab_sym.cli import main

    def singular(claim):
        raise np.linalg.LinAlgError("Eigenvalues did not converge")

    monkeypatch.setattr(derivation, "run", singular)
    with pytest.raises(PlatformError, match=r"platform uni: checking the claim .* failed numerically \(LinAlgError"):
        ns.check_platform(unicycle())
    path = tmp_path / "robot.toml"

    path.write_text(_toml(FILE) + "\n[parameters]\nm = 1.0\nk = -1.0\n")
    assert main(["-q", "derive", "--platform", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "failed numerically (LinAlgError: Eigenvalues did not converge)" in err[0]


def test_a_numerical_failure_inside_the_derivation_is_one_line(monkeypatch):
    from nnstab_sym import cache
    from nnstab_sym.model import dynamics

    def overflow(platform):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(dynamics, "_derive", overflow)
    monkeypatch.setattr(dynamics, "_DERIVED", {})
    with cache.disabled(), pytest.raises(PlatformError, match=r"platform uni: the derivation failed numerically "
                                                              r"\(ZeroDivisionError: division by zero\)"):
        dynamics.derive(unicycle())


@pytest.mark.parametrize("value", [1j, complex(2, 0), sp.I, float("nan"), float("inf"), "3", None, True])
def test_a_parameter_value_from_python_that_is_not_a_finite_real_is_one_line_naming_it(value):
    with pytest.raises(ValueError, match=r"platform uni: parameter m: the value .* is not a finite real number"):
        unicycle().with_params(m=value)


@pytest.mark.parametrize("value", [1j, float("nan"), float("-inf"), "3"])
def test_a_design_parameter_from_python_that_is_not_a_finite_real_is_one_line_naming_it(value):
    from nnstab_sym.paths import verify_dir

    sc = ns.load_design(verify_dir() / "designs" / "paper-smooth.toml")
    with pytest.raises(ValueError, match=r"paper-smooth.toml: plant.m must be (a number|finite)") as exc:
        ns.with_params(sc, m=value)
    assert "\n" not in str(exc.value)


def test_the_cli_refuses_a_non_finite_parameter_in_a_design_with_exit_2(tmp_path, capsys):
    from nnstab_sym.cli import main
    from nnstab_sym.paths import verify_dir

    text = (verify_dir() / "designs" / "paper-smooth.toml").read_text()
    assert "\n[plant]\n" in text
    (tmp_path / "d.toml").write_text(text.replace("\n[plant]\n", "\n[plant]\nm = nan\n", 1))
    assert main(["-q", "simulate", str(tmp_path / "d.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plant.m" in err[0] and "finite" in err[0]


@pytest.mark.parametrize("extra, message", [
    (" + sqrt(1 - x**2)*xd**2", r"robot.toml: kinetic_energy: sqrt\(1 - x\*\*2\) is not real for every x \(x = 2 "
                                r"makes its argument -3\).* written through an angle in angles, e.g. x = sin\(u\)"),
    (" + (4 - y**2)**0.5*yd**2", r"robot.toml: kinetic_energy: .* is not real for every y \(y = 10 makes"),
    # complex on the sampled box already: the same advice
    (" + log(x)*xd**2 + xd**2", r"robot.toml: kinetic_energy: complex at .* must be real for every value of x .*"
                                r"written through an angle in angles"),
])
def test_a_root_of_a_coordinate_that_is_not_real_for_every_q_is_refused_saying_what_to_do(extra, message):
    """The claims are for every q: sqrt(1 - x**2) passed the sampled box when its points had |x| < 1."""
    with pytest.raises(PlatformError, match=message):
        parse_platform(FILE | {"kinetic_energy": BASE_T + extra}, "robot.toml")


def test_a_root_that_is_real_for_every_q_is_accepted():
    assert parse_platform(FILE | {"kinetic_energy": BASE_T + " + sqrt(1 + x**2)*xd**2"}, "robot.toml").n == 3
