"""The back-calculation anti-windup behind the command limit (``anti_windup_s``, beyond the paper): its identity in
the law, the refusals, and the ablation on the failure it is for - a commanded angle of attack held at its clip while
the flight-path channel's integral winds up, then released into a swing out of the alpha box (docs/controllers.md,
"The anti-windup")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import load_plan
from hfvlab.control.config import load_controller_config
from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.sim.layout import SIGNALS_SIZE
from hfvlab.sim.simulate import prepare, simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# draw 157 of heldout-engaged-v2 (both actuators as built, the throttle reversed): feasible for a perfect tracker;
# pca-guarded-v3 (the third setting, without the anti-windup) holds alpha_cmd at its clip 1.0048 deg from about 40 s and leaves the alpha box at 95.9 s
WINDUP_DRAW = (EXAMPLES / "heldout_engaged_v2.toml", 157)


def _draw():
    plan, i = WINDUP_DRAW
    return load_plan(plan).sample(i).scenario


@pytest.fixture(scope="module")
def flights():
    sc = _draw()
    return simulate(sc, preset("pca-guarded-v3")), simulate(sc, load_controller_config(EXAMPLES / "anti_windup.toml"))


def _excess(res) -> np.ndarray:
    """The unclipped alpha command N_2 alpha_d less the clipped one [rad] (0 while the command is inside its clip)."""
    return res["N2"] * res["alpha_d"] - res["alpha_cmd"]


def test_the_example_is_pca_guarded_with_the_anti_windup_alone():
    unwound = load_controller_config(EXAMPLES / "anti_windup.toml")
    assert unwound.anti_windup_s == 1.0
    assert unwound.with_options(anti_windup_s=None, name="pca-guarded-v3",
                                description=preset("pca-guarded-v3").description) == preset("pca-guarded-v3")  # fmt: skip


def test_without_it_the_clipped_alpha_command_winds_up_and_the_release_leaves_the_box(flights):
    guarded, _ = flights
    assert guarded.status != 0 and guarded.failure.channel == "alpha"
    assert 90.0 < guarded.t_end_s < 100.0
    t, ex = guarded.t, _excess(guarded)
    held = (t > 40.0) & (t < 85.0)
    assert np.degrees(guarded["alpha_cmd"][held]).min() == pytest.approx(1.0048, abs=1e-9)  # the clip: 1 + 0.004 * 1.2
    assert np.degrees(np.abs(ex)).max() > 1.0  # the unclipped command a degree and more past its clip


def test_with_it_the_unclipped_command_stays_at_its_clip_and_the_draw_is_flown(flights):
    guarded, unwound = flights
    assert unwound.ok and unwound.t_end_s == pytest.approx(400.0)
    assert np.degrees(np.abs(_excess(unwound))).max() < 0.1
    # the same law until the command first clips: identical to the last digit before it
    first = int(np.argmax(np.abs(_excess(guarded)) > 0.0))
    assert first > 0
    np.testing.assert_array_equal(unwound.states[:first], guarded.states[:first])


@pytest.mark.parametrize("tt", [0.5, 2.0])
def test_the_integral_rate_gains_the_excess_over_l_tt_and_nothing_else_changes(flights, tt):
    """At one recorded state with alpha_cmd clipped: I_gamma' with the anti-windup less I_gamma' without it is
    (N_2 alpha_d - alpha_cmd) / N_2 / (l_gamma T_t); every other component of the right-hand side is the same."""
    guarded, _ = flights
    sc = _draw()
    ex = _excess(guarded)
    k = int(np.flatnonzero((guarded.t > 60.0) & (np.abs(ex) > 0.0))[0])
    t, x = float(guarded.t[k]), np.asarray(guarded.states[k], dtype=float)
    base = preset("pca-guarded-v3")
    off, on = prepare(sc, base), prepare(sc, base.with_options(anti_windup_s=tt))
    out = []
    for cl in (off, on):
        xdot, sig = np.empty(x.size), np.empty(SIGNALS_SIZE)
        cl.rhs(t, x, cl.model, xdot, sig)
        out.append(xdot)
    names = list(off.layout.names)
    j = names.index("int_gamma")
    expected = ex[k] / guarded["N2"][k] / (base.gains.gamma.l * tt)
    assert abs(expected) > 0.0
    assert out[1][j] - out[0][j] == pytest.approx(expected, rel=1e-9)
    others = np.arange(x.size) != j
    np.testing.assert_array_equal(out[1][others], out[0][others])


@pytest.mark.parametrize("value", [0.0, -1.0, 1e4, float("nan")])
def test_an_anti_windup_time_out_of_range_is_refused_in_one_line(value):
    with pytest.raises(InputError, match=r"anti_windup_s = .* accepted \(0, 1000\] s"):
        preset("pca-guarded-v3").with_options(anti_windup_s=value)


def test_the_anti_windup_needs_the_command_limit_and_the_integral():
    with pytest.raises(InputError, match="anti_windup_s .*needs command_margin"):
        preset("pca-repro").with_options(anti_windup_s=1.0)
    with pytest.raises(InputError, match="anti_windup_s .*integral = true"):
        preset("pca-guarded-v3").with_options(anti_windup_s=1.0, integral=False)
