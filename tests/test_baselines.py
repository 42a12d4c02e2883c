"""The baselines of the comparisons: known-direction CUB and PCA, the tuned CUB and CCB presets.

Known-direction control is checked against what must hold by construction: told the vehicle's signs as flown,
CUB flies the same closed loop whichever actuators are reversed (a reversed actuator and a reversed command
cancel), and on the unfaulted vehicle it is CUB with the nominal signs.
"""

from __future__ import annotations

import numpy as np
import pytest

from hfvlab.control.presets import preset
from hfvlab.errors import InputError
from hfvlab.scenarios import scenario
from hfvlab.sim.setup import build, scenario_parts
from hfvlab.sim.simulate import run

PATTERNS = [(False, False), (True, False), (False, True), (True, True)]


def _faulted(phi: bool, de: bool, horizon: float = 3.0):
    sc = scenario("paper-repro-v1").with_simulation(horizon_s=horizon)
    return sc.replace(faults=sc.faults.__class__(Phi_reversed=phi, de_reversed=de, t_s=0.0))


@pytest.mark.parametrize(("phi", "de"), PATTERNS)
def test_true_signs_are_the_nominal_ones_with_the_faults_applied(phi, de):
    parts = scenario_parts(_faulted(phi, de))
    s = list(parts.nominal_signs)
    s[0] *= -1 if phi else 1
    s[3] *= -1 if de else 1
    assert parts.context.true_signs == tuple(s)
    cl = build(_faulted(phi, de), preset("cub").with_options(nominal_signs="true"))
    assert tuple(cl.resolved.signs) == tuple(s)


@pytest.mark.parametrize("name", ["cub-known", "pca-known"])
def test_known_direction_control_flies_the_same_loop_in_every_pattern(name):
    """The applied inputs and the states are the same to the last bit in the four fault patterns."""
    cfg = preset(name)
    runs = [run(build(_faulted(phi, de), cfg)) for phi, de in PATTERNS]
    ref = runs[0]
    for r in runs[1:]:
        assert r.status == ref.status and np.array_equal(r.t, ref.t)
        for name in ("V", "h", "gamma", "alpha", "Q", "Phi", "de"):
            assert np.array_equal(r[name], ref[name]), name
    # while CUB with the nominal signs flies a different (reversed) loop once an actuator is reversed
    nominal = run(build(_faulted(True, True), cfg.with_options(nominal_signs="auto")))
    assert not np.array_equal(nominal["de"][: ref.t.size], ref["de"][: nominal.t.size])


def test_cub_repro_is_known_direction_cub_with_the_nominal_signs():
    known, cub = preset("cub-known"), preset("cub-repro")
    assert known.nominal_signs == "true" and cub.nominal_signs == "auto"
    assert known.with_options(name=cub.name, description=cub.description, nominal_signs="auto") == cub
    a, b = run(build(_faulted(False, False), known)), run(build(_faulted(False, False), cub))
    assert np.array_equal(a.states, b.states)


def test_nominal_signs_accepts_auto_true_or_four_signs():
    with pytest.raises(InputError, match=r"nominal_signs = 'known': accepted \"auto\", \"true\""):
        preset("cub").with_options(nominal_signs="known")
    with pytest.raises(InputError, match="nominal_signs"):
        preset("cub").with_options(nominal_signs=(1, 1, 2, -1))


# ---- the comparison rules on rows whose answer is known ---------------------------------------------------------
def _rows():
    import pandas as pd

    def row(c, pattern, ok, **m):
        base = {"IAE_V": 1.0, "IAE_h": 10.0, "RMSE_V": 0.1, "RMSE_h": 1.0, "MACA_Phi": 0.2, "MACA_Phi_rate": 0.01,
                "MACA_de_deg": 5.0, "MACA_de_rate_deg": 1.0}  # fmt: skip
        return {"controller": c, "pattern": pattern, "ok": ok, "t_end_s": 400.0 if ok else 3.0, **base, **m}

    climb, hold = "climb (Section V)", "hold"
    return pd.DataFrame([
        row("cub-known", f"Phi+ de+ {climb}", True), row("pca-repro", f"Phi+ de+ {climb}", True, IAE_h=30.0),
        row("cub-known", f"Phi- de- {climb}", True), row("pca-repro", f"Phi- de- {climb}", False),
        row("cub-known", f"Phi+ de+ {hold}", False), row("pca-repro", f"Phi+ de+ {hold}", True),
        row("ccb-repro", f"Phi+ de+ {climb}", True, MACA_Phi=0.4, MACA_de_deg=2.5),
        row("ccb-repro", f"Phi- de- {climb}", True),
    ])  # fmt: skip


def test_price_rows_compare_only_whole_flights():
    from hfvlab.reproduction.baselines import price_rows

    rows = {(r[0], r[1]): r for r in price_rows(_rows(), ["pca-repro"])}
    assert rows[("Phi+ de+", "pca-repro")][4] == "30 (3x)"  # IAE_h 30 against known-direction CUB's 10
    assert rows[("Phi- de-", "pca-repro")][2].startswith("ended at") and rows[("Phi- de-", "pca-repro")][3] == "-"


def test_uncovered_lists_what_pca_flies_and_known_direction_cub_does_not():
    from hfvlab.reproduction.baselines import uncovered

    assert uncovered(_rows(), "pca-repro") == ["Phi+ de+ hold"]


def test_effort_ratios_use_the_flights_both_flew():
    from hfvlab.reproduction.baselines import effort_ratios

    r = effort_ratios(_rows(), "pca-repro", "ccb-repro")
    assert r["common"] == 1 and r["median"]["MACA_Phi"] == pytest.approx(0.5) and r["median"]["MACA_de_deg"] == 2.0


def test_pca_known_is_pca_search_told_the_signs():
    """The same gains and initial magnitudes: only the Nussbaum functions and the search are replaced by the signs."""
    known, search = preset("pca-known"), preset("pca-search")
    assert known.gains == search.gains and known.nussbaum_magnitude == search.nussbaum_magnitude
    cl = build(_faulted(True, True), known)
    assert np.array_equal(cl.resolved.nussbaum_scale, np.array(search.nussbaum_magnitude))
