"""Scenario files (TOML): what to simulate, validated field by field with one-line errors."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from ..errors import UsageError
from .closed_loop import LAWS, MODES, params_spec

TOP_KEYS = {"name", "description", "law", "controllers", "initial", "sim", "nn", "params", "chosen"}
INITIAL_KEYS = {"pose", "velocity", "x_r", "weights_seed", "V_scale"}
SIM_KEYS = {"horizon", "dt", "log_every", "reference_check"}
NN_KEYS = {"n_hidden"}


@dataclass
class Scenario:
    name: str
    description: str
    law: str
    controllers: list[str]
    pose: tuple[float, float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    x_r: float = 0.0
    weights_seed: int = 0
    V_scale: float = 0.1
    horizon: float = 30.0
    dt: float = 1e-3
    log_every: int = 10
    reference_check: bool = True
    n_hidden: int = 10
    params: dict[str, float] = field(default_factory=dict)
    chosen: str = ""
    source: str = ""

    def param_values(self) -> dict[str, float]:
        values = {p.name: p.default for p in params_spec()}
        values.update(self.params)
        return values

    @property
    def n_steps(self) -> int:
        return int(round(self.horizon / self.dt))

    def warnings(self) -> list[str]:
        """Gains that break the proof's conditions are allowed, but said."""
        from ..model.lyapunov import negative_definite_conditions

        v = self.param_values()
        out = []
        subs = {sp.Symbol(k, positive=True): v[k] for k in ("k1", "k2", "k3", "k5")}
        for c in negative_definite_conditions():
            if not float(c.subs(subs)) > 0:
                out.append(f"scenario {self.name}: gains violate the condition {sp.sstr(c)} > 0 of (54)")
        return out


def _fail(src: str, msg: str) -> UsageError:
    return UsageError(f"{src}: {msg}")


def _number(src, key, value, *, positive=False, nonneg=False, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(src, f"{key} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise _fail(src, f"{key} must be finite, got {value!r}")
    if integer and int(value) != value:
        raise _fail(src, f"{key} must be an integer, got {value!r}")
    if positive and not value > 0:
        raise _fail(src, f"{key} must be positive, got {value!r}")
    if nonneg and value < 0:
        raise _fail(src, f"{key} must be non-negative, got {value!r}")
    return float(value)


def _vector(src, key, value, n) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise _fail(src, f"{key} must be a list of {n} numbers, got {value!r}")
    return tuple(_number(src, f"{key}[{i}]", v) for i, v in enumerate(value))


def _unknown(src, section, keys, allowed):
    extra = sorted(set(keys) - allowed)
    if extra:
        raise _fail(src, f"unknown field {section}{extra[0]}")


def parse(data: dict, src: str = "<scenario>") -> Scenario:
    _unknown(src, "", data, TOP_KEYS)
    for k in ("name", "law", "initial"):
        if k not in data:
            raise _fail(src, f"missing field {k}")
    law = data["law"]
    if law not in LAWS:
        raise _fail(src, f"law must be one of {', '.join(LAWS)}, got {law!r}")
    controllers = data.get("controllers", ["nn"])
    if not isinstance(controllers, list) or not controllers:
        raise _fail(src, "controllers must be a non-empty list")
    for c in controllers:
        if c not in MODES:
            raise _fail(src, f"unknown controller {c!r} (known: {', '.join(MODES)})")
    ini, sim, nn = data["initial"], data.get("sim", {}), data.get("nn", {})
    for sec, keys, allowed in (("initial.", ini, INITIAL_KEYS), ("sim.", sim, SIM_KEYS), ("nn.", nn, NN_KEYS)):
        if not isinstance(keys, dict):
            raise _fail(src, f"{sec[:-1]} must be a table")
        _unknown(src, sec, keys, allowed)
    if "pose" not in ini:
        raise _fail(src, "missing field initial.pose")
    s = Scenario(name=str(data["name"]), description=str(data.get("description", "")), law=law,
                 controllers=list(controllers), pose=_vector(src, "initial.pose", ini["pose"], 3), source=src)
    if "velocity" in ini:
        s.velocity = _vector(src, "initial.velocity", ini["velocity"], 2)
    if "x_r" in ini:
        s.x_r = _number(src, "initial.x_r", ini["x_r"])
    if "weights_seed" in ini:
        s.weights_seed = int(_number(src, "initial.weights_seed", ini["weights_seed"], integer=True, nonneg=True))
    if "V_scale" in ini:
        s.V_scale = _number(src, "initial.V_scale", ini["V_scale"], nonneg=True)
    if "dt" in sim:
        s.dt = _number(src, "sim.dt", sim["dt"], positive=True)
    if "horizon" in sim:
        s.horizon = _number(src, "sim.horizon", sim["horizon"], positive=True)
    if s.horizon < s.dt:
        raise _fail(src, f"sim.horizon {s.horizon} is shorter than one step dt = {s.dt}")
    if "log_every" in sim:
        s.log_every = int(_number(src, "sim.log_every", sim["log_every"], integer=True, positive=True))
    if "reference_check" in sim:
        s.reference_check = bool(sim["reference_check"])
    if "n_hidden" in nn:
        s.n_hidden = int(_number(src, "nn.n_hidden", nn["n_hidden"], integer=True))
        if s.n_hidden < 1:
            raise _fail(src, f"nn.n_hidden must be at least 1, got {s.n_hidden}")
    spec = {p.name: p for p in params_spec()}
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise _fail(src, "params must be a table")
    for k, v in params.items():
        if k not in spec:
            raise _fail(src, f"unknown field params.{k}")
        s.params[k] = _number(src, f"params.{k}", v, positive=spec[k].positive, nonneg=(k == "eps"))
    chosen = data.get("chosen", {})
    s.chosen = str(chosen.get("notes", "")) if isinstance(chosen, dict) else str(chosen)
    return s


def load(path: str | Path) -> Scenario:
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise UsageError(f"scenario file not found: {path}") from None
    except OSError as exc:
        raise UsageError(f"cannot read scenario {path}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: malformed TOML: {exc}") from None
    return parse(data, str(path))
