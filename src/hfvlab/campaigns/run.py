"""Run a campaign: serially in-process, on an embedded local Dask cluster, or on an existing one.

Tasks are chunks of samples (every controller flies each sample of its chunk); the compiled kernel
is loaded from Numba's disk cache once per worker. The client writes each finished chunk as one
Parquet part (:mod:`hfvlab.campaigns.store`), so an interrupted campaign resumes where it stopped and
a retried task (a lost worker) replaces its own part. Samples never raise: a sample that cannot be
flown is a row with its status and message.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import math
import os
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import InputError
from ..metrics import METRIC_KEYS, tail_rms
from .interrupts import INTERRUPTS, Interrupts
from .plan import CampaignPlan
from .store import LOCK_NAME, CampaignStore

__all__ = ["DaskExecutor", "FlightCache", "INTERRUPTS", "Interrupts", "flight_key", "feasibility_key", "run_campaign",
           "run_chunk", "sample_rows"]  # fmt: skip

CONNECT_TIMEOUT_S = 10
"""How long a client waits for an external scheduler before giving up [s]."""

_STATES = ("V", "h", "gamma", "alpha", "Q")
FEASIBILITY_FIELDS = ("feasible", "infeasible_signals", "alpha_needed_min_deg", "alpha_needed_max_deg",
                      "alpha_trim_start_deg", "feasibility_error")  # fmt: skip
"""The columns of a row that come from the sample's feasibility check (a function of its scenario alone)."""


def _content(sc: Any) -> dict[str, Any]:
    """A scenario's mapping without what names it (its id and description): what the flight depends on; a parameter
    file is named by its contents (a relative path means different files in different plans' folders)."""
    m = sc.to_mapping()
    m.pop("id", None)
    m.pop("description", None)
    path = Path(str(sc.params))
    if path.suffix == ".toml" and path.is_file():
        m["params"] = _file_sha(str(path.resolve()), path.stat().st_mtime_ns)
    return m


@functools.lru_cache(maxsize=64)
def _file_sha(path: str, mtime_ns: int) -> str:
    import hashlib

    return "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _digest(obj: Any) -> str:
    import hashlib

    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:24]


def flight_key(sc: Any, config: Any) -> str:
    """The content address of one flight: the sample's scenario and the configuration, without their names.

    Two plans that fly the same configuration on the same scenario (the same draw, fault pattern, references,
    integration settings) give the same key, whatever the plans, samples or controllers are called. A plug-in's key
    is empty (its code is not part of its mapping), so it is never taken from a cache.

    Parameters
    ----------
    sc : Scenario
        The sample's scenario (:meth:`CampaignPlan.sample`).
    config : ControllerConfig or ControllerPlugin
        The controller.

    Returns
    -------
    str
        24 hex digits, or ``""`` for a plug-in.
    """
    from ..control.config import ControllerConfig

    if not isinstance(config, ControllerConfig):
        return ""
    c = config.to_mapping()
    c.pop("name", None)
    return _digest(["flight", _content(sc), c, __version__])


def feasibility_key(sc: Any) -> str:
    """The content address of a sample's feasibility check (its scenario without names or integration settings
    other than the horizon, which is all the check reads of them).

    Parameters
    ----------
    sc : Scenario
        The sample's scenario.

    Returns
    -------
    str
        24 hex digits.
    """
    m = _content(sc)
    m["simulation"] = {"horizon_s": sc.simulation.horizon_s}
    return _digest(["feasibility", m, __version__])


class FlightCache:
    """Flights and feasibility checks already made, by content address, for the campaigns of one process.

    :func:`hfvlab.reproduction.reproduce.reproduce` flies many plans that share flights (the manoeuvre suite at scale 1 of the
    altitude sweep, the omega(0) grid's +-0.05 rows, the ablations' unchanged base rows) and draws (two plans on
    one root seed). The client keeps what each finished part holds and sends a chunk the rows it already knows;
    the worker copies them instead of flying (no shared filesystem needed). A row taken from the cache says so
    (``cached``), and keeps the wall time of the flight it copies.
    """

    def __init__(self) -> None:
        self.flights: dict[str, dict[str, Any]] = {}
        self.checks: dict[str, dict[str, Any]] = {}
        self.hits = 0

    def add(self, rows: list[dict[str, Any]]) -> None:
        """Remember the flights and checks of finished rows (the first copy of each key is kept)."""
        for r in rows:
            fk = r.get("flight_key") or ""
            if fk and fk not in self.flights and r.get("status") not in ("", "INVALID", "ERROR"):
                self.flights[fk] = {k: r[k] for k in _FLIGHT_FIELDS if k in r}
            ck = r.get("feasibility_key") or ""
            if ck and ck not in self.checks and "feasible" in r:
                self.checks[ck] = {k: r[k] for k in FEASIBILITY_FIELDS if k in r}

    def known(self, plan: CampaignPlan, chunk: int) -> dict[str, dict[str, Any]]:
        """What chunk ``chunk`` of ``plan`` can copy: flight and feasibility keys of its samples to their fields."""
        out: dict[str, dict[str, Any]] = {}
        if not self.flights and not self.checks:
            return out
        for i in plan.chunks()[chunk]:
            sc = plan.sample(i).scenario
            if plan.feasibility:
                ck = feasibility_key(sc)
                if ck in self.checks:
                    out[ck] = self.checks[ck]
            for entry in plan.controllers:
                fk = flight_key(sc, entry.config)
                if fk and fk in self.flights:
                    out[fk] = self.flights[fk]
        return out

    def count(self, rows: list[dict[str, Any]]) -> None:
        """Count the copies among finished rows."""
        self.hits += sum(1 for r in rows if r.get("cached"))


def sample_rows(plan: CampaignPlan, i: int, known: dict[str, dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Fly sample ``i`` of ``plan`` with every controller; one row per controller (never raises).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign.
    i : int
        Sample index.
    known : dict, optional
        Flights and feasibility checks already made (:class:`FlightCache`), by content address: a controller
        whose flight is known is not flown again, a known check not made again.

    Returns
    -------
    list of dict
        Per controller: sample identification, drawn Delta_i (``delta.<coefficient>``), feasibility
        columns (with ``plan.feasibility``), status, flown time [s], failure and first violation, the
        D22 metrics, box margins [ft/s, ft, deg, deg, deg/s] and the tail RMS errors [ft/s, ft].
    """
    from ..feasibility import check_feasibility
    from ..plant import load_parameters
    from ..plant.perturbations import draw_uncertainty
    from ..sim.simulate import simulate

    s = plan.sample(i)
    common: dict[str, Any] = {
        "campaign": plan.id,
        "sample": i,
        "pattern": s.pattern,
        "uncertainty_seed": -1 if s.uncertainty_seed is None else s.uncertainty_seed,
        "scenario_id": s.scenario.id,
        "package_version": __version__,
    }
    sc = s.scenario
    if sc.uncertainty.enabled:
        deltas = draw_uncertainty(load_parameters(sc.params), sc.uncertainty.seed, sc.uncertainty.bound)
        common.update({f"delta.{k}": d for k, d in deltas.items()})
    known = known or {}
    ck = feasibility_key(sc) if plan.feasibility else ""
    common["feasibility_key"] = ck
    if ck and ck in known:
        common.update(known[ck])
    elif plan.feasibility:
        try:
            rep = check_feasibility(sc, grid_dt=1.0)
            d = rep.as_dict()["signals"]
            common.update(
                feasible=rep.feasible,
                infeasible_signals=",".join(n for n, sig in d.items() if sig["time_outside_s"] > 0),
                alpha_needed_min_deg=rep.peak("alpha_deg")[0],
                alpha_needed_max_deg=rep.peak("alpha_deg")[1],
                alpha_trim_start_deg=rep.alpha_trim_start_deg,
            )
        except Exception as exc:  # noqa: BLE001 - a sample never raises
            common.update(feasible=False, infeasible_signals="inversion failed", alpha_needed_min_deg=math.nan,
                          alpha_needed_max_deg=math.nan, alpha_trim_start_deg=math.nan)  # fmt: skip
            common["feasibility_error"] = str(exc)
    rows = []
    horizon = sc.simulation.horizon_s
    for k, entry in enumerate(plan.controllers):
        fk = flight_key(sc, entry.config)
        row: dict[str, Any] = {**common, "controller": entry.name, "controller_index": k,
                               "config_json": json.dumps(entry.config.to_mapping(), sort_keys=True),
                               "flight_key": fk, "cached": False}  # fmt: skip
        if fk and fk in known:
            row.update(known[fk], cached=True)
            rows.append(_fill(row))
            continue
        try:
            res = simulate(sc, entry.config)
        except InputError as exc:
            row.update(status="INVALID", ok=False, failure_message=str(exc))
            rows.append(_fill(row))
            continue
        except Exception as exc:  # noqa: BLE001 - a sample never raises
            row.update(status="ERROR", ok=False, failure_message=f"{type(exc).__name__}: {exc}",
                       traceback=traceback.format_exc(limit=5))  # fmt: skip
            rows.append(_fill(row))
            continue
        f, fv = res.failure, res.first_violation
        row.update(
            status=res.status.name,
            ok=res.ok,
            t_end_s=res.t_end_s,
            flown_fraction=res.t_end_s / horizon,
            failure_time_s=f.time_s if f else math.nan,
            failure_channel=f.channel if f else "",
            failure_message=f.message if f else "",
            violation_time_s=fv.time_s if fv else math.nan,
            violation_channel=fv.channel if fv else "",
            wall_time_s=res.meta["wall_time_s"],
        )
        row.update({k2: res.metrics[k2] for k2 in METRIC_KEYS})
        for st in _STATES:
            row[f"margin_{st}_lower"] = res.margins[st]["lower"]
            row[f"margin_{st}_upper"] = res.margins[st]["upper"]
        window = min(50.0, horizon / 4)
        row["tail_window_s"] = window
        row["tail_rms_V"] = tail_rms(res.t, res["e_V"], horizon - window, horizon) if res.ok else math.nan
        row["tail_rms_h"] = tail_rms(res.t, res["e_h"], horizon - window, horizon) if res.ok else math.nan
        # RMS per 50 s window of a flight of at least 200 s (late growth shows as rising windows)
        edges = np.arange(0.0, horizon + 1e-9, 50.0) if res.ok and horizon >= 200.0 else np.zeros(0)
        for name in ("V", "h"):
            rms = [tail_rms(res.t, res[f"e_{name}"], a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]
            row[f"window_rms_{name}"] = json.dumps([float(f"{x:.4g}") for x in rms])
        rows.append(_fill(row))
    return rows


_FLIGHT_FIELDS = ("status", "ok", "t_end_s", "flown_fraction", "failure_time_s", "failure_channel", "failure_message",
                  "violation_time_s", "violation_channel", "wall_time_s", *METRIC_KEYS,
                  *(f"margin_{st}_{side}" for st in _STATES for side in ("lower", "upper")), "tail_window_s",
                  "tail_rms_V", "tail_rms_h", "window_rms_V", "window_rms_h")  # fmt: skip
"""The columns of a row that come from its flight (a function of the scenario and the configuration alone)."""


def _fill(row: dict[str, Any]) -> dict[str, Any]:
    """Give every row the same columns (so that parts concatenate into one table)."""
    defaults: dict[str, Any] = {
        "status": "", "ok": False, "t_end_s": math.nan, "flown_fraction": math.nan, "failure_time_s": math.nan,
        "failure_channel": "", "failure_message": "", "violation_time_s": math.nan, "violation_channel": "",
        "wall_time_s": math.nan, "tail_window_s": math.nan, "tail_rms_V": math.nan, "tail_rms_h": math.nan,
        "window_rms_V": "[]", "window_rms_h": "[]", "flight_key": "", "cached": False, "feasibility_key": "",
    }  # fmt: skip
    defaults.update({k: math.nan for k in METRIC_KEYS})
    for st in _STATES:
        defaults[f"margin_{st}_lower"] = math.nan
        defaults[f"margin_{st}_upper"] = math.nan
    return {**defaults, **row}


def run_chunk(plan: CampaignPlan, chunk: int, known: dict[str, dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Rows of every sample of chunk ``chunk`` (the unit of work of a Dask task).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign.
    chunk : int
        Index into :meth:`CampaignPlan.chunks`.
    known : dict, optional
        Flights and checks the chunk copies instead of making (:meth:`FlightCache.known`).

    Returns
    -------
    list of dict
        The rows of :func:`sample_rows` for each sample of the chunk.

    Raises
    ------
    PluginUnavailable
        A plug-in of the plan could not be loaded in this process (its rows would say nothing of the controller).
    """
    from ..control.plugin import PluginUnavailable, UnavailablePlugin

    for c in plan.controllers:  # a worker that cannot load a plug-in stores nothing and says why
        if isinstance(c.config, UnavailablePlugin):
            raise PluginUnavailable(c.config.message)
    plan = plan.on_this_machine()  # parameter files read from the copies the plan carries where they are not here
    rows: list[dict[str, Any]] = []
    for i in plan.chunks()[chunk]:
        rows.extend(sample_rows(plan, i, known))
    return rows


def _waited(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` run in a helper thread while the main thread waits for it, so that a Ctrl-C is raised in the main
    thread within 0.1 s, not once the flight returns (a serial chunk of a long flight lasts seconds).

    The wait is only as short as the flight lets it be: a compiled loop that holds the interpreter's lock (GIL) the
    whole flight keeps the main thread from running until it returns, as before; one compiled with ``nogil`` lets it
    run every 0.05 s. The flight a Ctrl-C leaves running is abandoned (its rows are never written) and ends with the
    process. Outside the main thread (a notebook's worker thread, a study's side thread) ``fn`` runs in place.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return fn(*args)
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - raised again in the main thread
            box["error"] = exc

    flight = threading.Thread(target=target, name="hfvlab-serial-flight", daemon=True)
    flight.start()
    while flight.is_alive():
        flight.join(0.1)
    if "error" in box:
        raise box["error"]
    return box["value"]


def _prewarm(plan: CampaignPlan) -> None:
    """Compile (or load) the kernel once in this process, so workers find it in the disk cache."""
    from ..control.config import ControllerConfig
    from ..sim.simulate import simulate

    sc = plan.sample(0).scenario.with_simulation(horizon_s=0.002, dt_s=1e-3)
    family = [c.config for c in plan.controllers if isinstance(c.config, ControllerConfig)]
    try:
        if family:  # a plug-in's own code never runs in the client (it may be what kills its worker)
            simulate(sc, family[0])
    except InputError:
        pass
    if plan.feasibility:
        from ..plant.trim import solve_inputs
        from ..sim.setup import plant_for

        try:
            solve_inputs(plant_for(sc).pack(), 7700.0, 88000.0)
        except InputError:
            pass


def run_campaign(
    plan: CampaignPlan,
    out_dir: str | Path,
    *,
    serial: bool = False,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: bool = True,
    on_part: Callable[[int], None] | None = None,
    cache: FlightCache | None = None,
) -> CampaignStore:
    """Run (or resume) ``plan`` into ``out_dir``.

    Parameters
    ----------
    plan : CampaignPlan
        The campaign (with at least one controller).
    out_dir : path
        Result folder; it must be new, or hold the same plan (then only missing chunks run).
    serial : bool
        Run in this process (no Dask).
    scheduler : str, optional
        Address of an existing Dask scheduler; default: an embedded local cluster sized to the machine.
    n_workers : int, optional
        Workers of the embedded cluster (default: one per CPU).
    progress : bool
        Show a progress bar (samples done, failures, time left).
    on_part : callable, optional
        Called with the chunk index after each part is written.
    cache : FlightCache, optional
        Flights and feasibility checks made before (by other plans): copied, not made again; this plan's rows
        (those already in the folder and those it flies) are added to it.

    Returns
    -------
    CampaignStore
        The result folder.

    Raises
    ------
    InputError
        A plan without controllers, a folder holding something else, or a folder another run holds.
    """
    if not plan.controllers:
        raise InputError(f"plan {plan.id} lists no controller to fly (a plan with only a [search] table runs with "
                         "`hfvlab search`)")  # fmt: skip
    store = CampaignStore(out_dir)
    fresh = not store.root.exists() or not any(store.root.iterdir())
    lock_file = store.root / LOCK_NAME
    lock_was_there = lock_file.exists()
    opened = False
    with INTERRUPTS.held():
        try:
            with store.lock():
                store.open_for(plan)
                opened = True
                if cache is not None and store.done_chunks():
                    cache.add(store.load().to_dict("records"))
                _fly(plan, store, serial, scheduler, n_workers, progress, on_part, cache)
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt):
                INTERRUPTS.stopping()
            if fresh and not store.done_chunks():  # nothing flown (an unreachable scheduler, Ctrl-C at the start)
                store.discard()
            elif not opened and not lock_was_there and "in use by" not in str(exc):
                with contextlib.suppress(OSError):  # a folder refused (another plan, a damaged manifest) keeps what
                    lock_file.unlink()  # it held: not the lock this run made in it
            raise
        INTERRUPTS.complete()
    return store


def _fly(plan: CampaignPlan, store: CampaignStore, serial: bool, scheduler: str | None, n_workers: int | None,
         progress: bool, on_part: Callable[[int], None] | None, cache: FlightCache | None = None) -> None:  # fmt: skip
    """Run the chunks of ``plan`` that ``store`` does not hold yet."""
    chunks = plan.chunks()
    todo = [k for k in range(len(chunks)) if k not in store.done_chunks()]
    if not todo:
        return
    left = set(todo)
    executor: DaskExecutor | None = None
    bar: _Progress | None = None

    def finished(k: int, rows: list[dict[str, Any]]) -> None:
        store.write_part(k, rows)
        left.discard(k)
        if not left:  # the campaign is complete: a Ctrl-C from now on no longer cuts it (nor its shutdown)
            INTERRUPTS.complete()
        if cache is not None:
            cache.add(rows)
            cache.count(rows)
        if bar is not None:
            bar.update(rows, len(chunks[k]))
        if on_part is not None:
            on_part(k)

    interrupted = False
    try:  # a Ctrl-C while the cluster starts or the kernel loads closes what was started, too
        executor = None if serial else DaskExecutor(scheduler, n_workers)  # an unreachable scheduler fails here, first
        bar = _Progress(plan, store, len(chunks) - len(todo), enabled=progress)
        _prewarm(plan)
        if executor is None:
            for k in todo:
                finished(k, _waited(run_chunk, plan, k, cache.known(plan, k) if cache is not None else None))
        else:
            _run_dask(plan, todo, finished, executor, cache)
    except KeyboardInterrupt:
        interrupted = True
        INTERRUPTS.stopping()  # a second Ctrl-C does not cut the clean-up
        raise
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            executor.close(fast=interrupted)


class DaskExecutor:
    """A Dask client: on an existing scheduler, or on an embedded local cluster sized to the machine.

    Use as a context manager; closes the client (and the cluster it started) on exit.

    The embedded cluster's event loop runs in a thread started with SIGINT blocked, so the worker processes it starts
    (which inherit the mask) never see a Ctrl-C: a terminal sends it to the whole process group, and a worker cut while
    it starts or closes prints its tracebacks over the command's one line. The client alone decides what an
    interruption does (:class:`Interrupts`); the workers are closed or killed by it.

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing scheduler; default: start a local cluster of processes.
    n_workers : int, optional
        Workers of the local cluster, one thread each (default: one per CPU).

    Raises
    ------
    InputError
        ``dask.distributed`` is not installed.
    """

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - dask is a dependency
            raise InputError(
                "running on Dask needs the 'distributed' package (pip install 'dask[distributed]')"
            ) from exc
        for name in ("distributed", "distributed.worker", "distributed.scheduler", "distributed.nanny"):
            logging.getLogger(name).setLevel(logging.ERROR)
        self.cluster: Any = None
        self._runner: Any = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, ValueError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s "
                                 f"({type(exc).__name__}: {str(exc).splitlines()[0][:120]})") from None  # fmt: skip
            return
        import multiprocessing

        self._before = {p.pid for p in multiprocessing.active_children()}
        made = self

        class _Cluster(LocalCluster):
            def __init__(self, *args: Any, **kwargs: Any) -> None:
                made.cluster = self  # known before it has started, to be closed if its start is interrupted
                super().__init__(*args, **kwargs)

        try:
            self._runner = _loop_without_sigint()
            # the embedded workers' own log stays quiet (a heartbeat racing the cluster's shutdown is no news): a
            # task's error reaches the client as its exception, a lost worker as a retry or KilledWorker
            _Cluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                     dashboard_address=":0", silence_logs=logging.CRITICAL, loop=self._runner.loop)  # fmt: skip
            self.client = Client(self.cluster, loop=self._runner.loop)
        except BaseException:  # a Ctrl-C while the cluster starts: what was started is stopped, not left to exit
            INTERRUPTS.stopping()
            self._abandon()
            raise

    def _workers(self) -> list[Any]:
        """The worker processes this executor started (children of this process, none before it)."""
        import multiprocessing

        return [p for p in multiprocessing.active_children() if p.pid not in getattr(self, "_before", set())]

    def _kill_workers(self) -> None:
        for p in self._workers():
            with contextlib.suppress(Exception):
                p.kill()

    def _abandon(self) -> None:
        """Stop a cluster whose start was interrupted: its workers killed, its loop stopped."""
        _quiet_logs()
        self._kill_workers()
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close(timeout=0.5)
        self._kill_workers()  # one that was being started while the others were killed
        if self.cluster is not None:
            self.cluster.shutdown_on_close = False  # closed as far as it goes: not again (and noisily) at exit
        self._stop_loop()

    def _stop_loop(self) -> None:
        if self._runner is not None:
            with contextlib.suppress(Exception):
                self._runner.stop(timeout=1.0)
            self._runner = None

    def close(self, fast: bool = False) -> None:
        """Close the client and the cluster it started.

        Parameters
        ----------
        fast : bool
            On an interruption: do not wait for running tasks or for the workers to finish (each part is written
            whole or not at all, so nothing is lost; the next run resumes).
        """
        if fast:
            _quiet_logs()  # the cancelled tasks are no news
            with contextlib.suppress(Exception):
                self.client.close(timeout=0.5)
            self._kill_workers()  # after the client (the cluster's close then waits for no worker: ~0.02 s)
            if self.cluster is not None:
                with contextlib.suppress(Exception):
                    self.cluster.close(timeout=0.5)
            self._kill_workers()
            self._stop_loop()
            return
        # a worker process takes 1-2 s to end (its interpreter unloads the compiled code): a Ctrl-C meanwhile kills it
        with INTERRUPTS.hurried_by(self._hurry):
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
            self._stop_loop()

    def _hurry(self) -> None:
        _quiet_logs()
        self._kill_workers()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.close(fast=exc_type is KeyboardInterrupt)


def _quiet_logs() -> None:
    for name in ("distributed", "distributed.scheduler", "distributed.client", "distributed.nanny", "asyncio",
                 "tornado.application"):  # fmt: skip
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _loop_without_sigint() -> Any:
    """A running Dask event loop (``distributed.utils.LoopRunner``) whose thread has SIGINT blocked.

    A thread inherits the signal mask of the thread that starts it, and a process that of the thread that starts it
    (kept across ``exec``): the threads the loop starts and the worker processes they spawn never receive a Ctrl-C.
    The main thread keeps receiving it.
    """
    import signal
    import threading
    from multiprocessing import resource_tracker

    from distributed.utils import LoopRunner

    runner = LoopRunner()
    if threading.current_thread() is not threading.main_thread():  # pragma: no cover - signals go to the main thread
        runner.start()
        return runner
    # started here: the first process a thread starts otherwise starts it, and unblocks SIGINT in that thread after
    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        runner.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
    return runner


def _run_dask(
    plan: CampaignPlan,
    todo: list[int],
    finished: Callable[[int, list[dict[str, Any]]], None],
    ex: DaskExecutor,
    cache: FlightCache | None = None,
) -> None:
    from dask.distributed import as_completed

    # The plan (a few kB) travels with each task rather than being scattered once: scattered data lives
    # only on workers, and a lost worker would cancel every task depending on it.
    fp = plan.fingerprint()
    futures = {ex.client.submit(run_chunk, plan, k, cache.known(plan, k) if cache is not None else None,
                                key=f"{plan.id}-{fp}-chunk-{k}", retries=2): k for k in todo}  # fmt: skip
    from distributed import KilledWorker

    # the runner's own client's loop: without it as_completed takes the current client's (a caller's own `with
    # Client(...)`), and a result lost with a killed worker is then awaited on two event loops
    for fut in as_completed(list(futures), loop=ex.client.loop):
        try:
            rows = fut.result()
        except KilledWorker as exc:  # a task that takes its workers down: say which, keep what was written
            raise InputError(f"chunk {futures[fut]} of {plan.id}: every worker that ran it died ({exc}); the parts "
                             "written so far stay (rerun to resume)") from None  # fmt: skip
        finished(futures[fut], rows)


class _Progress:
    """Samples done, failures and time left (tqdm on a terminal, nothing otherwise)."""

    def __init__(self, plan: CampaignPlan, store: CampaignStore, done_chunks: int, enabled: bool) -> None:
        self.total = plan.samples
        chunks = plan.chunks()
        done = sum(len(chunks[k]) for k in store.done_chunks() if k < len(chunks))
        self.failures = 0
        self.t0 = time.perf_counter()
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=done, unit="sample", desc=plan.id, dynamic_ncols=True)

    def update(self, rows: list[dict[str, Any]], n_samples: int) -> None:
        self.failures += sum(1 for r in rows if not r.get("ok"))
        if self.bar is not None:
            self.bar.set_postfix(failed_runs=self.failures, refresh=False)
            self.bar.update(n_samples)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
