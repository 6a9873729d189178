"""The docs build with warnings as errors, and the pages that come from the code are complete."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(shutil.which("mkdocs") is None, reason="mkdocs is in the test extra")
def test_docs_build_strict(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    html = (tmp_path / "site" / "file-formats" / "index.html").read_text()
    from nnstab_sym.simulation.closed_loop import params_spec

    for par in params_spec():
        assert f"<code>{par.name}</code>" in html, par.name
    api = (tmp_path / "site" / "python-api" / "index.html").read_text()
    for name in ("check_platform", "simulate", "verify_claim", "generate_c", "Trajectory"):
        assert name in api
    cli = (tmp_path / "site" / "cli" / "index.html").read_text()
    assert "nnstab reproduce" in cli


def test_every_example_is_in_a_story():
    stories = "".join(p.read_text() for p in (ROOT / "docs" / "stories").glob("*.md"))
    for ex in (ROOT / "examples").glob("*.py"):
        assert f'--8<-- "examples/{ex.name}"' in stories, ex.name
