"""Curve kinds are a registry: a new kind is one CurveKind subclass, used by a design file without touching any
other module; messages and the docs table read the registry."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import references
from nnstab_sym.model.references import CurveKind, Key, Reference, from_spec, register
from nnstab_sym.model.symbols import t

ROOT = Path(__file__).resolve().parents[2]
DESIGN = ROOT / "verify" / "designs" / "tracking-figure-eight.toml"


@pytest.fixture
def kinds(monkeypatch):
    """A copy of the registry for the test: what a test registers is gone afterwards."""
    monkeypatch.setattr(references, "KINDS", dict(references.KINDS))
    return references.KINDS


def _ellipse_kind():
    """A newcomer's kind: this class is all it takes."""
    @register
    class Ellipse(CurveKind):
        name = "ellipse"
        doc = "an ellipse of half-axes `a`, `b` run once every `period`"
        keys = {"a": Key("the half-axis along x", "m", 2.0, positive=True),
                "b": Key("the half-axis along y", "m", 1.0, positive=True),
                "period": Key("one lap", "s", 30.0, positive=True)}

        def build(self, spec, where):
            a, b, T = (self.exact(spec, k, where) for k in ("a", "b", "period"))
            w = 2 * sp.pi / T
            return Reference("ellipse", a * sp.sin(w * t), -b * sp.cos(w * t))
    return Ellipse


def test_a_registered_kind_is_built_and_evaluated(kinds):
    _ellipse_kind()
    ref = from_spec({"kind": "ellipse", "a": 3, "period": 20})
    f = ref.numeric()
    ts = np.linspace(0.0, 20.0, 9)
    assert np.allclose(f["x"](ts), 3 * np.sin(np.pi * ts / 10))
    assert np.allclose(f["y"](ts), -np.cos(np.pi * ts / 10))  # b's default
    # v_r of (17) derived from it: |p'(t)| = (π/10)·√(9 cos² + sin²)
    assert np.allclose(f["v"](ts), np.pi / 10 * np.hypot(3 * np.cos(np.pi * ts / 10), np.sin(np.pi * ts / 10)))
    assert ref.check(20.0) == []
    with pytest.raises(UsageError, match=r"reference\.b must be positive, got -1"):
        from_spec({"kind": "ellipse", "b": -1})
    with pytest.raises(UsageError, match=r"unknown field radius for kind = 'ellipse'"):
        from_spec({"kind": "ellipse", "radius": 1})


def test_a_registered_kind_runs_through_a_design_file(kinds, tmp_path):
    from nnstab_sym.api import load_design

    _ellipse_kind()
    text = DESIGN.read_text().replace('kind = "lemniscate"\na = 1.5\nperiod = 40.0',
                                      'kind = "ellipse"\na = 1.5\nb = 0.5\nperiod = 40.0')
    assert 'kind = "ellipse"' in text
    (tmp_path / "d.toml").write_text(text)
    design = load_design(tmp_path / "d.toml")
    assert design.curve.name == "ellipse"
    assert float(design.curve.x.subs(t, 10)) == pytest.approx(1.5)  # a quarter lap: (a, 0)


def test_unknown_kind_messages_list_the_registry(kinds, tmp_path):
    with pytest.raises(UsageError, match="must be one of circle, lemniscate, line, expression, waypoints, got 'el"):
        from_spec({"kind": "ellipse"})
    _ellipse_kind()
    with pytest.raises(UsageError, match="must be one of circle, lemniscate, line, expression, waypoints, ellipse, "
                                         "got 'spiral'"):
        from_spec({"kind": "spiral"})
    from nnstab_sym.api import load_design

    text = DESIGN.read_text()
    cut = text[text.index("[task.reference]"):text.index("[law]")]
    (tmp_path / "d.toml").write_text(text.replace(cut, ""))
    with pytest.raises(UsageError, match=r"\(kind = circle \| lemniscate \| line \| expression \| waypoints \| "
                                         r"ellipse\)"):
        load_design(tmp_path / "d.toml")


def test_a_kind_name_is_registered_once(kinds):
    _ellipse_kind()
    with pytest.raises(ValueError, match="registered already"):
        _ellipse_kind()


def test_the_docs_table_of_kinds_is_the_registry(kinds):
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    _ellipse_kind()
    table = hooks.on_page_markdown("<!-- nnstab:curve-kinds -->")
    assert "| `ellipse` | `a` (m, default 2, > 0): the half-axis along x;" in table
    assert [row.split("|")[1].strip(" `") for row in table.splitlines()[2:]] == list(references.KINDS)
    assert "<!-- nnstab:curve-kinds -->" in (ROOT / "docs" / "file-formats.md").read_text()


@pytest.mark.parametrize("text", ["abs(t)", "atan2(sin(t), cos(2*t))", "min(t, 1)", "max(t, 1)"])
def test_an_expression_curve_refuses_the_functions_that_are_not_smooth(text):
    with pytest.raises(UsageError, match=r"reference\.x: atan2/abs/min/max make the reference non-smooth"):
        from_spec({"kind": "expression", "x": text, "y": "t"})
