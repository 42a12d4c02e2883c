"""Campaign throughput: samples per minute, serial against the default local Dask cluster.

    python benchmarks/bench_campaign.py [--samples N]

Runs the first N samples of ``mc-uncertainty-v1`` (PCA and CCB as printed: most runs end within
seconds of simulated time) and N samples that are all flown for the whole 400 s (``pca-repro-v1``, twice
per sample, with both actuators reversed, where it flies), serially and on the embedded local cluster,
with the campaigns' default integration (``auto``), and prints samples per minute and 400 s runs per
minute. The baseline is the same runs flown by two plain processes (one per core, each ``simulate`` in a
loop, nothing stored): what the runner costs is the difference. The throughput aimed at is 500 runs of
400 s per minute on two cores.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


_PLAIN = """
import sys, time
from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.sim.simulate import simulate
import json
plan = CampaignPlan.from_resolved(json.loads(sys.stdin.read()))
first, step = int(sys.argv[1]), int(sys.argv[2])
simulate(plan.sample(0).scenario.with_simulation(horizon_s=0.01), plan.controllers[0].config)
t0 = time.perf_counter()
n = 0
for i in range(first, plan.samples, step):
    s = plan.sample(i)
    for c in plan.controllers:
        simulate(s.scenario, c.config)
        n += 1
print(n, time.perf_counter() - t0)
"""


def _plain(plan) -> None:
    """The same runs in two plain processes (one per core): the baseline of the runner's overhead."""
    import json
    import subprocess

    doc = json.dumps(plan.resolved_mapping(), default=str)
    procs = [subprocess.Popen([sys.executable, "-c", _PLAIN, str(k), "2"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, text=True) for k in range(2)]  # fmt: skip
    outs = [p.communicate(doc)[0].split() for p in procs]
    n = sum(int(o[0]) for o in outs)
    wall = max(float(o[1]) for o in outs)
    print(f"{'flying 400 s, plain':24s} {'2 processes':14s}: {n} runs in {wall:6.1f} s = {60 * n / wall:7.1f} runs of "
          "400 s per minute (the baseline)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=16)
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    from hfvlab.campaigns.plan import CampaignPlan, ControllerEntry, load_plan
    from hfvlab.campaigns.run import run_campaign

    from _configs import flying

    printed = load_plan("mc-uncertainty-v1")
    m = printed.resolved_mapping()
    m["samples"] = args.samples
    printed = CampaignPlan.from_resolved(m)
    _, cfg = flying()
    flying_plan = printed.with_changes(
        id="mc-flying",
        controllers=(
            ControllerEntry("pca-repro-v1", cfg),
            ControllerEntry("pca-repro-copy", cfg.with_options(name="copy")),
        ),
        uncertainty="none",
        feasibility=False,
        patterns=((1, 1),),  # both actuators reversed, on which pca-repro-v1 flies all 400 s
    )
    _plain(flying_plan)
    tmp = Path(tempfile.mkdtemp())
    try:
        for label, plan in (("as printed (PCA, CCB)", printed), ("flying 400 s (2 x pca-repro-v1)", flying_plan)):
            for mode in ("serial", "local cluster"):
                out = tmp / f"{plan.id}-{mode.replace(' ', '-')}"
                t0 = time.perf_counter()
                store = run_campaign(plan, out, serial=mode == "serial", progress=False)
                wall = time.perf_counter() - t0
                df = store.load()
                flown = float(df["t_end_s"].sum())
                print(f"{label:24s} {mode:14s}: {plan.samples} samples ({len(df)} runs, {flown:.0f} s flown) in "
                      f"{wall:6.1f} s = {60 * plan.samples / wall:7.1f} samples/min "
                      f"({60 * flown / 400.0 / wall:6.1f} runs of 400 s per minute)")  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
