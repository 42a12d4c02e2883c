"""The robustness margins as a figure: per axis, how far each controller goes before a run fails."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import pandas as pd

from .style import new_figure

__all__ = ["plot_margins"]

_COLORS = {"pca-repro": "#d62728", "ccb-repro": "#ff7f0e", "cub-known": "#1f77b4", "pi-known": "#2ca02c",
           "pca-search": "#9467bd", "pca-guarded": "#17becf"}  # fmt: skip
_TITLES = {"delay": "input delay [ms]", "bandwidth": "actuator natural frequency [rad/s]\n(second order, zeta 0.7)",
           "noise": "sensor noise [x unit level]"}  # fmt: skip


def plot_margins(margins: pd.DataFrame, axes: Mapping[str, Any], suite_size: int) -> Any:
    """One panel per axis: a bar from the easiest level to each controller's margin, x at its first failure.

    Harder is to the right on every panel (the natural-frequency axis is reversed), so a longer bar is a
    more robust controller. A controller that fails at the easiest level has no bar, only its x. Each
    controller is labelled with the runs of the suite it flies with the paper's hardware (the runs its
    margins are about).

    Parameters
    ----------
    margins : DataFrame
        From :func:`hfvlab.studies.robustness.run_study` or :func:`hfvlab.studies.robustness.load_study`.
    axes : mapping of str to axis
        The study's axes by name, each with ``ladder``, ``label`` and ``harder_is_higher``
        (:data:`hfvlab.studies.robustness.AXES`).
    suite_size : int
        Runs in the manoeuvre suite (the labels say how many of them each controller flies).

    Returns
    -------
    matplotlib.figure.Figure
    """
    axes_names = [a for a in axes if a in set(margins["axis"])]
    ctrls = list(dict.fromkeys(margins["controller"]))
    fig, axs = new_figure(1, len(axes_names), width=3.3 * len(axes_names), height=0.55 * len(ctrls) + 1.6)
    for k, (ax, a) in enumerate(zip(axs[0], axes_names, strict=True)):
        axis = axes[a]
        easy = axis.ladder[0]
        hard_end = axis.ladder[-1]
        for j, c in enumerate(ctrls):
            row = margins[(margins["controller"] == c) & (margins["axis"] == a)]
            if row.empty:
                continue
            m, f = float(row["margin"].iloc[0]), float(row["first_failure"].iloc[0])
            color = _COLORS.get(c, "#7f7f7f")
            if math.isfinite(m):
                lo, hi = sorted((easy, m))
                ax.barh(j, hi - lo, left=lo, height=0.55, color=color, alpha=0.8)
                ax.text(m, j + 0.33, f" {m:.3g}", va="bottom", ha="left", fontsize=7, color=color)
            elif math.isfinite(f):
                ax.text(f, j + 0.33, " fails at the easiest level", va="bottom", ha="left", fontsize=7, color=color)
            if math.isfinite(f):
                ax.plot([f], [j], "x", color="k", ms=7, mew=1.8, label="first failure" if j == 0 and k == 0 else None)
            elif math.isfinite(m):
                ax.annotate("", xy=(hard_end, j), xytext=(m, j), arrowprops={"arrowstyle": "->", "color": color})
        ax.set_xscale("log")
        lo_lim, hi_lim = sorted((easy / 1.5, hard_end * 1.5)) if axis.harder_is_higher else sorted(
            (easy * 1.5, hard_end / 1.5))  # fmt: skip
        ax.set_xlim(lo_lim, hi_lim)
        if not axis.harder_is_higher:
            ax.invert_xaxis()
        ax.set_yticks(range(len(ctrls)))
        ax.set_yticklabels([_ylabel(margins, c, suite_size) for c in ctrls] if k == 0 else [""] * len(ctrls))
        ax.set_ylim(len(ctrls) - 0.4, -0.6)
        ax.set_title(f"({'abc'[k]}) {_TITLES.get(a, axis.label)}", fontsize=8)
        ax.set_xlabel("harder ->", fontsize=7)
        ax.grid(True, axis="x", which="both", alpha=0.3)
    handles, labels = axs[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower right", fontsize=7, frameon=False)
    return fig


def _ylabel(margins: pd.DataFrame, c: str, suite_size: int) -> str:
    """The controller and how many runs of the suite it flies with the paper's hardware."""
    if "nominal_flown" not in margins.columns:
        return c
    n = int(margins.loc[margins["controller"] == c, "nominal_flown"].iloc[0])
    return f"{c}\n(flies {n}/{suite_size})"
