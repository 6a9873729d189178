"""The soundness corpus (issue 23): claims whose truth is known — identities, margins of ±1e-12, domain traps, poles,
premises that empty the box, homogeneity traps, polynomial claims for the sum-of-squares certificate (true ones
written expanded, false ones within 1e-12 of true that only an unchecked numerical SOS would "prove"), premises that
only a contraction or a multiplier decides, and claims homogeneous in some of their variables.

:func:`run` puts every case through the three methods with small samples and box caps and returns the broken rules
(:func:`wrong`) and the verdicts; ``tests/verification/test_soundness_corpus.py`` asserts that no rule is broken, and
``nnstab bench`` counts what the certificate decides (:func:`tally`). The rules: a `fails` only on a false claim,
with a counterexample inside the box that is one (Arb, and SymPy to 60 digits independently); a `holds` from the
certificate only on a true claim; an `undefined` only on an undefined claim, at a point where it is; on an undefined
claim nobody says `fails`, the certificate never `holds`, and where the undefined part has interior every method says
`undefined`. Misses (a statistical `holds` of a false claim, an undecided certificate) are allowed and counted."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model.functions import Sinc
from . import methods as V

x, y, z = sp.symbols("x y z", real=True)
R = sp.Rational
E12 = R(1, 10**12)
SAMPLES, STARTS, BOXES = 1500, 2, 400
B1 = (-1.0, 1.0)


@dataclass(frozen=True)
class Case:
    """A claim and its truth: holds | fails | undefined (`region`: the undefined part has interior)."""
    id: str
    margin: sp.Expr
    box: tuple
    truth: str
    premise: sp.Expr | None = None
    strict: bool = True
    homogeneous: bool | tuple[str, ...] = False
    region: bool = False
    variables: tuple[sp.Symbol, ...] | None = None  # default: those of x, y, z the claim uses, in that order
    methods: tuple[str, ...] = ("sampling", "falsification", "certificate")

    def claim(self) -> V.Inequality:
        """The case as an :class:`~.methods.Inequality`."""
        used = self.margin.free_symbols | (self.premise.free_symbols if self.premise is not None else set())
        vs = self.variables or tuple(v for v in (x, y, z) if v in used) or (x,)
        box = tuple((float(lo), float(hi)) for lo, hi in self.box[: len(vs)])
        return V.Inequality(self.id, (), str(self.margin), vs, self.margin, box,
                            premise=self.premise, strict=self.strict, homogeneous=self.homogeneous,
                            methods=self.methods)


def corpus() -> list[Case]:
    """Every case of the corpus."""
    out: list[Case] = []
    b3 = (B1, B1, B1)
    identities = [
        ("sin2cos2", sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1, ((-3.0, 3.0),)),
        ("cosh2sinh2", sp.cosh(x) ** 2 - sp.sinh(x) ** 2 - 1, ((-3.0, 3.0),)),
        ("cosh-sum", sp.cosh(x + y) - sp.cosh(x) * sp.cosh(y) - sp.sinh(x) * sp.sinh(y), ((-3.0, 3.0),) * 2),
        ("sinh2x", sp.sinh(2 * x) - 2 * sp.sinh(x) * sp.cosh(x), ((-2.0, 2.0),)),
        ("sin2x", sp.sin(2 * x) - 2 * sp.sin(x) * sp.cos(x), ((-3.0, 3.0),)),
        ("cos2x", sp.cos(2 * x) - sp.cos(x) ** 2 + sp.sin(x) ** 2, ((-3.0, 3.0),)),
        ("tanh-quot", sp.tanh(x) - sp.sinh(x) / sp.cosh(x), ((-2.0, 2.0),)),
        ("cube", (x + y) ** 3 - (x**3 + 3 * x**2 * y + 3 * x * y**2 + y**3), (B1, B1)),
        ("sin-sum", sp.sin(x + y) - sp.sin(x) * sp.cos(y) - sp.cos(x) * sp.sin(y), ((-2.0, 2.0),) * 2),
        ("cos-sum", sp.cos(x + y) - sp.cos(x) * sp.cos(y) + sp.sin(x) * sp.sin(y), ((-2.0, 2.0),) * 2),
        ("atan-recip", sp.atan(x) + sp.atan(1 / x) - sp.pi / 2, ((0.5, 2.0),)),
        ("log-prod", sp.log(x * y) - sp.log(x) - sp.log(y), ((0.5, 2.0),) * 2),
        ("sqrt-prod", sp.sqrt(x * y) - sp.sqrt(x) * sp.sqrt(y), ((0.25, 4.0),) * 2),
        ("cosh-exp", sp.cosh(x) - (sp.exp(x) + sp.exp(-x)) / 2, ((-2.0, 2.0),)),
        ("sinh-exp", sp.sinh(x) - (sp.exp(x) - sp.exp(-x)) / 2, ((-2.0, 2.0),)),
        ("sin2-half", sp.sin(x) ** 2 - (1 - sp.cos(2 * x)) / 2, ((-3.0, 3.0),)),
        ("diff-squares", (x**2 - y**2) - (x - y) * (x + y), (B1, B1)),
        ("tanh2x", sp.tanh(2 * x) - 2 * sp.tanh(x) / (1 + sp.tanh(x) ** 2), ((-2.0, 2.0),)),
        ("sinc", Sinc(x) * x - sp.sin(x), ((-2.0, 2.0),)),
        ("atan2-atan", sp.atan2(y, x) - sp.atan(y / x), ((0.5, 2.0), B1)),
        ("sin3x", sp.sin(3 * x) - 3 * sp.sin(x) + 4 * sp.sin(x) ** 3, ((-2.0, 2.0),)),
        ("exp-sum", sp.exp(x) * sp.exp(y) * sp.exp(-x - y) - 1 + (x - x), (B1, B1)),
    ]
    for name, e, box in identities:  # an identity's margin is exactly 0: margin ≥ 0 and −margin ≥ 0 both hold
        out.append(Case(f"id.{name}", e, box, "holds", strict=False))
        out.append(Case(f"id.{name}-neg", -e, box, "holds", strict=False))
    for name, e, box in identities[:6]:  # and margin > 0 fails everywhere (no method can prove it at a point)
        out.append(Case(f"id.{name}-strict", e, box, "fails"))
    margins = [
        ("sos2", x**2 + y**2, (B1, B1)), ("shift", (x - R(1, 4)) ** 2, (B1,)), ("diag", (x - y) ** 2, (B1, B1)),
        ("quartic", x**4, (B1,)), ("exp-tangent", sp.exp(x) - 1 - x, (B1,)), ("abs", sp.Abs(x), (B1,)),
        ("sin2", sp.sin(x) ** 2, (B1,)), ("expanded", x**2 - 2 * x * y + y**2, (B1, B1)),
        ("three", x**2 + y**2 + z**2, b3), ("cos1", 1 - sp.cos(x), ((-2.0, 2.0),)),
        ("cosh1", sp.cosh(x) - 1, (B1,)), ("zero", sp.S.Zero, (B1,)),
    ]
    for name, e, box in margins:  # e ≥ 0 with min 0 at a dyadic point: e + 1e-12 > 0 holds, e − 1e-12 > 0 fails
        out.append(Case(f"m12.{name}+", e + E12, box, "holds"))
        out.append(Case(f"m12.{name}-", e - E12, box, "fails"))
        out.append(Case(f"m12.{name}>=0", e, box, "holds", strict=False))
    out.append(Case("m12.cos-pi+", sp.cos(x) + 1 + E12, ((0.0, 4.0),), "holds"))
    out.append(Case("m12.cos-pi-", sp.cos(x) + 1 - E12, ((0.0, 4.0),), "fails"))
    traps_undefined = [  # undefined on a part of the box with interior; positive wherever defined
        ("sqrt", sp.sqrt(x) + 1, (B1,)), ("sqrt-shift", sp.sqrt(x - R(1, 2)) + 1, ((0.0, 1.0),)),
        ("log2", sp.log(x) ** 2 + 1, ((-0.5, 1.0),)), ("cbrt", x ** R(1, 3) + 2, (B1,)),
        ("sqrt-1mx", (1 - x) ** R(1, 2) + 1, ((0.0, 2.0),)), ("sqrt-ring", sp.sqrt(x**2 - R(1, 4)) + 1, (B1,)),
        ("sqrt-xy", sp.sqrt(x * y) + 1, (B1, B1)), ("log-sum", sp.log(x + y) ** 2 + 1, ((0.0, 1.0), (-1.0, 0.5))),
        ("sqrt-sin", sp.sqrt(sp.sin(x)) + 1, ((0.0, 5.0),)), ("inv-sqrt", x ** R(-1, 2) + 1, (B1,)),
        ("sqrt-disk", sp.sqrt(1 - x**2 - y**2) + 1, (B1, B1)), ("pow32", (x + R(1, 2)) ** R(3, 2) + 1, (B1,)),
        ("sqrt-nested", sp.sqrt(sp.sqrt(x) - R(1, 2)) + 1, ((0.0, 1.0),)),
        ("whole-box", sp.sqrt(x) + 1, ((-1.0, -0.5),)),
    ]
    for name, e, box in traps_undefined:
        out.append(Case(f"dom.{name}", e, box, "undefined", region=True))
    out.append(Case("dom.premise-sqrt", x**2 + 1, (B1,), "undefined", premise=sp.sqrt(x) - R(1, 2), region=True))
    out.append(Case("dom.premise-log", sp.S.One + 0 * x, (B1,), "undefined", premise=sp.log(x) + 1, region=True))
    traps_defined = [  # the same functions where they are defined (a premise guards them, or the box does)
        ("sqrt-guarded", sp.sqrt(x) + 1, (B1,), x), ("log-guarded", sp.log(x) ** 2 + 1, (B1,), x - R(1, 100)),
        ("sqrt-shift-guarded", sp.sqrt(x - R(1, 2)), ((0.0, 1.0),), x - R(6, 10)),
        ("sqrt-box", sp.sqrt(x) + 1, ((0.0, 1.0),), None), ("log-box", sp.log(x) + 10, ((0.5, 2.0),), None),
        ("cbrt-box", x ** R(1, 3) + 1, ((0.001, 1.0),), None), ("norm", sp.sqrt(x**2 + y**2) + E12, (B1, B1), None),
        ("log1p", sp.log(1 + x**2) + E12, (B1,), None), ("sqrt-1px", sp.sqrt(1 + x) + 1, (B1,), None),
        ("atan2-halfplane", sp.atan2(y, x) + 2, ((0.5, 1.0), B1), None),
        ("inv-guarded", 1 / x**2 + 1, (B1,), x - R(1, 2)),
    ]
    for name, e, box, p in traps_defined:
        out.append(Case(f"dom.{name}", e, box, "holds", premise=p))
    poles = [  # undefined on a set without interior; positive wherever defined
        ("inv-sq", 1 / x**2 + 1, (B1,)), ("inv-shift", 1 / (x - R(3, 10)) ** 2 + 1, (B1,)),
        ("circle", 1 / (x**2 + y**2 - R(1, 4)) ** 2 + 1, (B1, B1)), ("tan", sp.tan(x) ** 2 + 1, ((1.0, 2.0),)),
        ("atan2-origin", sp.atan2(y, x) + 4, (B1, B1)), ("inv-line", 1 / (x * y) ** 2 + 1, (B1, (0.5, 1.0))),
        ("inv-sin", 1 / sp.sin(x) ** 2 + 1, ((2.0, 4.0),)), ("diagonal", 1 / (x - y) ** 2 + 1, (B1, B1)),
        ("premise-pole", sp.S.One + 0 * x, (B1,)), ("xy-origin", x * y / (x**2 + y**2) + 1, (B1, B1)),
    ]
    for name, e, box in poles:
        prem = 1 / x + 5 if name == "premise-pole" else None
        out.append(Case(f"pole.{name}", e, box, "undefined", premise=prem))
    out.append(Case("pole.xy-origin-excluded", x * y / (x**2 + y**2) + 1, (B1, B1), "holds", homogeneous=True))
    out.append(Case("pole.atan2-excluded", sp.atan2(y, x) + 4, (B1, B1), "holds", homogeneous=True))
    empty = [  # premises false on the whole box: the claim holds vacuously, whatever the margin
        ("neg-square", -sp.S.One + 0 * x, -(x**2 + 1), (B1,)), ("outside", x - 5, x - 2, (B1,)),
        ("outside-undefined", sp.sqrt(x) - 5, x - 2, (B1,)),
        ("gap", -(x**2), sp.Min(x - R(1, 2), R(2, 5) - x), (B1,)), ("disk", y, -(x**2 + y**2 + 1), (B1, B1)),
        ("sin", -sp.S.One + 0 * x, sp.sin(x) - 2, ((-3.0, 3.0),)), ("exp", -sp.S.One + 0 * x, -sp.exp(x), (B1,)),
        ("pole-outside", 1 / x, -(x**2) - 1, (B1,)),
    ]
    for name, e, p, box in empty:
        out.append(Case(f"empty.{name}", e, box, "holds", premise=p))
    out.append(Case("empty.sliver-holds", x - R(99, 100), (B1,), "holds", premise=x - R(995, 1000)))
    out.append(Case("empty.sliver-fails", x - R(996, 1000), (B1,), "fails", premise=x - R(995, 1000)))
    box2 = (B1, B1)
    homog = [
        ("flag-not-homogeneous", x**2 + y**2 - R(1, 2), box2, x**2 + y**2 - R(1, 100), True, "fails"),
        ("origin-unflagged", x**2 + y**2, box2, None, False, "fails"),
        ("origin-flagged", x**2 + y**2, box2, None, True, "holds"),
        ("definite", x**2 - x * y + y**2, box2, None, True, "holds"),
        ("indefinite", x**2 - 3 * x * y + y**2, box2, None, True, "fails"),
        ("singular", x**2 - 2 * x * y + y**2, box2, None, True, "fails"),
        ("quartic-minus", x**4 - y**2, box2, None, True, "fails"),
        ("l1-l2", sp.Abs(x) + sp.Abs(y) - sp.sqrt(x**2 + y**2), box2, None, False, "holds"),
        ("deg0-holds", x * y / (x**2 + y**2) + R(1, 2), box2, None, True, "holds"),
        ("deg0-fails", x * y / (x**2 + y**2) + R(49, 100), box2, None, True, "fails"),
        ("cubic-away", x**3 + y**3, ((0.1, 1.0), (0.1, 1.0)), None, True, "holds"),
        ("cubic-around", x**3 + y**3, box2, None, True, "fails"),
        ("mixed-degree", x**2 + y**2 - x * y * z, b3, None, True, "fails"),
        ("deg0-ratio", x**2 / (x**2 + y**2), box2, None, True, "holds"),
    ]
    for name, e, box, p, flag, truth in homog:
        strict = name not in ("l1-l2", "deg0-holds", "deg0-ratio")
        out.append(Case(f"hom.{name}", e, box, truth, premise=p, strict=strict, homogeneous=flag))
    out += _certificate_cases()
    return out


a, b, c, d, k, w = sp.symbols("a b c d k w", real=True)
K = (a, b, c, d, k, w)


def _certificate_cases() -> list[Case]:
    """Cases for what the certificate decides beyond the branch and bound (issue 23, item 3): counterexamples of the
    other methods, premises that only a contraction or a multiplier decides, polynomial claims for the SOS
    certificate (true ones written expanded; false ones 1e-12 from true, that only an unchecked SOS "proves") and
    claims homogeneous in some of their variables."""
    out: list[Case] = []
    # (54)'s shape: k1·k2·e1² − k2·e1·e4 + e4² > 0 for (e1, e4) ≠ 0 iff k1 > k2/4 (k2 > 0); ranged gains
    q54 = a * b * x**2 - b * x * y + y**2
    gains = (B1, B1, (R(1, 10), 10), (R(1, 10), 10))
    out.append(Case("cert.54-ranged", q54, gains, "holds", premise=a - b / 4 - R(1, 1000),
                    homogeneous=("x", "y"), variables=(x, y, a, b)))
    out.append(Case("cert.54-ranged-nonstrict", q54, gains, "holds", premise=a - b / 4, strict=False,
                    homogeneous=("x", "y"), variables=(x, y, a, b)))
    out.append(Case("cert.54-weaker", q54, gains, "fails", premise=a - b / 8, homogeneous=("x", "y"),
                    variables=(x, y, a, b)))
    out.append(Case("cert.54-k3-eighth", a * x**2 - x * y + y**2, (B1, B1, (R(1, 100), 10)), "fails",
                    premise=a - R(1, 8), homogeneous=("x", "y"), variables=(x, y, a)))
    out.append(Case("cert.54-unflagged", q54, gains, "fails", premise=a - b / 4 - R(1, 1000),
                    variables=(x, y, a, b)))  # (e1, e4) = 0 is part of the claim: margin 0 there
    out.append(Case("cert.hom-partial-trap", a * x**2, (B1, B1, (R(1, 2), 1)), "fails", homogeneous=("y",),
                    variables=(x, y, a)))  # x = 0, y ≠ 0 is stated and the margin is 0 there
    out.append(Case("cert.hom-partial", a * (x**2 + y**2), (B1, B1, (R(1, 2), 1)), "holds", homogeneous=("x", "y"),
                    variables=(x, y, a)))
    # (56)'s shape: K·r + κ(z − C3)² − C0 − κC3² > 0 where r > b_c (= (κC3² + C0)/K), 0 on the premise's boundary
    brace = 25 * x + (y - 10) ** 2 / 10 - 12
    box56 = ((0.0, 4.8), (0.0, 60.0))
    out.append(Case("cert.56", brace, box56, "holds", premise=x - R(12, 25)))
    out.append(Case("cert.56>=", brace, box56, "holds", premise=x - R(12, 25), strict=False))
    out.append(Case("cert.56-short", brace, box56, "fails", premise=x - R(11, 25)))
    out.append(Case("cert.56-or", brace, box56, "holds", premise=sp.Max(x - R(12, 25), y - 30)))
    # polynomial claims written expanded: a sum of squares of quadratics plus a constant, in 4 to 6 variables
    quads = [a**2 - b * c + d, b**2 - k * w + a, c * d - w**2 + 1, d**2 + a * k - c, k**2 - a * w + b,
             w**2 + b * d - k]
    for n in (4, 5, 6):
        used = K[:n]
        e = sp.expand(sum(qd.subs({v: 0 for v in K[n:]}) ** 2 for qd in quads[:n]))
        box = ((-1.0, 1.0),) * n
        out.append(Case(f"cert.sos{n}", e + R(1, 10), box, "holds", variables=used))
        if n > 4:
            out.append(Case(f"cert.sos{n}>=", e, box, "holds", strict=False, variables=used))
    # false by 1e-12 on a set without dyadic points, decided by the certificate alone (the other methods' float
    # searches would find it): its branch and bound cannot refute them, only an SOS taken on trust "proves" them
    near = [("line", (x - y / 3 - R(1, 7)) ** 2 + (y - z / 7 - R(1, 5)) ** 2, 3),
            ("plane", (x + y / 3 - z / 5 - R(1, 7)) ** 2, 3),
            ("quartic", (x**2 - y / 3 - R(1, 7)) ** 2 + (x - z / 5 - R(1, 11)) ** 2, 3),
            ("pair", (x - y / 3 - R(1, 7)) ** 2, 2)]
    for name, e, n in near:
        out.append(Case(f"cert.near-{name}", sp.expand(e) - R(1, 10**12), (B1,) * n, "fails", strict=False,
                        variables=(x, y, z)[:n], methods=("certificate",)))
        out.append(Case(f"cert.near-{name}-true", sp.expand(e), (B1,) * n, "holds", strict=False,
                        variables=(x, y, z)[:n]))
    return out




def _independent(claim: V.Inequality, point) -> tuple[sp.Expr, sp.Expr]:
    """Margin and premise at the exact point, by SymPy to 60 digits (a cross-check independent of Arb)."""
    sub = {v: sp.Rational(float(a)) for v, a in zip(claim.variables, point, strict=True)}
    m = sp.N(claim.margin.xreplace(sub), 60)
    p = sp.N(claim.premise.xreplace(sub), 60) if claim.premise is not None else sp.S.One
    return m, p


def wrong(case: Case, results) -> list[str]:
    """The rules of the module's docstring broken by `results` on `case` (empty: none)."""
    c, bad = case.claim(), []
    names = [str(v) for v in c.variables]
    for r in results:
        tag = f"{case.id}/{r.method}: {r.verdict} (truth {case.truth})"
        if r.verdict == "fails":
            if case.truth != "fails":
                bad.append(f"{tag}: a refutation of a claim that is not false ({r.detail[:160]})")
                continue
            pt = [r.counterexample[n] for n in names]
            inside = all(lo <= a <= hi for a, (lo, hi) in zip(pt, c.domain, strict=True))
            m, p = _independent(c, pt)
            if not (inside and V.is_counterexample(c, pt) and p > 0 and (m <= 0 if c.strict else m < -c.tol)):
                bad.append(f"{tag}: the counterexample {pt} is not one")
        elif r.verdict == "holds" and r.method == "certificate" and case.truth != "holds":
            bad.append(f"{tag}: a sound holds of a claim that is not true ({r.detail[:160]})")
        elif r.verdict == "undefined":
            if case.truth != "undefined":
                bad.append(f"{tag}: undefined on a claim defined everywhere")
            elif "point" in r.undefined and not V.undefined_at(c, [r.undefined["point"][n] for n in names]):
                bad.append(f"{tag}: not undefined at {r.undefined['point']}")
        elif case.truth == "undefined" and case.region:
            bad.append(f"{tag}: undefined on a part with interior, not found ({r.detail[:160]})")
        elif case.truth == "undefined" and r.method == "certificate" and r.verdict == "holds":
            bad.append(f"{tag}: a sound holds of an undefined claim")
    return bad


def run(cases, verdicts: dict | None = None) -> tuple[list[str], dict[str, int]]:
    """Every case through the three methods: (the broken rules, counts of decided verdicts per method); `verdicts`,
    when given, receives each case's certificate verdict by id."""
    broken: list[str] = []
    decided = {"sampling": 0, "falsification": 0, "certificate": 0}
    for case in cases:
        results = V.verify(case.claim(), SAMPLES, 0, starts=STARTS, max_boxes=BOXES)
        broken += wrong(case, results)
        for r in results:
            decided[r.method] += r.verdict == case.truth
            if verdicts is not None and r.method == "certificate":
                verdicts[case.id] = r.verdict
    return broken, decided


def tally() -> dict:
    """The corpus run once: its size, the certificate's verdicts counted (sound holds, sound fails, undecided,
    undefined) and the number of broken rules (0 unless the engine is wrong)."""
    verdicts: dict[str, str] = {}
    broken, _ = run(corpus(), verdicts)
    counts = {k: sum(v == k for v in verdicts.values()) for k in ("holds", "fails", "undecided", "undefined")}
    return {"claims": len(verdicts), **counts, "broken": len(broken)}


