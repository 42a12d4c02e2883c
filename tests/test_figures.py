"""The figures show what their captions claim: panels lettered, boxes and limits drawn where the scenario puts
them, the error panels scaled to the runs that flew, early-ended and box-leaving runs marked, zeros said; and they
can be read: symbols in mathtext and one sans-serif face, no run hidden under another, no legend entry in the style
of another, no inset over a trace, the first seconds of a long flight wide enough to see a failure, flips drawn as
jumps, no label over another."""

from __future__ import annotations

import json
import math
import pickle
import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from matplotlib.text import Text

from hfvlab.plotting.campaigns import plot_index_distributions
from hfvlab.plotting.figures import (
    flips,
    plot_adaptive,
    plot_failures,
    plot_indices,
    plot_inputs,
    plot_nussbaum_cases,
    plot_states,
    plot_tracking,
    plot_tracking_log,
)
from hfvlab.plotting.layout import data_segments, place_inset, place_legend
from hfvlab.plotting.style import DEG, close, new_figure, save
from hfvlab.plotting.work_precision import plot_work_precision
from hfvlab.reproduction.directions import plot_pareto, plot_windows
from hfvlab.sim.simulate import simulate

PI = f"{Path(__file__).parent.parent / 'examples' / 'pi_baseline.py'}:PIBaseline"


@pytest.fixture(scope="module")
def runs():
    return {
        "pca-search": simulate("paper-repro-v1", "pca-search", horizon=30.0),  # flies
        "pca": simulate("paper-v1", "pca", horizon=30.0),  # as printed: leaves the Q box at 0.18 s and stops
        "ccb-repro": simulate("paper-repro-v1", "ccb-repro", horizon=30.0),  # leaves a box at 4.7 s, flies on
        "cub-repro": simulate("paper-repro-v1", "cub-repro", horizon=30.0),  # wrong signs: diverges at 1.0 s
    }


def _main_axes(fig):
    """The lettered panels, in the order of their letters."""
    return sorted(
        (ax for ax in fig.axes if ax.get_title(loc="left").startswith("(")), key=lambda a: a.get_title(loc="left")
    )


def _hlines(ax, kind=("box", "actuator limits")):
    """y of the horizontal lines of boxes and limits."""
    out = set()
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), dtype=float)
        if ln.get_gid() in kind and y.size == 2 and y[0] == y[1]:
            out.add(round(float(y[0]), 9))
    return out


def _markers(ax, marker):
    return [(float(ln.get_xdata()[0]), ln.get_color() if marker == "x" else ln.get_markeredgecolor())
            for ln in ax.get_lines() if ln.get_marker() == marker]  # fmt: skip


def test_tracking_figure_has_lettered_error_panels_boxes_limits_and_end_markers(runs):
    ok, printed, flew_on = runs["pca-search"], runs["pca"], runs["ccb-repro"]
    assert ok.ok and not printed.ok and printed.t_end_s < 1.0
    assert not flew_on.ok and flew_on.t_end_s == pytest.approx(30.0) and 4.0 < flew_on.first_violation.time_s < 6.0
    fig = plot_tracking(runs)
    axes = _main_axes(fig)
    assert [ax.get_title(loc="left")[:3] for ax in axes] == ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"]
    c = ok.meta["scenario"]["constraints"]
    assert set(c["V_ft_s"]) <= _hlines(axes[0]) and set(c["h_ft"]) <= _hlines(axes[2])
    assert {0.05, 1.2} <= _hlines(axes[4], ("actuator limits",)) and {-20.0, 20.0} <= _hlines(
        axes[5], ("actuator limits",)
    )
    # the error panels show the largest error of the runs that flew the horizon, at less than twice its size
    for ax, name in ((axes[1], "e_V"), (axes[3], "e_h")):
        peak = max(float(np.nanmax(np.abs(r[name]))) for r in (ok, flew_on))
        lo, hi = ax.get_ylim()
        assert hi >= peak and -lo >= peak and hi < 2 * peak
    # x where the printed run ended, o where ccb-repro first left a box
    xs = sorted(_markers(axes[0], "x"))
    last = printed.t[np.isfinite(printed["V"])][-1]  # its last finite record
    assert len(xs) == 2 and xs[0][0] == pytest.approx(last) and printed.t_end_s - last < 0.01
    assert xs[1][0] == pytest.approx(runs["cub-repro"].t[np.isfinite(runs["cub-repro"]["V"])][-1])
    os_ = _markers(axes[0], "o")
    assert len(os_) == 1 and abs(os_[0][0] - flew_on.first_violation.time_s) <= 2 * float(np.max(np.diff(flew_on.t)))
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("CONSTRAINT_VIOLATED at 0.177 s" in t for t in texts) and "o: left a box, flew on" in texts
    close(fig)


def test_states_figure_draws_the_boxes_and_the_adaptive_signals_of_the_chosen_run(runs):
    fig = plot_states(runs, adaptive="pca-search")
    axes = _main_axes(fig)
    assert len(axes) == 10 and axes[9].get_title(loc="left") == r"(j) $\hat\Upsilon_z$ of pca-search"
    c = runs["pca"].meta["scenario"]["constraints"]
    for ax, key in zip(axes[:3], ("gamma_deg", "alpha_deg", "Q_deg_s"), strict=True):
        assert set(c[key]) <= _hlines(ax)
    assert axes[3].get_ylabel() == r"$\eta_1$ [-]"
    # the first five panels carry a zoom over the first seconds, inside which the run that diverged does not set the scale
    insets = [c for a in axes for c in a.child_axes if c.get_title() == "first 5 s"]
    assert len(insets) == 5
    a = [c for c in insets if c in axes[1].child_axes][0]
    lo, hi = a.get_ylim()
    assert float(np.nanmax(runs["cub-repro"]["alpha"])) * DEG > 10.0  # it diverges inside the zoom ...
    assert hi < 2.5 and lo > 0.5  # ... and does not set its scale: the alpha box is 1 .. 2.2 deg
    omega_legend = [t.get_text() for t in axes[5].get_legend().get_texts()]
    w = runs["pca-search"]["omega1"]
    assert omega_legend[0] == f"$\\omega_1$ ({w[0]:.3g} \u2192 {w[-1]:.3g})"
    # four lines that may coincide stay apart by their styles
    assert len({ln.get_linestyle() for ln in axes[5].get_lines()}) == 4
    close(fig)


def test_a_plugin_run_gets_the_states_without_adaptive_panels_and_no_adaptive_figure():
    res = simulate("paper-nominal-v1", PI, horizon=2.0)
    fig = plot_states({"pi": res})
    assert len(_main_axes(fig)) == 5
    close(fig)
    with pytest.raises(Exception, match="built-in controller family"):
        plot_adaptive(res)


def test_inputs_figure_shows_the_command_before_the_fault(runs):
    res = runs["pca-search"]  # paper-repro-v1: both actuators reversed
    fig = plot_inputs({"pca-search": res})
    axes = _main_axes(fig)
    cmd, app = axes[1].get_lines()[0], axes[1].get_lines()[1]
    assert np.allclose(np.asarray(cmd.get_ydata()), res["de_cmd"] * DEG)
    assert np.allclose(np.asarray(app.get_ydata()), res["de"] * DEG)
    late = res.t > 10.0
    assert np.allclose(res["de"][late], -res["de_cmd"][late], atol=1e-12)  # reversed, not saturated, after 10 s
    close(fig)


def test_indices_figure_says_zero_and_units_where_a_log_axis_cannot_draw(runs):
    ours = {"a": {k: 1.0 for k in ("IAE_V", "ITAE_V", "RMSE_V", "MACA_Phi", "MACA_Phi_rate", "IAE_h", "ITAE_h",
                                   "RMSE_h", "MACA_de_deg", "MACA_de_rate_deg")}}  # fmt: skip
    ours["b"] = {**ours["a"], "MACA_Phi_rate": 0.0, "IAE_V": math.nan}
    fig = plot_indices(ours, ended={"b": "ended at 0.18 s"})
    titles = [ax.get_title() for ax in fig.axes]
    assert r"(a) IAE $\tilde V$ [ft/s$\cdot$s]" in titles and r"(j) MACA $\dot\delta_e$ [deg/s]" in titles
    e = [ax for ax in fig.axes if ax.get_title().startswith("(e)")][0]
    assert "= 0" in [t.get_text() for t in e.texts]
    a = [ax for ax in fig.axes if ax.get_title().startswith("(a)")][0]
    assert "n/a" in [t.get_text() for t in a.texts]
    f = [ax for ax in fig.axes if ax.get_title().startswith("(f)")][0]  # the bars are named under the bottom row
    assert any("b \u2020" == t.get_text() for t in f.get_xticklabels())
    close(fig)


def test_the_figure_saver_writes_what_saving_here_writes(tmp_path):
    """A figure rendered by FigureSaver's processes (pickled there) is the PNG saving it in this process writes, byte
    for byte, and both formats are there once wait() returns."""
    import numpy as np

    from hfvlab.plotting.style import FigureSaver, new_figure, save

    def draw():
        fig, ax = new_figure(2, 1)
        t = np.linspace(0.0, 10.0, 2001)
        ax[0, 0].plot(t, np.sin(t), label="sin")
        ax[1, 0].semilogy(t, 1.0 + t**2)
        ax[0, 0].legend()
        fig.tight_layout()
        return fig

    save(draw(), tmp_path / "here")
    saver = FigureSaver(workers=1)
    saver.submit(draw(), tmp_path / "there")
    saver.wait()
    assert (tmp_path / "there.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    assert (tmp_path / "there.pdf").stat().st_size > 0


# ---- readability: what a reader of each figure can see -------------------------------------------------------------


@pytest.fixture(scope="module")
def long_run():
    """The extension on the paper's case over the whole 400 s (disturbances from 200 s): Fig. 4 f, Fig. 5 b/d/e."""
    return simulate("paper-repro-v1", "pca-search")


_ASCII = re.compile(
    r"~|\^|->|\|\||\b(?:Phi|de|omega\w*|Psi\w*|Upsilon\w*|Ups_\w+|gamma|alpha|eta_?\d|kappa\w*|lambda\w*"
    r"|(?!(?:CONSTRAINT_VIOLATED|NUSSBAUM_OVERFLOW|STEP_SIZE)\b)[A-Za-z]+(?:_\w+)+)\b"
)
"""The ASCII stand-ins for symbols (V~, Phi, de, Psi^_x, omega_i, eta1, kappa_h, l_h s^2, IAE_h, ...) that a figure
must set in mathtext (a run's status, CONSTRAINT_VIOLATED, is a name, not a symbol)."""


def _texts(fig):
    """Every non-empty text the figure draws (titles, labels, ticks, legends, notes, insets)."""
    return [t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def _outside_math(text):
    return re.sub(r"(?<!\\)\$.*?(?<!\\)\$", "", text)


def _windows_rows():
    """Rows of a long-horizon campaign (the columns plot_windows reads): two controllers, two fault patterns, with and
    without the disturbances, one run that did not fly."""
    rows = []
    for k, c in enumerate(("pca-search", "pca-track")):
        for v in ("disturbed", "undisturbed"):
            for j, pat in enumerate(("Phi- de+", "Phi+ de-")):
                t = np.arange(20)
                h = 10.0 ** (2 - k * 2 - 0.1 * t * (v == "undisturbed")) * (1 + 0.2 * j)
                rows.append({"controller": c, "pattern": f"{pat} {v}", "ok": not (k == 0 and j == 1 and v == "disturbed"),
                             "window_rms_h": json.dumps(list(h)), "window_rms_V": json.dumps(list(1e-2 * h))})  # fmt: skip
    return pd.DataFrame(rows)


def _pareto_points():
    """Points of an altitude-gain sweep (the columns of hfvlab.reproduction.directions.pareto_points): one preset that flies every
    run at each scale, one that fails some."""
    rows = []
    for base, iae, margin, full in (("pca-search", 2e4, 0.005, True), ("pca-repro", 2e3, 0.025, False)):
        for i, s in enumerate((0.5, 1.0, 2.0)):
            rows.append({"controller": f"{base} altitude x{s:g}", "base": base, "scale": s, "runs": 40,
                         "flown": 40 if full or s == 0.5 else 18, "margin": margin + 0.002 * i if full else 0.0,
                         "flown_margin": margin + 0.002 * i, "IAE_h": iae / (1 + i), "tail_rms_h": iae / 2e3 / (1 + i),
                         "climb_flown": 4})  # fmt: skip
    return pd.DataFrame(rows).set_index("controller")


def _directions_figures():
    return {"directions_windows": plot_windows(_windows_rows(), ["pca-search", "pca-track"]),
            "directions_pareto": plot_pareto(_pareto_points(), {"pca-search": "pca-search altitude x1",
                                                                "pca-repro": None}, 18.19)}  # fmt: skip


def _figures(runs, long_run):
    case = runs["pca-search"]
    return {
        **_directions_figures(),
        "tracking": plot_tracking(runs),
        "states": plot_states(runs, adaptive="pca-search"),
        "adaptive": plot_adaptive(case),
        "inputs": plot_inputs(runs),
        "tracking_log": plot_tracking_log({"pca-search": long_run, "pca-repro": long_run}, {"h": 0.1, "V": 0.006}),
        "nussbaum": plot_nussbaum_cases(case, case, title="Fig. 7", log_time=True),
        "failures": plot_failures({"pca": runs["pca"], "cub-repro": runs["cub-repro"]}),
        "indices": plot_indices({"pca-search": dict(case.metrics), "pca": dict(runs["pca"].metrics)},
                                {"PCA": dict(case.metrics)}, ended={"pca": "ended at 0.18 s"}),
    }  # fmt: skip


def test_every_symbol_of_every_figure_is_set_in_mathtext(runs, long_run):
    figs = _figures(runs, long_run)
    for name, fig in figs.items():
        fig.canvas.draw()  # mathtext that does not parse raises here
        left = [(t, _ASCII.findall(_outside_math(t))) for t in _texts(fig)]
        assert not [x for x in left if x[1]], f"{name}: ASCII symbols in {[x for x in left if x[1]]}"
    tracking = _main_axes(figs["tracking"])
    assert tracking[4].get_ylabel() == r"$\Phi$ [-]" and tracking[5].get_ylabel() == r"$\delta_e$ [deg]"
    assert r"$\tilde V$" in tracking[1].get_title(loc="left") and r"$\tilde h$" in tracking[3].get_title(loc="left")
    states = _main_axes(figs["states"])
    assert r"$\hat\Psi_x$" in states[7].get_title(loc="left") and r"$\omega_i$" in states[5].get_title(loc="left")
    assert any(r"$\omega_1$" in t for t in _texts(figs["failures"])) or runs["pca"].failure.channel != "omega1"
    for fig in figs.values():
        close(fig)


def test_figures_keep_one_sans_serif_face_whatever_the_matplotlibrc(runs, tmp_path):
    """A serif default (a user's matplotlibrc) does not reach the figures: every font written is DejaVu Sans, the
    symbols (mathtext) and the symmetric-log ticks of Fig. 7 included."""
    case = runs["pca-search"]
    with plt.rc_context({"font.family": "serif", "mathtext.fontset": "cm"}):
        fig = plot_nussbaum_cases(case, case, title="Fig. 7", log_time=True)
        (pdf,) = save(fig, tmp_path / "fig7", ("pdf",))
        close(fig)
    fonts = set(re.findall(rb"/BaseFont /(?:[A-Z]{6}\+)?([\w-]+)", pdf.read_bytes()))
    assert fonts and all(f.startswith(b"DejaVuSans") for f in fonts), fonts


def _legend_styles(leg):
    """(label, how its handle is drawn) of every entry of legend ``leg``."""
    out = []
    for h, t in zip(leg.legend_handles, leg.get_texts(), strict=True):
        if hasattr(h, "get_marker"):
            how = (to_rgba(h.get_color(), h.get_alpha()), h._unscaled_dash_pattern, round(h.get_linewidth(), 3),
                   h.get_marker(), to_rgba(h.get_markerfacecolor()), to_rgba(h.get_markeredgecolor()))  # fmt: skip
        else:
            how = (to_rgba(h.get_facecolor()), to_rgba(h.get_edgecolor()), h.get_hatch(), h.get_linestyle())
        out.append((t.get_text(), how))
    return out


def test_no_two_entries_of_a_legend_share_a_style(runs, long_run):
    """Each entry of a legend is drawn as no other one of it: a box and an actuator's limits in particular."""
    figs = _figures(runs, long_run)
    for name, fig in figs.items():
        for leg in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
            by_style: dict = {}
            for label, how in _legend_styles(leg):
                by_style.setdefault(how, set()).add(label)
            assert all(len(v) == 1 for v in by_style.values()), (
                f"{name}: {[v for v in by_style.values() if len(v) > 1]}"
            )
    labels = dict(_legend_styles(figs["tracking"].legends[0]))
    assert labels["box"] != labels["actuator limits"]
    for fig in figs.values():
        close(fig)


def _pixels_of(fig, ax, rgb, tol=40):
    """Pixels of ``ax`` (its insets left out) within ``tol`` of colour ``rgb``."""
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].astype(int)
    height = img.shape[0]
    mask = np.zeros(img.shape[:2], dtype=bool)
    b = ax.get_window_extent()
    mask[int(height - b.y1) : int(height - b.y0), int(b.x0) : int(b.x1)] = True
    for ins in ax.child_axes:
        c = ins.get_tightbbox()
        mask[max(0, int(height - c.y1)) : int(height - c.y0), max(0, int(c.x0)) : int(c.x1)] = False
    near = np.abs(img - np.array(rgb)).sum(axis=2) < tol
    return int((near & mask).sum())


def test_a_run_drawn_over_one_it_coincides_with_leaves_it_visible(runs):
    """The worst case of Fig. 4 a/c/e and Fig. 5 a: the same flight under two labels. The first run drawn keeps at
    least 15 % of the pixels it has alone in every panel (the reference, drawn over both, takes its share)."""
    res = runs["pca-search"]
    blue = tuple(int(255 * v) for v in to_rgba("#1f77b4")[:3])  # pca-repro's colour
    for plot, panels in ((plot_tracking, (0, 2, 4)), (plot_states, (0,))):
        alone = plot({"pca-repro": res})
        both = plot({"pca-repro": res, "pca-search": res})
        for k in panels:
            n_alone = _pixels_of(alone, _main_axes(alone)[k], blue)
            n_both = _pixels_of(both, _main_axes(both)[k], blue)
            assert n_alone > 200 and n_both >= 0.15 * n_alone, (plot.__name__, k, n_alone, n_both)
        close(alone)
        close(both)


def _inset_overlaps(fig, after_s=None):
    """(panel title, inset title, segments of the panel's traces under the inset's footprint: its axes, tick labels
    and title), for every inset of the figure; only the traces from ``after_s`` on if given."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    out = []
    for ax in fig.axes:
        for ins in ax.child_axes:
            seg = data_segments(ax)
            if after_s is not None:
                t0 = (ax.transData + ax.transAxes.inverted()).transform([(after_s, 0.0)])[0, 0]
                seg = seg[seg[:, 0] >= t0]
            fp = ins.get_tightbbox(renderer).transformed(ax.transAxes.inverted())
            hit = (seg[:, 1] >= fp.x0) & (seg[:, 0] <= fp.x1) & (seg[:, 3] >= fp.y0) & (seg[:, 2] <= fp.y1) & (
                seg[:, 3] >= 0) & (seg[:, 2] <= 1)  # fmt: skip
            out.append((ax.get_title(loc="left"), ins.get_title(), int(hit.sum())))
    return out


def test_no_inset_covers_a_trace(runs, long_run):
    """Fig. 4 (f), Fig. 5 (b), (d), (e) of the 400 s extension, where the insets sat on the traces after 200 s: no
    inset's footprint (its axes, tick labels and title) lies over a trace of its panel, after 200 s or at all; the
    same for the 30 s runs of four configurations, one of them diverging."""
    for fig in (plot_tracking({"pca-search": long_run}), plot_states({"pca-search": long_run}),
                plot_inputs({"pca-search": long_run})):  # fmt: skip
        over = _inset_overlaps(fig, after_s=200.0)
        assert len(over) >= 4 and not [o for o in over if o[2]], over
        assert not [o for o in _inset_overlaps(fig) if o[2]]
        close(fig)
    for fig in (plot_tracking(runs), plot_states(runs, adaptive="pca-search"), plot_inputs(runs)):
        over = _inset_overlaps(fig)
        assert len(over) >= 4 and not [o for o in over if o[2]], over
        close(fig)


def test_an_inset_moves_off_the_data_or_makes_room():
    fig, ax = new_figure(1, 1)
    a = ax[0, 0]
    t = np.linspace(0.0, 10.0, 500)
    a.plot(t, np.full_like(t, 0.8))  # the upper half is taken: the inset goes below
    a.set_ylim(0.0, 1.0)

    def draw(ins):
        ins.plot([0, 1], [0, 1])
        ins.set_title("zoom", fontsize=6)

    ins = place_inset(a, draw, (0.55, 0.55, 0.4, 0.35))
    assert ins.get_position().y1 < a.get_position().y0 + 0.5 * a.get_position().height
    a.plot(t, np.full_like(t, 0.2))  # both halves taken: the y range widens and the inset takes the freed part
    ins2 = place_inset(a, draw, (0.55, 0.55, 0.4, 0.35))
    lo, hi = a.get_ylim()
    assert hi - lo > 1.0
    fig.canvas.draw()
    fp = ins2.get_tightbbox().transformed(a.transAxes.inverted())
    seg = data_segments(a)
    assert not ((seg[:, 3] >= fp.y0) & (seg[:, 2] <= fp.y1) & (seg[:, 1] >= fp.x0)).any()
    close(fig)


def _legend_overlaps(ax):
    """(inside the panel, segments of the panel's traces under its legend's box, insets under it) of ``ax``."""
    ax.figure.canvas.draw()
    renderer = ax.figure.canvas.get_renderer()
    box = ax.get_legend().get_window_extent(renderer).transformed(ax.transAxes.inverted())
    inside = box.x0 >= 0 and box.y0 >= 0 and box.x1 <= 1 and box.y1 <= 1
    seg = data_segments(ax)
    hit = (seg[:, 1] >= box.x0) & (seg[:, 0] <= box.x1) & (seg[:, 3] >= box.y0) & (seg[:, 2] <= box.y1) & (
        seg[:, 3] >= 0) & (seg[:, 2] <= 1)  # fmt: skip
    insets = [i for i in ax.child_axes if i.get_tightbbox(renderer).transformed(ax.transAxes.inverted()).overlaps(box)]
    return inside, int(hit.sum()), len(insets)


def test_no_legend_in_a_panel_covers_a_trace(runs, long_run):
    """Fig. 5 of the 400 s extension (in (g) the legend lay over N_1's line at -0.2), its adaptive figure, Fig. 7,
    Fig. 4 on a log scale and the direction campaigns' figures: every legend inside a panel lies inside it, over no
    trace and no inset."""
    figs = {"fig5_extension": plot_states({"pca-search": long_run}, adaptive="pca-search"),
            "fig5_short": plot_states(runs, adaptive="pca-search"), "adaptive": plot_adaptive(long_run),
            "fig7": plot_nussbaum_cases(long_run, long_run, log_time=True),
            "fig7_printed": plot_nussbaum_cases(runs["pca"], runs["pca"], title="Fig. 7"),
            "tracking_log": plot_tracking_log({"pca-search": long_run, "cub-repro": runs["cub-repro"]},
                                              {"h": 0.1049, "V": 0.0059}),
            **_directions_figures()}  # fmt: skip
    for name, fig in figs.items():
        panels = [ax for ax in fig.axes if ax.get_legend()]
        assert panels, name
        for ax in panels:
            inside, traces, insets = _legend_overlaps(ax)
            assert inside and not traces and not insets, (name, ax.get_title(loc="left"), inside, traces, insets)
    g = _main_axes(figs["fig5_extension"])[6]
    assert g.get_title(loc="left").startswith("(g) $N_i$")
    n1 = np.asarray(g.get_lines()[0].get_ydata(), dtype=float)
    assert np.mean(np.isclose(n1, -0.2, atol=0.01)) > 0.9  # N_1 sits at -0.2 after its flip ...
    box = g.get_legend().get_window_extent().transformed(g.transData.inverted())
    assert not box.y0 <= -0.2 <= box.y1  # ... and the legend is off it
    for fig in figs.values():
        close(fig)


def test_fig4_log_quotes_each_panels_own_level(long_run):
    """Fig. 4 on a log scale: each panel names its own level, h~'s in ft in (a) and V~'s in ft/s in (b), in a legend of
    its own, drawn as the level is; the legend under the panels names the runs only."""
    fig = plot_tracking_log({"pca-search": long_run, "pca-repro": long_run}, {"h": 0.1049, "V": 0.0059})
    a, b = _main_axes(fig)
    for ax, level, unit, sym, other in ((a, 0.1049, "ft", r"$\tilde h$", "0.0059"),
                                        (b, 0.0059, "ft/s", r"$\tilde V$", "0.1049")):  # fmt: skip
        leg = ax.get_legend()
        (text,) = [t.get_text() for t in leg.get_texts()]
        assert text.endswith(f"{level:g} {unit}") and sym in text and other not in text, text
        (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == "level"]
        assert np.allclose(np.asarray(line.get_ydata(), dtype=float), level)
        (handle,) = leg.legend_handles
        assert handle.get_linestyle() == line.get_linestyle() == ":" and handle.get_color() == line.get_color()
    below = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(below) == 2 and all(t.startswith("pca-") for t in below), below
    close(fig)


def test_a_legend_makes_room_by_decades_on_a_log_axis():
    """Lines every half decade leave no place for a legend: the y range widens (in decades) until one corner is
    free, and the legend lies there over no line."""
    fig, ax = new_figure(1, 1)
    a = ax[0, 0]
    t = np.linspace(0.0, 10.0, 50)
    for k, e in enumerate(np.arange(0.0, 6.01, 0.5)):
        a.semilogy(t, np.full_like(t, 10.0**e), color="C0", label=f"line {k}" if k < 2 else None)
    a.set_ylim(0.5, 2e6)
    fig.tight_layout()
    leg = place_legend(a, fontsize=7)
    lo, hi = a.get_ylim()
    assert lo > 0 and (lo < 0.5 or hi > 2e6) and math.log10(hi / lo) < 3 * math.log10(4e6)
    inside, traces, _ = _legend_overlaps(a)
    assert inside and not traces
    assert [tx.get_text() for tx in leg.get_texts()] == ["line 0", "line 1"]
    close(fig)


def test_the_first_seconds_of_a_long_flight_are_wide_enough_to_see_a_failure(runs):
    """cub-repro diverges at 1.0 s of a 30 s flight: the first 2 s take an eighth of the panel's width, and its end
    is drawn a twentieth of the width from t = 0, not on it; after the stretched 2 s the axis is linear; the figure still pickles (the report renders it elsewhere)."""
    fig = plot_tracking(runs)
    a = _main_axes(fig)[0]
    to_px = a.transData.transform
    width = a.get_window_extent().width
    (x_end,) = [x for x, c in _markers(a, "x") if to_rgba(c) == to_rgba("#2ca02c")]
    assert x_end == pytest.approx(runs["cub-repro"].t[np.isfinite(runs["cub-repro"]["V"])][-1])
    assert (to_px([(2.0, 0.0)])[0, 0] - to_px([(0.0, 0.0)])[0, 0]) > 0.11 * width  # 2 s of 30: 7 % unstretched
    assert (to_px([(x_end, 0.0)])[0, 0] - to_px([(0.0, 0.0)])[0, 0]) > 0.05 * width
    p10, p20, p30 = (to_px([(t, 0.0)])[0, 0] for t in (10.0, 20.0, 30.0))
    assert p20 - p10 == pytest.approx(p30 - p20, rel=1e-9)
    assert "stretched" in a.figure.axes[4].get_xlabel()
    pickle.loads(pickle.dumps(fig))
    close(fig)


def _jumps(line):
    """(t, y before, y after) of each vertical segment of a drawn line."""
    x, y = np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)
    same = np.nonzero(x[1:] == x[:-1])[0]
    return [(x[j], y[j], y[j + 1]) for j in same]


def test_a_flip_of_the_sign_search_is_drawn_as_a_jump_and_an_adapting_omega_as_a_line(runs, long_run):
    """pca-search flips omega_i between two samples: Fig. 7 and Fig. 5 (f), (g) draw each flip of omega_i and N_i as
    a vertical jump at the sample that records it, not a ramp over the sampling interval; the printed pca's
    omega_1, which adapts through zero in a few samples, stays a line through its samples."""
    t = long_run.t
    at = {i: flips(long_run[f"omega{i}"]) for i in range(1, 5)}
    assert sum(a.size for a in at.values()) >= 1  # the extension flips at least one direction
    fig7 = plot_nussbaum_cases(long_run, long_run, log_time=True)
    fig5 = plot_states({"pca-search": long_run}, adaptive="pca-search")
    for omega_ax, n_ax in ((fig7.axes[0], fig7.axes[1]), tuple(_main_axes(fig5)[5:7])):
        for i in range(1, 5):
            for ax, name in ((omega_ax, f"omega{i}"), (n_ax, f"N{i}")):
                y = long_run[name]
                want = [(t[k + 1], y[k], y[k + 1]) for k in at[i]]
                assert _jumps(ax.get_lines()[i - 1]) == want, (name, want)
    close(fig7)
    close(fig5)
    printed = runs["pca"]
    w = printed["omega1"]
    assert (np.sign(w[1:]) != np.sign(w[:-1])).any() and not flips(w).size  # through zero, but not at once
    fig = plot_nussbaum_cases(printed, printed)
    line = fig.axes[0].get_lines()[0]
    assert not _jumps(line) and np.array_equal(np.asarray(line.get_xdata()), printed.t)
    close(fig)


def _bboxes(texts, renderer):
    return [(t.get_text(), t.get_window_extent(renderer)) for t in texts if t.get_visible() and t.get_text().strip()]


def test_fig6_names_each_bar_once_with_one_meaning_per_hatch_and_a_colour_legend(runs):
    ours = {n: dict(runs[n].metrics) for n in runs}
    ended = {n: "ended" for n in runs if not runs[n].ok}
    paper = {"CCB": dict(runs["ccb-repro"].metrics), "PCA": dict(runs["pca-search"].metrics)}
    fig = plot_indices(ours, paper, title="Table I indices", ended=ended)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_title().startswith("(")]
    ticks = [b for ax in panels for b in _bboxes(ax.get_xticklabels(), renderer)]
    titles = [b for ax in panels for b in _bboxes([ax.title], renderer)] + _bboxes([fig._suptitle], renderer)
    # the bars are named under the bottom row only, and no label runs into another or into a title
    assert len(ticks) == 5 * (len(ours) + len(paper))
    for i, (ta, a) in enumerate(ticks):
        assert not [tb for tb, b in ticks[i + 1 :] if a.overlaps(b)], ta
        assert not [tb for tb, b in titles if a.overlaps(b)], ta
    for i, (ta, a) in enumerate(titles):
        assert not [tb for tb, b in titles[i + 1 :] if a.overlaps(b)], ta
    # hatching marks the paper's bars and nothing else; the runs that did not fly are faded
    for ax in panels:
        bars = [p for p in ax.patches if p.get_width() == pytest.approx(0.8)]
        assert len(bars) == len(ours) + len(paper)
        assert [bool(p.get_hatch()) for p in bars] == [False] * len(ours) + [True] * len(paper)
        assert [to_rgba(p.get_facecolor())[3] < 0.5 for p in bars[: len(ours)]] == [n in ended for n in ours]
    # a legend names the bars of each colour
    entries = [(t.get_text(), to_rgba(h.get_facecolor())) for t, h in
               zip(fig.legends[0].get_texts(), fig.legends[0].legend_handles, strict=True)]  # fmt: skip
    for ax in panels[:1]:
        for p, name in zip(ax.patches, [*ours, *(f"{n} (paper)" for n in paper)], strict=False):
            c = to_rgba(p.get_edgecolor())
            assert any(name in text.split(", ") and to_rgba(fc[:3]) == c for text, fc in entries), name
    close(fig)


def test_campaign_index_distributions_say_n_and_units_and_draw_no_box_of_one_run():
    """campaign_indices: a box plot only of enough runs (one run is drawn as its point), each tick saying how many
    runs, each y axis its unit, and no tick label over a title."""
    import pandas as pd

    indices = ("IAE_V", "RMSE_V", "IAE_h", "RMSE_h", "MACA_Phi", "MACA_de_deg")
    rng = np.random.default_rng(0)
    rows = [{"controller": "pca-repro", **{k: float(v) for k, v in zip(indices, rng.uniform(1, 2, 6), strict=True)}}
            for _ in range(12)] + [{"controller": "ccb-repro", **dict.fromkeys(indices, 3.0)}]  # fmt: skip
    fig = plot_index_distributions(pd.DataFrame(rows), ["pca-repro", "ccb-repro", "cub-repro"], indices)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == len(indices)
    for ax in panels:
        assert len(ax.patches) == 1  # one box: pca-repro's twelve runs; ccb-repro's one run is a point
        (single,) = [ln for ln in ax.get_lines() if ln.get_gid() == "runs"]
        assert len(single.get_xdata()) == 1 and single.get_ydata()[0] == 3.0
        assert [t.get_text() for t in ax.get_xticklabels()] == ["pca-repro\n(n = 12)", "ccb-repro\n(n = 1)"]
        assert re.search(r"\[.+\]$", ax.get_ylabel()), ax.get_ylabel()
    assert panels[0].get_ylabel() == r"IAE $\tilde V$ [ft/s$\cdot$s]"
    ticks = [b for ax in panels for b in _bboxes(ax.get_xticklabels(), renderer)]
    titles = [b for ax in panels for b in _bboxes([ax.title, ax.yaxis.label], renderer)]
    assert not [(ta, tb) for ta, a in ticks for tb, b in titles if a.overlaps(b)]
    close(fig)


def test_campaign_index_distributions_turn_long_names_upright_so_no_two_overlap():
    """Five configurations with long names (a held-out set's report) in panels a third of the figure wide: the names
    are turned upright, and no two tick labels of a panel overlap, nor a tick label a title."""
    import pandas as pd

    indices = ("IAE_V", "RMSE_V", "IAE_h", "RMSE_h", "MACA_Phi", "MACA_de_deg")
    names = ["pca-engaged-example", "engaged-k45", "engaged-k30", "pca-track", "pca-guarded"]
    rng = np.random.default_rng(1)
    rows = [{"controller": n, **{k: float(v) for k, v in zip(indices, rng.uniform(1, 2, 6), strict=True)}}
            for n in names for _ in range(6)]  # fmt: skip
    fig = plot_index_distributions(pd.DataFrame(rows), names, indices)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_visible()]
    for ax in panels:
        boxes = _bboxes(ax.get_xticklabels(), renderer)
        assert not [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1 :] if ba.overlaps(bb)]
        assert all(t.get_rotation() == 90 for t in ax.get_xticklabels())
    ticks = [b for ax in panels for b in _bboxes(ax.get_xticklabels(), renderer)]
    titles = [b for ax in panels for b in _bboxes([ax.title, ax.yaxis.label], renderer)]
    assert not [(ta, tb) for ta, a in ticks for tb, b in titles if a.overlaps(b)]
    close(fig)


def test_work_precision_labels_overlap_no_label_marker_or_legend():
    """work_precision.png: the settings of three integrators whose points lie close together, each labelled where
    its label meets no other label, no marker and no legend."""
    wall = {"rk4": (0.15, 0.18, 0.22, 0.45, 0.9), "dopri5": (0.125, 0.127, 0.13, 0.135, 0.155),
            "bs3": (0.092, 0.094, 0.1, 0.125, 0.2)}  # fmt: skip
    err = {"rk4": (6e-2, 1.2e-2, 4.5e-3, 1e-3, 1.6e-4), "dopri5": (7.6e-3, 4.6e-4, 2e-4, 8e-5, 3.4e-5),
           "bs3": (0.4, 3.3e-2, 2.5e-3, 1.7e-4, 8.7e-6)}  # fmt: skip
    settings = {"rk4": ("dt 0.006", "dt 0.005", "dt 0.004", "dt 0.002", "dt 0.001"),
                "dopri5": tuple(f"tol 1e-{k:02d}" for k in range(6, 11)), "bs3": tuple(f"tol 1e-{k:02d}" for k in range(6, 11))}  # fmt: skip
    flight = [{"method": m, "setting": st, "wall_s": w, "max_index_error": e} for m in wall
              for st, w, e in zip(settings[m], wall[m], err[m], strict=True)]  # fmt: skip
    flight.append({"method": "scipy RK45", "setting": "tol 1e-08", "wall_s": 40.0, "max_index_error": 7e-5})
    failures = [{"case": f"c{k}", "method": m, "setting": "s", "wall_s": 0.01, "error_s": 1e-5} for k in range(5)
                for m in wall]  # fmt: skip
    fig = plot_work_precision(flight, failures)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    a = fig.axes[0]
    notes = [t for t in a.texts if t.get_text()]
    assert len(notes) == 15
    boxes = [t.get_window_extent(renderer) for t in notes]
    assert not [(i, j) for i in range(15) for j in range(i + 1, 15) if boxes[i].overlaps(boxes[j])]
    legend = a.get_legend().get_window_extent(renderer)
    assert not [t.get_text() for t, b in zip(notes, boxes, strict=True) if b.overlaps(legend)]
    markers = [a.transData.transform((p["wall_s"], p["max_index_error"])) for p in flight]
    r = 3.0  # [px], about a marker's half width
    for t, b in zip(notes, boxes, strict=True):
        under = [m for m in markers if b.x0 < m[0] + r and m[0] - r < b.x1 and b.y0 < m[1] + r and m[1] - r < b.y1]
        assert not under, t.get_text()
    close(fig)
