"""Simulation results: labelled signals, a status with time, channel and message, metrics, metadata."""

from __future__ import annotations

import enum
import io
import json
import math
import re
from collections import namedtuple
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write_all, remove_stale_temporaries
from .layout import SIGNAL_NAMES, SIGNAL_UNITS, ClosedLoopLayout, layout_from_record

__all__ = ["Status", "STATUS", "Failure", "SimulationResult", "CHANNEL_NAMES", "channel_name"]


class Status(enum.IntEnum):
    """How a run ended.

    OK: the horizon was flown inside every box. CONSTRAINT_VIOLATED: a state left the scenario's
    constraint box (the run stops there when the controller uses the barrier; otherwise the first
    violation is recorded and the run flies on). DIVERGED: a state left the wide divergence envelope.
    NONFINITE: a state became NaN or infinite. NUSSBAUM_OVERFLOW: |omega_i| exceeded omega_max (D20).
    STEP_SIZE: the accuracy-controlled step fell below its minimum (or the step budget ran out)
    without a state leaving a box.
    """

    OK = 0
    CONSTRAINT_VIOLATED = 1
    DIVERGED = 2
    NONFINITE = 3
    NUSSBAUM_OVERFLOW = 4
    STEP_SIZE = 5


_STATUS_TYPE: Any = namedtuple("STATUS", [s.name for s in Status])  # type: ignore[misc]
STATUS: Any = _STATUS_TYPE(*[int(s) for s in Status])
"""The status codes as plain integers, for compiled code (which reads them as constants)."""

CHANNEL_NAMES = ("V", "h", "gamma", "alpha", "Q")
WRITTEN_FORMATS = ("parquet", "csv", "mat")
"""The formats of ``timeseries.<format>`` :meth:`SimulationResult.write` writes and :meth:`SimulationResult.load` reads."""
RUN_FILES = ("metrics.json", "result.npz", "result.json")
"""The other files of a run's folder (beside ``timeseries.<format>``)."""
FILES_KEY = "files"
"""Key of ``metrics.json`` and ``result.json`` holding the SHA-256 of the data file written with it (by name)."""


def channel_name(index: int, layout: ClosedLoopLayout) -> str:
    """The name of closed-loop state element ``index`` (a failure's channel).

    Parameters
    ----------
    index : int
        Element of the closed-loop state (V, h, gamma, alpha, Q are 0..4); < 0 for none.
    layout : ClosedLoopLayout
        Names the state elements.

    Returns
    -------
    str
        E.g. ``"alpha"``, ``"omega4"``, ``"W_Q[3]"``; empty for a negative index.
    """
    return layout.names[index] if index >= 0 else ""


@dataclass(frozen=True)
class Failure:
    """Where and when a run failed.

    Attributes
    ----------
    time_s : float
        Time of the event [s].
    channel : str
        What failed (``"alpha"``, ``"omega4"``, a state name; see :func:`channel_name`).
    message : str
        One line with the bound and the value reached.
    """

    time_s: float
    channel: str
    message: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form.

        Returns
        -------
        dict
            ``time_s`` [s], ``channel``, ``message``.
        """
        return {"time_s": self.time_s, "channel": self.channel, "message": self.message}


@dataclass
class SimulationResult:
    """A recorded closed-loop run.

    Attributes
    ----------
    t : ndarray (T,)
        Recording times [s].
    states : ndarray (T, n)
        Closed-loop states, labelled by ``layout.names``.
    signals : ndarray (T, len(SIGNAL_NAMES))
        Algebraic signals (commands, applied inputs, N_i, beta, errors, references ...).
    status : Status
        How the run ended.
    layout : ClosedLoopLayout
        Names and slices of the closed-loop state.
    failure : Failure or None
        Time, channel and message of what ended the run (None for OK), or of the first constraint
        violation when the run flew on past it to the horizon.
    first_violation : Failure or None
        The first time a state left the constraint box (also when the run flew on and ended otherwise).
    metrics : dict
        Tracking and effort indices (D22) over the flown time, see :mod:`hfvlab.metrics`.
    margins : dict
        Closest approach to every lower and upper bound, per state, in display units.
    meta : dict
        Scenario id and contents, parameter set, controller configuration, package version, dt,
        wall time.
    """

    t: np.ndarray
    states: np.ndarray
    signals: np.ndarray
    layout: ClosedLoopLayout
    status: Status
    failure: Failure | None
    first_violation: Failure | None
    metrics: dict[str, float]
    margins: dict[str, dict[str, float]]
    meta: dict[str, Any] = field(default_factory=dict)

    # ---- access by name ---------------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        """True when the status is OK."""
        return self.status == Status.OK

    @property
    def t_end_s(self) -> float:
        """Time of the last record [s] (0 when nothing was recorded)."""
        return float(self.t[-1]) if self.t.size else 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        """A state element (``"alpha"``, ``"omega1"``, ``"W_V[0]"``), a state block (``"ctrl.W_Q"``)
        or a signal (``"Phi"``, ``"N4"``)."""
        if name in self.layout.names:
            return self.states[:, self.layout.names.index(name)]
        if name in SIGNAL_NAMES:
            return self.signals[:, SIGNAL_NAMES.index(name)]
        if name in self.layout.slices:
            return self.states[:, self.layout.slices[name]]
        raise KeyError(f"no signal {name!r}; see result.names()")

    def names(self) -> tuple[str, ...]:
        """Every name accepted by ``result[name]`` for one column.

        Returns
        -------
        tuple of str
            The state labels of ``layout.names`` followed by :data:`~hfvlab.sim.layout.SIGNAL_NAMES`.
        """
        return tuple(self.layout.names) + SIGNAL_NAMES

    def W_norm(self, channel: str) -> np.ndarray:
        """||W^_x|| over time for channel V, h, gamma, alpha or Q.

        Parameters
        ----------
        channel : {"V", "h", "gamma", "alpha", "Q"}
            The fuzzy approximator (built-in family only).

        Returns
        -------
        ndarray, shape (T,)
            Euclidean norm of the fuzzy weights at each record.
        """
        return np.linalg.norm(self[f"ctrl.W_{channel}"], axis=1)

    def box_margins(self) -> dict[str, np.ndarray]:
        """Distance of each constrained state to its lower and upper bound over time, as a fraction of the box
        width (``"alpha.lower"``, ``"alpha.upper"``, ...; negative outside the box).

        Returns
        -------
        dict of str to ndarray, shape (T,)
            (x - lo)/(hi - lo) and (hi - x)/(hi - lo) per state; empty without scenario metadata.
        """
        box = self.meta.get("scenario", {}).get("constraints")
        if not box:
            return {}
        out = {}
        for name, key in zip(CHANNEL_NAMES, ("V_ft_s", "h_ft", "gamma_deg", "alpha_deg", "Q_deg_s"), strict=True):
            lo, hi = box[key]
            k = 180.0 / math.pi if key.endswith(("deg", "deg_s")) else 1.0
            x = self[name] * k
            out[f"{name}.lower"] = (x - lo) / (hi - lo)
            out[f"{name}.upper"] = (hi - x) / (hi - lo)
        return out

    def to_pandas(self) -> Any:
        """All recorded signals as a DataFrame (time in column ``t``), with units in ``df.attrs['units']``.

        Returns
        -------
        pandas.DataFrame, T rows
            ``t``, every state, every signal (``sig.<name>`` when a state has the same name), the box
            margins (``margin.<state>.lower``/``upper``) and, for the built-in family, ``W_norm_<channel>``.
        """
        import pandas as pd

        cols = {"t": self.t}
        units = {"t": "s"}
        for i, n in enumerate(self.layout.names):
            cols[n] = self.states[:, i]
            units[n] = self.layout.units[i]
        for i, n in enumerate(SIGNAL_NAMES):
            if n in cols:
                n = f"sig.{n}"
            cols[n] = self.signals[:, i]
            units[n] = SIGNAL_UNITS[i]
        for key, val in self.box_margins().items():
            cols[f"margin.{key}"] = val
            units[f"margin.{key}"] = "box width"
        if self.layout.is_family:
            for ch in CHANNEL_NAMES:
                cols[f"W_norm_{ch}"] = self.W_norm(ch)
                units[f"W_norm_{ch}"] = "-"
        df = pd.DataFrame(cols)
        df.attrs["units"] = units
        return df

    # ---- files ------------------------------------------------------------------------------------------
    def __repr__(self) -> str:
        """One line: scenario, controller, status, time flown, samples recorded (never the arrays)."""
        return (f"SimulationResult({self.meta.get('scenario_id', '?')!s} with {self.meta.get('controller_name', '?')!s}: "
                f"{self.status.name}, {self.t_end_s:.6g} s flown, {self.t.size} samples x {len(self.names())} signals)")  # fmt: skip

    def summary(self, out: str | Path | None = None, fmt: str = "parquet") -> str:
        """What ``hfvlab simulate`` prints: status, time flown, cost, failure, the indices and the box margins.

        Parameters
        ----------
        out : str or Path, optional
            A folder the result was written to (named on the last line).
        fmt : str
            Its time-series format.

        Returns
        -------
        str
            Some lines of text (the dict of ``metrics.json`` is :meth:`record`).
        """
        res = self
        m = res.metrics
        ig = res.meta["integration"]
        how = (
            f"rk4, dt = {ig['dt_s']:g} s" if ig["method"] == "rk4" else f"{ig['method']}, tolerance {ig['tolerance']:g}"
        )
        from ..validation import shown_path as shown  # a name that is not printable never splits the line

        lines = [
            f"{shown(res.meta['scenario_id'])} / {shown(res.meta['controller_name'])} "
            f"(set '{shown(res.meta['parameter_set'])}', "
            f"{how}): {res.status.name}, flown to t = {res.t_end_s:.3f} s in {res.meta['wall_time_s']:.2f} s wall "
            f"({ig['steps']} steps, {ig['rejected']} rejected, {ig['rhs_evaluations'] + ig['output_evaluations']} "
            "evaluations)",
        ]
        if res.failure is not None:
            lines.append(f"  failure: {res.failure.message}")
        if res.first_violation is not None and res.first_violation is not res.failure:
            lines.append(f"  first violation: {res.first_violation.message}")
        lines.append(
            f"  IAE_V {m['IAE_V']:.4g}  ITAE_V {m['ITAE_V']:.4g}  RMSE_V {m['RMSE_V']:.4g}   "
            f"IAE_h {m['IAE_h']:.4g}  ITAE_h {m['ITAE_h']:.4g}  RMSE_h {m['RMSE_h']:.4g}"
        )
        lines.append(
            f"  MACA Phi {m['MACA_Phi']:.4g}  Phi' {m['MACA_Phi_rate']:.4g}  de {m['MACA_de_deg']:.4g} deg  "
            f"de' {m['MACA_de_rate_deg']:.4g} deg/s"
        )
        marg = ", ".join(f"{k} {v['lower']:.3g}/{v['upper']:.3g} {v['unit']}" for k, v in res.margins.items())
        lines.append(f"  closest approach to lower/upper bounds: {marg}")
        if out is not None:
            lines.append(f"  wrote {out}/timeseries.{fmt} and {out}/metrics.json")
        return "\n".join(lines)

    def record(self) -> dict[str, Any]:
        """The content of ``metrics.json`` (without the layout).

        Returns
        -------
        dict
            ``status``, ``t_end_s``, ``failure``, ``first_violation``, ``metrics``, ``margins`` and the
            entries of ``meta``.
        """
        return {
            "status": self.status.name,
            "t_end_s": self.t_end_s,
            "failure": self.failure.as_dict() if self.failure else None,
            "first_violation": self.first_violation.as_dict() if self.first_violation else None,
            "metrics": self.metrics,
            "margins": self.margins,
            **self.meta,
        }

    def write(self, out_dir: str | Path, fmt: str = "parquet") -> Path:
        """Write ``timeseries.<fmt>`` and ``metrics.json`` into ``out_dir``, atomically as a pair; returns the folder.

        Every format keeps the units: Parquet in its schema metadata (key ``hfvlab.units``, a JSON object column ->
        unit), CSV by plain column names (the units in ``metrics.json``), MAT as one struct ``run`` of column vectors (MATLAB's
        habit: ``plot(run.t, run.h)``; field names with ``.``, ``[``, ``]`` replaced by ``_``) beside the structs
        ``units`` and ``names`` (field -> column name). ``metrics.json`` also holds the layout,
        so that :meth:`load` reads a Parquet folder back, and the name and SHA-256 of its time series (key
        ``files``), so that :meth:`load` never pairs it with another run's.

        Both files are written to temporary names first and renamed only once both are whole, the time series
        first (:func:`hfvlab.files.atomic_write_all`): a full disk leaves a run already in the folder as it was;
        a process killed between the two renames leaves a folder :meth:`load` refuses (the hash differs), never
        a mismatched pair.

        Parameters
        ----------
        out_dir : str or Path
            Folder (created if needed; existing files of the same names are replaced).
        fmt : {"parquet", "csv", "mat"}
            Format of the time series.

        Returns
        -------
        Path
            ``out_dir``.
        """
        return self._into(Path(out_dir), lambda out: self._write_files(out, fmt))

    def _into(self, out: Path, write: Any) -> Path:
        """``write(out)`` into the folder ``out`` (made if needed; a folder made for it and left empty is removed
        when the write fails), after removing the temporaries a killed write of a run left there."""
        made = not out.exists()
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out, [*RUN_FILES, *(f"timeseries.{f}" for f in WRITTEN_FORMATS)])
        try:
            write(out)
        except BaseException:
            if made and not any(out.iterdir()):  # a folder made for this run and left empty: not left behind
                out.rmdir()
            raise
        return out

    def _write_files(self, out: Path, fmt: str) -> None:
        """The files of :meth:`write`, into the existing folder ``out``."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if fmt not in WRITTEN_FORMATS:
            from ..errors import InputError

            raise InputError(f"format = {fmt!r}: accepted 'parquet', 'csv', 'mat'")
        df = self.to_pandas()
        units = df.attrs.pop("units")
        df.attrs = {}
        if fmt == "parquet":
            table = pa.Table.from_pandas(df, preserve_index=False)
            table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                                   b"hfvlab.units": json.dumps(units).encode()})  # fmt: skip

            def series(tmp: Path) -> None:
                pq.write_table(table, tmp)
        elif fmt == "csv":  # the columns by their names (df["V"]), the units in metrics.json

            def series(tmp: Path) -> None:
                df.to_csv(tmp, index=False, float_format="%.17g")
        else:
            from scipy.io import savemat

            key = {c: re.sub(r"[^A-Za-z0-9_]", "_", c) for c in df.columns}
            data: dict[str, Any] = {"run": {key[c]: df[c].to_numpy().reshape(-1, 1) for c in df.columns},
                                    "units": {key[c]: units[c] for c in df.columns},
                                    "names": {key[c]: c for c in df.columns}}  # fmt: skip

            def series(tmp: Path) -> None:
                with tmp.open("wb") as fh:
                    savemat(fh, data, do_compression=True)

        doc = {**self.record(), "layout": self.layout.to_record(), "units": units}
        self._write_pair(out / f"timeseries.{fmt}", series, out / "metrics.json", doc, indent=2)

    @staticmethod
    def _write_pair(data: Path, write_data: Any, meta: Path, doc: dict[str, Any], indent: int) -> None:
        """``data`` (written by ``write_data``) and the JSON ``meta`` holding ``doc`` and the data's SHA-256, written
        as a pair (:func:`hfvlab.files.atomic_write_all`, the data first)."""
        digest: dict[str, str] = {}

        def write_data_hashed(tmp: Path) -> None:
            write_data(tmp)
            digest[data.name] = _sha256(tmp.read_bytes())

        def write_meta(tmp: Path) -> None:
            tmp.write_text(json.dumps(_jsonable({**doc, FILES_KEY: digest}), indent=indent) + "\n", encoding="utf-8")

        atomic_write_all({data: write_data_hashed, meta: write_meta})

    def save(self, out_dir: str | Path) -> Path:
        """Write the result exactly (``result.npz`` + ``result.json``) for :meth:`load`; returns the folder.

        The two files are written as a pair, as by :meth:`write` (``result.json`` holds the SHA-256 of
        ``result.npz``).

        Parameters
        ----------
        out_dir : str or Path
            Folder (created if needed).

        Returns
        -------
        Path
            ``out_dir``.
        """

        def save_npz(tmp: Path) -> None:
            with tmp.open("wb") as fh:  # a file object: numpy would append ".npz" to a path
                np.savez_compressed(fh, t=self.t, states=self.states, signals=self.signals)

        doc = {
            "layout": self.layout.to_record(),
            "first_violation": self.first_violation.as_dict() if self.first_violation else None,
            **self.record(),
        }
        return self._into(Path(out_dir), lambda out: self._write_pair(out / "result.npz", save_npz,
                                                                      out / "result.json", doc, indent=1))  # fmt: skip

    @classmethod
    def load(cls, out_dir: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save` or by :meth:`write` (``hfvlab simulate --out``).

        Parameters
        ----------
        out_dir : str or Path
            The folder holding ``result.npz`` and ``result.json``, or ``timeseries.<format>`` and ``metrics.json``.

        Returns
        -------
        SimulationResult
            Non-finite metrics (stored as null) come back as NaN.

        Raises
        ------
        InputError
            The folder holds no readable run, or its data file is not the one its metadata names (another run's, or
            a write that was interrupted): one line naming the folder.
        """
        from ..errors import InputError

        d = Path(out_dir)
        try:
            written = [f for f in WRITTEN_FORMATS if (d / f"timeseries.{f}").exists()]
            if not (d / "result.npz").exists() and written:
                return cls._load_written(d, written[0])
            doc = json.loads((d / "result.json").read_text())
            arr = np.load(io.BytesIO(_checked(d, doc, "result.npz", "result.json")))
            return cls._from_record(doc, layout_from_record(doc.pop("layout")), arr["t"], arr["states"],
                                    arr["signals"])  # fmt: skip
        except InputError:
            raise
        except Exception as exc:  # noqa: BLE001 - a truncated, damaged or foreign folder: one line naming it
            first = str(exc).splitlines()[0][:160] if str(exc) else ""
            raise InputError(f"{d}: not a run hfvlab can read ({type(exc).__name__}: {first}); accepted: a folder "
                             "written by hfvlab simulate --out (Parquet) or SimulationResult.save") from None  # fmt: skip

    @classmethod
    def _from_record(cls, doc: dict[str, Any], layout: ClosedLoopLayout, t: np.ndarray, states: np.ndarray,
                     signals: np.ndarray) -> SimulationResult:  # fmt: skip
        """A result from its arrays and the dict of :meth:`record` (what is left of it becomes ``meta``)."""
        fail, viol = doc.pop("failure"), doc.pop("first_violation")
        status = Status[doc.pop("status")]
        doc.pop("t_end_s")
        metrics = {k: (math.nan if v is None else v) for k, v in doc.pop("metrics").items()}
        margins = doc.pop("margins")
        failure = Failure(**fail) if fail else None
        first = Failure(**viol) if viol else None
        if failure is not None and first is not None and first == failure:
            first = failure
        return cls(t, states, signals, layout, status, failure, first, metrics, margins, doc)

    @classmethod
    def _load_written(cls, d: Path, fmt: str = "parquet") -> SimulationResult:
        """A folder written by :meth:`write`: the arrays from the columns of ``timeseries.<fmt>`` (Parquet, CSV or
        MAT), the rest from ``metrics.json``."""
        import pandas as pd

        from ..errors import InputError

        doc = json.loads((d / "metrics.json").read_text())
        if "layout" not in doc:
            raise InputError(f"{d}: written by an earlier hfvlab without its layout; simulate it again to load it")
        named = list(doc.get(FILES_KEY) or {})  # the time series metrics.json belongs to (an earlier hfvlab: none)
        if named:
            fmt = named[0].removeprefix("timeseries.")
            if len(named) != 1 or fmt not in WRITTEN_FORMATS:
                raise InputError(f"{d}: metrics.json names {named!r} as its time series; accepted one "
                                 f"timeseries.<{'|'.join(WRITTEN_FORMATS)}>")  # fmt: skip
        data = io.BytesIO(_checked(d, doc, f"timeseries.{fmt}", "metrics.json"))
        layout = layout_from_record(doc.pop("layout"))
        doc.pop("units", None)
        if fmt == "parquet":
            df = pd.read_parquet(data)
        elif fmt == "csv":
            df = pd.read_csv(data)  # 17 digits: the same doubles
        else:
            from scipy.io import loadmat

            m = loadmat(data, simplify_cells=True)
            cols = m.get("run", m)  # one struct of column vectors (an earlier hfvlab wrote one variable per column)
            df = pd.DataFrame({name: np.atleast_1d(cols[key]).ravel() for key, name in m["names"].items()})
        names = list(layout.names)
        sig = [f"sig.{n}" if n in names else n for n in SIGNAL_NAMES]  # as to_pandas names them
        return cls._from_record(doc, layout, df["t"].to_numpy(), df[names].to_numpy(), df[sig].to_numpy())


def _sha256(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()


def _checked(d: Path, doc: dict[str, Any], name: str, meta: str) -> bytes:
    """The bytes of ``d/name``, checked against the SHA-256 the metadata ``doc`` (read from ``meta``) holds for it
    (and removed from ``doc``); a file the metadata does not name (an earlier hfvlab wrote none) is read as it is."""
    from ..errors import InputError

    data = (d / name).read_bytes()
    want = (doc.pop(FILES_KEY, None) or {}).get(name)
    if want is not None and _sha256(data) != want:
        raise InputError(f"{d}: not a run hfvlab can read: {name} does not belong to {meta} (not the SHA-256 it "
                         "holds: another run's, or a write cut short); accepted: a run written whole (write it again)")  # fmt: skip
    return data


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
