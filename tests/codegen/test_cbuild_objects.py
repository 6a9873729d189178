"""A build of C that was compiled before (same compiler, flags, Makefile, source and included headers) reuses its
objects from the cache instead of compiling again; anything that changes the object compiles afresh."""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from nnstab_sym.codegen import cbuild

MAKEFILE = """CC ?= gcc
CFLAGS ?= -O2
BUILD ?= build
OBJ = $(BUILD)/a.o $(BUILD)/b.o
all: $(BUILD)/lib.a
$(BUILD)/%.o: %.c
\t@mkdir -p $(BUILD)
\t$(CC) $(CFLAGS) -c $< -o $@
$(BUILD)/lib.a: $(OBJ)
\tar rcs $@ $^
"""


@pytest.fixture
def folder(tmp_path, monkeypatch):
    if shutil.which("gcc") is None or shutil.which("make") is None:
        pytest.skip("needs gcc and make")
    monkeypatch.setenv("NNSTAB_CACHE_DIR", str(tmp_path / "cache"))
    src = tmp_path / "src"
    src.mkdir()
    (src / "Makefile").write_text(MAKEFILE)
    (src / "k.h").write_text("#define K 2\n")
    (src / "a.c").write_text('#include "k.h"\nint a(int x) { return K * x; }\n')
    (src / "b.c").write_text("int b(int x) { return x + 1; }\n")
    log = tmp_path / "cc.log"
    cc = tmp_path / "cc"  # gcc that notes each file it compiles
    cc.write_text(f'#!/bin/sh\nfor a in "$@"; do case "$a" in *.c) echo "$a" >> {log};; esac; done\nexec gcc "$@"\n')
    cc.chmod(cc.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("CC", str(cc))
    return src, log


def _compiled(log: Path) -> list[str]:
    names = sorted(log.read_text().split()) if log.exists() else []
    log.unlink(missing_ok=True)
    return names


def test_a_second_build_of_the_same_c_reuses_the_objects(folder, tmp_path):
    src, log = folder
    cbuild.make(src, tmp_path / "b1")
    assert _compiled(log) == ["a.c", "b.c"]
    cbuild.make(src, tmp_path / "b2")
    assert _compiled(log) == []  # nothing compiled: both objects from the cache
    for n in ("a.o", "b.o", "lib.a"):
        assert (tmp_path / "b2" / n).read_bytes() == (tmp_path / "b1" / n).read_bytes()


def test_a_changed_header_flag_or_source_compiles_afresh(folder, tmp_path):
    src, log = folder
    cbuild.make(src, tmp_path / "b1")
    _compiled(log)
    (src / "k.h").write_text("#define K 3\n")  # a.c includes it: a.c again, b.c reused
    cbuild.make(src, tmp_path / "b2")
    assert _compiled(log) == ["a.c"]
    cbuild.make(src, tmp_path / "b3", opt="-O1")  # other flags: both again
    assert _compiled(log) == ["a.c", "b.c"]
    (src / "b.c").write_text("int b(int x) { return x + 2; }\n")
    cbuild.make(src, tmp_path / "b4", opt="-O1")
    assert _compiled(log) == ["b.c"]


def test_with_the_cache_off_everything_compiles(folder, tmp_path, monkeypatch):
    src, log = folder
    cbuild.make(src, tmp_path / "b1")
    _compiled(log)
    monkeypatch.setenv("NNSTAB_NO_CACHE", "1")
    cbuild.make(src, tmp_path / "b2")
    assert _compiled(log) == ["a.c", "b.c"]
    assert os.environ["NNSTAB_NO_CACHE"] == "1"
