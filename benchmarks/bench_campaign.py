"""Campaign throughput: samples per minute, serial against the default local Dask cluster.

    python benchmarks/bench_campaign.py [--samples N]

Runs the first N samples of ``mc-uncertainty-v1`` (PCA and CCB as printed: most runs end within
seconds of simulated time) and N samples that are all flown for the whole 400 s (``pca-repro``, twice
per sample, on the two elevator-reversed fault patterns where it flies), serially and on the
embedded local cluster, and prints samples per minute and 400 s runs per minute. The throughput aimed
at is 100 samples of 400 s per minute.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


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
            ControllerEntry("pca-repro", cfg),
            ControllerEntry("pca-repro-copy", cfg.with_options(name="copy")),
        ),
        uncertainty="none",
        feasibility=False,
        patterns=((0, 1), (1, 1)),  # the elevator-reversed patterns, on which pca-repro flies all 400 s
    )
    tmp = Path(tempfile.mkdtemp())
    try:
        for label, plan in (("as printed (PCA, CCB)", printed), ("flying 400 s (2 x pca-repro)", flying_plan)):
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
