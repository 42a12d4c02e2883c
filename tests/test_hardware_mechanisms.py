"""Two mechanisms of the family for what a real vehicle adds (beyond the paper): the bumpless input start and the
barrier cap. Each against its identity, and each frozen in an ablation on the case they are for: paper-repro-v1
behind a 40 ms input delay, 10 ms of measurement delay and 30 rad/s actuators (zeta 0.7), with and without the
robustness study's unit sensor noise, flown by examples/hardware_known.toml (told the directions)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import scenario_with
from hfvlab.control.blocks.barrier import beta
from hfvlab.control.presets import preset, resolve_controller
from hfvlab.errors import InputError
from hfvlab.scenarios.registry import scenario
from hfvlab.sim.setup import build, pre_commands
from hfvlab.sim.simulate import simulate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hardware_known.toml"
HARDWARE = {"actuators.delay_s": 0.040, "sensors.delay_s": 0.010, "actuators.order": 2,
            "actuators.omega_rad_s": [30.0, 30.0], "actuators.zeta": [0.7, 0.7]}  # fmt: skip
NOISE = {"sensors.noise": [1.0, 1.0, 0.01, 0.01, 0.01], "sensors.bandwidth_hz": 20.0, "sensors.seed": 1}
FLY = {"method": "dopri5", "tolerance": 1e-6}  # the robustness study's integration


def _case(noise: bool, horizon: float):
    sc = scenario_with(scenario("paper-repro-v1"), {**HARDWARE, **(NOISE if noise else {})})
    return sc.with_simulation(horizon_s=horizon)


@pytest.mark.parametrize("name", ["pca-guarded", "pca-known", "pca-repro"])
@pytest.mark.parametrize("sid", ["paper-repro-v1", "paper-nominal-v1"])
def test_the_bumpless_input_start_sends_the_commands_flown_before_the_run_first(name, sid):
    """Phi_cmd(0) and delta_e,cmd(0) are the commands that gave the trim (reversed where a fault acts from t = 0),
    whatever the controller's assumed directions; the filters and the other integrals start as with 'bumpless'."""
    sc = scenario(sid).with_simulation(horizon_s=1e-3)
    cfg = preset(name).with_options(start="bumpless_inputs")
    cl = build(sc, cfg)
    res = simulate(sc, cfg, method="rk4", dt=1e-3)
    Phi_pre, de_pre = pre_commands(sc, cl.trim)
    assert res["Phi_cmd"][0] == pytest.approx(Phi_pre, rel=1e-12, abs=1e-15)
    assert res["de_cmd"][0] == pytest.approx(de_pre, rel=1e-12, abs=1e-15)
    plain = build(sc, preset(name))
    L = cl.layout
    differ = [n for n, a, b in zip(L.names, cl.x0, plain.x0, strict=True) if a != b]
    assert set(differ) <= {"int_V", "int_Q"} and "int_Q" in differ


def test_the_bumpless_input_start_is_refused_where_it_cannot_set_the_commands():
    sc = scenario("paper-repro-v1").with_simulation(horizon_s=0.01)
    base = preset("pca-known").with_options(start="bumpless_inputs")
    with pytest.raises(InputError, match="integral = true"):
        build(sc, base.with_options(integral=False))
    with pytest.raises(InputError, match="gains.V.l, gains.Q.l > 0"):
        build(sc, base.with_options(gains=replace(base.gains, Q=replace(base.gains.Q, l=0.0))))


def test_the_barrier_cap_bounds_beta_and_changes_nothing_below_it():
    from hfvlab.control.family import CP, _barrier_weight
    from hfvlab.control.resolved import pack_parameters

    sc = scenario("paper-repro-v1").with_simulation(horizon_s=0.01)
    for cap in (None, 100.0):
        cl = build(sc, preset("pca-known").with_options(barrier_cap=cap))
        cp = pack_parameters(cl.resolved)
        lo, hi = cp[CP.lo + 3], cp[CP.hi + 3]  # the alpha box
        w = hi - lo
        for x in (lo + 0.5 * w, lo + 0.02 * w, lo + 1e-4 * w, lo, lo - 0.1 * w):
            b = beta(x, lo, hi)
            assert _barrier_weight(cp, 3, x) == (b if cap is None else min(b, cap))
        assert math.isinf(_barrier_weight(cp, 3, hi)) is (cap is None)


def test_each_mechanism_is_needed_on_the_hardware_it_is_for():
    """The example told the directions flies the delays and the actuators; without the bumpless input start (its
    gains kept) the elevator's first command is the law's zero-error one, not the trim, and Q leaves its box at
    0.21 s; with pca-known's own pitch gains it leaves at 0.17 s. With unit noise the example flies on; without the
    cap the barrier weight of a noisy alpha at its bound is infinite and the state goes non-finite (41 s)."""
    told = resolve_controller(str(EXAMPLE))
    assert told.start == "bumpless_inputs" and told.barrier_cap == 100.0 and told.nussbaum == "none"
    short = _case(noise=False, horizon=5.0)
    assert simulate(short, told, **FLY).ok
    no_start = simulate(short, told.with_options(start="bumpless"), **FLY)
    assert not no_start.ok and no_start.failure.channel == "Q" and no_start.t_end_s < 0.3
    own = told.with_options(gains=preset("pca-known").gains)
    fast = simulate(short, own, **FLY)
    assert not fast.ok and fast.failure.channel == "Q" and fast.t_end_s < 0.3
    noisy = _case(noise=True, horizon=50.0)
    capped = simulate(noisy, told, **FLY)
    assert capped.ok and capped.first_violation is None
    uncapped = simulate(noisy, told.with_options(barrier_cap=None), **FLY)
    assert uncapped.status.name == "NONFINITE" and 30.0 < uncapped.t_end_s < 50.0
    assert np.all(np.isfinite(capped["de_cmd"]))
