"""Campaign reports: success rates, index distributions, paired differences, failures, worst samples.

``hfvlab campaign report DIR`` writes ``DIR/report.md`` (figures as PNG files beside it) and a
self-contained ``DIR/report.html``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..document import Document
from ..errors import InputError
from .plan import CampaignPlan
from .store import CampaignStore

__all__ = ["campaign_report", "summary_tables"]

_INDICES = ("IAE_V", "RMSE_V", "IAE_h", "RMSE_h", "MACA_Phi", "MACA_de_deg")


def summary_tables(df: pd.DataFrame, order: list[str]) -> dict[str, pd.DataFrame]:
    """Success rate per controller x pattern, failures per channel, paired differences.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of a campaign (:meth:`CampaignStore.load`).
    order : list of str
        Controller names in display order; the first is the reference of the paired differences.

    Returns
    -------
    dict of str to pandas.DataFrame
        ``success`` [%] and ``flown`` (median t_end_s [s]), pattern x controller; ``failures`` (when any
        run failed) per controller, status and channel; ``paired`` (two or more controllers). Empty for
        an empty ``df``.
    """
    out: dict[str, pd.DataFrame] = {}
    if df.empty:
        return out
    rate = df.pivot_table(index="pattern", columns="controller", values="ok", aggfunc="mean")
    out["success"] = (100.0 * rate).reindex(columns=[c for c in order if c in rate.columns]).round(1)
    flown = df.pivot_table(index="pattern", columns="controller", values="t_end_s", aggfunc="median")
    out["flown"] = flown.reindex(columns=[c for c in order if c in flown.columns])
    failed = df[~df["ok"].astype(bool)]
    if not failed.empty:
        g = failed.groupby(["controller", "status", "failure_channel"])
        fail = g.agg(runs=("sample", "size"), median_time_s=("failure_time_s", "median"),
                     min_time_s=("failure_time_s", "min"))  # fmt: skip
        out["failures"] = fail.reset_index().set_index("controller")
    if len(order) >= 2:
        ref = order[0]
        rows = []
        a = df[df["controller"] == ref].set_index("sample")
        for other in order[1:]:
            b = df[df["controller"] == other].set_index("sample")
            both = a["ok"].astype(bool) & b["ok"].reindex(a.index).fillna(False).astype(bool)
            dt = (a["t_end_s"] - b["t_end_s"].reindex(a.index)).dropna()
            row: dict[str, Any] = {"comparison": f"{ref} - {other}", "samples": int(len(a)),
                                   "both_flew": int(both.sum()),
                                   "median_flown_time_diff_s": float(dt.median()) if len(dt) else math.nan}  # fmt: skip
            for k in _INDICES:
                d = (a.loc[both, k] - b[k].reindex(a.index)[both]).dropna()
                row[f"median_diff_{k}"] = float(d.median()) if len(d) else math.nan
            rows.append(row)
        out["paired"] = pd.DataFrame(rows).set_index("comparison")
    return out


def _replay_cmd(out_dir: Path, sample: int, controller: str) -> str:
    return f"hfvlab campaign replay {out_dir} {sample} --controller '{controller}'"


def _write(doc: Document, root: Path) -> tuple[Path, Path]:
    """``doc.write(root)``, after checking that every file it writes can be written (a folder in the place of
    ``report.md`` would otherwise be found after the figures were written)."""
    from ..validation import shown_path

    names = ["report.md", "report.html"] + [f"{val[1]}.png" for kind, val in doc.blocks if kind == "fig"]
    for name in names:
        p = root / name
        if (p.exists() or p.is_symlink()) and not p.is_file():
            raise InputError(f"{shown_path(p)}: not a regular file (accepted: a file there, which the report "
                             "replaces, or none)")  # fmt: skip
    return doc.write(root)


def campaign_report(out_dir: str | Path) -> tuple[Path, Path]:
    """Write the report of the campaign in ``out_dir``; returns (report.md, report.html).

    Parameters
    ----------
    out_dir : str or Path
        A campaign folder (with ``plan.json``).

    Returns
    -------
    md_path, html_path : Path

    Raises
    ------
    InputError
        Not a campaign folder.
    """
    from ..plotting.campaigns import MIN_BOX, plot_index_distributions
    from ..plotting.style import close, color, new_figure

    store = CampaignStore(out_dir)
    meta = store.manifest()
    plan = CampaignPlan.from_resolved(meta["plan"])
    df = store.load()
    order = list(plan.names)
    doc = Document(f"Campaign {plan.id}")
    doc.para(plan.description or "")
    done = int(df["sample"].nunique()) if not df.empty else 0
    doc.bullets([
        f"plan fingerprint `{meta['fingerprint']}`, package version {meta['package_version']}, created "
        f"{meta['created']}",
        f"base scenario `{plan.scenario.id}` (parameter set `{plan.scenario.params}`, model `{plan.scenario.model}`)",
        f"sign patterns: {plan.sign_mode}"
        + (f" ({len(plan.patterns)} patterns, sample i takes pattern i mod {len(plan.patterns)})" if plan.patterns else ""),
        f"uncertainty: {plan.uncertainty}" + (f", Delta ~ U[-{plan.bound:g}, {plan.bound:g}], root seed "
                                              f"{plan.root_seed}" if plan.uncertainty == "uniform" else ""),
        f"controllers: {', '.join(order)}",
        f"samples done: {done} of {plan.samples}" + ("" if done == plan.samples else " (incomplete: rerun "
                                                     "`hfvlab campaign run` with the same --out to resume)"),
    ])  # fmt: skip
    if df.empty:
        return _write(doc, store.root)
    tables = summary_tables(df, order)
    doc.heading("Success rate per configuration and sign pattern")
    doc.para("Percentage of samples flown over the whole horizon inside every box (status OK).")
    doc.dataframe(tables["success"])
    doc.heading("Median time flown [s]")
    doc.dataframe(tables["flown"].round(3))
    if "feasible" in df.columns:
        doc.heading("Draws a perfect tracker could not fly")
        feas = df.drop_duplicates("sample")["feasible"].astype(bool)
        doc.para(
            f"{int((~feas).sum())} of {len(feas)} uncertainty draws need a state or input outside its box or limit "
            "even for a perfect tracker (plant inversion along the references); they are reported apart."
        )
        for label, mask in (("feasible draws", True), ("infeasible draws", False)):
            sub = df[df["feasible"].astype(bool) == mask]
            if sub.empty:
                continue
            t = sub.pivot_table(index="pattern", columns="controller", values="ok", aggfunc="mean") * 100
            doc.heading(f"Success rate on {label} [%]", 3)
            doc.dataframe(t.reindex(columns=[c for c in order if c in t.columns]).round(1))
    if "failures" in tables:
        doc.heading("Failures: channel and time")
        doc.dataframe(tables["failures"].round(4))
        fig, axes = new_figure(1, 1, width=7, height=2.6)
        ax = axes[0, 0]
        for k, name in enumerate(order):
            sub = df[(df["controller"] == name) & ~df["ok"].astype(bool)]
            if not sub.empty:
                ax.scatter(sub["failure_time_s"], np.full(len(sub), k) + 0.15 * np.random.default_rng(k).standard_normal(len(sub)),
                           s=10, color=color(name, k), label=name)  # fmt: skip
        ax.set_yticks(range(len(order)), order)
        ax.set_xscale("log")
        ax.set_xlabel("failure time [s]")
        doc.figure(fig, "campaign_failure_times", "Failure time of every failed run, per configuration")
        close(fig)
    ok = df[df["ok"].astype(bool)]
    if not ok.empty:
        doc.heading("Distributions of the indices (runs that flew the horizon)")
        fig = plot_index_distributions(ok, order, _INDICES)
        doc.figure(fig, "campaign_indices", f"Tracking and effort indices (D22) of the runs that flew, per configuration "
                   f"(n runs under each; box plots of {MIN_BOX} runs or more, fewer as points with the median as a bar)")  # fmt: skip
        close(fig)
        desc = ok.groupby("controller")[list(_INDICES) + ["tail_rms_V", "tail_rms_h"]].median()
        doc.heading("Median indices of the runs that flew", 3)
        doc.dataframe(desc.reindex([c for c in order if c in desc.index]))
    if "paired" in tables:
        doc.heading("Paired differences (same samples)")
        doc.para(f"Differences `{order[0]}` minus each other configuration: the flown time over all samples, the "
                 "indices over the samples both flew.")  # fmt: skip
        doc.dataframe(tables["paired"])
    doc.heading("Worst samples")
    rows = []
    for name in order:
        sub = df[df["controller"] == name].copy()
        # failed runs first, the shortest flights first; then the flown ones by their altitude IAE
        sub["_key"] = np.where(sub["ok"].astype(bool), sub["IAE_h"].fillna(0), 1.0 / (1e-9 + sub["t_end_s"].fillna(0)))
        worst = sub.sort_values(["ok", "_key"], ascending=[True, False]).head(3)
        for _, r in worst.iterrows():
            why = r["failure_message"] or f"IAE_h = {r['IAE_h']:.4g}"
            rows.append([name, int(r["sample"]), r["pattern"], r["status"], why,  # whole: a cut message misreads
                         _replay_cmd(store.root, int(r["sample"]), name)])  # fmt: skip
    doc.table(["configuration", "sample", "pattern", "status", "why", "replay"], rows)
    return _write(doc, store.root)
