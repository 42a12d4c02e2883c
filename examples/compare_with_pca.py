"""Compare a user's plug-in controller with the paper's PCA on the nominal and the faulted scenario.

    python examples/compare_with_pca.py [--horizon 400] [--out compare-results]

Flies the known-sign PI baseline of ``examples/pi_baseline.py``, the as-printed ``pca`` and the
reproduction ``pca-repro`` on ``paper-nominal-v1`` (no faults, no uncertainty), ``paper-v1`` (both
actuators reversed, +-20 % uncertainty, disturbances) and ``paper-repro-v1`` (the scenario the
reproduction configuration was made for: paper-v1 with a feasible uncertainty draw), prints status
and indices, and writes the tracking figure of each scenario (Fig. 4 style). Expect each controller
to fail somewhere: the known-sign law cannot handle the reversed actuators, and pca-repro handles
only the reversed elevator (docs/reproduction.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hfvlab.control.plugin import load_plugin
from hfvlab.plotting.figures import plot_tracking
from hfvlab.plotting.style import close, save
from hfvlab.sim.simulate import simulate

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> dict[str, dict[str, object]]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--horizon", type=float, default=None, help="shorten the flights [s]")
    ap.add_argument("--out", type=Path, default=Path("compare-results"))
    args = ap.parse_args(argv)
    pi = load_plugin(f"{HERE / 'pi_baseline.py'}:PIBaseline")
    table: dict[str, dict[str, object]] = {}
    for sid in ("paper-nominal-v1", "paper-v1", "paper-repro-v1"):
        results = {}
        for label, ctrl in (("pi-baseline", pi), ("pca", "pca"), ("pca-repro", "pca-repro")):
            res = simulate(sid, ctrl, horizon=args.horizon)
            results[label] = res
            m = res.metrics
            table[f"{sid}/{label}"] = {"status": res.status.name, "t_end_s": res.t_end_s, **m}
            print(f"{sid:17s} {label:12s} {res.status.name:20s} flown {res.t_end_s:8.3f} s  "
                  f"IAE_V {m['IAE_V']:9.4g}  IAE_h {m['IAE_h']:9.4g}  MACA_de {m['MACA_de_deg']:7.4g} deg"
                  + (f"   ({res.failure.message})" if res.failure else ""))  # fmt: skip
        fig = plot_tracking(results)
        save(fig, args.out / f"tracking_{sid}")
        close(fig)
    print(f"figures in {args.out}/")
    return table


if __name__ == "__main__":
    main()
