"""Platforms, laws and controllers each have one list, which the messages and the docs read."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from nnstab_sym.codegen import batched, design_c, paper_c, steps
from nnstab_sym.errors import UsageError
from nnstab_sym.model.platforms import BUILTIN
from nnstab_sym.simulation import closed_loop, design, scenario

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "nnstab_sym"


def test_each_list_has_one_source():
    assert scenario.PLATFORMS == tuple(BUILTIN)
    assert paper_c.LAWS is batched.LAWS is design.TASKS["point"] is closed_loop.PAPER_LAWS
    assert paper_c.CONTROLLER_MODE == design_c.CONTROLLER_MODE == closed_loop.switches("nn")
    assert closed_loop.MODES == {n: c.switches for n, c in closed_loop.CONTROLLERS.items()}


@pytest.mark.parametrize("literal, once", [(r'"c_nn", "c_or", "c_ff", "c_fb", "c_rob"', 1),
                                           (r'"diffdrive", "(omni|tricycle)", "(omni|tricycle)"', 0),
                                           (r'"smooth", "exponential"', 1)])
def test_no_list_is_written_out_twice(literal, once):
    # the switches and the paper's laws are spelled out once in the package; the platforms only as BUILTIN's keys
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in sorted(PKG.rglob("*.py"))
            for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if re.search(literal, line)]
    assert len(hits) == once, hits


def test_messages_read_the_lists():
    with pytest.raises(UsageError, match=r"not 'tracking'") as e:
        steps.compiled_step("tracking")
    assert " and ".join(closed_loop.PAPER_LAWS) in str(e.value)


def test_the_docs_list_every_controller():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    text = hooks.on_page_markdown("<!-- nnstab:controllers -->")
    assert text == ", ".join(f"`{c.name}` ({c.doc})" for c in closed_loop.CONTROLLERS.values())
    assert "<!-- nnstab:controllers -->" in (ROOT / "docs" / "file-formats.md").read_text()
