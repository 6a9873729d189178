"""nnstab-sym: symbolic design and verification of the kinematic-law + NN computed-torque
controller of Fierro & Lewis for nonholonomic mobile robots.

From one model it derives the equations (SymPy is the source of truth), audits the paper's printed
equations, verifies inequality claims (sampling, IPOPT falsification, sound Arb certificates),
simulates the closed loop with baselines and generates C for the step and the controller.

Quick start::

    import nnstab_sym as ns

    d = ns.check_platform("omni")               # derive (7)-(9), check the structural claims
    sc = ns.load_design("verify/designs/paper-smooth.toml")
    tr = ns.simulate(ns.with_params(sc, m=15.0))  # a heavier true plant
    files = ns.generate_c(sc)                   # C sources, name -> text

The stages are subpackages: ``nnstab_sym.model``, ``nnstab_sym.audit``,
``nnstab_sym.simulation``, ``nnstab_sym.verification``, ``nnstab_sym.codegen``; the
functions below (from ``nnstab_sym.api``) compose them. Names are loaded on first use, so
``import nnstab_sym`` is cheap.
"""

from __future__ import annotations

from importlib import metadata as _metadata
from typing import TYPE_CHECKING, Any

try:
    __version__: str = _metadata.version("nnstab-sym")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

_API = (
    "Derivation", "Inequality", "MethodResult", "Platform", "ReducedModel", "Result", "Design", "DesignRun",
    "Trajectory", "build_c", "builtin_platforms", "campaign_files", "check_platform", "derive", "design_dict",
    "design_text", "generate_c", "load_campaign", "load_design", "load_platform", "load_scenario", "parse_design",
    "parse_scenario", "platform", "platform_text", "run_campaign",
    "run_design", "run_scenario",
    "run_study", "scenario_dict", "simulate", "verify_claim", "with_params", "write_files",
    "theorem1", "Linearization", "linearize",
)
__all__ = [*_API, "__version__"]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names load lazily
    from .api import *  # noqa: F403


def __getattr__(name: str) -> Any:
    if name in _API:
        from . import api

        value = getattr(api, name)
        globals()[name] = value
        return value
    if name in ("Scenario", "ScenarioRun"):  # the old names of Design, DesignRun: api warns each time (not cached)
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'nnstab_sym' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
