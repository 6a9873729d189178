"""controller.input_scale: the NN's input x = [ν, ν_c, ν̇_c] of (27) divided entrywise by h before the first layer
(σ(Vᵀ[1; Dx]), D = diag(1/h)), in the SymPy model, its CasADi lowering and the C step; the default (no scaling)
is the paper's loop; bad values are one line naming the file and key.

The loops are the committed designs' (paper-smooth, paper-smooth-scaled, N_h = 10), which the suite builds for
tests/project/test_artifacts.py anyway: in the session's derivation cache these tests add little."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from nnstab_sym.cli import main
from nnstab_sym.model import neural_net as nn
from nnstab_sym.simulation.design import load
from nnstab_sym.simulation.integrate import compiled_for, initial_state, param_vector

SCEN = Path(__file__).resolve().parents[2] / "verify" / "designs"
H = (14.51, 20.17, 12.01, 17.67, 368.9, 475.9)  # verify/designs/paper-smooth-scaled.toml's


def _loops():
    plain, scaled = load(SCEN / "paper-smooth.toml"), load(SCEN / "paper-smooth-scaled.toml")
    return plain, scaled, compiled_for(plain), compiled_for(scaled)


def _state(sc) -> np.ndarray:
    """A state with ν ≠ 0 and Ŵ ≠ 0 (so that the NN's output, and the torque, depend on V̂ and the input)."""
    x = initial_state(sc).copy()
    nw = (sc.n_hidden + 1) * 2
    x[3:5] = (0.3, -0.2)
    x[6:6 + nw] = np.random.default_rng(1).uniform(-1, 1, nw)
    return x


def test_the_committed_scaled_design_differs_from_paper_smooth_only_by_the_scaling():
    plain, scaled = load(SCEN / "paper-smooth.toml"), load(SCEN / "paper-smooth-scaled.toml")
    assert scaled.input_scale == H and plain.input_scale is None
    keep = ("name", "description", "controllers", "input_scale", "source", "chosen")
    assert all(getattr(plain, k) == getattr(scaled, k) for k in plain.__dataclass_fields__ if k not in keep)


def test_scaling_divides_the_nets_input_by_h_in_the_lowered_loop():
    """The torque of the scaled loop at V̂ equals the unscaled loop's at V̂' = diag(1, D)V̂ (Vᵀ[1; Dx] = V'ᵀ[1; x]):
    the scaling is exactly x/h before the first layer, and only there (not on the leading 1). With (41)'s term
    off, which reads ‖Ẑ‖_F. Shown to fail with h multiplying instead of dividing, with the leading 1 scaled too, and
    with the option ignored (the last assert: the unscaled loop at V̂ differs)."""
    sc, _, plain, scaled = _loops()
    x = _state(sc)
    nw = (sc.n_hidden + 1) * 2
    names = [str(s) for s in scaled.model.state[6 + nw:]]
    assert names == [str(s) for s in plain.model.state[6 + nw:]]
    p = param_vector(sc, "nn")
    p[[str(s) for s in plain.model.params].index("c_rob")] = 0.0
    xv = x.copy()
    for k, n in enumerate(names):  # V_i_j: row i (input entry i, 0 the leading 1), neuron j
        i = int(n.split("_")[1])
        xv[6 + nw + k] = x[6 + nw + k] / (H[i - 1] if i else 1.0)
    tau_s = np.array(scaled.outputs(x, 0.7, p)[0]).ravel()
    tau_p = np.array(plain.outputs(xv, 0.7, p)[0]).ravel()
    assert np.allclose(tau_s, tau_p, rtol=1e-12, atol=1e-12)
    assert not np.allclose(tau_s, np.array(plain.outputs(x, 0.7, p)[0]).ravel(), rtol=1e-6)


def test_the_sympy_input_is_d_times_x_and_the_default_is_the_papers():
    """(27) with h: [1; Dx], D = diag(1/h) exact; without: [1; x] (the expression the committed loops are built
    from, unchanged). Fails if the leading 1 is scaled or D is rounded."""
    import sympy as sp

    v = sp.Matrix(sp.symbols("a0:6"))
    assert nn.nn_input(v[:2, :], v[2:4, :], v[4:, :]) == nn.augment(v)
    got = nn.nn_input(v[:2, :], v[2:4, :], v[4:, :], H)
    assert got[0] == 1
    assert all(sp.simplify(got[i + 1] * sp.Rational(str(h)) - v[i]) == 0 for i, h in enumerate(H))


def test_the_c_step_of_the_scaled_design_is_the_lowered_loops():
    """The C step (`nnstab simulate`'s default backend) of the scaled design gives the VM's bits on one step, and
    not the unscaled loop's."""
    from nnstab_sym.simulation import cstep

    sc, scaled_sc, plain, scaled = _loops()
    c = cstep.c_step_for(scaled_sc)
    x, p = _state(sc), param_vector(sc, "nn")
    got = np.array(c(x, 0.3, 1e-3, p)).ravel()
    assert np.array_equal(got, np.array(scaled.step(x, 0.3, 1e-3, p)).ravel())
    assert not np.array_equal(got, np.array(plain.step(x, 0.3, 1e-3, p)).ravel())


@pytest.mark.parametrize("value, says", [
    ("[1.0, 2.0]", "must hold at least 6 entries"), ("[1, 1, 1, 1, 1, 0]", "input_scale[5] must be positive"),
    ("[1, 1, 1, 1, 1, -2]", "input_scale[5] must be positive"), ("[1, 1, 1, 1, 1, nan]", "must be finite"),
    ('"unit"', "must be a list"), ("[1, 1, 1, 1, 1, 1, 1]", "at most 6 entries"),
    ("[1, 1, 1, 1, 1, true]", "must be a number")])
def test_a_bad_input_scale_is_one_line_exit_2_naming_file_and_key(tmp_path, capsys, value, says):
    design = tmp_path / "bad.toml"
    text = (SCEN / "paper-smooth.toml").read_text()
    design.write_text(text.replace("V_scale = 0.1\n", f"V_scale = 0.1\ninput_scale = {value}\n"))
    capsys.readouterr()
    assert main(["simulate", str(design), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(design) in err and "controller.input_scale" in err and says in err, err
    assert not (tmp_path / "out").exists()


def test_codegen_of_a_paper_law_refuses_input_scale_in_one_line(tmp_path, capsys):
    capsys.readouterr()
    assert main(["codegen", str(SCEN / "paper-smooth-scaled.toml"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "controller.input_scale is not supported" in err, err


def test_a_platform_other_than_diffdrive_refuses_input_scale(tmp_path):
    from nnstab_sym.errors import UsageError

    text = (SCEN / "omni-tracking.toml").read_text()
    assert "[controller]\n" in text
    design = tmp_path / "omni.toml"
    design.write_text(text.replace("[controller]\n", f"[controller]\ninput_scale = {list(H)}\n"))
    with pytest.raises(UsageError, match=r"controller\.input_scale is for the paper's base"):
        load(design)
    assert replace(load(SCEN / "omni-tracking.toml")).input_scale is None


def test_the_fit_box_of_the_scale_that_maps_u_x_is_the_unit_box_and_covers_u_x_over_h_otherwise():
    """The box the scaled net is fitted on: [−1, 1]⁶ for input_scale_of(U_x) (so the design with that h and the
    "beside" row of the unscaled design fit the same net), widened where U_x/h is wider."""
    from nnstab_sym.verification import theorem1 as T

    U = [(-3.2, 2.0), (-1.0, 7.5), (0.1, 0.4), (-2.0, 2.0), (-100.0, 50.0), (-0.5, 0.6)]
    assert T.scaled_fit_box(U, T.input_scale_of(U)) == [(-1.0, 1.0)] * 6
    box = T.scaled_fit_box(U, [1.0] * 6)
    assert all(lo <= a / 1.0 and b <= hi for (lo, hi), (a, b) in zip(box, U, strict=True))


def test_theorem_constants_are_of_the_designs_scaled_net(monkeypatch):
    """`nnstab theorem`'s constants for a scaled design: the net is fitted and ε_N taken with the design's h, and
    c1, c2 are Lemma 1's of x/h (the expensive steps replaced by recorders: fast). Fails if constants() ignores
    controller.input_scale (checked by a mutant that drops it)."""
    from nnstab_sym.verification import theorem1 as T

    sc = load(SCEN / "paper-smooth-scaled.toml")
    seen = {}
    U = [(-(h * 0.9), h * 0.8) for h in H]

    def fake_set(sc_, p, spec):
        c = T.Const("c", 1.0, "m", "sound", "34")
        return T.CompactSet({}, U, replace(c, name="c1", value=5.0), replace(c, name="c2", value=2.0), 1.0, 1,
                            uppers=[([h for h in H], [h * 0.5 for h in H for _ in (0, 1)])])

    def fake_fit(p, box, nh, spec, scale=None):
        seen["fit"] = (box, scale)
        z = T.Const("Z_M", 3.0, "m", "exact", "A1")
        return T.Fit(np.zeros((nh + 1, 2)), np.zeros((7, nh)), 0.0, 0, z)

    def fake_eps(p, U_x, fit, nh, spec, scale=None):
        seen["eps"] = (U_x, scale)
        v = T.Const("ε_N", 1.0, "m", "sound", "12")
        return T.EpsResult(1.0, v, SimpleNamespace(seconds=0.0), [], v, 1.0)

    monkeypatch.setattr(T, "compact_set", fake_set)
    monkeypatch.setattr(T, "fit_weights", fake_fit)
    monkeypatch.setattr(T, "epsilon_N", fake_eps)
    _, _, _, _, consts, _ = T.constants(sc)
    assert seen["fit"] == (T.scaled_fit_box(U, H), H) and seen["eps"] == (U, H)
    assert consts["c1"].value == pytest.approx(math.sqrt(7.0)) and consts["c2"].value == pytest.approx(math.sqrt(3.0))
    _, _, _, _, plain, _ = T.constants(replace(sc, input_scale=None))
    assert seen["fit"] == (U, None) and plain["c1"].value == 5.0


def test_a_study_of_a_scaled_design_is_refused_in_one_line(tmp_path):
    """A study's runners (VM, batched C) are one loop per law on the unscaled input: a scaled base design would be
    run as the paper's net, silently; it is refused."""
    from nnstab_sym.errors import UsageError
    from nnstab_sym.simulation import study

    text = (SCEN.parent / "studies" / "basin-paper-smooth.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace('"../designs/paper-smooth.toml"', f'"{SCEN / "paper-smooth-scaled.toml"}"'))
    with pytest.raises(UsageError, match="sets controller.input_scale") as exc:
        study.load(path)
    assert "\n" not in str(exc.value)
    ok = tmp_path / "ok.toml"
    ok.write_text(text.replace('"../designs/paper-smooth.toml"', f'"{SCEN / "paper-smooth.toml"}"'))
    study.load(ok)  # the unscaled base is a study's as before
