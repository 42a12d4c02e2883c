"""The unknown directions found, not given: the report's tables and figures of the direction campaigns.

Every rule that turns campaign rows into a verdict is stated here, next to the code that applies it
(and quoted in the report):

- a *case* passes when every one of its runs flew the horizon inside every box (Monte Carlo: at least
  :data:`MC_REQUIRED` of the draws a perfect tracker can fly, in each fault pattern; long horizon: also no
  late growth, :func:`late_growth`);
- a configuration *flies every case* when every case passes;
- an adaptive part (or a deviation) *changes what flies* when freezing (or reverting) it changes the set of
  runs that fly; otherwise it is *inert*;
- the chosen point of the altitude-gain sweep is the lowest IAE_h on the Section V climb among the points
  that fly every manoeuvre with a smallest box margin at least that of the preset itself (better tracking at
  the same safety).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..campaigns.search import margin_fraction

__all__ = ["MC_REQUIRED", "HELD_OUT_TARGET", "HeldOut", "held_out", "box_exits", "percent", "wilson", "chance_rule_holds", "split_case", "case_table", "late_growth", "ablation_table", "deviation_table",
           "pareto_points", "choose_point", "plot_pareto", "plot_windows", "CaseRow"]  # fmt: skip

MC_REQUIRED = 0.95
"""Share of the feasible Monte Carlo draws a configuration must fly in each fault pattern."""
GROWTH_FACTOR = 2.0
GROWTH_FLOOR = {"V": 0.01, "h": 0.05}
"""Late growth: the last 50 s window's RMS above GROWTH_FACTOR x the settled level (the smallest window RMS from
200 s up to the last 100 s) and above these floors [ft/s, ft] (below them the error is at the level of the
disturbances' round-off)."""


def split_case(pattern: str) -> tuple[str, str]:
    """("Phi- de+", "omega(0) = -0.05") from a campaign row's ``pattern`` label ("Phi- de+ omega(0) = -0.05").

    Parameters
    ----------
    pattern : str
        The label: a sign pattern (``"Phi- de+"`` or ``"s=+-+-"``), then the variant's name, if any.

    Returns
    -------
    (str, str)
        The sign pattern and the variant ("" without one).
    """
    parts = pattern.split(" ")
    n = 2 if parts[0].startswith("Phi") else 1
    return " ".join(parts[:n]), " ".join(parts[n:])


def late_growth(row: dict[str, Any]) -> bool | None:
    """Whether a flown long run's tracking error grows late (rule in the module docstring); None if not flown.

    Parameters
    ----------
    row : dict
        A campaign row with ``window_rms_V``/``window_rms_h`` (JSON lists of 50 s window RMS values).

    Returns
    -------
    bool or None
    """
    if not row.get("ok"):
        return None
    for ch in ("V", "h"):
        w = json.loads(row[f"window_rms_{ch}"]) if isinstance(row[f"window_rms_{ch}"], str) else []
        if len(w) < 10:
            return None
        settled = min(w[4:-2])  # after the climb (200 s on), before the last 100 s
        if w[-1] > GROWTH_FACTOR * settled and w[-1] > GROWTH_FLOOR[ch]:
            return True
    return False


@dataclass(frozen=True)
class CaseRow:
    """One case of the case x status table: its runs' outcome per controller.

    Attributes
    ----------
    case : str
        What is flown.
    passed : dict of str to bool
        Controller -> the case passes (rule in the module docstring).
    text : dict of str to str
        Controller -> what it flew ("8/8", "min 96 % of 49 feasible draws", ...).
    """

    case: str
    passed: dict[str, bool]
    text: dict[str, str]


def _count(df: pd.DataFrame, controllers: list[str], case: str) -> CaseRow:
    passed, text = {}, {}
    for c in controllers:
        sub = df[df["controller"] == c]
        n, k = len(sub), int(sub["ok"].astype(bool).sum())
        passed[c] = n > 0 and k == n
        text[c] = f"{k}/{n}"
    return CaseRow(case, passed, text)


def _monte_carlo_row(mc: pd.DataFrame, controllers: list[str], what: str) -> CaseRow:
    """The Monte Carlo case: at least MC_REQUIRED of the feasible draws flown in each of the four fault patterns."""
    feas = mc["feasible"].astype(bool) if "feasible" in mc else pd.Series(True, index=mc.index)
    sub = mc[feas]
    passed, text = {}, {}
    flown = [c for c in controllers if (mc["controller"] == c).any()]
    for c in controllers:
        x = sub[sub["controller"] == c]
        if c not in flown:
            passed[c], text[c] = False, "not flown"
            continue
        rates = x.groupby("pattern")["ok"].mean()
        worst = float(rates.min()) if len(rates) else 0.0
        passed[c] = len(rates) == 4 and worst >= MC_REQUIRED
        text[c] = f"worst pattern {percent(worst)} ({int(x['ok'].astype(bool).sum())}/{len(x)})"
    n_inf = int(mc.loc[~feas, "sample"].nunique()) if "sample" in mc else int((~feas).sum() / max(1, len(flown)))
    return CaseRow(f"Monte Carlo{what}, Delta_i ~ U[-0.2, 0.2], 50 draws per fault pattern ({n_inf} infeasible for a "
                   f"perfect tracker, left out); >= {MC_REQUIRED:.0%} per pattern", passed, text)  # fmt: skip


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a success rate k/n (95 % with the default z).

    Parameters
    ----------
    k, n : int
        Successes and trials, 0 <= k <= n, n >= 1.
    z : float
        The normal quantile of the confidence level.

    Returns
    -------
    (float, float)
        The interval's bounds, in [0, 1].
    """
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # at k = 0 and k = n one bound is exactly 0 or 1 (centre and half-width cancel; in floating point, to an ulp)
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == n else min(1.0, centre + half))


def chance_rule_holds(rate: float, sizes: list[int], required: float = MC_REQUIRED) -> float:
    """The chance that a further set passes the per-pattern rule: each pattern j of ``sizes[j]`` draws flown at
    least ``required`` of its draws, every draw flown independently with probability ``rate``.

    A pattern of n draws passes with at most floor((1 - required) n) losses (exactly: k/n >= required, as
    :func:`percent` reads it), so the chance is the product over the patterns of P(Binomial(n, 1 - rate) <= that).

    Parameters
    ----------
    rate : float
        The per-draw success rate, in [0, 1] (e.g. the pooled rate over the held-out sets, or a bound of its
        interval).
    sizes : list of int
        Draws per pattern of the further set.
    required : float
        The rule's share.

    Returns
    -------
    float
    """
    from scipy.stats import binom

    out = 1.0
    for n in sizes:
        allowed = max(losses for losses in range(n + 1) if (n - losses) / n >= required - 1e-12) if n else 0
        out *= float(binom.cdf(allowed, n, 1.0 - rate))
    return out


HELD_OUT_TARGET = (0.99, 0.98)
"""The title claim judged over every held-out draw a told controller flies: the pooled rate at least 0.99 and its
Wilson 95 % lower bound at least 0.98 (about 600 draws are needed for that bound)."""


@dataclass(frozen=True)
class HeldOut:
    """One configuration over the held-out Monte Carlo sets (:func:`held_out`).

    Attributes
    ----------
    rows : list of list
        Per set: its id, draws, then flown of all, of the flyable and of the feasible draws, the worst fault
        pattern on flyable draws, whether the per-pattern rule holds there, the ablation's flyable count.
    pooled : dict of str to (int, int)
        ``"all"``, ``"flyable"``, ``"feasible"`` -> (flown, draws) over every set.
    left_box : (int, int, int)
        Runs that left a box, those of them on flyable draws, and runs, over every set (every Monte Carlo run of the
        configuration).
    pattern_sizes : list of int
        Flyable draws per fault pattern per set (the sizes :func:`chance_rule_holds` is given).
    """

    rows: list[list[Any]]
    pooled: dict[str, tuple[int, int]]
    left_box: tuple[int, int, int]
    pattern_sizes: list[int]

    def target_met(self) -> bool:
        """Whether the pooled rate on flyable draws and its lower bound meet :data:`HELD_OUT_TARGET`."""
        k, n = self.pooled["flyable"]
        return n > 0 and k / n >= HELD_OUT_TARGET[0] and wilson(k, n)[0] >= HELD_OUT_TARGET[1]

    def chance(self) -> tuple[float, float, float]:
        """The chance that a further set of four patterns of the mean size passes the per-pattern rule on flyable
        draws, at the pooled rate and at its interval's bounds."""
        k, n = self.pooled["flyable"]
        size = int(round(float(np.mean(self.pattern_sizes)))) if self.pattern_sizes else 0
        lo, hi = wilson(k, n)
        return tuple(chance_rule_holds(r, [size] * 4) for r in (k / n, lo, hi))  # type: ignore[return-value]


def held_out(frames: dict[str, pd.DataFrame], controller: str, known: str) -> HeldOut:
    """A configuration's rates over held-out Monte Carlo sets, on three denominators.

    A draw is *flyable* when ``known`` (a controller told the directions) flies it 400 s inside every box, and
    *feasible* when a perfect tracker stays inside every box. Per set, the per-pattern rule (at least
    :data:`MC_REQUIRED` of the flyable draws in each fault pattern); the set's other controller (neither
    ``controller`` nor ``known``) is its ablation.

    Parameters
    ----------
    frames : dict of str to DataFrame
        Plan id -> campaign rows of each held-out set.
    controller, known : str
        The configuration judged and the told controller that defines *flyable*.

    Returns
    -------
    HeldOut
    """
    rows: list[list[Any]] = []
    tot = {"all": [0, 0], "flyable": [0, 0], "feasible": [0, 0]}
    left, left_fly, runs = 0, 0, 0
    sizes: list[int] = []
    for pid, df in frames.items():
        ok = df.assign(ok=df["ok"].astype(bool)).pivot_table(index="sample", columns="controller", values="ok",
                                                              aggfunc="first").astype(bool)  # fmt: skip
        feas = df.groupby("sample")["feasible"].first().astype(bool).reindex(ok.index)
        pat = df.groupby("sample")["pattern"].first().reindex(ok.index)
        fly, me = ok[known], ok[controller]
        worst, worst_pat, rule = 1.0, "", True
        for p in sorted(pat.unique()):
            m = fly & (pat == p)
            sizes.append(int(m.sum()))
            share = float(me[m].mean()) if m.any() else 1.0
            rule = rule and share >= MC_REQUIRED
            if share < worst or not worst_pat:
                worst, worst_pat = share, f"{p} {int(me[m].sum())}/{int(m.sum())}"
        others = [c for c in ok.columns if c not in (controller, known)]
        abl = f"{others[0]}: {int(ok[others[0]][fly].sum())}/{int(fly.sum())}" if others else "-"
        counts = {"all": (int(me.sum()), len(me)), "flyable": (int(me[fly].sum()), int(fly.sum())),
                  "feasible": (int(me[feas].sum()), int(feas.sum()))}  # fmt: skip
        for key, (k, n) in counts.items():
            tot[key][0] += k
            tot[key][1] += n
        mine = df[df["controller"] == controller]
        out = mine[mine["status"] == "CONSTRAINT_VIOLATED"]["sample"]
        left += len(out)
        left_fly += int(fly.reindex(out).fillna(False).astype(bool).sum())
        runs += len(mine)
        rows.append([pid, len(me), *(f"{k}/{n}" for k, n in counts.values()), f"{worst_pat} ({percent(worst)})",
                     "yes" if rule else "no", abl])  # fmt: skip
    return HeldOut(rows, {k: (v[0], v[1]) for k, v in tot.items()}, (left, left_fly, runs), sizes)


def box_exits(frames: dict[str, pd.DataFrame], controller: str, known: str) -> tuple[int, int, int, list[str]]:
    """Every Monte Carlo run of a configuration, counted on the draws "constraints never violated" speaks of.

    A draw is *covered* when a perfect tracker stays inside every box on it (``feasible``) or, in a set where the
    told controller ``known`` was flown, when that controller flies it 400 s inside every box (*flyable*). A run
    counts as leaving a box when it ended ``CONSTRAINT_VIOLATED``; a run that ended otherwise (a step-size or
    Nussbaum failure) left no box while it flew, and is judged by the boundedness claim instead.

    Parameters
    ----------
    frames : dict of str to DataFrame
        Plan id -> campaign rows of each Monte Carlo set (with ``feasible`` per draw).
    controller, known : str
        The configuration judged and the told controller that defines *flyable* where it was flown.

    Returns
    -------
    (int, int, int, list of str)
        Covered runs that left a box, covered runs, all runs of ``controller``, and the sets it was flown in.
    """
    left, covered, runs, where = 0, 0, 0, []
    for pid, df in frames.items():
        mine = df[df["controller"] == controller]
        if mine.empty:
            continue
        cover = df.groupby("sample")["feasible"].first().astype(bool)
        told = df[df["controller"] == known]
        if not told.empty:
            cover = cover | told.set_index("sample")["ok"].astype(bool).reindex(cover.index, fill_value=False)
        on = cover.reindex(mine["sample"]).to_numpy(dtype=bool)
        out = (mine["status"] == "CONSTRAINT_VIOLATED").to_numpy(dtype=bool)
        left += int((out & on).sum())
        covered += int(on.sum())
        runs += len(mine)
        where.append(pid)
    return left, covered, runs, where


def percent(share: float) -> str:
    """A share in whole per cent, or with one decimal where the whole number would put it on the other side of
    :data:`MC_REQUIRED`, then rounded away from it (18/19 is "94.7 %", not "95 %").

    Parameters
    ----------
    share : float
        In [0, 1].

    Returns
    -------
    str
    """
    whole = round(100 * share)
    if (whole >= 100 * MC_REQUIRED) == (share >= MC_REQUIRED):
        return f"{whole:.0f} %"
    tenth = math.floor(1000 * share) / 10 if share < MC_REQUIRED else math.ceil(1000 * share) / 10
    return f"{tenth:.1f} %"  # rounded away from the requirement: 189/199 is 94.9 %, not 95.0 %


def monte_carlo_patterns(frames: list[pd.DataFrame], controllers: list[str]) -> tuple[list[str], list[list[str]]]:
    """Per controller: the feasible draws flown in each fault pattern, the worst pattern and the draws lost.

    Parameters
    ----------
    frames : list of DataFrame
        Monte Carlo campaign rows over the same draws (e.g. ``mc-directions-fresh-v2`` and ``mc-guard-ablation-v3``).
    controllers : list of str
        The controllers to list, in order (those in no frame are left out).

    Returns
    -------
    patterns : list of str
        The fault patterns of the columns (every pattern with a feasible draw).
    rows : list of list of str
        ``[controller, one "k/n" per pattern ("-" where it flew no feasible draw), worst pattern, lost draws]``.
    """
    df = pd.concat(frames, ignore_index=True)
    df = df[df["feasible"].astype(bool)] if "feasible" in df else df
    patterns = sorted(df["pattern"].unique())
    out = []
    for c in controllers:
        x = df[df["controller"] == c]
        if x.empty:
            continue
        ok = x["ok"].astype(bool)
        n = {p: int((x["pattern"] == p).sum()) for p in patterns}
        cells = [f"{int(ok[x['pattern'] == p].sum())}/{n[p]}" if n[p] else "-" for p in patterns]
        worst = min(float(ok[x["pattern"] == p].mean()) for p in patterns if n[p])
        lost = ", ".join(str(int(k)) for k in sorted(x.loc[~ok, "sample"])) or "none"
        out.append([c, *cells, percent(worst), lost])
    return patterns, out


def case_table(stores: dict[str, pd.DataFrame], controllers: list[str]) -> list[CaseRow]:
    """The case x status table of the direction campaigns.

    Parameters
    ----------
    stores : dict of str to DataFrame
        Plan id -> campaign rows, for ``directions-v1``, ``omega-grid-v1``, ``signs-design-directions-v1``,
        ``manoeuvres-v1``, ``mc-directions-v1``, ``mc-directions-fresh-v3``, ``long-horizon-v1`` (missing ones are left
        out).
    controllers : list of str
        The controllers, in display order.

    Returns
    -------
    list of CaseRow
    """
    rows: list[CaseRow] = []
    d = stores.get("directions-v1")
    if d is not None:
        var = d["pattern"].map(lambda p: split_case(p)[1])
        for v in sorted(var.unique(), key=lambda s: (not s.startswith("draw"), "-0.05" in s)):
            what = "paper-repro-v1's draw" if v.startswith("draw") else "no uncertainty"
            w = v.split("= ")[-1]
            fig7 = " (Fig. 7 Case 2)" if w == "+0.05" else " (Fig. 7 Case 1)"
            rows.append(_count(d[var == v], controllers, f"4 fault patterns, {what}, every omega_i(0) = {w}{fig7}"))
    g = stores.get("omega-grid-v1")
    if g is not None:
        var = g["pattern"].map(lambda p: split_case(p)[1])
        equal = var.str.startswith("all")
        rows.append(_count(g[equal], controllers, "omega(0) grid: all four equal, -0.3 .. 0.3, x 4 fault patterns"))
        rows.append(_count(g[~equal], controllers, "omega(0) grid: one omega_i(0) at a time, the others +0.05, "
                                                   "x 4 fault patterns"))  # fmt: skip
    s = stores.get("signs-design-directions-v1")
    if s is not None:
        feas = s["feasible"].astype(bool) if "feasible" in s else pd.Series(True, index=s.index)
        r = _count(s[feas], controllers, f"design-model sign patterns a perfect tracker can fly "
                                         f"({int(feas.sum() / max(1, len(controllers)))} of 16)")  # fmt: skip
        rows.append(r)
    m = stores.get("manoeuvres-v1")
    if m is not None:
        feas = m["feasible"].astype(bool) if "feasible" in m else pd.Series(True, index=m.index)
        n_feas = int(feas.sum() / max(1, len(controllers)))
        rows.append(_count(m, controllers, f"manoeuvre suite: 10 holds, climbs and descents x 4 fault patterns "
                                           f"({n_feas} of {len(m) // max(1, len(controllers))} feasible for a perfect "
                                           "tracker)"))  # fmt: skip
    for pid, what in (("mc-directions-v1", ""), ("mc-directions-fresh-v3", ", fresh draws (another root seed, "
                                                                         "drawn after pca-guarded-v3 was set)")):  # fmt: skip
        mc = stores.get(pid)
        if mc is not None:
            rows.append(_monte_carlo_row(mc, controllers, what))
    lh = stores.get("long-horizon-v1")
    if lh is not None:
        var = lh["pattern"].map(lambda p: split_case(p)[1])
        for v in ("disturbed", "undisturbed"):
            sub = lh[var == v]
            passed, text = {}, {}
            for c in controllers:
                x = sub[sub["controller"] == c].to_dict("records")
                grow = [late_growth(r) for r in x]
                flown = sum(g is not None for g in grow)
                good = sum(g is False for g in grow)
                passed[c] = bool(x) and good == len(x)
                text[c] = f"{flown}/{len(x)} flew, {flown - good} with late growth"
            rows.append(CaseRow(f"1000 s, {v}, 4 fault patterns, no late growth", passed, text))
    return rows


def _cases(df: pd.DataFrame, controller: str) -> dict[str, bool]:
    sub = df[df["controller"] == controller]
    return dict(zip(sub["pattern"], sub["ok"].astype(bool), strict=True))


def _diff(base: dict[str, bool], other: dict[str, bool]) -> tuple[list[str], list[str]]:
    lost = sorted(k for k, v in base.items() if v and not other.get(k, False))
    gained = sorted(k for k, v in other.items() if v and not base.get(k, False))
    return lost, gained


def ablation_table(df: pd.DataFrame, bases: list[str]) -> list[list[Any]]:
    """Rows (base, part, flown, verdict, which runs changed) of an ablation campaign.

    Parameters
    ----------
    df : DataFrame
        Rows of ``ablation-directions-v1`` or ``deviations-v1``: each controller is ``"<base> <what>"``.
    bases : list of str
        The unablated controllers.

    Returns
    -------
    list of list
        ``[base, what, "k/n", "changes what flies" | "inert", details]``.
    """
    out = []
    for base in bases:
        ref = _cases(df, base)
        n_ref = sum(ref.values())
        for c in [c for c in df["controller"].unique() if c.startswith(base + " ")]:
            other = _cases(df, c)
            lost, gained = _diff(ref, other)
            verdict = "changes what flies" if lost or gained else "inert"
            sub = df[df["controller"] == c]
            fails = sub[~sub["ok"].astype(bool)]
            first = ""
            if not fails.empty:
                r = fails.sort_values("t_end_s").iloc[0]
                first = f"; earliest failure: {r['pattern']}, {r['failure_message']}"
            what = []
            if lost:
                what.append(f"lost {len(lost)} ({', '.join(lost[:3])}{', ...' if len(lost) > 3 else ''})")
            if gained:
                what.append(f"gained {len(gained)} ({', '.join(gained[:3])}{', ...' if len(gained) > 3 else ''})")
            out.append([base, c[len(base) + 1:], f"{sum(other.values())}/{len(other)} (base {n_ref}/{len(ref)})",
                        verdict, ("; ".join(what) or "the same runs fly") + first])  # fmt: skip
    return out


def deviation_table(df: pd.DataFrame, bases: list[str]) -> list[list[Any]]:
    """Alias of :func:`ablation_table` for ``deviations-v1`` (each deviation reverted alone).

    Parameters
    ----------
    df : DataFrame
        Rows of ``deviations-v1``.
    bases : list of str
        The presets.

    Returns
    -------
    list of list
    """
    return ablation_table(df, bases)


def pareto_points(df: pd.DataFrame, plan: Any, climb: str = "climb (Section V)") -> pd.DataFrame:
    """One point per controller of the altitude-gain sweep.

    Parameters
    ----------
    df : DataFrame
        Rows of ``pareto-altitude-v1``.
    plan : CampaignPlan
        Its plan (box widths).
    climb : str
        The variant whose IAE_h and tail RMS h~ are reported (the paper's Section V climb).

    Returns
    -------
    DataFrame
        Index: controller; columns ``base``, ``scale``, ``flown``, ``runs``, ``margin`` (smallest box margin over
        every run, a fraction of the box width; 0 when a run failed), ``IAE_h`` and ``tail_rms_h`` (means over the
        patterns in which the climb flew), ``climb_flown``.
    """
    rows = []
    for c, sub in df.groupby("controller", sort=False):
        base, scale = c.split(" altitude x")
        recs = sub.to_dict("records")
        climbs = [r for r in recs if split_case(r["pattern"])[1] == climb and r["ok"]]
        rows.append({"controller": c, "base": base, "scale": float(scale), "runs": len(recs),
                     "flown": int(sum(bool(r["ok"]) for r in recs)),
                     "margin": min(margin_fraction(r, plan) for r in recs),
                     "flown_margin": min((margin_fraction(r, plan) for r in recs if r["ok"]), default=math.nan),
                     "IAE_h": float(np.mean([r["IAE_h"] for r in climbs])) if climbs else math.nan,
                     "tail_rms_h": float(np.mean([r["tail_rms_h"] for r in climbs])) if climbs else math.nan,
                     "climb_flown": len(climbs)})  # fmt: skip
    return pd.DataFrame(rows).set_index("controller")


def choose_point(points: pd.DataFrame, base: str) -> str | None:
    """The chosen point of ``base``'s sweep (rule in the module docstring); None when no point qualifies.

    Parameters
    ----------
    points : DataFrame
        Of :func:`pareto_points`.
    base : str
        The preset.

    Returns
    -------
    str or None
        The chosen controller's name.
    """
    p = points[points["base"] == base]
    ref = p[np.isclose(p["scale"], 1.0)]
    if ref.empty or ref["flown"].iloc[0] < ref["runs"].iloc[0]:
        return None
    ok = p[(p["flown"] == p["runs"]) & (p["margin"] >= ref["margin"].iloc[0] - 1e-12)]
    return None if ok.empty else str(ok["IAE_h"].idxmin())


def plot_pareto(points: pd.DataFrame, chosen: dict[str, str | None], paper_iae_h: float) -> Any:
    """IAE_h and tail RMS h~ of the Section V climb against the smallest box margin over the manoeuvre suite.

    Each point is labelled with its scale (and the runs it flew when it fails some) where the label meets no other
    label, no point and the legend; the legend sits where it covers no point or line
    (:func:`hfvlab.plotting.layout.label_points`, :func:`hfvlab.plotting.layout.place_legend`).

    Parameters
    ----------
    points : DataFrame
        Of :func:`pareto_points`.
    chosen : dict of str to str or None
        Base -> chosen controller.
    paper_iae_h : float
        The paper's IAE_h (a horizontal line).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..plotting.layout import label_points, place_legend
    from ..plotting.style import color, new_figure

    fig, axes = new_figure(1, 2, width=10.0, height=3.8)
    notes = []
    for ax, key, letter, label in ((axes[0, 0], "IAE_h", "a", r"IAE of $\tilde h$ on the climb [ft$\cdot$s]"),
                                   (axes[0, 1], "tail_rms_h", "b", r"tail RMS of $\tilde h$ on the climb [ft]")):  # fmt: skip
        where, what, colours = [], [], []
        for k, (base, p) in enumerate(points.groupby("base", sort=False)):
            col = color(base, k)
            full = (p["flown"] == p["runs"]).to_numpy()
            x = np.where(full, p["margin"], p["flown_margin"])
            y = p[key].to_numpy(dtype=float)
            ax.plot(x, y, "-", color=col, alpha=0.4)
            if full.any():
                ax.plot(
                    x[full], y[full], "o", ls="none", color=col, ms=6, label=f"{base}: flies all {p['runs'].iloc[0]}"
                )
            if (~full).any():
                ax.plot(x[~full], y[~full], "o", ls="none", color=col, mfc="none", ms=6,
                        label=f"{base}: fails some (margin over the runs that flew)")  # fmt: skip
            for xi, yi, s, f, n in zip(x, y, p["scale"], p["flown"], p["runs"], strict=True):
                if math.isfinite(yi) and math.isfinite(xi):
                    where.append((float(xi), float(yi)))
                    what.append(rf"$\times${s:g}" + ("" if f == n else f" ({f}/{n})"))
                    colours.append(col)
            c = chosen.get(base)
            if c is not None:
                ax.plot([p.loc[c, "margin"]], [p.loc[c, key]], "o", ls="none", ms=13, color="k", mfc="none", mew=1.5,
                        label=f"chosen ({c})")  # fmt: skip
        if key == "IAE_h":
            ax.axhline(paper_iae_h, color="0.4", ls="--", lw=1.0, gid="level",
                       label=rf"the paper's IAE $\tilde h$ of PCA, {paper_iae_h:g} ft$\cdot$s")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel("smallest box margin over the suite [box widths]")
        ax.set_ylabel(label)
        ax.set_title(f"({letter}) " + label.split(" [")[0], loc="left", fontsize=8)
        notes.append((ax, where, what, colours))
    fig.suptitle(r"The altitude loop's gains scaled by $s$ ($\kappa_h s,\ l_h s^2$): tracking against safety",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    legend = place_legend(axes[0, 0], fontsize=6)
    for ax, where, what, colours in notes:
        label_points(ax, where, what, fontsize=7, colors=colours, avoid=[legend] if ax is axes[0, 0] else [])
    return fig


def plot_windows(df: pd.DataFrame, controllers: list[str]) -> Any:
    """RMS of h~ and V~ per 50 s window over the 1000 s flights (one line per run; a controller's lines may
    coincide with another's, e.g. ``pca-guarded`` with ``pca-search`` where none of its extensions acts).

    Each column (disturbed, undisturbed) names its runs in a legend in its upper panel, placed where it covers no
    line (:func:`hfvlab.plotting.layout.place_legend`).

    Parameters
    ----------
    df : DataFrame
        Rows of ``long-horizon-v1``.
    controllers : list of str
        Display order.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..plotting.layout import place_legend
    from ..plotting.style import color, new_figure

    fig, axes = new_figure(2, 2, width=9.0, height=2.6, sharex=True)
    for j, v in enumerate(("disturbed", "undisturbed")):
        for i, (ch, unit) in enumerate((("h", "ft"), ("V", "ft/s"))):
            ax = axes[i, j]
            for k, c in enumerate(controllers):
                sub = df[(df["controller"] == c) & (df["pattern"].map(lambda p: split_case(p)[1]) == v)]
                labelled = False
                for r in sub.to_dict("records"):
                    w = json.loads(r[f"window_rms_{ch}"]) if r["ok"] else []
                    if w:  # later controllers thinner and every other one dashed: coinciding lines stay visible
                        ax.plot(25.0 + 50.0 * np.arange(len(w)), w, color=color(c, k), alpha=0.85,
                                lw=1.0 + 0.6 * (len(controllers) - 1 - k), ls="--" if k % 2 else "-",
                                label=None if labelled else f"{c} ({int(sub['ok'].sum())}/{len(sub)} flew)")  # fmt: skip
                        labelled = True
            ax.set_yscale("log")
            ax.set_ylabel(rf"RMS of $\tilde {ch}$ per 50 s [{unit}]")
            ax.set_title(rf"({'abcd'[2 * i + j]}) $\tilde {ch}$, {v}, 4 fault patterns (runs that flew)", loc="left",
                         fontsize=8)  # fmt: skip
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    for ax in axes[0]:
        if ax.get_legend_handles_labels()[0]:
            place_legend(ax, fontsize=7)
    return fig
