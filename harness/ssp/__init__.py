"""Reading SSP 1.0 archives safely, one module per concern:

* `archive`: safe extraction of untrusted zip archives (limits, `ExtractionBudget`), paths inside;
* `safe_xml`: hardened XML parsing (no DTD, entities or network) and the SSP schema checks;
* `names`: the namespaces and names the readers share;
* `ssd`: the system structure (components, connectors, bindings, connections, units, experiment);
* `ssv`: parameter values (.ssv files and inline parameter sets);
* `scenario`: `read_scenario`, assembling them into a `Scenario`.

Parameter mappings (.ssm) are refused by the SSD reader, so there is no mapping reader.
"""

from harness.ssp.archive import (
    MAX_DEPTH,
    MAX_ENTRIES,
    MAX_NAME_BYTES,
    MAX_PATH_CHARS,
    MAX_UNPACKED_BYTES,
    ExtractionBudget,
    is_file,
    open_archive,
    resolve_source,
    safe_extract,
)
from harness.ssp.names import FMU_MIME, NS, OSP_ANNOTATION, SSD_NAME, TYPES
from harness.ssp.safe_xml import parse_xml, safe_parser, schema_problems
from harness.ssp.scenario import Scenario, binding_parameters, read_scenario
from harness.ssp.ssd import Binding, ComponentDecl, ConnectionDecl, Connector, Experiment
from harness.ssp.ssv import Parameter, ParameterSet, read_ssv

__all__ = [
    "FMU_MIME",
    "MAX_DEPTH",
    "MAX_ENTRIES",
    "MAX_NAME_BYTES",
    "MAX_PATH_CHARS",
    "MAX_UNPACKED_BYTES",
    "NS",
    "OSP_ANNOTATION",
    "SSD_NAME",
    "TYPES",
    "Binding",
    "ComponentDecl",
    "ConnectionDecl",
    "Connector",
    "Experiment",
    "ExtractionBudget",
    "Parameter",
    "ParameterSet",
    "Scenario",
    "binding_parameters",
    "is_file",
    "open_archive",
    "parse_xml",
    "read_scenario",
    "read_ssv",
    "resolve_source",
    "safe_extract",
    "safe_parser",
    "schema_problems",
]
