"""`nnstab bench` (codegen/bench.py) measures honestly: the scalar step starts from the same state on every repeat,
segments are interleaved and the best of each counts, bench.md names the CPU and its vector ISA and every row's
build, and the batched kernel's verdict on the ≥ 4× target follows from the measured ratio."""

from __future__ import annotations

import platform

import numpy as np
import pytest

from nnstab_sym.codegen import bench
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation.design import load
from nnstab_sym.simulation.integrate import initial_state, param_vector

X86 = platform.machine() in ("x86_64", "AMD64")

AMD = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 1
model name\t: AMD EPYC
stepping\t: 1
flags\t\t: fpu sse sse2 pni ssse3 fma sse4_1 sse4_2 avx f16c avx2 bmi2

processor\t: 1
vendor_id\t: AuthenticAMD
model name\t: Another CPU
flags\t\t: fpu sse sse2 avx512f
"""
INTEL = "vendor_id\t: GenuineIntel\nmodel name\t: Intel(R) Xeon(R) Processor\nflags\t\t: sse2 avx avx2 fma avx512f\n"


def test_cpu_info_reads_the_first_processor_and_its_vector_isa():
    amd, intel = bench.cpu_info(AMD), bench.cpu_info(INTEL)
    assert (amd["model_name"], amd["vendor"], amd["family"], amd["model"], amd["stepping"]) == \
        ("AMD EPYC", "AuthenticAMD", "25", "1", "1")
    assert amd["isa"] == {"sse2": True, "avx": True, "avx2": True, "fma": True, "avx512f": False}
    assert intel["isa"]["avx512f"] and intel["family"] == "?"
    assert bench.cpu_info("")["isa"] == {}


def test_bench_md_names_the_cpu_its_isa_and_what_march_native_means():
    m = dict(bench.cpu_info(AMD), cores=2, system="Linux x86_64", compiler="gcc", march_native="znver3")
    text = bench.machine_text(m)
    assert text.startswith("AMD EPYC (AuthenticAMD, family 25, model 1, stepping 1), 2 cores, Linux x86_64")
    assert "SSE2, AVX, AVX2, FMA present, AVX-512F absent" in text and "`gcc -march=native` targets znver3" in text
    m = dict(bench.cpu_info(INTEL), cores=2, system="Linux x86_64", compiler="gcc", march_native="icelake-server")
    assert "AVX-512F present" in bench.machine_text(m) and "absent" not in bench.machine_text(m)


@pytest.mark.skipif(not X86, reason="x86-64 target options")
def test_the_isa_a_build_targets_comes_from_its_flags():
    assert bench.isa("-O2") == "SSE2"
    assert bench.isa("-O2 -march=haswell") == "AVX2"
    assert bench.isa("-O2 -march=skylake-avx512") == "AVX-512F"


def test_the_scalar_step_is_timed_from_the_same_state_every_repeat(tmp_path):
    """The loop steps its state in place: time_scalar gives it a copy, so x0 does not advance from one repeat to
    the next (np.ascontiguousarray(x0) is x0 itself, which advanced 5000 steps a repeat)."""
    sc = load(verify_dir() / "designs" / "paper-smooth.toml")
    x0, p = initial_state(sc), param_vector(sc, "nn")
    start = x0.copy()
    lib = bench._scalar_library(sc.law, "-O1", len(x0), tmp_path)
    _, first = bench.time_scalar(lib, x0, p, sc.dt, 50)
    _, second = bench.time_scalar(lib, x0, p, sc.dt, 50)
    assert np.array_equal(x0, start)
    assert np.array_equal(first, second) and not np.array_equal(first, start)


def test_segments_are_interleaved_in_alternating_order_and_the_best_counts():
    calls, times = [], {"a": iter([3.0, 1.0, 2.0, 5.0]), "b": iter([8.0, 9.0, 4.0, 6.0])}

    def segment(key):
        def run():
            calls.append(key)
            return next(times[key])
        return run

    best = bench._interleaved({"a": (segment("a"), 1), "b": (segment("b"), 2)}, rounds=4)
    assert calls == ["a", "b", "b", "a", "a", "b", "b", "a"]
    assert best == {"a": 1.0, "b": 2.0}


def _result(kernel_us: float) -> dict:
    """A made-up bench.json (not measurements) with the batched kernel at kernel_us per robot-step."""
    c = {"step_us": 2.0, "raw_step_us": 1.8, "control_us": 0.3, "scenario_s": 0.1, "ops_ns": [0.3] * 6}
    scalar = {"step_us": 1.6, "flags": "-std=c99 -O3 -march=native -fPIC -fno-semantic-interposition -shared",
              "isa": "AVX2", "steps": 2500, "segment_s": 0.004}
    kernel = {"opt": "-O3 -march=native", "class": "native", "flags": "-std=c99 -O3 -march=native -fPIC -shared",
              "isa": "AVX2", "lanes": 4, "robot_step_us": kernel_us, "steps": 160, "segment_s": 0.0039}
    return {"date": "2026-12-14", "law": "smooth",
            "machine": dict(bench.cpu_info(AMD), cores=2, system="Linux x86_64", compiler="gcc",
                            march_native="znver3"),
            "versions": "gcc 12", "c_flags": dict(bench.C_BUILDS), "c_isa": {k: "SSE2" for k in bench.C_BUILDS},
            **{k: dict(c) for k in bench.C_BUILDS}, "vm_call_us": 70.0, "vm_mapaccum_step_us": 15.0,
            "vm_mapaccum_scenario_s": 0.45, "numpy_step_us": 230.0, "numpy_default_step_us": 430.0,
            "scipy_rhs_us": 60.0, "scipy_1s_s": 0.05, "scipy_nfev": 830, "bound_us": 1.8,
            "op_costs_ns": {"add/sub": 0.3}, "op_classes": {"add/sub": 5118}, "sampling_67_evals_per_s": 1e7,
            "certificate_67_s": 0.07, "certificate_67_boxes": 164, "default_campaign_s": 11.0,
            "default_campaign_exit": 0,
            "batched": {"robots": 64, "segment_s": 0.004, "rounds": 80, "all_cores_robot_steps_per_s": 5e6,
                        "threads": 2, "scalar": {"native": {"-O3 -march=native": scalar,
                                                            "-O2 -march=native": dict(scalar, step_us=1.7)}},
                        "kernels": {"O3_native": kernel}},
            "cvodes_reference": {"n_hidden": 50, "n_state": 458, "horizon_s": 3.0, "rk4_s": 0.25,
                                 "reference_s": 0.45, "pose_max_abs": 3e-11}}


def test_the_table_gives_every_row_its_build_and_the_verdict_from_the_measured_ratio():
    met, missed = bench.markdown(_result(0.38)), bench.markdown(_result(0.42))  # 1.6 µs / 0.38 = 4.2×, / 0.42 = 3.8×
    row = next(ln for ln in met.splitlines() if ln.startswith("| batched C, -O3 -march=native, the studies' build"))
    assert "4.21× the scalar step (1.6 µs at `-O3 -march=native`)" in row and "target ≥ 4×: met" in row
    assert "(AVX2) |" in row and "4 robots per block" in row and "(3.9 ms; the scalar's 4 ms)" in row
    assert "target ≥ 4×: not met" in next(ln for ln in missed.splitlines() if "the studies' build: one" in ln)
    table = [ln for ln in met.splitlines() if ln.startswith("| ")]
    assert table[0] == "| what | measured | note | build |"
    assert all(ln.count(" | ") == 3 for ln in table)
    assert "AVX-512F absent" in met
    assert "extrapolated, not a run" in met


def test_the_verifier_rows_and_only_verifier_keeps_the_other_rows(monkeypatch):
    """The certificate targets and the corpus counts are rows of the table; `--only verifier` measures only the
    verifier's rows (here a stand-in), keeps every other key of the committed table and names both runs."""
    old = _result(0.38)
    assert "rerun `nnstab bench --only verifier`" in bench.markdown(old)  # a table from before the rows
    cert = {"verdict": "holds", "technique": "SOS, exact check", "s": 0.5, "worst_margin": None}
    rows = {f"cert_{k}": dict(cert) for k in ("54_ranged", "56", "56_ge")}
    rows["cert_54_k3_eighth"] = dict(cert, verdict="fails", technique="a given counterexample", worst_margin=-0.12)
    rows["cert_poly6"] = dict(cert, terms=35)
    rows["corpus"] = {"claims": 175, "holds": 68, "fails": 32, "undecided": 49, "undefined": 26, "broken": 0, "s": 24}
    monkeypatch.setattr(bench, "_verification", lambda: dict(rows, one_claim_campaign_s=2.0, default_campaign_s=9.0))
    new = bench.verifier_only(old)
    assert {k: v for k, v in new.items() if k in old and k != "default_campaign_s"} == \
        {k: v for k, v in old.items() if k != "default_campaign_s"}
    md = bench.markdown(new)
    assert "68 sound holds, 32 sound fails, 49 undecided, 26 undefined | 0 wrong verdicts" in md
    assert "holds (SOS, exact check); target < 10 s" in md and "margin -0.12 in Arb" in md
    assert "measured again by `nnstab bench --only verifier`" in md
    assert all(ln.count(" | ") == 3 for ln in md.splitlines() if ln.startswith("| "))


def test_the_one_claim_row_says_what_warm_means_and_gives_the_cold_figure():
    # mutant: the note without the cold figure (or a table of before the split read as if it had one: KeyError)
    cert = {"verdict": "holds", "technique": "SOS, exact check", "s": 0.5, "worst_margin": None}
    rows = {f"cert_{k}": dict(cert) for k in ("54_ranged", "56", "56_ge")}
    rows["cert_54_k3_eighth"] = dict(cert, verdict="fails", worst_margin=-0.12)
    rows["cert_poly6"] = dict(cert, terms=35)
    rows["corpus"] = {"claims": 175, "holds": 68, "fails": 32, "undecided": 49, "undefined": 26, "broken": 0, "s": 24}
    r = dict(_result(0.38), **rows, one_claim_campaign_s=1.21, one_claim_campaign_cold_s=2.34,
             one_claim_campaign_env={"s": 1.56, "no_bytecode": True})
    row = next(ln for ln in bench.markdown(r).splitlines() if ln.startswith("| one-claim campaign"))
    assert "| 1.21 s |" in row and "warm: the cache holds what a run before wrote" in row
    assert "cold, an empty cache: 2.34 s" in row and "(PYTHONDONTWRITEBYTECODE=1: nnstab-sym compiled in every " \
        "process): 1.56 s" in row and row.count(" | ") == 3
    old = dict(r, one_claim_campaign_s=4.38)
    del old["one_claim_campaign_cold_s"], old["one_claim_campaign_env"]
    assert "| 4.38 s | the median of 5 (target < 1.5 s) |" in bench.markdown(old)
