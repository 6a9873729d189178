"""The C and build-file templates in ``templates/`` and the one function that fills them.

Placeholders are ``@{name}`` (``@@`` is a literal ``@``): C, Make and CMake use ``$``, ``{}``
and a bare ``@`` (``$@``, ``@mkdir``) of their own, which pass through unchanged.
"""

from __future__ import annotations

import string
from importlib import resources


class CTemplate(string.Template):
    """`string.Template` with ``@{name}`` placeholders only."""

    delimiter = "@"
    pattern = r"""@(?:(?P<escaped>@)|\{(?P<braced>[a-z_][a-z0-9_]*)\}|(?P<named>(?!))|(?P<invalid>(?!)))"""


def source(name: str) -> str:
    """The text of template `name` (a file in ``nnstab_sym/codegen/templates/``)."""
    return resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")


def fragment(name: str, **values: object) -> str:
    """A piece of C shared by several templates (``templates/<name>``), to fill a placeholder with: its text, its
    own placeholders filled with `values` (as :func:`render` fills them), without the final newline (the
    placeholder's line has its own)."""
    return render(name, **values).rstrip("\n")


def placeholders(name: str) -> set[str]:
    """The placeholder names that template `name` uses."""
    return {m.group("braced") for m in CTemplate.pattern.finditer(source(name)) if m.group("braced")}


def render(name: str, **values: object) -> str:
    """Template `name` with every placeholder filled; a missing or an unused value is an error."""
    used = placeholders(name)
    if used != set(values):
        raise KeyError(f"template {name}: missing {sorted(used - set(values))}, unused {sorted(set(values) - used)}")
    return CTemplate(source(name)).substitute({k: str(v) for k, v in values.items()})


def c_comment(text: str) -> str:
    """Text to put inside a C comment: no comment delimiters (a design's name or a parameter's description may
    hold ``*/``)."""
    return text.replace("*/", "* /").replace("/*", "/ *")
