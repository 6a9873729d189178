"""Every ```python block of the docs runs: the blocks of one page in order, in one namespace (like a session), from
a scratch folder that sees the repository's verify/, examples/ and generated/. A block that is a snippet of an
example script (``--8<-- "examples/x.py"``) is that script, which tests/project/test_examples.py runs; a block
preceded by
``<!-- no-run: REASON -->`` is skipped for the reason it states (none is, today)."""

from __future__ import annotations

import re
import traceback
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted([*DOCS.glob("*.md"), *(DOCS / "stories").glob("*.md")])]  # the front page too
_BLOCK = re.compile(r"^(?:<!-- no-run: (?P<reason>[^>]*?) -->\n)?```python[ \t]*\n(?P<body>.*?)^```[ \t]*$",
                    re.S | re.M)
_SNIPPET = re.compile(r'^--8<-- "([^"]+)"$')


def python_blocks(text: str) -> list[dict]:
    """The ```python blocks of a page: line of the fence, body, the snippet it includes (or None), the no-run
    reason (or None)."""
    out = []
    for m in _BLOCK.finditer(text):
        body = m.group("body")
        snip = _SNIPPET.match(body.strip())
        line = text.count("\n", 0, m.start("body"))  # the fence's line, 1-based
        out.append({"line": line, "body": body, "snippet": snip.group(1) if snip and body.strip().count("\n") == 0
                    else None, "reason": m.group("reason")})
    return out


def run_blocks(text: str, where: str) -> list[str]:
    """Run a page's blocks in order in one namespace; what failed, as ``where:line`` and the error."""
    failures, namespace = [], {"__name__": "__docs__"}
    for b in python_blocks(text):
        if b["reason"] is not None:
            if not b["reason"].strip():
                failures.append(f"{where}:{b['line']}: a no-run block must state its reason")
            continue
        if b["snippet"] is not None:
            path = ROOT / b["snippet"]
            if not (path.parent == ROOT / "examples" and path.suffix == ".py" and path.is_file()):
                failures.append(f"{where}:{b['line']}: snippet {b['snippet']} is no script of examples/ "
                                "(those run in tests/project/test_examples.py)")
            continue
        name = f"{where}:{b['line']}"
        try:
            exec(compile(b["body"], name, "exec"), namespace)  # noqa: S102 - the docs' own code
        except Exception as exc:  # noqa: BLE001 - reported with the page, the block and its line
            mine = [f.lineno for f in traceback.extract_tb(exc.__traceback__) if f.filename == name]
            line = b["line"] + mine[-1] if mine else b["line"]
            failures.append(f"{where}:{line}: {type(exc).__name__}: {exc}")
    return failures


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working folder for the blocks: the repository's data folders linked in, anything written stays here."""
    for name in ("verify", "examples", "generated"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_docs_have_python_blocks():
    blocks = [b for p in PAGES for b in python_blocks(p.read_text(encoding="utf-8"))]
    assert sum(b["snippet"] is None for b in blocks) >= 1 and sum(b["snippet"] is not None for b in blocks) >= 4


@pytest.mark.parametrize("page", [p.relative_to(ROOT).as_posix() for p in PAGES
                                  if "```python" in p.read_text(encoding="utf-8")])
def test_every_python_block_of_the_docs_runs(page, scratch):
    failures = run_blocks((ROOT / page).read_text(encoding="utf-8"), page)
    assert not failures, "\n".join(failures)


def test_the_block_runner_reports_a_broken_block(scratch):
    page = """# A page

```python
x = 1 + 1
```

Text.

```python
assert x == 2
y = undefined_name
```

<!-- no-run: needs a robot -->
```python
raise SystemExit("never run")
```

<!-- no-run:  -->
```python
pass
```

```python
--8<-- "examples/own_claim.py"
```

```python
--8<-- "README.md"
```
"""
    blocks = python_blocks(page)
    assert [b["line"] for b in blocks] == [3, 9, 15, 20, 24, 28]
    assert [b["reason"] for b in blocks] == [None, None, "needs a robot", "", None, None]
    failures = run_blocks(page, "page.md")
    assert len(failures) == 3, failures
    assert failures[0] == "page.md:11: NameError: name 'undefined_name' is not defined"  # the line in the page
    assert failures[1] == "page.md:20: a no-run block must state its reason"
    assert failures[2].startswith("page.md:28: snippet README.md is no script")
