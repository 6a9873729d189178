"""`nnstab derive`: derive a platform, check its claims, render the report files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from ..errors import PlatformError
from ..model import chained_form as cf
from ..model import control_laws as cl
from ..model import error_model as em
from ..model import lyapunov as ly
from ..model.dynamics import ReducedModel, derive
from ..model.platforms import BUILTIN, Platform, get_platform
from .audit_claims import all_audit_claims
from .checkers import run
from .claims import Claim, Result, Verdict
from .report import derivation_markdown, results_json
from .structural_claims import structural_claims

PAPER_PLATFORM = "diffdrive"


@dataclass
class Derivation:
    """A platform's derived model and the results of its claims (structural, and the audit for the paper's platform).

    Attributes
    ----------
    model : ReducedModel
        The derived matrices (7)–(9).
    results : list of Result
        One per claim: the structural claims of §2.2, then (``diffdrive`` only) the audit of §2–§3.5.
    """
    model: ReducedModel
    results: list[Result]

    @property
    def name(self) -> str:
        """The platform's name."""
        return self.model.platform.name

    @property
    def structural_ok(self) -> bool:
        """True when every structural claim holds."""
        return all(r.verdict == Verdict.HOLDS for r in self.results if r.claim.group == "structural")

    @property
    def ok(self) -> bool:
        """True when the structural claims hold and every verdict is the expected one."""
        return self.structural_ok and all(r.as_expected for r in self.results)

    def files(self, out_dir: Path) -> dict[Path, str]:
        """The ``report.md`` and ``derivation.json`` of the platform under ``out_dir/<name>/``; nothing is written.

        Parameters
        ----------
        out_dir : pathlib.Path
            The folder the platform's folder goes in (``verify/derivation`` for ``nnstab derive``).

        Returns
        -------
        dict of pathlib.Path to str
            Path -> text of the two files.
        """
        extra = paper_sections() if self.name == PAPER_PLATFORM else ()
        return {
            out_dir / self.name / "report.md": derivation_markdown(self.model, self.results, extra),
            out_dir / self.name / "derivation.json": results_json(self.results),
        }


def paper_sections() -> list[tuple[str, list]]:
    """Derived expressions of §3 shown in the paper platform's report."""
    Q, P = ly.Q_P()
    return [
        ("Derived: error model and kinematic law (§3.1, §3.4)", [
            ("ė_p along (7), (18) — (20)", em.ep_dot()),
            ("ν_c — (21), Sinc(x) = sin x / x with Sinc(0) = 1", cl.nu_c()),
            ("ν̇_c along the motion — (22) with (20)", em.nu_c_dot_closed_loop()),
            ("ė_p with ν = ν_c − e_c — (59)", em.ep_dot_closed_loop()),
            ("V̇ along (59) — (62)", ly.V_dot_closed_loop()),
            ("Q, P read off (62) — (63)", sp.Matrix.hstack(Q, P)),
            ("b13 — (67)", ly.b13()),
            ("exact conditions for (54)'s quadratic part to be negative definite (each > 0)",
             sp.Matrix(ly.negative_definite_conditions()).T),
        ]),
        ("Derived: chained form and the ρ-exponential law (§3.5)", [
            ("η̇ along (6)", cf.eta_dot()),
            ("input transformation (v_L, ω) in terms of (ν1, ν2)", sp.Matrix(
                [cf.input_transform()[s] for s in (sp.Symbol("v_L", real=True), sp.Symbol("omega", real=True))]).T),
            ("(70) as robot velocities (v_L, ω)", cf.robot_velocity_law()),
        ]),
    ]


def derive_platform(platform: Platform) -> Derivation:
    """Derive a platform given as data (a user's ``Platform`` or one from a platform file) and check its
    structural claims; the audit of the paper's equations runs for the paper's platform only.
    """
    platform.check()
    model = derive(platform)
    return Derivation(model, [_run(c, platform.name) for c in structural_claims(model)])


def _run(claim: Claim, name: str) -> Result:
    """A claim's result; a numerical failure of its checker (an eigenvalue solver on a matrix with nan, a singular
    matrix, an overflow) is a one-line :class:`PlatformError`, not a traceback."""
    try:
        return run(claim)
    except (np.linalg.LinAlgError, ArithmeticError, FloatingPointError) as exc:
        raise PlatformError(f"platform {name}: checking the claim {claim.id!r} failed numerically "
                            f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no message'}); "
                            "the model is not usable as declared") from None


def run_derivation(name: str) -> Derivation:
    """Derive a built-in platform and check its claims (the audit too, for the paper's platform)."""
    model = derive(get_platform(name))
    claims = structural_claims(model)
    if name == PAPER_PLATFORM:
        claims += all_audit_claims(model)
    return Derivation(model, [_run(c, name) for c in claims])


def platform_names(selected: str | None) -> list[str]:
    """The platforms to derive: all built-in ones (the paper's first) or the one selected (an unknown name is a one-
    line error)."""
    if selected is None:
        return sorted(BUILTIN, key=lambda n: (n != PAPER_PLATFORM, n))
    get_platform(selected)  # raises a one-line PlatformError for unknown names
    return [selected]
