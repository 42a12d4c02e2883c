"""The versioned scenario registry. A change to a registered scenario bumps its version suffix.

- ``paper-v1``: Section V as printed (D6-D13): set ``flexible``, both Phi and de reversed from t = 0,
  +-20 % coefficient uncertainty from seed 0, the disturbances for t > 200 s, the printed constraint
  box with the altitude box widened to (84500, 91500) ft (D9), 400 s at dt = 1e-3 s.
- ``paper-case1-v1`` / ``paper-case2-v1``: paper-v1 with omega_i(0) = -0.05 / +0.05 (Fig. 7).
- ``paper-nominal-v1``: paper-v1 without faults, uncertainty or disturbances.
- ``paper-repro-v1``: the reproduction scenario (D24 b): paper-v1 with uncertainty seed 1, the first
  seed whose draw a perfect tracker can fly inside the alpha box; ``paper-repro-case1-v1`` /
  ``paper-repro-case2-v1`` its Fig. 7 cases.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..errors import InputError
from ..plant.perturbations import Disturbance
from .scenario import Faults, InitialCondition, Scenario, Uncertainty, load_scenario_file

__all__ = ["SCENARIOS", "scenario", "scenario_ids", "resolve_scenario"]


def _paper() -> Scenario:
    return Scenario(
        id="paper-v1",
        description="Section V as printed: climb 7700->8700 ft/s, 88000->91000 ft; Phi and de reversed; "
        "+-20% uncertainty (seed 0); disturbances after 200 s",
    )


def _case(sign: float, n: int) -> Callable[[], Scenario]:
    def make() -> Scenario:
        return _paper().replace(
            id=f"paper-case{n}-v1",
            description=f"paper-v1 with omega_i(0) = {sign * 0.05:+.2f} (Fig. 7, Case {n})",
            initial=InitialCondition(omega=(sign * 0.05,) * 4),
        )

    return make


def _nominal() -> Scenario:
    return _paper().replace(
        id="paper-nominal-v1",
        description="paper-v1 without faults, coefficient uncertainty or disturbances",
        faults=Faults(Phi_reversed=False, de_reversed=False),
        uncertainty=Uncertainty(enabled=False),
        disturbance=Disturbance(enabled=False),
    )


def _repro() -> Scenario:
    return _paper().replace(
        id="paper-repro-v1",
        description="paper-v1 with the first uncertainty seed (1) whose draw a perfect tracker can fly inside the "
        "alpha box (seed 0 needs alpha = 2.248 deg > 2.2 deg merely to trim); docs/reproduction.md",
        uncertainty=Uncertainty(seed=1),
    )


def _repro_case(sign: float, n: int) -> Callable[[], Scenario]:
    def make() -> Scenario:
        return _repro().replace(
            id=f"paper-repro-case{n}-v1",
            description=f"paper-repro-v1 with omega_i(0) = {sign * 0.05:+.2f} (Fig. 7, Case {n})",
            initial=InitialCondition(omega=(sign * 0.05,) * 4),
        )

    return make


SCENARIOS: dict[str, Callable[[], Scenario]] = {
    "paper-v1": _paper,
    "paper-case1-v1": _case(-1.0, 1),
    "paper-case2-v1": _case(+1.0, 2),
    "paper-nominal-v1": _nominal,
    "paper-repro-v1": _repro,
    "paper-repro-case1-v1": _repro_case(-1.0, 1),
    "paper-repro-case2-v1": _repro_case(+1.0, 2),
}


def scenario_ids() -> tuple[str, ...]:
    """Registered scenario identifiers.

    Returns
    -------
    tuple of str
        E.g. ``("paper-v1", "paper-case1-v1", ...)``, in registration order.
    """
    return tuple(SCENARIOS)


def scenario(name: str) -> Scenario:
    """A registered scenario by id.

    Parameters
    ----------
    name : str
        One of :func:`scenario_ids`.

    Returns
    -------
    Scenario
        A new scenario object.

    Raises
    ------
    InputError
        Unknown id (the message lists the registered ones).
    """
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise InputError(f"unknown scenario {name!r}; registered: {', '.join(SCENARIOS)} (or a TOML file)") from None


def resolve_scenario(spec: str | Path | Scenario) -> Scenario:
    """A registered id, a TOML path or a Scenario, as a Scenario.

    Parameters
    ----------
    spec : str, Path or Scenario
        A scenario is returned unchanged; text is tried as a registered id, then as a TOML path.

    Returns
    -------
    Scenario

    Raises
    ------
    InputError
        Unknown id, unreadable or invalid file.
    """
    if isinstance(spec, Scenario):
        return spec
    text = str(spec)
    if text in SCENARIOS:
        return scenario(text)
    if text.endswith(".toml") or Path(text).exists():
        return load_scenario_file(text)
    return scenario(text)
