"""The C targets: one front (`generate.generate`) over shared cores; which C covers a design is a registry, the
generator lists its own files, and a new kind of design's C is one registered subclass."""

from __future__ import annotations

import casadi as ca
import pytest

from nnstab_sym.codegen import c_target, generate
from nnstab_sym.codegen.design_c import DesignC
from nnstab_sym.codegen.paper_c import PaperLaws
from nnstab_sym.codegen.spec import Spec
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import generated_dir, verify_dir
from nnstab_sym.simulation import design


def _design(name: str):
    return design.load(verify_dir() / "designs" / f"{name}.toml")


def test_the_built_in_targets_cover_the_committed_designs_they_name():
    assert c_target.TARGETS[:2] == [PaperLaws, DesignC]
    assert type(c_target.target_for(_design("paper-smooth"))) is PaperLaws
    assert type(c_target.target_for(_design("paper-exponential"))) is PaperLaws
    for name in ("tracking-figure-eight", "path-figure-eight", "omni-tracking", "tricycle-tracking"):
        assert type(c_target.target_for(_design(name))) is DesignC, name


def test_the_generators_file_list_is_what_it_writes_and_generated_is_the_paper_smooth_folder():
    sc = _design("paper-smooth")
    files = generate.generate(sc)
    assert sorted(files) == sorted(generate.file_names(sc))
    committed = {p.name for p in generated_dir().iterdir() if p.is_file()}
    assert committed == set(files)  # generated/ is what the one front makes for paper-smooth (bytes: test_artifacts)
    sc = _design("tracking-figure-eight")
    assert sorted(generate.generate(sc)) == sorted(generate.file_names(sc))
    assert not any(n.startswith("nnstab_batch") for n in generate.file_names(sc))


def test_a_design_no_target_covers_is_one_line():
    with pytest.raises(UsageError) as err:
        generate.file_names(_design("paper-smooth-switch"))
    msg = str(err.value)
    assert "\n" not in msg and "no generated C covers diffdrive with law 'smooth-blend'" in msg
    assert PaperLaws.name in msg and DesignC.name in msg  # the message reads the registry
    with pytest.raises(UsageError, match="controller.input_scale is not supported"):
        generate.generate(_design("paper-smooth-scaled"))  # covered, and refused by its target


@pytest.fixture
def blend_target():
    """A C target a newcomer adds in one place: the smooth-switch law's designs, with one toy function."""

    class Blend(c_target.CTarget):
        name = "the smooth switch (a test)"

        @classmethod
        def covers(cls, sc):
            return sc.law == "smooth-blend"

        def specs(self):
            x = ca.SX.sym("x", 2)
            return [Spec("nnstab_twice", "2x", lambda: ca.Function("nnstab_twice", [x], [2 * x], ["x"], ["y"]))]

        def wrapper(self, funcs):
            return "/* nnstab.h */\n", "/* nnstab.c */\n"

        def scenario_header(self):
            return f"/* {self.sc.name} */\n"

    c_target.register_target(Blend)
    yield Blend
    c_target.TARGETS.remove(Blend)


def test_a_new_target_is_one_registered_subclass(blend_target):
    sc = _design("paper-smooth-switch")
    files = generate.generate(sc, folder="out/blend")
    assert sorted(files) == sorted(generate.file_names(sc))
    assert "nnstab_twice.c" in files and files["nnstab_scenario.h"] == "/* paper-smooth-switch */\n"
    assert "nnstab_twice.c" in files["Makefile"] and "`make -C out/blend`" in files["REPORT.md"]
    with pytest.raises(TypeError):
        c_target.register_target(object)
