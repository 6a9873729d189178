"""The folders are the stages: no lower stage imports a higher one."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "nnstab_sym"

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


def imports(source: str, module: str, is_package: bool) -> list[str]:
    """The nnstab_sym modules that `source` (the text of `module`) imports, resolved to absolute names."""
    out = []
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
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
