"""Run a closed loop: :func:`simulate` takes a scenario and a controller and returns a result."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..control.config import ControllerConfig
from ..control.plugin import ControllerPlugin
from ..errors import InputError
from ..metrics import indices_from_accumulators, margins_from_accumulators
from ..scenarios.scenario import Scenario
from . import kernel
from .layout import AUX_NAMES
from .result import Failure, SimulationResult, Status, channel_name
from .setup import ClosedLoop, build

__all__ = ["simulate", "simulate_closed_loop"]

_UNITS = {"V": ("ft/s", 1.0), "h": ("ft", 1.0), "gamma": ("deg", 180 / math.pi), "alpha": ("deg", 180 / math.pi),
          "Q": ("deg/s", 180 / math.pi)}  # fmt: skip
_fresh = False


def _kernel_ready(cl: ClosedLoop) -> None:
    """Check the on-disk cache, then compile or load the kernel with a one-step flight into scratch buffers,
    so that ``wall_time_s`` measures the flight alone."""
    global _fresh
    if _fresh:
        return
    kernel.ensure_fresh_cache()
    nx = cl.layout.size
    kernel.integrate(
        cl.x0, 0.0, cl.scenario.simulation.dt_s, 1, 1, cl.stop_on_violation, cl.P, cl.A, cl.RV, cl.RH, cl.CP, cl.CI,
        cl.RULES, cl.KL, cl.BOX, cl.ENV, np.empty(4), np.empty((4, nx)), np.empty((4, len(AUX_NAMES))),
        np.zeros(kernel.N_ACC), np.zeros(6, dtype=np.int64), *kernel.workspace(nx, cl.controller.n_rules),
    )  # fmt: skip
    _fresh = True


def simulate(
    scenario: Scenario | str | Path,
    controller: ControllerConfig | ControllerPlugin | str | Path,
    *,
    dt: float | None = None,
    horizon: float | None = None,
    record_every: int | None = None,
) -> SimulationResult:
    """Simulate ``controller`` on ``scenario`` with the compiled fixed-step RK4 kernel.

    Parameters
    ----------
    scenario : Scenario, registered id or TOML path
        The flight (everything but the controller).
    controller : ControllerConfig, ControllerPlugin, preset name, TOML path, or ``module:Class``
        The controller.
    dt, horizon, record_every : optional
        Override the scenario's integration settings: step [s], horizon [s], record every k-th step.

    Returns
    -------
    SimulationResult
        Always returned, also when the run fails (its ``status`` and ``failure`` say how).

    Raises
    ------
    InputError
        Invalid scenario, controller or settings (not a failed flight).
    """
    from ..scenarios.registry import resolve_scenario

    sc = resolve_scenario(scenario)
    changes: dict[str, Any] = {}
    if dt is not None:
        changes["dt_s"] = dt
    if horizon is not None:
        changes["horizon_s"] = horizon
    if record_every is not None:
        changes["record_every"] = record_every
    if changes:
        sc = sc.with_simulation(**changes)
    from ..control.presets import resolve_controller

    ctrl = resolve_controller(controller)
    if isinstance(ctrl, ControllerPlugin):
        from .plugin_sim import simulate_plugin

        return simulate_plugin(sc, ctrl)
    return simulate_closed_loop(build(sc, ctrl))


def simulate_closed_loop(cl: ClosedLoop) -> SimulationResult:
    """Simulate an already built :class:`~hfvlab.sim.setup.ClosedLoop`.

    Parameters
    ----------
    cl : ClosedLoop
        From :func:`hfvlab.sim.setup.build`.

    Returns
    -------
    SimulationResult
        Records every ``record_every`` steps, metrics over the flown time and the run's metadata.

    Raises
    ------
    InputError
        The horizon is shorter than one step.
    """
    _kernel_ready(cl)
    sim = cl.scenario.simulation
    n_steps = sim.n_steps
    if n_steps < 1:
        raise InputError(f"simulation: horizon_s = {sim.horizon_s} is shorter than one step dt_s = {sim.dt_s}")
    every = sim.record_every
    n_rec = n_steps // every + 3
    rec_t = np.empty(n_rec)
    rec_x = np.empty((n_rec, cl.layout.size))
    rec_aux = np.empty((n_rec, len(AUX_NAMES)))
    acc = np.zeros(kernel.N_ACC)
    events = np.zeros(6, dtype=np.int64)
    wall = time.perf_counter()
    kernel.integrate(
        cl.x0, 0.0, sim.dt_s, n_steps, every, cl.stop_on_violation, cl.P, cl.A, cl.RV, cl.RH, cl.CP, cl.CI, cl.RULES,
        cl.KL, cl.BOX, cl.ENV, rec_t, rec_x, rec_aux, acc, events,
        *kernel.workspace(cl.layout.size, cl.controller.n_rules),
    )  # fmt: skip
    wall = time.perf_counter() - wall
    status = Status(int(events[0]))
    nrec = int(events[5])
    failure, violation = failures_from_events(events, sim.dt_s, rec_t, rec_x, cl.layout, cl.BOX, cl.ENV,
                                              cl.config.omega_max)  # fmt: skip
    meta = {
        "scenario_id": cl.scenario.id,
        "scenario": cl.scenario.to_mapping(),
        "parameter_set": cl.scenario.params,
        "plant_model": cl.scenario.model,
        "uncertainty": dict(cl.plant.params.uncertainty),
        "controller": cl.config.to_mapping(),
        "controller_name": cl.config.name,
        "package_version": __version__,
        "dt_s": sim.dt_s,
        "horizon_s": sim.horizon_s,
        "wall_time_s": wall,
        "initial_trim": cl.trim.as_dict(),
        "nominal_signs": cl.controller.signs.tolist(),
    }
    return SimulationResult(
        t=rec_t[:nrec].copy(),
        states=rec_x[:nrec].copy(),
        signals=rec_aux[:nrec].copy(),
        layout=cl.layout,
        status=status,
        failure=failure,
        first_violation=violation,
        metrics=indices_from_accumulators(acc, 0.0),
        margins=margins_from_accumulators(acc),
        meta=meta,
    )


def describe_failure(status: Status, t: float, code: int, layout: Any, BOX: np.ndarray, ENV: np.ndarray,
                     omega_max: float, last: tuple[float, np.ndarray] | None) -> Failure:  # fmt: skip
    """A :class:`Failure` with channel, time, bound and the value reached (last finite record).

    Parameters
    ----------
    status : Status
        How the run ended (or CONSTRAINT_VIOLATED for a first violation the run flew past).
    t : float
        Time of the event [s].
    code : int
        Kernel channel code (see :func:`hfvlab.sim.result.channel_name`).
    layout : StateLayout or PluginLayout
        Names the state elements.
    BOX, ENV : ndarray, shape (5, 2)
        Constraint box and divergence envelope [ft/s, ft, rad, rad, rad/s].
    omega_max : float
        The Nussbaum range quoted in the message.
    last : (t_s, x), optional
        Time [s] and closed-loop state of the last finite record; None omits the value from the message.

    Returns
    -------
    Failure
        The message quotes bounds and values in ft/s, ft, deg, deg, deg/s.
    """
    name = channel_name(code, layout)
    x_last = last[1] if last is not None else None
    at = f" at t = {last[0]:.4f} s" if last is not None and abs(last[0] - t) > 1e-12 else ""
    if status == Status.CONSTRAINT_VIOLATED:
        unit, k = _UNITS[name]
        lo, hi = BOX[code] * k
        value = f" (value {x_last[code] * k:.5g} {unit}{at})" if x_last is not None else ""
        verb = "left" if x_last is not None else "first left (the run flew on)"
        msg = f"{name} {verb} its constraint box ({lo:.5g}, {hi:.5g}) {unit} at t = {t:.4f} s{value}"
    elif status == Status.DIVERGED:
        unit, k = _UNITS[name]
        lo, hi = ENV[code] * k
        value = f" (value {x_last[code] * k:.5g} {unit}{at})" if x_last is not None else ""
        msg = f"diverged: {name} left the envelope ({lo:.5g}, {hi:.5g}) {unit} at t = {t:.4f} s{value}"
    elif status == Status.NUSSBAUM_OVERFLOW:
        value = f" ({x_last[layout.slice('ctrl.omega')][code - 10]:.4g})" if x_last is not None else ""
        msg = f"Nussbaum argument {name}{value} left the safe range |omega| < {omega_max:g} at t = {t:.4f} s"
    else:
        msg = f"state {name} became non-finite at t = {t:.4f} s"
    return Failure(time_s=float(t), channel=name, message=msg)


def failures_from_events(events: np.ndarray, dt: float, rec_t: np.ndarray, rec_x: np.ndarray, layout: Any,
                         BOX: np.ndarray, ENV: np.ndarray, omega_max: float) -> tuple[Failure | None, Failure | None]:  # fmt: skip
    """(failure, first violation) from the kernel's event vector.

    Parameters
    ----------
    events : ndarray of int64, shape (6,)
        The kernel's event vector (see :func:`hfvlab.sim.kernel.integrate`).
    dt : float
        Step [s] (event steps are converted to times).
    rec_t : ndarray, shape (>= nrec,)
        Recording times [s].
    rec_x : ndarray, shape (>= nrec, nx)
        Recorded states.
    layout : StateLayout or PluginLayout
        Names the state elements.
    BOX, ENV : ndarray, shape (5, 2)
        Constraint box and divergence envelope [ft/s, ft, rad, rad, rad/s].
    omega_max : float
        The Nussbaum range quoted in messages.

    Returns
    -------
    failure : Failure or None
        What ended the run (or the first violation when the run flew on past it); None for OK.
    violation : Failure or None
        The first constraint violation, if any.
    """
    status = Status(int(events[0]))
    nrec = int(events[5])
    failure = violation = None
    if events[3] >= 0:  # the run flew on past a constraint violation
        violation = describe_failure(Status.CONSTRAINT_VIOLATED, int(events[3]) * dt, int(events[4]), layout, BOX,
                                     ENV, omega_max, None)  # fmt: skip
    if events[1] >= 0:
        # the state reached at the failure; if it is not finite, the last finite record
        finite = [i for i in range(nrec - 1, -1, -1) if np.all(np.isfinite(rec_x[i, :5]))]
        last = (float(rec_t[finite[0]]), rec_x[finite[0]]) if finite else None
        failure = describe_failure(status, int(events[1]) * dt, int(events[2]), layout, BOX, ENV, omega_max, last)
        if status == Status.CONSTRAINT_VIOLATED:
            violation = failure
    elif status != Status.OK:
        failure = violation
    return failure, violation
