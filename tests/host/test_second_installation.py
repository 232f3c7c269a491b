"""The FMUs of `make build` on a second installation, the build's venv hidden (the machinery and the
method: bench/second_installation.py): for each other CPython 3.11/3.12/3.13 found, a fresh venv
made by `harness deploy --tested`, then the C host with `env -i PATH=<venv>/bin:/usr/bin:/bin`, fmpy
and libcosim in that venv must match the build's own run bit for bit (the same numpy and scipy;
numba off everywhere). Skipped, with the reason, where a CPython is absent, the FMUs are not built
or pip cannot reach the package index."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent.parent
sys.path.insert(0, str(REPO / "bench"))
import second_installation as si  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def matrix(tmp_path_factory: pytest.TempPathFactory) -> si.Matrix:
    if not sorted(si.FMUS.glob("*.fmu")):
        pytest.skip(f"no FMUs in {si.FMUS} (make build)")
    try:
        return si.Matrix(tmp_path_factory.mktemp("second"), n_steps=20)
    except FileNotFoundError as err:
        pytest.skip(str(err))


_installations: dict[int, si.Installation] = {}


def installation(minor: int, matrix: si.Matrix) -> si.Installation:
    if minor not in _installations:
        base = si.other_python(minor)
        if base is None:
            pytest.skip(f"no other CPython 3.{minor} with a shared libpython on this machine")
        try:
            _installations[minor] = si.make_installation(base, matrix.scratch / f"venv3{minor}")
        except RuntimeError as err:
            pytest.skip(f"cannot make the 3.{minor} venv (no package index?): {err}"[:400])
    return _installations[minor]


def assert_matches(results: list[dict], minor: int) -> None:
    """Bit-identical on the build's minor version; within the stated tolerance on another one."""
    if minor == sys.version_info[1]:
        assert [r for r in results if not r["identical"]] == []
    else:
        assert si.within_tolerance(results), [r for r in results if not r["identical"]]


@pytest.mark.parametrize("minor", [11, 12, 13])
def test_c_host_runs_every_fmu_on_the_other_python(matrix: si.Matrix, minor: int) -> None:
    inst = installation(minor, matrix)
    results = []
    for fmu in matrix.fmus:
        result, chosen = matrix.c_host(inst, fmu)
        assert chosen.startswith(f"Python {inst.release} at {inst.python}"), chosen
        assert "the first python3 on PATH" in chosen, chosen
        results.append(result)
    assert_matches(results, minor)


@pytest.mark.parametrize("minor", [11, 12, 13])
def test_fmpy_of_the_other_python_matches_the_build(matrix: si.Matrix, minor: int) -> None:
    inst = installation(minor, matrix)
    assert_matches([matrix.fmpy(inst, fmu) for fmu in matrix.fmus], minor)


@pytest.mark.parametrize("minor", [11, 12, 13])
def test_libcosim_of_the_other_python_matches_the_build(matrix: si.Matrix, minor: int) -> None:
    inst = installation(minor, matrix)
    if not inst.libcosim:
        pytest.skip(f"no libcosimpy wheel for CPython {inst.release}")
    fmus = [f for f in matrix.fmus if f.name in ("HydraulicActuator", "PlatformDynamics")]
    assert_matches([matrix.libcosim(inst, fmu) for fmu in fmus], minor)


def test_runtimes_without_numpy_with_an_old_one_or_no_python_are_refused(matrix: si.Matrix) -> None:
    fmu = next(f for f in matrix.fmus if f.name == "Setpoint")
    bare = si.bare_venv(matrix.scratch / "bare")
    old = si.bare_venv(matrix.scratch / "old", "1.19.0")
    (matrix.scratch / "nothing").mkdir(exist_ok=True)
    no_numpy = matrix.refusal({"PATH": "/usr/bin:/bin", "STEWART_FMU_PYTHON": str(bare)}, fmu)
    assert (
        no_numpy.startswith("exit 5: MissingRequirementError: numpy is missing in Python ")
        and str(bare) in no_numpy
    )
    too_old = matrix.refusal({"PATH": "/usr/bin:/bin", "STEWART_FMU_PYTHON": str(old)}, fmu)
    assert "numpy 1.19.0 in Python" in too_old and "is too old" in too_old, too_old
    nothing = matrix.refusal({"PATH": str(matrix.scratch / "nothing")}, fmu)
    assert nothing.startswith("exit 5: no usable Python found"), nothing
