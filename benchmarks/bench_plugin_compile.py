"""What compiling a plug-in's closed loop costs, per integration method, against one loop holding every method.

    python benchmarks/bench_plugin_compile.py [--repeats N] [--json FILE]

Each measurement is a new process with the family's and the plant's machine code already on disk and an empty
plug-in cache (``HFVLAB_CACHE_DIR`` in a temporary folder), with a copy of ``examples/pi_baseline.py`` (a compiled
step, its own compilation included alike); the loop around its step is timed:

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

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pi_baseline.py"
"""The plug-in compiled: the PI example (a copy per measurement, each with its own source hash)."""

_CHILD = """
import sys, time
from numba import njit
from hfvlab.control.plugin import load_plugin
from hfvlab.scenarios.registry import scenario
from hfvlab.sim import simulate as S
from hfvlab.sim.closed_loop import history, plugin_rhs
from hfvlab.sim.integrate import integrate, no_jumps

which, spec = sys.argv[1], sys.argv[2]
plugin = load_plugin(spec)
sc = scenario("paper-nominal-v1")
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
    tag = f"{which.replace(' ', '_')}_{k}"
    step = folder / f"pi_{tag}.py"
    step.write_text(EXAMPLE.read_text() + f"\n# copy {tag}\n")  # a new source each time: nothing loaded from a cache
    env = {**os.environ, "HFVLAB_CACHE_DIR": str(folder / f"cache_{tag}")}
    out = subprocess.run([sys.executable, "-c", _CHILD, which, f"{step}:PIBaseline"], env=env, capture_output=True,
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
