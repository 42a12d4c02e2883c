"""The longitudinal HFV model: state derivative and its analytic Jacobian (paper eqs. 1-12, D4).

State ``x = [V, h, gamma, alpha, Q, eta_1, eta_1', ..., eta_n, eta_n']`` (ft/s, ft, rad, rad, rad/s,
modal displacements and rates), applied inputs ``u = [Phi, de]`` (fuel equivalence ratio, elevator
in rad), flat parameter vector ``p`` (:mod:`hfvlab.plant.flat`).

Full model (``p[PP.model] == MODEL_FULL``)::

    V'     = (T cos(alpha) - D)/m - g sin(gamma)                      (1)
    h'     = V sin(gamma)                                             (2)
    gamma' = (L + T sin(alpha))/(m V) - g cos(gamma)/V                (3)
    alpha' = Q - gamma'                                               (4)
    Q'     = M / Iyy                                                  (5)
    eta_i''= -2 zeta_i w_i eta_i' - w_i^2 eta_i + N_i                 (6)

plus the additive disturbances of D13 on V' and h'. The design model (``MODEL_DESIGN``) is the
decomposition (13)-(14) flown as a plant, with the sign multipliers ``p[PP.s1..PP.s4]`` imposed on its
gain terms (D15); see :mod:`hfvlab.plant.design_model`.

All functions are compiled with Numba; ``derivatives.py_func`` and friends are the same code run
by the interpreter.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .aero import coefficients, forces, modal_force, thrust_coefficients
from .atmosphere import dynamic_pressure
from .flat import (
    MODE,
    MODE_VECTORS,
    MODEL_DESIGN,
    P_MODES,
    PP,
    X_MODES,
    X,
)


@register_jitable
def disturbance(t: float, p: np.ndarray) -> tuple[float, float]:
    """External disturbances (d_V [ft/s^2], d_h [ft/s]) of D13: a sin(w t) for t > t0, else 0.

    Parameters
    ----------
    t : float
        Time [s].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    d_V : float
        Acceleration added to V' [ft/s^2].
    d_h : float
        Rate added to h' [ft/s].
    """
    if p[PP.dist_on] == 0.0 or t <= p[PP.dist_t0]:
        return 0.0, 0.0
    s = math.sin(p[PP.dist_w] * t)
    return p[PP.dist_av] * s, p[PP.dist_ah] * s


@register_jitable
def _modes_into(x: np.ndarray, de: float, qbar: float, p: np.ndarray, xdot: np.ndarray) -> None:
    n = int(p[PP.nmodes])
    for i in range(n):
        zeta = p[P_MODES + MODE.zeta * n + i]
        w = p[P_MODES + MODE.omega * n + i]
        eta = x[X_MODES + 2 * i]
        eta_d = x[X_MODES + 2 * i + 1]
        xdot[X_MODES + 2 * i] = eta_d
        xdot[X_MODES + 2 * i + 1] = -2.0 * zeta * w * eta_d - w * w * eta + modal_force(i, x, de, qbar, p)


@register_jitable
def rhs_into(t: float, x: np.ndarray, Phi: float, de: float, p: np.ndarray, xdot: np.ndarray) -> None:
    """Write the state derivative at (t, x, u) into ``xdot`` (no allocation; the kernel's form).

    Flies the full model (1)-(6) or, with ``p[PP.model] == MODEL_DESIGN``, the design model (13)-(14);
    the D13 disturbances are added to V' and h' in both.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (>= 5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...]; only the
        first 5 + 2 n elements are read (the closed-loop state may be longer).
    Phi : float
        Applied fuel equivalence ratio [-] (after faults and saturation).
    de : float
        Applied elevator deflection [rad].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).
    xdot : ndarray, shape (>= 5 + 2 n,)
        Output; its first 5 + 2 n elements receive x' [ft/s^2, ft/s, rad/s, rad/s, rad/s^2, modal rates].

    References
    ----------
    Lv et al., eqs. (1)-(12); design model eqs. (13)-(14).
    """
    m = p[PP.mass]
    g = p[PP.g]
    V = x[X.V]
    gam = x[X.gamma]
    a = x[X.alpha]
    dV, dh = disturbance(t, p)
    if p[PP.model] == MODEL_DESIGN:
        _design_into(x, Phi, de, p, xdot)
        xdot[X.V] += dV
        xdot[X.h] += dh
        return
    # reciprocals first: they do not wait for the inputs, the forces do
    inv_mV = 1.0 / (m * V)
    inv_m = 1.0 / m
    inv_I = 1.0 / p[PP.iyy]
    T, L, D, M, qbar = forces(x, Phi, de, p)
    gamma_dot = (L + T * math.sin(a)) * inv_mV - g * math.cos(gam) / V
    xdot[X.V] = (T * math.cos(a) - D) * inv_m - g * math.sin(gam) + dV
    xdot[X.h] = V * math.sin(gam) + dh
    xdot[X.gamma] = gamma_dot
    xdot[X.alpha] = x[X.Q] - gamma_dot
    xdot[X.Q] = M * inv_I
    _modes_into(x, de, qbar, p, xdot)


@register_jitable
def _design_into(x: np.ndarray, Phi: float, de: float, p: np.ndarray, xdot: np.ndarray) -> None:
    """The decomposition (13)-(14) as a plant, with the imposed signs s_1..s_4 (D15).

    Each line keeps every term the full model has, except the two the paper neglects
    (sin(gamma) ~ gamma in h', T sin(alpha) in gamma'); the gain term of each line is multiplied by
    its imposed sign::

        V'     = (qS/m)[(s1 C_T,Phi Phi + C_T + C_T^eta eta) cos(alpha) - C_D] - g sin(gamma)
        h'     = V gamma
        gamma' = (qS/(mV))[s2 CL_alpha alpha + CL_0 + CL_de de + CL_dc dc + CL_eta eta] - g cos(gamma)/V
        alpha' = s3 Q - (qS/(mV))[CL_alpha alpha + CL_0 + CL_de de + CL_dc dc + CL_eta eta] + g cos(gamma)/V
        Q'     = (qS/Iyy)[cbar s4 (CM_de + k_ec CM_dc) de + z_T C_T + cbar (C_M - (CM_de + k_ec CM_dc) de)]
    """
    m = p[PP.mass]
    g = p[PP.g]
    V = x[X.V]
    gam = x[X.gamma]
    a = x[X.alpha]
    qbar = dynamic_pressure(V, x[X.h], p)
    qs = qbar * p[PP.s]
    ct, cl, cd, cm = coefficients(x, Phi, de, p)
    cphi, _c0 = thrust_coefficients(a, p)
    ct_signed = ct + (p[PP.s1] - 1.0) * cphi * Phi
    xdot[X.V] = qs * (ct_signed * math.cos(a) - cd) / m - g * math.sin(gam)
    xdot[X.h] = V * gam
    lift_part = qs * cl / (m * V)
    xdot[X.gamma] = lift_part + (p[PP.s2] - 1.0) * qs * p[PP.cla] * a / (m * V) - g * math.cos(gam) / V
    xdot[X.alpha] = p[PP.s3] * x[X.Q] - lift_part + g * math.cos(gam) / V
    cm_de = p[PP.cmde] + p[PP.kec] * p[PP.cmdc]
    cm_signed = cm + (p[PP.s4] - 1.0) * cm_de * de
    xdot[X.Q] = qs * (p[PP.zt] * ct + p[PP.cbar] * cm_signed) / p[PP.iyy]
    _modes_into(x, de, qbar, p, xdot)


@njit(cache=True)
def derivatives(t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """State derivative f(t, x, u) of the plant (eqs. 1-6), as a new array.

    Parameters
    ----------
    t : float
        Time [s] (only the disturbances of D13 depend on it).
    x : ndarray, shape (5 + 2 n,)
        Plant state.
    u : ndarray, shape (2,)
        Applied inputs [Phi, de (rad)] (after any fault and saturation).
    p : ndarray
        Flat plant vector from :func:`hfvlab.plant.flat.pack_parameters`.

    Returns
    -------
    ndarray, shape (5 + 2 n,)
        x' [ft/s^2, ft/s, rad/s, rad/s, rad/s^2, eta_1', eta_1'', ...].

    References
    ----------
    Lv et al., eqs. (1)-(12).
    """
    xdot = np.empty_like(x)
    rhs_into(t, x, u[0], u[1], p, xdot)
    return xdot


@njit(cache=True)
def jacobian(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Analytic Jacobians A = df/dx and B = df/du of the full model (eqs. 1-12), disturbances excluded.

    The design model is not covered (use finite differences of :func:`derivatives` for it).

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    u : ndarray, shape (2,)
        Applied inputs [Phi, de (rad)].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    A : ndarray, shape (nx, nx)
        df/dx, nx = 5 + 2 n, in the units of x' per unit of x.
    B : ndarray, shape (nx, 2)
        df/du: column 0 per unit Phi, column 1 per rad of elevator.

    References
    ----------
    Lv et al., eqs. (1)-(12).
    """
    nx = x.shape[0]
    n = int(p[PP.nmodes])
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 2))
    m = p[PP.mass]
    g = p[PP.g]
    S = p[PP.s]
    cbar = p[PP.cbar]
    zT = p[PP.zt]
    Iyy = p[PP.iyy]
    V = x[X.V]
    gam = x[X.gamma]
    a = x[X.alpha]
    Phi = u[0]
    de = u[1]
    k = p[PP.kec]
    dc = k * de
    qbar = dynamic_pressure(V, x[X.h], p)
    q_V = 2.0 * qbar / V
    q_h = -qbar / p[PP.hs]
    ct, cl, cd, cm = coefficients(x, Phi, de, p)
    cphi, _c0 = thrust_coefficients(a, p)
    # coefficient partials
    ct_a = (3.0 * p[PP.tpa3] * a + 2.0 * p[PP.tpa2]) * a + p[PP.tpa1]
    ct_a = ct_a * Phi + (3.0 * p[PP.ta3] * a + 2.0 * p[PP.ta2]) * a + p[PP.ta1]
    cl_a = p[PP.cla]
    cd_a = 2.0 * p[PP.cda2] * a + p[PP.cda]
    cm_a = 2.0 * p[PP.cma2] * a + p[PP.cma]
    cl_de = p[PP.clde] + k * p[PP.cldc]
    cd_de = 2.0 * p[PP.cdde2] * de + p[PP.cdde] + k * (2.0 * p[PP.cddc2] * dc + p[PP.cddc])
    cm_de = p[PP.cmde] + k * p[PP.cmdc]
    qs = qbar * S
    T = qs * ct
    L = qs * cl
    ca = math.cos(a)
    sa = math.sin(a)
    mV = m * V
    # partials of T, L, D, M with respect to V, h, alpha, Phi, de
    T_V, T_h, T_a, T_P = q_V * S * ct, q_h * S * ct, qs * ct_a, qs * cphi
    L_V, L_h, L_a, L_de = q_V * S * cl, q_h * S * cl, qs * cl_a, qs * cl_de
    D_V, D_h, D_a, D_de = q_V * S * cd, q_h * S * cd, qs * cd_a, qs * cd_de
    M_V = zT * T_V + q_V * S * cbar * cm
    M_h = zT * T_h + q_h * S * cbar * cm
    M_a = zT * T_a + qs * cbar * cm_a
    M_P = zT * T_P
    M_de = qs * cbar * cm_de
    # (1) V'
    A[X.V, X.V] = (T_V * ca - D_V) / m
    A[X.V, X.h] = (T_h * ca - D_h) / m
    A[X.V, X.gamma] = -g * math.cos(gam)
    A[X.V, X.alpha] = (T_a * ca - T * sa - D_a) / m
    B[X.V, 0] = T_P * ca / m
    B[X.V, 1] = -D_de / m
    # (2) h'
    A[X.h, X.V] = math.sin(gam)
    A[X.h, X.gamma] = V * math.cos(gam)
    # (3) gamma'
    num = L + T * sa
    A[X.gamma, X.V] = (L_V + T_V * sa) / mV - num / (mV * V) + g * math.cos(gam) / (V * V)
    A[X.gamma, X.h] = (L_h + T_h * sa) / mV
    A[X.gamma, X.gamma] = g * math.sin(gam) / V
    A[X.gamma, X.alpha] = (L_a + T_a * sa + T * ca) / mV
    B[X.gamma, 0] = T_P * sa / mV
    B[X.gamma, 1] = L_de / mV
    # (5) Q'
    A[X.Q, X.V] = M_V / Iyy
    A[X.Q, X.h] = M_h / Iyy
    A[X.Q, X.alpha] = M_a / Iyy
    B[X.Q, 0] = M_P / Iyy
    B[X.Q, 1] = M_de / Iyy
    # modal couplings into the rigid equations and the modal equations (6)
    for j in range(n):
        col = X_MODES + 2 * j
        T_e = qs * p[P_MODES + MODE.CT_eta * n + j]
        L_e = qs * p[P_MODES + MODE.CL_eta * n + j]
        D_e = qs * p[P_MODES + MODE.CD_eta * n + j]
        M_e = zT * T_e + qs * cbar * p[P_MODES + MODE.CM_eta * n + j]
        A[X.V, col] = (T_e * ca - D_e) / m
        A[X.gamma, col] = (L_e + T_e * sa) / mV
        A[X.Q, col] = M_e / Iyy
    for i in range(n):
        row = X_MODES + 2 * i + 1
        zeta = p[P_MODES + MODE.zeta * n + i]
        w = p[P_MODES + MODE.omega * n + i]
        A[row - 1, row] = 1.0
        A[row, row] = -2.0 * zeta * w
        A[row, row - 1] = -w * w
        Ni = modal_force(i, x, de, qbar, p)
        A[row, X.V] = Ni * q_V / qbar
        A[row, X.h] = Ni * q_h / qbar
        A[row, X.alpha] = qs * (2.0 * p[P_MODES + MODE.N_alpha2 * n + i] * a + p[P_MODES + MODE.N_alpha * n + i])
        B[row, 1] = qs * (p[P_MODES + MODE.N_de * n + i] + k * p[P_MODES + MODE.N_dc * n + i])
        base = P_MODES + MODE_VECTORS * n + i * n
        for j in range(n):
            A[row, X_MODES + 2 * j] += qs * p[base + j]
    # (4) alpha' = Q - gamma'
    for c in range(nx):
        A[X.alpha, c] = -A[X.gamma, c]
    A[X.alpha, X.Q] += 1.0
    B[X.alpha, 0] = -B[X.gamma, 0]
    B[X.alpha, 1] = -B[X.gamma, 1]
    return A, B
