"""Lowering cost in N_h: the SX instructions of the paper loop's right-hand side and RK4 step grow linearly in the
number of hidden neurons and stay within 1.1× of the same loop written by hand in CasADi
(tests/simulation/hand_loop.py),
which it equals numerically.

Measured (``python -m pytest tests/simulation/test_lowering_scaling.py -s`` prints the table), SX instructions
ours / hand:
rhs 733 / 831, 1208 / 1366, 2158 / 2436, 5008 / 5646 and RK4 step 3008 / 3066, 5118 / 5176, 9338 / 9396,
21998 / 22056 at N_h = 5, 10, 20, 50: 95 rhs instructions per neuron, exactly linear."""

from __future__ import annotations

import numpy as np
import pytest
from hand_loop import hand_rhs

from nnstab_sym.simulation import integrate as sim
from nnstab_sym.simulation.closed_loop import params_spec

N_HIDDEN = (5, 10, 20, 50)


def _params(rng) -> np.ndarray:
    """Parameters around the defaults, every term on: a CoM offset, friction, a disturbance, random switches."""
    p = np.array([q.default for q in params_spec()])
    names = [q.name for q in params_spec()]
    for name, v in {"d": 0.1, "fv_1": 1.0, "fv_2": 0.5, "fc_1": 0.5, "fc_2": 0.2, "dist_1": 0.5, "dist_2": 0.2,
                    "m": 15.0}.items():
        p[names.index(name)] = v
    for name in ("c_nn", "c_or", "c_ff", "c_fb", "c_rob"):
        p[names.index(name)] = rng.uniform(0, 1)
    return p


@pytest.fixture(scope="module")
def counts():
    rows = {}
    for nh in N_HIDDEN:
        comp, hand = sim.compiled("smooth", nh), hand_rhs(nh)
        rows[nh] = (comp, hand, comp.rhs.n_instructions(), hand.n_instructions(), comp.step.n_instructions(),
                    sim.rk4(hand, "hand_step").n_instructions())
    print("\nN_h  rhs ours/hand  step ours/hand")
    for nh, (*_f, a, b, c, d) in rows.items():
        print(f"{nh:3d}  {a:6d}/{b:6d}  {c:6d}/{d:6d}")
    return rows


@pytest.mark.parametrize("nh", N_HIDDEN)
def test_the_hand_written_loop_is_the_same_loop(counts, nh):
    comp, hand, *_ = counts[nh]
    rng = np.random.default_rng(nh)
    for _ in range(10):
        x = rng.uniform(-1, 1, comp.model.n_state)
        x[2] = rng.uniform(0.1, 1.5)  # θ away from 0, where (21)'s sin e3/e3 switches to its series
        t, p = rng.uniform(0, 10), _params(rng)
        ours, theirs = (np.array(f(x, t, p)).ravel() for f in (comp.rhs, hand))
        assert np.allclose(ours, theirs, rtol=1e-12, atol=1e-12), np.max(np.abs(ours - theirs))


@pytest.mark.parametrize("nh", N_HIDDEN)
def test_instructions_within_1_1_of_the_hand_written_graph(counts, nh):
    *_f, rhs, rhs_hand, step, step_hand = counts[nh]
    assert rhs <= 1.1 * rhs_hand and step <= 1.1 * step_hand


def test_instructions_grow_linearly_in_n_hidden(counts):
    """The counts at 20 and 50 lie on the line through 5 and 10 (within 2 %): no term quadratic in N_h."""
    for col in (2, 4):
        a, b = counts[5][col], counts[10][col]
        slope = (b - a) / 5
        for nh in (20, 50):
            assert counts[nh][col] <= 1.02 * (a + slope * (nh - 5)), (col, nh, counts[nh][col])
