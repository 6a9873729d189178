"""lambdify_numpy is sympy.lambdify(..., modules=[functions, "numpy"]) without importing NumPy's subpackages: the same
generated code, every name it uses bound to the same object."""

from __future__ import annotations

import importlib.util
import inspect
import types

import numpy as np
import sympy as sp

from nnstab_sym.model.functions import NUMPY_FUNCS, Sinc, SincD, SincDD
from nnstab_sym.verification import soundness_corpus
from nnstab_sym.verification.numpy_lambdify import lambdify_numpy, numpy_namespace

x, y = sp.symbols("x y", real=True)


def _names(code: types.CodeType) -> set[str]:
    out = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            out |= _names(c)
    return out


def _same(args, exprs, functions=NUMPY_FUNCS, cse=False) -> None:
    ours = lambdify_numpy(args, exprs, functions, cse=cse)
    theirs = sp.lambdify(args, exprs, modules=[dict(functions), "numpy"], cse=cse)
    assert inspect.getsource(ours) == inspect.getsource(theirs), exprs
    for name in _names(theirs.__code__):
        if name in theirs.__globals__:
            assert ours.__globals__.get(name) is theirs.__globals__[name], (name, exprs)


def test_the_code_and_its_names_are_lambdifys():
    # mutants: the printer with fully_qualified_modules=True (other source text); the functions below NumPy's names
    # (the override of exp below is lost)
    cases = [[c.margin, c.premise if c.premise is not None else sp.S.One] for c in soundness_corpus.corpus()[::3]]
    cases.append([sp.Heaviside(x), sp.Max(x, y), sp.Min(x, 1), sp.Abs(x), sp.atan2(x, y), Sinc(x), SincD(y),
                  SincDD(x), sp.Piecewise((x, x > 0), (y, True)), sp.sqrt(x), sp.log(1 + x ** 2), sp.pi * x, sp.E,
                  sp.tan(x), sp.sign(x), sp.floor(x), sp.asinh(x), sp.cbrt(x), sp.nan, sp.oo])
    for i, exprs in enumerate(cases):
        _same((x, y), exprs, cse=i % 2 == 0)
    _same((x,), [sp.exp(x) + 1], functions={"exp": lambda v: v})
    M = sp.MatrixSymbol("M", 2, 2)
    _same((M,), [M.T * M, sp.Inverse(M)])


def test_the_function_computes_the_same_numbers():
    exprs = [Sinc(x) * y, sp.sqrt(x ** 2 + y ** 2)]
    X = np.linspace(-2, 2, 9)
    got = lambdify_numpy((x, y), exprs, cse=True)(X, 2 * X)
    want = sp.lambdify((x, y), exprs, modules=[NUMPY_FUNCS, "numpy"], cse=True)(X, 2 * X)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


def test_the_namespace_holds_numpy_and_linalg_and_no_unloaded_subpackage():
    ns = numpy_namespace()
    assert ns["numpy"] is np and ns["sqrt"] is np.sqrt and ns["trace"] is np.linalg.trace  # as `from ... import *`
    assert ns["Heaviside"] is np.heaviside  # SymPy's NumPy translation
    left_out = [k for k in np.__all__ if k not in ns]  # only subpackages not loaded yet (f2py, testing, ...)
    assert all(importlib.util.find_spec(f"numpy.{k}") is not None for k in left_out), left_out
