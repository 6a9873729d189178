"""The derivation cache (nnstab_sym/cache.py): keyed by content, shared by concurrent processes, a corrupt entry
derived again, off with --no-cache and NNSTAB_NO_CACHE, and the same bytes out of a cold and a warm cache."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pickle
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path

import pytest
import sympy as sp

from nnstab_sym import cache
from nnstab_sym.model import dynamics
from nnstab_sym.model.platform_file import load_platform

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache folder of the test's own, the cache on."""
    where = tmp_path / "cache"
    monkeypatch.setenv("NNSTAB_CACHE_DIR", str(where))
    monkeypatch.delenv("NNSTAB_NO_CACHE", raising=False)
    return where


def _env(where: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NNSTAB_NO_CACHE"}
    return env | {"NNSTAB_CACHE_DIR": str(where), "PYTHONPATH": str(ROOT)} | extra


def _python(code: str, where: Path, *args: str, **extra: str) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=_env(where, **extra),
                       cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return p


@pytest.fixture
def said():
    """What the cache logged (warnings and debug), whatever the ``nnstab`` logger's propagation."""
    records: list[str] = []

    class ListHandler(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    log, handler = logging.getLogger("nnstab.cache"), ListHandler(logging.DEBUG)
    level = log.level
    log.addHandler(handler)
    log.setLevel(logging.DEBUG)
    yield records
    log.removeHandler(handler)
    log.setLevel(level)


class Counter:
    def __init__(self, value):
        self.calls, self.value = 0, value

    def __call__(self):
        self.calls += 1
        return self.value


def test_an_entry_is_found_again_by_its_content_and_nothing_else(fresh):
    x = sp.Symbol("x", real=True)
    f = Counter(sp.Matrix([sp.sin(x) ** 2]))
    first = cache.memo("test.kind", (x, 1), f)
    again = cache.memo("test.kind", (sp.Symbol("x", real=True), 1), f)  # an equal input built anew: a hit
    assert f.calls == 1 and again == first and again is not first
    cache.memo("test.kind", (sp.Symbol("x", positive=True), 1), f)  # the same name, other assumptions: a miss
    cache.memo("test.kind", (x, 2), f)
    cache.memo("test.other", (x, 1), f)
    assert f.calls == 4
    assert cache.size()[0] == 4


def test_the_key_holds_the_versions_and_the_source(monkeypatch):
    before = cache.key("k", ("a",))
    assert cache.key("k", ("a",)) == before and cache.key("k", ("b",)) != before
    real = cache._version
    try:
        for dist in ("nnstab-sym", "casadi"):
            monkeypatch.setattr(cache, "_version", lambda d, dist=dist: "0.0.0" if d == dist else real(d))
            cache.fingerprint.cache_clear()
            assert cache.key("k", ("a",)) != before, dist
        monkeypatch.setattr(cache, "_version", real)
        monkeypatch.setattr(sp, "__version__", "0.0.0")
        cache.fingerprint.cache_clear()
        assert cache.key("k", ("a",)) != before
    finally:
        monkeypatch.undo()
        cache.fingerprint.cache_clear()
    assert cache.key("k", ("a",)) == before
    assert "source " in cache.fingerprint() and f"sympy {sp.__version__}" in cache.fingerprint()


def test_a_platform_file_is_keyed_by_its_declaration_not_its_path(fresh, tmp_path, monkeypatch):
    real, derived = dynamics._derive, []
    monkeypatch.setattr(dynamics, "_derive", lambda p: derived.append(p.name) or real(p))
    monkeypatch.setattr(dynamics, "_DERIVED", {})  # nothing from this process's memory
    text = (ROOT / "examples" / "wheeled.toml").read_text()
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
    (tmp_path / "a" / "robot.toml").write_text(text)
    first = dynamics.derive(load_platform(tmp_path / "a" / "robot.toml"))
    assert derived == ["wheeled"]
    dynamics._DERIVED.clear()
    (tmp_path / "b" / "robot.toml").write_text(text)  # the same declaration under another path: from the disk
    again = dynamics.derive(load_platform(tmp_path / "b" / "robot.toml"))
    assert derived == ["wheeled"]
    assert sp.srepr((again.M, again.Vm, again.Mbar, again.Vbar, again.Bbar, again.S)) == \
        sp.srepr((first.M, first.Vm, first.Mbar, first.Vbar, first.Bbar, first.S))
    dynamics._DERIVED.clear()
    assert "I_w/2*" in text
    (tmp_path / "a" / "robot.toml").write_text(text.replace("I_w/2*", "I_w/3*"))  # one coefficient of T: derived
    edited = dynamics.derive(load_platform(tmp_path / "a" / "robot.toml"))
    assert derived == ["wheeled"] * 2 and edited.Mbar != first.Mbar
    assert "r = 0.05" in text
    (tmp_path / "b" / "robot.toml").write_text(text.replace("r = 0.05", "r = 0.06"))  # a parameter's default too
    keys = {cache.key("dynamics.derive", dynamics._key(load_platform(tmp_path / f / "robot.toml"))) for f in "ab"}
    assert len(keys | {cache.key("dynamics.derive", dynamics._key(first.platform))}) == 3


def test_a_session_that_edits_the_platform_file_gets_the_new_loop(fresh, tmp_path):
    # in one process (a notebook): the loop and its lowered functions are not kept by the file's path
    from nnstab_sym.model.references import from_spec
    from nnstab_sym.simulation.integrate import compiled_platform
    from nnstab_sym.simulation.scenario import platform_spec

    ref = from_spec({"kind": "circle"})
    path = tmp_path / "robot.toml"
    text = (ROOT / "examples" / "wheeled.toml").read_text()
    path.write_text(text)
    before = compiled_platform(str(path), 1, ref)
    assert "I_w" in {p.name for p in platform_spec(str(path))}
    path.write_text(text.replace("I_w", "J_w"))
    after = compiled_platform(str(path), 1, ref)
    assert "J_w" in {str(s) for s in after.model.params} and "I_w" not in {str(s) for s in after.model.params}
    assert {"I_w", "J_w"} & {p.name for p in platform_spec(str(path))} == {"J_w"}
    path.write_text(text)
    assert compiled_platform(str(path), 1, ref) is before  # back to the first declaration: the first loop
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "copy.toml").write_text(text)
    assert compiled_platform(str(tmp_path / "elsewhere" / "copy.toml"), 1, ref) is before  # not keyed by the path


FIDELITY = """
import hashlib, json, sys
import sympy as sp
from nnstab_sym import cache
from nnstab_sym.model import error_model, lyapunov
from nnstab_sym.model.dynamics import derive
from nnstab_sym.model.platforms import get_platform
from nnstab_sym.model.references import from_spec
from nnstab_sym.simulation.integrate import compiled, compiled_platform
from nnstab_sym.verification.quantities import quantity

def loop(m):
    return cache.content((m.law, m.n_hidden, m.state, m.params, m.rhs, m.outputs, list(m.stages)))

def assumptions(*exprs):
    syms = set().union(*(e.free_symbols for e in exprs))
    return repr(sorted((sp.srepr(s), sorted(s.assumptions0.items())) for s in syms))

written = []
store = cache._write
cache._write = lambda s, k, v: written.append(k) or store(s, k, v)
out = {}
for name in ("diffdrive", "tricycle"):
    p = get_platform(name)
    m = derive(p)
    out[f"platform {name}"] = cache.content(p)
    out[f"derive {name}"] = cache.content(m)
    out[f"assumptions {name}"] = assumptions(m.M, m.Vm, m.Mbar, m.Vbar, m.Bbar, m.S, m.Fbar)
out["ep_dot"] = cache.content(error_model.ep_dot())
out["conditions"] = cache.content(lyapunov.negative_definite_conditions())
out["b_z"] = cache.content(quantity("b_z"))
for what, c in (("smooth", compiled("smooth", 3)),
                ("file", compiled_platform(sys.argv[1], 2, from_spec({"kind": "circle"})))):
    out[f"loop {what}"] = loop(c.model)
    out[f"assumptions {what}"] = assumptions(c.model.rhs, *[e for _, e in c.model.stages])
    out[f"functions {what}"] = repr([f.serialize() for f in (c.rhs, c.outputs, c.step)])
json.dump({k: hashlib.sha256(v.encode()).hexdigest() for k, v in out.items()} | {"written": len(written)},
          sys.stdout)
"""


def test_what_comes_back_from_the_disk_is_what_was_derived(tmp_path):
    # a cold process derives and stores, a warm one reads back: every cached kind, SymPy trees (srepr: symbols
    # with their assumptions) and CasADi functions (their serialization), compared
    where = tmp_path / "cache"
    platform = str(ROOT / "examples" / "wheeled.toml")
    cold = json.loads(_python(FIDELITY, where, platform).stdout)
    warm = json.loads(_python(FIDELITY, where, platform).stdout)
    assert cold.pop("written") == cache_entries(where) >= 10 and warm.pop("written") == 0  # warm: all from the disk
    assert warm == cold


def cache_entries(where: Path) -> int:
    import diskcache

    with diskcache.Cache(str(where)) as c:
        return len(c)


WRITER = """
import sys, time
from pathlib import Path
from nnstab_sym import cache
me, go = sys.argv[1], Path(sys.argv[2])
while not go.exists():
    time.sleep(0.001)
wrong = 0
for i in range(60):
    k = 59 - i if me == "b" else i  # a and b go through the keys in opposite orders
    want = bytes([k % 256]) * (k * 3000)  # small values are rows of SQLite, large ones files of their own
    value = cache.memo("test.concurrent", k, lambda: b"derived in the check" if me == "check" else want)
    wrong += value != want
print(wrong)
"""


def test_two_processes_write_and_read_at_once(tmp_path):
    where, go = tmp_path / "cache", tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, me, str(go)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=_env(where), cwd=ROOT) for me in "ab"]
    go.write_text("")
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e for _, e in outs]
    assert [o.strip() for o, _ in outs] == ["0", "0"] and not any("cache entry" in e for _, e in outs)
    assert cache_entries(where) == 60
    check = _python(WRITER, where, "check", str(go))  # a third process finds every value, intact
    assert check.stdout.strip() == "0" and "cache entry" not in check.stderr


def test_a_corrupt_entry_is_derived_again(fresh, said):
    import diskcache

    small, large = Counter(sp.Integer(7)), Counter(b"x" * 200_000)  # a row in SQLite, a file of its own
    assert cache.memo("test.small", 1, small) == 7 and cache.memo("test.large", 1, large) == b"x" * 200_000
    with diskcache.Cache(str(fresh)) as c:
        c.set(cache.key("test.small", 1), b"not a pickle")
    value_files = [f for f in fresh.rglob("*.val")]
    assert len(value_files) == 1
    value_files[0].write_bytes(value_files[0].read_bytes()[:1000])  # truncated
    assert cache.memo("test.small", 1, small) == 7 and cache.memo("test.large", 1, large) == b"x" * 200_000
    assert (small.calls, large.calls) == (2, 2)
    assert sum("corrupt: derived again" in m for m in said) == 2
    # rewritten: read back now
    assert cache.memo("test.small", 1, small) == 7 and cache.memo("test.large", 1, large) == b"x" * 200_000
    assert (small.calls, large.calls) == (2, 2)
    # a well-formed entry whose pickle names a class that is gone
    body = pickle.dumps(OrderedDict, protocol=0).replace(b"collections", b"no_such_mod")
    with diskcache.Cache(str(fresh)) as c:
        c.set(cache.key("test.small", 1), cache.MAGIC + hashlib.sha256(body).digest() + body)
    assert cache.memo("test.small", 1, small) == 7 and small.calls == 3
    assert any("cannot be loaded" in m and "no_such_mod" in m for m in said)


def test_an_unusable_cache_folder_is_said_once_and_worked_around(tmp_path, monkeypatch, said):
    where = tmp_path / "cache"
    where.mkdir()
    (where / "cache.db").write_bytes(b"garbage, not SQLite" * 100)
    monkeypatch.setenv("NNSTAB_CACHE_DIR", str(where))
    monkeypatch.delenv("NNSTAB_NO_CACHE", raising=False)
    f = Counter(sp.Integer(3))
    assert cache.memo("test.k", 1, f) == 3 and cache.memo("test.k", 1, f) == 3 and f.calls == 2
    assert sum("cannot be used" in m for m in said) == 1
    assert cache.size() == (0, cache.size()[1])
    cache.clear()  # removes what diskcache made, and only that
    (where / "mine.txt").write_text("the user's")
    assert [p.name for p in where.iterdir()] == ["mine.txt"]
    assert cache.memo("test.k", 1, f) == 3 and cache.memo("test.k", 1, f) == 3 and f.calls == 3
    assert cache.size()[0] == 1 and cache.clear() == 1 and cache.size()[0] == 0
    assert (where / "mine.txt").read_text() == "the user's"


def test_no_cache_env_and_flag(fresh, monkeypatch):
    f = Counter(sp.Integer(1))
    monkeypatch.setenv("NNSTAB_NO_CACHE", "1")
    cache.memo("test.off", 1, f)
    cache.memo("test.off", 1, f)
    assert f.calls == 2 and not fresh.exists()
    monkeypatch.setenv("NNSTAB_NO_CACHE", "0")
    cache.memo("test.off", 1, f)
    cache.memo("test.off", 1, f)
    assert f.calls == 3
    monkeypatch.delenv("NNSTAB_NO_CACHE")
    with cache.disabled():
        assert os.environ["NNSTAB_NO_CACHE"] == "1" and not cache.enabled()
    assert "NNSTAB_NO_CACHE" not in os.environ and cache.enabled()


def test_a_command_with_the_cache_off_leaves_it_empty(tmp_path):
    # (the same command with the cache on fills it: test_derive_simulate_and_verify_write_the_same_bytes...)
    where = tmp_path / "cache"
    code = "import sys; from nnstab_sym.cli import main; sys.exit(main(sys.argv[1:]))"
    _python(code, where, "--no-cache", "-q", "derive", "--platform", "omni", "--out", str(tmp_path / "flag"))
    assert (tmp_path / "flag" / "omni" / "report.md").is_file() and not where.exists()


def test_nnstab_cache_says_where_and_clears(fresh, capsys):
    from nnstab_sym.cli import main

    cache.memo("test.cli", 1, lambda: sp.Integer(1))
    assert main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(fresh) in out and "1 entries" in out and "; on" in out
    assert main(["cache", "--clear"]) == 0 and "(1 entries)" in capsys.readouterr().out
    assert cache.size()[0] == 0
    assert main(["--no-cache", "cache"]) == 0 and "off" in capsys.readouterr().out


RUN = """
import sys
from nnstab_sym.cli import main
out, design, campaign = sys.argv[1:4]
status = [main(["-v", "derive", "--platform", "omni", "--out", out + "/derive"]),
          main(["-v", "simulate", design, "--out", out + "/simulate", "--backend", "vm"]),
          main(["-v", "verify", campaign, "--out", out + "/verify"])]
sys.exit(max(status))
"""

CAMPAIGN = """
name = "small"
description = "a structural claim and (54), few samples"
seed = 0
samples = 2000
claims = ["struct.diffdrive.Mbar-spd"]
mutants = false

[gains]
k1 = 10.0
k2 = 5.0
k3 = 4.0

[[claim]]
id = "t1.54"
statement = "the first four terms of (54) are < 0 for e ≠ 0 at the given gains"
equations = ["53", "54"]
margin = "-terms_54"
homogeneous = true
variables = { e1 = [-1, 1], e3 = [-1, 1], e4 = [-1, 1], e5 = [-1, 1] }
expected = "holds"
"""


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_derive_simulate_and_verify_write_the_same_bytes_cold_and_warm(tmp_path):
    design = (ROOT / "verify" / "designs" / "paper-smooth.toml").read_text()
    assert "horizon = 30.0" in design and 'controllers = ["nn", "pd", "oracle", "kinematic"]' in design
    design = design.replace("horizon = 30.0", "horizon = 2.0").replace(
        'controllers = ["nn", "pd", "oracle", "kinematic"]', 'controllers = ["nn", "kinematic"]')
    (tmp_path / "short.toml").write_text(design)
    (tmp_path / "small.toml").write_text(CAMPAIGN)
    where, runs = tmp_path / "cache", {}
    for temperature in ("cold", "warm"):
        p = _python(RUN, where, str(tmp_path / temperature), str(tmp_path / "short.toml"), str(tmp_path / "small.toml"))
        runs[temperature] = p.stderr
    for kind in ("dynamics.derive", "integrate.compiled", "quantities.quantity"):  # each kept in memory too
        assert f"cache: {kind} from" not in runs["cold"] and f"cache: {kind} from" in runs["warm"]
    cold, warm = _files(tmp_path / "cold"), _files(tmp_path / "warm")
    assert {"derive/omni/report.md", "simulate/metrics.json", "verify/results.json"} <= set(cold)
    assert sorted(cold) == sorted(warm)
    assert [k for k in cold if cold[k] != warm[k]] == []
