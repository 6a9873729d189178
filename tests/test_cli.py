"""CLI behaviour: one clear line and exit 2 on bad input, earlier reports left untouched."""

import json
import subprocess
import sys
import time

import pytest

from nnstab_sym.cli import main


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "nnstab_sym.cli", *args], capture_output=True, text=True,
                          cwd=cwd)


def test_derive_writes_report_and_json(tmp_path):
    assert main(["derive", "--platform", "omni", "--out", str(tmp_path)]) == 0
    claims = json.loads((tmp_path / "omni" / "derivation.json").read_text())
    assert isinstance(claims, list) and len(claims) == 10
    for c in claims:
        assert {"id", "equations", "statement", "method", "verdict", "residual"} <= set(c)
        assert c["verdict"] in {"holds", "printed-differs", "fails", "undecided"}
    assert "$$" in (tmp_path / "omni" / "report.md").read_text()


def test_unknown_platform_is_one_line_exit_2(tmp_path):
    p = _run("derive", "--platform", "hovercraft", "--out", str(tmp_path))
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "unknown platform 'hovercraft'" in p.stderr
    assert "Traceback" not in p.stderr and not any(tmp_path.iterdir())


def test_unwritable_output_keeps_old_report(tmp_path):
    # a regular file where the output folder should be: not writable, even for root
    out = tmp_path / "out"
    out.mkdir()
    blocker = out / "omni"
    blocker.write_text("old report")
    p = _run("derive", "--platform", "omni", "--out", str(out))
    assert p.returncode == 2 and "cannot write" in p.stderr and "Traceback" not in p.stderr
    assert blocker.read_text() == "old report"


def test_failed_write_leaves_previous_file(tmp_path, monkeypatch):
    from nnstab_sym import output as reports

    target = tmp_path / "r.md"
    target.write_text("previous")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(reports.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        reports.write_atomic(target, "new")
    assert target.read_text() == "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["r.md"]


def test_missing_subcommand_is_usage_error():
    p = _run()
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_package_runs_as_a_module():
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "--help"], capture_output=True, text=True)
    assert p.returncode == 0 and "reproduce" in p.stdout


def test_bench_with_a_failing_compiler_is_one_line_exit_2(tmp_path):
    import os

    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "bench", "--out", str(tmp_path / "b")],
                       capture_output=True, text=True, env={**os.environ, "CC": "false"})
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0, p.stderr
    assert "building the C benchmark failed" in p.stderr and not (tmp_path / "b").exists()


# ---------------------------------------------------------------- bad input found by trying (#15)
GOOD_SCENARIO = 'name = "b"\n[task]\nkind = "point"\n[law]\nkind = "smooth"\n[initial]\npose = [0, 1, 0]\n'


@pytest.mark.parametrize("text,needle", [
    (GOOD_SCENARIO + "[sim]\nhorizon = 1e9\n", "sim.horizon must be at most"),
    (GOOD_SCENARIO + "[sim]\nhorizon = 1e5\ndt = 1e-3\n", "RK4 steps is over the limit"),
    (GOOD_SCENARIO + "[sim]\ndt = 1e-9\nhorizon = 0.01\nlog_every = 1\n", "of memory"),
    (GOOD_SCENARIO + "[sim]\nlog_every = 100000000\n", "more than the run's 30000 steps"),
    (GOOD_SCENARIO + "[controller]\nn_hidden = 10000\n", "controller.n_hidden = 10000 is over the limit"),
    (GOOD_SCENARIO + "[sim]\nreference_check = \"no\"\n", "must be true or false"),
    (GOOD_SCENARIO.replace("[0, 1, 0]", "[1e300, 0, 0]"), "initial.pose[0] must be at most"),
    (GOOD_SCENARIO + "[controller]\nV_scale = 1e300\n", "controller.V_scale must be at most"),
    (GOOD_SCENARIO + "[controller]\nweights_seed = -1\n", "controller.weights_seed must be non-negative"),
    (GOOD_SCENARIO.replace('name = "b"', 'name = "b"\ncontrollers = {nn = 1}'), "controllers must be a list"),
    (GOOD_SCENARIO + "[sim]\ndt = 10.0\nhorizon = 30.0\nlog_every = 1\n", "makes RK4 unstable"),
    (GOOD_SCENARIO.replace("[0, 1, 0]", "[1000.0, -1000.0, 1000.0]\nvelocity = [100.0, -100.0]"),
     "is not finite at the start"),
])
def test_simulate_refuses_in_one_line_before_work(tmp_path, capsys, text, needle):
    f = tmp_path / "s.toml"
    f.write_text(text)
    t0 = time.perf_counter()
    assert main(["simulate", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("nnstab: error: ") and err.count("\n") == 1 and needle in err, err
    assert time.perf_counter() - t0 < 20 and not (tmp_path / "out").exists()


def test_max_memory_flag_overrides_the_limit(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(GOOD_SCENARIO)
    assert main(["simulate", str(f), "--max-memory", "0.01", "--out", str(tmp_path / "o")]) == 2
    assert "over the limit of 0.01 GiB" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(f), "--max-memory", "-1"])
    assert exc.value.code == 2


def test_out_folder_that_is_a_file_is_refused_before_work(tmp_path, capsys):
    blocker = tmp_path / "out"
    blocker.write_text("mine")
    f = tmp_path / "s.toml"
    f.write_text(GOOD_SCENARIO)
    t0 = time.perf_counter()
    assert main(["simulate", str(f), "--out", str(blocker)]) == 2
    assert time.perf_counter() - t0 < 5 and "it is a file, not a folder" in capsys.readouterr().err
    assert blocker.read_text() == "mine"


@pytest.mark.parametrize("args,needle", [
    (["verify", "--seed", "-1"], "--seed must be an integer in [0, 2**32)"),
    (["verify", "--samples", "1000000000000"], "samples = 1000000000000 is over the limit"),
])
def test_verify_flags_are_checked(tmp_path, capsys, args, needle):
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


@pytest.mark.parametrize("text,needle", [
    ('name = "x"\nmutants = "no"\n', "mutants must be true or false"),
    ('name = "x"\nseed = -1\n', "seed must be non-negative"),
    ('name = "x"\ngain_map = {n = 0}\n', "gain_map.n must be at least 2"),
    ('name = "x"\ngain_map = {colour = 1}\n', "unknown field gain_map.colour"),
    ('name = "x"\ndomains = [1]\n', "domains must be a table"),
    ('name = "x"\ntrajectories = "a"\n', "trajectories must be a table"),
    ('name = "x"\nclaims = "ly.67"\n', "claims must be a list"),
])
def test_bad_campaigns_are_one_line(tmp_path, capsys, text, needle):
    f = tmp_path / "c.toml"
    f.write_text(text)
    assert main(["verify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


def test_unreadable_files_are_one_line(tmp_path):
    latin = tmp_path / "latin.toml"
    latin.write_bytes(GOOD_SCENARIO.replace('"b"', '"caf\xe9"').encode("latin-1"))
    for args, needle in ((["simulate", str(latin)], "not UTF-8"), (["verify", str(tmp_path)], "is a folder")):
        p = _run(*args)
        assert p.returncode == 2 and needle in p.stderr and p.stderr.count("\n") == 1, p.stderr
