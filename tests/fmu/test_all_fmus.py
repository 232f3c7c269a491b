"""Every built FMU through fmpy: valid model description, runs alone, and its saved state (in memory
and serialized) restores bit-identically."""

from __future__ import annotations

import importlib
import shutil
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from buildtools.build import FMU_SOURCES, build_fmu

H = 1e-3


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("all_fmus")
    return {s.model_name: build_fmu(s, out) for s in FMU_SOURCES}


@pytest.fixture(params=[s.model_name for s in FMU_SOURCES])
def fmu(request, built):
    return request.param, built[request.param]


def test_model_description_is_valid_with_units_and_structure(fmu):
    name, path = fmu
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelName == name and md.coSimulation.canGetAndSetFMUstate
    assert {u.name for u in md.unitDefinitions} >= {v.unit for v in md.modelVariables if v.type == "Real"}
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(md.initialUnknowns) == len(outputs) and len(md.outputs) == len(outputs)
    assert all(v.unit for v in md.modelVariables if v.type == "Real")


def test_runs_alone_under_simulate_fmu(fmu):
    _, path = fmu
    result = simulate_fmu(str(path), stop_time=0.02, step_size=H, output_interval=H)
    assert len(result) == 21
    for column in result.dtype.names:
        assert np.all(np.isfinite(result[column])), column


def _instance(path, name):
    md = read_model_description(str(path))
    unzipdir = extract(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return slave, unzipdir, outputs


def _steps(slave, outputs, t0, n):
    rows = []
    for k in range(n):
        slave.doStep(t0 + k * H, H)
        rows.append(slave.getReal(outputs))
    return np.array(rows)


def test_saved_state_restores_bit_identically(fmu):
    name, path = fmu
    slave, unzipdir, outputs = _instance(path, f"{name}_state")
    try:
        _steps(slave, outputs, 0.0, 5)  # leave the initial state (setpoint steps need time, etc.)
        state = slave.getFMUstate()
        serialized = slave.serializeFMUstate(state)
        first = _steps(slave, outputs, 5 * H, 10)
        slave.setFMUstate(state)
        again = _steps(slave, outputs, 5 * H, 10)
        slave.setFMUstate(slave.deSerializeFMUstate(serialized))
        from_bytes = _steps(slave, outputs, 5 * H, 10)
        assert np.array_equal(first, again) and np.array_equal(first, from_bytes)
        slave.freeFMUstate(state)
    finally:
        slave.terminate()
        slave.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)


def test_start_values_parse_back_to_the_values_the_fmu_starts_with(fmu):
    """Every start value in modelDescription.xml, parsed as a double (int, bool), is bit for bit the
    value the FMU class starts with (pythonfmu's own 16 digits were 1 ulp off for 13 of them)."""
    name, path = fmu
    source = next(s for s in FMU_SOURCES if s.model_name == name)
    module = importlib.import_module(f"fmus.{source.script.parent.name}.{source.script.stem}")
    starts = getattr(module, name)(instance_name="starts").values
    root = ElementTree.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    parse = {"Real": float, "Integer": int, "Boolean": lambda text: text == "true"}
    checked = 0
    for sv in root.iter("ScalarVariable"):
        for kind, to_value in parse.items():
            el = sv.find(kind)
            if el is not None and "start" in el.attrib:
                value = to_value(el.get("start"))
                assert value == starts[sv.get("name")] and type(value) is type(starts[sv.get("name")]), (
                    sv.get("name"), el.get("start"), starts[sv.get("name")])
                checked += 1
    assert checked == sum(sv.find("*").get("start") is not None for sv in root.iter("ScalarVariable")) > 0
