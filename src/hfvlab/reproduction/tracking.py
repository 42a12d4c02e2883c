"""Tracking against the paper's Table I and the floor: the targets, the manoeuvre suite, each mechanism's ablation.

Reads the campaign tables of ``floor-v1`` (the known-model floor), ``tracking-v1`` (``pca-track`` and each of its
mechanisms switched off alone), ``manoeuvres-v1`` (the direction presets) and ``baselines-v1`` (``cub-known``) and
states, by fixed rules, what the recommended configuration reaches:

- **the targets** on the Section V climb with both actuators reversed (the paper's case), 400 s inside every box:
  IAE_h <= 36.4 ft s, RMSE_h <= 0.21 ft and IAE_V <= 0.39 ft (twice the paper's PCA row), RMS h~ over the last 50 s
  <= 0.1 ft; a target a controller told the model cannot reach either (the floor's value above it) is judged against
  twice the floor's value instead, and says so;
- **the suite**: every run of the manoeuvre suite flown, with its IAE_h within twice the floor's on the same
  manoeuvre and fault pattern.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pandas as pd

from ..campaigns.builtin import MANOEUVRES, TRACKING, TRACKING_ABLATIONS
from .verdicts import PAPER_TABLE_I

__all__ = ["TARGETS", "SUITE_FACTOR", "Target", "targets", "suite_rows", "ablation_rows", "paper_rows", "PAPER_CASE", "UNITS"]

PAPER_CASE = "Phi- de- climb (Section V)"
"""The row label of the paper's case in the suite's tables: both actuators reversed, the Section V climb."""

TARGETS: dict[str, float] = {"IAE_h": 36.4, "RMSE_h": 0.21, "IAE_V": 0.39, "tail_rms_h": 0.1}
"""Twice the paper's PCA row of Table I (IAE_h 18.19 ft s, RMSE_h 0.1049 ft, IAE_V 0.1958 ft), and the zero-error
level of :data:`hfvlab.reproduction.verdicts.ZERO_ERROR_TARGET` for the RMS of h~ over the last 50 s [ft]."""

SUITE_FACTOR = 2.0
"""A manoeuvre-suite run tracks at the floor's level when its IAE_h is at most this times the floor's."""

FLOOR_NAME = "floor-known"
UNITS = {"IAE_h": "ft s", "RMSE_h": "ft", "IAE_V": "ft", "tail_rms_h": "ft"}


@dataclass(frozen=True)
class Target:
    """One target on the paper's case: the value reached, the target, the floor's value and the verdict."""

    index: str
    value: float
    target: float
    floor: float
    met: bool
    by_floor: bool  # the floor itself is above the paper's target: judged against SUITE_FACTOR times the floor

    @property
    def bound(self) -> float:
        return SUITE_FACTOR * self.floor if self.by_floor else self.target


def _paper_row(df: pd.DataFrame | None, ctrl: str) -> dict[str, Any] | None:
    if df is None:
        return None
    sub = df[(df["controller"] == ctrl) & (df["pattern"] == PAPER_CASE)]
    return None if sub.empty else sub.iloc[0].to_dict()


def targets(tracking: pd.DataFrame, floor: pd.DataFrame) -> list[Target] | None:
    """The four targets of ``pca-track`` on the paper's case (None when either table lacks it).

    A run that did not fly the horizon inside every box meets none of them.
    """
    r, f = _paper_row(tracking, TRACKING), _paper_row(floor, FLOOR_NAME)
    if r is None or f is None:
        return None
    out = []
    for k, t in TARGETS.items():
        fv = float(f[k]) if bool(f["ok"]) else math.nan
        by_floor = math.isfinite(fv) and SUITE_FACTOR * fv > t
        v = float(r[k])
        bound = SUITE_FACTOR * fv if by_floor else t
        out.append(Target(k, v, t, fv, bool(r["ok"]) and math.isfinite(v) and v <= bound, by_floor))
    return out


def _by_case(df: pd.DataFrame | None, ctrl: str) -> dict[str, dict[str, Any]]:
    if df is None:
        return {}
    return {str(r["pattern"]): r for r in df[df["controller"] == ctrl].to_dict("records")}


def suite_rows(frames: dict[str, pd.DataFrame], margin: Any) -> tuple[list[list[Any]], int, int]:
    """Per manoeuvre, over the four fault patterns: the floor, ``pca-track``, ``pca-guarded``, ``pca-repro``, ``cub-known``.

    Parameters
    ----------
    frames : dict
        Plan id -> campaign rows (``floor-v1``, ``tracking-v1``, ``manoeuvres-v1``, ``baselines-v1``).
    margin : callable
        Row -> the smallest distance to a bound over the flight, in box widths.

    Returns
    -------
    rows : list of list
        [manoeuvre, then per controller "flown/n", largest IAE_h, largest RMSE_h, smallest margin of the runs that flew,
        and for pca-track the largest ratio of its IAE_h to the floor's on the same fault pattern].
    at_floor, total : int
        Runs of pca-track flown with IAE_h within SUITE_FACTOR of the floor's, and runs in all.
    """
    sources = ((FLOOR_NAME, "floor-v1"), (TRACKING, "tracking-v1"), ("pca-guarded", "manoeuvres-v1"),
               ("pca-repro", "manoeuvres-v1"), ("cub-known", "baselines-v1"))  # fmt: skip
    cases = {c: _by_case(frames.get(pid), c) for c, pid in sources}
    rows: list[list[Any]] = []
    at_floor = total = 0
    for name, *_ in MANOEUVRES:
        row: list[Any] = [name]
        for c, _ in sources:
            runs = [r for p, r in cases[c].items() if p.split(" ", 2)[-1] == name]
            ok = [r for r in runs if bool(r["ok"])]
            row += [f"{len(ok)}/{len(runs)}", _g(max((r["IAE_h"] for r in ok), default=math.nan)),
                    _g(max((r["RMSE_h"] for r in ok), default=math.nan)),
                    _g(min((margin(r) for r in ok), default=math.nan))]  # fmt: skip
            if c == TRACKING:
                ratios = []
                for p, r in cases[c].items():
                    if p.split(" ", 2)[-1] != name:
                        continue
                    f = cases[FLOOR_NAME].get(p)
                    total += 1
                    if bool(r["ok"]) and f is not None and bool(f["ok"]) and f["IAE_h"] > 0:
                        ratios.append(r["IAE_h"] / f["IAE_h"])
                        at_floor += r["IAE_h"] <= SUITE_FACTOR * f["IAE_h"]
                    else:
                        ratios.append(math.inf)
                row.append(f"{max(ratios):.3g}x" if ratios and math.isfinite(max(ratios)) else "-")
        rows.append(row)
    return rows, at_floor, total


def ablation_rows(tracking: pd.DataFrame, margin: Any) -> list[list[Any]]:
    """Per controller of ``tracking-v1``: runs flown, the paper's case (IAE_h, RMSE_h, IAE_V, tail RMS h~) and the
    median over the suite's runs both flew of its IAE_h against ``pca-track``'s."""
    ref = _by_case(tracking, TRACKING)
    out = []
    for label in ["", *(f" {lab}" for lab, _ in TRACKING_ABLATIONS)]:
        c = TRACKING + label
        runs = _by_case(tracking, c)
        if not runs:
            continue
        ok = [r for r in runs.values() if bool(r["ok"])]
        p = runs.get(PAPER_CASE)
        if p is None:
            continue
        flew = bool(p["ok"])
        ratios = [r["IAE_h"] / ref[k]["IAE_h"] for k, r in runs.items()
                  if bool(r["ok"]) and k in ref and bool(ref[k]["ok"]) and ref[k]["IAE_h"] > 0]  # fmt: skip
        med = float(pd.Series(ratios).median()) if ratios else math.nan
        out.append([c, f"{len(ok)}/{len(runs)}",
                    *([_g(p[k]) for k in ("IAE_h", "RMSE_h", "IAE_V", "tail_rms_h")] if flew
                      else [f"ends at {p['t_end_s']:.3g} s ({p['failure_channel']})", "", "", ""]),
                    _g(min((margin(r) for r in ok), default=math.nan)),
                    f"{med:.3g}x" if math.isfinite(med) else "-"])  # fmt: skip
    return out


def paper_rows(frames: dict[str, pd.DataFrame]) -> list[list[Any]]:
    """The paper's case for the paper's PCA row, the floor, pca-track, pca-guarded, pca-repro and cub-known."""
    p = PAPER_TABLE_I["PCA"]
    rows: list[list[Any]] = [["Lv et al., Table I (PCA)", "-", _g(p["IAE_h"]), _g(p["RMSE_h"]), _g(p["IAE_V"]), "-"]]
    for c, pid in ((FLOOR_NAME, "floor-v1"), (TRACKING, "tracking-v1"), ("pca-guarded", "manoeuvres-v1"),
                   ("pca-repro", "manoeuvres-v1"), ("cub-known", "baselines-v1")):  # fmt: skip
        r = _paper_row(frames.get(pid), c)
        if r is None:
            continue
        if bool(r["ok"]):
            rows.append([c, "400 s", _g(r["IAE_h"]), _g(r["RMSE_h"]), _g(r["IAE_V"]), _g(r["tail_rms_h"])])
        else:
            rows.append([c, f"ends at {r['t_end_s']:.3g} s ({r['failure_channel']})", "-", "-", "-", "-"])
    rows.append(["target (2x the paper's row; tail: 0.1 ft)", "400 s", _g(TARGETS["IAE_h"]), _g(TARGETS["RMSE_h"]),
                 _g(TARGETS["IAE_V"]), _g(TARGETS["tail_rms_h"])])  # fmt: skip
    return rows


def _g(x: Any) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "-"
    return f"{v:.3g}" if math.isfinite(v) else "-"

