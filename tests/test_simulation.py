"""The closed loop: compiled against the same source interpreted, RK4 and DOPRI5 accuracy, events, statuses,
metrics, recording."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.metrics import indices_from_samples, tail_rms
from hfvlab.reference import ReferenceFilter, step_response
from hfvlab.scenarios import Faults, References, Uncertainty, scenario
from hfvlab.sim import integrate as integ
from hfvlab.sim.closed_loop import ReadableClosedLoop
from hfvlab.sim.layout import SIGNAL_NAMES
from hfvlab.sim.result import Status
from hfvlab.sim.setup import build
from hfvlab.sim.simulate import run, simulate

from conftest import flying_config, seed1_scenario

DEG = math.pi / 180
SIG = {n: i for i, n in enumerate(SIGNAL_NAMES)}


def _case(case):
    sc, cfg = seed1_scenario(), flying_config()
    if case in ("pca", "ccb", "cub"):
        sc, cfg = scenario("paper-v1"), preset(case)
    elif case == "design":
        sc = sc.replace(model="design", design_signs=(1, -1, 1, 1))
    elif case == "jerk":
        refs = sc.references
        sc = sc.replace(references=References(refs.V, ReferenceFilter(88000.0, 91000.0, order=3)))
    return sc, cfg


@pytest.mark.parametrize("method", ["rk4", "dopri5", "rosw"])
@pytest.mark.parametrize(
    ("case", "horizon"),
    [("flying", 0.4), ("pca", 0.2), ("ccb", 0.4), ("cub", 0.3), ("design", 0.25), ("jerk", 0.25)],
)
def test_compiled_loop_agrees_with_the_same_source_interpreted(case, horizon, method):
    sc, cfg = _case(case)
    cl = build(sc.with_simulation(horizon_s=horizon, record_every=1, method=method, record_dt_s=0.01), cfg)
    fast = run(cl)
    slow = run(cl, compiled=False)
    assert not slow.meta["compiled"] and fast.meta["compiled"]
    assert slow.status == fast.status and slow.t.shape == fast.t.shape
    np.testing.assert_array_equal(slow.t, fast.t)
    for key in ("steps", "rejected", "rhs_evaluations"):
        assert slow.meta["integration"][key] == fast.meta["integration"][key]
    for a, b in ((slow.states, fast.states), (slow.signals, fast.signals)):
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))  # a failing run ends on the same NaN
        ok = np.isfinite(b)
        a, b = np.where(ok, a, 0.0), np.where(ok, b, 0.0)
        scale = np.max(np.abs(b), axis=0) + 1e-300
        assert np.max(np.abs(a - b) / scale) < 1e-10


def test_readable_closed_loop_gives_the_recorded_signals():
    cl = build(seed1_scenario().with_simulation(horizon_s=0.5, record_every=1), flying_config())
    res = run(cl)
    k = res.t.size // 2
    _, sig = ReadableClosedLoop(cl).signals(res.t[k], res.states[k])
    for name in ("Phi_cmd", "de", "alpha_cmd", "N4", "beta_Q", "e_h", "h_r_ddot"):
        assert res[name][k] == pytest.approx(sig[name], rel=1e-12, abs=1e-15)


def test_rk4_converges_with_order_four():
    # The reference filters are linear with a closed-form solution; flown inside the closed loop their
    # states show the order of the loop's RK4 stages.
    ref = ReferenceFilter(7700.0, 8700.0, omega_n_rad_s=4.0, zeta=0.7)
    sc = scenario("paper-nominal-v1").replace(params="rigid", references=References(ref, References().h))
    errs = []
    for dt in (0.02, 0.01, 0.005):
        res = simulate(sc, "cub", dt=dt, horizon=1.0, record_every=1)
        assert res.t[-1] == pytest.approx(1.0)
        exact = step_response(ref, res.t)
        errs.append(np.max(np.abs(res["ref_state.V_r"] - exact[0])))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(14.0 < r < 18.0 for r in ratios), ratios


@pytest.mark.parametrize(("method", "order"), [("dopri5", 5), ("rosw", 3)])
def test_accuracy_controlled_methods_meet_their_tolerance_on_the_grid_and_converge(method, order):
    # The same linear filter: the recorded (dense-output) values on the grid are within the tolerance of the
    # exact solution, the error falls with the tolerance, and the step count grows no faster than tol^(-1/order)
    # (ROS34PW2 is of order 3 for any matrix in place of the Jacobian, so with the implicit states' columns too)
    ref = ReferenceFilter(7700.0, 8700.0, omega_n_rad_s=4.0, zeta=0.7)
    sc = scenario("paper-nominal-v1").replace(params="rigid", references=References(ref, References().h))
    errs, steps = [], []
    for tol in (1e-4, 1e-6, 1e-8):
        res = simulate(sc.with_simulation(record_dt_s=0.0123), "cub", horizon=1.0, method=method, tolerance=tol)
        assert res.t[-1] == pytest.approx(1.0)  # (CUB leaves the Q box at 0.48 s and flies on)
        grid = res.t[:-1]
        np.testing.assert_allclose(grid, 0.0123 * np.arange(grid.size), rtol=0, atol=1e-12)
        exact = step_response(ref, res.t)
        errs.append(np.max(np.abs(res["ref_state.V_r"] - exact[0])))
        steps.append(res.meta["integration"]["steps"])
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-6  # ft/s: tolerance 1e-8 on a typical size of 1 ft/s, a few steps' worth
    assert steps[2] / steps[0] < 1.2 * 100 ** (2 / order)


def test_rosw_is_implicit_where_the_loop_is_stiff(monkeypatch):
    # cub-known's attitude command filter is a -840 1/s mode from the start (the loop's Jacobian): with the
    # implicit states the step is set by accuracy; with none (the method's explicit part alone) by stability,
    # about three times as many steps and hundreds rejected, for the same flight
    from hfvlab.sim import layout

    def fly():
        res = simulate("paper-repro-v1", "cub-known", horizon=10.0, method="rosw", tolerance=1e-6)
        return res.metrics["IAE_V"], res.meta["integration"]

    iae, implicit = fly()
    monkeypatch.setattr(layout.ClosedLoopLayout, "implicit", property(lambda self: np.zeros(0, dtype=np.int64)))
    iae_explicit, explicit = fly()
    assert iae_explicit == pytest.approx(iae, rel=1e-5)
    assert explicit["steps"] > 2.5 * implicit["steps"] and explicit["rejected"] > 100 > implicit["rejected"]


def test_as_printed_pca_fails_as_found_before():
    res = simulate("paper-v1", "pca")
    assert res.status == Status.CONSTRAINT_VIOLATED
    assert res.failure.channel == "Q" and 0.15 < res.failure.time_s < 0.2
    # everything up to the failure is kept: records end at the failure, with the last good state before it
    assert res.t[-1] == pytest.approx(res.failure.time_s)
    assert np.all(np.isfinite(res.states[:-1])) and res.t[-2] == pytest.approx(res.failure.time_s - 1e-3)
    assert res.margins["Q"]["upper"] > 0  # the last *good* state was still inside
    assert res.first_violation is res.failure


def test_barrier_failure_is_bracketed_by_the_accuracy_controlled_method():
    # The barrier laws are undefined outside the box: DOPRI5 shrinks its step until the crossing is bracketed
    # to 1e-5 s. The continuous closed loop leaves the Q box near 0.1766 s (RK4 converges to it slowly).
    ref = simulate("paper-v1", "pca", dt=2e-5).failure.time_s
    for tol in (1e-6, 1e-9):
        res = simulate("paper-v1", "pca", method="dopri5", tolerance=tol)
        assert res.status == Status.CONSTRAINT_VIOLATED and res.failure.channel == "Q"
        assert abs(res.failure.time_s - ref) < 1e-4, (tol, res.failure.time_s, ref)
        assert res.t[-1] <= res.failure.time_s and res.failure.time_s - res.t[-1] < 1e-4
        assert np.all(np.isfinite(res.states))


def test_violation_without_barrier_is_located_inside_the_step():
    # CCB has no barrier and flies on: DOPRI5 locates its first violation on the dense output; RK4 at a
    # 1e-5 s step knows it to the step.
    fine = simulate("paper-v1", "ccb", dt=1e-5, horizon=0.3)
    res = simulate("paper-v1", "ccb", method="dopri5", horizon=0.3)
    assert res.first_violation is not None and fine.first_violation is not None
    assert res.first_violation.channel == fine.first_violation.channel
    assert abs(res.first_violation.time_s - fine.first_violation.time_s) < 1e-4


def test_ccb_overflows_and_cub_diverges_keeping_the_first_violation():
    for method in ("rk4", "dopri5"):
        ccb = simulate("paper-v1", "ccb", method=method)
        assert ccb.status == Status.NUSSBAUM_OVERFLOW and ccb.failure.channel == "omega1"
        assert 1.0 < ccb.failure.time_s < 2.0 and abs(ccb["omega1"][-1]) >= 25 - 1e-6
        assert ccb.first_violation is not None and ccb.first_violation.time_s < ccb.failure.time_s
        cub = simulate("paper-v1", "cub", method=method)
        assert cub.status == Status.DIVERGED and cub.failure.channel == "alpha"
        assert abs(cub["alpha"][-1]) >= 30 * DEG * (1 - 1e-9)
    # the located crossing agrees with a fine fixed step
    fine = simulate("paper-v1", "ccb", dt=1e-5, horizon=2.0)
    adaptive = simulate("paper-v1", "ccb", method="dopri5")
    assert abs(adaptive.failure.time_s - fine.failure.time_s) < 2e-4


def test_nonfinite_states_are_detected():
    cl = build("paper-v1", "pca")
    x = cl.x0.copy()
    x[7] = math.nan
    st, j = integ._check(x, cl.xmax, cl.BOX, cl.ENV)
    assert st == Status.NONFINITE and j == 7


def test_loop_metrics_equal_indices_from_the_samples():
    res = simulate(seed1_scenario(), flying_config(), horizon=20.0, record_every=1)
    assert res.ok
    again = indices_from_samples(res.t, res["e_V"], res["e_h"], res["Phi"], res["de"])
    for k, v in res.metrics.items():
        assert again[k] == pytest.approx(v, rel=1e-9), k


def test_indices_on_signals_with_known_integrals():
    t = np.linspace(0.0, 10.0, 200001)
    e = np.sin(t)
    m = indices_from_samples(t, e, 2 * np.ones_like(t), 0.5 + 0 * t, np.sin(t) * DEG)
    assert m["IAE_V"] == pytest.approx(6 + (1 - math.cos(10 - 3 * math.pi)), rel=1e-6)  # int_0^10 |sin t| dt
    assert m["RMSE_V"] == pytest.approx(math.sqrt((5 - math.sin(20) / 4) / 10), rel=1e-6)
    assert m["ITAE_h"] == pytest.approx(2 * 50.0, rel=1e-9) and m["MACA_Phi"] == pytest.approx(0.5)
    assert m["MACA_de_rate_deg"] == pytest.approx(np.sum(np.abs(np.diff(np.sin(t)))) / 10, rel=1e-12)
    assert tail_rms(t, e, 0.0) == pytest.approx(m["RMSE_V"], rel=1e-9)
    assert math.isnan(tail_rms(t, e, 5.0, 20.0))  # a window that was not flown


def test_halving_dt_keeps_tracking_indices_within_one_percent():
    base = simulate(seed1_scenario(), flying_config())
    half = simulate(seed1_scenario(), flying_config(), dt=5e-4)
    assert base.ok and half.ok and base.t_end_s == pytest.approx(400.0)
    for k in ("IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h", "MACA_Phi", "MACA_de_deg"):
        assert half.metrics[k] == pytest.approx(base.metrics[k], rel=0.01), k


def test_accuracy_controlled_run_matches_a_fine_fixed_step():
    # The 400 s reproduction flight: DOPRI5 (the auto method) against RK4 at dt = 2.5e-4, every Table I index.
    fine = simulate(seed1_scenario(), flying_config(), dt=2.5e-4)
    auto = simulate(seed1_scenario(), flying_config(), method="auto")
    assert fine.ok and auto.ok
    assert auto.meta["integration"]["rhs_evaluations"] < 0.15 * fine.meta["integration"]["rhs_evaluations"] / 4
    for k in ("IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h", "MACA_Phi", "MACA_Phi_rate", "MACA_de_deg",
              "MACA_de_rate_deg"):  # fmt: skip
        assert auto.metrics[k] == pytest.approx(fine.metrics[k], rel=1e-3), k


def test_every_adaptive_state_moves_and_acts():
    cl = build(seed1_scenario().with_simulation(horizon_s=5.0), flying_config())
    res = run(cl)
    assert res.ok
    L = cl.layout
    for group in ("ctrl.omega", "ctrl.Psi", "ctrl.Ups", "ctrl.W_V", "ctrl.W_h", "ctrl.W_gamma", "ctrl.W_alpha",
                  "ctrl.W_Q", "ctrl.filt", "ctrl.integral"):  # fmt: skip
        traj = res[group]
        moved = np.max(np.abs(traj - traj[0]), axis=0)
        assert np.all(moved > 0), (group, moved)
    # and each estimate changes the commands: perturb it in a state reached mid-run and compare the signals
    loop = ReadableClosedLoop(cl)
    x_mid = res.states[res.t.size // 2]
    t = 1.0  # sigma(1) is small enough for the robust terms to respond
    aux0 = np.array(list(loop.signals(t, x_mid)[1].values()))
    cmds = [SIG[n] for n in ("Phi_cmd", "de_cmd", "gamma_cmd", "alpha_cmd", "Q_cmd")]
    rates = [SIG[n] for n in ("gamma_c_dot", "alpha_c_dot", "Q_c_dot")]
    for group in ("ctrl.omega", "ctrl.Psi", "ctrl.Ups", "ctrl.W"):
        for j in range(L.slice(group).start, L.slice(group).stop):
            x = x_mid.copy()
            x[j] += 0.01 if group != "ctrl.Ups" else 10.0
            aux = np.array(list(loop.signals(t, x)[1].values()))
            watch = rates if group == "ctrl.Ups" else cmds  # Upsilon^ acts through the filter rates
            assert np.any(aux[watch] != aux0[watch]), (group, j)


def test_bumpless_and_as_printed_starts():
    cl = build("paper-v1", flying_config())
    res = run(cl)
    x0 = res.states[0]
    for cmd, state in (("gamma_cmd", "gamma"), ("alpha_cmd", "alpha"), ("Q_cmd", "Q")):
        assert res[cmd][0] == pytest.approx(x0[cl.layout.names.index(state)], abs=1e-15)
    printed = simulate("paper-v1", "pca", horizon=0.01)
    for cmd, filt in (("gamma_cmd", "gamma_c"), ("alpha_cmd", "alpha_c"), ("Q_cmd", "Q_c")):
        assert printed[filt][0] == pytest.approx(printed[cmd][0], rel=1e-12, abs=1e-15)
    # starting the filters at their commands puts Q_c(0) outside the Q box (docs/reproduction.md)
    assert printed["Q_c"][0] > 2.0 * DEG or printed["Q_c"][0] < -1.5 * DEG


def test_fig7_cases_set_the_initial_nussbaum_arguments():
    for sid, w in (("paper-case1-v1", -0.05), ("paper-case2-v1", 0.05)):
        res = simulate(sid, "pca", horizon=0.01)
        assert np.all(res["ctrl.omega"][0] == w)


def test_reverse_faults_and_saturation_reach_the_plant():
    res = simulate("paper-v1", "cub", horizon=0.5, record_every=1)
    # CUB commands the nominal directions; the reversed, saturated actuators apply -cmd clipped
    Phi = np.clip(-res["Phi_cmd"], 0.05, 1.2)
    de = np.clip(-res["de_cmd"], -20 * DEG, 20 * DEG)
    np.testing.assert_allclose(res["Phi"], Phi)
    np.testing.assert_allclose(res["de"], de)


def test_nominal_signs_come_from_the_unfaulted_model():
    cl = build("paper-v1", "cub")
    assert cl.resolved.signs.tolist() == [1.0, 1.0, 1.0, -1.0]


# ---- bad input fails before simulating ------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        (lambda s: s.with_simulation(dt_s=0.0), r"simulation\.dt_s = 0\.0 is out of range: accepted \(0, 0\.1\]"),
        (lambda s: s.with_simulation(horizon_s=-1.0), r"simulation\.horizon_s = -1\.0 is out of range"),
        (lambda s: s.replace(uncertainty=Uncertainty(seed=-2)), r"uncertainty\.seed = -2"),
        (lambda s: s.replace(faults=Faults(t_s=-1.0)), r"faults\.t_s = -1\.0"),
        (lambda s: s.replace(model="linear"), r"scenario\.model = 'linear'"),
    ],
)
def test_bad_scenarios_are_rejected(change, pattern):
    with pytest.raises(InputError, match=pattern):
        change(scenario("paper-v1"))


def test_initial_state_outside_the_box_is_rejected():
    from hfvlab.scenarios import InitialCondition, StateBox

    with pytest.raises(InputError, match=r"initial\.V_ft_s = 7500 is outside the constraint box"):
        scenario("paper-v1").replace(initial=InitialCondition(V_ft_s=7500.0))
    tight = StateBox((7600, 8800), (84500, 91500), (-0.05, 0.3), (2.0, 2.2), (-1.5, 2.0))
    with pytest.raises(InputError, match=r"initial state outside the constraint box: alpha_deg = 1\.933.*trim_h_ft"):
        build(scenario("paper-v1").replace(constraints=tight), "pca")


def test_bumpless_start_needs_a_nonzero_nussbaum_gain():
    cfg = preset("pca").with_options(start="bumpless", omega0=(0.05, 0.0, 0.05, 0.05))
    with pytest.raises(InputError, match="bumpless.*nonzero"):
        build("paper-v1", cfg)


def test_a_result_prints_as_one_line():
    from hfvlab.sim.simulate import simulate

    res = simulate("paper-v1", "pca", horizon=0.3)
    text = repr(res)
    assert "\n" not in text and len(text) < 200 and "CONSTRAINT_VIOLATED" in text and "paper-v1" in text
    assert str(res) == text


def test_what_simulate_writes_loads_back_with_its_units(tmp_path):
    """`hfvlab simulate --out` folders load with SimulationResult.load, and the Parquet file carries the units."""
    import json

    import pyarrow.parquet as pq

    from hfvlab.cli import main
    from hfvlab.sim.result import SimulationResult
    from hfvlab.sim.simulate import simulate

    out = tmp_path / "run"
    assert main(["simulate", "paper-repro-v1", "--controller", "pca-search", "--horizon", "2", "--out", str(out)]) == 0
    back = SimulationResult.load(out)
    ref = simulate("paper-repro-v1", "pca-search", horizon=2.0)
    assert back.status == ref.status and np.array_equal(back.t, ref.t)
    assert np.array_equal(back.states, ref.states) and np.array_equal(back.signals, ref.signals, equal_nan=True)
    assert back.metrics == ref.metrics and back.layout.names == ref.layout.names
    units = json.loads(pq.read_schema(out / "timeseries.parquet").metadata[b"hfvlab.units"])
    assert (
        units["t"] == "s"
        and units["V"] == "ft/s"
        and units["alpha"] == "rad"
        and units["margin.Q.lower"] == "box width"
    )
    assert not list(out.glob(".*tmp*"))  # written through temporary names, none left behind


@pytest.mark.parametrize("fmt", ["csv", "mat"])
def test_csv_and_mat_keep_the_units_and_the_values(tmp_path, fmt):
    import pandas as pd
    from scipy.io import loadmat

    from hfvlab.cli import main
    from hfvlab.sim.simulate import simulate

    out = tmp_path / fmt
    assert (
        main(["simulate", "paper-v1", "--controller", "pca", "--horizon", "0.3", "--format", fmt, "--out", str(out)])
        == 0
    )
    ref = simulate("paper-v1", "pca", horizon=0.3)
    units = json.loads((out / "metrics.json").read_text())["units"]
    assert units["V"] == "ft/s" and units["alpha"] == "rad"
    if fmt == "csv":
        df = pd.read_csv(out / "timeseries.csv")
        assert "V" in df.columns and "alpha" in df.columns  # by name; the units in metrics.json
        assert np.array_equal(df["alpha"].to_numpy(), ref["alpha"], equal_nan=True)  # 17 digits: the same doubles
    else:
        m = loadmat(out / "timeseries.mat", simplify_cells=True)
        assert sorted(k for k in m if not k.startswith("__")) == ["names", "run", "units"]  # one struct of columns
        assert m["units"]["V"] == "ft/s" and m["names"]["margin_Q_lower"] == "margin.Q.lower"
        raw = loadmat(out / "timeseries.mat")["run"][0, 0]["alpha"]
        assert raw.shape == (ref.t.size, 1)  # a column vector, as MATLAB keeps time series
        assert np.array_equal(raw.ravel(), ref["alpha"], equal_nan=True)
    # and the folder reads back: every state and signal the same doubles, the same status and metrics
    from hfvlab.sim.result import SimulationResult

    back = SimulationResult.load(out)
    assert np.array_equal(back.t, ref.t) and np.array_equal(back.states, ref.states, equal_nan=True)
    assert np.array_equal(back.signals, ref.signals, equal_nan=True) and back.status == ref.status
    assert main(["plot", str(out), "--out", str(tmp_path / "fig")]) == 0


def test_summary_is_the_text_the_command_line_prints(tmp_path, capsys):
    from hfvlab.cli import main
    from hfvlab.sim.result import SimulationResult

    assert main(["simulate", "paper-v1", "--controller", "pca", "--horizon", "0.3", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.strip()
    res = SimulationResult.load(tmp_path)
    text = res.summary(tmp_path)
    assert text.split("wall")[1] == printed.split("wall")[1]  # the same lines (the wall time is the run's own)
    assert "failure: Q left its constraint box" in text and res.record()["status"] == "CONSTRAINT_VIOLATED"


def test_plot_draws_a_saved_run(tmp_path, capsys):
    from hfvlab.cli import main

    run = tmp_path / "run"
    assert main(["simulate", "paper-repro-v1", "--controller", "pca-search", "--horizon", "2", "--out", str(run)]) == 0
    kinds = ("tracking", "states", "adaptive", "inputs", "failures")
    assert main(["plot", str(run), "--what", *kinds, "--out", str(tmp_path / "fig")]) == 0
    for what in kinds:
        assert (tmp_path / "fig" / f"plot_{what}.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "nothing-here")]) == 2
    assert "no timeseries.parquet" in capsys.readouterr().err
    pi = tmp_path / "pi"
    plugin = f"{Path(__file__).parent.parent / 'examples' / 'pi_baseline.py'}:PIBaseline"
    assert main(["simulate", "paper-nominal-v1", "--controller", plugin, "--horizon", "1", "--out", str(pi)]) == 0
    capsys.readouterr()
    assert main(["plot", str(pi), "--what", "adaptive", "--out", str(tmp_path / "fig2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no omega_i, N_i or estimates" in err and not (tmp_path / "fig2").exists()


def test_every_accepted_step_meets_its_error_tolerance():
    # pca-guarded on the paper's case: the velocity loop's robust term makes the step stability-limited after
    # 200 s, and thousands of steps are rejected. Every accepted step's error estimate is within its tolerance (an
    # estimate in tolerances at most 1), and the largest comes close to it (the step is not chosen timidly).
    res = simulate("paper-repro-v1", "pca-guarded", method="dopri5", tolerance=1e-6)
    ig = res.meta["integration"]
    assert ig["rejected"] > 1000, ig
    assert 0.5 < ig["largest_error"] <= 1.0, ig
    fixed = simulate("paper-repro-v1", "pca-guarded", method="rk4", horizon=1.0)
    assert fixed.meta["integration"]["largest_error"] == 0.0
