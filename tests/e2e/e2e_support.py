"""Fixtures of the end-to-end tests: toy FMUs built once per session, scenario writers, the CLI."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from buildtools.ssp_write import SystemWriter, write_ssv

REPO = Path(__file__).resolve().parents[2]
TOY_DIR = Path(__file__).resolve().parent / "toy_fmus"
TOYS = {"ToySource": "toy_source_fmu.py", "ToyGain": "toy_gain_fmu.py", "ToyLag": "toy_lag_fmu.py"}

# Built in a subprocess so the toy modules are never imported into the test process.
_BUILD = """
import sys
from pathlib import Path
from buildtools.fmi_export import build_python_fmu
out, toys = Path(sys.argv[1]), Path(sys.argv[2])
for pair in sys.argv[4:]:
    name, script = pair.split("=")
    build_python_fmu(toys / script, out / f"{name}.fmu")
"""


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Folder with ToySource.fmu, ToyGain.fmu and ToyLag.fmu."""
    out = tmp_path_factory.mktemp("toy_fmus")
    subprocess.run(
        [
            sys.executable,
            "-c",
            _BUILD,
            str(out),
            str(TOY_DIR),
            str(REPO),
            *(f"{k}={v}" for k, v in TOYS.items()),
        ],
        check=True,
        cwd=out,
    )
    return out


SRC_CONNECTORS = [("y", "output", "Real", "m")]
GAIN_CONNECTORS = [("u", "input", "Real", "m"), ("y", "output", "Real", "m")]
LAG_CONNECTORS = [("u", "input", "Real", "m"), ("w", "input", "Real", "N"), ("y", "output", "Real", "m")]


def chain_system(stop: float = 1.0, step: float = 0.01, gain_step: float | None = None) -> SystemWriter:
    """src (step 0.5 m at 0.1 s) -> gain (k = 2) -> lag (tau = 0.05 s)."""
    w = SystemWriter("chain", start=0.0, stop=stop, step=step)
    w.component("src", "resources/ToySource.fmu", SRC_CONNECTORS, parameters="src.ssv")
    w.component("gain", "resources/ToyGain.fmu", GAIN_CONNECTORS, parameters="gain.ssv", step=gain_step)
    w.component("lag", "resources/ToyLag.fmu", LAG_CONNECTORS, parameters="lag.ssv")
    w.connect("src", "y", "gain", "u")
    w.connect("gain", "y", "lag", "u")
    return w


def write_parameters(folder: Path) -> None:
    write_ssv(folder / "src.ssv", "src", [("t_step", 0.1, "s"), ("amplitude", 0.5, "m")])
    write_ssv(folder / "gain.ssv", "gain", [("k", 2.0, "1")])
    write_ssv(folder / "lag.ssv", "lag", [("tau", 0.05, "s")])


def make_folder(
    folder: Path, fmus: Path, system: SystemWriter, models: tuple[str, ...] = tuple(TOYS)
) -> Path:
    """An unpacked archive: SystemStructure.ssd, the .ssv files, resources/<Model>.fmu."""
    system.write(folder)
    write_parameters(folder)
    (folder / "resources").mkdir(exist_ok=True)
    for m in models:
        shutil.copy2(fmus / f"{m}.fmu", folder / "resources" / f"{m}.fmu")
    return folder


@pytest.fixture
def chain_folder(tmp_path: Path, toy_fmus: Path) -> Callable[..., Path]:
    """Factory: an unpacked chain archive under tmp_path (keyword arguments go to chain_system)."""

    def make(name: str = "chain", **kw) -> Path:
        return make_folder(tmp_path / name, toy_fmus, chain_system(**kw))

    return make


@pytest.fixture
def chain_ssp(tmp_path: Path, toy_fmus: Path) -> Path:
    """The chain packed with buildtools.ssp_pack into tmp_path/chain.ssp."""
    from buildtools.ssp_pack import pack_scenario

    src = tmp_path / "src"
    src.mkdir()
    chain_system().write(src)
    write_parameters(src)
    return pack_scenario(src, toy_fmus, tmp_path / "chain.ssp")


def run_cli(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """`python -m harness.cli ...` in a subprocess (text output captured)."""
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    """Non-zero exit, no traceback, one `harness: error:` line containing every fragment."""
    assert proc.returncode != 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("harness: error:")]
    assert len(lines) == 1, proc.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]
