"""Table I, the paper's claims and their verdicts, and the reproduction report.

The verdict logic works on :class:`RunSummary` objects (plain numbers extracted from a run), so it
can be tested on synthetic summaries with known answers. Each claim of Section V gets a verdict per
configuration: ``reproduced``, ``partly`` or ``not reproduced``, with the measured evidence.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write, atomic_write_text
from ..metrics import METRIC_KEYS, RATE_WINDOW_S, rate_indices, tail_rms
from .directions import wilson

__all__ = [
    "PAPER_TABLE_I",
    "RunSummary",
    "Verdict",
    "summarize",
    "verdict_zero_error",
    "ZERO_ERROR_TARGET",
    "verdict_constraints",
    "CONSTRAINTS_PARTLY",
    "verdict_bounded",
    "verdict_cub_fails",
    "verdict_effort",
    "effort_rule",
    "EFFORT_TOLERANCE",
    "verdict_fig7",
    "verdict_signs",
    "verdict_directions",
    "VERDICT_RULES",
    "write_table1",
    "REPRODUCED",
    "PARTLY",
    "NOT_REPRODUCED",
]

REPRODUCED = "reproduced"
PARTLY = "partly"
NOT_REPRODUCED = "not reproduced"

# Table I of the paper (as printed; D21: internally inconsistent, e.g. CUB's velocity IAE is the lowest).
PAPER_TABLE_I: dict[str, dict[str, float]] = {
    "CCB": {"IAE_V": 0.9407, "ITAE_V": 54.8299, "RMSE_V": 0.0135, "IAE_h": 21.1771, "ITAE_h": 1864.4,
            "RMSE_h": 0.1110, "MACA_Phi": 0.4323, "MACA_Phi_rate": 0.0136, "MACA_de_deg": 12.5516,
            "MACA_de_rate_deg": 0.0998},
    "CUB": {"IAE_V": 0.0986, "ITAE_V": 0.0149, "RMSE_V": 0.2265, "IAE_h": 1.0880, "ITAE_h": 0.2654,
            "RMSE_h": 1.7929, "MACA_Phi": 0.0713, "MACA_Phi_rate": 4.4589, "MACA_de_deg": 0.9914,
            "MACA_de_rate_deg": 64.8442},
    "PCA": {"IAE_V": 0.1958, "ITAE_V": 12.5634, "RMSE_V": 0.0059, "IAE_h": 18.1901, "ITAE_h": 1220.0,
            "RMSE_h": 0.1049, "MACA_Phi": 0.4311, "MACA_Phi_rate": 0.0065, "MACA_de_deg": 12.5501,
            "MACA_de_rate_deg": 0.0951},
}  # fmt: skip

_ADAPTIVE_GROUPS = ("omega", "Psi", "W", "Ups")


@dataclass(frozen=True)
class RunSummary:
    """The numbers of one run that the verdicts use.

    ``tail_early``/``tail_late`` map ``"V"``/``"h"`` to the RMS tracking error [ft/s, ft] over the
    windows [T/2 - T/8, T/2] and [T - T/8, T] (NaN when the window was not flown); ``settle`` maps an
    adaptive group (omega, Psi, W, Ups) to its change over the last quarter as a fraction of its peak.

    Attributes
    ----------
    label, status : str
        Name of the run and its status name (``"OK"``, ...).
    t_end_s, horizon_s : float
        Time flown and horizon [s].
    failure : str
        Failure message ("" when none).
    worst_margin : float
        Closest approach to any bound over the run, as a fraction of that box's width.
    tail_early, tail_late, settle : mapping of str to float
        See above.
    peak_abs_omega : float
        Largest |omega_i| over the run.
    metrics : mapping of str to float
        The D22 indices.
    rates : mapping of str to float
        The rate indices of the applied inputs' 0.1 s means (:func:`hfvlab.metrics.rate_indices`, step-independent:
        ``MACA_Phi_rate_w`` [1/s], ``MACA_de_rate_deg_w`` [deg/s]) over the recorded flight; empty when not known.
    """

    label: str
    status: str
    t_end_s: float
    horizon_s: float
    failure: str = ""
    worst_margin: float = math.nan
    tail_early: Mapping[str, float] = field(default_factory=dict)
    tail_late: Mapping[str, float] = field(default_factory=dict)
    settle: Mapping[str, float] = field(default_factory=dict)
    peak_abs_omega: float = math.nan
    metrics: Mapping[str, float] = field(default_factory=dict)
    rates: Mapping[str, float] = field(default_factory=dict)

    @property
    def flew(self) -> bool:
        """True when the run ended OK at the full horizon."""
        return self.status == "OK" and self.t_end_s >= self.horizon_s - 1e-9


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict for one configuration, with its evidence.

    Attributes
    ----------
    level : str
        ``REPRODUCED``, ``PARTLY`` or ``NOT_REPRODUCED``.
    evidence : str
        The measurements behind it.
    """

    level: str
    evidence: str


def summarize(label: str, res: Any) -> RunSummary:
    """A :class:`RunSummary` of a :class:`~hfvlab.sim.result.SimulationResult`.

    Parameters
    ----------
    label : str
        Name of the run in verdicts.
    res : SimulationResult
        A run of the built-in family (it reads ``ctrl.omega``, ``ctrl.Psi``, ``ctrl.W``, ``ctrl.Ups``).

    Returns
    -------
    RunSummary
        Tail RMS errors [ft/s, ft], settling fractions, the worst box margin as a fraction of the box
        width, the peak |omega_i|, the D22 metrics and the step-independent rate indices of the recorded inputs.
    """
    T = float(res.meta["horizon_s"])
    early = {ch: tail_rms(res.t, res[f"e_{ch}"], T / 2 - T / 8, T / 2) for ch in ("V", "h")}
    late = {ch: tail_rms(res.t, res[f"e_{ch}"], T - T / 8, T) for ch in ("V", "h")}
    settle: dict[str, float] = {}
    finite = np.all(np.isfinite(res.states), axis=1)
    t_f = res.t[finite]
    if t_f.size > 4:
        k34 = int(np.searchsorted(t_f, 0.75 * t_f[-1]))
        for g in _ADAPTIVE_GROUPS:
            block = res[f"ctrl.{g}"][finite]
            block = np.linalg.norm(block, axis=1, keepdims=True) if g == "W" else block
            peak = np.nanmax(np.abs(block), axis=0)
            change = np.abs(block[-1] - block[k34])
            with np.errstate(invalid="ignore", divide="ignore"):
                frac = np.where(peak > 1e-12, change / np.where(peak > 0, peak, 1.0), 0.0)
            settle[g] = float(np.nanmax(frac)) if frac.size else 0.0
    m = res.margins
    c = res.meta["scenario"]["constraints"]
    keys = {"V": "V_ft_s", "h": "h_ft", "gamma": "gamma_deg", "alpha": "alpha_deg", "Q": "Q_deg_s"}
    worst = math.inf
    for name, key in keys.items():
        lo, hi = c[key]
        worst = min(worst, m[name]["lower"] / (hi - lo), m[name]["upper"] / (hi - lo))
    return RunSummary(
        label=label,
        status=res.status.name,
        t_end_s=res.t_end_s,
        horizon_s=T,
        failure=res.failure.message if res.failure else "",
        worst_margin=worst,
        tail_early=early,
        tail_late=late,
        settle=settle,
        peak_abs_omega=float(np.max(np.abs(res["ctrl.omega"][finite]))) if finite.any() else math.nan,
        metrics=dict(res.metrics),
        rates=_recorded_rates(res),
    )


def _recorded_rates(res: Any) -> dict[str, float]:
    """:func:`hfvlab.metrics.rate_indices` of a result's recorded inputs (finite samples at increasing times; the
    recording must be at most :data:`hfvlab.metrics.RATE_WINDOW_S` apart), empty when fewer than two windows."""
    t, Phi, de = np.asarray(res.t, dtype=float), np.asarray(res["Phi"], dtype=float), np.asarray(res["de"], dtype=float)
    keep = np.isfinite(t) & np.isfinite(Phi) & np.isfinite(de)
    t, Phi, de = t[keep], Phi[keep], de[keep]
    if t.size > 1:
        inc = np.concatenate(([True], np.diff(t) > 0.0))
        t, Phi, de = t[inc], Phi[inc], de[inc]
    if t.size < 2 or float(np.max(np.diff(t))) > RATE_WINDOW_S * (1 + 1e-9) or t[-1] - t[0] < 2 * RATE_WINDOW_S:
        return {}
    return rate_indices(t, Phi, de)


def _fmt(x: float, unit: str = "") -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}{(' ' + unit) if unit else ''}"


ZERO_ERROR_TARGET: dict[str, float] = {"V": 0.0059, "h": 0.1}
"""RMS of V~ [ft/s] and h~ [ft] over the last eighth of the horizon ([350, 400] s of Section V) that "zero error"
asks for: the paper's own whole-run RMSE of PCA (Table I: RMSE_V 0.0059 ft/s; RMSE_h 0.1049 ft, rounded down to
0.1 ft), so an error at the end no larger than the paper's average one."""
ZERO_ERROR_PARTLY = 10.0
"""A run within this factor of :data:`ZERO_ERROR_TARGET` in both channels tracks *partly*."""


def verdict_zero_error(run: RunSummary, undisturbed: RunSummary | None = None) -> Verdict:
    """Claim: V~ -> 0 and h~ -> 0 (Theorem 1 (1)), judged on the run with the scenario's disturbances.

    reproduced: the run flew and the RMS of V~ and h~ over the last eighth of the horizon (the last 50 s of
    Section V's 400 s) are at most :data:`ZERO_ERROR_TARGET` (the paper's Table I RMSE of PCA: 0.0059 ft/s,
    0.1 ft). partly: it flew and both are within :data:`ZERO_ERROR_PARTLY` times the target. not reproduced:
    otherwise, or the run did not fly. The undisturbed variant is reported beside it, not judged: the claim is made
    with the disturbances.

    Parameters
    ----------
    run : RunSummary
        The run with the scenario's disturbances.
    undisturbed : RunSummary, optional
        The same configuration without disturbances (quoted in the evidence).

    Returns
    -------
    Verdict
    """
    if not run.flew:
        return Verdict(NOT_REPRODUCED, f"{run.label} did not fly the horizon ({run.status} at {run.t_end_s:.3g} s)")
    tv, th = ZERO_ERROR_TARGET["V"], ZERO_ERROR_TARGET["h"]
    ev, eh = run.tail_late["V"], run.tail_late["h"]
    txt = (f"{run.label}: RMS over the last eighth V~ {_fmt(ev, 'ft/s')}, h~ {_fmt(eh, 'ft')} against "
           f"{tv:g} ft/s and {th:g} ft ({max(ev / tv, eh / th):.3g}x the target)")  # fmt: skip
    if undisturbed is not None and undisturbed.flew:
        txt += (f"; without the disturbances ({undisturbed.label}): V~ {_fmt(undisturbed.tail_late['V'], 'ft/s')}, "
                f"h~ {_fmt(undisturbed.tail_late['h'], 'ft')}")  # fmt: skip
    if ev <= tv and eh <= th:
        return Verdict(REPRODUCED, txt)
    if ev <= ZERO_ERROR_PARTLY * tv and eh <= ZERO_ERROR_PARTLY * th:
        return Verdict(PARTLY, txt)
    return Verdict(NOT_REPRODUCED, txt)


CONSTRAINTS_PARTLY = 0.95
"""*partly* for "constraints never violated": the Wilson 95 % lower bound of the share of covered Monte Carlo runs
that stay inside every box at least this (the per-pattern share the title claim asks of the directions)."""


def verdict_constraints(run: RunSummary, monte_carlo: tuple[int, int] | None = None, where: str = "") -> Verdict:
    """Claim: the full-state constraints are never violated (Theorem 1 (3)), over every Monte Carlo run.

    A claim of *never* is judged over many flights: the paper's flight and every Monte Carlo run of the configuration
    on a draw the claim covers (:func:`hfvlab.reproduction.directions.box_exits`: a perfect tracker, or a controller
    told the directions, stays inside every box there). reproduced: the paper's flight stays inside every box and no
    covered Monte Carlo run leaves one. partly: the paper's flight stays inside, and the runs that leave a box are
    few: the share that stays inside has a Wilson 95 % lower bound of at least :data:`CONSTRAINTS_PARTLY`; or no
    Monte Carlo run covers the configuration (one flight cannot show *never*). not reproduced: otherwise, or the
    paper's flight leaves a box.

    Parameters
    ----------
    run : RunSummary
        The run on the paper's scenario.
    monte_carlo : (int, int), optional
        Covered Monte Carlo runs that left a box, and covered Monte Carlo runs.
    where : str
        The Monte Carlo sets counted (quoted in the evidence).

    Returns
    -------
    Verdict
    """
    if not (run.status == "OK" and run.worst_margin > 0):
        return Verdict(NOT_REPRODUCED, f"{run.label}: {run.failure or run.status}")
    txt = (f"{run.label} stayed inside every box over {run.t_end_s:.4g} s; closest approach {run.worst_margin:.3g} of "
           "a box width")  # fmt: skip
    if monte_carlo is None or monte_carlo[1] == 0:
        return Verdict(PARTLY, txt + "; no Monte Carlo run of it on a draw the claim covers: one flight cannot show "
                                     "'never'")  # fmt: skip
    left, n = monte_carlo
    lower = wilson(n - left, n)[0]
    txt += (f"; over its {n} Monte Carlo runs on covered draws{f' ({where})' if where else ''}, {left} left a box "
            f"(inside: {100 * (n - left) / n:.2f} %, 95 % lower bound {100 * lower:.2f} %)")  # fmt: skip
    if left == 0:
        return Verdict(REPRODUCED, txt)
    return Verdict(PARTLY if lower >= CONSTRAINTS_PARTLY else NOT_REPRODUCED, txt)


def verdict_bounded(run: RunSummary, settle_tol: float = 0.05) -> Verdict:
    """Claim: all closed-loop signals remain bounded (Theorem 1 (2)).

    reproduced: the run flew and every adaptive group (omega, Psi^, ||W^||, Upsilon^) changed by at most
    ``settle_tol`` of its peak over the last quarter; partly: flew, but some group is still drifting.

    Parameters
    ----------
    run : RunSummary
        The run.
    settle_tol : float
        Largest last-quarter change, as a fraction of the peak, of a settled group.

    Returns
    -------
    Verdict
    """
    if not run.flew:
        return Verdict(NOT_REPRODUCED, f"{run.label}: {run.failure or run.status}")
    drifting = {g: v for g, v in run.settle.items() if v > settle_tol}
    peak = f"peak |omega_i| {run.peak_abs_omega:.3g}"
    if not drifting:
        return Verdict(REPRODUCED, f"{run.label}: {peak}; every adaptive estimate settled (last-quarter change "
                                   f"<= {settle_tol:.0%} of its peak)")  # fmt: skip
    what = ", ".join(f"{g} {v:.0%}" for g, v in drifting.items())
    return Verdict(PARTLY, f"{run.label}: {peak}; still moving over the last quarter: {what} of their peaks")


def verdict_cub_fails(cub: RunSummary, pca: RunSummary, cub_unfaulted: RunSummary | None = None) -> Verdict:
    """Claim: CUB diverges under the unknown (reversed) control directions while PCA does not.

    A failure of CUB says something about the directions only if CUB flies where its assumption (the nominal
    signs) holds: ``cub_unfaulted``, the same controller on the unfaulted vehicle.

    Parameters
    ----------
    cub, pca : RunSummary
        The two runs on the same (faulted) scenario.
    cub_unfaulted : RunSummary, optional
        CUB on the same scenario without the faults.

    Returns
    -------
    Verdict
        reproduced when CUB flies the unfaulted vehicle, fails under the reversal, and PCA flies it; partly when
        CUB fails under the reversal but also where its assumption holds, or PCA fails too; not reproduced when
        CUB flies under the reversal.
    """
    if cub.flew:
        return Verdict(NOT_REPRODUCED, f"{cub.label} flew the horizon")
    how = f"{cub.label}: {cub.failure or cub.status}"
    if cub_unfaulted is not None and not cub_unfaulted.flew:
        return Verdict(PARTLY, f"{how}; but it fails on the unfaulted vehicle too, where its signs are right "
                               f"({cub_unfaulted.failure or cub_unfaulted.status}): the failure does not isolate the "
                               "directions")  # fmt: skip
    held = "" if cub_unfaulted is None else "; on the unfaulted vehicle it flies the horizon"
    if pca.flew:
        return Verdict(REPRODUCED, f"{how}{held}; {pca.label} flew the horizon")
    return Verdict(PARTLY, f"{how}{held}, but {pca.label} fails too ({pca.failure or pca.status}): the contrast is "
                           "not shown")  # fmt: skip


_EFFORT = ("MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg")
"""The indices the effort rule uses: Table I's four, the rates only where step-independent (docs/decisions.md H35)."""
_MEANS = {"MACA_Phi_rate": "MACA_Phi_rate_w", "MACA_de_rate_deg": "MACA_de_rate_deg_w"}

EFFORT_TOLERANCE = 0.01
"""An effort index counts as lower for PCA when its ratio PCA/CCB is below 1 - 1 %; within 1 % it counts as equal
(amplitudes sit at the trim a manoeuvre needs: the paper's own Table I gives PCA and CCB the same MACA of de, 12.55
deg, and MACA of Phi within 0.3 %)."""


def effort_rule(ratio: Mapping[str, float], keys: Sequence[str] = _EFFORT) -> tuple[str, list[str], list[str]]:
    """The effort rule on ratios PCA/CCB: reproduced when every index of ``keys`` is lower (ratio below
    1 - :data:`EFFORT_TOLERANCE`), partly when some are, not reproduced when none is (a missing or NaN ratio is not
    lower).

    Parameters
    ----------
    ratio : mapping of str to float
        Index -> ratio PCA/CCB.
    keys : sequence of str
        The indices the rule uses (default Table I's four).

    Returns
    -------
    level : str
        ``REPRODUCED``, ``PARTLY`` or ``NOT_REPRODUCED``.
    lower, not_lower : list of str
        The indices lower for PCA, and the others.
    """
    lower = [k for k in keys if math.isfinite(ratio.get(k, math.nan)) and ratio[k] < 1.0 - EFFORT_TOLERANCE]
    rest = [k for k in keys if k not in lower]
    level = REPRODUCED if lower and not rest else PARTLY if lower else NOT_REPRODUCED
    return level, lower, rest


def _how(k: str, r: float) -> str:
    if not math.isfinite(r):
        return f"{k} not shown step-independent"
    if r < 1.0 - EFFORT_TOLERANCE:
        return f"{k} {r:.3g} (lower)"
    return f"{k} {r:.4g} ({'equal within 1 %' if r <= 1.0 + EFFORT_TOLERANCE else 'higher'})"


def _pct(x: float) -> str:
    return f"{x * 100:.2g} %" if math.isfinite(x) else "-"


def verdict_effort(pca: RunSummary, ccb: RunSummary, common: Mapping[str, Any] | None = None) -> Verdict:
    """Claim: PCA needs less control effort than CCB (Fig. 6, Table I MACA indices), over flights of equal length.

    Parameters
    ----------
    pca, ccb : RunSummary
        The two runs on the paper's scenario (compared when both fly the horizon).
    common : mapping, optional
        Otherwise, :func:`hfvlab.reproduction.baselines.effort_ratios` over other flights both flew to the horizon:
        ``common`` (their number), ``median`` (index -> median ratio PCA/CCB of Table I's indices), and
        ``converged`` (rate index -> median ratio over the flights where it is converged in the step), ``rated``
        (rate index -> the number of those flights), ``spread`` (rate index -> largest spread over integrations).

    Returns
    -------
    Verdict
        :func:`effort_rule` on Table I's four indices (``MACA_Phi``, ``MACA_Phi_rate``, ``MACA_de_deg``,
        ``MACA_de_rate_deg``): reproduced when all four are lower for PCA, partly when some are, not reproduced when
        none is or no flight is common. A rate index counts only where it does not depend on the step: over the
        common flights, their median ratio where converged (``converged``; a rate not shown converged is not lower);
        on the paper's scenario (one integration, RK4 at a fixed step), the rate of the inputs' 0.1 s means
        (:attr:`RunSummary.rates`) in its place.
    """
    notes = ""
    if pca.flew and ccb.flew:
        ratio: dict[str, float] = {}
        for k in _EFFORT:
            a, b = (r.rates.get(_MEANS[k], math.nan) if k in _MEANS else r.metrics[k] for r in (pca, ccb))
            ratio[k] = a / b if b > 0 else math.nan
        where = "on the paper's scenario, rates of the inputs' 0.1 s means"
        notes = "; " + "; ".join(f"{k} {pca.metrics[k]:.4g} vs {ccb.metrics[k]:.4g}" for k in _EFFORT)
    elif common is not None and common.get("common", 0) > 0:
        n = common["common"]
        med, conv = common["median"], common.get("converged", {})
        ratio = {k: float(conv.get(k, math.nan)) if k in _MEANS else float(med[k]) for k in _EFFORT}
        who = ", ".join(f"{r.label} {r.status} at {r.t_end_s:.3g} s" for r in (pca, ccb) if not r.flew)
        rated, sp = common.get("rated", {}), common.get("spread", {})
        where = (f"no common flight on the paper's scenario ({who}); median PCA/CCB over the {n} manoeuvre-suite flights "
                 "both flew")  # fmt: skip
        notes = (f"; the rates over the flights where converged in the step, {' and '.join(str(rated.get(k, 0)) for k in _MEANS)}"
                 f" of {n} (the same flights at auto and at DOPRI5 1e-11 within "
                 + ", ".join(_pct(sp.get(f"converged {k}", math.nan)) for k in _MEANS) + ")")  # fmt: skip
        if any(rated.get(k, 0) != n for k in _MEANS):
            notes += "; Table I's rates over all " + str(n) + ": " + ", ".join(f"{float(med.get(k, math.nan)):.3g}"
                                                                            for k in _MEANS)  # fmt: skip
        if any(math.isfinite(float(conv.get(w, math.nan))) for w in _MEANS.values()):
            notes += "; the rates of the inputs' 0.1 s means: " + ", ".join(
                f"{float(conv.get(w, math.nan)):.3g}" for w in _MEANS.values())  # fmt: skip
    else:
        who = ", ".join(f"{r.label} {r.status} at {r.t_end_s:.3g} s" for r in (pca, ccb) if not r.flew)
        return Verdict(NOT_REPRODUCED, f"no common flight to compare ({who})")
    level, lower, _ = effort_rule(ratio)
    judged = "; ".join(_how(k, ratio[k]) for k in _EFFORT)
    return Verdict(level, f"lower for PCA on {len(lower)} of {len(_EFFORT)} indices ({where}: {judged}{notes})")


def verdict_fig7(case1: RunSummary, case2: RunSummary) -> Verdict:
    """Claim: omega_i and N_i stay bounded for omega_i(0) = -0.05 and +0.05 (Fig. 7).

    Parameters
    ----------
    case1, case2 : RunSummary
        The runs with omega_i(0) = -0.05 and +0.05.

    Returns
    -------
    Verdict
        reproduced when both fly the horizon, partly when one does.
    """
    flew = [r for r in (case1, case2) if r.flew]
    txt = "; ".join(f"{r.label}: {r.status} at {r.t_end_s:.4g} s, peak |omega| {r.peak_abs_omega:.3g}"
                    for r in (case1, case2))  # fmt: skip
    if len(flew) == 2:
        return Verdict(REPRODUCED, txt)
    if flew:
        return Verdict(PARTLY, txt)
    return Verdict(NOT_REPRODUCED, txt)


def verdict_signs(success: Mapping[str, Mapping[str, float]], pca: str, ccb: str,
                  feasible: Mapping[str, bool] | None = None) -> Verdict:  # fmt: skip
    """Claim (Theorem 1, Remark 3): PCA handles every pattern of the unknown directions; CCB does not.

    ``success`` maps controller -> pattern -> success rate in [0, 100]; ``feasible`` maps pattern -> whether a
    perfect tracker could fly it. Only feasible patterns count (none can be flown otherwise).

    Parameters
    ----------
    success : mapping
        Controller name -> pattern -> success rate [%].
    pca, ccb : str
        Names of the proposed controller and of the conventional baseline in ``success``.
    feasible : mapping, optional
        Pattern -> feasible for a perfect tracker (default: every pattern counts).

    Returns
    -------
    Verdict
        reproduced when PCA flies every feasible pattern in every sample, partly when it flies some.
    """
    pats = [k for k in success.get(pca, {}) if feasible is None or feasible.get(k, True)]
    skipped = len(success.get(pca, {})) - len(pats)
    ok = sum(1 for k in pats if success[pca][k] >= 100.0)
    okc = sum(1 for k in pats if success.get(ccb, {}).get(k, 0.0) >= 100.0)
    if not pats:
        return Verdict(NOT_REPRODUCED, f"none of the {skipped} patterns can be flown even by a perfect tracker, so the "
                                       "claim cannot be tested on this scenario")  # fmt: skip
    txt = f"of the {len(pats)} patterns a perfect tracker can fly, {pca} flies {ok} and {ccb} {okc}"
    if skipped:
        txt += f" ({skipped} patterns are infeasible for any controller)"
    if pats and ok == len(pats):
        return Verdict(REPRODUCED, txt)
    if ok:
        return Verdict(PARTLY, txt)
    return Verdict(NOT_REPRODUCED, txt)


def verdict_directions(passed: Mapping[str, bool], text: Mapping[str, str], name: str) -> Verdict:
    """Claim (the title's): one configuration flies every case with its directions unknown, no per-case change.

    Parameters
    ----------
    passed : mapping
        Case -> whether the configuration passes it (every run flew the horizon inside every box; the rules
        of :mod:`hfvlab.reproduction.directions`).
    text : mapping
        Case -> what it flew ("7/8").
    name : str
        The configuration.

    Returns
    -------
    Verdict
        reproduced when every case passes, partly when some do, not reproduced when none does (or no case
        was flown).
    """
    if not passed:
        return Verdict(NOT_REPRODUCED, f"no case was flown with {name}")
    ok = [c for c, p in passed.items() if p]
    failed = "; ".join(f"{c}: {text[c]}" for c, p in passed.items() if not p)
    txt = f"{name} passes {len(ok)} of {len(passed)} cases" + (f"; fails {failed}" if failed else "")
    if len(ok) == len(passed):
        return Verdict(REPRODUCED, txt)
    return Verdict(PARTLY if ok else NOT_REPRODUCED, txt)


VERDICT_RULES: dict[str, str] = {
    "zero": "judged on the run with the scenario's disturbances: reproduced: it flew and the RMS of V~ and h~ over "
    "the last eighth of the horizon ([350, 400] s) are at most 0.0059 ft/s and 0.1 ft (the paper's Table I RMSE of "
    "PCA); partly: it flew and both are within 10x that; not reproduced: otherwise, or it did not fly",
    "box": "over the paper's flight and every Monte Carlo run on a draw a perfect tracker or a controller told the "
           "directions flies inside every box: reproduced when none leaves a box; partly when the paper's flight stays "
           "inside and the share of those runs inside has a 95 % lower bound of at least 95 % (or no Monte Carlo run "
           "covers the configuration); otherwise not reproduced",
    "bounded": "reproduced: the run flew and every adaptive group (omega, Psi^, ||W^||, Upsilon^) changed by at most "
    "5 % of its peak over the last quarter; partly: it flew with some group still moving; not reproduced: "
    "it did not fly",
    "cub": "reproduced: CUB flies the unfaulted vehicle (where its nominal signs are right), fails under the "
    "reversed directions, and PCA flies them; partly: CUB fails under the reversal but also on the unfaulted vehicle "
    "(its failure does not isolate the directions), or PCA fails too; not reproduced: CUB flies under the reversal",
    "effort": "compared only between flights of the whole horizon inside the boxes: on the paper's scenario when both "
    "fly it, otherwise over the manoeuvre-suite flights both flew (median ratio PCA/CCB per index); the indices: "
    "Table I's four (MACA of Phi, Phi', de, de'), a rate only where it does not depend on the step (over the suite, "
    "the flights where the same flight at auto and at DOPRI5 1e-11 gives it within 1 %; on the paper's fixed-step "
    "run, the rate of the inputs' 0.1 s means); an index counts as lower when its ratio is below 0.99; reproduced: "
    "all four lower for PCA; partly: some; not reproduced: none, or no common flight",
    "fig7": "reproduced: both cases (every omega_i(0) = -0.05 and +0.05) fly the horizon; partly: one does; not "
    "reproduced: neither",
    "signs": "reproduced: PCA flies every design-model sign pattern a perfect tracker can fly; partly: some; not "
    "reproduced: none",
    "directions": "reproduced: the configuration passes every case of the case table (as printed: the four fault "
    "patterns of paper-v1); partly: some cases; not reproduced: none",
}
"""What each verdict level requires, per claim (quoted in the report)."""


# ---- Table I ----------------------------------------------------------------------------------------


def write_table1(rows: Sequence[Mapping[str, Any]], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``table1.csv`` and ``table1.md``: ours (each configuration) and the paper's, side by side.

    ``rows``: mappings with keys ``configuration``, ``controller``, ``status``, ``t_end_s`` and the
    :data:`METRIC_KEYS`. The paper's rows are appended with configuration ``paper (Table I)``.

    Parameters
    ----------
    rows : sequence of mapping
        Our rows (missing keys are written empty).
    out_dir : str or Path
        Folder (created if needed).

    Returns
    -------
    csv_path, md_path : Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = ["source", "configuration", "controller", "status", "t_end_s", "flew_inside_boxes", *METRIC_KEYS]
    table: list[dict[str, Any]] = [{"source": "hfvlab", "horizon_s": r.get("horizon_s", ""),
                                    **{k: r.get(k, "") for k in cols[1:]}} for r in rows]  # fmt: skip
    for r in table:  # a run that did not fly inside the boxes to the horizon is marked and left out of comparisons
        r["flew_inside_boxes"] = r["status"] == "OK"
    for ctrl, vals in PAPER_TABLE_I.items():
        table.append({"source": "paper", "configuration": "paper (Table I)", "controller": ctrl.lower(),
                      "status": "", "t_end_s": "", **vals})  # fmt: skip
    csv_path = out / "table1.csv"
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=cols)
    w.writeheader()
    for r in table:
        w.writerow({k: r.get(k, "") for k in cols})
    atomic_write(csv_path, lambda tmp: tmp.write_text(buf.getvalue(), encoding="utf-8", newline=""))
    head = ["source", "configuration", "controller", "status", "flown [s]", "flew the horizon inside the boxes", "IAE V~", "ITAE V~", "RMSE V~",
            "IAE h~", "ITAE h~", "RMSE h~", "MACA Phi", "MACA Phi'", "MACA de [deg]", "MACA de' [deg/s]"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in table:
        cells: list[str] = [str(r["source"]), str(r["configuration"]), str(r["controller"]), str(r["status"]),
                            _cell(r["t_end_s"]),
                            _flight_cell(r)]  # fmt: skip
        cells += [_cell(r[k]) for k in METRIC_KEYS]
        lines.append("| " + " | ".join(cells) + " |")
    md_path = out / "table1.md"
    atomic_write_text(
        md_path,
        "Table I: IAE, ITAE, RMSE of V~ [ft/s] and h~ [ft], MACA of Phi, Phi', de, de' (D22), over the time each "
        "run flew; the paper's values as printed (D21). A run that did not fly the horizon inside the boxes is marked "
        "(*no*: it ended early, so its indices cover a shorter flight, or it left a box and flew on without a "
        "barrier): it is not comparable with the others and is left out of every effort comparison.\n\n"
        + "\n".join(lines)
        + "\n",
    )
    return csv_path, md_path


def _flight_cell(r: Mapping[str, Any]) -> str:
    """Whether a row's run flew its horizon inside the boxes, and if not how it ended."""
    if r["source"] == "paper":
        return ""
    if r["flew_inside_boxes"]:
        return "yes"
    horizon = r.get("horizon_s", "")
    if isinstance(horizon, float) and isinstance(r["t_end_s"], float) and r["t_end_s"] >= horizon - 1e-9:
        return "**no: left a box, flew on**"
    return f"**no: ended at {_cell(r['t_end_s'])} s**"


def _cell(v: Any) -> str:
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.4g}"
    return str(v)
