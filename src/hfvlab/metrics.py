"""Performance indices of Section V (D22), constraint margins and tail errors.

- IAE = int |e| dt, ITAE = int t |e| dt, RMSE = (1/T int e^2 dt)^(1/2) for V~ [ft/s] and h~ [ft];
- MACA = (1/T) int |u| dt and (1/T) int |u'| dt for Phi and de [deg], on the applied (saturated)
  inputs; the rate index is the total variation of the sampled input over T, so it depends on dt
  once the robust terms chatter (D8);
- closest approach of every state to each bound of its box;
- RMS of a signal over any time window (e.g. the tail of a run).

The kernel accumulates the indices at every integration step (trapezoidal rule);
:func:`indices_from_samples` recomputes them from recorded samples as an independent check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["METRIC_KEYS", "indices_from_accumulators", "indices_from_samples", "margins_from_accumulators",
           "tail_rms"]  # fmt: skip

METRIC_KEYS = (
    "IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h",
    "MACA_Phi", "MACA_Phi_rate", "MACA_de_deg", "MACA_de_rate_deg",
)  # fmt: skip
_BOUND_NAMES = (("V", "ft/s", 1.0), ("h", "ft", 1.0), ("gamma", "deg", 180 / math.pi), ("alpha", "deg", 180 / math.pi),
                ("Q", "deg/s", 180 / math.pi))  # fmt: skip


def indices_from_accumulators(acc: np.ndarray, t0: float) -> dict[str, float]:
    """The D22 indices from the kernel's accumulators over [t0, t_last].

    Parameters
    ----------
    acc : ndarray, shape (N_ACC,)
        Accumulators written by :func:`hfvlab.sim.kernel.integrate`.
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
    from .sim.kernel import (
        M_IAE_H,
        M_IAE_V,
        M_INT_DE,
        M_INT_PHI,
        M_ISE_H,
        M_ISE_V,
        M_ITAE_H,
        M_ITAE_V,
        M_T_LAST,
        M_TV_DE,
        M_TV_PHI,
    )  # fmt: skip

    T = float(acc[M_T_LAST] - t0)
    if T <= 0.0:
        return {k: math.nan for k in METRIC_KEYS}
    deg = 180.0 / math.pi
    return {
        "IAE_V": float(acc[M_IAE_V]),
        "ITAE_V": float(acc[M_ITAE_V]),
        "RMSE_V": math.sqrt(acc[M_ISE_V] / T),
        "IAE_h": float(acc[M_IAE_H]),
        "ITAE_h": float(acc[M_ITAE_H]),
        "RMSE_h": math.sqrt(acc[M_ISE_H] / T),
        "MACA_Phi": float(acc[M_INT_PHI] / T),
        "MACA_Phi_rate": float(acc[M_TV_PHI] / T),
        "MACA_de_deg": float(acc[M_INT_DE] / T * deg),
        "MACA_de_rate_deg": float(acc[M_TV_DE] / T * deg),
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
    acc : ndarray, shape (N_ACC,)
        Accumulators written by :func:`hfvlab.sim.kernel.integrate`.

    Returns
    -------
    dict
        ``{"V": {"lower": ..., "upper": ..., "unit": "ft/s"}, "h": ..., "gamma": ..., "alpha": ..., "Q": ...}``;
        min over the run of x - lo and hi - x in ft/s, ft, deg, deg, deg/s.
    """
    from .sim.kernel import M_MIN_HI, M_MIN_LO

    return {
        name: {"lower": float(acc[M_MIN_LO + i] * k), "upper": float(acc[M_MIN_HI + i] * k), "unit": unit}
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
