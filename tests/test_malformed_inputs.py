"""Malformed inputs of every kind, through the command line: each gives exit status 2 exactly and one line that
names the field or flag (and, for a number, the accepted range), with no traceback and no output written.

The cases cover the command-line flags of every command, and scenario, parameter, controller and plan files
(wrong types, non-finite or out-of-range numbers, unknown keys, missing files, absurd sizes, deep nesting).
"""

from __future__ import annotations

import copy
import time

import pytest
import tomli_w

from hfvlab.cli import main
from hfvlab.scenarios import scenario

_SCEN = scenario("paper-v1").to_mapping()


def _edit(base: dict, edits: dict) -> dict:
    t = copy.deepcopy(base)
    for dotted, value in edits.items():
        node = t
        *head, last = dotted.split(".")
        for k in head:
            node = node.setdefault(k, {})
        if value is _DROP:
            del node[last]
        else:
            node[last] = value
    return t


_DROP = object()
DEEP = "a = " + "[" * 5000 + "]" * 5000 + "\n"

# ---- flags ---------------------------------------------------------------------------------------------------
FLAGS = [
    (["simulate", "paper-v1", "--controller", "pca", "--horizon", "-1"], ["simulation.horizon_s", "(0, 100000] s"]),
    (["simulate", "paper-v1", "--controller", "pca", "--horizon", "0"], ["simulation.horizon_s"]),
    (["simulate", "paper-v1", "--controller", "pca", "--horizon", "nan"], ["--horizon"]),
    (["simulate", "paper-v1", "--controller", "pca", "--horizon", "1e9"], ["simulation.horizon_s", "(0, 100000] s"]),
    (["simulate", "paper-v1", "--controller", "pca", "--horizon", "abc"], ["--horizon"]),
    (["simulate", "paper-v1", "--controller", "pca", "--dt", "0"], ["simulation.dt_s", "(0, 0.1] s"]),
    (["simulate", "paper-v1", "--controller", "pca", "--dt", "-1e-3"], ["--dt"]),
    (["simulate", "paper-v1", "--controller", "pca", "--dt", "1e-9"], ["dt_s", "RK4 steps"]),
    (["simulate", "paper-v1", "--controller", "pca", "--dt", "0.5"], ["dt"]),
    (["simulate", "paper-v1", "--controller", "pca", "--record-every", "0"], ["simulation.record_every", "[1, inf]"]),
    (["simulate", "paper-v1", "--controller", "pca", "--method", "euler"], ["--method"]),
    (["simulate", "paper-v1", "--controller", "pca", "--method", "dopri5", "--tolerance", "1"], ["tolerance"]),
    (["simulate", "paper-v1", "--controller", "pca", "--method", "dopri5", "--tolerance", "0"], ["tolerance"]),
    (["simulate", "paper-v1", "--controller", "pca", "--format", "xlsx"], ["--format"]),
    (["simulate", "paper-v1", "--controller", "nosuch"], ["nosuch"]),
    (["simulate", "nosuch-v1", "--controller", "pca"], ["nosuch-v1"]),
    (["simulate", "paper-v1", "--controller", "nosuch.py:Ctrl"], ["nosuch.py"]),
    (["simulate", "paper-v1", "--controller", "hfvlab.control.pi:Nope"], ["Nope"]),
    (["simulate", "paper-v1"], ["--controller"]),
    (["feasibility", "paper-v1", "--grid-dt", "0"], ["feasibility.grid_dt", "(0, 10] s"]),
    (["feasibility", "paper-v1", "--grid-dt", "1e-9"], ["grid_dt"]),
    (["feasibility", "nosuch-v1"], ["nosuch-v1"]),
    (["linearize", "--params", "flexible", "--V", "-1", "--h", "88000"], ["trim.V", "(0, 30000] ft/s"]),
    (["linearize", "--params", "flexible", "--V", "1e9", "--h", "88000"], ["trim.V", "(0, 30000] ft/s"]),
    (["linearize", "--params", "flexible", "--V", "7700", "--h", "nan"], ["--h"]),
    (["linearize", "--params", "nosuch", "--V", "7700", "--h", "88000"], ["nosuch"]),
    (["linearize", "--params", "flexible", "--V", "7700", "--h", "88000", "--outputs", "Z"], ["linearize.outputs", "Z"]),
    (["trim", "--params", "flexible", "--V", "0", "--h", "88000"], ["trim.V", "(0, 30000] ft/s"]),
    (["trim", "--params", "flexible", "--V", "7700", "--h", "1e9"], ["trim.h", "(-10000, 300000] ft"]),
    (["trim", "--params", "nosuch", "--V", "7700", "--h", "88000"], ["nosuch"]),
    (["params", "show", "nosuch"], ["nosuch"]),
    (["params", "check", "nosuch.toml"], ["nosuch.toml"]),
    (["scenario", "show", "nosuch-v1"], ["nosuch-v1"]),
    (["controller", "show", "nosuch"], ["nosuch"]),
    (["campaign", "show", "nosuch-v1"], ["nosuch-v1"]),
    (["campaign", "run", "signs-full-v1", "--samples", "0", "--serial"], ["--samples"]),
    (["campaign", "run", "signs-full-v1", "--samples", "-1", "--serial"], ["--samples"]),
    (["campaign", "run", "signs-full-v1", "--samples", "1000000000", "--serial"], ["--samples"]),
    (["campaign", "run", "signs-full-v1", "--workers", "-1"], ["--workers"]),
    (["campaign", "run", "signs-full-v1", "--workers", "0"], ["--workers"]),
    (["campaign", "run", "signs-full-v1", "--workers", "1000"], ["--workers"]),
    (["campaign", "run", "signs-full-v1", "--horizon", "0", "--serial"], ["--horizon"]),
    (["campaign", "run", "signs-full-v1", "--scheduler", "not an address"], ["--scheduler"]),
    (["campaign", "run", "signs-full-v1", "--scheduler", "tcp://host:notaport"], ["--scheduler"]),
    (["campaign", "report", "/nonexistent/folder"], ["/nonexistent/folder"]),
    (["campaign", "replay", "/nonexistent/folder", "0", "--controller", "pca"], ["/nonexistent/folder"]),
    (["search", "nosuch.toml"], ["nosuch.toml"]),
    (["plot", "/nonexistent/run"], ["/nonexistent/run"]),
    (["reproduce", "--horizon", "-1"], ["reproduce.horizon", "(0, inf) s"]),
    (["reproduce", "--mc-samples", "0"], ["reproduce.mc_samples"]),
    (["robustness", "run", "--axes", "wind"], ["--axes", "wind"]),
    (["robustness", "run", "--workers", "0"], ["--workers"]),
    (["robustness", "show", "/nonexistent/study"], ["/nonexistent/study"]),
    (["nosuchcommand"], ["nosuchcommand"]),
]

# ---- scenario files -------------------------------------------------------------------------------------------
SCENARIOS = [
    ({"simulation.horizon_s": 1e7}, ["simulation.horizon_s"]),
    ({"simulation.horizon_s": -5.0}, ["simulation.horizon_s"]),
    ({"simulation.dt_s": 1e-7}, ["simulation.dt_s", "RK4 steps"]),
    ({"simulation.dt_s": 0.0}, ["simulation.dt_s"]),
    ({"simulation.record_every": 0}, ["simulation.record_every"]),
    ({"simulation.horizon_s": 9e4, "simulation.record_every": 1}, ["records"]),
    ({"simulation.method": "euler"}, ["simulation.method"]),
    ({"simulation.tolerance": 0.5, "simulation.method": "dopri5"}, ["simulation.tolerance"]),
    ({"simulation.stop_on_violation": "sometimes"}, ["simulation.stop_on_violation"]),
    ({"simulation.speed": 2.0}, ["simulation", "speed"]),
    ({"initial.V_ft_s": -1.0}, ["initial.V_ft_s"]),
    ({"initial.V_ft_s": 1e9}, ["initial.V_ft_s"]),
    ({"initial.h_ft": float("nan")}, ["initial.h_ft"]),
    ({"initial.gamma_deg": 90.0}, ["initial.gamma_deg"]),
    ({"initial.Q_deg_s": "fast"}, ["initial.Q_deg_s"]),
    ({"initial.omega": [0.05, 0.05]}, ["initial.omega"]),
    ({"initial.V_ft_s": 7000.0}, ["initial.V_ft_s", "constraint box"]),
    ({"reference.V.target": 1e9}, ["reference.V.target", "envelope"]),
    ({"reference.h.target": -1e9}, ["reference.h.target"]),
    ({"reference.V.omega_n_rad_s": 0.0}, ["reference", "omega_n_rad_s"]),
    ({"reference.h.zeta": -1.0}, ["reference", "zeta"]),
    ({"reference.V.order": 5}, ["reference", "order"]),
    ({"reference.W": {"target": 1.0}}, ["reference", "W"]),
    ({"constraints.V_ft_s": [8800.0, 7600.0]}, ["constraints.V_ft_s"]),
    ({"constraints.alpha_deg": [1.0]}, ["constraints.alpha_deg"]),
    ({"envelope.h_ft": [float("nan"), 1.0]}, ["envelope.h_ft"]),
    ({"uncertainty.bound": 1.5}, ["uncertainty.bound"]),
    ({"uncertainty.seed": -3}, ["uncertainty.seed"]),
    ({"uncertainty.enabled": "yes"}, ["uncertainty.enabled"]),
    ({"faults.t_s": -1.0}, ["faults.t_s"]),
    ({"faults.de_reversed": 1}, ["faults.de_reversed"]),
    ({"actuators.Phi": [1.2, 0.05]}, ["actuators.Phi"]),
    ({"actuators.de_deg": "wide"}, ["actuators.de_deg"]),
    ({"actuators.order": 3}, ["actuators.order"]),
    ({"actuators.order": 2, "actuators.zeta": [0.7, 0.0]}, ["actuators.zeta"]),
    ({"actuators.order": 1, "actuators.omega_rad_s": [10.0, -5.0]}, ["actuators.omega_rad_s"]),
    ({"actuators.de_rate_deg_s": 60.0}, ["actuators", "rate limit"]),
    ({"actuators.order": 1, "actuators.de_rate_deg_s": 0.0}, ["actuators.de_rate_deg_s"]),
    ({"actuators.delay_s": -0.01}, ["actuators.delay_s"]),
    ({"actuators.delay_s": 0.0005}, ["actuators.delay_s", "RK4 step"]),
    ({"sensors.noise": [1.0, -1.0, 0.0, 0.0, 0.0]}, ["sensors.noise"]),
    ({"sensors.noise": [1.0, 0.0, 0.0]}, ["sensors.noise"]),
    ({"sensors.bias": [0.0, 0.0, 0.0, float("inf"), 0.0]}, ["sensors.bias"]),
    ({"sensors.bandwidth_hz": 0.0}, ["sensors.bandwidth_hz"]),
    ({"sensors.noise": [1.0, 0, 0, 0, 0], "sensors.bandwidth_hz": 1000.0, "simulation.horizon_s": 5000.0},
     ["sensors.bandwidth_hz", "noise samples"]),
    ({"sensors.seed": 1.5}, ["sensors.seed"]),
    ({"sensors.delay_s": 11.0}, ["sensors.delay_s"]),
    ({"sensors.kind": "ins"}, ["sensors", "kind"]),
    ({"disturbance.t_start_s": -1.0}, ["disturbance", "t_start_s"]),
    ({"disturbance.omega_rad_s": float("inf")}, ["disturbance", "omega_rad_s"]),
    ({"model": "linear"}, ["scenario.model"]),
    ({"design_signs": [1, -1, 1, 1]}, ["scenario.design_signs"]),
    ({"params": "nosuch"}, ["nosuch"]),
    ({"colour": "red"}, ["colour"]),
]

# ---- parameter files (a set named v deriving from a shipped one) ------------------------------------------
PARAMS = [
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = 1e300\n", ["v.vehicle.mass"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = -1.0\n", ["v.vehicle.mass"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = 0.0\n", ["v.vehicle.mass"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = nan\n", ["v.vehicle.mass"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = 'heavy'\n", ["v.vehicle.mass"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nIyy = inf\n", ["v.vehicle.Iyy"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nS = -2.0\n", ["v.vehicle.S"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\ncbar = 1e9\n", ["v.vehicle.cbar"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\ng = -32.2\n", ["v.vehicle.g"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nwingspan = 3.0\n", ["wingspan"]),
    ("[v]\nbase = 'rigid'\n[v.atmosphere]\nrho0 = 5.0\n", ["v.atmosphere.rho0"]),
    ("[v]\nbase = 'rigid'\n[v.atmosphere]\nhs = 0.0\n", ["v.atmosphere.hs"]),
    ("[v]\nbase = 'rigid'\n[v.lift]\nCL_alpha = 'steep'\n", ["v.lift.CL_alpha"]),
    ("[v]\nbase = 'rigid'\n[v.lift]\nCL_dc = 0.0\n", ["v.lift.CL_dc"]),
    ("[v]\nbase = 'rigid'\n[v.drag]\nCD_0 = nan\n", ["v.drag.CD_0"]),
    ("[v]\nbase = 'rigid'\n[v.moment]\nCM_de = inf\n", ["v.moment.CM_de"]),
    ("[v]\nbase = 'rigid'\n[v.thrust]\nbeta1 = 'x'\n", ["v.thrust"]),
    ("[v]\nbase = 'flexible'\n[v.modes]\nzeta = [-0.1, 0.02, 0.02]\n", ["v.modes"]),
    ("[v]\nbase = 'flexible'\n[v.modes]\nomega_rad_s = [0.0, 20.0, 30.0]\n", ["v.modes", "omega_rad_s"]),
    ("[v]\nbase = 'flexible'\n[v.modes]\nzeta = [0.02]\n", ["v.modes"]),
    ("[v]\nbase = 'rigid'\n[v.reference_trim]\nV = 7700.0\nh = 85000.0\nalpha_deg = 100.0\nde_deg = 10.0\n"
     "Phi = 0.2\n", ["v.reference_trim.alpha_deg"]),
    ("[v]\nbase = 'rigid'\n[v.reference_trim]\nV = -1.0\n", ["v.reference_trim.V"]),
    ("[v]\nbase = 'rigid'\n[v.trim]\nV = 7700.0\n", ["v", "trim"]),
    ("[v]\nbase = 'nosuch'\n", ["v.base", "nosuch"]),
    ("[v]\nbase = 'rigid'\n[v.engine]\nthrust = 1.0\n", ["engine"]),
    ("[v]\nbase = 'rigid'\n[v.vehicle]\nmass = [1.0, 2.0]\n", ["v.vehicle.mass"]),
    ("[v\nbase = 'rigid'\n", ["TOML"]),
    (DEEP, ["nested too deeply"]),
]

# ---- controller files ---------------------------------------------------------------------------------------
CONTROLLERS = [
    ('nussbaum = "sometimes"\n', ["nussbaum"]),
    ('barrier = "wall"\n', ["barrier"]),
    ('leakage = "lots"\n', ["leakage"]),
    ('start = "late"\n', ["start"]),
    ("integral = 2\n", ["integral"]),
    ("omega0 = [0.05, 0.05]\n", ["omega0"]),
    ("omega0 = [0.05, 0.05, nan, 0.05]\n", ["omega0"]),
    ("nussbaum_gain = [1.0, -1.0, 1.0, 1.0]\n", ["nussbaum_gain"]),
    ("colour = 1\n", ["colour"]),
    ("[fuzzy]\nrules = 0\n", ["fuzzy.rules"]),
    ("[fuzzy]\nrules = 10000\n", ["fuzzy.rules"]),
    ("[fuzzy]\nwidth = -1.0\n", ["fuzzy"]),
    ("[gains.Q]\nkappa = -1.0\n", ["gains.Q.kappa"]),
    ("[gains.gamma]\ntau = 0.0\n", ["gains.gamma.tau"]),
    ("[gains.V]\nl = nan\n", ["gains.V.l"]),
    ("[gains.h]\nGamma = 'big'\n", ["gains.h.Gamma"]),
    ("[gains.alpha]\nrho = inf\n", ["gains.alpha.rho"]),
    ("[gains.V]\ntau = 0.5\n", ["gains.V", "tau"]),
    ("[gains.W]\nkappa = 1.0\n", ["gains", "W"]),
    ("[gains]\nkappa_Q = 10.0\n", ["gains.kappa_Q", "gains.Q"]),
    (DEEP, ["nested too deeply"]),
]

# ---- plan files ---------------------------------------------------------------------------------------------
_PLAN = {"id": "bad", "scenario": "paper-v1", "controllers": ["cub"], "samples": 2, "horizon_s": 0.05}
PLANS = [
    ({"samples": 0}, ["samples"]),
    ({"samples": -4}, ["samples"]),
    ({"samples": 10**9}, ["samples"]),
    ({"samples": "many"}, ["samples"]),
    ({"controllers": []}, ["controller"]),
    ({"controllers": ["nosuch"]}, ["nosuch"]),
    ({"controllers": ["cub", "cub"]}, ["cub"]),
    ({"controllers": [{"name": "x", "base": "nosuch"}]}, ["nosuch"]),
    ({"controllers": [{"name": "x", "base": "cub", "gains.Q.kappa": -1.0}]}, ["kappa"]),
    ({"controllers": ["missing_plugin.py:Ctrl"]}, ["missing_plugin.py"]),
    ({"signs": {"mode": "random"}}, ["signs.mode"]),
    ({"uncertainty": {"distribution": "uniform", "bound": 2.0}}, ["uncertainty.bound"]),
    ({"uncertainty": {"distribution": "normal"}}, ["uncertainty.distribution"]),
    ({"root_seed": -1}, ["root_seed"]),
    ({"chunk_size": 0}, ["chunk_size"]),
    ({"horizon_s": -1.0}, ["horizon_s"]),
    ({"method": "euler"}, ["method"]),
    ({"tolerance": 1.0, "method": "dopri5"}, ["tolerance"]),
    ({"record_dt_s": 0.0, "method": "dopri5"}, ["record_dt_s"]),
    ({"variants": [{"name": "a", "reference.V.target": 1e9}]}, ["reference.V.target"]),
    ({"variants": [{"name": "a", "sensors.noise": [-1.0, 0, 0, 0, 0]}]}, ["sensors.noise"]),
    ({"variants": [{"name": "a"}, {"name": "a"}]}, ["name"]),
    ({"variants": [{"name": "a", "nosuch.key": 1.0}]}, ["nosuch.key"]),
    ({"scenario": "nosuch-v1"}, ["nosuch-v1"]),
    ({"scenario": {"params": "nosuch"}}, ["nosuch"]),
    ({"colour": "red"}, ["colour"]),
]


def _refused(argv, capsys, needles):
    t0 = time.perf_counter()
    rc = main(argv)
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    assert err.startswith("hfvlab: error:") and err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    assert took < 20.0, took


@pytest.mark.parametrize(("argv", "needles"), FLAGS)
def test_bad_flags(tmp_path, capsys, argv, needles):
    _refused([a.replace("OUT", str(tmp_path / "o")) for a in argv], capsys, needles)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("edits", "needles"), SCENARIOS)
def test_bad_scenario_files(tmp_path, capsys, edits, needles):
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(_edit(_SCEN, edits)))
    _refused(["simulate", str(f), "--controller", "cub", "--out", str(tmp_path / "o")], capsys, needles)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("text", "needles"), PARAMS)
def test_bad_parameter_files(tmp_path, capsys, text, needles):
    f = tmp_path / "p.toml"
    f.write_text(text)
    _refused(["params", "check", f"{f}:v" if text.startswith("[v") else str(f)], capsys, needles)


@pytest.mark.parametrize(("text", "needles"), CONTROLLERS)
def test_bad_controller_files(tmp_path, capsys, text, needles):
    f = tmp_path / "c.toml"
    f.write_text(text)
    _refused(["simulate", "paper-v1", "--controller", str(f), "--horizon", "0.05", "--out", str(tmp_path / "o")],
             capsys, needles)  # fmt: skip
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("edits", "needles"), PLANS)
def test_bad_plan_files(tmp_path, capsys, edits, needles):
    f = tmp_path / "plan.toml"
    f.write_text(tomli_w.dumps(_edit(_PLAN, edits)))
    _refused(["campaign", "run", str(f), "--serial", "--no-progress", "--out", str(tmp_path / "o")], capsys, needles)
    assert not (tmp_path / "o").exists()

