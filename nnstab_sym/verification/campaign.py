"""`nnstab verify`: campaign files (TOML), running them, and their report."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated

import numpy as np
import sympy as sp
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .. import limits, progress
from ..beside import Beside
from ..errors import UsageError
from ..model.symbols import e1, e3, e4, e5, k1, k2, k3
from ..paths import display_path
from ..simulation.design import load as load_scenario
from ..simulation.scenario import (
    Bool,
    Int,
    Name,
    Real,
    Text,
    key_text,
    read_toml,
    validation_error,
)
from . import claim_language, figure_cache
from . import lyapunov_claims as lc
from .claim_language import ClaimTable
from .methods import MAX_ITER, Inequality, MethodResult, fingerprint, verify

# matplotlib (half a second to import), the trajectory claims' simulation, the gain map and the V̇ derivation are
# imported where they are used: a campaign of one claim loads none of them (a cached margins.png included).

KEYS = {"name", "description", "seed", "samples", "falsification_starts", "certificate_max_boxes", "gains",
        "constants", "slack", "claims", "mutants", "gain_map", "trajectories", "domains", "claim"}

# ------------------------------------------------------------------------------ the file format
# One pydantic schema validates a file (parse, load) and a Campaign built in Python; json_schema()
# renders it. Strict types (a boolean is a TOML boolean), unknown keys are errors anywhere; a new
# table (e.g. [[claim]]) is one more field of CampaignFile.
_PosReal = Annotated[Real, Field(gt=0, le=1e6)]
_Count = Annotated[Int, Field(gt=0)]


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Gains(_Table):
    """The ``[gains]`` table: k1, k2, k3 of the kinematic law (21)."""
    k1: _PosReal = Field(10.0, description="gain k1 (§4)")
    k2: _PosReal = Field(5.0, description="gain k2")
    k3: _PosReal = Field(4.0, description="gain k3")


class Constants(_Table):
    """The ``[constants]`` table: K4min, Lemma 3's C0, C1, κ and Z_M, put into (55)–(57)."""
    K4min: _PosReal = Field(25.0, description="smallest entry of K4")
    C0: _PosReal = Field(2.0, description="Lemma 3's C0 (illustrative)")
    C1: _PosReal = Field(1.0, description="Lemma 3's C1 (illustrative)")
    kappa: _PosReal = Field(0.1, description="e-modification κ")
    Z_M: _PosReal = Field(10.0, description="bound Z_M on the ideal weights")


class GainMap(_Table):
    """The ``[gain_map]`` table: a claim over a rectangle of two of its parameters, as cells proved, refuted or left
    undecided (:mod:`nnstab_sym.verification.gain_regions`); by default (54) over (k1, k2) with k3 fixed."""
    claim: Text = Field("t1.54", description="id of a [[claim]] of the file or of the paper's claims")
    axes: dict[Text, tuple[Real, Real]] | None = Field(None, description="two parameters -> [lo, hi] "
                                                                         "(default: k1, k2 below)")
    k1: tuple[_PosReal, _PosReal] = Field((0.1, 3.0), description="k1 range [lo, hi] (without axes)")
    k2: tuple[_PosReal, _PosReal] = Field((0.1, 10.0), description="k2 range [lo, hi] (without axes)")
    k3: _PosReal | None = Field(None, description="k3 (default: gains.k3)")
    n: Annotated[Int, Field(ge=2)] = Field(12, description="cells per axis before refinement")
    depth: Annotated[Int, Field(ge=0, le=8)] = Field(4, description="times an undecided cell is split in four")
    samples: _Count = Field(4000, description="samples per cell centre")
    max_boxes: _Count = Field(4000, description="certificate boxes per cell")

    @model_validator(mode="after")
    def _ranges(self):
        ranges = self.axes if self.axes is not None else {"k1": self.k1, "k2": self.k2}
        if len(ranges) != 2:
            raise ValueError(f"gain_map.axes needs two parameters, got {len(ranges)}")
        for key, (lo, hi) in ranges.items():
            if not lo < hi:
                raise ValueError(f"gain_map.{key} is empty or inverted: [{lo}, {hi}]")
        return self

    def ranges(self) -> dict[str, tuple[float, float]]:
        """The two axes: parameter name -> [lo, hi]."""
        return dict(self.axes) if self.axes is not None else {"k1": self.k1, "k2": self.k2}


class CampaignFile(_Table):
    """The campaign file's layout: top-level keys, then one table per section."""
    name: Name = Field(description="name of the campaign")
    description: Text = ""
    seed: Annotated[Int, Field(ge=0, lt=2**32)] = Field(0, description="seed of sampling and falsification")
    samples: _Count = Field(1_000_000, description="samples per claim (1/50 for claims of 16+ variables)")
    falsification_starts: _Count = Field(8, description="IPOPT starts from the worst samples")
    certificate_max_boxes: _Count = Field(200_000, description="interval boxes per certificate")
    gains: Gains = Field(default_factory=Gains)
    constants: Constants = Field(default_factory=Constants)
    slack: Annotated[Real, Field(gt=0, le=1e3)] = Field(0.01, description="slack on b_c, b_z of (55)-(57)")
    claims: list[Text] | None = Field(None, description="claim ids (default: every known claim)")
    mutants: Bool = Field(True, description="also run the wrong claims the engine must reject")
    gain_map: GainMap | None = Field(None, description="(54) over a (k1, k2) grid")
    trajectories: dict[Text, Text] = Field(default_factory=dict, description="trajectory claim id -> scenario file")
    domains: dict[Text, dict[Text, tuple[Real, Real]]] = Field(
        default_factory=dict, description="claim id -> variable -> [lo, hi] replacing the claim's box")
    claim: list[ClaimTable] = Field(default_factory=list, max_length=200,
                                    description="[[claim]] tables: claims stated in the claim language")


def json_schema() -> dict:
    """JSON Schema of the campaign file format."""
    return CampaignFile.model_json_schema()


def _known_claims() -> set[str]:
    return set(registry(None)) | set(TRAJECTORY_CLAIMS)  # type: ignore[arg-type]  # ids only, nothing built


def _message(src: str, exc: ValidationError) -> UsageError:
    err = exc.errors(include_url=False)[0]
    loc = [p for p in err["loc"]]
    if err["type"] == "extra_forbidden" and len(loc) == 1:
        return UsageError(f"{src}: unknown field {key_text(loc[0])}")
    if err["type"] == "value_error":
        return UsageError(f"{src}: {str(err.get('ctx', {}).get('error', err['msg']))}")
    if len(loc) >= 2 and loc[0] == "domains" and err["type"] in ("too_short", "too_long", "tuple_type", "missing"):
        return UsageError(f"{src}: domains.{key_text(loc[1])}.{key_text(loc[2]) if len(loc) > 2 else '?'} "
                          "must be [lo, hi]")
    if loc and loc[0] == "claim":
        return claim_language.plain_validation_error(src, exc)
    return validation_error(src, exc)


@dataclass
class Campaign:
    """A verification campaign: validated on construction exactly like a file (:class:`CampaignFile`)."""

    name: str
    description: str = ""
    seed: int = 0
    samples: int = 1_000_000
    starts: int = 8
    max_boxes: int = 200_000
    gains: dict[str, float] = field(default_factory=lambda: {"k1": 10.0, "k2": 5.0, "k3": 4.0})
    constants: dict[str, float] = field(default_factory=lambda: {"K4min": 25.0, "C0": 2.0, "C1": 1.0,
                                                                 "kappa": 0.1, "Z_M": 10.0})
    slack: float = 0.01
    claims: list[str] = field(default_factory=list)
    mutants: bool = True
    gain_map: dict | None = None
    trajectories: dict[str, str] = field(default_factory=dict)
    domains: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    claim_tables: list = field(default_factory=list)  # ClaimTable objects or their dicts
    source: str = "<campaign>"

    def __post_init__(self) -> None:
        data = {"name": self.name, "description": self.description, "seed": self.seed, "samples": self.samples,
                "falsification_starts": self.starts, "certificate_max_boxes": self.max_boxes,
                "gains": self.gains, "constants": self.constants, "slack": self.slack, "claims": self.claims,
                "mutants": self.mutants, "gain_map": self.gain_map, "trajectories": self.trajectories,
                "domains": self.domains,
                "claim": [t.model_dump() if isinstance(t, ClaimTable) else t for t in self.claim_tables]}
        f = _validate(data, self.source)
        self.claim_tables = list(f.claim)
        self.seed, self.samples, self.starts, self.max_boxes = (f.seed, f.samples, f.falsification_starts,
                                                                f.certificate_max_boxes)
        self.gains, self.constants, self.slack = f.gains.model_dump(), f.constants.model_dump(), f.slack
        self.claims = list(f.claims or [])
        self.gain_map = None if f.gain_map is None else f.gain_map.model_dump(exclude_unset=True)
        self.trajectories = dict(f.trajectories)
        self.domains = {cid: {v: list(r) for v, r in dom.items()} for cid, dom in f.domains.items()}

    def check_sizes(self) -> None:
        """Refuse a campaign over the limits in force (:mod:`nnstab_sym.limits`), and load its
        trajectory scenarios (validated, sizes checked), before anything is built; their RK4 step is checked
        where they are simulated (:func:`run` stops at the first error of either half). Design paths
        are relative to the working directory."""
        lim, src = limits.current(), self.source
        if not lim.long:
            for key, value, most in (("samples", self.samples, lim.max_samples),
                                     ("falsification_starts", self.starts, lim.max_starts),
                                     ("certificate_max_boxes", self.max_boxes, lim.max_boxes)):
                if value > most:
                    raise UsageError(f"{src}: {key} = {value} is over the limit of {most:.3g} (--allow-long lifts it)")
            g = self.gain_map or {}
            if g.get("n", 12) > lim.max_grid:
                raise UsageError(f"{src}: gain_map.n = {g['n']} is over the limit of {lim.max_grid} "
                                 "(--allow-long lifts it)")
            for key, most in (("samples", lim.max_samples), ("max_boxes", lim.max_boxes)):
                if g.get(key, 0) * g.get("n", 12) ** 2 > most:
                    raise UsageError(f"{src}: gain_map.{key} × n² = {g[key] * g.get('n', 12) ** 2:.3g} is over the "
                                     f"limit of {most:.3g} (--allow-long lifts it)")
        for cid in self.claims:
            if cid in TRAJECTORY_CLAIMS:
                load_scenario(self.trajectories[cid]).check_sizes()


def _validate(data: dict, src: str) -> CampaignFile:
    try:
        f = CampaignFile.model_validate(data)
    except ValidationError as exc:
        raise _message(src, exc) from None
    known = _known_claims()
    for cid in f.claims or []:
        if cid not in known:
            raise UsageError(f"{src}: unknown claim id {cid!r} (known: {', '.join(sorted(known))})")
    if f.claims is not None and len(set(f.claims)) != len(f.claims):
        raise UsageError(f"{src}: claims lists an id twice")
    for cid in f.trajectories:
        if cid not in TRAJECTORY_CLAIMS:
            raise UsageError(f"{src}: unknown trajectory claim {key_text(cid)} (known: "
                             f"{', '.join(TRAJECTORY_CLAIMS)})")
    for cid in f.claims or []:
        if cid in TRAJECTORY_CLAIMS and cid not in f.trajectories:
            raise UsageError(f"{src}: claim {cid} needs trajectories.{cid} = 'scenario file'")
    stated = [t.id for t in f.claim]
    if len(set(stated)) != len(stated):
        raise UsageError(f"{src}: two [[claim]] tables have the id {next(i for i in stated if stated.count(i) > 1)!r}")
    for cid in stated:
        if cid in (f.claims or []) or cid in TRAJECTORY_CLAIMS:
            raise UsageError(f"{src}: [[claim]] {cid!r} is also listed in claims (a built-in claim of that id)")
    if f.gain_map is not None and f.gain_map.claim not in set(stated) | set(lc.paper_tables()):
        raise UsageError(f"{src}: gain_map.claim {f.gain_map.claim!r} is not a [[claim]] of the file nor one of "
                         f"{', '.join(sorted(lc.paper_tables()))}")
    for cid, dom in f.domains.items():
        if cid not in known or cid in TRAJECTORY_CLAIMS:
            raise UsageError(f"{src}: domains.{key_text(cid)}: unknown claim id")
        for var, (lo, hi) in dom.items():
            if not lo <= hi:  # a point [a, a] is a range too
                raise UsageError(f"{src}: domains.{cid}.{key_text(var)} is inverted: [{lo}, {hi}]")
            if max(abs(lo), abs(hi)) > 1e6:
                raise UsageError(f"{src}: domains.{cid}.{key_text(var)} must lie within ±1e6, got [{lo}, {hi}]")
    return f


def registry(c: Campaign) -> dict[str, Callable[[], Inequality]]:
    """The inequality claims a campaign can name: id -> builder at the campaign's gains, constants and slack (nothing
    is built until called)."""
    return {
        "t1.54": lambda: lc.claim_54(c.gains),
        "t1.54-A4": lc.claim_54_assumption4,
        "t1.55-57": lambda: lc.claim_55_57(c.constants, c.slack),
        "ly.67": lambda: lc.claim_67(c.gains),
        "ly.61-67": lambda: lc.claim_61(c.gains),
        "struct.tricycle.skew": lambda: lc.claim_skew("tricycle"),
        "struct.diffdrive.skew": lambda: lc.claim_skew("diffdrive"),
        "nn.50": lc.claim_50,
        "struct.tricycle.Mbar-spd": lambda: lc.claim_mbar_spd("tricycle"),
        "struct.diffdrive.Mbar-spd": lambda: lc.claim_mbar_spd("diffdrive"),
    }


#: the trajectory claims' ids (their functions, in :mod:`.trajectory_claims`, are imported when one runs)
TRAJECTORY_CLAIMS = ("traj.67", "traj.rho")


def _trajectory_claim(cid: str) -> Callable:
    from . import trajectory_claims as tc

    return {"traj.67": tc.lyapunov_along, "traj.rho": tc.rho_decay}[cid]


def parse(data: dict, src: str) -> Campaign:
    """A campaign from the dict of a campaign file, validated (one-line :class:`UsageError`)."""
    if not isinstance(data, dict):
        raise UsageError(f"{src}: a campaign is a table, got {type(data).__name__}")
    f = _validate(data, src)
    return Campaign(name=f.name, description=f.description, seed=f.seed, samples=f.samples,
                    starts=f.falsification_starts, max_boxes=f.certificate_max_boxes, gains=f.gains.model_dump(),
                    constants=f.constants.model_dump(), slack=f.slack,
                    claims=list(f.claims) if f.claims is not None else [] if f.claim else sorted(_known_claims()),
                    mutants=f.mutants, claim_tables=list(f.claim),
                    gain_map=None if f.gain_map is None else f.gain_map.model_dump(exclude_unset=True),
                    trajectories=dict(f.trajectories),
                    domains={cid: {v: list(r) for v, r in dom.items()} for cid, dom in f.domains.items()},
                    source=src)


def load(path: str | Path) -> Campaign:
    """A campaign file (TOML), validated (one-line UsageError for a missing, unreadable or bad file)."""
    return parse(read_toml(path, "campaign"), str(path))


def _with_domain(claim: Inequality, dom: dict[str, list[float]], src: str) -> Inequality:
    names = [str(v) for v in claim.variables]
    new = list(claim.domain)
    for var, (lo, hi) in dom.items():
        if var not in names:
            raise UsageError(f"{src}: domains.{claim.id}: claim has no variable {key_text(var)}")
        new[names.index(var)] = (float(lo), float(hi))
    return replace(claim, domain=tuple(new))


@dataclass
class CampaignResult:
    """The outcome of a campaign: the method results of its claims (trajectory claims included) and of its mutants,
    and the gain map (None without one)."""
    campaign: Campaign
    results: list[MethodResult]
    mutant_results: list[MethodResult]
    gain_map: dict | None
    #: figures rendered beside the verification (name -> PNG bytes); :func:`files` renders the rest
    figures: dict[str, bytes] = field(default_factory=dict, repr=False)

    @property
    def exit_code(self) -> int:
        """0: every verdict is the expected one (`holds` for a claim without expectation); 1: a verdict
        contradicts its expectation, or a claim without one fails; 4: otherwise, a verdict is `undefined` (the claim
        is undefined at a point or on a sub-box where it is stated); 3: otherwise, a verdict is undecided."""
        status = {r.status for r in self.results + self.mutant_results}
        return 1 if "failed" in status else 4 if "undefined" in status else 3 if "undecided" in status else 0

    @property
    def ok(self) -> bool:
        """True when the exit code is 0: every verdict is the expected one."""
        return self.exit_code == 0

    def summary(self) -> dict:
        """The counts of the report and results.json: method runs as expected, failed, undecided; mutants killed and
        the kill rate; false alarms on claims expected to hold; the exit code."""
        mut = self.mutant_results
        killed = [r for r in mut if r.verdict == "fails" and r.counterexample]
        true_runs = [r for r in self.results if r.claim.expected == "holds"]
        false_alarms = [r for r in true_runs if r.false_alarm]
        return {"claims_methods": len(self.results), "as_expected": sum(r.as_expected for r in self.results),
                "failed": sum(r.status == "failed" for r in self.results),
                "undecided": sum(r.verdict == "undecided" for r in self.results),
                **({"undefined": n} if (n := sum(r.verdict == "undefined" for r in self.results)) else {}),
                "mutant_methods": len(mut), "mutants_killed": len(killed),
                "kill_rate": len(killed) / len(mut) if mut else None,
                "true_claim_methods": len(true_runs), "false_alarms": len(false_alarms),
                "false_alarm_rate": len(false_alarms) / len(true_runs) if true_runs else None,
                "exit_code": self.exit_code}


def stated_claims(c: Campaign) -> list[Inequality]:
    """The campaign's [[claim]] tables built at its gains, constants and slack (one-line errors for a bad one)."""
    values = lc.parameter_values(c.gains, c.constants, c.slack)
    return [claim_language.build(t, values, c.source) for t in c.claim_tables]


def _samples(c: Campaign, claim: Inequality) -> int:
    return c.samples if len(claim.variables) < 16 else max(1000, c.samples // 50)


def run(c: Campaign, extra_claims: Sequence[Inequality] = ()) -> CampaignResult:
    """Verify the campaign's claims, then `extra_claims` (Inequality objects built in Python, with their
    own `expected`), the trajectory claims, the mutants and the gain map.

    The claims that derive a platform (:func:`~.lyapunov_claims.needs_platform`) and the trajectory claims
    are built and verified in a forked child beside the rest (:class:`~..beside.Beside`, the machine's
    second core), with trajectories.png and vdot_plane.png; every method is seeded, so the results are
    those of a sequential run, in the same order (``NNSTAB_WORKERS=1`` runs it so)."""
    c.check_sizes()
    reg = registry(c)
    builtin = [cid for cid in c.claims if cid in reg]
    mutant_ids = lc.MUTANT_IDS if c.mutants else ()
    _check_extra(c, extra_claims, reg, mutant_ids)
    other = Beside(_platform_side, c, tuple(i for i in builtin if lc.needs_platform(i)),
                   tuple(i for i in mutant_ids if lc.needs_platform(i)))
    try:
        mine = [i for i in builtin if not lc.needs_platform(i)]
        with progress.stage("verify: build the claims"):
            claims = [_built(c, reg, i) for i in mine] + stated_claims(c) + list(extra_claims)
            _check(c, claims)
        by_id = {}
        with progress.stage(f"verify: {len(claims)} claims"):
            for claim in progress.bar(claims, "claims"):
                other.check()  # a bad input found by the other half stops the run now
                by_id[claim.id] = verify(claim, _samples(c, claim), c.seed, c.starts, c.max_boxes)
        muts = lc.mutants(c.gains, c.constants, c.slack, tuple(i for i in mutant_ids if not lc.needs_platform(i)))
        with progress.stage(f"verify: {len(muts)} mutants"):
            for m in progress.bar(muts, "mutants"):
                other.check()
                by_id[m.id] = verify(m, _samples(c, m), c.seed, c.starts, c.max_boxes)
        other.check()
        gmap = None
        if c.gain_map:
            with progress.stage("verify: gain map"):
                gmap = gain_map(c)
        theirs, trajectory_results, figures = other.result()
    except BaseException:
        other.cancel()
        raise
    by_id |= theirs
    order = builtin + [t.id for t in c.claim_tables] + [e.id for e in extra_claims]
    results = [r for i in order for r in by_id[i]] + trajectory_results
    return CampaignResult(c, results, [r for i in mutant_ids for r in by_id[i]], gmap, figures)


def _built(c: Campaign, reg: dict[str, Callable[[], Inequality]], cid: str) -> Inequality:
    claim = reg[cid]()
    return _with_domain(claim, c.domains[cid], c.source) if cid in c.domains else claim


def _check(c: Campaign, claims: Sequence[Inequality]) -> None:
    for claim in claims:
        try:
            claim.check()
        except ValueError as exc:
            raise UsageError(f"{c.source}: {exc}") from None


def _check_extra(c: Campaign, extra_claims: Sequence[Inequality], reg: dict, mutant_ids: Sequence[str]) -> None:
    ids = {i for i in c.claims if i in reg} | {t.id for t in c.claim_tables} | set(TRAJECTORY_CLAIMS) \
        | set(mutant_ids)
    for extra in extra_claims:
        if not isinstance(extra, Inequality):
            raise UsageError(f"extra claim {extra!r} is not an Inequality")
        if extra.id in ids:
            raise UsageError(f"extra claim {extra.id}: the id is taken")
        ids.add(extra.id)


def _platform_side(c: Campaign, claim_ids: tuple[str, ...], mutant_ids: tuple[str, ...]
                   ) -> tuple[dict[str, list[MethodResult]], list[MethodResult], dict[str, bytes]]:
    """The other half of :func:`run`: the claims and mutants that derive a platform (id -> method results), the
    trajectory claims (each scenario's RK4 step checked first), and the figures that need nothing else
    (trajectories.png, vdot_plane.png)."""
    reg, out = registry(c), {}
    claims = [_built(c, reg, i) for i in claim_ids] + lc.mutants(c.gains, c.constants, c.slack, mutant_ids)
    _check(c, claims)
    trajs = [(cid, load_scenario(c.trajectories[cid])) for cid in c.claims if cid in TRAJECTORY_CLAIMS]
    if trajs:
        from ..simulation.integrate import check_step
    for _cid, sc in trajs:  # every input of this half checked before its work
        check_step(sc)
    for claim in claims:
        out[claim.id] = verify(claim, _samples(c, claim), c.seed, c.starts, c.max_boxes)
    results: list[MethodResult] = []
    with progress.stage(f"verify: {len(trajs)} trajectory claims"):
        for cid, sc in trajs:
            results.append(_trajectory_claim(cid)(sc))
    figures = {"trajectories.png": trajectory_png(results)} if results else {}
    if shows_vdot_plane(c):
        figures["vdot_plane.png"] = vdot_plane(c)
    return out, results, figures


#: the derived quantities of (53)-(67): a claim that names one is about the paper's V̇, shown in vdot_plane.png
PAPER_QUANTITIES = re.compile(r"\b(V|V_dot|V_dot_61|terms_54|brace_55|b13|b_c|b_z|lambda_min_Q|norm2_P)\b")


def shows_vdot_plane(c: Campaign) -> bool:
    """The report has vdot_plane.png (V̇ of (62), which costs a derivation) when the campaign is about the paper: it has
    built-in claims, mutants or a gain map, or a [[claim]] naming a quantity of (53)-(67) (not for a campaign of a
    user's own claims only)."""
    if c.claims or c.mutants or c.gain_map:
        return True
    texts = []
    for t in c.claim_tables:
        t = t if isinstance(t, ClaimTable) else ClaimTable.model_validate(t)
        texts += [str(t.margin), *([t.premise] if isinstance(t.premise, str) else t.premise or []),
                  *t.define.values(), *(e for spec in t.variables.values() if isinstance(spec, tuple) for e in spec
                                        if isinstance(e, str))]
    return any(PAPER_QUANTITIES.search(x) for x in texts)


def gain_map(c: Campaign) -> dict:
    """The [gain_map] of a campaign: its claim over the two axes, as cells proved, refuted or undecided
    (:func:`gain_regions.gain_region`), with sampling at the cell centres and, when the claim has a `when`
    condition, the comparison with it."""
    g = GainMap.model_validate(c.gain_map)
    tables = {t.id: t for t in c.claim_tables}
    table = tables.get(g.claim) or lc.paper_tables()[g.claim]
    values = lc.parameter_values(c.gains, c.constants, c.slack)
    if g.k3 is not None:
        values["k3"] = g.k3
    from .gain_regions import gain_region

    return gain_region(table, values, g.ranges(), n=g.n, depth=g.depth, max_boxes=g.max_boxes, samples=g.samples,
                       seed=c.seed, src=c.source)


# ---------------------------------------------------------------- report
def vdot_plane(c: Campaign, rc: float = 0.2) -> bytes:
    """V̇ of (62) over (e1, e3) at e_c = rc(0.6, 0.8), the b13 circle, and where V̇ ≥ 0."""
    import matplotlib

    from ..model import lyapunov as ly
    from ..simulation.figures import STYLE, png_bytes, subplots

    gains = {k1: c.gains["k1"], k2: c.gains["k2"], k3: c.gains["k3"]}
    f = sp.lambdify((e1, e3, e4, e5), ly.V_dot_closed_loop().subs(gains), "numpy")
    b13 = float(ly.b13().subs(gains).subs(ly.r_c, rc))
    g = np.linspace(-1.5 * b13, 1.5 * b13, 301)
    E1, E3 = np.meshgrid(g, g)
    Z = f(E1, E3, 0.6 * rc, 0.8 * rc)
    with matplotlib.rc_context(STYLE):
        fig, ax = subplots(figsize=(5.2, 4.6))
        cs = ax.contourf(E1, E3, Z, levels=30, cmap="RdBu_r")
        fig.colorbar(cs, ax=ax, label="V̇")
        ax.contour(E1, E3, Z, levels=[0], colors="k", linewidths=1.0)
        pos = Z >= 0
        ax.plot(E1[pos][::7], E3[pos][::7], ".", ms=1.5, color="orange", label="V̇ ≥ 0")
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(b13 * np.cos(th), b13 * np.sin(th), "g--", label=f"b13 = {b13:.3g} (67)")
        ax.set_xlabel("e1")
        ax.set_ylabel("e3")
        ax.set_aspect("equal")
        ax.set_title(f"V̇ over (e1, e3), e_c = {rc}·(0.6, 0.8)")
        ax.legend(fontsize=7, loc="upper right")
        return png_bytes(fig)


def gain_map_png(gm: dict) -> bytes:
    """gain_map.png: sampling at the cell centres (left) and the proved cells (right; green certified, red refuted,
    grey undecided), with the claim's `when` boundary where it has one."""
    import matplotlib
    import matplotlib.collections
    import matplotlib.colors

    from ..simulation.figures import STYLE, png_bytes, subplots

    (nx, ny), colours = gm["axes"], {1: "#2ca02c", 0: "#bbbbbb", -1: "#d62728"}
    with matplotlib.rc_context(STYLE):
        fig, axs = subplots(1, 2, figsize=(9, 4), sharey=True)
        cx, cy = (np.array(v) for v in gm["centres"])
        cmap = matplotlib.colors.ListedColormap([colours[-1], colours[0], colours[1]])
        axs[0].pcolormesh(cy, cx, np.array(gm["sampling"]), cmap=cmap, vmin=-1, vmax=1, shading="nearest")
        axs[0].set_title(f"{gm['claim']}: sampling at the cell centres")
        cells = gm["cells"]  # one collection: a patch per cell costs a second of matplotlib at 1000 cells
        axs[1].add_collection(matplotlib.collections.PolyCollection(
            [((y0, x0), (y1, x0), (y1, x1), (y0, x1)) for x0, x1, y0, y1, _v, _t in cells],
            facecolors=[colours[v] for *_r, v, _t in cells], edgecolors="white", linewidths=0.2))
        f = gm["fractions"]
        axs[1].set_title(f"{gm['claim']}: proved cells ({100 * f['certified']:.1f}% / {100 * f['refuted']:.1f}% / "
                         f"{100 * f['undecided']:.1f}%)", fontsize=8)
        for ax in axs:
            ax.set_xlim(*gm["y"])
            ax.set_ylim(*gm["x"])
            ax.set_xlabel(ny)
            if gm["claim"] == "t1.54" and (nx, ny) == ("k1", "k2"):
                ys = np.array(gm["y"])
                ax.plot(ys, ys / 4, "k-", lw=1.0, label="k1 = k2/4 (derived)")
                ax.legend(fontsize=7, loc="upper right")  # "best" costs seconds over a thousand cells
        axs[0].set_ylabel(nx)
        return png_bytes(fig)


def margins_png(results: list[MethodResult]) -> bytes:
    """margins.png: the histogram of the sampled margins of each claim's sampling run (kept in the cache by what it
    shows: :func:`.figure_cache.png`)."""
    hs = [r for r in results if r.method == "sampling" and r.histogram]
    shown = [(r.claim.id, list(r.histogram[0]), list(r.histogram[1])) for r in hs]
    return figure_cache.png("margins.png", shown, lambda: _draw_margins(shown))


def _draw_margins(shown: list[tuple[str, list[float], list[int]]]) -> bytes:
    import matplotlib

    from ..simulation.figures import STYLE, png_bytes, subplots

    with matplotlib.rc_context(STYLE):
        if not shown:  # no sampled margin is finite anywhere (a claim undefined on its whole box)
            fig, ax = subplots(figsize=(6, 1.2))
            ax.axis("off")
            ax.text(0.5, 0.5, "no finite sampled margin", ha="center", va="center")
            return png_bytes(fig)
        fig, axs = subplots(len(shown), 1, figsize=(6, 1.6 * len(shown) + 0.5))
        axs = np.atleast_1d(axs)
        for ax, (cid, edges, counts) in zip(axs, shown, strict=True):
            ax.stairs(counts, edges, fill=True, alpha=0.6)
            ax.set_title(f"{cid}: sampled margin", fontsize=8)
        fig.tight_layout()
        return png_bytes(fig)


def trajectory_png(results: list[MethodResult]) -> bytes:
    """trajectories.png: V(t) of (60) along the run with where ‖e13‖ > b13(‖e_c‖) (traj.67), and ρ(η(t)) against C
    e^(−λt) (traj.rho)."""
    import matplotlib

    from ..simulation.figures import STYLE, png_bytes, subplots

    tr = [r for r in results if r.claim.id == "traj.67"]
    rho = [r for r in results if r.claim.id == "traj.rho"]
    with matplotlib.rc_context(STYLE):
        fig, axs = subplots(2, 1, figsize=(6, 5))
        if tr:
            x = tr[0].extra
            axs[0].semilogy(x["t"], np.maximum(x["V"], 1e-14), lw=0.9, label="V(t) of (60)")
            axs[0].semilogy(x["t"][x["premise"]], np.maximum(x["V"][x["premise"]], 1e-14), ".", ms=1.5,
                            label="‖e13‖ > b13(‖e_c‖)")
            axs[0].legend(fontsize=7)
            axs[0].set_title(tr[0].claim.statement, fontsize=8)
        if rho:
            x = rho[0].extra
            axs[1].semilogy(x["t"], x["rho"], lw=0.9, label="ρ(η(t))")
            axs[1].semilogy(x["t"], x["C"] * np.exp(-x["lambda"] * x["t"]), "--",
                            label=f"C e^(−λt), λ = {x['lambda']:.3g}")
            axs[1].legend(fontsize=7)
            axs[1].set_xlabel("t (s)")
        fig.tight_layout()
        return png_bytes(fig)


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def markdown(cr: CampaignResult) -> str:
    """report.md of a campaign: its settings and the guarantees, the claims with their details, the mutants and the
    kill rate, the gain map and the figures."""
    c = cr.campaign
    s = cr.summary()
    out = [f"# Verification campaign `{c.name}`", "",
           f"Generated by `nnstab verify {display_path(c.source)}`; do not edit by hand. {c.description}", "",
           f"Seed {c.seed}; {c.samples} samples per claim (1/50 of that for claims of 16 or more variables); "
           f"IPOPT from the sampling's worst point, the {c.starts} worst of another sample and 4 random points (at "
           f"most {MAX_ITER} iterations each; "
           f"a limited-memory Hessian from 16 variables on); at most {c.max_boxes} boxes per "
           f"certificate. Gains {c.gains}; Lemma 3 constants {c.constants}; slack {c.slack} on b_c, b_z.", "",
           "Guarantees: **sound** (a `holds` is a proof on the stated box: Arb interval branch and bound on the "
           "box, or on its faces once SymPy has proved the claim homogeneous, or Sylvester's criterion in rational "
           "arithmetic for a quadratic form; the technique is in parentheses), "
           "**statistical** (no violation among the samples), **falsification** (IPOPT found no counterexample "
           "that violates the claim by more than the noise floor δ = 1e-9·(the margin's scale), confirmed in Arb "
           "ball arithmetic; not a proof; its worst margin, rounded up to 4 digits, is over the start points and "
           "the end points where IPOPT converged that satisfy the premise; a counterexample is the most violating "
           "end point written with short coordinates), **trajectory** (one simulated run).", "",
           "Exit code of `nnstab verify`: 0 when every verdict is the expected one (`holds` for a claim without "
           "an expectation, `—`), 1 when a verdict contradicts its expectation or a claim without one fails, "
           "4 otherwise when a verdict is `undefined` (the claim is undefined at the point or on the sub-box named), "
           f"3 otherwise when a verdict is undecided. This run: {s['exit_code']}.", "",
           "## Claims", "",
           "| id | eq. | method | guarantee | verdict | expected | samples/boxes | violations | worst margin |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in cr.results:
        mark = "" if r.status == "ok" else " ⚠"
        method = r.method + (f" ({r.technique})" if r.technique else "")
        out.append(f"| `{r.claim.id}` | {', '.join(r.claim.equations)} | {method} | {r.guarantee} | "
                   f"**{r.verdict}**{mark} | {r.claim.expected or '—'} | {r.samples} | {r.violations} | "
                   f"{_fmt(r.worst_margin)} |")
    out += ["", "### Details", ""]
    seen = set()
    for r in cr.results:
        if r.claim.id not in seen:
            seen.add(r.claim.id)
            out += [f"**`{r.claim.id}`** — {r.claim.statement}"
                    + (f" ({'; '.join(r.claim.assumptions)})" if r.claim.assumptions else "")
                    + (f". {r.claim.note}" if r.claim.note else ""), ""]
            src = r.claim.source
            if src is not None and src.get("of") == fingerprint(r.claim):
                premise = src["premise"] if not isinstance(src["premise"], list) else " and ".join(src["premise"])
                out += [f"Stated as: margin `{src['margin']}`" + (f", premise `{premise}`" if premise else "")
                        + (", v ≠ 0" if r.claim.homogeneous is True else
                           f", ({', '.join(r.claim.homogeneous)}) ≠ 0" if r.claim.homogeneous else "") + ".", ""]
        ce = f" Counterexample: {json.dumps(r.to_json()['counterexample'])}." if r.counterexample else ""
        if r.undefined is not None:
            ce += f" Undefined at: {json.dumps(r.to_json()['undefined'])}."
        out += [f"- {r.method}: {r.detail}.{ce}"]
        if r is cr.results[-1] or cr.results[cr.results.index(r) + 1].claim.id != r.claim.id:
            out.append("")
    if cr.mutant_results:
        methods = ["sampling", "falsification", "certificate"]
        out += ["## Mutants (wrong claims the engine must reject)", "",
                "| mutant | statement | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
        by: dict[str, dict[str, MethodResult]] = {}
        for r in cr.mutant_results:
            by.setdefault(r.claim.id, {})[r.method] = r
        for mid, rs in by.items():
            cells = []
            for m in methods:
                r = rs.get(m)
                cells.append("—" if r is None else ("killed" if r.verdict == "fails" and r.counterexample
                                                    else f"**missed ({r.verdict})**"))
            out.append(f"| `{mid}` | {next(iter(rs.values())).claim.statement} | " + " | ".join(cells) + " |")
        out += ["", f"Kill rate: {s['mutants_killed']}/{s['mutant_methods']} method runs on mutants end in `fails` "
                f"with a counterexample. False alarms: {s['false_alarms']}/{s['true_claim_methods']} method runs "
                "on claims expected to hold end in `fails`.", ""]
    if cr.gain_map:
        gm = cr.gain_map
        f = gm["fractions"]
        (nx, ny) = gm["axes"]
        out += [f"## Gain map of `{gm['claim']}`", "", "![gain map](gain_map.png)", "",
                f"{gm['n']}×{gm['n']} cells over {nx} ∈ [{gm['x'][0]:g}, {gm['x'][1]:g}], {ny} ∈ [{gm['y'][0]:g}, "
                f"{gm['y'][1]:g}], an undecided cell split in four up to {gm['depth']} times: {len(gm['cells'])} "
                f"cells. Area certified {100 * f['certified']:.2f}%, refuted {100 * f['refuted']:.2f}%, undecided "
                f"{100 * f['undecided']:.2f}% (sound: a certified cell holds at every gain in it, a refuted one fails "
                "at every gain in it). Decided by "
                + ", ".join(f"{t} ({k} cells)" for t, k in gm["techniques"].items()) + "."
                + ("" if gm["expected"] is None else
                   f" Against the claim's condition `{gm['when']}`: {gm['contradicts']} decided cells contradict it; "
                   f"sampling at the cell centres agrees with it at {100 * gm['sampling_agrees']:.1f}% of them."),
                ""]
    out += ["## Figures", ""] + (["![V̇ plane](vdot_plane.png)", ""] if shows_vdot_plane(c) else []) \
        + ["![margins](margins.png)", ""]
    if _has_trajectories(cr):
        out += ["![trajectories](trajectories.png)", ""]
    return "\n".join(out)


def _has_trajectories(cr: CampaignResult) -> bool:
    return any(r.claim.id in TRAJECTORY_CLAIMS for r in cr.results)


def results_json(cr: CampaignResult) -> str:
    """results.json of a campaign: every method result of the claims and the mutants, the summary and the gain map."""
    data = {"campaign": cr.campaign.name, "results": [r.to_json() for r in cr.results],
            "mutants": [r.to_json() for r in cr.mutant_results], "summary": cr.summary(),
            "gain_map": cr.gain_map}
    return json.dumps(data, indent=2, ensure_ascii=False) + "\n"


def files(cr: CampaignResult) -> dict[str, str | bytes]:
    """The output set of a campaign in memory, name -> content: report.md, results.json and the figures
    (vdot_plane.png when :func:`shows_vdot_plane`, trajectories.png when it has trajectory claims, gain_map.png when
    it has a gain map)."""
    fig = cr.figures
    out = {"report.md": markdown(cr), "results.json": results_json(cr), "margins.png": margins_png(cr.results)}
    if shows_vdot_plane(cr.campaign):
        out["vdot_plane.png"] = fig.get("vdot_plane.png") or vdot_plane(cr.campaign)
    if _has_trajectories(cr):
        out["trajectories.png"] = fig.get("trajectories.png") or trajectory_png(cr.results)
    if cr.gain_map:
        out["gain_map.png"] = gain_map_png(cr.gain_map)
    return out
