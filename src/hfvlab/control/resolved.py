"""A controller configuration resolved against a scenario: its parameter vector and initial state.

:func:`resolve` fixes everything the laws need that depends on the scenario (the boxes, the fuzzy
operating ranges, the nominal signs, omega(0)); :func:`pack_parameters` writes it into the parameter
vector :data:`hfvlab.control.family.PARAMS`; :func:`initial_state` gives the controller state at t = 0
(D18, D23), evaluating :func:`hfvlab.control.family.family_law` itself where the start needs the
virtual commands.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from .blocks.fuzzy import rule_centers
from .blocks.nussbaum import NUSSBAUM_KINDS, nussbaum
from .config import CHANNELS, CONTROLLER_FIELDS, FILTERED, FUZZY_FIELDS, ControllerConfig, pack_options
from .family import CS, FUZZY_INPUTS, MAX_FUZZY_INPUTS, PARAMS, SG, SIGNALS, family_law, state_size

__all__ = ["ControllerContext", "ResolvedController", "resolve", "pack_parameters", "initial_state"]


@dataclass(frozen=True)
class ControllerContext:
    """What the designer knows about a scenario when the controller is built.

    Attributes
    ----------
    bounds : ndarray, shape (5, 2)
        (lo, hi) of V [ft/s], h [ft], gamma, alpha [rad], Q [rad/s].
    V_rate_max, h_rate_max : float
        Peak |V_r'| [ft/s^2] and |h_r'| [ft/s] of the references (fuzzy operating ranges).
    nominal_signs : 4 ints
        s_1..s_4 of the unfaulted nominal model at the initial trim (used by ``nussbaum = "none"``).
    omega0 : 4 floats or None
        Scenario override of the initial Nussbaum arguments (Fig. 7 cases).
    true_signs : 4 ints or None
        s_1..s_4 of the plant as flown at the initial trim (uncertainty, design-model signs and reverse faults
        applied: :func:`hfvlab.plant.design_model.control_signs`), for ``nominal_signs = "true"``; None: not
        known (the nominal signs are used).
    de_stop_rad : float
        The elevator's travel on either side of zero, the nearer of its two stops [rad] (a reverse fault swaps
        the stops, so a command beyond this is on a stop whichever way the elevator acts); 0: no stop (an
        unsaturated actuator). Read by the sign search's stop guard only.
    """

    bounds: np.ndarray
    V_rate_max: float
    h_rate_max: float
    nominal_signs: tuple[int, int, int, int] = (1, 1, 1, -1)
    omega0: tuple[float, float, float, float] | None = None
    true_signs: tuple[int, int, int, int] | None = None
    de_stop_rad: float = 0.0


@dataclass(frozen=True)
class ResolvedController:
    """A configuration resolved against a scenario: every number the laws need.

    Attributes
    ----------
    config : ControllerConfig
        The configuration.
    bounds : ndarray, shape (5, 2)
        (lo, hi) of V [ft/s], h [ft], gamma, alpha [rad], Q [rad/s].
    signs : ndarray, shape (4,)
        Signs assumed by ``nussbaum = "none"`` (+1 or -1).
    omega0 : ndarray, shape (4,)
        Initial omega_1..omega_4.
    nussbaum_scale : ndarray, shape (4,)
        The constants c_i of c_i N_i(omega_i): 1 as printed, ``nussbaum_magnitude[i] / |N_i(omega_i(0))|``
        with that option.
    fz_center, fz_half : ndarray, shape (5, 6)
        Centre and half-width of each approximator's inputs (rows V, h, gamma, alpha, Q; the inputs of
        :data:`~hfvlab.control.family.FUZZY_INPUTS` in order), in the inputs' units.
    rules : ndarray, shape (p, 6)
        Rule centres in normalised coordinates (channel k reads its first m_k columns).
    de_stop : float
        The elevator's travel on either side [rad] (:attr:`ControllerContext.de_stop_rad`; 0: no stop).
    """

    config: ControllerConfig
    bounds: np.ndarray
    signs: np.ndarray
    omega0: np.ndarray
    fz_center: np.ndarray
    fz_half: np.ndarray
    rules: np.ndarray
    nussbaum_scale: np.ndarray
    de_stop: float = 0.0

    @property
    def n_rules(self) -> int:
        """Rules p per fuzzy approximator."""
        return int(self.rules.shape[0])


def resolve(config: ControllerConfig, ctx: ControllerContext) -> ResolvedController:
    """Resolve the fuzzy operating ranges, nominal signs and initial omega of ``config`` on ``ctx``.

    The states and references are normalised over their boxes (centre and half-width), V_r' and h_r'
    over +-their peak rates, and the filter-output rates over +-(box width)/``fuzzy.rate_scale_s``.

    Parameters
    ----------
    config : ControllerConfig
        The configuration.
    ctx : ControllerContext
        What the designer knows about the scenario (boxes, reference rates, nominal signs, omega0).

    Returns
    -------
    ResolvedController

    Raises
    ------
    InputError
        Malformed bounds, or an initial |omega_i| >= ``omega_max``.
    """
    b = np.asarray(ctx.bounds, dtype=float)
    if b.shape != (5, 2) or not np.all(b[:, 0] < b[:, 1]):
        raise InputError("controller context: bounds must be five (lo, hi) pairs with lo < hi")
    mid = b.mean(axis=1)
    half = 0.5 * (b[:, 1] - b[:, 0])
    idx = {name: i for i, name in enumerate(CHANNELS)}
    rate = config.fuzzy.rate_scale_s
    ranges: dict[str, tuple[float, float]] = {name: (mid[i], half[i]) for name, i in idx.items()}
    ranges["V_r"] = ranges["V"]
    ranges["h_r"] = ranges["h"]
    ranges["V_r_dot"] = (0.0, max(ctx.V_rate_max, 1e-6))
    ranges["h_r_dot"] = (0.0, max(ctx.h_rate_max, 1e-6))
    for z in FILTERED:
        ranges[f"{z}_c"] = ranges[z]
        ranges[f"{z}_c_dot"] = (0.0, 2.0 * half[idx[z]] / rate)
    center = np.zeros((5, MAX_FUZZY_INPUTS))
    hw = np.ones((5, MAX_FUZZY_INPUTS))
    for c, ch in enumerate(CHANNELS):
        for j, inp in enumerate(FUZZY_INPUTS[ch]):
            center[c, j], hw[c, j] = ranges[inp]
    signs_src: Any = config.nominal_signs  # 4 signs, or "auto" (the nominal model's) or "true" (the plant's as flown)
    if config.nominal_signs == "auto":
        signs_src = ctx.nominal_signs
    elif config.nominal_signs == "true":
        signs_src = ctx.true_signs if ctx.true_signs is not None else ctx.nominal_signs
    signs = np.array(signs_src, dtype=float)
    omega0 = np.array(ctx.omega0 if ctx.omega0 is not None else config.omega0, dtype=float)
    if np.any(np.abs(omega0) >= config.omega_max):
        raise InputError(f"initial omega = {omega0.tolist()}: each |omega_i(0)| must be below omega_max")
    rules = rule_centers(config.fuzzy.layout, MAX_FUZZY_INPUTS, config.fuzzy.rules)
    return ResolvedController(config, b, signs, omega0, center, hw, rules, _nussbaum_scale(config, omega0, signs),
                              float(ctx.de_stop_rad))  # fmt: skip


def _nussbaum_scale(config: ControllerConfig, omega0: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """c_i of c_i N_i(omega_i): 1, or ``nussbaum_magnitude[i] / |N_i(omega_i(0))|`` (refused above 1e3)."""
    if config.nussbaum_magnitude is None:
        return np.ones(4)
    kind = NUSSBAUM_KINDS[config.nussbaum]
    scale = np.ones(4)
    for i in range(4):
        n0 = abs(nussbaum(kind, config.nussbaum_order[i], float(omega0[i]), float(signs[i])))
        if n0 * 1e3 < config.nussbaum_magnitude[i]:
            raise InputError(
                f"controller.nussbaum_magnitude[{i + 1}]: |N(omega_{i + 1}(0) = {omega0[i]:.6g})| = {n0:.3g} is at "
                f"or near a zero of the channel's Nussbaum function; accepted c = magnitude/|N(omega(0))| <= 1e3; "
                "choose omega0 away from the zero"
            )
        scale[i] = config.nussbaum_magnitude[i] / n0
    return scale


def pack_parameters(rc: ResolvedController) -> np.ndarray:
    """The controller parameter vector of :data:`hfvlab.control.family.PARAMS`.

    Parameters
    ----------
    rc : ResolvedController
        A configuration resolved against a scenario.

    Returns
    -------
    ndarray of float64, shape (PARAMS.size,)
        Per-channel gains in the order V, h, gamma, alpha, Q (gamma, alpha, Q for the filters), the
        options as small integers, the boxes in ft/s, ft, rad, rad, rad/s, and the fuzzy normalisation.
    """
    cfg = rc.config
    loops = [cfg.gains[c] for c in CHANNELS]
    filters = [cfg.gains.gamma, cfg.gains.alpha, cfg.gains.Q]  # FILTERED
    return PARAMS.pack(
        {
            "kappa": [x.kappa for x in loops],
            "l": [x.l for x in loops],
            "Gamma": [x.Gamma for x in loops],
            "rho": [x.rho for x in loops],
            "upsilon": [z.upsilon for z in filters],
            "tau": [z.tau for z in filters],
            **pack_options(cfg, CONTROLLER_FIELDS),  # each option as its row declares (config.Option)
            **pack_options(cfg.fuzzy, FUZZY_FIELDS),
            "nussbaum_scale": rc.nussbaum_scale,
            "signs": rc.signs,
            "lo": rc.bounds[:, 0],
            "hi": rc.bounds[:, 1],
            "de_stop": rc.de_stop,
            "fz_center": rc.fz_center,
            "fz_inv_half": 1.0 / rc.fz_half,
        }
    )


def _commands(rc: ResolvedController, cp: np.ndarray, x_plant: np.ndarray, ref: np.ndarray,
              xc: np.ndarray) -> np.ndarray:  # fmt: skip
    """gamma_cmd, alpha_cmd, Q_cmd of the law at t = 0 with controller state ``xc`` (interpreted)."""
    co = 5
    x = np.concatenate([np.asarray(x_plant[:5], dtype=float), xc])
    sig = np.empty(SIGNALS.size)
    fin = np.empty(MAX_FUZZY_INPUTS)
    phi = np.empty(rc.n_rules)
    family_law(0.0, x, np.empty_like(x), co, ref, cp, rc.rules, sig, 0, fin, phi)
    return sig[SG.cmd : SG.cmd + 3].copy()


def initial_state(rc: ResolvedController, x_plant: np.ndarray, ref: np.ndarray,
                  u_pre: tuple[float, float] | None = None) -> np.ndarray:  # fmt: skip
    """The controller state at t = 0 (D18, D23), in the layout of :data:`hfvlab.control.family.STATE` + W^.

    Adaptive estimates start at zero and omega at ``rc.omega0``. With ``start = "as_printed"`` each
    DSC filter output starts at its command, x_c(0) = x_cmd(0) (evaluated step by step, the law's own
    value), and the integrals at zero. With ``start = "bumpless"`` the filters start at the measured
    gamma, alpha, Q and, with integral terms, the integrals of the h, gamma and alpha channels are set
    so that gamma_cmd(0) = gamma(0), alpha_cmd(0) = alpha(0) and Q_cmd(0) = Q(0); this uses only the
    controller's own N_i(omega_i(0)), no sign knowledge. Without integral terms only the filters start
    at the states. ``start = "bumpless_inputs"`` (an extension) is ``bumpless`` with the velocity and pitch
    channels' integrals set too, so that the first commands are ``u_pre``, those flown before the run:
    Phi_cmd(0) = N_1 (-kappa_V V~(0) - l_V I_V(0)) = Phi_pre and delta_e,cmd(0) = -N_4 l_Q I_Q(0) = delta_e,pre
    (W^ = Psi^ = 0, Q~(0) = 0). The flight computer sent those commands; the law reads no direction from them.

    Parameters
    ----------
    rc : ResolvedController
        The controller resolved against its scenario.
    x_plant : ndarray, shape (>= 5,)
        Initial plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), ...].
    ref : ndarray, shape (6,)
        Initial references [V_r, V_r', V_r'', h_r, h_r', h_r''].

    Returns
    -------
    ndarray, shape (state_size(p),)

    Raises
    ------
    InputError
        ``bumpless`` with integral terms but gains.h.l, gains.gamma.l or gains.alpha.l <= 0, or N_2 or N_3 zero
        at omega(0); ``bumpless_inputs`` without integral terms, with gains.V.l or gains.Q.l <= 0, or N_1 or
        N_4 zero at omega(0).
    """
    cfg = rc.config
    g = cfg.gains
    xc = np.zeros(state_size(rc.n_rules))
    xc[CS.omega : CS.omega + 4] = rc.omega0
    V, h, gamma, alpha, Q = (float(v) for v in x_plant[:5])
    xc[CS.observer] = h  # the observer starts at the measured altitude, d^ = d^' = 0
    xc[CS.governed] = ref[3]  # the governed reference starts at h_r(0)
    filt = slice(CS.filt, CS.filt + 3)
    if cfg.start == "as_printed":
        cp = pack_parameters(rc)
        for k in range(3):  # each filter at its command, the later commands seeing the earlier filters
            xc[CS.filt + k] = _commands(rc, cp, x_plant, ref, xc)[k]
        return xc
    xc[filt] = (gamma, alpha, Q)
    if not cfg.integral:
        # without integral terms only the filters can start bumpless (CCB, CUB with the D24 changes)
        if cfg.start == "bumpless_inputs":
            raise InputError("controller.start = 'bumpless_inputs' needs integral = true (the integrals carry the "
                             "first commands)")  # fmt: skip
        return xc
    if min(g.h.l, g.gamma.l, g.alpha.l) <= 0.0:
        raise InputError(
            "controller.start = 'bumpless' with integral terms needs gains.h.l, gains.gamma.l, gains.alpha.l > 0 "
            "to set the initial virtual commands"
        )
    kind = NUSSBAUM_KINDS[cfg.nussbaum]
    N2 = rc.nussbaum_scale[1] * nussbaum(kind, cfg.nussbaum_order[1], rc.omega0[1], rc.signs[1])
    N3 = rc.nussbaum_scale[2] * nussbaum(kind, cfg.nussbaum_order[2], rc.omega0[2], rc.signs[2])
    if abs(N2) < 1e-12 or abs(N3) < 1e-12:
        raise InputError(
            "controller.start = 'bumpless' needs N_2(omega_2(0)) and N_3(omega_3(0)) nonzero; "
            "choose omega0 away from a zero of N"
        )
    e_h = h - ref[3]
    ff = (ref[4] + (g.gamma.tau * ref[5] if cfg.lag_compensation else 0.0)) if cfg.feedforward else 0.0
    xc[CS.integral + 1] = (-g.h.kappa * e_h + ff - V * gamma) / g.h.l  # gamma_cmd(0) = gamma(0), W^ = Psi^ = d^ = 0
    xc[CS.integral + 2] = -(alpha / N2) / g.gamma.l  # gamma~(0) = 0, alpha_cmd(0) = N_2 alpha_d = alpha(0)
    xc[CS.integral + 3] = -(Q / N3) / g.alpha.l  # alpha~(0) = 0, Q_cmd(0) = N_3 Q_d = Q(0)
    if cfg.start == "bumpless_inputs":
        if u_pre is None:
            raise ValueError("start = 'bumpless_inputs' needs the commands flown before the run (u_pre)")
        if min(g.V.l, g.Q.l) <= 0.0:
            raise InputError("controller.start = 'bumpless_inputs' needs gains.V.l, gains.Q.l > 0 to set the first "
                             "throttle and elevator commands")  # fmt: skip
        N1 = rc.nussbaum_scale[0] * nussbaum(kind, cfg.nussbaum_order[0], rc.omega0[0], rc.signs[0])
        N4 = rc.nussbaum_scale[3] * nussbaum(kind, cfg.nussbaum_order[3], rc.omega0[3], rc.signs[3])
        if abs(N1) < 1e-12 or abs(N4) < 1e-12:
            raise InputError("controller.start = 'bumpless_inputs' needs N_1(omega_1(0)) and N_4(omega_4(0)) "
                             "nonzero; choose omega0 away from a zero of N")  # fmt: skip
        e_V = V - ref[0]
        xc[CS.integral] = (-g.V.kappa * e_V - u_pre[0] / N1) / g.V.l  # Phi_cmd(0) = Phi_pre
        xc[CS.integral + 4] = -(u_pre[1] / N4) / g.Q.l  # Q~(0) = 0: delta_e,cmd(0) = delta_e,pre
    return xc
