"""Smooth robust terms, leakage sigma(t) and the dynamic-surface filters (25), (31)-(33), Lemma 4.

- The robust term of the control laws (25), (36), (41), (45), (49)::

      r(z, P, sigma) = z P^2 / sqrt(z^2 P^2 + sigma^2),   z = beta x~,  P = Psi^

  so that z r = q^2/sqrt(q^2 + sigma^2) with q = z P, and Lemma 4 gives
  0 <= |q| - q^2/sqrt(q^2 + sigma^2) <= sigma.
- The first-order DSC filters (31)-(33)::

      tau x_c' = -y - tau y U^2 / sqrt(y^2 U^2 + sigma^2),   y = x_c - x_cmd,   U = Upsilon^

- The leakage / smoothing function sigma(t): integrable c/(a + t^2) as printed, a constant (CCB, CUB),
  or the integrable form with a floor (D24).
"""

from __future__ import annotations

import math
import sys

from numba.extending import register_jitable

_FLOAT_MAX = sys.float_info.max

LEAKAGE_INTEGRABLE = 0
LEAKAGE_CONSTANT = 1
LEAKAGE_FLOOR = 2
LEAKAGE_KINDS = {"integrable": LEAKAGE_INTEGRABLE, "constant": LEAKAGE_CONSTANT, "integrable_floor": LEAKAGE_FLOOR}


@register_jitable
def robust_term(z: float, P: float, sigma: float) -> float:
    """z P^2 / sqrt(z^2 P^2 + sigma^2); 0 when both z P and sigma vanish, |P| sign(z) when (z P)^2 overflows
    (NaN for an infinite z).

    Parameters
    ----------
    z : float
        beta_x x~ (or the boundary-layer error y_z for the filters), in the unit of the channel's error.
    P : float
        Estimate Psi^_x (or Upsilon^_z).
    sigma : float
        Smoothing sigma(t) > 0.

    Returns
    -------
    float
        The robust term, -> P sign(z) as sigma -> 0.

    References
    ----------
    Lv et al., eqs. (25), (31)-(33), (36), (41), (45), (49).
    """
    q = z * P
    d2 = q * q + sigma * sigma
    if d2 == 0.0:  # both vanish, or their squares underflow: hypot keeps the ratio (0 only for q = sigma = 0)
        h = math.hypot(q, sigma)
        return 0.0 if h == 0.0 else (q / h) * P
    if d2 > _FLOAT_MAX and abs(q) <= _FLOAT_MAX:  # q^2 overflows: the term is |P| sign(z) to double precision
        return math.copysign(P, q * P)
    # (an infinite z - beta at a bound of its box, where the barrier laws are undefined - gives NaN)
    # q P sqrt(d2) / d2: the square root and the division both start from d2, so the two longest
    # operations of the controller's chain of dependent steps overlap instead of following each other
    return (q * P / d2) * math.sqrt(d2)


def lemma4_gap(q: float, v: float) -> float:
    """|q| - q^2/sqrt(q^2 + v^2), which Lemma 4 bounds by [0, v].

    Parameters
    ----------
    q : float
        Any real number.
    v : float
        v > 0.

    Returns
    -------
    float
        The gap, in [0, v].

    References
    ----------
    Lv et al., Lemma 4.
    """
    return abs(q) - q * q / math.sqrt(q * q + v * v)


@register_jitable
def leakage(t: float, kind: int, a: float, c: float, constant: float, floor: float) -> float:
    """sigma(t): c/(a + t^2) (integrable), a constant, or max(c/(a + t^2), floor).

    Parameters
    ----------
    t : float
        Time [s].
    kind : int
        ``LEAKAGE_INTEGRABLE``, ``LEAKAGE_CONSTANT`` or ``LEAKAGE_FLOOR``.
    a : float
        a [s^2] of c/(a + t^2) (paper: 0.1).
    c : float
        c [s^2] of c/(a + t^2) (paper: 1).
    constant : float
        The constant sigma of ``LEAKAGE_CONSTANT``.
    floor : float
        Lower bound of ``LEAKAGE_FLOOR``.

    Returns
    -------
    float
        sigma(t) [-].

    References
    ----------
    Lv et al., eq. (25) (sigma with int_0^t sigma < inf) and Section V (sigma = 1/(0.1 + t^2)).
    """
    if kind == LEAKAGE_CONSTANT:
        return constant
    s = c / (a + t * t)
    if kind == LEAKAGE_FLOOR and s < floor:
        return floor
    return s


@register_jitable
def dsc_rate(x_c: float, x_cmd: float, tau: float, U: float, sigma: float) -> float:
    """x_c' of the dynamic-surface filters (31)-(33): -y/tau - y U^2/sqrt(y^2 U^2 + sigma^2).

    Parameters
    ----------
    x_c : float
        Filter output gamma_c [rad], alpha_c [rad] or Q_c [rad/s].
    x_cmd : float
        Virtual command the filter follows (same unit); y = x_c - x_cmd.
    tau : float
        Time constant tau_z [s] > 0.
    U : float
        Estimate Upsilon^_z.
    sigma : float
        Smoothing sigma(t).

    Returns
    -------
    float
        x_c' [rad/s or rad/s^2].

    References
    ----------
    Lv et al., eqs. (31)-(33).
    """
    y = x_c - x_cmd
    return -y / tau - robust_term(y, U, sigma)
