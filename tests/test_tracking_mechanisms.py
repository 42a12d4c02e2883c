"""The family's tracking mechanisms beyond the paper (feed-forward, lag compensation, disturbance observer, reference
governor): each against an analytic identity, and each switched off on a flight, where the outcome must change."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hfvlab.campaigns.plan import scenario_with
from hfvlab.campaigns.search import objective
from hfvlab.control.config import ControllerConfig
from hfvlab.control.family import (
    CP,
    CS,
    MAX_FUZZY_INPUTS,
    PARAMS,
    SG,
    SIGNALS,
    _governor,
    _observer,
    family_law,
    state_size,
)
from hfvlab.control.presets import preset
from hfvlab.control.resolved import pack_parameters
from hfvlab.errors import InputError
from hfvlab.scenarios import scenario
from hfvlab.sim.simulate import prepare, simulate


# ---- the observer: an extended-state observer's steady errors ------------------------------------------------------
def _observe(order: int, w: float, d, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """h' = r + d(t) with r = 0 and the observer of :func:`_observer` beside it; returns (t, d - d^)."""
    cp = np.zeros(PARAMS.size)
    cp[CP.observer_bandwidth], cp[CP.observer_order] = w, order

    def rhs(t, y):
        # y = [h, h^, d^, d1^]: the true altitude and the observer's states at their offsets (co = -CS.observer + 1)
        x = np.zeros(CS.observer + 3)
        x[CS.observer : CS.observer + 3] = y[1:]
        xdot = np.zeros_like(x)
        _observer(cp, x, xdot, 0, y[0], 0.0, x[CS.observer + 1])
        return [d(t), *xdot[CS.observer : CS.observer + 3]]

    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0, 0.0, 0.0], rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.linspace(0.8 * t_end, t_end, 50)
    y = sol.sol(t)
    return t, np.array([d(s) for s in t]) - y[2]


def test_the_observer_of_order_one_lags_a_ramp_by_2a_over_w_and_order_two_not_at_all():
    a, w = 0.3, 2.0  # d = a t [ft/s]
    _, err1 = _observe(1, w, lambda t: a * t, 20.0)
    _, err2 = _observe(2, w, lambda t: a * t, 20.0)
    # order 1: e = h - h^ settles at a/w^2, d - d^ = 2 w e = 2 a / w (the ramp's steady error of a type-1 loop)
    assert err1 == pytest.approx(2 * a / w, rel=1e-5)
    assert np.max(np.abs(err2)) < 1e-6  # order 2 holds a ramp exactly


def test_the_observer_error_on_a_slow_sinusoid_is_its_transfer_function_and_falls_with_the_order():
    # the paper's disturbance, A sin(W t) with A = 2 ft/s, W = pi/30: d - d^ = E(s) d with, all poles at -w,
    # E_1 = s (s + 2w) / (s + w)^2 (about 2 W/w) and E_2 = s^2 (s + 3w) / (s + w)^3 (about 3 (W/w)^2)
    A, W = 2.0, math.pi / 30.0
    s = 1j * W
    exact = {1: lambda w: abs(s * (s + 2 * w) / (s + w) ** 2), 2: lambda w: abs(s**2 * (s + 3 * w) / (s + w) ** 3)}
    res = {}
    for order in (1, 2):
        for w in (1.0, 4.0):
            _, e = _observe(order, w, lambda t: A * math.sin(W * t), 150.0)
            res[order, w] = np.max(np.abs(e))
            assert res[order, w] == pytest.approx(A * exact[order](w), rel=2e-3)
    assert res[1, 1.0] / res[1, 4.0] == pytest.approx(4.0, rel=0.05)  # first order in W/w
    assert res[2, 1.0] / res[2, 4.0] == pytest.approx(16.0, rel=0.05)  # second order
    assert res[2, 1.0] < res[1, 1.0] / 5


def test_the_observer_off_holds_its_states():
    cp = np.zeros(PARAMS.size)
    x = np.arange(CS.observer + 3, dtype=float)
    xdot = np.full_like(x, 7.0)
    _observer(cp, x, xdot, 0, 1e5, 10.0, 3.0)
    assert np.all(xdot[CS.observer : CS.observer + 3] == 0.0)


# ---- the governor's factor -----------------------------------------------------------------------------------------
def _box_params(band: float) -> np.ndarray:
    cp = np.zeros(PARAMS.size)
    cp[CP.governor_band] = band
    cp[CP.lo + 2], cp[CP.hi + 2] = math.radians(-0.05), math.radians(0.235)  # gamma's box (paper-repro-v1)
    cp[CP.lo + 3], cp[CP.hi + 3] = math.radians(1.0), math.radians(2.2)  # alpha's
    return cp


def test_the_governor_factor_is_one_away_from_the_bounds_zero_at_them_and_smooth_between():
    cp = _box_params(0.1)
    g_mid = math.radians(0.09)
    width = math.radians(1.2)

    def lam(g, a):  # the commands where the states are (no direction)
        return _governor(cp, g, a, g, a)

    assert lam(g_mid, math.radians(1.6)) == 1.0
    assert lam(g_mid, math.radians(2.2)) == 0.0
    assert lam(g_mid, math.radians(2.3)) == 0.0  # outside: stopped, not negative
    assert lam(math.radians(-0.05), math.radians(1.6)) == 0.0  # gamma's bound stops it too
    d = np.linspace(0.0, 0.1, 201)  # distance of alpha to its upper bound, in box widths
    lams = np.array([lam(g_mid, math.radians(2.2) - x * width) for x in d])
    assert np.all(np.diff(lams) >= 0.0)
    assert lams[100] == pytest.approx(0.5)  # S(1/2) = 1/2
    assert np.max(np.abs(np.diff(lams, 2))) < 1e-3  # no kink: continuously differentiable
    assert _governor(_box_params(0.0), g_mid, math.radians(2.2), g_mid, math.radians(2.2)) == 1.0  # off


def test_the_governor_toward_a_bound_slows_only_where_the_loop_pushes_the_state():
    cp = _box_params(0.1)
    cp[CP.governor_mode] = 1.0
    g_mid, a_low = math.radians(0.09), math.radians(1.005)  # alpha 0.004 box widths above its lower bound
    assert _governor(cp, g_mid, a_low, g_mid, a_low + 1e-4) == 1.0  # pushed up, away from it: not slowed
    assert _governor(cp, g_mid, a_low, g_mid, a_low - 1e-4) < 0.01  # pushed down, toward it: stopped
    cp[CP.governor_mode] = 0.0
    assert _governor(cp, g_mid, a_low, g_mid, a_low + 1e-4) < 0.01  # the first mode slows either way


def test_the_governor_toward_a_bound_flies_the_draw_the_first_mode_loses():
    # mc-directions-v1 draw 59 (seed 3554601207, both actuators reversed): trimmed near alpha's lower bound, the first
    # mode slows the climb, the stopped h_g below the climbing vehicle commands a descent, gamma leaves its box
    sc = scenario_with(scenario("paper-repro-v1"), {"uncertainty.seed": 3554601207})
    first = simulate(sc, "pca-track", method="auto")
    toward = simulate(sc, preset("pca-track").with_options(governor_mode="toward"), method="auto")
    assert not first.ok and first.failure.channel == "gamma" and 80.0 < first.failure.time_s < 95.0
    assert toward.ok and toward.first_violation is None


# ---- the commands: what the feed-forward and the lag compensation add -------------------------------------------------
def _gamma_cmd(cfg: ControllerConfig, ref: np.ndarray) -> float:
    """gamma_cmd of the law at one state (V = 7700 ft/s, h~ = 3 ft, the estimates at zero) with references ``ref``."""
    rc = prepare("paper-repro-v1", cfg).resolved
    cp = pack_parameters(rc)
    co = 5
    x = np.zeros(co + state_size(rc.n_rules))
    x[:5] = (7700.0, 88003.0, 0.0, math.radians(1.9), 0.0)
    x[co + CS.observer] = x[1]
    x[co + CS.governed] = ref[3]
    sig = np.zeros(SIGNALS.size)
    family_law(0.0, x, np.zeros_like(x), co, ref, cp, rc.rules, sig, 0, np.zeros(MAX_FUZZY_INPUTS), np.zeros(64))
    return float(sig[SG.cmd])


def test_the_feed_forward_adds_h_r_dot_over_V_and_the_lag_compensation_tau_h_r_ddot_over_V():
    base = preset("pca-guarded").with_options(command_margin=None, anti_windup_s=None)  # no clip: the commands as computed
    ref = np.array([7700.0, 0.0, 0.0, 88000.0, 3.0, 0.4])
    g0 = _gamma_cmd(base, ref)
    g1 = _gamma_cmd(base.with_options(feedforward=True), ref)
    g2 = _gamma_cmd(base.with_options(feedforward=True, lag_compensation=True), ref)
    assert g1 - g0 == pytest.approx(3.0 / 7700.0, rel=1e-9)
    assert g2 - g1 == pytest.approx(base.gains.gamma.tau * 0.4 / 7700.0, rel=1e-9)


def test_the_new_options_are_checked_with_one_line_naming_the_field():
    with pytest.raises(InputError, match="lag_compensation.*needs feedforward"):
        ControllerConfig(lag_compensation=True)
    with pytest.raises(InputError, match=r"observer_bandwidth = 0.0 is out of range: accepted \(0, 1000\] rad/s"):
        ControllerConfig(observer_bandwidth=0.0)
    with pytest.raises(InputError, match="observer_input"):
        ControllerConfig(observer_input="h")
    with pytest.raises(InputError, match=r"governor_band = 0.7 is out of range: accepted \(0, 0.5\] box width, or \"off\""):
        ControllerConfig(governor_band=0.7)
    # a file switches off an option its base has on with "off" (TOML has no null)
    assert ControllerConfig.from_mapping({"observer_bandwidth": "off", "governor_band": "off"}) == ControllerConfig()
    cfg = ControllerConfig(feedforward=True, observer_bandwidth=3.0, observer_order=1, governor_band=0.05)
    assert ControllerConfig.from_mapping(cfg.to_mapping()) == cfg  # the TOML round trip keeps them


# ---- on the flight: each switched off changes the outcome ------------------------------------------------------------
def _tail(res, t0: float = 350.0) -> float:
    return float(np.sqrt(np.mean(res["e_h"][res.t >= t0] ** 2)))


@pytest.fixture(scope="module")
def flights():
    g = preset("pca-guarded")
    ff = g.with_options(feedforward=True)
    return {
        "none": simulate("paper-repro-v1", g),
        "ff": simulate("paper-repro-v1", ff),
        "ff+obs": simulate("paper-repro-v1", ff.with_options(observer_bandwidth=2.0)),
    }


def test_the_feed_forward_takes_the_climb_off_the_approximator(flights):
    none, ff = flights["none"], flights["ff"]
    assert none.ok and ff.ok
    # the paper's design leaves h_r' to W^_h phi_h; fed forward, the Section V climb's IAE_h falls more than fivefold
    assert ff.metrics["IAE_h"] < none.metrics["IAE_h"] / 5
    # and the disturbance's residual after 200 s is not what it removes (within 20 %)
    assert _tail(ff) == pytest.approx(_tail(none), rel=0.2)


def test_the_observer_estimates_the_papers_disturbance_and_removes_its_residual(flights):
    ff, obs = flights["ff"], flights["ff+obs"]
    assert obs.ok
    t = obs.t
    d_h = np.where(t > 200.0, 2.0 * np.sin(math.pi * t / 30.0), 0.0)  # Section V's d_h [ft/s]
    late = t >= 250.0
    # told V gamma, d^ is the plant's d_h (h' = V sin gamma + d_h; the sine's error is below 1e-3 ft/s here)
    assert np.sqrt(np.mean((obs["d_h_hat"][late] - d_h[late]) ** 2)) < 0.05 * 2.0
    assert np.max(np.abs(obs["d_h_hat"][t < 199.0])) < 0.05  # no disturbance before 200 s, none seen
    assert _tail(obs) < _tail(ff) / 5


def test_the_governor_keeps_a_climb_inside_the_alpha_box_that_it_leaves_without():
    # without uncertainty and with every omega_i(0) = -0.05 (directions-v1's nominal Case 1, Phi reversed), the
    # fed-forward climb asks for alpha above its 2.2 deg bound at about 5 s while the search turns the gamma channel
    sc = scenario_with(scenario("paper-repro-v1"), {"uncertainty.enabled": False, "initial.omega": [-0.05] * 4,
                                                   "faults.de_reversed": False})  # fmt: skip
    base = preset("pca-guarded").with_options(feedforward=True, observer_bandwidth=2.0).with_gains(
        V={"kappa": 25.0, "l": 100.0})
    without = simulate(sc, base, horizon=60.0)
    with_gov = simulate(sc, base.with_options(governor_band=0.05), horizon=60.0)
    assert not without.ok and without.failure.channel == "alpha"
    assert with_gov.ok and with_gov.first_violation is None
    lam = with_gov["governor"]
    assert lam.min() < 0.99 and lam[-1] == 1.0  # it slowed the reference, and let go once clear of the bound


# ---- the search objective's IAE weight -----------------------------------------------------------------------------
def test_the_iae_weight_adds_the_mean_iae_of_the_runs_that_flew_and_zero_changes_nothing():
    from hfvlab.campaigns.plan import load_plan

    plan = load_plan("directions-v1")
    ok = {"ok": True, "flown_fraction": 1.0, "tail_rms_h": 0.5, "IAE_h": 100.0}
    ok.update({f"margin_{n}_{s}": 1.0 for n in ("V", "h", "gamma", "alpha", "Q") for s in ("lower", "upper")})
    bad = {**ok, "ok": False, "flown_fraction": 0.5, "IAE_h": 1e6}
    rows = [ok, {**ok, "IAE_h": 300.0}, bad]
    J0, *_ = objective(rows, plan, 0.01)
    assert objective(rows, plan, 0.01, 0.0)[0] == J0  # bit-identical: the searches before it are unchanged
    assert objective(rows, plan, 0.01, 1e-3)[0] == pytest.approx(J0 + 1e-3 * 200.0)  # the failed run is not counted


# ---- the report's rules ----------------------------------------------------------------------------------------------
def test_the_targets_are_judged_against_the_paper_or_twice_the_floor_where_the_floor_cannot_reach_the_paper():
    import pandas as pd

    from hfvlab.reproduction import tracking as tr
    case = tr.PAPER_CASE
    floor = pd.DataFrame([{"controller": "floor-known", "pattern": case, "ok": True, "IAE_h": 5.0, "RMSE_h": 0.08,
                           "IAE_V": 1.6, "tail_rms_h": 1e-4}])  # fmt: skip
    track = pd.DataFrame([{"controller": tr.TRACKING, "pattern": case, "ok": True, "IAE_h": 30.0, "RMSE_h": 0.3,
                           "IAE_V": 1.2, "tail_rms_h": 0.05}])  # fmt: skip
    got = {t.index: t for t in tr.targets(track, floor)}
    assert got["IAE_h"].met and not got["IAE_h"].by_floor  # 30 <= 36.4
    assert not got["RMSE_h"].met  # 0.3 > 0.21
    # the floor's IAE_V (1.6) is above the paper's target (0.39): judged against twice the floor's, 3.2
    assert got["IAE_V"].by_floor and got["IAE_V"].bound == pytest.approx(3.2) and got["IAE_V"].met
    assert got["tail_rms_h"].met
    track.loc[0, "ok"] = False  # a flight that left a box meets no target
    assert not any(t.met for t in tr.targets(track, floor))
