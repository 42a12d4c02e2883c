"""Limits checked before anything is allocated or run: each refused input gives status 2 and one line that names
the field (or flag) and the accepted range, fast, and nothing is written."""

from __future__ import annotations

import time

import pytest
import tomli_w

from hfvlab.cli import main
from hfvlab.scenarios import scenario


def _scenario_file(tmp_path, **edits):
    t = scenario("paper-v1").to_mapping()
    for dotted, value in edits.items():
        node = t
        *head, last = dotted.split(".")
        for k in head:
            node = node[k]
        node[last] = value
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(t))
    return str(f)


def _refused(argv, capsys, *needles, within_s=5.0):
    t0 = time.perf_counter()
    rc = main(argv)
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("hfvlab: error:") and err.count("\n") == 1 and "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert took < within_s, took
    return err


def test_deeply_nested_toml_is_refused_by_file_for_every_kind(tmp_path, capsys):
    f = tmp_path / "deep.toml"
    f.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    _refused(["simulate", str(f), "--controller", "pca"], capsys, "nested too deeply", "scenario file")
    _refused(["params", "check", str(f)], capsys, "nested too deeply", "parameter file")
    _refused(["campaign", "run", str(f), "--serial"], capsys, "nested too deeply", "campaign plan")


def test_absurd_vehicle_numbers_and_unknown_bases_name_the_field(tmp_path, capsys):
    f = tmp_path / "v.toml"
    f.write_text('[v]\nbase = "rigid"\n[v.vehicle]\nmass = 1e300\n')
    _refused(["params", "check", f"{f}:v"], capsys, "v.vehicle.mass = 1e+300", "(0, 1e+06] slug/ft")
    f.write_text('[v]\nbase = "nosuch"\n')
    _refused(["params", "check", f"{f}:v"], capsys, "v.base = 'nosuch'", "flexible, rigid")


def test_a_reference_outside_the_envelope_is_refused_with_the_box(tmp_path, capsys):
    f = _scenario_file(tmp_path, **{"reference.V.target": 1e9})
    _refused(["simulate", f, "--controller", "pca", "--out", str(tmp_path / "o")], capsys,
             "reference.V.target = 1e+09 ft/s", "envelope.V_ft_s = (3000, 15000) ft/s")  # fmt: skip
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("edits", "needles"),
    [
        ({"simulation.horizon_s": 1e7}, ("simulation.horizon_s = 10000000.0", "(0, 100000] s")),
        ({"simulation.dt_s": 1e-7}, ("simulation.dt_s = 1e-07 s", "4e+09 RK4 steps", "at most 1e+09")),
        ({"simulation.horizon_s": 9e4, "simulation.record_every": 1}, ("9e+07 records", "at most 5,000,000")),
    ],
)
def test_runs_too_long_or_too_fine_are_refused_before_allocating(tmp_path, capsys, edits, needles):
    f = _scenario_file(tmp_path, **edits)  # before: "Unable to allocate 522 GiB" after minutes, or a MemoryError
    _refused(["simulate", f, "--controller", "pca"], capsys, *needles)


def test_a_feasibility_grid_too_fine_is_refused_before_allocating(capsys):
    _refused(["feasibility", "paper-v1", "--grid-dt", "1e-9"], capsys, "feasibility.grid_dt = 1e-09 s",
             "at most 1,000,000", "grid_dt >= 0.0004 s")  # fmt: skip


@pytest.mark.parametrize(
    ("flag", "value", "needle"),
    [
        ("--workers", "-1", "argument --workers: -1 is out of range: accepted integers in [1, 256]"),
        ("--workers", "0", "argument --workers: 0 is out of range"),
        (
            "--samples",
            "1000000000",
            "argument --samples: 1000000000 is out of range: accepted integers in [1, 1,000,000]",
        ),
        ("--samples", "0", "argument --samples: 0 is out of range"),
        ("--horizon", "1e7", "argument --horizon: 1e+07 is out of range: accepted (0, 100000] s"),
        ("--scheduler", "garbage", "argument --scheduler: expected a scheduler address like tcp://HOST:PORT"),
        ("--scheduler", "tcp://127.0.0.1:99999", "port 99999 is out of range"),
    ],
)
def test_campaign_and_search_flags_are_range_checked(tmp_path, capsys, flag, value, needle):
    for cmd in (["campaign", "run", "signs-full-v1"], ["search", "omega-grid-v1"]):
        _refused([*cmd, flag, value, "--out", str(tmp_path / "o")], capsys, needle)
        assert not (tmp_path / "o").exists()


def test_an_unreachable_scheduler_fails_fast_with_one_line(tmp_path, capsys, monkeypatch):
    import socket

    import hfvlab.campaigns.run as run

    monkeypatch.setattr(run, "CONNECT_TIMEOUT_S", 1)
    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    _refused(["campaign", "run", "signs-full-v1", "--scheduler", f"tcp://127.0.0.1:{port}", "--no-progress",
              "--out", str(tmp_path / "o")], capsys, f"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answered",
             within_s=8.0)  # fmt: skip
