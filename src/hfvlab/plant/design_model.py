"""The design model (13)-(14): control gain functions g_1..g_4 and signs s_1..s_4.

The paper's controller is designed on the strict-feedback decomposition::

    V'     = zeta_V^T (f_V + g_V Phi) + d_V                 gain  s_1 g_1 on Phi
    h'     = V gamma + d_h
    gamma' = zeta_g^T (f_g + g_g alpha) + d_gamma           gain  s_2 g_2 on alpha
    alpha' = zeta_a^T (f_a + g_a Q) + d_alpha               gain  s_3 g_3 on Q
    Q'     = zeta_Q^T (f_Q + g_Q de) + d_Q                  gain  s_4 g_4 on de

With the coefficient vectors of Section II-B this gives

- s_1 g_1 = qbar S C_T,Phi(alpha) cos(alpha) / m  (the printed zeta_V is garbled; we take the Phi term
  of eq. (1), which makes g_1 exact for the full model),
- s_2 g_2 = qbar S CL_alpha / (m V)  (exact for the design model; the full model adds
  (T cos(alpha) + T_alpha sin(alpha))/(mV) from the T sin(alpha) term the paper neglects, about 1.5 %),
- s_3 g_3 = 1  (exact),
- s_4 g_4 = qbar S cbar (CM_de + k_ec CM_dc) / Iyy  (exact).

On the design model flown as a plant (D15) the imposed signs multiply these gains. A reverse fault
(D11) flips the sign that the controller sees on Phi (s_1) or de (s_4).
"""

from __future__ import annotations

import numpy as np

from .aero import thrust_coefficients
from .atmosphere import dynamic_pressure
from .flat import (
    MODEL_DESIGN,
    PP,
    X,
)
from .system import Plant

__all__ = ["signed_gains", "design_gains", "control_signs"]


def signed_gains(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The signed gains s_i g_i, i = 1..4, of the decomposition (13)-(14) at state ``x``.

    With a design-model plant vector the imposed signs ``p[PP.s1..PP.s4]`` are included.

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    ndarray, shape (4,)
        [dV'/dPhi (ft/s^2), dgamma'/dalpha (1/s), dalpha'/dQ (-), dQ'/dde (1/s^2)] of the design model.

    References
    ----------
    Lv et al., eqs. (13)-(14) and Section II-B (s_i, g_i).
    """
    V, a = x[X.V], x[X.alpha]
    qs = dynamic_pressure(V, x[X.h], p) * p[PP.s]
    cphi, _ = thrust_coefficients(a, p)
    g = np.array(
        [
            qs * cphi * np.cos(a) / p[PP.mass],
            qs * p[PP.cla] / (p[PP.mass] * V),
            1.0,
            qs * p[PP.cbar] * (p[PP.cmde] + p[PP.kec] * p[PP.cmdc]) / p[PP.iyy],
        ]
    )
    if p[PP.model] == MODEL_DESIGN:
        g *= p[[PP.s1, PP.s2, PP.s3, PP.s4]]
    return g


def design_gains(x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gain functions g_i = |s_i g_i| and signs s_i = sgn(s_i g_i) at state ``x`` (Section II-B).

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters` (n flexible modes).

    Returns
    -------
    g : ndarray, shape (4,)
        g_1..g_4 (>= 0).
    s : ndarray, shape (4,)
        s_1..s_4 in {-1, 0, +1}.
    """
    sg = signed_gains(x, p)
    return np.abs(sg), np.sign(sg)


def control_signs(plant: Plant, x: np.ndarray) -> np.ndarray:
    """The control directions s_1..s_4 a controller faces on ``plant`` at ``x``.

    These are the design-model signs with the reverse faults of the actuator chain applied (a reversed
    Phi flips s_1, a reversed elevator flips s_4; D11). The faults are applied regardless of their
    onset time ``fault_time_s``.

    Parameters
    ----------
    plant : Plant
        The plant as flown (parameters, actuator chain, model kind).
    x : ndarray, shape (5 + 2 n,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].

    Returns
    -------
    ndarray, shape (4,)
        s_1..s_4 in {-1, 0, +1}.
    """
    _, s = design_gains(x, plant.pack())
    if plant.actuators.Phi_reversed:
        s[0] = -s[0]
    if plant.actuators.de_reversed:
        s[3] = -s[3]
    return s
