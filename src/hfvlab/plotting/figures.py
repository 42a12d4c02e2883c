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

Symbols are set in matplotlib's mathtext (:data:`SYMBOLS`). Runs are told apart by colour and by line style
(:func:`hfvlab.plotting.style.run_style`), so that a run drawn over another that it coincides with leaves it
visible; a box, an actuator's limits and a reference each have a style of their own. The first seconds of a long
flight are stretched (:func:`hfvlab.plotting.layout.stretch_start`); the insets and the legends inside the panels sit
off the data (:func:`hfvlab.plotting.layout.place_inset`, :func:`hfvlab.plotting.layout.place_legend`).
"""

from __future__ import annotations

import math
import re
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..metrics import METRIC_KEYS
from ..sim.result import SimulationResult
from .layout import place_inset, place_legend, stretch_start, stretch_used
from .style import BOX_STYLE, COLORS, DEG, LIMIT_STYLE, REFERENCE_STYLE, color, new_figure, run_style

__all__ = [
    "plot_tracking",
    "plot_tracking_log",
    "plot_states",
    "plot_adaptive",
    "plot_inputs",
    "plot_indices",
    "plot_nussbaum_cases",
    "plot_failures",
    "SYMBOLS",
    "flips",
    "with_jumps",
    "zooms_useful",
]

SYMBOLS = {"V": r"$V$", "h": r"$h$", "gamma": r"$\gamma$", "alpha": r"$\alpha$", "Q": r"$Q$", "eta1": r"$\eta_1$",
           "eta2": r"$\eta_2$", "Phi": r"$\Phi$", "de": r"$\delta_e$"}  # fmt: skip
"""The mathtext symbol of each signal drawn."""

_SUB = {"V": "V", "h": "h", "gamma": r"\gamma", "alpha": r"\alpha", "Q": "Q"}  # a channel as a subscript

_BOX_STATES = (("gamma", "deg", DEG), ("alpha", "deg", DEG), ("Q", "deg/s", DEG))

_WORDS = ((re.compile(r"\bomega(\d)\b"), r"$\\omega_\1$"), (re.compile(r"\bomega\b"), r"$\\omega$"),
          (re.compile(r"\beta(\d)\b"), r"$\\eta_\1$"), (re.compile(r"\balpha\b"), r"$\\alpha$"),
          (re.compile(r"\bgamma\b"), r"$\\gamma$"), (re.compile(r"\bPhi\b"), r"$\\Phi$"),
          (re.compile(r"\bde\b"), r"$\\delta_e$"))  # fmt: skip


def math_words(text: str) -> str:
    """``text`` (a failure message, say) with the signals' ASCII names set as mathtext: alpha -> $\\alpha$, ..."""
    text = text.replace("$", r"\$")
    for pattern, symbol in _WORDS:
        text = pattern.sub(symbol, text)
    return text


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


def _limits(ax: Any, pairs: Sequence[tuple[float, float]], kind: str) -> None:
    """Lines at a box's (``kind="box"``) or an actuator's (``"actuator limits"``) limits, each kind in its own
    style; the legend names the kind once."""
    style = BOX_STYLE if kind == "box" else LIMIT_STYLE
    for k, (lo, hi) in enumerate(pairs):
        for b in (lo, hi):
            ax.axhline(b, **style, gid=kind, label=kind if k == 0 and b == lo else None)


Series = tuple[np.ndarray, np.ndarray, str, dict[str, Any], bool]
"""One trace of an inset: (t, y, colour, line style of :func:`run_style`, whether it sets the inset's y range)."""


def _zoom(ax: Any, series: Sequence[Series], t0: float, t1: float, title: str,
          where: tuple[float, float, float, float] = (0.58, 0.12, 0.4, 0.42), bounds: Sequence[float] = (),
          bound_kind: str = "box") -> Any:  # fmt: skip
    """An inset of ``ax`` over t0 <= t <= t1 of ``series``, at ``where`` or wherever it covers no trace of ``ax``.

    Its y range covers the series marked to set the scale (the runs that flew; a diverging run leaves the view)
    and the ``bounds`` (drawn in the style of ``bound_kind``).
    """
    lo, hi = math.inf, -math.inf
    for t, y, _, _, scales in series:
        m = (t >= t0) & (t <= t1) & np.isfinite(y)
        if scales and np.any(m):
            lo, hi = min(lo, float(y[m].min())), max(hi, float(y[m].max()))
    for b in bounds:
        lo, hi = min(lo, b), max(hi, b)
    style = BOX_STYLE if bound_kind == "box" else LIMIT_STYLE

    def draw(ins: Any) -> None:
        for t, y, c, st, _ in series:
            m = (t >= t0) & (t <= t1) & np.isfinite(y)
            if np.any(m):
                ins.plot(t[m], y[m], color=c, ls=st.get("ls", "-"), lw=0.6 * st.get("lw", 1.5),
                         drawstyle=st.get("drawstyle", "default"))  # fmt: skip
        for b in bounds:
            ins.axhline(b, **{**style, "lw": 0.8}, gid=bound_kind)
        if math.isfinite(lo) and math.isfinite(hi):
            pad = 0.08 * max(hi - lo, 1e-9 * max(1.0, abs(hi)))
            ins.set_ylim(lo - pad, hi + pad)
        ins.set_xlim(t0, t1)
        ins.tick_params(labelsize=6)
        ins.set_title(title, fontsize=6, pad=2)
        ins.grid(alpha=0.3)

    return place_inset(ax, draw, where)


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
               ncol=min(ncol, len(labels) + len(marks)), fontsize=7, frameon=False, handlelength=3.0)  # fmt: skip


def zooms_useful(lengths: Sequence[float], zoom_s: float) -> bool:
    """A zoom over the first ``zoom_s`` seconds helps unless every run ends inside it (it would repeat the panel)."""
    return max(lengths, default=0.0) > 4 * zoom_s


def _letter(ax: Any, letter: str, text: str) -> None:
    ax.set_title(f"({letter}) {text}", loc="left", fontsize=8)


def _time_axes(axes: Sequence[Any], results: Mapping[str, SimulationResult], stretch_s: float | None) -> str:
    """Stretch the first ``stretch_s`` seconds of ``axes`` if the longest run is long; the x label to use."""
    t_end = max((float(r.t[-1]) for r in results.values() if r.t.size), default=0.0)
    if stretch_s is not None and stretch_used(t_end, stretch_s):
        stretch_start(axes, t_end, float(stretch_s))
        return f"t [s] (shaded: the first {stretch_s:g} s, stretched)"
    return "t [s]"


def plot_tracking(results: Mapping[str, SimulationResult], axes: Sequence[Any] | None = None,
                  zoom_s: float | None = 5.0, stretch_s: float | None = 2.0) -> Any:  # fmt: skip
    """Fig. 4: V and h with their references and boxes, their tracking errors, and the applied inputs with their limits.

    Panels: (a) V, V_r and the V box; (b) V~ = V - V_r; (c) h, h_r and the h box; (d) h~ = h - h_r; (e) Phi and
    (f) de, applied (after faults and saturation), with the actuator limits. The error panels are scaled to the
    runs that flew the horizon (a run that diverges leaves the view; its end is marked with an ``x``) and carry an
    inset over the second half of the flight, where the residual is; (a), (c), (e), (f) carry an inset over the
    first ``zoom_s`` seconds, where the runs that fail end. Every inset sits where it covers no trace. The first
    ``stretch_s`` seconds of a long flight take a share of the width of their own (shaded).

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order (the references and boxes are taken from the first).
    axes : sequence of 6 matplotlib Axes, optional
        Axes for (a)-(f) (default: a new 3 x 2 figure).
    zoom_s : float, optional
        Length [s] of the early insets; None or 0 for none.
    stretch_s : float, optional
        Length [s] of the stretched start of the time axis (when the longest run is more than ten times as long);
        None for a plain linear axis.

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
    flown = [r for r in results.values() if _flew(r)] or list(results.values())
    panels = ((axes[0], "V", 1.0, "ft/s"), (axes[2], "h", 1.0, "ft"), (axes[4], "Phi", 1.0, "-"),
              (axes[5], "de", DEG, "deg"))  # fmt: skip
    for k, (label, res) in enumerate(results.items()):
        c, st = color(label, k), run_style(k)
        for ax, name, scale, _ in panels:
            y = res[name] * scale
            ax.plot(res.t, y, color=c, **st, label=f"{label} ({how_it_ended(res)})" if name == "V" else None)
            _end_marker(ax, res, y, c)
        for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
            ax.plot(res.t, res[name], color=c, **st)
            _end_marker(ax, res, res[name], c)
    for ax, name in ((axes[0], "V"), (axes[2], "h")):
        ax.plot(first.t, first[f"{name}_r"], **REFERENCE_STYLE, label="reference" if name == "V" else None)
        lo, hi = _box(first, name)
        _limits(ax, [(lo, hi)], "box")
        ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    if "Phi" in act:
        _limits(axes[4], [tuple(act["Phi"])], "actuator limits")
    if "de_deg" in act:
        _limits(axes[5], [tuple(act["de_deg"])], "actuator limits")
    for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
        ax.axhline(0.0, color=REFERENCE_STYLE["color"], lw=0.8, gid="zero")
        y = np.concatenate([np.abs(r[name][np.isfinite(r[name])]) for r in flown] + [np.zeros(1)])
        top = max(float(y.max()), 1e-9) * 1.15
        ax.set_ylim(-top, top)
    xlabel = _time_axes(axes, results, stretch_s)
    for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
        tail = [(r.t, r[name], color(lab, k), run_style(k), True) for k, (lab, r) in enumerate(results.items())
                if _flew(r)]  # fmt: skip
        if tail:
            _zoom(ax, tail, T / 2, T, f"{T / 2:g}-{T:g} s", where=(0.55, 0.63, 0.43, 0.3))
    if zoom_s and zooms_useful([float(r.t[-1]) for r in results.values() if r.t.size], zoom_s):
        for ax, name, scale, _ in panels:
            series: list[Series] = [(r.t, r[name] * scale, color(lab, k), run_style(k), True)
                                    for k, (lab, r) in enumerate(results.items())]  # fmt: skip
            if name in ("V", "h"):
                series.append((first.t, first[f"{name}_r"], REFERENCE_STYLE["color"], {"ls": "--", "lw": 1.5}, True))
            key = {"Phi": "Phi", "de": "de_deg"}.get(name, "")
            bounds = tuple(act[key]) if key in act else ()
            _zoom(ax, series, 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=bounds, bound_kind="actuator limits",
                  where=(0.58, 0.1, 0.4, 0.42) if name in ("V", "h") else (0.58, 0.5, 0.4, 0.42))  # fmt: skip
    for ax, name, _, unit in panels:
        ax.set_ylabel(f"{SYMBOLS[name]} [{unit}]")
    axes[1].set_ylabel(r"$\tilde V = V - V_r$ [ft/s]")
    axes[3].set_ylabel(r"$\tilde h = h - h_r$ [ft]")
    for ax, letter, text in zip(axes, "abcdef", (r"velocity $V$ and its reference", r"velocity tracking error $\tilde V$",
                                                 r"altitude $h$ and its reference", r"altitude tracking error $\tilde h$",
                                                 r"fuel equivalence ratio $\Phi$ (applied)",
                                                 r"elevator deflection $\delta_e$ (applied)"), strict=True):  # fmt: skip
        _letter(ax, letter, text)
    for ax in axes[4:]:
        ax.set_xlabel(xlabel)
    _legend_below(fig, (axes[0], axes[4]), results, ncol=4, bottom=0.06)
    return fig


def _draw_box_states(axes: Sequence[Any], results: Mapping[str, SimulationResult]) -> list[list[Series]]:
    """gamma, alpha, Q with their boxes, eta_1, eta_2 (Fig. 5 a-e); returns each panel's series for its inset."""
    first = next(iter(results.values()))
    units = dict(zip(first.layout.names, first.layout.units, strict=False))
    rows = [(n, u, k) for n, u, k in _BOX_STATES] + [(n, units.get(n, "-"), 1.0) for n in ("eta1", "eta2")]
    out = []
    for ax, (name, unit, scale) in zip(axes, rows, strict=True):
        series: list[Series] = []
        for k, (label, res) in enumerate(results.items()):
            if name not in res.layout.names:
                continue
            c, st = color(label, k), run_style(k)
            y = res[name] * scale
            ax.plot(res.t, y, color=c, **st, label=label)
            _end_marker(ax, res, y, c)
            series.append((res.t, y, c, st, _flew(res)))
        ax.set_ylabel(f"{SYMBOLS[name]} [{unit}]")
        if name in ("gamma", "alpha", "Q"):
            lo, hi = _box(first, name)
            _limits(ax, [(lo, hi)], "box")
            w = hi - lo
            ax.set_ylim(lo - 0.6 * w, hi + 0.6 * w)  # diverging runs leave the view (their end is marked)
        elif name in first.layout.names:
            y = np.concatenate([r[name][np.isfinite(r[name])] for r in results.values() if _flew(r)] or
                               [first[name][np.isfinite(first[name])]])  # fmt: skip
            if y.size:
                span = max(float(np.ptp(y)), 1e-6)
                ax.set_ylim(float(y.min()) - 0.5 * span, float(y.max()) + 0.5 * span)
        out.append(series)
    return out


def _zoom_box_states(axes: Sequence[Any], first: SimulationResult, series: Sequence[Sequence[Series]],
                     zoom_s: float | None) -> None:  # fmt: skip
    """The insets of Fig. 5 (a)-(e) over the first ``zoom_s`` seconds (the paper's zooms), with the boxes."""
    for ax, name, ser in zip(axes, ("gamma", "alpha", "Q", "eta1", "eta2"), series, strict=True):
        if zoom_s and ser and zooms_useful([float(t[-1]) for t, *_ in ser if t.size], zoom_s):
            bounds = _box(first, name) if name in ("gamma", "alpha", "Q") else ()
            _zoom(ax, ser, 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=bounds, where=(0.58, 0.55, 0.4, 0.36))


_STYLES = ("-", "--", "-.", ":")

_ADAPTIVE = (r"$\omega_i$", r"$N_i$", r"$\hat\Psi_x$", r"$\|\hat W_x\|$", r"$\hat\Upsilon_z$")
"""The symbols of Fig. 5 (f)-(j)."""


def flips(omega: np.ndarray, tol: float = 0.1) -> np.ndarray:
    """The samples k after which ``omega`` flips sign at once: omega[k + 1] = -omega[k] within ``tol`` of its size.

    A sign search flips an omega_i between two samples; a sign change of an omega_i that adapts continuously takes
    many samples and is not a flip.
    """
    a, b = omega[:-1], omega[1:]
    size = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore"):
        return np.nonzero((a * b < 0) & (np.abs(a + b) <= tol * size))[0]


def with_jumps(t: np.ndarray, y: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` with a vertical jump at each flip ``at`` (from :func:`flips`): the point (t[k + 1], y[k]) inserted
    before sample k + 1, so that the flip is drawn as a step at the sample that records it while the rest of the
    signal stays linear between its samples."""
    if not at.size:
        return t, y
    return np.insert(t, at + 1, t[at + 1]), np.insert(y, at + 1, y[at])


def _draw_adaptive(axes: Sequence[Any], res: SimulationResult, label: str) -> None:
    """omega_i, N_i, Psi^_x, ||W^_x||, Upsilon^_z of one run of the built-in family (Fig. 5 f-j).

    Lines that lie on top of each other stay apart by their styles (solid, dashed, dash-dot, dotted), and each
    legend entry gives the signal's first and last value (the legends are placed by :func:`_legends_off_data` once
    the layout is final). A flip of the sign search in omega_i (and N_i) is drawn as a vertical jump
    (:func:`with_jumps`), not a ramp between two samples.
    """

    def draw(ax: Any, y: np.ndarray, name: str, k: int, at: np.ndarray | None = None) -> None:
        fin = y[np.isfinite(y)]
        span = f" ({fin[0]:.3g} \u2192 {fin[-1]:.3g})" if fin.size else ""
        t, y = with_jumps(res.t, y, at) if at is not None else (res.t, y)
        ax.plot(t, y, _STYLES[k % 4], color=f"C{k}", lw=1.6 - 0.25 * (k % 4), label=f"{name}{span}")

    for i in range(1, 5):
        at = flips(res[f"omega{i}"])
        draw(axes[0], res[f"omega{i}"], rf"$\omega_{i}$", i - 1, at)
        draw(axes[1], res[f"N{i}"], rf"$N_{i}$", i - 1, at)
    for k, ch in enumerate(("V", "h", "gamma", "alpha", "Q")):
        draw(axes[2], res[f"Psi_{ch}"], rf"$\hat\Psi_{{{_SUB[ch]}}}$", k)
        draw(axes[3], res.W_norm(ch), rf"$\|\hat W_{{{_SUB[ch]}}}\|$", k)
    for k, z in enumerate(("gamma", "alpha", "Q")):
        draw(axes[4], res[f"Ups_{z}"], rf"$\hat\Upsilon_{{{_SUB[z]}}}$", k)
    for ax, name in zip(axes, _ADAPTIVE, strict=True):
        ax.set_ylabel(f"{name} [-]")


def _legends_off_data(axes: Sequence[Any]) -> None:
    """Each panel's legend where it covers none of its lines (:func:`hfvlab.plotting.layout.place_legend`); to be
    called once the figure's layout and the panels' scales are final."""
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            place_legend(ax, fontsize=6, ncol=2)


def plot_states(results: Mapping[str, SimulationResult], adaptive: str | None = None,
                axes: Sequence[Any] | None = None, zoom_s: float | None = 5.0,
                stretch_s: float | None = 2.0) -> Any:  # fmt: skip
    """Fig. 5: (a)-(e) gamma, alpha, Q with their bounds, eta_1, eta_2 of every run, each with an inset over the
    first ``zoom_s`` seconds (the paper's zooms, placed where they cover no trace); (f)-(j) omega_i, N_i, Psi^_x,
    ||W^_x||, Upsilon^_z of the run ``adaptive`` (default: the first, if it is of the built-in family; else (a)-(e)
    only). The first ``stretch_s`` seconds of a long flight take a share of the width of their own (shaded).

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
    stretch_s : float, optional
        Length [s] of the stretched start of the time axis; None for a plain linear axis.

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
    series = _draw_box_states(axes[:5], results)
    texts = [r"flight path angle $\gamma$", r"angle of attack $\alpha$", r"pitch rate $Q$",
             r"flexible state $\eta_1$", r"flexible state $\eta_2$"]  # fmt: skip
    if with_adaptive and len(axes) >= 10:
        _draw_adaptive(axes[5:10], results[who], who)
        texts += [f"{n} of {who}" for n in _ADAPTIVE]
    xlabel = _time_axes(axes, results, stretch_s)
    _zoom_box_states(axes[:5], next(iter(results.values())), series, zoom_s)
    for ax, letter, text in zip(axes, "abcdefghij", texts, strict=False):
        _letter(ax, letter, text)
    for ax in (axes[4], axes[-1]):
        ax.set_xlabel(xlabel)
    _legend_below(fig, (axes[0],), results, ncol=6, bottom=0.04)
    if with_adaptive and len(axes) >= 10:
        _legends_off_data(axes[5:10])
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
    for a, letter, text in zip(axes, "abcde", _ADAPTIVE, strict=True):
        _letter(a, letter, f"{text} of {label}")
        a.set_xscale("symlog", linthresh=1.0)
    axes[-1].set_xlabel("t [s] (symmetric log: linear below 1 s)")
    fig.tight_layout()
    _legends_off_data(axes)
    return fig


def plot_inputs(results: Mapping[str, SimulationResult], zoom_s: float | None = 2.0,
                stretch_s: float | None = 2.0) -> Any:  # fmt: skip
    """The inputs: (a) Phi and (b) de as commanded (thin) and applied (after faults and saturation, thick) with the
    actuator limits (a command far beyond them leaves the view), (c) Phi' and (d) de' of the applied inputs;
    insets over the first ``zoom_s`` seconds, placed where they cover no trace; the first ``stretch_s`` seconds of
    a long flight stretched.

    Parameters
    ----------
    results : mapping of str to SimulationResult
        Runs by label, in drawing order.
    zoom_s : float, optional
        Length [s] of the insets; None or 0 for none.
    stretch_s : float, optional
        Length [s] of the stretched start of the time axis; None for a plain linear axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = new_figure(2, 2, width=11, height=2.6, sharex=True)
    axes = [ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]]
    first = next(iter(results.values()))
    act = first.meta["scenario"].get("actuators", {})
    series: dict[int, list[Series]] = {0: [], 1: [], 2: [], 3: []}
    for k, (label, res) in enumerate(results.items()):
        c, st = color(label, k), run_style(k)
        for j, (name, scale) in enumerate((("Phi", 1.0), ("de", DEG))):
            cmd = res[f"{name}_cmd"] * scale
            app = res[name] * scale
            axes[j].plot(res.t, cmd, color=c, ls=st["ls"], lw=0.7, alpha=0.6,
                         label=f"{label}: commanded" if j == 0 else None)  # fmt: skip
            axes[j].plot(res.t, app, color=c, **st, label=f"{label}: applied ({how_it_ended(res)})" if j == 0 else None)
            _end_marker(axes[j], res, app, c)
            rate = np.gradient(app, res.t) if res.t.size > 1 else np.zeros_like(app)
            axes[2 + j].plot(res.t, rate, color=c, **st)
            series[j].append((res.t, app, c, st, True))
            series[2 + j].append((res.t, rate, c, st, _flew(res)))
    for j, key in enumerate(("Phi", "de_deg")):
        if key in act:
            lo, hi = act[key]
            _limits(axes[j], [(lo, hi)], "actuator limits")
            axes[j].set_ylim(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo))  # a command beyond the limits leaves the view
    xlabel = _time_axes(axes, results, stretch_s)
    if zoom_s and zooms_useful([float(r.t[-1]) for r in results.values() if r.t.size], zoom_s):
        for j in range(4):
            b = tuple(act.get(("Phi", "de_deg")[j], ())) if j < 2 else ()
            _zoom(axes[j], series[j], 0.0, float(zoom_s), f"first {zoom_s:g} s", bounds=b, bound_kind="actuator limits",
                  where=(0.58, 0.5, 0.4, 0.42))  # fmt: skip
    for a, letter, text, unit in zip(axes, "abcd", (r"$\Phi$, commanded and applied", r"$\delta_e$, commanded and applied",
                                                    r"rate of the applied $\Phi$", r"rate of the applied $\delta_e$"),
                                     (r"$\Phi$ [-]", r"$\delta_e$ [deg]", r"$\dot\Phi$ [1/s]",
                                      r"$\dot\delta_e$ [deg/s]"), strict=True):  # fmt: skip
        _letter(a, letter, text)
        a.set_ylabel(unit)
    for a in axes[2:]:
        a.set_xlabel(xlabel)
    _legend_below(fig, (axes[0],), results, ncol=3, bottom=0.13)
    return fig


PAPER_LABELS = {"IAE_V": r"IAE $\tilde V$", "ITAE_V": r"ITAE $\tilde V$", "RMSE_V": r"RMSE $\tilde V$",
                "MACA_Phi": r"MACA $\Phi$", "MACA_Phi_rate": r"MACA $\dot\Phi$", "IAE_h": r"IAE $\tilde h$",
                "ITAE_h": r"ITAE $\tilde h$", "RMSE_h": r"RMSE $\tilde h$", "MACA_de_deg": r"MACA $\delta_e$",
                "MACA_de_rate_deg": r"MACA $\dot\delta_e$"}  # fmt: skip
"""The Table I indices by their symbols (mathtext)."""
INDEX_UNITS = {"IAE_V": r"ft/s$\cdot$s", "ITAE_V": r"ft/s$\cdot$s$^2$", "RMSE_V": "ft/s", "MACA_Phi": "-",
               "MACA_Phi_rate": "1/s", "IAE_h": r"ft$\cdot$s", "ITAE_h": r"ft$\cdot$s$^2$", "RMSE_h": "ft",
               "MACA_de_deg": "deg", "MACA_de_rate_deg": "deg/s"}  # fmt: skip
"""Units of the Table I indices (:func:`hfvlab.metrics.indices_from_accumulators`), as mathtext."""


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
    """The tracking errors on a log scale: (a) the RMS of h~ and (b) of V~ over windows of ``window_s``, per run.

    Fig. 4's linear axes are set by the largest error; here the floor's 1e-4 ft and a configuration near the paper's
    0.1 ft can be read beside one of 100 ft. Each run is drawn over the time it flew; the runs are named in one legend
    under the panels, each panel's level (its own value and unit) in a legend of its own, placed where it covers no
    trace.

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
    levels = []
    for ax, (name, unit, letter) in zip(axes, (("h", "ft", "a"), ("V", "ft/s", "b")), strict=True):
        for k, (label, res) in enumerate(results.items()):
            mid, rms = window_rms(res.t, res[f"e_{name}"], window_s)
            ax.semilogy(mid, np.maximum(rms, 1e-12), color=color(label, k), **run_style(k),
                        label=f"{label} ({how_it_ended(res)})")  # fmt: skip
        levels.append(ax.axhline(targets[name], color=COLORS["bound"], ls=":", lw=1.0, gid="level",
                                 label=rf"the paper's RMSE $\tilde {name}$ of PCA, {targets[name]:g} {unit}"))  # fmt: skip
        ax.set_xlabel("t [s]")
        ax.set_ylabel(rf"RMS of $\tilde {name}$ over {window_s:g} s [{unit}]")
        what = "altitude" if name == "h" else "velocity"
        _letter(ax, letter, rf"{what} tracking error $\tilde {name}$, RMS per {window_s:g} s window")
    handles, labels = axes[0].get_legend_handles_labels()
    runs = [(h, lab) for h, lab in zip(handles, labels, strict=True) if h not in levels]
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.legend([h for h, _ in runs], [lab for _, lab in runs], loc="lower center", ncol=min(5, len(runs)), fontsize=7,
               frameon=False, handlelength=3.0)  # fmt: skip
    for ax, level in zip(axes, levels, strict=True):  # each panel's own level, off its traces
        place_legend(ax, [level], fontsize=7, handlelength=3.0)
    return fig


_PATCH_GREY = "#8c8c8c"


def _bar_style(kind: str, c: str) -> dict[str, Any]:
    """How a bar of Fig. 6 is filled: ``ours`` solid, ``ended`` faded with a dashed edge, ``paper`` hollow, hatched."""
    from matplotlib.colors import to_rgba

    if kind == "ours":
        return {"facecolor": c, "edgecolor": c, "linewidth": 0.8}
    if kind == "ended":
        return {"facecolor": to_rgba(c, 0.25), "edgecolor": c, "linestyle": "--", "linewidth": 0.9}
    return {"facecolor": "white", "edgecolor": c, "hatch": "///", "linewidth": 0.8}


def _is_bottom_row(ax: Any) -> bool:
    spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
    return spec is None or spec.is_last_row()


def plot_indices(ours: Mapping[str, Mapping[str, float]], paper: Mapping[str, Mapping[str, float]] | None = None,
                 axes: Sequence[Any] | None = None, title: str = "",
                 ended: Mapping[str, str] | None = None) -> Any:  # fmt: skip
    """Fig. 6: each index of Table I as bars (log scale), ours filled and the paper's hollow and hatched.

    ``ours`` and ``paper`` map a controller label to its indices (keys of :data:`METRIC_KEYS`), so that a run that
    did not fly the horizon inside the boxes is not read beside those that did; a zero index is marked on the axis.
    A bar's colour is its controller's family (:func:`hfvlab.plotting.style.color`; the legend under the figure
    names the bars of each colour), its fill whose value it is: solid, ours; faded with a dashed edge, ours from a
    run that did not fly the horizon inside the boxes (``ended`` maps its label to how it ended, ``"ended 0.18 s"``;
    its label carries a dagger and the note under the figure says how it ended); hollow and hatched, the paper's
    (hatching means nothing else). The bars are labelled once, under the bottom row of panels; the paper's stand
    apart, after a gap.

    Parameters
    ----------
    ours : mapping of str to mapping of str to float
        Our indices per controller label (non-positive or non-finite values are not drawn).
    paper : mapping of str to mapping of str to float, optional
        The paper's indices per controller (e.g. :data:`hfvlab.reproduction.verdicts.PAPER_TABLE_I`).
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
    from matplotlib.patches import Patch

    ended = dict(ended or {})
    order = ("IAE_V", "ITAE_V", "RMSE_V", "MACA_Phi", "MACA_Phi_rate", "IAE_h", "ITAE_h", "RMSE_h", "MACA_de_deg",
             "MACA_de_rate_deg")  # fmt: skip
    assert set(order) == set(METRIC_KEYS)
    if axes is None:
        fig, ax = new_figure(2, 5, width=12, height=2.2)
        axes = list(ax.ravel())
    fig = axes[0].figure
    bars: list[tuple[str, str, Mapping[str, float], str, str]] = []  # (name, tick label, indices, kind, colour)
    for k, lab in enumerate(ours):
        kind = "ended" if lab in ended else "ours"
        bars.append((lab, f"{lab} \u2020" if kind == "ended" else lab, ours[lab], kind, color(lab, k)))
    for k, lab in enumerate(paper or {}):
        bars.append((f"{lab} (paper)", f"{lab} (paper)", (paper or {})[lab], "paper", color(lab.lower(), k)))
    xs = [float(i) if kind != "paper" else i + 0.7 for i, (_, _, _, kind, _) in enumerate(bars)]  # the paper apart
    for ax, key, letter in zip(axes, order, "abcdefghij", strict=True):
        for x, (_, _, vals, kind, c) in zip(xs, bars, strict=True):
            v = float(vals.get(key, math.nan))
            ax.bar(x, v if math.isfinite(v) and v > 0 else np.nan, width=0.8, **_bar_style(kind, c))
            if math.isfinite(v) and v <= 0:  # a log axis cannot draw it: say so where its bar would stand
                ax.annotate("= 0", (x, 0.02), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=7,
                            fontweight="bold", color=c)  # fmt: skip
            elif not math.isfinite(v):
                ax.annotate("n/a", (x, 0.02), xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=6,
                            color=c)  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlim(xs[0] - 0.7, xs[-1] + 0.7)
        ax.set_xticks(xs, [b[1] for b in bars] if _is_bottom_row(ax) else [""] * len(bars), rotation=90, fontsize=7)
        ax.grid(False, axis="x")
        ax.set_title(f"({letter}) {PAPER_LABELS[key]} [{INDEX_UNITS[key]}]")
    handles: list[Any] = []
    for c in dict.fromkeys(b[4] for b in bars):  # one entry per colour, naming its bars
        names = ", ".join(b[0] for b in bars if b[4] == c)
        handles.append(Patch(facecolor=c, edgecolor=c, label=names))
    handles.append(Patch(**_bar_style("ours", _PATCH_GREY), label="ours, flew the horizon inside the boxes"))
    if ended:
        handles.append(Patch(**_bar_style("ended", _PATCH_GREY), label="ours, did not (\u2020): not compared"))
    if paper:
        handles.append(Patch(**_bar_style("paper", _PATCH_GREY), label="the paper's Table I"))
    note = None
    if ended:
        note = fig.text(0.5, 0.005, textwrap.fill("\u2020 did not fly the horizon inside the boxes, not compared: "
                                                  + "; ".join(f"{lab} {how}" for lab, how in ended.items()), 200),
                        ha="center", va="bottom", fontsize=7)  # fmt: skip
    renderer = fig.canvas.get_renderer()
    y_leg = (note.get_window_extent(renderer).height / fig.bbox.height + 0.01) if note is not None else 0.005
    leg = fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, y_leg), ncol=min(4, len(handles)),
                     fontsize=7, frameon=False)  # fmt: skip
    bottom = y_leg + leg.get_window_extent(renderer).height / fig.bbox.height + 0.01
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def plot_nussbaum_cases(case1: SimulationResult, case2: SimulationResult, axes: Sequence[Any] | None = None,
                        title: str = "", log_time: bool = False) -> Any:  # fmt: skip
    """Fig. 7: (a) omega_i and (b) N_i in Case 1 (omega_i(0) = -0.05), (c), (d) in Case 2 (+0.05).

    A flip of a sign search is drawn as a vertical jump at the sample that records it (:func:`with_jumps`), not a
    ramp over the sampling interval; a continuously adapting omega_i stays linear between its samples. Each panel's
    legend sits where it covers none of its lines.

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
            at = flips(res[f"omega{i}"])
            for ax, name, sym in ((axes[col * 2], f"omega{i}", rf"$\omega_{i}$"), (axes[col * 2 + 1], f"N{i}",
                                                                                  rf"$N_{i}$")):  # fmt: skip
                ax.plot(*with_jumps(res.t, res[name], at), _STYLES[i - 1], color=f"C{i - 1}", lw=1.6 - 0.25 * (i - 1),
                        label=sym)  # fmt: skip
        end = f" - {res.status.name} at {res.t_end_s:.3g} s" if not res.ok else ""
        axes[col * 2].set_title(rf"({'ac'[col]}) $\omega_i$ [-], {case}{end}", fontsize=8)
        axes[col * 2 + 1].set_title(rf"({'bd'[col]}) $N_i$ [-], {case}{end}", fontsize=8)
    for ax in axes:
        ax.set_xlabel("t [s]" + (" (symmetric log: linear below 0.1 s)" if log_time else ""))
        if log_time:
            ax.set_xscale("symlog", linthresh=0.1)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _legends_off_data(axes)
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
            ax.plot(res.t, y, lw=2.2 if name in (fail, viol) else 0.9, label=SYMBOLS[name], color=f"C{k}")
        ax.axhspan(0, 1, color="#eeeeee", zorder=0)
        ax.set_ylim(-0.5, 1.5)
        msg = res.failure.message if res.failure else "flew the horizon"
        # whole, wrapped to the panel: a title cut at the edge loses the number that matters
        ax.set_title(math_words(textwrap.fill(f"{label}: {res.status.name} - {msg}", 110)), fontsize=7)
        ax.set_ylabel(r"$(x - x_{lo})/(x_{hi} - x_{lo})$")
        ax.legend(fontsize=6, ncol=5, loc="upper left")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig
