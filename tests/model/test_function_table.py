"""The functions of the expression language are one record each (nnstab_sym.model.function_table): a new function
is one record, and a claim that calls it is verified by every method; every record is complete and its rules agree
with SymPy."""

from __future__ import annotations

import math
import os
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from nnstab_sym.api import verify_claim
from nnstab_sym.model import function_table, lowering
from nnstab_sym.model.function_table import Function
from nnstab_sym.verification import claim_language
from nnstab_sym.verification.intervals import compile_enclosure, interval


class Cube(sp.Function):
    """A newcomer's function: cube(x) = x³, a SymPy head of its own (so every back end needs its rule)."""

    nargs = 1


CUBE = Function("cube", 1, Cube, head=Cube, doc="x³",
                casadi=lambda lower, x: lower(x) * lower(x) * lower(x),  # CasADi, and so the generated C
                arb=lambda x: x**3, numpy=lambda x: np.asarray(x, dtype=float) ** 3, double=lambda x: x**3)


@pytest.fixture
def cube():
    """CUBE registered for the test: this record is all a new function takes."""
    function_table.register(CUBE)
    yield CUBE
    if "cube" in function_table.RECORDS:  # a test that failed half-way may have left it out
        function_table.unregister("cube")


def _claim(box):
    table = {"id": "cube.pos", "margin": "cube(x) + 1 > 0", "variables": {"x": list(box)}}
    return claim_language.build(table, {}, "test.toml")


@pytest.mark.parametrize("box, verdict", [((-0.9, 2.0), "holds"), ((-2.0, 1.0), "fails")])
def test_a_new_function_is_verified_by_every_method(cube, box, verdict):
    claim = _claim(box)
    assert claim.margin.has(Cube)  # the record's SymPy head, not x**3
    results = verify_claim(claim, samples=2000, starts=2)
    assert {r.method: r.verdict for r in results} == {"sampling": verdict, "falsification": verdict,
                                                      "certificate": verdict}
    if verdict == "fails":
        assert all(r.counterexample["x"] < -1 for r in results)
    else:
        assert results[-1].technique.startswith("Arb")  # the record's interval rule decided it


def test_a_new_function_lowers_to_casadi_and_c(cube, tmp_path):
    x = sp.Symbol("x", real=True)
    f = lowering.function("f", [("x", [x])], [("y", Cube(x) - 1)])
    assert float(f(2.0)) == 7.0
    cc = shutil.which(os.environ.get("CC", "gcc"))
    if cc is None:
        pytest.skip("no C compiler")
    cg = ca.CodeGenerator("cube_f.c")
    cg.add(f)
    cg.generate(str(tmp_path) + os.sep)
    subprocess.run([cc, "-shared", "-fPIC", "-O1", "cube_f.c", "-o", "cube_f.so"], cwd=tmp_path, check=True)
    compiled = ca.external("f", str(tmp_path / "cube_f.so"))
    assert float(compiled(2.0)) == 7.0 and float(compiled(-0.5)) == -1.125


def test_unknown_and_unregistered_functions_are_one_line(cube):
    function_table.unregister("cube")
    with pytest.raises(Exception, match=r"unknown function 'cube' \(known: abs, atan, atan2"):
        _claim((0.0, 1.0))
    function_table.register(CUBE)


def test_a_record_is_checked_complete():
    class Half(sp.Function):
        nargs = 1

    with pytest.raises(TypeError, match="'half': no arb, numpy rule"):
        function_table.register(Function("half", 1, Half, head=Half, casadi="sin", double="sin"))
    with pytest.raises(TypeError, match="a composite, but its SymPy form uses Half"):
        function_table.register(Function("twice_half", 1, lambda a: 2 * Half(a)))
    with pytest.raises(TypeError, match="a domain other than"):
        function_table.register(Function("half", 1, Half, head=Half, casadi="sin", arb="sin", numpy="sin",
                                         double="sin", domain="a > 0"))
    with pytest.raises(TypeError, match="not a new identifier"):
        function_table.register(Function("sin", 1, sp.sin))
    assert "half" not in function_table.RECORDS and "twice_half" not in function_table.RECORDS


POINTS = {1: [(-0.7,), (0.3,), (1.9,)], 2: [(0.4, -1.3), (-0.5, 0.8), (2.0, 0.1)]}


@pytest.mark.parametrize("name", list(function_table.RECORDS))
def test_every_records_rules_agree_with_sympy(name):
    rec = function_table.RECORDS[name]
    k = max(abs(rec.arity), 1) if rec.arity > 0 else 2
    xs = sp.symbols(f"x0:{k}", real=True)
    expr = rec.sympy(*xs)
    if rec.head is not None:
        assert isinstance(expr, rec.head)
    low = lowering.function("f", [("x", list(xs))], [("y", expr)])
    numpy_f = sp.lambdify(xs, expr, modules=[function_table.numpy_namespace(), "numpy"])
    arb_f = compile_enclosure(expr, xs)
    for p in POINTS[k]:
        p = tuple(abs(v) for v in p) if name in ("log", "sqrt") else p
        want = float(expr.subs(dict(zip(xs, p, strict=True))).evalf(30))
        assert float(low(list(p))) == pytest.approx(want, rel=1e-13), "casadi"
        assert float(numpy_f(*p)) == pytest.approx(want, rel=1e-13), "numpy"
        ball, status = arb_f([interval(v, v) for v in p])
        assert status == function_table.DEFINED, "arb"
        assert abs(float(ball.mid()) - want) <= 1e-13 * max(1.0, abs(want)) and float(ball.rad()) < 1e-10, "arb"
        if rec.head is not None:
            assert function_table.double_rule(rec)(*p) == pytest.approx(want, rel=1e-13), "double"
    assert not math.isnan(want)


class Least(sp.Function):
    """An n-ary head of a test (SymPy's Min under another name): its rules take two arguments, folded."""


def test_an_n_ary_function_is_folded_in_every_back_end():
    rec = Function("least", -2, Least, head=Least, casadi="fmin", numpy="minimum", double=min,
                   arb=lambda a, b: a.lower().min(b.lower()).union(a.upper().min(b.upper())))
    function_table.register(rec)
    try:
        x, y = sp.symbols("x y", real=True)
        assert function_table.numpy_namespace()["Least"](3.0, 1.0, 2.0) == 1.0  # np.minimum's third is no `out`
        assert float(lowering.function("f", [("x", [x, y])], [("y", Least(x, y, 2))])([3.0, 1.5])) == 1.5
        table = {"id": "least", "margin": "least(x, y, 2) + 1.5 > 0", "variables": {"x": [-1, 1], "y": [-1, 3]}}
        claim = claim_language.build(table, {}, "test.toml")
        assert {r.verdict for r in verify_claim(claim, samples=500, starts=2)} == {"holds"}
        table["margin"] = "least(x, y, 2) + 0.5 > 0"
        claim = claim_language.build(table, {}, "test.toml")
        assert {r.verdict for r in verify_claim(claim, samples=500, starts=2)} == {"fails"}
    finally:
        function_table.unregister("least")
