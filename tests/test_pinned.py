"""Behaviours pinned directly, each against an independent statement of it (a mutation of the code must fail here,
not only in a downstream golden test): each sample's uncertainty seed, the trim's residual at its stated tolerance,
and a campaign store's duplicate rows on load."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.campaigns.store import CampaignStore
from hfvlab.plant import load_parameters
from hfvlab.plant.trim import trim


def _seed(root: int, i: int) -> int:
    """The documented recipe (docs/campaigns.md): the first 32-bit word of SeedSequence(root, spawn_key=(i,))."""
    return int(np.random.SeedSequence(root, spawn_key=(i,)).generate_state(1, dtype=np.uint32)[0])


@pytest.mark.parametrize("root", [0, 7, 2**40 + 3])
def test_each_sample_seed_is_the_documented_draw_of_its_index(root):
    plan = CampaignPlan.from_mapping({"id": "seeds", "scenario": "paper-repro-v1", "controllers": ["pca-repro-v1"],
                                      "samples": 12, "root_seed": root, "signs": {"mode": "faults"},
                                      "uncertainty": {"distribution": "uniform", "bound": 0.1}})  # fmt: skip
    assert [plan.sample(i).uncertainty_seed for i in range(12)] == [_seed(root, i) for i in range(12)]
    # and not of the pattern's or the variant's index: sample 4 (pattern 0 again) has its own draw
    assert plan.sample(4).uncertainty_seed != plan.sample(0).uncertainty_seed


def test_the_seed_recipe_itself_is_pinned():
    # two values of the recipe, written out: a change of numpy's SeedSequence would change every Monte Carlo draw
    assert [_seed(7, 0), _seed(7, 1)] == [1201125462, 3618983171]


@pytest.mark.parametrize(("name", "V", "h"), [("rigid", 7700.0, 88000.0), ("flexible", 7700.0, 88000.0),
                                              ("flexible", 8700.0, 91000.0)])  # fmt: skip
def test_the_trim_meets_its_stated_tolerance_and_an_independent_solve(name, V, h):
    from scipy.optimize import least_squares

    from hfvlab.plant.dynamics import derivatives
    from hfvlab.plant.flat import pack_parameters

    params = load_parameters(name)
    r = trim(params, V, h)
    assert r.residual < 1e-12  # the stated tolerance of the Newton solve (trim.solve_inputs: tol = 1e-12)
    p = pack_parameters(params)
    x0 = np.asarray(r.x, dtype=float).copy()
    u0 = np.asarray(r.u, dtype=float).copy()  # (Phi, delta_e)

    def res(z):  # the unknowns alpha, Phi, delta_e and the bending modes at rest; every derivative but h' vanishes
        x = x0.copy()
        x[3] = z[0]
        x[5:] = z[3:]
        return np.delete(derivatives(0.0, x, z[1:3], p), 1)

    # an independent solve: SciPy's least squares from a start 10 % off
    start = np.concatenate([[x0[3] * 1.1, u0[0] * 0.9, u0[1] * 1.1], x0[5:]])
    sol = least_squares(res, start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.max(np.abs(res(sol.x))) < 1e-9
    assert sol.x[0] == pytest.approx(r.alpha_rad, rel=1e-8)
    assert sol.x[1] == pytest.approx(r.Phi, rel=1e-8)
    assert sol.x[2] == pytest.approx(r.de_rad, rel=1e-8)


def test_duplicate_rows_on_load_keep_the_last_written(tmp_path):
    plan = CampaignPlan.from_mapping({"id": "dups", "scenario": "paper-repro-v1", "controllers": ["pca-repro-v1"],
                                      "samples": 2})  # fmt: skip
    store = CampaignStore(tmp_path / "c")
    store.open_for(plan)
    row = {"campaign": "dups", "sample": 0, "controller": "pca-repro-v1", "controller_index": 0, "IAE_h": 1.0}
    store.write_part(0, [row, {**row, "sample": 1, "IAE_h": 5.0}])
    store.write_part(1, [{**row, "IAE_h": 2.0}])  # the same key again, written later (a resumed chunk)
    df = store.load()
    assert len(df) == 2 and df[["sample", "controller"]].duplicated().sum() == 0
    assert df.set_index("sample")["IAE_h"].to_dict() == {0: 2.0, 1: 5.0}
    assert isinstance(df, pd.DataFrame)
