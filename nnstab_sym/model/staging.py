"""Named intermediate quantities (e_p, ν_c, σ̂, f̂, τ, …) of a model, kept as symbols.

A model built in stages says ``ep = stages.define("e_p", em.e_p())`` and goes on with the
symbols it gets back, so each quantity of the paper is one node that every later expression
shares (the lowering then computes it once, in C as in NumPy).  ``explicit`` substitutes the
stages back for checks that need the expressions in the state and parameters alone.
"""

from __future__ import annotations

from collections.abc import Iterator

import sympy as sp


class Stages:
    """Named intermediates of the closed loop (e_p, ν_c, e_c, σ̂, f̂, τ, …): each stage is defined once as a
    symbol, so that SymPy and the lowering form it once; :meth:`explicit` substitutes them back."""
    def __init__(self) -> None:
        self._defs: list[tuple[sp.Symbol, sp.Expr]] = []
        self._names: set[str] = set()
        self._explicit: dict[sp.Symbol, sp.Expr] = {}

    def define(self, name: str, value):
        """One stage per entry of value (a Matrix or a scalar); returns symbols of the same shape.
        An entry that is a number or ± a symbol stays as it is (SymPy still sees cos(−θ) = cos θ)."""
        if name in self._names:
            raise ValueError(f"stage '{name}' defined twice")
        self._names.add(name)
        if isinstance(value, sp.MatrixBase):
            return sp.Matrix(value.rows, value.cols,
                             lambda i, j: self._entry(f"_{name}_{i * value.cols + j}", value[i, j]))
        return self._entry(f"_{name}", sp.sympify(value))  # the underscore keeps stage names apart

    def _entry(self, name: str, e: sp.Expr) -> sp.Expr:
        if e.is_Atom or (e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Symbol):
            return e
        s = sp.Symbol(name, real=True)
        self._add(s, e)
        return s

    def _add(self, s: sp.Symbol, e: sp.Expr) -> None:
        self._defs.append((s, e))
        self._explicit[s] = e.xreplace(self._explicit)

    def __iter__(self) -> Iterator[tuple[sp.Symbol, sp.Expr]]:
        return iter(self._defs)

    def __len__(self) -> int:
        return len(self._defs)

    def explicit(self, obj):
        """obj with every stage symbol replaced by its expression in the model's inputs."""
        return obj.xreplace(self._explicit)

    def specialised(self, sub: dict) -> Stages:
        """The same stages with sub (e.g. parameters fixed to numbers) applied to each definition."""
        out = Stages()
        out._names = set(self._names)
        for s, e in self._defs:
            out._add(s, e.xreplace(sub))
        return out
