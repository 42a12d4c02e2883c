"""The figures show what their captions claim: panels lettered, boxes and limits drawn where the scenario puts
them, the error panels scaled to the runs that flew, early-ended and box-leaving runs marked, zeros said."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hfvlab.plotting.figures import plot_adaptive, plot_indices, plot_inputs, plot_states, plot_tracking
from hfvlab.plotting.style import DEG, close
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


def _hlines(ax):
    """y of the horizontal dotted lines (boxes and limits)."""
    out = set()
    for ln in ax.get_lines():
        y = np.asarray(ln.get_ydata(), dtype=float)
        if ln.get_linestyle() == ":" and y.size == 2 and y[0] == y[1]:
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
    assert {0.05, 1.2} <= _hlines(axes[4]) and {-20.0, 20.0} <= _hlines(axes[5])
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
    assert len(axes) == 10 and axes[9].get_title(loc="left") == "(j) Upsilon^_z of pca-search"
    c = runs["pca"].meta["scenario"]["constraints"]
    for ax, key in zip(axes[:3], ("gamma_deg", "alpha_deg", "Q_deg_s"), strict=True):
        assert set(c[key]) <= _hlines(ax)
    assert axes[3].get_ylabel() == "eta1 [-]"
    # the first five panels carry a zoom over the first seconds, inside which the run that diverged does not set the scale
    insets = [c for a in axes for c in a.child_axes if c.get_title() == "first 5 s"]
    assert len(insets) == 5
    a = [c for c in insets if c in axes[1].child_axes][0]
    lo, hi = a.get_ylim()
    assert float(np.nanmax(runs["cub-repro"]["alpha"])) * DEG > 10.0  # it diverges inside the zoom ...
    assert hi < 2.5 and lo > 0.5  # ... and does not set its scale: the alpha box is 1 .. 2.2 deg
    omega_legend = [t.get_text() for t in axes[5].get_legend().get_texts()]
    w = runs["pca-search"]["omega1"]
    assert omega_legend[0] == f"omega1 ({w[0]:.3g} -> {w[-1]:.3g})"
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
    assert "(a) IAE V~ [ft/s s]" in titles and "(j) MACA de' [deg/s]" in titles
    e = [ax for ax in fig.axes if ax.get_title().startswith("(e)")][0]
    assert "= 0" in [t.get_text() for t in e.texts]
    a = [ax for ax in fig.axes if ax.get_title().startswith("(a)")][0]
    assert "n/a" in [t.get_text() for t in a.texts]
    assert any("b \u2020" == t.get_text() for t in a.get_xticklabels())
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
