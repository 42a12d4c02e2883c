"""Actuator dynamics, delays and sensors (beyond the paper), and the robustness study's rules.

The hardware options are checked against what is known independently of the simulator: the analytic step
response of a first- and second-order lag, the ramp-then-exponential of a rate-limited lag, a pure delay of a
ramp (exact), and a controller that reports what it measured (delayed, biased, noisy state reconstructed from
the recorded flight and the seeded noise table). The bisection and the verdict are checked on synthetic
outcomes whose thresholds are known.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.campaigns.run import run_campaign
from hfvlab.cli import main
from hfvlab.control.plugin import ControllerPlugin
from hfvlab.errors import InputError
from hfvlab.scenarios import Scenario, Sensors
from hfvlab.scenarios.registry import resolve_scenario
from hfvlab.scenarios.scenario import ActuatorLimits, Faults, Uncertainty
from hfvlab.sim import hardware
from hfvlab.sim.setup import build
from hfvlab.sim.simulate import simulate
from hfvlab.studies import robustness


class _Command(ControllerPlugin):
    """Trim, plus an elevator step ``d_de`` and ramp ``ramp`` [rad/s] from t = 0 (it reads nothing)."""

    name = "command"
    state_names = ("unused",)

    def __init__(self, d_de: float = 0.0, ramp: float = 0.0) -> None:
        self.d_de, self.ramp = d_de, ramp

    def parameters(self, setup):
        return np.array([setup.trim_Phi, setup.trim_de_rad, self.d_de, self.ramp])

    def initial_state(self, setup):
        return np.zeros(1)

    @staticmethod
    def step(t, xc, y, ref, p, xc_dot):
        xc_dot[0] = 0.0
        return p[0], p[1] + p[2] + p[3] * t


class _FollowAlpha(ControllerPlugin):
    """Trim plus 0.5 x (measured alpha - alpha(0)) on the elevator: the command shows what was measured."""

    name = "follow-alpha"
    state_names = ("unused",)

    def parameters(self, setup):
        return np.array([setup.trim_Phi, setup.trim_de_rad, setup.x0[3]])

    def initial_state(self, setup):
        return np.zeros(1)

    @staticmethod
    def step(t, xc, y, ref, p, xc_dot):
        xc_dot[0] = 0.0
        return p[0], p[1] + 0.5 * (y[3] - p[2])


def _quiet() -> Scenario:
    """paper-repro-v1 without faults, disturbance and uncertainty: the inputs are the commands."""
    sc = resolve_scenario("paper-repro-v1")
    return sc.replace(disturbance=type(sc.disturbance)(), uncertainty=Uncertainty(enabled=False),
                      faults=Faults(Phi_reversed=False, de_reversed=False))  # fmt: skip


def _fly(ctrl, horizon=0.4, sensors=None, **actuators):
    sc = _quiet()
    a = sc.actuators
    sc = sc.replace(actuators=ActuatorLimits(Phi=a.Phi, de_deg=a.de_deg, saturate=a.saturate, **actuators),
                    sensors=sensors or Sensors())  # fmt: skip
    sc = sc.with_simulation(horizon_s=horizon, method="dopri5", tolerance=1e-10, record_dt_s=0.005)
    res = simulate(sc, ctrl, compiled=False)
    assert res.ok, res.failure
    return res


D = math.radians(1.0)


def test_first_order_actuator_follows_its_analytic_step_response():
    res = _fly(_Command(D), order=1, omega_rad_s=(20.0, 50.0))
    t, de = res.t, res["de"]
    expected = de[0] + D * (1.0 - np.exp(-50.0 * t))
    assert np.max(np.abs(de - expected)) < 1e-10
    assert np.allclose(res["act.de"], de)  # the applied elevator is the actuator's state
    assert np.allclose(res["Phi"], res["Phi"][0])  # Phi commanded at its trim stays there


def test_second_order_actuator_follows_its_analytic_step_response():
    z, w = 0.5, 30.0
    wd = w * math.sqrt(1.0 - z * z)
    res = _fly(_Command(D), order=2, omega_rad_s=(20.0, w), zeta=(0.7, z))
    t, de = res.t, res["de"]
    expected = de[0] + D * (1.0 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1.0 - z * z) * np.sin(wd * t)))
    assert np.max(np.abs(de - expected)) < 1e-10
    assert de.max() > de[0] + D * 1.1  # the 16 % overshoot of zeta = 0.5 is there


def test_rate_limited_actuator_ramps_at_its_limit_then_settles_exponentially():
    rate = math.radians(10.0)
    res = _fly(_Command(D), order=1, omega_rad_s=(20.0, 50.0), de_rate_deg_s=10.0)
    t, de = res.t, res["de"]
    t1 = (D - rate / 50.0) / rate  # where the lag's own rate 50 (D - x) falls to the limit
    expected = np.where(t < t1, de[0] + rate * t, de[0] + D - rate / 50.0 * np.exp(-50.0 * (t - t1)))
    assert np.max(np.abs(de - expected)) < 1e-9


def test_second_order_rate_limit_holds_and_does_not_wind_up():
    lim = 5.0
    res = _fly(_Command(D), order=2, omega_rad_s=(20.0, 30.0), zeta=(0.7, 0.5), de_rate_deg_s=lim, horizon=0.6)
    rate = np.degrees(np.diff(res["de"]) / np.diff(res.t))
    assert rate.max() <= lim * (1 + 1e-6) and rate.max() > 0.99 * lim
    free = _fly(_Command(D), order=2, omega_rad_s=(20.0, 30.0), zeta=(0.7, 0.5), horizon=0.6)
    # with the rate state held at its limit there is no wound-up rate to spend: less overshoot than unlimited
    assert res["de"].max() - res["de"][0] < free["de"].max() - free["de"][0]


def test_input_delay_is_exact_on_a_ramp():
    c, d = math.radians(2.0), 0.05
    res = _fly(_Command(0.0, c), delay_s=d)
    t, de, de_cmd = res.t, res["de"], res["de_cmd"]
    assert np.max(np.abs(de_cmd - (de_cmd[0] + c * t))) < 1e-15
    expected = np.where(t < d, de_cmd[0], de_cmd[0] + c * (t - d))  # before t = d: the trim, as before the run
    assert np.max(np.abs(de - expected)) < 1e-14


def test_before_a_delayed_command_arrives_the_vehicle_keeps_its_trim_also_with_reversed_actuators():
    sc = _quiet().replace(faults=Faults(Phi_reversed=True, de_reversed=True, t_s=0.0),
                          actuators=ActuatorLimits(delay_s=0.05))  # fmt: skip
    sc = sc.with_simulation(horizon_s=0.1, method="dopri5", tolerance=1e-10, record_dt_s=0.005)
    res = simulate(sc, _Command(0.0, math.radians(2.0)), compiled=False)
    cl = build(sc, _Command())
    early = res.t < 0.05
    assert np.allclose(res["de"][early], cl.trim.de_rad, rtol=0, atol=1e-15)  # applied: the trim, not its reverse
    assert np.allclose(res["Phi"][early], cl.trim.Phi, rtol=0, atol=1e-15)
    late = res.t > 0.051
    assert np.allclose(res["de"][late], -(res["de_cmd"][0] + math.radians(2.0) * (res.t[late] - 0.05)), atol=1e-14)


def test_delay_history_is_exact_on_a_ramp_at_uneven_points():
    hw = hardware.pack(0, (1.0, 1.0), (0.7, 0.7), (math.inf, math.inf), 0.1, 0.1, np.zeros(5), np.zeros(5), 20.0, 0,
                       1.0, (0.3, 0.2), np.zeros(5), 10)  # fmt: skip
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(1e-5, 3e-3, 2000))  # rows closer than the spacing are merged
    hardware.history_clear(hw.hptr)
    for t in times:
        hardware.history_push(t, np.full(5, 2.0 * t), 3.0 * t, -t, hw.hw, hw.hist, hw.hptr)
    assert hw.hptr[1] == hardware.HISTORY_ROWS  # the ring has wrapped: 3 s of history, a 0.1 s window kept
    for tq in rng.uniform(times[-1] - 0.1, times[-1], 50):
        assert hardware.delayed(tq, 1, hw.hist, hw.hptr, 0.3) == pytest.approx(3.0 * tq, abs=1e-12)
        assert hardware.delayed(tq, 3, hw.hist, hw.hptr, 0.0) == pytest.approx(2.0 * tq, abs=1e-12)
    assert hardware.delayed(-1.0, 1, hw.hist, hw.hptr, 0.3) == 0.3  # before the history: the value given


def test_the_controller_measures_the_delayed_biased_noisy_state():
    sen = Sensors(noise=(0.0, 0.0, 0.0, 0.05, 0.0), bias=(0.0, 0.0, 0.0, 0.1, 0.0), bandwidth_hz=10.0, seed=3,
                  delay_s=0.05)  # fmt: skip
    res = _fly(_FollowAlpha(), horizon=1.0, sensors=sen)
    t, alpha, de_cmd = res.t, res["alpha"], res["de_cmd"]
    sigma, bias = sen.internal()
    table = hardware.noise_table(sigma, sen.bandwidth_hz, 1.0, sen.seed)
    noise = np.interp(t, np.arange(table.shape[1]) / (2.0 * sen.bandwidth_hz), table[3])
    delayed = np.where(t < 0.05, alpha[0], np.interp(t - 0.05, t, alpha))
    measured = delayed + bias[3] + noise
    expected = de_cmd[0] + 0.5 * (measured - measured[0])
    assert np.ptp(de_cmd) > 1e-3  # the command moves with what is measured
    assert np.max(np.abs(de_cmd - expected)) < 1e-7  # linear interpolation of the recorded alpha
    exact = _fly(_FollowAlpha(), horizon=1.0)
    assert np.max(np.abs(exact["de_cmd"] - exact["de_cmd"][0] - 0.5 * (exact["alpha"] - exact["alpha"][0]))) < 1e-12


def test_noise_is_seeded_and_of_the_given_size():
    sigma = np.array([1.0, 2.0, 1e-3, 2e-3, 3e-3])
    a = hardware.noise_table(sigma, 20.0, 500.0, 7)
    assert np.array_equal(a, hardware.noise_table(sigma, 20.0, 500.0, 7))
    assert not np.array_equal(a, hardware.noise_table(sigma, 20.0, 500.0, 8))
    assert a.shape == (5, 20003)
    assert np.allclose(a.std(axis=1) / sigma, 1.0, atol=0.03)
    assert np.allclose(a.mean(axis=1) / sigma, 0.0, atol=0.03)
    # a shorter flight meets the first part of a longer one's noise, every state (a 50 s run is the start of a 400 s one)
    short = hardware.noise_table(sigma, 20.0, 50.0, 7)
    assert np.array_equal(short, a[:, : short.shape[1]])


def _noisy_plan(seed: int | None) -> CampaignPlan:
    noisy = [{"name": f"seed {seed + k}", "sensors.noise": [1.0, 1.0, 0.01, 0.01, 0.01], "sensors.seed": seed + k}
             for k in range(2)] if seed is not None else [{"name": "exact", "initial.V_ft_s": 7699.0}]  # fmt: skip
    return CampaignPlan.from_mapping({
        "id": "noise-repeat", "scenario": "paper-repro-v1", "controllers": ["cub-known"], "samples": len(noisy),
        "horizon_s": 3.0, "method": "dopri5", "tolerance": 1e-6, "record_dt_s": 0.1, "chunk_size": 1,
        "variants": noisy,
    })  # fmt: skip


def _rows(store) -> pd.DataFrame:
    df = store.load().sort_values(["sample", "controller"]).reset_index(drop=True)
    return df[["sample", "status", "t_end_s", "IAE_V", "IAE_h", "MACA_de_deg", "MACA_Phi"]]


def test_noise_is_the_same_serial_and_on_dask_and_a_new_seed_changes_the_flight(tmp_path):
    serial = _rows(run_campaign(_noisy_plan(1), tmp_path / "serial", serial=True, progress=False))
    dask = _rows(run_campaign(_noisy_plan(1), tmp_path / "dask", n_workers=2, progress=False))
    pd.testing.assert_frame_equal(serial, dask)  # bit for bit
    other = _rows(run_campaign(_noisy_plan(11), tmp_path / "other", serial=True, progress=False))
    assert (other["IAE_h"] != serial["IAE_h"]).all()
    exact = _rows(run_campaign(_noisy_plan(None), tmp_path / "exact", serial=True, progress=False))
    assert exact["IAE_h"].iloc[0] != serial["IAE_h"].iloc[0]  # the noise reaches the flight


def test_the_paper_scenarios_are_unchanged_by_the_options():
    for sid in ("paper-v1", "paper-repro-v1", "paper-nominal-v1"):
        sc = resolve_scenario(sid)
        m = sc.to_mapping()
        assert "sensors" not in m and set(m["actuators"]) == {"Phi", "de_deg", "saturate"}
        assert sc.is_ideal_hardware
        cl = build(sc, "pca-repro")
        assert cl.layout.n_act == 0 and cl.hardware.max_step_s == math.inf
    on = _quiet().replace(actuators=ActuatorLimits(order=2, de_rate_deg_s=30.0, delay_s=0.01),
                          sensors=Sensors(noise=(1, 0, 0, 0, 0), delay_s=0.02))  # fmt: skip
    assert Scenario.from_mapping(on.to_mapping()) == on
    cl = build(on, "pca-repro")
    assert cl.layout.n_act == 4 and cl.layout.names[-4:] == ("act.Phi", "act.de", "act.Phi_rate", "act.de_rate")
    assert cl.x0[cl.layout.slice("act")].tolist() == [cl.trim.Phi, cl.trim.de_rad, 0.0, 0.0]
    assert cl.hardware.max_step_s == pytest.approx(0.01)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"actuators": {"order": 3}}, "actuators.order = 3"),
        ({"actuators": {"order": 1, "omega_rad_s": [0.0, 10.0]}}, "actuators.omega_rad_s[0] = 0.0 is out of range"),
        ({"actuators": {"de_rate_deg_s": 10.0}}, "actuators: a rate limit needs actuator dynamics"),
        ({"actuators": {"delay_s": 11.0}}, "actuators.delay_s = 11.0 is out of range: accepted [0, 10] s"),
        ({"sensors": {"noise": [1.0, -1.0, 0.0, 0.0, 0.0]}}, "sensors.noise[1] = -1.0 is out of range"),
        ({"sensors": {"noise": [1.0, 0.0, 0.0, 0.0]}}, "sensors.noise"),
        ({"sensors": {"noise": [1.0, 0, 0, 0, 0], "bandwidth_hz": 1000.0}, "simulation": {"horizon_s": 5000.0}},
         "noise samples; accepted at most 2e+07"),
        ({"sensors": {"delay_s": 0.0005}}, "sensors.delay_s = 0.0005 s is shorter than the RK4 step"),
        ({"sensors": {"color": "pink"}}, "sensors: unknown field(s) color"),
    ],
)
def test_bad_hardware_options_are_refused_with_one_line(tmp_path, capsys, change, message):
    t = copy.deepcopy(resolve_scenario("paper-v1").to_mapping())
    for section, fields in change.items():
        t.setdefault(section, {}).update(fields)
    with pytest.raises(InputError, match=None) as exc:
        Scenario.from_mapping(t)
    assert message in str(exc.value), str(exc.value)
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(t))
    rc = main(["simulate", str(f), "--controller", "cub", "--horizon", "0.05", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err == f"hfvlab: error: {exc.value}\n"


_ALL_ON = {**resolve_scenario("paper-v1").to_mapping(),
           "actuators": {**ActuatorLimits(order=2, Phi_rate_per_s=1.0, de_rate_deg_s=30.0, delay_s=0.01).__dict__},
           "sensors": dict(Sensors(noise=(1, 1, 0.01, 0.01, 0.01), bias=(0, 0, 0, 0.01, 0), delay_s=0.01).__dict__)}
_ALL_ON = {**_ALL_ON, "actuators": {k: list(v) if isinstance(v, tuple) else v for k, v in _ALL_ON["actuators"].items()},
           "sensors": {k: list(v) if isinstance(v, tuple) else v for k, v in _ALL_ON["sensors"].items()}}  # fmt: skip
_HW_LEAVES = [(s, k) for s in ("actuators", "sensors") for k in _ALL_ON[s] if k not in ("Phi", "de_deg", "saturate")]
_BAD = st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e12, "text", True, [1, 2], {"a": 1}, "DELETE"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(_HW_LEAVES), value=_BAD)
def test_malformed_hardware_options_name_their_field(path, value):
    t = copy.deepcopy(_ALL_ON)
    if value == "DELETE":
        del t[path[0]][path[1]]
    else:
        t[path[0]][path[1]] = value
    try:
        sc = Scenario.from_mapping(t)
    except InputError as exc:
        msg = str(exc)
        assert f"{path[0]}.{path[1]}" in msg or f"{path[0]}:" in msg, msg
        assert "\n" not in msg
        return
    hw = build(sc.with_simulation(horizon_s=1.0), "cub").hardware  # accepted: only finite, in-range numbers
    assert np.all(np.isfinite(hw.hw[[i for i in range(hw.hw.size) if i not in (5, 6)]]))
    assert np.all(np.isfinite(hw.noise))


# ---- the robustness study: its rules on outcomes whose thresholds are known -------------------------------
def test_bisection_finds_a_known_threshold_and_respects_the_nominal_suite(tmp_path, monkeypatch):
    thresholds = {"delay": 13.0, "bandwidth": 7.0, "noise": 3.3}  # what the fake controller takes
    flies_nominal = {"hold", "V+300", "climb (Section V)"}

    class FakeEvaluator:
        def __init__(self, out, serial, scheduler, n_workers):
            self.flown = 0
            self.plans = []

        def rows(self, plans, stop_at_failure=True):
            frames = []
            for plan in plans:
                self.plans.append(plan)
                sc = plan.sample(0).scenario
                ok = (sc.actuators.delay_s * 1000 <= thresholds["delay"]
                      and (sc.actuators.order == 0 or sc.actuators.omega_rad_s[1] >= thresholds["bandwidth"])
                      and sc.sensors.noise[0] <= thresholds["noise"])  # fmt: skip
                names = [n for n, _ in plan.variants]
                frames.append(pd.DataFrame({"sample": range(len(names)), "ok": [ok and n in flies_nominal for n in names],
                                            "failure_message": "", "wall_time_s": 0.0}))  # fmt: skip
            return frames

        def close(self, fast=False):
            pass

    monkeypatch.setattr(robustness, "Evaluator", FakeEvaluator)
    hist, margins = robustness.run_study(tmp_path, controllers=["cub-known"], progress=False)
    m = margins.set_index("axis")
    step = 2.0 ** (1.0 / 2**robustness.REFINE)
    for axis, thr in thresholds.items():
        margin, fail = m.loc[axis, "margin"], m.loc[axis, "first_failure"]
        harder = robustness.AXES[axis].harder
        assert not harder(margin, thr) and harder(fail, thr), (axis, margin, fail)  # brackets the threshold
        assert max(margin, fail) / min(margin, fail) <= step * 1.0001  # to within one bisection step
        assert m.loc[axis, "nominal_flown"] == 3
    # every level after the nominal one flies only the runs flown with the paper's hardware
    assert set(hist.loc[hist["phase"] != "nominal", "runs"]) == {3}
    assert (tmp_path / "margins.csv").exists() and (tmp_path / "history.csv").exists()
    combos = hist[hist["phase"] == "combination"]
    assert len(combos) == 4 and combos["passed"].all()  # half of each margin, combined, is inside every threshold


def test_a_run_is_the_same_flight_in_any_evaluation():
    # the failing run of an evaluation, flown alone to verify it, must meet the same noise
    full = robustness.level_plan("cub-known", {"noise": 1.0}, ["hold", "h+1500", "climb (Section V)"])
    alone = robustness.level_plan("cub-known", {"noise": 1.0}, ["climb (Section V)"])
    assert full.sample(2).scenario.replace(id="x") == alone.sample(0).scenario.replace(id="x")  # ids name the sample
    assert full.sample(0).scenario.sensors.seed != full.sample(1).scenario.sensors.seed


def _margins(p: dict[str, float], b: dict[str, float]) -> pd.DataFrame:
    rows = []
    for c, vals in (("pca-repro", p), ("pi-known", b)):
        for axis, m in vals.items():
            f = m * 1.09 if robustness.AXES[axis].harder_is_higher else m / 1.09
            rows.append({"controller": c, "axis": axis, "margin": m, "first_failure": f})
    return pd.DataFrame(rows)


@pytest.mark.parametrize(
    ("p", "b", "word"),
    [
        ({"delay": 5.0, "bandwidth": 20.0, "noise": 1.0}, {"delay": 20.0, "bandwidth": 20.0, "noise": 1.0},
         "more fragile"),
        ({"delay": 20.0, "bandwidth": 10.0, "noise": 1.0}, {"delay": 20.0, "bandwidth": 20.0, "noise": 1.0},
         "more robust"),  # a lower natural frequency flown is the more robust
        ({"delay": 20.0, "bandwidth": 20.0, "noise": 1.0}, {"delay": 20.0, "bandwidth": 20.0, "noise": 1.05},
         "comparable"),  # within one bisection step
        ({"delay": 5.0, "bandwidth": 20.0, "noise": 4.0}, {"delay": 20.0, "bandwidth": 20.0, "noise": 1.0}, "mixed"),
    ],
)
def test_verdict_follows_its_rule(p, b, word):
    assert robustness.verdict(_margins(p, b))[0] == word


@pytest.mark.parametrize(
    ("p", "met"),
    [
        ({"delay": 52.0, "bandwidth": 26.0, "noise": 0.5}, True),  # half the delay and noise, twice the frequency
        ({"delay": 51.0, "bandwidth": 26.0, "noise": 0.5}, False),
        ({"delay": 52.0, "bandwidth": 27.0, "noise": 0.5}, False),  # needs actuators of at most 26 rad/s
        ({"delay": 52.0, "bandwidth": 26.0, "noise": float("nan")}, False),  # no margin: fails at the easiest level
    ],
)
def test_the_target_is_half_the_known_sign_margin_on_every_axis(p, met):
    m = _margins(p, {"delay": 104.0, "bandwidth": 13.0, "noise": 1.0}).replace("pca-repro", robustness.RECOMMENDED)
    assert robustness.target(m)[0] is met


def test_the_committed_study_is_the_defined_one_and_has_the_recommended_configuration():
    """The committed margins come from the study as defined now (its controllers, ladders, suite): a change of the
    definition without flying it again would leave reproduce verifying another study."""
    hist, margins, definition = robustness.load_study()
    now = robustness.study_definition()
    assert definition["hash"] == now["hash"] and definition["controllers"] == list(robustness.CONTROLLERS)
    labels = {robustness._label(c) for c in robustness.CONTROLLERS}
    assert set(margins["controller"]) == labels and robustness.RECOMMENDED in labels
    assert len(margins) == len(labels) * len(robustness.AXES)


def test_a_run_with_actuator_states_is_saved_and_read_back(tmp_path):
    from hfvlab.sim.result import SimulationResult

    res = _fly(_Command(D), order=2, omega_rad_s=(20.0, 30.0), zeta=(0.7, 0.5), horizon=0.1)
    back = SimulationResult.load(res.save(tmp_path / "run"))
    assert back.layout == res.layout and back.layout.n_act == 4
    assert np.array_equal(back["act.de_rate"], res["act.de_rate"])


def test_the_nominal_evaluation_flies_every_run_and_a_level_stops_at_its_first_failure(tmp_path, monkeypatch):
    """Which runs fly with the paper's hardware is the nominal evaluation's result: a failing run must not cut it
    short (a level's evaluation may stop there, its verdict known). Real Evaluator, serial, the flights faked."""
    flown = []

    def one(plan, i):
        flown.append(i)
        return {"sample": i, "ok": i != 1, "failure_message": "" if i != 1 else "fake", "wall_time_s": 0.0}

    monkeypatch.setattr(robustness, "_one", one)
    plan = robustness.level_plan("cub-known", {}, ["hold", "V+300", "V+1000", "climb (Section V)"])
    ev = robustness.Evaluator(tmp_path / "a", serial=True)
    (full,) = ev.rows([plan], stop_at_failure=False)
    assert list(full["sample"]) == [0, 1, 2, 3] and list(full["ok"]) == [True, False, True, True]
    flown.clear()
    level = robustness.level_plan("cub-known", {"delay": 5.0}, ["hold", "V+300", "V+1000", "climb (Section V)"])
    (cut,) = ev.rows([level])
    assert list(cut["sample"]) == [0, 1] and flown == [0, 1]
    # a cut evaluation in the cache is not taken for a full one: the nominal flies the rest again
    flown.clear()
    (again,) = ev.rows([level], stop_at_failure=False)
    assert list(again["sample"]) == [0, 1, 2, 3] and flown == [0, 1, 2, 3]


def test_the_quick_verification_flies_each_margins_bracket_on_one_manoeuvre():
    """Without --full each margin is checked from both sides on the same flight: at the margin the manoeuvre that fails
    at the first failure, at the first failure that run; --full flies the margin's whole suite."""
    hist, margins, _ = robustness.load_study()
    quick, qmeta = robustness.verification_plans(hist, margins, full=False)
    whole, wmeta = robustness.verification_plans(hist, margins, full=True)
    assert [(r["controller"], r["axis"], k) for r, k in qmeta] == [(r["controller"], r["axis"], k) for r, k in wmeta]
    failing = {(r["controller"], r["axis"]): p for p, (r, k) in zip(quick, qmeta, strict=True) if k == "failure"}
    n_margins = 0
    for p, q, (r, kind) in zip(quick, whole, qmeta, strict=True):
        suite = str(r["suite"]).split(";")
        if kind == "failure":
            assert p.samples == 1 and p.resolved_mapping() == q.resolved_mapping()
            continue
        n_margins += 1
        assert p.samples == 1 and q.samples == len(suite)
        assert p.sample(0).pattern in suite
        if (r["controller"], r["axis"]) in failing:  # the same manoeuvre as the failing run, at the margin's level
            fail = failing[(r["controller"], r["axis"])].sample(0)
            assert p.sample(0).pattern == fail.pattern
            assert p.sample(0).scenario.references == fail.scenario.references
            assert p.sample(0).scenario.replace(id="x") != fail.scenario.replace(id="x")
    assert n_margins == sum(math.isfinite(float(m)) for m in margins["margin"])


@pytest.mark.slow
def test_the_bracket_verifies_a_committed_margin_and_refuses_one_set_past_its_failure(tmp_path):
    """pi-known's delay margin (cheap flights): its bracket re-flies as committed; the same study with the margin moved
    to the first failure's level fails its verification (the manoeuvre that fails there is flown at the margin)."""
    import shutil

    study = tmp_path / "study"
    shutil.copytree(robustness.DATA_DIR, study)
    margins = pd.read_csv(study / "margins.csv")
    one = margins[(margins["controller"] == "pi-known") & (margins["axis"] == "delay")]
    one.to_csv(study / "margins.csv", index=False)
    got = robustness.verify_study(study, tmp_path / "a", serial=True, progress=False, full=False)
    assert got.to_dict("records") == [{"controller": "pi-known", "axis": "delay", "margin flies": "1/1",
                                       "failure fails": "yes", "verified": True}]  # fmt: skip
    moved = one.assign(margin=one["first_failure"])
    moved.to_csv(study / "margins.csv", index=False)
    bad = robustness.verify_study(study, tmp_path / "b", serial=True, progress=False, full=False)
    assert bad["margin flies"].tolist() == ["0/1"] and not bool(bad["verified"].iloc[0])
