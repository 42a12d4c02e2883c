"""Feasibility of a scenario for a perfect tracker (plant inversion along the references).

Before any controller is blamed, ask what a perfect tracker would need. Along the references
V = V_r(t), h = h_r(t) of a scenario, with its coefficient uncertainty and disturbances applied:

- gamma from h' = V sin(gamma) + d_h:          gamma = asin((h_r' - d_h)/V_r);
- gamma' by differentiating that analytically (needs h_r'' and d_h');
- alpha, Phi, de and static modal deflections from V' = V_r' - d_V, gamma' as above and
  Q' = (alpha' + gamma')', solved by Newton's method (:func:`hfvlab.plant.trim.solve_inputs`);
  alpha' is unknown until alpha(t) is, so the solve runs twice: first with Q' = 0 (quasi-static),
  then with Q' from the first pass, differentiated on the time grid;
- Q = alpha' + gamma'.

Each needed signal is compared with its box (D9) or actuator limit (D10): peak, time spent outside.
A scenario that a perfect tracker cannot fly is flagged before anyone blames a controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .plant import load_parameters
from .plant.trim import TrimError, solve_inputs
from .reference import step_response
from .scenarios.registry import resolve_scenario
from .scenarios.scenario import Scenario
from .sim.setup import plant_for

__all__ = ["FeasibilityReport", "check_feasibility"]

MAX_GRID_POINTS = 1_000_000
"""Most points of a feasibility grid (each is one Newton solve of the plant inversion)."""

_SIGNALS = ("alpha_deg", "gamma_deg", "Q_deg_s", "Phi", "de_deg")


@dataclass
class FeasibilityReport:
    """What a perfect tracker needs along a scenario's references, against the boxes and limits.

    Attributes
    ----------
    scenario_id, parameter_set : str
        The scenario and its parameter set.
    uncertainty : dict of str to float
        The coefficient scalings Delta_i of the flown plant (empty without uncertainty).
    t : ndarray, shape (T,)
        Time grid [s].
    needed : dict of str to ndarray, shape (T,)
        ``alpha_deg``, ``gamma_deg``, ``Q_deg_s``, ``Phi``, ``de_deg`` along the grid (NaN where unsolved).
    limits : dict of str to (lo, hi)
        The constraint box (alpha, gamma, Q) and actuator limits (Phi, de).
    alpha_trim_start_deg : float
        Angle of attack the flown (perturbed) plant needs merely to trim at the start of the references.
    solved_until_s : float
        Last time at which the inversion converged (the horizon when it converged everywhere).
    notes : list of str
        Remarks (where the inversion stopped, static modes).
    """

    scenario_id: str
    parameter_set: str
    uncertainty: dict[str, float]
    t: np.ndarray
    needed: dict[str, np.ndarray]
    limits: dict[str, tuple[float, float]]
    alpha_trim_start_deg: float
    solved_until_s: float
    notes: list[str] = field(default_factory=list)

    def peak(self, name: str) -> tuple[float, float]:
        """(min, max) of a needed signal.

        Parameters
        ----------
        name : {"alpha_deg", "gamma_deg", "Q_deg_s", "Phi", "de_deg"}
            The signal.

        Returns
        -------
        (float, float)
            Smallest and largest value over the grid, ignoring unsolved (NaN) points, in the signal's unit.
        """
        y = self.needed[name]
        return float(np.nanmin(y)), float(np.nanmax(y))

    def time_outside(self, name: str) -> float:
        """Seconds the needed signal spends outside its box or limit (closed limits for actuators).

        Parameters
        ----------
        name : {"alpha_deg", "gamma_deg", "Q_deg_s", "Phi", "de_deg"}
            The signal.

        Returns
        -------
        float
            Time outside [s] (sum of the grid spacings of the points outside; NaN points count as inside).
        """
        lo, hi = self.limits[name]
        y = self.needed[name]
        outside = (y <= lo) | (y >= hi) if name in ("alpha_deg", "gamma_deg", "Q_deg_s") else (y < lo) | (y > hi)
        dt = np.diff(self.t, append=self.t[-1])
        return float(np.sum(dt[outside]))

    @property
    def feasible(self) -> bool:
        """True when every needed signal stays inside its box or limit and the inversion converged."""
        return self.solved_until_s >= self.t[-1] - 1e-9 and all(self.time_outside(n) == 0 for n in _SIGNALS)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary.

        Returns
        -------
        dict
            ``scenario_id``, ``parameter_set``, ``uncertainty_applied``, ``feasible``,
            ``alpha_trim_start_deg``, ``solved_until_s``, ``notes`` and per signal ``min``, ``max``,
            ``limit``, ``time_outside_s``, ``t_of_max_s``.
        """
        out: dict[str, Any] = {
            "scenario_id": self.scenario_id,
            "parameter_set": self.parameter_set,
            "uncertainty_applied": bool(self.uncertainty),
            "feasible": self.feasible,
            "alpha_trim_start_deg": self.alpha_trim_start_deg,
            "solved_until_s": self.solved_until_s,
            "signals": {},
            "notes": self.notes,
        }
        for n in _SIGNALS:
            lo, hi = self.peak(n)
            out["signals"][n] = {
                "min": lo,
                "max": hi,
                "limit": list(self.limits[n]),
                "time_outside_s": self.time_outside(n),
                "t_of_max_s": float(self.t[int(np.nanargmax(self.needed[n]))])
                if np.any(np.isfinite(self.needed[n]))
                else math.nan,
            }
        return out

    def text(self) -> str:
        """A plain-text table of the needed signals, their limits and the verdict.

        Returns
        -------
        str
        """
        lines = [
            f"feasibility of {self.scenario_id} (set '{self.parameter_set}', "
            f"{'with' if self.uncertainty else 'without'} coefficient uncertainty) for a perfect tracker:",
            f"  alpha needed to trim at the start: {self.alpha_trim_start_deg:.4f} deg",
            f"  {'signal':10s} {'min':>10s} {'max':>10s} {'limit':>20s} {'outside [s]':>12s}",
        ]
        for n in _SIGNALS:
            lo, hi = self.peak(n)
            llo, lhi = self.limits[n]
            lines.append(f"  {n:10s} {lo:10.4f} {hi:10.4f} {f'({llo:g}, {lhi:g})':>20s} {self.time_outside(n):12.2f}")
        lines += [f"  note: {s}" for s in self.notes]
        lines.append(f"  verdict: {'FEASIBLE' if self.feasible else 'INFEASIBLE for a perfect tracker'}")
        return "\n".join(lines)


def _disturbance(sc: Scenario, t: np.ndarray) -> tuple[np.ndarray, ...]:
    d = sc.disturbance
    on = (t > d.t_start_s) if d.enabled else np.zeros_like(t, dtype=bool)
    s, c = np.sin(d.omega_rad_s * t), np.cos(d.omega_rad_s * t)
    return (
        np.where(on, d.a_V_ft_s2 * s, 0.0),
        np.where(on, d.a_h_ft_s * s, 0.0),
        np.where(on, d.a_h_ft_s * d.omega_rad_s * c, 0.0),
    )


def check_feasibility(scenario: Scenario | str | Path, grid_dt: float = 0.1, compiled: bool = True) -> FeasibilityReport:
    """Invert the scenario's plant along its references and compare with its boxes and limits.

    Parameters
    ----------
    scenario : Scenario, registered id or TOML path
        The scenario (its uncertainty, disturbances, references, boxes, limits and horizon are used).
    grid_dt : float
        Time grid spacing [s] (0 < grid_dt <= 10).
    compiled : bool
        Run the compiled Newton loop of :func:`hfvlab.plant.trim.solve_inputs` (default), or the same source by
        the interpreter (the same report to the last bit, about 7.5x slower).

    Returns
    -------
    FeasibilityReport
        The needed alpha, gamma, Q [deg, deg, deg/s], Phi and de [deg] on the grid 0..horizon.

    Raises
    ------
    InputError
        An invalid ``grid_dt`` or scenario, or a reference climbing faster than V.
    """
    if not (isinstance(grid_dt, int | float) and 0 < grid_dt <= 10):
        raise InputError(f"feasibility.grid_dt = {grid_dt!r} is out of range: accepted (0, 10] s")
    sc = resolve_scenario(scenario)
    T = sc.simulation.horizon_s
    if T / grid_dt > MAX_GRID_POINTS:  # checked before allocating: one plant inversion per point
        raise InputError(f"feasibility.grid_dt = {grid_dt:g} s over the {T:g} s horizon is {T / grid_dt:.3g} points; "
                         f"accepted at most {MAX_GRID_POINTS:,}: grid_dt >= {T / MAX_GRID_POINTS:.3g} s")  # fmt: skip
    params = load_parameters(sc.params)
    plant = plant_for(sc, params)
    p = plant.pack()
    t = np.arange(0.0, T + 0.5 * grid_dt, grid_dt)
    if t[-1] < T - 1e-9 * T:  # the horizon's end is a point of the grid, and a horizon shorter than grid_dt has two
        t = np.append(t, T)
    rv = step_response(sc.references.V, t)
    rh = step_response(sc.references.h, t)
    V, Vd = rv[0], rv[1]
    h, hd, hdd = rh[0], rh[1], rh[2]
    dV, dh, dhd = _disturbance(sc, t)
    s_g = (hd - dh) / V
    if np.any(np.abs(s_g) >= 1):
        raise InputError("feasibility: the altitude reference needs |h'| > V; no flight-path angle achieves it")
    gamma = np.arcsin(s_g)
    gamma_dot = ((hdd - dhd) * V - (hd - dh) * Vd) / (V * V * np.cos(gamma))
    n = params.n_modes
    alpha = np.full(t.size, np.nan)
    Phi = np.full(t.size, np.nan)
    de = np.full(t.size, np.nan)
    Qdot = np.zeros(t.size)
    notes: list[str] = []
    solved_until = -1.0
    for sweep in range(2):
        guess = None
        solved_until = -1.0
        alpha[:] = de[:] = Phi[:] = np.nan  # a sweep that stops early leaves no stale values
        for k in range(t.size):
            try:
                r = solve_inputs(p, V[k], h[k], gamma[k], V_dot=Vd[k] - dV[k], gamma_dot=gamma_dot[k], Q_dot=Qdot[k],
                                 guess=guess, compiled=compiled)  # fmt: skip
            except TrimError:
                if sweep == 1:
                    notes.append(f"the inversion has no solution from t = {t[k]:.2f} s on")
                break
            alpha[k], de[k], Phi[k] = r.alpha_rad, r.de_rad, r.Phi
            guess = (r.alpha_rad, r.de_rad, r.Phi)
            solved_until = float(t[k])
        if sweep == 0:
            Q = np.gradient(alpha, t) + gamma_dot
            Qdot = np.nan_to_num(np.gradient(Q, t))
    Q = np.gradient(alpha, t) + gamma_dot
    try:
        r0 = solve_inputs(p, V[0], h[0], 0.0, compiled=compiled)
        alpha0 = math.degrees(r0.alpha_rad)
    except TrimError:
        alpha0 = math.nan
        notes.append("the flown plant has no trim at the start of the references")
    c = sc.constraints
    limits = {
        "alpha_deg": c.alpha_deg,
        "gamma_deg": c.gamma_deg,
        "Q_deg_s": c.Q_deg_s,
        "Phi": sc.actuators.Phi,
        "de_deg": sc.actuators.de_deg,
    }
    if n:
        notes.append(f"{n} flexible modes at their static deflections")
    return FeasibilityReport(
        scenario_id=sc.id,
        parameter_set=sc.params,
        uncertainty=dict(plant.params.uncertainty),
        t=t,
        needed={
            "alpha_deg": np.degrees(alpha),
            "gamma_deg": np.degrees(gamma),
            "Q_deg_s": np.degrees(Q),
            "Phi": Phi,
            "de_deg": np.degrees(de),
        },
        limits=limits,
        alpha_trim_start_deg=alpha0,
        solved_until_s=solved_until,
        notes=notes,
    )
