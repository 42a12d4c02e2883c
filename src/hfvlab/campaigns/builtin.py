"""Built-in campaign plans (``hfvlab campaign list``). A change to a plan bumps its version."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["BUILTIN_PLANS"]


def _signs_full() -> dict[str, Any]:
    return {
        "id": "signs-full-v1",
        "description": "The four reverse-fault patterns of Phi and de on the full plant (paper-v1), PCA, CCB, CUB",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb", "cub"],
        "signs": {"mode": "faults"},
        "samples": 4,
        "chunk_size": 1,
        "feasibility": True,
    }


def _signs_design() -> dict[str, Any]:
    return {
        "id": "signs-design-v1",
        "description": "All 16 sign patterns s_1..s_4 on the design model (13)-(14) used as the plant (D15): s_1, s_4 "
        "as reverse faults on Phi, de, s_2, s_3 imposed on the model's gains; the direct test of Remark 3 and "
        "Theorem 1; PCA, CCB, CUB",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb", "cub"],
        "signs": {"mode": "design"},
        "samples": 16,
        "chunk_size": 2,
        "feasibility": True,
    }


def _mc() -> dict[str, Any]:
    return {
        "id": "mc-uncertainty-v1",
        "description": "Monte Carlo over Delta_i ~ U[-0.2, 0.2] and the four fault patterns, PCA vs CCB; "
        "draws a perfect tracker could not fly are reported apart",
        "scenario": "paper-v1",
        "controllers": ["pca", "ccb"],
        "signs": {"mode": "faults"},
        "uncertainty": {"distribution": "uniform", "bound": 0.2},
        "samples": 200,
        "root_seed": 20240601,
        "feasibility": True,
        "chunk_size": 5,
    }


def _ablation() -> dict[str, Any]:
    return {
        "id": "ablation-v1",
        "description": "From CUB, add one ingredient at a time up to PCA (proposed Nussbaum, IBLF, integral "
        "terms, integrable sigma), on the four fault patterns of paper-v1",
        "scenario": "paper-v1",
        "controllers": [
            "cub",
            {"name": "cub+nussbaum", "base": "cub", "nussbaum": "proposed"},
            {"name": "cub+nussbaum+iblf", "base": "cub", "nussbaum": "proposed", "barrier": "iblf"},
            {"name": "cub+nussbaum+iblf+integral", "base": "cub", "nussbaum": "proposed", "barrier": "iblf",
             "integral": True},
            "pca",
        ],
        "signs": {"mode": "faults"},
        "samples": 4,
        "chunk_size": 1,
    }  # fmt: skip


def _repro(make: Callable[[], dict[str, Any]]) -> Callable[[], dict[str, Any]]:
    """The same plan with the reproduction configuration (D24 b): scenario paper-repro-v1, *-repro presets."""

    def variant() -> dict[str, Any]:
        t = make()
        t["id"] = t["id"].replace("-v1", "-repro-v1")
        t["description"] = t["description"].replace("paper-v1", "paper-repro-v1") + "; reproduction configuration"
        t["scenario"] = "paper-repro-v1"
        ctrl: list[Any] = []
        for c in t["controllers"]:
            if isinstance(c, str):
                ctrl.append(f"{c}-repro")
            else:
                ctrl.append({**c, "name": f"{c['name']}-repro", "base": f"{c['base']}-repro"})
        t["controllers"] = ctrl
        return t

    return variant


BUILTIN_PLANS: dict[str, Callable[[], dict[str, Any]]] = {
    "signs-full-v1": _signs_full,
    "signs-design-v1": _signs_design,
    "mc-uncertainty-v1": _mc,
    "ablation-v1": _ablation,
    "signs-full-repro-v1": _repro(_signs_full),
    "signs-design-repro-v1": _repro(_signs_design),
    "mc-uncertainty-repro-v1": _repro(_mc),
    "ablation-repro-v1": _repro(_ablation),
}
