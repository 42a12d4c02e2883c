"""The controller family of Section III, written to be read next to the paper (D14).

One backstepping / dynamic-surface design, in the paper's order: the velocity channel (20)-(27),
then the altitude channel in four steps (28)-(51). Each ingredient has options (Nussbaum proposed |
conventional | none, barrier iblf | none, integral terms, leakage, start), so PCA, CCB, CUB and every
ablation are the same code (:mod:`hfvlab.control.presets`).

Legend (paper symbol -> code)::

    x~ = x - x_r        error of channel x (x_r = V_r, h_r, gamma_c, alpha_c, Q_c)   e[x]
    beta_x(x)           barrier weight of (22); 1 without barrier                      b[x]
    phi_x(x_x)          fuzzy basis vector (18) of the inputs x_x of (23)-(49)         phi
    W^_x, Psi^_x        fuzzy weights and robust-term estimate                         W[c], Psi[c]
    Upsilon^_z, y_z     filter estimate and boundary-layer error of (30)-(33)          Ups[z], y
    omega_i, N_i        Nussbaum argument and gain                                     omega[i-1], N
    sigma(t)            leakage / smoothing function                                   sigma
    u_d                 phi_d, alpha_d, Q_d, delta_d: the law before the Nussbaum gain

This module is the readable reference ("twin"); the compiled kernel of :mod:`hfvlab.sim.kernel`
implements the same equations on flat arrays and is tested to agree with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .blocks import barrier, nussbaum, robust
from .blocks.fuzzy import basis, rule_centers
from .config import CHANNELS, ControllerConfig

__all__ = [
    "ControllerContext",
    "ResolvedController",
    "ControllerState",
    "ControllerOutput",
    "resolve",
    "control_law",
    "initial_controller_state",
    "FUZZY_INPUTS",
]

# Inputs of the five approximators, (23), (34), (41), (45), (49).
FUZZY_INPUTS: dict[str, tuple[str, ...]] = {
    "V": ("V", "V_r", "V_r_dot"),
    "h": ("h", "h_r", "h_r_dot"),
    "gamma": ("h", "gamma", "gamma_c", "gamma_c_dot"),
    "alpha": ("h", "gamma", "alpha", "alpha_c", "alpha_c_dot"),
    "Q": ("h", "gamma", "alpha", "Q", "Q_c", "Q_c_dot"),
}
MAX_FUZZY_INPUTS = 6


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
    """

    bounds: np.ndarray
    V_rate_max: float
    h_rate_max: float
    nominal_signs: tuple[int, int, int, int] = (1, 1, 1, -1)
    omega0: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class ResolvedController:
    """A configuration resolved against a scenario: every number the laws need.

    ``fz_center`` and ``fz_half`` (shape (5, 6)) normalise the inputs of each approximator to
    [-1, 1] over its operating range; ``rules`` (shape (p, 6)) holds the rule centres (channel c reads
    its first m_c columns).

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
    fz_center, fz_half : ndarray, shape (5, 6)
        Centre and half-width of each approximator's inputs, in the inputs' units.
    rules : ndarray, shape (p, 6)
        Rule centres in normalised coordinates.
    """

    config: ControllerConfig
    bounds: np.ndarray
    signs: np.ndarray
    omega0: np.ndarray
    fz_center: np.ndarray
    fz_half: np.ndarray
    rules: np.ndarray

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
        ``bounds`` (5, 2), ``signs`` (4,), ``omega0`` (4,), ``fz_center`` and ``fz_half`` (5, 6),
        ``rules`` (p, 6).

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
    ranges: dict[str, tuple[float, float]] = {}
    for name, i in idx.items():
        ranges[name] = (mid[i], half[i])
    ranges["V_r"] = ranges["V"]
    ranges["h_r"] = ranges["h"]
    ranges["V_r_dot"] = (0.0, max(ctx.V_rate_max, 1e-6))
    ranges["h_r_dot"] = (0.0, max(ctx.h_rate_max, 1e-6))
    for z in ("gamma", "alpha", "Q"):
        ranges[f"{z}_c"] = ranges[z]
        ranges[f"{z}_c_dot"] = (0.0, 2.0 * half[idx[z]] / rate)
    center = np.zeros((5, MAX_FUZZY_INPUTS))
    hw = np.ones((5, MAX_FUZZY_INPUTS))
    for c, ch in enumerate(CHANNELS):
        for j, inp in enumerate(FUZZY_INPUTS[ch]):
            center[c, j], hw[c, j] = ranges[inp]
    if config.nominal_signs == "auto":
        signs = np.array(ctx.nominal_signs, dtype=float)
    else:
        signs = np.array(config.nominal_signs, dtype=float)
    omega0 = np.array(ctx.omega0 if ctx.omega0 is not None else config.omega0, dtype=float)
    if np.any(np.abs(omega0) >= config.omega_max):
        raise InputError(f"initial omega = {omega0.tolist()}: each |omega_i(0)| must be below omega_max")
    rules = rule_centers(config.fuzzy.layout, MAX_FUZZY_INPUTS, config.fuzzy.rules)
    return ResolvedController(config, b, signs, omega0, center, hw, rules)


@dataclass
class ControllerState:
    """The controller's states (all adaptive, filter and integral states), named as in the paper.

    Attributes
    ----------
    omega : ndarray, shape (4,)
        Nussbaum arguments omega_1..omega_4.
    integral : ndarray, shape (5,)
        int x~ dt of V, h, gamma, alpha, Q [ft, ft s, rad s, rad s, rad].
    Psi : ndarray, shape (5,)
        Robust-term estimates Psi^_x.
    Ups : ndarray, shape (3,)
        Filter estimates Upsilon^_z, z = gamma, alpha, Q.
    filt : ndarray, shape (3,)
        DSC filter outputs gamma_c [rad], alpha_c [rad], Q_c [rad/s].
    W : ndarray, shape (5, p)
        Fuzzy weights W^_x, one row per channel.
    """

    omega: np.ndarray  # (4,)  omega_1..omega_4
    integral: np.ndarray  # (5,)  int x~ for V, h, gamma, alpha, Q
    Psi: np.ndarray  # (5,)  Psi^_x
    Ups: np.ndarray  # (3,)  Upsilon^_z, z = gamma, alpha, Q
    filt: np.ndarray  # (3,)  gamma_c, alpha_c, Q_c
    W: np.ndarray  # (5, p) W^_x

    @classmethod
    def zeros(cls, n_rules: int) -> ControllerState:
        """A state with every element zero.

        Parameters
        ----------
        n_rules : int
            Rules p per fuzzy approximator (``W`` has shape (5, p)).

        Returns
        -------
        ControllerState
        """
        return cls(np.zeros(4), np.zeros(5), np.zeros(5), np.zeros(3), np.zeros(3), np.zeros((5, n_rules)))

    def flat(self) -> np.ndarray:
        """[omega, integral, Psi, Ups, filt, W_V, W_h, W_gamma, W_alpha, W_Q].

        Returns
        -------
        ndarray, shape (20 + 5 p,)
            The layout of :func:`hfvlab.control.flat.controller_state_size` and of the kernel.
        """
        return np.concatenate([self.omega, self.integral, self.Psi, self.Ups, self.filt, self.W.ravel()])

    @classmethod
    def from_flat(cls, v: np.ndarray, n_rules: int) -> ControllerState:
        """The inverse of :meth:`flat` (copies the data).

        Parameters
        ----------
        v : array_like, shape (20 + 5 p,)
            A flat controller state.
        n_rules : int
            Rules p per fuzzy approximator.

        Returns
        -------
        ControllerState
        """
        v = np.asarray(v, dtype=float)
        return cls(
            v[0:4].copy(),
            v[4:9].copy(),
            v[9:14].copy(),
            v[14:17].copy(),
            v[17:20].copy(),
            v[20 : 20 + 5 * n_rules].reshape(5, n_rules).copy(),
        )


@dataclass
class ControllerOutput:
    """Commands, controller state derivative and the signals worth recording.

    Attributes
    ----------
    Phi_cmd : float
        Commanded fuel equivalence ratio [-], before faults and saturation.
    de_cmd : float
        Commanded elevator deflection [rad], before faults and saturation.
    dstate : ControllerState
        Time derivative of the controller state.
    signals : dict of str to float
        Virtual commands, filter rates, N_i, sigma, beta_x, errors and u_d (names of ``AUX_NAMES``).
    """

    Phi_cmd: float
    de_cmd: float
    dstate: ControllerState
    signals: dict[str, float] = field(default_factory=dict)


class _Laws:
    """Helpers shared by the channels: barrier weight, Nussbaum gain, fuzzy basis."""

    def __init__(self, rc: ResolvedController) -> None:
        self.rc = rc
        self.cfg = rc.config
        self.use_barrier = rc.config.barrier == "iblf"
        self.kind = nussbaum.NUSSBAUM_KINDS[rc.config.nussbaum]

    def beta(self, c: int, x: float) -> float:
        """beta_x(x) of (22), or 1 without barrier."""
        if not self.use_barrier:
            return 1.0
        return barrier.beta(x, self.rc.bounds[c, 0], self.rc.bounds[c, 1])

    def N(self, i: int, w: float) -> float:
        """N_i(omega_i) of (15), the conventional w^2 cos w, or the nominal sign s_i."""
        return nussbaum.nussbaum(self.kind, i, w, self.rc.signs[i - 1])

    def phi(self, c: int, inputs: list[float]) -> np.ndarray:
        """phi_x(x_x) of (18)."""
        m = len(inputs)
        return basis(
            np.array(inputs), self.rc.fz_center[c, :m], self.rc.fz_half[c, :m], self.rc.rules, self.cfg.fuzzy.width
        )

    def sigma(self, t: float) -> float:
        c = self.cfg
        return robust.leakage(
            t, robust.LEAKAGE_KINDS[c.leakage], c.leakage_a, c.leakage_c, c.leakage_constant, c.leakage_floor
        )


def control_law(
    rc: ResolvedController, t: float, x: np.ndarray, ref: dict[str, float], s: ControllerState
) -> ControllerOutput:
    """Evaluate the control and adaptation laws of Section III.

    Parameters
    ----------
    rc : ResolvedController
        The controller resolved against its scenario.
    t : float
        Time [s].
    x : ndarray, shape (>= 5,)
        Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), ...] (the flexible states
        are not measured).
    ref : dict
        ``V_r`` [ft/s], ``V_r_dot`` [ft/s^2], ``h_r`` [ft], ``h_r_dot`` [ft/s] from the reference filters.
    s : ControllerState
        The current controller state.

    Returns
    -------
    ControllerOutput
        Phi_cmd [-], de_cmd [rad] (before faults and saturation), the state derivative and recorded
        signals (the names of :data:`hfvlab.sim.layout.AUX_NAMES` that the family computes).

    References
    ----------
    Lv et al., control laws (25), (36), (41), (45), (49); adaptation laws (26), (37), (42), (46), (50);
    filters (30)-(33).
    """
    law = _Laws(rc)
    g = rc.config.gains
    gam_i = rc.config.nussbaum_gain
    integ = 1.0 if rc.config.integral else 0.0
    adapt_omega = law.kind != nussbaum.NUSSBAUM_NONE
    d = ControllerState.zeros(rc.n_rules)
    sigma = law.sigma(t)
    V, h, gamma, alpha, Q = (float(v) for v in x[:5])

    def adapt(c: int, z: float, phi: np.ndarray, Gamma: float, rho: float) -> None:
        """W^' = Gamma z phi - sigma Gamma W^ and Psi^' = rho |z| - sigma rho Psi^, z = beta x~ (26)."""
        d.W[c] = Gamma * z * phi - sigma * Gamma * s.W[c]
        d.Psi[c] = rho * abs(z) - sigma * rho * s.Psi[c]

    # ---- A. Velocity channel, (20)-(27) --------------------------------------------------------------
    e_V = V - ref["V_r"]
    b_V = law.beta(0, V)
    phi_V = law.phi(0, [V, ref["V_r"], ref["V_r_dot"]])
    phi_d = (
        -g.kappa_V * e_V
        - integ * g.l_V * s.integral[0]
        - s.W[0] @ phi_V
        - robust.robust_term(b_V * e_V, s.Psi[0], sigma)
    )  # (25)
    N1 = law.N(1, s.omega[0])
    Phi_cmd = N1 * phi_d  # (25)
    d.omega[0] = gam_i[0] * b_V * e_V * phi_d if adapt_omega else 0.0  # (25)
    adapt(0, b_V * e_V, phi_V, g.Gamma_V, g.rho_V)  # (26)
    d.integral[0] = integ * e_V

    # ---- B. Altitude channel, step 1: h -> gamma_cmd, (28)-(38) --------------------------------------
    e_h = h - ref["h_r"]
    b_h = law.beta(1, h)
    phi_h = law.phi(1, [h, ref["h_r"], ref["h_r_dot"]])
    gamma_cmd = (
        -g.kappa_h * e_h
        - integ * g.l_h * s.integral[1]
        - s.W[1] @ phi_h
        - robust.robust_term(b_h * e_h, s.Psi[1], sigma)
    ) / V  # (36)
    adapt(1, b_h * e_h, phi_h, g.Gamma_h, g.rho_h)  # (37)
    d.integral[1] = integ * e_h

    # ---- Step 2: gamma -> alpha_cmd, filter (31), law (41), adaptation (42) --------------------------
    gamma_c = s.filt[0]
    y_gamma = gamma_c - gamma_cmd  # (30)
    gamma_c_dot = robust.dsc_rate(gamma_c, gamma_cmd, g.tau_gamma, s.Ups[0], sigma)  # (31)
    e_gamma = gamma - gamma_c  # (30)
    b_gamma = law.beta(2, gamma)
    phi_gamma = law.phi(2, [h, gamma, gamma_c, gamma_c_dot])
    alpha_d = (
        -g.kappa_gamma * e_gamma
        - integ * g.l_gamma * s.integral[2]
        - s.W[2] @ phi_gamma
        - robust.robust_term(b_gamma * e_gamma, s.Psi[2], sigma)
    )  # (41)
    N2 = law.N(2, s.omega[1])
    alpha_cmd = N2 * alpha_d  # (41)
    d.omega[1] = gam_i[1] * b_gamma * e_gamma * alpha_d if adapt_omega else 0.0  # (41)
    adapt(2, b_gamma * e_gamma, phi_gamma, g.Gamma_gamma, g.rho_gamma)  # (42)
    d.Ups[0] = g.upsilon_gamma * abs(y_gamma) - sigma * g.upsilon_gamma * s.Ups[0]  # (42)
    d.filt[0] = gamma_c_dot
    d.integral[2] = integ * e_gamma

    # ---- Step 3: alpha -> Q_cmd, filter (32), law (45), adaptation (46) ------------------------------
    alpha_c = s.filt[1]
    y_alpha = alpha_c - alpha_cmd
    alpha_c_dot = robust.dsc_rate(alpha_c, alpha_cmd, g.tau_alpha, s.Ups[1], sigma)  # (32)
    e_alpha = alpha - alpha_c
    b_alpha = law.beta(3, alpha)
    phi_alpha = law.phi(3, [h, gamma, alpha, alpha_c, alpha_c_dot])
    Q_d = (
        -g.kappa_alpha * e_alpha
        - integ * g.l_alpha * s.integral[3]
        - s.W[3] @ phi_alpha
        - robust.robust_term(b_alpha * e_alpha, s.Psi[3], sigma)
    )  # (45)
    N3 = law.N(3, s.omega[2])
    Q_cmd = N3 * Q_d  # (45)
    d.omega[2] = gam_i[2] * b_alpha * e_alpha * Q_d if adapt_omega else 0.0  # (45)
    adapt(3, b_alpha * e_alpha, phi_alpha, g.Gamma_alpha, g.rho_alpha)  # (46)
    d.Ups[1] = g.upsilon_alpha * abs(y_alpha) - sigma * g.upsilon_alpha * s.Ups[1]  # (46)
    d.filt[1] = alpha_c_dot
    d.integral[3] = integ * e_alpha

    # ---- Step 4: Q -> de, filter (33), law (49), adaptation (50) ---------------------------------------
    Q_c = s.filt[2]
    y_Q = Q_c - Q_cmd
    Q_c_dot = robust.dsc_rate(Q_c, Q_cmd, g.tau_Q, s.Ups[2], sigma)  # (33)
    e_Q = Q - Q_c
    b_Q = law.beta(4, Q)
    phi_Q = law.phi(4, [h, gamma, alpha, Q, Q_c, Q_c_dot])
    delta_d = (
        -g.kappa_Q * e_Q
        - integ * g.l_Q * s.integral[4]
        - s.W[4] @ phi_Q
        - robust.robust_term(b_Q * e_Q, s.Psi[4], sigma)
    )  # (49)
    N4 = law.N(4, s.omega[3])
    de_cmd = N4 * delta_d  # (49)
    d.omega[3] = gam_i[3] * b_Q * e_Q * delta_d if adapt_omega else 0.0  # (49)
    adapt(4, b_Q * e_Q, phi_Q, g.Gamma_Q, g.rho_Q)  # (50)
    d.Ups[2] = g.upsilon_Q * abs(y_Q) - sigma * g.upsilon_Q * s.Ups[2]  # (50)
    d.filt[2] = Q_c_dot
    d.integral[4] = integ * e_Q

    signals = {
        "Phi_cmd": Phi_cmd, "de_cmd": de_cmd,
        "gamma_cmd": gamma_cmd, "alpha_cmd": alpha_cmd, "Q_cmd": Q_cmd,
        "gamma_c_dot": gamma_c_dot, "alpha_c_dot": alpha_c_dot, "Q_c_dot": Q_c_dot,
        "N1": N1, "N2": N2, "N3": N3, "N4": N4, "sigma": sigma,
        "beta_V": b_V, "beta_h": b_h, "beta_gamma": b_gamma, "beta_alpha": b_alpha, "beta_Q": b_Q,
        "e_V": e_V, "e_h": e_h, "e_gamma": e_gamma, "e_alpha": e_alpha, "e_Q": e_Q,
        "phi_d": phi_d, "alpha_d": alpha_d, "Q_d": Q_d, "delta_d": delta_d,
    }  # fmt: skip
    return ControllerOutput(Phi_cmd, de_cmd, d, signals)


def initial_controller_state(rc: ResolvedController, x: np.ndarray, ref: dict[str, float]) -> ControllerState:
    """Initial controller state at t = 0 (D18, D23).

    Adaptive estimates start at zero and omega at ``rc.omega0``. With ``start = "as_printed"`` each
    DSC filter output starts at its command, x_c(0) = x_cmd(0), and the integrals at zero. With
    ``start = "bumpless"`` the filters start at the measured gamma, alpha, Q and, with integral terms,
    the integrals of the h, gamma and alpha channels are set so that gamma_cmd(0) = gamma(0),
    alpha_cmd(0) = alpha(0) and Q_cmd(0) = Q(0); this uses only the controller's own
    N_i(omega_i(0)), no sign knowledge. Without integral terms only the filters start at the states.

    Parameters
    ----------
    rc : ResolvedController
        The controller resolved against its scenario.
    x : ndarray, shape (>= 5,)
        Initial plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), ...].
    ref : dict
        Initial ``V_r`` [ft/s], ``V_r_dot`` [ft/s^2], ``h_r`` [ft], ``h_r_dot`` [ft/s].

    Returns
    -------
    ControllerState

    Raises
    ------
    InputError
        ``bumpless`` with integral terms but l_h, l_gamma or l_alpha <= 0, or N_2 or N_3 zero at omega(0).
    """
    s = ControllerState.zeros(rc.n_rules)
    s.omega[:] = rc.omega0
    cfg = rc.config
    g = cfg.gains
    V, h, gamma, alpha, Q = (float(v) for v in x[:5])
    if cfg.start == "as_printed":
        # Evaluate the virtual commands step by step with each filter already at its command.
        for k in range(3):
            out = control_law(rc, 0.0, x, ref, s)
            s.filt[k] = out.signals[("gamma_cmd", "alpha_cmd", "Q_cmd")[k]]
        return s
    s.filt[:] = (gamma, alpha, Q)
    if not cfg.integral:
        # without integral terms only the filters can start bumpless (CCB, CUB with the D24 changes)
        return s
    if min(g.l_h, g.l_gamma, g.l_alpha) <= 0.0:
        raise InputError(
            "controller.start = 'bumpless' with integral terms needs l_h, l_gamma, l_alpha > 0 to set "
            "the initial virtual commands"
        )
    law = _Laws(rc)
    N2, N3 = law.N(2, s.omega[1]), law.N(3, s.omega[2])
    if abs(N2) < 1e-12 or abs(N3) < 1e-12:
        raise InputError(
            "controller.start = 'bumpless' needs N_2(omega_2(0)) and N_3(omega_3(0)) nonzero; "
            "choose omega0 away from a zero of N"
        )
    e_h = h - ref["h_r"]
    s.integral[1] = (-g.kappa_h * e_h - V * gamma) / g.l_h  # gamma_cmd(0) = gamma(0), W^ = Psi^ = 0
    s.integral[2] = -(alpha / N2) / g.l_gamma  # gamma~(0) = 0, alpha_cmd(0) = N_2 alpha_d = alpha(0)
    s.integral[3] = -(Q / N3) / g.l_alpha  # alpha~(0) = 0, Q_cmd(0) = N_3 Q_d = Q(0)
    return s
