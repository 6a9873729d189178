"""The docs build with warnings as errors, and the pages that come from the code are complete."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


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
    import nnstab_sym

    for name in nnstab_sym._API:  # every public name has its entry, its numpydoc sections rendered as tables
        assert re.search(rf'id="nnstab_sym\.[\w.]+\.{name}"', api), name
    assert api.count('doc-section-title">Parameters:') >= 30 and api.count('doc-section-title">Returns:') >= 30
    for page in sorted((tmp_path / "site").rglob("*.html")):  # Sphinx roles are raw text in mkdocstrings' HTML
        text = page.read_text(encoding="utf-8")
        assert not re.search(r":(class|func|meth|mod|attr|data|obj|exc):(`|<code>)", text), page
    glossary = (tmp_path / "site" / "glossary" / "index.html").read_text()
    for symbol in ("e1", "e4", "e5", "ν_c", "V̂", "Ŵ", "b_c", "Z_M"):
        assert symbol in glossary, symbol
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


# --- the README is a front page; its details are in the docs ---------------------------------------------

README = (ROOT / "README.md").read_text(encoding="utf-8")
SETUP = ["python -m pip install -e . && nnstab reproduce",
         "python -m pip install -e '.[test]' && python -m pytest -q"]
TIMINGS = "Measured on a fresh clone"  # the paragraph that gives the two commands' measured times
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _section(text: str, title: str) -> str:
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, title
    return m.group(1)


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_is_short_and_holds_exactly_the_two_setup_commands():
    lines = README.splitlines()
    assert len(lines) <= 100, len(lines)
    blocks = re.findall(r"^```(\w*)\n(.*?)^```$", README, re.S | re.M)
    assert [(lang, body.strip()) for lang, body in blocks if lang != "python"] == [("bash", c) for c in SETUP]
    assert [lang for lang, _ in blocks].count("python") == 1  # a Python snippet, run by test_doc_code.py
    fresh = _section(README, "On a fresh machine")
    for need in ("Python ≥ 3.11", "gcc", "$CC", "make", "cmake", "clang", ".ci/run"):
        assert need in fresh, need
    after = fresh[fresh.index(SETUP[1]):].split("\n")
    assert any(s.strip().startswith(TIMINGS) for s in after), "the measured times follow the set-up commands"


def test_readme_has_a_line_per_command_linking_to_the_guide():
    from nnstab_sym.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for name in sub.choices:
        line = next((s for s in README.splitlines() if s.startswith(f"- `nnstab {name}`")), None)
        assert line and f"(docs/guide.md#nnstab-{name})" in line, name


def _slugs(md: str) -> set[str]:
    from markdown.extensions.toc import slugify

    return {slugify(re.sub(r"[`*]", "", h), "-") for h in re.findall(r"^#{1,6}\s+(.*)$", md, re.M)}


def test_readme_links_resolve():
    for target in _LINK.findall(README):
        if target.startswith(("http://", "https://")):
            continue
        path, _, anchor = target.partition("#")
        assert (ROOT / path).exists(), target
        if anchor:
            assert anchor in _slugs((ROOT / path).read_text(encoding="utf-8")), target


def test_readme_findings_state_no_numbers_and_link_the_reports():
    finds = _section(README, "What it finds")
    bullets = [b for b in re.split(r"^- ", finds, flags=re.M)[1:]]
    assert 5 <= len(bullets) <= 8
    for b in bullets:
        assert any(t.startswith("verify/") for t in _LINK.findall(b)), b
        prose = _LINK.sub("]", b)
        prose = re.sub(r"\(\d+[a-z]?\)|Theorem 1|Assumption 4|§\d+(\.\d+)*", "", prose)
        assert not re.search(r"\d", prose), f"a number typed by hand: {b}"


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


def test_readme_findings_agree_with_the_committed_reports():
    """What the README says without numbers still follows from the reports (else it is stale)."""
    assert {"em.eq58", "ly.eq66", "nn.eq43b-dims", "t1.assumption4"} <= _audit_ids("Errors in the mathematics")
    camp = _read("verify/campaigns/default/report.md")
    killed, runs = map(int, re.search(r"Kill rate: (\d+)/(\d+)", camp).groups())
    assert killed == runs > 0 and re.search(r"False alarms: 0/\d+", camp)
    assert re.search(r"\| `t1\.54` \|[^\n]*\| sound \| \*\*holds\*\*", camp)
    assert re.search(r"\| `t1\.54-A4` \|[^\n]*\| sound \| \*\*fails\*\*", camp)
    th = _read("verify/theorem1/paper-smooth/report.md")
    assert "vacuous" in th and "(42) K_z > C2 fails" in th
    ratio = {d: float(re.search(r"^Finding: .*ratio (\d+(?:\.\d+)?)", _read(f"verify/designs/{d}/report.md"), re.M)[1])
             for d in ("tracking-figure-eight", "omni-tracking", "tricycle-tracking", "path-figure-eight")}
    assert 0.9 <= ratio["tracking-figure-eight"] < 1, ratio   # barely
    assert all(r < 0.5 for d, r in ratio.items() if d != "tracking-figure-eight"), ratio   # clearly
    for d in ratio:
        rows = _rows(_read(f"verify/designs/{d}/report.md"), "Controllers on the same plant")
        worst = max(rows, key=lambda k: float(rows[k][0]))
        assert worst.startswith("perfect velocity"), (d, worst)
    basin = _read("verify/studies/basin-paper-smooth/report.md")
    ok, n = map(int, re.search(r"\*\*(\d+) of (\d+) runs succeed", basin).groups())
    assert ok == n
    mis = _read("verify/studies/mismatch-paper-smooth/report.md")
    by = _rows(mis, "Success")
    assert by["pd"][1] == "100.0%" and by["nn"][1] != "100.0%"
    failed = re.findall(r"^\| \d+ \| nn \| m = ([\d.]+),[^\n]*\| — \|", mis, re.M)
    assert failed and set(failed) == {"15"}, failed   # the heaviest plant of the grid 5 … 15
    trk = _rows(_read("verify/studies/mismatch-tracking-figure-eight/report.md"), "Success")
    assert trk["nn"][1] == trk["pd"][1]
    bench = _read("verify/bench/bench.md")
    m = re.search(r"speed-up of the generated step over plain NumPy \| ([\d.]+)× \(-O2\), ([\d.]+)×.*?"
                  r"target ≥ (\d+)×", bench)
    assert 1 < max(float(m[1]), float(m[2])) < float(m[3]), m.groups()   # far faster, target missed
    jax = [(float(a), float(b)) for a, b in re.findall(r"batched C \(one thread[^)]*\) / JAX: ([\d.]+)× "
                                                         r"\(target ≥ (\d+)×\)", bench)]
    assert jax and all(a > b for a, b in jax), jax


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


def test_nav_is_by_purpose_and_lists_every_page():
    import yaml

    class _Loader(yaml.SafeLoader):  # mkdocs.yml may hold !!python tags; the nav is plain data
        pass

    _Loader.add_multi_constructor("", lambda loader, tag, node: None)
    nav = yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=_Loader)["nav"]
    sections = {k: v for item in nav for k, v in item.items()}
    assert list(sections) == ["Home", "Tutorials", "How-to", "Reference", "Explanation"]

    def pages(v) -> list[str]:
        return [v] if isinstance(v, str) else [p for item in v for sub in item.values() for p in pages(sub)]

    stories = {f"stories/{p.name}" for p in (ROOT / "docs" / "stories").glob("*.md")}
    assert set(pages(sections["Tutorials"])) == stories
    reference = {"cli.md", "file-formats.md", "python-api.md", "c-api.md", "glossary.md"}
    assert reference <= set(pages(sections["Reference"]))
    assert "findings.md" in pages(sections["Explanation"])
    listed = [p for v in sections.values() for p in pages(v)]
    on_disk = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    assert sorted(listed) == sorted(on_disk), "every page once in the nav"
