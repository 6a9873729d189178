"""Boxes contracted with a claim's premise: forward–backward interval propagation (HC4-revise).

A premise g(v) > 0 (a conjunction ``Min(g1, g2, ...) > 0`` part by part) says where a claim is stated; a box's
points where g ≤ 0 are vacuous. :func:`compile_contractor` turns g into a contractor: the forward pass encloses
every node of g's tree over the box; the backward pass intersects the root with [0, ∞) and projects each node's
range back onto its children (sums, products, integer powers, square roots, the variables), so a variable's range
shrinks to what some point with g ≥ 0 may need. Every operation is rounded outward (the float result moved one ulp
away, a root or power several), so the contracted box holds every point of the box where g ≥ 0: the cut-off part
is vacuous, soundly. A node of another kind is enclosed forward (:func:`.intervals.compile_interval`) and not
projected. Used by the certificate only where the premise is defined on the whole box (else the cut-off part might
hold points where the claim is undefined).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import sympy as sp

from .intervals import compile_interval, interval

Iv = tuple[float, float]
INF = math.inf
PASSES = 3


def _down(x: float, k: int = 1) -> float:
    for _ in range(k):
        x = math.nextafter(x, -INF)
    return x


def _up(x: float, k: int = 1) -> float:
    for _ in range(k):
        x = math.nextafter(x, INF)
    return x


def _safe(lo: float, hi: float) -> Iv:
    """An interval with no NaN end (inf − inf): the whole line then."""
    return (-INF, INF) if (math.isnan(lo) or math.isnan(hi)) else (lo, hi)


def _add(a: Iv, b: Iv) -> Iv:
    return _safe(_down(a[0] + b[0]), _up(a[1] + b[1]))


def _sub(a: Iv, b: Iv) -> Iv:
    return _safe(_down(a[0] - b[1]), _up(a[1] - b[0]))


def _mul(a: Iv, b: Iv) -> Iv:
    ps = []
    for x in a:
        for y in b:
            p = 0.0 if (x == 0 or y == 0) else x * y
            ps.append(p)
    if any(math.isnan(p) for p in ps):
        return -INF, INF
    return _down(min(ps)), _up(max(ps))


def _div(a: Iv, b: Iv) -> Iv:
    if b[0] <= 0 <= b[1]:
        return -INF, INF
    inv = (_down(1.0 / b[1]), _up(1.0 / b[0]))
    return _mul(a, inv)


def _meet(a: Iv, b: Iv) -> Iv | None:
    lo, hi = max(a[0], b[0]), min(a[1], b[1])
    return (lo, hi) if lo <= hi else None


def _hull(a: Iv | None, b: Iv | None) -> Iv | None:
    if a is None:
        return b
    if b is None:
        return a
    return min(a[0], b[0]), max(a[1], b[1])


def _powi(a: Iv, n: int) -> Iv:
    """a**n for an integer n ≥ 1, by repeated outward-rounded products (even powers from |a|)."""
    if n % 2 == 0:
        lo = 0.0 if a[0] <= 0 <= a[1] else min(abs(a[0]), abs(a[1]))
        hi = max(abs(a[0]), abs(a[1]))
        a = (lo, hi)
    r = a
    for _ in range(n - 1):
        r = _mul(r, a)
    return r


def _root(x: float, n: int, up: bool) -> float:
    """An outward-rounded n-th root of x ≥ 0 (odd n: any sign)."""
    if math.isinf(x):
        return x
    r = math.copysign(abs(x) ** (1.0 / n), x)
    return _up(r, 4) if up else _down(r, 4)


class _Node:
    __slots__ = ("kind", "children", "value", "extra")

    def __init__(self, kind: str, children: list[int], value: Callable | None = None, extra=None):
        self.kind, self.children, self.value, self.extra = kind, children, value, extra


def _constant(c: sp.Expr) -> Iv:
    """A real constant's float, one ulp out on each side (the float is the nearest one)."""
    f = float(c)
    return _down(f), _up(f)


def compile_contractor(premise: sp.Expr, symbols: Sequence[sp.Symbol]) -> Callable[[list[Iv]], list[Iv] | None]:
    """The contractor of `premise` > 0 over boxes of `symbols`: box -> the contracted box, or None when no point of
    the box has premise ≥ 0."""
    index = {s: i for i, s in enumerate(symbols)}
    nodes: list[_Node] = []
    memo: dict[sp.Expr, int] = {}

    def build(e: sp.Expr) -> int:
        if e in memo:
            return memo[e]
        if e.is_Symbol and e in index:
            n = _Node("var", [], extra=index[e])
        elif e.is_number and e.is_real:
            n = _Node("const", [], extra=_constant(e))
        elif isinstance(e, sp.Add):
            n = _Node("add", [build(a) for a in e.args])
        elif isinstance(e, sp.Mul):
            n = _Node("mul", [build(a) for a in e.args])
        elif isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp >= 1:
            n = _Node("pow", [build(e.base)], extra=int(e.exp))
        elif isinstance(e, sp.Pow) and e.exp == sp.Rational(1, 2):
            n = _Node("sqrt", [build(e.base)])
        else:  # enclosed forward only
            f = compile_interval(e, symbols)
            n = _Node("opaque", [], value=f)
        nodes.append(n)
        memo[e] = len(nodes) - 1
        return memo[e]

    parts = list(premise.args) if isinstance(premise, sp.Min) else [premise]
    roots = [build(p) for p in parts]

    def forward(box: list[Iv]) -> list[Iv]:
        vals: list[Iv] = []
        balls = None
        for n in nodes:
            k = n.kind
            if k == "var":
                v = box[n.extra]
            elif k == "const":
                v = n.extra
            elif k == "add":
                v = vals[n.children[0]]
                for c in n.children[1:]:
                    v = _add(v, vals[c])
            elif k == "mul":
                v = vals[n.children[0]]
                for c in n.children[1:]:
                    v = _mul(v, vals[c])
            elif k == "pow":
                v = _powi(vals[n.children[0]], n.extra)
            elif k == "sqrt":
                a = vals[n.children[0]]
                v = (0.0 if a[0] <= 0 else _down(math.sqrt(a[0]), 2), INF if a[1] == INF else
                     _up(math.sqrt(max(a[1], 0.0)), 2))
            else:
                if balls is None:
                    balls = [interval(lo, hi) for lo, hi in box]
                b = n.value(balls)
                if b.is_finite():
                    v = (_down(float(b.lower())), _up(float(b.upper())))
                else:
                    v = (-INF, INF)
            vals.append(v)
        return vals

    def backward(vals: list[Iv], box: list[Iv]) -> list[Iv] | None:
        rng: list[Iv | None] = list(vals)
        for r in roots:
            rng[r] = _meet(rng[r], (0.0, INF))
            if rng[r] is None:
                return None
        for i in range(len(nodes) - 1, -1, -1):
            n, t = nodes[i], rng[i]
            if t is None:
                return None
            k = n.kind
            if k == "var":
                nb = _meet(box[n.extra], t)
                if nb is None:
                    return None
                box[n.extra] = nb
            elif k == "add":
                ch = n.children
                for j, c in enumerate(ch):
                    rest = (0.0, 0.0)
                    for m, o in enumerate(ch):
                        if m != j:
                            rest = _add(rest, rng[o])
                    rng[c] = _meet(rng[c], _sub(t, rest))
                    if rng[c] is None:
                        return None
            elif k == "mul":
                ch = n.children
                for j, c in enumerate(ch):
                    rest = (1.0, 1.0)
                    for m, o in enumerate(ch):
                        if m != j:
                            rest = _mul(rest, rng[o])
                    if not (rest[0] <= 0 <= rest[1]):
                        rng[c] = _meet(rng[c], _div(t, rest))
                        if rng[c] is None:
                            return None
            elif k == "pow":
                c, p = n.children[0], n.extra
                if p % 2 == 1:
                    r = (_root(t[0], p, False), _root(t[1], p, True))
                    rng[c] = _meet(rng[c], r)
                else:
                    tt = _meet(t, (0.0, INF))
                    if tt is None:
                        return None
                    r = (max(0.0, _root(tt[0], p, False)), _root(tt[1], p, True))
                    rng[c] = _hull(_meet(rng[c], r), _meet(rng[c], (-r[1], -r[0])))
                if rng[c] is None:
                    return None
            elif k == "sqrt":
                c = n.children[0]
                tt = _meet(t, (0.0, INF))
                if tt is None:
                    return None
                sq = _powi((tt[0], tt[1]), 2)
                rng[c] = _meet(rng[c], (sq[0] if tt[0] > 0 else -INF, sq[1]))
                if rng[c] is None:
                    return None
        return box

    def contract(box: list[Iv]) -> list[Iv] | None:
        box = [tuple(map(float, b)) for b in box]
        for _ in range(PASSES):
            before = list(box)
            out = backward(forward(box), list(box))
            if out is None:
                return None
            box = out
            if box == before:
                break
        return box

    return contract
