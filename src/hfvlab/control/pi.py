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

from ..flat import Block, FlatLayout
from .plugin import ControllerPlugin, PluginSetup

__all__ = ["GAINS", "PARAMS", "PIBaseline", "PIKnown"]

GAINS = {"kV": 0.01, "kVi": 0.001, "kh": 0.1, "khi": 0.002, "kg": 8.0, "kgi": 0.5, "ka": 3.0, "kQ": 8.0}
"""The PI gains (per unit error, in ft, s, rad)."""

PARAMS = FlatLayout(
    "PI parameters",
    [
        Block("Phi0", 1, "-", (), "throttle at the trim (its sign reversed with a reversed throttle)"),
        Block("de0", 1, "rad", (), "elevator at the trim (its sign reversed with a reversed elevator)"),
        Block("alpha0", 1, "rad", (), "angle of attack at the trim"),
        Block("s1", 1, "-", (), "direction of the throttle assumed"),
        Block("s4", 1, "-", (), "direction of the elevator assumed"),
        *(Block(k, 1, "per unit error", (), f"gain {k}") for k in GAINS),
    ],
)
"""The step's parameter vector (:meth:`PIBaseline.parameters` packs it, ``_step`` reads it by name)."""
P = PARAMS.at


@njit(cache=True)
def _step(t, xc, y, ref, p, xc_dot):
    Phi0, de0, a0, s1, s4 = p[P.Phi0], p[P.de0], p[P.alpha0], p[P.s1], p[P.s4]
    kV, kVi, kh, khi, kg, kgi, ka, kQ = (p[P.kV], p[P.kVi], p[P.kh], p[P.khi], p[P.kg], p[P.kgi], p[P.ka],
                                         p[P.kQ])  # fmt: skip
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
        return PARAMS.pack({"Phi0": r1 * setup.trim_Phi, "de0": r4 * setup.trim_de_rad,
                            "alpha0": setup.trim_alpha_rad, "s1": s[0], "s4": s[3], **self.options()})  # fmt: skip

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
