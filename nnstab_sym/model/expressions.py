"""Expressions from users' files, parsed without executing anything.

SymPy's ``parse_expr``/``sympify`` call ``eval``; a design or campaign file is data, so its
expressions are parsed here with Python's ``ast`` and a whitelist: numbers, the names the caller
allows, ``+ - * / **``, unary minus and calls of the elementary functions below. Anything else
(attributes, subscripts, lambdas, comprehensions, strings, keywords, ...) is one clear error that
names the offending piece and its column.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping

import sympy as sp

from ..errors import UsageError

#: the functions an expression may call, with their arity
FUNCTIONS: dict[str, tuple[object, int]] = {
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1), "exp": (sp.exp, 1), "log": (sp.log, 1),
    "sqrt": (sp.sqrt, 1), "tanh": (sp.tanh, 1), "atan": (sp.atan, 1), "atan2": (sp.atan2, 2), "abs": (sp.Abs, 1),
    "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1),
}
CONSTANTS = {"pi": sp.pi}
MAX_LENGTH = 2000  # characters; a longer expression is refused before parsing
MAX_NODES = 500
MAX_POWER = 64  # |numeric exponent|: 9**9**9 would not finish

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b}


def parse(text: object, names: Mapping[str, sp.Expr], where: str = "expression") -> sp.Expr:
    """The SymPy expression of `text` over the symbols `names` (name -> SymPy object).

    Numbers are kept exact (``0.5`` becomes 1/2 as a Rational). Raises :class:`UsageError` with
    `where` and the column for anything that is not a plain arithmetic expression.
    """
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise UsageError(f"{where} must be a string or a number, got {type(text).__name__}")
    if not isinstance(text, str):
        return sp.nsimplify(text, rational=True)
    if len(text) > MAX_LENGTH:
        raise UsageError(f"{where}: expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise UsageError(f"{where}: not an expression: {text!r} (column {exc.offset})") from None
    if sum(1 for _ in ast.walk(tree)) > MAX_NODES:
        raise UsageError(f"{where}: expression too large (more than {MAX_NODES} nodes)")
    return _convert(tree.body, names, where)


def _fail(node: ast.AST, where: str, what: str) -> UsageError:
    return UsageError(f"{where}: {what} at column {getattr(node, 'col_offset', 0) + 1}")


def _convert(node: ast.AST, names: Mapping[str, sp.Expr], where: str) -> sp.Expr:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise _fail(node, where, f"{type(node.value).__name__} is not allowed")
        return sp.Integer(node.value) if isinstance(node.value, int) else sp.nsimplify(repr(node.value))
    if isinstance(node, ast.Name):
        if node.id in names:
            return names[node.id]
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        known = ", ".join(sorted(set(names) | set(CONSTANTS)))
        raise _fail(node, where, f"unknown name {node.id!r} (known: {known})")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        left, right = _convert(node.left, names, where), _convert(node.right, names, where)
        if isinstance(node.op, ast.Pow) and right.is_Number and abs(right) > MAX_POWER:
            raise _fail(node, where, f"a numeric exponent beyond ±{MAX_POWER}")
        return _BINOPS[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        v = _convert(node.operand, names, where)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            shown = node.func.id if isinstance(node.func, ast.Name) else type(node.func).__name__
            raise _fail(node, where, f"unknown function {shown!r} (known: {', '.join(sorted(FUNCTIONS))})")
        if node.keywords:
            raise _fail(node, where, "keyword arguments are not allowed")
        fn, arity = FUNCTIONS[node.func.id]
        if len(node.args) != arity:
            raise _fail(node, where, f"{node.func.id} takes {arity} argument(s), got {len(node.args)}")
        return fn(*(_convert(a, names, where) for a in node.args))
    raise _fail(node, where, f"{type(node).__name__} is not allowed in an expression")
