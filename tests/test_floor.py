"""The known-model floor (hfvlab.floor): it reaches the paper's Table I on the reproduction's scenario, and each of
its two kinds of knowledge (the inversion of the references, the disturbance) is what makes it do so."""

from __future__ import annotations

import numpy as np
import pytest

from hfvlab.control.plugin import load_plugin
from hfvlab.floor import WEIGHTS, lqi_gain
from hfvlab.linear import linearize
from hfvlab.plant import load_parameters
from hfvlab.sim.simulate import simulate

PAPER_PCA = {"IAE_h": 18.19, "RMSE_h": 0.1049}  # Table I of Lv et al., the proposed controller's row


def _fly(**options):
    res = simulate("paper-repro-v1", load_plugin("hfvlab.floor:FloorKnown").with_options(**options), method="auto")
    tail = res["e_h"][res.t >= res.t[-1] - 50.0]
    return res, float(np.sqrt(np.mean(tail**2)))


def test_the_lqi_design_is_stabilising():
    lin = linearize(load_parameters("flexible"), 7700.0, 88000.0)
    K, eig = lqi_gain(lin.A, lin.B, WEIGHTS)
    assert K.shape == (2, lin.A.shape[0] + 2)
    assert np.all(eig.real < 0)  # the open loop has an unstable short period (linear.py's example)
    assert np.any(np.linalg.eigvals(lin.A).real > 0)


def test_the_floor_reaches_the_papers_table_and_each_knowledge_matters():
    res, tail = _fly()
    assert res.ok and res.first_violation is None  # 400 s inside every box
    assert res.metrics["IAE_h"] < PAPER_PCA["IAE_h"] and res.metrics["RMSE_h"] < PAPER_PCA["RMSE_h"]
    assert tail < 1e-3  # ft: zero error under the paper's disturbances, over the last 50 s
    # without the disturbance in its inversion, integral action leaves the sinusoidal disturbance's residual
    res_d, tail_d = _fly(knows_disturbance=False)
    assert tail_d > 0.5 and res_d.metrics["IAE_h"] > 10 * res.metrics["IAE_h"]
    # without the inversion (trim feed-forward only) the climb is tracked by feedback alone
    res_f, _ = _fly(feed_forward=False)
    assert res_f.metrics["IAE_h"] > 100 * res.metrics["IAE_h"]
    # the inversion of the nominal vehicle instead of the draw: the integrators take the ±20 % coefficients, at a
    # price well below the disturbance's (9.9 against 180 ft s)
    res_n, tail_n = _fly(knows_draw=False)
    assert res_n.ok and res_n.first_violation is None
    assert 1.3 * res.metrics["IAE_h"] < res_n.metrics["IAE_h"] < res_d.metrics["IAE_h"] / 5


def test_the_floor_needs_the_scenario():
    from hfvlab.control.plugin import PluginSetup
    from hfvlab.errors import InputError

    setup = PluginSetup(x0=np.zeros(11), ref0=np.zeros(6), trim_alpha_rad=0.0, trim_de_rad=0.0, trim_Phi=0.2,
                        nominal_signs=(1, 1, 1, 1), bounds=np.zeros((5, 2)), dt_s=1e-3)  # fmt: skip
    with pytest.raises(InputError, match="needs the scenario"):
        load_plugin("hfvlab.floor:FloorKnown").parameters(setup)


def test_a_horizon_shorter_than_the_inversion_grid_flies():
    """2 ms, shorter than the floor's 0.05 s inversion grid: the grid is [0, T] (its end always a point; a one-point
    grid had no gradient and raised IndexError), and the floor flies it."""
    from hfvlab.feasibility import check_feasibility
    from hfvlab.scenarios.registry import scenario

    rep = check_feasibility(scenario("paper-repro-v1").with_simulation(horizon_s=2e-3), grid_dt=0.05)
    assert rep.feasible
    res = simulate("paper-repro-v1", load_plugin("hfvlab.floor:FloorKnown"), horizon=2e-3)
    assert res.ok and res.t[-1] == pytest.approx(2e-3)


@pytest.mark.parametrize("delay, order", [(0.052, 0), (0.0, 1), (0.0, 2), (0.052, 2)])
def test_the_hardware_model_is_the_actuator_behind_a_pade_delay(delay, order):
    """hardware_model's command-to-plant-input transfer against its closed form: a one-state plant x' = v_Phi
    (an integrator of the applied throttle) behind the model gives G(s)/s, G the actuator times the first-order
    Pade approximation of the delay; the elevator's channel drives nothing."""
    from hfvlab.floor import hardware_model

    w, z = (27.0, 13.0), (0.7, 0.4)
    Ah, Bh, active = hardware_model(np.zeros((1, 1)), np.array([[1.0, 0.0]]), delay, order, w, z)
    for om in (0.3, 5.0, 27.0, 140.0):
        s = 1j * om
        H = np.linalg.solve(s * np.eye(Ah.shape[0]) - Ah, Bh)[0]  # the plant state's response to the commands
        act = {0: 1.0, 1: w[0] / (s + w[0]), 2: w[0] ** 2 / (s * s + 2 * z[0] * w[0] * s + w[0] ** 2)}[order]
        pade = (1 - s * delay / 2) / (1 + s * delay / 2)
        assert H[0] == pytest.approx(act * pade / s, rel=1e-12)
        assert abs(H[1]) < 1e-15
    # the slots that are states: the Pade states with a delay, the positions with actuators, the rates with order 2
    assert active == sorted(([0, 1] if delay else []) + ([2, 3] if order else []) + ([4, 5] if order == 2 else []))
    assert np.all(np.linalg.eigvals(Ah[1:, 1:]).real < 0)  # every hardware state (used or not) is stable


def test_the_floor_told_the_hardware_flies_a_delay_and_slow_actuators_that_the_floor_alone_does_not():
    """paper-repro-v1 behind a 52 ms input delay and 27 rad/s actuators (zeta 0.7), half of pi-known's margins combined: the
    floor with the hardware in its design and a model of it in its loop flies 400 s inside every box; the same
    weights without the hardware model leave the alpha box within a second (the ablation); with no hardware the
    two are one law (the same flight)."""
    import dataclasses

    from hfvlab.floor import WEIGHTS_HARDWARE
    from hfvlab.scenarios.registry import scenario

    sc = scenario("paper-repro-v1")
    both = sc.replace(actuators=dataclasses.replace(sc.actuators, order=2, omega_rad_s=(27.0, 27.0),
                                                    zeta=(0.7, 0.7), delay_s=0.052))  # fmt: skip
    fly = {"method": "dopri5", "tolerance": 1e-6}  # the robustness study's (a delay's start is a kink for auto's 1e-9)
    from pathlib import Path

    from hfvlab.campaigns.plan import load_plan

    example = load_plan(Path(__file__).parent.parent / "examples" / "floor_hardware.toml")  # docs' table's plan
    assert example.sample(3).scenario.actuators == both.actuators and example.method == fly["method"]
    told = simulate(both, load_plugin("hfvlab.floor:FloorHardware"), **fly)
    assert told.ok and told.first_violation is None and told.t[-1] == pytest.approx(400.0)
    tail = told["e_h"][told.t >= 350.0]
    assert float(np.sqrt(np.mean(tail**2))) < 0.1  # ft: the zero-error target's tail, met behind the hardware
    alone = simulate(both, load_plugin("hfvlab.floor:FloorKnown").with_options(weights=WEIGHTS_HARDWARE), **fly)
    assert not alone.ok and alone.failure.channel == "alpha" and alone.failure.time_s < 1.0
    # fixed steps, so both loops take the same ones (an adaptive step differs with the number of states)
    plain = simulate(sc, load_plugin("hfvlab.floor:FloorHardware"), horizon=20.0, method="rk4", dt=1e-3)
    same = simulate(sc, load_plugin("hfvlab.floor:FloorKnown").with_options(weights=WEIGHTS_HARDWARE), horizon=20.0,
                    method="rk4", dt=1e-3)  # fmt: skip
    assert plain.metrics["IAE_h"] == pytest.approx(same.metrics["IAE_h"], rel=1e-12)
    assert np.allclose(plain["de"], same["de"], rtol=0, atol=1e-9)


def test_the_actuator_rate_is_weighted_at_the_loop_s_scale_not_like_a_position():
    """400 rad/s actuators (zeta 0.7): with each rate's acceptable deviation its input's times RATE_SCALE the floor
    told the hardware flies; weighted like a position (rate_scale 1) the gain drives the closed loop's actuator mode
    to about -omega^2, and the explicit step gives up within a second (the ablation). The linear design says why: its
    fastest closed-loop eigenvalue is omega^2 / rate_scale."""
    import dataclasses

    from hfvlab.floor import RATE_SCALE, WEIGHTS_HARDWARE, lqi_gain_hardware
    from hfvlab.linear import linearize
    from hfvlab.plant import load_parameters
    from hfvlab.scenarios.registry import scenario

    sc = scenario("paper-repro-v1")
    fast = sc.replace(actuators=dataclasses.replace(sc.actuators, order=2, omega_rad_s=(400.0, 400.0),
                                                    zeta=(0.7, 0.7))).with_simulation(horizon_s=3.0)  # fmt: skip
    fly = {"method": "dopri5", "tolerance": 1e-6}
    told = simulate(fast, load_plugin("hfvlab.floor:FloorHardware"), **fly)
    assert told.ok and told.first_violation is None
    tight = simulate(fast, load_plugin("hfvlab.floor:FloorHardware").with_options(rate_scale=1.0), **fly)
    assert tight.status.name == "STEP_SIZE" and tight.t[-1] < 1.0
    lin = linearize(load_parameters(sc.params), 7846.0, 85000.0)
    fastest = {}
    for scale in (RATE_SCALE, 1.0):
        _, eig = lqi_gain_hardware(lin.A, lin.B, WEIGHTS_HARDWARE, 0.0, 2, (400.0, 400.0), (0.7, 0.7), 1.0, scale)
        fastest[scale] = float(np.max(np.abs(eig)))
    assert fastest[1.0] == pytest.approx(400.0**2, rel=0.05)
    assert fastest[RATE_SCALE] == pytest.approx(400.0**2 / RATE_SCALE, rel=0.05)


def test_the_floor_told_the_hardware_designs_for_the_measurement_delay_too():
    """A measurement delay is, for the linear loop, one more input delay: a 40 ms input delay plus 10 ms of
    measurement delay gets the gain of a 50 ms input delay (and the Pade model of 50 ms in the loop)."""
    import dataclasses

    from hfvlab.floor import _HEADH, _NKH
    from hfvlab.scenarios.registry import scenario
    from hfvlab.sim.setup import build

    sc = scenario("paper-repro-v1").with_simulation(horizon_s=1.0)
    a = sc.replace(actuators=dataclasses.replace(sc.actuators, delay_s=0.040),
                   sensors=dataclasses.replace(sc.sensors, delay_s=0.010))  # fmt: skip
    b = sc.replace(actuators=dataclasses.replace(sc.actuators, delay_s=0.050))
    pa, pb = (build(s, load_plugin("hfvlab.floor:FloorHardware")).model.p for s in (a, b))
    assert pa[5] == pytest.approx(0.050) and np.array_equal(pa[_HEADH : _HEADH + _NKH], pb[_HEADH : _HEADH + _NKH])
