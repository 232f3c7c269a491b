"""The SSP 1.0 names the readers share: XML namespaces, the SSD's file name, the OSP annotation."""

from __future__ import annotations

from typing import Any

from lxml import etree

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
SSD_NAME = "SystemStructure.ssd"
OSP_ANNOTATION = "com.opensimulationplatform"
FMU_MIME = "application/x-fmu-sharedlibrary"
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def local(el: Any) -> str:
    """The local name of an element's tag ("" for comments and processing instructions)."""
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def osp_children(annotations: etree._Element | None) -> list[etree._Element]:
    """Every element inside the `com.opensimulationplatform` annotations of an `ssd:Annotations`."""
    out: list[etree._Element] = []
    if annotations is None:
        return out
    for ann in annotations.findall("ssc:Annotation", NS):
        if ann.get("type") == OSP_ANNOTATION:
            out.extend(c for c in ann.iter() if isinstance(c.tag, str) and c is not ann)
    return out
