"""Command line: params and trim (exit status 2 and one-line errors on bad input)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from hfvlab.cli import main


def test_trim_json_has_the_documented_keys(capsys):
    assert main(["trim", "--params", "rigid", "--V", "7700", "--h", "88000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"alpha_deg", "de_deg", "Phi", "eta", "residual"} <= set(out)
    assert out["alpha_deg"] == pytest.approx(2.016, abs=1e-3) and out["eta"] == [] and out["residual"] < 1e-9


def test_params_show_output_loads_back(tmp_path, capsys):
    assert main(["params", "show", "flexible"]) == 0
    path = tmp_path / "shown.toml"
    path.write_text(capsys.readouterr().out)
    assert main(["trim", "--params", str(path), "--V", "7700", "--h", "88000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["eta"]) == 3 and out["alpha_deg"] == pytest.approx(1.933, abs=1e-3)


def test_params_check_reports_validity_and_trim(capsys):
    assert main(["params", "check", "rigid", "--V", "7702.0808", "--h", "85000"]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "alpha = 1.644" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["trim", "--params", "nope", "--V", "7700", "--h", "88000"], "known sets: flexible, rigid"),
        (["trim", "--params", "rigid", "--V", "nan", "--h", "88000"], "expected a finite number"),
        (["trim", "--params", "rigid", "--V", "-5", "--h", "88000"], "trim.V = -5.0 is out of range"),
        (["trim", "--params", "rigid", "--V", "3000", "--h", "88000"], "no trim inside the actuator limits"),
        (["params", "show", "/no/such/file.toml"], "parameter file '/no/such/file.toml' not found"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_installed_entry_point_reports_errors_without_traceback(tmp_path):
    # from an empty compilation cache (a fresh clone's): the bad trim point is refused before anything compiles,
    # so the one line is the error, not an announcement of a compilation that is not going to happen
    import os

    for argv in (["trim", "--params", "rigid", "--V", "7700", "--h", "1e9"],
                 ["linearize", "--params", "rigid", "--V", "-5", "--h", "88000"],
                 ["params", "check", "rigid", "--V", "7700", "--h", "1e9"]):  # fmt: skip
        proc = subprocess.run([sys.executable, "-m", "hfvlab.cli", *argv], capture_output=True, text=True,
                              env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")})  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hfvlab: error: trim."), proc.stderr


def test_every_command_has_help_with_an_example(capsys):
    for argv in (["--help"], ["trim", "--help"], ["params", "show", "--help"], ["params", "check", "--help"]):
        assert main(argv) == 0
        assert "example:" in capsys.readouterr().out


_FIRST_PROCESS = """
from hfvlab.plant import load_parameters
from hfvlab.plant.dynamics import derivatives
from hfvlab.plant.trim import _newton
from hfvlab.scenarios.registry import scenario
from hfvlab.sim.cache import is_cached
from hfvlab.sim.setup import nominal_trim, plant_for

sc = scenario("paper-repro-v1")
params = load_parameters(sc.params)
nominal_trim(sc, params)  # the first trim compiles the plant's functions and caches them
plant_for(sc, params)  # then the plant is built, which checks the cache's freshness
print(is_cached(_newton), is_cached(derivatives))
"""


def test_the_first_process_keeps_the_plant_code_it_compiled(tmp_path):
    """A process on an empty compile cache trims (compiling the plant's functions), then builds the plant: the
    machine code it compiled stays on disk for the next process. (The freshness check ran after the first trim and,
    finding no marker yet, deleted what that trim had just cached: the next process compiled it again, ~19 s.)"""
    proc = subprocess.run([sys.executable, "-c", _FIRST_PROCESS], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")})  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "True"]
