"""Reading SSP 1.0 archives safely: extraction, hardened XML parsing, schema validation, dataclasses.

The subset read is the one libcosim reads: one flat `ssd:System` of FMU components, connectors
declared on each component with their type and unit, parameter bindings (the `.ssv` file named by
`source`, or an inline `ssv:ParameterSet`), `ssd:DefaultExperiment` with start and stop time and the
`com.opensimulationplatform` annotation `osp:Algorithm/osp:FixedStepAlgorithm@baseStepSize`. A
component may carry the OSP annotation `osp:StepSizeHint@value` (its own step, a multiple of the
base step: the component steps every N base steps).

An archive is untrusted input: entries with absolute paths, drive letters, backslashes or `..` are
refused before anything is written, and so are symbolic links, encrypted entries, compression
methods other than stored/deflate/bzip2/lzma, names longer than `MAX_NAME_BYTES` per part or
`MAX_PATH_CHARS` in all, deeper than `MAX_DEPTH`, given twice or used both as a file and as a
folder. The unpacked size and the number of entries are limited, in total over the `.ssp` and every
FMU extracted from it (`ExtractionBudget`; checked against the headers and again while writing).
Any failure of the zip reader (corrupt data, bad headers) is one HarnessError naming the archive
and the entry. Every XML file is parsed without DTD loading, entity expansion or network access.
"""

from __future__ import annotations

import math
import shutil
import stat
import struct
import zipfile
import zlib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path, PurePosixPath
from typing import Any

from lxml import etree

from harness.errors import HarnessError, Problem, ProblemsError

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

#: Limits for untrusted archives (an .ssp and the FMUs inside it).
MAX_UNPACKED_BYTES = 512 * 1024 * 1024
MAX_ENTRIES = 20_000
MAX_NAME_BYTES = 255  # one path part (the usual file-system limit)
MAX_PATH_CHARS = 1024
MAX_DEPTH = 32
_CHUNK = 1 << 20
_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA)
#: What Python's zip reader raises on hostile or corrupt input.
_ZIP_ERRORS = (
    zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, RuntimeError,
    NotImplementedError, UnicodeError, zlib.error, struct.error, KeyError, IndexError, OverflowError,
)
try:
    import lzma

    _ZIP_ERRORS += (lzma.LZMAError,)
except ImportError:  # pragma: no cover
    pass


class ExtractionBudget:
    """Bytes and entries left for everything one run extracts (the .ssp and its FMUs together)."""

    def __init__(self, max_bytes: int = MAX_UNPACKED_BYTES, max_entries: int = MAX_ENTRIES) -> None:
        self.max_bytes = max_bytes
        self.max_entries = max_entries
        self.bytes_left = max_bytes
        self.entries_left = max_entries

    def take_entries(self, n: int, label: str) -> None:
        if n > self.entries_left:
            raise HarnessError(
                f"archive refused: {n} entries exceed what is left of the limit of {self.max_entries} "
                "entries for the whole run", label,
            )
        self.entries_left -= n

    def check_declared(self, n_bytes: int, label: str) -> None:
        if n_bytes > self.bytes_left:
            raise HarnessError(
                f"archive refused: {n_bytes} bytes unpacked exceed what is left ({self.bytes_left}) of the "
                f"limit of {self.max_bytes} bytes for the whole run", label,
            )

    def take_bytes(self, n_bytes: int, label: str) -> None:
        if n_bytes > self.bytes_left:
            raise HarnessError(
                f"archive refused: more than {self.max_bytes} bytes unpacked in total", label
            )
        self.bytes_left -= n_bytes


# --------------------------------------------------------------------------------------- XML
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
    """Validate against an SSP 1.0 schema (`SystemStructureDescription.xsd` ...): one Problem per error."""
    validator = _schema(schema)
    if validator.validate(tree):
        return []
    return [Problem(label, f"line {e.line}", f"schema violation: {e.message}") for e in validator.error_log]


# --------------------------------------------------------------------------------------- archives
def _check_member(info: zipfile.ZipInfo, label: str) -> tuple[str, ...]:
    """The normalised path parts of a safe entry; HarnessError for anything else."""
    name = info.filename
    parts = PurePosixPath(name).parts
    if (
        not name
        or "\\" in name
        or name.startswith("/")
        or (parts and ":" in parts[0])
        or any(p == ".." for p in parts)
        or not parts
    ):
        raise HarnessError(f"unsafe entry path {name!r} refused", label, name)
    if any(not ch.isprintable() for ch in name):
        raise HarnessError("entry name with control characters refused", label, name)
    longest = max(len(p.encode("utf-8", "surrogatepass")) for p in parts)
    if len(name) > MAX_PATH_CHARS or longest > MAX_NAME_BYTES:
        raise HarnessError(
            f"entry name too long (more than {MAX_NAME_BYTES} bytes per part or {MAX_PATH_CHARS} in all)",
            label, name,
        )
    if len(parts) > MAX_DEPTH:
        raise HarnessError(f"entry nested deeper than {MAX_DEPTH} folders refused", label, name)
    if stat.S_ISLNK(info.external_attr >> 16):
        raise HarnessError(f"symbolic link entry {name!r} refused", label, name)
    if info.flag_bits & 0x1:
        raise HarnessError("encrypted entry refused", label, name)
    if info.compress_type not in _METHODS:
        raise HarnessError(f"unsupported compression method {info.compress_type}", label, name)
    return parts


def _check_layout(infos: list[zipfile.ZipInfo], label: str) -> list[tuple[zipfile.ZipInfo, tuple[str, ...]]]:
    """Every entry checked; no path given twice, no file that is also a folder of another entry."""
    entries = [(info, _check_member(info, label)) for info in infos]
    files: dict[tuple[str, ...], str] = {}
    folders: dict[tuple[str, ...], str] = {}
    for info, parts in entries:
        for i in range(1, len(parts)):
            folders.setdefault(parts[:i], info.filename)
        if info.is_dir():
            folders.setdefault(parts, info.filename)
        elif parts in files:
            raise HarnessError(f"entry given twice (also as {files[parts]!r})", label, info.filename)
        else:
            files[parts] = info.filename
    for parts, name in files.items():
        if parts in folders:
            raise HarnessError(f"entry is a file and also the folder of {folders[parts]!r}", label, name)
    return entries


def safe_extract(
    archive: Path,
    dest: Path,
    label: str | None = None,
    max_bytes: int = MAX_UNPACKED_BYTES,
    max_entries: int = MAX_ENTRIES,
    budget: ExtractionBudget | None = None,
) -> Path:
    """Extract the zip `archive` into `dest`, refusing unsafe or oversized archives before writing.

    `budget` (shared by everything a run extracts) overrides `max_bytes`/`max_entries`.
    """
    label = label or archive.name
    budget = budget or ExtractionBudget(max_bytes, max_entries)
    try:
        zf = zipfile.ZipFile(archive)
    except _ZIP_ERRORS as err:
        raise HarnessError(f"not a readable zip archive: {_reason(err)}", label) from None
    with zf:
        try:
            infos = zf.infolist()
            budget.take_entries(len(infos), label)
            budget.check_declared(sum(i.file_size for i in infos), label)
            entries = _check_layout(infos, label)
        except _ZIP_ERRORS as err:
            raise HarnessError(f"not a readable zip archive: {_reason(err)}", label) from None
        try:
            dest.mkdir(parents=True, exist_ok=True)
            root = dest.resolve()
        except OSError as err:
            raise HarnessError(f"cannot create the extraction folder: {_reason(err)}", label) from None
        for info, parts in entries:
            target = root.joinpath(*parts)
            try:
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src, open(target, "xb") as out:
                    while chunk := src.read(_CHUNK):
                        budget.take_bytes(len(chunk), label)
                        out.write(chunk)
            except _ZIP_ERRORS as err:
                reason = _reason(err)
                raise HarnessError(f"corrupt or unusable entry: {reason}", label, info.filename) from None
    return dest


def _reason(err: BaseException) -> str:
    """An exception as a short reason (OSErrors without the file name, which the caller gives)."""
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    text = str(err) or type(err).__name__
    return text if isinstance(err, zipfile.BadZipFile | HarnessError) else f"{type(err).__name__}: {text}"


def open_archive(
    path: Path, workdir: Path, max_bytes: int = MAX_UNPACKED_BYTES, budget: ExtractionBudget | None = None
) -> Path:
    """The folder holding the archive's files: `path` itself, or `path` (an .ssp) extracted in `workdir`."""
    if path.is_dir():
        return path
    if not path.exists():
        raise HarnessError("no such file or directory", str(path))
    if not path.is_file():
        raise HarnessError("not a file or a folder", str(path))
    target = workdir / "ssp"
    if target.exists():
        shutil.rmtree(target)
    return safe_extract(path, target, path.name, max_bytes=max_bytes, budget=budget)


# --------------------------------------------------------------------------------------- dataclasses
@dataclass(frozen=True)
class Connector:
    """A connector declared on a component in the SSD."""

    name: str
    kind: str
    type: str | None
    unit: str | None
    line: int


@dataclass(frozen=True)
class Parameter:
    """One parameter value of a parameter set."""

    name: str
    type: str
    value: float | int | bool | str
    unit: str | None
    line: int


@dataclass
class ParameterSet:
    """An `ssv:ParameterSet` (an .ssv file or inline)."""

    name: str
    file: str
    parameters: list[Parameter] = field(default_factory=list)


@dataclass(frozen=True)
class Binding:
    """A ParameterBinding of a component: `source` (.ssv path in the archive) or an inline set."""

    source: str | None
    prefix: str
    line: int
    inline: ParameterSet | None = None


@dataclass
class ComponentDecl:
    """An FMU component of the system."""

    name: str
    source: str
    connectors: dict[str, Connector]
    bindings: list[Binding]
    step_size_hint: float | None
    line: int


@dataclass(frozen=True)
class ConnectionDecl:
    """A connection `start_element.start_connector -> end_element.end_connector`."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    line: int

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class Scenario:
    """A parsed archive: system structure, parameter sets and the problems found while reading."""

    root: Path
    label: str
    name: str
    ssd_file: str
    components: dict[str, ComponentDecl]
    connections: list[ConnectionDecl]
    units: dict[str, dict[str, float]]
    start_time: float | None
    stop_time: float | None
    step_size: float | None
    parameter_sets: dict[str, ParameterSet]
    problems: list[Problem] = field(default_factory=list)

    def fmu_path(self, component: ComponentDecl) -> Path:
        return self.root / component.source

    def file_label(self, relative: str) -> str:
        return f"{self.label}/{relative}"


# --------------------------------------------------------------------------------------- reading
def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _local(el: Any) -> str:
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def _float(text: str | None) -> float | None:
    return None if text is None else float(text)


def _type_of(el: etree._Element) -> tuple[str | None, str | None]:
    for child in el:
        if isinstance(child.tag, str) and child.tag.startswith(f"{{{NS['ssc']}}}") and _local(child) in TYPES:
            return _local(child), child.get("unit")
    return None, None


def _osp_children(annotations: etree._Element | None) -> list[etree._Element]:
    out: list[etree._Element] = []
    if annotations is None:
        return out
    for ann in annotations.findall("ssc:Annotation", NS):
        if ann.get("type") == OSP_ANNOTATION:
            out.extend(c for c in ann.iter() if isinstance(c.tag, str) and c is not ann)
    return out


def _parse_value(el: etree._Element, kind: str) -> float | int | bool | str:
    raw = el.get("value", "")
    if kind == "Real":
        return float(raw)
    if kind == "Integer":
        return int(raw)
    if kind == "Boolean":
        if raw.strip() not in ("true", "false", "1", "0"):
            raise ValueError(raw)
        return raw.strip() in ("true", "1")
    return raw


def _read_parameter_set(el: etree._Element, label: str, problems: list[Problem]) -> ParameterSet:
    pset = ParameterSet(el.get("name", ""), label)
    params = el.find("ssv:Parameters", NS)
    for p in params if params is not None else ():
        if _local(p) != "Parameter":
            continue
        value_el = next((c for c in p if _local(c) in TYPES), None)
        if value_el is None:  # excluded by the schema
            continue
        kind = _local(value_el)
        name = p.get("name", "")
        if kind in ("Enumeration", "Binary"):
            problems.append(Problem(label, f"Parameter {name} (line {p.sourceline})", f"{kind} unsupported"))
            continue
        try:
            value = _parse_value(value_el, kind)
        except ValueError:
            problems.append(
                Problem(label, f"Parameter {name} (line {p.sourceline})",
                        f"{value_el.get('value', '')!r} is not a valid {kind} value")
            )
            continue
        pset.parameters.append(Parameter(name, kind, value, value_el.get("unit"), p.sourceline or 0))
    return pset


def read_ssv(path: Path, label: str, problems: list[Problem]) -> ParameterSet | None:
    """Read and validate an .ssv file; schema problems are appended and None returned."""
    tree = parse_xml(path, label)
    found = schema_problems(tree, "SystemStructureParameterValues.xsd", label)
    if found:
        problems.extend(found)
        return None
    return _read_parameter_set(tree.getroot(), label, problems)


def is_file(path: Path) -> bool:
    """`path.is_file()`, False when the path cannot even be examined (too long, a loop, ...)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _resolve_source(root: Path, source: str) -> Path | None:
    """The file a relative URI inside the archive names, or None if it points outside."""
    if "://" in source or source.startswith("/") or "\\" in source or "\0" in source:
        return None
    parts = PurePosixPath(source).parts
    if any(p == ".." for p in parts) or (parts and ":" in parts[0]):
        return None
    return root / source


def read_scenario(root: Path, label: str) -> Scenario:
    """Parse and validate the archive folder `root` (`label` names it in messages).

    Malformed XML and schema violations of the SSD raise; everything else found while reading
    (nested systems, unsupported elements, bad .ssv files) is collected in `Scenario.problems`.
    """
    ssd_path = root / SSD_NAME
    ssd_label = f"{label}/{SSD_NAME}"
    if not ssd_path.is_file():
        raise HarnessError(f"the archive has no {SSD_NAME}", label, SSD_NAME)
    tree = parse_xml(ssd_path, ssd_label)
    found = schema_problems(tree, "SystemStructureDescription.xsd", ssd_label)
    if found:
        raise ProblemsError(found)
    problems: list[Problem] = []
    doc = tree.getroot()
    system = doc.find("ssd:System", NS)
    components: dict[str, ComponentDecl] = {}
    elements = system.find("ssd:Elements", NS)
    for el in elements if elements is not None else ():
        kind = _local(el)
        where = f"{kind} {el.get('name', '?')} (line {el.sourceline})"
        if kind != "Component":
            if kind:
                problems.append(
                    Problem(ssd_label, where, "only flat systems of FMU components are supported")
                )
            continue
        name = el.get("name", "")
        if el.get("type", FMU_MIME) != FMU_MIME:
            problems.append(Problem(ssd_label, where, f"component type {el.get('type')!r} is not an FMU"))
        if name in components:
            problems.append(Problem(ssd_label, where, "duplicate component name"))
        connectors: dict[str, Connector] = {}
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            ctype, unit = _type_of(c)
            cname = c.get("name", "")
            if cname in connectors:
                problems.append(
                    Problem(
                        ssd_label, f"Connector {name}.{cname} (line {c.sourceline})", "duplicate connector"
                    )
                )
            connectors[cname] = Connector(cname, c.get("kind", ""), ctype, unit, c.sourceline or 0)
        bindings: list[Binding] = []
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            bline = b.sourceline or 0
            bwhere = f"ParameterBinding of {name} (line {bline})"
            inline = None
            values = b.find("ssd:ParameterValues", NS)
            if values is not None:
                pset_el = values.find("ssv:ParameterSet", NS)
                if pset_el is not None:
                    inline = _read_parameter_set(pset_el, ssd_label, problems)
            if b.get("type", "application/x-ssp-parameter-set") != "application/x-ssp-parameter-set":
                problems.append(Problem(ssd_label, bwhere, f"binding type {b.get('type')!r} unsupported"))
            if b.find("ssd:ParameterMapping", NS) is not None:
                problems.append(Problem(ssd_label, bwhere, "parameter mappings are not supported"))
            if b.get("sourceBase", "SSD") != "SSD":
                problems.append(Problem(ssd_label, bwhere, "only sourceBase='SSD' is supported"))
            bindings.append(Binding(b.get("source"), b.get("prefix", ""), bline, inline))
        hint = None
        for child in _osp_children(el.find("ssd:Annotations", NS)):
            if _local(child) == "StepSizeHint":
                try:
                    hint = float(child.get("value", ""))
                except ValueError:
                    hint = math.nan
                if not (math.isfinite(hint) and hint > 0):
                    problems.append(
                        Problem(ssd_label, where, "osp:StepSizeHint value is not a positive finite number")
                    )
                    hint = None
        components[name] = ComponentDecl(
            name, el.get("source", ""), connectors, bindings, hint, el.sourceline or 0
        )
    if system.find("ssd:Connectors", NS) is not None:
        problems.append(
            Problem(ssd_label, f"System {system.get('name')}", "system connectors are not supported")
        )
    connections: list[ConnectionDecl] = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        line = c.sourceline or 0
        start, end = c.get("startElement"), c.get("endElement")
        conn = ConnectionDecl(
            start or "", c.get("startConnector", ""), end or "", c.get("endConnector", ""), line
        )
        if not start or not end:
            problems.append(
                Problem(
                    ssd_label,
                    f"Connection {conn} (line {line})",
                    "connections to system connectors are not supported (flat systems only)",
                )
            )
            continue
        if any(_local(t) != "ConnectionGeometry" and _local(t) != "Annotations" for t in c):
            problems.append(
                Problem(
                    ssd_label,
                    f"Connection {conn} (line {line})",
                    "connection transformations are not supported",
                )
            )
        connections.append(conn)
    units: dict[str, dict[str, float]] = {}
    for u in doc.findall("ssd:Units/ssc:Unit", NS):
        base = u.find("ssc:BaseUnit", NS)
        units[u.get("name", "")] = {k: float(v) for k, v in (base.attrib if base is not None else {}).items()}
    start = stop = step = None
    exp = doc.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        start, stop = _float(exp.get("startTime")), _float(exp.get("stopTime"))
        for child in _osp_children(exp.find("ssd:Annotations", NS)):
            if _local(child) == "FixedStepAlgorithm":
                try:
                    step = float(child.get("baseStepSize", ""))
                except ValueError:
                    problems.append(
                        Problem(
                            ssd_label,
                            f"osp:FixedStepAlgorithm (line {child.sourceline})",
                            "baseStepSize is not a number",
                        )
                    )
    scenario = Scenario(
        root,
        label,
        doc.get("name", ""),
        ssd_label,
        components,
        connections,
        units,
        start,
        stop,
        step,
        {},
        problems,
    )
    _read_bindings(scenario)
    return scenario


def _read_bindings(scenario: Scenario) -> None:
    for comp in scenario.components.values():
        for b in comp.bindings:
            if b.source is None:
                continue
            where = f"ParameterBinding of {comp.name} (line {b.line})"
            if b.source in scenario.parameter_sets:
                continue
            path = _resolve_source(scenario.root, b.source)
            if path is None:
                scenario.problems.append(
                    Problem(scenario.ssd_file, where, f"source {b.source!r} points outside the archive")
                )
                continue
            if not is_file(path):
                scenario.problems.append(Problem(scenario.ssd_file, where, f"missing file {b.source}"))
                continue
            try:
                pset = read_ssv(path, scenario.file_label(b.source), scenario.problems)
            except HarnessError as err:
                scenario.problems.append(err.problem)
                continue
            if pset is not None:
                scenario.parameter_sets[b.source] = pset


def binding_parameters(scenario: Scenario, comp: ComponentDecl) -> list[tuple[str, Parameter, str]]:
    """(target variable name, parameter, file label) for every bound value of `comp`, in binding order."""
    out = []
    for b in comp.bindings:
        pset = b.inline if b.source is None else scenario.parameter_sets.get(b.source)
        if pset is None:
            continue
        for p in pset.parameters:
            out.append((b.prefix + p.name, p, pset.file))
    return out

