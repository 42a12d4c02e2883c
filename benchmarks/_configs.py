"""Configurations shared by the benchmarks (a run that flies the whole 400 s horizon)."""

from __future__ import annotations

from hfvlab.control.presets import preset
from hfvlab.scenarios import Uncertainty, scenario


def flying():
    """PCA with the bumpless start and the retuned cascade of FINDINGS.md ("P1") on paper-v1, seed 1."""
    cfg = preset("pca").with_options(name="pca-p1", start="bumpless").with_gains(
        kappa_gamma=40, kappa_h=0.3, l_h=0.02, tau_gamma=0.05, tau_alpha=0.05, tau_Q=0.05, l_Q=200,
        rho_V=1e-3, rho_h=1e-6, rho_gamma=1e-4, rho_alpha=1e-4, rho_Q=1e-3,
        Gamma_V=1e-3, Gamma_h=1e-3, Gamma_gamma=1e-3, Gamma_alpha=1e-3, Gamma_Q=1e-3,
    )  # fmt: skip
    sc = scenario("paper-v1").replace(id="paper-seed1", uncertainty=Uncertainty(seed=1))
    return sc, cfg
