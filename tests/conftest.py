"""Shared fixtures: parameter sets, a canard set and small helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import tomli_w

from hfvlab.plant import load_parameters, pack_parameters


@pytest.fixture(scope="session")
def rigid():
    return load_parameters("rigid")


@pytest.fixture(scope="session")
def flexible():
    return load_parameters("flexible")


def canard_table() -> dict:
    """The flexible set plus illustrative canard coefficients (test data, not a published set)."""
    t = load_parameters("flexible").to_toml_dict()
    t["lift"]["CL_dc"] = 0.4
    t["drag"]["CD_dc2"] = 0.5
    t["drag"]["CD_dc"] = 1.0e-4
    t["moment"]["CM_dc"] = 0.9
    t["modes"]["N_dc"] = [1.0e-4, 2.0e-4, 1.5e-4]
    return t


@pytest.fixture(scope="session")
def canard(tmp_path_factory):
    path = tmp_path_factory.mktemp("sets") / "canard.toml"
    path.write_text(tomli_w.dumps({"canard": canard_table()}))
    return load_parameters(path)


def central_jacobian(f, x, u, eps=1e-6):
    """Central-difference Jacobians of f(x, u) with steps relative to each variable's size."""
    fx = f(x, u)
    A = np.zeros((fx.size, x.size))
    B = np.zeros((fx.size, u.size))
    for j in range(x.size):
        h = eps * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        A[:, j] = (f(xp, u) - f(xm, u)) / (2 * h)
    for j in range(u.size):
        h = eps * max(1.0, abs(u[j]))
        up, um = u.copy(), u.copy()
        up[j] += h
        um[j] -= h
        B[:, j] = (f(x, up) - f(x, um)) / (2 * h)
    return A, B


def random_state(rng, n_modes):
    """A random state and input inside the flight envelope of Section V."""
    x = np.zeros(5 + 2 * n_modes)
    x[0] = rng.uniform(7500, 9000)
    x[1] = rng.uniform(84000, 92000)
    x[2] = math.radians(rng.uniform(-2, 2))
    x[3] = math.radians(rng.uniform(-1, 5))
    x[4] = math.radians(rng.uniform(-3, 3))
    for i in range(n_modes):
        x[5 + 2 * i] = rng.uniform(-0.02, 0.02)
        x[6 + 2 * i] = rng.uniform(-0.2, 0.2)
    u = np.array([rng.uniform(0.05, 1.2), math.radians(rng.uniform(-20, 20))])
    return x, u


__all__ = ["canard_table", "central_jacobian", "random_state", "pack_parameters"]


def flying_config():
    """``pca-repro-v1`` (defined in code, not searched): flies paper-v1 with uncertainty seed 1 for 400 s."""
    from hfvlab.control.presets import preset

    return preset("pca-repro-v1")


def seed1_scenario():
    from hfvlab.scenarios import scenario

    return scenario("paper-repro-v1")
