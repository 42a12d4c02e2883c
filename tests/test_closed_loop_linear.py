"""The closed loop linearised along a flight (hfvlab.sim.linearize), held against the nonlinear flight.

The independent check: the paper's disturbances after 200 s are sinusoids at pi/30 rad/s (1 ft/s^2 on V',
2 ft/s on h', D13). Once the loop has settled, the nonlinear flight's altitude error over the last full
period is a sinusoid whose amplitude and phase the linear model's frequency response predicts from the
Jacobian alone (no flight after the working point).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hfvlab.control.presets import preset, resolve_controller
from hfvlab.errors import InputError
from hfvlab.scenarios import scenario
from hfvlab.sim.linearize import ClosedLoopLinearisation, ClosedLoopMode, linearize_closed_loop
from hfvlab.sim.simulate import simulate

W = math.pi / 30.0  # the disturbances' frequency [rad/s]


def _fitted_sinusoid(t: np.ndarray, e: np.ndarray) -> complex:
    """a + ib of e = a sin(W t) + b cos(W t) + c, least squares: the phasor of e against sin(W t)."""
    M = np.column_stack([np.sin(W * t), np.cos(W * t), np.ones(t.size)])
    (a, b, _), *_ = np.linalg.lstsq(M, e, rcond=None)
    return complex(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("preset, amp_tol", [("pca-track", 0.05), ("pca-repro", 0.10)])
def test_disturbance_response_predicted_by_the_linearisation(preset: str, amp_tol: float) -> None:
    run = simulate("paper-repro-v1", preset, method="auto")
    assert run.ok
    df = run.to_pandas()
    last = df.t.values >= 340.0  # one full period (60 s) of the disturbance, 140 s after it starts
    measured = _fitted_sinusoid(df.t.values[last], df.e_h.values[last])

    lin = linearize_closed_loop("paper-repro-v1", preset, 370.0, method="auto")
    G = lin.frequency_response(np.array([W]))[:, :, 0]
    predicted = 1.0 * G[1, 0] + 2.0 * G[1, 1]  # the two disturbances are in phase: a_V = 1, a_h = 2

    assert abs(abs(predicted) / abs(measured) - 1.0) < amp_tol
    assert abs(math.degrees(np.angle(predicted / measured))) < 3.0
    # the loop's modes are stable at the working point (the adaptation's own drift is slower than 0.01 rad/s)
    loop = [m for m in lin.modes() if m.natural_frequency > 1e-2]
    assert loop and all(m.poles[0].real < 0.0 for m in loop)


def test_modes_are_named_by_their_states_and_sum_to_the_state_count() -> None:
    lin = linearize_closed_loop("paper-repro-v1", "pca-track", 5.0, method="auto")
    modes = lin.modes()
    assert sum(len(m.poles) for m in modes) == lin.A.shape[0]  # every eigenvalue once
    # the supervisor's counters have no dynamics in f and influence nothing: frozen, not in A
    assert {"flips1", "flip_time4"} <= set(lin.frozen)
    assert "flips1" not in lin.state_names
    flex = [m for m in modes if m.name.startswith("eta1")]
    assert flex and abs(flex[0].natural_frequency - 21.17) < 0.2  # the first flexible mode (open loop 21.17 rad/s)
    ss = lin.to_control()
    assert ss.ninputs == 2 and ss.noutputs == 2 and ss.nstates == lin.A.shape[0]
    np.testing.assert_allclose(ss.A, lin.A)


def test_a_robust_term_inside_its_sigma_layer_is_reported_rough_and_a_wide_layer_is_not() -> None:
    # pca-track's sigma(t) = 1/(0.1 + t^2) is 4.4e-5 at 150 s: the slope of the velocity channel's robust term
    # z Psi^2 / sqrt(z^2 Psi^2 + sigma^2) changes within the difference step; with sigma = 0.1 throughout it does not
    thin = linearize_closed_loop("paper-repro-v1", "pca-track", 150.0, method="auto")
    assert set(thin.rough) == {"V", "ref_state.V_r"}  # V~ = V - V_r: both columns of the same slope
    wide_cfg = preset("pca-track").with_options(leakage="constant", leakage_constant=0.1, leakage_floor=0.0)
    wide = linearize_closed_loop("paper-repro-v1", wide_cfg, 150.0, method="auto")
    assert wide.rough == ()


@pytest.mark.parametrize("t", [0.0, -1.0, 401.0, float("nan")])
def test_time_outside_the_flight_is_one_line(t: float) -> None:
    with pytest.raises(InputError, match=r"linearize.time = .* accepted \(0, 400\] s"):
        linearize_closed_loop("paper-repro-v1", "pca-track", t)


def test_delayed_loops_are_refused() -> None:
    sc = scenario("paper-repro-v1")
    delayed = replace(sc, actuators=replace(sc.actuators, delay_s=0.04))
    with pytest.raises(InputError, match="delays"):
        linearize_closed_loop(delayed, "pca-track", 10.0)


def test_a_flight_that_ends_before_t_says_when() -> None:
    with pytest.raises(InputError, match=r"the flight ended at t = 0\.1"):
        linearize_closed_loop("paper-v1", "pca", 10.0)


def _worst_loop_mode(lin: ClosedLoopLinearisation) -> ClosedLoopMode:
    # the altitude cascade's modes: not the adaptation's drift, not the flight-path/pitch modes above 5 rad/s
    loop = [m for m in lin.modes() if 1e-2 < m.natural_frequency < 5.0]
    return min(loop, key=lambda m: m.damping)


@pytest.mark.slow
def test_the_documented_cascade_mode_and_the_damped_gains_that_meet_the_paper_case() -> None:
    # docs/controllers.md, "The cascade's damping": pca-track's slowest loop mode at 370 s
    worst = _worst_loop_mode(linearize_closed_loop("paper-repro-v1", "pca-track", 370.0, method="auto"))
    assert abs(worst.damping - 0.176) < 0.01 and abs(worst.natural_frequency - 0.80) < 0.02
    assert {n for n, _ in worst.states} == {"h_hat", "h", "gamma"}

    # the gains chosen on the linear model damp it, and flown (told the directions) meet the paper-case targets
    path = Path(__file__).resolve().parents[1] / "examples" / "cascade_known.toml"
    damped = _worst_loop_mode(linearize_closed_loop("paper-repro-v1", path, 370.0, method="auto"))
    assert damped.damping > 0.8 and "gamma" in damped.name
    run = simulate("paper-repro-v1", path, method="auto")
    assert run.ok
    df = run.to_pandas()
    tail = float(np.sqrt(np.mean(df.e_h.values[df.t.values >= 350.0] ** 2)))
    m = run.metrics
    assert m["IAE_h"] <= 36.4 and m["RMSE_h"] <= 0.21 and m["IAE_V"] <= 0.39 and tail <= 0.1

    # the ablation: the same controller with pca-track's altitude and flight-path gains back
    track = preset("pca-track").gains
    undamped = resolve_controller(str(path)).with_gains(h={"kappa": track.h.kappa, "l": track.h.l},
                                                        gamma={"kappa": track.gamma.kappa})  # fmt: skip
    slow = simulate("paper-repro-v1", undamped, method="auto")
    assert slow.ok and slow.metrics["IAE_h"] > 100.0


def test_the_command_line_prints_the_closed_loops_modes_and_refuses_mixed_arguments(capsys) -> None:
    from hfvlab.cli import main

    assert main(["linearize", "paper-repro-v1", "--controller", "pca-track", "--time", "370", "--method", "auto"]) == 0
    out = capsys.readouterr().out
    assert "closed loop linearised at t = 370 s" in out
    assert "omega_n = 0.8015 rad/s, zeta = 0.176" in out and "h_hat 25%, h 24%, gamma 22%" in out
    for argv, says in (
        (["linearize", "paper-repro-v1", "--controller", "pca-track"], "takes --controller and --time"),
        (["linearize", "paper-repro-v1", "--controller", "pca-track", "--time", "9", "--V", "7700"], "not --V"),
        (["linearize", "--params", "flexible", "--V", "7700"], "missing --h"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0]
