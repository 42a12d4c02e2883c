"""The sign search's stop guard (``sign_search_stop_s``, beyond the paper): the elevator on its stop is not read as
a wrong direction, and a wrong direction on the stop is still found (docs/controllers.md, "The stop guard").

Its rule checked step by step on the function itself, the ablation on the failure it is for (a right elevator
direction flipped by Q's search after the elevator sat on its stop for a second), the wrong direction it must still
find at the start (the window: without it the same guard loses the case), and that without a stop in the scenario
nothing changes."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import load_plan
from hfvlab.control.config import load_controller_config
from hfvlab.control.family import CP, LOOP_MEMORY, M_DE_CMD, PARAMS, _stop_allows
from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.sim.simulate import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
STOP_DEG = 20.0  # the elevator's stops, D10
# draw 59 of heldout-engaged-v2 (the elevator reversed): feasible for a perfect tracker; pca-unwound has the elevator
# command beyond its stop over 0.157-0.378 s, 0.945-1.367 s and from 10.113 s, and at 11.43 s Q's search flips the
# right direction: Q leaves its box at 11.47 s
STOP_DRAW = (EXAMPLES / "heldout_engaged_v2.toml", 59)
# directions-v1 sample 0 (no fault, omega(0) = +0.05: N_4 starts with the wrong sign): the elevator command reaches
# its stop within hundredths of a second and Q leaves its box at 0.044 s unless the search flips first
WRONG_START = ("directions-v1", 0)


def _unwound():
    return load_controller_config(EXAMPLES / "anti_windup.toml")


def _guarded():
    return load_controller_config(EXAMPLES / "stop_guard.toml")


def _scenario(which, dt=0.001):
    plan, i = which
    return load_plan(plan).sample(i).scenario.with_simulation(record_dt_s=dt)


def _flip_times(res, channel=4):
    f = res[f"flips{channel}"]
    return res.t[1:][np.diff(f) != 0]


def _on_stop(res):
    return np.abs(np.degrees(res["de_cmd"])) >= STOP_DEG


def test_the_example_is_pca_unwound_with_the_guard_alone():
    guarded, unwound = _guarded(), _unwound()
    assert guarded.sign_search_stop_s == 0.1
    assert guarded.with_options(sign_search_stop_s=None, name=unwound.name,
                                description=unwound.description) == unwound  # fmt: skip


def test_the_rule_step_by_step():
    """On the stop: judged for the window after reaching it, not after; back inside after a stay longer than the
    window, judged again once the window has passed; back after a shorter stay, at once. No stop: always judged."""
    cp = np.zeros(PARAMS.size)
    cp[CP.de_stop], cp[CP.sign_search_stop_s] = math.radians(STOP_DEG), 0.1
    m = np.zeros(LOOP_MEMORY)
    on, off = math.radians(STOP_DEG + 1.0), math.radians(STOP_DEG - 1.0)

    def at(t, de):
        m[M_DE_CMD] = de
        return _stop_allows(t, cp, m)

    assert at(0.00, off)  # never on it
    assert at(0.01, on) and at(0.10, on)  # reached at 0.01 s: judged until 0.11 s
    assert not at(0.12, on) and not at(5.0, on)  # held there: the direction is right
    assert not at(5.05, off) and not at(5.149, off)  # back at 5.05 s after a long stay: waits 0.1 s
    assert at(5.151, off)
    assert at(6.0, -on) and at(6.05, -on)  # the other stop, reached at 6.0 s
    assert at(6.08, off) and at(6.09, off)  # back after 0.08 s: judged at once
    cp[CP.de_stop] = 0.0  # no stop in the scenario
    assert at(7.0, on) and at(9.0, on)


@pytest.fixture(scope="module")
def stop_flights():
    sc = _scenario(STOP_DRAW)
    return simulate(sc, _unwound()), simulate(sc, _guarded())


def test_without_it_q_search_flips_a_right_direction_held_on_its_stop(stop_flights):
    unwound, _ = stop_flights
    assert unwound.status != 0 and unwound.failure.channel == "Q"
    assert 11.0 < unwound.t_end_s < 12.0
    flips = _flip_times(unwound)
    assert flips.size == 1 and 11.0 < flips[0] < unwound.t_end_s
    on = _on_stop(unwound)
    k = int(np.searchsorted(unwound.t, flips[0]))
    stay = unwound.t[k] - unwound.t[np.flatnonzero(~on[:k])[-1] + 1]
    assert on[k - 1] and stay > 1.0  # on the stop for over a second when the search flipped


def test_with_it_the_draw_is_flown_and_the_elevator_keeps_its_direction(stop_flights):
    unwound, guarded = stop_flights
    assert guarded.ok and guarded.t_end_s == pytest.approx(400.0)
    assert _flip_times(guarded).size == 0
    # the same law until the command has stayed on its stop for the window (from 0.157 s): equal to the last digit
    first = int(np.argmax(unwound.t >= 0.157 + 0.1))
    np.testing.assert_array_equal(guarded.states[:first], unwound.states[:first])


@pytest.mark.parametrize("window, flies", [(0.1, True), (0.0, False)])
def test_a_wrong_direction_on_the_stop_is_found_within_the_window(window, flies):
    res = simulate(_scenario(WRONG_START), _unwound().with_options(sign_search_stop_s=window))
    on = _on_stop(res)
    reached = res.t[np.argmax(on)]
    assert on.any() and reached < 0.04
    if flies:  # the flip on the stop, inside the window, and the case flown
        assert res.ok and res.t_end_s == pytest.approx(400.0)
        first = _flip_times(res)[0]
        assert reached < first < reached + window
        assert on[int(np.searchsorted(res.t, first)) - 1]
    else:  # a guard without the window never flips on the stop: Q leaves its box
        assert res.failure.channel == "Q" and res.t_end_s < 0.05
        assert _flip_times(res).size == 0


def test_without_a_stop_in_the_scenario_nothing_changes():
    sc = _scenario(STOP_DRAW, dt=0.01)
    sc = sc.replace(actuators=replace(sc.actuators, saturate=False)).with_simulation(horizon_s=30.0)
    a, b = simulate(sc, _unwound()), simulate(sc, _guarded())
    assert _on_stop(a).any()  # the command is beyond 20 deg: a saturating elevator would be on its stop
    assert a.t_end_s == b.t_end_s
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize("value", [-0.1, 1e4, float("nan")])
def test_a_window_out_of_range_is_refused_in_one_line(value):
    with pytest.raises(InputError, match=r"sign_search_stop_s = .* accepted \[0, 1000\] s"):
        _unwound().with_options(sign_search_stop_s=value)


def test_the_guard_needs_the_sign_search():
    with pytest.raises(InputError, match="sign_search_stop_s .*needs sign_search = true"):
        preset("pca-repro").with_options(sign_search_stop_s=0.1)
