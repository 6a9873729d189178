"""Design files: platform + task + law + controller + plant as tables; each committed design reads back to the same
scenario after writing; every error names the design's own key, in one line."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

from nnstab_sym import limits
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design, scenario

DESIGNS = sorted((verify_dir() / "designs").glob("*.toml"))
FIELDS = ("name", "description", "law", "platform", "controllers", "pose", "velocity", "x_r", "weights_seed",
          "V_scale", "horizon", "dt", "log_every", "reference_check", "n_hidden", "reference", "params", "chosen")


def _same(a: scenario.Design, b: scenario.Design) -> None:
    for k in FIELDS:
        assert getattr(a, k) == getattr(b, k), k


def test_the_committed_designs_are_the_ones_the_issue_lists():
    names = {p.stem for p in DESIGNS}
    assert {"paper-smooth", "paper-exponential", "tracking-figure-eight", "path-figure-eight", "omni-tracking",
            "tricycle-tracking", "wheeled-tracking", "bicycle-tracking", "mismatch"} <= names
    for p in DESIGNS:
        data = tomllib.loads(p.read_text())
        design.file_model().model_validate(data)  # the one format: every committed file is a design (its schema)
        assert {"platform", "task", "law", "controller", "plant", "initial", "sim"} <= set(data), p
        assert (p.parent / p.stem / "report.md").is_file(), p  # and has committed outputs


@pytest.mark.parametrize("path", DESIGNS, ids=lambda p: p.stem)
def test_a_design_written_back_reads_as_the_same_scenario(path, tmp_path):
    sc = design.load(path)
    text = design.dumps(design.to_dict(sc, path))  # written in its own place: a platform file named as before
    again = design.parse(tomllib.loads(text), str(path))
    _same(sc, again)
    assert design.dumps(design.to_dict(again, path)) == text  # and the writer is deterministic


def test_the_older_flat_layout_is_refused_in_one_line_that_says_so():
    flat = {"name": "x", "law": "smooth", "initial": {"pose": [0, 1, 0]}, "params": {"m": 12.0}}
    with pytest.raises(UsageError) as err:
        design.parse(flat, "old.toml")
    assert str(err.value) == ("old.toml: unknown field params (a design has the tables platform, task, law, "
                              "controller, plant, initial, sim, chosen) (the older flat scenario layout is no longer "
                              "read: docs/file-formats.md gives its design tables)")
    assert not hasattr(scenario, "parse_layout") and not hasattr(design, "to_flat")


def test_parameters_land_in_the_loop_from_their_tables():
    sc = design.load(verify_dir() / "designs" / "wheeled-tracking.toml")
    assert sc.params["m"] == 15.0 and sc.params["I_w"] == 0.004 and sc.params["I_w_n"] == 0.002
    sc = design.load(verify_dir() / "designs" / "path-figure-eight.toml")
    assert sc.params["u_d"] == 0.3 and sc.params["theta_a"] == 0.8 and sc.lambda0 == 0.0
    assert design.section_of("u_d") == "task.u_d" and design.section_of("k4_3") == "controller.k4_3"
    assert design.section_of("m_n") == "controller.nominal.m" and design.section_of("fv_2") == "plant.fv_2"
    assert design.section_of("k_phi") == "law.k_phi" and design.section_of("kappa") == "controller.kappa"


def _paper() -> dict:
    return tomllib.loads((verify_dir() / "designs" / "paper-smooth.toml").read_text())


def _smooth_switch() -> dict:
    return tomllib.loads((verify_dir() / "designs" / "paper-smooth-switch.toml").read_text())


def _tracking() -> dict:
    return tomllib.loads((verify_dir() / "designs" / "tracking-figure-eight.toml").read_text())


def _edit(data: dict, path: str, value) -> dict:
    *tables, key = path.split(".")
    t = data
    for tb in tables:
        t = t.setdefault(tb, {})
    if value is None:
        t.pop(key, None)
    else:
        t[key] = value
    return data


@pytest.mark.parametrize("base, path, value, needle", [
    (_paper, "plant.m", -1.0, "plant.m must be positive"),
    (_paper, "plant.m", "heavy", "plant.m must be a number"),
    (_paper, "plant.k1", 3.0, r"plant.k1 belongs in \[law\] \(as law.k1\)"),
    (_paper, "law.m", 3.0, r"law.m belongs in \[plant\]"),
    (_paper, "plant.m_n", 3.0, r"belongs in \[controller.nominal\] \(as controller.nominal.m\)"),
    (_paper, "controller.nominal.m", 0.0, "controller.nominal.m must be positive"),
    (_paper, "controller.c_or", 1.0, "the switches c_. are set by controllers"),
    (_paper, "controller.n_hidden", 0, "controller.n_hidden must be at least 1"),
    (_paper, "controller.V_scale", -1.0, "controller.V_scale must be non-negative"),
    (_paper, "controller.wobble", 1.0, "unknown field plant.wobble|unknown field controller.wobble"),
    (_paper, "task.kind", "chase", "task.kind must be one of point, tracking, path"),
    (_paper, "task.band", 0.1, "task.band is for task.kind = 'tracking' or 'path'"),
    (_paper, "law.kind", "tracking", "law.kind must be one of smooth, exponential for task.kind = 'point'"),
    (_paper, "law.kind", None, "law.kind is needed for task.kind = 'point'"),
    (_paper, "task", None, r"missing table \[task\]|missing field"),
    (_paper, "platform", {"name": "omni", "file": "r.toml"}, "not both"),
    (_paper, "platform", {"nam": "omni"}, "unknown field platform.nam"),
    (_paper, "platform", 3, "platform must be a table"),
    (_paper, "plant", [1], "plant must be a table"),
    (_paper, "initial.x", 1.0, "unknown field initial.x"),
    (_paper, "sim.dt", -1.0, "sim.dt must be positive"),
    (_paper, "extra", 1, "unknown field extra"),
    (_tracking, "task.reference", None, r"needs a \[task.reference\] table"),
    (_tracking, "task.reference.a", -1.0, "task.reference.a must be positive"),
    (_tracking, "task.reference.transient", 3.0, r"transient belongs to \[task\]"),
    (_tracking, "task.transient", 99.0, "task.transient must be in"),
    (_tracking, "task.lambda0", 1.0, "task.lambda0 is for task.kind = 'path'"),
    (_tracking, "law.kind", "path", "law.kind must be one of tracking"),
    (_tracking, "platform", {"name": "omni"}, "initial.velocity must be a list of 3 numbers on omni"),
    (_paper, "task.kind", [1], "task.kind must be one of"),
    (_paper, "law.kind", 3, "law.kind must be a string"),
    (_paper, "platform", {"name": "bogus"}, "platform.name must be one of diffdrive, omni, tricycle"),
    (_paper, "platform", {"file": 1}, "platform.file must name a .toml platform file"),
    (_tracking, "task.reference.kind", ["waypoints"], "task.reference.kind must be one of"),
    (_tracking, "task.reference.zz", 1.0, "task.reference: unknown field zz"),
    (_tracking, "task.reference", {"kind": "waypoints", "points": [[0, 0], [10**400, 0], [2, 0]], "duration": 9.0},
     "task.reference.points must hold finite numbers"),
    (_tracking, "initial.x_r", 1.0, "initial.x_r is the state of .23b., for task.kind = 'point' only"),
    (_tracking, "task.u_d", 0.3, "task.u_d is for task.kind = 'path'"),
    (_paper, "law.switch", "fast", "law.switch must be one of paper, smooth"),
    (_paper, "law.switch_width", 0.01, "law.switch_width is for law.switch = 'smooth'"),
    (_smooth_switch, "law.switch_width", 0.05, r"law.switch_width must be in \(0, eps\)"),
    (_smooth_switch, "law.kind", "exponential", "law.switch = 'smooth' is for law.kind = 'smooth'"),
])
def test_errors_name_the_designs_keys_in_one_line(base, path, value, needle):
    with pytest.raises(UsageError, match=needle) as info:
        design.parse(_edit(base(), path, value), "d.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("d.toml: ")
    assert "params." not in msg and "nn.n_hidden" not in msg  # the flat layout's keys never leak into a design


def test_the_smooth_switch_design_round_trips():
    """[law] switch = "smooth" is the scenario law smooth-blend, and writing it back gives the same table."""
    sc = design.parse(_smooth_switch(), "d.toml")
    assert sc.law == "smooth-blend" and sc.param_values()["switch_width"] == 0.025
    law = design.to_dict(sc)["law"]
    assert (law["kind"], law["switch"], law["switch_width"]) == ("smooth", "smooth", 0.025)
    _same(sc, design.parse(design.to_dict(sc), "d.toml"))


def test_the_study_replay_file_is_a_design():
    files = sorted((verify_dir() / "studies").glob("*/worst/*.toml"))
    assert files
    for f in files:
        design.file_model().model_validate(tomllib.loads(f.read_text()))
        assert design.load(f).name.startswith(f.parent.parent.name)


def test_a_design_built_in_python_is_written_and_read_back(tmp_path):
    sc = design.load(verify_dir() / "designs" / "omni-tracking.toml")
    mine = replace(sc, name="mine", params=dict(sc.params, m=20.0, k4_3=30.0), source="")
    path = tmp_path / "mine.toml"
    path.write_text(design.dumps(design.to_dict(mine)))
    back = design.load(path)
    assert back.params["m"] == 20.0 and back.params["k4_3"] == 30.0 and back.platform == "omni"
    assert "[controller]" in path.read_text() and "k4_3 = 30.0" in path.read_text()


def test_a_platform_files_parameter_in_the_wrong_table_is_refused():
    data = tomllib.loads((verify_dir() / "designs" / "wheeled-tracking.toml").read_text())
    data["law"]["I_w"] = data["plant"].pop("I_w")
    with pytest.raises(UsageError, match=r"law.I_w belongs in \[plant\] \(as plant.I_w\)"):
        design.parse(data, str(verify_dir() / "designs" / "wheeled-tracking.toml"))


def test_a_non_string_key_from_python_is_one_line():
    data = _paper()
    data["plant"][1] = 2.0
    with pytest.raises(UsageError, match="unknown field plant.1"):
        design.parse(data, "d.toml")


def test_a_design_with_odd_characters_and_a_platform_file_is_written_anywhere(tmp_path):
    """A DEL in the description (TOML forbids it raw) and a platform file named relative to the design: written to
    another folder, the design reads back to the same scenario."""
    sc = design.load(verify_dir() / "designs" / "wheeled-tracking.toml")
    sc = replace(sc, description="del \x7f, quote \", newline \n, °")
    elsewhere = tmp_path / "a" / "b" / "mine.toml"
    elsewhere.parent.mkdir(parents=True)
    elsewhere.write_text(design.dumps(design.to_dict(sc, elsewhere)))
    back = design.load(elsewhere)
    assert back.description == sc.description and back.params == sc.params
    assert Path(back.platform_ref).resolve() == Path(sc.platform_ref).resolve()
    absolute = design.to_dict(sc)["platform"]["file"]  # no destination: the absolute path
    assert Path(absolute).is_absolute()


def test_a_platform_parameter_named_like_a_nominal_copy_is_refused(tmp_path):
    from nnstab_sym.errors import PlatformError

    text = (verify_dir().parent / "examples" / "wheeled.toml").read_text().replace("I_w", "w_n")
    (tmp_path / "robot.toml").write_text(text)
    from nnstab_sym.model.platform_file import load_platform

    with pytest.raises((PlatformError, UsageError), match="parameters.w_n: a name ending in _n"):
        load_platform(tmp_path / "robot.toml")


def test_a_value_of_the_design_is_named_by_its_key_in_the_file(monkeypatch):
    from nnstab_sym.simulation.design_keys import design_key

    assert design_key(("params", "m")) == ("plant", "m") and design_key(("params", "m_n")) == (
        "controller", "nominal", "m")
    assert design_key(("n_hidden",)) == ("controller", "n_hidden") and design_key(("law",)) == ("law", "kind")
    assert design_key(("reference", "band")) == ("task", "band") and design_key(("reference", "points", 2)) == (
        "task", "reference", "points", 2)
    assert design_key(("pose", 0)) == ("initial", "pose", 0) and design_key(("params", "u_d")) == ("task", "u_d")
    smooth = tomllib.loads((verify_dir() / "designs" / "paper-smooth.toml").read_text())
    with pytest.raises(UsageError) as err:  # every law named alike (the text is not rewritten afterwards)
        design.parse(_edit(smooth, "plant.zz", 1.0), "d.toml")
    assert str(err.value) == "d.toml: unknown field plant.zz for platform diffdrive and law.kind smooth"
    with pytest.raises(UsageError) as err:  # a name no platform knows, named where it was written
        design.parse(_edit(_paper(), "plant.foo_n", 1.0), "d.toml")
    assert str(err.value) == "d.toml: unknown field plant.foo_n for platform diffdrive and law.kind smooth"
    wheeled = verify_dir() / "designs" / "wheeled-tracking.toml"
    with pytest.raises(UsageError) as err:
        design.parse(_edit(tomllib.loads(wheeled.read_text()), "law.zz", 1.0), str(wheeled))
    assert str(err.value).endswith("unknown field law.zz for platform ../../examples/wheeled.toml")
    sc = design.parse(_edit(smooth, "plant.zz", None), "d.toml")
    monkeypatch.setattr(limits, "_current", limits.Limits(max_n_hidden=5))
    with pytest.raises(UsageError, match=r"^d\.toml: controller\.n_hidden = 10 is over the limit of 5 "):
        sc.check_sizes()  # a check after loading names the design's key too
    with pytest.raises(UsageError, match=r"^<design>: initial\.pose\[1\] must be finite"):  # and in Python
        scenario.Design("p", "", "smooth", ["nn"], (0, float("inf"), 0))
