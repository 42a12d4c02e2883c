"""The one plotting style of hfvlab: colours per controller, figure sizes, embedding helpers.

Plotting needs matplotlib (a dependency); the non-interactive Agg backend is selected so that
figures render without a display. Functions here never call ``plt.show()``.
"""

from __future__ import annotations

import base64
import io
from functools import partial
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..files import atomic_write  # noqa: E402

__all__ = [
    "COLORS",
    "color",
    "new_figure",
    "save",
    "png_base64",
    "apply_style",
    "DEG",
    "FigureSaver",
    "run_style",
    "BOX_STYLE",
    "LIMIT_STYLE",
    "REFERENCE_STYLE",
]

DEG = 180.0 / 3.141592653589793

COLORS = {
    "pca": "#1f77b4",
    "pca-search": "#ff7f0e",
    "pca-guarded": "#17becf",
    "pca-track": "#e377c2",
    "floor-known": "#8c564b",
    "pca-repro-v1": "#9467bd",
    "ccb": "#d62728",
    "cub": "#2ca02c",
    "reference": "#555555",
    "bound": "#999999",
}
_CYCLE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22"]

_RC: dict[str, Any] = {
    # one sans-serif face for text and symbols alike, whatever a user's matplotlibrc says
    "font.family": "sans-serif",
    "font.sans-serif": ["DejaVu Sans", "Arial", "Helvetica", "Liberation Sans"],
    "mathtext.fontset": "dejavusans",
    "mathtext.default": "it",
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    "axes.spines.top": False,
    "axes.spines.right": False,
}


BOX_STYLE: dict[str, Any] = {"color": "#999999", "ls": ":", "lw": 1.0}
"""A state's box (constraint bounds): grey, dotted."""
LIMIT_STYLE: dict[str, Any] = {"color": "#666666", "ls": "-.", "lw": 0.9}
"""An actuator's limits: darker grey, dash-dot (a box and a limit are told apart in one legend)."""
REFERENCE_STYLE: dict[str, Any] = {"color": "#555555", "ls": "--", "lw": 1.0}
"""A reference signal: dark grey, dashed."""

_RUN_STYLES: tuple[tuple[Any, float], ...] = (
    ("-", 2.4),
    ((0, (5.0, 2.0)), 1.4),
    ((0, (6.0, 1.5, 1.5, 1.5)), 1.3),
    ((0, (1.2, 1.2)), 1.6),
    ((0, (9.0, 3.0)), 1.0),
    ((0, (3.0, 1.0, 1.0, 1.0, 1.0, 1.0)), 1.0),
)


def run_style(k: int) -> dict[str, Any]:
    """Line style and width of the k-th run drawn in a panel (``ls``, ``lw``, for ``Axes.plot``).

    The first run is solid and widest; each later one is narrower and dashed with a pattern of its own, so that a
    run drawn over an earlier one that it coincides with leaves the earlier one visible along its edges and in its
    gaps. No pattern is that of a box, a limit or a reference.

    Parameters
    ----------
    k : int
        Position in the drawing order (from 0).

    Returns
    -------
    dict
        ``{"ls": ..., "lw": ...}``.
    """
    ls, lw = _RUN_STYLES[k % len(_RUN_STYLES)]
    return {"ls": ls, "lw": lw}


def apply_style() -> None:
    """Apply hfvlab's matplotlib settings."""
    plt.rcParams.update(_RC)  # type: ignore[arg-type]


def color(name: str, k: int = 0) -> str:
    """The colour of a controller (by its name's family: pca..., ccb..., cub...), else the k-th of the cycle.

    The extensions ``pca-search``, ``pca-guarded`` and ``pca-track``, the record ``pca-repro-v1`` and the floor
    ``floor-known`` have colours of their own, so that they can be told from the other configurations in one figure.

    Parameters
    ----------
    name : str
        Controller label: its first word if that is a name of its own (``pca-search ...``), else the part
        before ``-``, ``+`` or ``[`` decides.
    k : int
        Position in the drawing order, for other names.

    Returns
    -------
    str
        A hex colour ``"#rrggbb"``.
    """
    own = name.split(" ")[0].split("[")[0].lower()
    if own in COLORS:
        return COLORS[own]
    base = name.split("-")[0].split("+")[0].split("[")[0].lower()
    return COLORS.get(base, _CYCLE[k % len(_CYCLE)])


def new_figure(
    nrows: int = 1, ncols: int = 1, width: float = 7.0, height: float = 2.2, **kw: Any
) -> tuple[Figure, Any]:
    """A figure with a grid of axes, sized ``width`` x ``height`` inches per row.

    Parameters
    ----------
    nrows, ncols : int
        Grid of axes.
    width : float
        Figure width [in].
    height : float
        Height per row [in].
    **kw
        Passed to :func:`matplotlib.pyplot.subplots` (e.g. ``sharex=True``).

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray of Axes, shape (nrows, ncols)
    """
    apply_style()
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height * nrows), squeeze=False, **kw)
    return fig, axes


def save(fig: Figure, path_stem: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.pdf`` (each written whole, then renamed); returns the paths.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path_stem : str or Path
        Path without extension (its folder is created if needed).
    formats : tuple of str
        File extensions to write.

    Returns
    -------
    list of Path
        One path per format.
    """
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    with plt.rc_context(_RC):  # type: ignore[arg-type]  # the fonts are resolved when the figure is drawn
        for ext in formats:
            p = stem.with_suffix(f".{ext}")
            atomic_write(p, partial(fig.savefig, format=ext, bbox_inches="tight"))
            out.append(p)
    return out


def png_base64(fig: Figure) -> str:
    """The figure as a base64 PNG (for self-contained HTML).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.

    Returns
    -------
    str
        ASCII base64 of the PNG bytes.
    """
    buf = io.BytesIO()
    with plt.rc_context(_RC):  # type: ignore[arg-type]
        fig.savefig(buf, format="png", bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def close(fig: Figure) -> None:
    """Release a figure (``plt.close``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    """
    plt.close(fig)


def _save_pickled(data: bytes, path_stem: str, formats: tuple[str, ...]) -> None:
    """Save a pickled figure (a task of :class:`FigureSaver`'s processes)."""
    import pickle

    apply_style()  # savefig's settings are read at save time
    fig = pickle.loads(data)  # noqa: S301 - written by this package's own process a moment ago
    save(fig, path_stem, formats)
    close(fig)


class FigureSaver:
    """Saves figures on ``workers`` processes of their own while the next figures are drawn.

    Rendering a figure (drawing every artist, twice with ``bbox_inches="tight"``, once per format) is most of a
    report's time; the figures are independent, so each is pickled and rendered by a worker process while this
    one builds the next. :meth:`wait` returns once every file is written. A figure that cannot be pickled (a
    custom artist) is saved here instead; a worker's failure is raised by :meth:`wait`.

    Parameters
    ----------
    workers : int
        Processes (the machine's cores: this one only builds figures, which is cheap).
    """

    def __init__(self, workers: int = 2) -> None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(max(1, workers), mp_context=mp.get_context("spawn"))
        self._futures: list[Any] = []

    def submit(self, fig: Figure, path_stem: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> None:
        """Save ``fig`` as ``stem.<format>`` (on a worker) and close it here."""
        import pickle

        Path(path_stem).parent.mkdir(parents=True, exist_ok=True)
        try:
            data = pickle.dumps(fig)
        except (pickle.PicklingError, TypeError, AttributeError):
            save(fig, path_stem, formats)
        else:
            self._futures.append(self._pool.submit(_save_pickled, data, str(path_stem), formats))
        close(fig)

    def wait(self) -> None:
        """Block until every submitted figure is written (re-raising a worker's error), and stop the workers."""
        try:
            for fut in self._futures:
                fut.result()
        finally:
            self._futures.clear()
            self._pool.shutdown(wait=True)
