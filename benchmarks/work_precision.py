"""Work-precision study of the integration methods: wall time against the error of every Table I index and of
the failure times, against an RK4 reference at dt = 1e-4 s, measured in one run on this machine.

    python benchmarks/work_precision.py [--quick] [--no-scipy] [--twin] [--out DIR]
    python benchmarks/work_precision.py --replot [--out DIR]

Cases
- the flights: ``pca-repro-v1`` on ``paper-repro-v1`` for 400 s (timed), and the same without the disturbances
  and on the unperturbed vehicle; the error is the largest relative error of the ten Table I indices (D22)
  against RK4 at dt = 1e-4 s, over the three flights;
- the failures: the as-printed PCA (Q box, barrier), CCB (omega_1 overflow), CUB (alpha envelope), the
  reproduction's Fig. 7 Case 1 (Q box at 0.04 s) and the reproduction without its kappa_gamma (gamma box
  at 30 s); the error is |t_fail - t_ref| against RK4 at dt = 1e-5 s (1e-4 s for the 30 s case).

Methods: hfvlab's RK4 at several fixed steps, DOPRI5 and BS3 at several tolerances (compiled), and SciPy's
``solve_ivp`` RK45, DOP853 and LSODA on the same closed loop run interpreted (the readable source), with
their indices integrated as quadrature states (their rate indices from the signals at their steps).

It prints the tables (Markdown) and writes ``work_precision.png``/``.json`` into ``--out`` (default
``benchmarks/out``). ``--twin`` also flies the whole 400 s with RK4 at dt = 5e-3 s compiled and interpreted
and prints their largest relative difference. ``--replot`` flies nothing: it redraws ``work_precision.png`` from
the ``work_precision.json`` in ``--out`` (with :func:`hfvlab.plotting.work_precision.plot_work_precision`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CONTROLLER = "pca-repro-v1"  # the configuration the study was set on (benchmarks/_configs.py)
INDICES = ("IAE_V", "ITAE_V", "RMSE_V", "IAE_h", "ITAE_h", "RMSE_h", "MACA_Phi", "MACA_Phi_rate", "MACA_de_deg",
           "MACA_de_rate_deg")  # fmt: skip


def _timed(sc, cfg, repeats):
    from hfvlab.sim.setup import build
    from hfvlab.sim.simulate import run

    cl = build(sc, cfg)
    best, res = math.inf, None
    for _ in range(repeats):
        res = run(cl)
        best = min(best, res.meta["wall_time_s"])
    return best, res


def _index_error(m, ref):
    errs = {k: abs(m[k] / ref[k] - 1.0) for k in INDICES}
    worst = max(errs, key=errs.get)
    return errs[worst], worst


def _methods(quick):
    rk4 = [1e-3, 2e-3, 4e-3, 5e-3, 6e-3] if not quick else [1e-3, 4e-3]
    tols = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10] if not quick else [1e-6, 1e-8]
    out = [("rk4", {"method": "rk4", "dt_s": dt}, f"dt {dt:g}") for dt in rk4]
    for m in ("dopri5", "bs3"):
        out += [(m, {"method": m, "tolerance": tol, "record_dt_s": 0.1}, f"tol {tol:g}") for tol in tols]
    return out


def _flights():
    """The three flights: the reproduction's, without its disturbances, and the unperturbed vehicle."""
    from hfvlab.plant.perturbations import Disturbance
    from hfvlab.scenarios import Uncertainty, scenario

    sc = scenario("paper-repro-v1")
    return {"disturbed": sc, "undisturbed": sc.replace(disturbance=Disturbance(enabled=False)),
            "unperturbed": sc.replace(uncertainty=Uncertainty(enabled=False))}  # fmt: skip


def _flight(quick):
    """Wall time of the reproduction flight and the largest index error over the three flights."""
    from hfvlab.control.presets import preset

    cfg = preset(CONTROLLER)
    flights = _flights()
    refs, ref_wall = {}, 0.0
    for key, sc in flights.items():
        wall, refs[key] = _timed(sc.with_simulation(dt_s=1e-4, record_every=100), cfg, 1)
        ref_wall = wall if key == "disturbed" else ref_wall
    rows = []
    for name, sim, label in _methods(quick):
        row = {"method": name, "setting": label}
        worst_all = (0.0, "")
        for key, sc in flights.items():
            wall, res = _timed(sc.with_simulation(**sim), cfg, 3 if key == "disturbed" else 1)
            err, worst = _index_error(res.metrics, refs[key].metrics)
            row[f"error_{key}"] = err
            worst_all = max(worst_all, (err, f"{worst} ({key})"))
            if key == "disturbed":
                ig = res.meta["integration"]
                row.update(wall_s=wall, steps=ig["steps"], evaluations=ig["rhs_evaluations"] + ig["output_evaluations"],
                           ok=res.ok)  # fmt: skip
        row["max_index_error"], row["worst_index"] = worst_all
        rows.append(row)
    return refs["disturbed"], ref_wall, rows


FAILURES = (
    ("printed PCA", "paper-v1", "pca", None, 1e-5),
    ("printed CCB", "paper-v1", "ccb", None, 1e-5),
    ("printed CUB", "paper-v1", "cub", None, 1e-5),
    ("repro Case 1", "paper-repro-case1-v1", CONTROLLER, None, 1e-5),
    ("repro without kappa_gamma", "paper-repro-v1", CONTROLLER, ("kappa_gamma",), 1e-4),
)


def _failures(quick):
    from hfvlab.control.presets import REPRO_DEVIATIONS, preset, with_deviations
    from hfvlab.scenarios import scenario

    out = []
    for label, sid, ctrl, without, dt_ref in FAILURES:
        cfg = preset(ctrl)
        if without:
            keep = tuple(k for k in REPRO_DEVIATIONS if k not in without)
            cfg = with_deviations(preset("pca"), keep).with_options(name=f"pca-repro-without-{without[0]}")
        sc = scenario(sid)
        _, ref = _timed(sc.with_simulation(dt_s=dt_ref, record_every=100), cfg, 1)
        t_ref = ref.failure.time_s
        horizon = min(sc.simulation.horizon_s, 2 * t_ref + 1.0)
        for name, sim, setting in _methods(quick):
            wall, res = _timed(sc.with_simulation(horizon_s=horizon, **sim), cfg, 3)
            f = res.failure
            same = f is not None and f.channel == ref.failure.channel and res.status == ref.status
            out.append({"case": label, "method": name, "setting": setting, "wall_s": wall,
                        "t_ref_s": t_ref, "t_fail_s": f.time_s if f else math.nan,
                        "error_s": abs(f.time_s - t_ref) if same else math.inf, "status": res.status.name})  # fmt: skip
    return out


def _scipy(ref, quick):
    """SciPy's solve_ivp on the closed loop run interpreted, its indices as quadrature states."""
    from scipy.integrate import solve_ivp

    from hfvlab.control.presets import preset
    from hfvlab.scenarios import scenario
    from hfvlab.sim.closed_loop import ReadableClosedLoop
    from hfvlab.sim.setup import build
    from hfvlab.sim.simulate import integration_options

    sc = scenario("paper-repro-v1").with_simulation(method="auto")
    cl = build(sc, preset(CONTROLLER))
    loop = ReadableClosedLoop(cl)
    nx = cl.layout.size
    _, atol_x, _ = integration_options(sc.simulation, cl)
    deg = 180.0 / math.pi
    T = sc.simulation.horizon_s
    cases = [("RK45", 1e-8), ("DOP853", 1e-8), ("LSODA", 1e-8)] if not quick else [("RK45", 1e-7)]
    rows = []
    for method, tol in cases:
        nfev = [0]

        def f(t, y, nfev=nfev):
            nfev[0] += 1
            xdot, sig = loop.signals(t, y[:nx])
            eV, eh = sig["e_V"], sig["e_h"]
            q = [abs(eV), t * abs(eV), eV * eV, abs(eh), t * abs(eh), eh * eh, abs(sig["Phi"]), abs(sig["de"])]
            return np.concatenate([xdot, q])

        y0 = np.concatenate([cl.x0, np.zeros(8)])
        atol = np.concatenate([atol_x * tol / 1e-8, np.full(8, np.inf)])
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):
            sol = solve_ivp(f, (0.0, T), y0, method=method, rtol=1e-13 if method != "LSODA" else 1e-12, atol=atol,
                            max_step=0.1)  # fmt: skip
        wall = time.perf_counter() - t0
        # the rate indices: total variation of the inputs at the solver's steps
        Phi, de = [], []
        for k in range(sol.t.size):
            sig = loop.signals(sol.t[k], sol.y[:nx, k])[1]
            Phi.append(sig["Phi"])
            de.append(sig["de"])
        q = sol.y[nx:, -1]
        m = {"IAE_V": q[0], "ITAE_V": q[1], "RMSE_V": math.sqrt(q[2] / T), "IAE_h": q[3], "ITAE_h": q[4],
             "RMSE_h": math.sqrt(q[5] / T), "MACA_Phi": q[6] / T, "MACA_Phi_rate": np.sum(np.abs(np.diff(Phi))) / T,
             "MACA_de_deg": q[7] / T * deg, "MACA_de_rate_deg": np.sum(np.abs(np.diff(de))) / T * deg}  # fmt: skip
        err, worst = _index_error(m, ref.metrics)
        rows.append({"method": f"scipy {method}", "setting": f"tol {tol:g}", "wall_s": wall, "steps": int(sol.t.size),
                     "evaluations": nfev[0], "max_index_error": err, "error_disturbed": err, "worst_index": worst,
                     "ok": bool(sol.success)})  # fmt: skip
    return rows


def _twin():
    from hfvlab.control.presets import preset
    from hfvlab.scenarios import scenario
    from hfvlab.sim.setup import build
    from hfvlab.sim.simulate import run

    cl = build(scenario("paper-repro-v1").with_simulation(dt_s=5e-3, record_every=20), preset(CONTROLLER))
    fast = run(cl)
    t0 = time.perf_counter()
    slow = run(cl, compiled=False)
    wall = time.perf_counter() - t0
    scale = np.max(np.abs(fast.states), axis=0) + 1e-300
    diff = float(np.max(np.abs(slow.states - fast.states) / scale))
    return {"max_relative_difference": diff, "interpreted_wall_s": wall, "compiled_wall_s": fast.meta["wall_time_s"],
            "steps": fast.meta["integration"]["steps"], "status": [fast.status.name, slow.status.name]}  # fmt: skip


def _plot(flight, failures, out):
    """Draw the study (:func:`hfvlab.plotting.work_precision.plot_work_precision`) into ``out/work_precision.png``."""
    import matplotlib

    matplotlib.use("Agg")
    from hfvlab.plotting.style import close, save
    from hfvlab.plotting.work_precision import plot_work_precision

    fig = plot_work_precision(flight, failures, controller=CONTROLLER)
    save(fig, out / "work_precision", formats=("png",))
    close(fig)


def _replot(out):
    """Redraw ``out/work_precision.png`` from the ``out/work_precision.json`` of an earlier run (nothing flown)."""
    doc = json.loads((out / "work_precision.json").read_text())
    _plot(doc["flight"], doc["failures"], out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer settings, one SciPy method")
    ap.add_argument("--no-scipy", action="store_true", help="skip SciPy (minutes of interpreted evaluations)")
    ap.add_argument("--twin", action="store_true", help="also fly 400 s compiled and interpreted (about a minute)")
    ap.add_argument("--replot", action="store_true", help="only redraw the figure from --out's work_precision.json")
    ap.add_argument("--out", type=Path, default=HERE / "out")
    args = ap.parse_args()
    if args.replot:
        _replot(args.out)
        print(f"redrew {args.out / 'work_precision.png'} from work_precision.json")
        return
    sys.path.insert(0, str(HERE))
    from hfvlab.sim.simulate import simulate

    simulate("paper-repro-v1", CONTROLLER, horizon=0.01)  # compile or load
    ref, ref_wall, flight = _flight(args.quick)
    print(f"reference: RK4 dt = 1e-4 s, {ref_wall:.2f} s wall\n")
    if not args.no_scipy:
        flight += _scipy(ref, args.quick)
    print("| method | setting | wall [s] | vs RK4 1e-3 | steps | evaluations | error, disturbed | undisturbed | "
          "unperturbed | largest (index, flight) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    base = next(r["wall_s"] for r in flight if r["method"] == "rk4" and r["setting"] == "dt 0.001")
    for r in flight:
        other = " | ".join(f"{r[k]:.1e}" if k in r else "-" for k in ("error_undisturbed", "error_unperturbed"))
        print(f"| {r['method']} | {r['setting']} | {r['wall_s']:.3f} | {base / r['wall_s']:.1f}x | {r['steps']} | "
              f"{r['evaluations']} | {r['error_disturbed']:.1e} | {other} | {r['max_index_error']:.1e} "
              f"({r['worst_index']}) |")  # fmt: skip
    failures = _failures(args.quick)
    print("\n| case | reference t_fail [s] | " + " | ".join(f"{m} {s}" for m, _, s in _methods(args.quick)) + " |")
    print("|---|---|" + "---|" * len(_methods(args.quick)))
    for case in dict.fromkeys(r["case"] for r in failures):
        rs = [r for r in failures if r["case"] == case]
        cells = [f"{r['error_s']:.1e}" if math.isfinite(r["error_s"]) else r["status"] for r in rs]
        print(f"| {case} | {rs[0]['t_ref_s']:.6g} | " + " | ".join(cells) + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    doc = {"flight": flight, "failures": failures}
    if args.twin:
        doc["twin"] = _twin()
        print(f"\ncompiled vs interpreted over 400 s (RK4, dt = 5e-3 s): {doc['twin']}")
    (args.out / "work_precision.json").write_text(json.dumps(doc, indent=1, default=float))
    _plot(flight, failures, args.out)
    print(f"\nwrote {args.out / 'work_precision.png'} and work_precision.json")


if __name__ == "__main__":
    main()
