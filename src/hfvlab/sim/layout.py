"""The closed loop's layout, declared once: its state, its recorded signals and the offsets compiled code reads.

The closed-loop state is x = [plant | reference V | reference h | controller | actuators]; each block's elements,
units and typical sizes come from the block's own declaration (:func:`hfvlab.plant.flat.state_names`,
:data:`hfvlab.control.family.STATE`, a plug-in's ``state_names``). The recorded signals are the closed
loop's own (:data:`LOOP_SIGNALS`: commands, applied inputs, references, tracking errors) followed by
the controller family's (:data:`hfvlab.control.family.SIGNALS`; NaN for a plug-in).

No code outside compiled functions indexes the state by number: everything goes through a
:class:`ClosedLoopLayout` (``layout.slice("ctrl.omega")``, ``layout.get(x, "alpha")``), and compiled
functions read the block offsets from the vector :meth:`ClosedLoopLayout.offsets` at the positions
of :data:`KL`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..control import family
from ..control.config import CHANNELS
from ..flat import Block, FlatLayout
from ..plant.flat import n_states, state_names, state_units

__all__ = ["ClosedLoopLayout", "LOOP_SIGNALS", "SIGNAL_NAMES", "SIGNAL_UNITS", "SIGNALS_SIZE", "LS", "FAMILY_SIGNALS",
           "KL", "OFFSETS", "layout_from_record"]  # fmt: skip

LOOP_SIGNALS = FlatLayout(
    "closed-loop signals",
    [
        Block("Phi_cmd", 1, "-", (), "commanded fuel equivalence ratio, before faults and saturation"),
        Block("de_cmd", 1, "rad", (), "commanded elevator, before faults and saturation"),
        Block("Phi", 1, "-", (), "applied fuel equivalence ratio (D10, D11)"),
        Block("de", 1, "rad", (), "applied elevator"),
        Block(
            "ref",
            6,
            ("ft/s", "ft/s^2", "ft/s^3", "ft", "ft/s", "ft/s^2"),
            ("V_r", "V_r_dot", "V_r_ddot", "h_r", "h_r_dot", "h_r_ddot"),
            "references and their derivatives (D7)",
        ),
        Block("e_V", 1, "ft/s", (), "velocity tracking error V - V_r"),
        Block("e_h", 1, "ft", (), "altitude tracking error h - h_r"),
    ],
)
"""Signals every closed loop records."""
LS = LOOP_SIGNALS.at
FAMILY_SIGNALS = LOOP_SIGNALS.size
"""Offset of the controller family's signals (:data:`hfvlab.control.family.SIGNALS`) in the signal vector."""
SIGNAL_NAMES: tuple[str, ...] = LOOP_SIGNALS.names + family.SIGNALS.names
SIGNAL_UNITS: tuple[str, ...] = LOOP_SIGNALS.units + family.SIGNALS.units
SIGNALS_SIZE = len(SIGNAL_NAMES)

IMPLICIT_CONTROLLER_STATES = ("gamma_c", "alpha_c", "Q_c")
"""The family's states among :attr:`ClosedLoopLayout.implicit` (its virtual-command filters)."""

OFFSETS = FlatLayout(
    "closed-loop offsets",
    [("n_plant", 1), ("rv", 1), ("rv_order", 1), ("rh", 1), ("rh_order", 1), ("co", 1), ("ac", 1), ("size", 1)],
)
"""Positions in the integer vector of block offsets that compiled code reads (:meth:`ClosedLoopLayout.offsets`)."""
KL = OFFSETS.at

_PLANT_SCALES = (1.0, 1.0, 1e-3, 1e-3, 1e-3)  # ft/s, ft, rad, rad, rad/s: the resolution tracking cares about
_MODE_SCALES = (1e-3, 1e-2)
_ACTUATOR_BLOCKS = (("act_Phi", "-", 1e-3, "applied fuel equivalence ratio (actuator position)"),
                    ("act_de", "rad", 1e-3, "applied elevator (actuator position)"),
                    ("act_Phi_rate", "1/s", 1e-2, "fuel equivalence ratio rate (second-order actuator)"),
                    ("act_de_rate", "rad/s", 1e-2, "elevator rate (second-order actuator)"))  # fmt: skip


@dataclass(frozen=True)
class ClosedLoopLayout:
    """Slices, names and units of a closed-loop state x = [plant | reference V | reference h | controller | actuators].

    Parameters
    ----------
    n_modes : int
        Flexible modes of the plant.
    ref_V_order, ref_h_order : int
        Orders (2 or 3) of the reference filters.
    controller : tuple of str
        Names of the controller's states (the family's :func:`hfvlab.control.family.state_names`, or a
        plug-in's ``state_names``).
    n_rules : int
        Rules per fuzzy approximator of the family; 0 for a plug-in.
    n_act : {0, 2, 4}
        Actuator states (:mod:`hfvlab.sim.hardware`): none (the paper's instant actuators), the two positions
        of first-order actuators, or positions and rates of second-order ones.
    """

    n_modes: int
    ref_V_order: int
    ref_h_order: int
    controller: tuple[str, ...]
    n_rules: int = 0
    n_act: int = 0

    @classmethod
    def for_family(cls, n_modes: int, ref_V_order: int, ref_h_order: int, n_rules: int,
                   n_act: int = 0) -> ClosedLoopLayout:  # fmt: skip
        """The layout of a closed loop with the controller family."""
        return cls(n_modes, ref_V_order, ref_h_order, family.state_names(n_rules), n_rules, n_act)

    @classmethod
    def for_plugin(cls, n_modes: int, ref_V_order: int, ref_h_order: int, names: tuple[str, ...],
                   n_act: int = 0) -> ClosedLoopLayout:  # fmt: skip
        """The layout of a closed loop with a plug-in controller of states ``names``."""
        return cls(n_modes, ref_V_order, ref_h_order, tuple(names), 0, n_act)

    @property
    def is_family(self) -> bool:
        """True for the built-in controller family."""
        return self.n_rules > 0

    @cached_property
    def flat(self) -> FlatLayout:
        """The state as a :class:`~hfvlab.flat.FlatLayout` (one block per plant state, filter and controller group)."""
        blocks: list[Block] = []
        units = state_units(self.n_modes)
        scales = _PLANT_SCALES + _MODE_SCALES * self.n_modes
        for i, name in enumerate(state_names(self.n_modes)):
            blocks.append(Block(name, 1, units[i], (), "plant state", scales[i]))
        for ch, order, unit in (("V", self.ref_V_order, "ft/s"), ("h", self.ref_h_order, "ft")):
            labels = tuple(f"ref_state.{n}" for n in (f"{ch}_r", f"{ch}_r_dot", f"{ch}_r_ddot")[:order])
            blocks.append(Block(f"ref_{ch}", order, (unit, f"{unit}/s", f"{unit}/s^2")[:order], labels,
                                f"{ch} reference filter"))  # fmt: skip
        if self.is_family:
            for b in family.STATE.blocks:
                blocks.append(Block(f"ctrl_{b.name}", b.size, b.unit, b.element_labels, b.doc, b.scale))
            for ch in CHANNELS:
                blocks.append(Block(f"ctrl_W_{ch}", self.n_rules, "-", tuple(f"W_{ch}[{l}]" for l in range(self.n_rules)),
                                    f"fuzzy weights W^_{ch}"))  # fmt: skip
        else:
            for n in self.controller:
                blocks.append(Block(f"ctrl_{len(blocks)}", 1, "-", (f"ctrl.{n}",), "plug-in state"))
        for name, unit, scale, doc in _ACTUATOR_BLOCKS[: self.n_act]:
            blocks.append(Block(name, 1, unit, (f"act.{name[4:]}",), doc, scale))
        return FlatLayout("closed-loop state", blocks)

    # ---- blocks --------------------------------------------------------------------------------------------
    @property
    def n_plant(self) -> int:
        """Length of the plant block, 5 + 2 ``n_modes``."""
        return n_states(self.n_modes)

    @property
    def ref_V(self) -> slice:
        """Slice of the velocity reference filter state [V_r, V_r'(, V_r'')]."""
        return slice(self.n_plant, self.n_plant + self.ref_V_order)

    @property
    def ref_h(self) -> slice:
        """Slice of the altitude reference filter state [h_r, h_r'(, h_r'')]."""
        s = self.ref_V.stop
        return slice(s, s + self.ref_h_order)

    @property
    def ctrl_offset(self) -> int:
        """Index of the first controller state."""
        return self.ref_h.stop

    @property
    def act_offset(self) -> int:
        """Index of the first actuator state (the end of the controller's)."""
        return self.ctrl_offset + len(self.controller)

    @property
    def size(self) -> int:
        """Length of the closed-loop state."""
        return self.act_offset + self.n_act

    @cached_property
    def implicit(self) -> np.ndarray:
        """The states the linearly implicit method (``rosw``) treats implicitly: the plant's but the altitude, the
        family's attitude command filters and the actuators' states.

        Their closed-loop modes are the fast ones (measured from the loop's Jacobian on ``paper-repro-v1``:
        the velocity loop in its robust term's boundary layer, -2 400 to -5 700 1/s, the pitch loop and the
        command filters, about -270 +- 80j 1/s, the flexible modes, -2 +- 99j 1/s); the adaptive weights, integrals
        and reference filters are slow (|lambda| < 4 1/s) and stay explicit.
        """
        keep = [i for i, n in enumerate(self.names[: self.n_plant]) if n != "h"]
        if self.is_family:
            keep += [self.names.index(n) for n in IMPLICIT_CONTROLLER_STATES if n in self.names]
        keep += list(range(self.act_offset, self.size))
        return np.asarray(keep, dtype=np.int64)

    @cached_property
    def names(self) -> tuple[str, ...]:
        """One label per element of x (column names of recorded states)."""
        return self.flat.names

    @cached_property
    def units(self) -> tuple[str, ...]:
        """One unit per element of x."""
        return self.flat.units

    @cached_property
    def scales(self) -> np.ndarray:
        """One typical size per element of x, in its unit (absolute tolerances are fractions of it)."""
        return self.flat.scales

    @cached_property
    def slices(self) -> dict[str, slice]:
        """Every named block: ``plant``, ``plant.<state>``, ``ref.V``, ``ref.h``, ``ctrl``, ``ctrl.<group>``."""
        out: dict[str, slice] = {"plant": slice(0, self.n_plant)}
        for i, name in enumerate(state_names(self.n_modes)):
            out[f"plant.{name}"] = slice(i, i + 1)
        out["ref.V"], out["ref.h"] = self.ref_V, self.ref_h
        out["ctrl"] = slice(self.ctrl_offset, self.act_offset)
        out["act"] = slice(self.act_offset, self.size)
        for k, (name, *_rest) in enumerate(_ACTUATOR_BLOCKS[: self.n_act]):
            out[f"act.{name[4:]}"] = slice(self.act_offset + k, self.act_offset + k + 1)
        c = self.ctrl_offset
        if self.is_family:
            for b in family.STATE.blocks:
                o = c + family.STATE.offset(b.name)
                out[f"ctrl.{b.name}"] = slice(o, o + b.size)
            w0 = c + family.W0
            out["ctrl.W"] = slice(w0, w0 + 5 * self.n_rules)
            for k, ch in enumerate(CHANNELS):
                out[f"ctrl.W_{ch}"] = slice(w0 + k * self.n_rules, w0 + (k + 1) * self.n_rules)
        else:
            for k, n in enumerate(self.controller):
                out[f"ctrl.{n}"] = slice(c + k, c + k + 1)
        return out

    def slice(self, name: str) -> slice:
        """The slice of a named block (KeyError lists the names).

        Parameters
        ----------
        name : str
            A key of :attr:`slices`, e.g. ``"plant.alpha"``, ``"ctrl.omega"``.

        Returns
        -------
        slice
        """
        try:
            return self.slices[name]
        except KeyError:
            raise KeyError(f"no block {name!r}; known: {', '.join(self.slices)}") from None

    def get(self, x: np.ndarray, name: str) -> np.ndarray:
        """The named block of x (a view; works on (n,) states and (T, n) recordings).

        Parameters
        ----------
        x : ndarray, shape (..., size)
            A state or a recording of states.
        name : str
            A key of :attr:`slices`.

        Returns
        -------
        ndarray, shape (..., k)
        """
        return x[..., self.slice(name)]

    def offsets(self) -> np.ndarray:
        """The block offsets compiled code reads, at the positions of :data:`KL`.

        Returns
        -------
        ndarray of int64, shape (OFFSETS.size,)
        """
        v = OFFSETS.pack({"n_plant": self.n_plant, "rv": self.ref_V.start, "rv_order": self.ref_V_order,
                          "rh": self.ref_h.start, "rh_order": self.ref_h_order, "co": self.ctrl_offset,
                          "ac": self.act_offset, "size": self.size})  # fmt: skip
        return v.astype(np.int64)

    def to_record(self) -> list[Any]:
        """A JSON record from which :func:`layout_from_record` rebuilds the layout.

        Returns
        -------
        list
            ["family", n_modes, ref_V_order, ref_h_order, n_rules] or
            ["plugin", n_modes, ref_V_order, ref_h_order, state names], then the number of actuator
            states when there are any.
        """
        last: Any = self.n_rules if self.is_family else list(self.controller)
        rec = ["family" if self.is_family else "plugin", self.n_modes, self.ref_V_order, self.ref_h_order, last]
        return rec + [self.n_act] if self.n_act else rec


def layout_from_record(rec: list[Any]) -> ClosedLoopLayout:
    """Rebuild a layout from :meth:`ClosedLoopLayout.to_record`.

    Parameters
    ----------
    rec : list
        A record written by :meth:`ClosedLoopLayout.to_record`.

    Returns
    -------
    ClosedLoopLayout
    """
    kind, n_modes, rv, rh, last = rec[:5]
    n_act = int(rec[5]) if len(rec) > 5 else 0
    if kind == "plugin":
        return ClosedLoopLayout.for_plugin(int(n_modes), int(rv), int(rh), tuple(last), n_act)
    return ClosedLoopLayout.for_family(int(n_modes), int(rv), int(rh), int(last), n_act)
