"""Render audit results as Markdown (LaTeX that renders on a code host) and JSON."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Sequence

import sympy as sp

from .claims import Kind, Result, Verdict, latex

SEED = "../shared/seed/000_af63363f67c0feb2.txt"  # the text transcription the printed forms come from
KIND_SECTIONS = ((Kind.MATHEMATICS, "Errors in the mathematics"),
                 (Kind.NOTATION, "Differences of notation (possibly the transcription's)"),
                 (Kind.MINOR, "Minor"))


def _cell(tex: str | None) -> str:
    if not tex:
        return "—"
    tex = tex.replace("|", r"\vert ").replace("\n", " ")
    return tex if tex.startswith("$") else f"${tex}$"


def _display(name: str, obj) -> str:
    return f"**{name}**\n\n$$\n{latex(obj) if not isinstance(obj, str) else obj}\n$$\n"


def summary_counts(results: Sequence[Result]) -> Counter:
    """How many results have each verdict."""
    return Counter(str(r.verdict) for r in results)


def results_json(results: Sequence[Result]) -> str:
    """The results as the committed ``derivation.json`` (one object per claim)."""
    return json.dumps([r.to_json() for r in results], indent=2, ensure_ascii=False) + "\n"


def claims_table(results: Sequence[Result]) -> list[str]:
    """The Markdown table of claims: id, equations, verdict (with kind), method."""
    lines = ["| id | eq. | statement | verdict | expected | method | residual |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        c = r.claim
        res = "—" if r.residual is None else f"{r.residual:.3g}"
        mark = "" if r.as_expected else " ⚠"
        got = f"**{r.verdict}**" + (f" ({r.kind})" if r.kind else "") + (" (as stated/read)" if r.holds_under else "")
        want = f"{c.expected}" + (f" ({r.expected_kind})" if r.expected_kind else "")
        lines.append(f"| `{c.id}` | {', '.join(c.equations)} | {c.statement.replace('|', '∣')} | "
                     f"{got}{mark} | {want} | {r.method} | {res} |")
    return lines


def claim_details(results: Iterable[Result]) -> list[str]:
    """Per claim: statement, printed and derived forms (LaTeX), residual, correction, counterexample."""
    out: list[str] = []
    for r in results:
        c = r.claim
        out += [f"### `{c.id}` — ({', '.join(c.equations)}) {c.statement}", ""]
        if r.printed is not None or r.derived is not None:
            out += ["| printed | derived |", "|---|---|", f"| {_cell(r.printed)} | {_cell(r.derived)} |", ""]
        verdict = f"Verdict: **{r.verdict}**" + (f", kind **{r.kind}**" if r.kind else "") + f" (method: {r.method}"
        verdict += f", residual {r.residual:.3g})" if r.residual is not None else ")"
        want = f"{c.expected}" + (f", {r.expected_kind}" if r.expected_kind else "")
        out.append("- " + verdict + ("" if r.as_expected else f" — expected **{want}**"))
        if r.holds_under:
            out.append(f"- Holds under: {r.holds_under}")
        if r.undefined:
            out.append("- Undefined in the text: " + ", ".join(f"${u}$" for u in r.undefined))
        if c.assumptions:
            out.append(f"- Assumptions: {', '.join(c.assumptions)}.")
        if r.detail:
            out.append(f"- Detail: {r.detail}")
        if r.correction:
            label = ("Reading that makes it hold" if r.kind in (Kind.NOTATION, Kind.MINOR)
                     else "Smallest correction found")
            out.append(f"- {label}: {r.correction}")
        if r.counterexample:
            ce = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                           for k, v in r.counterexample.items())
            out.append(f"- Counterexample: {ce}")
        out.append("")
    return out


def findings(results: Sequence[Result]) -> list[str]:
    """The audit of the printed text, by kind (empty when no claim compares a printed form)."""
    paper = [r for r in results if r.claim.printed or (r.claim.group != "structural" and r.kind)]
    if not any(r.claim.printed for r in paper):
        return []
    out = ["## What the audit finds in the printed text", "",
           f"The printed forms are those of the text transcription `{SEED}` of the typeset paper; a "
           "transcription can lose or swap marks (dots, hats, tildes, primes) and misread glyphs, so "
           "a difference a reading of the marks removes is listed as notation, not as an error.", "",
           "The policy for lost marks: a lost dot, prime, hat or tilde that leaves a symbol the text defines "
           "nowhere, or whose reading restores what the text derives elsewhere, is the transcription's, not the "
           "authors' error (notation); a lost sign, or a changed mark between two symbols the text defines "
           "(Z̃ and Ẑ), that changes the mathematics is flagged as mathematics with \"printed as …; transcription "
           "or author — undecidable from the text\". A shorthand of the text (§4's diag{10, 10} for 10·I) is "
           "notation.", ""]

    def line(r: Result, what: str | None) -> str:
        c = r.claim
        return f"- `{c.id}` ({', '.join(c.equations)}) {c.statement}" + (f": {what}" if what else "")

    for kind, title in KIND_SECTIONS:
        rs = [r for r in paper if r.kind == kind]
        out += [f"### {title}", ""]
        out += [line(r, r.correction or (r.detail if r.verdict == Verdict.FAILS else None)) for r in rs] or ["none"]
        out.append("")
    under = [r for r in paper if r.verdict == Verdict.HOLDS and r.holds_under]
    out += ["### Holds under a stated convention or the transcription's reading", ""]
    out += [line(r, r.holds_under) for r in under] or ["none"]
    out.append("")
    undefined = [r for r in paper if r.undefined]
    out += ["### Symbols printed but defined nowhere in the text", ""]
    out += [line(r, ", ".join(f"${u}$" for u in r.undefined)) for r in undefined] or ["none"]
    return out + [""]


def derivation_markdown(model, results: Sequence[Result], extra_sections: Sequence[tuple[str, list]] = ()) -> str:
    """The derivation report of a platform: the derived matrices, the claims table and details, and extra sections."""
    p = model.platform
    counts = summary_counts(results)
    out = [
        f"# Derivation report: `{p.name}`",
        "",
        f"Generated by `nnstab derive --platform {p.name}`; do not edit by hand. {p.title}.",
        "",
        p.notes,
        "",
        "## Declaration (data)",
        "",
        _display("Coordinates q", sp.Matrix(p.q).T),
        _display("Kinetic energy T", p.kinetic_energy),
        _display("Constraints A(q) (rows; A q̇ = 0)", p.A if p.A.rows else r"\text{none (}m = 0\text{)}"),
        _display("Input map B(q) (columns: " + ", ".join(f"${sp.latex(s)}$" for s in p.tau) + ")", p.B),
        *([] if p.nu_def is None else [_display(
            "Reduced velocities ν (defined in q̇: " + ", ".join(f"${sp.latex(s)}$" for s in p.nu) + ")", p.nu_def)]),
        # the platform's stated tracking law (a file's, or a built-in's declaration)
        *([_display("Tracking law ν_c (stated; in the NN loop a platform parameter p in it is the controller's "
                    "nominal p_n)", sp.latex(p.tracking_law))] if p.tracking_law is not None else []),
        *([f"**Domain of the claims** (`ranges`): {p.domain_text()}. Every structural claim below, and the "
           "realness and rank checks of the declaration, are stated and checked there; outside it nothing is "
           "claimed (a simulation that leaves it says so).", ""] if p.ranges else []),
        "## Derived (Euler–Lagrange, Christoffel symbols, null space)",
        "",
        _display("M(q) = ∂²T/∂q̇²", model.M),
        _display("V_m(q, q̇)", model.Vm),
        _display("S(q) " + ("(derived in the basis of ν: [A; Φ] S = [0; I])" if model.S_derived
                            else "(declared, checked against A" + (" and Φ S = I)" if p.nu_def is not None else ")"))
                 + ", ν = " + ", ".join(f"${sp.latex(s)}$" for s in p.nu), model.S),
        f"**Rank of A**: {model.rank_drops.line()}.",
        "",
        _display("M̄ = SᵀMS", model.Mbar),
        _display("V̄_m = Sᵀ(MṠ + V_mS)", model.Vbar),
        _display("B̄ = SᵀB", model.Bbar),
        _display("F̄ = SᵀF(Sν)", model.Fbar),
        _display("τ̄_d = Sᵀτ_d", model.taud_bar),
    ]
    for title, items in extra_sections:
        out += [f"## {title}", ""]
        for name, obj in items:
            out.append(_display(name, obj))
    out += ["## Summary", "", "| verdict | claims |", "|---|---|"]
    out += [f"| {v} | {counts[v]} |" for v in sorted(counts)]
    unexpected = [r.claim.id for r in results if not r.as_expected]
    out += ["", f"Claims whose verdict differs from the expected one: {', '.join(unexpected) or 'none'}.", ""]
    out += findings(results)
    groups: dict[str, list[Result]] = {}
    for r in results:
        groups.setdefault(r.claim.group, []).append(r)
    for g, rs in groups.items():
        out += [f"## Claims: {g}", ""] + claims_table(rs) + [""] + claim_details(rs)
    return "\n".join(out).rstrip() + "\n"


def summary_lines(name: str, results: Sequence[Result]) -> list[str]:
    """The lines ``nnstab derive`` prints for a platform: counts by verdict and the unexpected ones."""
    counts = summary_counts(results)
    bad = [r for r in results if not r.as_expected]
    head = f"{name}: {len(results)} claims — " + ", ".join(f"{v} {counts[v]}" for v in sorted(counts))
    lines = [head]
    lines += [f"  ! {r.claim.id}: {r.verdict}" + (f" ({r.kind})" if r.kind else "")
              + f" (expected {r.claim.expected}" + (f", {r.expected_kind})" if r.expected_kind else ")") for r in bad]
    return lines
