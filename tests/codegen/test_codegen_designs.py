"""C for a design other than the committed one: N_h = 5 built with the Makefile and with CMake, its demo equal to
`nnstab simulate --backend c` and to the VM; the parameters as a named struct and the state initialiser; designs the
C does not cover refused in one line."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from nnstab_sym.paths import verify_dir

PAPER = verify_dir() / "designs" / "paper-smooth.toml"


@pytest.fixture(scope="module")
def nh5(tmp_path_factory):
    """paper-smooth at N_h = 5 over 2 s: its C generated (`nnstab codegen FILE --out`) and built with make -O1."""
    from nnstab_sym.codegen import cbuild

    tmp = tmp_path_factory.mktemp("nh5")
    text = PAPER.read_text().replace("horizon = 30.0", "horizon = 2.0")
    text = text.replace("n_hidden = 10", "n_hidden = 5") if "n_hidden" in text else text + "\n[nn]\nn_hidden = 5\n"
    (tmp / "nh5.toml").write_text(text)
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "codegen", str(tmp / "nh5.toml"), "--out",
                        str(tmp / "c")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    build = cbuild.make(tmp / "c", tmp / "c" / "build", opt="-O1")
    return tmp, build


def test_n_hidden_5_builds_and_its_demo_is_simulate_with_the_c_step(nh5):
    from nnstab_sym.codegen import cbuild
    from nnstab_sym.simulation import design
    from nnstab_sym.simulation import integrate as sim

    tmp, build = nh5
    sc = design.load(tmp / "nh5.toml")
    assert sc.n_hidden == 5 and "#define NNSTAB_NH 5" in (tmp / "c" / "nnstab.h").read_text()
    assert not (tmp / "c" / "nnstab_batch_smooth.c").exists()  # the batched kernel is for N_h = 10
    demo = cbuild.run_demo(build, tmp / "demo.csv")
    c_step = cbuild.external("nnstab_step_smooth", build)
    with_c = sim.simulate(sc, "nn", step=c_step)
    vm = sim.simulate(sc, "nn")
    assert demo.shape == (with_c.X.shape[0], 7)
    assert np.abs(demo[:, 1:7] - with_c.X[:, :6]).max() <= 1e-12
    assert np.abs(demo[:, 1:7] - vm.X[:, :6]).max() <= 1e-9


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_n_hidden_5_builds_with_cmake_and_its_demo_equals_the_makefile_one(nh5):
    from nnstab_sym.codegen import cbuild

    tmp, build = nh5
    out = tmp / "cmake-build"
    for cmd in (["cmake", "-S", str(tmp / "c"), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release",
                 "-DCMAKE_C_FLAGS_RELEASE=-O1"], ["cmake", "--build", str(out), "-j2"]):
        p = subprocess.run(cmd, capture_output=True, text=True)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    a = cbuild.run_demo(build, tmp / "make.csv")
    b = cbuild.run_demo(out, tmp / "cmake.csv")
    assert np.abs(a - b).max() <= 1e-12


PARAMS_C = r"""
#include <math.h>
#include <stdio.h>
#include "nnstab.h"
int main(void) {
  nnstab_params P;
  double p[NNSTAB_NP], pc[NNSTAB_NPC], x[NNSTAB_NX], V0[NNSTAB_NV];
  double pose[3] = {1.0, 2.0, 0.5}, nu[2] = {0.1, -0.2}, bad[3] = {1.0, NAN, 0.0};
  int i;
  nnstab_params_default(&P);
  P.m = 15.0;
  nnstab_params_p(&P, p);
  nnstab_params_pc(&P, pc);
  for (i = 0; i < NNSTAB_NP; ++i) printf("%.17g ", p[i]);
  printf("\n");
  for (i = 0; i < NNSTAB_NPC; ++i) printf("%.17g ", pc[i]);
  printf("\n");
  for (i = 0; i < NNSTAB_NV; ++i) V0[i] = 0.01 * i;
  printf("%d %d %d ", nnstab_init_state(NULL, nu, 0.0, V0, x), nnstab_init_state(bad, nu, 0.0, V0, x),
         nnstab_init_state(pose, nu, 0.3, V0, x));
  for (i = 0; i < NNSTAB_NX; ++i) printf("%.17g ", x[i]);
  printf("\n");
  return 0;
}
"""


def test_the_named_parameter_struct_and_the_state_initialiser(nh5):
    from nnstab_sym.codegen.paper_c import controller_params
    from nnstab_sym.simulation.closed_loop import params_spec

    tmp, build = nh5
    (tmp / "params.c").write_text(PARAMS_C)
    exe = tmp / "params"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(tmp / "c"),
                    str(tmp / "params.c"), str(build / "libnnstab.a"), "-lm", "-o", str(exe)], check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()
    p = [float(v) for v in lines[0].split()]
    want = {q.name: q.default for q in params_spec()} | {"m": 15.0}
    assert p == list(want.values())  # the order of p, the paper's defaults, the field set by name
    assert [float(v) for v in lines[1].split()] == [want[str(s)] for s in controller_params("smooth")]
    codes, x = lines[2].split()[:3], [float(v) for v in lines[2].split()[3:]]
    assert codes == ["3", "1", "0"]
    nw = 2 * (5 + 1)
    assert x[:6] == [1.0, 2.0, 0.5, 0.1, -0.2, 0.3] and x[6:6 + nw] == [0.0] * nw
    assert x[6 + nw:] == [0.01 * i for i in range(7 * 5)]


def test_the_struct_fields_say_what_each_parameter_is_with_its_unit(nh5):
    tmp, _build = nh5
    h = (tmp / "c" / "nnstab.h").read_text()
    assert "  double m;       /* p[17]: true mass (§4) [kg] */" in h
    assert "  double k4_1;    /* p[4]: K4 = diag(25, 25) (§4) [N s/m] */" in h


def test_designs_the_c_does_not_cover_are_one_line(tmp_path):
    """Tracking and path designs are generated now (tests/codegen/test_codegen_tracking.py); a bad request on one is one
    line, exit 2."""
    track = verify_dir() / "designs" / "tracking-figure-eight.toml"
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "codegen", str(track), "--only", "nnstab_warp_drive",
                        "--out", str(tmp_path / "c")], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "unknown function 'nnstab_warp_drive'" in p.stderr and "nnstab_step_tracking" in p.stderr
