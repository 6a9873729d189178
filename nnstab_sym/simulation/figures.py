"""Figures 5–8 of the paper and the error plots, each as a matplotlib ``Figure`` (``*_figure``, made without pyplot);
:func:`png_bytes` turns one into deterministic PNG bytes."""

from __future__ import annotations

import io
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

STYLE = {"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3}


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] | None = None,
             **kw: Any) -> tuple[Figure, Any]:
    """A Figure and its axes as ``plt.subplots`` makes them, without pyplot: no backend is chosen or switched and
    no figure is kept in pyplot's list (a notebook's backend stays its own; the PNG bytes are the same).

    Parameters
    ----------
    nrows, ncols : int
        The grid of axes.
    figsize : tuple of float, optional
        Width and height in inches (default: the rc setting).
    **kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``squeeze``, ...).

    Returns
    -------
    tuple
        The Figure and its axes (one, or an array of them).
    """
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes without a timestamp or software tag (byte-reproducible)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None}, bbox_inches="tight")
    return buf.getvalue()


def _robot_outline(ax, x, y, th, L=0.12, W=0.1, **kw):
    c, s = np.cos(th), np.sin(th)
    body = np.array([[-L / 2, -W], [L, -W], [L, W], [-L / 2, W], [-L / 2, -W]])
    rot = body @ np.array([[c, s], [-s, c]])
    ax.plot(x + rot[:, 0], y + rot[:, 1], lw=0.8, **kw)
    ax.plot([x, x + L * c], [y, y + L * s], lw=0.8, **kw)


def trajectory_figure(t, X, title: str, others: dict[str, np.ndarray] | None = None, n_outlines: int = 14,
                      reference: np.ndarray | None = None) -> Figure:
    """Figs 5 and 8: the path in the plane with robot outlines along it."""
    with matplotlib.rc_context(STYLE):
        fig, ax = subplots(figsize=(5.5, 5))
        for name, Xo in (others or {}).items():
            ax.plot(Xo[:, 0], Xo[:, 1], lw=0.8, alpha=0.6, label=name)
        ax.plot(X[:, 0], X[:, 1], "k", lw=1.2, label="NN controller")
        idx = np.unique(np.linspace(0, len(t) - 1, n_outlines).astype(int))
        for i in idx:
            _robot_outline(ax, X[i, 0], X[i, 1], X[i, 2], color="tab:blue")
        ax.plot(X[0, 0], X[0, 1], "go", ms=5, label="start")
        if reference is None:
            ax.plot(0, 0, "r+", ms=10, label="origin")
        else:
            ax.plot(reference[:, 0], reference[:, 1], "r--", lw=1.0, label="reference")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(title)
        ax.legend(loc="best", fontsize=7)
        return fig


def weights_figure(t, W: np.ndarray, title: str) -> Figure:
    """Fig. 6: output-layer weights Ŵ over time."""
    with matplotlib.rc_context(STYLE):
        fig, ax = subplots(figsize=(6, 3.2))
        ax.plot(t, W, lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("entries of Ŵ")
        ax.set_title(title)
        return fig


def torques_figure(t, tau: np.ndarray, title: str, names: tuple[str, ...] = ()) -> Figure:
    """Fig. 7: the applied torques, labelled by the platform's actuators `names` (``tau_R`` -> τ_R; default
    τ_1, τ_2, ...), two of them drawn (–) and (– –) as in the paper."""
    labels = [n.replace("tau", "τ", 1) for n in names] if len(names) == tau.shape[1] else \
        [f"τ_{i + 1}" for i in range(tau.shape[1])]
    styles = ["-", "--"] if tau.shape[1] == 2 else ["-"] * tau.shape[1]
    with matplotlib.rc_context(STYLE):
        fig, ax = subplots(figsize=(6, 3.2))
        for i, (label, ls) in enumerate(zip(labels, styles, strict=True)):
            ax.plot(t, tau[:, i], ls, lw=0.9, label=label)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("τ (N m)")
        ax.set_title(title)
        ax.legend(fontsize=7)
        return fig


def errors_figure(t, ep, ec, V, eps: float, runs: dict[str, np.ndarray]) -> Figure:
    """‖e_p‖ for every controller, e_c and V of (60) for the NN controller."""
    with matplotlib.rc_context(STYLE):
        fig, axs = subplots(3, 1, figsize=(6, 7), sharex=True)
        for name, epn in runs.items():
            axs[0].semilogy(t, np.maximum(epn, 1e-12), lw=0.9, label=name)
        if eps > 0:
            axs[0].axhline(eps, color="k", ls=":", lw=0.8, label="ε")
        axs[0].set_ylabel("‖e_p‖")
        axs[0].legend(fontsize=7)
        if ec.shape[1] == 2:
            axs[1].plot(t, ec[:, 0], lw=0.8, label="e4 = ν_c1 − v_L")
            axs[1].plot(t, ec[:, 1], lw=0.8, label="e5 = ν_c2 − ω")
        else:
            for i in range(ec.shape[1]):
                axs[1].plot(t, ec[:, i], lw=0.8, label=f"e_c{i + 1} = ν_c{i + 1} − ν_{i + 1}")
        axs[1].set_ylabel("e_c")
        axs[1].legend(fontsize=7)
        axs[2].semilogy(t, np.maximum(V, 1e-14), lw=0.9)
        axs[2].set_ylabel("V of (60)" if ec.shape[1] == 2 else "V = ½‖e_p‖²")
        axs[2].set_xlabel("t (s)")
        return fig
