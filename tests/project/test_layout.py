"""The tests mirror the package: a module's tests are found by its path (issue #26 item 6). Each stage folder of
nnstab_sym/ has its test folder tests/<stage>/; the top-level modules' tests sit in tests/ itself; suites that cut
across the stages (artifacts, docs, layering, style, bad input) are together in tests/project/."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE, TESTS = ROOT / "nnstab_sym", ROOT / "tests"
CROSS = "project"  # the cross-cutting suites


def stages() -> set[str]:
    """The package's stage folders (subpackages)."""
    return {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}


def misplaced(tests: Path, stage_names: set[str]) -> list[str]:
    """Test files that are in no stage folder, not in tests/ itself and not in the cross-cutting folder; and stages
    without a test folder holding a test."""
    bad = []
    for f in sorted(tests.rglob("test_*.py")):
        rel = f.relative_to(tests)
        if len(rel.parts) > 1 and rel.parts[0] not in stage_names | {CROSS}:
            bad.append(f"{rel.as_posix()}: not under a stage folder ({', '.join(sorted(stage_names))}) or {CROSS}/")
    for s in sorted(stage_names):
        if not list((tests / s).glob("test_*.py")):
            bad.append(f"tests/{s}/: no tests for nnstab_sym/{s}/")
    return bad


#: root tests whose name is not test_<module>: the top-level module each is of
ROOT_TESTS = {"test_output_sets": "output", "test_bounded_inputs": "inputs", "test_signals": "cli"}


def test_tests_mirror_the_package():
    assert stages() >= {"model", "audit", "simulation", "verification", "codegen"}
    assert misplaced(TESTS, stages()) == []
    top = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
    for f in TESTS.glob("test_*.py"):  # a root test is of a top-level module
        assert ROOT_TESTS.get(f.stem, f.stem[5:]) in top, f"{f.name}: of no top-level module of nnstab_sym/"


def test_the_layout_check_finds_a_misplaced_test(tmp_path):
    for d in ("model", "codegen", "project", "misc"):
        (tmp_path / d).mkdir()
    (tmp_path / "model" / "test_a.py").write_text("")
    (tmp_path / "misc" / "test_b.py").write_text("")
    bad = misplaced(tmp_path, {"model", "codegen"})
    assert any(b.startswith("misc/test_b.py") for b in bad)
    assert "tests/codegen/: no tests for nnstab_sym/codegen/" in bad
    assert not any(b.startswith(("model/", "tests/model/")) for b in bad)
