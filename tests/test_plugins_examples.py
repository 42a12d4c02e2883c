"""Plug-in controllers and every example of examples/ (on shortened horizons)."""

from __future__ import annotations

import importlib.util
import json
import math
import pickle
import re
from pathlib import Path

import numpy as np
import pytest

from hfvlab.campaigns.plan import CampaignPlan, load_plan
from hfvlab.campaigns.run import run_campaign
from hfvlab.cli import main
from hfvlab.control.plugin import ControllerPlugin, PluginSetup, load_plugin
from hfvlab.errors import InputError
from hfvlab.plant import load_parameters, trim
from hfvlab.sim.simulate import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PI = f"{EXAMPLES / 'pi_baseline.py'}:PIBaseline"


class HoldTrim(ControllerPlugin):
    """Interpreted plug-in: constant trim commands plus an integral on V~ (for the tests)."""

    name = "hold-trim"
    state_names = ("int_V",)

    def parameters(self, setup: PluginSetup) -> np.ndarray:
        return np.array([setup.trim_Phi, setup.trim_de_rad, 0.002])

    @staticmethod
    def step(t, xc, y, ref, p, xc_dot):
        xc_dot[0] = y[0] - ref[0]
        return p[0] - p[2] * xc[0], p[1]


def test_interpreted_and_compiled_plugins_agree():
    # the same law, once interpreted (HoldTrim) and once compiled: identical flights
    from numba import njit

    class Compiled(HoldTrim):
        compiled = True
        step = staticmethod(njit(HoldTrim.step))

    for method in ("rk4", "auto"):  # the interpreted loop dispatches on the method; the compiled one has an entry each
        a = simulate("paper-nominal-v1", HoldTrim(), horizon=2.0, method=method)
        b = simulate("paper-nominal-v1", Compiled(), horizon=2.0, method=method)
        assert a.status == b.status and a.t.size == b.t.size and a.meta["integration"] == b.meta["integration"]
        np.testing.assert_allclose(a.states, b.states, rtol=1e-12, atol=1e-12)
        assert a["ctrl.int_V"][-1] != 0.0  # the plug-in's state moved


def test_plugin_flight_obeys_the_actuator_chain_and_metrics():
    res = simulate("paper-v1", HoldTrim(), horizon=0.5, record_every=1)
    # both actuators reversed: the applied inputs are -cmd, saturated
    np.testing.assert_allclose(res["Phi"], np.clip(-res["Phi_cmd"], 0.05, 1.2))
    np.testing.assert_allclose(res["de"], np.clip(-res["de_cmd"], -math.radians(20), math.radians(20)))
    assert set(res.metrics) >= {"IAE_V", "MACA_de_rate_deg"} and math.isnan(res["N1"][0])


def test_pi_baseline_example_flies_nominal_and_fails_when_reversed():
    pi = load_plugin(PI)
    ok = simulate("paper-nominal-v1", pi, horizon=60.0)
    assert ok.ok and ok.t_end_s == pytest.approx(60.0)
    bad = simulate("paper-v1", pi, horizon=60.0)
    assert bad.status.name == "DIVERGED" and bad.failure.time_s < 2.0  # known signs, reversed actuators
    # plug-ins travel to Dask workers as their spec
    again = pickle.loads(pickle.dumps(pi))
    assert isinstance(again, ControllerPlugin) and again.source == PI


def test_plugin_by_import_path_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "paper-nominal-v1", "--controller", PI, "--horizon", "5", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "OK" and m["controller"]["plugin"] == PI and m["controller"]["compiled"]
    assert main(["simulate", "paper-v1", "--controller", "nosuchmodule:Thing"]) == 2
    assert "cannot import 'nosuchmodule'" in capsys.readouterr().err
    assert main(["simulate", "paper-v1", "--controller", f"{EXAMPLES / 'pi_baseline.py'}:Nope"]) == 2
    assert "has no attribute 'Nope'" in capsys.readouterr().err


def test_a_failing_plugin_is_an_input_error_not_a_traceback():
    class Broken(HoldTrim):
        name = "broken"

        @staticmethod
        def step(t, xc, y, ref, p, xc_dot):
            raise RuntimeError("bad law")

    with pytest.raises(InputError, match="controller broken: its step function failed: RuntimeError: bad law"):
        simulate("paper-v1", Broken(), horizon=0.1)

    class WrongState(HoldTrim):
        def initial_state(self, setup):
            return np.zeros(3)

    with pytest.raises(InputError, match="initial_state must return 1 finite values"):
        simulate("paper-v1", WrongState(), horizon=0.1)


def test_example_compare_with_pca(tmp_path):
    spec = importlib.util.spec_from_file_location("compare_with_pca", EXAMPLES / "compare_with_pca.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    table = mod.main(["--horizon", "5", "--out", str(tmp_path)])
    assert table["paper-nominal-v1/pi-baseline"]["status"] == "OK"
    assert table["paper-v1/pca"]["status"] == "CONSTRAINT_VIOLATED"
    assert (tmp_path / "tracking_paper-v1.png").exists() and (tmp_path / "tracking_paper-nominal-v1.pdf").exists()


def test_example_campaign_with_a_plugin(tmp_path):
    plan = load_plan(EXAMPLES / "campaign_pi.toml")
    assert plan.names == ("pca-repro", "pi-baseline")
    m = plan.resolved_mapping()
    m["horizon_s"] = 3.0
    short = CampaignPlan.from_resolved(m)
    assert short.controllers[1].config.source.endswith("pi_baseline.py:PIBaseline")
    df = run_campaign(short, tmp_path / "c", n_workers=2, progress=False).load()
    assert len(df) == 8
    got = dict(zip(zip(df["pattern"], df["controller"], strict=True), df["ok"], strict=True))
    assert got[("Phi+ de+", "pi-baseline")] and got[("Phi- de-", "pca-repro")]
    assert not got[("Phi- de-", "pi-baseline")]


def test_example_vehicle_file_loads_and_trims(capsys):
    p = load_parameters(EXAMPLES / "my_vehicle.toml")
    assert p.has_canard and p.n_modes == 2
    r = trim(p, 7700.0, 88000.0)
    assert r.residual < 1e-9
    assert main(["params", "check", str(EXAMPLES / "my_vehicle.toml"), "--V", "7700", "--h", "88000"]) == 0
    assert "valid" in capsys.readouterr().out


def test_example_search_plan_runs_on_a_tiny_budget(tmp_path):
    import tomllib

    from hfvlab.campaigns.search import run_search

    t = tomllib.loads((EXAMPLES / "search_elevator.toml").read_text())
    full = CampaignPlan.from_mapping(t)
    assert full.search.base == "pca-repro-v1" and "nussbaum_gain[4]" in full.search.parameters
    t.update(samples=2, horizon_s=0.5)
    t["search"].update(initial=2, refine=2, keep=1)
    ranked = run_search(CampaignPlan.from_mapping(t), tmp_path / "s", serial=True, progress=False)
    assert len(ranked) >= 3 and (tmp_path / "s" / "configs" / "rank-01.toml").exists()
    assert ranked[0].runs == 2


def test_example_sweep_flies_its_grid_and_a_larger_kappa_V_tracks_the_speed_closer(tmp_path):
    """examples/sweep.toml: one row per grid value, and IAE_V falls strictly as the speed loop's gain grows (measured
    over 1.25-20: 1.947, 1.685, 1.587, 1.540, 1.466 ft; the altitude channel's IAE_h moves by under 1e-6)."""
    import tomllib

    from hfvlab.campaigns.store import CampaignStore

    grid = tomllib.loads((EXAMPLES / "sweep.toml").read_text())["grid"]
    values = grid[0]["values"]["gains.V.kappa"]
    out = tmp_path / "sweep"
    assert main(["campaign", "run", str(EXAMPLES / "sweep.toml"), "--out", str(out), "--serial", "--no-progress"]) == 0
    df = CampaignStore(out).load()
    assert len(grid) == 1 and len(df) == len(values) and df["ok"].all()
    kappa = [json.loads(c)["gains"]["V"]["kappa"] for c in df["config_json"]]
    assert sorted(kappa) == sorted(values)
    iae_V = df.assign(kappa=kappa).sort_values("kappa")["IAE_V"].to_numpy()
    assert (np.diff(iae_V) < 0).all(), iae_V
    assert df["IAE_h"].max() / df["IAE_h"].min() - 1 < 1e-5
    assert main(["campaign", "report", str(out)]) == 0
    assert (out / "report.md").is_file() and "pca-guarded[V.kappa=20.0]" in (out / "report.md").read_text()


def test_the_flyable_plan_flies_the_held_out_draws_of_mc_directions_fresh_v3():
    """examples/flyable_fresh_v3.toml says which of pca-guarded's held-out draws a controller told the directions can
    fly: its samples must be that plan's (the same draw, fault pattern and scenario), sample by sample."""
    from hfvlab.campaigns.plan import load_plan

    ours, theirs = load_plan(EXAMPLES / "flyable_fresh_v3.toml"), load_plan("mc-directions-fresh-v3")
    assert ours.samples == theirs.samples == 200 and ours.root_seed == theirs.root_seed
    for i in (0, 1, 57, 123, 199):
        a, b = ours.sample(i), theirs.sample(i)
        assert a.scenario.id != b.scenario.id  # named by their plans, otherwise the same flight
        assert (a.pattern, a.uncertainty_seed, a.scenario.replace(id=b.scenario.id)) == (
            b.pattern, b.uncertainty_seed, b.scenario)  # fmt: skip
    assert set(ours.names) == {"pca-known", "cub-known", "floor-hardware", "floor-known"}


def test_the_third_held_out_set_is_mc_directions_v1s_recipe_on_a_seed_used_nowhere_else():
    """examples/heldout_v3.toml: held out only if its root seed is no other plan's (built-in or example) and its draws
    are drawn as mc-directions-v1's (the same recipe: another seed, the same distribution and patterns)."""
    from hfvlab.campaigns.builtin import BUILTIN_PLANS
    from hfvlab.campaigns.plan import load_plan

    ours = load_plan(EXAMPLES / "heldout_v3.toml")
    seeds = {load_plan(p).root_seed for p in EXAMPLES.glob("*.toml") if p.name != "heldout_v3.toml"
             and "root_seed" in p.read_text()} | {load_plan(k).root_seed for k in BUILTIN_PLANS}  # fmt: skip
    assert ours.root_seed not in seeds
    recipe = load_plan("mc-directions-v1").with_changes(root_seed=ours.root_seed)
    for i in (0, 77, 199):
        a, b = ours.sample(i), recipe.sample(i)
        assert (a.pattern, a.uncertainty_seed) == (b.pattern, b.uncertainty_seed)
        assert a.scenario.replace(id=b.scenario.id) == b.scenario


PROBE_SETS = ("heldout_probe_1.toml", "heldout_probe_2.toml", "heldout_probe_3.toml", "heldout_probe_hardware.toml")
UNWOUND_SETS = ("heldout_unwound_1.toml", "heldout_unwound_2.toml", "heldout_unwound_3.toml")
STOP_SETS = ("heldout_stop_1.toml", "heldout_stop_2.toml", "heldout_stop_3.toml")
CLIP_SETS = ("heldout_clip_1.toml", "heldout_clip_2.toml", "heldout_clip_3.toml")


@pytest.mark.parametrize("name", PROBE_SETS + UNWOUND_SETS + STOP_SETS + CLIP_SETS)
def test_the_probe_anti_windup_and_stop_held_out_sets_are_mc_directions_v1s_recipe_on_seeds_used_nowhere_else(name):
    """examples/heldout_probe_*.toml, heldout_unwound_*.toml, heldout_stop_*.toml and heldout_clip_*.toml: held out for
    pca-probe, pca-unwound, pca-stop and pca-guarded-track-clip only if each
    root seed is no other plan's and its draws are mc-directions-v1's recipe (the hardware set: the same draws behind
    the combined hardware)."""
    from hfvlab.campaigns.builtin import BUILTIN_PLANS
    from hfvlab.campaigns.plan import load_plan

    ours = load_plan(EXAMPLES / name)
    # the reproduction flies the anti-windup's and the stop guard's sets as plans of the same id (tests/test_held_out.py)
    seeds = {load_plan(p).root_seed for p in EXAMPLES.glob("*.toml") if p.name != name
             and "root_seed" in p.read_text()} | {load_plan(k).root_seed for k in BUILTIN_PLANS if k != ours.id}  # fmt: skip
    assert ours.root_seed not in seeds
    recipe = load_plan("mc-directions-v1").with_changes(root_seed=ours.root_seed)
    for i in (0, 77, 199):
        a, b = ours.sample(i), recipe.sample(i)
        assert (a.pattern.split(" combined")[0], a.uncertainty_seed) == (b.pattern, b.uncertainty_seed)
        if name.endswith("hardware.toml"):
            assert a.scenario.actuators.delay_s == 0.040 and a.scenario.sensors.delay_s == 0.010
            assert a.scenario.uncertainty == b.scenario.uncertainty and a.scenario.faults == b.scenario.faults
        else:
            assert a.scenario.replace(id=b.scenario.id) == b.scenario


def test_every_example_is_covered():
    covered = {"pi_baseline.py", "compare_with_pca.py", "campaign_pi.toml", "my_vehicle.toml", "search_elevator.toml",
               "sweep.toml", "cascade_known.toml", "engaged_gains.toml", "heldout_engaged.toml", "heldout_engaged_v2.toml",
               "floor_hardware.toml", "flyable_fresh_v3.toml", "heldout_v3.toml", "hardware_known.toml",
               "probe.toml", *PROBE_SETS, "anti_windup.toml", *UNWOUND_SETS, "stop_guard.toml", *STOP_SETS,
               "guarded_tracking.toml", "guarded_tracking_clip.toml", *CLIP_SETS}  # the last twenty-six in tests/test_closed_loop_linear.py,
    # tests/test_engaged_gains.py, tests/test_floor.py, above, tests/test_hardware_mechanisms.py, tests/test_elevator_probe.py, tests/test_anti_windup.py,
    # tests/test_stop_guard.py, tests/test_guarded_tracking.py and tests/test_clip_governor.py
    present = {p.name for p in EXAMPLES.iterdir() if p.is_file() and p.suffix in (".py", ".toml")}
    assert present <= covered, f"examples without a test: {present - covered}"


def test_a_plugin_without_step_is_refused_by_name(tmp_path, capsys):
    f = tmp_path / "nostep.py"
    f.write_text("from hfvlab.control.plugin import ControllerPlugin\n\n\nclass NoStep(ControllerPlugin):\n"
                 "    name = 'nostep'\n    state_names = ()\n")  # fmt: skip
    assert main(["simulate", "paper-v1", "--controller", f"{f}:NoStep", "--horizon", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "NoStep defines no step(t, xc, y, ref, p, xc_dot)" in err and len(err.strip().splitlines()) == 1


_PLUG = '''
import numpy as np
from numba import njit
from hfvlab.control.plugin import ControllerPlugin


class Hold(ControllerPlugin):
    name = "hold"
    state_names = ("int_V",)
    compiled = True

    def parameters(self, setup):
        return np.array([0.05, setup.trim_Phi, setup.trim_de_rad])

    def initial_state(self, setup):
        return np.zeros(1)

    @staticmethod
    @njit
    def step(t, xc, y, ref, p, xc_dot):
        xc_dot[0] = y[0] - ref[0]
        return p[1] - p[0] * xc[0], p[2] * SCALE
'''

_FLY = """
import sys
from hfvlab.sim.simulate import simulate
for spec in sys.argv[1:]:
    r = simulate("paper-nominal-v1", spec, horizon=0.3)
    print(repr(float(r["de"][-1])), repr(float(r["Phi"][-1])))
"""


def test_a_plugin_loop_is_compiled_once_per_plugin_source_and_loops_compiled_and_loaded_in_one_process_fly_apart(tmp_path):
    """The loop around a compiled plug-in step is cached on disk (hfvlab.sim.plugin_cache): a second process loads
    it without compiling and flies the same bits; an edited plug-in file is a new loop, never the stale one. A
    process that compiles one plug-in's loop and then loads another's from the disk cache (compiled by a process
    with the same compile history, so the same internal counters) flies each exactly as a process of its own does:
    the loops' right-hand sides are named after their steps, so neither links to the other's (before, such a
    process flew the cached loop with the other's right-hand side, then corrupted its heap). Only the loop of the
    method flown is compiled."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "HFVLAB_CACHE_DIR": str(tmp_path / "cache")}
    announced = re.compile(r"compiling the closed loop around the plug-in step \S*Hold\.step ")
    a, b = (tmp_path / "plug_a.py", tmp_path / "plug_b.py")
    a.write_text(_PLUG.replace("SCALE", "1.0"))
    b.write_text(_PLUG.replace("SCALE", "0.5"))
    spec_a, spec_b = f"{a}:Hold", f"{b}:Hold"

    def fly(*specs: str) -> tuple[list[str], int]:
        """The last (de, Phi) of each flight, and how many loops the process compiled."""
        proc = subprocess.run([sys.executable, "-c", _FLY, *specs], capture_output=True, text=True, env=env,
                              timeout=600, check=True)  # fmt: skip
        return proc.stdout.split("\n")[: len(specs)], len(announced.findall(proc.stderr))

    b_alone, compiled = fly(spec_b)  # b's loop compiled and cached by a process of its own
    assert compiled == 1
    plugins = tmp_path / "cache" / "plugins"
    modules = {p.stem for p in plugins.glob("hfvlab_loop_*.py")}  # Numba's cache: beside them or in NUMBA_CACHE_DIR
    roots = [plugins] + ([Path(os.environ["NUMBA_CACHE_DIR"])] if os.environ.get("NUMBA_CACHE_DIR") else [])
    entries = {f.name.split(".")[1].split("-")[0] for r in roots for f in r.rglob("*.nbi") if f.name.split(".")[0] in modules}
    assert entries == {"run_rk4"}  # the method flown (the scenario's RK4) alone, not the adaptive driver
    assert fly(spec_b) == (b_alone, 0)  # loaded from the disk cache, bit for bit
    both, compiled = fly(spec_a, spec_b)  # a's compiled here (the same counters as b's were), then b's loaded
    assert compiled == 1
    a_alone, compiled = fly(spec_a)  # a's loaded from the cache
    assert compiled == 0 and both == [a_alone[0], b_alone[0]]
    de_a, de_b = (float(line.split()[0]) for line in (a_alone[0], b_alone[0]))
    assert de_b == pytest.approx(0.5 * de_a, rel=1e-12)
    b.write_text(_PLUG.replace("SCALE", "1.0"))  # b edited: a new loop, never the stale one
    edited, compiled = fly(spec_b)
    assert compiled == 1 and edited == a_alone  # the edited step (now a's), not b's cached loop
    assert len(list((tmp_path / "cache" / "plugins").glob("hfvlab_loop_*.py"))) == 3
