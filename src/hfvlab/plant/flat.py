"""Flat float64 layout of the plant as flown, for compiled code.

The model functions of :mod:`hfvlab.plant.dynamics` take the plant as one float64 vector ``p`` so
that Numba can compile them once and any parameter set, disturbance or sign pattern can be flown
without recompiling. The index constants below are the only place that knows the layout; nothing
outside ``plant/`` and the simulation kernel indexes ``p`` directly.

Layout
------
``p[0:P_FIXED]`` holds fixed slots (model kind, imposed design-model signs, disturbance, vehicle,
atmosphere, coefficients, canard ganging, number of modes). The mode block follows at ``P_MODES``:
for ``n`` modes, eleven vectors of length ``n`` (``MODE_*`` offsets, times ``n``) and then the
``n x n`` matrix N_eta row by row.
"""

from __future__ import annotations

import numpy as np

from .parameters import PlantParameters

# model kind
MODEL_FULL = 0
MODEL_DESIGN = 1

P_MODEL = 0
P_S1 = 1  # imposed sign multipliers of the design-model gains g_1..g_4 (D15); 1 for the full model
P_S2 = 2
P_S3 = 3
P_S4 = 4
P_DIST_ON = 5
P_DIST_T0 = 6  # s, disturbances act for t > t0 (D13)
P_DIST_AV = 7  # ft/s^2 added to V'
P_DIST_AH = 8  # ft/s added to h'
P_DIST_W = 9  # rad/s
P_MASS = 10
P_IYY = 11
P_S = 12
P_CBAR = 13
P_ZT = 14
P_G = 15
P_RHO0 = 16
P_H0 = 17
P_HS = 18
P_CLA = 19
P_CLDE = 20
P_CL0 = 21
P_CLDC = 22
P_CDA2 = 23
P_CDA = 24
P_CDDE2 = 25
P_CDDE = 26
P_CD0 = 27
P_CDDC2 = 28
P_CDDC = 29
P_CMA2 = 30
P_CMA = 31
P_CMDE = 32
P_CM0 = 33
P_CMDC = 34
P_TPA3 = 35
P_TPA2 = 36
P_TPA1 = 37
P_TPA0 = 38
P_TA3 = 39
P_TA2 = 40
P_TA1 = 41
P_TA0 = 42
P_KEC = 43
P_NMODES = 44
P_MODES = 45
P_FIXED = P_MODES

MODE_ZETA = 0
MODE_OMEGA = 1
MODE_NA2 = 2
MODE_NA = 3
MODE_NDE = 4
MODE_NDC = 5
MODE_N0 = 6
MODE_CLETA = 7
MODE_CDETA = 8
MODE_CMETA = 9
MODE_CTETA = 10
MODE_VECTORS = 11

# state indices of the rigid body; mode i occupies X_ETA0 + 2 i (eta_i) and X_ETA0 + 2 i + 1 (eta_i')
X_V = 0
X_H = 1
X_GAMMA = 2
X_ALPHA = 3
X_Q = 4
X_ETA0 = 5
U_PHI = 0
U_DE = 1

STATE_NAMES_RIGID = ("V", "h", "gamma", "alpha", "Q")
STATE_UNITS_RIGID = ("ft/s", "ft", "rad", "rad", "rad/s")


def n_states(n_modes: int) -> int:
    """Length of the plant state x = [V, h, gamma, alpha, Q, eta_1, eta_1', ..., eta_n, eta_n'].

    Parameters
    ----------
    n_modes : int
        Number of flexible modes n.

    Returns
    -------
    int
        5 + 2 n.
    """
    return X_ETA0 + 2 * n_modes


def state_names(n_modes: int) -> tuple[str, ...]:
    """Names of the plant states in order.

    Parameters
    ----------
    n_modes : int
        Number of flexible modes n.

    Returns
    -------
    tuple of str, length 5 + 2 n
        ``("V", "h", "gamma", "alpha", "Q", "eta1", "eta1_dot", ...)``.
    """
    names = list(STATE_NAMES_RIGID)
    for i in range(1, n_modes + 1):
        names += [f"eta{i}", f"eta{i}_dot"]
    return tuple(names)


def state_units(n_modes: int) -> tuple[str, ...]:
    """Units of the plant states in order.

    Parameters
    ----------
    n_modes : int
        Number of flexible modes n.

    Returns
    -------
    tuple of str, length 5 + 2 n
        ``("ft/s", "ft", "rad", "rad", "rad/s")`` followed by ``("-", "1/s")`` per mode.
    """
    return STATE_UNITS_RIGID + ("-", "1/s") * n_modes


def pack_parameters(
    params: PlantParameters,
    *,
    model: int = MODEL_FULL,
    signs: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
    disturbance: tuple[bool, float, float, float, float] = (False, 0.0, 0.0, 0.0, 0.0),
) -> np.ndarray:
    """Pack a parameter set (and the plant-level options) into the flat vector ``p``.

    Parameters
    ----------
    params : PlantParameters
        The (possibly perturbed) parameter set.
    model : int
        ``MODEL_FULL`` (eqs. 1-12) or ``MODEL_DESIGN`` (the decomposition 13-14 as a plant, D15).
    signs : 4 floats
        Multipliers (+1 or -1) imposed on the design-model gains g_1..g_4; ignored by the full model.
    disturbance : (on, t0_s, a_V_ft_s2, a_h_ft_s, w_rad_s)
        Additive disturbances a_V sin(w t) on V' and a_h sin(w t) on h' for t > t0 (D13).

    Returns
    -------
    numpy.ndarray of float64, shape (P_MODES + n (11 + n),)
    """
    n = params.n_modes
    p = np.zeros(P_MODES + n * (MODE_VECTORS + n))
    p[P_MODEL] = model
    p[P_S1 : P_S4 + 1] = signs
    on, t0, av, ah, w = disturbance
    p[P_DIST_ON] = 1.0 if on else 0.0
    p[P_DIST_T0], p[P_DIST_AV], p[P_DIST_AH], p[P_DIST_W] = t0, av, ah, w
    v, a = params.vehicle, params.atmosphere
    p[P_MASS], p[P_IYY], p[P_S], p[P_CBAR] = v.mass_slug_per_ft, v.Iyy_slug_ft2_per_ft, v.S_ft2_per_ft, v.cbar_ft
    p[P_ZT], p[P_G] = v.z_T_ft, v.g_ft_s2
    p[P_RHO0], p[P_H0], p[P_HS] = a.rho0_slug_ft3, a.h0_ft, a.hs_ft
    lf, dr, mo, th = params.lift, params.drag, params.moment, params.thrust
    p[P_CLA], p[P_CLDE], p[P_CL0], p[P_CLDC] = lf.CL_alpha, lf.CL_de, lf.CL_0, lf.CL_dc or 0.0
    p[P_CDA2], p[P_CDA], p[P_CDDE2], p[P_CDDE], p[P_CD0] = dr.CD_alpha2, dr.CD_alpha, dr.CD_de2, dr.CD_de, dr.CD_0
    p[P_CDDC2], p[P_CDDC] = dr.CD_dc2 or 0.0, dr.CD_dc or 0.0
    p[P_CMA2], p[P_CMA], p[P_CMDE], p[P_CM0], p[P_CMDC] = mo.CM_alpha2, mo.CM_alpha, mo.CM_de, mo.CM_0, mo.CM_dc or 0.0
    p[P_TPA3], p[P_TPA2], p[P_TPA1], p[P_TPA0] = th.CTphi_alpha3, th.CTphi_alpha2, th.CTphi_alpha, th.CTphi_0
    p[P_TA3], p[P_TA2], p[P_TA1], p[P_TA0] = th.CT_alpha3, th.CT_alpha2, th.CT_alpha, th.CT_0
    p[P_KEC] = params.k_ec
    p[P_NMODES] = n
    if params.modes is not None:
        m = params.modes
        vectors = {
            MODE_ZETA: m.zeta,
            MODE_OMEGA: m.omega_rad_s,
            MODE_NA2: m.N_alpha2,
            MODE_NA: m.N_alpha,
            MODE_NDE: m.N_de,
            MODE_NDC: m.N_dc or (0.0,) * n,
            MODE_N0: m.N_0,
            MODE_CLETA: m.CL_eta,
            MODE_CDETA: m.CD_eta,
            MODE_CMETA: m.CM_eta,
            MODE_CTETA: m.CT_eta,
        }
        for k, vec in vectors.items():
            p[P_MODES + k * n : P_MODES + (k + 1) * n] = vec
        p[P_MODES + MODE_VECTORS * n :] = np.asarray(m.N_eta, dtype=float).ravel()
    return p
