"""Perturbations of the plant as explicit transforms that return new objects.

- coefficient uncertainty C_i = C_i* (1 + Delta_i), Delta_i ~ U[-b, b], seeded (D12);
- reverse faults on Phi and de between flight computer and actuator (D11, paper Fig. 2);
- actuator saturation acting after the fault (D10);
- the additive disturbances of Section V (D13).

Nothing here mutates its input: every function returns a new frozen object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba.extending import register_jitable

from ..flat import FlatLayout
from .parameters import ParameterError, PlantParameters

__all__ = [
    "Actuators",
    "Disturbance",
    "draw_uncertainty",
    "with_uncertainty",
    "actuate",
    "ACTUATOR_VECTOR",
]


def draw_uncertainty(params: PlantParameters, seed: int, bound: float = 0.2) -> dict[str, float]:
    """Draw Delta_i ~ U[-bound, bound] for every uncertain coefficient of ``params`` (D12).

    The draw order is :meth:`PlantParameters.uncertain_coefficients` (lift, drag, moment, thrust);
    the generator is ``numpy.random.default_rng(numpy.random.SeedSequence(seed))``, so a seed gives
    the same draws on every machine.

    Parameters
    ----------
    params : PlantParameters
        The nominal set (its coefficients define the names and the order of the draws).
    seed : int
        Non-negative integer seed.
    bound : float
        Half-width of the uniform distribution, in [0, 1).

    Returns
    -------
    dict of str to float
        ``section.field`` -> Delta_i, for :meth:`PlantParameters.perturbed`.

    Raises
    ------
    ParameterError
        A negative or non-integer seed, or a bound outside [0, 1).
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ParameterError(f"uncertainty.seed = {seed!r} is out of range: accepted integers >= 0")
    if not (isinstance(bound, int | float) and math.isfinite(bound) and 0.0 <= bound < 1.0):
        raise ParameterError(f"uncertainty.bound = {bound!r} is out of range: accepted [0, 1)")
    names = params.uncertain_coefficients()
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    values = rng.uniform(-bound, bound, size=len(names))
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def with_uncertainty(params: PlantParameters, seed: int, bound: float = 0.2) -> PlantParameters:
    """Return ``params`` with every aerodynamic and thrust coefficient scaled by (1 + Delta_i) (D12).

    Parameters
    ----------
    params : PlantParameters
        The set to perturb.
    seed : int
        Non-negative integer seed (see :func:`draw_uncertainty`).
    bound : float
        Half-width of the uniform distribution of Delta_i, in [0, 1).

    Returns
    -------
    PlantParameters
        C_i = C_i* (1 + Delta_i) for every name of :meth:`PlantParameters.uncertain_coefficients`.
    """
    return params.perturbed(draw_uncertainty(params, seed, bound))


ACTUATOR_VECTOR = FlatLayout(
    "actuator vector",
    [("Phi_sign", 1, "-", (), "-1 when the throttle is reversed"), ("de_sign", 1, "-", (), "-1: elevator reversed"),
     ("fault_t", 1, "s", (), "onset of the faults"), ("sat_on", 1, "-", (), "1: saturate"),
     ("Phi_min", 1), ("Phi_max", 1), ("de_min", 1, "rad"), ("de_max", 1, "rad")],
)  # fmt: skip
"""The flat actuator vector of :meth:`Actuators.pack`: sign and limits per channel, fault time."""
_A = ACTUATOR_VECTOR.at


@dataclass(frozen=True)
class Actuators:
    """Actuator chain between flight computer and plant: reverse fault, then saturation (D10, D11).

    Attributes
    ----------
    Phi_min, Phi_max : float
        Fuel equivalence ratio limits (paper: [0.05, 1.2]).
    de_min_rad, de_max_rad : float
        Elevator limits [rad] (paper: [-20 deg, 20 deg]).
    saturate : bool
        Apply the limits (after the fault).
    Phi_reversed, de_reversed : bool
        Reverse fault: the actuator receives -1 times the command from ``fault_time_s`` on.
    fault_time_s : float
        Onset of the reverse faults [s].
    """

    Phi_min: float = 0.05
    Phi_max: float = 1.2
    de_min_rad: float = math.radians(-20.0)
    de_max_rad: float = math.radians(20.0)
    saturate: bool = True
    Phi_reversed: bool = False
    de_reversed: bool = False
    fault_time_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("Phi_min", "Phi_max", "de_min_rad", "de_max_rad", "fault_time_s"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"actuators.{name} = {v!r} is out of range: accepted a finite number")
        if not self.Phi_min < self.Phi_max:
            raise ParameterError(f"actuators.Phi_min = {self.Phi_min} must be below Phi_max = {self.Phi_max}")
        if not self.de_min_rad < self.de_max_rad:
            raise ParameterError(
                f"actuators.de_min_rad = {self.de_min_rad} must be below de_max_rad = {self.de_max_rad}"
            )
        if self.fault_time_s < 0:
            raise ParameterError(f"actuators.fault_time_s = {self.fault_time_s} is out of range: accepted [0, inf) s")

    def with_reverse_faults(self, Phi: bool = True, de: bool = True, t_s: float = 0.0) -> Actuators:
        """Return a copy whose Phi and/or de commands are reversed from ``t_s`` on (D11).

        Parameters
        ----------
        Phi, de : bool
            Reverse the fuel-equivalence-ratio and/or the elevator command (False removes a fault).
        t_s : float
            Fault onset [s], >= 0.

        Returns
        -------
        Actuators
        """
        return replace(self, Phi_reversed=Phi, de_reversed=de, fault_time_s=t_s)

    def with_saturation(
        self,
        Phi: tuple[float, float] | None = None,
        de_rad: tuple[float, float] | None = None,
    ) -> Actuators:
        """Return a copy that saturates, optionally with new limits (D10).

        Parameters
        ----------
        Phi : (lo, hi), optional
            Fuel equivalence ratio limits [-]; default: keep the current ones.
        de_rad : (lo, hi), optional
            Elevator limits [rad]; default: keep the current ones.

        Returns
        -------
        Actuators
        """
        lo, hi = Phi if Phi is not None else (self.Phi_min, self.Phi_max)
        dlo, dhi = de_rad if de_rad is not None else (self.de_min_rad, self.de_max_rad)
        return replace(self, saturate=True, Phi_min=lo, Phi_max=hi, de_min_rad=dlo, de_max_rad=dhi)

    def without_saturation(self) -> Actuators:
        """Return a copy that passes commands through unlimited (faults still act).

        Returns
        -------
        Actuators
        """
        return replace(self, saturate=False)

    def pack(self) -> np.ndarray:
        """Flat float vector for :func:`actuate`.

        Returns
        -------
        ndarray, shape (8,)
            [Phi sign (+-1), de sign (+-1), fault time (s), saturate (0/1), Phi_min, Phi_max,
            de_min (rad), de_max (rad)].
        """
        return ACTUATOR_VECTOR.pack({
            "Phi_sign": -1.0 if self.Phi_reversed else 1.0, "de_sign": -1.0 if self.de_reversed else 1.0,
            "fault_t": self.fault_time_s, "sat_on": 1.0 if self.saturate else 0.0, "Phi_min": self.Phi_min,
            "Phi_max": self.Phi_max, "de_min": self.de_min_rad, "de_max": self.de_max_rad,
        })  # fmt: skip

    def contains(self, Phi: float, de_rad: float) -> bool:
        """True when (Phi, de) lies inside the limits.

        Parameters
        ----------
        Phi : float
            Fuel equivalence ratio [-].
        de_rad : float
            Elevator deflection [rad].

        Returns
        -------
        bool
            Phi_min <= Phi <= Phi_max and de_min_rad <= de_rad <= de_max_rad (closed limits).
        """
        return self.Phi_min <= Phi <= self.Phi_max and self.de_min_rad <= de_rad <= self.de_max_rad


@register_jitable
def actuate(t: float, Phi_cmd: float, de_cmd: float, a: np.ndarray) -> tuple[float, float]:
    """Applied inputs from commanded ones: reverse fault (from t_fault on), then saturation.

    Parameters
    ----------
    t : float
        Time [s]; the faults act for t >= fault time.
    Phi_cmd : float
        Commanded fuel equivalence ratio [-].
    de_cmd : float
        Commanded elevator deflection [rad].
    a : ndarray, shape (8,)
        Flat actuator vector of :meth:`Actuators.pack`.

    Returns
    -------
    Phi : float
        Applied fuel equivalence ratio [-].
    de : float
        Applied elevator deflection [rad].
    """
    Phi = Phi_cmd
    de = de_cmd
    if t >= a[_A.fault_t]:
        Phi = a[_A.Phi_sign] * Phi
        de = a[_A.de_sign] * de
    if a[_A.sat_on] != 0.0:
        Phi = min(max(Phi, a[_A.Phi_min]), a[_A.Phi_max])
        de = min(max(de, a[_A.de_min]), a[_A.de_max])
    return Phi, de


@dataclass(frozen=True)
class Disturbance:
    """Additive disturbances a_V sin(w t) on V' [ft/s^2] and a_h sin(w t) on h' [ft/s] for t > t0 (D13).

    Attributes
    ----------
    enabled : bool
        Apply the disturbances (default False; :meth:`paper` enables them).
    t_start_s : float
        t0 [s], >= 0.
    a_V_ft_s2 : float
        a_V [ft/s^2].
    a_h_ft_s : float
        a_h [ft/s].
    omega_rad_s : float
        w [rad/s] (paper: pi/30).
    """

    enabled: bool = False
    t_start_s: float = 200.0
    a_V_ft_s2: float = 1.0
    a_h_ft_s: float = 2.0
    omega_rad_s: float = math.pi / 30.0

    def __post_init__(self) -> None:
        for name in ("t_start_s", "a_V_ft_s2", "a_h_ft_s", "omega_rad_s"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"disturbance.{name} = {v!r} is out of range: accepted a finite number")
        if self.t_start_s < 0:
            raise ParameterError(f"disturbance.t_start_s = {self.t_start_s} is out of range: accepted [0, inf) s")

    @classmethod
    def paper(cls) -> Disturbance:
        """sin(pi t/30) on V' and 2 sin(pi t/30) on h' for t > 200 s (Section V).

        Returns
        -------
        Disturbance
            The defaults with ``enabled=True``.
        """
        return cls(enabled=True)

    def as_tuple(self) -> tuple[bool, float, float, float, float]:
        """The ``disturbance`` argument of :func:`hfvlab.plant.flat.pack_parameters`.

        Returns
        -------
        (enabled, t_start_s, a_V_ft_s2, a_h_ft_s, omega_rad_s)
        """
        return (self.enabled, self.t_start_s, self.a_V_ft_s2, self.a_h_ft_s, self.omega_rad_s)
