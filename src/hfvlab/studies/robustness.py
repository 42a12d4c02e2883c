"""Robustness margins: how much input delay, actuator lag and sensor noise each controller takes.

Beyond the paper, whose plant has instant actuators, exact measurements and no delay. For each
controller and each axis the study finds the hardest level at which the controller still flies, inside
every box, every run of the manoeuvre suite (:data:`hfvlab.campaigns.builtin.MANOEUVRES`, the Section V
climb among them) that it flies with the paper's hardware, on the paper's fault pattern
(``paper-repro-v1``: both actuators reversed, its uncertainty draw and disturbance):

- **delay**: a pure delay on both inputs (``actuators.delay_s``) [ms];
- **bandwidth**: second-order actuators of damping 0.7 on both inputs, natural frequency omega
  (``actuators.order = 2``, ``actuators.omega_rad_s``) [rad/s]; lower is harder;
- **noise**: band-limited (20 Hz) noise of k times :data:`UNIT_NOISE` on the five measured states,
  a seed per manoeuvre (``sensors.noise``, ``sensors.seed``).

The rule: walk the axis's ladder of levels (doubling) from the easiest and stop at the first level
where a run fails; then bisect (geometrically) between the last level that passed and that one,
:data:`REFINE` times. The margin is the last level that passed (the axis is assumed monotone: a
controller that flies a level flies every easier one; the combinations below test the margins
together). A controller is then flown at half its margin on every pair of axes and on all three.

``hfvlab robustness run`` computes the study (on Dask, resumable: every evaluated level is cached
under ``--out``); its history and margins are committed in ``src/hfvlab/data/robustness``, which
``hfvlab reproduce`` re-verifies (it flies each margin, expecting every run to fly, and the first
failing level's failing run, expecting it to fail) and reports with :func:`verdict`.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from .. import __version__
from ..campaigns.builtin import MANOEUVRES
from ..campaigns.plan import CampaignPlan
from ..errors import InputError
from ..files import atomic_write, atomic_write_all, check_writable

__all__ = ["AXES", "CONTROLLERS", "KNOWN_SIGN", "PROPOSED", "RECOMMENDED", "UNIT_NOISE", "REFINE", "Axis",
           "Evaluator", "level_plan", "run_study", "check_axes", "margins_table", "verdict", "target", "DATA_DIR",
           "load_study", "verification_plans", "verify_study"]  # fmt: skip

SCENARIO = "paper-repro-v1"
CONTROLLERS = ("pca-repro", "ccb-repro", "cub-known", "hfvlab.control.pi:PIKnown", "pca-search", "pca-guarded")
"""The compared controllers: the proposed design and the conventional-Nussbaum baseline as reproduced,
known-direction CUB and the known-sign PI plug-in (told the directions as flown), and the extension
(``pca-search``) and the recommended configuration (``pca-guarded``)."""
PROPOSED = "pca-repro"
RECOMMENDED = "pca-guarded"
"""The recommended configuration (README), judged by :func:`verdict` and :func:`target` beside :data:`PROPOSED`."""
KNOWN_SIGN = "pi-known"
"""The known-sign baseline of the verdict (and ``cub-known``, known-direction CUB, beside it)."""
UNIT_NOISE = (1.0, 1.0, 0.01, 0.01, 0.01)
"""Noise level 1: standard deviations of V [ft/s], h [ft], gamma [deg], alpha [deg], Q [deg/s] (our choice,
of the order of a navigation-grade inertial system with air data; not from the paper)."""
NOISE_BANDWIDTH_HZ = 20.0
REFINE = 3
"""Bisection steps after the ladder (a margin to within a factor 2^(1/8) = 1.09 of a doubling ladder)."""
DATA_DIR = Path(__file__).parent.parent / "data" / "robustness"
TOLERANCE = 1e-6
"""Integration tolerance of the study's flights (every controller and level alike): a noisy run is resolved
to the noise's own scale, and a flight's verdict does not need more (on the noisy Section V climb with
cub-known, IAE_h at 1e-6 is within 1e-8 of the value at the default tolerance, for a third of the work)."""


@dataclass(frozen=True)
class Axis:
    """One robustness axis: its ladder of levels from the easiest and the scenario keys of a level.

    Attributes
    ----------
    name : str
        ``"delay"``, ``"bandwidth"`` or ``"noise"``.
    label : str
        What the level measures, with its unit (for tables and figures).
    ladder : tuple of float
        Levels in order of increasing difficulty.
    overrides : callable
        ``overrides(level, k)`` -> dotted scenario keys for manoeuvre ``k`` of :data:`MANOEUVRES`.
    harder_is_higher : bool
        True when a higher level is harder (delay, noise).
    """

    name: str
    label: str
    ladder: tuple[float, ...]
    overrides: Callable[[float, int], dict[str, Any]]
    harder_is_higher: bool

    def harder(self, a: float, b: float) -> bool:
        """True when level ``a`` is harder than level ``b``."""
        return a > b if self.harder_is_higher else a < b


def _delay(level_ms: float, k: int) -> dict[str, Any]:
    return {"actuators.delay_s": level_ms / 1000.0}


def _bandwidth(omega: float, k: int) -> dict[str, Any]:
    return {"actuators.order": 2, "actuators.omega_rad_s": [omega, omega], "actuators.zeta": [0.7, 0.7]}


def _noise(level: float, k: int) -> dict[str, Any]:
    return {"sensors.noise": [level * s for s in UNIT_NOISE], "sensors.bandwidth_hz": NOISE_BANDWIDTH_HZ,
            "sensors.seed": k + 1}  # fmt: skip


AXES: dict[str, Axis] = {
    "delay": Axis("delay", "input delay [ms]", (1.25, 2.5, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0), _delay, True),
    "bandwidth": Axis("bandwidth", "actuator natural frequency [rad/s] (zeta 0.7)",
                      (400.0, 200.0, 100.0, 50.0, 25.0, 12.5, 6.25, 3.125, 1.5625, 0.78125), _bandwidth, False),
    "noise": Axis("noise", "noise level [x unit]", (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0),
                  _noise, True),
}  # fmt: skip


def level_plan(controller: str, levels: dict[str, float], suite: Iterable[str]) -> CampaignPlan:
    """The plan of one evaluation: ``controller`` on the manoeuvres ``suite`` with the given hardware levels.

    Parameters
    ----------
    controller : str
        Preset name or plug-in spec.
    levels : dict
        Axis name -> level (an empty dict: the paper's hardware).
    suite : iterable of str
        Names of :data:`MANOEUVRES` to fly.

    Returns
    -------
    CampaignPlan
        One sample per manoeuvre, the scenario's fault pattern and uncertainty draw, accuracy-controlled.
    """
    names = list(suite)
    known = {n: (k, V, h) for k, (n, V, h) in enumerate(MANOEUVRES)}
    variants = []
    for n in names:
        k, V, h = known[n]  # the manoeuvre's own index (its noise seed): the same flight in any plan
        over: dict[str, Any] = {"reference.V.target": V, "reference.h.target": h}
        for axis, level in sorted(levels.items()):
            over.update(AXES[axis].overrides(level, k))
        variants.append({"name": n, **over})
    tag = ",".join(f"{a}={lv:g}" for a, lv in sorted(levels.items())) or "nominal"
    return CampaignPlan.from_mapping({
        "id": f"robustness {tag}", "scenario": SCENARIO, "controllers": [controller], "samples": len(names),
        "variants": variants, "method": "dopri5", "tolerance": TOLERANCE, "record_dt_s": 0.1,
        "stop_on_violation": "always", "chunk_size": 1,
    })  # fmt: skip


FALLBACK_DT_S = 1e-3
"""A flight the accuracy-controlled integration gives up (STEP_SIZE: the closed loop sustained more steps per
second than it is worth integrating to the tolerance) is not a failure of the controller: it is flown again with
RK4 at the paper's step (D8), which has no step budget, and that flight decides."""


def _one(plan: CampaignPlan, i: int) -> dict[str, Any]:
    from ..campaigns.run import sample_rows

    row = sample_rows(plan, i)[0]
    row["decided_by"] = "dopri5"
    if row["status"] == "STEP_SIZE":
        row = sample_rows(plan.with_changes(method="rk4", dt_s=FALLBACK_DT_S, tolerance=None), i)[0]
        row["decided_by"] = f"rk4 dt {FALLBACK_DT_S:g} s (dopri5 gave up: STEP_SIZE)"
    return row


class Evaluator:
    """Flies evaluations (a controller on a set of runs at given levels), cached on disk by plan fingerprint.

    An evaluation of a level stops at its first failing run (the others are cancelled): its rows are then
    the runs finished so far, the failing one among them. The nominal evaluation (``stop_at_failure=False``)
    flies every run: which runs fly with the paper's hardware is its result.

    Parameters
    ----------
    out : Path
        Folder of the cache (``evals/<fingerprint>.parquet``).
    serial : bool
        Fly in this process.
    scheduler : str, optional
        Address of a Dask scheduler (default: an embedded local cluster).
    n_workers : int, optional
        Workers of the embedded cluster.
    """

    def __init__(self, out: Path, serial: bool = False, scheduler: str | None = None,
                 n_workers: int | None = None) -> None:  # fmt: skip
        from ..campaigns.run import DaskExecutor

        self.cache = out / "evals"
        out.mkdir(parents=True, exist_ok=True)
        check_writable(out)  # a full disk is said now, not after the first evaluation's flights
        self.cache.mkdir(exist_ok=True)
        self.executor = None if serial else DaskExecutor(scheduler, n_workers)
        self.flown = 0

    def rows(self, plans: list[CampaignPlan], stop_at_failure: bool = True) -> list[pd.DataFrame]:
        """One frame of rows per plan (one row per run), from the cache or flown (all plans at once); with
        ``stop_at_failure`` an evaluation ends at its first failing run."""
        out: list[pd.DataFrame | None] = []
        jobs = []
        for k, plan in enumerate(plans):
            path = self.cache / f"{plan.fingerprint()}.parquet"
            cached = pd.read_parquet(path) if path.exists() else None
            if cached is not None and (stop_at_failure or len(cached) == plan.samples):
                out.append(cached)
            else:
                out.append(None)
                jobs += [(k, i) for i in range(plan.samples)]
        got: dict[int, dict[int, dict[str, Any]]] = {k: {} for k, _ in jobs}
        futures_of: dict[int, list[Any]] = {k: [] for k, _ in jobs}

        def write(k: int) -> None:
            df = pd.DataFrame([got[k][j] for j in sorted(got[k])])
            keep = df[[c for c in _KEEP if c in df.columns]]
            _write_parquet(self.cache / f"{plans[k].fingerprint()}.parquet", keep)
            out[k] = keep
            self.flown += len(got[k])

        def finished(k: int, i: int, row: dict[str, Any]) -> None:
            if out[k] is not None:
                return  # the evaluation already failed
            got[k][i] = row
            # an evaluation ends with its first failing run (its verdict is known: the level fails) or with its
            # last run; it is written then, so an interruption loses at most the evaluations in flight
            if (stop_at_failure and not bool(row["ok"])) or len(got[k]) == plans[k].samples:
                write(k)
                for f in futures_of[k]:
                    f.cancel()

        if self.executor is None:
            for k, i in jobs:
                if out[k] is None:
                    finished(k, i, _one(plans[k], i))
        else:
            from dask.distributed import as_completed

            futs = {}
            for k, i in jobs:
                f = self.executor.client.submit(_one, plans[k], i, pure=False, retries=1)
                futs[f] = (k, i)
                futures_of[k].append(f)
            for f in as_completed(futs):
                if f.cancelled() or out[futs[f][0]] is not None:
                    continue
                finished(*futs[f], f.result())
        return [o for o in out if o is not None]

    def close(self, fast: bool = False) -> None:
        """Close the Dask client (and the cluster it started); ``fast`` on an interruption."""
        if self.executor is not None:
            self.executor.close(fast=fast)


def _write_parquet(path: Path, frame: pd.DataFrame) -> None:
    atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


_KEEP = ("sample", "controller", "scenario_id", "status", "ok", "t_end_s", "failure_time_s", "failure_channel",
         "failure_message", "wall_time_s", "decided_by")  # fmt: skip


def _runs(frame: pd.DataFrame, plan: CampaignPlan, flown: bool) -> list[str]:
    """The manoeuvres of ``plan`` that flew (``flown``) or failed, by name."""
    names = [n for n, _ in plan.variants]
    return [names[int(i)] for i, ok in zip(frame["sample"], frame["ok"], strict=True) if bool(ok) == flown]


def _step_record(controller: str, name: str, phase: str, levels: dict[str, float], plan: CampaignPlan,
                 frame: pd.DataFrame) -> dict[str, Any]:  # fmt: skip
    failed = _runs(frame, plan, flown=False)
    first = frame.loc[~frame["ok"].astype(bool)].head(1)
    return {
        "controller": controller, "label": name, "phase": phase, "levels": json.dumps(levels, sort_keys=True),
        "runs": int(len(frame)), "flown": int(frame["ok"].astype(bool).sum()), "passed": not failed,
        "failed_runs": ";".join(failed),
        "first_failure": "" if first.empty else f"{failed[0]}: {first['failure_message'].iloc[0]}",
        "wall_s": float(frame["wall_time_s"].fillna(0.0).sum()),
    }  # fmt: skip


def _label(spec: str) -> str:
    """A controller's name (a plug-in spec's is its class's ``name``, e.g. ``pi-known``)."""
    from ..control.presets import resolve_controller

    return resolve_controller(spec).name


def check_axes(axes: Iterable[str]) -> list[str]:
    """The axes asked for, each one of :data:`AXES` (InputError naming ``--axes`` otherwise)."""
    axes = list(axes)
    for a in axes:
        if a not in AXES:
            raise InputError(f"--axes: unknown axis {a!r}; accepted {', '.join(AXES)}")
    return axes


def run_study(out: str | Path, *, controllers: Iterable[str] = CONTROLLERS, axes: Iterable[str] = tuple(AXES),
              serial: bool = False, scheduler: str | None = None, n_workers: int | None = None,
              progress: bool = True, combinations: bool = True) -> tuple[pd.DataFrame, pd.DataFrame]:  # fmt: skip
    """Find every controller's margin on every axis (see the module docstring for the rule).

    Parameters
    ----------
    out : path
        Folder for the cache and the results (``history.csv``, ``margins.csv``, ``study.json``).
    controllers : iterable of str
        Preset names or plug-in specs (default :data:`CONTROLLERS`).
    axes : iterable of str
        Axis names (default all of :data:`AXES`).
    serial, scheduler, n_workers
        Where to fly (as ``hfvlab campaign run``).
    progress : bool
        One line per evaluated level on stderr.
    combinations : bool
        Also fly every controller at half its margins on every pair of axes and on all three.

    Returns
    -------
    history, margins : DataFrame
        Every evaluation in order; one row per (controller, axis).
    """
    import sys

    out = Path(out)
    axes = check_axes(axes)
    all_runs = [n for n, _V, _h in MANOEUVRES]
    history: list[dict[str, Any]] = []
    margin_rows: list[dict[str, Any]] = []
    ev = Evaluator(out, serial, scheduler, n_workers)
    interrupted = False

    def say(text: str) -> None:
        if progress:
            print(f"hfvlab robustness: {text}", file=sys.stderr, flush=True)

    try:
        ctrls = list(controllers)
        labels = {c: _label(c) for c in ctrls}
        nominal_plans = [level_plan(c, {}, all_runs) for c in ctrls]
        nominal = dict(zip(ctrls, ev.rows(nominal_plans, stop_at_failure=False), strict=True))
        suites = {}
        for c, plan in zip(ctrls, nominal_plans, strict=True):
            suites[c] = _runs(nominal[c], plan, flown=True)
            history.append(_step_record(labels[c], "nominal", "nominal", {}, plan, nominal[c]))
            say(f"{labels[c]}: flies {len(suites[c])}/{len(all_runs)} runs with the paper's hardware")
        # the ladders of every (controller, axis) advance together, one level each per round, all flown at once
        state = {(c, a): _Bracket() for c in ctrls for a in axes if suites[c]}
        while True:
            todo: list[tuple[tuple[str, str], float, str]] = []
            for (c, a), st in state.items():
                ax = AXES[a]
                if st.failed is None:
                    if st.rung < len(ax.ladder):
                        todo.append(((c, a), ax.ladder[st.rung], "ladder"))
                elif st.passed is not None and st.refined < REFINE:
                    todo.append(((c, a), math.sqrt(st.passed * st.failed), "bisection"))
            if not todo:
                break
            plans = [level_plan(c, {a: lv}, suites[c]) for (c, a), lv, _ in todo]
            for ((c, a), lv, phase), plan, frame in zip(todo, plans, ev.rows(plans), strict=True):
                rec = _step_record(labels[c], f"{a} = {lv:g}", phase, {a: lv}, plan, frame)
                history.append(rec)
                st = state[(c, a)]
                if phase == "ladder":
                    st.rung += 1
                else:
                    st.refined += 1
                if rec["passed"]:
                    st.passed = lv
                else:
                    st.failed = lv
                say(f"{labels[c]}: {a} = {lv:g} ({phase}): {rec['flown']}/{rec['runs']} flew"
                    + ("" if rec["passed"] else f"; first failure {rec['first_failure'][:100]}"))  # fmt: skip
        for c in ctrls:
            for a in axes:
                br = state.get((c, a))
                row = {"controller": labels[c], "spec": c, "axis": a, "label": AXES[a].label,
                       "nominal_flown": len(suites[c]), "suite": ";".join(suites[c])}  # fmt: skip
                if br is None:
                    row.update(margin=math.nan, first_failure=math.nan, note="flies no run with the paper's hardware")
                else:
                    row.update(margin=br.passed if br.passed is not None else math.nan,
                               first_failure=br.failed if br.failed is not None else math.nan,
                               note=("fails at the easiest level" if br.passed is None else
                                     "flies the hardest level" if br.failed is None else ""))  # fmt: skip
                margin_rows.append(row)
        margins = pd.DataFrame(margin_rows)
        if combinations:
            combo_plans, combo_meta = [], []
            for c in ctrls:
                half = {a: _half(a, float(m)) for a, m in margins.loc[margins["spec"] == c, ["axis", "margin"]].values
                        if math.isfinite(float(m))}  # fmt: skip
                names = sorted(half)
                sets = [tuple(p) for p in _pairs(names)] + ([tuple(names)] if len(names) > 2 else [])
                for s in sets:
                    levels = {a: half[a] for a in s}
                    combo_plans.append(level_plan(c, levels, suites[c]))
                    combo_meta.append((c, levels))
            for (c, levels), plan, frame in zip(combo_meta, combo_plans, ev.rows(combo_plans), strict=True):
                rec = _step_record(labels[c], " + ".join(f"{a} = {lv:g}" for a, lv in sorted(levels.items())),
                                   "combination", levels, plan, frame)  # fmt: skip
                history.append(rec)
                say(f"{labels[c]}: half margins {rec['label']}: {rec['flown']}/{rec['runs']} flew")
    except KeyboardInterrupt:
        interrupted = True  # every evaluation finished so far is cached under out/evals: rerun to resume
        raise
    finally:
        ev.close(fast=interrupted)
    hist = pd.DataFrame(history)
    from ..sim.cache import code_fingerprint

    # the evaluations cached under out/evals belong to this code: a change to the simulator needs a new folder
    study = json.dumps({**study_definition(), "package_version": __version__, "code": code_fingerprint()}, indent=1,
                       sort_keys=True)  # fmt: skip
    # the three files of the study, all written before any is renamed into place: a disk that fills up leaves
    # a study already in the folder whole, never its history beside another study's margins
    atomic_write_all({out / "history.csv": lambda tmp: hist.to_csv(tmp, index=False),
                      out / "margins.csv": lambda tmp: margins.to_csv(tmp, index=False),
                      out / "study.json": lambda tmp: tmp.write_text(study, encoding="utf-8")})  # fmt: skip
    say(f"{ev.flown} runs flown ({len(hist)} evaluations); results in {out}")
    return hist, margins


@dataclass
class _Bracket:
    """Where one (controller, axis) stands: the hardest level flown, the easiest failed, the ladder rung next."""

    passed: float | None = None
    failed: float | None = None
    rung: int = 0
    refined: int = 0


def _half(axis: str, margin: float) -> float:
    """Half of a margin in difficulty: half the delay or noise, twice the natural frequency."""
    return margin / 2.0 if AXES[axis].harder_is_higher else margin * 2.0


def _pairs(names: list[str]) -> list[tuple[str, str]]:
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]


def study_definition() -> dict[str, Any]:
    """What the study is (recorded beside its results; a change here makes committed results stale)."""
    d = {"scenario": SCENARIO, "controllers": list(CONTROLLERS), "suite": [list(m) for m in MANOEUVRES],
         "axes": {a: {"label": ax.label, "ladder": list(ax.ladder), "harder_is_higher": ax.harder_is_higher,
                      "example": ax.overrides(ax.ladder[0], 0)} for a, ax in AXES.items()},
         "unit_noise": list(UNIT_NOISE), "noise_bandwidth_hz": NOISE_BANDWIDTH_HZ, "refine": REFINE,
         "tolerance": TOLERANCE, "fallback": f"rk4 dt {FALLBACK_DT_S:g} s on STEP_SIZE"}  # fmt: skip
    d["hash"] = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]
    return d


def load_study(folder: str | Path = DATA_DIR) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """The committed (or a computed) study: history, margins and definition.

    Parameters
    ----------
    folder : path
        A folder written by :func:`run_study` (default: the committed one).

    Returns
    -------
    history, margins : DataFrame
    definition : dict
    """
    folder = Path(folder)
    if not (folder / "margins.csv").exists():
        raise InputError(f"{folder}: no robustness study here (margins.csv); run hfvlab robustness run --out {folder}")
    return (pd.read_csv(folder / "history.csv", keep_default_na=False, na_values=[""]),
            pd.read_csv(folder / "margins.csv"), json.loads((folder / "study.json").read_text()))  # fmt: skip


def margins_table(margins: pd.DataFrame) -> pd.DataFrame:
    """Margins as a controller x axis table of text (``margin (fails at x)``)."""
    rows = []
    for c, grp in margins.groupby("controller", sort=False):
        row: dict[str, Any] = {"controller": c, "flies (paper's hardware)": f"{int(grp['nominal_flown'].iloc[0])}/"
                               f"{len(MANOEUVRES)}"}  # fmt: skip
        for _, r in grp.iterrows():
            m, f = float(r["margin"]), float(r["first_failure"])
            if not math.isfinite(m) and not math.isfinite(f):
                text = "n/a"
            elif not math.isfinite(m):
                text = f"< {f:g}"
            elif not math.isfinite(f):
                text = f">= {m:g}"
            else:
                text = f"{m:.3g} (fails at {f:.3g})"
            row[str(r["label"])] = text
        rows.append(row)
    return pd.DataFrame(rows)


def _score(axis: str, margin: float, first_failure: float) -> float:
    """A margin as a number where larger is more robust (the first failure bounds it when it fails at once)."""
    ax = AXES[axis]
    m = margin if math.isfinite(margin) else (first_failure / 2.0 if ax.harder_is_higher else first_failure * 2.0)
    if not math.isfinite(m):
        return math.nan
    return m if ax.harder_is_higher else 1.0 / m


def verdict(margins: pd.DataFrame, proposed: str = PROPOSED, baseline: str = KNOWN_SIGN) -> tuple[str, str]:
    """How the proposed design's margins compare with a known-sign baseline's (the stated rule).

    Rule: per axis, the margins are *equal* when within one bisection step (a factor 2^(1/2^REFINE) of the
    doubling ladder); *more robust* when the proposed design's margin is larger, *more fragile* when
    smaller. Over the axes: **more fragile** if more fragile on at least one axis and more robust on none;
    **more robust** symmetrically; **mixed** otherwise; **comparable** if equal on every axis.

    Parameters
    ----------
    margins : DataFrame
        From :func:`run_study` or :func:`load_study`.
    proposed, baseline : str
        Controller labels.

    Returns
    -------
    word : str
        ``"more fragile"``, ``"more robust"``, ``"mixed"`` or ``"comparable"``.
    detail : str
        One clause per axis.
    """
    tol = 2.0 ** (1.0 / 2**REFINE) * 1.0001
    worse = better = 0
    parts = []
    for axis in AXES:
        p = margins[(margins["controller"] == proposed) & (margins["axis"] == axis)]
        b = margins[(margins["controller"] == baseline) & (margins["axis"] == axis)]
        if p.empty or b.empty:
            continue
        sp = _score(axis, float(p["margin"].iloc[0]), float(p["first_failure"].iloc[0]))
        sb = _score(axis, float(b["margin"].iloc[0]), float(b["first_failure"].iloc[0]))
        if not (math.isfinite(sp) and math.isfinite(sb)):
            parts.append(f"{axis}: not comparable")
            continue
        ratio = sp / sb
        if ratio > tol:
            better += 1
            word = "larger"
        elif ratio < 1.0 / tol:
            worse += 1
            word = "smaller"
        else:
            word = "equal"
        parts.append(f"{axis}: {word} ({proposed} {_fmt(axis, p)}, {baseline} {_fmt(axis, b)})")
    if worse and not better:
        w = "more fragile"
    elif better and not worse:
        w = "more robust"
    elif worse and better:
        w = "mixed"
    else:
        w = "comparable"
    return w, "; ".join(parts)


def target(margins: pd.DataFrame, controller: str = RECOMMENDED, baseline: str = KNOWN_SIGN,
           fraction: float = 0.5) -> tuple[bool, str]:  # fmt: skip
    """Whether ``controller`` carries at least ``fraction`` of ``baseline``'s margin on every axis (the stated target:
    half of the known-sign PI's delay and noise, actuators at most twice as fast as its slowest).

    Returns
    -------
    met : bool
        True when every axis meets it (an axis without a margin does not).
    detail : str
        One clause per axis: the controller's margin against the required level.
    """
    met, parts = True, []
    for axis in AXES:
        p = margins[(margins["controller"] == controller) & (margins["axis"] == axis)]
        b = margins[(margins["controller"] == baseline) & (margins["axis"] == axis)]
        if p.empty or b.empty:
            met = False
            parts.append(f"{axis}: not in the study")
            continue
        need = float(b["margin"].iloc[0]) * (fraction if AXES[axis].harder_is_higher else 1.0 / fraction)
        have = float(p["margin"].iloc[0])
        ok = math.isfinite(have) and not AXES[axis].harder(need, have)
        met &= ok
        unit = {"delay": " ms", "bandwidth": " rad/s", "noise": "x"}[axis]
        parts.append(f"{axis}: {_fmt(axis, p)} against {need:.3g}{unit} needed ({'met' if ok else 'not met'})")
    return met, "; ".join(parts)


def _fmt(axis: str, row: pd.DataFrame) -> str:
    m, f = float(row["margin"].iloc[0]), float(row["first_failure"].iloc[0])
    unit = {"delay": " ms", "bandwidth": " rad/s", "noise": "x"}[axis]
    if not math.isfinite(m):
        return f"fails at {f:g}{unit}"
    return f"{m:.3g}{unit}"


def verification_plans(hist: pd.DataFrame, margins: pd.DataFrame, full: bool = True) -> tuple[list[CampaignPlan],
                                                                                               list[tuple[Any, str]]]:
    """The flights that re-verify a study (:func:`verify_study`): per margin, a plan at the margin (``"margin"``: every
    run of its suite with ``full``, else the bracket's manoeuvre alone) and one at the first failure with the recorded
    failing run (``"failure"``).

    Parameters
    ----------
    hist, margins : DataFrame
        The study's history and margins (:func:`load_study`).
    full : bool
        Every run at the margin, or the manoeuvre that fails at the first failure (with none recorded, one drawn with
        a seed of the controller and the axis).

    Returns
    -------
    (list of CampaignPlan, list of (row, str))
        The plans, and for each the margins row it checks and its kind.
    """
    import hashlib

    plans: list[CampaignPlan] = []
    meta: list[tuple[Any, str]] = []
    for _, r in margins.iterrows():
        suite = [s for s in str(r["suite"]).split(";") if s] if isinstance(r["suite"], str) else []
        if not suite:
            continue
        m, f = float(r["margin"]), float(r["first_failure"])
        failing: list[str] = []
        if math.isfinite(f):
            rec = hist[(hist["controller"] == r["controller"]) & (hist["levels"] == json.dumps({r["axis"]: f}))]
            failing = [s for s in str(rec["failed_runs"].iloc[0]).split(";") if s][:1] if len(rec) else []
        if math.isfinite(m):
            at = suite
            if not full:
                digest = hashlib.sha256(f"{r['controller']} {r['axis']}".encode()).digest()
                at = [failing[0]] if failing and failing[0] in suite else [suite[digest[0] % len(suite)]]
            plans.append(level_plan(r["spec"], {r["axis"]: m}, at))
            meta.append((r, "margin"))
        if failing:
            plans.append(level_plan(r["spec"], {r["axis"]: f}, failing))
            meta.append((r, "failure"))
    return plans, meta


def verify_study(folder: str | Path = DATA_DIR, out: str | Path | None = None, *, serial: bool = False,
                 scheduler: str | None = None, progress: bool = True, full: bool = True) -> pd.DataFrame:  # fmt: skip
    """Fly each margin's bracket again: at the margin its runs must fly, at the first failure the recorded failing
    run must fail.

    ``full`` flies every run of the suite at the margin; otherwise only the bracket's own manoeuvre there: the one
    that fails at the first failure (or, with no failure recorded, one drawn with a seed of the controller and the
    axis), so that each margin is still checked from both sides on the same flight.

    Parameters
    ----------
    folder : path
        The study (default: the committed one).
    out : path, optional
        Cache folder of the flights (default: a temporary folder).
    serial, scheduler, progress
        Where to fly; progress lines on stderr.
    full : bool
        Every run of each margin (True) or its bracket's manoeuvre alone.

    Returns
    -------
    DataFrame
        Per (controller, axis): the margin re-flown (runs flown / runs), the failing run re-flown, ``verified``.
    """
    import sys
    import tempfile

    hist, margins, _ = load_study(folder)
    plans, meta = verification_plans(hist, margins, full)
    tmp = tempfile.TemporaryDirectory() if out is None else None
    ev = Evaluator(Path(out) if out is not None else Path(tmp.name), serial, scheduler)  # type: ignore[union-attr]
    try:
        if progress:
            how = "" if full else ": each one's bracket, at the margin on the manoeuvre that fails beyond it"
            print(f"hfvlab robustness: verifying {len(margins)} margins ({sum(p.samples for p in plans)} runs{how})",
                  file=sys.stderr, flush=True)  # fmt: skip
        frames = ev.rows(plans)
    finally:
        ev.close()
        if tmp is not None:
            tmp.cleanup()
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for (r, kind), frame in zip(meta, frames, strict=True):
        key = (r["controller"], r["axis"])
        d = rows.setdefault(key, {"controller": r["controller"], "axis": r["axis"], "margin flies": "",
                                  "failure fails": "", "verified": True})  # fmt: skip
        flown = int(frame["ok"].astype(bool).sum())
        if kind == "margin":
            d["margin flies"] = f"{flown}/{len(frame)}"
            d["verified"] &= flown == len(frame)
        else:
            d["failure fails"] = "yes" if flown == 0 else "no"
            d["verified"] &= flown == 0
    return pd.DataFrame(list(rows.values()))
