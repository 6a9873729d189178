"""Design files read hostilely: a value that would be accepted and change nothing, a parameter a design could not
write where it belongs, a key from Python, a curve that overflows: each is one line naming the design's key."""

from __future__ import annotations

import dataclasses
import tomllib
import warnings

import pytest

import nnstab_sym as ns
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design

DESIGNS = verify_dir() / "designs"


def _data(name: str) -> dict:
    return tomllib.loads((DESIGNS / f"{name}.toml").read_text())


def _refused(data: dict, src: str = "d.toml") -> str:
    with pytest.raises(UsageError) as err:
        design.parse(data, src)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{src}: ")
    return msg


@pytest.mark.parametrize("name, key, read", [
    ("tracking-figure-eight", "k5", "k1"),  # k5: the gain of x_r of (23b), no x_r in tracking
    ("tracking-figure-eight", "eps", "k3"),  # ε of (23c): no switch g in tracking
    ("path-figure-eight", "k5", "theta_a"),
    ("path-figure-eight", "eps", "k2"),
    ("paper-exponential", "k1", "eps"),  # (70) has no gains k1, k2, k3; its ε is the metrics' ε-ball
])
def test_a_law_gain_the_law_does_not_read_is_refused(name, key, read):
    """Accepted on main, and the run was the default's: a silent no-op (a gain the law reads is still taken)."""
    data = _data(name)
    data["law"][key] = 0.3
    assert f"law.{key} is not read by law.kind" in _refused(data)
    with pytest.raises(UsageError, match=f"law.{key} is not read by law.kind"):  # and from Python alike
        ns.with_params(design.load(DESIGNS / f"{name}.toml"), **{key: 0.3})
    data = _data(name)
    data["law"][read] = 0.3
    assert design.parse(data, "d.toml").params[read] == 0.3


def test_a_platform_files_parameter_named_like_a_design_parameter_is_refused(tmp_path):
    """A true parameter eps of a platform file was to be written as law.eps (plant.eps: 'belongs in [law]'), and
    one named u_d could be written nowhere (task.u_d is for path following only)."""
    text = (verify_dir().parent / "examples" / "wheeled.toml").read_text()
    for name, home in (("eps", "law.eps"), ("u_d", "task.u_d"), ("k4_7", "controller.k4_7")):
        (tmp_path / "robot.toml").write_text(text.replace("r = 0.05", f"r = 0.05\n{name} = 0.3"))
        data = _data("wheeled-tracking")
        data["platform"] = {"file": "robot.toml"}
        msg = _refused(data, str(tmp_path / "d.toml"))
        assert f"its parameter {name} has the name of the design's {home}" in msg


def test_a_controller_switch_given_in_python_is_refused_in_one_line():
    """On main with_params(c_nn=0) was accepted (each controller then set c_nn again: ignored) and design_dict of it
    raised a KeyError."""
    sc = design.load(DESIGNS / "paper-smooth.toml")
    with pytest.raises(UsageError, match=r"c_nn is not a parameter of a design \(the switches c_\* are set by "
                                         "controllers\\)"):
        ns.with_params(sc, c_nn=0.0)


def test_the_older_layouts_top_level_law_says_it_is_the_older_layout():
    old = {"name": "x", "law": "smooth", "initial": {"pose": [0.0, 1.0, 0.0]}}  # main: "missing table [task]"
    assert "the older flat scenario layout is no longer read" in _refused(old)
    old["task"] = {"kind": "point"}  # main: "law must be a table, got 'smooth'"
    assert "the older flat scenario layout is no longer read" in _refused(old)


def test_keys_from_python_are_named_as_keys():
    data = _data("paper-smooth")
    data["law"][1] = 2.0  # main: "unknown field law[1]", a list index
    assert _refused(data) == "d.toml: unknown field law.1"
    data = _data("tracking-figure-eight")
    data["task"]["reference"][1] = 2.0  # main: 'task.reference[1]."[key]" must be a string, got 1'
    assert _refused(data) == "d.toml: unknown field task.reference.1"


def test_a_curve_that_overflows_is_one_line_without_warnings():
    """period = 1e300: main printed numpy's RuntimeWarnings (`nnstab: warning: invalid value ...`, 4 lines) before
    the error."""
    data = _data("tracking-figure-eight")
    data["task"]["reference"]["period"] = 1e300
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "omega_r is not finite" in _refused(data)


def test_x_r_of_a_tracking_design_made_in_python_is_refused():
    """The file refuses initial.x_r for tracking; a Design made in Python takes it (into the unused x_r slot of the
    state) and design_dict drops it, so it reads back as another design."""
    sc = design.load(DESIGNS / "tracking-figure-eight.toml")
    with pytest.raises(UsageError, match=r"initial.x_r is the state of \(23b\), for the point-stabilization laws"):
        dataclasses.replace(sc, x_r=0.5)
    assert dataclasses.replace(design.load(DESIGNS / "paper-smooth.toml"), x_r=0.5).x_r == 0.5


@pytest.mark.parametrize("name, var", [("paper-exponential", "k1"), ("tracking-figure-eight", "k5")])
def test_a_study_does_not_vary_a_gain_the_law_does_not_read(tmp_path, name, var):
    """On main the study ran every run alike (the gain changes nothing); its replay files now could not be read."""
    from nnstab_sym.simulation import study

    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\ndesign = "{(DESIGNS / f"{name}.toml").as_posix()}"\n'
                    f"[vary]\n{var} = {{ values = [1.0, 2.0] }}\n")
    with pytest.raises(UsageError, match=f"vary.{var}: unknown quantity"):
        study.load(path)


def test_a_list_too_long_in_the_reference_is_said_to_be_too_long():
    data = _data("tracking-figure-eight")  # main: "task.reference.points must be a number, got [[0, 0], ..."
    data["task"]["reference"] = {"kind": "waypoints", "points": [[i, 0] for i in range(10_001)], "duration": 10.0}
    assert _refused(data) == "d.toml: task.reference.points must hold at most 10000 entries, got 10001"


def test_a_platform_file_name_with_a_newline_is_named_as_platform_file():
    data = _data("tracking-figure-eight")  # main: "platform must be one of 'diffdrive', 'omni' or 'tricycle', ..."
    data["platform"] = {"file": "a\nb.toml"}
    assert _refused(data).startswith("d.toml: platform.file must name a .toml platform file (one line), got ")
