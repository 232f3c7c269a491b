"""Writing SSD and SSV files of the subset `harness` and libcosim read (schema-valid SSP 1.0).

sys = SystemWriter("step_rate", start=0.0, stop=1.0, step=1e-4)
sys.component("platform", "resources/PlatformDynamics.fmu",
              [("F[1]", "input", "Real", "N"), ("z", "output", "Real", "m")],
              parameters="platform.ssv")
sys.connect("actuator1", "F", "platform", "F[1]")
sys.write(folder)                      # folder/SystemStructure.ssd
write_ssv(folder / "platform.ssv", "platform", [("m", 100.0, "kg")])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from fmus.common.variables import UNIT_BASE, xml_real
from harness.ssp import NS, OSP_ANNOTATION, SSD_NAME

Value = float | int | bool | str

#: The name of every ssv:ParameterSet the project writes. Ecos applies the sets of ONE name (its
#: --parameterSet option), across components; libcosim and harness apply every component's (one)
#: binding whatever its name. One shared name lets Ecos apply all of a scenario's values with
#: `--parameterSet scenario`, while files stay shared between scenarios.
PARAMETER_SET_NAME = "scenario"


def _e(parent: etree._Element | None, prefix: str, tag: str, **attrs: str) -> etree._Element:
    name = f"{{{NS[prefix]}}}{tag}"
    el = etree.Element(name, nsmap=NS_MAP) if parent is None else etree.SubElement(parent, name)
    for k, v in attrs.items():
        el.set(k, v)
    return el


NS_MAP = {p: NS[p] for p in ("ssc", "ssd", "ssv", "osp")}


def _fmt(value: Value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return xml_real(value) if isinstance(value, float) else str(value)


def _type_name(value: Value) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    return "String" if isinstance(value, str) else "Real"


def _unit_element(parent: etree._Element, unit: str) -> None:
    u = _e(parent, "ssc", "Unit", name=unit)
    _e(u, "ssc", "BaseUnit", **{k: str(v) for k, v in UNIT_BASE.get(unit, {}).items()})


@dataclass
class _Comp:
    name: str
    source: str
    connectors: list[tuple[str, str, str, str | None]]
    parameters: str | None
    step: float | None


@dataclass
class SystemWriter:
    """A flat system of FMU components; `write` produces the SystemStructure.ssd."""

    name: str
    start: float = 0.0
    stop: float | None = None
    step: float | None = None
    components: list[_Comp] = field(default_factory=list)
    connections: list[tuple[str, str, str, str]] = field(default_factory=list)

    def component(
        self,
        name: str,
        source: str,
        connectors: Sequence[tuple[str, str, str, str | None]],
        parameters: str | None = None,
        step: float | None = None,
    ) -> None:
        """Add a component; connectors are (name, kind, type, unit); `parameters` an .ssv path;
        `step` its own step (osp:StepSizeHint, a multiple of the base step)."""
        self.components.append(_Comp(name, source, list(connectors), parameters, step))

    def connect(self, start: str, start_connector: str, end: str, end_connector: str) -> None:
        self.connections.append((start, start_connector, end, end_connector))

    def tree(self) -> etree._ElementTree:
        root = _e(None, "ssd", "SystemStructureDescription", version="1.0", name=self.name)
        system = _e(root, "ssd", "System", name=self.name)
        elements = _e(system, "ssd", "Elements")
        units: list[str] = []
        for c in self.components:
            comp = _e(
                elements,
                "ssd",
                "Component",
                name=c.name,
                source=c.source,
                type="application/x-fmu-sharedlibrary",
            )
            if c.connectors:
                cons = _e(comp, "ssd", "Connectors")
                for cname, kind, ctype, unit in c.connectors:
                    con = _e(cons, "ssd", "Connector", name=cname, kind=kind)
                    t = _e(con, "ssc", ctype)
                    if ctype == "Real" and unit:
                        t.set("unit", unit)
                        if unit not in units:
                            units.append(unit)
            if c.parameters:
                binds = _e(comp, "ssd", "ParameterBindings")
                _e(binds, "ssd", "ParameterBinding", source=c.parameters)
            if c.step is not None:
                anns = _e(comp, "ssd", "Annotations")
                ann = _e(anns, "ssc", "Annotation", type=OSP_ANNOTATION)
                _e(ann, "osp", "StepSizeHint", value=xml_real(c.step))
        if self.connections:
            conns = _e(system, "ssd", "Connections")
            for a, ac, b, bc in self.connections:
                _e(
                    conns,
                    "ssd",
                    "Connection",
                    startElement=a,
                    startConnector=ac,
                    endElement=b,
                    endConnector=bc,
                )
        if units:
            u_el = _e(root, "ssd", "Units")
            for unit in units:
                _unit_element(u_el, unit)
        exp = _e(root, "ssd", "DefaultExperiment", startTime=xml_real(self.start))
        if self.stop is not None:
            exp.set("stopTime", xml_real(self.stop))
        if self.step is not None:
            anns = _e(exp, "ssd", "Annotations")
            ann = _e(anns, "ssc", "Annotation", type=OSP_ANNOTATION)
            alg = _e(ann, "osp", "Algorithm")
            _e(alg, "osp", "FixedStepAlgorithm", baseStepSize=xml_real(self.step))
        return etree.ElementTree(root)

    def write(self, folder: Path, filename: str = SSD_NAME) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / filename
        self.tree().write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)
        return path


def write_ssv(path: Path, name: str, parameters: Sequence[tuple[str, Value, str | None]]) -> Path:
    """An .ssv parameter set; each parameter is (name, value, unit or None); type from the value."""
    root = _e(None, "ssv", "ParameterSet", version="1.0", name=name)
    params = _e(root, "ssv", "Parameters")
    units: list[str] = []
    for pname, value, unit in parameters:
        p = _e(params, "ssv", "Parameter", name=pname)
        v = _e(p, "ssv", _type_name(value), value=_fmt(value))
        if unit and _type_name(value) == "Real":
            v.set("unit", unit)
            if unit not in units:
                units.append(unit)
    if units:
        u_el = _e(root, "ssv", "Units")
        for unit in units:
            _unit_element(u_el, unit)
    path.parent.mkdir(parents=True, exist_ok=True)
    etree.ElementTree(root).write(str(path), xml_declaration=True, encoding="UTF-8", pretty_print=True)
    return path
