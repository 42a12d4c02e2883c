"""Reference command filters with analytic derivatives (Section V, D7).

A command stepped at t = 0 from ``start`` to ``target`` is shaped by a linear filter whose states are
the reference and its derivatives, so that r', r'' (and r''' for the third-order filter) come from the
filter states, never from numerical differentiation:

- order 2 (as printed): r'' = wn^2 (target - r) - 2 zeta wn r';
- order 3 (jerk-limited, D24 option): the order-2 filter preceded by a first-order lag of pole ``p``,
  i.e. the transfer function wn^2 p / ((s + p)(s^2 + 2 zeta wn s + wn^2)), so r'' starts at 0 and the
  jerk is bounded.

:func:`step_response` gives the closed-form solution of both, used to test the integrated filters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable
from scipy.linalg import expm

from .errors import InputError
from .flat import FlatLayout

__all__ = ["ReferenceFilter", "reference_rhs", "step_response", "FILTER_VECTOR"]

FILTER_VECTOR = FlatLayout(
    "reference filter vector",
    [("order", 1, "-", (), "2 or 3"), ("target", 1, "ft/s or ft"), ("omega_n", 1, "rad/s"), ("zeta", 1, "-"),
     ("p", 1, "rad/s", (), "the lag pole of the third-order filter")],
)  # fmt: skip
"""The flat vector of :meth:`ReferenceFilter.pack`."""
_F = FILTER_VECTOR.at


@dataclass(frozen=True)
class ReferenceFilter:
    """A step command shaped by a second- or third-order filter.

    Attributes
    ----------
    start, target : float
        Initial and final values (ft/s or ft).
    omega_n_rad_s : float
        Natural frequency (paper: 0.03 rad/s).
    zeta : float
        Damping ratio (paper: 0.95).
    order : int
        2 (as printed) or 3 (jerk-limited).
    pole_ratio : float
        Third-order only: the lag pole p = pole_ratio * omega_n.
    """

    start: float
    target: float
    omega_n_rad_s: float = 0.03
    zeta: float = 0.95
    order: int = 2
    pole_ratio: float = 1.0

    def __post_init__(self) -> None:
        for name in ("start", "target", "omega_n_rad_s", "zeta", "pole_ratio"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"reference.{name} = {v!r}: accepted a finite number")
        if self.omega_n_rad_s <= 0:
            raise InputError(f"reference.omega_n_rad_s = {self.omega_n_rad_s}: accepted (0, inf) rad/s")
        if self.zeta <= 0:
            raise InputError(f"reference.zeta = {self.zeta}: accepted (0, inf)")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or self.order not in (2, 3):
            raise InputError(f"reference.order = {self.order!r}: accepted 2 or 3")
        if self.pole_ratio <= 0:
            raise InputError(f"reference.pole_ratio = {self.pole_ratio}: accepted (0, inf)")

    @property
    def n_states(self) -> int:
        """Number of filter states (the order: 2 or 3)."""
        return self.order

    def initial_state(self) -> np.ndarray:
        """[r, r'(, r'')] at t = 0: at rest at ``start``.

        Returns
        -------
        ndarray, shape (order,)
            [start, 0(, 0)] in the command's unit (ft/s or ft) and its derivatives.
        """
        x = np.zeros(self.order)
        x[0] = self.start
        return x

    def pack(self) -> np.ndarray:
        """[order, target, wn, zeta, p] for :func:`reference_rhs`.

        Returns
        -------
        ndarray, shape (5,)
            Order, target (ft/s or ft), omega_n [rad/s], zeta [-], lag pole p = pole_ratio omega_n [rad/s].
        """
        return FILTER_VECTOR.pack({"order": self.order, "target": self.target, "omega_n": self.omega_n_rad_s,
                                   "zeta": self.zeta, "p": self.pole_ratio * self.omega_n_rad_s})  # fmt: skip

    def state_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with x' = A x + b target, x = [r, r'(, r'')].

        Returns
        -------
        A : ndarray, shape (order, order)
            State matrix (entries in powers of 1/s).
        b : ndarray, shape (order,)
            Input vector multiplying ``target``.
        """
        wn, z = self.omega_n_rad_s, self.zeta
        if self.order == 2:
            return np.array([[0.0, 1.0], [-wn * wn, -2 * z * wn]]), np.array([0.0, wn * wn])
        p = self.pole_ratio * wn
        A = np.array([[0, 1, 0], [0, 0, 1], [-wn * wn * p, -(wn * wn + 2 * z * wn * p), -(2 * z * wn + p)]])
        return A.astype(float), np.array([0.0, 0.0, wn * wn * p])


@register_jitable
def reference_rhs(x: np.ndarray, k: int, rp: np.ndarray, out: np.ndarray) -> float:
    """Write the derivative of the filter state ``x[k:k+order]`` into ``out[k:k+order]``; return r''.

    Parameters
    ----------
    x : ndarray
        State vector holding the filter state [r, r'(, r'')] at ``x[k:k+order]``.
    k : int
        Offset of the filter state in ``x`` and ``out``.
    rp : ndarray, shape (5,)
        Packed filter of :meth:`ReferenceFilter.pack`.
    out : ndarray
        Receives the derivative at ``out[k:k+order]``.

    Returns
    -------
    float
        r'' [ft/s^3 for the velocity command, ft/s^2 for altitude].
    """
    order = int(rp[_F.order])
    target = rp[_F.target]
    wn = rp[_F.omega_n]
    z = rp[_F.zeta]
    if order == 2:
        acc = wn * wn * (target - x[k]) - 2.0 * z * wn * x[k + 1]
        out[k] = x[k + 1]
        out[k + 1] = acc
        return acc
    p = rp[_F.p]
    out[k] = x[k + 1]
    out[k + 1] = x[k + 2]
    out[k + 2] = (
        -wn * wn * p * (x[k] - target) - (wn * wn + 2.0 * z * wn * p) * x[k + 1] - (2.0 * z * wn + p) * x[k + 2]
    )
    return x[k + 2]


def step_response(ref: ReferenceFilter, t: np.ndarray | float) -> np.ndarray:
    """Closed-form [r, r', r''] at times ``t`` (shape (3, len(t))).

    Order 2 uses the analytic under-, critically or over-damped solution; order 3 the matrix
    exponential of the filter's state matrix (exact for the linear filter).

    Parameters
    ----------
    ref : ReferenceFilter
        The command filter (at rest at ``start`` at t = 0).
    t : float or ndarray, shape (T,)
        Times [s] since the step.

    Returns
    -------
    ndarray, shape (3, T)
        Rows r, r', r'' (e.g. ft, ft/s, ft/s^2 for altitude); T = 1 for a scalar ``t``.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    e0 = ref.start - ref.target
    wn, z = ref.omega_n_rad_s, ref.zeta
    if ref.order == 2:
        if z < 1.0:
            wd = wn * math.sqrt(1 - z * z)
            s = z * wn
            ex = np.exp(-s * tt)
            c, sn = np.cos(wd * tt), np.sin(wd * tt)
            e = e0 * ex * (c + s / wd * sn)
            de = -e0 * ex * (wn * wn / wd) * sn
            dde = -e0 * ex * (wn * wn / wd) * (wd * c - s * sn)
        elif z == 1.0:
            ex = np.exp(-wn * tt)
            e = e0 * ex * (1 + wn * tt)
            de = -e0 * wn * wn * tt * ex
            dde = -e0 * wn * wn * ex * (1 - wn * tt)
        else:
            r = wn * math.sqrt(z * z - 1)
            s1, s2 = -z * wn + r, -z * wn - r
            c1, c2 = e0 * (-s2) / (s1 - s2), e0 * s1 / (s1 - s2)
            e = c1 * np.exp(s1 * tt) + c2 * np.exp(s2 * tt)
            de = c1 * s1 * np.exp(s1 * tt) + c2 * s2 * np.exp(s2 * tt)
            dde = c1 * s1 * s1 * np.exp(s1 * tt) + c2 * s2 * s2 * np.exp(s2 * tt)
        return np.vstack([ref.target + e, de, dde])
    A, _ = ref.state_matrices()
    x0 = np.array([e0, 0.0, 0.0])  # error coordinates: x' = A x with target removed
    out = np.empty((3, tt.size))
    for k, tk in enumerate(tt):
        out[:, k] = expm(A * tk) @ x0
    out[0] += ref.target
    return out
