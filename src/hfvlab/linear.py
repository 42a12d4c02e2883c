"""The full model linearised at trim: state-space matrices, poles, transmission zeros and modes.

:func:`linearize` trims the full model (eqs. 1-12) at (V, h) with gamma = 0 and takes A = df/dx and
B = df/du from the analytic Jacobian :func:`hfvlab.plant.dynamics.jacobian` (no finite differences);
C selects the outputs (V and h by default, the paper's tracked outputs) and D = 0. The result names
every state, input and output with its unit, gives the poles with the mode each belongs to (short
period, phugoid, height mode, flexible mode i; found from participation factors), the transmission zeros
of the square system (V, h) from (Phi, de) and of each input-output pair, and converts to a
``control.StateSpace`` when python-control is installed (``pip install 'hfvlab[linear]'``).

The character this model is known for (Bolender & Doman 2007; Parker et al. 2007, "Control-oriented
modeling of an air-breathing hypersonic vehicle", JGCD 30(3)): a statically unstable airframe, whose
short period splits into one stable and one unstable real root, and a non-minimum-phase zero in the
response of the flight path (hence h) to the elevator, because the elevator's lift acts against the
lift it commands through alpha.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .errors import InputError
from .plant.dynamics import jacobian
from .plant.flat import INPUTS, pack_parameters, state_names, state_units
from .plant.parameters import PlantParameters
from .plant.trim import TrimResult, trim

__all__ = ["LinearModel", "Mode", "frequency_response", "linearize", "state_space", "transmission_zeros"]

_RIGID_GROUPS = {"short period": ("alpha", "Q"), "slow rigid": ("V", "gamma", "h")}


@dataclass(frozen=True)
class Mode:
    """One mode of the linearised vehicle: a real root or a complex-conjugate pair.

    Attributes
    ----------
    name : str
        ``"short period"`` (alpha and Q participate most), ``"phugoid"`` (a complex pair in which V, gamma
        and h participate most), ``"height mode"`` (a real root of V, gamma and h: the density gradient's
        mode, neutral at gamma = 0) or ``"flexible mode i"`` (eta_i and its rate).
    poles : tuple of complex
        The root, or the pair (positive imaginary part first).
    participation : dict of str to float
        Share of each group of states (``short period``: alpha, Q; ``slow rigid``: V, gamma, h;
        ``flexible mode i``) in the mode: participation factors |r_i l_i| of the right and left
        eigenvectors, which sum to 1 and do not depend on the states' units.
    """

    name: str
    poles: tuple[complex, ...]
    participation: dict[str, float]

    @property
    def unstable(self) -> bool:
        """True when a pole has a positive real part (above 1e-9 1/s)."""
        return any(p.real > 1e-9 for p in self.poles)

    @property
    def natural_frequency(self) -> float:
        """|s| of the pole [rad/s]."""
        return float(abs(self.poles[0]))

    @property
    def damping(self) -> float:
        """-Re(s)/|s| (1 for a stable real root, -1 for an unstable one, nan at s = 0)."""
        w = abs(self.poles[0])
        return float(-self.poles[0].real / w) if w > 0 else math.nan

    def poles_text(self) -> tuple[str, str]:
        """(the poles, what they mean): omega_n and zeta of a pair; a real root's time constant or time to double."""
        p = self.poles[0]
        if len(self.poles) == 2:
            return (f"{p.real:.4g} ± {abs(p.imag):.4g}j 1/s",
                    f"omega_n = {self.natural_frequency:.4g} rad/s, zeta = {self.damping:.3g}")  # fmt: skip
        roots = f"{p.real if abs(p.real) >= 1e-9 else 0.0:+.4g} 1/s"
        if abs(p.real) < 1e-9:
            return roots, "neutral (an integrator)"
        if p.real > 0:
            return roots, f"unstable: time to double {math.log(2) / p.real:.3g} s"
        return roots, f"time constant {1 / -p.real:.3g} s"

    def describe(self) -> str:
        """One line: the mode, its poles and, for a real root, its time constant or time to double."""
        roots, what = self.poles_text()
        return f"{self.name:16s} {roots:28s} {what}"


@dataclass(frozen=True)
class LinearModel:
    """x' = A x + B u, y = C x + D u: the full model about a trim, in deviations from it.

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (nx, nx), (nx, 2), (ny, nx), (ny, 2), in the units of ``state_units``,
        ``input_units`` and ``output_units`` (angles in rad).
    state_names, state_units : tuple of str
        V [ft/s], h [ft], gamma [rad], alpha [rad], Q [rad/s], then eta_i [-], eta_i_dot [1/s].
    input_names, input_units : tuple of str
        Phi [-] (fuel equivalence ratio), de [rad] (elevator).
    output_names, output_units : tuple of str
        The selected states (default V [ft/s], h [ft]).
    trim : TrimResult
        The operating point.
    params_name : str
        The parameter set.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    trim: TrimResult
    params_name: str

    # ---- analysis ------------------------------------------------------------------------------
    @property
    def square(self) -> bool:
        """As many outputs as inputs (the transmission zeros of the whole system are defined)."""
        return len(self.output_names) == len(self.input_names)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s], sorted by real part (most stable first)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def zeros(self, outputs: tuple[str, ...] | None = None, inputs: tuple[str, ...] | None = None) -> np.ndarray:
        """Transmission zeros [1/s] from ``inputs`` to ``outputs`` (default: every output, every input).

        Parameters
        ----------
        outputs, inputs : tuple of str, optional
            Names among ``output_names`` and ``input_names``; the subsystem must be square.

        Returns
        -------
        ndarray of complex
            The finite zeros, sorted by real part.
        """
        rows = self._index(outputs, self.output_names, "output")
        cols = self._index(inputs, self.input_names, "input")
        return transmission_zeros(self.A, self.B[:, cols], self.C[rows], self.D[np.ix_(rows, cols)])

    def channel_zeros(self) -> dict[str, np.ndarray]:
        """The zeros of every single-input single-output channel, keyed ``"h/de"`` (output/input)."""
        return {f"{y}/{u}": self.zeros((y,), (u,)) for y in self.output_names for u in self.input_names}

    def modes(self) -> list[Mode]:
        """The modes (real roots and complex pairs) with the group of states each belongs to, slowest first."""
        return _modes(self.A, self.state_names)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """G(j omega) = C (j omega I - A)^-1 B + D.

        Parameters
        ----------
        omega : ndarray, shape (nw,)
            Frequencies [rad/s], not at a pole on the imaginary axis.

        Returns
        -------
        ndarray of complex, shape (ny, nu, nw)
            Output units per input unit.
        """
        return frequency_response(self.A, self.B, self.C, self.D, omega)

    def to_control(self) -> Any:
        """The model as a ``control.StateSpace`` with the states, inputs and outputs named.

        Returns
        -------
        control.StateSpace

        Raises
        ------
        InputError
            python-control is not installed (``pip install 'hfvlab[linear]'``).
        """
        return state_space(self.A, self.B, self.C, self.D, self.state_names, self.input_names, self.output_names,
                           f"hfv_{self.params_name}")  # fmt: skip

    # ---- presentation --------------------------------------------------------------------------
    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the operating point, named matrices, poles, modes and zeros (complex as [re, im])."""

        def cx(z: Any) -> list[list[float]]:
            return [[float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(z)]

        return {
            "params": self.params_name,
            "trim": self.trim.as_dict(),
            "states": [{"name": n, "unit": u} for n, u in zip(self.state_names, self.state_units, strict=True)],
            "inputs": [{"name": n, "unit": u} for n, u in zip(self.input_names, self.input_units, strict=True)],
            "outputs": [{"name": n, "unit": u} for n, u in zip(self.output_names, self.output_units, strict=True)],
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "poles": cx(self.poles()),
            "modes": [
                {
                    "name": m.name,
                    "poles": cx(m.poles),
                    "unstable": m.unstable,
                    "natural_frequency_rad_s": m.natural_frequency,
                    "damping": m.damping,
                    "participation": m.participation,
                }
                for m in self.modes()
            ],  # fmt: skip
            "transmission_zeros": cx(self.zeros()) if self.square else None,
            "channel_zeros": {k: cx(v) for k, v in self.channel_zeros().items()},
        }

    def summary(self) -> str:
        """The text ``hfvlab linearize`` prints: operating point, modes, zeros."""
        t = self.trim
        lines = [
            f"{self.params_name}: full model linearised at V = {t.V_ft_s:g} ft/s, h = {t.h_ft:g} ft, gamma = 0 "
            f"(alpha = {t.alpha_deg:.4f} deg, de = {t.de_deg:.4f} deg, Phi = {t.Phi:.4f})",
            f"  states  {', '.join(f'{n} [{u}]' for n, u in zip(self.state_names, self.state_units, strict=True))}",
            f"  inputs  {', '.join(f'{n} [{u}]' for n, u in zip(self.input_names, self.input_units, strict=True))}",
            f"  outputs {', '.join(f'{n} [{u}]' for n, u in zip(self.output_names, self.output_units, strict=True))}",
            "modes:",
        ]
        lines += ["  " + m.describe() for m in self.modes()]
        if self.square:
            lines.append(f"transmission zeros ({', '.join(self.output_names)} from {', '.join(self.input_names)}):")
            lines.append("  " + _zero_text(self.zeros()))
        lines.append("zeros of each channel (output/input); right-half-plane zeros marked *:")
        lines += [f"  {k:9s} {_zero_text(z)}" for k, z in self.channel_zeros().items()]
        return "\n".join(lines)

    def _index(self, names: tuple[str, ...] | None, among: tuple[str, ...], what: str) -> list[int]:
        if names is None:
            return list(range(len(among)))
        bad = [n for n in names if n not in among]
        if bad:
            raise InputError(f"{what} {bad[0]!r} is not one of {', '.join(among)}")
        return [among.index(n) for n in names]


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, omega: Any) -> np.ndarray:
    """G(j omega) = C (j omega I - A)^-1 B + D at each frequency.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (p, n), (p, m).
    omega : array_like, shape (nw,)
        Frequencies [rad/s], not at a pole on the imaginary axis.

    Returns
    -------
    ndarray of complex, shape (p, m, nw)
    """
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty((C.shape[0], B.shape[1], w.size), dtype=complex)
    for k, wk in enumerate(w):
        out[:, :, k] = C @ np.linalg.solve(1j * wk * np.eye(A.shape[0]) - A, B) + D
    return out


def state_space(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, states: tuple[str, ...],
                inputs: tuple[str, ...], outputs: tuple[str, ...], name: str) -> Any:  # fmt: skip
    """``control.StateSpace`` with named states, inputs and outputs.

    Raises
    ------
    InputError
        python-control is not installed (``pip install 'hfvlab[linear]'``).
    """
    try:
        import control
    except ImportError:
        raise InputError("python-control is not installed: pip install 'hfvlab[linear]' (or pip install control)") from None
    return control.ss(A, B, C, D, states=list(states), inputs=list(inputs), outputs=list(outputs), name=name)


def _zero_text(z: np.ndarray) -> str:
    if z.size == 0:
        return "none"
    parts = []
    for v in z:
        if abs(v.imag) < 1e-9 * max(1.0, abs(v)):
            parts.append(f"{v.real:+.4g}" + ("*" if v.real > 1e-9 else ""))
        elif v.imag > 0:
            parts.append(f"{v.real:+.4g}±{v.imag:.4g}j" + ("*" if v.real > 1e-9 else ""))
    return ", ".join(parts) + " 1/s"


def transmission_zeros(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Finite transmission zeros of a square system: the s where Rosenbrock's matrix loses rank.

    The generalised eigenvalues of ([[A, B], [-C, -D]], [[I, 0], [0, 0]]): at a zero z there are
    x0, u0 not both zero with (z I - A) x0 = B u0 and C x0 + D u0 = 0.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (m, n), (m, m).

    Returns
    -------
    ndarray of complex
        The finite zeros, sorted by real part.
    """
    n, m = B.shape
    if C.shape[0] != m:
        raise InputError(f"transmission zeros need as many outputs as inputs, got {C.shape[0]} and {m}")
    M = np.block([[A, B], [-C, -D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    z = scipy.linalg.eigvals(M, N)
    scale = max(1.0, float(np.max(np.abs(A))))
    z = z[np.isfinite(z) & (np.abs(z) < 1e8 * scale)]
    return z[np.lexsort((z.imag, z.real))]


def _modes(A: np.ndarray, names: tuple[str, ...]) -> list[Mode]:
    ev, R = np.linalg.eig(A)
    L = np.linalg.inv(R)
    part = np.abs(R * L.T)  # part[i, k]: participation of state i in eigenvalue k (columns sum to 1)
    groups = dict(_RIGID_GROUPS)
    for i in range(1, (len(names) - 5) // 2 + 1):
        groups[f"flexible mode {i}"] = (f"eta{i}", f"eta{i}_dot")
    idx = {g: [names.index(s) for s in members] for g, members in groups.items()}
    out, used = [], np.zeros(len(ev), dtype=bool)
    for k in np.lexsort((ev.imag, ev.real)):
        if used[k] or ev[k].imag < -1e-12 * max(1.0, abs(ev[k])):
            continue  # a conjugate is listed with its partner of positive imaginary part
        used[k] = True
        col = part[:, k] / max(part[:, k].sum(), 1e-300)
        share = {g: float(col[i].sum()) for g, i in idx.items()}
        name = max(share, key=lambda g: share[g])
        pair = abs(ev[k].imag) > 1e-12 * max(1.0, abs(ev[k]))
        if name == "slow rigid":  # V, gamma, h: the oscillatory phugoid, or the real height mode (density gradient)
            name = "phugoid" if pair else "height mode"
        if pair:
            j = int(np.argmin(np.abs(ev - np.conj(ev[k])) + used * 1e300))
            used[j] = True
            poles: tuple[complex, ...] = (complex(ev[k].real, abs(ev[k].imag)), complex(ev[k].real, -abs(ev[k].imag)))
        else:
            poles = (complex(ev[k].real, 0.0),)
        out.append(Mode(name, poles, {g: round(v, 6) for g, v in share.items()}))
    return sorted(out, key=lambda m: (round(m.natural_frequency, 9), m.poles[0].real))


def linearize(
    params: PlantParameters, V_ft_s: float, h_ft: float, outputs: tuple[str, ...] = ("V", "h")
) -> LinearModel:
    """Linearise the full model (eqs. 1-12) at its trim at (V, h), gamma = 0, Q = 0.

    Parameters
    ----------
    params : PlantParameters
        The vehicle (:func:`hfvlab.plant.load_parameters`); no disturbances, no faults.
    V_ft_s : float
        Speed [ft/s], in (0, 30000].
    h_ft : float
        Altitude [ft], in (-10000, 300000].
    outputs : tuple of str
        States measured as outputs (default ``("V", "h")``, the paper's tracked outputs).

    Returns
    -------
    LinearModel

    Raises
    ------
    ParameterError
        V or h out of range.
    TrimError
        No trim inside the actuator limits.
    InputError
        An output that is not a state.

    Examples
    --------
    >>> from hfvlab.plant import load_parameters
    >>> lin = linearize(load_parameters("rigid"), 7700.0, 88000.0)
    >>> [m.name for m in lin.modes() if m.unstable]
    ['short period']
    """
    names, units = state_names(params.n_modes), state_units(params.n_modes)
    if not outputs or any(o not in names for o in outputs):
        bad = next((o for o in outputs if o not in names), "(none)")
        raise InputError(f"linearize.outputs: {bad!r} is not a state; accepted one or more of {', '.join(names)}")
    r = trim(params, V_ft_s, h_ft)
    A, B = jacobian.py_func(r.x, r.u, pack_parameters(params))
    C = np.zeros((len(outputs), len(names)))
    for i, o in enumerate(outputs):
        C[i, names.index(o)] = 1.0
    return LinearModel(
        A=A, B=B, C=C, D=np.zeros((len(outputs), B.shape[1])),
        state_names=names, state_units=units,
        input_names=INPUTS.names, input_units=INPUTS.units,
        output_names=tuple(outputs), output_units=tuple(units[names.index(o)] for o in outputs),
        trim=r, params_name=params.name,
    )  # fmt: skip
