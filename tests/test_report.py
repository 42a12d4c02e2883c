"""Verdict logic and Table I writer on synthetic results with known answers; the reproduce command."""

from __future__ import annotations

import csv
import math
import re

import pytest

from hfvlab.reproduction.directions import wilson
from hfvlab.reproduction.verdicts import (
    CONSTRAINTS_PARTLY,
    NOT_REPRODUCED,
    PAPER_TABLE_I,
    PARTLY,
    REPRODUCED,
    RunSummary,
    verdict_bounded,
    verdict_constraints,
    verdict_cub_fails,
    verdict_effort,
    verdict_fig7,
    verdict_signs,
    verdict_zero_error,
    write_table1,
)

EFFORT = {"MACA_Phi": 0.4, "MACA_Phi_rate": 0.01, "MACA_de_deg": 12.0, "MACA_de_rate_deg": 0.1}


def run(label="pca", status="OK", t_end=400.0, early=(1.0, 10.0), late=(0.01, 0.5), settle=None, margin=0.1,
        metrics=None, rates=None):  # fmt: skip
    return RunSummary(label=label, status=status, t_end_s=t_end, horizon_s=400.0,
                      failure="" if status == "OK" else f"{label} failed", worst_margin=margin,
                      tail_early={"V": early[0], "h": early[1]}, tail_late={"V": late[0], "h": late[1]},
                      settle=settle if settle is not None else {"omega": 0.0, "Psi": 0.01, "W": 0.0, "Ups": 0.0},
                      peak_abs_omega=0.7, metrics=metrics or dict(EFFORT),
                      rates=rates if rates is not None else {"MACA_Phi_rate_w": 0.01, "MACA_de_rate_deg_w": 0.1})  # fmt: skip


def test_zero_error_verdicts():
    """The rule of ZERO_ERROR_TARGET: the last eighth's RMS against the paper's Table I RMSE of PCA, on the disturbed
    run; the undisturbed run is quoted, never judged."""
    tv, th = PAPER_TABLE_I["PCA"]["RMSE_V"], 0.1
    assert verdict_zero_error(run(late=(tv, th))).level == REPRODUCED
    assert verdict_zero_error(run(status="CONSTRAINT_VIOLATED", t_end=0.2)).level == NOT_REPRODUCED
    # just above the target in one channel: partly, up to ten times it
    assert verdict_zero_error(run(late=(tv, 1.01 * th))).level == PARTLY
    assert verdict_zero_error(run(late=(10 * tv, 10 * th))).level == PARTLY
    assert verdict_zero_error(run(late=(tv, 10.01 * th))).level == NOT_REPRODUCED
    # shrinking a thousandfold is not zero error when it ends at 2 ft
    assert verdict_zero_error(run(early=(10.0, 2000.0), late=(0.001, 2.0))).level == NOT_REPRODUCED
    # an undisturbed run that converges does not lift the verdict, and the evidence quotes it
    v = verdict_zero_error(run(late=(0.02, 2.0)), undisturbed=run(label="undisturbed", late=(0.0, 0.0)))
    assert v.level == NOT_REPRODUCED and "without the disturbances (undisturbed)" in v.evidence


def test_constraint_verdicts_judge_every_monte_carlo_run():
    """Never is judged over the paper's flight and the covered Monte Carlo runs: none out, reproduced; the share
    inside with its Wilson lower bound at 95 %, partly; one flight alone cannot show never."""
    assert verdict_constraints(run(), (0, 100)).level == REPRODUCED
    assert verdict_constraints(run(status="CONSTRAINT_VIOLATED", t_end=3.0), (0, 100)).level == NOT_REPRODUCED
    assert verdict_constraints(run(margin=-0.01), (0, 100)).level == NOT_REPRODUCED
    assert verdict_constraints(run()).level == PARTLY
    assert verdict_constraints(run(), (0, 0)).level == PARTLY
    # 1 of 712 out: 99.86 %, lower bound 99.2 %: partly; 11 of 886: lower bound 97.8 %: partly
    v = verdict_constraints(run(), (1, 712), "heldout-a, heldout-b")
    assert v.level == PARTLY and "712 Monte Carlo runs" in v.evidence and "(heldout-a, heldout-b)" in v.evidence
    assert verdict_constraints(run(), (11, 886)).level == PARTLY
    # the boundary of the rule, found independently: the largest k out of 200 whose share inside keeps the bound
    k = max(j for j in range(200) if wilson(200 - j, 200)[0] >= CONSTRAINTS_PARTLY)
    assert verdict_constraints(run(), (k, 200)).level == PARTLY
    assert verdict_constraints(run(), (k + 1, 200)).level == NOT_REPRODUCED
    assert verdict_constraints(run(), (79, 159)).level == NOT_REPRODUCED


def test_boundedness_verdicts():
    assert verdict_bounded(run()).level == REPRODUCED
    v = verdict_bounded(run(settle={"omega": 0.0, "Psi": 0.4, "W": 0.0, "Ups": 0.2}))
    assert v.level == PARTLY and "Psi 40%" in v.evidence and "Ups 20%" in v.evidence
    assert verdict_bounded(run(status="NUSSBAUM_OVERFLOW", t_end=5.0)).level == NOT_REPRODUCED


def test_cub_effort_fig7_and_sign_verdicts():
    cub_fail = run("cub", status="DIVERGED", t_end=1.0)
    assert verdict_cub_fails(cub_fail, run()).level == REPRODUCED
    assert verdict_cub_fails(cub_fail, run(status="CONSTRAINT_VIOLATED", t_end=0.2)).level == PARTLY
    assert verdict_cub_fails(run("cub"), run()).level == NOT_REPRODUCED
    # a CUB that fails where its nominal signs are right says nothing about the directions
    v = verdict_cub_fails(cub_fail, run(), cub_unfaulted=run("cub unfaulted", status="DIVERGED", t_end=3.2))
    assert v.level == PARTLY and "unfaulted vehicle too" in v.evidence
    assert verdict_cub_fails(cub_fail, run(), cub_unfaulted=run("cub unfaulted")).level == REPRODUCED
    # on the paper's scenario: Table I's amplitudes, and the rates of the inputs' 0.1 s means in place of the rates
    half = {"MACA_Phi_rate_w": 0.005, "MACA_de_rate_deg_w": 0.05}
    less = {k: v * 0.5 for k, v in EFFORT.items()}
    assert verdict_effort(run(metrics=less, rates=half), run("ccb")).level == REPRODUCED
    # Table I's own rates lower, the step-independent ones not: the rates are not counted as lower
    assert verdict_effort(run(metrics=less), run("ccb")).level == PARTLY
    mixed = dict(less, MACA_Phi=1.0)
    assert verdict_effort(run(metrics=mixed, rates=half), run("ccb")).level == PARTLY
    assert verdict_effort(run(), run("ccb", status="NUSSBAUM_OVERFLOW", t_end=1.5)).level == NOT_REPRODUCED
    more = {k: v * 2 for k, v in EFFORT.items()}
    assert verdict_effort(run(metrics=more, rates={k: 2 * v for k, v in half.items()}), run("ccb")).level == \
        NOT_REPRODUCED
    # no common flight on the paper's scenario: the suite's common flights decide, by their median ratios, the rates
    # only where shown converged in the step
    ccb_fail = run("ccb", status="NUSSBAUM_OVERFLOW", t_end=1.5)
    conv = {"MACA_Phi_rate": 0.5, "MACA_de_rate_deg": 0.5}
    below = {"common": 6, "median": {k: 0.5 for k in EFFORT}, "converged": conv}
    assert verdict_effort(run(), ccb_fail, below).level == REPRODUCED
    assert verdict_effort(run(), ccb_fail, dict(below, converged={})).level == PARTLY  # rates not shown converged
    assert verdict_effort(run(), ccb_fail, dict(below, median=dict(below["median"], MACA_Phi=2.0))).level == PARTLY
    assert verdict_effort(run(), ccb_fail, {"common": 0, "median": {}}).level == NOT_REPRODUCED
    # amplitudes at the trim (equal within 1 %, as in the paper's own Table I) and lower converged rates: partly
    trim = {"common": 13, "median": {"MACA_Phi": 1.00004, "MACA_Phi_rate": 0.39, "MACA_de_deg": 0.9999,
                                     "MACA_de_rate_deg": 0.28},
            "converged": {"MACA_Phi_rate": 0.39, "MACA_de_rate_deg": 0.28}}  # fmt: skip
    assert verdict_effort(run(), ccb_fail, trim).level == PARTLY
    equal = {"common": 13, "median": {k: 1.005 for k in EFFORT}, "converged": {k: 1.005 for k in conv}}
    assert verdict_effort(run(), ccb_fail, equal).level == NOT_REPRODUCED
    fail = run("case1", status="CONSTRAINT_VIOLATED", t_end=0.04)
    assert verdict_fig7(run("case1"), run("case2")).level == REPRODUCED
    assert verdict_fig7(fail, run("case2")).level == PARTLY
    assert verdict_fig7(fail, fail).level == NOT_REPRODUCED
    all_ok = {"pca": {f"p{i}": 100.0 for i in range(16)}, "ccb": {f"p{i}": 0.0 for i in range(16)}}
    assert verdict_signs(all_ok, "pca", "ccb").level == REPRODUCED
    some = {"pca": {"a": 100.0, "b": 0.0}, "ccb": {"a": 0.0, "b": 0.0}}
    assert verdict_signs(some, "pca", "ccb").level == PARTLY
    assert verdict_signs({"pca": {"a": 50.0}}, "pca", "ccb").level == NOT_REPRODUCED
    # infeasible patterns do not count against the controller
    v = verdict_signs(some, "pca", "ccb", feasible={"a": True, "b": False})
    assert v.level == REPRODUCED and "1 patterns are infeasible" in v.evidence


def test_table1_writer(tmp_path):
    rows = [{"configuration": "as printed", "controller": "pca", "status": "CONSTRAINT_VIOLATED", "t_end_s": 0.177,
             **{k: 1.0 + i for i, k in enumerate(PAPER_TABLE_I["PCA"])}}]  # fmt: skip
    csv_path, md_path = write_table1(rows, tmp_path)
    with csv_path.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 4 and {r["source"] for r in table} == {"hfvlab", "paper"}
    paper_pca = next(r for r in table if r["source"] == "paper" and r["controller"] == "pca")
    assert float(paper_pca["IAE_h"]) == 18.1901 and float(paper_pca["ITAE_h"]) == 1220.0
    ours = table[0]
    assert float(ours["IAE_V"]) == 1.0 and ours["status"] == "CONSTRAINT_VIOLATED"
    md = md_path.read_text()
    assert md.count("\n|") == 6 and "paper (Table I)" in md  # header, rule, ours, three paper rows


HORIZON = 5.0
"""The horizon [s] of the test's reproduction: long enough that the configurations differ (as printed, every run
ends within 2 s; pca-repro loses Case 1 at 0.05 s; the extensions fly both cases)."""
MC = 2
"""Samples of its Monte Carlo plans."""

LEVELS = ("reproduced", "partly", "not reproduced")


def _md_table(md: str, first_header: str) -> list[list[str]]:
    """The rows (header first) of the Markdown table of ``md`` whose header starts with ``| first_header |``."""
    lines = md.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(f"| {first_header} |"))
    rows = []
    for ln in lines[i:]:
        if not ln.startswith("|"):
            break
        if not ln.startswith("|---"):
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", ln.strip())[1:-1]])
    return rows


def _slug(text: str) -> str:
    """GitHub's anchor of a heading (lower case; letters, digits, spaces, hyphens and underscores kept; spaces to
    hyphens), written here from its definition rather than taken from the writer."""
    text = re.sub(r"\[([^\]]+)\]\([^)]+\)", r"\1", text).replace("`", "").replace("**", "")
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def _md_anchors(md: str) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for m in re.finditer(r"^#+ (.+)$", md, re.M):
        base = _slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def _rms_last_eighth(res, name):
    """RMS of a recorded error over the last eighth of the horizon, trapezoidal (NaN when not flown)."""
    import numpy as np

    T = float(res.meta["horizon_s"])
    if res.t_end_s < T - 1e-9:
        return math.nan
    m = res.t >= T - T / 8
    t, y = res.t[m], np.asarray(res[name])[m]
    return float(np.sqrt(np.sum(0.5 * (y[1:] ** 2 + y[:-1] ** 2) * np.diff(t)) / (t[-1] - t[0])))


def _expected_levels(fly, fault_free):
    """The verdicts of the claims that follow from whole flights, by the rules the report states, from flights made
    here (not the report's): per configuration, the PCA preset's Section V run, its Fig. 7 cases, and CUB on the
    faulted and the unfaulted vehicle."""
    from hfvlab.reproduction.verdicts import ZERO_ERROR_PARTLY, ZERO_ERROR_TARGET

    out = {}
    for conf, (sc, case1, case2, pca, cub) in {
        "as printed": ("paper-v1", "paper-case1-v1", "paper-case2-v1", "pca", "cub"),
        "reproduction": ("paper-repro-v1", "paper-repro-case1-v1", "paper-repro-case2-v1", "pca-repro", "cub-repro"),
        "extension": ("paper-repro-v1", "paper-repro-case1-v1", "paper-repro-case2-v1", "pca-search", "cub-repro"),
        "recommended": ("paper-repro-v1", "paper-repro-case1-v1", "paper-repro-case2-v1", "pca-guarded",
                        "cub-repro"),
    }.items():  # fmt: skip
        p, c1, c2, u, u0 = fly(sc, pca), fly(case1, pca), fly(case2, pca), fly(sc, cub), fault_free(sc, cub)
        inside = p.ok and min(min(v["lower"], v["upper"]) for v in p.margins.values()) > 0
        n7 = int(c1.ok) + int(c2.ok)
        ev, eh = _rms_last_eighth(p, "e_V"), _rms_last_eighth(p, "e_h")
        tv, th = ZERO_ERROR_TARGET["V"], ZERO_ERROR_TARGET["h"]
        zero = ("not reproduced" if not p.ok else "reproduced" if ev <= tv and eh <= th else "partly"
                if ev <= ZERO_ERROR_PARTLY * tv and eh <= ZERO_ERROR_PARTLY * th else "not reproduced")  # fmt: skip
        cubv = "not reproduced" if u.ok else "reproduced" if u0.ok and p.ok else "partly"
        out[conf] = {"inside": inside, "fig7": LEVELS[2 - n7], "zero": zero, "cub": cubv}
    return out


@pytest.mark.slow
def test_reproduce_writes_every_artefact(tmp_path, capsys, monkeypatch):
    """``hfvlab reproduce`` (shortened) writes every artefact, and what its report claims is what flights made here
    show: the verdicts that follow from whole flights (constraints, Fig. 7, zero error, CUB) against the stated rules
    applied to independent flights of each configuration; the sign-pattern verdict against the campaign rows counted
    here; the direction-case table's cells against the campaign rows counted here, and the title-claim verdict
    against that table; Table I (table1.csv and the report's table) against
    independent flights of each preset, to 1e-9 (the report's 4 digits); the summary names the recommended preset,
    which has its own verdict column; every link resolves; each caption and each claim is written once; the
    per-campaign sections are in the appendix; a second call flies nothing."""
    import json

    import hfvlab.reproduction.report as rr
    from hfvlab.cli import main
    from hfvlab.control.presets import RECOMMENDED, preset
    from hfvlab.metrics import METRIC_KEYS
    from hfvlab.reproduction.reproduce import CAMPAIGNS, Flying, _plan
    from hfvlab.scenarios.registry import scenario
    from hfvlab.scenarios.scenario import Faults
    from hfvlab.sim.simulate import simulate

    out = tmp_path / "r"
    assert main(["reproduce", "--horizon", f"{HORIZON:g}", "--mc-samples", str(MC), "--out", str(out)]) == 0
    cap = capsys.readouterr()
    assert "verdicts (as printed, reproduction, extension, recommended):" in cap.out and "| Zero-error tracking" in cap.out
    assert "campaigns, as printed: failed_runs counts" in cap.err and "compiling" not in cap.out
    for name in ("fig4", "fig5", "fig6", "fig7", "failures", "fig4_as_printed", "fig7_as_printed", "fig5_extension",
                 "fig7_extension", "directions_pareto", "directions_windows", "search_histories"):  # fmt: skip
        assert (out / f"{name}.png").stat().st_size > 10_000 and (out / f"{name}.pdf").exists()
    for name in ("table1.csv", "table1.md", "report.md", "report.html", "report-appendix.md", "report-appendix.html",
                 "timings.json"):  # fmt: skip
        assert (out / name).exists()
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    app_md, app_page = (out / "report-appendix.md").read_text(), (out / "report-appendix.html").read_text()

    # ---- independent flights of every configuration at the same horizon
    flown = {}

    def fly(sid, name):
        if (sid, name) not in flown:
            flown[(sid, name)] = simulate(scenario(sid).with_simulation(horizon_s=HORIZON), preset(name))
        return flown[(sid, name)]

    def fault_free(sid, name):
        sc = scenario(sid).with_simulation(horizon_s=HORIZON)
        return simulate(sc.replace(faults=Faults(Phi_reversed=False, de_reversed=False, t_s=sc.faults.t_s)),
                        preset(name))  # fmt: skip

    # ---- the verdict table: one column per configuration, the recommended preset's among them
    verdicts = _md_table(md, "claim")
    head = verdicts[0]
    confs = ["as printed", "reproduction", "extension", "recommended"]
    assert head == ["claim", "as printed (`pca`)", "reproduction (`pca-repro`)", "extension (`pca-search`)",
                    f"recommended (`{RECOMMENDED}`)"]  # fmt: skip
    claims = {k: text for k, text in rr.CLAIMS}
    table = {next(k for k, t in claims.items() if row[0] == t): dict(zip(confs, row[1:], strict=True))
             for row in verdicts[1:]}  # fmt: skip
    assert set(table) == set(claims) and all(v in LEVELS for row in table.values() for v in row.values())
    expected = _expected_levels(fly, fault_free)
    for conf in confs:
        for key, level in expected[conf].items():
            if key != "inside":
                assert table[key][conf] == level, (key, conf, table[key][conf], level)
    # configurations that differ at this horizon: a column written for another configuration would show
    assert {table["box"]["as printed"], table["fig7"]["reproduction"]} == {"not reproduced", "partly"}

    # ---- the direction-case table against the campaign rows counted here; the title claim against it
    cases = _md_table(md, "case")
    ctrls = cases[0][1:]
    assert RECOMMENDED in ctrls and cases[-1][0] == "every case"
    rows = {r[0]: dict(zip(ctrls, r[1:], strict=True)) for r in cases[1:-1]}

    def campaign(pid):
        return Flying(out / "campaigns", serial=True).fly(_plan(pid, HORIZON, MC)).load()

    # ---- constraints never violated: the flight, and every Monte Carlo run counted here on a covered draw (feasible,
    # or flown inside every box by the told controller where it was flown)
    from hfvlab.campaigns.builtin import KNOWN_UNWOUND

    mc = [pid for pids in CAMPAIGNS.values() for pid in pids if _plan(pid, HORIZON, MC).uncertainty == "uniform"]
    assert {"mc-uncertainty-v1", "mc-directions-v1", "heldout-stop-1"} <= set(mc)
    for conf, name in (("as printed", "pca"), ("reproduction", "pca-repro"), ("extension", "pca-search"),
                       ("recommended", RECOMMENDED)):  # fmt: skip
        left = covered = 0
        for pid in mc:
            rows_ = campaign(pid).to_dict("records")
            told = {r["sample"] for r in rows_ if r["controller"] == KNOWN_UNWOUND["name"] and bool(r["ok"])}
            for r in rows_:
                if r["controller"] == name and (bool(r["feasible"]) or r["sample"] in told):
                    covered += 1
                    left += r["status"] == "CONSTRAINT_VIOLATED"
        want = ("not reproduced" if not expected[conf]["inside"] else "partly" if covered == 0 else
                "reproduced" if left == 0 else "partly" if wilson(covered - left, covered)[0] >= 0.95 else
                "not reproduced")  # fmt: skip
        assert table["box"][conf] == want, (conf, covered, left, table["box"][conf])

    d = campaign("directions-v1")
    checked = 0
    for case, text in rows.items():
        if case.startswith("4 fault patterns, "):
            part = {"paper-repro-v1's draw": "draw 1", "no uncertainty": "nominal"}[case.split(", ")[1]]
            omega = "+0.05" if "+0.05" in case else "-0.05"
            sub = d[d["pattern"].str.contains(f"{part}, omega\\(0\\) = \\{omega}")]
        elif case.startswith("manoeuvre suite"):
            sub = campaign("manoeuvres-v1")
            sub = sub[sub["feasible"].astype(bool)]
        else:
            continue
        for c in ctrls:
            g = sub[sub["controller"] == c]
            n, k = len(g), int(g["ok"].astype(bool).sum())
            assert n > 0 and text[c] == ("pass " if k == n else "FAIL ") + f"{k}/{n}", (case, c, text[c], k, n)
            checked += 1
    assert checked >= 5 * len(ctrls)
    passed = {c: sum(r[c].startswith("pass ") for r in rows.values()) for c in ctrls}
    for conf, name in (("reproduction", "pca-repro"), ("extension", "pca-search"), ("recommended", RECOMMENDED)):
        want = "reproduced" if passed[name] == len(rows) else "partly" if passed[name] else "not reproduced"
        assert table["directions"][conf] == want, (conf, passed[name])
    assert cases[-1][1:] == [("yes" if passed[c] == len(rows) else f"no ({passed[c]}/{len(rows)} cases)")
                             for c in ctrls]  # fmt: skip
    for conf, pid, name in (("as printed", "signs-design-v1", "pca"), ("reproduction", "signs-design-repro-v1", "pca-repro"),
                            ("extension", "signs-design-directions-v1", "pca-search"),
                            ("recommended", "signs-design-directions-v1", RECOMMENDED)):  # fmt: skip
        g = campaign(pid)
        g = g[(g["controller"] == name) & g["feasible"].astype(bool)]  # patterns a perfect tracker can fly
        flies = g.groupby("pattern")["ok"].agg(lambda x: bool(x.astype(bool).all()))
        want = "reproduced" if len(flies) and flies.all() else "partly" if flies.any() else "not reproduced"
        assert table["signs"][conf] == want, (conf, dict(flies))
    full = campaign("signs-full-v1")
    pca_ok = full[full["controller"] == "pca"]["ok"].astype(bool)
    assert table["directions"]["as printed"] == ("reproduced" if pca_ok.all() else "partly" if pca_ok.any()
                                                 else "not reproduced")  # fmt: skip

    # ---- Table I against independent flights of each preset
    with (out / "table1.csv").open() as fh:
        ours = [r for r in csv.DictReader(fh) if r["source"] == "hfvlab"]
    assert {(r["configuration"], r["controller"]) for r in ours} == {
        ("as printed", "pca"), ("as printed", "ccb"), ("as printed", "cub"),
        ("reproduction", "pca-repro"), ("reproduction", "ccb-repro"), ("reproduction", "cub-repro"),
        ("extension", "pca-search"), ("extension, tracking mechanisms", "pca-track"),
        ("floor (known model, beyond the paper)", "floor-known")}  # fmt: skip
    md_t1 = {(r[1], r[2]): r for r in _md_table(md, "source")[1:] if r[0] == "hfvlab"}
    cols = _md_table(md, "source")[0]
    for r in ours:
        if r["controller"] == "floor-known":  # a plug-in: its row is checked by the floor's own tests
            continue
        sid = "paper-v1" if r["configuration"] == "as printed" else "paper-repro-v1"
        res = fly(sid, r["controller"])
        assert r["status"] == res.status.name and float(r["t_end_s"]) == pytest.approx(res.t_end_s, rel=1e-9)
        shown = md_t1[(r["configuration"], r["controller"])]
        for k in METRIC_KEYS:
            assert float(r[k]) == pytest.approx(res.metrics[k], rel=1e-9), (r["controller"], k)
            cell = shown[cols.index(k)]  # 4 significant digits, "-" for NaN
            assert (math.isnan(res.metrics[k]) if cell == "-" else
                    float(cell) == pytest.approx(res.metrics[k], rel=5.01e-4)), (r["controller"], k, cell)  # fmt: skip

    # ---- the summary, the contents, the links, the captions, the appendix
    heads = re.findall(r"^## (.+)$", md, re.M)
    assert heads[:3] == ["Summary", "Contents", "Verdicts"]
    summary = md.split("## Summary")[1].split("## Contents")[0]
    assert f"**Which controller to fly: `{RECOMMENDED}`**" in summary and "paper-repro-v1" in summary
    anchors, app_anchors = _md_anchors(md), _md_anchors(app_md)
    links = re.findall(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)", md)  # not the figures' ![name](name.png)
    assert len([t for t in links if t.startswith("#")]) >= len(heads) - 1  # the contents link every section
    for target in links:
        path, _, anchor = target.partition("#")
        assert path in ("", "report-appendix.md") and (anchor in (anchors if not path else app_anchors) or not anchor), target
    ids, app_ids = set(re.findall(r' id="([^"]+)"', page)), set(re.findall(r' id="([^"]+)"', app_page))
    assert ids == anchors and app_ids == app_anchors
    for target in re.findall(r'href="([^"]+)"', page):
        path, _, anchor = target.partition("#")
        assert path in ("", "report-appendix.html") and (anchor in (ids if not path else app_ids) or not anchor), target
    assert not re.search(r"""src\s*=\s*["'](?!data:)""", page) and "http://" not in page and "https://" not in page
    assert page.count("data:image/png;base64,") == len(list(out.glob("*.png")))  # every figure, embedded
    for cap in re.findall(r"<figcaption>(.*?)</figcaption>", page):
        assert page.count(cap) == 1
    for text in claims.values():
        assert md.count(text) == 1, text  # the evidence and the rules name a claim by its short name
    for pid in (p for ids_ in CAMPAIGNS.values() for p in ids_):
        assert f"### {pid} (" in app_md and f"### {pid} (" not in md
    assert "## Every single run" in app_md and "[the report](report.md)" in app_md
    for section in ("The unknown directions: every case", "Is the adaptation the mechanism",
                    "Deviations from the printed design", "Better tracking at the same safety",
                    "How a verdict is decided", "The floor: what a controller that knows the vehicle reaches"):  # fmt: skip
        assert section in md

    # ---- a second call reuses every run and campaign (its report is not written again here)
    from hfvlab.reproduction.reproduce import reproduce

    monkeypatch.setattr(rr, "write_reproduction", lambda *a, **k: {})
    reproduce(out, horizon=HORIZON, mc_samples=MC, progress=False, serial=True)  # (no cluster to start for it)
    t = json.loads((out / "timings.json").read_text())
    assert t["cached_runs"] == t["runs"]


def test_a_committed_table_is_reverified_on_a_seeded_sample_and_refused_when_a_checked_row_differs(tmp_path,
                                                                                                   monkeypatch):
    """directions-v1 flown whole and written as its record is, read back through the re-verification, the table of
    the whole plan flown (every column but the wall time); a record that differs on a checked row is refused, with
    the column named."""
    import pandas as pd

    import hfvlab.reproduction.record as rr
    from hfvlab.reproduction.record import Recorded, check_sample, write_record
    from hfvlab.reproduction.reproduce import Flying, _plan, _recheck

    monkeypatch.setattr(rr, "RECORD_DIR", tmp_path / "record")
    plan = _plan("directions-v1", 1.0, None)
    whole = Flying(tmp_path / "campaigns", serial=True).fly(plan).load()
    path = write_record(plan, whole, tmp_path / "record")
    got = _recheck({plan.id: plan}, Flying(tmp_path / "campaigns", serial=True), None)[plan.id]
    assert isinstance(got, Recorded) and got.record.verified and got.path == path
    assert got.record.rows == len(check_sample(plan)) == math.ceil(0.1 * len(whole))
    assert list(got.record.samples) == sorted({i for i, _ in check_sample(plan)})
    cols = [c for c in whole.columns if c not in ("wall_time_s", "cached")]
    pd.testing.assert_frame_equal(whole[cols], got.load()[cols], check_exact=True)
    # a second run re-verifies from the check's kept flights, flying nothing
    import hfvlab.campaigns.run as run_mod

    monkeypatch.setattr(run_mod, "sample_rows", lambda *a, **k: pytest.fail("flew a kept check flight again"))
    again = _recheck({plan.id: plan}, Flying(tmp_path / "campaigns", serial=True), None)[plan.id]
    assert isinstance(again, Recorded) and again.record == got.record
    monkeypatch.undo()
    monkeypatch.setattr(rr, "RECORD_DIR", tmp_path / "record")
    # tamper with a checked row of the record: it is refused
    df = pd.read_parquet(path)
    i, c = check_sample(plan)[0]
    df.loc[(df["sample"] == i) & (df["controller"] == c), "IAE_h"] *= 1.001
    df.to_parquet(path, index=False)
    got = _recheck({plan.id: plan}, Flying(tmp_path / "campaigns", serial=True), None)[plan.id]
    assert not isinstance(got, Recorded) and not got.verified
    assert got.differing == (f"sample {i}, {c}: IAE_h",)


def test_a_plan_without_a_committed_table_for_its_fingerprint_is_not_rechecked(tmp_path, monkeypatch):
    """A table written for the 1 s plan does not stand for the 2 s one: its fingerprint names another file."""
    import hfvlab.reproduction.record as rr
    from hfvlab.reproduction.record import write_record
    from hfvlab.reproduction.reproduce import Flying, _plan, _recheck

    monkeypatch.setattr(rr, "RECORD_DIR", tmp_path / "record")
    short = _plan("directions-v1", 1.0, None)
    write_record(short, Flying(tmp_path / "c", serial=True).fly(short).load(), tmp_path / "record")
    longer = _plan("directions-v1", 2.0, None)
    assert _recheck({longer.id: longer}, Flying(tmp_path / "c", serial=True), None) == {}


@pytest.mark.parametrize("plan_id", ["mc-directions-fresh-v3", "omega-grid-v1", "manoeuvres-v1", "directions-v1",
                                     "pareto-altitude-v1", "signs-design-v1", "long-horizon-v1", "floor-v1"])
def test_the_check_sample_covers_every_controller_and_spreads_its_strata(plan_id):
    """k = min(40, max(2, ceil(10 % of the rows))) distinct (sample, controller) rows, in range, a function of the plan
    alone;
    every controller is checked before any twice, and each controller's rows are spread over the (pattern, variant)
    strata: no stratum is checked more than once more than another of the same controller."""
    import math
    from collections import Counter

    from hfvlab.campaigns.plan import load_plan
    from hfvlab.reproduction.record import CHECK_MAX, CHECK_SHARE, check_sample, strata

    plan = load_plan(plan_id)
    names = [c.name for c in plan.controllers]
    got = check_sample(plan)
    rows = plan.samples * len(names)
    k = min(rows, CHECK_MAX, max(2, math.ceil(CHECK_SHARE * rows)))
    assert len(set(got)) == len(got) == k and all(0 <= i < plan.samples and c in names for i, c in got)
    assert got == check_sample(load_plan(plan_id))
    per_controller = Counter(c for _, c in got)
    assert max(per_controller.values()) - min(per_controller.get(c, 0) for c in names) <= 1
    m = min(strata(plan), plan.samples)
    for c in names:
        per = Counter(i % m for i, cc in got if cc == c)
        assert max(per.values(), default=0) - min(per.get(s, 0) for s in range(m)) <= 1 or len(per) == 0
    # the strata match what the plan's samples fly: samples of one stratum share a pattern label
    labels: dict[int, set] = {}
    for i in range(min(plan.samples, 3 * m)):
        labels.setdefault(i % m, set()).add(plan.sample(i).pattern)
    assert all(len(v) == 1 for v in labels.values())


def test_every_plan_reproduce_flies_has_its_committed_table():
    """Each plan of reproduce and each searched preset's check has a committed table for its fingerprint (else a cold
    run flies it whole), with one row per (sample, controller)."""
    import pandas as pd

    from hfvlab.reproduction.record import record_file
    from hfvlab.reproduction.reproduce import CAMPAIGNS, SEARCHED, _plan, search_plan

    plans = [_plan(pid, None, None) for ids in CAMPAIGNS.values() for pid in ids]
    for plan in plans + [search_plan(name)[0] for name in SEARCHED]:
        pid = plan.id
        path = record_file(plan)
        assert path.exists(), f"{pid}: no data/record/{path.name} (hfvlab reproduce --full writes it)"
        df = pd.read_parquet(path, columns=["sample", "controller"])
        assert len(df) == plan.samples * len(plan.controllers) and not df.duplicated().any()


@pytest.mark.parametrize("plan_id", ["signs-full-v1", "ablation-v1", "directions-v1"])
def test_a_committed_table_holds_for_the_code_on_its_check_sample(plan_id, tmp_path):
    """The committed table of a plan equals a new flight of its check sample, column by column: what reproduce
    reads for it is what the code flies."""
    from hfvlab.reproduction.record import Recorded
    from hfvlab.reproduction.reproduce import Flying, _plan, _recheck

    plan = _plan(plan_id, None, None)
    got = _recheck({plan_id: plan}, Flying(tmp_path, serial=True), None)[plan_id]
    assert isinstance(got, Recorded), got.differing[:5]


def test_an_unreadable_committed_table_is_said_and_its_plan_flown_whole(tmp_path, monkeypatch, capsys):
    """Garbage bytes in place of a committed table: one line naming the file, and no table stands for the plan (it is
    flown whole), never a traceback."""
    import hfvlab.reproduction.record as rr
    from hfvlab.reproduction.record import record_file
    from hfvlab.reproduction.reproduce import Flying, _plan, _recheck

    monkeypatch.setattr(rr, "RECORD_DIR", tmp_path / "record")
    plan = _plan("directions-v1", 1.0, None)
    path = record_file(plan)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"PAR1 not a parquet file")
    assert _recheck({plan.id: plan}, Flying(tmp_path / "c", serial=True), None) == {}
    err = capsys.readouterr().err
    assert f"directions-v1: its committed table data/record/{path.name} is unreadable" in err
    assert "flying the plan whole" in err and "Traceback" not in err


def test_each_caption_is_written_once_in_the_report(tmp_path):
    """A figure's caption appears once in report.md and once in report.html (under the figure, not again as its
    alternative text); a figure shown in its own section is not shown again under Figures."""
    import html
    from types import SimpleNamespace

    from hfvlab.document import Document
    from hfvlab.reproduction.report import _section_figures

    caps = {"fig4": "Fig. 4: (b) Ṽ and (d) h̃ ... the first 2 s stretched (shaded)",
            "fig6": "Fig. 6: faded with a dashed edge, and † after its name, ours from a run that did not",
            "directions_windows": "1000 s flights: RMS of h̃ and Ṽ per 50 s window"}  # fmt: skip
    for name in caps:
        (tmp_path / f"{name}.png").write_bytes(b"\x89PNG not drawn")
    ctx = SimpleNamespace(figs={name: (None, cap) for name, cap in caps.items()})
    doc = Document("t")
    doc.image("directions_windows.png", *ctx.figs["directions_windows"])  # as its section shows it
    _section_figures(doc, ctx)
    md_path, html_path = doc.write(tmp_path, "report")
    md, page = md_path.read_text(), html_path.read_text()
    for name, cap in caps.items():
        assert md.count(cap) == 1, name
        assert page.count(html.escape(cap)) == 1, name
        assert f"![{name}]({name}.png)" in md and f'alt="{name}"' in page
    assert page.count("<figcaption>") == 3 and page.count("data:image/png;base64,") == 3


def test_the_fig6_caption_says_what_each_fill_draws():
    """Fig. 6 as drawn: a run that did not fly is faded with a dashed edge and named with a dagger, ours that flew are
    solid, only the paper's bars are hatched; the caption says exactly that and names how each run ended."""
    from hfvlab.plotting.figures import plot_indices
    from hfvlab.plotting.style import close
    from hfvlab.reproduction.report import _fig6_caption

    ours = {"pca-repro": dict(PAPER_TABLE_I["PCA"]), "cub-repro": dict(PAPER_TABLE_I["CUB"], MACA_Phi_rate=0.0)}
    ended = {"cub-repro": "DIVERGED at 1.01 s"}
    fig = plot_indices(ours, PAPER_TABLE_I, ended=ended)
    try:
        ax = fig.axes[0]
        flew, did_not, *paper = ax.patches[: 2 + len(PAPER_TABLE_I)]
        assert not flew.get_hatch() and flew.get_facecolor()[3] == 1.0 and flew.get_linestyle() == "solid"
        assert not did_not.get_hatch() and did_not.get_facecolor()[3] < 0.5 and did_not.get_linestyle() == "--"
        assert all(p.get_hatch() for p in paper)
        ticks = [t.get_text() for t in fig.axes[-1].get_xticklabels()]
        assert "cub-repro \u2020" in ticks and "pca-repro" in ticks
    finally:
        close(fig)
    cap = _fig6_caption(ours, ended)
    assert "faded with a dashed edge, and \u2020" in cap and "cub-repro: DIVERGED at 1.01 s" in cap
    assert "hollow and hatched, the paper's Table I" in cap and "hatching marks nothing else" in cap
    assert "Cross-hatched" not in cap and "= 0" in cap  # cub-repro's zero index is marked, and the caption says so
    assert "did not" not in _fig6_caption(ours, {}) and "= 0" not in _fig6_caption({"pca-repro": ours["pca-repro"]}, {})


def test_the_captions_speak_of_the_stretched_start_and_the_markers_only_when_drawn():
    """The stretched, shaded start is named only for a flight long enough to be stretched (as the plotting code
    decides), the x and o markers only when a run ended early or flew on outside a box."""
    from types import SimpleNamespace

    import numpy as np

    from hfvlab.reproduction.report import _markers, _stretched

    def res(t_end, ok=True, left=False):
        return SimpleNamespace(t=np.linspace(0.0, t_end, 5), t_end_s=t_end, ok=ok, meta={"horizon_s": 400.0},
                               first_violation=object() if left else None)  # fmt: skip

    assert "first 2 s of the time axis are stretched (shaded)" in _stretched([res(400.0), res(0.2, ok=False)])
    assert _stretched([res(1.56, ok=False), res(0.2, ok=False)]) == ""
    assert _markers([res(400.0)]) == ""
    assert _markers([res(0.2, ok=False)]) == "; x marks the end of a run that ended"
    assert "o where a run that flew on first left a box" in _markers([res(400.0, ok=False, left=True)])


def test_headings_have_github_anchors_and_the_contents_link_them_in_both_files(tmp_path):
    """Each heading's anchor is GitHub's (a repeated heading numbered -1, -2), the HTML heading carries it as its id,
    the contents list every heading of levels 2-3 after them, nested, and a link to a Markdown file of the folder
    leads to its HTML twin; bullets under a bullet are nested in both files."""
    from hfvlab.document import Document

    doc = Document("Report: one")
    doc.para("see [the verdicts](#verdicts) and [the appendix](report-appendix.md#every-campaign)")
    doc.heading("Contents")
    doc.contents(3, ["[Appendix](report-appendix.md)"])
    doc.heading("Verdicts")
    doc.heading("How a verdict is decided", 3)
    doc.heading("Tracking: `pca-track` and its mechanisms (beyond the paper)")
    doc.heading("Evidence", 3)
    doc.heading("Evidence", 3)
    doc.heading("deep", 4)
    doc.bullets([("**Zero-error tracking**", ["as printed: **not reproduced**", "reproduction: partly"]), "plain"])
    md_path, html_path = doc.write(tmp_path, "report")
    md, page = md_path.read_text(), html_path.read_text()
    assert doc.anchors() == ["report-one", "contents", "verdicts", "how-a-verdict-is-decided",
                             "tracking-pca-track-and-its-mechanisms-beyond-the-paper", "evidence", "evidence-1", "deep"]
    for a in doc.anchors():
        assert page.count(f' id="{a}"') == 1
    assert ("- [Verdicts](#verdicts)\n  - [How a verdict is decided](#how-a-verdict-is-decided)\n"
            "- [Tracking: `pca-track` and its mechanisms (beyond the paper)]"
            "(#tracking-pca-track-and-its-mechanisms-beyond-the-paper)\n  - [Evidence](#evidence)\n"
            "  - [Evidence](#evidence-1)\n- [Appendix](report-appendix.md)\n") in md
    assert "[Contents](#contents)" not in md and "(#deep)" not in md  # the contents list what follows, to level 3
    assert '<a href="report-appendix.html#every-campaign">the appendix</a>' in page
    assert '<a href="#verdicts">the verdicts</a>' in page and '<a href="report-appendix.html">Appendix</a>' in page
    assert "- **Zero-error tracking**\n  - as printed: **not reproduced**\n  - reproduction: partly\n- plain" in md
    assert ("<li><strong>Zero-error tracking</strong><ul><li>as printed: <strong>not reproduced</strong></li>"
            "<li>reproduction: partly</li></ul></li><li>plain</li>") in page


def test_controllers_lists_every_preset_once_marks_the_recommended_and_keeps_the_superseded_apart(capsys):
    """One preset per line, each once; the recommended preset marked (and only it); the presets kept for the record
    after their own heading, below every other preset."""
    from hfvlab.cli import main
    from hfvlab.control.presets import FOR_THE_RECORD, PRESETS, RECOMMENDED

    assert main(["controllers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [ln.split()[0] for ln in lines if ln.startswith("  ")]
    assert sorted(rows) == sorted(PRESETS) and len(rows) == len(PRESETS)
    marked = [ln.split()[0] for ln in lines if "[recommended]" in ln]
    assert marked == [RECOMMENDED] and RECOMMENDED not in FOR_THE_RECORD
    heading = lines.index("kept for the record (superseded settings):")
    assert rows[-len(FOR_THE_RECORD):] == list(FOR_THE_RECORD)
    assert all(ln.startswith("  ") for ln in lines[heading + 1 : heading + 1 + len(FOR_THE_RECORD)])
    assert set(FOR_THE_RECORD) >= {n for n in PRESETS if re.search(r"-v\d+$", n)}
