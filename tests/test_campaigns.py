"""Campaigns: determinism, serial = Dask, resumption after interruption, worker loss, plan validation."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import tomli_w

from hfvlab.campaigns.plan import CampaignPlan, load_plan
from hfvlab.campaigns.report import campaign_report
from hfvlab.campaigns.run import run_campaign
from hfvlab.campaigns.store import KEY, CampaignStore
from hfvlab.cli import main
from hfvlab.errors import InputError

from conftest import flying_config

VOLATILE = ("wall_time_s",)


def _plan_table(tmp_path, samples=6, horizon=60.0, chunk=1):
    cfg_path = tmp_path / "p1.toml"
    cfg_path.write_text(tomli_w.dumps(flying_config().to_mapping()))
    return {
        "id": "reliability",
        "scenario": "paper-v1",
        "controllers": [str(cfg_path), "cub"],
        "uncertainty": {"distribution": "uniform", "bound": 0.05},
        "root_seed": 11,
        "samples": samples,
        "horizon_s": horizon,
        "chunk_size": chunk,
    }


def _plan(tmp_path, **kw):
    return CampaignPlan.from_mapping(_plan_table(tmp_path, **kw))


def _table(store):
    df = store.load()
    return df.drop(columns=[c for c in VOLATILE if c in df.columns]).reset_index(drop=True)


def test_samples_are_pure_functions_of_plan_and_index(tmp_path):
    a, b = _plan(tmp_path), _plan(tmp_path)
    assert a.fingerprint() == b.fingerprint()
    seeds = [a.sample(i).uncertainty_seed for i in range(a.samples)]
    assert seeds == [b.sample(i).uncertainty_seed for i in range(b.samples)] and len(set(seeds)) == len(seeds)
    assert a.sample(3).scenario == b.sample(3).scenario
    # every controller sees the same draw (paired comparisons): the scenario does not depend on the controller
    mc = load_plan("mc-uncertainty-v1")
    assert [mc.sample(i).pattern for i in range(4)] == ["Phi+ de+", "Phi- de+", "Phi+ de-", "Phi- de-"]
    assert CampaignPlan.from_resolved(mc.resolved_mapping()).fingerprint() == mc.fingerprint()
    # design-model patterns: s_1, s_4 through reverse faults, s_2, s_3 imposed on the model
    sd = load_plan("signs-design-v1").sample(13)  # s = (-1, -1, +1, -1)
    assert sd.pattern == "s=--+-" and sd.scenario.model == "design" and sd.scenario.design_signs == (1, -1, 1, 1)
    assert sd.scenario.faults.Phi_reversed and sd.scenario.faults.de_reversed


def test_serial_and_local_cluster_give_identical_tables(tmp_path):
    plan = _plan(tmp_path, samples=4, horizon=10.0)
    serial = run_campaign(plan, tmp_path / "serial", serial=True, progress=False)
    dask = run_campaign(plan, tmp_path / "dask", n_workers=2, progress=False)
    a, b = _table(serial), _table(dask)
    assert len(a) == 8 and not a.duplicated(list(KEY)).any()
    pd.testing.assert_frame_equal(a, b)
    assert (tmp_path / "serial" / "plan.json").exists()


def test_interrupted_campaign_resumes_to_the_same_table(tmp_path):
    plan = _plan(tmp_path, samples=5, horizon=10.0)
    full = _table(run_campaign(plan, tmp_path / "full", serial=True, progress=False))

    def stop_after_two(k):
        if len(CampaignStore(tmp_path / "cut").done_chunks()) >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(plan, tmp_path / "cut", serial=True, progress=False, on_part=stop_after_two)
    assert len(CampaignStore(tmp_path / "cut").done_chunks()) == 2
    resumed = _table(run_campaign(plan, tmp_path / "cut", serial=True, progress=False))
    pd.testing.assert_frame_equal(resumed, full)


def test_killed_process_loses_nothing_on_rerun(tmp_path):
    plan_path = tmp_path / "plan.toml"
    plan_path.write_text(tomli_w.dumps(_plan_table(tmp_path, samples=6, horizon=150.0)))
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "hfvlab.cli", "campaign", "run", str(plan_path), "--out", str(out), "--serial",
           "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while len(CampaignStore(out).done_chunks()) < 2 and time.time() - t0 < 120 and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(CampaignStore(out).done_chunks())
    assert 2 <= n_before < 6, "the process should have been killed part-way"
    assert main(["campaign", "run", str(plan_path), "--out", str(out), "--serial", "--no-progress"]) == 0
    plan = CampaignPlan.from_mapping(_plan_table(tmp_path, samples=6, horizon=150.0))
    full = _table(run_campaign(plan, tmp_path / "full", serial=True, progress=False))
    again = _table(CampaignStore(out))
    assert len(again) == 12 and not again.duplicated(list(KEY)).any()
    pd.testing.assert_frame_equal(again, full)


def test_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path):
    """A worker killed while it holds a task, with the caller's own client current (as in a notebook that opened
    one): the runner's results are awaited on its own client's loop (before, a result lost with the worker was
    awaited on both loops, and 4 of 9 runs of this test ended in "bound to a different event loop")."""
    from dask.distributed import Client, LocalCluster

    plan = _plan(tmp_path, samples=6, horizon=150.0)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    killed: list[tuple[int, list[str]]] = []
    try:
        with Client(cluster) as client:
            pids = client.run(os.getpid)  # worker address -> pid

            def kill_a_worker(k):
                # after the first part both workers are busy (six tasks, two workers): kill one that holds a task
                if killed:
                    return
                busy = {w: keys for w, keys in client.processing().items() if keys}
                if busy:
                    w, keys = next(iter(busy.items()))
                    os.kill(pids[w], signal.SIGKILL)
                    killed.append((pids[w], [str(key) for key in keys]))

            store = run_campaign(plan, tmp_path / "lost", scheduler=cluster.scheduler_address, progress=False,
                                 on_part=kill_a_worker)  # fmt: skip
    finally:
        cluster.close()
    assert killed and killed[0][1], "a worker holding a task was killed"
    assert all("-chunk-" in key for key in killed[0][1])
    full = _table(run_campaign(plan, tmp_path / "ref", serial=True, progress=False))
    got = _table(store)
    assert len(got) == 12 and not got.duplicated(list(KEY)).any()
    pd.testing.assert_frame_equal(got, full)


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"controllers": ["pca", "nonexistent"]}, r"unknown controller 'nonexistent'"),
        ({"uncertainty": {"distribution": "uniform", "bound": 1.5}}, r"uncertainty\.bound = 1\.5 is out of range"),
        ({"uncertainty": {"distribution": "gaussian"}}, r"uncertainty\.distribution = 'gaussian'"),
        ({"samples": 0}, r"samples = 0 is out of range: accepted integers in \[1, 1000000\]"),
        ({"controllers": []}, r"the plan lists no controller"),
        ({"signs": {"mode": "faults", "patterns": [[0, 2]]}}, r"signs\.patterns\[0\]\[1\] = 2"),
        ({"horizon_s": -5}, r"horizon_s = -5\.0 is out of range"),
        ({"controlers": ["pca"]}, r"unknown field\(s\) controlers"),
        ({"controllers": [{"name": "g", "base": "pca-guarded", "command_margin[4]": 0.02}]},
         r"controllers\[0\]: 'command_margin\[4\]': command_margin has 3 elements; accepted indices 1 \.\. 3"),
        ({"controllers": [{"name": "g", "base": "pca-search", "command_margin[2]": 0.02}]},
         r"'command_margin\[2\]': command_margin is off in the base; give the whole vector"),
        ({"controllers": [{"name": "g", "base": "pca", "omega0[0]": 0.1}]}, r"omega0 has 4 elements; accepted indices 1"),
    ],
)
def test_malformed_plans_fail_before_running(tmp_path, change, pattern):
    t = _plan_table(tmp_path)
    t.update(change)
    with pytest.raises(InputError, match=pattern):
        CampaignPlan.from_mapping(t)


def test_output_folder_holding_another_plan_is_refused(tmp_path):
    out = tmp_path / "c"
    run_campaign(_plan(tmp_path, samples=1, horizon=1.0), out, serial=True, progress=False)
    with pytest.raises(InputError, match="holds a different plan"):
        run_campaign(_plan(tmp_path, samples=2, horizon=1.0), out, serial=True, progress=False)
    plan_path = tmp_path / "other.toml"
    plan_path.write_text(tomli_w.dumps(_plan_table(tmp_path, samples=2, horizon=1.0)))
    assert main(["campaign", "run", str(plan_path), "--out", str(out), "--serial", "--no-progress"]) == 2


def test_report_and_replay(tmp_path, capsys):
    out = tmp_path / "signs"
    plan = load_plan("signs-full-v1")
    run_campaign(plan, out, serial=True, progress=False)
    md, html = campaign_report(out)
    text = md.read_text()
    assert "Success rate per configuration and sign pattern" in text and "hfvlab campaign replay" in text
    page = html.read_text()
    assert "data:image/png;base64," in page and "http" not in page.replace("http-equiv", "")
    df = CampaignStore(out).load()
    assert set(df["status"]) <= {"CONSTRAINT_VIOLATED", "DIVERGED", "NUSSBAUM_OVERFLOW"}  # nothing flies as printed
    # failure messages whole in the worst-samples table, never cut mid-number: each row's "why" is its run's message
    worst = text.split("## Worst samples", 1)[1]
    rows = [r.split(" | ") for r in worst.splitlines() if r.startswith("| ") and "replay" in r and "CONSTR" in r]
    assert rows
    for r in rows:
        msg = df[(df["controller"] == r[0][2:]) & (df["sample"] == int(r[1]))]["failure_message"].iloc[0]
        assert r[4] == msg
    row = df[(df["sample"] == 3) & (df["controller"] == "pca")].iloc[0]
    assert main(["campaign", "replay", str(out), "3", "--controller", "pca", "--out", str(tmp_path / "r")]) == 0
    import json

    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["status"] == row["status"] and m["failure"]["time_s"] == pytest.approx(row["failure_time_s"])


def test_search_ranks_configurations_and_resumes_from_its_cache(tmp_path):
    from hfvlab.campaigns.search import run_search
    from hfvlab.control.config import load_controller_config

    t = {
        "id": "tiny-search",
        "scenario": "paper-v1",
        "signs": {"mode": "faults", "patterns": [[1, 1]]},
        "samples": 1,
        "horizon_s": 5.0,
        "search": {
            "base": "pca",
            "initial": 6,
            "refine": 4,
            "keep": 2,
            "parameters": {
                "start": {"choices": ["as_printed", "bumpless"]},
                "gains.gamma.kappa": {"low": 1.0, "high": 100.0, "scale": "log"},
            },
        },
    }
    plan = CampaignPlan.from_mapping(t)
    ranked = run_search(plan, tmp_path / "s", serial=True, progress=False)
    assert len(ranked) >= 5 and ranked[0].J <= min(c.J for c in ranked)
    base = next(c for c in ranked if c.params["start"] == "as_printed" and c.params["gains.gamma.kappa"] == 2.0)
    assert ranked[0].J <= base.J  # the search never ends worse than where it started
    # the as-printed start fails at once; the best found lasts longer
    assert ranked[0].params["start"] == "bumpless" and ranked[0].flown >= base.flown
    cfg = load_controller_config(tmp_path / "s" / "configs" / "rank-01.toml")
    assert cfg.start == "bumpless"
    df = pd.read_csv(tmp_path / "s" / "ranked.csv")
    assert list(df["rank"][:3]) == [1, 2, 3] and df["J"].is_monotonic_increasing
    # the history's order of evaluation: each distinct configuration once, the base first, the refinement last
    assert sorted(df["evaluation"]) == list(range(1, len(df) + 1))
    assert df.loc[df["evaluation"] == 1, "param.start"].item() == "as_printed"
    assert df.loc[df["phase"] == "refine", "evaluation"].min() > df.loc[df["phase"] == "initial", "evaluation"].max()
    n_evals = len(list((tmp_path / "s" / "evals").glob("*.parquet")))
    assert n_evals == len(df)  # every configuration was cached as it finished
    (tmp_path / "s" / "evals" / sorted(p.name for p in (tmp_path / "s" / "evals").iterdir())[0]).unlink()
    again = run_search(plan, tmp_path / "s", serial=True, progress=False)
    assert len(list((tmp_path / "s" / "evals").glob("*.parquet"))) == n_evals  # replayed, the lost one flown again
    assert again[0].J == ranked[0].J
    assert pd.read_csv(tmp_path / "s" / "ranked.csv").equals(df)  # the same history, order included
    t["search"]["initial"] = 3
    with pytest.raises(InputError, match="holds a different search"):
        run_search(CampaignPlan.from_mapping(t), tmp_path / "s", serial=True, progress=False)


def test_malformed_search_tables(tmp_path):
    t = _plan_table(tmp_path)
    t["search"] = {"parameters": {"gains.Q.kappa": {"low": 0.0, "high": 10.0, "scale": "log"}}}
    with pytest.raises(InputError, match=r"a log-scaled range needs low > 0"):
        CampaignPlan.from_mapping(t)
    t["search"] = {"parameters": {"gains.Q.kapa": {"low": 1.0, "high": 10.0}}}
    with pytest.raises(InputError, match=r"gains\.Q: unknown field\(s\) kapa"):
        CampaignPlan.from_mapping(t)
    t["search"] = {"parameters": {"gains.kappa_Q": {"low": 1.0, "high": 10.0}}}  # the flat spelling of before
    with pytest.raises(InputError, match=r"gains\.kappa_Q: gains are grouped by channel.*\"gains\.Q\.kappa\""):
        CampaignPlan.from_mapping(t)
    t["search"] = {"parameters": {"gains.Q.kappa": {"high": 10.0}}}
    with pytest.raises(InputError, match=r"gains\.Q\.kappa\.low: missing required value"):
        CampaignPlan.from_mapping(t)


def _short(plan_id, horizon, samples=None):
    m = load_plan(plan_id).resolved_mapping()
    m["horizon_s"] = horizon
    if samples is not None:
        m["samples"] = samples
    return CampaignPlan.from_resolved(m)


def test_a_flight_two_plans_share_is_flown_once_and_copied_bit_identical(tmp_path):
    """The run cache: ablation-directions-v2's unchanged base rows are directions-v1's flights (same draw, fault
    pattern and omega(0)); copied from the cache they equal the flights flown, column for column, to the bit."""
    from hfvlab.campaigns.run import FlightCache

    first, second = _short("directions-v1", 1.0), _short("ablation-directions-v2", 1.0)
    cache = FlightCache()
    run_campaign(first, tmp_path / "first", serial=True, progress=False, cache=cache)
    copied = run_campaign(second, tmp_path / "second", serial=True, progress=False, cache=cache).load()
    flown = run_campaign(second, tmp_path / "flown", serial=True, progress=False).load()
    # the bases of directions-v1 (pca-repro, pca-search, pca-guarded) on its 8 draw-1 samples: 3 x 8 copies
    assert cache.hits == 24 and int(copied["cached"].sum()) == 24 and not flown["cached"].any()
    assert set(copied.loc[copied["cached"], "controller"]) == {"pca-repro", "pca-search", "pca-guarded"}
    cols = [c for c in copied.columns if c not in ("cached", "wall_time_s")]
    pd.testing.assert_frame_equal(copied[cols], flown[cols], check_exact=True)
    # an ablated configuration is a different flight: its key differs from its base's
    keys = copied.groupby("controller")["flight_key"].first()
    assert keys["pca-guarded"] != keys["pca-guarded omega4 frozen"]


def test_a_feasibility_check_two_plans_share_is_made_once(tmp_path):
    """mc-guard-ablation-v3 flies mc-directions-fresh-v2's draws: its feasibility columns, copied, equal the checks
    made afresh; a plan of another root seed copies none."""
    from hfvlab.campaigns.run import FEASIBILITY_FIELDS, FlightCache, feasibility_key

    fresh, ablation = _short("mc-directions-fresh-v2", 0.5, 4), _short("mc-guard-ablation-v3", 0.5, 4)
    other = _short("mc-directions-fresh-v3", 0.5, 4)
    cache = FlightCache()
    run_campaign(fresh, tmp_path / "fresh", serial=True, progress=False, cache=cache)
    assert len(cache.checks) == 4
    assert all(feasibility_key(ablation.sample(i).scenario) in cache.checks for i in range(4))
    assert not any(feasibility_key(other.sample(i).scenario) in cache.checks for i in range(4))
    copied = run_campaign(ablation, tmp_path / "copied", serial=True, progress=False, cache=cache).load()
    made = run_campaign(ablation, tmp_path / "made", serial=True, progress=False).load()
    cols = [c for c in FEASIBILITY_FIELDS if c in made.columns]
    assert "feasible" in cols and "alpha_needed_max_deg" in cols
    pd.testing.assert_frame_equal(copied[cols], made[cols], check_exact=True)


def test_the_flight_cache_key_leaves_out_the_presentation_modules_only():
    """A report or CLI edit must not invalidate the flights: code_fingerprint skips exactly the modules listed as
    presentation, each of which exists, and none of the sources the compiled loop is built from."""
    from pathlib import Path

    import hfvlab
    from hfvlab.sim.cache import PRESENTATION, SOURCES, _presentation

    root = Path(hfvlab.__file__).parent
    for rel in PRESENTATION:
        assert (root / rel).exists(), rel
    for rel in SOURCES:
        files = sorted((root / rel).rglob("*.py")) if (root / rel).is_dir() else [root / rel]
        assert files and not any(_presentation(f.relative_to(root)) for f in files)
    assert _presentation(Path("plotting/figures.py")) and not _presentation(Path("campaigns/run.py"))
    assert not _presentation(Path("reproduce_extra.py"))  # a prefix of a name is not the module


def test_every_builtin_plan_shows_as_toml_and_reads_back_the_same_controllers(tmp_path):
    # an option a plan switches off (a reverted nussbaum_magnitude, pca-track without its observer) is spelled "off":
    # TOML has no null, and `hfvlab campaign show` used to stop on it with a traceback
    from hfvlab.campaigns.builtin import BUILTIN_PLANS

    for pid, make in BUILTIN_PLANS.items():
        path = tmp_path / f"{pid}.toml"
        path.write_text(tomli_w.dumps(make()))
        got, want = ([c.config.to_mapping() for c in load_plan(p).controllers] for p in (path, pid))
        assert got == want, pid
    assert main(["campaign", "show", "omega-grid-magnitude-v1"]) == 0


def test_campaign_list_counts_the_runs_the_committed_tables_hold(capsys):
    # a plan of variants has samples = patterns x variants (it said "1 samples" for omega-grid-v1's 720 runs)
    import re

    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction.record import RECORD_DIR, record_file

    assert main(["campaign", "list"]) == 0
    listed = {m[1]: (int(m[2]), int(m[3])) for m in re.finditer(r"^(\S+)\s+(\d+) samples\s+(\d+) runs", capsys.readouterr().out,
                                                               re.M)}  # fmt: skip
    checked = 0
    for pid, (samples, runs) in listed.items():
        f = record_file(load_plan(pid))
        if f.exists():
            import pandas as pd

            assert runs == len(pd.read_parquet(f, columns=["sample"])), pid
            assert samples == pd.read_parquet(f, columns=["sample"])["sample"].nunique(), pid
            checked += 1
    assert checked >= 20 and RECORD_DIR.is_dir()
    assert listed["omega-grid-v1"] == (144, 720)
