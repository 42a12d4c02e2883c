"""Nussbaum functions: the proposed family (15)-(16) and the conventional w^2 cos(w).

The proposed functions of Lv et al. are

    N_i(w) = (mu(w) sin(2^i w) + 2^i w cos(2^i w)) exp(w^2),  mu(w) = 2 w^2 + 1,   i = 1..4   (15)

with the closed-form integral

    int_0^w N_i(t) dt = sin(2^i w) w exp(w^2).                                             (16)

Lemma 1 (property 4) and Lemma 2 concern Theta_i(w) = s_i sin(2^i w); :func:`theta` and
:func:`lemma2_interval` expose them for testing. exp(w^2) overflows near |w| = 26.6 (D20); the
simulator stops a run whose argument leaves a safe range.
"""

from __future__ import annotations

import math

from numba.extending import register_jitable

NUSSBAUM_PROPOSED = 0
NUSSBAUM_CONVENTIONAL = 1
NUSSBAUM_NONE = 2
NUSSBAUM_KINDS = {"proposed": NUSSBAUM_PROPOSED, "conventional": NUSSBAUM_CONVENTIONAL, "none": NUSSBAUM_NONE}


@register_jitable
def proposed(i: int, w: float) -> float:
    """N_i(w) of eq. (15), i in 1..4.

    Parameters
    ----------
    i : int
        Channel 1..4 (frequency 2^i).
    w : float
        Nussbaum argument omega_i [-]; exp(w^2) overflows near |w| = 26.6.

    Returns
    -------
    float
        (mu(w) sin(2^i w) + 2^i w cos(2^i w)) exp(w^2), mu(w) = 2 w^2 + 1.

    References
    ----------
    Lv et al., eq. (15).
    """
    k = 2.0**i
    return ((2.0 * w * w + 1.0) * math.sin(k * w) + k * w * math.cos(k * w)) * math.exp(w * w)


@register_jitable
def proposed_integral(i: int, w: float) -> float:
    """int_0^w N_i(t) dt = sin(2^i w) w exp(w^2), eq. (16).

    Parameters
    ----------
    i : int
        Channel 1..4.
    w : float
        Upper limit omega_i [-].

    Returns
    -------
    float
        The integral of :func:`proposed` from 0 to ``w``.

    References
    ----------
    Lv et al., eq. (16).
    """
    return math.sin(2.0**i * w) * w * math.exp(w * w)


@register_jitable
def conventional(w: float) -> float:
    """The conventional Nussbaum function N(w) = w^2 cos(w) used by the CCB baseline (D14).

    Parameters
    ----------
    w : float
        Nussbaum argument omega [-].

    Returns
    -------
    float
        w^2 cos(w).
    """
    return w * w * math.cos(w)


@register_jitable
def conventional_integral(w: float) -> float:
    """int_0^w t^2 cos(t) dt = w^2 sin(w) + 2 w cos(w) - 2 sin(w).

    Parameters
    ----------
    w : float
        Upper limit omega [-].

    Returns
    -------
    float
        The integral of :func:`conventional` from 0 to ``w``.
    """
    return w * w * math.sin(w) + 2.0 * w * math.cos(w) - 2.0 * math.sin(w)


@register_jitable
def nussbaum(kind: int, i: int, w: float, nominal_sign: float) -> float:
    """The gain N(w) a channel applies: proposed N_i, conventional, or a known sign (``none``).

    Parameters
    ----------
    kind : int
        ``NUSSBAUM_PROPOSED``, ``NUSSBAUM_CONVENTIONAL`` or ``NUSSBAUM_NONE``.
    i : int
        Channel 1..4 (used by the proposed family only).
    w : float
        Nussbaum argument omega_i [-].
    nominal_sign : float
        Returned unchanged for ``NUSSBAUM_NONE`` (the assumed sign s_i, +1 or -1).

    Returns
    -------
    float
        N_i(w) of eq. (15), w^2 cos(w), or ``nominal_sign``.

    References
    ----------
    Lv et al., eq. (15); control laws (25), (41), (45), (49).
    """
    if kind == NUSSBAUM_PROPOSED:
        return proposed(i, w)
    if kind == NUSSBAUM_CONVENTIONAL:
        return conventional(w)
    return nominal_sign


def theta(i: int, s: float, w: float) -> float:
    """Theta_i(w) = s_i sin(2^i w) of Lemma 1.

    Parameters
    ----------
    i : int
        Channel 1..4.
    s : float
        Control direction s_i (+1 or -1).
    w : float
        Argument omega [-].

    Returns
    -------
    float
        s sin(2^i w).

    References
    ----------
    Lv et al., Lemma 1 (property 3).
    """
    return s * math.sin(2.0**i * w)


def lemma2_offset(signs: tuple[int, int, int, int]) -> float:
    """vartheta = sum_{i=1}^{4} 2^{-1-i} (s_i + 1) pi of Lemma 2.

    Parameters
    ----------
    signs : 4 ints
        s_1..s_4, each +1 or -1.

    Returns
    -------
    float
        The offset vartheta [-].

    References
    ----------
    Lv et al., Lemma 2.
    """
    return sum(2.0 ** (-1 - i) * (s + 1) * math.pi for i, s in enumerate(signs, start=1))


def lemma2_interval(signs: tuple[int, int, int, int], n: int) -> tuple[float, float, float]:
    """Lemma 2's interval [n pi + vartheta, n pi + vartheta + 2 bar_vartheta] and its midpoint.

    On this interval every Theta_i(w) = s_i sin(2^i w) is <= 0, and at the midpoint each is <= -1/8.

    Parameters
    ----------
    signs : 4 ints
        s_1..s_4, each +1 or -1.
    n : int
        Interval index n (the paper's n >= n_0).

    Returns
    -------
    lo, hi, mid : float
        n pi + vartheta, lo + 2 bar_vartheta and lo + bar_vartheta, with bar_vartheta = pi / 32.

    References
    ----------
    Lv et al., Lemma 2.
    """
    bar = 2.0**-5 * math.pi
    lo = n * math.pi + lemma2_offset(signs)
    return lo, lo + 2.0 * bar, lo + bar
