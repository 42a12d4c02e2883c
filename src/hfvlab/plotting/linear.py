"""Figures of a linearised vehicle: the pole-zero map and the Bode diagram of (V, h) from (Phi, de)."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.ticker import MultipleLocator

from ..linear import LinearModel
from .style import DEG, new_figure

__all__ = ["plot_pole_zero", "plot_bode"]

_MODE_COLORS = {"short period": "#d62728", "phugoid": "#1f77b4", "height mode": "#17becf"}


def _mode_color(name: str) -> str:
    return _MODE_COLORS.get(name, "#2ca02c")  # flexible modes


def plot_pole_zero(lin: LinearModel, zoom: float = 4.0) -> Any:
    """Poles (x, coloured by mode) and zeros (o) of the linearised vehicle, whole and near the origin.

    The left panel shows every pole and the transmission zeros of (V, h) from (Phi, de); the right panel
    zooms to |Re s|, |Im s| <= ``zoom`` and adds the zeros of h from de, where the unstable short-period
    root and the right-half-plane zeros lie.

    Parameters
    ----------
    lin : LinearModel
        From :func:`hfvlab.linear.linearize`.
    zoom : float
        Half-width [1/s] of the right panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = new_figure(1, 2, width=9.0, height=3.6)
    tz = lin.zeros()
    hde = lin.zeros(("h",), ("de",)) if {"h"} <= set(lin.output_names) else np.array([])
    for k, ax in enumerate(axes[0]):
        ax.axvline(0.0, color="#999999", lw=0.8)
        ax.axhline(0.0, color="#999999", lw=0.8)
        if k == 1:
            ax.axvspan(0.0, zoom * 1.1, color="#d62728", alpha=0.06, lw=0)
        seen: set[str] = set()
        for m in lin.modes():
            s = np.array(m.poles)
            group = "flexible modes" if m.name.startswith("flexible") else m.name
            ax.plot(s.real, s.imag, "x", color=_mode_color(m.name), ms=8, mew=2,
                    label=None if group in seen or k == 1 else f"pole: {group}")  # fmt: skip
            seen.add(group)
        ax.plot(tz.real, tz.imag, "o", mfc="none", mec="k", ms=8, mew=1.3,
                label=f"zero: ({', '.join(lin.output_names)}) from ({', '.join(lin.input_names)})")  # fmt: skip
        if hde.size:
            ax.plot(hde.real, hde.imag, "s", mfc="none", mec="#9467bd", ms=6, mew=1.2,
                    label="zero: h from de" if k == 0 else None)  # fmt: skip
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
    axes[0][1].set_xlim(-zoom, zoom)
    axes[0][1].set_ylim(-zoom, zoom)
    rhp = [p for p in lin.poles() if p.real > 1e-9 and abs(p.imag) < 1e-9]
    for p in rhp:
        axes[0][1].annotate(f"{p.real:+.3g}", (p.real, 0.0), textcoords="offset points", xytext=(0, 10), ha="center",
                            color="#d62728")  # fmt: skip
    for z in hde:
        if z.real > 1.0 and abs(z.imag) < 1e-9:
            axes[0][1].annotate(f"{z.real:+.3g}", (z.real, 0.0), textcoords="offset points", xytext=(0, -16),
                                ha="center", color="#9467bd")  # fmt: skip
    axes[0][0].set_title(f"(a) poles and transmission zeros, {lin.params_name} at {lin.trim.V_ft_s:g} ft/s, "
                         f"{lin.trim.h_ft:g} ft", loc="left")  # fmt: skip
    axes[0][1].set_title(f"(b) near the origin (|s| <= {zoom:g} 1/s; right half-plane shaded)", loc="left")
    fig.tight_layout()
    fig.legend(*axes[0][0].get_legend_handles_labels(), loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=4,
               fontsize=7, frameon=False)  # fmt: skip
    return fig


def plot_bode(lin: LinearModel, omega: np.ndarray | None = None) -> Any:
    """Bode diagram of every output from every input (elevator per degree), with the poles' frequencies.

    Parameters
    ----------
    lin : LinearModel
        From :func:`hfvlab.linear.linearize`.
    omega : ndarray, optional
        Frequencies [rad/s] (default 1e-3 ... 1e3, 600 points).

    Returns
    -------
    matplotlib.figure.Figure
        One column per input; magnitude (dB of output unit per input unit) above phase (deg, unwrapped, shifted
        by whole turns so that its median lies in [-180, 180]).
    """
    w = np.logspace(-3, 3, 600) if omega is None else np.asarray(omega, dtype=float)
    G = lin.frequency_response(w)
    per = [1.0 if u != "de" else 1.0 / DEG for u in lin.input_names]  # the elevator per degree
    unit_in = [
        "" if u == "-" else ("deg" if n == "de" else u) for n, u in zip(lin.input_names, lin.input_units, strict=True)
    ]
    fig, axes = new_figure(2, len(lin.input_names), width=9.0, height=2.8, sharex=True)
    letters = iter("abcdefgh")
    for j, name_in in enumerate(lin.input_names):
        mag, ph = axes[0][j], axes[1][j]
        for i, name_out in enumerate(lin.output_names):
            g = G[i, j] * per[j]
            unit = f"{lin.output_units[i]}" + (f"/{unit_in[j]}" if unit_in[j] else "")
            mag.semilogx(w, 20 * np.log10(np.abs(g)), label=f"{name_out}/{name_in} [{unit}]")
            phase = np.degrees(np.unwrap(np.angle(g)))
            ph.semilogx(w, phase - 360.0 * np.round(np.median(phase) / 360.0), label=f"{name_out}/{name_in}")
        for m in lin.modes():
            wn = m.natural_frequency
            if w[0] <= wn <= w[-1]:
                for ax in (mag, ph):
                    ax.axvline(wn, color=_mode_color(m.name), lw=0.7, ls=":")
        mag.set_ylabel("magnitude [dB]")
        ph.set_ylabel("phase [deg]")
        ph.yaxis.set_major_locator(MultipleLocator(90))
        ph.set_xlabel("frequency [rad/s]")
        mag.set_title(f"({next(letters)}) magnitude, from {name_in}" + (" (per deg)" if name_in == "de" else ""),
                      loc="left")  # fmt: skip
        ph.set_title(f"({next(letters)}) phase, from {name_in}", loc="left")
        mag.legend(fontsize=7, loc="lower left")
    fig.text(0.5, -0.01, "dotted: |s| of the poles (red short period, blue phugoid, green flexible modes)", ha="center",
             fontsize=7)  # fmt: skip
    fig.tight_layout()
    return fig
