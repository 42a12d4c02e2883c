"""Superseded settings kept as committed results: flown again on a seeded sample, not on every cold run.

Presets kept for the record (``pca-repro-v1``, the reproduction configuration before the search, and
``pca-guarded-v2``, the second setting of the guards) still stand in the report's tables, but nothing depends on
them any more. Their rows of every plan ``reproduce`` flies are committed under ``data/superseded`` (one Parquet
file per plan, written by ``hfvlab reproduce --full``). Without ``--full``, ``reproduce`` flies each plan without
them and, on a sample of the plan's samples drawn from a seed of the plan's id, flies them again and compares every
column of the flight with the committed row; the report then shows the committed rows beside the flown ones. A
row that differs (the code changed what they fly) makes ``reproduce`` fly the whole plan instead, and say so.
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

__all__ = ["SUPERSEDED", "RECORD_DIR", "CHECK_SHARE", "Record", "split", "record_file", "check_sample",
           "verify_rows", "Merged", "write_record"]  # fmt: skip

SUPERSEDED = ("pca-repro-v1", "pca-guarded-v2")
"""Presets kept for the record: their campaign rows are committed data, re-verified on a sample."""
RECORD_DIR = Path(__file__).resolve().parent / "data" / "superseded"
CHECK_SHARE = 0.1
"""Share of a plan's samples on which the superseded rows are flown again (at least 2)."""
_SKIP = ("wall_time_s", "cached", "package_version", "controller_index")
"""Columns a re-flown row may differ in (the time it took, whether it was copied, the version label, its position
among the controllers of the plan flown)."""


def split(plan: Any) -> tuple[Any, Any] | None:
    """(``plan`` without the superseded presets, ``plan`` with only them), or None when it lists none."""
    kept = tuple(c for c in plan.controllers if c.name not in SUPERSEDED)
    old = tuple(c for c in plan.controllers if c.name in SUPERSEDED)
    if not old or not kept:
        return None
    return plan.with_changes(controllers=kept), plan.with_changes(controllers=old)


def record_file(plan: Any, folder: Path | None = None) -> Path:
    """Where the superseded rows of ``plan`` are kept (named by its id and fingerprint; default :data:`RECORD_DIR`)."""
    return (RECORD_DIR if folder is None else folder) / f"{plan.id}-{plan.fingerprint()}.parquet"


def check_sample(plan: Any) -> list[int]:
    """The samples on which the superseded rows of ``plan`` are flown again: a seeded draw, a function of its id."""
    n = plan.samples
    k = min(n, max(2, math.ceil(CHECK_SHARE * n)))
    seed = int.from_bytes(hashlib.sha256(plan.id.encode()).digest()[:8], "little")
    return sorted(int(i) for i in np.random.default_rng(seed).choice(n, size=k, replace=False))


@dataclass(frozen=True)
class Record:
    """The outcome of a plan's re-verification.

    Attributes
    ----------
    plan : str
        Plan id.
    controllers : tuple of str
        The superseded presets of the plan.
    samples : tuple of int
        The samples flown again.
    rows : int
        Rows compared.
    differing : tuple of str
        ``"sample i, controller: column"`` for each difference (empty: verified).
    """

    plan: str
    controllers: tuple[str, ...]
    samples: tuple[int, ...]
    rows: int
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
            if col in _SKIP or col in ("sample", "controller") or col not in old:
                continue
            if not _same(val, old[col]):
                diffs.append(f"sample {key[0]}, {key[1]}: {col}")
    return Record(plan_id, tuple(sorted(set(flown["controller"]))), tuple(sorted(set(flown["sample"]))), len(flown),
                  tuple(diffs))  # fmt: skip


class Merged:
    """A campaign store's rows with the committed rows of its superseded presets (what the report reads).

    Parameters
    ----------
    store : CampaignStore
        The folder of the plan flown without the superseded presets.
    plan : CampaignPlan
        The whole plan (its controller order numbers the rows).
    committed : DataFrame
        The committed rows.
    """

    def __init__(self, store: Any, plan: Any, committed: pd.DataFrame) -> None:
        self.store = store
        self.root = store.root
        self._index = {c.name: k for k, c in enumerate(plan.controllers)}
        self._committed = committed

    def load(self) -> pd.DataFrame:
        """Every row of the whole plan, sorted by sample and controller."""
        df = pd.concat([self.store.load(), self._committed], ignore_index=True)
        df["controller_index"] = df["controller"].map(self._index)
        return df.sort_values(["sample", "controller_index"]).reset_index(drop=True)


def write_record(plan: Any, rows: pd.DataFrame, folder: Path) -> Path | None:
    """Write the superseded presets' rows of a whole plan's table (``hfvlab reproduce --full``), or None."""
    from .files import atomic_write

    old = rows[rows["controller"].isin(SUPERSEDED)]
    if old.empty:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    path = record_file(plan, folder)
    atomic_write(path, lambda tmp: old.reset_index(drop=True).to_parquet(tmp, index=False))
    return path


def say(text: str) -> None:
    print(f"hfvlab: {text}", file=sys.stderr, flush=True)
