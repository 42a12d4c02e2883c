"""Closed loops with a plug-in controller (:mod:`hfvlab.control.plugin`).

The same fixed-step RK4, checks, recording and metrics as the built-in kernel, around a user's
``step`` function. A compiled ``step`` (``compiled = True``, a Numba ``@njit`` function) is passed as an
argument to a compiled loop; otherwise the loop runs in the interpreter. Results are ordinary
:class:`~hfvlab.sim.result.SimulationResult` objects; signals specific to the built-in family
(N_i, beta, ...) are NaN.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import njit

from .. import __version__
from ..control.plugin import ControllerPlugin, PluginSetup
from ..errors import InputError
from ..metrics import indices_from_accumulators, margins_from_accumulators
from ..plant.dynamics import rhs_into
from ..plant.perturbations import actuate
from ..reference import reference_rhs
from ..scenarios.scenario import Scenario
from . import kernel as K
from .layout import AUX_NAMES, PluginLayout
from .result import SimulationResult, Status
from .setup import scenario_parts
from .simulate import failures_from_events

__all__ = ["simulate_plugin"]


@njit(cache=False)  # specialised on each user's step function: caching would tie the cache to their modules
def _plugin_rhs(step: Any, t: float, x: np.ndarray, P: np.ndarray, A: np.ndarray, RV: np.ndarray, RH: np.ndarray,
                KL: np.ndarray, p: np.ndarray, xdot: np.ndarray, aux: np.ndarray, ref: np.ndarray) -> None:  # fmt: skip
    rv, rvo, rh, rho, co, nx = KL[1], KL[2], KL[3], KL[4], KL[5], KL[6]
    accV = reference_rhs(x, rv, RV, xdot)
    acch = reference_rhs(x, rh, RH, xdot)
    ref[0] = x[rv]
    ref[1] = x[rv + 1]
    ref[2] = x[rv + 2] if rvo == 3 else accV
    ref[3] = x[rh]
    ref[4] = x[rh + 1]
    ref[5] = x[rh + 2] if rho == 3 else acch
    Phi_cmd, de_cmd = step(t, x[co:nx], x[: KL[0]], ref, p, xdot[co:nx])
    Phi, de = actuate(t, Phi_cmd, de_cmd, A)
    rhs_into(t, x, Phi, de, P, xdot)
    aux[:] = np.nan
    aux[K.X_PHI_CMD] = Phi_cmd
    aux[K.X_DE_CMD] = de_cmd
    aux[K.X_PHI] = Phi
    aux[K.X_DE] = de
    aux[K.X_E] = x[0] - ref[0]
    aux[K.X_E + 1] = x[1] - ref[3]
    for j in range(6):
        aux[K.X_REF + j] = ref[j]
    aux[K.X_BOX] = -1.0


@njit(cache=True)
def _check(x: np.ndarray, n_bad: int, BOX: np.ndarray, ENV: np.ndarray) -> tuple[int, int]:
    """The kernel's checks without the Nussbaum overflow (a plug-in has no omega_i)."""
    j = K.first_nonfinite(x, n_bad)
    if j >= 0:
        return K.ST_NONFINITE, K.CH_STATE + j
    return K.bounds_status(x, BOX, ENV)


def _integrate_py(step: Any, x0: np.ndarray, dt: float, n_steps: int, every: int, stop: bool, P: np.ndarray,
                  A: np.ndarray, RV: np.ndarray, RH: np.ndarray, KL: np.ndarray, p: np.ndarray, BOX: np.ndarray,
                  ENV: np.ndarray, rec_t: np.ndarray, rec_x: np.ndarray, rec_aux: np.ndarray, acc: np.ndarray,
                  events: np.ndarray, rhs: Any, check: Any, accumulate: Any) -> int:  # fmt: skip
    """RK4 with the kernel's checks, recording and metrics (interpreted, or compiled by :data:`_integrate_jit`)."""
    nx = x0.shape[0]
    x = x0.copy()
    xn = np.empty(nx)
    Kst = np.empty((4, nx))
    xs = np.empty(nx)
    aux = np.empty(K.N_AUX)
    aux_s = np.empty(K.N_AUX)
    ref = np.empty(6)
    nrec = 0
    status = K.ST_OK
    fail_step = -1
    fail_ch = -1
    viol_step = -1
    viol_ch = -1
    failed = False
    half = 0.5 * dt
    sixth = dt / 6.0
    for k in range(n_steps + 1):
        t = k * dt
        done = False
        for stage in range(4):
            if stage == 0:
                ts = t
            else:
                c = dt if stage == 3 else half
                ts = t + c
                for j in range(nx):
                    xs[j] = x[j] + c * Kst[stage - 1, j]
            rhs(step, ts, x if stage == 0 else xs, P, A, RV, RH, KL, p, Kst[stage], aux if stage == 0 else aux_s, ref)
            if stage == 0:
                if not failed:
                    accumulate(k == 0, t, x, aux, BOX, acc)
                if k % every == 0 or k == n_steps or failed:
                    K.record_row(nrec, t, x, aux, rec_t, rec_x, rec_aux)
                    nrec += 1
                if k == n_steps or failed:
                    done = True
                    break
        if done:
            break
        n_bad = 0
        for j in range(nx):
            v = x[j] + sixth * (Kst[0, j] + 2.0 * Kst[1, j] + 2.0 * Kst[2, j] + Kst[3, j])
            xn[j] = v
            n_bad += 0 if abs(v) < math.inf else 1
        st, ch = check(xn, n_bad, BOX, ENV)
        if st == K.ST_CONSTRAINT and not stop:
            if viol_step < 0:
                viol_step = k + 1
                viol_ch = ch
            st = K.ST_OK
        if st != K.ST_OK:
            # keep the last good state (x), record the state reached at the next pass, stop
            if k % every != 0:
                K.record_row(nrec, t, x, aux, rec_t, rec_x, rec_aux)
                nrec += 1
            status = st
            fail_step = k + 1
            fail_ch = ch
            failed = True
        x, xn = xn, x
    if status == K.ST_OK and viol_step >= 0:
        status = K.ST_CONSTRAINT
    events[0] = status
    events[1] = fail_step
    events[2] = fail_ch
    events[3] = viol_step
    events[4] = viol_ch
    events[5] = nrec
    return status


_integrate_jit = njit(cache=False)(_integrate_py)  # specialised per user step function (not cacheable)


def simulate_plugin(scenario: Scenario | str, plugin: ControllerPlugin) -> SimulationResult:
    """Fly ``plugin`` on ``scenario``; returns a :class:`SimulationResult` (never raises for a failed flight).

    The run flies on past a constraint violation unless the scenario's ``stop_on_violation`` is
    ``"always"``; there is no Nussbaum-overflow check.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, registered id or TOML path.
    plugin : ControllerPlugin
        The controller; its ``step`` is compiled with the loop when ``plugin.compiled`` is true.

    Returns
    -------
    SimulationResult
        Signals the plug-in does not define (N_i, beta, ...) are NaN.

    Raises
    ------
    InputError
        An invalid scenario, an initial state of the wrong length or not finite, or an exception raised
        inside the plug-in's code.
    """
    parts = scenario_parts(scenario)
    sc = parts.scenario
    refs = sc.references
    layout = PluginLayout(parts.params.n_modes, refs.V.order, refs.h.order, tuple(plugin.state_names))
    ref0 = np.array([refs.V.start, 0.0, 0.0, refs.h.start, 0.0, 0.0])
    setup = PluginSetup(x0=parts.x_plant0.copy(), ref0=ref0, trim_alpha_rad=parts.trim.alpha_rad,
                        trim_de_rad=parts.trim.de_rad, trim_Phi=parts.trim.Phi, nominal_signs=parts.nominal_signs,
                        bounds=sc.constraints.internal(), dt_s=sc.simulation.dt_s)  # fmt: skip
    xc0 = np.asarray(plugin.initial_state(setup), dtype=float)
    if xc0.shape != (len(plugin.state_names),) or not np.all(np.isfinite(xc0)):
        raise InputError(f"controller {plugin.name}: initial_state must return {len(plugin.state_names)} finite values "
                         f"(one per state_names entry), got {xc0!r}")  # fmt: skip
    x0 = np.zeros(layout.size)
    x0[layout.slice("plant")] = parts.x_plant0
    x0[layout.ref_V] = refs.V.initial_state()
    x0[layout.ref_h] = refs.h.initial_state()
    x0[layout.slice("ctrl")] = xc0
    KL = np.array([layout.n_plant, layout.ref_V.start, refs.V.order, layout.ref_h.start, refs.h.order,
                   layout.ctrl_offset, layout.size], dtype=np.int64)  # fmt: skip
    p = np.ascontiguousarray(np.asarray(plugin.parameters(setup), dtype=float))
    sim = sc.simulation
    n_steps = sim.n_steps
    every = sim.record_every
    n_rec = n_steps // every + 3
    rec_t = np.empty(n_rec)
    rec_x = np.empty((n_rec, layout.size))
    rec_aux = np.empty((n_rec, len(AUX_NAMES)))
    acc = np.zeros(K.N_ACC)
    events = np.zeros(6, dtype=np.int64)
    stop = sim.stop_on_violation == "always"
    BOX = np.ascontiguousarray(sc.constraints.internal())
    ENV = np.ascontiguousarray(sc.envelope.internal())
    args = (x0, sim.dt_s, n_steps, every, stop, parts.plant.pack(), parts.plant.pack_actuators(), refs.V.pack(),
            refs.h.pack(), KL, p, BOX, ENV, rec_t, rec_x, rec_aux, acc, events)  # fmt: skip
    try:
        if plugin.compiled:  # compile (or load) before timing
            _integrate_jit(plugin.step, *_short(args), _plugin_rhs, _check, K._accumulate)  # type: ignore[call-arg]
        wall = time.perf_counter()
        if plugin.compiled:
            _integrate_jit(plugin.step, *args, _plugin_rhs, _check, K._accumulate)
        else:
            _integrate_py(plugin.step, *args, _plugin_rhs.py_func, _check.py_func, K._accumulate)
        wall = time.perf_counter() - wall
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a failure inside the user's code is reported as such
        raise InputError(f"controller {plugin.name}: its step function failed: {type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''}") from None  # fmt: skip
    status = Status(int(events[0]))
    nrec = int(events[5])
    failure, violation = failures_from_events(events, sim.dt_s, rec_t, rec_x, layout, BOX, ENV, math.inf)
    meta = {
        "scenario_id": sc.id, "scenario": sc.to_mapping(), "parameter_set": sc.params, "plant_model": sc.model,
        "uncertainty": dict(parts.plant.params.uncertainty), "controller": plugin.to_mapping(),
        "controller_name": plugin.name, "package_version": __version__, "dt_s": sim.dt_s, "horizon_s": sim.horizon_s,
        "wall_time_s": wall, "initial_trim": parts.trim.as_dict(), "nominal_signs": list(parts.nominal_signs),
        "compiled": plugin.compiled,
    }  # fmt: skip
    return SimulationResult(rec_t[:nrec].copy(), rec_x[:nrec].copy(), rec_aux[:nrec].copy(), layout, status, failure,
                            violation, indices_from_accumulators(acc, 0.0), margins_from_accumulators(acc), meta)  # fmt: skip


def _short(args: tuple[Any, ...]) -> tuple[Any, ...]:
    """The same arguments for a one-step flight into scratch buffers (used to trigger compilation)."""
    x0, dt, _n, every, stop, P, A, RV, RH, KL, p, BOX, ENV, rec_t, rec_x, rec_aux, acc, events = args
    return (x0, dt, 1, 1, stop, P, A, RV, RH, KL, p, BOX, ENV, np.empty(4), np.empty((4, rec_x.shape[1])),
            np.empty((4, rec_aux.shape[1])), np.zeros_like(acc), np.zeros_like(events))  # fmt: skip
