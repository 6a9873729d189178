"""The functions of the expression language, one record each, with every back end's rule.

Design references, platform files and the claim language call the functions of :data:`RECORDS` (``sin(x)``,
``atan2(y, x)``, ``sinc(x)``, ...). A record holds what every stage needs of its function, so a new function is
one :class:`Function` passed to :func:`register`:

- **SymPy**: :attr:`Function.sympy` builds the expression from SymPy arguments; :attr:`Function.head` is the SymPy
  class at its top (``sp.sin``), the key every back end looks the record up by (:data:`BY_HEAD`). A *composite*
  (``sqrt``, ``norm``) has no head: it is built from other records and ``+ - * / **``, which the back ends know.
- **CasADi** (:attr:`Function.casadi`, the lowering, :mod:`nnstab_sym.model.lowering`) and so **C**: the C code is
  what CasADi generates from that rule; :attr:`Function.double` is the value in IEEE doubles as that C computes it
  (the C library's function), used to refuse constants no double holds.
- **Arb** (:attr:`Function.arb`, :mod:`nnstab_sym.verification.intervals`): an enclosure of the real function over
  a ball, from python-flint's ``arb`` methods (the rule receives ``arb`` objects: nothing here imports flint), with
  the real domain's check per ball (:attr:`Function.arb_domain`) and its proof by SymPy's assumptions
  (:attr:`Function.proves_defined`).
- **NumPy** (:attr:`Function.numpy`, sampling: ``lambdify`` with :func:`numpy_namespace`).

A rule given as a string names the function of that back end (``"sin"``: ``casadi.sin``, ``numpy.sin``, the
``arb`` method ``sin``, ``math.sin``), resolved where it is used, so this module imports none of them.
:func:`register` checks a record complete (every rule of a head present, a composite built of known heads) — and
so, at import, every built-in record is. The messages that list the functions, the reference kinds' smoothness
check and the docs' tables (``docs/hooks.py``) read :data:`RECORDS`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import sympy as sp

from .functions import NUMPY_FUNCS, Sinc

DEFINED, MAYBE, UNDEFINED = 0, 1, 2  # statuses of an enclosure (of a function's domain on a ball), worst last
Rule = str | Callable
PROOF_OPS = 300  # count_ops of an argument above which its domain is not proved by SymPy (checked per box instead)
EVERYWHERE = "every real value"


@dataclass(frozen=True)
class Function:
    """One function of the expression language with every back end's rule (see the module's docstring).

    `arity` k ≥ 0: exactly k arguments; −k: k or more (an n-ary head's rules take two arguments and are folded
    pairwise, left to right, in every back end). `domain` is the real domain in words (:data:`EVERYWHERE` when it
    is every real value). `root`: its arguments go under a root (an exact number of too many digits is refused, as
    SymPy would factor it). `smooth`: infinitely differentiable on its domain (a reference curve may use it).
    `doc`: what it is, for the docs table.
    """

    name: str
    arity: int
    sympy: Callable
    head: type | None = None
    domain: str = EVERYWHERE
    casadi: Rule | None = None
    arb: Rule | None = None
    numpy: Rule | None = None
    double: Rule | None = None
    #: the domain's status on balls of the arguments (DEFINED, MAYBE, UNDEFINED); None: defined everywhere
    arb_domain: Callable | None = None
    #: SymPy's assumptions prove the domain at every point (arguments carrying the signs of the box); with arb_domain
    proves_defined: Callable | None = None
    #: continuous expressions of the arguments whose zeros are where it is undefined (a sign change proves a pole)
    poles: Callable | None = None
    root: bool = False
    smooth: bool = True
    doc: str = ""
    #: how a call is written in the docs, e.g. ``atan2(y, x)`` (default: a, b, ... for the arguments)
    signature: str = ""

    def call(self) -> str:
        """The call as the docs write it (:attr:`signature`, or the name with arguments a, b, ...)."""
        if self.signature:
            return self.signature
        k = abs(self.arity)
        args = [chr(ord("a") + i) for i in range(k)] if k <= 4 else [f"a{i}" for i in range(k)]
        return f"{self.name}({', '.join(args + (['...'] if self.arity < 0 else []))})"

    def rules(self) -> dict[str, Rule | None]:
        """The back ends' rules by back end (SymPy, CasADi → C, Arb, NumPy, doubles)."""
        return {"sympy": self.sympy, "casadi": self.casadi, "arb": self.arb, "numpy": self.numpy,
                "double": self.double}


#: the functions by name, in the order the messages and the docs list them
RECORDS: dict[str, Function] = {}
#: the records with a head, by head (the back ends' lookup)
BY_HEAD: dict[type, Function] = {}


def register(rec: Function) -> Function:
    """Add `rec` to :data:`RECORDS` (and :data:`BY_HEAD`), after checking it complete.

    Parameters
    ----------
    rec : Function
        The record.

    Returns
    -------
    Function
        `rec` itself.

    Raises
    ------
    TypeError
        A rule missing (a record with a head needs all of them), a domain check without its proof or the other way
        round, a composite whose SymPy form uses a head no record has, a name or head already taken.
    """
    if not rec.name.isidentifier() or rec.name in RECORDS:
        raise TypeError(f"function {rec.name!r}: not a new identifier")
    if rec.arity == 0 or not callable(rec.sympy):
        raise TypeError(f"function {rec.name!r}: needs an arity (k or −k) and a SymPy constructor")
    if rec.head is None:
        probe = rec.sympy(*sp.symbols(f"a0:{abs(rec.arity)}", real=True))
        unknown = sorted({type(f).__name__ for f in probe.atoms(sp.Function) if type(f) not in BY_HEAD})
        if unknown:
            raise TypeError(f"function {rec.name!r}: a composite, but its SymPy form uses {', '.join(unknown)}, "
                            "which no record has")
    else:
        missing = [k for k, v in rec.rules().items() if v is None]
        if missing:
            raise TypeError(f"function {rec.name!r}: no {', '.join(missing)} rule")
        if (rec.arb_domain is None) != (rec.proves_defined is None) or (rec.arb_domain is None) != (
                rec.domain == EVERYWHERE):
            raise TypeError(f"function {rec.name!r}: a domain other than {EVERYWHERE!r} needs arb_domain and "
                            "proves_defined (and only then)")
        if rec.head in BY_HEAD:
            raise TypeError(f"function {rec.name!r}: head {rec.head.__name__} is {BY_HEAD[rec.head].name!r}'s")
        BY_HEAD[rec.head] = rec
    RECORDS[rec.name] = rec
    return rec


def unregister(name: str) -> None:
    """Remove the record `name` (a test's own function, once the test is done).

    Parameters
    ----------
    name : str
        The function's name in the language.
    """
    rec = RECORDS.pop(name)
    if rec.head is not None:
        del BY_HEAD[rec.head]


class Calls(Mapping):
    """name -> (SymPy constructor, arity) of every record, read live (the parser's table of functions)."""

    def __getitem__(self, name: str) -> tuple[Callable, int]:
        rec = RECORDS[name]
        return rec.sympy, rec.arity

    def __iter__(self) -> Iterator[str]:
        return iter(RECORDS)

    def __len__(self) -> int:
        return len(RECORDS)


def names(sep: str = " ") -> str:
    """The functions' names joined by `sep` (messages, docs)."""
    return sep.join(RECORDS)


def non_smooth() -> tuple[list[str], tuple[type, ...]]:
    """The names and heads of the records that are not smooth (a reference curve may not use them)."""
    recs = [r for r in RECORDS.values() if not r.smooth]
    return [r.name for r in recs], tuple(r.head for r in recs if r.head is not None)


def numpy_namespace() -> dict[str, Callable]:
    """The namespace for ``sympy.lambdify(..., modules=[numpy_namespace(), "numpy"])``: every head's NumPy rule by
    the head's name (the printer writes SymPy's own functions as ``numpy.sin``; a head of ours it writes by name,
    and this resolves it), and the model's Sinc family (:data:`~nnstab_sym.model.functions.NUMPY_FUNCS`)."""
    import numpy as np

    out = dict(NUMPY_FUNCS)
    for head, rec in BY_HEAD.items():
        out.setdefault(head.__name__, _folded(rec, getattr(np, rec.numpy) if isinstance(rec.numpy, str)
                                              else rec.numpy))
    return out


def _folded(rec: Function, rule: Callable) -> Callable:
    """`rule` of two arguments folded pairwise, left to right, over all of an n-ary head's (as CasADi and Arb)."""
    if rec.arity >= 0:
        return rule
    return lambda *args: functools.reduce(rule, args)


def double_rule(rec: Function) -> Callable:
    """`rec`'s value in doubles as a callable (a string names a function of ``math``; an n-ary head's two-argument
    rule folded over its arguments)."""
    return _folded(rec, getattr(math, rec.double) if isinstance(rec.double, str) else rec.double)


def arb_rule(rec: Function) -> Callable:
    """`rec`'s Arb rule as a callable of ``arb`` balls (a string names an ``arb`` method, or ``atan2`` style
    class functions of two balls)."""
    if not isinstance(rec.arb, str):
        return rec.arb
    name = rec.arb
    if abs(rec.arity) == 1:
        return lambda x: getattr(x, name)()
    return lambda *xs: getattr(type(xs[0]), name)(*xs)


def proved(arg: sp.Expr, need: str) -> bool:
    """SymPy's assumptions prove the condition `need` (``nonnegative``, ``positive``, ``nonzero``) of `arg`, whose
    symbols carry the signs of the box (False when they cannot, or `arg` has more than :data:`PROOF_OPS`
    operations)."""
    try:
        if sp.count_ops(arg) > PROOF_OPS:
            return False
        if need == "nonnegative":
            return arg.is_nonnegative is True
        if need == "positive":
            return arg.is_positive is True
        return arg.is_positive is True or arg.is_negative is True
    except Exception:  # noqa: BLE001 -- an assumption query that fails proves nothing
        return False


# ---------------------------------------------------------------- the domain checks, per ball (arb objects)
def check_nonnegative(x) -> int:
    """The status of a function defined for x ≥ 0 (sqrt, positive fractional powers) on the ball x."""
    if x >= 0:
        return DEFINED
    return UNDEFINED if x < 0 else MAYBE


def check_positive(x) -> int:
    """The status of a function defined for x > 0 (log, negative fractional powers) on the ball x."""
    if x > 0:
        return DEFINED
    return UNDEFINED if x <= 0 else MAYBE


def check_nonzero(x) -> int:
    """The status of a function defined for x ≠ 0 (1/x, x**(-k)) on the ball x."""
    if x.is_zero():
        return UNDEFINED
    return MAYBE if (x.is_nan() or x.contains(0)) else DEFINED


def _check_atan2(y, x) -> int:
    if y.is_zero() and x.is_zero():
        return UNDEFINED
    if y.is_nan() or x.is_nan():
        return MAYBE
    return MAYBE if (y.contains(0) and x.contains(0)) else DEFINED


# ---------------------------------------------------------------- Arb rules from endpoints
def _abs(x):
    return x.abs_lower().union(x.abs_upper())


def _min(a, b):
    return a.lower().min(b.lower()).union(a.upper().min(b.upper()))


def _max(a, b):
    return a.lower().max(b.lower()).union(a.upper().max(b.upper()))


def _log(x):
    return x.log() if x > 0 else type(x).nan()


def _tan(x):
    return x.tan() if check_nonzero(x.cos()) == DEFINED else type(x).nan()


def _sinc_casadi(lower, x):
    return lower.sinc_family(Sinc, x)


def _unary(name: str, head: type, doc: str, **kw) -> Function:
    """A one-argument function whose rule is the function of the same name in every back end (or as given)."""
    rules = {"casadi": name, "arb": name, "numpy": name, "double": name} | kw
    return Function(name, 1, head, head=head, doc=doc, **rules)


_BUILTIN = (
    _unary("sin", sp.sin, "sine"), _unary("cos", sp.cos, "cosine"),
    _unary("tan", sp.tan, "tangent", domain="cos(a) ≠ 0", arb=_tan, arb_domain=lambda x: check_nonzero(x.cos()),
           proves_defined=lambda a: False, poles=lambda a: [sp.cos(a)]),
    _unary("exp", sp.exp, "exponential"),
    _unary("log", sp.log, "natural logarithm", domain="a > 0", arb=_log, arb_domain=check_positive,
           proves_defined=lambda a: proved(a, "positive")),
    Function("sqrt", 1, sp.sqrt, domain="a ≥ 0", root=True, doc="square root (a**(1/2))"),
    _unary("tanh", sp.tanh, "hyperbolic tangent"),
    _unary("atan", sp.atan, "arctangent", numpy="arctan"),
    Function("atan2", 2, sp.atan2, head=sp.atan2, domain="(y, x) ≠ (0, 0)", casadi="atan2", arb="atan2",
             numpy="arctan2", double="atan2", arb_domain=_check_atan2,
             proves_defined=lambda y, x: proved(y, "nonzero") or proved(x, "nonzero"), smooth=False,
             doc="the angle of the point (x, y)", signature="atan2(y, x)"),
    _unary("abs", sp.Abs, "absolute value", casadi="fabs", arb=_abs, numpy="abs", double="fabs", smooth=False),
    _unary("sinh", sp.sinh, "hyperbolic sine"), _unary("cosh", sp.cosh, "hyperbolic cosine"),
    Function("min", -2, sp.Min, head=sp.Min, casadi="fmin", arb=_min, numpy="minimum", double=min, smooth=False,
             doc="the least argument"),
    Function("max", -2, sp.Max, head=sp.Max, casadi="fmax", arb=_max, numpy="maximum", double=max, smooth=False,
             doc="the greatest argument"),
    Function("norm", -1, lambda *a: sp.sqrt(sum(x**2 for x in a)), root=True,
             doc="the Euclidean norm of its arguments (scalars)"),
    Function("sinc", 1, Sinc, head=Sinc, casadi=_sinc_casadi, arb="sinc", numpy=NUMPY_FUNCS["Sinc"],
             double=lambda x: math.sin(x) / x if x else 1.0, doc="sin(a)/a, 1 at 0"),
)
for _rec in _BUILTIN:
    register(_rec)

#: the real domains of the operators (the functions' are their records'), for the docs table
OPERATOR_DOMAINS = (
    ("a**r, r not an integer (0.5, 1/3, ...)", "a ≥ 0; a > 0 when r < 0 (SymPy's principal branch: (-8)**(1/3) is "
                                               "not real)"),
    ("a / b, b**(-k)", "b ≠ 0"),
    ("+ - *, a**k (k ≥ 0 an integer)", EVERYWHERE),
)


def domain_rows() -> list[tuple[str, str]]:
    """(function or operator, where it is defined) for the docs: each function with a domain of its own, then the
    operators, then the functions defined for every real value in one row."""
    own = [(r.call(), r.domain) for r in RECORDS.values() if r.domain != EVERYWHERE]
    every = " ".join(r.name for r in RECORDS.values() if r.domain == EVERYWHERE)
    return own + list(OPERATOR_DOMAINS[:2]) + [(f"{every}, {OPERATOR_DOMAINS[2][0]}", EVERYWHERE)]
