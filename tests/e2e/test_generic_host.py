"""The generic host runs an SSP archive of other FMUs with no Stewart code loaded: a toy system of
two Reference-FMU-style FMUs (tests/e2e/toy_fmus), packed into an .ssp, run by the CLI in a fresh
interpreter that then lists the modules it imported."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from e2e_support import GAIN_CONNECTORS, SRC_CONNECTORS

from buildtools.ssp_pack import pack_scenario
from buildtools.ssp_write import SystemWriter, write_ssv
from harness.results import read_csv

#: run the CLI, then print the modules of this project's Stewart code the process imported (the
#: FMUs' own bundled copies are imported under FMU-unique names, `fmus_<digest>`, and do not count)
_RUN = """
import json, sys
from harness.cli import main
code = main(sys.argv[1:])
stewart = sorted(m for m in sys.modules
                 if m.split(".")[0] in ("fmus", "studies", "buildtools") or m.startswith("harness.plugins.")
                 or m in ("harness.metrics", "harness.plot"))
print(json.dumps({"code": code, "stewart": stewart}))
"""


@pytest.fixture
def toy_ssp(tmp_path: Path, toy_fmus: Path) -> Path:
    """src (a 0.5 m step at 0.1 s) -> gain (k = 3), packed with buildtools.ssp_pack."""
    src = tmp_path / "src"
    src.mkdir()
    w = SystemWriter("toy", start=0.0, stop=0.3, step=0.01)
    w.component("src", "resources/ToySource.fmu", SRC_CONNECTORS, parameters="src.ssv")
    w.component("gain", "resources/ToyGain.fmu", GAIN_CONNECTORS, parameters="gain.ssv")
    w.connect("src", "y", "gain", "u")
    w.write(src)
    write_ssv(src / "src.ssv", "src", [("t_step", 0.1, "s"), ("amplitude", 0.5, "m")])
    write_ssv(src / "gain.ssv", "gain", [("k", 3.0, "1")])
    return pack_scenario(src, toy_fmus, tmp_path / "toy.ssp")


def test_a_toy_system_runs_with_no_stewart_module_loaded(toy_ssp: Path, tmp_path: Path):
    out = tmp_path / "toy.csv"
    proc = subprocess.run([sys.executable, "-c", _RUN, "run", str(toy_ssp), "--output", str(out),
                           "--coupling", "zoh", "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report == {"code": 0, "stewart": []}, proc.stderr
    cols = read_csv(out)
    assert list(cols) == ["time", "src.y", "gain.y"]
    assert len(cols["time"]) == 31
    # the gain's law at every recorded point (Gauss-Seidel, held inputs: the gain steps on the
    # source's new value), and the step
    assert np.array_equal(cols["gain.y"], 3.0 * cols["src.y"])
    assert cols["src.y"][0] == 0.0 and cols["src.y"][-1] == 0.5


def test_the_probe_sees_a_stewart_module_when_one_is_loaded(toy_ssp: Path, tmp_path: Path):
    """The check above can fail: the same probe after importing the Stewart plug-in lists it."""
    probe = _RUN.replace("code = main", "import harness.plugins.stewart\ncode = main")
    proc = subprocess.run([sys.executable, "-c", probe, "run", str(toy_ssp), "--output",
                           str(tmp_path / "t.csv"), "--quiet"], capture_output=True, text=True, timeout=300)
    stewart = json.loads(proc.stdout.strip().splitlines()[-1])["stewart"]
    assert "harness.plugins.stewart" in stewart and "fmus.common.vocabulary" in stewart


def test_a_toy_figure_is_drawn_with_the_generic_layout_and_no_stewart_module(toy_ssp: Path, tmp_path: Path):
    png = tmp_path / "toy.png"
    args = ["run", str(toy_ssp), "--output", str(tmp_path / "t.csv"), "--plot", str(png), "--quiet"]
    proc = subprocess.run([sys.executable, "-c", _RUN, *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    stewart = json.loads(proc.stdout.strip().splitlines()[-1])["stewart"]
    assert stewart == ["harness.plot"]  # the generic figures only
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
