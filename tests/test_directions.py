"""The unknown directions: the supervisory sign search, the direction campaigns' rules and the searched presets.

The sign search is checked against what it must do by construction (a flip reverses N_i and, in a virtual
channel, keeps the command it feeds forward; the threshold doubles; the dwell holds), and by an ablation
that must change the outcome (without it the elevator's wrong sign leaves the Q box within 0.05 s). The
report's rules are checked on rows whose verdict is known. The committed presets are re-flown on their
search plans and must reproduce the recorded history.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from hfvlab.campaigns.builtin import deviations, reverted
from hfvlab.campaigns.plan import CampaignPlan, _apply, scenario_with
from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.reproduction.directions import ablation_table, choose_point, late_growth, split_case
from hfvlab.scenarios import scenario
from hfvlab.sim.closed_loop import ReadableClosedLoop
from hfvlab.sim.setup import build
from hfvlab.sim.simulate import run

NEVER = (1e3, 1e3, 1e3, 1e3)


def _state(cl):
    """A state off its commands in every channel, with nonzero fuzzy weights."""
    rng = np.random.default_rng(3)
    L = cl.layout
    x = cl.x0.copy()
    x[L.slice("plant.V")] += 3.0
    x[L.slice("plant.gamma")] += 0.0004
    x[L.slice("plant.alpha")] += 0.0008
    x[L.slice("plant.Q")] += 0.003
    sl = L.slice("ctrl.W")
    x[sl] = rng.uniform(-0.05, 0.05, sl.stop - sl.start)
    return x


def _flip(channel: int):
    """pca-search whose channel ``channel`` (0..3) flips at any error, the others never."""
    thr = list(NEVER)
    thr[channel] = 1e-9
    cfg = preset("pca-search").with_options(sign_search_threshold=tuple(thr))
    cl = build("paper-repro-v1", cfg)
    x = _state(cl)
    y = x.copy()
    assert cl.jumps(1.0, y, cl.model)
    return cl, x, y


@pytest.mark.parametrize(("channel", "command"), [(1, "alpha_cmd"), (2, "Q_cmd")])
def test_a_virtual_channel_flips_its_feedback_and_keeps_its_command(channel, command):
    cl, x, y = _flip(channel)
    r = ReadableClosedLoop(cl)
    _, before = r.signals(1.0, x)
    _, after = r.signals(1.0, y)
    n = f"N{channel + 1}"
    assert after[n] == pytest.approx(-before[n], rel=1e-12)  # N_i odd: omega -> -omega reverses it
    assert after[command] == pytest.approx(before[command], rel=1e-9, abs=1e-15)  # the command does not jump
    assert after[command] != 0.0


def test_an_actuator_channel_flips_its_whole_command():
    cl, x, y = _flip(3)
    r = ReadableClosedLoop(cl)
    _, before = r.signals(1.0, x)
    _, after = r.signals(1.0, y)
    assert after["N4"] == pytest.approx(-before["N4"], rel=1e-12)
    assert after["de_cmd"] == pytest.approx(-before["de_cmd"], rel=1e-9)  # (49): de_cmd = N_4 delta_d


def test_the_threshold_doubles_and_the_dwell_holds():
    cfg = preset("pca-search")
    cl = build("paper-repro-v1", cfg)
    L = cl.layout
    box = cl.BOX[4]
    x = cl.x0.copy()
    iq = L.names.index("Q")
    qc = x[L.names.index("Q_c")]
    level = cfg.sign_search_threshold[3] * (box[1] - box[0]) * (1.0 + 1.0 / cfg.sign_search_growth_s[3])
    flips = L.names.index("flips4")
    x[iq] = qc + 1.5 * level  # above the first threshold
    assert cl.jumps(1.0, x, cl.model) and x[flips] == 1.0
    assert not cl.jumps(1.0 + 0.5 * cfg.sign_search_dwell_s[3], x, cl.model)  # inside the dwell
    t2 = 1.0 + 1.01 * cfg.sign_search_dwell_s[3]
    x[iq] = qc + 1.5 * level  # below the doubled threshold
    assert not cl.jumps(t2, x, cl.model) and x[flips] == 1.0
    x[iq] = qc + 2.5 * level * (1.0 + t2 / cfg.sign_search_growth_s[3]) / (1.0 + 1.0 / cfg.sign_search_growth_s[3])
    assert cl.jumps(t2, x, cl.model) and x[flips] == 2.0


def test_without_the_search_the_wrong_elevator_sign_leaves_the_q_box():
    """The ablation: elevator not reversed and N_4(omega_4(0) = 0.05) of the wrong sign."""
    sc = scenario("paper-repro-v1").with_simulation(horizon_s=5.0)
    sc = sc.replace(faults=sc.faults.__class__(Phi_reversed=False, de_reversed=False, t_s=sc.faults.t_s))
    on = run(build(sc, preset("pca-search")))
    off = run(build(sc, preset("pca-search").with_options(sign_search=False)))
    assert on.ok and on["flips4"][-1] >= 1.0
    assert not off.ok and off.failure.channel == "Q" and off.t_end_s < 0.06


# ---- the growth test (sign_search_accel_s) ---------------------------------------------------------------------
def _growth_verdicts(e, times, period=0.01, rate=0.0):
    from hfvlab.control.family import SEARCH_MEMORY, _accelerating

    m = np.zeros(SEARCH_MEMORY)
    return [_accelerating(t, e(t), period, rate, m) for t in times]


def test_the_growth_test_tells_exponential_growth_from_a_slowing_one():
    times = np.cumsum(np.random.default_rng(5).uniform(0.001, 0.004, 200))  # uneven accepted steps
    assert _growth_verdicts(lambda t: 1e-3 * math.exp(3.0 * t), times)[-1]  # a wrong direction: e, e', e'' > 0
    assert _growth_verdicts(lambda t: -1e-3 * math.exp(3.0 * t), times)[-1]  # the same, below zero
    assert not any(_growth_verdicts(lambda t: 1.0 - math.exp(-2.0 * t), times))  # growing, but slower and slower
    assert not any(_growth_verdicts(lambda t: math.exp(-3.0 * t), times))  # shrinking
    first = _growth_verdicts(lambda t: math.exp(3.0 * t), times)
    k = first.index(True)  # three samples at least a period apart are needed first
    assert times[k] - times[0] >= 0.02 and not any(first[:k])
    assert not _growth_verdicts(lambda t: 1.0, [0.0])[0]  # no test without three samples


def test_the_growth_test_s_rate_asks_for_a_relative_growth_of_at_least_lambda():
    """e'/e of e = c exp(3 t) is 3 1/s: it passes a least rate of 1 1/s and fails one of 5 1/s; a lag behind a
    ramp that creeps up ever faster (e'/e about 0.01 1/s) passes the plain test and fails the rate."""
    times = np.cumsum(np.random.default_rng(7).uniform(0.001, 0.004, 300))
    fast = lambda t: 1e-3 * math.exp(3.0 * t)  # noqa: E731
    assert _growth_verdicts(fast, times, rate=1.0)[-1] and _growth_verdicts(lambda t: -fast(t), times, rate=1.0)[-1]
    assert not any(_growth_verdicts(fast, times, rate=5.0))
    creep = lambda t: 0.03 + 1e-4 * t * t  # noqa: E731
    assert _growth_verdicts(creep, times)[-1] and not any(_growth_verdicts(creep, times, rate=1.0))
    # 0 is the plain test (e e' > 0 and e e'' > 0), verdict for verdict, on errors of both signs
    rng = np.random.default_rng(11)
    for _ in range(20):
        c = rng.normal(size=4)
        e = lambda t, c=c: c[0] + c[1] * t + c[2] * t * t + 0.1 * c[3] * math.sin(40.0 * t)  # noqa: E731
        got = _growth_verdicts(e, times, rate=0.0)
        want, kept = [], []
        for t in times:  # the samples at least a period apart, newest first, and the plain test on them
            if not kept or t - kept[0][0] >= 0.01:
                kept = [(t, e(t)), *kept][:3]
            if len(kept) < 3:
                want.append(False)
                continue
            (t0, e0), (t1, e1), (t2, e2) = kept
            s01, s12 = (e0 - e1) / (t0 - t1), (e1 - e2) / (t1 - t2)
            want.append(e0 * s01 > 0.0 and e0 * (s01 - s12) > 0.0)
        assert got == want


def test_the_rate_keeps_a_right_angle_of_attack_direction_through_the_inner_channels_turns():
    """The ablation on the draw it was made for: mc-directions-v1 draw 117 (throttle reversed, elevator not), every
    omega_i(0) = +0.05. The elevator turns at 0.1 s and the throttle at 0.2 s; alpha then lags its falling command by
    a steady 0.034 deg, above its threshold and creeping up (e'/e about 0.02 1/s), which the plain growth test lets
    through: alpha flips at 0.79 s, gamma at 1.39 s, both turn back within 0.6 s, and the swings that follow take
    alpha below its 1 deg bound at 16.1 s (command margin 0.4 %). With the rate (alpha: 1 1/s) neither channel
    flips and the flight goes on inside every box."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("mc-directions-v1").sample(117).scenario.with_simulation(horizon_s=30.0)
    guarded = preset("pca-guarded-v3")  # the setting that added it; the fourth keeps it
    assert guarded.sign_search_rate_per_s is not None and guarded.sign_search_rate_per_s[2] > 0.0
    plain = run(build(s, guarded.with_options(sign_search_rate_per_s=None)))
    on = run(build(s, guarded))
    assert not plain.ok and plain.failure.channel == "alpha" and 15.0 < plain.t_end_s < 17.0
    assert plain["flips3"][-1] == 2.0 and plain["flips2"][-1] == 2.0  # a misfire each, and back
    assert on.ok and on["flips3"][-1] == 0.0 and on["flips2"][-1] == 0.0
    assert on["flips4"][-1] == 1.0 and on["flips1"][-1] == 1.0  # the elevator and the throttle still turn


def test_the_hold_keeps_a_right_elevator_direction_through_the_throttle_s_turn():
    """The ablation on the draw it was made for: mc-directions-fresh-v2 draw 147 (both actuators reversed), every
    omega_i(0) = +0.05, so the elevator starts with its right direction, at 16 deg. The throttle turns at 0.147 s
    (Phi 0.05 -> 1.1), its thrust pitches the vehicle and saturates the elevator; Q~ then passes Q's threshold at
    0.25 s. Without the hold (pca-guarded-v2) Q flips there, the wrong way, and leaves its box at 0.30 s; with it
    (0.5 s) the elevator keeps its direction and the flight goes on inside every box."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("mc-directions-fresh-v2").sample(147).scenario
    s = s.with_simulation(horizon_s=1.0)
    guarded = preset("pca-guarded-v3")  # the setting that added it; the fourth keeps it
    assert guarded.sign_search_hold_s == (0.0, 0.0, 0.0, 0.5)
    v2 = preset("pca-guarded-v2")  # the second setting is this one without the hold
    assert guarded.with_options(sign_search_hold_s=None, name=v2.name, description=v2.description) == v2
    plain = run(build(s, guarded.with_options(sign_search_hold_s=None)))
    on = run(build(s, guarded))
    assert not plain.ok and plain.failure.channel == "Q" and 0.29 < plain.t_end_s < 0.31
    assert plain["flips4"][-1] == 1.0 and plain["flips1"][-1] == 1.0  # the throttle's turn, then the elevator's misfire
    assert on.ok and on["flips4"][-1] == 0.0 and on["flips1"][-1] == 1.0


def test_the_growth_test_keeps_a_right_direction_the_initial_imbalance_turns():
    """The ablation on the draw it was made for: mc-directions-v1 draw 126 (throttle reversed, elevator not), every
    omega_i(0) = +0.05, so the flight-path channel starts with its right direction. The draw's initial imbalance
    drives gamma~ over its threshold at 1.28 s while slowing; the plain search flips it there, gamma~ then grows with
    the wrong direction, the inner channels follow and Q leaves its box at 3.6 s. With the test the channel keeps its
    direction and flies."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("mc-directions-v1").sample(126).scenario.with_simulation(horizon_s=5.0)
    plain = preset("pca-search")
    off = run(build(s, plain))
    on = run(build(s, plain.with_options(sign_search_accel_s=(0.0, 0.01, 0.01, 0.0))))
    assert not off.ok and off.failure.channel == "Q" and off["flips2"][-1] >= 1.0
    assert on.ok and on["flips2"][-1] == 0.0 and on["flips3"][-1] == 0.0


def test_the_growth_test_still_finds_wrong_directions():
    """Every omega_i(0) = -0.05 on paper-repro-v1's draw: the flight-path and angle-of-attack channels start with
    the wrong direction; with the test they still turn (and the run flies), as without it."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("directions-v1").sample(4).scenario.with_simulation(horizon_s=5.0)
    on = run(build(s, preset("pca-search").with_options(sign_search_accel_s=(0.0, 0.01, 0.01, 0.0))))
    assert on.ok and on["flips2"][-1] % 2 == 1 and on["flips3"][-1] % 2 == 1


def test_each_flight_starts_with_the_growth_test_s_samples_empty():
    """The samples are the loop's only memory outside its state: samples left in the model by an earlier flight
    (here three of an error growing ever faster, which would pass the test at once) do not reach the next one."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("directions-v1").sample(4).scenario.with_simulation(horizon_s=3.0)
    cl = build(s, preset("pca-guarded"))
    first = run(cl)
    cl.model.mem[:, :6] = [-0.01, 5.0, -0.02, 2.0, -0.03, 1.0]  # (t, e) newest first: e, e', e'' > 0
    cl.model.mem[:, 6] = 3.0
    again = run(cl)
    assert first.ok and again.ok and first["flips2"][-1] >= 1.0
    np.testing.assert_array_equal(first["flips2"], again["flips2"])
    np.testing.assert_array_equal(first["alpha"], again["alpha"])


# ---- the command limit (command_margin) -------------------------------------------------------------------------
def test_the_command_limit_clips_into_the_shrunk_box():
    from hfvlab.control.family import CP, _limited

    margins = (0.01, 0.02, 0.03)  # distinct, so that a channel given another's margin fails
    cl = build("paper-repro-v1", preset("pca-guarded").with_options(command_margin=margins))
    cp = cl.model.cp
    for j, r in enumerate((2, 3, 4)):  # gamma_cmd in the gamma box, alpha_cmd in alpha's, Q_cmd in Q's
        lo, hi = cp[CP.lo + r], cp[CP.hi + r]
        m = margins[j] * (hi - lo)
        assert _limited(cp, j, lo - 1.0) == lo + m and _limited(cp, j, hi + 1.0) == hi - m
        mid = 0.5 * (lo + hi)
        assert _limited(cp, j, mid) == mid  # inside: untouched
    off = build("paper-repro-v1", preset("pca-search")).model.cp
    assert _limited(off, 1, -5.0) == -5.0  # off: the command itself


def test_the_command_limit_keeps_the_commanded_alpha_inside():
    """The ablation on a low-alpha draw (mc-directions-v1 draw 89: a perfect tracker needs alpha down to 1.030 deg):
    without the limit alpha follows its command within hundredths of a degree and the command crosses the 1 deg
    bound at 47.1 s; with it (pca-guarded) the command stays its margin of the box inside and the flight goes on."""
    from hfvlab.campaigns.plan import load_plan

    s = load_plan("mc-directions-v1").sample(89).scenario.with_simulation(horizon_s=60.0)
    guarded = preset("pca-guarded-v3")  # the setting that added it; the fourth keeps it
    off = run(build(s, guarded.with_options(command_margin=None)))
    on = run(build(s, guarded))
    assert not off.ok and off.failure.channel == "alpha" and 45.0 < off.t_end_s < 50.0
    inside = 1.0 + guarded.command_margin[1] * 1.2  # deg: the alpha box (1, 2.2) deg shrunk by the margin
    assert math.degrees(off["alpha_c"].min()) < inside  # the command itself left the shrunk box
    assert on.ok and math.degrees(on["alpha_c"].min()) >= inside - 1e-9
    assert math.degrees(on["alpha"].min()) > 1.0


def test_sign_search_needs_an_odd_nussbaum():
    with pytest.raises(InputError, match="sign_search"):
        preset("ccb").with_options(sign_search=True)


def test_the_growth_test_needs_the_sign_search():
    with pytest.raises(InputError, match=r"sign_search_accel_s .* needs sign_search = true"):
        preset("pca-guarded").with_options(sign_search=False)


def test_the_growth_test_s_rate_needs_the_test_on_its_channel():
    with pytest.raises(InputError, match=r"sign_search_rate_per_s\[2\] > 0 .* needs sign_search_accel_s\[2\] > 0"):
        preset("pca-guarded").with_options(sign_search_accel_s=(0.0, 0.01, 0.0, 0.0))  # alpha (element 2)
    with pytest.raises(InputError, match=r"sign_search_rate_per_s\[0\]"):
        preset("pca-guarded").with_options(sign_search_rate_per_s=(0.5, 0.0, 1.0, 0.0))
    with pytest.raises(InputError, match=r"sign_search_rate_per_s is a rate .* needs sign_search = true"):
        preset("pca-search").with_options(sign_search=False, sign_search_rate_per_s=(0.0, 0.0, 0.0, 0.0))
    assert preset("pca-guarded").with_options(sign_search_rate_per_s=(0.0, 0.0, 0.0, 0.0)) is not None


def test_the_hold_needs_the_sign_search():
    with pytest.raises(InputError, match=r"sign_search_hold_s is a wait of the sign search: it needs sign_search = true"):
        preset("pca-search").with_options(sign_search=False, sign_search_hold_s=(0.0, 0.0, 0.0, 0.5))
    with pytest.raises(InputError, match=r"sign_search_hold_s.*\[0, inf\)"):
        preset("pca-guarded").with_options(sign_search_hold_s=(0.0, 0.0, 0.0, -0.5))


def _mc_rows(controller, outcomes):
    """Monte Carlo rows: ``outcomes`` maps a pattern to (sample, feasible, ok) triples."""
    return [{"controller": controller, "pattern": p, "sample": k, "feasible": f, "ok": ok}
            for p, runs in outcomes.items() for k, f, ok in runs]  # fmt: skip


def test_the_monte_carlo_case_counts_feasible_draws_per_pattern():
    from hfvlab.reproduction.directions import MC_REQUIRED, _monte_carlo_row

    pats = ("Phi+ de+", "Phi+ de-", "Phi- de+", "Phi- de-")
    ok20 = [(k, True, True) for k in range(20)]
    lost = [(k, True, k != 3) for k in range(20)]  # 19/20 = 95 %: just enough
    infeasible = [(99, False, False)]  # left out: it neither counts nor costs
    df = pd.DataFrame(_mc_rows("a", {pats[0]: ok20 + infeasible, pats[1]: lost, pats[2]: ok20, pats[3]: ok20})
                      + _mc_rows("b", {pats[0]: ok20 + infeasible, pats[1]: lost[:10], pats[2]: ok20, pats[3]: ok20}))
    row = _monte_carlo_row(df, ["a", "b", "c"], "")
    assert MC_REQUIRED == 0.95 and row.passed == {"a": True, "b": False, "c": False}  # b: 9/10 = 90 %
    assert row.text["a"] == "worst pattern 95 % (79/80)" and row.text["b"] == "worst pattern 90 % (69/70)"
    assert row.text["c"] == "not flown" and "(1 infeasible" in row.case
    one_short = [(k, True, k != 3) for k in range(19)]  # 18/19 = 94.7 %: rounds to 95 %, and fails
    d = pd.DataFrame(_mc_rows("d", {pats[0]: ok20, pats[1]: ok20, pats[2]: ok20, pats[3]: one_short}))
    short = _monte_carlo_row(d, ["d"], "")
    assert not short.passed["d"] and short.text["d"] == "worst pattern 94.7 % (78/79)"
    from hfvlab.reproduction.directions import percent

    assert percent(189 / 199) == "94.9 %" and percent(0.96) == "96 %" and percent(0.95) == "95 %"
    three = df[~((df["controller"] == "a") & (df["pattern"] == pats[3]))]
    assert not _monte_carlo_row(three, ["a"], "").passed["a"]  # a pattern with no draw flown cannot pass


def test_the_monte_carlo_pattern_table_aligns_its_columns():
    from hfvlab.reproduction.directions import monte_carlo_patterns

    a = pd.DataFrame(_mc_rows("a", {"P1": [(1, True, True), (2, True, False)], "P2": [(3, True, True)],
                                    "P3": [(4, False, False)]}))  # fmt: skip
    b = pd.DataFrame(_mc_rows("b", {"P2": [(3, True, False)]}))
    pats, rows = monte_carlo_patterns([a, b], ["a", "b", "c"])
    assert pats == ["P1", "P2"]  # P3 has no feasible draw
    assert rows == [["a", "1/2", "1/1", "50 %", "2"], ["b", "-", "0/1", "0 %", "3"]]  # c flew nothing: left out


# ---- the Nussbaum magnitudes normalised at omega(0) -------------------------------------------------------------
def _magnitudes(cfg):
    """|N_i(0.05)| of each channel's function: the magnitudes at which nussbaum_magnitude is a no-op for 0.05."""
    from hfvlab.control.blocks.nussbaum import proposed

    return tuple(abs(proposed(o, 0.05)) for o in cfg.nussbaum_order)


def _at_omega(w, pattern=(False, False), horizon=5.0):
    sc = scenario_with(scenario("paper-repro-v1").with_simulation(horizon_s=horizon), {"initial.omega": [w] * 4})
    return sc.replace(faults=sc.faults.__class__(Phi_reversed=pattern[0], de_reversed=pattern[1], t_s=sc.faults.t_s))


@pytest.mark.parametrize("w", [-0.3, -0.2, -0.1, 0.1, 0.3])
def test_the_magnitude_is_the_initial_gain_wherever_omega0_sits(w):
    """|c_i N_i(omega_i(0))| = nussbaum_magnitude[i] and its sign is N_i(omega_i(0))'s, for any omega(0)."""
    from hfvlab.control.blocks.nussbaum import proposed

    mags = (0.3, 0.6, 0.9, 1.2)
    cfg = preset("pca-search").with_options(nussbaum_magnitude=mags)
    cl = build(_at_omega(w), cfg)
    _, sig = ReadableClosedLoop(cl).signals(0.0, cl.x0)
    for i, o in enumerate(cfg.nussbaum_order):
        assert sig[f"N{i + 1}"] == pytest.approx(math.copysign(mags[i], proposed(o, w)), rel=1e-13)


def test_the_magnitude_at_its_reference_point_leaves_the_law_unchanged():
    """With nussbaum_magnitude = |N_i(0.05)| and omega(0) = 0.05, c_i = 1 exactly: the same flight to the bit."""
    base = preset("pca-search").with_options(nussbaum_magnitude=None)
    a = run(build(_at_omega(0.05, (True, True), 3.0), base))
    b = run(build(_at_omega(0.05, (True, True), 3.0), base.with_options(nussbaum_magnitude=_magnitudes(base))))
    assert a.ok and np.array_equal(a.t, b.t) and np.array_equal(a.states, b.states)


def test_a_magnitude_at_a_zero_of_n_is_refused():
    from scipy.optimize import brentq

    from hfvlab.control.blocks.nussbaum import proposed

    cfg = preset("pca-search").with_options(nussbaum_magnitude=_magnitudes(preset("pca-search")))
    zero = brentq(lambda w: proposed(cfg.nussbaum_order[3], w), 0.11, 0.15)
    sc = scenario_with(scenario("paper-repro-v1"), {"initial.omega": [0.05, 0.05, 0.05, zero]})
    with pytest.raises(InputError, match=r"controller\.nussbaum_magnitude\[4\].*zero"):
        build(sc, cfg)
    with pytest.raises(InputError, match="nussbaum_magnitude"):
        preset("pca").with_options(nussbaum_magnitude=(1.0, 1.0, 0.0, 1.0))


def test_without_the_normalisation_omega0_minus_0_2_leaves_the_alpha_box():
    """The ablation: every omega_i(0) = -0.2 on the unfaulted vehicle. |N_2(-0.2)| is 3.5 times |N_2(0.05)|:
    unnormalised, the wrong-sign flight-path channel drives alpha to its bound before its search flips it."""
    sc = _at_omega(-0.2)
    off = preset("pca-search").with_options(nussbaum_magnitude=None)
    on = run(build(sc, off.with_options(nussbaum_magnitude=_magnitudes(off))))
    off = run(build(sc, off))
    assert on.ok and on["flips2"][-1] >= 1.0
    assert not off.ok and off.failure.channel == "alpha" and off.t_end_s < 2.0


# ---- the rules of the report -------------------------------------------------------------------------------
def _row(ok=True, h=(0.1,) * 20, V=(0.01,) * 20):
    return {"ok": ok, "window_rms_h": json.dumps(list(h)), "window_rms_V": json.dumps(list(V))}


def test_late_growth_rule():
    flat = [0.2] * 20
    assert late_growth(_row(h=flat)) is False
    assert late_growth(_row(h=flat[:-1] + [0.41])) is True  # above 2x the settled level and the floor
    assert late_growth(_row(h=flat[:-1] + [0.39])) is False
    # settled at 0.10 ft by 300 s after a climb's tail of 3 ft at 200-250 s, creeping back to 1.23 ft by 1000 s (the
    # undisturbed pca-guarded flight): growth against the settled level, which the climb's tail used to hide
    creep = [5.0, 5.0, 5.0, 5.0, 3.06, 0.5, 0.101] + list(np.linspace(0.15, 1.23, 13))
    assert late_growth(_row(h=creep)) is True
    assert late_growth(_row(h=creep[:-1] + [0.2])) is False  # back below twice the settled level
    tiny = [0.01] * 19 + [0.04]  # four times larger, but below the 0.05 ft floor
    assert late_growth(_row(h=tiny)) is False
    assert late_growth(_row(ok=False)) is None


def test_split_case():
    assert split_case("Phi- de+ omega(0) = -0.05") == ("Phi- de+", "omega(0) = -0.05")
    assert split_case("s=+-+-") == ("s=+-+-", "")
    assert split_case("Phi+ de+") == ("Phi+ de+", "")


def test_ablation_rule_says_inert_only_when_the_same_runs_fly():
    rows = []
    for c, oks in (("p", [1, 1, 0]), ("p frozen", [1, 1, 0]), ("p off", [1, 0, 0])):
        for k, ok in enumerate(oks):
            rows.append({"controller": c, "pattern": f"Phi+ de+ v{k}", "ok": bool(ok), "t_end_s": 1.0 + k,
                         "failure_message": "" if ok else "Q left"})  # fmt: skip
    out = {r[1]: r[3] for r in ablation_table(pd.DataFrame(rows), ["p"])}
    assert out == {"frozen": "inert", "off": "changes what flies"}


def test_chosen_point_rule():
    pts = pd.DataFrame({"base": ["p"] * 4, "scale": [0.5, 1.0, 1.41, 2.0], "flown": [40, 40, 40, 39],
                        "runs": [40] * 4, "margin": [0.05, 0.03, 0.031, 0.0], "IAE_h": [400.0, 200.0, 150.0, 10.0]},
                       index=["a", "b", "c", "d"])  # fmt: skip
    assert choose_point(pts, "p") == "c"  # d tracks better but fails a run; a is safer but tracks worse
    pts.loc["c", "margin"] = 0.029
    assert choose_point(pts, "p") == "b"
    pts.loc["b", "flown"] = 39
    assert choose_point(pts, "p") is None


# ---- the deviations and the searched presets ---------------------------------------------------------------
@pytest.mark.parametrize("name", ["pca-search", "pca-guarded"])
def test_deviations_revert_exactly_their_keys(name):
    assert deviations("pca") == []
    base = preset(name).to_mapping()
    printed = preset("pca").to_mapping()
    labels = [lab for lab, _ in deviations(name)]
    assert "sign_search" in labels and "l_Q" in labels
    assert ("growth test" in labels and "command limit" in labels) == (name == "pca-guarded")
    for lab, keys in deviations(name):
        t = reverted(name, keys)
        cfg = _apply(preset(t.pop("base")), t, "test").to_mapping()
        moved = {k for k in base.keys() | cfg.keys() if k != "gains" and base.get(k) != cfg.get(k)}
        moved |= {f"gains.{ch}.{g}" for ch in base["gains"] for g in base["gains"][ch]
                  if base["gains"][ch][g] != cfg["gains"][ch][g]}  # fmt: skip
        assert moved == set(keys), lab
        for k in keys:  # an option that is off as printed (nussbaum_magnitude) is absent from both mappings
            sec, _, g = k.partition(".")
            if g:
                ch, gain = g.split(".")
                assert cfg[sec][ch][gain] == printed[sec][ch][gain]
            else:
                assert cfg.get(sec) == printed.get(sec)


def test_search_base_is_found_next_to_the_plan(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.toml").write_text('name = "b"\n[gains.Q]\nkappa = 77.0\n')
    t = {"id": "s", "scenario": "paper-v1", "search": {"base": "b.toml", "parameters": {
        "gains.h.kappa": {"low": 0.1, "high": 1.0}}, "tail_weight": 0.5}}  # fmt: skip
    plan = CampaignPlan.from_mapping(t, base_dir=tmp_path / "sub")
    assert plan.search.base == str(tmp_path / "sub" / "b.toml") and plan.search.tail_weight == 0.5
    t["search"]["tail_weight"] = -1.0
    with pytest.raises(InputError, match="tail_weight"):
        CampaignPlan.from_mapping(t, base_dir=tmp_path / "sub")


def test_param_value_reads_every_kind_of_searched_key():
    """param_value inverts the search's own decoding: a decoded point read back gives the decoded values."""
    from hfvlab.campaigns.search import _Space, param_value
    from hfvlab.control.presets import preset

    space = _Space({"gains.h.kappa": {"low": 0.1, "high": 1.0}, "nussbaum_gain[3]": {"low": 1e-3, "high": 10.0},
                    "barrier": {"choices": ["iblf", "none"]}})  # fmt: skip
    vals = space.decode(np.array([0.3, 0.7, 0.9]))
    cfg = _apply(preset("pca"), vals, "test")
    assert [param_value(cfg, k) for k in vals] == list(vals.values())
    assert param_value(cfg, "nussbaum_gain[1]") == preset("pca").nussbaum_gain[0]


def test_a_preset_outside_its_history_is_refused(tmp_path, monkeypatch):
    """verify_search compares a preset with its own row; a preset that is no row of the history is an error."""
    from hfvlab.control.presets import preset
    from hfvlab.reproduction import reproduce

    monkeypatch.setattr(reproduce, "preset", lambda name: _apply(preset("pca-search"), {"gains.h.kappa": 0.2}, "test"))
    with pytest.raises(ValueError, match="none of the configurations"):
        reproduce.verify_search("pca-search", tmp_path, serial=True)


@pytest.mark.slow
def test_pca_repro_reproduces_its_search_history(tmp_path):
    """pca-repro's row of the committed history of the search that chose it, flown again (68 runs)."""
    from hfvlab.reproduction.reproduce import verify_search

    check = verify_search("pca-repro", tmp_path, serial=True)
    assert check.runs == 68 and check.rank == 1 and check.verified, check
    assert math.isfinite(check.J)


@pytest.mark.parametrize(("name", "runs", "flown"), [("cub-known", 8, 8), ("ccb-repro", 12, 3)])
def test_the_tuned_baselines_reproduce_their_search_histories(tmp_path, name, runs, flown):
    """The baselines' rank-1 rows of their committed histories, flown again."""
    from hfvlab.reproduction.reproduce import verify_search

    check = verify_search(name, tmp_path, serial=True)
    assert (check.runs, check.flown, check.rank) == (runs, flown, 1) and check.verified, check


def test_the_wilson_interval_against_its_closed_form_cases():
    """Known values and properties: the interval of 458/464 quoted in docs/reproduction.md; 0/n starts at 0 and n/n
    ends at 1; it holds the rate and narrows as n grows; at k/n = 1/2 it is symmetric about 1/2."""
    from hfvlab.reproduction.directions import wilson

    lo, hi = wilson(458, 464)
    assert (round(100 * lo, 1), round(100 * hi, 1)) == (97.2, 99.4)
    assert wilson(0, 30)[0] == 0.0 and wilson(30, 30)[1] == 1.0
    assert wilson(30, 30)[0] == pytest.approx(30 / (30 + 1.959963984540054**2))  # the closed form at k = n
    a, b = wilson(50, 100)
    assert a == pytest.approx(1 - b) and a < 0.5 < b
    assert wilson(90, 100)[1] - wilson(90, 100)[0] > wilson(900, 1000)[1] - wilson(900, 1000)[0]


def test_the_chance_of_the_per_pattern_rule_against_a_simulation():
    """chance_rule_holds against drawing the further sets: 200 000 sets of four patterns of 29, 25, 31 and 20 draws
    (a pattern of 20 may lose one draw: 19/20 is 95 %; of 19 none)."""
    from hfvlab.reproduction.directions import MC_REQUIRED, chance_rule_holds

    sizes = [29, 25, 31, 20]
    rng = np.random.default_rng(5)
    for rate in (0.95, 0.987, 0.999):
        losses = rng.binomial(sizes, 1.0 - rate, size=(200_000, len(sizes)))
        passed = np.all((np.array(sizes) - losses) / np.array(sizes) >= MC_REQUIRED, axis=1).mean()
        assert chance_rule_holds(rate, sizes) == pytest.approx(passed, abs=0.004)
    assert chance_rule_holds(1.0, sizes) == 1.0
    assert chance_rule_holds(0.99, [19]) == pytest.approx(0.99**19)  # no loss allowed
    assert chance_rule_holds(0.99, [20]) == pytest.approx(0.99**20 + 20 * 0.01 * 0.99**19)  # one allowed
