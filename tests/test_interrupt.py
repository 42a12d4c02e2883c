"""Ctrl-C at any moment of ``hfvlab campaign run`` on the embedded Dask cluster: while the cluster starts, mid-flight,
once the last part is written (the cluster's shutdown) and once the result line is printed (the interpreter's exit).

A terminal sends SIGINT to the whole process group (the worker processes too), so the signal goes to the group of a
command started in its own session. Each case: the command ends within 2 s of the signal, with one line on stderr
and no traceback; an incomplete run says it was interrupted (status 130), a complete one says it completed (status
0); and the folder resumes: a rerun completes it to the rows of an uninterrupted run.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
import tomli_w

from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.campaigns.run import run_campaign
from hfvlab.campaigns.store import CampaignStore
from hfvlab.cli import main

PLAN = {"id": "ctrl-c", "scenario": "paper-repro-v1", "controllers": ["pca-repro"], "samples": 6, "chunk_size": 1,
        "horizon_s": 150.0, "root_seed": 5, "uncertainty": {"distribution": "uniform", "bound": 0.05}}  # fmt: skip
"""Six flights of about 0.5 s each, on two workers: a mid-flight moment lasts about a second."""

# the command as its console script runs it (``python -m`` exits through SIGINT itself after an interrupted import)
COMMAND = [sys.executable, "-c", "import sys; from hfvlab.cli import main; sys.exit(main())"]
LIMIT_S = 2.0
COMPILING = "hfvlab: compiling"  # said once on a cold cache (the reference run below warms it first)


def _table(store: CampaignStore) -> pd.DataFrame:
    return store.load().drop(columns=["wall_time_s"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("ctrl-c")
    f = d / "plan.toml"
    f.write_text(tomli_w.dumps(PLAN))
    # the reference rows, flown serially in this process: they also compile the closed loop into the disk cache,
    # which the workers then load (a cold compile takes about a minute)
    ref = _table(run_campaign(CampaignPlan.from_mapping(dict(PLAN)), d / "reference", serial=True, progress=False))
    return f, ref


class _Run:
    """``hfvlab campaign run`` in its own session, its output read as it comes."""

    def __init__(self, plan: Path, out: Path) -> None:
        self.out = out
        self.proc = subprocess.Popen([*COMMAND, "campaign", "run", str(plan), "--out", str(out), "--workers", "2",
                                      "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True)  # fmt: skip
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(s, lines), daemon=True)
                         for s, lines in ((self.proc.stdout, self.stdout), (self.proc.stderr, self.stderr))]  # fmt: skip
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(stream, lines):
        for line in stream:
            lines.append(line.rstrip("\n"))

    def parts(self) -> int:
        return len(list((self.out / "parts").glob("chunk-*.parquet"))) if (self.out / "parts").is_dir() else 0

    def wait_for(self, ready, timeout=240.0) -> None:
        t0 = time.monotonic()
        while not ready():
            assert self.proc.poll() is None, f"the run ended before the moment: {self.stderr}"
            assert time.monotonic() - t0 < timeout, "the moment never came"
            time.sleep(0.002)

    def interrupt(self) -> tuple[int, float]:
        """SIGINT to the process group, as a terminal's Ctrl-C; returns the status and the seconds to exit."""
        t0 = time.monotonic()
        os.killpg(self.proc.pid, signal.SIGINT)
        try:
            status = self.proc.wait(timeout=30)
        finally:
            took = time.monotonic() - t0
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        for t in self._readers:
            t.join(timeout=10)
        return status, took

    def said(self) -> list[str]:
        return [line for line in self.stderr if line.strip() and not line.startswith(COMPILING)]


def _resumes(plan_file, out: Path, ref: pd.DataFrame, capsys) -> None:
    capsys.readouterr()
    assert main(["campaign", "run", str(plan_file), "--out", str(out), "--serial", "--no-progress"]) == 0
    assert "6/6 samples" in capsys.readouterr().out
    pd.testing.assert_frame_equal(_table(CampaignStore(out)), ref)


def _moment_starting(run: _Run) -> None:
    run.wait_for(lambda: (run.out / "plan.json").exists())  # the folder is made; the cluster is being started


def _moment_workers_starting(run: _Run) -> None:
    _moment_starting(run)
    time.sleep(0.8)  # the cluster's workers are being spawned and import the package
    assert run.parts() == 0


def _moment_mid_flight(run: _Run) -> None:
    run.wait_for(lambda: run.parts() >= 1)


@pytest.mark.parametrize("moment", [_moment_starting, _moment_workers_starting, _moment_mid_flight],
                         ids=["cluster-starting", "workers-starting", "mid-flight"])  # fmt: skip
def test_ctrl_c_before_the_last_part_is_one_line_within_2_s_and_resumes(tmp_path, plan_file, capsys, moment):
    f, ref = plan_file
    run = _Run(f, tmp_path / "out")
    moment(run)
    at_signal = run.parts()
    status, took = run.interrupt()
    assert at_signal < PLAN["samples"], "the moment came after the last part"
    assert status == 130, run.stderr
    assert run.said() == ["hfvlab: interrupted"], run.stderr
    assert took < LIMIT_S, took
    assert run.stdout == []
    assert PLAN["samples"] > run.parts() >= at_signal  # parts are whole: none lost, no more than were done
    _resumes(f, tmp_path / "out", ref, capsys)


def test_ctrl_c_once_the_last_part_is_written_says_the_run_completed(tmp_path, plan_file, capsys):
    f, ref = plan_file
    run = _Run(f, tmp_path / "out")
    run.wait_for(lambda: run.parts() == PLAN["samples"])  # the cluster's shutdown is about to start (1-2 s of it)
    status, took = run.interrupt()
    assert status == 0, run.stderr
    assert took < LIMIT_S, took
    assert len(run.stdout) == 1 and "ctrl-c: 6/6 samples, 6 runs" in run.stdout[0], run.stdout
    assert len(run.said()) == 1, run.stderr
    assert run.said()[0].startswith("hfvlab: interrupted after ctrl-c completed (6/6 samples written)"), run.stderr
    pd.testing.assert_frame_equal(_table(CampaignStore(tmp_path / "out")), ref)
    _resumes(f, tmp_path / "out", ref, capsys)  # a rerun of a complete folder flies nothing and says so again


def test_ctrl_c_after_the_result_line_ends_at_once_with_the_run_complete(tmp_path, plan_file, capsys):
    f, ref = plan_file
    run = _Run(f, tmp_path / "out")
    run.wait_for(lambda: bool(run.stdout))  # the result line is out: the interpreter is exiting
    status, took = run.interrupt()
    assert status == 0, run.stderr
    assert took < LIMIT_S, took
    assert len(run.stdout) == 1 and "ctrl-c: 6/6 samples" in run.stdout[0], run.stdout
    assert run.said() == [], run.stderr  # the line said it all; the interpreter's exit ignores the Ctrl-C
    pd.testing.assert_frame_equal(_table(CampaignStore(tmp_path / "out")), ref)


LONG = {"id": "ctrl-c-serial", "scenario": "paper-repro-v1", "controllers": ["pca-repro"], "samples": 2,
        "chunk_size": 1, "horizon_s": 1000.0}  # fmt: skip
"""Two flights of 1000 s, each about 4-5 s of wall time on this machine: a serial run is mid-flight 2.5 s in."""


def test_ctrl_c_mid_flight_of_a_serial_run_ends_within_2_s(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text(tomli_w.dumps(LONG))
    out = tmp_path / "out"
    proc = subprocess.Popen([*COMMAND, "campaign", "run", str(f), "--out", str(out), "--serial", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    t0 = time.monotonic()
    while not (out / "plan.json").exists():
        assert proc.poll() is None and time.monotonic() - t0 < 240, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.01)
    time.sleep(2.5)  # the first flight is under way (its part comes after about 4-5 s)
    assert not list((out / "parts").glob("chunk-*.parquet"))
    t1 = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    took = time.monotonic() - t1
    assert proc.returncode == 130, err
    assert [line for line in err.splitlines() if line.strip() and not line.startswith(COMPILING)] == \
        ["hfvlab: interrupted"], err  # fmt: skip
    assert took < LIMIT_S, took


_LOADING = """import os, signal, sys
import hfvlab  # the package, first of the command's modules
os.kill(os.getpid(), signal.SIGINT)  # a Ctrl-C while the others load
import hfvlab.cli
print("loaded")
"""


@pytest.mark.parametrize("name, launched", [("hfvlab", True), ("other-program", False)])
def test_ctrl_c_while_the_command_loads_is_one_line(tmp_path, name, launched):
    script = tmp_path / name
    script.write_text(_LOADING)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    if launched:  # the command: one line, status 130
        assert (done.returncode, done.stderr, done.stdout) == (130, "hfvlab: interrupted\n", "")
    else:  # a program importing the package keeps Python's own handling (the traceback)
        assert done.returncode != 130 and "KeyboardInterrupt" in done.stderr and "Traceback" in done.stderr


def test_a_process_started_by_the_command_keeps_pythons_handler():
    # a worker process started by spawn carries the parent's sys.argv, but its interpreter ran another command line
    code = ("import signal, sys; sys.argv = ['/usr/bin/hfvlab']; import hfvlab; "
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler)")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "True", done.stderr


def test_a_ctrl_c_between_a_campaign_commands_result_line_and_its_end_is_counted_not_raised():
    """The moment the subprocess test above can only hit by chance (under load): the campaign command's block, which
    keeps a completed campaign, has ended, and the command's outermost block has not yet finished the process. A
    Ctrl-C there is counted (before, it raised and the completed run ended 'interrupted', status 130)."""
    import signal

    from hfvlab.campaigns.interrupts import Interrupts

    policy = Interrupts()
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with policy.held():  # the command (cli.main)
            with policy.held(keep=True):  # campaign run's block
                with policy.held():  # run_campaign's
                    policy.complete()
            signal.raise_signal(signal.SIGINT)  # after the result line, before the process finishes
            assert policy.hits == 1 and policy.late == 1
        assert not policy.quiet  # the command is over: the next one starts afresh
        with policy.held(), pytest.raises(KeyboardInterrupt):  # and a Ctrl-C interrupts it
            signal.raise_signal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, previous)
