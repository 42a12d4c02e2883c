"""The elevator probe (an extension beyond the paper): the elevator's direction identified from the measured Q's
answer to a doublet at the start, instead of searched. Its fit against planted signals, its command and the states
that stand still while it runs, its decision in the four fault patterns with the paper's hardware and a real
vehicle's, the flights of examples/probe.toml (directions unknown) behind that hardware, and its parts frozen or
removed one at a time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import scenario_with
from hfvlab.control import family
from hfvlab.control.presets import resolve_controller
from hfvlab.errors import InputError
from hfvlab.scenarios import Faults
from hfvlab.scenarios.registry import scenario
from hfvlab.sim.setup import build, pre_commands
from hfvlab.sim.simulate import run

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "probe.toml"
HARDWARE = {"actuators.delay_s": 0.040, "sensors.delay_s": 0.010, "actuators.order": 2,
            "actuators.omega_rad_s": [30.0, 30.0], "actuators.zeta": [0.7, 0.7]}  # fmt: skip
NOISE = {"sensors.noise": [1.0, 1.0, 0.01, 0.01, 0.01], "sensors.bandwidth_hz": 20.0, "sensors.seed": 1}
KINDS = {"ideal": {}, "hardware": HARDWARE, "noisy": {**HARDWARE, **NOISE}}
PATTERNS = [(True, True), (True, False), (False, True), (False, False)]
M_DE_SIGN = -1.0  # dQ'/d delta_e of the vehicle at the trim (hfvlab linearize: -1.49 1/s^2)


def _case(kind: str, Phi_rev: bool, de_rev: bool, horizon: float):
    changes = {**KINDS[kind], "faults.Phi_reversed": Phi_rev, "faults.de_reversed": de_rev}
    return scenario_with(scenario("paper-repro-v1"), changes).with_simulation(horizon_s=horizon, method="dopri5",
                                                                              tolerance=1e-6)  # fmt: skip


def _example():
    return resolve_controller(str(EXAMPLE))


def _end(cfg) -> float:
    return family.probe_end(build(scenario("paper-repro-v1").with_simulation(horizon_s=0.01), cfg).model.cp)


# ---- the fit ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("j_true", [0, 3, 7])
def test_the_fit_finds_a_planted_answer_its_ramp_and_its_lag(j_true):
    # Q = a + b t + c r(t - lag) sampled at uneven steps: the bank's template at that lag explains Q whole, so the
    # fit returns c and b (the midpoint rule is exact on the straight pieces) and that lag
    cp = build(scenario("paper-repro-v1").with_simulation(horizon_s=0.01), _example()).model.cp
    lag = family._lag(cp, j_true)
    a, b, c = 0.003, -0.02, 0.04

    def Q(t):
        return a + b * t + c * family._answer_shape(cp, t, lag)

    mem = np.zeros((5, family.LOOP_MEMORY))
    rng = np.random.default_rng(3)
    t, done = 0.0, False
    while not done:
        t += rng.uniform(2e-4, 1e-3)
        done = family.probe_accumulate(t, Q(t), 0.03, cp, mem)
    assert t >= family.probe_end(cp)
    c_fit, b_fit, j = family.probe_answer(mem)
    assert j == j_true
    assert c_fit == pytest.approx(c, rel=2e-3)
    assert b_fit == pytest.approx(b, rel=2e-3, abs=1e-5)


def test_the_fit_agrees_with_numpy_least_squares_on_a_noisy_answer():
    # a second method: numpy's least squares on the same midpoints, weighted by the steps, at every lag of the bank
    cp = build(scenario("paper-repro-v1").with_simulation(horizon_s=0.01), _example()).model.cp
    rng = np.random.default_rng(5)
    ts = np.cumsum(rng.uniform(2e-4, 1e-3, 2000))
    ts = ts[: np.searchsorted(ts, family.probe_end(cp)) + 1]
    Qs = 0.01 * ts - 0.03 * np.array([family._answer_shape(cp, t, 0.06) for t in ts]) + rng.normal(0, 2e-3, ts.size)
    mem = np.zeros((5, family.LOOP_MEMORY))
    for t, q in zip(ts, Qs, strict=True):
        family.probe_accumulate(t, q, 0.03, cp, mem)
    end = family.probe_end(cp)
    t0, t1 = ts[:-1], np.minimum(ts[1:], end)
    w = t1 - t0
    tm = t0 + 0.5 * w
    Qm = Qs[:-1] + (Qs[1:] - Qs[:-1]) * (0.5 * w) / (ts[1:] - ts[:-1])
    for j in range(family.PROBE_LAGS):
        r = np.array([family._answer_shape(cp, t, family._lag(cp, j)) for t in tm])
        X = np.column_stack([np.ones_like(tm), tm, r]) * np.sqrt(w)[:, None]
        coef = np.linalg.lstsq(X, Qm * np.sqrt(w), rcond=None)[0]
        c, b, _ = family._fit(mem[family.PROBE_ROW], j)
        assert c == pytest.approx(coef[2], rel=1e-7, abs=1e-12) and b == pytest.approx(coef[1], rel=1e-7, abs=1e-12)


# ---- the flight while it runs and its decision --------------------------------------------------------------
def test_while_it_runs_the_elevator_flies_the_doublet_on_the_held_command_and_the_pitch_law_stands_still():
    cfg = _example()
    end = _end(cfg)
    sc = _case("hardware", True, False, end + 0.05).with_simulation(record_dt_s=1e-3)
    cl = build(sc, cfg)
    res = run(cl)
    A, T = np.radians(cfg.elevator_probe[0]), cfg.elevator_probe[1]
    hold = pre_commands(sc, cl.trim)[1]
    during = res.t < end - 1e-3
    p = np.where(res.t < T / 2, 1.0, np.where(res.t < T, -1.0, 0.0))
    np.testing.assert_allclose(res["de_cmd"][during], (hold + A * p)[during], rtol=0, atol=1e-12)
    for name in ("int_Q", "int_alpha", "int_gamma", "omega4", "Psi_Q", "W_Q[0]"):
        assert np.all(res[name][during] == res[name][0]), name
    # after it: the command goes on from the elevator that cancels the imbalance the fit found (the re-anchoring)
    # (recorded within a millisecond of the decision, the first accepted step from the end of the window on)
    c, b, _ = family.probe_answer(cl.model.mem)
    after = np.flatnonzero((res.t >= end) & (res["de_cmd"] != hold))[0]
    assert res.t[after] < end + 3e-3
    assert res["de_cmd"][after] == pytest.approx(hold - b * A / c, abs=np.radians(0.05))
    assert abs(b * A / c) > np.radians(0.5)  # the draw's imbalance is worth more than half a degree here


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize(("Phi_rev", "de_rev"), PATTERNS)
def test_the_probe_finds_the_elevators_direction(kind, Phi_rev, de_rev):
    cfg = _example()
    res = run(build(_case(kind, Phi_rev, de_rev, _end(cfg) + 0.01), cfg))
    true = M_DE_SIGN * (-1.0 if de_rev else 1.0)  # the sign of dQ'/d delta_e,cmd through the fault
    assert np.sign(res["N4"][-1]) == true
    assert res["flips4"][-1] == (0.0 if np.sign(res["N4"][0]) == true else 1.0)
    assert res["N3"][-1] > 0 and res["flips3"][-1] == 0.0  # alpha' = Q - gamma' on the full plant: g_3 = +1
    assert res["flips2"][-1] == 0.0  # gamma's search, kept, does not misfire


@pytest.mark.parametrize("pattern", [(1, 1, -1, 1), (-1, 1, -1, -1), (1, 1, 1, -1)])
def test_on_the_design_model_the_probe_finds_the_alpha_channels_direction_too(pattern):
    # the design model (13)-(14) flown as the plant with s_3 imposed on alpha' = s_3 Q - gamma' (D15): the slope of
    # alpha against int Q has s_3's sign, N_3 takes it, and the flight goes on inside its boxes
    s1, s2, s3, s4 = pattern
    sc = scenario("paper-repro-v1").replace(model="design", design_signs=(1, s2, s3, 1),
                                            faults=Faults(Phi_reversed=s1 < 0, de_reversed=s4 < 0))  # fmt: skip
    res = run(build(sc.with_simulation(horizon_s=5.0, method="dopri5", tolerance=1e-6), _example()))
    assert res.ok, res.failure
    assert np.sign(res["N3"][-1]) == s3 and res["flips3"][-1] == (1.0 if s3 < 0 else 0.0)


# ---- the example behind a real vehicle's hardware, directions unknown -----------------------------------------
@pytest.mark.parametrize(("Phi_rev", "de_rev"), PATTERNS)
def test_the_example_flies_the_delays_and_actuators_400_s_with_the_directions_unknown(Phi_rev, de_rev):
    res = run(build(_case("hardware", Phi_rev, de_rev, 400.0), _example()))
    assert res.ok, res.failure
    assert res["flips1"][-1] == (1.0 if Phi_rev else 0.0)  # the throttle's direction by the search


def test_without_the_probe_the_search_misreads_the_delay():
    # the same configuration with the elevator's direction searched (pca-guarded's way)
    res = run(build(_case("hardware", True, True, 5.0), _example().with_options(elevator_probe=None)))
    assert not res.ok and res.failure.time_s < 1.0


def _flown_interpreted(monkeypatch, name, replacement, Phi_rev, de_rev, horizon=10.0):
    monkeypatch.setattr(family, name, replacement)
    return run(build(_case("hardware", Phi_rev, de_rev, horizon), _example()), compiled=False)


def test_without_the_imbalance_correction_alpha_leaves_its_box(monkeypatch):
    # the fit's ramp set to zero: the elevator goes on from the held command (interpreted, so the fit can be replaced)
    plain = family.probe_answer
    kept = run(build(_case("hardware", True, True, 10.0), _example()), compiled=False)
    assert kept.ok
    res = _flown_interpreted(monkeypatch, "probe_answer", lambda mem: (plain(mem)[0], 0.0, plain(mem)[2]), True, True)
    assert not res.ok and res.failure.channel == "alpha" and 2.0 < res.failure.time_s < 10.0, res.failure


def test_with_the_alpha_search_kept_it_misfires_behind_the_delay(monkeypatch):
    # the search watching alpha too (the elevator's channel still the probe's): alpha flips again and again, and the
    # vehicle leaves a box
    kept = run(build(_case("hardware", True, True, 10.0), _example()), compiled=False)
    assert kept.ok and kept["flips3"][-1] == 0
    res = _flown_interpreted(monkeypatch, "_searched", lambda cp, i: i != 3, True, True)
    assert res["flips3"][-1] >= 2 and not res.ok, res.failure


# ---- what it accepts ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("changes", "needle"), [
    ({"elevator_probe": (0.0, 0.2, 0.1)}, "accepted an amplitude in (0, 10] deg"),
    ({"elevator_probe": (2.0, 0.0, 0.1)}, "a length in (0, 10] s"),
    ({"elevator_probe": (2.0, 0.2, 11.0)}, "elevator_probe"),
    ({"nussbaum": "none", "sign_search": False, "sign_search_accel_s": None, "sign_search_rate_per_s": None,
      "sign_search_hold_s": None}, "nussbaum = 'proposed'"),
    ({"integral": False, "start": "bumpless"}, "integral = true"),
])  # fmt: skip
def test_the_probe_is_refused_where_it_cannot_act(changes, needle):
    with pytest.raises(InputError, match=None) as err:
        _example().with_options(**changes)
    assert needle in str(err.value)


def test_the_sign_search_judges_the_measured_state():
    # a 10 ft/s bias on the measured V, above the throttle channel's threshold (0.0016 of the 1200 ft/s box), while
    # the true V starts on its reference: the search sees what the flight computer sees and flips at once
    cfg = _example().with_options(elevator_probe=None)
    sc = scenario_with(scenario("paper-repro-v1"), {"sensors.bias": [10.0, 0.0, 0.0, 0.0, 0.0]})
    res = run(build(sc.with_simulation(horizon_s=0.01), cfg))
    level = cfg.sign_search_threshold[0] * (8800.0 - 7600.0)  # ft/s, the channel's first threshold
    true_error = res["V"][0] - res["V_r"][0]
    assert abs(true_error) < level < abs(true_error + 10.0)
    assert res["flips1"][-1] == 1.0
    plain = run(build(scenario("paper-repro-v1").with_simulation(horizon_s=0.01), cfg))
    assert plain["flips1"][-1] == 0.0
