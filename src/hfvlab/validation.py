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
    """A finite real number in the given interval (closed unless ``lo_open``/``hi_open``)."""
    rt = range_text(lo, hi, lo_open or lo == -math.inf, hi_open or hi == math.inf, unit)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{field}: expected a number in {rt}, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise InputError(f"{field} = {v!r} is out of range: accepted {rt}")
    return v


def positive(field: str, value: Any, unit: str = "") -> float:
    return number(field, value, 0.0, lo_open=True, unit=unit)


def nonnegative(field: str, value: Any, unit: str = "") -> float:
    return number(field, value, 0.0, unit=unit)


def integer(field: str, value: Any, lo: int, hi: int | None = None) -> int:
    hi_text = "inf" if hi is None else str(hi)
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        raise InputError(f"{field} = {value!r} is out of range: accepted integers in [{lo}, {hi_text}]")
    return int(value)


def boolean(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"{field} = {value!r}: accepted true or false")
    return value


def choice(field: str, value: Any, options: Iterable[Any]) -> Any:
    """One of ``options`` (returned unchanged); booleans never match numbers."""
    opts = tuple(options)
    if isinstance(value, bool) or value not in opts or type(value) not in {type(o) for o in opts}:
        raise InputError(f"{field} = {value!r}: accepted {', '.join(repr(o) for o in opts)}")
    return value


def string(field: str, value: Any) -> str:
    if not isinstance(value, str):
        raise InputError(f"{field}: expected a string, got {value!r}")
    return value


def vector(field: str, value: Any, n: int, item: Any) -> tuple[Any, ...]:
    """A list of exactly ``n`` items, each validated by ``item(field[i], v)``."""
    if not isinstance(value, list | tuple) or len(value) != n:
        raise InputError(f"{field}: expected a list of {n} values, got {value!r}")
    return tuple(item(f"{field}[{i}]", v) for i, v in enumerate(value))


def interval(field: str, value: Any, unit: str = "") -> tuple[float, float]:
    """A pair [lo, hi] of finite numbers with lo < hi."""
    lo, hi = vector(field, value, 2, lambda f, v: number(f, v, unit=unit))
    if not lo < hi:
        raise InputError(f"{field} = [{lo:g}, {hi:g}]: the lower bound must be below the upper bound")
    return lo, hi


def table(field: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError(f"{field}: expected a table, got {value!r}")
    return value


def no_unknown(field: str, value: Mapping[str, Any], known: Iterable[str]) -> None:
    k = set(known)
    unknown = sorted(set(value) - k)
    if unknown:
        where = f"{field}: " if field else ""
        raise InputError(f"{where}unknown field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(k))}")
