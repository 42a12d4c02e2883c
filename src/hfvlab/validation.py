"""Validation of parameter, scenario, controller and campaign files: one mechanism for all of them.

The primitive checkers (:func:`number`, :func:`integer`, :func:`choice`, ...) each raise
:class:`hfvlab.errors.InputError` with a one-line message naming the field (``where.key``) and the accepted
range (with its unit) or values. A table of a file is described declaratively by a tuple of :class:`Field`;
:func:`validate` checks a mapping against it (unknown keys refused, listing the known ones; missing required
keys named; every value checked) and :func:`check_attributes` checks the attributes of a frozen dataclass
against the same description::

    VEHICLE = (Field("mass", "(0, 1e6]", "slug/ft", attr="mass_slug_per_ft", required=True), ...)
    values = validate("rigid.vehicle", table, VEHICLE)      # {"mass_slug_per_ft": ..., ...}
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from dataclasses import field as _dc_field
from typing import Any

from .errors import InputError

__all__ = ["Field", "validate", "check_attributes", "keys", "number", "positive", "nonnegative", "integer", "boolean",
           "choice", "string", "vector", "interval", "table", "no_unknown", "read_toml", "read_regular", "range_text",
           "brief", "shown_path", "check_regular", "label", "MAX_SEED", "MAX_INTEGER"]  # fmt: skip


def _fmt(v: float) -> str:
    return "inf" if v == math.inf else "-inf" if v == -math.inf else f"{v:g}"


def range_text(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str = "", nonzero: bool = False) -> str:
    """An interval as text, e.g. ``"(0, inf) s"`` or ``"(-inf, inf), nonzero 1/rad"``.

    Parameters
    ----------
    lo, hi : float
        Bounds (may be infinite).
    lo_open, hi_open : bool
        Open (parenthesis) or closed (bracket) ends.
    unit : str
        Appended after a space when given.
    nonzero : bool
        Zero is excluded (``", nonzero"`` follows the interval).

    Returns
    -------
    str
    """
    text = f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"
    return text + (", nonzero" if nonzero else "") + (f" {unit}" if unit else "")


MAX_SEED = 9_200_000_000_000_000_000
"""Largest seed accepted (9.2e18: a seed is stored as a 64-bit signed integer in result tables, below 2^63)."""

MAX_INTEGER = 2**63 - 1
"""Largest integer a field without an upper bound accepts (a 64-bit signed integer: what a table column, an array
index or a count holds; a TOML integer may have any number of digits)."""

MAX_SHOWN = 80
"""Characters of a value a message quotes; a longer value is summarised (:func:`brief`)."""


def brief(value: Any) -> str:
    """``repr(value)`` for a message, summarised when long: an integer by its digits, a list by its length, text cut.

    Parameters
    ----------
    value : Any

    Returns
    -------
    str
        At most about :data:`MAX_SHOWN` characters, on one line.
    """
    if isinstance(value, int) and not isinstance(value, bool):
        digits = len(str(abs(value))) if abs(value) < 10**4000 else None
        if digits is not None and digits <= 30:
            return repr(value)
        return f"an integer of {digits} digits" if digits is not None else "an integer of more than 4000 digits"
    text = repr(value)
    if len(text) <= MAX_SHOWN:
        return text
    if isinstance(value, list | tuple):
        return f"a list of {len(value)} items ({text[: MAX_SHOWN // 2]}...)"
    return f"{text[: MAX_SHOWN - 3]}... ({len(text)} characters)"


def number(
    field: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    nonzero: bool = False,
) -> float:
    """A finite real number in the given interval (closed unless ``lo_open``/``hi_open``).

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check (booleans are rejected).
    lo, hi : float
        Bounds (infinite bounds are open).
    lo_open, hi_open : bool
        Exclude the bound itself.
    unit : str
        Unit quoted in the message.
    nonzero : bool
        Also refuse 0.

    Returns
    -------
    float

    Raises
    ------
    InputError
        Not a number, not finite, or out of range.
    """
    rt = range_text(lo, hi, lo_open or lo == -math.inf, hi_open or hi == math.inf, unit, nonzero)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{field}: expected a number in {rt}, got {brief(value)}")
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the largest float (a TOML integer of hundreds of digits)
        raise InputError(f"{field} = {brief(value)} is out of range: accepted {rt}") from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok or (nonzero and v == 0.0):
        raise InputError(f"{field} = {v!r} is out of range: accepted {rt}")
    return v


def positive(field: str, value: Any, unit: str = "") -> float:
    """A finite number > 0.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.
    unit : str
        Unit quoted in the message.

    Returns
    -------
    float

    Raises
    ------
    InputError
        Not a finite number > 0.
    """
    return number(field, value, 0.0, lo_open=True, unit=unit)


def nonnegative(field: str, value: Any, unit: str = "") -> float:
    """A finite number >= 0.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.
    unit : str
        Unit quoted in the message.

    Returns
    -------
    float

    Raises
    ------
    InputError
        Not a finite number >= 0.
    """
    return number(field, value, 0.0, unit=unit)


def integer(field: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer (not a boolean) in [lo, hi].

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.
    lo : int
        Smallest accepted value.
    hi : int, optional
        Largest accepted value (default: no limit).

    Returns
    -------
    int

    Raises
    ------
    InputError
        Not an integer, or out of range.
    """
    hi_text = "inf" if hi is None else str(hi)
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        raise InputError(f"{field} = {brief(value)} is out of range: accepted integers in [{lo}, {hi_text}]")
    if hi is None and value > MAX_INTEGER:  # no field counts beyond 64 bits (a step count, a seed, a chunk size)
        raise InputError(f"{field} = {brief(value)} is out of range: accepted integers in [{lo}, {MAX_INTEGER}]")
    return int(value)


def boolean(field: str, value: Any) -> bool:
    """A boolean (``true``/``false`` in TOML).

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.

    Returns
    -------
    bool

    Raises
    ------
    InputError
        Not a boolean.
    """
    if not isinstance(value, bool):
        raise InputError(f"{field} = {brief(value)}: accepted true or false")
    return value


def choice(field: str, value: Any, options: Iterable[Any]) -> Any:
    """One of ``options`` (returned unchanged); booleans never match numbers.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check; its type must be the type of one of the options.
    options : iterable
        Accepted values.

    Returns
    -------
    Any
        ``value``.

    Raises
    ------
    InputError
        Not one of ``options`` (the message lists them).
    """
    opts = tuple(options)
    if isinstance(value, bool) or value not in opts or type(value) not in {type(o) for o in opts}:
        raise InputError(f"{field} = {brief(value)}: accepted {', '.join(repr(o) for o in opts)}")
    return value


def string(field: str, value: Any) -> str:
    """A string.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.

    Returns
    -------
    str

    Raises
    ------
    InputError
        Not a string.
    """
    if not isinstance(value, str):
        raise InputError(f"{field}: expected a string, got {brief(value)}")
    return value


def vector(field: str, value: Any, n: int, item: Any) -> tuple[Any, ...]:
    """A list of exactly ``n`` items, each validated by ``item(field[i], v)``.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        A list or tuple.
    n : int
        Required length.
    item : callable
        ``item(field, value)`` validator of one element (e.g. :func:`number`); its return values are kept.

    Returns
    -------
    tuple
        The validated items.

    Raises
    ------
    InputError
        Not a list or tuple of length ``n``, or an invalid item.
    """
    if not isinstance(value, list | tuple) or len(value) != n:
        raise InputError(f"{field}: expected a list of {n} values, got {brief(value)}")
    return tuple(item(f"{field}[{i}]", v) for i, v in enumerate(value))


def interval(field: str, value: Any, unit: str = "") -> tuple[float, float]:
    """A pair [lo, hi] of finite numbers with lo < hi.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        A list or tuple of two numbers.
    unit : str
        Unit quoted in the message.

    Returns
    -------
    (float, float)

    Raises
    ------
    InputError
        Not two finite numbers, or lo >= hi.
    """
    lo, hi = vector(field, value, 2, lambda f, v: number(f, v, unit=unit))
    if not lo < hi:
        raise InputError(f"{field} = [{lo:g}, {hi:g}]: the lower bound must be below the upper bound")
    return lo, hi


def table(field: str, value: Any) -> Mapping[str, Any]:
    """A mapping (a TOML table).

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Any
        The value to check.

    Returns
    -------
    Mapping
        ``value``.

    Raises
    ------
    InputError
        Not a mapping.
    """
    if not isinstance(value, Mapping):
        raise InputError(f"{field}: expected a table, got {brief(value)}")
    return value


def no_unknown(field: str, value: Mapping[str, Any], known: Iterable[str]) -> None:
    """Check that a table has no keys other than ``known``.

    Parameters
    ----------
    field : str
        Name of the field in the error message (``where.key``).
    value : Mapping
        The table.
    known : iterable of str
        Accepted keys.

    Raises
    ------
    InputError
        Unknown keys (the message lists them and the known ones).
    """
    k = set(known)
    unknown = sorted(set(value) - k)
    if unknown:
        where = f"{field}: " if field else ""
        raise InputError(f"{where}unknown field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(k))}")


def read_toml(path: Any, what: str, error: type[InputError] = InputError) -> dict[str, Any]:
    """Read a TOML file; a missing, unreadable or malformed file raises ``error`` naming the file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is (e.g. ``"scenario file"``), for the message.
    error : type
        The :class:`InputError` subclass to raise.

    Returns
    -------
    dict
        The parsed TOML document.
    """
    import tomllib
    from pathlib import Path

    p = Path(path)
    try:
        text = read_regular(p, what, error).decode("utf-8")
        return tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise error(f"{brief(str(p))}: cannot read {what}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{shown_path(p)}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{shown_path(p)}: not a {what} hfvlab can read: its arrays or tables are nested too deeply") from None


MAX_INPUT_BYTES = 64 * 2**20
"""Largest input file read (64 MiB; checked before reading)."""


def read_regular(path: Any, what: str, error: type[InputError] = InputError, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file: only a regular file no larger than ``limit`` is read (a FIFO, a device such as
    ``/dev/zero`` or a folder is refused, before anything is read).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the message.
    error : type
        The :class:`InputError` subclass to raise.
    limit : int
        Largest size accepted [bytes].

    Returns
    -------
    bytes
    """
    from pathlib import Path

    p = Path(path)
    name = shown_path(p)
    check_regular(p, what, error, limit)
    try:
        with p.open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{name}: cannot read {what}: {exc}") from None
    if len(data) > limit:
        raise error(f"{name}: cannot read {what}: more than {limit} bytes (accepted: at most {limit} bytes)")
    return data


def shown_path(path: Any) -> str:
    """A path as a message shows it: whole when printable and at most 400 characters, else summarised (a newline or
    a NUL in a name never splits the message's line)."""
    text = str(path)
    return text if text.isprintable() and len(text) <= 400 else brief(text)


def check_regular(path: Any, what: str, error: type[InputError] = InputError,
                  limit: int | None = MAX_INPUT_BYTES) -> None:  # fmt: skip
    """Refuse, before anything opens it, an input that is not a regular file of at most ``limit`` bytes (a FIFO
    would block the open, a device such as ``/dev/zero`` never ends, a folder is not a file).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the message.
    error : type
        The :class:`InputError` subclass to raise.
    limit : int or None
        Largest size accepted [bytes]; None: any size (a result's time series).

    Raises
    ------
    InputError
        (``error``) Missing, not a regular file, or too large; the message names the file and what is accepted.
    """
    import stat
    from pathlib import Path

    p = Path(path)
    name = shown_path(p)
    try:
        st = p.stat()
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        raise error(f"{name}: cannot read {what}: {exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise error(f"{name}: cannot read {what}: {kind} (accepted: a regular file)")
    if limit is not None and st.st_size > limit:
        raise error(f"{name}: cannot read {what}: {st.st_size} bytes (accepted: at most {limit} bytes)")


def label(field: str, value: Any) -> str:
    """The name of a controller or a variant: 1-200 printable characters (a newline, a tab or a NUL would break the
    lines of the messages, tables and reports that show it; the name is not a path, folders get a cleaned copy).

    Parameters
    ----------
    field : str
        Name of the field in the error message.
    value : Any
        The value to check.

    Returns
    -------
    str

    Raises
    ------
    InputError
        Not such a string.
    """
    if not isinstance(value, str) or not 0 < len(value) <= 200 or not value.isprintable():
        raise InputError(f"{field} = {brief(value)}: accepted a name of 1-200 printable characters (no newline, "
                         "tab or NUL)")  # fmt: skip
    return value


# ---- declarative fields ------------------------------------------------------------------------------------------
_INTERVAL = re.compile(r"\s*([\[(])\s*([^,\s]+)\s*,\s*([^\])\s]+)\s*([\])])\s*")
KINDS = ("number", "integer", "boolean", "string", "choice", "vector", "table", "any")


OFF = "off"
"""How a TOML file switches off an option that accepts ``None`` (a plan switching off what its base has on)."""


@dataclass(frozen=True)
class Field:
    """One key of a table: what it accepts, in which unit, whether it must be given, and what it means.

    Attributes
    ----------
    key : str
        The key as written in the file.
    accepted : str
        For numbers (and the items of a number vector) the accepted interval, written as the messages print it:
        ``"(0, inf)"``, ``"[0, 1)"``, ``"(0, 1e6]"`` (a parenthesis excludes the bound; infinite bounds are
        excluded); for integers the closed range ``"[1, inf)"``. Ignored by the other kinds.
    unit : str
        Unit quoted in the messages (``"s"``, ``"slug/ft"``; empty for none).
    kind : {"number", "integer", "boolean", "string", "choice", "vector", "table", "any"}
        What the value is; ``"vector"`` is a list of ``length`` numbers in ``accepted``; ``"any"`` is checked by
        the caller (or by ``check``).
    options : tuple
        The accepted values of a ``"choice"``.
    length : int
        Number of items of a ``"vector"``.
    nonzero : bool
        A number that may not be 0.
    required : bool
        :func:`validate` refuses a table without the key.
    default : Any
        What :func:`validate` returns for an absent key (as given; not checked).
    allow_none : bool
        ``None`` is accepted (an option that is off). TOML has no null: a file says ``"off"``, read as ``None``.
    attr : str
        Name of the attribute or argument the value goes to (default: ``key``).
    check : callable, optional
        ``check(name, value) -> value`` replacing the check of ``kind`` (for values no kind describes).
    doc : str
        One line on what the field is.
    bounds : (float, float, bool, bool)
        ``accepted`` parsed: lo, hi and whether each end is open (set by the constructor).
    """

    key: str
    accepted: str = "(-inf, inf)"
    unit: str = ""
    kind: str = "number"
    options: tuple[Any, ...] = ()
    length: int = 0
    nonzero: bool = False
    required: bool = False
    default: Any = None
    allow_none: bool = False
    attr: str = ""
    check: Callable[[str, Any], Any] | None = None
    doc: str = ""
    bounds: tuple[float, float, bool, bool] = _dc_field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Field {self.key!r}: kind {self.kind!r} is none of {', '.join(KINDS)}")
        m = _INTERVAL.fullmatch(self.accepted)
        if m is None:
            raise ValueError(f"Field {self.key!r}: accepted = {self.accepted!r} is not an interval like '(0, inf)'")
        lo, hi = float(m.group(2)), float(m.group(3))
        if self.kind == "integer" and (m.group(1) == "(" or not math.isfinite(lo)):
            raise ValueError(f"Field {self.key!r}: an integer range starts with a closed finite bound, '[n, ...'")
        object.__setattr__(self, "bounds", (lo, hi, m.group(1) == "(" or lo == -math.inf,
                                            m.group(4) == ")" or hi == math.inf))  # fmt: skip
        if not self.attr:
            object.__setattr__(self, "attr", self.key)

    def accepted_text(self) -> str:
        """What the field accepts, as the messages say it (``"(0, 1e+06] slug/ft"``, ``"true or false"``).

        Returns
        -------
        str
        """
        lo, hi, lo_open, hi_open = self.bounds
        if self.kind in ("number", "vector"):
            text = range_text(lo, hi, lo_open, hi_open, self.unit, self.nonzero)
            return text if self.kind == "number" else f"{self.length} values, each in {text}"
        if self.kind == "integer":
            return f"integers in [{int(lo)}, {'inf' if hi == math.inf else int(hi)}]"
        if self.kind == "choice":
            return ", ".join(repr(o) for o in self.options)
        return {"boolean": "true or false", "string": "a string", "table": "a table"}.get(self.kind, "a value")

    def validated(self, name: str, value: Any, error: type[InputError] = InputError) -> Any:
        """``value`` checked (and converted: numbers to float, vectors to tuples).

        Parameters
        ----------
        name : str
            Name of the field in the message (``where.key``, or ``where.key[i]`` for one item).
        value : Any
            The value.
        error : type
            The :class:`InputError` subclass to raise.

        Returns
        -------
        Any
            The value as the field holds it.

        Raises
        ------
        InputError
            (``error``) The value is not accepted; the one-line message names ``name`` and what it accepts.
        """
        if self.allow_none and (value is None or (isinstance(value, str) and value == OFF)):
            return None
        try:
            return self._validated(name, value)
        except InputError as exc:
            if self.allow_none:  # say how to switch it off, too
                raise (type(exc) if isinstance(exc, error) else error)(f'{exc}, or "{OFF}"') from None
            if isinstance(exc, error):
                raise
            raise error(str(exc)) from None

    def _validated(self, name: str, value: Any) -> Any:
        if self.check is not None:
            return self.check(name, value)
        lo, hi, lo_open, hi_open = self.bounds
        if self.kind == "number":
            return number(name, value, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=self.unit, nonzero=self.nonzero)
        if self.kind == "vector":
            return vector(name, value, self.length, lambda f, x: number(f, x, lo, hi, lo_open=lo_open, hi_open=hi_open,
                                                                        unit=self.unit, nonzero=self.nonzero))  # fmt: skip
        if self.kind == "integer":
            return integer(name, value, int(lo), None if hi == math.inf else int(hi))
        if self.kind == "boolean":
            return boolean(name, value)
        if self.kind == "string":
            return string(name, value)
        if self.kind == "choice":
            return choice(name, value, self.options)
        if self.kind == "table":
            return table(name, value)
        return value


def keys(fields: Iterable[Field]) -> tuple[str, ...]:
    """The keys of some fields, in order.

    Parameters
    ----------
    fields : iterable of Field

    Returns
    -------
    tuple of str
    """
    return tuple(f.key for f in fields)


def validate(where: str, value: Any, fields: Iterable[Field], error: type[InputError] = InputError) -> dict[str, Any]:
    """Check a table against its fields: no unknown key, every required key given, every value accepted.

    Parameters
    ----------
    where : str
        Name of the table in the messages (``"rigid.vehicle"``; each field is named ``where.key``).
    value : Any
        The table (a mapping).
    fields : iterable of Field
        Every key the table may hold.
    error : type
        The :class:`InputError` subclass to raise.

    Returns
    -------
    dict
        ``attr -> value`` for every field: the validated value, or the field's default when the key is absent.

    Raises
    ------
    InputError
        (``error``) Not a table; unknown keys (the message lists the known ones); a missing required key (the
        message says what it accepts); a value not accepted.
    """
    spec = tuple(fields)
    try:
        t = table(where, value)
        no_unknown(where, t, keys(spec))
    except InputError as exc:
        raise (exc if isinstance(exc, error) else error(str(exc))) from None
    out: dict[str, Any] = {}
    for f in spec:
        name = f"{where}.{f.key}" if where else f.key
        if f.key in t:
            out[f.attr] = f.validated(name, t[f.key], error)
        elif f.required:
            raise error(f"{name}: missing required value (accepted {f.accepted_text()})")
        else:
            out[f.attr] = copy.copy(f.default)  # a fresh [] or {} for each table
    return out


def check_attributes(obj: Any, where: str, fields: Iterable[Field]) -> dict[str, Any]:
    """Check attributes of an object (a dataclass, from its ``__post_init__``) against their fields.

    An object built in Python is so held to what a file may hold.

    Parameters
    ----------
    obj : Any
        The object; attribute ``f.attr`` of each field is checked.
    where : str
        Prefix of the names in the messages (``"controller"``, ``"gains.Q"``).
    fields : iterable of Field
        The fields to check.

    Returns
    -------
    dict
        ``attr -> validated value`` (floats for numbers, tuples for vectors), for the caller to store.

    Raises
    ------
    InputError
        A value not accepted (the message names ``where.key``).
    """
    return {f.attr: f.validated(f"{where}.{f.key}", getattr(obj, f.attr)) for f in fields}
