"""Plug-in controllers: a user's own control law, flown like the built-in presets.

Subclass :class:`ControllerPlugin`, declare the controller's states, its initial state and one
``step`` function that writes the state derivative and returns the commands::

    import numpy as np
    from hfvlab.control.plugin import ControllerPlugin

    class HoldTrim(ControllerPlugin):
        name = "hold-trim"
        state_names = ("int_V",)

        def parameters(self, setup):
            return np.array([0.05, setup.trim_Phi])   # numbers the law needs, passed to step as p

        def initial_state(self, setup):
            return np.zeros(1)

        @staticmethod
        def step(t, xc, y, ref, p, xc_dot):
            # y = plant state [V, h, gamma, alpha, Q, eta...], ref = [V_r, V_r', V_r'', h_r, h_r', h_r'']
            xc_dot[0] = y[0] - ref[0]
            return p[1] - p[0] * xc[0], 0.2   # (Phi_cmd, de_cmd in rad), before faults and saturation

Run it by import path, ``hfvlab simulate paper-v1 --controller mypkg.mymodule:HoldTrim``, or from a
file, ``--controller path/to/file.py:HoldTrim``, in campaign plans, or through
:func:`hfvlab.sim.simulate.simulate`. When ``step`` is a Numba ``@njit`` function (set
``compiled = True``), the whole closed loop is compiled; otherwise it runs in the interpreter.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import InputError
from ..validation import MAX_INPUT_BYTES, brief, check_regular, label

__all__ = ["ControllerPlugin", "PluginSetup", "check_plugin", "load_plugin", "is_plugin_spec"]


@dataclass(frozen=True)
class PluginSetup:
    """What a plug-in may use to choose its initial state (everything a designer would know).

    Attributes
    ----------
    x0 : ndarray
        Initial plant state [V, h, gamma, alpha, Q, eta_1, eta_1', ...].
    ref0 : ndarray
        Initial references [V_r, V_r', V_r'', h_r, h_r', h_r''].
    trim_alpha_rad, trim_de_rad, trim_Phi : float
        Trim of the unperturbed nominal model at the scenario's trim point.
    nominal_signs : 4 ints
        s_1..s_4 of the unfaulted nominal model at that trim.
    bounds : ndarray, shape (5, 2)
        The constraint box (V, h, gamma, alpha, Q) in ft/s, ft, rad, rad, rad/s.
    dt_s : float
        Integration step.
    true_signs : 4 ints or None
        s_1..s_4 of the vehicle as flown at the initial trim (uncertainty and reverse faults applied), for
        a known-direction controller (what the unknown-direction designs are not told); None: unknown.
    scenario : Scenario or None
        The scenario as flown (references, uncertainty draw, disturbances, boxes), for a known-model design
        that inverts it (:class:`hfvlab.control.floor.FloorKnown`); what the adaptive designs do not use.
    """

    x0: np.ndarray
    ref0: np.ndarray
    trim_alpha_rad: float
    trim_de_rad: float
    trim_Phi: float
    nominal_signs: tuple[int, int, int, int]
    bounds: np.ndarray
    dt_s: float
    true_signs: tuple[int, int, int, int] | None = None
    scenario: Any = None


class ControllerPlugin:
    """Base class of plug-in controllers (see the module docstring for an example).

    Attributes
    ----------
    name, description : str
        Label and description (class attributes).
    state_names : tuple of str
        Names of the controller states (unique); their number sets the state length.
    compiled : bool
        ``step`` is a Numba ``@njit`` function and the loop is compiled with it.
    source : str
        The spec the plug-in was loaded from (set by :func:`load_plugin`).
    """

    name: ClassVar[str] = "plugin"
    description: ClassVar[str] = ""
    state_names: ClassVar[tuple[str, ...]] = ()
    compiled: ClassVar[bool] = False
    #: set by :func:`load_plugin`: the import path the plug-in was loaded from
    source: str = ""

    def options(self) -> dict[str, Any]:
        """The plug-in's design constants (recorded in result files and campaign fingerprints).

        Returns
        -------
        dict
            JSON-serialisable constants; empty by default.
        """
        return {}

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        """Numeric parameters handed to :meth:`step` as ``p`` (float64 array), given the scenario's set-up.

        Parameters
        ----------
        setup : PluginSetup
            Initial state, references, trim, nominal signs, constraint box and step of the scenario.

        Returns
        -------
        ndarray, shape (k,)
            Any numbers the law needs (converted to float64); empty by default.
        """
        return np.zeros(0)

    def initial_state(self, setup: PluginSetup) -> np.ndarray:
        """Initial controller state (length ``len(state_names)``); zeros by default.

        Parameters
        ----------
        setup : PluginSetup
            Initial state, references, trim, nominal signs, constraint box and step of the scenario.

        Returns
        -------
        ndarray, shape (len(state_names),)
            Finite initial values, one per state name.
        """
        return np.zeros(len(self.state_names))

    @staticmethod
    def step(t: float, xc: np.ndarray, y: np.ndarray, ref: np.ndarray, p: np.ndarray,
             xc_dot: np.ndarray) -> tuple[float, float]:  # fmt: skip
        """Write the controller state derivative into ``xc_dot``; return (Phi_cmd, de_cmd [rad]).

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (len(state_names),)
            Controller state.
        y : ndarray, shape (5 + 2 n,)
            Plant state [V (ft/s), h (ft), gamma (rad), alpha (rad), Q (rad/s), eta_1, eta_1', ...].
        ref : ndarray, shape (6,)
            [V_r (ft/s), V_r' (ft/s^2), V_r'' (ft/s^3), h_r (ft), h_r' (ft/s), h_r'' (ft/s^2)].
        p : ndarray
            The array returned by :meth:`parameters`.
        xc_dot : ndarray, shape (len(state_names),)
            Output: the controller state derivative.

        Returns
        -------
        Phi_cmd : float
            Commanded fuel equivalence ratio [-], before faults and saturation.
        de_cmd : float
            Commanded elevator deflection [rad], before faults and saturation.
        """
        raise NotImplementedError

    def to_mapping(self) -> dict[str, Any]:
        """A record of the plug-in (for result files and campaign fingerprints).

        Returns
        -------
        dict
            ``plugin`` (the spec it was loaded from, or ``module:Class``), ``name``, ``description``,
            ``state_names``, ``compiled``, ``options``.
        """
        return {
            "plugin": self.source or f"{type(self).__module__}:{type(self).__qualname__}",
            "name": self.name,
            "description": self.description,
            "state_names": list(self.state_names),
            "compiled": self.compiled,
            "options": self.options(),
        }

    def carried_source(self) -> tuple[str, str] | None:
        """(absolute path, source text) of the Python file the plug-in was loaded from, read when it was loaded;
        None for a plug-in from an installed module."""
        carried: tuple[str, str] | None = getattr(self, "_carried", None)
        return carried

    def __reduce__(self) -> Any:
        """Plug-ins loaded from a spec travel (e.g. to Dask workers) as that spec, plus any attributes set with
        :meth:`with_options`, and are loaded again there. A plug-in from a file also carries the file's source,
        so that a worker that cannot see the file (another folder, another machine) loads the same code."""
        if self.source:
            return (_reload, (self.source, dict(getattr(self, "_overrides", {})), self.carried_source()))
        return super().__reduce__()

    def with_options(self, **changes: Any) -> ControllerPlugin:
        """A copy with class attributes (e.g. ``name``) overridden on the instance.

        Parameters
        ----------
        **changes
            Attribute names and values (recorded, so that a copy sent to a worker keeps them).

        Returns
        -------
        ControllerPlugin
            A shallow copy of this plug-in with the attributes set.
        """
        import copy

        new = copy.copy(self)
        overrides = dict(getattr(self, "_overrides", {}))
        for k, v in changes.items():
            object.__setattr__(new, k, v)
            overrides[k] = v
        object.__setattr__(new, "_overrides", overrides)
        return new


class UnavailablePlugin:
    """What a worker holds in place of a plug-in it could not load: the campaign fails with ``message``.

    Unpickling never raises (an exception there would take the worker down and leave the client waiting);
    the task that uses it raises :class:`PluginUnavailable` instead, which names the plug-in and the cause.
    """

    def __init__(self, source: str, message: str) -> None:
        self.source = source
        self.message = message


class PluginUnavailable(InputError):
    """A worker cannot load a plug-in of the plan (the campaign stops; no row is stored for it)."""


def _reload(spec: str, overrides: dict[str, Any], carried: tuple[str, str] | None = None) -> Any:
    try:
        load_spec = spec
        if carried is not None:
            path, text = carried
            from ..files import local_copy

            local = local_copy(path, text)
            load_spec = f"{local}:{spec.rpartition(':')[2]}"
        plugin = load_plugin(load_spec)
        plugin.source = spec
        plugin._carried = carried  # type: ignore[attr-defined]  # a copy sent on carries the same source
        return plugin.with_options(**overrides) if overrides else plugin
    except Exception as exc:  # noqa: BLE001 - reported by the task that needs the plug-in, not by unpickling
        import socket

        return UnavailablePlugin(spec, f"controller {spec!r} cannot be loaded on {socket.gethostname()}: {exc}")


def is_plugin_spec(text: str) -> bool:
    """True for ``package.module:Class`` or ``path/to/file.py:Class``.

    Parameters
    ----------
    text : str
        A controller spec.

    Returns
    -------
    bool
        The text has a non-empty part before its last ``:`` and an identifier after it.
    """
    if ":" not in text:
        return False
    mod, _, attr = text.rpartition(":")
    return bool(mod) and attr.isidentifier()


def load_plugin(spec: str) -> ControllerPlugin:
    """Instantiate a plug-in from ``package.module:Class`` or ``path/to/file.py:Class``.

    Parameters
    ----------
    spec : str
        ``module:attr`` or ``file.py:attr``; ``attr`` is a :class:`ControllerPlugin` subclass (instantiated
        without arguments) or an instance.

    Returns
    -------
    ControllerPlugin
        The instance, with ``source`` set to ``spec``.

    Raises
    ------
    InputError
        The module or file cannot be imported, has no such attribute, the attribute is not a plug-in, its
        ``state_names`` are not unique, or it defines no ``step``.
    """
    mod_name, _, attr = spec.rpartition(":")
    carried = None
    try:
        if mod_name.endswith(".py") or "/" in mod_name or Path(mod_name).exists():
            path = Path(mod_name).resolve()
            if not path.exists():
                raise InputError(f"controller {spec!r}: no file {path}")
            carried = (str(path), path.read_text(encoding="utf-8"))
            # a stable module name (Numba's cache of the user's compiled functions refers to it)
            name = "hfvlab_plugin_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
            module = sys.modules.get(name)
            if module is None:
                loader_spec = importlib.util.spec_from_file_location(name, path)
                if loader_spec is None or loader_spec.loader is None:
                    raise InputError(f"controller {spec!r}: cannot import {path}")
                module = importlib.util.module_from_spec(loader_spec)
                sys.modules[name] = module
                loader_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(mod_name)
    except InputError:
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - any import failure (sys.exit() included) is the user's input error
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError(f"controller {spec!r}: cannot import {mod_name!r}: {type(exc).__name__}: {first}") from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise InputError(f"controller {spec!r}: {mod_name!r} has no attribute {attr!r}")
    obj = cls() if isinstance(cls, type) else cls
    if not isinstance(obj, ControllerPlugin):
        raise InputError(f"controller {spec!r}: {attr} is not a ControllerPlugin subclass")
    if len(set(obj.state_names)) != len(obj.state_names):
        raise InputError(f"controller {spec!r}: state_names must be unique")
    if type(obj).step is ControllerPlugin.step:
        raise InputError(f"controller {spec!r}: {attr} defines no step(t, xc, y, ref, p, xc_dot) (a @staticmethod "
                         "returning (Phi_cmd, de_cmd); docs/plugins.md)")  # fmt: skip
    obj.source = spec
    obj._carried = carried  # type: ignore[attr-defined]
    return obj


def check_plugin(spec: Any, error: type[InputError] = InputError) -> None:
    """Check a plug-in spec (``path/to/file.py:Class`` or ``module:Class``) before a command uses it; any other spec
    (a preset, a configuration file) passes unchanged.

    Its file must be a regular file (the import reads all of it: a FIFO blocks, ``/dev/zero`` fills the memory);
    what its own code raises while its class is constructed is one line naming it; its ``name`` is a
    :func:`hfvlab.validation.label`.

    Parameters
    ----------
    spec : Any
        A controller spec as given.
    error : type
        The :class:`InputError` subclass to raise.
    """
    if not isinstance(spec, str) or ":" not in spec:
        return
    mod, _, attr = spec.rpartition(":")
    if not (mod and attr.isidentifier()):
        return
    try:
        is_file = mod.endswith(".py") or "/" in mod or Path(mod).exists()
    except ValueError:  # a NUL in the name
        is_file = True
    if is_file:
        check_regular(mod, "plug-in file", error, limit=MAX_INPUT_BYTES)
    try:
        obj = load_plugin(spec)  # its module is imported once (later loads reuse it)
    except InputError as exc:
        raise (exc if isinstance(exc, error) else error(str(exc))) from None
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - only the plug-in's own code (its constructor) runs here
        first = str(exc).splitlines()[0][:160] if str(exc) else ""
        raise error(f"controller {brief(spec)}: constructing {attr} failed: {type(exc).__name__}: {first} (accepted: "
                    "a ControllerPlugin subclass that takes no arguments)") from None  # fmt: skip
    label(f"controller {brief(spec)}: its name", getattr(obj, "name", None))
