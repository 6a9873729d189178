"""The law records (closed_loop.LAW_RECORDS) say which of the paper loop's gains a law does not read; a design
that gives one is refused (it would change nothing). The records are checked against the built loops: the CasADi
right-hand side's structural dependence on each entry of p."""

from __future__ import annotations

import pytest

from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import closed_loop as cl
from nnstab_sym.simulation import design
from nnstab_sym.simulation.integrate import compiled_for

GAINS = ("k1", "k2", "k3", "k5", "eps")  # the paper loop's gains, in one vector for every law
#: what a loop does not read but its metrics do: the exponential law's ε-ball
METRICS_ONLY = {"exponential": {"eps"}}


@pytest.mark.parametrize("name", ["paper-smooth", "paper-exponential", "paper-smooth-switch", "tracking-figure-eight",
                                  "path-figure-eight"])
def test_the_gains_a_law_does_not_read_are_the_ones_its_loop_does_not_depend_on(name):
    sc = design.load(verify_dir() / "designs" / f"{name}.toml")
    f = compiled_for(sc).rhs
    depends = dict(zip((p.name for p in sc.spec()), f.which_depends("p", ["xdot"], 1, False), strict=True))
    unread = {g for g in GAINS if not depends[g]} - METRICS_ONLY.get(sc.law, set())
    assert set(cl.LAW_RECORDS[sc.law].unread) == unread, sc.law
    assert any(depends[g] for g in GAINS)  # the check sees a dependence at all
