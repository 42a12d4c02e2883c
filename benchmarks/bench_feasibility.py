"""The feasibility check: the compiled Newton loop against the same source run by the interpreter.

    python benchmarks/bench_feasibility.py [--draws N]

Checks the first N draws of ``mc-directions-v1`` (400 s at the campaigns' 1 s grid, two passes: about 800
Newton solves each) both ways, in this process, alternating, and prints the time per check and the ratio;
it also asserts that both give the same report (needed signals to the last bit). The interpreted loop is the
baseline, measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=5)
    args = ap.parse_args()
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.feasibility import check_feasibility

    plan = load_plan("mc-directions-v1")
    check_feasibility(plan.sample(0).scenario, grid_dt=1.0)  # compile or load the loop once
    wall = {True: 0.0, False: 0.0}
    for i in range(args.draws):
        sc = plan.sample(i).scenario
        reports = {}
        for compiled in (True, False):
            t0 = time.perf_counter()
            reports[compiled] = check_feasibility(sc, grid_dt=1.0, compiled=compiled)
            wall[compiled] += time.perf_counter() - t0
        for name, a in reports[True].needed.items():
            np.testing.assert_array_equal(a, reports[False].needed[name], err_msg=name)
    n = args.draws
    print(f"feasibility check, {n} draws of mc-directions-v1 (1 s grid): compiled {wall[True] / n:.3f} s, "
          f"interpreted {wall[False] / n:.3f} s per check: {wall[False] / wall[True]:.1f}x (same reports)")


if __name__ == "__main__":
    main()
