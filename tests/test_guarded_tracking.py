"""examples/guarded_tracking.toml (pca-guarded with the feed-forward, the altitude observer and a 3 % alpha command
margin; docs/controllers.md, "Tracking with the guarded gains"): what each of its changes does, each taken out."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import load_plan
from hfvlab.control.config import load_controller_config
from hfvlab.control.presets import preset
from hfvlab.sim.simulate import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# directions-v1 sample 12: no uncertainty, no fault, every omega_i(0) = -0.05 (Fig. 7 Case 1): the fed-forward climb
# takes alpha to its bound while the sign search turns the flight-path channel
CASE_1 = ("directions-v1", 12)


def _example():
    return load_controller_config(EXAMPLES / "guarded_tracking.toml")


def test_the_example_is_pca_guarded_with_three_changes():
    ex, g = _example(), preset("pca-guarded")
    assert ex.feedforward and ex.observer_bandwidth == 2.0 and ex.command_margin == (0.004, 0.03, 0.004)
    back = ex.with_options(feedforward=False, observer_bandwidth=None, command_margin=g.command_margin, name=g.name,
                           description=g.description)  # fmt: skip
    assert back == g


@pytest.fixture(scope="module")
def paper_case():
    return simulate("paper-repro-v1", _example()), simulate("paper-repro-v1", preset("pca-guarded"))


def test_the_feed_forward_and_the_observer_take_the_paper_case_error_down_thirtyfold(paper_case):
    tracked, guarded = paper_case
    assert tracked.ok and guarded.ok
    iae, iae_g = tracked.metrics["IAE_h"], guarded.metrics["IAE_h"]
    assert iae < iae_g / 30.0  # 422 against 15 499 ft s
    t, e = tracked.t, tracked["e_h"]
    tail, tail_g = (np.sqrt(np.mean(r["e_h"][r.t >= 350.0] ** 2)) for r in paper_case)
    assert tail < tail_g / 10.0  # 0.84 against 11.2 ft over [350, 400] s
    assert np.abs(e[t >= 150.0][t[t >= 150.0] < 200.0]).max() < 0.1  # settled before the disturbances


@pytest.mark.parametrize("alpha_margin, flies", [(0.03, True), (0.004, False)])
def test_the_alpha_margin_keeps_the_fed_forward_climb_inside_the_box_in_fig7_case_1(alpha_margin, flies):
    plan, i = CASE_1
    sc = load_plan(plan).sample(i).scenario
    cfg = _example().with_options(command_margin=(0.004, alpha_margin, 0.004))
    res = simulate(sc, cfg)
    if flies:
        assert res.ok and res.t_end_s == pytest.approx(400.0)
    else:
        assert res.failure.channel == "alpha" and 4.0 < res.t_end_s < 6.0
