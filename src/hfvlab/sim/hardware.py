"""What a real vehicle adds to the paper's loop: actuator dynamics and rate limits, sensors, delays.

The paper's plant moves its actuators instantly, measures every state exactly and has no delay; so do
the scenarios of the paper (every option here is off in them). With the options on, the closed loop is

    controller --u_c(t)--> input delay --u_c(t - d_u)--> faults, saturation (D10, D11) --target-->
    actuator (order 0, 1 or 2, rate-limited) --u(t)--> plant (1)-(12)
    plant --x(t)--> measurement delay --x(t - d_y)--> + bias + noise(t) --y(t)--> controller

- **Actuators** (states of the closed loop, after the controller's): order 1,
  ``d' = sat_r(omega (d_t - d))``; order 2, ``d' = sat_r(r)``, ``r' = omega^2 (d_t - d) - 2 zeta omega r``
  (the rate state stops integrating while it is held at the limit). The actuators start at the trim.
- **Delays** are pure: the delayed signal is the signal's history, interpolated linearly between the
  accepted steps of the integration (the step never exceeds the shortest delay, so every value looked
  up is already known). Before the run starts the vehicle flew at the trim (the commands were those
  that gave it, reversed where a reverse fault acts from t = 0) and the state was x(0).
- **Noise** on each of V, h, gamma, alpha, Q is band-limited: seeded Gaussian samples of the given
  standard deviation at twice the bandwidth, interpolated linearly (a deterministic function of time,
  so an adaptive step sees the same noise whatever its size, and a run is reproducible anywhere).
  The step never exceeds the sample spacing. **Bias** is a constant offset per state.

The controller family reads only the five rigid states; a plug-in receives the flexible states
unmeasured (true values). Tracking errors and metrics are computed from the true state.

Everything here is plain Python compiled by Numba inside the loop (:mod:`hfvlab.sim.closed_loop`);
:func:`pack` builds the arrays from a scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from ..flat import FlatLayout
from ..plant.perturbations import ACTUATOR_VECTOR, actuate
from ..scenarios.scenario import MAX_NOISE_SAMPLES  # the limit a scenario is checked against, before any allocation

__all__ = ["HARDWARE", "HISTORY_ROWS", "MAX_NOISE_SAMPLES", "Hardware", "pack", "noise_table", "history_clear",
           "history_push", "delayed", "measure", "actuators", "MEASURED"]  # fmt: skip

MEASURED = ("V", "h", "gamma", "alpha", "Q")
"""The states the sensors measure, in the plant's order."""

HARDWARE = FlatLayout(
    "hardware vector",
    [
        ("order", 1, "-", (), "actuator order: 0 ideal (the paper), 1 first, 2 second"),
        ("omega", 2, "rad/s", ("omega_Phi", "omega_de"), "actuator bandwidth / natural frequency"),
        ("zeta", 2, "-", ("zeta_Phi", "zeta_de"), "actuator damping (order 2)"),
        ("rate", 2, ("1/s", "rad/s"), ("rate_Phi", "rate_de"), "rate limits (inf: none)"),
        ("u_delay", 1, "s", (), "input delay"),
        ("y_delay", 1, "s", (), "measurement delay"),
        ("spacing", 1, "s", (), "history spacing kept for the delays"),
        ("sensing", 1, "-", (), "1: the controller reads measurements (bias, noise or a delay is on)"),
        ("bias", 5, ("ft/s", "ft", "rad", "rad", "rad/s"), (), "sensor biases of V, h, gamma, alpha, Q"),
        ("noise_on", 1, "-", (), "1: add the noise table"),
        ("noise_t0", 1, "s", (), "time of the first noise sample"),
        ("noise_dt", 1, "s", (), "noise sample spacing, 1 / (2 bandwidth)"),
        ("u_pre", 2, ("-", "rad"), (), "commands before the run (those that gave the trim)"),
        ("y_pre", 5, ("ft/s", "ft", "rad", "rad", "rad/s"), (), "state before the run (x(0))"),
    ],
)
"""The flat vector the compiled loop reads for actuators, delays and sensors."""
_H = HARDWARE.at
_A = ACTUATOR_VECTOR.at

HISTORY_ROWS = 512
"""Rows of the delay history ring (t, Phi_c, de_c, V, h, gamma, alpha, Q); rows closer than the spacing
(shortest delay / 128) are merged, so a delay's window is at most ~130 rows."""


@dataclass(frozen=True, eq=False)
class Hardware:
    """The arrays the compiled loop reads: the hardware vector, noise table, history ring and scratch.

    Attributes
    ----------
    hw : ndarray
        :data:`HARDWARE` vector.
    noise : ndarray, shape (5, n)
        Noise samples per measured state (internal units), n >= 2.
    hist : ndarray, shape (HISTORY_ROWS, 8)
        Delay history (written during the run).
    hptr : ndarray of int64, shape (2,)
        Newest row and number of rows of ``hist``.
    xm : ndarray
        Scratch: the state as the controller sees it.
    """

    hw: np.ndarray
    noise: np.ndarray
    hist: np.ndarray
    hptr: np.ndarray
    xm: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        """``hw``, ``noise``, ``hist``, ``hptr``, ``xm`` by name, the fields of the closed loop's model bundle
        (:class:`hfvlab.sim.bundles.FamilyModel`)."""
        return {"hw": self.hw, "noise": self.noise, "hist": self.hist, "hptr": self.hptr, "xm": self.xm}

    @property
    def max_step_s(self) -> float:
        """The longest step the integration may take: the shortest delay and the noise spacing (inf: none)."""
        hw = self.hw
        cands = [d for d in (hw[_H.u_delay], hw[_H.y_delay]) if d > 0.0]
        if hw[_H.noise_on] != 0.0:
            cands.append(hw[_H.noise_dt])
        return float(min(cands)) if cands else math.inf


def noise_table(sigma: np.ndarray, bandwidth_hz: float, horizon_s: float, seed: int) -> np.ndarray:
    """Seeded Gaussian samples of standard deviation ``sigma`` per state, at twice the bandwidth.

    Parameters
    ----------
    sigma : ndarray, shape (5,)
        Standard deviations of V, h, gamma, alpha, Q in internal units (ft/s, ft, rad, rad, rad/s).
    bandwidth_hz : float
        Bandwidth B; the samples are 1 / (2 B) apart.
    horizon_s : float
        Length of flight the table covers (two samples beyond it).
    seed : int
        Seed of :func:`numpy.random.default_rng` (the same table on every machine).

    Returns
    -------
    ndarray, shape (5, n)
        Column k is the noise at k / (2 B); the table of a shorter horizon is the first columns of a longer one's.
    """
    n = int(math.ceil(horizon_s * 2.0 * bandwidth_hz)) + 3
    rng = np.random.default_rng(seed)
    # drawn sample by sample (the five states of one instant together), so that a shorter flight meets the first
    # part of a longer one's noise
    return np.ascontiguousarray((rng.standard_normal((n, 5)) * np.asarray(sigma, dtype=float)[None, :]).T)


def pack(order: int, omega: tuple[float, float], zeta: tuple[float, float], rate: tuple[float, float],
         u_delay: float, y_delay: float, bias: np.ndarray, sigma: np.ndarray, bandwidth_hz: float, seed: int,
         horizon_s: float, u_pre: tuple[float, float], y_pre: np.ndarray, nx: int) -> Hardware:  # fmt: skip
    """The arrays of :class:`Hardware` (internal units: rad, rad/s).

    Parameters
    ----------
    order : {0, 1, 2}
        Actuator order.
    omega, zeta, rate : (Phi, de)
        Bandwidths [rad/s], dampings and rate limits [1/s, rad/s] (inf: none).
    u_delay, y_delay : float
        Input and measurement delays [s].
    bias, sigma : ndarray, shape (5,)
        Sensor biases and noise standard deviations of V, h, gamma, alpha, Q.
    bandwidth_hz : float
        Noise bandwidth.
    seed : int
        Noise seed.
    horizon_s : float
        Flight length (the noise table covers it).
    u_pre : (float, float)
        Commands before the run (those that gave the trim, through the faults acting at the start).
    y_pre : ndarray, shape (5,)
        Rigid state at the start.
    nx : int
        Closed-loop state size (the scratch copy).

    Returns
    -------
    Hardware
    """
    sigma = np.asarray(sigma, dtype=float)
    bias = np.asarray(bias, dtype=float)
    noise_on = bool(np.any(sigma > 0.0))
    noise = noise_table(sigma, bandwidth_hz, horizon_s, seed) if noise_on else np.zeros((5, 2))
    delays = [d for d in (u_delay, y_delay) if d > 0.0]
    sensing = noise_on or bool(np.any(bias != 0.0)) or y_delay > 0.0
    hw = HARDWARE.pack({
        "order": float(order), "omega": list(omega), "zeta": list(zeta), "rate": list(rate), "u_delay": u_delay,
        "y_delay": y_delay, "spacing": min(delays) / 128.0 if delays else 0.0, "sensing": 1.0 if sensing else 0.0,
        "bias": bias, "noise_on": 1.0 if noise_on else 0.0, "noise_t0": 0.0,
        "noise_dt": 1.0 / (2.0 * bandwidth_hz), "u_pre": list(u_pre), "y_pre": np.asarray(y_pre, dtype=float),
    })  # fmt: skip
    return Hardware(hw, noise, np.zeros((HISTORY_ROWS, 8)), np.zeros(2, dtype=np.int64), np.empty(nx))


# ---- the delay history ------------------------------------------------------------------------------------
@register_jitable
def history_clear(hptr: np.ndarray) -> None:
    """Forget the history (at the start of a run)."""
    hptr[0] = 0
    hptr[1] = 0


@register_jitable
def history_push(t: float, x: np.ndarray, Phi_c: float, de_c: float, hw: np.ndarray, hist: np.ndarray,
                 hptr: np.ndarray) -> None:  # fmt: skip
    """Append (t, commands, rigid state) after an accepted step; a row closer than the spacing to the one
    before the newest replaces the newest, so the newest row is always the last accepted point."""
    if hw[_H.u_delay] <= 0.0 and hw[_H.y_delay] <= 0.0:
        return
    cap = hist.shape[0]
    n = hptr[1]
    k = hptr[0]
    if n == 0:
        k = 0
        n = 1
    elif t <= hist[k, 0] or (n >= 2 and t - hist[(k - 1) % cap, 0] < hw[_H.spacing]):
        pass  # replace the newest row
    else:
        k = (k + 1) % cap
        n = min(n + 1, cap)
    hist[k, 0] = t
    hist[k, 1] = Phi_c
    hist[k, 2] = de_c
    for j in range(5):
        hist[k, 3 + j] = x[j]
    hptr[0] = k
    hptr[1] = n


@register_jitable
def delayed(tq: float, col: int, hist: np.ndarray, hptr: np.ndarray, pre: float) -> float:
    """Column ``col`` of the history at time ``tq``, interpolated linearly; ``pre`` before the first row.

    A time after the newest row (a fixed step longer than the delay) holds the newest value.
    """
    n = hptr[1]
    if n == 0:
        return pre
    cap = hist.shape[0]
    k = hptr[0]
    oldest = (k - n + 1) % cap
    if tq < hist[oldest, 0]:
        return pre
    j = k
    for _ in range(n - 1):
        if hist[j, 0] <= tq:
            break
        j = (j - 1) % cap
    if j == k:
        return hist[k, col]
    nxt = (j + 1) % cap
    t1 = hist[j, 0]
    t2 = hist[nxt, 0]
    if t2 <= t1:
        return hist[nxt, col]
    s = (tq - t1) / (t2 - t1)
    return hist[j, col] + s * (hist[nxt, col] - hist[j, col])


# ---- sensors ------------------------------------------------------------------------------------------------
@register_jitable
def _noise_at(t: float, j: int, hw: np.ndarray, noise: np.ndarray) -> float:
    u = (t - hw[_H.noise_t0]) / hw[_H.noise_dt]
    n = noise.shape[1]
    if u <= 0.0:
        return noise[j, 0]
    i = int(math.floor(u))
    if i >= n - 1:
        return noise[j, n - 1]
    s = u - i
    return noise[j, i] + s * (noise[j, i + 1] - noise[j, i])


@register_jitable(inline="always")
def pre_command(hw: np.ndarray, j: int) -> float:
    """The command flown before the run on input j (0 Phi, 1 delta_e [rad]): the one that gave the trim."""
    return hw[_H.u_pre + j]


@register_jitable
def measure(t: float, x: np.ndarray, hw: np.ndarray, noise: np.ndarray, hist: np.ndarray, hptr: np.ndarray,
            xm: np.ndarray) -> np.ndarray:  # fmt: skip
    """The state as the controller sees it: ``x`` itself when no sensor option is on, otherwise a copy
    whose V, h, gamma, alpha, Q are delayed, biased and noisy (the other elements are x's)."""
    if hw[_H.sensing] == 0.0:
        return x
    for j in range(x.shape[0]):
        xm[j] = x[j]
    d = hw[_H.y_delay]
    for j in range(5):
        y = delayed(t - d, 3 + j, hist, hptr, hw[_H.y_pre + j]) if d > 0.0 else x[j]
        y += hw[_H.bias + j]
        if hw[_H.noise_on] != 0.0:
            y += _noise_at(t, j, hw, noise)
        xm[j] = y
    return xm


# ---- actuators ------------------------------------------------------------------------------------------------
@register_jitable
def _clip(v: float, lim: float) -> float:
    return min(max(v, -lim), lim)


@register_jitable
def actuators(t: float, x: np.ndarray, ac: int, Phi_c: float, de_c: float, hw: np.ndarray, A: np.ndarray,
              hist: np.ndarray, hptr: np.ndarray, xdot: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """Commands to applied inputs: input delay, faults and saturation (D10, D11), actuator dynamics.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray
        Closed-loop state; the actuator states from ``x[ac]`` on (positions Phi, de, then rates for order 2).
    ac : int
        Offset of the actuator states.
    Phi_c, de_c : float
        The controller's commands at t.
    hw, A : ndarray
        Hardware vector (:data:`HARDWARE`) and actuator vector (:data:`~hfvlab.plant.perturbations.ACTUATOR_VECTOR`).
    hist, hptr : ndarray
        Delay history.
    xdot : ndarray
        Receives the actuator state derivatives.

    Returns
    -------
    Phi, de : float
        Applied inputs.
    """
    d = hw[_H.u_delay]
    if d > 0.0:
        Phi_c = delayed(t - d, 1, hist, hptr, hw[_H.u_pre])
        de_c = delayed(t - d, 2, hist, hptr, hw[_H.u_pre + 1])
    Phi_t, de_t = actuate(t, Phi_c, de_c, A)
    order = hw[_H.order]
    if order == 0.0:
        return Phi_t, de_t
    for c in range(2):
        target = Phi_t if c == 0 else de_t
        w = hw[_H.omega + c]
        lim = hw[_H.rate + c]
        pos = x[ac + c]
        if order == 1.0:
            xdot[ac + c] = _clip(w * (target - pos), lim)
        else:
            r = x[ac + 2 + c]
            xdot[ac + c] = _clip(r, lim)
            rdot = w * w * (target - pos) - 2.0 * hw[_H.zeta + c] * w * r
            if abs(r) >= lim and rdot * r > 0.0:
                rdot = 0.0  # held at the rate limit: the rate state does not wind up
            xdot[ac + 2 + c] = rdot
    Phi = x[ac]
    de = x[ac + 1]
    if A[_A.sat_on] != 0.0 and order == 2.0:  # a second-order actuator can overshoot: the stops hold it
        Phi = min(max(Phi, A[_A.Phi_min]), A[_A.Phi_max])
        de = min(max(de, A[_A.de_min]), A[_A.de_max])
    return Phi, de
