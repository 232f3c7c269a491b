"""The adaptive master (harness.master.adaptive) on a split linear oscillator with a known solution.

Two toy FMUs (tests/master/oscillator_fmus): a mass (force in, position and velocity out, exact for
a force held over the step) and a spring-damper (F = -k x - c v, direct feed-through). The coupled
system is the damped oscillator m x'' + c x' + k x = 0 from x0 at rest, solved in closed form.
"""

from __future__ import annotations

import filecmp
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from buildtools.ssp_write import SystemWriter, write_ssv
from harness.coupling import make_coupling
from harness.master import Execution, GaussSeidel, InputOverride, Jacobi
from harness.master.adaptive import AdaptiveMaster, AdaptiveSettings
from harness.run import RunOptions, prepare, run_scenario

REPO = Path(__file__).resolve().parents[2]
TOYS = {"ToyMass": "toy_mass_fmu.py", "ToySpring": "toy_spring_fmu.py"}
M, K, C, X0 = 1.0, (2 * math.pi) ** 2, 0.8, 0.1
STEP, STOP = 0.01, 4.0

_BUILD = """
import sys
from pathlib import Path
from buildtools.fmi_export import build_python_fmu
out, toys = Path(sys.argv[1]), Path(sys.argv[2])
for pair in sys.argv[3:]:
    name, script = pair.split("=")
    build_python_fmu(toys / script, out / f"{name}.fmu")
"""


def exact(t: np.ndarray) -> np.ndarray:
    """x(t) of m x'' + c x' + k x = 0, x(0) = X0, x'(0) = 0 (underdamped)."""
    w0 = math.sqrt(K / M)
    zeta = C / (2 * math.sqrt(K * M))
    wd = w0 * math.sqrt(1 - zeta**2)
    return X0 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An unpacked archive: mass <-> spring, the FMUs built once."""
    root = tmp_path_factory.mktemp("oscillator")
    subprocess.run([sys.executable, "-c", _BUILD, str(root), str(Path(__file__).parent / "oscillator_fmus"),
                    *(f"{k}={v}" for k, v in TOYS.items())], check=True, cwd=root)
    w = SystemWriter("oscillator", start=0.0, stop=STOP, step=STEP)
    w.component("mass", "resources/ToyMass.fmu", [("F", "input", "Real", "N"), ("x", "output", "Real", "m"),
                                                   ("v", "output", "Real", "m/s")], parameters="mass.ssv")
    spring = [("x", "input", "Real", "m"), ("v", "input", "Real", "m/s"), ("F", "output", "Real", "N")]
    w.component("spring", "resources/ToySpring.fmu", spring, parameters="spring.ssv")
    w.connect("mass", "x", "spring", "x")
    w.connect("mass", "v", "spring", "v")
    w.connect("spring", "F", "mass", "F")
    folder = root / "archive"
    w.write(folder)
    write_ssv(folder / "mass.ssv", "mass", [("m", M, "kg"), ("x0", X0, "m")])
    write_ssv(folder / "spring.ssv", "spring", [("k", K, "N/m"), ("c", C, "N.s/m")])
    (folder / "resources").mkdir()
    for name in TOYS:
        (folder / "resources" / f"{name}.fmu").write_bytes((root / f"{name}.fmu").read_bytes())
    return folder


def run(archive: Path, out: Path, **kw):
    options = RunOptions(output=out, progress=False, variables=["mass.x"], **kw)
    result = run_scenario(archive, options)
    data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return result, data[:, 0], data[:, 1]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_min_step_equal_max_step_is_the_fixed_step_run_bit_for_bit(oscillator, tmp_path, algorithm):
    run(oscillator, tmp_path / "fixed.csv", algorithm=algorithm, step=0.005)
    result, _t, _x = run(oscillator, tmp_path / "adaptive.csv", algorithm=algorithm, step=0.005,
                         tolerance=1e-6, min_step=0.005, max_step=0.005)
    assert result.adaptive.accepted == round(STOP / 0.005) and result.adaptive.rejected == 0
    assert filecmp.cmp(tmp_path / "fixed.csv", tmp_path / "adaptive.csv", shallow=False)


#: the global error over the tolerance's absolute share (tolerance x the nominal size X0), measured
#: at 1e-3 and 1e-4: defect 44 / 42, doubling 283 / 137 (the bound is the stated factor)
ERROR_FACTOR = {"defect": 100.0, "doubling": 400.0}


@pytest.mark.parametrize("estimate", ["defect", "doubling"])
def test_the_error_follows_the_tolerance(oscillator, tmp_path, estimate):
    errors = []
    for tol in (1e-3, 1e-4):
        _r, t, x = run(oscillator, tmp_path / f"{tol}.csv", tolerance=tol, error_estimate=estimate,
                       min_step=1e-5)
        errors.append(float(np.max(np.abs(x - exact(t)))))
    # ten times tighter: the error at least five times smaller, within the stated factor at each
    assert errors[1] < errors[0] / 5, errors
    for tol, err in zip((1e-3, 1e-4), errors, strict=True):
        assert err < ERROR_FACTOR[estimate] * tol * X0, (tol, err)


def test_the_step_grows_after_the_transient(oscillator, tmp_path):
    result, _t, _x = run(oscillator, tmp_path / "a.csv", tolerance=1e-4)
    steps = np.array(result.adaptive.steps)  # (t_end, h, err, rejections)
    early = steps[steps[:, 0] < 1.0, 1].mean()
    late = steps[steps[:, 0] > 3.0, 1].mean()
    # the amplitude decays as exp(-0.4 t): the step of a relative-and-absolute test grows with it
    assert late > 1.3 * early, (early, late)


def test_an_override_time_is_hit_and_the_output_interval_kept(oscillator, tmp_path):
    event = InputOverride("spring", "c", 2.0, t_start=1.2345)
    result, t, _x = run(oscillator, tmp_path / "a.csv", tolerance=1e-4, events=[event])
    # the override acts where it would at the fixed first step, 0.01 s: from 1.24 s on; a step ends there
    assert any(abs(s[0] - 1.24) < 1e-12 for s in result.adaptive.steps)
    _r, t, _x = run(oscillator, tmp_path / "b.csv", tolerance=1e-4, interval=0.05)
    assert np.allclose(t, np.arange(len(t)) * 0.05, rtol=0, atol=1e-12) and abs(t[-1] - STOP) < 1e-12


@pytest.mark.parametrize("algorithm", [GaussSeidel, Jacobi])
def test_a_rejected_step_restores_every_state_bit_for_bit(oscillator, tmp_path, algorithm):
    from harness.fmu import FmuSlave

    prep = prepare(oscillator, tmp_path, RunOptions())
    slaves = [FmuSlave(c.name, prep.loaded.unzipdirs[c.source], prep.loaded.models[c.source])
              for c in prep.scenario.components.values()]
    for s in slaves:
        for name, value in prep.parameters.get(s.name, []):
            s.set_value(name, value)
    ex = Execution(slaves, prep.connections, STEP, 0.0, algorithm(make_coupling("midpoint")))
    try:
        ex.initialize(STOP)
        master = AdaptiveMaster(ex, AdaptiveSettings(tolerance=1e-4, first_step=STEP))
        for n in range(0, 5 * 1024, 1024):  # a few steps: the coupling has a history
            master.macro_step(n, 1024)
            master.record.append((n + 1024, ex.joint("Real").copy()))
        before = (ex.joint("Real").copy(), [s.get_value("x") for s in slaves if s.name == "mass"])
        master.save()
        master.macro_step(5 * 1024, 2048)
        first = ex.joint("Real").copy()
        master.restore()
        assert np.array_equal(ex.joint("Real"), before[0])
        assert [s.get_value("x") for s in slaves if s.name == "mass"] == before[1]
        master.macro_step(5 * 1024, 2048)
        assert np.array_equal(ex.joint("Real"), first)  # the retried step is the same step
        assert not np.array_equal(first, before[0])
    finally:
        ex.terminate()


def test_fixed_point_iterations_keep_the_error_and_are_counted(oscillator, tmp_path):
    explicit, t0, x0 = run(oscillator, tmp_path / "e.csv", tolerance=1e-3, min_step=1e-5)
    iterated, t1, x1 = run(oscillator, tmp_path / "i.csv", tolerance=1e-3, min_step=1e-5, iterations=3)
    err0 = float(np.max(np.abs(x0 - exact(t0))))
    err1 = float(np.max(np.abs(x1 - exact(t1))))
    assert iterated.adaptive.iterations > iterated.adaptive.accepted / 2 and explicit.adaptive.iterations == 0
    assert err1 < ERROR_FACTOR["defect"] * 1e-3 * X0 and err1 < 2 * err0, (err0, err1)


def test_adaptive_options_are_checked(oscillator, tmp_path):
    from harness.errors import ProblemsError

    for options in (RunOptions(min_step=1e-3), RunOptions(tolerance=1e-3, min_step=0.02, max_step=0.01),
                    RunOptions(tolerance=-1.0), RunOptions(tolerance=1e-3, error_estimate="guess")):
        with pytest.raises(ProblemsError):
            run_scenario(oscillator, RunOptions(**{**options.__dict__, "output": tmp_path / "x.csv",
                                                   "progress": False}))
