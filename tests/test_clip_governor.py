"""The clip carried up to the reference (``governor_clip_deg``, beyond the paper; docs/controllers.md, "The clip carried
up to the reference"): its factor in the law, the refusals, and the ablation on the failure it is for - alpha's command
held at its clip while the fed-forward climb runs ahead, then gamma out of its box (examples/guarded_tracking.toml
loses the draw, examples/guarded_tracking_clip.toml flies it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import load_plan
from hfvlab.control.config import load_controller_config
from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.sim.layout import SIGNAL_NAMES, SIGNALS_SIZE
from hfvlab.sim.simulate import prepare, simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# mc-directions-v1 draw 28 (throttle and elevator as built): no perfect tracker flies it, pca-known-unwound does;
# pca-guarded-track holds alpha_cmd at its clip 2.164 deg from about 3 s to 16 s while the fed-forward climb runs ahead,
# and gamma leaves its box at 17.7 s as the speed comes up (tuning data of the clip's two values)
CLIP_DRAW = ("mc-directions-v1", 28)


def _draw():
    plan, i = CLIP_DRAW
    return load_plan(plan).sample(i).scenario


def _examples():
    return (load_controller_config(EXAMPLES / "guarded_tracking.toml"),
            load_controller_config(EXAMPLES / "guarded_tracking_clip.toml"))  # fmt: skip


@pytest.fixture(scope="module")
def flights():
    sc = _draw()
    return tuple(simulate(sc, c) for c in _examples())


def _excess(res) -> np.ndarray:
    """alpha's unclipped command N_2 alpha_d less the clipped one [rad]."""
    return res["N2"] * res["alpha_d"] - res["alpha_cmd"]


def test_the_example_is_guarded_tracking_with_the_clip_carried_up_alone():
    track, clip = _examples()
    assert clip.governor_clip_deg == 0.02 and clip.governor_rate_per_s == 0.02 and clip.governor_band is None
    back = clip.with_options(governor_clip_deg=None, governor_rate_per_s=track.governor_rate_per_s, name=track.name,
                             description=track.description)  # fmt: skip
    assert back == track


def test_without_it_alpha_holds_its_clip_and_gamma_leaves_its_box(flights):
    track, _ = flights
    assert track.failure.channel == "gamma" and 17.0 < track.t_end_s < 18.5
    held = (track.t > 4.0) & (track.t < 15.0)
    assert np.degrees(track["alpha_cmd"][held]).max() == pytest.approx(2.164, abs=1e-9)  # 2.2 - 0.03 x 1.2
    assert np.degrees(_excess(track)[held]).min() > 0.0  # the climb asks more alpha than the clip gives all along


def test_with_it_the_reference_waits_and_the_draw_is_flown(flights):
    track, clip = flights
    assert clip.ok and clip.t_end_s == pytest.approx(400.0)
    assert clip["governor"].min() < 0.1  # the reference all but stopped while alpha's command was clipped
    assert track["governor"].min() == 1.0
    # the same flight until alpha's command first clips (the governed reference is the scenario's until then)
    first = int(np.argmax(_excess(track) > 0.0))
    assert first > 0
    names = list(clip.layout.names)
    keep = [j for j, n in enumerate(names) if n != "h_g"]  # without the option h_g is not integrated
    np.testing.assert_array_equal(clip.states[:first, keep], track.states[:first, keep])


def _rhs(sc, cfg, t, x):
    cl = prepare(sc, cfg)
    xdot, sig = np.empty(x.size), np.empty(SIGNALS_SIZE)
    cl.rhs(t, x, cl.model, xdot, sig)
    return cl, xdot, sig


@pytest.mark.parametrize("band_deg", [0.005, 0.02, 1.0])
def test_the_factor_is_one_less_the_smoothstep_of_the_excess_over_the_band(flights, band_deg):
    """At a recorded clipped state of the flight without it (h_g set to h_r there): the governor's lambda with it is
    1 - S(e / b), e the excess the law without it computes there, S(s) = s^2 (3 - 2 s) on [0, 1], and h_g' =
    lambda h_r'."""
    track, _ = flights
    sc = _draw()
    k = int(np.flatnonzero((track.t > 5.0) & (_excess(track) > 0.0))[0])
    t, x = float(track.t[k]), np.asarray(track.states[k], dtype=float)
    names = list(track.layout.names)
    x[names.index("h_g")] = x[names.index("ref_state.h_r")]
    base, _ = _examples()
    _, _, sig_off = _rhs(sc, base, t, x)
    _, xdot_on, sig_on = _rhs(sc, base.with_options(governor_clip_deg=band_deg), t, x)
    idx = {n: j for j, n in enumerate(SIGNAL_NAMES)}
    e = sig_off[idx["N2"]] * sig_off[idx["alpha_d"]] - sig_off[idx["alpha_cmd"]]
    s = min(abs(e) / np.radians(band_deg), 1.0)
    lam = 1.0 - s * s * (3.0 - 2.0 * s)
    assert e > 0.0 and sig_on[idx["h_r_dot"]] > 0.0
    assert sig_on[idx["governor"]] == pytest.approx(lam, rel=1e-12, abs=1e-15)
    assert xdot_on[names.index("h_g")] == pytest.approx(lam * sig_off[idx["h_r_dot"]], rel=1e-12, abs=1e-12)


def test_a_vehicle_ahead_of_a_climbing_reference_is_not_slowed():
    """The clip holds alpha above what the climb asks (its lower clip while the reference climbs): lambda stays 1 and
    the vehicle flies as without the option (to the integration's tolerance: h_g, integrated now, joins the steps'
    error estimate), h_g on h_r."""
    sc = load_plan("mc-directions-v1").sample(91).scenario  # alpha on its lower clip from about 35 s
    track, _ = _examples()
    a = simulate(sc.with_simulation(horizon_s=45.0), track)
    b = simulate(sc.with_simulation(horizon_s=45.0), track.with_options(governor_clip_deg=0.02))
    low = np.degrees(a["alpha_cmd"]) < 1.04
    assert (_excess(a)[low] <= 0.0).all() and (_excess(a)[low] < 0.0).sum() > 10 and (a["h_r_dot"][low] > 0.0).all()
    assert b["governor"].min() == 1.0
    for name in ("V", "h", "gamma", "alpha", "Q"):
        np.testing.assert_allclose(np.interp(a.t, b.t, b[name]), a[name], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(b["h_g"], b["ref_state.h_r"], rtol=1e-10)


@pytest.mark.parametrize("value", [0.0, -1.0, 11.0, float("nan")])
def test_a_clip_band_out_of_range_is_refused_in_one_line(value):
    with pytest.raises(InputError, match=r"governor_clip_deg = .* accepted \(0, 10\] deg"):
        preset("pca-guarded").with_options(governor_clip_deg=value)


def test_the_clip_carried_up_needs_the_command_limit():
    with pytest.raises(InputError, match="governor_clip_deg .*needs command_margin"):
        preset("pca-search").with_options(governor_clip_deg=0.02)
