"""The names a claim of the claim language may use: the design's derived quantities, its base
variables and its parameters, each bound to the SymPy object of the derivation (nothing retyped).

- *base variables* (declare them in a claim's ``variables`` to use them): e1…e5 of the error
  model, v_r, r_c = ‖e_c‖, z = ‖Z̃‖_F. ``r_c`` used without being a variable means ‖(e4, e5)‖.
- *parameters* (the campaign's values unless a claim fixes or ranges them): k1, k2, k3 (gains of
  (21)), K4min, C0, C1, kappa, Z_M (Lemma 3 and (41)), slack; u_d, theta_a, k_delta of the
  path-following law (:mod:`nnstab_sym.model.path_following`; a claim fixes them).
- *derived quantities* (:data:`QUANTITIES`): V, V_dot, V_dot_61, terms_54, brace_55, b13, b_c,
  b_z, lambda_min_Q, norm2_P; V_dot_tracking (§5 tracking), V_dot_omni (tracking on omni); V_path, V_dot_path
  (path following).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import sympy as sp

from ..cache import memo
from ..model import error_model as em
from ..model import lyapunov as ly
from ..model import path_following as pf
from ..model import tracking as tk
from ..model.symbols import Z_M, e1, e2, e3, e4, e5, k1, k2, k3, kappa, v_r

#: base variables: name -> symbol (r_c and z are norms: their boxes must lie in [0, ∞))
BASE: dict[str, sp.Symbol] = {"e1": e1, "e2": e2, "e3": e3, "e4": e4, "e5": e5, "v_r": v_r, "r_c": ly.r_c,
                              "z": ly.z}
NONNEGATIVE = frozenset({"r_c", "z"})
SLACK = sp.Symbol("slack", positive=True)
#: parameters: name -> symbol; their values come from the campaign's [gains], [constants] and slack
PARAMETERS: dict[str, sp.Symbol] = {"k1": k1, "k2": k2, "k3": k3, "K4min": ly.K4min, "C0": ly.C0, "C1": ly.C1,
                                    "kappa": kappa, "Z_M": Z_M, "slack": SLACK, "u_d": pf.u_d,
                                    "theta_a": pf.theta_a, "k_delta": pf.k_delta}


def _v_dot_61() -> sp.Expr:
    return ly.V_dot(em.ep_dot_closed_loop())


#: derived quantities: name -> (builder, what it is and where it comes from)
QUANTITIES: dict[str, tuple[Callable[[], sp.Expr], str]] = {
    "V": (ly.V, "(60): V = k2/2·(e1² + e2²) + e3²/2"),
    "V_dot": (ly.V_dot_closed_loop, "(62): V̇ along the closed loop (59), simplified; in e1, e3, e4, e5"),
    "V_dot_61": (_v_dot_61, "(61): V̇ = ∇V·ė_p with (59), unsimplified; in e1…e5, v_r"),
    "terms_54": (ly.kinematic_54, "(54): its first four terms, (53) with (52); in e1, e3, e4, e5"),
    "brace_55": (ly.brace_55, "(55): K4min·r_c + κ·z(z − Z_M) − C0 − C1·z"),
    "b13": (ly.b13, "(67): the radius in ‖e13‖ beyond which V̇ < 0; in r_c"),
    "b_c": (ly.b_c, "(56): the radius in ‖e_c‖ of Theorem 1's bound"),
    "b_z": (ly.b_z, "(57): the radius in ‖Z̃‖_F of Theorem 1's bound"),
    "lambda_min_Q": (ly.lambda_min_Q, "(64): λ_min(Q) of the Q read off (62)–(63)"),
    "norm2_P": (ly.norm2_P, "(65): ‖P‖₂ of the P read off (62)–(63)"),
    "V_dot_tracking": (tk.lyapunov_rate_at_nu_c, "§5 tracking on the paper's base: V̇ of (60) along ė_p with ν = ν_c "
                                                  "of the tracking law; in e1, e3"),
    "V_dot_omni": (tk.omni_lyapunov_rate, "§5 tracking on the omnidirectional base: V̇ of ½(e1² + e2² + e3²) along "
                                          "its derived ė_p with ν = ν_c of the body-frame law; in e1, e2, e3"),
    "V_path": (pf.V, "path following: V = ½(s1² + y1²) + (θ̃ − δ)²/(2k2), (s1, y1, θ̃) = (e1, e2, e3)"),
    "V_dot_path": (pf.lyapunov_rate, "path following: V̇ along the derived Frenet error rates with ν = ν_c, "
                                     "proved equal to −k1 e1² + u_d e2 sin δ − (k3/k2)(e3 − δ)²"),
}


@cache
def quantity(name: str) -> sp.Expr:
    """The derived quantity `name` of :data:`QUANTITIES` (built once per process, and kept on disk when its builder
    is the package's own: :mod:`nnstab_sym.cache`)."""
    builder = QUANTITIES[name][0]
    if getattr(builder, "__module__", "").startswith("nnstab_sym."):
        return memo("quantities.quantity", name, builder)
    return builder()


def definitions(variables: set[sp.Symbol]) -> dict[sp.Symbol, sp.Expr]:
    """Base variables that a claim uses without declaring them but that are defined by others:
    r_c = ‖(e4, e5)‖ when r_c is not a variable of the claim."""
    return {} if ly.r_c in variables else {ly.r_c: sp.sqrt(e4**2 + e5**2)}


def describe(symbol: sp.Symbol) -> str:
    """What an unbound symbol of a claim is, for its error message."""
    for name, s in BASE.items():
        if s == symbol:
            return f"the base variable {name} (declare it in `variables`)"
    for name, s in PARAMETERS.items():
        if s == symbol:
            return f"the parameter {name}"
    return str(symbol)
