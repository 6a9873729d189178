"""Studies (`nnstab study`): the design, chunk- and scheduler-independence, replay of a worst run,
the committed studies' freshness, and one-line errors."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from nnstab_sym.cli import main
from nnstab_sym.codegen import batched
from nnstab_sym.codegen.batch_runs import runner
from nnstab_sym.codegen.batched import METRICS
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design, study, study_report
from nnstab_sym.simulation.integrate import metrics, simulate

SMALL = """
name = "small"
scenario = "{scenario}"
controllers = ["nn", "pd"]
seed = 3
samples = 2
chunk = {chunk}
[sim]
horizon = 0.6
log_every = 20
[vary]
x = {{ grid = [-0.5, 0.5, 3] }}
m = {{ uniform = [8.0, 12.0] }}
weights_seed = {{ values = [0, 7] }}
"""


def _small(tmp_path, chunk=64, **extra):
    path = tmp_path / f"small-{chunk}.toml"
    text = SMALL.format(scenario=(verify_dir() / "designs" / "paper-smooth.toml").as_posix(), chunk=chunk)
    for k, v in extra.items():
        text = text.replace("[sim]", f"{k} = {v}\n[sim]")
    path.write_text(text)
    return study.load(path)


def test_metric_names_are_those_of_simulate():
    assert tuple(n for n, _ in METRICS) == study.METRIC_NAMES
    sc = design.load(verify_dir() / "designs" / "paper-smooth.toml")
    import dataclasses

    tr = simulate(dataclasses.replace(sc, horizon=0.05), "nn")
    assert tuple(metrics(sc, tr)) == study.METRIC_NAMES


def test_design_is_the_product_of_grids_with_seeded_draws(tmp_path):
    st = _small(tmp_path)
    d = study.design(st)
    assert st.n_runs == len(d.run) == 2 * 3 * 2 * 2  # controllers x (x grid) x (seeds) x samples
    assert d.mode[:12] == ["nn"] * 12 and d.mode[12:] == ["pd"] * 12
    # run i draws from default_rng([seed, i]) only
    assert d.values["m"][5] == np.random.default_rng([3, 5]).uniform(8.0, 12.0)
    assert len(set(d.values["m"])) == len(d.run)
    X0, P = study.inputs(st, d)
    assert (X0[:, 0] == d.values["x"]).all()
    assert not np.array_equal(X0[0, 6:], X0[2, 6:]) or d.values["weights_seed"][0] == d.values["weights_seed"][2]


def test_results_do_not_depend_on_chunking_or_threads(tmp_path):
    r1 = study.run(_small(tmp_path, chunk=64), runner(), workers=1)
    r2 = study.run(_small(tmp_path, chunk=5), runner(), workers=2)
    assert study.csv_text(r1) == study.csv_text(r2)
    assert np.array_equal(r1.metrics, r2.metrics, equal_nan=True)


def test_c_runner_equals_the_vm_to_1e_12(tmp_path):
    st = _small(tmp_path, chunk=7)
    c = study.run(st, runner(), workers=2)
    vm = study.run(st, study.vm_runner, workers=1)
    # the kernel's exp, sin, cos are its own: the runs agree to rounding; the counts and the logged times exactly
    exact = [study.METRIC_NAMES.index(k) for k in ("time_enter_eps_ball", "time_stays_in_eps_ball", "g_switches",
                                                    "finite")]
    assert np.array_equal(c.metrics[:, exact], vm.metrics[:, exact], equal_nan=True)
    assert np.allclose(c.metrics, vm.metrics, rtol=1e-12, atol=0, equal_nan=True)


def test_dask_local_cluster_gives_the_same_bytes(tmp_path):
    distributed = pytest.importorskip("distributed", reason="Dask distributed not installed (pip install "
                                                            "'nnstab-sym[dask]'): the Dask path is not tested")
    st = _small(tmp_path, chunk=5)
    local = study.run(st, runner(), workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        remote = study.run(st, runner(), scheduler=cl.scheduler_address)
    assert remote.where.startswith("Dask")
    assert study.csv_text(remote) == study.csv_text(local)


def test_a_replayed_worst_run_reproduces_its_row(tmp_path):
    """`nnstab simulate worst/run-<i>.toml --backend batch` replays run i through the study's kernel: its
    metrics.json gives the row of results.csv, and the run is the kernel's bit for bit."""
    st = _small(tmp_path)
    r = study.run(st, runner(), workers=2)
    files = study_report.files(r, "out")
    rows = files["results.csv"].splitlines()
    header = rows[0].split(",")
    worst = study.worst_runs(r)
    assert worst and all(f"worst/run-{i}.toml" in files for i in worst)
    d = study.design(st)
    X0, P = study.inputs(st, d)
    for i in worst[:2]:
        path = tmp_path / f"run-{i}.toml"
        path.write_text(files[f"worst/run-{i}.toml"])
        assert "--backend batch" in files[f"worst/run-{i}.toml"]
        assert main(["-q", "simulate", str(path), "--backend", "batch", "--out", str(tmp_path / f"out-{i}")]) in (0, 1)
        m = json.loads((tmp_path / f"out-{i}" / "metrics.json").read_text())["controllers"][d.mode[i]]
        row = dict(zip(header, rows[1 + i].split(","), strict=True))
        for name in study.METRIC_NAMES:
            v = m[name]
            assert row[name] == study._g(math.nan if v is None else float(v)), (i, name)
        sc = design.load(path)
        assert row["controller"] == sc.controllers[0]
        tr = batched.trajectory(sc, sc.controllers[0])
        _, xf = batched.simulate_many(sc.law, X0[i:i + 1], P[i:i + 1], sc.dt, st.n_logs, sc.log_every,
                                      sc.param_values()["eps"], final_state=True)
        assert np.array_equal(tr.X[-1], xf[0])


def test_wilson_interval():
    lo, hi = study.wilson(5, 10)
    assert abs(lo - 0.2365931) < 1e-6 and abs(hi - 0.7634069) < 1e-6
    assert study.wilson(0, 10)[0] == 0.0 and abs(study.wilson(0, 10)[1] - 0.2775328) < 1e-6
    assert study.wilson(10, 10)[1] == 1.0


@pytest.mark.parametrize("path", sorted((verify_dir() / "studies").glob("*.toml")), ids=lambda p: p.stem)
def test_committed_study_is_fresh(path):
    st = study.load(path)
    r = study.run(st, runner())
    files = study_report.files(r, out_name=f"verify/studies/{path.stem}")
    folder = path.with_suffix("")
    present = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    assert present == set(files), f"{folder}: run `nnstab study {path}`"
    for name, data in files.items():
        want = (folder / name).read_bytes()
        assert want == (data.encode() if isinstance(data, str) else data), f"{folder}/{name} is stale"


def test_committed_studies_are_small_and_valid():
    paths = sorted((verify_dir() / "studies").glob("*.toml"))
    assert {p.stem for p in paths} >= {"basin-paper-smooth", "mismatch-paper-smooth"}
    steps = sum(study.load(p).n_runs * study.load(p).n_logs * study.load(p).scenario.log_every for p in paths)
    assert steps <= 4e6  # `nnstab reproduce` runs them: well under 30 s together


@pytest.mark.parametrize("edit, message", [
    ('bogus = 1', "unknown field bogus"),
    ('[vary]\nfoo = { grid = [0, 1, 2] }', "vary.foo: unknown quantity"),
    ('[vary]\nx = { grid = [0, 1] }', "vary.x.grid must be [start, stop, count]"),
    ('[vary]\nx = { uniform = [1, 0] }', "needs low < high"),
    ('[vary]\nm = { normal = [1, -1] }', "standard deviation"),
    ('[vary]\neps = { values = [0.1] }', "vary.eps: unknown quantity"),
    ('controllers = ["nope"]', "controllers must be a list"),
    ('[sim]\nbogus = 1', "sim: unknown field bogus"),
    ('[dask]\nscheduler = "nowhere"', "dask.scheduler must be an address"),
])
def test_bad_study_files_are_one_line(tmp_path, edit, message):
    base = f'name = "b"\nscenario = "{(verify_dir() / "designs" / "paper-smooth.toml").as_posix()}"\n'
    path = tmp_path / "bad.toml"
    path.write_text(base + edit + "\n")
    tomllib.loads(path.read_text())
    with pytest.raises(UsageError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        study.load(path)


def test_cli_bad_study_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('name = "b"\nscenario = "missing.toml"\n')
    assert main(["study", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nnstab: error:")


def test_negative_mass_draw_is_refused(tmp_path):
    st = _small(tmp_path)
    st.variables = [study.Variable("m", "normal", (1.0, 5.0))]
    st.samples = 50
    with pytest.raises(UsageError, match="m must be positive"):
        study.inputs(st, study.design(st))


def test_simulate_in_chunks_of_the_log_is_the_same_run(monkeypatch):
    """simulate's log in chunks (memory flat in the horizon) gives the numbers of one call, bit for bit."""
    import dataclasses

    from nnstab_sym.simulation import integrate

    sc = dataclasses.replace(design.load(verify_dir() / "designs" / "paper-smooth.toml"), horizon=0.5,
                             log_every=5)
    monkeypatch.setattr(integrate, "LOG_CHUNK", 10**9)
    whole = integrate.simulate(sc, "nn")
    monkeypatch.setattr(integrate, "LOG_CHUNK", 7)  # 100 rows: 14 chunks and a remainder of 2
    chunked = integrate.simulate(sc, "nn")
    assert np.array_equal(whole.X, chunked.X) and np.array_equal(whole.t, chunked.t)
    assert all(np.array_equal(whole.out[k], chunked.out[k]) for k in whole.out)


def test_cli_bad_scheduler_exits_2(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\nscenario = "{(verify_dir() / "designs" / "paper-smooth.toml").as_posix()}"\n'
                    "[sim]\nhorizon = 0.01\n")
    assert main(["study", str(path), "--scheduler", "nowhere"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tcp://host:8786" in err[0]


@pytest.mark.parametrize("name", ["path-figure-eight"])
@pytest.mark.parametrize("backend", ["c", "vm"])
def test_a_study_of_a_design_the_runners_do_not_cover_is_one_line(tmp_path, capsys, name, backend):
    """The study runners (the batched kernels and the VM runner) are for the paper's point-stabilization laws and
    tracking designs (tests/simulation/test_study_tracking.py): a path design is refused."""
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\nscenario = "{(verify_dir() / "designs" / f"{name}.toml").as_posix()}"\n'
                    "[sim]\nhorizon = 12.0\n")
    assert main(["study", str(path), "--backend", backend]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "point-stabilization laws" in err[0]
