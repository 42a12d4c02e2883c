"""Scenarios: everything about a flight except the controller, as validated data (D6-D13).

A scenario names the parameter set, the plant model, coefficient uncertainty, reverse faults,
actuator limits, disturbances, the initial condition, the reference commands, the constraint box,
a divergence envelope and the integration settings. It round-trips through TOML
(``hfvlab scenario show paper-v1 > s.toml``; edit; ``hfvlab simulate s.toml``). Angles are in
degrees in the file and converted to radians internally (D5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..plant.perturbations import Disturbance
from ..reference import ReferenceFilter

__all__ = [
    "StateBox",
    "Sensors",
    "InitialCondition",
    "Uncertainty",
    "Faults",
    "ActuatorLimits",
    "References",
    "SimulationSettings",
    "Scenario",
    "load_scenario_file",
]

BOX_FIELDS = ("V_ft_s", "h_ft", "gamma_deg", "alpha_deg", "Q_deg_s")
_TO_INTERNAL = (1.0, 1.0, math.pi / 180, math.pi / 180, math.pi / 180)


@dataclass(frozen=True)
class StateBox:
    """Open intervals (lo, hi) for V [ft/s], h [ft], gamma, alpha [deg], Q [deg/s].

    Attributes
    ----------
    V_ft_s, h_ft, gamma_deg, alpha_deg, Q_deg_s : (float, float)
        (lo, hi) with lo < hi, in ft/s, ft, deg, deg, deg/s.
    """

    V_ft_s: tuple[float, float]
    h_ft: tuple[float, float]
    gamma_deg: tuple[float, float]
    alpha_deg: tuple[float, float]
    Q_deg_s: tuple[float, float]

    def __post_init__(self) -> None:
        for name in BOX_FIELDS:
            object.__setattr__(self, name, v.interval(f"box.{name}", getattr(self, name)))

    def internal(self) -> np.ndarray:
        """(5, 2) array of (lo, hi) in ft/s, ft, rad, rad, rad/s.

        Returns
        -------
        ndarray, shape (5, 2)
            Rows V, h, gamma, alpha, Q.
        """
        return np.array(
            [[getattr(self, n)[0] * k, getattr(self, n)[1] * k] for n, k in zip(BOX_FIELDS, _TO_INTERNAL, strict=True)]
        )

    def contains_internal(self, x5: np.ndarray) -> list[str]:
        """Names of the states of x5 = [V, h, gamma, alpha, Q] (internal units) outside the box.

        Parameters
        ----------
        x5 : ndarray, shape (>= 5,)
            [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s)]; a NaN counts as outside.

        Returns
        -------
        list of str
            Field names (``"V_ft_s"``, ..., ``"Q_deg_s"``) of the states not strictly inside; empty when all are.
        """
        b = self.internal()
        return [BOX_FIELDS[i] for i in range(5) if not b[i, 0] < x5[i] < b[i, 1]]


@dataclass(frozen=True)
class InitialCondition:
    """Initial state (D6): V, h, gamma, Q as given; alpha and the modes at the trim of the unperturbed set.

    ``omega`` optionally overrides the controller's initial Nussbaum arguments (Fig. 7's cases).

    Attributes
    ----------
    V_ft_s, h_ft : float
        Initial speed [ft/s] and altitude [ft].
    gamma_deg, Q_deg_s : float
        Initial flight-path angle [deg] and pitch rate [deg/s].
    trim_V_ft_s, trim_h_ft : float
        Where the unperturbed set is trimmed for alpha, the inputs and the modes [ft/s, ft].
    omega : 4 floats or None
        Initial omega_1..omega_4 [-], or None for the controller's own.
    """

    V_ft_s: float = 7699.0
    h_ft: float = 87999.0
    gamma_deg: float = 0.0
    Q_deg_s: float = 0.0
    trim_V_ft_s: float = 7700.0
    trim_h_ft: float = 88000.0
    omega: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        v.number("initial.V_ft_s", self.V_ft_s, 0.0, 30000.0, lo_open=True, unit="ft/s")
        v.number("initial.h_ft", self.h_ft, -10000.0, 300000.0, unit="ft")
        v.number("initial.gamma_deg", self.gamma_deg, -90, 90, lo_open=True, hi_open=True, unit="deg")
        v.number("initial.Q_deg_s", self.Q_deg_s, unit="deg/s")
        v.number("initial.trim_V_ft_s", self.trim_V_ft_s, 0.0, 30000.0, lo_open=True, unit="ft/s")
        v.number("initial.trim_h_ft", self.trim_h_ft, -10000.0, 300000.0, unit="ft")
        if self.omega is not None:
            object.__setattr__(self, "omega", v.vector("initial.omega", self.omega, 4, v.number))


@dataclass(frozen=True)
class Uncertainty:
    """Coefficient uncertainty Delta_i ~ U[-bound, bound] from one seed (D12).

    Attributes
    ----------
    enabled : bool
        Perturb the coefficients.
    seed : int
        Seed, >= 0 (:func:`hfvlab.plant.perturbations.draw_uncertainty`).
    bound : float
        Half-width, in [0, 1).
    """

    enabled: bool = True
    seed: int = 0
    bound: float = 0.2

    def __post_init__(self) -> None:
        v.boolean("uncertainty.enabled", self.enabled)
        v.integer("uncertainty.seed", self.seed, 0, v.MAX_SEED)
        v.number("uncertainty.bound", self.bound, 0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class Faults:
    """Reverse faults on Phi and de from ``t_s`` on (D11).

    Attributes
    ----------
    Phi_reversed, de_reversed : bool
        Reverse the fuel-equivalence-ratio and/or elevator command.
    t_s : float
        Fault onset [s], >= 0.
    """

    Phi_reversed: bool = True
    de_reversed: bool = True
    t_s: float = 0.0

    def __post_init__(self) -> None:
        v.boolean("faults.Phi_reversed", self.Phi_reversed)
        v.boolean("faults.de_reversed", self.de_reversed)
        v.nonnegative("faults.t_s", self.t_s, "s")


ACTUATOR_ORDERS = (0, 1, 2)


@dataclass(frozen=True)
class ActuatorLimits:
    """Saturation limits (D10), applied after the faults; actuator dynamics, rate limits and an input delay.

    The paper's actuators are ideal (``order = 0``, no delay): the applied input is the command after
    the faults and saturation. With ``order`` 1 or 2 the applied input follows that command through a
    first-order lag of bandwidth omega, or a second-order system of natural frequency omega and damping
    zeta, whose rate is limited (:mod:`hfvlab.sim.hardware`); the actuators start at the trim.

    Attributes
    ----------
    Phi : (float, float)
        Fuel equivalence ratio limits [-].
    de_deg : (float, float)
        Elevator limits [deg].
    saturate : bool
        Apply the limits.
    order : {0, 1, 2}
        Actuator dynamics: 0 none (the paper), 1 first order, 2 second order.
    omega_rad_s : (float, float)
        Bandwidth (order 1) or natural frequency (order 2) of the Phi and de actuators [rad/s], in (0, 1e4].
    zeta : (float, float)
        Damping of the Phi and de actuators (order 2), in (0, 10].
    Phi_rate_per_s : float or None
        Rate limit of Phi [1/s] (None: none; order 1 or 2).
    de_rate_deg_s : float or None
        Rate limit of the elevator [deg/s] (None: none; order 1 or 2).
    delay_s : float
        Pure delay between the controller's commands and the actuators [s], in [0, 10].
    """

    Phi: tuple[float, float] = (0.05, 1.2)
    de_deg: tuple[float, float] = (-20.0, 20.0)
    saturate: bool = True
    order: int = 0
    omega_rad_s: tuple[float, float] = (20.0, 50.0)
    zeta: tuple[float, float] = (0.7, 0.7)
    Phi_rate_per_s: float | None = None
    de_rate_deg_s: float | None = None
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "Phi", v.interval("actuators.Phi", self.Phi))
        object.__setattr__(self, "de_deg", v.interval("actuators.de_deg", self.de_deg, "deg"))
        v.boolean("actuators.saturate", self.saturate)
        v.choice("actuators.order", self.order, ACTUATOR_ORDERS)
        w = v.vector("actuators.omega_rad_s", self.omega_rad_s, 2,
                     lambda f, x: v.number(f, x, 0.0, 1e4, lo_open=True, unit="rad/s"))  # fmt: skip
        object.__setattr__(self, "omega_rad_s", tuple(float(x) for x in w))
        z = v.vector("actuators.zeta", self.zeta, 2, lambda f, x: v.number(f, x, 0.0, 10.0, lo_open=True))
        object.__setattr__(self, "zeta", tuple(float(x) for x in z))
        if self.Phi_rate_per_s is not None:
            v.positive("actuators.Phi_rate_per_s", self.Phi_rate_per_s, "1/s")
        if self.de_rate_deg_s is not None:
            v.positive("actuators.de_rate_deg_s", self.de_rate_deg_s, "deg/s")
        if self.order == 0 and (self.Phi_rate_per_s is not None or self.de_rate_deg_s is not None):
            raise InputError("actuators: a rate limit needs actuator dynamics: accepted order = 1 or 2 with "
                             "Phi_rate_per_s or de_rate_deg_s")  # fmt: skip
        v.number("actuators.delay_s", self.delay_s, 0.0, 10.0, unit="s")

    DEFAULT_HARDWARE = ("order", "omega_rad_s", "zeta", "Phi_rate_per_s", "de_rate_deg_s", "delay_s")
    """Fields beyond the paper: left out of the scenario's mapping while they hold their defaults (so the
    paper's scenarios, their fingerprints and stored campaigns are unchanged)."""


@dataclass(frozen=True)
class Sensors:
    """What the controller measures of V, h, gamma, alpha, Q: a delay, a bias and band-limited noise.

    The paper measures every state exactly (all zero here). Noise: seeded Gaussian samples of the given
    standard deviations at twice ``bandwidth_hz``, interpolated linearly (:mod:`hfvlab.sim.hardware`).

    Attributes
    ----------
    noise : 5 floats
        Standard deviations of the noise on V [ft/s], h [ft], gamma [deg], alpha [deg], Q [deg/s], >= 0.
    bias : 5 floats
        Constant offsets of V [ft/s], h [ft], gamma [deg], alpha [deg], Q [deg/s].
    bandwidth_hz : float
        Noise bandwidth [Hz], in (0, 1000].
    seed : int
        Seed of the noise (>= 0): the same noise on every machine, serial or on a cluster.
    delay_s : float
        Pure delay of the measurements [s], in [0, 10].
    """

    noise: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    bias: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    bandwidth_hz: float = 20.0
    seed: int = 0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        n = v.vector("sensors.noise", self.noise, 5, lambda f, x: v.nonnegative(f, x))
        object.__setattr__(self, "noise", tuple(float(x) for x in n))
        b = v.vector("sensors.bias", self.bias, 5, lambda f, x: v.number(f, x, -1e4, 1e4))
        object.__setattr__(self, "bias", tuple(float(x) for x in b))
        v.number("sensors.bandwidth_hz", self.bandwidth_hz, 0.0, 1000.0, lo_open=True, unit="Hz")
        v.integer("sensors.seed", self.seed, 0, v.MAX_SEED)
        v.number("sensors.delay_s", self.delay_s, 0.0, 10.0, unit="s")

    @property
    def is_ideal(self) -> bool:
        """True when the controller measures the true state (the paper)."""
        return self == Sensors()

    def internal(self) -> tuple[np.ndarray, np.ndarray]:
        """(noise standard deviations, biases) in internal units (ft/s, ft, rad, rad, rad/s)."""
        k = np.array([1.0, 1.0, math.pi / 180.0, math.pi / 180.0, math.pi / 180.0])
        return np.array(self.noise) * k, np.array(self.bias) * k


@dataclass(frozen=True)
class References:
    """Velocity and altitude commands (D7).

    Attributes
    ----------
    V : ReferenceFilter
        Velocity command [ft/s].
    h : ReferenceFilter
        Altitude command [ft].
    """

    V: ReferenceFilter = ReferenceFilter(7700.0, 8700.0)
    h: ReferenceFilter = ReferenceFilter(88000.0, 91000.0)


METHODS = ("rk4", "dopri5", "bs3", "rosw", "auto")
MAX_NOISE_SAMPLES = 20_000_000
"""Largest noise table (samples over all five states) a scenario may ask for (160 MB; the table itself is built by
:func:`hfvlab.sim.hardware.noise_table`)."""
MAX_HORIZON_S = 1.0e5
"""Longest horizon [s] a scenario accepts (27.8 h; the longest built-in flight is 1000 s)."""
MAX_RK4_STEPS = 10**9
"""Most fixed steps a run may take (about 20 min of the compiled loop)."""
MAX_RECORDS = 5_000_000
"""Most rows a run may record (about 1 kB each: every state and signal in float64; about 5 GB in all)."""


@dataclass(frozen=True)
class SimulationSettings:
    """Horizon, integration method and recording (D8).

    ``method``: ``"rk4"`` is classical RK4 at the fixed step ``dt_s`` (the paper's runs, D8);
    ``"dopri5"`` the Dormand-Prince 5(4) pair and ``"bs3"`` the Bogacki-Shampine 3(2) pair, both with
    error control per state; ``"rosw"`` the Rosenbrock-W method ROS34PW2, linearly implicit in the closed loop's
    fast states, with the same error control; ``"auto"`` the
    accuracy-controlled default that campaigns and searches use (:data:`hfvlab.sim.simulate.AUTO`,
    chosen by the work-precision study of ``benchmarks/work_precision.py``).

    ``stop_on_violation``: "auto" stops at the first constraint violation when the controller uses the
    barrier (whose laws are undefined outside the box) and records it and flies on otherwise.

    Attributes
    ----------
    horizon_s : float
        Horizon [s], > 0.
    dt_s : float
        RK4 step [s], in (0, 0.1] and <= horizon.
    record_every : int
        Record every k-th step, >= 1 (RK4); the accuracy-controlled methods record on the grid
        ``dt_s * record_every`` unless ``record_dt_s`` is given.
    stop_on_violation : {"auto", "always", "never"}
        See above.
    method : {"rk4", "dopri5", "bs3", "rosw", "auto"}
        See above.
    tolerance : float or None
        Accuracy-controlled methods: the absolute tolerance of each state is ``tolerance`` times its
        typical size (:attr:`hfvlab.sim.layout.ClosedLoopLayout.scales`: 1 ft/s, 1 ft, 1e-3 rad, ...),
        in [1e-14, 1e-2]; None takes the method's default.
    record_dt_s : float or None
        Accuracy-controlled methods: the recording grid [s], > 0.
    """

    horizon_s: float = 400.0
    dt_s: float = 1e-3
    record_every: int = 10
    stop_on_violation: str = "auto"
    method: str = "rk4"
    tolerance: float | None = None
    record_dt_s: float | None = None

    def __post_init__(self) -> None:
        v.number("simulation.horizon_s", self.horizon_s, 0.0, MAX_HORIZON_S, lo_open=True, unit="s")
        v.number("simulation.dt_s", self.dt_s, 0.0, 0.1, lo_open=True, unit="s")
        v.integer("simulation.record_every", self.record_every, 1)
        v.choice("simulation.stop_on_violation", self.stop_on_violation, ("auto", "always", "never"))
        v.choice("simulation.method", self.method, METHODS)
        if self.tolerance is not None:
            v.number("simulation.tolerance", self.tolerance, 1e-14, 1e-2)
        if self.record_dt_s is not None:
            v.positive("simulation.record_dt_s", self.record_dt_s, "s")
        if self.dt_s > self.horizon_s:
            raise InputError(f"simulation.dt_s = {self.dt_s} must not exceed horizon_s = {self.horizon_s}")
        # limits checked before anything is allocated or integrated
        if self.method == "rk4" and self.horizon_s / self.dt_s > MAX_RK4_STEPS:
            raise InputError(f"simulation.dt_s = {self.dt_s:g} s over horizon_s = {self.horizon_s:g} s is "
                             f"{self.horizon_s / self.dt_s:.3g} RK4 steps; accepted at most {MAX_RK4_STEPS:.0e}: a "
                             "larger dt_s, a shorter horizon, or an accuracy-controlled method")  # fmt: skip
        if self.n_records > MAX_RECORDS:
            raise InputError(f"simulation: horizon_s = {self.horizon_s:g} s recorded every {self.record_interval_s:g} s "
                             f"is {self.n_records:.3g} records (about {self.n_records / 1e6:.3g} GB); accepted at most "
                             f"{MAX_RECORDS:,} (about {MAX_RECORDS / 1e6:g} GB): raise record_every (or record_dt_s) "
                             "or shorten horizon_s")  # fmt: skip

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps, round(horizon_s / dt_s)."""
        return int(round(self.horizon_s / self.dt_s))

    @property
    def record_interval_s(self) -> float:
        """The time between two records [s]: ``dt_s * record_every`` (RK4) or :attr:`record_grid_s`."""
        return self.dt_s * self.record_every if self.method == "rk4" else self.record_grid_s

    @property
    def n_records(self) -> int:
        """Rows the run will record (about 1 kB each): horizon over the record interval."""
        return int(self.horizon_s / self.record_interval_s) + 1

    @property
    def record_grid_s(self) -> float:
        """The recording grid of the accuracy-controlled methods [s]."""
        return self.record_dt_s if self.record_dt_s is not None else self.dt_s * self.record_every


def _default_envelope() -> StateBox:
    return StateBox((3000.0, 15000.0), (50000.0, 150000.0), (-30.0, 30.0), (-30.0, 30.0), (-100.0, 100.0))


@dataclass(frozen=True)
class Scenario:
    """A complete flight scenario (everything but the controller).

    Attributes
    ----------
    id : str
        Registry identifier with version suffix, e.g. ``paper-v1``.
    params : str
        Parameter set name or TOML path (D1).
    model : {"full", "design"}
        Fly the full model (1)-(12), or the design model (13)-(14) with ``design_signs`` imposed (D15).
    constraints : StateBox
        The paper's constraint box (D9); leaving it is CONSTRAINT_VIOLATED.
    envelope : StateBox
        A wide box whose exit means the run has DIVERGED.
    description : str
        Free text.
    design_signs : 4 ints
        Signs imposed on the design model's gains (``model = "design"`` only).
    uncertainty, faults, actuators, sensors, disturbance, initial, references, simulation
        The sections (:class:`Uncertainty`, :class:`Faults`, :class:`ActuatorLimits`, :class:`Sensors`,
        :class:`~hfvlab.plant.Disturbance`, :class:`InitialCondition`, :class:`References`,
        :class:`SimulationSettings`).
    """

    id: str = "custom-v1"
    description: str = ""
    params: str = "flexible"
    model: str = "full"
    design_signs: tuple[int, int, int, int] = (1, 1, 1, 1)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    faults: Faults = field(default_factory=Faults)
    actuators: ActuatorLimits = field(default_factory=ActuatorLimits)
    sensors: Sensors = field(default_factory=Sensors)
    disturbance: Disturbance = field(default_factory=Disturbance.paper)
    initial: InitialCondition = field(default_factory=InitialCondition)
    references: References = field(default_factory=References)
    constraints: StateBox = field(
        default_factory=lambda: StateBox((7600.0, 8800.0), (84500.0, 91500.0), (-0.05, 0.3), (1.0, 2.2), (-1.5, 2.0))
    )
    envelope: StateBox = field(default_factory=_default_envelope)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)

    def __post_init__(self) -> None:
        v.string("scenario.id", self.id)
        if not self.id.isprintable():  # (its length is capped where it is read: a sample's id extends it)
            raise InputError(f"scenario.id = {v.brief(self.id)}: accepted printable characters (no newline, tab or "
                             "NUL)")  # fmt: skip
        v.string("scenario.params", self.params)
        v.choice("scenario.model", self.model, ("full", "design"))
        signs = v.vector("scenario.design_signs", self.design_signs, 4, lambda f, s: v.choice(f, s, (1, -1)))
        object.__setattr__(self, "design_signs", tuple(int(s) for s in signs))
        if self.model == "full" and self.design_signs != (1, 1, 1, 1):
            raise InputError("scenario.design_signs: signs can only be imposed with model = 'design'")
        for ch, key, unit in (("V", "V_ft_s", "ft/s"), ("h", "h_ft", "ft")):
            ref, box = getattr(self.references, ch), getattr(self.envelope, key)
            for end in ("start", "target"):
                val = getattr(ref, end)
                if not box[0] < val < box[1]:  # a command no flight can follow: refused before anything runs
                    raise InputError(f"reference.{ch}.{end} = {val:g} {unit} is outside envelope.{key} = "
                                     f"({box[0]:g}, {box[1]:g}) {unit}: accepted a command inside the envelope "
                                     "(a run that leaves it has DIVERGED)")  # fmt: skip
        self._check_hardware()
        ic = self.initial
        x5 = np.array([ic.V_ft_s, ic.h_ft, math.radians(ic.gamma_deg), math.nan, math.radians(ic.Q_deg_s)])
        for name in self.constraints.contains_internal(x5):
            if name == "alpha_deg":
                continue  # alpha comes from the trim; checked when the scenario is built
            field_name = {"V_ft_s": "V_ft_s", "h_ft": "h_ft", "gamma_deg": "gamma_deg", "Q_deg_s": "Q_deg_s"}[name]
            lo, hi = getattr(self.constraints, name)
            raise InputError(
                f"initial.{field_name} = {getattr(ic, field_name):g} is outside the constraint box: "
                f"accepted ({lo:g}, {hi:g})"
            )

    def _check_hardware(self) -> None:
        """Limits of the hardware options that depend on the simulation settings (before any allocation)."""
        sim, sen = self.simulation, self.sensors
        if any(x > 0.0 for x in sen.noise):
            n = 5 * (sim.horizon_s * 2.0 * sen.bandwidth_hz + 3)
            if n > MAX_NOISE_SAMPLES:
                raise InputError(f"sensors.bandwidth_hz = {sen.bandwidth_hz:g} Hz over simulation.horizon_s = "
                                 f"{sim.horizon_s:g} s is {n:.3g} noise samples; accepted at most "
                                 f"{MAX_NOISE_SAMPLES:.0e} (bandwidth_hz x horizon_s <= "
                                 f"{MAX_NOISE_SAMPLES / 10:.0e})")  # fmt: skip
        if sim.method == "rk4":
            for name, d in (("actuators.delay_s", self.actuators.delay_s), ("sensors.delay_s", sen.delay_s)):
                if 0.0 < d < sim.dt_s:
                    raise InputError(f"{name} = {d:g} s is shorter than the RK4 step simulation.dt_s = "
                                     f"{sim.dt_s:g} s: accepted a delay of 0 or >= dt_s (or an "
                                     "accuracy-controlled method)")  # fmt: skip

    @property
    def is_ideal_hardware(self) -> bool:
        """True when actuators, sensors and delays are the paper's (instant, exact, none)."""
        a = self.actuators
        return self.sensors.is_ideal and a.order == 0 and a.delay_s == 0.0

    # ---- derived --------------------------------------------------------------------------------
    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Fields of :class:`Scenario` (e.g. ``uncertainty=Uncertainty(seed=1)``, ``id="my-v1"``).

        Returns
        -------
        Scenario
        """
        return replace(self, **changes)

    def with_simulation(self, **changes: Any) -> Scenario:
        """A copy with some simulation settings changed (e.g. ``horizon_s``, ``dt_s``).

        Parameters
        ----------
        **changes
            Fields of :class:`SimulationSettings`: ``horizon_s`` [s], ``dt_s`` [s], ``record_every``,
            ``stop_on_violation``.

        Returns
        -------
        Scenario
        """
        return replace(self, simulation=replace(self.simulation, **changes))

    # ---- TOML -------------------------------------------------------------------------------------
    def to_mapping(self, complete: bool = False) -> dict[str, Any]:
        """TOML-ready mapping (round-trips through :meth:`from_mapping`).

        Parameters
        ----------
        complete : bool
            Also write the options beyond the paper (``[sensors]``, the actuator dynamics and delay) while
            they hold their defaults; otherwise they are left out, so that the paper's scenarios keep their
            mappings and fingerprints.

        Returns
        -------
        dict
            The scalars and one table per section (``reference`` holds ``V`` and ``h``); angles in deg,
            tuples as lists, unset optional values omitted.
        """

        def plain(obj: Any, quiet: tuple[str, ...] = ()) -> Any:
            out = {}
            default = type(obj)() if quiet else None
            for f in fields(obj):
                val = getattr(obj, f.name)
                if val is None or (f.name in quiet and val == getattr(default, f.name)):
                    continue
                out[f.name] = list(val) if isinstance(val, tuple) else val
            return out

        quiet = () if complete else ActuatorLimits.DEFAULT_HARDWARE
        hardware = {"sensors": plain(self.sensors)} if complete or not self.sensors.is_ideal else {}
        return {
            "id": self.id,
            "description": self.description,
            "params": self.params,
            "model": self.model,
            "design_signs": list(self.design_signs),
            "uncertainty": plain(self.uncertainty),
            "faults": plain(self.faults),
            "actuators": plain(self.actuators, quiet),
            **hardware,
            "disturbance": plain(self.disturbance),
            "initial": plain(self.initial),
            "reference": {"V": plain(self.references.V), "h": plain(self.references.h)},
            "constraints": plain(self.constraints),
            "envelope": plain(self.envelope),
            "simulation": plain(self.simulation),
        }

    @classmethod
    def from_mapping(cls, t: Any, where: str = "scenario") -> Scenario:
        """Validate a mapping of the scenario schema; missing tables take the paper-v1 values.

        Missing fields of a given table take the paper-v1 values too.

        Parameters
        ----------
        t : mapping
            The schema of :meth:`to_mapping`.
        where : str
            Name of the mapping in error messages.

        Returns
        -------
        Scenario

        Raises
        ------
        InputError
            Unknown fields or invalid values (the message names the field).
        """
        t = v.table(where, t)
        known = {
            "id",
            "description",
            "params",
            "model",
            "design_signs",
            "uncertainty",
            "faults",
            "actuators",
            "sensors",
            "disturbance",
            "initial",
            "reference",
            "constraints",
            "envelope",
            "simulation",
        }
        v.no_unknown(where, t, known)
        base = cls()

        def sub(name: str, klass: type, default: Any) -> Any:
            if name not in t:
                return default
            tab = dict(v.table(f"{name}", t[name]))
            v.no_unknown(name, tab, {f.name for f in fields(klass)})
            merged = {f.name: getattr(default, f.name) for f in fields(klass)}
            for key, val in tab.items():
                merged[key] = tuple(val) if isinstance(val, list) else val
            try:
                return klass(**merged)
            except TypeError as exc:  # pragma: no cover
                raise InputError(f"{name}: {exc}") from None
            except InputError as exc:
                if klass is StateBox:  # name the box (constraints or envelope), not the generic "box"
                    raise InputError(str(exc).replace("box.", f"{name}.", 1)) from None
                raise

        refs = base.references
        if "reference" in t:
            rt = v.table("reference", t["reference"])
            v.no_unknown("reference", rt, {"V", "h"})
            vals = {}
            for ch in ("V", "h"):
                default = getattr(refs, ch)
                if ch in rt:
                    tab = dict(v.table(f"reference.{ch}", rt[ch]))
                    v.no_unknown(f"reference.{ch}", tab, {f.name for f in fields(ReferenceFilter)})
                    merged = {f.name: getattr(default, f.name) for f in fields(ReferenceFilter)} | tab
                    try:
                        vals[ch] = ReferenceFilter(**merged)
                    except InputError as exc:
                        raise InputError(str(exc).replace("reference.", f"reference.{ch}.", 1)) from None
                else:
                    vals[ch] = default
            refs = References(**vals)
        scalars = {k: t[k] for k in ("id", "description", "params", "model") if k in t}
        if "design_signs" in t:
            scalars["design_signs"] = (
                tuple(t["design_signs"]) if isinstance(t["design_signs"], list) else t["design_signs"]
            )
        for key in ("description",):
            if key in scalars:
                v.string(f"scenario.{key}", scalars[key])
        if "id" in scalars:  # a name shown in summaries, tables and reports: one line of printable text
            v.label("scenario.id" if where == "scenario" else f"{where}: scenario.id", scalars["id"])
        return cls(
            uncertainty=sub("uncertainty", Uncertainty, base.uncertainty),
            faults=sub("faults", Faults, base.faults),
            actuators=sub("actuators", ActuatorLimits, base.actuators),
            sensors=sub("sensors", Sensors, base.sensors),
            disturbance=sub("disturbance", Disturbance, base.disturbance),
            initial=sub("initial", InitialCondition, base.initial),
            references=refs,
            constraints=sub("constraints", StateBox, base.constraints),
            envelope=sub("envelope", StateBox, base.envelope),
            simulation=sub("simulation", SimulationSettings, base.simulation),
            **scalars,
        )


def load_scenario_file(path: str | Path) -> Scenario:
    """Load a scenario TOML file.

    Parameters
    ----------
    path : str or Path
        A file of the schema of :meth:`Scenario.to_mapping` (omitted fields take the paper-v1 values).

    Returns
    -------
    Scenario

    Raises
    ------
    InputError
        Unreadable file, invalid TOML, unknown fields or invalid values.
    """
    p = Path(path)
    data = v.read_toml(p, "scenario file")
    params = data.get("params")
    if isinstance(params, str):
        data = {**data, "params": _beside(p, params)}
    return Scenario.from_mapping(data, where=p.name)


def _beside(scenario_file: Path, params: str) -> str:
    """A parameter file named relative to a scenario file is read from that file's folder (as plans read theirs)."""
    from ..plant.parameters import builtin_set_names

    if params in builtin_set_names():
        return params
    path_text, sep, set_name = params.partition(":") if not Path(params).exists() else (params, "", "")
    if Path(path_text).is_absolute():
        return params
    return str(scenario_file.parent / path_text) + sep + set_name
