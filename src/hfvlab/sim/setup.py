"""Build a closed loop from a scenario and a controller (a configuration of the family or a plug-in).

:func:`build` resolves everything once: the parameter set and its perturbations, the initial trim
(D6), the reference filters, the controller's context (boxes, reference rates, nominal signs), the
initial controller state (D18, D23), the closed-loop layout, and the model tuple the closed loop's
right-hand side reads (:mod:`hfvlab.sim.closed_loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import validation as v
from ..control.config import ControllerConfig
from ..control.family import LOOP_MEMORY, MAX_FUZZY_INPUTS
from ..control.plugin import ControllerPlugin, PluginSetup
from ..control.presets import resolve_controller
from ..control.resolved import ControllerContext, ResolvedController, initial_state, pack_parameters, resolve
from ..errors import InputError
from ..plant import Actuators, Plant, TrimResult, control_signs, load_parameters, trim
from ..plant.parameters import PlantParameters
from ..plant.perturbations import draw_uncertainty
from ..reference import ReferenceFilter, step_response
from ..scenarios.registry import resolve_scenario
from ..scenarios.scenario import Scenario
from . import hardware
from .bundles import FamilyModel, PluginModel
from .closed_loop import family_history, family_jumps, family_rhs, history, plugin_rhs
from .integrate import no_jumps
from .layout import SIGNALS_SIZE, ClosedLoopLayout

__all__ = ["ClosedLoop", "ScenarioParts", "build", "plant_for", "nominal_trim", "scenario_parts"]


@dataclass(frozen=True)
class ClosedLoop:
    """A scenario and a controller, resolved into everything a simulation needs.

    Attributes
    ----------
    scenario : Scenario
        The scenario.
    config : ControllerConfig or ControllerPlugin
        The controller.
    params_nominal : PlantParameters
        The unperturbed set.
    plant : Plant
        The plant as flown (perturbed, faults, saturation, disturbances).
    trim : TrimResult
        Trim of the unperturbed set at the scenario's trim point (D6).
    resolved : ResolvedController or None
        The family's configuration resolved against the scenario (None for a plug-in).
    layout : ClosedLoopLayout
        Layout of the closed-loop state.
    x0 : ndarray, shape (layout.size,)
        Initial closed-loop state.
    stop_on_violation : bool
        End the run at the first constraint violation.
    model : FamilyModel or PluginModel
        The arrays the right-hand side reads, by name (:mod:`hfvlab.sim.bundles`).
    rhs : function
        The closed loop's right-hand side ``rhs(t, x, model, xdot, sig)`` (plain Python, compilable).
    jumps : function
        The controller's discrete events after an accepted step, ``jumps(t, x, model) -> bool``.
    history : function
        ``history(t, x, sig, model, clear)``: keeps what the delays need at each accepted point, and forgets an
        earlier run's memory at the start of a run (:mod:`hfvlab.sim.closed_loop`).
    xmax : ndarray, shape (layout.size,)
        |x_j| above xmax_j ends the run (the Nussbaum overflow of D20; inf elsewhere).
    BOX, ENV : ndarray, shape (5, 2)
        Constraint box and divergence envelope [ft/s, ft, rad, rad, rad/s].
    nominal_signs : 4 ints
        s_1..s_4 of the unfaulted nominal model at the trim.
    """

    scenario: Scenario
    config: ControllerConfig | ControllerPlugin
    params_nominal: PlantParameters
    plant: Plant
    trim: TrimResult
    resolved: ResolvedController | None
    layout: ClosedLoopLayout
    x0: np.ndarray
    stop_on_violation: bool
    model: FamilyModel | PluginModel
    rhs: Any
    jumps: Any
    history: Any
    xmax: np.ndarray
    BOX: np.ndarray
    ENV: np.ndarray
    nominal_signs: tuple[int, int, int, int]
    hardware: hardware.Hardware | None = None

    @property
    def P(self) -> np.ndarray:
        """The flat plant vector (:func:`hfvlab.plant.flat.pack_parameters`), the model's first array."""
        return self.model.P

    @property
    def is_plugin(self) -> bool:
        """True when the controller is a plug-in."""
        return isinstance(self.config, ControllerPlugin)

    @property
    def uncertainty(self) -> dict[str, float]:
        """Relative coefficient scalings Delta_i of the flown plant (empty without uncertainty)."""
        return dict(self.plant.params.uncertainty)


def _actuators(sc: Scenario) -> Actuators:
    a = sc.actuators
    f = sc.faults
    return Actuators(
        Phi_min=a.Phi[0],
        Phi_max=a.Phi[1],
        de_min_rad=math.radians(a.de_deg[0]),
        de_max_rad=math.radians(a.de_deg[1]),
        saturate=a.saturate,
        Phi_reversed=f.Phi_reversed,
        de_reversed=f.de_reversed,
        fault_time_s=f.t_s,
    )


def pre_commands(sc: Scenario, tr: TrimResult) -> tuple[float, float]:
    """The commands (Phi, delta_e [rad]) flown before the run: before it the vehicle flew at the trim, and these are
    the commands that gave it (reversed where a fault acts from t = 0). The flight computer sent them, so a
    controller taking over may start from them (``start = "bumpless_inputs"``)."""
    f = sc.faults
    return (-tr.Phi if f.Phi_reversed and f.t_s <= 0.0 else tr.Phi,
            -tr.de_rad if f.de_reversed and f.t_s <= 0.0 else tr.de_rad)  # fmt: skip


def _hardware(sc: Scenario, tr: TrimResult, x_plant: np.ndarray, nx: int) -> hardware.Hardware:
    """The actuator, delay and sensor arrays of scenario ``sc`` (all off in the paper's scenarios)."""
    a, sen = sc.actuators, sc.sensors
    sigma, bias = sen.internal()
    rate = (a.Phi_rate_per_s if a.Phi_rate_per_s is not None else math.inf,
            math.radians(a.de_rate_deg_s) if a.de_rate_deg_s is not None else math.inf)  # fmt: skip
    pre = pre_commands(sc, tr)
    return hardware.pack(a.order, a.omega_rad_s, a.zeta, rate, a.delay_s, sen.delay_s, bias, sigma, sen.bandwidth_hz,
                         sen.seed, sc.simulation.horizon_s, pre, x_plant[:5], nx)  # fmt: skip


def plant_for(sc: Scenario, params: PlantParameters | None = None) -> Plant:
    """The plant as flown in scenario ``sc``: perturbed coefficients, faults, saturation, disturbances.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    params : PlantParameters, optional
        The nominal set (default: loaded from ``sc.params``).

    Returns
    -------
    Plant
        Full or design model (with ``sc.design_signs``) as the scenario says.
    """
    from .cache import ensure_plant_fresh

    ensure_plant_fresh()  # no stale machine code for the trims and inversions of this plant
    nominal = params if params is not None else load_parameters(sc.params)
    flown = nominal
    if sc.uncertainty.enabled:
        flown = nominal.perturbed(draw_uncertainty(nominal, sc.uncertainty.seed, sc.uncertainty.bound))
    plant = Plant(flown, actuators=_actuators(sc), disturbance=sc.disturbance)
    if sc.model == "design":
        plant = plant.as_design_model(sc.design_signs)
    return plant


def nominal_trim(sc: Scenario, params: PlantParameters) -> TrimResult:
    """Trim of the unperturbed set at the scenario's trim point (D6), inside its actuator limits.

    Parameters
    ----------
    sc : Scenario
        Gives ``initial.trim_V_ft_s`` [ft/s], ``initial.trim_h_ft`` [ft] and the actuator limits.
    params : PlantParameters
        The nominal set.

    Returns
    -------
    TrimResult

    Raises
    ------
    InputError
        No trim inside the actuator limits (the message names the scenario fields).
    """
    from ..plant.trim import TrimError
    from .cache import ensure_plant_fresh

    # before the first trim compiles the plant's functions: checked after it, a first run found no marker and
    # deleted the machine code it had just cached, and the next process compiled it again (about 19 s)
    ensure_plant_fresh()

    try:
        return trim(params, sc.initial.trim_V_ft_s, sc.initial.trim_h_ft, actuators=_actuators(sc))
    except TrimError as exc:
        a = sc.actuators
        raise InputError(
            f"no initial trim: {exc} (initial.trim_V_ft_s = {sc.initial.trim_V_ft_s:g}, initial.trim_h_ft = "
            f"{sc.initial.trim_h_ft:g}, actuators.Phi = {list(a.Phi)}, actuators.de_deg = {list(a.de_deg)})"
        ) from None


def _rate_peak(ref: ReferenceFilter) -> float:
    """Peak |r'| of a reference filter over its whole response (independent of the horizon flown)."""
    t_settle = 30.0 / (min(ref.zeta, 1.0) * ref.omega_n_rad_s)
    t = np.linspace(0.0, t_settle, 3001)
    return float(np.max(np.abs(step_response(ref, t)[1])))


@dataclass(frozen=True)
class ScenarioParts:
    """Everything of a scenario that does not depend on the controller.

    Attributes
    ----------
    scenario : Scenario
        The scenario.
    params : PlantParameters
        The unperturbed set.
    trim : TrimResult
        Its trim at the scenario's trim point.
    plant : Plant
        The plant as flown.
    x_plant0 : ndarray, shape (5 + 2 n,)
        Initial plant state.
    nominal_signs : 4 ints
        s_1..s_4 of the unfaulted nominal model at the trim.
    context : ControllerContext
        What a controller designer knows about the scenario.
    """

    scenario: Scenario
    params: PlantParameters
    trim: TrimResult
    plant: Plant
    x_plant0: np.ndarray
    nominal_signs: tuple[int, int, int, int]
    context: ControllerContext


def scenario_parts(scenario: Scenario | str | Path) -> ScenarioParts:
    """Resolve the controller-independent part of a closed loop (plant, trim, initial state, context).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, registered id or TOML path.

    Returns
    -------
    ScenarioParts
        The scenario, nominal set, nominal trim, flown plant, initial plant state (shape (5 + 2 n,): V, h,
        gamma, Q from the scenario, alpha and the modes from the trim), nominal signs and controller context.

    Raises
    ------
    InputError
        Unknown names, invalid files, an infeasible trim, or an initial state outside the constraint box.
    """
    sc = resolve_scenario(scenario)
    try:
        params = load_parameters(sc.params)
    except InputError as exc:
        raise InputError(f"scenario.params: {exc}") from None
    tr = nominal_trim(sc, params)
    plant = plant_for(sc, params)
    x_plant = tr.x.copy()
    x_plant[0] = sc.initial.V_ft_s
    x_plant[1] = sc.initial.h_ft
    x_plant[2] = math.radians(sc.initial.gamma_deg)
    x_plant[4] = math.radians(sc.initial.Q_deg_s)
    outside = sc.constraints.contains_internal(x_plant[:5])
    if outside:
        lo, hi = getattr(sc.constraints, outside[0])
        val = math.degrees(x_plant[3]) if outside[0] == "alpha_deg" else float("nan")
        raise InputError(
            f"initial state outside the constraint box: {outside[0]} = {val:.4g} not in ({lo:g}, {hi:g}); alpha is "
            f"the trim of '{sc.params}' at initial.trim_V_ft_s = {sc.initial.trim_V_ft_s:g} ft/s, "
            f"initial.trim_h_ft = {sc.initial.trim_h_ft:g} ft"
        )
    refs = sc.references
    nominal_signs = tuple(int(s) for s in control_signs(Plant(params), tr.x))
    ctx = ControllerContext(
        bounds=sc.constraints.internal(),
        V_rate_max=_rate_peak(refs.V),
        h_rate_max=_rate_peak(refs.h),
        nominal_signs=nominal_signs,  # type: ignore[arg-type]
        omega0=sc.initial.omega,
        true_signs=tuple(int(s) for s in control_signs(plant, tr.x)),  # type: ignore[arg-type]
        de_stop_rad=math.radians(min(-sc.actuators.de_deg[0], sc.actuators.de_deg[1])) if sc.actuators.saturate else 0.0,
    )
    return ScenarioParts(sc, params, tr, plant, x_plant, nominal_signs, ctx)  # type: ignore[arg-type]


def _plugin_call(ctrl: ControllerPlugin, method: str, setup: PluginSetup) -> np.ndarray:
    """``ctrl.<method>(setup)`` as a float vector; what the plug-in's own code raises is one line naming it."""
    try:
        return np.asarray(getattr(ctrl, method)(setup), dtype=float)
    except InputError:
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - only the plug-in's own code runs here
        first = str(exc).splitlines()[0][:160] if str(exc) else ""
        raise InputError(f"controller {ctrl.name}: its {method}() failed: {type(exc).__name__}: {first} (accepted: "
                         f"a vector of finite numbers)") from None  # fmt: skip


def build(scenario: Scenario | str | Path, controller: ControllerConfig | ControllerPlugin | str | Path) -> ClosedLoop:
    """Resolve ``scenario`` and ``controller`` into a :class:`ClosedLoop`.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, registered id or TOML path.
    controller : ControllerConfig, ControllerPlugin, str or Path
        A configuration, plug-in, preset name, TOML path or ``module:Class`` spec.

    Returns
    -------
    ClosedLoop
        The initial closed-loop state ``x0`` (shape (layout.size,)) and the model the right-hand side reads.

    Raises
    ------
    InputError
        Unknown names, invalid files, an initial state outside the constraint box, an infeasible trim,
        ``stop_on_violation = "never"`` with the barrier, or a plug-in whose initial state is malformed.
    """
    parts = scenario_parts(scenario)
    ctrl = resolve_controller(controller)
    sc, tr, plant, x_plant = parts.scenario, parts.trim, parts.plant, parts.x_plant0
    refs = sc.references
    ref0 = np.array([refs.V.start, 0.0, 0.0, refs.h.start, 0.0, 0.0])
    box = np.ascontiguousarray(sc.constraints.internal())
    n_act = {0: 0, 1: 2, 2: 4}[sc.actuators.order]
    if isinstance(ctrl, ControllerPlugin):
        layout = ClosedLoopLayout.for_plugin(parts.params.n_modes, refs.V.order, refs.h.order, tuple(ctrl.state_names),
                                             n_act)  # fmt: skip
        setup = PluginSetup(x0=x_plant.copy(), ref0=ref0, trim_alpha_rad=tr.alpha_rad, trim_de_rad=tr.de_rad,
                            trim_Phi=tr.Phi, nominal_signs=parts.nominal_signs, bounds=box.copy(),
                            dt_s=sc.simulation.dt_s, true_signs=parts.context.true_signs, scenario=sc)  # fmt: skip
        xc0 = _plugin_call(ctrl, "initial_state", setup)
        if xc0.shape != (len(ctrl.state_names),) or not np.all(np.isfinite(xc0)):
            raise InputError(f"controller {ctrl.name}: initial_state must return {len(ctrl.state_names)} finite "
                             f"values (one per state_names entry), got {v.brief(xc0.tolist())}")  # fmt: skip
        p = np.ascontiguousarray(_plugin_call(ctrl, "parameters", setup))
        if p.ndim != 1:
            raise InputError(f"controller {ctrl.name}: parameters must return a vector of numbers, got shape {p.shape}")
        law: dict[str, Any] = {"p": p, "ref": np.empty(6)}
        rhs = plugin_rhs(ctrl.step)
        jumps, hist = no_jumps, history
        resolved = None
        stop = sc.simulation.stop_on_violation == "always"
        xmax = np.full(layout.size, math.inf)
    else:
        rc = resolve(ctrl, parts.context)
        layout = ClosedLoopLayout.for_family(parts.params.n_modes, refs.V.order, refs.h.order, rc.n_rules, n_act)
        xc0 = initial_state(rc, x_plant, ref0, pre_commands(sc, tr))
        law = {"cp": pack_parameters(rc), "rules": np.ascontiguousarray(rc.rules), "ref": np.empty(6),
               "fin": np.empty(MAX_FUZZY_INPUTS), "phi": np.empty(rc.n_rules), "mem": np.zeros((5, LOOP_MEMORY)),
               "jx": np.empty(layout.size), "jsig": np.empty(SIGNALS_SIZE)}  # fmt: skip
        rhs = family_rhs
        jumps, hist = family_jumps, family_history
        resolved = rc
        stop = {"always": True, "never": False, "auto": ctrl.barrier == "iblf"}[sc.simulation.stop_on_violation]
        if ctrl.barrier == "iblf" and not stop:
            raise InputError(
                "simulation.stop_on_violation = 'never' is not possible with barrier = 'iblf' "
                "(the barrier laws are undefined outside the box)"
            )
        xmax = np.full(layout.size, math.inf)
        if ctrl.nussbaum != "none":
            om = layout.slice("ctrl.omega")
            xmax[om] = ctrl.omega_max
    hw = _hardware(sc, tr, x_plant, layout.size)
    # the arrays every closed loop reads (:mod:`hfvlab.sim.closed_loop`), then the controller's own
    common = {"P": plant.pack(), "A": plant.pack_actuators(), "RV": refs.V.pack(), "RH": refs.h.pack(), **hw.arrays(),
              "kl": layout.offsets()}  # fmt: skip
    model = PluginModel(**common, **law) if isinstance(ctrl, ControllerPlugin) else FamilyModel(**common, **law)
    x0 = np.zeros(layout.size)
    x0[layout.slice("plant")] = x_plant
    x0[layout.ref_V] = refs.V.initial_state()
    x0[layout.ref_h] = refs.h.initial_state()
    x0[layout.slice("ctrl")] = xc0
    x0[layout.slice("act")] = np.array([tr.Phi, tr.de_rad, 0.0, 0.0])[:n_act]  # the actuators start at the trim
    return ClosedLoop(
        scenario=sc,
        config=ctrl,
        params_nominal=parts.params,
        plant=plant,
        trim=tr,
        resolved=resolved,
        layout=layout,
        x0=x0,
        stop_on_violation=stop,
        model=model,
        rhs=rhs,
        jumps=jumps,
        history=hist,
        xmax=xmax,
        BOX=box,
        ENV=np.ascontiguousarray(sc.envelope.internal()),
        nominal_signs=parts.nominal_signs,
        hardware=hw,
    )
