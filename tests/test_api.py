"""The public API: what `import nnstab_sym as ns` offers, and that it is the same pipeline as the CLI."""

from __future__ import annotations

import pydoc
import subprocess
import sys

import numpy as np
import pytest

import nnstab_sym as ns
from nnstab_sym import api
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir


def test_the_package_lists_the_api_and_each_name_resolves():
    assert sorted(ns._API) == sorted(api.__all__)
    for name in ns.__all__:
        assert getattr(ns, name) is not None
    text = pydoc.render_doc(ns, renderer=pydoc.plaintext)
    for name in ("check_platform", "simulate", "verify_claim", "generate_c", "Trajectory", "Inequality"):
        assert name in text


def test_design_is_the_name_and_scenario_a_deprecated_alias():
    import warnings

    from nnstab_sym.paths import verify_dir
    from nnstab_sym.simulation import scenario

    code = ("import warnings; warnings.filterwarnings('error', '.*Scenario is deprecated'); import nnstab_sym.api, "
            "nnstab_sym.cli, nnstab_sym.verification.campaign, nnstab_sym.codegen.generate")  # the stages say Design
    subprocess.run([sys.executable, "-c", code], check=True)
    for old in (lambda: ns.Scenario, lambda: api.Scenario, lambda: scenario.Scenario):
        with pytest.warns(DeprecationWarning, match="Scenario is deprecated: use .*Design"):
            assert old() is ns.Design is scenario.Design
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "Scenario" not in ns.__all__ and "Design" in ns.__all__
    with pytest.raises(AttributeError):
        scenario.NoSuchName  # noqa: B018
    path = verify_dir() / "designs" / "paper-smooth.toml"
    with pytest.warns(DeprecationWarning, match="use load_design"):
        old = ns.load_scenario(path)
    assert old == ns.load_design(path)


def test_every_public_name_has_a_docstring():
    for name in api.__all__:
        obj = getattr(api, name)
        assert (obj.__doc__ or "").strip(), name


def test_import_is_lazy():
    code = "import sys, nnstab_sym; print('casadi' in sys.modules, 'sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_version_matches_the_cli():
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "--version"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == f"nnstab {ns.__version__}"


def test_a_platform_name_that_is_not_built_in_is_a_usage_error():
    with pytest.raises((UsageError, ValueError)):
        ns.platform("hovercraft")
    with pytest.raises(UsageError):
        ns.platform(42)


def test_simulate_gives_the_trajectory_the_cli_reports(tmp_path):
    sc = ns.parse_design({"name": "api", "task": {"kind": "point"}, "law": {"kind": "smooth"},
                          "controllers": ["nn", "pd"], "initial": {"pose": [0, 1, 0]},
                          "sim": {"horizon": 1.0, "reference_check": False}})
    tr = ns.simulate(sc, "nn")
    assert tr.X.shape == (101, 98) and tr.state_names[:3] == ("x_c", "y_c", "theta")
    cols = tr.columns()
    assert np.array_equal(cols["theta"], tr.X[:, 2]) and cols["tau_L"].shape == (101,)
    run = ns.run_design(sc)
    assert np.array_equal(run.trajectories["nn"].X, tr.X)
    assert set(run.metrics) == {"nn", "pd"}
    figs = run.figures()
    assert {type(f).__name__ for f in figs.values()} == {"Figure"}
    written = run.write(tmp_path / "out")
    assert {p.name for p in written} == set(run.files)


def test_with_params_changes_the_plant_and_is_validated():
    sc = ns.parse_design({"name": "api", "task": {"kind": "point"}, "law": {"kind": "smooth"},
                          "initial": {"pose": [0, 1, 0]}, "sim": {"horizon": 0.5, "reference_check": False}})
    heavy = ns.with_params(sc, m=20.0)
    assert heavy.param_values()["m"] == 20.0 and sc.param_values()["m"] == 10.0
    a, b = ns.simulate(sc), ns.simulate(heavy)
    assert np.abs(a.X[-1, :5] - b.X[-1, :5]).max() > 1e-6  # the true mass matters
    with pytest.raises(UsageError, match="^<design>: plant.m must be positive"):
        ns.with_params(sc, m=-1.0)
    with pytest.raises(UsageError, match="^<design>: unknown field plant.mass for platform diffdrive"):
        ns.with_params(sc, mass=1.0)
    assert ns.with_params(sc, m_n=12.0).param_values()["m_n"] == 12.0  # the nominal model's, by its loop name


def test_the_old_names_still_work_and_warn():
    data = ns.design_dict(ns.load_design(verify_dir() / "designs" / "paper-smooth.toml"))
    with pytest.warns(DeprecationWarning, match="parse_design"):
        a = ns.parse_scenario(data)
    with pytest.warns(DeprecationWarning, match="design_dict"):
        assert ns.scenario_dict(a) == ns.design_dict(a) == data
    with pytest.warns(DeprecationWarning, match="DesignRun"):
        assert ns.ScenarioRun is ns.DesignRun
    with pytest.warns(DeprecationWarning, match="use .design"):
        assert ns.DesignRun(a, {}, {}, {}, {}).scenario is a


def test_check_platform_takes_a_name_or_a_platform():
    d = ns.check_platform("omni")
    assert d.structural_ok and d.results
    p = ns.platform("omni")
    assert [r.verdict for r in ns.check_platform(p).results] == [r.verdict for r in d.results]


def test_to_pandas_has_one_column_per_series():
    pd = pytest.importorskip("pandas")
    sc = ns.parse_design({"name": "api", "task": {"kind": "point"}, "law": {"kind": "smooth"},
                          "initial": {"pose": [0, 1, 0]}, "sim": {"horizon": 0.2, "reference_check": False}})
    tr = ns.simulate(sc)
    df = tr.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == len(tr.t)
    assert list(df.columns) == list(tr.columns()) and np.array_equal(df["y"].to_numpy(), tr.X[:, 1])


def test_generate_c_names_the_folder_it_is_written_to_in_its_report():
    """REPORT.md's build line names the folder given (`make -C out/c`), not generated/ whatever the caller writes to;
    the default stays generated/ (the committed folder)."""
    files = ns.generate_c(folder="out/c")
    assert "`make -C out/c`" in files["REPORT.md"] and "make -C generated" not in files["REPORT.md"]
    assert "`make -C generated`" in ns.generate_c()["REPORT.md"]
