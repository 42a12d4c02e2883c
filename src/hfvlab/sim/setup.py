"""Build a closed loop from a scenario and a controller configuration.

:func:`build` resolves everything once: the parameter set and its perturbations, the initial trim
(D6), the reference filters, the controller's context (boxes, reference rates, nominal signs), the
initial controller state (D18, D23), the state layout and the flat arrays of the compiled kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control.config import ControllerConfig
from ..control.family import (
    ControllerContext,
    ResolvedController,
    initial_controller_state,
    resolve,
)
from ..control.flat import pack_controller
from ..control.presets import resolve_controller
from ..errors import InputError
from ..plant import Actuators, Plant, TrimResult, control_signs, load_parameters, trim
from ..plant.parameters import PlantParameters
from ..plant.perturbations import draw_uncertainty
from ..reference import ReferenceFilter, step_response
from ..scenarios.registry import resolve_scenario
from ..scenarios.scenario import Scenario
from .layout import StateLayout

__all__ = ["ClosedLoop", "ScenarioParts", "build", "plant_for", "nominal_trim", "scenario_parts"]


@dataclass(frozen=True)
class ClosedLoop:
    """A scenario and a controller, resolved into everything a simulation needs.

    Attributes
    ----------
    scenario : Scenario
        The scenario.
    config : ControllerConfig
        The controller configuration.
    params_nominal : PlantParameters
        The unperturbed set.
    plant : Plant
        The plant as flown (perturbed, faults, saturation, disturbances).
    trim : TrimResult
        Trim of the unperturbed set at the scenario's trim point (D6).
    controller : ResolvedController
        The configuration resolved against the scenario.
    layout : StateLayout
        Layout of the closed-loop state.
    x0 : ndarray, shape (layout.size,)
        Initial closed-loop state.
    stop_on_violation : bool
        End the run at the first constraint violation.
    P, A, RV, RH, CP, CI, RULES, KL : ndarray
        Flat arrays of the kernel (see :func:`hfvlab.sim.kernel.closed_loop_rhs`).
    BOX, ENV : ndarray, shape (5, 2)
        Constraint box and divergence envelope [ft/s, ft, rad, rad, rad/s].
    """

    scenario: Scenario
    config: ControllerConfig
    params_nominal: PlantParameters
    plant: Plant
    trim: TrimResult
    controller: ResolvedController
    layout: StateLayout
    x0: np.ndarray
    stop_on_violation: bool
    # flat arrays for the kernel
    P: np.ndarray
    A: np.ndarray
    RV: np.ndarray
    RH: np.ndarray
    CP: np.ndarray
    CI: np.ndarray
    RULES: np.ndarray
    KL: np.ndarray
    BOX: np.ndarray
    ENV: np.ndarray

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
    )
    return ScenarioParts(sc, params, tr, plant, x_plant, nominal_signs, ctx)  # type: ignore[arg-type]


def build(scenario: Scenario | str | Path, controller: ControllerConfig | str | Path) -> ClosedLoop:
    """Resolve ``scenario`` and ``controller`` into a :class:`ClosedLoop`.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, registered id or TOML path.
    controller : ControllerConfig, str or Path
        A configuration, preset name or TOML path (plug-ins are flown by :func:`hfvlab.sim.simulate.simulate`).

    Returns
    -------
    ClosedLoop
        The initial closed-loop state ``x0`` (shape (layout.size,)) and every flat array of the kernel.

    Raises
    ------
    InputError
        Unknown names, invalid files, an initial state outside the constraint box, an infeasible trim,
        a plug-in controller, or ``stop_on_violation = "never"`` with the barrier.
    """
    parts = scenario_parts(scenario)
    cfg = resolve_controller(controller)
    if not isinstance(cfg, ControllerConfig):
        raise InputError(f"controller {getattr(cfg, 'name', cfg)!r} is a plug-in; simulate it with hfvlab.sim.simulate")
    sc, params, tr, plant, x_plant, ctx = (
        parts.scenario,
        parts.params,
        parts.trim,
        parts.plant,
        parts.x_plant0,
        parts.context,
    )
    refs = sc.references
    rc = resolve(cfg, ctx)
    layout = StateLayout(params.n_modes, refs.V.order, refs.h.order, rc.n_rules)
    x0 = np.zeros(layout.size)
    x0[layout.slice("plant")] = x_plant
    x0[layout.ref_V] = refs.V.initial_state()
    x0[layout.ref_h] = refs.h.initial_state()
    ref0 = {"V_r": refs.V.start, "V_r_dot": 0.0, "h_r": refs.h.start, "h_r_dot": 0.0}
    x0[layout.slice("ctrl")] = initial_controller_state(rc, x_plant, ref0).flat()
    stop = {"always": True, "never": False, "auto": cfg.barrier == "iblf"}[sc.simulation.stop_on_violation]
    if cfg.barrier == "iblf" and not stop:
        raise InputError(
            "simulation.stop_on_violation = 'never' is not possible with barrier = 'iblf' "
            "(the barrier laws are undefined outside the box)"
        )
    cp, ci, rules = pack_controller(rc)
    return ClosedLoop(
        scenario=sc,
        config=cfg,
        params_nominal=params,
        plant=plant,
        trim=tr,
        controller=rc,
        layout=layout,
        x0=x0,
        stop_on_violation=stop,
        P=plant.pack(),
        A=plant.pack_actuators(),
        RV=refs.V.pack(),
        RH=refs.h.pack(),
        CP=cp,
        CI=ci,
        RULES=rules,
        KL=layout.kernel_vector(),
        BOX=np.ascontiguousarray(sc.constraints.internal()),
        ENV=np.ascontiguousarray(sc.envelope.internal()),
    )
