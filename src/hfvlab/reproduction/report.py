"""Figures, Table I and the report of ``hfvlab reproduce`` (see :mod:`hfvlab.reproduction.reproduce`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import __version__
from ..campaigns.report import summary_tables
from ..document import Document
from ..metrics import METRIC_KEYS
from ..sim.result import SimulationResult
from . import baselines as bl
from .verdicts import (
    NOT_REPRODUCED,
    PAPER_TABLE_I,
    PARTLY,
    REPRODUCED,
    VERDICT_RULES,
    RunSummary,
    Verdict,
    summarize,
    verdict_bounded,
    verdict_constraints,
    verdict_cub_fails,
    verdict_directions,
    verdict_effort,
    verdict_fig7,
    verdict_signs,
    verdict_zero_error,
    write_table1,
)

__all__ = ["write_reproduction"]

DIRECTION_PLANS = ("directions-v1", "omega-grid-v1", "signs-design-directions-v1", "manoeuvres-v1", "mc-directions-v1",
                   "mc-directions-fresh-v3",
                   "long-horizon-v1")  # fmt: skip


def _why(results: dict[str, SimulationResult]) -> dict[str, str]:
    """Measurements behind the deviations that no campaign row explains by itself."""
    from ..feasibility import check_feasibility
    from ..plant import Plant, design_gains, load_parameters, trim
    from ..scenarios.registry import scenario

    deg = 180.0 / math.pi
    printed = results["printed/pca"]
    f0 = check_feasibility(scenario("paper-v1"), grid_dt=1.0)
    f1 = check_feasibility(scenario("paper-repro-v1"), grid_dt=1.0)
    r = trim(load_parameters("flexible"), 7700.0, 88000.0)
    g2 = float(design_gains(r.x, Plant(load_parameters("flexible")).pack())[0][1])
    return {
        "seed": f"with seed 0 a perfect tracker needs alpha = {f0.alpha_trim_start_deg:.3f} deg merely to trim and "
                f"{f0.peak('alpha_deg')[1]:.3f} deg during the climb, above the 2.2 deg bound (`hfvlab feasibility "
                f"paper-v1`); seed 1 is the first feasible draw (peak {f1.peak('alpha_deg')[1]:.3f} deg)",
        "start": f"as printed, Q_c(0) = {printed['Q_c'][0] * deg:.3g} deg/s and alpha_c(0) = "
                 f"{printed['alpha_c'][0] * deg:.3g} deg, outside their boxes: Theorem 1's feasibility condition fails "
                 "at t = 0",
        "kappa_gamma": f"dgamma'/dalpha = g_2 = {g2:.4f} 1/s at the initial trim: kappa_gamma = 2 gives a flight-path loop "
                       f"of {2 * g2:.3f} 1/s, {1.5 / (2 * g2):.0f}x slower than the altitude loop (kappa_h = 1.5 1/s) "
                       "that commands it",
        "nussbaum magnitude": _magnitude_why(),
    }  # fmt: skip


def _magnitude_why() -> str:
    """|N_i(0.2)| against |N_i(0.05)| for the channels of pca-search: why the magnitudes are normalised."""
    from ..control.blocks.nussbaum import proposed
    from ..control.presets import preset

    order = preset("pca-search").nussbaum_order
    ratios = ", ".join(f"{abs(proposed(o, 0.2)) / abs(proposed(o, 0.05)):.2g}" for o in order)
    return (
        f"|N_i(0.2)| / |N_i(0.05)| = {ratios} for V, gamma, alpha, Q: without the normalisation the same gains are a "
        "different controller at every omega(0), and at omega_i(0) = -0.2 the wrong-sign flight-path channel drives "
        "alpha to its bound before its search flips it"
    )


CLAIMS = (
    ("zero", "Zero-error tracking: V~, h~ -> 0 (Theorem 1 (1), Fig. 4)"),
    ("box", "Constraints never violated (Theorem 1 (3), Fig. 5 a-c)"),
    ("bounded", "All closed-loop signals bounded (Theorem 1 (2), Fig. 5 f-j)"),
    ("cub", "CUB fails under the unknown (reversed) directions, PCA does not (Fig. 4 c)"),
    ("effort", "PCA needs less control effort than CCB (Fig. 6, Table I)"),
    ("fig7", "Robust to omega_i(0) = -0.05 and +0.05 (Fig. 7)"),
    ("signs", "Handles every pattern of the four unknown directions (Theorem 1, Remark 3)"),
    (
        "directions",
        "The unknown directions found, not given: one configuration flies every case with no per-case "
        "change (the title claim)",
    ),
)
SHORT = {"zero": "Zero-error tracking", "box": "Constraints never violated", "bounded": "Signals bounded",
         "cub": "CUB fails where PCA flies", "effort": "Less effort than CCB", "fig7": "Fig. 7's omega_i(0) = ±0.05",
         "signs": "Every sign pattern", "directions": "The title claim"}  # fmt: skip
"""A short name of each claim of :data:`CLAIMS` (the verdict table writes the claim once, in full)."""
CONFS = ("as printed", "reproduction", "extension")
RECOMMENDED_CONF = "recommended"
"""The column of the recommended preset (:data:`hfvlab.control.presets.RECOMMENDED`), judged by the same rules on
the same runs (``recommended/...``) when they were flown."""
APPENDIX = "report-appendix"
"""The file stem of the appendix written beside ``report.md``: every campaign and every single run."""


def _conf_head(conf: str) -> str:
    """A verdict column's title: the configuration and the PCA preset it judges."""
    from ..control.presets import RECOMMENDED

    who = {"as printed": "pca", "reproduction": "pca-repro", "extension": "pca-search", RECOMMENDED_CONF: RECOMMENDED}
    return f"{conf} (`{who[conf]}`)"


TITLE = ("Reproduction of Lv, De Schutter, Wang, Shen: fuzzy adaptive zero-error-constrained tracking control for HFVs "
         "with multiple unknown control directions")  # fmt: skip


@dataclass
class ReportContext:
    """What the steps and sections of the report share: the inputs, the campaigns loaded once, and what is built.

    ``figs`` holds every figure drawn, in the order drawn (name -> (None, caption): the PNG is read when the report
    is written); ``paths`` every file
    written (the return value of :func:`write_reproduction`); ``verdicts`` is filled by :func:`_verdicts`.
    """

    out: Path
    specs: list[Any]
    results: dict[str, SimulationResult]
    campaigns: dict[str, Any]
    timings: dict[str, float]
    cached: int
    horizon: float | None
    checks: list[Any] | None
    frames: dict[str, pd.DataFrame]  # plan id -> the rows of its store
    S: dict[str, RunSummary]  # run key -> summary
    main: dict[str, dict[str, SimulationResult]]  # "printed", "repro" -> controller -> result on Section V
    ext: SimulationResult  # the extension pca-search on Section V
    suite: pd.DataFrame | None  # manoeuvres-v1 and baselines-v1 together, when baselines-v1 was flown
    ctrls: list[str]  # the controllers of the direction campaigns
    cases: list[Any]  # their cases (directions_report.CaseRow)
    robustness: pd.DataFrame | None = None  # the committed robustness margins flown again (verify_study)
    confs: tuple[str, ...] = CONFS  # the verdict columns: CONFS, and RECOMMENDED_CONF when its runs were flown
    paths: dict[str, Path] = field(default_factory=dict)
    figs: dict[str, tuple[None, str]] = field(default_factory=dict)
    verdicts: dict[str, dict[str, Verdict]] = field(default_factory=dict)

    saver: Any = None  # a FigureSaver while the report is built

    def fig(self, name: str, f: Any, caption: str) -> None:
        """Save figure ``f`` as ``name`` (on the saver's processes when there is one) and close it; :attr:`figs` keeps
        its caption (the HTML embeds the PNG written, read when the report is written, rather than drawing the
        figure a third time)."""
        from ..plotting.style import close, save

        self.figs[name] = (None, caption)
        self.paths[name] = self.out / f"{name}.png"
        if self.saver is not None:
            self.saver.submit(f, self.out / name)
        else:
            save(f, self.out / name)
            close(f)


def _context(
    out: Path,
    specs: list[Any],
    results: dict[str, SimulationResult],
    campaigns: dict[str, Any],
    timings: dict[str, float],
    cached: int,
    horizon: float | None,
    checks: list[Any] | None,
    robustness: pd.DataFrame | None = None,
) -> ReportContext:
    """The :class:`ReportContext` of a reproduction: its campaigns loaded, its runs summarised."""
    from ..campaigns.builtin import DIRECTION_CONTROLLERS
    from . import directions as dr

    frames = {pid: store.load() for pid, (_, _, store) in campaigns.items()}
    ctrls = list(DIRECTION_CONTROLLERS)
    suite = (pd.concat([frames[k] for k in ("manoeuvres-v1", "baselines-v1") if k in frames], ignore_index=True)
             if "baselines-v1" in frames else None)  # fmt: skip
    return ReportContext(
        out=out, specs=specs, results=results, campaigns=campaigns, timings=timings, cached=cached, horizon=horizon,
        checks=checks, frames=frames, S={k: summarize(k, r) for k, r in results.items() if r.layout.is_family},
        main={"printed": {n: results[f"printed/{n}"] for n in ("pca", "ccb", "cub")},
              "repro": {f"{n}-repro": results[f"repro/{n}"] for n in ("pca", "ccb", "cub")}},
        ext=results["extension/pca"], suite=suite, ctrls=ctrls,
        cases=dr.case_table({k: frames[k] for k in DIRECTION_PLANS if k in frames}, ctrls), robustness=robustness,
        confs=CONFS + ((RECOMMENDED_CONF,) if all(f"recommended/{k}" in results for k in ("pca", "case1", "case2"))
                       else ()),
    )  # fmt: skip


def write_reproduction(
    out: Path,
    specs: list[Any],
    results: dict[str, SimulationResult],
    campaigns: dict[str, Any],
    timings: dict[str, float],
    cached: int,
    horizon: float | None,
    checks: list[Any] | None = None,
    robustness: pd.DataFrame | None = None,
) -> dict[str, Path]:
    """Write the figures, Table I and ``report.md``/``report.html`` of a reproduction into ``out``.

    Parameters
    ----------
    out : Path
        Output folder.
    specs : list of RunSpec
        The runs of :func:`hfvlab.reproduction.reproduce.reproduction_runs`.
    results : dict of str to SimulationResult
        Result of every run, by ``RunSpec.key``.
    campaigns : dict
        Plan id -> (group, CampaignPlan, CampaignStore).
    timings : dict of str to float
        ``runs_s`` and ``campaigns_s`` [s] (quoted in the report).
    cached : int
        Number of runs taken from the cache.
    horizon : float, optional
        The shortened horizon [s], if any (the report says so).
    checks : list of SearchCheck, optional
        The searched presets flown again on their search plans (:func:`hfvlab.reproduction.reproduce.verify_search`).
    robustness : DataFrame, optional
        The committed robustness margins flown again (:func:`hfvlab.studies.robustness.verify_study`).

    Returns
    -------
    dict of str to Path
        ``fig4`` ... ``failures``, ``directions_*`` (PNG paths), ``table1.csv``, ``table1.md``, ``report.md``,
        ``report.html``, ``report-appendix.md``, ``report-appendix.html`` (every campaign and every single run,
        linked from the report).
    """
    from ..plotting.style import FigureSaver

    ctx = _context(out, specs, results, campaigns, timings, cached, horizon, checks, robustness)
    ctx.saver = FigureSaver()  # the figures render on two processes while the next are drawn and the text built
    try:
        for draw in FIGURES:
            draw(ctx)
        _table1(ctx)
        ctx.verdicts = _verdicts(ctx)
        doc = Document(TITLE)
        for section in SECTIONS:
            section(doc, ctx)
        app = Document(f"Appendix: every campaign and every single run ({TITLE.split(':')[0]})")
        for section in APPENDIX_SECTIONS:
            section(app, ctx)
    finally:
        ctx.saver.wait()
        ctx.saver = None
    ctx.paths["report.md"], ctx.paths["report.html"] = doc.write(out, "report")
    ctx.paths[f"{APPENDIX}.md"], ctx.paths[f"{APPENDIX}.html"] = app.write(out, APPENDIX)
    return ctx.paths


# ---- figures of the paper (in this order in the Figures section) --------------------------------------------------
#
# A caption says what its figure draws, in the symbols the rest of the documentation writes (Ṽ, h̃, Φ, δe, γ, α,
# η₁, ω_i, N_i, Ψ̂_x, ...); what depends on the flights (the stretched start, the insets, the end markers, the flips
# of the sign search) is said only when the figure draws it.

STRETCH_S = 2.0  # the stretched, shaded start of the time axis of Figs. 4, 5 and the inputs [s]
ZOOM_S = 5.0  # the early insets of Figs. 4 and 5 [s]
INPUT_ZOOM_S = 2.0  # the early insets of the inputs [s]


def _longest(runs: Any) -> float:
    return max((float(r.t[-1]) for r in runs if r.t.size), default=0.0)


def _stretched(runs: Any) -> str:
    """The caption's word on a time axis whose first :data:`STRETCH_S` seconds are stretched (when they are)."""
    from ..plotting.layout import stretch_used

    if not stretch_used(_longest(runs), STRETCH_S):
        return ""
    return f"; the first {STRETCH_S:g} s of the time axis are stretched (shaded), so that what happens in them shows"


def _early_insets(runs: Any, zoom_s: float) -> bool:
    """Whether the figures draw their insets over the first ``zoom_s`` seconds (not when every run ends in them)."""
    from ..plotting.figures import zooms_useful as _zooms_useful

    return _zooms_useful([float(r.t[-1]) for r in runs if r.t.size], zoom_s)


def _markers(runs: Any) -> str:
    """The caption's word on the end markers that the figure draws."""
    words = []
    if any(not r.ok and r.t_end_s < float(r.meta["horizon_s"]) - 1e-9 for r in runs):
        words.append("x marks the end of a run that ended")
    if any(not r.ok and r.t_end_s >= float(r.meta["horizon_s"]) - 1e-9 and r.first_violation is not None for r in runs):
        words.append("o where a run that flew on first left a box")
    return "; " + ", ".join(words) if words else ""


def _flips(res: SimulationResult) -> bool:
    """Whether the sign search of ``res`` flipped an omega_i (drawn as a jump)."""
    from ..plotting.figures import flips

    return res.layout.is_family and any(flips(res[f"omega{i}"]).size for i in range(1, 5))


def _fig4_caption(head: str, runs: dict[str, SimulationResult]) -> str:
    """The caption of :func:`hfvlab.plotting.figures.plot_tracking` of ``runs``."""
    rs = list(runs.values())
    early = _early_insets(rs, ZOOM_S)
    tail = any(r.t_end_s >= float(r.meta["horizon_s"]) - 1e-9 for r in rs)
    return (f"{head}: (a) V and (c) h with their references (dashed) and boxes (dotted), (b) Ṽ and (d) h̃, their "
            "tracking errors, scaled to the runs that flew the horizon"
            + (" (inset: the second half of the flight, the residual)" if tail else "")
            + ", (e) Φ and (f) δe applied, with the actuator limits (dash-dot)"
            + (f"; insets in (a), (c), (e), (f): the first {ZOOM_S:g} s" if early else "")
            + "; each run in a colour and line style of its own" + _markers(rs) + _stretched(rs))  # fmt: skip


def _fig4(ctx: ReportContext) -> None:
    """Fig. 4, tracking: the reproduction with the extension, and as printed."""
    from ..campaigns.builtin import TRACKING
    from ..plotting.figures import plot_tracking

    more = {k: ctx.results[f"extension/{k}"] for k in (TRACKING, "floor-known") if f"extension/{k}" in ctx.results}
    runs = {**ctx.main["repro"], "pca-search": ctx.ext, **more}
    ctx.fig("fig4", plot_tracking(runs, zoom_s=ZOOM_S, stretch_s=STRETCH_S),
            _fig4_caption("Fig. 4 (reproduction configuration, the extension pca-search"
                          + (f", {TRACKING} with the tracking mechanisms" if TRACKING in more else "")
                          + (" and the known-model floor floor-known" if "floor-known" in more else "") + ")", runs))  # fmt: skip
    if more:
        from ..plotting.figures import plot_tracking_log

        log_runs = {**more, "pca-search": ctx.ext, "pca-repro": ctx.main["repro"]["pca-repro"]}
        paper = {"h": PAPER_TABLE_I["PCA"]["RMSE_h"], "V": PAPER_TABLE_I["PCA"]["RMSE_V"]}
        ctx.fig("fig4_log", plot_tracking_log(log_runs, paper),
                "Fig. 4 on a log scale: the RMS of (a) h̃ and (b) Ṽ over 5 s windows on the paper's case "
                f"(paper-repro-v1, both actuators reversed) for {', '.join(log_runs)} (pca-guarded flies the same "
                f"flight as pca-search here); grey dotted, the paper's Table I RMSE of PCA ({paper['h']:g} ft in (a), "
                f"{paper['V']:g} ft/s in (b)). The time axis is linear; the disturbances start at 200 s")  # fmt: skip
    printed = ctx.main["printed"]
    longest = max(r.t_end_s for r in printed.values())
    ctx.fig("fig4_as_printed", plot_tracking(printed, zoom_s=ZOOM_S, stretch_s=STRETCH_S),
            _fig4_caption(f"Fig. 4 as printed ({', '.join(printed)} on paper-v1; the longest flight ends at "
                          f"{longest:.3g} s)", printed))  # fmt: skip


def _fig5_caption(head: str, runs: dict[str, SimulationResult], adaptive: str) -> str:
    """The caption of :func:`hfvlab.plotting.figures.plot_states` of ``runs`` with the estimates of ``adaptive``."""
    rs = list(runs.values())
    flips = _flips(runs[adaptive])
    diverged = any(r.t_end_s < float(r.meta["horizon_s"]) - 1e-9 for r in rs)
    return (f"{head}: (a)-(c) γ, α, Q with their boxes (dotted) and (d), (e) η₁, η₂"
            + (f", each with an inset over the first {ZOOM_S:g} s"
               + (" (scaled to the runs that flew; a diverging run leaves it)" if diverged else "")
               if _early_insets(rs, ZOOM_S) else "")
            + f"; (f)-(j) ω_i, N_i, Ψ̂_x, ‖Ŵ_x‖, Υ̂_z of {adaptive}, each legend entry with its first and last value"
            + ("; each flip of the sign search is drawn as a vertical jump of ω_i to −ω_i (and of N_i)" if flips
               else "")
            + _markers(rs) + _stretched(rs))  # fmt: skip


def _fig5(ctx: ReportContext) -> None:
    """Fig. 5, states and adaptive estimates: the reproduction, the extension, as printed."""
    from ..plotting.figures import plot_states

    for name, runs, adaptive, head in (
        ("fig5", ctx.main["repro"], "pca-repro", "Fig. 5 (reproduction configuration)"),
        ("fig5_extension", {"pca-search": ctx.ext}, "pca-search", "Fig. 5 (extension pca-search)"),
        ("fig5_as_printed", ctx.main["printed"], "pca",
         f"Fig. 5 as printed ({', '.join(ctx.main['printed'])} on paper-v1; the longest flight ends at "
         f"{max(r.t_end_s for r in ctx.main['printed'].values()):.3g} s)"),
    ):  # fmt: skip
        ctx.fig(name, plot_states(runs, adaptive=adaptive, zoom_s=ZOOM_S, stretch_s=STRETCH_S),
                _fig5_caption(head, runs, adaptive))  # fmt: skip


def _fig6_caption(ours: dict[str, dict[str, float]], ended: dict[str, str]) -> str:
    """The caption of Fig. 6 (:func:`hfvlab.plotting.figures.plot_indices` of ``ours``, the paper's Table I and
    ``ended``): what each fill of a bar means, as drawn."""
    vals = [float(v) for m in ours.values() for v in m.values()]
    zero = any(math.isfinite(v) and v <= 0 for v in vals)
    return ("Fig. 6: the Table I indices as grouped bars (log scale), each over the time its run flew; a bar's colour "
            "is its controller (the legend under the figure names the bars of each colour), its fill whose value it "
            "is: solid, ours from a run that flew the horizon inside the boxes"
            + ("; faded with a dashed edge, and † after its name, ours from a run that did not ("
               + "; ".join(f"{n}: {t}" for n, t in ended.items()) + "): its indices are not comparable and are not "
               "compared" if ended else "")
            + "; hollow and hatched, the paper's Table I, apart on the right (hatching marks nothing else)"
            + ("; = 0 stands where a zero index would, which a log axis cannot draw" if zero else ""))  # fmt: skip


def _fig6(ctx: ReportContext) -> None:
    """Fig. 6, the Table I indices of the six Section V runs against the paper's."""
    from ..plotting.figures import how_it_ended, plot_indices

    main = ctx.main
    ours = {n: dict(r.metrics) for n, r in main["repro"].items()}
    ours["pca-search"] = dict(ctx.ext.metrics)
    ours.update({n: dict(r.metrics) for n, r in main["printed"].items()})
    runs6 = {**main["repro"], "pca-search": ctx.ext, **main["printed"]}
    ended = {n: how_it_ended(r) for n, r in runs6.items() if not r.ok}
    ctx.fig("fig6", plot_indices(ours, PAPER_TABLE_I, title="Table I indices: reproduction (-repro), extension "
                                                              "(pca-search), as printed, and the paper (hatched); each "
                                                              "over the time the run flew", ended=ended),
            _fig6_caption(ours, ended))  # fmt: skip


def _fig7_caption(head: str, case1: SimulationResult, case2: SimulationResult, log_time: bool) -> str:
    """The caption of :func:`hfvlab.plotting.figures.plot_nussbaum_cases` of ``case1``, ``case2``."""
    ended = not (case1.ok and case2.ok)
    return (f"{head}: (a) ω_i and (b) N_i for ω_i(0) = −0.05 (Case 1), (c), (d) for ω_i(0) = +0.05 (Case 2)"
            + (", time on a symmetric-log axis (linear below 0.1 s)" if log_time else "")
            + ("; a panel's title says how its run ended" if ended else "")
            + ("; each flip of the sign search is drawn as a vertical jump of ω_i between ±0.05 (and of N_i)"
               if _flips(case1) or _flips(case2) else ""))  # fmt: skip


def _fig7(ctx: ReportContext) -> None:
    """Fig. 7, omega_i and N_i from omega_i(0) = -0.05 and +0.05: the reproduction, the extension, as printed."""
    from ..plotting.figures import plot_nussbaum_cases

    results = ctx.results
    for name, pref, title, head, log_time in (
        ("fig7", "repro", "Fig. 7, reproduction configuration (pca-repro on paper-repro-case1/2-v1)",
         "Fig. 7 (reproduction configuration)", False),
        ("fig7_extension", "extension", "Fig. 7, extension (pca-search on paper-repro-case1/2-v1)",
         "Fig. 7 (extension pca-search)", True),
        ("fig7_as_printed", "printed", "Fig. 7 as printed (pca on paper-case1/2-v1)", "Fig. 7 as printed", False),
    ):  # fmt: skip
        c1, c2 = results[f"{pref}/case1"], results[f"{pref}/case2"]
        ctx.fig(name, plot_nussbaum_cases(c1, c2, title=title, log_time=log_time),
                _fig7_caption(head, c1, c2, log_time))  # fmt: skip


def _fig_failures(ctx: ReportContext) -> None:
    """The failed runs of the paper's cases, each state normalised by its box (drawn only if a run failed)."""
    from ..plotting.figures import plot_failures

    results = ctx.results
    fails = {f"{k} on {results[k].meta['scenario_id']}": results[k] for k in
             ("printed/pca", "printed/ccb", "printed/cub", "printed/case1", "repro/pca", "repro/ccb", "repro/cub",
              "repro/case1", "extension/case1") if not results[k].ok}  # fmt: skip
    if fails:
        ctx.fig("failures", plot_failures(fails),
                "Failures, one panel per run that did not fly the horizon inside the boxes: V, h, γ, α and Q "
                "normalised by their boxes, (x − lo)/(hi − lo), up to the end of the run (inside the box: the grey "
                "band from 0 to 1); thick, the state that ended the run and the one that first left its box; each "
                "panel's title quotes the failure")  # fmt: skip


def _fig_inputs(ctx: ReportContext) -> None:
    """The inputs as commanded and as applied: the reverse faults of Section V made visible."""
    from ..plotting.figures import plot_inputs

    runs = {**ctx.main["repro"], "pca-search": ctx.ext}
    rs = list(runs.values())
    ctx.fig("inputs", plot_inputs(runs, zoom_s=INPUT_ZOOM_S, stretch_s=STRETCH_S),
            "Inputs (reproduction configuration and extension): (a) Φ and (b) δe as commanded (thin, faded) and "
            "applied (thick) with the actuator limits (dash-dot; a command far beyond them leaves the view); with "
            "both actuators reversed the applied elevator is the command's mirror image; (c) Φ̇ and (d) δ̇e, the rates "
            "of the applied inputs (Table I's MACA of Φ̇ and δ̇e)"
            + (f"; insets: the first {INPUT_ZOOM_S:g} s" if _early_insets(rs, INPUT_ZOOM_S) else "")
            + _markers(rs) + _stretched(rs))  # fmt: skip


def _fig_linear(ctx: ReportContext) -> None:
    """Poles and zeros of the vehicle at the Section V trim: why a wrong elevator sign leaves no time."""
    from ..linear import linearize
    from ..plant import load_parameters
    from ..plotting.linear import plot_pole_zero

    first = ctx.results["printed/pca"].meta
    lin = linearize(load_parameters(first["parameter_set"]), 7700.0, 88000.0)
    sp = max(p.real for m in lin.modes() if m.name == "short period" for p in m.poles)
    rhp = [z.real for z in lin.zeros(("h",), ("de",)) if z.real > 1.0 and abs(z.imag) < 1e-9]
    ctx.fig("linear", plot_pole_zero(lin),
            f"The {lin.params_name} vehicle linearised at the Section V trim (7700 ft/s, 88 000 ft; `hfvlab linearize`): "
            f"the short period has an unstable real root at +{sp:.3g} 1/s (it doubles in {0.693 / sp:.2g} s), and h "
            f"responds to δe through a right-half-plane zero at +{rhp[0]:.3g} 1/s; with the elevator's direction wrong, "
            "a controller pushes this root instead of holding it")  # fmt: skip


FIGURES = (_fig4, _fig5, _fig6, _fig7, _fig_inputs, _fig_linear, _fig_failures)


# ---- Table I and the verdicts --------------------------------------------------------------------------------------


def _table1(ctx: ReportContext) -> None:
    """Write ``table1.csv`` and ``table1.md``: the Section V runs of the three configurations."""
    rows = []
    for conf, label in (("printed", "as printed"), ("repro", "reproduction")):
        for name in ("ccb", "cub", "pca"):
            key = name if conf == "printed" else f"{name}-repro"
            r = ctx.main[conf][key]
            rows.append({"configuration": label, "controller": key, "status": r.status.name, "t_end_s": r.t_end_s,
                         "horizon_s": float(r.meta["horizon_s"]), **r.metrics})  # fmt: skip
    ext = ctx.ext
    rows.append({"configuration": "extension", "controller": "pca-search", "status": ext.status.name,
                 "t_end_s": ext.t_end_s, "horizon_s": float(ext.meta["horizon_s"]), **ext.metrics})  # fmt: skip
    from ..campaigns.builtin import TRACKING

    for key, label in ((TRACKING, "extension, tracking mechanisms"), ("floor-known", "floor (known model, beyond the "
                                                                                     "paper)")):  # fmt: skip
        run = ctx.results.get(f"extension/{key}")
        if run is not None:  # the Section V run, both actuators reversed (the paper's case)
            rows.append({"configuration": label, "controller": key, "status": run.status.name, "t_end_s": run.t_end_s,
                         "horizon_s": float(run.meta["horizon_s"]), **run.metrics})  # fmt: skip
    ctx.paths["table1.csv"], ctx.paths["table1.md"] = write_table1(rows, ctx.out)


def _sign_success(ctx: ReportContext) -> dict[str, tuple[dict[str, dict[str, float]], dict[str, bool] | None]]:
    """Per configuration: the success [%] of each controller per fault pattern of its signs-design plan, and which
    patterns a perfect tracker can fly (``None`` if the plan does not say)."""
    signs: dict[str, Any] = {}
    for pid, conf in (("signs-design-v1", "as printed"), ("signs-design-repro-v1", "reproduction"),
                      ("signs-design-directions-v1", "directions")):  # fmt: skip
        if pid in ctx.frames:
            df = ctx.frames[pid]
            t = summary_tables(df, list(ctx.campaigns[pid][1].names)).get("success")
            feas = dict(df.drop_duplicates("sample").set_index("pattern")["feasible"]) if "feasible" in df else None
            signs[conf] = ({c: dict(t[c]) for c in t.columns} if t is not None else {}, feas)
    if "directions" in signs and "reproduction" in signs:  # the extensions against the same CCB as the reproduction
        from ..control.presets import RECOMMENDED

        for conf, name in (("extension", "pca-search"), (RECOMMENDED_CONF, RECOMMENDED)):
            succ = {**signs["reproduction"][0], name: signs["directions"][0].get(name, {})}
            signs[conf] = (succ, signs["directions"][1])
    return signs


def _direction_cases(ctx: ReportContext, pref: str) -> list[Any]:
    """The cases of the title claim: the direction campaigns, or for the printed design its four fault patterns."""
    from . import directions as dr

    if pref != "printed":
        return ctx.cases
    full = ctx.frames.get("signs-full-v1")
    if full is None:
        return []
    ok = full[full["controller"] == "pca"]["ok"].astype(bool)
    return [dr.CaseRow("4 fault patterns of paper-v1", {"pca": bool(ok.all())}, {"pca": f"{int(ok.sum())}/{len(ok)}"})]


def _box_exits(ctx: ReportContext, controller: str) -> tuple[tuple[int, int], str]:
    """Covered Monte Carlo runs of ``controller`` that left a box and covered runs, over every Monte Carlo campaign
    flown (its plan draws the uncertainty), and the sets counted (:func:`hfvlab.reproduction.directions.box_exits`)."""
    from ..campaigns.builtin import KNOWN_UNWOUND
    from . import directions as dr

    frames = {pid: ctx.frames[pid] for pid, (_, plan, _) in ctx.campaigns.items()
              if plan.uncertainty not in ("none", "scenario") and plan.feasibility and pid in ctx.frames}  # fmt: skip
    left, covered, _, where = dr.box_exits(frames, controller, KNOWN_UNWOUND["name"])
    return (left, covered), ", ".join(where)


def _verdicts(ctx: ReportContext) -> dict[str, dict[str, Verdict]]:
    """The verdict on each claim of ``CLAIMS`` in each configuration of ``ctx.confs``."""
    from ..control.presets import RECOMMENDED

    S, frames = ctx.S, ctx.frames
    signs = _sign_success(ctx)
    verdicts: dict[str, dict[str, Verdict]] = {}
    for conf, pref, pca, ccb in (("as printed", "printed", "pca", "ccb"), ("reproduction", "repro", "pca-repro", "ccb-repro"),
                                 ("extension", "extension", "pca-search", "ccb-repro"),
                                 (RECOMMENDED_CONF, "recommended", RECOMMENDED, "ccb-repro")):  # fmt: skip
        if conf not in ctx.confs:
            continue
        p = S[f"{pref}/pca"]
        c, u = (S["printed/ccb"], S["printed/cub"]) if pref == "printed" else (S["repro/ccb"], S["repro/cub"])
        full_id = "signs-full-v1" if pref == "printed" else "signs-full-repro-v1"
        u0 = _unfaulted(frames.get(full_id), "cub" if pref == "printed" else "cub-repro")
        if pref == "printed":
            common = bl.effort_ratios(frames["signs-full-v1"], "pca", "ccb") if "signs-full-v1" in frames else None
        else:
            common = bl.effort_ratios(ctx.suite, pca, ccb) if ctx.suite is not None else None
        cases = _direction_cases(ctx, pref)
        succ, feas = signs.get(conf, ({}, None))
        verdicts[conf] = {
            "zero": verdict_zero_error(p, S.get(f"{pref}/pca-undisturbed")),
            "box": verdict_constraints(p, *_box_exits(ctx, pca)),
            "bounded": verdict_bounded(p),
            "cub": verdict_cub_fails(u, p, u0),
            "effort": verdict_effort(p, c, common),
            "fig7": verdict_fig7(S[f"{pref}/case1"], S[f"{pref}/case2"]),
            "signs": verdict_signs(succ, pca, ccb, feas),
            "directions": verdict_directions({r.case: r.passed.get(pca, False) for r in cases},
                                             {r.case: r.text.get(pca, "") for r in cases}, pca),
        }  # fmt: skip
    return verdicts


# ---- the sections of the report, in order (SECTIONS) ---------------------------------------------------------------


def _how_ended(res: SimulationResult) -> str:
    """``OK`` over the horizon, or the status and the time a run ended (``CONSTRAINT_VIOLATED at 0.177 s``)."""
    return f"{res.status.name} at {res.t_end_s:.3g} s" if not res.ok else f"flew {res.t_end_s:.3g} s"


def _round(x: float) -> str:
    """Four significant digits, without an exponent (15 500, 126.5)."""
    return f"{float(f'{x:.4g}'):,.0f}".replace(",", " ") if abs(x) >= 1e4 else f"{x:.4g}"


def _passed(ctx: ReportContext, name: str) -> tuple[int, list[str]]:
    """How many cases of the title claim ``name`` passes, and the cases it fails."""
    return (sum(bool(r.passed.get(name)) for r in ctx.cases),
            [r.case for r in ctx.cases if not r.passed.get(name)])  # fmt: skip


def _held_out_summary(ctx: ReportContext) -> str:
    """", and on N held-out sets it flies k of n flyable draws (rate [interval])" when the held-out plans were flown."""
    from ..campaigns.builtin import HELD_OUT, KNOWN_UNWOUND
    from ..control.presets import RECOMMENDED
    from . import directions as dr

    frames = {pid: ctx.frames[pid] for pid in HELD_OUT if pid in ctx.frames}
    if not frames:
        return ""
    h = dr.held_out(frames, RECOMMENDED, KNOWN_UNWOUND["name"])
    k, n = h.pooled["flyable"]
    if n == 0:
        return ""
    lo, hi = dr.wilson(k, n)
    return (f", and on {len(frames)} held-out Monte Carlo sets it flies {k} of the {n} draws a controller told the "
            f"directions flies ({_pct(k / n)}, 95 % interval {_pct(lo)}-{_pct(hi)}; "
            "[held-out draws](#the-directions-on-held-out-draws))")


def _section_summary(doc: Document, ctx: ReportContext) -> None:
    """What a reader takes in two minutes: what was reproduced, with which configurations, what was found, what to
    fly; then the contents."""
    from ..control.presets import RECOMMENDED, preset

    if ctx.horizon is not None:
        doc.para(f"**Shortened run**: every flight and campaign was cut to {ctx.horizon:g} s (`--horizon`); the "
                 "verdicts below speak of these shortened flights, not of the paper's 400 s.")  # fmt: skip
    doc.heading("Summary")
    rows = sum(len(f) for f in ctx.frames.values())
    printed = ctx.main["printed"]
    items = [
        f"**What was reproduced**: the simulation study of the paper's Section V (Figs. 4-7, Table I) and eight of its "
        f"claims, each judged by a stated rule ([Verdicts](#verdicts)); {len(ctx.specs)} single runs and "
        f"{len(ctx.campaigns)} campaigns, whose tables hold {rows} flights (every fault pattern, initial Nussbaum "
        "argument, manoeuvre and Monte Carlo draw).",
        "**With which configurations**: *as printed*, scenario `paper-v1` with `pca`, `ccb`, `cub` (Section V's values "
        "exactly); *reproduction*, scenario `paper-repro-v1` with `pca-repro` (the paper's mechanism, nothing added, "
        "gains chosen by `hfvlab search`) and `ccb-repro`, `cub-repro` (stand-ins for the paper's baselines, tuned "
        "with the same budget); *extension*, `pca-search` (the same laws with a supervisory sign search, beyond the "
        f"paper); *recommended*, `{RECOMMENDED}` ({preset(RECOMMENDED).description}).",
        "**As printed, nothing flies**: " + ", ".join(f"`{n}` {_how_ended(r)}" for n, r in printed.items())
        + " of the 400 s ([Largest differences](#largest-differences-from-the-paper)).",
    ]  # fmt: skip
    if ctx.cases:
        counts = ", ".join(f"`{c}` {_passed(ctx, c)[0]}" for c in ctx.ctrls if c != "pca-repro-v1")
        items.append(f"**The title claim** (one configuration flies every case with the directions unknown, no per-case "
                     f"change): cases passed of {len(ctx.cases)}: {counts} "
                     "([every case](#the-unknown-directions-every-case-one-configuration)).")  # fmt: skip
    if RECOMMENDED_CONF in ctx.confs:
        v = ctx.verdicts[RECOMMENDED_CONF]
        order = [REPRODUCED, PARTLY, NOT_REPRODUCED]
        levels = {lvl: [SHORT[k] for k, _ in CLAIMS if v[k].level == lvl] for lvl in order}
        n, failed = _passed(ctx, RECOMMENDED)
        others = max((_passed(ctx, c)[0] for c in ctx.ctrls if c != RECOMMENDED), default=0) if ctx.cases else 0
        why = (f"it passes the most cases ({n} of {len(ctx.cases)}; fails: {'; '.join(failed) or 'none'})"
               if ctx.cases and n >= others else f"it passes {n} of {len(ctx.cases)} cases")
        held = _held_out_summary(ctx)
        items.append(f"**Which controller to fly: `{RECOMMENDED}`**: {why}{held}. Its verdicts: "
                     + "; ".join(f"*{lvl}*: {', '.join(ks)}" for lvl, ks in levels.items() if ks) + ".")  # fmt: skip
    from ..campaigns.builtin import TRACKING

    rec, track = ctx.results.get("recommended/pca"), ctx.results.get(f"extension/{TRACKING}")
    if rec is not None and rec.ok:
        paper = PAPER_TABLE_I["PCA"]["IAE_h"]
        text = (f"**Largest gap to the paper**: altitude tracking; on the paper's case `{RECOMMENDED}` has IAE_h "
                f"{_round(rec.metrics['IAE_h'])} ft s against the paper's {paper:.4g} "
                f"({rec.metrics['IAE_h'] / paper:.0f}x)")  # fmt: skip
        if track is not None and track.ok:
            text += (f"; `{TRACKING}` (tracking mechanisms beyond the paper) reaches {_round(track.metrics['IAE_h'])} "
                     f"({track.metrics['IAE_h'] / paper:.1f}x) but passes {_passed(ctx, TRACKING)[0]} of "
                     f"{len(ctx.cases)} cases")  # fmt: skip
        items.append(text + ".")
    items.append(f"**Where the rest is**: Table I in `table1.csv`; the figures under [Figures](#figures); every "
                 f"campaign's table and every single run in [the appendix]({APPENDIX}.md).")
    doc.bullets(items)
    doc.heading("Contents")
    doc.contents(3, [f"[Appendix: every campaign and every single run]({APPENDIX}.md)"])


def _section_verdicts(doc: Document, ctx: ReportContext) -> None:
    """Verdicts: the claim x configuration table, the evidence of each, and how a verdict is decided."""
    verdicts, confs = ctx.verdicts, ctx.confs
    doc.heading("Verdicts")
    doc.para("Three configurations are judged (D24), and the recommended preset by the same rules on the same runs. "
             "CCB and CUB are stand-ins for the paper's references [43] and [17], which are not available; "
             "`ccb-repro` and `cub-repro` are tuned with the same budget and objective as PCA, each where its "
             "assumptions hold ([Baselines](#baselines-tuned-as-well-as-pca)); hfvlab 0.1's, which failed even there, "
             "are kept as `ccb-repro-v1`, `cub-repro-v1`.")  # fmt: skip
    doc.table(["claim", *[_conf_head(c) for c in confs]],
              [[text, *[verdicts[c][key].level for c in confs]] for key, text in CLAIMS])  # fmt: skip
    from ..campaigns.builtin import TRACKING

    track = ctx.results.get(f"extension/{TRACKING}")
    if track is not None and any((f["controller"] == TRACKING).any() for f in ctx.frames.values()):
        t = verdict_directions({r.case: r.passed.get(TRACKING, False) for r in ctx.cases},
                               {r.case: r.text.get(TRACKING, "") for r in ctx.cases}, TRACKING)  # fmt: skip
        z = verdict_zero_error(ctx.S[f"extension/{TRACKING}"])
        doc.para(f"With `{TRACKING}` (`pca-guarded-v3` with the tracking mechanisms beyond the paper and searched gains; the "
                 f"same rules): zero-error tracking **{z.level}** ({z.evidence}); the title claim **{t.level}** "
                 f"({sum(r.passed.get(TRACKING, False) for r in ctx.cases)} of {len(ctx.cases)} cases; "
                 "[every case](#the-unknown-directions-every-case-one-configuration)).")  # fmt: skip
    doc.heading("Evidence", 3)
    doc.bullets([(f"**{SHORT[key]}**", [f"{conf}: **{verdicts[conf][key].level}**. {verdicts[conf][key].evidence}"
                                        for conf in confs]) for key, _ in CLAIMS])  # fmt: skip
    doc.heading("How a verdict is decided", 3)
    doc.bullets([f"{SHORT[key]}: {VERDICT_RULES[key]}" for key, _ in CLAIMS])


def _section_directions(doc: Document, ctx: ReportContext) -> None:
    """The unknown directions: every case of the direction campaigns per controller, and the 1000 s windows."""
    from ..control.presets import preset
    from . import directions as dr

    ctrls, cases = ctx.ctrls, ctx.cases
    doc.heading("The unknown directions: every case, one configuration")
    doc.para("Each configuration flies every case below with no per-case change. A case passes when every run of it "
             "flew its horizon inside every box (Monte Carlo: at least 95 % of the draws a perfect tracker can fly, in "
             "each fault pattern; 1000 s: also no late growth, i.e. the last 50 s window's RMS of V~ or h~ is not above "
             f"{dr.GROWTH_FACTOR:g}x its settled level, the smallest window RMS from 200 s to the last 100 s, and above "
             f"{dr.GROWTH_FLOOR['V']} ft/s, "
             f"{dr.GROWTH_FLOOR['h']} ft). `pca-repro-v1` is the reproduction configuration of hfvlab 0.1, whose elevator "
             "direction came from omega_4(0).")  # fmt: skip
    doc.table(["case", *ctrls],
              [[r.case, *[("pass " if r.passed[c] else "FAIL ") + r.text[c] for c in ctrls]] for r in cases]
              + [["every case", *[("yes" if all(r.passed[c] for r in cases) else
                                   f"no ({sum(r.passed[c] for r in cases)}/{len(cases)} cases)") for c in ctrls]]])  # fmt: skip
    if "mc-guard-ablation-v3" in ctx.frames and "mc-directions-fresh-v2" in ctx.frames:
        mc = [ctx.frames["mc-directions-fresh-v2"], ctx.frames["mc-guard-ablation-v3"]]
        names = ["pca-search", *[c for c in ctx.frames["mc-guard-ablation-v3"]["controller"].unique()
                                 if c != "pca-guarded-v3"], "pca-guarded-v2", "pca-guarded-v3"]  # fmt: skip
        pats, rows = dr.monte_carlo_patterns(mc, names)
        g = preset("pca-guarded-v3")
        margin = ", ".join(f"{100 * m:g} %" for m in g.command_margin or ())
        rate = ", ".join(f"{r:g}" for r in g.sign_search_rate_per_s or ())
        hold = ", ".join(f"{h:g}" for h in g.sign_search_hold_s or ())
        doc.para("`pca-guarded` is `pca-search` with further extensions set by hand, in four settings; the third, "
                 "`pca-guarded-v3`, has the sign search's growth "
                 "test (a gamma or alpha channel flips only while its error grows ever faster), its rate (the "
                 f"relative growth e'/e of at least [{rate}] 1/s per channel V, gamma, alpha, Q), the hold (a channel's "
                 f"search waits [{hold}] s after another channel's flip) and the command limit (the virtual commands "
                 f"gamma_cmd, alpha_cmd, Q_cmd clipped {margin} of their box widths inside their boxes). They were "
                 "chosen after looking at the draws of mc-directions-v1, mc-directions-fresh-v1 and "
                 "mc-directions-fresh-v2 that pca-search, `pca-guarded-v1` (the first setting: no rate, a 1 % margin, "
                 "no hold) and `pca-guarded-v2` (the second: no hold) lose, and each setting before failed the draws "
                 "held out for it (docs/reproduction.md), so those cases are not held out for `pca-guarded-v3`; the "
                 "draws of mc-directions-fresh-v3 are (a fourth root seed, drawn after the choice). The fourth, "
                 "`pca-guarded`, adds the anti-windup behind the command limit and the stop guard on the elevator's "
                 "search, each judged on three held-out sets ([held-out draws](#the-directions-on-held-out-draws)). "
                 "Each extension of `pca-guarded-v3` taken out alone, on mc-directions-fresh-v2's feasible draws, where "
                 "the hold matters (`mc-guard-ablation-v3`; `pca-guarded-v2` is `pca-guarded-v3` without the hold; what "
                 "the other "
                 "extensions do on mc-directions-v1's draws: `hfvlab campaign run mc-guard-ablation-v2`, "
                 "docs/reproduction.md):")  # fmt: skip
        doc.table(["controller", *pats, "worst pattern", "draws lost"],
                  [[f"{r[0]} (without the hold)" if r[0] == "pca-guarded-v2" else r[0], *r[1:]] for r in rows])
        lost = {r[0]: r[-1] for r in rows}
        full = lost.get("pca-guarded-v3")
        label = {n: "pca-guarded-v2 = without the hold" if n == "pca-guarded-v2" else n.removeprefix("pca-guarded-v3 ")
                 for n in lost}  # fmt: skip
        words = [f"{label[n]}: " + ("**inert** on these draws (the same draws lost)" if lost[n] == full else f"lost {lost[n]}")
                 for n in lost if n not in ("pca-search", "pca-guarded-v3")]  # fmt: skip
        if full is not None and words:
            doc.para(f"Taken out alone, against `pca-guarded-v3` (lost: {full}): " + "; ".join(words) + ".")
    if "long-horizon-v1" in ctx.frames:
        ctx.fig("directions_windows", dr.plot_windows(ctx.frames["long-horizon-v1"], ctrls),
                "1000 s flights: RMS of h̃ and Ṽ per 50 s window, with and without the disturbances, one line per "
                "fault pattern that flew (every other controller dashed); a rising tail is late growth. pca-guarded's "
                "lines lie on pca-search's: on these flights none of its extensions acts (equal window RMS)")  # fmt: skip
        doc.image("directions_windows.png", *ctx.figs["directions_windows"])


def _pct(share: float) -> str:
    """A share in per cent with one decimal, two above 99 % (99.86 %, not 99.9 %), and 100 % only when it is 1."""
    if share >= 1.0:
        return "100 %"
    digits = 2 if share >= 0.99 else 1
    return f"{min(100 * share, 100 - 10.0**-digits):.{digits}f} %"


def _section_held_out(doc: Document, ctx: ReportContext) -> None:
    """The directions judged on draws no one had seen: the held-out Monte Carlo sets, pooled, on three denominators."""
    from ..campaigns.builtin import HELD_OUT, KNOWN_UNWOUND
    from ..control.presets import RECOMMENDED
    from . import directions as dr

    frames = {pid: ctx.frames[pid] for pid in HELD_OUT if pid in ctx.frames}
    if not frames:
        return
    known = KNOWN_UNWOUND["name"]
    h = dr.held_out(frames, RECOMMENDED, known)
    doc.heading("The directions on held-out draws", 3)
    doc.para(f"{len(frames)} Monte Carlo sets of mc-directions-v1's recipe (Delta_i ~ U[-0.2, 0.2], 50 draws in each "
             "fault pattern), each drawn with a root seed used nowhere else and committed (`examples/heldout_*.toml`) "
             "before anything was flown on it, once the extension it was drawn to judge had its value; no value of "
             f"`{RECOMMENDED}` was chosen on any of them (the later extension's was set on other draws). A draw is "
             "*flyable* when "
             f"`{known}` (`pca-known`, told the directions, with `{RECOMMENDED}`'s command limit and anti-windup) flies "
             "it 400 s inside every box, *feasible* when a perfect tracker stays inside every box. The rule of the "
             f"title claim: over every held-out flyable draw, the rate at least {dr.HELD_OUT_TARGET[0]:.0%} and its "
             f"Wilson 95 % lower bound at least {dr.HELD_OUT_TARGET[1]:.0%}; per set, at least "
             f"{dr.MC_REQUIRED:.0%} of the flyable draws in each fault pattern. The ablation is the set's other "
             "controller: the configuration without the extension the set judges.")  # fmt: skip
    doc.table(["set", "draws", "flown", "flyable flown", "feasible flown", "worst pattern (flyable)",
               "per-pattern rule", "ablation, flyable flown"], h.rows)  # fmt: skip
    cells = []
    for key in ("all", "flyable", "feasible"):
        k, n = h.pooled[key]
        lo, hi = dr.wilson(k, n)
        cells.append(f"{key}: {k}/{n} = {_pct(k / n)} [{_pct(lo)}, {_pct(hi)}]")
    at, lo_c, hi_c = h.chance()
    left, left_fly, runs = h.left_box
    sets_ok = sum(r[6] == "yes" for r in h.rows)
    doc.para(f"**Pooled, `{RECOMMENDED}`** (Wilson 95 % intervals): " + "; ".join(cells) + ". The title claim's "
             f"pooled rule: **{'met' if h.target_met() else 'not met'}**; the per-pattern rule holds on {sets_ok} of "
             f"{len(h.rows)} sets. The chance that a further set (four patterns of "
             f"{round(float(np.mean(h.pattern_sizes)))} flyable draws) passes the per-pattern rule: {_pct(at)} "
             f"at the pooled rate, {_pct(lo_c)} to {_pct(hi_c)} over its interval "
             "(`hfvlab.reproduction.directions.chance_rule_holds`). Constraints, over every Monte Carlo run of these "
             f"sets: {left} of {runs} runs left a box (a run ends there; every other run flew 400 s inside every "
             f"box), {left_fly} of them on flyable draws.")  # fmt: skip


def _section_ablation(doc: Document, ctx: ReportContext) -> None:
    """Each adaptive part frozen or off (``ablation-directions-v2``): does it change what flies?"""
    from . import directions as dr

    if "ablation-directions-v2" not in ctx.frames:
        return
    doc.heading("Is the adaptation the mechanism? Each adaptive part frozen or off", 3)
    doc.para("On the four fault patterns with every omega_i(0) = +0.05 and -0.05 (8 runs): each Nussbaum adaptation "
             "frozen at omega_i(0) (gamma_i = 0), each channel's sign search off, each of Gamma, rho, upsilon "
             "switched off in every channel. A part whose removal changes the set of runs that fly *changes what "
             "flies*; otherwise it is *inert* here. A Nussbaum whose freezing changes nothing has found no direction.")  # fmt: skip
    doc.table(["preset", "part removed", "flown", "verdict", "what changed"],
              dr.ablation_table(ctx.frames["ablation-directions-v2"], ["pca-repro", "pca-search", "pca-guarded"]))  # fmt: skip


def _section_elevator(doc: Document, ctx: ReportContext) -> None:
    """The elevator's Nussbaum adaptation gain swept: can it find the elevator's direction in time?"""
    results = ctx.results
    elev = sorted({k.split("gamma4=")[1] for k in results if k.startswith("elevator/")}, key=float)
    if not elev:
        return
    doc.heading("Can the paper's adaptation find the elevator's direction in time?", 3)
    w0 = float(results[f"elevator/wrong gamma4={elev[0]}"]["omega4"][0])
    dist = _zero_distance(4, w0)
    rows_e = []
    for g in elev:
        right, wrong = results[f"elevator/right gamma4={g}"], results[f"elevator/wrong gamma4={g}"]
        w4 = wrong["omega4"]
        moved = float(np.nanmax(np.abs(w4[np.isfinite(w4)] - w0)))
        rows_e.append([g, "flies" if right.ok else f"{right.status.name} at {right.t_end_s:.3g} s ({_channel(right)})",
                       "flies" if wrong.ok else f"{wrong.status.name} at {wrong.t_end_s:.3g} s ({_channel(wrong)})",
                       moved, moved / dist])  # fmt: skip
    T = results[f"elevator/right gamma4={elev[0]}"].meta["horizon_s"]
    doc.para(f"pca-repro with the elevator's Nussbaum adaptation gain gamma_4 swept, {T:g} s of paper-repro-v1 with "
             "the throttle reversed and the elevator reversed (N_4(omega_4(0)) has the right sign) or not (the wrong "
             f"sign). From omega_4(0) = {w0:g} the nearest zero of N_4 is {dist:.3g} away: to find the elevator's "
             "direction the adaptation (15) must move omega_4 that far before Q leaves its box. The largest move it "
             "makes before the wrong-sign run ends is below; a gamma_4 large enough to move it further also upsets "
             "the right-sign flight (or still loses Q).")  # fmt: skip
    doc.table(["gamma_4", "elevator reversed (right sign)", "not reversed (wrong sign)", "largest |omega_4 - omega_4(0)|",
               "fraction of the distance to a zero"], rows_e)  # fmt: skip


def _deviation_rows(ctx: ReportContext) -> list[list[Any]]:
    """One row per deviation from the printed design: its values, the runs flown without it, and why it is there."""
    from ..campaigns.builtin import deviations
    from ..control.presets import preset
    from . import directions as dr

    frames, S = ctx.frames, ctx.S
    why = _why(ctx.results)
    pr, ps, pp = preset("pca-repro"), preset("pca-search"), preset("pca")
    tab = {(r[0], r[1]): r for r in dr.deviation_table(frames["deviations-v1"], ["pca-repro", "pca-search"])}
    labels = list(dict.fromkeys([lab for b in ("pca-repro", "pca-search") for lab, _ in deviations(b)]))
    dev_rows = []
    for lab in labels:
        keys = dict(deviations("pca-search")).get(lab) or dict(deviations("pca-repro"))[lab]
        cells = [lab, _value(pp, keys), _value(pr, keys), _value(ps, keys)]
        for who in ("pca-repro", "pca-search"):
            dev = tab.get((who, f"without {lab}"))
            cell = "-" if dev is None else f"{dev[2].split(' (')[0]} ({dev[3]})"
            if dev is not None and lab == "sigma floor" and "long-horizon-v1" in frames:
                cell += "; 1000 s: " + _long_without(frames["long-horizon-v1"], who)
            if dev is not None and lab == "nussbaum magnitude" and "omega-grid-magnitude-v1" in frames:
                cell += " (a no-op at +-0.05 by construction); omega(0) grid, all four equal: " + _grid_without(
                    frames["omega-grid-v1"], frames["omega-grid-magnitude-v1"], who
                )
            cells.append(cell)
        cells.append(why.get(lab, ""))
        dev_rows.append(cells)
    seed = [f"without seed: {S[k].status} at {S[k].t_end_s:.3g} s" for k in ("ablation/without seed",
                                                                              "extension/without seed")]  # fmt: skip
    dev_rows.append(["seed", "0 (D12)", "1 (`paper-repro-v1`)", "1", *seed, why["seed"]])
    return dev_rows


def _section_deviations(doc: Document, ctx: ReportContext) -> None:
    """Each deviation from the printed design reverted alone (``deviations-v1``)."""
    if "deviations-v1" not in ctx.frames:
        return
    doc.heading("Deviations from the printed design, each reverted alone", 3)
    dev_rows = _deviation_rows(ctx)
    df = ctx.frames["deviations-v1"]
    doc.para("Each deviation of `pca-repro` and `pca-search` from Section V's printed values, the configuration with "
             "only that deviation reverted, flown on the 8 runs above (the seed row flies the preset on `paper-v1`, "
             "seed 0): runs flown without it, and whether that changes what flies (base: "
             f"{_flown(df, 'pca-repro')} for pca-repro, {_flown(df, 'pca-search')} for pca-search).")  # fmt: skip
    doc.table(["deviation", "paper", "pca-repro", "pca-search", "without it: pca-repro", "without it: pca-search",
               "measurement"], dev_rows)  # fmt: skip


def _pareto_best(pts: Any, pdf: Any, pb: str) -> str | None:
    """The best point of ``pb`` that flies the whole suite, and what the next points up lose (``None``: no point
    flies it)."""
    from . import directions as dr

    p_b = pts[pts["base"] == pb]
    full = p_b[p_b["flown"] == p_b["runs"]]
    if full.empty:
        return None
    best = full["IAE_h"].idxmin()
    bigger = p_b[(p_b["scale"] > full.loc[best, "scale"]) & (p_b["flown"] < p_b["runs"])]
    txt = (f"{pb}: the lowest IAE_h among the points that fly all {int(full.loc[best, 'runs'])} runs is "
           f"{full.loc[best, 'IAE_h']:.4g} ft s ({best}), {full.loc[best, 'IAE_h'] / PAPER_TABLE_I['PCA']['IAE_h']:.0f}x "
           "the paper's 18.19.")  # fmt: skip
    stops = []
    for nxt in bigger.sort_values("scale").index[:2]:
        f = pdf[(pdf["controller"] == nxt) & ~pdf["ok"].astype(bool)]
        man = f["pattern"].map(lambda p: dr.split_case(p)[1])
        by = f.assign(man=man).groupby("failure_channel").agg(n=("t_end_s", "size"), t=("t_end_s", "median"),
                                                              man=("man", lambda m: ", ".join(sorted(set(m)))))  # fmt: skip
        stops.append(f"{nxt} loses {len(f)} runs: " + "; ".join(
            f"{int(r.n)} leave the {ch} box (median t = {r.t:.3g} s; {r.man})" for ch, r in by.iterrows()))  # fmt: skip
    if stops:
        txt += " The next points up: " + ". ".join(stops) + "."
    return txt


def _section_pareto(doc: Document, ctx: ReportContext) -> None:
    """The altitude loop's gain scaled (``pareto-altitude-v1``): tracking against the smallest box margin."""
    from ..feasibility import check_feasibility
    from ..scenarios.registry import scenario
    from . import directions as dr

    if "pareto-altitude-v1" not in ctx.frames:
        return
    doc.heading("Better tracking at the same safety: the altitude loop's gain", 3)
    pdf = ctx.frames["pareto-altitude-v1"]
    pts = dr.pareto_points(pdf, ctx.campaigns["pareto-altitude-v1"][1])
    chosen = {b: dr.choose_point(pts, b) for b in ("pca-repro", "pca-search")}
    ctx.fig("directions_pareto", dr.plot_pareto(pts, chosen, PAPER_TABLE_I["PCA"]["IAE_h"]),
            "The altitude loop of each preset scaled by s over the manoeuvre suite (10 manoeuvres × 4 fault patterns): "
            "IAE_h and the tail RMS of h̃ on the Section V climb (mean over the patterns that flew it) against the smallest "
            "box margin over the suite; filled: flies all 40 runs; circled: the chosen point")  # fmt: skip
    doc.para("Rule: the chosen point is the lowest IAE_h on the climb among the points that fly all 40 runs with a "
             "smallest box margin at least that of the preset itself (s = 1). "
             + " ".join(f"{b}: {'chosen ' + c if c else 'no point qualifies (the preset does not fly the suite)'}."
                        for b, c in chosen.items()))  # fmt: skip
    man = ctx.frames.get("manoeuvres-v1")
    if man is not None and {"pca-search", "pca-guarded"} <= set(man["controller"]):
        cols = ["ok", "IAE_V", "IAE_h", *[c for c in man.columns if c.startswith("margin_")]]
        a, b = (man[man["controller"] == c].set_index("pattern")[cols].sort_index() for c in ("pca-search", "pca-guarded"))
        same = int((a == b).all(axis=1).sum()) if a.index.equals(b.index) else 0
        doc.para(f"`pca-guarded` on the manoeuvre suite: {same} of {len(a)} runs equal `pca-search`'s to the last digit "
                 "(status, IAE_V, IAE_h and every box margin)"
                 + (", so pca-search's points and its chosen point are pca-guarded's too." if same == len(a) else
                    "; its own points are not swept."))  # fmt: skip
    for pb in ("pca-repro", "pca-search"):
        txt = _pareto_best(pts, pdf, pb)
        if txt is not None:
            doc.para(txt)
    f1 = check_feasibility(scenario("paper-repro-v1"), grid_dt=1.0)
    box = scenario("paper-repro-v1").constraints
    doc.para("What stops a closer approach is the boxes, not the altitude loop: a perfect tracker of the climb "
             f"already needs alpha up to {f1.peak('alpha_deg')[1]:.3f} deg ({box.alpha_deg[1] - f1.peak('alpha_deg')[1]:.3f} "
             f"deg below its {box.alpha_deg[1]:g} deg bound) and gamma from {f1.peak('gamma_deg')[0]:.3f} to "
             f"{f1.peak('gamma_deg')[1]:.3f} deg (box {box.gamma_deg[0]:g} .. {box.gamma_deg[1]:g} deg; "
             "`hfvlab feasibility paper-repro-v1`). A faster altitude loop adds its own transient to what the "
             "manoeuvre needs, on top of the flight-path and angle-of-attack loops' lags, and the first runs it "
             "loses leave the boxes named above.")  # fmt: skip
    doc.table(["controller", "flown", "smallest margin", "IAE_h climb [ft s]", "tail RMS h~ [ft]"],
              [[c, f"{r.flown}/{r.runs}", r.margin, r.IAE_h, r.tail_rms_h] for c, r in pts.iterrows()])  # fmt: skip
    doc.image("directions_pareto.png", *ctx.figs["directions_pareto"])


def _section_baselines(doc: Document, ctx: ReportContext) -> None:
    """The baselines tuned as well as PCA, where each flies, and the price of unknown directions."""
    from ..campaigns.builtin import BASELINES
    from . import directions as dr

    suite = ctx.suite
    if "baselines-v1" not in ctx.frames or suite is None:
        return
    doc.heading("Baselines tuned as well as PCA")
    doc.para("Each compared preset was chosen by `hfvlab search` with the same budget (distinct configurations "
             "evaluated) and the same objective J = 10 x (runs not flown) + (horizon not flown) - (worst margin) + "
             "0.01 x (tail RMS h~ in ft); each on the cases where its assumptions hold: known-direction CUB "
             "(`cub-known`, told the vehicle's signs as flown) on the paper's fault pattern (with its directions known, "
             "every pattern flies the same closed loop, to the last bit), CCB on the unfaulted vehicle and the single "
             "reversals (Remark 3: with a conventional Nussbaum function the proof is open when the s_i differ). "
             "`cub-repro` is `cub-known` with the nominal signs: on the unfaulted vehicle the same controller. "
             "`pca-known` is not searched: it is `pca-search` told the signs. The plans, bases and histories are in "
             "`src/hfvlab/data/searches`.")  # fmt: skip
    doc.table(["preset", "stages", "configurations", "runs per configuration (last stage)", "seeds",
               "best J of the last stage"], bl.budget_rows())  # fmt: skip
    ctx.fig("search_histories", bl.plot_search_histories(),
            "The searches as evidence: J of each configuration in the order evaluated (stages in sequence, numbered; "
            "each stage has its own plan, so J compares within a stage), and the best so far")  # fmt: skip
    doc.image("search_histories.png", *ctx.figs["search_histories"])
    for name in bl.SEARCHED_PRESETS:
        bl.history_csv(name, ctx.out)
    ctrls = ["pca-repro", "pca-search", *BASELINES]  # pca-known, cub-known, cub-repro, ccb-repro
    pats = list(dict.fromkeys(suite["pattern"].map(lambda p: dr.split_case(p)[0])))
    doc.heading("Where each flies: the manoeuvre suite", 3)
    doc.para("Runs flown to the horizon inside every box, out of the 10 manoeuvres of `manoeuvres-v1`, per fault "
             "pattern (`manoeuvres-v1`, `baselines-v1`).")  # fmt: skip
    doc.table(["controller", *pats, "all"], bl.where_flies(suite, ctrls))
    missing = bl.uncovered(suite, "pca-repro")
    doc.para("Known-direction CUB " + ("flies every (pattern, manoeuvre) that `pca-repro` flies." if not missing else
             f"does **not** fly {len(missing)} of the flights `pca-repro` flies: " + ", ".join(missing) + ".")
             + (" It does not fly every one `pca-search` flies either: " + ", ".join(bl.uncovered(suite, "pca-search"))
                + "." if bl.uncovered(suite, "pca-search") else " It also flies every one `pca-search` flies."))  # fmt: skip
    doc.heading("CCB against Remark 3", 3)
    doc.para("Remark 3: with conventional Nussbaum functions, boundedness is unproven when the signs s_i differ, since "
             "two Nussbaum integrals can cancel. The signs each fault pattern presents, and how much of the suite the "
             "tuned CCB flies there:")  # fmt: skip
    rows3 = _remark3_rows(suite)
    doc.table(["pattern", "s_1..s_4 as flown", "all equal", "ccb-repro flies", "pca-repro flies", "pca-search flies"],
              rows3)  # fmt: skip
    by_s4 = {sign: sum(int(r[3].split("/")[0]) for r in rows3 if r[1].split()[3] == sign) for sign in ("+1", "-1")}
    doc.para(f"What separates the patterns CCB flies is s_4, not whether the signs are equal: {by_s4['+1']} flights with "
             f"the elevator reversed (s_4 = +1), {by_s4['-1']} with it not (s_4 = -1). w^2 cos w is even and positive "
             "near omega = +-0.05, so CCB starts with the right elevator sign exactly when s_4 = +1; otherwise its "
             "adaptation must find the direction before Q leaves its box, which on this statically unstable airframe "
             "it cannot (omega_4 overflows), as the paper's own adaptation cannot (above). The cancellation Remark 3 "
             "warns of is not what is measured here.")  # fmt: skip
    doc.heading("The price of unknown directions", 3)
    doc.para("The Section V climb in each fault pattern: each PCA's index and, in brackets, its ratio to "
             "known-direction CUB's on the same flight (only between flights of the whole horizon; a run that ended "
             "early is shown as such).")  # fmt: skip
    doc.table(["pattern", "controller", "flight", *bl.PRICE_KEYS], bl.price_rows(suite, ["pca-repro", "pca-search"]))
    doc.para("Known-direction CUB differs from PCA in structure too (no barrier, no integral terms, constant sigma), so "
             "the ratios above mix what the directions cost with what the structure gives. `pca-known` is `pca-search` "
             "itself told the signs as flown (no Nussbaum function, no sign search; the same gains and initial "
             "magnitudes): against it, the ratio is what finding the directions costs and nothing else.")  # fmt: skip
    doc.table(["pattern", "controller", "flight", *bl.PRICE_KEYS],
              bl.price_rows(suite, ["pca-search"], known="pca-known"))  # fmt: skip


def _section_floor(doc: Document, ctx: ReportContext) -> None:
    """The known-model floor on the manoeuvre suite (``floor-v1``) against the adaptive presets (``manoeuvres-v1``)."""
    from ..campaigns.builtin import MANOEUVRES
    from . import directions as dr

    fl, man = ctx.frames.get("floor-v1"), ctx.frames.get("manoeuvres-v1")
    if fl is None or man is None:
        return

    def by_manoeuvre(df: pd.DataFrame, ctrl: str) -> dict[str, pd.DataFrame]:
        d = df[df["controller"] == ctrl]
        names = d["pattern"].map(lambda p: dr.split_case(p)[1])
        return {n: d[names == n] for n in dict.fromkeys(names)}

    floor = by_manoeuvre(fl, "floor-known")
    presets = {c: by_manoeuvre(man, c) for c in ("pca-guarded", "pca-repro")}
    rows = []
    for name, *_ in MANOEUVRES:
        f = floor.get(name)
        if f is None or f.empty:
            continue
        ok = f[f["ok"]]
        worst = float(ok["IAE_h"].max()) if not ok.empty else math.nan
        row: list[Any] = [name, f"{len(ok)}/{len(f)}", _fmt(worst), _fmt(float(ok["RMSE_h"].max())) if not ok.empty
                          else "-"]  # fmt: skip
        for c in presets:
            g = presets[c].get(name, pd.DataFrame(columns=man.columns))
            gok = g[g["ok"]]
            w = float(gok["IAE_h"].max()) if not gok.empty else math.nan
            row += [f"{len(gok)}/{len(g)}", _fmt(w), f"{w / worst:.3g}x" if math.isfinite(w) and worst > 0 else "-"]
        rows.append(row)
    doc.heading("The floor: what a controller that knows the vehicle reaches (beyond the paper)")
    doc.para("`floor-known` (`hfvlab.floor:FloorKnown`, docs/controllers.md) is told the model, the uncertainty draw, "
             "the disturbances and the directions as flown: the exact inversion of the references on the vehicle as "
             "flown plus LQI feedback. It is not a proposal; it says what tracking this vehicle allows inside these "
             "boxes, so that a gap to the paper's Table I can be put on the controller or on the vehicle. Per manoeuvre "
             "of the suite, over the four fault patterns of `paper-repro-v1` (`floor-v1`, `manoeuvres-v1`): runs "
             "flown inside every box, the largest IAE_h [ft s] of those, and the adaptive presets' against it.")  # fmt: skip
    head = ["manoeuvre", "floor flies", "floor IAE_h", "floor RMSE_h [ft]"]
    for c in presets:
        head += [f"{c} flies", f"{c} IAE_h", "vs floor"]
    doc.table(head, rows)
    sec = floor.get("climb (Section V)")
    if sec is not None and not sec.empty:
        paper = sec[sec["pattern"].str.startswith("Phi- de-")]
        if not paper.empty:
            r = paper.iloc[0]
            doc.para(f"On the Section V climb with both actuators reversed (the paper's case) the floor reaches IAE_h "
                     f"{r['IAE_h']:.3g} ft s, RMSE_h {r['RMSE_h']:.3g} ft, IAE_V {r['IAE_V']:.3g} ft ({r['status']}); "
                     "the paper's PCA row of Table I: 18.19, 0.1049, 0.1958.")  # fmt: skip


def _section_tracking(doc: Document, ctx: ReportContext) -> None:
    """The tracking targets, the suite against the floor, and each tracking mechanism switched off (``tracking-v1``)."""
    from ..campaigns.search import margin_fraction
    from . import tracking as tr

    tracking, floor = ctx.frames.get("tracking-v1"), ctx.frames.get("floor-v1")
    if tracking is None or floor is None:
        return
    plan = ctx.campaigns["tracking-v1"][1]

    def margin(row: dict[str, Any]) -> float:
        return margin_fraction(row, plan)

    doc.heading(f"Tracking: the floor, `{tr.TRACKING}` and its mechanisms (beyond the paper)")
    doc.para(f"`{tr.TRACKING}` is `pca-guarded-v3` with three mechanisms beyond the paper, each a named option "
             "(docs/controllers.md, \"Beyond the paper: tracking mechanisms\"): the reference feed-forward, the "
             "altitude channel's disturbance observer and the reference governor, with gains chosen by `hfvlab "
             "search` (`data/searches/pca-track`). On the paper's case (the Section V climb with both actuators "
             "reversed, `paper-repro-v1`, 400 s), against the paper's PCA row and the floor:")  # fmt: skip
    doc.table(["configuration", "flight", "IAE_h [ft s]", "RMSE_h [ft]", "IAE_V [ft]", "RMS h~ [350, 400] s [ft]"],
              tr.paper_rows(ctx.frames))  # fmt: skip
    ts = tr.targets(tracking, floor)
    if ts:
        items = []
        for t in ts:
            rule = (f"<= {t.bound:.3g} {tr.UNITS[t.index]}, twice the floor's {t.floor:.3g}: the floor itself is above "
                    f"the paper's target {t.target:.3g}" if t.by_floor else f"<= {t.target:.3g} {tr.UNITS[t.index]}")
            items.append(f"{t.index}: {t.value:.3g} {tr.UNITS[t.index]} ({rule}): **{'met' if t.met else 'not met'}**")
        doc.para(f"The targets of `{tr.TRACKING}` on the paper's case (rule: twice the paper's PCA row, 0.1 ft for the "
                 "tail; a target the floor cannot reach is judged against twice the floor's value):")  # fmt: skip
        doc.bullets(items)
    rows, at_floor, total = tr.suite_rows(ctx.frames, margin)
    head = ["manoeuvre"]
    for c in (tr.FLOOR_NAME, tr.TRACKING, "pca-guarded", "pca-repro", "cub-known"):
        head += [f"{c} flies", "IAE_h", "RMSE_h", "margin"] + (["vs floor"] if c == tr.TRACKING else [])
    doc.para(f"Per manoeuvre of the suite, over the four fault patterns: runs flown inside every box, the largest IAE_h "
             "[ft s] and RMSE_h [ft] of those, their smallest distance to a bound [box widths], and the largest ratio "
             f"of `{tr.TRACKING}`'s IAE_h to the floor's on the same fault pattern. `{tr.TRACKING}` is within "
             f"{tr.SUITE_FACTOR:g}x of the floor on **{at_floor} of {total}** runs (`floor-v1`, `tracking-v1`, "
             "`manoeuvres-v1`, `baselines-v1`).")  # fmt: skip
    doc.table(head, rows)
    doc.para(f"Each mechanism of `{tr.TRACKING}` switched off or changed alone (`tracking-v1`): runs of the suite "
             "flown, the paper's case, the smallest margin over the runs that flew, and the median over the suite of "
             f"the IAE_h against `{tr.TRACKING}`'s on the same run.")  # fmt: skip
    doc.table(["configuration", "flown", "IAE_h", "RMSE_h", "IAE_V", "RMS h~ tail", "margin", "IAE_h vs pca-track"],
              tr.ablation_rows(tracking, margin))  # fmt: skip


def _fmt(x: float) -> str:
    return f"{x:.3g}" if math.isfinite(x) else "-"


def _section_checks(doc: Document, ctx: ReportContext) -> None:
    """The searched presets flown again on their last search stage, against the recorded history."""
    checks = ctx.checks
    if not checks:
        return
    doc.heading("Searches re-verified", 3)
    doc.para(", ".join(f"`{c.preset}`" for c in checks) + " were chosen by `hfvlab search` (`src/hfvlab/data/searches`); the "
             "reproduction does not search again: it flies each on its last stage's plan and compares the "
             "objective with the preset's row of the recorded history, the row with the preset's parameters "
             "(verified: the same runs flown and J within 1e-6).")  # fmt: skip
    doc.table(["preset", "stage", "row", "flown (recorded)", "flown (now)", "J (recorded)", "J (now)", "verified"],
              [[c.preset, c.stage, c.rank, f"{c.recorded_flown}/{c.runs}", f"{c.flown}/{c.runs}", c.recorded_J,
                c.J, "yes" if c.verified else "NO"] for c in checks])  # fmt: skip


def _section_robustness(doc: Document, ctx: ReportContext) -> None:
    """Margins to input delay, actuator bandwidth and sensor noise (the committed study, re-verified)."""
    from ..campaigns.builtin import MANOEUVRES
    from ..errors import InputError
    from ..plotting.robustness import plot_margins
    from ..studies import robustness as rb

    try:
        hist, margins, definition = rb.load_study()
    except InputError:
        return
    doc.heading("Robustness to what a real vehicle adds (beyond the paper)")
    doc.para("The paper's plant moves its actuators instantly, measures every state exactly and has no delay. The "
             "scenario options `[actuators] order, omega_rad_s, zeta, de_rate_deg_s, Phi_rate_per_s, delay_s` and "
             "`[sensors] noise, bias, bandwidth_hz, seed, delay_s` add them (docs/simulation.md). Here each controller "
             f"is flown on the manoeuvre suite ({len(MANOEUVRES)} holds, climbs and descents, the Section V climb among "
             "them) on the paper's fault pattern (`paper-repro-v1`: both actuators reversed, its uncertainty draw and "
             "disturbance), and each axis is pushed until a run it flies with the paper's hardware fails: a pure delay "
             "on both inputs; second-order actuators (zeta 0.7) of decreasing natural frequency on both inputs; "
             f"band-limited ({rb.NOISE_BANDWIDTH_HZ:g} Hz) noise of k times a unit level (V {rb.UNIT_NOISE[0]:g} ft/s, "
             f"h {rb.UNIT_NOISE[1]:g} ft, gamma and alpha {rb.UNIT_NOISE[2]:g} deg, Q {rb.UNIT_NOISE[4]:g} deg/s, one "
             "seed per manoeuvre) on the five measured states. Rule: a doubling ladder from the easiest level up to the "
             f"first failing level, then {rb.REFINE} geometric bisection steps; the margin is the last level at which "
             "every run flown with the paper's hardware still flies inside every box (each axis assumed monotone). "
             f"`pi-known` is the known-sign cascaded PI plug-in (`hfvlab.control.pi`) told the directions as flown; "
             "`cub-known` is known-direction CUB; `pca-search` is the extension and `pca-guarded` the recommended "
             "configuration. Study `hfvlab robustness run` (committed in "
             f"`src/hfvlab/data/robustness`, definition {definition.get('hash', '?')}), flights at tolerance "
             f"{rb.TOLERANCE:g}.")  # fmt: skip
    table = rb.margins_table(margins)
    doc.table(list(table.columns), table.values.tolist())
    ctx.fig("robustness", plot_margins(margins, rb.AXES, len(MANOEUVRES)),
            "Robustness margins on the manoeuvre suite, paper's fault pattern: bars from the easiest level to each "
            "controller's margin (harder to the right on every panel), x at the first level where a run it flew "
            "with the paper's hardware fails")  # fmt: skip
    doc.image("robustness.png", *ctx.figs["robustness"])
    combos = hist[hist["phase"] == "combination"]
    if not combos.empty:
        doc.para("The margins together: each controller at half its margin (half the delay and noise, twice the "
                 "natural frequency) on every pair of axes and on all three.")  # fmt: skip
        doc.table(["controller", "levels", "verdict", "first failure"],
                  [[r.controller, r.label, f"all {r.runs} fly" if r.passed else f"fails ({r.flown} flew before it)",
                    r.first_failure if isinstance(r.first_failure, str) else ""] for r in combos.itertuples()])  # fmt: skip
    for who in (rb.PROPOSED, rb.RECOMMENDED):
        for base in (rb.KNOWN_SIGN, "cub-known"):
            if who not in set(margins["controller"]):
                continue
            word, detail = rb.verdict(margins, who, base)
            doc.para(f"**Verdict: `{who}` is {word} than `{base}`** ({detail}). Rule: per axis, margins within one "
                     "bisection step are equal; more fragile if smaller on some axis and larger on none, more robust "
                     "symmetrically, mixed otherwise.")  # fmt: skip
    if rb.RECOMMENDED in set(margins["controller"]):
        met, detail = rb.target(margins)
        doc.para(f"**Target for the recommended configuration: {'met' if met else 'not met'}** (at least half of "
                 f"`{rb.KNOWN_SIGN}`'s margin on every axis: {detail}).")  # fmt: skip
    ver = ctx.robustness
    if ver is not None and not ver.empty:
        bracket = all(str(t).endswith("/1") for t in ver["margin flies"] if t)
        at = ("the manoeuvre that fails at the first failure (with none recorded, a seeded one of its runs): it must "
              "fly; `hfvlab reproduce --full` flies every run there" if bracket else "every run: each must fly")
        doc.para(f"Re-verified now, each margin's bracket flown again: at the margin {at}; at the first failure, the "
                 "recorded failing run: it must fail.")  # fmt: skip
        doc.table(["controller", "axis", "margin flies", "failure fails", "verified"],
                  [[r["controller"], r["axis"], r["margin flies"] or "no margin (fails at the easiest level)",
                    r["failure fails"], "yes" if r["verified"] else "NO"] for _, r in ver.iterrows()])  # fmt: skip


def _section_what_ran(doc: Document, ctx: ReportContext) -> None:
    """What ran: version, model, trim, timings, and where the tables of the single runs and campaigns are."""
    results, specs, timings = ctx.results, ctx.specs, ctx.timings
    doc.heading("What ran")
    first = results["printed/pca"].meta
    doc.bullets([
        f"package version {__version__}; parameter set `{first['parameter_set']}` (the `flexible` set: the `rigid` "
        "control-design coefficients plus three bending modes with illustrative couplings, docs/model.md); "
        f"full nonlinear model; integrator `{first.get('method', 'rk4')}`, horizon {first['horizon_s']:g} s",
        f"initial trim of the unperturbed set at (7700 ft/s, 88000 ft): alpha = {first['initial_trim']['alpha_deg']:.4f} "
        "deg (paper: 1.6325 deg, from its own coefficient set; D6)",
        f"{len(specs)} runs ({ctx.cached} from the cache) in {timings['runs_s']:.1f} s; campaigns in "
        f"{timings['campaigns_s']:.1f} s ({int(timings.get('flights_copied', 0))} flights that two plans share flown "
        "once and copied)",
        *([str(timings["record_note"])] if timings.get("record_note") else []),
        f"every single run, its scenario, controller and how it ended: [the appendix]({APPENDIX}.md#every-single-run); "
        f"every campaign, what it flew and its success per pattern: [the appendix]({APPENDIX}.md#every-campaign)",
    ])  # fmt: skip


def _appendix_intro(doc: Document, ctx: ReportContext) -> None:
    """What the appendix holds, a link back to the report, and its contents."""
    doc.para("The tables behind [the report](report.md) that a reader looks up rather than reads: every single run "
             "of the reproduction and every campaign, in the order flown.")  # fmt: skip
    doc.contents(2)


def _appendix_runs(doc: Document, ctx: ReportContext) -> None:
    """Every single run: its scenario, controller and how it ended."""
    results = ctx.results
    doc.heading("Every single run")
    doc.table(["run", "scenario", "controller", "status", "flown [s]", "wall [s]", "failure"],
              [[s.key, s.scenario.id, s.controller.name, results[s.key].status.name, results[s.key].t_end_s,
                results[s.key].meta.get("wall_time_s", math.nan),
                _msg(results[s.key])[:110]] for s in ctx.specs])  # fmt: skip


def _section_table1(doc: Document, ctx: ReportContext) -> None:
    """Table I, ours and the paper's, as written to ``table1.csv``."""
    import csv as _csv

    doc.heading("Table I: ours and the paper's")
    doc.para("Indices over the time each run flew (D22); a run that failed early is not comparable with the "
             "paper's 400 s values. The paper's Table I is itself inconsistent (D21: CUB, said to diverge, has the "
             "lowest velocity IAE).")  # fmt: skip
    with ctx.paths["table1.csv"].open() as fh:
        t1 = list(_csv.DictReader(fh))
    doc.table(["source", "configuration", "controller", "status", "flown [s]", *METRIC_KEYS],
              [[r["source"], r["configuration"], r["controller"], r["status"], _num(r["t_end_s"]),
                *[_num(r[k]) for k in METRIC_KEYS]] for r in t1])  # fmt: skip


def _section_figures(doc: Document, ctx: ReportContext) -> None:
    """Every figure not already shown in its own section, in the order drawn."""
    doc.heading("Figures")
    for name, (b64, caption) in ctx.figs.items():
        if not name.startswith(("directions_", "search_", "robustness")):  # those are shown in their sections
            doc.image(f"{name}.png", b64, caption)


def _section_numerics(doc: Document, ctx: ReportContext) -> None:
    """The indices with half the step, and the tracking error with and without the disturbances."""
    results, S = ctx.results, ctx.S
    doc.heading("Numerics and the undisturbed flight")
    a, b = results["repro/pca"], results["repro/pca-dt-half"]
    num_rows = []
    for k in METRIC_KEYS:
        x, y = a.metrics[k], b.metrics[k]
        num_rows.append([k, x, y, (y - x) / x * 100 if x else math.nan])
    doc.para(f"pca-repro on paper-repro-v1 as run ({a.meta.get('method', 'rk4')}) and with dt = 5e-4 s (D8): tracking "
             "indices should agree within 1 %; rate indices depend on the step once robust terms chatter.")  # fmt: skip
    doc.table(["index", "as run", "dt = 5e-4 s", "difference [%]"], num_rows)
    for key in ("repro", "extension"):
        u, d = S[f"{key}/pca-undisturbed"], S[f"{key}/pca"]
        doc.para(f"Without the disturbances of D13 ({u.label}, {u.status}): RMS V~ {u.tail_early['V']:.3g} -> "
                 f"{u.tail_late['V']:.3g} ft/s, RMS h~ {u.tail_early['h']:.3g} -> {u.tail_late['h']:.3g} ft (middle vs "
                 f"last eighth). With them ({d.label}): RMS V~ {d.tail_early['V']:.3g} -> {d.tail_late['V']:.3g} ft/s, "
                 f"RMS h~ {d.tail_early['h']:.3g} -> {d.tail_late['h']:.3g} ft.")  # fmt: skip


def _record_name(store: Any) -> str:
    return f"data/record/{store.path.name}"


def _campaign(doc: Document, pid: str, conf: str, plan: Any, store: Any, df: pd.DataFrame) -> None:
    """One campaign: what it flew and, for the small ones, its success per pattern (on the feasible samples)."""
    doc.heading(f"{pid} ({conf})", 3)
    where = (f"full report: `hfvlab campaign report {store.root}`" if store.root is not None else
             f"the committed table `{_record_name(store)}`, re-verified this run by flying {store.record.rows} of its "
             f"rows again (samples {', '.join(map(str, store.record.samples))}; `hfvlab reproduce --full` flies it "
             "whole)")  # fmt: skip
    doc.para(f"{plan.description}. {df['sample'].nunique()} samples, {len(df)} runs; success rate [%] "
             f"(flew the horizon inside every box); {where}.")  # fmt: skip
    if len(plan.names) > 4:
        return  # the ablations and the sweep: their tables are above
    tables = summary_tables(df, list(plan.names))
    if "success" in tables:
        doc.dataframe(tables["success"])
    if "feasible" not in df.columns:
        return
    feas = df.drop_duplicates("sample")["feasible"].astype(bool)
    sub = df[df["feasible"].astype(bool)]
    if feas.all():
        doc.para("Every sample can be flown inside the boxes by a perfect tracker (plant inversion): the table "
                 "above is the success on the feasible samples.")  # fmt: skip
        return
    doc.para(f"{int((~feas).sum())} of {len(feas)} samples cannot be flown inside the boxes even by a perfect "
             "tracker (plant inversion); " + ("success on the feasible samples only:" if not sub.empty else
                                              "no sample is left to fly."))  # fmt: skip
    if not sub.empty:
        t = sub.pivot_table(index="pattern", columns="controller", values="ok", aggfunc="mean") * 100
        doc.dataframe(t.reindex(columns=[c for c in plan.names if c in t.columns]).round(1))


def _section_campaigns(doc: Document, ctx: ReportContext) -> None:
    """Every campaign flown, in the order flown (in the appendix)."""
    doc.heading("Every campaign")
    for pid, (conf, plan, store) in ctx.campaigns.items():
        _campaign(doc, pid, conf, plan, store, ctx.frames[pid])


def _section_differences(doc: Document, ctx: ReportContext) -> None:
    """The largest differences from the paper."""
    doc.heading("Largest differences from the paper")
    doc.bullets(_differences(ctx.results, ctx.S))


SECTIONS = (_section_summary, _section_verdicts, _section_table1, _section_differences, _section_directions,
            _section_held_out, _section_ablation, _section_elevator, _section_deviations, _section_pareto, _section_baselines,
            _section_floor, _section_tracking, _section_checks, _section_robustness, _section_figures,
            _section_numerics, _section_what_ran)  # fmt: skip
"""The sections of ``report.md``, in order: the summary and the verdicts first, the measurements behind them after."""
APPENDIX_SECTIONS = (_appendix_intro, _appendix_runs, _section_campaigns)
"""The sections of the appendix (``report-appendix.md``)."""


def _long_without(df: Any, base: str) -> str:
    """The 1000 s flights of ``base`` with and without its sigma floor: flown per variant and how the others end."""
    from .directions import split_case

    variant = df["pattern"].map(lambda p: split_case(p)[1])
    out = []
    for v in ("disturbed", "undisturbed"):
        with_, without = (df[(df["controller"] == c) & (variant == v)] for c in (base, f"{base} without sigma floor"))
        bad = without[~without["ok"].astype(bool)]
        ends = ", ".join(f"{n} {st}" for st, n in bad["status"].value_counts().sort_index().items())
        how = "" if bad.empty else f", the others end {ends} (median {bad['t_end_s'].median():.0f} s)"
        out.append(f"{v} {int(without['ok'].sum())}/{len(without)} without, "
                   f"{int(with_['ok'].sum())}/{len(with_)} with{how}")  # fmt: skip
    return "; ".join(out)


def _remark3_rows(suite: Any) -> list[list[Any]]:
    """Per fault pattern: the control directions as flown, and the suite flown by CCB and the PCA presets."""
    from ..scenarios.registry import scenario
    from ..sim.setup import scenario_parts
    from . import directions as dr

    pat = suite["pattern"].map(lambda p: dr.split_case(p)[0])
    rows = []
    for p in dict.fromkeys(pat):
        sc = scenario("paper-repro-v1")
        sc = sc.replace(faults=sc.faults.__class__(Phi_reversed=p.startswith("Phi-"), de_reversed="de-" in p,
                                                   t_s=sc.faults.t_s))  # fmt: skip
        s = scenario_parts(sc).context.true_signs or ()
        cells = []
        for c in ("ccb-repro", "pca-repro", "pca-search"):
            g = suite[(suite["controller"] == c) & (pat == p)]
            cells.append(f"{int(g['ok'].sum())}/{len(g)}")
        rows.append([p, " ".join(f"{v:+d}" for v in s), "yes" if len(set(s)) == 1 else "no", *cells])
    return rows


def _unfaulted(df: Any, controller: str) -> RunSummary | None:
    """``controller``'s run on the unfaulted vehicle (pattern ``Phi+ de+``) of a four-pattern campaign."""
    if df is None:
        return None
    r = df[(df["controller"] == controller) & df["pattern"].str.startswith("Phi+ de+")]
    if r.empty:
        return None
    row = r.iloc[0]
    return RunSummary(f"{controller} (unfaulted)", str(row["status"]), float(row["t_end_s"]),
                      float(row["t_end_s"] / row["flown_fraction"]) if row["flown_fraction"] > 0 else math.inf,
                      str(row.get("failure_message", "") or ""))  # fmt: skip


def _grid_without(grid: Any, without: Any, base: str) -> str:
    """Runs of the all-equal omega(0) grid flown by ``base`` with (``omega-grid-v1``) and without its Nussbaum
    magnitudes (``omega-grid-magnitude-v1``)."""
    from .directions import split_case

    equal = grid[(grid["controller"] == base) & grid["pattern"].map(lambda p: split_case(p)[1].startswith("all"))]
    off = without[without["controller"] == f"{base} without nussbaum magnitude"]
    return f"{int(off['ok'].sum())}/{len(off)} without, {int(equal['ok'].sum())}/{len(equal)} with"


def _value(cfg: Any, keys: tuple[str, ...]) -> str:
    vals = []
    for k in keys:
        v = cfg.value(k)
        if v is None:
            vals.append("off")
            continue
        vals.append(", ".join(f"{x:.3g}" for x in v) if isinstance(v, tuple) and not isinstance(v[0], int)
                    else str(list(v)) if isinstance(v, tuple) else f"{v:.3g}" if isinstance(v, float) else str(v))  # fmt: skip
    return "; ".join(vals) if len(set(vals)) > 1 else vals[0]


def _zero_distance(i: int, w0: float) -> float:
    """Distance from w0 to the nearest sign change of N_i of (15) (to 1e-5; N_i(0) = 0, so at most |w0|)."""
    from ..control.blocks.nussbaum import proposed

    d = np.arange(1, round(abs(w0) / 1e-5) + 1) * 1e-5  # a sign change farther than |w0| cannot be nearer than 0
    n = np.vectorize(lambda w: proposed(i, w))
    s0 = np.sign(proposed(i, w0))
    out = abs(w0)
    for sign in (1.0, -1.0):
        k = np.nonzero(np.sign(n(w0 + sign * d)) != s0)[0]
        if k.size:
            out = min(out, float(d[k[0]]))
    return out


def _channel(res: SimulationResult) -> str:
    return res.failure.channel if res.failure is not None and res.failure.channel else ""


def _flown(df: Any, controller: str) -> str:
    sub = df[df["controller"] == controller]
    return f"{int(sub['ok'].astype(bool).sum())}/{len(sub)}"


def _num(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _msg(res: SimulationResult) -> str:
    return res.failure.message if res.failure is not None else ""


def _differences(results: dict[str, SimulationResult], S: dict[str, RunSummary]) -> list[str]:
    from ..feasibility import check_feasibility
    from ..scenarios.registry import scenario

    peak0 = check_feasibility(scenario("paper-v1"), grid_dt=1.0).peak("alpha_deg")[1]
    p = results["printed/pca"]
    out = [
        f"As printed, PCA does not fly Section V: {p.failure.message if p.failure else p.status.name}. Causes "
        f"(measured): the scenario is infeasible for a perfect tracker with seed 0 (alpha needed {peak0:.3f} deg > 2.2 "
        "deg), "
        "the as-printed filter start puts Q_c(0) outside the Q box, and the printed gains invert the cascade's "
        "time-scale separation (docs/reproduction.md).",
    ]
    for key, label in (("repro/pca", "the reproduction (pca-repro)"), ("extension/pca", "the extension (pca-search)")):
        r = results[key]
        if not r.ok:
            out.append(f"{label} does not fly the paper's case: {_msg(r)}.")
            continue
        ratio = r.metrics["IAE_h"] / PAPER_TABLE_I["PCA"]["IAE_h"]
        out.append(
            f"Altitude tracking of {label} is much worse than the paper's: IAE_h = {r.metrics['IAE_h']:.4g} ft s vs "
            f"18.19 ({ratio:.0f}x), dominated by the slow altitude loop lagging during the climb (peak |h~| "
            f"{np.nanmax(np.abs(r['e_h'])):.3g} ft); the slow loop is what keeps alpha and gamma inside their boxes "
            "(the altitude-gain sweep shows the trade)."
        )
    out.append(
        "The paper's mechanism does not find the elevator's direction: with the elevator's sign against N_4(omega_4(0)), "
        "Q leaves its box within about 0.05 s, before the adaptation (15) can move omega_4 to the other lobe; the "
        "fastest adaptation that does not upset the right-sign case moves omega_4 by far less than the distance to "
        "the next zero of N_4 in that time (docs/reproduction.md). Only the supervisory sign search, an extension "
        "beyond the paper, flies both elevator directions."
    )
    c = results["printed/ccb"]
    out.append(
        f"CCB does not stay bounded: {c.failure.message if c.failure else c.status.name} (the paper shows bounded "
        "CCB tracking over 400 s); with the reproduction's non-Nussbaum deviations it still fails "
        f"({results['repro/ccb'].failure.message if results['repro/ccb'].failure else results['repro/ccb'].status.name})."
    )
    u = S["repro/pca"]
    out.append(
        f"Zero-error tracking under the disturbances is not shown: the last-eighth RMS of h~ is {u.tail_late['h']:.3g} ft "
        "with the D13 disturbances (exact rejection needs robust sign terms large enough to upset the cascade)."
    )
    return out
