"""The closed loop linearised along a flight: its Jacobian at a time of a run, modes named by state.

:func:`linearize_closed_loop` flies a scenario with a controller up to a time t, takes the closed loop's
state there and the Jacobian A = df/dx of its right-hand side (plant, law, adaptation, filters,
references, actuators: the function the integrator steps) by central differences. The result names each
mode by the states that take part in it most (participation factors of the left and right eigenvectors),
and gives the loop's response to the paper's two disturbance channels (an additive d_V on V' [ft/s^2], an
additive d_h on h' [ft/s]) at the tracking errors V - V_r and h - h_r, as a frequency response and as a
``control.StateSpace`` (python-control, ``pip install 'hfvlab[linear]'``).

The loop is frozen at t: the leakage sigma(t), the references' inputs and the supervisor's directions keep
their values at t (the sign search acts between steps, not in f). What the linear model is good for: the
poles of the cascade at a working point (is the altitude loop slower than the flight-path loop it
commands, how well is each damped) and the residual a slow sinusoidal disturbance leaves, which
``tests/test_closed_loop_linear.py`` holds against the nonlinear flight. It is not valid where a
clip, a saturation or a barrier's steep part is active at t, nor inside a robust term's sigma layer
narrower than the difference step (the slope there is the layer's, 1/sigma steep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from ..control.config import ControllerConfig
from ..control.plugin import ControllerPlugin
from ..errors import InputError
from ..linear import Mode, frequency_response, state_space
from ..scenarios.scenario import Scenario
from .layout import SIGNALS_SIZE
from .setup import ClosedLoop
from .simulate import prepare, run

__all__ = ["ClosedLoopLinearisation", "ClosedLoopMode", "linearize_closed_loop", "jacobian_at"]

DISTURBANCES = ("d_V", "d_h")
"""The inputs of the linear model: additive disturbances on V' [ft/s^2] and on h' [ft/s] (the paper's (1), (14))."""

ERRORS = ("e_V", "e_h")
"""The outputs: the tracking errors V - V_r [ft/s] and h - h_r [ft] (h_r the scenario's filtered reference)."""


@dataclass(frozen=True)
class ClosedLoopMode(Mode):
    """One mode of the linearised closed loop: a real root or a complex pair, named by its states.

    Attributes
    ----------
    name : str
        The states taking part most, e.g. ``"h_hat, h, gamma"``.
    poles : tuple of complex
        The root, or the pair (positive imaginary part first) [1/s].
    participation : dict of str to float
        Those states' shares (participation factors, summing to 1 over all states), largest first; at most
        three, each above 5 %.
    """

    @property
    def states(self) -> tuple[tuple[str, float], ...]:
        """(state, share) of the states taking part most, largest first."""
        return tuple(self.participation.items())

    def describe(self) -> str:
        """One line: the poles, omega_n and zeta (or the time constant), the states and their shares."""
        roots, what = self.poles_text()
        return f"{roots:>28s}  {what:42s} " + ", ".join(f"{n} {s:.0%}" for n, s in self.states)


@dataclass(frozen=True)
class ClosedLoopLinearisation:
    """x' = A dx + B d, e = C dx about the closed loop's state at time t of a flight.

    Attributes
    ----------
    t : float
        The time of the working point [s].
    x : ndarray, shape (n,)
        The closed-loop state there (every state of the layout).
    A : ndarray, shape (n, n)
        The Jacobian of the closed loop's right-hand side at (t, x), in the states' units.
    B : ndarray, shape (n, 2)
        The disturbance inputs :data:`DISTURBANCES` (columns V and h of the identity).
    C : ndarray, shape (2, n)
        The tracking errors :data:`ERRORS`.
    state_names, state_units : tuple of str
        The closed loop's states (:attr:`hfvlab.sim.layout.ClosedLoopLayout.names`).
    frozen : tuple of str
        States with no dynamics at t and no influence on the others (zero row and column of the full Jacobian:
        the supervisor's counters, an observer switched off); left out of A, B, C and the modes.
    rough : tuple of str
        States whose column of A changes by more than 1 % between the difference step and a tenth of it:
        f is not smooth at that scale there (a robust term inside its sigma layer, a clip at its bound), and
        the modes these states take part in hold only for deviations far smaller than the step.
    label : str
        Scenario and controller.
    """

    t: float
    x: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    frozen: tuple[str, ...]
    rough: tuple[str, ...]
    label: str

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s], sorted by real part (most stable first)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def modes(self) -> list[ClosedLoopMode]:
        """Every real root and complex pair, named by the states taking part most, slowest first."""
        ev, L, R = scipy.linalg.eig(self.A, left=True, right=True)
        out: list[ClosedLoopMode] = []
        used = np.zeros(ev.size, dtype=bool)
        for k in np.argsort(np.abs(ev)):
            if used[k] or ev[k].imag < -1e-12 * max(1.0, abs(ev[k])):
                continue  # a pair is listed once, under its pole of positive imaginary part
            used[k] = True
            pair = abs(ev[k].imag) > 1e-12 * max(1.0, abs(ev[k]))
            if pair:
                j = int(np.argmin(np.abs(ev - np.conj(ev[k])) + used * 1e300))
                used[j] = True
            part = np.abs(np.conj(L[:, k]) * R[:, k])
            part = part / max(part.sum(), 1e-300)
            top = [int(i) for i in np.argsort(part)[::-1][:3] if part[i] > 0.05]
            share = {self.state_names[i]: float(part[i]) for i in top}
            poles = (complex(ev[k].real, abs(ev[k].imag)), complex(ev[k].real, -abs(ev[k].imag))) if pair else (
                complex(ev[k].real, 0.0),)  # fmt: skip
            out.append(ClosedLoopMode(", ".join(share), poles, share))
        return out

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """G(j omega) = C (j omega I - A)^-1 B from the disturbances to the tracking errors.

        Parameters
        ----------
        omega : ndarray, shape (nw,)
            Frequencies [rad/s].

        Returns
        -------
        ndarray of complex, shape (2, 2, nw)
            ``[output, input, k]``: ft/s per ft/s^2, ft/s per ft/s, ft per ft/s^2 and ft per ft/s.
        """
        return frequency_response(self.A, self.B, self.C, np.zeros((2, 2)), omega)

    def to_control(self) -> Any:
        """The linear model as a ``control.StateSpace`` (states, disturbances and errors named).

        Raises
        ------
        InputError
            python-control is not installed (``pip install 'hfvlab[linear]'``).
        """
        return state_space(self.A, self.B, self.C, np.zeros((2, 2)), self.state_names, DISTURBANCES, ERRORS,
                           "closed_loop")  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the working point, the named states, A, B, C, the modes and the disturbance gains at pi/30 rad/s."""

        def cx(z: Any) -> list[list[float]]:
            return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]

        G = self.frequency_response(np.array([math.pi / 30.0]))[:, :, 0]
        return {
            "label": self.label,
            "t_s": self.t,
            "states": [{"name": n, "unit": u} for n, u in zip(self.state_names, self.state_units, strict=True)],
            "frozen": list(self.frozen),
            "rough": list(self.rough),
            "inputs": list(DISTURBANCES),
            "outputs": list(ERRORS),
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "modes": [{"poles": cx(m.poles), "natural_frequency_rad_s": m.natural_frequency, "damping": m.damping,
                       "states": dict(m.states)} for m in self.modes()],  # fmt: skip
            "disturbance_gain_pi_30": {f"{y}/{u}": cx(G[i, j])[0] for i, y in enumerate(ERRORS)
                                       for j, u in enumerate(DISTURBANCES)},  # fmt: skip
        }

    def summary(self, slowest: int = 12, drift: float = 1e-3) -> str:
        """The text ``hfvlab linearize`` prints for a closed loop: its slowest loop modes, those slower than
        ``drift`` [rad/s] (the adaptation's) counted in one line, and the disturbance gains."""
        modes = self.modes()
        slow = [m for m in modes if m.natural_frequency < drift]
        loop = [m for m in modes if m.natural_frequency >= drift]
        head = f"{self.label}: closed loop linearised at t = {self.t:g} s ({self.A.shape[0]} states"
        lines = [head + (f"; frozen: {', '.join(self.frozen)}" if self.frozen else "") + ")"]
        if self.rough:
            lines.append(f"  not smooth at the difference step in {', '.join(self.rough)}: modes of these states "
                         "hold only for far smaller deviations")  # fmt: skip
        drifting = [m for m in slow if m.poles[0].real > 1e-9]
        lines.append(f"  {len(slow)} modes slower than {drift:g} rad/s (the adaptation's), {len(drifting)} of them "
                     f"growing (the fastest doubling in {_doubling(drifting)}); the {min(slowest, len(loop))} slowest of "
                     f"the other {len(loop)}:")  # fmt: skip
        lines += ["  " + m.describe() for m in loop[:slowest]]
        lines += ["  unstable: " + m.describe().strip() for m in loop[slowest:] if m.poles[0].real > 1e-9]
        w = math.pi / 30.0
        G = self.frequency_response(np.array([w]))[:, :, 0]
        lines.append(f"  disturbance gains at pi/30 rad/s: |e_V/d_V| {abs(G[0, 0]):.4g} s, |e_h/d_h| {abs(G[1, 1]):.4g} s, "
                     f"|e_h/d_V| {abs(G[1, 0]):.4g} s^2")  # fmt: skip
        return "\n".join(lines)


def _doubling(modes: list[ClosedLoopMode]) -> str:
    """The shortest time to double among growing modes, as text ("-" without any)."""
    if not modes:
        return "-"
    return f"{math.log(2.0) / max(m.poles[0].real for m in modes):.3g} s"


def jacobian_at(cl: ClosedLoop, t: float, x: np.ndarray, rel_step: float = 1e-7) -> np.ndarray:
    """df/dx of the closed loop's right-hand side at (t, x), by central differences.

    Parameters
    ----------
    cl : ClosedLoop
        From :func:`hfvlab.sim.simulate.prepare`.
    t : float
        Time [s].
    x : ndarray, shape (n,)
        Closed-loop state.
    rel_step : float
        Step of state j: ``rel_step * max(|x_j|, its typical size)`` (the layout's scales).

    Returns
    -------
    ndarray, shape (n, n)
    """
    n = x.size
    scales = np.asarray(cl.layout.scales, dtype=float)
    xdot, sig = np.empty(n), np.empty(SIGNALS_SIZE)
    J = np.empty((n, n))
    for j in range(n):
        h = rel_step * max(abs(float(x[j])), float(scales[j]), 1e-12)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cl.rhs(float(t), xp, cl.model, xdot, sig)
        fp = xdot.copy()
        cl.rhs(float(t), xm, cl.model, xdot, sig)
        J[:, j] = (fp - xdot) / (2.0 * h)
    return J


def linearize_closed_loop(
    scenario: Scenario | str | Path,
    controller: ControllerConfig | ControllerPlugin | str | Path,
    t: float,
    *,
    method: str | None = None,
    rel_step: float = 1e-7,
) -> ClosedLoopLinearisation:
    """Fly ``scenario`` with ``controller`` to time ``t`` and linearise the closed loop there.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, registered id or TOML file.
    controller : ControllerConfig, ControllerPlugin, str or Path
        A preset name, TOML file, configuration or plug-in.
    t : float
        The working point [s], in (0, the scenario's horizon].
    method : str, optional
        The integration method of the flight to t (default the scenario's).
    rel_step : float
        Relative difference step (:func:`jacobian_at`); A is taken at a tenth of it, and the states whose
        columns differ between the two are reported as ``rough``.

    Returns
    -------
    ClosedLoopLinearisation

    Raises
    ------
    InputError
        ``t`` out of range, a scenario with input or measurement delays (the loop is then not an ODE in its
        state), or a flight that ends before ``t`` (the message says when and why).

    Examples
    --------
    >>> lin = linearize_closed_loop("paper-repro-v1", "pca-track", 150.0)  # doctest: +SKIP
    >>> print(lin.modes()[0].name)  # doctest: +SKIP
    """
    cl0 = prepare(scenario, controller)
    horizon = cl0.scenario.simulation.horizon_s
    if not (isinstance(t, int | float) and math.isfinite(t) and 0.0 < t <= horizon):
        raise InputError(
            f"linearize.time = {t!r} is out of range: accepted (0, {horizon:g}] s (the scenario's horizon)"
        )
    if cl0.scenario.actuators.delay_s > 0.0 or cl0.scenario.sensors.delay_s > 0.0:
        raise InputError("linearize: the scenario has input or measurement delays (actuators.delay_s, sensors.delay_s); "
                         "the closed loop is then not an ODE in its state: linearise it without them")  # fmt: skip
    cl = prepare(cl0.scenario, controller, horizon=float(t), method=method)
    res = run(cl)
    if not res.ok or res.t_end_s < t - 1e-9:
        why = res.failure.message if res.failure else f"status {res.status}"
        raise InputError(f"linearize: the flight ended at t = {res.t_end_s:g} s before t = {t:g} s: {why}")
    x = np.asarray(res.states[-1], dtype=float)
    coarse = jacobian_at(cl, float(res.t[-1]), x, rel_step)
    J = jacobian_at(cl, float(res.t[-1]), x, rel_step / 10.0)
    change = np.max(np.abs(J - coarse), axis=0)
    size = np.maximum(np.max(np.abs(J), axis=0), 1e-12)
    names, units = tuple(cl.layout.names), tuple(cl.layout.units)
    keep = np.array([bool(np.any(J[i] != 0.0) or np.any(J[:, i] != 0.0)) for i in range(len(names))])
    idx = np.flatnonzero(keep)
    B = np.zeros((len(names), 2))
    B[names.index("V"), 0] = 1.0
    B[names.index("h"), 1] = 1.0
    C = np.zeros((2, len(names)))
    C[0, names.index("V")], C[0, names.index("ref_state.V_r")] = 1.0, -1.0
    C[1, names.index("h")], C[1, names.index("ref_state.h_r")] = 1.0, -1.0
    label = f"{cl.scenario.id} / {getattr(cl.config, 'name', 'controller')}"
    return ClosedLoopLinearisation(
        t=float(res.t[-1]), x=x, A=J[np.ix_(idx, idx)], B=B[idx], C=C[:, idx],
        state_names=tuple(names[i] for i in idx), state_units=tuple(units[i] for i in idx),
        frozen=tuple(names[i] for i in np.flatnonzero(~keep)),
        rough=tuple(names[i] for i in idx if change[i] > max(1e-2 * size[i], 1e-9 * float(size.max()))), label=label,
    )  # fmt: skip
