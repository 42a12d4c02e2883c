"""The notebooks of notebooks/, each executed fresh in a kernel of this interpreter and checked against the API.

Each notebook runs with nbclient in a new kernel started from ``sys.executable`` (a kernel spec written for the
test, so that no other Python's ``python3`` kernel can be picked up; a cell appended to the executed copy prints the
kernel's interpreter and package), in a folder of the test, with a timeout per cell. No cell may raise, and one number
each notebook prints is compared with the same quantity computed here through the API (flown first: a cold cache is
then compiled by this process, and the kernel only loads it): a notebook that runs but prints nonsense fails.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

import hfvlab
from hfvlab.sim.simulate import simulate

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
CELL_TIMEOUT_S = 900
"""Per cell. Each test flies its API value before the notebook, so that a cold cache is compiled by the test's process
(which the rest of the suite shares) and the kernel loads it; a kernel that compiled the family's loop itself took
7 min here on 2 cores shared by other work."""
KERNEL = "hfvlab-test-python"
NUMBER = r"([-+0-9.eE]+)"
_WHERE = "import sys, hfvlab\nprint('KERNEL', sys.executable, hfvlab.__file__)"


@pytest.fixture(scope="module")
def kernels(tmp_path_factory) -> Path:
    """A kernel spec folder holding one kernel: ipykernel on this interpreter."""
    folder = tmp_path_factory.mktemp("kernels")
    (folder / KERNEL).mkdir()
    spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": "hfvlab test", "language": "python"}  # fmt: skip
    (folder / KERNEL / "kernel.json").write_text(json.dumps(spec))
    return folder


def execute(name: str, kernels: Path, where: Path) -> list[str]:
    """Run notebook ``name`` in ``where``; the text each code cell printed or returned (stdout and text/plain)."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(_WHERE))
    km = KernelManager(kernel_name=KERNEL, kernel_spec_manager=KernelSpecManager(kernel_dirs=[str(kernels)]))
    NotebookClient(nb, km=km, timeout=CELL_TIMEOUT_S, resources={"metadata": {"path": str(where)}}).execute()
    texts = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        errors = [o for o in cell.outputs if o.output_type == "error"]
        assert not errors, f"{name}: a cell raised {errors[0].ename}: {errors[0].evalue}"
        parts = [o.text for o in cell.outputs if o.output_type == "stream" and o.name == "stdout"]
        parts += [o.data["text/plain"] for o in cell.outputs if "data" in o and "text/plain" in o.data]
        texts.append("\n".join(parts))
    kernel_line = texts[-1].split()
    assert kernel_line[1:] == [sys.executable, hfvlab.__file__], f"{name}: the kernel ran {kernel_line[1:]}"
    return texts[:-1]


def printed(texts: list[str], pattern: str) -> re.Match[str]:
    """The first match of ``pattern`` in the notebook's printed text."""
    found = re.search(pattern, "\n".join(texts))
    assert found, f"nothing printed matches {pattern!r}"
    return found


def test_quick_start(kernels, tmp_path):
    api = simulate("paper-repro-v1", "pca-guarded", method="auto")  # first: a cold cache is compiled here, once
    texts = execute("01_quick_start.ipynb", kernels, tmp_path)
    iae = float(printed(texts, rf"\nIAE_h = {NUMBER} ft s").group(1))
    assert api.ok and iae == pytest.approx(api.metrics["IAE_h"], rel=1e-9)
    # the index recomputed from the record agrees with the accumulated one (both printed by the notebook)
    assert float(printed(texts, rf"IAE_h from the record = {NUMBER} ft s").group(1)) == pytest.approx(iae, rel=1e-6)
    printed(texts, r"CONSTRAINT_VIOLATED Q left its constraint box")  # the design as printed, on paper-v1


def test_your_own_controller(kernels, tmp_path):
    api = simulate("paper-nominal-v1", "pca-track", horizon=60.0, method="auto")
    texts = execute("02_your_own_controller.ipynb", kernels, tmp_path)
    iae = float(printed(texts, rf"pca-track: OK, IAE_h = {NUMBER} ft s").group(1))
    assert iae == pytest.approx(api.metrics["IAE_h"], rel=1e-9)
    printed(texts, r"my-cascade: OK, IAE_h")  # the plug-in flies the directions it assumes
    printed(texts, r"my-cascade: DIVERGED at t = 0\.\d+ s")  # and diverges within 1 s with both reversed
    # the plug-in's IAE_h is larger than the preset's, as the notebook says
    assert float(printed(texts, rf"my-cascade: OK, IAE_h = {NUMBER} ft s").group(1)) > 10 * iae


def test_campaign(kernels, tmp_path):
    # pattern Phi- de- is paper-repro-v1 as registered (both actuators reversed), flown with the plan's 30 s and
    # the campaigns' default method
    api = simulate("paper-repro-v1", "pca-guarded", horizon=30.0, method="auto")
    texts = execute("03_campaign.ipynb", kernels, tmp_path)
    printed(texts, r"\n12 rows")  # 3 controllers x 4 fault patterns
    iae = float(printed(texts, rf"Phi- de- / pca-guarded: OK, IAE_h = {NUMBER} ft s").group(1))
    assert api.ok and iae == pytest.approx(api.metrics["IAE_h"], rel=1e-9)
    again = float(printed(texts, rf"pca-guarded flown again: OK, IAE_h = {NUMBER} ft s").group(1))
    assert again == iae
    report = tmp_path / "nb-runs" / "faults"
    assert (report / "report.md").is_file() and (report / "campaign_indices.png").is_file()
