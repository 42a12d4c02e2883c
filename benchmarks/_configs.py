"""Configurations shared by the benchmarks (a run that flies the whole 400 s horizon)."""

from __future__ import annotations

from hfvlab.control.presets import preset
from hfvlab.scenarios import scenario


def flying():
    """The configuration the speed targets were set on: ``pca-repro-v1`` (the reproduction configuration of
    hfvlab 0.1) on ``paper-repro-v1``; it flies the whole 400 s."""
    return scenario("paper-repro-v1"), preset("pca-repro-v1")
