"""The closed loop reports its own shape (state names, law states, sizes), and a scenario answers the same from
the declarations alone, without building the loop."""

from __future__ import annotations

from dataclasses import replace

import pytest

from nnstab_sym.model import dynamics
from nnstab_sym.model.platforms import BUILTIN, get_platform
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import closed_loop, design, integrate, scenario
from nnstab_sym.simulation.integrate import initial_state

DESIGNS = sorted((verify_dir() / "designs").glob("*.toml"))
N_H = 2  # small: the shape's sizes are checked at the design's N_h from the same formula


@pytest.mark.parametrize("path", DESIGNS, ids=lambda p: p.stem)
def test_the_built_loop_has_the_shape_the_declarations_give(path):
    sc = replace(design.load(path), n_hidden=N_H)
    if sc.platform_decl.paper_base:
        loop = closed_loop.build(sc.law, N_H, sc.curve)
    else:
        loop = closed_loop.build_tracking(sc.platform_ref, N_H, sc.curve)
    shape = closed_loop.loop_shape(sc.platform_decl, sc.law, N_H)
    assert loop.shape == shape == sc.shape
    assert shape.names == tuple(str(s) for s in loop.state)
    assert shape.n_state == loop.n_state == sc.n_state == len(initial_state(sc))
    assert shape.names[shape.i_w] == "W_0_0" and shape.names[shape.i_w + shape.n_w] == "V_0_0"


def test_the_law_states_are_the_laws_and_the_paper_loops():
    paper, omni = get_platform("diffdrive"), get_platform("omni")
    assert {law: [s.name for s in r.states] for law, r in closed_loop.LAW_RECORDS.items()} == {
        "smooth": ["x_r"], "exponential": ["x_r"], "smooth-blend": ["x_r"], "tracking": [], "path": ["lambda_p"]}
    assert closed_loop.loop_shape(paper, "tracking", 10).extra == ("x_r",)  # the paper's 98 states for every law
    assert closed_loop.loop_shape(omni, "tracking", 10).extra == ()
    s = closed_loop.loop_shape(paper, "path", 10)
    assert (s.n_q, s.n_nu, s.extra, s.extra_initial, s.n_state) == (3, 2, ("lambda_p",), ("lambda0",), 98)
    assert [n for n in BUILTIN if get_platform(n).paper_base] == ["diffdrive"]
    assert closed_loop.platform_laws(omni) == ("tracking",) and closed_loop.platform_laws(paper) == \
        closed_loop.TASK_LAWS


def test_a_scenario_answers_its_shape_without_building(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the loop was built to answer a shape question")

    # every way to a loop (a cached one too): building, deriving the plant, lowering
    for module, names in ((closed_loop, ("assemble", "build", "build_tracking", "_build_tracking", "derive")),
                          (dynamics, ("derive",)), (integrate, ("compiled", "compiled_for", "compiled_platform")),
                          (scenario, ("build", "build_tracking", "compiled_for"))):
        for name in names:
            if hasattr(module, name):
                monkeypatch.setattr(module, name, refuse)
    for path in DESIGNS:
        sc = design.load(path)
        assert sc.shape.n_state == sc.n_state and sc.shape.names[:sc.shape.n_q] == tuple(
            str(q) for q in sc.platform_decl.q)
