"""A known-sign cascaded PI controller, as a compiled plug-in: the classical baseline next to the family.

The law is told the control directions (no Nussbaum function, no barrier, no adaptation) and uses the
trim as feed-forward:

    Phi      = Phi_trim + s_1 (-kV V~ - kVi int V~)
    gamma_c  = (h_r' - kh h~ - khi int h~) / V
    alpha_c  = alpha_trim + kg (gamma_c - gamma) + kgi int (gamma_c - gamma)
    Q_c      = ka (alpha_c - alpha)
    de       = de_trim + s_4 kQ (Q_c - Q)

with loop bandwidths separated from fast to slow (Q about 10 rad/s, alpha 3, gamma 0.5, h 0.1).

- :class:`PIBaseline` (``pi-baseline``) assumes the unfaulted vehicle's directions (like CUB with the
  nominal signs): it fails on a reversed actuator.
- :class:`PIKnown` (``pi-known``) is told the directions as flown (:attr:`PluginSetup.true_signs`): where
  an actuator is reversed it reverses its command, trim feed-forward included, so that it flies the
  same closed loop on every fault pattern, the known-sign reference for the robustness margins.

This file is also the worked example of docs/plugins.md (``examples/pi_baseline.py`` loads it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from .plugin import ControllerPlugin, PluginSetup

__all__ = ["GAINS", "PIBaseline", "PIKnown"]

GAINS = {"kV": 0.01, "kVi": 0.001, "kh": 0.1, "khi": 0.002, "kg": 8.0, "kgi": 0.5, "ka": 3.0, "kQ": 8.0}
"""The PI gains (per unit error, in ft, s, rad)."""


@njit(cache=True)
def _step(t, xc, y, ref, p, xc_dot):
    Phi0, de0, a0, s1, s4, kV, kVi, kh, khi, kg, kgi, ka, kQ = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], \
        p[9], p[10], p[11], p[12]  # fmt: skip
    V, h, gam, alpha, Q = y[0], y[1], y[2], y[3], y[4]
    eV = V - ref[0]
    eh = h - ref[3]
    gamma_c = (ref[4] - kh * eh - khi * xc[1]) / V
    eg = gamma_c - gam
    alpha_c = a0 + kg * eg + kgi * xc[2]
    Q_c = ka * (alpha_c - alpha)
    xc_dot[0] = eV
    xc_dot[1] = eh
    xc_dot[2] = eg
    Phi = Phi0 + s1 * (-kV * eV - kVi * xc[0])
    de = de0 + s4 * kQ * (Q_c - Q)
    return Phi, de


class PIBaseline(ControllerPlugin):
    """Known-sign cascaded PI with trim feed-forward, told the unfaulted vehicle's directions."""

    name = "pi-baseline"
    description = "known-sign cascaded PI with trim feed-forward, nominal directions (hfvlab.control.pi)"
    state_names = ("int_V", "int_h", "int_gamma")
    compiled = True
    step = staticmethod(_step)

    def options(self) -> dict[str, Any]:
        return dict(GAINS)

    def _signs(self, setup: PluginSetup) -> tuple[int, int, int, int]:
        return setup.nominal_signs

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        s = self._signs(setup)
        # a reversed actuator (a sign opposite to the nominal one) gets the trim with its sign reversed too
        r1 = s[0] * setup.nominal_signs[0]
        r4 = s[3] * setup.nominal_signs[3]
        return np.array([r1 * setup.trim_Phi, r4 * setup.trim_de_rad, setup.trim_alpha_rad, s[0], s[3],
                         *self.options().values()])  # fmt: skip

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        return np.zeros(3)


class PIKnown(PIBaseline):
    """The PI cascade told the vehicle's directions as flown (known-direction control)."""

    name = "pi-known"
    description = "known-sign cascaded PI with trim feed-forward, told the directions as flown (hfvlab.control.pi)"

    def _signs(self, setup: PluginSetup) -> tuple[int, int, int, int]:
        if setup.true_signs is None:
            return setup.nominal_signs
        return setup.true_signs
