"""The examples/ scripts are the user stories: each must run green (so they cannot rot)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NEEDS_C = {"own_controller_c.py"}


def test_each_user_story_has_an_example():
    assert {p.name for p in EXAMPLES.glob("*.py")} >= {"own_platform.py", "own_plant.py", "own_claim.py",
                                                       "own_controller_c.py"}


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs(script, tmp_path):
    if script in NEEDS_C and (shutil.which("gcc") is None or shutil.which("make") is None):
        pytest.skip("needs gcc and make")
    p = subprocess.run([sys.executable, str(EXAMPLES / script), str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
