"""The built HydraulicActuator FMU through fmpy: validation, standalone simulation, FMI state,
feed-through and error reporting across the C boundary."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from buildtools.build import FMU_SOURCES, build_fmu
from fmus.hydraulics.actuator import ActuatorParams

P = ActuatorParams()
OUTPUTS = ["F", "F_meas", "p1", "p2", "xs", "Q1", "Q2"]


@pytest.fixture(scope="session")
def fmu_file(tmp_path_factory):
    source = next(s for s in FMU_SOURCES if s.model_name == "HydraulicActuator")
    return build_fmu(source, tmp_path_factory.mktemp("hydraulics_fmu"))


@pytest.fixture
def slave(fmu_file):
    md = read_model_description(str(fmu_file))
    unzipdir = extract(str(fmu_file))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="limb1",
    )
    fmu.instantiate(loggingOn=True)
    fmu.vr = {v.name: v.valueReference for v in md.modelVariables}
    yield fmu
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    shutil.rmtree(unzipdir, ignore_errors=True)


def _init(fmu, **reals):
    fmu.setupExperiment(startTime=0.0)
    if reals:
        fmu.setReal([fmu.vr[k] for k in reals], list(reals.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def _get(fmu, names=OUTPUTS):
    return fmu.getReal([fmu.vr[k] for k in names])


def test_fmu_validates(fmu_file):
    assert validate_fmu(str(fmu_file)) == []


def test_model_structure_declares_the_feedthrough(fmu_file):
    md = read_model_description(str(fmu_file))
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["F"] == ["L", "Ldot"] and deps["F_meas"] == ["L", "Ldot"]
    assert all(deps[k] == [] for k in OUTPUTS if k not in ("F", "F_meas"))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["F"] == "N" and units["p2"] == "Pa" and units["Q2"] == "m3/s"


def test_runs_alone_under_simulate_fmu(fmu_file):
    """Proportional valve opened to 0.2 mm, limb held still: chamber 2 fills towards supply."""
    res = simulate_fmu(
        str(fmu_file),
        stop_time=0.2,
        step_size=1e-3,
        output_interval=1e-3,
        start_values={"valve_type": 2, "xs_cmd": 2.0e-4},
        output=OUTPUTS,
    )
    assert res["F"][0] == pytest.approx(0.0, abs=1e-6)
    assert all(np.isfinite(res[k]).all() for k in OUTPUTS)
    assert np.all(np.diff(res["p2"]) >= -1e-6) and res["p2"][-1] > 0.99 * P.ps
    assert res["xs"][-1] == pytest.approx(2.0e-4, rel=1e-9)


def test_saved_state_restores_bit_identically(slave):
    _init(slave)
    slave.setReal([slave.vr["i"], slave.vr["Ldot"]], [0.4 * P.i_rated, 0.03])
    for k in range(5):
        slave.doStep(k * 1e-3, 1e-3)
    state = slave.getFMUstate()
    blob = slave.serializeFMUstate(state)
    runs = []
    for restore in ("memory", "bytes"):
        if restore == "memory":
            slave.setFMUstate(state)
        else:
            slave.setFMUstate(slave.deSerializeFMUstate(blob))
        outs = []
        for k in range(5, 15):
            slave.doStep(k * 1e-3, 1e-3)
            outs.append(_get(slave))
        runs.append(outs)
    slave.setFMUstate(state)
    fresh = []
    for k in range(5, 15):
        slave.doStep(k * 1e-3, 1e-3)
        fresh.append(_get(slave))
    assert runs[0] == runs[1] == fresh
    slave.freeFMUstate(state)


def test_force_feedthrough_across_the_c_boundary(slave):
    _init(slave)
    slave.doStep(0.0, 1e-3)
    F0 = _get(slave, ["F"])[0]
    slave.setReal([slave.vr["Ldot"]], [0.2])
    assert _get(slave, ["F"])[0] - F0 == pytest.approx(-P.c * 0.2, rel=1e-9)


def test_nan_input_is_an_fmi_error_not_garbage(slave):
    _init(slave)
    slave.setReal([slave.vr["L"]], [float("nan")])
    with pytest.raises(Exception, match="(?i)discard|error|fail"):
        slave.doStep(0.0, 1e-3)


def test_nan_written_in_place_is_fmi2discard_naming_the_input_and_the_instance_goes_on(slave, capfd):
    """fmi2SetReal writes into the slave's array of Reals in place: a NaN among them still refuses
    the step (fmi2Discard, status 2) with the input named. The instance is then in stepFailed (FMI
    2.0): a state saved before the step brings it back, and valid inputs step again."""
    from fmpy.fmi1 import FMICallException

    _init(slave)
    names = ["i", "L", "Ldot"]
    good = _get(slave, names)
    saved = slave.getFMUstate()
    slave.setReal([slave.vr[n] for n in names], [good[0], good[1], float("nan")])
    with pytest.raises(FMICallException) as caught:
        slave.doStep(0.0, 1e-3)
    assert caught.value.status == 2
    assert "input Ldot is not finite (nan)" in capfd.readouterr().out
    with pytest.raises(FMICallException):  # stepFailed: no new inputs, no step before a restore
        slave.setReal([slave.vr[n] for n in names], good)
    assert "fmi2SetReal: not allowed in state stepFailed" in capfd.readouterr().out
    slave.setFMUstate(saved)
    slave.freeFMUstate(saved)
    slave.setReal([slave.vr[n] for n in names], good)
    slave.doStep(0.0, 1e-3)
    assert all(math.isfinite(x) for x in _get(slave, ["F", "p1", "p2"]))


def test_bad_parameter_fails_initialisation_naming_it(slave, capfd):
    slave.setupExperiment(startTime=0.0)
    slave.setReal([slave.vr["beta"]], [0.0])
    slave.enterInitializationMode()
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException) as caught:  # the call that detects it returns fmi2Error
        slave.exitInitializationMode()
    assert caught.value.status == 3  # fmi2Error
    assert "parameter beta must be > 0" in capfd.readouterr().out
