"""User story 3 — your own claim: an inequality over derived expressions, checked three ways.

The claim: the first four terms of (54) — the kinematic part of V̇ with (52) substituted, *derived*
by the toolkit, not typed in — are negative wherever ‖(e1, e4, e3, e5)‖ ≥ 1/2 in the unit box.
The derivation says exactly when: k1 > k2/4 and k3 > 1/4. So at (k1, k2, k3) = (3, 8, 2) the claim
holds, and at k1 = 1.5 < k2/4 it fails; each verdict carries its guarantee label
(sampling: statistical, IPOPT: falsification, Arb branch and bound: sound).

Run: python examples/own_claim.py
"""

from __future__ import annotations

import sympy as sp

import nnstab_sym as ns
from nnstab_sym.model import lyapunov as ly
from nnstab_sym.model.symbols import e1, e3, e4, e5, k1, k2, k3


def claim(gains: dict[sp.Symbol, float], expected: str) -> ns.Inequality:
    e = (e1, e4, e3, e5)
    return ns.Inequality(
        id=f"mine.54@k1={gains[k1]}", equations=("53", "54"),
        statement="(54)'s first four terms < 0 for ‖e‖ ≥ 1/2", variables=e,
        margin=-ly.kinematic_54().subs(gains),           # must be > 0
        domain=((-1.0, 1.0),) * 4,
        premise=sum(v**2 for v in e) - sp.Rational(1, 4),  # where it must hold: premise ≥ 0
        expected=expected)


def main() -> int:
    print("derived exact conditions (each > 0):", ly.negative_definite_conditions())
    ok = True
    for gains, expected in (({k1: 3.0, k2: 8.0, k3: 2.0}, "holds"), ({k1: 1.5, k2: 8.0, k3: 2.0}, "fails")):
        for r in ns.verify_claim(claim(gains, expected), samples=20_000, seed=1):
            cx = f" counterexample {r.counterexample}" if r.counterexample else ""
            print(f"{r.claim.id:16s} {r.method:13s} [{r.guarantee}] {r.verdict}{cx}")
            ok &= r.verdict in (expected, "undecided")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
