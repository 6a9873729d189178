"""Figures of a study (deterministic PNG bytes): the basin map over the initial pose, histograms of
the time to the ε-ball and of the final error (tracking: of the RMS position error after the transient
and of the time within the band), and the success rate per bin with Wilson intervals."""

from __future__ import annotations

import matplotlib
import numpy as np

from .figures import STYLE, png_bytes, subplots
from .study import StudyResult, bins, state_vars, wilson

MAX_THETA_PANELS = 4


def basin(r: StudyResult) -> bytes | None:
    """Success colour over the start (x, y), one panel per start θ (at most MAX_THETA_PANELS); a tracking design's
    start (x_c, y_c) coloured by the RMS position error after the transient, the reference curve drawn."""
    v = r.design.values
    sc = r.study.scenario
    xn, yn = list(state_vars(sc))[:2]
    if xn not in v or yn not in v:
        return None
    tracking = r.study.tracking
    th = v.get("theta", np.full(len(r.design.run), sc.pose[2]))
    thetas = np.unique(th)[:MAX_THETA_PANELS]
    ok = r.success
    stay = r.column("rms_position_error_after_transient" if tracking else "time_stays_in_eps_ball")
    with matplotlib.rc_context(STYLE):
        fig, axes = subplots(1, len(thetas), figsize=(3.6 * len(thetas), 3.6), squeeze=False)
        for ax, t0 in zip(axes[0], thetas, strict=True):
            sel = th == t0
            pts = ax.scatter(v[xn][sel & ok], v[yn][sel & ok], c=stay[sel & ok], cmap="viridis", s=40,
                            marker="s", vmin=np.nanmin(stay) if ok.any() else 0, vmax=np.nanmax(stay) if ok.any()
                            else 1)
            ax.scatter(v[xn][sel & ~ok], v[yn][sel & ~ok], c="tab:red", s=40, marker="x", label="fails")
            if tracking:
                f, ts = sc.curve.numeric(), np.linspace(0.0, sc.horizon, 400)
                ax.plot(f["x"](ts), f["y"](ts), color="0.6", lw=0.8)
            else:
                ax.plot([0], [0], "k+", ms=10)
            ax.set_title(f"start θ = {t0:.3g} rad")
            ax.set_xlabel("start x (m)")
            ax.set_aspect("equal")
        axes[0][0].set_ylabel("start y (m)")
        if ok.any():
            fig.colorbar(pts, ax=axes[0].tolist(), label="RMS position error after the transient (m)" if tracking
                         else "in the ε-ball from t (s)")
        if (~ok).any():
            axes[0][0].legend(loc="lower left", fontsize=7)
        fig.suptitle(f"{r.study.name}: basin of the band" if tracking else f"{r.study.name}: basin of the ε-ball")
        return png_bytes(fig)


def histograms(r: StudyResult) -> bytes:
    """Histograms of the time to enter the ε-ball (s) and of the final ‖e_p‖ (log bins, ε marked) over the runs;
    for a tracking design, of the time within the band (s) and of the RMS position error after the transient (log
    bins, the band marked)."""
    if r.study.tracking:
        return _histograms_tracking(r)
    te, ep = r.column("time_enter_eps_ball"), r.column("final_ep_norm")
    with matplotlib.rc_context(STYLE):
        fig, (a, b) = subplots(1, 2, figsize=(8, 3.2))
        t = te[~np.isnan(te)]
        if len(t):
            a.hist(t, bins=20, color="tab:blue")
        else:
            a.text(0.5, 0.5, "no run enters", ha="center", transform=a.transAxes)
        a.set_xlabel("time to enter the ε-ball (s)")
        a.set_ylabel("runs")
        e = ep[np.isfinite(ep) & (ep > 0)]
        if len(e):
            b.hist(e, bins=np.geomspace(e.min(), e.max() * (1 + 1e-9), 21), color="tab:orange")
            b.set_xscale("log")
        b.axvline(r.study.scenario.param_values()["eps"], color="k", ls="--", lw=0.8, label="ε")
        b.set_xlabel("final ‖e_p‖")
        b.legend(fontsize=7)
        fig.suptitle(f"{r.study.name}: {len(ep)} runs")
        return png_bytes(fig)


def _histograms_tracking(r: StudyResult) -> bytes:
    tw, rms = r.column("time_within_band"), r.column("rms_position_error_after_transient")
    with matplotlib.rc_context(STYLE):
        fig, (a, b) = subplots(1, 2, figsize=(8, 3.2))
        t = tw[~np.isnan(tw)]
        if len(t):
            a.hist(t, bins=20, color="tab:blue")
        else:
            a.text(0.5, 0.5, "no run stays within the band", ha="center", transform=a.transAxes)
        a.set_xlabel("within the band from t (s)")
        a.set_ylabel("runs")
        e = rms[np.isfinite(rms) & (rms > 0)]
        if len(e):
            b.hist(e, bins=np.geomspace(e.min(), e.max() * (1 + 1e-9), 21), color="tab:orange")
            b.set_xscale("log")
        b.axvline(r.study.scenario.band, color="k", ls="--", lw=0.8, label="band")
        b.set_xlabel("RMS position error after the transient (m)")
        b.legend(fontsize=7)
        fig.suptitle(f"{r.study.name}: {len(rms)} runs")
        return png_bytes(fig)


def success_rates(r: StudyResult) -> bytes | None:
    """Success rate with its 95 % Wilson interval per bin of each varied quantity (and per controller)."""
    panels = [v for v in r.study.variables if v.name != "weights_seed"]
    if not panels:
        return None
    ok = r.success
    with matplotlib.rc_context(STYLE):
        fig, axes = subplots(1, len(panels), figsize=(3.4 * len(panels), 3.0), squeeze=False)
        for ax, v in zip(axes[0], panels, strict=True):
            groups = bins(r, v)
            for j, mode in enumerate(r.study.controllers):
                msel = np.array([m == mode for m in r.design.mode])
                xs, rate, lo, hi = [], [], [], []
                for pos, (_label, sel) in enumerate(groups):
                    s = sel & msel
                    n, k = int(s.sum()), int(ok[s].sum())
                    if n == 0:
                        continue
                    a, b = wilson(k, n)
                    xs.append(pos + 0.12 * (j - (len(r.study.controllers) - 1) / 2))
                    rate.append(k / n)
                    lo.append(max(0.0, k / n - a))  # ≥ 0 despite rounding at k = 0, n
                    hi.append(max(0.0, b - k / n))
                ax.errorbar(xs, rate, yerr=[lo, hi], fmt="o", capsize=3, ms=4, label=mode)
            ax.set_xticks(np.arange(len(groups)), [g[0] for g in groups], rotation=45, ha="right", fontsize=7)
            ax.set_ylim(-0.05, 1.05)
            ax.set_xlabel(v.name)
        axes[0][0].set_ylabel("success rate (Wilson 95 %)")
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f"{r.study.name}: success rate per bin")
        return png_bytes(fig)


def render(r: StudyResult) -> dict[str, bytes]:
    """The study's figures as PNG bytes by file name: histograms.png, and basin.png, success_rates.png when they
    apply."""
    out = {"histograms.png": histograms(r)}
    for name, make in (("basin.png", basin), ("success_rates.png", success_rates)):
        png = make(r)
        if png is not None:
            out[name] = png
    return out
