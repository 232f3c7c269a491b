"""resources/requirements.txt checked at fmi2Instantiate (a runtime without numpy, with a too-old or
a broken numpy: NULL and a message naming the package and the command that installs it), and
`harness doctor` / `harness deploy`, which must say what the C side does."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy
import pytest
from host_support import REPO, BuiltFmu
from test_fmi2_host import assert_clean_failure, broken_copy, run_host

VARIABLE = "STEWART_FMU_PYTHON"
HARNESS = [sys.executable, "-m", "harness.cli"]


def bare_venv(folder: Path) -> Path:
    """A venv of the build's base interpreter without any package; its python3."""
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    return folder / "bin" / "python3"


def fake_numpy(venv: Path, version: str, body: str = "") -> None:
    """A numpy distribution of `version` in the venv (metadata and a package whose code is `body`)."""
    site = next((venv / "lib").glob("python3.*/site-packages"))
    (site / "numpy").mkdir()
    (site / "numpy" / "__init__.py").write_text(body or f"__version__ = {version!r}\n")
    info = site / f"numpy-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: numpy\nVersion: {version}\n")


def release(exe: Path) -> str:
    return subprocess.run([str(exe), "-c", "import platform; print(platform.python_version())"],
                          capture_output=True, text=True, check=True).stdout.strip()


def test_a_runtime_without_numpy_is_refused_naming_it_and_the_install_command(
        host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    python = bare_venv(tmp_path / "venv")
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: str(tmp_path / "venv")},
                      n_steps=2)
    assert_clean_failure(result, 5, f"numpy is missing in Python {release(python)} ({python}): this FMU "
                         f"needs numpy>=1.26 (tested {numpy.__version__}); install it: {python} -m pip "
                         "install 'numpy>=1.26'", "fmi2_host: fmi2Instantiate returned NULL")


def test_a_too_old_numpy_is_refused_before_it_is_imported(host_exe: Path, toy_fmu: BuiltFmu,
                                                          tmp_path: Path) -> None:
    python = bare_venv(tmp_path / "venv")
    fake_numpy(tmp_path / "venv", "1.19.0", body="raise SystemExit('imported')\n")
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: str(python)}, n_steps=2)
    assert_clean_failure(result, 5, f"numpy 1.19.0 in Python {release(python)} ({python}) is too old: "
                         "this FMU needs numpy>=1.26",
                         f"upgrade it: {python} -m pip install --upgrade 'numpy>=1.26'")


def test_a_numpy_that_does_not_import_is_refused(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    python = bare_venv(tmp_path / "venv")
    fake_numpy(tmp_path / "venv", numpy.__version__, body="raise ImportError('broken C extension')\n")
    result = run_host(host_exe, toy_fmu, env={"PATH": "/usr/bin:/bin", VARIABLE: str(python)}, n_steps=2)
    assert_clean_failure(result, 5, f"numpy {numpy.__version__} in Python", "does not import (ImportError: "
                         "broken C extension); reinstall it")


def test_every_built_fmu_states_numpy_at_its_tested_version() -> None:
    import zipfile

    from buildtools.build import FMU_SOURCES
    from buildtools.requirements import parse_requirements

    fmus = [REPO / "build" / "fmus" / f"{s.model_name}.fmu" for s in FMU_SOURCES]
    if not all(f.is_file() for f in fmus):
        pytest.skip("the FMUs are not built (make build)")
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as zf:
            found = parse_requirements(zf.read("resources/requirements.txt").decode())
        assert ("numpy", "1.26", numpy.__version__) in [(r.distribution, r.minimum, r.tested) for r in found]


# ------------------------------------------------------------------ harness doctor = the C side
_C_CHOICE = re.compile(r"logPythonRuntime: Python (\S+) at (.+?) \(libpython [^)]*\): (.*)$", re.M)
_DOCTOR_CHOICE = re.compile(r"a host without Python uses Python (\S+) at (.+?): (.*)$", re.M)


def doctor(fmu_folder: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([*HARNESS, "doctor", str(fmu_folder)], capture_output=True, text=True, timeout=300,
                          cwd=REPO, env=env)


@pytest.mark.parametrize("case", ["build", "variable", "path", "bare", "none"])
def test_doctor_says_what_the_c_host_then_does(host_exe: Path, toy_fmu: BuiltFmu, tmp_path: Path,
                                               case: str) -> None:
    fmu = toy_fmu if case in ("build", "variable", "bare") else broken_copy(toy_fmu, tmp_path,
                                                                           executable="/nonexistent/python")
    env = {"PATH": "/usr/bin:/bin"}
    if case == "variable":
        env[VARIABLE] = sys.prefix
    elif case == "bare":
        env[VARIABLE] = str(bare_venv(tmp_path / "venv"))
    elif case == "path":
        (tmp_path / "bin").mkdir()
        (tmp_path / "bin" / "python3").symlink_to(sys.executable)
        env["PATH"] = f"{tmp_path / 'bin'}:/usr/bin:/bin"
    elif case == "none":
        (tmp_path / "empty").mkdir()
        env["PATH"] = str(tmp_path / "empty")
    hosted = run_host(host_exe, fmu, env=env, n_steps=2)
    said = doctor(fmu.unzipped, {**env, "PYTHONPATH": str(REPO)})
    assert said.returncode in (0, 1), said.stderr
    assert said.returncode == (0 if hosted.returncode == 0 else 1), (said.stdout, hosted.stderr)
    if case == "none":
        assert "no usable Python found" in said.stdout and "no usable Python found" in hosted.stderr
        return
    assert _DOCTOR_CHOICE.findall(said.stdout) == _C_CHOICE.findall(hosted.stderr), (said.stdout,
                                                                                      hosted.stderr)
    if case == "bare":
        assert "missing numpy is missing in" in said.stdout and "numpy is missing in" in hosted.stderr


def test_deploy_names_what_it_installs(toy_fmu: BuiltFmu, tmp_path: Path) -> None:
    python = bare_venv(tmp_path / "venv")
    out = subprocess.run([*HARNESS, "deploy", "--dry-run", "--tested", "--python", str(python),
                          str(toy_fmu.fmu)], capture_output=True, text=True, cwd=REPO, check=True).stdout
    pin = f"numpy=={numpy.__version__}"
    assert out.splitlines() == [f"deploying into {python}: {pin}",
                                f"{sys.executable} -m pip --python {python} install {pin}"]
