"""The JAX row of `nnstab bench` (codegen/jax_bench.py): the jitted, vmapped JAX step is CasADi's step, and the
row renders with JAX's measurements and, without JAX, as "not measured"."""

from __future__ import annotations

import sys

import pytest

from nnstab_sym.codegen import jax_bench


def test_jax_step_equals_the_casadi_step():
    pytest.importorskip("jax")
    # N_h = 2 keeps XLA's compile short; `nnstab bench` checks the paper's N_h = 10 in every run
    assert jax_bench.max_difference(n=11, n_hidden=2) <= 1e-12


def _result(jax: dict | None) -> dict:
    """The keys jax_bench.rows reads, made up (not measurements)."""
    return {} if jax is None else {"jax": jax}


def test_the_row_without_jax_says_not_measured():
    assert jax_bench.rows(_result(None)) == [("jax.vmap of the same right-hand side", "not measured",
                                              "JAX is not installed here", "—")]


def test_the_row_with_jax_gives_the_rate_and_the_ratio_to_the_c_of_its_own_rounds():
    per_b = {"256": {"robot_steps_per_s": 1e5, "cpu_per_wall": 1.0, "first_call_s": 30.0, "c_robot_steps_per_s": 1e6},
             "1024": {"robot_steps_per_s": 2e5, "cpu_per_wall": 1.0, "first_call_s": 30.0,
                      "c_robot_steps_per_s": 1e6}}
    setting = dict(per_b, jax="0.10.2", c_opt="-O3 -march=native")
    other = dict(setting, **{"256": dict(per_b["256"], c_robot_steps_per_s=3e6)})
    rows = jax_bench.rows(_result({"max_abs_diff_vs_casadi": 1e-16, "one_core": setting, "default": other}))
    assert len(rows) == 4 and all(len(r) == 4 for r in rows)
    assert "(B = 256)" in rows[0][0] and "one CPU" in rows[0][0]
    assert rows[0][1] == "1e+05 robot-steps/s"
    assert "JAX: 10×" in rows[0][2] and "JAX: 5×" in rows[1][2]  # 1e6 robot-steps/s of C over 1e5, 2e5
    assert "JAX: 30×" in rows[2][2]  # each row against the C timed in its own process
    assert "JAX 0.10.2" in rows[0][3] and "-O3 -march=native" in rows[0][3]
    assert "not measured" not in " ".join(" ".join(r) for r in rows)


def test_without_jax_nothing_is_measured(monkeypatch):
    monkeypatch.setitem(sys.modules, "jax", None)  # `import jax` raises ImportError
    assert not jax_bench.available()
    assert jax_bench.rows(_result(None)) == [jax_bench.NOT_MEASURED]
