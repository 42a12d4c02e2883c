"""Hostile inputs, as a careless or a careful user gives them: each ends in one line naming the field or the file and
what is accepted, exit status 2, quickly, leaving nothing behind that was not there.

The families: integers too large for a float, seeds beyond a 64-bit table column, plan ids that are paths or hold a
NUL, files that are not regular (a device, a FIFO, a folder), truncated and garbage result files, malformed campaign
manifests, plug-ins whose own code fails (their set-up, their parameters, a ``sys.exit`` on import), grids and sample
counts beyond their caps, duplicate values and patterns, very long values in messages, and a full disk (a file-size
limit, which makes a write fail as a full disk does).
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hfvlab.cli import main
from hfvlab.validation import MAX_SHOWN, brief

HUGE = "1" + "0" * 400  # a TOML integer beyond the largest float


def _scenario_text(capsys) -> str:
    assert main(["scenario", "show", "paper-repro-v1"]) == 0
    return capsys.readouterr().out


def _controller_text(capsys) -> str:
    assert main(["controller", "show", "pca-repro-v1"]) == 0
    return capsys.readouterr().out


def _one_line(capsys, argv, *needles, limit_s=10.0):
    """Run the command; assert status 2, one line on stderr naming every needle, no traceback, within limit_s."""
    capsys.readouterr()
    t0 = time.perf_counter()
    status = main(argv)
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("hfvlab: compiling")]
    assert status == 2, err
    assert len(lines) == 1, err[:2000]
    assert lines[0].startswith("hfvlab: error: "), lines[0]
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert len(lines[0]) < 600, lines[0][:200]
    assert took < limit_s, took
    return lines[0]


def _plan(tmp_path, text, name="plan.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_brief_summarises_long_values_and_keeps_short_ones():
    assert brief(5) == "5" and brief("abc") == "'abc'" and brief([1, 2]) == "[1, 2]"
    assert brief(10**400) == "an integer of 401 digits"
    assert brief(list(range(10**5))).startswith("a list of 100000 items")
    long = brief("x" * 10_000)
    assert len(long) < MAX_SHOWN + 40 and "10002 characters" in long
    assert "\n" not in brief("two\nlines")


# ---- numbers and seeds --------------------------------------------------------------------------------------------
def test_an_integer_too_large_for_a_float_is_out_of_range(tmp_path, capsys):
    sc = tmp_path / "huge.toml"
    sc.write_text(_scenario_text(capsys).replace("horizon_s = 400.0", f"horizon_s = {HUGE}"))
    _one_line(capsys, ["simulate", str(sc), "--controller", "pca-repro-v1"], "simulation.horizon_s",
              "an integer of 401 digits", "accepted")  # fmt: skip
    ctl = tmp_path / "huge-gain.toml"
    text = _controller_text(capsys)
    assert "[gains.Q]\nkappa = " in text
    ctl.write_text(text.replace("[gains.Q]\nkappa = ", f"[gains.Q]\nkappa = {HUGE}\n# was "))
    _one_line(capsys, ["simulate", "paper-repro-v1", "--controller", str(ctl)], "gains.Q.kappa", "accepted")


def test_a_seed_beyond_a_table_column_is_refused_before_a_campaign_starts(tmp_path, capsys):
    sc = tmp_path / "seed.toml"
    sc.write_text(_scenario_text(capsys).replace("seed = 1", f"seed = {2**64 + 1}", 1))
    plan = _plan(tmp_path, f'id = "seeds"\nscenario = "{sc}"\ncontrollers = ["pca-repro-v1"]\nhorizon_s = 1.0\n')
    out = tmp_path / "out"
    _one_line(capsys, ["campaign", "run", plan, "--out", str(out), "--no-progress"], "uncertainty.seed",
              "9200000000000000000")  # fmt: skip
    assert not out.exists()
    root = _plan(tmp_path, 'id = "roots"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro-v1"]\n'
                           f'root_seed = {2**64}\nhorizon_s = 1.0\n', "root.toml")  # fmt: skip
    _one_line(capsys, ["campaign", "run", root, "--out", str(out), "--no-progress"], "root_seed")


# ---- plan ids are names -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("pid", ["../escape", "", "a\\u0000b", "a/b", ".hidden", "x" * 101, "two\\nlines"])
def test_a_plan_id_is_a_name_not_a_path(tmp_path, capsys, pid, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plan = _plan(tmp_path, f'id = "{pid}"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro-v1"]\n'
                           'horizon_s = 1.0\n')  # fmt: skip
    before = sorted(p.name for p in tmp_path.parent.iterdir())
    _one_line(capsys, ["campaign", "run", plan, "--no-progress"], ".id", "accepted a name")
    assert sorted(p.name for p in tmp_path.parent.iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.toml"]


# ---- only regular files are read ----------------------------------------------------------------------------------
def test_a_device_a_fifo_and_a_folder_are_refused_before_reading(tmp_path, capsys):
    _one_line(capsys, ["simulate", "/dev/zero", "--controller", "pca-repro-v1"], "/dev/zero", "not a regular file")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    _one_line(capsys, ["params", "check", str(fifo)], "fifo.toml", "not a regular file")  # would block on open
    _one_line(capsys, ["simulate", str(tmp_path), "--controller", "pca-repro-v1"], "a folder")


# ---- damaged results and manifests --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def written_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "run"
    assert main(["simulate", "paper-repro-v1", "--controller", "pca-repro-v1", "--horizon", "1", "--out", str(d)]) == 0
    return d


def test_a_truncated_or_garbage_result_is_one_line_naming_its_folder(tmp_path, capsys, written_run):
    import shutil

    trunc = tmp_path / "trunc"
    shutil.copytree(written_run, trunc)
    text = (trunc / "metrics.json").read_text()
    (trunc / "metrics.json").write_text(text[: len(text) // 2])
    _one_line(capsys, ["plot", str(trunc)], str(trunc), "not a run hfvlab can read", "JSONDecodeError")
    garbage = tmp_path / "garbage"
    shutil.copytree(written_run, garbage)
    (garbage / "timeseries.parquet").write_bytes(b"PAR1" + os.urandom(64) + b"PAR1")
    _one_line(capsys, ["plot", str(garbage)], str(garbage), "not a run hfvlab can read")


@pytest.mark.parametrize("doc", ["[]", '{"plan": 5}', '{"fingerprint": "x"}', '{"fingerprint": "x", "plan": {"id": 5}}',
                                 "{not json"])  # fmt: skip
@pytest.mark.parametrize("command", ["report", "replay"])
def test_a_malformed_campaign_manifest_is_one_line(tmp_path, capsys, doc, command):
    folder = tmp_path / "camp"
    folder.mkdir()
    (folder / "plan.json").write_text(doc)
    argv = ["campaign", "report", str(folder)] if command == "report" else \
        ["campaign", "replay", str(folder), "0", "--controller", "pca-repro-v1"]  # fmt: skip
    line = _one_line(capsys, argv)
    assert "plan.json" in line or "(resolved)" in line, line


# ---- outputs: a folder in a file's place, a full disk ----------------------------------------------------------------
def test_a_folder_where_the_output_file_goes_is_one_line_naming_it(tmp_path, capsys):
    out = tmp_path / "run"
    (out / "timeseries.csv").mkdir(parents=True)
    _one_line(capsys, ["simulate", "paper-repro-v1", "--controller", "pca-repro-v1", "--horizon", "1", "--format",
                       "csv", "--out", str(out)], "timeseries.csv", "Is a directory")  # fmt: skip
    assert sorted(p.name for p in out.iterdir()) == ["timeseries.csv"]  # no temporary left beside it


@pytest.mark.parametrize("fmt", ["parquet", "csv", "mat"])
def test_a_full_disk_is_one_line_naming_the_file_and_leaves_no_folder(tmp_path, capsys, written_run, fmt):
    # a file-size limit makes a write fail as a full disk does (Python ignores SIGXFSZ: the write raises EFBIG)
    out = tmp_path / "new"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, hard))
    try:
        line = _one_line(capsys, ["simulate", "paper-repro-v1", "--controller", "pca-repro-v1", "--horizon", "5",
                                  "--format", fmt, "--out", str(out)], f"timeseries.{fmt}", "File too large")  # fmt: skip
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert not out.exists(), line  # the folder made for the run is not left behind


# ---- broken plug-ins ----------------------------------------------------------------------------------------------
PLUGINS = '''
import numpy as np
from hfvlab.control.pi import PIKnown


class RaisesInit(PIKnown):
    name = "raises-init"

    def initial_state(self, setup):
        raise RuntimeError("boom in initial_state")


class StringParams(PIKnown):
    name = "string-params"

    def parameters(self, setup):
        return "not numbers"


class MatrixParams(PIKnown):
    name = "matrix-params"

    def parameters(self, setup):
        return np.ones((2, 2))
'''


@pytest.mark.parametrize(("cls", "needles"), [("RaisesInit", ("raises-init", "initial_state()", "boom")),
                                              ("StringParams", ("string-params", "parameters()")),
                                              ("MatrixParams", ("matrix-params", "parameters must return a vector"))])  # fmt: skip
def test_a_plugin_whose_own_code_fails_is_one_line_naming_it(tmp_path, capsys, cls, needles):
    mod = tmp_path / "broken_plugins.py"
    mod.write_text(PLUGINS)
    _one_line(capsys, ["simulate", "paper-repro-v1", "--controller", f"{mod}:{cls}", "--horizon", "1",
                       "--out", str(tmp_path / "o")], *needles)  # fmt: skip
    assert not (tmp_path / "o").exists()


def test_a_plugin_that_exits_on_import_is_an_error_not_a_success(tmp_path, capsys):
    mod = tmp_path / "exits.py"
    mod.write_text("import sys\nsys.exit(0)\n")
    _one_line(capsys, ["simulate", "paper-repro-v1", "--controller", f"{mod}:X", "--horizon", "1"], "SystemExit")


# ---- caps and duplicates ------------------------------------------------------------------------------------------
def test_a_huge_grid_is_refused_before_anything_is_built(tmp_path, capsys):
    vals = ", ".join(str(1.0 + i) for i in range(1000))
    plan = _plan(tmp_path, 'id = "grid"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\n[[grid]]\nbase = "pca-repro-v1"\n'
                           f'[grid.values]\n"gains.Q.kappa" = [{vals}]\n"gains.h.kappa" = [{vals}]\n')  # fmt: skip
    _one_line(capsys, ["campaign", "run", plan, "--out", str(tmp_path / "g"), "--no-progress"], "1000000 combinations",
              "at most 10000", limit_s=5.0)  # fmt: skip


def test_equal_grid_values_and_patterns_are_refused_naming_them(tmp_path, capsys):
    plan = _plan(tmp_path, 'id = "grid"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\n[[grid]]\nbase = "pca-repro-v1"\n'
                           '[grid.values]\n"gains.Q.kappa" = [10, 10.0]\n')  # fmt: skip
    _one_line(capsys, ["campaign", "run", plan, "--out", str(tmp_path / "g"), "--no-progress"], "gains.Q.kappa",
              "given twice")  # fmt: skip
    plan = _plan(tmp_path, 'id = "pat"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro-v1"]\nhorizon_s = 1.0\n'
                           '[signs]\nmode = "faults"\npatterns = [[0, 1], [1, 1], [0, 1]]\n', "pat.toml")  # fmt: skip
    _one_line(capsys, ["campaign", "run", plan, "--out", str(tmp_path / "p"), "--no-progress"], "signs.patterns",
              "[0, 1] is given twice")  # fmt: skip


def test_patterns_times_variants_are_capped_before_the_variants_are_built(tmp_path, capsys):
    variants = "".join(f'[[variants]]\nname = "v{i}"\n"reference.V.target" = {7700.0 + i * 0.01}\n' for i in range(70_000))
    plan = _plan(tmp_path, 'id = "var"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro-v1"]\n'
                           f'[signs]\nmode = "design"\n{variants}')  # fmt: skip
    _one_line(capsys, ["campaign", "run", plan, "--out", str(tmp_path / "v"), "--no-progress"], "16 sign patterns",
              "70000 variants", "at most 1000000")  # fmt: skip


def test_a_long_value_is_summarised_in_its_message(tmp_path, capsys):
    sc = tmp_path / "omega.toml"
    text = _scenario_text(capsys)
    assert "[initial]\n" in text
    sc.write_text(text.replace("[initial]\n", "[initial]\nomega = [" + ", ".join(["0.05"] * 100_000) + "]\n", 1))
    line = _one_line(capsys, ["simulate", str(sc), "--controller", "pca-repro-v1"], "initial.omega",
                     "a list of 100000 items")  # fmt: skip
    assert len(line) < 300


def test_the_written_run_still_reads(written_run):
    # the checks above refuse damaged folders, not good ones
    from hfvlab.sim.result import SimulationResult

    res = SimulationResult.load(written_run)
    assert res.t.size > 1 and json.loads((written_run / "metrics.json").read_text())["status"] == res.status.name
    assert Path(written_run, "timeseries.parquet").is_file()


def test_a_search_with_an_invalid_second_choice_writes_nothing(tmp_path, capsys):
    plan = _plan(tmp_path, 'id = "tiny-search"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\n[search]\n'
                           'base = "pca-repro-v1"\ninitial = 2\nrefine = 0\n'
                           '[search.parameters."gains.Q.kappa"]\nlow = 1.0\nhigh = 10.0\n'
                           '[search.parameters.nussbaum]\nchoices = ["proposed", "bogus"]\n')  # fmt: skip
    out = tmp_path / "search"
    _one_line(capsys, ["search", plan, "--out", str(out)], "nussbaum", "'bogus'", "accepted")
    assert not out.exists()


def test_the_same_plan_named_three_ways_has_one_fingerprint(tmp_path, monkeypatch, capsys):
    client = tmp_path / "client"
    client.mkdir()
    assert main(["params", "show", "flexible"]) == 0
    (client / "veh.toml").write_text(capsys.readouterr().out)
    (client / "plug.py").write_text('from hfvlab.control.pi import PIKnown\n\n\nclass MyPI(PIKnown):\n    name = "my-pi"\n')
    (client / "plan.toml").write_text('id = "fp"\ncontrollers = ["pca-repro-v1", "plug.py:MyPI"]\nhorizon_s = 1.0\n'
                                      '[scenario]\nid = "mine"\nparams = "veh.toml"\n')  # fmt: skip
    from hfvlab.campaigns.plan import load_plan

    monkeypatch.chdir(tmp_path)
    relative = load_plan("client/plan.toml")
    absolute = load_plan(str(client / "plan.toml"))
    monkeypatch.chdir(client)
    inside = load_plan("plan.toml")
    # the parameter file next to the plan is the one read (not a set named "veh.toml", nor a file of the caller's)
    assert sorted(f.role for f in relative.files) == ["controllers[my-pi]", "scenario.params"]
    monkeypatch.chdir(tmp_path)
    assert relative.fingerprint() == absolute.fingerprint() == inside.fingerprint()


# ---- a run's two files are one: a kill or a full disk between them never leaves a mismatched pair ----------------
KILLED_AFTER = """
import os, signal, sys

real = os.replace


def replace(src, dst):  # the process is killed once the first file of the pair is in place
    real(src, dst)
    if os.path.basename(str(dst)).startswith(sys.argv[1]):
        os.kill(os.getpid(), signal.SIGKILL)


os.replace = replace
if sys.argv[2] == "save":
    from hfvlab.control.presets import preset
    from hfvlab.scenarios import scenario
    from hfvlab.sim.simulate import simulate

    simulate(scenario("paper-repro-v1"), preset("pca-repro"), horizon=2.0).save(sys.argv[3])
else:
    from hfvlab.cli import main

    sys.exit(main(sys.argv[2:]))
"""
PAIRS = {"parquet": ("timeseries.parquet", "metrics.json"), "csv": ("timeseries.csv", "metrics.json"),
         "save": ("result.npz", "result.json")}  # fmt: skip


def _first_run(d: Path, how: str):
    """Run A, 1 s, written into d as ``how`` says; returns it as loaded."""
    from hfvlab.control.presets import preset
    from hfvlab.scenarios import scenario
    from hfvlab.sim.result import SimulationResult
    from hfvlab.sim.simulate import simulate

    res = simulate(scenario("paper-repro-v1"), preset("pca-repro"), horizon=1.0)
    if how == "save":
        res.save(d)
    else:
        res.write(d, how)
    return SimulationResult.load(d)


def _second_run_argv(d: Path, how: str) -> list[str]:
    """Run B, 2 s, into the same folder."""
    if how == "save":
        return ["save", str(d)]
    return ["simulate", "paper-repro-v1", "--controller", "pca-repro", "--horizon", "2", "--format", how, "--out",
            str(d)]  # fmt: skip


@pytest.mark.parametrize("how", sorted(PAIRS))
def test_a_kill_between_a_runs_two_files_leaves_a_folder_that_is_refused(tmp_path, capsys, how):
    import subprocess
    import sys

    from hfvlab.errors import InputError
    from hfvlab.sim.result import SimulationResult

    d = tmp_path / "run"
    _first_run(d, how)
    data, meta = PAIRS[how]
    killed = subprocess.run([sys.executable, "-c", KILLED_AFTER, data, *_second_run_argv(d, how)], capture_output=True,
                            text=True, timeout=600)  # fmt: skip
    assert killed.returncode == -9, killed.stderr
    # run B's data beside run A's metadata: refused in one line naming both, never read as one run
    with pytest.raises(InputError) as err:
        SimulationResult.load(d)
    assert "\n" not in str(err.value) and data in str(err.value) and meta in str(err.value), str(err.value)
    assert "does not belong" in str(err.value)
    _one_line(capsys, ["plot", str(d)], str(d), data, "does not belong")
    # the temporary the kill left behind is removed by the next write into the folder, which reads back whole
    assert any(p.name.startswith(f".{meta}.tmp-") for p in d.iterdir())
    again = _first_run(d, how)
    assert sorted(p.name for p in d.iterdir()) == sorted(PAIRS[how]) and again.t_end_s == pytest.approx(1.0)


@pytest.mark.parametrize("how", sorted(PAIRS))
def test_a_full_disk_at_a_runs_second_file_keeps_the_run_before(tmp_path, capsys, how, monkeypatch):
    import errno

    import numpy as np

    from hfvlab.sim.result import SimulationResult

    d = tmp_path / "run"
    before = _first_run(d, how)
    data, meta = PAIRS[how]
    real = Path.write_text

    def full(self, *args, **kwargs):  # the disk fills up as the metadata is written
        if meta in self.name:
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    if how == "save":
        from hfvlab.control.presets import preset
        from hfvlab.scenarios import scenario
        from hfvlab.sim.simulate import simulate

        with pytest.raises(OSError, match="No space left") as err:
            simulate(scenario("paper-repro-v1"), preset("pca-repro"), horizon=2.0).save(d)
        assert err.value.filename == str(d / meta)
    else:
        _one_line(capsys, _second_run_argv(d, how), str(d / meta), "No space left on device")
    monkeypatch.undo()
    after = SimulationResult.load(d)  # the run before, whole: its data and its metadata
    assert sorted(p.name for p in d.iterdir()) == sorted(PAIRS[how])
    assert after.t_end_s == before.t_end_s == pytest.approx(1.0) and after.meta == before.meta
    np.testing.assert_array_equal(after.states, before.states)


# ---- reproduce and robustness run on a full disk: said before the first flight, nothing recorded lost ------------
def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() if p.is_file() else b"" for p in sorted(d.rglob("*"))}


def _no_flights(monkeypatch, where: str, name: str) -> list:
    flights: list = []

    def flown(*args, **kwargs):
        flights.append(args)
        raise AssertionError("a flight before the output folder was found writable")

    monkeypatch.setattr(f"{where}.{name}", flown)
    return flights


@pytest.fixture
def limited():
    """Set a file-size limit for the block (a write beyond it fails with EFBIG, as a full disk fails with ENOSPC)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)

    @contextlib.contextmanager
    def limit(size):
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, hard))
        try:
            yield
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))

    return limit


REPRODUCE = ["--horizon", "0.05", "--mc-samples", "1", "--serial", "--no-progress"]


def _cached_run(out: Path, k: int) -> None:
    """A run of the reproduction recorded before, in its cache folder (``reproduce`` loads it rather than flying)."""
    from hfvlab.reproduction.reproduce import _folder, reproduction_runs
    from hfvlab.sim.simulate import simulate

    spec = reproduction_runs(0.05)[k]
    simulate(spec.scenario, spec.controller).save(_folder(spec, out / "runs"))


def test_reproduce_on_a_full_disk_flies_nothing_and_keeps_its_cached_runs(tmp_path, capsys, monkeypatch, limited):
    out = tmp_path / "repro"
    _cached_run(out, 1)
    before = _files(out)
    flights = _no_flights(monkeypatch, "hfvlab.sim.simulate", "simulate")
    with limited(0):  # --force too: the runs recorded before are removed only once the folder takes new ones
        _one_line(capsys, ["reproduce", "--out", str(out), "--force", *REPRODUCE], str(out), "File too large",
                  "before any work")  # fmt: skip
    assert flights == []
    assert _files(out) == before


def test_reproduce_when_the_disk_fills_up_later_leaves_no_half_run(tmp_path, capsys, limited):
    from hfvlab.files import PROBE_BYTES
    from hfvlab.reproduction.reproduce import reproduction_runs
    from hfvlab.sim.simulate import simulate

    # the limit takes the first run's result.npz and the test write, not its result.json
    spec = reproduction_runs(0.05)[0]
    sizes = {p.name: p.stat().st_size for p in simulate(spec.scenario, spec.controller).save(tmp_path / "s").iterdir()}
    assert PROBE_BYTES <= sizes["result.npz"] < sizes["result.json"], sizes
    out = tmp_path / "repro"
    _cached_run(out, 1)
    before = _files(out)
    with limited(sizes["result.npz"]):
        _one_line(capsys, ["reproduce", "--out", str(out), *REPRODUCE], str(out / "runs"), "result.json",
                  "File too large")  # fmt: skip
    assert _files(out) == before  # the cached run kept; no half-written run, no temporary


def test_a_forced_reproduce_whose_disk_fills_up_later_keeps_the_runs_recorded_before(tmp_path, capsys, limited):
    from hfvlab.reproduction.reproduce import reproduction_runs
    from hfvlab.sim.simulate import simulate

    spec = reproduction_runs(0.05)[0]
    sizes = {p.name: p.stat().st_size for p in simulate(spec.scenario, spec.controller).save(tmp_path / "s").iterdir()}
    out = tmp_path / "repro"
    _cached_run(out, 1)
    (out / "campaigns" / "some-plan").mkdir(parents=True)
    (out / "campaigns" / "some-plan" / "plan.json").write_text("{}")
    before = _files(out)
    with limited(sizes["result.npz"]):  # the test write passes; the first run's result.json does not
        _one_line(capsys, ["reproduce", "--out", str(out), "--force", *REPRODUCE], "result.json", "File too large")
    assert _files(out) == before  # the old runs and campaigns back, nothing of the new computation, no temporary


def test_what_a_killed_forced_reproduce_set_aside_is_put_back(tmp_path, capsys):
    from hfvlab.reproduction.reproduce import _restore_set_aside, _set_aside

    out = tmp_path / "repro"
    _cached_run(out, 1)
    before = _files(out)
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # a process id no process has now
    with pytest.raises(KeyboardInterrupt), _set_aside(out, (out / "runs", out / "campaigns"), True):
        assert not (out / "runs").exists()
        (out / "runs").mkdir()
        (out / "runs" / "half").write_text("half of a new computation")
        raise KeyboardInterrupt
    assert _files(out) == before  # an interrupt puts them back
    with _set_aside(out, (out / "runs", out / "campaigns"), True):
        (out / "runs").mkdir()
        (out / "runs" / "half").write_text("half of a new computation")
        (out / f".replaced.tmp-{os.getpid()}").rename(out / f".replaced.tmp-{child.pid}")  # as if killed here
        (out / f".replaced.tmp-{os.getpid()}").mkdir()
    assert _files(out) != before
    (out / ".replaced.tmp-1").mkdir()  # a process that still runs (init): left alone
    capsys.readouterr()
    _restore_set_aside(out)
    assert "restored" in capsys.readouterr().err
    assert (out / ".replaced.tmp-1").is_dir()
    (out / ".replaced.tmp-1").rmdir()
    assert _files(out) == before


def test_robustness_run_on_a_full_disk_flies_nothing_and_keeps_its_evaluations(tmp_path, capsys, monkeypatch,
                                                                                limited):  # fmt: skip
    out = tmp_path / "robust"
    (out / "evals").mkdir(parents=True)
    (out / "evals" / "0123456789abcdef.parquet").write_bytes(b"an evaluation recorded before")
    before = _files(out)
    flights = _no_flights(monkeypatch, "hfvlab.studies.robustness", "_one")
    with limited(0):
        _one_line(capsys, ["robustness", "run", "--out", str(out), "--serial", "--no-progress", "--controllers",
                           "pca-repro", "--axes", "delay"], str(out), "File too large", "before any work")  # fmt: skip
    assert flights == []
    assert _files(out) == before
