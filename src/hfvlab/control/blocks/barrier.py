"""Asymmetric integral barrier Lyapunov functions (20), (28), (39), (44), (48) and their terms.

For a state x = x_r + e constrained to lo < x < hi, with x_r the reference (V_r, h_r) or the filter
output (gamma_c, alpha_c, Q_c), the paper's IBLF is

    L(e, x_r) = int_0^e (hi - lo)^2 t / ((hi - t - x_r)(t + x_r - lo)) dt          (20)

(the paper's -k_{x,2} < x < k_{x,1} reads lo = -k_{x,2}, hi = k_{x,1}; for V and h, lo = k_2).
Its derivative (22) involves

    beta(x)   = (hi - lo)^2 / ((hi - x)(x - lo)),
    xi(e,x_r) = int_0^1 (hi - lo)^2 / ((hi - s e - x_r)(s e + x_r - lo)) ds
              = (hi - lo)/e ln[a (b + e) / (b (a - e))],   a = hi - x_r,  b = x_r - lo   (D19)

and L has the closed form L = (hi - lo) [-a ln(1 - e/a) - b ln(1 + e/b)]. Both closed forms are
evaluated through log1p(z)/z, without cancellation for small e.
"""

from __future__ import annotations

import math

from numba.extending import register_jitable


@register_jitable
def _log1p_over(z: float) -> float:
    """log(1 + z)/z, continuous at z = 0."""
    if abs(z) < 1e-5:
        return 1.0 - z * (0.5 - z * (1.0 / 3.0 - 0.25 * z))
    return math.log1p(z) / z


@register_jitable
def beta(x: float, lo: float, hi: float) -> float:
    """beta(x) = (hi - lo)^2 / ((hi - x)(x - lo)) of eq. (22); >= 4 inside the box, +inf at a bound.

    Parameters
    ----------
    x : float
        The constrained state (V [ft/s], h [ft], gamma, alpha [rad], Q [rad/s]).
    lo, hi : float
        Bounds of the open box lo < x < hi (lo = k_2 for V and h, lo = -k_2 for gamma, alpha, Q), in the
        unit of x (ft/s, ft, rad, rad/s).

    Returns
    -------
    float
        beta_x(x) [-]; +inf on or outside a bound.

    References
    ----------
    Lv et al., eqs. (22), (29), (40).
    """
    d = (hi - x) * (x - lo)
    if d <= 0.0:
        return math.inf
    w = hi - lo
    return w * w / d


@register_jitable
def xi(e: float, x_r: float, lo: float, hi: float) -> float:
    """xi(e, x_r) of eq. (22) in closed form (D19); tends to beta(x_r) as e -> 0.

    Parameters
    ----------
    e : float
        Error x - x_r, in the unit of x; x_r + e must lie inside the box.
    x_r : float
        Reference or filter output (V_r, h_r, gamma_c, alpha_c, Q_c), inside the box.
    lo, hi : float
        Bounds of the open box lo < x < hi (lo = k_2 for V and h, lo = -k_2 for gamma, alpha, Q), in the
        unit of x (ft/s, ft, rad, rad/s).

    Returns
    -------
    float
        xi = int_0^1 (hi - lo)^2 / ((hi - s e - x_r)(s e + x_r - lo)) ds [-].

    References
    ----------
    Lv et al., eqs. (22), (29), (40).
    """
    a = hi - x_r
    b = x_r - lo
    return (hi - lo) * (_log1p_over(e / b) / b + _log1p_over(-e / a) / a)


@register_jitable
def iblf(e: float, x_r: float, lo: float, hi: float) -> float:
    """The IBLF value L(e, x_r) of eqs. (20)/(28)/(39)/(44)/(48) in closed form; +inf outside the box.

    Parameters
    ----------
    e : float
        Error x - x_r, in the unit of x.
    x_r : float
        Reference or filter output, inside the box.
    lo, hi : float
        Bounds of the open box lo < x < hi (lo = k_2 for V and h, lo = -k_2 for gamma, alpha, Q), in the
        unit of x (ft/s, ft, rad, rad/s).

    Returns
    -------
    float
        L(e, x_r) >= e^2 / 2, in the unit of x squared; +inf when x_r + e is on or outside a bound.

    References
    ----------
    Lv et al., eqs. (20), (28), (39), (44), (48).
    """
    a = hi - x_r
    b = x_r - lo
    if e >= a or e <= -b:
        return math.inf
    # -a ln(1 - e/a) - b ln(1 + e/b) = e^2 (1/a + 1/b)/2 + ..., written without cancellation:
    u = -e / a
    v = e / b
    return (hi - lo) * (-a * _log1p_minus(u) - b * _log1p_minus(v))


@register_jitable
def _log1p_minus(z: float) -> float:
    """log(1 + z) - z, accurate for small z (the linear terms of the IBLF cancel exactly)."""
    if abs(z) < 1e-3:
        z2 = z * z
        return z2 * (-0.5 + z * (1.0 / 3.0 + z * (-0.25 + z * (0.2 - z / 6.0))))
    return math.log1p(z) - z


def lemma5_bound(e: float, x_r: float, lo: float, hi: float) -> float:
    """Right-hand side of Lemma 5, eq. (21): (hi - lo)^2 e^2 / ((hi - x)(x - lo)) = beta(x) e^2.

    Parameters
    ----------
    e : float
        Error x - x_r, in the unit of x.
    x_r : float
        Reference or filter output; x = x_r + e.
    lo, hi : float
        Bounds of the open box lo < x < hi (lo = k_2 for V and h, lo = -k_2 for gamma, alpha, Q), in the
        unit of x (ft/s, ft, rad, rad/s).

    Returns
    -------
    float
        beta(x_r + e) e^2, an upper bound of :func:`iblf` (unit of x squared).

    References
    ----------
    Lv et al., Lemma 5, eq. (21).
    """
    return beta(x_r + e, lo, hi) * e * e
