"""Resumable campaign results: one Parquet part per task, written atomically, keyed by sample.

Layout of a campaign folder::

    DIR/plan.json        the resolved plan, its fingerprint and the package version (written first)
    DIR/parts/chunk-00012.parquet   rows of one task (samples of chunk 12 x every controller)
    DIR/.lock            held (flock) by the run that writes the folder; a second run is refused

A folder left by a run killed before ``plan.json`` was written is taken as new; a part that cannot be read
is removed (and said so) and its samples run again.

A part is written to a temporary name and renamed, so a killed process leaves either the whole part
or nothing. The part name is a function of the plan (chunk index), so a retried or repeated task
replaces its own part: a rerun never duplicates or loses a row.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd

from .. import __version__
from ..errors import InputError
from ..files import atomic_write, atomic_write_text
from .plan import CampaignPlan

__all__ = ["CampaignStore", "KEY"]

KEY = ("campaign", "sample", "controller")
LOCK_NAME = ".lock"


class CampaignStore:
    """The result folder of one campaign plan.

    Parameters
    ----------
    out_dir : str or Path
        The folder (``root``); parts go to ``root/parts``.
    """

    def __init__(self, out_dir: str | Path) -> None:
        self.root = Path(out_dir)
        self.parts = self.root / "parts"

    # ---- plan ---------------------------------------------------------------------------------------
    @property
    def plan_file(self) -> Path:
        """``DIR/plan.json``."""
        return self.root / "plan.json"

    def open_for(self, plan: CampaignPlan) -> None:
        """Create the folder for ``plan``, or check that an existing folder holds the same plan.

        Parameters
        ----------
        plan : CampaignPlan
            The plan (compared by :meth:`CampaignPlan.fingerprint`).

        Raises
        ------
        InputError
            The folder holds a different plan, an unreadable manifest, or other files.
        """
        fp = plan.fingerprint()
        if self.parts.exists() and not self.parts.is_dir():
            raise InputError(f"output folder {self.root}: its parts are not a folder (accepted: a campaign folder as "
                             "hfvlab campaign run writes it, or a new one)")  # fmt: skip
        if self.plan_file.exists():
            self._drop_unreadable_parts()
            meta = self._read_manifest()
            if meta.get("fingerprint") != fp:
                raise InputError(
                    f"output folder {self.root} holds a different plan ({meta.get('plan', {}).get('id', '?')}, "
                    f"fingerprint {meta.get('fingerprint')}) than {plan.id} (fingerprint {fp}); choose another --out"
                )
            return
        if self.root.exists() and any(p for p in self.root.iterdir() if not self._half_made(p)):
            raise InputError(f"output folder {self.root} is not empty and holds no campaign; choose another --out")
        self.root.mkdir(parents=True, exist_ok=True)
        meta = {
            "fingerprint": fp,
            "package_version": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "plan": plan.resolved_mapping(),
        }
        atomic_write_text(self.plan_file, json.dumps(meta, indent=2, default=str) + "\n")  # first: it names the folder
        self.parts.mkdir(exist_ok=True)

    def discard(self) -> None:
        """Remove what :meth:`open_for` and :meth:`lock` made in a folder no part was written to (it was new)."""
        for f in (self.plan_file, self.root / LOCK_NAME):
            with contextlib.suppress(OSError):
                f.unlink()
        for d in (self.parts, self.root):
            with contextlib.suppress(OSError):
                d.rmdir()  # only when empty

    def _half_made(self, p: Path) -> bool:
        """What a run killed before writing ``plan.json`` leaves: the lock, an empty ``parts/``, temporary files."""
        if p.name == LOCK_NAME or (p.name.startswith(".") and ".tmp-" in p.name):
            return True
        return p == self.parts and p.is_dir() and not any(p.iterdir())

    def _drop_unreadable_parts(self) -> None:
        """Remove parts that cannot be read whole (a disk that filled up, a file damaged by hand: its footer may be
        intact and its data pages not): they run again. Temporaries a killed run left (``.chunk-*.tmp-PID``) are
        removed: the folder is held (:meth:`lock`), so no other run is writing them."""
        import sys

        import pyarrow.parquet as pq

        for tmp in sorted(self.parts.glob(".chunk-*.tmp-*")) if self.parts.exists() else []:
            with contextlib.suppress(OSError):
                tmp.unlink()
        for f in sorted(self.parts.glob("chunk-*.parquet")) if self.parts.exists() else []:
            try:
                pq.read_table(f)  # the data pages too, not only the footer
            except Exception as exc:  # noqa: BLE001 - any unreadable part is recomputed
                f.unlink()
                print(f"hfvlab: {f} was unreadable ({type(exc).__name__}: {str(exc).splitlines()[0][:100]}); "
                      "its samples run again", file=sys.stderr)  # fmt: skip

    @contextlib.contextmanager
    def lock(self) -> Iterator[CampaignStore]:
        """Hold the folder for this process: a second run on the same folder is refused while this one lives.

        The lock is an exclusive ``flock`` on ``DIR/.lock`` (released by the system when the process ends, also
        when it is killed); the file names the holder for the message.

        Yields
        ------
        CampaignStore
            This store, held until the ``with`` block ends.

        Raises
        ------
        InputError
            Another process holds the folder.
        """
        import fcntl
        import os
        import socket

        self.root.mkdir(parents=True, exist_ok=True)
        with (self.root / LOCK_NAME).open("a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "another process"
                raise InputError(f"output folder {self.root} is in use by {holder}: wait for that run to end, or "
                                 "choose another --out") from None  # fmt: skip
            try:
                fh.seek(0)
                fh.truncate()
                fh.write(f"hfvlab campaign run (pid {os.getpid()} on {socket.gethostname()}, since "
                         f"{time.strftime('%Y-%m-%d %H:%M:%S')})")  # fmt: skip
                fh.flush()
            except OSError as exc:  # a full disk: the file is named
                raise OSError(exc.errno, exc.strerror, str(self.root / LOCK_NAME)) from None
            try:
                yield self
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def manifest(self) -> dict[str, Any]:
        """The content of ``plan.json``.

        Returns
        -------
        dict
            ``fingerprint``, ``package_version``, ``created`` and ``plan`` (the resolved plan).

        Raises
        ------
        InputError
            No ``plan.json`` in the folder.
        """
        if not self.plan_file.exists():
            raise InputError(f"{self.root}: not a campaign folder (no plan.json)")
        return self._read_manifest()

    def _read_manifest(self) -> dict[str, Any]:
        """``plan.json``, checked: a JSON object with the fingerprint (a string) and the resolved plan (an object)."""
        from ..validation import read_regular, shown_path

        try:  # a regular file only (a FIFO in its place would block the read)
            meta = json.loads(read_regular(self.plan_file, "campaign manifest").decode("utf-8"))
        except InputError:
            raise
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise InputError(f"{shown_path(self.plan_file)}: unreadable campaign manifest ({type(exc).__name__}: "
                             f"{str(exc)[:120]})") from None  # fmt: skip
        if not (isinstance(meta, dict) and isinstance(meta.get("fingerprint"), str)
                and isinstance(meta.get("plan"), dict)):  # fmt: skip
            raise InputError(f"{self.plan_file}: not a campaign manifest (accepted: a JSON object with \"fingerprint\" "
                             "and \"plan\", as hfvlab campaign run writes it)")  # fmt: skip
        return meta

    # ---- parts ----------------------------------------------------------------------------------------
    def part_path(self, chunk: int) -> Path:
        """Path of the Parquet part of a chunk.

        Parameters
        ----------
        chunk : int
            Chunk index.

        Returns
        -------
        Path
            ``DIR/parts/chunk-NNNNN.parquet``.
        """
        return self.parts / f"chunk-{chunk:05d}.parquet"

    def done_chunks(self) -> set[int]:
        """Chunks whose part exists (each part is complete by construction).

        Returns
        -------
        set of int
        """
        if not self.parts.exists():
            return set()
        out = set()
        for p in self.parts.glob("chunk-*.parquet"):
            try:
                out.add(int(p.stem.split("-")[1]))
            except ValueError:  # pragma: no cover - foreign file
                continue
        return out

    def write_part(self, chunk: int, rows: list[dict[str, Any]]) -> Path:
        """Write the rows of one chunk atomically (replacing an earlier copy of the same chunk).

        Parameters
        ----------
        chunk : int
            Chunk index.
        rows : list of dict
            Rows of :func:`hfvlab.campaigns.run.run_chunk`.

        Returns
        -------
        Path
            The part written.
        """
        self.parts.mkdir(parents=True, exist_ok=True)
        path = self.part_path(chunk)
        atomic_write(path, lambda tmp: pd.DataFrame(rows).to_parquet(tmp, index=False))
        return path

    def load(self) -> pd.DataFrame:
        """All rows, one per (campaign, sample, controller), sorted.

        Returns
        -------
        pandas.DataFrame
            Sorted by sample and controller index; only the key columns when no part exists.
        """
        from ..validation import check_regular, shown_path

        if self.parts.exists() and not self.parts.is_dir():
            raise InputError(f"{shown_path(self.parts)}: not a folder (accepted: the parts folder hfvlab campaign run "
                             "writes)")  # fmt: skip
        files = sorted(self.parts.glob("chunk-*.parquet")) if self.parts.exists() else []
        if not files:
            return pd.DataFrame(columns=list(KEY))
        frames = []
        for f in files:
            check_regular(f, "campaign part", limit=None)  # a folder, a FIFO or a device in a part's place
            try:
                frames.append(pd.read_parquet(f))
            except Exception as exc:  # noqa: BLE001 - named, with the way out
                raise InputError(f"{f}: unreadable part ({type(exc).__name__}); run the campaign again on this folder "
                                 "to recompute it") from None  # fmt: skip
        df = pd.concat(frames, ignore_index=True)
        df = df.drop_duplicates(subset=list(KEY), keep="last")
        return df.sort_values(["sample", "controller_index"]).reset_index(drop=True)
