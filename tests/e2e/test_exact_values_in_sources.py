"""Every number in the scenario sources (ssp/*.ssv, ssp/*.ssd) parses back, bit for bit, to the value
it comes from (the FMU's declared start value or the generator's override, the scenario's times),
and every parameter set carries the one name Ecos is told to apply."""

from __future__ import annotations

import importlib.util
import sys

import pytest
from lxml import etree

from buildtools.build import SSP_SOURCES
from buildtools.scenarios import SCENARIOS, Scenario
from buildtools.ssp_write import PARAMETER_SET_NAME
from harness.ssp import NS


def _generator():
    spec = importlib.util.spec_from_file_location("ssp_generate_exact", SSP_SOURCES / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


GEN = _generator()
PARSE = {"Real": float, "Integer": int, "Boolean": lambda text: text == "true", "String": str}


@pytest.mark.parametrize("filename", sorted(GEN.parameter_files()))
def test_ssv_values_are_exact(filename):
    model, overrides = GEN.parameter_files()[filename]
    intended = {name: value for name, value, _ in model.parameters(overrides)}
    root = etree.parse(str(SSP_SOURCES / filename)).getroot()
    assert root.get("name") == PARAMETER_SET_NAME
    seen = {}
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        (el,) = list(p)
        seen[p.get("name")] = PARSE[etree.QName(el).localname](el.get("value"))
    assert seen.keys() == intended.keys()
    for name, value in seen.items():
        assert value == intended[name] and type(value) is type(intended[name]), (name, value, intended[name])


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.name)
def test_ssd_times_are_exact(scenario: Scenario):
    root = etree.parse(str(SSP_SOURCES / f"{scenario.name}.ssd")).getroot()
    exp = root.find("ssd:DefaultExperiment", NS)
    assert float(exp.get("startTime")) == 0.0 and float(exp.get("stopTime")) == scenario.stop
    (step,) = root.iterfind(".//osp:FixedStepAlgorithm", NS)
    assert float(step.get("baseStepSize")) == scenario.step
