"""The probe suite of issue 25 (item 6): each class of bad input and fault the issue lists, probed through the
command line in-process (``cli.main``) where it can be: one line ``nnstab: error: ...`` naming the file and the key,
exit 2, never a traceback, in seconds. Hypothesis draws random expressions, random tables and random bytes into each
file format (design, reference, campaign, claim, study, platform). Items 1, 2 and 4 have their own tests
(tests/test_output_sets.py, test_bounded_inputs.py, test_signals.py); this suite covers items 3 and 5."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnstab_sym import cli
from nnstab_sym.errors import PlatformError, UsageError
from nnstab_sym.model import expressions
from nnstab_sym.model.platform_file import parse_platform
from nnstab_sym.simulation import design, study
from nnstab_sym.verification import campaign
from tests.project.test_bad_input import _toml, _value, values

ROOT = Path(__file__).resolve().parents[2]
PROBE = settings(max_examples=30, deadline=5_000, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
SCHEMA_WORDS = ("constrained-", "union[", "tuple[", "function-", "literal[", "after validation", "MatrixVariable",
                "model_type", "Input should")


def _main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            code = cli.main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, err.getvalue(), out.getvalue()


def _refused(argv: list[str], *needles: str, seconds: float = 10.0) -> str:
    """Run the CLI in-process: exit 2 with one line naming what `needles` say, in under `seconds`."""
    t0 = time.perf_counter()
    code, err, _ = _main(argv)
    took = time.perf_counter() - t0
    assert code == 2 and err.startswith("nnstab: error: ") and err.count("\n") == 1, (code, err)
    assert "Traceback" not in err and not any(w in err for w in SCHEMA_WORDS), err
    for n in needles:
        assert n in err, (n, err)
    assert took < seconds, f"{took:.1f} s: {err}"
    return err


def _design(tmp_path: Path, reference: dict, name: str = "probe") -> Path:
    """A tracking design (the PD baseline, 11 s) whose [task.reference] is `reference`."""
    text = (f'name = {json.dumps(name)}\ncontrollers = ["pd"]\n[task]\nkind = "tracking"\n[task.reference]\n'
            + "".join(f"{k} = {_value(v)}\n" for k, v in reference.items())
            + '[law]\nkind = "tracking"\n[initial]\npose = [0.0, -0.3, 0.3]\n[sim]\nhorizon = 11.0\n')
    path = tmp_path / "d.toml"
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------ item 3: expressions
TOWER = "(((9**64)**64)**64)**64"
BAD_EXPRESSIONS = {  # expression -> what the message says (every one crashed later, burned minutes, or passed)
    TOWER: "digits",  # 67-111 s, then a ValueError traceback
    "((t**64)**64)**64": "exponent tower",  # an OverflowError traceback (design); > 150 s (claim)
    "1/(t-t)": "undefined for every value",  # KeyError: 'ComplexInfinity'
    "log(t-t)": "undefined for every value",
    "sqrt(-1)": "undefined for every value",  # TypeError: complex
    "atan2(0,0)": "undefined for every value",  # refused only after sampling the curve
    "sin(t)/0": "undefined for every value",
    "1e999": "too large to be finite",
    "exp(1000)": "beyond the range of a double",  # an infinite constant in the lowered loop
}


@pytest.mark.parametrize("text", sorted(BAD_EXPRESSIONS))
def test_a_bad_reference_expression_is_refused_at_parse_time_naming_file_and_key(tmp_path, text):
    path = _design(tmp_path, {"kind": "expression", "x": f"t + {text}", "y": "0.5*t"})
    _refused(["-q", "simulate", str(path), "--out", str(tmp_path / "o")], f"{path}: task.reference.x: ",
             BAD_EXPRESSIONS[text], seconds=5.0)
    assert not (tmp_path / "o").exists()


CLAIM = 'name = "c"\nsamples = 100\nmutants = false\n[[claim]]\nid = "m.a"\nvariables = {{ x = [-1, 1] }}\n{rest}\n'


@pytest.mark.parametrize("rest, needle", [
    (f'margin = "x**2 + 1 + {TOWER}"', "claim m.a, margin: a number of about"),
    ('margin = "x**2 + 1 + ((x**64)**64)**64"', "claim m.a, margin: an exponent tower"),
    ('margin = "x**2 + 1 + d"\ndefine = { a = "9**64", b = "a**64", c = "b**64", d = "c**64" }',
     "define.b: a number of about"),
    ('margin = "x**2 + 1 + d"\ndefine = { a = "x**8", b = "a**8", d = "b*b" }', "define.d: a power 128"),
    ('margin = "x**2 + exp(1000)"', "beyond the range of a double"),
])
def test_a_tower_in_a_claim_or_a_chain_of_defines_is_refused_as_a_whole(tmp_path, rest, needle):
    """The old code took 36 s to a ValueError traceback for the first three, and more than 150 s for the second."""
    path = tmp_path / "c.toml"
    path.write_text(CLAIM.format(rest=rest))
    _refused(["-q", "verify", str(path), "--out", str(tmp_path / "o")], str(path), needle, seconds=5.0)


PLATFORM = {"name": "uni", "coordinates": ["x", "y", "theta"], "velocities": ["xd", "yd", "thd"],
            "reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)", "w": "thd"}, "inputs": ["F", "N"],
            "angles": ["theta"], "positive": ["m"],
            "parameters": {"m": 1.0}, "kinetic_energy": "m*(xd**2 + yd**2)/2 + thd**2/2",
            "A": [["-sin(theta)", "cos(theta)", "0"]], "B": [["cos(theta)", "0"], ["sin(theta)", "0"], ["0", "1"]]}


def test_a_tower_in_a_platform_file_is_refused_in_a_second():
    t0 = time.perf_counter()
    with pytest.raises(UsageError, match=r"robot.toml: kinetic_energy: a number of about \d+ digits"):
        parse_platform(PLATFORM | {"kinetic_energy": f"m*(xd**2 + yd**2)/2 + thd**2/2 + {TOWER}*xd**2"}, "robot.toml")
    assert time.perf_counter() - t0 < 1.0


def test_the_claim_language_and_the_models_share_one_checker():
    from nnstab_sym.verification import claim_language, methods

    assert methods.undefined_constant is expressions.undefined_constant
    assert claim_language.undefined_constant is expressions.undefined_constant


def test_good_expressions_still_parse():
    t = sp.Symbol("t", real=True)
    for text, want in (("(t**8)**8", t**64), ("2**64*t", 2**64 * t), ("sqrt(2)*t + exp(-1000)", sp.sqrt(2) * t
                                                                       + sp.exp(-1000)),
                       ("atan2(t, 1)", sp.atan(t)), ("t**(1/3)", t ** sp.Rational(1, 3)), ("1e300*t", 10**300 * t)):
        assert expressions.parse(text, {"t": t}) == want


_ATOMS = st.sampled_from(["t", "0", "1", "2", "9", "64", "0.5", "1e300", "1e999", "pi", "(t-t)", "-1"])


def _expr(inner):
    return st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**"]), inner).map(lambda p: f"({p[0]}{p[1]}{p[2]})"),
        st.tuples(st.sampled_from(["sin", "log", "sqrt", "exp", "atan", "abs", "cosh", "sinc"]), inner).map(
            lambda p: f"{p[0]}({p[1]})"),
        st.tuples(inner, inner).map(lambda p: f"atan2({p[0]}, {p[1]})"))


EXPRESSIONS = st.recursive(_ATOMS, _expr, max_leaves=12)


@PROBE
@given(EXPRESSIONS)
def test_random_expressions_parse_fast_to_a_defined_expression_or_one_line(text):
    """Whatever is accepted holds no constant the lowered loop could not compute (zoo, nan, I, inf) and no power
    beyond the bound as a whole; whatever is refused is one line naming the key."""
    t = sp.Symbol("t", real=True)
    t0 = time.perf_counter()
    try:
        e = expressions.parse(text, {"t": t}, "task.reference.x")
    except UsageError as exc:
        assert str(exc).startswith("task.reference.x: ") and "\n" not in str(exc), exc
        return
    finally:
        assert time.perf_counter() - t0 < 2.0, text
    assert expressions.undefined_constant(e) is None, (text, e)
    for p in sp.preorder_traversal(e):
        if p.is_number:
            assert expressions.constant_problem(p) is None, (text, p)
        if p.is_Pow and p.exp.is_Number:
            assert abs(p.exp) <= expressions.MAX_POWER, (text, e)


# ------------------------------------------------------------------------------ item 5: messages
def _study(tmp_path: Path, sim: str = "", name: str = "s", seed: int = 0) -> Path:
    base = (ROOT / "verify" / "designs" / "paper-smooth.toml").read_text()
    (tmp_path / "base.toml").write_text(base)
    path = tmp_path / "s.toml"
    path.write_text(f'name = {json.dumps(name)}\ndesign = "base.toml"\ncontrollers = ["nn"]\nseed = {seed}\n'
                    f'[sim]\n{sim}\n[vary]\nx = {{ values = [0.0, 1.0] }}\n')
    return path


@pytest.mark.parametrize("sim, needle", [("horizon = -5.0", "sim.horizon must be positive"),
                                         ("horizon = 1e9", "sim.horizon must be at most"),
                                         ('dt = "a"', "sim.dt must be a number")])
def test_a_studys_own_sim_is_reported_against_the_study_file(tmp_path, sim, needle):
    """The old code said `base.toml: sim.horizon ...` for the study's own [sim]."""
    path = _study(tmp_path, sim)
    err = _refused(["-q", "study", str(path), "--out", str(tmp_path / "o")], f"{path}: {needle}")
    assert "base.toml" not in err


@pytest.mark.parametrize("where", ["design", "study", "claim"])
@pytest.mark.parametrize("char", ["\u202e", "\u2066", "\u200f", "\x85"])
def test_names_with_bidirectional_overrides_are_refused(tmp_path, where, char):
    """The old code accepted U+202E (and the other bidirectional controls, and C1 controls) in names."""
    name = f"ab{char}cd"
    if where == "design":
        path = tmp_path / "d.toml"
        path.write_text((ROOT / "verify/designs/paper-smooth.toml").read_text().replace(
            'name = "paper-smooth"', f"name = {json.dumps(name)}", 1))
        argv = ["-q", "simulate", str(path), "--out", str(tmp_path / "o")]
    elif where == "study":
        path = _study(tmp_path, "horizon = 1.0", name=name)
        argv = ["-q", "study", str(path), "--out", str(tmp_path / "o")]
    else:
        path = tmp_path / "c.toml"
        path.write_text(CLAIM.format(rest='margin = "x**2 + 1"').replace('id = "m.a"', f"id = {json.dumps(name)}"))
        argv = ["-q", "verify", str(path), "--out", str(tmp_path / "o")]
    err = _refused(argv, str(path), "bidirectional-override")
    assert char not in err  # escaped, so that the message itself reads as it is


@pytest.mark.parametrize("margin", ["5", "true", "1.5", "[1]"])
def test_a_margin_that_is_not_a_string_is_refused(tmp_path, margin):
    """The old code accepted `margin = 5` (and 1.5) where `true` was refused."""
    path = tmp_path / "c.toml"
    path.write_text(CLAIM.format(rest=f"margin = {margin}"))
    _refused(["-q", "verify", str(path), "--out", str(tmp_path / "o")], f"{path}: claim[0].margin must be a string")


@pytest.mark.parametrize("variables, needle", [
    ('{ x = { shape = [1, "a"] } }', "claim[0].variables.x.shape[1] must be an integer"),
    ("{ x = [1, 2, 3] }", "claim[0].variables.x must hold at most 2 entries, got 3"),
    ("{ x = [0, inf] }", "claim[0].variables.x[1] must be finite"),
])
def test_claim_keys_are_plain_key_paths(tmp_path, variables, needle):
    """The old code said `x must be a list` of a matrix table, and `tuple should have at most 2 items after
    validation`."""
    path = tmp_path / "c.toml"
    path.write_text(CLAIM.format(rest='margin = "x**2 + 1"').replace("{ x = [-1, 1] }", variables))
    _refused(["-q", "verify", str(path), "--out", str(tmp_path / "o")], needle)


@pytest.mark.parametrize("change, needle", [
    ({"velocities": ["xd", "yd"], "kinetic_energy": "m*(xd**2 + yd**2)/2",
      "reduced_velocities": {"v": "xd", "w": "yd"}}, "2 velocities for 3 coordinates"),
    ({"A": [["-sin(theta)", "cos(theta)"]]}, "constraint matrix A has shape"),
    ({"A": [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]]}, "constraints leave no motion"),
    ({"B": [["cos(theta)"], ["sin(theta)"], ["0"]]}, "input map B has shape"),
    ({"reduced_velocities": {"v": "xd*cos(theta) + yd*sin(theta)"}}, "1 reduced velocities"),
    ({"parameters": {"m": -1.0}}, "parameter m must be positive"),
    ({"kinetic_energy": "m*(xd**2 + yd**2)/2"}, "velocity thd does not appear in the kinetic energy"),
    ({"S": [["1"], ["0"], ["0"]]}, "S has shape"),
])
def test_platform_errors_name_the_file(tmp_path, change, needle):
    """The old code named the platform (`platform uni: ...`), not its file."""
    path = tmp_path / "robot.toml"
    path.write_text(_toml(PLATFORM | change))
    _refused(["-q", "derive", "--platform", str(path), "--out", str(tmp_path / "o")], f"{path}: ", needle)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    """The old code said `Invalid statement (at line 1, column 1)`."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (ROOT / "verify/designs/paper-smooth.toml").read_bytes())
    assert design.load(path).name == "paper-smooth"
    path.write_bytes(b"\xef\xbb\xbf" + _toml(PLATFORM).encode())
    from nnstab_sym.model.platform_file import load_platform

    assert load_platform(path).name == "uni"


def test_a_path_with_control_characters_is_one_line(tmp_path):
    """The old code printed the newline of the path: two lines."""
    path = tmp_path / "a\nb\u202e.toml"
    err = _refused(["simulate", str(path)], "design file not found", "a\\nb\\u202e.toml")
    assert "\u202e" not in err


def _glyph_warning(args) -> int:
    """A command that draws a non-Latin name into a PNG (matplotlib warns of the missing glyphs) and returns 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.set_title("\u30ed\u30dc\u30c3\u30c8\u8a66\u9a13")
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)
    return 0


def test_library_warnings_are_silenced_under_q_and_one_line_each_otherwise(monkeypatch):
    """The old code printed eight matplotlib warnings (two lines each) under -q for a non-Latin name."""
    monkeypatch.setattr(cli, "cmd_cache", _glyph_warning)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        code, err, _ = _main(["-q", "cache"])
        assert code == 0 and err == "", err
        code, err, _ = _main(["cache"])
    lines = err.splitlines()
    assert code == 0 and lines and all(x.startswith("nnstab: warning: Glyph") for x in lines), err


def test_an_ascii_terminal_gets_escapes_not_a_traceback(tmp_path):
    """The old code ended in a UnicodeEncodeError traceback (after the output set was written)."""
    where = tmp_path / "\u30ad\u30e3\u30c3\u30b7\u30e5"
    env = dict(os.environ, PYTHONIOENCODING="ascii", NNSTAB_CACHE_DIR=str(where), PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "nnstab_sym", "cache"], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert "\\u30ad\\u30e3" in p.stdout, p.stdout


@pytest.mark.parametrize("name, value, needle", [
    ("NNSTAB_NO_CACHE", "maybe", "NNSTAB_NO_CACHE must be"),
    ("NNSTAB_PERTURB_STARTS", "abc", "NNSTAB_PERTURB_STARTS must be a number"),
    ("NNSTAB_PERTURB_STARTS", "0.5", "NNSTAB_PERTURB_STARTS must be a number"),
    ("NNSTAB_CACHE_DIR", "a\nb", "NNSTAB_CACHE_DIR must be a path on one line"),
    ("NNSTAB_WORKERS", "0", "NNSTAB_WORKERS must be a positive integer"),
])
def test_environment_variables_are_checked_in_one_line(monkeypatch, name, value, needle):
    """The old code ignored a bad NNSTAB_NO_CACHE, NNSTAB_PERTURB_STARTS or NNSTAB_CACHE_DIR silently."""
    monkeypatch.setenv(name, value)
    _refused(["cache"], needle)


def test_a_cache_dir_that_is_a_file_is_refused(monkeypatch, tmp_path):
    (tmp_path / "f").write_text("")
    monkeypatch.setenv("NNSTAB_CACHE_DIR", str(tmp_path / "f"))
    _refused(["cache"], "NNSTAB_CACHE_DIR names", "which is not a folder")


def test_an_unknown_nnstab_variable_is_one_warning(monkeypatch):
    monkeypatch.setenv("NNSTAB_WORKER", "2")
    code, err, _ = _main(["cache"])
    assert code == 0 and err.count("\n") == 1 and "NNSTAB_WORKER is not read" in err, err


# ------------------------------------------------------------------------------ random tables and bytes, every format
def _one_line(fn, *args) -> None:
    try:
        fn(*args)
    except (UsageError, PlatformError) as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and not any(w in msg for w in SCHEMA_WORDS), msg


CLAIM_TABLE = {"id": "m.a", "margin": "x**2 + 1 > 0", "variables": {"x": [-1, 1], "A": {"shape": [2, 2]}},
               "parameters": {"k1": [0.1, 2.0]}, "define": {"d": "x + k1"}, "premise": "x > -2"}


@st.composite
def _mutated(draw, base: dict) -> dict:
    from tests.project.test_bad_input import _copy, _paths

    data = _copy(base)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(data)))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        parent[path[-1]] = draw(st.one_of(values, EXPRESSIONS))
    return data


@PROBE
@given(_mutated(CLAIM_TABLE))
def test_random_claim_tables_give_one_line(data):
    _one_line(campaign.parse, {"name": "c", "mutants": False, "samples": 10, "claim": [data]}, "c.toml")


REFERENCE = {"kind": "expression", "x": "t", "y": "0.5*t"}
WAYPOINTS = {"kind": "waypoints", "points": [[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]], "duration": 20.0}


@PROBE
@given(st.one_of(_mutated(REFERENCE), _mutated(WAYPOINTS)))
def test_random_reference_tables_give_one_line(data):
    from nnstab_sym.model import references

    _one_line(references.from_spec, data, "task.reference")


@PROBE
@given(_mutated(PLATFORM))
def test_random_platform_files_give_one_line(data):
    _one_line(parse_platform, data, "robot.toml")


STUDY = {"name": "s", "design": "base.toml", "controllers": ["nn"], "seed": 0, "samples": 2,
         "sim": {"horizon": 1.0}, "vary": {"x": {"values": [0.0, 1.0]}, "m": {"uniform": [5.0, 15.0]}}}


@settings(PROBE, max_examples=15)
@given(_mutated(STUDY))
def test_random_study_files_give_one_line(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("st")
    (d / "base.toml").write_text((ROOT / "verify/designs/paper-smooth.toml").read_text())
    _one_line(study.parse, data, str(d / "s.toml"), d)


VALID = {"design": (ROOT / "verify/designs/paper-smooth.toml").read_bytes(),
         "campaign": (ROOT / "examples/own_claims.toml").read_bytes(),
         "platform": (ROOT / "examples/wheeled.toml").read_bytes()}


@PROBE
@given(st.sampled_from(sorted(VALID)), st.integers(0, 10_000), st.binary(min_size=1, max_size=6))
def test_random_bad_bytes_into_each_format_give_one_line(tmp_path_factory, kind, at, junk):
    from nnstab_sym.model.platform_file import load_platform

    raw = VALID[kind]
    at %= len(raw)
    path = tmp_path_factory.mktemp("b") / "f.toml"
    path.write_bytes(raw[:at] + junk + raw[at + len(junk):])
    load = {"design": design.load, "campaign": campaign.load, "platform": load_platform}[kind]
    _one_line(load, path)
