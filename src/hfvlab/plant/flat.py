"""Flat float64 layout of the plant as flown, for compiled code.

The model functions of :mod:`hfvlab.plant.dynamics` take the plant as one float64 vector ``p`` so
that Numba can compile them once and any parameter set, disturbance or sign pattern can be flown
without recompiling. The declarations below are the only place that knows the layout; nothing
outside ``plant/`` and the compiled closed loop indexes ``p`` directly.

Layout
------
``p[0:P_MODES]`` holds fixed slots (model kind, imposed design-model signs, disturbance, vehicle,
atmosphere, coefficients, canard ganging, number of modes). The mode block follows at ``P_MODES``:
for ``n`` modes, eleven vectors of length ``n`` (``MODE_*`` offsets, times ``n``) and then the
``n x n`` matrix N_eta row by row.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np

from ..flat import Block, FlatLayout
from .parameters import PlantParameters

# model kind
MODEL_FULL = 0
MODEL_DESIGN = 1

PARAMS = FlatLayout(
    "plant parameters",
    [
        Block("model", 1, "-", (), "MODEL_FULL (eqs. 1-12) or MODEL_DESIGN (the decomposition 13-14 as a plant)"),
        Block("s1", 1, "-", (), "imposed sign multiplier of the design-model gain g_1 (D15); 1 for the full model"),
        Block("s2", 1, "-", (), "... of g_2"),
        Block("s3", 1, "-", (), "... of g_3"),
        Block("s4", 1, "-", (), "... of g_4"),
        Block("dist_on", 1, "-", (), "1: the disturbances of D13 act"),
        Block("dist_t0", 1, "s", (), "they act for t > t0"),
        Block("dist_av", 1, "ft/s^2", (), "amplitude added to V'"),
        Block("dist_ah", 1, "ft/s", (), "amplitude added to h'"),
        Block("dist_w", 1, "rad/s", (), "their frequency"),
        Block("mass", 1, "slug/ft", (), "mass per unit span"),
        Block("iyy", 1, "slug ft^2/ft", (), "pitch inertia per unit span"),
        Block("s", 1, "ft^2/ft", (), "reference area per unit span"),
        Block("cbar", 1, "ft", (), "mean aerodynamic chord"),
        Block("zt", 1, "ft", (), "thrust moment arm"),
        Block("g", 1, "ft/s^2", (), "gravity"),
        Block("rho0", 1, "slug/ft^3", (), "density at h0"),
        Block("h0", 1, "ft", (), "reference altitude of the atmosphere"),
        Block("hs", 1, "ft", (), "scale height"),
        *(Block(n, 1, "-", (), "lift coefficient") for n in ("cla", "clde", "cl0", "cldc")),
        *(Block(n, 1, "-", (), "drag coefficient") for n in ("cda2", "cda", "cdde2", "cdde", "cd0", "cddc2", "cddc")),
        *(Block(n, 1, "-", (), "moment coefficient") for n in ("cma2", "cma", "cmde", "cm0", "cmdc")),
        *(Block(n, 1, "-", (), "C_T,Phi(alpha) coefficient") for n in ("tpa3", "tpa2", "tpa1", "tpa0")),
        *(Block(n, 1, "-", (), "C_T(alpha) coefficient") for n in ("ta3", "ta2", "ta1", "ta0")),
        Block("kec", 1, "-", (), "canard ganging ratio k_ec (D2; 0 without canard)"),
        Block("nmodes", 1, "-", (), "number of flexible modes n"),
    ],
)
"""The fixed part of the flat plant vector ``p``; the mode block follows at ``P_MODES``."""
PP = PARAMS.at
P_MODES = PARAMS.size  # the mode block: MODE_VECTORS vectors of length n, then the n x n matrix N_eta

MODE_VECTOR_NAMES = ("zeta", "omega", "N_alpha2", "N_alpha", "N_de", "N_dc", "N_0", "CL_eta", "CD_eta", "CM_eta",
                     "CT_eta")  # fmt: skip
MODE: Any = namedtuple("Mode", MODE_VECTOR_NAMES)(*range(len(MODE_VECTOR_NAMES)))
"""Position of each length-n vector in the mode block (vector k starts at ``P_MODES + k n``)."""
MODE_VECTORS = len(MODE_VECTOR_NAMES)

STATE = FlatLayout(
    "plant state",
    [("V", 1, "ft/s"), ("h", 1, "ft"), ("gamma", 1, "rad"), ("alpha", 1, "rad"), ("Q", 1, "rad/s")],
)
"""The rigid-body states; mode i occupies ``X_MODES + 2 i`` (eta_i) and ``X_MODES + 2 i + 1`` (eta_i')."""
X = STATE.at
X_MODES = STATE.size
INPUTS = FlatLayout("plant inputs", [("Phi", 1, "-"), ("de", 1, "rad")])
U = INPUTS.at

STATE_NAMES_RIGID = STATE.names
STATE_UNITS_RIGID = STATE.units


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
    return X_MODES + 2 * n_modes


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
    on, t0, av, ah, w = disturbance
    v, a = params.vehicle, params.atmosphere
    lf, dr, mo, th = params.lift, params.drag, params.moment, params.thrust
    fixed = PARAMS.pack({
        "model": model, "s1": signs[0], "s2": signs[1], "s3": signs[2], "s4": signs[3],
        "dist_on": 1.0 if on else 0.0, "dist_t0": t0, "dist_av": av, "dist_ah": ah, "dist_w": w,
        "mass": v.mass_slug_per_ft, "iyy": v.Iyy_slug_ft2_per_ft, "s": v.S_ft2_per_ft, "cbar": v.cbar_ft,
        "zt": v.z_T_ft, "g": v.g_ft_s2, "rho0": a.rho0_slug_ft3, "h0": a.h0_ft, "hs": a.hs_ft,
        "cla": lf.CL_alpha, "clde": lf.CL_de, "cl0": lf.CL_0, "cldc": lf.CL_dc or 0.0,
        "cda2": dr.CD_alpha2, "cda": dr.CD_alpha, "cdde2": dr.CD_de2, "cdde": dr.CD_de, "cd0": dr.CD_0,
        "cddc2": dr.CD_dc2 or 0.0, "cddc": dr.CD_dc or 0.0,
        "cma2": mo.CM_alpha2, "cma": mo.CM_alpha, "cmde": mo.CM_de, "cm0": mo.CM_0, "cmdc": mo.CM_dc or 0.0,
        "tpa3": th.CTphi_alpha3, "tpa2": th.CTphi_alpha2, "tpa1": th.CTphi_alpha, "tpa0": th.CTphi_0,
        "ta3": th.CT_alpha3, "ta2": th.CT_alpha2, "ta1": th.CT_alpha, "ta0": th.CT_0,
        "kec": params.k_ec, "nmodes": n,
    })  # fmt: skip
    p = np.zeros(P_MODES + n * (MODE_VECTORS + n))
    p[:P_MODES] = fixed
    if params.modes is not None:
        m = params.modes
        vectors = {
            "zeta": m.zeta, "omega": m.omega_rad_s, "N_alpha2": m.N_alpha2, "N_alpha": m.N_alpha, "N_de": m.N_de,
            "N_dc": m.N_dc or (0.0,) * n, "N_0": m.N_0, "CL_eta": m.CL_eta, "CD_eta": m.CD_eta, "CM_eta": m.CM_eta,
            "CT_eta": m.CT_eta,
        }  # fmt: skip
        for name, vec in vectors.items():
            k = MODE_VECTOR_NAMES.index(name)
            p[P_MODES + k * n : P_MODES + (k + 1) * n] = vec
        p[P_MODES + MODE_VECTORS * n :] = np.asarray(m.N_eta, dtype=float).ravel()
    return p
