"""The effort verdict: step-independent rate indices (analytic signals, a flight at two integrations, the committed
table flown again) and the rule (all lower: reproduced; some: partly; none: not reproduced)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hfvlab.metrics import RATE_WINDOW_S, rate_indices, window_means, windowed_rate
from hfvlab.reproduction.verdicts import NOT_REPRODUCED, PARTLY, REPRODUCED, RunSummary, effort_rule, verdict_effort


def _tv(t: np.ndarray, u: np.ndarray) -> float:
    """Table I's rate index on samples: their total variation over the flown time."""
    return float(np.sum(np.abs(np.diff(u)))) / float(t[-1] - t[0])


# ---- the index on analytic signals ------------------------------------------------------------------------------


def test_window_means_are_the_exact_means_of_a_sine():
    A, om, w = 1.5, 2 * math.pi * 0.37, 0.1
    t = np.linspace(0.0, 20.0, 200_001)
    k = np.arange(200)
    exact = A * (np.cos(om * k * w) - np.cos(om * (k + 1) * w)) / (om * w)  # (1/w) int_{kw}^{(k+1)w} A sin(om s) ds
    assert window_means(t, A * np.sin(om * t), w) == pytest.approx(exact, abs=1e-8)


@pytest.mark.parametrize("f_hz", [0.05, 0.1, 0.5])
def test_windowed_rate_of_a_sine_is_its_total_variation(f_hz):
    """A sin(2 pi f t) varies by 4 A per period; the 0.1 s means fall short by at most (omega w)^2 / 6 (the closed
    form: 2 A (1 - sin(omega w) / (omega w)) at each extremum)."""
    A, T = 2.0, 100.0
    om, w = 2 * math.pi * f_hz, RATE_WINDOW_S
    t = np.linspace(0.0, T, 400_001)
    r = windowed_rate(t, A * np.sin(om * t))
    exact = 4 * A * f_hz
    assert r <= exact * (1 + 1e-9)
    assert exact - r <= exact * (om * w) ** 2 / 6 + 1e-9
    assert _tv(t, A * np.sin(om * t)) == pytest.approx(exact, rel=1e-6)  # the samples' own, for comparison


def test_windowed_rate_counts_a_ramp_a_jump_and_the_start_in_full():
    t = np.linspace(0.0, 10.0, 10_001)
    up = np.where(t < 3.0, 0.2 * t, 1.6)  # from 0 a ramp to 0.6, then a jump to 1.6: monotone, varies by 1.6
    assert windowed_rate(t, up) == pytest.approx(1.6 / 10.0, rel=1e-9)
    assert windowed_rate(t, 5.0 + 0.0 * t) == pytest.approx(0.0, abs=1e-12)
    # a reversal after the ramp (0.6 -> -1): 2.2 less at most twice what the ramp varies in one window (0.02)
    back = np.where(t < 3.0, 0.2 * t, -1.0)
    assert 2.2 - 2 * 0.02 <= windowed_rate(t, back) * 10.0 <= 2.2


def test_step_chatter_moves_the_samples_total_variation_not_the_windowed_rate():
    """The ablation on a known signal: a step-to-step wiggle of +-a on every sample (what a fixed step leaves in a
    steep robust term) adds 2 a per step to Table I's index and nothing to the means' (an even number of samples
    per window)."""
    h, a = 1e-3, 3e-4
    t = np.arange(0.0, 50.0 + h / 2, h)
    clean = 0.3 * np.sin(2 * math.pi * 0.2 * t)
    wiggly = clean + a * (-1.0) ** np.arange(t.size)
    assert _tv(t, wiggly) > 2 * _tv(t, clean)  # 0.6 per second against 0.24
    assert windowed_rate(t, wiggly) == pytest.approx(windowed_rate(t, clean), rel=1e-3)


def test_windowed_rate_is_the_same_from_finer_samples():
    """The index is a property of the signal, not of its sampling: 1 ms and 10 ms samples of the same smooth signal
    give the same value within 1e-4 (relative)."""
    f = lambda t: 0.1 * np.sin(0.7 * t) + 0.02 * np.cos(3.1 * t) + 0.01 * t  # noqa: E731
    fine, coarse = np.linspace(0.0, 60.0, 60_001), np.linspace(0.0, 60.0, 6_001)
    assert windowed_rate(coarse, f(coarse)) == pytest.approx(windowed_rate(fine, f(fine)), rel=1e-4)


@pytest.mark.parametrize(
    "t, u, w",
    [(np.array([0.0]), np.array([1.0]), 0.1), (np.array([0.0, 0.0, 1.0]), np.zeros(3), 0.1),
     (np.linspace(0, 1, 5), np.zeros(4), 0.1), (np.linspace(0, 1, 5), np.zeros(5), 0.0),
     (np.linspace(0, 1, 5), np.zeros(5), math.nan)],
)  # fmt: skip
def test_window_means_refuse_bad_input(t, u, w):
    with pytest.raises(ValueError, match="window_means"):
        window_means(t, u, w)


def test_rate_indices_units():
    t = np.linspace(0.0, 10.0, 1001)
    r = rate_indices(t, 0.1 * t / 10.0, np.radians(2.0) * t / 10.0)  # Phi 0 -> 0.1, de 0 -> 2 deg over 10 s
    assert r["MACA_Phi_rate_w"] == pytest.approx(0.01) and r["MACA_de_rate_deg_w"] == pytest.approx(0.2)


# ---- the index on a flight: two integrations ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def hold_flights():
    """pca-repro on the manoeuvre suite's hold with Phi reversed, elevator reversed, at ``auto`` and at RK4 1e-3 s."""
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.sim.simulate import simulate

    plan = load_plan("manoeuvres-v1")
    i = next(k for k in range(plan.samples) if plan.sample(k).pattern == "Phi- de- hold")
    sc = plan.sample(i).scenario
    cfg = next(c for c in plan.controllers if c.name == "pca-repro").config
    return {s: simulate(sc.with_simulation(**kw), cfg) for s, kw in
            (("auto", {"method": "auto", "record_dt_s": 0.01}),
             ("rk4", {"method": "rk4", "dt_s": 1e-3, "record_every": 10}))}  # fmt: skip


def test_windowed_rate_is_step_independent_where_table_i_rate_is_not(hold_flights):
    """The same flight at the campaigns' integration and at RK4 with the paper's step: Table I's rates move by a
    factor of 3.3 (Phi) and by 23 % (de), RK4 oscillating from step to step in the velocity loop's boundary layer; the
    0.1 s means' by under 2 % (Phi, measured 0.97 %) and 1 % (de, measured 0)."""
    a, b = hold_flights["auto"], hold_flights["rk4"]
    assert a.ok and b.ok
    ra, rb = (rate_indices(r.t, r["Phi"], r["de"]) for r in (a, b))
    assert b.metrics["MACA_Phi_rate"] > 2.5 * a.metrics["MACA_Phi_rate"]
    assert b.metrics["MACA_de_rate_deg"] > 1.1 * a.metrics["MACA_de_rate_deg"]
    assert rb["MACA_Phi_rate_w"] == pytest.approx(ra["MACA_Phi_rate_w"], rel=0.02)
    assert rb["MACA_de_rate_deg_w"] == pytest.approx(ra["MACA_de_rate_deg_w"], rel=0.01)
    # and the campaigns' integration is converged: its Table I rate of Phi and the means' agree within 0.1 %
    assert ra["MACA_Phi_rate_w"] == pytest.approx(a.metrics["MACA_Phi_rate"], rel=1e-3)


def test_the_committed_rates_table_is_its_flights():
    """A row of the committed table flown again gives its numbers (1e-9), and its ``auto`` flight is the committed
    campaign row's (the same Table I indices, to 1e-9)."""
    import importlib.util
    from pathlib import Path

    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction.baselines import load_rates
    from hfvlab.reproduction.record import record_file

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "effort_rates.py"
    spec = importlib.util.spec_from_file_location("effort_rates", path)
    assert spec is not None and spec.loader is not None
    er = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(er)
    table = load_rates()
    assert table is not None
    row = table[(table["controller"] == "pca-search") & (table["integration"] == "auto")].iloc[0]
    again = er.fly(row["campaign"], row["controller"], int(row["sample"]), "auto")
    assert again["flight_key"] == row["flight_key"]
    for k in (*er.TABLE_MACA, "MACA_Phi_rate_w", "MACA_de_rate_deg_w"):
        assert again[k] == pytest.approx(float(row[k]), rel=1e-9), k
    committed = pd.read_parquet(record_file(load_plan(row["campaign"])))
    c = committed[committed["flight_key"] == row["flight_key"]].iloc[0]
    for k in er.TABLE_MACA:
        assert float(c[k]) == pytest.approx(float(row[k]), rel=1e-9), k


# ---- the rule ---------------------------------------------------------------------------------------------------

KEYS = ("MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg")
RATES = ("MACA_Phi_rate", "MACA_de_rate_deg")


def _run(label: str = "pca", status: str = "OK", t_end: float = 400.0, metrics=None, rates=None) -> RunSummary:
    m = {"MACA_Phi": 0.4, "MACA_Phi_rate": 0.01, "MACA_de_deg": 12.0, "MACA_de_rate_deg": 0.1} if metrics is None \
        else metrics  # fmt: skip
    r = {"MACA_Phi_rate_w": 0.008, "MACA_de_rate_deg_w": 0.05} if rates is None else rates
    return RunSummary(label=label, status=status, t_end_s=t_end, horizon_s=400.0, metrics=m, rates=r)


def test_effort_rule_all_some_none():
    assert effort_rule(dict.fromkeys(KEYS, 0.5))[0] == REPRODUCED
    trim = {"MACA_Phi": 1.00004, "MACA_Phi_rate": 0.39, "MACA_de_deg": 0.9999, "MACA_de_rate_deg": 0.28}
    level, lower, rest = effort_rule(trim)
    assert (level, lower, rest) == (PARTLY, ["MACA_Phi_rate", "MACA_de_rate_deg"], ["MACA_Phi", "MACA_de_deg"])
    assert effort_rule(dict.fromkeys(KEYS, 1.005))[0] == NOT_REPRODUCED  # equal within 1 % is not lower
    assert effort_rule(dict.fromkeys(KEYS, 2.0))[0] == NOT_REPRODUCED
    assert effort_rule(dict(dict.fromkeys(KEYS, 0.5), MACA_Phi=0.995))[0] == PARTLY  # 0.5 % lower: within 1 %
    assert effort_rule(dict(dict.fromkeys(KEYS, 0.5), MACA_de_rate_deg=math.nan))[0] == PARTLY  # unknown: not lower
    assert effort_rule({k: 0.5 for k in KEYS[:3]})[0] == PARTLY  # missing: not lower


def test_verdict_effort_on_the_papers_scenario_judges_the_rates_of_the_means():
    half = {k: v * 0.5 for k, v in _run().metrics.items()}
    means_half = {"MACA_Phi_rate_w": 0.004, "MACA_de_rate_deg_w": 0.025}
    assert verdict_effort(_run(metrics=half, rates=means_half), _run("ccb")).level == REPRODUCED
    # Table I's rates lower on the fixed-step run, the means' not: the amplitudes only
    v = verdict_effort(_run(metrics=half), _run("ccb"))
    assert v.level == PARTLY and "lower for PCA on 2 of 4" in v.evidence
    # the means' rates not known (a recording coarser than the window): not lower
    assert verdict_effort(_run(metrics=half, rates={}), _run("ccb")).level == PARTLY
    more = {k: v * 2 for k, v in _run().metrics.items()}
    assert verdict_effort(_run(metrics=more, rates={"MACA_Phi_rate_w": 1.0, "MACA_de_rate_deg_w": 1.0}),
                          _run("ccb")).level == NOT_REPRODUCED  # fmt: skip
    assert verdict_effort(_run(), _run("ccb", status="NUSSBAUM_OVERFLOW", t_end=1.5)).level == NOT_REPRODUCED


def test_verdict_effort_over_common_flights_judges_the_converged_rates():
    ccb_fail = _run("ccb", status="NUSSBAUM_OVERFLOW", t_end=1.5)
    half = {"common": 6, "median": dict.fromkeys(KEYS, 0.5), "converged": dict.fromkeys(RATES, 0.5)}
    assert verdict_effort(_run(), ccb_fail, half).level == REPRODUCED
    trim = {"common": 13, "median": {"MACA_Phi": 1.00004, "MACA_Phi_rate": 0.39, "MACA_de_deg": 0.9999,
                                     "MACA_de_rate_deg": 0.28}, "converged": {"MACA_Phi_rate": 0.39,
                                                                              "MACA_de_rate_deg": 0.28}}  # fmt: skip
    v = verdict_effort(_run(), ccb_fail, trim)
    assert v.level == PARTLY
    assert "MACA_Phi 1 (equal within 1 %)" in v.evidence and "MACA_Phi_rate 0.39 (lower)" in v.evidence
    # Table I's rates lower over the flights, but not shown converged in the step: not lower
    unshown = {"common": 13, "median": dict.fromkeys(KEYS, 0.5)}
    v = verdict_effort(_run(), ccb_fail, unshown)
    assert v.level == PARTLY and "MACA_de_rate_deg not shown step-independent" in v.evidence
    some = dict(half, converged={"MACA_Phi_rate": 0.5, "MACA_de_rate_deg": math.nan})
    assert verdict_effort(_run(), ccb_fail, some).level == PARTLY
    equal = {"common": 13, "median": dict.fromkeys(KEYS, 1.0), "converged": dict.fromkeys(RATES, 1.0)}
    assert verdict_effort(_run(), ccb_fail, equal).level == NOT_REPRODUCED
    assert verdict_effort(_run(), ccb_fail, {"common": 0, "median": {}}).level == NOT_REPRODUCED


# ---- effort_ratios with a table of the flights at several integrations -----------------------------------------


def _suite_rows() -> pd.DataFrame:
    rows = []
    for p, (pa, pb) in {"A": (0.4, 0.8), "B": (0.3, 0.9), "C": (0.1, 0.2)}.items():
        for c, k in (("pca", pa), ("ccb", pb)):
            rows.append({"controller": c, "pattern": p, "ok": True, "flight_key": f"{c}-{p}", "MACA_Phi": 0.3,
                         "MACA_Phi_rate": k, "MACA_de_deg": 11.0, "MACA_de_rate_deg": k * 10})  # fmt: skip
    return pd.DataFrame(rows)


def _rates_table(rows: pd.DataFrame, wobble: dict[str, float], rk4: float = 0.0) -> pd.DataFrame:
    """The rows' flights at three integrations: ``auto`` as the rows, DOPRI5 1e-11 off by ``wobble`` (per flight
    key), RK4 off by ``rk4``; the rates of the means equal Table I's."""
    out = []
    for _, r in rows.iterrows():
        for integ, f in (
            ("auto", 1.0),
            ("dopri5 1e-11", 1.0 + wobble.get(r["flight_key"], 0.0)),
            ("rk4 1e-3", 1 + rk4),
        ):
            rate = {"MACA_Phi_rate": r["MACA_Phi_rate"] * f, "MACA_de_rate_deg": r["MACA_de_rate_deg"] * f}
            out.append({"flight_key": r["flight_key"], "integration": integ, "MACA_Phi": r["MACA_Phi"],
                        "MACA_de_deg": r["MACA_de_deg"], **rate, "MACA_Phi_rate_w": rate["MACA_Phi_rate"],
                        "MACA_de_rate_deg_w": rate["MACA_de_rate_deg"]})  # fmt: skip
    return pd.DataFrame(out)


def test_effort_ratios_keep_the_rates_converged_in_the_step():
    from hfvlab.reproduction.baselines import effort_ratios

    rows = _suite_rows()
    r = effort_ratios(rows, "pca", "ccb", rates=_rates_table(rows, {}, rk4=0.4))
    assert r["common"] == 3 and r["rated"]["MACA_Phi_rate"] == 3 and r["rated"]["MACA_de_rate_deg_w"] == 3
    assert r["converged"]["MACA_Phi_rate"] == pytest.approx(0.5)  # ratios 0.5, 1/3, 0.5
    assert r["spread"]["MACA_Phi_rate"] == pytest.approx(0.4) and r["spread"]["converged MACA_Phi_rate"] == 0.0
    # flight B's CCB moves by 5 % between the accurate integrations: B is left out (ratios 0.5, 0.5)
    r = effort_ratios(rows, "pca", "ccb", rates=_rates_table(rows, {"ccb-B": 0.05}))
    assert r["rated"]["MACA_Phi_rate"] == 2 and r["converged"]["MACA_Phi_rate"] == pytest.approx(0.5)
    assert r["spread"]["converged MACA_Phi_rate"] == pytest.approx(0.05)
    # within 1 %: kept
    assert effort_ratios(rows, "pca", "ccb", rates=_rates_table(rows, {"ccb-B": 0.005}))["rated"]["MACA_Phi_rate"] == 3
    # a table of other flights (its Table I amplitudes are not the rows'): nothing is taken from it
    stale = _rates_table(rows, {}).assign(MACA_Phi=0.31)
    r = effort_ratios(rows, "pca", "ccb", rates=stale)
    assert r["rated"]["MACA_Phi_rate"] == 0 and math.isnan(r["converged"]["MACA_Phi_rate"])
    r = effort_ratios(rows, "pca", "ccb", rates=None)
    assert math.isnan(r["converged"]["MACA_de_rate_deg"]) and r["median"]["MACA_Phi"] == pytest.approx(1.0)


def test_effort_verdict_on_the_committed_suite():
    """The committed campaigns and flights table: the amplitudes are equal within 1 % (the trim each manoeuvre
    needs), both rates are converged (within 0.5 %) on every flight both flew and lower for PCA: partly."""
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction import baselines as bl
    from hfvlab.reproduction.record import record_file

    suite = pd.concat([pd.read_parquet(record_file(load_plan(p))) for p in ("manoeuvres-v1", "baselines-v1")],
                      ignore_index=True)  # fmt: skip
    ccb_fail = _run("ccb-repro", status="CONSTRAINT_VIOLATED", t_end=0.5, metrics={}, rates={})
    for pca in ("pca-repro", "pca-search"):
        r = bl.effort_ratios(suite, pca, "ccb-repro")
        assert r["common"] == 13 and r["rated"]["MACA_Phi_rate"] == 13 and r["rated"]["MACA_de_rate_deg"] == 13
        assert abs(r["median"]["MACA_Phi"] - 1) < 0.01 and abs(r["median"]["MACA_de_deg"] - 1) < 0.01
        assert r["converged"]["MACA_Phi_rate"] < 0.99 and r["converged"]["MACA_de_rate_deg"] < 0.99
        assert r["spread"]["converged MACA_Phi_rate"] < 5e-3 and r["spread"]["converged MACA_de_rate_deg"] < 5e-3
        assert verdict_effort(_run(pca), ccb_fail, r).level == PARTLY
