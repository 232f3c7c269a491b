"""The built controller FMUs through fmpy: validation, stand-alone simulation, FMU state restore."""

import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from buildtools.build import FMU_SOURCES, build_fmu
from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_H
from fmus.common.parameters import REFERENCE

pytestmark = pytest.mark.fmu
MODELS = ("Setpoint", "RateController", "ForceController")


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    build_dir = tmp_path_factory.mktemp("controller_fmus")
    sources = {s.model_name: s for s in FMU_SOURCES}
    return {name: build_fmu(sources[name], build_dir=build_dir) for name in MODELS}


@pytest.mark.parametrize("name", MODELS)
def test_fmu_validates(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


def test_setpoint_alone_gives_the_papers_move(fmus):
    res = simulate_fmu(str(fmus["Setpoint"]), stop_time=0.2, step_size=0.01, output_interval=0.01)
    z = dict(zip(res["time"].round(6), res["z_d"], strict=True))
    assert z[0.09] == 1.4 and z[0.1] == pytest.approx(1.402) and z[0.2] == pytest.approx(1.402)


def test_rate_controller_alone_answers_a_step_in_its_desired_pose(fmus):
    res = simulate_fmu(
        str(fmus["RateController"]),
        stop_time=0.01,
        step_size=0.001,
        output_interval=0.001,
        start_values={"kp": 1.0, "z_d": 1.402},
    )
    L_nom = inverse_kinematics(Geometry.reference(), np.array([0, 0, 1.4, 0, 0, 0])).length
    L_up = inverse_kinematics(Geometry.reference(), np.array([0, 0, 1.402, 0, 0, 0])).length
    np.testing.assert_allclose(res["i[1]"][-1], 1.0 * (L_up[0] - L_nom[0]), rtol=1e-9)  # too short: extend


def test_force_controller_alone_holds_zero_at_the_setpoint(fmus):
    res = simulate_fmu(str(fmus["ForceController"]), stop_time=0.01, step_size=0.001, output_interval=0.001)
    assert np.all(res["xs[1]"] == 0.0)
    H = jacobian_H(Geometry.reference(), np.array(REFERENCE.nominal_pose))
    assert res["cond_H"][-1] == pytest.approx(np.linalg.cond(H), rel=1e-9)


def test_direct_dependencies_are_declared(fmus):
    md = read_model_description(str(fmus["RateController"]))
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert deps["i[2]"] == {
        "L[2]",
        "Ldot[2]",
        "x_d",
        "y_d",
        "z_d",
        "alpha_d",
        "beta_d",
        "gamma_d",
        "vx_d",
        "vy_d",
        "vz_d",
        "wx_d",
        "wy_d",
        "wz_d",
    }
    md = read_model_description(str(fmus["ForceController"]))
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert "F_meas[3]" in deps["xs[3]"] and "F_meas[2]" not in deps["xs[3]"]
    assert deps["ff_z"] == set()


def _run_with_restore(path, name, start_values, inputs, steps, h):
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(path)
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for key, value in start_values.items():
            if isinstance(value, bool):
                fmu.setBoolean([vr[key]], [value])
            elif isinstance(value, int):
                fmu.setInteger([vr[key]], [value])
            else:
                fmu.setReal([vr[key]], [value])
        fmu.exitInitializationMode()
        outputs = [vr[v.name] for v in md.modelVariables if v.causality == "output"]
        t = 0.0
        for k in range(steps):
            for key, value in inputs(k).items():
                fmu.setReal([vr[key]], [value])
            fmu.doStep(t, h)
            t += h
        def three_steps() -> list:
            rows = []
            for k in range(steps, steps + 3):
                for key, value in inputs(k).items():
                    fmu.setReal([vr[key]], [value])
                fmu.doStep(t + (k - steps) * h, h)
                rows.append(fmu.getReal(outputs))
            return rows

        state = fmu.getFMUstate()
        first = three_steps()
        fmu.setFMUstate(state)
        second = three_steps()
        fmu.freeFMUstate(state)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    return first, second


@pytest.mark.parametrize("name", MODELS)
def test_state_restore_is_bit_identical(fmus, name):
    if name == "ForceController":
        # the restore point is inside the weight-estimation window: the estimator state matters
        start = {"gravity_ff": True, "t_ff_start": 0.0, "t_ff_end": 0.0045}

        def inputs(k):
            rng = np.random.default_rng(k)  # the same inputs at step k in both runs
            return {f"F_meas[{j}]": 400.0 + 50 * rng.standard_normal() for j in range(1, 7)} | {
                "z": 1.4 - 1e-4 * k
            }
    elif name == "RateController":
        start = {}

        def inputs(k):
            rng = np.random.default_rng(k)
            return {f"L[{j}]": 1.387 + 1e-4 * rng.standard_normal() for j in range(1, 7)}
    else:
        start = {"profile": 2, "amplitude_z": 0.01, "t_start": 0.0}

        def inputs(k):
            return {}

    first, second = _run_with_restore(str(fmus[name]), name, start, inputs, steps=3, h=0.001)
    assert first == second
    assert len({tuple(r) for r in first}) > 1  # the outputs do move over the compared steps
