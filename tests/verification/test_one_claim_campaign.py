"""A one-claim campaign loads only what it uses (fresh processes, sys.modules): no matplotlib until a figure is drawn
and none once margins.png is in the cache, no CasADi without falsification, no NumPy subpackage that lambdify's
star import would load; a figure from the cache is the bytes a fresh drawing gives; the certificate's SymPy sign
proof is derived once per claim (the derivation cache)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import sympy as sp

from nnstab_sym.verification import figure_cache

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = """name = "one-claim"
seed = 0
samples = 2000
mutants = false

[[claim]]
id = "one"
margin = "x**2 - x*y + y**2 + 1/10"
variables = {{ x = [-1, 1], y = [-1, 1] }}
{methods}"""
HEAVY = ("matplotlib", "casadi", "tqdm", "numpy.f2py", "numpy.testing", "nnstab_sym.simulation.integrate")

#: run in a fresh process: import the command line, load and run the campaign (sys.modules then), write its files
SCRIPT = """
import json, sys
from pathlib import Path
import nnstab_sym.cli
from nnstab_sym.verification import campaign
heavy = {heavy!r}
cr = campaign.run(campaign.load(sys.argv[1]))
after_run = [m for m in heavy if m in sys.modules]
files = campaign.files(cr)
Path(sys.argv[2]).write_bytes(files["margins.png"])
print(json.dumps({{"run": after_run, "files": [m for m in heavy if m in sys.modules],
                  "verdicts": [r.verdict for r in cr.results]}}))
"""


def _fresh(tmp_path: Path, name: str, methods: str) -> dict:
    (tmp_path / f"{name}.toml").write_text(CAMPAIGN.format(methods=methods))
    env = {k: v for k, v in os.environ.items() if k != "NNSTAB_NO_CACHE"}
    env.update(NNSTAB_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-c", SCRIPT.format(heavy=HEAVY), str(tmp_path / f"{name}.toml"),
                        str(tmp_path / f"{name}.png")], capture_output=True, text=True, env=env, cwd=tmp_path,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1])


def test_a_one_claim_campaign_loads_no_figure_code_and_a_cached_figure_none(tmp_path):
    # mutants: campaign.py importing matplotlib (or simulation.figures) at the top, as before; lambdify with
    # modules="numpy" (numpy.f2py, numpy.testing); margins.png drawn without the cache (matplotlib in the second run)
    first = _fresh(tmp_path, "all", "")
    assert first["verdicts"] == ["holds", "holds", "holds"]
    assert first["run"] == ["casadi"]  # falsification ran: CasADi; nothing else heavy
    assert "matplotlib" in first["files"]  # margins.png drawn (an empty cache)
    # the same claim without falsification: CasADi never loads; its sampling is the same, so margins.png comes from
    # the cache, byte for byte, and matplotlib never loads either
    second = _fresh(tmp_path, "two", 'methods = ["sampling", "certificate"]')
    assert second["verdicts"] == ["holds", "holds"]
    assert second["run"] == [] and second["files"] == []
    assert (tmp_path / "two.png").read_bytes() == (tmp_path / "all.png").read_bytes()


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NNSTAB_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("NNSTAB_NO_CACHE", raising=False)
    monkeypatch.delitem(sys.modules, "matplotlib", raising=False)  # as in a fresh process (restored after)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_a_figure_is_drawn_once_per_content_and_drawing_environment(fresh_cache, monkeypatch):
    # mutants: a key without drawing_environment() (the matplotlibrc edit is missed) or without the font lists; no
    # bypass in a process that has imported matplotlib (its rcParams may differ: the drawing is skipped)
    drawn = []

    def draw():
        drawn.append(1)
        return f"png {len(drawn)}".encode()

    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 1"
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 1" and len(drawn) == 1
    assert figure_cache.png("t.png", [1, 2.5000001], draw) == b"png 2"
    (fresh_cache / "matplotlibrc").write_text("font.size: 20\n")  # matplotlib would read it from the working folder
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 3"
    monkeypatch.setenv("MPLCONFIGDIR", str(fresh_cache / "mpl"))  # matplotlib's font list decides the font a name finds
    (fresh_cache / "mpl").mkdir()
    (fresh_cache / "mpl" / "fontlist-v9.json").write_text("{}")
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 4"
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 4"  # the same environment again: from the cache
    monkeypatch.setitem(sys.modules, "matplotlib", object())
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 5"
    monkeypatch.setenv("NNSTAB_NO_CACHE", "1")
    monkeypatch.delitem(sys.modules, "matplotlib")
    assert figure_cache.png("t.png", [1, 2.5], draw) == b"png 6"


def test_the_sign_proof_is_derived_once_per_claim(fresh_cache, monkeypatch):
    # mutant: _sign_proof calling _sign_proof_now directly (derived again: 2 calls after the second lookup)
    from nnstab_sym.verification import methods as vm

    t = sp.Symbol("t", real=True)
    claim = vm.Inequality("sq", (), "t**2 + 1 > 0", (t,), t ** 2 + 1, ((-1.0, 1.0),))
    real, calls = vm._sign_proof_now, []
    monkeypatch.setattr(vm, "_sign_proof_now", lambda c: calls.append(c) or real(c))
    proof = vm._sign_proof(claim)
    assert proof is not None and proof.startswith("SymPy proves the margin positive")
    assert vm._sign_proof(claim) == proof and len(calls) == 1
    assert vm._sign_proof(replace(claim, domain=((-1.0, 2.0),))) is not None and len(calls) == 2  # another box
    monkeypatch.setenv("NNSTAB_NO_CACHE", "1")
    assert vm._sign_proof(claim) == proof and len(calls) == 3
