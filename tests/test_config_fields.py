"""Every field of a controller configuration acts, and a per-channel field acts on its own channel only.

A mis-packed parameter (two channels' gains exchanged on their way to the compiled law) passes any
test whose presets use equal gains per channel. Here each field is perturbed alone:

- in a short closed-loop flight, the recorded output must change (metadata fields must not change it);
- for a per-channel field, in one evaluation of the closed loop at a generic state (every error,
  estimate and filter offset nonzero), the field's own output must change and no output of another
  channel upstream of it in the cascade (or of the other channel: V against h-gamma-alpha-Q) may change.

Every field of :class:`ControllerConfig`, :class:`Gains` and :class:`FuzzyConfig` must have a rule below:
a new field without one fails :func:`test_every_field_has_a_perturbation`.

The last section checks the gains as a file gives them: grouped by channel (``[gains.Q] kappa = 50.0``), each
out-of-range value refused by the command line in one line naming ``gains.<channel>.<gain>`` and its range, the
flat spelling of before (``kappa_Q``) refused naming the new one, and the TOML round trip.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields, replace

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hfvlab.campaigns.plan import CampaignPlan
from hfvlab.cli import main
from hfvlab.control.config import (
    CHANNELS,
    CONTROLLER_FIELDS,
    FILTERED,
    FLAT_GAINS,
    FUZZY_FIELDS,
    GAIN_FIELDS,
    ChannelGains,
    ControllerConfig,
    FilteredChannelGains,
    FuzzyConfig,
    Gains,
    Option,
)
from hfvlab.control.family import PARAMS, SEARCH_MEMORY
from hfvlab.control.presets import preset
from hfvlab.control.resolved import pack_parameters
from hfvlab.errors import InputError
from hfvlab.scenarios import scenario
from hfvlab.sim.closed_loop import ReadableClosedLoop
from hfvlab.sim.setup import build
from hfvlab.sim.simulate import run

# ---- the cascade: what each channel's laws write in one evaluation ------------------------------------------
U_D = {"V": "phi_d", "h": "gamma_cmd", "gamma": "alpha_d", "alpha": "Q_d", "Q": "delta_d"}
OUTPUTS = {
    "V": {"sig": ["phi_d", "Phi_cmd"], "dot": ["omega1", "Psi_V", "W_V[0]"]},
    "h": {"sig": ["gamma_cmd"], "dot": ["Psi_h", "W_h[0]"]},
    "gamma": {"sig": ["gamma_c_dot", "alpha_d", "alpha_cmd"], "dot": ["gamma_c", "Ups_gamma", "omega2", "Psi_gamma",
                                                                       "W_gamma[0]"]},
    "alpha": {"sig": ["alpha_c_dot", "Q_d", "Q_cmd"], "dot": ["alpha_c", "Ups_alpha", "omega3", "Psi_alpha",
                                                               "W_alpha[0]"]},
    "Q": {"sig": ["Q_c_dot", "delta_d", "de_cmd"], "dot": ["Q_c", "Ups_Q", "omega4", "Psi_Q", "W_Q[0]"]},
}  # fmt: skip
ALTITUDE = ("h", "gamma", "alpha", "Q")
NUSSBAUM_CHANNEL = ("V", "gamma", "alpha", "Q")  # N_1..N_4


def upstream(ch: str) -> list[str]:
    """Channels whose outputs a field of ``ch`` must not change: the other branch and the earlier altitude steps."""
    if ch == "V":
        return list(ALTITUDE)
    return ["V", *ALTITUDE[: ALTITUDE.index(ch)]]


# ---- one rule per field: (base configuration, perturbed configuration, kind, channel, direct output) -----------
def _base() -> ControllerConfig:
    return preset("pca-repro-v1")  # defined in code, so the rules below do not move with a searched preset


def _gain(ch: str, name: str, factor: float = 1.7):
    def make():
        base = _base()
        return base, base.with_gains(**{ch: {name: base.value(f"gains.{ch}.{name}") * factor}})

    return make


def _option(base_changes: dict, changes: dict):
    def make():
        base = _base().with_options(**base_changes)
        return base, base.with_options(**changes)

    return make


def _element(name: str, i: int, delta: float, base_changes: dict | None = None):
    def make():
        base = _base().with_options(**(base_changes or {}))
        vals = list(getattr(base, name))
        vals[i] = vals[i] + delta if name != "nominal_signs" else -vals[i]
        return base, base.with_options(**{name: tuple(vals)})

    return make


NEVER = (1e3, 1e3, 1e3, 1e3)  # thresholds no error reaches
TINY = (1e-4, 1e-4, 1e-4, 1e-4)  # thresholds every error passes within the 0.6 s flight


def _search(name: str, i: int, value: float, **base_changes):
    """The sign search on, every channel flipping (``TINY``), then element ``i`` of ``name`` set to ``value``."""

    def make():
        base = _base().with_options(sign_search=True, sign_search_threshold=TINY, **base_changes)
        vals = list(getattr(base, name))
        vals[i] = value
        return base, base.with_options(**{name: tuple(vals)})

    return make


def _search_only(i: int):
    """The sign search on, no channel flipping (``NEVER``), then channel ``i``'s threshold made ``TINY``."""

    def make():
        base = _base().with_options(sign_search=True, sign_search_threshold=NEVER)
        vals = list(NEVER)
        vals[i] = TINY[i]
        return base, base.with_options(sign_search_threshold=tuple(vals))

    return make


def _growth_test(i: int):
    """Channel ``i`` flipping at the first step (``TINY``), then its growth test on: a fresh test has no samples
    yet, so the jump no longer happens."""

    def make():
        vals = list(NEVER)
        vals[i] = TINY[i]
        base = _base().with_options(sign_search=True, sign_search_threshold=tuple(vals), sign_search_accel_s=(0.0,) * 4)
        period = [0.0] * 4
        period[i] = 0.01
        return base, base.with_options(sign_search_accel_s=tuple(period))

    return make


def _growth_rate(i: int):
    """Channel ``i`` flipping (``TINY``) under its growth test (10 ms) with a least rate of 0 (any growth ever faster),
    then with 1 1/s."""

    def make():
        vals = list(NEVER)
        vals[i] = TINY[i]
        period = [0.0] * 4
        period[i] = 0.01
        base = _base().with_options(sign_search=True, sign_search_threshold=tuple(vals),
                                    sign_search_accel_s=tuple(period), sign_search_rate_per_s=(0.0,) * 4)  # fmt: skip
        rate = [0.0] * 4
        rate[i] = 1.0
        return base, base.with_options(sign_search_rate_per_s=tuple(rate))

    return make


def _hold(i: int):
    """Every channel flipping at every step (``TINY``, no dwell) without the hold, then channel ``i`` holding 1 s
    after another channel's flip."""

    def make():
        base = _base().with_options(sign_search=True, sign_search_threshold=TINY, sign_search_dwell_s=(0.0,) * 4,
                                    sign_search_hold_s=(0.0,) * 4)  # fmt: skip
        hold = [0.0] * 4
        hold[i] = 1.0
        return base, base.with_options(sign_search_hold_s=tuple(hold))

    return make


def _fuzzy(**changes):
    def make():
        base = _base()
        return base, base.with_options(fuzzy=replace(base.fuzzy, **changes))

    return make


RULES: dict[str, tuple] = {
    # field: (make, per-channel [(channel, kind, direct output)] or None)
    "name": (_option({}, {"name": "renamed"}), "metadata"),
    "description": (_option({}, {"description": "another text"}), "metadata"),
    "nussbaum": (_option({}, {"nussbaum": "conventional"}), None),
    "barrier": (_option({}, {"barrier": "none"}), None),
    "barrier_cap": (_option({}, {"barrier_cap": 4.0}), None),  # beta >= 4 inside the box: a cap of 4 binds everywhere
    "integral": (_option({}, {"integral": False}), None),
    "leakage": (_option({}, {"leakage": "constant"}), None),
    "leakage_a": (_option({}, {"leakage_a": 0.3}), None),
    "leakage_c": (_option({}, {"leakage_c": 2.0}), None),
    "leakage_constant": (_option({"leakage": "constant"}, {"leakage_constant": 0.2}), None),
    # sigma(t) = 1/(0.1 + t^2) stays above 2 over the 0.6 s flight: a floor of 3 binds
    "leakage_floor": (_option({"leakage": "integrable_floor", "leakage_floor": 0.05}, {"leakage_floor": 3.0}), None),
    "start": (_option({}, {"start": "as_printed"}), None),
    "omega_max": (_option({}, {"omega_max": 0.051}), None),  # just above omega(0): the run now overflows
    "nussbaum_order": (_option({}, {"nussbaum_order": (2, 1, 3, 4)}), None),
    "sign_search": (_option({"sign_search_threshold": TINY}, {"sign_search": True}), None),
    # the tracking mechanisms (beyond the paper): h_r' and h_r'' are nonzero from the first step of the climb
    "feedforward": (_option({}, {"feedforward": True}), None),
    "lag_compensation": (_option({"feedforward": True}, {"lag_compensation": True}), None),
    "observer_bandwidth": (_option({}, {"observer_bandwidth": 2.0}), None),
    "observer_order": (_option({"observer_bandwidth": 2.0}, {"observer_order": 1}), None),
    "observer_input": (_option({"observer_bandwidth": 2.0}, {"observer_input": "gamma_cmd"}), None),
    # alpha(0) is 0.22 box widths below its upper bound: a band of 0.3 slows the reference from the start
    "governor_band": (_option({}, {"governor_band": 0.3}), None),
    "governor_rate_per_s": (_option({"governor_band": 0.3}, {"governor_rate_per_s": 2.0}), None),
    "governor_mode": (_option({"governor_band": 0.3}, {"governor_mode": "toward"}), None),  # h_g follows V gamma
    # alpha's command held near the middle of its box, below what the climb asks: the climbing reference slowed
    "governor_clip_deg": (_option({"command_margin": (0.0, 0.49, 0.0)}, {"governor_clip_deg": 0.01}), None),
    "fuzzy.rules": (_fuzzy(rules=5), None),
    "fuzzy.width": (_fuzzy(width=0.6), None),
    "fuzzy.layout": (_fuzzy(layout="diagonal"), None),
    "fuzzy.rate_scale_s": (_fuzzy(rate_scale_s=2.0), None),
}
for _i, _ch in enumerate(NUSSBAUM_CHANNEL):
    RULES[f"omega0[{_i}]"] = (_element("omega0", _i, 0.01), [(_ch, "initial", f"omega{_i + 1}")])
    RULES[f"nussbaum_gain[{_i}]"] = (_element("nussbaum_gain", _i, 0.5), [(_ch, "only", f"omega{_i + 1}")])
    RULES[f"nussbaum_magnitude[{_i}]"] = (_element("nussbaum_magnitude", _i, 0.3, {"nussbaum_magnitude": (0.2, 0.4, 0.8, 1.3)}),
                                          [(_ch, "sig", f"N{_i + 1}")])  # fmt: skip
    # the supervisory sign search: the jump after a step moves channel i's own states only
    RULES[f"sign_search_threshold[{_i}]"] = (_search_only(_i), [(_ch, "jump", f"omega{_i + 1}")])
    RULES[f"sign_search_growth_s[{_i}]"] = (_search("sign_search_growth_s", _i, 1e-3), None)  # thresholds x 600
    RULES[f"sign_search_dwell_s[{_i}]"] = (_search("sign_search_dwell_s", _i, 0.0), None)  # flips at every step
    RULES[f"sign_search_accel_s[{_i}]"] = (_growth_test(_i), [(_ch, "jump", f"omega{_i + 1}")])
    # the rate acts on the growth test's samples: a jump after three of an error growing ever faster, but slowly
    RULES[f"sign_search_rate_per_s[{_i}]"] = (_growth_rate(_i), [(_ch, "samples", f"omega{_i + 1}")])
    # the hold: channel i waits after another channel's flip (planted 10 ms before), the others flip as before
    RULES[f"sign_search_hold_s[{_i}]"] = (_hold(_i), [(_ch, "hold", f"omega{_i + 1}")])
    RULES[f"nominal_signs[{_i}]"] = (_element("nominal_signs", _i, 0.0, {"nussbaum": "none", "nominal_signs": (1, 1, 1, -1)}),
                                     [(_ch, "sig", f"N{_i + 1}")])  # fmt: skip
# the elevator probe: its amplitude, its length and its largest lag each move the doublet or the decision (at 0.245 s)
for _j, _delta in enumerate((1.0, 0.05, -0.06)):
    RULES[f"elevator_probe[{_j}]"] = (_element("elevator_probe", _j, _delta, {"elevator_probe": (2.0, 0.1, 0.12)}), None)
for _j, (_ch, _cmd) in enumerate((("h", "gamma_cmd"), ("gamma", "alpha_cmd"), ("alpha", "Q_cmd"))):
    # the command limit: one virtual command held near the middle of its box, by the channel that makes it
    RULES[f"command_margin[{_j}]"] = (_element("command_margin", _j, 0.49, {"command_margin": (0.0, 0.0, 0.0)}),
                                      [(_ch, "sig", _cmd)])  # fmt: skip


def _stop_guard():
    """The elevator's search flipping at every step with kappa_Q x 10 (its command beyond the 20 deg stops by
    0.6 s), allowed on the stop (a window no flight outlasts), then not at all there."""

    def make():
        base = _base()
        base = base.with_gains(Q={"kappa": 10.0 * base.gains.Q.kappa}).with_options(
            sign_search=True, sign_search_threshold=TINY, sign_search_dwell_s=(0.0,) * 4, sign_search_stop_s=1e3)
        return base, base.with_options(sign_search_stop_s=0.0)

    return make


RULES["sign_search_stop_s"] = (_stop_guard(), None)
# the anti-windup: alpha's command held near the middle of its box from the start, its integral unwound faster
RULES["anti_windup_s"] = (_option({"command_margin": (0.0, 0.49, 0.0), "anti_windup_s": 5.0}, {"anti_windup_s": 0.5}),
                          None)  # fmt: skip


def _engaged(T: float = 0.1, factor: float = 1.0) -> dict:
    """The engaged gains on from T (before any flip), at ``factor`` times ``gains``: factor 1 changes nothing."""
    g = _base().gains
    return {"engage_after_s": T, "engaged_kappa": tuple(factor * g[ch].kappa for ch in CHANNELS),
            "engaged_l": tuple(factor * g[ch].l for ch in CHANNELS)}  # fmt: skip


# engaged from 0.2 s (fully at 0.4 s) at 1.5 x the gains, then from 0.1 s: the 0.6 s flight changes
RULES["engage_after_s"] = (_option(_engaged(0.2, 1.5), {"engage_after_s": 0.1}), None)
for _k, _ch in enumerate(CHANNELS):
    # engaged at 0.1 s at the gains themselves, then one channel's engaged gain moved: that channel's u_d alone
    RULES[f"engaged_kappa[{_k}]"] = (_element("engaged_kappa", _k, 0.7 * _base().gains[_ch].kappa, _engaged()),
                                     [(_ch, "sig", U_D[_ch])])  # fmt: skip
    RULES[f"engaged_l[{_k}]"] = (_element("engaged_l", _k, 0.7 * _base().gains[_ch].l, _engaged()),
                                 [(_ch, "sig", U_D[_ch])])  # fmt: skip
for _ch in CHANNELS:
    RULES[f"gains.{_ch}.kappa"] = (_gain(_ch, "kappa"), [(_ch, "sig", U_D[_ch])])
    RULES[f"gains.{_ch}.l"] = (_gain(_ch, "l"), [(_ch, "sig", U_D[_ch])])
    RULES[f"gains.{_ch}.Gamma"] = (_gain(_ch, "Gamma"), [(_ch, "dot", f"W_{_ch}[0]")])
    RULES[f"gains.{_ch}.rho"] = (_gain(_ch, "rho"), [(_ch, "dot", f"Psi_{_ch}")])
for _z in FILTERED:
    RULES[f"gains.{_z}.upsilon"] = (_gain(_z, "upsilon"), [(_z, "dot", f"Ups_{_z}")])
    RULES[f"gains.{_z}.tau"] = (_gain(_z, "tau"), [(_z, "sig", f"{_z}_c_dot")])


def _all_fields() -> list[str]:
    out = []
    for f in fields(ControllerConfig):
        if f.name == "gains":
            out += [f"gains.{ch}.{g.name}" for ch in CHANNELS for g in fields(Gains()[ch])]
        elif f.name == "fuzzy":
            out += [f"fuzzy.{g.name}" for g in fields(FuzzyConfig)]
        elif f.name in (
            "omega0",
            "nussbaum_gain",
            "nussbaum_magnitude",
            "nominal_signs",
            "sign_search_threshold",
            "sign_search_growth_s",
            "sign_search_dwell_s",
            "sign_search_accel_s",
            "sign_search_rate_per_s",
            "sign_search_hold_s",
        ):
            out += [f"{f.name}[{i}]" for i in range(4)]
        elif f.name in ("command_margin", "elevator_probe"):
            out += [f"{f.name}[{j}]" for j in range(3)]
        elif f.name in ("engaged_kappa", "engaged_l"):
            out += [f"{f.name}[{k}]" for k in range(5)]
        else:
            out.append(f.name)
    return out


def test_every_field_has_a_perturbation():
    assert sorted(_all_fields()) == sorted(RULES)


# ---- an option is declared once: its row is its check, its block of the law's parameters and its packing -----
OPTIONS = {f.key: f for f in CONTROLLER_FIELDS if isinstance(f, Option)} | {
    f"fuzzy.{f.key}": f for f in FUZZY_FIELDS if isinstance(f, Option)}  # fmt: skip
OPTION_RULES = sorted(k for k in RULES if k.split("[")[0] in OPTIONS)


def test_the_law_reads_the_options_from_their_rows():
    # every block of the law's parameters is a gain of a channel, a value resolved against the scenario, or the
    # block of an option row: an option given a hand-written block beside its row fails here
    gains = {"kappa", "l", "Gamma", "rho", "upsilon", "tau"}
    resolved = {"nussbaum_scale", "signs", "lo", "hi", "de_stop", "fz_center", "fz_inv_half"}
    rows = {b.name: b.size for opt in OPTIONS.values() for b in opt.blocks()}
    assert len(rows) >= 28
    assert {b.name for b in PARAMS.blocks} == gains | resolved | set(rows)
    assert all(PARAMS.block(name).size == size for name, size in rows.items())


@pytest.mark.parametrize("field", OPTION_RULES)
def test_an_option_changes_its_own_block_of_the_parameters_only(field):
    make, _ = RULES[field]
    base, changed = make()
    key = field.split("[")[0]
    opt = OPTIONS[key]
    own = np.zeros(PARAMS.size, dtype=bool)
    for block in opt.blocks():
        own[PARAMS.offset(block.name) : PARAMS.offset(block.name) + block.size] = True
    a = pack_parameters(build("paper-repro-v1", base).resolved)
    b = pack_parameters(build("paper-repro-v1", changed).resolved)
    moved = a != b
    assert moved.any(), f"{field}: the packed parameters did not change"
    assert not (moved & ~own).any(), f"{field}: changed {np.flatnonzero(moved & ~own)} outside its block"


# ---- the closed-loop output changes -------------------------------------------------------------------------
_SC = scenario("paper-repro-v1").with_simulation(horizon_s=0.6, record_every=5)


def _flight(cfg: ControllerConfig):
    return run(build(_SC, cfg))


# the growth test's rate acts on samples a 0.6 s flight may not give every channel (V's error only shrinks there):
# test_a_per_channel_field_acts_on_its_own_channel_only checks it on planted samples
FLIGHT_RULES = sorted(k for k, (_, kind) in RULES.items() if not (isinstance(kind, list) and kind[0][1] == "samples"))


@pytest.mark.parametrize("field", FLIGHT_RULES)
def test_each_field_changes_the_flight(field):
    make, kind = RULES[field]
    base, changed = make()
    a, b = _flight(base), _flight(changed)
    n = min(a.t.size, b.t.size)
    same = a.status == b.status and a.t.size == b.t.size and np.array_equal(a.states[:n], b.states[:n])
    if kind == "metadata":
        assert same and b.meta["controller_name"] == changed.name
    else:
        assert not same, f"{field}: the flight did not change"


# ---- a per-channel field acts on its own channel -----------------------------------------------------------
def _generic_state(cl, seed=7):
    """A state inside the box with every error, estimate, integral and filter offset nonzero."""
    rng = np.random.default_rng(seed)
    L = cl.layout
    x = cl.x0.copy()
    x[L.slice("plant.V")] += 3.0
    x[L.slice("plant.h")] -= 20.0
    x[L.slice("plant.gamma")] += 0.0005
    x[L.slice("plant.Q")] += 0.002
    x[L.ref_V][1] = 2.0
    x[L.ref_h][1] = 5.0
    for group, lo, hi in (("ctrl.omega", 0.03, 0.3), ("ctrl.Psi", 0.01, 0.1), ("ctrl.Ups", 0.01, 0.1),
                          ("ctrl.W", -0.05, 0.05)):  # fmt: skip
        sl = L.slice(group)
        x[sl] = rng.uniform(lo, hi, sl.stop - sl.start)
    sl = L.slice("ctrl.integral")
    x[sl] = rng.uniform(-1.0, 1.0, 5) * np.array([1.0, 10.0, 1e-3, 1e-3, 1e-3])
    filt = L.slice("ctrl.filt")
    x[filt] = x[[L.names.index(n) for n in ("gamma", "alpha", "Q")]] + np.array([2e-4, -3e-4, 1e-3])
    return x


def _evaluate(cfg: ControllerConfig, x: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
    cl = build("paper-repro-v1", cfg)
    xdot, sig = ReadableClosedLoop(cl).signals(1.0, x)
    return sig, dict(zip(cl.layout.names, xdot.tolist(), strict=True))


def _values(sig, dot, ch):
    return [sig[n] for n in OUTPUTS[ch]["sig"]] + [dot[n] for n in OUTPUTS[ch]["dot"]]


PER_CHANNEL = sorted(k for k, (_, kind) in RULES.items() if isinstance(kind, list))


@pytest.mark.parametrize("field", PER_CHANNEL)
def test_a_per_channel_field_acts_on_its_own_channel_only(field):
    make, [(ch, kind, direct)] = RULES[field]
    base, changed = make()
    cl = build("paper-repro-v1", base)
    if kind == "initial":  # omega_i(0): only that channel's initial states differ
        other = build("paper-repro-v1", changed)
        moved = {n for n, a, b in zip(cl.layout.names, cl.x0, other.x0, strict=True) if a != b}
        assert direct in moved and moved <= {direct} | _own_integral(ch), moved
        return
    x = _generic_state(cl)
    if kind == "samples":  # the growth test holds three samples of an error growing ever faster at e'/e = 0.02 1/s
        moved = []
        for cfg in (base, changed):
            c = build("paper-repro-v1", cfg)
            i = int(direct[-1]) - 1
            c.model.mem[i, :SEARCH_MEMORY] = [0.995, 1.0, 0.985, 0.9998, 0.975, 0.9997, 3.0]  # newest first; 1.0 - 0.995 < 10 ms
            y = x.copy()
            c.jumps(1.0, y, c.model)
            moved.append({n for n, a, b in zip(c.layout.names, x, y, strict=True) if a != b})
        jumped, untouched = moved  # rate 0: the channel flips; 1 1/s: it does not
        assert not untouched and direct in jumped and jumped <= _own_states(ch, cl.layout.names), jumped
        return
    if kind == "hold":  # another channel flipped 10 ms ago: the hold stops channel ch's flip and nothing else
        i = int(direct[-1]) - 1
        j = (i + 1) % 4
        names = cl.layout.names
        x[names.index(f"flips{j + 1}")], x[names.index(f"flip_time{j + 1}")] = 1.0, 0.99
        after = []
        for cfg in (base, changed):
            c = build("paper-repro-v1", cfg)
            y = x.copy()
            c.jumps(1.0, y, c.model)
            after.append(y)
        differ = {n for n, a, b in zip(names, *after, strict=True) if a != b}
        assert direct in differ and differ <= _own_states(ch, names), differ
        assert all(after[1][names.index(n)] == x[names.index(n)] for n in _own_states(ch, names))  # held: untouched
        return
    if kind == "jump":  # a discrete event after a step: only channel ch's own states move
        moved = set()
        for cfg in (base, changed):
            c = build("paper-repro-v1", cfg)
            y = x.copy()
            c.jumps(1.0, y, c.model)
            moved.add(frozenset(n for n, a, b in zip(c.layout.names, x, y, strict=True) if a != b))
        untouched, jumped = sorted(moved, key=len)
        assert not untouched and direct in jumped and jumped <= _own_states(ch, cl.layout.names), jumped
        return
    sig0, dot0 = _evaluate(base, x)
    sig1, dot1 = _evaluate(changed, x)
    value0 = sig0[direct] if kind == "sig" else dot0[direct]
    value1 = sig1[direct] if kind == "sig" else dot1[direct]
    assert value1 != value0, f"{field} does not act on {direct}"
    for other in upstream(ch):
        assert _values(sig0, dot0, other) == _values(sig1, dot1, other), f"{field} acts on channel {other}"
    if kind == "only":  # a Nussbaum adaptation gain changes its omega_i' and nothing else in the evaluation
        changed_dot = {n for n in dot0 if dot0[n] != dot1[n]}
        changed_sig = {n for n in sig0 if not (sig0[n] == sig1[n] or (np.isnan(sig0[n]) and np.isnan(sig1[n])))}
        assert changed_dot == {direct} and not changed_sig, (changed_dot, changed_sig)


def _own_states(ch: str, names) -> set[str]:
    """What a flip of channel ch may move: its omega, flip count and time; a virtual channel its weights and integral."""
    i = NUSSBAUM_CHANNEL.index(ch) + 1
    own = {f"omega{i}", f"flips{i}", f"flip_time{i}"}
    if ch in ("gamma", "alpha"):
        own |= {f"int_{ch}"} | {n for n in names if n.startswith(f"W_{ch}[")}
    return own


def _own_integral(ch: str) -> set[str]:
    """The integral a bumpless start sets from N_i(omega_i(0)): N_2 sets int_gamma, N_3 sets int_alpha."""
    return {"gamma": {"int_gamma"}, "alpha": {"int_alpha"}}.get(ch, set())


# ---- the gains, grouped by channel, as a file gives them ---------------------------------------------------------
# The accepted range of each gain as the messages print it, units in ft, s, rad (docs/controllers.md, "Units").
ACCEPTED = {
    ("V", "kappa"): "[0, inf) s/ft", ("V", "l"): "[0, inf) 1/ft",
    ("h", "kappa"): "[0, inf) 1/s", ("h", "l"): "[0, inf) 1/s^2",
    ("gamma", "kappa"): "[0, inf)", ("gamma", "l"): "[0, inf) 1/s",
    ("alpha", "kappa"): "[0, inf) 1/s", ("alpha", "l"): "[0, inf) 1/s^2",
    ("Q", "kappa"): "[0, inf) s", ("Q", "l"): "[0, inf)",
    **{(ch, g): "[0, inf)" for ch in CHANNELS for g in ("Gamma", "rho")},
    **{(z, "upsilon"): "[0, inf)" for z in FILTERED},
    **{(z, "tau"): "(0, inf) s" for z in FILTERED},
}  # fmt: skip
GAINS = sorted(ACCEPTED)
_SMALLEST_NEGATIVE = -math.ulp(0.0)


def test_the_default_gains_are_section_v():
    """D16: kappa V, h, gamma, alpha, Q = 2.5, 1.5, 2, 2, 50; l = 3, 2, 2, 2, 2; Gamma = 5; rho = upsilon = tau = 0.5."""
    g = Gains()
    assert [g[ch].kappa for ch in CHANNELS] == [2.5, 1.5, 2.0, 2.0, 50.0]
    assert [g[ch].l for ch in CHANNELS] == [3.0, 2.0, 2.0, 2.0, 2.0]
    assert [g[ch].Gamma for ch in CHANNELS] == [5.0] * 5 and [g[ch].rho for ch in CHANNELS] == [0.5] * 5
    assert [g[z].upsilon for z in FILTERED] == [0.5] * 3 and [g[z].tau for z in FILTERED] == [0.5] * 3
    assert type(g.V) is ChannelGains and type(g.h) is ChannelGains
    assert all(type(g[z]) is FilteredChannelGains for z in FILTERED)
    assert g.Q is g["Q"] and Gains() == preset("pca").gains
    with pytest.raises(KeyError, match="channels: V, h, gamma, alpha, Q"):
        g["q"]


def test_every_gain_has_its_declared_range():
    assert sorted((ch, f.key) for ch in CHANNELS for f in GAIN_FIELDS[ch]) == GAINS
    assert {ch: [f.name for f in fields(Gains()[ch])] for ch in CHANNELS} == {
        ch: [f.key for f in GAIN_FIELDS[ch]] for ch in CHANNELS
    }
    assert [f.key for f in CONTROLLER_FIELDS] == [f.name for f in fields(ControllerConfig)][:-2]  # gains, fuzzy apart
    assert [f.key for f in FUZZY_FIELDS] == [f.name for f in fields(FuzzyConfig)]


def _cli(tmp_path_factory, capsys, text: str) -> tuple[int, str]:
    """``hfvlab simulate paper-v1 --controller FILE`` on a controller file holding ``text``."""
    folder = tmp_path_factory.mktemp("c")
    (folder / "c.toml").write_text(text)
    rc = main(["simulate", "paper-v1", "--controller", str(folder / "c.toml"), "--horizon", "0.05",
               "--out", str(folder / "out")])  # fmt: skip
    return rc, capsys.readouterr().err


@pytest.mark.parametrize(("ch", "gain"), GAINS)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=st.floats(max_value=_SMALLEST_NEGATIVE, allow_nan=False, allow_infinity=False) | st.just(0.0))
def test_a_gain_out_of_range_in_a_file_is_one_line_naming_it(tmp_path_factory, capsys, ch, gain, value):
    """Every gain of every channel: a negative value (and 0 for tau) exits with status 2 and one line."""
    rc, err = _cli(tmp_path_factory, capsys, tomli_w.dumps({"gains": {ch: {gain: value}}}))
    if value == 0.0 and gain != "tau":  # 0 is a valid gain (it switches the term off)
        assert rc == 0, err
        return
    assert rc == 2
    assert err == f"hfvlab: error: gains.{ch}.{gain} = {value!r} is out of range: accepted {ACCEPTED[ch, gain]}\n"


@pytest.mark.parametrize("flat", sorted(FLAT_GAINS))
def test_the_flat_spelling_of_before_is_refused_naming_the_new_one(tmp_path_factory, capsys, flat):
    ch, gain = FLAT_GAINS[flat]
    rc, err = _cli(tmp_path_factory, capsys, f"[gains]\n{flat} = 1.25\n")
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith(f"hfvlab: error: c.toml.gains.{flat}: gains are grouped by channel")
    assert f"write [gains.{ch}] {gain} = 1.25" in err and f'"gains.{ch}.{gain}"' in err
    with pytest.raises(InputError, match=rf"plan\.controllers\[0\]\.gains\.{flat}: gains are grouped by channel"):
        CampaignPlan.from_mapping({"controllers": [{"name": "x", f"gains.{flat}": 1.25}]})


def test_a_campaign_folder_recorded_with_flat_gains_still_reads():
    """``campaign report`` and ``replay`` rebuild a plan from its folder's plan.json, written by hfvlab itself."""
    plan = CampaignPlan.from_mapping({"controllers": ["pca-repro", "ccb"], "samples": 1})
    r = plan.resolved_mapping()
    for cfg in r["controllers"].values():  # as written before the gains were grouped by channel
        cfg["gains"] = {f"{g}_{ch}": x for ch, gains in cfg["gains"].items() for g, x in gains.items()}
    again = CampaignPlan.from_resolved(r)
    assert [c.config for c in again.controllers] == [c.config for c in plan.controllers]
    assert again.fingerprint() == plan.fingerprint()


_GAIN_VALUE = st.floats(min_value=0.0, max_value=1e6, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(values=st.fixed_dictionaries({f"{ch}.{g}": _GAIN_VALUE if g != "tau" else _GAIN_VALUE.filter(bool)
                                     for ch, g in GAINS}))  # fmt: skip
def test_gains_round_trip_through_to_mapping_and_toml(values):
    channels: dict[str, dict[str, float]] = {}
    for key, x in values.items():
        ch, g = key.split(".")
        channels.setdefault(ch, {})[g] = x
    cfg = preset("pca-repro-v1").with_gains(**channels)
    assert all(cfg.value(f"gains.{k}") == x for k, x in values.items())
    m = cfg.to_mapping()
    assert m["gains"] == channels
    assert ControllerConfig.from_mapping(m) == cfg
    assert ControllerConfig.from_mapping(tomllib.loads(tomli_w.dumps(m))) == cfg


def test_with_gains_changes_one_channel_and_refuses_unknown_names():
    pca = preset("pca")
    cfg = pca.with_gains(Q={"kappa": 10.0}, h={"l": 0.02})
    assert cfg.gains.Q == replace(pca.gains.Q, kappa=10.0) and cfg.gains.h.l == 0.02 and cfg.gains.h.kappa == 1.5
    assert cfg.gains.V == pca.gains.V and pca.gains.Q.kappa == 50.0  # a copy; the original is unchanged
    assert pca.with_gains(Q=FilteredChannelGains(kappa=1.0, l=1.0)).gains.Q.tau == 0.5
    with pytest.raises(InputError, match=r"gains\.Q: unknown field\(s\) kapa; known fields: Gamma, kappa, l, rho"):
        pca.with_gains(Q={"kapa": 10.0})
    with pytest.raises(InputError, match=r"gains: unknown field\(s\) q; known fields"):
        pca.with_gains(q={"kappa": 10.0})
    with pytest.raises(InputError, match=r"gains\.h\.kappa = -1\.0 is out of range: accepted \[0, inf\) 1/s"):
        pca.with_gains(h={"kappa": -1.0})
    with pytest.raises(InputError, match=r"gains\.V: expected ChannelGains\(kappa, l, Gamma, rho\)"):
        Gains(V=FilteredChannelGains(kappa=1.0, l=1.0))
