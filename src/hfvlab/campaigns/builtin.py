"""Built-in campaign plans (``hfvlab campaign list``). A change to a plan bumps its version."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..validation import OFF

__all__ = ["BUILTIN_PLANS", "DIRECTION_CONTROLLERS", "FLOOR", "OMEGA_GRID", "MANOEUVRES", "PARETO_SCALES", "deviations",
           "reverted"]  # fmt: skip


def _signs_full() -> dict[str, Any]:
    return {
        "id": "signs-full-v1",
        "description": "The four reverse-fault patterns of Phi and de on the full plant (paper-v1), PCA, CCB, CUB",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb", "cub"],
        "signs": {"mode": "faults"},
        "samples": 4,
        "chunk_size": 1,
        "feasibility": True,
    }


def _signs_design() -> dict[str, Any]:
    return {
        "id": "signs-design-v1",
        "description": "All 16 sign patterns s_1..s_4 on the design model (13)-(14) used as the plant (D15): s_1, s_4 "
        "as reverse faults on Phi, de, s_2, s_3 imposed on the model's gains; the direct test of Remark 3 and "
        "Theorem 1; PCA, CCB, CUB",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb", "cub"],
        "signs": {"mode": "design"},
        "samples": 16,
        "chunk_size": 2,
        "feasibility": True,
    }


def _mc() -> dict[str, Any]:
    return {
        "id": "mc-uncertainty-v1",
        "description": "Monte Carlo over Delta_i ~ U[-0.2, 0.2] and the four fault patterns, PCA vs CCB; "
        "draws a perfect tracker could not fly are reported apart",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb"],
        "signs": {"mode": "faults"},
        "uncertainty": {"distribution": "uniform", "bound": 0.2},
        "samples": 200,
        "root_seed": 20240601,
        "feasibility": True,
        "stop_on_violation": "always",  # it counts successes: a run that leaves a box has failed, flying on adds nothing
        "chunk_size": 5,
    }


def _ablation() -> dict[str, Any]:
    return {
        "id": "ablation-v1",
        "description": "From CUB, add one ingredient at a time up to PCA (proposed Nussbaum, IBLF, integral "
        "terms, integrable sigma), on the four fault patterns of paper-v1",
        "scenario": "paper-v1",
        "controllers": [
            "cub",
            {"name": "cub+nussbaum", "base": "cub", "nussbaum": "proposed"},
            {"name": "cub+nussbaum+iblf", "base": "cub", "nussbaum": "proposed", "barrier": "iblf"},
            {"name": "cub+nussbaum+iblf+integral", "base": "cub", "nussbaum": "proposed", "barrier": "iblf",
             "integral": True},
            "pca",
        ],
        "signs": {"mode": "faults"},
        "samples": 4,
        "chunk_size": 1,
    }  # fmt: skip


def _repro(make: Callable[[], dict[str, Any]]) -> Callable[[], dict[str, Any]]:
    """The same plan with the reproduction configuration (D24 b): scenario paper-repro-v1, *-repro presets."""

    def variant() -> dict[str, Any]:
        t = make()
        t["id"] = t["id"].replace("-v1", "-repro-v1")
        t["description"] = t["description"].replace("paper-v1", "paper-repro-v1") + "; reproduction configuration"
        t["scenario"] = "paper-repro-v1"
        ctrl: list[Any] = []
        for c in t["controllers"]:
            if isinstance(c, str):
                ctrl.append(f"{c}-repro")
            else:
                ctrl.append({**c, "name": f"{c['name']}-repro", "base": f"{c['base']}-repro"})
        t["controllers"] = ctrl
        return t

    return variant


# ---- the unknown directions found, not given: the cases a configuration must fly with no per-case change ----
DIRECTION_CONTROLLERS = ["pca-repro-v1", "pca-repro", "pca-search", "pca-guarded", "pca-track"]
"""The reproduction configuration of before (elevator direction supplied by omega_4(0)), the paper's mechanism
re-tuned, the paper's mechanism with the supervisory sign search (an extension beyond the paper), that with the
search's growth test with its rate, the hold and the command limit (further extensions, set by hand), and that with
the tracking mechanisms (the reference feed-forward, the altitude observer, the reference governor; searched)."""

TRACKING = "pca-track"
"""The configuration with the tracking mechanisms (docs/controllers.md, "Beyond the paper: tracking mechanisms")."""

TRACKING_ABLATIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("without the feed-forward", {"feedforward": False}),
    ("without the observer", {"observer_bandwidth": OFF}),
    ("without the governor", {"governor_band": OFF}),
    ("with an observer of order 1", {"observer_order": 1}),
    ("with the observer told gamma_c", {"observer_input": "gamma_c"}),
    ("with the lag compensation", {"lag_compensation": True}),
)
"""Each mechanism of ``pca-track`` switched off (or changed) alone: (label, the options that do it)."""

OMEGA_GRID = (-0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3)
"""omega_i(0) of the grid (0 is left out: N_i(0) = 0 is no control at all, D18)."""

MANOEUVRES = (
    ("hold", 7700.0, 88000.0),
    ("V+300", 8000.0, 88000.0),
    ("V+1000", 8700.0, 88000.0),
    ("V-50", 7650.0, 88000.0),
    ("h+500", 7700.0, 88500.0),
    ("h+1500", 7700.0, 89500.0),
    ("h-500", 7700.0, 87500.0),
    ("V+600 h+1500", 8300.0, 89500.0),
    ("V+300 h-500", 8000.0, 87500.0),
    ("climb (Section V)", 8700.0, 91000.0),
)
"""(name, V target [ft/s], h target [ft]) from the start (7700 ft/s, 88000 ft): holds, climbs and descents of
several sizes, each feasible for a perfect tracker on paper-repro-v1 (``hfvlab feasibility``; descents of
1500 ft or more need gamma below the box's -0.05 deg and are left out)."""


FLOOR = "hfvlab.floor:FloorKnown"
"""The known-model floor's plug-in spec (its rows are named ``floor-known``)."""


def _manoeuvre_variants() -> list[dict[str, Any]]:
    """The manoeuvre suite as plan variants (one V and h target each)."""
    return [{"name": n, "reference.V.target": V, "reference.h.target": h} for n, V, h in MANOEUVRES]


def _directions() -> dict[str, Any]:
    variants = []
    for unc in (True, False):
        for w in (0.05, -0.05):
            v: dict[str, Any] = {"name": f"{'draw 1' if unc else 'nominal'}, omega(0) = {w:+.2f}",
                                 "initial.omega": [w] * 4}  # fmt: skip
            if not unc:
                v["uncertainty.enabled"] = False
            variants.append(v)
    return {
        "id": "directions-v1",
        "description": "The four fault patterns of the full plant, with paper-repro-v1's uncertainty draw and without, "
        "with Fig. 7's omega_i(0) = +0.05 (Case 2) and -0.05 (Case 1)",
        "scenario": "paper-repro-v1",
        "controllers": list(DIRECTION_CONTROLLERS),
        "signs": {"mode": "faults"},
        "variants": variants,
        "chunk_size": 4,
    }


def _omega_grid() -> dict[str, Any]:
    variants = [{"name": f"all omega(0) = {w:+.2f}", "initial.omega": [w] * 4} for w in OMEGA_GRID]
    for i in range(4):
        for w in OMEGA_GRID:
            if w == 0.05:
                continue
            omega = [0.05] * 4
            omega[i] = w
            variants.append({"name": f"omega{i + 1}(0) = {w:+.2f}", "initial.omega": omega})
    return {
        "id": "omega-grid-v1",
        "description": "omega_i(0) over [-0.3, 0.3]: all four equal, and each alone with the others at +0.05, on the "
        "four fault patterns of paper-repro-v1",
        "scenario": "paper-repro-v1",
        "controllers": list(DIRECTION_CONTROLLERS),
        "signs": {"mode": "faults"},
        "variants": variants,
        "chunk_size": 8,
    }


def _omega_grid_magnitude() -> dict[str, Any]:
    return {
        "id": "omega-grid-magnitude-v1",
        "description": "pca-search with its Nussbaum magnitudes as printed (nussbaum_magnitude off) on omega-grid-v1's "
        "all-equal omega_i(0), the four fault patterns: at +-0.05 the normalisation is a no-op (deviations-v1 cannot "
        "show it); with one omega_i(0) moved at a time it flew every run before it existed",
        "scenario": "paper-repro-v1",
        "controllers": [{"name": "pca-search without nussbaum magnitude",
                         **reverted("pca-search", ("nussbaum_magnitude",))}],
        "signs": {"mode": "faults"},
        "variants": [{"name": f"all omega(0) = {w:+.2f}", "initial.omega": [w] * 4} for w in OMEGA_GRID],
        "chunk_size": 4,
    }  # fmt: skip


def _manoeuvres() -> dict[str, Any]:
    return {
        "id": "manoeuvres-v1",
        "description": "Holds, climbs and descents in V and h of several sizes, each feasible for a perfect tracker, "
        "on the four fault patterns of paper-repro-v1",
        "scenario": "paper-repro-v1",
        "controllers": list(DIRECTION_CONTROLLERS),
        "signs": {"mode": "faults"},
        "variants": _manoeuvre_variants(),
        "feasibility": True,
        "chunk_size": 4,
    }


def _floor() -> dict[str, Any]:
    return {
        "id": "floor-v1",
        "description": "The known-model floor (hfvlab.floor:FloorKnown: told the model, the uncertainty draw, the "
        "disturbances and the directions) on the manoeuvre suite of manoeuvres-v1 and the four fault patterns of "
        "paper-repro-v1: what any controller reaches here",
        "scenario": "paper-repro-v1",
        "controllers": [FLOOR],
        "signs": {"mode": "faults"},
        "variants": _manoeuvre_variants(),
        "chunk_size": 4,
    }


def _tracking() -> dict[str, Any]:
    ctrl: list[Any] = [TRACKING]
    ctrl += [{"name": f"{TRACKING} {label}", "base": TRACKING, **opts} for label, opts in TRACKING_ABLATIONS]
    return {
        "id": "tracking-v1",
        "description": f"{TRACKING} and each of its tracking mechanisms switched off or changed alone, over the "
        "manoeuvre suite of manoeuvres-v1 and the four fault patterns of paper-repro-v1: what each mechanism does",
        "scenario": "paper-repro-v1",
        "controllers": ctrl,
        "signs": {"mode": "faults"},
        "variants": _manoeuvre_variants(),
        "chunk_size": 4,
    }


def _long_horizon() -> dict[str, Any]:
    return {
        "id": "long-horizon-v1",
        "description": "1000 s of paper-repro-v1 with and without the disturbances, the four fault patterns (RMS of the "
        "tracking errors per 50 s window)",
        "scenario": "paper-repro-v1",
        "controllers": [
            *DIRECTION_CONTROLLERS,
            *(
                {"name": f"{b} without sigma floor", **reverted(b, ("leakage", "leakage_floor"))}
                for b in ("pca-repro", "pca-search")
            ),
        ],  # fmt: skip
        "signs": {"mode": "faults"},
        "horizon_s": 1000.0,
        "variants": [{"name": "disturbed"}, {"name": "undisturbed", "disturbance.enabled": False}],
        "chunk_size": 1,  # 8 samples of 1000 s flights: one per task keeps both workers busy to the end
    }


def _ablation_directions(version: int = 1) -> dict[str, Any]:
    """Each adaptive part of pca-repro and pca-search (v2: and pca-guarded) frozen or switched off, one at a time."""
    ctrl: list[Any] = []
    bases = ("pca-repro", "pca-search") if version == 1 else ("pca-repro", "pca-search", "pca-guarded")
    for base in bases:
        ctrl.append(base)
        for i in range(1, 5):
            ctrl.append({"name": f"{base} omega{i} frozen", "base": base, f"nussbaum_gain[{i}]": 0.0})
        if base != "pca-repro":
            for i in range(1, 5):
                ctrl.append({"name": f"{base} no search on omega{i}", "base": base, f"sign_search_threshold[{i}]": 1e9})
        for gain, label in (("Gamma", "Gamma = 0"), ("rho", "rho = 0"), ("upsilon", "upsilon = 0")):
            chans = ("gamma", "alpha", "Q") if gain == "upsilon" else ("V", "h", "gamma", "alpha", "Q")
            ctrl.append({"name": f"{base} {label}", "base": base, "gains": {c: {gain: 0.0} for c in chans}})
    return {
        "id": f"ablation-directions-v{version}",
        "description": ("pca-repro and pca-search" if version == 1 else "pca-repro, pca-search and pca-guarded")
        + " with each Nussbaum adaptation frozen at omega_i(0), each channel's sign "
        "search off, and each of Gamma, rho, upsilon switched off, one at a time, on the four fault patterns with "
        "omega_i(0) = +0.05 and -0.05",
        "scenario": "paper-repro-v1",
        "controllers": ctrl,
        "signs": {"mode": "faults"},
        "variants": [{"name": "omega(0) = +0.05", "initial.omega": [0.05] * 4},
                     {"name": "omega(0) = -0.05", "initial.omega": [-0.05] * 4}],
        "chunk_size": 1,
    }  # fmt: skip


def _signs_design_directions() -> dict[str, Any]:
    t = _signs_design()
    t.update(id="signs-design-directions-v1", scenario="paper-repro-v1", controllers=list(DIRECTION_CONTROLLERS),
             description=t["description"].replace("PCA, CCB, CUB", "on paper-repro-v1, " + ", ".join(DIRECTION_CONTROLLERS)))  # fmt: skip
    return t


def _mc_directions() -> dict[str, Any]:
    t = _mc()
    # a root seed of its own: the searches behind pca-repro and pca-search flew draws of mc-uncertainty-v1's seed
    t.update(id="mc-directions-v1", scenario="paper-repro-v1", controllers=list(DIRECTION_CONTROLLERS), root_seed=20261215,
             description="Monte Carlo over Delta_i ~ U[-0.2, 0.2] on paper-repro-v1, 50 draws in each of the four "
             "fault patterns, " + ", ".join(DIRECTION_CONTROLLERS) + "; draws a perfect tracker could not fly are "
             "reported apart")  # fmt: skip
    return t


_GUARD_EXTENSIONS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("growth test", ("sign_search_accel_s", "sign_search_rate_per_s")),  # the rate is part of the test
    ("rate", ("sign_search_rate_per_s",)),
    ("hold", ("sign_search_hold_s",)),
    ("command limit", ("command_margin", "anti_windup_s")),  # the anti-windup acts behind the limit only
    ("anti-windup", ("anti_windup_s",)),
    ("stop guard", ("sign_search_stop_s",)),
)
"""The extensions a pca-guarded setting adds to pca-search, by label, with the options each one sets."""


def _without(guarded: str, parts: tuple[str, ...]) -> list[dict[str, Any]]:
    """Plan entries: preset ``guarded`` with each extension of ``parts`` taken out alone, i.e. pca-search with the
    guarded preset's values of every other extension it sets."""
    from ..control.presets import preset

    g = preset(guarded)
    keys = dict(_GUARD_EXTENSIONS)
    rows: list[dict[str, Any]] = []
    for part in parts:
        row: dict[str, Any] = {"name": f"{guarded} without the {part}", "base": "pca-search"}
        for _, opts in _GUARD_EXTENSIONS:
            for k in opts:
                v = getattr(g, k)
                if k not in keys[part] and v is not None:
                    row[k] = list(v) if isinstance(v, tuple) else v
        rows.append(row)
    return rows


def _guard_ablation_v1() -> dict[str, Any]:
    """The first ablation, of pca-guarded-v1 (the growth test without its rate, a 1 % margin), for the record."""
    t = _mc_directions()
    t.update(id="mc-guard-ablation-v1", controllers=_without("pca-guarded-v1", ("growth test", "command limit")),
             description="mc-directions-v1's draws with pca-guarded-v1's two extensions taken out one at a time (each "
             "row is pca-search with the other one): what each does")  # fmt: skip
    return t


def _guard_ablation() -> dict[str, Any]:
    """The second ablation, of pca-guarded-v2 (without the hold), for the record."""
    t = _mc_directions()
    t.update(id="mc-guard-ablation-v2", controllers=_without("pca-guarded-v2", ("growth test", "rate", "command limit")),
             description="mc-directions-v1's draws with pca-guarded-v2's extensions taken out one at a time (each row "
             "is pca-search with the others): what each does")  # fmt: skip
    return t


def _guard_ablation_v3() -> dict[str, Any]:
    """pca-guarded-v3's extensions taken out one at a time, on the draws where the hold matters
    (mc-directions-fresh-v2's, which that plan flies with pca-search and pca-guarded-v2, i.e. without the hold); for the
    record: pca-guarded's last two extensions are taken out on the draws held out for them (:data:`HELD_OUT`)."""
    t = _MC_FRESH_V2()
    t.update(id="mc-guard-ablation-v3",
             controllers=["pca-guarded-v3", *_without("pca-guarded-v3", ("growth test", "rate", "command limit"))],
             description="mc-directions-fresh-v2's draws (where the hold matters) with pca-guarded-v3, and with its "
             "extensions taken out one at a time (each row is pca-search with the others; without the hold it is "
             "pca-guarded-v2, which mc-directions-fresh-v2 flies)")  # fmt: skip
    return t


KNOWN_UNWOUND: dict[str, Any] = {"name": "pca-known-unwound", "base": "pca-known", "command_margin": [0.004] * 3,
                                 "anti_windup_s": 1.0}  # fmt: skip
"""pca-known (told the directions) with pca-guarded's command limit and anti-windup: a draw it flies 400 s inside
every box is *flyable* (it flies every draw pca-known flies on the six held-out plans)."""


def _held_out(which: str, k: int, root_seed: int, ablation: str, what: str) -> Callable[[], dict[str, Any]]:
    """Monte Carlo as mc-directions-v1 on the draws of examples/heldout_<which>_<k>.toml (its root seed, used
    nowhere else, committed before anything was flown on it): pca-guarded, the ablation of the extension the set
    was drawn to judge (a preset, or ``"stop guard"``: pca-guarded without it) and :data:`KNOWN_UNWOUND` (the
    flyable denominator)."""

    def plan() -> dict[str, Any]:
        t = _mc_directions()
        abl: Any = ablation if ablation.startswith("pca-") else _without("pca-guarded", (ablation,))[0]
        name = abl if isinstance(abl, str) else abl["name"]
        t.update(id=f"heldout-{which}-{k}", root_seed=root_seed, controllers=["pca-guarded", abl, KNOWN_UNWOUND],
                 description=f"Monte Carlo as mc-directions-v1 with a root seed used nowhere else, drawn after {what} "
                 f"was set (examples/heldout_{which}_{k}.toml): 50 draws in each of the four fault patterns, "
                 f"pca-guarded, {name} (the ablation) and pca-known-unwound (told the directions)")  # fmt: skip
        return t

    return plan


HELD_OUT: dict[str, Callable[[], dict[str, Any]]] = {
    **{f"heldout-unwound-{k}": _held_out("unwound", k, 20270200 + k, "pca-guarded-v3", "the anti-windup")
       for k in (1, 2, 3)},
    **{f"heldout-stop-{k}": _held_out("stop", k, 20270300 + k, "stop guard", "the stop guard") for k in (1, 2, 3)},
}  # fmt: skip
"""The Monte Carlo sets held out for pca-guarded's last two extensions (the anti-windup, then the stop guard), each
drawn and committed (as ``examples/heldout_*.toml``) before anything was flown on it; every other extension of
pca-guarded was set before all six."""


def _mc_fresh(version: int, root_seed: int, guarded: str, which: str,
              also: tuple[str, ...] = ()) -> Callable[[], dict[str, Any]]:  # fmt: skip
    """Monte Carlo as mc-directions-v1 on draws of another root seed, drawn after ``guarded`` was set: held out
    for it (``which`` names the seed in the description), and for the later configurations ``also``."""

    def plan() -> dict[str, Any]:
        t = _mc_directions()
        names = ", ".join(["pca-search", guarded, *also])
        t.update(id=f"mc-directions-fresh-v{version}", root_seed=root_seed, controllers=["pca-search", guarded, *also],
                 description=f"Monte Carlo as mc-directions-v1 with {which} root seed, drawn after {guarded} was set: "
                 f"50 draws in each of the four fault patterns, {names}")  # fmt: skip
        return t

    return plan


_MC_FRESH_V2 = _mc_fresh(2, 20261221, "pca-guarded-v2", "a third")
"""The held-out Monte Carlo of pca-guarded-v2 (its draws are mc-guard-ablation-v3's too)."""


# ---- what each deviation from the printed design does: reverted alone, on the eight direction cases ----------
_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("start", ("start",)),
    *((f"{g}_{c}", (f"gains.{c}.{g}",)) for c in ("V", "h", "gamma", "alpha", "Q") for g in ("kappa", "l")),
    *((f"tau_{c}", (f"gains.{c}.tau",)) for c in ("gamma", "alpha", "Q")),
    ("rho", tuple(f"gains.{c}.rho" for c in ("V", "h", "gamma", "alpha", "Q"))),
    ("Gamma", tuple(f"gains.{c}.Gamma" for c in ("V", "h", "gamma", "alpha", "Q"))),
    ("upsilon", tuple(f"gains.{c}.upsilon" for c in ("gamma", "alpha", "Q"))),
    ("nussbaum_gain", ("nussbaum_gain",)),
    ("nussbaum_order", ("nussbaum_order",)),
    ("sign_search", ("sign_search", "sign_search_accel_s", "sign_search_rate_per_s", "sign_search_hold_s",
                     "sign_search_stop_s")),
    ("growth test", ("sign_search_accel_s", "sign_search_rate_per_s")),  # the rate is part of the test
    ("growth rate", ("sign_search_rate_per_s",)),
    ("hold", ("sign_search_hold_s",)),
    ("stop guard", ("sign_search_stop_s",)),
    ("command limit", ("command_margin", "anti_windup_s")),  # the anti-windup acts behind the limit only
    ("anti-windup", ("anti_windup_s",)),
    ("nussbaum magnitude", ("nussbaum_magnitude",)),
    ("sigma floor", ("leakage", "leakage_floor")),
)


def _get(cfg: Any, key: str) -> Any:
    return cfg.value(key)


def deviations(name: str) -> list[tuple[str, tuple[str, ...]]]:
    """The deviations of preset ``name`` from the printed design (preset ``pca``), as (label, keys).

    Gains that are printed per channel (kappa, l, tau) are one deviation each; rho, Gamma, upsilon (printed as
    one value for every channel) and the Nussbaum adaptation gains are one deviation per family.

    Parameters
    ----------
    name : str
        A preset name.

    Returns
    -------
    list of (str, tuple of str)
        Every group in which the preset differs from ``pca``, with the keys of the group that differ.
    """
    from ..control.presets import preset

    cfg, printed = preset(name), preset("pca")
    out = []
    for label, keys in _GROUPS:
        moved = tuple(k for k in keys if _get(cfg, k) != _get(printed, k))
        if moved:
            out.append((label, moved))
    return out


def reverted(name: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """A plan entry: preset ``name`` with ``keys`` set back to their printed values (preset ``pca``).

    Parameters
    ----------
    name : str
        A preset name.
    keys : tuple of str
        Configuration keys (``"gains.h.kappa"``, ``"start"``, ...).

    Returns
    -------
    dict
        An inline controller table of a plan.
    """
    from ..control.presets import preset

    printed = preset("pca")
    out: dict[str, Any] = {"base": name}
    for k in keys:
        val = _get(printed, k)
        out[k] = list(val) if isinstance(val, tuple) else OFF if val is None else val  # TOML has no null
    return out


def _deviations() -> dict[str, Any]:
    ctrl: list[Any] = []
    for base in ("pca-repro", "pca-search"):
        ctrl.append(base)
        for label, keys in deviations(base):
            ctrl.append({"name": f"{base} without {label}", **reverted(base, keys)})
    return {
        "id": "deviations-v1",
        "description": "pca-repro and pca-search with each deviation from the printed design reverted alone, on the "
        "four fault patterns with omega_i(0) = +0.05 and -0.05",
        "scenario": "paper-repro-v1",
        "controllers": ctrl,
        "signs": {"mode": "faults"},
        "variants": [{"name": "omega(0) = +0.05", "initial.omega": [0.05] * 4},
                     {"name": "omega(0) = -0.05", "initial.omega": [-0.05] * 4}],
        "chunk_size": 1,
    }  # fmt: skip


# ---- better tracking at the same safety: the altitude loop's gain against the box margins ------------------------
PARETO_SCALES = (0.5, 0.71, 1.0, 1.41, 2.0, 2.83, 4.0)
"""Factors s of the altitude loop: kappa_h -> s kappa_h, l_h -> s^2 l_h (the loop's poles scale by s)."""


def _pareto() -> dict[str, Any]:
    from ..control.presets import preset

    ctrl: list[Any] = []
    for base in ("pca-repro", "pca-search"):
        g = preset(base).gains
        for s in PARETO_SCALES:
            ctrl.append({"name": f"{base} altitude x{s:g}", "base": base,
                         "gains": {"h": {"kappa": g.h.kappa * s, "l": g.h.l * s * s}}})  # fmt: skip
    return {
        "id": "pareto-altitude-v1",
        "description": "pca-repro and pca-search with the altitude loop scaled by s (kappa_h s, l_h s^2) over the "
        "manoeuvre suite of manoeuvres-v1 and the four fault patterns: tracking against the box margins",
        "scenario": "paper-repro-v1",
        "controllers": ctrl,
        "signs": {"mode": "faults"},
        "variants": _manoeuvre_variants(),
        "chunk_size": 4,
    }  # fmt: skip


# ---- the baselines, tuned with PCA's budget: the comparisons between real flights ---------------------------------
BASELINES = ["pca-known", "cub-known", "cub-repro", "ccb-repro"]
"""Known-direction PCA (pca-search's gains, told the signs), known-direction CUB (told the vehicle's signs as flown),
CUB with the nominal signs, CCB: the last three tuned by ``hfvlab search`` with PCA's budget (``data/searches``)."""


def _baselines() -> dict[str, Any]:
    return {
        "id": "baselines-v1",
        "description": "The tuned baselines ("
        + ", ".join(BASELINES)
        + ") over the manoeuvre suite of manoeuvres-v1 and "
        "the four fault patterns of paper-repro-v1: where each flies, and the price of unknown directions against "
        "known-direction CUB",
        "scenario": "paper-repro-v1",
        "controllers": list(BASELINES),
        "signs": {"mode": "faults"},
        "stop_on_violation": "always",  # the suite counts flights inside the boxes; indices only of whole flights
        "variants": _manoeuvre_variants(),
        "chunk_size": 4,
    }


BUILTIN_PLANS: dict[str, Callable[[], dict[str, Any]]] = {
    "signs-full-v1": _signs_full,
    "signs-design-v1": _signs_design,
    "mc-uncertainty-v1": _mc,
    "ablation-v1": _ablation,
    "signs-full-repro-v1": _repro(_signs_full),
    "signs-design-repro-v1": _repro(_signs_design),
    "mc-uncertainty-repro-v1": _repro(_mc),
    "ablation-repro-v1": _repro(_ablation),
    "directions-v1": _directions,
    "omega-grid-v1": _omega_grid,
    "omega-grid-magnitude-v1": _omega_grid_magnitude,
    "manoeuvres-v1": _manoeuvres,
    "floor-v1": _floor,
    "tracking-v1": _tracking,
    "long-horizon-v1": _long_horizon,
    "ablation-directions-v1": _ablation_directions,
    "ablation-directions-v2": lambda: _ablation_directions(2),
    "signs-design-directions-v1": _signs_design_directions,
    "mc-directions-v1": _mc_directions,
    "mc-guard-ablation-v1": _guard_ablation_v1,
    "mc-guard-ablation-v2": _guard_ablation,
    "mc-guard-ablation-v3": _guard_ablation_v3,
    # each drawn after its preset's values were chosen on the draws before it
    "mc-directions-fresh-v1": _mc_fresh(1, 20261220, "pca-guarded-v1", "another"),
    "mc-directions-fresh-v2": _MC_FRESH_V2,
    "mc-directions-fresh-v3": _mc_fresh(3, 20261222, "pca-guarded-v3", "a fourth", (TRACKING, "pca-guarded")),
    "deviations-v1": _deviations,
    "pareto-altitude-v1": _pareto,
    "baselines-v1": _baselines,
    **HELD_OUT,
}
