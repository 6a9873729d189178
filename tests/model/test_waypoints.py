"""The ``waypoints`` reference: a quintic spline through the points (C⁴ across interior knots, periodic across
a closed curve's seam), written as a Piecewise of polynomials in t; its one-line input errors, the span of an open
curve, and a tracking run through the lowered loop (ν̇_c against finite differences of ν_c)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from nnstab_sym.errors import UsageError
from nnstab_sym.model.references import from_spec
from nnstab_sym.model.symbols import t

PTS = [[0.0, 0.0], [1.0, 0.3], [2.0, 1.0], [2.4, 2.0], [2.0, 3.0], [1.0, 3.3], [0.0, 2.6], [-0.5, 1.5]]


def _ref(**kw):
    return from_spec({"kind": "waypoints", "points": PTS, "duration": 20.0} | kw)


def _closed(**kw):
    return from_spec({"kind": "waypoints", "points": PTS + [PTS[0]], "duration": 24.0, "closed": True} | kw)


def _knots(ref):
    return [float(c.rhs) for _e, c in ref.x.args if c is not sp.true]


def _piece_at(expr, var, value):
    """A piece (a polynomial in var) at var = value; a closed curve's var is c0 + c1·atan2(...) (its phase)."""
    if var == t:
        return float(expr.subs(t, value))
    a = next(iter(var.atoms(sp.atan2)))
    c1 = var.coeff(a)
    return float(expr.subs(a, (value - (var - c1 * a)) / c1))


def _derivs(ref):
    return [(ref.x, ref.y)] + list(ref.derivatives[:3])  # orders 0..3


def test_the_spline_passes_through_the_points_at_their_times():
    times = [0.0, 1.5, 3.0, 4.0, 6.0, 7.0, 9.0, 10.0]
    r = from_spec({"kind": "waypoints", "points": PTS, "times": times})
    f = r.numeric()
    assert np.allclose(np.c_[f["x"](np.array(times)), f["y"](np.array(times))], PTS, atol=1e-12)
    # chord-length times: the same through the points, the last at the duration
    r = _ref()
    chord = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(np.array(PTS), axis=0).T))])
    ts = 20.0 * chord / chord[-1]
    f = r.numeric()
    assert np.allclose(np.c_[f["x"](ts), f["y"](ts)], PTS, atol=1e-12)
    assert r.span == (0.0, 20.0)


@pytest.mark.parametrize("make", [_ref, _closed])
def test_derivatives_up_to_the_third_are_continuous_at_interior_knots(make):
    r = make()
    knots = _knots(r)
    assert len(knots) >= len(PTS) - 2
    for kt in knots:
        for k, (dx, dy) in enumerate(_derivs(r)):
            for e in (dx, dy):
                # the pieces either side of the knot, each evaluated at the knot
                pieces = [p.expr for p in e.args]
                i = knots.index(kt)
                var = e.args[0].cond.lhs
                left, right = (_piece_at(pieces[j], var, kt) for j in (i, i + 1))
                scale = max(1.0, abs(left), abs(right))
                assert abs(left - right) <= 1e-9 * scale, (k, kt, left, right)
    # and the written-out derivatives are the derivatives of x, y (a piece, symbolically)
    if r.span is not None:  # (open: the pieces are polynomials in t)
        e = r.x.args[2].expr
        for k in (1, 2, 3):
            want, got = sp.diff(e, t, k), r.derivatives[k - 1][0].args[2].expr
            tv = knots[1] + 0.1
            assert abs(float((want - got).subs(t, tv))) < 1e-9 * max(1.0, abs(float(want.subs(t, tv))))


def test_a_closed_curve_is_periodic_with_every_derivative_continuous_across_the_seam():
    r = _closed()
    f = r.numeric()
    T = 24.0
    ts = np.array([0.0, 0.3, 5.0, 11.0])
    for k in ("x", "y", "theta", "v", "omega", "v_dot", "omega_dot"):
        a, b, c = f[k](ts), f[k](ts + T), f[k](ts - 3 * T)
        assert np.allclose(a, b, atol=1e-9) and np.allclose(a, c, atol=1e-9), k
    assert np.allclose([f["x"](np.array([0.0]))[0], f["y"](np.array([0.0]))[0]], PTS[0], atol=1e-12)
    # the seam: the first piece at its start and the last at its end agree to the 4th derivative
    for dx, dy in [(r.x, r.y)] + list(r.derivatives):
        for e in (dx, dy):
            var = e.args[0].cond.lhs
            a, b = _piece_at(e.args[0].expr, var, 0.0), _piece_at(e.args[-1].expr, var, T)
            assert abs(a - b) <= 1e-9 * max(1.0, abs(a)), (a, b)
    assert r.span is None and r.check(200.0, start=-100.0) == []


def test_points_on_a_straight_line_give_a_zero_turn_rate():
    r = from_spec({"kind": "waypoints", "points": [[0, 0], [1, 0.5], [2.5, 1.25], [3, 1.5], [5, 2.5]],
                   "duration": 10.0})
    f = r.numeric()
    ts = np.linspace(0, 10, 201)
    assert np.abs(f["omega"](ts)).max() < 1e-9 and np.abs(f["omega_dot"](ts)).max() < 1e-9
    assert np.allclose(f["theta"](ts), np.arctan2(0.5, 1.0))
    assert r.check(10.0) == []


def test_an_open_curve_refuses_a_horizon_past_its_last_time_in_one_line():
    r = _ref()
    assert r.check(20.0) == []
    (msg,) = r.check(20.5)
    assert msg == "reference waypoints: defined on [0, 20] s (the waypoints' times), the horizon is 20.5 s"
    (msg,) = r.check(40.0, start=-20.0)  # the path's check, λ on both sides of lambda0
    assert "defined on t in [0, 20] only" in msg and "\n" not in msg


@pytest.mark.parametrize("spec, needle", [
    ({"points": "abc"}, r"reference.points must be a list of \[x, y\] pairs"),
    ({"points": [[0, 0], [1, 2, 3], [2, 2]]}, r"reference.points must be a list of \[x, y\] pairs"),
    ({"points": [[0, 0], [1, float("nan")], [2, 2]]}, "reference.points must hold finite numbers, point 1"),
    ({"points": [[0, 0], [1, True], [2, 2]]}, "reference.points must hold finite numbers, point 1"),
    ({"points": [[0, 0], [1, 1]]}, "reference.points must hold 3 to 200 points, got 2"),
    ({"points": [[i, i % 2] for i in range(201)]}, "reference.points must hold 3 to 200 points, got 201"),
    ({"points": [[0, 0], [1, 1], [1, 1], [2, 0]]}, r"zero chord\), points 1 and 2"),
    ({"closed": "yes"}, "reference.closed must be a boolean"),
    ({"closed": True}, "reference.points of a closed curve must end at its first point"),
    ({"duration": None, "times": [0, 1, 2, 2, 3, 4, 5, 6]}, r"reference.times must be strictly increasing, times\[2\]"),
    ({"duration": None, "times": [0, 1, 2]}, "reference.times must be a list of 8 finite numbers"),
    ({"times": [0, 1, 2, 3, 4, 5, 6, 7]}, "exactly one of times"),
    ({"duration": -1.0}, "reference.duration must be positive"),
])
def test_bad_waypoints_are_one_line_naming_the_key(spec, needle):
    base = {"kind": "waypoints", "points": PTS, "duration": 20.0}
    spec = {k: v for k, v in (base | spec).items() if v is not None}
    with pytest.raises(UsageError, match=needle) as e:
        from_spec(spec)
    assert "\n" not in str(e.value)


SCENARIO = """name = "w"
controllers = ["nn"]
[task]
kind = "tracking"
transient = 1.0
band = 0.05
[task.reference]
kind = "waypoints"
points = {points}
duration = {duration}
{extra}
[initial]
pose = [0.0, -0.1, 0.3]
velocity = [0.0, 0.0]
[sim]
horizon = {horizon}
dt = 0.001
log_every = 10
reference_check = false
"""


def _scenario(tmp_path, horizon=3.0, extra="", points=PTS, duration=20.0):
    from nnstab_sym.simulation import design

    f = tmp_path / "w.toml"
    f.write_text(SCENARIO.format(points=points, duration=duration, extra=extra, horizon=horizon))
    return design.load(f)


def test_a_scenario_refuses_a_horizon_past_the_last_waypoint(tmp_path):
    with pytest.raises(UsageError, match=r"defined on \[0, 20\] s \(the waypoints' times\), the horizon is 25 s"):
        _scenario(tmp_path, horizon=25.0)


def test_a_tracking_run_on_waypoints_stays_finite_and_nu_c_dot_is_the_rate_of_nu_c(tmp_path):
    from nnstab_sym.model import lowering
    from nnstab_sym.simulation import integrate as sim
    from nnstab_sym.simulation.closed_loop import build

    sc = _scenario(tmp_path)
    tr = sim.simulate(sc, "nn")
    assert np.isfinite(tr.X).all()
    f = sc.curve.numeric()
    err = np.hypot(f["x"](tr.t) - tr.X[:, 0], f["y"](tr.t) - tr.X[:, 1])
    assert err[-1] < 0.5 * err[0]  # converging toward the curve
    # ν̇_c of the loop against a central difference of ν_c along the closed loop's motion
    m = build("tracking", sc.n_hidden, sc.curve)
    stage = {str(s): s for s, _e in m.stages}
    names = sorted(n for n in stage if n.startswith("_nu_c_") and not n.startswith("_nu_c_dot"))
    nuc = [stage[n] for n in names]
    nucdot = [stage[n.replace("_nu_c_", "_nu_c_dot_")] for n in names]
    fn = lowering.function("nuc", [("x", m.state), ("t", [t]), ("p", m.params)],
                           [("nuc", sp.Matrix(nuc)), ("nucdot", sp.Matrix(nucdot))], m.stages)
    comp = sim.compiled_for(sc)
    p = sim.param_vector(sc, "nn")
    h = 1e-6
    for i in (0, len(tr.t) // 2, len(tr.t) - 1):
        x, tv = tr.X[i], float(tr.t[i])
        xd = np.array(comp.rhs(x, tv, p)).ravel()
        fd = (np.array(fn(x + h * xd, tv + h, p)[0]) - np.array(fn(x - h * xd, tv - h, p)[0])) / (2 * h)
        assert np.allclose(fd, np.array(fn(x, tv, p)[1]), atol=1e-5, rtol=1e-5), (i, fd, fn(x, tv, p)[1])


def test_path_following_puts_the_written_out_derivatives_in_as_sp_diff_would():
    """The path law on a curve with written-out derivatives (a spline's route) equals the law on the same curve
    differentiated by SymPy: the lemniscate given both ways, the loops' right-hand sides at random states."""
    import numpy as np
    import sympy as sp

    from nnstab_sym.model.references import Reference, from_spec
    from nnstab_sym.model.symbols import t
    from nnstab_sym.simulation.closed_loop import build
    from nnstab_sym.simulation.integrate import lower

    lem = from_spec({"kind": "lemniscate", "a": 1.5, "period": 40.0})
    given = Reference(lem.name, lem.x, lem.y, derivatives=tuple((sp.diff(lem.x, t, k), sp.diff(lem.y, t, k))
                                                                for k in range(1, 5)))
    a, b = lower(build.__wrapped__("path", 3, lem)), lower(build.__wrapped__("path", 3, given))  # not the cache:
    # a Reference compares by its curve only
    rng = np.random.default_rng(1)
    n_p = a.rhs.size1_in(2)
    for _ in range(5):
        x = rng.uniform(-0.5, 0.5, a.model.n_state)
        p = rng.uniform(0.5, 2.0, n_p)
        fa, fb = np.array(a.rhs(x, 1.0, p)).ravel(), np.array(b.rhs(x, 1.0, p)).ravel()
        assert np.allclose(fa, fb, rtol=1e-11, atol=1e-11)


def test_path_following_on_closed_waypoints_runs(tmp_path):
    """A closed waypoint curve as a path (closed = true through the design's schema): built in seconds, finite."""
    import numpy as np

    from nnstab_sym.simulation import design, integrate

    f = tmp_path / "p.toml"
    f.write_text('name = "p"\ncontrollers = ["nn"]\n[task]\nkind = "path"\nu_d = 0.3\ntransient = 0.5\n'
                 '[task.reference]\nkind = "waypoints"\nclosed = true\nduration = 40.0\n'
                 'points = [[0.0, 0.0], [1.0, 0.5], [2.0, 0.0], [1.0, -0.8], [0.0, 0.0]]\n'
                 '[initial]\npose = [0.0, -0.2, 0.5]\n[sim]\nhorizon = 1.0\nreference_check = false\n')
    sc = design.load(f)
    tr = integrate.simulate(sc, "nn")
    assert np.isfinite(tr.X).all()
    assert integrate.path_metrics(sc, tr)["reference_kind"] == "waypoints"


def test_the_waypoints_example_design_runs(tmp_path):
    """examples/waypoints-tracking.toml (a design of a user's own) loads and tracks its spline (a short run)."""
    from dataclasses import replace
    from pathlib import Path

    import numpy as np

    from nnstab_sym.simulation import design, integrate

    sc = design.load(Path(__file__).resolve().parents[2] / "examples" / "waypoints-tracking.toml")
    assert sc.curve.name == "waypoints" and sc.params["m"] == 13.0
    tr = integrate.simulate(replace(sc, horizon=3.0, reference=dict(sc.reference, transient=1.0)), "nn")
    assert np.isfinite(tr.X).all()


# ---------------------------------------------------------------- speed = …: re-timed by arc length
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "waypoints-tracking.toml"


def _example_spec(**kw) -> dict:
    import tomllib

    spec = tomllib.loads(EXAMPLE.read_text())["task"]["reference"]
    return {k: v for k, v in (spec | kw).items() if v is not None}


def test_speed_runs_an_open_curve_at_constant_speed_to_one_percent_in_sympy_and_casadi():
    """v_r of the re-timed spline, from its SymPy expressions (lambdified) and lowered to CasADi (the loop's route),
    on 4001 points of its whole span: within 1 % of speed, no start or stop ramp excluded."""
    from nnstab_sym.model import lowering

    r = from_spec({"kind": "waypoints", "points": PTS, "speed": 0.3})
    t0, t1 = r.span
    assert t0 == 0.0 and 25 < t1 < 28  # the arc length (8.04 m) / 0.3 m/s
    ts = np.linspace(t0, t1, 4001)
    v = r.numeric()["v"](ts)
    assert np.max(np.abs(v / 0.3 - 1)) <= 0.01
    f = lowering.function("v_r", [("t", [t])], [("v", sp.Matrix([r.v]))], [])
    vc = np.array([float(f(tv)) for tv in ts[::40]])
    assert np.allclose(vc, v[::40], rtol=1e-12, atol=1e-12)
    # it still passes through every waypoint
    fx = r.numeric()
    at = [np.hypot(fx["x"](ts) - px, fx["y"](ts) - py).min() for px, py in PTS]
    assert max(at) < 2e-3


def test_speed_runs_the_closed_example_at_constant_speed_to_one_percent():
    from nnstab_sym.model.references import _waypoint_data, speed_deviation

    P, ts, closed = _waypoint_data(_example_spec(duration=None, speed=0.3), "reference")
    assert closed and speed_deviation(P, ts, closed, 0.3) <= 0.01
    # with SPEED_TOLERANCE it is met everywhere, not only on average
    assert speed_deviation(P, ts, closed, 0.3, n=100_001) <= 0.01


def test_duration_spreads_times_by_chord_length_and_its_speed_varies_as_the_docs_say():
    """duration keeps its meaning (times ∝ chord length, the last at duration); its speed is not constant: the
    range measured here is the one docs/file-formats.md states for the example."""
    import re

    from nnstab_sym.model.references import _fit, _waypoint_data

    P, ts, closed = _waypoint_data(_example_spec(), "reference")
    assert ts[-1] == 40.0
    fx, fy = _fit(P, ts, closed)
    tt = np.linspace(0.0, 40.0, 20001)
    v = np.hypot(fx(tt, 1), fy(tt, 1))
    docs = (Path(__file__).resolve().parents[2] / "docs" / "file-formats.md").read_text()
    m = re.search(r"examples/waypoints-tracking\.toml.s 8 points at duration = 40 s run at ([0-9.]+)–([0-9.]+) m/s",
                  docs)
    assert m, "docs/file-formats.md: the measured speed range of duration"
    assert (float(m[1]), float(m[2])) == (round(v.min(), 2), round(v.max(), 2))
    assert v.max() / v.min() > 1.5  # far from constant: why speed exists


@pytest.mark.parametrize("spec, needle", [
    ({"speed": 0.3}, "waypoints need exactly one of times .*, duration .* or speed"),
    ({"duration": None, "speed": -0.3}, "reference.speed must be positive"),
    ({"duration": None, "speed": float("nan")}, "reference.speed must be a finite number"),
    ({"duration": None, "speed": "fast"}, "reference.speed must be a finite number"),
])
def test_bad_speeds_are_one_line(spec, needle):
    base = {"kind": "waypoints", "points": PTS, "duration": 20.0}
    with pytest.raises(UsageError, match=needle) as e:
        from_spec({k: v for k, v in (base | spec).items() if v is not None})
    assert "\n" not in str(e.value)
