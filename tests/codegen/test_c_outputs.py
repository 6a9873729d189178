"""A new C output is one registered function (codegen/spec.py, issue #26 item 3): both generators write its C,
build it into the library and list it in REPORT.md, and the built function computes what its CasADi Function does."""

from __future__ import annotations

import shutil

import casadi as ca
import numpy as np
import pytest

from nnstab_sym.codegen import cbuild, generate, spec
from nnstab_sym.output import write_set
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design


def speed_sq(sc) -> list[spec.Spec]:
    """½‖ν‖² of the closed-loop state: ν follows the pose (the loop's shape says where)."""
    shape = sc.shape
    x = ca.SX.sym("x", shape.n_state)
    nu = x[shape.n_q:shape.n_q + shape.n_nu]
    return [spec.Spec("nnstab_speed_sq", "half the squared reduced velocity, ½‖ν‖²",
                      lambda: ca.Function("nnstab_speed_sq", [x], [0.5 * ca.dot(nu, nu)], ["x"], ["k"]))]


@pytest.fixture
def registered():
    spec.register_output(speed_sq)
    try:
        yield
    finally:
        spec.unregister_output(speed_sq)


def _design(name: str):
    return design.load(verify_dir() / "designs" / f"{name}.toml")


def test_a_registered_output_is_generated_built_and_reported(registered, tmp_path):
    if shutil.which("gcc") is None or shutil.which("make") is None:
        pytest.skip("needs gcc and make")
    sc = _design("paper-smooth")
    files = generate.generate(sc)
    assert {"nnstab_speed_sq.c", "nnstab_speed_sq.h"} <= set(files)
    assert "nnstab_speed_sq.c" in files["Makefile"] and "nnstab_speed_sq.c" in files["CMakeLists.txt"]
    assert "| `nnstab_speed_sq` | half the squared reduced velocity" in files["REPORT.md"]
    write_set(tmp_path / "src", files)
    build = cbuild.make(tmp_path / "src", tmp_path / "build")  # the other objects come from the cache
    f = cbuild.external("nnstab_speed_sq", build)
    x = np.zeros(sc.shape.n_state)
    x[sc.shape.n_q:sc.shape.n_q + 2] = [0.3, -2.0]
    assert float(f(x)) == pytest.approx(0.5 * (0.09 + 4.0), rel=1e-15)


def test_a_tracking_design_gets_it_too_and_without_it_nothing_changes(registered):
    sc = _design("omni-tracking")
    files = generate.generate(sc)
    assert "nnstab_speed_sq.c" in files and "nnstab_speed_sq.c" in files["Makefile"]
    spec.unregister_output(speed_sq)
    assert "nnstab_speed_sq.c" not in generate.generate(sc)


def test_a_name_that_is_taken_is_refused(registered):
    def clash(sc):
        return [spec.Spec("nnstab_step_smooth", "again", lambda: None)]

    spec.register_output(clash)
    try:
        with pytest.raises(ValueError, match="nnstab_step_smooth"):
            generate.generate(_design("paper-smooth"))
    finally:
        spec.unregister_output(clash)
