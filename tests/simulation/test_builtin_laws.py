"""The built-in platforms state their tracking laws in their declarations, as platform files do (issue #26)."""

from dataclasses import replace

import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model import platform_laws
from nnstab_sym.model.platforms import get_platform
from nnstab_sym.simulation import closed_loop as cl


@pytest.mark.parametrize("name", ["omni", "tricycle"])
def test_the_loop_uses_the_law_the_declaration_states(name):
    p = get_platform(name)
    assert p.tracking_law is not None
    assert cl.tracking_law_of(name, p) is p.tracking_law  # no lookup by name: the declaration's own
    stated = platform_laws.omni_nu_c() if name == "omni" else platform_laws.tricycle_nu_c(p.q[3])
    assert p.tracking_law == stated
    assert not hasattr(cl, "PLATFORM_LAWS") and not hasattr(cl, "LAW_GAINS")


def test_a_declared_law_gain_is_a_loop_parameter_with_its_description():
    spec = {q.name: q for q in cl.platform_params(get_platform("tricycle"))}
    k_phi = spec["k_phi"]
    assert (k_phi.default, k_phi.doc, k_phi.positive, k_phi.unit) == \
        (5.0, "tricycle law: steering-angle feedback gain k_φ", True, "1/s")
    # a stated law with k_phi but no declared gain gets the loop's generic one
    bare = replace(get_platform("tricycle"), law_gains=())
    assert {q.name: q for q in cl.platform_params(bare)}["k_phi"] is cl.STEERING_GAIN


def test_a_built_in_platform_without_its_law_is_refused_in_one_line():
    # the mutant of the declaration: the law removed; the loop does not find it by the platform's name
    bare = replace(get_platform("omni"), tracking_law=None)
    assert cl.tracking_law_of("omni", bare) is None
    with pytest.raises(UsageError, match=r"^no tracking law for platform 'omni' \(built-in: diffdrive, omni, "
                                         r"tricycle;[^\n]*$"):
        cl._build_tracking("omni", bare, 2, None)


def test_the_tricycle_law_reads_the_nominal_wheelbase_not_the_true_one():
    p = get_platform("tricycle")
    names = {str(s) for s in p.tracking_law.free_symbols}
    assert "L_n" in names and "L" not in names and cl.law_parameters(p) == ()
    assert p.tracking_law.has(p.q[3]) and not p.tracking_law.has(*p.nu)
    assert isinstance(p.tracking_law, sp.MatrixBase)
