"""Coordinate ranges in a platform file (`ranges = {phi = [-1.2, 1.2]}`): the checks of the declaration, the
structural claims and the simulation's metrics hold on them (nnstab_sym.model.platform_file, .platform_checks,
nnstab_sym.audit.checkers, nnstab_sym.simulation.integrate). Each failed on the code before ranges (the key was an
unknown field, sqrt(1 - x**2) was refused for every range, the bicycle's four claims failed at φ = ±π/2)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import PlatformError
from nnstab_sym.model.platform_file import dumps, parse_platform

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "bicycle.toml"
FILE = {"name": "uni", "coordinates": ["x", "y", "theta"], "velocities": ["xd", "yd", "thd"],
        "reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)", "w": "thd"},
        "inputs": ["F", "N"], "angles": ["theta"], "positive": ["m"],
        "parameters": {"m": 1.0}, "kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2 + sqrt(1 - x**2)*xd**2",
        "A": [["-sin(theta)", "cos(theta)", "0"]], "B": [["cos(theta)", "0"], ["sin(theta)", "0"], ["0", "1"]]}


def test_a_root_real_on_the_declared_range_is_accepted():
    """sqrt(1 - x**2) with x in [-0.9, 0.9]: real on the whole domain of the claims (refused before: no range)."""
    p = parse_platform(FILE | {"ranges": {"x": [-0.9, 0.9]}}, "robot.toml")
    x = next(s for s in p.q if str(s) == "x")
    assert p.ranges == {x: (-0.9, 0.9)} and p.domain_text() == "q with x ∈ [-0.9, 0.9]"


@pytest.mark.parametrize("r", [[-2, 2], [-0.5, 1.01]])
def test_a_root_not_real_on_the_declared_range_is_one_line(r):
    with pytest.raises(PlatformError, match=r"^robot.toml: kinetic_energy: sqrt\(1 - x\*\*2\) is not real on the "
                                            r"range of x \(x = .* in ranges.x = .* makes its argument -") as info:
        parse_platform(FILE | {"ranges": {"x": r}}, "robot.toml")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("ranges, message", [
    ({"x": [1.0, 1.0]}, r"ranges.x: lo < hi is required, got \[1, 1\]"),
    ({"x": [2.0, -2.0]}, r"ranges.x: lo < hi"),
    ({"x": [0.0, float("inf")]}, r"ranges.x: a range is \[lo, hi\], two finite numbers"),
    ({"x": [float("nan"), 1.0]}, r"ranges.x: a range is \[lo, hi\], two finite numbers"),
    ({"x": [0.5]}, r"ranges.x: a range is \[lo, hi\], two numbers"),
    ({"x": ["-1", "1"]}, r"ranges.x: a range is \[lo, hi\], two numbers"),
    ({"x": [True, 1]}, r"ranges.x: a range is \[lo, hi\], two numbers"),
    ({"xd": [-1, 1]}, r"ranges.xd: xd is not a coordinate"),
    ({"m": [0.5, 2]}, r"ranges.m: m is not a coordinate"),
    ([["x", -1, 1]], r"ranges must be a table coordinate = \[lo, hi\]"),
])
def test_a_malformed_range_is_one_line_naming_the_key(ranges, message):
    with pytest.raises(PlatformError, match="^robot.toml: " + message) as info:
        parse_platform(FILE | {"kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2", "ranges": ranges}, "robot.toml")
    assert "\n" not in str(info.value)


def test_a_range_declared_in_python_is_checked_too():
    from dataclasses import replace

    p = parse_platform(FILE | {"ranges": {"x": [-0.9, 0.9]}}, "robot.toml")
    x, xd = p.q[0], p.qd[0]
    for bad, message in (({x: (0.5, 0.5)}, "lo < hi"), ({xd: (-1.0, 1.0)}, "xd is not a coordinate"),
                         ({x: (-0.9, float("inf"))}, "two finite numbers")):
        with pytest.raises(PlatformError, match=r"^robot\.toml: ranges\.x?d?: .*" + message):
            replace(p, ranges=bad).check()  # read from a file: its messages name the file
        with pytest.raises(PlatformError, match=r"^platform uni: ranges\.x?d?: .*" + message):
            replace(p, ranges=bad, source="").check()  # built in Python: the platform's name


def test_the_cli_refuses_a_bad_range_with_exit_2(tmp_path, capsys):
    from nnstab_sym.cli import main

    (tmp_path / "robot.toml").write_text(EXAMPLE.read_text().replace("phi = [-1.2, 1.2]", "phi = [1.2, -1.2]"))
    assert main(["-q", "derive", "--platform", str(tmp_path / "robot.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.toml: ranges.phi: lo < hi" in err[0]


def test_the_sampled_points_of_the_checks_lie_in_the_ranges():
    """The realness, quadratic-form and rank checks evaluate at these points: an angle with a range is sampled in
    it, not over its period (before: φ = atan(p) + π, outside |φ| ≤ 1.2)."""
    from nnstab_sym.model.platform_checks import _points
    from nnstab_sym.model.platform_file import load_platform

    p = load_platform(EXAMPLE)
    phi = p.q[3]
    values = [float(pt[phi]) for pt in _points(p)]
    assert all(-1.2 <= v <= 1.2 for v in values), values
    from dataclasses import replace

    assert any(abs(float(pt[phi])) > 1.2 for pt in _points(replace(p, ranges={})))  # the period, without


def test_the_rank_check_uses_the_range():
    """A constraint that is dependent exactly on the declared range is refused; outside it, it is independent at
    generic points (so the full-period points accept it)."""
    data = FILE | {"kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2", "coordinates": ["x", "y", "theta"],
                   "A": [["-sin(theta)", "cos(theta)", "0"], ["-sin(theta)", "cos(theta)", "max(0, x - 1)"]],
                   "reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)"}, "inputs": ["F"],
                   "B": [["cos(theta)"], ["sin(theta)"], ["0"]]}
    parse_platform(data | {"ranges": {"x": [1.5, 1.8]}}, "robot.toml")  # rank 2 there
    with pytest.raises(PlatformError, match=r"^robot.toml: A: rank\(A\) = 1 < 2 rows"):
        parse_platform(data | {"ranges": {"x": [-1, 1]}}, "robot.toml")


def test_ranges_survive_dumps():
    from nnstab_sym.model.platform_file import load_platform

    p = load_platform(EXAMPLE)
    text = dumps(p)
    assert "ranges = {phi = [-1.2, 1.2]}" in text
    assert parse_platform(tomllib.loads(text), "again").ranges == p.ranges


# ---------------------------------------------------------------- the claims' checkers on a range


def _claim(kind: str, M: sp.Matrix, phi: sp.Symbol, ranges: dict, **data):
    from nnstab_sym.audit.claims import Claim

    return Claim("t.c", ("9",), "test", kind, {"matrix": M, "angles": (phi,), "ranges": ranges, **data},
                 domain={str(s): r for s, r in ranges.items()})


@pytest.mark.parametrize("ranges, verdict", [({}, "fails"), ((-1.6, 1.6), "fails"), ((-1.2, 1.2), "holds")])
def test_the_pole_of_tan_phi_is_searched_in_the_range(ranges, verdict):
    """S of the bicycle: a basis on |φ| ≤ 1.2; a range that contains φ = π/2 (or none) keeps the pole."""
    from nnstab_sym.audit.checkers import check_basis, check_bounded, check_spd

    phi, th = sp.symbols("phi theta", real=True)
    rng = {phi: ranges} if ranges else {}
    S = sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [sp.tan(phi) / 2, 0], [0, 1]])
    Mbar = sp.Matrix([[1 + sp.tan(phi)**2, sp.tan(phi) / 2], [sp.tan(phi) / 2, 1]])
    results = [check_basis(_claim("basis", S, phi, rng)), check_spd(_claim("spd", Mbar, phi, rng)),
               check_bounded(_claim("bounded", Mbar, phi, rng, coordinates=(th, phi)))]
    assert [r.verdict.value for r in results] == [verdict] * 3, [r.detail for r in results]
    if verdict == "fails":
        assert "pi/2" in results[0].detail


def test_bounded_is_not_decided_for_a_denominator_that_may_vanish_in_the_range():
    from nnstab_sym.audit.checkers import check_bounded

    x, phi = sp.symbols("x phi", real=True)
    M = sp.Matrix([[1 / (x + sp.sin(phi))]])  # two coordinates in one factor: not proven nonzero
    r = check_bounded(_claim("bounded", M, phi, {x: (2.0, 3.0), phi: (-1.0, 1.0)}, coordinates=(x, phi)))
    assert r.verdict.value == "undecided"
    r = check_bounded(_claim("bounded", sp.Matrix([[1 / (2 + x)]]), phi, {x: (0.0, 3.0)}, coordinates=(x, phi)))
    assert r.verdict.value == "holds"  # one ranged coordinate, no zero in [0, 3]
    r = check_bounded(_claim("bounded", sp.Matrix([[1 / (2 + x)]]), phi, {x: (-3.0, 3.0)}, coordinates=(x, phi)))
    assert r.verdict.value == "fails"  # the pole x = -2 is in the range


# ---------------------------------------------------------------- the simulation leaving a range


def _trajectory(phi: np.ndarray):
    from nnstab_sym.simulation.integrate import Trajectory

    t = np.linspace(0.0, 1.0, len(phi))
    X = np.zeros((len(phi), 4))
    X[:, 3] = phi
    return Trajectory("nn", t, X, {})


def test_a_run_that_leaves_a_declared_range_says_where_and_when():
    from nnstab_sym.simulation.integrate import range_metrics
    from nnstab_sym.simulation.report import _domain_lines

    sc = SimpleNamespace(platform_ref=str(EXAMPLE))
    inside = range_metrics(sc, _trajectory(np.linspace(0.0, 1.0, 11)))
    assert inside == {"coordinate_extents": {"phi": [0.0, 1.0]}, "left_range": None}
    out = range_metrics(sc, _trajectory(np.linspace(0.0, 1.5, 11)))
    assert out["left_range"] == {"coordinate": "phi", "t": 0.9, "value": pytest.approx(1.35), "range": [-1.2, 1.2]}
    lines = _domain_lines({"nn": out, "pd": inside})
    assert any("Warning: the NN controller" in s and "phi = 1.35 at t = 0.9 s" in s for s in lines), lines
    assert not any("stayed inside" in s for s in lines)
    assert range_metrics(SimpleNamespace(platform_ref="diffdrive"), _trajectory(np.zeros(3))) == {}
    assert range_metrics(SimpleNamespace(), _trajectory(np.zeros(3))) == {}  # a study's stand-in


def test_nnstab_simulate_warns_and_exits_1_when_a_run_leaves_the_range(tmp_path, capsys, monkeypatch):
    """The command's side (the runs replaced by their metrics, so no loop is built): a run that left a range is a
    warning on stderr naming the coordinate and the time, and exit status 1; inside every range, exit 0."""
    from nnstab_sym.cli import main
    from nnstab_sym.paths import verify_dir
    from nnstab_sym.simulation import integrate, report
    from nnstab_sym.simulation.integrate import range_metrics

    design = verify_dir() / "designs" / "bicycle-tracking.toml"
    sc = SimpleNamespace(platform_ref=str(EXAMPLE))
    for phi, status in ((np.linspace(0.0, 1.5, 11), 1), (np.linspace(0.0, 1.0, 11), 0)):
        m = {"finite": True, "rms_position_error_after_transient": 0.01, "max_abs_tau": 1.0, "time_within_band": 0.0,
             **range_metrics(sc, _trajectory(phi))}
        monkeypatch.setattr(integrate, "check_step", lambda sc: 0.0)
        monkeypatch.setattr(report, "run", lambda sc, step=None, m=m: ({"report.md": "r\n"},
                                                                       {"controllers": {"nn": m}, "integration": {}}))
        assert main(["-q", "simulate", str(design), "--out", str(tmp_path / "out")]) == status
        err = capsys.readouterr().err
        assert ("warning: bicycle-tracking [nn]: left the model's domain: phi = 1.35 at t = 0.9 s, outside its "
                "declared range [-1.2, 1.2]" in err) == (status == 1), err


def test_a_design_that_starts_outside_a_range_is_refused_in_one_line(tmp_path):
    from nnstab_sym.errors import UsageError
    from nnstab_sym.paths import verify_dir
    from nnstab_sym.simulation import design

    text = (verify_dir() / "designs" / "bicycle-tracking.toml").read_text()
    pose = next(line for line in text.splitlines() if line.startswith("pose = "))
    (tmp_path / "d.toml").write_text(text.replace('file = "../../examples/bicycle.toml"', f'file = "{EXAMPLE}"')
                                     .replace(pose, "pose = [0.0, -0.3, 0.6, 1.3]"))
    with pytest.raises(UsageError, match=r"d.toml: initial.pose\[3\] = 1.3 \(phi\) is outside the declared range "
                                         r"ranges.phi = \[-1.2, 1.2\]") as info:
        design.load(tmp_path / "d.toml")
    assert "\n" not in str(info.value)
