"""A campaign folder under mistakes: a second run on it is refused while the first lives, a folder half made by a
killed run is taken as new, a damaged part is recomputed (and said so), and reading a damaged part names it."""

from __future__ import annotations

import pandas as pd
import pytest

from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.campaigns.run import run_campaign
from hfvlab.campaigns.store import CampaignStore
from hfvlab.cli import main
from hfvlab.errors import InputError

PLAN = {"id": "store-check", "scenario": "paper-repro-v1", "controllers": ["pca-repro"], "samples": 4,
        "chunk_size": 1, "horizon_s": 1.0, "signs": {"mode": "faults"}}  # fmt: skip


def _plan():
    return CampaignPlan.from_mapping(dict(PLAN))


def _table(store):
    return store.load().drop(columns=["wall_time_s"], errors="ignore").reset_index(drop=True)


def test_a_second_run_on_a_held_folder_is_refused_by_name(tmp_path, capsys):
    import os

    plan = _plan()
    store = CampaignStore(tmp_path / "c")
    with store.lock():
        with pytest.raises(InputError, match=rf"in use by hfvlab campaign run \(pid {os.getpid()} on"):
            run_campaign(plan, tmp_path / "c", serial=True, progress=False)
    # released with the holder: the same run now goes through
    run_campaign(plan, tmp_path / "c", serial=True, progress=False)
    assert len(store.load()) == 4


def test_a_folder_half_made_by_a_killed_run_is_taken_as_new(tmp_path):
    out = tmp_path / "c"
    (out / "parts").mkdir(parents=True)  # killed after making parts/ and before plan.json (the old order)
    (out / ".lock").write_text("")
    (out / ".plan.json.tmp-123").write_text("{")
    store = run_campaign(_plan(), out, serial=True, progress=False)
    assert len(store.load()) == 4
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "notes.txt").write_text("mine")  # but a folder holding something else is refused
    with pytest.raises(InputError, match="is not empty and holds no campaign"):
        run_campaign(_plan(), tmp_path / "d", serial=True, progress=False)


def _flown_twice(tmp_path):
    """A serial reference table, and a second folder of the same campaign to damage."""
    plan = _plan()
    ref = _table(run_campaign(plan, tmp_path / "ref", serial=True, progress=False))
    out = tmp_path / "c"
    return ref, out, run_campaign(plan, out, serial=True, progress=False)


def test_a_damaged_part_is_recomputed_and_said_so(tmp_path, capsys):
    ref, out, store = _flown_twice(tmp_path)
    part = store.part_path(2)
    part.write_bytes(part.read_bytes()[:50])  # truncated
    with pytest.raises(InputError, match=r"chunk-00002.parquet: unreadable part .*run the campaign again"):
        store.load()
    capsys.readouterr()
    assert main(["campaign", "run", "--serial", "--no-progress", "--out", str(out), _plan_file(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "chunk-00002.parquet was unreadable" in err and "its samples run again" in err
    pd.testing.assert_frame_equal(_table(CampaignStore(out)), ref)


def test_a_part_with_damaged_pages_and_an_intact_footer_is_recomputed(tmp_path, capsys):
    import pyarrow.parquet as pq

    ref, out, store = _flown_twice(tmp_path)
    part = store.part_path(1)
    data = bytearray(part.read_bytes())
    footer = int.from_bytes(data[-8:-4], "little") + 8  # the metadata and its length, then "PAR1"
    for k in range(4, len(data) - footer - 4):  # every byte of the data pages, between the magic and the footer
        data[k] ^= 0x5A
    part.write_bytes(bytes(data))
    pq.read_metadata(part)  # the footer still reads: a check of it alone would keep the part
    (out / "parts" / ".chunk-00003.parquet.tmp-999999").write_bytes(b"half")  # a temporary a killed run left
    capsys.readouterr()
    assert main(["campaign", "run", "--serial", "--no-progress", "--out", str(out), _plan_file(tmp_path)]) == 0
    assert "chunk-00001.parquet was unreadable" in capsys.readouterr().err
    pd.testing.assert_frame_equal(_table(CampaignStore(out)), ref)
    assert not list((out / "parts").glob(".chunk-*"))


def _plan_file(tmp_path):
    import tomli_w

    f = tmp_path / "plan.toml"
    f.write_text(tomli_w.dumps(PLAN))
    return str(f)


def test_ctrl_c_on_a_dask_run_is_one_line_and_status_130_and_loses_nothing(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "c"
    plan = {**PLAN, "samples": 40, "horizon_s": 20.0}
    import tomli_w

    f = tmp_path / "plan.toml"
    f.write_text(tomli_w.dumps(plan))
    proc = subprocess.Popen([sys.executable, "-m", "hfvlab.cli", "campaign", "run", str(f), "--out", str(out),
                             "--workers", "2", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    t0 = time.time()
    while time.time() - t0 < 180 and len(CampaignStore(out).done_chunks()) < 2 and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run should still be going"
    t_int = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    took = time.time() - t_int
    # one line for the interruption; before it, only the announcement of a compilation from a cold cache
    said = [line for line in err.splitlines() if not line.startswith("hfvlab: compiling the closed loop (once per")]
    assert proc.returncode == 130 and said == ["hfvlab: interrupted"], err
    assert took < 5.0  # not waiting for the running tasks (measured: 0.6 s)
    done = CampaignStore(out).done_chunks()
    assert 2 <= len(done) < 40
    # what was written is whole and the rerun completes it to the serial result
    rerun = subprocess.run([sys.executable, "-m", "hfvlab.cli", "campaign", "run", str(f), "--out", str(out),
                            "--serial", "--no-progress"], capture_output=True, text=True)  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    ref = run_campaign(CampaignPlan.from_mapping(dict(plan)), tmp_path / "ref", serial=True, progress=False)
    pd.testing.assert_frame_equal(_table(CampaignStore(out)), _table(ref))
    assert os.path.exists(out / "plan.json")


def test_a_task_that_kills_its_workers_ends_the_campaign_with_one_line(tmp_path):
    from pathlib import Path

    from dask.distributed import LocalCluster

    src = (Path(__file__).parent.parent / "examples" / "pi_baseline.py").read_text()
    crash = src + '''

class Crash(PIBaseline):
    name = "crash"

    def parameters(self, setup):
        import os
        os._exit(1)  # the worker process dies in the task
'''
    (tmp_path / "crash.py").write_text(crash)
    plan = CampaignPlan.from_mapping({**PLAN, "samples": 1, "controllers": [f"{tmp_path / 'crash.py'}:Crash"]})
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0")
    try:
        with pytest.raises(InputError, match=r"chunk 0 of store-check: every worker that ran it died"):
            run_campaign(plan, tmp_path / "c", scheduler=cluster.scheduler_address, progress=False)
    finally:
        cluster.close()
    assert not (tmp_path / "c").exists()  # nothing was flown into the folder it made: it is not left behind


def test_an_unreachable_scheduler_leaves_no_folder_behind(tmp_path, capsys):
    out = tmp_path / "new"
    status = main(["campaign", "run", "--no-progress", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out),
                   _plan_file(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "no Dask scheduler answered" in err[0]
    assert not out.exists()
