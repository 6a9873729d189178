import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is in the test extra")
def test_ruff_clean():
    p = subprocess.run(["ruff", "check", "nnstab_sym", "tests"], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout
