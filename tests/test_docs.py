"""The docs build with warnings as errors, and the pages that come from the code are complete."""

from __future__ import annotations

import importlib.util
import re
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
    guide = (tmp_path / "site" / "guide" / "index.html").read_text()
    assert 'id="nnstab-derive"' in guide and 'id="from-python"' in guide
    findings = (tmp_path / "site" / "findings" / "index.html").read_text()
    assert "Derivation report" in findings and "Benchmarks" in findings and 'class="arithmatex"' in findings


def test_every_example_is_in_a_story():
    stories = "".join(p.read_text() for p in (ROOT / "docs" / "stories").glob("*.md"))
    for ex in (ROOT / "examples").glob("*.py"):
        assert f'--8<-- "examples/{ex.name}"' in stories, ex.name


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _slugs(md: str) -> set[str]:
    from markdown.extensions.toc import slugify

    return {slugify(re.sub(r"[`*]", "", h), "-") for h in re.findall(r"^#{1,6}\s+(.*)$", md, re.M)}


def _rows(report: str, heading: str) -> dict[str, list[str]]:
    """A report's table under a heading: first cell -> the other cells."""
    body = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", report, re.S | re.M).group(1)
    rows = [[c.strip() for c in s.strip().strip("|").split("|")] for s in body.splitlines() if s.startswith("|")]
    return {r[0]: r[1:] for r in rows[2:]}


def _read(rel: str) -> str:
    return (ROOT / rel).read_text(encoding="utf-8")


def _audit_ids(kind: str) -> set[str]:
    text = _read("verify/derivation/diffdrive/report.md")
    body = re.search(rf"^### {re.escape(kind)}.*?\n(.*?)(?=^#)", text, re.S | re.M).group(1)
    return set(re.findall(r"^- `([^`]+)`", body, re.M))


# --- the docs: details moved from the README, numbers only from the committed reports ----------------------

# Every committed report, listed here and not taken from the hook, so the hook cannot silently drop one.
REPORTS = ["verify/derivation/*/report.md", "verify/campaigns/*/report.md", "verify/theorem1/*/report.md",
           "verify/designs/*/report.md", "verify/studies/*/report.md", "verify/bench/bench.md",
           "generated/REPORT.md"]


def test_findings_page_includes_every_committed_report():
    hooks = _hooks()
    page = (ROOT / "docs" / "findings.md").read_text(encoding="utf-8")
    assert "<!-- nnstab:findings -->" in page and "docs/findings.md" not in page
    out = hooks.on_page_markdown(page)
    paths = [p for pattern in REPORTS for p in sorted(ROOT.glob(pattern))]
    assert len(paths) >= 19
    for path in paths:
        first = next(s for s in path.read_text(encoding="utf-8").splitlines() if s.startswith("#"))
        title = first.lstrip("#").strip()
        assert f"\n### {title}\n" in out, path            # under its own heading, demoted below the page's
        assert f"`{path.relative_to(ROOT).as_posix()}`" in out, path
    assert not re.search(r"^# ", out[out.index("\n"):], re.M), "one h1 on the page"
    assert "![" not in out, "image links into verify/ would break the strict build"
    assert not re.search(r"\]\((?!https?:|#|guide\.md)[^)]*\)", out), "relative links from the reports"


def test_audit_summary_matches_the_derivation_report():
    page = (ROOT / "docs" / "findings.md").read_text(encoding="utf-8")
    for label, kind in [("Errors in the mathematics", "Errors in the mathematics"),
                        ("Differences of notation", "Differences of notation"),
                        ("Minor", "Minor"), ("Not findings", "Holds under a stated convention")]:
        para = re.search(rf"^\*\*{label}[.*]*(.*?)(?=\n\n)", page, re.S | re.M).group(1)
        assert set(re.findall(r"\(`([a-z0-9]+\.[\w.-]+)`\)", para)) == _audit_ids(kind), label


def test_guide_and_findings_prose_quote_no_measurements():
    """Measured figures come from the reports through the hook; the hand-written pages state none."""
    unit = re.compile(r"\d(\.\d+)?\s?(µs|ms|s|MiB|GiB|mm|m/s|%|×)(?![\w/])")
    for name in ("guide.md", "findings.md", "index.md"):
        text = re.sub(r"```.*?```", "", (ROOT / "docs" / name).read_text(encoding="utf-8"), flags=re.S)
        hits = [m.group(0) for m in unit.finditer(text)]
        assert not hits, (name, hits)


def test_guide_has_a_section_per_command():
    from nnstab_sym.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    guide = (ROOT / "docs" / "guide.md").read_text(encoding="utf-8")
    assert {f"nnstab-{name}" for name in sub.choices} <= _slugs(guide)
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    assert "guide.md" in nav and "findings.md" in nav
