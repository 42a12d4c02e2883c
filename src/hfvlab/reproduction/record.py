"""The campaigns' tables kept as committed results: re-verified on a seeded sample, flown whole with ``--full``.

Every plan ``hfvlab reproduce`` flies has its table (every controller's row of every sample) committed under
``data/record`` as one Parquet file, named by the plan's id and fingerprint (its resolved scenario, controllers,
samples and horizon), written by ``hfvlab reproduce --full``. Without ``--full``, ``reproduce`` flies a stratified
sample of each plan's rows again (:func:`check_sample`: :data:`CHECK_SHARE` of them, at least 2 and at most
:data:`CHECK_MAX`, every controller
before any twice, spread over its sign patterns and variants, drawn from a seed of the plan's id) and compares
every column of every row with the committed one (floats to 1e-9, relative). When all agree, the report reads the
committed table and says so; when a row differs (the code changed what the plan flies) or the plan has no
committed table for its fingerprint (a changed plan, a shortened horizon), the whole plan is flown and
``reproduce`` says which. So a cold ``reproduce`` re-flies a tenth of a small plan's flights and 40 of a large one's; a
change that moves
a controller's flights (its law, the plant, the integrator) shows on its checked rows, one that moves only rows
outside the sample does not. ``--full`` flies everything and writes the tables to commit.
"""

from __future__ import annotations

import hashlib
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["RECORD_DIR", "CHECK_SHARE", "CHECK_MAX", "Record", "record_file", "strata", "check_sample", "verify_rows",
           "Recorded", "write_record", "say"]  # fmt: skip

RECORD_DIR = Path(__file__).resolve().parent.parent / "data" / "record"
CHECK_SHARE = 0.1
"""Share of a plan's rows (samples x controllers) flown again to re-verify its committed table (at least 2)."""
CHECK_MAX = 40
"""The most rows of one plan flown again: a large Monte Carlo plan (800-1 000 rows) is checked on 40, stratified like
the rest (every controller 8-20 times, spread over its fault patterns). A change that moves a controller's flights
moves nearly all of them and shows on any 40; one that moves a twentieth of a plan's rows shows with a chance of 87 %
on 40 rows (99.4 % on 100), and ``--full`` flies them all."""
_SKIP = ("wall_time_s", "cached", "package_version", "controller_index")
"""Columns a re-flown row may differ in (the time it took, whether it was copied, the version label, its position
among the controllers of the plan flown)."""


def record_file(plan: Any, folder: Path | None = None) -> Path:
    """Where the table of ``plan`` is kept (named by its id and fingerprint; default :data:`RECORD_DIR`)."""
    return (RECORD_DIR if folder is None else folder) / f"{plan.id}-{plan.fingerprint()}.parquet"


def strata(plan: Any) -> int:
    """How many (sign pattern, variant) combinations ``plan`` cycles through: sample ``i`` is of stratum
    ``i % strata(plan)`` (:meth:`hfvlab.campaigns.plan.CampaignPlan.sample`)."""
    n_pat = len(plan.patterns) if plan.sign_mode != "scenario" and plan.patterns else 1
    return max(1, n_pat * max(1, len(plan.variants)))


def check_sample(plan: Any) -> list[tuple[int, str]]:
    """The rows flown again to re-verify the table of ``plan``: a seeded draw, stratified by controller and stratum.

    ``k = min(CHECK_MAX, max(2, ceil(CHECK_SHARE * rows)))`` rows (all when fewer), ``rows`` = samples x controllers, taken in
    rounds: each round gives every controller one row, in the next stratum of its own seeded order of the
    plan's strata (a sample of that stratum, in a seeded order too), so every controller is checked before any
    twice and each controller's strata are spread evenly. The seed is a function of the plan's id alone. Rows
    rather than whole samples: a sample of five 1000 s flights is one row's work five times over.

    Parameters
    ----------
    plan : CampaignPlan

    Returns
    -------
    list of (int, str)
        (sample, controller) pairs, sorted.
    """
    n = plan.samples
    names = [c.name for c in plan.controllers]
    k = min(n * len(names), CHECK_MAX, max(2, math.ceil(CHECK_SHARE * n * len(names))))
    seed = int.from_bytes(hashlib.sha256(plan.id.encode()).digest()[:8], "little")
    rng = np.random.default_rng(seed)
    m = min(strata(plan), n)
    order = {c: [int(s) for s in rng.permutation(m)] for c in names}
    pools = {(c, s): [int(i) for i in rng.permutation(np.arange(s, n, m))] for c in names for s in range(m)}
    chosen: list[tuple[int, str]] = []
    turn = dict.fromkeys(names, 0)
    while len(chosen) < k:
        for c in names:
            if len(chosen) == k:
                break
            for _ in range(m):  # the controller's next stratum with a sample left
                s = order[c][turn[c] % m]
                turn[c] += 1
                if pools[(c, s)]:
                    chosen.append((pools[(c, s)].pop(0), c))
                    break
    return sorted(chosen)


@dataclass(frozen=True)
class Record:
    """The outcome of a plan's re-verification.

    Attributes
    ----------
    plan : str
        Plan id.
    controllers : tuple of str
        The plan's controllers.
    samples : tuple of int
        The samples of the rows flown again.
    rows : int
        Rows compared.
    total : int
        Rows of the committed table.
    differing : tuple of str
        ``"sample i, controller: column"`` for each difference (empty: verified).
    """

    plan: str
    controllers: tuple[str, ...]
    samples: tuple[int, ...]
    rows: int
    total: int
    differing: tuple[str, ...]

    @property
    def verified(self) -> bool:
        """Every compared row equals its committed row."""
        return not self.differing


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        try:
            fa, fb = float(a), float(b)
        except (TypeError, ValueError):
            return False
        return (math.isnan(fa) and math.isnan(fb)) or math.isclose(fa, fb, rel_tol=1e-9, abs_tol=0.0)
    return bool(a == b)


def verify_rows(plan_id: str, flown: pd.DataFrame, committed: pd.DataFrame) -> Record:
    """Compare re-flown rows with the committed ones, column by column (floats to 1e-9, relative).

    Parameters
    ----------
    plan_id : str
        The plan.
    flown, committed : DataFrame
        Rows keyed by (sample, controller).

    Returns
    -------
    Record
        A row of ``flown`` missing from ``committed``, or a column of it that differs, is a difference.
    """
    diffs: list[str] = []
    ref = committed.set_index(["sample", "controller"])
    for row in flown.to_dict("records"):
        key = (row["sample"], row["controller"])
        if key not in ref.index:
            diffs.append(f"sample {key[0]}, {key[1]}: not in the record")
            continue
        old = ref.loc[key].to_dict()
        for col, val in row.items():
            if col in _SKIP or col in ("sample", "controller"):
                continue
            if col not in old:
                diffs.append(f"sample {key[0]}, {key[1]}: {col} (not in the record)")
            elif not _same(val, old[col]):
                diffs.append(f"sample {key[0]}, {key[1]}: {col}")
    return Record(plan_id, tuple(sorted(set(flown["controller"]))), tuple(sorted(set(flown["sample"]))), len(flown),
                  len(committed), tuple(diffs))  # fmt: skip


class Recorded:
    """A plan's committed table, re-verified this run (what the report reads in place of a campaign store).

    Parameters
    ----------
    plan : CampaignPlan
        The plan (its controller order numbers the rows).
    committed : DataFrame
        The committed rows.
    path : Path
        The committed file.
    record : Record
        The re-verification.
    """

    root = None
    """No campaign folder: the rows come from :attr:`path`."""

    def __init__(self, plan: Any, committed: pd.DataFrame, path: Path, record: Record) -> None:
        self.plan = plan
        self.path = path
        self.record = record
        self._index = {c.name: k for k, c in enumerate(plan.controllers)}
        self._committed = committed

    def load(self) -> pd.DataFrame:
        """Every row of the plan, sorted by sample and controller."""
        df = self._committed.copy()
        df["controller_index"] = df["controller"].map(self._index)
        return df.sort_values(["sample", "controller_index"]).reset_index(drop=True)


def write_record(plan: Any, rows: pd.DataFrame, folder: Path) -> Path:
    """Write the table of a whole plan flown (``hfvlab reproduce --full``) to ``folder``, atomically."""
    from ..files import atomic_write

    folder.mkdir(parents=True, exist_ok=True)
    path = record_file(plan, folder)
    table = rows.drop(columns=[c for c in ("cached",) if c in rows.columns]).reset_index(drop=True)
    atomic_write(path, lambda tmp: table.to_parquet(tmp, index=False))
    return path


def say(text: str) -> None:
    print(f"hfvlab: {text}", file=sys.stderr, flush=True)
