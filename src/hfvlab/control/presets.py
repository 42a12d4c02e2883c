"""Registered controller presets: the three members of Section V as printed (D14, D16-D18).

The references [17] and [43] that define the paper's baselines are not available; CCB and CUB are
hfvlab's faithful stand-ins built from the same family:

| preset | Nussbaum | barrier | integral terms | leakage sigma |
|---|---|---|---|---|
| ``pca`` | proposed N_i (15), one per channel | asymmetric IBLF | yes | 1/(0.1 + t^2) |
| ``ccb`` | conventional w^2 cos w, all channels | none (beta = 1) | no | constant 0.1 |
| ``cub`` | none: nominal signs assumed | none | no | constant 0.1 |

All three use the printed gains of Section V and omega_i(0) = 0.05 (D18).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..errors import InputError
from .config import ControllerConfig, load_controller_config

__all__ = ["PRESETS", "preset", "preset_names", "resolve_controller"]


def _pca() -> ControllerConfig:
    return ControllerConfig()


def _ccb() -> ControllerConfig:
    return ControllerConfig(
        name="ccb",
        description="Conventional bounded tracking with unknown directions (CCB): w^2 cos w, no barrier",
        nussbaum="conventional",
        barrier="none",
        integral=False,
        leakage="constant",
        leakage_constant=0.1,
    )


def _cub() -> ControllerConfig:
    return ControllerConfig(
        name="cub",
        description="Bounded tracking assuming the nominal control directions (CUB): no Nussbaum, no barrier",
        nussbaum="none",
        barrier="none",
        integral=False,
        leakage="constant",
        leakage_constant=0.1,
    )


PRESETS: dict[str, Callable[[], ControllerConfig]] = {"pca": _pca, "ccb": _ccb, "cub": _cub}


def preset_names() -> tuple[str, ...]:
    """Names of the registered presets."""
    return tuple(PRESETS)


def preset(name: str) -> ControllerConfig:
    """The configuration of a registered preset."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise InputError(f"unknown controller {name!r}; presets: {', '.join(PRESETS)} (or a TOML file)") from None


def resolve_controller(spec: str | Path | ControllerConfig) -> ControllerConfig:
    """A preset name, a configuration TOML path, or a configuration, as a configuration."""
    if isinstance(spec, ControllerConfig):
        return spec
    text = str(spec)
    if text in PRESETS:
        return preset(text)
    if text.endswith(".toml") or Path(text).exists():
        return load_controller_config(text)
    return preset(text)
