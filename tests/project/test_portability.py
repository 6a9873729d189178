"""What an optimizer feeds into a committed artifact is the same bytes on any x86-64 CPU (issue #22).

The campaigns and the Theorem 1 reports are regenerated in a child process with IPOPT's start points moved by
1e-12 relative (``NNSTAB_PERTURB_STARTS``) and NumPy's SIMD dispatch cut down to its baseline
(``NPY_DISABLE_CPU_FEATURES`` naming every feature this CPU adds: AVX2 and AVX-512 alike), and must equal the
committed files byte for byte. This is also the campaigns' freshness test. Before the falsification's verdicts were
decided on confirmed margins, its counterexamples written canonically and the ε_N lower bound found by a converging
search rounded down, this failed (the mismatch design's ε_N moved from 7030 to 7120 between two CPUs).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from nnstab_sym.cli import THEOREM_SCENARIOS
from nnstab_sym.paths import project_root, verify_dir

CAMPAIGNS = sorted((verify_dir() / "campaigns").glob("*.toml"))


def extra_cpu_features() -> list[str]:
    """The SIMD features NumPy dispatches to on this CPU beyond its baseline (e.g. X86_V3 on AVX2, X86_V4 too on
    AVX-512)."""
    import numpy._core._multiarray_umath as mu

    return [f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f)]


@pytest.fixture(scope="module")
def perturbed(tmp_path_factory) -> Path:
    """The campaigns and Theorem 1 reports regenerated under shifted starts and restricted SIMD, in one child."""
    out = tmp_path_factory.mktemp("perturbed")
    env = dict(os.environ, NNSTAB_PERTURB_STARTS="1e-12")
    features = extra_cpu_features()
    if features:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(features)
    script = "; ".join(
        ["from nnstab_sym.cli import main", "import sys", "rc = 0"]
        + [f"rc |= main(['-q', 'verify', {str(p)!r}, '--out', {str(out / 'campaigns' / p.stem)!r}])" for p in CAMPAIGNS]
        + [f"rc |= main(['-q', 'theorem', {n!r}, '--out', {str(out / 'theorem1' / n)!r}])" for n in THEOREM_SCENARIOS]
        + ["sys.exit(rc)"])
    run = subprocess.run([sys.executable, "-c", script], cwd=project_root(), env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return out


def _pairs(perturbed: Path):
    for p in CAMPAIGNS:
        yield perturbed / "campaigns" / p.stem, p.with_suffix("")
    for n in THEOREM_SCENARIOS:
        yield perturbed / "theorem1" / n, verify_dir() / "theorem1" / n


def test_numpy_honours_the_restriction():
    """The child's NumPy runs without the features it was told to drop (else the test below proves nothing)."""
    features = extra_cpu_features()
    if not features:
        pytest.skip("this CPU adds no SIMD feature beyond NumPy's baseline")
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(features))
    code = "import numpy._core._multiarray_umath as mu; print(sorted(f for f in mu.__cpu_dispatch__ " \
           "if mu.__cpu_features__.get(f)))"
    got = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert got.stdout.strip() == "[]"


def test_optimizer_fed_artifacts_are_the_same_bytes_under_perturbation(perturbed):
    for new, committed in _pairs(perturbed):
        names = sorted(p.name for p in new.iterdir())
        assert names == sorted(p.name for p in committed.iterdir() if p.is_file()), committed
        for name in names:
            assert (new / name).read_bytes() == (committed / name).read_bytes(), \
                f"{committed / name} differs under shifted starts / restricted SIMD (or stale: run `nnstab reproduce`)"
