"""Stages (named intermediates), the straight-line program built from them, and the grouped
tuning laws against (43) as printed (with the conformed σ̂′ of (44))."""

import numpy as np
import sympy as sp

from nnstab_sym.audit import printed as pr
from nnstab_sym.model import lowering
from nnstab_sym.model import neural_net as nn
from nnstab_sym.model.staging import Stages
from nnstab_sym.model.symbols import kappa
from nnstab_sym.simulation import closed_loop as cl

x, y, z, th = sp.symbols("x y z theta", real=True)


def test_trivial_entries_stay_expressions():
    S = Stages()
    e = S.define("e", sp.Matrix([-th, x + y, 3]))
    assert e[0] == -th and e[2] == 3 and e[1].name == "_e_1"
    assert sp.cos(e[0]) == sp.cos(th)  # SymPy still simplifies cos(−θ)
    assert len(S) == 1


def test_program_keeps_needed_stages_in_dependency_order():
    S = Stages()
    a = S.define("a", x + 1)
    S.define("b", a * y)  # not needed by the output below
    c = S.define("c", sp.sin(a) ** 2 + a)
    assignments, (out,) = lowering.program([c * z + a], S)
    names = [str(s) for s, _ in assignments]
    assert "_b" not in names
    assert names.index("_a") < names.index("_c")
    f = sp.lambdify([x, z], [out], cse=lambda es: lowering.program(es, S))
    ref = sp.lambdify([x, z], [S.explicit(c * z + a)])
    for xv, zv in [(0.3, -1.2), (2.0, 0.5)]:
        assert np.isclose(f(xv, zv)[0], ref(xv, zv)[0], rtol=1e-15)


def test_stage_names_do_not_collide():
    S = Stages()
    S.define("a", x + 1)
    try:
        S.define("a", x + 2)
    except ValueError:
        return
    raise AssertionError("a stage defined twice was accepted")


def _sym(name, r, c):
    return sp.Matrix(r, c, lambda i, j: sp.Symbol(f"{name}{i}{j}", real=True))


def test_grouped_tuning_laws_are_43_as_printed_with_conformed_sigma_prime():
    nh, n_in = 3, 4
    W, V = _sym("W", nh + 1, 2), _sym("V", n_in, nh)
    xa = nn.augment(_sym("x", n_in - 1, 1))
    ec, en = _sym("e", 2, 1), sp.Symbol("en", positive=True)
    F = sp.diag(*sp.symbols(f"f0:{nh + 1}", positive=True))  # diagonal, not only scalar gains
    G = sp.diag(*sp.symbols(f"g0:{n_in}", positive=True))
    s = nn.augment(_sym("s", nh, 1))
    sp_aug = nn.sigma_prime_of(_sym("d", nh, 1))
    W_dot, V_dot = nn.tuning(W, V, xa, ec, F, G, kappa, en, s, sp_aug)
    assert sp.expand(W_dot - pr.eq43a(F, s, sp_aug, V, xa, ec, W, en)) == sp.zeros(nh + 1, 2)
    assert sp.expand(V_dot - pr.eq43b(G, sp_aug, W, V, xa, ec, en)) == sp.zeros(n_in, nh)
    staged = Stages()
    W_s, V_s = nn.tuning(W, V, xa, ec, F, G, kappa, en, s, sp_aug, staged.define)
    assert len(staged) > 0
    assert sp.expand(staged.explicit(W_s) - W_dot) == sp.zeros(nh + 1, 2)
    assert sp.expand(staged.explicit(V_s) - V_dot) == sp.zeros(n_in, nh)


def test_closed_loop_rhs_is_written_in_stages():
    m = cl.build("smooth")
    names = {str(s) for s, _ in m.stages}
    assert {"_e_c_0", "_sigma_0", "_f_hat_0", "_tau_0", "_Z_norm", "_backprop_0"} <= names
    stage_syms = {s for s, _ in m.stages}
    assert m.rhs.free_symbols & stage_syms
    assert not m.rhs_explicit.free_symbols & stage_syms
