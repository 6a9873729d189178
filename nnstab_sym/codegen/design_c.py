"""`nnstab codegen DESIGN` for a tracking or path-following design (law = tracking on any platform the simulator
accepts, law = path on the paper's base).

The same three functions as the paper's laws, cut out of the design's own closed loop
(:func:`nnstab_sym.simulation.integrate.compiled_for`), with the law as suffix:

* ``nnstab_step_<law>``: the RK4 step simulation uses, (x, t, dt, p) -> x_next;
* ``nnstab_controller_<law>``: τ from the measured pose, ν and t, and an explicit Euler step over the period dt of the
  law's state (λ of path following, the inert x_r of the paper's base; none on the other platforms), Ŵ and V̂;
* ``nnstab_law_<law>``: ν_c, ν̇_c (along the measured ν) and e_p.

The indices are the model's own: the pose and ν by the platform's names, the law's state between ν and the first
weight ``W_0_0``, Ŵ and V̂ by their count at N_h.  The wrapper (``templates/design_nnstab.[ch]``) has the paper
wrapper's guarantees (fixed sizes, no allocation, reentrant, bit-level finiteness checks, outputs untouched unless 0);
its ``nnstab_init_state`` draws V̂(0) as :func:`~nnstab_sym.simulation.integrate.initial_state` does (NumPy's
``default_rng(seed).uniform``: SeedSequence, PCG64 and the 53-bit double, re-implemented in C, bit for bit).
"""

from __future__ import annotations

import re

import casadi as ca
import sympy as sp

from ..errors import UsageError
from ..model import lowering
from ..model.symbols import t
from ..paths import display_path
from ..simulation.closed_loop import StateShape, platform_of, switches
from ..simulation.integrate import compiled_for, initial_state, param_vector
from ..simulation.scenario import Design
from . import templates
from .c_target import CTarget, register_target
from .c_wrapper import c_array, header_parts, params_functions, range_lines, work_sizes, wrapped
from .spec import Spec

PREFIX = "nnstab_"
DESIGN_LAWS = ("tracking", "path")
#: the controller's mode: the NN controller (c_nn, c_fb, c_rob on; the oracle and feedforward terms off)
CONTROLLER_MODE = switches("nn")
#: parameters of the plant (true values, friction, disturbance) the controller must not read, beyond the platform's
PLANT_PREFIXES = ("fv_", "fc_", "dist_")
PLANT_NAMES = {"v_s", "d"}
#: C names of a law state (the model's symbol names are not all what a C user would call them)
STATE_C_NAMES = {"lambda_p": "lambda"}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
               "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
               "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
               "volatile", "while"}


def layout(sc: Design) -> StateShape:
    """The state layout of the design's closed loop, ``sc.shape`` (pose q, ν, the law's state s of 0 or 1 entries,
    Ŵ, V̂), checked against the built loop's state names."""
    L = sc.shape
    names = tuple(str(s) for s in compiled_for(sc).model.state)
    if names != L.names or L.n_extra not in (0, 1):
        raise RuntimeError(f"the closed loop's state {names[:8]}... is not the design's shape {L.names[:8]}... "
                           f"(q, ν, at most one law state, Ŵ, V̂ at N_h = {L.n_hidden})")
    return L


def state_c_name(sc: Design) -> str:
    """The C name of the law's state ('x_r', 'lambda'), or '' when the loop has none."""
    L = layout(sc)
    return STATE_C_NAMES.get(L.names[L.i_extra], L.names[L.i_extra]) if L.n_extra else ""


def _mode_sub(m) -> dict:
    return {s: CONTROLLER_MODE[str(s)] for s in m.params if str(s) in CONTROLLER_MODE}


def _unknown_names(sc: Design) -> set[str]:
    """The parameter names of what no controller is told: friction, disturbance (and the paper's offset d)."""
    names = {p.name for p in sc.spec()}
    return (PLANT_NAMES | {n for n in names if n.startswith(PLANT_PREFIXES)}) & names


def true_platform_params(sc: Design) -> list[str]:
    """The platform's true parameters that the controller reads (its kinematic law's geometry, e.g. the tricycle's
    L: the loop's law is written in the platform's own symbols), in the order of the controller's p."""
    plat = {str(s) for s in platform_of(sc.platform_ref).params}
    return [n for n in controller_params(sc) if n in plat]


def _controller_outputs(sc: Design):
    """τ and the rates of s, Ŵ, V̂ of the closed loop in the NN mode, and the stages in that mode."""
    m = compiled_for(sc).model
    L = layout(sc)
    sub = _mode_sub(m)
    rhs = m.rhs.xreplace(sub)
    return m.outputs["tau"].xreplace(sub), rhs[L.i_extra:, :], m.stages.specialised(sub)


_PC: dict[int, tuple] = {}  # id(Compiled) -> (Compiled, names): the probe lowering runs once per loop


def controller_params(sc: Design) -> tuple[str, ...]:
    """The parameter names the design's NN controller and kinematic law read (in the order of ``sc.spec()``);
    friction or disturbance among them is an error (a true platform parameter is allowed and reported:
    :func:`true_platform_params`)."""
    comp = compiled_for(sc)
    if id(comp) in _PC and _PC[id(comp)][0] is comp:
        return _PC[id(comp)][1]
    m = comp.model
    L = layout(sc)
    tau, rates, stages = _controller_outputs(sc)
    st = m.state
    ins = [("q", st[:L.i_extra]), ("t", [t]), ("s", st[L.i_extra:]), ("p", m.params)]
    f = lowering.function("probe", ins, [("tau", tau), ("rates", rates)], stages)
    used = f.which_depends("p", ["tau", "rates"], 1, False)  # per entry of p: does an output depend on it
    names = [str(s) for s, u in zip(m.params, used, strict=True) if u]
    plant = sorted(set(names) & _unknown_names(sc))
    if plant:
        raise RuntimeError(f"the controller depends on friction or disturbance parameters {plant}")
    from ..model.dynamics import derive

    platform = platform_of(sc.platform_ref)
    kinematic = {str(s) for s in derive(platform).S.free_symbols}  # geometry of q̇ = S(q)ν (the tricycle's L)
    inertial = sorted(set(names) & ({str(s) for s in platform.params} - kinematic))
    if inertial:  # a true mass or inertia in τ would be the oracle, not the NN controller
        raise RuntimeError(f"the controller depends on the plant's true {inertial} (only the kinematics' may enter)")
    _PC[id(comp)] = (comp, tuple(names))
    return tuple(names)


def _with_empty(f: ca.Function, name: str, in_at: int | None, in_name: str, out_at: int | None,
                out_name: str) -> ca.Function:
    """f with an empty input (and output) inserted at the given positions: one signature whether or not the design
    has a law state."""
    ins, names_in = list(f.sx_in()), list(f.name_in())
    outs, names_out = list(f.call(f.sx_in())), list(f.name_out())
    if in_at is not None:
        ins.insert(in_at, ca.SX.sym(in_name, 0))
        names_in.insert(in_at, in_name)
    if out_at is not None:
        outs.insert(out_at, ca.SX(0, 1))
        names_out.insert(out_at, out_name)
    return ca.Function(name, ins, outs, names_in, names_out)


def _params_symbols(sc: Design, names: tuple[str, ...]) -> list[sp.Symbol]:
    by_name = {str(s): s for s in compiled_for(sc).model.params}
    return [by_name[n] for n in names]


def controller(sc: Design) -> ca.Function:
    """One controller period: τ from the measured pose q, velocities ν, time t and law state s, and an explicit
    Euler step of s, Ŵ, V̂ over the period dt; p is :func:`controller_params`."""
    m = compiled_for(sc).model
    L = layout(sc)
    tau, rates, stages = _controller_outputs(sc)
    st = m.state
    dt = sp.Symbol("dt", positive=True)
    nxt = sp.Matrix(st[L.i_extra:]) + dt * rates
    s_name = state_c_name(sc) or "s"
    law_state = [(s_name, st[L.i_extra:L.i_w])] if L.n_extra else []
    ins = [("q", st[:L.n_q]), ("nu", st[L.n_q:L.i_extra]), ("t", [t])] + law_state \
        + [("W", st[L.i_w:L.i_w + L.n_w]), ("V", st[L.i_w + L.n_w:]), ("dt", [dt]),
           ("p", _params_symbols(sc, controller_params(sc)))]
    k = L.n_extra
    outs = [("tau", tau)] + ([(f"{s_name}_next", nxt[:k, :])] if k else []) \
        + [("W_next", nxt[k:k + L.n_w, :]), ("V_next", nxt[k + L.n_w:, :])]
    name = f"{PREFIX}controller_{sc.law}"
    f = lowering.function(name, ins, outs, stages)
    return f if k else _with_empty(f, name, 3, "s", 1, "s_next")


def _nu_c_dot(m, L: StateShape) -> sp.Matrix:
    """ν̇_c as the loop has it: the NN input x = [1, ν, ν_c, ν̇_c] of (27) read off the first neuron's z = V̂ᵀx (its
    coefficient of V_i_0), checked against the loop's ν_c output (an entry of ν̇_c that is 0 is no stage)."""
    defs = dict(m.stages)
    z0 = defs[sp.Symbol("_z_0", real=True)]
    n = L.n_nu
    col = [z0.coeff(sp.Symbol(f"V_{i}_0", real=True)) for i in range(1 + 3 * n)]
    if list(col[1 + n:1 + 2 * n]) != list(m.outputs["nu_c"]) or list(col[1:1 + n]) != list(m.state[L.n_q:L.i_extra]):
        raise RuntimeError("the NN input of the loop is not [1, ν, ν_c, ν̇_c]: cannot read ν̇_c off it")
    return sp.Matrix(col[1 + 2 * n:])


def law_function(sc: Design) -> ca.Function:
    """The design's kinematic law alone: ν_c, ν̇_c (along the measured ν) and e_p from q, ν, t and the law state s,
    with the controller's parameter vector p (the law reads its gains from it and ignores the rest)."""
    m = compiled_for(sc).model
    L = layout(sc)
    st = m.state
    s_name = state_c_name(sc) or "s"
    law_state = [(s_name, st[L.i_extra:L.i_w])] if L.n_extra else []
    ins = [("q", st[:L.n_q]), ("nu", st[L.n_q:L.i_extra]), ("t", [t])] + law_state \
        + [("p", _params_symbols(sc, controller_params(sc)))]
    outs = [("nu_c", m.outputs["nu_c"]), ("nu_c_dot", _nu_c_dot(m, L)), ("e_p", m.outputs["e_p"])]
    name = f"{PREFIX}law_{sc.law}"
    f = lowering.function(name, ins, outs, m.stages)
    return f if L.n_extra else _with_empty(f, name, 3, "s", None, "")


def step(sc: Design) -> ca.Function:
    """The RK4 step of the design's closed loop, the very function :func:`~nnstab_sym.simulation.integrate.simulate`
    runs, renamed ``nnstab_step_<law>``."""
    f = compiled_for(sc).step
    return ca.Function(f"{PREFIX}step_{sc.law}", f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())


def specs(sc: Design) -> list:
    """The generated functions of a design: its RK4 step, NN controller and kinematic law."""
    what = "tracking law" if sc.law == "tracking" else "path-following law"
    plat = "the paper's base" if sc.platform_decl.paper_base else f"platform {sc.platform}"
    return [Spec(f"{PREFIX}step_{sc.law}", f"one RK4 step of the closed loop, {what} on {plat}", lambda: step(sc)),
            Spec(f"{PREFIX}controller_{sc.law}", f"the NN controller, {what}", lambda: controller(sc)),
            Spec(f"{PREFIX}law_{sc.law}", f"the {what} (ν_c, ν̇_c, e_p)", lambda: law_function(sc))]


# ---------------------------------------------------------------- the wrapper, scenario header and demo
def _check_names(sc: Design) -> None:
    for p in sc.spec():
        if not _IDENT.match(p.name) or p.name in _C_KEYWORDS:
            raise UsageError(f"{display_path(sc.source)}: parameter {p.name!r} is not a C identifier; the "
                             "nnstab_params struct needs one")


def wrapper_sources(sc: Design, funcs: dict[str, ca.Function]) -> tuple[str, str]:
    """nnstab.h and nnstab.c of a design: sizes from its layout and parameters, the nnstab_params struct from
    ``sc.spec()`` (doc and unit per field), defaults from the scenario's values, work arrays as large as the largest
    function needs."""
    _check_names(sc)
    L = layout(sc)
    law = sc.law
    step_f, ctrl = funcs[f"{PREFIX}step_{law}"], funcs[f"{PREFIX}controller_{law}"]
    spec = sc.spec()
    pc_names = list(controller_params(sc))
    by_name = {p.name: p for p in spec}
    pc = [by_name[n] for n in pc_names]
    assert step_f.size1_in(0) == len(L.names) and step_f.size1_in(3) == len(spec)
    assert ctrl.size1_in(7) == len(pc) and ctrl.size1_in(4) == L.n_w and ctrl.size1_in(5) == L.n_v
    mx = work_sizes(funcs.values())
    values = sc.param_values()
    s_name = state_c_name(sc)
    s_doc = {"x_r": "x_r of (23b), inert under the tracking law (its rate is 0)",
             "lambda": "the path parameter lambda of the virtual target"}.get(s_name, s_name)
    state_doc = (f"{', '.join(L.names[:L.n_q])} (pose), {', '.join(L.names[L.n_q:L.i_extra])} (nu)"
                 + (f", {s_name} (law state)" if L.n_extra else "") + ", W (row-major), V (row-major)")
    plat = f"the paper's base ({sc.platform})" if sc.platform_decl.paper_base else f"platform {sc.platform}"
    h = templates.render(
        "design_nnstab.h", design=templates.c_comment(f"{sc.name}: law {law} on {plat}"), law=law, nx=len(L.names),
        nq=L.n_q,
        nnu=L.n_nu, ns=L.n_extra, nh=L.n_hidden, nw=L.n_w, nv=L.n_v, n_p=len(spec), npc=len(pc), state_doc=state_doc,
        s_doc=(f"the law's state: {s_doc}" if L.n_extra else "the law's state: none on this design (NULL is fine)"),
        names_p="\n".join(wrapped([p.name for p in spec], " * p:", " *   ")),
        names_pc="\n".join(wrapped(pc_names, " * controller's p:", " *   ")),
        p_ranges=range_lines(spec), **header_parts(spec, pc))
    c = templates.render(
        "design_nnstab.c", finite_checks=templates.fragment("finite_checks.c"),
        law=law, includes="\n".join(f'#include "{n}.h"' for n in funcs),
        w_max=max(mx["w"], 1), iw_max=max(mx["iw"], 1), arg_max=mx["arg"], res_max=mx["res"],
        params_functions=params_functions([(q.name, float(values[q.name])) for q in spec], pc_names))
    return h, c


def scenario_header(sc: Design) -> str:
    """nnstab_scenario.h of a design: the demo's run as C constants (dt, steps, log_every, the pose, ν, law state,
    weights seed and V_scale that nnstab_init_state takes, the NN controller's p, the columns of its CSV), to 17
    digits, from :func:`~nnstab_sym.simulation.integrate.initial_state`."""
    L = layout(sc)
    x0, p = initial_state(sc), param_vector(sc, "nn")
    guard = "NNSTAB_SCENARIO_H"
    cols = ",".join(["t", *(STATE_C_NAMES.get(n, n) for n in L.names[:L.i_w])])
    s0 = (c_array("scenario_s0", x0[L.i_extra:L.i_w]) + "#define SCENARIO_S0 scenario_s0\n") if L.n_extra \
        else "#define SCENARIO_S0 ((const double *)0)   /* no law state */\n"
    return (f"/* The scenario `{templates.c_comment(sc.name)}` ({templates.c_comment(display_path(sc.source))}), "
            f"NN controller, law {sc.law}.\n"
            " * Generated by `nnstab codegen`; do not edit. */\n"
            f"#ifndef {guard}\n#define {guard}\n#include \"nnstab.h\"\n"
            f"#define SCENARIO_DT {sc.dt!r}\n#define SCENARIO_STEPS {sc.n_steps}L\n"
            f"#define SCENARIO_LOG_EVERY {sc.log_every}L\n"
            f"#define SCENARIO_SEED {int(sc.weights_seed)}UL\n#define SCENARIO_V_SCALE {float(sc.V_scale)!r}\n"
            f"#define SCENARIO_COLUMNS \"{cols}\"\n"
            + c_array("scenario_pose", x0[:L.n_q]) + c_array("scenario_nu", x0[L.n_q:L.i_extra]) + s0
            + c_array("scenario_p", p) + "#endif\n")


BATCH_NOTE = ("The batched kernel is not part of this folder: a study of a tracking design generates and builds "
              "its own on demand (codegen/batched_design.py, under generated/build/batch_design/); the committed "
              "`nnstab_batch_*` files are the paper's point-stabilization laws'.")


def notes(sc: Design) -> list[str]:
    """The paragraphs of a design's REPORT.md after the table: the batched kernel's absence, the layout, the true
    platform parameters the controller reads."""
    L = layout(sc)
    out = [BATCH_NOTE,
           f"Design `{sc.name}` ({display_path(sc.source)}): law {sc.law} on {sc.platform}, N_h = {L.n_hidden}; "
           f"state of {len(L.names)}: q = ({', '.join(L.names[:L.n_q])}), ν = ({', '.join(L.names[L.n_q:L.i_extra])})"
           + (f", law state {state_c_name(sc)}" if L.n_extra else ", no law state") + f", Ŵ ({L.n_w}), V̂ ({L.n_v}). "
           "The reference curve's constants are part of the generated code."]
    true = true_platform_params(sc)
    if true:
        out.append(f"The controller reads the platform's true {', '.join(true)} (its kinematic law is written in the "
                   "platform's geometry), as the simulated loop does; no friction or disturbance parameter.")
    return out


@register_target
class DesignC(CTarget):
    """A tracking design (law tracking on any platform the simulator accepts) or a path-following design (the paper's
    base): its step, controller and law cut out of its own loop, its wrapper (``templates/design_nnstab.[ch]``) and
    demo; no batched kernel in the folder."""

    name = "a tracking design (any platform) or a path design (the paper's base)"
    demo = "design_demo.c"

    @classmethod
    def covers(cls, sc: Design) -> bool:
        """Law tracking or path."""
        return sc.law in DESIGN_LAWS

    def specs(self) -> list[Spec]:
        """:func:`specs` of the design."""
        return specs(self.sc)

    def wrapper(self, funcs: dict[str, ca.Function]) -> tuple[str, str]:
        """:func:`wrapper_sources` of the design."""
        return wrapper_sources(self.sc, funcs)

    def scenario_header(self) -> str:
        """:func:`scenario_header` of the design."""
        return scenario_header(self.sc)

    def notes(self) -> list[str]:
        """:func:`notes` of the design."""
        return notes(self.sc)
