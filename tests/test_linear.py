"""Linearisation at trim: against finite differences, python-control, the Rosenbrock rank condition and the
published character of this model (statically unstable short period, non-minimum-phase elevator-to-altitude zero)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
import scipy.signal

from hfvlab.cli import main
from hfvlab.errors import InputError
from hfvlab.linear import linearize
from hfvlab.plant import pack_parameters
from hfvlab.plant.dynamics import derivatives


@pytest.fixture(scope="module", params=["rigid", "flexible"])
def lin(request):
    from hfvlab.plant import load_parameters

    return linearize(load_parameters(request.param), 7700.0, 88000.0)


def _finite_differences(lin, params):
    p = pack_parameters(params)
    x0, u0 = lin.trim.x, lin.trim.u
    A = np.zeros_like(lin.A)
    B = np.zeros_like(lin.B)
    f = derivatives.py_func
    for j in range(x0.size):
        h = 1e-6 * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        A[:, j] = (f(0.0, xp, u0, p) - f(0.0, xm, u0, p)) / (2 * h)
    for j in range(2):
        up, um = u0.copy(), u0.copy()
        up[j] += 1e-7
        um[j] -= 1e-7
        B[:, j] = (f(0.0, x0, up, p) - f(0.0, x0, um, p)) / 2e-7
    return A, B


@pytest.mark.parametrize("name", ["rigid", "flexible"])
def test_matrices_match_central_differences_of_the_nonlinear_model_at_trim(name):
    from hfvlab.plant import load_parameters

    params = load_parameters(name)
    lin = linearize(params, 7700.0, 88000.0)
    A, B = _finite_differences(lin, params)
    # column by column, relative to the column's size (units differ by orders of magnitude between columns)
    for M, N in ((lin.A, A), (lin.B, B)):
        for j in range(M.shape[1]):
            scale = max(np.max(np.abs(N[:, j])), 1e-12)
            assert np.max(np.abs(M[:, j] - N[:, j])) <= 1e-5 * scale, j
    assert np.max(np.abs(derivatives.py_func(0.0, lin.trim.x, lin.trim.u, pack_parameters(params)))) < 1e-9


def test_the_short_period_is_the_one_unstable_mode_a_real_root_near_1_6(lin):
    unstable = [m for m in lin.modes() if max(p.real for p in m.poles) > 1e-3]
    assert [m.name for m in unstable] == ["short period"]
    (root,) = unstable[0].poles
    assert root.imag == 0.0 and 1.5 < root.real < 1.7
    # its stable partner: the statically unstable airframe splits the short period into two real roots
    partner = [m for m in lin.modes() if m.name == "short period" and not m.unstable]
    assert len(partner) == 1 and partner[0].poles[0].real < -1.5
    (phugoid,) = [m for m in lin.modes() if m.name == "phugoid"]
    assert abs(phugoid.poles[0].real) < 1e-4 and 0.03 < phugoid.natural_frequency < 0.05  # lightly damped, ~160 s


def test_altitude_from_the_elevator_is_non_minimum_phase(lin):
    z = lin.zeros(("h",), ("de",))
    fast_rhp = [v for v in z if v.real > 1.0 and abs(v.imag) < 1e-9]
    assert len(fast_rhp) == 1 and 3.0 < fast_rhp[0].real < 3.5
    # the same zeros from the transfer function's numerator (a second method)
    j_h, j_de = lin.output_names.index("h"), lin.input_names.index("de")
    num, _den = scipy.signal.ss2tf(lin.A, lin.B, lin.C[[j_h]], lin.D[[j_h]], input=j_de)
    ref = np.roots(np.trim_zeros(num[0], "f"))
    for v in fast_rhp:
        assert np.min(np.abs(ref - v)) < 1e-6 * abs(v)


def test_each_transmission_zero_makes_the_rosenbrock_matrix_lose_rank(lin):
    zeros = lin.zeros()
    assert zeros.size >= 2 and np.any(zeros.real > 1.0)  # the square system is non-minimum phase too
    n = lin.A.shape[0]
    for z in zeros:
        R = np.block([[z * np.eye(n) - lin.A, -lin.B], [lin.C, lin.D]])
        s = np.linalg.svd(R, compute_uv=False)
        assert s[-1] <= 1e-7 * s[0], z
    # and a point that is not a zero does not
    R = np.block([[0.5 * np.eye(n) - lin.A, -lin.B], [lin.C, lin.D]])
    s = np.linalg.svd(R, compute_uv=False)
    assert s[-1] > 1e-6 * s[0]


def test_flexible_modes_sit_at_the_parameter_sets_frequencies_and_damping(flexible):
    lin = linearize(flexible, 7700.0, 88000.0)
    flex = sorted((m for m in lin.modes() if m.name.startswith("flexible")), key=lambda m: m.name)
    assert [m.name for m in flex] == ["flexible mode 1", "flexible mode 2", "flexible mode 3"]
    for m, w, zeta in zip(flex, flexible.modes.omega_rad_s, flexible.modes.zeta, strict=True):
        assert m.natural_frequency == pytest.approx(w, rel=0.01)
        assert m.damping == pytest.approx(zeta, abs=0.002)
        assert m.participation[m.name] > 0.99


def test_python_control_model_has_the_same_poles_zeros_and_frequency_response(lin):
    sys_ = lin.to_control()
    assert list(sys_.state_labels) == list(lin.state_names)
    assert list(sys_.input_labels) == ["Phi", "de"] and list(sys_.output_labels) == ["V", "h"]
    ours, theirs = np.sort_complex(lin.poles()), np.sort_complex(sys_.poles())
    assert np.allclose(ours, theirs, rtol=1e-9, atol=1e-9)
    w = np.logspace(-2, 2, 9)
    G = lin.frequency_response(w)
    resp = sys_.frequency_response(w)
    H = resp.magnitude * np.exp(1j * resp.phase)
    assert np.allclose(G, H, rtol=1e-8)
    rhp_ctrl = sorted(z.real for z in sys_.zeros() if z.real > 1.0)
    rhp_ours = sorted(z.real for z in lin.zeros() if z.real > 1.0)
    assert np.allclose(rhp_ctrl, rhp_ours, rtol=1e-6)


def test_without_python_control_the_conversion_names_the_extra(lin, monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(InputError, match=r"hfvlab\[linear\]"):
        lin.to_control()


def test_cli_json_round_trip_and_figures(tmp_path, capsys, flexible):
    assert main(["linearize", "--params", "flexible", "--V", "7700", "--h", "88000", "--json",
                 "--plot", str(tmp_path / "fig")]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    A = np.array(out["A"])
    assert A.shape == (11, 11) and [s["unit"] for s in out["states"]][:5] == ["ft/s", "ft", "rad", "rad", "rad/s"]
    lin = linearize(flexible, 7700.0, 88000.0)
    assert np.array_equal(A, lin.A)
    assert "short period" in [m["name"] for m in out["modes"] if m["unstable"]]
    for stem in ("flexible_pole_zero", "flexible_bode"):
        assert (tmp_path / "fig" / f"{stem}.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--V", "7700", "--h", "88000", "--outputs", "V", "zz"], "linearize.outputs: 'zz' is not a state"),
        (["--V", "40000", "--h", "88000"], "trim.V = 40000.0 is out of range"),
        (["--V", "7700", "--h", "88000", "--plot", "/dev/null/x"], "--plot"),
    ],
)
def test_cli_bad_input_is_one_line_with_status_2(argv, message, capsys):
    assert main(["linearize", "--params", "rigid", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_one_output_gives_the_channel_zeros_and_no_square_system_zeros(capsys):
    assert main(["linearize", "--params", "rigid", "--V", "7700", "--h", "88000", "--outputs", "h"]) == 0
    out = capsys.readouterr().out
    assert "transmission zeros" not in out and "h/de" in out and "+3.28*" in out
