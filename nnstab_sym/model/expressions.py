"""Expressions from users' files, parsed without executing anything.

SymPy's ``parse_expr``/``sympify`` call ``eval``; a design or campaign file is data, so its
expressions are parsed here with Python's ``ast`` and a whitelist: numbers, the names the caller
allows, ``+ - * / **``, unary minus and calls of the functions of :mod:`.function_table`. Anything else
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
from . import function_table

#: the functions an expression may call: name -> (SymPy constructor, arity; −k: k or more arguments), read live from
#: the records of :mod:`nnstab_sym.model.function_table`
FUNCTIONS = function_table.Calls()
CONSTANTS = {"pi": sp.pi}
MAX_LENGTH = 2000  # characters; a longer expression is refused before parsing
MAX_NODES = 500
MAX_POWER = 64  # |numeric exponent|, and of a tower as a whole: (x**64)**64 is x**4096, refused
MAX_DIGITS = 400  # decimal digits of an exact number's numerator or denominator (a double ends near 1e308)
MAX_ROOT_DIGITS = 80  # a root of an exact number with more digits is refused (SymPy factors it: 0.2 s at 300)

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b, ast.MatMult: lambda a, b: a @ b}
#: comparison -> (the expression that must be positive, strict)
_COMPARE = {ast.Gt: (lambda a, b: a - b, True), ast.GtE: (lambda a, b: a - b, False),
            ast.Lt: (lambda a, b: b - a, True), ast.LtE: (lambda a, b: b - a, False)}
Functions = Mapping[str, tuple[object, int]]

def undefined_constant(expr: sp.Expr) -> sp.Expr | None:
    """A part of `expr` without variables that is not a real number (SymPy's zoo for 1/0 and log(0), nan for
    atan2(0, 0) and 0/0, ±oo, or a complex number such as sqrt(-1) = I): the expression is then undefined for every
    value of its variables. None when there is none.

    The one checker of every expression site: :func:`parse` refuses such a part where it appears (design
    references, platform files, the claim language), and the claims of the verification stage are checked with it.
    """
    stack = [expr]
    while stack:
        e = stack.pop()
        if e.is_number:
            if e.has(sp.zoo, sp.nan, sp.oo, -sp.oo) or e.is_extended_real is False:
                return e
            continue
        stack.extend(e.args)
    return None


def undefined_text(e: sp.Expr) -> str:
    """What an undefined constant of :func:`undefined_constant` is, in words."""
    if e.has(sp.zoo):
        return f"it contains {_shown(e)} (SymPy's complex infinity: a division by 0 or log(0))"
    if e.has(sp.nan):
        return f"it contains {_shown(e)} (not a number: 0/0, atan2(0, 0), ...)"
    if e.has(sp.oo, -sp.oo):
        return f"it contains {_shown(e)} (an infinity)"
    return f"it contains {_shown(e)}, which is not a real number (sqrt or log of a negative number, ...)"


def constant_problem(e: sp.Expr) -> str | None:
    """Why the number `e` (an expression without variables) cannot stand in an expression, in words, or None: it
    is undefined (:func:`undefined_constant`), or its value in double precision (what the lowered code computes) is
    not finite, e.g. ``exp(1000)`` or ``(10**60)**6``."""
    bad = undefined_constant(e)
    if bad is not None:
        complex_ = not bad.has(sp.zoo, sp.nan, sp.oo, -sp.oo)
        return f"{'complex, so ' if complex_ else ''}undefined for every value of the variables: {undefined_text(bad)}"
    v = _double(e, {})
    if v is not None and not math.isfinite(v):
        what = "beyond the range of a double (about ±1.8e308)" if math.isinf(v) else "not a real number in doubles"
        return f"a constant ({_shown(e)}) is {what}"
    return None


def _shown(e: sp.Expr, n: int = 60) -> str:
    """`e` as text for a message, shortened (a 400-digit number is not printed whole)."""
    if e.is_Rational and max(_digits(e.p), _digits(e.q)) > 30:
        return f"a number of about {max(_digits(e.p), _digits(e.q))} digits"
    text = sp.sstr(e)
    return text if len(text) <= n else text[:n - 3] + "..."


def _digits(n: int) -> int:
    """Decimal digits of the integer `n` (from its bit length: no string conversion of a huge number)."""
    return max(1, math.ceil(abs(int(n)).bit_length() * math.log10(2)))


def _double(e: sp.Expr, memo: dict) -> float | None:
    """The value of the number `e` computed in doubles like the lowered code (inf on overflow, nan where it is not
    real), or None for a function not known here."""
    if e in memo:
        return memo[e]
    try:
        if e.is_Rational:
            v = e.p / e.q
        elif e in (sp.zoo, sp.nan, sp.I):
            v = math.nan
        elif e in (sp.oo, -sp.oo):
            v = float(e)
        elif e.is_Float or e.is_NumberSymbol:
            v = float(e)
        else:
            args = [_double(a, memo) for a in e.args]
            fn = (math.fsum if e.is_Add else math.prod if e.is_Mul else None)
            if any(a is None for a in args):
                v = None
            elif fn is not None:
                v = fn(args)
            elif e.is_Pow:
                v = math.pow(*args)
            elif e.func in function_table.BY_HEAD:  # the value the lowered (CasADi, C) code computes
                v = float(function_table.double_rule(function_table.BY_HEAD[e.func])(*args))
            else:
                v = None
    except OverflowError:  # int/int, exp, pow beyond a double
        v = math.inf
    except (ValueError, ZeroDivisionError, TypeError):  # log(-1), (-8)**(1/3), 0**-1
        v = math.nan
    memo[e] = v
    return v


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
            if isinstance(node.op, ast.Pow):
                self.check_power(node, left, right)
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
            args = [self.convert(a) for a in node.args]
            if node.func.id in function_table.RECORDS and function_table.RECORDS[node.func.id].root:
                for a in args:
                    self.check_root(node, a)
            return self.apply(node, fn, *args)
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
        if isinstance(out, sp.Expr):
            self.check_value(node, out)
        return out

    def check_power(self, node: ast.AST, base: object, exponent: object) -> None:
        """Refuse, before SymPy computes it, a power that would burn time: a numeric exponent beyond ±MAX_POWER,
        a tower whose exponents multiply beyond it ((x**64)**64), an exact number of more than MAX_DIGITS digits
        ((9**64)**64), a root of a number of more than MAX_ROOT_DIGITS digits."""
        if not (isinstance(exponent, sp.Expr) and exponent.is_Number and isinstance(base, sp.Expr)):
            return
        if abs(exponent) > MAX_POWER:
            raise self.fail(node, f"a numeric exponent beyond ±{MAX_POWER}")
        if base.is_Pow and base.exp.is_Number and abs(base.exp * exponent) > MAX_POWER:
            raise self.fail(node, f"an exponent tower: a power {sp.sstr(base.exp)}·{sp.sstr(exponent)} = "
                                  f"{sp.sstr(base.exp * exponent)} as a whole, beyond ±{MAX_POWER}")
        if base.is_Rational and base != 0:
            digits = max(_digits(base.p), _digits(base.q))
            if digits * abs(exponent) > MAX_DIGITS:
                raise self.fail(node, f"a number of about {int(digits * abs(exponent))} digits (at most "
                                      f"{MAX_DIGITS}; an exponent tower?)")
            if not exponent.is_Integer:
                self.check_root(node, base)

    def check_root(self, node: ast.AST, value: object) -> None:
        """Refuse a root of an exact number of more than MAX_ROOT_DIGITS digits (SymPy would factor it)."""
        if isinstance(value, sp.Expr) and value.is_Rational and \
                max(_digits(value.p), _digits(value.q)) > MAX_ROOT_DIGITS:
            raise self.fail(node, f"a root of a number of more than {MAX_ROOT_DIGITS} digits")

    def check_value(self, node: ast.AST, out: sp.Expr) -> None:
        """Refuse a result that is undefined for every value of the variables (1/0, log(0), sqrt(-1),
        atan2(0, 0)), that holds a constant no double holds, or a power or number beyond the bounds as a whole."""
        parts = [out] if out.is_number else [a for a in out.args if a.is_number]
        for p in parts:
            if p.is_Rational and max(_digits(p.p), _digits(p.q)) > MAX_DIGITS:
                raise self.fail(node, f"a number of more than {MAX_DIGITS} digits")
            problem = constant_problem(p)
            if problem is not None:
                raise self.fail(node, problem)
        if out.is_Pow and out.exp.is_Number and abs(out.exp) > MAX_POWER:
            raise self.fail(node, f"a power {_shown(out.exp)} as a whole (an exponent tower, or a product of "
                                  f"powers), beyond ±{MAX_POWER}")


def _kind(value: object) -> str:
    shape = getattr(value, "shape", None)
    if shape is not None and not isinstance(value, sp.Expr):
        return f"a {shape[0]}×{shape[1]} matrix"
    return "a scalar" if isinstance(value, sp.Expr) else type(value).__name__
