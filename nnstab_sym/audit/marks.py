"""Readings of a printed formula: the marks a text transcription of a typeset paper can lose or swap.

A typeset symbol is a base glyph carrying marks: an accent (plain, hat, tilde), a dot (the time
derivative) and a prime.  A transcription can drop or swap each of them, and can misread one
letter as a look-alike (n for η, v for ν).  The readings of a printed expression are generated
mechanically from its own symbols: every occurrence of a symbol may be read as any *variant*
of it (same base and subscript, other marks; or a glyph twin) that the claim defines and that
has the same shape — a mark changes how a symbol is written, not what kind of object it is, so
σ̂ (a vector) and σ̂′ (its Jacobian) are not readings of each other.

The same module holds the two other kinds of reading the audit tries:

* an *index placement*: a term inside a sum that does not carry the summation index, moved
  outside the sum (``index_placements``);
* a *zero padding* of an operand at the position §2.3's augmentation uses (the first row or
  column), when the dimensions force it (``zero_paddings``).

Symbols the text never defines are represented as such (``UndefinedSymbol``,
``UndefinedMatrixSymbol``): they have no value, so a printed form that uses one cannot hold as
printed, and a reading must replace every occurrence of it by a defined symbol.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, replace

import sympy as sp

ACCENTS = ("", "hat", "tilde")
GLYPH_TWINS: dict[str, tuple[str, ...]] = {"n": ("eta",), "eta": ("n",), "v": ("nu",), "nu": ("v",)}
MAX_MARKS = 3  # a reading changes at most this many occurrences
_ACCENT_CMD = {"hat": "hat", "widehat": "hat", "tilde": "tilde", "widetilde": "tilde"}
_GREEK = {"eta": "η", "nu": "ν", "sigma": "σ", "theta": "θ", "omega": "ω", "tau": "τ"}


class UndefinedSymbol(sp.Symbol):
    """A scalar symbol printed in the text but defined nowhere in it (e.g. n1 in (69))."""


class UndefinedMatrixSymbol(sp.MatrixSymbol):
    """A matrix symbol printed in the text but defined nowhere in it (e.g. σ̃′ in (38))."""


def is_undefined(s) -> bool:
    """True for a symbol the text prints but defines nowhere."""
    return isinstance(s, UndefinedSymbol | UndefinedMatrixSymbol)


def symbols_in(expr) -> set:
    """The (matrix) symbols of an expression or of a matrix's entries."""
    if isinstance(expr, sp.MatrixBase):
        out: set = set()
        for e in expr:
            out |= symbols_in(e)
        return out
    return {a for a in sp.preorder_traversal(expr) if isinstance(a, sp.Symbol | sp.MatrixSymbol)}


def undefined_symbols(expr) -> list:
    """The undefined symbols of a printed expression, sorted by name."""
    return sorted((s for s in symbols_in(expr) if is_undefined(s)), key=str)


def display(s) -> str:
    """A symbol (or an operand's LaTeX name) as shown in a correction, between dollars."""
    return f"${s if isinstance(s, str) else sp.latex(s)}$"


# ------------------------------------------------------------------ glyphs
@dataclass(frozen=True)
class Glyph:
    """A symbol's name parsed into its letter, subscript and accent marks (hat, tilde, dot, prime)."""
    base: str
    sub: str = ""
    accent: str = ""
    dot: bool = False
    prime: bool = False


def _split_sub(s: str) -> tuple[str, str]:
    depth = 0
    for i, ch in enumerate(s):
        depth += ch == "{"
        depth -= ch == "}"
        if ch == "_" and depth == 0:
            return s[:i], s[i + 1:].strip("{}")
    return s, ""


def parse(name: str) -> Glyph:
    """Decompose a symbol's name (LaTeX such as ``\\dot{\\bar{M}}``, ``\\hat{\\sigma}'``,
    ``\\dot{e}_1``, or plain such as ``eta1``, ``nu_c1``) into base, subscript and marks."""
    s = name.strip()
    prime = s.endswith("'")
    s = s.rstrip("'")
    s, sub = _split_sub(s)
    accent, dot = "", False
    while m := re.fullmatch(r"\\(dot|hat|widehat|tilde|widetilde)\{(.*)\}", s):
        if m.group(1) == "dot":
            dot = True
        else:
            accent = _ACCENT_CMD[m.group(1)]
        s = m.group(2)
        if s.endswith("'"):
            prime, s = True, s.rstrip("'")
    if not sub:
        s, sub = _split_sub(s)
    base = s.replace("\\", "")
    if not sub and (m := re.fullmatch(r"([A-Za-z{}]+?)(\d+)", base)):
        base, sub = m.group(1), m.group(2)
    return Glyph(base, sub, accent, dot, prime)


def _variants(g: Glyph) -> Iterator[Glyph]:
    for base in (g.base, *GLYPH_TWINS.get(g.base, ())):
        for accent, dot, prime in itertools.product(ACCENTS, (False, True), (False, True)):
            v = replace(g, base=base, accent=accent, dot=dot, prime=prime)
            if v != g:
                yield v


def _mark_name(g: Glyph) -> str:
    return _GREEK.get(g.base, g.base) + g.sub


def describe(old: Glyph, new: Glyph) -> str:
    """What a reading changes, in words: 'the dot restored', 'hat read as tilde', ..."""
    parts = []
    if old.base != new.base:
        parts.append(f"glyph {_mark_name(old)} read as {_mark_name(new)}")
    if old.accent != new.accent:
        parts.append(f"{old.accent or 'no accent'} read as {new.accent or 'no accent'}")
    if old.dot != new.dot:
        parts.append("the dot restored" if new.dot else "a dot dropped")
    if old.prime != new.prime:
        parts.append("the prime restored" if new.prime else "a prime dropped")
    return ", ".join(parts)


def _shape(s):
    return s.shape if isinstance(s, sp.MatrixSymbol) else None


def variants_of(s, defined: Mapping[Glyph, object]) -> list:
    """The defined symbols a transcription could have turned into s (same shape, other marks)."""
    out = []
    for g in _variants(parse(s.name)):
        t = defined.get(g)
        if t is not None and t != s and not is_undefined(t) and _shape(t) == _shape(s):
            out.append(t)
    return out


def glyph_index(symbols) -> dict[Glyph, object]:
    """The symbols by their parsed glyphs."""
    out: dict[Glyph, object] = {}
    for s in sorted(symbols, key=str):
        if isinstance(s, sp.Symbol | sp.MatrixSymbol) and not is_undefined(s):
            out.setdefault(parse(s.name), s)
    return out


# ------------------------------------------------------------------ occurrences in an expression tree
Path = tuple[int, ...]


def _children(e) -> tuple:
    if isinstance(e, sp.MatrixBase):
        return tuple(e)
    if isinstance(e, sp.Indexed | sp.IndexedBase):
        return ()
    return e.args


def _rebuild(e, args):
    if isinstance(e, sp.MatrixBase):
        return e.__class__(e.rows, e.cols, list(args))
    return e.func(*args)


def occurrences(expr, want: Callable[[object], bool], path: Path = ()) -> list[tuple[Path, object]]:
    """Positions (paths of argument indices) of the atoms that `want` selects, in preorder."""
    if not isinstance(expr, sp.MatrixBase) and want(expr):
        return [(path, expr)]
    out = []
    for i, a in enumerate(_children(expr)):
        if isinstance(a, sp.Basic):
            out += occurrences(a, want, (*path, i))
    return out


def replace_at(expr, changes: Mapping[Path, object]):
    """expr with the subtrees at the given paths replaced."""
    if () in changes:
        return changes[()]
    kids = _children(expr)
    new = []
    for i, a in enumerate(kids):
        sub = {p[1:]: v for p, v in changes.items() if p[0] == i}
        new.append(replace_at(a, sub) if sub else a)
    return _rebuild(expr, new)


@dataclass(frozen=True)
class Reading:
    """A reading of a printed expression: what it changes (text), the expression it gives, and how many occurrences it
    changes."""
    text: str
    expr: object
    size: int = 0  # how many occurrences it changes (mark readings)


def _ordinal(paths: list[Path], p: Path) -> str:
    return "" if len(paths) == 1 else f" (occurrence {paths.index(p) + 1} of {len(paths)}, in print order)"


def canonical(expr) -> str:
    """A key under which two readings that differ only by the order of terms coincide."""
    e = expr.doit() if isinstance(expr, sp.MatrixExpr) else expr
    return sp.srepr(e)


def glyph_readings(expr, defined: Mapping[Glyph, object]) -> Iterator[Reading]:
    """Each undefined symbol read, everywhere, as a defined glyph twin with the same marks (n1 → η1):
    the typeset paper cannot print a symbol it never defines in a glyph the transcription confuses
    with a defined one, so this reading is the transcription's, not a difference."""
    und = undefined_symbols(expr)
    if not und:
        return
    options = []
    for s in und:
        g = parse(s.name)
        twins = [defined.get(replace(g, base=b)) for b in GLYPH_TWINS.get(g.base, ())]
        twins = [t for t in twins if t is not None and _shape(t) == _shape(s)]
        if not twins:
            return
        options.append([(s, t) for t in twins])
    for choice in itertools.product(*options):
        text = "; ".join(f"the text's {display(s)} (defined nowhere) is {display(t)}" for s, t in choice)
        yield Reading(text, expr.xreplace(dict(choice)))


def mark_readings(expr, defined: Mapping[Glyph, object], max_changes: int = MAX_MARKS) -> Iterator[Reading]:
    """Readings that change the marks of at most `max_changes` occurrences, fewest first; every
    occurrence of an undefined symbol must be read as a defined one."""
    occ = occurrences(expr, lambda a: isinstance(a, sp.Symbol | sp.MatrixSymbol))
    by_sym: dict[object, list[Path]] = {}
    for p, s in occ:
        by_sym.setdefault(s, []).append(p)
    alts = {s: variants_of(s, defined) for s in by_sym}
    forced = [p for p, s in occ if is_undefined(s)]
    if any(not alts[s] for p, s in occ if is_undefined(s)):
        return
    free = [p for p, s in occ if not is_undefined(s) and alts[s]]
    sym_at = dict(occ)
    for k in range(max(len(forced), 1), max_changes + 1):
        for extra in itertools.combinations(free, k - len(forced)):
            paths = [*forced, *extra]
            for picks in itertools.product(*[alts[sym_at[p]] for p in paths]):
                parts = []
                for p, t in zip(paths, picks, strict=True):
                    s = sym_at[p]
                    parts.append(f"{display(s)}{_ordinal(by_sym[s], p)} read as {display(t)} "
                                 f"({describe(parse(s.name), parse(t.name))})")
                yield Reading("; ".join(parts), replace_at(expr, dict(zip(paths, picks, strict=True))), k)


def index_placements(expr) -> Iterator[Reading]:
    """The terms of a sum's summand that do not carry the summation index, moved outside the sum:
    in every such sum at once (an entry-wise formula repeats the placement), then one sum at a time."""
    moves = {}
    for path, node in occurrences(expr, lambda a: isinstance(a, sp.Sum)):
        body, idx = node.function, node.limits[0][0]
        if len(node.limits) != 1 or not isinstance(body, sp.Add):
            continue
        free = [t for t in body.args if not t.has(idx)]
        if free:
            out = sp.Add(*free)
            moves[path] = (sp.Sum(body - out, node.limits[0]) + out, free, idx)
    if not moves:
        return

    def text(items):
        terms = ", ".join(display(t) for _, free, _ in items for t in free)
        idxs = ", ".join(sorted({f"${sp.latex(i)}$" for _, _, i in items}))
        return f"{terms}: free of the summation index {idxs}, placed inside the sum; it belongs outside"

    outermost = {p: m for p, m in moves.items() if not any(q != p and p[:len(q)] == q for q in moves)}
    if len(outermost) > 1:
        yield Reading(text(list(outermost.values())), replace_at(expr, {p: m[0] for p, m in outermost.items()}))
    for p, m in moves.items():
        yield Reading(text([m]), replace_at(expr, {p: m[0]}))


def zero_paddings(env: Mapping[object, object]) -> Iterator[Reading]:
    """Each matrix operand padded with a zero first row or first column (the position of §2.3's
    augmenting 1): env variants, for a printed form whose dimensions force it."""
    for key, val in env.items():
        if not isinstance(val, sp.MatrixBase):
            continue
        for where, padded in (("row", sp.Matrix.vstack(sp.zeros(1, val.cols), val)),
                              ("column", sp.Matrix.hstack(sp.zeros(val.rows, 1), val))):
            yield Reading(f"{display(key)} padded with a zero first {where} "
                          f"({padded.rows}×{padded.cols} instead of {val.rows}×{val.cols})", {**env, key: padded})


@dataclass(frozen=True)
class Convention:
    """A convention the paper states (cite: where), applied to the operands of a printed form."""

    cite: str
    text: str
    apply: Callable[[Mapping[object, object]], dict]


def augment_leading_one(bases: tuple[str, ...]) -> Callable[[Mapping[object, object]], dict]:
    """The operands whose glyph has one of `bases` and no prime (x, σ̂, ...) get a leading 1."""
    def apply(env):
        out = dict(env)
        for key, val in env.items():
            g = parse(getattr(key, "name", str(key)))
            if g.base in bases and not g.prime and isinstance(val, sp.MatrixBase) and val.cols == 1:
                out[key] = sp.Matrix.vstack(sp.ones(1, 1), val)
        return out

    return apply
