"""Where things go in a panel: a time axis whose first seconds are stretched, insets placed off the data.

- :func:`stretch_start`: the first seconds of a long flight over a share of the width of their own (linear there
  and linear after), so that a failure or a flip in the first second is drawn as a curve rather than a spike at
  t = 0;
- :func:`place_inset`: an inset in the first of a few candidate places its footprint (with its tick labels and
  title) leaves the panel's data traces uncovered, making room by widening the panel's y range if none does;
- :func:`place_legend`: a panel's legend in the first place (from the top down) its box leaves the data traces and
  the insets uncovered, making room the same way if none does;
- :func:`data_segments`: the drawn traces of a panel as segments in axes coordinates (what an inset or a legend must
  not cover);
- :func:`label_points`: a label beside each of a panel's points, each where it meets no other label and no marker.

Lines that are not data (a box, an actuator's limits, a zero line) carry one of the ``gid`` of :data:`NOT_DATA`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from matplotlib.ticker import FixedLocator, MaxNLocator, NullLocator

__all__ = ["NOT_DATA", "stretch_start", "stretch_used", "data_segments", "place_inset", "place_legend", "label_points"]

NOT_DATA = ("box", "actuator limits", "zero", "level")
"""``gid`` of the lines that mark a level rather than draw a signal (an inset or a legend may lie over them)."""

STRETCH_SHARE = 0.12
"""Share of the panel width given to the stretched first seconds."""

_STRETCH_BAND = "#efefef"


def _forward(t: Any, t1: float, k: float) -> Any:
    t = np.asarray(t, dtype=float)
    return np.where(t <= t1, t * k, t1 * k + (t - t1))


def _inverse(s: Any, t1: float, k: float) -> Any:
    s = np.asarray(s, dtype=float)
    return np.where(s <= t1 * k, s / k, s - t1 * k + t1)


def stretch_used(t_end: float, stretch_s: float | None) -> bool:
    """Whether :func:`stretch_start` applies: a flight longer than ten times the stretched seconds."""
    return bool(stretch_s) and t_end > 10 * float(stretch_s or 0.0)


def stretch_start(axes: Sequence[Any], t_end: float, stretch_s: float, share: float = STRETCH_SHARE) -> None:
    """Give the first ``stretch_s`` seconds ``share`` of the width of each of ``axes`` (time on x, 0 ... ``t_end``).

    The axis stays linear on each side of ``stretch_s``: the first seconds are magnified by a constant factor,
    the rest of the flight keeps its proportions. The stretched seconds are shaded; ticks are set on both sides.
    The scale's functions are module-level partials, so the figure still pickles.

    Parameters
    ----------
    axes : sequence of Axes
        Panels with time [s] on x.
    t_end : float
        End of the time axis [s].
    stretch_s : float
        Length of the stretched start [s].
    share : float
        Share of the width it takes.
    """
    t1 = float(stretch_s)
    k = share / (1.0 - share) * (t_end - t1) / t1
    fwd, inv = partial(_forward, t1=t1, k=k), partial(_inverse, t1=t1, k=k)
    width = t1 * k + (t_end - t1)
    lo, hi = float(inv(-0.02 * width)), t_end + 0.02 * width
    early = [float(v) for v in MaxNLocator(nbins=2, steps=[1, 2, 5, 10]).tick_values(0.0, t1) if 0.0 <= v <= t1]
    late = [float(v) for v in MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]).tick_values(t1, t_end)
            if v - t1 >= 0.05 * width and v <= t_end]  # fmt: skip
    for ax in axes:
        ax.set_xscale("function", functions=(fwd, inv))
        ax.set_xlim(lo, hi)
        ax.xaxis.set_major_locator(FixedLocator(early + late))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.axvspan(0.0, t1, color=_STRETCH_BAND, zorder=0, lw=0)


def data_segments(ax: Any) -> np.ndarray:
    """The segments between consecutive points of ``ax``'s data traces, in axes coordinates: rows (x0, x1, y0, y1).

    A trace is a line drawn in data coordinates whose ``gid`` is not one of :data:`NOT_DATA`; a lone marker
    counts as a segment of length zero. Segments with a non-finite end are left out.
    """
    to_axes = ax.transData + ax.transAxes.inverted()
    parts = []
    for ln in ax.get_lines():
        if ln.get_gid() in NOT_DATA or ln.get_transform() is not ax.transData or not ln.get_visible():
            continue
        xy = np.column_stack([np.asarray(ln.get_xdata(), dtype=float), np.asarray(ln.get_ydata(), dtype=float)])
        if not len(xy):
            continue
        p = to_axes.transform(xy)
        a, b = (p, p) if len(p) == 1 else (p[:-1], p[1:])
        ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
        a, b = a[ok], b[ok]
        parts.append(np.column_stack([np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0]),
                                      np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])]))  # fmt: skip
    return np.concatenate(parts) if parts else np.zeros((0, 4))


def _hits(seg: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Which segments' bounding boxes meet ``box`` = (x0, y0, x1, y1) (in view: clipped to the panel)."""
    x0, y0, x1, y1 = box
    return (seg[:, 1] >= x0) & (seg[:, 0] <= x1) & (seg[:, 3] >= max(y0, 0.0)) & (seg[:, 2] <= min(y1, 1.0)) & (
        seg[:, 3] >= 0.0) & (seg[:, 2] <= 1.0)  # fmt: skip


def _footprint_pads(ax: Any, ins: Any) -> tuple[float, float, float, float]:
    """How far ``ins``'s tick labels and title reach beyond its axes (left, bottom, right, top), in ``ax``'s axes
    coordinates."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    inner = ins.get_window_extent(renderer)
    outer = ins.get_tightbbox(renderer)
    panel = ax.get_window_extent(renderer)
    w, h = panel.width, panel.height
    return ((inner.x0 - outer.x0) / w, (inner.y0 - outer.y0) / h, (outer.x1 - inner.x1) / w,
            (outer.y1 - inner.y1) / h)  # fmt: skip


def place_inset(ax: Any, draw: Callable[[Any], None], prefer: tuple[float, float, float, float],
                margin: float = 0.02, max_widen: float = 3.0) -> Any:  # fmt: skip
    """An inset of ``ax`` at ``prefer`` (x0, y0, width, height in axes coordinates) or where it covers no data.

    ``draw(inset)`` fills it (its lines, limits, ticks and title: they set its footprint). The candidates are
    ``prefer`` and the other end of the panel (top or bottom), each with its footprint inside the panel; the first
    whose footprint, widened by ``margin``, meets no segment of :func:`data_segments` is taken. If neither is free,
    the panel's y range is widened (by at most ``max_widen`` times) to move the data out from under one of them
    (the preferred one if that takes at most a quarter more range, else the one that takes the least), and the
    inset goes there. The panel's x and y limits are fixed by this call.

    Returns
    -------
    Axes
        The inset.
    """
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    x0, y0, w, h = prefer
    probe = ax.inset_axes(prefer)
    draw(probe)
    pl, pb, pr, pt = _footprint_pads(ax, probe)
    probe.remove()
    seg = data_segments(ax)

    def footprint(y: float) -> tuple[float, float, float, float]:
        return (x0 - pl - margin, y - pb - margin, x0 + w + pr + margin, y + h + pt + margin)

    low, high = pb + margin, 1.0 - h - pt - margin  # the footprint inside the panel, clear of its tick labels
    on_top = y0 + h / 2 > 0.5
    candidates = [min(max(y0, low), high), low if on_top else high]
    free = [y for y in candidates if not _hits(seg, footprint(y)).any()]
    if free:
        chosen = free[0]
    else:
        chosen, _ = _make_room(ax, seg, [(y, footprint(y), y + h / 2 > 0.5) for y in candidates], max_widen)
    ins = ax.inset_axes((x0, chosen, w, h))
    draw(ins)
    return ins


def _make_room(ax: Any, seg: np.ndarray, candidates: list[tuple[Any, tuple[float, float, float, float], bool]],
               max_widen: float, enough: float = 1.25) -> tuple[Any, float]:  # fmt: skip
    """Widen ``ax``'s y range so that the data under one candidate footprint move out of it; returns the candidate's
    key (the first of its tuple: an inset's y0, a legend's corner) and the widening.

    The first candidate that needs at most ``enough`` times the range is taken, else the one that needs the least;
    if none can within ``max_widen``, the first candidate and no widening.
    """
    lo, hi = ax.get_ylim()
    scale = ax.yaxis.get_transform()  # widen in the scale's coordinates (a log axis by decades)
    a, b = (float(v) for v in scale.transform(np.array([lo, hi])))

    def at(v: float) -> float:
        return float(scale.inverted().transform(np.array([v]))[0])

    options = []
    for key, (fx0, fy0, fx1, fy1), on_top in candidates:
        near = seg[(seg[:, 1] >= fx0) & (seg[:, 0] <= fx1) & (seg[:, 3] >= 0.0) & (seg[:, 2] <= 1.0)]
        if not len(near):  # free already
            options.append((key, 1.0, (lo, hi)))
            continue
        if on_top:  # raise the top until the data lie below the footprint
            grow = float(np.clip(near[:, 3].max(), 0.0, 1.0)) / max(fy0, 1e-3)
            new = (lo, at(a + (b - a) * grow))
        else:  # lower the bottom until they lie above it
            grow = (1.0 - float(np.clip(near[:, 2].min(), 0.0, 1.0))) / max(1.0 - fy1, 1e-3)
            new = (at(b - (b - a) * grow), hi)
        if grow <= max_widen:
            options.append((key, grow, new))
    if not options:
        return candidates[0][0], 1.0
    key, grow, new = next((o for o in options if o[1] <= enough), min(options, key=lambda o: o[1]))
    ax.set_ylim(*new)
    return key, grow


def _obstacles(ax: Any) -> np.ndarray:
    """What a legend of ``ax`` must not cover, as rows (x0, x1, y0, y1) in axes coordinates: the segments of
    :func:`data_segments` and the footprints of ``ax``'s insets (their axes, tick labels and titles)."""
    seg = data_segments(ax)
    renderer = ax.figure.canvas.get_renderer()
    boxes = []
    for ins in ax.child_axes:
        b = ins.get_tightbbox(renderer).transformed(ax.transAxes.inverted())
        boxes.append((b.x0, b.x1, b.y0, b.y1))
    return np.concatenate([seg, np.asarray(boxes, dtype=float).reshape(-1, 4)])


def place_legend(ax: Any, handles: Sequence[Any] | None = None, labels: Sequence[str] | None = None,
                 pad_pt: float = 4.0, step: float = 0.02, max_widen: float = 3.0, **kw: Any) -> Any:  # fmt: skip
    """A legend of ``ax`` where its box covers no data trace (:func:`data_segments`) and no inset.

    The places tried are the panel's right edge, its left edge and its middle, from the top down in steps of ``step``
    (a fraction of the panel's height), the box ``pad_pt`` points inside the panel; the first whose box, widened by
    ``pad_pt``, meets no segment and no inset's footprint is taken. If none is free, the panel's y range is widened
    (by at most ``max_widen`` times, in the axis' scale: a log axis by decades) to move the data out from under the
    upper or the lower right corner (the upper one if that takes at most a quarter more range, else the one that
    takes the least), and the legend goes there. Lines whose ``gid`` is in :data:`NOT_DATA` may be covered.

    Call it once the figure's layout is final (the box's size in the panel's coordinates is measured), after any
    inset; the panel's x and y limits are fixed by this call.

    Parameters
    ----------
    ax : Axes
        The panel.
    handles, labels : sequences, optional
        The entries (default: ``ax``'s labelled artists).
    pad_pt : float
        Distance [pt] from the panel's edges and around the box that must be clear.
    step : float
        Step of the places tried, a fraction of the panel's height.
    max_widen : float
        Most the y range may be widened by.
    **kw
        Passed to :meth:`Axes.legend` (``fontsize``, ``ncol``, ...).

    Returns
    -------
    Legend
    """
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    elif labels is None:
        labels = [h.get_label() for h in handles]
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    kw = {"loc": "lower left", "borderaxespad": 0.0, **kw}
    leg = ax.legend(handles, labels, bbox_to_anchor=(0.0, 0.0), **kw)
    box = leg.get_window_extent(renderer)
    panel = ax.get_window_extent(renderer)
    w, h = box.width / panel.width, box.height / panel.height
    px, py = pad_pt * fig.dpi / 72.0 / panel.width, pad_pt * fig.dpi / 72.0 / panel.height
    seg = _obstacles(ax)

    def footprint(x: float, y: float) -> tuple[float, float, float, float]:
        return (x - px, y - py, x + w + px, y + h + py)

    right, left, middle = 1.0 - px - w, px, 0.5 * (1.0 - w)
    top, bottom = 1.0 - py - h, py
    ys = np.linspace(top, bottom, max(2, int(np.ceil((top - bottom) / step)) + 1)) if top > bottom else [top]
    chosen = next(((x, float(y)) for y in ys for x in (right, left, middle) if not _hits(seg, footprint(x, y)).any()),
                  None)  # fmt: skip
    if chosen is None:
        corners = [(x, y) for y in (top, bottom) for x in (right, left)]
        chosen, _ = _make_room(ax, seg, [(c, footprint(*c), c[1] == top) for c in corners], max_widen)
    leg.set_bbox_to_anchor((chosen[0], chosen[1]), transform=ax.transAxes)
    return leg


_OFFSETS = ((4, 3), (4, -10), (-4, 3), (-4, -10), (7, -3.5), (-7, -3.5), (0, 7), (0, -14), (12, 8), (-12, 8),
            (12, -15), (-12, -15))  # fmt: skip
"""Where a label may go beside its point: offsets [pt], nearest first (right, below right, left, ...)."""


def label_points(ax: Any, points: Sequence[tuple[float, float]], labels: Sequence[str], fontsize: float = 7,
                 colors: Sequence[str] | str = "0.25", avoid: Sequence[Any] = ()) -> list[Any]:  # fmt: skip
    """Write ``labels[i]`` beside ``points[i]`` (data coordinates) of ``ax``, each at the nearest of a few offsets
    where its box meets no label written before, no marker or point of ``ax``'s lines and none of the ``avoid``
    artists (a legend, say), inside the panel; where none is free, at the first offset. ``colors``: one colour for
    all labels or one per label (its point's, say).

    Call it once the figure's layout and the panel's limits are final (the limits are fixed by this call).

    Returns
    -------
    list of Annotation
    """
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    taken = [a.get_window_extent(renderer) for a in avoid]
    marks = []
    for ln in ax.get_lines():
        if ln.get_transform() is not ax.transData or ln.get_gid() in NOT_DATA:
            continue
        xy = np.column_stack([np.asarray(ln.get_xdata(), dtype=float), np.asarray(ln.get_ydata(), dtype=float)])
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        r = 0.5 * ln.get_markersize() * fig.dpi / 72.0 if ln.get_marker() not in (None, "", "None", " ") else 1.0
        for x, y in ax.transData.transform(xy) if len(xy) else []:
            marks.append((x - r, y - r, x + r, y + r))
    out = []
    each = [colors] * len(labels) if isinstance(colors, str) else list(colors)
    for (x, y), text, color in zip(points, labels, each, strict=True):
        placed = None
        for dx, dy in _OFFSETS:
            ann = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize, color=color,
                              ha="left" if dx > 0 else ("right" if dx < 0 else "center"), va="bottom")  # fmt: skip
            box = ann.get_window_extent(renderer).padded(1.0)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            clear = not any(box.overlaps(b) for b in taken) and not any(
                box.x0 < m[2] and m[0] < box.x1 and box.y0 < m[3] and m[1] < box.y1 for m in marks)  # fmt: skip
            if inside and clear:
                placed = ann
                break
            ann.remove()
        if placed is None:
            dx, dy = _OFFSETS[0]
            placed = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", fontsize=fontsize,
                                 color=color, ha="left", va="bottom")  # fmt: skip
        taken.append(placed.get_window_extent(renderer))
        out.append(placed)
    return out
