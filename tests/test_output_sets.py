"""Output sets are written as a unit (nnstab_sym.output.write_set): a kill, an interrupt or a write
error at any moment leaves the old set or the new one, never a mix; temporaries of a killed run are
removed by the next run; a user's unrelated files are never deleted."""

from __future__ import annotations

import errno
import json
import os
import random
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from nnstab_sym import output
from nnstab_sym.errors import OutputError

N_FILES, SIZE = 120, 40_000  # a set large enough that the write window is tens of milliseconds

CHILD = textwrap.dedent("""
    import json, os, sys, time
    from pathlib import Path
    from nnstab_sym import output
    folder, tag, n, size = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    if os.environ.get("NO_EXCHANGE"):
        output._exchange = lambda a, b: False  # the two-rename path of file systems without RENAME_EXCHANGE
    if os.environ.get("PER_FILE"):  # mutant: each file replaced atomically, but not the set
        output.write_set = lambda folder, files: output.write_all({folder / k: v for k, v in files.items()})
    files = {f"f{i:03d}.txt": (tag * size)[:size] for i in range(n)}
    files["sub/inner.txt"] = tag
    print("ready", flush=True)
    t0 = time.perf_counter()
    try:
        output.write_set(folder, files)
    except KeyboardInterrupt:
        print(output.interrupted_message(), file=sys.stderr, flush=True)
        sys.exit(130)
    print(json.dumps({"seconds": time.perf_counter() - t0}), flush=True)
""")


def _files(tag: str) -> dict[str, str]:
    files = {f"f{i:03d}.txt": (tag * SIZE)[:SIZE] for i in range(N_FILES)}
    files["sub/inner.txt"] = tag
    return files


def _state(folder: Path) -> str:
    """'old' or 'new' when the folder holds exactly one complete set, else a description of the mix."""
    if not folder.is_dir():
        return "missing"
    names = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    if names != sorted(_files("x")):
        return f"wrong files: {len(names)}"
    tags = {(folder / n).read_text()[:3] for n in names}
    return tags.pop() if len(tags) == 1 else f"mix of {sorted(tags)}"


def _temporaries(parent: Path, folder: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{folder.name}.") or "nnstab" in p.name)


def _child(folder: Path, tag: str, env: dict | None = None) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(folder), tag, str(N_FILES), str(SIZE)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **(env or {})})
    assert p.stdout.readline().strip() == "ready"
    return p


def _window(tmp_path: Path, env: dict | None = None) -> float:
    """Seconds a child takes to write the set (measured, so the kills fall inside the window)."""
    folder = tmp_path / "calibrate"
    output.write_set(folder, _files("old"))
    p = _child(folder, "new", env)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    return json.loads(out.splitlines()[-1])["seconds"]


def _kill_states(tmp_path: Path, env: dict, kills: int = 20) -> list[str]:
    """Write an old set, start a child writing a new one, SIGKILL it at a random offset inside
    its write window; the state of the folder after each kill."""
    window = _window(tmp_path, env)
    rng = random.Random(15)
    states = []
    for i in range(kills):
        folder = tmp_path / f"set{i}"
        output.write_set(folder, _files("old"))
        p = _child(folder, "new", env)
        time.sleep(rng.uniform(0, 1.3 * window))
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=60)
        states.append(_state(folder))
    return states


def test_the_kill_test_catches_a_writer_that_replaces_files_one_by_one(tmp_path):
    states = _kill_states(tmp_path, {"PER_FILE": "1"})
    assert any(s not in ("old", "new") for s in states), states


@pytest.mark.parametrize("env", [{}, {"NO_EXCHANGE": "1"}], ids=["exchange", "two-renames"])
def test_kill_at_random_offsets_leaves_old_or_new_set(tmp_path, env):
    window = _window(tmp_path, env)
    rng = random.Random(15)
    seen, unfinished, i = [], 0, 0
    # 20 kills inside the write window, whatever the machine's load (a test worker beside it can stretch the
    # measured window: 60 tries gave 16 such kills once under pytest-xdist, so up to 150 tries)
    while unfinished < 20 and i < 150:
        i += 1
        folder = tmp_path / f"set{i}"
        output.write_set(folder, _files("old"))
        p = _child(folder, "new", env)
        time.sleep(rng.uniform(0, 1.3 * window))
        p.send_signal(signal.SIGKILL)
        out, _err = p.communicate(timeout=60)
        unfinished += "seconds" not in out  # killed before write_set returned
        state = _state(folder)
        if env.get("NO_EXCHANGE") and state == "missing":
            # killed between the two renames: the next run puts the parked old set back first
            output.clean_stale(folder)
            state = _state(folder)
        assert state in ("old", "new"), f"kill {i} after {window:.3f} s window: {state}"
        seen.append(state)
        # the next run removes the killed run's temporaries and writes a complete set
        output.write_set(folder, _files("nxt"))
        assert _state(folder) == "nxt" and _temporaries(tmp_path, folder) == []
    assert unfinished == 20, (window, i, seen)


def test_sigint_in_the_write_window_says_what_was_written(tmp_path):
    window = _window(tmp_path)
    rng = random.Random(7)
    for i in range(8):
        folder = tmp_path / f"int{i}"
        output.write_set(folder, _files("old"))
        p = _child(folder, "new")
        time.sleep(rng.uniform(0, 1.3 * window))
        p.send_signal(signal.SIGINT)
        _out, err = p.communicate(timeout=60)
        state = _state(folder)
        assert state in ("old", "new")
        if p.returncode == 130:  # interrupted: the message matches what is on disk
            if state == "old":
                assert "nothing was written" in err, err
            else:
                assert str(folder) in err and "new complete output" in err, err
        else:  # the interrupt came after write_set returned (0), or while the child was exiting (-2)
            assert p.returncode in (0, -signal.SIGINT) and state == "new", (p.returncode, err)
        assert _temporaries(tmp_path, folder) == []  # an interrupt cleans up after itself


def test_write_error_leaves_the_old_set_and_no_temporaries(tmp_path, monkeypatch):
    folder = tmp_path / "out"
    output.write_set(folder, _files("old"))
    real_open, calls = open, []

    def full_disk(path, mode="r", *a, **k):
        if "x" in mode:
            calls.append(path)
            if len(calls) == 5:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real_open(path, mode, *a, **k)

    monkeypatch.setattr("builtins.open", full_disk)
    with pytest.raises(OutputError, match="No space left on device; its previous files are unchanged"):
        output.write_set(folder, _files("new"))
    monkeypatch.undo()
    assert _state(folder) == "old" and _temporaries(tmp_path, folder) == []


def test_set_replaces_old_files_of_ours_and_keeps_build(tmp_path):
    folder = tmp_path / "generated"
    output.write_set(folder, {"a.c": "1", "b.c": "1"}, keep=("build",))
    (folder / "build").mkdir()
    (folder / "build" / "lib.so").write_text("binary")
    output.write_set(folder, {"a.c": "2"}, keep=("build",), ours=("b.c",))
    assert sorted(p.name for p in folder.iterdir()) == ["a.c", "build"]
    assert (folder / "a.c").read_text() == "2" and (folder / "build" / "lib.so").read_text() == "binary"


def test_folder_with_a_users_files_is_refused_untouched(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    (folder / "report.md").write_text("old")
    with pytest.raises(OutputError, match="holds 'thesis.tex'"):
        output.write_set(folder, {"report.md": "new"})
    assert (folder / "thesis.tex").read_text() == "precious" and (folder / "report.md").read_text() == "old"
    # a folder where one of our names is a directory is a user's, too
    (folder / "thesis.tex").unlink()
    (folder / "report.md").unlink()
    (folder / "report.md").mkdir()
    with pytest.raises(OutputError, match="holds 'report.md'"):
        output.write_set(folder, {"report.md": "new"})
    assert (folder / "report.md").is_dir()


def test_target_that_is_a_file_or_unwritable_is_one_line(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="it is a file, not a folder"):
        output.check_target(f, ["a"])
    with pytest.raises(OutputError, match="is a file, not a folder"):
        output.check_target(f / "sub" / "out", ["a"])


def test_stale_temporaries_of_live_processes_are_left_alone(tmp_path):
    folder = tmp_path / "out"
    output.write_set(folder, {"a": "1"})
    token = "0123456789abcdef"
    live = tmp_path / f".out.nnstab-tmp-{os.getppid()}-{token}-0"  # our parent is alive
    dead = tmp_path / f".out.nnstab-tmp-999999999-{token}-0"  # no such process
    users = [tmp_path / n for n in (".out.nnstab-999999999-abc", ".out.swp", f".out.nnstab-tmp-999999999-{token}",
                                    f".out.nnstab-tmp-999999999-{token}-0.bak",
                                    f".other.nnstab-tmp-999999999-{token}-0")]
    for d in (live, dead, *users):
        d.mkdir()
    output.write_set(folder, {"a": "2"})
    assert live.exists() and not dead.exists()
    assert all(u.exists() for u in users)  # not exactly our form, or not this folder's: the user's, left alone


def test_symlinked_output_folder_is_written_through(tmp_path):
    real = tmp_path / "real"
    output.write_set(real, {"a": "1"})
    link = tmp_path / "link"
    link.symlink_to(real)
    output.write_set(link, {"a": "2"})
    assert link.is_symlink() and (real / "a").read_text() == "2"


def test_per_file_temporaries_of_an_older_killed_run_go_with_the_old_set(tmp_path):
    folder = tmp_path / "out"
    output.write_set(folder, {"report.md": "old"})
    left = f".report.md.nnstab-tmp-999999999-{'ab' * 8}-3"  # what write_atomic leaves when killed
    (folder / left).write_text("half")
    output.write_set(folder, {"report.md": "new"})
    assert sorted(p.name for p in folder.iterdir()) == ["report.md"]


def test_write_atomic_names_its_temporary_in_our_form(tmp_path, monkeypatch):
    seen = []
    real = os.replace
    monkeypatch.setattr(output.os, "replace", lambda a, b: (seen.append(Path(a).name), real(a, b)))
    output.write_atomic(tmp_path / "report.md", "x")
    assert len(seen) == 1 and output.temporary_of(seen[0]) == ("report.md", os.getpid(), False), seen


@pytest.mark.parametrize("name", [".report.md.swp", ".report.md.k2j3x9", ".report.md.nnstab-1-x",
                                  f".report.md.nnstab-tmp-1-{'ab' * 8}-0.old", ".report.md.nnstab-tmp-1-short-0"])
def test_a_users_hidden_file_named_like_ours_is_never_deleted(tmp_path, name):
    """An editor's swap file (or anything not exactly of our temporaries' form) makes the folder foreign:
    refused in one line, nothing touched (the old code took any .<our name>.* for a leftover and deleted it)."""
    folder = tmp_path / "out"
    output.write_set(folder, {"report.md": "old"})
    (folder / name).write_text("the user's unsaved edits")
    with pytest.raises(OutputError, match=f"holds '{re.escape(name)}'") as exc:
        output.write_set(folder, {"report.md": "new"})
    assert "\n" not in str(exc.value)
    assert (folder / name).read_text() == "the user's unsaved edits" and (folder / "report.md").read_text() == "old"


def test_simulate_refuses_an_out_folder_holding_an_editors_swap_file(tmp_path):
    """The issue's case through the CLI: exit 2, one line, the swap file kept."""
    folder = tmp_path / "out"
    output.write_set(folder, {"report.md": "old"})
    (folder / ".report.md.swp").write_text("swap")
    design = Path(__file__).parents[1] / "verify" / "designs" / "paper-smooth.toml"
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "simulate", str(design), "--out", str(folder)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "'.report.md.swp'" in p.stderr and "Traceback" not in p.stderr
    assert (folder / ".report.md.swp").read_text() == "swap" and (folder / "report.md").read_text() == "old"
