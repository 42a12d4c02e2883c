"""What crosses into the compiled loop, in named bundles (Numba compiles named tuples as records).

:func:`hfvlab.sim.integrate.integrate` takes the closed loop's three functions, a :class:`Flight` (what is flown and
how) and a :class:`Recording` (what the loop writes), plus its scratch arrays: six arguments, read by name. A new
field is added to its bundle; no signature is renumbered.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..metrics import ACCUMULATORS

__all__ = ["Flight", "Recording", "recording", "FamilyModel", "PluginModel", "Workspace"]


class Flight(NamedTuple):
    """One flight: the closed loop's arrays, its initial state, the options and the limits checked.

    Attributes
    ----------
    model : FamilyModel or PluginModel
        The arrays the right-hand side reads, by name.
    x0 : ndarray, shape (nx,)
        Initial closed-loop state.
    opts : ndarray
        Integration options (:data:`hfvlab.sim.integrate.OPTIONS`).
    atol : ndarray, shape (nx,)
        Absolute tolerances of the accuracy-controlled methods, in each state's unit.
    xmax : ndarray, shape (nx,)
        |x_j| above xmax_j ends the run (the Nussbaum overflow of D20; inf elsewhere).
    box, env : ndarray, shape (5, 2)
        Constraint box and divergence envelope (lo, hi) of V, h, gamma, alpha, Q [ft/s, ft, rad, rad, rad/s].
    stiff : ndarray of int64
        The states the linearly implicit method treats implicitly (:attr:`~hfvlab.sim.layout.ClosedLoopLayout.implicit`;
        the other methods do not read it).
    """

    model: Any
    x0: np.ndarray
    opts: np.ndarray
    atol: np.ndarray
    xmax: np.ndarray
    box: np.ndarray
    env: np.ndarray
    stiff: np.ndarray


class Recording(NamedTuple):
    """What the loop writes: the records, the metric accumulators and the events.

    Attributes
    ----------
    t, x, sig : ndarray, shapes (n,), (n, nx), (n, n_sig)
        Record times, states and signals (n from :func:`hfvlab.sim.integrate.record_capacity`).
    acc : ndarray, shape (ACCUMULATORS.size,)
        The metric accumulators (zero on entry).
    ev : ndarray, shape (EVENTS.size,)
        Status, failure and first violation, rows recorded, steps (:data:`hfvlab.sim.integrate.EVENTS`).
    """

    t: np.ndarray
    x: np.ndarray
    sig: np.ndarray
    acc: np.ndarray
    ev: np.ndarray


def recording(n: int, nx: int, n_sig: int, n_events: int) -> Recording:
    """Empty buffers for ``n`` records of ``nx`` states and ``n_sig`` signals."""
    return Recording(np.empty(n), np.empty((n, nx)), np.empty((n, n_sig)), np.zeros(ACCUMULATORS.size),
                     np.zeros(n_events))  # fmt: skip


class FamilyModel(NamedTuple):
    """The arrays the family's closed loop reads (:func:`hfvlab.sim.closed_loop.family_rhs`), by name.

    Attributes
    ----------
    P, A : ndarray
        The plant's and the actuators' parameter vectors (:meth:`hfvlab.plant.Plant.pack`).
    RV, RH : ndarray
        The velocity and altitude reference filters (:meth:`hfvlab.reference.ReferenceFilter.pack`).
    hw, noise, hist, hptr, xm : ndarray
        The hardware options, the sensor noise samples, the delays' history, its pointer and the measurement
        scratch (:class:`hfvlab.sim.hardware.Hardware`).
    kl : ndarray
        The closed-loop layout's offsets (:data:`hfvlab.sim.layout.KL`).
    cp, rules : ndarray
        The law's parameter vector and fuzzy rule centres (:func:`hfvlab.control.resolved.pack_parameters`).
    ref, fin, phi : ndarray
        Scratch: the references, the fuzzy inputs, the fuzzy basis.
    mem : ndarray, shape (5, LOOP_MEMORY)
        The sign search's growth-test samples and the elevator probe's sums (the loop's only memory outside its
        state).
    jx, jsig : ndarray
        Scratch of the discrete events: a state derivative and the signals, for the law evaluated at the elevator
        probe's decision.
    """

    P: np.ndarray
    A: np.ndarray
    RV: np.ndarray
    RH: np.ndarray
    hw: np.ndarray
    noise: np.ndarray
    hist: np.ndarray
    hptr: np.ndarray
    xm: np.ndarray
    kl: np.ndarray
    cp: np.ndarray
    rules: np.ndarray
    ref: np.ndarray
    fin: np.ndarray
    phi: np.ndarray
    mem: np.ndarray
    jx: np.ndarray
    jsig: np.ndarray


class PluginModel(NamedTuple):
    """The arrays the closed loop around a plug-in reads (:func:`hfvlab.sim.closed_loop.plugin_rhs`): those of
    :class:`FamilyModel` up to ``kl``, then the plug-in's parameter vector ``p`` and the references' scratch."""

    P: np.ndarray
    A: np.ndarray
    RV: np.ndarray
    RH: np.ndarray
    hw: np.ndarray
    noise: np.ndarray
    hist: np.ndarray
    hptr: np.ndarray
    xm: np.ndarray
    kl: np.ndarray
    p: np.ndarray
    ref: np.ndarray


class Workspace(NamedTuple):
    """The integration loop's scratch arrays (:func:`hfvlab.sim.integrate.workspace`), by name.

    Attributes
    ----------
    x, xn, xs : ndarray, shape (nx,)
        The state, the step's new state, a stage's state.
    K : ndarray, shape (7, nx)
        Stage derivatives (K[0] = f(t, x); the last used is f(t_new, xn), the next step's first).
    R : ndarray, shape (5, nx)
        The last step's dense-output coefficients.
    sig, sig_n, sig_s : ndarray, shape (n_sig,)
        Signals at x, at xn, at a stage or record.
    Kw : ndarray, shape (4, nx)
        ``rosw``: its stage increments.
    Jc, W : ndarray, shape (nx, nx)
        ``rosw``: the Jacobian columns of the implicit states; the LU of their block.
    piv, kS, gS : ndarray, shape (nx,)
        ``rosw``: the LU's pivots; the stage's right-hand side and its sum of earlier increments on the implicit states.
    jac_due : ndarray of bool, shape (1,)
        ``rosw``: the Jacobian columns are to be refreshed before the next step.
    """

    x: np.ndarray
    xn: np.ndarray
    xs: np.ndarray
    K: np.ndarray
    R: np.ndarray
    sig: np.ndarray
    sig_n: np.ndarray
    sig_s: np.ndarray
    Kw: np.ndarray
    Jc: np.ndarray
    W: np.ndarray
    piv: np.ndarray
    kS: np.ndarray
    gS: np.ndarray
    jac_due: np.ndarray
