"""Reduced dynamics (7)-(9): an independent route, bad platforms, mutants of the structural claims."""

from dataclasses import replace

import pytest
import sympy as sp
import sympy.physics.mechanics as me

from nnstab_sym.audit.checkers import run
from nnstab_sym.audit.claims import Verdict
from nnstab_sym.audit.structural_claims import structural_claims
from nnstab_sym.model.dynamics import derive, smooth_null_space
from nnstab_sym.model.platforms import PlatformError, differential_drive, get_platform


def kane_reduced(d_value):
    """M̄ and the forcing of the same base by Kane's method with the constraint u_lateral = 0."""
    x, y, th = me.dynamicsymbols("x y theta")
    u1, u2, u3 = me.dynamicsymbols("u1 u2 u3")
    m, Iz, R, r = sp.symbols("m I R r", positive=True)
    tR, tL = sp.symbols(r"\tau_R \tau_L", real=True)
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", [th, N.z])
    B.set_ang_vel(N, u3 * N.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", x * N.x + y * N.y)
    C.set_vel(N, u1 * B.x + u2 * B.y)
    G = C.locatenew("G", d_value * B.x)
    G.v2pt_theory(C, N, B)
    body = me.RigidBody("body", G, B, m, (me.inertia(B, 0, 0, Iz), G))
    PR = C.locatenew("PR", -R * B.y)
    PR.v2pt_theory(C, N, B)
    PL = C.locatenew("PL", R * B.y)
    PL.v2pt_theory(C, N, B)
    kd = [x.diff() - (u1 * sp.cos(th) - u2 * sp.sin(th)), y.diff() - (u1 * sp.sin(th) + u2 * sp.cos(th)),
          th.diff() - u3]
    KM = me.KanesMethod(N, q_ind=[x, y, th], u_ind=[u1, u3], u_dependent=[u2], kd_eqs=kd,
                        velocity_constraints=[u2])
    KM.kanes_equations([body], [(PR, tR / r * B.x), (PL, tL / r * B.x)])
    vL, w = sp.symbols("v_L omega", real=True)
    sub = {u1: vL, u2: 0, u3: w}
    return KM.mass_matrix[:2, :2].subs(sub), KM.forcing[:2, :].subs(sub)


@pytest.mark.parametrize("d_value", [0, sp.Rational(3, 20), sp.Symbol("d", real=True)])
def test_reduced_model_matches_kanes_method(d_value):
    model = derive(differential_drive())
    d = sp.Symbol("d", real=True)
    Mk, fk = kane_reduced(d_value)
    nu = sp.Matrix(model.platform.nu)
    tau = sp.Matrix(model.platform.tau)
    ours_M = model.Mbar.subs(d, d_value)
    ours_f = (-model.Vbar * nu + model.Bbar * tau).subs(d, d_value)
    assert sp.simplify(Mk - ours_M).is_zero_matrix
    assert sp.simplify(fk - ours_f).is_zero_matrix


def test_paper_base_matrices(paper_model):
    m, Iz, R, r = sp.symbols("m I R r", positive=True)
    d = sp.Symbol("d", real=True)
    w = sp.Symbol("omega", real=True)
    assert paper_model.Mbar == sp.Matrix([[m, 0], [0, Iz + m * d**2]])
    assert sp.simplify(paper_model.Vbar - sp.Matrix([[0, -m * d * w], [m * d * w, 0]])).is_zero_matrix
    assert paper_model.Bbar == sp.Matrix([[1 / r, 1 / r], [R / r, -R / r]])


def test_null_space_basis_is_the_smooth_one_of_eq6():
    th = sp.Symbol("theta", real=True)
    A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])
    assert sp.Matrix(A.nullspace()[0])[0] == sp.cos(th) / sp.sin(th)  # SymPy's own: singular at θ = 0
    assert smooth_null_space(A, 3) == sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 1]])


@pytest.mark.parametrize("name", ["diffdrive", "tricycle", "omni"])
def test_every_structural_claim_holds(name):
    model = derive(get_platform(name))
    results = [run(c) for c in structural_claims(model)]
    assert [r.claim.id for r in results if r.verdict != Verdict.HOLDS] == []
    assert all(r.method in {"symbolic", "sampled"} for r in results)


def test_omni_basis_is_square(paper_model):
    model = derive(get_platform("omni"))
    assert model.S.shape == (3, 3)


# ---------------------------------------------------------------- bad platforms
def test_wrong_constraint_shape():
    p = differential_drive()
    bad = replace(p, A=sp.Matrix([[1, 0]]))
    with pytest.raises(PlatformError, match="constraint matrix A has shape"):
        derive(bad)


def test_basis_not_spanning_null_space():
    p = differential_drive()
    th = p.q[2]
    bad = replace(p, S=sp.Matrix([[sp.cos(th), 0], [sp.cos(th), 0], [0, 1]]))
    with pytest.raises(PlatformError, match="not a basis of null"):
        derive(bad)


def test_rank_deficient_basis():
    p = differential_drive()
    th = p.q[2]
    bad = replace(p, S=sp.Matrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 0]]))
    with pytest.raises(PlatformError, match="rank deficient"):
        derive(bad)


def test_inconsistent_constraints_leave_no_motion():
    p = differential_drive()
    th = p.q[2]
    bad = replace(p, A=sp.Matrix([[-sp.sin(th), sp.cos(th), 0], [1, 0, 0], [0, 0, 1]]))
    with pytest.raises(PlatformError, match="leave no motion"):
        derive(bad)


def test_non_positive_mass():
    with pytest.raises(PlatformError, match="must be positive"):
        differential_drive().with_params(m=-1.0).check()


def test_unknown_platform():
    with pytest.raises(PlatformError, match="unknown platform 'x'"):
        get_platform("x")


# ---------------------------------------------------------------- singular bases are flagged with where
def _claim(model, suffix):
    (c,) = [c for c in structural_claims(model) if c.id.endswith(suffix)]
    return run(c)


def test_tan_basis_is_flagged_where_it_blows_up():
    p = differential_drive()
    th = p.q[2]
    model = derive(replace(p, S=sp.Matrix([[1, 0], [sp.tan(th), 0], [0, 1]]), nu_def=None))  # ν_1 is ẋ
    r = _claim(model, ".S-basis")
    assert r.verdict == Verdict.FAILS and "pole" in r.detail and "pi/2" in r.detail


def test_vanishing_basis_makes_mbar_singular_and_is_flagged():
    p = differential_drive()
    th = p.q[2]
    S = sp.Matrix([[sp.cos(th) ** 2, 0], [sp.sin(th) * sp.cos(th), 0], [0, 1]])
    model = derive(replace(p, S=S, nu_def=None))  # ν_1 is ẋ/cos θ
    basis, spd = _claim(model, ".S-basis"), _claim(model, ".Mbar-spd")
    assert basis.verdict == Verdict.FAILS and "pi/2" in basis.detail
    assert spd.verdict == Verdict.FAILS and "pi/2" in spd.detail


# ---------------------------------------------------------------- mutants make their claim fail
def test_mutant_wrong_input_map_is_not_invertible(paper_model):
    m = replace(paper_model, Bbar=sp.Matrix([[1, 1], [2, 2]]) * paper_model.Bbar[0, 0])
    assert _claim(m, ".Bbar-invertible").verdict == Verdict.FAILS


def test_mutant_non_skew_coriolis(paper_model):
    w = sp.Symbol("omega", real=True)
    m = replace(paper_model, Vbar=paper_model.Vbar + sp.diag(w, 0))
    r = _claim(m, ".skew")
    assert r.verdict == Verdict.FAILS and r.counterexample


def test_mutant_indefinite_inertia(paper_model):
    m = replace(paper_model, Mbar=sp.diag(paper_model.Mbar[0, 0], -paper_model.Mbar[1, 1]))
    assert _claim(m, ".Mbar-spd").verdict == Verdict.FAILS


def test_mutant_reduced_model_dropped_coriolis(paper_model):
    m = replace(paper_model, Vbar=sp.zeros(2, 2))
    assert _claim(m, ".reduced-model").verdict == Verdict.FAILS


def test_bounded_claim_rejects_a_position_dependent_matrix(paper_model):
    x = paper_model.platform.q[0]
    m = replace(paper_model, Mbar=paper_model.Mbar + sp.diag(x**2, 0))
    r = _claim(m, ".Mbar-bounded")
    assert r.verdict == Verdict.UNDECIDED and "unbounded coordinate" in r.detail
