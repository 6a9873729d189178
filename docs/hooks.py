"""MkDocs hooks: pages that come from the code and from the committed reports (so the docs cannot drift)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _params_table() -> str:
    from nnstab_sym.simulation.closed_loop import params_spec
    from nnstab_sym.simulation.design import section_of

    rows = ["| index | name | design key | default | must be > 0 | meaning |", "|---|---|---|---|---|---|"]
    for i, p in enumerate(params_spec()):
        try:
            key = f"`{section_of(p.name)}`"
        except KeyError:
            key = "set by `controllers`"
        rows.append(f"| {i} | `{p.name}` | {key} | {p.default:g} | {'yes' if p.positive else ''} | {p.doc} |")
    return "\n".join(rows)


def limit_rows() -> list[tuple[str, str, str]]:
    """(field, default, what it bounds) of every field of ``nnstab_sym.limits.Limits``, its text the field's own
    docstring in limits.py (read with ``ast``: attribute docstrings are not kept at run time)."""
    import ast
    import dataclasses

    from nnstab_sym import limits

    tree = ast.parse((ROOT / "nnstab_sym" / "limits.py").read_text(encoding="utf-8"))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Limits")
    docs: dict[str, str] = {}
    for a, b in zip(cls.body, cls.body[1:], strict=False):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = " ".join(str(b.value.value).split())
    defaults = limits.Limits()
    return [(f.name, f"{getattr(defaults, f.name)!r}", docs.get(f.name, "")) for f in dataclasses.fields(defaults)]


def _limits_table() -> str:
    from nnstab_sym.model import expressions, references
    from nnstab_sym.verification import claim_language

    rows = ["| limit | default | what it bounds |", "|---|---|---|"]
    rows += [f"| `{name}` | {value} | {text.replace('|', '/')} |" for name, value, text in limit_rows()]
    rows += ["", "Expressions (design references, platform files, the claim language; "
             "`nnstab_sym/model/expressions.py`, not lifted by `--allow-long`):", "",
             "| bound | value |", "|---|---|",
             f"| characters of one expression | {expressions.MAX_LENGTH} |",
             f"| nodes of one expression | {expressions.MAX_NODES} |",
             f"| numeric exponent, and a tower's exponents multiplied as a whole | ±{expressions.MAX_POWER} |",
             f"| decimal digits of an exact number (numerator or denominator) | {expressions.MAX_DIGITS} |",
             f"| digits of an exact number under a root | {expressions.MAX_ROOT_DIGITS} |",
             f"| scalar variables and matrix entries of one claim | {claim_language.MAX_ENTRIES} |",
             f"| waypoints of a reference | {references.WAYPOINTS_MIN} to {references.WAYPOINTS_MAX} |"]
    return "\n".join(rows)


def curve_kind_rows() -> list[tuple[str, str, str]]:
    """(kind, its keys with unit and default, the curve) of every registered curve kind
    (``nnstab_sym.model.references.KINDS``)."""
    from nnstab_sym.model import references

    rows = []
    for name, kind in references.KINDS.items():
        keys = []
        for key, k in kind.keys.items():
            bits = [b for b in (k.unit, "required" if k.required else "",
                                "" if k.default is None else f"default {_shown(k.default)}",
                                "> 0" if k.positive else "") if b]
            keys.append(f"`{key}` ({', '.join(bits)}): {k.doc}" if bits else f"`{key}`: {k.doc}")
        rows.append((name, "; ".join(keys), kind.doc))
    return rows


def _shown(v: object) -> str:
    """A default as a file writes it: 1 not 1.0, false not False."""
    return str(v).lower() if isinstance(v, bool) else f"{v:g}" if isinstance(v, float) else str(v)


def _curve_kinds_table() -> str:
    rows = ["| `kind` | keys | the curve |", "|---|---|---|"]
    rows += [f"| `{name}` | {keys} | {doc} |" for name, keys, doc in curve_kind_rows()]
    return "\n".join(rows)


def _curve_kind_names() -> str:
    from nnstab_sym.model import references

    return ", ".join(f"`{k}`" for k in references.KINDS)


def _function_names() -> str:
    from nnstab_sym.model import function_table

    return " ".join(f"`{name}`" for name in function_table.RECORDS)


def _functions_table() -> str:
    """Every function of the expression language from its record (``nnstab_sym.model.function_table``)."""
    from nnstab_sym.model import function_table

    rows = ["| function | what | defined for | smooth | rules |", "|---|---|---|---|---|"]
    for r in function_table.RECORDS.values():
        rules = "through its SymPy form" if r.head is None else "SymPy, CasADi (→ C), Arb, NumPy, doubles"
        rows.append(f"| `{r.call()}` | {r.doc} | {r.domain} | {'yes' if r.smooth else 'no'} | {rules} |")
    return "\n".join(rows)


def _function_domains() -> str:
    from nnstab_sym.model import function_table

    rows = ["| function | defined for |", "|---|---|"]
    rows += [f"| `{f}` | {where} |" for f, where in function_table.domain_rows()]
    return "\n".join(rows)


def _controllers() -> str:
    """The controllers of ``nnstab_sym.simulation.closed_loop.CONTROLLERS``, each with what it is."""
    from nnstab_sym.simulation.closed_loop import CONTROLLERS

    return ", ".join(f"`{c.name}` ({c.doc})" for c in CONTROLLERS.values())


def _cli_help() -> str:
    from nnstab_sym.cli import build_parser

    parser = build_parser()
    out = []
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            p.print_help()
        out += [f"## `nnstab {name}`", "", "```text", buf.getvalue().rstrip(), "```", ""]
    return "\n".join(out)


# The committed reports on the findings page: (section heading, what it holds, glob under the repository).
REPORT_GROUPS = (
    ("Derivations and the audit", "`nnstab derive`: one report per built-in platform.",
     "verify/derivation/*/report.md"),
    ("Verification campaigns", "`nnstab verify`: the paper's claims and the tasks' Lyapunov claims.",
     "verify/campaigns/*/report.md"),
    ("Theorem 1 in numbers", "`nnstab theorem`: every constant of Theorem 1 for a design.",
     "verify/theorem1/*/report.md"),
    ("Simulations", "`nnstab simulate`: every controller of a design on the same plant.",
     "verify/designs/*/report.md"),
    ("Studies", "`nnstab study`: fleets of runs.", "verify/studies/*/report.md"),
    ("The generated C", "`nnstab codegen`: the generated functions.", "generated/REPORT.md"),
    ("Speed", "`nnstab bench`: measurements on one machine, dated.", "verify/bench/bench.md"),
)

_HEADING = re.compile(r"^(#{1,6})(\s+.*)$")
_IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)[^)]*\)")
_LINK = re.compile(r"\[([^\]]*)\]\(([^)\s]+)[^)]*\)")
_PROTECTED = re.compile(r"(`+[^`]*`+|\$[^$\n]+\$)")  # code spans and inline math are left as they are
_TAG_LIKE = re.compile(r"<(?=[A-Za-z/!?])")
_ABSOLUTE = ("http://", "https://", "mailto:", "#")


def report_files() -> list[tuple[str, str, list[Path]]]:
    """The findings page's groups with their committed reports, in the order they appear."""
    return [(title, what, sorted(ROOT.glob(pattern))) for title, what, pattern in REPORT_GROUPS]


def _rewrite_text(text: str, folder: str) -> str:
    """Outside code spans and math: images and relative links as the repository path they name, and `<`
    that would open an HTML tag escaped (a report is Markdown for a reader of the repository, not HTML)."""
    out = []
    for i, part in enumerate(_PROTECTED.split(text)):
        if i % 2 == 0:
            def image(m: re.Match) -> str:
                target = m.group(2)
                if target.startswith(_ABSOLUTE):
                    return m.group(0)
                return f"*Figure ({m.group(1)}): `{folder}/{target}`*"

            def link(m: re.Match) -> str:
                target = m.group(2)
                if target.startswith(_ABSOLUTE):
                    return m.group(0)
                return f"{m.group(1)} (`{folder}/{target}`)"

            part = _LINK.sub(link, _IMAGE.sub(image, part))
            part = _TAG_LIKE.sub("&lt;", part)
        out.append(part)
    return "".join(out)


def include_report(path: Path, shift: int = 2) -> str:
    """One committed report as part of the findings page: headings demoted by `shift` levels (at most h6),
    images and relative links rewritten (they point into the report's folder, not into the docs)."""
    folder = path.parent.relative_to(ROOT).as_posix()
    out: list[str] = []
    fence = math = False
    for line in path.read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if stripped.startswith(("```", "~~~")):
            fence = not fence
        elif not fence and stripped == "$$":
            math = not math
        elif not fence and not math:
            m = _HEADING.match(line)
            if m:
                line = "#" * min(6, len(m.group(1)) + shift) + _rewrite_text(m.group(2), folder)
            else:
                line = _rewrite_text(line, folder)
        out.append(line)
    return "\n".join(out)


def first_heading(path: Path) -> str:
    """A report's first heading, without its marks."""
    for line in path.read_text(encoding="utf-8").splitlines():
        m = _HEADING.match(line)
        if m:
            return m.group(2).strip()
    raise ValueError(f"{path}: no heading")


def _findings() -> str:
    out = []
    for title, what, paths in report_files():
        out += [f"## {title}", "", what, ""]
        for path in paths:
            rel = path.relative_to(ROOT).as_posix()
            out += [include_report(path), "", f"*Included from the committed `{rel}`.*", ""]
    return "\n".join(out)


def _kinematic_bound() -> str:
    """The certified numbers of `nnstab kinematic-bound`, from its committed results.json."""
    import json

    data = json.loads((ROOT / "verify/theorem1/kinematic-bound/results.json").read_text(encoding="utf-8"))
    rows = ["| ē | certified ‖e_p‖ | certified sup e2 | simulated worst ‖e_p‖ | ratio |", "|---|---|---|---|---|"]
    for r in data["rows"]:
        if r["verdict"] == "holds":
            rows.append(f"| {r['ebar']:.4g} | {r['certified']['e_p']:.4g} | {r['certified']['e2']:.4g} | "
                        f"{r['simulated']['e_p']:.4g} | {r['ratio']['e_p']:.3g} |")
        else:
            rows.append(f"| {r['ebar']:.4g} | {r['verdict']} | | {r['simulated']['e_p']:.4g} | |")
    out = ["From the committed `verify/theorem1/kinematic-bound/results.json` (every row `sound`, α = "
           f"{data['rows'][0].get('alpha', '—')}):", "", *rows]
    c = data.get("closure")
    if c:
        close = [r for r in c["rows"] if r["closes_zero_weights"]]
        head = f"Whole loop: b_c ≤ E_c = {c['E_c']:g} and within {c['target_ratio']:g}× of the simulated ‖e_c‖ "
        k = close[0] if close else None  # the first K4 where the Z = 0 family closes
        out += ["", head + (f"first at K4 = {k['K4']:g} with ideal weights Z = 0 (b_c = {k['b_c_zero_weights']:.4g}"
                   f", simulated {close[0]['simulated_max_ec']:.4g}); with the fitted weights b_c ≥ "
                   f"{close[0]['b_c_fitted_min_over_kappa']:.4g} there, for every κ." if close
                   else "nowhere on the ladder.")]
    return "\n".join(out)



def _theorem1_gaps() -> str:
    """The numbers of the Theorem 1 section of the findings page, read from the committed reports."""
    import json

    th = {n: json.loads((ROOT / "verify" / "theorem1" / n / "results.json").read_text())
          for n in ("paper-smooth", "paper-smooth-switch")}
    audit = {c["id"]: c for c in json.loads((ROOT / "verify" / "derivation" / "diffdrive" /
                                             "derivation.json").read_text())}
    rows = ["| audit claim | verdict | evidence |", "|---|---|---|"]
    e2 = audit["t1.gap-e2"]["counterexample"]
    ev = {"t1.gap-e2": f"V̇ = 0 on the e2 axis; kinematic run, ‖e_c‖ = 0.05 rotating: e2 = {e2['e2_off_half']:g} "
                       f"then {e2['e2_off_end']:g} with v_r ≡ 0 (b13 = {e2['b13_at_input']:g}); e2 within ± "
                       f"{e2['e2_on_max_second_half']:g} with v_r = sin t",
          "t1.gap-switch": "ν_c jumps by (1, 0) at ‖e_p‖ = ε, t = π/2",
          "t1.smooth-switch": "g and ∂g/∂‖e_p‖ continuous at ‖e_p‖ = ε − w and ε",
          "t1.eq51-robust": f"margin {audit['t1.eq51-robust']['residual']:g} at Ẑ = 0",
          "t1.eq51-valid": "margin K_z·s·‖e_c‖² ≥ 0 in the slack"}
    for cid, text in ev.items():
        c = audit[cid]
        rows.append(f"| `{cid}` | {c['verdict']}{' (' + c['kind'] + ')' if c['kind'] else ''} | {text} |")
    rows += ["", "| design | b_c (56) | √(λmax/λmin)·b_c | ‖e_c‖ ultimate | separate norms | scaled inputs | "
             "scaled, separate | switches of g | max ‖Δν_c‖ at a switch / elsewhere |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n, d in th.items():
        b, alt, j = d["bounds"], [a["b_c"] for a in d["beside"]["rows"]], d["run"]["jumps"]
        at = "—" if j["max_jump_nuc_at_switch"] is None else f"{j['max_jump_nuc_at_switch']:.4g}"
        rows.append(f"| {n} | {b['b_c']['value']:.4g} | {b['√(λmax/λmin)·b_c']['value']:.4g} | "
                    f"{b['‖e_c‖ ultimate']['value']:.4g} | {alt[1]:.4g} | {alt[2]:.4g} | {alt[3]:.4g} | "
                    f"{j['switches']} | {at} / {j['max_jump_nuc_elsewhere']:.4g} |")
    return "\n".join(rows)


def _input_scale() -> str:
    """paper-smooth against paper-smooth-scaled (controller.input_scale): the NN runs' metrics and the b_c of
    paper-smooth's Theorem 1 report for the unscaled net and for the net on x/h, read from the committed reports."""
    import json

    d = ROOT / "verify" / "designs"
    runs = {n: json.loads((d / n / "metrics.json").read_text())["controllers"]["nn"]
            for n in ("paper-smooth", "paper-smooth-scaled")}
    beside = json.loads((ROOT / "verify" / "theorem1" / "paper-smooth" / "results.json").read_text())["beside"]
    bc = {r["label"]: r for r in beside["rows"]}
    one, sc = bc["paper's inputs, one Z_M"], bc["inputs scaled to U_x, one Z_M"]
    rows = ["| design | NN input | b_c (56) | ε_N | Z_M | entered ‖e_p‖ ≤ ε at | stays in from | final ‖e_p‖ | "
            "max ‖Ẑ‖_F | RMS ‖e_c‖ | max \\|τ\\| |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    h = "x/h, h = [" + ", ".join(f"{v:g}" for v in beside["input_scale"]) + "]"
    for (n, m), (inp, r) in zip(runs.items(), (("x (the paper's)", one), (h, sc)), strict=True):
        rows.append(f"| `{n}` | {inp} | {r['b_c']:.4g} | {r['eps_N']:.4g} | {r['Z_M']:.4g} | "
                    f"{m['time_enter_eps_ball']:g} s | {m['time_stays_in_eps_ball']:g} s | {m['final_ep_norm']:.3g} | "
                    f"{m['max_Z_norm']:.3g} | {m['rms_ec_norm']:.3g} | {m['max_abs_tau']:.3g} |")
    return "\n".join(rows)


MARKERS = {"<!-- nnstab:params -->": _params_table, "<!-- nnstab:cli-help -->": _cli_help,
           "<!-- nnstab:limits -->": _limits_table, "<!-- nnstab:curve-kinds -->": _curve_kinds_table,
           "<!-- nnstab:curve-kind-names -->": _curve_kind_names, "<!-- nnstab:functions -->": _functions_table,
           "<!-- nnstab:controllers -->": _controllers, "<!-- nnstab:function-names -->": _function_names,
           "<!-- nnstab:function-domains -->": _function_domains,
           "<!-- nnstab:findings -->": _findings, "<!-- nnstab:kinematic-bound -->": _kinematic_bound,
           "<!-- nnstab:theorem1-gaps -->": _theorem1_gaps, "<!-- nnstab:input-scale -->": _input_scale}


def on_page_markdown(markdown: str, **kwargs) -> str:
    for marker, make in MARKERS.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown


def on_page_content(html: str, page, **kwargs) -> str:
    """The findings page's table of contents lists the groups and the reports, not every report's sections
    (those keep their headings and permalinks on the page)."""
    if page.file.src_uri == "findings.md":
        def prune(links) -> None:
            for link in links:
                if link.level >= 3:
                    link.children = []
                else:
                    prune(link.children)

        prune(page.toc)
    return html
