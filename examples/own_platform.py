"""User story 1 — your own platform: declare T, A(q), B(q); the toolkit derives (7)–(9) and checks §2.2.

The paper's differential drive (Fig. 1) with rotating wheels: each wheel of inertia I_w about its
axle adds I_w/2·φ̇² to the kinetic energy, with φ̇ = (v ± R θ̇)/r for the right/left wheel and
v = ẋ cos θ + ẏ sin θ. The reduced velocities are defined (v_L = v, ω = θ̇); nothing else is typed in:
M(q), V_m, S(q) (in the basis (v_L, ω)), M̄, V̄_m and B̄ are derived.

Run: python examples/own_platform.py
"""

from __future__ import annotations

import sympy as sp

import nnstab_sym as ns
from nnstab_sym.model.platforms import point_force_column


def wheeled_base() -> ns.Platform:
    x, y, th = sp.symbols("x_c y_c theta", real=True)  # real=True: the derivation needs real symbols
    xd, yd, thd = sp.symbols(r"\dot{x}_c \dot{y}_c \dot{\theta}", real=True)
    m, Iz, Iw, R, r = sp.symbols("m I I_w R r", positive=True)
    vL, w = sp.symbols("v_L omega", real=True)
    tR, tL = sp.symbols(r"\tau_R \tau_L", real=True)
    v = xd * sp.cos(th) + yd * sp.sin(th)
    T = m * (xd**2 + yd**2) / 2 + Iz * thd**2 / 2 + Iw / 2 * (((v + R * thd) / r) ** 2 + ((v - R * thd) / r) ** 2)
    A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])  # rolling without slipping
    q = (x, y, th)
    heading = sp.Matrix([sp.cos(th), sp.sin(th)])
    right = sp.Matrix([x + R * sp.sin(th), y - R * sp.cos(th)])
    left = sp.Matrix([x - R * sp.sin(th), y + R * sp.cos(th)])
    B = sp.Matrix.hstack(point_force_column(right, heading, q), point_force_column(left, heading, q)) / r
    return ns.Platform(name="wheeled", title="Differential drive with wheel inertia", q=q, qd=(xd, yd, thd),
                       nu=(vL, w), nu_def=sp.Matrix([v, thd]),  # what v_L and ω are: S is derived in that basis
                       tau=(tR, tL), kinetic_energy=T, A=A, B=B, positive=(m, Iz, Iw, R, r),
                       params={m: 10.0, Iz: 5.0, Iw: 0.02, R: 0.5, r: 0.05}, angles=(th,))


def main() -> int:
    d = ns.check_platform(wheeled_base())
    print("M̄ =", sp.simplify(d.model.Mbar))
    for r in d.results:
        print(f"{r.claim.id:32s} {r.verdict:16s} ({r.method})")
    print("all structural claims hold:", d.structural_ok)
    return 0 if d.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
