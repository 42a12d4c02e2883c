"""The baselines tuned as well as PCA, and the comparisons made between real flights.

Every rule that turns rows into a statement is written here, next to the code that applies it (and quoted in
the report):

- the *search budget* of a preset is the number of distinct configurations its search stages evaluated (the
  rows of ``data/searches/<preset>/stage-*-ranked.csv``); every compared preset is tuned with the same budget
  and the same objective (:func:`hfvlab.campaigns.search.objective`, ``tail_weight`` 0.01);
- known-direction CUB *covers* PCA when it flies every (fault pattern, manoeuvre) of the suite that PCA flies;
- the *price of unknown directions* is PCA's index divided by known-direction CUB's, on a flight both flew to
  the horizon (a run that ended early is shown as such and never enters a ratio);
- effort is compared only between flights of the whole horizon: PCA needs less effort than CCB when, over the
  (pattern, manoeuvre) flights both flew, the median ratio PCA/CCB of each MACA index is at most 1.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .directions_report import split_case

__all__ = ["SEARCHED_PRESETS", "search_history", "budget_rows", "plot_search_histories", "where_flies",
           "uncovered", "price_rows", "effort_ratios", "PRICE_KEYS"]  # fmt: skip

SEARCHED_PRESETS = ("pca-repro", "pca-search", "cub-known", "ccb-repro")
"""The presets chosen by ``hfvlab search``, each with its folder of stages in ``data/searches``."""
PRICE_KEYS = ("IAE_V", "IAE_h", "RMSE_V", "RMSE_h", "MACA_Phi", "MACA_de_deg")
"""The indices of the price table (Table I's, D22)."""
CLIMB = "climb (Section V)"


def _folder(name: str) -> Path:
    from .control.presets import PRESET_DATA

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
    from .plotting.style import color, new_figure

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


def effort_ratios(df: pd.DataFrame, pca: str, ccb: str) -> dict[str, Any]:
    """PCA/CCB ratios of the MACA indices over the flights both flew to the horizon.

    Parameters
    ----------
    df : DataFrame
        Rows of both controllers over the same samples.
    pca, ccb : str
        The two controllers.

    Returns
    -------
    dict
        ``common`` (number of flights both flew), ``median`` (index -> median ratio), ``samples`` (the flights).
    """
    keys = ("MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg")
    a = df[df["controller"] == pca].set_index("pattern")
    b = df[df["controller"] == ccb].set_index("pattern")
    common = [p for p in a.index.intersection(b.index) if bool(a.loc[p, "ok"]) and bool(b.loc[p, "ok"])]
    med = {}
    for k in keys:
        r = [float(a.loc[p, k]) / float(b.loc[p, k]) for p in common if float(b.loc[p, k]) > 0]
        med[k] = float(np.median(r)) if r else math.nan
    return {"common": len(common), "median": med, "samples": common}


def history_csv(name: str, out: Path) -> Path:
    """Write ``name``'s search history (:func:`search_history`) as CSV next to the report's figures."""
    from .files import atomic_write

    path = out / f"search_history_{name}.csv"
    atomic_write(path, lambda tmp: search_history(name).to_csv(tmp, index=False, quoting=csv.QUOTE_MINIMAL))
    return path
