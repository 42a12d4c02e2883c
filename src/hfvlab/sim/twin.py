"""The readable closed loop: the same system as the compiled kernel, assembled from named parts.

:class:`ReadableClosedLoop` splits the closed-loop state with the :class:`StateLayout`, evaluates
the reference filters from their state-space matrices, the controller with
:func:`hfvlab.control.family.control_law` (written like Section III), the actuator chain and the plant
model, and returns the derivative. It is slow and meant to be read, and to check the kernel: a test
integrates both with RK4 and requires agreement to ~1e-10; the benchmark integrates it with
``scipy.integrate.solve_ivp``.
"""

from __future__ import annotations

import numpy as np

from ..control.family import ControllerState, control_law
from ..plant.dynamics import rhs_into
from ..plant.perturbations import actuate
from .setup import ClosedLoop

__all__ = ["ReadableClosedLoop", "rk4"]


class ReadableClosedLoop:
    """Closed-loop right-hand side f(t, x) of plant + references + controller, by name.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop to evaluate (:func:`hfvlab.sim.setup.build`).
    """

    def __init__(self, cl: ClosedLoop) -> None:
        self.cl = cl
        self.layout = cl.layout
        refs = cl.scenario.references
        self._ref = {"V": refs.V, "h": refs.h}
        self._ref_mats = {k: r.state_matrices() for k, r in self._ref.items()}

    def signals(self, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """(x', recorded signals) at (t, x).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nx,)
            Closed-loop state in the layout of the :class:`~hfvlab.sim.setup.ClosedLoop`.

        Returns
        -------
        xdot : ndarray, shape (nx,)
            The closed-loop derivative.
        signals : dict of str to float
            The controller's signals, the references (``V_r`` ... ``h_r_ddot``) and the applied
            ``Phi`` [-] and ``de`` [rad].
        """
        L = self.layout
        xp = x[L.slice("plant")]
        xdot = np.zeros_like(x)
        ref: dict[str, float] = {}
        for ch, sl in (("V", L.ref_V), ("h", L.ref_h)):
            A, b = self._ref_mats[ch]
            r = x[sl]
            rdot = A @ r + b * self._ref[ch].target
            xdot[sl] = rdot
            ref[f"{ch}_r"], ref[f"{ch}_r_dot"] = float(r[0]), float(r[1])
            ref[f"{ch}_r_ddot"] = float(r[2]) if r.size == 3 else float(rdot[1])
        s = ControllerState.from_flat(x[L.slice("ctrl")], self.cl.controller.n_rules)
        out = control_law(self.cl.controller, t, xp, ref, s)
        Phi, de = actuate(t, out.Phi_cmd, out.de_cmd, self.cl.A)
        xp_dot = np.empty_like(xp)
        rhs_into(t, xp, Phi, de, self.cl.P, xp_dot)  # interpreted, like every block used here
        xdot[L.slice("plant")] = xp_dot
        xdot[L.slice("ctrl")] = out.dstate.flat()
        return xdot, {**out.signals, **ref, "Phi": Phi, "de": de}

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.signals(t, x)[0]


def rk4(f: ReadableClosedLoop, x0: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
    """Classical fixed-step RK4 of ``f`` from t = 0; returns the states at every step, shape (n+1, nx).

    Parameters
    ----------
    f : ReadableClosedLoop
        Right-hand side f(t, x) (any callable of that form).
    x0 : ndarray, shape (nx,)
        Initial state.
    dt : float
        Step [s].
    n_steps : int
        Number of steps n.

    Returns
    -------
    ndarray, shape (n_steps + 1, nx)
        The states at t = 0, dt, ..., n dt (no failure checks).
    """
    X = np.empty((n_steps + 1, x0.size))
    X[0] = x = np.array(x0, dtype=float)
    for k in range(n_steps):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X[k + 1] = x
    return X
