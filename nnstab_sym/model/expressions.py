"""Expressions from users' files, parsed without executing anything.

SymPy's ``parse_expr``/``sympify`` call ``eval``; a design or campaign file is data, so its
expressions are parsed here with Python's ``ast`` and a whitelist: numbers, the names the caller
allows, ``+ - * / **``, unary minus and calls of the elementary functions below. Anything else
(attributes, subscripts, lambdas, comprehensions, strings, keywords, ...) is one clear error that
names the offending piece and its column.

:func:`parse_condition` reads a condition as well: ``a > b``, ``a <= b``, ``c1 and c2``, ``c1 or c2``
become the expression that must be positive (``a − b``; ``min``/``max`` of the parts), with the
strictness of the comparison. Callers may add functions (`functions`) and may bind names to values
that are not SymPy expressions (matrices of the claim language): their operators are used, and a
``TypeError``/``ValueError`` they raise (a shape mismatch) is reported with its column.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy as sp

from ..errors import UsageError
from .functions import Sinc

#: the functions an expression may call, with their arity
FUNCTIONS: dict[str, tuple[object, int]] = {
    "sin": (sp.sin, 1), "cos": (sp.cos, 1), "tan": (sp.tan, 1), "exp": (sp.exp, 1), "log": (sp.log, 1),
    "sqrt": (sp.sqrt, 1), "tanh": (sp.tanh, 1), "atan": (sp.atan, 1), "atan2": (sp.atan2, 2), "abs": (sp.Abs, 1),
    "sinh": (sp.sinh, 1), "cosh": (sp.cosh, 1), "min": (sp.Min, -2), "max": (sp.Max, -2),
    "norm": (lambda *a: sp.sqrt(sum(x**2 for x in a)), -1), "sinc": (Sinc, 1),
}  # arity −k: k or more arguments; sinc(x) = sin(x)/x with sinc(0) = 1
CONSTANTS = {"pi": sp.pi}
MAX_LENGTH = 2000  # characters; a longer expression is refused before parsing
MAX_NODES = 500
MAX_POWER = 64  # |numeric exponent|: 9**9**9 would not finish

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b, ast.MatMult: lambda a, b: a @ b}
#: comparison -> (the expression that must be positive, strict)
_COMPARE = {ast.Gt: (lambda a, b: a - b, True), ast.GtE: (lambda a, b: a - b, False),
            ast.Lt: (lambda a, b: b - a, True), ast.LtE: (lambda a, b: b - a, False)}
Functions = Mapping[str, tuple[object, int]]


def parse(text: object, names: Mapping[str, object], where: str = "expression",
          functions: Functions | None = None) -> sp.Expr:
    """The SymPy expression of `text` over the symbols `names` (name -> SymPy object).

    Numbers are kept exact (``0.5`` becomes 1/2 as a Rational). Raises :class:`UsageError` with
    `where` and the column for anything that is not a plain arithmetic expression. `functions`
    adds callables (name -> (callable, arity)) to :data:`FUNCTIONS`.
    """
    tree = _tree(text, where)
    if not isinstance(tree, ast.AST):
        return tree
    return _Converter(names, where, functions, logic=False).convert(tree.body)


def parse_condition(text: object, names: Mapping[str, object], where: str = "condition",
                    functions: Functions | None = None) -> tuple[sp.Expr, bool | None]:
    """A condition as (expression that must be > 0, strict): ``a > b`` gives (a − b, True), ``a >= b``
    (a − b, False), ``c1 and c2`` the min of the parts, ``c1 or c2`` their max (strict only if every
    part is); a plain expression e gives (e, None), for the caller's default."""
    tree = _tree(text, where)
    if not isinstance(tree, ast.AST):
        return tree, None
    conv = _Converter(names, where, functions, logic=True)
    return conv.condition(tree.body)


def _tree(text: object, where: str) -> ast.Expression | sp.Expr:
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise UsageError(f"{where} must be a string or a number, got {type(text).__name__}")
    if not isinstance(text, str):
        if not math.isfinite(text):
            raise UsageError(f"{where}: {text!r} is not a finite number")
        return sp.nsimplify(text, rational=True)
    if len(text) > MAX_LENGTH:
        raise UsageError(f"{where}: expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise UsageError(f"{where}: not an expression: {text!r} (column {exc.offset})") from None
    if sum(1 for _ in ast.walk(tree)) > MAX_NODES:
        raise UsageError(f"{where}: expression too large (more than {MAX_NODES} nodes)")
    return tree


def _fail(node: ast.AST, where: str, what: str) -> UsageError:
    return UsageError(f"{where}: {what} at column {getattr(node, 'col_offset', 0) + 1}")


class _Converter:
    def __init__(self, names: Mapping[str, object], where: str, functions: Functions | None, logic: bool):
        self.names, self.where, self.logic = names, where, logic
        self.functions = {**FUNCTIONS, **(functions or {})}

    def fail(self, node: ast.AST, what: str) -> UsageError:
        return _fail(node, self.where, what)

    def condition(self, node: ast.AST) -> tuple[sp.Expr, bool | None]:
        if isinstance(node, ast.BoolOp):
            parts = [self.condition(v) for v in node.values]
            exprs = [self.scalar(node, e) for e, _ in parts]
            kinds = {s for _, s in parts if s is not None}
            if len(kinds) > 1:
                raise self.fail(node, "and/or mixes strict (>, <) and non-strict (>=, <=) comparisons")
            strict = kinds.pop() if kinds else None
            return (sp.Min(*exprs) if isinstance(node.op, ast.And) else sp.Max(*exprs)), strict
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1 or type(node.ops[0]) not in _COMPARE:
                raise self.fail(node, "a comparison must be one of a > b, a >= b, a < b, a <= b")
            fn, strict = _COMPARE[type(node.ops[0])]
            a, b = self.convert(node.left), self.convert(node.comparators[0])
            return self.scalar(node, fn(a, b)), strict
        return self.scalar(node, self.convert(node)), None

    def scalar(self, node: ast.AST, value: object) -> sp.Expr:
        if not isinstance(value, sp.Expr):
            raise self.fail(node, f"a condition needs a scalar, got {_kind(value)}")
        return value

    def convert(self, node: ast.AST):
        names = self.names
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise self.fail(node, f"{type(node.value).__name__} is not allowed")
            if isinstance(node.value, float) and not math.isfinite(node.value):  # 1e999 is inf, not a symbol
                raise self.fail(node, "a number too large to be finite (e.g. 1e999)")
            return sp.Integer(node.value) if isinstance(node.value, int) else sp.nsimplify(repr(node.value))
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            known = ", ".join(sorted(set(names) | set(CONSTANTS)))
            raise self.fail(node, f"unknown name {node.id!r} (known: {known})")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            left, right = self.convert(node.left), self.convert(node.right)
            if isinstance(node.op, ast.Pow) and isinstance(right, sp.Expr) and right.is_Number \
                    and abs(right) > MAX_POWER:
                raise self.fail(node, f"a numeric exponent beyond ±{MAX_POWER}")
            return self.apply(node, _BINOPS[type(node.op)], left, right)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = self.convert(node.operand)
            return self.apply(node, (lambda x: -x) if isinstance(node.op, ast.USub) else (lambda x: x), v)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                raise self.fail(node, f"only a function name may be called, not a {type(node.func).__name__}")
            if node.func.id not in self.functions:
                raise self.fail(node, f"unknown function {node.func.id!r} (known: {', '.join(sorted(self.functions))})")
            if node.keywords:
                raise self.fail(node, "keyword arguments are not allowed")
            fn, arity = self.functions[node.func.id]
            n = len(node.args)
            if (arity >= 0 and n != arity) or (arity < 0 and n < -arity):
                want = f"{arity}" if arity >= 0 else f"at least {-arity}"
                raise self.fail(node, f"{node.func.id} takes {want} argument(s), got {n}")
            return self.apply(node, fn, *(self.convert(a) for a in node.args))
        if self.logic and isinstance(node, ast.Compare | ast.BoolOp):
            raise self.fail(node, "a comparison or and/or is allowed only at the top of a condition")
        raise self.fail(node, f"{type(node).__name__} is not allowed in an expression")

    def apply(self, node: ast.AST, fn, *args):
        try:
            out = fn(*args)
        except UsageError as exc:
            raise self.fail(node, str(exc)) from None
        except (TypeError, ValueError, ArithmeticError, AttributeError) as exc:
            kinds = ", ".join(_kind(a) for a in args)
            raise self.fail(node, f"cannot apply this to {kinds} ({type(exc).__name__})") from None
        if out is NotImplemented:
            raise self.fail(node, "unsupported operands")
        return out


def _kind(value: object) -> str:
    shape = getattr(value, "shape", None)
    if shape is not None and not isinstance(value, sp.Expr):
        return f"a {shape[0]}×{shape[1]} matrix"
    return "a scalar" if isinstance(value, sp.Expr) else type(value).__name__
