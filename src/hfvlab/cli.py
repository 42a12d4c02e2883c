"""The ``hfvlab`` command line: parse, build the library's own objects, call one function.

Every user error (bad parameter file, unknown name, out-of-range value, infeasible trim) is printed
as one line ``hfvlab: error: ...`` on standard error with exit status 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

from . import __version__
from .errors import USER_ERRORS, InputError

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors follow the package's one-line format (exit status 2), naming the help."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"hfvlab: error: {one_line(message)} (usage: {self.prog} --help)\n")


def _add(sub: Any, name: str, help_text: str, example: str) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        name,
        help=help_text,
        description=help_text,
        epilog=f"example:\n  {example}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return p


# ---------------------------------------------------------------------------------------------
# params / trim
# ---------------------------------------------------------------------------------------------


def _cmd_params_list(args: argparse.Namespace) -> int:
    from .plant import builtin_set_names, load_parameters

    for name in builtin_set_names():
        p = load_parameters(name)
        print(f"{name:10s} {p.n_modes} modes  {p.description}")
    return 0


def _cmd_params_show(args: argparse.Namespace) -> int:
    import tomli_w

    from .plant import load_parameters

    p = load_parameters(args.set)
    print(f"# parameter set {p.name!r} from {p.origin}")
    print(tomli_w.dumps({p.name: p.to_toml_dict()}), end="")
    return 0


def _cmd_params_check(args: argparse.Namespace) -> int:
    from .plant import load_parameters, trim
    from .plant.trim import check_trim_point

    p = load_parameters(args.set)
    check_trim_point(args.V, args.h)
    print(f"{p.name}: valid ({p.n_modes} modes, canard: {'yes' if p.has_canard else 'no'}) from {p.origin}")
    _plant_compiled()
    r = trim(p, args.V, args.h)
    print(_trim_text(r))
    return 0


def _trim_text(r: Any) -> str:
    eta = ", ".join(f"{e:.6g}" for e in r.eta) or "none"
    return (
        f"trim at V = {r.V_ft_s:.10g} ft/s, h = {r.h_ft:.10g} ft, gamma = 0:\n"
        f"  alpha = {r.alpha_deg:.6f} deg\n  de    = {r.de_deg:.6f} deg\n  Phi   = {r.Phi:.6f}\n"
        f"  eta   = [{eta}]\n  residual max|x'| = {r.residual:.3g}"
    )


def _plant_compiled() -> None:
    """Load (or compile, saying so and how long it takes) the plant's compiled functions before a trim."""
    from .sim.cache import ensure_plant_fresh

    ensure_plant_fresh(announce=True)


def _cmd_trim(args: argparse.Namespace) -> int:
    from .plant import load_parameters, trim
    from .plant.trim import check_trim_point

    params = load_parameters(args.params)  # a bad file or trim point is refused before anything compiles
    check_trim_point(args.V, args.h)
    _plant_compiled()
    r = trim(params, args.V, args.h)
    if args.json:
        print(json.dumps(r.as_dict(), indent=2))
    else:
        print(_trim_text(r))
    return 0


def _cmd_linearize(args: argparse.Namespace) -> int:
    from .linear import linearize
    from .plant import load_parameters

    if args.scenario is not None:
        return _linearize_closed_loop(args)
    missing = [f"--{k}" for k in ("params", "V", "h") if getattr(args, k) is None]
    if missing:
        raise InputError(f"linearize needs --params, --V and --h (the vehicle at its trim; missing {', '.join(missing)}) "
                         "or a scenario with --controller and --time (the closed loop along a flight)")  # fmt: skip
    with _new_folders_undone(args.plot, with_files=True):
        out = output_folder(args.plot, "--plot") if args.plot else None  # checked before any work
        from .plant.trim import check_trim_point

        params = load_parameters(args.params)
        check_trim_point(args.V, args.h)
        _plant_compiled()
        lin = linearize(params, args.V, args.h, outputs=tuple(args.outputs))
        print(json.dumps(lin.as_dict(), indent=2) if args.json else lin.summary())
        if out is not None:
            from .plotting.linear import plot_bode, plot_pole_zero
            from .plotting.style import close, save

            written = []
            for stem, draw in (("pole_zero", plot_pole_zero), ("bode", plot_bode)):
                fig = draw(lin)
                written += save(fig, out / f"{folder_name(lin.params_name)}_{stem}")  # a set's name is not a path
                close(fig)
            print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr if args.json else sys.stdout)
    return 0


def _linearize_closed_loop(args: argparse.Namespace) -> int:
    """``hfvlab linearize SCENARIO --controller C --time T``: the closed loop's Jacobian at time T of its flight."""
    from .scenarios.registry import resolve_scenario
    from .sim.linearize import linearize_closed_loop

    given = [f"--{k}" for k in ("params", "V", "h", "plot") if getattr(args, k) is not None]
    if given or args.controller is None or args.time is None:
        raise InputError("linearize SCENARIO takes --controller and --time (the closed loop at time T of its flight)"
                         + (f", not {', '.join(given)}" if given else ""))  # fmt: skip
    sc = resolve_scenario(args.scenario)  # a bad scenario is refused before anything compiles
    _plant_compiled()
    lin = linearize_closed_loop(sc, args.controller, args.time, method=args.method)
    if args.json:
        print(json.dumps(lin.as_dict(), indent=2))
    else:
        print(lin.summary())
    return 0


def _help_of(parser: argparse.ArgumentParser) -> Handler:
    """A handler that prints ``parser``'s help (a command given without its action) and exits 2."""

    def show(args: argparse.Namespace) -> int:
        parser.print_help()
        return 2

    return show


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an integer in [lo, hi] (the usage error names the flag and the range)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}], got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range: accepted integers in [{lo}, {hi:,}]")
        return v

    return parse


def _positive_up_to(hi: float, unit: str) -> Callable[[str], float]:
    """An argparse type: a finite number in (0, hi]."""

    def parse(text: str) -> float:
        v = _finite(text)
        if not 0 < v <= hi:
            raise argparse.ArgumentTypeError(f"{v:g} is out of range: accepted (0, {hi:g}] {unit}")
        return v

    return parse


def _address(text: str) -> str:
    """An argparse type: a Dask scheduler address, ``tcp://host:port`` or ``host:port``."""
    import re

    if not re.fullmatch(r"((tcp|tls|ucx|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]*[A-Za-z0-9_.\-\]]:\d{1,5}", text):
        from .validation import brief

        raise argparse.ArgumentTypeError(f"expected a scheduler address like tcp://HOST:PORT, got {brief(text)}")
    if not 0 < int(text.rsplit(":", 1)[1]) < 65536:
        raise argparse.ArgumentTypeError(f"port {text.rsplit(':', 1)[1]} is out of range: accepted 1 .. 65535")
    return text


# ---------------------------------------------------------------------------------------------
# scenarios, controllers, feasibility, simulate
# ---------------------------------------------------------------------------------------------


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenarios import SCENARIOS

    for sid, make in SCENARIOS.items():
        print(f"{sid:18s} {make().description}")
    return 0


def _cmd_scenario_show(args: argparse.Namespace) -> int:
    import tomli_w

    from .scenarios import resolve_scenario

    sc = resolve_scenario(args.scenario)
    print(f"# scenario {sc.id}: edit, then run `hfvlab simulate FILE.toml --controller pca`")
    print(tomli_w.dumps(sc.to_mapping()), end="")
    return 0


def _cmd_controllers(args: argparse.Namespace) -> int:
    from .control.presets import GROUPS, PRESETS, RECOMMENDED, ROLES

    listed = [n for _, names in GROUPS for n in names]
    groups = [*GROUPS, *([("other presets", tuple(n for n in PRESETS if n not in listed))]
                         if set(PRESETS) - set(listed) else [])]  # fmt: skip
    width = max(map(len, PRESETS)) + 2
    for title, names in groups:
        print(f"{title}:")
        for name in names:
            mark = "[recommended] " if name == RECOMMENDED else ""
            print(f"  {name:{width}s}{mark}{ROLES.get(name) or PRESETS[name]().description}")
    print(f"hfvlab controller show NAME prints a preset as TOML; {RECOMMENDED} is the one to fly with the directions "
          "unknown (docs/reproduction.md)")  # fmt: skip
    return 0


def _cmd_controller_show(args: argparse.Namespace) -> int:
    import tomli_w

    from .control.plugin import check_plugin
    from .control.presets import resolve_controller

    check_plugin(args.controller)
    cfg = resolve_controller(args.controller)
    print(f"# controller {cfg.name}: edit, then run `hfvlab simulate paper-v1 --controller FILE.toml`")
    print(tomli_w.dumps(cfg.to_mapping()), end="")
    return 0


def _cmd_feasibility(args: argparse.Namespace) -> int:
    from .feasibility import check_feasibility
    from .scenarios.registry import resolve_scenario

    sc = resolve_scenario(args.scenario)  # a bad scenario is refused before anything compiles
    _plant_compiled()
    rep = check_feasibility(sc, grid_dt=args.grid_dt)
    if args.json:
        print(json.dumps(rep.as_dict(), indent=2))
    else:
        print(rep.text())
    return 0


def output_folder(value: Any, flag: str = "--out") -> Any:
    """``value`` as a folder to write into, checked and made before any work: not an existing file, and creatable.

    Parameters
    ----------
    value : str or Path
        The folder (it need not exist yet).
    flag : str
        The option named in the message.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        The path is an existing file, or its nearest existing parent is a file or not writable.
    """
    import os
    from pathlib import Path

    from .errors import InputError
    from .validation import shown_path

    p = Path(value)
    if "\x00" in str(p):
        raise InputError(f"{flag} {shown_path(p)}: a name holding a NUL character; accepted a folder path")
    if p.exists() and not p.is_dir():
        raise InputError(f"{flag} {p}: is an existing file; accepted a folder (new or existing)")
    anc = p
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"{flag} {p}: {anc} is a file, so the folder cannot be created")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {p}: {anc} is not writable")
    try:  # made now, so that a folder that cannot be made is said before the work, not after it
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{flag} {p}: cannot be created ({exc.strerror})") from None
    return p


@contextlib.contextmanager
def _new_folders_undone(*paths: Any, with_files: bool = False) -> Any:
    """Inside the block, the folders among ``paths`` (and their parents) that do not exist yet may be made; if the
    block fails (an input refused, a full disk, Ctrl-C), those of them that hold no file are removed again, or, with
    ``with_files``, removed whole (what is in a folder the command made is the command's: a figure drawn before the
    disk filled up). A campaign's or a search's folder keeps its parts: they resume."""
    import shutil
    from pathlib import Path

    new: list[Path] = []
    for value in paths:
        if value is None or "\x00" in str(value):
            continue
        p = Path(value)
        while not p.exists() and p != p.parent and p not in new:
            new.append(p)
            p = p.parent
    try:
        yield
    except BaseException:
        if with_files:
            for p in [q for q in new if q.parent not in new]:  # the outermost folders made
                shutil.rmtree(p, ignore_errors=True)
        for p in sorted(new, key=lambda q: -len(q.parts)):  # the deepest first
            _remove_empty_folders(p)
        raise


def _remove_empty_folders(root: Any) -> None:
    """Remove ``root`` and the folders under it when none of them holds a file (what a refused command made)."""
    import os
    from pathlib import Path

    root = Path(root)
    if not root.is_dir() or any(files for _, _, files in os.walk(root)):
        return
    for d, _, _ in sorted(os.walk(root), key=lambda t: -len(t[0])):
        with contextlib.suppress(OSError):
            os.rmdir(d)


def folder_name(*parts: str) -> str:
    """A run folder's name from its scenario and controller names: letters, digits, '.', '-', '_' only, at most 100
    characters of each (a file system refuses a longer name)."""
    import re

    return "__".join(re.sub(r"[^A-Za-z0-9._-]+", "_", p).strip("_")[:100] for p in parts)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .control.plugin import check_plugin
    from .sim.simulate import prepare, run

    check_plugin(args.controller)  # a plug-in file that is a FIFO or a device is refused before it is imported
    cl = prepare(
        args.scenario,
        args.controller,
        dt=args.dt,
        horizon=args.horizon,
        record_every=args.record_every,
        method=args.method,
        tolerance=args.tolerance,
    )  # every input checked; nothing written yet
    made = bool(args.out) and not Path(args.out).exists()
    out = output_folder(args.out) if args.out else None  # checked before the flight, which may be long
    root_made = out is None and not Path("hfvlab-runs").exists()
    if out is None:
        output_folder("hfvlab-runs")
    try:
        res = run(cl)
        if out is None:
            out = Path("hfvlab-runs") / folder_name(res.meta["scenario_id"], res.meta["controller_name"])
        res.write(out, fmt=args.format)
    except BaseException:  # a folder made for this run and left empty is not left behind
        if made and out is not None and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        if root_made:
            _remove_empty_folders("hfvlab-runs")
        raise
    print(res.summary(out, args.format))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .errors import InputError
    from .plotting.figures import plot_adaptive, plot_failures, plot_inputs, plot_states, plot_tracking
    from .plotting.style import close, save
    from .sim.result import WRITTEN_FORMATS, SimulationResult
    from .validation import MAX_INPUT_BYTES, check_regular, shown_path

    d = Path(args.run)
    if "\x00" in args.run or not (any((d / f"timeseries.{f}").exists() for f in WRITTEN_FORMATS)
                                   or (d / "result.npz").exists()):  # fmt: skip
        raise InputError(f"run {shown_path(d)}: no timeseries.parquet, .csv or .mat (hfvlab simulate --out) or "
                         "result.npz (result.save) in it")  # fmt: skip
    for name, limit in (("metrics.json", MAX_INPUT_BYTES), ("result.json", MAX_INPUT_BYTES), ("result.npz", None),
                        *((f"timeseries.{f}", None) for f in WRITTEN_FORMATS)):  # fmt: skip
        if (d / name).exists() or (d / name).is_symlink():  # a FIFO would block the read, /dev/zero never end
            check_regular(d / name, "run file", limit=limit)
    res = SimulationResult.load(d)
    label = str(res.meta.get("controller_name", d.name))
    if "adaptive" in args.what and not res.layout.is_family:  # refused before anything is made or drawn
        raise InputError(f"plot --what adaptive: run {d} is of plug-in {label!r}, which has no omega_i, N_i or "
                         "estimates; accepted for it: tracking, states, inputs, failures")  # fmt: skip
    with _new_folders_undone(args.out, with_files=True):
        out = output_folder(args.out) if args.out else d
        draw = {"tracking": lambda: plot_tracking({label: res}), "states": lambda: plot_states({label: res}),
                "adaptive": lambda: plot_adaptive(res, label), "inputs": lambda: plot_inputs({label: res}),
                "failures": lambda: plot_failures({label: res})}  # fmt: skip
        written = []
        for what in dict.fromkeys(args.what):
            fig = draw[what]()
            written += save(fig, out / f"plot_{what}")
            close(fig)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _register_sim(sub: Any) -> None:
    sc = _add(sub, "scenarios", "list the registered scenarios", "hfvlab scenarios")
    sc.set_defaults(func=_cmd_scenarios)
    s1 = _add(
        sub, "scenario", "show a scenario as TOML (to edit and simulate)", "hfvlab scenario show paper-v1 > s.toml"
    )
    ssub = s1.add_subparsers(dest="scenario_command", metavar="ACTION", parser_class=_Parser)
    ss = _add(ssub, "show", "print a scenario as TOML", "hfvlab scenario show paper-nominal-v1 > s.toml")
    ss.add_argument("scenario", metavar="ID|FILE")
    ss.set_defaults(func=_cmd_scenario_show)
    s1.set_defaults(func=_help_of(s1))
    cc = _add(sub, "controllers", "list the controller presets", "hfvlab controllers")
    cc.set_defaults(func=_cmd_controllers)
    c1 = _add(sub, "controller", "show a controller configuration as TOML", "hfvlab controller show pca > my.toml")
    csub = c1.add_subparsers(dest="controller_command", metavar="ACTION", parser_class=_Parser)
    cs = _add(csub, "show", "print a controller configuration as TOML", "hfvlab controller show ccb > my.toml")
    cs.add_argument("controller", metavar="NAME|FILE")
    cs.set_defaults(func=_cmd_controller_show)
    c1.set_defaults(func=_help_of(c1))
    fe = _add(sub, "feasibility", "what a perfect tracker needs along a scenario, against its boxes",
              "hfvlab feasibility paper-v1")  # fmt: skip
    fe.add_argument("scenario", metavar="ID|FILE")
    fe.add_argument("--grid-dt", type=_finite, default=0.1, help="time grid [s] (default 0.1)")
    fe.add_argument("--json", action="store_true", help="print JSON")
    fe.set_defaults(func=_cmd_feasibility)
    si = _add(sub, "simulate", "simulate a controller on a scenario; write timeseries.parquet and metrics.json",
              "hfvlab simulate paper-v1 --controller pca --out runs/pca")  # fmt: skip
    si.add_argument("scenario", metavar="ID|FILE")
    si.add_argument("--controller", required=True, metavar="NAME|FILE|SPEC",
                    help="a preset (hfvlab controllers), a configuration TOML file, or a plug-in module:Class / "
                    "file.py:Class")  # fmt: skip
    pl = _add(sub, "plot", "draw a saved run: tracking, states, adaptive signals, inputs, or box margins",
              "hfvlab plot hfvlab-runs/paper-repro-v1__pca-search --what tracking states")  # fmt: skip
    pl.add_argument("run", metavar="RUN_DIR", help="a folder written by hfvlab simulate --out (or result.save)")
    pl.add_argument("--what", nargs="+", choices=("tracking", "states", "adaptive", "inputs", "failures"),
                    default=["tracking"],
                    help="tracking: V, h with references and boxes, their errors, the applied inputs with their limits "
                    "(Fig. 4); states: gamma, alpha, Q with their bounds, the modes, with zooms, and (built-in family) "
                    "omega_i, N_i, the estimates (Fig. 5); adaptive: those adaptive signals alone; inputs: commanded "
                    "and applied inputs and their rates; failures: each state over its box (default tracking)")  # fmt: skip
    pl.add_argument("--out", metavar="DIR", help="folder for the figures (default the run's folder)")
    pl.set_defaults(func=_cmd_plot)
    si.add_argument("--out", metavar="DIR", help="output folder (default hfvlab-runs/SCENARIO__CONTROLLER)")
    si.add_argument("--format", choices=("parquet", "csv", "mat"), default="parquet",
                    help="time series as Parquet (units in its schema metadata; loads back with SimulationResult.load), "
                    "CSV (plain column names, the units in metrics.json) or MATLAB .mat (one struct 'run' of column "
                    "vectors beside a 'units' struct); default parquet")  # fmt: skip
    si.add_argument("--dt", type=_finite, help="override the scenario's step [s]")
    si.add_argument("--horizon", type=_finite, help="override the scenario's horizon [s]")
    si.add_argument("--record-every", type=int, help="record every k-th step")
    si.add_argument("--method", choices=("rk4", "dopri5", "bs3", "rosw", "auto"),
                    help="integration method: rk4 (fixed step, the paper's runs), dopri5 or bs3 (error control per "
                    "state), "
                    "auto (the accuracy-controlled default that campaigns and search use); default: the scenario's")  # fmt: skip
    si.add_argument("--tolerance", type=_finite,
                    help="accuracy-controlled methods: absolute tolerance as a fraction of each state's typical size")  # fmt: skip
    si.set_defaults(func=_cmd_simulate)


# ---------------------------------------------------------------------------------------------
# campaigns and search
# ---------------------------------------------------------------------------------------------


def _cmd_campaign_list(args: argparse.Namespace) -> int:
    from .campaigns.builtin import BUILTIN_PLANS
    from .campaigns.plan import load_plan

    for pid in BUILTIN_PLANS:
        plan = load_plan(pid)  # the samples as the plan counts them (sign patterns x variants unless given)
        runs = plan.samples * len(plan.controllers)
        print(f"{pid:24s} {plan.samples:4d} samples {runs:5d} runs  {plan.description}")
    return 0


def _cmd_campaign_show(args: argparse.Namespace) -> int:
    import tomli_w

    from .campaigns.builtin import BUILTIN_PLANS

    if args.plan in BUILTIN_PLANS:
        print(f"# campaign plan {args.plan}: edit, then run `hfvlab campaign run FILE.toml --out DIR`")
        print(tomli_w.dumps(BUILTIN_PLANS[args.plan]()), end="")
        return 0
    from .campaigns.plan import load_plan

    plan = load_plan(args.plan)
    print(json.dumps(plan.resolved_mapping(), indent=2, default=str))
    return 0


def _load_plan_with(args: argparse.Namespace) -> Any:
    from .campaigns.plan import load_plan

    plan = load_plan(args.plan)
    changes: dict[str, Any] = {}  # --samples and --horizon are range-checked by the parser
    if getattr(args, "samples", None) is not None:
        changes["samples"] = args.samples
    if getattr(args, "horizon", None) is not None:
        changes["horizon_s"] = args.horizon
    if changes:
        plan = plan.with_changes(**changes)
        plan.sample(0)  # the overridden plan is valid
        plan = plan.with_changes(id=f"{plan.id}-{plan.fingerprint()[:8]}")
    if plan.controllers:  # the first sample's vehicle is found and trims, before any folder is made
        from .sim.setup import scenario_parts

        scenario_parts(plan.sample(0).scenario)
        _plugins_set_up(plan.sample(0).scenario, [c.config for c in plan.controllers])
    return plan


def _plugins_set_up(sc: Any, configs: Sequence[Any]) -> None:
    """Build each plug-in's closed loop on ``sc`` (its ``initial_state`` and ``parameters`` called, as ``simulate``
    calls them before it flies): a plug-in whose own set-up fails is refused in one line before anything is made,
    rather than recorded as a failed row of every sample."""
    from .control.plugin import ControllerPlugin, UnavailablePlugin
    from .sim.setup import build

    for cfg in configs:
        if isinstance(cfg, ControllerPlugin) and not isinstance(cfg, UnavailablePlugin):
            build(sc, cfg)


def _cmd_campaign_run(args: argparse.Namespace) -> int:
    plan = _load_plan_with(args)
    with _new_folders_undone(args.out or f"hfvlab-campaigns/{plan.id}"):  # (the run removes what it made in it)
        out = output_folder(args.out or f"hfvlab-campaigns/{plan.id}")
        return _campaign_run(args, plan, out)


def _campaign_run(args: argparse.Namespace, plan: Any, out: Any) -> int:
    from .campaigns.interrupts import INTERRUPTS
    from .campaigns.run import run_campaign

    with INTERRUPTS.held(keep=True):  # once the last part is written a Ctrl-C no longer interrupts: it is said
        store = run_campaign(plan, out, serial=args.serial, scheduler=args.scheduler, n_workers=args.workers,
                             progress=not args.no_progress)  # fmt: skip
        df = store.load()
        n_ok = int(df["ok"].sum()) if not df.empty else 0
        n_samples = df["sample"].nunique() if not df.empty else 0
        late = INTERRUPTS.late  # read before the result line: a Ctrl-C after it has nothing to add
        print(f"{plan.id}: {n_samples}/{plan.samples} samples, {len(df)} runs, {n_ok} flew the horizon; results in "
              f"{store.root} (report: hfvlab campaign report {store.root})", flush=True)  # fmt: skip
        if late:
            print(f"hfvlab: interrupted after {plan.id} completed ({n_samples}/{plan.samples} samples written); the "
                  "workers were stopped without waiting, nothing is lost", file=sys.stderr)  # fmt: skip
    return 0


def _cmd_campaign_report(args: argparse.Namespace) -> int:
    from .campaigns.report import campaign_report

    md, ht = campaign_report(args.dir)
    print(f"wrote {md} and {ht}")
    return 0


def _cmd_campaign_replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    import tomli_w

    from .campaigns.plan import CampaignPlan
    from .campaigns.store import CampaignStore
    from .sim.simulate import simulate

    plan = CampaignPlan.from_resolved(CampaignStore(args.dir).manifest()["plan"])
    sample = plan.sample(args.sample)
    entry = plan.controller(args.controller)
    out = Path(args.out) if args.out else Path(args.dir) / "replays" / folder_name(f"sample{args.sample:05d}",
                                                                                    entry.name)  # fmt: skip
    from .control.plugin import ControllerPlugin
    from .files import atomic_write_text

    with _new_folders_undone(out, with_files=True):  # a replay that fails leaves no folder of its own
        output_folder(out, "--out")
        res = simulate(sample.scenario, entry.config)
        res.write(out)
        atomic_write_text(out / "scenario.toml", tomli_w.dumps(sample.scenario.to_mapping()))
        if isinstance(entry.config, ControllerPlugin):
            ctrl_arg = f"'{entry.config.source}'"
        else:
            atomic_write_text(out / "controller.toml", tomli_w.dumps(entry.config.to_mapping()))
            ctrl_arg = f"{out}/controller.toml"
    print(f"sample {args.sample} ({sample.pattern}, uncertainty seed {sample.uncertainty_seed})")
    print(res.summary(out))
    print(f"  the same run alone: hfvlab simulate {out}/scenario.toml --controller {ctrl_arg}")
    return 0


def _cmd_search(args: argparse.Namespace) -> int:
    from .campaigns.search import run_search

    plan = _load_plan_with(args)
    with _new_folders_undone(args.out or f"hfvlab-search/{plan.id}"):  # (the search removes what it made in it)
        out = output_folder(args.out or f"hfvlab-search/{plan.id}")
        ranked = run_search(plan, out, serial=args.serial, scheduler=args.scheduler, n_workers=args.workers,
                            progress=not args.no_progress)  # fmt: skip
    print(f"search {plan.id}: {len(ranked)} configurations evaluated; ranking in {out}/ranked.csv")
    for k, c in enumerate(ranked[: plan.search.keep], start=1):
        print(f"  {k:2d}. J = {c.J:10.5g}  flew {c.flown}/{c.runs}  worst margin {c.worst_margin:.4g}  "
              f"-> {out}/configs/rank-{k:02d}.toml  {c.params}")  # fmt: skip
    return 0


def _where_args(p: argparse.ArgumentParser) -> None:
    """Where the flights run: --serial, --scheduler, --workers, and --no-progress."""
    p.add_argument("--serial", action="store_true", help="run in this process (no Dask)")
    p.add_argument("--scheduler", metavar="ADDRESS", type=_address,
                   help="an existing Dask scheduler, tcp://HOST:PORT (default: a local cluster)")  # fmt: skip
    p.add_argument(
        "--workers", type=_int_in(1, 256), help="workers of the local cluster, 1 .. 256 (default: one per CPU)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _executor_args(p: argparse.ArgumentParser) -> None:
    from .campaigns.plan import MAX_SAMPLES
    from .scenarios.scenario import MAX_HORIZON_S

    _where_args(p)
    p.add_argument("--samples", type=_int_in(1, MAX_SAMPLES), help="override the plan's number of samples")
    p.add_argument(
        "--horizon", type=_positive_up_to(MAX_HORIZON_S, "s"), help="override the horizon of every sample [s]"
    )


def _register_campaigns(sub: Any) -> None:
    ca = _add(sub, "campaign", "run many closed loops: sign patterns, Monte Carlo, ablations",
              "hfvlab campaign run signs-full-v1 --out runs/signs")  # fmt: skip
    csub = ca.add_subparsers(dest="campaign_command", metavar="ACTION", parser_class=_Parser)
    cl = _add(csub, "list", "list the built-in plans", "hfvlab campaign list")
    cl.set_defaults(func=_cmd_campaign_list)
    cs = _add(csub, "show", "print a plan (built-in plans as TOML)", "hfvlab campaign show mc-uncertainty-v1 > p.toml")
    cs.add_argument("plan", metavar="PLAN|FILE")
    cs.set_defaults(func=_cmd_campaign_show)
    cr = _add(csub, "run", "run or resume a plan; one Parquet row per sample and controller",
              "hfvlab campaign run mc-uncertainty-v1 --out runs/mc --samples 40")  # fmt: skip
    cr.add_argument("plan", metavar="PLAN|FILE")
    cr.add_argument("--out", metavar="DIR", help="result folder (default hfvlab-campaigns/PLAN)")
    _executor_args(cr)
    cr.set_defaults(func=_cmd_campaign_run)
    rp = _add(csub, "report", "write report.md and report.html of a campaign folder", "hfvlab campaign report runs/mc")
    rp.add_argument("dir", metavar="DIR")
    rp.set_defaults(func=_cmd_campaign_report)
    rl = _add(csub, "replay", "fly one sample of a campaign alone and write it out",
              "hfvlab campaign replay runs/mc 17 --controller pca")  # fmt: skip
    rl.add_argument("dir", metavar="DIR")
    rl.add_argument("sample", type=int)
    rl.add_argument("--controller", required=True, metavar="NAME")
    rl.add_argument("--out", metavar="DIR")
    rl.set_defaults(func=_cmd_campaign_replay)
    ca.set_defaults(func=_help_of(ca))
    se = _add(sub, "search", "search controller options and gains against a plan's objective",
              "hfvlab search examples/search_elevator.toml --out runs/search")  # fmt: skip
    se.add_argument("plan", metavar="FILE")
    se.add_argument("--out", metavar="DIR", help="result folder (default hfvlab-search/PLAN)")
    _executor_args(se)
    se.set_defaults(func=_cmd_search)


def _cmd_robustness_run(args: argparse.Namespace) -> int:
    from .control.plugin import check_plugin
    from .control.presets import resolve_controller
    from .scenarios.registry import resolve_scenario
    from .studies.robustness import AXES, CONTROLLERS, SCENARIO, check_axes, margins_table, run_study, verdict

    axes = check_axes(args.axes or list(AXES))  # before the output folder is made
    controllers = args.controllers or CONTROLLERS
    configs = []
    for spec in controllers:  # each found (a file read, a plug-in imported) before the output folder is made
        check_plugin(spec)
        configs.append(resolve_controller(spec))
    _plugins_set_up(resolve_scenario(SCENARIO), configs)
    with _new_folders_undone(args.out or "hfvlab-robustness"):  # (its evaluations, once made, stay: they resume)
        out = output_folder(args.out or "hfvlab-robustness")
        _hist, margins = run_study(out, controllers=controllers, axes=axes, serial=args.serial,
                                   scheduler=args.scheduler, n_workers=args.workers, progress=not args.no_progress,
                                   combinations=not args.no_combinations)  # fmt: skip
    print(margins_table(margins).to_string(index=False))
    word, detail = verdict(margins)
    print(f"verdict (pca-repro against the known-sign PI): {word}: {detail}")
    return 0


def _cmd_robustness_show(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .errors import InputError
    from .studies.robustness import DATA_DIR, load_study, margins_table, verdict
    from .validation import check_regular, shown_path

    folder = Path(DATA_DIR if args.dir is None else args.dir)
    if (folder / "margins.csv").exists():  # every file of the study is a regular file (a FIFO would block)
        for name in ("history.csv", "margins.csv", "study.json"):
            check_regular(folder / name, "robustness study file")
    try:
        hist, margins, definition = load_study(folder)
        if not isinstance(definition, dict) or "hash" not in definition:
            raise TypeError("study.json is not an object with the study's hash")
        for frame, name, cols in ((hist, "history.csv", ("controller", "label", "phase", "runs", "flown")),
                                  (margins, "margins.csv", ("controller", "axis", "label", "margin", "first_failure"))):
            missing = [c for c in cols if c not in frame.columns]
            if missing:
                raise KeyError(f"{name} has no column {', '.join(missing)}")
        table = margins_table(margins).to_string(index=False)
        word, detail = verdict(margins)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a truncated, damaged or foreign study: one line naming its folder
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise InputError(f"{shown_path(folder)}: not a robustness study hfvlab can read ({type(exc).__name__}: "
                         f"{first[:120]}); accepted: a folder written by hfvlab robustness run") from None  # fmt: skip
    print(f"robustness study {definition.get('hash', '?')} ({'committed' if args.dir is None else args.dir}):")
    print(table)
    print(f"verdict (pca-repro against the known-sign PI): {word}: {detail}")
    return 0


def _register_robustness(sub: Any) -> None:
    ro = _add(sub, "robustness", "margins to input delay, actuator bandwidth and sensor noise (beyond the paper)",
              "hfvlab robustness run --out runs/robust")  # fmt: skip
    rsub = ro.add_subparsers(dest="robustness_command", metavar="ACTION", parser_class=_Parser)
    rr = _add(rsub, "run", "find each controller's margins by bisection over the manoeuvre suite (resumable)",
              "hfvlab robustness run --out runs/robust --axes delay")  # fmt: skip
    rr.add_argument("--out", metavar="DIR", help="result folder (default hfvlab-robustness)")
    rr.add_argument("--controllers", nargs="+", metavar="NAME", help="presets or plug-in specs (default: the four "
                    "compared in the report)")  # fmt: skip
    rr.add_argument("--axes", nargs="+", metavar="AXIS", help="delay, bandwidth, noise (default: all)")
    rr.add_argument("--no-combinations", action="store_true", help="skip the half-margin combinations")
    _where_args(rr)
    rr.set_defaults(func=_cmd_robustness_run)
    rs = _add(rsub, "show", "print the margin table and verdict of a study (default: the committed one)",
              "hfvlab robustness show")  # fmt: skip
    rs.add_argument("dir", metavar="DIR", nargs="?")
    rs.set_defaults(func=_cmd_robustness_show)
    ro.set_defaults(func=_help_of(ro))


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from . import validation as v
    from .campaigns.plan import MAX_SAMPLES
    from .reproduction.reproduce import reproduce
    from .scenarios.scenario import MAX_HORIZON_S

    if args.horizon is not None:  # checked before the folder is made (a flight refuses a horizon above its cap)
        v.number("reproduce.horizon", args.horizon, 0.0, lo_open=True, unit="s")
        v.number("reproduce.horizon", args.horizon, 0.0, MAX_HORIZON_S, lo_open=True, unit="s")
    if args.mc_samples is not None:
        v.integer("reproduce.mc_samples", args.mc_samples, 1, MAX_SAMPLES)
    with _new_folders_undone(args.out):  # (what it computed, once written, stays: a rerun reuses it)
        output_folder(args.out)
        paths = reproduce(args.out, force=args.force, horizon=args.horizon, mc_samples=args.mc_samples,
                          serial=args.serial, progress=not args.no_progress, full=args.full)  # fmt: skip
    print(f"wrote {args.out}/: " + ", ".join(sorted(p.name for p in paths.values())))
    text = paths["report.md"].read_text()
    if "## Verdicts" in text:  # the verdicts, as the report gives them (its section "How a verdict is decided")
        table = text.split("## Verdicts", 1)[1].split("\n#", 1)[0].strip()
        print("\nverdicts (as printed, reproduction, extension, recommended):\n" + table + "\n")
    print(f"open {paths['report.html']} (self-contained) or read {paths['report.md']}")
    return 0


def _register_reproduce(sub: Any) -> None:
    rp = _add(sub, "reproduce", "reproduce Section V as printed and as reproducible: Figs. 4-7, Table I, report",
              "hfvlab reproduce --out hfvlab-results")  # fmt: skip
    rp.add_argument("--out", default="hfvlab-results", metavar="DIR", help="output folder (default hfvlab-results)")
    rp.add_argument("--force", action="store_true", help="recompute instead of reusing cached runs and campaigns")
    rp.add_argument("--horizon", type=_finite, help="shorten every flight to this horizon [s] (a quick look)")
    rp.add_argument("--mc-samples", type=int, help="samples of the Monte Carlo campaigns (default 200)")
    rp.add_argument("--serial", action="store_true", help="run campaigns in this process (no Dask)")
    rp.add_argument("--full", action="store_true",
                    help="fly every campaign whole instead of re-verifying its committed table (data/record) on a "
                    "seeded 10 %% of its rows, and write the tables to DIR/record (about 19 min on 2 cores)")  # fmt: skip
    rp.add_argument("--no-progress", action="store_true", help="no progress bars")
    rp.set_defaults(func=_cmd_reproduce)


def build_parser() -> argparse.ArgumentParser:
    """The complete ``hfvlab`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
        With the sub-commands ``params``, ``trim``, ``reproduce`` and those of the simulation and campaign
        modules; usage errors exit with status 2 and a one-line message.
    """
    parser = _Parser(
        prog="hfvlab",
        description="Hypersonic flight vehicle simulation and tracking-controller laboratory.",
        epilog="example:\n  hfvlab trim --params flexible --V 7700 --h 88000",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"hfvlab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    pp = _add(sub, "params", "list, show or check plant parameter sets", "hfvlab params show flexible")
    psub = pp.add_subparsers(dest="params_command", metavar="ACTION", parser_class=_Parser)
    pl = _add(psub, "list", "list the built-in parameter sets", "hfvlab params list")
    pl.set_defaults(func=_cmd_params_list)
    ps = _add(psub, "show", "print a parameter set as TOML", "hfvlab params show rigid > my_vehicle.toml")
    ps.add_argument("set", metavar="NAME|FILE", help="built-in set name, TOML path, or PATH:NAME")
    ps.set_defaults(func=_cmd_params_show)
    pc = _add(
        psub, "check", "validate a parameter file and report its trim", "hfvlab params check my_vehicle.toml --V 7700"
    )
    pc.add_argument("set", metavar="NAME|FILE")
    pc.add_argument("--V", type=_finite, default=7700.0, help="trim speed [ft/s] (default 7700)")
    pc.add_argument("--h", type=_finite, default=88000.0, help="trim altitude [ft] (default 88000)")
    pc.set_defaults(func=_cmd_params_check)
    pp.set_defaults(func=_help_of(pp))

    pt = _add(
        sub,
        "trim",
        "trim the full model at (V, h) with gamma = 0",
        "hfvlab trim --params rigid --V 7700 --h 88000 --json",
    )
    pt.add_argument("--params", required=True, metavar="NAME|FILE", help="parameter set name or TOML path")
    pt.add_argument("--V", type=_finite, required=True, help="speed [ft/s]")
    pt.add_argument("--h", type=_finite, required=True, help="altitude [ft]")
    pt.add_argument("--json", action="store_true", help="print JSON (alpha_deg, de_deg, Phi, eta, residual)")
    pt.set_defaults(func=_cmd_trim)

    pz = _add(sub, "linearize", "linearise the full model at its trim (A, B, C, D with named states, poles, modes, "
              "transmission zeros), or a closed loop at a time of its flight (its modes named by state)",
              "hfvlab linearize --params flexible --V 7700 --h 88000 --plot lin\n"
              "  hfvlab linearize paper-repro-v1 --controller pca-track --time 370")  # fmt: skip
    pz.add_argument("scenario", nargs="?", metavar="SCENARIO", help="with --controller and --time: the closed loop")
    pz.add_argument("--controller", metavar="NAME|FILE|SPEC", help="the closed loop's controller")
    pz.add_argument("--time", type=_finite, help="the closed loop's working point [s] in its flight")
    pz.add_argument("--method", choices=("rk4", "auto", "dopri5", "bs3", "rosw"), default=None,
                    help="integration method of the flight to --time (default the scenario's)")  # fmt: skip
    pz.add_argument("--params", metavar="NAME|FILE", help="parameter set name or TOML path (the vehicle at its trim)")
    pz.add_argument("--V", type=_finite, help="speed [ft/s]")
    pz.add_argument("--h", type=_finite, help="altitude [ft]")
    pz.add_argument("--outputs", nargs="+", default=["V", "h"], metavar="STATE",
                    help="states taken as outputs (default V h; zeros need as many outputs as inputs)")  # fmt: skip
    pz.add_argument("--json", action="store_true", help="print JSON: trim, named A, B, C, D, poles, modes, zeros")
    pz.add_argument("--plot", metavar="DIR", help="also write the pole-zero map and the Bode diagram into DIR")
    pz.set_defaults(func=_cmd_linearize)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


# Other modules add their sub-commands here (kept as a list so that the parser is built in one place).
_EXTRA_COMMANDS: list[Callable[[Any], None]] = [_register_reproduce, _register_sim, _register_campaigns,
                                                _register_robustness]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hfvlab`` command; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for a usage or input error (printed as ``hfvlab: error: ...``), 130 when
        interrupted; a command's own status otherwise. A Ctrl-C once a campaign's last part is written no longer
        interrupts it: the run ends complete (0) and says so in one line (:mod:`hfvlab.campaigns.interrupts`).
    """
    from .campaigns.interrupts import INTERRUPTS

    with INTERRUPTS.held():  # the first Ctrl-C raises KeyboardInterrupt; one during a clean-up does not cut it
        status = _run(argv)
        if argv is None:  # the command itself: a Ctrl-C while the interpreter exits no longer cuts it
            INTERRUPTS.finish(status)
    return status


def _run(argv: Sequence[str] | None) -> int:
    from .campaigns.interrupts import INTERRUPTS

    try:
        parser = build_parser()  # inside: a Ctrl-C while the modules load is one line too
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version and usage errors
            return int(exc.code or 0)
        func: Handler | None = getattr(args, "func", None)
        if func is None:
            parser.print_help()
            return 2
        return int(func(args))
    except USER_ERRORS as exc:
        print(f"hfvlab: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        INTERRUPTS.stopping()
        print("hfvlab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # the file system refused (a full disk, a folder where a file goes, no permission)
        print(f"hfvlab: error: {one_line(_os_error(exc))}", file=sys.stderr)
        return 2


MAX_LINE = 560
"""Longest error line printed [characters]: a longer message keeps its start and its end (what is accepted)."""


def one_line(message: str) -> str:
    """A message as one line of reasonable length: characters that are not printable (a newline or a NUL in a name
    quoted raw) escaped, quoted values longer than :data:`hfvlab.validation.MAX_SHOWN` summarised, and what is still
    too long cut in its middle.

    Parameters
    ----------
    message : str

    Returns
    -------
    str
        One line of at most about :data:`MAX_LINE` characters.
    """
    import re

    from .validation import MAX_SHOWN

    text = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in message)

    def summarised(m: re.Match[str]) -> str:
        inner = m.group(2)
        return f"{m.group(1)}{inner[: MAX_SHOWN // 2]}...{m.group(1)} ({len(inner)} characters)"

    text = re.sub(r"(['\"])([^'\"]{" + str(2 * MAX_SHOWN) + r",})\1", summarised, text)
    if len(text) > MAX_LINE:
        text = f"{text[: MAX_LINE // 2]} ... {text[-(MAX_LINE // 2 - 5):]}"
    return text


def _os_error(exc: OSError) -> str:
    """One line for an error of the file system: the file, what went wrong, what is needed."""
    from .validation import brief

    name = exc.filename2 if isinstance(exc, IsADirectoryError) and exc.filename2 else exc.filename
    what = exc.strerror or type(exc).__name__
    if name is None:  # a library's write (e.g. the compiled code's disk cache) that does not name its file
        return f"a file could not be written or read: {what} (a full disk, a file-size limit or no permission?)"
    text = str(name)
    where = text if len(text) <= 400 and text.isprintable() else brief(text)
    return f"{where}: {what} (the output needs a writable file there and room on its disk)"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
