"""Hardened XML reading: no DTD loading, entity expansion or network access; SSP schema checks."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from lxml import etree

from harness.errors import HarnessError, Problem


def safe_parser() -> etree.XMLParser:
    """An lxml parser that never loads DTDs, expands entities or touches the network."""
    return etree.XMLParser(
        resolve_entities=False, no_network=True, huge_tree=False, load_dtd=False, dtd_validation=False
    )


def parse_xml(path: Path, label: str) -> etree._ElementTree:
    """Parse `path`; malformed XML raises a one-line HarnessError naming `label` and the line."""
    try:
        tree = etree.parse(str(path), safe_parser())
    except etree.XMLSyntaxError as err:
        raise HarnessError(f"malformed XML: {err.msg}", label, f"line {err.lineno}") from None
    except OSError as err:
        raise HarnessError(f"cannot read file: {err}", label) from None
    if tree.docinfo.doctype:
        raise HarnessError("DOCTYPE declarations are not allowed", label, "line 1")
    return tree


@cache
def _schema(name: str) -> etree.XMLSchema:
    import fmpy.ssp

    path = Path(fmpy.ssp.__file__).parent / "schema" / name
    return etree.XMLSchema(etree.parse(str(path), safe_parser()))


def schema_problems(tree: etree._ElementTree, schema: str, label: str) -> list[Problem]:
    """Validate against an SSP 1.0 schema (`SystemStructureDescription.xsd` ...): one Problem per error.

    A document that passed before (the same serialised tree, the same schema of the same fmpy) is
    not validated again: loading the schemas is most of a warm `harness run`'s archive check
    (memo in harness.extract_cache, beside the modelDescriptions'; none when the cache is off)."""
    from harness.extract_cache import known_valid, remember_valid

    key = f"SSP schema {schema}\n".encode() + etree.tostring(tree)
    if known_valid(key):
        return []
    validator = _schema(schema)
    if validator.validate(tree):
        remember_valid(key)
        return []
    return [Problem(label, f"line {e.line}", f"schema violation: {e.message}") for e in validator.error_log]
