"""The C of the paper's point-stabilization laws: one folder with both laws (smooth (21)–(23) and exponential (70)),
chosen at run time through the wrapper, for the paper's base; the C target of the paper-smooth design, whose folder
is the committed generated/.

Each generated function is a :class:`~.spec.Spec` (name, builder, doc); the builders take the very CasADi functions
that simulation and verification use, lowered once from SymPy. The wrapper (``templates/nnstab.[ch]``) gives a
fixed-size, allocation-free API that refuses non-finite inputs (1), out-of-range arguments (3) and unknown laws (4),
and leaves every output untouched unless it returns 0; its checks read bits, so they survive -ffast-math. The
parameter ranges it enforces are the design's checks' (:func:`~.c_wrapper.param_range`).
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
from . import templates
from .c_target import CTarget, register_target
from .c_wrapper import c_array, header_parts, params_functions, range_lines, work_sizes
from .spec import Spec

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



# ---------------------------------------------------------------- the wrapper and the scenario header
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
    mx = work_sizes(funcs.values())
    spec = params_spec()
    by_name = {p.name: p for p in spec}
    p_names = [p.name for p in spec]
    pc_names = [str(s) for s in controller_params("smooth")]
    assert len(p_names) == n_p and len(pc_names) == npc
    h = templates.render("nnstab.h", nx=nx, n_p=n_p, npc=npc, names_p=", ".join(p_names),
                         names_pc=", ".join(pc_names), nw=nw, nv=nv, nh=(nw // 2) - 1, p_ranges=range_lines(spec),
                         **header_parts(spec, [by_name[n] for n in pc_names]))
    includes = "\n".join(f'#include "{n}.h"' for n in funcs)
    c = templates.render("nnstab.c", finite_checks=templates.fragment("finite_checks.c"),
                         includes=includes, w_max=max(mx["w"], 1), iw_max=max(mx["iw"], 1),
                         arg_max=mx["arg"], res_max=mx["res"],
                         params_functions=params_functions([(q.name, q.default) for q in spec], pc_names))
    return h, c


def scenario_header(sc) -> str:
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
            + c_array("scenario_x0", x0) + c_array("scenario_p", p) + "#endif\n")


def refuse_input_scale(sc) -> None:
    """Refuse (one-line :class:`UsageError`) a design with controller.input_scale for the C of the paper's laws: that
    C is generated once per law and N_h, for the paper's unscaled NN input (a tracking or path design's own C,
    :mod:`.design_c`, is lowered from the design's loop and carries its scaling)."""
    if sc.input_scale is not None:
        raise UsageError(f"{display_path(sc.source)}: controller.input_scale is not supported by the generated C of "
                         f"the paper's laws ({', '.join(LAWS)}: one C per law, unscaled input); only a tracking or "
                         "path design's C carries it")


@register_target
class PaperLaws(CTarget):
    """The paper's base with its point-stabilization laws: both laws' step, controller and law in one folder (the
    design's N_h), the wrapper that chooses between them, and at N_h = 10 the batched kernel."""

    name = f"the paper's base with its laws {', '.join(LAWS)}"

    @classmethod
    def covers(cls, sc) -> bool:
        """The paper's base (``Platform.paper_base``) with law smooth or exponential."""
        return sc.law in LAWS and sc.platform_decl.paper_base

    def check(self) -> None:
        """Refuse controller.input_scale (:func:`refuse_input_scale`)."""
        refuse_input_scale(self.sc)

    def specs(self) -> list[Spec]:
        """Both laws' functions at the design's N_h (:func:`specs`)."""
        return specs(self.sc.n_hidden)

    def wrapper(self, funcs: dict[str, ca.Function]) -> tuple[str, str]:
        """:func:`wrapper_sources`."""
        return wrapper_sources(funcs)

    def scenario_header(self) -> str:
        """:func:`scenario_header` of the design."""
        return scenario_header(self.sc)

    def batch_files(self) -> list[str]:
        """The batched kernel's files (:mod:`.batched`) at N_h = 10: the kernel is generated for that N_h only."""
        from . import batched

        return batched.file_names() if self.sc.n_hidden == 10 else []

    def batch_sources(self) -> dict[str, str]:
        """The batched kernel's C, from the same lowered program (:mod:`.batched`), at N_h = 10."""
        from . import batched

        return batched.sources() if self.sc.n_hidden == 10 else {}


def instruction_counts() -> dict[str, int]:
    """The SX instruction count of every generated function by name (each is built)."""
    return {s.name: s.build().n_instructions() for s in specs()}
