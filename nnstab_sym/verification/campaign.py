"""`nnstab verify`: campaign files (TOML), running them, and their report."""

from __future__ import annotations

import json
import math
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

from ..errors import UsageError  # noqa: E402
from ..model import lyapunov as ly  # noqa: E402
from ..model.symbols import e1, e3, e4, e5, k1, k2, k3  # noqa: E402
from ..paths import display_path  # noqa: E402
from ..simulation.figures import STYLE, png_bytes  # noqa: E402
from ..simulation.scenario import load as load_scenario  # noqa: E402
from . import lyapunov_claims as lc  # noqa: E402
from . import trajectory_claims as tc  # noqa: E402
from .methods import Inequality, MethodResult, certificate, sampling, verify  # noqa: E402

KEYS = {"name", "description", "seed", "samples", "falsification_starts", "certificate_max_boxes", "gains",
        "constants", "slack", "claims", "mutants", "gain_map", "trajectories", "domains"}


@dataclass
class Campaign:
    name: str
    description: str = ""
    seed: int = 0
    samples: int = 1_000_000
    starts: int = 8
    max_boxes: int = 200_000
    gains: dict[str, float] = field(default_factory=lambda: {"k1": 10.0, "k2": 5.0, "k3": 4.0})
    constants: dict[str, float] = field(default_factory=lambda: {"K4min": 25.0, "C0": 2.0, "C1": 1.0,
                                                                 "kappa": 0.1, "Z_M": 10.0})
    slack: float = 0.01
    claims: list[str] = field(default_factory=list)
    mutants: bool = True
    gain_map: dict | None = None
    trajectories: dict[str, str] = field(default_factory=dict)
    domains: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    source: str = "<campaign>"


def registry(c: Campaign) -> dict[str, Callable[[], Inequality]]:
    return {
        "t1.54": lambda: lc.claim_54(c.gains),
        "t1.54-A4": lc.claim_54_assumption4,
        "t1.55-57": lambda: lc.claim_55_57(c.constants, c.slack),
        "ly.67": lambda: lc.claim_67(c.gains),
        "ly.61-67": lambda: lc.claim_61(c.gains),
        "struct.tricycle.skew": lambda: lc.claim_skew("tricycle"),
        "struct.diffdrive.skew": lambda: lc.claim_skew("diffdrive"),
        "nn.50": lc.claim_50,
        "struct.tricycle.Mbar-spd": lambda: lc.claim_mbar_spd("tricycle"),
        "struct.diffdrive.Mbar-spd": lambda: lc.claim_mbar_spd("diffdrive"),
    }


TRAJECTORY_CLAIMS = {"traj.67": tc.lyapunov_along, "traj.rho": tc.rho_decay}


def _num(src, key, v, positive=False, integer=False):
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise UsageError(f"{src}: {key} must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise UsageError(f"{src}: {key} must be positive, got {v!r}")
    if integer and int(v) != v:
        raise UsageError(f"{src}: {key} must be an integer, got {v!r}")
    return v


def parse(data: dict, src: str) -> Campaign:
    extra = sorted(set(data) - KEYS)
    if extra:
        raise UsageError(f"{src}: unknown field {extra[0]}")
    if "name" not in data:
        raise UsageError(f"{src}: missing field name")
    c = Campaign(name=str(data["name"]), description=str(data.get("description", "")), source=src)
    if "seed" in data:
        c.seed = int(_num(src, "seed", data["seed"], integer=True))
    for key, attr in (("samples", "samples"), ("falsification_starts", "starts"),
                      ("certificate_max_boxes", "max_boxes")):
        if key in data:
            setattr(c, attr, int(_num(src, key, data[key], positive=True, integer=True)))
    for key in ("gains", "constants"):
        if key in data:
            table = data[key]
            if not isinstance(table, dict):
                raise UsageError(f"{src}: {key} must be a table")
            for k, v in table.items():
                if k not in getattr(c, key):
                    raise UsageError(f"{src}: unknown field {key}.{k}")
                getattr(c, key)[k] = float(_num(src, f"{key}.{k}", v, positive=True))
    if "slack" in data:
        c.slack = float(_num(src, "slack", data["slack"], positive=True))
    known = set(registry(c)) | set(TRAJECTORY_CLAIMS)
    c.claims = list(data.get("claims", sorted(known)))
    for cid in c.claims:
        if cid not in known:
            raise UsageError(f"{src}: unknown claim id {cid!r} (known: {', '.join(sorted(known))})")
    c.mutants = bool(data.get("mutants", True))
    c.gain_map = data.get("gain_map")
    c.trajectories = dict(data.get("trajectories", {}))
    for cid in c.trajectories:
        if cid not in TRAJECTORY_CLAIMS:
            raise UsageError(f"{src}: unknown trajectory claim {cid!r}")
    for cid in c.claims:
        if cid in TRAJECTORY_CLAIMS and cid not in c.trajectories:
            raise UsageError(f"{src}: claim {cid} needs trajectories.{cid} = 'scenario file'")
    c.domains = dict(data.get("domains", {}))
    for cid, dom in c.domains.items():
        if cid not in registry(c):
            raise UsageError(f"{src}: domains.{cid}: unknown claim id")
        for var, rng in dom.items():
            if not (isinstance(rng, list) and len(rng) == 2):
                raise UsageError(f"{src}: domains.{cid}.{var} must be [lo, hi]")
            lo, hi = (_num(src, f"domains.{cid}.{var}", v) for v in rng)
            if not lo < hi:
                raise UsageError(f"{src}: domains.{cid}.{var} is empty or inverted: [{lo}, {hi}]")
    return c


def load(path: str | Path) -> Campaign:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError(f"campaign file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: malformed TOML: {exc}") from None
    return parse(data, str(path))


def _with_domain(claim: Inequality, dom: dict[str, list[float]], src: str) -> Inequality:
    names = [str(v) for v in claim.variables]
    new = list(claim.domain)
    for var, (lo, hi) in dom.items():
        if var not in names:
            raise UsageError(f"{src}: domains.{claim.id}: claim has no variable {var}")
        new[names.index(var)] = (float(lo), float(hi))
    return replace(claim, domain=tuple(new))


@dataclass
class CampaignResult:
    campaign: Campaign
    results: list[MethodResult]
    mutant_results: list[MethodResult]
    gain_map: dict | None

    @property
    def ok(self) -> bool:
        return all(r.as_expected for r in self.results + self.mutant_results)

    def summary(self) -> dict:
        mut = self.mutant_results
        killed = [r for r in mut if r.verdict == "fails" and r.counterexample]
        true_runs = [r for r in self.results if r.claim.expected == "holds"]
        false_alarms = [r for r in true_runs if r.verdict == "fails"]
        return {"claims_methods": len(self.results), "as_expected": sum(r.as_expected for r in self.results),
                "mutant_methods": len(mut), "mutants_killed": len(killed),
                "kill_rate": len(killed) / len(mut) if mut else None,
                "true_claim_methods": len(true_runs), "false_alarms": len(false_alarms),
                "false_alarm_rate": len(false_alarms) / len(true_runs) if true_runs else None}


def _progress(i: int, n: int, text: str) -> None:
    if sys.stderr.isatty():
        bar = "#" * int(30 * i / n)
        print(f"\r[{bar:<30}] {i}/{n} {text[:40]:<40}", end="", file=sys.stderr, flush=True)


def run(c: Campaign) -> CampaignResult:
    reg = registry(c)
    claims = [cid for cid in c.claims if cid in reg]
    trajs = [cid for cid in c.claims if cid in TRAJECTORY_CLAIMS]
    muts = lc.mutants(c.gains, c.constants, c.slack) if c.mutants else []
    steps = len(claims) + len(trajs) + len(muts) + (1 if c.gain_map else 0)
    done = 0
    results: list[MethodResult] = []
    for cid in claims:
        claim = reg[cid]()
        if cid in c.domains:
            claim = _with_domain(claim, c.domains[cid], c.source)
        try:
            claim.check()
        except ValueError as exc:
            raise UsageError(f"{c.source}: {exc}") from None
        n = c.samples if len(claim.variables) < 16 else max(1000, c.samples // 50)
        results += verify(claim, n, c.seed, c.starts, c.max_boxes)
        done += 1
        _progress(done, steps, cid)
    for cid in trajs:
        results.append(TRAJECTORY_CLAIMS[cid](load_scenario(c.trajectories[cid])))
        done += 1
        _progress(done, steps, cid)
    mutant_results: list[MethodResult] = []
    for m in muts:
        n = c.samples if len(m.variables) < 16 else max(1000, c.samples // 50)
        mutant_results += verify(m, n, c.seed, c.starts, c.max_boxes)
        done += 1
        _progress(done, steps, m.id)
    gmap = gain_map(c) if c.gain_map else None
    if sys.stderr.isatty():
        print(file=sys.stderr)
    return CampaignResult(c, results, mutant_results, gmap)


def gain_map(c: Campaign) -> dict:
    """(54) over a (k1, k2) grid with k3 fixed: sampling and certificate against k1 > k2/4."""
    g = c.gain_map
    n = int(g.get("n", 12))
    k1s = np.linspace(*g.get("k1", [0.1, 3.0]), n)
    k2s = np.linspace(*g.get("k2", [0.1, 10.0]), n)
    kk3 = float(g.get("k3", c.gains["k3"]))
    samp = np.zeros((n, n), dtype=int)
    cert = np.zeros((n, n), dtype=int)  # 1 holds, -1 fails, 0 undecided
    code = {"holds": 1, "fails": -1, "undecided": 0}
    for i, a in enumerate(k1s):
        for j, b in enumerate(k2s):
            claim = lc.claim_54({"k1": float(a), "k2": float(b), "k3": kk3})
            samp[i, j] = code[sampling(claim, int(g.get("samples", 4000)), c.seed).verdict]
            cert[i, j] = code[certificate(claim, max_boxes=int(g.get("max_boxes", 4000))).verdict]
    symbolic = np.array([[1 if (a > b / 4 and kk3 > 0.25) else -1 for b in k2s] for a in k1s])
    return {"k1": k1s.tolist(), "k2": k2s.tolist(), "k3": kk3, "sampling": samp.tolist(),
            "certificate": cert.tolist(), "symbolic": symbolic.tolist(),
            "sampling_agrees": float(np.mean(samp == symbolic)),
            "certificate_contradicts": int(np.sum((cert != 0) & (cert != symbolic))),
            "certificate_undecided": int(np.sum(cert == 0))}


# ---------------------------------------------------------------- report
def vdot_plane(c: Campaign, rc: float = 0.2) -> bytes:
    """V̇ of (62) over (e1, e3) at e_c = rc(0.6, 0.8), the b13 circle, and where V̇ ≥ 0."""
    gains = {k1: c.gains["k1"], k2: c.gains["k2"], k3: c.gains["k3"]}
    f = sp.lambdify((e1, e3, e4, e5), ly.V_dot_closed_loop().subs(gains), "numpy")
    b13 = float(ly.b13().subs(gains).subs(ly.r_c, rc))
    g = np.linspace(-1.5 * b13, 1.5 * b13, 301)
    E1, E3 = np.meshgrid(g, g)
    Z = f(E1, E3, 0.6 * rc, 0.8 * rc)
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(5.2, 4.6))
        cs = ax.contourf(E1, E3, Z, levels=30, cmap="RdBu_r")
        fig.colorbar(cs, ax=ax, label="V̇")
        ax.contour(E1, E3, Z, levels=[0], colors="k", linewidths=1.0)
        pos = Z >= 0
        ax.plot(E1[pos][::7], E3[pos][::7], ".", ms=1.5, color="orange", label="V̇ ≥ 0")
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(b13 * np.cos(th), b13 * np.sin(th), "g--", label=f"b13 = {b13:.3g} (67)")
        ax.set_xlabel("e1")
        ax.set_ylabel("e3")
        ax.set_aspect("equal")
        ax.set_title(f"V̇ over (e1, e3), e_c = {rc}·(0.6, 0.8)")
        ax.legend(fontsize=7, loc="upper right")
        return png_bytes(fig)


def gain_map_png(gm: dict) -> bytes:
    k1s, k2s = np.array(gm["k1"]), np.array(gm["k2"])
    with plt.rc_context(STYLE):
        fig, axs = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
        cmap = matplotlib.colors.ListedColormap(["#d62728", "#bbbbbb", "#2ca02c"])
        for ax, key, title in ((axs[0], "sampling", "sampling"), (axs[1], "certificate", "certificate (sound)")):
            ax.pcolormesh(k2s, k1s, np.array(gm[key]), cmap=cmap, vmin=-1, vmax=1, shading="nearest")
            ax.plot(k2s, k2s / 4, "k-", lw=1.2, label="k1 = k2/4 (derived)")
            ax.set_xlabel("k2")
            ax.set_title(f"(54), k3 = {gm['k3']:g}: {title}")
            ax.set_ylim(k1s[0], k1s[-1])
        axs[0].set_ylabel("k1")
        axs[0].legend(fontsize=7)
        return png_bytes(fig)


def margins_png(results: list[MethodResult]) -> bytes:
    hs = [r for r in results if r.method == "sampling" and r.histogram]
    with plt.rc_context(STYLE):
        fig, axs = plt.subplots(len(hs), 1, figsize=(6, 1.6 * len(hs) + 0.5))
        axs = np.atleast_1d(axs)
        for ax, r in zip(axs, hs, strict=True):
            edges, counts = r.histogram
            ax.stairs(counts, edges, fill=True, alpha=0.6)
            ax.set_title(f"{r.claim.id}: sampled margin", fontsize=8)
        fig.tight_layout()
        return png_bytes(fig)


def trajectory_png(results: list[MethodResult]) -> bytes:
    tr = [r for r in results if r.claim.id == "traj.67"]
    rho = [r for r in results if r.claim.id == "traj.rho"]
    with plt.rc_context(STYLE):
        fig, axs = plt.subplots(2, 1, figsize=(6, 5))
        if tr:
            x = tr[0].extra
            axs[0].semilogy(x["t"], np.maximum(x["V"], 1e-14), lw=0.9, label="V(t) of (60)")
            axs[0].semilogy(x["t"][x["premise"]], np.maximum(x["V"][x["premise"]], 1e-14), ".", ms=1.5,
                            label="‖e13‖ > b13(‖e_c‖)")
            axs[0].legend(fontsize=7)
            axs[0].set_title(tr[0].claim.statement, fontsize=8)
        if rho:
            x = rho[0].extra
            axs[1].semilogy(x["t"], x["rho"], lw=0.9, label="ρ(η(t))")
            axs[1].semilogy(x["t"], x["C"] * np.exp(-x["lambda"] * x["t"]), "--",
                            label=f"C e^(−λt), λ = {x['lambda']:.3g}")
            axs[1].legend(fontsize=7)
            axs[1].set_xlabel("t (s)")
        fig.tight_layout()
        return png_bytes(fig)


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def markdown(cr: CampaignResult) -> str:
    c = cr.campaign
    s = cr.summary()
    out = [f"# Verification campaign `{c.name}`", "",
           f"Generated by `nnstab verify {display_path(c.source)}`; do not edit by hand. {c.description}", "",
           f"Seed {c.seed}; {c.samples} samples per claim (1/50 of that for claims of 16 or more variables); "
           f"IPOPT from the {c.starts} worst samples and 4 random points; at most {c.max_boxes} boxes per "
           f"certificate. Gains {c.gains}; Lemma 3 constants {c.constants}; slack {c.slack} on b_c, b_z.", "",
           "Guarantees: **sound** (Arb interval branch and bound; a `holds` is a proof on the stated box), "
           "**statistical** (no violation among the samples), **falsification** (IPOPT found no counterexample; "
           "not a proof), **trajectory** (one simulated run).", "",
           "## Claims", "",
           "| id | eq. | method | guarantee | verdict | expected | samples/boxes | violations | worst margin |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in cr.results:
        mark = "" if r.as_expected else " ⚠"
        out.append(f"| `{r.claim.id}` | {', '.join(r.claim.equations)} | {r.method} | {r.guarantee} | "
                   f"**{r.verdict}**{mark} | {r.claim.expected} | {r.samples} | {r.violations} | "
                   f"{_fmt(r.worst_margin)} |")
    out += ["", "### Details", ""]
    seen = set()
    for r in cr.results:
        if r.claim.id not in seen:
            seen.add(r.claim.id)
            out += [f"**`{r.claim.id}`** — {r.claim.statement}"
                    + (f" ({'; '.join(r.claim.assumptions)})" if r.claim.assumptions else "")
                    + (f". {r.claim.note}" if r.claim.note else ""), ""]
        ce = f" Counterexample: {json.dumps(r.to_json()['counterexample'])}." if r.counterexample else ""
        out += [f"- {r.method}: {r.detail}.{ce}"]
        if r is cr.results[-1] or cr.results[cr.results.index(r) + 1].claim.id != r.claim.id:
            out.append("")
    if cr.mutant_results:
        methods = ["sampling", "falsification", "certificate"]
        out += ["## Mutants (wrong claims the engine must reject)", "",
                "| mutant | statement | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
        by: dict[str, dict[str, MethodResult]] = {}
        for r in cr.mutant_results:
            by.setdefault(r.claim.id, {})[r.method] = r
        for mid, rs in by.items():
            cells = []
            for m in methods:
                r = rs.get(m)
                cells.append("—" if r is None else ("killed" if r.verdict == "fails" and r.counterexample
                                                    else f"**missed ({r.verdict})**"))
            out.append(f"| `{mid}` | {next(iter(rs.values())).claim.statement} | " + " | ".join(cells) + " |")
        out += ["", f"Kill rate: {s['mutants_killed']}/{s['mutant_methods']} method runs on mutants end in `fails` "
                f"with a counterexample. False alarms: {s['false_alarms']}/{s['true_claim_methods']} method runs "
                "on true claims end in `fails`.", ""]
    if cr.gain_map:
        gm = cr.gain_map
        out += ["## Gain map of (54)", "", "![gain map](gain_map.png)", "",
                f"Grid {len(gm['k1'])}×{len(gm['k2'])} over (k1, k2), k3 = {gm['k3']:g}: sampling agrees with the "
                f"derived condition k1 > k2/4 at {100 * gm['sampling_agrees']:.1f}% of the points; the certificate "
                f"contradicts it at {gm['certificate_contradicts']} points and is undecided at "
                f"{gm['certificate_undecided']} (its box budget runs out near the boundary).", ""]
    out += ["## Figures", "", "![V̇ plane](vdot_plane.png)", "", "![margins](margins.png)", "",
            "![trajectories](trajectories.png)", ""]
    return "\n".join(out)


def results_json(cr: CampaignResult) -> str:
    data = {"campaign": cr.campaign.name, "results": [r.to_json() for r in cr.results],
            "mutants": [r.to_json() for r in cr.mutant_results], "summary": cr.summary(),
            "gain_map": cr.gain_map}
    return json.dumps(data, indent=2, ensure_ascii=False) + "\n"


def files(cr: CampaignResult) -> dict[str, str | bytes]:
    out = {"report.md": markdown(cr), "results.json": results_json(cr), "vdot_plane.png": vdot_plane(cr.campaign),
           "margins.png": margins_png(cr.results), "trajectories.png": trajectory_png(cr.results)}
    if cr.gain_map:
        out["gain_map.png"] = gain_map_png(cr.gain_map)
    return out
