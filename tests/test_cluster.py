"""A real external Dask cluster without a shared filesystem: a scheduler and a worker started as their own
processes, each in a folder of its own, and the plan's files (a vehicle file, a plug-in) gone from the disk
before the workers run. The plan carries them; what is flown equals a serial run; a worker that cannot load a
plug-in stops the campaign with a message naming it and stores nothing; an edited vehicle is another plan."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from hfvlab.campaigns.plan import load_plan
from hfvlab.campaigns.run import run_campaign
from hfvlab.campaigns.store import CampaignStore
from hfvlab.errors import InputError

EXAMPLES = Path(__file__).parent.parent / "examples"
COLUMNS = ["sample", "controller", "status", "ok", "t_end_s", "IAE_V", "IAE_h"]


def _project(root: Path) -> Path:
    """A user's folder: a vehicle file, a scenario naming it relatively, a plug-in and a plan naming both."""
    proj = root / "project"
    proj.mkdir()
    import tomli_w

    from hfvlab.plant import load_parameters
    from hfvlab.scenarios import scenario

    (proj / "vehicle.toml").write_text(tomli_w.dumps({"myhfv": load_parameters("flexible").to_toml_dict()}))
    shutil.copy(EXAMPLES / "pi_baseline.py", proj / "pi.py")
    (proj / "plan.toml").write_text(
        'id = "cluster-check"\nscenario = "flight.toml"\ncontrollers = ["pca-repro", "pi.py:PIBaseline"]\n'
        'samples = 2\nchunk_size = 1\nhorizon_s = 3.0\n[signs]\nmode = "faults"\npatterns = [[0, 0], [1, 1]]\n'
    )
    t = scenario("paper-repro-v1").to_mapping()
    t["id"] = "flight-v1"
    t["params"] = "vehicle.toml"
    (proj / "flight.toml").write_text(tomli_w.dumps(t))
    return proj


@pytest.fixture()
def cluster(tmp_path):
    sched_dir, worker_dir = tmp_path / "scheduler", tmp_path / "worker"
    sched_dir.mkdir()
    worker_dir.mkdir()
    env = {**os.environ, "TMPDIR": str(worker_dir / "tmp")}  # the worker's own local cache
    (worker_dir / "tmp").mkdir()
    sfile = sched_dir / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0",
                               "--dashboard-address", ":0", "--scheduler-file", str(sfile)], cwd=sched_dir,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]  # fmt: skip
    t0 = time.time()
    while not sfile.exists() and time.time() - t0 < 60:
        time.sleep(0.1)
    procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                   str(sfile), "--nworkers", "1", "--nthreads", "1", "--no-dashboard"], cwd=worker_dir,
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
    address = json.loads(sfile.read_text())["address"]
    from dask.distributed import Client

    with Client(address, timeout="30s") as c:
        c.wait_for_workers(1, timeout=60)
    yield address, worker_dir
    for p in procs:
        p.kill()
        p.wait()


def _rows(store: CampaignStore) -> pd.DataFrame:
    return store.load()[COLUMNS].reset_index(drop=True)


def test_the_plan_carries_its_files_to_a_worker_that_cannot_see_them(tmp_path, cluster, monkeypatch):
    address, worker_dir = cluster
    proj = _project(tmp_path)
    monkeypatch.chdir(proj)
    plan = load_plan("plan.toml")
    assert [(f.role, Path(f.path).name) for f in plan.files] == [("scenario.params", "vehicle.toml"),
                                                                 ("controllers[pi-baseline]", "pi.py")]  # fmt: skip
    serial = _rows(run_campaign(plan, tmp_path / "serial", serial=True, progress=False))
    assert set(serial["status"]) - {"OK", "CONSTRAINT_VIOLATED", "DIVERGED"} == set()  # flown, none INVALID
    monkeypatch.chdir(tmp_path)
    shutil.rmtree(proj)  # the files are gone: only the plan's copies remain
    remote = _rows(run_campaign(plan, tmp_path / "remote", scheduler=address, progress=False))
    pd.testing.assert_frame_equal(remote, serial)
    cached = list((worker_dir / "tmp" / "hfvlab-files").rglob("*"))
    copies = {p.name for p in cached if p.is_file() and p.suffix in (".toml", ".py")}
    assert copies == {"vehicle.toml", "pi.py"}  # read from the worker's own copies


def test_a_plugin_the_worker_cannot_load_stops_the_campaign_with_its_name(tmp_path, cluster, monkeypatch):
    address, _ = cluster
    proj = _project(tmp_path)
    monkeypatch.chdir(proj)
    (proj / "plan.toml").write_text((proj / "plan.toml").read_text().replace('"pi.py:PIBaseline"',
                                                                             '"hfvlab_nosuch_module:Pi"'))  # fmt: skip
    with pytest.raises(InputError, match="cannot import 'hfvlab_nosuch_module'"):
        load_plan("plan.toml")  # the client refuses first
    # a plug-in the client can load but the worker cannot: an installed module only the client has
    (proj / "onlyhere").mkdir()
    shutil.copy(EXAMPLES / "pi_baseline.py", proj / "onlyhere" / "client_only_pi.py")
    monkeypatch.syspath_prepend(str(proj / "onlyhere"))
    (proj / "plan.toml").write_text((proj / "plan.toml").read_text().replace('"hfvlab_nosuch_module:Pi"',
                                                                             '"client_only_pi:PIBaseline"'))  # fmt: skip
    plan = load_plan("plan.toml")
    t0 = time.time()
    with pytest.raises(InputError, match=r"controller 'client_only_pi:PIBaseline' cannot be loaded on"):
        run_campaign(plan, tmp_path / "out", scheduler=address, progress=False)
    assert time.time() - t0 < 60  # no hang
    assert CampaignStore(tmp_path / "out").load().empty  # nothing stored for an environment failure


def test_an_edited_vehicle_file_is_another_plan(tmp_path, monkeypatch):
    proj = _project(tmp_path)
    monkeypatch.chdir(proj)
    plan = load_plan("plan.toml")
    run_campaign(plan.with_changes(samples=1), tmp_path / "out", serial=True, progress=False)
    v = (proj / "vehicle.toml").read_text()
    assert "mass = 300.0" in v
    (proj / "vehicle.toml").write_text(v.replace("mass = 300.0", "mass = 301.0"))
    edited = load_plan("plan.toml")
    assert edited.fingerprint() != plan.fingerprint()
    with pytest.raises(InputError, match="holds a different plan"):
        run_campaign(edited.with_changes(samples=1), tmp_path / "out", serial=True, progress=False)
    # moving the project keeps the plan: the fingerprint hashes contents, not paths
    moved = tmp_path / "moved"
    shutil.copytree(proj, moved)
    monkeypatch.chdir(moved)
    assert load_plan("plan.toml").fingerprint() == edited.fingerprint()
