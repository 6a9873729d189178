"""A platform declared in Python, written as a platform file (platform_file.dumps), reads back to the same
derivation, and a design can run the NN loop on it: the route from a script to the CLI with no code executed."""

from __future__ import annotations

import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest
import sympy as sp

from nnstab_sym.model.dynamics import derive
from nnstab_sym.model.platform_file import _file_names, dumps, parse_platform
from nnstab_sym.model.platforms import get_platform
from nnstab_sym.paths import verify_dir

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _wheeled():
    sys.path.insert(0, str(EXAMPLES))
    try:
        from own_platform import wheeled_base
    finally:
        sys.path.remove(str(EXAMPLES))
    return wheeled_base()


@pytest.mark.parametrize("make", [_wheeled, lambda: get_platform("omni"), lambda: get_platform("tricycle")],
                         ids=["own-wheeled", "omni", "tricycle"])
def test_a_written_platform_derives_the_same_reduced_model(make):
    p = make()
    back = parse_platform(tomllib.loads(dumps(p)), "p.toml")
    rn = _file_names(p)
    a, b = derive(p), derive(back)
    for name in ("Mbar", "Vbar", "Bbar"):
        A, B = getattr(a, name).xreplace(rn), getattr(b, name)
        assert A.shape == B.shape and sp.simplify(A - B) == sp.zeros(*A.shape), name
    assert [str(rn.get(s, s)) for s in p.q] == [str(s) for s in back.q]
    assert {str(rn.get(s, s)): v for s, v in p.params.items()} == {str(s): v for s, v in back.params.items()}


def test_a_python_platform_runs_in_a_design_through_its_file(tmp_path):
    from nnstab_sym.model.symbols import e1, e2, e3, k1, k2, k3, v_r
    from nnstab_sym.model.tracking import w_r
    from nnstab_sym.simulation import design, integrate

    p = replace(_wheeled(), tracking_law=sp.Matrix([v_r * sp.cos(e3) + k1 * e1,
                                                    w_r + k2 * v_r * sp.sin(e3) / e3 * e2 + k3 * e3]))
    with pytest.raises(Exception, match="divides by zero on the reference"):  # sin(e3)/e3: refused as in a file
        parse_platform(tomllib.loads(dumps(p)), "p.toml")
    from nnstab_sym.model.functions import Sinc

    p = replace(p, tracking_law=sp.Matrix([v_r * sp.cos(e3) + k1 * e1, w_r + k2 * v_r * Sinc(e3) * e2 + k3 * e3]))
    (tmp_path / "mine.toml").write_text(dumps(p))
    assert 'sinc(e3)' in (tmp_path / "mine.toml").read_text()
    text = (verify_dir() / "designs" / "wheeled-tracking.toml").read_text()
    text = text.replace('file = "../../examples/wheeled.toml"', 'file = "mine.toml"')
    text = text.replace("horizon = 40.0", "horizon = 1.0").replace("transient = 10.0", "transient = 0.5")
    (tmp_path / "d.toml").write_text(text)
    sc = design.load(tmp_path / "d.toml")
    tr = integrate.simulate(sc, "nn")
    ref = design.load(verify_dir() / "designs" / "wheeled-tracking.toml")
    from dataclasses import replace as rp

    same = integrate.simulate(rp(ref, horizon=1.0, reference=dict(ref.reference, transient=0.5)), "nn")
    assert abs(tr.X - same.X).max() < 1e-9  # the file written from Python is the example's platform


def test_the_written_file_says_abs_max_e_and_full_floats_in_the_file_language():
    """Abs, Max, Min, E and a float that 15 digits would round each read back exactly; what the file language
    cannot say is one line at writing time."""
    from nnstab_sym.errors import PlatformError, UsageError

    p = get_platform("omni")
    x = p.q[0]
    extra = sp.Float("0.30000000000000004") * sp.E * sp.Abs(x) + sp.Max(1, x) - sp.Min(1, x)
    q = replace(p, B=p.B + sp.ones(*p.B.shape) * extra)
    written = dumps(q)
    assert "0.30000000000000004" in written and "exp(1)" in written and "abs(" in written and "max(" in written
    back = parse_platform(tomllib.loads(written), "p.toml")
    at = {s: 0.3 + 0.1 * i for i, s in enumerate(sorted(back.B.free_symbols, key=str))}
    diff = (back.B - q.B.xreplace(_file_names(p))).xreplace(at).evalf(30)
    assert max(abs(float(v)) for v in diff) < 1e-15  # the parser reads 0.30000000000000004 as 3/10: 4e-17 off
    with pytest.raises((PlatformError, UsageError), match="unknown function"):
        dumps(replace(p, B=p.B + sp.ones(*p.B.shape) * sp.floor(x)))
