"""Figures of a campaign's rows: the distribution of each index over the runs that flew, per configuration."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from .figures import INDEX_UNITS, PAPER_LABELS
from .style import color, new_figure

__all__ = ["plot_index_distributions", "MIN_BOX"]

MIN_BOX = 5
"""Fewest runs drawn as a box plot; fewer are drawn as their points (a box of one run is a line that says nothing)."""


def plot_index_distributions(ok: pd.DataFrame, order: Sequence[str], indices: Sequence[str],
                             ncols: int = 3) -> Any:  # fmt: skip
    """One panel per index: its values over the runs that flew, per configuration, with the number of runs.

    A configuration with at least :data:`MIN_BOX` runs is drawn as a box plot (median, quartiles, whiskers at
    1.5 IQR, outliers); one with fewer as its runs' values (points, the median as a bar). Each tick label says how
    many runs it is of; each panel names the index by its symbol, with its unit on the y axis. A panel whose values span more
    than two decades (all positive) is on a log scale.

    Parameters
    ----------
    ok : DataFrame
        Campaign rows of the runs that flew (columns ``controller`` and the ``indices``).
    order : sequence of str
        Configurations in drawing order (those without a run are left out).
    indices : sequence of str
        Index columns (keys of :data:`hfvlab.plotting.figures.PAPER_LABELS`, or any column: then named as is).
    ncols : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    nrows = -(-len(indices) // ncols)
    fig, axes = new_figure(nrows, ncols, width=3.3 * ncols, height=2.5)
    flat = list(np.ravel(axes))
    for ax, idx, letter in zip(flat, indices, "abcdefghijklmnopqrstuvwxyz", strict=False):
        names, data = [], []
        for name in order:
            v = ok.loc[ok["controller"] == name, idx].dropna().to_numpy(dtype=float)
            if v.size:
                names.append(name)
                data.append(v)
        for k, (name, v) in enumerate(zip(names, data, strict=True)):
            c = color(name, order.index(name))
            if v.size >= MIN_BOX:
                ax.boxplot([v], positions=[k], widths=0.5, showfliers=True, patch_artist=True,
                           boxprops={"facecolor": c, "alpha": 0.35, "edgecolor": c},
                           medianprops={"color": c, "lw": 1.6}, whiskerprops={"color": c}, capprops={"color": c},
                           flierprops={"marker": ".", "markeredgecolor": c, "markersize": 4})  # fmt: skip
            else:
                jitter = np.linspace(-0.12, 0.12, v.size) if v.size > 1 else np.zeros(1)
                ax.plot(k + jitter, v, "o", color=c, ms=4, gid="runs")
                ax.plot([k - 0.2, k + 0.2], [np.median(v)] * 2, color=c, lw=1.6, gid="median")
        ax.set_xticks(range(len(names)), [f"{n}\n(n = {len(v)})" for n, v in zip(names, data, strict=True)],
                      fontsize=7)  # fmt: skip
        ax.set_xlim(-0.6, max(len(names), 1) - 0.4)
        values = np.concatenate(data) if data else np.zeros(0)
        if values.size and values.min() > 0 and values.max() / values.min() > 100:
            ax.set_yscale("log")
        ax.grid(False, axis="x")
        label = PAPER_LABELS.get(idx, idx)
        unit = INDEX_UNITS.get(idx)
        ax.set_title(f"({letter}) {label}", loc="left", fontsize=8)
        ax.set_ylabel(f"{label} [{unit}]" if unit else label)
    for ax in flat[len(indices) :]:
        ax.set_visible(False)
    fig.tight_layout()
    _untangle_ticks(fig, flat[: len(indices)])
    return fig


def _untangle_ticks(fig: Any, axes: Sequence[Any]) -> None:
    """Turn the configuration names of every panel upright when two of them, side by side, would overlap (a tilt
    still overlaps: its bounding box is wider than the name is tall)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    crowded = False
    for ax in axes:
        boxes = [t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_text()]
        crowded |= any(a.overlaps(b) for a, b in zip(boxes, boxes[1:], strict=False))
    if crowded:
        for ax in axes:
            for t in ax.get_xticklabels():
                t.set_rotation(90)
                t.set_horizontalalignment("center")
        fig.tight_layout()
