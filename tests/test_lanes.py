"""The compiled simulator's SIMD forms (hfvlab.control.blocks.lanes) against the readable forms (18) and libm.

The lane form is compiled code only, so it is exercised through small compiled wrappers; the
reference is :func:`hfvlab.control.blocks.fuzzy.basis_at` (interpreted) and :func:`math.exp`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from hfvlab.control.blocks import nussbaum
from hfvlab.control.blocks.fuzzy import RULE_LAYOUTS, basis_at, rule_centers
from hfvlab.control.blocks.lanes import (
    _TINY,
    EXP_FLOOR,
    LANE_INPUTS,
    LANES,
    _block_memberships,
    fuzzy_lanes,
    lane_rules,
    nussbaum_lanes,
    padded_rules,
)

EPS = float(np.finfo(float).eps)
FLUSHED = math.exp(EXP_FLOOR) / _TINY  # the largest membership the lane form may flush to 0


@njit(cache=False, error_model="numpy")
def _lanes(x, m, scale, c0, h0, rt, c, p, width, W, w0, out):  # type: ignore[no-untyped-def]
    return fuzzy_lanes(x, m, scale, c0, h0, rt, c, p, 1.0 / width, W, w0, out)


@njit(cache=False, error_model="numpy")
def _exp_block(x, p):  # type: ignore[no-untyped-def]
    """exp of x[:LANES] through the lane exponential (shift 0); returns the lane sums too."""
    return _block_memberships(x, 0, 0.0, p, np.ones(LANES), 0)


def _readable(z: np.ndarray, m: int, rules: np.ndarray, width: float) -> np.ndarray:
    p = rules.shape[0]
    out = np.empty(p)
    scale = np.concatenate([np.zeros(m), np.ones(m)])  # z is already normalised: centre 0, half-width 1
    basis_at(z, 0, m, scale, 0, m, rules, width, out)
    return out


def _run(z_m: np.ndarray, rules: np.ndarray, width: float, W: np.ndarray, c: int = 1, seed: int = 0):
    """The lane form on physical inputs x = centre + z half_width (normalised back inside)."""
    rng = np.random.default_rng(seed)
    m = z_m.size
    p = rules.shape[0]
    inputs = tuple(m if k == c else 1 for k in range(3))
    rt = lane_rules(rules, inputs)
    center = rng.uniform(-10.0, 10.0, m)
    half = 2.0 ** rng.integers(-3, 4, m)  # powers of two: x maps back to exactly z
    x = np.full(LANE_INPUTS + 2, np.nan)  # entries beyond m must not be read
    x[:m] = center + z_m * half
    scale = np.full(2 * m + 3, np.nan)
    scale[1 : 1 + m] = center
    scale[2 + m : 2 + 2 * m] = 1.0 / half
    Wbig = np.concatenate([[np.nan] * 3, W])  # weights at an offset
    out = np.full(padded_rules(p), np.nan)
    wf = _lanes(x, m, scale, 1, 2 + m, rt, c, p, width, Wbig, 3, out)
    return out, wf, (x[:m] - center) * (1.0 / half)


@settings(max_examples=500, deadline=None)
@given(
    p=st.integers(1, 20),
    m=st.integers(1, LANE_INPUTS),
    layout=st.sampled_from(RULE_LAYOUTS),
    width=st.floats(0.3, 2.0),
    spread=st.sampled_from([0.5, 2.0, 10.0]),
    seed=st.integers(0, 2**32 - 1),
)
def test_lanes_match_readable_basis_and_output(p, m, layout, width, spread, seed):
    rng = np.random.default_rng(seed)
    rules = rule_centers(layout, m, p)
    z = rng.normal(0.0, spread, m)
    W = rng.normal(0.0, 3.0, p)
    out, wf, z = _run(z, rules, width, W, seed=seed)
    ref = _readable(z, m, rules, width)
    # Both forms round the exponents e_i and the shifted e_i - s (the readable form shifts by the
    # largest exponent, the lane form by a bound of it, both within [min e, 0]); an argument error
    # of eps |e| is a relative error of eps |e| in exp. The lane form's last-input distance
    # (x - c)(h/w) - c_l/w is rounded to eps (|z| + |c_l|)/w, not eps |z - c_l|/w: up to twice the
    # error in the exponent. So phi_i agree to ~2 eps (|e_i| + max |e|) plus a few ulps of exp and of
    # the normalising sum - not to a fixed rtol once |e| reaches ~1e3.
    # The lane form also flushes exp(e_i - s) below exp(EXP_FLOOR) to 0 while its sum stays >= _TINY:
    # an absolute error below FLUSHED, where the readable form still resolves ~1e-228.
    e = -(((z[None, :] - rules) ** 2).sum(axis=1)) / (width * width)
    rel = EPS * (2.0 * (np.abs(e) + np.abs(e).max()) + 2 * p + 8)
    assert np.all(np.abs(out[:p] - ref) <= rel * ref + FLUSHED), (out[:p], ref, rel)
    assert np.all(out[p:] == 0.0)
    assert abs(out[:p].sum() - 1.0) < 1e-14
    assert abs(wf - float(W @ ref)) <= float(np.abs(W) @ (rel * ref + FLUSHED)) + 4 * EPS * float(np.abs(W) @ ref)


@pytest.mark.parametrize("far", [40.0, -300.0, 1e4])
def test_last_input_far_outside_keeps_a_partition_of_unity(far):
    # the shift used first does not include the last input: far from every rule it underflows and
    # the kernel falls back to the largest exponent; phi must still equal the readable form
    rules = rule_centers("halton", 4, 9)
    z = np.array([0.1, -0.4, 0.3, far])
    out, wf, z = _run(z, rules, 0.7, np.arange(9.0))
    ref = _readable(z, 4, rules, 0.7)
    np.testing.assert_allclose(out[:9], ref, rtol=1e-12, atol=1e-16)
    assert abs(out[:9].sum() - 1.0) < 1e-14
    assert wf == pytest.approx(float(np.arange(9.0) @ ref), rel=1e-12)


def test_nan_input_gives_nan():
    rules = rule_centers("halton", 3, 7)
    out, wf, _ = _run(np.array([0.0, np.nan, 0.2]), rules, 0.7, np.ones(7))
    assert math.isnan(wf) and np.all(np.isnan(out[:7]))


def test_lane_exponential_within_two_ulp_of_math_exp():
    rng = np.random.default_rng(0)
    xs = np.concatenate([-rng.uniform(0, 700, 40_000), -np.logspace(-18, np.log10(699.99), 4000), [0.0, -0.0, -700.0]])
    xs = xs[: xs.size // LANES * LANES]
    got = np.empty_like(xs)
    for k in range(0, xs.size, LANES):
        block = xs[k : k + LANES].copy()
        total, _ = _exp_block(block, LANES)
        got[k : k + LANES] = block
        assert total == pytest.approx(block.sum(), rel=1e-15)
    ref = np.array([math.exp(v) for v in xs])
    ulps = np.abs(got - ref) / np.spacing(ref)
    assert ulps.max() <= 2.0


def test_lane_exponential_floor_and_padding():
    block = np.array([EXP_FLOOR - 1e-9, -np.inf, -1.0, -2.0])
    total, weighted = _exp_block(block, 3)  # lane 3 is padding: its weight is not read
    assert block[0] == 0.0 and block[1] == 0.0
    assert block[2] == pytest.approx(math.exp(-1.0), rel=1e-15)
    assert weighted == pytest.approx(math.exp(-1.0), rel=1e-15)  # weights 1 on lanes 0..2 only
    assert total == pytest.approx(math.exp(-1.0) + math.exp(-2.0), rel=1e-15)


def test_lane_rules_layout_and_errors():
    rules = rule_centers("halton", 6, 7)
    rt = lane_rules(rules, (3, 6))
    assert rt.shape == (2, LANE_INPUTS, padded_rules(7)) and rt.flags.c_contiguous
    np.testing.assert_array_equal(rt[0, :3, :7], rules[:, :3].T)
    assert np.all(rt[0, 3:] == 0.0) and np.all(rt[:, :, 7:] == 0.0)
    np.testing.assert_array_equal(rt[1, :, :7], rules.T)
    with pytest.raises(ValueError, match="accepted: 1..6"):
        lane_rules(rules, (7,))
    with pytest.raises(ValueError, match="accepted: 1..2"):
        lane_rules(rules[:, :2], (3,))
    assert LANES == 4
    assert [padded_rules(n) for n in (1, 4, 5, 8, 9)] == [LANES * k for k in (2, 2, 2, 2, 3)]


@njit(cache=False, error_model="numpy")
def _nussbaum4(w):  # type: ignore[no-untyped-def]
    out = np.empty(4)
    nussbaum_lanes(w, 0, out, 0)
    return out


def test_nussbaum_lanes_match_the_readable_gains():
    rng = np.random.default_rng(5)
    grid = np.concatenate([np.linspace(-26.0, 26.0, 20_001), rng.uniform(-26.0, 26.0, 20_000), [0.0, -0.0, 1e-300]])
    for w in grid.reshape(-1, 1) * np.ones(4) + rng.uniform(-1e-3, 1e-3, (grid.size, 4)) * (np.abs(grid[:, None]) < 25):
        got = _nussbaum4(np.ascontiguousarray(w))
        for i in range(4):
            k = 2.0 ** (i + 1)
            scale = (2.0 * w[i] ** 2 + 1.0 + k * abs(w[i])) * math.exp(w[i] ** 2)  # size of the terms
            assert abs(got[i] - nussbaum.proposed(i + 1, w[i])) <= 4e-15 * scale, (i, w[i])


def test_nussbaum_lanes_overflow_and_nan():
    got = _nussbaum4(np.array([27.0, -30.0, np.nan, 0.5]))
    assert math.isinf(got[0]) and math.isinf(got[1]) and math.isnan(got[2])
    assert got[3] == pytest.approx(nussbaum.proposed(4, 0.5), rel=1e-14)
