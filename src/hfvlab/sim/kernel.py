"""The compiled closed loop: plant + reference filters + controller family, fixed-step RK4.

A deliberately boring kernel: flat float arrays in, a status code out. It implements the same
equations as the readable controller of :mod:`hfvlab.control.family` and the plant of
:mod:`hfvlab.plant.dynamics` (a test holds the two to ~1e-10 over a run). Compilation is cached on
disk by Numba; :func:`ensure_fresh_cache` discards cached machine code when any source file it was
compiled from has changed (Numba itself only watches this file).

Status codes: see :class:`hfvlab.sim.result.Status`. The kernel is compiled with IEEE division
semantics (``error_model="numpy"``): a division by zero gives inf or NaN, which the checks after each
step report as NONFINITE (or as a constraint violation when an RK stage left the box).

The kernel allocates nothing: its scratch arrays come from :func:`workspace`, so it is compiled
without Numba's reference-counted runtime (``_nrt=False``). With the runtime on, every array passed
between the inlined blocks is reference-counted with atomic instructions, which cost ~40 % of an
evaluation of the closed loop (docs/simulation.md, "Speed").
"""

from __future__ import annotations

import hashlib
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numba.core.errors import NumbaIRAssumptionWarning

from ..control.blocks.barrier import beta
from ..control.blocks.lanes import fuzzy_lanes, nussbaum_lanes, padded_rules
from ..control.blocks.nussbaum import NUSSBAUM_NONE, NUSSBAUM_PROPOSED, nussbaum
from ..control.blocks.robust import dsc_rate, leakage, robust_term
from ..control.flat import (
    C_FZ_CENTER,
    C_FZ_INVHALF,
    C_GAMMA,
    C_HI,
    C_KAPPA,
    C_L,
    C_LEAK_A,
    C_LEAK_C,
    C_LEAK_CONST,
    C_LEAK_FLOOR,
    C_LO,
    C_NGAIN,
    C_OMEGA_MAX,
    C_RHO,
    C_SIGNS,
    C_TAU,
    C_UPS,
    C_WIDTH,
    I_BARRIER,
    I_INTEGRAL,
    I_LEAKAGE,
    I_NUSSBAUM,
    I_RULES,
    S_FILT,
    S_INT,
    S_OMEGA,
    S_PSI,
    S_UPS,
    S_W,
)
from ..plant.dynamics import rhs_into
from ..plant.perturbations import actuate
from ..reference import reference_rhs
from .layout import AUX, AUX_NAMES

# Inlining the fuzzy basis loops into the right-hand side trips one of Numba's internal "pedantic"
# SSA checks (a variable reported out of scope); the generated code is correct (the kernel is tested
# against the interpreted twin to ~1e-10), so the warning is silenced here rather than shown to users.
warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning)

# Compilation options of every kernel function: cached, IEEE division, and no reference-counted runtime
# (``_nrt`` is Numba's switch for it; it is not in Numba's type stubs, hence the untyped mapping).
_JIT: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": False, "fastmath": {"contract"}}
_JIT_INLINE: dict[str, Any] = {**_JIT, "inline": "always"}

# Offsets into the state read from KL (and the rule count) are masked with this: it tells the compiler
# that they are non-negative, which removes Python's negative-index wrap-around from every state access
# (~8 % of an evaluation). Offsets are far below it (the state has ~70 elements; rules <= 64).
_OFFSET_MASK = 0xFFFF

# status codes (mirrored by hfvlab.sim.result.Status)
ST_OK = 0
ST_CONSTRAINT = 1
ST_DIVERGED = 2
ST_NONFINITE = 3
ST_NUSSBAUM = 4

# channel codes: 0..4 = V, h, gamma, alpha, Q; 10 + i = omega_{i+1}; 100 + j = state element j
CH_OMEGA = 10
CH_STATE = 100

# aux indices: positions in hfvlab.sim.layout.AUX_NAMES (blocks such as N1..N4 are consecutive there)
X_PHI_CMD, X_DE_CMD, X_PHI, X_DE = AUX["Phi_cmd"], AUX["de_cmd"], AUX["Phi"], AUX["de"]
X_GCMD, X_ACMD, X_QCMD = AUX["gamma_cmd"], AUX["alpha_cmd"], AUX["Q_cmd"]
X_GCD, X_ACD, X_QCD = AUX["gamma_c_dot"], AUX["alpha_c_dot"], AUX["Q_c_dot"]
X_N1 = AUX["N1"]
X_SIGMA = AUX["sigma"]
X_BETA = AUX["beta_V"]
X_E = AUX["e_V"]
X_UD = AUX["phi_d"]
X_REF = AUX["V_r"]
X_BOX = AUX["box_exit"]
N_AUX = len(AUX_NAMES)

# accumulator indices
M_IAE_V, M_ITAE_V, M_ISE_V, M_IAE_H, M_ITAE_H, M_ISE_H = 0, 1, 2, 3, 4, 5
M_INT_PHI, M_TV_PHI, M_INT_DE, M_TV_DE = 6, 7, 8, 9
M_MIN_LO = 10
M_MIN_HI = 15
M_T_LAST = 20
M_PREV = 21  # previous |eV|, |eh|, Phi, de, t
N_ACC = 26
N_WORK = 8


@njit(**_JIT_INLINE)
def _fuzzy(c: int, m: int, work: np.ndarray, CP: np.ndarray, RULES: np.ndarray, p: int, inv_w: float,
           x: np.ndarray, w0: int, phi: np.ndarray) -> float:  # fmt: skip
    """phi = phi_c(work[:m]) (18) into ``phi``; returns W^_c . phi (p rules, 1/w = inv_w)."""
    c0 = C_FZ_CENTER + 6 * c
    h0 = C_FZ_INVHALF + 6 * c
    return fuzzy_lanes(work, m, CP, c0, h0, RULES, c, p, inv_w, x, w0, phi)


@njit(**_JIT_INLINE)
def _adapt(c: int, z: float, sigma: float, CP: np.ndarray, x: np.ndarray, xdot: np.ndarray, co: int,
           p: int, phi: np.ndarray) -> None:  # fmt: skip
    """W^' = Gamma z phi - sigma Gamma W^ and Psi^' = rho |z| - sigma rho Psi^ (26, 37, 42, 46, 50)."""
    G = CP[C_GAMMA + c]
    w0 = co + S_W + c * p
    for l in range(p):
        xdot[w0 + l] = G * z * phi[l] - sigma * G * x[w0 + l]
    r = CP[C_RHO + c]
    xdot[co + S_PSI + c] = r * abs(z) - sigma * r * x[co + S_PSI + c]


@njit(**_JIT_INLINE)
def _beta(on: int, c: int, xv: float, CP: np.ndarray) -> float:
    if on == 0:
        return 1.0
    return beta(xv, CP[C_LO + c], CP[C_HI + c])


@njit(**_JIT_INLINE)
def closed_loop_rhs(
    t: float, x: np.ndarray, P: np.ndarray, A: np.ndarray, RV: np.ndarray, RH: np.ndarray, CP: np.ndarray,
    CI: np.ndarray, RULES: np.ndarray, KL: np.ndarray, xdot: np.ndarray, aux: np.ndarray, work: np.ndarray,
    phi: np.ndarray,
) -> None:  # fmt: skip
    """Closed-loop derivative at (t, x) into ``xdot``; recorded signals into ``aux``.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (nx,)
        Closed-loop state [plant | reference V | reference h | controller] (:class:`~hfvlab.sim.layout.StateLayout`).
    P : ndarray
        Flat plant vector (:meth:`hfvlab.plant.Plant.pack`).
    A : ndarray, shape (8,)
        Flat actuator vector (:meth:`hfvlab.plant.Actuators.pack`).
    RV, RH : ndarray, shape (5,)
        Packed velocity and altitude reference filters (:meth:`hfvlab.reference.ReferenceFilter.pack`).
    CP, CI, RULES : ndarray
        Controller floats, ints and rule centres (:func:`hfvlab.control.flat.pack_controller`).
    KL : ndarray of int64, shape (7,)
        Layout vector (:meth:`~hfvlab.sim.layout.StateLayout.kernel_vector`).
    xdot : ndarray, shape (nx,)
        Output: x' of the closed loop.
    aux : ndarray, shape (N_AUX,)
        Output: the signals of :data:`hfvlab.sim.layout.AUX_NAMES` (commands, applied inputs, N_i, sigma,
        beta_x, errors, u_d, references, and the index of the first state outside its box, -1 when none or
        without the barrier).
    work : ndarray, shape (N_WORK,)
        Scratch for the fuzzy inputs.
    phi : ndarray, shape (padded_rules(p),)
        Scratch for the fuzzy basis vector (whole blocks of rules, :mod:`hfvlab.control.blocks.lanes`).

    References
    ----------
    Lv et al., control laws (25), (36), (41), (45), (49); adaptation (26), (37), (42), (46), (50);
    filters (31)-(33); plant (1)-(12).
    """
    rv = KL[1] & _OFFSET_MASK
    rvo = KL[2]
    rh = KL[3] & _OFFSET_MASK
    rho = KL[4]
    co = KL[5] & _OFFSET_MASK
    p = CI[I_RULES] & _OFFSET_MASK
    kind = CI[I_NUSSBAUM]
    bar = CI[I_BARRIER]
    integ = 1.0 if CI[I_INTEGRAL] != 0 else 0.0
    adapt_omega = kind != NUSSBAUM_NONE
    inv_w = 1.0 / CP[C_WIDTH]  # of the Gaussian memberships (18)
    # references (D7)
    accV = reference_rhs(x, rv, RV, xdot)
    acch = reference_rhs(x, rh, RH, xdot)
    Vr = x[rv]
    Vrd = x[rv + 1]
    hr = x[rh]
    hrd = x[rh + 1]
    sigma = leakage(t, CI[I_LEAKAGE], CP[C_LEAK_A], CP[C_LEAK_C], CP[C_LEAK_CONST], CP[C_LEAK_FLOOR])
    V = x[0]
    inv_V = 1.0 / V  # off the chain of the backstepping steps
    h = x[1]
    gam = x[2]
    al = x[3]
    Q = x[4]
    box = -1.0
    if bar != 0:
        for c in range(5):
            if x[c] <= CP[C_LO + c] or x[c] >= CP[C_HI + c]:  # (false for NaN: no channel to blame)
                box = c
                break

    # Nussbaum gains N_1..N_4 (15) of the four channels, written to aux first (they depend on the state only)
    if kind == NUSSBAUM_PROPOSED:
        nussbaum_lanes(x, co + S_OMEGA, aux, X_N1)
    else:
        for i in range(4):
            aux[X_N1 + i] = nussbaum(kind, i + 1, x[co + S_OMEGA + i], CP[C_SIGNS + i])

    # ---- velocity channel (25)-(26)
    eV = V - Vr
    bV = _beta(bar, 0, V, CP)
    work[0] = V
    work[1] = Vr
    work[2] = Vrd
    wf = _fuzzy(0, 3, work, CP, RULES, p, inv_w, x, co + S_W, phi)
    phi_d = -CP[C_KAPPA] * eV - integ * CP[C_L] * x[co + S_INT] - robust_term(bV * eV, x[co + S_PSI], sigma) - wf
    N1 = aux[X_N1]
    Phi_cmd = N1 * phi_d
    xdot[co + S_OMEGA] = CP[C_NGAIN] * bV * eV * phi_d if adapt_omega else 0.0
    _adapt(0, bV * eV, sigma, CP, x, xdot, co, p, phi)
    xdot[co + S_INT] = integ * eV

    # ---- altitude step 1 (36)-(37)
    eh = h - hr
    bh = _beta(bar, 1, h, CP)
    work[0] = h
    work[1] = hr
    work[2] = hrd
    wf = _fuzzy(1, 3, work, CP, RULES, p, inv_w, x, co + S_W + p, phi)
    gcmd = (-CP[C_KAPPA + 1] * eh - integ * CP[C_L + 1] * x[co + S_INT + 1]
            - robust_term(bh * eh, x[co + S_PSI + 1], sigma) - wf) * inv_V  # fmt: skip
    _adapt(1, bh * eh, sigma, CP, x, xdot, co, p, phi)
    xdot[co + S_INT + 1] = integ * eh

    # ---- step 2: filter (31), law (41), adaptation (42)
    gc = x[co + S_FILT]
    yg = gc - gcmd
    gcd = dsc_rate(gc, gcmd, CP[C_TAU], x[co + S_UPS], sigma)
    eg = gam - gc
    bg = _beta(bar, 2, gam, CP)
    work[0] = h
    work[1] = gam
    work[2] = gc
    work[3] = gcd
    wf = _fuzzy(2, 4, work, CP, RULES, p, inv_w, x, co + S_W + 2 * p, phi)
    alpha_d = (-CP[C_KAPPA + 2] * eg - integ * CP[C_L + 2] * x[co + S_INT + 2]
               - robust_term(bg * eg, x[co + S_PSI + 2], sigma) - wf)  # fmt: skip
    N2 = aux[X_N1 + 1]
    acmd = N2 * alpha_d
    xdot[co + S_OMEGA + 1] = CP[C_NGAIN + 1] * bg * eg * alpha_d if adapt_omega else 0.0
    _adapt(2, bg * eg, sigma, CP, x, xdot, co, p, phi)
    xdot[co + S_UPS] = CP[C_UPS] * abs(yg) - sigma * CP[C_UPS] * x[co + S_UPS]
    xdot[co + S_FILT] = gcd
    xdot[co + S_INT + 2] = integ * eg

    # ---- step 3: filter (32), law (45), adaptation (46)
    ac = x[co + S_FILT + 1]
    ya = ac - acmd
    acd = dsc_rate(ac, acmd, CP[C_TAU + 1], x[co + S_UPS + 1], sigma)
    ea = al - ac
    ba = _beta(bar, 3, al, CP)
    work[0] = h
    work[1] = gam
    work[2] = al
    work[3] = ac
    work[4] = acd
    wf = _fuzzy(3, 5, work, CP, RULES, p, inv_w, x, co + S_W + 3 * p, phi)
    Q_d = (-CP[C_KAPPA + 3] * ea - integ * CP[C_L + 3] * x[co + S_INT + 3]
           - robust_term(ba * ea, x[co + S_PSI + 3], sigma) - wf)  # fmt: skip
    N3 = aux[X_N1 + 2]
    qcmd = N3 * Q_d
    xdot[co + S_OMEGA + 2] = CP[C_NGAIN + 2] * ba * ea * Q_d if adapt_omega else 0.0
    _adapt(3, ba * ea, sigma, CP, x, xdot, co, p, phi)
    xdot[co + S_UPS + 1] = CP[C_UPS + 1] * abs(ya) - sigma * CP[C_UPS + 1] * x[co + S_UPS + 1]
    xdot[co + S_FILT + 1] = acd
    xdot[co + S_INT + 3] = integ * ea

    # ---- step 4: filter (33), law (49), adaptation (50)
    qc = x[co + S_FILT + 2]
    yq = qc - qcmd
    qcd = dsc_rate(qc, qcmd, CP[C_TAU + 2], x[co + S_UPS + 2], sigma)
    eq = Q - qc
    bq = _beta(bar, 4, Q, CP)
    work[0] = h
    work[1] = gam
    work[2] = al
    work[3] = Q
    work[4] = qc
    work[5] = qcd
    wf = _fuzzy(4, 6, work, CP, RULES, p, inv_w, x, co + S_W + 4 * p, phi)
    delta_d = (-CP[C_KAPPA + 4] * eq - integ * CP[C_L + 4] * x[co + S_INT + 4]
               - robust_term(bq * eq, x[co + S_PSI + 4], sigma) - wf)  # fmt: skip
    N4 = aux[X_N1 + 3]
    de_cmd = N4 * delta_d
    xdot[co + S_OMEGA + 3] = CP[C_NGAIN + 3] * bq * eq * delta_d if adapt_omega else 0.0
    _adapt(4, bq * eq, sigma, CP, x, xdot, co, p, phi)
    xdot[co + S_UPS + 2] = CP[C_UPS + 2] * abs(yq) - sigma * CP[C_UPS + 2] * x[co + S_UPS + 2]
    xdot[co + S_FILT + 2] = qcd
    xdot[co + S_INT + 4] = integ * eq

    # ---- actuators (D10, D11) and plant (1)-(12)
    Phi, de = actuate(t, Phi_cmd, de_cmd, A)
    rhs_into(t, x, Phi, de, P, xdot)  # the plant occupies x[:n_plant] and reads/writes only those

    aux[X_PHI_CMD] = Phi_cmd
    aux[X_DE_CMD] = de_cmd
    aux[X_PHI] = Phi
    aux[X_DE] = de
    aux[X_GCMD] = gcmd
    aux[X_ACMD] = acmd
    aux[X_QCMD] = qcmd
    aux[X_GCD] = gcd
    aux[X_ACD] = acd
    aux[X_QCD] = qcd
    aux[X_SIGMA] = sigma
    aux[X_BETA] = bV
    aux[X_BETA + 1] = bh
    aux[X_BETA + 2] = bg
    aux[X_BETA + 3] = ba
    aux[X_BETA + 4] = bq
    aux[X_E] = eV
    aux[X_E + 1] = eh
    aux[X_E + 2] = eg
    aux[X_E + 3] = ea
    aux[X_E + 4] = eq
    aux[X_UD] = phi_d
    aux[X_UD + 1] = alpha_d
    aux[X_UD + 2] = Q_d
    aux[X_UD + 3] = delta_d
    aux[X_REF] = Vr
    aux[X_REF + 1] = Vrd
    aux[X_REF + 2] = x[rv + 2] if rvo == 3 else accV
    aux[X_REF + 3] = hr
    aux[X_REF + 4] = hrd
    aux[X_REF + 5] = x[rh + 2] if rho == 3 else acch
    aux[X_BOX] = box


@njit(**_JIT_INLINE)
def _accumulate(first: bool, t: float, x: np.ndarray, aux: np.ndarray, BOX: np.ndarray, acc: np.ndarray) -> None:
    """Trapezoidal tracking and effort integrals, total variation of the applied inputs, box margins (D22)."""
    eV = abs(aux[X_E])
    eh = abs(aux[X_E + 1])
    Phi = aux[X_PHI]
    de = aux[X_DE]
    if not first:
        dt = t - acc[M_PREV + 4]
        t0 = acc[M_PREV + 4]
        a_eV, a_eh, a_Phi, a_de = acc[M_PREV], acc[M_PREV + 1], acc[M_PREV + 2], acc[M_PREV + 3]
        acc[M_IAE_V] += 0.5 * dt * (a_eV + eV)
        acc[M_ITAE_V] += 0.5 * dt * (t0 * a_eV + t * eV)
        acc[M_ISE_V] += 0.5 * dt * (a_eV * a_eV + eV * eV)
        acc[M_IAE_H] += 0.5 * dt * (a_eh + eh)
        acc[M_ITAE_H] += 0.5 * dt * (t0 * a_eh + t * eh)
        acc[M_ISE_H] += 0.5 * dt * (a_eh * a_eh + eh * eh)
        acc[M_INT_PHI] += 0.5 * dt * (abs(a_Phi) + abs(Phi))
        acc[M_TV_PHI] += abs(Phi - a_Phi)
        acc[M_INT_DE] += 0.5 * dt * (abs(a_de) + abs(de))
        acc[M_TV_DE] += abs(de - a_de)
    for c in range(5):
        lo = x[c] - BOX[c, 0]
        hi = BOX[c, 1] - x[c]
        if first or lo < acc[M_MIN_LO + c]:
            acc[M_MIN_LO + c] = lo
        if first or hi < acc[M_MIN_HI + c]:
            acc[M_MIN_HI + c] = hi
    acc[M_PREV] = eV
    acc[M_PREV + 1] = eh
    acc[M_PREV + 2] = Phi
    acc[M_PREV + 3] = de
    acc[M_PREV + 4] = t
    acc[M_T_LAST] = t


@njit(**_JIT_INLINE)
def record_row(i: int, t: float, x: np.ndarray, aux: np.ndarray, rec_t: np.ndarray, rec_x: np.ndarray,
            rec_aux: np.ndarray) -> None:  # fmt: skip
    """Row i of the recording (element loops: slice assignment needs the reference-counted runtime)."""
    rec_t[i] = t
    for j in range(x.shape[0]):
        rec_x[i, j] = x[j]
    for j in range(aux.shape[0]):
        rec_aux[i, j] = aux[j]


@njit(**_JIT_INLINE)
def first_nonfinite(x: np.ndarray, n_bad: int) -> int:
    """Index of the first non-finite element of ``x``, or -1; ``n_bad`` counts them (only searched when > 0)."""
    if n_bad > 0:
        for j in range(x.shape[0]):
            if not math.isfinite(x[j]):
                return j
    return -1


@njit(**_JIT_INLINE)
def bounds_status(x: np.ndarray, BOX: np.ndarray, ENV: np.ndarray) -> tuple[int, int]:
    """(status, channel) of V, h, gamma, alpha, Q against the divergence envelope, then the constraint box."""
    for c in range(5):
        if not (ENV[c, 0] < x[c] < ENV[c, 1]):
            return ST_DIVERGED, c
    for c in range(5):
        if not (BOX[c, 0] < x[c] < BOX[c, 1]):
            return ST_CONSTRAINT, c
    return ST_OK, -1


@njit(**_JIT_INLINE)
def _check(x: np.ndarray, n_bad: int, CP: np.ndarray, CI: np.ndarray, BOX: np.ndarray,
           ENV: np.ndarray) -> tuple[int, int]:  # fmt: skip
    """(status, channel) of a new state: non-finite, Nussbaum overflow, divergence, constraint violation.

    ``n_bad`` is the number of non-finite elements of ``x`` (counted by the caller).
    """
    j = first_nonfinite(x, n_bad)
    if j >= 0:
        return ST_NONFINITE, CH_STATE + j
    if CI[I_NUSSBAUM] != NUSSBAUM_NONE:
        co = x.shape[0] - (S_W + 5 * CI[I_RULES])
        for i in range(4):
            if abs(x[co + S_OMEGA + i]) > CP[C_OMEGA_MAX]:
                return ST_NUSSBAUM, CH_OMEGA + i
    return bounds_status(x, BOX, ENV)


@njit(**_JIT)
def integrate(
    x0: np.ndarray, t0: float, dt: float, n_steps: int, every: int, stop_on_violation: bool,
    P: np.ndarray, A: np.ndarray, RV: np.ndarray, RH: np.ndarray, CP: np.ndarray, CI: np.ndarray,
    RULES: np.ndarray, KL: np.ndarray, BOX: np.ndarray, ENV: np.ndarray,
    rec_t: np.ndarray, rec_x: np.ndarray, rec_aux: np.ndarray, acc: np.ndarray, events: np.ndarray,
    x: np.ndarray, xn: np.ndarray, K: np.ndarray, xs: np.ndarray, aux: np.ndarray, aux_s: np.ndarray,
    work: np.ndarray, phi: np.ndarray,
) -> int:  # fmt: skip
    """Fixed-step RK4 from t0 over n_steps of dt, recording every ``every`` steps.

    ``events`` receives [status, failure step, failure channel, first violation step, its channel,
    number of records]. Returns the status code. On failure the state reached (and its signals) is
    recorded as the last row, so nothing up to the failure is lost.

    Parameters
    ----------
    x0 : ndarray, shape (nx,)
        Initial closed-loop state.
    t0 : float
        Initial time [s].
    dt : float
        Step [s].
    n_steps : int
        Number of RK4 steps.
    every : int
        Record every ``every``-th step (the first and the last are always recorded).
    stop_on_violation : bool
        End the run when a state leaves its constraint box; otherwise record the first violation and fly on.
    P, A, RV, RH, CP, CI, RULES, KL
        As in :func:`closed_loop_rhs`.
    BOX, ENV : ndarray, shape (5, 2)
        Constraint box and divergence envelope (lo, hi) of V, h, gamma, alpha, Q [ft/s, ft, rad, rad, rad/s].
    rec_t : ndarray, shape (>= n_steps // every + 3,)
        Output: recording times [s].
    rec_x : ndarray, shape (>= n_steps // every + 3, nx)
        Output: recorded states.
    rec_aux : ndarray, shape (>= n_steps // every + 3, N_AUX)
        Output: recorded signals.
    acc : ndarray, shape (N_ACC,)
        Output (zero on entry): the D22 integrals and the box margins, see :mod:`hfvlab.metrics`.
    events : ndarray of int64, shape (6,)
        Output, see above (step s is the state at t0 + s dt; -1 when there is no such event).
    x, xn, K, xs, aux, aux_s, work, phi : ndarray
        Scratch space from :func:`workspace` (overwritten).

    Returns
    -------
    int
        The status code (``ST_OK`` ... ``ST_NUSSBAUM``, :class:`hfvlab.sim.result.Status`).
    """
    nx = x0.shape[0]
    for j in range(nx):
        x[j] = x0[j]
    nrec = 0
    status = ST_OK
    fail_step = -1
    fail_ch = -1
    viol_step = -1
    viol_ch = -1
    half = 0.5 * dt
    sixth = dt / 6.0
    failed = False
    for k in range(n_steps + 1):
        t = t0 + k * dt
        stage_box = -1.0
        done = False
        for stage in range(4):
            if stage == 0:
                ts = t
            else:
                c = dt if stage == 3 else half
                ts = t + c
                for j in range(nx):
                    xs[j] = x[j] + c * K[stage - 1, j]
            # one call site, so that the inlined right-hand side is compiled once
            closed_loop_rhs(ts, x if stage == 0 else xs, P, A, RV, RH, CP, CI, RULES, KL, K[stage],
                            aux if stage == 0 else aux_s, work, phi)  # fmt: skip
            if stage == 0:
                if not failed:
                    _accumulate(k == 0, t, x, aux, BOX, acc)
                if k % every == 0 or k == n_steps or failed:
                    record_row(nrec, t, x, aux, rec_t, rec_x, rec_aux)
                    nrec += 1
                if k == n_steps or failed:
                    done = True
                    break
            elif aux_s[X_BOX] >= 0.0 and stage_box < 0.0:
                stage_box = aux_s[X_BOX]
        if done:
            break
        n_bad = 0  # branch-free count of non-finite elements (the loop vectorises)
        for j in range(nx):
            v = x[j] + sixth * (K[0, j] + 2.0 * K[1, j] + 2.0 * K[2, j] + K[3, j])
            xn[j] = v
            n_bad += 0 if abs(v) < math.inf else 1
        st, ch = _check(xn, n_bad, CP, CI, BOX, ENV)
        if st == ST_NONFINITE and stage_box >= 0.0:
            # an RK stage left the box, where the barrier laws are undefined
            st, ch = ST_CONSTRAINT, int(stage_box)
        if st == ST_CONSTRAINT and not stop_on_violation:
            if viol_step < 0:
                viol_step = k + 1
                viol_ch = ch
            st = ST_OK
        if st != ST_OK:
            # keep the last good state (x), record the state reached (and its signals) at the next pass, stop
            if k % every != 0:
                record_row(nrec, t, x, aux, rec_t, rec_x, rec_aux)
                nrec += 1
            status = st
            fail_step = k + 1
            fail_ch = ch
            failed = True
        x, xn = xn, x
    if status == ST_OK and viol_step >= 0:
        status = ST_CONSTRAINT
    events[0] = status
    events[1] = fail_step
    events[2] = fail_ch
    events[3] = viol_step
    events[4] = viol_ch
    events[5] = nrec
    return status


def workspace(nx: int, n_rules: int) -> tuple[np.ndarray, ...]:
    """The scratch arrays :func:`integrate` takes as its last eight arguments.

    Parameters
    ----------
    nx : int
        Size of the closed-loop state.
    n_rules : int
        Fuzzy rules per approximator.

    Returns
    -------
    tuple of ndarray
        ``x``, ``xn`` (nx each), ``K`` (4, nx), ``xs`` (nx), ``aux``, ``aux_s`` (N_AUX each), ``work``
        (N_WORK), ``phi`` (``padded_rules(n_rules)``).
    """
    return (np.empty(nx), np.empty(nx), np.empty((4, nx)), np.empty(nx), np.empty(N_AUX), np.empty(N_AUX),
            np.empty(N_WORK), np.empty(padded_rules(n_rules)))  # fmt: skip


_SOURCES = (
    "sim/kernel.py",
    "plant/dynamics.py",
    "plant/aero.py",
    "plant/atmosphere.py",
    "plant/flat.py",
    "plant/perturbations.py",
    "control/blocks/barrier.py",
    "control/blocks/lanes.py",
    "simd.py",
    "control/blocks/nussbaum.py",
    "control/blocks/robust.py",
    "control/flat.py",
    "reference.py",
    "sim/layout.py",
)


def source_fingerprint() -> str:
    """Hash of every source file the kernel is compiled from.

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of the files' contents.
    """
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for rel in _SOURCES:
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:16]


def ensure_fresh_cache() -> None:
    """Drop Numba's on-disk cache for the kernel when any of its source files changed.

    Numba keys its cache on the modification time of the file defining each function only, so an
    edit to a building block would otherwise leave a stale compiled kernel in use.
    """
    try:
        from numba.core.caching import _CacheLocator  # noqa: F401
    except Exception:  # pragma: no cover - numba internals moved; nothing to do
        return
    stamp = source_fingerprint()
    cache_dir = _cache_dir()
    if cache_dir is None:
        return
    marker = cache_dir / "hfvlab-kernel.fingerprint"
    try:
        if marker.exists() and marker.read_text() == stamp:
            return
        for f in cache_dir.glob("kernel.*.nb[ic]"):
            f.unlink(missing_ok=True)
        cache_dir.mkdir(parents=True, exist_ok=True)
        marker.write_text(stamp)
    except OSError:  # pragma: no cover - read-only install: Numba falls back to its own locator
        return


def _cache_dir() -> Path | None:
    try:
        impl = integrate._cache._impl
        return Path(impl.locator._cache_path)
    except Exception:  # pragma: no cover
        return None
