"""Controller configuration: every gain and option of the controller family, validated, TOML round trip.

The defaults are the proposed controller (PCA) exactly as printed in Section V (D14, D16-D18, D23).
A configuration file holds the top-level options, one table of gains per channel (``[gains.V]``,
``[gains.h]``, ``[gains.gamma]``, ``[gains.alpha]``, ``[gains.Q]``) and ``[fuzzy]``; any field may be
omitted (it takes the default) and unknown fields are errors::

    name = "my-pca"
    nussbaum = "proposed"        # proposed | conventional | none
    barrier = "iblf"             # iblf | none
    integral = true
    leakage = "integrable"       # integrable | constant | integrable_floor
    start = "as_printed"         # as_printed | bumpless
    omega0 = [0.05, 0.05, 0.05, 0.05]
    [gains.Q]
    kappa = 50.0
    [fuzzy]
    rules = 7

What each field accepts is declared once, as :class:`hfvlab.validation.Field` tuples (:data:`CONTROLLER_FIELDS`,
:data:`GAIN_FIELDS`, :data:`FUZZY_FIELDS`); the dataclasses check themselves against them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .. import validation as v
from ..errors import InputError
from ..flat import Block
from ..validation import Field
from .blocks.fuzzy import RULE_LAYOUTS
from .blocks.nussbaum import NUSSBAUM_KINDS
from .blocks.robust import LEAKAGE_KINDS

__all__ = ["ChannelGains", "FilteredChannelGains", "Gains", "FuzzyConfig", "ControllerConfig",
           "load_controller_config", "CONTROLLER_FIELDS", "GAIN_FIELDS", "FUZZY_FIELDS", "FLAT_GAINS", "Option",
           "option_blocks", "pack_options"]  # fmt: skip

NUSSBAUM_OPTIONS = ("proposed", "conventional", "none")
BARRIER_OPTIONS = ("iblf", "none")
LEAKAGE_OPTIONS = ("integrable", "constant", "integrable_floor")
START_OPTIONS = ("as_printed", "bumpless", "bumpless_inputs")
OBSERVER_INPUTS = ("gamma", "gamma_c", "gamma_cmd")
GOVERNOR_MODES = ("toward",)
CHANNELS = ("V", "h", "gamma", "alpha", "Q")
FILTERED = ("gamma", "alpha", "Q")


# ---- an option that reaches the law, declared in one row -----------------------------------------------------
@dataclass(frozen=True)
class Option(Field):
    """A field whose value the law reads: what it accepts and the block of the parameter vector it becomes.

    One row declares an option: its check (the :class:`~hfvlab.validation.Field` it is), its block of
    :data:`hfvlab.control.family.PARAMS` (:meth:`blocks`, named after the key) and its packing (:meth:`encode`,
    used by :func:`hfvlab.control.resolved.pack_parameters`). The law reads ``cp[CP.<key>]``.

    Attributes
    ----------
    codes : tuple of (value, float) pairs
        The number each value of a ``"choice"`` becomes (default: its position in ``options``, and with
        ``allow_none`` None 0 and the options from 1); a ``"boolean"`` is 1 or 0.
    flag : str
        For an option whose None is not a value of its block (a vector whose accepted range holds 0): the name of
        a one-element block that is 1 when the option is set and 0 when it is None (its block then holds zeros).
    labels : tuple of str
        Labels of a vector's elements (default ``key[1]`` ... ``key[n]``).

    Numbers and vectors are packed as they are; None becomes 0 (each element 0).
    """

    codes: tuple[tuple[Any, float], ...] = ()
    flag: str = ""
    labels: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        """Elements of the option's block."""
        return self.length or 1

    def _code(self, value: Any) -> float:
        if self.codes:
            return dict(self.codes)[value]
        if self.kind == "boolean":
            return 1.0 if value else 0.0
        if value is None:
            return 0.0
        return float(self.options.index(value) + (1 if self.allow_none else 0))

    def encode(self, value: Any) -> dict[str, Any]:
        """The option's blocks with ``value`` packed (a validated value of the field)."""
        if self.kind in ("boolean", "choice"):
            packed: Any = self._code(value)
        elif self.length:
            packed = (0.0,) * self.length if value is None else tuple(float(x) for x in value)
        else:
            packed = 0.0 if value is None else float(value)
        out = {self.key: packed}
        if self.flag:
            out[self.flag] = 0.0 if value is None else 1.0
        return out

    def encoding_text(self) -> str:
        """How the values become numbers, for the block's description."""
        if self.kind == "boolean":
            return "1: on, 0: off"
        if self.kind == "choice":
            codes = dict(self.codes) if self.codes else {o: self._code(o) for o in (None, *self.options)
                                                         if o is not None or self.allow_none}  # fmt: skip
            return ", ".join(f"{'off' if k is None else k} {c:g}" for k, c in codes.items())
        return "as given; off: 0" if self.allow_none else "as given"

    def blocks(self) -> tuple[Block, ...]:
        """The option's blocks of the parameter vector (its own, then its flag's)."""
        unit = self.unit or "-"
        labels = self.labels or (tuple(f"{self.key}[{i}]" for i in range(1, self.length + 1))
                                 if self.length else ())  # fmt: skip
        own = Block(self.key, self.size, unit, labels, f"{self.doc} ({self.encoding_text()})")
        if not self.flag:
            return (own,)
        return own, Block(self.flag, 1, "-", (), f"1: {self.key} is set, 0: it is off")


def option_blocks(fields: tuple[Field, ...]) -> list[Block]:
    """The parameter-vector blocks of the :class:`Option` rows among ``fields``, in order."""
    return [b for f in fields if isinstance(f, Option) for b in f.blocks()]


def pack_options(obj: Any, fields: tuple[Field, ...]) -> dict[str, Any]:
    """The packed values of the :class:`Option` rows among ``fields``, read from ``obj``'s attributes."""
    out: dict[str, Any] = {}
    for f in fields:
        if isinstance(f, Option):
            out.update(f.encode(getattr(obj, f.attr)))
    return out


# ---- the gains, grouped by channel ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ChannelGains:
    """The design gains of one channel x of Section III, in hfvlab's internal units (ft, s, rad; D5).

    Checked where the channels are grouped, in :class:`Gains` (the messages name ``gains.<channel>.<gain>``).

    Attributes
    ----------
    kappa : float
        Proportional gain kappa_x of (25), (36), (41), (45), (49), >= 0 (the weight of the error x~).
    l : float
        Integral gain l_x, >= 0 (the weight of int x~ dt).
    Gamma : float
        Fuzzy adaptation gain, Gamma_x = Gamma I, >= 0.
    rho : float
        Psi^_x adaptation gain, >= 0.
    """

    kappa: float
    l: float
    Gamma: float = 5.0
    rho: float = 0.5


@dataclass(frozen=True)
class FilteredChannelGains(ChannelGains):
    """The gains of a channel z whose virtual command passes a DSC filter (gamma, alpha, Q): those of
    :class:`ChannelGains` and the filter's.

    Attributes
    ----------
    upsilon : float
        Upsilon^_z adaptation gain of the filter, >= 0.
    tau : float
        DSC filter time constant tau_z [s], > 0.
    """

    upsilon: float = 0.5
    tau: float = 0.5


# units of kappa_x and l_x in ft, s, rad (docs/controllers.md, "Units"); Gamma, rho, upsilon are per unit
_GAIN_UNITS = {"V": ("s/ft", "1/ft"), "h": ("1/s", "1/s^2"), "gamma": ("", "1/s"), "alpha": ("1/s", "1/s^2"),
               "Q": ("s", "")}  # fmt: skip


def _gain_fields(ch: str) -> tuple[Field, ...]:
    kappa_unit, l_unit = _GAIN_UNITS[ch]
    loop = (
        Field("kappa", "[0, inf)", kappa_unit, doc=f"proportional gain kappa_{ch}"),
        Field("l", "[0, inf)", l_unit, doc=f"integral gain l_{ch}"),
        Field("Gamma", "[0, inf)", doc=f"fuzzy adaptation gain, Gamma_{ch} = Gamma I"),
        Field("rho", "[0, inf)", doc=f"adaptation gain of Psi^_{ch}"),
    )
    if ch not in FILTERED:
        return loop
    return (*loop, Field("upsilon", "[0, inf)", doc=f"adaptation gain of Upsilon^_{ch}"),
            Field("tau", "(0, inf)", "s", doc=f"DSC filter time constant tau_{ch}"))  # fmt: skip


GAIN_FIELDS: dict[str, tuple[Field, ...]] = {ch: _gain_fields(ch) for ch in CHANNELS}
"""What each gain of each channel accepts (the keys of ``[gains.<channel>]``)."""

FLAT_GAINS: dict[str, tuple[str, str]] = {f"{f.key}_{ch}": (ch, f.key) for ch in CHANNELS for f in GAIN_FIELDS[ch]}
"""The flat spelling of the gains before they were grouped by channel (``kappa_Q`` -> ``("Q", "kappa")``): files
that use it are refused with a message naming the new spelling."""


@dataclass(frozen=True)
class Gains:
    """Design gains of Section III, one :class:`ChannelGains` per channel. Defaults: Section V (D16).

    ``gains.Q.kappa`` or ``gains["Q"].kappa``; in TOML ``[gains.Q] kappa = 50.0``.

    Attributes
    ----------
    V, h : ChannelGains
        Velocity and altitude channels: kappa, l, Gamma, rho (Section V: kappa 2.5 and 1.5, l 3 and 2).
    gamma, alpha, Q : FilteredChannelGains
        The filtered steps of the altitude cascade, also upsilon and tau (Section V: kappa 2, 2, 50; l 2).

    Every channel: Gamma = 5 (Gamma_x = 5 I), rho = 0.5; the filtered ones upsilon = 0.5, tau = 0.5 s.
    """

    V: ChannelGains = ChannelGains(kappa=2.5, l=3.0)
    h: ChannelGains = ChannelGains(kappa=1.5, l=2.0)
    gamma: FilteredChannelGains = FilteredChannelGains(kappa=2.0, l=2.0)
    alpha: FilteredChannelGains = FilteredChannelGains(kappa=2.0, l=2.0)
    Q: FilteredChannelGains = FilteredChannelGains(kappa=50.0, l=2.0)

    def __post_init__(self) -> None:
        for ch in CHANNELS:
            g = self[ch]
            kind = FilteredChannelGains if ch in FILTERED else ChannelGains
            if type(g) is not kind:
                raise InputError(f"gains.{ch}: expected {kind.__name__}({', '.join(v.keys(GAIN_FIELDS[ch]))}), "
                                 f"got {g!r}")  # fmt: skip
            object.__setattr__(self, ch, replace(g, **v.check_attributes(g, f"gains.{ch}", GAIN_FIELDS[ch])))

    def __getitem__(self, ch: str) -> ChannelGains:
        """The gains of channel ``ch`` (``"V"``, ``"h"``, ``"gamma"``, ``"alpha"``, ``"Q"``).

        Parameters
        ----------
        ch : str
            Channel name.

        Returns
        -------
        ChannelGains
            A :class:`FilteredChannelGains` for gamma, alpha and Q.

        Raises
        ------
        KeyError
            Not a channel.
        """
        by_channel = {"V": self.V, "h": self.h, "gamma": self.gamma, "alpha": self.alpha, "Q": self.Q}
        if ch not in by_channel:
            raise KeyError(f"no channel {ch!r}; channels: {', '.join(CHANNELS)}")
        return by_channel[ch]

    def changed(self, **channels: Mapping[str, float] | ChannelGains) -> Gains:
        """A copy with some gains changed: ``changed(Q={"kappa": 10.0}, h={"kappa": 0.3, "l": 0.02})``.

        Parameters
        ----------
        **channels : mapping or ChannelGains
            Per channel, the gains to change (the others keep their values), or the channel's gains whole.

        Returns
        -------
        Gains
            The validated copy.

        Raises
        ------
        InputError
            An unknown channel or gain, or a value out of range.
        """
        v.no_unknown("gains", channels, CHANNELS)
        new: dict[str, ChannelGains] = {}
        for ch, change in channels.items():
            if isinstance(change, ChannelGains):
                new[ch] = change
                continue
            v.no_unknown(f"gains.{ch}", v.table(f"gains.{ch}", change), v.keys(GAIN_FIELDS[ch]))
            new[ch] = replace(self[ch], **change)
        return replace(self, **new)  # type: ignore[arg-type]


def _gains_from_mapping(where: str, table: Any) -> Gains:
    """:class:`Gains` from ``{channel: {gain: value}}``; omitted gains take the Section V values."""
    t = v.table(where, table)
    for key, val in t.items():
        if key in FLAT_GAINS:
            ch, gain = FLAT_GAINS[key]
            raise InputError(f"{where}.{key}: gains are grouped by channel (the flat name {key} is no longer read); "
                             f"write [gains.{ch}] {gain} = {val!r} (a plan's dotted key: \"gains.{ch}.{gain}\")")  # fmt: skip
    v.no_unknown(where, t, CHANNELS)
    channels = {}
    for ch, sub in t.items():
        sub = v.table(f"{where}.{ch}", sub)
        v.no_unknown(f"{where}.{ch}", sub, v.keys(GAIN_FIELDS[ch]))
        channels[ch] = sub
    return Gains().changed(**channels)


# ---- fuzzy rule bases ----------------------------------------------------------------------------------------
FUZZY_FIELDS: tuple[Field, ...] = (
    Option("rules", "[1, 64]", kind="integer", doc="rules per approximator"),
    Option("width", "(0, inf)", doc="Gaussian width in normalised input units"),
    Field("layout", kind="choice", options=RULE_LAYOUTS, doc="placement of the rule centres"),
    Field("rate_scale_s", "(0, inf)", "s", doc="operating range of the filter-output rates"),
)
"""What each field of ``[fuzzy]`` accepts."""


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
        _store(self, v.check_attributes(self, "fuzzy", FUZZY_FIELDS))


# ---- the top-level options -----------------------------------------------------------------------------------
def _nussbaum_order(name: str, value: Any) -> tuple[int, ...]:
    order = v.vector(name, value, 4, lambda f, x: v.integer(f, x, 1, 4))
    if sorted(order) != [1, 2, 3, 4]:
        raise InputError(
            f"{name} = {list(order)}: accepted a permutation of 1, 2, 3, 4 (one function (15) per channel)"
        )
    return tuple(int(i) for i in order)


def _nominal_signs(name: str, value: Any) -> str | tuple[int, ...]:
    if isinstance(value, str):
        if value not in ("auto", "true"):
            raise InputError(f'{name} = {value!r}: accepted "auto", "true" or 4 values, each +1 or -1')
        return value
    return tuple(int(s) for s in v.vector(name, value, 4, lambda f, s: v.choice(f, s, (1, -1))))


CONTROLLER_FIELDS: tuple[Field, ...] = (
    Field("name", kind="string", check=v.label, doc="label in results and plots: 1-200 printable characters"),
    Field("description", kind="string", doc="one-line description"),
    Option("nussbaum", kind="choice", options=NUSSBAUM_OPTIONS, codes=tuple(NUSSBAUM_KINDS.items()), doc="Nussbaum functions N_i"),
    Option("barrier", kind="choice", options=BARRIER_OPTIONS, codes=(("iblf", 1.0), ("none", 0.0)), doc="asymmetric IBLFs or quadratic errors"),
    Option("barrier_cap", "[4, inf)", allow_none=True, doc="largest barrier weight beta of a measured state (off: None)"),
    Option("integral", kind="boolean", doc="the integral terms l_x int x~"),
    Option("leakage", kind="choice", options=LEAKAGE_OPTIONS, codes=tuple(LEAKAGE_KINDS.items()), doc="the form of sigma(t)"),
    Option("leakage_a", "(0, inf)", "s^2", doc="a of c/(a + t^2)"),
    Option("leakage_c", "(0, inf)", doc="c of c/(a + t^2)"),
    Option("leakage_constant", "(0, inf)", doc="sigma of leakage = constant"),
    Option("leakage_floor", "[0, inf)", doc="floor of leakage = integrable_floor"),
    Field("start", kind="choice", options=START_OPTIONS, doc="initial filter and integral states (D23)"),
    Field("omega0", kind="vector", length=4, doc="initial Nussbaum arguments omega_1..omega_4"),
    Option("nussbaum_gain", "[0, inf)", kind="vector", length=4, doc="gamma_i of omega_i' = gamma_i beta x~ u_d"),
    Option("nussbaum_order", kind="any", length=4, check=_nussbaum_order, doc="which N_1..N_4 the channels V, gamma, alpha, Q use"),
    Field("nussbaum_magnitude", "(0, inf)", kind="vector", length=4, allow_none=True,
          doc="magnitudes of the initial Nussbaum gains (off: None)"),
    Option("sign_search", kind="boolean", doc="the supervisory sign search"),
    Option("sign_search_threshold", "(0, inf)", kind="vector", length=4, doc="first thresholds, in box widths"),
    Option("sign_search_growth_s", "(0, inf)", "s", kind="vector", length=4, doc="growth time of the thresholds"),
    Option("sign_search_dwell_s", "[0, inf)", "s", kind="vector", length=4, doc="time between flips of a channel"),
    Option("sign_search_accel_s", "[0, inf)", "s", kind="vector", length=4, allow_none=True,
          doc="sampling period of the growth test (0: a channel without it; off: None)"),
    Option("sign_search_rate_per_s", "[0, inf)", "1/s", kind="vector", length=4, allow_none=True,
          doc="least relative growth rate e'/e of the growth test (0: any growth; off: None)"),
    Option("sign_search_hold_s", "[0, inf)", "s", kind="vector", length=4, allow_none=True,
          doc="time a channel's search waits after another channel's flip (0: no wait; off: None)"),
    Option("sign_search_stop_s", "[0, 1e3]", "s", allow_none=True, flag="stop_guard",
           doc="the elevator's search waits while its command is beyond the elevator's stop and this long after (off: None)"),
    Option("elevator_probe", "[0, 10]", kind="vector", length=3, allow_none=True,
           labels=("elevator_probe[amplitude_deg]", "elevator_probe[length_s]", "elevator_probe[lag_s]"),
           doc="the elevator's direction identified by a doublet at the start: amplitude [deg], length [s] and the lag "
               "of Q's answer [s] (off: None)"),
    Option("command_margin", "[0, 0.5)", kind="vector", length=3, allow_none=True, flag="command_limit",
           labels=("command_margin[gamma]", "command_margin[alpha]", "command_margin[Q]"),
          doc="virtual commands gamma, alpha, Q kept this far inside their boxes, in box widths (off: None)"),
    Option("anti_windup_s", "(0, 1e3]", "s", allow_none=True,
           doc="back-calculation: a clipped command's integral unwinds its excess with this time constant (off: None)"),
    Option("feedforward", kind="boolean", doc="the altitude command (36) adds the reference's rate h_r'"),
    Option("lag_compensation", kind="boolean", doc="and tau_gamma h_r'', the gamma filter's lag (needs feedforward)"),
    Option("observer_bandwidth", "(0, 1e3]", "rad/s", allow_none=True,
          doc="bandwidth of the altitude channel's disturbance observer (off: None)"),
    Option("observer_order", kind="choice", options=(1, 2), codes=((1, 1.0), (2, 2.0)), doc="its disturbance model: 1 constant, 2 ramp"),
    Option("observer_input", kind="choice", options=OBSERVER_INPUTS,
          doc="the rate it is told: V gamma, V gamma_c (the filter's output) or V gamma_cmd (the command)"),
    Option("governor_band", "(0, 0.5]", "box width", allow_none=True,
          doc="the reference governor: its band near the gamma and alpha bounds (off: None)"),
    Option("governor_rate_per_s", "[0, 10]", "1/s", doc="rate at which the governed altitude reference catches up"),
    Option("governor_mode", kind="choice", options=GOVERNOR_MODES, allow_none=True,
          doc='"toward": slowed only near the bound the loop pushes toward (absent: near either bound)'),
    Option("governor_clip_deg", "(0, 10]", "deg", allow_none=True,
           doc="the reference also slowed while alpha's clipped command holds the vehicle back, fully from this excess "
               "(off: None)"),
    Option("engage_after_s", "(0, 1e3]", "s", allow_none=True,
           doc="the engaged gains blend in this long after the last flip, over as long again (off: None)"),
    Option("engaged_kappa", "[0, inf)", kind="vector", length=5, allow_none=True,
           labels=tuple(f"engaged_kappa[{ch}]" for ch in CHANNELS), doc="kappa of V, h, gamma, alpha, Q once engaged"),
    Option("engaged_l", "[0, inf)", kind="vector", length=5, allow_none=True,
           labels=tuple(f"engaged_l[{ch}]" for ch in CHANNELS), doc="l of V, h, gamma, alpha, Q once engaged"),
    Field("omega_max", "(0, 26]", doc="|omega_i| above which a run ends with NUSSBAUM_OVERFLOW"),
    Field("nominal_signs", kind="any", check=_nominal_signs, doc='signs of nussbaum = "none": "auto", "true" or 4'),
)  # fmt: skip
"""What each top-level option of a configuration accepts (the tables ``gains`` and ``fuzzy`` apart)."""


def _store(obj: Any, values: dict[str, Any]) -> None:
    """Set validated values on a frozen dataclass (from its ``__post_init__``)."""
    for name, val in values.items():
        object.__setattr__(obj, name, val)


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
    barrier_cap : None or float
        The barrier weight of (22), beta(x) = (hi - lo)^2 / ((hi - x)(x - lo)), at most this, in [4, inf) (an
        extension; off: None, as printed: beta is +inf at a bound). The laws act on measured states: with sensor
        noise the measured gamma or alpha reaches its bound while the true one is inside, and the law as printed is
        undefined there (the state goes non-finite). Capped, a measurement at or past its bound gives a large,
        finite weight; beta = B at a distance of about w / B from a bound (w the box width). Without noise and
        inside the box below the cap nothing changes.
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
    sign_search_accel_s : None or 4 floats
        The growth test, a further extension (off: None): channel i with a period T_i > 0 may flip only while
        its error grows away from zero faster and faster, judged from three samples of the error at least T_i
        apart while it is above its threshold (:func:`hfvlab.control.family.sign_search`) [s], >= 0 (0: that channel without the test). A wrong
        direction feeds its own error back and makes it grow exponentially; a transient the right direction
        meets (the draw's initial imbalance, another channel's turn) slows while it grows.
    sign_search_rate_per_s : None or 4 floats
        The growth test's rate, a further extension (off: None, the same as 0): channel i may flip only while
        its error's relative growth rate e'/e, from the newest two samples of the growth test, is at least
        lambda_i [1/s], >= 0. A wrong direction makes the error grow at about the rate of the channel's own
        feedback; a command the right direction follows with a lag (a ramp) gives e'/e near 0. Needs the
        growth test on each channel with lambda_i > 0.
    sign_search_hold_s : None or 4 floats
        The hold, a further extension (off: None, the same as 0): channel i's search waits hold_i [s], >= 0, after a
        flip of any other channel. A flip steps that channel's command (the throttle's, by up to Phi's whole range),
        and the other channels' errors answer the step whatever their directions: with a right direction too, an
        elevator the step saturates lets Q~ grow for a while. A wrong direction shows from the start, before any
        other channel has flipped, which the hold leaves alone.
    sign_search_stop_s : None or float
        The stop guard, a further extension (off: None): the elevator channel's search (Q~) does not judge while the
        elevator's command lies beyond the elevator's stop (its travel on the nearer side, D10; a reverse fault swaps
        the stops, so beyond it the elevator is on a stop whichever way it acts), nor for this long [s] in [0, 1e3]
        after it comes back. On its stop the elevator no longer answers the law, so Q~ grows whatever its
        direction: the growth says nothing of that direction. Without a stop in the scenario
        (``actuators.saturate = false``) it does nothing.
    elevator_probe : None or 3 floats
        The elevator probe, an extension beyond the paper (off: None): [A, T, L], the amplitude A [deg] in (0, 10],
        the length T [s] in (0, 10] of a doublet on the elevator (+A for T/2, then -A for T/2) on top of the command
        flown before the run, which the elevator holds meanwhile, and the largest lag L [s] in [0, 10] with which
        the measured Q may answer (input and measurement delays, the actuator's lag). Until L + 5 T/4 the pitch
        channel's law is not applied and its states stand still; then the sign of Q's answer, the coefficient of the
        doublet's integral delayed by the lag in [0, L] that explains Q best in a least-squares fit of the measured Q
        that also takes out a constant and a ramp (what the draw's imbalance does), sets the sign of N_4 (omega_4 -> -omega_4 where it disagrees), the
        slope of alpha against the integral of Q sets that of N_3, the pitch integral is re-anchored so the elevator
        command cancels the fitted imbalance, and the law takes over. The sign search then keeps the throttle's and
        the flight-path channel's.
    command_margin : None or 3 floats
        The command limit, an extension beyond the paper (off: None): the virtual commands gamma_cmd (36),
        alpha_cmd (41) and Q_cmd (45) are clipped to their boxes shrunk by this fraction of the box width on each
        side, in [0, 0.5). Each channel's barrier keeps its state near the command it follows, so a command that
        leaves its box takes the state with it; clipped, the command stays inside and the channel's own error takes
        up the difference. The channel's integral is left as it is (a switched anti-windup, the integral stopped
        while the command is clipped, makes the closed loop chatter on the clip).
    anti_windup_s : None or float
        Back-calculation anti-windup for the command limit, an extension beyond the paper (off: None): the time
        constant T_t [s] in (0, 1e3]. While a virtual command is clipped, the integral of the channel that computes
        it (h for gamma_cmd, gamma for alpha_cmd, alpha for Q_cmd) also integrates the command's excess over its
        clip divided by l T_t, so the unclipped command returns to the clip with time constant T_t instead of
        growing (Astrom and Hagglund's tracking anti-windup; the switched one chatters). Needs ``command_margin``.
    feedforward : bool
        The reference feed-forward, an extension beyond the paper (off as printed): the altitude command (36) adds
        the reference's rate, gamma_cmd = (... + h_r')/V. The paper leaves h_r' to the approximator W^_h^T phi_h
        (its S_h of (34) holds -xi_h h_r'/beta_h), which learns it only as fast as its adaptation; h' = V gamma is
        kinematics, not an uncertain model, so the rate a perfect tracker needs is known.
    lag_compensation : bool
        With the feed-forward, also tau_gamma h_r'': the first-order DSC filter (31) delays gamma_cmd by about
        tau_gamma, and this leads the reference's part of it by as much (an extension; needs ``feedforward``).
    observer_bandwidth : None or float
        The altitude channel's extended-state disturbance observer, an extension beyond the paper (off: None):
        its bandwidth w [rad/s] in (0, 1e3]. It estimates d_h of h' = V gamma + d_h (14), and the command (36)
        takes the estimate off (:func:`hfvlab.control.family._observer`).
    observer_order : {1, 2}
        The observer's disturbance model: 1 a constant, 2 a ramp (d'' = 0). A slow sinusoid of frequency W is left
        with an error of about 2 W/w of its amplitude with order 1, 3 (W/w)^2 with order 2.
    observer_input : {"gamma", "gamma_c", "gamma_cmd"}
        The rate the observer is told: V gamma (it then sees d_h alone), V gamma_c (also what the attitude loops
        leave of gamma - gamma_c) or V gamma_cmd (also the DSC filter's lag).
    governor_band : None or float
        The reference governor, an extension beyond the paper (off: None): the altitude reference the law tracks,
        h_g, is slowed when gamma or alpha comes within this fraction of its box width of a bound, and stops at the
        bound, in (0, 0.5] (:func:`hfvlab.control.family._governor`). Instead of one low altitude gain for every
        manoeuvre, the reference is slowed only where the climb or descent would take the vehicle out of its box.
        The indices are still taken against the scenario's reference h_r.
    governor_rate_per_s : float
        Rate k_g [1/s] in [0, 10] at which h_g catches up with h_r after it was slowed.
    governor_mode : None or "toward"
        None (absent, as first built): slowed near either bound of gamma's and alpha's boxes. "toward": only near the
        bound the loop pushes the state toward (the side of its filtered command gamma_c, alpha_c), and h_g, while
        slowed, follows the vehicle's rate V gamma by (1 - lambda) instead of stopping. Without it the governor slows a
        climb near alpha's lower bound, and a stopped h_g below a climbing vehicle commands a descent
        (docs/controllers.md).
    governor_clip_deg : None or float
        The governor carries alpha's command limit up to the altitude reference, an extension beyond the paper (off:
        None): while alpha_cmd is clipped, lambda is also at most 1 - S(e / b), e the excess of alpha's command over
        its clip with the reference as the rest of the governor has it, S(s) = s^2 (3 - 2 s), so the reference stops
        from e = b [deg] in (0, 10] (:func:`hfvlab.control.family._clip_factor`; the law is then evaluated again with
        the slowed reference). Only where the clip holds the vehicle back from the reference's motion (alpha held
        below what the climb asks, or above what the descent asks). A vehicle whose alpha cannot follow cannot follow
        the climb either: the reference waits for it instead of the altitude loop asking gamma for the lag; it
        catches up at ``governor_rate_per_s`` after. With or without ``governor_band``; needs ``command_margin``.
    engage_after_s : None or float
        Engaged gains, an extension beyond the paper (off: None): T in (0, 1e3] s. The gains kappa and l of the five
        channels blend from ``gains`` to ``engaged_kappa`` and ``engaged_l`` between T and 2 T after the last flip of
        the sign search (after t = 0 when nothing has flipped), by s = S((t - t_flip - T)/T), S the smoothstep; a
        flip returns them to ``gains`` at once (:func:`hfvlab.control.family._engagement`). The directions are
        searched with gains whose start-up transients the search was set on, and tracked with a damped cascade
        (docs/controllers.md, "The cascade's damping"). Bumpless: each integral state is rescaled as its gain moves
        (I' = x~ - (l'/l) I), so the integral term l I, which holds the trim, is continuous, and a flip's rescaling
        keeps every command's value.
    engaged_kappa, engaged_l : None or 5 floats
        The gains of V, h, gamma, alpha, Q once engaged (both with ``engage_after_s``); a channel with l = 0 in
        ``gains`` keeps l = 0.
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
    barrier_cap: float | None = None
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
    sign_search_accel_s: tuple[float, float, float, float] | None = None
    sign_search_rate_per_s: tuple[float, float, float, float] | None = None
    sign_search_hold_s: tuple[float, float, float, float] | None = None
    sign_search_stop_s: float | None = None
    elevator_probe: tuple[float, float, float] | None = None
    command_margin: tuple[float, float, float] | None = None
    anti_windup_s: float | None = None
    feedforward: bool = False
    lag_compensation: bool = False
    observer_bandwidth: float | None = None
    observer_order: int = 2
    observer_input: str = "gamma"
    governor_band: float | None = None
    governor_rate_per_s: float = 0.1
    governor_mode: str | None = None
    governor_clip_deg: float | None = None
    engage_after_s: float | None = None
    engaged_kappa: tuple[float, float, float, float, float] | None = None
    engaged_l: tuple[float, float, float, float, float] | None = None
    omega_max: float = 25.0
    nominal_signs: str | tuple[int, int, int, int] = "auto"
    gains: Gains = field(default_factory=Gains)
    fuzzy: FuzzyConfig = field(default_factory=FuzzyConfig)

    def __post_init__(self) -> None:
        _store(self, v.check_attributes(self, "controller", CONTROLLER_FIELDS))
        if self.sign_search and self.nussbaum != "proposed":
            raise InputError("controller.sign_search = true needs nussbaum = 'proposed' (its flip omega -> -omega "
                             "reverses an odd N_i; the conventional w^2 cos w is even)")  # fmt: skip
        if self.sign_search_accel_s is not None and not self.sign_search:
            raise InputError("controller.sign_search_accel_s is the sign search's growth test: it needs "
                             "sign_search = true (or leave it out)")  # fmt: skip
        if self.sign_search_rate_per_s is not None and not self.sign_search:
            raise InputError("controller.sign_search_rate_per_s is a rate of the sign search's growth test: it needs "
                             "sign_search = true (or leave it out)")  # fmt: skip
        if self.sign_search_hold_s is not None and not self.sign_search:
            raise InputError("controller.sign_search_hold_s is a wait of the sign search: it needs sign_search = true "
                             "(or leave it out)")  # fmt: skip
        if self.sign_search_stop_s is not None and not self.sign_search:
            raise InputError("controller.sign_search_stop_s is a wait of the sign search: it needs sign_search = true "
                             "(or leave it out)")  # fmt: skip
        if self.sign_search_rate_per_s is not None:
            periods = self.sign_search_accel_s or (0.0,) * 4
            off = [i for i, (lam, T) in enumerate(zip(self.sign_search_rate_per_s, periods, strict=True))
                   if lam > 0.0 and T <= 0.0]  # fmt: skip
            if off:
                raise InputError(f"controller.sign_search_rate_per_s[{off[0]}] > 0 is a rate of the growth test: it "
                                 f"needs sign_search_accel_s[{off[0]}] > 0 (accepted: 0 on a channel without the test)")  # fmt: skip
        if self.elevator_probe is not None:
            amplitude, length, _ = self.elevator_probe
            if amplitude <= 0.0 or length <= 0.0:
                raise InputError(f"controller.elevator_probe = {list(self.elevator_probe)}: accepted an amplitude in "
                                 "(0, 10] deg, a length in (0, 10] s and a lag in [0, 10] s")  # fmt: skip
            if self.nussbaum != "proposed" or not self.integral or self.gains.Q.l <= 0.0:
                raise InputError("controller.elevator_probe sets the elevator's direction by a flip omega_4 -> -omega_4 "
                                 "with the pitch integral re-anchored: it needs nussbaum = 'proposed', integral = true "
                                 "and gains.Q.l > 0")  # fmt: skip
        if self.lag_compensation and not self.feedforward:
            raise InputError("controller.lag_compensation = true leads the reference's rate h_r' of the feed-forward: "
                             "it needs feedforward = true (or leave it out)")  # fmt: skip
        if self.anti_windup_s is not None and (self.command_margin is None or not self.integral):
            raise InputError("controller.anti_windup_s unwinds the integral behind a clipped command: it needs "
                             "command_margin (the command limit) and integral = true (or leave it out)")  # fmt: skip
        if self.governor_clip_deg is not None and self.command_margin is None:
            raise InputError("controller.governor_clip_deg slows the reference while alpha's command is clipped: it "
                             "needs command_margin (the command limit) (or leave it out)")  # fmt: skip
        engage = (self.engage_after_s, self.engaged_kappa, self.engaged_l)
        if any(e is not None for e in engage) and any(e is None for e in engage):
            raise InputError("controller.engage_after_s, engaged_kappa and engaged_l are one option: give all three "
                             "(or leave all out)")  # fmt: skip
        if self.engaged_l is not None:
            held = [ch for ch, le in zip(CHANNELS, self.engaged_l, strict=True) if le > 0.0 and self.gains[ch].l <= 0.0]
            if held:
                raise InputError(f"controller.engaged_l[{held[0]}] > 0 needs gains.{held[0]}.l > 0 (the integral is "
                                 "rescaled as its gain moves; accepted: 0 where gains.l is 0)")  # fmt: skip
        if any(abs(w) >= self.omega_max for w in self.omega0):
            raise InputError(f"controller.omega0 = {list(self.omega0)}: each |omega_i(0)| must be below omega_max")
        if not isinstance(self.gains, Gains):
            raise InputError("controller.gains: expected a Gains table")
        if not isinstance(self.fuzzy, FuzzyConfig):
            raise InputError("controller.fuzzy: expected a FuzzyConfig table")

    # ---- convenience ---------------------------------------------------------------------------------
    def with_gains(self, **channels: Mapping[str, float] | ChannelGains) -> ControllerConfig:
        """A copy with some gains changed, per channel: ``with_gains(Q={"kappa": 10.0})``.

        Parameters
        ----------
        **channels : mapping or ChannelGains
            Per channel (``V``, ``h``, ``gamma``, ``alpha``, ``Q``), the gains to change (``{"kappa": 10.0,
            "l": 200.0}``; the others keep their values), in the internal units of D5.

        Returns
        -------
        ControllerConfig
            The validated copy.
        """
        return replace(self, gains=self.gains.changed(**channels))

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

    def value(self, key: str) -> Any:
        """The value of a configuration key as a plan writes it.

        Parameters
        ----------
        key : str
            An option (``"start"``), a gain (``"gains.Q.kappa"``) or a fuzzy setting (``"fuzzy.rules"``).

        Returns
        -------
        Any
            The value as the configuration holds it (tuples for the per-channel options, None for an option
            that is off).

        Raises
        ------
        InputError
            ``key`` names no field of the configuration.
        """
        node: Any = asdict(self)
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise InputError(f"{key!r} is not a key of a controller configuration")
            node = node[part]
        return node

    # ---- TOML ------------------------------------------------------------------------------------
    def to_mapping(self) -> dict[str, Any]:
        """TOML-ready mapping (round-trips through :meth:`from_mapping`).

        Returns
        -------
        dict
            Every top-level field (tuples as lists), ``gains`` (one table per channel) and ``fuzzy``.
        """
        out: dict[str, Any] = {}
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name in ("gains", "fuzzy"):
                out[f.name] = asdict(val)
            elif val is None:
                continue  # an option that is off (nussbaum_magnitude, sign_search_accel_s, ...): TOML has no null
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
            Top-level options and optional tables ``gains`` (``{"Q": {"kappa": 50.0}, ...}``) and ``fuzzy`` (see
            the module docstring).
        where : str
            Name of the mapping in error messages.

        Returns
        -------
        ControllerConfig

        Raises
        ------
        InputError
            Unknown fields, gains in the flat spelling of before (``kappa_Q``), or invalid values (the message
            names the field).
        """
        t = dict(v.table(where, table))
        v.no_unknown(where, t, (*v.keys(CONTROLLER_FIELDS), "gains", "fuzzy"))
        gains = _gains_from_mapping(f"{where}.gains", t.pop("gains", {}))
        fuzzy_t = dict(v.table(f"{where}.fuzzy", t.pop("fuzzy", {})))
        v.no_unknown(f"{where}.fuzzy", fuzzy_t, v.keys(FUZZY_FIELDS))
        return cls(gains=gains, fuzzy=FuzzyConfig(**fuzzy_t), **t)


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
