"""No code branches on a platform's name outside the platform definitions: it reads the platform's declaration
(``Platform.paper_base``) or the loop's shape (``closed_loop.loop_shape``) instead."""

from __future__ import annotations

import ast
from pathlib import Path

from nnstab_sym.model.platforms import BUILTIN

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "nnstab_sym"
#: where the built-in platforms are declared: the one place that may test a name
DEFINITIONS = "nnstab_sym/model/platforms.py"
#: names that hold a built-in platform's name (a comparison with them is a comparison with the name)
NAME_CONSTANTS = {"PAPER_PLATFORM"}
#: the comparisons allowed elsewhere (file -> (how many, why)); anything else found is an error
ALLOWED = {
    "nnstab_sym/audit/derivation.py": (3, "the audit is about the paper's printed equations: it checks them, prints "
                                          "their sections and lists first the platform the paper is about"),
    "nnstab_sym/api.py": (1, "api.derive runs that audit for the paper's platform, named as run_derivation names it"),
}


def _is_name(node: ast.AST) -> bool:
    """A built-in platform's name: the literal, a constant holding one, or a tuple/list/set with one."""
    if isinstance(node, ast.Constant):
        return node.value in BUILTIN
    if isinstance(node, ast.Name | ast.Attribute):
        return (node.id if isinstance(node, ast.Name) else node.attr) in NAME_CONSTANTS
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return any(_is_name(e) for e in node.elts)
    return False


def name_comparisons(source: str) -> list[int]:
    """The lines of `source` where a value is compared (==, !=, in, not in, is) with a built-in platform's name,
    or a ``match`` has a case of one."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare) and any(_is_name(o) for o in (node.left, *node.comparators)):
            lines.append(node.lineno)
        elif isinstance(node, ast.MatchValue) and _is_name(node.value):
            lines.append(node.lineno)
    return sorted(lines)


def test_the_scan_finds_a_name_comparison():
    assert name_comparisons('if sc.platform != "diffdrive":\n    pass\n') == [1]
    assert name_comparisons('x = 1 + (p == "omni")\ny = p in ("a", "tricycle")\nz = n == PAPER_PLATFORM\n') == [1, 2, 3]
    assert name_comparisons('match p:\n    case "diffdrive":\n        pass\n') == [2]
    assert name_comparisons('get_platform("diffdrive")\nBUILTIN = {"diffdrive": f}\nplatform: str = "diffdrive"\n') \
        == []


def test_no_platform_name_branches_outside_the_platform_definitions():
    found = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(ROOT).as_posix()
        if rel != DEFINITIONS and (lines := name_comparisons(p.read_text(encoding="utf-8"))):
            found[rel] = lines
    unexpected = {f: lines for f, lines in found.items() if len(lines) != ALLOWED.get(f, (0, ""))[0]}
    assert not unexpected, ("compare the platform's declaration (Platform.paper_base) or the loop's shape "
                            f"(closed_loop.loop_shape), not its name: {unexpected}")
