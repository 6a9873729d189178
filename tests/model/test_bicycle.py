"""A car-like robot from a file (examples/bicycle.toml): its tracking law names the platform's wheelbase L and
steering angle φ, its reduced model equals one derived by hand, and its NN loop tracks."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
import sympy as sp

from nnstab_sym.errors import PlatformError, UsageError
from nnstab_sym.paths import verify_dir

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "bicycle.toml"
DESIGN = verify_dir() / "designs" / "bicycle-tracking.toml"


@pytest.fixture(scope="module")
def bicycle():
    from nnstab_sym.model.platform_file import load_platform

    return load_platform(EXAMPLE)


@pytest.fixture(scope="module")
def bicycle_model(bicycle):
    from nnstab_sym.model.dynamics import derive

    return derive(bicycle)


def _syms(p):
    return {str(s): s for s in (*p.q, *p.qd, *p.nu, *p.params)}


def test_the_law_names_the_platforms_wheelbase_and_steering_angle(bicycle):
    """(On the old code: "tracking_law[1]: unknown name 'L'".)"""
    s = _syms(bicycle)
    assert bicycle.tracking_law.free_symbols >= {s["L"], s["phi"]}
    assert not bicycle.tracking_law.has(s["v"], s["varsigma"], s["xd"])


def test_the_reduced_model_is_the_hand_derived_one(bicycle, bicycle_model):
    """M̄ typed from the reduced kinetic energy T(q, Sν) by hand, B̄ = diag(1/r, 1), and the whole reduced equation
    M̄ν̇ + V̄_mν against Maggi's equations Sᵀ(d/dt ∂T/∂q̇ − ∂T/∂q) = SᵀBτ written out here."""
    s = _syms(bicycle)
    m, I, I_s, b, L, r, phi, theta = (s[k] for k in ("m", "I", "I_s", "b", "L", "r", "phi", "theta"))
    # by hand: the centre of mass moves at v·(1, b tan φ / L) in the body frame, the body turns at θ̇ = v tan φ / L,
    # the steering assembly at θ̇ + φ̇, so 2T = m v²(1 + b²tan²φ/L²) + I v² tan²φ/L² + I_s (v tan φ / L + ς)²
    t = sp.tan(phi)
    Mbar = sp.Matrix([[m + (m * b**2 + I + I_s) * t**2 / L**2, I_s * t / L], [I_s * t / L, I_s]])
    assert sp.simplify(bicycle_model.Mbar - Mbar) == sp.zeros(2, 2)
    assert sp.simplify(bicycle_model.Bbar - sp.diag(1 / r, 1)) == sp.zeros(2, 2)
    # the no-slip constraints of both wheels annihilate the stated S
    assert sp.simplify(bicycle.A * bicycle_model.S) == sp.zeros(2, 2)
    # Maggi's equations, here and not through the package's derivation: along q̇ = Sν with ν̇ = (nd0, nd1)
    q, qd, nu = sp.Matrix(bicycle.q), sp.Matrix(bicycle.qd), sp.Matrix(bicycle.nu)
    nd = sp.Matrix(sp.symbols("nd0 nd1", real=True))
    S, T = bicycle_model.S, bicycle.kinetic_energy
    qdot = S * nu
    at = dict(zip(qd, qdot, strict=True))

    def d_dt(e: sp.Expr) -> sp.Expr:
        return (sp.Matrix([e]).jacobian(q) * qdot + sp.Matrix([e]).jacobian(nu) * nd)[0]

    momenta = sp.Matrix([sp.diff(T, x) for x in qd]).xreplace(at)
    forces = sp.Matrix([sp.diff(T, x) for x in q]).xreplace(at)
    maggi = S.T * (momenta.applyfunc(d_dt) - forces)
    residual = maggi - (bicycle_model.Mbar * nd + bicycle_model.Vbar * nu)
    # zero as a polynomial in cos, sin of θ and φ modulo cos² + sin² = 1 (faster than simplify)
    c, sn, cp, sp_ = sp.symbols("c s cp sp")
    trig = {sp.cos(theta): c, sp.sin(theta): sn, sp.cos(phi): cp, sp.sin(phi): sp_}

    def reduced(e: sp.Expr) -> sp.Expr:
        e = sp.expand_trig(e).subs(sp.tan(phi), sp.sin(phi) / sp.cos(phi)).subs(trig)
        assert not e.has(theta, phi)
        numerator = sp.fraction(sp.together(e))[0]
        return sp.reduced(sp.expand(numerator), [c**2 + sn**2 - 1, cp**2 + sp_**2 - 1], c, sn, cp, sp_)[1]

    assert [reduced(e) for e in residual] == [0, 0]
    assert theta not in bicycle_model.Mbar.free_symbols  # invariant under rotation of the plane


def test_the_derivation_check_holds_on_the_steering_range(tmp_path, capsys):
    """`nnstab derive --platform examples/bicycle.toml` exits 0: every structural claim holds on the declared steering
    range |φ| ≤ 1.2 (on the code before ranges: exit 1, S-basis, Mbar-spd, Mbar-bounded and Vbar-bounded failing at
    the pole of tan φ / L, φ = ±π/2; a range that contains the pole keeps them failing:
    tests/model/test_platform_ranges.py),
    and the report says the domain the claims hold on."""
    import json

    from nnstab_sym.cli import main

    assert main(["-q", "derive", "--platform", str(EXAMPLE), "--out", str(tmp_path)]) == 0
    claims = json.loads((tmp_path / "bicycle" / "derivation.json").read_text())
    assert len(claims) == 10 and all(c["verdict"] == "holds" for c in claims), [c["id"] for c in claims]
    report = (tmp_path / "bicycle" / "report.md").read_text()
    assert "**Domain of the claims** (`ranges`): q with phi ∈ [-1.2, 1.2]." in report
    assert "| `bicycle.Mbar-spd` | 9 | M̄ = SᵀMS is positive definite for every q with phi ∈ [-1.2, 1.2] | **holds**" \
        in report
    assert "**Tracking law ν_c" in report and r"\operatorname{atan}{\left(\frac{L " in report  # the stated law, its L


def test_the_committed_design_stays_inside_the_steering_range():
    """verify/designs/bicycle-tracking: every run's φ stays in [-1.2, 1.2] (metrics.json: left_range null)."""
    import json

    runs = json.loads((DESIGN.with_suffix("") / "metrics.json").read_text())["controllers"]
    assert runs and all(m["left_range"] is None for m in runs.values())
    assert all(-1.2 < m["coordinate_extents"]["phi"][0] and m["coordinate_extents"]["phi"][1] < 1.2
               for m in runs.values())


@pytest.fixture(scope="module")
def short_design():
    """The committed design with a horizon of 2.5 s, the NN controller only, N_h = 3 (the committed N_h = 10 over
    40 s is tests/project/test_artifacts.py's)."""
    return _design(2.5, ["nn"], n_hidden=3)


def _design(horizon: float, controllers: list[str], n_hidden: int = 10):
    from nnstab_sym.simulation import design

    data = tomllib.loads(DESIGN.read_text())
    data["platform"] = {"file": str(EXAMPLE)}
    data["sim"]["horizon"] = horizon
    data["task"]["transient"] = horizon / 2
    data["controllers"] = controllers
    data["controller"]["n_hidden"] = n_hidden
    return design.parse(data, str(DESIGN))


def test_the_laws_parameters_are_the_controllers_nominal_ones(short_design):
    """ν_c and ν̇_c read the nominal wheelbase L_n (a loop parameter: the C code's p, the report's table), never the
    true L; k_phi is a loop parameter of [law]."""
    from nnstab_sym.simulation import closed_loop as cl

    sc = short_design
    assert {"k_phi", "L", "L_n"} <= {p.name for p in sc.spec()}
    loop = cl.build_tracking(sc.platform_ref, sc.n_hidden, sc.curve)

    def names(key: str) -> set[str]:
        exprs = [loop.stages.explicit(e) for s, e in loop.stages if re.fullmatch(rf"_{key}_\d+", str(s))]
        return {str(x) for e in exprs for x in e.free_symbols}

    assert {"L_n", "k_phi", "phi"} <= names("nu_c") and "L" not in names("nu_c")
    assert {"L_n", "varsigma", "v"} <= names("nu_c_dot") and "L" not in names("nu_c_dot")


def test_the_nn_loop_tracks_the_figure_eight_from_the_start(short_design):
    """A short run of the committed design: inside 5 cm by 2 s."""
    import numpy as np

    from nnstab_sym.simulation import integrate as sim

    run = sim.simulate(short_design, "nn")
    err = np.hypot(run.out["e_p"][:, 0], run.out["e_p"][:, 1])
    assert np.all(np.isfinite(err)) and err[0] > 0.2 and np.max(err[run.t >= 2.0]) < 0.05


@pytest.mark.parametrize("edit, needle", [
    (lambda t: t.replace("- phi)*k_phi", "- phi + 0*v + varsigma)*k_phi"),
     r"tracking_law\[1\]: varsigma is a velocity or an input"),
    (lambda t: t.replace("k1*e1\",", "k1*e1 + xd\","), r"tracking_law\[0\]: xd is a velocity or an input"),
    (lambda t: t.replace("k1*e1\",", "k1*e1 + tau_d\","), r"tracking_law\[0\]: tau_d is a velocity or an input"),
    (lambda t: t.replace("- phi)*k_phi", "- psi)*k_phi"), r"tracking_law\[1\]: unknown name 'psi'"),
    (lambda t: t.replace("b = 0.25 ", "k1 = 1.0\nb = 0.25 "), "the platform's name k1 is also a name of the law"),
])
def test_what_a_law_may_not_read_is_one_line(tmp_path, edit, needle):
    from nnstab_sym.model.platform_file import load_platform

    (tmp_path / "robot.toml").write_text(edit(EXAMPLE.read_text()))
    with pytest.raises((PlatformError, UsageError), match=needle) as info:
        load_platform(tmp_path / "robot.toml")
    assert "\n" not in str(info.value)


def test_a_python_declared_law_that_reads_a_velocity_is_refused_when_written_as_a_file(bicycle):
    """A platform declared in Python reaches the loop as its file text (`platform_file.dumps`), read by the same
    parser: a law that reads ν is refused there in one line, as in a file."""
    from dataclasses import replace

    from nnstab_sym.model.platform_file import dumps

    v = _syms(bicycle)["v"]
    assert "atan(L*" in dumps(bicycle)
    with pytest.raises(PlatformError, match=r"tracking_law\[0\]: v is a velocity or an input"):
        dumps(replace(bicycle, tracking_law=bicycle.tracking_law + sp.Matrix([v, 0])))
