"""One integration loop for every closed loop: fixed-step RK4 and an accuracy-controlled Dormand-Prince pair.

:func:`integrate` takes the closed loop's right-hand side ``rhs(t, x, model, xdot, sig)`` as an
argument, so the same loop serves the controller family and every plug-in, compiled (Numba compiles
it with the right-hand side it is given) or interpreted (the same source run by Python). Methods:

- ``rk4``: classical RK4 at a fixed step ``dt`` (D8, the paper's runs); records every
  ``record_every`` steps; an event is known to the step;
- ``dopri5``: the Dormand-Prince 5(4) pair (FSAL, 6 evaluations per step) with error control per
  state, |err_i| <= atol_i + rtol max(|x_i|, |x_i,new|) in the RMS norm, a PI step-size controller
  (Hairer's with Lund stabilisation, which keeps a stability-limited step from oscillating), steps
  ending on the breakpoints (fault, disturbance onset) and the horizon, records on the requested
  time grid from the 4th-order dense output, and events located on that output (a box, the
  divergence envelope or an overflow limit crossed inside a step, to ``event_tol``);
- ``bs3``: the Bogacki-Shampine 3(2) pair (FSAL, 3 evaluations per step) in the same driver, with
  the cubic Hermite interpolant as its dense output;
- ``rosw``: the Rosenbrock-W method ROS34PW2 of Rang and Angermann (BIT 45, 2005: 4 stages, order 3 with an
  embedded order 2, L-stable, of its order for *any* matrix in place of the Jacobian) in the same driver, linearly
  implicit only in the states ``flight.stiff`` (:attr:`hfvlab.sim.layout.ClosedLoopLayout.implicit`): the matrix is
  the closed loop's Jacobian columns of those states by finite differences (one evaluation each, every
  ``jac_every`` accepted steps and after every rejected step or jump), so the linear algebra is one LU of an m x m
  block (m = 13 for the family) and the other states are integrated by the method's explicit part; the stage
  point of the last stage is the next step's first (3 new evaluations per step besides the Jacobian's); dense
  output cubic Hermite.

An accuracy-controlled run that sustains more than ``max_step_rate`` steps per simulated second (an
exponentially weighted count over the last ``stiff_window`` seconds) is given up with STEP_SIZE: the closed loop has become too stiff for an explicit
method (a saturated actuator chattering under a very high loop gain, say), and the message says so
instead of the run taking hours.

Both check every accepted state: non-finite values, |x_j| > xmax_j (the Nussbaum overflow of D20),
the divergence envelope, the constraint box. When a controller's laws are undefined outside the box
(a barrier controller, ``stop_on_violation``), a step whose stages left the box gives NaN: RK4
reports the violation at that step; DOPRI5 shrinks the step until the crossing is bracketed to
``event_tol``.

Everything recorded up to a failure is kept; the last record is the state at the failure (or, when
the state there is not defined, the last good one).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from ..flat import FlatLayout
from ..metrics import ACCUMULATORS, accumulate
from .bundles import Workspace
from .layout import LS
from .result import STATUS

__all__ = ["METHODS", "DRIVERS", "OPTIONS", "EVENTS", "integrate", "rk4", "dopri5", "bs3", "rosw", "no_jumps", "workspace",
           "record_capacity"]

METHODS = {"rk4": 0, "dopri5": 1, "bs3": 2, "rosw": 3}
_RK4, _DOPRI5, _BS3, _ROSW = METHODS["rk4"], METHODS["dopri5"], METHODS["bs3"], METHODS["rosw"]

OPTIONS = FlatLayout(
    "integration options",
    [
        ("method", 1, "-", (), "METHODS code"),
        ("t0", 1, "s", (), "initial time"),
        ("t_end", 1, "s", (), "final time"),
        ("dt", 1, "s", (), "RK4 step; DOPRI5 first step"),
        ("record_every", 1, "-", (), "RK4: record every k-th step"),
        ("record_dt", 1, "s", (), "DOPRI5: record on the grid t0 + j record_dt"),
        ("rtol", 1, "-", (), "DOPRI5 relative tolerance"),
        ("h_max", 1, "s", (), "DOPRI5 largest step"),
        ("h_min", 1, "s", (), "DOPRI5 smallest step before the run is given up"),
        ("event_tol", 1, "s", (), "DOPRI5: events located to this"),
        ("safety", 1, "-", (), "DOPRI5 step safety factor"),
        ("pi_beta", 1, "-", (), "DOPRI5 PI controller (Lund) stabilisation exponent"),
        ("max_steps", 1, "-", (), "accepted + rejected steps before the run is given up"),
        ("max_step_rate", 1, "1/s", (), "steps per simulated second, over the window, before the run is given up"),
        ("stiff_window", 1, "s", (), "the window of simulated time over which the step rate is measured"),
        ("stop_on_violation", 1, "-", (), "1: the run ends at the first constraint violation"),
        ("jac_every", 1, "-", (), "ROSW: accepted steps between refreshes of the implicit states' Jacobian columns"),
        ("jac_delta", 1, "-", (), "ROSW: relative perturbation of the finite-difference Jacobian columns"),
        ("breaks", 2, "s", ("break[0]", "break[1]"), "times where the right-hand side jumps (inf: none)"),
    ],
)
"""The float vector of integration options."""
_O = OPTIONS.at

EVENTS = FlatLayout(
    "integration events",
    [
        ("status", 1, "-", (), "hfvlab.sim.result.Status code"),
        ("fail_t", 1, "s", (), "time of the failure (NaN: none)"),
        ("fail_index", 1, "-", (), "state element that failed (-1: none)"),
        ("viol_t", 1, "s", (), "first constraint violation (NaN: none)"),
        ("viol_index", 1, "-", (), "state element of the first violation (-1: none)"),
        ("n_rec", 1, "-", (), "rows recorded"),
        ("steps", 1, "-", (), "accepted steps"),
        ("rejected", 1, "-", (), "rejected steps"),
        ("nfev", 1, "-", (), "right-hand-side evaluations of the steps"),
        ("nfev_output", 1, "-", (), "right-hand-side evaluations for recorded signals and events"),
        ("largest_error", 1, "-", (), "largest error estimate of an accepted step, in tolerances (0: a fixed step)"),
    ],
)
"""The float vector the loop reports into."""
_E = EVENTS.at
_ACC = ACCUMULATORS.at

_OK = STATUS.OK
_CONSTRAINT = STATUS.CONSTRAINT_VIOLATED
_DIVERGED = STATUS.DIVERGED
_NONFINITE = STATUS.NONFINITE
_OVERFLOW = STATUS.NUSSBAUM_OVERFLOW
_STEP = STATUS.STEP_SIZE

# ---- the Dormand-Prince 5(4) tableau and its dense output (Hairer, Norsett, Wanner, Solving ODEs I, II.5)
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1, _E3, _E4, _E5, _E6, _E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0,
                                -1.0 / 40.0)  # fmt: skip
_D1, _D3, _D4 = -12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0, -10690763975.0 / 1880347072.0
_D5, _D6, _D7 = 701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0


# ---- the Bogacki-Shampine 3(2) pair (FSAL, 3 evaluations per step); dense output: cubic Hermite
_BS_C2, _BS_C3 = 0.5, 0.75
_BS_B1, _BS_B2, _BS_B3 = 2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0
_BS_E1, _BS_E2, _BS_E3, _BS_E4 = 5.0 / 72.0, -1.0 / 12.0, -1.0 / 9.0, 1.0 / 8.0  # 3rd minus 2nd order


# ---- ROS34PW2 (Rang, Angermann, BIT Numer. Math. 45 (2005) 761-787, Table 4.3), in the form
#   (I - h gamma J) k_i = h f(t + c_i h, x + sum_j a_ij k_j) + h J sum_j g_ij k_j,   x_new = x + sum_i b_i k_i
RW_GAMMA = 4.3586652150845900e-01
RW_A = np.array([[0.0, 0.0, 0.0, 0.0],
                 [8.7173304301691801e-01, 0.0, 0.0, 0.0],
                 [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
                 [0.0, 0.0, 1.0, 0.0]])  # fmt: skip
RW_G = np.array([[0.0, 0.0, 0.0, 0.0],
                 [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
                 [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
                 [2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01, 0.0]])  # fmt: skip
RW_B = np.array([2.4212380706095346e-01, -1.2232505839045147e00, 1.5452602553351020e00, 4.3586652150845900e-01])
RW_BHAT = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01])
RW_C = RW_A.sum(axis=1)


def record_capacity(opts: np.ndarray) -> int:
    """Rows to allocate for the recording of a run with options ``opts`` (the grid, the end and a failure)."""
    span = opts[_O.t_end] - opts[_O.t0]
    if int(opts[_O.method]) == _RK4:
        n_steps = int(round(span / opts[_O.dt]))
        return n_steps // int(opts[_O.record_every]) + 3
    return int(math.floor(span / opts[_O.record_dt] + 1e-9)) + 4


def workspace(nx: int, n_sig: int) -> Workspace:
    """The scratch arrays :func:`integrate` takes as ``ws``.

    Parameters
    ----------
    nx : int
        Size of the closed-loop state.
    n_sig : int
        Number of recorded signals.

    Returns
    -------
    Workspace
        ``x``, ``xn``, ``xs`` (nx each), ``K`` (7, nx), ``R`` (5, nx), ``sig``, ``sig_n``, ``sig_s`` (n_sig each),
        and for ``rosw`` ``Kw`` (4, nx) (its stage increments), ``Jc`` (nx, nx) (the Jacobian columns of the implicit
        states), ``W`` (nx, nx) (the LU of their block), ``piv``, ``kS``, ``gS`` (nx each: its pivots and two
        vectors over the implicit states) and ``jac_due`` (1: the columns are to be refreshed).
    """
    return Workspace(np.empty(nx), np.empty(nx), np.empty(nx), np.empty((7, nx)), np.empty((5, nx)), np.empty(n_sig),
                     np.empty(n_sig), np.empty(n_sig), np.empty((4, nx)), np.empty((nx, nx)), np.empty((nx, nx)),
                     np.empty(nx), np.empty(nx), np.empty(nx), np.ones(1, dtype=np.bool_))  # fmt: skip


# ---- checks ------------------------------------------------------------------------------------------------
@register_jitable
def _first_outside(x: np.ndarray, lim: np.ndarray) -> int:
    """The first of V, h, gamma, alpha, Q outside the open box ``lim`` (5, 2), or -1 (NaN is not outside)."""
    for c in range(5):
        if x[c] <= lim[c, 0] or x[c] >= lim[c, 1]:
            return c
    return -1


@register_jitable
def _nearest_bound(x: np.ndarray, box: np.ndarray, frac: float) -> int:
    """The state of V, h, gamma, alpha, Q nearest a bound of its box, if nearer than ``frac`` of the box width; -1 else."""
    best = frac
    c_best = -1
    for c in range(5):
        w = box[c, 1] - box[c, 0]
        d = min(x[c] - box[c, 0], box[c, 1] - x[c]) / w
        if d < best:
            best = d
            c_best = c
    return c_best


@register_jitable
def _check(x: np.ndarray, xmax: np.ndarray, box: np.ndarray, env: np.ndarray) -> tuple[int, int]:
    """(status, state index) of a state: non-finite, |x_j| > xmax_j, outside the envelope, outside the box."""
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return _NONFINITE, j
    for j in range(x.shape[0]):
        if abs(x[j]) > xmax[j]:
            return _OVERFLOW, j
    for c in range(5):
        if not (env[c, 0] < x[c] < env[c, 1]):
            return _DIVERGED, c
    for c in range(5):
        if not (box[c, 0] < x[c] < box[c, 1]):
            return _CONSTRAINT, c
    return _OK, -1


@register_jitable
def _violated(st: int, j: int, v: float, flight: Any) -> bool:
    """Whether value ``v`` of state ``j`` violates the condition that gave status ``st`` (the flight's limits)."""
    xmax, box, env = flight.xmax, flight.box, flight.env
    if st == _OVERFLOW:
        return abs(v) > xmax[j]
    if st == _DIVERGED:
        return not (env[j, 0] < v < env[j, 1])
    return not (box[j, 0] < v < box[j, 1])


@register_jitable
def _earliest(R: np.ndarray, xn: np.ndarray, flight: Any, with_box: bool, rel: float) -> tuple[float, int, int]:
    """(s, status, state index) of the earliest limit of the flight the last step crossed (overflow, envelope, box
    when ``with_box``); (2, OK, -1) when none. Ties go to the check listed first."""
    xmax, box, env = flight.xmax, flight.box, flight.env
    s_first = 2.0
    st_first = _OK
    j_first = -1
    for j in range(xn.shape[0]):
        if abs(xn[j]) > xmax[j]:
            s = _crossing(R, _OVERFLOW, j, flight, rel)
            if s < s_first:
                s_first, st_first, j_first = s, _OVERFLOW, j
    for c in range(5):
        if not (env[c, 0] < xn[c] < env[c, 1]):
            s = _crossing(R, _DIVERGED, c, flight, rel)
            if s < s_first:
                s_first, st_first, j_first = s, _DIVERGED, c
    if with_box:
        for c in range(5):
            if not (box[c, 0] < xn[c] < box[c, 1]):
                s = _crossing(R, _CONSTRAINT, c, flight, rel)
                if s < s_first:
                    s_first, st_first, j_first = s, _CONSTRAINT, c
    return s_first, st_first, j_first


# ---- recording and dense output -----------------------------------------------------------------------
@register_jitable
def _record(rec: Any, i: int, t: float, x: np.ndarray, sig: np.ndarray) -> None:
    """Row ``i`` of the recording: time, state and signals."""
    rec.t[i] = t
    for j in range(x.shape[0]):
        rec.x[i, j] = x[j]
    for j in range(sig.shape[0]):
        rec.sig[i, j] = sig[j]


@register_jitable
def _dense(R: np.ndarray, s: float, out: np.ndarray) -> None:
    """The DOPRI5 dense output at fraction ``s`` of the last step (Hairer's CONTD5)."""
    s1 = 1.0 - s
    for j in range(out.shape[0]):
        out[j] = R[0, j] + s * (R[1, j] + s1 * (R[2, j] + s * (R[3, j] + s1 * R[4, j])))


@register_jitable
def _dense_one(R: np.ndarray, s: float, j: int) -> float:
    s1 = 1.0 - s
    return R[0, j] + s * (R[1, j] + s1 * (R[2, j] + s * (R[3, j] + s1 * R[4, j])))


@register_jitable
def _crossing(R: np.ndarray, st: int, j: int, flight: Any, rel: float) -> float:
    """The fraction s of the last step where state j first violates the condition of ``st`` (bisection on
    the dense output; inside at s = 0, violated at s = 1), to ``rel``."""
    lo = 0.0
    hi = 1.0
    while hi - lo > rel:
        mid = 0.5 * (lo + hi)
        if _violated(st, j, _dense_one(R, mid, j), flight):
            hi = mid
        else:
            lo = mid
    return hi


@register_jitable
def no_jumps(t: float, x: np.ndarray, model: object) -> bool:
    """A closed loop without discrete events."""
    return False


# ---- one step of each pair ----------------------------------------------------------------------------
@register_jitable
def _try_dopri5(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """One DOPRI5 step from (t, ws.x) with ws.K[0] = f(t, x): ws.xn, K[1..6] (K[6] = f(t_new, xn), its signals in
    ``ws.sig_n``); returns (the RMS error over the tolerances, the first state outside the box in a stage or -1)."""
    model, atol, rtol, box = flight.model, flight.atol, flight.opts[_O.rtol], flight.box
    x, K, xs, xn, sig_s, sig_n = ws.x, ws.K, ws.xs, ws.xn, ws.sig_s, ws.sig_n
    nx = x.shape[0]
    for j in range(nx):
        xs[j] = x[j] + h * _A21 * K[0, j]
    stage_box = _first_outside(xs, box)
    rhs(t + _C2 * h, xs, model, K[1], sig_s)
    for j in range(nx):
        xs[j] = x[j] + h * (_A31 * K[0, j] + _A32 * K[1, j])
    if stage_box < 0:
        stage_box = _first_outside(xs, box)
    rhs(t + _C3 * h, xs, model, K[2], sig_s)
    for j in range(nx):
        xs[j] = x[j] + h * (_A41 * K[0, j] + _A42 * K[1, j] + _A43 * K[2, j])
    if stage_box < 0:
        stage_box = _first_outside(xs, box)
    rhs(t + _C4 * h, xs, model, K[3], sig_s)
    for j in range(nx):
        xs[j] = x[j] + h * (_A51 * K[0, j] + _A52 * K[1, j] + _A53 * K[2, j] + _A54 * K[3, j])
    if stage_box < 0:
        stage_box = _first_outside(xs, box)
    rhs(t + _C5 * h, xs, model, K[4], sig_s)
    for j in range(nx):
        xs[j] = x[j] + h * (_A61 * K[0, j] + _A62 * K[1, j] + _A63 * K[2, j] + _A64 * K[3, j] + _A65 * K[4, j])
    if stage_box < 0:
        stage_box = _first_outside(xs, box)
    rhs(t + h, xs, model, K[5], sig_s)
    for j in range(nx):
        xn[j] = x[j] + h * (_B1 * K[0, j] + _B3 * K[2, j] + _B4 * K[3, j] + _B5 * K[4, j] + _B6 * K[5, j])
    if stage_box < 0:
        stage_box = _first_outside(xn, box)
    rhs(t_new, xn, model, K[6], sig_n)
    s2 = 0.0
    for j in range(nx):
        e = h * (_E1 * K[0, j] + _E3 * K[2, j] + _E4 * K[3, j] + _E5 * K[4, j] + _E6 * K[5, j] + _E7 * K[6, j])
        sk = atol[j] + rtol * max(abs(x[j]), abs(xn[j]))
        s2 += (e / sk) * (e / sk)
    return math.sqrt(s2 / nx), stage_box


@register_jitable
def _try_bs3(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """One Bogacki-Shampine step, as :func:`_try_dopri5` (K[3] = f(t_new, xn))."""
    model, atol, rtol, box = flight.model, flight.atol, flight.opts[_O.rtol], flight.box
    x, K, xs, xn, sig_s, sig_n = ws.x, ws.K, ws.xs, ws.xn, ws.sig_s, ws.sig_n
    nx = x.shape[0]
    for j in range(nx):
        xs[j] = x[j] + h * _BS_C2 * K[0, j]
    stage_box = _first_outside(xs, box)
    rhs(t + _BS_C2 * h, xs, model, K[1], sig_s)
    for j in range(nx):
        xs[j] = x[j] + h * _BS_C3 * K[1, j]
    if stage_box < 0:
        stage_box = _first_outside(xs, box)
    rhs(t + _BS_C3 * h, xs, model, K[2], sig_s)
    for j in range(nx):
        xn[j] = x[j] + h * (_BS_B1 * K[0, j] + _BS_B2 * K[1, j] + _BS_B3 * K[2, j])
    if stage_box < 0:
        stage_box = _first_outside(xn, box)
    rhs(t_new, xn, model, K[3], sig_n)
    s2 = 0.0
    for j in range(nx):
        e = h * (_BS_E1 * K[0, j] + _BS_E2 * K[1, j] + _BS_E3 * K[2, j] + _BS_E4 * K[3, j])
        sk = atol[j] + rtol * max(abs(x[j]), abs(xn[j]))
        s2 += (e / sk) * (e / sk)
    return math.sqrt(s2 / nx), stage_box


@register_jitable
def _lu_solve(W: np.ndarray, m: int, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve (LU of :func:`_lu`) x = b in place for the first m elements of ``b``."""
    for i in range(m):
        p = int(piv[i])
        if p != i:
            b[i], b[p] = b[p], b[i]
        for k in range(i):
            b[i] -= W[i, k] * b[k]
    for i in range(m - 1, -1, -1):
        for k in range(i + 1, m):
            b[i] -= W[i, k] * b[k]
        b[i] /= W[i, i]


@register_jitable
def _lu(W: np.ndarray, m: int, piv: np.ndarray) -> None:
    """LU with partial pivoting of W[:m, :m] in place (Doolittle, rows swapped as they go; pivots in ``piv``)."""
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(W[i, k]) > abs(W[p, k]):
                p = i
        piv[k] = p
        if p != k:
            for j in range(m):
                W[k, j], W[p, j] = W[p, j], W[k, j]
        for i in range(k + 1, m):
            W[i, k] /= W[k, k]
            for j in range(k + 1, m):
                W[i, j] -= W[i, k] * W[k, j]


@register_jitable
def _try_rosw(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """One ROS34PW2 step from (t, ws.x) with ws.K[0] = f(t, x), linearly implicit in the states ``flight.stiff``:
    ws.xn, K[6] = f(t_new, xn) (its signals in ``ws.sig_n``), the increments in ``ws.Kw``; when ``ws.jac_due[0]`` is set,
    first the Jacobian columns of the implicit states by forward differences (relative perturbation
    ``opts.jac_delta``) into ``ws.Jc``. Returns as :func:`_try_dopri5`, and the evaluations it made.

    With J the matrix whose columns ``stiff`` are those of ``Jc`` (zero elsewhere), the stage equation
    (I - h gamma J) k = r splits: k_S = (I - h gamma J_SS)^-1 r_S on the implicit states, then
    k_N = r_N + h gamma J_NS k_S on the others (J has no columns there).
    """
    model, atol, rtol, box = flight.model, flight.atol, flight.opts[_O.rtol], flight.box
    stiff, delta = flight.stiff, flight.opts[_O.jac_delta]
    x, K, xs, xn, sig_s, sig_n = ws.x, ws.K, ws.xs, ws.xn, ws.sig_s, ws.sig_n
    Kw, Jc, W, piv, kS, gS, due = ws.Kw, ws.Jc, ws.W, ws.piv, ws.kS, ws.gS, ws.jac_due
    nx = x.shape[0]
    m = stiff.shape[0]
    nf = 0
    if due[0]:
        for a in range(m):
            c = stiff[a]
            d = delta * max(1.0, abs(x[c]))
            for j in range(nx):
                xs[j] = x[j]
            xs[c] = x[c] + d
            rhs(t, xs, model, K[5], sig_s)
            nf += 1
            for j in range(nx):
                Jc[j, a] = (K[5, j] - K[0, j]) / d
        due[0] = False
    hg = h * RW_GAMMA
    for a in range(m):
        for b in range(m):
            W[a, b] = (1.0 if a == b else 0.0) - hg * Jc[stiff[a], b]
    _lu(W, m, piv)
    stage_box = -1
    for i in range(4):
        if i == 0:
            for j in range(nx):
                Kw[0, j] = h * K[0, j]
        else:
            for j in range(nx):
                acc = x[j]
                for q in range(i):
                    acc += RW_A[i, q] * Kw[q, j]
                xs[j] = acc
            if stage_box < 0:
                stage_box = _first_outside(xs, box)
            rhs(t + RW_C[i] * h, xs, model, K[5], sig_s)
            nf += 1
            for j in range(nx):
                Kw[i, j] = h * K[5, j]
            for a in range(m):  # + h J sum_q g_iq k_q: only the implicit states' columns
                g = 0.0
                for q in range(i):
                    g += RW_G[i, q] * Kw[q, stiff[a]]
                gS[a] = h * g
            for a in range(m):
                if gS[a] != 0.0:
                    for j in range(nx):
                        Kw[i, j] += Jc[j, a] * gS[a]
        for a in range(m):
            kS[a] = Kw[i, stiff[a]]
        _lu_solve(W, m, piv, kS)
        for a in range(m):
            for j in range(nx):
                Kw[i, j] += hg * Jc[j, a] * kS[a]
        for a in range(m):
            Kw[i, stiff[a]] = kS[a]
    for j in range(nx):
        xn[j] = x[j] + RW_B[0] * Kw[0, j] + RW_B[1] * Kw[1, j] + RW_B[2] * Kw[2, j] + RW_B[3] * Kw[3, j]
    if stage_box < 0:
        stage_box = _first_outside(xn, box)
    rhs(t_new, xn, model, K[6], sig_n)
    nf += 1
    s2 = 0.0
    for j in range(nx):
        e = 0.0
        for q in range(4):
            e += (RW_B[q] - RW_BHAT[q]) * Kw[q, j]
        sk = atol[j] + rtol * max(abs(x[j]), abs(xn[j]))
        s2 += (e / sk) * (e / sk)
    return math.sqrt(s2 / nx), stage_box, nf


@register_jitable
def _step_dopri5(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """:func:`_try_dopri5` and its 6 new evaluations (the shape :func:`_adaptive_with` calls)."""
    err, stage_box = _try_dopri5(rhs, flight, t, h, t_new, ws)
    return err, stage_box, 6


@register_jitable
def _step_bs3(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """:func:`_try_bs3` and its 3 new evaluations."""
    err, stage_box = _try_bs3(rhs, flight, t, h, t_new, ws)
    return err, stage_box, 3


@register_jitable
def _step_any(rhs, flight, t, h, t_new, ws):  # fmt: skip
    """The step of the pair ``opts.method`` names (one driver for the three pairs: :func:`integrate`)."""
    method = int(flight.opts[_O.method])
    if method == _DOPRI5:
        return _step_dopri5(rhs, flight, t, h, t_new, ws)
    if method == _BS3:
        return _step_bs3(rhs, flight, t, h, t_new, ws)
    return _try_rosw(rhs, flight, t, h, t_new, ws)


@register_jitable
def _dense_coefficients(method: int, h: float, x: np.ndarray, xn: np.ndarray, K: np.ndarray, R: np.ndarray) -> None:
    """The interpolant of the last step in the form of :func:`_dense`: cubic Hermite (every method), plus
    DOPRI5's 4th-order correction (Hairer's CONTD5)."""
    last = 3 if method == _BS3 else 6
    for j in range(x.shape[0]):
        ydiff = xn[j] - x[j]
        bspl = h * K[0, j] - ydiff
        R[0, j] = x[j]
        R[1, j] = ydiff
        R[2, j] = bspl
        R[3, j] = ydiff - h * K[last, j] - bspl
        if method == _DOPRI5:
            R[4, j] = h * (_D1 * K[0, j] + _D3 * K[2, j] + _D4 * K[3, j] + _D5 * K[4, j] + _D6 * K[5, j]
                           + _D7 * K[6, j])  # fmt: skip
        else:
            R[4, j] = 0.0


# ---- the loop ------------------------------------------------------------------------------------------
@register_jitable
def integrate(rhs, jumps, history, flight, rec, ws) -> int:
    """Integrate ``x' = rhs(t, x)`` from ``opts.t0`` to ``opts.t_end``, recording, accumulating and checking.

    Parameters
    ----------
    rhs : function
        ``rhs(t, x, model, xdot, sig)`` writes x' into ``xdot`` and the recorded signals into ``sig``.
    jumps : function
        ``jumps(t, x, model) -> bool`` may change the state after an accepted step (a discrete event of the
        controller, such as a supervisory sign flip) and says whether it did; :func:`no_jumps` for none.
    history : function
        ``history(t, x, sig, model, False)`` is told every accepted point (after its jumps) and its signals
        (the delays of :mod:`hfvlab.sim.hardware` keep them); ``history(t0, x0, sig, model, True)`` before the
        first evaluation forgets an earlier run's.
    flight : Flight
        The closed loop's arrays (``model``, passed to ``rhs`` unchanged), the initial state ``x0``, the options
        ``opts`` (:data:`OPTIONS`), the tolerances ``atol`` and the limits ``xmax``, ``box``, ``env``
        (:class:`hfvlab.sim.bundles.Flight`).
    rec : Recording
        Output: the records ``t``, ``x``, ``sig`` (n rows from :func:`record_capacity`), the metric accumulators
        ``acc`` (zero on entry, :func:`hfvlab.metrics.accumulate`) and the events ``ev`` (:data:`EVENTS`)
        (:class:`hfvlab.sim.bundles.Recording`).
    ws : Workspace
        Scratch arrays by name, from :func:`workspace` (:class:`hfvlab.sim.bundles.Workspace`).

    Returns
    -------
    int
        The status code (:class:`hfvlab.sim.result.Status`).
    """
    if int(flight.opts[_O.method]) == _RK4:
        return _rk4(rhs, jumps, history, flight, rec, ws)
    return _adaptive_any(rhs, jumps, history, flight, rec, ws)


@register_jitable
def _finish(ev: np.ndarray, status: int, fail: tuple, viol: tuple, counts: tuple, largest: float) -> int:
    """Report into ``ev``: the status, the failure (t, state), the first violation (t, state), the counts (rows
    recorded, steps, rejected, evaluations of the steps, evaluations for the output) and the largest error estimate
    of an accepted step (in tolerances); returns the status."""
    fail_t, fail_j = fail
    viol_t, viol_j = viol
    nrec, steps, rejected, nfev, nout = counts
    ev[_E.largest_error] = largest
    if status == _OK and viol_j >= 0:
        status = _CONSTRAINT
    ev[_E.status] = status
    ev[_E.fail_t] = fail_t
    ev[_E.fail_index] = fail_j
    ev[_E.viol_t] = viol_t
    ev[_E.viol_index] = viol_j
    ev[_E.n_rec] = nrec
    ev[_E.steps] = steps
    ev[_E.rejected] = rejected
    ev[_E.nfev] = nfev
    ev[_E.nfev_output] = nout
    return status


@register_jitable
def _rk4(rhs, jumps, history, flight, rec, ws):
    """Classical RK4 at the fixed step ``opts.dt``, recording every ``opts.record_every`` steps (D8).

    A step whose new state fails a check ends the run there (time t0 + (k + 1) dt); the last good state
    and the state reached are the last two records. A step whose stages left the box and gave NaN is a
    constraint violation when the run stops at violations (the barrier laws are undefined outside).
    """
    model, x0, opts, xmax, box, env = flight.model, flight.x0, flight.opts, flight.xmax, flight.box, flight.env
    acc, ev = rec.acc, rec.ev
    x, xn, xs, K, sig, sig_s = ws.x, ws.xn, ws.xs, ws.K, ws.sig, ws.sig_s
    nx = x0.shape[0]
    for j in range(nx):
        x[j] = x0[j]
    t0 = opts[_O.t0]
    dt = opts[_O.dt]
    n_steps = int(round((opts[_O.t_end] - t0) / dt))
    every = int(opts[_O.record_every])
    stop = opts[_O.stop_on_violation] != 0.0
    half = 0.5 * dt
    sixth = dt / 6.0
    nrec = 0
    status = _OK
    fail_t = math.nan
    fail_j = -1
    viol_t = math.nan
    viol_j = -1
    failed = False
    nfev = 0
    steps = 0
    for k in range(n_steps + 1):
        t = t0 + k * dt
        stage_box = -1
        done = False
        for stage in range(4):
            if stage == 0:
                if k == 0:
                    history(t, x, sig, model, True)  # forget an earlier run's history before the first evaluation
                rhs(t, x, model, K[0], sig)
                nfev += 1
                history(t, x, sig, model, False)
                if not failed:
                    accumulate(acc, k == 0, t, sig[LS.e_V], sig[LS.e_h], sig[LS.Phi], sig[LS.de], x, box)
                if k % every == 0 or k == n_steps or failed:
                    _record(rec, nrec, t, x, sig)
                    nrec += 1
                if k == n_steps or failed:
                    done = True
                    break
            else:
                c = dt if stage == 3 else half
                for j in range(nx):
                    xs[j] = x[j] + c * K[stage - 1, j]
                if stage_box < 0:
                    stage_box = _first_outside(xs, box)
                rhs(t + c, xs, model, K[stage], sig_s)
                nfev += 1
        if done:
            break
        for j in range(nx):
            xn[j] = x[j] + sixth * (K[0, j] + 2.0 * K[1, j] + 2.0 * K[2, j] + K[3, j])
        steps += 1
        st, ch = _check(xn, xmax, box, env)
        if st == _NONFINITE and stage_box >= 0 and stop:
            st, ch = _CONSTRAINT, stage_box  # an RK stage left the box, where the barrier laws are undefined
        if st == _CONSTRAINT and not stop:
            if viol_j < 0:
                viol_t = t + dt
                viol_j = ch
            st = _OK
        if st != _OK:
            # keep the last good state (x); the state reached is recorded at the next pass, then stop
            if k % every != 0:
                _record(rec, nrec, t, x, sig)
                nrec += 1
            status = st
            fail_t = t + dt
            fail_j = ch
            failed = True
        for j in range(nx):
            x[j] = xn[j]
        if not failed:
            jumps(t + dt, x, model)  # the controller's discrete events, at the step's end
    return _finish(ev, status, (fail_t, fail_j), (viol_t, viol_j), (nrec, steps, 0, nfev, 0), 0.0)


def _adaptive_with(try_step: Any) -> Any:
    """The accuracy-controlled driver around the step ``try_step`` (:func:`_step_dopri5`, :func:`_step_bs3`,
    :func:`_try_rosw`, or :func:`_step_any` for all three), which returns the error estimate, the first state outside
    the box in a stage and the evaluations made: a driver per pair for the loops that are compiled per method
    (:data:`DRIVERS`)."""

    def adaptive(rhs, jumps, history, flight, rec, ws):  # fmt: skip
        """An embedded pair (``try_step``: DOPRI5, BS3 or ROSW; ``opts.method`` says which, for its order and its dense
        output) with error control per state, PI step control, breakpoints, dense output and events."""
        model, x0, opts = flight.model, flight.x0, flight.opts
        xmax, box, env = flight.xmax, flight.box, flight.env
        rec_t, acc, ev = rec.t, rec.acc, rec.ev
        x, xn, xs, K, R, sig, sig_n, sig_s, due = ws.x, ws.xn, ws.xs, ws.K, ws.R, ws.sig, ws.sig_n, ws.sig_s, ws.jac_due
        nx = x0.shape[0]
        t0 = opts[_O.t0]
        t_end = opts[_O.t_end]
        h_max = opts[_O.h_max]
        h_min = opts[_O.h_min]
        event_tol = opts[_O.event_tol]
        safe = opts[_O.safety]
        beta = opts[_O.pi_beta]
        max_steps = int(opts[_O.max_steps])
        record_dt = opts[_O.record_dt]
        stop = opts[_O.stop_on_violation] != 0.0
        method = int(opts[_O.method])
        order = 4 if method == _DOPRI5 else 2  # of the error estimate
        last = 3 if method == _BS3 else 6  # the stage that is the next step's first (FSAL)
        jac_every = int(opts[_O.jac_every])
        jac_age = 0
        due[0] = True  # the implicit method's Jacobian columns are due
        max_rate = opts[_O.max_step_rate]
        stiff_window = opts[_O.stiff_window]
        expo1 = 1.0 / (order + 1) - 0.75 * beta
        facc1 = 5.0  # 1/fac1: the step shrinks at most 5x ...
        facc2 = 0.1  # 1/fac2: ... and grows at most 10x
        t_eps = 1e-12 * max(1.0, abs(t_end))

        for j in range(nx):
            x[j] = x0[j]
        t = t0
        history(t, x, sig, model, True)  # forget an earlier run's history before the first evaluation
        rhs(t, x, model, K[0], sig)
        history(t, x, sig, model, False)
        nfev = 1
        nout = 0
        accumulate(acc, True, t, sig[LS.e_V], sig[LS.e_h], sig[LS.Phi], sig[LS.de], x, box)
        _record(rec, 0, t, x, sig)
        nrec = 1
        j_rec = 1  # the next record is at t0 + j_rec record_dt
        status = _OK
        fail_t = math.nan
        fail_j = -1
        viol_t = math.nan
        viol_j = -1
        steps = 0
        rejected = 0
        largest = 0.0  # the largest error estimate of an accepted step
        h = min(opts[_O.dt], h_max)
        facold = 1e-4
        last_rejected = False
        located = False  # the failure's state was recorded from the dense output
        recent = 0.0  # steps over the last ~stiff_window seconds of flight (exponentially weighted)
        while t_end - t > t_eps:
            if steps + rejected >= max_steps or recent > max_rate * stiff_window:
                status, fail_t, fail_j = _STEP, t, -1  # too stiff for an explicit method, or out of budget
                break
            # the step ends on the horizon or on a breakpoint when it would cross one
            t_stop = t_end
            for b in range(2):
                tb = opts[_O.breaks + b]
                if t + t_eps < tb < t_stop:
                    t_stop = tb
            hit = t + h >= t_stop - t_eps
            if hit:
                h = t_stop - t
            t_new = t_stop if hit else t + h
            err, stage_box, nf = try_step(rhs, flight, t, h, t_new, ws)
            nfev += nf
            if not (err <= 1.0):  # rejected (NaN: a stage left the domain of the right-hand side, or overflowed)
                if stop and stage_box >= 0 and not math.isfinite(err) and h <= event_tol:
                    # the laws are undefined outside the box (a barrier controller): the crossing is bracketed
                    status, fail_t, fail_j = _CONSTRAINT, t + h, stage_box
                    break
                if h <= h_min:
                    # the step cannot be made small enough: a state reaching its bound under a barrier controller
                    # (whose closed loop is singular there), a non-finite value, or a step-size failure
                    c = _nearest_bound(x, box, 1e-3) if stop else -1
                    st, ch = _check(xn, xmax, box, env)
                    if c >= 0:
                        status, fail_t, fail_j = _CONSTRAINT, t + h, c
                    elif st == _NONFINITE and not math.isfinite(err):
                        status, fail_t, fail_j = _NONFINITE, t + h, ch
                    else:
                        status, fail_t, fail_j = _STEP, t, -1
                    break
                if math.isfinite(err):
                    h = h / min(facc1, err**expo1 / safe)
                else:
                    h *= 0.25
                rejected += 1
                last_rejected = True
                due[0] = True  # a rejected step refreshes the implicit method's Jacobian columns
                continue
            fac11 = err**expo1
            largest = max(largest, err)
            # ---- accepted: dense output over [t, t_new]
            _dense_coefficients(method, h, x, xn, K, R)
            steps += 1
            recent = recent * math.exp(-h / stiff_window) + 1.0
            # ---- events inside the step: the earliest crossing of a limit, located on the dense output
            s_end = 1.0
            end_status = _OK
            rel = event_tol / h
            st, ch = _check(xn, xmax, box, env)
            if st == _NONFINITE:  # (a finite error estimate rules this out; kept as a guard)
                status, fail_t, fail_j = _NONFINITE, t_new, ch
                break
            if st != _OK:
                s1, st1, j1 = _earliest(R, xn, flight, True, rel)
                if st1 == _CONSTRAINT and not stop:
                    if viol_j < 0:
                        viol_t, viol_j = t + s1 * h, j1
                    s1, st1, j1 = _earliest(R, xn, flight, False, rel)  # only these end the run now
                if st1 != _OK:
                    s_end, end_status, fail_j = s1, st1, j1
            t_fail = t + s_end * h if end_status != _OK else t_new
            # ---- records on the grid inside (t, t_fail]
            while True:
                tr = t0 + j_rec * record_dt
                if tr > t_fail + t_eps or nrec >= rec_t.shape[0] - 2:
                    break
                if abs(tr - t_new) <= t_eps and end_status == _OK:
                    _record(rec, nrec, t_new, xn, sig_n)
                else:
                    _dense(R, (tr - t) / h, xs)
                    rhs(tr, xs, model, K[5], sig_s)
                    nout += 1
                    _record(rec, nrec, tr, xs, sig_s)
                nrec += 1
                j_rec += 1
            if end_status != _OK:
                # the state at the failure, on the dense output, is the last record
                _dense(R, s_end, xs)
                rhs(t_fail, xs, model, K[5], sig_s)
                nout += 1
                accumulate(acc, False, t_fail, sig_s[LS.e_V], sig_s[LS.e_h], sig_s[LS.Phi], sig_s[LS.de], xs, box)
                if nrec == 0 or rec_t[nrec - 1] < t_fail - t_eps:
                    _record(rec, nrec, t_fail, xs, sig_s)
                    nrec += 1
                status, fail_t = end_status, t_fail
                located = True
                break
            accumulate(acc, False, t_new, sig_n[LS.e_V], sig_n[LS.e_h], sig_n[LS.Phi], sig_n[LS.de], xn, box)
            # ---- advance (first same as last: K[6] is the next step's K[0])
            t = t_new
            for j in range(nx):
                x[j] = xn[j]
                K[0, j] = K[last, j]
            for j in range(sig.shape[0]):
                sig[j] = sig_n[j]
            jac_age += 1
            if jac_age >= jac_every:
                due[0] = True
                jac_age = 0
            if jumps(t, x, model):  # a discrete event of the controller: the derivative there is new
                rhs(t, x, model, K[0], sig)
                nfev += 1
                due[0] = True
            history(t, x, sig, model, False)
            # ---- the next step: PI control (Hairer's DOPRI5, Lund stabilisation)
            fac = fac11 / facold**beta
            fac = max(facc2, min(facc1, fac / safe))
            h_new = h / fac
            if last_rejected:
                h_new = min(h_new, h)
            facold = max(err, 1e-4)
            last_rejected = False
            h = min(h_new, h_max)
        if not located and (nrec == 0 or rec_t[nrec - 1] < t - t_eps):
            # the end of the horizon, or the last good state before a failure that was not located on the dense output
            _record(rec, nrec, t, x, sig)
            nrec += 1
        return _finish(ev, status, (fail_t, fail_j), (viol_t, viol_j), (nrec, steps, rejected, nfev, nout), largest)

    adaptive.__name__ = adaptive.__qualname__ = f"adaptive_{try_step.__name__.split('_')[-1]}"
    return register_jitable(adaptive)


_adaptive_any = _adaptive_with(_step_any)
rk4 = _rk4
"""Fixed-step RK4 (:func:`integrate` with ``method`` rk4), a loop of its own."""
dopri5 = _adaptive_with(_step_dopri5)
"""The DOPRI5 driver (:func:`integrate` with ``method`` dopri5, which ``auto`` is)."""
bs3 = _adaptive_with(_step_bs3)
"""The BS3 driver."""
rosw = _adaptive_with(_try_rosw)
"""The ROS34PW2 driver."""
DRIVERS = {"rk4": rk4, "dopri5": dopri5, "bs3": bs3, "rosw": rosw}
"""One loop per method, by name (:data:`METHODS`): a plug-in's compiled loop has one entry per method, compiled the
first time it is flown (the adaptive driver is most of a plug-in loop's compilation, and a plug-in flown at the
paper's fixed step does not need it). The family's loop is one entry, :func:`integrate` (it flies every method in the
reproduction; one entry per method would optimise the whole law once per entry)."""
