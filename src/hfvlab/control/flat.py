"""Flat float/int layout of a resolved controller, for the compiled kernel.

``pack_controller`` turns a :class:`~hfvlab.control.family.ResolvedController` into a float vector
``cp``, an int vector ``ci`` and the rule-centre matrix; the kernel reads them through the index
constants below. Controller states are laid out as in :meth:`ControllerState.flat`.
"""

from __future__ import annotations

import numpy as np

from .blocks.lanes import lane_rules
from .blocks.nussbaum import NUSSBAUM_KINDS
from .blocks.robust import LEAKAGE_KINDS
from .config import CHANNELS, FILTERED
from .family import FUZZY_INPUTS, MAX_FUZZY_INPUTS, ResolvedController

# float vector
C_KAPPA = 0  # 5: V, h, gamma, alpha, Q
C_L = 5  # 5
C_GAMMA = 10  # 5  fuzzy adaptation gains
C_RHO = 15  # 5
C_UPS = 20  # 3  gamma, alpha, Q
C_TAU = 23  # 3
C_LEAK_A = 26
C_LEAK_C = 27
C_LEAK_CONST = 28
C_LEAK_FLOOR = 29
C_OMEGA_MAX = 30
C_NGAIN = 31  # 4 Nussbaum adaptation gains gamma_i
C_SIGNS = 35  # 4 nominal signs
C_LO = 39  # 5 lower bounds
C_HI = 44  # 5 upper bounds
C_WIDTH = 49
C_FZ_CENTER = 50  # 5 x 6
C_FZ_INVHALF = C_FZ_CENTER + 5 * MAX_FUZZY_INPUTS  # 5 x 6, inverse half-widths
C_SIZE = C_FZ_INVHALF + 5 * MAX_FUZZY_INPUTS

# int vector
I_NUSSBAUM = 0
I_BARRIER = 1
I_INTEGRAL = 2
I_LEAKAGE = 3
I_RULES = 4
I_SIZE = 5

# controller state offsets (within the controller block)
S_OMEGA = 0
S_INT = 4
S_PSI = 9
S_UPS = 14
S_FILT = 17
S_W = 20


def controller_state_size(n_rules: int) -> int:
    """Length of the family's controller state.

    Parameters
    ----------
    n_rules : int
        Rules p per fuzzy approximator.

    Returns
    -------
    int
        20 + 5 p: omega (4), integrals (5), Psi^ (5), Upsilon^ (3), filter outputs (3), W^ (5 p).
    """
    return S_W + 5 * n_rules


def pack_controller(rc: ResolvedController) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cp, ci, rules) for the compiled kernel.

    Parameters
    ----------
    rc : ResolvedController
        A configuration resolved against a scenario (:func:`hfvlab.control.family.resolve`).

    Returns
    -------
    cp : ndarray of float64, shape (C_SIZE,)
        Gains, leakage constants, omega_max, Nussbaum gains, nominal signs, box bounds (ft/s, ft, rad,
        rad, rad/s), Gaussian width, fuzzy centres and inverse half-widths (``C_*`` offsets).
    ci : ndarray of int64, shape (I_SIZE,)
        Nussbaum kind, barrier (0/1), integral terms (0/1), leakage kind, rules per approximator.
    rules : ndarray, shape (5, LANE_INPUTS, padded_rules(p))
        Rule centres in normalised coordinates, one table per approximator
        (:func:`hfvlab.control.blocks.lanes.lane_rules`).
    """
    cfg = rc.config
    g = cfg.gains
    cp = np.zeros(C_SIZE)
    cp[C_KAPPA : C_KAPPA + 5] = [g.kappa(c) for c in CHANNELS]
    cp[C_L : C_L + 5] = [g.l_gain(c) for c in CHANNELS]
    cp[C_GAMMA : C_GAMMA + 5] = [getattr(g, f"Gamma_{c}") for c in CHANNELS]
    cp[C_RHO : C_RHO + 5] = [getattr(g, f"rho_{c}") for c in CHANNELS]
    cp[C_UPS : C_UPS + 3] = [getattr(g, f"upsilon_{z}") for z in FILTERED]
    cp[C_TAU : C_TAU + 3] = [getattr(g, f"tau_{z}") for z in FILTERED]
    cp[C_LEAK_A], cp[C_LEAK_C] = cfg.leakage_a, cfg.leakage_c
    cp[C_LEAK_CONST], cp[C_LEAK_FLOOR] = cfg.leakage_constant, cfg.leakage_floor
    cp[C_OMEGA_MAX] = cfg.omega_max
    cp[C_NGAIN : C_NGAIN + 4] = cfg.nussbaum_gain
    cp[C_SIGNS : C_SIGNS + 4] = rc.signs
    cp[C_LO : C_LO + 5] = rc.bounds[:, 0]
    cp[C_HI : C_HI + 5] = rc.bounds[:, 1]
    cp[C_WIDTH] = cfg.fuzzy.width
    cp[C_FZ_CENTER:C_FZ_INVHALF] = rc.fz_center.ravel()
    cp[C_FZ_INVHALF:C_SIZE] = 1.0 / rc.fz_half.ravel()
    ci = np.zeros(I_SIZE, dtype=np.int64)
    ci[I_NUSSBAUM] = NUSSBAUM_KINDS[cfg.nussbaum]
    ci[I_BARRIER] = 1 if cfg.barrier == "iblf" else 0
    ci[I_INTEGRAL] = 1 if cfg.integral else 0
    ci[I_LEAKAGE] = LEAKAGE_KINDS[cfg.leakage]
    ci[I_RULES] = rc.n_rules
    return cp, ci, lane_rules(rc.rules, tuple(len(FUZZY_INPUTS[ch]) for ch in CHANNELS))
