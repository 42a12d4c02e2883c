"""Registered controller presets: the three members of Section V as printed (D14, D16-D18).

The references [17] and [43] that define the paper's baselines are not available; CCB and CUB are
hfvlab's faithful stand-ins built from the same family:

| preset | Nussbaum | barrier | integral terms | leakage sigma |
|---|---|---|---|---|
| ``pca`` | proposed N_i (15), one per channel | asymmetric IBLF | yes | 1/(0.1 + t^2) |
| ``ccb`` | conventional w^2 cos w, all channels | none (beta = 1) | no | constant 0.1 |
| ``cub`` | none: nominal signs assumed | none | no | constant 0.1 |

All three use the printed gains of Section V and omega_i(0) = 0.05 (D18). The reproduction (D24 b,
docs/reproduction.md):

- ``pca-repro``: the paper's mechanism (Nussbaum gains (15) and their adaptation, nothing added), its
  gains chosen by ``hfvlab search`` over every fault pattern and omega(0) of the plan in
  ``data/searches`` (the file ``data/presets/pca-repro.toml`` says which);
- ``pca-search``: the same laws with the supervisory sign search (``sign_search``), an extension beyond the
  paper, tuned with the same search budget;
- ``pca-guarded``: ``pca-search`` with the sign search's growth test (and its rate on the angle-of-attack
  channel), the hold and the stop guard on the elevator's channel, the command limit and its anti-windup, further
  extensions set by hand, not searched (``data/presets/pca-guarded.toml`` says how and why);
- ``pca-track``: ``pca-guarded-v3`` with the tracking mechanisms beyond the paper (the reference feed-forward, the
  altitude channel's disturbance observer, the reference governor), its gains and those mechanisms' values chosen
  by ``hfvlab search`` on the manoeuvre suite and the direction cases (``data/presets/pca-track.toml``);
- ``pca-guarded-v1``: ``pca-guarded`` as first set (the growth test without its rate, a 1 % command margin, no
  hold), which fails its held-out Monte Carlo case, kept for the record;
- ``pca-guarded-v2``: ``pca-guarded`` as second set (without the hold), which fails its held-out Monte Carlo case
  by one draw, kept for the record;
- ``pca-guarded-v3``: ``pca-guarded`` as third set (without the anti-windup and the stop guard), whose pooled lower
  bound over its later held-out draws is below 98 %, kept for the record;
- ``pca-repro-v1``: the reproduction configuration of hfvlab 0.1 (seven deviations from the printed gains;
  it flies only when omega_4(0) happens to give the elevator its sign), kept for the record;
- ``pca-known``: ``pca-search`` told the vehicle's signs as flown (no Nussbaum function: N_i = s_i times the same
  initial magnitudes, no sign search), not searched: against ``pca-search`` it isolates what finding the
  directions costs, the gains being the same;
- ``cub-known``: CUB told the vehicle's signs as flown (``nominal_signs = "true"``), i.e. known-direction
  control, tuned by ``hfvlab search`` with PCA's budget and objective (``data/presets/cub-known.toml``);
- ``cub-repro``: the same gains with the nominal signs (CUB as the paper means it: on the unfaulted vehicle it
  is ``cub-known``; on a faulted one it shows what not knowing the directions costs);
- ``ccb-repro``: CCB tuned with PCA's budget and objective on the unfaulted vehicle and the single reversals
  (``data/presets/ccb-repro.toml``);
- ``ccb-repro-v1``, ``cub-repro-v1``: CCB and CUB with the non-Nussbaum deviations of ``pca-repro-v1`` (hfvlab
  0.1's baselines, which failed even where their assumptions hold), kept for the record.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import InputError
from .config import ControllerConfig, load_controller_config

__all__ = ["FOR_THE_RECORD", "GROUPS", "PRESETS", "RECOMMENDED", "REPRO_DEVIATIONS", "ROLES", "preset", "preset_names",
           "resolve_controller", "with_deviations"]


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


# ---- the reproduction configuration (D24 b) -------------------------------------------------------------
# Each deviation from Section V, with the paper's value; docs/reproduction.md gives the measurement that
# justifies it and what the ablation shows without it.
REPRO_DEVIATIONS: dict[str, dict[str, object]] = {
    "start": {"start": "bumpless"},  # as printed: filters at their commands (Q_c(0) outside the Q box)
    "kappa_gamma": {"gains.gamma.kappa": 40.0},  # 2
    "kappa_h, l_h": {"gains.h.kappa": 0.3, "gains.h.l": 0.02},  # 1.5, 2
    "tau": {"gains.gamma.tau": 0.05, "gains.alpha.tau": 0.05, "gains.Q.tau": 0.05},  # 0.5
    "l_Q": {"gains.Q.l": 200.0},  # 2
    "rho": {"gains.V.rho": 1e-3, "gains.h.rho": 1e-6, "gains.gamma.rho": 1e-4, "gains.alpha.rho": 1e-4,
            "gains.Q.rho": 1e-3},  # 0.5 each
    "Gamma": {"gains.V.Gamma": 1e-3, "gains.h.Gamma": 1e-3, "gains.gamma.Gamma": 1e-3, "gains.alpha.Gamma": 1e-3,
              "gains.Q.Gamma": 1e-3},  # 5 I each
}  # fmt: skip
"""Each deviation (named by the paper's symbols) -> the configuration keys it sets, as a plan writes them."""


def with_deviations(cfg: ControllerConfig, names: tuple[str, ...] | None = None) -> ControllerConfig:
    """``cfg`` with the named reproduction deviations (default: all) applied.

    Parameters
    ----------
    cfg : ControllerConfig
        The configuration to change.
    names : tuple of str, optional
        Keys of :data:`REPRO_DEVIATIONS` (default: every one).

    Returns
    -------
    ControllerConfig
        ``cfg`` with the deviations' options and gains set (name and description unchanged).

    Raises
    ------
    InputError
        A name that is not a key of :data:`REPRO_DEVIATIONS` (the message lists the known ones).
    """
    unknown = [n for n in (names or ()) if n not in REPRO_DEVIATIONS]
    if unknown:
        raise InputError(f"unknown deviation(s) {', '.join(unknown)}; known: {', '.join(REPRO_DEVIATIONS)}")
    for name in REPRO_DEVIATIONS if names is None else names:
        for key, val in REPRO_DEVIATIONS[name].items():
            if key.startswith("gains."):
                _, ch, gain = key.split(".")
                cfg = cfg.with_gains(**{ch: {gain: float(val)}})  # type: ignore[arg-type]
            else:
                cfg = cfg.with_options(**{key: val})
    return cfg


def _repro(base: Callable[[], ControllerConfig], name: str, what: str) -> Callable[[], ControllerConfig]:
    def make() -> ControllerConfig:
        return with_deviations(base()).with_options(
            name=name, description=f"{what} with the reproduction deviations of docs/reproduction.md"
        )

    return make


PRESET_DATA = Path(__file__).resolve().parents[1] / "data" / "presets"
"""Presets kept as configuration files: those found by ``hfvlab search``, each naming the search that chose it
(``data/searches``; ``hfvlab reproduce`` flies them, it does not search again: ``pca-track`` among them), and
``pca-guarded`` (with
``pca-guarded-v1``, ``pca-guarded-v2`` and ``pca-guarded-v3``, its first settings), a searched preset with options set by hand (its file says which and why)."""


def _from_data(name: str) -> Callable[[], ControllerConfig]:
    def make() -> ControllerConfig:
        return load_controller_config(PRESET_DATA / f"{name}.toml")

    return make


def _pca_known() -> ControllerConfig:
    return _from_data("pca-search")().with_options(
        name="pca-known", nussbaum="none", nominal_signs="true", sign_search=False,
        description="pca-search told the vehicle's directions as flown (known-direction PCA): its gains, N_i replaced "
        "by s_i times the same initial magnitudes; the reference for what finding the directions costs",
    )  # fmt: skip


def _cub_repro() -> ControllerConfig:
    return _from_data("cub-known")().with_options(
        name="cub-repro", nominal_signs="auto",
        description="CUB (nominal signs assumed) with the gains of cub-known, tuned with PCA's budget",
    )  # fmt: skip


PRESETS: dict[str, Callable[[], ControllerConfig]] = {
    "pca": _pca,
    "ccb": _ccb,
    "cub": _cub,
    "pca-repro": _from_data("pca-repro"),
    "pca-search": _from_data("pca-search"),
    "pca-guarded": _from_data("pca-guarded"),
    "pca-track": _from_data("pca-track"),
    "pca-guarded-v1": _from_data("pca-guarded-v1"),
    "pca-guarded-v2": _from_data("pca-guarded-v2"),
    "pca-guarded-v3": _from_data("pca-guarded-v3"),
    "pca-repro-v1": _repro(_pca, "pca-repro-v1", "PCA (the reproduction configuration of hfvlab 0.1)"),
    "pca-known": _pca_known,
    "cub-known": _from_data("cub-known"),
    "cub-repro": _cub_repro,
    "ccb-repro": _from_data("ccb-repro"),
    "ccb-repro-v1": _repro(_ccb, "ccb-repro-v1", "CCB (hfvlab 0.1's baseline)"),
    "cub-repro-v1": _repro(_cub, "cub-repro-v1", "CUB (hfvlab 0.1's baseline)"),
}


RECOMMENDED = "pca-guarded"
"""The preset to fly when the control directions are unknown: of the configurations judged on every case of the
title claim it passes the most (11 of the 12 cases of the committed tables, the held-out Monte Carlo draws among
them; ``hfvlab reproduce``, docs/reproduction.md)."""

FOR_THE_RECORD = ("pca-guarded-v1", "pca-guarded-v2", "pca-guarded-v3", "pca-repro-v1", "ccb-repro-v1", "cub-repro-v1")
"""Earlier settings, superseded and kept so that the results committed with them can be flown again."""

GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("the paper's controllers, as printed in Section V", ("pca", "ccb", "cub")),
    ("the paper's mechanism re-tuned, and extensions beyond the paper",
     ("pca-repro", "pca-search", "pca-guarded", "pca-track")),
    ("baselines and references, tuned where their assumptions hold", ("pca-known", "cub-known", "cub-repro",
                                                                      "ccb-repro")),
    ("kept for the record (superseded settings)", FOR_THE_RECORD),
)  # fmt: skip
"""The presets by what they are for, in the order ``hfvlab controllers`` lists them (every preset once)."""

ROLES: dict[str, str] = {
    "pca": "the proposed controller (PCA) with the printed gains: leaves the Q box at 0.18 s of its own scenario",
    "ccb": "conventional Nussbaum w^2 cos w in every channel, no barrier (stand-in for the paper's [43])",
    "cub": "no Nussbaum: the nominal directions assumed, no barrier (stand-in for the paper's [17])",
    "pca-repro": "the paper's mechanism and nothing else, gains chosen by hfvlab search",
    "pca-search": "pca-repro's laws with a supervisory sign search and normalised Nussbaum magnitudes, searched",
    "pca-guarded": "pca-search with the sign search's growth test, the hold, the stop guard, the command limit and "
                   "its anti-windup, set by hand: the most direction cases and held-out draws passed",
    "pca-track": "pca-guarded-v3 with feed-forward, an altitude observer and a reference governor, searched: the "
                 "closest tracking, fewer direction cases",
    "pca-known": "pca-search told the directions as flown: what finding them costs (not for unknown directions)",
    "cub-known": "CUB told the directions as flown (known-direction control), searched with PCA's budget",
    "cub-repro": "cub-known's gains with the nominal directions: CUB as the paper means it",
    "ccb-repro": "CCB searched with PCA's budget on the unfaulted vehicle and the single reversals",
    "pca-guarded-v1": "pca-guarded as first set (no rate, a 1 % command margin, no hold): failed its held-out draws",
    "pca-guarded-v2": "pca-guarded as second set (no hold): failed its held-out draws by one draw",
    "pca-guarded-v3": "pca-guarded as third set (no anti-windup, no stop guard): its held-out bound below 98 %",
    "pca-repro-v1": "hfvlab 0.1's reproduction configuration: its elevator direction came from omega_4(0)",
    "ccb-repro-v1": "hfvlab 0.1's CCB with pca-repro-v1's deviations: failed even where its assumptions hold",
    "cub-repro-v1": "hfvlab 0.1's CUB with pca-repro-v1's deviations: failed even where its assumptions hold",
}  # fmt: skip
"""What each preset is for, in one line (``hfvlab controllers``; a preset's own ``description`` is part of its
configuration and of every plan's fingerprint, so it stays as it was written)."""


def preset_names() -> tuple[str, ...]:
    """Names of the registered presets.

    Returns
    -------
    tuple of str
        ``("pca", "ccb", "cub", "pca-repro", "pca-search", "pca-guarded", "pca-track", "pca-guarded-v1", "pca-guarded-v2",
        "pca-guarded-v3", "pca-repro-v1",
        "pca-known", "cub-known", "cub-repro", "ccb-repro", "ccb-repro-v1", "cub-repro-v1")``.
    """
    return tuple(PRESETS)


def preset(name: str) -> ControllerConfig:
    """The configuration of a registered preset.

    Parameters
    ----------
    name : str
        One of :func:`preset_names`.

    Returns
    -------
    ControllerConfig
        A new configuration object.

    Raises
    ------
    InputError
        Unknown name (the message lists the presets).
    """
    try:
        return PRESETS[name]()
    except KeyError:
        raise InputError(
            f"unknown controller {name!r}; presets: {', '.join(PRESETS)} (or a TOML file, or a plug-in module:Class)"
        ) from None


def resolve_controller(spec: Any) -> Any:
    """A preset name, a configuration TOML path, a plug-in ``module:Class`` / ``file.py:Class``, a
    :class:`ControllerConfig` or a :class:`~hfvlab.control.plugin.ControllerPlugin`, resolved.

    Parameters
    ----------
    spec : str, Path, ControllerConfig or ControllerPlugin
        Objects are returned unchanged; text is tried as a preset name, a plug-in spec, then a TOML path.

    Returns
    -------
    ControllerConfig or ControllerPlugin

    Raises
    ------
    InputError
        Unknown preset, unreadable or invalid file, or a plug-in that cannot be loaded.
    """
    from .plugin import ControllerPlugin, is_plugin_spec, load_plugin

    if isinstance(spec, ControllerConfig | ControllerPlugin):
        return spec
    text = str(spec)
    if text in PRESETS:
        return preset(text)
    if is_plugin_spec(text) and not text.endswith(".toml"):
        return load_plugin(text)
    if text.endswith(".toml") or Path(text).exists():
        return load_controller_config(text)
    return preset(text)
