"""Configurations shared by the benchmarks (a run that flies the whole 400 s horizon)."""

from __future__ import annotations

from hfvlab.control.presets import preset
from hfvlab.scenarios import scenario


def flying():
    """The reproduction configuration: ``pca-repro`` on ``paper-repro-v1`` (flies the whole 400 s)."""
    return scenario("paper-repro-v1"), preset("pca-repro")
