"""The HFV plant: parameters, model, trim, design-model decomposition and perturbations."""

from .design_model import control_signs, design_gains, signed_gains
from .dynamics import derivatives, jacobian
from .flat import n_states, pack_parameters, state_names, state_units
from .parameters import ParameterError, PlantParameters, builtin_set_names, load_parameters, parameters_from_mapping
from .perturbations import Actuators, Disturbance, draw_uncertainty, with_uncertainty
from .system import Plant
from .trim import TrimError, TrimResult, solve_inputs, trim

__all__ = [
    "Actuators",
    "Disturbance",
    "ParameterError",
    "Plant",
    "PlantParameters",
    "TrimError",
    "TrimResult",
    "builtin_set_names",
    "control_signs",
    "derivatives",
    "design_gains",
    "draw_uncertainty",
    "jacobian",
    "load_parameters",
    "n_states",
    "pack_parameters",
    "parameters_from_mapping",
    "signed_gains",
    "solve_inputs",
    "state_names",
    "state_units",
    "trim",
    "with_uncertainty",
]
