"""The claim language: inequality claims stated as data (``[[claim]]`` tables of a campaign file).

A claim says: margin > 0 (≥ 0 with ``strict = false`` or a ``>=``) for every point of its box where
its premise holds. Its text is parsed by :mod:`nnstab_sym.model.expressions` (a whitelist over
Python's ``ast``: nothing from the file is executed). Names: the claim's ``variables`` (scalars with a
box, or matrices with a shape or diagonal blocks and an entry box), its ``parameters`` (fixed or
ranged), the campaign's gains and constants, its own ``define`` entries, and the derived quantities
of :mod:`nnstab_sym.verification.quantities` (V, V_dot, b13, b_c, ...). Functions: the elementary
ones, ``min``, ``max``, ``norm`` (of scalars), and for matrices ``tr``, ``fro`` (Frobenius norm),
``transpose`` and ``@``.

A claim over matrices is verified on its entries (sampling, falsification) and, when the matrices
enter only through inner products tr(Xᵀ·Y) and norms fro(X), certified by a *Gram reduction*: each
fro(X) becomes a variable n_X in [0, max over the box] and each tr(Xᵀ·Y) becomes c·n_X·n_Y with c in
[−1, 1] (Cauchy–Schwarz). Every point of the claim maps into the reduced box, so `holds` there is a
proof for the matrices of any shape whose norms stay in those ranges; a counterexample of the reduced
claim counts only once it is realised by matrices in the entry box and re-checked on the entries.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Annotated, Literal

import numpy as np
import sympy as sp
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..errors import UsageError
from ..model import expressions
from ..model.expressions import undefined_constant, undefined_text
from ..simulation.scenario import Bool, Int, Name, Real, Text
from ..simulation.scenario import _message as _scenario_message  # the one-line wording of every file format
from . import quantities as q
from .methods import Inequality, Reduction, exact_number, fingerprint

MAX_ENTRIES = 1000  # scalar variables plus matrix entries of one claim
MAX_DIM = 1000
BOUND = 1e6  # |box ends| and |parameter values| written as numbers
DERIVED_BOUND = 1e100  # |box ends| written as expressions (finite, so the branch and bound can split them)
METHODS = ("sampling", "falsification", "certificate")


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid")


_Bound = Annotated[Real, Field(ge=-BOUND, le=BOUND)]
_Dim = Annotated[Int, Field(ge=1, le=MAX_DIM)]
_Ident = Annotated[Text, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=64)]


class MatrixVariable(_Table):
    """A matrix variable: ``shape = [rows, cols]`` or ``blocks = [[r1, c1], ...]`` (block diagonal, zeros off the
    blocks), every free entry in ``box``."""
    shape: tuple[_Dim, _Dim] | None = Field(None, description="rows, columns")
    blocks: list[tuple[_Dim, _Dim]] | None = Field(None, min_length=1, max_length=16,
                                                   description="diagonal blocks [rows, cols], zeros elsewhere")
    box: tuple[_Bound, _Bound] = Field((-1.0, 1.0), description="range [lo, hi] of every free entry")


class ClaimTable(_Table):
    """One ``[[claim]]`` table of a campaign file."""
    id: Annotated[Name, Field(max_length=80)] = Field(description="claim id, unique in the campaign")
    statement: Text = Field("", description="what the claim says, in words")
    equations: list[Text] = Field(default_factory=list, description="the paper's equations it checks")
    margin: Text = Field(description="the expression that must be > 0 (or a comparison a > b, a >= b), a string")
    strict: Bool | None = Field(None, description="false: margin ≥ 0 (default: true, or the comparison's)")
    tolerance: Annotated[Real, Field(ge=0, le=1)] = Field(0.0, description="a non-strict claim accepts ≥ −tolerance")
    premise: Text | list[Text] | None = Field(None, description="where the claim must hold: a condition, or a "
                                                                "list of them (all must hold)")
    variables: dict[_Ident, tuple[_Bound | Text, _Bound | Text] | MatrixVariable] = Field(
        min_length=1, description="name -> [lo, hi] (numbers, or expressions in the parameters), or a matrix table")
    parameters: dict[_Ident, _Bound | tuple[_Bound, _Bound]] = Field(
        default_factory=dict, description="name -> fixed value, or [lo, hi] (then a variable of the claim)")
    define: dict[_Ident, Text] = Field(default_factory=dict, description="name -> expression, in order")
    homogeneous: Bool | list[_Ident] = Field(
        False, description="true: the claim is stated for v ≠ 0; a list of variable names (scalar variables or "
                           "ranged parameters): for the points where not all of them are 0, e.g. [\"e1\", \"e3\"] "
                           "for all gains, e ≠ 0 (the face reduction is used only once SymPy proves homogeneity)")
    expected: Literal["holds", "fails"] | None = Field(None, description="the expected verdict")
    when: Text | None = Field(None, description="a condition on the parameters under which `expected` applies")
    otherwise: Literal["holds", "fails"] | None = Field(None, description="the expectation where `when` is false "
                                                                          "(default: none)")
    methods: list[Literal[METHODS]] | None = Field(None, min_length=1, description="default: all three")
    assumptions: list[Text] = Field(default_factory=list, description="shown with the claim in the report")
    note: Text = ""


def parameter_symbol(name: str) -> sp.Symbol:
    """The symbol of a parameter name: the derivation's for the names of :data:`quantities.PARAMETERS`."""
    return q.PARAMETERS.get(name, sp.Symbol(name, real=True))


def validate(data: object, src: str) -> ClaimTable:
    """A ``[[claim]]`` table validated (one-line :class:`UsageError`)."""
    try:
        return ClaimTable.model_validate(data)
    except ValidationError as exc:
        raise plain_validation_error(src, exc) from None


_UNION_MEMBER = re.compile(r"^(constrained-|function-|tuple\[|union\[|list\[|dict\[|str$|float$|int$|bool$|"
                           r"MatrixVariable$|literal\[)")


def plain_validation_error(src: str, exc: ValidationError) -> UsageError:
    """The first error of a pydantic validation of a claim table (or a campaign holding claim tables) as one plain
    line: the names pydantic gives a union's members in the error's location ("tuple[...]", "constrained-float")
    are left out, so `x = [0, inf]` reads `claim[0].variables.x[1] must be finite, got inf`."""
    errors = exc.errors(include_url=False)
    first = tuple(errors[0]["loc"])
    cut = next((i for i, p in enumerate(first) if isinstance(p, str) and _UNION_MEMBER.match(p)), len(first))
    # a union (a range [lo, hi] or a matrix table): the member that got furthest says what is wrong
    err = dict(max((e for e in errors if tuple(e["loc"])[:cut] == first[:cut]), key=lambda e: len(e["loc"])))
    err["loc"] = tuple(p for p in err["loc"] if not (isinstance(p, str) and _UNION_MEMBER.match(p)))
    return UsageError(f"{src}: {_scenario_message(err)}")


# ------------------------------------------------------------------------------ matrices, two readings
class _Mat:
    """A matrix value on its entries (sampling, falsification)."""

    def __init__(self, m: sp.Matrix):
        self.m, self.shape = m, m.shape

    def _same(self, other, what):
        if not isinstance(other, _Mat):
            raise UsageError(f"cannot {what} a {_shape(self)} matrix and {expressions._kind(other)}")
        if other.shape != self.shape:
            raise UsageError(f"cannot {what} a {_shape(self)} and a {_shape(other)} matrix")
        return other

    def __add__(self, o):
        return _Mat(self.m + self._same(o, "add").m)

    __radd__ = __add__

    def __sub__(self, o):
        return _Mat(self.m - self._same(o, "subtract").m)

    def __rsub__(self, o):
        return _Mat(self._same(o, "subtract").m - self.m)

    def __mul__(self, o):
        if isinstance(o, _Mat):
            raise UsageError("`*` of two matrices: use `@` for the matrix product")
        return _Mat(self.m * o)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if isinstance(o, _Mat):
            raise UsageError("division by a matrix")
        return _Mat(self.m / o)

    def __neg__(self):
        return _Mat(-self.m)

    def __matmul__(self, o):
        if not isinstance(o, _Mat) or self.shape[1] != o.shape[0]:
            raise UsageError(f"cannot multiply a {_shape(self)} matrix by {expressions._kind(o)}")
        return _Mat(self.m * o.m)

    def __pow__(self, o):
        raise UsageError("a power of a matrix is not in the language")


def _shape(m) -> str:
    return f"{m.shape[0]}×{m.shape[1]}"


@dataclass(frozen=True)
class _Lin:
    """A matrix value as a linear combination Σ c_i·X_i of matrix variables (transposed or not), or a product
    of two such (for tr only): the Gram reading."""
    coeffs: tuple[tuple[str, sp.Expr], ...] = ()
    transposed: bool = False
    shape: tuple[int, int] = (0, 0)
    pairs: tuple[tuple[tuple[str, str], sp.Expr], ...] | None = None  # a product: tr = Σ c·⟨X, Y⟩

    def _comb(self, other, sign):
        if not isinstance(other, _Lin) or other.shape != self.shape:
            raise UsageError("shape mismatch")
        if self.pairs is not None or other.pairs is not None:
            if self.pairs is None or other.pairs is None:
                raise UsageError("the Gram reading adds products only to products")
            return _Lin(shape=self.shape, pairs=_merge(self.pairs, other.pairs, sign))
        if other.transposed != self.transposed:
            raise UsageError("the Gram reading adds X and Yᵀ only when square and the same")
        return _Lin(_merge(self.coeffs, other.coeffs, sign), self.transposed, self.shape)

    def __add__(self, o):
        return self._comb(o, 1)

    __radd__ = __add__

    def __sub__(self, o):
        return self._comb(o, -1)

    def __rsub__(self, o):
        return _neg(self)._comb(o, 1)

    def __mul__(self, o):
        if isinstance(o, _Lin):
            raise UsageError("`*` of two matrices")
        return _scale(self, o)

    __rmul__ = __mul__

    def __truediv__(self, o):
        return _scale(self, 1 / o)

    def __neg__(self):
        return _neg(self)

    def __matmul__(self, o):
        if not isinstance(o, _Lin) or self.pairs is not None or o.pairs is not None:
            raise UsageError("the Gram reading multiplies two linear combinations only")
        if self.transposed == o.transposed:
            raise UsageError("the Gram reading needs tr(Xᵀ·Y) or tr(X·Yᵀ)")
        pairs = tuple(((a, b), ca * cb) for (a, ca), (b, cb) in itertools.product(self.coeffs, o.coeffs))
        return _Lin(shape=(self.shape[0], o.shape[1]), pairs=_merge((), pairs, 1))

    def __pow__(self, o):
        raise UsageError("a power of a matrix")


def _merge(a, b, sign):
    out: dict = {}
    for k, c in a:
        out[k] = out.get(k, 0) + c
    for k, c in b:
        out[k] = out.get(k, 0) + sign * c
    return tuple(sorted(((k, c) for k, c in out.items() if c != 0), key=lambda kc: str(kc[0])))


def _scale(x: _Lin, s) -> _Lin:
    if x.pairs is not None:
        return _Lin(shape=x.shape, pairs=tuple((k, c * s) for k, c in x.pairs))
    return _Lin(tuple((k, c * s) for k, c in x.coeffs), x.transposed, x.shape)


def _neg(x: _Lin) -> _Lin:
    return _scale(x, -1)


def _gram(a: str, b: str, grams: dict) -> sp.Symbol:
    key = tuple(sorted((a, b)))
    if key not in grams:
        grams[key] = sp.Symbol(f"gram_{key[0]}_{key[1]}", real=True)
    return grams[key]


def _matrix_functions(grams: dict | None) -> dict:
    """tr, fro, transpose for the entries reading (grams None) or the Gram reading."""
    def need(x, what):
        if not isinstance(x, _Mat | _Lin):
            raise UsageError(f"{what} needs a matrix, got a scalar")
        return x

    def tr(x):
        x = need(x, "tr")
        if x.shape[0] != x.shape[1]:
            raise UsageError(f"tr of a {_shape(x)} matrix (not square)")
        if isinstance(x, _Mat):
            return x.m.trace()
        if x.pairs is None:
            raise UsageError("the Gram reading takes tr of a product Xᵀ·Y only")
        return sum((c * _gram(a, b, grams) for (a, b), c in x.pairs), sp.Integer(0))

    def fro(x):
        x = need(x, "fro")
        if isinstance(x, _Mat):
            return sp.sqrt(sum(e**2 for e in x.m))
        if x.pairs is not None:
            raise UsageError("the Gram reading takes fro of a linear combination only")
        return sp.sqrt(sum((ca * cb * _gram(a, b, grams) for (a, ca), (b, cb) in
                            itertools.product(x.coeffs, x.coeffs)), sp.Integer(0)))

    def transpose(x):
        x = need(x, "transpose")
        if isinstance(x, _Mat):
            return _Mat(x.m.T)
        if x.pairs is not None:
            raise UsageError("the Gram reading transposes linear combinations only")
        return _Lin(x.coeffs, not x.transposed, (x.shape[1], x.shape[0]))

    return {"tr": (tr, 1), "fro": (fro, 1), "transpose": (transpose, 1)}


def _entries(name: str, mv: MatrixVariable) -> tuple[sp.Matrix, list[sp.Symbol]]:
    blocks = mv.blocks if mv.blocks is not None else [mv.shape]
    rows, cols = sum(b[0] for b in blocks), sum(b[1] for b in blocks)
    m = sp.zeros(rows, cols)
    free: list[sp.Symbol] = []
    r0 = c0 = 0
    for k, (r, c) in enumerate(blocks):
        for i, j in itertools.product(range(r), range(c)):
            s = sp.Symbol(f"{name}_{k}_{i}_{j}" if len(blocks) > 1 else f"{name}_{i}_{j}", real=True)
            m[r0 + i, c0 + j] = s
            free.append(s)
        r0, c0 = r0 + r, c0 + c
    return m, free


# ------------------------------------------------------------------------------ building a claim
def build(table: ClaimTable | Mapping, values: Mapping[str, float], src: str = "<claim>") -> Inequality:
    """The :class:`Inequality` of a ``[[claim]]`` table, with the campaign's parameter `values` (name -> number,
    for the names of :data:`quantities.PARAMETERS`). One-line :class:`UsageError` naming `src` and the claim."""
    t = table if isinstance(table, ClaimTable) else validate(table, src)
    where = f"{src}: claim {t.id}"
    _no_caret(t, where)
    values = dict(values)
    ranged: dict[str, tuple[float, float]] = {}
    for name, v in t.parameters.items():
        if name in t.variables or name in q.QUANTITIES:
            raise UsageError(f"{where}: parameter {name!r} is also a variable or a quantity")
        if isinstance(v, tuple):
            if not v[0] <= v[1]:
                raise UsageError(f"{where}: parameters.{name} is inverted: [{v[0]}, {v[1]}]")
            ranged[name] = (float(v[0]), float(v[1]))
        else:
            values[name] = float(v)
    params = {name: parameter_symbol(name) for name in {*q.PARAMETERS, *t.parameters}}
    fixed = {params[n]: exact_number(float(v)) for n, v in values.items() if n in params and n not in ranged}
    scalars: dict[str, sp.Symbol] = {}
    domain: list[tuple[float, float]] = []
    mats: dict[str, tuple[sp.Matrix, list[sp.Symbol], MatrixVariable]] = {}
    reserved = set(q.QUANTITIES) | set(q.PARAMETERS) | set(expressions.FUNCTIONS) | {"tr", "fro", "transpose", "pi"}
    count = sum(not isinstance(spec, MatrixVariable) for spec in t.variables.values()) + len(ranged)
    if count > MAX_ENTRIES:  # scalar variables (and ranged parameters) count too, before any is built
        raise UsageError(f"{where}: more than {MAX_ENTRIES} variables and matrix entries ({count} scalar variables)")
    for name, spec in t.variables.items():
        if name in reserved:
            raise UsageError(f"{where}: variable {name!r} is a reserved name (a quantity, parameter or function)")
        if isinstance(spec, MatrixVariable):
            if (spec.shape is None) == (spec.blocks is None):
                raise UsageError(f"{where}: matrix variable {name!r} needs exactly one of shape, blocks")
            lo, hi = spec.box
            if not lo <= hi:
                raise UsageError(f"{where}: matrix variable {name!r}: inverted box [{lo}, {hi}]")
            count += sum(r * c for r, c in (spec.blocks or [spec.shape]))
            if count > MAX_ENTRIES:
                raise UsageError(f"{where}: more than {MAX_ENTRIES} variables and matrix entries")
            m, free = _entries(name, spec)
            mats[name] = (m, free, spec)
            continue
        lo, hi = (_end(x, params, fixed, f"{where}, variables.{name}") for x in spec)
        if not lo <= hi:  # a point [a, a] is a range too
            raise UsageError(f"{where}: variables.{name} is inverted: [{lo}, {hi}]")
        if name in q.NONNEGATIVE and lo < 0:
            raise UsageError(f"{where}: variables.{name} is a norm: its range must lie in [0, ∞), got [{lo}, {hi}]")
        scalars[name] = q.BASE.get(name, sp.Symbol(name, real=True))
        domain.append((float(lo), float(hi)))
    for name, (lo, hi) in ranged.items():
        scalars[name] = params[name]
        domain.append((lo, hi))

    base_env: dict[str, object] = {n: s for n, s in q.BASE.items()}
    base_env.update(params)
    base_env.update(scalars)

    def env_for(grams: dict | None) -> tuple[dict, dict]:
        env = dict(base_env)
        for name in q.QUANTITIES:
            env[name] = _Lazy(name)
        for name, (m, _, _spec) in mats.items():
            env[name] = _Mat(m) if grams is None else _Lin(((name, sp.Integer(1)),), False, m.shape)
        funcs = _matrix_functions(grams)
        for name, text in t.define.items():
            if name in env or name in reserved:
                raise UsageError(f"{where}: define.{name} shadows a name in use")
            env[name] = _resolve(expressions.parse(text, _Resolver(env), f"{where}, define.{name}", funcs))
        return env, funcs

    env, funcs = env_for(None)
    margin, cmp_strict = expressions.parse_condition(t.margin, _Resolver(env), f"{where}, margin", funcs)
    premise = _premise(t.premise, env, funcs, where)
    if cmp_strict is not None and t.strict is not None and cmp_strict != t.strict:
        raise UsageError(f"{where}: strict = {str(t.strict).lower()} contradicts the margin's comparison")
    strict = t.strict if t.strict is not None else (cmp_strict if cmp_strict is not None else True)
    entry_syms = [s for _, free, _ in mats.values() for s in free]
    variables = tuple(scalars.values()) + tuple(entry_syms)
    domain += [tuple(map(float, spec.box)) for _, free, spec in mats.values() for _ in free]
    margin, premise = (_close(e, variables, fixed, where) if e is not None else None for e in (margin, premise))
    for what, e, text in (("margin", margin, t.margin), ("premise", premise, t.premise)):
        bad = None if e is None else undefined_constant(e)
        if bad is not None:
            raise UsageError(f"{where}, {what} {text!r}: undefined for every value of the variables: "
                             f"{undefined_text(bad)}")
    expected = _expected(t, params, fixed, where)
    homogeneous = _homogeneous(t, scalars, where)
    reduction = None
    if mats:
        reduction = _gram_reduction(t, env_for, scalars, domain[: len(scalars)], mats, fixed, strict)
    methods = tuple(t.methods) if t.methods else METHODS
    claim = Inequality(t.id, tuple(t.equations), t.statement or str(t.margin), variables, margin, tuple(domain),
                       premise=premise, strict=strict, homogeneous=homogeneous, expected=expected,
                       assumptions=tuple(t.assumptions), methods=methods, note=t.note, tol=t.tolerance)
    source = {"margin": str(t.margin), "premise": t.premise, "of": fingerprint(claim)}
    if reduction is not None:
        reduction = replace(reduction, of=fingerprint(claim))
    return replace(claim, reduction=reduction, source=source)


def _homogeneous(t: ClaimTable, scalars: dict[str, sp.Symbol], where: str) -> bool | tuple[str, ...]:
    """The ``homogeneous`` key: True/False, or the names it lists as a tuple of the variables' symbol names (True
    when it lists them all); a name that is not a scalar variable or a ranged parameter is refused in one line."""
    if isinstance(t.homogeneous, bool):
        return t.homogeneous
    names = list(dict.fromkeys(t.homogeneous))
    if not names:
        raise UsageError(f"{where}: homogeneous = [] names no variable (write false)")
    for n in names:
        if n not in scalars:
            raise UsageError(f"{where}: homogeneous names {n!r}, which is not a scalar variable or a ranged parameter "
                             f"of the claim (they are: {', '.join(scalars)})")
    if set(names) == set(scalars) and not any(isinstance(spec, MatrixVariable) for spec in t.variables.values()):
        return True
    return tuple(str(scalars[n]) for n in names)


def _no_caret(t: ClaimTable, where: str) -> None:
    """Refuse `^` in any expression of the table: it is not a power in the claim language (Python's bitwise xor)."""
    texts = [("margin", t.margin), ("when", t.when)]
    texts += [("premise", p) for p in ([t.premise] if isinstance(t.premise, str) else t.premise or [])]
    texts += [(f"define.{k}", v) for k, v in t.define.items()]
    texts += [(f"variables.{k}", e) for k, spec in t.variables.items() if isinstance(spec, tuple) for e in spec]
    for key, text in texts:
        if isinstance(text, str) and "^" in text:
            raise UsageError(f"{where}, {key}: '^' at column {text.index('^') + 1} is not a power: use ** for powers "
                             f"({text.strip()[:40]!r} → {text.strip()[:40].replace('^', '**')!r})")


def _end(x: float | str, params: dict, fixed: dict, where: str) -> float:
    """A box end: a number, or an expression in the fixed parameters and the quantities built from them."""
    if not isinstance(x, str):
        return float(x)
    env = dict(params)
    env.update({n: _Lazy(n) for n in q.QUANTITIES})
    e = expressions.parse(x, _Resolver(env), where).xreplace(fixed)
    if e.free_symbols or not e.is_real:
        raise UsageError(f"{where}: the box end {x!r} must be a number once the parameters are fixed")
    v = float(e)
    if not abs(v) <= DERIVED_BOUND:  # derived radii can be large (b_c of Theorem 1 with fitted constants)
        raise UsageError(f"{where}: the box end {x!r} = {v:g} is beyond ±{DERIVED_BOUND:g}")
    return v


class _Lazy:
    """A derived quantity, built only when a claim uses it."""

    def __init__(self, name: str):
        self.name = name


class _Resolver(dict):
    """The parser's name table: derived quantities are built on first use."""

    def __getitem__(self, key):
        return _resolve(dict.__getitem__(self, key))


def _resolve(v):
    return q.quantity(v.name) if isinstance(v, _Lazy) else v


def _premise(p, env, funcs, where) -> sp.Expr | None:
    if p is None:
        return None
    parts = [p] if isinstance(p, str) else p
    if not parts:
        return None
    exprs = [expressions.parse_condition(x, _Resolver(env), f"{where}, premise", funcs)[0] for x in parts]
    return exprs[0] if len(exprs) == 1 else sp.Min(*exprs)


def _close(e: sp.Expr, variables, fixed: dict, where: str) -> sp.Expr:
    if not isinstance(e, sp.Expr):
        raise UsageError(f"{where}: the margin and premise must be scalars, got {expressions._kind(e)}")
    e = e.xreplace(q.definitions(set(variables))).xreplace(fixed)
    extra = e.free_symbols - set(variables)
    if extra:
        names = ", ".join(sorted(q.describe(s) for s in extra))
        raise UsageError(f"{where}: uses {names}, which is neither a variable nor a parameter with a value")
    return e


def _expected(t: ClaimTable, params, fixed, where) -> str | None:
    if t.when is None:
        if t.otherwise is not None:
            raise UsageError(f"{where}: `otherwise` needs `when`")
        return t.expected
    if t.expected is None:
        raise UsageError(f"{where}: `when` needs `expected`")
    cond, strict = expressions.parse_condition(t.when, params, f"{where}, when")
    cond = cond.xreplace(fixed)
    if cond.free_symbols:
        raise UsageError(f"{where}: `when` must depend on fixed parameters only, not "
                         f"{', '.join(sorted(map(str, cond.free_symbols)))}")
    holds = bool(cond > 0) if strict is not False else bool(cond >= 0)
    return t.expected if holds else t.otherwise


# ------------------------------------------------------------------------------ the Gram reduction
@dataclass(frozen=True)
class GramLift:
    """The `lift` of a Gram reduction: matrices in the entry box realising a point (scalars, norms fro(X),
    cosines c) of the reduced claim, or the point with its norms scaled down by a power of 2 (a heuristic for
    homogeneous claims: the caller re-checks every lifted point). Data, not a closure, so results pickle."""
    n_scalar: int
    names: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    sizes: tuple[int, ...]
    boxes: tuple[tuple[float, float], ...]

    def __call__(self, point: list[float]) -> list[float] | None:
        ns, k = self.n_scalar, len(self.names)
        for j in range(24):
            out = self._realise(point[:ns] + [x / 2**j for x in point[ns:ns + k]] + point[ns + k:])
            if out is not None:
                return out
        return None

    def _realise(self, point: list[float]) -> list[float] | None:
        ns, names = self.n_scalar, self.names
        k = len(names)
        nv = dict(zip(names, point[ns:ns + k], strict=True))
        cv = dict(zip(self.pairs, point[ns + k:], strict=True))
        G = np.array([[nv[a] * nv[b] * (1.0 if a == b else cv[tuple(sorted((a, b)))])
                       for b in names] for a in names])
        w, U = np.linalg.eigh(G)
        if w.min() < -1e-12:
            return None
        L = U * np.sqrt(np.clip(w, 0, None))  # rows: the matrices' coordinates on k orthonormal entries
        out = list(point[:ns])
        for i, (size, box) in enumerate(zip(self.sizes, self.boxes, strict=True)):
            group = size // k  # k disjoint groups of entries, each an orthonormal direction
            if group == 0:
                return None
            vals = np.zeros(size)
            for j in range(k):
                vals[j * group:(j + 1) * group] = L[i, j] / np.sqrt(group)
            if vals.min() < box[0] or vals.max() > box[1]:
                return None
            out += vals.tolist()
        return out


def _gram_reduction(t, env_for, scalars, sdomain, mats, fixed, strict) -> Reduction:
    grams: dict = {}
    try:
        env, gfuncs = env_for(grams)
        margin, _ = expressions.parse_condition(t.margin, _Resolver(env), "gram", gfuncs)
        premise = _premise(t.premise, env, gfuncs, "gram")
    except UsageError as exc:
        return Reduction(None, None, f"no Gram reduction: {str(exc).split(': ', 1)[-1]}")
    names = list(mats)
    norms = {n: sp.Symbol(f"fro_{n}", nonnegative=True) for n in names}
    cosines = {tuple(sorted(ab)): sp.Symbol("cos_{}_{}".format(*sorted(ab)), real=True)
               for ab in itertools.combinations(names, 2)}
    sub = {}
    for (a, b), g in grams.items():
        sub[g] = norms[a] ** 2 if a == b else cosines[(a, b)] * norms[a] * norms[b]
    variables = tuple(scalars.values()) + tuple(norms.values()) + tuple(cosines.values())
    used = {s for g in grams for s in g}
    nmax = {n: float(np.sqrt(sum(max(spec.box[0] ** 2, spec.box[1] ** 2) for _ in free)))
            for n, (_, free, spec) in mats.items()}
    domain = tuple(sdomain) + tuple((0.0, nmax[n]) for n in names) + tuple((-1.0, 1.0) for _ in cosines)

    def reduce(e):
        if e is None:
            return None
        e = e.xreplace(sub).xreplace(q.definitions(set(variables))).xreplace(fixed)
        try:
            return sp.factor(sp.expand(e)) if e.is_polynomial(*variables) else e
        except (sp.PolynomialError, TypeError):
            return e

    m, p = reduce(margin), reduce(premise)
    claim = Inequality(f"{t.id} (Gram)", tuple(t.equations), "Gram reduction", variables, m, domain, premise=p,
                       strict=strict, homogeneous=_homogeneous(t, scalars, "gram"), tol=t.tolerance,
                       methods=("certificate",))
    text = (f"Gram reduction: {', '.join(f'fro({n}) ∈ [0, {nmax[n]:.4g}]' for n in names)}"
            + (f", tr(Xᵀ·Y) = c·fro(X)·fro(Y) with c ∈ [−1, 1] for {len(cosines)} pair(s)" if cosines else "")
            + (f"; {len(set(names) - used)} matrix(ces) unused" if set(names) - used else ""))
    n_scalar = len(scalars)

    lift = GramLift(n_scalar, tuple(names), tuple(cosines), tuple(len(mats[n][1]) for n in names),
                    tuple(tuple(mats[n][2].box) for n in names))
    return Reduction(claim, lift, text)
