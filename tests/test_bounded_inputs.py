"""Every input is bounded before work (issue 25, item 2): design, campaign, study, theorem design and platform
files must be regular files (a FIFO, a device such as /dev/zero, a folder: one line, exit 2, without blocking)
under the size limit of nnstab_sym.limits; no list in a file is longer than the limit; a study's runs × steps,
a claim's scalar variables and 10⁶ waypoints are refused before any work, in one line naming the file and key."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from nnstab_sym import cli, limits
from nnstab_sym.errors import UsageError
from nnstab_sym.inputs import read_toml

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "verify" / "designs" / "paper-smooth.toml"
WAYPOINTS = ROOT / "examples" / "waypoints-tracking.toml"

#: each command that reads a user's file, the argv with the file as FILE
COMMANDS = {
    "design": ["simulate", "FILE"],
    "campaign": ["verify", "FILE"],
    "study": ["study", "FILE"],
    "theorem design": ["theorem", "FILE"],
    "platform": ["derive", "--platform", "FILE"],
}


def _main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = cli.main(argv)
    return code, err.getvalue()


def _argv(kind: str, path: Path, out: Path) -> list[str]:
    return [str(path) if a == "FILE" else a for a in COMMANDS[kind]] + ["--out", str(out)]


def _one_line_exit_2(code: int, err: str, path: Path) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("nnstab: error:") and str(path) in err, err


@pytest.mark.parametrize("kind", sorted(COMMANDS))
def test_a_symlink_to_dev_zero_is_refused_at_once(tmp_path, kind):
    """The old code read /dev/zero to a MemoryError near 2.7 GB (not run against it here: it would take the
    machine's memory); now a character device is refused before it is opened."""
    link = tmp_path / "zero.toml"
    link.symlink_to("/dev/zero")
    t0 = time.perf_counter()
    code, err = _main(_argv(kind, link, tmp_path / "out"))
    _one_line_exit_2(code, err, link)
    assert "character device, not a regular file" in err and time.perf_counter() - t0 < 30


@pytest.mark.parametrize("kind", sorted(COMMANDS))
def test_a_folder_is_refused(tmp_path, kind):
    d = tmp_path / "dir.toml"
    d.mkdir()
    code, err = _main(_argv(kind, d, tmp_path / "out"))
    _one_line_exit_2(code, err, d)
    assert "is a folder, not a file" in err


@pytest.mark.parametrize("kind", ["design", "campaign", "platform"])
def test_a_fifo_is_refused_without_blocking(tmp_path, kind):
    """The old code opened the FIFO for reading and waited for a writer for ever (here: killed after 60 s)."""
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", *_argv(kind, fifo, tmp_path / "out")],
                       capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(ROOT)})
    _one_line_exit_2(p.returncode, p.stderr, fifo)
    assert "FIFO" in p.stderr


def test_read_toml_refuses_a_fifo_and_a_device_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(UsageError, match="is a FIFO"):
        read_toml(fifo, "design")
    with pytest.raises(UsageError, match="is a character device"):
        read_toml("/dev/null", "design")


@pytest.mark.parametrize("kind", sorted(COMMANDS))
def test_a_file_over_the_size_limit_is_refused(tmp_path, kind):
    """The old code read any size (a 50 MB design: 56 s, 403 MB); a comment is enough to make one big."""
    big = tmp_path / "big.toml"
    big.write_bytes(b"# padding\n" * (limits.Limits.max_input_bytes // 10 + 1))
    code, err = _main(_argv(kind, big, tmp_path / "out"))
    _one_line_exit_2(code, err, big)
    assert f"{limits.Limits.max_input_bytes} bytes" in err  # the platform file's own check says "larger than"


def test_the_size_limit_is_lifted_to_the_long_one_by_allow_long(tmp_path):
    path = tmp_path / "d.toml"
    path.write_bytes(DESIGN.read_bytes() + b"\n" + b"#" * limits.Limits.max_input_bytes + b"\n")
    with pytest.raises(UsageError, match="over the limit"):
        read_toml(path, "design")
    with limits.override(allow_long=True):
        assert read_toml(path, "design")["name"]
        assert limits.current().input_bytes() == limits.Limits.max_input_bytes_long


def _waypoints(n: int) -> str:
    pts = ", ".join(f"[{i}.0, {i % 7}.5]" for i in range(n))
    return re.sub(r"points = \[\[.*\]\]", lambda _m: f"points = [{pts}]", WAYPOINTS.read_text())


def test_a_million_waypoints_are_refused_before_any_work(tmp_path):
    """The old code took about 70 s (25 s here) and then said "points must be a number"."""
    path = tmp_path / "wp.toml"
    path.write_text(_waypoints(10**6))
    t0 = time.perf_counter()
    code, err = _main(["simulate", str(path), "--out", str(tmp_path / "out")])
    _one_line_exit_2(code, err, path)
    assert "over the limit" in err and time.perf_counter() - t0 < 5, err


def test_a_long_list_is_refused_naming_its_key(tmp_path):
    """Under the size limit but 20 000 waypoints: the old code said "task.reference.points must be a number"."""
    path = tmp_path / "wp.toml"
    path.write_text(_waypoints(20_000))
    code, err = _main(["simulate", str(path), "--out", str(tmp_path / "out"), "--allow-long"])
    _one_line_exit_2(code, err, path)
    assert "task.reference.points holds 20000 entries, over the limit of 10000" in err, err


def test_a_study_of_hours_is_refused_before_work_unless_allow_long(tmp_path):
    """10⁶ runs × 30 000 steps: the old code started it (no bound on runs × steps, no --allow-long)."""
    from nnstab_sym.simulation import study

    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\ndesign = "{DESIGN}"\nsamples = 1000000\n')
    with pytest.raises(UsageError, match=r"s\.toml: .*1000000 runs × 30000 steps = 3e\+10 robot-steps, over the "
                                         r"limit of 1e\+09 .*--allow-long"):
        study.load(path)
    with limits.override(allow_long=True):
        assert study.load(path).n_runs == 10**6
    args = cli.build_parser().parse_args(["study", str(path), "--allow-long"])
    assert args.allow_long


def test_a_claim_with_too_many_scalar_variables_is_refused():
    """1 001 scalar variables: the old code applied the 1 000 limit to matrix entries only (3 000 scalars ran)."""
    from nnstab_sym.verification import campaign

    data = {"name": "c", "samples": 1000, "mutants": False, "gains": {"k1": 2.0, "k2": 5.0, "k3": 4.0},
            "claim": [{"id": "m.x", "margin": "x0 + 2", "expected": "holds",
                       "variables": {f"x{i}": [-1, 1] for i in range(1001)}}]}
    with pytest.raises(UsageError, match=r"f\.toml.*more than 1000 variables"):
        campaign.stated_claims(campaign.parse(data, "f.toml"))
    data["claim"][0]["variables"] = {f"x{i}": [-1, 1] for i in range(1000)}
    assert len(campaign.stated_claims(campaign.parse(data, "f.toml"))[0].variables) == 1000
