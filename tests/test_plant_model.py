"""The full model, its Jacobian, trim, modes and the design-model decomposition (eqs. 1-14, D4-D6)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import curve_fit

from hfvlab.plant import (
    Actuators,
    Disturbance,
    Plant,
    TrimError,
    control_signs,
    derivatives,
    design_gains,
    jacobian,
    pack_parameters,
    signed_gains,
    trim,
)
from hfvlab.plant.flat import X
from hfvlab.plant.perturbations import actuate

from conftest import central_jacobian, random_state

# Trims of an earlier, independent implementation of the same model: (alpha deg, de deg, Phi).
INDEPENDENT_TRIMS = {
    ("rigid", 7700.0, 88000.0): (2.016, 13.445, 0.2986),
    ("rigid", 7702.0808, 85000.0): (1.645, 12.540, 0.2681),
    ("rigid", 8700.0, 91000.0): (1.738, 12.764, 0.2754),
    ("flexible", 7700.0, 88000.0): (1.933, 13.470, 0.2897),
    ("flexible", 7702.0808, 85000.0): (1.560, 12.571, 0.2593),
    ("flexible", 8700.0, 91000.0): (1.655, 12.793, 0.2666),
}


@pytest.mark.parametrize(("name", "V", "h"), list(INDEPENDENT_TRIMS))
def test_trim_residual_and_agreement_with_an_independent_implementation(request, name, V, h):
    params = request.getfixturevalue(name)
    r = trim(params, V, h)
    assert r.residual < 1e-9
    # all derivatives vanish, including h' and alpha'
    assert np.max(np.abs(derivatives(0.0, r.x, r.u, pack_parameters(params)))) < 1e-9
    a, de, phi = INDEPENDENT_TRIMS[(name, V, h)]
    assert r.alpha_deg == pytest.approx(a, abs=6e-4)
    assert r.de_deg == pytest.approx(de, abs=6e-4)
    assert r.Phi == pytest.approx(phi, abs=6e-5)


def test_rigid_trim_near_the_quoted_design_trim(rigid):
    # The widely quoted trim (1.5153 deg, 11.4635 deg, 0.2514) belongs to a slightly different model
    # variant; our rigid set lands 0.13 deg, 1.08 deg and 0.017 above it.
    q = rigid.reference_trim
    r = trim(rigid, q.V_ft_s, q.h_ft)
    assert 0.10 < r.alpha_deg - q.alpha_deg < 0.15
    assert 1.0 < r.de_deg - q.de_deg < 1.15
    assert 0.010 < r.Phi - q.Phi < 0.020


def test_no_trim_inside_actuator_limits_is_a_clear_error(rigid):
    with pytest.raises(TrimError, match=r"no trim inside the actuator limits.*Phi = .* outside \[0\.05, 1\.2\]"):
        trim(rigid, 3000.0, 88000.0)
    narrow = Actuators(de_min_rad=math.radians(-5), de_max_rad=math.radians(5))
    with pytest.raises(TrimError, match=r"de = 13\.4\d* deg outside \[-5, 5\] deg"):
        trim(rigid, 7700.0, 88000.0, actuators=narrow)


@pytest.mark.parametrize("name", ["rigid", "flexible", "canard"])
def test_analytic_jacobian_matches_central_differences(request, name):
    params = request.getfixturevalue(name)
    p = pack_parameters(params)
    rng = np.random.default_rng(11)
    f = lambda x, u: derivatives(0.0, x, u, p)
    for _ in range(20):
        x, u = random_state(rng, params.n_modes)
        A, B = jacobian(x, u, p)
        An, Bn = central_jacobian(f, x, u)
        scale_A = np.abs(An) + 1e-7 * np.max(np.abs(An), axis=1, keepdims=True) + 1e-12
        assert np.max(np.abs(A - An) / scale_A) < 1e-5
        np.testing.assert_allclose(B, Bn, rtol=1e-6, atol=1e-10)


def test_kinematic_identities(flexible):
    p = pack_parameters(flexible)
    rng = np.random.default_rng(5)
    for _ in range(10):
        x, u = random_state(rng, 3)
        f = derivatives(0.0, x, u, p)
        assert f[X.h] == pytest.approx(x[X.V] * math.sin(x[X.gamma]), rel=1e-14)  # (2)
        assert f[X.alpha] + f[X.gamma] == pytest.approx(x[X.Q], abs=1e-15)  # (4)


def test_without_aerodynamics_only_gravity_acts(rigid):
    # With every aerodynamic and thrust coefficient zero, (1) and (3) reduce to point-mass gravity.
    from hfvlab.plant import parameters_from_mapping

    t = rigid.to_toml_dict()
    for section in ("lift", "drag", "moment", "thrust"):
        t[section] = {k: 0.0 for k in t[section]}
    p = pack_parameters(parameters_from_mapping("no-aero", t))
    x = np.array([8000.0, 88000.0, math.radians(3.0), math.radians(2.0), 0.01])
    f = derivatives(0.0, x, np.array([0.5, 0.1]), p)
    g = rigid.vehicle.g_ft_s2
    assert f[X.V] == pytest.approx(-g * math.sin(x[X.gamma]), rel=1e-12)
    assert f[X.gamma] == pytest.approx(-g * math.cos(x[X.gamma]) / x[X.V], rel=1e-12)
    assert f[X.Q] == 0.0


def test_static_deflections_equal_N_over_omega_squared(flexible):
    r = trim(flexible, 7700.0, 88000.0)
    p = pack_parameters(flexible)
    from hfvlab.plant.aero import forces, modal_force

    qbar = forces(r.x, r.Phi, r.de_rad, p)[4]
    for i, w in enumerate(flexible.modes.omega_rad_s):
        assert r.eta[i] == pytest.approx(modal_force(i, r.x, r.de_rad, qbar, p) / w**2, rel=1e-12)
    # the illustrative couplings give deflections of about 1e-2, 2e-3, 5e-4 (TOML comment)
    assert r.eta[0] == pytest.approx(1e-2, rel=0.1) and r.eta[1] == pytest.approx(2e-3, rel=0.1)


def test_free_modal_response_shows_the_modal_frequency_and_damping(flexible):
    r = trim(flexible, 7700.0, 88000.0)
    p = pack_parameters(flexible)
    x0 = r.x.copy()
    kick = np.array([2e-3, 5e-4, 1e-4])
    for i in range(3):
        x0[5 + 2 * i] += kick[i]
    u = r.u
    t_end = 1.5
    sol = solve_ivp(
        lambda t, x: derivatives(t, x, u, p), (0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True
    )
    t = np.linspace(0, t_end, 6001)
    X = sol.sol(t)
    for i, (w, z) in enumerate(zip(flexible.modes.omega_rad_s, flexible.modes.zeta, strict=True)):
        y = X[5 + 2 * i] - r.eta[i]

        def model(t, A, s, wd, ph, c0, c1, c2):
            return A * np.exp(-s * t) * np.cos(wd * t + ph) + c0 + c1 * t + c2 * t**2

        popt, _ = curve_fit(model, t, y, p0=[kick[i], 0.5 * z * w, w, 0, 0, 0, 0], maxfev=20000)
        s, wd = popt[1], abs(popt[2])
        wn = math.hypot(wd, s)
        assert wn == pytest.approx(w, rel=2e-3)
        assert s / wn == pytest.approx(z, rel=0.03)


def test_disturbances_act_only_after_their_start(flexible):
    plant = Plant(flexible).with_disturbance(Disturbance.paper())
    p_d, p_0 = plant.pack(), Plant(flexible).pack()
    r = trim(flexible, 7700.0, 88000.0)
    for t in (0.0, 100.0, 200.0):
        np.testing.assert_array_equal(derivatives(t, r.x, r.u, p_d), derivatives(t, r.x, r.u, p_0))
    t = 207.5
    diff = derivatives(t, r.x, r.u, p_d) - derivatives(t, r.x, r.u, p_0)
    assert diff[X.V] == pytest.approx(math.sin(math.pi * t / 30), rel=1e-12)
    assert diff[X.h] == pytest.approx(2 * math.sin(math.pi * t / 30), rel=1e-12)
    assert np.all(diff[2:] == 0)


def test_reverse_fault_acts_before_saturation():
    a = Actuators().with_reverse_faults(Phi=True, de=True, t_s=1.0).pack()
    assert actuate(0.5, 0.3, 0.1, a) == (0.3, 0.1)  # before the fault
    phi, de = actuate(1.0, 0.3, 0.1, a)
    assert phi == 0.05 and de == pytest.approx(-0.1)  # -0.3 saturates at 0.05
    phi, de = actuate(2.0, -2.0, -1.0, a)
    assert phi == 1.2 and de == pytest.approx(math.radians(20))
    free = Actuators().without_saturation().pack()
    assert actuate(0.0, 5.0, 3.0, free) == (5.0, 3.0)


def test_design_gains_against_finite_differences(flexible, canard):
    for params in (flexible, canard):
        p = pack_parameters(params)
        r = trim(params, 7700.0, 88000.0)
        x, u = r.x, r.u
        _, Bn = central_jacobian(lambda x, u, p=p: derivatives(0.0, x, u, p), x, u)
        An, _ = central_jacobian(lambda x, u, p=p: derivatives(0.0, x, u, p), x, u)
        sg = signed_gains(x, p)
        assert sg[0] == pytest.approx(Bn[X.V, 0], rel=1e-7)  # g_1 exact: dV'/dPhi
        assert sg[2] == pytest.approx(An[X.alpha, X.Q], rel=1e-9)  # g_3 exact: dalpha'/dQ = 1
        assert sg[3] == pytest.approx(Bn[X.Q, 1], rel=1e-7)  # g_4 exact: dQ'/dde
        # g_2 is exact for the design model; the full model adds the T sin(alpha) term (about 3 %)
        pd = Plant(params).as_design_model().pack()
        Ad, _ = central_jacobian(lambda x, u, pd=pd: derivatives(0.0, x, u, pd), x, u)
        assert sg[1] == pytest.approx(Ad[X.gamma, X.alpha], rel=1e-6)
        assert sg[1] == pytest.approx(An[X.gamma, X.alpha], rel=0.06)
    g, s = design_gains(x, p)
    assert np.all(g > 0) and tuple(s) == (1, 1, 1, -1)


def test_imposed_design_signs_flip_the_gains(flexible):
    r = trim(flexible, 7700.0, 88000.0)
    base = Plant(flexible).as_design_model()
    for signs in [(-1, 1, 1, 1), (1, -1, 1, 1), (1, 1, -1, 1), (1, 1, 1, -1), (-1, -1, -1, -1)]:
        pd = base.as_design_model(signs).pack()
        np.testing.assert_allclose(signed_gains(r.x, pd), signed_gains(r.x, base.pack()) * np.array(signs))
        A, B = central_jacobian(lambda x, u, pd=pd: derivatives(0.0, x, u, pd), r.x, r.u)
        measured = [B[X.V, 0], A[X.gamma, X.alpha], A[X.alpha, X.Q], B[X.Q, 1]]
        np.testing.assert_allclose(measured, signed_gains(r.x, pd), rtol=1e-6)


def test_reverse_faults_flip_the_control_signs_seen_by_the_controller(flexible):
    r = trim(flexible, 7700.0, 88000.0)
    plant = Plant(flexible)
    assert tuple(control_signs(plant, r.x)) == (1, 1, 1, -1)
    assert tuple(control_signs(plant.with_reverse_faults(True, True), r.x)) == (-1, 1, 1, 1)
    assert tuple(control_signs(plant.with_reverse_faults(False, True), r.x)) == (1, 1, 1, 1)


def test_compiled_and_interpreted_model_agree(flexible):
    p = pack_parameters(flexible)
    rng = np.random.default_rng(2)
    for _ in range(5):
        x, u = random_state(rng, 3)
        np.testing.assert_allclose(derivatives.py_func(250.0, x, u, p), derivatives(250.0, x, u, p), rtol=1e-13)


def test_compiled_and_interpreted_plant_inversion_agree(flexible):
    """The compiled Newton loop of solve_inputs against the same source run by the interpreter, at inversion points
    off trim (prescribed V', gamma', Q', warm and cold starts), and the residual the solution leaves."""
    from hfvlab.plant import solve_inputs

    p = pack_parameters(flexible)
    guess = None
    for k, (gd, qd) in enumerate(((0.0, 0.0), (2e-4, 1e-3), (-3e-4, -2e-3), (1e-4, 5e-4))):
        a = solve_inputs(p, 7700.0 + 100 * k, 88000.0 + 500 * k, 0.001 * k, V_dot=0.5 * k, gamma_dot=gd, Q_dot=qd,
                         guess=guess)  # fmt: skip
        b = solve_inputs(p, 7700.0 + 100 * k, 88000.0 + 500 * k, 0.001 * k, V_dot=0.5 * k, gamma_dot=gd, Q_dot=qd,
                         guess=guess, compiled=False)  # fmt: skip
        assert a == b  # to the last bit, eta and the iteration count included
        assert a.residual < 1e-9 and a.iterations >= 1
        guess = (a.alpha_rad, a.de_rad, a.Phi)
    with pytest.raises(TrimError, match="Newton did not converge"):
        solve_inputs(p, 7700.0, 88000.0, V_dot=500.0)  # 15 g of acceleration: no input gives it
    with pytest.raises(TrimError, match="undefined there"):  # compiled, 1/V^2 divides by zero: a named error
        solve_inputs(p, 1e-300, 88000.0)


def test_perturbed_plant_trims_differently_but_validly(flexible):
    r0 = trim(flexible, 7700.0, 88000.0)
    r1 = trim(replace(flexible).perturbed({"moment.CM_0": 0.1}), 7700.0, 88000.0)
    assert r1.residual < 1e-9 and r1.de_deg != pytest.approx(r0.de_deg, abs=0.1)
