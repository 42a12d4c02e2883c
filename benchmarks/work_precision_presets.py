"""Work-precision study of the integration methods on the five searched presets: wall time against the largest
error of the ten Table I indices, against RK4 at dt = 1e-4 s, measured in one run on this machine.

    python benchmarks/work_precision_presets.py [--quick] [--repeats N] [--out DIR]

The flight: each preset on ``paper-repro-v1`` for 400 s (the reproduction's climb with its disturbances and
its perturbed vehicle). Methods: hfvlab's RK4 at dt = 1e-3 s, DOPRI5 at the tolerance ``auto`` uses (1e-9) and
looser, BS3, and the linearly implicit Rosenbrock-W method ``rosw`` (ROS34PW2, implicit in the closed loop's
fast states, :attr:`hfvlab.sim.layout.ClosedLoopLayout.implicit`) at several tolerances. Wall times are the best
of ``--repeats`` runs of the compiled loop. The rule the study applies (the issue's): a method may be ``auto`` when
every index of every preset is within 0.1 % of the reference, and it is judged by its wall time against today's
``auto`` in the same run.

It prints one Markdown table per preset and writes ``work_precision_presets.json`` and ``.png`` into ``--out``
(default ``benchmarks/out``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from work_precision import INDICES  # noqa: E402  (the ten Table I indices, as the reproduction study has them)
from work_precision import _timed as _fly  # noqa: E402  (best wall time of a built closed loop over N runs)

PRESETS = ("pca-guarded", "pca-search", "pca-repro", "cub-known", "ccb-repro")


def _methods(quick: bool) -> list[tuple[str, dict, str]]:
    out = [("rk4", {"method": "rk4", "dt_s": 1e-3}, "dt 1e-3")]
    out += [("dopri5", {"method": "dopri5", "tolerance": t}, f"tol {t:g}") for t in ((1e-9, 1e-7) if quick else
                                                                                     (1e-9, 1e-8, 1e-7))]  # fmt: skip
    out += [] if quick else [("bs3", {"method": "bs3", "tolerance": 1e-8}, "tol 1e-8")]
    out += [("rosw", {"method": "rosw", "tolerance": t}, f"tol {t:g}") for t in ((1e-5, 1e-6) if quick else
                                                                                 (1e-5, 1e-6, 1e-7))]  # fmt: skip
    return out


def _error(m: dict, ref: dict) -> tuple[float, str]:
    errs = {k: abs(m[k] / ref[k] - 1.0) if ref[k] != 0 else abs(m[k]) for k in INDICES}
    worst = max(errs, key=errs.get)
    return errs[worst], worst


def study(quick: bool, repeats: int, progress=print) -> dict:
    """Fly every preset with every method; return the rows per preset and the references."""
    from hfvlab.control.presets import preset
    from hfvlab.scenarios import scenario

    sc0 = scenario("paper-repro-v1")
    out: dict = {"presets": {}, "reference": "rk4 dt 1e-4", "machine": "2 cores, this run"}
    for name in PRESETS if not quick else PRESETS[:3]:
        cfg = preset(name)
        t0 = time.perf_counter()
        progress(f"{name}: the reference (RK4 at dt = 1e-4 s, 4 million steps) ...")
        ref_wall, ref = _fly(sc0.with_simulation(method="rk4", dt_s=1e-4, record_every=100), cfg, 1)
        rows = []
        for method, sim, setting in _methods(quick):
            wall, res = _fly(sc0.with_simulation(**sim), cfg, repeats)
            err, worst = _error(res.metrics, ref.metrics)
            ig = res.meta["integration"]
            rows.append({"method": method, "setting": setting, "wall_s": wall, "steps": ig["steps"],
                         "rejected": ig.get("rejected", 0), "evaluations": ig["rhs_evaluations"],
                         "max_index_error": err, "worst_index": worst, "status": res.status.name,
                         "same_status": res.status == ref.status})  # fmt: skip
        out["presets"][name] = {"reference_wall_s": ref_wall, "reference_status": ref.status.name, "rows": rows,
                                "reference_metrics": {k: ref.metrics[k] for k in INDICES}}  # fmt: skip
        progress(f"{name}: done in {time.perf_counter() - t0:.0f} s")
    return out


def _table(name: str, doc: dict) -> str:
    rows = doc["rows"]
    auto = next(r for r in rows if r["method"] == "dopri5" and r["setting"] == "tol 1e-09")
    rk4 = next(r for r in rows if r["method"] == "rk4")
    lines = [f"\n{name} (reference {doc['reference_status']}, {doc['reference_wall_s']:.1f} s)\n",
             "| method | setting | wall [s] | vs auto | vs RK4 1e-3 | steps | rejected | evaluations | largest index "
             "error (index) | status |", "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['method']} | {r['setting']} | {r['wall_s']:.3f} | {auto['wall_s'] / r['wall_s']:.2f}x | "
                     f"{rk4['wall_s'] / r['wall_s']:.2f}x | {r['steps']} | {r['rejected']} | {r['evaluations']} | "
                     f"{r['max_index_error']:.1e} ({r['worst_index']}) | {r['status']} |")  # fmt: skip
    return "\n".join(lines)


def _plot(doc: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    names = list(doc["presets"])
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.9), squeeze=False)
    styles = {"rk4": ("o", "C0"), "dopri5": ("s-", "C1"), "bs3": ("^", "C2"), "rosw": ("D-", "C3")}
    for ax, name in zip(axes[0], names, strict=True):
        rows = doc["presets"][name]["rows"]
        for m, (mk, c) in styles.items():
            rs = [r for r in rows if r["method"] == m]
            if not rs:
                continue
            ax.loglog([r["wall_s"] for r in rs], [max(r["max_index_error"], 1e-9) for r in rs], mk, color=c, label=m)
            bad = [r for r in rs if not r["same_status"]]  # ringed: a status other than the reference's
            ax.loglog([r["wall_s"] for r in bad], [max(r["max_index_error"], 1e-9) for r in bad], "o", ms=11,
                      mfc="none", mec="k", mew=0.8, label="other status" if bad and m == "rosw" else None)  # fmt: skip
            for r in rs:
                ax.annotate(r["setting"].split()[1], (r["wall_s"], max(r["max_index_error"], 1e-9)), fontsize=6,
                            textcoords="offset points", xytext=(3, 3))  # fmt: skip
        ax.axhline(1e-3, color="0.5", lw=0.8, ls="--")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("wall time of 400 s [s]", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.legend(fontsize=6)
    axes[0][0].set_ylabel("largest relative error of the 10 indices\nvs RK4 dt = 1e-4 s (dashed: 0.1 %)", fontsize=8)
    fig.suptitle("paper-repro-v1, 400 s: work against precision of each method, per preset", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "work_precision_presets.png", dpi=130)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="three presets, fewer settings")
    ap.add_argument("--repeats", type=int, default=3, help="runs per timing, best taken (default 3)")
    ap.add_argument("--out", type=Path, default=HERE / "out")
    ap.add_argument("--plot-only", action="store_true", help="redraw the figure from the JSON in --out")
    args = ap.parse_args()
    if args.plot_only:
        _plot(json.loads((args.out / "work_precision_presets.json").read_text()), args.out)
        return
    from hfvlab.sim.simulate import simulate

    print("compiling or loading the closed loop ...", file=sys.stderr, flush=True)
    simulate("paper-repro-v1", "pca-guarded", horizon=0.01)
    doc = study(args.quick, args.repeats, progress=lambda s: print(s, file=sys.stderr, flush=True))
    for name, d in doc["presets"].items():
        print(_table(name, d))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "work_precision_presets.json").write_text(json.dumps(doc, indent=1, default=float))
    _plot(doc, args.out)
    print(f"\nwrote {args.out / 'work_precision_presets.png'} and work_precision_presets.json")


if __name__ == "__main__":
    main()
