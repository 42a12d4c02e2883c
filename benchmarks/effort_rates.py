"""The effort verdict's flights flown again at three integrations: the rate indices of Table I against the
step-independent ones (:func:`hfvlab.metrics.rate_indices`), per flight.

    python benchmarks/effort_rates.py [--out PATH] [--check] [--only NAME ...]

The flights: every (fault pattern, manoeuvre) of the manoeuvre suite that a PCA preset (``pca-repro``,
``pca-search``, ``pca-guarded``, from ``manoeuvres-v1``) and ``ccb-repro`` (from ``baselines-v1``) both flew to the horizon inside
the boxes, as the committed tables of those campaigns record (:func:`hfvlab.reproduction.baselines.effort_ratios`).
Each is flown with the campaign's own scenario (its draw, pattern, manoeuvre and stop rule) at

- ``auto``: DOPRI5 at tolerance 1e-9, the campaigns' integration (its indices must equal the committed row's);
- ``dopri5 1e-11``: the same method at a tolerance 100 times tighter;
- ``rk4 1e-3``: fixed-step RK4 at the paper's step (D8),

all recorded every 0.01 s. Per flight and integration it writes the MACA indices of the loop (Table I's: the rate
index is the total variation of the input over the accepted steps) and the rate indices of the inputs' 0.1 s
means (``MACA_Phi_rate_w``, ``MACA_de_rate_deg_w``) into the committed table
``src/hfvlab/data/effort/suite-rates-v1.csv`` (default ``--out``), which the effort verdict reads; it prints
each index's largest relative spread over the integrations. ``--check`` writes nothing: it flies the table's
flights again and fails when a value differs from the committed one by more than 1e-9 (relative). ``--only``
flies the named controllers' flights and keeps the table's other rows (how ``pca-guarded``'s were added). 117
flights: 20 minutes on a 2-core machine shared with other work.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

SETTINGS = {
    "auto": {"method": "auto", "record_dt_s": 0.01},
    "dopri5 1e-11": {"method": "dopri5", "tolerance": 1e-11, "record_dt_s": 0.01},
    "rk4 1e-3": {"method": "rk4", "dt_s": 1e-3, "record_every": 10},
}
"""The integrations each flight is flown with (``hfvlab.scenarios.Scenario.with_simulation`` changes)."""
PAIRS = (("manoeuvres-v1", ("pca-repro", "pca-search", "pca-guarded")), ("baselines-v1", ("ccb-repro",)))
"""The campaigns whose committed tables hold the flights, and the controllers taken from each."""
TABLE_MACA = ("MACA_Phi", "MACA_de_deg", "MACA_Phi_rate", "MACA_de_rate_deg")


def common_flights() -> list[tuple[str, str, int, str]]:
    """``(campaign, controller, sample, pattern)`` of every flight the effort verdict compares."""
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction import baselines as bl
    from hfvlab.reproduction.record import record_file

    frames = {pid: pd.read_parquet(record_file(load_plan(pid))) for pid, _ in PAIRS}
    suite = pd.concat(frames.values(), ignore_index=True)
    patterns: dict[str, None] = {}
    for pca in PAIRS[0][1]:
        patterns.update(dict.fromkeys(bl.effort_ratios(suite, pca, "ccb-repro", rates=None)["samples"]))
    out = []
    for pid, names in PAIRS:
        df = frames[pid]
        for name in names:
            for pattern in patterns:
                row = df[(df["controller"] == name) & (df["pattern"] == pattern)].iloc[0]
                out.append((pid, name, int(row["sample"]), pattern))
    return out


def fly(pid: str, name: str, sample: int, setting: str) -> dict:
    """One flight of the table: its key, status and indices."""
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.campaigns.run import flight_key
    from hfvlab.metrics import rate_indices
    from hfvlab.sim.simulate import simulate

    plan = load_plan(pid)
    sc = plan.sample(sample).scenario
    entry = next(c for c in plan.controllers if c.name == name)
    res = simulate(sc.with_simulation(**SETTINGS[setting]), entry.config)
    row = {"campaign": pid, "controller": name, "sample": sample, "pattern": plan.sample(sample).pattern,
           "flight_key": flight_key(sc, entry.config), "integration": setting, "status": res.status.name,
           "t_end_s": res.t_end_s, "steps": int(res.meta["integration"].get("steps", 0))}  # fmt: skip
    row.update({k: res.metrics[k] for k in TABLE_MACA})
    row.update(rate_indices(res.t, res["Phi"], res["de"]))
    return row


def spread(table: pd.DataFrame, key: str) -> float:
    """The largest relative spread of index ``key`` over the integrations of a flight, over every flight."""
    g = table.groupby("flight_key")[key]
    return float(((g.max() - g.min()) / g.min().abs()).max())


def main(argv: list[str] | None = None) -> int:
    from hfvlab.files import atomic_write
    from hfvlab.reproduction.baselines import RATES_TABLE

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=RATES_TABLE)
    ap.add_argument("--check", action="store_true", help="fly the committed table's flights again and compare")
    ap.add_argument("--only", nargs="+", metavar="NAME",
                    help="fly only these controllers' flights; the table's other rows are kept as they are")
    a = ap.parse_args(argv)
    rows = []
    kept = None
    if a.only:
        old = pd.read_csv(a.out)
        kept = old[~old["controller"].isin(a.only)]
    t0 = time.perf_counter()
    for pid, name, sample, pattern in common_flights():
        if kept is not None and name not in a.only:
            continue
        for setting in SETTINGS:
            rows.append(fly(pid, name, sample, setting))
            r = rows[-1]
            print(f"{name:10s} {pattern:28s} {setting:13s} {r['status']:4s} Phi' {r['MACA_Phi_rate']:.5g} "
                  f"(w {r['MACA_Phi_rate_w']:.5g})  de' {r['MACA_de_rate_deg']:.5g} (w {r['MACA_de_rate_deg_w']:.5g})"
                  f"  [{time.perf_counter() - t0:.0f} s]", flush=True)  # fmt: skip
    table = pd.DataFrame(rows)
    if kept is not None:
        table = pd.concat([kept, table], ignore_index=True)
    keys = [*TABLE_MACA, "MACA_Phi_rate_w", "MACA_de_rate_deg_w"]
    for ctl, sub in table.groupby("controller", sort=False):
        print(f"{ctl}: largest spread over the integrations: "
              + ", ".join(f"{k} {spread(sub, k) * 100:.3g} %" for k in keys))  # fmt: skip
        tight = sub[sub["integration"] != "rk4 1e-3"]
        print(f"{ctl}: auto against dopri5 1e-11: " + ", ".join(f"{k} {spread(tight, k) * 100:.3g} %" for k in keys))
    if a.check:
        old = pd.read_csv(a.out)
        bad = 0
        for k in keys:
            x, y = old[k].to_numpy(float), table[k].to_numpy(float)
            rel = np.abs(x - y) / np.maximum(np.abs(x), 1e-300)
            bad += int((rel > 1e-9).sum())
        same = list(old["flight_key"]) == list(table["flight_key"])
        print("check:", "the committed table is flown again" if bad == 0 and same else f"{bad} values differ")
        return 0 if bad == 0 and same else 1
    a.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(a.out, lambda tmp: table.to_csv(tmp, index=False, float_format="%.17g"))
    print(f"wrote {a.out} ({len(table)} rows, {math.ceil(time.perf_counter() - t0)} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
