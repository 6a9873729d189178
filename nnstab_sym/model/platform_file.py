"""Platforms declared in a TOML file: data, parsed with the expression whitelist, never executed.

A platform file names the coordinates, their velocities, the reduced velocities and the inputs
(all real symbols), the parameters with their defaults (``positive`` lists those that must be > 0),
the kinetic energy T(q, q̇) and the matrices A(q) (constraints, rows of A q̇ = 0) and B(q) (input map)
as expressions in those names; the reduced velocities as a table of definitions (name = an expression of q̇,
linear in it: S is derived in that basis) or a basis S(q) of null(A) (or both: S is checked against them);
and optionally a ``tracking_law`` ν_c for §5's tracking
(expressions in e1, e2, e3, v_r, omega_r, the gains k1, k2, k3, k_phi and the platform's own coordinates and
parameters; the coordinates then start with x, y, θ), which lets ``nnstab simulate`` run the NN loop on the platform
(a parameter named in the law is the controller's nominal copy ``<name>_n`` there). ``ranges = {phi = [lo, hi]}``
declares the range of some coordinates: the checks, the structural claims and the simulation's metrics then hold
for q in those ranges (``Platform.ranges``). Example: ``examples/wheeled.toml``.
``nnstab derive --platform FILE.toml`` derives and checks it like a built-in platform.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import sympy as sp

from ..errors import PlatformError, one_line
from ..inputs import read_toml
from .expressions import parse
from .platforms import Platform

KEYS = {"name", "title", "coordinates", "velocities", "reduced_velocities", "inputs", "angles", "parameters",
        "positive", "kinetic_energy", "A", "B", "S", "notes", "tracking_law", "ranges"}
REQUIRED = ("name", "coordinates", "velocities", "reduced_velocities", "inputs", "kinetic_energy", "A", "B")
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_N = 12  # coordinates: the derivation is symbolic, beyond this it would not finish in reasonable time
MAX_FILE_BYTES = 1 << 20


def _names(data: dict, key: str, src: str, max_len: int = MAX_N) -> list[str]:
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise PlatformError(f"{src}: {key} must be a list of names (strings)")
    if len(v) > max_len:
        raise PlatformError(f"{src}: {key} has {len(v)} names, more than {max_len}")
    for s in v:
        if not NAME.match(s):
            raise PlatformError(f"{src}: {key}: {s!r} is not a name (letters, digits, _; a letter first)")
    return v


def _matrix(data: Any, key: str, names: dict[str, sp.Expr], src: str) -> sp.Matrix:
    if not isinstance(data, list) or not all(isinstance(r, list) for r in data):
        raise PlatformError(f"{src}: {key} must be a list of rows (lists of expressions)")
    if len({len(r) for r in data}) > 1:
        raise PlatformError(f"{src}: {key}: rows of different lengths")
    if not data:
        return sp.zeros(0, 0)
    return sp.Matrix([[parse(e, names, f"{src}: {key}[{i}][{j}]") for j, e in enumerate(r)]
                      for i, r in enumerate(data)])


def parse_platform(data: dict, src: str = "<platform>") -> Platform:
    """A :class:`Platform` from the dict of a platform file (one-line :class:`PlatformError` or
    :class:`UsageError` on anything malformed)."""
    if not isinstance(data, dict):
        raise PlatformError(f"{src}: a platform file is a table")
    extra = sorted(set(data) - KEYS)
    if extra:
        raise PlatformError(f"{src}: unknown field {extra[0]}")
    for k in REQUIRED:
        if k not in data:
            raise PlatformError(f"{src}: missing field {k}")
    if not isinstance(data["name"], str) or not NAME.match(data["name"]):
        raise PlatformError(f"{src}: name must be a name (letters, digits, _), got {data['name']!r}")
    q, qd = _names(data, "coordinates", src), _names(data, "velocities", src)
    defs = data["reduced_velocities"] if isinstance(data["reduced_velocities"], dict) else None
    if defs is not None:  # a table: name = its definition in the velocities
        if not all(isinstance(v, str) for v in defs.values()):
            raise PlatformError(f"{src}: reduced_velocities: a table of name = \"expression of the velocities\"")
        data = data | {"reduced_velocities": list(defs)}
    nu, tau = _names(data, "reduced_velocities", src), _names(data, "inputs", src)
    angles, positive = _names(data, "angles", src), _names(data, "positive", src, 64)
    params = data.get("parameters", {})
    if not isinstance(params, dict) or len(params) > 64:
        raise PlatformError(f"{src}: parameters must be a table of at most 64 name = default value")
    for k, v in params.items():
        if isinstance(k, str) and k.endswith("_n"):
            raise PlatformError(f"{src}: parameters.{one_line(k)}: a name ending in _n is the controller's nominal "
                                "copy of a parameter (the NN loop adds one per parameter); rename it")
        if not NAME.match(k) or isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise PlatformError(f"{src}: parameters.{one_line(k)} must be a finite number, got {v!r}")
    all_names = q + qd + nu + tau + list(params)
    dup = sorted({n for n in all_names if all_names.count(n) > 1})
    if dup:
        raise PlatformError(f"{src}: the name {dup[0]} is used twice")
    for k, group in (("angles", angles), ("positive", positive)):
        unknown = [a for a in group if a not in (q if k == "angles" else params)]
        if unknown:
            raise PlatformError(f"{src}: {k}: {unknown[0]} is not a {'coordinate' if k == 'angles' else 'parameter'}")
    ranges = _ranges(data.get("ranges", {}), q, src)
    sym = {n: sp.Symbol(n, real=True) for n in q + qd + nu + tau}
    sym |= {n: sp.Symbol(n, positive=True) if n in positive else sp.Symbol(n, real=True) for n in params}
    allowed_T = {n: sym[n] for n in q + qd + list(params)}
    allowed_q = {n: sym[n] for n in q + list(params)}
    T = parse(data["kinetic_energy"], allowed_T, f"{src}: kinetic_energy")
    A = _matrix(data["A"], "A", allowed_q, src)
    if A.shape == (0, 0):
        A = sp.zeros(0, len(q))
    B = _matrix(data["B"], "B", allowed_q, src)
    S = _matrix(data["S"], "S", allowed_q, src) if "S" in data else None
    nu_def = None if defs is None else sp.Matrix(
        [parse(defs[n], allowed_T, f"{src}: reduced_velocities.{n}") for n in nu])
    law = _tracking_law(data["tracking_law"], len(nu), src, {n: sym[n] for n in q + list(params)},
                        qd + nu + tau) if "tracking_law" in data else None
    p = Platform(name=data["name"], title=str(data.get("title", data["name"])), q=tuple(sym[n] for n in q),
                 qd=tuple(sym[n] for n in qd), nu=tuple(sym[n] for n in nu), tau=tuple(sym[n] for n in tau),
                 kinetic_energy=T, A=A, B=B, S=S, positive=tuple(sym[n] for n in positive),
                 params={sym[k]: float(v) for k, v in params.items()}, angles=tuple(sym[n] for n in angles),
                 notes=str(data.get("notes", "")), tracking_law=law, nu_def=nu_def,
                 ranges={sym[k]: v for k, v in ranges.items()}, source=src)
    p.check(src)
    return p


def _ranges(value: Any, q: list[str], src: str) -> dict[str, tuple[float, float]]:
    """``ranges = {phi = [-1.2, 1.2]}``: coordinate name -> (lo, hi), two finite numbers with lo < hi."""
    if not isinstance(value, dict):
        raise PlatformError(f"{src}: ranges must be a table coordinate = [lo, hi], e.g. ranges = {{phi = [-1.2, 1.2]}}")
    out = {}
    for k, v in value.items():
        if k not in q:
            raise PlatformError(f"{src}: ranges.{k}: {k} is not a coordinate (a range is declared for a coordinate)")
        if not isinstance(v, list) or len(v) != 2 or not all(
                not isinstance(x, bool) and isinstance(x, int | float) for x in v):
            raise PlatformError(f"{src}: ranges.{k}: a range is [lo, hi], two numbers, got {v!r}")
        if not all(math.isfinite(x) for x in v):
            raise PlatformError(f"{src}: ranges.{k}: a range is [lo, hi], two finite numbers, got {v!r}")
        if not v[0] < v[1]:
            raise PlatformError(f"{src}: ranges.{k}: lo < hi is required, got [{v[0]:g}, {v[1]:g}]")
        out[k] = (float(v[0]), float(v[1]))
    return out


def _tracking_law(value: Any, n: int, src: str, platform_names: dict[str, sp.Symbol] | None = None,
                  unreadable: list[str] | tuple[str, ...] = ()) -> sp.Matrix:
    """``tracking_law = ["...", ...]``: ν_c of §5's tracking, one expression per reduced velocity in the errors
    e1, e2, e3 of (19) (body frame), the reference's v_r and omega_r, the gains k1, k2, k3, k_phi, and the
    platform's own coordinates and parameters (`platform_names`: name -> its symbol). The velocities and inputs
    (`unreadable`) are refused by name: ν_c may not read the measured velocities, whose rates ν̇_c would need."""
    from .symbols import e1, e2, e3, k1, k2, k3, v_r
    from .tracking import k_phi, w_r

    if not isinstance(value, list) or len(value) != n or not all(isinstance(v, str) for v in value):
        raise PlatformError(f"{src}: tracking_law must be a list of {n} expressions (one per reduced velocity)")
    names = {"e1": e1, "e2": e2, "e3": e3, "v_r": v_r, "omega_r": w_r, "k1": k1, "k2": k2, "k3": k3,
             "k_phi": k_phi}
    own = dict(platform_names or {})
    clash = sorted(set(own) & set(names))
    if clash:
        raise PlatformError(f"{src}: tracking_law: the platform's name {clash[0]} is also a name of the law "
                            f"language ({', '.join(names)}); rename it")
    names |= own
    markers = {name: sp.Dummy(name) for name in unreadable if name not in names}
    law = sp.Matrix([parse(v, names | markers, f"{src}: tracking_law[{i}]") for i, v in enumerate(value)])
    for i in range(n):
        read = sorted(m.name for m in law[i].free_symbols & set(markers.values()))
        if read:
            raise PlatformError(f"{src}: tracking_law[{i}]: {read[0]} is a velocity or an input; ν_c may read the "
                                "errors, the reference, the gains and the platform's coordinates and parameters")
    on_ref = {e1: 0, e2: 0, e3: 0}  # the robot on the reference: ν_c and its rate (∂ν_c/∂e) must be defined there
    bad = (sp.nan, sp.zoo, sp.oo, -sp.oo)
    for i in range(n):
        for what, e in (("ν_c", law[i]), *((f"∂ν_c/∂{x}", sp.diff(law[i], x)) for x in (e1, e2, e3))):
            if sp.sympify(e).xreplace(on_ref).has(*bad):
                raise PlatformError(f"{src}: tracking_law[{i}]: {what} divides by zero on the reference (e1 = e2 = "
                                    "e3 = 0); e.g. write sin(x)/x as sinc(x)")
    return law


def load_platform(path: str | Path) -> Platform:
    """A platform file (TOML), parsed as data and checked."""
    path = Path(path)
    if path.is_file() and path.stat().st_size > MAX_FILE_BYTES:
        raise PlatformError(f"{path}: larger than {MAX_FILE_BYTES} bytes")
    return parse_platform(read_toml(path, "platform"), str(path))


def _file_names(p: Platform) -> dict[sp.Symbol, sp.Symbol]:
    """Each symbol of a platform renamed to a file name where its own is not one (``\\dot{x}_c`` -> ``dotx_c``),
    distinct from every other name."""
    symbols = [*p.q, *p.qd, *p.nu, *p.tau, *p.params]
    taken = {str(s) for s in symbols if NAME.match(str(s))}
    out: dict[sp.Symbol, sp.Symbol] = {}
    for s in symbols:
        name = str(s)
        if not NAME.match(name):
            base = re.sub(r"[^A-Za-z0-9_]", "", name).lstrip("0123456789_") or "s"
            name, k = base, 1
            while name in taken:
                name, k = f"{base}_{k}", k + 1
            taken.add(name)
        if name != str(s):
            out[s] = sp.Symbol(name, **s.assumptions0)
    return out


def _expr_text(e: sp.Expr, rename: dict) -> str:
    from sympy.printing.str import StrPrinter

    from .function_table import BY_HEAD

    class _Printer(StrPrinter):
        """The expression language of platform files: each function by its record's name (sinc, abs, max, min, ...),
        exp(1) for E, floats to 17 digits."""

        def _print_Function(self, expr):  # noqa: N802  (SymPy's printer protocol)
            rec = BY_HEAD.get(expr.func)
            if rec is not None:
                return f"{rec.name}({', '.join(self._print(a) for a in expr.args)})"
            return super()._print_Function(expr)

        _print_Abs = _print_Max = _print_Min = _print_Function  # SymPy's printer would write Abs, Max, Min

        def _print_Exp1(self, expr):  # noqa: N802
            return "exp(1)"

        def _print_Float(self, expr):  # noqa: N802
            return repr(float(expr))

    return _Printer().doprint(sp.sympify(e).xreplace(rename))


def dumps(p: Platform) -> str:
    """A :class:`Platform` declared in Python as the text of a platform file (TOML), which
    :func:`parse_platform` reads back to the same declaration (symbols whose names are not file names, e.g.
    LaTeX ``\\dot{x}_c``, are renamed): so a platform built in a script can be simulated, verified and compiled
    from a design file with no code executed."""
    import json
    from functools import partial

    json_dumps = partial(json.dumps, ensure_ascii=False)
    p.check()
    rn = _file_names(p)

    def names(syms) -> str:
        return "[" + ", ".join(json_dumps(str(rn.get(s, s))) for s in syms) + "]"

    def matrix(M: sp.Matrix) -> str:
        rows = ["[" + ", ".join(json_dumps(_expr_text(M[i, j], rn)) for j in range(M.cols)) + "]"
                for i in range(M.rows)]
        return "[" + ",\n     ".join(rows) + "]"

    nu = names(p.nu) if p.nu_def is None else "{" + ", ".join(
        f"{rn.get(s, s)} = {json_dumps(_expr_text(e, rn))}" for s, e in zip(p.nu, p.nu_def, strict=True)) + "}"
    lines = [f"# The platform {p.name}, written by nnstab_sym (platform_file.dumps) from its Python declaration.",
             f"name = {json_dumps(p.name)}", f"title = {json_dumps(p.title)}",
             f"coordinates = {names(p.q)}", f"velocities = {names(p.qd)}", f"reduced_velocities = {nu}",
             f"inputs = {names(p.tau)}", f"angles = {names(p.angles)}", f"positive = {names(p.positive)}",
             f"kinetic_energy = {json_dumps(_expr_text(p.kinetic_energy, rn))}", f"A = {matrix(p.A)}",
             f"B = {matrix(p.B)}"]
    if p.S is not None:
        lines.append(f"S = {matrix(p.S)}")
    if p.notes:
        lines.append(f"notes = {json_dumps(p.notes)}")
    if p.ranges:
        lines.append("ranges = {" + ", ".join(f"{rn.get(s, s)} = [{float(p.ranges[s][0])!r}, "
                                              f"{float(p.ranges[s][1])!r}]" for s in p.q if s in p.ranges) + "}")
    if p.tracking_law is not None:
        # in a file a parameter p in the law is its nominal copy p_n in the loop: a law written with p_n (the
        # tricycle's L_n) is written with p
        nominal = {s: rn.get(q, q) for q in p.params for s in p.tracking_law.free_symbols if s.name == f"{q}_n"}
        law = p.tracking_law.xreplace(nominal)
        unnamed = sorted(str(s) for s in law.free_symbols if not str(rn.get(s, s)).isidentifier())
        if unnamed:  # a built-in law reading what a file cannot name (the tricycle's: the reference's v̇_r, ω̇_r)
            lines.append(f"# tracking_law: not written (it reads {', '.join(unnamed)}, which a platform file "
                         "cannot name)")
        else:
            lines.append("tracking_law = [" + ", ".join(json_dumps(_expr_text(e, rn)) for e in law) + "]")
    lines += ["", "[parameters]"] + [f"{rn.get(s, s)} = {float(v)!r}" for s, v in p.params.items()]
    text = "\n".join(lines) + "\n"
    import tomllib

    try:  # what the file language cannot say (Max, Piecewise, ...) is one line here, not a file that fails later
        parse_platform(tomllib.loads(text), f"platform {p.name} written as a file")
    except tomllib.TOMLDecodeError as exc:
        raise PlatformError(f"platform {p.name}: cannot be written as a platform file: {exc}") from None
    return text
