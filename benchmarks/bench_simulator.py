"""Speed of the compiled closed-loop simulator, measured in one run on this machine.

    python benchmarks/bench_simulator.py [--json FILE]

Measures
- cold compilation (fresh Numba cache) and cached start-up, each in a new process;
- the wall time of a complete 400 s flight (``pca-repro-v1`` on ``paper-repro-v1``, which flies the whole
  horizon), best of five, with the paper's fixed-step RK4 at dt = 1e-3 s and with the accuracy-controlled
  default ``auto``, interleaved, and their ratio (target: auto at least 4.5x faster) and real-time factors.

SciPy at matched accuracy and every other method and setting: ``benchmarks/work_precision.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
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
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from hfvlab.sim.setup import build
    from hfvlab.sim.simulate import simulate_closed_loop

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
    simulate_closed_loop(build(sc.with_simulation(horizon_s=0.01), cfg))  # compile / load in this process
    loops = {
        "rk4": build(sc.with_simulation(method="rk4", dt_s=1e-3), cfg),
        "auto": build(sc.with_simulation(method="auto"), cfg),
    }
    walls: dict[str, list[float]] = {k: [] for k in loops}
    for _ in range(REPEATS):  # interleaved: the machine's speed drifts from one minute to the next
        for key, cl in loops.items():
            res = simulate_closed_loop(cl)
            assert res.ok and abs(res.t_end_s - 400.0) < 1e-9, res.status
            walls[key].append(res.meta["wall_time_s"])
    for key in loops:
        wall = min(walls[key])
        results[f"{key}_400s_wall_s"] = wall
        results[f"{key}_realtime_ratio"] = 400.0 / wall
        print(f"400 s flight, {key:4s} (best of {REPEATS}):     {wall:8.3f} s  = {400.0 / wall:7.0f}x real time")
    ratio = results["rk4_400s_wall_s"] / results["auto_400s_wall_s"]
    results["auto_vs_rk4"] = ratio
    print(f"auto vs RK4 at dt = 1e-3 s:         {ratio:8.1f}x  (target >= 4.5x)")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
