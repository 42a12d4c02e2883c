"""``hfvlab reproduce``: the paper's Section V, as printed and as reproducible, with figures and a report.

Runs (D24): the as-printed configuration (``paper-v1`` with ``pca``, ``ccb``, ``cub`` and Fig. 7's two
cases), the reproduction configuration (``paper-repro-v1`` with ``pca-repro``, ``ccb-repro``,
``cub-repro`` and its two cases, a dt/2 check, an undisturbed variant) and the extension beyond the paper
(``pca-search``, the supervisory sign search, on the same runs); the sign-pattern, Monte Carlo and
ablation campaigns of both configurations; and the cases every configuration must fly with its directions
unknown (fault patterns, omega(0) grid, manoeuvres, Monte Carlo, 1000 s), the ablation of each adaptive part
and of each deviation, the altitude-gain sweep, and the re-verification of the searched presets.
Writes Figs. 4-7 (and the as-printed failures), Table I (ours and the paper's), ``report.md`` and a
self-contained ``report.html``. Every run is cached under ``DIR/runs`` by a content hash of its
scenario, configuration and the package version; campaigns resume from ``DIR/campaigns``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from .. import __version__
from ..campaigns.builtin import HELD_OUT
from ..control.config import ControllerConfig
from ..control.plugin import ControllerPlugin, load_plugin
from ..control.presets import preset
from ..errors import InputError
from ..files import atomic_write_text, check_writable
from ..plant.perturbations import Disturbance
from ..scenarios.registry import scenario
from ..scenarios.scenario import Scenario
from ..sim.cache import code_fingerprint
from ..sim.result import SimulationResult
from .record import CHECK_MAX, CHECK_SHARE, Recorded, say, write_record

__all__ = ["RunSpec", "reproduction_runs", "reproduce", "verify_search", "search_plan", "judge_search", "PRINTED", "REPRO", "EXTENSION", "DIRECTIONS"]

PRINTED = "as printed"
REPRO = "reproduction"
EXTENSION = "extension"
DIRECTIONS = "directions"
CAMPAIGNS = {
    PRINTED: ("signs-full-v1", "signs-design-v1", "mc-uncertainty-v1", "ablation-v1"),
    REPRO: ("signs-full-repro-v1", "signs-design-repro-v1", "mc-uncertainty-repro-v1", "ablation-repro-v1"),
    DIRECTIONS: (
        "directions-v1",
        "omega-grid-v1",
        "omega-grid-magnitude-v1",
        "signs-design-directions-v1",
        "manoeuvres-v1",
        "floor-v1",
        "tracking-v1",
        "mc-directions-v1",
        "mc-directions-fresh-v2",
        "mc-guard-ablation-v3",
        "mc-directions-fresh-v3",
        "long-horizon-v1",
        "ablation-directions-v2",
        "deviations-v1",
        "pareto-altitude-v1",
        "baselines-v1",
        *HELD_OUT,
    ),
}
"""Plan ids by group: the as-printed and reproduction configurations (PCA, CCB, CUB), and the cases every
configuration must fly with the directions unknown (``pca-repro-v1``, ``pca-repro``, ``pca-search``,
``pca-guarded``)."""
ELEVATOR_GAINS = (1e-3, 1e-2, 0.1, 1.0, 3.0, 10.0, 30.0, 100.0, 1e3)
"""gamma_4 of the elevator sweep (the paper's Nussbaum adaptation of the elevator channel, pca-repro otherwise)."""
ELEVATOR_HORIZON_S = 10.0
_EXPECTED = {
    PRINTED: "failed_runs counts the runs that leave a box or diverge; as printed nearly all do (the printed design "
    "fails its own scenario within 2 s, the report says why)",
    REPRO: "the paper's mechanism re-tuned and the tuned baselines: runs with the elevator's direction wrong fail, and "
    "CUB fails with a reversed actuator, as expected",
    DIRECTIONS: "every case with the directions unknown, the ablations and the sweeps: the ablations and sweeps fail "
    "by design, pca-repro-v1 and pca-repro where the elevator's direction is wrong",
}
"""One line per campaign group for the progress output: which failures to expect (the report has the numbers)."""
SEARCHED = ("pca-repro", "pca-search", "cub-known", "ccb-repro", "pca-track")
"""Presets chosen by ``hfvlab search`` (``data/searches``): ``reproduce`` re-verifies them, it does not search."""


@dataclass(frozen=True)
class RunSpec:
    """One run of the reproduction: a key, its role, the scenario and the controller.

    Attributes
    ----------
    key : str
        Unique key, e.g. ``"repro/pca"``, ``"ablation/without l_Q"``.
    configuration : str
        ``PRINTED``, ``REPRO`` or ``EXTENSION``.
    role : str
        ``main``, ``case1``, ``case2``, ``undisturbed``, ``numerics``, ``ablation``, ``elevator``, ``tracking`` or
        ``floor``.
    scenario : Scenario
        The scenario flown.
    controller : ControllerConfig or ControllerPlugin
        The configuration flown (the floor is a plug-in).
    """

    key: str
    configuration: str
    role: str
    scenario: Scenario
    controller: ControllerConfig | ControllerPlugin

    def content_hash(self) -> str:
        """Hash of the run's scenario, configuration, package version and code (the cache key).

        Returns
        -------
        str
            16 hex digits.
        """
        text = json.dumps([self.scenario.to_mapping(), self.controller.to_mapping(), __version__, code_fingerprint()],
                          sort_keys=True)  # fmt: skip
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def reproduction_runs(horizon: float | None = None) -> list[RunSpec]:
    """Every individual run of the reproduction (the campaigns come on top).

    Parameters
    ----------
    horizon : float, optional
        Shorten every run to this horizon [s].

    Returns
    -------
    list of RunSpec
        The as-printed runs, the reproduction runs (``pca-repro``, ``ccb-repro``, ``cub-repro``) with their
        undisturbed and dt/2 variants, the extension's runs (``pca-search``), the recommended preset's
        (:data:`hfvlab.control.presets.RECOMMENDED`) and the seed-0 ablations.
    """

    def sc(sid: str) -> Scenario:
        s = scenario(sid)
        return s.with_simulation(horizon_s=horizon) if horizon is not None else s

    runs: list[RunSpec] = []
    for name in ("pca", "ccb", "cub"):
        runs.append(RunSpec(f"printed/{name}", PRINTED, "main", sc("paper-v1"), preset(name)))
    runs.append(RunSpec("printed/case1", PRINTED, "case1", sc("paper-case1-v1"), preset("pca")))
    runs.append(RunSpec("printed/case2", PRINTED, "case2", sc("paper-case2-v1"), preset("pca")))
    for name in ("pca", "ccb", "cub"):
        runs.append(RunSpec(f"repro/{name}", REPRO, "main", sc("paper-repro-v1"), preset(f"{name}-repro")))
    runs.append(RunSpec("repro/case1", REPRO, "case1", sc("paper-repro-case1-v1"), preset("pca-repro")))
    runs.append(RunSpec("repro/case2", REPRO, "case2", sc("paper-repro-case2-v1"), preset("pca-repro")))
    undisturbed = sc("paper-repro-v1").replace(id="paper-repro-v1/undisturbed", disturbance=Disturbance(enabled=False))
    runs.append(RunSpec("repro/pca-undisturbed", REPRO, "undisturbed", undisturbed, preset("pca-repro")))
    half = sc("paper-repro-v1").with_simulation(dt_s=5e-4)
    runs.append(RunSpec("repro/pca-dt-half", REPRO, "numerics", half, preset("pca-repro")))
    runs.append(RunSpec("ablation/without seed", REPRO, "ablation", sc("paper-v1"), preset("pca-repro")))
    # the paper's mechanism against the elevator's wrong sign: the Nussbaum adaptation gain gamma_4 swept over six
    # decades, with the elevator reversed (N_4(omega_4(0)) of the right sign) and not reversed (wrong sign)
    from ..scenarios.scenario import Faults

    base = sc("paper-repro-v1").with_simulation(horizon_s=min(horizon or ELEVATOR_HORIZON_S, ELEVATOR_HORIZON_S))
    for g4 in ELEVATOR_GAINS:
        cfg = preset("pca-repro")
        cfg = cfg.with_options(nussbaum_gain=(*cfg.nussbaum_gain[:3], g4), name=f"pca-repro gamma4={g4:g}")
        for de_rev, what in ((True, "right"), (False, "wrong")):
            s_ = base.replace(id=f"paper-repro-v1/elevator-{what}",
                              faults=Faults(Phi_reversed=True, de_reversed=de_rev, t_s=base.faults.t_s))  # fmt: skip
            runs.append(RunSpec(f"elevator/{what} gamma4={g4:g}", REPRO, "elevator", s_, cfg))
    ext = preset("pca-search")
    runs.append(RunSpec("extension/pca", EXTENSION, "main", sc("paper-repro-v1"), ext))
    runs.append(RunSpec("extension/case1", EXTENSION, "case1", sc("paper-repro-case1-v1"), ext))
    runs.append(RunSpec("extension/case2", EXTENSION, "case2", sc("paper-repro-case2-v1"), ext))
    runs.append(RunSpec("extension/pca-undisturbed", EXTENSION, "undisturbed", undisturbed, ext))
    runs.append(RunSpec("extension/without seed", EXTENSION, "ablation", sc("paper-v1"), ext))
    # the recommended preset on the same runs: its column of the report's verdicts
    from ..control.presets import RECOMMENDED

    rec = preset(RECOMMENDED)
    runs.append(RunSpec("recommended/pca", EXTENSION, "main", sc("paper-repro-v1"), rec))
    runs.append(RunSpec("recommended/case1", EXTENSION, "case1", sc("paper-repro-case1-v1"), rec))
    runs.append(RunSpec("recommended/case2", EXTENSION, "case2", sc("paper-repro-case2-v1"), rec))
    runs.append(RunSpec("recommended/pca-undisturbed", EXTENSION, "undisturbed", undisturbed, rec))
    # the tracking configuration and the known-model floor on Section V, for Fig. 4 and Table I
    from ..campaigns.builtin import FLOOR, TRACKING

    runs.append(RunSpec(f"extension/{TRACKING}", EXTENSION, "tracking", sc("paper-repro-v1"), preset(TRACKING)))
    runs.append(RunSpec("extension/floor-known", EXTENSION, "floor", sc("paper-repro-v1"), load_plugin(FLOOR)))
    return runs


def _folder(spec: RunSpec, cache: Path) -> Path:
    return cache / f"{spec.key.replace('/', '__').replace(' ', '_')}-{spec.content_hash()}"


def _load(spec: RunSpec, cache: Path) -> SimulationResult | None:
    """The saved result of ``spec``, or None (an unreadable one is removed)."""
    folder = _folder(spec, cache)
    if folder.exists():
        try:
            return SimulationResult.load(folder)
        except (OSError, KeyError, ValueError):
            shutil.rmtree(folder, ignore_errors=True)
    return None


def _fly_and_save(spec: RunSpec, cache: Path) -> str:
    """Fly ``spec`` and save its result under ``cache`` (a task of the embedded cluster: its workers share this
    machine's disk); returns the status."""
    from ..sim.simulate import simulate

    res = simulate(spec.scenario, spec.controller)
    res.save(_folder(spec, cache))
    return res.status.name


def _warm_plugins(controllers: list[Any]) -> None:
    """Compile (or load) the loops around plug-ins' steps for the methods the campaigns fly (``auto``, and RK4,
    which decides a flight the robustness study's accuracy-controlled step gives up): a 2 ms flight of
    ``paper-repro-v1`` each (a worker's task; the loops go to the disk cache, where the other worker loads them)."""
    from ..sim.simulate import simulate

    for c in controllers:
        for method in ("auto", "rk4"):
            simulate(scenario("paper-repro-v1"), c, horizon=2e-3, method=method)


def _plugins(plans: dict[str, Any]) -> list[Any]:
    """One plug-in per step function among the plans' controllers and the robustness study's."""
    from ..control.plugin import ControllerPlugin
    from ..studies.robustness import CONTROLLERS as STUDY_CONTROLLERS

    found: dict[Any, Any] = {}
    for plan in plans.values():
        for c in plan.controllers:
            if isinstance(c.config, ControllerPlugin):
                found.setdefault(type(c.config).step, c.config)
    from ..control.presets import resolve_controller

    for spec in STUDY_CONTROLLERS:
        c = resolve_controller(spec)
        if isinstance(c, ControllerPlugin):
            found.setdefault(type(c).step, c)
    return list(found.values())


def _individual_runs(specs: list[RunSpec], cache: Path, force: bool, results: dict[str, SimulationResult],
                     client: Any, progress: bool, plugins: Sequence[Any] = ()) -> int:  # fmt: skip
    """Fly (or load) every individual run into ``results``, on the embedded cluster's workers when there is one
    (compiling ``plugins``' loops on them meanwhile); returns how many came from the cache."""
    todo: list[RunSpec] = []
    for spec in specs:
        res = None if force else _load(spec, cache)
        if res is None:
            todo.append(spec)
        else:
            results[spec.key] = res
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(specs), initial=len(specs) - len(todo), unit="run", desc="reproduce: runs",
                   dynamic_ncols=True)  # fmt: skip
    if todo:
        from ..sim.simulate import ensure_compiled

        # the plug-ins' loops compile one after the other on a worker while this process compiles the family's
        # (three compilations at once on two cores would slow the family's, which everything else waits for)
        warming = [client.submit(_warm_plugins, list(plugins), pure=False)] if client is not None and plugins else []
        ensure_compiled()  # once here (announced), so the workers load the compiled loop from the disk cache
        for fut in warming:
            fut.result()
    if client is None:
        for spec in todo:
            status = _fly_and_save(spec, cache)
            if bar is not None:
                bar.set_postfix_str(f"{spec.key}: {status}", refresh=False)
                bar.update(1)
    else:
        from dask.distributed import as_completed

        futures = {client.submit(_fly_and_save, spec, cache, key=f"run-{spec.content_hash()}", pure=False): spec
                   for spec in todo}  # fmt: skip
        for fut in as_completed(list(futures), loop=client.loop):
            status = fut.result()
            if bar is not None:
                bar.set_postfix_str(f"{futures[fut].key}: {status}", refresh=False)
                bar.update(1)
    if bar is not None:
        bar.close()
    for spec in todo:
        res = _load(spec, cache)
        if res is None:  # pragma: no cover - written just now
            raise OSError(f"{_folder(spec, cache)}: the run's result was not saved")
        results[spec.key] = res
    return len(specs) - len(todo)


def _plan(plan_id: str, horizon: float | None, mc_samples: int | None) -> Any:
    """The plan ``plan_id``, shortened to ``horizon`` and (a Monte Carlo plan) cut to ``mc_samples``."""
    from ..campaigns.plan import CampaignPlan, load_plan

    plan = load_plan(plan_id)
    monte_carlo = mc_samples is not None and plan.uncertainty not in ("none", "scenario")  # it draws the coefficients
    if horizon is not None or monte_carlo:
        m = plan.resolved_mapping()
        if horizon is not None:
            m["horizon_s"] = horizon
        if monte_carlo:
            m["samples"] = mc_samples
        plan = CampaignPlan.from_resolved(m)
    return plan


@dataclass(frozen=True)
class Flying:
    """Where and how ``reproduce`` flies its plans.

    Attributes
    ----------
    out : Path
        Campaign folder (each plan resumes from ``out/<id>-<tag>``, the tag a hash of the plan and the code).
    serial : bool
        Fly in this process.
    progress : bool
        Show progress bars.
    scheduler : str, optional
        Address of a running Dask scheduler (None with ``serial``: an embedded local cluster per plan).
    cache : FlightCache, optional
        Flights made before, copied rather than flown again.
    """

    out: Path
    serial: bool
    progress: bool = False
    scheduler: str | None = None
    cache: Any = None

    def fly(self, plan: Any) -> Any:
        """Fly (or resume) the whole plan; returns its store."""
        from ..campaigns.run import run_campaign

        tag = hashlib.sha256((plan.fingerprint() + __version__ + code_fingerprint()).encode()).hexdigest()[:12]
        return run_campaign(plan, self.out / f"{plan.id}-{tag}",
                            serial=self.serial or (self.scheduler is None and plan.samples <= 16),
                            scheduler=self.scheduler, progress=self.progress, cache=self.cache)  # fmt: skip


def _recheck(plans: dict[str, Any], how: Flying, client: Any) -> dict[str, Any]:
    """Re-verify the committed table of every plan that has one on its seeded sample (all samples at once, on the
    embedded cluster's workers when there is one); returns plan id -> :class:`~hfvlab.reproduction.record.Recorded`
    for the tables that hold and :class:`~hfvlab.reproduction.record.Record` for those that do not."""
    import pandas as pd

    from ..campaigns.run import sample_rows
    from .record import check_sample, record_file, verify_rows

    committed: dict[str, pd.DataFrame] = {}
    for pid, p in plans.items():
        path = record_file(p)
        if not path.exists():
            continue
        try:
            committed[pid] = pd.read_parquet(path)
            if not {"sample", "controller", "wall_time_s"} <= set(committed[pid].columns):
                raise ValueError("no sample, controller or wall_time_s column")
        except Exception as exc:  # noqa: BLE001 - any unreadable file: the plan is flown whole instead
            committed.pop(pid, None)
            say(f"{pid}: its committed table data/record/{path.name} is unreadable ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0][:100] if str(exc) else ''}): flying the plan whole")  # fmt: skip
    todo = {pid: check_sample(plans[pid]) for pid in committed}
    if not todo:
        return {}
    # the check's flights are kept under out/checks, keyed by the committed file, the sample and the code: a second
    # run (an edited report) re-verifies from them without flying
    kept: dict[str, Path] = {}
    for pid, pairs in todo.items():
        key = record_file(plans[pid]).read_bytes() + repr(pairs).encode() + (__version__ + code_fingerprint()).encode()
        kept[pid] = how.out / "checks" / f"{pid}-{hashlib.sha256(key).hexdigest()[:16]}.parquet"
    rows: dict[str, list[dict[str, Any]]] = {pid: [] for pid in todo}
    for pid, path in kept.items():
        with contextlib.suppress(OSError, ValueError):
            rows[pid] = pd.read_parquet(path).to_dict("records") if path.exists() else []
    todo = {pid: pairs for pid, pairs in todo.items() if len(rows[pid]) != len(pairs)}
    for pid in todo:
        rows[pid] = []
    # one flight per task, the longest first (their committed wall times), so that no long one is left for the end
    cost = {pid: df.set_index(["sample", "controller"])["wall_time_s"].to_dict() for pid, df in committed.items()}
    jobs = sorted(((pid, i, c) for pid, pairs in todo.items() for i, c in pairs), key=lambda j: -cost[j[0]].get(j[1:], 0))
    alone = {(pid, c.name): plans[pid].with_changes(controllers=(c,)) for pid in todo for c in plans[pid].controllers}
    bar = None
    if how.progress and jobs:
        from tqdm import tqdm

        print(f"hfvlab: re-verifying the committed tables of {len(todo)} plans (data/record) by flying {len(jobs)} of "
              f"their {sum(len(committed[pid]) for pid in todo)} rows again (a seeded, stratified "
              f"{100 * CHECK_SHARE:g} %, at most {CHECK_MAX} per plan); a table that differs is flown whole",
              file=sys.stderr, flush=True)  # fmt: skip
        bar = tqdm(total=len(jobs), unit="flight", desc="reproduce: re-verify", dynamic_ncols=True)
    if client is None:
        for pid, i, c in jobs:
            rows[pid] += sample_rows(alone[(pid, c)], i)
            if bar is not None:
                bar.set_postfix_str(f"{pid} #{i} {c}", refresh=False)
                bar.update(1)
    else:
        from dask.distributed import as_completed

        futures = {client.submit(sample_rows, alone[(pid, c)], i, pure=False): (pid, i, c) for pid, i, c in jobs}
        for fut in as_completed(list(futures), loop=client.loop):
            pid, i, c = futures[fut]
            rows[pid] += fut.result()
            if bar is not None:
                bar.set_postfix_str(f"{pid} #{i} {c}", refresh=False)
                bar.update(1)
    if bar is not None:
        bar.close()
    from ..files import atomic_write

    for pid in todo:
        kept[pid].parent.mkdir(parents=True, exist_ok=True)
        atomic_write(kept[pid], partial(pd.DataFrame(rows[pid]).to_parquet, index=False))
    out: dict[str, Any] = {}
    for pid in kept:
        rec = verify_rows(pid, pd.DataFrame(rows[pid]), committed[pid])
        out[pid] = Recorded(plans[pid], committed[pid], record_file(plans[pid]), rec) if rec.verified else rec
    return out


@dataclass(frozen=True)
class SearchCheck:
    """A searched preset flown again on its last search stage's plan, against the recorded history.

    Attributes
    ----------
    preset : str
        The preset.
    stage : str
        The stage's plan file (``data/searches/<preset>/stage-N.toml``).
    rank : int
        The preset's row in the stage's history (the row whose searched parameters are the preset's).
    recorded_J, J : float
        Objective of that row, and of this flight.
    recorded_flown, flown, runs : int
        Runs flown to the horizon (recorded, now) and the plan's runs.
    """

    preset: str
    stage: str
    rank: int
    recorded_J: float
    J: float
    recorded_flown: int
    flown: int
    runs: int

    @property
    def verified(self) -> bool:
        """Same runs flown and the objective within 1e-6 (relative) of the recorded one."""
        return self.flown == self.recorded_flown and abs(self.J - self.recorded_J) <= 1e-6 * max(1.0, abs(self.J))


def _verify_robustness(out: Path, serial: bool, progress: bool, scheduler: str | None, full: bool) -> Any:
    """The committed robustness margins flown again (:func:`hfvlab.studies.robustness.verify_study`: each margin's
    bracket, every run of each margin with ``full``), cached like a campaign."""
    from ..studies.robustness import DATA_DIR, load_study, verify_study

    if not (DATA_DIR / "margins.csv").exists():
        return None  # no study committed
    load_study(DATA_DIR)  # a readable study, or a named error
    study = b"".join((DATA_DIR / n).read_bytes() for n in ("study.json", "margins.csv", "history.csv"))
    tag = hashlib.sha256(study + (__version__ + code_fingerprint()).encode()).hexdigest()[:12]
    return verify_study(DATA_DIR, out / f"robustness-verify-{tag}", serial=serial, scheduler=scheduler,
                        progress=progress, full=full)  # fmt: skip


def search_plan(name: str) -> tuple[Any, Any, dict[str, str]]:
    """The plan that re-verifies searched preset ``name``: its last search stage's plan with the preset alone.

    The preset's row of that stage's history is the one whose searched parameters (the ``param.*`` columns of
    ``ranked.csv``) equal the preset's values (to 1e-9, relative): usually rank 1; the preset file says why when
    it is not.

    Parameters
    ----------
    name : str
        A preset of :data:`SEARCHED`.

    Returns
    -------
    plan : CampaignPlan
        The stage's plan flying only the preset (no search).
    weight : (float or None, float or None)
        The stage's tail and IAE weights of the objective.
    row : dict
        The preset's row of the stage's history.

    Raises
    ------
    ValueError
        The preset is none of the history's configurations.
    """
    import csv as _csv
    from dataclasses import replace

    from ..campaigns.plan import ControllerEntry, load_plan
    from ..campaigns.search import param_value
    from ..control.presets import PRESET_DATA

    folder = PRESET_DATA.parent / "searches" / name
    stage = max(folder.glob("stage-*[0-9].toml"), key=lambda p: int(p.stem.split("-")[1]))
    cfg = preset(name)
    with (folder / f"{stage.stem}-ranked.csv").open() as fh:
        history = list(_csv.DictReader(fh))

    def same(r: dict[str, str]) -> bool:
        for col, text in r.items():
            if col.startswith("param."):
                want = param_value(cfg, col[len("param.") :])
                try:
                    if not math.isclose(float(text), float(want), rel_tol=1e-9, abs_tol=0.0):
                        return False
                except ValueError:
                    if text != str(want):
                        return False
        return True

    row = next((r for r in history if same(r)), None)
    if row is None:
        raise ValueError(
            f"preset {name!r} is none of the configurations of data/searches/{name}/{stage.name}'s history"
        )
    plan = load_plan(stage)
    weight = (plan.search.tail_weight, plan.search.iae_weight) if plan.search is not None else (None, None)
    plan = replace(plan, controllers=(ControllerEntry(name, cfg, name),), search=None)
    row["stage"] = f"data/searches/{name}/{stage.name}"
    return plan, weight, row


def judge_search(name: str, plan: Any, weight: Any, row: dict[str, str], rows: list[dict[str, Any]]) -> SearchCheck:
    """The :class:`SearchCheck` of preset ``name`` from the rows of its :func:`search_plan`."""
    from ..campaigns.search import objective

    J, flown, _, _ = objective(rows, plan, *weight)
    return SearchCheck(name, row["stage"], int(row["rank"]), float(row["J"]), J, int(row["flown"]), flown,
                       len(rows))  # fmt: skip


def verify_search(name: str, out: Path, serial: bool = False, progress: bool = False,
                  scheduler: str | None = None, cache: Any = None) -> SearchCheck:  # fmt: skip
    """Fly preset ``name`` on the plan of its last search stage and compare with its row of that stage's history
    (:func:`search_plan`, :func:`judge_search`).

    Parameters
    ----------
    name : str
        A preset of :data:`SEARCHED`.
    out : Path
        Campaign folder (resumable; keyed by the plan, the package version and the code).
    serial : bool
        Run in this process instead of on the embedded local Dask cluster.
    progress : bool
        Show a progress bar.
    scheduler : str, optional
        Address of a running Dask scheduler (default: an embedded local cluster of its own).
    cache : FlightCache, optional
        Flights made before (:class:`hfvlab.campaigns.run.FlightCache`), copied rather than flown again.

    Returns
    -------
    SearchCheck
    """
    from ..campaigns.run import run_campaign

    plan, weight, row = search_plan(name)
    tag = hashlib.sha256((plan.fingerprint() + __version__ + code_fingerprint()).encode()).hexdigest()[:12]
    store = run_campaign(plan, out / f"search-{name}-{tag}", serial=serial, scheduler=scheduler, progress=progress,
                         cache=cache)  # fmt: skip
    return judge_search(name, plan, weight, row, store.load().to_dict("records"))


_ASIDE = ".replaced.tmp-"


@contextlib.contextmanager
def _set_aside(out: Path, folders: Sequence[Path], active: bool) -> Iterator[None]:
    """With ``--force``, move ``folders`` (the runs and campaigns recorded before) aside by a rename, and put them
    back if the new computation fails or is interrupted (a disk that fills up half-way, a Ctrl-C): they are
    removed only once it has finished."""
    if not active:
        yield
        return
    aside = out / f"{_ASIDE}{os.getpid()}"
    aside.mkdir()
    moved = [f for f in folders if f.exists()]
    for f in moved:
        f.rename(aside / f.name)
    try:
        yield
    except BaseException:
        for f in folders:
            shutil.rmtree(f, ignore_errors=True)
        for f in moved:
            (aside / f.name).rename(f)
        shutil.rmtree(aside, ignore_errors=True)
        raise
    shutil.rmtree(aside, ignore_errors=True)


def _restore_set_aside(out: Path) -> None:
    """Put back what a ``--force`` run that was killed (no chance to restore) had set aside in ``out``: its half
    of a new computation is removed, as when it fails. A folder whose process still runs is left alone."""
    for aside in out.glob(f"{_ASIDE}*"):
        pid = aside.name[len(_ASIDE):]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        for kept in aside.iterdir():
            shutil.rmtree(out / kept.name, ignore_errors=True)
            kept.rename(out / kept.name)
        shutil.rmtree(aside, ignore_errors=True)
        say(f"{out}: restored the runs and campaigns that an interrupted `reproduce --force` had set aside")


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (on this machine)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


def reproduce(
    out_dir: str | Path = "hfvlab-results",
    *,
    force: bool = False,
    horizon: float | None = None,
    mc_samples: int | None = None,
    serial: bool = False,
    progress: bool = True,
    full: bool = False,
) -> dict[str, Path]:
    """Run the whole reproduction into ``out_dir`` and write its figures, Table I and report.

    Parameters
    ----------
    out_dir : path
        Output folder (default ``./hfvlab-results``).
    force : bool
        Recompute every run and campaign instead of reusing the cache.
    horizon : float, optional
        Shorten every run and campaign to this horizon [s] (for a quick look; the verdicts then speak of
        the shortened flights).
    mc_samples : int, optional
        Samples of the Monte Carlo campaigns (default: the plans' 200).
    serial : bool
        Run the campaigns in this process instead of on the embedded local Dask cluster.
    progress : bool
        Show progress bars.
    full : bool
        Fly every plan whole (instead of re-verifying its committed table, :mod:`hfvlab.reproduction.record`, on a
        seeded sample) and write the tables to ``out_dir/record`` (to commit as ``data/record``).

    Returns
    -------
    dict of str to Path
        The files written (figures, ``table1.csv``, ``table1.md``, ``report.md``, ``report.html``).

    Raises
    ------
    InputError
        A non-positive ``horizon`` or ``mc_samples``.
    """
    if horizon is not None and not (isinstance(horizon, int | float) and math.isfinite(horizon) and horizon > 0):
        raise InputError(f"reproduce.horizon = {horizon!r} is out of range: accepted (0, inf) s")
    if mc_samples is not None and mc_samples < 1:
        raise InputError(f"reproduce.mc_samples = {mc_samples!r} is out of range: accepted integers >= 1")
    out = Path(out_dir)
    cache = out / "runs"
    camp_dir = out / "campaigns"
    out.mkdir(parents=True, exist_ok=True)
    check_writable(out)  # a full disk is said before the first flight, whose result is the first file written
    _restore_set_aside(out)
    with _set_aside(out, (cache, camp_dir), force):
        return _reproduce(out, cache, camp_dir, force, horizon, mc_samples, serial, progress, full)


def _reproduce(out: Path, cache: Path, camp_dir: Path, force: bool, horizon: float | None, mc_samples: int | None,
               serial: bool, progress: bool, full: bool) -> dict[str, Path]:  # fmt: skip
    """The body of :func:`reproduce`, once its arguments are checked and its folder found writable."""
    cache.mkdir(parents=True, exist_ok=True)
    timings: dict[str, Any] = {}
    t0 = time.perf_counter()
    specs = reproduction_runs(horizon)
    results: dict[str, SimulationResult] = {}
    campaigns: dict[str, Any] = {}
    records: list[Any] = []  # the committed tables' re-verifications
    from ..campaigns.run import FlightCache

    flights = FlightCache()  # a flight or feasibility check two plans share is made once
    # one embedded cluster for the runs and every campaign: its workers import and load the compiled kernel once,
    # and even the small plans (the 1000 s flights, the ablations) use both cores
    with contextlib.ExitStack() as stack:
        address = None
        client = None
        if not serial:
            from ..campaigns.run import DaskExecutor

            executor = stack.enter_context(DaskExecutor(None, None))
            assert executor.cluster is not None  # started here, no scheduler given
            address = executor.cluster.scheduler_address
            client = executor.client
        plans = {pid: _plan(pid, horizon, mc_samples) for ids in CAMPAIGNS.values() for pid in ids}
        cached = _individual_runs(specs, cache, force, results, client, progress, _plugins(plans))
        timings["runs_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        how = Flying(camp_dir, serial, progress, address, flights)
        searches = {name: search_plan(name) for name in SEARCHED} if horizon is None else {}
        tables = {**plans, **{p.id: p for p, _, _ in searches.values()}}
        # the robustness re-verification flies on the same workers meanwhile (its own client, from a thread), so
        # that neither batch's last flights leave a worker idle
        from concurrent.futures import ThreadPoolExecutor

        side = stack.enter_context(ThreadPoolExecutor(1, thread_name_prefix="hfvlab-robustness"))
        robust_f = (side.submit(_verify_robustness, camp_dir, serial, progress, address, full)
                    if horizon is None and client is not None else None)  # fmt: skip
        checked = {} if full else _recheck(tables, how, client)
        for conf, plan_ids in CAMPAIGNS.items():
            if progress:  # what failed_runs means in the bars that follow
                print(f"hfvlab: campaigns, {conf}: {_EXPECTED[conf]}", file=sys.stderr, flush=True)
            for pid in plan_ids:
                plan = plans[pid]
                got = checked.get(pid)
                if isinstance(got, Recorded):
                    records.append(got.record)
                    campaigns[pid] = (conf, plan, got)
                    continue
                if got is not None:
                    records.append(got)
                    say(f"{pid}: the committed table differs from a new flight ({len(got.differing)} differences, "
                        f"first {got.differing[0]}): flying the whole plan")  # fmt: skip
                elif not full and horizon is None and mc_samples is None:
                    say(f"{pid}: no committed table for this plan (data/record): flying it whole")
                store = how.fly(plan)
                if full:
                    write_record(plan, store.load(), out / "record")
                campaigns[pid] = (conf, plan, store)
        checks = []
        for name, (plan, weight, row) in searches.items():
            got = checked.get(plan.id)
            if isinstance(got, Recorded):
                records.append(got.record)
                table = got.load()
            else:
                if got is not None:
                    records.append(got)
                    say(f"{plan.id}: the committed table of {name}'s search check differs from a new flight: flying "
                        "it whole")  # fmt: skip
                table = how.fly(plan).load()
                if full:
                    write_record(plan, table, out / "record")
            checks.append(judge_search(name, plan, weight, row, table.to_dict("records")))
        if robust_f is not None:
            robust = robust_f.result()
        else:
            robust = _verify_robustness(camp_dir, serial, progress, address, full) if horizon is None else None
    timings["campaigns_s"] = time.perf_counter() - t1
    timings["flights_copied"] = flights.hits
    if records:
        ok = [r for r in records if r.verified]
        bad = [r.plan for r in records if not r.verified]
        timings["record_note"] = (
            f"{len(ok)} of {len(tables)} plans (the searches' checks among them) read from their committed "
            f"tables (data/record): "
            f"{sum(r.total for r in ok)} rows, re-verified this run by flying {sum(r.rows for r in ok)} of them again (a "
            f"seeded, stratified {100 * CHECK_SHARE:g} %, at most {CHECK_MAX} per plan; every column equal to 1e-9)"
            + (f"; in {', '.join(bad)} a row differed and the whole plan was flown" if bad else "")
            + " (`hfvlab reproduce --full` flies every plan whole)")  # fmt: skip
        if progress:
            print(f"hfvlab: {timings['record_note']}", file=sys.stderr, flush=True)
    t2 = time.perf_counter()
    from .report import write_reproduction

    paths = write_reproduction(out, specs, results, campaigns, timings, cached, horizon, checks, robust)
    timings["report_s"] = time.perf_counter() - t2
    recorded = {r.plan: {"samples": list(r.samples), "rows": r.rows, "rows_committed": r.total,
                         "verified": r.verified, "differing": list(r.differing[:10])} for r in records}  # fmt: skip
    atomic_write_text(out / "timings.json", json.dumps({**timings, "cached_runs": cached, "runs": len(specs),
                                                        "package_version": __version__, "record": recorded},
                                                       indent=2) + "\n")  # fmt: skip
    return paths
