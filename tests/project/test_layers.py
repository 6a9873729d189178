"""The folders are the stages: no lower stage imports a higher one."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "nnstab_sym"

#: floor of each part of the package; a module may import only from its own floor or below.
FLOORS = {"errors": 0, "paths": 0, "output": 0, "progress": 0, "inputs": 0, "limits": 0, "beside": 0, "cache": 0,
          "environment": 0,
          "model": 1, "audit": 2, "simulation": 3, "verification": 4, "codegen": 5, "api": 6, "cli": 7, "__init__": 7,
          "__main__": 7}


def floor(module: str) -> int:
    """Floor of a dotted module name inside nnstab_sym (``nnstab_sym.model.dynamics`` -> 1)."""
    parts = module.split(".")
    assert parts[0] == "nnstab_sym"
    if len(parts) == 1:
        return FLOORS["__init__"]
    return FLOORS[parts[1]]


def _runtime_nodes(tree: ast.AST):
    """Every node of `tree` outside ``if TYPE_CHECKING:`` blocks (those imports never run)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
            yield from (n for child in node.orelse for n in [child, *_runtime_nodes(child)])
            continue
        yield node
        yield from _runtime_nodes(node)


def imports(source: str, module: str, is_package: bool) -> list[str]:
    """The nnstab_sym modules that `source` (the text of `module`) imports at run time (at module level or inside a
    function; not under ``if TYPE_CHECKING:``), resolved to absolute names."""
    out = []
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in _runtime_nodes(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.split(".")[0] == "nnstab_sym"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base[:len(base) - node.level + 1]
                target = ".".join(pkg + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "nnstab_sym":
                continue
            if node.module is None or (node.level and (PKG.parent / target.replace(".", "/")).is_dir()):
                out += [f"{target}.{a.name}" if (PKG.parent / target.replace(".", "/") / f"{a.name}.py").exists()
                        or (PKG.parent / target.replace(".", "/") / a.name).is_dir() else target for a in node.names]
            else:
                out.append(target)
    return out


def upward_imports(source: str, module: str, is_package: bool = False) -> list[str]:
    own = floor(module)
    return [m for m in imports(source, module, is_package) if floor(m) > own]


def modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        is_package = rel.name == "__init__"
        name = ".".join(rel.parts[:-1] if is_package else rel.parts)
        yield name, path, is_package


def test_every_part_of_the_package_has_a_floor():
    for name, _, _ in modules():
        floor(name)


def test_no_lower_stage_imports_a_higher_one():
    bad = {name: up for name, path, pkg in modules() if (up := upward_imports(path.read_text(), name, pkg))}
    assert not bad, f"upward imports: {bad}"


def test_the_layer_check_flags_an_upward_import():
    # mutants: a model module reaching into simulation, the audit into codegen, floor 0 into the model
    assert upward_imports("from ..simulation.closed_loop import build\n", "nnstab_sym.model.lyapunov")
    assert upward_imports("from ..codegen import cbuild\n", "nnstab_sym.audit.checkers")
    assert upward_imports("from .model import symbols\n", "nnstab_sym.errors")
    assert upward_imports("import nnstab_sym.cli\n", "nnstab_sym.simulation.integrate")
    assert not upward_imports("from ..model import lowering\n", "nnstab_sym.simulation.integrate")



def graph(sources: dict[str, tuple[str, bool]]) -> dict[str, set[str]]:
    """module -> the modules of `sources` it imports (a name resolved to the longest module of `sources`)."""
    out = {}
    for name, (source, is_package) in sources.items():
        deps = set()
        for m in imports(source, name, is_package):
            while m not in sources and "." in m:
                m = m.rsplit(".", 1)[0]
            if m in sources and m != name:
                deps.add(m)
        out[name] = deps
    return out


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module of the import graph `g` (Tarjan), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return sorted(out)


def test_no_import_cycles_anywhere():
    # inside a folder too, and a function-level import counts: it is a cycle as soon as both run
    g = graph({name: (path.read_text(), pkg) for name, path, pkg in modules()})
    assert not cycles(g), f"import cycles: {cycles(g)}"


def test_the_cycle_check_flags_a_cycle():
    # mutants: a cycle through a function-level import; one inside a folder; a TYPE_CHECKING import is none
    a = "from .b import y\n"
    b_late = "def f():\n    from .a import x\n    return x\n"
    assert cycles(graph({"nnstab_sym.s.a": (a, False), "nnstab_sym.s.b": (b_late, False)})) == [
        ["nnstab_sym.s.a", "nnstab_sym.s.b"]]
    # `from . import m` of a real folder's module, three long
    x, y, z = "nnstab_sym.codegen.cbuild", "nnstab_sym.codegen.templates", "nnstab_sym.codegen.generate"
    three = {x: ("from .templates import f\n", False), y: ("from . import generate\n", False),
             z: ("from .cbuild import g\n", False), "nnstab_sym.codegen.bench": ("from .cbuild import g\n", False)}
    assert cycles(graph(three)) == [sorted([x, y, z])]
    typing_only = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n"
    assert not cycles(graph({"nnstab_sym.s.a": (a, False), "nnstab_sym.s.b": (typing_only, False)}))


#: what vulture reports but is used: hooks that SymPy, pydantic, argparse and string.Template call by name, an
#: extension point (checkers.register), the function a child process runs by its source text (jax_bench.measure),
#: a writer a test swaps in (output.write_all), a public result
#: field (proof_gaps.KinematicRun.e13_max), the curve kinds a registry holds (references.register); attributes set
#: on other libraries' objects (clarabel settings) are skipped
NOT_DEAD = {"__getattr__", "__dir__", "eval", "fdiff", "_eval_rewrite_as_sin", "_eval_is_real", "nargs", "argindex",
            "e13_max", "_print_Abs", "_print_Max", "_print_Min", "_print_Exp1", "_print_Float", "model_config",
            "_ranges", "delimiter", "error", "register", "measure", "write_all", "lam_",
            "Circle", "Lemniscate", "Line", "Expression", "Waypoints"}


def test_no_dead_code():
    # a definition nothing in the package, its tests, examples or docs hook uses (vulture, the test extra); the
    # issue's 17 (references.BUILTIN, printed.eq23a, control_laws.torque_bar, five figure wrappers, ...) are gone
    vulture = pytest.importorskip("vulture")
    v = vulture.Vulture()
    root = PKG.parent
    v.scavenge([str(PKG), str(root / "tests"), str(root / "examples"), str(root / "docs")])
    dead = [f"{Path(u.filename).relative_to(root)}:{u.first_lineno} {u.typ} {u.name}"
            for u in v.get_unused_code(min_confidence=60)
            if Path(u.filename).is_relative_to(PKG) and u.typ not in ("import", "attribute") and u.name not in NOT_DEAD]
    assert not dead, dead
