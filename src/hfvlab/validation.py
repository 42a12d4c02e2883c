"""Small validators shared by configuration, scenario and campaign files.

Each raises :class:`hfvlab.errors.InputError` with a message naming the field (``where.key``) and
the accepted range or values.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from .errors import InputError


def _fmt(v: float) -> str:
    return "inf" if v == math.inf else "-inf" if v == -math.inf else f"{v:g}"


def range_text(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str = "") -> str:
    """An interval as text, e.g. ``"(0, inf) s"``.

    Parameters
    ----------
    lo, hi : float
        Bounds (may be infinite).
    lo_open, hi_open : bool
        Open (parenthesis) or closed (bracket) ends.
    unit : str
        Appended after a space when given.

    Returns
    -------
    str
    """
    text = f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"
    return text + (f" {unit}" if unit else "")


def number(
    field: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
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

    Returns
    -------
    float

    Raises
    ------
    InputError
        Not a number, not finite, or out of range.
    """
    rt = range_text(lo, hi, lo_open or lo == -math.inf, hi_open or hi == math.inf, unit)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{field}: expected a number in {rt}, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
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
        raise InputError(f"{field} = {value!r} is out of range: accepted integers in [{lo}, {hi_text}]")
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
        raise InputError(f"{field} = {value!r}: accepted true or false")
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
        raise InputError(f"{field} = {value!r}: accepted {', '.join(repr(o) for o in opts)}")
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
        raise InputError(f"{field}: expected a string, got {value!r}")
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
        raise InputError(f"{field}: expected a list of {n} values, got {value!r}")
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
        raise InputError(f"{field}: expected a table, got {value!r}")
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
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot read {what}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{p}: not a {what} hfvlab can read: its arrays or tables are nested too deeply") from None
