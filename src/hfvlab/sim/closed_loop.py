"""The closed loop, composed once: reference filters, controller, actuators and plant.

:func:`family_rhs` is the right-hand side of the closed loop with the controller family of
Section III: the reference filters (D7), the sensors, :func:`hfvlab.control.family.family_law`, the
actuator chain (input delay, reverse faults, saturation (D10, D11), actuator dynamics) and the plant
(1)-(12); the sensors, delays and actuator dynamics (:mod:`hfvlab.sim.hardware`) are off in the paper's
scenarios. :func:`plugin_rhs` makes the same
composition around a plug-in's ``step``. Both are plain Python that Numba compiles: the simulator runs
them compiled (:func:`run_family`, :func:`plugin_runner`: one entry per method) and, for checking and reading, interpreted
(:class:`ReadableClosedLoop`, ``simulate(..., compiled=False)``) - the same source either way.

The arrays they read are built by :mod:`hfvlab.sim.setup` into named bundles read by name
(:mod:`hfvlab.sim.bundles`): :class:`~hfvlab.sim.bundles.FamilyModel` for the family (the plant, actuator and
reference vectors, the hardware arrays, the layout offsets, the controller parameters and rule centres, scratch for
the references, fuzzy inputs and basis, and the sign search's growth-test samples) and
:class:`~hfvlab.sim.bundles.PluginModel` for a plug-in (the same up to the layout, then the plug-in's parameters).
"""

from __future__ import annotations

import math
import re
import warnings
from typing import Any

import numpy as np
from numba import njit
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import register_jitable

from ..control.family import (
    M_DE_CMD,
    SG,
    family_law,
    probe_accumulate,
    probe_command,
    probe_decide,
    probe_reanchor,
    probing,
    sign_search,
)
from ..plant.dynamics import rhs_into
from ..reference import reference_rhs
from .hardware import actuators, history_clear, history_push, measure, pre_command
from .integrate import DRIVERS, integrate, no_jumps
from .layout import FAMILY_SIGNALS, KL, LS, SIGNAL_NAMES, SIGNALS_SIZE

__all__ = ["family_rhs", "family_jumps", "family_history", "history", "plugin_rhs", "run_family", "plugin_runner",
           "ReadableClosedLoop", "JIT_OPTIONS"]  # fmt: skip

# Inlining the law's smallest helpers (``inline="always"`` on kappa and l in hfvlab.control.family, the fuzzy basis)
# can trip one of Numba's internal "pedantic" SSA checks (a variable reported out of scope); the generated code is
# correct (it is tested against the same source interpreted), so the warning is not shown to users.
warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning)

JIT_OPTIONS: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": False, "nogil": True}
"""Compilation of the family's loop: cached on disk, IEEE division (a division by zero gives inf or NaN,
which the loop's checks report), no reference-counted runtime (the loop allocates nothing; ``_nrt``
is Numba's switch for the runtime, which otherwise counts references on every array passed between
functions), and the interpreter's lock released while a flight runs (a serial campaign flies in a thread, and
the main thread, which receives Ctrl-C, answers within 0.1 s instead of after the flight)."""


@register_jitable
def _references(x: np.ndarray, kl: np.ndarray, RV: np.ndarray, RH: np.ndarray, xdot: np.ndarray,
                ref: np.ndarray) -> None:  # fmt: skip
    """The reference filters' derivatives into ``xdot``; [V_r, V_r', V_r'', h_r, h_r', h_r''] into ``ref`` (D7)."""
    rv = kl[KL.rv]
    rh = kl[KL.rh]
    acc_V = reference_rhs(x, rv, RV, xdot)
    acc_h = reference_rhs(x, rh, RH, xdot)
    ref[0] = x[rv]
    ref[1] = x[rv + 1]
    ref[2] = x[rv + 2] if kl[KL.rv_order] == 3 else acc_V
    ref[3] = x[rh]
    ref[4] = x[rh + 1]
    ref[5] = x[rh + 2] if kl[KL.rh_order] == 3 else acc_h


@register_jitable
def _actuators_and_plant(t: float, x: np.ndarray, Phi_cmd: float, de_cmd: float, model: Any, ref: np.ndarray,
                         xdot: np.ndarray, sig: np.ndarray) -> None:  # fmt: skip
    """Input delay, faults and saturation (D10, D11) and actuator dynamics on the commands, the plant
    (1)-(12), the closed loop's signals."""
    P, A, hw, hist, hptr, kl = model.P, model.A, model.hw, model.hist, model.hptr, model.kl
    Phi, de = actuators(t, x, kl[KL.ac], Phi_cmd, de_cmd, hw, A, hist, hptr, xdot)
    rhs_into(t, x, Phi, de, P, xdot)  # the plant occupies x[:n_plant] and reads/writes only those
    sig[LS.Phi_cmd] = Phi_cmd
    sig[LS.de_cmd] = de_cmd
    sig[LS.Phi] = Phi
    sig[LS.de] = de
    for j in range(6):
        sig[LS.ref + j] = ref[j]
    sig[LS.e_V] = x[0] - ref[0]
    sig[LS.e_h] = x[1] - ref[3]


@register_jitable
def family_rhs(t: float, x: np.ndarray, model: Any, xdot: np.ndarray, sig: np.ndarray) -> None:
    """x' of the closed loop with the controller family at (t, x); the recorded signals into ``sig``.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (nx,)
        Closed-loop state (:class:`~hfvlab.sim.layout.ClosedLoopLayout`).
    model : FamilyModel
        The arrays the closed loop reads, by name (:class:`hfvlab.sim.bundles.FamilyModel`).
    xdot : ndarray, shape (nx,)
        Output: x'.
    sig : ndarray, shape (SIGNALS_SIZE,)
        Output: the signals of :data:`~hfvlab.sim.layout.SIGNAL_NAMES`.

    References
    ----------
    Lv et al., references (Section V), control laws (25)-(51), plant (1)-(12).
    """
    RV, RH, hw, noise, hist, hptr, xm = model.RV, model.RH, model.hw, model.noise, model.hist, model.hptr, model.xm
    kl, cp, rules, ref, fin, phi = model.kl, model.cp, model.rules, model.ref, model.fin, model.phi
    _references(x, kl, RV, RH, xdot, ref)
    y = measure(t, x, hw, noise, hist, hptr, xm)  # x itself when no sensor option is on
    Phi_cmd, de_cmd = family_law(t, y, xdot, kl[KL.co], ref, cp, rules, sig, FAMILY_SIGNALS, fin, phi)
    if probing(cp, model.mem):  # the elevator probe (an extension): the doublet on the held command
        de_cmd = probe_command(t, cp, pre_command(hw, 1), kl[KL.co], xdot)
    _actuators_and_plant(t, x, Phi_cmd, de_cmd, model, ref, xdot, sig)


@register_jitable
def family_jumps(t: float, x: np.ndarray, model: Any) -> bool:
    """The family's discrete events after an accepted step: the supervisory sign search and the elevator probe's
    decision, when they are on."""
    kl, cp, mem = model.kl, model.cp, model.mem
    co = kl[KL.co]
    y = measure(t, x, model.hw, model.noise, model.hist, model.hptr, model.xm)  # what the flight computer sees
    changed = sign_search(t, x, y, co, x[kl[KL.rv]], cp, mem)
    if probing(cp, mem):
        y = measure(t, x, model.hw, model.noise, model.hist, model.hptr, model.xm)  # (the search may flip x)
        if probe_accumulate(t, y[4], y[3], cp, mem):
            probe_decide(t, x, y, co, cp, mem)
            sig = model.jsig
            family_rhs(t, x, model, model.jx, sig)  # the law's own command at (t, x), the probe over
            hold = pre_command(model.hw, 1)
            probe_reanchor(t, x, co, cp, mem, hold, sig[FAMILY_SIGNALS + SG.u_d + 3], sig[FAMILY_SIGNALS + SG.N + 3])
            changed = True
    return changed


@register_jitable
def history(t: float, x: np.ndarray, sig: np.ndarray, model: Any, clear: bool) -> None:
    """Keep the commands and the rigid state at an accepted point for the delays (nothing when there are
    none); ``clear`` instead forgets the history (the start of a run, before the first evaluation)."""
    hw, hist, hptr = model.hw, model.hist, model.hptr
    if clear:
        history_clear(hptr)
    else:
        history_push(t, x, sig[LS.Phi_cmd], sig[LS.de_cmd], hw, hist, hptr)


@register_jitable
def family_history(t: float, x: np.ndarray, sig: np.ndarray, model: Any, clear: bool) -> None:
    """:func:`history` of the family's loop; at the start of a run it also empties the sign search's growth-test
    samples (``model.mem``, the loop's only memory outside its state), so every run starts alike. At each accepted
    point it keeps the elevator command there, which the sign search's stop guard reads after the next step."""
    mem = model.mem
    if clear:
        for i in range(mem.shape[0]):
            for j in range(mem.shape[1]):
                mem[i, j] = 0.0
    else:
        mem[3, M_DE_CMD] = sig[LS.de_cmd]
    history(t, x, sig, model, clear)


@njit(**JIT_OPTIONS)
def run_family(flight: Any, rec: Any, ws: tuple) -> int:
    """:func:`hfvlab.sim.integrate.integrate` of :func:`family_rhs`, compiled (once, cached on disk)."""
    return integrate(family_rhs, family_jumps, family_history, flight, rec, ws)


def plugin_rhs(step: Any) -> Any:
    """The closed-loop right-hand side with a plug-in's ``step`` in place of the family (one per step function).

    Parameters
    ----------
    step : function
        ``step(t, xc, y, ref, p, xc_dot) -> (Phi_cmd, de_cmd)`` (:class:`~hfvlab.control.plugin.ControllerPlugin`).

    Returns
    -------
    function
        ``rhs(t, x, model, xdot, sig)`` for the model ``(P, A, RV, RH, HW, NOISE, HIST, HPTR, XM, KL, p, ref)``;
        the family's signals (N_i, beta, ...) are NaN.
    """

    def rhs(t: float, x: np.ndarray, model: Any, xdot: np.ndarray, sig: np.ndarray) -> None:
        RV, RH, hw, noise, hist, hptr, xm = model.RV, model.RH, model.hw, model.noise, model.hist, model.hptr, model.xm
        kl, p, ref = model.kl, model.p, model.ref
        _references(x, kl, RV, RH, xdot, ref)
        co = kl[KL.co]
        n = kl[KL.ac]
        y = measure(t, x, hw, noise, hist, hptr, xm)
        Phi_cmd, de_cmd = step(t, x[co:n], y[: kl[KL.n_plant]], ref, p, xdot[co:n])
        for j in range(FAMILY_SIGNALS, SIGNALS_SIZE):
            sig[j] = math.nan
        _actuators_and_plant(t, x, float(Phi_cmd), float(de_cmd), model, ref, xdot, sig)

    # Named after the step: compiled code names a function by its module, qualified name and a counter of the
    # process that compiled it, so two plug-ins' loops compiled by two processes could carry the same symbol for
    # their right-hand sides, and a third process loading both from the disk cache linked one loop to the other's
    # (a wrong flight, then a corrupted heap).
    f = getattr(step, "py_func", step)
    tag = re.sub(r"\W", "_", f"{getattr(f, '__module__', '')}.{getattr(f, '__qualname__', 'step')}")
    rhs.__qualname__ = f"plugin_rhs.<locals>.rhs_{tag}"
    rhs.__name__ = f"rhs_{tag}"
    return register_jitable(rhs)


def plugin_runner(step: Any) -> dict[str, Any]:
    """The loops compiled around a compiled plug-in ``step``, by method, each compiled the first time it is flown
    (not cached on disk: it belongs to the user's module)."""
    rhs = plugin_rhs(step)
    return {name: _plugin_entry(driver, rhs) for name, driver in DRIVERS.items()}


def _plugin_entry(driver: Any, rhs: Any) -> Any:
    def run(flight, rec, ws):
        return driver(rhs, no_jumps, history, flight, rec, ws)

    return njit(error_model="numpy", nogil=True)(run)


class ReadableClosedLoop:
    """The closed loop f(t, x) of a built closed loop, evaluated by the interpreter from the same source.

    Parameters
    ----------
    cl : ClosedLoop
        From :func:`hfvlab.sim.setup.build`.
    """

    def __init__(self, cl: Any) -> None:
        self.cl = cl
        self.layout = cl.layout
        self._rhs = cl.rhs

    def signals(self, t: float, x: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """(x', recorded signals by name) at (t, x).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nx,)
            Closed-loop state.

        Returns
        -------
        xdot : ndarray, shape (nx,)
        signals : dict of str to float
            The names of :data:`~hfvlab.sim.layout.SIGNAL_NAMES`.
        """
        xdot = np.empty(x.size)
        sig = np.empty(SIGNALS_SIZE)
        self._rhs(float(t), np.asarray(x, dtype=float), self.cl.model, xdot, sig)
        return xdot, dict(zip(SIGNAL_NAMES, sig.tolist(), strict=True))

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.signals(t, x)[0]
