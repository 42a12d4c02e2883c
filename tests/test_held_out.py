"""The held-out verdict (``hfvlab.reproduction.directions.held_out``): counts on three denominators, the per-pattern
rule, the pooled target and the constraints over every run, checked on sets whose outcome is known by construction;
and the held-out plans of the reproduction are the committed example plans' draws."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from hfvlab.reproduction.directions import HELD_OUT_TARGET, box_exits, chance_rule_holds, held_out, wilson

PATTERNS = ("Phi+ de+", "Phi+ de-", "Phi- de+", "Phi- de-")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _set(n: int, lost: set[int], unflyable: set[int], infeasible: set[int], ablation_lost: set[int]) -> pd.DataFrame:
    """n draws, pattern i mod 4; the judged controller loses ``lost``, the told one ``unflyable``."""
    rows = []
    for i in range(n):
        for c, bad in (("me", lost), ("told", unflyable), ("without", ablation_lost)):
            ok = i not in bad
            rows.append({"sample": i, "controller": c, "pattern": PATTERNS[i % 4], "ok": ok,
                         "status": "OK" if ok else ("STEP_SIZE" if (c, i) == ("me", 7) else "CONSTRAINT_VIOLATED"),
                         "feasible": i not in infeasible})  # fmt: skip
    return pd.DataFrame(rows)


def test_counts_rule_and_constraints_on_a_known_set():
    # 40 draws: the told controller loses 0-3 (one per pattern), the judged one 0-3 too and 4 (flyable, pattern 0) and
    # 7 (ended by the integrator, not a box); infeasible 0-7
    a = _set(40, lost={0, 1, 2, 3, 4, 7}, unflyable={0, 1, 2, 3}, infeasible=set(range(8)), ablation_lost={4, 5, 6})
    b = _set(40, lost=set(), unflyable=set(), infeasible=set(), ablation_lost=set())
    h = held_out({"a": a, "b": b}, "me", "told")
    assert h.rows[0][:5] == ["a", 40, "34/40", "34/36", "32/32"]
    # pattern 0 has 9 flyable draws (4, 8, ..., 36), of which 4 is lost: 8/9 = 88.9 % < 95 %
    assert h.rows[0][5].startswith("Phi+ de+ 8/9") and h.rows[0][6] == "no"
    assert h.rows[0][7] == "without: 33/36"
    assert h.rows[1][2:7] == ["40/40", "40/40", "40/40", "Phi+ de+ 10/10 (100 %)", "yes"]
    assert h.pooled == {"all": (74, 80), "flyable": (74, 76), "feasible": (72, 72)}
    # runs that left a box: 0-4 of set a (draw 7 ended otherwise); of them only 4 is flyable
    assert h.left_box == (5, 1, 80)
    assert h.pattern_sizes == [9, 9, 9, 9, 10, 10, 10, 10]


def test_box_exits_count_every_run_on_a_covered_draw():
    """Covered = feasible, or flown by the told controller where it was flown; a run ended by the integrator left no
    box; a set without the judged controller is not counted."""
    # set a: draws 0-7 infeasible, 0-3 not flown by the told controller: covered are 4-39 (36 runs); of the judged
    # controller's box exits 0-4, only 4 is covered (7 ended by the integrator)
    a = _set(40, lost={0, 1, 2, 3, 4, 7}, unflyable={0, 1, 2, 3}, infeasible=set(range(8)), ablation_lost={4, 5, 6})
    # set c: no told controller; infeasible 0-9 (not covered), the judged one leaves a box on 5 and 12: only 12 counts
    c = _set(20, lost={5, 12}, unflyable=set(), infeasible=set(range(10)), ablation_lost=set())
    c = c[c["controller"] != "told"]
    other = c.assign(controller="someone else")
    assert box_exits({"a": a, "c": c, "other": other}, "me", "told") == (2, 36 + 10, 60, ["a", "c"])
    # the infeasible draws a told controller flies are covered: set a with draws 4-7 feasible changes nothing (4-7
    # were covered already), with 0-3 flown by the told controller adds them (and their exits)
    a2 = _set(40, lost={0, 1, 2, 3, 4, 7}, unflyable=set(), infeasible=set(range(8)), ablation_lost=set())
    assert box_exits({"a": a2}, "me", "told")[:2] == (5, 40)


def test_the_pooled_target_is_the_rate_and_its_lower_bound():
    # 600 of 600 flyable meets it; 594/600 (99.0 %) has its Wilson lower bound below 98 %
    full = _set(600, set(), set(), set(), set())
    assert held_out({"s": full}, "me", "told").target_met()
    some = _set(600, lost=set(range(0, 600, 100)), unflyable=set(), infeasible=set(), ablation_lost=set())
    h = held_out({"s": some}, "me", "told")
    k, n = h.pooled["flyable"]
    assert (k, n) == (594, 600) and k / n >= HELD_OUT_TARGET[0] and wilson(k, n)[0] < HELD_OUT_TARGET[1]
    assert not h.target_met()
    at, lo, hi = h.chance()
    assert at == pytest.approx(chance_rule_holds(0.99, [150] * 4))
    assert lo < at < hi


@pytest.mark.parametrize("which", ["unwound", "stop"])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_reproductions_held_out_plans_fly_the_committed_examples_draws(which, k):
    from hfvlab.campaigns.plan import load_plan

    ours, committed = load_plan(f"heldout-{which}-{k}"), load_plan(EXAMPLES / f"heldout_{which}_{k}.toml")
    assert ours.root_seed == committed.root_seed and ours.samples == committed.samples
    for i in (0, 101, 199):
        a, b = ours.sample(i), committed.sample(i)
        assert (a.pattern, a.uncertainty_seed) == (b.pattern, b.uncertainty_seed)
        assert a.scenario.replace(id=b.scenario.id) == b.scenario
    names = [c.name for c in ours.controllers]
    assert names[0] == "pca-guarded" and names[2] == "pca-known-unwound"


def test_the_committed_held_out_tables_give_what_the_docs_and_readme_say():
    """The pooled numbers quoted in README.md and docs/reproduction.md are those of the committed tables."""
    from hfvlab.campaigns.builtin import HELD_OUT, KNOWN_UNWOUND
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction.record import record_file

    frames = {pid: pd.read_parquet(record_file(load_plan(pid))) for pid in HELD_OUT}
    h = held_out(frames, "pca-guarded", KNOWN_UNWOUND["name"])
    k, n = h.pooled["flyable"]
    assert (k, n) == (711, 712) and h.target_met()
    assert h.pooled["feasible"] == (472, 481) and h.pooled["all"] == (725, 1200)
    assert all(r[6] == "yes" for r in h.rows)
    root = Path(__file__).resolve().parents[1]
    assert "711 of 712 flyable draws" in (root / "docs" / "reproduction.md").read_text()
    assert "711 of\n  the 712 draws" in (root / "README.md").read_text()


def test_the_committed_monte_carlo_tables_give_the_constraint_counts_the_docs_and_readme_say():
    """"Constraints never violated" over every committed Monte Carlo run on a covered draw: the counts quoted in
    README.md and docs/reproduction.md, and the verdict each gets by the stated rule."""
    from hfvlab.campaigns.builtin import BUILTIN_PLANS, KNOWN_UNWOUND
    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction.record import record_file
    from hfvlab.reproduction.reproduce import CAMPAIGNS
    from hfvlab.reproduction.verdicts import CONSTRAINTS_PARTLY

    plans = {pid: load_plan(pid) for ids in CAMPAIGNS.values() for pid in ids if pid in BUILTIN_PLANS}
    frames = {pid: pd.read_parquet(record_file(p)) for pid, p in plans.items() if p.uncertainty == "uniform"}
    got = {c: box_exits(frames, c, KNOWN_UNWOUND["name"])[:2] for c in ("pca-repro", "pca-search", "pca-guarded")}
    assert got == {"pca-repro": (79, 159), "pca-search": (26, 256), "pca-guarded": (11, 886)}
    assert [wilson(n - k, n)[0] >= CONSTRAINTS_PARTLY for k, n in got.values()] == [False, False, True]
    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    assert "(79 of 159 runs left a box) | not reproduced (26 of 256) | partly (**11 of 886**)" in readme
    assert "`pca-guarded` **11 of 886**" in (root / "docs" / "reproduction.md").read_text()
