"""Controller configuration: every gain and option of the controller family, validated, TOML round trip.

The defaults are the proposed controller (PCA) exactly as printed in Section V (D14, D16-D18, D23).
A configuration file holds the top-level options and the tables ``[gains]`` and ``[fuzzy]``; any
field may be omitted (it takes the default) and unknown fields are errors::

    name = "my-pca"
    nussbaum = "proposed"        # proposed | conventional | none
    barrier = "iblf"             # iblf | none
    integral = true
    leakage = "integrable"       # integrable | constant | integrable_floor
    start = "as_printed"         # as_printed | bumpless
    omega0 = [0.05, 0.05, 0.05, 0.05]
    [gains]
    kappa_Q = 50.0
    [fuzzy]
    rules = 7
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .. import validation as v
from ..errors import InputError
from .blocks.fuzzy import RULE_LAYOUTS

__all__ = ["Gains", "FuzzyConfig", "ControllerConfig", "load_controller_config"]

NUSSBAUM_OPTIONS = ("proposed", "conventional", "none")
BARRIER_OPTIONS = ("iblf", "none")
LEAKAGE_OPTIONS = ("integrable", "constant", "integrable_floor")
START_OPTIONS = ("as_printed", "bumpless")
CHANNELS = ("V", "h", "gamma", "alpha", "Q")
FILTERED = ("gamma", "alpha", "Q")


@dataclass(frozen=True)
class Gains:
    """Design gains of Section III, in hfvlab's internal units (ft, s, rad; D5). Defaults: Section V (D16).

    ``kappa_*``/``l_*``: proportional and integral gains of (25), (36), (41), (45), (49);
    ``Gamma_*``: fuzzy adaptation gains (Gamma_x = Gamma I); ``rho_*``: Psi^ adaptation gains;
    ``upsilon_*``: Upsilon^ adaptation gains of the filters; ``tau_*``: filter time constants [s].

    Attributes
    ----------
    kappa_V, kappa_h, kappa_gamma, kappa_alpha, kappa_Q : float
        Proportional gains kappa_x, >= 0 (Section V: 2.5, 1.5, 2, 2, 50).
    l_V, l_h, l_gamma, l_alpha, l_Q : float
        Integral gains l_x, >= 0 (Section V: 3, 2, 2, 2, 2).
    Gamma_V, Gamma_h, Gamma_gamma, Gamma_alpha, Gamma_Q : float
        Fuzzy adaptation gains, Gamma_x = Gamma I, >= 0 (Section V: 5).
    rho_V, rho_h, rho_gamma, rho_alpha, rho_Q : float
        Psi^_x adaptation gains, >= 0 (Section V: 0.5).
    upsilon_gamma, upsilon_alpha, upsilon_Q : float
        Upsilon^_z adaptation gains, >= 0 (Section V: 0.5).
    tau_gamma, tau_alpha, tau_Q : float
        DSC filter time constants [s], > 0 (Section V: 0.5).
    """

    kappa_V: float = 2.5
    l_V: float = 3.0
    kappa_h: float = 1.5
    l_h: float = 2.0
    kappa_gamma: float = 2.0
    l_gamma: float = 2.0
    kappa_alpha: float = 2.0
    l_alpha: float = 2.0
    kappa_Q: float = 50.0
    l_Q: float = 2.0
    Gamma_V: float = 5.0
    Gamma_h: float = 5.0
    Gamma_gamma: float = 5.0
    Gamma_alpha: float = 5.0
    Gamma_Q: float = 5.0
    rho_V: float = 0.5
    rho_h: float = 0.5
    rho_gamma: float = 0.5
    rho_alpha: float = 0.5
    rho_Q: float = 0.5
    upsilon_gamma: float = 0.5
    upsilon_alpha: float = 0.5
    upsilon_Q: float = 0.5
    tau_gamma: float = 0.5
    tau_alpha: float = 0.5
    tau_Q: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name.startswith("tau_"):
                v.positive(f"gains.{f.name}", val, "s")
            else:
                v.nonnegative(f"gains.{f.name}", val)

    def channel(self, gain: str, ch: str) -> float:
        """The gain ``gain`` (``"kappa"``, ``"l"``, ``"Gamma"``, ``"rho"``, ``"upsilon"``, ``"tau"``) of channel ``ch``.

        Parameters
        ----------
        gain : str
            The gain's name without its channel.
        ch : {"V", "h", "gamma", "alpha", "Q"}
            Channel name (``"gamma"``, ``"alpha"``, ``"Q"`` only for ``upsilon`` and ``tau``).

        Returns
        -------
        float
            ``<gain>_<ch>``.
        """
        return float(getattr(self, f"{gain}_{ch}"))

    def kappa(self, ch: str) -> float:
        """The proportional gain kappa of a channel.

        Parameters
        ----------
        ch : {"V", "h", "gamma", "alpha", "Q"}
            Channel name.

        Returns
        -------
        float
            ``kappa_<ch>``, the weight of the error x~ (ft/s, ft, rad, rad, rad/s; D5) in the channel's law.
        """
        return float(getattr(self, f"kappa_{ch}"))

    def l_gain(self, ch: str) -> float:
        """The integral gain l of a channel.

        Parameters
        ----------
        ch : {"V", "h", "gamma", "alpha", "Q"}
            Channel name.

        Returns
        -------
        float
            ``l_<ch>``, the weight of int x~ dt in the channel's law.
        """
        return float(getattr(self, f"l_{ch}"))


@dataclass(frozen=True)
class FuzzyConfig:
    """Rule bases of the five fuzzy approximators (D17).

    Attributes
    ----------
    rules : int
        Rules per approximator (D17: about 5-9).
    width : float
        Gaussian width in normalised input units (each input's operating range maps to [-1, 1]).
    layout : {"halton", "diagonal"}
        Placement of the rule centres (see :mod:`hfvlab.control.blocks.fuzzy`).
    rate_scale_s : float
        Operating range of the filter-output rates gamma_c', alpha_c', Q_c': +-(box width)/rate_scale_s.
    """

    rules: int = 7
    width: float = 0.8
    layout: str = "halton"
    rate_scale_s: float = 1.0

    def __post_init__(self) -> None:
        v.integer("fuzzy.rules", self.rules, 1, 64)
        v.positive("fuzzy.width", self.width)
        v.choice("fuzzy.layout", self.layout, RULE_LAYOUTS)
        v.positive("fuzzy.rate_scale_s", self.rate_scale_s, "s")


@dataclass(frozen=True)
class ControllerConfig:
    """One member of the controller family (D14): every option and gain.

    Attributes
    ----------
    name, description : str
        Label (in results and plots) and a one-line description.
    nussbaum : {"proposed", "conventional", "none"}
        Proposed N_i (15) per channel; conventional w^2 cos w (same for all channels); or none, i.e.
        the nominal signs of the unfaulted model are assumed known (CUB).
    barrier : {"iblf", "none"}
        Asymmetric IBLFs (20), (28), (39), (44), (48), or quadratic errors (beta = 1).
    integral : bool
        The integral terms l_x int x~ of the laws.
    leakage : {"integrable", "constant", "integrable_floor"}
        sigma(t) = leakage_c/(leakage_a + t^2) (as printed), leakage_constant, or the integrable form
        bounded below by leakage_floor.
    leakage_a, leakage_c, leakage_constant, leakage_floor : float
        Constants of sigma(t): a [s^2] > 0, c [s^2] > 0, the constant sigma > 0, the floor >= 0.
    start : {"as_printed", "bumpless"}
        Initial DSC filter and integral states (D23).
    omega0 : 4 floats
        Initial Nussbaum arguments omega_1..omega_4 (D18; a scenario may override them).
    nussbaum_gain : 4 floats
        gamma_i of omega_i' = gamma_i beta x~ u_d, >= 0 (1 as printed; D24 option; 0 freezes omega_i at omega_i(0),
        as in the ablation of the adaptation).
    nussbaum_order : 4 ints
        Which of the functions N_1..N_4 of (15) (frequencies 2, 4, 8, 16) the channels V, gamma, alpha,
        Q use: a permutation of 1..4 ((1, 2, 3, 4) as printed). Lemmas 1-2 and the proof need the four
        frequencies, one per channel, not which channel gets which.
    nussbaum_magnitude : None or 4 floats
        Off (None) as printed. Given, channel i applies c_i N_i(omega_i) with the constant
        c_i = nussbaum_magnitude[i] / |N_i(omega_i(0))|, so the magnitude of its initial gain is the one given
        wherever omega_i(0) sits on N_i (|N_i(0.2)| is 2.6-3.5 times |N_i(0.05)|); > 0. A positive constant
        factor keeps every property of Lemma 1 that the proof uses (odd, even integral, the ratio of 4)
        up to that constant (D33). omega_i(0) at a zero of N_i (c_i > 1e3) is refused.
    sign_search : bool
        The supervisory sign search, an extension beyond the paper (off as printed): a channel whose error
        exceeds its threshold flips its Nussbaum argument, omega_i -> -omega_i, and doubles the threshold
        (:func:`hfvlab.control.family.sign_search`). Needs ``nussbaum = "proposed"`` (odd N_i).
    sign_search_threshold : 4 floats
        The first thresholds of the errors V~, gamma~, alpha~, Q~, as fractions of their box widths, > 0.
    sign_search_growth_s : 4 floats
        The thresholds of V, gamma, alpha, Q grow as (1 + t/sign_search_growth_s) [s], > 0.
    sign_search_dwell_s : 4 floats
        Time after a flip before the channel (V, gamma, alpha, Q) may flip again [s], >= 0.
    omega_max : float
        A run whose |omega_i| exceeds this ends with NUSSBAUM_OVERFLOW (D20).
    nominal_signs : "auto", "true" or 4 ints
        Signs assumed by ``nussbaum = "none"``; "auto" takes s_1..s_4 of the unfaulted nominal model
        at the initial trim (CUB); "true" the signs of the plant as flown (its uncertainty draw,
        design-model signs and reverse faults applied; known-direction control, a reference for the price
        of unknown directions, not a design for them).
    gains : Gains
        Design gains (D16).
    fuzzy : FuzzyConfig
        Rule bases of the approximators (D17).
    """

    name: str = "pca"
    description: str = "Proposed controller (PCA), as printed in Section V"
    nussbaum: str = "proposed"
    barrier: str = "iblf"
    integral: bool = True
    leakage: str = "integrable"
    leakage_a: float = 0.1
    leakage_c: float = 1.0
    leakage_constant: float = 0.1
    leakage_floor: float = 0.0
    start: str = "as_printed"
    omega0: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)
    nussbaum_gain: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    nussbaum_order: tuple[int, int, int, int] = (1, 2, 3, 4)
    nussbaum_magnitude: tuple[float, float, float, float] | None = None
    sign_search: bool = False
    sign_search_threshold: tuple[float, float, float, float] = (0.02, 0.034, 0.12, 0.15)
    sign_search_growth_s: tuple[float, float, float, float] = (1e3, 5.0, 50.0, 1e3)
    sign_search_dwell_s: tuple[float, float, float, float] = (5.0, 3.0, 1.0, 0.1)
    omega_max: float = 25.0
    nominal_signs: str | tuple[int, int, int, int] = "auto"
    gains: Gains = field(default_factory=Gains)
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)

    def __post_init__(self) -> None:
        v.string("controller.name", self.name)
        v.choice("controller.nussbaum", self.nussbaum, NUSSBAUM_OPTIONS)
        v.choice("controller.barrier", self.barrier, BARRIER_OPTIONS)
        v.boolean("controller.integral", self.integral)
        v.choice("controller.leakage", self.leakage, LEAKAGE_OPTIONS)
        v.positive("controller.leakage_a", self.leakage_a, "s^2")
        v.positive("controller.leakage_c", self.leakage_c)
        v.positive("controller.leakage_constant", self.leakage_constant)
        v.nonnegative("controller.leakage_floor", self.leakage_floor)
        v.choice("controller.start", self.start, START_OPTIONS)
        object.__setattr__(self, "omega0", v.vector("controller.omega0", self.omega0, 4, v.number))
        object.__setattr__(
            self, "nussbaum_gain", v.vector("controller.nussbaum_gain", self.nussbaum_gain, 4, v.nonnegative)
        )
        order = v.vector("controller.nussbaum_order", self.nussbaum_order, 4, lambda f, x: v.integer(f, x, 1, 4))
        if sorted(order) != [1, 2, 3, 4]:
            raise InputError(f"controller.nussbaum_order = {list(order)}: accepted a permutation of 1, 2, 3, 4 "
                             "(one function (15) per channel)")  # fmt: skip
        object.__setattr__(self, "nussbaum_order", tuple(int(i) for i in order))
        if self.nussbaum_magnitude is not None:
            object.__setattr__(self, "nussbaum_magnitude",
                               v.vector("controller.nussbaum_magnitude", self.nussbaum_magnitude, 4, v.positive))  # fmt: skip
        v.boolean("controller.sign_search", self.sign_search)
        object.__setattr__(self, "sign_search_threshold",
                           v.vector("controller.sign_search_threshold", self.sign_search_threshold, 4, v.positive))  # fmt: skip
        object.__setattr__(self, "sign_search_growth_s",
                           v.vector("controller.sign_search_growth_s", self.sign_search_growth_s, 4, v.positive))  # fmt: skip
        object.__setattr__(self, "sign_search_dwell_s",
                           v.vector("controller.sign_search_dwell_s", self.sign_search_dwell_s, 4, v.nonnegative))  # fmt: skip
        if self.sign_search and self.nussbaum != "proposed":
            raise InputError("controller.sign_search = true needs nussbaum = 'proposed' (its flip omega -> -omega "
                             "reverses an odd N_i; the conventional w^2 cos w is even)")  # fmt: skip
        v.number("controller.omega_max", self.omega_max, 0.0, 26.0, lo_open=True)
        if any(abs(w) >= self.omega_max for w in self.omega0):
            raise InputError(f"controller.omega0 = {list(self.omega0)}: each |omega_i(0)| must be below omega_max")
        if isinstance(self.nominal_signs, str) and self.nominal_signs not in ("auto", "true"):
            raise InputError(f"controller.nominal_signs = {self.nominal_signs!r}: accepted \"auto\", \"true\" or 4 "
                             "values, each +1 or -1")  # fmt: skip
        if self.nominal_signs not in ("auto", "true"):
            signs = v.vector(
                "controller.nominal_signs",
                self.nominal_signs,
                4,
                lambda f, s: v.choice(f, s, (1, -1)),
            )
            object.__setattr__(self, "nominal_signs", tuple(int(s) for s in signs))
        if not isinstance(self.gains, Gains):
            raise InputError("controller.gains: expected a Gains table")
        if not isinstance(self.fuzzy, FuzzyConfig):
            raise InputError("controller.fuzzy: expected a FuzzyConfig table")

    # ---- convenience ---------------------------------------------------------------------------------
    def with_gains(self, **changes: float) -> ControllerConfig:
        """A copy with some gains changed.

        Parameters
        ----------
        **changes : float
            Fields of :class:`Gains` (e.g. ``kappa_Q=10.0``), in the internal units of D5.

        Returns
        -------
        ControllerConfig
            The validated copy.
        """
        return replace(self, gains=replace(self.gains, **changes))

    def with_options(self, **changes: Any) -> ControllerConfig:
        """A copy with some top-level options changed (``fuzzy=FuzzyConfig(...)`` also works).

        Parameters
        ----------
        **changes
            Fields of :class:`ControllerConfig` (e.g. ``start="bumpless"``, ``omega0=(0.05,) * 4``).

        Returns
        -------
        ControllerConfig
            The validated copy.
        """
        return replace(self, **changes)

    # ---- TOML ------------------------------------------------------------------------------------
    def to_mapping(self) -> dict[str, Any]:
        """TOML-ready mapping (round-trips through :meth:`from_mapping`).

        Returns
        -------
        dict
            Every top-level field (tuples as lists) and the tables ``gains`` and ``fuzzy``.
        """
        out: dict[str, Any] = {}
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name in ("gains", "fuzzy"):
                out[f.name] = asdict(val)
            elif val is None:
                continue  # an option that is off (nussbaum_magnitude): TOML has no null
            elif isinstance(val, tuple):
                out[f.name] = list(val)
            else:
                out[f.name] = val
        return out

    @classmethod
    def from_mapping(cls, table: Any, where: str = "controller") -> ControllerConfig:
        """Validate a mapping of the configuration schema (missing fields take the PCA defaults).

        Parameters
        ----------
        table : mapping
            Top-level options and optional tables ``gains`` and ``fuzzy`` (see the module docstring).
        where : str
            Name of the mapping in error messages.

        Returns
        -------
        ControllerConfig

        Raises
        ------
        InputError
            Unknown fields or invalid values (the message names the field).
        """
        t = dict(v.table(where, table))
        top = {f.name for f in fields(cls)}
        v.no_unknown(where, t, top)
        gains_t = dict(v.table(f"{where}.gains", t.pop("gains", {})))
        fuzzy_t = dict(v.table(f"{where}.fuzzy", t.pop("fuzzy", {})))
        v.no_unknown(f"{where}.gains", gains_t, {f.name for f in fields(Gains)})
        v.no_unknown(f"{where}.fuzzy", fuzzy_t, {f.name for f in fields(FuzzyConfig)})
        for key in (
            "omega0",
            "nussbaum_gain",
            "nussbaum_order",
            "nussbaum_magnitude",
            "sign_search_threshold",
            "sign_search_dwell_s",
            "sign_search_growth_s",
        ):
            if key in t and isinstance(t[key], list):
                t[key] = tuple(t[key])
        if isinstance(t.get("nominal_signs"), list):
            t["nominal_signs"] = tuple(t["nominal_signs"])
        try:
            return cls(gains=Gains(**gains_t), fuzzy=FuzzyConfig(**fuzzy_t), **t)
        except TypeError as exc:  # pragma: no cover - guarded by no_unknown
            raise InputError(f"{where}: {exc}") from None


def load_controller_config(path: str | Path) -> ControllerConfig:
    """Load a controller configuration TOML file (top level, or under a ``[controller]`` table).

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    ControllerConfig
        Unset fields take the PCA defaults; ``name`` defaults to the file's stem.

    Raises
    ------
    InputError
        Unreadable file, invalid TOML, unknown fields or invalid values.
    """
    p = Path(path)
    data = v.read_toml(p, "controller file")
    if "controller" in data and isinstance(data["controller"], dict) and len(data) == 1:
        data = data["controller"]
    cfg = ControllerConfig.from_mapping(data, where=p.name)
    if "name" not in data:
        cfg = replace(cfg, name=p.stem)
    if "description" not in data:
        cfg = replace(cfg, description=f"from {p.name} (unset fields take the PCA defaults of Section V)")
    return cfg
