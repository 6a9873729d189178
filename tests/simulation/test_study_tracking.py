"""Studies of tracking designs through their batched kernel (codegen/batched_design.py): a lane is the VM's
RK4 step to 1e-12, the kernel's metrics are tracking_metrics of `simulate` on the same logged rows, a worst
run replays exactly through `nnstab simulate --backend batch`, and a study of a tracking design runs in
process, with its report, CSV and figures.  Short horizons (3 s, transient 1 s): the kernel does not depend
on the horizon, transient or band, so the committed designs' kernels are built once (generated/build/)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from nnstab_sym.cli import main
from nnstab_sym.codegen import batch_runs, batched, batched_design
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design, scenario, study, study_report
from nnstab_sym.simulation.integrate import compiled_for, initial_state, metrics, param_vector, simulate

B = 2 * batched.LANES + 3  # two vectorised blocks and a scalar tail of three
DESIGNS = ["tracking-figure-eight", pytest.param("omni-tracking", marks=pytest.mark.slow)]


def _short(name: str, horizon: float = 3.0, transient: float = 1.0, band: float = 0.3) -> scenario.Design:
    sc = design.load(verify_dir() / "designs" / f"{name}.toml")
    return dataclasses.replace(sc, horizon=horizon, reference=dict(sc.reference, transient=transient, band=band))


@pytest.fixture(scope="module")
def libs():
    return {}


def _lib(libs, sc):
    key = sc.platform
    if key not in libs:
        libs[key] = batched_design.library(sc)
    return libs[key]


def test_metric_names_are_those_of_simulate():
    sc = _short("tracking-figure-eight", horizon=0.5, transient=0.1)
    assert tuple(n for n, _ in batched_design.METRICS) == study.TRACKING_METRIC_NAMES
    assert set(study.TRACKING_METRIC_NAMES) <= set(metrics(sc, simulate(sc, "nn")))


def test_the_kernel_source_depends_on_the_loop_only():
    """Not on the design's name, horizon, transient or band: a study's replay files share its build."""
    sc = _short("tracking-figure-eight")
    src = batched_design.source(sc)
    batched_design._SOURCES.clear()
    other = dataclasses.replace(sc, name="run-7", horizon=2.0, reference=dict(sc.reference, transient=0.5, band=0.1))
    assert batched_design.source(other) == src


@pytest.mark.parametrize("name", DESIGNS)
def test_every_lane_equals_the_vm_step_to_1e_12(name, libs):
    """Varied states (pose, velocity, weights) and masses: each lane of one step against CasADi's VM step."""
    sc = _short(name)
    lib = _lib(libs, sc)
    rng = np.random.default_rng(4)
    x0 = initial_state(sc)
    x = x0 + 0.3 * rng.standard_normal((B, len(x0)))
    x[:, 2] = rng.uniform(-3, 3, B)
    p = np.tile(param_vector(sc, "nn"), (B, 1))
    p[:, [q.name for q in sc.spec()].index("m")] *= rng.uniform(0.5, 1.5, B)
    got = batched_design.batch_step(sc, x, 1.37, sc.dt, p, lib=lib)
    step = compiled_for(sc).step
    ref = np.array([np.array(step(x[i], 1.37, sc.dt, p[i])).ravel() for i in range(B)])
    err = (np.abs(got - ref).max(axis=1) / np.maximum(1.0, np.abs(ref).max(axis=1)))
    assert err.max() <= 1e-12, (int(err.argmax()), float(err.max()))


@pytest.mark.parametrize("name", DESIGNS)
def test_a_lane_over_a_run_equals_simulate_and_its_metrics_tracking_metrics(name, libs):
    """3 s (3000 RK4 steps): the final state to 1e-12 relative, the metrics to 1e-9 of metrics(sc, simulate)."""
    sc = _short(name)
    lib = _lib(libs, sc)
    tr = simulate(sc, "nn")
    ref = metrics(sc, tr)
    assert ref["rms_position_error_after_transient"] is not None and ref["time_within_band"] is not None
    x0, p = initial_state(sc), param_vector(sc, "nn")
    m, xf = batched_design.simulate_many(sc, np.tile(x0, (B, 1)), np.tile(p, (B, 1)), len(tr.t) - 1, lib=lib,
                                         final_state=True)
    assert np.array_equal(xf[-1], xf[0])  # a tail lane and a block's lane: the same bits
    assert np.abs(xf[0] - tr.X[-1]).max() <= 1e-12 * max(1.0, np.abs(tr.X[-1]).max())
    for i, (n, _) in enumerate(batched_design.METRICS):
        want = np.nan if ref[n] is None else float(ref[n])
        assert np.allclose(m[:, i], want, rtol=1e-9, atol=1e-12, equal_nan=True), (n, m[0, i], want)


def test_time_within_band_and_the_transient_are_those_of_tracking_metrics(libs):
    """Bands the run leaves and re-enters, transients on and between logged rows (t >= transient counts the row):
    tracking_metrics on the kernel's own logged run (batched.trajectory) gives the kernel's metrics to the bit (the
    RMS to rounding: NumPy sums pairwise), NaN where it gives None."""
    sc0 = _short("tracking-figure-eight")
    lib = _lib(libs, sc0)
    tr = batched_design.trajectory(sc0, "nn", lib=lib)
    pos = np.hypot(tr.out["e_p"][:, 0], tr.out["e_p"][:, 1])
    names = list(study.TRACKING_METRIC_NAMES)
    bands = [float(np.quantile(pos, q)) for q in (0.2, 0.5, 0.9)] + [float(pos[-1]) * 0.999, 10.0]
    for band, transient in zip(bands, [1.0, 1.37, 2.0, 0.5, 0.0], strict=True):
        sc = dataclasses.replace(sc0, reference=dict(sc0.reference, transient=transient, band=band))
        ref = metrics(sc, tr)
        m = batched_design.simulate_many(sc, initial_state(sc)[None], param_vector(sc, "nn")[None], len(tr.t) - 1,
                                         lib=lib)[0]
        for n in ("time_within_band", "max_position_error_after_transient", "max_abs_e3_after_transient"):
            want = np.nan if ref[n] is None else ref[n]
            assert m[names.index(n)] == want or (math.isnan(m[names.index(n)]) and math.isnan(want)), (band, n)
        assert math.isclose(m[names.index("rms_position_error_after_transient")],
                            ref["rms_position_error_after_transient"], rel_tol=1e-14)


@pytest.mark.parametrize("name", DESIGNS)
def test_a_run_replayed_through_the_kernel_is_its_run_bit_for_bit(name, libs):
    sc = _short(name)
    lib = _lib(libs, sc)
    tr = batch_runs.trajectory(sc, "nn")
    x0, p = initial_state(sc), param_vector(sc, "nn")
    m, xf = batched_design.simulate_many(sc, np.tile(x0, (B, 1)), np.tile(p, (B, 1)), len(tr.t) - 1, lib=lib,
                                         final_state=True)
    assert np.array_equal(tr.X[-1], xf[0]) and np.array_equal(tr.X[-1], xf[-1])
    assert np.array_equal(tr.X[0], x0) and np.array_equal(tr.t, simulate(sc, "nn").t)
    ref = metrics(sc, tr)
    for i, n in enumerate(study.TRACKING_METRIC_NAMES):
        want = np.nan if ref[n] is None else float(ref[n])
        if n == "rms_position_error_after_transient":  # NumPy sums pairwise, the kernel in order
            assert math.isclose(m[0, i], want, rel_tol=1e-15), n
        else:
            assert m[0, i] == want or (np.isnan(m[0, i]) and np.isnan(want)), (n, m[0, i], want)


# ------------------------------------------------------------------------------ studies
STUDY = """
name = "small-tracking"
design = "{design}"
controllers = ["nn", "pd"]
seed = 5
chunk = 5
worst = 3
[vary]
x_c = {{ grid = [-0.4, 0.4, 2] }}
y_c = {{ values = [-0.3, 0.2] }}
m = {{ uniform = [8.0, 16.0] }}
"""


def _study(tmp_path, name="tracking-figure-eight", horizon=3.0, vary_extra=""):
    sc = _short(name, horizon=horizon)
    dpath = tmp_path / f"{name}-short.toml"
    dpath.write_text(design.dumps(design.to_dict(dataclasses.replace(sc, source=""))))
    path = tmp_path / "small-tracking.toml"
    path.write_text(STUDY.format(design=dpath.as_posix()) + vary_extra)
    return study.load(path)


def test_a_tracking_study_runs_in_process_and_reports(tmp_path):
    st = _study(tmp_path)
    assert st.tracking and st.n_runs == 2 * 2 * 2
    r = study.run(st, batch_runs.runner(), workers=2)
    assert r.metrics.shape == (8, len(study.TRACKING_METRIC_NAMES))
    assert np.all(r.column("finite") == 1)
    files = study_report.files(r, "out")
    assert {"report.md", "results.csv", "histograms.png", "basin.png", "success_rates.png"} <= set(files)
    rep = files["report.md"]
    assert "below the band (0.3 m)" in rep and "rms_position_error_after_transient" in rep
    header = files["results.csv"].splitlines()[0].split(",")
    assert header == ["run", "controller", "x_c", "y_c", "m", *study.TRACKING_METRIC_NAMES, "success"]
    ok = r.success
    rms = r.column("rms_position_error_after_transient")
    assert np.array_equal(ok, rms < 0.3)
    # the chunking (5 runs a chunk: a scalar tail) and the threads do not change a bit
    assert np.array_equal(study.run(st, batch_runs.runner(), workers=1).metrics, r.metrics, equal_nan=True)
    # the VM, run by run, gives the same metrics to ~1e-12
    vm = study.run(st, study.vm_runner, workers=1).metrics
    assert np.allclose(vm, r.metrics, rtol=1e-9, atol=1e-12, equal_nan=True)


def test_a_replayed_worst_run_of_a_tracking_study_reproduces_its_row(tmp_path):
    st = _study(tmp_path)
    r = study.run(st, batch_runs.runner())
    files = study_report.files(r, "out")
    rows = files["results.csv"].splitlines()
    header = rows[0].split(",")
    worst = study.worst_runs(r)
    assert len(worst) == 3
    d = study.design(st)
    X0, P = study.inputs(st, d)
    for i in worst[:2]:
        path = tmp_path / f"run-{i}.toml"
        path.write_text(files[f"worst/run-{i}.toml"])
        assert main(["-q", "simulate", str(path), "--backend", "batch", "--out", str(tmp_path / f"out-{i}")]) in (0, 1)
        m = json.loads((tmp_path / f"out-{i}" / "metrics.json").read_text())["controllers"][d.mode[i]]
        row = dict(zip(header, rows[1 + i].split(","), strict=True))
        for n in study.TRACKING_METRIC_NAMES:
            v = m[n]
            assert row[n] == study._g(math.nan if v is None else float(v)), (i, n)
        sc = design.load(path)
        assert sc.pose[:2] == (d.values["x_c"][i], d.values["y_c"][i]) and sc.params["m"] == d.values["m"][i]
        tr = batch_runs.trajectory(sc, sc.controllers[0])
        _, xf = batched_design.simulate_many(sc, X0[i:i + 1], P[i:i + 1], st.n_logs, final_state=True)
        assert np.array_equal(tr.X[-1], xf[0])


@pytest.mark.slow
def test_an_omni_tracking_study_varies_its_own_velocities(tmp_path):
    st = _study(tmp_path, "omni-tracking", vary_extra='v_y = { values = [0.0, 0.1] }\n')
    r = study.run(st, batch_runs.runner())
    assert r.metrics.shape == (16, len(study.TRACKING_METRIC_NAMES))
    d = study.design(st)
    X0, _ = study.inputs(st, d)
    assert np.array_equal(X0[:, 4], d.values["v_y"]) and np.array_equal(X0[:, 0], d.values["x_c"])
    assert "on omni" in study_report.files(r, "out")["report.md"]


@pytest.mark.parametrize("name, var, message", [
    ("tracking-figure-eight", "v_x", "vary.v_x: unknown quantity for diffdrive (known: x_c, y_c, theta, v_L, "
                                     "omega, weights_seed"),
    ("tracking-figure-eight", "x_r", "vary.x_r: unknown quantity for diffdrive"),  # the inert slot: a no-op
    ("tracking-figure-eight", "x", "vary.x: unknown quantity for diffdrive"),
    ("tracking-figure-eight", "c_nn", "vary.c_nn: unknown quantity"),
    ("omni-tracking", "v_L", "vary.v_L: unknown quantity for omni (known: x_c, y_c, theta, v_x, v_y, omega, "
                             "weights_seed"),
    ("omni-tracking", "x_r", "vary.x_r: unknown quantity for omni"),
])
def test_a_variable_the_platform_does_not_have_is_one_line(tmp_path, name, var, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "b"\ndesign = "{(verify_dir() / "designs" / f"{name}.toml").as_posix()}"\n'
                    f"[vary]\n{var} = {{ values = [0.1] }}\n")
    with pytest.raises(UsageError) as exc:
        study.load(path)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_a_path_design_is_still_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\ndesign = "{(verify_dir() / "designs" / "path-figure-eight.toml").as_posix()}"\n')
    assert main(["study", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "or a tracking design" in err[0] and "law 'path'" in err[0]
