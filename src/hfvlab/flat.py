"""Declarative flat layouts: named blocks of a float vector, from which every offset, name and unit follows.

Compiled code reads its data from flat float64 vectors (Numba compiles a function once and any
values can then be flown). A :class:`FlatLayout` declares such a vector once, as a list of blocks
``(name, size, unit, labels)``, and generates everything else from it:

- ``layout.at``: a named tuple of the blocks' offsets (``x[CS.at.omega + i]``); Numba freezes a global
  named tuple of ints as compile-time constants, so compiled code indexes by name at no cost;
- ``layout.names`` and ``layout.units``: one label and one unit per element (column names, files);
- ``layout.pack(values)``: the vector from a mapping of block name to values, every block given once
  with its size (a missing, unknown or mis-sized block is an error naming it);
- ``layout.unpack(vector)``: the inverse, a mapping of block name to value(s).

Nothing here is numbered by hand; a block's offset is the sum of the sizes before it.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Block", "FlatLayout"]


@dataclass(frozen=True)
class Block:
    """One named block of a flat vector.

    Attributes
    ----------
    name : str
        Identifier (a valid Python name: it becomes a field of :attr:`FlatLayout.at`).
    size : int
        Number of elements, >= 1.
    unit : str or tuple of str
        Unit of every element, or one unit per element.
    labels : tuple of str
        Element labels (default: ``name`` for a scalar, ``name[k]`` otherwise).
    doc : str
        What the block holds.
    scale : float or tuple of float
        Typical size of an element, in its unit (the absolute tolerance of an accuracy-controlled
        integration is a fraction of it).
    """

    name: str
    size: int = 1
    unit: str | tuple[str, ...] = "-"
    labels: tuple[str, ...] = ()
    doc: str = ""
    scale: float | tuple[float, ...] = 1.0

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"block name {self.name!r} is not an identifier")
        if not isinstance(self.size, int) or self.size < 1:
            raise ValueError(f"block {self.name}: size {self.size!r} must be a positive integer")
        if self.labels and len(self.labels) != self.size:
            raise ValueError(f"block {self.name}: {len(self.labels)} labels for {self.size} elements")
        if isinstance(self.unit, tuple) and len(self.unit) != self.size:
            raise ValueError(f"block {self.name}: {len(self.unit)} units for {self.size} elements")
        if isinstance(self.scale, tuple) and len(self.scale) != self.size:
            raise ValueError(f"block {self.name}: {len(self.scale)} scales for {self.size} elements")

    @property
    def element_labels(self) -> tuple[str, ...]:
        """One label per element."""
        if self.labels:
            return self.labels
        return (self.name,) if self.size == 1 else tuple(f"{self.name}[{k}]" for k in range(self.size))

    @property
    def element_units(self) -> tuple[str, ...]:
        """One unit per element."""
        return self.unit if isinstance(self.unit, tuple) else (self.unit,) * self.size

    @property
    def element_scales(self) -> tuple[float, ...]:
        """One typical size per element."""
        return self.scale if isinstance(self.scale, tuple) else (float(self.scale),) * self.size


class FlatLayout:
    """A flat float64 vector declared as an ordered list of :class:`Block`.

    Parameters
    ----------
    what : str
        What the vector is (used in error messages, e.g. ``"controller parameters"``).
    blocks : sequence of Block or tuple
        The blocks in order; a tuple is passed to :class:`Block` (``(name, size, unit, labels, doc)``).

    Examples
    --------
    >>> L = FlatLayout("demo", [("gain", 2), ("offset", 1, "ft")])
    >>> L.at.offset, L.size, L.names
    (2, 3, ('gain[0]', 'gain[1]', 'offset'))
    >>> L.pack({"gain": [1.0, 2.0], "offset": 3.0}).tolist()
    [1.0, 2.0, 3.0]
    """

    def __init__(self, what: str, blocks: Sequence[Block | tuple[Any, ...]]) -> None:
        self.what = what
        self.blocks: tuple[Block, ...] = tuple(b if isinstance(b, Block) else Block(*b) for b in blocks)
        names = [b.name for b in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"{what}: duplicate block names")
        offsets: list[int] = []
        k = 0
        for b in self.blocks:
            offsets.append(k)
            k += b.size
        self.size: int = k
        self._offsets = dict(zip(names, offsets, strict=True))
        offsets_type: Any = namedtuple("Offsets", names)  # type: ignore[misc]
        self.at: Any = offsets_type(*offsets)
        """Named tuple of the blocks' offsets (compile-time constants in compiled code)."""

    # ---- names -------------------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """One label per element, in order."""
        return tuple(lab for b in self.blocks for lab in b.element_labels)

    @property
    def units(self) -> tuple[str, ...]:
        """One unit per element, in order."""
        return tuple(u for b in self.blocks for u in b.element_units)

    @property
    def scales(self) -> np.ndarray:
        """One typical size per element, in order (shape (size,))."""
        return np.array([s for b in self.blocks for s in b.element_scales])

    def offset(self, name: str) -> int:
        """The offset of block ``name``."""
        self.block(name)
        return self._offsets[name]

    def block(self, name: str) -> Block:
        """The block called ``name`` (KeyError lists the blocks)."""
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(f"{self.what}: no block {name!r}; known: {', '.join(x.name for x in self.blocks)}")

    def slice(self, name: str) -> slice:
        """The slice of block ``name``."""
        b = self.block(name)
        o = self._offsets[name]
        return slice(o, o + b.size)

    def index(self, label: str) -> int:
        """The position of the element labelled ``label``."""
        try:
            return self.names.index(label)
        except ValueError:
            raise KeyError(f"{self.what}: no element {label!r}") from None

    # ---- packing -----------------------------------------------------------------------------------------
    def pack(self, values: Mapping[str, Any]) -> np.ndarray:
        """The vector of ``values`` (block name -> a number or ``size`` numbers).

        Parameters
        ----------
        values : mapping
            Every block exactly once.

        Returns
        -------
        ndarray of float64, shape (size,)

        Raises
        ------
        ValueError
            A block missing, unknown, or of the wrong size (the message names it).
        """
        missing = [b.name for b in self.blocks if b.name not in values]
        unknown = [k for k in values if k not in self._offsets]
        if missing or unknown:
            raise ValueError(f"{self.what}: missing blocks {missing}, unknown blocks {unknown}")
        out = np.empty(self.size)
        for b in self.blocks:
            v = np.asarray(values[b.name], dtype=float).ravel()
            if v.size != b.size:
                raise ValueError(f"{self.what}: block {b.name} has {v.size} values, expected {b.size}")
            o = self._offsets[b.name]
            out[o : o + b.size] = v
        return out

    def unpack(self, vector: np.ndarray) -> dict[str, Any]:
        """The inverse of :meth:`pack`: block name -> float (size 1) or ndarray (copies).

        Parameters
        ----------
        vector : ndarray, shape (>= size,)
            A packed vector (elements past ``size`` are ignored).

        Returns
        -------
        dict
        """
        v = np.asarray(vector, dtype=float)
        out: dict[str, Any] = {}
        for b in self.blocks:
            o = self._offsets[b.name]
            out[b.name] = float(v[o]) if b.size == 1 else v[o : o + b.size].copy()
        return out

    def __repr__(self) -> str:
        return f"FlatLayout({self.what!r}, {len(self.blocks)} blocks, {self.size} elements)"
