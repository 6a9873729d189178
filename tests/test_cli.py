"""CLI behaviour: one clear line and exit 2 on bad input, earlier reports left untouched."""

import json
import subprocess
import sys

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
