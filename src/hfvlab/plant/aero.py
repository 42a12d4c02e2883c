"""Curve-fit aerodynamic, propulsive and generalized modal forces (paper eqs. 7-12, D2, D3).

All functions take the plant state ``x`` = [V, h, gamma, alpha, Q, eta_1, eta_1', ...], the applied
inputs ``Phi`` (fuel equivalence ratio) and ``de`` (elevator, rad) and the flat parameter vector
``p`` of :mod:`hfvlab.plant.flat`. With canard coefficients the canard is ganged, dc = k_ec de (D2);
without them ``p[P_KEC]`` is 0 and the canard terms vanish.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .atmosphere import dynamic_pressure
from .flat import (
    MODE_CDETA,
    MODE_CLETA,
    MODE_CMETA,
    MODE_CTETA,
    MODE_N0,
    MODE_NA,
    MODE_NA2,
    MODE_NDC,
    MODE_NDE,
    MODE_VECTORS,
    P_CBAR,
    P_CD0,
    P_CDA,
    P_CDA2,
    P_CDDC,
    P_CDDC2,
    P_CDDE,
    P_CDDE2,
    P_CL0,
    P_CLA,
    P_CLDC,
    P_CLDE,
    P_CM0,
    P_CMA,
    P_CMA2,
    P_CMDC,
    P_CMDE,
    P_KEC,
    P_MODES,
    P_NMODES,
    P_S,
    P_TA0,
    P_TA1,
    P_TA2,
    P_TA3,
    P_TPA0,
    P_TPA1,
    P_TPA2,
    P_TPA3,
    P_ZT,
    X_ALPHA,
    X_ETA0,
    X_H,
    X_V,
)


@register_jitable(inline="always")
def thrust_coefficients(alpha: float, p: np.ndarray) -> tuple[float, float]:
    """C_T,Phi(alpha) and C_T(alpha), the cubic thrust fits of eq. (12).

    Parameters
    ----------
    alpha : float
        Angle of attack [rad].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    cphi : float
        C_T,Phi(alpha), thrust coefficient per unit fuel equivalence ratio [-].
    c0 : float
        C_T(alpha), thrust coefficient at Phi = 0 [-].

    References
    ----------
    Lv et al., eqs. (10), (12).
    """
    cphi = ((p[P_TPA3] * alpha + p[P_TPA2]) * alpha + p[P_TPA1]) * alpha + p[P_TPA0]
    c0 = ((p[P_TA3] * alpha + p[P_TA2]) * alpha + p[P_TA1]) * alpha + p[P_TA0]
    return cphi, c0


@register_jitable(inline="always")
def coefficients(x: np.ndarray, Phi: float, de: float, p: np.ndarray) -> tuple[float, float, float, float]:
    """Total coefficients (C_T, C_L, C_D, C_M) including canard ganging and modal couplings.

    C_T here is the bracket of eq. (10): C_T,Phi(alpha) Phi + C_T(alpha) + C_T^eta eta.

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    Phi : float
        Applied fuel equivalence ratio [-].
    de : float
        Applied elevator deflection [rad]; the canard is dc = k_ec de.
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    ct, cl, cd, cm : float
        Thrust bracket, lift, drag and pitching-moment coefficients [-].

    References
    ----------
    Lv et al., eqs. (10), (12).
    """
    a = x[X_ALPHA]
    dc = p[P_KEC] * de
    cphi, c0 = thrust_coefficients(a, p)
    ct = cphi * Phi + c0
    cl = p[P_CLA] * a + p[P_CLDE] * de + p[P_CLDC] * dc + p[P_CL0]
    cd = (
        (p[P_CDA2] * a + p[P_CDA]) * a
        + (p[P_CDDE2] * de + p[P_CDDE]) * de
        + (p[P_CDDC2] * dc + p[P_CDDC]) * dc
        + p[P_CD0]
    )
    cm = (p[P_CMA2] * a + p[P_CMA]) * a + p[P_CMDE] * de + p[P_CMDC] * dc + p[P_CM0]
    n = int(p[P_NMODES])
    for i in range(n):
        eta = x[X_ETA0 + 2 * i]
        ct += p[P_MODES + MODE_CTETA * n + i] * eta
        cl += p[P_MODES + MODE_CLETA * n + i] * eta
        cd += p[P_MODES + MODE_CDETA * n + i] * eta
        cm += p[P_MODES + MODE_CMETA * n + i] * eta
    return ct, cl, cd, cm


@register_jitable(inline="always")
def forces(x: np.ndarray, Phi: float, de: float, p: np.ndarray) -> tuple[float, float, float, float, float]:
    """Thrust T, lift L, drag D [lbf/ft], pitching moment M [ft lbf/ft] and qbar (eqs. 7-10).

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    Phi : float
        Applied fuel equivalence ratio [-].
    de : float
        Applied elevator deflection [rad].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    T, L, D : float
        Thrust, lift and drag [lbf/ft].
    M : float
        Pitching moment z_T T + qbar S cbar C_M [ft lbf/ft].
    qbar : float
        Dynamic pressure [lbf/ft^2].

    References
    ----------
    Lv et al., eqs. (7)-(10).
    """
    qbar = dynamic_pressure(x[X_V], x[X_H], p)
    ct, cl, cd, cm = coefficients(x, Phi, de, p)
    qs = qbar * p[P_S]
    T = qs * ct
    return T, qs * cl, qs * cd, p[P_ZT] * T + qs * p[P_CBAR] * cm, qbar


@register_jitable(inline="always")
def modal_force(i: int, x: np.ndarray, de: float, qbar: float, p: np.ndarray) -> float:
    """Generalized elastic force N_i of eq. (11).

    Parameters
    ----------
    i : int
        Mode index, 0-based (0 .. n - 1).
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    de : float
        Applied elevator deflection [rad].
    qbar : float
        Dynamic pressure [lbf/ft^2] (as returned by :func:`forces`).
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    float
        N_i = qbar S [N_i^a2 alpha^2 + N_i^a alpha + N_i^de de + N_i^dc dc + N_i^0 + N_i^eta eta].

    References
    ----------
    Lv et al., eq. (11).
    """
    n = int(p[P_NMODES])
    a = x[X_ALPHA]
    dc = p[P_KEC] * de
    base = P_MODES + MODE_VECTORS * n + i * n
    s = (
        (p[P_MODES + MODE_NA2 * n + i] * a + p[P_MODES + MODE_NA * n + i]) * a
        + p[P_MODES + MODE_NDE * n + i] * de
        + p[P_MODES + MODE_NDC * n + i] * dc
        + p[P_MODES + MODE_N0 * n + i]
    )
    for j in range(n):
        s += p[base + j] * x[X_ETA0 + 2 * j]
    return qbar * p[P_S] * s
