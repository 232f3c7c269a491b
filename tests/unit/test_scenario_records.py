"""The scenario records (buildtools/scenarios.py) are what the committed sources say: each SSD has
the record's components, models and parameter files, each file exists and its values agree with
the record (valves, controller), and a record that is incomplete is refused in one line."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys

import pytest
from lxml import etree

from buildtools.build import SCENARIOS as BUILT
from buildtools.build import SSP_SOURCES
from buildtools.scenarios import NAMES, SCENARIOS, STEP_RATE, Scenario, scenario_named
from fmus.common import vocabulary as vocab
from fmus.common.schemes import Scheme
from harness.ssp import NS


def _generator():
    spec = importlib.util.spec_from_file_location("ssp_generate_records", SSP_SOURCES / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


GEN = _generator()
FILES = GEN.parameter_files() | GEN.force_parameter_files()


def test_every_ssd_has_a_record_and_the_build_packs_them_all():
    assert sorted(p.stem for p in SSP_SOURCES.glob("*.ssd")) == sorted(NAMES)
    assert tuple(BUILT) == NAMES


@pytest.mark.parametrize("record", SCENARIOS, ids=lambda s: s.name)
def test_the_committed_ssd_is_the_record(record: Scenario):
    root = etree.parse(str(SSP_SOURCES / f"{record.name}.ssd")).getroot()
    assert root.get("name") == record.name
    found = {}
    for comp in root.iterfind(".//ssd:Component", NS):
        (binding,) = comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)
        found[comp.get("name")] = (comp.get("source"), binding.get("source"))
    assert tuple(found) == record.components
    for component, (source, ssv) in found.items():
        assert ssv == record.file_of(component)
        model, _ = FILES[ssv]  # the generator writes the file the record names, for this model
        assert source == f"resources/{model.name}.fmu" == GEN.component_model(record, component).source
    assert found[vocab.CONTROLLER][0] == f"resources/{record.scheme.controller.name}.fmu"


@pytest.mark.parametrize("record", SCENARIOS, ids=lambda s: s.name)
def test_the_actuator_file_has_the_records_valves(record: Scenario):
    model, overrides = FILES[record.files["actuator"]]
    values = {name: value for name, value, _ in model.parameters(overrides)}
    assert values["valve_type"] == record.valves


def test_scenario_named_names_the_known_ones():
    assert scenario_named("step_rate") is STEP_RATE
    with pytest.raises(KeyError, match="unknown scenario 'step' \\(known: step_rate, step_force"):
        scenario_named("step")


def test_an_incomplete_or_inconsistent_record_is_refused():
    with pytest.raises(ValueError, match="scenario toy: parameter files for .* expected one for each of"):
        dataclasses.replace(STEP_RATE, name="toy", extras=(vocab.ENVIRONMENT,))
    with pytest.raises(ValueError, match="scenario toy: unknown extra components \\['camera'\\]"):
        dataclasses.replace(STEP_RATE, name="toy", extras=("camera",))
    with pytest.raises(ValueError, match="scenario toy: the force scheme drives valve type 2, not 1"):
        dataclasses.replace(STEP_RATE, name="toy", scheme=Scheme.FORCE)
