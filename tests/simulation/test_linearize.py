"""The linearised closed loop (nnstab_sym/simulation/linearize.py): A, B, C, D against central finite differences of
the simulator's own lowered right-hand side and outputs, and the python-control StateSpace built from them."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import nnstab_sym as ns
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import integrate
from nnstab_sym.simulation.linearize import Linearization, linearize

H = 1e-6  # central differences: error ~ h²·f''' + eps·|f|/h, below 1e-9 of a row here
RTOL = 1e-6


def _design(name: str):
    return ns.load_design(verify_dir() / "designs" / f"{name}.toml")


def _p(sc, controller="nn", dist=(0.0, 0.0)):
    """The simulator's parameter vector with the disturbance's amplitudes set (the linearisation's input)."""
    p = integrate.param_vector(sc, controller)
    names = [q.name for q in sc.spec()]
    for i, a in enumerate(dist):
        p[names.index(f"dist_{i + 1}")] = a
    return p


def _central(f, x0: np.ndarray) -> np.ndarray:
    """∂f/∂x by central differences, column by column."""
    cols = []
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = H
        cols.append((np.asarray(f(x0 + e)).ravel() - np.asarray(f(x0 - e)).ravel()) / (2 * H))
    return np.column_stack(cols)


def _disturbance_fd(f, t: float, n: int, dist_w: float) -> np.ndarray:
    """∂ẋ/∂τ̄_d,i: the loop's rate with dist_i = ±h, over 2h·sin(dist_w t) (channel 1) or cos (channel 2)."""
    cols = []
    for i in range(n):
        shape = np.sin(dist_w * t) if i % 2 == 0 else np.cos(dist_w * t)
        plus, minus = np.zeros(n), np.zeros(n)
        plus[i], minus[i] = H, -H
        cols.append((np.asarray(f(plus)).ravel() - np.asarray(f(minus)).ravel()) / (2 * H * shape))
    return np.column_stack(cols)


def mismatch(J: np.ndarray, fd: np.ndarray) -> float:
    """The largest |J − fd| relative to the largest entry of its row of fd (inf where a row of fd is 0 and J's is
    not): every entry is checked at the scale of the equation it belongs to, not at the matrix's largest."""
    scale = np.abs(fd).max(axis=1, keepdims=True)
    err = np.abs(J - fd)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(scale > 0, err / np.where(scale > 0, scale, 1.0), np.where(err > 0, np.inf, 0.0))
    return float(rel.max())


def _check_against_the_simulator(sc, L: Linearization, controller: str = "nn") -> None:
    c = integrate.compiled_for(sc)
    p = _p(sc, controller)
    t = L.t
    assert L.A.shape == (len(L.state_names),) * 2 and L.B.shape == (L.A.shape[0], len(sc.velocity))
    A_fd = _central(lambda x: c.rhs(x, t, p), L.x0)
    assert mismatch(L.A, A_fd) <= RTOL
    dist_w = sc.param_values()["dist_w"]
    B_fd = _disturbance_fd(lambda d: c.rhs(L.x0, t, _p(sc, controller, d)), t, len(sc.velocity), dist_w)
    assert mismatch(L.B, B_fd) <= RTOL
    assert np.abs(L.B).max() > 0
    outs = lambda x: np.concatenate([np.asarray(c.outputs(x=x, t=t, p=p)[k]).ravel() for k in ("e_p", "e_c")])  # noqa: E731
    assert mismatch(L.C, _central(outs, L.x0)) <= RTOL
    D_fd = _disturbance_fd(lambda d: np.concatenate([np.asarray(c.outputs(x=L.x0, t=t, p=_p(sc, controller, d))[k])
                                                      .ravel() for k in ("e_p", "e_c")]), t, len(sc.velocity), dist_w)
    assert np.array_equal(L.D, np.zeros_like(L.D)) and np.array_equal(D_fd, np.zeros_like(D_fd))
    assert np.allclose(L.xdot0, np.asarray(c.rhs(L.x0, t, p)).ravel(), rtol=0, atol=0)


def test_paper_smooth_about_its_equilibrium_matches_finite_differences():
    sc = _design("paper-smooth")
    L = ns.linearize(sc, 1.0)  # t where sin and cos of dist_w·t are both far from 0 (for B's differences)
    assert L.kind == "equilibrium" and L.state_names[:6] == ("x_c", "y_c", "theta", "v_L", "omega", "x_r")
    assert L.input_names == ("tau_d_1", "tau_d_2") and L.output_names == ("e1", "e2", "e3", "e4", "e5")
    assert np.array_equal(L.x0[:6], np.zeros(6)) and np.array_equal(L.x0[6:28], np.zeros(22))  # Ŵ(0) = 0
    assert np.array_equal(L.x0[28:], integrate.initial_state(sc)[28:])  # V̂(0) of the design
    assert np.abs(L.xdot0).max() < 1e-12 and np.array_equal(L.y0, np.zeros(5))  # an equilibrium
    _check_against_the_simulator(sc, L)
    # the loop's ν̇ = M̄⁻¹(… − τ̄_d): B's ν rows are −1/m, −1/I at the true m = 10, I = 5
    assert np.allclose(L.B[3:5], -np.diag([1 / 10, 1 / 5]), rtol=1e-12, atol=0)
    # ‖e_p‖ < ε switches g off: nothing depends on t here
    assert np.array_equal(ns.linearize(sc, 3.0).A, L.A)


def test_tracking_about_the_reference_matches_finite_differences():
    sc = _design("tracking-figure-eight")
    L = ns.linearize(sc, 5.0)
    assert L.kind == "reference" and np.abs(L.y0).max() < 1e-12  # on the reference: e_p = 0, e_c = 0
    ref = sc.curve.numeric()
    assert np.allclose(L.x0[:5], [float(ref[k](5.0)) for k in ("x", "y", "theta", "v", "omega")], rtol=0,
                       atol=1e-12)
    _check_against_the_simulator(sc, L)
    assert not np.allclose(ns.linearize(sc, 15.0).A, L.A)  # time-varying: A(t)


def test_frozen_weights_give_the_block_of_the_full_model():
    sc = _design("paper-smooth")
    full, frozen = linearize(sc, 1.0), linearize(sc, 1.0, freeze_weights=True)
    assert frozen.state_names == full.state_names[:6] and frozen.A.shape == (6, 6)
    assert np.array_equal(frozen.A, full.A[:6, :6]) and np.array_equal(frozen.B, full.B[:6])
    assert np.array_equal(frozen.C, full.C[:, :6])
    # the lateral offset is not reached by any input at the origin (Brockett): y_c's row of A and B is 0
    assert not np.abs(frozen.A[1]).any() and not np.abs(frozen.B[1]).any()


def test_the_operating_point_can_be_moved():
    sc = _design("paper-smooth")
    w = np.full(92, 0.01)
    L = linearize(sc, 1.0, state={"theta": 0.2}, weights=w, controller="pd")
    assert L.x0[2] == 0.2 and np.array_equal(L.x0[6:], w) and L.controller == "pd"
    _check_against_the_simulator(sc, L, "pd")
    with pytest.raises(UsageError, match="no entry 'zeta'"):
        linearize(sc, state={"zeta": 1.0})
    with pytest.raises(UsageError, match="92 values"):
        linearize(sc, weights=[0.0])
    with pytest.raises(UsageError, match="unknown controller"):
        linearize(sc, controller="lqr")
    with pytest.raises(UsageError, match="not differentiable"):
        linearize(_design("paper-exponential"))


def test_to_statespace_carries_the_matrices_and_names():
    control = pytest.importorskip("control")
    L = linearize(_design("tracking-figure-eight"), 5.0, freeze_weights=True)
    ss = L.to_statespace()
    assert isinstance(ss, control.StateSpace) and ss.name == "tracking-figure-eight-nn"
    for ours, theirs in ((L.A, ss.A), (L.B, ss.B), (L.C, ss.C), (L.D, ss.D)):
        assert np.array_equal(ours, np.asarray(theirs))
    assert ss.state_labels == list(L.state_names) == ["x_c", "y_c", "theta", "v_L", "omega", "x_r"]
    assert ss.input_labels == ["tau_d_1", "tau_d_2"] and ss.output_labels == ["e1", "e2", "e3", "e4", "e5"]


def test_without_python_control_the_error_says_what_to_install(monkeypatch):
    L = Linearization(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), ("x",), ("u",),
                      ("y",), np.zeros(1))
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ImportError, match=r"pip install 'nnstab-sym\[control\]'"):
        L.to_statespace()


def test_the_comparison_rejects_a_flipped_sign():
    """The check can fail: one entry of A with its sign flipped, or B of the wrong sign, is caught."""
    sc = _design("paper-smooth")
    L = linearize(sc, 1.0)
    c, p = integrate.compiled_for(sc), _p(sc)
    A_fd = _central(lambda x: c.rhs(x, 1.0, p), L.x0)
    assert mismatch(L.A, A_fd) <= RTOL
    i, j = L.state_names.index("omega"), L.state_names.index("theta")
    flipped = L.A.copy()
    flipped[i, j] = -flipped[i, j]
    assert mismatch(flipped, A_fd) > 1.0
    assert mismatch(-L.B, L.B) > 1.0
