"""The engaged gains (``engage_after_s``, ``engaged_kappa``, ``engaged_l``; beyond the paper): the blend against its
closed form, the integral terms held continuous (in the compiled loop, against the stated identity), a flip's
rescaling keeping the flipped channel's command, and the ablation on the paper's case."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hfvlab.control.family import (
    CP,
    CS,
    MAX_FUZZY_INPUTS,
    PARAMS,
    SEARCH_MEMORY,
    SG,
    SIGNALS,
    _engagement,
    family_law,
    sign_search,
    state_size,
)
from hfvlab.control.presets import preset, resolve_controller
from hfvlab.errors import InputError
from hfvlab.sim.result import SimulationResult
from hfvlab.sim.simulate import prepare, simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "engaged_gains.toml"


def _smoothstep(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def test_the_blend_is_a_smoothstep_from_T_to_2T_after_the_last_flip() -> None:
    cp = np.zeros(PARAMS.size)
    cp[CP.engage_after_s] = 2.0
    x = np.zeros(state_size(1))
    for t in (0.5, 2.0, 2.7, 3.0, 3.9, 4.0, 9.0):
        s, s_dot = _engagement(cp, t, x, 0)
        assert s == pytest.approx(_smoothstep((t - 2.0) / 2.0), abs=1e-15)
        u = (t - 2.0) / 2.0
        assert s_dot == pytest.approx(6.0 * u * (1.0 - u) / 2.0 if 0.0 < u < 1.0 else 0.0, abs=1e-15)
    x[CS.flips + 2], x[CS.flip_time + 2] = 1.0, 4.0  # alpha's search flipped at 4 s: the blend restarts from it
    x[CS.flips + 0], x[CS.flip_time + 0] = 1.0, 1.0
    assert _engagement(cp, 7.0, x, 0)[0] == pytest.approx(_smoothstep(0.5))
    assert _engagement(cp, 5.9, x, 0) == (0.0, 0.0)
    cp[CP.engage_after_s] = 0.0  # off
    assert _engagement(cp, 100.0, x, 0) == (0.0, 0.0)


@pytest.fixture(scope="module")
def engaged_flight():
    return simulate("paper-repro-v1", EXAMPLE, method="auto", record_every=1)


@pytest.mark.slow
def test_the_integral_term_moves_only_by_l_times_the_error_while_the_gains_blend(engaged_flight) -> None:
    # (l I)' = l x~ through the blend (I' = x~ - (l'/l) I): the altitude channel's l grows 39-fold, 0.0051 -> 0.2,
    # and the term l I, which holds what the observer does not, must not jump with it
    run = engaged_flight
    df = run.to_pandas()
    cfg = resolve_controller(str(EXAMPLE))
    flip = max(df[f"flip_time{i}"].values[-1] for i in range(1, 5))
    T = cfg.engage_after_s
    t = df.t.values
    s = np.array([_smoothstep((tk - flip - T) / T) for tk in t])
    l_eff = cfg.gains.h.l + s * (cfg.engaged_l[1] - cfg.gains.h.l)
    term = l_eff * df.int_h.values
    w = (t > flip + T - 0.5) & (t < flip + 2 * T + 0.5)
    increment = np.diff(term[w])
    predicted = 0.5 * (l_eff[w][1:] * df.e_h.values[w][1:] + l_eff[w][:-1] * df.e_h.values[w][:-1]) * np.diff(t[w])
    assert np.max(np.abs(increment - predicted)) < 1e-3 * np.max(np.abs(term[w]))
    # the naive blend (l I with I = int x~) would step the term by (0.2 / 0.0051 - 1) of its value
    naive = (cfg.engaged_l[1] / cfg.gains.h.l - 1.0) * abs(term[w][0])
    assert abs(term[w][-1] - term[w][0]) < 0.1 * naive


def test_a_flip_after_engagement_keeps_the_flipped_channels_command_and_the_integral_terms() -> None:
    cl = prepare("paper-repro-v1", EXAMPLE, method="auto")
    cp, co = cl.model.cp, cl.layout.ctrl_offset
    x = cl.x0.copy()
    x[co + CS.integral : co + CS.integral + 5] += np.random.default_rng(3).normal(0.0, 0.3, 5)
    e = -2e-3  # gamma~ = gamma - gamma_c [rad], far above gamma's threshold (0.097 deg at 30 s)
    x[co + CS.filt] -= e
    t = 30.0  # 30 s after t = 0 with no flip: engage_after_s 5 -> fully engaged
    mem = np.zeros((4, SEARCH_MEMORY))
    mem[1] = (t - 0.02, 0.5 * e, t - 0.04, 0.2 * e, t - 0.06, 0.1 * e, 3.0)  # gamma~ growing faster and faster
    assert _engagement(cp, t, x, co)[0] == 1.0
    ref = np.array([x[cl.layout.ref_V][0], 0.0, 0.0, x[cl.layout.ref_h][0], 0.0, 0.0])

    def alpha_cmd(xs: np.ndarray) -> float:
        sig = np.zeros(SIGNALS.size)
        fin, phi = np.zeros(MAX_FUZZY_INPUTS), np.zeros(cl.resolved.n_rules)
        family_law(t, xs, np.zeros_like(xs), co, ref, cp, cl.resolved.rules, sig, 0, fin, phi)
        return float(sig[SG.cmd + 1])

    before = alpha_cmd(x)
    after_x = x.copy()
    assert sign_search(t, after_x, after_x, co, ref[0], cp, mem)
    assert after_x[co + CS.flips + 1] == 1.0 and after_x[co + CS.flips + 0] == 0.0
    assert _engagement(cp, t, after_x, co)[0] == 0.0  # back to the searching gains
    assert alpha_cmd(after_x) == pytest.approx(before, rel=1e-12)  # kept through gamma's flip (its feedback reversed)
    g, engaged_l = cl.resolved.config.gains, cl.resolved.config.engaged_l
    for k, ch in enumerate(("V", "h", "gamma", "alpha", "Q")):
        if k == 2:
            continue  # the flipped channel's integral takes what keeps its command (tested above)
        lo = g[ch].l
        assert lo * after_x[co + CS.integral + k] == pytest.approx(engaged_l[k] * x[co + CS.integral + k], rel=1e-12)


@pytest.mark.slow
def test_engaging_the_damped_cascade_takes_the_altitude_residual_to_a_tenth(engaged_flight) -> None:
    run, base = engaged_flight, simulate("paper-repro-v1", "pca-track", method="auto")
    assert run.ok and base.ok

    def tail(r: SimulationResult) -> float:
        df = r.to_pandas()
        return float(np.sqrt(np.mean(df.e_h.values[df.t.values >= 350.0] ** 2)))

    # pca-track: IAE_h 133.2, tail 0.259 ft; engaged: 35.15, 0.028 ft (docs/controllers.md)
    assert run.metrics["IAE_h"] < 0.3 * base.metrics["IAE_h"] and run.metrics["IAE_h"] <= 36.4
    assert tail(run) < 0.15 * tail(base) and tail(run) <= 0.1
    assert abs(run.metrics["IAE_V"] - base.metrics["IAE_V"]) < 0.05  # the velocity gains are pca-track's


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"engage_after_s": 5.0}, "engage_after_s, engaged_kappa and engaged_l are one option"),
        ({"engaged_kappa": (1.0,) * 5}, "engage_after_s, engaged_kappa and engaged_l are one option"),
        ({"engage_after_s": 0.0, "engaged_kappa": (1.0,) * 5, "engaged_l": (1.0,) * 5}, r"engage_after_s = 0.0 is out of range: accepted \(0, 1000\] s"),
        ({"engage_after_s": 5.0, "engaged_kappa": (1.0,) * 4, "engaged_l": (1.0,) * 5}, "engaged_kappa"),
        ({"engage_after_s": 5.0, "engaged_kappa": (1.0,) * 5, "engaged_l": (-1.0,) * 5}, "engaged_l"),
    ],
)  # fmt: skip
def test_the_engaged_gains_are_checked_with_one_line_naming_the_field(changes: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        preset("pca-track").with_options(**changes)


def test_an_integral_gain_engaged_from_zero_is_refused() -> None:
    cfg = preset("pca-track").with_gains(V={"l": 0.0})
    with pytest.raises(InputError, match=r"engaged_l\[V\] > 0 needs gains.V.l > 0"):
        cfg.with_options(engage_after_s=5.0, engaged_kappa=(1.0,) * 5, engaged_l=(1.0,) * 5)
    assert math.isfinite(cfg.with_options(engage_after_s=5.0, engaged_kappa=(1.0,) * 5,
                                          engaged_l=(0.0, 1.0, 1.0, 1.0, 1.0)).engage_after_s)  # fmt: skip


@pytest.mark.parametrize("plan, names", [
    ("heldout_engaged.toml", ["pca-engaged-example", "pca-track", "pca-guarded"]),
    ("heldout_engaged_v2.toml", ["pca-engaged-example", "engaged-k45", "engaged-k30", "pca-track", "pca-guarded"]),
])  # fmt: skip
def test_the_held_out_sets_are_mc_directions_v1s_recipe_with_seeds_used_nowhere_else(plan: str, names: list) -> None:
    from hfvlab.campaigns.builtin import BUILTIN_PLANS
    from hfvlab.campaigns.plan import load_plan

    held = load_plan(EXAMPLE.parent / plan)
    recipe = load_plan("mc-directions-v1")
    a, b = held.resolved_mapping(), recipe.resolved_mapping()
    for key in ("samples", "signs", "uncertainty", "scenario", "feasibility", "horizon_s", "method", "tolerance"):
        assert a[key] == b[key], key
    assert [c.name for c in held.controllers] == names
    others = {"heldout_engaged.toml", "heldout_engaged_v2.toml"} - {plan}
    seeds = {load_plan(pid).root_seed for pid in BUILTIN_PLANS} | {load_plan(EXAMPLE.parent / o).root_seed for o in others}
    assert held.root_seed not in seeds
    assert held.sample(0).uncertainty_seed != recipe.sample(0).uncertainty_seed
