"""Templates and assertions of the fuzz tests (a uniquely named module the tests import)."""

from __future__ import annotations

from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from harness.errors import MAX_LINE, HarnessError, ProblemsError

#: One settings profile for every fuzz test: seeded (derandomized), no example database on disk.
FUZZ = settings(
    max_examples=300, deadline=None, derandomize=True, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

#: Values a hostile user types: numbers at the edges of float arithmetic, huge integers, garbage.
NASTY = st.one_of(
    st.sampled_from(["NaN", "nan", "inf", "-INF", "1e-320", "1e308", "-1e308", "1e400", "-0", "0",
                     "4294967296", "-2147483649", "abc", "", " 1 ", "1,5", "0x10", "true", "\n", "1e-9"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.text(max_size=40),
    st.text(max_size=5).map(lambda s: s * 2000),  # huge values
)

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" \
xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" \
xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" \
xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="{system}">
  <ssd:System name="{system}">
    <ssd:Elements>
      <ssd:Component name="{comp_a}" source="{source_a}" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="{kind}"><ssc:Real unit="{unit}"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="{ssv_source}"/>
        </ssd:ParameterBindings>
        <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
          <osp:StepSizeHint value="{hint}"/></ssc:Annotation></ssd:Annotations>
      </ssd:Component>
      <ssd:Component name="{comp_b}" source="resources/B.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="inline">
                <ssv:Parameters>
                  <ssv:Parameter name="{pname}"><ssv:Real value="{real}" unit="m"/></ssv:Parameter>
                  <ssv:Parameter name="n"><ssv:Integer value="{integer}"/></ssv:Parameter>
                  <ssv:Parameter name="flag"><ssv:Boolean value="{boolean}"/></ssv:Parameter>
                  <ssv:Parameter name="label"><ssv:String value="{string}"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="{comp_a}" startConnector="y" endElement="{comp_b}" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units><ssc:Unit name="{unit}"><ssc:BaseUnit m="{exponent}"/></ssc:Unit></ssd:Units>
  <ssd:DefaultExperiment startTime="{start}" stopTime="{stop}">
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
      <osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm></ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
SSD_FIELDS = {
    "system": "fuzz", "comp_a": "a", "comp_b": "b", "source_a": "resources/A.fmu", "kind": "output",
    "unit": "m", "ssv_source": "a.ssv", "hint": "0.02", "pname": "k", "real": "2.5", "integer": "3",
    "boolean": "true", "string": "hello", "exponent": "1", "start": "0", "stop": "1", "step": "0.01",
}

SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" \
version="1.0" name="{set_name}">
  <ssv:Parameters>
    <ssv:Parameter name="{pname}"><ssv:Real value="{real}" unit="{unit}"/></ssv:Parameter>
    <ssv:Parameter name="count"><ssv:Integer value="{integer}"/></ssv:Parameter>
    <ssv:Parameter name="on"><ssv:Boolean value="{boolean}"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""
SSV_FIELDS = {
    "set_name": "a", "pname": "gain", "real": "1.5", "unit": "1", "integer": "7", "boolean": "false",
}


def xml_attr(text: str) -> str:
    """`text` escaped for an XML attribute (control characters stay: the parser must refuse them)."""
    return text.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")


def assert_one_line(text: str) -> None:
    assert "\n" not in text and "\r" not in text, text[:200]
    assert len(text) <= MAX_LINE, len(text)
    assert all(ch.isprintable() for ch in text), text[:200]


def outcome(fn, *args) -> object:
    """Call fn: a result, or the HarnessError it raised (checked to be one bounded line); anything
    else propagates and fails the test (a traceback for the user)."""
    try:
        return fn(*args)
    except ProblemsError as err:
        for p in err.problems:
            assert_one_line(str(p))
        assert_one_line(str(err))
        return err
    except HarnessError as err:
        assert_one_line(str(err))
        return err


def tree_snapshot(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*")}
