"""Property-based tests: a malformed parameter, scenario, controller or plan file gives a clear error naming the field.

Each example takes a valid file, breaks one field (wrong type, NaN, infinity, negative, zero, absurd
magnitude, or missing) and loads it. Either the file is still valid (then the objects built from it hold
only finite numbers and stay within the stated limits), or loading raises ``InputError`` whose message
names the broken field; the command line then exits with status 2 and exactly that line, and with status 0
for a file the library accepts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hfvlab.campaigns.builtin import BUILTIN_PLANS
from hfvlab.campaigns.plan import MAX_SAMPLES, CampaignPlan
from hfvlab.cli import main
from hfvlab.control.config import ControllerConfig
from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.plant import load_parameters
from hfvlab.scenarios import Scenario, scenario
from hfvlab.scenarios.scenario import MAX_HORIZON_S, MAX_RECORDS
from hfvlab.sim.setup import build
from hfvlab.sim.simulate import prepare

BAD = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e12, -1e12, "text", True, [1, 2], {"a": 1}, "DELETE"])
SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _leaves(t, prefix=()):
    for k, v in t.items():
        if isinstance(v, dict):
            yield from _leaves(v, (*prefix, k))
        else:
            yield (*prefix, k)


def _mutate(t, path, value):
    import copy

    t = copy.deepcopy(t)
    node = t
    for k in path[:-1]:
        node = node[k]
    if value == "DELETE":
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return t


def _assert_names_field(exc, path):
    msg = str(exc)
    assert path[-1] in msg or ".".join(path[-2:]) in msg, (path, msg)
    assert "\n" not in msg.strip()


PARAM_BASE = load_parameters("flexible").to_toml_dict()
PARAM_LEAVES = [p for p in _leaves(PARAM_BASE) if p[0] not in ("description", "source")]


@SETTINGS
@given(path=st.sampled_from(PARAM_LEAVES), value=BAD)
def test_malformed_parameter_files(tmp_path_factory, path, value):
    t = _mutate(PARAM_BASE, path, value)
    f = tmp_path_factory.mktemp("p") / "v.toml"
    f.write_text(tomli_w.dumps({"v": t}))
    try:
        p = load_parameters(f)
    except InputError as exc:
        _assert_names_field(exc, path)
        return
    from hfvlab.plant import pack_parameters

    assert np.all(np.isfinite(pack_parameters(p)))


SCEN_BASE = scenario("paper-v1").to_mapping()
SCEN_LEAVES = [p for p in _leaves(SCEN_BASE) if p[0] not in ("description",)]


@SETTINGS
@given(path=st.sampled_from(SCEN_LEAVES), value=BAD)
def test_malformed_scenario_files(path, value):
    t = _mutate(SCEN_BASE, path, value)
    try:
        sc = Scenario.from_mapping(t)  # a horizon or step too large to fly is refused here, not when allocating
        cl = build(sc, "pca")
    except InputError as exc:
        _assert_names_field(exc, path)
        return
    assert np.all(np.isfinite(cl.x0)) and np.all(np.isfinite(cl.P))
    sim = sc.simulation
    assert sim.horizon_s <= MAX_HORIZON_S and sim.n_records <= MAX_RECORDS


CTRL_BASE = {**preset("pca-repro-v1").to_mapping(), "nussbaum_magnitude": [0.2, 0.4, 0.8, 1.3]}
CTRL_LEAVES = [p for p in _leaves(CTRL_BASE) if p[0] not in ("name", "description")]


@SETTINGS
@given(path=st.sampled_from(CTRL_LEAVES), value=BAD)
def test_malformed_controller_files(path, value):
    """Every option, every gain of every channel ([gains.Q] kappa) and every fuzzy setting."""
    t = _mutate(CTRL_BASE, path, value)
    try:
        cfg = ControllerConfig.from_mapping(t, where="c.toml")
    except InputError as exc:
        _assert_names_field(exc, path)
        return
    numbers = [x for p in _leaves(cfg.to_mapping()) for x in np.ravel(cfg.value(".".join(p))) if p[0] != "name"]
    assert all(math.isfinite(x) for x in numbers if isinstance(x, float))
    assert ControllerConfig.from_mapping(cfg.to_mapping()) == cfg


def test_declared_fields_say_what_they_accept():
    from hfvlab.validation import Field, validate

    mass = Field("mass", "(0, 1e6]", "slug/ft", attr="mass_slug_per_ft", required=True)
    spec = (mass, Field("CL_dc", nonzero=True, unit="1/rad"), Field("n", "[1, 64]", kind="integer", default=7))
    assert validate("v", {"mass": 3, "CL_dc": -0.5}, spec) == {"mass_slug_per_ft": 3.0, "CL_dc": -0.5, "n": 7}
    for table, message in (
        ({"mass": 0.0}, "v.mass = 0.0 is out of range: accepted (0, 1e+06] slug/ft"),
        ({"mass": 2e6}, "v.mass = 2000000.0 is out of range: accepted (0, 1e+06] slug/ft"),
        ({"mass": True}, "v.mass: expected a number in (0, 1e+06] slug/ft, got True"),
        ({}, "v.mass: missing required value (accepted (0, 1e+06] slug/ft)"),
        ({"mass": 1.0, "CL_dc": 0.0}, "v.CL_dc = 0.0 is out of range: accepted (-inf, inf), nonzero 1/rad"),
        ({"mass": 1.0, "n": 0}, "v.n = 0 is out of range: accepted integers in [1, 64]"),
        ({"mass": 1.0, "mas": 1.0}, "v: unknown field(s) mas; known fields: CL_dc, mass, n"),
        (3, "v: expected a table, got 3"),
    ):
        with pytest.raises(InputError) as exc:
            validate("v", table, spec)
        assert str(exc.value) == message
    with pytest.raises(ValueError, match="not an interval"):
        Field("x", "0 < x")


PLAN_BASE = {**BUILTIN_PLANS["mc-uncertainty-v1"](), "samples": 3}
PLAN_LEAVES = [p for p in _leaves(PLAN_BASE) if p[0] not in ("description", "controllers")]


@SETTINGS
@given(path=st.sampled_from(PLAN_LEAVES), value=BAD)
def test_malformed_campaign_plans(path, value):
    t = _mutate(PLAN_BASE, path, value)
    try:
        plan = CampaignPlan.from_mapping(t)
    except InputError as exc:
        _assert_names_field(exc, path)
        return
    assert 1 <= plan.samples <= MAX_SAMPLES
    chunks = plan.chunks()
    assert [i for c in chunks for i in c] == list(range(plan.samples))  # every sample once, in order
    assert all(1 <= len(c) <= plan.chunk_size for c in chunks)
    for i in {0, plan.samples - 1}:
        sim = plan.sample(i).scenario.simulation  # a sample of a valid plan is a valid scenario
        assert sim.horizon_s <= MAX_HORIZON_S and sim.n_records <= MAX_RECORDS


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(SCEN_LEAVES), value=BAD)
def test_the_command_line_exits_2_with_one_line(tmp_path_factory, capsys, path, value):
    t = _mutate(SCEN_BASE, path, value)
    f = tmp_path_factory.mktemp("s") / "s.toml"
    f.write_text(tomli_w.dumps(t))
    out = tmp_path_factory.mktemp("o")
    try:  # what the library says of the file decides what the command line must do (the closed loop built, as
        # simulate builds it: the trim inside the box; a relative parameter path read from the file's folder)
        prepare(f, "cub", horizon=0.05)
        refused = None
    except InputError as exc:
        refused = exc
    rc = main(["simulate", str(f), "--controller", "cub", "--horizon", "0.05", "--out", str(out)])
    err = capsys.readouterr().err
    if refused is None:
        assert rc == 0 and (out / "metrics.json").exists(), err
    else:
        assert rc == 2 and err == f"hfvlab: error: {refused}\n"
        _assert_names_field(refused, path)
