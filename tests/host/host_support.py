"""Fixtures of the FMI-host tests: the compiled C importer and built FMUs (built once)."""

from __future__ import annotations

import pickle
import re
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from buildtools.build import FMU_SOURCES

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
TOY_SCRIPT = HERE / "toy_host_fmu.py"
TOY_README = HERE / "toy_README.md"
#: The real FMUs the importer must run: every FMU the project builds.
REAL_FMUS = tuple(source.model_name for source in FMU_SOURCES)


@dataclass(frozen=True)
class BuiltFmu:
    """A built .fmu, its unzipped copy and what the host needs to know about it."""

    name: str
    fmu: Path
    unzipped: Path
    identifier: str
    guid: str


def _toy_readme(folder: Path) -> Path:
    """The toy README next to the plot it references (a real PNG made with matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    readme = folder / "README.md"
    shutil.copy2(TOY_README, readme)
    fig, ax = plt.subplots(figsize=(4, 3))
    t = [0.1 * i for i in range(11)]
    ax.plot(t, [2.0 * 0.5 * ti * ti for ti in t], label="x")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("x (m)")
    ax.legend()
    fig.savefig(folder / "toy_plot.png", dpi=50)
    plt.close(fig)
    return readme


def unzip(fmu: Path, dest: Path, name: str) -> BuiltFmu:
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    md = read_model_description(str(fmu))
    return BuiltFmu(name, fmu, dest, md.coSimulation.modelIdentifier, md.guid)


def _compile_host(source: str, folder: Path, *libs: str) -> Path:
    """tests/host/<source> compiled with the machine's C compiler."""
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on this machine")
    include = Path(fmpy.__file__).parent / "c-code"
    exe = folder / Path(source).stem
    cmd = [cc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{include}", "-o", str(exe),
           str(HERE / source), "-ldl", *libs]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return exe


@pytest.fixture(scope="session")
def host_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The generic FMI 2.0 host tests/host/fmi2_host.c (compiled once per session)."""
    return _compile_host("fmi2_host.c", tmp_path_factory.mktemp("host"))


@pytest.fixture(scope="session")
def hostile_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/host/fmi2_hostile.c: FMI calls in any order with any arguments (script and fuzz)."""
    return _compile_host("fmi2_hostile.c", tmp_path_factory.mktemp("hostile"), "-lm")


@pytest.fixture(scope="session")
def threads_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/host/fmi2_threads.c: several FMUs instantiated at the same moment from threads."""
    return _compile_host("fmi2_threads.c", tmp_path_factory.mktemp("threads"), "-lpthread")


@pytest.fixture(scope="session")
def toy_fmu(tmp_path_factory: pytest.TempPathFactory) -> BuiltFmu:
    """The toy FMU built as `harness build` builds every FMU, with its documentation page."""
    from buildtools.fmi_export import build_python_fmu
    from buildtools.fmu_postprocess import adapter_variables, add_documentation

    root = tmp_path_factory.mktemp("toy")
    fmu = build_python_fmu(TOY_SCRIPT, root / "ToyHost.fmu")
    add_documentation(fmu, _toy_readme(root / "readme"), adapter_variables(TOY_SCRIPT))
    return unzip(fmu, root / "unzipped", "ToyHost")


_real_cache: dict[str, BuiltFmu] = {}


def real_fmu(name: str, tmp_path_factory: pytest.TempPathFactory) -> BuiltFmu:
    """A real FMU built into the tmp dir as `harness build` builds it."""
    from buildtools.build import FMU_SOURCES, build_fmu

    if name in _real_cache:
        return _real_cache[name]
    source = next(s for s in FMU_SOURCES if s.model_name == name)
    if not source.script.exists():
        pytest.skip(f"{name}: adapter {source.script.relative_to(REPO)} does not exist yet")
    root = tmp_path_factory.mktemp(name)
    fmu = build_fmu(source, root)
    _real_cache[name] = unzip(fmu, root / "unzipped", name)
    return _real_cache[name]


class _Touch:
    """Unpickling this runs `touch <path>`: what the old pickle-based state did with such bytes."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        import os

        return (os.system, (f"touch {self.path}",))


def hostile_state(folder: Path) -> tuple[Path, Path]:
    """A state file that would create the canary file if anything unpickled it."""
    canary = folder / "canary"
    state = folder / "hostile.state"
    state.write_bytes(pickle.dumps({"values": _Touch(canary)}))
    pickle.loads(state.read_bytes())  # the file does what it says (then the canary is removed)
    assert canary.exists()
    canary.unlink()
    return state, canary


def genuine_valgrind_reports(reports: str) -> str:
    """The valgrind reports without two documented false positives: CPython's small-object allocator
    probing its own arenas (`address_in_range`, CPython's Misc/README.valgrind) and the word-wise
    string compares of glibc's dynamic loader reading RPATH strings (`str*` called from dl-load.c)."""
    blocks = re.split(r"==\d+== \n", reports)
    loader = re.compile(r"at 0x[0-9A-Fa-f]+: str\w+ \(")
    return "".join(b for b in blocks if "address_in_range" not in b
                   and not ("dl-load.c" in b and loader.search(b)))
def cpython(minor: int) -> str | None:
    """A CPython 3.<minor> that runs on this machine (this one first), or None."""
    from buildtools.fmi_export import candidate_interpreters

    for exe in candidate_interpreters(minor):
        try:
            ran = subprocess.run([exe, "-I", "-c", "import sys; print(sys.version_info[1])"],
                                 capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if ran.returncode == 0 and ran.stdout.strip() == str(minor):
            return exe
    return None
