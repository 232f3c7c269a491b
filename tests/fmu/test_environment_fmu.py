"""The built Environment and WrenchSetpoint FMUs through fmpy: validation, alone in contact, direct
feed-through, state restore (the generic checks of every FMU are in test_all_fmus.py)."""

import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from buildtools.build import FMU_SOURCES, build_fmu

pytestmark = pytest.mark.fmu
MODELS = ("Environment", "WrenchSetpoint")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    build_dir = tmp_path_factory.mktemp("environment_fmus")
    sources = {s.model_name: s for s in FMU_SOURCES}
    return {name: build_fmu(sources[name], build_dir=build_dir) for name in MODELS}


@pytest.mark.parametrize("name", MODELS)
def test_fmu_validates_and_declares_the_feed_through(fmus, name):
    assert validate_fmu(str(fmus[name])) == []
    md = read_model_description(str(fmus[name]))
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    if name == "Environment":
        assert deps["f_z"] == {"x", "y", "z", "alpha", "beta", "gamma", "vx", "vy", "vz", "wx", "wy", "wz"}
    else:
        assert all(not d for d in deps.values())


def test_environment_alone_pressed_statically_gives_k_times_depth(fmus):
    """Inputs held 0.2 mm inside a ceiling of 1e7 N/m: 2 kN down on the top member, at every step."""
    res = simulate_fmu(str(fmus["Environment"]), stop_time=0.01, step_size=1e-3, output_interval=1e-3,
                       start_values={"z": 1.6002, "tool_z": 0.1, "plane_z": 1.7, "stiffness": 1e7})
    np.testing.assert_allclose(res["f_z"], -2000.0, rtol=1e-9)
    np.testing.assert_allclose(res["normal_force"], 2000.0, rtol=1e-9)
    np.testing.assert_allclose(res["penetration"], 2e-4, rtol=1e-9)


def test_environment_feed_through_and_state_restore(fmus):
    path = fmus["Environment"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="env")
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vr["push_force"], vr["push_start"], vr["push_duration"]], [300.0, 0.003, 0.004])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.setReal([vr["z"]], [1.5001])  # tool 0.1 mm into the default ceiling (plane at 1.6 m)
        assert slave.getReal([vr["f_z"]])[0] == pytest.approx(-1000.0)  # seen before any doStep
        t, rows = 0.0, []
        for k in range(8):
            if k == 2:
                state = slave.getFMUstate()
            slave.setReal([vr["vz"]], [1e-3 * k])
            slave.doStep(t, 1e-3)
            t += 1e-3
            rows.append(slave.getReal([vr["f_z"], vr["push"]]))
        slave.setFMUstate(state)
        again = []
        for k in range(2, 8):
            slave.setReal([vr["vz"]], [1e-3 * k])
            slave.doStep(2e-3 + (k - 2) * 1e-3, 1e-3)
            again.append(slave.getReal([vr["f_z"], vr["push"]]))
        assert np.array_equal(np.array(rows[2:]), np.array(again))
        pushes = [r[1] for r in rows]
        # on for 0.003 < t < 0.007, evaluated at the end of each step (row k: t = (k + 1) ms)
        assert pushes[:3] == [0.0] * 3 and pushes[3:6] == [300.0] * 3 and pushes[7] == 0.0
        slave.terminate()
    finally:
        slave.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def test_wrench_setpoint_alone_gives_its_trapezoid(fmus):
    res = simulate_fmu(str(fmus["WrenchSetpoint"]), stop_time=0.5, step_size=0.05, output_interval=0.05,
                       start_values={"f_d_z_hold": 2000.0})
    z = dict(zip(res["time"].round(6), res["f_d_z"], strict=True))
    assert z[0.1] == 0.0 and z[0.15] == pytest.approx(2000.0) and z[0.3] == pytest.approx(2000.0)
    assert z[0.4] == pytest.approx(0.0, abs=1e-9)
