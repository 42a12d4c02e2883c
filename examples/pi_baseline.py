"""A known-sign cascaded PI controller as an hfvlab plug-in (compiled with Numba).

The law assumes the nominal control directions (like CUB) and uses the trim as feed-forward:

    Phi      = Phi_trim + s_1 (-kV V~ - kVi int V~)
    gamma_c  = (h_r' - kh h~ - khi int h~) / V
    alpha_c  = alpha_trim + kg (gamma_c - gamma) + kgi int (gamma_c - gamma)
    Q_c      = ka (alpha_c - alpha)
    de       = de_trim + s_4 kQ (Q_c - Q)

with loop bandwidths separated from fast to slow (Q about 10 rad/s, alpha 3, gamma 0.5, h 0.1).
Run it:

    hfvlab simulate paper-nominal-v1 --controller examples/pi_baseline.py:PIBaseline
    python examples/compare_with_pca.py
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hfvlab.control.plugin import ControllerPlugin, PluginSetup

GAINS = {"kV": 0.01, "kVi": 0.001, "kh": 0.1, "khi": 0.002, "kg": 8.0, "kgi": 0.5, "ka": 3.0, "kQ": 8.0}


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
    """Known-sign cascaded PI with trim feed-forward (no Nussbaum function, no barrier)."""

    name = "pi-baseline"
    description = "known-sign cascaded PI with trim feed-forward (examples/pi_baseline.py)"
    state_names = ("int_V", "int_h", "int_gamma")
    compiled = True
    step = staticmethod(_step)

    def options(self):
        return dict(GAINS)

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        s = setup.nominal_signs
        return np.array([setup.trim_Phi, setup.trim_de_rad, setup.trim_alpha_rad, s[0], s[3], *GAINS.values()])

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        return np.zeros(3)
