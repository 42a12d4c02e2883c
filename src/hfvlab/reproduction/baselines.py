"""The baselines tuned as well as PCA, and the comparisons made between real flights.

Every rule that turns rows into a statement is written here, next to the code that applies it (and quoted in
the report):

- the *search budget* of a preset is the number of distinct configurations its search stages evaluated (the
  rows of ``data/searches/<preset>/stage-*-ranked.csv``); every compared preset is tuned with the same budget
  and the same objective (:func:`hfvlab.campaigns.search.objective`, ``tail_weight`` 0.01);
- known-direction CUB *covers* PCA when it flies every (fault pattern, manoeuvre) of the suite that PCA flies;
- the *price of unknown directions* is PCA's index divided by known-direction CUB's, on a flight both flew to
  the horizon (a run that ended early is shown as such and never enters a ratio);
- effort is compared only between flights of the whole horizon, on the (pattern, manoeuvre) flights both flew: per
  index, the median ratio PCA/CCB over them; the amplitudes (``MACA_Phi``, ``MACA_de_deg``) from the campaigns'
  rows, the rates over the flights whose rate is converged in the step, i.e. the same flight at two
  accuracy-controlled integrations (the committed table :data:`RATES_TABLE`, ``benchmarks/effort_rates.py``) gives
  it within :data:`RATE_AGREEMENT` (the verdict's rule: :func:`hfvlab.reproduction.verdicts.verdict_effort`).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .directions import split_case

__all__ = ["SEARCHED_PRESETS", "search_history", "budget_rows", "plot_search_histories", "where_flies",
           "uncovered", "price_rows", "effort_ratios", "PRICE_KEYS", "RATES_TABLE", "RATE_AGREEMENT", "CONVERGED_BY",
           "RATE_INDICES", "load_rates"]  # fmt: skip

SEARCHED_PRESETS = ("pca-repro", "pca-search", "cub-known", "ccb-repro")
"""The presets chosen by ``hfvlab search``, each with its folder of stages in ``data/searches``."""
PRICE_KEYS = ("IAE_V", "IAE_h", "RMSE_V", "RMSE_h", "MACA_Phi", "MACA_de_deg")
"""The indices of the price table (Table I's, D22)."""
CLIMB = "climb (Section V)"


def _folder(name: str) -> Path:
    from ..control.presets import PRESET_DATA

    return PRESET_DATA.parent / "searches" / name


def search_history(name: str) -> pd.DataFrame:
    """Every configuration the stages of ``name``'s search evaluated, in the order they were evaluated.

    Parameters
    ----------
    name : str
        A preset of :data:`SEARCHED_PRESETS`.

    Returns
    -------
    DataFrame
        Columns ``stage``, ``evaluation`` (within its stage, from 1; NaN where the stage's history predates the
        column), ``J``, ``flown``, ``runs``, ``phase``, and ``order``: the position over all stages (stages in
        sequence, rows without an evaluation order after the ordered ones of their stage, in rank order).
    """
    frames = []
    for path in sorted(_folder(name).glob("stage-*-ranked.csv"), key=lambda p: int(p.stem.split("-")[1])):
        df = pd.read_csv(path)
        df["stage"] = int(path.stem.split("-")[1])
        if "evaluation" not in df:
            df["evaluation"] = np.nan
        frames.append(df.sort_values(["evaluation", "rank"], na_position="last"))
    out = pd.concat(frames, ignore_index=True)
    out["order"] = np.arange(1, len(out) + 1)
    return out[["stage", "evaluation", "order", "J", "flown", "runs", "phase"]]


def _plan_seed(path: Path) -> tuple[int, int, int]:
    import tomllib

    t = tomllib.loads(path.read_text())
    s = t.get("search", {})
    return int(s.get("seed", 0)), int(s.get("initial", 0)), int(s.get("refine", 0))


def budget_rows(names: tuple[str, ...] = SEARCHED_PRESETS) -> list[list[Any]]:
    """Per preset: stages, distinct configurations evaluated, runs per configuration of the last stage, seeds.

    Parameters
    ----------
    names : tuple of str
        Presets with a folder in ``data/searches``.

    Returns
    -------
    list of list
        ``[preset, stages, configurations, runs per configuration (last stage), seeds, best J of the last stage]``.
    """
    rows = []
    for name in names:
        h = search_history(name)
        last = h[h["stage"] == h["stage"].max()]
        stages = sorted(_folder(name).glob("stage-*[0-9].toml"), key=lambda p: int(p.stem.split("-")[1]))
        seeds = ", ".join(str(_plan_seed(p)[0]) for p in stages)
        rows.append([name, len(stages), len(h), int(last["runs"].iloc[0]), seeds, float(last["J"].min())])
    return rows


def plot_search_histories(names: tuple[str, ...] = SEARCHED_PRESETS) -> Any:
    """The search as evidence: each evaluated configuration's objective J in evaluation order, the best so far, and
    the stage boundaries (each stage has its own plan, so J is comparable within a stage only).

    Parameters
    ----------
    names : tuple of str
        Presets with a folder in ``data/searches``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..plotting.style import color, new_figure

    fig, axes = new_figure(len(names), 1, width=9.0, height=2.7)
    for k, (ax, name) in enumerate(zip(np.ravel(axes), names, strict=True)):
        h = search_history(name)
        c = color(name, k)
        for st, g in h.groupby("stage"):
            ordered = bool(g["evaluation"].notna().all())
            ax.plot(g["order"], g["J"], ".", ms=2.5, color=c if ordered else "0.6", alpha=0.5)
            if ordered:
                ax.plot(g["order"], g["J"].cummin(), "-", color="black", lw=1.0)
            ax.axvline(g["order"].iloc[0] - 0.5, color="0.7", lw=0.6)
            ax.annotate(f"{st}", (g["order"].iloc[0] + 3, 0.97), xycoords=("data", "axes fraction"), fontsize=6,
                        va="top", color="0.35")  # fmt: skip
        if (h["J"] > 0).all():
            ax.set_yscale("log")
        else:
            ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylabel("J")
        unordered = sorted(h.loc[h["evaluation"].isna(), "stage"].unique())
        note = (f"; stage {', '.join(map(str, unordered))} predates the recorded order (grey, in rank order)"
                if unordered else "")  # fmt: skip
        n = h["stage"].nunique()
        ax.set_title(f"({'abcdefgh'[k]}) {name}: {len(h)} configurations in {n} stage{'s' if n > 1 else ''} "
                     f"(numbered){note}", fontsize=8)  # fmt: skip
    np.ravel(axes)[0].plot([], [], ".", color="0.3", label="a configuration evaluated")
    np.ravel(axes)[0].plot([], [], "-", color="black", label="best so far in its stage")
    np.ravel(axes)[0].legend(fontsize=6, loc="lower right")
    np.ravel(axes)[-1].set_xlabel("configuration, in evaluation order (stages in sequence)")
    fig.tight_layout(h_pad=1.2)
    return fig


def where_flies(df: pd.DataFrame, controllers: list[str]) -> list[list[Any]]:
    """Per controller and fault pattern: manoeuvres flown to the horizon out of the suite.

    Parameters
    ----------
    df : DataFrame
        Rows of ``manoeuvres-v1`` and ``baselines-v1`` (the same suite and patterns).
    controllers : list of str
        Display order.

    Returns
    -------
    list of list
        ``[controller, flown in pattern 1, ..., total]`` with patterns in the order of the rows.
    """
    pat = df["pattern"].map(lambda p: split_case(p)[0])
    patterns = list(dict.fromkeys(pat))
    rows = []
    for c in controllers:
        sub = df[df["controller"] == c]
        cells = []
        for p in patterns:
            s = sub[pat[sub.index] == p]
            cells.append(f"{int(s['ok'].sum())}/{len(s)}")
        rows.append([c, *cells, f"{int(sub['ok'].sum())}/{len(sub)}"])
    return rows


def uncovered(df: pd.DataFrame, pca: str, known: str = "cub-known") -> list[str]:
    """The (pattern, manoeuvre) flights ``pca`` flies that known-direction CUB does not (empty: CUB covers PCA).

    Parameters
    ----------
    df : DataFrame
        Rows of both controllers over the same samples.
    pca, known : str
        The two controllers.

    Returns
    -------
    list of str
        The sample names (``"<pattern> <manoeuvre>"``).
    """
    ok = df.assign(ok=df["ok"].astype(bool)).pivot_table(index="pattern", columns="controller", values="ok",
                                                          aggfunc="first")  # fmt: skip
    if pca not in ok or known not in ok:
        return []
    return [p for p in ok.index if bool(ok.loc[p, pca]) and not bool(ok.loc[p, known])]


def price_rows(df: pd.DataFrame, pcas: list[str], known: str = "cub-known",
               manoeuvre: str = CLIMB) -> list[list[Any]]:  # fmt: skip
    """The price of unknown directions on one manoeuvre, per fault pattern: each PCA's index / known-direction CUB's.

    Parameters
    ----------
    df : DataFrame
        Rows of the controllers over the suite.
    pcas : list of str
        PCA presets.
    known : str
        The known-direction reference.
    manoeuvre : str
        The manoeuvre compared (default the Section V climb).

    Returns
    -------
    list of list
        ``[pattern, controller, status, *index values (ratio to known)]``; the reference's own row first.
    """
    man = df["pattern"].map(lambda p: split_case(p)[1])
    sub = df[man == manoeuvre]
    rows = []
    for pattern, g in sub.groupby(sub["pattern"].map(lambda p: split_case(p)[0]), sort=False):
        ref = g[g["controller"] == known]
        ref_r = ref.iloc[0] if len(ref) else None
        ref_ok = ref_r is not None and bool(ref_r["ok"])
        for c in [known, *pcas]:
            r = g[g["controller"] == c]
            if r.empty:
                continue
            r0 = r.iloc[0]
            if not bool(r0["ok"]):
                rows.append([pattern, c, f"ended at {r0['t_end_s']:.3g} s", *["-"] * len(PRICE_KEYS)])
                continue
            cells = []
            for k in PRICE_KEYS:
                v = float(r0[k])
                if c == known or not ref_ok or ref_r is None:
                    cells.append(f"{v:.4g}")
                else:
                    base = float(ref_r[k])
                    cells.append(f"{v:.4g} ({v / base:.3g}x)" if base > 0 else f"{v:.4g}")
            rows.append([pattern, c, "flew 400 s", *cells])
    return rows


RATES_TABLE = Path(__file__).resolve().parent.parent / "data" / "effort" / "suite-rates-v1.csv"
"""The manoeuvre-suite flights of the effort verdict flown again at three integrations (``auto``, DOPRI5 at 1e-11,
RK4 at 1e-3 s; ``benchmarks/effort_rates.py``): per flight (``flight_key``, as in the campaigns' rows) and
integration, Table I's MACA indices and the rate indices of the inputs' 0.1 s means
(:func:`hfvlab.metrics.rate_indices`)."""
RATE_AGREEMENT = 0.01
"""A flight's rate index counts as converged when its values at the accuracy-controlled integrations of
:data:`RATES_TABLE` (:data:`CONVERGED_BY`) agree within 1 % (relative to the smaller); the value used is ``auto``'s,
the campaigns' integration."""
CONVERGED_BY = ("auto", "dopri5 1e-11")
"""The integrations of :data:`RATES_TABLE` whose agreement shows an index converged in the step (RK4 at the paper's
step, the table's third, is the ablation: Table I's rate indices move with it where RK4 chatters)."""
RATE_INDICES = ("MACA_Phi_rate", "MACA_de_rate_deg", "MACA_Phi_rate_w", "MACA_de_rate_deg_w")
"""The rate indices of :data:`RATES_TABLE`: Table I's (the total variation of the input over the steps) and the
0.1 s means'."""
_TODAY = ("MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg")


def load_rates(path: str | Path = RATES_TABLE) -> pd.DataFrame | None:
    """The committed table of the effort verdict's flights at three integrations (:data:`RATES_TABLE`), or None
    where it is missing."""
    p = Path(path)
    return pd.read_csv(p) if p.is_file() else None


def _rel_spread(values: pd.Series) -> float:
    lo, hi = float(values.min()), float(values.max())
    return (hi - lo) / lo if lo > 0 else (0.0 if hi == lo else math.inf)


def _rates_by_flight(rates: pd.DataFrame, rows: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Per flight key of ``rows``: each rate index of :data:`RATE_INDICES` at ``auto`` where converged (None where
    the integrations of :data:`CONVERGED_BY` disagree beyond :data:`RATE_AGREEMENT`, or where the table's ``auto``
    flight is not the row's: its Table I indices differ from the row's by more than 1e-9 relative), and its largest
    relative spread over every integration of the table (``spread <index>``) and over :data:`CONVERGED_BY`
    (``converged <index>``)."""
    out: dict[str, dict[str, Any]] = {}
    for key, g in rates.groupby("flight_key"):
        auto = g[g["integration"] == "auto"]
        conv = g[g["integration"].isin(CONVERGED_BY)]
        if auto.empty or key not in rows.index or len(conv) < len(CONVERGED_BY):
            continue
        a, row = auto.iloc[0], rows.loc[key]
        same = all(abs(float(a[k]) - float(row[k])) <= 1e-9 * max(abs(float(row[k])), 1e-300) for k in _TODAY)
        entry: dict[str, Any] = {"same_flight": same}
        for k in RATE_INDICES:
            entry[f"spread {k}"] = _rel_spread(g[k])
            entry[f"converged {k}"] = _rel_spread(conv[k])
            entry[k] = float(a[k]) if same and entry[f"converged {k}"] <= RATE_AGREEMENT else None
        out[str(key)] = entry
    return out


def effort_ratios(df: pd.DataFrame, pca: str, ccb: str, rates: pd.DataFrame | str | Path | None = RATES_TABLE
                  ) -> dict[str, Any]:  # fmt: skip
    """PCA/CCB ratios of the effort indices over the flights both flew to the horizon.

    Parameters
    ----------
    df : DataFrame
        Rows of both controllers over the same samples (with ``flight_key`` to find them in ``rates``).
    pca, ccb : str
        The two controllers.
    rates : DataFrame, path or None
        The flights at several integrations (default the committed :data:`RATES_TABLE`); None: none (no rate index
        is then shown converged).

    Returns
    -------
    dict
        ``common`` (number of flights both flew), ``samples`` (those flights), ``median`` (index -> median ratio
        PCA/CCB of Table I's four indices over them, from the rows), ``converged`` (rate index of
        :data:`RATE_INDICES` -> median ratio over the flights where it is converged for both controllers; NaN where
        none is), ``rated`` (rate index -> the number of those flights) and ``spread`` (rate index -> its largest
        relative spread over the integrations of the table, over the common flights found in it; ``converged
        <index>``: over :data:`CONVERGED_BY`).
    """
    a = df[df["controller"] == pca].set_index("pattern")
    b = df[df["controller"] == ccb].set_index("pattern")
    common = [p for p in a.index.intersection(b.index) if bool(a.loc[p, "ok"]) and bool(b.loc[p, "ok"])]
    med: dict[str, float] = {}
    for k in _TODAY:
        r = [float(a.loc[p, k]) / float(b.loc[p, k]) for p in common if float(b.loc[p, k]) > 0]
        med[k] = float(np.median(r)) if r else math.nan
    table = load_rates(rates) if isinstance(rates, (str, Path)) else rates
    known: dict[str, dict[str, Any]] = {}
    if table is not None and common and "flight_key" in df.columns:
        rows = df[df["pattern"].isin(common) & df["controller"].isin([pca, ccb])].drop_duplicates("flight_key")
        known = _rates_by_flight(table, rows.set_index("flight_key"))
    conv: dict[str, float] = {}
    rated: dict[str, int] = {}
    spread: dict[str, float] = {}
    for k in RATE_INDICES:
        r = []
        for p in common:
            va = known.get(str(a.loc[p].get("flight_key", "")), {}).get(k)
            vb = known.get(str(b.loc[p].get("flight_key", "")), {}).get(k)
            if va is not None and vb is not None and vb > 0:
                r.append(va / vb)
        conv[k] = float(np.median(r)) if r else math.nan
        rated[k] = len(r)
        for what in ("spread", "converged"):
            vals = [e[f"{what} {k}"] for e in known.values() if e["same_flight"]]
            spread[k if what == "spread" else f"converged {k}"] = max(vals) if vals else math.nan
    return {"common": len(common), "median": med, "samples": common, "converged": conv, "rated": rated,
            "spread": spread}  # fmt: skip


def history_csv(name: str, out: Path) -> Path:
    """Write ``name``'s search history (:func:`search_history`) as CSV next to the report's figures."""
    from ..files import atomic_write

    path = out / f"search_history_{name}.csv"
    atomic_write(path, lambda tmp: search_history(name).to_csv(tmp, index=False, quoting=csv.QUOTE_MINIMAL))
    return path
