"""The plant as flown: a parameter set with its actuator chain, disturbances and model kind."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .flat import MODEL_DESIGN, MODEL_FULL, pack_parameters
from .parameters import ParameterError, PlantParameters
from .perturbations import Actuators, Disturbance, draw_uncertainty

__all__ = ["Plant"]


@dataclass(frozen=True)
class Plant:
    """A parameter set plus everything between the flight computer and the equations of motion.

    Attributes
    ----------
    params : PlantParameters
        The (possibly perturbed) coefficients.
    actuators : Actuators
        Reverse faults and saturation (D10, D11).
    disturbance : Disturbance
        Additive disturbances (D13).
    model : {"full", "design"}
        The full model (1)-(12) or the design decomposition (13)-(14) flown as a plant (D15).
    design_signs : 4 ints
        Signs imposed on the design-model gains g_1..g_4 (only with ``model="design"``).
    """

    params: PlantParameters
    actuators: Actuators = Actuators()
    disturbance: Disturbance = Disturbance()
    model: Literal["full", "design"] = "full"
    design_signs: tuple[int, int, int, int] = (1, 1, 1, 1)

    def __post_init__(self) -> None:
        if self.model not in ("full", "design"):
            raise ParameterError(f"plant.model = {self.model!r}: accepted 'full' or 'design'")
        if len(self.design_signs) != 4 or any(s not in (1, -1) for s in self.design_signs):
            raise ParameterError(f"plant.design_signs = {self.design_signs!r}: accepted four values, each +1 or -1")
        if self.model == "full" and tuple(self.design_signs) != (1, 1, 1, 1):
            raise ParameterError("plant.design_signs: signs can only be imposed on the design model (model='design')")

    # ---- transforms -------------------------------------------------------------------------------
    def with_uncertainty(self, seed: int, bound: float = 0.2) -> Plant:
        """A copy with coefficient uncertainty drawn from ``seed`` (D12).

        Parameters
        ----------
        seed : int
            Non-negative seed of :func:`hfvlab.plant.perturbations.draw_uncertainty`.
        bound : float
            Half-width b of Delta_i ~ U[-b, b], in [0, 1).

        Returns
        -------
        Plant
            The same plant with ``params`` perturbed (composed with any earlier perturbation).
        """
        return replace(self, params=self.params.perturbed(draw_uncertainty(self.params, seed, bound)))

    def with_reverse_faults(self, Phi: bool = True, de: bool = True, t_s: float = 0.0) -> Plant:
        """A copy with reverse faults on Phi and/or de (D11).

        Parameters
        ----------
        Phi, de : bool
            Reverse the fuel-equivalence-ratio and/or the elevator command (False removes a fault).
        t_s : float
            Fault onset [s], >= 0.

        Returns
        -------
        Plant
        """
        return replace(self, actuators=self.actuators.with_reverse_faults(Phi, de, t_s))

    def with_saturation(
        self, Phi: tuple[float, float] | None = None, de_rad: tuple[float, float] | None = None
    ) -> Plant:
        """A copy whose actuators saturate (D10).

        Parameters
        ----------
        Phi : (lo, hi), optional
            Fuel equivalence ratio limits [-]; default: keep the current ones.
        de_rad : (lo, hi), optional
            Elevator limits [rad]; default: keep the current ones.

        Returns
        -------
        Plant
        """
        return replace(self, actuators=self.actuators.with_saturation(Phi, de_rad))

    def with_disturbance(self, disturbance: Disturbance | None = None) -> Plant:
        """A copy with the given disturbances (default: the paper's, D13).

        Parameters
        ----------
        disturbance : Disturbance, optional
            Default :meth:`Disturbance.paper`.

        Returns
        -------
        Plant
        """
        return replace(self, disturbance=disturbance if disturbance is not None else Disturbance.paper())

    def as_design_model(self, signs: tuple[int, int, int, int] = (1, 1, 1, 1)) -> Plant:
        """A copy that flies the design model (13)-(14) with the given imposed signs (D15).

        Parameters
        ----------
        signs : 4 ints
            Multipliers (+1 or -1) on the gains g_1..g_4.

        Returns
        -------
        Plant
        """
        return replace(self, model="design", design_signs=tuple(signs))  # type: ignore[arg-type]

    # ---- flat forms for compiled code ----------------------------------------------------------------
    def pack(self) -> np.ndarray:
        """Flat plant vector for :mod:`hfvlab.plant.dynamics`.

        Returns
        -------
        ndarray, shape (45 + n (11 + n),)
            See :func:`hfvlab.plant.flat.pack_parameters`.
        """
        return pack_parameters(
            self.params,
            model=MODEL_DESIGN if self.model == "design" else MODEL_FULL,
            signs=tuple(float(s) for s in self.design_signs),  # type: ignore[arg-type]
            disturbance=self.disturbance.as_tuple(),
        )

    def pack_actuators(self) -> np.ndarray:
        """Flat actuator vector for :func:`hfvlab.plant.perturbations.actuate`.

        Returns
        -------
        ndarray, shape (8,)
            See :meth:`Actuators.pack`.
        """
        return self.actuators.pack()
