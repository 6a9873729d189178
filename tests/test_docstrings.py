"""Every public name of the package has a docstring: modules, module-level functions and classes, and the
methods and properties of those classes (names starting with ``_`` are private and skipped, hooks included)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "nnstab_sym"
DEFS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)


def undocumented(source: str, where: str = "<source>") -> list[str]:
    """`where:line name` of each public module-level function or class, and each public method of such a class,
    that has no docstring (and `where:1 <module>` when the module has none)."""
    tree = ast.parse(source)
    out = [] if ast.get_docstring(tree) else [f"{where}:1 <module>"]
    for node in tree.body:
        if not isinstance(node, DEFS) or node.name.startswith("_"):
            continue
        if not ast.get_docstring(node):
            out.append(f"{where}:{node.lineno} {node.name}")
        if isinstance(node, ast.ClassDef):
            out += [f"{where}:{sub.lineno} {node.name}.{sub.name}" for sub in node.body
                    if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)) and not sub.name.startswith("_")
                    and not ast.get_docstring(sub)]
    return out


def test_every_public_name_has_a_docstring():
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 10
    missing = [m for path in modules for m in undocumented(path.read_text(encoding="utf-8"),
                                                             str(path.relative_to(ROOT)))]
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_the_checker_flags_undocumented_public_names():
    source = '''"""A module."""


def documented():
    """Has one."""


def bare():
    return 1


def _private():
    return 2


class Thing:
    """Has one."""

    def method(self):
        return 3

    @property
    def prop(self):
        return 4

    def __repr__(self):
        return "Thing"


class Bare:
    pass
'''
    assert undocumented(source, "m.py") == ["m.py:8 bare", "m.py:19 Thing.method", "m.py:23 Thing.prop",
                                            "m.py:30 Bare"]
    assert undocumented("def f():\n    pass\n", "n.py") == ["n.py:1 <module>", "n.py:1 f"]
