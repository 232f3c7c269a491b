"""The export library's Reals fast path (fmus/export/fmi2_python.c `prepare`, slave.py
`real_reader`/`real_writer`) through fmpy: the prepared accessors follow the host's value-reference
arrays (same length, other content), decline what the general path refuses, and die with the slave
at fmi2Reset."""

from __future__ import annotations

import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from buildtools.build import FMU_SOURCES, build_fmu

OUTPUTS = ["F", "F_meas", "p1", "p2", "xs", "Q1", "Q2"]


@pytest.fixture(scope="module")
def fmu_file(tmp_path_factory):
    source = next(s for s in FMU_SOURCES if s.model_name == "HydraulicActuator")
    return build_fmu(source, tmp_path_factory.mktemp("fast_path_fmu"))


@pytest.fixture
def fmu(fmu_file):
    md = read_model_description(str(fmu_file))
    unzipdir = extract(str(fmu_file))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="limb")
    slave.instantiate(loggingOn=True)
    slave.vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    yield slave
    slave.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)


def _one_by_one(fmu, names):
    return [fmu.getReal([fmu.vr[n]])[0] for n in names]


def test_arrays_of_one_length_and_other_content_read_their_own_variables(fmu) -> None:
    fmu.setReal([fmu.vr["i"]], [0.004])
    fmu.doStep(0.0, 1e-3)
    expected = dict(zip(OUTPUTS, _one_by_one(fmu, OUTPUTS), strict=True))
    assert len(set(expected.values())) > 3  # distinct values, so a mix-up shows
    for names in (OUTPUTS, OUTPUTS[::-1], ["p1", "p2"], ["p2", "p1"], ["Q1", "p1"], OUTPUTS):
        assert fmu.getReal([fmu.vr[n] for n in names]) == [expected[n] for n in names]


def test_writes_through_alternating_arrays_reach_the_model(fmu) -> None:
    pairs = [("i", 0.002), ("i", -0.003)]
    fmu.setReal([fmu.vr["i"]], [pairs[0][1]])
    fmu.setReal([fmu.vr["i"], fmu.vr["xs_cmd"]], [pairs[1][1], 0.0])
    assert fmu.getReal([fmu.vr["i"]]) == [pairs[1][1]]


def test_a_reference_the_general_path_refuses_is_still_fmi2error_and_the_instance_goes_on(fmu) -> None:
    good = [fmu.vr[n] for n in OUTPUTS]
    before = fmu.getReal(good)
    with pytest.raises(FMICallException) as err:
        fmu.getReal([good[0], 10_000])
    assert err.value.status == 3
    with pytest.raises(FMICallException):
        fmu.setReal([10_000], [1.0])
    assert fmu.getReal(good) == before


def test_reset_drops_the_prepared_accessors_of_the_old_slave(fmu) -> None:
    vr = [fmu.vr["i"]]
    start = fmu.getReal(vr)
    fmu.setReal(vr, [0.0071])
    assert fmu.getReal(vr) == [0.0071]
    fmu.reset()
    assert fmu.getReal(vr) == start  # the new slave's value, not the old one's
    fmu.setReal(vr, [0.0052])
    assert fmu.getReal(vr) == [0.0052]
