"""Where rank(A) drops (issue 24, item 2's leftover): the maximal minors' common zeros, found exactly by a Gröbner
basis within a bounded effort, reported in the derived model, the derivation report and a warning."""

from __future__ import annotations

import dataclasses
import logging
import time

import pytest
import sympy as sp

from nnstab_sym.model.platforms import BUILTIN, front_wheel_steered
from nnstab_sym.model.rank_drops import rank_drops


@pytest.mark.parametrize("name, status", [("diffdrive", "never"), ("tricycle", "never"), ("omni", "none")])
def test_the_built_in_platforms_never_lose_rank(name, status):
    assert rank_drops(BUILTIN[name]()).status == status


def _steered(A_row: sp.Matrix) -> object:
    """The tricycle's coordinates with a second constraint row of our own, ν defined as (v, ω)."""
    p = front_wheel_steered()
    x, y, th, phi = p.q
    xd, yd, thd, _ = p.qd
    A = sp.Matrix.vstack(sp.Matrix([[-sp.sin(th), sp.cos(th), 0, 0]]), A_row)
    return dataclasses.replace(p, A=A, S=None, nu_def=sp.Matrix([xd * sp.cos(th) + yd * sp.sin(th), thd]))


def test_a_constraint_that_vanishes_at_a_steering_angle_is_located():
    p = front_wheel_steered()
    x, y, th, phi = p.q
    # cos φ·(no slip) + sin φ·φ̇ = 0: the same as the first row where sin φ = 0
    q = _steered(sp.Matrix([[-sp.sin(th) * sp.cos(phi), sp.cos(th) * sp.cos(phi), 0, sp.sin(phi)]]))
    q.check()  # generic rank 2: accepted
    r = rank_drops(q)
    assert r.status == "locus" and r.where == "sin(phi) = 0"
    # where both the coordinate circle and the angle vanish
    r = rank_drops(_steered(sp.Matrix([[0, 0, x**2 + y**2 - 1, sp.sin(phi)]])))
    assert r.status == "locus" and "sin(phi) = 0" in r.where and "x_c**2 + y_c**2 - 1 = 0" in r.where


def test_the_locus_is_a_line_of_the_derivation_report_and_a_warning(caplog):
    from nnstab_sym import cache
    from nnstab_sym.audit.report import derivation_markdown
    from nnstab_sym.model import dynamics

    p = front_wheel_steered()
    th, phi = p.q[2], p.q[3]
    q = _steered(sp.Matrix([[-sp.sin(th) * sp.cos(phi), sp.cos(th) * sp.cos(phi), 0, sp.sin(phi)]]))
    with caplog.at_level(logging.WARNING, logger="nnstab"), cache.disabled():
        dynamics._DERIVED.pop(dynamics._key(q), None)
        model = dynamics.derive(q)
    assert model.rank_drops.status == "locus"
    assert any("platform tricycle: rank(A) < m where sin(phi) = 0" in r.getMessage() for r in caplog.records)
    assert "**Rank of A**: rank(A) < m where sin(phi) = 0" in derivation_markdown(model, [], ())


def test_entries_it_cannot_handle_and_big_systems_are_not_searched_in_bounded_time():
    p = front_wheel_steered()
    x = p.q[0]
    r = rank_drops(_steered(sp.Matrix([[0, 0, sp.exp(x), 1]])))
    assert r.status == "not searched" and "exp(x_c)" in r.where
    n, m = 12, 6
    q = sp.symbols(f"q1:{n + 1}", real=True)
    big = dataclasses.replace(p, q=q, A=sp.Matrix(m, n, lambda i, j: sp.cos(q[(i + j) % n])), angles=q)
    t0 = time.perf_counter()
    r = rank_drops(big)
    assert r.status == "not searched" and "924 maximal minors" in r.where and time.perf_counter() - t0 < 1
    assert "not searched" in r.line()


def test_a_platform_files_derivation_messages_name_the_file_and_its_path_is_not_its_content(caplog):
    """Issue #25 item 5: what the derivation says of a platform file names the file (it said ``platform NAME``);
    the path is for messages only: the same declaration from two files has one cache key."""
    from nnstab_sym import cache
    from nnstab_sym.model import dynamics

    p = front_wheel_steered()
    th, phi = p.q[2], p.q[3]
    q = _steered(sp.Matrix([[-sp.sin(th) * sp.cos(phi), sp.cos(th) * sp.cos(phi), 0, sp.sin(phi)]]))
    q = dataclasses.replace(q, source="robots/steered.toml")
    assert dynamics._key(q) == dynamics._key(dataclasses.replace(q, source="elsewhere.toml"))
    assert cache.content(q) == cache.content(dataclasses.replace(q, source=""))
    with caplog.at_level(logging.WARNING, logger="nnstab"), cache.disabled():
        dynamics._DERIVED.pop(dynamics._key(q), None)
        dynamics.derive(q)
    assert any(r.getMessage().startswith("robots/steered.toml: rank(A) < m where sin(phi) = 0")
               for r in caplog.records)
