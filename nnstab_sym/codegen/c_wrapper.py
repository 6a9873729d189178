"""The parts of the C wrapper (``nnstab.h``, ``nnstab.c``, ``nnstab_scenario.h``) every C target fills in the same
way: the parameters' ranges and their bit masks, the comment lines listing them, the ``nnstab_params`` struct's
fields, the work-array sizes and the constant arrays of a scenario header."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import casadi as ca

from ..errors import UsageError
from . import templates

#: what each range means in the C API, as the header's comment says it
RANGES = (("positive", "> 0"), ("nonneg", ">= 0"), ("finite", "any finite value"))


def param_range(p: Any) -> str:
    """A parameter's valid range in the C API beyond finiteness.

    Parameters
    ----------
    p : Param
        The closed-loop parameter (its ``name`` and ``positive``).

    Returns
    -------
    str
        ``nonneg`` for eps (>= 0: its 0 never switches g off), ``positive`` (> 0) where the design's checks require
        it, else ``finite``; the checks' cap on the size of a design's values is not the C's.
    """
    return "nonneg" if p.name == "eps" else "positive" if p.positive else "finite"


def range_masks(params: Sequence[Any]) -> tuple[str, str]:
    """NNSTAB_P[C]_POSITIVE and _NONNEG: bit i set when parameter i must be > 0 (>= 0).

    Parameters
    ----------
    params : sequence of Param
        The parameters in the order of the C vector.

    Returns
    -------
    tuple of str
        The two masks as 64-bit hexadecimal C literals.
    """
    if len(params) > 64:
        raise UsageError("more than 64 parameters: the C API's range masks are 64-bit")
    return tuple(f"0x{sum(1 << i for i, p in enumerate(params) if param_range(p) == kind):016x}"
                 for kind in ("positive", "nonneg"))


def wrapped(words: Iterable[str], head: str, indent: str, width: int = 104) -> list[str]:
    """Comment lines: `head` then the words, comma separated, a new line (starting with `indent`) before `width`."""
    out, line = [], head
    for w in words:
        if len(line) + len(w) + 2 > width:
            out.append(line + ",")
            line = indent + w
        else:
            line += (" " if line.endswith(":") else ", ") + w
    return out + [line]


def range_lines(params: Sequence[Any]) -> str:
    """The header's comment lines listing the parameters by range (> 0, >= 0, any finite value)."""
    out = []
    for kind, what in RANGES:
        out += wrapped([p.name for p in params if param_range(p) == kind], f" *                     {what}:",
                       " *                       ")
    return "\n".join(out)


def param_fields(params: Sequence[Any]) -> str:
    """The fields of the ``nnstab_params`` struct, one per parameter with its index in p, meaning and unit."""
    width = max(len(p.name) for p in params)
    return "\n".join(f"  double {q.name};{' ' * (width - len(q.name))}  /* p[{i}]: {templates.c_comment(q.doc)}"
                     + (f" [{q.unit}]" if q.unit else "") + " */" for i, q in enumerate(params))


def header_parts(params: Sequence[Any], controller_params: Sequence[Any]) -> dict[str, str]:
    """The pieces of ``nnstab.h`` every target shares: the range masks of p and of the controller's p with the
    return codes (``templates/range_masks.h``), and the ``nnstab_params`` struct with its functions' prototypes
    (``templates/params_struct.h``).

    Parameters
    ----------
    params : sequence of Param
        The closed-loop parameters, in the order of p.
    controller_params : sequence of Param
        The controller's parameters, in the order of its p.

    Returns
    -------
    dict of str to str
        The placeholders ``range_masks`` and ``params_struct`` of the header templates, filled.
    """
    (p_pos, p_nonneg), (pc_pos, pc_nonneg) = range_masks(params), range_masks(controller_params)
    return {"range_masks": templates.fragment("range_masks.h", mask_p_positive=p_pos, mask_p_nonneg=p_nonneg,
                                              mask_pc_positive=pc_pos, mask_pc_nonneg=pc_nonneg),
            "params_struct": templates.fragment("params_struct.h", param_fields=param_fields(params))}


def params_functions(defaults: Sequence[tuple[str, float]], controller_names: Sequence[str]) -> str:
    """``nnstab_params_default``, ``nnstab_params_p`` and ``nnstab_params_pc`` (``templates/params_functions.c``).

    Parameters
    ----------
    defaults : sequence of (str, float)
        Each closed-loop parameter's name and default, in the order of p.
    controller_names : sequence of str
        The controller's parameters, in the order of its p.

    Returns
    -------
    str
        The three functions' C.
    """
    return templates.fragment(
        "params_functions.c", param_defaults="\n".join(f"  P->{n} = {v!r};" for n, v in defaults),
        param_to_p="\n".join(f"  p[{i}] = P->{n};" for i, (n, _v) in enumerate(defaults)),
        param_to_pc="\n".join(f"  pc[{i}] = P->{n};" for i, n in enumerate(controller_names)))


def work_sizes(funcs: Iterable[ca.Function]) -> dict[str, int]:
    """The largest arg, res, iw and w work-array sizes over the generated functions (the wrapper's static arrays)."""
    funcs = list(funcs)
    return {k: max(int(getattr(f, f"sz_{k}")()) for f in funcs) for k in ("arg", "res", "iw", "w")}


def c_array(name: str, values: Iterable[float]) -> str:
    """A ``static const double`` array of the values to 17 significant digits, six per line."""
    values = list(values)
    body = ",\n  ".join(", ".join(f"{v:.17g}" for v in values[i:i + 6]) for i in range(0, len(values), 6))
    return f"static const double {name}[{len(values)}] = {{\n  {body}\n}};\n"
