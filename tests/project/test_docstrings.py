"""Every public name of the package has a docstring: modules, module-level functions and classes, and the
methods and properties of those classes (names starting with ``_`` are private and skipped, hooks included)."""

from __future__ import annotations

import ast
import inspect
import re
import textwrap
import warnings
from pathlib import Path

from numpydoc.docscrape import NumpyDocString

ROOT = Path(__file__).resolve().parents[2]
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


# --- numpydoc sections of the public API ------------------------------------------------------------------
# The scope, as python-control's docstring test has it: every callable of ``nnstab_sym.__all__`` (a class: its
# constructor's arguments), the public methods and properties of its classes, and the public functions of
# ``nnstab_sym.cache``. Each docstring is parsed by numpydoc's docscrape; an argument of the signature missing
# from ``Parameters``, a name in ``Parameters`` that is no argument, or a function returning something with no
# ``Returns`` (``Yields`` for a generator) fails.

ROLES = re.compile(r":(class|func|meth|mod|attr|data|obj|exc):`")  # Sphinx roles: raw text in mkdocstrings' HTML


def _returns_value(fn) -> bool:
    """Whether a function returns something: by its annotation, else by a ``return <value>`` in its body."""
    ann = inspect.signature(fn).return_annotation
    if ann is not inspect.Signature.empty:
        return ann not in (None, "None", "NoReturn")
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError):
        return False
    top = tree.body[0]
    nested = {id(n) for sub in ast.walk(top) if sub is not top and isinstance(sub, DEFS) for n in ast.walk(sub)}
    return any(isinstance(n, ast.Return) and n.value is not None and id(n) not in nested for n in ast.walk(top))


def _arguments(fn, skip_first: bool) -> list[str]:
    params = list(inspect.signature(fn).parameters.values())
    if skip_first:
        params = params[1:]
    return [p.name for p in params]


def _named(entries) -> set[str]:
    """The names of a section's entries; ``a, b : float`` names two, ``**values`` names ``values``."""
    return {n.strip().lstrip("*") for e in entries for n in e.name.split(",") if n.strip()}


def doc_problems(obj, where: str, *, method: bool = False, is_class: bool = False) -> list[str]:
    """What is wrong with the numpydoc docstring of a function, method, property or (``is_class``) class."""
    doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)
    if not doc:
        return [f"{where}: no docstring"]
    out = [f"{where}: Sphinx role {m.group(0)}" for m in ROLES.finditer(doc)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parsed = NumpyDocString(doc)
    out += [f"{where}: numpydoc: {w.message}" for w in caught]
    if not parsed["Summary"]:
        out.append(f"{where}: no summary line")
    if isinstance(obj, property):
        return out
    fn = obj.__func__ if isinstance(obj, staticmethod | classmethod) else obj
    if is_class:
        args = [n for n in _arguments(obj, False)]
        documented = _named(parsed["Parameters"]) | _named(parsed["Attributes"])
        out += [f"{where}: argument {a!r} not in Parameters or Attributes" for a in args if a not in documented]
        out += [f"{where}: Parameters names {n!r}, which is no argument" for n in sorted(_named(parsed["Parameters"]))
                if n not in args]
        return out
    args = _arguments(fn, skip_first=method and not isinstance(obj, staticmethod))
    named = _named(parsed["Parameters"])
    out += [f"{where}: argument {a!r} not in Parameters" for a in args if a not in named]
    out += [f"{where}: Parameters names {n!r}, which is no argument" for n in sorted(named) if n not in args]
    if _returns_value(fn) and not (parsed["Returns"] or parsed["Yields"]):
        out.append(f"{where}: returns a value, but has no Returns section")
    return out


def _public_members(cls) -> list[tuple[str, object]]:
    return [(name, v) for name, v in vars(cls).items() if not name.startswith("_")
            and (inspect.isfunction(v) or isinstance(v, property | staticmethod | classmethod))]


def api_objects() -> list[tuple[str, object, dict]]:
    """(where, object, how to check it) for every name of the docstring test's scope."""
    import nnstab_sym
    from nnstab_sym import cache

    out, seen = [], set()
    for name in nnstab_sym._API:
        obj = getattr(nnstab_sym, name)
        if id(obj) in seen:  # an alias is checked once
            continue
        seen.add(id(obj))
        if inspect.isclass(obj):
            out.append((name, obj, {"is_class": True}))
            out += [(f"{name}.{m}", v, {"method": True}) for m, v in _public_members(obj)]
        else:
            out.append((name, obj, {}))
    out += [(f"cache.{name}", v, {}) for name, v in vars(cache).items() if not name.startswith("_")
            and callable(v) and not inspect.isclass(v) and getattr(v, "__module__", "") == cache.__name__]
    return out


def test_every_public_function_has_numpydoc_parameters_and_returns():
    objs = api_objects()
    assert len(objs) > 80, len(objs)
    problems = [p for where, obj, how in objs for p in doc_problems(obj, where, **how)]
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


def test_the_numpydoc_checker_flags_each_kind_of_gap():
    def good(a: int, *, b: float = 1.0, **extra: float) -> int:
        """Add.

        Parameters
        ----------
        a : int
            One.
        b : float
            Two, m.
        **extra : float
            More.

        Returns
        -------
        int
            The sum.
        """
        return a

    def mutant(a: int, c: int, *, b: float = 1.0, **extra: float) -> int:  # c added, not documented
        return a

    mutant.__doc__ = good.__doc__
    assert doc_problems(good, "good") == []
    assert doc_problems(mutant, "mutant") == ["mutant: argument 'c' not in Parameters"]

    def stale(a: int) -> None:
        """Stale.

        Parameters
        ----------
        a, z : int
            One and a removed one.
        """

    assert doc_problems(stale, "stale") == ["stale: Parameters names 'z', which is no argument"]

    def silent(a):
        """Silent, see :func:`good`.

        Parameters
        ----------
        a : int
            One.
        """
        return a + 1

    assert doc_problems(silent, "silent") == ["silent: Sphinx role :func:`",
                                              "silent: returns a value, but has no Returns section"]
