"""Scenarios as validated data, with a versioned registry."""

from .registry import SCENARIOS, resolve_scenario, scenario, scenario_ids
from .scenario import (
    ActuatorLimits,
    Faults,
    InitialCondition,
    References,
    Scenario,
    Sensors,
    SimulationSettings,
    StateBox,
    Uncertainty,
    load_scenario_file,
)

__all__ = [
    "SCENARIOS",
    "ActuatorLimits",
    "Sensors",
    "Faults",
    "InitialCondition",
    "References",
    "Scenario",
    "SimulationSettings",
    "StateBox",
    "Uncertainty",
    "load_scenario_file",
    "resolve_scenario",
    "scenario",
    "scenario_ids",
]
