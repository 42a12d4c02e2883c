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
