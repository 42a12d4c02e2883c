"""Curve-fit aerodynamic, propulsive and generalized modal forces (paper eqs. 7-12, D2, D3).

All functions take the plant state ``x`` = [V, h, gamma, alpha, Q, eta_1, eta_1', ...], the applied
inputs ``Phi`` (fuel equivalence ratio) and ``de`` (elevator, rad) and the flat parameter vector
``p`` of :mod:`hfvlab.plant.flat`. With canard coefficients the canard is ganged, dc = k_ec de (D2);
without them ``p[PP.kec]`` is 0 and the canard terms vanish.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .atmosphere import dynamic_pressure
from .flat import (
    MODE,
    MODE_VECTORS,
    P_MODES,
    PP,
    X_MODES,
    X,
)


@register_jitable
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
    cphi = ((p[PP.tpa3] * alpha + p[PP.tpa2]) * alpha + p[PP.tpa1]) * alpha + p[PP.tpa0]
    c0 = ((p[PP.ta3] * alpha + p[PP.ta2]) * alpha + p[PP.ta1]) * alpha + p[PP.ta0]
    return cphi, c0


@register_jitable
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
    a = x[X.alpha]
    dc = p[PP.kec] * de
    cphi, c0 = thrust_coefficients(a, p)
    ct = cphi * Phi + c0
    cl = p[PP.cla] * a + p[PP.clde] * de + p[PP.cldc] * dc + p[PP.cl0]
    cd = (
        (p[PP.cda2] * a + p[PP.cda]) * a
        + (p[PP.cdde2] * de + p[PP.cdde]) * de
        + (p[PP.cddc2] * dc + p[PP.cddc]) * dc
        + p[PP.cd0]
    )
    cm = (p[PP.cma2] * a + p[PP.cma]) * a + p[PP.cmde] * de + p[PP.cmdc] * dc + p[PP.cm0]
    n = int(p[PP.nmodes])
    for i in range(n):
        eta = x[X_MODES + 2 * i]
        ct += p[P_MODES + MODE.CT_eta * n + i] * eta
        cl += p[P_MODES + MODE.CL_eta * n + i] * eta
        cd += p[P_MODES + MODE.CD_eta * n + i] * eta
        cm += p[P_MODES + MODE.CM_eta * n + i] * eta
    return ct, cl, cd, cm


@register_jitable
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
    qbar = dynamic_pressure(x[X.V], x[X.h], p)
    ct, cl, cd, cm = coefficients(x, Phi, de, p)
    qs = qbar * p[PP.s]
    T = qs * ct
    return T, qs * cl, qs * cd, p[PP.zt] * T + qs * p[PP.cbar] * cm, qbar


@register_jitable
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
    n = int(p[PP.nmodes])
    a = x[X.alpha]
    dc = p[PP.kec] * de
    base = P_MODES + MODE_VECTORS * n + i * n
    s = (
        (p[P_MODES + MODE.N_alpha2 * n + i] * a + p[P_MODES + MODE.N_alpha * n + i]) * a
        + p[P_MODES + MODE.N_de * n + i] * de
        + p[P_MODES + MODE.N_dc * n + i] * dc
        + p[P_MODES + MODE.N_0 * n + i]
    )
    for j in range(n):
        s += p[base + j] * x[X_MODES + 2 * j]
    return qbar * p[PP.s] * s
