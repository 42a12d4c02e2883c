"""Run a closed loop: :func:`simulate` takes a scenario and a controller and returns a result.

One path for every controller: :func:`hfvlab.sim.setup.build` resolves the closed loop,
:func:`run` integrates it with :func:`hfvlab.sim.integrate.integrate` (compiled, or the same source
interpreted) and :func:`result_from_run` turns what the loop reported into a
:class:`~hfvlab.sim.result.SimulationResult`.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..control.config import ControllerConfig
from ..control.plugin import ControllerPlugin
from ..errors import InputError
from ..metrics import indices_from_accumulators, margins_from_accumulators
from ..scenarios.scenario import Scenario, SimulationSettings
from .bundles import Flight, recording
from .closed_loop import plugin_runner, run_family
from .integrate import EVENTS, METHODS, OPTIONS, integrate, record_capacity, workspace
from .layout import SIGNALS_SIZE
from .result import Failure, SimulationResult, Status, channel_name
from .setup import ClosedLoop, build

__all__ = ["simulate", "prepare", "simulate_closed_loop", "run", "AUTO", "integration_options", "ensure_compiled"]

AUTO: dict[str, Any] = {"method": "dopri5", "tolerance": 1e-9}
"""What ``method = "auto"`` means: the accuracy-controlled default, chosen by ``benchmarks/work_precision.py``
(docs/simulation.md, "Steps sized by accuracy": the fastest setting within 2e-4 on every Table I index whose
tolerance ten times looser still meets 0.1 %)."""
_DEFAULT_TOLERANCE = {"dopri5": 1e-8, "bs3": 1e-8, "rosw": 1e-5}
JAC_EVERY = 20
"""ROSW: accepted steps between refreshes of the implicit states' Jacobian columns (a W-method keeps its order
with a stale matrix; rejected steps and jumps refresh it)."""
JAC_DELTA = 1e-10
"""ROSW: relative perturbation of the finite-difference columns. The velocity loop's robust term is linear only
inside a boundary layer of width sigma / Psi (sigma at its 1e-5 floor), about 1e-6 ft/s wide: a perturbation
of the usual sqrt(eps) |V| ~ 1e-4 ft/s crosses it and misses the -5 000 1/s mode the method must be implicit in."""
MAX_STEP_RATE = 5e3
"""An accuracy-controlled run at tolerance 1e-8 or looser that sustains more steps per simulated second (over the
last ~5 s) is given up (STEP_SIZE): a closed loop that stiff (a saturated actuator chattering under a very high
gain) is not worth integrating to the tolerance. Tighter tolerances get a budget larger by (1e-8/tol)^(1/order)."""

_UNITS = {"V": ("ft/s", 1.0), "h": ("ft", 1.0), "gamma": ("deg", 180 / math.pi), "alpha": ("deg", 180 / math.pi),
          "Q": ("deg/s", 180 / math.pi)}  # fmt: skip
_fresh = False
_plugin_runners: dict[Any, Any] = {}


def integration_options(sim: SimulationSettings, cl: ClosedLoop) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The loop's option vector, absolute tolerances and a record of the method, for one closed loop.

    Parameters
    ----------
    sim : SimulationSettings
        Horizon, method, tolerance, recording.
    cl : ClosedLoop
        The closed loop (its layout gives the states' typical sizes; its scenario the breakpoints).

    Returns
    -------
    opts : ndarray
        :data:`hfvlab.sim.integrate.OPTIONS`.
    atol : ndarray, shape (nx,)
        Absolute tolerances in each state's unit.
    record : dict
        ``method`` (resolved), ``requested`` (as asked, e.g. ``"auto"``) and, for the accuracy-controlled
        methods, ``tolerance``, ``rtol``, ``record_dt_s``, ``event_tol_s``.
    """
    method = AUTO["method"] if sim.method == "auto" else sim.method
    tol = sim.tolerance
    if tol is None:
        tol = AUTO["tolerance"] if sim.method == "auto" else _DEFAULT_TOLERANCE.get(method, math.nan)
    sc = cl.scenario
    breaks = [math.inf, math.inf]
    if sc.faults.t_s > 0.0 and (sc.faults.Phi_reversed or sc.faults.de_reversed):
        breaks[0] = sc.faults.t_s
    if sc.disturbance.enabled:
        breaks[1] = sc.disturbance.t_start_s
    record_dt = sim.record_grid_s
    # the step never exceeds the shortest delay (the delayed values are then known) nor the noise spacing
    h_max = min(0.1, cl.hardware.max_step_s) if cl.hardware is not None else 0.1
    # the stiffness budget grows with the work a tighter tolerance implies (steps ~ tol^(-1/(q+1)))
    order = {"dopri5": 5, "bs3": 3, "rosw": 3}.get(method, 1)
    rate = MAX_STEP_RATE * max(1.0, (1e-8 / tol) ** (1.0 / order)) if method != "rk4" else math.inf
    opts = OPTIONS.pack({
        "method": METHODS[method], "t0": 0.0, "t_end": sim.horizon_s, "dt": sim.dt_s if method == "rk4" else 1e-4,
        "record_every": sim.record_every, "record_dt": record_dt, "rtol": 0.0, "h_max": h_max, "h_min": 1e-10,
        "event_tol": 1e-5, "safety": 0.9, "pi_beta": 0.04, "max_steps": 5e7, "max_step_rate": rate, "stiff_window": 5.0,
        "stop_on_violation": 1.0 if cl.stop_on_violation else 0.0, "jac_every": JAC_EVERY, "jac_delta": JAC_DELTA,
        "breaks": breaks,
    })  # fmt: skip
    atol = np.ascontiguousarray(tol * cl.layout.scales) if method != "rk4" else np.ones(cl.layout.size)
    record: dict[str, Any] = {"method": method, "requested": sim.method}
    if method == "rk4":
        record["dt_s"] = sim.dt_s
    else:
        record.update(tolerance=tol, rtol=0.0, record_dt_s=record_dt, event_tol_s=1e-5)
    return opts, atol, record


def _family_ready(model: Any, x0: np.ndarray, xmax: np.ndarray, box: np.ndarray, env: np.ndarray) -> None:
    """Discard stale machine code, then compile or load the family's loop (so ``wall_time_s`` is the flight alone)."""
    global _fresh
    if _fresh:
        return
    from . import cache

    cache.ensure_fresh(run_family)
    if not cache.is_cached(run_family):
        print("hfvlab: compiling the closed loop (once per installation and source change; about a minute on a "
              "2-core machine)", file=sys.stderr, flush=True)  # fmt: skip
    _warm_up(run_family, "rk4", model, x0, xmax, box, env)
    _fresh = True


def ensure_compiled() -> None:
    """Compile the family's loop in this process, or load it from Numba's disk cache (announced when it compiles).

    A process that fans flights out to workers on this machine calls it first, so the workers load the machine
    code instead of each compiling it.
    """
    cl = prepare("paper-v1", "pca", horizon=2e-3)
    _family_ready(cl.model, cl.x0, cl.xmax, cl.BOX, cl.ENV)


def _warm_up(entry: Any, method: str, model: Any, x0: np.ndarray, xmax: np.ndarray, box: np.ndarray,
             env: np.ndarray) -> None:  # fmt: skip
    """Compile (or load) the compiled loop ``entry`` of ``method`` with a two-step flight into scratch buffers."""
    nx = x0.size
    opts = OPTIONS.pack({"method": METHODS[method], "t0": 0.0, "t_end": 2e-3, "dt": 1e-3, "record_every": 1,
                         "record_dt": 1e-3, "rtol": 0.0, "h_max": 1e-3, "h_min": 1e-12, "event_tol": 1e-5,
                         "safety": 0.9, "pi_beta": 0.04, "max_steps": 100, "max_step_rate": 1e9,
                         "stiff_window": 1.0, "stop_on_violation": 1.0, "jac_every": 1.0, "jac_delta": 1e-10,
                         "breaks": [math.inf, math.inf]})  # fmt: skip
    rec = recording(record_capacity(opts), nx, SIGNALS_SIZE, EVENTS.size)
    with np.errstate(all="ignore"):
        flight = Flight(model, x0, opts, np.ones(nx), xmax, box, env, np.zeros(0, dtype=np.int64))
        entry(flight, rec, workspace(nx, SIGNALS_SIZE))


def simulate(
    scenario: Scenario | str | Path,
    controller: ControllerConfig | ControllerPlugin | str | Path,
    *,
    dt: float | None = None,
    horizon: float | None = None,
    record_every: int | None = None,
    method: str | None = None,
    tolerance: float | None = None,
    compiled: bool = True,
) -> SimulationResult:
    """Simulate ``controller`` on ``scenario``.

    Parameters
    ----------
    scenario : Scenario, registered id or TOML path
        The flight (everything but the controller).
    controller : ControllerConfig, ControllerPlugin, preset name, TOML path, or ``module:Class``
        The controller.
    dt, horizon, record_every, method, tolerance : optional
        Override the scenario's integration settings: RK4 step [s], horizon [s], record every k-th step,
        method (``"rk4"``, ``"dopri5"``, ``"bs3"``, ``"auto"``), tolerance of the accuracy-controlled methods.
    compiled : bool
        False runs the same closed loop and loop in the interpreter (slow; for checking and reading).

    Returns
    -------
    SimulationResult
        Always returned, also when the run fails (its ``status`` and ``failure`` say how).

    Raises
    ------
    InputError
        Invalid scenario, controller or settings (not a failed flight).
    """
    cl = prepare(scenario, controller, dt=dt, horizon=horizon, record_every=record_every, method=method,
                 tolerance=tolerance)  # fmt: skip
    return run(cl, compiled=compiled)


def prepare(
    scenario: Scenario | str | Path,
    controller: ControllerConfig | ControllerPlugin | str | Path,
    *,
    dt: float | None = None,
    horizon: float | None = None,
    record_every: int | None = None,
    method: str | None = None,
    tolerance: float | None = None,
) -> ClosedLoop:
    """The closed loop :func:`simulate` flies, built and checked but not flown (every input error raised here).

    Parameters
    ----------
    scenario, controller, dt, horizon, record_every, method, tolerance
        As :func:`simulate`.

    Returns
    -------
    ClosedLoop
        For :func:`run`.
    """
    from ..scenarios.registry import resolve_scenario

    sc = resolve_scenario(scenario)
    changes: dict[str, Any] = {}
    for key, val in (("dt_s", dt), ("horizon_s", horizon), ("record_every", record_every), ("method", method),
                     ("tolerance", tolerance)):  # fmt: skip
        if val is not None:
            changes[key] = val
    if changes:
        sc = sc.with_simulation(**changes)
    return build(sc, controller)


def simulate_closed_loop(cl: ClosedLoop, *, compiled: bool = True) -> SimulationResult:
    """Simulate an already built :class:`~hfvlab.sim.setup.ClosedLoop` (same as :func:`run`)."""
    return run(cl, compiled=compiled)


def run(cl: ClosedLoop, *, compiled: bool = True) -> SimulationResult:
    """Integrate a built closed loop and return its result.

    Parameters
    ----------
    cl : ClosedLoop
        From :func:`hfvlab.sim.setup.build`.
    compiled : bool
        Run the compiled loop (default) or the same source in the interpreter.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        The horizon is shorter than one step, or a plug-in's code raised.
    """
    sim = cl.scenario.simulation
    opts, atol, method = integration_options(sim, cl)
    if method["method"] == "rk4" and sim.n_steps < 1:
        raise InputError(f"simulation: horizon_s = {sim.horizon_s} is shorter than one step dt_s = {sim.dt_s}")
    nx = cl.layout.size
    rec = recording(record_capacity(opts), nx, SIGNALS_SIZE, EVENTS.size)
    flight = Flight(cl.model, cl.x0, opts, atol, cl.xmax, cl.BOX, cl.ENV, cl.layout.implicit)
    ws = workspace(nx, SIGNALS_SIZE)
    compiled_step = compiled and (not cl.is_plugin or cl.config.compiled)  # type: ignore[union-attr]
    try:
        if not compiled_step:
            wall = time.perf_counter()
            with np.errstate(all="ignore"):  # IEEE results, as in the compiled loop
                integrate(cl.rhs, cl.jumps, cl.history, flight, rec, ws)
        elif cl.is_plugin:
            runner = _plugin_runner(cl.config.step, method["method"])  # type: ignore[union-attr]
            if not runner.signatures:  # compile before timing
                _warm_up(runner, method["method"], cl.model, cl.x0, cl.xmax, cl.BOX, cl.ENV)
            wall = time.perf_counter()
            runner(flight, rec, ws)
        else:
            _family_ready(cl.model, cl.x0, cl.xmax, cl.BOX, cl.ENV)
            wall = time.perf_counter()
            run_family(flight, rec, ws)
        wall = time.perf_counter() - wall
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - only a plug-in's own code can raise here
        if not cl.is_plugin:
            raise
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError(f"controller {cl.config.name}: its step function failed: {type(exc).__name__}: "
                         f"{first}") from None  # fmt: skip
    return result_from_run(cl, rec.t, rec.x, rec.sig, rec.acc, rec.ev, method, wall, compiled_step)


PLUGIN_COMPILE_S = {"rk4": 6, "dopri5": 15, "bs3": 15, "rosw": 15}
"""What compiling the loop around a plug-in's step takes on a 2-core machine [s], by method (quoted when it happens;
``benchmarks/bench_plugin_compile.py`` with the PI example: RK4 6.7 s, DOPRI5 10.8 s)."""


def _plugin_runner(step: Any, method: str) -> Any:
    """The compiled loop around a plug-in's step for ``method``: loaded from its module's disk cache, or compiled
    (announced) once per plug-in source and method (:mod:`hfvlab.sim.plugin_cache`); in memory, once per process,
    where its source is not a readable file."""
    found = _plugin_runners.get(step)
    if found is None:
        from .plugin_cache import plugin_loop

        runs, module = plugin_loop(step)
        found = _plugin_runners[step] = (runs, module) if runs is not None else (plugin_runner(step), "")
    runs, module = found
    runner = runs[method]
    if not runner.signatures:
        from .plugin_cache import is_compiled

        if not (module and is_compiled(runner, module)):
            f = getattr(step, "py_func", step)
            name = f"{getattr(f, '__module__', '')}.{getattr(f, '__qualname__', 'step')}".lstrip(".")
            print(f"hfvlab: compiling the closed loop around the plug-in step {name} for {method} (once per plug-in "
                  f"source and method; about {PLUGIN_COMPILE_S[method]} s on a 2-core machine)", file=sys.stderr,
                  flush=True)  # fmt: skip
    return runner


def result_from_run(cl: ClosedLoop, rec_t: np.ndarray, rec_x: np.ndarray, rec_sig: np.ndarray, acc: np.ndarray,
                    ev: np.ndarray, method: dict[str, Any], wall: float, compiled: bool) -> SimulationResult:  # fmt: skip
    """The :class:`~hfvlab.sim.result.SimulationResult` of a finished loop (the one result builder).

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop that was flown.
    rec_t, rec_x, rec_sig : ndarray
        The loop's recording (the first ``n_rec`` rows are used).
    acc : ndarray
        Its metric accumulators.
    ev : ndarray
        Its event vector (:data:`hfvlab.sim.integrate.EVENTS`).
    method : dict
        The method record of :func:`integration_options`.
    wall : float
        Wall time of the flight [s].
    compiled : bool
        Whether the loop ran compiled.

    Returns
    -------
    SimulationResult
    """
    E = EVENTS.unpack(ev)
    nrec = int(E["n_rec"])
    status = Status(int(E["status"]))
    sim = cl.scenario.simulation
    omega_max = cl.config.omega_max if isinstance(cl.config, ControllerConfig) else math.inf
    failure = violation = None
    if E["viol_index"] >= 0 and not math.isnan(E["viol_t"]):  # the run flew on past a constraint violation
        violation = describe_failure(Status.CONSTRAINT_VIOLATED, E["viol_t"], int(E["viol_index"]), cl, omega_max,
                                     None)  # fmt: skip
    if not math.isnan(E["fail_t"]):
        finite = [i for i in range(nrec - 1, -1, -1) if np.all(np.isfinite(rec_x[i, :5]))]
        last = (float(rec_t[finite[0]]), rec_x[finite[0]]) if finite else None
        failure = describe_failure(status, E["fail_t"], int(E["fail_index"]), cl, omega_max, last)
        if status == Status.CONSTRAINT_VIOLATED:
            violation = failure
    elif status != Status.OK:
        failure = violation
    method = {**method, "steps": int(E["steps"]), "rejected": int(E["rejected"]), "rhs_evaluations": int(E["nfev"]),
              "output_evaluations": int(E["nfev_output"]), "largest_error": float(E["largest_error"])}  # fmt: skip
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
        "integration": method,
        "wall_time_s": wall,
        "compiled": compiled,
        "initial_trim": cl.trim.as_dict(),
        "nominal_signs": list(cl.nominal_signs),
    }
    return SimulationResult(
        t=rec_t[:nrec].copy(),
        states=rec_x[:nrec].copy(),
        signals=rec_sig[:nrec].copy(),
        layout=cl.layout,
        status=status,
        failure=failure,
        first_violation=violation,
        metrics=indices_from_accumulators(acc, 0.0),
        margins=margins_from_accumulators(acc),
        meta=meta,
    )


def describe_failure(status: Status, t: float, index: int, cl: ClosedLoop, omega_max: float,
                     last: tuple[float, np.ndarray] | None) -> Failure:  # fmt: skip
    """A :class:`~hfvlab.sim.result.Failure` with channel, time, bound and the value reached (last finite record).

    Parameters
    ----------
    status : Status
        How the run ended (or CONSTRAINT_VIOLATED for a first violation the run flew past).
    t : float
        Time of the event [s].
    index : int
        The state element that failed (-1: none).
    cl : ClosedLoop
        The closed loop (layout, box, envelope).
    omega_max : float
        The Nussbaum range quoted in the message.
    last : (t_s, x), optional
        Time [s] and closed-loop state of the last finite record; None omits the value from the message.

    Returns
    -------
    Failure
        The message quotes bounds and values in ft/s, ft, deg, deg, deg/s.
    """
    name = channel_name(index, cl.layout)
    x_last = last[1] if last is not None else None
    at = f" at t = {last[0]:.5g} s" if last is not None and abs(last[0] - t) > 1e-9 else ""
    if status == Status.CONSTRAINT_VIOLATED:
        unit, k = _UNITS[name]
        lo, hi = cl.BOX[index] * k
        value = f" (value {x_last[index] * k:.5g} {unit}{at})" if x_last is not None else ""
        verb = "left" if x_last is not None else "first left (the run flew on)"
        msg = f"{name} {verb} its constraint box ({lo:.5g}, {hi:.5g}) {unit} at t = {t:.5g} s{value}"
    elif status == Status.DIVERGED:
        unit, k = _UNITS[name]
        lo, hi = cl.ENV[index] * k
        value = f" (value {x_last[index] * k:.5g} {unit}{at})" if x_last is not None else ""
        msg = f"diverged: {name} left the envelope ({lo:.5g}, {hi:.5g}) {unit} at t = {t:.5g} s{value}"
    elif status == Status.NUSSBAUM_OVERFLOW:
        value = f" ({x_last[index]:.4g})" if x_last is not None else ""
        msg = f"Nussbaum argument {name}{value} left the safe range |omega| < {omega_max:g} at t = {t:.5g} s"
    elif status == Status.STEP_SIZE:
        near = ""
        if last is not None:
            d = [
                min(last[1][c] - cl.BOX[c, 0], cl.BOX[c, 1] - last[1][c]) / (cl.BOX[c, 1] - cl.BOX[c, 0])
                for c in range(5)
            ]
            c = int(np.argmin(d))
            near = f"; nearest a bound: {channel_name(c, cl.layout)}, {100 * d[c]:.2g} % of its box width away"
        msg = (f"the closed loop became too stiff for the explicit method at t = {t:.5g} s (it sustained more than "
               f"{MAX_STEP_RATE:g} steps per simulated second, or its step fell below the minimum{near}); the "
               "fixed-step rk4 of the paper's runs steps over such a stretch, with results that depend on its step")  # fmt: skip
    else:
        msg = f"state {name} became non-finite at t = {t:.5g} s"
    return Failure(time_s=float(t), channel=name, message=msg)
