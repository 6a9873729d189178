"""The contracts of the generated C API (nnstab.h), probed from C by tests/codegen/c/contracts.c.

NaN and ±inf at every array entry and scalar, bad law values, NULL pointers, out-of-range dt and
parameters, divergence (nnstab_simulate in the middle of a run), the order of the checks; outputs
untouched on every non-zero return.  Built with -O2, with -O3 -ffast-math (where isfinite() and NaN
comparisons fold away) and under ASan + UBSan with and without -ffast-math; gcc, and clang where
installed.  Mutants of nnstab.c show that the probes fail when a contract is broken.
"""

import os
import re
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path

import pydantic
import pytest

from nnstab_sym.codegen import paper_c as codegen
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import generated_dir
from nnstab_sym.simulation import scenario
from nnstab_sym.simulation.closed_loop import params_spec
from nnstab_sym.simulation.scenario import Design

GEN = generated_dir()
PROBES = Path(__file__).parent / "c" / "contracts.c"
STRICT = "-std=c99 -Wall -Wextra -Werror -pedantic".split()
SAN = "-fsanitize=address,undefined -fno-sanitize-recover=all"
OPTS = {"O2": "-O2", "O3-fast-math": "-O3 -ffast-math"}
# name: (flags of nnstab.c and the probes, the OPTS entry the generated functions are built with)
CONFIGS = {
    "O2": ("-O2", "O2"),
    "O3-fast-math": ("-O3 -ffast-math", "O3-fast-math"),
    "asan-ubsan": (f"-O1 {SAN}", "O2"),
    "asan-ubsan-fast-math": (f"-O3 -ffast-math {SAN}", "O3-fast-math"),
}
COMPILERS = [cc for cc in ("gcc", "clang") if shutil.which(cc)]
ENV = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1", UBSAN_OPTIONS="halt_on_error=1")
pytestmark = pytest.mark.skipif(not COMPILERS, reason="needs gcc or clang")


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def objects(tmp_path_factory):
    """The generated functions (all but the wrapper nnstab.c) compiled once per compiler and OPTS
    entry, two compilations at a time: {(cc, opt): [object files]}."""
    root = tmp_path_factory.mktemp("objects")
    sources = [GEN / f"{s.name}.c" for s in codegen.specs()]
    jobs = [(cc, opt, src) for cc in COMPILERS for opt in OPTS for src in sources]

    def compile_one(job):
        cc, opt, src = job
        out = root / f"{cc}-{opt}-{src.stem}.o"
        p = _run([cc, *STRICT, *OPTS[opt].split(), "-c", str(src), "-o", str(out)])
        assert p.returncode == 0, p.stderr
        return out

    with ThreadPoolExecutor(2) as pool:
        done = list(pool.map(compile_one, jobs))
    return {(cc, opt): [o for o, (c, op, _) in zip(done, jobs, strict=True) if (c, op) == (cc, opt)]
            for cc in COMPILERS for opt in OPTS}


@pytest.fixture(scope="module")
def probes_object(tmp_path_factory):
    """contracts.c compiled once per compiler and configuration (lazily): a function (cc, config) -> .o"""
    root, cache = tmp_path_factory.mktemp("probes"), {}

    def get(cc, config):
        if (cc, config) not in cache:
            out = root / f"contracts-{cc}-{config}.o"
            p = _run([cc, *STRICT, *CONFIGS[config][0].split(), "-I", str(GEN), "-c", str(PROBES), "-o", str(out)])
            assert p.returncode == 0, p.stderr
            cache[cc, config] = out
        return cache[cc, config]

    return get


def _probe(cc, config, objects, probes_object, tmp_path, wrapper=GEN / "nnstab.c"):
    """Build the probes with `config`'s flags against `wrapper` (nnstab.c or a mutant) and run them."""
    flags, opt = CONFIGS[config]
    exe = tmp_path / f"probes-{cc}-{config}"
    p = _run([cc, *STRICT, *flags.split(), "-I", str(GEN), "-c", str(wrapper), "-o", str(exe) + ".o"])
    assert p.returncode == 0, p.stderr
    p = _run([cc, *flags.split(), str(probes_object(cc, config)), str(exe) + ".o", *map(str, objects[cc, opt]),
              "-lm", "-o", str(exe)])
    assert p.returncode == 0, p.stderr
    return _run([str(exe)], env=ENV)


def _summary(r):
    m = re.search(r"probes: (\d+) run, (\d+) failed", r.stdout)
    return (int(m.group(1)), int(m.group(2))) if m else None


@cache
def _links_sanitizers(cc: str) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp, "main.c")
        src.write_text("int main(void) { return 0; }\n")
        return _run([cc, *SAN.split(), str(src), "-o", str(Path(tmp, "main"))]).returncode == 0


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("config", CONFIGS)
def test_contract_probes_pass(objects, probes_object, tmp_path, cc, config):
    if SAN in CONFIGS[config][0] and not _links_sanitizers(cc):
        pytest.skip(f"{cc} has no sanitizer runtime installed")
    r = _probe(cc, config, objects, probes_object, tmp_path)
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    run, failed = _summary(r)
    assert failed == 0 and run > 6000, r.stdout[-2000:]
    assert "nnstab_simulate diverges at dt" in r.stdout  # the divergence probe found its case


# mutants of nnstab.c, each breaking one contract: (name, old text, new text, a line the probes must print)
_FINITE = "  if (!all_finite(x, NNSTAB_NX) || !all_finite(p, NNSTAB_NP) || !finite_1(t) || !finite_1(dt))" \
          " return NNSTAB_NONFINITE;\n"
_RANGE = "  if (!positive(dt) || !params_in_range(p, NNSTAB_NP, NNSTAB_P_POSITIVE, NNSTAB_P_NONNEG))" \
         " return NNSTAB_RANGE;\n"
MUTANTS = [
    ("scalars by isfinite()", "static int finite_1(double v) { return all_finite(&v, 1); }",
     "static int finite_1(double v) { return isfinite(v); }", "NaN or inf input"),
    ("law not validated", "{ return law != NNSTAB_SMOOTH && law != NNSTAB_EXPONENTIAL; }",
     "{ (void)law; return 0; }", "bad law"),
    ("simulate in one pass",
     "  if (run(law, a, t0, dt, pl, n_steps, log_every, NULL)) return NNSTAB_DIVERGED;", "",
     "divergence at a late step leaves traj untouched"),
    ("dt <= 0 accepted", _RANGE, _RANGE.replace("!positive(dt)", "!finite_1(dt)"), "nnstab_step: must be > 0"),
    ("p ranges not checked", "  int i, ok = 1;\n", "  int i, ok = 1;\n  return 1;\n", "must be > 0"),
    ("eps = 0 refused", "{ return bits(&v) < EXP_BITS || bits(&v) == SIGN_BIT; }", "{ return positive(v); }",
     "0 is >= 0"),
    ("step writes x_next before its check",
     "if (step_into(law, x, t, dt, p, out) || !all_finite(out, NNSTAB_NX)) return NNSTAB_DIVERGED;",
     "if (step_into(law, x, t, dt, p, x_next) || !all_finite(x_next, NNSTAB_NX)) return NNSTAB_DIVERGED;",
     "nnstab_step: diverging input"),
    ("final time not checked", " || !finite_1(t0 + dt * (double)n_steps)) return", ") return",
     "t0 + n_steps * dt not finite"),
    ("range checked before NaN", _FINITE, _RANGE + _FINITE, "NaN before the range"),
]

def _mutant(tmp_path, old, new):
    src = (GEN / "nnstab.c").read_text()
    assert src.count(old) == 1, f"mutant anchor not found once: {old!r}"
    body = src.replace(old, new)
    if "isfinite" in new:
        body = "#include <math.h>\n" + body
    path = tmp_path / "nnstab_mutant.c"
    path.write_text(body)
    return path


@pytest.mark.parametrize(("name", "old", "new", "needle"), MUTANTS, ids=[m[0] for m in MUTANTS])
def test_the_probes_kill_each_mutant(objects, probes_object, tmp_path, name, old, new, needle):
    """Under -O3 -ffast-math (where the isfinite() of the old wrapper folds away: the issue's fault)."""
    cc = COMPILERS[0]
    r = _probe(cc, "O3-fast-math", objects, probes_object, tmp_path, _mutant(tmp_path, old, new))
    assert r.returncode != 0 and needle in r.stdout, (name, r.stdout[-2000:])


def test_isfinite_holds_without_fast_math_only(objects, probes_object, tmp_path):
    """The isfinite() mutant passes at -O2: -ffast-math is what breaks it (so the O3-fast-math build
    of the probes is the test of the bit checks)."""
    cc = COMPILERS[0]
    name, old, new, _ = MUTANTS[0]
    r = _probe(cc, "O2", objects, probes_object, tmp_path, _mutant(tmp_path, old, new))
    assert r.returncode == 0, r.stdout[-2000:]


def _header_masks() -> dict[str, int]:
    text = (GEN / "nnstab.h").read_text()
    return {name: int(value, 16) for name, value in
            re.findall(r"#define (NNSTAB_PC?_(?:POSITIVE|NONNEG)) (0x[0-9a-f]+)ULL", text)}


def _parser_accepts(name: str, value: float) -> bool:
    """Whether a scenario's [params] table accepts `name` = `value` (the parser's own model of the
    table: parse() itself takes ~0.4 s to refuse a value, see test below)."""
    try:
        scenario.params_model().model_validate({name: value})
    except pydantic.ValidationError:
        return False
    return True


def test_header_ranges_are_the_scenario_parsers():
    """Bit i of NNSTAB_P[C]_POSITIVE / _NONNEG set exactly when the scenario parser refuses p[i] = 0
    (-0) or p[i] = -1: the C enforces the ranges `nnstab simulate` accepts, by name for the controller."""
    masks = _header_masks()
    assert set(masks) == {"NNSTAB_P_POSITIVE", "NNSTAB_P_NONNEG", "NNSTAB_PC_POSITIVE", "NNSTAB_PC_NONNEG"}
    text = (GEN / "nnstab.h").read_text()  # the names as the header lists them (fresh: test_artifacts)
    p_names, pc_names = (re.search(rf"#define {macro} \d+ +/\* [a-z -]+: (.*) \*/", text).group(1).split(", ")
                         for macro in ("NNSTAB_NP", "NNSTAB_NPC"))
    assert p_names == [p.name for p in params_spec()] and set(pc_names) < set(p_names)
    accepts = {name: [_parser_accepts(name, v) for v in (0.0, -1.0)] for name in p_names}
    for prefix, names in (("NNSTAB_P", p_names), ("NNSTAB_PC", pc_names)):
        for i, name in enumerate(names):
            pos, nonneg = (masks[f"{prefix}_POSITIVE"] >> i) & 1, (masks[f"{prefix}_NONNEG"] >> i) & 1
            assert not (pos and nonneg), name
            assert accepts[name] == [not pos, not pos and not nonneg], name
        assert masks[f"{prefix}_POSITIVE"] >> len(names) == 0 and masks[f"{prefix}_NONNEG"] >> len(names) == 0
    # -0.0 is not > 0 but is >= 0, the smallest denormal is > 0: in C (contracts.c) as in the parser
    assert [_parser_accepts(n, v) for n in ("m", "eps", "d") for v in (-0.0, 5e-324)] == [False, True] + [True] * 4
    with pytest.raises(UsageError, match="plant.m must be positive"):  # the model above is the one parse() applies
        Design("x", "", "smooth", ["nn"], (0, 1, 0), params={"m": 0.0})


def test_header_documents_every_code_and_parameter():
    text = (GEN / "nnstab.h").read_text()
    doc = text.split("*/", 1)[0]
    for code, name in enumerate(("NNSTAB_OK", "NNSTAB_NONFINITE", "NNSTAB_DIVERGED", "NNSTAB_RANGE", "NNSTAB_BAD_LAW")):
        assert re.search(rf"^ \*   {code}  {name} ", doc, re.M), name
        assert f"{name} = {code}" in text
    ranges = doc.split("Valid ranges", 1)[1]
    p_block = ranges.split("> 0:", 1)[1].split(" gains ", 1)[0]  # the lines > 0, >= 0, any finite value
    for p in params_spec():
        assert len(re.findall(rf"(?<=[\s,:]){re.escape(p.name)}(?=[,\n])", p_block)) == 1, p.name
    for arg in ("dt", "n_steps", "log_every", "gains", "x_r", "t0"):
        assert re.search(rf"\b{arg}\b", ranges), arg


@pytest.mark.slow
@pytest.mark.parametrize("cc", COMPILERS)
def test_probes_with_every_source_instrumented_under_fast_math(tmp_path, cc):
    """The configurations above instrument the wrapper and the probes; here the generated functions
    too, at -O3 -ffast-math (tests/codegen/test_codegen.py instruments them all without -ffast-math)."""
    if not _links_sanitizers(cc):
        pytest.skip(f"{cc} has no sanitizer runtime installed")
    flags = ["-O3", "-ffast-math", *SAN.split()]
    sources = [PROBES, GEN / "nnstab.c", *(GEN / f"{s.name}.c" for s in codegen.specs())]

    def compile_one(src):
        out = tmp_path / f"{src.stem}.o"
        p = _run([cc, *STRICT, *flags, "-I", str(GEN), "-c", str(src), "-o", str(out)])
        assert p.returncode == 0, p.stderr
        return str(out)

    with ThreadPoolExecutor(2) as pool:
        objs = list(pool.map(compile_one, sources))
    p = _run([cc, *flags, *objs, "-lm", "-o", str(tmp_path / "probes")])
    assert p.returncode == 0, p.stderr
    r = _run([str(tmp_path / "probes")], env=ENV)
    assert r.returncode == 0 and _summary(r)[1] == 0, (r.stdout[-3000:], r.stderr[-3000:])
