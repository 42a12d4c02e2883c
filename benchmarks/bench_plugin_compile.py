"""What compiling a plug-in's closed loop costs, per integration method, against one loop holding every method.

    python benchmarks/bench_plugin_compile.py [--repeats N] [--json FILE]

Each measurement is a new process with the family's and the plant's machine code already on disk and an empty
plug-in cache (``HFVLAB_CACHE_DIR`` in a temporary folder), flying a trivial compiled step 0.3 s of
``paper-nominal-v1``; the step is compiled first (a flight at RK4), then the loop timed:

- ``every method``: the loop as one entry over :func:`hfvlab.sim.integrate.integrate`, which dispatches on the
  method at run time, so it holds RK4 and the accuracy-controlled driver with its three pairs (what every plug-in
  compiled before the loops were split);
- ``rk4``, ``dopri5``: the entry of that method alone (:data:`hfvlab.sim.integrate.DRIVERS`), what a plug-in flown
  with that method compiles now.

Reported: the best of ``--repeats`` runs of each, interleaved, and each entry's ratio to ``every method`` measured in
the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

_STEP = '''
import numpy as np
from numba import njit
from hfvlab.control.plugin import ControllerPlugin


class Hold(ControllerPlugin):
    name = "hold"
    state_names = ("int_V",)
    compiled = True

    def parameters(self, setup):
        return np.array([0.05, setup.trim_Phi, setup.trim_de_rad])

    def initial_state(self, setup):
        return np.zeros(1)

    @staticmethod
    @njit
    def step(t, xc, y, ref, p, xc_dot):
        xc_dot[0] = y[0] - ref[0]
        return p[1] - p[0] * xc[0], p[2] * SCALE
'''

_CHILD = """
import sys, time
import numpy as np
from numba import njit
from hfvlab.control.plugin import load_plugin
from hfvlab.scenarios.registry import scenario
from hfvlab.sim import simulate as S
from hfvlab.sim.closed_loop import history, plugin_rhs
from hfvlab.sim.integrate import integrate, no_jumps

which, spec = sys.argv[1], sys.argv[2]
plugin = load_plugin(spec)
sc = scenario("paper-nominal-v1")
plugin.step(0.0, np.zeros(1), np.ones(5), np.ones(6), np.ones(3), np.zeros(1))  # the step compiled apart
cl = S.prepare(sc, plugin, horizon=0.3)
t0 = time.perf_counter()
if which == "every method":
    rhs = plugin_rhs(plugin.step)

    @njit(error_model="numpy", nogil=True)
    def run(flight, rec, ws):
        return integrate(rhs, no_jumps, history, flight, rec, ws)

    S._warm_up(run, "rk4", cl.model, cl.x0, cl.xmax, cl.BOX, cl.ENV)
else:
    runner = S._plugin_runner(plugin.step, which)
    S._warm_up(runner, which, cl.model, cl.x0, cl.xmax, cl.BOX, cl.ENV)
print(time.perf_counter() - t0)
"""


def _once(which: str, folder: Path, k: int) -> float:
    step = folder / f"step_{which.replace(' ', '_')}_{k}.py"
    step.write_text(_STEP.replace("SCALE", f"{1.0 + k:.1f}"))  # a new source each time: nothing loaded from a cache
    env = {**os.environ, "HFVLAB_CACHE_DIR": str(folder / f"cache_{k}_{which.replace(' ', '_')}")}
    out = subprocess.run([sys.executable, "-c", _CHILD, which, f"{step}:Hold"], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return float(out.stdout.split()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=2, help="runs of each (the best is kept); default 2")
    ap.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = ap.parse_args()
    from hfvlab.sim.simulate import ensure_compiled

    ensure_compiled()  # the family's and the plant's machine code on disk, so a child compiles the plug-in's alone
    kinds = ("every method", "rk4", "dopri5")
    best = {k: float("inf") for k in kinds}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for kind in kinds:
                best[kind] = min(best[kind], _once(kind, Path(tmp), r))
                print(f"  run {r + 1}: {kind:12s} {best[kind]:.1f} s (best so far)", file=sys.stderr, flush=True)
    print("plug-in loop compilation (best of", args.repeats, "in new processes):")
    for kind in kinds:
        ratio = "" if kind == kinds[0] else f"  ({best[kind] / best[kinds[0]]:.2f} of every method's)"
        print(f"  {kind:12s} {best[kind]:6.1f} s{ratio}")
    if args.json:
        args.json.write_text(json.dumps(best, indent=2))


if __name__ == "__main__":
    main()
