"""Generated hostile inputs for every command of ``hfvlab --help``: each ends in one line on stderr (``hfvlab: error:``
naming the field or the file), exit status 2, within 10 s, no traceback, and nothing left behind that was not there.

The families: huge numbers (integers beyond 64 bits, beyond a float, negative, NaN and infinities where TOML allows
them), hostile names (NUL, newlines, control characters, path separators) for plan ids, presets, parameter sets,
scenarios and file names, files that are not regular files (a folder, a FIFO, ``/dev/zero``), truncated and garbage
result files, malformed campaign folders, broken plug-ins, and a full disk (a file-size limit, which fails a write as
a full disk does). Every input is refused before any flight (the full disk after a flight of 0.05 s at most); the
examples are derandomised, so a run is reproducible. Each ``@example`` is a case this generator found failing
(a traceback, a hang, another status, two lines or accepted nonsense) before the fix that made it pass.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import resource
import shutil
import string
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from hfvlab.cli import main

LIMIT_S = 10.0
MAX_LINE = 600

QUICK = settings(max_examples=4, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])  # fmt: skip


# ---- the world the commands read: a written run, a campaign folder, a study, base files ------------------------
@dataclass(frozen=True)
class World:
    root: Path
    ex: Path  # the examples' folders are made in here (and nothing else may appear in it)
    scenario: str
    controller: str
    params: str
    plan: str
    search: str


def _quiet(argv):
    with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.redirect_stderr(io.StringIO()):
        assert main(argv) == 0, argv
    return out.getvalue()


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    for fmt in ("parquet", "csv"):
        _quiet(["simulate", "paper-repro-v1", "--controller", "pca-repro", "--horizon", "1", "--format", fmt, "--out",
                str(root / f"run-{fmt}")])  # fmt: skip
    plan = 'id = "tiny"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro"]\nsamples = 2\nchunk_size = 1\n' \
           "horizon_s = 1.0\n"  # fmt: skip
    (root / "plan.toml").write_text(plan)
    _quiet(["campaign", "run", str(root / "plan.toml"), "--serial", "--no-progress", "--out", str(root / "camp")])
    search = 'id = "tiny-search"\nscenario = "paper-repro-v1"\nsamples = 1\nhorizon_s = 1.0\n[search]\n' \
             'base = "pca-repro"\ninitial = 1\nrefine = 0\n[search.parameters."gains.Q.kappa"]\nlow = 1.0\n' \
             "high = 10.0\n"  # fmt: skip
    from hfvlab.studies.robustness import DATA_DIR

    shutil.copytree(DATA_DIR, root / "study")
    (root / "ex").mkdir()
    return World(root, root / "ex", _quiet(["scenario", "show", "paper-repro-v1"]),
                 _quiet(["controller", "show", "pca-repro-v1"]), _quiet(["params", "show", "rigid"]), plan, search)


# ---- the contract ------------------------------------------------------------------------------------------------
def _snapshot(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def _refused(capsys, world, site, value, fsize=None):
    """Run the command ``site(d, value, world)`` builds in a fresh folder d (the working folder); assert the contract.

    The site returns the arguments and the texts the line must hold (None: the input turned out valid for it, which
    hypothesis is told to skip)."""
    d = Path(tempfile.mkdtemp(dir=world.ex))
    old = os.getcwd()
    os.chdir(d)
    try:
        built = site(d, value, world)
        assume(built is not None)
        argv, needles = built
        before, around = _snapshot(d), sorted(os.listdir(world.ex))
        capsys.readouterr()
        soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        t0 = time.perf_counter()
        if fsize is not None:  # Python ignores SIGXFSZ: a write beyond the limit fails with EFBIG, as on a full disk
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, hard))
        try:
            status = main(argv)
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        took = time.perf_counter() - t0
        err = capsys.readouterr().err
        lines = [line for line in err.splitlines() if line.strip() and not line.startswith("hfvlab: compiling")]
        shown = [a[:80] for a in argv]
        assert status == 2, (shown, status, err[:2000])
        assert len(lines) == 1, (shown, err[:2000])
        assert lines[0].startswith("hfvlab: error: "), (shown, lines[0])
        assert "Traceback" not in err, (shown, err[:2000])
        assert len(lines[0]) < MAX_LINE, (shown, lines[0][:300])
        for needle in needles:  # a tuple: one of them
            assert any(n in lines[0] for n in ((needle,) if isinstance(needle, str) else needle)), (shown, needle,
                                                                                                    lines[0])
        assert took < LIMIT_S, (shown, took)
        assert _snapshot(d) == before, (shown, sorted(set(_snapshot(d)) - set(before)), lines[0])
        assert sorted(os.listdir(world.ex)) == around, (shown, "wrote beside its folder")
    finally:
        os.chdir(old)
        shutil.rmtree(d, ignore_errors=True)


def _write(d: Path, name: str, text: str) -> str:
    (d / name).write_text(text)
    return str(d / name)


def _copy(world, what: str, d: Path) -> Path:
    shutil.copytree(world.root / what, d / what)
    return d / what


# ---- huge numbers ------------------------------------------------------------------------------------------------
NUMBERS = st.one_of(
    st.sampled_from([10**400, 2**64 + 1, -(10**400), 2**63, -(2**63) - 1]),
    st.integers(min_value=2**63, max_value=10**450),
    st.integers(min_value=-(10**450), max_value=-(2**63)),
    st.sampled_from([math.nan, math.inf, -math.inf]),
)


def _toml_number(v) -> str:
    return tomli_w.dumps({"x": v}).split("=", 1)[1].strip()  # nan, inf, -inf or the integer's digits


def _flag_number(v) -> str:
    return str(v) if isinstance(v, int) else {math.inf: "inf", -math.inf: "-inf"}.get(v, "nan")


def _in_scenario(key, value):
    def site(d, v, w):
        assert f"\n{key} = " in w.scenario
        text = w.scenario.replace(f"\n{key} = ", f"\n{key} = {_toml_number(v)}\n# ", 1)
        return value(_write(d, "s.toml", text)), [key]

    return site


def _params_file(d, v):
    return _write(d, "v.toml", f"[v]\nbase = 'rigid'\n[v.vehicle]\nmass = {_toml_number(v)}\n") + ":v"


def _controller_file(d, v, w):
    assert "\n[fuzzy]\nrules = " in w.controller
    return _write(d, "c.toml", w.controller.replace("\n[fuzzy]\nrules = ", f"\n[fuzzy]\nrules = {_toml_number(v)}\n# "))


def _plan_file(key):
    def make(d, v):
        return _write(d, "plan.toml", f'id = "p"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro"]\n'
                                      f"horizon_s = 1.0\n{key} = {_toml_number(v)}\n")  # fmt: skip

    return make


def _manifest_samples(d, v, w):
    camp = _copy(w, "camp", d)
    doc = json.loads((camp / "plan.json").read_text())
    doc["plan"]["samples"] = v
    (camp / "plan.json").write_text(json.dumps(doc))
    return camp


NUMBER_SITES = {
    "params show": lambda d, v, w: (["params", "show", _params_file(d, v)], ["v.vehicle.mass"]),
    "params check": lambda d, v, w: (["params", "check", _params_file(d, v)], ["v.vehicle.mass"]),
    "params check --V": lambda d, v, w: (["params", "check", "rigid", "--V", _flag_number(v)], ["V"]),
    "params list": lambda d, v, w: (["params", "list", _flag_number(v)], ["unrecognized"]),
    "trim --params": lambda d, v, w: (["trim", "--params", _params_file(d, v), "--V", "7700", "--h", "88000"],
                                      ["v.vehicle.mass"]),
    "trim --V": lambda d, v, w: (["trim", "--params", "rigid", "--V", _flag_number(v), "--h", "88000"], ["V"]),
    "linearize --h": lambda d, v, w: (["linearize", "--params", "rigid", "--V", "7700", "--h", _flag_number(v)],
                                      ["h"]),
    "linearize --params": lambda d, v, w: (["linearize", "--params", _params_file(d, v), "--V", "7700", "--h",
                                            "88000"], ["v.vehicle.mass"]),
    "scenarios": lambda d, v, w: (["scenarios", _flag_number(v)], ["unrecognized"]),
    "scenario show": _in_scenario("horizon_s", lambda f: ["scenario", "show", f]),
    "feasibility": _in_scenario("seed", lambda f: ["feasibility", f]),
    "feasibility --grid-dt": lambda d, v, w: (["feasibility", "paper-repro-v1", "--grid-dt", _flag_number(v)],
                                              ["grid"]),
    "simulate scenario": _in_scenario("horizon_s", lambda f: ["simulate", f, "--controller", "pca-repro"]),
    "simulate --horizon": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller", "pca-repro", "--horizon",
                                            _flag_number(v)], ["horizon"]),
    "simulate --record-every": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller", "pca-repro",
                                                 "--record-every", _flag_number(v)], ["record"]),
    "simulate --controller": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller",
                                               _controller_file(d, v, w)], ["fuzzy.rules"]),
    "controllers": lambda d, v, w: (["controllers", _flag_number(v)], ["unrecognized"]),
    "controller show": lambda d, v, w: (["controller", "show", _controller_file(d, v, w)], ["fuzzy.rules"]),
    "plot": lambda d, v, w: (["plot", str(_copy(w, "run-parquet", d)), "--what", _flag_number(v)], ["--what"]),
    "campaign list": lambda d, v, w: (["campaign", "list", _flag_number(v)], ["unrecognized"]),
    "campaign show": lambda d, v, w: (["campaign", "show", _plan_file("samples")(d, v)], ["samples"]),
    "campaign run samples": lambda d, v, w: (["campaign", "run", _plan_file("samples")(d, v), "--serial",
                                              "--no-progress"], ["samples"]),
    "campaign run root_seed": lambda d, v, w: (["campaign", "run", _plan_file("root_seed")(d, v), "--serial",
                                                "--no-progress"], ["root_seed"]),
    "campaign run chunk_size": lambda d, v, w: (["campaign", "run", _plan_file("chunk_size")(d, v), "--serial",
                                                 "--no-progress"], ["chunk_size"]),
    "campaign run --samples": lambda d, v, w: (["campaign", "run", "signs-full-repro-v1", "--serial", "--samples",
                                                _flag_number(v)], ["--samples"]),
    "campaign run --workers": lambda d, v, w: (["campaign", "run", "signs-full-repro-v1", "--workers",
                                                _flag_number(v)], ["--workers"]),
    "campaign report": lambda d, v, w: (["campaign", "report", str(_manifest_samples(d, v, w))], ["samples"]),
    "campaign replay": lambda d, v, w: (["campaign", "replay", str(_manifest_samples(d, v, w)), "0", "--controller",
                                         "pca-repro"], ["samples"]),
    "campaign replay SAMPLE": lambda d, v, w: (["campaign", "replay", str(_copy(w, "camp", d)), _flag_number(v),
                                                "--controller", "pca-repro"], ["sample"]),
    "search initial": lambda d, v, w: (["search", _write(d, "s.toml", w.search.replace(
        "initial = 1", f"initial = {_toml_number(v)}")), "--serial", "--no-progress"], ["initial"]),
    "search --horizon": lambda d, v, w: (["search", _write(d, "s.toml", w.search), "--horizon", _flag_number(v)],
                                         ["--horizon"]),
    "reproduce --mc-samples": lambda d, v, w: (["reproduce", "--out", str(d / "r"), "--mc-samples",
                                                _flag_number(v)], ["mc"]),
    "reproduce --horizon": lambda d, v, w: (["reproduce", "--out", str(d / "r"), "--horizon", _flag_number(v)],
                                            ["horizon"]),
    "robustness run --workers": lambda d, v, w: (["robustness", "run", "--out", str(d / "r"), "--workers",
                                                  _flag_number(v)], ["--workers"]),
    "robustness show": lambda d, v, w: (["robustness", "show", str(d), _flag_number(v)], ["unrecognized"]),
}  # fmt: skip


@pytest.mark.parametrize("site", NUMBER_SITES.values(), ids=NUMBER_SITES.keys())
@QUICK
@given(value=NUMBERS)
@example(value=10**400)  # simulate --record-every: OverflowError traceback; chunk_size: accepted, the campaign flew
@example(value=2**64 + 1)  # --record-every and chunk_size accepted; search initial: ValueError traceback after
# search.json was written; reproduce --horizon and --mc-samples: refused after the output folder was made
@example(value=-(10**400))  # reproduce --mc-samples: a 400-digit line, and the folder left behind
def test_huge_numbers(capsys, world, site, value):
    _refused(capsys, world, site, value)


# ---- hostile names -----------------------------------------------------------------------------------------------
_PLAIN = st.text(alphabet=string.ascii_letters + string.digits + "-._", max_size=6)
NAMES = st.one_of(
    st.builds(lambda a, h, b: a + h + b, _PLAIN, st.sampled_from(["\x00", "\n", "\r", "\t", "/", "../", "\\", "\x1b",
                                                                   "\u2028"]), _PLAIN),
    st.sampled_from(["../escape", "a\x00b", "a\nb", "/", "..", "x" * 5000, "x" * 300 + "\n"]),
)
"""Names that hold a NUL, a line break, a control character or a path separator (none names anything that exists)."""


def _named(template):
    """A TOML file from ``template`` with its ``NAME`` placeholder a TOML string of the name."""

    def make(d, v, file="f.toml"):
        return _write(d, file, template.replace('"NAME"', tomli_w.dumps({"x": v}).split("=", 1)[1].strip()))

    return make


_PLAN_ID = _named('id = "NAME"\nscenario = "paper-repro-v1"\ncontrollers = ["pca-repro"]\nhorizon_s = 1.0\n')
_PLAN_CTRL = _named('id = "p"\nscenario = "paper-repro-v1"\ncontrollers = ["NAME"]\nhorizon_s = 1.0\n')
_PLAN_SCEN = _named('id = "p"\nscenario = "NAME"\ncontrollers = ["pca-repro"]\nhorizon_s = 1.0\n')
_SEARCH_ID = _named('id = "NAME"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\n[search]\nbase = "pca-repro"\n'
                    '[search.parameters."gains.Q.kappa"]\nlow = 1.0\nhigh = 10.0\n')  # fmt: skip


def _scenario_params(d, v, w):
    assert '\nparams = "flexible"' in w.scenario
    return _write(d, "s.toml", w.scenario.replace('\nparams = "flexible"', "\nparams = " + tomli_w.dumps({"x": v})
                                                  .split("=", 1)[1].strip(), 1))  # fmt: skip


NAME_SITES = {
    "params list": lambda d, v, w: (["params", "list", v], []),
    "params show": lambda d, v, w: (["params", "show", v], []),
    "params check": lambda d, v, w: (["params", "check", v], []),
    "trim": lambda d, v, w: (["trim", "--params", v, "--V", "7700", "--h", "88000"], []),
    "linearize": lambda d, v, w: (["linearize", "--params", v, "--V", "7700", "--h", "88000"], []),
    "linearize --outputs": lambda d, v, w: (["linearize", "--params", "rigid", "--V", "7700", "--h", "88000",
                                             "--outputs", v], []),
    "scenarios": lambda d, v, w: (["scenarios", v], []),
    "scenario show": lambda d, v, w: (["scenario", "show", v], []),
    "feasibility": lambda d, v, w: (["feasibility", v], []),
    "feasibility params": lambda d, v, w: (["feasibility", _scenario_params(d, v, w)], []),
    "simulate": lambda d, v, w: (["simulate", v, "--controller", "pca-repro"], []),
    "simulate --controller": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller", v], []),
    "simulate params": lambda d, v, w: (["simulate", _scenario_params(d, v, w), "--controller", "pca-repro"], []),
    "controllers": lambda d, v, w: (["controllers", v], []),
    "controller show": lambda d, v, w: (["controller", "show", v], []),
    "plot": lambda d, v, w: (["plot", v], []),
    "campaign list": lambda d, v, w: (["campaign", "list", v], []),
    "campaign show": lambda d, v, w: (["campaign", "show", v], []),
    "campaign show id": lambda d, v, w: (["campaign", "show", _PLAN_ID(d, v)], [".id"]),
    "campaign run": lambda d, v, w: (["campaign", "run", v, "--serial"], []),
    "campaign run id": lambda d, v, w: (["campaign", "run", _PLAN_ID(d, v), "--serial", "--no-progress"], [".id"]),
    "campaign run controller": lambda d, v, w: (["campaign", "run", _PLAN_CTRL(d, v), "--serial"], []),
    "campaign run scenario": lambda d, v, w: (["campaign", "run", _PLAN_SCEN(d, v), "--serial"], []),
    "campaign run --scheduler": lambda d, v, w: (["campaign", "run", "signs-full-repro-v1", "--scheduler", v],
                                                 ["--scheduler"]),
    "campaign report": lambda d, v, w: (["campaign", "report", v], []),
    "campaign replay": lambda d, v, w: (["campaign", "replay", v, "0", "--controller", "pca-repro"], []),
    "campaign replay --controller": lambda d, v, w: (["campaign", "replay", str(_copy(w, "camp", d)), "0",
                                                      "--controller", v], []),
    "search": lambda d, v, w: (["search", v], []),
    "search id": lambda d, v, w: (["search", _SEARCH_ID(d, v), "--serial"], [".id"]),
    "reproduce --out": lambda d, v, w: (["reproduce", "--out", str(d / "r" / v) + "\x00"], ["--out"]),
    "robustness run --controllers": lambda d, v, w: (["robustness", "run", "--out", str(d / "r"), "--controllers",
                                                      v], []),
    "robustness run --axes": lambda d, v, w: (["robustness", "run", "--out", str(d / "r"), "--axes", v],
                                              ["--axes"]),
    "robustness show": lambda d, v, w: (["robustness", "show", v], []),
}  # fmt: skip


@pytest.mark.parametrize("site", NAME_SITES.values(), ids=NAME_SITES.keys())
@QUICK
@given(value=NAMES)
@example(value="a\nb")  # plot, campaign report and replay, robustness show: the path quoted raw, two lines
@example(value="x" * 5000)  # --axes, --outputs, --scheduler, an unknown plan: lines of 600-5000 characters
@example(value="../escape")  # robustness run --controllers: refused after its output folder was made
def test_hostile_names(capsys, world, site, value):
    _refused(capsys, world, site, value)


CONTROL = st.builds(lambda a, h, b: a + h + b, _PLAIN, st.sampled_from(["\x00", "\n", "\r", "\t", "\x1b", "\u2028"]),
                    _PLAIN)  # fmt: skip
"""Names with a character that is not printable (a label may hold '/', it is never a path)."""

_INLINE = _named('id = "p"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\ncontrollers = [{ name = "NAME", '
                 'base = "pca-repro" }]\n')  # fmt: skip
_VARIANT = _named('id = "p"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\ncontrollers = ["pca-repro"]\n'
                  '[[variants]]\nname = "NAME"\n"reference.V.target" = 7750.0\n')  # fmt: skip
LABEL_SITES = {
    "campaign run inline controller": lambda d, v, w: (["campaign", "run", _INLINE(d, v), "--serial"], [".name"]),
    "campaign show inline controller": lambda d, v, w: (["campaign", "show", _INLINE(d, v)], [".name"]),
    "campaign run variant": lambda d, v, w: (["campaign", "run", _VARIANT(d, v), "--serial"], [".name"]),
    "plug-in name": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller", _write(
        d, "named.py", f"from hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n    name = {v!r}\n") + ":P"],
        ["its name"]),
}  # fmt: skip


@pytest.mark.parametrize("site", LABEL_SITES.values(), ids=LABEL_SITES.keys())
@QUICK
@given(value=CONTROL)
@example(value="a\nb")  # an inline controller or a variant named with a newline: accepted, the campaign flew
def test_names_that_are_not_printable(capsys, world, site, value):
    _refused(capsys, world, site, value)


IN_FILES = st.one_of(CONTROL, st.sampled_from(["a\rb", "a\x1bb", "a\x00b", "x" * 5000]))
"""Names written inside TOML files (a scenario's id, a parameter set's name): a character that is not printable, or
5000 characters."""


def _toml_str(v: str) -> str:
    return tomli_w.dumps({"x": v}).split("=", 1)[1].strip()


def _scenario_id(d, v, w):
    assert 'id = "paper-repro-v1"' in w.scenario
    return _write(d, "s.toml", w.scenario.replace('id = "paper-repro-v1"', f"id = {_toml_str(v)}", 1))


def _set_file(d, v):
    """A parameter file holding one set, named ``v``, beside the files that name it."""
    return _write(d, "v.toml", tomli_w.dumps({v: {"base": "rigid"}}))


def _scenario_set(d, v, w):
    _set_file(d, v)
    return _write(d, "s.toml", w.scenario.replace('\nparams = "flexible"', '\nparams = "v.toml"', 1))


def _plan_scenario(table):
    def make(d, v, w):
        if "params" in table:
            _set_file(d, v)
        body = "".join(f"{k} = {_toml_str(v) if x == 'NAME' else _toml_str(x)}\n" for k, x in table.items())
        return _write(d, "p.toml", 'id = "p"\ncontrollers = ["pca-repro"]\nhorizon_s = 1.0\n[scenario]\n' + body)

    return make


_INLINE_ID = _plan_scenario({"id": "NAME"})
_INLINE_SET = _plan_scenario({"id": "s", "params": "v.toml"})
NAMED_IN_FILES = {
    "scenario show id": lambda d, v, w: (["scenario", "show", _scenario_id(d, v, w)], ["scenario.id"]),
    "simulate scenario id": lambda d, v, w: (["simulate", _scenario_id(d, v, w), "--controller", "pca-repro"],
                                             ["scenario.id"]),
    "feasibility scenario id": lambda d, v, w: (["feasibility", _scenario_id(d, v, w)], ["scenario.id"]),
    "params show set": lambda d, v, w: (["params", "show", _set_file(d, v)], ["parameter set"]),
    "params check set": lambda d, v, w: (["params", "check", _set_file(d, v)], ["parameter set"]),
    "trim set": lambda d, v, w: (["trim", "--params", _set_file(d, v), "--V", "7700", "--h", "88000"],
                                 ["parameter set"]),
    "linearize set": lambda d, v, w: (["linearize", "--params", _set_file(d, v), "--V", "7700", "--h", "88000"],
                                      ["parameter set"]),
    "simulate scenario set": lambda d, v, w: (["simulate", _scenario_set(d, v, w), "--controller", "pca-repro"],
                                              ["parameter set"]),
    "campaign show scenario id": lambda d, v, w: (["campaign", "show", _INLINE_ID(d, v, w)], ["scenario.id"]),
    "campaign run scenario id": lambda d, v, w: (["campaign", "run", _INLINE_ID(d, v, w), "--serial",
                                                  "--no-progress"], ["scenario.id"]),
    "campaign run scenario set": lambda d, v, w: (["campaign", "run", _INLINE_SET(d, v, w), "--serial",
                                                   "--no-progress"], ["parameter set"]),
    "simulate controller name": lambda d, v, w: (["simulate", "paper-repro-v1", "--controller",
                                                  _write(d, "c.toml", f"name = {_toml_str(v)}\n")],
                                                 ["controller.name"]),
    "search scenario id": lambda d, v, w: (["search", _write(d, "s.toml", w.search.replace(
        'scenario = "paper-repro-v1"\n', "") + f"[scenario]\nid = {_toml_str(v)}\n"), "--serial", "--no-progress"],
        ["scenario.id"]),
}  # fmt: skip


@pytest.mark.parametrize("site", NAMED_IN_FILES.values(), ids=NAMED_IN_FILES.keys())
@QUICK
@given(value=IN_FILES)
@example(value="a\nb")  # a scenario's id, a set's name: accepted, and the summaries printed it on two lines
@example(value="x" * 5000)  # accepted: a summary line of 5000 characters
def test_names_inside_files(capsys, world, site, value):
    _refused(capsys, world, site, value)


NUL_SITES = {
    "simulate --out": lambda d, v, w: ["simulate", "paper-repro-v1", "--controller", "pca-repro", "--out", v],
    "campaign run --out": lambda d, v, w: ["campaign", "run", _write(d, "p.toml", w.plan), "--serial", "--out", v],
    "search --out": lambda d, v, w: ["search", _write(d, "s.toml", w.search), "--serial", "--out", v],
    "campaign replay --out": lambda d, v, w: ["campaign", "replay", str(_copy(w, "camp", d)), "0", "--controller",
                                              "pca-repro", "--out", v],
    "plot --out": lambda d, v, w: ["plot", str(_copy(w, "run-parquet", d)), "--out", v],
    "plot RUN": lambda d, v, w: ["plot", v],
    "linearize --plot": lambda d, v, w: ["linearize", "--params", "rigid", "--V", "7700", "--h", "88000", "--plot", v],
    "reproduce --out": lambda d, v, w: ["reproduce", "--out", v],
    "robustness run --out": lambda d, v, w: ["robustness", "run", "--out", v],
}  # fmt: skip


@pytest.mark.parametrize("site", NUL_SITES.values(), ids=NUL_SITES.keys())
@QUICK
@given(value=st.builds(lambda a, b: a + "\x00" + b, _PLAIN, _PLAIN))
@example(value="a\x00b")  # simulate and campaign run --out: ValueError (embedded null byte) traceback
def test_output_folders_holding_a_nul(capsys, world, site, value):
    _refused(capsys, world, lambda d, v, w: (site(d, v, w), []), value)


# ---- files that are not regular files ----------------------------------------------------------------------------
KINDS = st.sampled_from(["folder", "fifo", "/dev/zero"])


def _irregular(path: Path, kind: str) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        os.symlink("/dev/zero", path)
    return str(path)


def _plugin_plan(d, k):
    _irregular(d / "x.py", k)
    return _write(d, "p.toml", 'id = "p"\nscenario = "paper-repro-v1"\ncontrollers = ["x.py:P"]\nhorizon_s = 1.0\n')


def _params_plan(d, k):
    _irregular(d / "v.toml", k)
    return _write(d, "p.toml", 'id = "p"\ncontrollers = ["pca-repro"]\nhorizon_s = 1.0\n[scenario]\nid = "s"\n'
                               'params = "v.toml"\n')  # fmt: skip


def _scenario_with_params(d, k, w):
    _irregular(d / "v.toml", k)
    return _write(d, "s.toml", w.scenario.replace('\nparams = "flexible"', '\nparams = "v.toml"', 1))


def _in_folder(what, name):
    def make(d, k, w):
        folder = _copy(w, what, d)
        _irregular(folder / name, k)
        return str(folder)

    return make


def _search_folder(d, k, w):
    (d / "so").mkdir()
    _irregular(d / "so" / "search.json", k)
    return str(d / "so")


def _not_a_folder(argv_of):
    def site(d, k, w):
        if k == "folder":  # a folder is what an output folder is
            return None
        return argv_of(d, _irregular(d / "x", k), w), ["x"]

    return site


FILE_SITES = {
    "params show": lambda d, k, w: (["params", "show", _irregular(d / "x.toml", k)], ["x.toml"]),
    "params check": lambda d, k, w: (["params", "check", _irregular(d / "x.toml", k)], ["x.toml"]),
    "trim": lambda d, k, w: (["trim", "--params", _irregular(d / "x.toml", k), "--V", "7700", "--h", "88000"],
                             ["x.toml"]),
    "linearize": lambda d, k, w: (["linearize", "--params", _irregular(d / "x.toml", k), "--V", "7700", "--h",
                                   "88000"], ["x.toml"]),
    "scenario show": lambda d, k, w: (["scenario", "show", _irregular(d / "x.toml", k)], ["x.toml"]),
    "feasibility": lambda d, k, w: (["feasibility", _irregular(d / "x.toml", k)], ["x.toml"]),
    "feasibility params": lambda d, k, w: (["feasibility", _scenario_with_params(d, k, w)], ["v.toml"]),
    "simulate": lambda d, k, w: (["simulate", _irregular(d / "x.toml", k), "--controller", "pca-repro"], ["x.toml"]),
    "simulate params": lambda d, k, w: (["simulate", _scenario_with_params(d, k, w), "--controller", "pca-repro"],
                                        ["v.toml"]),
    "simulate --controller": lambda d, k, w: (["simulate", "paper-repro-v1", "--controller",
                                               _irregular(d / "x.toml", k)], ["x.toml"]),
    "simulate plug-in": lambda d, k, w: (["simulate", "paper-repro-v1", "--controller",
                                          _irregular(d / "x.py", k) + ":P"], ["x.py"]),
    "simulate --out": _not_a_folder(lambda d, x, w: ["simulate", "paper-repro-v1", "--controller", "pca-repro",
                                                     "--out", x]),
    "controller show": lambda d, k, w: (["controller", "show", _irregular(d / "x.toml", k)], ["x.toml"]),
    "controller show plug-in": lambda d, k, w: (["controller", "show", _irregular(d / "x.py", k) + ":P"], ["x.py"]),
    "plot metrics.json": lambda d, k, w: (["plot", _in_folder("run-parquet", "metrics.json")(d, k, w)],
                                          ["metrics.json"]),
    "plot timeseries.parquet": lambda d, k, w: (["plot", _in_folder("run-parquet", "timeseries.parquet")(d, k, w)],
                                                ["timeseries.parquet"]),
    "plot timeseries.csv": lambda d, k, w: (["plot", _in_folder("run-csv", "timeseries.csv")(d, k, w)],
                                            ["timeseries.csv"]),
    "campaign show": lambda d, k, w: (["campaign", "show", _irregular(d / "x.toml", k)], ["x.toml"]),
    "campaign run": lambda d, k, w: (["campaign", "run", _irregular(d / "x.toml", k), "--serial"], ["x.toml"]),
    "campaign run plug-in": lambda d, k, w: (["campaign", "run", _plugin_plan(d, k), "--serial"], ["x.py"]),
    "campaign run params": lambda d, k, w: (["campaign", "run", _params_plan(d, k), "--serial"],
                                            ["scenario.params"]),
    "campaign run plan.json": lambda d, k, w: (["campaign", "run", _write(d, "p.toml", w.plan), "--serial",
                                                "--no-progress", "--out", _in_folder("camp", "plan.json")(d, k, w)],
                                               ["plan.json"]),
    "campaign run --out": _not_a_folder(lambda d, x, w: ["campaign", "run", _write(d, "p.toml", w.plan), "--serial",
                                                         "--out", x]),
    "campaign report plan.json": lambda d, k, w: (["campaign", "report", _in_folder("camp", "plan.json")(d, k, w)],
                                                  ["plan.json"]),
    "campaign report part": lambda d, k, w: (["campaign", "report", _in_folder(
        "camp", "parts/chunk-00000.parquet")(d, k, w)], ["chunk-00000.parquet"]),
    "campaign replay plan.json": lambda d, k, w: (["campaign", "replay", _in_folder("camp", "plan.json")(d, k, w),
                                                   "0", "--controller", "pca-repro"], ["plan.json"]),
    "search": lambda d, k, w: (["search", _irregular(d / "x.toml", k)], ["x.toml"]),
    "search search.json": lambda d, k, w: (["search", _write(d, "s.toml", w.search), "--serial", "--no-progress",
                                            "--out", _search_folder(d, k, w)], ["search.json"]),
    "reproduce --out": _not_a_folder(lambda d, x, w: ["reproduce", "--out", x]),
    "robustness run --controllers": lambda d, k, w: (["robustness", "run", "--out", str(d / "r"), "--controllers",
                                                      _irregular(d / "x.toml", k)], ["x.toml"]),
    "robustness run plug-in": lambda d, k, w: (["robustness", "run", "--out", str(d / "r"), "--controllers",
                                                _irregular(d / "x.py", k) + ":P"], ["x.py"]),
    "robustness show margins.csv": lambda d, k, w: (["robustness", "show", _in_folder("study", "margins.csv")(d, k, w)],
                                                    ["margins.csv"]),
    "robustness show history.csv": lambda d, k, w: (["robustness", "show", _in_folder("study", "history.csv")(d, k, w)],
                                                    ["history.csv"]),
    "robustness show study.json": lambda d, k, w: (["robustness", "show", _in_folder("study", "study.json")(d, k, w)],
                                                   ["study.json"]),
}  # fmt: skip


@pytest.mark.parametrize("site", FILE_SITES.values(), ids=FILE_SITES.keys())
@settings(QUICK, max_examples=3)
@given(kind=KINDS)
@example(kind="fifo")  # a plug-in file, plan.json, metrics.json, timeseries.csv, search.json: the read blocked
@example(kind="/dev/zero")  # a plug-in file: read until the memory ran out; metrics.json: MemoryError after 10 s
@example(kind="folder")  # plan.json: the run left its .lock; search.json: refused after evals/ was made
def test_files_that_are_not_regular_files(capsys, world, site, kind):
    _refused(capsys, world, site, kind)


# ---- truncated and garbage result files --------------------------------------------------------------------------
JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.text(max_size=6),
                           lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                           max_leaves=6)  # fmt: skip
DAMAGE = st.one_of(
    st.tuples(st.just("cut"), st.floats(min_value=0.0, max_value=0.9)),
    st.tuples(st.just("bytes"), st.binary(max_size=200)),
    st.tuples(st.just("json"), JSON_VALUES.map(json.dumps)),
)
"""A file cut short (a part of its bytes kept), replaced by random bytes, or by a JSON document of another shape."""


def _damage(path: Path, damage) -> None:
    mode, arg = damage
    if mode == "cut":
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * arg)])
    elif mode == "bytes":
        path.write_bytes(arg)
    else:
        path.write_text(arg)


def _damaged(what, name, cut=True):
    """``what`` copied with ``name`` damaged (a text table is not cut: a shorter table is still a table)."""

    def make(d, damage, w):
        if damage[0] == "cut" and not cut:
            return None
        folder = _copy(w, what, d)
        _damage(folder / name, damage)
        return str(folder)

    return make


DAMAGE_SITES = {
    "plot metrics.json": lambda d, x, w: (["plot", _damaged("run-parquet", "metrics.json")(d, x, w)], ["run-parquet"]),
    "plot timeseries.parquet": lambda d, x, w: (["plot", _damaged("run-parquet", "timeseries.parquet")(d, x, w)],
                                                ["run-parquet"]),
    "plot timeseries.csv": lambda d, x, w: (None if x[0] == "cut" else (
        ["plot", _damaged("run-csv", "timeseries.csv")(d, x, w)], ["run-csv"])),
    "campaign report plan.json": lambda d, x, w: (["campaign", "report", _damaged("camp", "plan.json")(d, x, w)],
                                                  ["plan.json"]),
    "campaign report part": lambda d, x, w: (["campaign", "report", _damaged("camp", "parts/chunk-00001.parquet")(
        d, x, w)], ["chunk-00001.parquet"]),
    "campaign replay plan.json": lambda d, x, w: (["campaign", "replay", _damaged("camp", "plan.json")(d, x, w), "0",
                                                   "--controller", "pca-repro"], ["plan.json"]),
    "campaign run plan.json": lambda d, x, w: (["campaign", "run", _write(d, "p.toml", w.plan), "--serial",
                                                "--no-progress", "--out", _damaged("camp", "plan.json")(d, x, w)],
                                               ["plan.json"]),
    "robustness show margins.csv": lambda d, x, w: (None if x[0] == "cut" else (
        ["robustness", "show", _damaged("study", "margins.csv")(d, x, w)], ["study"])),
    "robustness show history.csv": lambda d, x, w: (None if x[0] == "cut" else (
        ["robustness", "show", _damaged("study", "history.csv")(d, x, w)], ["study"])),
    "robustness show study.json": lambda d, x, w: (["robustness", "show", _damaged("study", "study.json")(d, x, w)],
                                                   ["study"]),
}  # fmt: skip


def _search_json(d, damage, w):
    (d / "so").mkdir()
    (d / "so" / "search.json").write_text(json.dumps({"fingerprint": "0" * 16, "plan": "tiny-search"}))
    _damage(d / "so" / "search.json", damage)
    return ["search", _write(d, "s.toml", w.search), "--serial", "--no-progress", "--out", str(d / "so")], ["so"]


DAMAGE_SITES["search search.json"] = _search_json


@pytest.mark.parametrize("site", DAMAGE_SITES.values(), ids=DAMAGE_SITES.keys())
@QUICK
@given(damage=DAMAGE)
@example(damage=("json", "{}"))  # robustness show: a study.json without its hash, shown as study '?'
@example(damage=("bytes", b"{"))  # robustness show: a history.csv that is no table, accepted
@example(damage=("json", "[]"))  # search: search.json that is no object: AttributeError traceback
def test_truncated_and_garbage_files(capsys, world, site, damage):
    _refused(capsys, world, site, damage)


# ---- malformed campaign folders ----------------------------------------------------------------------------------
WRONG = {  # for each field of the manifest, values it cannot hold
    "fingerprint": st.one_of(st.none(), st.booleans(), st.integers(), st.lists(st.text(max_size=3), max_size=2)),
    "plan": st.one_of(st.none(), st.booleans(), st.integers(), st.text(max_size=8), st.lists(st.integers())),
    "plan.id": st.one_of(st.none(), st.integers(), NAMES),
    "plan.samples": st.one_of(st.none(), st.text(max_size=4), st.integers(max_value=0),
                              st.integers(min_value=10**6 + 1)),
    "plan.chunk_size": st.one_of(st.none(), st.text(max_size=4), st.integers(max_value=0)),
    "plan.controllers": st.one_of(st.none(), st.integers(), st.lists(st.integers(), max_size=2), st.just({})),
    "plan.scenario": st.one_of(st.none(), st.integers(), st.lists(st.integers(), max_size=2)),
}  # fmt: skip
LAYOUTS = ["parts is a file", "plan.json missing", "plan.json a folder"]
FOLDERS = st.one_of(
    st.sampled_from(sorted(WRONG)).flatmap(lambda k: st.tuples(st.just(k), WRONG[k])),
    st.tuples(st.sampled_from(LAYOUTS), st.none()),
)


def _malformed(d, change, w) -> Path:
    camp = _copy(w, "camp", d)
    key, value = change
    if key == "parts is a file":
        shutil.rmtree(camp / "parts")
        (camp / "parts").write_text("")
    elif key == "plan.json missing":
        (camp / "plan.json").unlink()
    elif key == "plan.json a folder":
        (camp / "plan.json").unlink()
        (camp / "plan.json").mkdir()
    else:
        doc = json.loads((camp / "plan.json").read_text())
        head, _, tail = key.partition(".")
        if tail:
            doc[head][tail] = value
        else:
            doc[head] = value
        (camp / "plan.json").write_text(json.dumps(doc))
    return camp


def _run_into(d, change, w):
    if change[0] not in ("fingerprint", "plan", *LAYOUTS):  # the run reads the fingerprint, not the plan it holds
        return None
    return ["campaign", "run", _write(d, "p.toml", w.plan), "--serial", "--no-progress", "--out",
            str(_malformed(d, change, w))], [_NAMED]  # fmt: skip


def _replay(d, change, w):
    if change[0] == "parts is a file":  # a replay reads the plan, not the parts
        return None
    return ["campaign", "replay", str(_malformed(d, change, w)), "0", "--controller", "pca-repro"], [_NAMED]


_NAMED = ("plan.json", "(resolved)", "camp")  # the manifest, the plan it holds, or the folder
FOLDER_SITES = {
    "campaign report": lambda d, c, w: (["campaign", "report", str(_malformed(d, c, w))], [_NAMED]),
    "campaign replay": _replay,
    "campaign run": _run_into,
}


@pytest.mark.parametrize("site", FOLDER_SITES.values(), ids=FOLDER_SITES.keys())
@settings(QUICK, max_examples=8)
@given(change=FOLDERS)
@example(change=("parts is a file", None))  # campaign report: a report of no rows, status 0
@example(change=("plan.json a folder", None))  # campaign run: refused, its .lock left in the folder
def test_malformed_campaign_folders(capsys, world, site, change):
    _refused(capsys, world, site, change)


# ---- broken plug-ins ---------------------------------------------------------------------------------------------
BODY = {
    "import raises": "raise RuntimeError({m!r})\n",
    "import exits": "import sys\n\nsys.exit(3)\n",
    "syntax error": "def broken(:\n",
    "constructor raises": "from hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n    name = 'p'\n\n"
                          "    def __init__(self):\n        raise ValueError({m!r})\n",
    "name not text": "from hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n    name = 5\n",
    "initial_state raises": "from hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n    name = 'p'\n\n"
                            "    def initial_state(self, setup):\n        raise RuntimeError({m!r})\n",
    "initial_state too long": "import numpy as np\nfrom hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n"
                              "    name = 'p'\n\n    def initial_state(self, setup):\n        return np.zeros(99)\n",
    "parameters a string": "from hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n    name = 'p'\n\n"
                           "    def parameters(self, setup):\n        return {m!r}\n",
    "parameters a matrix": "import numpy as np\nfrom hfvlab.control.pi import PIKnown\n\n\nclass P(PIKnown):\n"
                           "    name = 'p'\n\n    def parameters(self, setup):\n        return np.ones((2, 2))\n",
}  # fmt: skip
LOADING = ("import raises", "import exits", "syntax error", "constructor raises", "name not text")
"""What goes wrong when the class is loaded; the others go wrong when its closed loop is set up."""
NEEDLE = {"import raises": "plug.py", "import exits": "SystemExit", "syntax error": "SyntaxError",
          "constructor raises": "constructing P", "name not text": "its name", "initial_state raises": "initial_state",
          "initial_state too long": "initial_state", "parameters a string": "parameters",
          "parameters a matrix": "parameters"}  # fmt: skip
PLUGINS = st.tuples(st.sampled_from(sorted(BODY)), st.text(max_size=20))


def _plug(d, plugin) -> str:
    kind, message = plugin
    return _write(d, "plug.py", BODY[kind].format(m=message)) + ":P"


def _plug_plan(d, plugin, base=False):
    _plug(d, plugin)
    if base:
        return _write(d, "p.toml", 'id = "p"\nscenario = "paper-repro-v1"\nhorizon_s = 1.0\n[search]\n'
                                   'base = "plug.py:P"\n[search.parameters."gains.Q.kappa"]\nlow = 1.0\nhigh = 10.0\n')
    return _write(d, "p.toml", 'id = "p"\nscenario = "paper-repro-v1"\ncontrollers = ["plug.py:P"]\nsamples = 1\n'
                               "horizon_s = 1.0\n")  # fmt: skip


def _loading_only(argv_of):
    def site(d, plugin, w):
        if plugin[0] not in LOADING:  # showing a plug-in does not set it up
            return None
        return argv_of(d, plugin), [NEEDLE[plugin[0]]]

    return site


PLUGIN_SITES = {
    "simulate": lambda d, p, w: (["simulate", "paper-repro-v1", "--controller", _plug(d, p), "--horizon", "1",
                                  "--out", str(d / "o")], [NEEDLE[p[0]]]),
    "controller show": _loading_only(lambda d, p: ["controller", "show", _plug(d, p)]),
    "campaign show": _loading_only(lambda d, p: ["campaign", "show", _plug_plan(d, p)]),
    "campaign run": lambda d, p, w: (["campaign", "run", _plug_plan(d, p), "--serial", "--no-progress"],
                                     [NEEDLE[p[0]]]),
    "search": lambda d, p, w: (["search", _plug_plan(d, p, base=True), "--serial", "--no-progress"], []),
    "robustness run": lambda d, p, w: (["robustness", "run", "--serial", "--no-progress", "--out", str(d / "r"),
                                        "--controllers", _plug(d, p)], [NEEDLE[p[0]]]),
}  # fmt: skip


@pytest.mark.parametrize("site", PLUGIN_SITES.values(), ids=PLUGIN_SITES.keys())
@settings(QUICK, max_examples=8)
@given(plugin=PLUGINS)
@example(plugin=("constructor raises", "ctor"))  # every command: ValueError traceback
@example(plugin=("initial_state raises", "boom\nsecond"))  # campaign run, robustness run: every row failed, status 0
@example(plugin=("name not text", ""))  # simulate without --out: TypeError after the flight, naming its folder
def test_broken_plugins(capsys, world, site, plugin):
    _refused(capsys, world, site, plugin)


# ---- a full disk ---------------------------------------------------------------------------------------------------
def _disk(argv_of):
    return lambda d, limit, w: (argv_of(d, w), ["File too large"])


DISK_SITES = {
    "simulate --out parquet": _disk(lambda d, w: ["simulate", "paper-repro-v1", "--controller", "pca-repro",
                                                  "--horizon", "0.05", "--out", str(d / "o")]),
    "simulate --out mat": _disk(lambda d, w: ["simulate", "paper-repro-v1", "--controller", "pca-repro", "--horizon",
                                              "0.05", "--format", "mat", "--out", str(d / "o")]),
    "simulate (default folder)": _disk(lambda d, w: ["simulate", "paper-repro-v1", "--controller", "pca-repro",
                                                     "--horizon", "0.05", "--format", "csv"]),
    "campaign run": _disk(lambda d, w: ["campaign", "run", _write(d, "p.toml", w.plan), "--serial", "--no-progress"]),
    "search": _disk(lambda d, w: ["search", _write(d, "s.toml", w.search), "--serial", "--no-progress", "--out",
                                  str(d / "o")]),
    "campaign report": _disk(lambda d, w: ["campaign", "report", str(_copy(w, "camp", d))]),
    "campaign replay": _disk(lambda d, w: ["campaign", "replay", str(_copy(w, "camp", d)), "0", "--controller",
                                           "pca-repro"]),
    "plot": _disk(lambda d, w: ["plot", str(_copy(w, "run-parquet", d))]),
    "plot --out": _disk(lambda d, w: ["plot", str(_copy(w, "run-parquet", d)), "--out", str(d / "o")]),
    "linearize --plot": _disk(lambda d, w: ["linearize", "--params", "rigid", "--V", "7700", "--h", "88000", "--plot",
                                            str(d / "o")]),
    "reproduce": _disk(lambda d, w: ["reproduce", "--out", str(d / "o"), "--horizon", "0.05", "--mc-samples", "1",
                                     "--serial", "--no-progress"]),
    "robustness run": _disk(lambda d, w: ["robustness", "run", "--out", str(d / "o"), "--serial", "--no-progress",
                                          "--controllers", "pca-repro", "--axes", "delay"]),
}  # fmt: skip


@pytest.mark.parametrize("site", DISK_SITES.values(), ids=DISK_SITES.keys())
@settings(QUICK, max_examples=1)
@given(limit=st.integers(min_value=0, max_value=3000))
@example(limit=0)  # campaign run: its lock unnamed ("a file could not be written"), hfvlab-campaigns/ left behind;
# search: search.json and evals/ left; replay: a half-written replay; plot, linearize: the new --out folder left
# (reproduce and robustness run met this contract before their folder was tried first; what they did wrong, flights
# before the refusal and --force removing the cache, is pinned in tests/test_hostile_inputs.py)
def test_a_full_disk(capsys, world, site, limit):
    _refused(capsys, world, site, limit, fsize=limit)


def test_every_command_is_generated():
    """Each command of ``hfvlab --help`` (and each action of the commands that have them) meets a family above."""
    from hfvlab.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    commands = set()
    for name, p in sub.choices.items():
        actions = [a for a in p._actions if getattr(a, "choices", None) and a.dest.endswith("_command")]
        commands |= {f"{name} {act}" for act in actions[0].choices} if actions else {name}
    covered = {" ".join(k.split()[:2]) for table in (NUMBER_SITES, NAME_SITES, LABEL_SITES, NAMED_IN_FILES, NUL_SITES,
                                                      FILE_SITES, DAMAGE_SITES, FOLDER_SITES, PLUGIN_SITES, DISK_SITES)
               for k in table}  # fmt: skip
    covered = {c if c in commands else c.split()[0] for c in covered}
    missing = sorted(c for c in commands if c not in covered and c.split()[0] not in covered)
    assert not missing, missing
