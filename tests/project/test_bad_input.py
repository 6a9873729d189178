"""Property-based bad input (Hypothesis): scenario and campaign files with random keys, types,
values, encodings and nesting end in success or in one line `nnstab: error: ...` with exit 2 —
never a traceback, never a hang (each example has a deadline). Seeded and bounded for CI."""

from __future__ import annotations

import datetime as dt
import io
import json
import math
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnstab_sym import cli
from nnstab_sym.errors import UsageError
from nnstab_sym.paths import verify_dir
from nnstab_sym.simulation import design, scenario
from nnstab_sym.verification import campaign

# a hang: an example over 10 s (a parse takes milliseconds; a first lazy import on a loaded machine, seconds)
SETTINGS = settings(max_examples=100, deadline=10_000, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

SCENARIO = {"name": "p", "controllers": ["nn"], "platform": {"name": "diffdrive"}, "task": {"kind": "point"},
            "law": {"kind": "smooth", "k1": 10.0, "eps": 0.05},
            "controller": {"n_hidden": 10, "weights_seed": 0, "V_scale": 0.1, "nominal": {"m": 10.0}},
            "plant": {"m": 12.0}, "initial": {"pose": [0.0, 1.0, 0.0], "velocity": [0.0, 0.0], "x_r": 0.0},
            "sim": {"horizon": 1.0, "dt": 0.001, "log_every": 10, "reference_check": True}, "chosen": {"notes": "n"}}
CAMPAIGN = {"name": "c", "seed": 0, "samples": 1000, "falsification_starts": 2, "certificate_max_boxes": 100,
            "gains": {"k1": 10.0, "k2": 5.0, "k3": 4.0}, "slack": 0.01, "claims": ["t1.54", "ly.67"],
            "mutants": False, "gain_map": {"k1": [0.1, 3.0], "k2": [0.1, 10.0], "n": 3, "samples": 10,
                                           "max_boxes": 10},
            "domains": {"ly.67": {"e1": [-1.0, 1.0]}}}

# what TOML can hold: booleans, 64-bit integers, floats (nan, inf), strings, dates, arrays, tables
scalars = st.one_of(
    st.booleans(), st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.sampled_from([0, 1, -1, 10, 10**4, 10**8, 10**12, 2**31, 2**32]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-12, 1e-9, 10.0, 1e9, 1e300]),
    st.text(max_size=12), st.sampled_from(["no", "yes", "true", "nn", "smooth", "", "traj.67", "two\nlines"]),
    st.dates(), st.times(), st.datetimes(min_value=dt.datetime(1, 1, 2)))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=12)
keys = st.one_of(st.text(max_size=10), st.sampled_from(sorted(design.TOP | design.TASK_KEYS | design.SIM_KEYS)
                                                      + sorted(campaign.KEYS)
                                                      + ["n", "k1", "notes", "pose", "dt", "traj.67", "e1"]
                                                      + ["two\nlines", "tab\t", "", " ", "é", "a.b", "[x]"]))


def _paths(d: dict, prefix=()) -> list[tuple]:
    out = [prefix] if prefix else []
    for k, v in d.items():
        out += _paths(v, (*prefix, k)) if isinstance(v, dict) else [(*prefix, k)]
    return out


@st.composite
def mutated(draw, base: dict) -> dict:
    """A valid file with a few random edits: a value replaced, a key removed, an unknown key added."""
    data = _copy(base)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(data)))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["set", "set", "delete", "add"]))
        if op == "set":
            parent[path[-1]] = draw(values)
        elif op == "delete":
            parent.pop(path[-1], None)
        else:
            parent[draw(keys)] = draw(values)
    return data


def _copy(d):
    return {k: _copy(v) for k, v in d.items()} if isinstance(d, dict) else (list(d) if isinstance(d, list) else d)


def _value(v) -> str:
    """A TOML value (tables inline), enough for the values drawn here."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, dt.date | dt.time):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k, ensure_ascii=False)} = {_value(x)}" for k, x in v.items()) + "}"


def _toml(d: dict) -> str:
    return "".join(f"{json.dumps(k, ensure_ascii=False)} = {_value(v)}\n" for k, v in d.items())


def _one_line_or_ok(fn, *args):
    try:
        return fn(*args)
    except UsageError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and "Traceback" not in msg, msg
        return None


@SETTINGS
@given(mutated(SCENARIO))
def test_scenario_dicts(data):
    sc = _one_line_or_ok(design.parse, data, "s.toml")
    if sc is not None:  # what was accepted is in range: finite, positive where it must be, sizes bounded
        assert all(math.isfinite(v) for v in (*sc.pose, *sc.velocity, sc.x_r, sc.V_scale, sc.horizon, sc.dt))
        assert sc.dt > 0 and sc.horizon >= sc.dt and sc.log_every >= 1 and isinstance(sc.reference_check, bool)
        assert sc.memory_bytes() <= 4 * 2**30 and sc.n_hidden <= 100
        assert sc.name.isprintable() or not any(ch in sc.name for ch in "\n\r\t")


@SETTINGS
@given(st.dictionaries(keys, values, max_size=6))
def test_scenario_random_tables(data):
    _one_line_or_ok(design.parse, data, "s.toml")


@SETTINGS
@given(mutated(CAMPAIGN))
def test_campaign_dicts(data):
    c = _one_line_or_ok(campaign.parse, data, "c.toml")
    if c is not None:
        assert isinstance(c.mutants, bool) and c.samples > 0 and 0 <= c.seed < 2**32
        assert all(isinstance(v, float) and v > 0 for v in c.gains.values())
        _one_line_or_ok(c.check_sizes)


@SETTINGS
@given(st.dictionaries(keys, values, max_size=6))
def test_campaign_random_tables(data):
    _one_line_or_ok(campaign.parse, data, "c.toml")


VALID_TOML = (Path(__file__).resolve().parents[2] / "verify" / "designs" / "paper-smooth.toml").read_bytes()


@SETTINGS
@given(st.one_of(st.binary(max_size=200),
                 st.tuples(st.integers(0, len(VALID_TOML) - 1), st.binary(min_size=1, max_size=4)).map(
                     lambda t: VALID_TOML[:t[0]] + t[1] + VALID_TOML[t[0] + len(t[1]):]),
                 st.sampled_from(["utf-16", "latin-1", "utf-8-sig"]).map(
                     lambda enc: VALID_TOML.decode().encode(enc, errors="replace")),
                 st.integers(1, 2000).map(lambda n: b"a = " + b"[" * n + b"]" * n)))
def test_file_bytes(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("b") / "f.toml"
    path.write_bytes(raw)
    _one_line_or_ok(design.load, path)
    _one_line_or_ok(campaign.load, path)


# ------------------------------------------------------------------------------ through the CLI
def _cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        rc = cli.main(argv)
    return rc, err.getvalue()


@pytest.fixture
def no_simulation(monkeypatch):
    """`nnstab simulate` with the integration stubbed: the property is about input, not the loop."""
    from nnstab_sym.simulation import integrate, report

    design.parse(SCENARIO).warnings()  # warm up: the first call derives the conditions of (54)
    monkeypatch.setattr(integrate, "check_step", lambda sc: 0.0)
    monkeypatch.setattr(report, "run", lambda sc, step=None: ({"metrics.json": "{}\n"},
                                                              {"controllers": {}, "integration": {}}))


@settings(max_examples=60, deadline=10_000, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutated(SCENARIO))
def test_cli_simulate_exit_0_or_one_line_exit_2(tmp_path_factory, no_simulation, data):
    d = tmp_path_factory.mktemp("s")
    (d / "s.toml").write_text(_toml(data))
    rc, err = _cli(["simulate", str(d / "s.toml"), "--out", str(d / "out")])
    assert rc in (0, 2), err
    if rc == 2:
        assert err.startswith("nnstab: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
        assert not (d / "out").exists()


def test_toml_writer_of_these_tests_round_trips():
    assert tomllib.loads(_toml(SCENARIO)) == SCENARIO and tomllib.loads(_toml(CAMPAIGN)) == CAMPAIGN


# ------------------------------------------------------------------------------ objects built in Python (#10)
def test_scenario_built_in_python_is_validated_like_a_file():
    import dataclasses

    sc = scenario.Design("p", "", "smooth", ["nn"], [0, 1, 0], params={"m": 12})
    assert sc.pose == (0.0, 1.0, 0.0) and sc.params == {"m": 12.0}
    for kwargs, needle in (({"params": {"m": -1.0}}, "plant.m must be positive"),
                           ({"params": {"mass": 1.0}}, "unknown field plant.mass for platform diffdrive"),
                           ({"params": {"k1_n": 1.0}}, "unknown field controller.nominal.k1 "),
                           ({"reference_check": "no"}, "sim.reference_check must be true or false"),
                           ({"horizon": 1e5}, "RK4 steps is over the limit")):
        with pytest.raises(UsageError, match=needle):
            scenario.Design("p", "", "smooth", ["nn"], (0, 1, 0), **kwargs)
    with pytest.raises(UsageError, match="sim.dt must be positive"):
        dataclasses.replace(sc, dt=-1.0)


def test_campaign_built_in_python_is_validated_like_a_file():
    assert campaign.Campaign("c", claims=["ly.67"]).gains == {"k1": 10.0, "k2": 5.0, "k3": 4.0}
    for kwargs, needle in (({"mutants": "no"}, "mutants must be true or false"),
                           ({"claims": ["ly.99"]}, "unknown claim id"),
                           ({"gain_map": {"n": 0}}, "gain_map.n must be at least 2"),
                           ({"gains": {"k1": -1.0, "k2": 5.0, "k3": 4.0}}, "gains.k1 must be positive")):
        with pytest.raises(UsageError, match=needle):
            campaign.Campaign("c", **kwargs)


def test_json_schemas_of_the_file_formats():
    s, c = design.json_schema(), campaign.json_schema()
    assert set(s["properties"]) == design.TOP and s.get("additionalProperties") is False
    assert {"name", "task", "initial"} <= set(s["required"])
    for p in sorted((verify_dir() / "designs").glob("*.toml")):  # the schema admits every committed design
        design.file_model().model_validate(tomllib.loads(p.read_text()))
    assert {"samples", "gain_map", "domains", "claims"} <= set(c["properties"]) and c["additionalProperties"] is False


class _Reached(Exception):
    """Raised by the stubbed campaign run: every check before the run passed."""


@settings(max_examples=60, deadline=10_000, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutated(CAMPAIGN))
def test_cli_verify_reaches_the_run_or_one_line_exit_2(tmp_path_factory, monkeypatch, data):
    monkeypatch.setattr(campaign, "run", lambda c: (_ for _ in ()).throw(_Reached()))
    d = tmp_path_factory.mktemp("c")
    (d / "c.toml").write_text(_toml(data))
    try:
        rc, err = _cli(["verify", str(d / "c.toml"), "--out", str(d / "out")])
    except _Reached:
        return
    assert rc == 2 and err.startswith("nnstab: error: ") and err.count("\n") == 1, (rc, err)
    assert not (d / "out").exists()


def test_limits_are_overridden_only_explicitly():
    from nnstab_sym import limits

    big = {**SCENARIO, "sim": {"horizon": 5000.0, "dt": 0.001, "log_every": 1}}  # 5e6 rows: about 107 GiB estimated
    with pytest.raises(UsageError, match="over the limit of 4 GiB"):
        design.parse(big)
    with limits.override(max_memory_gib=1000):
        assert design.parse(big).memory_bytes() > 4 * 2**30
    long = {**SCENARIO, "sim": {"horizon": 20000.0, "dt": 0.001, "log_every": 100000}}  # 2e7 steps, little memory
    with pytest.raises(UsageError, match="RK4 steps is over the limit"):
        design.parse(long)
    with limits.override(allow_long=True):
        assert design.parse(long).n_steps == 20_000_000
    assert limits.current() == limits.Limits()  # restored
