"""Gain regions proved: a claim of the claim language over a rectangle of two of its parameters, as cells
that are certified (the claim holds at every gain of the cell), refuted (it fails at every gain of the
cell) or undecided, each cell split in four until it is decided or `depth` is reached.

A cell is decided, in this order:

1. *parametric Sylvester* (exact in the gains, sound in the cell): when the margin is a quadratic form in
   the claim's variables with no premise and the origin excluded, its leading principal minors are
   polynomials in the gains; Arb enclosures over the cell with every minor > 0 certify the cell, one minor
   ≤ 0 on the whole cell refutes it (the form is not positive definite anywhere in it);
2. otherwise the certificate on the claim with the two gains ranged over the cell certifies it; the worst
   sampled point v* at the cell's centre refutes the whole cell when Arb proves margin(v*, ·) ≤ 0 and
   premise(v*, ·) > 0 over the cell. (The face reduction needs homogeneity in all the certificate's
   variables, the gains included, so a claim that needs it stays undecided near the origin here.)

The fractions are of the rectangle's area; nothing is counted as decided that was not proved.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from .. import progress
from ..model import expressions
from . import claim_language
from .claim_language import ClaimTable
from .intervals import compile_interval, interval
from .methods import Inequality, certificate, exact_number, homogeneous_degree, numpy_functions, sample_box

NO_EXPECTATION = {"expected": None, "when": None, "otherwise": None}  # a cell's claim predicts nothing


@dataclass
class Cell:
    """One cell [x0, x1] × [y0, y1] and how it was decided (verdict 1 holds, −1 fails, 0 undecided)."""
    x: tuple[float, float]
    y: tuple[float, float]
    verdict: int
    how: str

    def area(self) -> float:
        """The cell's area in the gain plane."""
        return (self.x[1] - self.x[0]) * (self.y[1] - self.y[0])

    def to_json(self) -> list:
        """[x0, x1, y0, y1, verdict, how] with the ends to 12 digits."""
        return [float(f"{v:.12g}") for v in (*self.x, *self.y)] + [self.verdict, self.how]


class _Sylvester:
    """The leading minors of the margin's Hessian in the claim's variables, as Arb functions of the two gains."""

    def __init__(self, claim: Inequality, gx: sp.Symbol, gy: sp.Symbol):
        vs = [v for v in claim.variables if v not in (gx, gy)]
        self.ok = False
        if claim.premise is not None or not claim.homogeneous or not claim.strict:
            return
        if not all(lo < 0 < hi for v, (lo, hi) in zip(claim.variables, claim.domain, strict=True) if v in vs):
            return
        if not claim.margin.is_polynomial(*vs):
            return
        degree, _ = homogeneous_degree(claim.margin, vs, [d for v, d in zip(claim.variables, claim.domain,
                                                                            strict=True) if v in vs])
        if degree != 2:
            return
        H = sp.hessian(claim.margin, vs)
        if H.free_symbols - {gx, gy}:
            return
        # factored: a linear factor such as k1 − k2/4 is enclosed exactly, so only cells it crosses stay open
        self.minors = [compile_interval(sp.factor(H[:k, :k].det()), [gx, gy]) for k in range(1, H.rows + 1)]
        self.ok = True

    def decide(self, cx, cy) -> tuple[int, str] | None:
        balls = [interval(*cx), interval(*cy)]
        values = [m(balls) for m in self.minors]
        if all(v > 0 for v in values):
            return 1, "Sylvester in the gains"
        if any(v <= 0 for v in values):
            return -1, "Sylvester in the gains"
        return None


def gain_region(table: ClaimTable, values: Mapping[str, float], axes: Mapping[str, tuple[float, float]],
                n: int = 12, depth: int = 4, max_boxes: int = 4000, samples: int = 4000, seed: int = 0,
                max_cells: int = 20_000, src: str = "<gain map>") -> dict:
    """The claim `table` over the rectangle `axes` (two parameter names -> [lo, hi]) on an n × n grid of cells,
    each refined to `depth` (and no more than `max_cells` cells decided or left); other parameters from
    `values`. The certificate of a cell gets `max_boxes` boxes; a refutation starts from the worst of `samples`
    points at the cell's centre. Returns the cells, the certified, refuted and undecided area fractions and how
    many cells each technique decided."""
    (nx, (x0, x1)), (ny, (y0, y1)) = axes.items()
    gx, gy = claim_language.parameter_symbol(nx), claim_language.parameter_symbol(ny)

    params = dict(table.parameters, **{nx: (x0, x1), ny: (y0, y1)})
    general = claim_language.build(table.model_copy(update={"parameters": params, **NO_EXPECTATION}), values, src)
    ix, iy = general.variables.index(gx), general.variables.index(gy)
    syl = _Sylvester(general, gx, gy)
    mf = compile_interval(general.margin, general.variables)
    pf = compile_interval(general.premise, general.variables) if general.premise is not None else None
    fn = numpy_functions(general)
    others = [i for i in range(len(general.variables)) if i not in (ix, iy)]
    inner = tuple(general.domain[i] for i in others)

    def on_cell(cx, cy) -> Inequality:
        dom = list(general.domain)
        dom[ix], dom[iy] = tuple(cx), tuple(cy)
        return replace(general, domain=tuple(dom), reduction=None)

    def witness(cx, cy) -> list | None:
        """The worst sampled point of the claim's variables at the cell's centre gains (premise holding)."""
        X = sample_box(np.random.default_rng(seed), inner, samples)
        full = np.empty((samples, len(general.variables)))
        full[:, others] = X
        full[:, ix], full[:, iy] = (cx[0] + cx[1]) / 2, (cy[0] + cy[1]) / 2
        with np.errstate(all="ignore"):
            m, p = (np.broadcast_to(np.asarray(a, dtype=float), (samples,)) for a in fn(*full.T))
        score = np.where((p > 0) & np.isfinite(m), m, np.inf)
        i = int(np.argmin(score))
        return full[i].tolist() if score[i] <= 0 else None

    def decide(cx, cy) -> tuple[int, str]:
        if syl.ok:
            d = syl.decide(cx, cy)
            return d if d is not None else (0, "undecided")
        r = certificate(on_cell(cx, cy), max_boxes=max_boxes)
        if r.verdict == "holds":
            return 1, f"certificate ({r.technique})"
        v = witness(cx, cy)
        if v is not None:
            balls = [interval(x, x) for x in v]
            balls[ix], balls[iy] = interval(*cx), interval(*cy)
            M = mf(balls)
            P = pf(balls) if pf else None
            bad = (M <= 0) if general.strict else (M < -general.tol)
            if bad and (P is None or P > 0):
                return -1, "counterexample held over the cell"
        return 0, "undecided"

    cells: list[Cell] = []
    counts: dict[str, int] = {}
    xs = [x0 + (x1 - x0) * i / n for i in range(n + 1)]
    ys = [y0 + (y1 - y0) * j / n for j in range(n + 1)]
    todo = [((xs[i], xs[i + 1]), (ys[j], ys[j + 1]), 0) for i in range(n) for j in range(n)]
    with progress.stage(f"gain map of {table.id}: {n}×{n} cells, depth {depth}"):
        while todo:
            cx, cy, d = todo.pop()
            verdict, how = decide(cx, cy)
            if verdict == 0 and d < depth and len(cells) + len(todo) + 4 <= max_cells:
                mx, my = (cx[0] + cx[1]) / 2, (cy[0] + cy[1]) / 2
                todo += [(a, b, d + 1) for a in ((cx[0], mx), (mx, cx[1])) for b in ((cy[0], my), (my, cy[1]))]
                continue
            counts[how] = counts.get(how, 0) + 1
            cells.append(Cell(cx, cy, verdict, how))
    cells.sort(key=lambda c: (c.x, c.y))
    cx_mid = [(xs[i] + xs[i + 1]) / 2 for i in range(n)]
    cy_mid = [(ys[j] + ys[j + 1]) / 2 for j in range(n)]
    sampled = [[1 if witness((a, a), (b, b)) is None else -1 for b in cy_mid] for a in cx_mid]
    expect = None
    if table.when is not None:
        cond, strict = expressions.parse_condition(table.when, {k: claim_language.parameter_symbol(k) for k in
                                                                 {*values, nx, ny}}, f"{src}: claim {table.id}, when")
        fixed = {claim_language.parameter_symbol(k): exact_number(float(v)) for k, v in values.items()
                 if k not in (nx, ny)}
        cond_f = sp.lambdify((gx, gy), cond.xreplace(fixed), "math")  # a consistency check, in floats

        def when(a: float, b: float) -> bool:
            v = cond_f(a, b)
            return bool(v > 0) if strict is not False else bool(v >= 0)

        expect = [[1 if when(a, b) else -1 for b in cy_mid] for a in cx_mid]
        contradicts = sum(1 for c in cells if c.verdict != 0 and any(
            when(a, b) != (c.verdict == 1) for a in c.x for b in c.y))
    total = (x1 - x0) * (y1 - y0)
    frac = {k: sum(c.area() for c in cells if c.verdict == v) / total
            for k, v in (("certified", 1), ("refuted", -1), ("undecided", 0))}
    return {"claim": table.id, "axes": [nx, ny], "x": [x0, x1], "y": [y0, y1], "n": n, "depth": depth,
            "cells": [c.to_json() for c in cells], "fractions": {k: float(f"{v:.6g}") for k, v in frac.items()},
            "techniques": dict(sorted(counts.items())), "centres": [cx_mid, cy_mid], "sampling": sampled,
            "expected": expect, "when": table.when, "contradicts": None if expect is None else contradicts,
            "sampling_agrees": None if expect is None else float(np.mean(np.array(sampled) == np.array(expect)))}
