"""Plant parameter sets: frozen, typed, unit-suffixed and validated.

A parameter set holds every number of the longitudinal model (paper eqs. 1-12): vehicle geometry
and inertia, the exponential atmosphere, the curve-fit lift, drag, moment and thrust coefficients,
optional canard coefficients and optional flexible modes. Sets are loaded from TOML files of the
schema documented in ``docs/parameters.md``; the package ships the sets ``rigid`` and ``flexible``
(DECISIONS D1) in ``hfvlab/data/hfv_parameters.toml``, each citing its sources.

Units are US customary per foot of depth of the 2-D vehicle: forces lbf/ft, moments ft*lbf/ft,
mass slug/ft, inertia slug*ft^2/ft, area ft^2/ft, density slug/ft^3; angles in rad. Dimensional
fields carry their unit in the attribute name (``mass_slug_per_ft``). Aerodynamic and thrust
coefficients keep the names of the paper (``CL_alpha``, ``CD_alpha2`` ...): they are dimensionless
per rad^k, where k is the power of the angle in the name.

References
----------
Lv, De Schutter, Wang, Shen, "Fuzzy adaptive zero-error-constrained tracking control for HFVs in the
presence of multiple unknown control directions", eqs. (1)-(12).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..validation import Field, keys, no_unknown, validate

__all__ = [
    "ParameterError",
    "Vehicle",
    "Atmosphere",
    "Lift",
    "Drag",
    "Moment",
    "Thrust",
    "Modes",
    "ReferenceTrim",
    "PlantParameters",
    "builtin_set_names",
    "load_parameters",
    "parameters_from_mapping",
]


MAX_NAME = 200
"""Longest name of a parameter set [characters] (as of a controller or a variant)."""


class ParameterError(InputError):
    """A parameter set is missing a value, holds a non-finite or non-physical one, or is unknown."""


def _number(key: str, unit: str, accepted: str = "(-inf, inf)", attr: str = "", *, required: bool = True,
            nonzero: bool = False) -> Field:  # fmt: skip
    """A number of a parameter set: its key, unit, accepted interval and attribute (default: the key)."""
    return Field(key, accepted, unit, attr=attr, required=required, nonzero=nonzero)


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Vehicle:
    """Mass properties and geometry (per ft of depth).

    Attributes
    ----------
    mass_slug_per_ft : float
        Mass m [slug/ft].
    Iyy_slug_ft2_per_ft : float
        Pitch moment of inertia I_yy [slug ft^2/ft].
    S_ft2_per_ft : float
        Reference area S [ft^2/ft].
    cbar_ft : float
        Mean aerodynamic chord cbar [ft].
    z_T_ft : float
        Thrust moment arm z_T [ft] (eq. 9).
    g_ft_s2 : float
        Gravitational acceleration g [ft/s^2].
    """

    mass_slug_per_ft: float
    Iyy_slug_ft2_per_ft: float
    S_ft2_per_ft: float
    cbar_ft: float
    z_T_ft: float
    g_ft_s2: float


@dataclass(frozen=True)
class Atmosphere:
    """Exponential atmosphere rho = rho0 exp(-(h - h0)/hs).

    Attributes
    ----------
    rho0_slug_ft3 : float
        Density rho0 at h0 [slug/ft^3].
    h0_ft : float
        Reference altitude h0 [ft].
    hs_ft : float
        Scale height hs [ft].
    """

    rho0_slug_ft3: float
    h0_ft: float
    hs_ft: float


@dataclass(frozen=True)
class Lift:
    """C_L = CL_alpha a + CL_de de + CL_dc dc + CL_0 + CL_eta . eta (paper eq. 12).

    Attributes
    ----------
    CL_alpha, CL_de, CL_dc : float
        Lift slopes [1/rad] in alpha, elevator and canard (``CL_dc`` None without a canard).
    CL_0 : float
        Lift at zero angles [-].
    """

    CL_alpha: float
    CL_de: float
    CL_0: float
    CL_dc: float | None = None


@dataclass(frozen=True)
class Drag:
    """C_D = CD_alpha2 a^2 + CD_alpha a + CD_de2 de^2 + CD_de de + CD_dc2 dc^2 + CD_dc dc + CD_0 + CD_eta . eta.

    Attributes
    ----------
    CD_alpha2, CD_de2, CD_dc2 : float
        Quadratic terms [1/rad^2] (``CD_dc2`` None without a canard).
    CD_alpha, CD_de, CD_dc : float
        Linear terms [1/rad] (``CD_dc`` None without a canard).
    CD_0 : float
        Drag at zero angles [-].
    """

    CD_alpha2: float
    CD_alpha: float
    CD_de2: float
    CD_de: float
    CD_0: float
    CD_dc2: float | None = None
    CD_dc: float | None = None


@dataclass(frozen=True)
class Moment:
    """C_M = CM_alpha2 a^2 + CM_alpha a + CM_de de + CM_dc dc + CM_0 + CM_eta . eta.

    Attributes
    ----------
    CM_alpha2 : float
        Quadratic term [1/rad^2].
    CM_alpha, CM_de, CM_dc : float
        Linear terms [1/rad] (``CM_dc`` None without a canard).
    CM_0 : float
        Moment at zero angles [-].
    """

    CM_alpha2: float
    CM_alpha: float
    CM_de: float
    CM_0: float
    CM_dc: float | None = None


@dataclass(frozen=True)
class Thrust:
    """T = qbar S [C_T,Phi(a) Phi + C_T(a) + CT_eta . eta] with cubic C_T,Phi and C_T (eq. 10, D3).

    Attributes
    ----------
    CTphi_alpha3, CTphi_alpha2, CTphi_alpha, CTphi_0 : float
        C_T,Phi(a) = CTphi_alpha3 a^3 + CTphi_alpha2 a^2 + CTphi_alpha a + CTphi_0 [1/rad^k].
    CT_alpha3, CT_alpha2, CT_alpha, CT_0 : float
        C_T(a) = CT_alpha3 a^3 + CT_alpha2 a^2 + CT_alpha a + CT_0 [1/rad^k].
    """

    CTphi_alpha3: float
    CTphi_alpha2: float
    CTphi_alpha: float
    CTphi_0: float
    CT_alpha3: float
    CT_alpha2: float
    CT_alpha: float
    CT_0: float


@dataclass(frozen=True)
class Modes:
    """Flexible modes, eq. (6) and (11): eta_i'' = -2 zeta_i w_i eta_i' - w_i^2 eta_i + N_i.

    Every field is a tuple of length ``n`` (``N_eta`` is n x n). ``N_dc`` is present only when the set
    has canard coefficients.

    Attributes
    ----------
    zeta : tuple of float
        Damping ratios zeta_i [-].
    omega_rad_s : tuple of float
        Natural frequencies omega_i [rad/s].
    N_alpha2, N_alpha, N_de, N_dc, N_0 : tuple of float
        Generalized-force coefficients of eq. (11) [1/rad^2, 1/rad, 1/rad, 1/rad, -].
    N_eta : tuple of tuple of float, n x n
        Coupling of the modal displacements into N_i (row i).
    CL_eta, CD_eta, CM_eta, CT_eta : tuple of float
        Couplings of eta_i into C_L, C_D, C_M and the thrust bracket of eq. (10).
    """

    zeta: tuple[float, ...]
    omega_rad_s: tuple[float, ...]
    N_alpha2: tuple[float, ...]
    N_alpha: tuple[float, ...]
    N_de: tuple[float, ...]
    N_0: tuple[float, ...]
    N_eta: tuple[tuple[float, ...], ...]
    CL_eta: tuple[float, ...]
    CD_eta: tuple[float, ...]
    CM_eta: tuple[float, ...]
    CT_eta: tuple[float, ...]
    N_dc: tuple[float, ...] | None = None

    @property
    def n(self) -> int:
        """Number of flexible modes."""
        return len(self.omega_rad_s)


@dataclass(frozen=True)
class ReferenceTrim:
    """A trim quoted by the set's source, for comparison only (never used by the model).

    Attributes
    ----------
    V_ft_s, h_ft : float
        Flight condition [ft/s, ft].
    alpha_deg, de_deg : float
        Angle of attack and elevator [deg].
    Phi : float
        Fuel equivalence ratio [-].
    """

    V_ft_s: float
    h_ft: float
    alpha_deg: float
    de_deg: float
    Phi: float


_SECTIONS: dict[str, tuple[type, tuple[Field, ...]]] = {
    "vehicle": (
        Vehicle,
        (
            _number("mass", "slug/ft", "(0, 1e6]", "mass_slug_per_ft"),
            _number("Iyy", "slug ft^2/ft", "(0, 1e10]", "Iyy_slug_ft2_per_ft"),
            _number("S", "ft^2/ft", "(0, 1e4]", "S_ft2_per_ft"),
            _number("cbar", "ft", "(0, 1e4]", "cbar_ft"),
            _number("z_T", "ft", "[-1e4, 1e4]", "z_T_ft"),
            _number("g", "ft/s^2", "(0, 1e3]", "g_ft_s2"),
        ),
    ),
    "atmosphere": (
        Atmosphere,
        (
            _number("rho0", "slug/ft^3", "(0, 1]", "rho0_slug_ft3"),
            _number("h0", "ft", "[-1e5, 1e6]", "h0_ft"),
            _number("hs", "ft", "(0, 1e7]", "hs_ft"),
        ),
    ),
    "lift": (
        Lift,
        (
            _number("CL_alpha", "1/rad"),
            _number("CL_de", "1/rad"),
            _number("CL_0", ""),
            _number("CL_dc", "1/rad", required=False, nonzero=True),
        ),
    ),
    "drag": (
        Drag,
        (
            _number("CD_alpha2", "1/rad^2"),
            _number("CD_alpha", "1/rad"),
            _number("CD_de2", "1/rad^2"),
            _number("CD_de", "1/rad"),
            _number("CD_0", ""),
            _number("CD_dc2", "1/rad^2", required=False),
            _number("CD_dc", "1/rad", required=False),
        ),
    ),
    "moment": (
        Moment,
        (
            _number("CM_alpha2", "1/rad^2"),
            _number("CM_alpha", "1/rad"),
            _number("CM_de", "1/rad"),
            _number("CM_0", ""),
            _number("CM_dc", "1/rad", required=False),
        ),
    ),
    "thrust": (
        Thrust,
        tuple(
            _number(k, u)
            for k, u in (
                ("CTphi_alpha3", "1/rad^3"),
                ("CTphi_alpha2", "1/rad^2"),
                ("CTphi_alpha", "1/rad"),
                ("CTphi_0", ""),
                ("CT_alpha3", "1/rad^3"),
                ("CT_alpha2", "1/rad^2"),
                ("CT_alpha", "1/rad"),
                ("CT_0", ""),
            )
        ),
    ),
}

_CANARD_KEYS = (("lift", "CL_dc"), ("drag", "CD_dc2"), ("drag", "CD_dc"), ("moment", "CM_dc"))

_MODE_VECTORS: tuple[Field, ...] = (
    _number("zeta", "", "[0, inf)"),
    _number("omega", "rad/s", "(0, inf)", "omega_rad_s"),
    _number("N_alpha2", "1/rad^2"),
    _number("N_alpha", "1/rad"),
    _number("N_de", "1/rad"),
    _number("N_0", ""),
    _number("CL_eta", "per unit eta"),
    _number("CD_eta", "per unit eta"),
    _number("CM_eta", "per unit eta"),
    _number("CT_eta", "per unit eta"),
    _number("N_dc", "1/rad", required=False),
)
_N_ETA = _number("N_eta", "per unit eta")

_TRIM_SPECS: tuple[Field, ...] = (
    _number("V", "ft/s", "(0, inf)", "V_ft_s"),
    _number("h", "ft", attr="h_ft"),
    _number("alpha_deg", "deg", "(-90, 90)"),
    _number("de_deg", "deg", "(-90, 90)"),
    _number("Phi", "", "[0, inf)"),
)

_TOP_KEYS = {"description", "source", "base", "reference_trim", "modes", "canard_gang_ratio", *_SECTIONS}


def _parse_section(where: str, cls: type, specs: tuple[Field, ...], table: Any) -> Any:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{where}: expected a table of numbers, got {type(table).__name__}")
    return cls(**validate(where, table, specs, ParameterError))


def _parse_vector(where: str, spec: Field, value: Any, n: int | None) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) == 0:
        raise ParameterError(f"{where}.{spec.key}: expected a non-empty list of numbers, got {value!r}")
    if n is not None and len(value) != n:
        raise ParameterError(f"{where}.{spec.key}: expected {n} values (one per mode, as in 'omega'), got {len(value)}")
    return tuple(spec.validated(f"{where}.{spec.key}[{i}]", x, ParameterError) for i, x in enumerate(value))


def _parse_modes(where: str, table: Any, canard: bool) -> Modes:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{where}: expected a table, got {type(table).__name__}")
    known = (*keys(_MODE_VECTORS), _N_ETA.key)
    try:
        no_unknown(where, table, known)
    except InputError as exc:
        raise ParameterError(str(exc)) from None
    if "omega" not in table:
        raise ParameterError(f"{where}.omega: missing required value (one frequency per mode, > 0 rad/s)")
    omega_spec = next(s for s in _MODE_VECTORS if s.key == "omega")
    n = len(_parse_vector(where, omega_spec, table["omega"], None))
    values: dict[str, Any] = {}
    for s in _MODE_VECTORS:
        required = s.required or (s.key == "N_dc" and canard)
        if s.key not in table:
            if required:
                why = " (the set has canard coefficients)" if s.key == "N_dc" else ""
                raise ParameterError(f"{where}.{s.key}: missing required value{why}: list of {n} numbers")
            values[s.attr] = None
            continue
        values[s.attr] = _parse_vector(where, s, table[s.key], n)
    if "N_eta" not in table:
        raise ParameterError(f"{where}.N_eta: missing required value: {n} x {n} matrix (list of lists)")
    rows = table["N_eta"]
    if not isinstance(rows, list | tuple) or len(rows) != n:
        raise ParameterError(f"{where}.N_eta: expected {n} rows of {n} numbers, got {rows!r}")
    values["N_eta"] = tuple(
        _parse_vector(where, replace(_N_ETA, key=f"N_eta[{i}]"), row, n) for i, row in enumerate(rows)
    )
    return Modes(**values)


@dataclass(frozen=True)
class PlantParameters:
    """A complete, validated parameter set of the longitudinal HFV model.

    Construct with :func:`load_parameters` (by set name or TOML path) or
    :func:`parameters_from_mapping`. Instances are immutable; :meth:`perturbed` returns a new set.

    Attributes
    ----------
    name : str
        Set identifier (``"rigid"``, ``"flexible"`` or a user's name).
    vehicle, atmosphere, lift, drag, moment, thrust
        The model sections (see their classes for units).
    modes : Modes or None
        Flexible modes; None for a rigid set.
    reference_trim : ReferenceTrim or None
        A trim quoted by the set's source, for comparison only.
    description, source : str
        Free text of the set's file.
    origin : str
        Where the set was loaded from (``builtin:...``, a path, or ``mapping``).
    uncertainty : tuple of (str, float)
        Relative scalings already applied by :meth:`perturbed` (empty for a nominal set).
    gang_ratio : float or None
        Canard ganging ratio fixed from the nominal set (set by :meth:`perturbed`; see :attr:`k_ec`).
    """

    name: str
    description: str
    source: str
    vehicle: Vehicle
    atmosphere: Atmosphere
    lift: Lift
    drag: Drag
    moment: Moment
    thrust: Thrust
    modes: Modes | None = None
    reference_trim: ReferenceTrim | None = None
    origin: str = "builtin"
    uncertainty: tuple[tuple[str, float], ...] = ()
    gang_ratio: float | None = None

    # ---- derived values ---------------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        """Number of flexible modes (0 for a rigid set)."""
        return 0 if self.modes is None else self.modes.n

    @property
    def has_canard(self) -> bool:
        """True when the set provides canard coefficients (D2)."""
        return self.lift.CL_dc is not None

    @property
    def k_ec(self) -> float:
        """Canard ganging ratio k_ec = -CL_de / CL_dc, so that dc = k_ec de (D2); 0 without a canard.

        The flight computer gangs the canard with the *nominal* coefficients: a perturbed set keeps
        the ratio of the set it was perturbed from (``gang_ratio``), so under uncertainty the canard
        no longer cancels the elevator's lift exactly.
        """
        if self.lift.CL_dc is None:
            return 0.0
        if self.gang_ratio is not None:
            return self.gang_ratio
        return -self.lift.CL_de / self.lift.CL_dc

    # ---- uncertainty (D12) --------------------------------------------------------------------
    def uncertain_coefficients(self) -> tuple[str, ...]:
        """Names ``section.field`` of the aerodynamic and thrust coefficients scaled by (1 + Delta_i).

        The order is the documented draw order of D12: lift, drag, moment, thrust, each in the order
        of its dataclass fields, and then the canard coefficients when present (so that a set with a
        canard draws the same Delta_i for every coefficient it shares with one without). Flexible-mode
        couplings and generalized forces are not perturbed (docs/decisions.md).

        Returns
        -------
        tuple of str
            E.g. ``("lift.CL_alpha", "lift.CL_de", ..., "thrust.CT_0")``.
        """
        rigid: list[str] = []
        canard: list[str] = []
        for section in ("lift", "drag", "moment", "thrust"):
            obj = getattr(self, section)
            for f in fields(obj):
                if getattr(obj, f.name) is not None:
                    (canard if f.name.endswith(("_dc", "_dc2")) else rigid).append(f"{section}.{f.name}")
        return tuple(rigid + canard)

    def perturbed(self, delta: Mapping[str, float]) -> PlantParameters:
        """Return a new set with each named coefficient C scaled to C (1 + delta[name]).

        Parameters
        ----------
        delta : mapping of str to float
            Keys from :meth:`uncertain_coefficients`; values finite and > -1.

        Returns
        -------
        PlantParameters
            The scaled set; ``uncertainty`` records the composed relative scalings, and a set with a
            canard keeps the nominal ganging ratio (``gang_ratio``).

        Raises
        ------
        ParameterError
            An unknown coefficient name or a value outside (-1, inf).
        """
        known = set(self.uncertain_coefficients())
        sections: dict[str, dict[str, float]] = {}
        for key, d in delta.items():
            if key not in known:
                raise ParameterError(f"uncertainty: unknown coefficient {key!r}; known: {', '.join(sorted(known))}")
            d = float(d)
            if not math.isfinite(d) or d <= -1.0:
                raise ParameterError(f"uncertainty.{key} = {d!r} is out of range: accepted (-1, inf)")
            section, attr = key.split(".")
            sections.setdefault(section, {})[attr] = getattr(getattr(self, section), attr) * (1.0 + d)
        changes: dict[str, Any] = {s: replace(getattr(self, s), **v) for s, v in sections.items()}
        merged = dict(self.uncertainty)
        for key, d in delta.items():
            merged[key] = (1.0 + merged.get(key, 0.0)) * (1.0 + float(d)) - 1.0
        changes["uncertainty"] = tuple((k, merged[k]) for k in self.uncertain_coefficients() if k in merged)
        if self.has_canard:
            changes["gang_ratio"] = self.k_ec
        return replace(self, **changes)

    # ---- serialisation ------------------------------------------------------------------------
    def to_toml_dict(self) -> dict[str, Any]:
        """The set as a TOML-ready mapping of the shipped schema (round-trips through the loader).

        Returns
        -------
        dict
            ``description``, ``source``, the sections ``vehicle`` ... ``thrust`` (absent optional values
            omitted), and ``modes`` and ``reference_trim`` when present. Perturbed coefficients are
            written as scaled values; ``name``, ``origin``, ``uncertainty`` and ``gang_ratio`` are not
            included.
        """
        out: dict[str, Any] = {"description": self.description, "source": self.source}
        for section, (_cls, specs) in _SECTIONS.items():
            obj = getattr(self, section)
            out[section] = {s.key: getattr(obj, s.attr) for s in specs if getattr(obj, s.attr) is not None}
        if self.modes is not None:
            m = self.modes
            modes: dict[str, Any] = {}
            for s in _MODE_VECTORS:
                v = getattr(m, s.attr)
                if v is not None:
                    modes[s.key] = list(v)
            modes["N_eta"] = [list(r) for r in m.N_eta]
            out["modes"] = modes
        if self.reference_trim is not None:
            rt = self.reference_trim
            out["reference_trim"] = {s.key: getattr(rt, s.attr) for s in _TRIM_SPECS}
        if self.gang_ratio is not None:
            out["canard_gang_ratio"] = self.gang_ratio
        return out


# ---------------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------------

_BUILTIN_FILE = "hfv_parameters.toml"


def _builtin_tables() -> dict[str, Any]:
    text = resources.files("hfvlab.data").joinpath(_BUILTIN_FILE).read_text(encoding="utf-8")
    return tomllib.loads(text)


def builtin_set_names() -> tuple[str, ...]:
    """Names of the parameter sets shipped with the package.

    Returns
    -------
    tuple of str
        Sorted set names, e.g. ``("flexible", "rigid")``.
    """
    return tuple(sorted(_builtin_tables()))


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for k, v in over.items():
        if k == "base":
            continue
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) and k not in ("modes", "reference_trim"):
            out[k] = {**out[k], **v}
        else:
            out[k] = v
    out.pop("base", None)
    if "reference_trim" not in over:
        # A trim quoted for the base model does not describe the derived one.
        out.pop("reference_trim", None)
    return out


def _resolve(name: str, tables: Mapping[str, Any], seen: tuple[str, ...] = ()) -> dict[str, Any]:
    if name in seen:
        raise ParameterError(f"parameter set {name!r}: circular 'base' chain {' -> '.join((*seen, name))}")
    table = tables.get(name)
    if table is None:
        builtin = _builtin_tables()
        if name in builtin and tables is not builtin:
            return _resolve(name, builtin, seen)
        raise ParameterError(
            f"unknown parameter set {name!r}; known sets: {', '.join(sorted(tables) or builtin_set_names())}"
        )
    if not isinstance(table, Mapping):
        raise ParameterError(f"parameter set {name!r}: expected a table")
    base = table.get("base")
    if base is None:
        return dict(table)
    if not isinstance(base, str):
        raise ParameterError(f"{name}.base: expected the name of another set, got {base!r}")
    if base not in tables and base not in _builtin_tables():
        here = [k for k in tables if k != name and isinstance(tables[k], Mapping)]
        raise ParameterError(f"{name}.base = {base!r}: no such parameter set; accepted: "
                             + (f"a set of the same file ({', '.join(here)}) or " if here else "")
                             + f"a built-in set ({', '.join(builtin_set_names())})")  # fmt: skip
    return _merge(_resolve(base, tables, (*seen, name)), table)


def parameters_from_mapping(name: str, table: Mapping[str, Any], origin: str = "mapping") -> PlantParameters:
    """Validate one parameter set given as a mapping of the TOML schema (no ``base`` resolution).

    Parameters
    ----------
    name : str
        Name given to the set.
    table : mapping
        Sections ``vehicle``, ``atmosphere``, ``lift``, ``drag``, ``moment``, ``thrust`` (required),
        ``modes``, ``reference_trim``, ``description``, ``source`` (optional); units as in
        ``docs/parameters.md`` (ft, slug, s, rad).
    origin : str
        Where the set came from (recorded in :attr:`PlantParameters.origin`).

    Returns
    -------
    PlantParameters

    Raises
    ------
    ParameterError
        Unknown or missing sections or fields, out-of-range values, incomplete canard coefficients, or a name that
        is not 1-200 printable characters (a newline, a control character or a NUL in it would split the lines that
        show it).
    """
    if not isinstance(name, str) or not 0 < len(name) <= MAX_NAME or not name.isprintable():
        from ..validation import brief, shown_path

        raise ParameterError(f"{shown_path(origin)}: parameter set {brief(name)}: accepted a name of 1-{MAX_NAME} "
                             "printable characters (no newline, tab or NUL)")  # fmt: skip
    unknown = sorted(set(table) - _TOP_KEYS)
    if unknown:
        raise ParameterError(f"{name}: unknown section(s) {', '.join(unknown)}; known: {', '.join(sorted(_TOP_KEYS))}")
    parsed: dict[str, Any] = {}
    for section, (cls, specs) in _SECTIONS.items():
        if section not in table:
            raise ParameterError(f"{name}.{section}: missing required section")
        parsed[section] = _parse_section(f"{name}.{section}", cls, specs, table[section])
    present = [f"{s}.{k}" for s, k in _CANARD_KEYS if getattr(parsed[s], k) is not None]
    if present and len(present) != len(_CANARD_KEYS):
        missing = [f"{s}.{k}" for s, k in _CANARD_KEYS if f"{s}.{k}" not in present]
        raise ParameterError(
            f"{name}: canard coefficients are all-or-nothing; given {', '.join(present)} "
            f"but missing {', '.join(missing)}"
        )
    canard = bool(present)
    modes = _parse_modes(f"{name}.modes", table["modes"], canard) if "modes" in table else None
    if modes is not None and not canard and modes.N_dc is not None:
        raise ParameterError(f"{name}.modes.N_dc: given, but the set has no canard coefficients")
    rt = None
    if "reference_trim" in table:
        rt = _parse_section(f"{name}.reference_trim", ReferenceTrim, _TRIM_SPECS, table["reference_trim"])
    gang = table.get("canard_gang_ratio")
    if gang is not None:
        if not canard:
            raise ParameterError(f"{name}.canard_gang_ratio: given, but the set has no canard coefficients")
        gang = Field("canard_gang_ratio").validated(f"{name}.canard_gang_ratio", gang, ParameterError)
    desc = table.get("description", "")
    src = table.get("source", "")
    if not isinstance(desc, str) or not isinstance(src, str):
        raise ParameterError(f"{name}: 'description' and 'source' must be strings")
    return PlantParameters(
        name=name,
        description=desc,
        source=src,
        modes=modes,
        reference_trim=rt,
        origin=origin,
        gang_ratio=gang,
        **parsed,
    )


def _looks_like_set(table: Any) -> bool:
    return isinstance(table, Mapping) and ("vehicle" in table or "base" in table)


def load_parameters(spec: str | Path) -> PlantParameters:
    """Load a parameter set by built-in name, or from a TOML file of the same schema.

    Parameters
    ----------
    spec : str or Path
        ``"rigid"`` / ``"flexible"`` (see :func:`builtin_set_names`), a path to a TOML file holding
        one set (at top level, or as the file's only table), or ``"PATH.toml:NAME"`` for one set of a
        file that holds several. A file's set may name a ``base`` set, in the same file or built in.

    Returns
    -------
    PlantParameters
        The validated set; ``origin`` names the built-in file or the path.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the known sets), unreadable file, or invalid contents
        (the message names the field and the accepted range).
    """
    text = str(spec)
    builtin = _builtin_tables()
    if text in builtin:
        return parameters_from_mapping(text, _resolve(text, builtin), origin=f"builtin:{_BUILTIN_FILE}")
    path_text, _, set_name = text.partition(":") if not Path(text).exists() else (text, "", "")
    path = Path(path_text)
    if not path.exists():
        if path_text.endswith(".toml") or "/" in path_text:
            raise ParameterError(f"parameter file {path_text!r} not found (a scenario file's relative path is read "
                                 "from that file's folder)")  # fmt: skip
        raise ParameterError(
            f"unknown parameter set {text!r}; known sets: {', '.join(builtin_set_names())} "
            "(or give the path of a TOML file)"
        )
    from ..validation import read_toml

    tables = read_toml(path, "parameter file", ParameterError)
    if _looks_like_set(tables):
        name = path.stem
        if set_name and set_name != name:
            raise ParameterError(
                f"{path}: holds one set at top level (named {name!r} after the file), not {set_name!r}"
            )
        base = tables.get("base")
        if base is not None and not isinstance(base, str):
            raise ParameterError(f"{name}.base: expected the name of another set, got {base!r}")
        table = _merge(_resolve(base, {}), tables) if base is not None else tables
        return parameters_from_mapping(name, table, origin=str(path))
    sets = {k: v for k, v in tables.items() if _looks_like_set(v)}
    if set_name:
        if set_name not in sets:
            raise ParameterError(f"{path}: no parameter set {set_name!r}; sets in file: {', '.join(sets)}")
        name = set_name
    elif len(sets) == 1:
        name = next(iter(sets))
    elif not sets:
        raise ParameterError(f"{path}: no parameter set found (a set is a table with a [vehicle] section)")
    else:
        raise ParameterError(f"{path}: holds several sets ({', '.join(sets)}); choose one with '{path}:NAME'")
    return parameters_from_mapping(name, _resolve(name, tables), origin=str(path))
