"""Scenario and controller files (TOML round trip, validation), feasibility, and the simulate CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import tomli_w

from hfvlab.cli import main
from hfvlab.control.config import ControllerConfig, load_controller_config
from hfvlab.control.presets import preset, preset_names
from hfvlab.errors import InputError
from hfvlab.feasibility import check_feasibility
from hfvlab.plant import derivatives
from hfvlab.scenarios import Scenario, load_scenario_file, scenario, scenario_ids
from hfvlab.sim.setup import plant_for


@pytest.mark.parametrize("sid", scenario_ids())
def test_registered_scenarios_round_trip_through_toml(tmp_path, sid):
    sc = scenario(sid)
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(sc.to_mapping()))
    assert load_scenario_file(path) == sc
    assert sid.endswith("-v1")


@pytest.mark.parametrize("name", preset_names())
def test_presets_round_trip_through_toml(tmp_path, name):
    cfg = preset(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(cfg.to_mapping()))
    assert load_controller_config(path) == cfg


def test_presets_are_the_printed_members():
    pca, ccb, cub = preset("pca"), preset("ccb"), preset("cub")
    assert (pca.nussbaum, pca.barrier, pca.integral, pca.leakage) == ("proposed", "iblf", True, "integrable")
    assert (ccb.nussbaum, ccb.barrier, ccb.integral, ccb.leakage) == ("conventional", "none", False, "constant")
    assert (cub.nussbaum, cub.barrier, cub.integral) == ("none", "none", False)
    g = pca.gains
    assert (g.V.kappa, g.V.l, g.h.kappa, g.h.l, g.Q.kappa, g.Q.l, g.V.Gamma, g.Q.rho, g.gamma.tau) == (
        2.5, 3.0, 1.5, 2.0, 50.0, 2.0, 5.0, 0.5, 0.5)  # fmt: skip
    assert pca.omega0 == (0.05,) * 4 and pca.start == "as_printed"


def test_partial_controller_file_takes_defaults_and_rejects_typos(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('nussbaum = "conventional"\n[gains.Q]\nkappa = 10.0\n')
    cfg = load_controller_config(path)
    assert cfg.name == "mine" and cfg.nussbaum == "conventional" and cfg.gains.Q.kappa == 10.0
    assert cfg.gains.V.kappa == 2.5 and cfg.gains.Q.l == 2.0  # the other gains of the channel keep Section V's
    path.write_text("[gains.Q]\nkapa = 10.0\n")
    with pytest.raises(InputError, match=r"gains\.Q: unknown field\(s\) kapa; known fields: Gamma, kappa, l, rho"):
        load_controller_config(path)
    path.write_text("[gains.q]\nkappa = 10.0\n")
    with pytest.raises(InputError, match=r"gains: unknown field\(s\) q; known fields: Q, V, alpha, gamma, h"):
        load_controller_config(path)
    path.write_text('barrier = "blf"\n')
    with pytest.raises(InputError, match=r"controller\.barrier = 'blf': accepted 'iblf', 'none'"):
        load_controller_config(path)
    path.write_text("[gains.Q]\ntau = 0.0\n")
    with pytest.raises(InputError, match=r"gains\.Q\.tau = 0\.0 is out of range: accepted \(0, inf\) s"):
        load_controller_config(path)


def test_every_option_combination_builds():
    from itertools import product

    for nus, bar, integ, leak, start in product(("proposed", "conventional", "none"), ("iblf", "none"),
                                                (True, False), ("integrable", "constant", "integrable_floor"),
                                                ("as_printed", "bumpless")):  # fmt: skip
        cfg = ControllerConfig(nussbaum=nus, barrier=bar, integral=integ, leakage=leak, start=start,
                               leakage_floor=0.01)  # fmt: skip
        from hfvlab.sim.simulate import simulate

        res = simulate("paper-nominal-v1", cfg, horizon=0.02)
        assert res.t.size >= 2 and np.all(np.isfinite(res.states[0]))


def test_scenario_file_errors_name_the_field(tmp_path):
    t = scenario("paper-v1").to_mapping()
    t["simulation"]["dt_s"] = -1e-3
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(t))
    with pytest.raises(InputError, match=r"simulation\.dt_s = -0\.001 is out of range"):
        load_scenario_file(path)
    t = scenario("paper-v1").to_mapping()
    t["constraints"]["alpha_deg"] = [2.2, 1.0]
    path.write_text(tomli_w.dumps(t))
    with pytest.raises(InputError, match=r"constraints\.alpha_deg = \[2\.2, 1\]: the lower bound must be below"):
        load_scenario_file(path)
    t = scenario("paper-v1").to_mapping()
    t["reference"]["h"]["zeta"] = -1
    path.write_text(tomli_w.dumps(t))
    with pytest.raises(InputError, match=r"reference\.h\.zeta"):
        load_scenario_file(path)
    t = scenario("paper-v1").to_mapping()
    del t["faults"]
    t["fault"] = {}
    path.write_text(tomli_w.dumps(t))
    with pytest.raises(InputError, match=r"unknown field\(s\) fault"):
        load_scenario_file(path)


# ---- feasibility (numbers of an earlier, independent implementation of the same model) ----------------


def test_feasibility_of_the_paper_scenarios():
    nominal = check_feasibility("paper-nominal-v1")
    assert nominal.feasible
    assert nominal.peak("alpha_deg")[1] == pytest.approx(2.161, abs=2e-3)
    printed = check_feasibility("paper-v1")
    assert not printed.feasible
    assert printed.peak("alpha_deg")[1] == pytest.approx(2.47, abs=5e-3)
    assert printed.alpha_trim_start_deg > 2.2 and printed.time_outside("alpha_deg") > 1.0
    assert printed.peak("gamma_deg")[1] == pytest.approx(0.246, abs=2e-3)
    rigid = check_feasibility(scenario("paper-nominal-v1").replace(params="rigid"))
    assert rigid.peak("alpha_deg")[1] == pytest.approx(2.249, abs=2e-3) and not rigid.feasible


def test_feasibility_inversion_reproduces_the_reference_derivatives():
    # Put the plant in the needed state (static modes by fixed-point iteration of eq. 6) and check that
    # its own derivatives are those of the references: V' = V_r', h' = h_r', gamma' = d/dt gamma_needed.
    from hfvlab.plant.aero import forces, modal_force
    from hfvlab.reference import step_response

    sc = scenario("paper-nominal-v1")
    rep = check_feasibility(sc, grid_dt=0.5)
    p = plant_for(sc).pack()
    omega = np.array(plant_for(sc).params.modes.omega_rad_s)
    for k in (20, 100, 300):
        t = rep.t[k]
        (V, Vd, _), (h, hd, _) = step_response(sc.references.V, t)[:, 0], step_response(sc.references.h, t)[:, 0]
        u = np.array([rep.needed["Phi"][k], math.radians(rep.needed["de_deg"][k])])
        x = np.zeros(11)
        x[:4] = V, h, math.radians(rep.needed["gamma_deg"][k]), math.radians(rep.needed["alpha_deg"][k])
        for _ in range(50):
            qbar = forces(x, u[0], u[1], p)[4]
            for i in range(3):
                x[5 + 2 * i] = modal_force(i, x, u[1], qbar, p) / omega[i] ** 2
        f = derivatives(t, x, u, p)
        gdot = np.gradient(np.radians(rep.needed["gamma_deg"]), rep.t)[k]
        assert f[0] == pytest.approx(Vd, abs=1e-8)
        assert f[1] == pytest.approx(hd, rel=1e-10)
        assert f[2] == pytest.approx(gdot, abs=2e-7)


# ---- command line --------------------------------------------------------------------------------


def test_simulate_cli_writes_parquet_and_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "paper-v1", "--controller", "pca", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "CONSTRAINT_VIOLATED" in text and "Q left its constraint box" in text
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "CONSTRAINT_VIOLATED" and m["failure"]["channel"] == "Q"
    assert {"status", "t_end_s", "failure", "metrics", "margins", "scenario_id", "scenario", "parameter_set",
            "controller", "package_version", "dt_s", "wall_time_s"} <= set(m)  # fmt: skip
    assert set(m["metrics"]) == {"IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h", "MACA_Phi",
                                 "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg"}  # fmt: skip
    assert set(m["margins"]) == {"V", "h", "gamma", "alpha", "Q"} and "lower" in m["margins"]["alpha"]
    import pandas as pd

    df = pd.read_parquet(out / "timeseries.parquet")
    assert {"t", "V", "h", "alpha", "Phi", "de", "omega1", "N4", "W_norm_Q", "Psi_V", "Ups_Q", "beta_Q",
            "margin.Q.upper", "gamma_c", "alpha_cmd"} <= set(df)  # fmt: skip
    # the margin of Q to its upper bound shrinks to the failure (last good row still inside)
    assert df["margin.Q.upper"].iloc[-2] > 0 and df["margin.Q.upper"].iloc[-2] < df["margin.Q.upper"].iloc[0]
    assert df["t"].iloc[-1] == pytest.approx(m["failure"]["time_s"])


def test_scenario_show_edit_simulate(tmp_path, capsys):
    assert main(["scenario", "show", "paper-nominal-v1"]) == 0
    text = capsys.readouterr().out.replace("horizon_s = 400.0", "horizon_s = 0.5")
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--controller", "cub", "--out", str(tmp_path / "o")]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["scenario"]["simulation"]["horizon_s"] == 0.5 and m["t_end_s"] == pytest.approx(0.5)


def test_listing_and_feasibility_commands(capsys):
    assert main(["scenarios"]) == 0 and "paper-case1-v1" in capsys.readouterr().out
    assert main(["controllers"]) == 0 and "ccb" in capsys.readouterr().out
    assert main(["feasibility", "paper-nominal-v1", "--json", "--grid-dt", "1"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["feasible"] and rep["signals"]["alpha_deg"]["max"] == pytest.approx(2.16, abs=0.01)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "paper-v9", "--controller", "pca"], "unknown scenario 'paper-v9'"),
        (["simulate", "paper-v1", "--controller", "xyz"], "unknown controller 'xyz'"),
        (["simulate", "paper-v1", "--controller", "pca", "--dt", "0"], "simulation.dt_s = 0.0 is out of range"),
        (["simulate", "paper-v1", "--controller", "pca", "--horizon", "-3"], "simulation.horizon_s = -3.0"),
        (["feasibility", "paper-v1", "--grid-dt", "0"], "feasibility.grid_dt = 0.0 is out of range"),
    ],
)
def test_simulate_bad_input_exits_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_scenario_defaults_are_paper_v1():
    assert Scenario().constraints == scenario("paper-v1").constraints
    assert scenario("paper-v1").constraints.h_ft == (84500.0, 91500.0)  # D9's widened altitude box


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "paper-v1", "--controller", "pca", "--out", "{file}"],
        ["simulate", "paper-v1", "--controller", "pca", "--out", "{file}/sub"],
        ["reproduce", "--out", "{file}"],
        ["campaign", "run", "signs-full-v1", "--out", "{file}"],
        ["search", "examples/search_elevator.toml", "--out", "{file}"],
    ],
)
def test_out_is_checked_before_any_work(tmp_path, capsys, monkeypatch, argv):
    """A --out that names a file is one line and exit 2, before anything is flown (nothing is lost after a flight)."""
    import hfvlab.campaigns.run as run_mod
    import hfvlab.campaigns.search as search_mod
    import hfvlab.reproduction.reproduce as repro_mod
    import hfvlab.sim.simulate as sim_mod

    def boom(*a, **k):
        raise AssertionError("work started before --out was checked")

    for mod, name in ((sim_mod, "simulate"), (run_mod, "run_campaign"), (search_mod, "run_search"),
                      (repro_mod, "reproduce")):  # fmt: skip
        monkeypatch.setattr(mod, name, boom)
    f = tmp_path / "a-file"
    f.write_text("x")
    assert main([a.format(file=f) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and str(f) in err[0]


def test_run_folder_names_carry_no_commas_or_spaces():
    from hfvlab.cli import folder_name

    assert folder_name("paper-repro-v1@omega-grid-v1#3", "pca-search without nussbaum magnitude") == (
        "paper-repro-v1_omega-grid-v1_3__pca-search_without_nussbaum_magnitude"
    )
    assert folder_name("sample00001", "a, b (c)") == "sample00001__a_b_c"


def test_a_scenario_reads_its_parameter_file_from_its_own_folder(tmp_path, monkeypatch, capsys):
    from hfvlab.scenarios.scenario import load_scenario_file
    from hfvlab.sim.setup import scenario_parts

    folder = tmp_path / "study"
    folder.mkdir()
    assert main(["params", "show", "flexible"]) == 0
    (folder / "heavy.toml").write_text(capsys.readouterr().out)
    table = scenario("paper-repro-v1").to_mapping()
    table["params"] = "heavy.toml"
    (folder / "s.toml").write_text(tomli_w.dumps(table))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario_file(folder / "s.toml")
    assert scenario_parts(sc).params.origin.endswith("heavy.toml")
    table["params"] = "missing.toml"
    (folder / "s.toml").write_text(tomli_w.dumps(table))
    with pytest.raises(InputError, match="parameter file .*missing.toml' not found"):
        scenario_parts(load_scenario_file(folder / "s.toml"))
