"""Committed artifacts under verify/ are reproducible byte for byte (a stale one fails here)."""

from pathlib import Path

import pytest

from nnstab_sym.audit.derivation import platform_names, run_derivation
from nnstab_sym.paths import verify_dir

COMMITTED = verify_dir() / "derivation"


@pytest.mark.parametrize("name", platform_names(None))
def test_committed_derivation_report_is_fresh(name, tmp_path):
    d = run_derivation(name)
    for path, text in d.files(tmp_path).items():
        committed = COMMITTED / path.relative_to(tmp_path)
        assert committed.is_file(), f"{committed} missing: run `nnstab derive`"
        assert committed.read_text() == text, f"{committed} is stale: run `nnstab derive`"


def test_no_unexpected_files_in_committed_derivation():
    expected = {Path(n) / f for n in platform_names(None) for f in ("report.md", "derivation.json")}
    present = {p.relative_to(COMMITTED) for p in COMMITTED.rglob("*") if p.is_file()}
    assert present == expected


SCENARIOS = sorted((verify_dir() / "designs").glob("*.toml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_committed_scenario_outputs_are_fresh(path):
    from nnstab_sym.simulation import design
    from nnstab_sym.simulation import report as scenario_report

    files, _ = scenario_report.run(design.load(path))
    out = path.with_suffix("")
    for name, data in files.items():
        committed = out / name
        assert committed.is_file(), f"{committed} missing: run `nnstab reproduce`"
        want = data.encode() if isinstance(data, str) else data
        assert committed.read_bytes() == want, f"{committed} is stale: run `nnstab reproduce`"


# the campaigns' freshness is tests/project/test_portability.py's (regenerated under shifted starts and restricted SIMD)


def test_committed_generated_c_is_fresh():
    from nnstab_sym.codegen import generate as codegen
    from nnstab_sym.paths import generated_dir
    from nnstab_sym.simulation import design

    sc = design.load(verify_dir() / "designs" / "paper-smooth.toml")
    files = codegen.generate(sc)
    for name, text in files.items():
        committed = generated_dir() / name
        assert committed.is_file() and committed.read_text() == text, f"{committed} is stale: run `nnstab codegen`"
    present = {p.name for p in generated_dir().iterdir() if p.is_file()}
    assert present == set(files), f"unexpected files in generated/: {sorted(present - set(files))}"


def test_committed_bench_table_renders_its_own_measurements():
    """bench.md is machine-dependent and not re-measured here, but it must be the rendering of
    the committed bench.json (the README quotes the table)."""
    import json

    from nnstab_sym.codegen import bench

    d = verify_dir() / "bench"
    assert (d / "bench.md").read_text() == bench.markdown(json.loads((d / "bench.json").read_text()))
