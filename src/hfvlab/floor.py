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
from typing import Any, ClassVar

import numpy as np
from numba import njit
from scipy.linalg import solve_continuous_are

from .control.plugin import ControllerPlugin, PluginSetup
from .errors import InputError
from .feasibility import check_feasibility
from .linear import linearize
from .plant import load_parameters
from .plant.perturbations import Disturbance
from .scenarios.scenario import Uncertainty

__all__ = ["RATE_SCALE", "WEIGHTS", "WEIGHTS_HARDWARE", "FloorHardware", "FloorKnown", "hardware_model", "lqi_gain",
           "lqi_gain_hardware"]  # fmt: skip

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


def _settled(K: np.ndarray) -> np.ndarray:
    """``K`` to 10 significant digits: the Riccati solution differs in its last bits with the linear-algebra
    library's threads and kernels (2e-15 relative between one and two threads here), and an adaptive step turns that
    into differences of 1e-7 in a flight's indices; rounded, the same gain is flown everywhere."""
    return np.array([float(f"{v:.9e}") for v in K.ravel()]).reshape(K.shape)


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
def _plant_error(k, y, e_V, e_h, gamma_ff, alpha_ff, Q_ff, p, eta_at):
    """The deviation of the plant's state k (V, h, gamma, alpha, Q, then the bending modes) that the gain feeds back:
    the tracking errors, the attitude about the feed-forward, the modes about their trim (p[eta_at:])."""
    if k == 0:
        return e_V
    if k == 1:
        return e_h
    if k == 2:
        return y[2] - gamma_ff
    if k == 3:
        return y[3] - alpha_ff
    if k == 4:
        return y[4] - Q_ff
    return y[k] - p[eta_at + k - 5]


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
        if k < 5 + _NX_FLEX:
            e = _plant_error(k, y, e_V, e_h, ff1, ff0, ff2, p, _HEAD + _NK)
        else:
            e = xc[k - 5 - _NX_FLEX]  # the integrals
        Phi -= p[_HEAD + k] * e
        de -= p[_HEAD + m + k] * e
    return r1 * Phi, r4 * de


class FloorKnown(ControllerPlugin):
    """Exact-inversion feed-forward plus LQI feedback, told the model, the draw, the disturbances and the directions."""

    name = "floor-known"
    description = "known-model floor: exact inversion of the references plus LQI (hfvlab.floor)"
    state_names: ClassVar[tuple[str, ...]] = ("int_V", "int_h")
    compiled = True
    step = staticmethod(_step)
    weights: dict[str, float] = WEIGHTS
    grid_dt: float = 0.05
    smooth_s: float = 0.25
    feed_forward: bool = True
    knows_disturbance: bool = True
    knows_draw: bool = True

    def options(self) -> dict[str, Any]:
        out = {"weights": dict(self.weights), "grid_dt": self.grid_dt, "smooth_s": self.smooth_s,
               "feed_forward": self.feed_forward, "knows_disturbance": self.knows_disturbance}  # fmt: skip
        if not self.knows_draw:  # named only when off: the committed flights of the floor keep their fingerprints
            out["knows_draw"] = False
        return out

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        sc = setup.scenario
        if sc is None:
            raise InputError("controller floor-known: needs the scenario as flown (PluginSetup.scenario)")
        params = load_parameters(sc.params)
        if params.n_modes != 3:
            raise InputError(f"controller floor-known: flies the 3-mode vehicle; {sc.params!r} has {params.n_modes}")
        known = sc if self.knows_disturbance else sc.replace(disturbance=Disturbance(enabled=False))
        if not self.knows_draw:  # the inversion of the nominal vehicle: the draw left to the integrators
            known = known.replace(uncertainty=Uncertainty(enabled=False))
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
        K = _settled(lqi_gain(lin.A, lin.B, self.weights)[0])
        s = setup.true_signs if setup.true_signs is not None else setup.nominal_signs
        r1, r4 = s[0] * setup.nominal_signs[0], s[3] * setup.nominal_signs[3]
        head = [rep.t[0], rep.t[1] - rep.t[0], rep.t.size, r1, r4]
        return np.concatenate([head, K.ravel(), lin.trim.x[5 : 5 + _NX_FLEX], *ff])

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        return np.zeros(2)


# ---- the floor told the hardware ---------------------------------------------------------------------------------

WEIGHTS_HARDWARE: dict[str, float] = {**WEIGHTS, "h": 1.0, "de": math.radians(0.1)}
"""Bryson weights of the floor told the hardware: :data:`WEIGHTS` with 1 ft on h (0.1) and 0.1 deg on the elevator
(0.5); the actuators' rates weighted by :data:`RATE_SCALE`. Chosen on ``paper-repro-v1`` over sixteen cases: no
hardware; a 20 and a 52 ms input delay; 27 rad/s actuators (zeta 0.7); both; 400 rad/s actuators; and with unit
sensor noise (seeds 1-5 each) both, and a 40 ms input and 10 ms measurement delay with 30 rad/s actuators. Of eight
weight sets with the actuator's own frequency as the rate scale and two of them with 1, 3 and 10 1/s, the rule:
the most cases flown inside every box, ties by the lowest largest IAE_h without noise. This one and the same with
a rate scale of 3 fly 15 of 16 (this one: 52 ms, 27 rad/s and noise seed 1 leave the alpha box at 1.03 s; the other
does not fly the 400 rad/s actuators), this one with the lower largest IAE_h (22.1 against 23.8 ft s;
docs/controllers.md, "The floor told the hardware")."""

RATE_SCALE = 10.0
"""[1/s] An actuator rate's acceptable deviation is its input's times this (a deviation at the loop's bandwidth, about
1-10 rad/s, moves a position by w and its rate by up to about 10 w). The closed loop's actuator mode goes to about
-omega^2 / RATE_SCALE: weighted like a position (1), 400 rad/s actuators give a mode of -160 000 1/s and the step
gives up at 0.54 s (10: -16 000 1/s, flown); weighted by the actuator's own frequency the mode stays near -omega,
but the loop passes more sensor noise (unit noise behind a 52 ms delay and 27 rad/s actuators: the alpha box at
1.0 s). Chosen with :data:`WEIGHTS_HARDWARE`."""

_NHW = 6  # the hardware model's states: the delay's Pade state, the actuator's position and rate, per input
_NKH = 2 * (5 + _NX_FLEX + 2 + _NHW)
_HEADH = 11  # t0, dt, n, r1, r4, delay, order, omega_Phi, omega_de, zeta_Phi, zeta_de


def hardware_model(A: np.ndarray, B: np.ndarray, delay_s: float, order: int, omega: tuple[float, float],
                   zeta: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The plant (A, B) behind the scenario's input delay and actuators, as one linear model of the commands.

    Per input j (Phi, de): a delay tau by its first-order Pade approximation, z_j' = (2/tau)(u_j - z_j) with the
    delayed command 2 z_j - u_j (exp(-s tau) ~ (1 - s tau/2)/(1 + s tau/2)); then the actuator of
    :class:`hfvlab.scenarios.scenario.ActuatorLimits`: order 1, a_j' = omega_j (d_j - a_j); order 2,
    a_j'' = omega_j^2 (d_j - a_j) - 2 zeta_j omega_j a_j'. The plant is driven by a_j (or d_j without
    actuator dynamics).

    Returns
    -------
    A_h, B_h : ndarray
        States [plant (n), z_Phi, z_de, a_Phi, a_de, a_Phi', a_de'] (all six slots; the unused ones are
        decoupled, with -1 on the diagonal so the model stays stabilisable), inputs the commands (Phi, de).
    active : list of int
        The hardware slots (0-5) that are states of this hardware.
    """
    n = A.shape[0]
    Ah = np.zeros((n + _NHW, n + _NHW))
    Bh = np.zeros((n + _NHW, 2))
    Ah[:n, :n] = A
    active: list[int] = []
    for j in range(2):
        z, a, ad = n + j, n + 2 + j, n + 4 + j
        # the delayed command d_j = cd . [x_h] + dd u_j
        cd = np.zeros(n + _NHW)
        dd = 1.0
        if delay_s > 0.0:
            Ah[z, z] = -2.0 / delay_s
            Bh[z, j] = 2.0 / delay_s
            cd[z], dd = 2.0, -1.0
            active.append(j)
        else:
            Ah[z, z] = -1.0
        w, zt = omega[j], zeta[j]
        if order == 0:
            Ah[:n] += np.outer(B[:, j], cd)
            Bh[:n, j] += B[:, j] * dd
            Ah[a, a] = Ah[ad, ad] = -1.0
            continue
        Ah[:n, a] += B[:, j]
        active.append(2 + j)
        if order == 1:
            Ah[a] += w * cd
            Ah[a, a] -= w
            Bh[a, j] += w * dd
            Ah[ad, ad] = -1.0
        else:
            Ah[a, ad] = 1.0
            Ah[ad] += w * w * cd
            Ah[ad, a] -= w * w
            Ah[ad, ad] -= 2.0 * zt * w
            Bh[ad, j] += w * w * dd
            active.append(4 + j)
    return Ah, Bh, sorted(active)


def lqi_gain_hardware(A: np.ndarray, B: np.ndarray, weights: dict[str, float], delay_s: float, order: int,
                      omega: tuple[float, float], zeta: tuple[float, float],
                      hardware_weight: float, rate_scale: float | None = RATE_SCALE) -> tuple[np.ndarray, np.ndarray]:
    """:func:`lqi_gain` on the plant behind its delay and actuators (:func:`hardware_model`).

    The hardware's states cost ``hardware_weight`` times the input's weight (their deviation from the
    feed-forward command), the actuator's rate that times ``rate_scale`` [1/s] (:data:`RATE_SCALE`; None: the
    actuator's natural frequency); the gain's columns for the unused slots are zero.

    Returns
    -------
    K : ndarray, shape (2, n + 6 + 2)
        u = -K [x, x_hw, int V~, int h~].
    eigenvalues : ndarray
        Of the augmented closed loop (with the Pade delay).
    """
    Ah, Bh, active = hardware_model(A, B, delay_s, order, omega, zeta)
    n = A.shape[0]
    keep = list(range(n)) + [n + k for k in active]
    m = len(keep)
    Aa = np.zeros((m + 2, m + 2))
    Aa[:m, :m] = Ah[np.ix_(keep, keep)]
    Aa[m, 0] = 1.0
    Aa[m + 1, 1] = 1.0
    Ba = np.zeros((m + 2, 2))
    Ba[:m] = Bh[keep]
    w = [weights["V"], weights["h"], weights["gamma"], weights["alpha"], weights["Q"]]
    w += [weights["eta"]] * (n - 5)
    # a slot's acceptable deviation: the input's for the delay's state and the position, the input's times
    # rate_scale for the actuator's rate (None: the actuator's own frequency)
    rate = omega if rate_scale is None else (rate_scale, rate_scale)
    w += [hardware_weight * (weights["Phi"] if k % 2 == 0 else weights["de"]) * (rate[k % 2] if k >= 4 else 1.0)
          for k in active]  # fmt: skip
    w += [weights["int_V"], weights["int_h"]]
    Qm = np.diag([1.0 / x**2 for x in w])
    Rm = np.diag([1.0 / weights["Phi"] ** 2, 1.0 / weights["de"] ** 2])
    P = solve_continuous_are(Aa, Ba, Qm, Rm)
    Kk = np.linalg.solve(Rm, Ba.T @ P)
    K = np.zeros((2, n + _NHW + 2))
    K[:, :n] = Kk[:, :n]
    for i, k in enumerate(active):
        K[:, n + k] = Kk[:, n + i]
    K[:, n + _NHW :] = Kk[:, m:]
    return K, np.linalg.eigvals(Aa - Ba @ Kk)


@njit(cache=True)
def _interp(p, base, i, w):
    """p[base + i] interpolated linearly towards p[base + i + 1] by w."""
    return p[base + i] + w * (p[base + i + 1] - p[base + i])


@njit(cache=True)
def _step_hw(t, xc, y, ref, p, xc_dot):
    """The floor's law (:func:`_step`) with the hardware's model in the loop: u = u_ff(t) - K e,
    e = [x - x_ff(t), x_hw - x_hw,ff(t), int V~, int h~]; x_hw the controller's own copy of the delay (Pade) and
    actuators, driven by its commands (a prediction of what the actuators apply), whose feed-forward is the input
    a perfect tracker needs at t (the Pade states and positions) and zero (the rates)."""
    t0, dt, n, r1, r4 = p[0], p[1], int(p[2]), p[3], p[4]
    tau, order = p[5], int(p[6])
    s = (t - t0) / dt
    i = int(math.floor(s))
    w = s - i
    if i < 0:
        i, w = 0, 0.0
    elif i >= n - 1:
        i, w = n - 2, 1.0
    base = _HEADH + _NKH + _NX_FLEX
    alpha_ff = _interp(p, base, i, w)
    gamma_ff = _interp(p, base + n, i, w)
    Q_ff = _interp(p, base + 2 * n, i, w)
    Phi_ff = _interp(p, base + 3 * n, i, w)
    de_ff = _interp(p, base + 4 * n, i, w)
    Phi, de = Phi_ff, de_ff
    e_V = y[0] - ref[0]
    e_h = y[1] - ref[3]
    xc_dot[0] = e_V
    xc_dot[1] = e_h
    m = _NKH // 2
    for k in range(m):
        if k < 5 + _NX_FLEX:
            e = _plant_error(k, y, e_V, e_h, gamma_ff, alpha_ff, Q_ff, p, _HEADH + _NKH)
        elif k < 5 + _NX_FLEX + _NHW:
            j = k - 5 - _NX_FLEX  # z_Phi, z_de, a_Phi, a_de: about the input needed at t; the rates about 0
            ffj = 0.0 if j >= 4 else (Phi_ff if j % 2 == 0 else de_ff)
            e = xc[2 + j] - ffj
        else:
            e = xc[k - 5 - _NX_FLEX - _NHW]
        Phi -= p[_HEADH + k] * e
        de -= p[_HEADH + m + k] * e
    # the hardware's model, driven by the commands (in the controller's units; the directions are applied after)
    for j in range(2):
        u = Phi if j == 0 else de
        d = u
        if tau > 0.0:
            xc_dot[2 + j] = 2.0 / tau * (u - xc[2 + j])
            d = 2.0 * xc[2 + j] - u
        else:
            xc_dot[2 + j] = 0.0
        wj, zj = p[7 + j], p[9 + j]
        if order == 1:
            xc_dot[4 + j] = wj * (d - xc[4 + j])
            xc_dot[6 + j] = 0.0
        elif order == 2:
            xc_dot[4 + j] = xc[6 + j]
            xc_dot[6 + j] = wj * wj * (d - xc[4 + j]) - 2.0 * zj * wj * xc[6 + j]
        else:
            xc_dot[4 + j] = 0.0
            xc_dot[6 + j] = 0.0
    return r1 * Phi, r4 * de


class FloorHardware(FloorKnown):
    """:class:`FloorKnown` told the hardware too: its LQI is designed on the plant behind the scenario's input
    delay (first-order Pade) and actuators (:func:`lqi_gain_hardware`, weights :data:`WEIGHTS_HARDWARE`), and it
    carries a model of both driven by its own commands, whose states the gain feeds back (a prediction of what
    the actuators apply: the controller knows what it sent). The model starts at the feed-forward's first input.
    Without hardware in the scenario it is :class:`FloorKnown` with these weights."""

    name = "floor-hardware"
    description = "known-model floor told the input delay and the actuators (hfvlab.floor)"
    state_names = ("int_V", "int_h", "z_Phi", "z_de", "a_Phi", "a_de", "a_Phi_rate", "a_de_rate")
    step = staticmethod(_step_hw)
    weights: dict[str, float] = WEIGHTS_HARDWARE
    hardware_weight: float = 1.0
    rate_scale: float | None = RATE_SCALE

    def options(self) -> dict[str, Any]:
        return {**super().options(), "hardware_weight": self.hardware_weight, "rate_scale": self.rate_scale}

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        last = getattr(self, "_last", None)
        if last is not None and last[0] is setup:  # initial_state asks again for the same set-up
            return last[1]
        p = super().parameters(setup)  # head (5), K (26), eta trim (6), feed-forward (5 n)
        sc = setup.scenario
        act = sc.actuators
        params = load_parameters(sc.params)
        lin = linearize(params, float(setup.x0[0]), float(setup.x0[1]))
        # the measurement delay is designed for as input delay: for the linear loop the two are one delay (the
        # measured state is the plant's state of tau_m ago, driven by the command of tau_a + tau_m ago)
        delay = act.delay_s + sc.sensors.delay_s
        K = _settled(lqi_gain_hardware(lin.A, lin.B, self.weights, delay, act.order, act.omega_rad_s, act.zeta,
                                       self.hardware_weight, self.rate_scale)[0])  # fmt: skip
        head = [*p[:5], delay, act.order, *act.omega_rad_s, *act.zeta]
        out = np.concatenate([head, K.ravel(), p[_HEAD + _NK :]])
        object.__setattr__(self, "_last", (setup, out))
        return out

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        p = self.parameters(setup)
        n = int(p[2])
        base = _HEADH + _NKH + _NX_FLEX
        Phi0, de0 = p[base + 3 * n], p[base + 4 * n]
        return np.array([0.0, 0.0, Phi0, de0, Phi0, de0, 0.0, 0.0])
