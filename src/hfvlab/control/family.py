"""The controller family of Section III, written once, to be read next to the paper (D14).

One backstepping / dynamic-surface design in the paper's order: the velocity channel (20)-(27), then
the altitude channel in four steps (28)-(51). Each ingredient has options (Nussbaum proposed |
conventional | none, barrier iblf | none, integral terms, leakage), so PCA, CCB, CUB and every
ablation are the same code (:mod:`hfvlab.control.presets`).

:func:`family_law` is plain Python that Numba can compile. The compiled simulator compiles it inside
the closed loop; the readable reference runs the very same function in the interpreter
(:mod:`hfvlab.sim.closed_loop`). Its data come from three declared layouts, from which every offset,
name and unit is generated (:mod:`hfvlab.flat`):

- :data:`PARAMS`, the controller's parameter vector (gains per channel, options, boxes, fuzzy
  normalisation), packed by :func:`hfvlab.control.resolved.pack_parameters`;
- :data:`STATE`, the controller's states (omega, integrals, Psi^, Upsilon^, filter outputs), followed by
  the fuzzy weights W^ (5 p);
- :data:`SIGNALS`, the signals the law records (virtual commands, filter rates, N_i, sigma, beta_x,
  errors, u_d).

Legend (paper symbol -> code)::

    x~ = x - x_r        error of channel x (x_r = V_r, h_r, gamma_c, alpha_c, Q_c)   e_x
    beta_x(x)           barrier weight of (22); 1 without barrier                      b_x
    W^_x^T phi_x(x_x)   fuzzy approximator (17)-(18) on the inputs x_x of (23)-(49)    Wphi
    Psi^_x              robust-term estimate                                           state Psi
    Upsilon^_z, y_z     filter estimate and boundary-layer error of (30)-(33)          state Ups, y_z
    omega_i, N_i        Nussbaum argument and gain                                     state omega, N_i
    sigma(t)            leakage / smoothing function                                   sigma
    u_d                 phi_d, alpha_d, Q_d, delta_d: the law before the Nussbaum gain
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from ..flat import Block, FlatLayout
from .blocks.barrier import beta
from .blocks.fuzzy import basis_at
from .blocks.nussbaum import NUSSBAUM_NONE, nussbaum
from .blocks.robust import dsc_rate, leakage, robust_term
from .config import CHANNELS, CONTROLLER_FIELDS, FILTERED, FUZZY_FIELDS, option_blocks

__all__ = ["PARAMS", "STATE", "SIGNALS", "FUZZY_INPUTS", "MAX_FUZZY_INPUTS", "family_law", "state_size",
           "state_names", "state_units"]  # fmt: skip

# Inputs of the five approximators, (23), (34), (41), (45), (49).
FUZZY_INPUTS: dict[str, tuple[str, ...]] = {
    "V": ("V", "V_r", "V_r_dot"),
    "h": ("h", "h_r", "h_r_dot"),
    "gamma": ("h", "gamma", "gamma_c", "gamma_c_dot"),
    "alpha": ("h", "gamma", "alpha", "alpha_c", "alpha_c_dot"),
    "Q": ("h", "gamma", "alpha", "Q", "Q_c", "Q_c_dot"),
}
MAX_FUZZY_INPUTS = 6

_CH = tuple(f"[{c}]" for c in CHANNELS)
_FI = tuple(f"[{z}]" for z in FILTERED)
_ERR_UNITS = ("ft/s", "ft", "rad", "rad", "rad/s")

PARAMS = FlatLayout(
    "controller parameters",
    [
        Block("kappa", 5, "per unit error", tuple("kappa" + c for c in _CH), "proportional gains kappa_x (D16)"),
        Block("l", 5, "per unit error s", tuple("l" + c for c in _CH), "integral gains l_x"),
        Block("Gamma", 5, "-", tuple("Gamma" + c for c in _CH), "fuzzy adaptation gains, Gamma_x = Gamma I"),
        Block("rho", 5, "-", tuple("rho" + c for c in _CH), "Psi^_x adaptation gains"),
        Block("upsilon", 3, "-", tuple("upsilon" + c for c in _FI), "Upsilon^_z adaptation gains"),
        Block("tau", 3, "s", tuple("tau" + c for c in _FI), "DSC filter time constants"),
        *option_blocks(CONTROLLER_FIELDS),  # the options the law reads, each declared once (config.Option)
        Block(
            "nussbaum_scale",
            4,
            "-",
            tuple(f"nussbaum_scale[{i}]" for i in range(1, 5)),
            "constant c_i of c_i N_i (1 as printed; nussbaum_magnitude / |N_i(omega_i(0))|)",
        ),
        Block("signs", 4, "-", tuple(f"signs[{i}]" for i in range(1, 5)), "signs assumed without Nussbaum"),
        Block("lo", 5, _ERR_UNITS, tuple("lo" + c for c in _CH), "lower bounds of the boxes"),
        Block("hi", 5, _ERR_UNITS, tuple("hi" + c for c in _CH), "upper bounds of the boxes"),
        Block("de_stop", 1, "rad", (), "the elevator's travel on either side, the nearer stop (0: none)"),
        *option_blocks(FUZZY_FIELDS),
        Block("fz_center", 5 * MAX_FUZZY_INPUTS, "input unit", (), "centre of each approximator's inputs"),
        Block("fz_inv_half", 5 * MAX_FUZZY_INPUTS, "1/input unit", (), "inverse half-width of the inputs"),
    ],
)
"""The controller parameter vector (one float64 vector; options as small integers)."""
CP = PARAMS.at

STATE = FlatLayout(
    "controller state",
    [
        Block("omega", 4, "-", ("omega1", "omega2", "omega3", "omega4"), "Nussbaum arguments omega_i", 1e-2),
        Block(
            "integral",
            5,
            ("ft s", "ft s", "rad s", "rad s", "rad"),
            tuple("int_" + c for c in CHANNELS),
            "integrals of the errors x~",
            (1.0, 1.0, 1e-3, 1e-3, 1e-3),
        ),
        Block("Psi", 5, "-", tuple("Psi_" + c for c in CHANNELS), "robust-term estimates Psi^_x"),
        Block("Ups", 3, "-", tuple("Ups_" + z for z in FILTERED), "filter estimates Upsilon^_z"),
        Block("filt", 3, ("rad", "rad", "rad/s"), ("gamma_c", "alpha_c", "Q_c"), "DSC filter outputs (31)-(33)", 1e-3),
        Block(
            "flips",
            4,
            "-",
            ("flips1", "flips2", "flips3", "flips4"),
            "sign flips of omega_1..omega_4 by the supervisory search so far (constant between flips)",
        ),
        Block(
            "flip_time",
            4,
            "s",
            ("flip_time1", "flip_time2", "flip_time3", "flip_time4"),
            "time of each channel's last flip (constant between flips)",
            1e3,
        ),
        Block(
            "observer",
            3,
            ("ft", "ft/s", "ft/s^2"),
            ("h_hat", "d_h_hat", "d_h_hat_dot"),
            "the altitude channel's disturbance observer: h^, d^_h and (order 2) d^_h' (constant when it is off)",
            (1.0, 1e-2, 1e-3),
        ),
        Block("governed", 1, "ft", ("h_g",), "the governed altitude reference (constant when the governor is off)"),
    ],
)
"""The controller's states before the fuzzy weights; W^_V, ..., W^_Q (p each) follow at ``STATE.size``."""
CS = STATE.at
W0 = STATE.size  # the fuzzy weights W^ start here, p per channel

SIGNALS = FlatLayout(
    "controller signals",
    [
        Block(
            "cmd", 3, ("rad", "rad", "rad/s"), ("gamma_cmd", "alpha_cmd", "Q_cmd"), "virtual commands (36), (41), (45)"
        ),
        Block(
            "filt_rate",
            3,
            ("rad/s", "rad/s", "rad/s^2"),
            ("gamma_c_dot", "alpha_c_dot", "Q_c_dot"),
            "filter rates (31)-(33)",
        ),
        Block("N", 4, "-", ("N1", "N2", "N3", "N4"), "Nussbaum gains N_i(omega_i) (15)"),
        Block("sigma", 1, "-", (), "sigma(t)"),
        Block("governor", 1, "-", (), "the reference governor's factor lambda in [0, 1] (1 without it)"),
        Block("beta", 5, "-", tuple("beta_" + c for c in CHANNELS), "barrier weights beta_x (22)"),
        Block("e", 3, ("rad", "rad", "rad/s"), ("e_gamma", "e_alpha", "e_Q"), "errors of the filtered channels (30)"),
        Block(
            "u_d",
            4,
            ("-", "rad", "rad/s", "rad"),
            ("phi_d", "alpha_d", "Q_d", "delta_d"),
            "the laws before the Nussbaum gain",
        ),
    ],
)
"""The signals :func:`family_law` writes at every evaluation."""
SG = SIGNALS.at

# channel indices (rows of the per-channel parameter blocks)
K_V, K_H, K_GAMMA, K_ALPHA, K_Q = 0, 1, 2, 3, 4


def state_size(n_rules: int) -> int:
    """Length of the controller state: ``STATE.size`` + 5 p fuzzy weights.

    Parameters
    ----------
    n_rules : int
        Rules p per fuzzy approximator.

    Returns
    -------
    int
        ``STATE.size`` (24) + 5 p.
    """
    return STATE.size + 5 * n_rules


def state_names(n_rules: int) -> tuple[str, ...]:
    """One label per controller state (``omega1`` ... ``W_Q[p-1]``)."""
    return STATE.names + tuple(f"W_{c}[{l}]" for c in CHANNELS for l in range(n_rules))


def state_units(n_rules: int) -> tuple[str, ...]:
    """One unit per controller state."""
    return STATE.units + ("-",) * (5 * n_rules)


@register_jitable
def _observer(cp: np.ndarray, x: np.ndarray, xdot: np.ndarray, co: int, h: float, rate: float, d_hat: float) -> None:
    """The altitude channel's extended-state disturbance observer (an extension beyond the paper).

    h' = r + d_h with r the rate the observer is told (``observer_input``: V gamma, the filter's V gamma_c or the
    command's V gamma_cmd; the paper's (14) has h' = V gamma + d_h) and d_h modelled as a constant
    (``observer_order`` 1: d' = 0) or a ramp (2: d'' = 0). With e = h - h^ and bandwidth w, all poles at -w::

        h^' = r + d^ + c1 w e,   d^' = d1^ + c2 w^2 e,   d1^' = w^3 e     (c1, c2 = 2, 1 or 3, 3)

    Told V gamma_c, d^ holds d_h and what the attitude loops leave of gamma - gamma_c; told V gamma_cmd, also
    the DSC filter's lag gamma_c - gamma_cmd. Off (w = 0), the states keep their values.
    """
    o = co + CS.observer
    w = cp[CP.observer_bandwidth]
    if w <= 0.0:
        xdot[o], xdot[o + 1], xdot[o + 2] = 0.0, 0.0, 0.0
        return
    e = h - x[o]
    if cp[CP.observer_order] >= 2.0:
        xdot[o] = rate + d_hat + 3.0 * w * e
        xdot[o + 1] = x[o + 2] + 3.0 * w * w * e
        xdot[o + 2] = w * w * w * e
    else:
        xdot[o] = rate + d_hat + 2.0 * w * e
        xdot[o + 1] = w * w * e
        xdot[o + 2] = 0.0


@register_jitable
def _governor(cp: np.ndarray, gamma: float, alpha: float, gamma_c: float, alpha_c: float) -> float:
    """The reference governor's factor lambda in [0, 1] (an extension beyond the paper; 1 when it is off).

    d_x, the distance of gamma and alpha to the nearer bound of their boxes in box widths, against the band b
    (``governor_band``): lambda = min over x of S(d_x / b), S(s) = s^2 (3 - 2 s) on [0, 1] (smooth, 0 at the bound, 1 from
    b inwards). The governed altitude reference h_g follows h_g' = lambda (h_r' + k_g (h_r - h_g)): as printed
    (h_g = h_r) while both states are farther than b from their bounds, slowed to a stop at a bound, caught up at the
    rate k_g (``governor_rate_per_s``) after. Level flight is the trim: a slowed reference asks less of gamma and alpha.

    With ``governor_mode = "toward"`` d_x is the distance to the bound the loop pushes x toward, the
    one on the side of its filtered command x_c (gamma_c, alpha_c): a climb near alpha's lower bound, which needs more
    alpha, is not slowed. :func:`family_law` then also lets h_g follow the vehicle's rate V gamma by (1 - lambda).
    """
    band = cp[CP.governor_band]
    if band <= 0.0:
        return 1.0
    if cp[CP.governor_mode] != 0.0:
        return min(_slowdown_toward(cp, K_GAMMA, gamma, gamma_c, band), _slowdown_toward(cp, K_ALPHA, alpha, alpha_c, band))
    return min(_slowdown(cp, K_GAMMA, gamma, band), _slowdown(cp, K_ALPHA, alpha, band))


@register_jitable
def _clip_factor(cp: np.ndarray, excess: float, h_r_dot: float) -> float:
    """The governor's factor for alpha's clipped command (``governor_clip_deg`` = b; 1 when it is off):
    1 - S(|e| / b), e the excess of alpha's command over its clip [rad], S(s) = s^2 (3 - 2 s) on [0, 1]: 1 while
    unclipped, 0 from b beyond the clip, continuous in e. Only where the clip holds the vehicle back from the
    reference's motion: alpha held below what it asks (e > 0) while the reference climbs (h_r' > 0), or above it
    (e < 0) while it descends; a vehicle ahead of its reference is not slowed further."""
    b = cp[CP.governor_clip_deg]
    if b <= 0.0 or excess * h_r_dot <= 0.0:
        return 1.0
    s = min(abs(excess) / np.radians(b), 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


@register_jitable
def _slowdown(cp: np.ndarray, k: int, v: float, band: float) -> float:
    """S(d / b) of :func:`_governor` for the state ``v`` of box row k."""
    lo, hi = cp[CP.lo + k], cp[CP.hi + k]
    s = min(max(min(v - lo, hi - v) / ((hi - lo) * band), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


@register_jitable
def _slowdown_toward(cp: np.ndarray, k: int, v: float, target: float, band: float) -> float:
    """S(d / b) with d the distance of ``v`` to the bound on the side of ``target`` (box row k)."""
    lo, hi = cp[CP.lo + k], cp[CP.hi + k]
    d = hi - v if target >= v else v - lo
    s = min(max(d / ((hi - lo) * band), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


# ---- the ingredients, one line each -------------------------------------------------------------------------
@register_jitable
def _barrier_weight(cp: np.ndarray, k: int, x: float) -> float:
    """beta_x(x) of (22) with the box of channel k, or 1 without barrier; at most ``barrier_cap`` when set."""
    if cp[CP.barrier] == 0.0:
        return 1.0
    b = beta(x, cp[CP.lo + k], cp[CP.hi + k])
    cap = cp[CP.barrier_cap]
    return min(b, cap) if cap > 0.0 else b


@register_jitable
def _fuzzy(cp: np.ndarray, rules: np.ndarray, k: int, m: int, inputs: np.ndarray, x: np.ndarray, w0: int,
           phi: np.ndarray) -> float:  # fmt: skip
    """W^_k^T phi_k(inputs[:m]) (17)-(18); the basis vector phi_k is left in ``phi[:p]``."""
    p = int(cp[CP.rules])
    c0 = CP.fz_center + MAX_FUZZY_INPUTS * k
    h0 = CP.fz_inv_half + MAX_FUZZY_INPUTS * k
    basis_at(inputs, 0, m, cp, c0, h0, rules, p, cp[CP.width], phi)
    out = 0.0
    for l in range(p):
        out += x[w0 + l] * phi[l]
    return out


@register_jitable
def _adapt(cp: np.ndarray, k: int, z: float, sigma: float, x: np.ndarray, xdot: np.ndarray, co: int,
           phi: np.ndarray) -> None:  # fmt: skip
    """W^_k' = Gamma z phi - sigma Gamma W^_k and Psi^_k' = rho |z| - sigma rho Psi^_k, z = beta x~ (26)."""
    p = int(cp[CP.rules])
    G = cp[CP.Gamma + k]
    w0 = co + W0 + k * p
    for l in range(p):
        xdot[w0 + l] = G * z * phi[l] - sigma * G * x[w0 + l]
    r = cp[CP.rho + k]
    i = co + CS.Psi + k
    xdot[i] = r * abs(z) - sigma * r * x[i]


@register_jitable
def _engagement(cp: np.ndarray, t: float, x: np.ndarray, co: int) -> tuple[float, float]:
    """s in [0, 1] of the engaged gains and its rate s' [1/s] (an extension beyond the paper; 0, 0 when off).

    With T = ``engage_after_s`` and t_f the last flip of the sign search (0 before any), s = S((t - t_f - T)/T),
    S(u) = u^2 (3 - 2 u) on [0, 1]: the gains are ``gains`` until T after the last flip and the engaged ones from
    2 T after it. s depends on t and on the flip times only, which change by jumps (:func:`sign_search`).
    """
    T = cp[CP.engage_after_s]
    if T <= 0.0:
        return 0.0, 0.0
    last = 0.0
    for i in range(4):
        if x[co + CS.flips + i] > 0.0:
            last = max(last, x[co + CS.flip_time + i])
    u = (t - last - T) / T
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u) / T


@register_jitable(inline="always")
def _kappa(cp: np.ndarray, k: int, s: float) -> float:
    """kappa of channel k, blended toward its engaged value by s (:func:`_engagement`)."""
    if s > 0.0:
        return cp[CP.kappa + k] + s * (cp[CP.engaged_kappa + k] - cp[CP.kappa + k])
    return cp[CP.kappa + k]


@register_jitable(inline="always")
def _l(cp: np.ndarray, k: int, s: float) -> float:
    """l of channel k, blended toward its engaged value by s (a channel with l = 0 keeps 0)."""
    if s > 0.0 and cp[CP.l + k] > 0.0:
        return cp[CP.l + k] + s * (cp[CP.engaged_l + k] - cp[CP.l + k])
    return cp[CP.l + k]


@register_jitable
def _law(cp: np.ndarray, k: int, e: float, b: float, x: np.ndarray, co: int, wphi: float, sigma: float,
         s: float) -> float:  # fmt: skip
    """u_d of channel k: -kappa x~ - l int x~ - W^T phi - robust term (25), (36), (41), (45), (49); kappa and l
    blended by s toward the engaged gains (:func:`_engagement`, 0 as printed)."""
    integral = x[co + CS.integral + k] if cp[CP.integral] != 0.0 else 0.0
    return -_kappa(cp, k, s) * e - _l(cp, k, s) * integral - wphi - robust_term(b * e, x[co + CS.Psi + k], sigma)


@register_jitable
def _nussbaum_rate(cp: np.ndarray, i: int, b: float, e: float, u_d: float) -> float:
    """omega_i' = gamma_i beta x~ u_d (25), (41), (45), (49); 0 when the directions are assumed known."""
    if cp[CP.nussbaum] == NUSSBAUM_NONE:
        return 0.0
    return cp[CP.nussbaum_gain + i] * b * e * u_d


@register_jitable
def _integral_rate(cp: np.ndarray, k: int, e: float, x: np.ndarray, co: int, s: float, s_dot: float) -> float:
    """I_k' = x~, and while the gains blend (s' > 0) I_k' = x~ - (l'/l) I_k: the term l I_k moves only by l x~."""
    if cp[CP.integral] == 0.0:
        return 0.0
    if s_dot > 0.0 and cp[CP.l + k] > 0.0:
        return e - s_dot * (cp[CP.engaged_l + k] - cp[CP.l + k]) / _l(cp, k, s) * x[co + CS.integral + k]
    return e


@register_jitable
def _unwound(cp: np.ndarray, k: int, excess: float, s: float) -> float:
    """The back-calculation anti-windup's share of I_k': excess / (l_k T_t), the excess of channel k's own output
    u_d over what its clipped command asks of it (0 when off or unclipped). As u_d holds -l_k I_k, the unclipped
    command then returns to its clip as exp(-t / T_t) (Astrom and Hagglund, tracking anti-windup)."""
    tt = cp[CP.anti_windup_s]
    lk = _l(cp, k, s)
    if tt <= 0.0 or excess == 0.0 or lk <= 0.0:
        return 0.0
    return excess / (lk * tt)


@register_jitable
def _limited(cp: np.ndarray, j: int, cmd: float) -> float:
    """Virtual command j (0 gamma_cmd, 1 alpha_cmd, 2 Q_cmd) clipped into its box shrunk by its margin (the command
    limit, an extension beyond the paper; the command itself when it is off)."""
    if cp[CP.command_limit] == 0.0:
        return cmd
    r = 2 + j  # box rows gamma 2, alpha 3, Q 4
    lo, hi = cp[CP.lo + r], cp[CP.hi + r]
    m = cp[CP.command_margin + j] * (hi - lo)
    return min(max(cmd, lo + m), hi - m)


SEARCH_MEMORY = 7
"""Length of one channel's row of the growth test's samples: ``[t0, e0, t1, e1, t2, e2, n]``."""

PROBE_ROW = 4
"""The row of the loop's memory (``model.mem``) that keeps the elevator probe's sums (:func:`probe_accumulate`)."""
PROBE_LAGS = 9
"""The lags the probe's fit tries, evenly from 0 to its largest lag L: a bank of templates of Q's answer."""
# the probe's row: five sums shared by the lags (1, t, t^2, Q, t Q), four per lag (r, t r, r^2, r Q), then the last
# (t, Q), how many points, whether it has decided, Q's answer c and the lag it was read at
_P_SUMS = 0
_P_LAG_SUMS = 5
_P_T = _P_LAG_SUMS + 4 * PROBE_LAGS
_P_Q, _P_N, _P_DONE, _P_ANSWER, _P_LAG = _P_T + 1, _P_T + 2, _P_T + 3, _P_T + 4, _P_T + 5
# alpha's answer: the last alpha, the running integral of the measured Q, the sums of the fit alpha ~ a + g int Q
# (int Q, (int Q)^2, alpha, alpha int Q) and its slope g
_P_ALPHA, _P_IQ, _P_A_SUMS, _P_G = _P_LAG + 1, _P_LAG + 2, _P_LAG + 3, _P_LAG + 7
LOOP_MEMORY = _P_G + 1
"""Columns of the loop's memory: a growth-test row per channel (the first :data:`SEARCH_MEMORY`), then the probe's
row (its least-squares sums, the last point, its decision)."""


@register_jitable
def _doublet(cp: np.ndarray, t: float) -> float:
    """p(t) of the elevator probe: +1 over [0, T/2), -1 over [T/2, T), 0 after."""
    T = cp[CP.elevator_probe + 1]
    return 1.0 if t < 0.5 * T else (-1.0 if t < T else 0.0)


@register_jitable
def _answer_shape(cp: np.ndarray, t: float, lag: float) -> float:
    """r(t) [s]: the doublet's integral delayed by ``lag``, the shape of Q's answer (min(u, T - u) for u = t - lag in
    [0, T], else 0)."""
    T = cp[CP.elevator_probe + 1]
    u = t - lag
    return min(u, T - u) if 0.0 <= u <= T else 0.0


@register_jitable
def _lag(cp: np.ndarray, j: int) -> float:
    """The j-th lag of the bank [s]."""
    return cp[CP.elevator_probe + 2] * j / (PROBE_LAGS - 1)


@register_jitable
def probe_end(cp: np.ndarray) -> float:
    """The end of the probe's fit window, when it decides [s]: the largest lag plus 5/4 of the doublet's length."""
    return cp[CP.elevator_probe + 2] + 1.25 * cp[CP.elevator_probe + 1]


@register_jitable
def probing(cp: np.ndarray, mem: np.ndarray) -> bool:
    """Whether the elevator probe (an extension beyond the paper) is on and has not decided yet."""
    return cp[CP.elevator_probe] > 0.0 and mem[PROBE_ROW, _P_DONE] == 0.0


@register_jitable
def probe_command(t: float, cp: np.ndarray, de_hold: float, co: int, xdot: np.ndarray) -> float:
    """The elevator command while the probe runs: the command flown before the run, ``de_hold`` [rad], plus the
    doublet A p(t). The pitch law's own states (omega_4, its integral, Psi^_Q, W^_Q) and the gamma and alpha integrals
    (whose commands reach the plant through the pitch law) stand still meanwhile."""
    n = int(cp[CP.rules])
    xdot[co + CS.omega + 3] = 0.0
    xdot[co + CS.integral + K_Q] = 0.0
    xdot[co + CS.integral + K_ALPHA] = 0.0
    xdot[co + CS.integral + K_GAMMA] = 0.0
    xdot[co + CS.Psi + K_Q] = 0.0
    for j in range(n):
        xdot[co + W0 + K_Q * n + j] = 0.0
    return de_hold + np.radians(cp[CP.elevator_probe]) * _doublet(cp, t)


@register_jitable
def probe_accumulate(t: float, Q: float, alpha: float, cp: np.ndarray, mem: np.ndarray) -> bool:
    """Add the accepted step ending at (t, measured Q and alpha) to the probe's least-squares sums (midpoint rule
    over the step, Q and alpha on the step's straight lines); returns whether the fit window [0, :func:`probe_end`]
    is complete."""
    m = mem[PROBE_ROW]
    end = probe_end(cp)
    if m[_P_N] > 0.0:
        t0 = m[_P_T]
        w = min(t, end) - t0
        if w > 0.0:
            tm = t0 + 0.5 * w
            Qm = m[_P_Q] + (Q - m[_P_Q]) * (0.5 * w) / (t - t0)
            am = m[_P_ALPHA] + (alpha - m[_P_ALPHA]) * (0.5 * w) / (t - t0)
            IQm = m[_P_IQ] + 0.25 * w * (m[_P_Q] + Qm)  # int Q at tm
            m[_P_IQ] += w * Qm
            m[_P_A_SUMS] += w * IQm
            m[_P_A_SUMS + 1] += w * IQm * IQm
            m[_P_A_SUMS + 2] += w * am
            m[_P_A_SUMS + 3] += w * am * IQm
            m[_P_SUMS] += w
            m[_P_SUMS + 1] += w * tm
            m[_P_SUMS + 2] += w * tm * tm
            m[_P_SUMS + 3] += w * Qm
            m[_P_SUMS + 4] += w * tm * Qm
            for j in range(PROBE_LAGS):
                r = _answer_shape(cp, tm, _lag(cp, j))
                k = _P_LAG_SUMS + 4 * j
                m[k] += w * r
                m[k + 1] += w * tm * r
                m[k + 2] += w * r * r
                m[k + 3] += w * r * Qm
    m[_P_T], m[_P_Q], m[_P_ALPHA] = t, Q, alpha
    m[_P_N] += 1.0
    return t >= end


@register_jitable
def probe_alpha_answer(mem: np.ndarray) -> float:
    """alpha's answer to the probe: the slope g of the least-squares fit alpha ~ a + g int_0^t Q over the window,
    of the measured alpha and Q. alpha' = g_3 Q - gamma' (13)-(14), gamma' small over the window, so g estimates g_3
    and its sign is the alpha channel's direction (+1 on the full plant, alpha' = Q - gamma')."""
    m = mem[PROBE_ROW]
    S, SI, SII, Sa, SaI = m[_P_SUMS], m[_P_A_SUMS], m[_P_A_SUMS + 1], m[_P_A_SUMS + 2], m[_P_A_SUMS + 3]
    det = S * SII - SI * SI
    return (S * SaI - SI * Sa) / det if det > 0.0 else 0.0


@register_jitable
def _fit(m: np.ndarray, j: int) -> tuple[float, float, float]:
    """(c, b, explained) of the least-squares fit Q ~ a + b t + c r_j(t) over the window, for the bank's lag j:
    explained is the share of the squared Q the template adds to a constant and a ramp, c^2 r_perp.r_perp."""
    S, St, Stt, SQ, StQ = m[_P_SUMS], m[_P_SUMS + 1], m[_P_SUMS + 2], m[_P_SUMS + 3], m[_P_SUMS + 4]
    k = _P_LAG_SUMS + 4 * j
    Sr, Str, Srr, SrQ = m[k], m[k + 1], m[k + 2], m[k + 3]
    det = S * Stt - St * St
    if det <= 0.0:
        return 0.0, 0.0, 0.0
    a_r = (Stt * Sr - St * Str) / det  # r's projection on 1 and t
    b_r = (S * Str - St * Sr) / det
    rr = Srr - a_r * Sr - b_r * Str
    if rr <= 0.0:
        return 0.0, 0.0, 0.0
    c = (SrQ - a_r * SQ - b_r * StQ) / rr
    SQ_c, StQ_c = SQ - c * Sr, StQ - c * Str  # the rest, Q - c r, on 1 and t
    return c, (S * StQ_c - St * SQ_c) / det, c * c * rr


@register_jitable
def probe_answer(mem: np.ndarray) -> tuple[float, float, int]:
    """Q's answer to the probe: (c, b, j) of the bank's lag j whose template explains most of the measured Q
    (:func:`_fit`). c [rad/s per s of the doublet's integral] = M_de A, so its sign is the elevator's direction
    (M_de = dQ'/d delta_e); b [rad/s^2], the ramp, is Q's rate under the held command, the draw's pitching-moment
    imbalance. The constant and the ramp take out the state at the start and that imbalance."""
    m = mem[PROBE_ROW]
    best_c, best_b, best_j, best = 0.0, 0.0, 0, -1.0
    for j in range(PROBE_LAGS):
        c, b, explained = _fit(m, j)
        if explained > best:
            best_c, best_b, best_j, best = c, b, j, explained
    return best_c, best_b, best_j


@register_jitable
def probe_decide(t: float, x: np.ndarray, y: np.ndarray, co: int, cp: np.ndarray, mem: np.ndarray) -> None:
    """The probe's decision: N_4 takes the sign of Q's answer (:func:`probe_answer`) and N_3 that of alpha's
    (:func:`probe_alpha_answer`), omega_i -> -omega_i where they disagree (:func:`_flip`, counted as the channel's
    flip at t), and the probe ends. The caller re-anchors the pitch integral (:func:`probe_reanchor`)."""
    m = mem[PROBE_ROW]
    c, _, j = probe_answer(mem)
    g = probe_alpha_answer(mem)
    m[_P_ANSWER] = c
    m[_P_LAG] = _lag(cp, j)
    m[_P_G] = g
    m[_P_DONE] = 1.0
    kind = int(cp[CP.nussbaum])
    N3 = cp[CP.nussbaum_scale + 2] * nussbaum(kind, int(cp[CP.nussbaum_order + 2]), x[co + CS.omega + 2], cp[CP.signs + 2])
    if g * N3 < 0.0:  # a virtual command: it keeps its value, only its feedback's direction reverses
        _flip(t, x, co, cp, 2, y[3] - x[co + CS.filt + 1], y[3])
    N4 = cp[CP.nussbaum_scale + 3] * nussbaum(kind, int(cp[CP.nussbaum_order + 3]), x[co + CS.omega + 3], cp[CP.signs + 3])
    if c * N4 < 0.0:
        _flip(t, x, co, cp, 3, y[4] - x[co + CS.filt + 2], y[4])


@register_jitable
def probe_reanchor(t: float, x: np.ndarray, co: int, cp: np.ndarray, mem: np.ndarray, de_hold: float, delta_d: float,
                   N4: float) -> None:  # fmt: skip
    """After the decision: the pitch integral moved so that the law's command N_4 delta_d (``delta_d`` and ``N4``
    are the law's at (t, x) after the decision) is the elevator that cancels the imbalance the fit found,
    de_hold - b / M_de with M_de = c / A (within 5 A of the held command ``de_hold``)."""
    s = _engagement(cp, t, x, co)[0]
    c, b, _ = probe_answer(mem)
    target = de_hold
    if c != 0.0:
        A = np.radians(cp[CP.elevator_probe])
        target = de_hold - min(max(b * A / c, -5.0 * A), 5.0 * A)
    x[co + CS.integral + K_Q] += (delta_d - target / N4) / _l(cp, K_Q, s)


@register_jitable
def _accelerating(t: float, e: float, period: float, rate: float, m: np.ndarray) -> bool:
    """The growth test of :func:`sign_search` for one channel (True when ``period`` is 0: no test); keeps a sample
    of ``e`` in ``m`` when ``period`` has passed since the newest one (``m`` is emptied at the start of each run,
    :func:`hfvlab.sim.closed_loop.family_history`, and after each flip). ``rate`` is the least e'/e [1/s]."""
    if period <= 0.0:
        return True
    if m[6] == 0.0 or t - m[0] >= period:
        m[4], m[5] = m[2], m[3]
        m[2], m[3] = m[0], m[1]
        m[0], m[1] = t, e
        m[6] = min(m[6] + 1.0, 3.0)
    if m[6] < 3.0:
        return False
    s01 = (m[1] - m[3]) / (m[0] - m[2])
    s12 = (m[3] - m[5]) / (m[2] - m[4])
    return m[1] * s01 > rate * m[1] * m[1] and m[1] * (s01 - s12) > 0.0


@register_jitable
def _searched(cp: np.ndarray, i: int) -> bool:
    """Whether the sign search watches channel i. With the elevator probe it keeps the throttle's and the flight-path
    channel's (V, gamma): the alpha channel's and the elevator's directions are the probe's (:func:`probe_decide`),
    whose search misreads a delay."""
    return i <= 1 or cp[CP.elevator_probe] <= 0.0


# the elevator channel's memory row beyond its growth-test samples: the elevator command at the last accepted point
# (kept by the loop's history), the time the command last reached the elevator's stop or came back from a stay on
# it, and where it is: 0 inside (no stay on the stop judged), 1 on the stop, 2 back from a stay that judged it
M_DE_CMD, _M_STOP_T, _M_STOP_STATE = 7, 8, 9


@register_jitable
def _stop_allows(t: float, cp: np.ndarray, m: np.ndarray) -> bool:
    """The stop guard of :func:`sign_search`: whether the elevator channel's search may judge at t, from the elevator
    command at the last accepted point (``m[M_DE_CMD]``) and the elevator's stop; keeps its times in ``m``.

    With T = ``sign_search_stop_s``: on the stop, for T after the command reached it (a wrong direction, at the
    elevator's full authority, takes Q out of its box within a few hundredths of a second); not after that (Q held
    inside its box that long by the elevator on its stop: the direction is right, and Q~ grows because the elevator no
    longer answers the law); back inside the stop after such a stay, once T has passed."""
    stop = cp[CP.de_stop]
    if stop <= 0.0:
        return True
    window = cp[CP.sign_search_stop_s]
    if abs(m[M_DE_CMD]) >= stop:
        if m[_M_STOP_STATE] != 1.0:
            m[_M_STOP_STATE], m[_M_STOP_T] = 1.0, t
        return t - m[_M_STOP_T] < window
    if m[_M_STOP_STATE] == 1.0:
        if t - m[_M_STOP_T] >= window:
            m[_M_STOP_STATE], m[_M_STOP_T] = 2.0, t  # a stay that judged the direction right
        else:
            m[_M_STOP_STATE] = 0.0
    return m[_M_STOP_STATE] != 2.0 or t - m[_M_STOP_T] >= window


# the state each Nussbaum channel's search watches: V (box row 0), gamma (2), alpha (3), Q (4)
_SEARCH_ROW = (0, 2, 3, 4)


@register_jitable
def _flip(t: float, x: np.ndarray, co: int, cp: np.ndarray, i: int, e: float, y_r: float) -> None:
    """Flip channel i's direction, omega_i -> -omega_i, counted as its flip at t (``e`` its measured error, ``y_r``
    its measured state): for the sign search (:func:`sign_search`) and the elevator probe's decision
    (:func:`probe_decide`)."""
    s_old = _engagement(cp, t, x, co)[0]  # the flip returns the gains to ``gains`` (s = 0)
    if s_old > 0.0 and cp[CP.integral] != 0.0:
        for k in range(5):  # the integral terms l I keep their values
            if cp[CP.l + k] > 0.0:
                x[co + CS.integral + k] *= _l(cp, k, s_old) / cp[CP.l + k]
    x[co + CS.omega + i] = -x[co + CS.omega + i]
    x[co + CS.flips + i] += 1.0
    x[co + CS.flip_time + i] = t
    if i == 1 or i == 2:
        # A virtual command (gamma -> alpha_cmd, alpha -> Q_cmd) is anchored at t = 0 to the measured next
        # state (the bumpless start): it keeps its value through the flip, and only the direction of its
        # feedback reverses. With N -> -N that needs u_d -> -u_d: the fuzzy weights flip, and the integral
        # takes what is left, I -> -I - 2 (kappa x~ + robust term)/l.
        k = i + 1  # the channel's row: gamma 2, alpha 3
        sigma = leakage(t, int(cp[CP.leakage]), cp[CP.leakage_a], cp[CP.leakage_c], cp[CP.leakage_constant],
                        cp[CP.leakage_floor])  # fmt: skip
        b = _barrier_weight(cp, k, y_r)
        if s_old > 0.0:  # from kappa(s_old) to kappa: u_d -> -u_d needs the mean of the two
            feedback = 0.5 * (_kappa(cp, k, s_old) + cp[CP.kappa + k]) * e + robust_term(b * e, x[co + CS.Psi + k], sigma)
        else:
            feedback = cp[CP.kappa + k] * e + robust_term(b * e, x[co + CS.Psi + k], sigma)
        I = x[co + CS.integral + k]
        if cp[CP.integral] != 0.0 and cp[CP.l + k] > 0.0:
            x[co + CS.integral + k] = -I - 2.0 * feedback / cp[CP.l + k]
        p = int(cp[CP.rules])
        for l in range(p):
            x[co + W0 + k * p + l] = -x[co + W0 + k * p + l]


@register_jitable
def sign_search(t: float, x: np.ndarray, y: np.ndarray, co: int, V_r: float, cp: np.ndarray, mem: np.ndarray) -> bool:
    """The supervisory sign search (an extension beyond the paper, off as printed): flip omega_i -> -omega_i.

    N_i of (15) is odd, so the flip reverses the sign of the channel's gain and keeps its magnitude; its
    integral (16) is even, so the flip leaves the Nussbaum term of the Lyapunov bound (58) unchanged. An
    actuator channel (V -> Phi, Q -> de) flips its whole command. A virtual command (gamma -> alpha_cmd,
    alpha -> Q_cmd), which the bumpless start anchors to the measured next state, keeps its value (its
    fuzzy weights flip and its integral takes the rest), so only the direction of its feedback reverses.
    Channel i flips when its error (V~, gamma~, alpha~, Q~) exceeds ``sign_search_threshold[i]`` times the width
    of its box times (1 + t/sign_search_growth_s[i]) times 2^(flips so far), and at least ``sign_search_dwell_s[i]`` has passed
    since its last flip (a slow channel's error keeps growing for a while after its feedback turned): the
    threshold doubles at each flip, so a channel whose direction is right (its error then stays bounded)
    flips finitely often, and between flips the paper's laws and adaptation run unchanged.

    With the growth test (``sign_search_accel_s[i]`` = T_i > 0), channel i also needs its error to grow away from zero
    faster and faster: of three samples (t0, e0), (t1, e1), (t2, e2), newest first, each at least T_i after
    the one before (taken at accepted steps where the error is above its threshold and the dwell has passed), e0 (e0 - e1)/(t0 - t1) > 0 and e0 [(e0 - e1)/(t0 - t1) - (e1 - e2)/(t1 - t2)] > 0. A wrong
    direction feeds its error back, which then grows about exponentially (e, e', e'' of one sign); an error
    the right direction is working against may still grow, but slower and slower (e' e'' < 0), which is how a
    draw's initial imbalance or another channel's turn looks. The samples restart after each flip.

    With the hold (``sign_search_hold_s[i]`` > 0), channel i does not flip within ``sign_search_hold_s[i]`` after a flip of any
    other channel: that flip steps the other channel's command, and the errors that answer the step say nothing of
    channel i's direction.

    The supervisor is most sensitive at the start, where a wrong direction shows before any manoeuvre has excited
    the loops. Called after each accepted step.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray
        Closed-loop state, the controller state from ``co``; changed in place.
    y : ndarray
        The state as the controller measures it (:func:`hfvlab.sim.hardware.measure`; ``x`` itself without sensor
        options): the errors the search judges are the measured V, gamma, alpha, Q (at 0, 2, 3, 4) against the
        references and the filters' outputs, as the law's are.
    co : int
        Offset of the controller state.
    V_r : float
        The velocity reference [ft/s].
    cp : ndarray
        Controller parameters (:data:`PARAMS`).
    mem : ndarray, shape (5, LOOP_MEMORY)
        The loop's memory (rows 0-3 read here): the growth test's samples per channel, ``[t0, e0, t1, e1, t2, e2, n]`` (n samples kept); changed in place.
        A time at or before the newest sample is the start of a new run: the samples restart.

    Returns
    -------
    bool
        Whether any argument was flipped.
    """
    if cp[CP.sign_search] == 0.0:
        return False
    flipped = False
    for i in range(4):
        if not _searched(cp, i):
            continue
        r = _SEARCH_ROW[i]
        if i == 0:
            e = y[0] - V_r
        else:
            e = y[r] - x[co + CS.filt + i - 1]  # gamma - gamma_c, alpha - alpha_c, Q - Q_c (measured)
        grow = 1.0 + t / cp[CP.sign_search_growth_s + i]
        level = cp[CP.sign_search_threshold + i] * (cp[CP.hi + r] - cp[CP.lo + r]) * grow * 2.0 ** x[co + CS.flips + i]
        dwelt = x[co + CS.flips + i] == 0.0 or t - x[co + CS.flip_time + i] >= cp[CP.sign_search_dwell_s + i]
        hold = cp[CP.sign_search_hold_s + i]  # another channel's flip is a step the channel's error answers, not its direction
        if hold > 0.0:
            for j in range(4):
                if j != i and x[co + CS.flips + j] > 0.0 and t - x[co + CS.flip_time + j] < hold:
                    dwelt = False
        accel, rate = cp[CP.sign_search_accel_s + i], cp[CP.sign_search_rate_per_s + i]
        if i == 3 and cp[CP.stop_guard] != 0.0 and not _stop_allows(t, cp, mem[3]):
            mem[3, 6] = 0.0  # the growth test's samples restart when it judges again
            continue
        if abs(e) > level and dwelt and _accelerating(t, e, accel, rate, mem[i]):
            _flip(t, x, co, cp, i, e, y[r])
            mem[i, 6] = 0.0  # the growth test's samples restart with the new direction
            flipped = True
    return flipped


@register_jitable
def family_law(t: float, x: np.ndarray, xdot: np.ndarray, co: int, ref: np.ndarray, cp: np.ndarray,
               rules: np.ndarray, sig: np.ndarray, so: int, fin: np.ndarray, phi: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """The control and adaptation laws of Section III: commands, controller state derivative, signals.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray
        Closed-loop state: the plant's V [ft/s], h [ft], gamma [rad], alpha [rad], Q [rad/s] in
        ``x[0:5]`` (the flexible states are not measured) and the controller state (:data:`STATE`, then
        W^) from ``x[co]`` on.
    xdot : ndarray
        Receives the controller state derivative at ``xdot[co:co + state_size(p)]``.
    co : int
        Offset of the controller state in ``x`` and ``xdot``.
    ref : ndarray, shape (6,)
        [V_r (ft/s), V_r' (ft/s^2), V_r'' , h_r (ft), h_r' (ft/s), h_r''] from the reference filters.
    cp : ndarray
        Controller parameters (:data:`PARAMS`).
    rules : ndarray, shape (p, 6)
        Rule centres in normalised coordinates (channel k reads the first m_k columns).
    sig : ndarray
        Receives the signals of :data:`SIGNALS` at ``sig[so:so + SIGNALS.size]``.
    so : int
        Offset of the controller's signals in ``sig``.
    fin, phi : ndarray, shape (MAX_FUZZY_INPUTS,) and (>= p,)
        Work space: the inputs of the approximator being evaluated and its basis vector.

    Returns
    -------
    Phi_cmd : float
        Commanded fuel equivalence ratio [-], before faults and saturation.
    de_cmd : float
        Commanded elevator deflection [rad], before faults and saturation.

    References
    ----------
    Lv et al., control laws (25), (36), (41), (45), (49); adaptation laws (26), (37), (42), (46), (50);
    filters (30)-(33).
    """
    V, h, gamma, alpha, Q = x[0], x[1], x[2], x[3], x[4]
    V_r, V_r_dot, h_r, h_r_dot, h_r_ddot = ref[0], ref[1], ref[3], ref[4], ref[5]
    p = int(cp[CP.rules])
    sigma = leakage(t, int(cp[CP.leakage]), cp[CP.leakage_a], cp[CP.leakage_c], cp[CP.leakage_constant], cp[CP.leakage_floor])
    kind = int(cp[CP.nussbaum])
    om = co + CS.omega
    no = CP.nussbaum_order  # the channel's function of (15): N_1..N_4 as printed, any permutation
    sc = CP.nussbaum_scale  # c_i: 1 as printed (nussbaum_magnitude)
    N1 = cp[sc] * nussbaum(kind, int(cp[no]), x[om], cp[CP.signs])
    N2 = cp[sc + 1] * nussbaum(kind, int(cp[no + 1]), x[om + 1], cp[CP.signs + 1])
    N3 = cp[sc + 2] * nussbaum(kind, int(cp[no + 2]), x[om + 2], cp[CP.signs + 2])
    N4 = cp[sc + 3] * nussbaum(kind, int(cp[no + 3]), x[om + 3], cp[CP.signs + 3])
    s, s_dot = _engagement(cp, t, x, co)  # the engaged gains (an extension; 0, 0 as printed)

    # ---- A. Velocity channel, (20)-(27): V -> Phi -------------------------------------------------------
    e_V = V - V_r
    b_V = _barrier_weight(cp, K_V, V)
    fin[0], fin[1], fin[2] = V, V_r, V_r_dot  # x_V of (23)
    Wphi = _fuzzy(cp, rules, K_V, 3, fin, x, co + W0, phi)
    phi_d = _law(cp, K_V, e_V, b_V, x, co, Wphi, sigma, s)  # (25)
    Phi_cmd = N1 * phi_d  # (25)
    xdot[om] = _nussbaum_rate(cp, 0, b_V, e_V, phi_d)  # (25)
    _adapt(cp, K_V, b_V * e_V, sigma, x, xdot, co, phi)  # (26)
    xdot[co + CS.integral] = _integral_rate(cp, K_V, e_V, x, co, s, s_dot)

    # ---- B. Altitude channel, step 1, (28)-(38): h -> gamma_cmd ---------------------------------------------
    # the reference governor (an extension): h_r, h_r', h_r'' as governed
    lam = _governor(cp, gamma, alpha, x[co + CS.filt], x[co + CS.filt + 1])
    governed = cp[CP.governor_band] > 0.0 or cp[CP.governor_clip_deg] > 0.0
    # with governor_clip_deg, a second pass when alpha's command comes out clipped: the reference slowed by its excess
    for _ in range(2):
        h_r, h_r_dot, h_r_ddot = ref[3], ref[4], ref[5]
        if governed:
            h_g = x[co + CS.governed]
            h_r_dot = lam * (h_r_dot + cp[CP.governor_rate_per_s] * (h_r - h_g))
            if cp[CP.governor_mode] != 0.0:
                h_r_dot += (1.0 - lam) * V * gamma  # slowed, h_g follows the vehicle instead of stopping
            h_r, h_r_ddot = h_g, lam * h_r_ddot
        xdot[co + CS.governed] = h_r_dot if governed else 0.0
        e_h = h - h_r
        b_h = _barrier_weight(cp, K_H, h)
        fin[0], fin[1], fin[2] = h, h_r, h_r_dot  # x_h of (34)
        Wphi = _fuzzy(cp, rules, K_H, 3, fin, x, co + W0 + p, phi)
        # the extensions: the reference's rate (and the gamma filter's lag) fed forward, the observed disturbance off
        ff = cp[CP.feedforward] * (h_r_dot + cp[CP.lag_compensation] * cp[CP.tau] * h_r_ddot)
        d_hat = x[co + CS.observer + 1] if cp[CP.observer_bandwidth] > 0.0 else 0.0
        gamma_raw = (_law(cp, K_H, e_h, b_h, x, co, Wphi, sigma, s) + ff - d_hat) / V  # (36)
        gamma_cmd = _limited(cp, 0, gamma_raw)  # the command limit
        _adapt(cp, K_H, b_h * e_h, sigma, x, xdot, co, phi)  # (37)
        xdot[co + CS.integral + 1] = (_integral_rate(cp, K_H, e_h, x, co, s, s_dot)
                                      + _unwound(cp, K_H, V * (gamma_raw - gamma_cmd), s))  # fmt: skip

        # ---- Step 2, (39)-(43): filter (31), gamma -> alpha_cmd (41), adaptation (42) -----------------------------
        gamma_c = x[co + CS.filt]
        y_gamma = gamma_c - gamma_cmd  # (30)
        gamma_c_dot = dsc_rate(gamma_c, gamma_cmd, cp[CP.tau], x[co + CS.Ups], sigma)  # (31)
        e_gamma = gamma - gamma_c  # (30)
        b_gamma = _barrier_weight(cp, K_GAMMA, gamma)
        fin[0], fin[1], fin[2], fin[3] = h, gamma, gamma_c, gamma_c_dot  # x_gamma of (41)
        Wphi = _fuzzy(cp, rules, K_GAMMA, 4, fin, x, co + W0 + 2 * p, phi)
        alpha_d = _law(cp, K_GAMMA, e_gamma, b_gamma, x, co, Wphi, sigma, s)  # (41)
        alpha_cmd = _limited(cp, 1, N2 * alpha_d)  # (41), the command limit
        alpha_excess = (N2 * alpha_d - alpha_cmd) / N2 if alpha_cmd != N2 * alpha_d else 0.0  # in units of alpha_d
        lam_clip = _clip_factor(cp, N2 * alpha_d - alpha_cmd, ref[4])
        if lam_clip >= lam:
            break
        lam = lam_clip
    xdot[om + 1] = _nussbaum_rate(cp, 1, b_gamma, e_gamma, alpha_d)  # (41)
    _adapt(cp, K_GAMMA, b_gamma * e_gamma, sigma, x, xdot, co, phi)  # (42)
    u = cp[CP.upsilon]
    xdot[co + CS.Ups] = u * abs(y_gamma) - sigma * u * x[co + CS.Ups]  # (42)
    xdot[co + CS.filt] = gamma_c_dot
    xdot[co + CS.integral + 2] = _integral_rate(cp, K_GAMMA, e_gamma, x, co, s, s_dot) + _unwound(cp, K_GAMMA, alpha_excess, s)
    rate_in = cp[CP.observer_input]
    told = gamma if rate_in == 0.0 else (gamma_c if rate_in == 1.0 else gamma_cmd)
    _observer(cp, x, xdot, co, h, V * told, d_hat)

    # ---- Step 3, (44)-(47): filter (32), alpha -> Q_cmd (45), adaptation (46) --------------------------------------
    alpha_c = x[co + CS.filt + 1]
    y_alpha = alpha_c - alpha_cmd  # (30)
    alpha_c_dot = dsc_rate(alpha_c, alpha_cmd, cp[CP.tau + 1], x[co + CS.Ups + 1], sigma)  # (32)
    e_alpha = alpha - alpha_c  # (30)
    b_alpha = _barrier_weight(cp, K_ALPHA, alpha)
    fin[0], fin[1], fin[2], fin[3], fin[4] = h, gamma, alpha, alpha_c, alpha_c_dot  # x_alpha of (45)
    Wphi = _fuzzy(cp, rules, K_ALPHA, 5, fin, x, co + W0 + 3 * p, phi)
    Q_d = _law(cp, K_ALPHA, e_alpha, b_alpha, x, co, Wphi, sigma, s)  # (45)
    Q_cmd = _limited(cp, 2, N3 * Q_d)  # (45), the command limit
    Q_excess = (N3 * Q_d - Q_cmd) / N3 if Q_cmd != N3 * Q_d else 0.0
    xdot[om + 2] = _nussbaum_rate(cp, 2, b_alpha, e_alpha, Q_d)  # (45)
    _adapt(cp, K_ALPHA, b_alpha * e_alpha, sigma, x, xdot, co, phi)  # (46)
    u = cp[CP.upsilon + 1]
    xdot[co + CS.Ups + 1] = u * abs(y_alpha) - sigma * u * x[co + CS.Ups + 1]  # (46)
    xdot[co + CS.filt + 1] = alpha_c_dot
    xdot[co + CS.integral + 3] = _integral_rate(cp, K_ALPHA, e_alpha, x, co, s, s_dot) + _unwound(cp, K_ALPHA, Q_excess, s)

    # ---- Step 4, (48)-(51): filter (33), Q -> delta_e (49), adaptation (50) ----------------------------------------
    Q_c = x[co + CS.filt + 2]
    y_Q = Q_c - Q_cmd  # (30)
    Q_c_dot = dsc_rate(Q_c, Q_cmd, cp[CP.tau + 2], x[co + CS.Ups + 2], sigma)  # (33)
    e_Q = Q - Q_c  # (30)
    b_Q = _barrier_weight(cp, K_Q, Q)
    fin[0], fin[1], fin[2], fin[3], fin[4], fin[5] = h, gamma, alpha, Q, Q_c, Q_c_dot  # x_Q of (49)
    Wphi = _fuzzy(cp, rules, K_Q, 6, fin, x, co + W0 + 4 * p, phi)
    delta_d = _law(cp, K_Q, e_Q, b_Q, x, co, Wphi, sigma, s)  # (49)
    de_cmd = N4 * delta_d  # (49)
    xdot[om + 3] = _nussbaum_rate(cp, 3, b_Q, e_Q, delta_d)  # (49)
    _adapt(cp, K_Q, b_Q * e_Q, sigma, x, xdot, co, phi)  # (50)
    u = cp[CP.upsilon + 2]
    xdot[co + CS.Ups + 2] = u * abs(y_Q) - sigma * u * x[co + CS.Ups + 2]  # (50)
    xdot[co + CS.filt + 2] = Q_c_dot
    xdot[co + CS.integral + 4] = _integral_rate(cp, K_Q, e_Q, x, co, s, s_dot)
    for i in range(4):  # the supervisory search changes its flip counts and times by jumps only (sign_search)
        xdot[co + CS.flips + i] = 0.0
        xdot[co + CS.flip_time + i] = 0.0

    # ---- what is recorded
    sig[so + SG.cmd], sig[so + SG.cmd + 1], sig[so + SG.cmd + 2] = gamma_cmd, alpha_cmd, Q_cmd
    sig[so + SG.filt_rate], sig[so + SG.filt_rate + 1], sig[so + SG.filt_rate + 2] = gamma_c_dot, alpha_c_dot, Q_c_dot
    sig[so + SG.N], sig[so + SG.N + 1], sig[so + SG.N + 2], sig[so + SG.N + 3] = N1, N2, N3, N4
    sig[so + SG.sigma] = sigma
    sig[so + SG.governor] = lam
    sig[so + SG.beta], sig[so + SG.beta + 1], sig[so + SG.beta + 2] = b_V, b_h, b_gamma
    sig[so + SG.beta + 3], sig[so + SG.beta + 4] = b_alpha, b_Q
    sig[so + SG.e], sig[so + SG.e + 1], sig[so + SG.e + 2] = e_gamma, e_alpha, e_Q
    sig[so + SG.u_d], sig[so + SG.u_d + 1], sig[so + SG.u_d + 2], sig[so + SG.u_d + 3] = phi_d, alpha_d, Q_d, delta_d
    return Phi_cmd, de_cmd
