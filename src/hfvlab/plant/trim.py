"""Trim and plant inversion.

:func:`trim` finds, at a given speed and altitude with gamma = 0 and Q = 0, the angle of attack,
elevator, fuel equivalence ratio and static modal deflections that make every state derivative
zero. :func:`solve_inputs` is the same solve with prescribed V', gamma' and Q' (used by the
feasibility check to invert the plant along a reference). Both use Newton's method on the analytic
Jacobian of :func:`hfvlab.plant.dynamics.jacobian` (design model: central differences).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import InputError
from .dynamics import derivatives, jacobian
from .flat import MODEL_FULL, PP, X_MODES, X, n_states, pack_parameters
from .parameters import ParameterError, PlantParameters
from .perturbations import Actuators

__all__ = ["TrimError", "TrimResult", "trim", "trim_flat", "solve_inputs", "V_MAX_FT_S", "H_MIN_FT", "H_MAX_FT"]

# Flight conditions the longitudinal model and its exponential atmosphere are meant for.
V_MAX_FT_S = 30000.0
H_MIN_FT = -10000.0
H_MAX_FT = 300000.0


class TrimError(InputError):
    """No trim (or inversion) exists at the requested condition inside the actuator limits."""


@dataclass(frozen=True)
class TrimResult:
    """A trimmed (or inverted) flight condition.

    Attributes
    ----------
    V_ft_s, h_ft, gamma_rad : float
        The flight condition.
    alpha_rad, de_rad, Phi : float
        Angle of attack, elevator and fuel equivalence ratio.
    eta : tuple of float
        Static modal deflections (eta_i' = 0).
    residual : float
        max |x'| over the constrained derivatives at the solution.
    iterations : int
        Newton iterations used.
    """

    V_ft_s: float
    h_ft: float
    gamma_rad: float
    alpha_rad: float
    de_rad: float
    Phi: float
    eta: tuple[float, ...]
    residual: float
    iterations: int

    @property
    def alpha_deg(self) -> float:
        """Angle of attack [deg]."""
        return math.degrees(self.alpha_rad)

    @property
    def de_deg(self) -> float:
        """Elevator deflection [deg]."""
        return math.degrees(self.de_rad)

    @property
    def x(self) -> np.ndarray:
        """Plant state at the condition (Q = 0, modal rates 0)."""
        x = np.zeros(n_states(len(self.eta)))
        x[X.V], x[X.h], x[X.gamma], x[X.alpha], x[X.Q] = self.V_ft_s, self.h_ft, self.gamma_rad, self.alpha_rad, 0.0
        for i, e in enumerate(self.eta):
            x[X_MODES + 2 * i] = e
        return x

    @property
    def u(self) -> np.ndarray:
        """Applied inputs [Phi, de (rad)]."""
        return np.array([self.Phi, self.de_rad])

    def as_dict(self) -> dict[str, object]:
        """JSON-ready summary (keys ``alpha_deg``, ``de_deg``, ``Phi``, ``eta``, ``residual`` ...).

        Returns
        -------
        dict
            ``V_ft_s``, ``h_ft``, ``gamma_deg``, ``alpha_deg``, ``de_deg``, ``Phi``, ``eta`` (list),
            ``residual``, ``iterations``.
        """
        return {
            "V_ft_s": self.V_ft_s,
            "h_ft": self.h_ft,
            "gamma_deg": math.degrees(self.gamma_rad),
            "alpha_deg": self.alpha_deg,
            "de_deg": self.de_deg,
            "Phi": self.Phi,
            "eta": list(self.eta),
            "residual": self.residual,
            "iterations": self.iterations,
        }


def solve_inputs(
    p: np.ndarray,
    V_ft_s: float,
    h_ft: float,
    gamma_rad: float = 0.0,
    *,
    Q_rad_s: float = 0.0,
    V_dot: float = 0.0,
    gamma_dot: float = 0.0,
    Q_dot: float = 0.0,
    guess: tuple[float, float, float] | None = None,
    tol: float = 1e-12,
    max_iter: int = 60,
    compiled: bool = True,
) -> TrimResult:
    """Solve for (alpha, de, Phi, eta) giving the prescribed V', gamma', Q' with static modes.

    Parameters
    ----------
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector (disturbances are ignored: the solve is at t = 0 of an undisturbed plant).
    V_ft_s, h_ft, gamma_rad, Q_rad_s : float
        The flight condition [ft/s, ft, rad, rad/s].
    V_dot, gamma_dot, Q_dot : float
        Prescribed derivatives [ft/s^2, rad/s, rad/s^2]; all zero for a trim.
    guess : (alpha_rad, de_rad, Phi), optional
        First Newton start; the starts (2 deg, 10 deg, 0.3), (4 deg, 0, 0.6) and (0, -5 deg, 0.1)
        follow.
    tol : float
        Convergence threshold on the scaled residual (V' in ft/s^2, gamma' / 1e-4, Q' / 1e-3, modal
        accelerations).
    max_iter : int
        Newton iterations per start.
    compiled : bool
        Run the compiled Newton loop (:func:`_newton`) or the same source by the interpreter (the readable
        reference; the model it calls is compiled either way).

    Returns
    -------
    TrimResult
        alpha, de, Phi and the static modal deflections (modal rates zero); ``residual`` is the largest
        |x' - target| over V', gamma', Q' and the modal accelerations. Actuator limits are not checked.

    Raises
    ------
    TrimError
        Newton does not converge (from several starts) or the angle of attack leaves +-30 deg.
    """
    n = int(p[PP.nmodes])
    x = np.zeros(n_states(n))
    x[X.V], x[X.h], x[X.gamma], x[X.Q] = V_ft_s, h_ft, gamma_rad, Q_rad_s
    rows = np.array([X.V, X.gamma, X.Q] + [X_MODES + 2 * i + 1 for i in range(n)], dtype=np.int64)
    target = np.zeros(len(rows))
    target[0], target[1], target[2] = V_dot, gamma_dot, Q_dot
    # Residual scales: V' in ft/s^2, gamma' in rad/s, Q' in rad/s^2, modal accelerations.
    scale = np.array([1.0, 1e-4, 1e-3] + [1.0] * n)
    starts = [guess] if guess is not None else []
    starts += [
        (math.radians(2.0), math.radians(10.0), 0.3),
        (math.radians(4.0), 0.0, 0.6),
        (0.0, math.radians(-5.0), 0.1),
    ]
    newton = _newton if compiled else _newton.py_func
    try:
        z, res, it, last = newton(p, x, rows, target, scale, np.array(starts, dtype=float), tol, max_iter)
    except ArithmeticError as exc:  # compiled code raises where NumPy gives inf (e.g. V near 0 divides by zero)
        raise TrimError(f"no solution at V = {V_ft_s:g} ft/s, h = {h_ft:g} ft, gamma = {math.degrees(gamma_rad):g} deg "
                        f"(the model is undefined there: {exc})") from None  # fmt: skip
    if it > 0:
        return TrimResult(V_ft_s, h_ft, gamma_rad, float(z[0]), float(z[1]), float(z[2]),
                          tuple(float(e) for e in z[3:]), res, it)  # fmt: skip
    raise TrimError(
        f"no solution at V = {V_ft_s:g} ft/s, h = {h_ft:g} ft, gamma = {math.degrees(gamma_rad):g} deg "
        f"(Newton did not converge; last scaled residual {last:.3g})"
    )


@njit(cache=True)
def _newton(p: np.ndarray, x: np.ndarray, rows: np.ndarray, target: np.ndarray, scale: np.ndarray,
            starts: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, float, int, float]:  # fmt: skip
    """Damped Newton on z = (alpha, de, Phi, eta) for the rows ``rows`` of the state derivative equal to ``target``
    (scaled by ``scale``), from each start in turn (the loop of :func:`solve_inputs`, compiled once).

    Returns (z, max |x' - target|, iterations, last scaled residual); iterations 0 when no start converged.
    """
    n = int(p[PP.nmodes])
    u = np.zeros(2)
    last = math.inf
    for s in range(starts.shape[0]):
        z = np.zeros(3 + n)
        z[0], z[1], z[2] = starts[s, 0], starts[s, 1], starts[s, 2]
        for it in range(1, max_iter + 1):
            _set(x, u, z, n)
            r = derivatives(0.0, x, u, p)[rows] - target
            err = np.max(np.abs(r / scale))
            if err < tol:
                return z, float(np.max(np.abs(r))), it, err
            A, B = _jac_core(x, u, p)
            J = np.empty((rows.size, 3 + n))
            J[:, 0] = A[rows, X.alpha]
            J[:, 1] = B[rows, 1]
            J[:, 2] = B[rows, 0]
            for i in range(n):
                J[:, 3 + i] = A[rows, X_MODES + 2 * i]
            if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
                last = err
                break  # what a NaN step ends in: a non-finite z
            try:
                step = np.linalg.solve(J, -r)
            except Exception:  # noqa: BLE001 - a singular Jacobian (LinAlgError; compiled, a plain error)
                break
            # Damped Newton: halve the step until the scaled residual decreases.
            lam = 1.0
            zn = z + step
            for _ in range(30):
                zn = z + lam * step
                _set(x, u, zn, n)
                rn = derivatives(0.0, x, u, p)[rows] - target
                if np.max(np.abs(rn / scale)) < err or lam < 1e-6:
                    break
                lam *= 0.5
            z = zn
            last = err
            if not np.all(np.isfinite(z)) or abs(z[0]) > math.radians(30.0):
                break
    return np.zeros(3 + n), math.nan, 0, last


@njit(cache=True)
def _set(x: np.ndarray, u: np.ndarray, z: np.ndarray, n: int) -> None:
    x[X.alpha] = z[0]
    u[0], u[1] = z[2], z[1]
    for i in range(n):
        x[X_MODES + 2 * i] = z[3 + i]


@njit(cache=True)
def _jac_core(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) at t = 0: the analytic Jacobian of the full model, central differences of the design model."""
    if p[PP.model] == MODEL_FULL:
        return jacobian(x, u, p)
    nx = x.shape[0]
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 2))
    for j in range(nx):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        A[:, j] = (derivatives(0.0, xp, u, p) - derivatives(0.0, xm, u, p)) / (2 * h)
    for j in range(2):
        h = 1e-7
        up, um = u.copy(), u.copy()
        up[j] += h
        um[j] -= h
        B[:, j] = (derivatives(0.0, x, up, p) - derivatives(0.0, x, um, p)) / (2 * h)
    return A, B


def check_trim_point(V_ft_s: float, h_ft: float) -> None:
    """Refuse a trim point outside the model's range, before anything is compiled or solved.

    Parameters
    ----------
    V_ft_s : float
        Speed [ft/s], accepted in (0, 30000].
    h_ft : float
        Altitude [ft], accepted in (-10000, 300000].

    Raises
    ------
    ParameterError
        One line naming the field and the accepted range.
    """
    for name, v, lo, hi, unit in (("V", V_ft_s, 0.0, V_MAX_FT_S, "ft/s"), ("h", h_ft, H_MIN_FT, H_MAX_FT, "ft")):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not lo < v <= hi:
            raise ParameterError(f"trim.{name} = {v!r} is out of range: accepted ({lo:g}, {hi:g}] {unit}")


def trim_flat(p: np.ndarray, V_ft_s: float, h_ft: float, actuators: Actuators | None = None) -> TrimResult:
    """Trim a flat plant vector at (V, h), gamma = 0, and check the actuator limits (D10).

    Parameters
    ----------
    p : ndarray, shape (45 + n (11 + n),)
        Flat plant vector of :func:`hfvlab.plant.flat.pack_parameters`.
    V_ft_s : float
        Speed [ft/s], in (0, 30000].
    h_ft : float
        Altitude [ft], in (-10000, 300000].
    actuators : Actuators, optional
        Limits the trim must respect (default: the paper's, D10).

    Returns
    -------
    TrimResult
        As :func:`solve_inputs` with V' = gamma' = Q' = 0.

    Raises
    ------
    ParameterError
        V or h out of range.
    TrimError
        No trim exists, or it needs an input outside the actuator limits.
    """
    check_trim_point(V_ft_s, h_ft)
    res = solve_inputs(p, float(V_ft_s), float(h_ft))
    act = actuators if actuators is not None else Actuators()
    problems = []
    if not act.Phi_min <= res.Phi <= act.Phi_max:
        problems.append(f"Phi = {res.Phi:.4g} outside [{act.Phi_min:g}, {act.Phi_max:g}]")
    if not act.de_min_rad <= res.de_rad <= act.de_max_rad:
        problems.append(
            f"de = {res.de_deg:.4g} deg outside "
            f"[{math.degrees(act.de_min_rad):g}, {math.degrees(act.de_max_rad):g}] deg"
        )
    if problems:
        raise TrimError(
            f"no trim inside the actuator limits at V = {V_ft_s:g} ft/s, h = {h_ft:g} ft: " + "; ".join(problems)
        )
    return res


def trim(params: PlantParameters, V_ft_s: float, h_ft: float, actuators: Actuators | None = None) -> TrimResult:
    """Trim the full model at speed ``V_ft_s`` and altitude ``h_ft`` with gamma = 0 and Q = 0.

    Parameters
    ----------
    params : PlantParameters
        The parameter set (flown as the full model, without disturbances).
    V_ft_s : float
        Speed [ft/s], in (0, 30000].
    h_ft : float
        Altitude [ft], in (-10000, 300000].
    actuators : Actuators, optional
        Limits the trim must respect (default: the paper's, D10).

    Returns
    -------
    TrimResult
        alpha, de, Phi and static modal deflections; ``residual`` is max |x'| over all states.

    Raises
    ------
    ParameterError
        V or h out of range.
    TrimError
        No trim exists, or it needs an input outside the actuator limits.

    Examples
    --------
    >>> from hfvlab.plant import load_parameters, trim
    >>> round(trim(load_parameters("rigid"), 7700.0, 88000.0).alpha_deg, 2)
    2.02
    """
    p = pack_parameters(params)
    res = trim_flat(p, V_ft_s, h_ft, actuators)
    full = derivatives.py_func(0.0, res.x, res.u, p)
    return TrimResult(
        res.V_ft_s,
        res.h_ft,
        res.gamma_rad,
        res.alpha_rad,
        res.de_rad,
        res.Phi,
        res.eta,
        float(np.max(np.abs(full))),
        res.iterations,
    )
