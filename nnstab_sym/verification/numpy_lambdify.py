"""``sympy.lambdify(..., modules=[NUMPY_FUNCS, "numpy"])`` without its import of every NumPy subpackage.

For ``modules="numpy"`` SymPy fills its namespace by ``from numpy import *``; NumPy 2 lists its lazily loaded
subpackages (f2py, testing, polynomial, fft, ...) in ``numpy.__all__``, so that star import loads them all: a
quarter of a second, the largest single cost of a one-claim campaign after the imports. :func:`lambdify_numpy` hands
lambdify the same namespace read from the already loaded ``numpy`` module (every name of ``numpy.__all__`` except
subpackages not loaded yet, then ``numpy.linalg.__all__``, then SymPy's NumPy translations) and the printer lambdify
would choose (:class:`~sympy.printing.numpy.NumPyPrinter` with the same settings): the generated code is the same
text and every name it uses is the same object (``tests/verification/test_numpy_lambdify.py`` compares both with
SymPy's own).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from ..model.functions import NUMPY_FUNCS


@cache
def numpy_namespace() -> dict[str, Any]:
    """What ``import numpy; from numpy import *; from numpy.linalg import *`` and SymPy's NumPy translations put into
    lambdify's namespace, minus NumPy's subpackages that are not loaded yet (module objects, which no printed
    expression names).

    Returns
    -------
    dict
        Name -> object, a fresh copy is not made: do not modify it.
    """
    from sympy.utilities.lambdify import NUMPY_TRANSLATIONS

    ns: dict[str, Any] = {"numpy": np}
    loaded = vars(np)
    for name in np.__all__:
        if name in loaded or f"numpy.{name}" in sys.modules:
            ns[name] = getattr(np, name)
    ns.update({name: getattr(np.linalg, name) for name in np.linalg.__all__})
    for sympy_name, numpy_name in NUMPY_TRANSLATIONS.items():
        ns[sympy_name] = ns[numpy_name]
    return ns


def lambdify_numpy(args: Sequence[sp.Symbol], exprs: Any, functions: Mapping[str, Callable] = NUMPY_FUNCS,
                   cse: bool = False) -> Callable:
    """``sympy.lambdify(args, exprs, modules=[functions, "numpy"], cse=cse)``, the same function, built without
    importing NumPy's subpackages.

    Parameters
    ----------
    args : sequence of Symbol
        The arguments, in order.
    exprs : Expr or list of Expr
        What the function returns.
    functions : mapping, optional
        Implementations of functions NumPy lacks (default :data:`~nnstab_sym.model.functions.NUMPY_FUNCS`, the Sinc
        family); they take precedence over NumPy's names, as the first module of lambdify's list does.
    cse : bool, optional
        Common subexpressions computed once (lambdify's ``cse=True``).

    Returns
    -------
    callable
        The NumPy function of `args`.
    """
    from sympy.printing.numpy import NumPyPrinter
    from sympy.utilities.lambdify import _imp_namespace

    # the printer lambdify builds for [functions, "numpy"]: every name of a dict namespace is a user function
    user = {k: k for m in (dict(functions), _imp_namespace(exprs)) for k in m}
    printer = NumPyPrinter({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True,
                            "user_functions": user})
    return sp.lambdify(args, exprs, modules=[dict(functions), numpy_namespace()], printer=printer, cse=cse)
