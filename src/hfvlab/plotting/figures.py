"""The paper's figures as functions of simulation results.

Every function takes results (and optionally the axes to draw on), returns the matplotlib Figure and
never calls ``plt.show()``. Results are passed as ``{label: SimulationResult}`` in drawing order.

- :func:`plot_tracking`: Fig. 4, V and h with their references and boxes, their tracking errors, Phi and de with
  the actuator limits;
- :func:`plot_states`: Fig. 5 (a)-(e) gamma, alpha, Q with their bounds, eta_1, eta_2 (with zooms), and (f)-(j)
  omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of one adaptive controller;
- :func:`plot_adaptive`: Fig. 5 (f)-(j) of one run alone; :func:`plot_inputs`: commanded and applied inputs, rates;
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

__all__ = [
    "plot_tracking",
    "plot_tracking_log",
    "plot_states",
    "plot_adaptive",
    "plot_inputs",
    "plot_indices",
    "plot_nussbaum_cases",
    "plot_failures",
]

_BOX_STATES = (("gamma", "deg", DEG), ("alpha", "deg", DEG), ("Q", "deg/s", DEG))


def _box(res: SimulationResult, name: str) -> tuple[float, float]:
    c = res.meta["scenario"]["constraints"]
    key = {"V": "V_ft_s", "h": "h_ft", "gamma": "gamma_deg", "alpha": "alpha_deg", "Q": "Q_deg_s"}[name]
    lo, hi = c[key]
    return float(lo), float(hi)


def _end_marker(ax: Any, res: SimulationResult, y: np.ndarray, c: str) -> None:
    """``x`` at the last finite point of a run that ended early; ``o`` where a run that flew on first left a box."""
    if res.ok or not res.t.size:
        return
    if _flew(res) and res.first_violation is not None:
        k = int(np.searchsorted(res.t, res.first_violation.time_s))
        k = min(k, res.t.size - 1)
        ax.plot(res.t[k], y[k], "o", mfc="none", mec=c, ms=6, mew=1.5)
        return
    k = int(np.max(np.nonzero(np.isfinite(y))[0])) if np.any(np.isfinite(y)) else 0
    ax.plot(res.t[k], y[k], "x", color=c, ms=6, mew=1.5)


def _flew(res: SimulationResult) -> bool:
    """Flew the whole horizon (inside the boxes or not): its values bound the view of the error panels."""
    return bool(res.t.size) and res.t_end_s >= float(res.meta["horizon_s"]) - 1e-9


def _limits(ax: Any, pairs: Sequence[tuple[float, float]], label: str) -> None:
    """Dotted lines at a box's or an actuator's limits (the legend names the kind once)."""
    for k, (lo, hi) in enumerate(pairs):
        for b in (lo, hi):
            ax.axhline(b, color=COLORS["bound"], ls=":", lw=1, label=label if k == 0 and b == lo else None)


def _zoom(ax: Any, series: Sequence[tuple[np.ndarray, np.ndarray, str, str, bool]], t0: float, t1: float, title: str,
          where: tuple[float, float, float, float] = (0.58, 0.12, 0.4, 0.42),
          bounds: Sequence[float] = ()) -> Any:  # fmt: skip
    """An inset of ``ax`` over t0 <= t <= t1 of (t, y, colour, style, sets_scale) series.

    Its y range covers the series marked ``sets_scale`` (the runs that flew; a diverging run leaves the view)
    and the ``bounds``.
    """
    ins = ax.inset_axes(where)
    lo, hi = math.inf, -math.inf
    for t, y, c, ls, scales in series:
        m = (t >= t0) & (t <= t1) & np.isfinite(y)
        if np.any(m):
            ins.plot(t[m], y[m], ls, color=c, lw=0.9)
            if scales:
                lo, hi = min(lo, float(y[m].min())), max(hi, float(y[m].max()))
    for b in bounds:
        ins.axhline(b, color=COLORS["bound"], ls=":", lw=0.8)
        lo, hi = min(lo, b), max(hi, b)
    if math.isfinite(lo) and math.isfinite(hi):
        pad = 0.08 * max(hi - lo, 1e-9 * max(1.0, abs(hi)))
        ins.set_ylim(lo - pad, hi + pad)
    ins.set_xlim(t0, t1)
    ins.tick_params(labelsize=6)
    ins.set_title(title, fontsize=6, pad=2)
    ins.grid(alpha=0.3)
    return ins


def _marker_handles(results: Mapping[str, SimulationResult]) -> list[Any]:
    """Legend entries for the end markers that appear: x (ended early), o (left a box, flew on)."""
    from matplotlib.lines import Line2D

    out = []
    if any(not r.ok and not _flew(r) for r in results.values()):
        out.append(Line2D([], [], ls="none", marker="x", color="k", mew=1.5, label="x: the run ended"))
    if any(not r.ok and _flew(r) and r.first_violation is not None for r in results.values()):
        out.append(Line2D([], [], ls="none", marker="o", mfc="none", mec="k", mew=1.5,
                          label="o: left a box, flew on"))  # fmt: skip
    return out


def _legend_below(fig: Any, sources: Sequence[Any], results: Mapping[str, SimulationResult], ncol: int,
                  bottom: float) -> None:  # fmt: skip
    """One legend under the panels: the entries of ``sources`` (axes) and the end markers that appear."""
    handles: list[Any] = []
    labels: list[str] = []
    for ax in sources:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    marks = _marker_handles(results)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.legend(handles + marks, labels + [m.get_label() for m in marks], loc="lower center",
               ncol=min(ncol, len(labels) + len(marks)), fontsize=7, frameon=False)  # fmt: skip


def _zooms_useful(lengths: Sequence[float], zoom_s: float) -> bool:
    """A zoom over the first ``zoom_s`` seconds helps unless every run ends inside it (it would repeat the panel)."""
    return max(lengths, default=0.0) > 4 * zoom_s


def _letter(ax: Any, letter: str, text: str) -> None:
    ax.set_title(f"({letter}) {text}", loc="left", fontsize=8)


def plot_tracking(results: Mapping[str, SimulationResult], axes: Sequence[Any] | None = None,
                  zoom_s: float | None = 5.0) -> Any:  # fmt: skip
    """Fig. 4: V and h with their references and boxes, their tracking errors, and the applied inputs with their limits.

    Panels: (a) V, V_r and the V box; (b) V~ = V - V_r; (c) h, h_r and the h box; (d) h~ = h - h_r; (e) Phi and
    (f) de, applied (after faults and saturation), with the actuator limits. The error panels are scaled to the
    runs that flew the horizon (a run that diverges leaves the view; its end is marked with an ``x``) and carry an
    inset over the second half of the flight, where the residual is; (a), (c), (e), (f) carry an inset over the
    first ``zoom_s`` seconds, where the runs that fail end.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order (the references and boxes are taken from the first).
    axes : sequence of 6 matplotlib Axes, optional
        Axes for (a)-(f) (default: a new 3 x 2 figure).
    zoom_s : float, optional
        Length [s] of the early insets; None or 0 for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, ax = new_figure(3, 2, width=11.0, height=2.6, sharex=True)
        axes = [ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1], ax[2, 0], ax[2, 1]]
    fig = axes[0].figure
    first = next(iter(results.values()))
    T = float(first.meta["horizon_s"])
    act = first.meta["scenario"].get("actuators", {})
    ref = COLORS["reference"]
    flown = [r for r in results.values() if _flew(r)] or list(results.values())
    panels = ((axes[0], "V", 1.0, "V [ft/s]"), (axes[2], "h", 1.0, "h [ft]"), (axes[4], "Phi", 1.0, "Phi [-]"),
              (axes[5], "de", DEG, "de [deg]"))  # fmt: skip
    for k, (label, res) in enumerate(results.items()):
        c = color(label, k)
        for ax, name, scale, _ in panels:
            y = res[name] * scale
            ax.plot(res.t, y, color=c, label=f"{label} ({how_it_ended(res)})" if name == "V" else None)
            _end_marker(ax, res, y, c)
        for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
            ax.plot(res.t, res[name], color=c)
            _end_marker(ax, res, res[name], c)
    for ax, name in ((axes[0], "V"), (axes[2], "h")):
        ax.plot(first.t, first[f"{name}_r"], "--", color=ref, lw=1, label="reference" if name == "V" else None)
        lo, hi = _box(first, name)
        _limits(ax, [(lo, hi)], "box")
        ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    if "Phi" in act:
        _limits(axes[4], [tuple(act["Phi"])], "actuator limits")
    if "de_deg" in act:
        _limits(axes[5], [tuple(act["de_deg"])], "actuator limits")
    for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
        ax.axhline(0.0, color=ref, lw=0.8)
        y = np.concatenate([np.abs(r[name][np.isfinite(r[name])]) for r in flown] + [np.zeros(1)])
        top = max(float(y.max()), 1e-9) * 1.15
        ax.set_ylim(-top, top)
        tail = [(r.t, r[name], color(lab, k), "-", True) for k, (lab, r) in enumerate(results.items()) if _flew(r)]
        if tail:
            _zoom(ax, tail, T / 2, T, f"{T / 2:g}-{T:g} s", where=(0.55, 0.6, 0.43, 0.36))
    if zoom_s and _zooms_useful([float(r.t[-1]) for r in results.values() if r.t.size], zoom_s):
        for ax, name, scale, _ in panels:
            series = [(r.t, r[name] * scale, color(lab, k), "-", True) for k, (lab, r) in enumerate(results.items())]
            if name in ("V", "h"):
                series.append((first.t, first[f"{name}_r"], ref, "--", True))
            bounds: tuple[float, ...] = ()
            if name == "Phi" and "Phi" in act:
                bounds = tuple(act["Phi"])
            elif name == "de" and "de_deg" in act:
                bounds = tuple(act["de_deg"])
            _zoom(ax, series, 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=bounds,
                  where=(0.58, 0.1, 0.4, 0.42) if name in ("V", "h") else (0.58, 0.5, 0.4, 0.42))  # fmt: skip
    for ax, (_, _, _, ylabel) in zip((axes[0], axes[2], axes[4], axes[5]), panels, strict=True):
        ax.set_ylabel(ylabel)
    axes[1].set_ylabel("V - V_r [ft/s]")
    axes[3].set_ylabel("h - h_r [ft]")
    for ax, letter, text in zip(axes, "abcdef", ("velocity V and its reference", "velocity tracking error V~",
                                                 "altitude h and its reference", "altitude tracking error h~",
                                                 "fuel equivalence ratio Phi (applied)", "elevator de (applied)"),
                                strict=True):  # fmt: skip
        _letter(ax, letter, text)
    for ax in axes[4:]:
        ax.set_xlabel("t [s]")
    _legend_below(fig, (axes[0], axes[4]), results, ncol=4, bottom=0.06)
    return fig


def _draw_box_states(axes: Sequence[Any], results: Mapping[str, SimulationResult], zoom_s: float | None) -> None:
    """gamma, alpha, Q with their boxes, eta_1, eta_2 (Fig. 5 a-e), each with an inset over the first seconds."""
    first = next(iter(results.values()))
    units = dict(zip(first.layout.names, first.layout.units, strict=False))
    rows = [(n, u, k) for n, u, k in _BOX_STATES] + [(n, units.get(n, "-"), 1.0) for n in ("eta1", "eta2")]
    for ax, (name, unit, scale) in zip(axes, rows, strict=True):
        series = []
        for k, (label, res) in enumerate(results.items()):
            if name not in res.layout.names:
                continue
            c = color(label, k)
            y = res[name] * scale
            ax.plot(res.t, y, color=c, label=label)
            _end_marker(ax, res, y, c)
            series.append((res.t, y, c, "-", _flew(res)))
        ax.set_ylabel(f"{name} [{unit}]")
        bounds: tuple[float, ...] = ()
        if name in ("gamma", "alpha", "Q"):
            lo, hi = _box(first, name)
            bounds = (lo, hi)
            _limits(ax, [(lo, hi)], "box")
            w = hi - lo
            ax.set_ylim(lo - 0.6 * w, hi + 0.6 * w)  # diverging runs leave the view (their end is marked)
        elif name in first.layout.names:
            y = np.concatenate([r[name][np.isfinite(r[name])] for r in results.values() if _flew(r)] or
                               [first[name][np.isfinite(first[name])]])  # fmt: skip
            if y.size:
                span = max(float(np.ptp(y)), 1e-6)
                ax.set_ylim(float(y.min()) - 0.5 * span, float(y.max()) + 0.5 * span)
        if zoom_s and series and _zooms_useful([float(t[-1]) for t, *_ in series if t.size], zoom_s):
            _zoom(ax, series, 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=bounds, where=(0.58, 0.55, 0.4, 0.4))


_STYLES = ("-", "--", "-.", ":")


def _draw_adaptive(axes: Sequence[Any], res: SimulationResult, label: str) -> None:
    """omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of one run of the built-in family (Fig. 5 f-j).

    Lines that lie on top of each other stay apart by their styles (solid, dashed, dash-dot, dotted), and each
    legend entry gives the signal's first and last value.
    """

    def draw(ax: Any, y: np.ndarray, name: str, k: int) -> None:
        fin = y[np.isfinite(y)]
        span = f" ({fin[0]:.3g} -> {fin[-1]:.3g})" if fin.size else ""
        ax.plot(res.t, y, _STYLES[k % 4], color=f"C{k}", lw=1.6 - 0.25 * (k % 4), label=f"{name}{span}")

    for i in range(1, 5):
        draw(axes[0], res[f"omega{i}"], f"omega{i}", i - 1)
        draw(axes[1], res[f"N{i}"], f"N{i}", i - 1)
    for k, ch in enumerate(("V", "h", "gamma", "alpha", "Q")):
        draw(axes[2], res[f"Psi_{ch}"], f"Psi_{ch}", k)
        draw(axes[3], res.W_norm(ch), f"|W_{ch}|", k)
    for k, z in enumerate(("gamma", "alpha", "Q")):
        draw(axes[4], res[f"Ups_{z}"], f"Ups_{z}", k)
    for ax, name in zip(axes, ("omega_i [-]", "N_i [-]", "Psi^_x [-]", "||W^_x|| [-]", "Upsilon^_z [-]"), strict=True):
        ax.set_ylabel(name)
        ax.legend(fontsize=6, ncol=2, loc="best")


def plot_states(results: Mapping[str, SimulationResult], adaptive: str | None = None,
                axes: Sequence[Any] | None = None, zoom_s: float | None = 5.0) -> Any:  # fmt: skip
    """Fig. 5: (a)-(e) gamma, alpha, Q with their bounds, eta_1, eta_2 of every run, each with an inset over the
    first ``zoom_s`` seconds (the paper's zooms); (f)-(j) omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of the run
    ``adaptive`` (default: the first, if it is of the built-in family; else (a)-(e) only).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order (the bounds are taken from the first).
    adaptive : str, optional
        Label of the run (of the built-in family) whose adaptive signals are drawn.
    axes : sequence of 10 (or 5) matplotlib Axes, optional
        Axes for (a)-(j) (default: a new figure).
    zoom_s : float, optional
        Length [s] of the insets; None or 0 for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    labels = list(results)
    who = adaptive or labels[0]
    with_adaptive = results[who].layout.is_family
    if axes is None:
        if with_adaptive:
            fig, ax = new_figure(5, 2, width=11, height=2.0)
            axes = [*ax[:, 0], *ax[:, 1]]
        else:
            fig, ax = new_figure(5, 1, width=7.5, height=2.0, sharex=True)
            axes = list(ax[:, 0])
    fig = axes[0].figure
    _draw_box_states(axes[:5], results, zoom_s)
    texts = ["flight path angle gamma", "angle of attack alpha", "pitch rate Q", "flexible state eta_1",
             "flexible state eta_2"]  # fmt: skip
    if with_adaptive and len(axes) >= 10:
        _draw_adaptive(axes[5:10], results[who], who)
        texts += [f"{n} of {who}" for n in ("omega_i", "N_i", "Psi^_x", "||W^_x||", "Upsilon^_z")]
    for ax, letter, text in zip(axes, "abcdefghij", texts, strict=False):
        _letter(ax, letter, text)
    for ax in (axes[4], axes[-1]):
        ax.set_xlabel("t [s]")
    _legend_below(fig, (axes[0],), results, ncol=6, bottom=0.04)
    return fig


def plot_adaptive(res: SimulationResult, label: str = "") -> Any:
    """The adaptive signals of one run of the built-in family: (a) omega_i, (b) N_i, (c) Psi^_x, (d) ||W^_x||,
    (e) Upsilon^_z (Fig. 5 f-j), on a symmetric-log time axis (linear below 1 s) so that the first second shows.

    Parameters
    ----------
    res : SimulationResult
        A run of the built-in family.
    label : str
        Its name in the titles (default: the controller's name).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..errors import InputError

    if not res.layout.is_family:
        raise InputError("plot: --what adaptive needs a run of the built-in controller family (a plug-in has no "
                         "omega_i, N_i or estimates)")  # fmt: skip
    label = label or str(res.meta.get("controller_name", ""))
    fig, ax = new_figure(5, 1, width=7.5, height=1.9, sharex=True)
    axes = list(ax[:, 0])
    _draw_adaptive(axes, res, label)
    for a, letter, text in zip(axes, "abcde", ("omega_i", "N_i", "Psi^_x", "||W^_x||", "Upsilon^_z"), strict=True):
        _letter(a, letter, f"{text} of {label}")
        a.set_xscale("symlog", linthresh=1.0)
    axes[-1].set_xlabel("t [s] (symmetric log: linear below 1 s)")
    fig.tight_layout()
    return fig


def plot_inputs(results: Mapping[str, SimulationResult], zoom_s: float | None = 2.0) -> Any:
    """The inputs: (a) Phi and (b) de as commanded (thin) and applied (after faults and saturation, thick) with the
    actuator limits (a command far beyond them leaves the view), (c) Phi' and (d) de' of the applied inputs;
    insets over the first ``zoom_s`` seconds.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order.
    zoom_s : float, optional
        Length [s] of the insets; None or 0 for none.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = new_figure(2, 2, width=11, height=2.6, sharex=True)
    axes = [ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]]
    first = next(iter(results.values()))
    act = first.meta["scenario"].get("actuators", {})
    series: dict[int, list[tuple[np.ndarray, np.ndarray, str, str, bool]]] = {0: [], 1: [], 2: [], 3: []}
    for k, (label, res) in enumerate(results.items()):
        c = color(label, k)
        for j, (name, scale) in enumerate((("Phi", 1.0), ("de", DEG))):
            cmd = res[f"{name}_cmd"] * scale
            app = res[name] * scale
            axes[j].plot(res.t, cmd, color=c, lw=0.7, alpha=0.6, label=f"{label}: commanded" if j == 0 else None)
            axes[j].plot(
                res.t, app, color=c, lw=1.4, label=f"{label}: applied ({how_it_ended(res)})" if j == 0 else None
            )
            _end_marker(axes[j], res, app, c)
            rate = np.gradient(app, res.t) if res.t.size > 1 else np.zeros_like(app)
            axes[2 + j].plot(res.t, rate, color=c, lw=1.0)
            series[j].append((res.t, app, c, "-", True))
            series[2 + j].append((res.t, rate, c, "-", _flew(res)))
    for j, key in enumerate(("Phi", "de_deg")):
        if key in act:
            lo, hi = act[key]
            _limits(axes[j], [(lo, hi)], "actuator limits")
            axes[j].set_ylim(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo))  # a command beyond the limits leaves the view
    if zoom_s and _zooms_useful([float(r.t[-1]) for r in results.values() if r.t.size], zoom_s):
        for j in range(4):
            b = tuple(act.get(("Phi", "de_deg")[j], ())) if j < 2 else ()
            _zoom(axes[j], series[j], 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=b, where=(0.58, 0.5, 0.4, 0.42))
    for a, letter, text, unit in zip(axes, "abcd", ("Phi, commanded and applied", "de, commanded and applied",
                                                    "rate of the applied Phi", "rate of the applied de"),
                                     ("Phi [-]", "de [deg]", "Phi' [1/s]", "de' [deg/s]"), strict=True):  # fmt: skip
        _letter(a, letter, text)
        a.set_ylabel(unit)
    for a in axes[2:]:
        a.set_xlabel("t [s]")
    _legend_below(fig, (axes[0],), results, ncol=3, bottom=0.13)
    return fig


PAPER_LABELS = {"IAE_V": "IAE V~", "ITAE_V": "ITAE V~", "RMSE_V": "RMSE V~", "MACA_Phi": "MACA Phi",
                "MACA_Phi_rate": "MACA Phi'", "IAE_h": "IAE h~", "ITAE_h": "ITAE h~", "RMSE_h": "RMSE h~",
                "MACA_de_deg": "MACA de", "MACA_de_rate_deg": "MACA de'"}  # fmt: skip
INDEX_UNITS = {"IAE_V": "ft/s s", "ITAE_V": "ft/s s^2", "RMSE_V": "ft/s", "MACA_Phi": "-", "MACA_Phi_rate": "1/s",
               "IAE_h": "ft s", "ITAE_h": "ft s^2", "RMSE_h": "ft", "MACA_de_deg": "deg",
               "MACA_de_rate_deg": "deg/s"}  # fmt: skip
"""Units of the Table I indices (:func:`hfvlab.metrics.indices_from_accumulators`)."""


def how_it_ended(res: SimulationResult) -> str:
    """``OK``, ``STATUS at t s`` for a run that ended early, or when it first left a box for one that flew on."""
    if res.ok:
        return res.status.name
    if res.t_end_s >= res.meta["horizon_s"] - 1e-9 and res.first_violation is not None:
        return f"left a box at {res.first_violation.time_s:.3g} s, flew on"
    return f"{res.status.name} at {res.t_end_s:.3g} s"


def window_rms(t: np.ndarray, e: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The RMS of ``e`` over consecutive windows of ``window_s`` (the last, partial one left out): (centres, RMS)."""
    edges = np.arange(float(t[0]), float(t[-1]) - window_s + 1e-9, window_s)
    mid, rms = [], []
    for a in edges:
        m = (t >= a) & (t < a + window_s)
        if m.any():
            mid.append(a + 0.5 * window_s)
            rms.append(float(np.sqrt(np.mean(np.asarray(e)[m] ** 2))))
    return np.asarray(mid), np.asarray(rms)


def plot_tracking_log(results: Mapping[str, SimulationResult], targets: Mapping[str, float],
                      window_s: float = 5.0) -> Any:  # fmt: skip
    """The tracking errors on a log scale: the RMS of h~ and V~ over windows of ``window_s``, per run.

    Fig. 4's linear axes are set by the largest error; here the floor's 1e-4 ft and a configuration near the paper's
    0.1 ft can be read beside one of 100 ft. Each run is drawn over the time it flew.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Label -> run.
    targets : mapping
        ``{"h": ..., "V": ...}``: a level drawn dotted in each panel (the paper's Table I RMSE of PCA), [ft], [ft/s].
    window_s : float
        Width of the RMS windows [s].

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = new_figure(1, 2, width=10.0, height=3.4)
    axes = np.ravel(axes)
    for ax, (name, unit, letter) in zip(axes, (("h", "ft", "a"), ("V", "ft/s", "b")), strict=True):
        for k, (label, res) in enumerate(results.items()):
            mid, rms = window_rms(res.t, res[f"e_{name}"], window_s)
            ax.semilogy(mid, np.maximum(rms, 1e-12), color=color(label, k), label=f"{label} ({how_it_ended(res)})")
        ax.axhline(targets[name], color=COLORS["bound"], ls=":", lw=1.0,
                   label=f"the paper's RMSE of PCA, {targets[name]:g} {unit}")  # fmt: skip
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"RMS of {name}~ over {window_s:g} s [{unit}]")
        _letter(ax, letter, f"{'altitude' if name == 'h' else 'velocity'} tracking error, RMS per {window_s:g} s window")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=min(5, len(labels)), fontsize=7, frameon=False)
    return fig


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
            if math.isfinite(v) and v <= 0:  # a log axis cannot draw it: say so where its bar would stand
                ax.annotate("= 0", (x, 0.02), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=7,
                            fontweight="bold", color=color(lab, k))  # fmt: skip
            elif not math.isfinite(v):
                ax.annotate("n/a", (x, 0.02), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=6,
                            color=color(lab, k))  # fmt: skip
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
        ax.set_title(f"({letter}) {PAPER_LABELS[key]} [{INDEX_UNITS[key]}]")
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
        for i in range(1, 5):  # styles keep coinciding lines apart (several omega_i often stay at omega_i(0))
            for ax, name in ((axes[col * 2], f"omega{i}"), (axes[col * 2 + 1], f"N{i}")):
                ax.plot(res.t, res[name], _STYLES[i - 1], color=f"C{i - 1}", lw=1.6 - 0.25 * (i - 1), label=name)
        end = f" - {res.status.name} at {res.t_end_s:.3g} s" if not res.ok else ""
        axes[col * 2].set_title(f"({'ac'[col]}) omega_i [-], {case}{end}", fontsize=8)
        axes[col * 2 + 1].set_title(f"({'bd'[col]}) N_i [-], {case}{end}", fontsize=8)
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
