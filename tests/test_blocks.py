"""Independent checks of the control building blocks against the paper's lemmas and equations.

Every test compares a block with something it does not use itself: an analytic identity, scipy
quadrature (quad) or integration (solve_ivp), central differences, or a property the paper proves
(Lemmas 1, 2, 4, 5 and the remarks after (20) and (22)). Sections:

1. Nussbaum functions (15)-(16), Lemma 1, Lemma 2, Remark 3.
2. Asymmetric IBLF (20)-(22), xi of D19, Lemma 5.
3. Fuzzy basis (18), D17 rule layouts.
4. Robust term, Lemma 4, leakage sigma(t).
5. DSC filters (31)-(33).
6. Reference filters (D7).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.stats import qmc

from hfvlab.control.blocks import nussbaum, robust
from hfvlab.control.blocks.barrier import beta, iblf, lemma5_bound, xi
from hfvlab.control.blocks.fuzzy import RULE_LAYOUTS, basis, basis_at, basis_into, rule_centers
from hfvlab.control.blocks.nussbaum import (
    NUSSBAUM_CONVENTIONAL,
    NUSSBAUM_NONE,
    NUSSBAUM_PROPOSED,
    conventional,
    conventional_integral,
    lemma2_interval,
    lemma2_offset,
    proposed,
    proposed_integral,
    theta,
)
from hfvlab.control.blocks.robust import (
    LEAKAGE_CONSTANT,
    LEAKAGE_FLOOR,
    LEAKAGE_INTEGRABLE,
    dsc_rate,
    leakage,
    lemma4_gap,
    robust_term,
)
from hfvlab.errors import InputError
from hfvlab.reference import ReferenceFilter, reference_rhs, step_response

HYP = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
EPS = np.finfo(float).eps
CHANNELS = (1, 2, 3, 4)
SIGN_PATTERNS = list(itertools.product((-1, 1), repeat=4))

# Constraint boxes of D9: gamma in degrees (asymmetric around 0) and V in ft/s.
BOXES = [(-0.05, 0.3), (7600.0, 8800.0), (1.0, 2.2), (-1.5, 2.0)]


def _n_ref(i: int, w: float) -> float:
    """Eq. (15) written out independently of the package."""
    k = 2.0**i
    return ((2 * w * w + 1) * math.sin(k * w) + k * w * math.cos(k * w)) * math.exp(w * w)


# ----------------------------------------------------------------------------------------------
# 1. Nussbaum functions
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("i", CHANNELS)
def test_proposed_matches_eq15(i):
    for w in np.linspace(-4.0, 4.0, 81):
        ref = _n_ref(i, w)
        assert proposed(i, w) == pytest.approx(ref, rel=1e-14, abs=1e-14)


@pytest.mark.parametrize("i", CHANNELS)
def test_proposed_integral_is_quadrature_of_eq15(i):
    """(16) = int_0^w N_i(t) dt, checked with adaptive quadrature on [-3, 3]."""
    for w in np.linspace(-3.0, 3.0, 37):
        scale = 1.0 + abs(w) * math.exp(w * w)  # size of the integral's envelope
        val, err = quad(lambda t: _n_ref(i, t), 0.0, w, epsabs=1e-13 * scale, epsrel=1e-13, limit=400)
        assert abs(proposed_integral(i, w) - val) <= 1e-11 * scale


@pytest.mark.parametrize("i", CHANNELS)
def test_proposed_integral_derivative_is_eq15(i):
    """d/dw of (16), by central differences, equals (15)."""
    h = 1e-6
    for w in np.linspace(-3.0, 3.0, 61):
        fd = (proposed_integral(i, w + h) - proposed_integral(i, w - h)) / (2 * h)
        scale = (1.0 + 2.0**i) * (1.0 + w * w) * math.exp(w * w)
        assert abs(fd - proposed(i, w)) <= 1e-7 * scale


@pytest.mark.parametrize("i", CHANNELS)
def test_lemma1_odd_function_and_even_integral(i):
    """Lemma 1 properties 1-2: N_i is odd, int_0^w N_i is even (and N_i(0) = 0)."""
    assert proposed(i, 0.0) == 0.0
    assert proposed_integral(i, 0.0) == 0.0
    for w in np.linspace(0.01, 5.0, 200):
        n, m = proposed(i, w), proposed(i, -w)
        assert abs(n + m) <= 1e-14 * max(1.0, abs(n))
        f, g = proposed_integral(i, w), proposed_integral(i, -w)
        assert abs(f - g) <= 1e-14 * max(1.0, abs(f))


def _compiled_and_interpreted(f):
    """(compiled, interpreted) versions of a block, whether it is an njit dispatcher or register_jitable."""
    import numba

    if hasattr(f, "py_func"):
        return f, f.py_func
    return numba.njit(f), f


def test_compiled_blocks_agree_with_interpreted():
    """The simulator runs the blocks compiled; the other tests mostly call them from Python. Both agree."""
    rng = np.random.default_rng(99)
    cases = [
        (nussbaum.proposed, [(i, w) for i in CHANNELS for w in (-2.5, -0.3, 0.7, 3.1)]),
        (nussbaum.proposed_integral, [(i, w) for i in CHANNELS for w in (-2.5, -0.3, 0.7, 3.1)]),
        (nussbaum.conventional_integral, [(w,) for w in (-7.0, 0.2, 15.0)]),
        (nussbaum.nussbaum, [(k, 2, 0.8, -1.0) for k in (0, 1, 2)]),
        (beta, [(0.1, -0.05, 0.3), (0.3, -0.05, 0.3), (8000.0, 7600.0, 8800.0)]),
        (xi, [(e, 0.1, -0.05, 0.3) for e in (-0.1, -1e-9, 0.0, 1e-7, 0.15)]),
        (iblf, [(e, 0.1, -0.05, 0.3) for e in (-0.14, -1e-9, 0.0, 1e-4, 0.19, 0.2)]),
        (robust_term, [(0.0, 1.0, 0.0), (0.3, -2.0, 0.1), (-5.0, 3.0, 1e-3)]),
        (dsc_rate, [(0.2, 1.0, 0.05, 2.0, 0.1), (1.0, 1.0, 0.05, 2.0, 0.0)]),
        (leakage, [(t, k, 0.1, 1.0, 0.2, 0.05) for t in (0.0, 3.0, 100.0) for k in (0, 1, 2)]),
    ]
    for f, args in cases:
        jf, pf = _compiled_and_interpreted(f)
        for a in args:
            assert jf(*a) == pytest.approx(pf(*a), rel=1e-13, abs=1e-300), (f.__name__, a)
    # array-writing kernels
    jb, pb = _compiled_and_interpreted(basis_into)
    rules = rule_centers("halton", 3, 7)
    for _ in range(5):
        x, c, h = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), rng.uniform(0.5, 2, 3)
        o1, o2 = np.empty(7), np.empty(7)
        jb(x, c, h, rules, 0.6, o1)
        pb(x, c, h, rules, 0.6, o2)
        np.testing.assert_allclose(o1, o2, rtol=1e-13, atol=1e-300)
    jr, pr = _compiled_and_interpreted(reference_rhs)
    for ref in (ReferenceFilter(7700.0, 8700.0), ReferenceFilter(88000.0, 91000.0, order=3, pole_ratio=2.0)):
        x = np.array([1.0, ref.start + 10.0, 0.3, 0.01, 5.0])
        o1, o2 = np.zeros(5), np.zeros(5)
        assert jr(x, 1, ref.pack(), o1) == pytest.approx(pr(x, 1, ref.pack(), o2), rel=1e-14)
        np.testing.assert_allclose(o1, o2, rtol=1e-14)


def test_conventional_integral_closed_form_vs_quad():
    for w in np.linspace(-20.0, 20.0, 81):
        val, _ = quad(lambda t: t * t * math.cos(t), 0.0, w, epsabs=1e-12 * (1 + w * w), epsrel=1e-13, limit=400)
        assert conventional_integral(w) == pytest.approx(val, rel=1e-10, abs=1e-10 * (1 + w * w))
        assert conventional(w) == pytest.approx(w * w * math.cos(w), rel=1e-15, abs=1e-300)
    # derivative of the closed form is the function
    h = 1e-6
    for w in np.linspace(-20.0, 20.0, 41):
        fd = (conventional_integral(w + h) - conventional_integral(w - h)) / (2 * h)
        assert abs(fd - conventional(w)) <= 1e-6 * (1 + w * w)


def test_nussbaum_dispatch():
    assert nussbaum.NUSSBAUM_KINDS == {"proposed": 0, "conventional": 1, "none": 2}
    for i in CHANNELS:
        for w in (-1.3, 0.05, 0.9, 2.2):
            assert nussbaum.nussbaum(NUSSBAUM_PROPOSED, i, w, 1.0) == pytest.approx(_n_ref(i, w), rel=1e-14)
            assert nussbaum.nussbaum(NUSSBAUM_CONVENTIONAL, i, w, 1.0) == pytest.approx(w * w * math.cos(w), rel=1e-14)
            for sgn in (-1.0, 1.0):
                # a known sign: the gain is the sign itself whatever w is
                assert nussbaum.nussbaum(NUSSBAUM_NONE, i, w, sgn) == sgn


@pytest.mark.parametrize("i", CHANNELS)
def test_lemma1_property4_on_fine_grid(i):
    """|sin(2^i w)| >= 2^(i-4) |sin(2^4 w)| for all w (10^6 points over several periods)."""
    w = np.linspace(-3 * math.pi, 3 * math.pi, 1_000_001)
    lhs = np.abs(np.sin(2.0**i * w))
    rhs = 2.0 ** (i - 4) * np.abs(np.sin(16.0 * w))
    assert np.all(lhs >= rhs - 1e-12)
    # theta (the package's Theta_i) is s_i sin(2^i w); spot-check it and the inequality through it
    for wk in w[::5000]:
        for s in (-1, 1):
            assert theta(i, s, wk) == s * math.sin(2.0**i * wk)
            assert abs(theta(i, s, wk)) >= 2.0 ** (i - 4) * abs(theta(4, s, wk)) - 1e-12


@pytest.mark.parametrize("signs", SIGN_PATTERNS)
def test_lemma2_offset_formula(signs):
    # independent form: (s_i + 1) is 0 or 2, so vartheta = pi * sum_{s_i = +1} 2^-i
    expected = math.pi * sum(2.0**-i for i, s in enumerate(signs, start=1) if s == 1)
    assert lemma2_offset(signs) == pytest.approx(expected, rel=1e-15, abs=1e-15)
    assert lemma2_offset(signs) == pytest.approx(
        sum(2.0 ** (-1 - i) * (s + 1) * math.pi for i, s in enumerate(signs, start=1)), rel=1e-15, abs=1e-15
    )


@pytest.mark.parametrize("signs", SIGN_PATTERNS)
def test_lemma2_interval_signs(signs):
    """On [n pi + vartheta, n pi + vartheta + 2^-4 pi] every Theta_i <= 0; at the midpoint <= -1/8."""
    for n in range(1, 7):
        lo, hi, mid = lemma2_interval(signs, n)
        assert lo == pytest.approx(n * math.pi + lemma2_offset(signs), rel=1e-15)
        assert hi - lo == pytest.approx(2.0**-4 * math.pi, rel=1e-12)
        assert mid == pytest.approx(0.5 * (lo + hi), rel=1e-15)
        w = np.linspace(lo, hi, 20001)
        for i, s in enumerate(signs, start=1):
            th = s * np.sin(2.0**i * w)
            assert th.max() <= 1e-12, (signs, n, i)
            assert theta(i, s, mid) <= -0.125 + 1e-12
            # stronger statement from the proof: |Theta_i(mid)| >= 2^(i-4), Theta_4(mid) = -1
            assert theta(i, s, mid) <= -(2.0 ** (i - 4)) + 1e-12
        assert theta(4, signs[3], mid) == pytest.approx(-1.0, abs=1e-12)


def test_remark3_conventional_terms_cancel():
    """Remark 3's phenomenon: with w^2 cos w, s_1 int N(w_1) + s_2 int N(w_2) can stay bounded (here 0)
    while each term is unbounded, for opposite signs."""
    F = conventional_integral
    # same argument, opposite signs: exact cancellation for every w, while |F| grows like w^2
    ws = np.linspace(0.0, 300.0, 30001)
    terms = np.array([F(w) for w in ws])
    sums = terms - terms  # s = (+1, -1)
    assert np.max(np.abs(terms)) > 5e4
    assert np.max(np.abs(sums)) <= 1e-3 * np.max(np.abs(terms))
    # different large arguments: w_2 chosen (root finding) near w_1 + 2 pi so that the terms cancel
    from scipy.optimize import brentq

    for k in (16, 32, 48):
        w1 = (2 * k + 0.5) * math.pi  # a crest of w^2 sin w
        w2 = brentq(lambda w, f1: F(w) - f1, w1 + 2 * math.pi - 1.0, w1 + 2 * math.pi, args=(F(w1),), xtol=1e-14)
        assert w2 > w1 + 5.0
        t1, t2 = +F(w1), -F(w2)
        assert min(abs(t1), abs(t2)) > 1e4
        assert abs(t1 + t2) < 1e-3 * max(abs(t1), abs(t2))


@pytest.mark.parametrize("signs", SIGN_PATTERNS)
def test_remark3_proposed_sum_is_driven_negative(signs):
    """With (15)-(16), at the Lemma 2 midpoint every s_i int N_i(w) = Theta_i(w) w e^{w^2} <= -(1/8) w e^{w^2},
    so for any positive gains g_i: sum g_i s_i int N_i(w) <= -(1/8) (sum g_i) w e^{w^2} -> -inf.
    With g_i = 1 the proof gives the sharper -(1/8 + 1/4 + 1/2 + 1) = -15/8."""
    rng = np.random.default_rng(20240515)
    previous = 0.0
    for n in range(1, 7):
        _, _, w = lemma2_interval(signs, n)
        env = w * math.exp(w * w)
        terms = np.array([s * proposed_integral(i, w) for i, s in enumerate(signs, start=1)])
        assert np.all(terms <= -env / 8 * (1 - 1e-12))
        assert terms.sum() <= -(1 / 8) * env * 4 * (1 - 1e-12)
        assert terms.sum() <= -(15 / 8) * env * (1 - 1e-12)
        for _ in range(5):
            g = rng.uniform(0.01, 100.0, 4)
            assert g @ terms <= -(1 / 8) * g.sum() * env * (1 - 1e-12)
        # the bound is unbounded below along n: the sum is driven to -inf
        assert terms.sum() < previous
        previous = terms.sum()
    # Definition 1: int_0^w N_i / w reaches arbitrarily large positive and negative values
    for i in CHANNELS:
        plus = tuple(-1 if k == i else 1 for k in CHANNELS)  # s_i = -1 at the midpoint: sin > 0
        _, _, wp = lemma2_interval(plus, 6)
        _, _, wm = lemma2_interval((1, 1, 1, 1), 6)
        assert proposed_integral(i, wp) / wp > 1e100
        assert proposed_integral(i, wm) / wm < -1e100


# ----------------------------------------------------------------------------------------------
# 2. Asymmetric IBLF
# ----------------------------------------------------------------------------------------------


def _random_points(rng, lo, hi, n, margin=0.98):
    """(e, x_r) with x_r well inside the box and x_r + e inside it."""
    W = hi - lo
    out = []
    for _ in range(n):
        x_r = rng.uniform(lo + 0.02 * W, hi - 0.02 * W)
        a, b = hi - x_r, x_r - lo
        e = rng.uniform(-margin * b, margin * a)
        out.append((e, x_r))
    return out


@pytest.mark.parametrize("lo,hi", BOXES)
def test_beta_properties(lo, hi):
    mid = 0.5 * (lo + hi)
    assert beta(mid, lo, hi) == pytest.approx(4.0, rel=1e-14)
    for x in np.linspace(lo, hi, 1001)[1:-1]:
        b = beta(x, lo, hi)
        assert b >= 4.0 * (1 - 1e-14)
        assert b == pytest.approx((hi - lo) ** 2 / ((hi - x) * (x - lo)), rel=1e-14)
    W = hi - lo
    for x in (lo, hi, lo - 1e-9 * W, hi + 1e-9 * W, lo - W, hi + 3 * W):
        assert beta(x, lo, hi) == math.inf
    # blows up approaching either bound
    assert beta(hi - 1e-9 * W, lo, hi) > 1e8 and beta(lo + 1e-9 * W, lo, hi) > 1e8


@pytest.mark.parametrize("lo,hi", BOXES)
def test_xi_closed_form_vs_quad(lo, hi):
    rng = np.random.default_rng(7)
    W = hi - lo
    for e, x_r in _random_points(rng, lo, hi, 40):
        f = lambda s, e, x_r: W * W / ((hi - s * e - x_r) * (s * e + x_r - lo))
        val, _ = quad(f, 0.0, 1.0, args=(e, x_r), epsabs=0.0, epsrel=1e-13, limit=200)
        assert xi(e, x_r, lo, hi) == pytest.approx(val, rel=1e-10)
        # and the D19 log form
        a, b = hi - x_r, x_r - lo
        assert xi(e, x_r, lo, hi) == pytest.approx(W / e * math.log(a * (b + e) / (b * (a - e))), rel=1e-8)


def _xi_series(e, x_r, lo, hi):
    a, b = hi - x_r, x_r - lo
    W = hi - lo
    return W * (
        (1 / a + 1 / b) + e / 2 * (1 / a**2 - 1 / b**2) + e**2 / 3 * (1 / a**3 + 1 / b**3)
        + e**3 / 4 * (1 / a**4 - 1 / b**4) + e**4 / 5 * (1 / a**5 + 1 / b**5)
    )  # fmt: skip


def _iblf_series(e, x_r, lo, hi):
    a, b = hi - x_r, x_r - lo
    W = hi - lo
    return W * (
        e**2 / 2 * (1 / a + 1 / b) + e**3 / 3 * (1 / a**2 - 1 / b**2) + e**4 / 4 * (1 / a**3 + 1 / b**3)
        + e**5 / 5 * (1 / a**4 - 1 / b**4) + e**6 / 6 * (1 / a**5 + 1 / b**5)
    )  # fmt: skip


@pytest.mark.parametrize("lo,hi", BOXES)
def test_xi_and_iblf_small_error_no_cancellation(lo, hi):
    """Tiny e: xi -> beta(x_r) continuously, iblf ~ beta(x_r) e^2/2, both to 1e-12 relative."""
    W = hi - lo
    for frac in (0.2, 0.5, 0.77):
        x_r = lo + frac * W
        a, b = hi - x_r, x_r - lo
        small = [1e-300, 1e-12, 1e-8, 1e-6 * W]
        # straddle the switch points of the series branches (|e/b| = 1e-5, |e/a| = 1e-3, ...)
        small += [b * 1e-5 * (1 + d) for d in (-1e-6, 1e-6)] + [a * 1e-5 * (1 + d) for d in (-1e-6, 1e-6)]
        small += [b * 1e-3 * (1 + d) for d in (-1e-6, 1e-6)] + [a * 1e-3 * (1 + d) for d in (-1e-6, 1e-6)]
        for mag in small:
            for e in (mag, -mag):
                assert xi(e, x_r, lo, hi) == pytest.approx(_xi_series(e, x_r, lo, hi), rel=1e-12)
                if abs(e) > 1e-150:  # e^2 representable
                    assert iblf(e, x_r, lo, hi) == pytest.approx(_iblf_series(e, x_r, lo, hi), rel=1e-12)
        assert xi(0.0, x_r, lo, hi) == pytest.approx(beta(x_r, lo, hi), rel=1e-14)
        assert xi(1e-12, x_r, lo, hi) == pytest.approx(beta(x_r, lo, hi), rel=1e-9)
        assert iblf(0.0, x_r, lo, hi) == 0.0


@pytest.mark.parametrize("lo,hi", BOXES)
def test_iblf_closed_form_vs_quad_of_eq20(lo, hi):
    rng = np.random.default_rng(11)
    W = hi - lo
    for e, x_r in _random_points(rng, lo, hi, 40):
        f = lambda t, x_r: W * W * t / ((hi - t - x_r) * (t + x_r - lo))
        val, _ = quad(f, 0.0, e, args=(x_r,), epsabs=0.0, epsrel=1e-13, limit=200)
        assert iblf(e, x_r, lo, hi) == pytest.approx(val, rel=1e-10)


@pytest.mark.parametrize("lo,hi", BOXES)
def test_iblf_tends_to_infinity_at_bounds(lo, hi):
    W = hi - lo
    for frac in (0.1, 0.5, 0.9):
        x_r = lo + frac * W
        a, b = hi - x_r, x_r - lo
        prev_up = prev_dn = 0.0
        for k in range(1, 13):
            up = iblf(a * (1 - 10.0**-k), x_r, lo, hi)
            dn = iblf(-b * (1 - 10.0**-k), x_r, lo, hi)
            # analytic lower bounds from the closed form: W a (k ln 10 - 1), W b (k ln 10 - 1)
            assert up >= W * a * (k * math.log(10) - 1) * (1 - 1e-9)
            assert dn >= W * b * (k * math.log(10) - 1) * (1 - 1e-9)
            assert up > prev_up and dn > prev_dn
            prev_up, prev_dn = up, dn
        for e in (a, a * 1.5, -b, -2 * b):
            assert iblf(e, x_r, lo, hi) == math.inf


@pytest.mark.parametrize("lo,hi", BOXES)
def test_iblf_lower_bound_and_lemma5(lo, hi):
    """L >= e^2/2 (after (20); in fact L >= 2 e^2 since beta >= 4) and Lemma 5: L <= beta(x) e^2."""
    rng = np.random.default_rng(13)
    for e, x_r in _random_points(rng, lo, hi, 400, margin=0.999):
        L = iblf(e, x_r, lo, hi)
        assert L >= 0.5 * e * e
        assert L >= 2.0 * e * e * (1 - 1e-12)
        assert L <= lemma5_bound(e, x_r, lo, hi) * (1 + 1e-12)
        assert lemma5_bound(e, x_r, lo, hi) == pytest.approx(beta(x_r + e, lo, hi) * e * e, rel=1e-14)


@pytest.mark.parametrize("lo,hi", BOXES)
def test_iblf_partial_derivatives(lo, hi):
    """dL/de = beta(x_r + e) e and dL/dx_r = beta(x_r + e) e - e xi(e, x_r) (text after (22))."""
    rng = np.random.default_rng(17)
    W = hi - lo
    h = 1e-6 * W
    for e, x_r in _random_points(rng, lo, hi, 60, margin=0.9):
        a, b = hi - x_r, x_r - lo
        if min(a - e, b + e) < 100 * h:
            continue
        de = (iblf(e + h, x_r, lo, hi) - iblf(e - h, x_r, lo, hi)) / (2 * h)
        dx = (iblf(e, x_r + h, lo, hi) - iblf(e, x_r - h, lo, hi)) / (2 * h)
        bx = beta(x_r + e, lo, hi)
        scale = W * bx
        assert abs(de - bx * e) <= 1e-6 * scale
        assert abs(dx - (bx * e - e * xi(e, x_r, lo, hi))) <= 1e-6 * scale


# ----------------------------------------------------------------------------------------------
# 3. Fuzzy basis
# ----------------------------------------------------------------------------------------------


@st.composite
def fuzzy_case(draw):
    m = draw(st.integers(1, 6))
    p = draw(st.integers(2, 12))
    layout = draw(st.sampled_from(RULE_LAYOUTS))
    width = draw(st.floats(0.05, 3.0))
    big = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
    z = np.array(draw(st.lists(big, min_size=m, max_size=m)))
    center = np.array(draw(st.lists(st.floats(-1e4, 1e4), min_size=m, max_size=m)))
    half = np.array(draw(st.lists(st.floats(1e-3, 1e4), min_size=m, max_size=m)))
    return m, p, layout, width, z, center, half


@HYP
@given(fuzzy_case())
def test_fuzzy_basis_partition_of_unity(case):
    m, p, layout, width, z, center, half = case
    rules = rule_centers(layout, m, p)
    x = center + z * half
    phi = basis(x, center, half, rules, width)
    assert phi.shape == (p,)
    assert np.all(np.isfinite(phi))
    assert np.all(phi >= 0.0) and np.all(phi <= 1.0)
    assert abs(phi.sum() - 1.0) <= 1e-12
    # far outside, the weight concentrates on (one of) the nearest rule(s)
    zn = (x - center) / half
    d2 = ((zn[None, :] - rules) ** 2).sum(axis=1)
    assert phi[np.argmin(d2)] == pytest.approx(phi.max(), rel=1e-12)


@HYP
@given(
    m=st.integers(1, 5),
    p=st.integers(2, 9),
    layout=st.sampled_from(RULE_LAYOUTS),
    width=st.floats(0.5, 2.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_fuzzy_basis_matches_eq18_directly(m, p, layout, width, seed):
    """Inside the operating range, compare with (18) evaluated naively (products over sums)."""
    rng = np.random.default_rng(seed)
    rules = rule_centers(layout, m, p)
    center = rng.uniform(-100, 100, m)
    half = rng.uniform(0.1, 10, m)
    z = rng.uniform(-2, 2, m)
    x = center + z * half
    mu = np.exp(-(((z[None, :] - rules) / width) ** 2))  # mu_{F_j^l}(x_j)
    num = mu.prod(axis=1)
    ref = num / num.sum()
    np.testing.assert_allclose(basis(x, center, half, rules, width), ref, rtol=1e-11, atol=1e-300)


def test_fuzzy_basis_at_offsets_equals_basis_into():
    rng = np.random.default_rng(3)
    for m, p, layout in [(3, 7, "halton"), (4, 9, "halton"), (3, 5, "diagonal"), (1, 3, "diagonal")]:
        rules = rule_centers(layout, m + 2, p)  # extra columns must be ignored
        for _ in range(20):
            center = rng.uniform(-1e3, 1e3, m)
            half = rng.uniform(0.1, 1e3, m)
            x = center + rng.uniform(-5, 5, m) * half
            out1 = np.empty(p)
            basis_into(x, center, half, rules, 0.7, out1)
            # pack into longer arrays at offsets
            x0, c0, h0 = 2, 3, 3 + m + 1
            big_x = np.full(m + 5, np.nan)
            big_x[x0 : x0 + m] = x
            scale = np.full(h0 + m + 2, np.nan)
            scale[c0 : c0 + m] = center
            scale[h0 : h0 + m] = 1.0 / half
            out2 = np.empty(p)
            basis_at(big_x, x0, m, scale, c0, h0, rules, p, 0.7, out2)
            np.testing.assert_allclose(out2, out1, rtol=1e-15, atol=0.0)
            np.testing.assert_allclose(out1, basis(x, center, half, rules[:, :m], 0.7), rtol=1e-15, atol=0.0)


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 8])
@pytest.mark.parametrize("p", [2, 5, 9, 16])
def test_rule_centers_layouts(m, p):
    h = rule_centers("halton", m, p)
    assert h.shape == (p, m)
    assert np.all(h[0] == 0.0)  # the origin first
    assert np.all(h >= -1.0) and np.all(h <= 1.0)
    # the other rows are the Halton points 1..p-1 (scipy's unscrambled sequence) mapped to [-1, 1]
    # (with one input the base-2 point 1/2 maps onto the origin and is skipped)
    ref = 2.0 * qmc.Halton(d=m, scramble=False).random(p + 1) - 1.0
    ref = ref[1:p] if m > 1 else ref[2 : p + 1]
    np.testing.assert_allclose(h[1:], ref, rtol=0, atol=1e-15)
    d = rule_centers("diagonal", m, p)
    assert d.shape == (p, m)
    assert np.all(d == d[:, :1])  # each row constant
    np.testing.assert_allclose(d[:, 0], np.linspace(-1, 1, p), rtol=0, atol=1e-15)
    if m >= 2:
        assert len({tuple(r) for r in h}) == p  # distinct rules


def test_rule_centers_halton_distinct_for_one_input():
    h = rule_centers("halton", 1, 5)
    assert len({tuple(r) for r in h}) == 5


def test_rule_centers_unknown_layout():
    with pytest.raises(ValueError, match="layout"):
        rule_centers("grid", 3, 5)


# ----------------------------------------------------------------------------------------------
# 4. Robust term, Lemma 4, leakage
# ----------------------------------------------------------------------------------------------


@HYP
@given(
    q=st.floats(-1e100, 1e100, allow_nan=False),
    v=st.floats(1e-100, 1e100, allow_nan=False, allow_subnormal=False),
)
def test_lemma4(q, v):
    gap = lemma4_gap(q, v)
    slack = 4 * EPS * abs(q)  # rounding of |q| - q^2/sqrt(q^2 + v^2) when v << |q|
    assert -slack <= gap <= v + slack


@HYP
@given(
    z=st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False),
    P=st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False),
    sigma=st.floats(1e-6, 1e3),
)
def test_robust_term_identity_and_lemma4(z, P, sigma):
    r = robust_term(z, P, sigma)
    q = z * P
    ref = q * q / math.sqrt(q * q + sigma * sigma)
    assert z * r == pytest.approx(ref, rel=1e-13, abs=1e-300)
    assert abs(r) <= abs(P) * (1 + 1e-15)  # the robust term saturates at |P|
    assert r * z >= 0.0
    # Lemma 4 through the block, for the gain P >= 0 it is used with (P = Psi^ >= 0)
    g = abs(q) - z * r
    assert -4 * EPS * abs(q) <= g <= sigma + 4 * EPS * abs(q)


def test_robust_term_degenerate():
    assert robust_term(0.0, 3.0, 0.0) == 0.0
    assert robust_term(2.0, 0.0, 0.0) == 0.0
    assert robust_term(0.0, 0.0, 0.0) == 0.0
    assert robust_term(0.0, 5.0, 1e-3) == 0.0
    # sigma = 0 is the discontinuous limit z P^2/|z P| = sign(z) |P|
    assert robust_term(1e-3, 2.0, 0.0) == pytest.approx(2.0, rel=1e-15)
    assert robust_term(-1e-3, -2.0, 0.0) == pytest.approx(-2.0, rel=1e-15)
    # (z P)^2 overflows: the term is its limit |P| sign(z), not 0 or NaN
    assert robust_term(1e200, 2.0, 1e-3) == 2.0
    assert robust_term(-1e200, 2.0, 1e-3) == -2.0
    assert robust_term(1e200, -2.0, 1e-3) == 2.0
    assert math.isnan(robust_term(math.nan, 2.0, 1e-3))
    # an infinite z (beta at a bound of its box, where the barrier laws are undefined) stays NaN
    assert math.isnan(robust_term(math.inf, 2.0, 1e-3))


def test_robust_term_where_the_squares_underflow():
    """(zP)^2 + sigma^2 underflows to 0 below ~1e-162; the term is still zP^2/|(zP, sigma)|."""
    assert robust_term(1e-200, 1.0, 0.0) == pytest.approx(1.0)  # sigma = 0: |P| sign(z)
    assert robust_term(-1e-200, 3.0, 0.0) == pytest.approx(-3.0)
    assert robust_term(1e-200, 1.0, 1e-200) == pytest.approx(1.0 / math.sqrt(2.0))  # |(q, sigma)| = sqrt(2) q
    assert robust_term(0.0, 5.0, 0.0) == 0.0


def test_leakage_forms():
    a, c, const, floor = 0.1, 1.0, 0.07, 0.05
    for t in np.linspace(0.0, 400.0, 401):
        s = c / (a + t * t)
        assert leakage(t, LEAKAGE_INTEGRABLE, a, c, const, floor) == pytest.approx(s, rel=1e-15)
        assert leakage(t, LEAKAGE_CONSTANT, a, c, const, floor) == const
        assert leakage(t, LEAKAGE_FLOOR, a, c, const, floor) == pytest.approx(max(s, floor), rel=1e-15)
    assert robust.LEAKAGE_KINDS == {"integrable": 0, "constant": 1, "integrable_floor": 2}
    # (25): int_0^inf sigma < inf for the integrable form: c pi / (2 sqrt(a))
    for a, c in [(0.1, 1.0), (1.0, 0.3), (25.0, 2.0)]:
        args = (LEAKAGE_INTEGRABLE, a, c, 0.0, 0.0)
        val, _ = quad(leakage, 0.0, math.inf, args=args, epsrel=1e-12)
        assert val == pytest.approx(c * math.pi / (2 * math.sqrt(a)), rel=1e-9)
        # and the partial integrals stay below it
        for T in (1.0, 10.0, 400.0):
            part, _ = quad(leakage, 0.0, T, args=args, epsrel=1e-12)
            assert part == pytest.approx(c / math.sqrt(a) * math.atan(T / math.sqrt(a)), rel=1e-9)
            assert part < c * math.pi / (2 * math.sqrt(a))


# ----------------------------------------------------------------------------------------------
# 5. DSC filters (31)-(33)
# ----------------------------------------------------------------------------------------------


def test_dsc_rate_without_robust_term():
    rng = np.random.default_rng(5)
    for _ in range(200):
        x_c, x_cmd = rng.uniform(-10, 10, 2)
        tau = rng.uniform(0.01, 2.0)
        sigma = rng.uniform(1e-3, 1.0)
        assert dsc_rate(x_c, x_cmd, tau, 0.0, sigma) == pytest.approx(-(x_c - x_cmd) / tau, rel=1e-14)
        # with U: the printed form of (31): tau x_c' = -y - tau y U^2/sqrt(y^2 U^2 + sigma^2)
        U = rng.uniform(0.0, 5.0)
        y = x_c - x_cmd
        ref = (-y - tau * y * U * U / math.sqrt(y * y * U * U + sigma * sigma)) / tau
        assert dsc_rate(x_c, x_cmd, tau, U, sigma) == pytest.approx(ref, rel=1e-13)


@pytest.mark.parametrize("tau", [0.05, 0.5])
def test_dsc_filter_step_response(tau):
    t = np.linspace(0.0, 8 * tau, 201)
    sol = solve_ivp(
        lambda _t, x: [dsc_rate(x[0], 1.0, tau, 0.0, 1.0)], (0, t[-1]), [0.0], t_eval=t, rtol=1e-12, atol=1e-14,
        method="DOP853",
    )  # fmt: skip
    np.testing.assert_allclose(sol.y[0], 1.0 - np.exp(-t / tau), rtol=0, atol=1e-9)


def _dsc_error(tau, U, sigma, t):
    sol = solve_ivp(
        lambda _t, x: [dsc_rate(x[0], 1.0, tau, U, sigma)], (0, t[-1]), [0.0], t_eval=t, rtol=1e-10, atol=1e-12,
        method="Radau",
    )  # fmt: skip
    return np.abs(sol.y[0] - 1.0)


def test_dsc_filter_robust_term_speeds_convergence():
    """The robust term only adds damping: |y| is pointwise smaller with U > 0, and smaller still as sigma
    decreases (the term y U^2/sqrt(y^2 U^2 + sigma^2) grows as sigma shrinks, comparison principle);
    as sigma -> 0 the filter approaches y' = -y/tau - U sign(y), which reaches 0 at t* = tau ln(1 + 1/(U tau))."""
    tau, U = 0.5, 2.0
    t = np.linspace(0.0, 3.0, 301)
    base = _dsc_error(tau, 0.0, 1.0, t)
    prev = base
    for sigma in (1.0, 0.1, 1e-2, 1e-4):
        y = _dsc_error(tau, U, sigma, t)
        assert np.all(y <= prev + 1e-8)
        assert np.all(y[1:] < base[1:])
        prev = y
    # time to reach |y| < 0.05: strictly faster
    reach = lambda y: t[np.argmax(y < 0.05)]
    assert reach(prev) < 0.5 * reach(base)
    # sigma -> 0 limit: sliding to zero in finite time
    t_star = tau * math.log(1 + 1 / (U * tau))
    limit = np.where(t < t_star, (1 + U * tau) * np.exp(-t / tau) - U * tau, 0.0)
    assert np.max(np.abs(prev - limit)) < 1e-3


# ----------------------------------------------------------------------------------------------
# 6. Reference filters (D7)
# ----------------------------------------------------------------------------------------------


def _integrate_reference(ref: ReferenceFilter, t: np.ndarray, k: int = 0):
    """Integrate reference_rhs with the filter state stored at offset k of a larger vector."""
    rp = ref.pack()
    order = ref.order
    n = k + order + 2

    def f(_t, y):
        x = np.full(n, np.nan)
        x[k : k + order] = y
        out = np.full(n, np.nan)
        reference_rhs(x, k, rp, out)
        assert np.all(np.isnan(out[:k])) and np.all(np.isnan(out[k + order :]))  # writes only its slice
        return out[k : k + order].copy()

    sol = solve_ivp(
        f, (0, t[-1]), ref.initial_state(), t_eval=t, rtol=1e-12, atol=1e-13 * abs(ref.target), method="DOP853"
    )
    assert sol.success
    return sol.y


def _rel_close(a, b, rel):
    scale = np.max(np.abs(b))
    assert np.max(np.abs(a - b)) <= rel * scale, np.max(np.abs(a - b)) / scale


@pytest.mark.parametrize(
    "ref",
    [
        ReferenceFilter(7700.0, 8700.0, 0.03, 0.95, 2),
        ReferenceFilter(88000.0, 91000.0, 0.03, 0.95, 2),
        ReferenceFilter(7700.0, 8700.0, 0.03, 0.95, 3, 1.0),
        ReferenceFilter(88000.0, 91000.0, 0.03, 0.95, 3, 2.5),
    ],
)
def test_reference_filter_integration_matches_step_response(ref):
    t = np.linspace(0.0, 400.0, 161)
    y = _integrate_reference(ref, t, k=3)
    an = step_response(ref, t)
    assert an.shape == (3, t.size)
    _rel_close(y[0], an[0], 1e-10)
    _rel_close(y[1], an[1], 1e-8)
    if ref.order == 3:
        _rel_close(y[2], an[2], 1e-8)
    else:
        # order 2: r'' is what reference_rhs returns
        rp = ref.pack()
        acc = np.array([reference_rhs(y[:, j].copy(), 0, rp, np.empty(2)) for j in range(t.size)])
        _rel_close(acc, an[2], 1e-8)
    # settles at the target
    assert an[0, -1] == pytest.approx(ref.target, abs=1e-3 * abs(ref.target - ref.start))


def test_reference_initial_acceleration():
    alt = ReferenceFilter(88000.0, 91000.0, 0.03, 0.95, 2)
    out = np.empty(2)
    acc = reference_rhs(alt.initial_state(), 0, alt.pack(), out)
    assert acc == pytest.approx(2.7, rel=1e-12)
    assert step_response(alt, 0.0)[2, 0] == pytest.approx(0.03**2 * 3000.0, rel=1e-12)
    vel = ReferenceFilter(7700.0, 8700.0, 0.03, 0.95, 2)
    assert step_response(vel, 0.0)[:, 0] == pytest.approx([7700.0, 0.0, 0.9], rel=1e-12, abs=1e-12)
    for pr in (0.5, 1.0, 3.0):
        jerk = ReferenceFilter(88000.0, 91000.0, 0.03, 0.95, 3, pr)
        out3 = np.empty(3)
        assert reference_rhs(jerk.initial_state(), 0, jerk.pack(), out3) == 0.0
        assert out3[2] == pytest.approx(0.03**2 * 0.03 * pr * 3000.0, rel=1e-12)  # r'''(0) = wn^2 p (target - start)
        assert step_response(jerk, 0.0)[:, 0] == pytest.approx([88000.0, 0.0, 0.0], abs=1e-9)


@pytest.mark.parametrize("zeta", [0.3, 0.95, 1.0, 1.5, 3.0])
@pytest.mark.parametrize("order", [2, 3])
def test_step_response_satisfies_ode(zeta, order):
    """Finite differences of r (5-point stencils around 40 sample times) give r', r'', and the returned
    [r, r', r''] satisfy the filter ODE."""
    ref = ReferenceFilter(100.0, 160.0, 0.2, zeta, order, 1.7)
    wn, p = ref.omega_n_rad_s, ref.pole_ratio * ref.omega_n_rad_s
    dt = 1e-3
    tk = np.linspace(0.5, 60.0, 20)
    t = (tk[:, None] + dt * np.arange(-2, 3)[None, :]).ravel()
    r, dr, ddr = (a.reshape(tk.size, 5) for a in step_response(ref, t))
    fd1 = (r[:, 3] - r[:, 1]) / (2 * dt)
    fd2 = (r[:, 3] - 2 * r[:, 2] + r[:, 1]) / dt**2
    _rel_close(fd1, dr[:, 2], 2e-6)
    _rel_close(fd2, ddr[:, 2], 2e-6)
    _rel_close((dr[:, 3] - dr[:, 1]) / (2 * dt), ddr[:, 2], 2e-6)
    e = r[:, 2] - ref.target
    if order == 2:
        resid = ddr[:, 2] + 2 * zeta * wn * dr[:, 2] + wn * wn * e
        assert np.max(np.abs(resid)) <= 1e-12 * wn * wn * 60.0
    else:
        dddr = (ddr[:, 3] - ddr[:, 1]) / (2 * dt)
        resid = dddr + (2 * zeta * wn + p) * ddr[:, 2] + (wn * wn + 2 * zeta * wn * p) * dr[:, 2] + wn * wn * p * e
        assert np.max(np.abs(resid)) <= 1e-6 * wn * wn * p * 60.0
    # initial conditions: at rest at start
    r0 = step_response(ref, 0.0)[:, 0]
    assert r0[0] == pytest.approx(100.0, abs=1e-12) and r0[1] == pytest.approx(0.0, abs=1e-12)


def test_step_response_continuous_across_critical_damping():
    t = np.linspace(0, 200, 201)
    crit = step_response(ReferenceFilter(0.0, 1.0, 0.05, 1.0), t)
    for z in (1 - 1e-7, 1 + 1e-7):
        near = step_response(ReferenceFilter(0.0, 1.0, 0.05, z), t)
        for j in range(3):
            _rel_close(near[j], crit[j], 1e-5)


@pytest.mark.parametrize(
    "field,kwargs",
    [
        ("start", dict(start=math.nan, target=1.0)),
        ("target", dict(start=0.0, target=math.inf)),
        ("target", dict(start=0.0, target="8700")),
        ("start", dict(start=True, target=1.0)),
        ("omega_n_rad_s", dict(start=0.0, target=1.0, omega_n_rad_s=0.0)),
        ("omega_n_rad_s", dict(start=0.0, target=1.0, omega_n_rad_s=-0.03)),
        ("zeta", dict(start=0.0, target=1.0, zeta=0.0)),
        ("zeta", dict(start=0.0, target=1.0, zeta=math.nan)),
        ("order", dict(start=0.0, target=1.0, order=4)),
        ("order", dict(start=0.0, target=1.0, order=1)),
        ("pole_ratio", dict(start=0.0, target=1.0, order=3, pole_ratio=0.0)),
        ("pole_ratio", dict(start=0.0, target=1.0, order=3, pole_ratio=-math.inf)),
    ],
)
def test_reference_filter_validation(field, kwargs):
    with pytest.raises(InputError, match=field):
        ReferenceFilter(**kwargs)


def test_reference_filter_float_order():
    try:
        ref = ReferenceFilter(0.0, 1.0, order=2.0)
    except InputError:
        return
    assert ref.initial_state().shape == (2,)
