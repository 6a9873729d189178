"""The one lowering from SymPy to CasADi SX, keeping shared subexpressions.

``program`` turns the outputs and the named stages they are written in (``staging``) into a
straight-line program: one ``sympy.cse`` over both, in dependency order.  Each node is then
lowered once (memoised on the SymPy node), so a subexpression used n times is one SX node used
n times.  A plain tree walk re-lowers every occurrence (see ``lower_naive``, kept for the
instruction-count guard in the tests).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from graphlib import TopologicalSorter

import casadi as ca
import sympy as sp

from . import function_table
from .functions import Sinc, SincD, SincDD

SINC_SWITCH = 1e-3  # below: Taylor polynomial (error < 1e-17), above: the quotient


# sin x / x and its derivatives: (series near 0, quotient with the denominator guarded), both
# in x, xs = (1 if |x| small else x), s = sin x, c = cos x.  The C code evaluates both
# branches: the guard keeps 0/0 out of the unselected one (and out of derivatives); s, c are
# the very sin x, cos x nodes the rest of the model uses, so no trigonometric call is repeated.
SINC_FAMILY = {
    Sinc: (lambda x: 1 - x**2 / 6 + x**4 / 120, lambda x, xs, s, c: s / xs),
    SincD: (lambda x: -x / 3 + x**3 / 30, lambda x, xs, s, c: (x * c - s) / xs**2),
    SincDD: (lambda x: -1.0 / 3 + x**2 / 10, lambda x, xs, s, c: ((2 - x**2) * s - 2 * x * c) / xs**3),
}


#: heads of the model's own expressions that the expression language does not offer (its functions' rules are their
#: records', :mod:`.function_table`)
MODEL_ONLY = {sp.sign: ca.sign, sp.asin: ca.asin, sp.acos: ca.acos}


def _negative(term: sp.Basic) -> bool:
    c = term.as_coeff_Mul()[0]
    return c.is_Number and c.is_negative


def _balanced(items: list, op):
    """items combined pairwise as a balanced tree: the same count of operations as a left
    fold, with a dependency chain of log2(n) instead of n (a sum of 92 squares, Vᵀx)."""
    while len(items) > 1:
        items = [op(items[i], items[i + 1]) if i + 1 < len(items) else items[i] for i in range(0, len(items), 2)]
    return items[0]


class LoweringError(TypeError):
    """A SymPy construct that the lowering to CasADi does not support (a bug of ours, or an unsupported user
    expression)."""
    pass


class _Lowerer:
    def __init__(self, env: Mapping[sp.Symbol, ca.SX], memo: bool = True):
        self.env = dict(env)
        self.memo: dict[sp.Basic, ca.SX] | None = {} if memo else None
        self.guards: dict[sp.Basic, tuple[ca.SX, ca.SX]] = {}

    def _guard(self, arg: sp.Basic) -> tuple[ca.SX, ca.SX]:
        """|x| < SINC_SWITCH and xs of SINC_FAMILY, once per argument (Sinc, SincD of θ share them)."""
        if arg not in self.guards:
            x = self(arg)
            small = ca.fabs(x) < SINC_SWITCH
            self.guards[arg] = small, ca.if_else(small, 1.0, x)
        return self.guards[arg]

    def sinc_family(self, f: type, arg: sp.Basic) -> ca.SX:
        """Sinc, SincD or SincDD of `arg`: the series near 0, the guarded quotient elsewhere (:data:`SINC_FAMILY`),
        on the very sin, cos nodes of `arg` the rest of the model uses."""
        x, (small, xs) = self(arg), self._guard(arg)
        series, quotient = SINC_FAMILY[f]
        return ca.if_else(small, series(x), quotient(x, xs, self(sp.sin(arg)), self(sp.cos(arg))))

    def record(self, rec: function_table.Function, e: sp.Basic) -> ca.SX:
        """`e`, whose head is the function `rec`'s, by `rec`'s CasADi rule: a string names a CasADi function of the
        lowered arguments (an n-ary head folded pairwise, left to right); a callable gets this lowerer (SymPy ->
        the one shared SX node) and the SymPy arguments."""
        if not isinstance(rec.casadi, str):
            return rec.casadi(self, *e.args)
        fn = getattr(ca, rec.casadi)
        args = [self(a) for a in e.args]
        if rec.arity >= 0:
            return fn(*args)
        out = args[0]
        for a in args[1:]:
            out = fn(out, a)
        return out

    def __call__(self, e: sp.Basic) -> ca.SX:
        if self.memo is not None and e in self.memo:
            return self.memo[e]
        out = self._lower(e)
        if self.memo is not None:
            self.memo[e] = out
        return out

    def _lower(self, e):
        if isinstance(e, sp.Symbol):
            try:
                return self.env[e]
            except KeyError:
                raise LoweringError(f"no CasADi input for symbol {e}") from None
        if e.is_Number or e in (sp.pi, sp.E):
            return ca.SX(float(e))
        if e is sp.true:
            return ca.SX(1.0)
        if e is sp.false:
            return ca.SX(0.0)
        f = e.func
        rec = function_table.BY_HEAD.get(f)
        if rec is not None:
            return self.record(rec, e)
        if f in MODEL_ONLY:
            return MODEL_ONLY[f](self(e.args[0]))
        if f in SINC_FAMILY:
            return self.sinc_family(f, e.args[0])
        if isinstance(e, sp.Add):  # a − b·c, not a + (−b)·c: terms with a negative coefficient are subtracted
            plus = [self(a) for a in e.args if not _negative(a)]
            minus = [self(-a) for a in e.args if _negative(a)]
            if not plus:
                return -_balanced(minus, lambda a, b: a + b)
            out = _balanced(plus, lambda a, b: a + b)
            return out - _balanced(minus, lambda a, b: a + b) if minus else out
        if isinstance(e, sp.Mul):
            return _balanced([self(a) for a in e.args], lambda a, b: a * b)
        if isinstance(e, sp.Pow):
            base, ex = e.args
            b = self(base)
            if ex == sp.S.Half:
                return ca.sqrt(b)
            if ex == -1:
                return 1 / b
            if ex.is_Integer and 0 < int(ex) <= 4:
                out = b
                for _ in range(int(ex) - 1):
                    out = out * b
                return out
            if ex.is_Integer and -4 <= int(ex) < 0:
                out = b
                for _ in range(-int(ex) - 1):
                    out = out * b
                return 1 / out
            return b ** self(ex) if not ex.is_Number else b ** float(ex)
        if isinstance(e, sp.Piecewise):
            out = None
            for expr, cond in reversed(e.args):
                val = self(expr)
                out = val if out is None else ca.if_else(self(cond), val, out)
            return out
        rel = {sp.GreaterThan: ca.ge, sp.StrictGreaterThan: ca.gt, sp.LessThan: ca.le,
               sp.StrictLessThan: ca.lt}
        for cls, op in rel.items():
            if isinstance(e, cls):
                return op(self(e.lhs), self(e.rhs))
        if isinstance(e, sp.And):
            return ca.logic_and(*[self(a) for a in e.args[:2]]) if len(e.args) == 2 else \
                ca.logic_and(self(e.args[0]), self(sp.And(*e.args[1:])))
        raise LoweringError(f"cannot lower {f.__name__}: {sp.sstr(e)[:80]}")


def _flat(exprs: Sequence) -> tuple[list[sp.Basic], list[tuple[int, int]]]:
    flat, shapes = [], []
    for x in exprs:
        m = sp.Matrix(x) if isinstance(x, sp.MatrixBase) else sp.Matrix([[x]])
        shapes.append(m.shape)
        flat.extend(list(m))
    return flat, shapes


def _unflat(values: list[ca.SX], shapes) -> list[ca.SX]:
    out, i = [], 0
    for r, c in shapes:
        block = values[i:i + r * c]
        i += r * c
        out.append(ca.reshape(ca.vertcat(*block), c, r).T if block else ca.SX(r, c))
    return out


Stage = tuple[sp.Symbol, sp.Basic]


def program(exprs: Sequence[sp.Basic], stages: Iterable[Stage] = ()) -> tuple[list[Stage], list[sp.Basic]]:
    """A straight-line program for exprs: the stages they need and the common subexpressions
    (one ``sympy.cse`` over both), in dependency order, and exprs in terms of them.  It has the
    signature of lambdify's ``cse`` argument, so NumPy evaluates the same program as CasADi."""
    defs = dict(stages)
    needed, todo = set(), [s for e in exprs for s in e.free_symbols if s in defs]
    while todo:
        s = todo.pop()
        if s not in needed:
            needed.add(s)
            todo.extend(d for d in defs[s].free_symbols if d in defs)
    keep = [(s, e) for s, e in defs.items() if s in needed]
    replacements, reduced = sp.cse([e for _, e in keep] + list(exprs), symbols=sp.numbered_symbols("_cse"),
                                   order="none")
    assignments = dict(replacements) | {s: e for (s, _), e in zip(keep, reduced, strict=False)}
    graph = {s: sorted((d for d in e.free_symbols if d in assignments), key=str) for s, e in assignments.items()}
    return [(s, assignments[s]) for s in TopologicalSorter(graph).static_order()], reduced[len(keep):]


def lower(exprs: Sequence, env: Mapping[sp.Symbol, ca.SX], stages: Iterable[Stage] = ()) -> list[ca.SX]:
    """Lower SymPy expressions/matrices (in terms of env and of stages) to SX, with CSE and one
    SX node per SymPy node."""
    flat, shapes = _flat(exprs)
    assignments, reduced = program(flat, stages)
    low = _Lowerer(env)
    for sym, sub in assignments:
        low.env[sym] = low(sub)
    return _unflat([low(e) for e in reduced], shapes)


def lower_naive(exprs: Sequence, env: Mapping[sp.Symbol, ca.SX]) -> list[ca.SX]:
    """A plain tree walk without CSE or memoisation, of explicit expressions (for comparison only)."""
    flat, shapes = _flat(exprs)
    low = _Lowerer(env, memo=False)
    return _unflat([low(e) for e in flat], shapes)


def function(name: str, inputs: Sequence[tuple[str, Sequence[sp.Symbol]]],
             outputs: Sequence[tuple[str, object]], stages: Iterable[Stage] = ()) -> ca.Function:
    """A named CasADi Function from SymPy: inputs are (name, symbols), outputs (name, expr),
    stages the named intermediates (symbol, expression) the outputs are written in."""
    env, ins = _inputs(inputs)
    outs = lower([o for _, o in outputs], env, stages)
    return ca.Function(name, ins, outs, [n for n, _ in inputs], [n for n, _ in outputs])


def function_naive(name: str, inputs: Sequence[tuple[str, Sequence[sp.Symbol]]],
                   outputs: Sequence[tuple[str, object]]) -> ca.Function:
    """The same from explicit expressions by a plain tree walk (the instruction-count guard)."""
    env, ins = _inputs(inputs)
    outs = lower_naive([o for _, o in outputs], env)
    return ca.Function(name, ins, outs, [n for n, _ in inputs], [n for n, _ in outputs])


def _inputs(inputs):
    env, ins = {}, []
    for nm, syms in inputs:
        v = ca.SX.sym(nm, len(syms))
        ins.append(v)
        env.update({s: v[i] for i, s in enumerate(syms)})
    return env, ins
