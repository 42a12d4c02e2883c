"""The paper's figures as functions of simulation results.

Every function takes results (and optionally the axes to draw on), returns the matplotlib Figure and
never calls ``plt.show()``. Results are passed as ``{label: SimulationResult}`` in drawing order.

- :func:`plot_tracking`: Fig. 4 (a) V and V_r, (b) h and h_r, (c) Phi and de;
- :func:`plot_states`: Fig. 5 (a)-(e) gamma, alpha, Q with their bounds, eta_1, eta_2, and (f)-(j)
  omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of one adaptive controller;
- :func:`plot_indices`: Fig. 6, the Table I indices as grouped bars (ours and the paper's);
- :func:`plot_nussbaum_cases`: Fig. 7, omega_i and N_i for Cases 1 and 2;
- :func:`plot_failures`: what left which box, and when, normalised by the box.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..metrics import METRIC_KEYS
from ..sim.result import SimulationResult
from .style import COLORS, DEG, color, new_figure

__all__ = ["plot_tracking", "plot_states", "plot_indices", "plot_nussbaum_cases", "plot_failures"]

_BOX_STATES = (("gamma", "deg", DEG), ("alpha", "deg", DEG), ("Q", "deg/s", DEG))


def _box(res: SimulationResult, name: str) -> tuple[float, float]:
    c = res.meta["scenario"]["constraints"]
    key = {"V": "V_ft_s", "h": "h_ft", "gamma": "gamma_deg", "alpha": "alpha_deg", "Q": "Q_deg_s"}[name]
    lo, hi = c[key]
    return float(lo), float(hi)


def _end_marker(ax: Any, res: SimulationResult, y: np.ndarray, c: str) -> None:
    if not res.ok and res.t.size:
        k = int(np.max(np.nonzero(np.isfinite(y))[0])) if np.any(np.isfinite(y)) else 0
        ax.plot(res.t[k], y[k], "x", color=c, ms=6, mew=1.5)


def plot_tracking(results: Mapping[str, SimulationResult], axes: Sequence[Any] | None = None,
                  zoom_s: float | None = 5.0) -> Any:  # fmt: skip
    """Fig. 4: velocity and altitude tracking with their references, and the applied inputs.

    Runs that end early are marked with an ``x`` at their last recorded point; ``zoom_s`` adds
    insets over the first seconds (where runs that fail end).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order (the references are taken from the first).
    axes : sequence of 4 matplotlib Axes, optional
        Axes for V [ft/s], h [ft], Phi [-] and de [deg] (default: a new figure).
    zoom_s : float, optional
        Length [s] of the V and h insets; None or 0 for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, ax = new_figure(4, 1, width=7.5, height=1.9, sharex=True)
        axes = list(ax[:, 0])
    fig = axes[0].figure
    first = next(iter(results.values()))
    axes[0].plot(first.t, first["V_r"], "--", color=COLORS["reference"], label="reference")
    axes[1].plot(first.t, first["h_r"], "--", color=COLORS["reference"], label="reference")
    insets = []
    if zoom_s:
        for ax in axes[:2]:
            insets.append(ax.inset_axes((0.6, 0.08, 0.38, 0.45)))
    for k, (label, res) in enumerate(results.items()):
        c = color(label, k)
        for ax, name, scale in ((axes[0], "V", 1.0), (axes[1], "h", 1.0), (axes[2], "Phi", 1.0), (axes[3], "de", DEG)):
            y = res[name] * scale
            state = how_it_ended(res)
            ax.plot(res.t, y, color=c, label=f"{label} ({state})" if name == "V" else None)
            _end_marker(ax, res, y, c)
        for ins, name in zip(insets, ("V", "h"), strict=False):
            m = res.t <= zoom_s
            ins.plot(res.t[m], res[name][m], color=c, lw=1)
            ins.plot(res.t[m], res[f"{name}_r"][m], "--", color=COLORS["reference"], lw=0.8)
    for ins in insets:
        ins.set_xlim(0, zoom_s)
        ins.tick_params(labelsize=6)
        ins.set_title(f"first {zoom_s:g} s", fontsize=6)
    axes[0].set_ylabel("V [ft/s]")
    axes[1].set_ylabel("h [ft]")
    axes[2].set_ylabel("Phi [-]")
    axes[3].set_ylabel("de [deg]")
    axes[3].set_xlabel("t [s]")
    axes[0].legend(loc="upper left", fontsize=7)
    axes[0].set_title("(a) velocity, (b) altitude, (c) control inputs (applied, after faults and saturation)")
    return fig


def plot_states(results: Mapping[str, SimulationResult], adaptive: str | None = None,
                axes: Sequence[Any] | None = None) -> Any:  # fmt: skip
    """Fig. 5: gamma, alpha, Q with their bounds, eta_1, eta_2 (all runs), and the adaptive signals
    omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of the run ``adaptive`` (default: the first).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order (the bounds are taken from the first).
    adaptive : str, optional
        Label of the run (of the built-in family) whose adaptive signals are drawn.
    axes : sequence of 10 matplotlib Axes, optional
        Axes for gamma [deg], alpha [deg], Q [deg/s], eta_1, eta_2, omega_i, N_i, Psi^_x, ||W^_x||,
        Upsilon^_z (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, ax = new_figure(5, 2, width=10, height=1.8)
        axes = list(ax.ravel())
    fig = axes[0].figure
    labels = list(results)
    for k, (label, res) in enumerate(results.items()):
        c = color(label, k)
        for ax, (name, unit, scale) in zip(axes[:3], _BOX_STATES, strict=True):
            y = res[name] * scale
            ax.plot(res.t, y, color=c, label=label)
            _end_marker(ax, res, y, c)
            ax.set_ylabel(f"{name} [{unit}]")
        for ax, name in zip(axes[3:5], ("eta1", "eta2"), strict=True):
            if name in res.layout.names:
                ax.plot(res.t, res[name], color=c)
            ax.set_ylabel(name)
    first = results[labels[0]]
    for ax, (name, _unit, _s) in zip(axes[:3], _BOX_STATES, strict=True):
        lo, hi = _box(first, name)
        for b in (lo, hi):
            ax.axhline(b, color=COLORS["bound"], ls=":", lw=1)
        w = hi - lo
        ax.set_ylim(lo - 0.6 * w, hi + 0.6 * w)  # diverging runs leave the view (their end is marked)
    for ax, name in zip(axes[3:5], ("eta1", "eta2"), strict=True):
        if name in first.layout.names:
            y = first[name][np.isfinite(first[name])]
            if y.size:
                span = max(float(np.ptp(y)), 1e-6)
                ax.set_ylim(float(y.min()) - span, float(y.max()) + span)
    axes[0].legend(fontsize=7, loc="best")
    ad = results[adaptive or labels[0]]
    for i in range(1, 5):
        axes[5].plot(ad.t, ad[f"omega{i}"], label=f"omega{i}")
        axes[6].plot(ad.t, ad[f"N{i}"], label=f"N{i}")
    for ch in ("V", "h", "gamma", "alpha", "Q"):
        axes[7].plot(ad.t, ad[f"Psi_{ch}"], label=f"Psi_{ch}")
        axes[8].plot(ad.t, ad.W_norm(ch), label=f"|W_{ch}|")
    for z in ("gamma", "alpha", "Q"):
        axes[9].plot(ad.t, ad[f"Ups_{z}"], label=f"Ups_{z}")
    for ax, name in zip(axes[5:], ("omega_i", "N_i", "Psi^_x", "||W^_x||", "Upsilon^_z"), strict=True):
        ax.set_ylabel(name)
        ax.legend(fontsize=6, ncol=2, loc="best")
        ax.set_title(f"{name} of {adaptive or labels[0]}", fontsize=7)
    for ax in axes[-2:]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig


PAPER_LABELS = {"IAE_V": "IAE V~", "ITAE_V": "ITAE V~", "RMSE_V": "RMSE V~", "MACA_Phi": "MACA Phi",
                "MACA_Phi_rate": "MACA Phi'", "IAE_h": "IAE h~", "ITAE_h": "ITAE h~", "RMSE_h": "RMSE h~",
                "MACA_de_deg": "MACA de", "MACA_de_rate_deg": "MACA de'"}  # fmt: skip


def how_it_ended(res: SimulationResult) -> str:
    """``OK``, ``STATUS at t s`` for a run that ended early, or when it first left a box for one that flew on."""
    if res.ok:
        return res.status.name
    if res.t_end_s >= res.meta["horizon_s"] - 1e-9 and res.first_violation is not None:
        return f"left a box at {res.first_violation.time_s:.3g} s, flew on"
    return f"{res.status.name} at {res.t_end_s:.3g} s"


def plot_indices(ours: Mapping[str, Mapping[str, float]], paper: Mapping[str, Mapping[str, float]] | None = None,
                 axes: Sequence[Any] | None = None, title: str = "",
                 ended: Mapping[str, str] | None = None) -> Any:  # fmt: skip
    """Fig. 6: each index of Table I as grouped bars (log scale), ours solid and the paper's hatched.

    ``ours`` and ``paper`` map a controller label to its indices (keys of :data:`METRIC_KEYS`), so that a run that
    did not fly the horizon inside the boxes is not read beside those that did; a zero index is marked on the axis.
    ``ended`` maps such a label to how it ended (``"ended 0.18 s"``, ``"left a box"``): it is drawn faded and
    cross-hatched, its label carries a dagger and the note under the figure says how it ended.

    Parameters
    ----------
    ours : mapping of str to mapping of str to float
        Our indices per controller label (non-positive or non-finite values are not drawn).
    paper : mapping of str to mapping of str to float, optional
        The paper's indices per controller (e.g. :data:`hfvlab.report.PAPER_TABLE_I`).
    axes : sequence of 10 matplotlib Axes, optional
        One per index (default: a new figure).
    title : str
        Figure title.
    ended : mapping of str to str, optional
        Labels of ``ours`` whose run did not fly the horizon inside the boxes, with how it ended.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ended = dict(ended or {})
    order = ("IAE_V", "ITAE_V", "RMSE_V", "MACA_Phi", "MACA_Phi_rate", "IAE_h", "ITAE_h", "RMSE_h", "MACA_de_deg",
             "MACA_de_rate_deg")  # fmt: skip
    assert set(order) == set(METRIC_KEYS)
    if axes is None:
        fig, ax = new_figure(2, 5, width=12, height=2.3)
        axes = list(ax.ravel())
    fig = axes[0].figure
    labels = list(ours)
    for ax, key, letter in zip(axes, order, "abcdefghij", strict=True):
        x = 0
        ticks, names = [], []
        for k, lab in enumerate(labels):
            v = ours[lab].get(key, math.nan)
            drawn = v if math.isfinite(v) and v > 0 else np.nan
            if lab in ended:  # faded and cross-hatched, a dagger on the label; how it ended goes in the note below
                ax.bar(x, drawn, color=color(lab, k), alpha=0.3, edgecolor=color(lab, k), hatch="xx", linewidth=0.8)
                names.append(f"{lab} \u2020")
            else:
                ax.bar(x, drawn, color=color(lab, k))
                names.append(lab)
            if math.isfinite(v) and v <= 0:
                ax.annotate("0", (x, 0), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=6)
            ticks.append(x)
            x += 1
        if paper:
            for k, lab in enumerate(paper):
                v = paper[lab].get(key, math.nan)
                ax.bar(x, v, color="white", edgecolor=color(lab.lower(), k), hatch="///")
                ticks.append(x)
                names.append(f"{lab} (paper)")
                x += 1
        ax.set_yscale("log")
        ax.set_xticks(ticks, names, rotation=60, fontsize=6)
        ax.set_title(f"({letter}) {PAPER_LABELS[key]}")
    if title:
        fig.suptitle(title, fontsize=9)
    if ended:
        fig.text(
            0.5,
            0.005,
            "\u2020 did not fly the horizon inside the boxes, not compared: "
            + "; ".join(f"{lab} {how}" for lab, how in ended.items()),
            ha="center",
            va="bottom",
            fontsize=7,
        )
        fig.tight_layout(rect=(0, 0.04, 1, 1))
    else:
        fig.tight_layout()
    return fig


def plot_nussbaum_cases(case1: SimulationResult, case2: SimulationResult, axes: Sequence[Any] | None = None,
                        title: str = "", log_time: bool = False) -> Any:  # fmt: skip
    """Fig. 7: (a) omega_i and (b) N_i in Case 1 (omega_i(0) = -0.05), (c), (d) in Case 2 (+0.05).

    Parameters
    ----------
    case1, case2 : SimulationResult
        Runs of the built-in family for the two cases.
    axes : sequence of 4 matplotlib Axes, optional
        Axes (a)-(d) (default: a new figure).
    title : str
        Figure title.
    log_time : bool
        Time on a symmetric-log axis (linear below 0.1 s), so that events of the first seconds show next to
        the whole flight.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, ax = new_figure(2, 2, width=9, height=2.2)
        axes = list(ax.ravel())
    fig = axes[0].figure
    for col, (res, case) in enumerate(((case1, "Case 1"), (case2, "Case 2"))):
        for i in range(1, 5):
            axes[col * 2].plot(res.t, res[f"omega{i}"], label=f"omega{i}")
            axes[col * 2 + 1].plot(res.t, res[f"N{i}"], label=f"N{i}")
        end = f" - {res.status.name} at {res.t_end_s:.3g} s" if not res.ok else ""
        axes[col * 2].set_title(f"({'ac'[col]}) omega_i, {case}{end}", fontsize=8)
        axes[col * 2 + 1].set_title(f"({'bd'[col]}) N_i, {case}{end}", fontsize=8)
    for ax in axes:
        ax.legend(fontsize=6, ncol=2)
        ax.set_xlabel("t [s]" + (" (symmetric log: linear below 0.1 s)" if log_time else ""))
        if log_time:
            ax.set_xscale("symlog", linthresh=0.1)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_failures(results: Mapping[str, SimulationResult], axes: Sequence[Any] | None = None) -> Any:
    """Each state of each run normalised by its box, (x - lo)/(hi - lo), up to the end of the run.

    Inside the box means 0 < y < 1; the state that ended the run is drawn thick and its failure is
    annotated (channel, time, status).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, one panel each.
    axes : sequence of matplotlib Axes, optional
        One per run (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    labels = list(results)
    if axes is None:
        fig, ax = new_figure(len(labels), 1, width=7.5, height=1.9)
        axes = list(ax[:, 0])
    fig = axes[0].figure
    for ax, label in zip(axes, labels, strict=True):
        res = results[label]
        fail = res.failure.channel if res.failure else ""
        viol = res.first_violation.channel if res.first_violation else ""
        for k, name in enumerate(("V", "h", "gamma", "alpha", "Q")):
            lo, hi = _box(res, name)
            scale = DEG if name in ("gamma", "alpha", "Q") else 1.0
            y = (res[name] * scale - lo) / (hi - lo)
            ax.plot(res.t, y, lw=2.2 if name in (fail, viol) else 0.9, label=name, color=f"C{k}")
        ax.axhspan(0, 1, color="#eeeeee", zorder=0)
        ax.set_ylim(-0.5, 1.5)
        msg = res.failure.message if res.failure else "flew the horizon"
        # whole, wrapped to the panel: a title cut at the edge loses the number that matters
        ax.set_title(textwrap.fill(f"{label}: {res.status.name} - {msg}", 110), fontsize=7)
        ax.set_ylabel("(x - lo)/(hi - lo)")
        ax.legend(fontsize=6, ncol=5, loc="upper left")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig
