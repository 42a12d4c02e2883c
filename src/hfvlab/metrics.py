"""Performance indices of Section V (D22), constraint margins and tail errors.

- IAE = int |e| dt, ITAE = int t |e| dt, RMSE = (1/T int e^2 dt)^(1/2) for V~ [ft/s] and h~ [ft];
- MACA = (1/T) int |u| dt and (1/T) int |u'| dt for Phi and de [deg], on the applied (saturated)
  inputs; the rate index is the total variation of the sampled input over T, so it depends on dt
  once the robust terms chatter (D8);
- closest approach of every state to each bound of its box;
- RMS of a signal over any time window (e.g. the tail of a run).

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
           "margins_from_accumulators", "tail_rms"]  # fmt: skip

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
