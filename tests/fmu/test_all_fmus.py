"""Every built FMU through fmpy: valid model description, runs alone, and its saved state (in memory
and serialized) restores bit-identically."""

from __future__ import annotations

import importlib
import shutil
import zipfile
from xml.etree import ElementTree

import moving_inputs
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
    # every model re-derives its sub-steps from each step and weights its samples by their step
    # (the force controller's feed-forward window), so none depends on a constant step
    assert md.coSimulation.canHandleVariableCommunicationStepSize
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
    """An initialised instance with its reference case's parameters and first inputs, a setter of
    inputs by name, and the value references of its Real outputs."""
    md = read_model_description(str(path))
    by_name = {v.name: v for v in md.modelVariables}
    unzipdir = extract(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    setters = {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean}

    def set_values(values):
        for key, value in values.items():
            setters[by_name[key].type]([by_name[key].valueReference], [value])

    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    set_values(moving_inputs.case(md.modelName).parameters)
    set_values(moving_inputs.inputs_at_step(md.modelName, 0))
    slave.exitInitializationMode()
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return slave, unzipdir, outputs, set_values


def _steps(slave, outputs, set_values, model, k0, n):
    """Steps k0 .. k0 + n - 1 with the reference case's inputs of each step; the outputs after each."""
    rows = []
    for k in range(k0, k0 + n):
        set_values(moving_inputs.inputs_at_step(model, k))
        slave.doStep(k * H, H)
        rows.append(slave.getReal(outputs))
    return np.array(rows)


def test_saved_state_restores_bit_identically(fmu):
    """Saved after 5 steps of the FMU's reference case, the state restored (in memory, and from its
    serialized bytes) replays the rest of the case bit for bit. The outputs move over the replay, so
    for an FMU with state (the plant, the actuator, the force controller's weight estimate) a
    restore that did nothing would not match, and constant outputs cannot hide a broken state."""
    name, path = fmu
    assert moving_inputs.case(name).h == H
    n = moving_inputs.case(name).n_steps - 5
    slave, unzipdir, outputs, set_values = _instance(path, f"{name}_state")
    try:
        _steps(slave, outputs, set_values, name, 0, 5)  # leave the initial state
        state = slave.getFMUstate()
        serialized = slave.serializeFMUstate(state)
        first = _steps(slave, outputs, set_values, name, 5, n)
        assert moving_inputs.moving_columns(first) >= first.shape[1] // 2, "the outputs move"
        slave.setFMUstate(state)
        again = _steps(slave, outputs, set_values, name, 5, n)
        slave.setFMUstate(slave.deSerializeFMUstate(serialized))
        from_bytes = _steps(slave, outputs, set_values, name, 5, n)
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
    module = importlib.import_module(source.module)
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


#: what no FMU may carry: design tools, independent references and checks, plot scripts
_NOT_MODEL_CODE = ("design/", "reference/", "export/", "plot", "linear_analysis", "newton_euler", "gains")


def test_archive_bundles_only_common_and_its_own_model_code(fmu):
    """The bundled `fmus` package holds fmus/common and the modules the adapter imports (transitively),
    nothing else: the same files as `bundled_sources`, and none of the non-model code."""
    from buildtools.fmi_export import REPO_ROOT, bundled_sources

    name, path = fmu
    source = next(s for s in FMU_SOURCES if s.model_name == name)
    with zipfile.ZipFile(path) as z:
        members = [m for m in z.namelist() if m.startswith("resources/fmus_") and m.endswith(".py")]
    inside = {m.split("/", 2)[2] for m in members}
    assert inside, "no bundled fmus package"
    assert not [m for m in inside if any(bad in m for bad in _NOT_MODEL_CODE)]
    expected = {p.relative_to(REPO_ROOT / "fmus").as_posix() for p in bundled_sources(source.script)}
    assert inside == expected
    assert {m for m in inside if m.startswith("common/")} == {
        p.relative_to(REPO_ROOT / "fmus").as_posix() for p in (REPO_ROOT / "fmus" / "common").glob("*.py")
    }
    own = source.script.parent.relative_to(REPO_ROOT / "fmus").as_posix()
    assert f"{own}/{source.script.name}" in inside


def test_a_model_module_importing_design_code_is_refused(tmp_path):
    """The rule cannot silently drop a module the model needs: importing a non-model folder fails."""
    from buildtools.fmi_export import bundled_sources
    from harness.errors import HarnessError

    script = tmp_path / "bad_fmu.py"
    script.write_text("from fmus.controllers.design.gains import DEFAULT_RATE_GAINS\n")
    with pytest.raises(HarnessError, match="non-model folder"):
        bundled_sources(script)
