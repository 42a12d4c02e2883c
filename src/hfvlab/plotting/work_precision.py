"""The work-precision figure of the integrators (``benchmarks/work_precision.py``): error against wall time."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .layout import label_points
from .style import new_figure

__all__ = ["plot_work_precision"]

_METHODS = {"rk4": ("o", "C0"), "dopri5": ("s", "C1"), "bs3": ("^", "C2")}


def _setting(row: Mapping[str, Any]) -> str:
    """The step or tolerance of a row's ``setting`` (``"dt 0.001"`` -> ``"0.001"``)."""
    parts = str(row["setting"]).split()
    return parts[1] if len(parts) > 1 else parts[0]


def plot_work_precision(flight: Sequence[Mapping[str, Any]], failures: Sequence[Mapping[str, Any]],
                        controller: str = "pca-repro-v1") -> Any:  # fmt: skip
    """(a) The largest relative error of the ten Table I indices against the wall time of a 400 s flight, per
    integrator and setting (each point labelled by its step or tolerance, no label over another or over a point);
    (b) the largest error of the failure times of the failing runs against their total wall time.

    Parameters
    ----------
    flight : sequence of mapping
        Rows with ``method``, ``setting``, ``wall_s``, ``max_index_error`` (SciPy's methods start with ``scipy``).
    failures : sequence of mapping
        Rows with ``case``, ``method``, ``setting``, ``wall_s``, ``error_s``.
    controller : str
        The controller flown (named in the title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = new_figure(1, 2, width=12.0, height=4.8)
    a, b = axes[0]
    labelled: list[tuple[tuple[float, float], str, str]] = []
    for m, (mk, c) in _METHODS.items():
        rows = [r for r in flight if r["method"] == m]
        if rows:
            pts = [(float(r["wall_s"]), max(float(r["max_index_error"]), 1e-9)) for r in rows]
            a.loglog(*zip(*pts, strict=True), f"{mk}-", color=c, label=m)
            labelled += [(p, _setting(r), c) for p, r in zip(pts, rows, strict=True)]
    for k, r in enumerate(x for x in flight if str(x["method"]).startswith("scipy")):
        a.loglog(float(r["wall_s"]), max(float(r["max_index_error"]), 1e-9), "D", color=f"C{3 + k}",
                 label=f"{r['method']} ({r['setting']})")  # fmt: skip
    a.axhline(1e-3, color="0.5", lw=0.8, ls="--", gid="level", label="0.1 %")
    a.set_xlabel("wall time of the 400 s flight [s]")
    a.set_ylabel("largest relative error of the 10 Table I indices [-]")
    a.set_title(f"(a) three flights of {controller}, against RK4 with dt = 1e-4 s", loc="left", fontsize=9)
    a.grid(True, which="both", alpha=0.3)
    cases = sorted({r["case"] for r in failures})
    for m, (mk, c) in _METHODS.items():
        per: dict[str, list[Mapping[str, Any]]] = {}
        for r in failures:
            if r["method"] == m:
                per.setdefault(str(r["setting"]), []).append(r)
        if per:
            xs = [sum(float(r["wall_s"]) for r in rs) for rs in per.values()]
            ys = [min(max(max(float(r["error_s"]) for r in rs), 1e-7), 1.0) for rs in per.values()]
            b.loglog(xs, ys, f"{mk}-", color=c, label=m)
    b.axhline(1e-4, color="0.5", lw=0.8, ls="--", gid="level", label="1e-4 s")
    b.set_xlabel(f"wall time of the {len(cases)} failing runs [s]")
    b.set_ylabel("largest failure-time error [s] (1 s: wrong status)")
    b.set_title(f"(b) failure times of {len(cases)} runs, against RK4 with dt = 1e-5 s", loc="left", fontsize=9)
    b.grid(True, which="both", alpha=0.3)
    for ax in (a, b):
        ax.margins(0.1)  # room for the labels inside the panel
    legends = [ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=4, frameon=False)
               for ax in (a, b)]  # fmt: skip
    fig.tight_layout()
    if labelled:
        label_points(a, [x[0] for x in labelled], [x[1] for x in labelled], colors=[x[2] for x in labelled],
                     avoid=legends)  # fmt: skip
    return fig
