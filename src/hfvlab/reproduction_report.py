"""Figures, Table I and the report of ``hfvlab reproduce`` (see :mod:`hfvlab.reproduce`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .campaigns.report import summary_tables
from .control.presets import REPRO_DEVIATIONS
from .document import Document
from .metrics import METRIC_KEYS
from .report import (
    PAPER_TABLE_I,
    RunSummary,
    Verdict,
    summarize,
    verdict_bounded,
    verdict_constraints,
    verdict_cub_fails,
    verdict_effort,
    verdict_fig7,
    verdict_signs,
    verdict_zero_error,
    write_table1,
)
from .sim.result import SimulationResult

__all__ = ["write_reproduction", "DEVIATION_TABLE"]

# deviation -> (the paper's value, ours)
DEVIATION_TABLE: dict[str, tuple[str, str]] = {
    "seed": ("seed 0 (D12; the paper prints none)", "seed 1 (`paper-repro-v1`)"),
    "start": ("not printed; filters at their commands (D23)", "bumpless start"),
    "kappa_gamma": ("2", "40"),
    "kappa_h, l_h": ("1.5, 2", "0.3, 0.02"),
    "tau": ("0.5 s (on the proof's bound tau < 2/l^2)", "0.05 s"),
    "l_Q": ("2", "200"),
    "rho": ("0.5 each", "1e-3 (V), 1e-6 (h), 1e-4 (gamma, alpha), 1e-3 (Q)"),
    "Gamma": ("5 I", "1e-3 I"),
}


def _deviation_evidence(results: dict[str, SimulationResult]) -> dict[str, str]:
    """The measurement behind each deviation, computed from the runs of the reproduction."""
    from .feasibility import check_feasibility
    from .plant import Plant, design_gains
    from .scenarios.registry import scenario

    deg = 180.0 / math.pi
    ev: dict[str, str] = {}
    printed = results["printed/pca"]
    f0 = check_feasibility(scenario("paper-v1"), grid_dt=1.0)
    f1 = check_feasibility(scenario("paper-repro-v1"), grid_dt=1.0)
    ev["seed"] = (f"with seed 0 a perfect tracker needs alpha = {f0.alpha_trim_start_deg:.3f} deg merely to trim and "
                  f"{f0.peak('alpha_deg')[1]:.3f} deg during the climb, above the 2.2 deg bound (`hfvlab feasibility "
                  f"paper-v1`); seed 1 is the first seed whose draw is feasible (peak {f1.peak('alpha_deg')[1]:.3f} deg)")  # fmt: skip
    Qc0 = printed["Q_c"][0] * deg
    ev["start"] = (f"as printed, Q_c(0) = {Qc0:.3g} deg/s and alpha_c(0) = {printed['alpha_c'][0] * deg:.3g} deg, outside "
                   "their boxes: Theorem 1's feasibility condition (|Q_c| inside the Q box) fails at t = 0")  # fmt: skip
    from .plant import load_parameters, trim

    params = load_parameters("flexible")
    r = trim(params, 7700.0, 88000.0)
    g2 = float(design_gains(r.x, Plant(params).pack())[0][1])
    ev["kappa_gamma"] = (f"dgamma'/dalpha = g_2 = {g2:.4f} 1/s at the initial trim, so kappa_gamma = 2 gives a flight-path "
                         f"loop of about {2 * g2:.3f} 1/s, {1.5 / (2 * g2):.0f}x slower than the altitude loop "
                         f"(kappa_h = 1.5 1/s) that commands it; kappa_gamma = 40 gives {40 * g2:.2f} 1/s")  # fmt: skip
    ev["kappa_h, l_h"] = (f"the altitude loop must be slower than the flight-path loop it drives ({40 * g2:.2f} 1/s with "
                          "kappa_gamma = 40): kappa_h = 0.3 1/s, with a weak integral")  # fmt: skip
    w = results.get("ablation/without tau")
    if w is not None and w.t.size > 1:
        lag = float(np.nanmax(np.abs(w["alpha_c"] - w["alpha_cmd"]))) * deg
        ev["tau"] = f"with tau = 0.5 s the filter output alpha_c lags alpha_cmd by up to {lag:.3g} deg (ablation run)"
    w = results.get("ablation/without l_Q")
    if w is not None and w.t.size > 1:
        n4 = w["N4"]
        flips = np.nonzero(np.diff(np.sign(n4[np.isfinite(n4)])))[0]
        when = f"N_4 first changes sign at t = {w.t[flips[0]]:.3g} s" if flips.size else "N_4 keeps its sign"
        ev["l_Q"] = (f"Nussbaum drift: with l_Q = 2, omega_4 moves from {w['omega4'][0]:.3g} to {w['omega4'][-2]:.3g} while "
                     f"delta_d carries the trim elevator; {when} (ablation run)")  # fmt: skip
    for key, name, what in (("rho", "Psi_h", "Psi^_h"), ("Gamma", None, "||W^_h||")):
        w = results.get(f"ablation/without {key}")
        if w is None or w.t.size < 2:
            continue
        k = slice(0, -1)
        est = float(np.nanmax(w[name][k] if name else w.W_norm("h")[k]))
        gmax = float(np.nanmax(w["gamma_cmd"][k])) * deg
        amax = float(np.nanmax(w["alpha_cmd"][k])) * deg
        ev[key] = (f"with the printed value the altitude channel's {what} (driven by h~ in ft) grows to {est:.3g} within "
                   f"{w.t_end_s:.2g} s; gamma_cmd reaches {gmax:.3g} deg and alpha_cmd {amax:.3g} deg, above the 2.2 deg "
                   "bound (ablation run)")  # fmt: skip
    return ev


CLAIMS = (
    ("zero", "Zero-error tracking: V~, h~ -> 0 (Theorem 1 (1), Fig. 4)"),
    ("box", "Constraints never violated (Theorem 1 (3), Fig. 5 a-c)"),
    ("bounded", "All closed-loop signals bounded (Theorem 1 (2), Fig. 5 f-j)"),
    ("cub", "CUB fails under the unknown (reversed) directions, PCA does not (Fig. 4 c)"),
    ("effort", "PCA needs less control effort than CCB (Fig. 6, Table I)"),
    ("fig7", "Robust to omega_i(0) = -0.05 and +0.05 (Fig. 7)"),
    ("signs", "Handles every pattern of the four unknown directions (Theorem 1, Remark 3)"),
)


def write_reproduction(
    out: Path,
    specs: list[Any],
    results: dict[str, SimulationResult],
    campaigns: dict[str, Any],
    timings: dict[str, float],
    cached: int,
    horizon: float | None,
) -> dict[str, Path]:
    """Write the figures, Table I and ``report.md``/``report.html`` of a reproduction into ``out``.

    Parameters
    ----------
    out : Path
        Output folder.
    specs : list of RunSpec
        The runs of :func:`hfvlab.reproduce.reproduction_runs`.
    results : dict of str to SimulationResult
        Result of every run, by ``RunSpec.key``.
    campaigns : dict
        Plan id -> (configuration, CampaignPlan, CampaignStore).
    timings : dict of str to float
        ``runs_s`` and ``campaigns_s`` [s] (quoted in the report).
    cached : int
        Number of runs taken from the cache.
    horizon : float, optional
        The shortened horizon [s], if any (the report says so).

    Returns
    -------
    dict of str to Path
        ``fig4`` ... ``failures`` (PNG paths), ``table1.csv``, ``table1.md``, ``report.md``, ``report.html``.
    """
    from .plotting.figures import plot_failures, plot_indices, plot_nussbaum_cases, plot_states, plot_tracking
    from .plotting.style import close, png_base64, save

    paths: dict[str, Path] = {}
    figs: dict[str, tuple[Any, str]] = {}
    main = {
        "printed": {n: results[f"printed/{n}"] for n in ("pca", "ccb", "cub")},
        "repro": {f"{n}-repro": results[f"repro/{n}"] for n in ("pca", "ccb", "cub")},
    }

    def fig(name: str, f: Any, caption: str) -> None:
        save(f, out / name)
        figs[name] = (png_base64(f), caption)
        paths[name] = out / f"{name}.png"
        close(f)

    # ---- figures --------------------------------------------------------------------------------------
    fig("fig4", plot_tracking(main["repro"]),
        "Fig. 4 (reproduction configuration): V and h with their references, applied Phi and de; x marks the end of "
        "a run that failed")  # fmt: skip
    longest = max(r.t_end_s for r in main["printed"].values())
    fig("fig4_as_printed", plot_tracking(main["printed"]),
        f"Fig. 4 as printed: the longest flight ends at {longest:.3g} s")  # fmt: skip
    fig("fig5", plot_states(main["repro"], adaptive="pca-repro"),
        "Fig. 5 (reproduction configuration): gamma, alpha, Q with their bounds, eta_1, eta_2; omega_i, N_i, Psi^, "
        "||W^||, Upsilon^ of pca-repro")  # fmt: skip
    fig("fig5_as_printed", plot_states(main["printed"], adaptive="pca"), "Fig. 5 as printed")
    ours = {n: dict(r.metrics) for n, r in main["repro"].items()}
    ours.update({n: dict(r.metrics) for n, r in main["printed"].items()})
    fig("fig6", plot_indices(ours, PAPER_TABLE_I, title="Table I indices: reproduction (-repro), as printed, and "
                                                          "the paper (hatched); each over the time the run flew"),
        "Fig. 6: the Table I indices as grouped bars (log scale)")  # fmt: skip
    fig("fig7", plot_nussbaum_cases(results["repro/case1"], results["repro/case2"],
                                    title="Fig. 7, reproduction configuration (pca-repro on paper-repro-case1/2-v1)"),
        "Fig. 7 (reproduction configuration): omega_i and N_i for omega_i(0) = -0.05 (Case 1) and +0.05 (Case 2)")  # fmt: skip
    fig("fig7_as_printed", plot_nussbaum_cases(results["printed/case1"], results["printed/case2"],
                                               title="Fig. 7 as printed (pca on paper-case1/2-v1)"),
        "Fig. 7 as printed")  # fmt: skip
    fails = {f"{k} on {results[k].meta['scenario_id']}": results[k] for k in
             ("printed/pca", "printed/ccb", "printed/cub", "printed/case1", "repro/ccb", "repro/cub", "repro/case1")}  # fmt: skip
    fig("failures", plot_failures(fails),
        "Failures: each state normalised by its box, (x - lo)/(hi - lo) (inside = grey band); the state that ended "
        "the run is thick")  # fmt: skip

    # ---- Table I ---------------------------------------------------------------------------------------
    rows = []
    for conf, label in (("printed", "as printed"), ("repro", "reproduction")):
        for name in ("ccb", "cub", "pca"):
            key = name if conf == "printed" else f"{name}-repro"
            r = main[conf][key]
            rows.append({"configuration": label, "controller": key,
                         "status": r.status.name, "t_end_s": r.t_end_s, **r.metrics})  # fmt: skip
    csv_path, md_path = write_table1(rows, out)
    paths["table1.csv"], paths["table1.md"] = csv_path, md_path

    # ---- verdicts -----------------------------------------------------------------------------------------
    S = {k: summarize(k, r) for k, r in results.items()}
    signs: dict[str, Any] = {}
    for pid, (conf, plan, store) in campaigns.items():
        if pid.startswith("signs-design"):
            df = store.load()
            t = summary_tables(df, list(plan.names)).get("success")
            feas = dict(df.drop_duplicates("sample").set_index("pattern")["feasible"]) if "feasible" in df else None
            signs[conf] = ({c: dict(t[c]) for c in t.columns} if t is not None else {}, feas)
    verdicts: dict[str, dict[str, Verdict]] = {}
    for conf, pref, pca, ccb in (("as printed", "printed", "pca", "ccb"), ("reproduction", "repro", "pca-repro",
                                                                               "ccb-repro")):  # fmt: skip
        p, c, u = S[f"{pref}/pca"], S[f"{pref}/ccb"], S[f"{pref}/cub"]
        und = S.get("repro/pca-undisturbed") if pref == "repro" else None
        verdicts[conf] = {
            "zero": verdict_zero_error(p, und),
            "box": verdict_constraints(p),
            "bounded": verdict_bounded(p),
            "cub": verdict_cub_fails(u, p),
            "effort": verdict_effort(p, c),
            "fig7": verdict_fig7(S[f"{pref}/case1"], S[f"{pref}/case2"]),
            "signs": verdict_signs(signs.get(conf, ({}, None))[0], pca, ccb, signs.get(conf, ({}, None))[1]),
        }

    # ---- document --------------------------------------------------------------------------------------
    doc = Document("Reproduction of Lv, De Schutter, Wang, Shen: fuzzy adaptive zero-error-constrained tracking "
                   "control for HFVs with multiple unknown control directions")  # fmt: skip
    if horizon is not None:
        doc.para(f"**Shortened run**: every flight and campaign was cut to {horizon:g} s (`--horizon`); the verdicts "
                 "below speak of these shortened flights, not of the paper's 400 s.")  # fmt: skip
    doc.para(
        "Two configurations are reported (D24): **as printed** (scenario `paper-v1`, presets `pca`, `ccb`, `cub`, "
        "exactly as Section V and docs/decisions.md state) and **reproduction** (scenario `paper-repro-v1`, presets "
        "`pca-repro`, `ccb-repro`, `cub-repro`): the smallest documented set of deviations found under which the "
        "paper's claims can be tested on this vehicle. CCB and CUB are stand-ins for the paper's references [43] and "
        "[17], which are not available."
    )
    doc.heading("Verdicts")
    doc.table(["claim", "as printed", "reproduction"],
              [[text, verdicts["as printed"][key].level, verdicts["reproduction"][key].level] for key, text in CLAIMS])  # fmt: skip
    doc.heading("Evidence", 3)
    items = []
    for key, text in CLAIMS:
        for conf in ("as printed", "reproduction"):
            items.append(f"{text} - {conf}: **{verdicts[conf][key].level}**. {verdicts[conf][key].evidence}")
    doc.bullets(items)

    doc.heading("What ran")
    first = results["printed/pca"].meta
    doc.bullets([
        f"package version {__version__}; parameter set `{first['parameter_set']}` (the `flexible` set: the `rigid` "
        "control-design coefficients plus three bending modes with illustrative couplings, docs/model.md); "
        f"full nonlinear model; fixed-step RK4, dt = {first['dt_s']:g} s, horizon {first['horizon_s']:g} s",
        f"initial trim of the unperturbed set at (7700 ft/s, 88000 ft): alpha = {first['initial_trim']['alpha_deg']:.4f} "
        "deg (paper: 1.6325 deg, from its own coefficient set; D6)",
        f"{len(specs)} runs ({cached} from the cache) in {timings['runs_s']:.1f} s; campaigns in "
        f"{timings['campaigns_s']:.1f} s",
    ])  # fmt: skip
    doc.table(["run", "scenario", "controller", "status", "flown [s]", "wall [s]", "failure"],
              [[s.key, s.scenario.id, s.controller.name, results[s.key].status.name, results[s.key].t_end_s,
                results[s.key].meta.get("wall_time_s", math.nan),
                _msg(results[s.key])[:110]] for s in specs])  # fmt: skip

    doc.heading("Deviations of the reproduction configuration")
    doc.para("Each deviation from Section V, the measurement that justifies it, and what happens without it (the "
             "reproduction configuration with only that deviation reverted, flown on `paper-repro-v1`; the seed row "
             "flies `pca-repro` on `paper-v1`). Options D24 allows but the reproduction does not need: a floor on "
             "sigma(t), a jerk-limited altitude command, Nussbaum adaptation gains gamma_i != 1.")  # fmt: skip
    dev_rows = []
    evidence = _deviation_evidence(results)
    for name, (paper, ours_v) in DEVIATION_TABLE.items():
        why = evidence.get(name, "-")
        key = f"ablation/without {name}"
        ab = results.get(key)
        without = "-" if ab is None else (f"{ab.status.name}: {_msg(ab)}" if ab.failure else
                                           f"{ab.status.name}: flies {ab.t_end_s:.4g} s")  # fmt: skip
        dev_rows.append([name, paper, ours_v, why, without[:140]])
    doc.table(["deviation", "paper", "ours", "why (measurement)", "without it"], dev_rows)
    assert set(DEVIATION_TABLE) - {"seed"} == set(REPRO_DEVIATIONS)

    doc.heading("Table I: ours and the paper's")
    doc.para("Indices over the time each run flew (D22); a run that failed early is not comparable with the "
             "paper's 400 s values. The paper's Table I is itself inconsistent (D21: CUB, said to diverge, has the "
             "lowest velocity IAE).")  # fmt: skip
    import csv as _csv

    with csv_path.open() as fh:
        t1 = list(_csv.DictReader(fh))
    doc.table(["source", "configuration", "controller", "status", "flown [s]", *METRIC_KEYS],
              [[r["source"], r["configuration"], r["controller"], r["status"], _num(r["t_end_s"]),
                *[_num(r[k]) for k in METRIC_KEYS]] for r in t1])  # fmt: skip

    doc.heading("Figures")
    for name, (b64, caption) in figs.items():
        doc.image(f"{name}.png", b64, caption)

    doc.heading("Numerics and the undisturbed flight")
    a, b = results["repro/pca"], results["repro/pca-dt-half"]
    num_rows = []
    for k in METRIC_KEYS:
        x, y = a.metrics[k], b.metrics[k]
        num_rows.append([k, x, y, (y - x) / x * 100 if x else math.nan])
    doc.para("pca-repro on paper-repro-v1 at dt = 1e-3 s and 5e-4 s (D8): tracking indices should agree within "
             "1 %; rate indices depend on dt once robust terms chatter.")  # fmt: skip
    doc.table(["index", "dt = 1e-3 s", "dt = 5e-4 s", "difference [%]"], num_rows)
    u = S["repro/pca-undisturbed"]
    doc.para(f"Without the disturbances of D13 ({u.label}, {u.status}): RMS V~ {u.tail_early['V']:.3g} -> "
             f"{u.tail_late['V']:.3g} ft/s, RMS h~ {u.tail_early['h']:.3g} -> {u.tail_late['h']:.3g} ft (middle vs "
             f"last eighth). With them (repro/pca): RMS V~ {S['repro/pca'].tail_early['V']:.3g} -> "
             f"{S['repro/pca'].tail_late['V']:.3g} ft/s, RMS h~ {S['repro/pca'].tail_early['h']:.3g} -> "
             f"{S['repro/pca'].tail_late['h']:.3g} ft.")  # fmt: skip

    doc.heading("Campaigns")
    for pid, (conf, plan, store) in campaigns.items():
        df = store.load()
        tables = summary_tables(df, list(plan.names))
        doc.heading(f"{pid} ({conf})", 3)
        doc.para(f"{plan.description}. {df['sample'].nunique()} samples, {len(df)} runs; success rate [%] "
                 f"(flew the horizon inside every box); full report: `hfvlab campaign report {store.root}`.")  # fmt: skip
        if "success" in tables:
            doc.dataframe(tables["success"])
        if "feasible" in df.columns:
            feas = df.drop_duplicates("sample")["feasible"].astype(bool)
            doc.para(f"{int((~feas).sum())} of {len(feas)} uncertainty draws cannot be flown inside the boxes even by "
                     "a perfect tracker (plant inversion); success on the feasible draws only:")  # fmt: skip
            sub = df[df["feasible"].astype(bool)]
            if not sub.empty:
                t = sub.pivot_table(index="pattern", columns="controller", values="ok", aggfunc="mean") * 100
                doc.dataframe(t.reindex(columns=[c for c in plan.names if c in t.columns]).round(1))

    doc.heading("Largest differences from the paper")
    doc.bullets(_differences(results, S))
    md, html = doc.write(out, "report")
    paths["report.md"], paths["report.html"] = md, html
    return paths


def _num(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _msg(res: SimulationResult) -> str:
    return res.failure.message if res.failure is not None else ""


def _differences(results: dict[str, SimulationResult], S: dict[str, RunSummary]) -> list[str]:
    from .feasibility import check_feasibility
    from .scenarios.registry import scenario

    peak0 = check_feasibility(scenario("paper-v1"), grid_dt=1.0).peak("alpha_deg")[1]
    p = results["printed/pca"]
    rp = results["repro/pca"]
    out = [
        f"As printed, PCA does not fly Section V: {p.failure.message if p.failure else p.status.name}. Causes "
        f"(measured): the scenario is infeasible for a perfect tracker with seed 0 (alpha needed {peak0:.3f} deg > 2.2 "
        "deg), "
        "the as-printed filter start puts Q_c(0) outside the Q box, and the printed gains invert the cascade's "
        "time-scale separation (docs/reproduction.md).",
    ]
    ratio = rp.metrics["IAE_h"] / PAPER_TABLE_I["PCA"]["IAE_h"]
    out.append(
        f"Altitude tracking of the reproduction is much worse than the paper's: IAE_h = {rp.metrics['IAE_h']:.4g} ft s "
        f"vs 18.19 ({ratio:.0f}x), dominated by the slowed altitude loop lagging during the climb (peak |h~| "
        f"{np.nanmax(np.abs(rp['e_h'])):.3g} ft); the slowing is what keeps alpha and gamma in their boxes."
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
