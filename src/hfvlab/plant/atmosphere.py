"""Exponential atmosphere and dynamic pressure (paper Section II-A; D1)."""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from .flat import PP


@register_jitable
def density(h: float, p: np.ndarray) -> float:
    """Air density rho = rho0 exp(-(h - h0)/hs) [slug/ft^3] at altitude ``h`` [ft].

    Parameters
    ----------
    h : float
        Altitude [ft].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    float
        Density [slug/ft^3].
    """
    return p[PP.rho0] * math.exp(-(h - p[PP.h0]) / p[PP.hs])


@register_jitable
def dynamic_pressure(V: float, h: float, p: np.ndarray) -> float:
    """Dynamic pressure qbar = rho V^2 / 2 [lbf/ft^2] at speed ``V`` [ft/s] and altitude ``h`` [ft].

    Parameters
    ----------
    V : float
        Speed [ft/s].
    h : float
        Altitude [ft].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    float
        Dynamic pressure qbar [lbf/ft^2].
    """
    return 0.5 * density(h, p) * V * V
