"""What a new user meets first (issue 26, item 8): the CLI with relative paths, the docstrings `help()` shows, the
names and labels of the data and figures. Each test failed on the code before its fix."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

import nnstab_sym as ns
from nnstab_sym.simulation.closed_loop import MODES

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None, reason="needs gcc and make")
def test_make_with_relative_folders_builds_where_it_is_told(tmp_path, monkeypatch):
    # `nnstab codegen DESIGN --out rel --build`: make ran in rel/ with BUILD=rel/build, so the build landed in
    # rel/rel/build and the demo was not found (FileNotFoundError)
    from nnstab_sym.codegen import cbuild

    src = tmp_path / "rel"
    src.mkdir()
    (src / "Makefile").write_text("all:\n\tmkdir -p $(BUILD) && touch $(BUILD)/made\n")
    monkeypatch.chdir(tmp_path)
    build = cbuild.make(Path("rel"), Path("rel") / "build")
    assert (tmp_path / "rel" / "build" / "made").is_file()
    assert not (tmp_path / "rel" / "rel").exists()
    assert build == tmp_path / "rel" / "build"


def test_simulate_docstrings_list_the_registered_controllers():
    # help(ns.simulate) named a controller perfect_velocity (a KeyError); the list now comes from MODES
    import re

    from numpydoc.docscrape import NumpyDocString

    from nnstab_sym.simulation import integrate

    assert ", ".join(f"``{m}``" for m in MODES) in integrate.simulate.__doc__
    # ns.simulate's docstring is read statically by the docs (mkdocstrings), so it names them by hand: all of them
    entry = next(p for p in NumpyDocString(ns.simulate.__doc__)["Parameters"] if p.name == "controller")
    assert set(re.findall(r"``(\w+)``", " ".join(entry.desc))) == {"MODES", *MODES}
    for doc in (ns.simulate.__doc__, integrate.simulate.__doc__):
        assert "perfect_velocity" not in doc


def _doc_texts() -> dict[str, str]:
    texts = {str(p.relative_to(ROOT)): p.read_text() for p in [*ROOT.glob("docs/**/*.md"), ROOT / "README.md"]}
    texts |= {str(p.relative_to(ROOT)): p.read_text() for p in (ROOT / "nnstab_sym").rglob("*.py")}
    return texts


def test_the_docs_call_with_params_as_it_is_defined():
    # the API's docstring said `scenario.with_params(m=15.0)`: a Scenario has no such method (AttributeError)
    assert not hasattr(ns.Design, "with_params")
    bad = {f: m.group(0) for f, t in _doc_texts().items() if (m := re.search(r"\b(scenario|sc)\.with_params\(", t))}
    assert not bad, bad


def _fake_run(sc, mode: str = "nn", n: int = 50):
    """A Trajectory of the shape a design's run has (zeros but for t, the pose and small outputs): enough to name,
    tabulate and draw, without simulating."""
    import numpy as np

    from nnstab_sym.simulation.integrate import Trajectory, actuator_names

    nv, nq, nh = len(sc.velocity), len(sc.pose), sc.n_hidden
    extra = ["x_r"] if sc.platform == "diffdrive" and sc.law != "path" else ["lambda_p"] if sc.law == "path" else []
    names = ["x_c", "y_c", "theta", *[f"q{i}" for i in range(3, nq)], *[f"nu{i}" for i in range(nv)], *extra,
             *[f"W_{i}_{j}" for i in range(nh + 1) for j in range(nv)]]
    t = np.linspace(0.0, sc.horizon, n)
    X = np.zeros((n, len(names)))
    X[:, 0] = np.cos(t)
    out = {"tau": np.ones((n, nv)), "e_p": np.full((n, 3), 0.1), "e_c": np.full((n, nv), 0.01),
           "nu_c": np.zeros((n, nv)), "V": np.ones((n, 1)), "Z_norm": np.ones((n, 1)), "g": np.zeros((n, 1))}
    return Trajectory(mode, t, X, out, tuple(names), actuator_names(sc))


def _design(name: str):
    from nnstab_sym.simulation import design

    return design.load(ROOT / "verify" / "designs" / f"{name}.toml")


@pytest.mark.parametrize("name", ["paper-smooth", "tricycle-tracking"])
def test_the_dataframe_and_trajectory_csv_share_their_column_names(name):
    # the DataFrame said x_c, tau[0], V_6_9 where trajectory.csv said x, tau_R
    import numpy as np

    from nnstab_sym.simulation import report

    tr = _fake_run(_design(name))
    df = tr.to_pandas()
    header = report._csv(tr).splitlines()[0].split(",")
    assert header == tr.csv_columns() and set(header) <= set(df.columns)
    rows = np.loadtxt(report._csv(tr).splitlines()[1:], delimiter=",")
    for i, col in enumerate(header):
        assert np.allclose(rows[:, i], df[col].to_numpy(), rtol=1e-9, atol=0), col
    assert {"x", "y", "theta", "e1", "t"} <= set(df.attrs["units"]) and df.attrs["units"]["x"] == "m"
    assert "x_c" not in df.columns and not any("[" in c for c in df.columns)


def test_signals_by_name_and_plot():
    # item 7: tr["x"], tr.signal("tau_R"), tr.plot() without pyplot
    tr = _fake_run(_design("paper-smooth"))
    assert (tr["x"] == tr.X[:, 0]).all() and (tr.signal("tau_R") == tr.out["tau"][:, 0]).all()
    with pytest.raises(KeyError, match="known: t, x, y"):
        tr.signal("x_c")
    ax = tr.plot("x", "tau_L")
    assert [ln.get_label() for ln in ax.get_lines()] == ["x (m)", "tau_L (N m)"]
    assert ax.figure.get_layout_engine() is not None


def test_a_tracking_run_has_no_point_stabilisation_metrics():
    from nnstab_sym.simulation import integrate

    sc = _design("tracking-figure-eight")
    m = integrate.metrics(sc, _fake_run(sc))
    assert not set(integrate.POINT_METRICS) & set(m), m
    assert "rms_position_error_after_transient" in m and "final_ep_norm" in m
    point = _design("paper-smooth")
    assert set(integrate.POINT_METRICS) <= set(integrate.metrics(point, _fake_run(point)))


def test_a_tracking_run_draws_no_eps_ball_and_the_tricycle_names_its_actuators():
    from nnstab_sym.simulation import report

    sc = _design("tracking-figure-eight")
    errors = report.figure_set(sc, {"nn": _fake_run(sc)})["errors"]
    assert "ε" not in [ln.get_label() for ln in errors.axes[0].get_lines()]
    tri = _design("tricycle-tracking")
    torques = report.figure_set(tri, {"nn": _fake_run(tri)})["torques"]
    assert [t.get_text() for t in torques.axes[0].get_legend().get_texts()] == ["τ_d", "τ_s"]
    from nnstab_sym.simulation.integrate import actuator_names

    assert actuator_names(_design("wheeled-tracking")) == ("tau_R", "tau_L")  # a platform file, named relatively
    paper = _design("paper-smooth")
    torques = report.figure_set(paper, {"nn": _fake_run(paper)})["torques"]
    assert [t.get_text() for t in torques.axes[0].get_legend().get_texts()] == ["τ_R", "τ_L"]


def test_scenario_run_figures_fit_their_labels():
    # DesignRun.figures() clipped its x label (no layout engine)
    import numpy as np

    sc = _design("paper-smooth")
    run = ns.DesignRun(sc, {m: _fake_run(sc, m) for m in sc.controllers}, {}, {}, {})
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for name, fig in run.figures().items():
        assert fig.get_layout_engine() is not None, name
        canvas = FigureCanvasAgg(fig)
        canvas.draw()  # runs the layout engine
        renderer, box = canvas.get_renderer(), fig.bbox
        for ax in fig.axes:
            lab = ax.xaxis.label.get_window_extent(renderer)
            if ax.get_xlabel():
                assert box.y0 <= lab.y0 and lab.y1 <= box.y1 and np.isfinite(lab.y0), (name, lab)


def test_the_report_summarises_a_waypoint_spline():
    # the report printed the spline's Piecewise: thousands of characters on one line
    from nnstab_sym.simulation import design, integrate, report

    sc = design.load(ROOT / "examples" / "waypoints-tracking.toml")
    table = {m: integrate.metrics(sc, _fake_run(sc, m)) for m in sc.controllers}
    text = report.markdown(sc, table, {})
    assert "Piecewise" not in text and "pieces (the spline, not printed)" in text
    assert max(len(line) for line in text.splitlines() if "Reference:" in line) < 1200


def test_the_codegen_notes_name_the_folder_written(tmp_path, monkeypatch):
    # REPORT.md said `make -C generated` whatever --out was
    from nnstab_sym.cli import main
    from nnstab_sym.codegen import c_files
    from nnstab_sym.codegen import generate as codegen

    assert "`make -C out/c`" in c_files.report({}, {}, folder="out/c")
    seen = {}

    def fake(sc, only=None, folder="generated"):
        seen["folder"] = folder
        return {}

    monkeypatch.setattr(codegen, "generate", fake)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.toml").write_text((ROOT / "verify" / "designs" / "tracking-figure-eight.toml").read_text())
    assert main(["-q", "codegen", "d.toml", "--out", "rel/c"]) == 0
    assert seen["folder"] == "rel/c"
    assert main(["-q", "codegen", "d.toml"]) == 0
    assert seen["folder"] == "d-c"


def test_the_eps_row_reads():
    from nnstab_sym.simulation.closed_loop import params_spec

    doc = next(p.doc for p in params_spec() if p.name == "eps")
    assert "switches g off never" not in doc and "g is off inside ‖e_p‖ < ε" in doc


def test_hooks_py_is_not_published():
    pytest.importorskip("mkdocs")
    from mkdocs.config import load_config
    from mkdocs.structure.files import get_files

    f = get_files(load_config(str(ROOT / "mkdocs.yml"))).get_file_from_path("hooks.py")
    assert f is None or not f.inclusion.is_included()


def test_every_module_a_docstring_names_exists():
    # claims.py pointed at nnstab_sym.reports, printed.py at nnstab_sym.audit_claims
    import importlib

    bad = []
    for p in sorted((ROOT / "nnstab_sym").rglob("*.py")):
        for name in re.findall(r"(?<![\w.])(nnstab_sym(?:\.\w+)+)", p.read_text()):
            parts = name.split(".")
            for k in range(len(parts), 0, -1):
                try:
                    obj = importlib.import_module(".".join(parts[:k]))
                except ImportError:
                    continue
                for a in parts[k:]:
                    obj = getattr(obj, a, None)
                if obj is None:
                    bad.append(f"{p.name}: {name}")
                break
    assert not bad, bad


def test_importing_the_package_leaves_the_matplotlib_backend_alone():
    # matplotlib.use("Agg") at import switched a notebook's backend
    import subprocess
    import sys

    code = ("import matplotlib; matplotlib.use('svg'); import nnstab_sym, nnstab_sym.verification.campaign, "
            "nnstab_sym.simulation.study_figures, nnstab_sym.verification.theorem1_report; "
            "print(matplotlib.get_backend())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert p.stdout.strip() == "svg"


def test_editing_a_platform_file_gives_the_new_dynamics(tmp_path):
    # a notebook that edits robot.toml and loads its design again must not get the loop cached for the old text:
    # the in-memory and disk caches of the platform loop are keyed by the file's content (mutant: by its path)
    from nnstab_sym.cache import key
    from nnstab_sym.simulation import design
    from nnstab_sym.simulation.closed_loop import tracking_parts

    robot = (ROOT / "examples" / "wheeled.toml").read_text()
    (tmp_path / "robot.toml").write_text(robot)
    text = (ROOT / "verify" / "designs" / "wheeled-tracking.toml").read_text()
    text = text.replace('file = "../../examples/wheeled.toml"', 'file = "robot.toml"')
    assert 'file = "robot.toml"' in text
    (tmp_path / "d.toml").write_text(text)

    sc = design.load(tmp_path / "d.toml")  # once (seconds): the caches read the file again at each use

    def keys():
        parts = tracking_parts(sc.platform_ref, sc.n_hidden, sc.curve)
        return key("integrate.compiled_platform", parts), key("closed_loop.build_tracking", parts)

    before = keys()
    assert keys() == before  # the same text: the same cached loop
    edited = robot.replace('kinetic_energy = "m*(xd**2', 'kinetic_energy = "2*m*(xd**2')  # twice the mass
    assert edited != robot
    (tmp_path / "robot.toml").write_text(edited)
    after = keys()
    assert after[0] != before[0] and after[1] != before[1], "the edited platform file would get the old loop"
    (tmp_path / "robot.toml").write_text(robot)
    assert keys() == before
