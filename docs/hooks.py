"""MkDocs hooks: tables that come from the code (so the docs cannot drift from it)."""

from __future__ import annotations

import contextlib
import io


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


MARKERS = {"<!-- nnstab:params -->": _params_table, "<!-- nnstab:cli-help -->": _cli_help}


def on_page_markdown(markdown: str, **kwargs) -> str:
    for marker, make in MARKERS.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
