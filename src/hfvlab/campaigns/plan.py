"""Campaign plans: many closed loops described as data (TOML).

A plan names a base scenario, the controllers to compare, the sign patterns, the uncertainty
distribution, the number of samples and a root seed. Sample ``i`` is a pure function of the plan
and ``i``: its sign pattern is ``patterns[i % len(patterns)]`` and its uncertainty seed is drawn from
``numpy.random.SeedSequence(root_seed, spawn_key=(i,))``. Every controller flies the same samples,
so comparisons are paired. Example::

    id = "my-mc"
    scenario = "paper-v1"
    samples = 40
    root_seed = 7
    controllers = ["pca", "ccb", "my_pca.toml", { name = "pca-bumpless", base = "pca", start = "bumpless" }]
    [signs]
    mode = "faults"            # scenario | faults (4 Phi/de reverse-fault patterns) | design (16 imposed)
    [uncertainty]
    distribution = "uniform"   # scenario | none | uniform
    bound = 0.2

Option grids expand into one controller per combination::

    [[grid]]
    name = "pca-grid"
    base = "pca"
    values = { start = ["as_printed", "bumpless"], "gains.Q.kappa" = [10.0, 50.0] }
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import validation as v
from ..control.config import FLAT_GAINS, ControllerConfig
from ..control.plugin import check_plugin
from ..control.presets import resolve_controller
from ..errors import InputError
from ..scenarios.registry import resolve_scenario
from ..scenarios.scenario import Faults, Scenario, Uncertainty
from ..validation import Field

__all__ = ["ControllerEntry", "SearchSpec", "CampaignPlan", "Sample", "load_plan", "scenario_with", "FAULT_PATTERNS",
           "DESIGN_PATTERNS", "MAX_SAMPLES", "CarriedFile"]  # fmt: skip

MAX_SAMPLES = 1_000_000
MAX_GRID = 10_000
"""Controllers one ``[[grid]]`` may make (the product of its value lists, checked before any is built)."""
"""Most samples a plan may hold (its chunks are listed when it runs)."""

# (Phi reversed, de reversed); and the 16 imposed design-model sign patterns s_1..s_4.
FAULT_PATTERNS: tuple[tuple[int, int], ...] = ((0, 0), (1, 0), (0, 1), (1, 1))
DESIGN_PATTERNS: tuple[tuple[int, ...], ...] = tuple(itertools.product((1, -1), repeat=4))


@dataclass(frozen=True)
class ControllerEntry:
    """A named controller of a plan: a configuration of the family, or a plug-in.

    Attributes
    ----------
    name : str
        Unique name within the plan.
    config : ControllerConfig or ControllerPlugin
        What flies.
    source : Any
        The plan's own description of the entry (spec string, inline table or grid point).
    """

    name: str
    config: Any  # ControllerConfig or ControllerPlugin
    source: Any = None  # the plan's own description of the entry (for the TOML round trip)


@dataclass(frozen=True)
class SearchSpec:
    """The configuration search of a plan (``[search]``).

    ``parameters`` maps a configuration key (``"gains.Q.kappa"``, ``"start"``, ``"nussbaum_gain"``)
    to ``{low, high, scale = "log"|"linear"}`` for numbers or ``{choices = [...]}``.

    Attributes
    ----------
    base : str
        Preset or configuration file the candidates start from (a relative path is looked up next to the
        plan file first).
    parameters : dict
        The searched keys and their ranges (see above).
    initial : int
        Sobol' points (rounded up to a power of two), besides the base.
    refine : int
        Nelder-Mead evaluations from the best point.
    keep : int
        Best configurations written as TOML.
    seed : int
        Seed of the scrambled Sobol' sequence.
    tail_weight : float
        Weight of the mean tail RMS of h~ [ft] in the objective (1e-4: a tie-breaker; larger values trade box
        margin for tracking).
    iae_weight : float
        Weight of the mean IAE_h [ft s] of the runs that flew (0: none; the whole flight's tracking, where the tail
        weight sees only its end).
    """

    base: str = "pca"
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    initial: int = 32
    refine: int = 40
    keep: int = 5
    seed: int = 0
    tail_weight: float = 1e-4
    iae_weight: float = 0.0


@dataclass(frozen=True)
class Sample:
    """One sample of a campaign: the scenario to fly and what was drawn for it.

    Attributes
    ----------
    index : int
        Sample index i.
    scenario : Scenario
        The scenario of the sample.
    pattern : str
        Sign-pattern label (``"scenario"``, ``"Phi- de+"``, ``"s=+-+-"``).
    uncertainty_seed : int or None
        Seed of the coefficient draw, None without uncertainty.
    """

    index: int
    scenario: Scenario
    pattern: str
    uncertainty_seed: int | None


def _entry_from(spec: Any, where: str, base_dir: Path | None) -> ControllerEntry:
    from ..control.plugin import is_plugin_spec

    if isinstance(spec, str):
        near = _near(base_dir, spec)
        if near != spec:
            spec = near
        elif base_dir is not None and is_plugin_spec(spec):
            mod, _, attr = spec.rpartition(":")
            if mod.endswith(".py") and not Path(mod).is_absolute() and (base_dir / mod).exists():
                v.check_regular(base_dir / mod, "plug-in file")  # named as the plan names it (not a link's target)
                spec = f"{(base_dir / mod).resolve()}:{attr}"  # absolute: the same file from any folder
        check_plugin(spec)  # a plug-in file that is a FIFO or a device is refused before it is imported
        cfg = resolve_controller(spec)
        return ControllerEntry(cfg.name, cfg, spec)
    t = dict(v.table(where, spec))
    name = v.string(f"{where}.name", t.pop("name", None) or "")
    if not name:
        raise InputError(f"{where}.name: an inline controller needs a name")
    base_spec = _near(base_dir, str(t.pop("base", "pca")))
    check_plugin(base_spec)
    base = resolve_controller(base_spec)
    if not isinstance(base, ControllerConfig):
        raise InputError(f"{where}.base = {base_spec!r}: an inline table changes a configuration of the family (a "
                         "preset or TOML file); list a plug-in by its spec instead")  # fmt: skip
    return ControllerEntry(name, _apply(base, t, where).with_options(name=name), spec)


def _apply(cfg: ControllerConfig, changes: dict[str, Any], where: str) -> ControllerConfig:
    """Apply ``{"start": ..., "gains.Q.kappa": ..., "gains": {"Q": {...}}, "nussbaum_gain[4]": ...}`` (validated).

    ``name[i]`` sets element i (1..4) of a per-channel vector option (``omega0``, ``nussbaum_gain``,
    ``sign_search_threshold``, ...); a dotted key sets one value of the ``gains`` or ``fuzzy`` tables
    (``"gains.Q.kappa"``, ``"fuzzy.rules"``); a table (``gains = { Q = { kappa = 20.0 } }``) is merged into the
    base's."""
    m = cfg.to_mapping()
    for key, val in changes.items():
        vec = re.fullmatch(r"([a-z_0-9]+)\[([0-9]+)\]", key)
        if vec:
            # one element of a vector option, 1-based as in the paper (omega_1 .. omega_4)
            name, i = vec.group(1), int(vec.group(2))
            if m.get(name) is None and name in {f.name for f in fields(ControllerConfig)}:
                raise InputError(f"{where}: {key!r}: {name} is off in the base; give the whole vector, {name} = [...]")
            if not isinstance(m.get(name), list | tuple):
                raise InputError(f"{where}: unknown key {key!r} ({name!r} is not a vector option of the base)")
            if not 1 <= i <= len(m[name]):
                raise InputError(f"{where}: {key!r}: {name} has {len(m[name])} elements; accepted indices "
                                 f"1 .. {len(m[name])}")  # fmt: skip
            m[name] = list(m[name])
            m[name][i - 1] = val
            continue
        *tables, last = key.split(".")
        if tables and tables[0] not in ("gains", "fuzzy"):
            raise InputError(f"{where}: unknown key {key!r} (dotted keys go into 'gains.' or 'fuzzy.')")
        node = m
        for part in tables:  # a table that does not exist is refused by from_mapping, naming the known ones
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise InputError(f"{where}: unknown key {key!r} ({part!r} is a value, not a table)")
        _merge(node, last, val)
    return ControllerConfig.from_mapping(m, where=where)


def _merge(node: dict[str, Any], key: str, val: Any) -> None:
    """``node[key] = val``, a table merged into the table already there."""
    if isinstance(val, dict) and isinstance(node.get(key), dict):
        for k, x in val.items():
            _merge(node[key], k, x)
    else:
        node[key] = val


# ---- what a plan file accepts ----------------------------------------------------------------------------------
def _list(what: str) -> Any:
    def check(name: str, value: Any) -> list[Any]:
        if not isinstance(value, list):
            raise InputError(f"{name}: expected {what}")
        return value

    return check


_PLAN_ID = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9 ._+=,-]{0,98}[A-Za-z0-9._+=,-])?")


def plan_id(field: str, value: Any) -> str:
    """A plan id: a name of 1-100 letters, digits, spaces (not at the ends) and ``. _ + = , -``, starting with a
    letter or digit (it names a folder under the campaigns' root, so it is never a path)."""
    if not isinstance(value, str) or _PLAN_ID.fullmatch(value) is None:
        raise InputError(f"{field} = {v.brief(value)}: accepted a name of 1-100 letters, digits, spaces and "
                         "'. _ + = , -', starting with a letter or digit (not a path)")  # fmt: skip
    return value


PLAN_FIELDS: tuple[Field, ...] = (
    Field("id", kind="any", default="campaign", check=lambda f, x: plan_id(f, x),
          doc="identifier (campaign folders and sample ids): a name, not a path"),
    Field("description", kind="string", default=""),
    Field("scenario", kind="any", default="paper-v1", doc="a scenario id or file, or an inline scenario table"),
    Field("controllers", kind="any", default=[], doc="preset names, files, plug-ins or inline tables"),
    Field("grid", kind="any", default=[], doc="option grids [[grid]]"),
    Field("samples", f"[1, {MAX_SAMPLES}]", kind="integer", doc="default: one per sign pattern and variant"),
    Field("root_seed", "[0, 9.2e18]", kind="integer", default=0, doc="root of the per-sample uncertainty seeds"),
    Field("signs", kind="any", default={}, doc="[signs]: see SIGNS_FIELDS"),
    Field("uncertainty", kind="any", default={}, doc="[uncertainty]: see UNCERTAINTY_FIELDS"),
    Field("horizon_s", "(0, inf)", "s", doc="override of the scenario's horizon"),
    Field("dt_s", "(0, 0.1]", "s", doc="override of the scenario's RK4 step"),
    Field("method", kind="choice", options=("auto", "dopri5", "bs3", "rk4"), default="auto"),
    Field("tolerance", "[1e-14, 1e-2]", doc="tolerance of the accuracy-controlled methods"),
    Field("record_dt_s", "(0, inf)", "s", default=0.1, doc="recording grid of the accuracy-controlled methods"),
    Field("variants", kind="any", default=[], doc="[[variants]]: a name and dotted scenario keys each"),
    Field("chunk_size", "[1, inf)", kind="integer", default=4, doc="samples per task"),
    Field("feasibility", kind="boolean", default=False, doc="also check each sample's feasibility"),
    Field("search", kind="any", doc="[search]: see SEARCH_FIELDS"),
    Field("stop_on_violation", kind="choice", options=("always", "never", "auto"),
          doc="override of the scenario's simulation.stop_on_violation"),
)  # fmt: skip
"""The top-level keys of a plan; the tables are checked by the fields below."""

SIGNS_FIELDS: tuple[Field, ...] = (
    Field("mode", kind="choice", options=("scenario", "faults", "design"), default="scenario"),
    Field("patterns", kind="any", check=_list("a list of sign patterns"), doc="default: every pattern of the mode"),
)
UNCERTAINTY_FIELDS: tuple[Field, ...] = (
    Field("distribution", kind="choice", options=("scenario", "none", "uniform"), default="scenario"),
    Field("bound", "[0, 1)", default=0.2, doc="half-width of the uniform draws"),
)
GRID_FIELDS: tuple[Field, ...] = (
    Field("name", kind="string", doc="default: the base's name"),
    Field("base", kind="any", default="pca", doc="preset or configuration file"),
    Field("values", kind="table", default={}, doc="configuration key -> list of values"),
)
SEARCH_FIELDS: tuple[Field, ...] = (
    Field("base", kind="string", default="pca"),
    Field("parameters", kind="table", default={}, doc="configuration key -> range"),
    Field("initial", "[1, 8192]", kind="integer", default=32, doc="Sobol' points (rounded up to a power of two)"),
    Field("refine", "[0, 10000]", kind="integer", default=40, doc="Nelder-Mead evaluations"),
    Field("keep", "[1, 10000]", kind="integer", default=5, doc="best configurations written as TOML"),
    Field("seed", "[0, 9.2e18]", kind="integer", default=0, doc="seed of the scrambled Sobol' sequence"),
    Field("tail_weight", "[0, 1e3]", default=1e-4, doc="weight of the tail RMS of h~ in the objective"),
    Field("iae_weight", "[0, 1e3]", default=0.0, doc="weight of the mean IAE_h of the runs that flew"),
)
RANGE_FIELDS: tuple[Field, ...] = (
    Field("low", required=True),
    Field("high", required=True),
    Field("scale", kind="choice", options=("log", "linear"), default="log"),
)
CHOICES_FIELDS: tuple[Field, ...] = (
    Field("choices", kind="any", required=True, check=_list("a non-empty list")),
)  # fmt: skip


def _regrouped(cfg: dict[str, Any]) -> dict[str, Any]:
    """A configuration as recorded before the gains were grouped by channel (``plan.json`` of an older campaign
    folder, which ``campaign report`` and ``replay`` still read), with its gains regrouped; others unchanged."""
    gains = cfg.get("gains")
    if not isinstance(gains, dict) or not any(k in FLAT_GAINS for k in gains):
        return cfg
    by_channel: dict[str, Any] = {}
    for key, val in gains.items():
        ch, gain = FLAT_GAINS.get(key, (key, None))
        if gain is None:
            by_channel[key] = val  # not a gain of before: from_mapping refuses it, naming it
        else:
            by_channel.setdefault(ch, {})[gain] = val
    return {**cfg, "gains": by_channel}


def _near(base_dir: Path | None, spec: str) -> str:
    """``spec`` as a path next to the plan file when such a file exists, else unchanged."""
    if base_dir is not None and not Path(spec).is_absolute() and (base_dir / spec).exists():
        return str((base_dir / spec).resolve())  # absolute: the plan reads the same file from any working folder
    return spec


def _same_file_key(path: str) -> str:
    """A file's identity for the fingerprint: its resolved absolute path (however the plan spelt it)."""
    try:
        return str(Path(path).resolve())
    except (OSError, ValueError):
        return path


def _paths_as_contents(obj: Any, carried: dict[str, str]) -> Any:
    """``obj`` with every string naming a carried file (a parameter file, or the file of a plug-in ``path:Class``)
    replaced by that file's content hash: the fingerprint of a plan is the same from any folder it is read from."""
    if isinstance(obj, dict):
        return {k: _paths_as_contents(x, carried) for k, x in obj.items()}
    if isinstance(obj, list):
        return [_paths_as_contents(x, carried) for x in obj]
    if isinstance(obj, str) and obj:
        for path, tail in ((obj, ""), (obj.rpartition(":")[0], ":" + obj.rpartition(":")[2])):
            if path and _same_file_key(path) in carried:
                return f"sha256:{carried[_same_file_key(path)]}{tail}"
    return obj


def _scenario_from(scen: Any, where: str, base_dir: Path | None) -> Scenario:
    if isinstance(scen, dict):
        if isinstance(scen.get("params"), str):  # a parameter file next to the plan, as the other files are
            scen = {**scen, "params": _near(base_dir, scen["params"])}
        return Scenario.from_mapping(scen, where=f"{where}.scenario")
    if not isinstance(scen, str | os.PathLike):
        raise InputError(f"{where}.scenario = {v.brief(scen)}: accepted a scenario id, a scenario file or an inline "
                         "[scenario] table")  # fmt: skip
    return resolve_scenario(_near(base_dir, str(scen)))


def _grid_entries(k: int, grid: Any, where: str) -> list[ControllerEntry]:
    """The controllers of grid ``k``: one per combination of its values."""
    g = v.validate(where, grid, GRID_FIELDS)
    check_plugin(g["base"])
    base = resolve_controller(g["base"])
    values = dict(g["values"])
    if not values:
        raise InputError(f"{where}.values: give at least one key with a list of values")
    keys = sorted(values)
    for key in keys:
        if not isinstance(values[key], list) or not values[key]:
            raise InputError(f"{where}.values.{key}: expected a non-empty list")
        seen: list[Any] = []
        for val in values[key]:  # 10 and 10.0 are one value: flown once, not twice under two names
            if any(val == s and type(val) is not bool and type(s) is not bool for s in seen):
                raise InputError(f"{where}.values.{key}: {v.brief(val)} is given twice (accepted: distinct values)")
            seen.append(val)
    size = math.prod(len(values[key]) for key in keys)  # counted before anything is built
    if size > MAX_GRID:
        raise InputError(f"{where}.values: {size} combinations (accepted: at most {MAX_GRID} controllers per grid)")
    out = []
    for combo in itertools.product(*(values[key] for key in keys)):
        point = dict(zip(keys, combo, strict=True))
        # "gains.Q.kappa" is labelled Q.kappa, "fuzzy.rules" rules, an option by its name
        label = ",".join(f"{key.partition('.')[2] or key}={val}" for key, val in point.items())
        name = f"{g['name'] or base.name}[{label}]"
        out.append(
            ControllerEntry(name, _apply(base, point, where).with_options(name=name), {"grid": k, "values": point})
        )
    return out


def _search_from(table: Any, where: str, base_dir: Path | None) -> SearchSpec:
    s = v.validate(where, table, SEARCH_FIELDS)
    params = dict(s["parameters"])
    base_spec = _near(base_dir, s["base"])  # a configuration file next to the plan
    check_plugin(base_spec)
    if not params:
        raise InputError(f"{where}.parameters: give at least one parameter to search")
    base = resolve_controller(base_spec)
    for key, rng in params.items():
        pw = f"{where}.parameters.{key}"
        if isinstance(rng, dict) and "choices" in rng:
            choices = v.validate(pw, rng, CHOICES_FIELDS)["choices"]
            if not choices:
                raise InputError(f"{pw}.choices: expected a non-empty list")
            ends = list(choices)
        else:
            r = v.validate(pw, rng, RANGE_FIELDS)
            if not r["low"] < r["high"]:
                raise InputError(f"{pw}: low = {r['low']:g} must be below high = {r['high']:g}")
            if r["scale"] == "log" and r["low"] <= 0:
                raise InputError(f"{pw}.low = {r['low']:g}: a log-scaled range needs low > 0")
            ends = [r["low"], r["high"]]
        for value in ends:  # the key names a field of the configuration, and each choice and end is accepted by it
            _apply(base, {key: value}, pw)
    spec = SearchSpec(base=base_spec, parameters=params, initial=s["initial"], refine=s["refine"], keep=s["keep"],
                      seed=s["seed"], tail_weight=s["tail_weight"], iae_weight=s["iae_weight"])  # fmt: skip
    resolve_controller(spec.base)
    return spec


@dataclass(frozen=True)
class CampaignPlan:
    """A campaign: base scenario x controllers x samples (sign patterns, uncertainty draws).

    Attributes
    ----------
    id, description : str
        Identifier and free text.
    scenario : Scenario
        Base scenario.
    controllers : tuple of ControllerEntry
        The controllers compared; each flies every sample.
    samples : int
        Number of samples.
    root_seed : int
        Root of the per-sample uncertainty seeds.
    sign_mode : {"scenario", "faults", "design"}
        Keep the scenario's signs, cycle reverse-fault patterns, or cycle design-model sign patterns.
    patterns : tuple of tuple of int
        (Phi reversed, de reversed) in {0, 1} for ``faults``; s_1..s_4 in {+1, -1} for ``design``.
    uncertainty : {"scenario", "none", "uniform"}
        Keep the scenario's uncertainty, none, or one seeded draw per sample.
    bound : float
        Half-width of the ``uniform`` draws, in [0, 1).
    horizon_s, dt_s : float or None
        Overrides of the scenario's horizon and RK4 step.
    method : {"auto", "dopri5", "bs3", "rk4"}
        Integration method of every run (default ``"auto"``, the accuracy-controlled default).
    tolerance : float or None
        Tolerance of the accuracy-controlled methods (None: the method's default).
    record_dt_s : float
        Recording grid of the accuracy-controlled methods [s] (default 0.1: campaigns keep indices, not traces).
    stop_on_violation : {"always", "never", "auto"} or None
        Override of the scenario's ``simulation.stop_on_violation`` (None: the scenario's). A plan that counts
        successes (a Monte Carlo) stops a run that leaves a box: flying on adds nothing to what it counts.
    variants : tuple of (name, ((dotted scenario key, value), ...))
        Scenario variants (a manoeuvre, an initial omega, a horizon, ...): sample i flies variant
        ``(i // P) % len(variants)``, P the number of sign patterns (1 without).
        Overrides of the scenario's horizon and step [s].
    chunk_size : int
        Samples per task.
    feasibility : bool
        Also check each sample's feasibility for a perfect tracker.
    search : SearchSpec or None
        The configuration search.
    source : dict
        The plan mapping as given.
    """

    id: str
    description: str
    scenario: Scenario
    controllers: tuple[ControllerEntry, ...]
    samples: int
    root_seed: int = 0
    sign_mode: str = "scenario"
    patterns: tuple[tuple[int, ...], ...] = ()
    uncertainty: str = "scenario"
    bound: float = 0.2
    horizon_s: float | None = None
    dt_s: float | None = None
    method: str = "auto"
    tolerance: float | None = None
    record_dt_s: float = 0.1
    stop_on_violation: str | None = None
    variants: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    chunk_size: int = 4
    feasibility: bool = False
    search: SearchSpec | None = None
    source: dict[str, Any] = field(default_factory=dict)
    files: tuple[CarriedFile, ...] = ()

    def __post_init__(self) -> None:
        if not self.files:  # read once where the plan is made; the copy a worker unpickles keeps them
            object.__setattr__(self, "files", _carried_files(self))

    # ---- files --------------------------------------------------------------------------------
    def on_this_machine(self) -> CampaignPlan:
        """The plan with every carried parameter file available here: where the file at its path is missing or
        differs from what the plan carries, the carried contents are written to a local cache and read from there.

        A worker of a cluster without a shared filesystem flies exactly the files the plan was made with.

        Returns
        -------
        CampaignPlan
            ``self`` when every file is here as carried.
        """
        remap = {f.path: f.local_path() for f in self.files if f.role.endswith("params")}
        remap = {a: b for a, b in remap.items() if a != b}
        if not remap:
            return self

        def moved(spec: Any) -> Any:
            if not isinstance(spec, str):
                return spec
            path, sep, name = spec.partition(":") if not Path(spec).exists() else (spec, "", "")
            return remap[path] + sep + name if path in remap else spec

        sc = self.scenario.replace(params=moved(self.scenario.params))
        variants = tuple(
            (n, tuple((k, moved(val) if k == "params" else val) for k, val in o)) for n, o in self.variants
        )
        return replace(self, scenario=sc, variants=variants, files=self.files)

    # ---- samples ------------------------------------------------------------------------------
    def sample(self, i: int) -> Sample:
        """The scenario of sample ``i`` (a pure function of the plan and ``i``).

        Parameters
        ----------
        i : int
            Sample index, 0 <= i < ``samples``.

        Returns
        -------
        Sample
            The scenario with the sample's sign pattern, uncertainty draw and simulation overrides, its
            id ``<scenario>@<plan>#i``, the pattern label and the uncertainty seed (None without uncertainty).

        Raises
        ------
        InputError
            ``i`` out of range.
        """
        if not 0 <= i < self.samples:
            raise InputError(f"sample {i} is out of range: the plan has samples 0..{self.samples - 1}")
        sc = self.scenario
        pattern = "scenario"
        variant = ""
        if self.variants:
            n_pat = len(self.patterns) if self.sign_mode != "scenario" else 1
            variant, overrides = self.variants[(i // n_pat) % len(self.variants)]
            sc = scenario_with(sc, dict(overrides), where=f"{self.id}.variants[{variant}]")
        if self.sign_mode == "faults":
            phi, de = self.patterns[i % len(self.patterns)]
            sc = sc.replace(faults=Faults(Phi_reversed=bool(phi), de_reversed=bool(de), t_s=sc.faults.t_s))
            pattern = f"Phi{'-' if phi else '+'} de{'-' if de else '+'}"
        elif self.sign_mode == "design":
            # s_1 and s_4 act through the actuators (a reverse fault before saturation: flipping the gain
            # inside the equations would leave a saturated throttle no way to produce thrust); s_2 and s_3
            # have no actuator and are imposed on the design model's gain terms (docs/decisions.md H16).
            s1, s2, s3, s4 = self.patterns[i % len(self.patterns)]
            sc = sc.replace(model="design", design_signs=(1, s2, s3, 1),
                            faults=Faults(Phi_reversed=s1 < 0, de_reversed=s4 < 0, t_s=sc.faults.t_s))  # fmt: skip
            pattern = "s=" + "".join("+" if v > 0 else "-" for v in (s1, s2, s3, s4))
        seed: int | None = sc.uncertainty.seed if sc.uncertainty.enabled else None
        if self.uncertainty == "none":
            sc = sc.replace(uncertainty=Uncertainty(enabled=False))
            seed = None
        elif self.uncertainty == "uniform":
            ss = np.random.SeedSequence(self.root_seed, spawn_key=(i,))
            seed = int(ss.generate_state(1, dtype=np.uint32)[0])
            sc = sc.replace(uncertainty=Uncertainty(enabled=True, seed=seed, bound=self.bound))
        changes: dict[str, Any] = {"method": self.method, "tolerance": self.tolerance, "record_dt_s": self.record_dt_s}
        if self.horizon_s is not None:
            changes["horizon_s"] = self.horizon_s
        if self.dt_s is not None:
            changes["dt_s"] = self.dt_s
        if self.stop_on_violation is not None:
            changes["stop_on_violation"] = self.stop_on_violation
        sc = sc.with_simulation(**changes)
        sc = sc.replace(id=f"{self.scenario.id}@{self.id}#{i}")
        if variant:
            pattern = variant if pattern == "scenario" else f"{pattern} {variant}"
        return Sample(i, sc, pattern, seed)

    def chunks(self) -> list[tuple[int, ...]]:
        """Sample indices grouped into tasks of ``chunk_size`` (a function of the plan only).

        Returns
        -------
        list of tuple of int
            Consecutive sample indices; the last chunk may be shorter.
        """
        n, size = self.samples, self.chunk_size
        return [tuple(range(k, min(k + size, n))) for k in range(0, n, size)]

    def controller(self, name: str) -> ControllerEntry:
        """The entry of a controller by name.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        ControllerEntry

        Raises
        ------
        InputError
            No controller of that name.
        """
        for c in self.controllers:
            if c.name == name:
                return c
        raise InputError(f"plan {self.id}: no controller {name!r}; controllers: {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the plan's controllers, in order."""
        return tuple(c.name for c in self.controllers)

    # ---- serialisation -----------------------------------------------------------------------------
    def resolved_mapping(self) -> dict[str, Any]:
        """Everything the plan runs, resolved (scenario and every configuration in full).

        Returns
        -------
        dict
            JSON-ready: id, description, samples, seeds, signs, uncertainty, overrides, chunk size,
            feasibility, the scenario mapping and ``controllers`` (name -> mapping). The ``[search]``
            table is not included.
        """
        return {
            "id": self.id,
            "description": self.description,
            "samples": self.samples,
            "root_seed": self.root_seed,
            "signs": {"mode": self.sign_mode, "patterns": [list(p) for p in self.patterns]},
            "uncertainty": {"distribution": self.uncertainty, "bound": self.bound},
            "horizon_s": self.horizon_s,
            "dt_s": self.dt_s,
            "method": self.method,
            "tolerance": self.tolerance,
            "record_dt_s": self.record_dt_s,
            **({} if self.stop_on_violation is None else {"stop_on_violation": self.stop_on_violation}),
            "variants": [{"name": n, **dict(o)} for n, o in self.variants],
            "chunk_size": self.chunk_size,
            "feasibility": self.feasibility,
            "scenario": self.scenario.to_mapping(),
            "controllers": {c.name: c.config.to_mapping() for c in self.controllers},
        }

    def fingerprint(self) -> str:
        """Hash of the resolved plan and of the contents of the files it reads (parameter files, plug-in sources):
        an output folder belongs to exactly one plan, and editing a vehicle file makes a different plan.

        Returns
        -------
        str
            16 hex digits of the SHA-256 of :meth:`resolved_mapping` (plus, if the plan reads files, their roles
            and content hashes; not their paths, so a moved folder still resumes).
        """
        r = self.resolved_mapping()
        if self.files:
            r["files"] = {f.role: f.sha256 for f in self.files}
            r = _paths_as_contents(r, {_same_file_key(f.path): f.sha256 for f in self.files})
        text = json.dumps(r, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @classmethod
    def from_mapping(cls, t: Any, where: str = "plan", base_dir: Path | None = None) -> CampaignPlan:
        """Validate a plan mapping (see the module docstring for the schema).

        Parameters
        ----------
        t : mapping
            The plan.
        where : str
            Name of the mapping in error messages.
        base_dir : Path, optional
            Folder against which relative scenario, configuration and plug-in paths are resolved.

        Returns
        -------
        CampaignPlan

        Raises
        ------
        InputError
            Unknown fields, invalid values or names, duplicate controller names, or no controller.
        """
        source = dict(v.table(where, t))
        t = v.validate(where, source, PLAN_FIELDS)
        sc = _scenario_from(t["scenario"], where, base_dir)
        if not isinstance(t["controllers"], list):
            raise InputError(f"{where}.controllers: expected a list of preset names, files or tables")
        entries = [_entry_from(spec, f"{where}.controllers[{k}]", base_dir) for k, spec in enumerate(t["controllers"])]
        if not isinstance(t["grid"], list):
            raise InputError(f"{where}.grid: expected an array of tables [[grid]]")
        for k, g in enumerate(t["grid"]):
            entries += _grid_entries(k, g, f"{where}.grid[{k}]")
        for k, e in enumerate(entries):
            v.label(f"{where}.controllers[{k}].name", e.name)
        names = [e.name for e in entries]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"{where}.controllers: names must be unique; repeated: {', '.join(dup)}")
        search = None if t["search"] is None else _search_from(t["search"], f"{where}.search", base_dir)
        if not entries and search is None:
            raise InputError(f"{where}.controllers: the plan lists no controller")
        signs = v.validate(f"{where}.signs", t["signs"], SIGNS_FIELDS)
        mode = signs["mode"]
        patterns: tuple[tuple[int, ...], ...] = ()
        if mode != "scenario":
            n, accepted = (2, (0, 1)) if mode == "faults" else (4, (1, -1))
            raw = signs["patterns"]
            if raw is None:
                raw = [list(p) for p in (FAULT_PATTERNS if mode == "faults" else DESIGN_PATTERNS)]
            if len(raw) > 2**n:
                raise InputError(f"{where}.signs.patterns: {len(raw)} patterns (accepted: at most the {2**n} distinct "
                                 f"patterns of mode {mode!r})")  # fmt: skip
            patterns = tuple(tuple(v.vector(f"{where}.signs.patterns[{k}]", p, n, lambda f, x: v.choice(f, x, accepted)))
                             for k, p in enumerate(raw))  # fmt: skip
            if not patterns:
                raise InputError(f"{where}.signs.patterns: give at least one pattern")
            twice = next((p for k, p in enumerate(patterns) if p in patterns[:k]), None)
            if twice is not None:
                raise InputError(f"{where}.signs.patterns: {list(twice)} is given twice (accepted: distinct patterns; "
                                 "a pattern given twice would fly the same samples twice)")  # fmt: skip
        unc = v.validate(f"{where}.uncertainty", t["uncertainty"], UNCERTAINTY_FIELDS)
        n_var = len(t["variants"]) if isinstance(t["variants"], list) else 0
        if max(1, len(patterns)) * max(1, n_var) > MAX_SAMPLES:  # counted before any variant is built
            raise InputError(f"{where}: {max(1, len(patterns))} sign patterns x {n_var} variants = "
                             f"{max(1, len(patterns)) * n_var} combinations (accepted: at most {MAX_SAMPLES}); "
                             "give fewer")  # fmt: skip
        variants = _parse_variants(t["variants"], sc, f"{where}.variants")
        samples = t["samples"] if t["samples"] is not None else max(1, len(patterns)) * max(1, len(variants))
        plan = cls(
            id=t["id"],
            description=t["description"],
            scenario=sc,
            controllers=tuple(entries),
            samples=samples,
            root_seed=t["root_seed"],
            sign_mode=mode,
            patterns=patterns,
            uncertainty=unc["distribution"],
            bound=unc["bound"],
            horizon_s=t["horizon_s"],
            dt_s=t["dt_s"],
            method=t["method"],
            tolerance=t["tolerance"],
            record_dt_s=t["record_dt_s"],
            stop_on_violation=t["stop_on_violation"],
            variants=variants,
            chunk_size=t["chunk_size"],
            feasibility=t["feasibility"],
            search=search,
            source=source,
        )
        plan.sample(0)  # validates the per-sample scenario (e.g. the horizon override)
        return plan

    @classmethod
    def from_resolved(cls, r: dict[str, Any]) -> CampaignPlan:
        """Rebuild a plan from :meth:`resolved_mapping` (e.g. from a campaign folder's ``plan.json``).

        Parameters
        ----------
        r : dict
            A mapping written by :meth:`resolved_mapping`.

        Returns
        -------
        CampaignPlan
            The same samples and controllers (plug-ins are loaded again from their specs).
        """
        where = f"{v.brief(r.get('id', 'plan')) if isinstance(r, dict) else 'plan'} (resolved)"
        try:
            t: dict[str, Any] = {
                k: r[k] for k in ("id", "description", "samples", "root_seed", "chunk_size", "feasibility") if k in r
            }
            for k in ("horizon_s", "dt_s", "method", "tolerance", "record_dt_s", "stop_on_violation"):
                if r.get(k) is not None:
                    t[k] = r[k]
            if r.get("variants"):
                t["variants"] = r["variants"]
            t["signs"] = {"mode": r["signs"]["mode"]}
            if r["signs"]["mode"] != "scenario":
                t["signs"]["patterns"] = r["signs"]["patterns"]
            t["uncertainty"] = dict(r["uncertainty"])
            t["scenario"] = r["scenario"]
            t["controllers"] = [cfg["plugin"] if "plugin" in cfg else {**_regrouped(cfg), "name": name, "base": "pca"}
                                for name, cfg in r["controllers"].items()]  # fmt: skip
        except (KeyError, TypeError, AttributeError, ValueError) as exc:  # a hand-edited or foreign manifest
            raise InputError(f"{where}: not a resolved plan hfvlab wrote ({type(exc).__name__}: {v.brief(str(exc))}); "
                             "accepted: the plan of a campaign folder as hfvlab campaign run writes it") from None  # fmt: skip
        return cls.from_mapping(t, where=where)

    def with_changes(self, **changes: Any) -> CampaignPlan:
        """A copy with some fields changed (e.g. ``samples``, ``horizon_s``).

        Parameters
        ----------
        **changes
            Fields of :class:`CampaignPlan` (not validated again).

        Returns
        -------
        CampaignPlan
        """
        return replace(self, **changes)


@dataclass(frozen=True)
class CarriedFile:
    """A file a plan's runs read, carried with the plan (so that a worker needs no shared filesystem).

    Attributes
    ----------
    role : str
        What reads it: ``scenario.params``, ``variants[NAME].params`` or ``controllers[NAME]`` (a plug-in).
    path : str
        The path as the plan names it (a relative path is read from the working folder).
    sha256 : str
        16 hex digits of the SHA-256 of its bytes.
    text : str
        Its contents.
    """

    role: str
    path: str
    sha256: str
    text: str

    def local_path(self) -> str:
        """``path`` when it holds these contents here, else a copy in the local cache (written once)."""
        from ..files import local_copy

        return local_copy(self.path, self.text)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _param_file(spec: Any) -> str | None:
    """The file of a parameter-set spec (``PATH``, ``PATH:NAME``) as written, or None for a built-in name."""
    if not isinstance(spec, str):
        return None
    path = spec if Path(spec).exists() else spec.partition(":")[0]
    return path if Path(path).is_file() else None


def _carried_files(plan: CampaignPlan) -> tuple[CarriedFile, ...]:
    """The parameter files and plug-in sources the runs of ``plan`` read, with their contents."""
    from ..control.plugin import ControllerPlugin

    found: list[tuple[str, str]] = []
    f = _param_file(plan.scenario.params)
    if f is not None:
        found.append(("scenario.params", f))
    for name, overrides in plan.variants:
        f = _param_file(dict(overrides).get("params"))
        if f is not None:
            found.append((f"variants[{name}].params", f))
    out = []
    for role, path in found:
        data = Path(path).read_bytes()
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{role}: {path} is not a UTF-8 text file") from None
        out.append(CarriedFile(role, path, _sha(data), text))
    for c in plan.controllers:  # a plug-in carries its own source (read when it was loaded); listed for the hash
        carried = c.config.carried_source() if isinstance(c.config, ControllerPlugin) else None
        if carried is not None:
            out.append(CarriedFile(f"controllers[{c.name}]", carried[0], _sha(carried[1].encode()), carried[1]))
    return tuple(out)


def scenario_with(sc: Scenario, overrides: dict[str, Any], where: str = "variant") -> Scenario:
    """``sc`` with dotted keys of its TOML schema replaced (``"initial.omega"``, ``"reference.h.target"``).

    Parameters
    ----------
    sc : Scenario
        The base scenario.
    overrides : dict
        Dotted key of :meth:`Scenario.to_mapping` -> value (lists for vectors).
    where : str
        Name used in error messages.

    Returns
    -------
    Scenario
        Validated like a scenario file.

    Raises
    ------
    InputError
        A key that is not a field of the scenario, or a value it does not accept.
    """
    m = sc.to_mapping(complete=True)  # every table, so that any field can be overridden
    for key, val in overrides.items():
        parts = key.split(".")
        node = m
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise InputError(f"{where}: {key!r} is not a field of the scenario (no table {part!r})")
            node = node[part]
        node[parts[-1]] = val  # an unknown field is refused by Scenario.from_mapping, naming it
    try:
        return Scenario.from_mapping(m, where=where)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def _parse_variants(raw: Any, sc: Scenario, where: str) -> tuple[tuple[str, tuple[tuple[str, Any], ...]], ...]:
    if not isinstance(raw, list):
        raise InputError(f"{where}: expected a list of tables ([[variants]] with a name and dotted scenario keys)")
    out: list[tuple[str, tuple[tuple[str, Any], ...]]] = []
    for k, item in enumerate(raw):
        tab = dict(v.table(f"{where}[{k}]", item))
        name = v.string(f"{where}[{k}].name", tab.pop("name", ""))
        if name:
            v.label(f"{where}[{k}].name", name)
        if not name or name in {n for n, _ in out}:
            raise InputError(f"{where}[{k}].name = {name!r}: give each variant a unique, non-empty name")
        scenario_with(sc, tab, where=f"{where}[{name}]")  # validated once here
        out.append((name, tuple(sorted(tab.items()))))
    return tuple(out)


def load_plan(spec: str | Path) -> CampaignPlan:
    """A built-in plan by id, or a plan TOML file.

    Parameters
    ----------
    spec : str or Path
        A built-in plan id (``hfvlab campaign list``) or a TOML path; relative paths inside a file are
        resolved against its folder.

    Returns
    -------
    CampaignPlan

    Raises
    ------
    InputError
        Unknown id, invalid TOML or an invalid plan.
    """
    from .builtin import BUILTIN_PLANS

    text = str(spec)
    if text in BUILTIN_PLANS:
        return CampaignPlan.from_mapping(BUILTIN_PLANS[text](), where=text)
    path = Path(text)
    if not path.exists():
        shown = ", ".join(list(BUILTIN_PLANS)[:6])
        raise InputError(f"unknown campaign plan {v.brief(text)}; built-in: {shown}, ... ({len(BUILTIN_PLANS)} plans: "
                         "hfvlab campaign list), or a TOML file")  # fmt: skip
    data = v.read_toml(path, "campaign plan")
    return CampaignPlan.from_mapping(data, where=path.name, base_dir=path.parent)
