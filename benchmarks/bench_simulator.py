"""Speed of the compiled closed-loop simulator, measured in one run on this machine.

    python benchmarks/bench_simulator.py [--quick]

Measures
- cold compilation (fresh Numba cache) and cached start-up, each in a new process;
- the wall time of a 400 s closed-loop run after compilation (PCA that flies the whole horizon),
  best of five;
- the same closed loop (the readable twin) integrated by scipy.integrate.solve_ivp (RK45,
  max_step 1e-2) over a shorter horizon, best of five, scaled to 400 s;
and prints the ratios: compiled vs SciPy (target >= 100x) and compiled vs real time (target >= 300x).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPEATS = 5  # both sides: the minimum of repeated timings, the machine's speed drifts by 10-20 %
_CHILD = """
import sys, time
sys.path.insert(0, {here!r})
t0 = time.perf_counter()
from _configs import flying
from hfvlab.sim.simulate import simulate
sc, cfg = flying()
t1 = time.perf_counter()
r = simulate(sc, cfg, horizon=0.01)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def _child_startup(cache_dir: str) -> tuple[float, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", _CHILD.format(here=str(HERE))], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    imp, first = (float(v) for v in out.stdout.split())
    return imp, first


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="shorter SciPy horizon (2 s instead of 20 s)")
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from hfvlab.sim.setup import build
    from hfvlab.sim.simulate import simulate_closed_loop
    from hfvlab.sim.twin import ReadableClosedLoop

    from _configs import flying

    results: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        imp, cold = _child_startup(cache)
        _, cached = _child_startup(cache)
    results["import_s"] = imp
    results["cold_compile_s"] = cold
    results["cached_startup_s"] = cached
    print(f"import hfvlab + build:            {imp:8.2f} s")
    print(f"first run, cold Numba cache:      {cold:8.2f} s  (compilation)")
    print(f"first run, cached:                {cached:8.2f} s  (loading the cache)")

    sc, cfg = flying()
    cl = build(sc, cfg)
    simulate_closed_loop(build(sc.with_simulation(horizon_s=0.01), cfg))  # compile / load in this process
    walls = []
    for _ in range(REPEATS):
        res = simulate_closed_loop(cl)
        walls.append(res.meta["wall_time_s"])
    wall = min(walls)
    assert res.ok and abs(res.t_end_s - 400.0) < 1e-9, res.status
    results["compiled_400s_wall_s"] = wall
    results["realtime_ratio"] = 400.0 / wall
    print(f"compiled 400 s run (best of {REPEATS}):   {wall:8.3f} s  = {400.0 / wall:7.0f}x real time"
          "  (target >= 300x)")  # fmt: skip

    from scipy.integrate import solve_ivp

    horizon = 2.0 if args.quick else 20.0
    f = ReadableClosedLoop(cl)
    scipy_walls = []
    for _ in range(REPEATS):  # best of REPEATS, like the compiled run
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0.0, horizon), cl.x0, method="RK45", max_step=1e-2, rtol=1e-6, atol=1e-9)
        scipy_walls.append(time.perf_counter() - t0)
        assert sol.success, sol.message
    scipy_wall = min(scipy_walls)
    scaled = scipy_wall * 400.0 / horizon
    results["scipy_horizon_s"] = horizon
    results["scipy_wall_s"] = scipy_wall
    results["scipy_scaled_400s_s"] = scaled
    results["scipy_rhs_evals"] = float(sol.nfev)
    results["speedup_vs_scipy"] = scaled / wall
    print(f"SciPy RK45 (max_step 1e-2) on the readable twin, {horizon:g} s (best of {REPEATS}): {scipy_wall:.2f} s "
          f"({sol.nfev} evaluations) -> {scaled:.0f} s for 400 s")  # fmt: skip
    print(f"compiled vs SciPy:                {scaled / wall:8.0f}x  (target >= 100x)")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
