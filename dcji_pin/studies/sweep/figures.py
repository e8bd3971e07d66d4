"""Figures of a sweep: maps over the goals per θ slice, histograms of the DC/MP ratios.

The maps put the first two goal coordinates (x_d, y_d) on the axes and cut the third (θ_d)
into slices: the grid's own values when the goals form a grid (at most :data:`MAX_SLICES`
of them), else :data:`RANDOM_SLICES` equal bins of the random samples. Row 1: which of the
two inverses succeeded; row 2: the DC/MP length ratio (log colour scale centred on 1).
Matplotlib's object API only (no pyplot state), so it runs headless anywhere.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm
from matplotlib.figure import Figure

__all__ = ["histogram_figure", "map_figure"]

MAX_SLICES = 5
RANDOM_SLICES = 4
OUTCOMES = ("both failed", "only DC ok", "only MP ok", "both ok")
_OUTCOME_COLOURS = ListedColormap(["#b2182b", "#ef8a62", "#67a9cf", "#1a9850"])


def _goal_columns(g) -> list[str]:
    names = str(g["output_names"].iloc[0]).split(",")
    return [f"goal_{n}" for n in names if f"goal_{n}" in g]


def _slices(values: np.ndarray) -> tuple[list[tuple[float, float]], bool]:
    """Slices of the third coordinate: (low, high) intervals and whether they are grid values."""
    u = np.unique(values)
    if len(u) <= 4 * MAX_SLICES and len(values) >= 4 * len(u):  # a grid's own values
        pick = u[np.unique(np.round(np.linspace(0, len(u) - 1, min(len(u), MAX_SLICES)))
                           .astype(int))]
        return [(float(v), float(v)) for v in pick], True
    edges = np.linspace(values.min(), values.max(), RANDOM_SLICES + 1)
    return list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True)), False


def _select(v: np.ndarray, lo: float, hi: float, exact: bool, last: bool) -> np.ndarray:
    if exact:
        return v == lo
    return (v >= lo) & ((v <= hi) if last else (v < hi))


def _panel(ax, a, b, c, norm, cmap, grid: bool):
    """Values c over the points (a, b): a mesh on a grid, else a scatter."""
    if grid and len(a) > 1:
        ua, ub = np.unique(a), np.unique(b)
        if len(ua) * len(ub) == len(a) and len(ua) > 1 and len(ub) > 1:
            Z = np.full((len(ub), len(ua)), np.nan)
            Z[np.searchsorted(ub, b), np.searchsorted(ua, a)] = c
            return ax.pcolormesh(ua, ub, Z, norm=norm, cmap=cmap, shading="nearest")
    return ax.scatter(a, b, c=c, norm=norm, cmap=cmap, s=16, edgecolors="0.55",
                      linewidths=0.3)


def map_figure(g, p, model: str) -> Figure | None:
    """Maps over the goals of one model's rows ``g`` and DC/MP pairs ``p`` (None: no pairs,
    then the success rate per goal). None when the goal has fewer than 2 coordinates."""
    cols = _goal_columns(g)
    if len(cols) < 2:
        return None
    src = p if p is not None else g.groupby(cols, as_index=False)["success"].mean()
    third = src[cols[2]].to_numpy() if len(cols) > 2 else np.zeros(len(src))
    slices, exact = _slices(third) if len(cols) > 2 else ([(0.0, 0.0)], True)
    rows = 2 if p is not None else 1
    fig = Figure(figsize=(3.1 * len(slices) + 1.2, 2.9 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, len(slices), squeeze=False, sharex=True, sharey=True)
    a_all, b_all = src[cols[0]].to_numpy(), src[cols[1]].to_numpy()
    if p is not None:
        # 0 both failed, 1 only DC ok, 2 only MP ok, 3 both ok: the OUTCOMES order
        outcome = (p["success_dc"].astype(int) + 2 * p["success_mp"].astype(int)).to_numpy()
        outcome = outcome.astype(float)
        ratio = p["length_ratio"].to_numpy()
        fin = ratio[np.isfinite(ratio)]
        span = max(abs(math.log(np.quantile(fin, 0.02))), abs(math.log(np.quantile(fin, 0.98))),
                   1e-3) if len(fin) else 0.1
        rnorm = LogNorm(math.exp(-span), math.exp(span))
        onorm = BoundaryNorm(np.arange(-0.5, 4.5), 4)
    for j, (lo, hi) in enumerate(slices):
        sel = _select(third, lo, hi, exact, j == len(slices) - 1)
        title = (f"{cols[2][5:]}_d = {lo:.2f}" if exact else
                 f"{cols[2][5:]}_d in [{lo:.2f}, {hi:.2f}]") if len(cols) > 2 else ""
        a, b = a_all[sel], b_all[sel]
        if p is None:
            im = _panel(axes[0, j], a, b, src["success"].to_numpy()[sel],
                        None, "RdYlGn", exact)
            im.set_clim(0, 1)
        else:
            im = _panel(axes[0, j], a, b, outcome[sel], onorm, _OUTCOME_COLOURS, exact)
            im2 = _panel(axes[1, j], a, b, ratio[sel], rnorm, "RdBu_r", exact)
            axes[1, j].set_xlabel(f"{cols[0][5:]}_d")
        axes[0, j].set_title(title, fontsize=9)
        axes[-1, j].set_xlabel(f"{cols[0][5:]}_d")
    for i in range(rows):
        axes[i, 0].set_ylabel(f"{cols[1][5:]}_d")
        for ax in axes[i]:
            ax.set_aspect("equal", adjustable="box")
    if p is None:
        fig.colorbar(im, ax=axes[0, :].tolist(), label="success rate")
    else:
        cb = fig.colorbar(im, ax=axes[0, :].tolist(), ticks=range(4))
        cb.ax.set_yticklabels(OUTCOMES, fontsize=8)
        fig.colorbar(im2, ax=axes[1, :].tolist(), label="length DC / MP")
    fig.suptitle(f"{model}: outcome and DC/MP path-length ratio over the goals")
    return fig


def histogram_figure(p, model: str) -> Figure:
    """Histograms of the DC/MP length, area and energy ratios of one model's pairs ``p``."""
    fig = Figure(figsize=(11, 3.2), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (name, label) in zip(axes, (("length_ratio", "length DC / MP"),
                                        ("area_ratio", "lobe area DC / MP"),
                                        ("energy_ratio", "energy DC / MP")), strict=True):
        x = p[name].to_numpy()
        x = x[np.isfinite(x) & (x > 0)]
        if len(x):
            lo, hi = np.quantile(x, [0.005, 0.995])
            lo, hi = min(lo, 0.99), max(hi, 1.01)
            bins = np.geomspace(lo, hi, 50)
            ax.hist(np.clip(x, lo, hi), bins=bins, color="#4575b4")
            ax.set_xscale("log")
            ax.axvline(1.0, color="k", lw=1)
            ax.axvline(float(np.median(x)), color="#d73027", lw=1, ls="--", label="median")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("goals")
        ax.set_title(f"{100 * np.mean(x < 1):.0f} % below 1 (n = {len(x)})" if len(x) else
                     "no pairs", fontsize=9)
    fig.suptitle(f"{model}: DC/MP ratios paired by goal")
    return fig
