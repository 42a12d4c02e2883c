"""Named layout of the closed-loop state: plant, reference filters, controller.

No code outside the compiled kernel indexes the closed-loop state by number; everything goes
through a :class:`StateLayout` (``layout.slice("ctrl.omega")``, ``layout.get(x, "plant.alpha")``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..control.config import CHANNELS, FILTERED
from ..control.flat import S_FILT, S_INT, S_OMEGA, S_PSI, S_UPS, S_W, controller_state_size
from ..plant.flat import n_states, state_names, state_units

__all__ = ["StateLayout", "PluginLayout", "layout_from_record", "AUX_NAMES", "AUX_UNITS", "AUX"]

# Algebraic signals the kernel writes at every evaluation (the order is the kernel's).
AUX_NAMES = (
    "Phi_cmd", "de_cmd", "Phi", "de",
    "gamma_cmd", "alpha_cmd", "Q_cmd", "gamma_c_dot", "alpha_c_dot", "Q_c_dot",
    "N1", "N2", "N3", "N4", "sigma",
    "beta_V", "beta_h", "beta_gamma", "beta_alpha", "beta_Q",
    "e_V", "e_h", "e_gamma", "e_alpha", "e_Q",
    "phi_d", "alpha_d", "Q_d", "delta_d",
    "V_r", "V_r_dot", "V_r_ddot", "h_r", "h_r_dot", "h_r_ddot",
    "box_exit",
)  # fmt: skip
AUX_UNITS = (
    "-", "rad", "-", "rad",
    "rad", "rad", "rad/s", "rad/s", "rad/s", "rad/s^2",
    "-", "-", "-", "-", "-",
    "-", "-", "-", "-", "-",
    "ft/s", "ft", "rad", "rad", "rad/s",
    "-", "rad", "rad/s", "rad",
    "ft/s", "ft/s^2", "ft/s^3", "ft", "ft/s", "ft/s^2",
    "-",
)  # fmt: skip
AUX = {name: i for i, name in enumerate(AUX_NAMES)}


class _Layout:
    """What every closed-loop layout shares: [plant | reference V | reference h | controller]."""

    n_modes: int
    ref_V_order: int
    ref_h_order: int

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
    def controller_size(self) -> int:
        """Length of the controller block."""
        raise NotImplementedError

    @property
    def size(self) -> int:
        """Length of the closed-loop state."""
        return self.ctrl_offset + self.controller_size

    def _controller_slices(self) -> dict[str, slice]:
        raise NotImplementedError

    def _controller_names(self) -> list[str]:
        raise NotImplementedError

    def _controller_units(self) -> list[str]:
        raise NotImplementedError

    @cached_property
    def slices(self) -> dict[str, slice]:
        """Every named block: ``plant``, ``plant.<state>``, ``ref.V``, ``ref.h``, ``ctrl``, ``ctrl.<group>``."""
        out: dict[str, slice] = {"plant": slice(0, self.n_plant)}
        for i, name in enumerate(state_names(self.n_modes)):
            out[f"plant.{name}"] = slice(i, i + 1)
        out["ref.V"], out["ref.h"] = self.ref_V, self.ref_h
        out["ctrl"] = slice(self.ctrl_offset, self.size)
        out.update(self._controller_slices())
        return out

    @cached_property
    def names(self) -> tuple[str, ...]:
        """One label per element of x (column names of recorded states)."""
        names = list(state_names(self.n_modes))
        for ch, order in (("V", self.ref_V_order), ("h", self.ref_h_order)):
            names += [f"ref_state.{n}" for n in [f"{ch}_r", f"{ch}_r_dot", f"{ch}_r_ddot"][:order]]
        return tuple(names + self._controller_names())

    @cached_property
    def units(self) -> tuple[str, ...]:
        """One unit per element of x (``"-"`` where dimensionless or not fixed)."""
        units = list(state_units(self.n_modes))
        for ch, order in (("V", self.ref_V_order), ("h", self.ref_h_order)):
            base = "ft" if ch == "h" else "ft/s"
            units += [base, f"{base}/s", f"{base}/s^2"][:order]
        return tuple(units + self._controller_units())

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
            The block's k elements along the last axis.
        """
        return x[..., self.slice(name)]


@dataclass(frozen=True)
class StateLayout(_Layout):
    """Slices of the closed-loop state x = [plant | reference V | reference h | controller family].

    Parameters
    ----------
    n_modes : int
        Flexible modes of the plant.
    ref_V_order, ref_h_order : int
        Orders (2 or 3) of the reference filters.
    n_rules : int
        Rules per fuzzy approximator.
    """

    n_modes: int
    ref_V_order: int
    ref_h_order: int
    n_rules: int

    @property
    def controller_size(self) -> int:
        """Length of the controller block, 20 + 5 ``n_rules``."""
        return controller_state_size(self.n_rules)

    def _controller_slices(self) -> dict[str, slice]:
        c = self.ctrl_offset
        p = self.n_rules
        out = {
            "ctrl.omega": slice(c + S_OMEGA, c + S_OMEGA + 4),
            "ctrl.integral": slice(c + S_INT, c + S_INT + 5),
            "ctrl.Psi": slice(c + S_PSI, c + S_PSI + 5),
            "ctrl.Ups": slice(c + S_UPS, c + S_UPS + 3),
            "ctrl.filt": slice(c + S_FILT, c + S_FILT + 3),
            "ctrl.W": slice(c + S_W, c + S_W + 5 * p),
        }
        for k, ch in enumerate(CHANNELS):
            out[f"ctrl.W_{ch}"] = slice(c + S_W + k * p, c + S_W + (k + 1) * p)
        return out

    def _controller_names(self) -> list[str]:
        names = [f"omega{i}" for i in range(1, 5)]
        names += [f"int_{ch}" for ch in CHANNELS]
        names += [f"Psi_{ch}" for ch in CHANNELS]
        names += [f"Ups_{z}" for z in FILTERED]
        names += [f"{z}_c" for z in FILTERED]
        return names + [f"W_{ch}[{l}]" for ch in CHANNELS for l in range(self.n_rules)]

    def _controller_units(self) -> list[str]:
        units = ["-"] * 4 + ["ft", "ft s", "rad s", "rad s", "rad"] + ["-"] * 5 + ["-"] * 3
        return units + ["rad", "rad", "rad/s"] + ["-"] * (5 * self.n_rules)

    def to_record(self) -> list[Any]:
        """A JSON record from which :func:`layout_from_record` rebuilds the layout.

        Returns
        -------
        list
            [n_modes, ref_V_order, ref_h_order, n_rules].
        """
        return [self.n_modes, self.ref_V_order, self.ref_h_order, self.n_rules]

    def kernel_vector(self) -> np.ndarray:
        """[n_plant, ref_V offset, ref_V order, ref_h offset, ref_h order, controller offset, size].

        Returns
        -------
        ndarray of int64, shape (7,)
            The ``KL`` argument of the compiled kernel.
        """
        return np.array(
            [self.n_plant, self.ref_V.start, self.ref_V_order, self.ref_h.start, self.ref_h_order, self.ctrl_offset,
             self.size],
            dtype=np.int64,
        )  # fmt: skip


@dataclass(frozen=True)
class PluginLayout(_Layout):
    """Layout of a closed loop with a plug-in controller: [plant | reference V | reference h | controller].

    Parameters
    ----------
    n_modes : int
        Flexible modes of the plant.
    ref_V_order, ref_h_order : int
        Orders (2 or 3) of the reference filters.
    controller_states : tuple of str
        Names of the plug-in's states.
    """

    n_modes: int
    ref_V_order: int
    ref_h_order: int
    controller_states: tuple[str, ...]

    @property
    def controller_size(self) -> int:
        """Length of the controller block (one element per plug-in state)."""
        return len(self.controller_states)

    def _controller_slices(self) -> dict[str, slice]:
        c = self.ctrl_offset
        return {f"ctrl.{n}": slice(c + k, c + k + 1) for k, n in enumerate(self.controller_states)}

    def _controller_names(self) -> list[str]:
        return [f"ctrl.{n}" for n in self.controller_states]

    def _controller_units(self) -> list[str]:
        return ["-"] * len(self.controller_states)

    def to_record(self) -> list[Any]:
        """A JSON record from which :func:`layout_from_record` rebuilds the layout.

        Returns
        -------
        list
            ["plugin", n_modes, ref_V_order, ref_h_order, list of controller state names].
        """
        return ["plugin", self.n_modes, self.ref_V_order, self.ref_h_order, list(self.controller_states)]


def layout_from_record(rec: list[Any]) -> StateLayout | PluginLayout:
    """Rebuild a layout from :meth:`StateLayout.to_record` / :meth:`PluginLayout.to_record`.

    Parameters
    ----------
    rec : list
        A record written by one of the ``to_record`` methods.

    Returns
    -------
    StateLayout or PluginLayout
    """
    if rec and rec[0] == "plugin":
        return PluginLayout(int(rec[1]), int(rec[2]), int(rec[3]), tuple(rec[4]))
    n_modes, rv, rh, p = rec
    return StateLayout(int(n_modes), int(rv), int(rh), int(p))
