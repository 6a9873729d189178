"""Claims are data: what is asserted, about which expressions, on which domain.

A claim computes nothing; a checker (:mod:`nnstab_sym.audit.checkers`) evaluates it and
returns a :class:`Result`; :mod:`nnstab_sym.audit.report` renders results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import sympy as sp


class Verdict(StrEnum):
    """The verdict of an audit or structural claim: ``holds``, ``printed-differs`` (the printed form is not what the
    derivation gives), ``fails`` (a step does not follow) or ``undecided``."""
    HOLDS = "holds"
    PRINTED_DIFFERS = "printed-differs"
    FAILS = "fails"
    UNDECIDED = "undecided"


class Kind(StrEnum):
    """What a printed form's difference is, decided from the reading or correction the checker finds.

    ``notation``: a reading that only changes marks (dots, hats, tildes, primes, look-alike glyphs)
    makes it hold — possibly the transcription's; ``minor``: right up to an index placement or a
    zero padding the dimensions force; ``mathematics``: no such reading does (a sign, a term, a
    dimension, a condition).  A form that holds under a convention the paper states is not a
    difference: the verdict is ``holds`` with the convention cited (``Result.holds_under``)."""

    MATHEMATICS = "mathematics"
    NOTATION = "notation"
    MINOR = "minor"


@dataclass(frozen=True)
class Correction:
    """A candidate fix of a printed equation, tested by the checker, never assumed."""

    text: str
    expr: Any
    #: the kind of difference the correction stands for when it makes the form hold: None (mathematics), or
    #: ``notation`` for a shorthand the text uses (§4's diag{10, 10} for 10·I)
    kind: Kind | None = None


@dataclass(frozen=True)
class Claim:
    """A claim as data: an id, the equations it concerns, a statement, the checker that decides it and the named SymPy
    objects it consumes, a sampling box, assumptions, the expected verdict (and kind), and candidate
    corrections. A claim computes nothing."""
    id: str
    equations: tuple[str, ...]
    statement: str
    check: str  # a key of checkers.CHECKERS
    data: Mapping[str, Any]  # named SymPy objects the checker consumes
    domain: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # symbol name -> box
    assumptions: tuple[str, ...] = ()
    expected: Verdict = Verdict.HOLDS
    expected_kind: Kind | None = None  # for expected printed-differs (fails is always mathematics)
    group: str = "structural"
    printed: bool = False  # compares a printed form: a mismatch is printed-differs, not fails
    corrections: tuple[Correction, ...] = ()


@dataclass
class Result:
    """A claim's verdict with the method it rests on, the residual, printed and derived LaTeX, and what was found.

    Attributes
    ----------
    claim : Claim
        The audit or structural claim (its id, equations, statement, expectation).
    verdict : Verdict
        ``holds``, ``printed-differs``, ``fails`` or ``undecided``.
    method : str
        What the verdict rests on: ``symbolic``, ``sampled``, ``exact-instances`` or ``counterexample``.
    residual : float, optional
        The largest |derived − printed| sampled, when the method samples.
    printed : str, optional
        LaTeX of the printed form, when the claim has one.
    derived : str, optional
        LaTeX of the derived form.
    detail : str
        One line for the report.
    correction : str, optional
        The correction of the printed form the checker found (a sign, a transpose, …).
    counterexample : dict of str to float, optional
        A point where the printed form or the step fails, by symbol name.
    kind : Kind, optional
        For ``printed-differs`` and ``fails``: ``notation``, ``minor`` or ``mathematics``.
    holds_under : str, optional
        The stated convention or transcription reading a ``holds`` rests on.
    undefined : list of str, optional
        LaTeX of printed symbols the text defines nowhere.
    """
    claim: Claim
    verdict: Verdict
    method: str  # symbolic | sampled | exact-instances | counterexample
    residual: float | None = None
    printed: str | None = None  # LaTeX of the printed form, when the claim has one
    derived: str | None = None  # LaTeX of the derived form
    detail: str = ""
    correction: str | None = None
    counterexample: dict[str, float] | None = None
    kind: Kind | None = None  # for printed-differs and fails
    holds_under: str | None = None  # the stated convention or transcription reading a `holds` rests on
    undefined: list[str] | None = None  # LaTeX of printed symbols the text defines nowhere

    @property
    def expected_kind(self) -> Kind | None:
        """The kind the claim expects (a ``fails`` is always ``mathematics``)."""
        c = self.claim
        return Kind.MATHEMATICS if c.expected == Verdict.FAILS else c.expected_kind

    @property
    def as_expected(self) -> bool:
        """True when verdict and kind are the claim's expected ones."""
        return self.verdict == self.claim.expected and self.kind == self.expected_kind

    def to_json(self) -> dict[str, Any]:
        """The result as one JSON object (the committed ``derivation.json`` rows).

        Returns
        -------
        dict
            The claim's id, equations, statement, group and assumptions, then method, verdict, expectation, kind,
            residual (7 digits), printed and derived LaTeX, correction, counterexample and detail.
        """
        c = self.claim
        return {
            "id": c.id,
            "equations": list(c.equations),
            "statement": c.statement,
            "group": c.group,
            "assumptions": list(c.assumptions),
            "method": self.method,
            "verdict": str(self.verdict),
            "expected": str(c.expected),
            "kind": None if self.kind is None else str(self.kind),
            "expected_kind": None if self.expected_kind is None else str(self.expected_kind),
            "holds_under": self.holds_under,
            "undefined": self.undefined,
            "residual": None if self.residual is None else float(f"{self.residual:.6e}"),
            "printed": self.printed,
            "derived": self.derived,
            "correction": self.correction,
            "counterexample": self.counterexample,
            "detail": self.detail,
        }


def latex(obj: Any) -> str | None:
    """LaTeX of a SymPy object (None for None)."""
    if obj is None:
        return None
    if isinstance(obj, str):
        return obj
    from ..model.functions import explicit

    if isinstance(obj, sp.MatrixExpr):  # a printed form in typeset symbols: keep the printed order of terms
        return sp.latex(obj, order="none")
    return sp.latex(explicit(obj) if isinstance(obj, sp.Basic | sp.MatrixBase) else obj)
