"""`nnstab codegen`: C for the closed-loop step, the controller and the kinematic laws.

Declarative: each generated function is a Spec (name, builder, doc); the builders take the
very CasADi functions that simulation and verification use, lowered once from SymPy.  The
backend is CasADi's CodeGenerator, plus one deterministic post-pass that marks unused
parameters (`(void)iw;` …), a known CasADi limitation (casadi#1875, #2014) that otherwise
breaks `-Wextra -Werror`.  A thin wrapper (nnstab.h/.c) gives a fixed-size, allocation-free
API that refuses non-finite inputs (1), out-of-range arguments (3) and unknown laws (4), and
leaves every output untouched unless it returns 0; its checks read bits, so they survive
-ffast-math.  The parameter ranges it enforces are the scenario parser's (`param_range`).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import sympy as sp

from ..errors import UsageError
from ..model import control_laws as cl
from ..model import error_model as em
from ..model import lowering
from ..model.kinematics import pose
from ..model.staging import Stages
from ..model.symbols import e1, e2, e3, k1, k2, k3, omega, t, v_r, vdot_r, vL, x_r
from ..paths import display_path
from ..simulation.closed_loop import PAPER_LAWS, build, kinematic_law, params_spec, switches
from ..simulation.integrate import compiled, initial_state, param_vector
from ..simulation.scenario import Design
from . import design_c, templates
from .c_files import casadi_sources, cmakelists, makefile, report
from .spec import Spec, extra_specs

PREFIX = "nnstab_"
LAWS = PAPER_LAWS


def _renamed(f: ca.Function, name: str) -> ca.Function:
    return ca.Function(name, f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())


CONTROLLER_MODE = switches("nn")


@cache
def controller_params(law: str = "smooth") -> tuple[sp.Symbol, ...]:
    """The parameters the NN controller uses under either law (one vector for both; a law
    ignores what it does not use); no plant parameter may remain."""
    m = build(law)
    used = set().union(*[st.explicit(e).free_symbols for lw in LAWS for exprs, st in [_controller_exprs(lw)]
                         for e in exprs])
    used &= set(m.params)
    plant = {s for s in used if str(s) in {"m", "I", "R", "r", "d", "fv_1", "fv_2", "fc_1", "fc_2", "v_s",
                                           "dist_1", "dist_2", "dist_w"}}
    if plant:
        raise RuntimeError(f"the controller depends on plant parameters {sorted(map(str, plant))}")
    return tuple(s for s in m.params if s in used)


@cache
def _controller_exprs(law: str, n_hidden: int = 10) -> tuple[tuple[sp.Matrix, ...], Stages]:
    """τ, ẋ_r, Ŵ̇, V̂̇ of the closed loop in the NN mode, and its stages in that mode."""
    m = build(law, n_hidden)
    sub = {s: v for s in m.params for n, v in CONTROLLER_MODE.items() if str(s) == n}
    nh = m.n_hidden
    rhs = m.rhs.xreplace(sub)
    tau = m.outputs["tau"].xreplace(sub)
    return (tau, rhs[5:6, :], rhs[6:6 + 2 * (nh + 1), :], rhs[6 + 2 * (nh + 1):, :]), m.stages.specialised(sub)


def controller(law: str, n_hidden: int = 10) -> ca.Function:
    """One controller period: τ from the measured state, and an explicit Euler update of
    x_r (23b) and of Ŵ, V̂ (43) over the period dt, for N_h = `n_hidden` hidden neurons."""
    m = build(law, n_hidden)
    nh = m.n_hidden
    (tau, xr_dot, W_dot, V_dot), stages = _controller_exprs(law, n_hidden)
    st = m.state
    dt = sp.Symbol("dt", positive=True)
    W, V = st[6:6 + 2 * (nh + 1)], st[6 + 2 * (nh + 1):]
    outs = [("tau", tau), ("x_r_next", sp.Matrix([x_r]) + dt * xr_dot),
            ("W_next", sp.Matrix(W) + dt * W_dot), ("V_next", sp.Matrix(V) + dt * V_dot)]
    ins = [("q", st[0:3]), ("nu", st[3:5]), ("t", [t]), ("x_r", [x_r]), ("W", W), ("V", V), ("dt", [dt]),
           ("p", controller_params(law))]
    return lowering.function(f"{PREFIX}controller_{law}", ins, outs, stages)


def law_function(law: str) -> ca.Function:
    """The kinematic laws alone: ν_c and ν̇_c (along the measured ν)."""
    if law == "smooth":
        ins = [("e_p", [e1, e2, e3]), ("v_r", [v_r]), ("vdot_r", [vdot_r]), ("nu", [vL, omega]),
               ("gains", [k1, k2, k3])]
        outs = [("nu_c", cl.nu_c()), ("nu_c_dot", cl.nu_c_dot(em.ep_dot()))]  # (21), (22) with (20)
    else:
        stages = Stages()
        nuc, nucdot, *_ = kinematic_law("exponential", {"eps": sp.Symbol("eps")}, stages)
        ins = [("q", list(pose())), ("nu", [vL, omega]), ("t", [t])]
        outs = [("nu_c", nuc), ("nu_c_dot", nucdot)]  # (70)-(71) via the input transformation
        return lowering.function(f"{PREFIX}law_{law}", ins, outs, stages)
    return lowering.function(f"{PREFIX}law_{law}", ins, outs)


def specs(n_hidden: int = 10) -> list[Spec]:
    """Every generated function: the closed loop's RK4 step (N_h = `n_hidden`), the NN controller and the kinematic
    law, for the smooth and the exponential law."""
    out = []
    for law in LAWS:
        out.append(Spec(f"{PREFIX}step_{law}", f"one RK4 step of the closed loop, {law} law",
                        lambda law=law: _renamed(compiled(law, n_hidden).step, f"{PREFIX}step_{law}")))
    for law in LAWS:
        out.append(Spec(f"{PREFIX}controller_{law}", f"the NN controller, {law} law",
                        lambda law=law: controller(law, n_hidden)))
    for law in LAWS:
        out.append(Spec(f"{PREFIX}law_{law}", f"the {law} kinematic law", lambda law=law: law_function(law)))
    return out


# ---------------------------------------------------------------- the wrapper, demo and build files
def _sizes(f: ca.Function) -> dict[str, int]:
    return {"arg": int(f.sz_arg()), "res": int(f.sz_res()), "iw": int(f.sz_iw()), "w": int(f.sz_w())}


def param_range(name: str) -> str:
    """The valid range of parameter `name` in the C API beyond finiteness: the sign the scenario
    parser requires ('positive': > 0, 'nonneg': >= 0 for eps, whose 0 never switches g off, or
    'finite'; the parser's cap on the size of a scenario's values is not the C's)."""
    if name == "eps":
        return "nonneg"
    return "positive" if {p.name: p for p in params_spec()}[name].positive else "finite"


def range_masks(names: list[str]) -> tuple[str, str]:
    """NNSTAB_P[C]_POSITIVE and _NONNEG: bit i set when parameter i must be > 0 (>= 0)."""
    if len(names) > 64:
        raise RuntimeError("more than 64 parameters: the range masks are 64-bit")
    return tuple(f"0x{sum(1 << i for i, n in enumerate(names) if param_range(n) == kind):016x}"
                 for kind in ("positive", "nonneg"))


def _range_lines(names: list[str]) -> str:
    out = []
    for kind, what in (("positive", "> 0"), ("nonneg", ">= 0"), ("finite", "any finite value")):
        words, line = [n for n in names if param_range(n) == kind], f" *                     {what}:"
        for w in words:
            if len(line) + len(w) + 2 > 104:
                out.append(line + ",")
                line = " *                       " + w
            else:
                line += (" " if line.endswith(":") else ", ") + w
        out.append(line)
    return "\n".join(out)


def wrapper_sources(funcs: dict[str, ca.Function]) -> tuple[str, str]:
    """nnstab.h and nnstab.c, the fixed-size wrapper of the generated functions: state and parameter sizes, parameter
    names and range masks, work arrays as large as the largest function needs."""
    step, ctrl = funcs[f"{PREFIX}step_smooth"], funcs[f"{PREFIX}controller_smooth"]
    nx, n_p = step.size1_in(0), step.size1_in(3)
    npc = ctrl.size1_in(7)
    nw, nv = ctrl.size1_in(4), ctrl.size1_in(5)
    for law in LAWS:
        assert funcs[f"{PREFIX}step_{law}"].size1_in(0) == nx
        assert funcs[f"{PREFIX}controller_{law}"].size1_in(7) == npc, "controller parameters differ by law"
    mx = {k: max(_sizes(f)[k] for f in funcs.values()) for k in ("arg", "res", "iw", "w")}
    p_names = [p.name for p in params_spec()]
    pc_names = [str(s) for s in controller_params("smooth")]
    assert len(p_names) == n_p and len(pc_names) == npc
    (p_pos, p_nonneg), (pc_pos, pc_nonneg) = range_masks(p_names), range_masks(pc_names)
    spec = params_spec()
    width = max(len(n) for n in p_names)
    fields = "\n".join(f"  double {q.name};{' ' * (width - len(q.name))}  /* p[{i}]: {templates.c_comment(q.doc)}"
                        + (f" [{q.unit}]" if q.unit else "") + " */" for i, q in enumerate(spec))
    h = templates.render("nnstab.h", nx=nx, n_p=n_p, npc=npc, names_p=", ".join(p_names),
                         names_pc=", ".join(pc_names), nw=nw, nv=nv, nh=(nw // 2) - 1, p_ranges=_range_lines(p_names),
                         mask_p_positive=p_pos, mask_p_nonneg=p_nonneg, mask_pc_positive=pc_pos,
                         mask_pc_nonneg=pc_nonneg, param_fields=fields)
    includes = "\n".join(f'#include "{n}.h"' for n in funcs)
    c = templates.render("nnstab.c", finite_checks=templates.fragment("finite_checks.c"),
                         includes=includes, w_max=max(mx["w"], 1), iw_max=max(mx["iw"], 1),
                         arg_max=mx["arg"], res_max=mx["res"],
                         param_defaults="\n".join(f"  P->{q.name} = {q.default!r};" for q in spec),
                         param_to_p="\n".join(f"  p[{i}] = P->{n};" for i, n in enumerate(p_names)),
                         param_to_pc="\n".join(f"  pc[{i}] = P->{n};" for i, n in enumerate(pc_names)))
    return h, c


def _array(name: str, values) -> str:
    body = ",\n  ".join(", ".join(f"{v:.17g}" for v in values[i:i + 6]) for i in range(0, len(values), 6))
    return f"static const double {name}[{len(values)}] = {{\n  {body}\n}};\n"


def scenario_header(sc: Design) -> str:
    """nnstab_scenario.h: the demo's scenario as C constants (law, dt, steps, log_every, x0 and p of its first
    controller, to 17 digits)."""
    x0, p = initial_state(sc), param_vector(sc, sc.controllers[0])
    guard = "NNSTAB_SCENARIO_H"
    return (f"/* The scenario `{templates.c_comment(sc.name)}` ({templates.c_comment(display_path(sc.source))}), "
            "NN controller.\n"
            " * Generated by `nnstab codegen`; do not edit. */\n"
            f"#ifndef {guard}\n#define {guard}\n#include \"nnstab.h\"\n"
            f"#define SCENARIO_LAW {'NNSTAB_SMOOTH' if sc.law == 'smooth' else 'NNSTAB_EXPONENTIAL'}\n"
            f"#define SCENARIO_DT {sc.dt!r}\n#define SCENARIO_STEPS {sc.n_steps}L\n"
            f"#define SCENARIO_LOG_EVERY {sc.log_every}L\n"
            + _array("scenario_x0", x0) + _array("scenario_p", p) + "#endif\n")


DEMO = "demo.c"  # template in codegen/templates/
#: the batched kernel's C files (codegen/batched.py), generated for N_h = 10 only
BATCH_SOURCES = ["nnstab_batch_smooth.c", "nnstab_batch_exponential.c"]


def refuse_input_scale(sc: Design) -> None:
    """Refuse (one-line :class:`UsageError`) a design with controller.input_scale for the C of the paper's laws: that
    C is generated once per law and N_h, for the paper's unscaled NN input (a tracking or path design's own C,
    :mod:`.design_c`, is lowered from the design's loop and carries its scaling)."""
    if sc.input_scale is not None:
        raise UsageError(f"{display_path(sc.source)}: controller.input_scale is not supported by the generated C of "
                         f"the paper's laws ({', '.join(LAWS)}: one C per law, unscaled input); only a tracking or "
                         "path design's C carries it")


def generate(sc: Design, only: list[str] | None = None, folder: str = "generated") -> dict[str, str]:
    """Every generated file's name and text, computed in memory (nothing written), for the scenario's N_h (the
    batched kernel only at N_h = 10, for the paper's laws); the scenario is the demo's. A tracking or path design
    (law tracking on any platform, path) gets its own step, controller, law and wrapper (:mod:`.design_c`)."""
    if sc.law in design_c.DESIGN_LAWS:
        return design_c.generate(sc, only, folder)
    if sc.law not in LAWS or not sc.platform_decl.paper_base:
        raise UsageError(f"{display_path(sc.source)}: the generated C is for the paper's base and laws "
                         f"({', '.join(LAWS)}), not {sc.platform} with law {sc.law!r}")
    refuse_input_scale(sc)
    nh = sc.n_hidden
    all_specs = specs(nh)
    all_specs += extra_specs(sc, [s.name for s in all_specs])  # the registered C outputs (spec.OUTPUTS)
    known = [s.name for s in all_specs]
    for n in only or []:
        if n not in known:
            raise UsageError(f"unknown function '{n}' (known: {', '.join(known)})")
    wanted = [s for s in all_specs if not only or s.name in only]  # --only builds just those
    funcs = {s.name: s.build() for s in wanted}
    docs = {s.name: s.doc for s in all_specs}
    files = casadi_sources(funcs)
    if not only:
        h, c = wrapper_sources(funcs)
        batch = BATCH_SOURCES if nh == 10 else []
        files |= {"nnstab.h": h, "nnstab.c": c, "nnstab_scenario.h": scenario_header(sc),
                  "demo.c": templates.render(DEMO), "Makefile": makefile(known, batch),
                  "CMakeLists.txt": cmakelists(known, batch), "REPORT.md": report(funcs, docs, folder=folder)}
        if batch:
            from . import batched  # the batched kernel from the same lowered program (codegen/batched.py)

            files |= batched.sources()
    return files


def instruction_counts() -> dict[str, int]:
    """The SX instruction count of every generated function by name (each is built)."""
    return {s.name: s.build().n_instructions() for s in specs()}
