"""The floor: what tracking a controller that knows the vehicle reaches on a scenario (``hfvlab.floor:FloorKnown``).

Before the family is judged against the paper's Table I, ask what any controller can reach on this vehicle with
these boxes, actuators and disturbances. :class:`FloorKnown` is told everything the adaptive designs are not: the
model, the coefficient-uncertainty draw, the disturbances and the control directions as flown. Its law is

    u = u_ff(t) - K [x - x_ff(t), int (V - V_r), int (h - h_r)],       u = (Phi, de),

- the feed-forward ``u_ff`` and the state ``x_ff = (V_r, h_r, gamma_ff, alpha_ff, Q_ff)`` are the exact inversion of
  the references on the vehicle as flown, disturbances included (:func:`hfvlab.feasibility.check_feasibility`: the
  inputs a perfect tracker needs), on a grid of ``grid_dt`` seconds, interpolated linearly and averaged over
  ``smooth_s`` (the inversion differentiates the disturbances, whose rates jump where they start: a perfect tracker
  would need an impulse of elevator there);
- ``K`` is the LQR gain of the full linear model (rigid states and bending modes, eqs. 1-12 linearised at the
  initial trim of the nominal vehicle by :func:`hfvlab.linear.linearize`) augmented with the integrals of the V and
  h errors, with Bryson weights (:data:`WEIGHTS`: the largest acceptable deviation of each state and input);
- a reversed actuator (a direction opposite to the nominal one) gets its command reversed, feed-forward included.

It is a reference, not a proposal: it needs the exact model and the disturbance in advance. Its numbers are the
floor a known-model design reaches; docs/controllers.md ("The floor") gives them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from scipy.linalg import solve_continuous_are

from .control.plugin import ControllerPlugin, PluginSetup
from .errors import InputError
from .feasibility import check_feasibility
from .linear import linearize
from .plant import load_parameters
from .plant.perturbations import Disturbance

__all__ = ["WEIGHTS", "FloorKnown", "lqi_gain"]

WEIGHTS: dict[str, float] = {"V": 0.1, "h": 0.1, "gamma": math.radians(0.01), "alpha": math.radians(0.03),
                             "Q": math.radians(0.1), "eta": 1.0, "int_V": 1.0, "int_h": 1.0, "Phi": 0.05,
                             "de": math.radians(0.5)}  # fmt: skip
"""Bryson weights of the LQI design: the deviation of each state [ft/s, ft, rad, rad, rad/s, -] and integral
[ft, ft s] and of each input [-, rad] that costs as much as any other (Q = diag(1/w^2), R = diag(1/w^2)). Set
on ``paper-repro-v1``: with 0.05 deg on alpha the first half second's transient overshoots the alpha box by
0.003 deg; 0.03 keeps it inside."""

_NX_FLEX = 6  # the bending modes' states the gain reads (3 modes: eta_i, eta_i')
_HEAD = 5  # t0, dt, n, r1, r4
_NK = 2 * (5 + _NX_FLEX + 2)


def lqi_gain(A: np.ndarray, B: np.ndarray, weights: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The LQR gain of (A, B) augmented with the integrals of its first two states (V, h).

    Parameters
    ----------
    A, B : ndarray, shapes (n, n), (n, 2)
        The linear model in deviations (:class:`hfvlab.linear.LinearModel`), states V, h, gamma, alpha, Q, then the
        bending modes.
    weights : dict
        Bryson weights (:data:`WEIGHTS`).

    Returns
    -------
    K : ndarray, shape (2, n + 2)
        u = -K [x, int V~, int h~].
    eigenvalues : ndarray
        Of the augmented closed loop A_a - B_a K (all in the left half plane).
    """
    n = A.shape[0]
    Aa = np.zeros((n + 2, n + 2))
    Aa[:n, :n] = A
    Aa[n, 0] = 1.0
    Aa[n + 1, 1] = 1.0
    Ba = np.zeros((n + 2, 2))
    Ba[:n] = B
    w = [weights["V"], weights["h"], weights["gamma"], weights["alpha"], weights["Q"]]
    w += [weights["eta"]] * (n - 5) + [weights["int_V"], weights["int_h"]]
    Qm = np.diag([1.0 / x**2 for x in w])
    Rm = np.diag([1.0 / weights["Phi"] ** 2, 1.0 / weights["de"] ** 2])
    P = solve_continuous_are(Aa, Ba, Qm, Rm)
    K = np.linalg.solve(Rm, Ba.T @ P)
    return K, np.linalg.eigvals(Aa - Ba @ K)


@njit(cache=True)
def _step(t, xc, y, ref, p, xc_dot):
    """u = u_ff(t) - K e, e = [x - x_ff(t), int V~, int h~]; p = [t0, dt, n, r1, r4, K (2 x 13), eta_trim (6),
    alpha_ff, gamma_ff, Q_ff, Phi_ff, de_ff (n each)]."""
    t0, dt, n, r1, r4 = p[0], p[1], int(p[2]), p[3], p[4]
    s = (t - t0) / dt
    i = int(math.floor(s))
    w = s - i
    if i < 0:
        i, w = 0, 0.0
    elif i >= n - 1:
        i, w = n - 2, 1.0
    base = _HEAD + _NK + _NX_FLEX
    ff0 = p[base + i] + w * (p[base + i + 1] - p[base + i])
    ff1 = p[base + n + i] + w * (p[base + n + i + 1] - p[base + n + i])
    ff2 = p[base + 2 * n + i] + w * (p[base + 2 * n + i + 1] - p[base + 2 * n + i])
    Phi = p[base + 3 * n + i] + w * (p[base + 3 * n + i + 1] - p[base + 3 * n + i])
    de = p[base + 4 * n + i] + w * (p[base + 4 * n + i + 1] - p[base + 4 * n + i])
    e_V = y[0] - ref[0]
    e_h = y[1] - ref[3]
    xc_dot[0] = e_V
    xc_dot[1] = e_h
    m = _NK // 2
    for k in range(m):
        if k == 0:
            e = e_V
        elif k == 1:
            e = e_h
        elif k == 2:
            e = y[2] - ff1  # gamma
        elif k == 3:
            e = y[3] - ff0  # alpha
        elif k == 4:
            e = y[4] - ff2  # Q
        elif k < 5 + _NX_FLEX:
            e = y[k] - p[_HEAD + _NK + k - 5]  # the bending modes about their trim
        else:
            e = xc[k - 5 - _NX_FLEX]  # the integrals
        Phi -= p[_HEAD + k] * e
        de -= p[_HEAD + m + k] * e
    return r1 * Phi, r4 * de


class FloorKnown(ControllerPlugin):
    """Exact-inversion feed-forward plus LQI feedback, told the model, the draw, the disturbances and the directions."""

    name = "floor-known"
    description = "known-model floor: exact inversion of the references plus LQI (hfvlab.floor)"
    state_names = ("int_V", "int_h")
    compiled = True
    step = staticmethod(_step)
    weights: dict[str, float] = WEIGHTS
    grid_dt: float = 0.05
    smooth_s: float = 0.25
    feed_forward: bool = True
    knows_disturbance: bool = True

    def options(self) -> dict[str, Any]:
        return {"weights": dict(self.weights), "grid_dt": self.grid_dt, "smooth_s": self.smooth_s,
                "feed_forward": self.feed_forward, "knows_disturbance": self.knows_disturbance}  # fmt: skip

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        sc = setup.scenario
        if sc is None:
            raise InputError("controller floor-known: needs the scenario as flown (PluginSetup.scenario)")
        params = load_parameters(sc.params)
        if params.n_modes != 3:
            raise InputError(f"controller floor-known: flies the 3-mode vehicle; {sc.params!r} has {params.n_modes}")
        known = sc if self.knows_disturbance else sc.replace(disturbance=Disturbance(enabled=False))
        rep = check_feasibility(known.with_simulation(horizon_s=sc.simulation.horizon_s), grid_dt=self.grid_dt)
        need = rep.needed
        d2r = math.pi / 180.0
        ff = [need["alpha_deg"] * d2r, need["gamma_deg"] * d2r, need["Q_deg_s"] * d2r, need["Phi"], need["de_deg"] * d2r]
        if not all(np.all(np.isfinite(f)) for f in ff):
            raise InputError(f"controller floor-known: the references of {sc.id!r} cannot be inverted everywhere "
                             "(hfvlab feasibility says where)")  # fmt: skip
        if not self.feed_forward:  # the trim alone (the ablation)
            trim = (setup.trim_alpha_rad, 0.0, 0.0, setup.trim_Phi, setup.trim_de_rad)
            ff = [np.full_like(f, v) for f, v in zip(ff, trim, strict=True)]
        elif self.smooth_s > 0.0:
            k = max(1, int(round(self.smooth_s / self.grid_dt)))
            kernel = np.ones(2 * k + 1) / (2 * k + 1)
            ff = [np.convolve(np.pad(f, k, mode="edge"), kernel, mode="valid") for f in ff]
        lin = linearize(params, float(setup.x0[0]), float(setup.x0[1]))
        K, _ = lqi_gain(lin.A, lin.B, self.weights)
        s = setup.true_signs if setup.true_signs is not None else setup.nominal_signs
        r1, r4 = s[0] * setup.nominal_signs[0], s[3] * setup.nominal_signs[3]
        head = [rep.t[0], rep.t[1] - rep.t[0], rep.t.size, r1, r4]
        return np.concatenate([head, K.ravel(), lin.trim.x[5 : 5 + _NX_FLEX], *ff])

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        return np.zeros(2)
