"""Configuration search: quasi-random sampling of controller options and gains, then local refinement.

A plan with a ``[search]`` table names a base configuration and the parameters to vary::

    [search]
    base = "pca"
    initial = 32          # scrambled Sobol points (scipy.stats.qmc; rounded up to a power of two), plus the base
    refine = 40           # Nelder-Mead evaluations from the best point (scipy.optimize.minimize)
    keep = 5              # configurations written as TOML
    [search.parameters]
    "gains.gamma.kappa" = { low = 1.0, high = 100.0, scale = "log" }
    start = { choices = ["as_printed", "bumpless"] }

Every candidate flies every sample of the plan (its scenario, sign patterns and uncertainty draws).
The objective, minimised, is lexicographic in intent and encoded as one number::

    J = 10 * (runs not flown to the horizon) + sum over runs of (1 - fraction of the horizon flown)
        - (worst closest approach to a bound over all runs, as a fraction of the box width)
        + tail_weight * (mean tail RMS of h~ over the last ``tail_window_s``, in ft)
        + iae_weight * (mean IAE_h of the runs that flew, in ft s)

i.e. first fly everything, then keep away from the bounds, then track closely at the end
(``tail_weight`` = 1e-4 and ``iae_weight`` = 0 unless the ``[search]`` table says otherwise). Each
evaluation is cached in ``DIR/evals/`` (keyed by the configuration's hash), so an interrupted search
rerun with the same command replays the cached evaluations and continues.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tomli_w

from ..control.config import ControllerConfig
from ..control.presets import resolve_controller
from ..errors import InputError
from ..files import atomic_write, atomic_write_text
from .interrupts import INTERRUPTS
from .plan import CampaignPlan, ControllerEntry, _apply
from .run import DaskExecutor, sample_rows

__all__ = ["Candidate", "run_search", "objective", "margin_fraction", "param_value"]


@dataclass(frozen=True)
class Candidate:
    """An evaluated configuration.

    Attributes
    ----------
    config : ControllerConfig
        The configuration.
    params : dict
        Values of the searched parameters.
    J : float
        Objective (see :func:`objective`).
    runs, flown : int
        Runs evaluated and runs that flew the horizon.
    worst_margin : float
        Worst closest approach to a bound, as a fraction of the box width.
    tail_rms_h : float
        Mean tail RMS of h~ [ft].
    phase : {"initial", "refine"}
        Search phase that evaluated it.
    evaluation : int
        Its place in the order of evaluation, from 1 (the base is 1): the search's history is J against it.
    """

    config: ControllerConfig
    params: dict[str, Any]
    J: float
    runs: int
    flown: int
    worst_margin: float
    tail_rms_h: float
    phase: str
    evaluation: int = 0


def _config_hash(cfg: ControllerConfig) -> str:
    m = cfg.to_mapping()
    m.pop("name", None)
    m.pop("description", None)
    return hashlib.sha256(json.dumps(m, sort_keys=True).encode()).hexdigest()[:16]


def margin_fraction(row: dict[str, Any], plan: CampaignPlan) -> float:
    """The closest approach of one run to any bound, as a fraction of that box's width (0 for a failed run).

    Parameters
    ----------
    row : dict
        A row of :func:`hfvlab.campaigns.run.sample_rows`.
    plan : CampaignPlan
        Gives the box widths.

    Returns
    -------
    float
    """
    if not row.get("ok"):
        return 0.0
    worst = math.inf
    for n, (lo, hi) in zip(("V", "h", "gamma", "alpha", "Q"), plan.scenario.constraints.internal(), strict=True):
        k = math.pi / 180 if n in ("gamma", "alpha", "Q") else 1.0  # margins are stored in display units
        worst = min(worst, min(row[f"margin_{n}_lower"], row[f"margin_{n}_upper"]) * k / (hi - lo))
    return worst if math.isfinite(worst) else 0.0


def objective(rows: list[dict[str, Any]], plan: CampaignPlan, tail_weight: float | None = None,
              iae_weight: float | None = None) -> tuple[float, int, float, float]:  # fmt: skip
    """(J, runs flown, worst margin fraction, mean tail RMS h~ [ft]) of one candidate's rows.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`hfvlab.campaigns.run.sample_rows` for one configuration.
    plan : CampaignPlan
        Gives the box widths (and ``tail_weight``, ``iae_weight``, from its ``[search]`` table).
    tail_weight, iae_weight : float, optional
        Override the plan's ``tail_weight`` and ``iae_weight``.

    Returns
    -------
    J : float
        The objective of the module docstring (smaller is better).
    flown : int
        Runs that flew the horizon.
    worst : float
        Worst closest approach to a bound as a fraction of the box width (0 when a run failed).
    tail : float
        Mean tail RMS of h~ [ft] over the runs that flew.
    """
    flown = 0
    shortfall = 0.0
    worst = math.inf
    tails = []
    iaes = []
    for r in rows:
        ok = bool(r.get("ok"))
        flown += ok
        frac = r.get("flown_fraction")
        shortfall += 1.0 - (frac if isinstance(frac, float) and math.isfinite(frac) else 0.0)
        worst = min(worst, margin_fraction(r, plan))
        if ok and math.isfinite(r.get("tail_rms_h", math.nan)):
            tails.append(r["tail_rms_h"])
        if ok and math.isfinite(r.get("IAE_h", math.nan)):
            iaes.append(r["IAE_h"])
    worst = 0.0 if not math.isfinite(worst) else worst
    tail = float(np.mean(tails)) if tails else 0.0
    if tail_weight is None:
        tail_weight = plan.search.tail_weight if plan.search is not None else 1e-4
    if iae_weight is None:
        iae_weight = plan.search.iae_weight if plan.search is not None else 0.0
    J = 10.0 * (len(rows) - flown) + shortfall - worst + tail_weight * tail
    if iae_weight:  # a term of 0.0 would still round J differently from the searches before it existed
        J += iae_weight * (float(np.mean(iaes)) if iaes else 0.0)
    return J, flown, worst, tail


def param_value(cfg: ControllerConfig, key: str) -> Any:
    """The value in ``cfg`` of a searched parameter.

    Parameters
    ----------
    cfg : ControllerConfig
        The configuration.
    key : str
        A key of ``[search.parameters]``: an option (``"barrier"``), a gain (``"gains.h.kappa"``), a fuzzy
        setting (``"fuzzy.rules"``) or one channel of a per-channel option, counted from 1 (``"nussbaum_gain[2]"``).

    Returns
    -------
    Any
        As the configuration's mapping holds it (lists, not tuples).
    """
    m = cfg.to_mapping()
    if "[" in key:
        name, idx = key.rstrip("]").split("[")
        return m[name][int(idx) - 1]
    node: Any = m
    for part in key.split("."):
        node = node[part]
    return node


class _Space:
    """Maps the unit cube onto the searched parameters."""

    def __init__(self, params: dict[str, dict[str, Any]]) -> None:
        self.keys = list(params)
        self.spec = params

    @property
    def dim(self) -> int:
        return len(self.keys)

    def decode(self, u: np.ndarray) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, x in zip(self.keys, np.clip(u, 0.0, 1.0), strict=True):
            s = self.spec[k]
            if "choices" in s:
                out[k] = s["choices"][min(int(x * len(s["choices"])), len(s["choices"]) - 1)]
            elif s.get("scale", "log") == "log":
                out[k] = float(math.exp(math.log(s["low"]) + x * (math.log(s["high"]) - math.log(s["low"]))))
            else:
                out[k] = float(s["low"] + x * (s["high"] - s["low"]))
        return out

    def encode(self, cfg: ControllerConfig) -> np.ndarray:
        u = []
        for k in self.keys:
            s = self.spec[k]
            val = param_value(cfg, k)
            if "choices" in s:
                u.append((s["choices"].index(val) + 0.5) / len(s["choices"]) if val in s["choices"] else 0.5)
            elif s.get("scale", "log") == "log":
                u.append((math.log(max(val, 1e-300)) - math.log(s["low"])) / (math.log(s["high"]) - math.log(s["low"])))
            else:
                u.append((val - s["low"]) / (s["high"] - s["low"]))
        return np.clip(np.array(u, dtype=float), 0.0, 1.0)


def run_search(
    plan: CampaignPlan,
    out_dir: str | Path,
    *,
    serial: bool = False,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: bool = True,
) -> list[Candidate]:
    """Run the ``[search]`` of ``plan``; writes ``ranked.csv`` and ``configs/rank-NN.toml`` into ``out_dir``.

    Parameters
    ----------
    plan : CampaignPlan
        A plan with a ``[search]`` table.
    out_dir : str or Path
        Result folder (new, or holding the same search to resume).
    serial : bool
        Evaluate in this process (no Dask).
    scheduler : str, optional
        Address of an existing Dask scheduler; default: an embedded local cluster.
    n_workers : int, optional
        Workers of the embedded cluster.
    progress : bool
        Show a progress bar.

    Returns
    -------
    list of Candidate
        Every distinct configuration evaluated, best (smallest J) first.

    Raises
    ------
    InputError
        No ``[search]`` table, or a folder holding a different search.
    """
    if plan.search is None:
        raise InputError(f"plan {plan.id} has no [search] table")
    spec = plan.search  # its choices and ranges were checked against the base when the plan was read
    base = resolve_controller(spec.base)
    out = Path(out_dir)
    meta_path = out / "search.json"
    # the same search is the same plan, ranges and base configuration, wherever the base file lies
    fp = plan.fingerprint() + json.dumps({**spec.__dict__, "base": base.to_mapping()}, sort_keys=True, default=str)
    fp = hashlib.sha256(fp.encode()).hexdigest()[:16]
    if meta_path.exists() or meta_path.is_symlink():  # checked before anything is written into the folder
        if _read_meta(meta_path).get("fingerprint") != fp:
            raise InputError(f"output folder {out} holds a different search; choose another --out")
    fresh = not meta_path.exists() and not (out / "evals").exists()
    try:
        (out / "evals").mkdir(parents=True, exist_ok=True)
        atomic_write_text(meta_path, json.dumps({"fingerprint": fp, "plan": plan.id, "search": spec.__dict__},
                                                indent=2, default=str) + "\n")  # fmt: skip
        return _search(plan, spec, base, out, serial, scheduler, n_workers, progress)
    except BaseException:
        if fresh and not any((out / "evals").glob("*.parquet")):  # nothing evaluated: nothing of it is left
            with contextlib.suppress(OSError):
                meta_path.unlink()
            with contextlib.suppress(OSError):
                (out / "evals").rmdir()
        raise


def _search(plan: CampaignPlan, spec: Any, base: Any, out: Path, serial: bool, scheduler: str | None,
            n_workers: int | None, progress: bool) -> list[Candidate]:  # fmt: skip
    """The search itself, into a folder holding its manifest (:func:`run_search`)."""
    from scipy.optimize import minimize
    from scipy.stats import qmc

    space = _Space(spec.parameters)
    evaluator = _Evaluator(plan, out, serial, scheduler, n_workers)
    candidates: dict[str, Candidate] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=2 ** max(0, math.ceil(math.log2(spec.initial))) + 1 + spec.refine,
            unit="config",
            desc=f"search {plan.id}",
            dynamic_ncols=True,
        )

    def evaluate_many(us: list[np.ndarray], phase: str) -> list[Candidate]:
        cfgs = []
        for u in us:
            params = space.decode(u)
            cfg = _apply(base, params, "search").with_options(name=f"{spec.base}-search")
            cfgs.append((cfg, params))
        results = evaluator.evaluate([c for c, _ in cfgs], on_done=lambda k: bar.update(1) if bar is not None else None)
        cands = []
        for (cfg, params), rows in zip(cfgs, results, strict=True):
            J, flown, worst, tail = objective(rows, plan)
            h = _config_hash(cfg)
            first = candidates[h].evaluation if h in candidates else len(candidates) + 1
            c = Candidate(cfg, params, J, len(rows), flown, worst, tail, phase, first)
            if h not in candidates or candidates[h].J > J:
                candidates[h] = c
            cands.append(c)
        if bar is not None:
            best = min(candidates.values(), key=lambda c: c.J)
            bar.set_postfix(best_J=f"{best.J:.4g}", flown=f"{best.flown}/{best.runs}", refresh=True)
        return cands

    interrupted = False
    try:
        sob = qmc.Sobol(d=space.dim, scramble=True, seed=spec.seed)
        m = max(0, math.ceil(math.log2(spec.initial)))  # Sobol' points balance in powers of two
        us = [space.encode(base)] + [np.asarray(u) for u in sob.random_base2(m)]
        evaluate_many(us, "initial")
        if spec.refine > 0:
            best = min(candidates.values(), key=lambda c: c.J)
            u0 = space.encode(_apply(base, best.params, "search"))

            def f(u: np.ndarray) -> float:
                return evaluate_many([u], "refine")[0].J

            minimize(f, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * space.dim,
                     options={"maxfev": spec.refine, "initial_simplex": _simplex(u0), "xatol": 1e-3,
                              "fatol": 1e-9})  # fmt: skip
    except KeyboardInterrupt:
        interrupted = True  # every evaluation finished so far is cached under out/evals: rerun to resume
        INTERRUPTS.stopping()
        raise
    finally:
        if bar is not None:
            bar.close()
        evaluator.close(fast=interrupted)
    ranked = sorted(candidates.values(), key=lambda c: c.J)
    _write_ranked(ranked, spec.keep, out, plan)
    return ranked


def _read_meta(path: Path) -> dict[str, Any]:
    """``search.json`` of an earlier run of a search, checked: a JSON object (a regular file: a FIFO would block)."""
    from ..validation import read_regular, shown_path

    try:
        meta = json.loads(read_regular(path, "search manifest").decode("utf-8"))
    except InputError:
        raise
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise InputError(f"{shown_path(path)}: unreadable search manifest ({type(exc).__name__}: {str(exc)[:120]}); "
                         "accepted: the search.json hfvlab search writes (or choose another --out)") from None  # fmt: skip
    if not isinstance(meta, dict):
        raise InputError(f"{shown_path(path)}: not a search manifest (accepted: a JSON object, as hfvlab search "
                         "writes it)")  # fmt: skip
    return meta


def _simplex(u0: np.ndarray) -> np.ndarray:
    d = u0.size
    pts = [u0]
    for k in range(d):
        p = u0.copy()
        p[k] = p[k] + 0.15 if p[k] + 0.15 <= 1.0 else p[k] - 0.15
        pts.append(p)
    return np.array(pts)


def _write_ranked(ranked: list[Candidate], keep: int, out: Path, plan: CampaignPlan) -> None:
    rows = []
    (out / "configs").mkdir(exist_ok=True)
    for k, c in enumerate(ranked, start=1):
        rows.append({"rank": k, "J": c.J, "flown": c.flown, "runs": c.runs, "worst_margin_fraction": c.worst_margin,
                     "tail_rms_h_ft": c.tail_rms_h, "phase": c.phase, "evaluation": c.evaluation,
                     **{f"param.{p}": v for p, v in c.params.items()}})  # fmt: skip
        if k <= keep:
            cfg = c.config.with_options(
                name=f"search-{plan.id}-rank{k:02d}",
                description=f"rank {k} of the search of plan {plan.id}: J = {c.J:.6g}, flew {c.flown}/{c.runs} runs, "
                f"worst margin {c.worst_margin:.4g} of a box width",
            )
            atomic_write_text(out / "configs" / f"rank-{k:02d}.toml", tomli_w.dumps(cfg.to_mapping()))
    atomic_write(out / "ranked.csv", lambda tmp: pd.DataFrame(rows).to_csv(tmp, index=False))


class _Evaluator:
    """Evaluates configurations on every sample of the plan, with an on-disk cache per configuration."""

    def __init__(self, plan: CampaignPlan, out: Path, serial: bool, scheduler: str | None,
                 n_workers: int | None) -> None:  # fmt: skip
        self.plan = plan
        self.cache = out / "evals"
        self.executor = None if serial else DaskExecutor(scheduler, n_workers)

    def _path(self, cfg: ControllerConfig) -> Path:
        return self.cache / f"{_config_hash(cfg)}.parquet"

    def evaluate(self, cfgs: list[ControllerConfig],
                 on_done: Callable[[int], None] | None = None) -> list[list[dict[str, Any]]]:  # fmt: skip
        """The rows of every configuration on every sample: from the cache, or flown and cached.

        Each configuration is written to the cache as soon as its last run is back (an interrupted search loses at
        most the configurations in flight), and ``on_done(k)`` is called then (progress).
        """
        results: list[list[dict[str, Any]] | None] = []
        missing = []
        for k, cfg in enumerate(cfgs):
            p = self._path(cfg)
            if p.exists():
                results.append(pd.read_parquet(p).to_dict("records"))
                if on_done is not None:
                    on_done(k)
            else:
                results.append(None)
                missing.append(k)
        if not missing:
            return [r for r in results if r is not None]
        n = self.plan.samples
        per: dict[int, list[list[dict[str, Any]] | None]] = {k: [None] * n for k in missing}
        left = {k: n for k in missing}

        def finished(k: int, i: int, rows: list[dict[str, Any]]) -> None:
            per[k][i] = rows
            left[k] -= 1
            if left[k] == 0:
                flat = [row for part in per[k] for row in (part or [])]  # in sample order, whatever finished first
                atomic_write(self._path(cfgs[k]), lambda tmp: pd.DataFrame(flat).to_parquet(tmp, index=False))
                results[k] = flat
                if on_done is not None:
                    on_done(k)

        jobs = [(k, i) for k in missing for i in range(n)]
        if self.executor is None:
            for k, i in jobs:
                finished(k, i, _one(self.plan, cfgs[k], i))
        else:
            from dask.distributed import as_completed

            client = self.executor.client
            futures = {client.submit(_one, self.plan, cfgs[k], i, pure=False, retries=2): (k, i) for k, i in jobs}
            for fut in as_completed(futures):
                k, i = futures[fut]
                finished(k, i, fut.result())
        return [r for r in results if r is not None]

    def close(self, fast: bool = False) -> None:
        if self.executor is not None:
            self.executor.close(fast=fast)


def _one(plan: CampaignPlan, cfg: ControllerConfig, i: int) -> list[dict[str, Any]]:
    """Rows of one configuration on sample ``i``."""
    single = plan.with_changes(controllers=(ControllerEntry(cfg.name, cfg),), feasibility=False)
    return sample_rows(single, i)
