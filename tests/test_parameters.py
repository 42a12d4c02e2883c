"""Parameter sets: shipped values, loading, validation, canard ganging, perturbations (D1-D3, D12)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from hfvlab.plant import (
    ParameterError,
    Plant,
    builtin_set_names,
    draw_uncertainty,
    jacobian,
    load_parameters,
    pack_parameters,
    trim,
    with_uncertainty,
)
from hfvlab.plant.flat import X

from conftest import canard_table

SHARED = Path(__file__).resolve().parents[1] / "src" / "hfvlab" / "data" / "hfv_parameters.toml"


def test_builtin_sets_are_listed():
    assert builtin_set_names() == ("flexible", "rigid")


def test_rigid_values_match_the_shipped_file(rigid):
    raw = tomllib.loads(SHARED.read_text())["rigid"]
    assert rigid.vehicle.mass_slug_per_ft == raw["vehicle"]["mass"] == 300.0
    assert rigid.vehicle.Iyy_slug_ft2_per_ft == 5.0e5
    assert rigid.lift.CL_alpha == 4.6773
    assert rigid.moment.CM_0 == 0.18979
    assert rigid.n_modes == 0 and not rigid.has_canard and rigid.k_ec == 0.0


def test_thrust_coefficients_are_the_2009_beta_form_over_qbar0_S(rigid):
    # D3: C = b / (qbar0 S) with qbar0 = 2000 psf, S = 17 ft^2; b_i as published (Fiorentini et al. 2009).
    b = [-3.7693e5, -3.7225e4, 2.6814e4, -1.7277e4, 3.5542e4, -2.4216e3, 6.3785e3, -1.0090e2]
    t = rigid.thrust
    ours = [t.CTphi_alpha3, t.CT_alpha3, t.CTphi_alpha2, t.CT_alpha2, t.CTphi_alpha, t.CT_alpha, t.CTphi_0, t.CT_0]
    # the shipped values are rounded to 8-9 significant digits
    np.testing.assert_allclose(np.array(ours) * 2000.0 * 17.0, b, rtol=2e-6)


def test_flexible_inherits_rigid_and_adds_three_modes(rigid, flexible):
    assert flexible.lift == rigid.lift and flexible.vehicle == rigid.vehicle
    assert flexible.modes.omega_rad_s == (21.17, 53.92, 99.32)
    assert flexible.modes.zeta == (0.02, 0.02, 0.02)
    # the quoted design trim belongs to the rigid model only
    assert rigid.reference_trim is not None and flexible.reference_trim is None


def test_roundtrip_through_a_user_file(tmp_path, flexible):
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps({"mine": flexible.to_toml_dict()}))
    loaded = load_parameters(path)
    assert loaded.name == "mine"
    assert loaded.modes == flexible.modes and loaded.thrust == flexible.thrust
    # a top-level single set and the PATH:NAME form work too
    single = tmp_path / "single.toml"
    single.write_text(tomli_w.dumps(flexible.to_toml_dict()))
    assert load_parameters(single).modes == flexible.modes
    two = tmp_path / "two.toml"
    two.write_text(tomli_w.dumps({"a": flexible.to_toml_dict(), "b": load_parameters("rigid").to_toml_dict()}))
    assert load_parameters(f"{two}:b").n_modes == 0
    with pytest.raises(ParameterError, match="holds several sets"):
        load_parameters(two)


def test_user_file_may_derive_from_a_builtin_set(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text('[heavy]\nbase = "rigid"\n[heavy.vehicle]\nmass = 350.0\n')
    p = load_parameters(path)
    assert p.vehicle.mass_slug_per_ft == 350.0 and p.vehicle.S_ft2_per_ft == 17.0


# ---- validation error paths ---------------------------------------------------------------------


def _write(tmp_path, table, name="bad"):
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps({name: table}))
    return path


def test_unknown_set_name_lists_known_sets():
    with pytest.raises(ParameterError, match=r"unknown parameter set 'nope'; known sets: flexible, rigid"):
        load_parameters("nope")


def test_nan_value_names_the_field(tmp_path, rigid):
    t = rigid.to_toml_dict()
    t["lift"]["CL_alpha"] = math.nan
    with pytest.raises(ParameterError, match=r"bad\.lift\.CL_alpha = nan is out of range: accepted \(-inf, inf\)"):
        load_parameters(_write(tmp_path, t))


def test_negative_mass_names_field_and_range(tmp_path, rigid):
    t = rigid.to_toml_dict()
    t["vehicle"]["mass"] = -300.0
    with pytest.raises(
        ParameterError, match=r"bad\.vehicle\.mass = -300\.0 is out of range: accepted \(0, 1e\+06\] slug/ft"
    ):
        load_parameters(_write(tmp_path, t))


def test_missing_field_is_an_error_not_a_zero(tmp_path, rigid):
    t = rigid.to_toml_dict()
    del t["moment"]["CM_de"]
    with pytest.raises(ParameterError, match=r"bad\.moment\.CM_de: missing required value"):
        load_parameters(_write(tmp_path, t))


@pytest.mark.parametrize(
    ("section", "key", "value", "pattern"),
    [
        ("atmosphere", "hs", 0.0, r"atmosphere\.hs = 0\.0 is out of range"),
        ("atmosphere", "rho0", -1e-5, r"atmosphere\.rho0 = -1e-05 is out of range"),
        ("vehicle", "Iyy", "big", r"vehicle\.Iyy: expected a number"),
        ("lift", "CL_alpah", 4.0, r"unknown field\(s\) CL_alpah"),
    ],
)
def test_other_bad_values(tmp_path, rigid, section, key, value, pattern):
    t = rigid.to_toml_dict()
    t[section][key] = value
    with pytest.raises(ParameterError, match=pattern):
        load_parameters(_write(tmp_path, t))


def test_mode_vectors_must_have_one_value_per_mode(tmp_path, flexible):
    t = flexible.to_toml_dict()
    t["modes"]["zeta"] = [0.02, 0.02]
    with pytest.raises(ParameterError, match=r"modes\.zeta: expected 3 values"):
        load_parameters(_write(tmp_path, t))
    t = flexible.to_toml_dict()
    t["modes"]["omega"] = [21.0, -5.0, 99.0]
    with pytest.raises(ParameterError, match=r"modes\.omega\[1\] = -5\.0 is out of range: accepted \(0, inf\) rad/s"):
        load_parameters(_write(tmp_path, t))


def test_missing_section_and_bad_file(tmp_path, rigid):
    t = rigid.to_toml_dict()
    del t["thrust"]
    with pytest.raises(ParameterError, match=r"bad\.thrust: missing required section"):
        load_parameters(_write(tmp_path, t))
    broken = tmp_path / "broken.toml"
    broken.write_text("[x\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_parameters(broken)


def test_canard_coefficients_are_all_or_nothing(tmp_path):
    t = canard_table()
    del t["moment"]["CM_dc"]
    with pytest.raises(ParameterError, match=r"all-or-nothing.*missing moment\.CM_dc"):
        load_parameters(_write(tmp_path, t))
    t = canard_table()
    del t["modes"]["N_dc"]
    with pytest.raises(ParameterError, match=r"modes\.N_dc: missing required value \(the set has canard"):
        load_parameters(_write(tmp_path, t))


# ---- canard ganging (D2) --------------------------------------------------------------------------


def test_canard_ganging_cancels_the_elevator_lift(canard):
    assert canard.has_canard
    assert canard.k_ec == pytest.approx(-canard.lift.CL_de / canard.lift.CL_dc)
    p = pack_parameters(canard)
    r = trim(canard, 7700.0, 88000.0)
    _, B = jacobian(r.x, r.u, p)
    # gamma' depends on de only through lift, which the ganged canard cancels exactly (T has no de term)
    assert B[X.gamma, 1] == pytest.approx(0.0, abs=1e-15)
    # without the canard the elevator does lift
    flex = pack_parameters(load_parameters("flexible"))
    _, Bf = jacobian(r.x, r.u, flex)
    assert abs(Bf[X.gamma, 1]) > 1e-4
    assert r.residual < 1e-9


# ---- perturbations (D12) --------------------------------------------------------------------------


def test_uncertainty_is_seeded_bounded_and_does_not_mutate(flexible):
    before = flexible.to_toml_dict()
    d0 = draw_uncertainty(flexible, seed=0)
    assert list(d0) == list(flexible.uncertain_coefficients())
    assert len(d0) == 20 and all(-0.2 <= v <= 0.2 for v in d0.values())
    a = with_uncertainty(flexible, 0)
    b = with_uncertainty(flexible, 0)
    c = with_uncertainty(flexible, 1)
    assert a == b and a != c
    assert flexible.to_toml_dict() == before and flexible.uncertainty == ()
    assert a.lift.CL_alpha == pytest.approx(flexible.lift.CL_alpha * (1 + d0["lift.CL_alpha"]))
    assert a.thrust.CT_0 == pytest.approx(flexible.thrust.CT_0 * (1 + d0["thrust.CT_0"]))
    assert a.modes == flexible.modes and a.vehicle == flexible.vehicle
    assert dict(a.uncertainty) == pytest.approx(d0)


def test_canard_coefficients_take_part_in_uncertainty(canard):
    assert "lift.CL_dc" in canard.uncertain_coefficients()
    assert len(canard.uncertain_coefficients()) == 24


def test_bad_uncertainty_inputs(flexible):
    with pytest.raises(ParameterError, match=r"uncertainty\.seed = -1"):
        draw_uncertainty(flexible, -1)
    with pytest.raises(ParameterError, match=r"uncertainty\.bound = 1\.5 is out of range: accepted \[0, 1\)"):
        draw_uncertainty(flexible, 0, bound=1.5)
    with pytest.raises(ParameterError, match="unknown coefficient 'lift.CL_beta'"):
        flexible.perturbed({"lift.CL_beta": 0.1})


def test_plant_transforms_return_new_objects(flexible):
    plant = Plant(flexible)
    faulted = plant.with_reverse_faults(Phi=True, de=True)
    assert not plant.actuators.Phi_reversed and faulted.actuators.Phi_reversed and faulted.actuators.de_reversed
    dist = plant.with_disturbance()
    assert not plant.disturbance.enabled and dist.disturbance.enabled
    unc = plant.with_uncertainty(3)
    assert unc.params != plant.params and plant.params == flexible
    unsat = plant.actuators.without_saturation()
    assert plant.actuators.saturate and not unsat.saturate
    with pytest.raises(ParameterError, match="design_signs"):
        Plant(flexible, design_signs=(1, 1, 1, -1))


def test_perturbed_canard_set_keeps_its_nominal_ganging_through_toml(canard):
    from hfvlab.plant import parameters_from_mapping

    pert = with_uncertainty(canard, 3)
    assert pert.k_ec == pytest.approx(canard.k_ec)  # ganged with the nominal ratio (H3)
    assert pert.k_ec != pytest.approx(-pert.lift.CL_de / pert.lift.CL_dc)
    again = parameters_from_mapping("c", tomllib.loads(tomli_w.dumps(pert.to_toml_dict())))
    assert again.k_ec == pytest.approx(canard.k_ec)


def test_a_partial_reference_trim_of_a_derived_set_is_refused_naming_the_field(tmp_path):
    """docs/parameters.md: a derived set's [reference_trim] takes nothing from the base's."""
    f = tmp_path / "heavy.toml"
    f.write_text('[heavy]\nbase = "rigid"\n[heavy.reference_trim]\nV = 7700.0\n')
    with pytest.raises(ParameterError, match=r"heavy\.reference_trim\.h: missing required value"):
        load_parameters(f"{f}:heavy")
