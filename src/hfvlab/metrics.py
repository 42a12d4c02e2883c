"""Performance indices of Section V (D22), constraint margins and tail errors.

- IAE = int |e| dt, ITAE = int t |e| dt, RMSE = (1/T int e^2 dt)^(1/2) for V~ [ft/s] and h~ [ft];
- MACA = (1/T) int |u| dt and (1/T) int |u'| dt for Phi and de [deg], on the applied (saturated)
  inputs; the rate index is the total variation of the sampled input over T, so it depends on dt
  once the robust terms chatter (D8);
- closest approach of every state to each bound of its box;
- RMS of a signal over any time window (e.g. the tail of a run);
- the rate indices of the inputs' means over fixed windows (:func:`windowed_rate`, :func:`rate_indices`): the
  total variation of the input averaged over consecutive windows of :data:`RATE_WINDOW_S`, which does not depend
  on the integration step (the wiggles a fixed step leaves in a steep robust term average out in a window).

The integration loop calls :func:`accumulate` at every accepted step (trapezoidal rule between
steps; the layout of its accumulators, :data:`ACCUMULATORS`, is declared here);
:func:`indices_from_samples` recomputes the indices from recorded samples as an independent check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from .flat import FlatLayout

__all__ = ["METRIC_KEYS", "ACCUMULATORS", "accumulate", "indices_from_accumulators", "indices_from_samples",
           "margins_from_accumulators", "tail_rms", "window_means", "windowed_rate", "rate_indices", "RATE_KEYS",
           "RATE_WINDOW_S"]  # fmt: skip

METRIC_KEYS = (
    "IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h",
    "MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg",
)  # fmt: skip
_BOUND_NAMES = (("V", "ft/s", 1.0), ("h", "ft", 1.0), ("gamma", "deg", 180 / math.pi), ("alpha", "deg", 180 / math.pi),
                ("Q", "deg/s", 180 / math.pi))  # fmt: skip

ACCUMULATORS = FlatLayout(
    "metric accumulators",
    [
        ("IAE_V", 1, "ft"), ("ITAE_V", 1, "ft s"), ("ISE_V", 1, "ft^2/s"),
        ("IAE_h", 1, "ft s"), ("ITAE_h", 1, "ft s^2"), ("ISE_h", 1, "ft^2 s"),
        ("INT_Phi", 1, "s"), ("TV_Phi", 1, "-"), ("INT_de", 1, "rad s"), ("TV_de", 1, "rad"),
        ("min_lo", 5, ("ft/s", "ft", "rad", "rad", "rad/s")), ("min_hi", 5, ("ft/s", "ft", "rad", "rad", "rad/s")),
        ("t_last", 1, "s"),
        ("prev", 5, "-", ("prev |e_V|", "prev |e_h|", "prev Phi", "prev de", "prev t")),
    ],
)  # fmt: skip
"""What the integration loop accumulates at every accepted step (owned here; the loop only calls :func:`accumulate`)."""
_A = ACCUMULATORS.at


@register_jitable
def accumulate(acc: np.ndarray, first: bool, t: float, e_V: float, e_h: float, Phi: float, de: float,
               x: np.ndarray, box: np.ndarray) -> None:  # fmt: skip
    """Add the step ending at ``t`` to the D22 integrals (trapezoidal rule), the inputs' total variation
    and the closest approach of V, h, gamma, alpha, Q (``x[:5]``) to their box ``box`` (5, 2).

    Parameters
    ----------
    acc : ndarray, shape (ACCUMULATORS.size,)
        The accumulators (zero before the first call, which only records the initial point).
    first : bool
        The first point of the run.
    t : float
        Time [s].
    e_V, e_h : float
        Tracking errors V - V_r [ft/s] and h - h_r [ft].
    Phi, de : float
        Applied fuel equivalence ratio [-] and elevator [rad].
    x : ndarray
        Closed-loop state (its first five elements are V, h, gamma, alpha, Q).
    box : ndarray, shape (5, 2)
        (lo, hi) of the constraint box.
    """
    eV = abs(e_V)
    eh = abs(e_h)
    if not first:
        t0 = acc[_A.prev + 4]
        dt = t - t0
        a_eV, a_eh, a_Phi, a_de = acc[_A.prev], acc[_A.prev + 1], acc[_A.prev + 2], acc[_A.prev + 3]
        acc[_A.IAE_V] += 0.5 * dt * (a_eV + eV)
        acc[_A.ITAE_V] += 0.5 * dt * (t0 * a_eV + t * eV)
        acc[_A.ISE_V] += 0.5 * dt * (a_eV * a_eV + eV * eV)
        acc[_A.IAE_h] += 0.5 * dt * (a_eh + eh)
        acc[_A.ITAE_h] += 0.5 * dt * (t0 * a_eh + t * eh)
        acc[_A.ISE_h] += 0.5 * dt * (a_eh * a_eh + eh * eh)
        acc[_A.INT_Phi] += 0.5 * dt * (abs(a_Phi) + abs(Phi))
        acc[_A.TV_Phi] += abs(Phi - a_Phi)
        acc[_A.INT_de] += 0.5 * dt * (abs(a_de) + abs(de))
        acc[_A.TV_de] += abs(de - a_de)
    for c in range(5):
        lo = x[c] - box[c, 0]
        hi = box[c, 1] - x[c]
        if first or lo < acc[_A.min_lo + c]:
            acc[_A.min_lo + c] = lo
        if first or hi < acc[_A.min_hi + c]:
            acc[_A.min_hi + c] = hi
    acc[_A.prev] = eV
    acc[_A.prev + 1] = eh
    acc[_A.prev + 2] = Phi
    acc[_A.prev + 3] = de
    acc[_A.prev + 4] = t
    acc[_A.t_last] = t


def indices_from_accumulators(acc: np.ndarray, t0: float) -> dict[str, float]:
    """The D22 indices from the accumulators over [t0, t_last].

    Parameters
    ----------
    acc : ndarray, shape (ACCUMULATORS.size,)
        Accumulators written by :func:`accumulate`.
    t0 : float
        Start time of the run [s]; T = t_last - t0 normalises the RMSE and MACA indices (the ITAE
        weight is the absolute time t).

    Returns
    -------
    dict of str to float
        The :data:`METRIC_KEYS`: IAE_V [ft/s s], ITAE_V [ft/s s^2], RMSE_V [ft/s], IAE_h [ft s],
        ITAE_h [ft s^2], RMSE_h [ft], MACA_Phi [-], MACA_Phi_rate [1/s], MACA_de_deg [deg],
        MACA_de_rate_deg [deg/s]. All NaN when T <= 0.
    """
    T = float(acc[_A.t_last] - t0)
    if T <= 0.0:
        return {k: math.nan for k in METRIC_KEYS}
    deg = 180.0 / math.pi
    return {
        "IAE_V": float(acc[_A.IAE_V]),
        "ITAE_V": float(acc[_A.ITAE_V]),
        "RMSE_V": math.sqrt(acc[_A.ISE_V] / T),
        "IAE_h": float(acc[_A.IAE_h]),
        "ITAE_h": float(acc[_A.ITAE_h]),
        "RMSE_h": math.sqrt(acc[_A.ISE_h] / T),
        "MACA_Phi": float(acc[_A.INT_Phi] / T),
        "MACA_Phi_rate": float(acc[_A.TV_Phi] / T),
        "MACA_de_deg": float(acc[_A.INT_de] / T * deg),
        "MACA_de_rate_deg": float(acc[_A.TV_de] / T * deg),
    }


def indices_from_samples(t: np.ndarray, e_V: np.ndarray, e_h: np.ndarray, Phi: np.ndarray, de_rad: np.ndarray
                         ) -> dict[str, float]:  # fmt: skip
    """The D22 indices from sampled signals (trapezoidal rule; total variation for the rates).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], increasing (T = t[-1] - t[0] normalises; ITAE weights by t itself).
    e_V : ndarray, shape (T,)
        Velocity error V - V_r [ft/s].
    e_h : ndarray, shape (T,)
        Altitude error h - h_r [ft].
    Phi : ndarray, shape (T,)
        Applied fuel equivalence ratio [-].
    de_rad : ndarray, shape (T,)
        Applied elevator deflection [rad].

    Returns
    -------
    dict of str to float
        The :data:`METRIC_KEYS`, in the units of :func:`indices_from_accumulators`.
    """
    T = float(t[-1] - t[0])
    deg = 180.0 / math.pi
    trap = lambda y: float(np.trapezoid(y, t))
    return {
        "IAE_V": trap(np.abs(e_V)),
        "ITAE_V": trap(t * np.abs(e_V)),
        "RMSE_V": math.sqrt(trap(e_V**2) / T),
        "IAE_h": trap(np.abs(e_h)),
        "ITAE_h": trap(t * np.abs(e_h)),
        "RMSE_h": math.sqrt(trap(e_h**2) / T),
        "MACA_Phi": trap(np.abs(Phi)) / T,
        "MACA_Phi_rate": float(np.sum(np.abs(np.diff(Phi)))) / T,
        "MACA_de_deg": trap(np.abs(de_rad)) / T * deg,
        "MACA_de_rate_deg": float(np.sum(np.abs(np.diff(de_rad)))) / T * deg,
    }


def margins_from_accumulators(acc: np.ndarray) -> dict[str, dict[str, Any]]:
    """Closest approach to each lower and upper bound per state (negative: the bound was crossed).

    Parameters
    ----------
    acc : ndarray, shape (ACCUMULATORS.size,)
        Accumulators written by :func:`accumulate`.

    Returns
    -------
    dict
        ``{"V": {"lower": ..., "upper": ..., "unit": "ft/s"}, "h": ..., "gamma": ..., "alpha": ..., "Q": ...}``;
        min over the run of x - lo and hi - x in ft/s, ft, deg, deg, deg/s.
    """
    return {
        name: {"lower": float(acc[_A.min_lo + i] * k), "upper": float(acc[_A.min_hi + i] * k), "unit": unit}
        for i, (name, unit, k) in enumerate(_BOUND_NAMES)
    }


def tail_rms(t: np.ndarray, y: np.ndarray, t_start: float, t_end: float | None = None) -> float:
    """RMS of y over [t_start, t_end] (trapezoidal on the samples); NaN when the window is not flown.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], increasing.
    y : ndarray, shape (T,)
        Signal (any unit).
    t_start : float
        Window start [s].
    t_end : float, optional
        Window end [s]; default the last sample.

    Returns
    -------
    float
        sqrt(int y^2 dt / window length) over the samples in the window, in the unit of ``y``; NaN
        when fewer than two samples fall in it or the run ended before ``t_end``.
    """
    t = np.asarray(t)
    hi = t[-1] if t_end is None else t_end
    m = (t >= t_start) & (t <= hi)
    if m.sum() < 2 or t[-1] < hi - 1e-9:
        return math.nan
    tt, yy = t[m], np.asarray(y)[m]
    return math.sqrt(float(np.trapezoid(yy**2, tt)) / float(tt[-1] - tt[0]))


RATE_WINDOW_S = 0.1
"""Window of the step-independent rate indices [s] (:func:`rate_indices`): the inputs' content above about
1 / (2 RATE_WINDOW_S) = 5 Hz is left out, where a fixed RK4 step beyond the stability limit of the robust terms
(the velocity loop's boundary layer, eigenvalues near -5 000 1/s) oscillates from step to step."""
RATE_KEYS = ("MACA_Phi_rate_w", "MACA_de_rate_deg_w")
"""The step-independent rate indices of :func:`rate_indices`, beside Table I's ``MACA_Phi_rate``, ``MACA_de_rate_deg``."""


def window_means(t: np.ndarray, u: np.ndarray, window_s: float) -> np.ndarray:
    """Means of a sampled signal over consecutive windows [t0 + k w, t0 + (k + 1) w], k = 0 .. n - 1.

    Each mean is the exact integral of the piecewise-linear interpolant of the samples over the window, divided by
    ``w`` (n = floor((t[-1] - t0) / w); a last partial window is left out).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing, at least two.
    u : ndarray, shape (T,)
        Signal (any unit).
    window_s : float
        Window length w [s], positive.

    Returns
    -------
    ndarray, shape (n,)
        The window means, in the unit of ``u`` (empty when the signal is shorter than one window).

    Raises
    ------
    ValueError
        Fewer than two samples, times not increasing, lengths that differ, or ``window_s`` not positive.
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    if t.ndim != 1 or t.shape != u.shape or t.size < 2:
        raise ValueError(f"window_means: t and u must be 1-D of the same length, at least 2 (got {t.shape}, {u.shape})")
    if not np.all(np.diff(t) > 0.0):
        raise ValueError("window_means: t must be strictly increasing")
    if not (window_s > 0.0 and math.isfinite(window_s)):
        raise ValueError(f"window_means: window_s must be positive and finite (got {window_s})")
    n = int(math.floor((t[-1] - t[0]) / window_s * (1.0 + 1e-12)))
    if n < 1:
        return np.zeros(0)
    edges = np.minimum(t[0] + window_s * np.arange(n + 1), t[-1])
    cum = np.concatenate(([0.0], np.cumsum(0.5 * np.diff(t) * (u[1:] + u[:-1]))))  # integral up to each sample
    k = np.clip(np.searchsorted(t, edges, side="right") - 1, 0, t.size - 2)
    s = edges - t[k]
    slope = (u[k + 1] - u[k]) / (t[k + 1] - t[k])
    at_edges = cum[k] + s * u[k] + 0.5 * s * s * slope
    return np.diff(at_edges) / window_s


def windowed_rate(t: np.ndarray, u: np.ndarray, window_s: float = RATE_WINDOW_S) -> float:
    """The rate index of a signal from its window means: (1/T) times the total variation of the sequence
    u(t0), m_0, ..., m_{n-1}, u(t_end), m = :func:`window_means`.

    The sequence is monotone wherever the signal is, so a ramp, a jump (a fault's reversal) or the start from zero
    count in full, and only an extremum loses what the signal varies within the window around it; an oscillation
    faster than the window (a fixed step's step-to-step wiggle, of any amplitude) averages out of the means
    instead of adding twice its amplitude per step, as it does to the total variation of the samples
    (``MACA_*_rate``). At a smooth extremum the means fall short: a sine loses at most a fraction
    (omega w)^2 / 6 of its total variation (2 (1 - sin(omega w) / (omega w)) of 2 A at each extremum).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing; T = t[-1] - t[0] normalises, as in the MACA indices.
    u : ndarray, shape (T,)
        Signal (any unit).
    window_s : float
        Window length [s] (default :data:`RATE_WINDOW_S`); the samples should be at most this far apart.

    Returns
    -------
    float
        In the unit of ``u`` per second; NaN when not even one window fits in the signal.

    Examples
    --------
    A sine of amplitude 2 and frequency 0.1 Hz varies by 4 x 2 per period, 0.8 per second; its 0.1 s means by
    0.066 % less, the bound (omega w)^2 / 6 (its extrema fall on the windows' edges):

    >>> t = np.linspace(0.0, 100.0, 100_001)
    >>> round(windowed_rate(t, 2.0 * np.sin(2 * np.pi * 0.1 * t)), 4)
    0.7995
    """
    m = window_means(t, u, window_s)
    if m.size < 1:
        return math.nan
    seq = np.concatenate(([float(u[0])], m, [float(u[-1])]))
    return float(np.sum(np.abs(np.diff(seq)))) / float(t[-1] - t[0])


def rate_indices(t: np.ndarray, Phi: np.ndarray, de_rad: np.ndarray, window_s: float = RATE_WINDOW_S
                 ) -> dict[str, float]:  # fmt: skip
    """The step-independent rate indices of the applied inputs (:data:`RATE_KEYS`), by :func:`windowed_rate`.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing.
    Phi : ndarray, shape (T,)
        Applied fuel equivalence ratio [-].
    de_rad : ndarray, shape (T,)
        Applied elevator deflection [rad].
    window_s : float
        Window length [s].

    Returns
    -------
    dict of str to float
        ``MACA_Phi_rate_w`` [1/s] and ``MACA_de_rate_deg_w`` [deg/s].
    """
    return {
        "MACA_Phi_rate_w": windowed_rate(t, Phi, window_s),
        "MACA_de_rate_deg_w": windowed_rate(t, np.asarray(de_rad, dtype=float) * (180.0 / math.pi), window_s),
    }
